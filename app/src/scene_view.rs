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

/// The height (points) of one row of the colour legend.
const LEGEND_ROW: f32 = 18.0;

/// The height a scene view `width` points wide keeps below itself for its colour legend: as
/// many rows as its entries need (about 6.5 points a character, 26 for the swatch and gaps).
fn legend_height(scene: &Scene, layers: &[Layer], width: f32) -> f32 {
    let entries = crisp_env::projection::legend(scene).into_iter().chain(overlay_legend(layers));
    let total: f32 = entries.map(|e| 26.0 + 6.5 * e.label.chars().count() as f32).sum();
    LEGEND_ROW * (total / width.max(100.0)).ceil().max(1.0)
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
    /// The 3-D view's camera: `Some` while the panel shows the scene in perspective.
    pub camera: Option<crisp_env::perspective::OrbitCamera>,
    /// Switch to the 3-D view at the next draw, with a camera framing that scene.
    pub start_3d: bool,
}

impl Default for SceneView {
    fn default() -> Self {
        Self { zoom: 1.0, pan: Vec2::ZERO, projection: Projection::Top, camera: None, start_3d: false }
    }
}

/// A view a panel can be opened in: an orthographic projection or the 3-D view (the desktop's
/// `--view`, the page's `?view=`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ViewChoice {
    /// Top, Front or Side.
    Flat(Projection),
    /// The perspective view.
    ThreeD,
}

impl ViewChoice {
    /// The names `--view` takes.
    pub const NAMES: [&'static str; 4] = ["top", "front", "side", "3d"];

    /// Opens `view` in this choice.
    pub fn apply(self, view: &mut SceneView) {
        match self {
            ViewChoice::Flat(p) => {
                view.projection = p;
                view.camera = None;
            }
            ViewChoice::ThreeD => view.start_3d = true,
        }
    }
}

impl std::str::FromStr for ViewChoice {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.to_ascii_lowercase().as_str() {
            "top" => Ok(ViewChoice::Flat(Projection::Top)),
            "front" => Ok(ViewChoice::Flat(Projection::Front)),
            "side" => Ok(ViewChoice::Flat(Projection::Side)),
            "3d" | "3-d" => Ok(ViewChoice::ThreeD),
            other => Err(format!("view: unknown view `{other}` (known: {})", Self::NAMES.join(", "))),
        }
    }
}

impl SceneView {
    /// The view a task reads best in ([`Projection::for_task`]).
    pub fn for_task(task: crisp_env::TaskKind) -> Self {
        Self { projection: Projection::for_task(task), ..Self::default() }
    }
}

fn body_color(kind: BodyKind) -> Color32 {
    let [r, g, b] = crisp_env::projection::palette::body(kind);
    Color32::from_rgb(r, g, b)
}

impl Layer {
    fn color(&self) -> Color32 {
        match self {
            Layer::Path { color, .. } | Layer::Dots { color, .. } | Layer::Ring { color, .. } | Layer::Links { color, .. } | Layer::Label { color, .. } => *color,
        }
    }

    /// The layer as a figure's mark (same geometry, the colour unmultiplied).
    pub fn mark(&self) -> crisp_record::figure::Mark {
        use crisp_record::figure::Mark;
        let rgba = self.color().to_srgba_unmultiplied();
        match self {
            Layer::Path { points, width, .. } => Mark::Path { points: points.clone(), rgba, width: *width },
            Layer::Dots { points, radius, .. } => Mark::Dots { points: points.clone(), rgba, radius: *radius },
            Layer::Ring { at, radius, width, .. } => Mark::Ring { at: *at, rgba, radius: *radius, width: *width },
            Layer::Links { pairs, width, .. } => Mark::Links { pairs: pairs.clone(), rgba, width: *width },
            Layer::Label { at, text, .. } => Mark::Label { at: *at, text: text.clone(), rgba },
        }
    }
}

