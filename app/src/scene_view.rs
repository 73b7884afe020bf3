//! Draws a task's scene in an orthographic view (top-down for the maze; top, front or side for
//! the table-top tasks) with overlays; pan by dragging, zoom with the scroll wheel, double-click
//! to reset, hover for world coordinates.

use crisp_env::{BodyKind, Scene};
use egui::{Color32, Pos2, Rect, Stroke, Vec2};

/// Colours shared by the panels (the paper's curriculum figure: walls yellow, final goal red,
/// subgoals blue, trajectories pink).
pub mod colors {
    use egui::Color32;

    const fn rgb(c: [u8; 3]) -> Color32 {
        Color32::from_rgb(c[0], c[1], c[2])
    }
    /// Walls.
    pub const WALL: Color32 = rgb(crisp_env::projection::palette::WALL);
    /// The table.
    pub const TABLE: Color32 = rgb(crisp_env::projection::palette::TABLE);
    /// The gripper.
    pub const GRIPPER: Color32 = rgb(crisp_env::projection::palette::GRIPPER);
    /// The final goal.
    pub const GOAL: Color32 = rgb(crisp_env::projection::palette::GOAL);
    /// Start positions.
    pub const START: Color32 = rgb(crisp_env::projection::palette::START);
    /// Demo trajectories.
    pub const PATH: Color32 = rgb(crisp_env::projection::palette::PATH);
    /// Subgoals.
    pub const SUBGOAL: Color32 = rgb(crisp_env::projection::palette::SUBGOAL);
    /// Reached / success.
    pub const REACHED: Color32 = rgb(crisp_env::projection::palette::REACHED);
    /// Missed / failure.
    pub const MISSED: Color32 = rgb(crisp_env::projection::palette::MISSED);
    /// A rollout still running.
    pub const RUNNING: Color32 = rgb(crisp_env::projection::palette::RUNNING);
    /// `D_g` subgoals.
    pub const DG: Color32 = rgb(crisp_env::projection::palette::DG);
    /// Objects the gripper moves.
    pub const OBJECT: Color32 = rgb(crisp_env::projection::palette::OBJECT);
}

/// Which orthographic view of the scene (shared with the Python package's `render()`).
pub use crisp_env::Projection;

/// Something drawn over the scene, in world coordinates (projected like the bodies).
#[derive(Clone, Debug)]
pub enum Layer {
    /// A polyline.
    Path { points: Vec<[f32; 3]>, color: Color32, width: f32 },
    /// Filled dots of `radius` metres.
    Dots { points: Vec<[f32; 3]>, color: Color32, radius: f32 },
    /// A ring of `radius` metres.
    Ring { at: [f32; 3], color: Color32, radius: f32, width: f32 },
    /// Line segments between pairs of points.
    Links { pairs: Vec<([f32; 3], [f32; 3])>, color: Color32, width: f32 },
    /// A text label next to a point.
    Label { at: [f32; 3], text: String, color: Color32 },
}

/// Where goal-space vectors are in the scene: one function for the workbench and the
/// recordings ([`crisp_env::goal_point`], [`crisp_env::goal_chain`]).
pub use crisp_env::{goal_chain as chain, goal_point as xyz};

/// One marker row of [`element_bars`]: a name, an element goal (`kitchen`'s goal space) and a
/// colour.
pub type ElementMark<'a> = (&'a str, &'a [f32], Color32);

/// Where each mark sits on an element's bar, as fractions of the bar from the joint's closed
/// value (0) to its far limit (1): `[element][mark]`, `None` for a mark of another length. The
/// plain function behind [`element_bars`].
pub fn element_fractions(config: &crisp_env::kitchen::KitchenConfig, marks: &[ElementMark]) -> Vec<Vec<Option<f32>>> {
    (0..config.task_elements.len())
        .map(|k| {
            let far = config.part(config.task_elements[k].indices[0]).map_or(1.0, crisp_env::kitchen::Articulation::open_limit);
            marks.iter().map(|(_, v, _)| (v.len() == config.goal_dim()).then(|| (config.element_value(v, k) / far).clamp(0.0, 1.0))).collect()
        })
        .collect()
}

