//! Draws a task's scene top-down (the xy plane, y up) with overlays; pan by dragging, zoom with
//! the scroll wheel, double-click to reset, hover for world coordinates.

use crisp_env::{BodyKind, Scene, SceneShape};
use egui::{Color32, Pos2, Rect, Stroke, Vec2};

/// Colours shared by the panels (the paper's curriculum figure: walls yellow, final goal red,
/// subgoals blue, trajectories pink).
pub mod colors {
    use egui::Color32;
    /// Walls.
    pub const WALL: Color32 = Color32::from_rgb(0xd8, 0xb4, 0x3c);
    /// The table.
    pub const TABLE: Color32 = Color32::from_rgb(0x2a, 0x2d, 0x33);
    /// The gripper.
    pub const GRIPPER: Color32 = Color32::from_rgb(0x4a, 0x9e, 0xff);
    /// The final goal.
    pub const GOAL: Color32 = Color32::from_rgb(0xe8, 0x44, 0x44);
    /// Start positions.
    pub const START: Color32 = Color32::from_rgb(0x44, 0xc0, 0x6a);
    /// Demo trajectories.
    pub const PATH: Color32 = Color32::from_rgb(0xff, 0x7a, 0xd9);
    /// Subgoals.
    pub const SUBGOAL: Color32 = Color32::from_rgb(0x3c, 0x78, 0xff);
    /// Reached / success.
    pub const REACHED: Color32 = Color32::from_rgb(0x3c, 0xc8, 0x5a);
    /// Missed / failure.
    pub const MISSED: Color32 = Color32::from_rgb(0xe6, 0x46, 0x3c);
    /// A rollout still running.
    pub const RUNNING: Color32 = Color32::from_rgb(0xf0, 0xa0, 0x28);
    /// `D_g` subgoals.
    pub const DG: Color32 = Color32::from_rgb(0x9a, 0x6c, 0xff);
}

/// Something drawn over the scene, in world coordinates (only x and y are used).
#[derive(Clone, Debug)]
pub enum Layer {
    /// A polyline.
    Path { points: Vec<[f32; 2]>, color: Color32, width: f32 },
    /// Filled dots of `radius` metres.
    Dots { points: Vec<[f32; 2]>, color: Color32, radius: f32 },
    /// A ring of `radius` metres.
    Ring { at: [f32; 2], color: Color32, radius: f32, width: f32 },
    /// Line segments between pairs of points.
    Links { pairs: Vec<([f32; 2], [f32; 2])>, color: Color32, width: f32 },
    /// A text label next to a point.
    Label { at: [f32; 2], text: String, color: Color32 },
}

/// The xy of a goal-space vector.
pub fn xy(v: &[f32]) -> [f32; 2] {
    [v.first().copied().unwrap_or(0.0), v.get(1).copied().unwrap_or(0.0)]
}

/// Pan and zoom of one view (each panel keeps its own).
#[derive(Clone, Debug)]
pub struct SceneView {
    /// Zoom factor (1 = the scene fills the view).
    pub zoom: f32,
    /// Pan offset in screen points.
    pub pan: Vec2,
}

impl Default for SceneView {
    fn default() -> Self {
        Self { zoom: 1.0, pan: Vec2::ZERO }
    }
}

