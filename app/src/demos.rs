//! The demos panel (open, drop, generate, list) and the Scene tab.

use std::path::PathBuf;
use std::sync::Arc;

use crisp_env::{Scene, Split, TaskKind};
use crisp_expert::{DemoSet, Episode};

use crate::WorkbenchApp;
use crate::platform::BackgroundJob;
use crate::scene_view::{Layer, colors, xyz};

/// Where the loaded demos came from.
#[derive(Clone, Debug, Default)]
pub enum DemoSource {
    /// The task's `assets/demos/<task>.npz`, compiled in.
    #[default]
    Bundled,
    /// A file (its path or dropped name).
    File(String),
    /// Generated in the workbench.
    Generated { seed: u64 },
}

impl DemoSource {
    /// Where the demos came from, as the panel says it.
    pub fn describe(&self, task: TaskKind) -> String {
        match self {
            DemoSource::Bundled => format!("bundled assets/demos/{task}.npz"),
            DemoSource::File(name) => name.clone(),
            DemoSource::Generated { seed } => format!("generated here (seed {seed})"),
        }
    }
}

/// Demo generation in progress: on its own thread natively (in parallel, as
/// [`crisp_expert::generate`]), in the page's worker on the web ([`BackgroundJob::offloaded`]:
/// an attempt of the rope's expert takes most of a second), or attempt by attempt inside the
/// frame loop where no worker starts. All follow [`crisp_expert::generate`]'s rule, so the same
/// seed gives the same demos.
pub struct Generation {
    count: usize,
    seed: u64,
    progress: Arc<std::sync::atomic::AtomicUsize>,
    job: BackgroundJob<DemoSet>,
}

/// [`crisp_expert::generate`]'s rule one attempt at a time, as the web makes demos (in its
/// worker, or in frames): attempts `0, 1, ...` in order, the successful ones kept, until
/// `count` are kept or [`crisp_expert::max_attempts`] were made.
pub struct InOrder {
    task: TaskKind,
    count: usize,
    seed: u64,
    /// Attempts made.
    pub next: u64,
    kept: Vec<Episode>,
}

impl InOrder {
    pub fn new(task: TaskKind, count: usize, seed: u64) -> Self {
        Self { task, count, seed, next: 0, kept: Vec::new() }
    }

    /// Whether no attempt is left to make.
    pub fn done(&self) -> bool {
        self.kept.len() >= self.count || self.next >= crisp_expert::max_attempts(self.count)
    }

    /// Makes the next attempt (nothing once [`Self::done`]).
    pub fn attempt(&mut self) {
        if self.done() {
            return;
        }
        if let Ok(e) = crisp_expert::attempt(self.task, self.seed, self.next) {
            self.kept.push(e);
        }
        self.next += 1;
    }

    /// The demos kept so far, as a set.
    pub fn take(&mut self) -> DemoSet {
        crisp_expert::demo_set(self.task, self.seed, std::mem::take(&mut self.kept))
    }
}

impl Generation {
    fn start(task: TaskKind, count: usize, seed: u64) -> Self {
        use std::sync::atomic::Ordering::Relaxed;
        let progress = Arc::new(std::sync::atomic::AtomicUsize::new(0));
        let (p, q, r) = (progress.clone(), progress.clone(), progress.clone());
        let native = move || crisp_expert::generate(task, count, seed, &|attempts, _| p.store(attempts, Relaxed)).demos;
        let mut in_order = InOrder::new(task, count, seed);
        let web = move |budget: web_time::Duration| {
            let t0 = web_time::Instant::now();
            while !in_order.done() && t0.elapsed() < budget {
                in_order.attempt();
                q.store(in_order.next as usize, Relaxed);
            }
            in_order.done().then(|| in_order.take())
        };
        let request = serde_json::json!({ "job": "demos", "task": task.name(), "count": count, "seed": seed.to_string() });
        let decode = move |bytes: Vec<u8>| DemoSet::from_npz_bytes("generated.npz", &bytes, Some(task.make().spec())).map_err(|e| e.to_string());
        let job = BackgroundJob::offloaded("crisp-demos", native, web, &request, decode, move |n| r.store(n as usize, Relaxed));
        Self { count, seed, progress, job }
    }

