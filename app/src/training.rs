//! The Training tab: a config form, runs on their own named threads (ticked in the page's
//! training task on the web, `WorkbenchApp::runs_tick`), live curves, and pause / resume /
//! stop / checkpoint per run.

use crisp::config::{Method, TrainConfig};
use crisp::history::RunHistory;
use crisp::pip::Parsed;
use crisp::run::{Command, Event, RunOptions, TrainerHandle};
use egui_plot::{Line, Plot};

use crate::WorkbenchApp;

/// The training form (persisted as its config's TOML, so a state saved by an older build, whose
/// config had another layout, is migrated by [`TrainConfig::from_toml`] instead of failing the
/// whole saved state).
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
#[serde(from = "SavedForm", into = "SavedForm")]
pub struct TrainForm {
    /// The configuration the next run starts with.
    pub config: TrainConfig,
    /// The TOML editor's text (every hyperparameter).
    pub toml: String,
}

impl Default for TrainForm {
    fn default() -> Self {
        let config = TrainConfig::default().with(|w| {
            w.budget.epochs = 300;
            w.budget.eval_every = 25;
            w.budget.eval_episodes = 50;
        });
        Self { toml: config.to_toml().unwrap_or_default(), config }
    }
}

/// What the saved state holds of the form: the config as TOML. Any other field (an older
/// build's `config` struct) is ignored.
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
#[serde(default)]
struct SavedForm {
    toml: String,
}

impl From<SavedForm> for TrainForm {
    fn from(saved: SavedForm) -> Self {
        let fallback = TrainForm::default();
        match TrainConfig::from_toml(&saved.toml, &fallback.config) {
            Ok(config) => Self { toml: config.to_toml().unwrap_or_default(), config },
            Err(_) => fallback,
        }
    }
}

impl From<TrainForm> for SavedForm {
    fn from(form: TrainForm) -> Self {
        Self { toml: form.config.to_toml().unwrap_or(form.toml) }
    }
}

/// Where a run is.
#[derive(Clone, Debug, PartialEq)]
pub enum RunStatus {
    /// Training.
    Running,
    /// Paused by the user.
    Paused,
    /// All epochs done.
    Finished,
    /// Stopped by the user.
    Stopped,
    /// Ended with an error, a NaN or a panic.
    Failed(String),
    /// Loaded from a history file; nothing to drive.
    Loaded,
}

/// A run in the Training tab.
pub struct Run {
    /// Its name (unique among this start's runs; threads are `crisp-train-<name>`).
    pub name: String,
    /// Its configuration.
    pub config: TrainConfig,
    /// Metrics and curriculum snapshots so far.
    pub history: RunHistory,
    /// Status.
    pub status: RunStatus,
    /// The latest PIP traces (at the last `D_g` rebuild).
    pub last_pip: Option<Vec<Parsed>>,
    /// The run's demos (for exports of its PIP traces).
    pub demos: Vec<crisp_expert::Episode>,
    /// Drawn in the plots.
    pub visible: bool,
    /// The longest slice of its epochs trained in slices (the web), seconds, and its
    /// phase ([`crisp::trainer::EpochProfile::longest_slice`]).
    pub longest_slice: (f32, &'static str),
    /// Each epoch's longest slice, seconds, in epoch order (the web; empty natively): whether a
    /// long slice comes once (the page compiling code on its first call) or every epoch.
    pub slice_by_epoch: Vec<f32>,
    handle: Option<TrainerHandle>,
}

/// What a run's row in the Training tab's table shows: the view model of one row, computed
/// without egui.
#[derive(Clone, Debug, PartialEq)]
pub struct RunRow {
    /// The name, cut to 24 characters to keep the row inside the panel.
    pub short_name: String,
    /// `epoch/epochs · success s · status`, or the failure.
    pub status: String,
    /// Whether the run failed (the status is drawn as an error).
    pub failed: bool,
    /// Epochs done over epochs configured, in `[0, 1]`.
    pub progress: f32,
}

impl Run {
    /// The row the runs table draws.
    pub fn row(&self) -> RunRow {
        let short_name = if self.name.chars().count() > 24 { self.name.chars().take(23).chain(['…']).collect() } else { self.name.clone() };
        let epoch = self.history.metrics.last().map_or(0, |m| m.epoch);
        let epochs = self.config.budget.epochs;
        let success = self.history.success_curve().last().map_or("-".into(), |p| format!("{:.2}", p[1]));
        let (status, failed) = match &self.status {
            RunStatus::Failed(why) => (format!("failed: {why}"), true),
            s => (format!("{epoch}/{epochs} · success {success} · {}", format!("{s:?}").to_lowercase()), false),
        };
        RunRow { short_name, status, failed, progress: (epoch as f32 / epochs.max(1) as f32).min(1.0) }
    }