impl SceneView {
    /// Fills `size` with a top-down view of `scene` and `layers`; returns the world xy under
    /// the pointer.
    pub fn show(&mut self, ui: &mut egui::Ui, size: Vec2, scene: &Scene, layers: &[Layer]) -> Option<[f32; 2]> {
        let (response, painter) = ui.allocate_painter(size, egui::Sense::click_and_drag());
        if response.dragged() {
            self.pan += response.drag_delta();
        }
        if response.double_clicked() {
            *self = Self::default();
        }
        if response.hovered() {
            let scroll = ui.input(|i| i.smooth_scroll_delta.y);
            let pinch = ui.input(egui::InputState::zoom_delta);
            let factor = pinch * (scroll * 0.002).exp();
            if (factor - 1.0).abs() > 1e-4 {
                // Zoom about the pointer.
                if let Some(p) = response.hover_pos() {
                    let c = response.rect.center() + self.pan;
                    self.pan += (p - c) * (1.0 - factor);
                }
                self.zoom = (self.zoom * factor).clamp(0.2, 20.0);
            }
        }
        let [lo, hi] = scene.bounds;
        let world = Vec2::new(hi[0] - lo[0], hi[1] - lo[1]).max(Vec2::splat(1e-6));
        let scale = (response.rect.width() / world.x).min(response.rect.height() / world.y) * 0.95 * self.zoom;
        let origin = response.rect.center() + self.pan - 0.5 * scale * world;
        // World xy -> screen; the y axis points up on screen.
        let to_screen = |p: [f32; 2]| Pos2::new(origin.x + (p[0] - lo[0]) * scale, origin.y + (hi[1] - p[1]) * scale);
        let painter = painter.with_clip_rect(response.rect);

        for body in &scene.bodies {
            let [x, y, _] = body.translation;
            match (&body.shape, body.kind) {
                (SceneShape::Cuboid { half_extents: h }, kind) => {
                    let rect = Rect::from_two_pos(to_screen([x - h[0], y - h[1]]), to_screen([x + h[0], y + h[1]]));
                    let color = if kind == BodyKind::Wall { colors::WALL } else { colors::TABLE };
                    painter.rect_filled(rect, 0.0, color);
                }
                (SceneShape::Ball { radius } | SceneShape::Capsule { radius, .. } | SceneShape::Cylinder { radius, .. }, kind) => {
                    let color = if kind == BodyKind::Gripper { colors::GRIPPER } else { colors::WALL };
                    painter.circle_filled(to_screen([x, y]), radius * scale, color);
                }
            }
        }
        for marker in &scene.markers {
            let p = to_screen([marker.position[0], marker.position[1]]);
            painter.circle_filled(p, 0.025 * scale, colors::GOAL.gamma_multiply(0.35));
            painter.circle_stroke(p, 0.025 * scale, Stroke::new(2.0, colors::GOAL));
        }
        for layer in layers {
            match layer {
                Layer::Path { points, color, width } if points.len() > 1 => {
                    painter.add(egui::Shape::line(points.iter().map(|&p| to_screen(p)).collect(), Stroke::new(*width, *color)));
                }
                Layer::Path { .. } => {}
                Layer::Dots { points, color, radius } => {
                    for &p in points {
                        painter.circle_filled(to_screen(p), (radius * scale).max(2.0), *color);
                    }
                }
                Layer::Ring { at, color, radius, width } => {
                    painter.circle_stroke(to_screen(*at), (radius * scale).max(3.0), Stroke::new(*width, *color));
                }
                Layer::Links { pairs, color, width } => {
                    for (a, b) in pairs {
                        painter.line_segment([to_screen(*a), to_screen(*b)], Stroke::new(*width, *color));
                    }
                }
                Layer::Label { at, text, color } => {
                    painter.text(to_screen(*at) + Vec2::new(6.0, -6.0), egui::Align2::LEFT_BOTTOM, text, egui::FontId::proportional(12.0), *color);
                }
            }
        }
        let hovered = response.hover_pos().map(|pointer| [lo[0] + (pointer.x - origin.x) / scale, hi[1] - (pointer.y - origin.y) / scale]);
        if let Some([wx, wy]) = hovered {
            painter.text(
                response.rect.left_bottom() + Vec2::new(8.0, -8.0),
                egui::Align2::LEFT_BOTTOM,
                format!("x {wx:.3} m, y {wy:.3} m   (drag: pan, scroll: zoom, double-click: reset)"),
                egui::FontId::monospace(12.0),
                ui.visuals().text_color(),
            );
        }
        hovered
    }
}
