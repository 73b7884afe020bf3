//! The application: persisted state, runtime state, and the panels.

use std::path::PathBuf;
use std::sync::Arc;

use crisp_env::maze::MazeEnv;
use crisp_env::{Env, Scene, Split};
use crisp_expert::DemoSet;

use crate::scene_view::{self, Overlay};

/// What persists between sessions (eframe storage).
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct AppState {
    /// The layout shown when no demo is selected.
    pub layout: u64,
    /// The selected demo, if any.
    pub selected_demo: Option<usize>,
    /// The demo file last opened from disk (native only); `None` means the bundled demos.
    pub demo_path: Option<PathBuf>,
}

impl Default for AppState {
    fn default() -> Self {
        Self { layout: 0, selected_demo: Some(0), demo_path: None }
    }
}

/// Where the loaded demos came from.
#[derive(Clone, Debug)]
enum DemoSource {
    Bundled,
    File(String),
}

/// The workbench.
pub struct WorkbenchApp {
    state: AppState,
    demos: Option<Arc<DemoSet>>,
    source: DemoSource,
    load_error: Option<String>,
    env: MazeEnv,
    /// The step of the selected demo whose state is drawn.
    frame: usize,
    #[cfg_attr(target_arch = "wasm32", allow(dead_code))]
    path_input: String,
}

impl WorkbenchApp {
    /// Starts the workbench, restoring persisted state where there is some.
    pub fn new(cc: &eframe::CreationContext<'_>) -> Self {
        let state: AppState = cc.storage.and_then(|s| eframe::get_value(s, eframe::APP_KEY)).unwrap_or_default();
        Self::with_state(state)
    }

    /// Starts the workbench from a given state (used by tests and the web).
    pub fn with_state(state: AppState) -> Self {
        let mut app = Self {
            path_input: state.demo_path.as_ref().map(|p| p.display().to_string()).unwrap_or_default(),
            state,
            demos: None,
            source: DemoSource::Bundled,
            load_error: None,
            env: MazeEnv::new(),
            frame: 0,
        };
        if let Some(path) = app.state.demo_path.clone() {
            app.load_path(path);
        }
        if app.demos.is_none() {
            // Nothing loaded (no saved file, or it failed): start on the bundled demos, and
            // keep showing why the saved file did not load.
            let error = app.load_error.take();
            app.state.demo_path = None;
            app.load_bytes("bundled maze.npz", crate::BUNDLED_MAZE_DEMOS, DemoSource::Bundled);
            app.load_error = error.or(app.load_error.take());
        }
        app
    }

    /// The loaded demos, if any.
    pub fn demos(&self) -> Option<&DemoSet> {
        self.demos.as_deref()
    }

    /// The last load error, if the last load failed.
    pub fn load_error(&self) -> Option<&str> {
        self.load_error.as_deref()
    }

    /// The persisted state.
    pub fn state(&self) -> &AppState {
        &self.state
    }

    fn load_bytes(&mut self, name: &str, bytes: &[u8], source: DemoSource) {
        match DemoSet::from_npz_bytes(name, bytes, Some(self.env.spec())) {
            Ok(demos) => {
                self.demos = Some(Arc::new(demos));
                self.source = source;
                self.load_error = None;
                self.select_demo(self.state.selected_demo.filter(|&i| i < self.demos.as_ref().map_or(0, |d| d.episodes.len())).or(Some(0)));
            }
            // The app lives on with what it had; the error is shown in the panel.
            Err(e) => self.load_error = Some(e.to_string()),
        }
    }

    fn load_path(&mut self, path: PathBuf) {
        match std::fs::read(&path) {
            Ok(bytes) => {
                let name = path.display().to_string();
                self.load_bytes(&name, &bytes, DemoSource::File(name.clone()));
                if self.load_error.is_none() {
                    self.state.demo_path = Some(path);
                }
            }
            Err(e) => self.load_error = Some(format!("{}: {e}", path.display())),
        }
    }

    fn select_demo(&mut self, index: Option<usize>) {
        self.state.selected_demo = index;
        self.frame = 0;
        if let Some(e) = index.and_then(|i| self.demos.as_ref()?.episodes.get(i)) {
            self.state.layout = e.layout;
        }
    }

    fn selected(&self) -> Option<&crisp_expert::Episode> {
        self.demos.as_ref()?.episodes.get(self.state.selected_demo?).filter(|e| e.layout == self.state.layout)
    }

    /// The scene to draw: the selected demo's state at the current frame, else the layout's
    /// initial state.
    fn scene(&mut self) -> Scene {
        let state = self.selected().map(|e| {
            let t = self.frame.min(e.len());
            (e.observations[t].clone(), e.desired_goals[t].clone())
        });
        match state {
            Some((obs, goal)) if self.env.reset_to_state(&obs, &goal).is_ok() => {}
            _ => {
                self.env.reset(self.state.layout);
            }
        }
        self.env.scene()
    }