impl From<&crisp_record::figure::Mark> for Layer {
    /// A figure's mark drawn as a layer (the library builds a panel's marks once for the view
    /// and for its figure).
    fn from(mark: &crisp_record::figure::Mark) -> Self {
        use crisp_record::figure::Mark;
        let c = |[r, g, b, a]: [u8; 4]| Color32::from_rgba_unmultiplied(r, g, b, a);
        match mark {
            Mark::Path { points, rgba, width } => Layer::Path { points: points.clone(), color: c(*rgba), width: *width },
            Mark::Dots { points, rgba, radius } => Layer::Dots { points: points.clone(), color: c(*rgba), radius: *radius },
            Mark::Ring { at, rgba, radius, width } => Layer::Ring { at: *at, color: c(*rgba), radius: *radius, width: *width },
            Mark::Links { pairs, rgba, width } => Layer::Links { pairs: pairs.clone(), color: c(*rgba), width: *width },
            Mark::Label { at, text, rgba } => Layer::Label { at: *at, text: text.clone(), color: c(*rgba) },
        }
    }
}

/// Legend entries for the overlays of `layers` ([`crisp_record::figure::overlay_legend`]).
pub fn overlay_legend(layers: &[Layer]) -> Vec<crisp_env::projection::LegendEntry> {
    crisp_record::figure::overlay_legend(layers.iter().map(|l| l.color().to_srgba_unmultiplied()))
}

/// Asked of the next scene view drawn: a figure of what it draws (the Export menu's *Scene
/// panel*). It is kept in egui's temporary data under [`FIGURE_REQUEST`].
#[derive(Clone, Debug)]
pub struct FigureRequest {
    /// The figure's title.
    pub title: String,
    /// The file name it is delivered under.
    pub name: String,
    /// Format, size and theme.
    pub settings: crate::export::FigureSettings,
}

/// The answer to a [`FigureRequest`]: the file name and the figure's bytes.
#[derive(Clone, Debug)]
pub struct FigureDone(pub String, pub Result<Vec<u8>, String>);

/// Where a [`FigureRequest`] waits in egui's temporary data.
pub const FIGURE_REQUEST: &str = "crisp-scene-figure-request";
/// Where a [`FigureDone`] waits in egui's temporary data.
pub const FIGURE_DONE: &str = "crisp-scene-figure-done";

/// Takes the value of type `T` kept under `key` in egui's temporary data, if there is one.
pub fn take_temp<T: 'static + Clone + Send + Sync>(ctx: &egui::Context, key: &str) -> Option<T> {
    let id = egui::Id::unique(key);
    ctx.data_mut(|d| {
        let value = d.get_temp::<T>(id);
        d.remove::<T>(id);
        value
    })
}

/// Answers a waiting [`FigureRequest`] with this view's scene and layers.
fn answer_figure_request(ctx: &egui::Context, projection: Projection, scene: &Scene, layers: &[Layer]) {
    let Some(request) = take_temp::<FigureRequest>(ctx, FIGURE_REQUEST) else { return };
    let figure = crisp_record::figure::Figure::Scene(crisp_record::figure::SceneFigure {
        title: request.title,
        scene: scene.clone(),
        projection,
        marks: layers.iter().map(Layer::mark).collect(),
        legend: overlay_legend(layers),
    });
    let s = request.settings;
    let bytes = crisp_record::figure::render(&figure, s.format, s.size, s.theme).map_err(|e| e.to_string());
    ctx.data_mut(|d| d.insert_temp(egui::Id::unique(FIGURE_DONE), FigureDone(request.name, bytes)));
}

/// The scene's colour legend ([`crisp_env::projection::legend`]) and its overlays' as one
/// wrapped row of swatches below the view, so it covers nothing.
fn legend_row(ui: &mut egui::Ui, scene: &Scene, layers: &[Layer]) {
    ui.horizontal_wrapped(|ui| {
        ui.spacing_mut().item_spacing.x = 4.0;
        for entry in crisp_env::projection::legend(scene).into_iter().chain(overlay_legend(layers)) {
            let [r, g, b] = entry.rgb;
            let (rect, _) = ui.allocate_exact_size(Vec2::splat(10.0), egui::Sense::hover());
            ui.painter().rect_filled(rect, 2.0, Color32::from_rgb(r, g, b));
            ui.small(entry.label);
            ui.add_space(6.0);
        }
    });
}

