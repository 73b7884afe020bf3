//! The PIP stepper: parse one demo with a primitive and step, play, pause and scrub through
//! the parse (Algorithm 1, the authors' variant, or fixed windows), one or two variants side by
//! side. The parse itself is `crisp::pip::parse`; this panel only replays its trace.

use std::sync::Arc;

use crisp::pip::{Attempt, Parsed, PipConfig, PipVariant, Primitive};
use crisp::primitive::TrainedPrimitive;
use crisp_env::{Env, TaskKind};

use crate::WorkbenchApp;
use crate::platform::BackgroundJob;
use crate::scene_view::{self, Layer, SceneView, colors, xyz};

/// Which primitive the stepper parses with.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum PrimitiveChoice {
    /// The task's hand-made primitive (no training): RAPS's straight line in the maze, the
    /// scripted expert on the table-top tasks.
    #[serde(alias = "StraightLine")]
    HandMade,
    /// The bundled trained primitive (`assets/primitives/`; the maze's so far).
    Bundled,
    /// A policy file (`crisp export-primitive`), native.
    File(std::path::PathBuf),
    /// The primitive of a run in the Training tab, at the moment it was asked for.
    Run(String),
}

/// The stepper's persisted settings.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct PipSettings {
    /// The primitive.
    pub primitive: PrimitiveChoice,
    /// The variants of the two sides.
    pub variants: [PipVariant; 2],
    /// Show the second side.
    pub compare: bool,
    /// The reach budget `c` (low-level steps per candidate).
    pub reach_budget: usize,
    /// Playback speed, rollout steps per second.
    pub speed: f32,
}

impl Default for PipSettings {
    fn default() -> Self {
        Self { primitive: PrimitiveChoice::Bundled, variants: [PipVariant::Paper, PipVariant::Authors], compare: false, reach_budget: 15, speed: 30.0 }
    }
}

/// One side of the stepper: a variant's parse and where playback is.
#[derive(Default)]
pub struct PipSide {
    /// The parse of the selected demo (shared with the frame being drawn, not copied).
    pub parsed: Option<Arc<Parsed>>,
    /// [`frames`] of `parsed`, laid out once per parse.
    frames: Vec<(usize, usize)>,
    /// Playback position in `frames`.
    pub cursor: usize,
    view: SceneView,
    /// The scene of the state last shown (its observation and goal, and the scene), so the env
    /// is reset once per state shown, not every frame.
    scene_cache: Option<(Vec<f32>, Vec<f32>, crisp_env::Scene)>,
}

impl PipSide {
    /// Shows `parsed` (or nothing) from its first frame.
    fn set(&mut self, parsed: Option<Parsed>) {
        self.frames = parsed.as_ref().map(frames).unwrap_or_default();
        self.parsed = parsed.map(Arc::new);
        self.cursor = 0;
    }
}

impl PipSide {
    /// The side's scene view (pan, zoom, projection, the 3-D camera).
    pub fn view_mut(&mut self) -> &mut SceneView {
        &mut self.view
    }

    /// Playback position and the parse's length, in frames (rollout steps).
    pub fn progress(&self) -> (usize, usize) {
        (self.cursor, self.frames.len())
    }

    /// The index of the attempt on screen, if a parse is shown.
    pub fn attempt_shown(&self) -> Option<usize> {
        self.frames.get(self.cursor).map(|&(a, _)| a)
    }
}

/// Runtime state of the stepper.
pub struct PipPanel {
    primitive: Option<Arc<dyn Primitive + Send + Sync>>,
    label: String,
    /// A run asked for its primitive; the answer arrives as an event.
    pub(crate) awaiting: Option<String>,
    /// The two sides.
    pub sides: [PipSide; 2],
    playing: bool,
    carry: f32,
    env: Box<dyn Env>,
    error: Option<String>,
    dirty: bool,
    /// The parse in flight, if any.
    job: Option<ParseJob>,
    /// A policy file or a run folder's primitive being read, if any.
    open: Option<PolicyOpen>,
    #[cfg_attr(target_arch = "wasm32", allow(dead_code))]
    file_input: String,
    /// A file dialog choosing a policy file (native).
    #[cfg(not(target_arch = "wasm32"))]
    dialog: Option<crate::file_dialog::PendingDialog>,
    /// Steps to take once the first parse is there (`--pip-steps`).
    pub(crate) pending_steps: usize,
}