    /// A finished run read from a history, with nothing to drive; its configured epochs are
    /// taken as the last one recorded.
    fn loaded(name: String, history: RunHistory) -> Self {
        Self::loaded_with(name, history, None)
    }

    /// A finished run read from a history and, where its folder has one, its `config.toml`
    /// (its task, method and epochs); without one, the default config with the last recorded
    /// epoch.
    fn loaded_with(name: String, history: RunHistory, config: Option<TrainConfig>) -> Self {
        let config = config.unwrap_or_else(|| TrainConfig::default().with(|w| w.budget.epochs = history.metrics.last().map_or(0, |m| m.epoch)));
        Self {
            name,
            config,
            history,
            status: RunStatus::Loaded,
            last_pip: None,
            demos: Vec::new(),
            visible: true,
            longest_slice: (0.0, ""),
            slice_by_epoch: Vec::new(),
            handle: None,
        }
    }

    fn live(&self) -> bool {
        self.handle.is_some() && matches!(self.status, RunStatus::Running | RunStatus::Paused)
    }
}

/// A run read from disk: its history and, where its folder has one, its config.
type LoadedRun = (RunHistory, Option<TrainConfig>);

/// Every run started since the app started.
#[derive(Default)]
pub struct Runs {
    /// The runs, in start order.
    pub list: Vec<Run>,
    error: Option<String>,
    counter: usize,
    show_toml: bool,
    /// A run history file being read off the UI thread: (its name, the history).
    history_open: Option<crate::platform::BackgroundJob<(String, Result<LoadedRun, String>)>>,
}

impl Runs {
    /// Runs still training or paused.
    pub fn running_count(&self) -> usize {
        self.list.iter().filter(|r| r.live()).count()
    }

    /// Names of the runs that can share a primitive.
    pub fn live_names(&self) -> Vec<String> {
        self.list.iter().filter(|r| r.live()).map(|r| r.name.clone()).collect()
    }

    /// The bundled example run (crisp-irl on the maze, see assets/runs/README.md).
    pub(crate) fn load_bundled(&mut self) {
        if let Ok(history) = RunHistory::from_jsonl("bundled run", crate::BUNDLED_MAZE_RUN)
            && !history.metrics.is_empty()
        {
            let mut run = Run::loaded(String::new(), history);
            // It was trained on the maze with exact motion (assets/runs/README.md).
            run.config.task.name = crisp_env::TaskKind::MazeEasy;
            self.list.push(Run { name: format!("example crisp-irl maze-easy seed 0 ({} epochs)", run.config.budget.epochs), ..run });
        }
    }
}

impl WorkbenchApp {
    /// The runs (tests read them).
    pub fn runs(&self) -> &[Run] {
        &self.runs.list
    }

    /// The config the Training tab's form holds (tests read it).
    pub fn train_config(&self) -> &TrainConfig {
        &self.state.train.config
    }

    /// The Training tab's last error.
    pub fn training_error(&self) -> Option<&str> {
        self.runs.error.as_deref()
    }

