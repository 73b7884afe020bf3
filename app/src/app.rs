//! The application: persisted settings, runtime state, the tab bar and the status bar. Each
//! panel lives in its own module as `impl WorkbenchApp` blocks.

use std::collections::VecDeque;
use std::path::PathBuf;

use crisp_env::{Env, TaskKind};

use crate::curriculum::CurriculumPanel;
use crate::demos::DemosPanel;
use crate::pip_view::{PipPanel, PipSettings};
use crate::scene_view::SceneView;
use crate::training::{Runs, TrainForm};

/// The panels of the central area.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Tab {
    /// The task scene with the selected demo.
    Scene,
    /// The PIP stepper.
    Pip,
    /// The curriculum viewer.
    Curriculum,
    /// Training runs and their curves.
    Training,
}

impl Tab {
    /// All tabs, in the bar's order.
    pub const ALL: [Tab; 4] = [Tab::Scene, Tab::Pip, Tab::Curriculum, Tab::Training];

    /// The tab's name in flags and URL queries (`--tab pip`, `?tab=pip`).
    pub fn name(self) -> &'static str {
        match self {
            Tab::Scene => "scene",
            Tab::Pip => "pip",
            Tab::Curriculum => "curriculum",
            Tab::Training => "training",
        }
    }

    /// The tab's label (tests find tabs by it).
    pub fn label(self) -> &'static str {
        match self {
            Tab::Scene => "Scene",
            Tab::Pip => "PIP stepper",
            Tab::Curriculum => "Curriculum",
            Tab::Training => "Training",
        }
    }
}

impl std::str::FromStr for Tab {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Tab::ALL.into_iter().find(|t| t.name() == s).ok_or_else(|| format!("tab: unknown tab `{s}` (known: {})", Tab::ALL.map(Tab::name).join(", ")))
    }
}

/// What persists from one start of the app to the next (eframe storage).
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct AppState {
    /// The open tab.
    pub tab: Tab,
    /// The task of the demos and scenes.
    pub task: TaskKind,
    /// The layout shown when no demo is selected.
    pub layout: u64,
    /// The selected demo, if any.
    pub selected_demo: Option<usize>,
    /// The demo file last opened from disk (native only); `None` means the bundled demos.
    pub demo_path: Option<PathBuf>,
    /// Files opened recently (demos, policies, run histories).
    pub recent: Vec<PathBuf>,
    /// PIP stepper settings.
    pub pip: PipSettings,
    /// The training form.
    pub train: TrainForm,
    /// Where runs started here write checkpoints, and where exports go (native).
    pub work_dir: PathBuf,
    /// How the Export menu's figures are made.
    pub figure: crate::export::FigureSettings,
}

impl Default for AppState {
    fn default() -> Self {
        Self {
            tab: Tab::Scene,
            task: TaskKind::Maze,
            layout: 0,
            selected_demo: Some(0),
            demo_path: None,
            recent: Vec::new(),
            pip: PipSettings::default(),
            train: TrainForm::default(),
            work_dir: PathBuf::from("workbench-output"),
            figure: crate::export::FigureSettings::default(),
        }
    }
}

impl AppState {
    /// Remembers a file in the recent list (most recent first, at most 8).
    pub fn remember(&mut self, path: PathBuf) {
        self.recent.retain(|p| p != &path);
        self.recent.insert(0, path);
        self.recent.truncate(8);
    }
}

/// Frames at start left out of the frame-time statistics (the status bar's mean and max, the
/// longest frame): they lay out fonts, upload textures and build the first scene.
pub const WARM_UP_FRAMES: u64 = 10;

/// The first second is left out of the frame-time statistics too, however many frames it
/// holds (a browser draws many cheap frames while the first scene is still being built).
pub const WARM_UP: web_time::Duration = web_time::Duration::from_secs(1);

