//! A task's scene as an RGB image, drawn off screen with [`tiny_skia`]: the orthographic view the
//! workbench's scene panel shows ([`crisp_env::flat_bodies`], the same footprints, drawing order
//! and palette), without a window or a GPU. The Python package's `render(mode="rgb_array")`
//! returns it.

use crisp_env::projection::{Projection, marker_radius, palette};
use crisp_env::{Footprint, Scene};
use tiny_skia::{Color, FillRule, Paint, PathBuilder, Pixmap, Rect, Stroke, Transform};

/// The largest side an image may have (pixels): a bound on memory for a bad argument.
pub const MAX_SIDE: u32 = 8192;

/// Why a frame could not be drawn.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum RasterError {
    /// A side is 0 or above [`MAX_SIDE`].
    #[error("image size {width}x{height}: each side must be 1..={MAX_SIDE} pixels")]
    BadSize {
        /// Requested width.
        width: u32,
        /// Requested height.
        height: u32,
    },
}

/// An RGB image, row-major, 3 bytes per pixel.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Rgb {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `height * width * 3` bytes, top row first.
    pub pixels: Vec<u8>,
}

impl Rgb {
    /// The pixel at column `x`, row `y` (row 0 at the top).
    pub fn at(&self, x: u32, y: u32) -> [u8; 3] {
        let i = 3 * (y as usize * self.width as usize + x as usize);
        [self.pixels[i], self.pixels[i + 1], self.pixels[i + 2]]
    }
}

fn color(rgb: [u8; 3], alpha: u8) -> Color {
    Color::from_rgba8(rgb[0], rgb[1], rgb[2], alpha)
}

fn paint(rgb: [u8; 3], alpha: u8) -> Paint<'static> {
    let mut paint = Paint::default();
    paint.set_color(color(rgb, alpha));
    paint.anti_alias = true;
    paint
}

/// Something drawn over the scene, in world coordinates (projected like the bodies).
#[derive(Clone, Debug, PartialEq)]
pub enum Overlay {
    /// A polyline, `width` pixels wide.
    Path {
        /// Its points.
        points: Vec<[f32; 3]>,
        /// sRGB colour.
        rgb: [u8; 3],
        /// Opacity, 0..=255.
        alpha: u8,
        /// Width in pixels.
        width: f32,
    },
    /// A filled dot of `radius` metres (at least 2 pixels).
    Dot {
        /// Its centre.
        at: [f32; 3],
        /// sRGB colour.
        rgb: [u8; 3],
        /// Radius in metres.
        radius: f32,
    },
    /// A ring of `radius` metres.
    Ring {
        /// Its centre.
        at: [f32; 3],
        /// sRGB colour.
        rgb: [u8; 3],
        /// Radius in metres.
        radius: f32,
    },
}

/// Draws `scene` in `projection` into a `width` x `height` image: the scene's bounds fill 95 %
/// of the shorter side, centred, on the panels' dark background, the goal markers on top.
pub fn render_scene(scene: &Scene, projection: Projection, width: u32, height: u32) -> Result<Rgb, RasterError> {
    render(scene, projection, width, height, &[])
}