    fn handle_dropped_files(&mut self, ctx: &egui::Context) {
        let dropped = ctx.input(|i| i.raw.dropped_files.clone());
        for file in dropped {
            // Native: read the bytes the integration hands us. (The web reads dropped files
            // asynchronously; that path arrives with the web build.)
            #[cfg(not(target_arch = "wasm32"))]
            {
                let name = file.path().display().to_string();
                match file.bytes() {
                    Ok(bytes) => {
                        self.load_bytes(&name, &bytes, DemoSource::File(name.clone()));
                        if self.load_error.is_none() {
                            self.state.demo_path = Some(file.path().to_path_buf());
                        }
                    }
                    Err(e) => self.load_error = Some(format!("{name}: {e}")),
                }
            }
            #[cfg(target_arch = "wasm32")]
            {
                self.load_error = Some(format!("{}: dropping files is not supported on the web yet", file.path().display()));
            }
        }
    }

    fn demos_ui(&mut self, ui: &mut egui::Ui) {
        ui.heading("Demos");
        let source = match &self.source {
            DemoSource::Bundled => "bundled assets/demos/maze.npz".to_owned(),
            DemoSource::File(name) => name.clone(),
        };
        ui.label(format!("Source: {source}"));
        if let Some(d) = &self.demos {
            ui.label(format!("{} demos of `{}` (generator {}, seed {})", d.episodes.len(), d.task, d.generator, d.generator_seed));
        }
        #[cfg(not(target_arch = "wasm32"))]
        ui.horizontal(|ui| {
            ui.add(egui::TextEdit::singleline(&mut self.path_input).hint_text("path/to/demos.npz").desired_width(170.0));
            if ui.button("Open").clicked() && !self.path_input.trim().is_empty() {
                self.load_path(PathBuf::from(self.path_input.trim()));
            }
        });
        if ui.button("Bundled demos").clicked() {
            self.state.demo_path = None;
            self.load_bytes("bundled maze.npz", crate::BUNDLED_MAZE_DEMOS, DemoSource::Bundled);
        }
        ui.small("Or drop an .npz demo file onto the window.");
        if let Some(err) = &self.load_error {
            ui.colored_label(ui.visuals().error_fg_color, format!("Could not load: {err}"));
        }
        ui.separator();

        ui.horizontal(|ui| {
            let label = ui.label("Layout");
            let mut layout = self.state.layout;
            if ui.add(egui::DragValue::new(&mut layout).range(0..=299)).labelled_by(label.id).changed() {
                self.state.layout = layout;
                self.frame = 0;
            }
            let split = Split::of(self.state.layout).map_or("-", |s| match s {
                Split::Train => "train",
                Split::Test => "test",
                Split::Validation => "validation",
            });
            ui.label(format!("({split})"));
        });
        ui.separator();

        let Some(demos) = self.demos.clone() else {
            return;
        };
        let mut clicked = None;
        egui::ScrollArea::vertical().auto_shrink([false, false]).show(ui, |ui| {
            for (i, e) in demos.episodes.iter().enumerate() {
                let selected = self.state.selected_demo == Some(i) && e.layout == self.state.layout;
                let text = format!("demo {i:>3}  layout {:>3}  {:>3} steps", e.layout, e.len());
                if ui.add(egui::Button::selectable(selected, egui::RichText::new(text).monospace())).clicked() {
                    clicked = Some(i);
                }
            }
        });
        if let Some(i) = clicked {
            self.select_demo(Some(i));
        }
    }

    fn scene_ui(&mut self, ui: &mut egui::Ui) {
        let selected = self.selected().map(|e| (e.len(), e.achieved_goals.iter().map(|g| [g[0], g[1]]).collect::<Vec<_>>()));
        if let Some((len, _)) = &selected {
            ui.add(egui::Slider::new(&mut self.frame, 0..=*len).text("Step"));
        } else {
            ui.label("No demo on this layout: showing its start and goal.");
        }
        let scene = self.scene();
        let overlay = Overlay {
            path: selected.map(|(_, p)| p).unwrap_or_default(),
            start: self.env.config().cell_center(crisp_env::maze::MazeLayout::generate(self.state.layout).start),
        };
        scene_view::top_down(ui, &scene, &overlay);
    }
}

impl eframe::App for WorkbenchApp {
    fn logic(&mut self, ctx: &egui::Context, _frame: &mut eframe::Frame) {
        self.handle_dropped_files(ctx);
    }

    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        egui::Panel::left("demos").resizable(true).default_size(300.0).show(ui, |ui| self.demos_ui(ui));
        egui::CentralPanel::default_margins().show(ui, |ui| self.scene_ui(ui));
    }

    fn save(&mut self, storage: &mut dyn eframe::Storage) {
        eframe::set_value(storage, eframe::APP_KEY, &self.state);
    }
}