impl SceneView {
    /// Fills `size` with the chosen view of `scene` and `layers`; returns the world coordinates
    /// (along the view's right and up axes) under the pointer. 3-D scenes get a Top / Front /
    /// Side selector in the corner.
    pub fn show(&mut self, ui: &mut egui::Ui, size: Vec2, scene: &Scene, layers: &[Layer]) -> Option<[f32; 2]> {
        // The legend's rows come out of the view's height.
        let size = Vec2::new(size.x, (size.y - legend_height(scene, layers, size.x)).max(40.0));
        let (response, painter) = ui.allocate_painter(size, egui::Sense::click_and_drag());
        if std::mem::take(&mut self.start_3d) {
            self.camera = Some(crisp_env::perspective::OrbitCamera::for_scene(scene));
        }
        if self.camera.is_some() {
            self.show_3d(ui, &response, &painter, scene, layers);
            self.view_selector(ui, &response, scene);
            legend_row(ui, scene, layers);
            answer_figure_request(ui.ctx(), self.projection, scene, layers);
            return None;
        }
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
        self.view_selector(ui, &response, scene);
        legend_row(ui, scene, layers);
        answer_figure_request(ui.ctx(), self.projection, scene, layers);
        hovered
    }
}

impl SceneView {
    /// The views offered in the corner: Top, Front and Side for a scene with height (Top alone
    /// for a flat one), and 3-D.
    fn view_selector(&mut self, ui: &mut egui::Ui, response: &egui::Response, scene: &Scene) {
        let tall = scene.bounds[1][2] - scene.bounds[0][2] > 0.2;
        let views: &[Projection] = if tall { &Projection::ALL } else { &[Projection::Top] };
        let width = 62.0 * (views.len() + 1) as f32;
        let corner = Rect::from_min_size(response.rect.right_top() + Vec2::new(-width - 6.0, 6.0), Vec2::new(width, 24.0));
        // A child that does not move the parent's cursor: what follows the view goes below it,
        // not under the selector (a scope would put the cursor back up at the corner).
        let mut corner_ui = ui.new_child(egui::UiBuilder::new().max_rect(corner).layout(egui::Layout::left_to_right(egui::Align::Center)));
        for &p in views {
            if corner_ui.selectable_label(self.camera.is_none() && self.projection == p, p.label()).clicked() {
                self.projection = p;
                self.camera = None;
            }
        }
        if corner_ui.selectable_label(self.camera.is_some(), "3-D").clicked() && self.camera.is_none() {
            self.camera = Some(crisp_env::perspective::OrbitCamera::for_scene(scene));
        }
    }