    /// Attempts made so far.
    pub fn attempts(&self) -> usize {
        self.progress.load(std::sync::atomic::Ordering::Relaxed)
    }

    /// The demos once they are there (on the web, first works for `budget`).
    fn poll(&mut self, budget: web_time::Duration) -> Option<Result<DemoSet, String>> {
        self.job.poll(budget)
    }
}

/// A demo file being read and checked off the UI thread: a large or crafted file never stalls
/// or takes down the window.
struct FileLoad {
    path: PathBuf,
    job: BackgroundJob<Result<(TaskKind, DemoSet), String>>,
}

/// Reads a demo file and checks it against its own task (a file of another known task switches
/// the workbench to it), or against `current` where the file names no known task.
fn read_demo_file(path: &std::path::Path, current: TaskKind) -> Result<(TaskKind, DemoSet), String> {
    let bytes = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let name = path.display().to_string();
    let task = DemoSet::task_of_npz_bytes(&name, &bytes).ok().and_then(|t| t.parse::<TaskKind>().ok()).unwrap_or(current);
    DemoSet::from_npz_bytes(&name, &bytes, Some(task.make().spec())).map(|d| (task, d)).map_err(|e| e.to_string())
}

/// The loaded demos' replay check: each demo's actions replayed from its first state, to see
/// whether they reach its goal. Natively it runs on a thread of its own, so no frame waits on
/// physics (it held the rope's frames at 24-30 ms when it ran a step per frame on the UI thread,
/// docs/results/workbench.md). On the web it runs a step at a time within each frame's 10 ms.
struct ReplayCheck {
    /// Each demo's result so far, in order; the job pushes, the panel copies.
    results: Arc<std::sync::Mutex<Vec<Option<bool>>>>,
    job: BackgroundJob<()>,
}

impl ReplayCheck {
    fn start(set: Arc<DemoSet>, mut env: Box<dyn crisp_env::Env>) -> Self {
        let results = Arc::new(std::sync::Mutex::new(Vec::new()));
        let shared = Arc::clone(&results);
        let mut replaying: Option<crisp_expert::Replayer> = None;
        let job = BackgroundJob::stepwise("crisp-replay-check", move |budget| {
            let start = web_time::Instant::now();
            loop {
                // The panel dropped the check (other demos came): stop.
                if Arc::strong_count(&shared) == 1 {
                    return Some(());
                }
                let done = shared.lock().map_or(set.episodes.len(), |r| r.len());
                let Some(e) = set.episodes.get(done) else { return Some(()) };
                let t = web_time::Instant::now();
                // One step at a time: a further step starts only if one as long as the last would
                // still end within the budget (at least one step is taken).
                let step = replaying.get_or_insert_default().advance(env.as_mut(), e, 1);
                if !matches!(step, Ok(None)) {
                    replaying = None;
                    if let Ok(mut r) = shared.lock() {
                        r.push(step.ok().flatten().map(|r| r.success));
                    }
                }
                if start.elapsed() + t.elapsed() > budget {
                    return None;
                }
            }
        });
        Self { results, job }
    }
}