    /// Starts a run with `config`; returns its name.
    pub fn start_run(&mut self, config: TrainConfig) -> Result<String, String> {
        self.runs.counter += 1;
        // The task leads the name except in the maze, so runs of two tasks read apart.
        let task = if config.task.name == crisp_env::TaskKind::Maze { String::new() } else { format!("{}-", config.task.name) };
        let name = format!("{task}{}-s{}-{}", config.method, config.seed, self.runs.counter);
        let mut config = config;
        if config.task.demos.is_none() {
            // Runs started here use the demos on screen when they came from a file.
            config.task.demos.clone_from(&self.state.demo_path);
        }
        // Checked here so that a bad form is an error at once; the trainer itself (demos,
        // networks, the first PIP parse) is built on the run's thread, and whatever fails there
        // arrives as the run's failure.
        config.validate().map_err(|e| e.to_string())?;
        let options = RunOptions { event_capacity: 256, ..RunOptions::default() };
        let handle = TrainerHandle::build(&name, config.clone(), options).map_err(|e| e.to_string())?;
        self.runs.list.push(Run {
            name: name.clone(),
            config,
            history: RunHistory::default(),
            status: RunStatus::Running,
            last_pip: None,
            longest_slice: (0.0, ""),
            slice_by_epoch: Vec::new(),
            demos: Vec::new(),
            visible: true,
            handle: Some(handle),
        });
        Ok(name)
    }

    /// Sends a command to a run by name.
    pub fn command_run(&mut self, name: &str, command: Command) {
        if let Some(h) = self.runs.list.iter_mut().find(|r| r.name == name).and_then(|r| r.handle.as_mut()) {
            h.send(command);
        }
    }

    /// The method of the run called `name`, if there is one.
    pub(crate) fn runs_method(&self, name: &str) -> Option<Method> {
        self.runs.list.iter().find(|r| r.name == name).map(|r| r.config.method)
    }

    /// Asks a live run for its primitive; false when there is no such run.
    pub(crate) fn runs_request_primitive(&mut self, name: &str) -> bool {
        let Some(run) = self.runs.list.iter_mut().find(|r| r.name == name && r.live()) else { return false };
        if let Some(h) = run.handle.as_mut() {
            h.send(Command::SharePrimitive);
        }
        true
    }

    /// A history file's bytes (dropped on the web).
    pub(crate) fn runs_load_history_bytes(&mut self, name: &str, bytes: &[u8]) {
        let history = RunHistory::from_jsonl(name, &String::from_utf8_lossy(bytes)).map(|h| (h, None));
        self.runs_add_history(name, history);
    }

    /// Opens a run's `history.jsonl` from disk as a finished run, off the UI thread
    /// ([`WorkbenchApp::opening_history`]). A `config.toml` beside it (a `crisp train` folder)
    /// gives the run its task, method and epochs, so its curriculum is drawn on its own task.
    pub fn open_history(&mut self, path: std::path::PathBuf) {
        let job = crate::platform::BackgroundJob::spawn("crisp-open-history", move || {
            let name = path.display().to_string();
            let history = std::fs::read(&path).map_err(|e| format!("{name}: {e}")).and_then(|bytes| RunHistory::from_jsonl(&name, &String::from_utf8_lossy(&bytes)));
            let config = path.parent().filter(|dir| dir.join(crisp::checkpoint::CONFIG).is_file()).map(|dir| crisp::checkpoint::read_config(dir).map_err(|e| e.to_string()));
            let answer = match (history, config) {
                (Ok(h), None) => Ok((h, None)),
                (Ok(h), Some(Ok(c))) => Ok((h, Some(c))),
                (Err(e), _) | (_, Some(Err(e))) => Err(e),
            };
            (name, answer)
        });
        self.runs.history_open = Some(job);
    }

    /// Whether a history file is being read (tests wait for it).
    pub fn opening_history(&self) -> bool {
        self.runs.history_open.is_some()
    }