/// The workbench.
pub struct WorkbenchApp {
    pub(crate) state: AppState,
    pub(crate) demos: DemosPanel,
    /// The environment the Scene tab resets to demo states.
    pub(crate) env: Box<dyn Env>,
    /// The step of the selected demo drawn in the Scene tab.
    pub(crate) frame: usize,
    pub(crate) scene_view: SceneView,
    pub(crate) pip: PipPanel,
    pub(crate) curriculum: CurriculumPanel,
    pub(crate) runs: Runs,
    /// The Training tab's comparison of a results folder.
    pub compare: crate::compare::ComparePanel,
    /// Messages for the status bar (exports written, errors of actions).
    pub(crate) notices: VecDeque<(String, bool)>,
    /// CPU time of the last frames' `ui` + `logic`, in ms.
    pub(crate) frame_ms: VecDeque<f32>,
    /// A screenshot requested for a PNG export, delivered by the integration.
    pub(crate) screenshot: crate::export::ScreenshotSlot,
    /// `--screenshot PATH`: save the window after some frames, then close (native).
    pub(crate) autoshot: Option<(std::path::PathBuf, web_time::Instant, bool)>,
    /// Show frame times in the status bar (image snapshots turn it off: it changes each run).
    pub(crate) show_frame_time: bool,
    /// Frames drawn since start.
    pub(crate) frames_seen: u64,
    /// The longest frame's CPU time after the warm-up ([`WARM_UP_FRAMES`], [`WARM_UP`]), ms.
    pub(crate) longest_frame_ms: f32,
    /// The longest parts of a frame after the warm-up, ms: `logic` (reading the runs' reports, a
    /// PIP parse's or a demo generation's slice) and `ui` (layout and painting into shapes).
    pub(crate) longest_logic_ms: f32,
    pub(crate) longest_ui_ms: f32,
    /// When the app started (the warm-up's clock).
    pub(crate) started: web_time::Instant,
    screenshot_run: bool,
    /// When this frame's `logic()` began.
    frame_start: web_time::Instant,
    /// `--frame-times`: every frame after the warm-up, written when the screenshot run quits.
    pub(crate) frame_log: Option<crate::frame_log::FrameLog>,
}

impl WorkbenchApp {
    /// Starts the workbench, restoring persisted state where there is some.
    pub fn new(cc: &eframe::CreationContext<'_>) -> Self {
        let state: AppState = cc.storage.and_then(|s| eframe::get_value(s, eframe::APP_KEY)).unwrap_or_default();
        Self::with_state(state)
    }

    /// Starts the workbench from a given state (tests and the web use this).
    pub fn with_state(state: AppState) -> Self {
        let env = state.task.make();
        let mut app = Self {
            demos: DemosPanel::default(),
            env,
            frame: 0,
            scene_view: SceneView::for_task(state.task),
            pip: PipPanel::new(state.task),
            curriculum: CurriculumPanel::default(),
            runs: Runs::default(),
            compare: crate::compare::ComparePanel::default(),
            notices: VecDeque::new(),
            frame_ms: VecDeque::new(),
            screenshot: crate::export::ScreenshotSlot::default(),
            autoshot: None,
            show_frame_time: true,
            frames_seen: 0,
            longest_frame_ms: 0.0,
            longest_logic_ms: 0.0,
            longest_ui_ms: 0.0,
            started: web_time::Instant::now(),
            screenshot_run: false,
            frame_start: web_time::Instant::now(),
            frame_log: None,
            state,
        };
        app.open_initial_demos();
        app.runs.load_bundled();
        if crate::bundled_primitive(app.state.task).is_none() && app.state.pip.primitive == crate::pip_view::PrimitiveChoice::Bundled {
            app.state.pip.primitive = crate::pip_view::PrimitiveChoice::HandMade;
        }
        app.pip_restore_primitive();
        app
    }

    /// Saves the window as PNG at `path` after `delay`, then closes the window (the
    /// `--screenshot` flag; the Xvfb test and `scripts/screenshots.sh` use it).
    pub fn screenshot_and_quit(&mut self, path: std::path::PathBuf, delay: web_time::Duration) {
        self.autoshot = Some((path, web_time::Instant::now() + delay, false));
        self.screenshot_run = true;
    }