/// State of the demos panel.
#[derive(Default)]
pub struct DemosPanel {
    pub(crate) set: Option<Arc<DemoSet>>,
    pub(crate) source: DemoSource,
    error: Option<String>,
    /// Replay success of each episode checked so far (expert actions from the first state;
    /// `None`: the env refused it), as the frame last read them from the check.
    replays: Vec<Option<bool>>,
    /// The loaded demos' replay check, while it goes on.
    replay_check: Option<ReplayCheck>,
    /// The Scene tab's last scene and what it showed: (task, layout, demo, frame, demo set).
    #[allow(clippy::type_complexity)]
    scene_cache: Option<((TaskKind, u64, Option<usize>, usize, Option<usize>), Scene)>,
    path_input: String,
    /// A demo file being loaded.
    file_load: Option<FileLoad>,
    generation: Option<Generation>,
    /// Where the last demo generation ran ([`BackgroundJob::runs_in`]).
    pub(crate) generated_in: Option<&'static str>,
    gen_count: usize,
    gen_seed: u64,
    /// A file dialog choosing a demo file (native).
    #[cfg(not(target_arch = "wasm32"))]
    dialog: Option<crate::file_dialog::PendingDialog>,
    /// Files dropped on the window.
    drops: crate::platform::Drops,
    /// Where the web build's *Open file…* button was drawn (the status hook reports it).
    pub(crate) open_file_button: Option<egui::Rect>,
}

impl DemosPanel {
    /// The line under the source: how many demos, of what, and how many replay to the goal so
    /// far (the view model of the panel's summary).
    pub fn summary(&self) -> Option<String> {
        let d = self.set.as_ref()?;
        let ok = self.replays.iter().filter(|r| **r == Some(true)).count();
        let checking = if self.replays.len() < d.episodes.len() { format!(" (checked {} so far)", self.replays.len()) } else { String::new() };
        Some(format!("{} demos of `{}` (generator {}, seed {}); {ok} replay to the goal{checking}", d.episodes.len(), d.task, d.generator, d.generator_seed))
    }
}

impl WorkbenchApp {
    /// The loaded demos, if any.
    pub fn demos(&self) -> Option<&DemoSet> {
        self.demos.set.as_deref()
    }

    /// The last load error, if the last load failed.
    pub fn load_error(&self) -> Option<&str> {
        self.demos.error.as_deref()
    }

    /// Whether the loaded demos' replay check is still going on.
    pub fn demos_checking(&self) -> bool {
        self.demos.replay_check.is_some()
    }

    /// Whether a demo file is being loaded (tests wait for it).
    pub fn loading_demos(&self) -> bool {
        self.demos.file_load.is_some()
    }

    /// *Run expert*: generates `count` demos of the task (1..=500) with the form's seed, off the
    /// UI thread natively and in the page's worker on the web ([`Generation`]).
    pub fn run_expert(&mut self, count: usize) {
        self.demos.gen_count = count.clamp(1, 500);
        let generation = Generation::start(self.state.task, self.demos.gen_count, self.demos.gen_seed);
        self.demos.generated_in = Some(generation.job.runs_in());
        self.demos.generation = Some(generation);
    }

    /// Whether the expert is generating demos.
    pub fn generating(&self) -> bool {
        self.demos.generation.is_some()
    }

    pub(crate) fn open_initial_demos(&mut self) {
        self.demos.gen_count = 20;
        self.demos.path_input = self.state.demo_path.as_ref().map(|p| p.display().to_string()).unwrap_or_default();
        // The bundled demos at once; a saved file replaces them once it has loaded, or is
        // dropped from the saved state with the reason shown.
        self.load_bundled();
        if let Some(path) = self.state.demo_path.clone() {
            self.load_path(path);
        }
    }

    /// Switches to `task` and opens its bundled demos (the task picker, `--task`).
    pub fn open_task(&mut self, task: TaskKind) {
        self.set_task(task);
        self.state.demo_path = None;
        self.load_bundled();
    }

    /// Loads the current task's bundled demos.
    pub fn load_bundled(&mut self) {
        let (name, bytes) = crisp::bundled_demos(self.state.task);
        self.load_bytes(name, bytes, DemoSource::Bundled);
    }

    /// Loads demos from bytes; on failure the old demos stay and the error is shown. A file of
    /// another known task switches the workbench to that task.
    pub fn load_bytes(&mut self, name: &str, bytes: &[u8], source: DemoSource) {
        let file_task = DemoSet::task_of_npz_bytes(name, bytes).ok().and_then(|t| t.parse::<TaskKind>().ok());
        if let Some(task) = file_task.filter(|t| *t != self.state.task) {
            self.set_task(task);
        }
        match DemoSet::from_npz_bytes(name, bytes, Some(self.env.spec())) {
            Ok(demos) => self.set_demos(demos, source),
            // The app lives on with what it had; the error is shown in the panel.
            Err(e) => self.demos.error = Some(e.to_string()),
        }
    }