    fn runs_add_history(&mut self, name: &str, history: Result<LoadedRun, String>) {
        match history {
            Ok((history, config)) => {
                let short = std::path::Path::new(name).parent().and_then(|p| p.file_name()).map_or_else(|| name.to_owned(), |n| n.to_string_lossy().into_owned());
                self.runs.list.push(Run::loaded_with(format!("loaded {short}"), history, config));
                self.notify(format!("opened {name}"), false);
            }
            Err(e) => self.notify(e, true),
        }
    }

    /// One of the page's training tasks (web only; natively each run trains on its thread):
    /// every live run is ticked, a paused one too, so that its commands (resume, stop) arrive,
    /// and the running ones share [`crate::platform::TRAINING_TASK_MS`]. The next frame's
    /// [`Self::runs_logic`] reads what they reported.
    #[cfg(target_arch = "wasm32")]
    pub(crate) fn runs_tick(&mut self) {
        let budget = crate::platform::training_budget(self.runs.running_count());
        for run in self.runs.list.iter_mut().filter(|r| r.live()) {
            if let Some(h) = run.handle.as_mut() {
                h.tick(budget);
            }
        }
    }

    pub(crate) fn runs_logic(&mut self, ctx: &egui::Context) {
        if let Some(job) = &mut self.runs.history_open {
            match job.poll(web_time::Duration::from_millis(12)) {
                Some(answer) => {
                    self.runs.history_open = None;
                    let (name, history) = answer.unwrap_or_else(|e| ("a history file".to_owned(), Err(e)));
                    self.runs_add_history(&name, history);
                }
                None => ctx.request_repaint_after(web_time::Duration::from_millis(30)),
            }
        }
        let mut primitives = Vec::new();
        let mut notes = Vec::new();
        for run in &mut self.runs.list {
            let Some(h) = run.handle.as_mut() else { continue };
            for event in h.drain() {
                match event {
                    Event::Started { demos } => run.demos = demos,
                    Event::Epoch(report) => {
                        run.history.push(&report);
                        if report.profile.longest_slice > 0.0 {
                            run.slice_by_epoch.push(report.profile.longest_slice);
                        }
                        if report.profile.longest_slice > run.longest_slice.0 {
                            run.longest_slice = (report.profile.longest_slice, report.profile.longest_slice_phase);
                        }
                        if let Some(p) = report.pip {
                            run.last_pip = Some(p);
                        }
                    }
                    Event::Checkpointed(dir) => notes.push((format!("{}: checkpoint written to {}", run.name, dir.display()), false)),
                    Event::Primitive(p) => primitives.push((run.name.clone(), p)),
                    Event::Paused => run.status = RunStatus::Paused,
                    Event::Resumed => run.status = RunStatus::Running,
                    Event::Finished { .. } => run.status = RunStatus::Finished,
                    Event::Stopped { .. } => run.status = RunStatus::Stopped,
                    Event::Failed(why) => {
                        notes.push((format!("{} failed: {why}", run.name), true));
                        run.status = RunStatus::Failed(why);
                    }
                }
            }
            if !matches!(run.status, RunStatus::Running | RunStatus::Paused) && h.ended() {
                run.handle = None;
            }
        }
        for (text, error) in notes {
            self.notify(text, error);
        }
        for (name, p) in primitives {
            self.pip_primitive_arrived(&name, p);
        }
        if self.runs.running_count() > 0 {
            ctx.request_repaint_after(web_time::Duration::from_millis(150));
        }
    }

    pub(crate) fn training_ui(&mut self, ui: &mut egui::Ui) {
        egui::Panel::left("train-form").resizable(true).default_size(250.0).show(ui, |ui| {
            egui::ScrollArea::vertical().show(ui, |ui| self.train_form_ui(ui));
        });
        egui::CentralPanel::default().show(ui, |ui| {
            // The table scrolls sideways inside the panel instead of widening it, so the plots
            // below (and their legends) fit the window.
            egui::ScrollArea::horizontal().id_salt("runs-table").max_height(ui.available_height() * 0.3).show(ui, |ui| self.runs_table_ui(ui));
            ui.separator();
            self.compare_ui(ui);
            ui.separator();
            self.curves_ui(ui);
        });
    }