impl PipPanel {
    pub(crate) fn new(task: TaskKind) -> Self {
        Self {
            primitive: None,
            label: String::new(),
            awaiting: None,
            sides: [0, 1].map(|_| PipSide { view: SceneView::for_task(task), ..PipSide::default() }),
            playing: false,
            carry: 0.0,
            env: task.make(),
            error: None,
            dirty: true,
            job: None,
            open: None,
            file_input: String::new(),
            #[cfg(not(target_arch = "wasm32"))]
            dialog: None,
            pending_steps: 0,
        }
    }

    /// The primitive's label.
    pub fn primitive_label(&self) -> &str {
        &self.label
    }

    /// Whether a parse is still running (tests wait for it to end).
    pub fn parsing(&self) -> bool {
        self.job.is_some()
    }

    /// Whether a policy file or a run folder's primitive is being read (tests wait for it).
    pub fn opening(&self) -> bool {
        self.open.is_some()
    }

    /// Why the last primitive could not be opened, if it could not.
    pub fn error(&self) -> Option<&str> {
        self.error.as_deref()
    }
}

/// How long a frame spends on a parse on the web (natively the parse has its own thread).
const PARSE_SLICE: web_time::Duration = web_time::Duration::from_millis(12);

/// Each side's parse of one demo, or why it failed.
type ParseResults = Vec<Result<Parsed, String>>;

/// A parse in flight. Natively it runs on a `crisp-pip-parse` thread, so a task whose rollouts
/// are slow (a rope demo's candidates are up to five pokes each) never stalls a frame; on the web
/// (no threads) it goes on a few env steps at a time ([`crisp::pip::Parser::step_within`])
/// within each frame's budget, to the same result.
struct ParseJob {
    /// The demo being parsed.
    demo: usize,
    job: BackgroundJob<ParseResults>,
}

/// Env steps of a primitive attempt per step of the web's parse: one attempt of a table-top
/// task took up to 35 ms in a browser (`docs/results/workbench.md`), 4 steps take a few.
const WEB_ENV_STEPS: usize = 4;

impl ParseJob {
    /// Parses demo `index` with `primitive` once per config, each with a fresh env of `task`.
    fn start(task: TaskKind, primitive: Arc<dyn Primitive + Send + Sync>, demo: crisp_expert::Episode, index: usize, configs: Vec<PipConfig>) -> Self {
        let (whole_primitive, whole_demo, whole_configs) = (Arc::clone(&primitive), demo.clone(), configs.clone());
        let whole = move || -> ParseResults {
            let mut env = task.make();
            whole_configs.iter().map(|c| crisp::pip::parse(env.as_mut(), whole_primitive.as_ref(), &whole_demo, index, c).map_err(|e| format!("demo {index}: {e}"))).collect()
        };
        // The web's form: one side's parser after the other, a few env steps of an attempt at a
        // time within the frame's budget. Its env is made at the first step, so the native form
        // (which never steps it) makes none.
        let mut env: Option<Box<dyn Env>> = None;
        let mut results: ParseResults = Vec::new();
        let mut parser: Option<crisp::pip::Parser> = None;
        let stepwise = move |budget: web_time::Duration| -> Option<ParseResults> {
            let start = web_time::Instant::now();
            while results.len() < configs.len() {
                let config = &configs[results.len()];
                let p = parser.get_or_insert_with(|| crisp::pip::Parser::new(&demo, index, config));
                match p.step_within(env.get_or_insert_with(|| task.make()).as_mut(), primitive.as_ref(), &demo, WEB_ENV_STEPS) {
                    Ok(false) => {}
                    Ok(true) => {
                        let done = parser.take().map(crisp::pip::Parser::finish).unwrap_or_default();
                        // The next side parses in the same env, as the native form does.
                        results.push(Ok(done));
                    }
                    Err(e) => {
                        parser = None;
                        results.push(Err(format!("demo {index}: {e}")));
                    }
                }
                if start.elapsed() >= budget {
                    break;
                }
            }
            (results.len() == configs.len()).then(|| std::mem::take(&mut results))
        };
        Self { demo: index, job: BackgroundJob::split("crisp-pip-parse", whole, stepwise) }
    }