    fn set_demos(&mut self, demos: DemoSet, source: DemoSource) {
        let n = demos.episodes.len();
        self.demos.set = Some(Arc::new(demos));
        self.demos.replays.clear();
        // Replacing the check drops the old one's handle, which stops its thread.
        self.demos.replay_check = self.demos.set.clone().map(|set| ReplayCheck::start(set, self.state.task.make()));
        self.demos.source = source;
        self.demos.error = None;
        self.select_demo(self.state.selected_demo.filter(|&i| i < n).or(Some(0)).filter(|_| n > 0));
        self.pip_demos_changed();
    }

    /// Reads the replay check's results so far into the panel; the check ends with its job
    /// (a panic in it leaves the rest unchecked and says so).
    fn follow_replay_check(&mut self, ctx: &egui::Context) {
        let Some(check) = self.demos.replay_check.as_mut() else { return };
        let answer = check.job.poll(web_time::Duration::from_millis(10));
        if let Ok(results) = check.results.lock() {
            self.demos.replays.clone_from(&results);
        }
        match answer {
            None => {
                // The web checks inside frames, so it wants the next one at once; natively the
                // thread goes on alone and the list only needs to be read now and then.
                if cfg!(target_arch = "wasm32") { ctx.request_repaint() } else { ctx.request_repaint_after(web_time::Duration::from_millis(100)) }
            }
            Some(Ok(())) => self.demos.replay_check = None,
            Some(Err(e)) => {
                self.demos.replay_check = None;
                self.demos.error = Some(format!("the replay check stopped: {e}"));
            }
        }
    }

    /// Loads a demo file from disk (native), off the UI thread; the demos on screen stay until
    /// it has loaded ([`WorkbenchApp::loading_demos`]).
    pub fn load_path(&mut self, path: PathBuf) {
        let (job_path, current) = (path.clone(), self.state.task);
        let job = BackgroundJob::spawn("crisp-load-demos", move || read_demo_file(&job_path, current));
        self.demos.file_load = Some(FileLoad { path, job });
    }

    /// A demo file's load has ended.
    fn file_loaded(&mut self, path: PathBuf, answer: Result<(TaskKind, DemoSet), String>) {
        match answer {
            Ok((task, demos)) => {
                if task != self.state.task {
                    self.set_task(task);
                }
                let name = path.display().to_string();
                self.set_demos(demos, DemoSource::File(name));
                self.state.demo_path = Some(path.clone());
                self.state.remember(path);
            }
            Err(e) => {
                // A saved file that no longer loads is not saved again.
                if self.state.demo_path.as_ref() == Some(&path) {
                    self.state.demo_path = None;
                }
                self.demos.error = Some(e);
            }
        }
    }

    /// Selects a demo (and its layout).
    pub fn select_demo(&mut self, index: Option<usize>) {
        self.state.selected_demo = index;
        self.frame = 0;
        if let Some(e) = index.and_then(|i| self.demos.set.as_ref()?.episodes.get(i)) {
            self.state.layout = e.layout;
        }
    }

    pub(crate) fn selected(&self) -> Option<&Episode> {
        self.demos.set.as_ref()?.episodes.get(self.state.selected_demo?).filter(|e| e.layout == self.state.layout)
    }

    /// The scene to draw: the selected demo's state at the current frame, else the layout's
    /// initial state.
    fn scene(&mut self) -> Scene {
        // Rebuilding a task's physics every frame is wasted work (the rope's takes
        // milliseconds): the scene is kept until what it shows changes.
        let key = (self.state.task, self.state.layout, self.state.selected_demo, self.frame, self.demos.set.as_ref().map(|s| Arc::as_ptr(s) as usize));
        if let Some((k, scene)) = &self.demos.scene_cache
            && *k == key
        {
            return scene.clone();
        }
        let scene = self.build_scene();
        self.demos.scene_cache = Some((key, scene.clone()));
        scene
    }