    fn train_form_ui(&mut self, ui: &mut egui::Ui) {
        ui.heading("New run");
        let c = &mut self.state.train.config;
        let mut changed = false;
        egui::Grid::new("train-form-grid").num_columns(2).show(ui, |ui| {
            let l = ui.label("Method");
            egui::ComboBox::from_id_salt("train-method")
                .selected_text(c.method.name())
                .show_ui(ui, |ui| {
                    for m in Method::ALL {
                        changed |= ui.selectable_value(&mut c.method, m, m.name()).changed();
                    }
                })
                .response
                .labelled_by(l.id);
            ui.end_row();
            let mut field = |ui: &mut egui::Ui, name: &str, v: &mut usize, range: std::ops::RangeInclusive<usize>| {
                let l = ui.label(name);
                changed |= ui.add(egui::DragValue::new(v).range(range)).labelled_by(l.id).changed();
                ui.end_row();
            };
            field(ui, "Epochs", &mut c.budget.epochs, 1..=100_000);
            field(ui, "Updates per epoch", &mut c.budget.updates_per_epoch, 1..=1000);
            field(ui, "Batch size", &mut c.budget.batch_size, 1..=8192);
            field(ui, "Evaluate every", &mut c.budget.eval_every, 1..=10_000);
            field(ui, "Eval episodes", &mut c.budget.eval_episodes, 1..=1000);
            field(ui, "PIP period p", &mut c.pip.period, 1..=10_000);
            let l = ui.label("Seed");
            changed |= ui.add(egui::DragValue::new(&mut c.seed)).labelled_by(l.id).changed();
            ui.end_row();
            let l = ui.label("psi");
            changed |= ui.add(egui::DragValue::new(&mut c.regularizer.psi).speed(0.0001).range(0.0..=10.0)).labelled_by(l.id).changed();
            ui.end_row();
        });
        ui.horizontal_wrapped(|ui| {
            ui.label("Presets:");
            if ui.button("CPU").on_hover_text("3x256 relu, batch 256 (the default)").clicked() {
                let keep = (c.method, c.seed, c.budget.epochs);
                *c = TrainConfig::default().with_task(c.task.name).with(|w| {
                    w.method = keep.0;
                    w.seed = keep.1;
                    w.budget.epochs = keep.2;
                });
                changed = true;
            }
            if ui.button("Paper").on_hover_text("3x512 tanh, batch 1024, the task's epochs and psi from the paper").clicked() {
                let keep = (c.method, c.seed);
                *c = TrainConfig::paper().with_task(c.task.name).with(|w| {
                    w.method = keep.0;
                    w.seed = keep.1;
                });
                changed = true;
            }
            if ui
                .button("Authors' protocol")
                .on_hover_text("over the current networks: success at the last step, the low level running all c steps, the BC term summed, the discriminator on replay states, no exploration noise, the 9-value table-top observation")
                .clicked()
            {
                *c = c.clone().authors();
                changed = true;
            }
            if ui.button("Smoke").on_hover_text("tiny networks, 20 epochs: checks that everything runs").clicked() {
                *c = TrainConfig::smoke().with(|w| {
                    w.method = c.method;
                    w.seed = c.seed;
                    w.task.name = c.task.name;
                });
                changed = true;
            }
        });
        if changed {
            self.state.train.toml = self.state.train.config.to_toml().unwrap_or_default();
        }
        if ui.button("Start run").clicked() {
            let config = self.state.train.config.clone();
            match self.start_run(config) {
                Ok(name) => {
                    self.runs.error = None;
                    self.notify(format!("started {name}"), false);
                }
                Err(e) => self.runs.error = Some(e),
            }
        }
        if let Some(e) = &self.runs.error {
            ui.colored_label(ui.visuals().error_fg_color, e);
        }
        ui.separator();
        ui.toggle_value(&mut self.runs.show_toml, "Every hyperparameter (TOML)");
        if self.runs.show_toml {
            ui.add(egui::TextEdit::multiline(&mut self.state.train.toml).code_editor().desired_rows(18).desired_width(f32::INFINITY));
            if ui.button("Apply TOML").clicked() {
                match TrainConfig::from_toml(&self.state.train.toml, &self.state.train.config).and_then(|c| c.validate().map(|()| c)) {
                    Ok(c) => {
                        self.state.train.config = c;
                        self.runs.error = None;
                    }
                    Err(e) => self.runs.error = Some(format!("config: {e}")),
                }
            }
        }
    }