/// Bars for the `kitchen`'s element goals, beside a scene: one bar per task element from closed
/// to its far limit, the goal value as a tick, and a marker per row of `marks` (`s_in`, the
/// candidate subgoal, the rollout), named in a legend above. Nothing for other tasks.
pub fn element_bars(ui: &mut egui::Ui, task: crisp_env::TaskKind, marks: &[ElementMark]) {
    let Some(config) = task.element_goals() else { return };
    let fractions = element_fractions(config, marks);
    // The legend once, so that marks at the same value do not hide each other's names.
    ui.horizontal(|ui| {
        ui.label(egui::RichText::new("elements, closed to open:").small());
        for (name, _, color) in marks {
            let (dot, _) = ui.allocate_exact_size(egui::vec2(10.0, 10.0), egui::Sense::hover());
            ui.painter().circle_filled(dot.center(), 4.0, *color);
            ui.label(egui::RichText::new(*name).small().color(*color));
        }
        ui.label(egui::RichText::new("| goal").small().color(colors::GOAL));
    });
    for (k, element) in config.task_elements.iter().enumerate() {
        ui.horizontal(|ui| {
            ui.label(egui::RichText::new(format!("{:<14}", element.name)).monospace());
            let (rect, _) = ui.allocate_exact_size(egui::vec2((ui.available_width() - 8.0).clamp(120.0, 420.0), 16.0), egui::Sense::hover());
            let painter = ui.painter_at(rect);
            painter.rect_filled(rect, 3.0, ui.visuals().extreme_bg_color);
            let x = |f: f32| rect.left() + f * rect.width();
            let goal = element.goal[0] / config.part(element.indices[0]).map_or(1.0, crisp_env::kitchen::Articulation::open_limit);
            painter.line_segment([egui::pos2(x(goal), rect.top()), egui::pos2(x(goal), rect.bottom())], egui::Stroke::new(2.0, colors::GOAL));
            // Later marks smaller, so that one on top of another leaves a ring of it showing.
            for (j, ((_, _, color), f)) in marks.iter().zip(&fractions[k]).enumerate() {
                let Some(f) = f else { continue };
                painter.circle_filled(egui::pos2(x(*f), rect.center().y), 7.0 - 1.5 * j as f32, *color);
            }
        });
    }
}

/// Pan, zoom and projection of one view (each panel keeps its own).
#[derive(Clone, Debug)]
pub struct SceneView {
    /// Zoom factor (1 = the scene fills the view).
    pub zoom: f32,
    /// Pan offset in screen points.
    pub pan: Vec2,
    /// Which orthographic view.
    pub projection: Projection,
}

impl Default for SceneView {
    fn default() -> Self {
        Self { zoom: 1.0, pan: Vec2::ZERO, projection: Projection::Top }
    }
}

impl SceneView {
    /// The view a task reads best in ([`Projection::for_task`]).
    pub fn for_task(task: crisp_env::TaskKind) -> Self {
        Self { projection: Projection::for_task(task), ..Self::default() }
    }
}

fn body_color(kind: BodyKind) -> Color32 {
    match kind {
        BodyKind::Wall => colors::WALL,
        BodyKind::Table => colors::TABLE,
        BodyKind::Gripper => colors::GRIPPER,
        BodyKind::Object => colors::OBJECT,
    }
}