    fn build_scene(&mut self) -> Scene {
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

    pub(crate) fn handle_dropped_files(&mut self, ctx: &egui::Context) {
        for dropped in self.demos.drops.take(ctx) {
            match dropped {
                crate::platform::Dropped::Path(path) => self.open_file(path),
                crate::platform::Dropped::Bytes(path, bytes) => self.open_dropped(&path, bytes),
            }
        }
    }

    /// Opens a file or folder from disk by what it is: a policy file or a checkpoint or run
    /// folder (the PIP stepper's primitive), a run history (`.jsonl`, a finished run in the
    /// Training tab), or demos. Each is read and checked off the UI thread.
    pub fn open_file(&mut self, path: PathBuf) {
        let ext = path.extension().map(|e| e.to_string_lossy().to_lowercase()).unwrap_or_default();
        if path.is_dir() || ext == "safetensors" {
            self.pip_open_path(path);
        } else if ext == "jsonl" {
            self.open_history(path);
        } else {
            self.load_path(path);
        }
    }

    /// Opens a dropped file's bytes by its extension (as the web gets them): a policy, a run
    /// history, or demos.
    fn open_dropped(&mut self, path: &std::path::Path, bytes: Result<Vec<u8>, String>) {
        let name = path.display().to_string();
        let ext = path.extension().map(|e| e.to_string_lossy().to_lowercase()).unwrap_or_default();
        match bytes {
            Ok(bytes) if ext == "safetensors" => self.pip_load_policy_bytes(&name, &bytes),
            Ok(bytes) if ext == "jsonl" => self.runs_load_history_bytes(&name, &bytes),
            // A dropped file has no path to reopen next time on the web.
            Ok(bytes) => self.load_bytes(&name, &bytes, DemoSource::File(name.clone())),
            Err(e) => self.demos.error = Some(e),
        }
    }

    pub(crate) fn demos_logic(&mut self, ctx: &egui::Context) {
        if let Some(load) = self.demos.file_load.as_mut() {
            ctx.request_repaint_after(web_time::Duration::from_millis(30));
            if let Some(answer) = load.job.poll(web_time::Duration::from_millis(12)) {
                let path = load.path.clone();
                self.demos.file_load = None;
                self.file_loaded(path, answer.and_then(|r| r));
            }
        }
        self.follow_replay_check(ctx);
        #[cfg(not(target_arch = "wasm32"))]
        match crate::file_dialog::PendingDialog::settle(&mut self.demos.dialog, ctx) {
            Some(crate::file_dialog::DialogAnswer::Picked(path)) => {
                self.demos.path_input = path.display().to_string();
                self.load_path(path);
            }
            Some(crate::file_dialog::DialogAnswer::Nothing) => self.notify(crate::file_dialog::NOTHING_CHOSEN, false),
            _ => {}
        }
        let Some(job) = self.demos.generation.as_mut() else { return };
        ctx.request_repaint_after(web_time::Duration::from_millis(100));
        let Some(answer) = job.poll(web_time::Duration::from_millis(12)) else { return };
        let (seed, count) = (job.seed, job.count);
        self.demos.generation = None;
        match answer {
            Ok(set) => {
                let n = set.episodes.len();
                self.state.demo_path = None;
                self.set_demos(set, DemoSource::Generated { seed });
                self.notify(format!("generated {n} of {count} demos (seed {seed})"), n < count);
            }
            Err(e) => self.notify(format!("demo generation failed: {e}"), true),
        }
    }

    pub(crate) fn demos_ui(&mut self, ui: &mut egui::Ui) {
        ui.heading("Demos");
        ui.horizontal(|ui| {
            let l = ui.label("Task");
            let mut task = self.state.task;
            egui::ComboBox::from_id_salt("task")
                .selected_text(task.name())
                .show_ui(ui, |ui| {
                    for t in TaskKind::ALL {
                        ui.selectable_value(&mut task, t, t.name());
                    }
                })
                .response
                .labelled_by(l.id);
            if task != self.state.task {
                self.open_task(task);
            }
        });
        ui.label(format!("Source: {}", self.demos.source.describe(self.state.task)));
        if let Some(summary) = self.demos.summary() {
            ui.label(summary);
        }
        #[cfg(not(target_arch = "wasm32"))]
        {
            ui.horizontal(|ui| {
                let edit = ui.add(egui::TextEdit::singleline(&mut self.demos.path_input).hint_text("path/to/demos.npz").desired_width(130.0));
                let enter = edit.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter));
                if (ui.button("Open").clicked() || enter) && !self.demos.path_input.trim().is_empty() {
                    self.load_path(PathBuf::from(self.demos.path_input.trim()));
                }
                let browsing = self.demos.dialog.is_some();
                if ui.add_enabled(!browsing, egui::Button::new("Browse…")).on_hover_text("choose a demo file in a file dialog").clicked() {
                    self.demos.dialog = Some(crate::file_dialog::PendingDialog::pick("Open demos", "demo files", &["npz"]));
                }
            });
            let recent: Vec<PathBuf> = self.state.recent.iter().filter(|p| p.extension().is_some_and(|e| e == "npz")).cloned().collect();
            if !recent.is_empty() {
                egui::ComboBox::from_id_salt("recent-demos").selected_text("Recent files").show_ui(ui, |ui| {
                    for p in recent {
                        if ui.selectable_label(false, p.display().to_string()).clicked() {
                            self.demos.path_input = p.display().to_string();
                            self.load_path(p);
                        }
                    }
                });
            }
        }
        #[cfg(target_arch = "wasm32")]
        {
            let button = ui
                .button("Open file…")
                .on_hover_text("demos (.npz), a policy (.safetensors) or a run history (.jsonl) from the browser's file picker; dropping one on the page works too");
            self.demos.open_file_button = Some(button.rect);
            if button.clicked() {
                self.demos.drops.pick(ui.ctx());
            }
        }
        ui.horizontal(|ui| {
            if ui.button("Bundled demos").clicked() {
                self.state.demo_path = None;
                self.load_bundled();
            }
            ui.small("or drop an .npz file on the window");
        });
        ui.horizontal(|ui| {
            let busy = self.demos.generation.is_some();
            ui.add_enabled_ui(!busy, |ui| {
                let l = ui.label("Generate");
                ui.add(egui::DragValue::new(&mut self.demos.gen_count).range(1..=500)).labelled_by(l.id);
                let s = ui.label("seed");
                ui.add(egui::DragValue::new(&mut self.demos.gen_seed)).labelled_by(s.id);
                if ui.button("Run expert").on_hover_text("the task's expert (RRT on the mazes, scripted elsewhere) on the training instances").clicked() {
                    self.run_expert(self.demos.gen_count);
                }
            });
            // Generated demos live only in memory until saved.
            if let DemoSource::Generated { seed } = self.demos.source
                && self.demos.set.is_some()
                && ui.button("Save demos as .npz").on_hover_text(if cfg!(target_arch = "wasm32") { "as a download" } else { "into the export folder (Export menu)" }).clicked()
            {
                self.save_generated_demos(seed);
            }
        });
        if let Some(job) = &self.demos.generation {
            let max = crisp_expert::max_attempts(job.count);
            let f = (job.attempts() as f32 / job.count.max(1) as f32).min(1.0);
            ui.add(egui::ProgressBar::new(f).text(format!("expert attempts {} (of at most {max}) for {} demos", job.attempts(), job.count)));
        }
        if let Some(load) = &self.demos.file_load {
            ui.horizontal(|ui| {
                ui.spinner();
                ui.label(format!("loading {}", load.path.display()));
            });
        }
        if let Some(err) = &self.demos.error {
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

        let Some(demos) = self.demos.set.clone() else {
            return;
        };
        let mut clicked = None;
        egui::ScrollArea::vertical().auto_shrink([false, false]).show(ui, |ui| {
            for (i, e) in demos.episodes.iter().enumerate() {
                let selected = self.state.selected_demo == Some(i) && e.layout == self.state.layout;
                let replay = match self.demos.replays.get(i).copied() {
                    Some(Some(true)) => "ok",
                    Some(Some(false)) => "MISS",
                    Some(None) => "err",
                    None => "…",
                };
                let text = format!("demo {i:>3}  layout {:>3}  {:>3} steps  {replay}", e.layout, e.len());
                if ui.add(egui::Button::selectable(selected, egui::RichText::new(text).monospace())).clicked() {
                    clicked = Some(i);
                }
            }
        });
        if let Some(i) = clicked {
            self.select_demo(Some(i));
        }
    }