    /// The results once they are there; a failed job is one error for the demo.
    fn poll(&mut self) -> Option<ParseResults> {
        let demo = self.demo;
        self.job.poll(PARSE_SLICE).map(|answer| answer.unwrap_or_else(|e| vec![Err(format!("demo {demo}: {e}"))]))
    }
}

/// A policy file, or the primitive of a checkpoint or run folder, being read and checked off the
/// UI thread: a large or crafted file never stalls or takes down the window.
struct PolicyOpen {
    path: std::path::PathBuf,
    /// For a policy file chosen as the primitive (saved as the choice once it loads): the
    /// choice to go back to if it fails. `None` for a folder, which is never saved as the choice.
    previous: Option<PrimitiveChoice>,
    /// The primitive and where it was read from (a folder resolves to its latest checkpoint).
    job: BackgroundJob<Result<(std::path::PathBuf, TrainedPrimitive), String>>,
}

impl PolicyOpen {
    fn start(path: std::path::PathBuf, previous: Option<PrimitiveChoice>) -> Self {
        let job_path = path.clone();
        let job = BackgroundJob::spawn("crisp-open-policy", move || {
            if job_path.is_dir() {
                TrainedPrimitive::from_checkpoint(&job_path).map_err(|e| e.to_string())
            } else {
                TrainedPrimitive::load(&job_path).map(|p| (job_path, p)).map_err(|e| e.to_string())
            }
        });
        Self { path, previous, job }
    }
}

/// A trace laid out as frames: attempt `a` shows frames `0..=steps_used` of its rollout.
/// Returns `(attempt, step)` for each frame.
pub fn frames(parsed: &Parsed) -> Vec<(usize, usize)> {
    parsed.trace.attempts.iter().enumerate().flat_map(|(i, a)| (0..=a.path.len().saturating_sub(1)).map(move |s| (i, s))).collect()
}

/// What an attempt shows at rollout step `step`: still rolling out, or its outcome, and the
/// colour both the status line and the scene use for it.
fn outcome(a: &Attempt, step: usize, unit: &str) -> (String, egui::Color32) {
    if step + 1 < a.path.len() {
        ("rolling out".to_owned(), colors::RUNNING)
    } else if a.reached {
        (format!("REACHED in {} steps", a.steps_used), colors::REACHED)
    } else {
        (format!("MISSED: closest {:.3} {unit} after {} steps", a.closest_distance, a.steps_used), colors::MISSED)
    }
}

fn variant_name(v: PipVariant) -> String {
    match v {
        PipVariant::Paper => "paper (last reachable)".into(),
        PipVariant::Authors => "authors (first unreachable)".into(),
        PipVariant::FixedWindow { k } => format!("fixed window k = {k}"),
    }
}

impl WorkbenchApp {
    /// The stepper's state (tests read it).
    pub fn pip(&self) -> &PipPanel {
        &self.pip
    }

    pub(crate) fn pip_restore_primitive(&mut self) {
        let choice = self.state.pip.primitive.clone();
        self.pip_choose(choice);
    }

    fn pip_set(&mut self, p: Arc<dyn Primitive + Send + Sync>, label: String) {
        self.pip.primitive = Some(p);
        self.pip.label = label;
        self.pip.error = None;
        self.pip.dirty = true;
    }

    /// Switches the primitive.
    pub fn pip_choose(&mut self, choice: PrimitiveChoice) {
        let previous = std::mem::replace(&mut self.state.pip.primitive, choice.clone());
        // A newer choice overrides a file still being read.
        self.pip.open = None;
        match choice {
            PrimitiveChoice::HandMade => {
                let (p, label) = crisp::primitive::reference(self.state.task);
                self.pip_set(p, label.to_owned());
            }
            PrimitiveChoice::Bundled => match crate::bundled_primitive(self.state.task) {
                Some((name, bytes)) => self.pip_load_policy_bytes(name, bytes),
                None => self.pip.error = Some(format!("no trained {} primitive is bundled yet: use the hand-made one, a policy file or a run", self.state.task)),
            },
            // Read on its own thread; the primitive on screen stays until it is there.
            PrimitiveChoice::File(path) => self.pip.open = Some(PolicyOpen::start(path, Some(previous))),
            PrimitiveChoice::Run(name) if self.runs_method(&name) == Some(crisp::config::Method::Raps) => {
                // RAPS acts with the hand-made primitive; its low-level learner never trains,
                // so the primitive the run uses is the reference one, not a snapshot.
                let (p, label) = crisp::primitive::reference(self.state.task);
                self.pip_set(p, format!("run {name}: RAPS acts with the hand-made {label}"));
            }
            PrimitiveChoice::Run(name) => {
                if self.runs_request_primitive(&name) {
                    self.pip.awaiting = Some(name);
                } else {
                    self.pip.error = Some(format!("run {name} is not running; start it in the Training tab"));
                }
            }
        }
    }