    fn runs_table_ui(&mut self, ui: &mut egui::Ui) {
        ui.heading("Runs");
        if self.runs.list.is_empty() {
            ui.label("No runs yet: start one on the left.");
        }
        let mut commands = Vec::new();
        #[cfg(not(target_arch = "wasm32"))]
        let work_dir = self.state.work_dir.clone();
        egui::Grid::new("runs-grid").striped(true).num_columns(6).show(ui, |ui| {
            for run in &mut self.runs.list {
                ui.checkbox(&mut run.visible, "").on_hover_text("draw in the plots");
                let row = run.row();
                // The full name is on hover.
                ui.monospace(row.short_name).on_hover_text(&run.name);
                if row.failed {
                    ui.colored_label(ui.visuals().error_fg_color, row.status);
                } else {
                    ui.label(row.status);
                }
                ui.add(egui::ProgressBar::new(row.progress).desired_width(40.0));
                ui.horizontal(|ui| {
                    if run.live() {
                        if run.status == RunStatus::Paused {
                            if ui.button("Resume").clicked() {
                                commands.push((run.name.clone(), Command::Resume));
                            }
                        } else if ui.button("Pause").clicked() {
                            commands.push((run.name.clone(), Command::Pause));
                        }
                        if ui.button("Stop").clicked() {
                            commands.push((run.name.clone(), Command::Stop));
                        }
                        #[cfg(not(target_arch = "wasm32"))]
                        if ui.button("Save").on_hover_text(format!("checkpoint: write the whole run to {}", work_dir.join(&run.name).display())).clicked() {
                            commands.push((run.name.clone(), Command::Checkpoint(work_dir.join(&run.name))));
                        }
                    }
                });
                ui.end_row();
            }
        });
        for (name, c) in commands {
            self.command_run(&name, c);
        }
    }

