//! Draws a task's scene top-down (the xy plane, y up) with overlays.

use crisp_env::{BodyKind, Scene, SceneShape};
use egui::{Color32, Pos2, Rect, Stroke, Vec2};

/// What is drawn over the scene.
#[derive(Clone, Debug, Default)]
pub struct Overlay {
    /// A path in world xy (a demo's achieved goals).
    pub path: Vec<[f32; 2]>,
    /// The start position of the episode.
    pub start: [f32; 3],
}

const WALL: Color32 = Color32::from_rgb(0xd8, 0xb4, 0x3c);
const TABLE: Color32 = Color32::from_rgb(0x2a, 0x2d, 0x33);
const GRIPPER: Color32 = Color32::from_rgb(0x4a, 0x9e, 0xff);
const GOAL: Color32 = Color32::from_rgb(0xe8, 0x44, 0x44);
const START: Color32 = Color32::from_rgb(0x44, 0xc0, 0x6a);
const PATH: Color32 = Color32::from_rgb(0xff, 0x7a, 0xd9);

/// Fills the available space with a top-down view of `scene`; shows the world coordinates
/// under the pointer.
pub fn top_down(ui: &mut egui::Ui, scene: &Scene, overlay: &Overlay) {
    let size = ui.available_size();
    let (response, painter) = ui.allocate_painter(size, egui::Sense::hover());
    let [lo, hi] = scene.bounds;
    let world = Vec2::new(hi[0] - lo[0], hi[1] - lo[1]);
    let scale = (response.rect.width() / world.x).min(response.rect.height() / world.y) * 0.95;
    let origin = response.rect.center() - 0.5 * scale * world;
    // World xy -> screen; the y axis points up on screen.
    let to_screen = |x: f32, y: f32| Pos2::new(origin.x + (x - lo[0]) * scale, origin.y + (hi[1] - y) * scale);

    for body in &scene.bodies {
        let [x, y, _] = body.translation;
        match (&body.shape, body.kind) {
            (SceneShape::Cuboid { half_extents: h }, kind) => {
                let rect = Rect::from_two_pos(to_screen(x - h[0], y - h[1]), to_screen(x + h[0], y + h[1]));
                let color = if kind == BodyKind::Wall { WALL } else { TABLE };
                painter.rect_filled(rect, 0.0, color);
            }
            (SceneShape::Ball { radius } | SceneShape::Capsule { radius, .. } | SceneShape::Cylinder { radius, .. }, kind) => {
                let color = if kind == BodyKind::Gripper { GRIPPER } else { WALL };
                painter.circle_filled(to_screen(x, y), radius * scale, color);
            }
        }
    }
    if overlay.path.len() > 1 {
        let points: Vec<Pos2> = overlay.path.iter().map(|p| to_screen(p[0], p[1])).collect();
        painter.add(egui::Shape::line(points, Stroke::new(2.0, PATH)));
    }
    let s = overlay.start;
    painter.circle_stroke(to_screen(s[0], s[1]), 0.02 * scale, Stroke::new(2.0, START));
    for marker in &scene.markers {
        let p = to_screen(marker.position[0], marker.position[1]);
        painter.circle_filled(p, 0.025 * scale, GOAL.gamma_multiply(0.35));
        painter.circle_stroke(p, 0.025 * scale, Stroke::new(2.0, GOAL));
    }
    if let Some(pointer) = response.hover_pos() {
        let wx = lo[0] + (pointer.x - origin.x) / scale;
        let wy = hi[1] - (pointer.y - origin.y) / scale;
        if (lo[0]..=hi[0]).contains(&wx) && (lo[1]..=hi[1]).contains(&wy) {
            painter.text(
                response.rect.left_bottom() + Vec2::new(8.0, -8.0),
                egui::Align2::LEFT_BOTTOM,
                format!("x {wx:.3} m, y {wy:.3} m"),
                egui::FontId::monospace(13.0),
                ui.visuals().text_color(),
            );
        }
    }
}