    /// A policy file or folder has been read.
    fn pip_opened(&mut self, open: PolicyOpen, answer: Result<(std::path::PathBuf, TrainedPrimitive), String>) {
        let name = open.path.display().to_string();
        match answer.and_then(|(from, p)| self.pip_fits(&name, p).map(|p| (from, p))) {
            Ok((from, p)) => {
                let label = format!("{} ({})", p.label, from.display());
                self.state.remember(open.path);
                self.pip_set(Arc::new(p), label);
            }
            Err(e) => {
                // A chosen file's choice goes back to what worked, so a bad file is not saved
                // as the choice (and a saved one that no longer loads is dropped at start).
                if let Some(previous) = open.previous {
                    let restoring = previous == PrimitiveChoice::File(open.path);
                    if restoring || self.pip.primitive.is_none() {
                        self.pip_choose(PrimitiveChoice::HandMade);
                    } else {
                        self.state.pip.primitive = previous;
                    }
                }
                self.pip.error = Some(e);
            }
        }
    }

    /// A policy file's bytes (dropped, bundled).
    pub(crate) fn pip_load_policy_bytes(&mut self, name: &str, bytes: &[u8]) {
        match TrainedPrimitive::from_bytes(name, bytes).map_err(|e| e.to_string()).and_then(|p| self.pip_fits(name, p)) {
            Ok(p) => {
                let label = format!("{} ({name})", p.label);
                self.pip_set(Arc::new(p), label);
            }
            Err(e) => self.pip.error = Some(e),
        }
    }

    /// The primitive if it is of the open task; every way of opening a policy checks this.
    fn pip_fits(&self, name: &str, p: TrainedPrimitive) -> Result<TrainedPrimitive, String> {
        if p.task == self.state.task { Ok(p) } else { Err(format!("{name}: a primitive of task {} cannot parse {} demos", p.task.name(), self.state.task.name())) }
    }

    /// A run's shared primitive arrived.
    pub(crate) fn pip_primitive_arrived(&mut self, run: &str, p: Arc<TrainedPrimitive>) {
        if self.pip.awaiting.as_deref() == Some(run) {
            self.pip.awaiting = None;
            let label = format!("run {run}: {}", p.label);
            self.pip_set(p, label);
        }
    }

    pub(crate) fn pip_demos_changed(&mut self) {
        self.pip.dirty = true;
    }

    /// Starts parsing the selected demo on both sides (a newer parse replaces one in flight).
    fn pip_reparse(&mut self) {
        self.pip.dirty = false;
        self.pip.job = None;
        for side in &mut self.pip.sides {
            side.set(None);
        }
        let (Some(p), Some(index)) = (self.pip.primitive.clone(), self.state.selected_demo) else { return };
        let Some(demos) = self.demos.set.clone() else { return };
        let Some(demo) = demos.episodes.get(index) else { return };
        let budget = self.state.pip.reach_budget.max(1);
        // The task's skip of candidates near the previous subgoal (the kitchen's 0.4), as training parses.
        let min_subgoal_step = crisp::config::TrainConfig::default().with_task(self.state.task).pip.min_subgoal_step;
        let configs = self.state.pip.variants.iter().map(|&variant| PipConfig { variant, reach_budget: budget, min_subgoal_step }).collect();
        self.pip.job = Some(ParseJob::start(self.state.task, p, demo.clone(), index, configs));
    }