    pub(crate) fn scene_ui(&mut self, ui: &mut egui::Ui) {
        let task = self.task();
        // The demo's path: its achieved goals, or where goals are not places (the kitchen's
        // element values) the grip point, the first three observation values.
        let elements = task.element_goals().is_some();
        let selected = self.selected().map(|e| {
            let path = if elements { e.observations.iter().map(|o| [o[0], o[1], o[2]]).collect() } else { e.achieved_goals.iter().map(|g| xyz(task, g)).collect::<Vec<_>>() };
            (e.len(), path)
        });
        if let Some((len, _)) = &selected {
            ui.add(egui::Slider::new(&mut self.frame, 0..=*len).text("Step"));
        } else {
            ui.label("No demo on this layout: showing its start and goal.");
        }
        let scene = self.scene();
        let mut layers = Vec::new();
        if let Some((_, path)) = selected {
            if let Some(&start) = path.first() {
                layers.push(Layer::Ring { at: start, color: colors::START, radius: 0.02, width: 2.0 });
            }
            layers.push(Layer::Path { points: path, color: colors::PATH, width: 2.0 });
        }
        let mut view = std::mem::take(&mut self.scene_view);
        view.show(ui, ui.available_size(), &scene, &layers);
        self.scene_view = view;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_summary_counts_the_demos_and_the_replays_checked_so_far() {
        let mut panel = DemosPanel::default();
        assert_eq!(panel.summary(), None);
        let (name, bytes) = crisp::bundled_demos(TaskKind::Maze);
        let demos = DemoSet::from_npz_bytes(name, bytes, Some(TaskKind::Maze.make().spec())).expect("bundled");
        let n = demos.episodes.len();
        panel.set = Some(Arc::new(demos));
        panel.replays = vec![Some(true), Some(false), None];
        let line = panel.summary().expect("demos");
        assert!(line.starts_with(&format!("{n} demos of `maze`")), "{line}");
        assert!(line.ends_with("; 1 replay to the goal (checked 3 so far)"), "{line}");
        panel.replays = vec![Some(true); n];
        assert!(panel.summary().expect("demos").ends_with(&format!("; {n} replay to the goal")));
        assert_eq!(DemoSource::Generated { seed: 7 }.describe(TaskKind::Pick), "generated here (seed 7)");
        assert_eq!(DemoSource::Bundled.describe(TaskKind::Pick), "bundled assets/demos/pick.npz");
    }

    #[test]
    fn the_webs_attempts_in_order_make_the_demos_the_desktop_makes() {
        for (task, count, seed) in [(TaskKind::Maze, 3, 5), (TaskKind::Pick, 4, 11)] {
            let mut in_order = InOrder::new(task, count, seed);
            while !in_order.done() {
                in_order.attempt();
            }
            let attempts = in_order.next;
            let web = in_order.take();
            let desktop = crisp_expert::generate(task, count, seed, &|_, _| {});
            assert_eq!(web.episodes.len(), count, "{task:?}");
            assert_eq!(web, desktop.demos, "{task:?}: the same seed, the same demos");
            assert!(attempts >= count as u64, "{task:?}: {attempts} attempts");
        }
    }
}