    fn curves_ui(&mut self, ui: &mut egui::Ui) {
        let visible: Vec<&Run> = self.runs.list.iter().filter(|r| r.visible).collect();
        let h = ((ui.available_height() - 60.0) / 3.0).max(120.0);
        ui.label("Test success (deterministic, held-out layouts)");
        let success = Plot::new("success-plot").include_y(0.0).include_y(1.0);
        metric_plot(ui, success, h, &visible, |m| m.test_success);
        ui.columns(2, |cols| {
            cols[0].label("Low-level critic loss");
            metric_plot(&mut cols[0], Plot::new("loss-plot"), h, &visible, |m| Some(m.low.critic));
            cols[1].label("Throughput: env steps/s");
            metric_plot(&mut cols[1], Plot::new("throughput-plot"), h, &visible, |m| Some(m.env_steps_per_s));
        });
        ui.label("Updates/s");
        metric_plot(ui, Plot::new("updates-plot"), h, &visible, |m| Some(m.updates_per_s));
    }
}

/// The largest of 1, 2 or 5 times a power of ten that is at most `x` (> 0).
fn step_at_most(x: f64) -> f64 {
    let p = 10f64.powf(x.log10().floor());
    let m = x / p;
    if m >= 5.0 {
        5.0 * p
    } else if m >= 2.0 {
        2.0 * p
    } else {
        p
    }
}

/// Every plot's grid: labelled marks at a 1-2-5 step at most half the visible range, so each
/// axis has at least two labelled ticks however short its range (`egui_plot`'s default tenfold
/// steps can leave a short axis one), with finer and coarser unlabelled lines.
// By value: egui_plot calls a grid spacer with its input.
#[allow(clippy::needless_pass_by_value)]
pub(crate) fn ticks(input: egui_plot::GridInput) -> Vec<egui_plot::GridMark> {
    let (lo, hi) = (input.bounds.0.min(input.bounds.1), input.bounds.0.max(input.bounds.1));
    let range = hi - lo;
    if !(range.is_finite() && range > 0.0) {
        return Vec::new();
    }
    let label = step_at_most(range / 2.0);
    let mut marks: Vec<egui_plot::GridMark> = Vec::new();
    for step in [label / 5.0, label, label * 10.0] {
        let first = (lo / step).ceil() as i64;
        let last = (hi / step).floor() as i64;
        for k in first..=last.min(first + 1000) {
            let value = k as f64 * step;
            // A coarser step's mark replaces a finer one at the same value.
            marks.retain(|m| (m.value - value).abs() > 1e-9 * step);
            marks.push(egui_plot::GridMark { value, step_size: step });
        }
    }
    marks.sort_by(|a, b| a.value.total_cmp(&b.value));
    marks
}

/// A tick's text: as many decimals as its step needs (`egui_plot`'s own rounding drops one at
/// steps of 5 x 10^k, writing 0.5 as "0").
fn tick_text(mark: egui_plot::GridMark, _range: &std::ops::RangeInclusive<f64>) -> String {
    let decimals = (-mark.step_size.log10()).ceil().clamp(0.0, 8.0) as usize;
    format!("{:.*}", decimals, mark.value)
}

/// A plot with [`ticks`] on both axes and their labels written by [`tick_text`].
pub(crate) fn ticked(plot: Plot<'_>) -> Plot<'_> {
    plot.x_grid_spacer(ticks).y_grid_spacer(ticks).x_axis_formatter(tick_text).y_axis_formatter(tick_text)
}

/// A legend drawn as one wrapped row of swatches above a plot, so it covers none of the data
/// (`egui_plot`'s own legend sits inside the plot's frame); entries in the order given.
pub(crate) fn legend_above(ui: &mut egui::Ui, entries: &[(String, egui::Color32)]) {
    ui.horizontal_wrapped(|ui| {
        ui.spacing_mut().item_spacing.x = 4.0;
        for (name, color) in entries {
            let (rect, _) = ui.allocate_exact_size(egui::vec2(14.0, 4.0), egui::Sense::hover());
            ui.painter().rect_filled(rect, 1.0, *color);
            ui.small(name);
            ui.add_space(6.0);
        }
    });
}

/// The colour of the `i`-th run in the training plots.
fn run_color(i: usize) -> egui::Color32 {
    let [r, g, b] = crisp_record::figure::SERIES_RGB[i % crisp_record::figure::SERIES_RGB.len()];
    egui::Color32::from_rgb(r, g, b)
}

/// One line per run of a per-epoch metric, `height` points tall, its legend above it (runs as
/// started).
fn metric_plot(ui: &mut egui::Ui, plot: Plot<'_>, height: f32, runs: &[&Run], value: impl Fn(&crisp::trainer::EpochMetrics) -> Option<f32>) {
    legend_above(ui, &runs.iter().enumerate().map(|(i, r)| (r.name.clone(), run_color(i))).collect::<Vec<_>>());
    ticked(plot).height(height).width(ui.available_width()).x_axis_label("epoch").show(ui, |p| {
        for (i, r) in runs.iter().enumerate() {
            p.line(Line::new(r.name.clone(), r.history.curve(&value)).color(run_color(i)));
        }
    });
}

#[cfg(test)]
mod form_tests {
    use super::*;

    #[test]
    fn tick_labels_keep_the_decimals_their_step_needs() {
        let at = |value: f64, step_size: f64| tick_text(egui_plot::GridMark { value, step_size }, &(0.0..=1.0));
        assert_eq!(at(0.5, 0.5), "0.5");
        assert_eq!(at(0.2, 0.2), "0.2");
        assert_eq!(at(0.05, 0.05), "0.05");
        assert_eq!(at(300.0, 100.0), "300");
        assert_eq!(at(250.0, 50.0), "250");
    }

    #[test]
    fn every_range_gets_at_least_two_labelled_ticks_inside_it() {
        for (lo, hi) in [(0.0, 1.0), (0.0213, 0.0891), (-3.0, 410.0), (0.49, 0.51), (1e5, 1.8e5), (0.0, 0.05)] {
            let marks = ticks(egui_plot::GridInput { bounds: (lo, hi), base_step_size: (hi - lo) / 100.0 });
            let label = step_at_most((hi - lo) / 2.0);
            let labelled = marks.iter().filter(|m| m.step_size >= label).count();
            assert!(labelled >= 2, "[{lo}, {hi}]: {marks:?}");
            assert!(marks.iter().all(|m| m.value >= lo - 1e-9 && m.value <= hi + 1e-9), "[{lo}, {hi}]");
            assert!(marks.windows(2).all(|w| w[0].value < w[1].value), "sorted, no duplicates");
        }
        assert!(ticks(egui_plot::GridInput { bounds: (1.0, 1.0), base_step_size: 1.0 }).is_empty());
        assert_eq!(step_at_most(0.034), 0.02);
        assert_eq!(step_at_most(7.0), 5.0);
    }

    #[test]
    fn a_saved_form_reads_back_and_an_older_layout_is_migrated() {
        let form = TrainForm::default();
        let json = serde_json::to_string(&form).expect("encodes");
        let back: TrainForm = serde_json::from_str(&json).expect("decodes");
        assert_eq!(back.config, form.config);
        // An older build saved the config struct beside a version-1 TOML text.
        let old = r#"{"config": {"epochs": 300, "psi": 0.5}, "toml": "psi = 0.5\nepochs = 40\n"}"#;
        let migrated: TrainForm = serde_json::from_str(old).expect("an older form still loads");
        assert_eq!((migrated.config.regularizer.psi, migrated.config.budget.epochs), (0.5, 40));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_run_row_shows_progress_success_and_status_and_cuts_long_names() {
        let history = RunHistory::from_jsonl("bundled run", crate::BUNDLED_MAZE_RUN).expect("the bundled history");
        let last = history.metrics.last().expect("rows").epoch;
        let success = history.success_curve().last().map(|p| p[1]).expect("evaluated");
        let run = Run::loaded("a-run-whose-name-is-far-too-long-to-show".into(), history);
        let row = run.row();
        assert_eq!(row.short_name.chars().count(), 24);
        assert!(row.short_name.ends_with('…') && row.short_name.starts_with("a-run-whose-name-is-far"), "{}", row.short_name);
        assert_eq!(row.status, format!("{last}/{last} · success {success:.2} · loaded"));
        assert!(!row.failed);
        assert!((row.progress - 1.0).abs() < f32::EPSILON);

        let mut failed = Run::loaded("short".into(), RunHistory::default());
        failed.status = RunStatus::Failed("diverged".into());
        let row = failed.row();
        assert_eq!((row.short_name.as_str(), row.status.as_str(), row.failed, row.progress), ("short", "failed: diverged", true, 0.0));
        failed.status = RunStatus::Running;
        assert_eq!(failed.row().status, "0/0 · success - · running");
    }
}