    /// Shows a finished parse, and takes a policy that has been read.
    fn pip_poll(&mut self, ctx: &egui::Context) {
        if let Some(open) = &mut self.pip.open {
            match open.job.poll(web_time::Duration::ZERO) {
                Some(answer) => {
                    let open = self.pip.open.take().expect("polled above");
                    self.pip_opened(open, answer.and_then(|r| r));
                }
                None => ctx.request_repaint_after(std::time::Duration::from_millis(30)),
            }
        }
        let Some(job) = &mut self.pip.job else { return };
        let Some(results) = job.poll() else {
            ctx.request_repaint_after(std::time::Duration::from_millis(30));
            return;
        };
        self.pip.job = None;
        for (side, result) in self.pip.sides.iter_mut().zip(results) {
            match result {
                Ok(parsed) => side.set(Some(parsed)),
                Err(e) => self.pip.error = Some(e),
            }
        }
    }

    pub(crate) fn pip_logic(&mut self, ctx: &egui::Context) {
        #[cfg(not(target_arch = "wasm32"))]
        match crate::file_dialog::PendingDialog::settle(&mut self.pip.dialog, ctx) {
            Some(crate::file_dialog::DialogAnswer::Picked(path)) => {
                self.pip.file_input = path.display().to_string();
                self.pip_open_path(path);
            }
            Some(crate::file_dialog::DialogAnswer::Nothing) => self.notify(crate::file_dialog::NOTHING_CHOSEN, false),
            _ => {}
        }
        if self.pip.dirty {
            self.pip_reparse();
        }
        self.pip_poll(ctx);
        if self.pip.pending_steps > 0 && self.pip.sides[0].parsed.is_some() {
            for _ in 0..std::mem::take(&mut self.pip.pending_steps) {
                self.pip_step();
            }
        }
        if self.pip.playing {
            let dt = ctx.input(|i| i.stable_dt).min(0.1);
            self.pip.carry += dt * self.state.pip.speed;
            let n = self.pip.carry.floor() as usize;
            self.pip.carry -= n as f32;
            let mut any = false;
            for side in &mut self.pip.sides {
                let total = side.frames.len();
                if side.cursor + 1 < total {
                    side.cursor = (side.cursor + n).min(total - 1);
                    any = true;
                }
            }
            if any {
                ctx.request_repaint();
            } else {
                self.pip.playing = false;
            }
        }
    }

    /// Moves both sides to the end of their next attempt (the "Step" button).
    pub fn pip_step(&mut self) {
        self.pip.playing = false;
        for side in &mut self.pip.sides {
            let f = &side.frames;
            let Some(&(attempt, _)) = f.get(side.cursor) else { continue };
            // At the end of an attempt: go to the end of the next; else to the end of this one.
            let at_end = f.get(side.cursor + 1).is_none_or(|&(a, _)| a != attempt);
            let target = if at_end { attempt + 1 } else { attempt };
            if let Some(last) = f.iter().rposition(|&(a, _)| a == target) {
                side.cursor = last;
            }
        }
    }

    /// Jumps a side to the last frame of an attempt (its whole rollout and outcome on screen;
    /// scrub back to watch it again).
    fn pip_jump(&mut self, side: usize, attempt: usize) {
        self.pip.playing = false;
        let side = &mut self.pip.sides[side];
        if let Some(last) = side.frames.iter().rposition(|&(a, _)| a == attempt) {
            side.cursor = last;
        }
    }

    /// The attempt a side is showing, if its parse has any.
    pub fn pip_current_attempt(&self, side: usize) -> Option<&Attempt> {
        let side = &self.pip.sides[side];
        let &(a, _) = side.frames.get(side.cursor)?;
        side.parsed.as_ref()?.trace.attempts.get(a)
    }

    pub(crate) fn pip_ui(&mut self, ui: &mut egui::Ui) {
        self.pip_controls(ui);
        if let Some(e) = &self.pip.error {
            ui.colored_label(ui.visuals().error_fg_color, e);
        }
        let Some(index) = self.state.selected_demo else {
            ui.label("Select a demo in the list on the left.");
            return;
        };
        ui.separator();
        let sides = if self.state.pip.compare { 2 } else { 1 };
        let width = ui.available_width() / sides as f32;
        ui.horizontal_top(|ui| {
            for k in 0..sides {
                ui.allocate_ui(egui::vec2(width - 8.0, ui.available_height()), |ui| {
                    ui.vertical(|ui| self.pip_side_ui(ui, k, index));
                });
            }
        });
    }