impl SceneView {
    /// Fills `size` with the chosen view of `scene` and `layers`; returns the world coordinates
    /// (along the view's right and up axes) under the pointer. 3-D scenes get a Top / Front /
    /// Side selector in the corner.
    pub fn show(&mut self, ui: &mut egui::Ui, size: Vec2, scene: &Scene, layers: &[Layer]) -> Option<[f32; 2]> {
        let (response, painter) = ui.allocate_painter(size, egui::Sense::click_and_drag());
        if response.dragged() {
            self.pan += response.drag_delta();
        }
        if response.double_clicked() {
            *self = Self { projection: self.projection, ..Self::default() };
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
        let (ax, ay, _) = self.projection.axes();
        let [lo, hi] = scene.bounds;
        let world = Vec2::new(hi[ax] - lo[ax], hi[ay] - lo[ay]).max(Vec2::splat(1e-6));
        let scale = (response.rect.width() / world.x).min(response.rect.height() / world.y) * 0.95 * self.zoom;
        let origin = response.rect.center() + self.pan - 0.5 * scale * world;
        // World -> screen; the view's up axis points up on screen.
        let to_screen = |p: [f32; 3]| Pos2::new(origin.x + (p[ax] - lo[ax]) * scale, origin.y + (hi[ay] - p[ay]) * scale);
        let painter = painter.with_clip_rect(response.rect);

        // Far bodies first, so nearer ones cover them (the footprints the Python package's
        // `render()` fills too).
        let plane = |p: [f32; 2]| Pos2::new(origin.x + (p[0] - lo[ax]) * scale, origin.y + (hi[ay] - p[1]) * scale);
        for flat in crisp_env::flat_bodies(scene, self.projection) {
            let color = body_color(flat.body.kind);
            match flat.footprint {
                crisp_env::Footprint::Rect { min, max } => {
                    let rect = Rect::from_two_pos(plane(min), plane(max));
                    painter.rect_filled(rect, 0.0, color);
                    if flat.outlined {
                        painter.rect_stroke(rect, 0.0, Stroke::new(1.0, Color32::from_black_alpha(90)), egui::StrokeKind::Inside);
                    }
                }
                crisp_env::Footprint::Disc { center, radius } => {
                    painter.circle_filled(plane(center), radius * scale, color);
                }
            }
        }
        // One goal marker (a point goal) or many (a rope configuration, drawn smaller).
        let marker_radius = crisp_env::projection::marker_radius(scene);
        for marker in &scene.markers {
            let p = to_screen(marker.position);
            painter.circle_filled(p, marker_radius * scale, colors::GOAL.gamma_multiply(0.35));
            painter.circle_stroke(p, marker_radius * scale, Stroke::new(2.0, colors::GOAL));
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
        let names = ["x", "y", "z"];
        let hovered = response.hover_pos().map(|pointer| [lo[ax] + (pointer.x - origin.x) / scale, hi[ay] - (pointer.y - origin.y) / scale]);
        if let Some([wx, wy]) = hovered {
            painter.text(
                response.rect.left_bottom() + Vec2::new(8.0, -8.0),
                egui::Align2::LEFT_BOTTOM,
                format!("{} {wx:.3} m, {} {wy:.3} m   (drag: pan, scroll: zoom, double-click: reset)", names[ax], names[ay]),
                egui::FontId::monospace(12.0),
                ui.visuals().text_color(),
            );
        }
        if scene.bounds[1][2] - scene.bounds[0][2] > 0.2 {
            // A 3-D scene: offer the other views.
            let corner = Rect::from_min_size(response.rect.right_top() + Vec2::new(-190.0, 6.0), Vec2::new(184.0, 24.0));
            // A child that does not move the parent's cursor: what follows the view goes below
            // it, not under the selector (a scope would put the cursor back up at the corner).
            let mut corner_ui = ui.new_child(egui::UiBuilder::new().max_rect(corner).layout(egui::Layout::left_to_right(egui::Align::Center)));
            for p in Projection::ALL {
                corner_ui.selectable_value(&mut self.projection, p, p.label());
            }
        }
        hovered
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn element_bars_place_each_mark_between_closed_and_the_far_limit() {
        use crisp_env::TaskKind;
        let config = TaskKind::Kitchen.kitchen_config().expect("the kitchen");
        let rope: Vec<f32> = (0..15).flat_map(|i| [i as f32 * 0.03, 0.1]).collect();
        // Its element bars: closed at 0, the far limit at 1; a mark of another length is left out.
        let f = element_fractions(&config, &[("s_in", &[0.0, -0.4], colors::START), ("state", &rope, colors::PATH)]);
        assert_eq!(f.len(), 2);
        assert_eq!((f[0][0], f[1][0]), (Some(0.0), Some(0.4 / 1.57)));
        assert_eq!(f[0][1], None);
    }
}