    /// Records every frame's CPU time and the time between frame starts after the warm-up, and
    /// writes their percentiles to `path` when the `--screenshot` run quits (`--frame-times`).
    /// The app then repaints back to back.
    pub fn log_frames(&mut self, path: std::path::PathBuf) {
        self.frame_log = Some(crate::frame_log::FrameLog::new(path));
    }

    /// Opens the Scene tab's, the PIP stepper's and the curriculum's scenes in `view`.
    pub fn set_view(&mut self, view: crate::scene_view::ViewChoice) {
        view.apply(&mut self.scene_view);
        for side in &mut self.pip.sides {
            view.apply(side.view_mut());
        }
        self.curriculum.set_view(view);
    }

    /// Switches the workbench to another task: the Scene environment and view, the PIP stepper
    /// (with a primitive that fits the task) and the training form follow. Loads no demos.
    pub fn set_task(&mut self, task: TaskKind) {
        self.state.task = task;
        self.env = task.make();
        self.scene_view = SceneView::for_task(task);
        let pending = self.pip.pending_steps;
        self.pip = PipPanel::new(task);
        self.pip.pending_steps = pending;
        if crate::bundled_primitive(task).is_none() && self.state.pip.primitive == crate::pip_view::PrimitiveChoice::Bundled {
            self.state.pip.primitive = crate::pip_view::PrimitiveChoice::HandMade;
        }
        // The task's PIP reach budget (paper-settings.md: 15; the rope's 5).
        self.state.pip.reach_budget = crisp::config::TrainConfig::default().with_task(task).pip.reach_budget;
        self.pip_restore_primitive();
        let form = &mut self.state.train;
        let epochs = form.config.budget.epochs;
        form.config = form.config.clone().with_task(task);
        form.config.budget.epochs = epochs;
        form.toml = form.config.to_toml().unwrap_or_default();
    }

    /// The task the workbench is on.
    pub fn task(&self) -> TaskKind {
        self.state.task
    }

    /// Shows or hides the frame time in the status bar.
    pub fn set_show_frame_time(&mut self, show: bool) {
        self.show_frame_time = show;
    }

    /// Takes `n` PIP steps once the stepper has parsed its demo (`--pip-steps`).
    pub fn queue_pip_steps(&mut self, n: usize) {
        self.pip.pending_steps = n;
    }

    /// Shows the second PIP variant side by side.
    pub fn set_pip_compare(&mut self, compare: bool) {
        self.state.pip.compare = compare;
    }

    /// Opens a tab.
    pub fn open_tab(&mut self, tab: Tab) {
        self.state.tab = tab;
    }

    /// The persisted state.
    pub fn state(&self) -> &AppState {
        &self.state
    }

    /// Shows a message in the status bar (`error` colours it).
    pub(crate) fn notify(&mut self, text: impl Into<String>, error: bool) {
        self.notices.push_back((text.into(), error));
        while self.notices.len() > 4 {
            self.notices.pop_front();
        }
    }

    /// The last status message.
    pub fn last_notice(&self) -> Option<&str> {
        self.notices.back().map(|(t, _)| t.as_str())
    }

    fn tab_bar(&mut self, ui: &mut egui::Ui) {
        ui.horizontal(|ui| {
            ui.strong("CRISP Workbench");
            ui.separator();
            for tab in Tab::ALL {
                if ui.selectable_label(self.state.tab == tab, tab.label()).clicked() {
                    self.state.tab = tab;
                }
            }
            ui.separator();
            self.export_menu(ui);
        });
    }

    fn status_bar(&mut self, ui: &mut egui::Ui) {
        ui.horizontal(|ui| {
            let n = self.frame_ms.len().max(1) as f32;
            let mean = self.frame_ms.iter().sum::<f32>() / n;
            let max = self.frame_ms.iter().copied().fold(0.0, f32::max);
            if self.show_frame_time && self.frame_ms.is_empty() {
                ui.monospace("frame times after the first second")
                    .on_hover_text("CPU time of logic + ui per frame, last 120 frames, counted once the first second (fonts, textures, the first scene) is over");
                ui.separator();
            } else if self.show_frame_time {
                ui.monospace(format!("frame {mean:.1} ms (max {max:.1})")).on_hover_text("CPU time of logic + ui per frame, last 120 frames, after the first second");
                ui.separator();
            }
            let running = self.runs.running_count();
            ui.label(format!("{running} run(s) training"));
            if let Some((text, error)) = self.notices.back() {
                ui.separator();
                if *error {
                    ui.colored_label(ui.visuals().error_fg_color, text);
                } else {
                    ui.label(text);
                }
            }
        });
    }
}