    fn pip_controls(&mut self, ui: &mut egui::Ui) {
        ui.horizontal_wrapped(|ui| {
            let l = ui.label("Primitive");
            let current = self.state.pip.primitive.clone();
            let mut choice = None;
            let text = match &current {
                PrimitiveChoice::HandMade => "hand-made".to_owned(),
                PrimitiveChoice::Bundled => "bundled trained".to_owned(),
                PrimitiveChoice::File(p) => p.display().to_string(),
                PrimitiveChoice::Run(r) => format!("run {r}"),
            };
            egui::ComboBox::from_id_salt("pip-primitive")
                .selected_text(text)
                .show_ui(ui, |ui| {
                    if ui.selectable_label(current == PrimitiveChoice::Bundled, "bundled trained").clicked() {
                        choice = Some(PrimitiveChoice::Bundled);
                    }
                    if ui.selectable_label(current == PrimitiveChoice::HandMade, "hand-made").clicked() {
                        choice = Some(PrimitiveChoice::HandMade);
                    }
                    for name in self.runs.live_names() {
                        if ui.selectable_label(current == PrimitiveChoice::Run(name.clone()), format!("run {name}")).clicked() {
                            choice = Some(PrimitiveChoice::Run(name));
                        }
                    }
                })
                .response
                .labelled_by(l.id);
            if let Some(c) = choice {
                self.pip_choose(c);
            }
            if let PrimitiveChoice::Run(name) = &current
                && ui.button("Refresh").on_hover_text("take the run's current primitive").clicked()
            {
                let name = name.clone();
                self.pip_choose(PrimitiveChoice::Run(name));
            }
            #[cfg(not(target_arch = "wasm32"))]
            {
                ui.add(egui::TextEdit::singleline(&mut self.pip.file_input).hint_text("policy.safetensors or run dir").desired_width(160.0));
                if ui.button("Open policy").clicked() && !self.pip.file_input.trim().is_empty() {
                    let path = std::path::PathBuf::from(self.pip.file_input.trim());
                    self.pip_open_path(path);
                }
                if ui.add_enabled(self.pip.dialog.is_none(), egui::Button::new("Browse…")).on_hover_text("choose a policy file in a file dialog").clicked() {
                    self.pip.dialog = Some(crate::file_dialog::PendingDialog::pick("Open a primitive", "policy files", &["safetensors"]));
                }
            }
            if self.pip.awaiting.is_some() {
                ui.spinner();
            }
            ui.label(egui::RichText::new(&self.pip.label).weak());
        });
        ui.horizontal_wrapped(|ui| {
            let l = ui.label("Reach budget c");
            if ui.add(egui::DragValue::new(&mut self.state.pip.reach_budget).range(1..=100)).labelled_by(l.id).changed() {
                self.pip.dirty = true;
            }
            if ui.checkbox(&mut self.state.pip.compare, "Compare two variants").changed() {
                self.pip.dirty = true;
            }
            ui.separator();
            if ui.button("Restart").clicked() {
                for s in &mut self.pip.sides {
                    s.cursor = 0;
                }
            }
            if ui.button("Step").on_hover_text("to the end of the next attempt").clicked() {
                self.pip_step();
            }
            let play = if self.pip.playing { "Pause" } else { "Play" };
            if ui.button(play).clicked() {
                self.pip.playing = !self.pip.playing;
            }
            let l = ui.label("speed");
            ui.add(egui::Slider::new(&mut self.state.pip.speed, 1.0..=300.0).logarithmic(true).suffix(" steps/s")).labelled_by(l.id);
        });
    }

    /// Opens a policy file (as the primitive choice), or a checkpoint or run folder's primitive,
    /// off the UI thread ([`PipPanel::opening`]).
    pub fn pip_open_path(&mut self, path: std::path::PathBuf) {
        if path.is_dir() {
            self.pip.open = Some(PolicyOpen::start(path, None));
        } else {
            self.pip_choose(PrimitiveChoice::File(path));
        }
    }