    /// The scene in perspective: the bodies (through wgpu, [`crate::scene_gpu`], or as shaded
    /// faces far to near, [`crisp_env::perspective::faces`]), the goal markers and the layers on
    /// top. Drag to
    /// orbit, drag with the secondary button (or with shift) to pan, scroll to zoom, double-click
    /// to reset.
    fn show_3d(&mut self, ui: &egui::Ui, response: &egui::Response, painter: &egui::Painter, scene: &Scene, layers: &[Layer]) {
        let Some(camera) = self.camera.as_mut() else { return };
        let rect = response.rect;
        let drag = response.drag_delta();
        let panning = response.dragged_by(egui::PointerButton::Secondary) || (response.dragged() && ui.input(|i| i.modifiers.shift));
        if panning {
            camera.pan(-drag.x / rect.height(), drag.y / rect.height());
        } else if response.dragged() {
            camera.orbit(-drag.x * 0.01, drag.y * 0.01);
        }
        if response.double_clicked() {
            *camera = crisp_env::perspective::OrbitCamera::for_scene(scene);
        }
        if response.hovered() {
            let scroll = ui.input(|i| i.smooth_scroll_delta.y);
            let pinch = ui.input(egui::InputState::zoom_delta);
            camera.zoom(pinch * (scroll * 0.002).exp());
        }
        let camera = *camera;
        let aspect = rect.width() / rect.height().max(1.0);
        let to_screen = |q: [f32; 2]| Pos2::new(rect.center().x + 0.5 * q[0] * rect.width(), rect.center().y - 0.5 * q[1] * rect.height());
        let project = |p: [f32; 3]| camera.project(p, aspect).map(|(q, depth)| (to_screen(q), depth));
        let ppm = |depth: f32| camera.pixels_per_metre(depth, rect.height());
        let painter = painter.with_clip_rect(rect);
        // The bodies: through wgpu with a depth buffer where the renderer has one, otherwise
        // as the painter's polygons.
        if !paint_bodies_gpu(ui.ctx(), &painter, rect, response.id, scene, &camera) {
            let outline = Stroke::new(0.6, Color32::from_black_alpha(50));
            for face in crisp_env::perspective::faces(scene, &camera, aspect) {
                let [r, g, b] = face.rgb;
                let points = face.points.iter().map(|&q| to_screen(q)).collect();
                painter.add(egui::Shape::convex_polygon(points, Color32::from_rgb(r, g, b), outline));
            }
        }
        let marker_radius = crisp_env::projection::marker_radius(scene);
        for marker in &scene.markers {
            if let Some((p, depth)) = project(marker.position) {
                let r = (marker_radius * ppm(depth)).max(2.0);
                painter.circle_filled(p, r, colors::GOAL.gamma_multiply(0.35));
                painter.circle_stroke(p, r, Stroke::new(2.0, colors::GOAL));
            }
        }
        for layer in layers {
            match layer {
                Layer::Path { points, color, width } => {
                    let screen: Vec<Pos2> = points.iter().filter_map(|&p| project(p)).map(|(q, _)| q).collect();
                    if screen.len() > 1 {
                        painter.add(egui::Shape::line(screen, Stroke::new(*width, *color)));
                    }
                }
                Layer::Dots { points, color, radius } => {
                    for (p, depth) in points.iter().filter_map(|&p| project(p)) {
                        painter.circle_filled(p, (radius * ppm(depth)).max(2.0), *color);
                    }
                }
                Layer::Ring { at, color, radius, width } => {
                    if let Some((p, depth)) = project(*at) {
                        painter.circle_stroke(p, (radius * ppm(depth)).max(3.0), Stroke::new(*width, *color));
                    }
                }
                Layer::Links { pairs, color, width } => {
                    for (a, b) in pairs {
                        if let (Some((a, _)), Some((b, _))) = (project(*a), project(*b)) {
                            painter.line_segment([a, b], Stroke::new(*width, *color));
                        }
                    }
                }
                Layer::Label { at, text, color } => {
                    if let Some((p, _)) = project(*at) {
                        painter.text(p + Vec2::new(6.0, -6.0), egui::Align2::LEFT_BOTTOM, text, egui::FontId::proportional(12.0), *color);
                    }
                }
            }
        }
        if response.hovered() {
            painter.text(
                rect.left_bottom() + Vec2::new(8.0, -8.0),
                egui::Align2::LEFT_BOTTOM,
                "drag: orbit, right-drag or shift-drag: pan, scroll: zoom, double-click: reset",
                egui::FontId::monospace(12.0),
                ui.visuals().text_color(),
            );
        }
    }
}

/// The bodies through wgpu ([`crate::scene_gpu::paint_bodies`]); the web build draws with glow.
#[cfg(not(target_arch = "wasm32"))]
fn paint_bodies_gpu(ctx: &egui::Context, painter: &egui::Painter, rect: Rect, view: egui::Id, scene: &Scene, camera: &crisp_env::perspective::OrbitCamera) -> bool {
    crate::scene_gpu::paint_bodies(ctx, painter, rect, view, scene, camera)
}

/// The web build draws with glow: always the painter's polygons.
#[cfg(target_arch = "wasm32")]
fn paint_bodies_gpu(_: &egui::Context, _: &egui::Painter, _: Rect, _: egui::Id, _: &Scene, _: &crisp_env::perspective::OrbitCamera) -> bool {
    false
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