impl eframe::App for WorkbenchApp {
    fn logic(&mut self, ctx: &egui::Context, _frame: &mut eframe::Frame) {
        let t0 = web_time::Instant::now();
        self.frame_start = t0;
        self.handle_dropped_files(ctx);
        self.demos_logic(ctx);
        self.runs_logic(ctx);
        self.compare.logic(ctx);
        self.pip_logic(ctx);
        self.export_logic(ctx);
        let ms = t0.elapsed().as_secs_f32() * 1e3;
        self.record_frame_time(ms, true);
        if !self.warming_up() {
            self.longest_logic_ms = self.longest_logic_ms.max(ms);
        }
    }

    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        let t0 = web_time::Instant::now();
        egui::Panel::top("tabs").show(ui, |ui| self.tab_bar(ui));
        egui::Panel::bottom("status").show(ui, |ui| self.status_bar(ui));
        egui::Panel::left("demos").resizable(true).default_size(310.0).show(ui, |ui| self.demos_ui(ui));
        egui::CentralPanel::default_margins().show(ui, |ui| match self.state.tab {
            Tab::Scene => self.scene_ui(ui),
            Tab::Pip => self.pip_ui(ui),
            Tab::Curriculum => self.curriculum_ui(ui),
            Tab::Training => self.training_ui(ui),
        });
        let ms = t0.elapsed().as_secs_f32() * 1e3;
        self.record_frame_time(ms, false);
        self.frames_seen += 1;
        let warming_up = self.warming_up();
        if let (Some(log), Some(&cpu)) = (&mut self.frame_log, self.frame_ms.back()) {
            log.frame(self.frame_start, cpu, warming_up);
        }
        if self.frame_log.is_some() {
            // Frames back to back, as while a person orbits a view or scrubs a slider: the
            // intervals then say how fast the app can draw, not how often it chose to.
            ui.ctx().request_repaint();
        }
        if self.warming_up() {
            // The statistics start after the warm-up.
            self.frame_ms.clear();
        } else {
            self.longest_frame_ms = self.longest_frame_ms.max(self.frame_ms.back().copied().unwrap_or(0.0));
            self.longest_ui_ms = self.longest_ui_ms.max(ms);
        }
    }

    #[cfg(target_arch = "wasm32")]
    fn as_any_mut(&mut self) -> Option<&mut dyn std::any::Any> {
        Some(&mut *self)
    }

    fn save(&mut self, storage: &mut dyn eframe::Storage) {
        // A `--screenshot` run starts from defaults; it must not overwrite the user's settings.
        if self.autoshot.is_some() || self.screenshot_run {
            return;
        }
        eframe::set_value(storage, eframe::APP_KEY, &self.state);
    }
}

impl WorkbenchApp {
    /// Adds this part's time to the current frame's (`start` begins a new frame).
    fn record_frame_time(&mut self, ms: f32, start: bool) {
        if start || self.frame_ms.is_empty() {
            self.frame_ms.push_back(ms);
        } else if let Some(last) = self.frame_ms.back_mut() {
            *last += ms;
        }
        while self.frame_ms.len() > 120 {
            self.frame_ms.pop_front();
        }
    }

    /// Whether the frame-time statistics are still waiting out the warm-up.
    pub fn warming_up(&self) -> bool {
        self.frames_seen <= WARM_UP_FRAMES || self.started.elapsed() < WARM_UP
    }

    /// Frame CPU times (ms) of the last frames after the warm-up, oldest first.
    pub fn frame_times(&self) -> impl Iterator<Item = f32> + '_ {
        self.frame_ms.iter().copied()
    }
}