/// [`render_scene`] with `overlays` drawn over it, in order.
pub fn render(scene: &Scene, projection: Projection, width: u32, height: u32, overlays: &[Overlay]) -> Result<Rgb, RasterError> {
    let bad = || RasterError::BadSize { width, height };
    if !(1..=MAX_SIDE).contains(&width) || !(1..=MAX_SIDE).contains(&height) {
        return Err(bad());
    }
    let mut pixmap = Pixmap::new(width, height).ok_or_else(bad)?;
    pixmap.fill(color(palette::BACKGROUND, 255));
    let [lo, hi] = projection.bounds(scene);
    let world = [(hi[0] - lo[0]).max(1e-6), (hi[1] - lo[1]).max(1e-6)];
    let (w, h) = (width as f32, height as f32);
    let scale = (w / world[0]).min(h / world[1]) * 0.95;
    let origin = [0.5 * (w - scale * world[0]), 0.5 * (h - scale * world[1])];
    // World (right, up) -> pixels, up pointing up.
    let px = |p: [f32; 2]| [origin[0] + (p[0] - lo[0]) * scale, origin[1] + (hi[1] - p[1]) * scale];
    let outline = Stroke { width: 1.0, ..Stroke::default() };
    for flat in crisp_env::flat_bodies(scene, projection) {
        let fill = paint(palette::body(flat.body.kind), 255);
        let path = match flat.footprint {
            Footprint::Rect { min, max } => {
                let (a, b) = (px(min), px(max));
                Rect::from_ltrb(a[0].min(b[0]), a[1].min(b[1]), a[0].max(b[0]).max(a[0].min(b[0]) + 0.5), a[1].max(b[1]).max(a[1].min(b[1]) + 0.5)).map(PathBuilder::from_rect)
            }
            Footprint::Disc { center, radius } => {
                let c = px(center);
                PathBuilder::from_circle(c[0], c[1], (radius * scale).max(0.5))
            }
        };
        let Some(path) = path else { continue };
        pixmap.fill_path(&path, &fill, FillRule::Winding, Transform::identity(), None);
        if flat.outlined {
            pixmap.stroke_path(&path, &paint([0, 0, 0], 90), &outline, Transform::identity(), None);
        }
    }
    let ring = Stroke { width: 2.0, ..Stroke::default() };
    let r = (marker_radius(scene) * scale).max(2.0);
    for marker in &scene.markers {
        let c = px(projection.plane(marker.position));
        if let Some(path) = PathBuilder::from_circle(c[0], c[1], r) {
            pixmap.fill_path(&path, &paint(palette::GOAL, 89), FillRule::Winding, Transform::identity(), None);
            pixmap.stroke_path(&path, &paint(palette::GOAL, 255), &ring, Transform::identity(), None);
        }
    }
    for overlay in overlays {
        match overlay {
            Overlay::Path { points, rgb, alpha, width } if points.len() > 1 => {
                let mut pb = PathBuilder::new();
                let first = px(projection.plane(points[0]));
                pb.move_to(first[0], first[1]);
                for p in &points[1..] {
                    let q = px(projection.plane(*p));
                    pb.line_to(q[0], q[1]);
                }
                if let Some(path) = pb.finish() {
                    let stroke = Stroke { width: *width, ..Stroke::default() };
                    pixmap.stroke_path(&path, &paint(*rgb, *alpha), &stroke, Transform::identity(), None);
                }
            }
            Overlay::Path { .. } => {}
            Overlay::Dot { at, rgb, radius } | Overlay::Ring { at, rgb, radius } => {
                let c = px(projection.plane(*at));
                let Some(path) = PathBuilder::from_circle(c[0], c[1], (radius * scale).max(2.0)) else { continue };
                if matches!(overlay, Overlay::Dot { .. }) {
                    pixmap.fill_path(&path, &paint(*rgb, 255), FillRule::Winding, Transform::identity(), None);
                } else {
                    pixmap.stroke_path(&path, &paint(*rgb, 255), &ring, Transform::identity(), None);
                }
            }
        }
    }
    // Opaque background, so the premultiplied pixels are the colours themselves.
    let pixels = pixmap.pixels().iter().flat_map(|p| [p.red(), p.green(), p.blue()]).collect();
    Ok(Rgb { width, height, pixels })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crisp_env::TaskKind;

    #[test]
    fn a_frame_shows_the_bodies_in_their_colours() {
        for task in TaskKind::ALL {
            let env = task.make();
            let scene = env.scene();
            let projection = Projection::for_task(task);
            let image = render_scene(&scene, projection, 160, 120).expect("renders");
            assert_eq!(image.pixels.len(), 160 * 120 * 3);
            let count = |rgb: [u8; 3]| image.pixels.chunks(3).filter(|p| *p == rgb).count();
            // The nearest body, drawn last, shows its exact colour; so do at least two kinds of
            // body (others may hide behind nearer ones, as in the workbench's view).
            let flat = crisp_env::flat_bodies(&scene, projection);
            let nearest = flat.last().expect("bodies").body;
            assert!(count(palette::body(nearest.kind)) > 0, "{task}: no pixel of the nearest body, {}", nearest.name);
            let kinds: std::collections::HashSet<_> = scene.bodies.iter().map(|b| b.kind).filter(|&k| count(palette::body(k)) > 0).collect();
            assert!(kinds.len() >= 2, "{task}: only {kinds:?} visible");
            assert!(count(palette::BACKGROUND) > 0, "{task}: no background");
        }
    }

    #[test]
    fn the_maze_frame_puts_the_gripper_where_it_is() {
        let env = TaskKind::Maze.make();
        let scene = env.scene();
        let image = render_scene(&scene, Projection::Top, 200, 200).expect("renders");
        let gripper = scene.bodies.iter().find(|b| b.kind == crisp_env::BodyKind::Gripper).expect("a gripper");
        let [lo, hi] = Projection::Top.bounds(&scene);
        let scale = (200.0 / (hi[0] - lo[0])).min(200.0 / (hi[1] - lo[1])) * 0.95;
        let ox = 0.5 * (200.0 - scale * (hi[0] - lo[0]));
        let oy = 0.5 * (200.0 - scale * (hi[1] - lo[1]));
        let x = ox + (gripper.translation[0] - lo[0]) * scale;
        let y = oy + (hi[1] - gripper.translation[1]) * scale;
        assert_eq!(image.at(x as u32, y as u32), palette::GRIPPER);
    }

    #[test]
    fn bad_sizes_are_refused() {
        let scene = TaskKind::Maze.make().scene();
        assert_eq!(render_scene(&scene, Projection::Top, 0, 10), Err(RasterError::BadSize { width: 0, height: 10 }));
        assert!(render_scene(&scene, Projection::Top, 10, MAX_SIDE + 1).is_err());
    }
}