    fn pip_side_ui(&mut self, ui: &mut egui::Ui, k: usize, index: usize) {
        ui.horizontal(|ui| {
            let l = ui.label(if k == 0 { "Variant" } else { "Compare with" });
            let mut v = self.state.pip.variants[k];
            egui::ComboBox::from_id_salt(("pip-variant", k))
                .selected_text(variant_name(v))
                .show_ui(ui, |ui| {
                    ui.selectable_value(&mut v, PipVariant::Paper, variant_name(PipVariant::Paper));
                    ui.selectable_value(&mut v, PipVariant::Authors, variant_name(PipVariant::Authors));
                    let k = match v {
                        PipVariant::FixedWindow { k } => k,
                        _ => 5,
                    };
                    ui.selectable_value(&mut v, PipVariant::FixedWindow { k }, variant_name(PipVariant::FixedWindow { k }));
                })
                .response
                .labelled_by(l.id);
            if let PipVariant::FixedWindow { k: w } = &mut v {
                ui.add(egui::DragValue::new(w).range(1..=100).prefix("k = "));
            }
            if v != self.state.pip.variants[k] {
                self.state.pip.variants[k] = v;
                self.pip.dirty = true;
            }
        });
        let Some(demos) = self.demos.set.clone() else { return };
        let Some(demo) = demos.episodes.get(index) else { return };
        let Some(parsed) = self.pip.sides[k].parsed.clone() else {
            if let Some(job) = &self.pip.job {
                ui.horizontal(|ui| {
                    ui.spinner();
                    ui.label(format!("parsing demo {} (every candidate is a rollout of the primitive)…", job.demo));
                });
            } else {
                ui.label("No parse yet (choose a primitive).");
            }
            return;
        };
        let task = self.task();
        let side = &mut self.pip.sides[k];
        let f = &side.frames;
        if !f.is_empty() {
            let mut c = side.cursor;
            ui.add(egui::Slider::new(&mut c, 0..=f.len() - 1).text("frame"));
            side.cursor = c.min(f.len() - 1);
        }
        let current = f.get(side.cursor).copied();
        let attempt = current.and_then(|(a, _)| parsed.trace.attempts.get(a));
        let failed = parsed.trace.failed_attempts().count();
        ui.label(format!("demo {index}: {} states, {} attempts ({failed} missed), {} segments", demo.observations.len(), parsed.trace.attempts.len(), parsed.trace.segments.len()));
        // What the cursor shows.
        let outcome = attempt.zip(current).map(|(a, (_, step))| outcome(a, step, task.distance_unit()));
        let (status, color) = match (attempt, current, &outcome) {
            (Some(a), Some((i, step)), Some((what, color))) => (
                format!(
                    "attempt {} of {}: s_in = state {}, candidate s_i = state {}, step {step}/{} - {what}",
                    i + 1,
                    parsed.trace.attempts.len(),
                    a.from,
                    a.candidate,
                    a.steps_used
                ),
                *color,
            ),
            _ => ("fixed-window parsing makes no rollouts".to_owned(), ui.visuals().text_color()),
        };
        ui.colored_label(color, status);

        // Scene: reset to s_in, once per state shown (not every frame: a reset rebuilds physics).
        let from = attempt.map_or(0, |a| a.from);
        let (obs, goal) = (&demo.observations[from], &demo.desired_goals[from]);
        let cached = side.scene_cache.as_ref().is_some_and(|(o, g, _)| o == obs && g == goal);
        if !cached {
            match self.pip.env.reset_to_state(obs, goal) {
                Ok(_) => side.scene_cache = Some((obs.clone(), goal.clone(), self.pip.env.scene())),
                Err(e) => {
                    side.scene_cache = None;
                    ui.colored_label(ui.visuals().error_fg_color, e.to_string());
                    return;
                }
            }
        }
        let Some((_, _, scene)) = &side.scene_cache else { return };
        let scene = scene.clone();
        let path: Vec<[f32; 3]> = demo.achieved_goals.iter().map(|g| xyz(task, g)).collect();
        let mut layers = vec![
            Layer::Path { points: path.clone(), color: colors::PATH.gamma_multiply(0.7), width: 2.0 },
            Layer::Dots { points: path.clone(), color: colors::PATH, radius: 0.004 },
        ];
        // Subgoals chosen so far: segments that end at or before the current s_in, all at the end.
        let at_end = current.is_none() || side.cursor + 1 >= f.len();
        let chosen: Vec<[f32; 3]> = parsed.trace.segments.iter().filter(|s| at_end || s.end <= from).map(|s| path[s.end.min(path.len() - 1)]).collect();
        layers.push(Layer::Dots { points: chosen.clone(), color: colors::SUBGOAL, radius: 0.012 });
        for (n, p) in chosen.iter().enumerate() {
            layers.push(Layer::Label { at: *p, text: format!("g{}", n + 1), color: colors::SUBGOAL });
        }
        // The attempt's colour, for its overlays and element bars.
        let attempt_color = outcome.map(|(_, c)| c);
        if let (Some(a), Some((_, step)), Some(c)) = (attempt, current, attempt_color) {
            // Rope configurations: s_in, the candidate and where the rollout is, as whole chains.
            let configs = [(&demo.achieved_goals[a.from], colors::START), (&demo.achieved_goals[a.candidate], c)];
            for (config, color) in configs {
                if let Some(points) = scene_view::chain(task, config) {
                    layers.push(Layer::Path { points: points.clone(), color, width: 2.0 });
                    layers.push(Layer::Dots { points, color, radius: 0.006 });
                }
            }
            if let Some(points) = a.path.get(step).and_then(|g| scene_view::chain(task, g)) {
                layers.push(Layer::Path { points, color: c.gamma_multiply(0.6), width: 4.0 });
            }
            layers.push(Layer::Ring { at: path[a.from], color: colors::START, radius: 0.02, width: 2.5 });
            layers.push(Layer::Label { at: path[a.from], text: "s_in".into(), color: colors::START });
            layers.push(Layer::Ring { at: path[a.candidate], color: c, radius: 0.025, width: 2.5 });
            layers.push(Layer::Label { at: path[a.candidate], text: "s_i".into(), color: c });
            let rollout: Vec<[f32; 3]> = a.path.iter().take(step + 1).map(|g| xyz(task, g)).collect();
            layers.push(Layer::Path { points: rollout.clone(), color: c, width: 3.0 });
            if let Some(&tip) = rollout.last() {
                layers.push(Layer::Dots { points: vec![tip], color: c, radius: 0.008 });
            }
        }
        // Room below the scene for the element bars, on the kitchen.
        let h = (ui.available_height() - if task.element_goals().is_some() { 200.0 } else { 150.0 }).max(200.0);
        let mut view = std::mem::take(&mut side.view);
        view.show(ui, egui::vec2(ui.available_width(), h), &scene, &layers);
        self.pip.sides[k].view = view;
        // The kitchen's element subgoals: where s_in, the candidate and the rollout stand.
        if let (Some(a), Some((_, step)), Some(c)) = (attempt, current, attempt_color) {
            let now = a.path.get(step).map_or(&[][..], Vec::as_slice);
            let marks = [("s_in", &demo.achieved_goals[a.from][..], colors::START), ("s_i", &demo.achieved_goals[a.candidate][..], c), ("now", now, colors::RUNNING)];
            scene_view::element_bars(ui, task, &marks);
        }

        // Segments and failed attempts; a click jumps there.
        let mut jump = None;
        egui::ScrollArea::vertical().id_salt(("pip-attempts", k)).max_height(140.0).show(ui, |ui| {
            let segs: Vec<String> = parsed.trace.segments.iter().map(|s| format!("{}->{}", s.start, s.end)).collect();
            ui.label(format!("Segments: {}", if segs.is_empty() { "none".into() } else { segs.join("  ") }));
            for (i, a) in parsed.trace.attempts.iter().enumerate() {
                if a.reached {
                    continue;
                }
                let selected = current.is_some_and(|(c, _)| c == i);
                let text = format!("attempt {:>3}: {:>3} -> {:>3} missed, closest {:.3} {}", i + 1, a.from, a.candidate, a.closest_distance, task.distance_unit());
                if ui.add(egui::Button::selectable(selected, egui::RichText::new(text).monospace().color(colors::MISSED))).clicked() {
                    jump = Some(i);
                }
            }
        });
        if let Some(i) = jump {
            self.pip_jump(k, i);
        }
    }
}
