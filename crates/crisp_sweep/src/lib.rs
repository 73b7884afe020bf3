//! Sweeps: a grid of training runs described by one file, run anywhere, collected in one place.
//!
//! - A **sweep file** (`*.sweep.toml`, [`SweepFile`]) names tasks, methods, seeds and epochs, a
//!   `[config]` overlay laid over every run, named `[[variant]]` overlays, and the evaluations
//!   each final checkpoint gets (`[[eval]]`: instance ranges; both success rules always).
//! - [`plan`] resolves it into a [`Manifest`]: one [`Entry`] per run, with its id
//!   (`task/variant/method-seedK`), its resolved config and its folder, in a fixed order (task,
//!   variant, method, seed), so the same file gives the same manifest and an entry's index (a
//!   Slurm array index) is stable. [`write_plan`] writes it and refuses to replace a different
//!   one.
//! - Running an entry (training with resume, the evaluations, SIGTERM handling) is the CLI's
//!   `crisp sweep run`; this crate holds what it leaves in the run's folder: [`RunResult`]
//!   (`result.json`) and the [`markers`] `DONE`, `FAILED` and `RUNNING`, read back by [`state`].
//! - [`slurm`] writes a job array script; [`collect`] turns a sweep folder into `summary.csv`,
//!   `curves.csv` (mean, min, max and an IQM with a bootstrap band over seeds) and the
//!   `docs/results` tree that the report scripts and the workbench read.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crisp::config::{Method, TrainConfig};
use crisp_env::TaskKind;

pub mod check;
pub mod collect;
pub mod compare;
pub mod instances;
pub mod markers;
pub mod slurm;
pub mod stats;

pub use check::{Adopted, Check, adopt, check, last_row};
pub use collect::{CollectSummary, collect};
pub use instances::{parse_instances, split_name};
pub use markers::{RunState, state};

/// What went wrong with a sweep file, a manifest or a sweep folder: one line that names the
/// file (and the field or run) to blame.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct SweepError(pub String);

impl SweepError {
    fn new(what: impl Into<String>) -> Self {
        Self(what.into())
    }

    fn io(path: &Path, e: &std::io::Error) -> Self {
        Self(format!("{}: {e}", path.display()))
    }
}

/// The manifest's file name inside a sweep folder.
pub const MANIFEST: &str = "manifest.json";
/// The copy of the sweep file a plan keeps beside its manifest.
pub const SWEEP_COPY: &str = "sweep.toml";
/// The format of [`Manifest`] this build writes.
pub const MANIFEST_FORMAT: u32 = 1;

/// Epochs between checkpoints when the sweep file does not say (ours: a run killed or
/// preempted loses at most this many epochs; a checkpoint of the CPU preset is a few MB).
pub const DEFAULT_CHECKPOINT_EVERY: usize = 50;
/// Checkpoints kept per run when the sweep file does not say (ours: the newest two, so that a
/// run killed while writing one still has the one before).
pub const DEFAULT_KEEP_LAST: usize = 2;

/// A sweep file, `*.sweep.toml`:
///
/// ```toml
/// name = "maze-easy-protocol"
/// tasks = ["maze-easy", "pick-easy"]
/// methods = ["crisp-irl", "bc"]
/// seeds = [0, 1, 2]
/// epochs = 300                      # every task's, unless epochs_for names it
/// epochs_for = { pick-easy = 500 }
/// paper = false                     # start from the paper's table (3x512) instead of ours
///
/// [config]                          # laid over every run's task preset (a partial config.toml)
/// budget = { eval_every = 25 }
///
/// [[variant]]                       # named overlays, laid over [config]; none: one "default"
/// name = "cpu"
/// [[variant]]
/// name = "authors"
/// config = { preset = "authors" }
///
/// [[eval]]                          # each final checkpoint's evaluations; none: train and test
/// name = "train"
/// instances = "train"               # train, test, val, or A..B
/// [[eval]]
/// name = "test"
/// instances = "test"
/// ```
#[derive(Clone, Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepFile {
    /// The sweep's name: letters, digits, `.`, `_` and `-` (it names Slurm jobs and folders).
    pub name: String,
    /// Task names ([`TaskKind`]).
    pub tasks: Vec<String>,
    /// Method names ([`Method`]).
    pub methods: Vec<String>,
    /// Seeds of every (task, variant, method).
    pub seeds: Vec<u64>,
    /// Epochs of every run, unless [`SweepFile::epochs_for`] names its task; without either,
    /// the resolved config's.
    pub epochs: Option<usize>,
    /// Epochs per task name.
    #[serde(default)]
    pub epochs_for: BTreeMap<String, usize>,
    /// Start from the paper's table ([`TrainConfig::paper`]) instead of the CPU preset.
    #[serde(default)]
    pub paper: bool,
    /// Epochs between checkpoints ([`DEFAULT_CHECKPOINT_EVERY`]).
    pub checkpoint_every: Option<usize>,
    /// Checkpoints kept per run ([`DEFAULT_KEEP_LAST`]).
    pub keep_last: Option<usize>,
    /// A partial config laid over every run's task preset.
    #[serde(default)]
    pub config: toml::Table,
    /// Named overlays, laid over [`SweepFile::config`]; none means one variant, `default`.
    #[serde(default, rename = "variant")]
    pub variants: Vec<Variant>,
    /// The evaluations of each final checkpoint; none means `train` and `test`.
    #[serde(default, rename = "eval")]
    pub evals: Vec<EvalSpec>,
    /// Where the sweep's results are committed ([`Publish`]): `crisp sweep collect --publish`
    /// writes each finished run there, `crisp sweep check` compares the committed configs with
    /// the planned ones.
    pub publish: Option<Publish>,
}

/// Where a sweep's per-run folders are committed, relative to the folder `crisp` runs in (the
/// repository root).
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(untagged)]
pub enum Publish {
    /// The collected tree's layout under one root: `ROOT/<task>-<variant>/<method>-seed<k>/`
    /// (`publish = "docs/results/protocol"`).
    Root(String),
    /// A folder per `task/variant`, each holding `<method>-seed<k>/` (`publish = {
    /// "maze-easy/default" = "docs/results/maze" }`), the layout of the older benchmarks.
    Map(BTreeMap<String, String>),
}

/// A named overlay of a sweep (`[[variant]]`).
#[derive(Clone, Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Variant {
    /// Its name, in run ids and folders.
    pub name: String,
    /// A partial config (may say `preset = "authors"`).
    #[serde(default)]
    pub config: toml::Table,
}

/// One evaluation of each final checkpoint (`[[eval]]`).
#[derive(Clone, Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EvalSpec {
    /// Its name: `eval_<name>.json` in the results tree, `<name>_ever` / `<name>_final` in
    /// `summary.csv`.
    pub name: String,
    /// `train`, `test`, `val` or `A..B` ([`parse_instances`]).
    pub instances: String,
    /// Episodes (default: one per instance).
    pub episodes: Option<usize>,
}

/// A planned sweep: every run, resolved. Written as `manifest.json`.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// [`MANIFEST_FORMAT`].
    pub format: u32,
    /// The sweep's name.
    pub sweep: String,
    /// Epochs between checkpoints.
    pub checkpoint_every: usize,
    /// Checkpoints kept per run.
    pub keep_last: usize,
    /// Where the results are committed.
    #[serde(default)]
    pub publish: Option<Publish>,
    /// The runs, in index order.
    pub entries: Vec<Entry>,
}

/// One run of a sweep.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Entry {
    /// Its position in [`Manifest::entries`]: the Slurm array index.
    pub index: usize,
    /// `task/variant/method-seedK`.
    pub id: String,
    pub task: String,
    pub variant: String,
    pub method: String,
    pub seed: u64,
    pub epochs: usize,
    /// Its folder, relative to the sweep folder (`runs/<id>`).
    pub folder: String,
    /// The resolved config (`config.toml` as `crisp train` writes it).
    pub config: String,
    /// The evaluations of its final checkpoint.
    pub evals: Vec<Evaluation>,
}

impl Entry {
    /// Its folder inside sweep folder `dir`.
    pub fn dir(&self, dir: &Path) -> PathBuf {
        dir.join(&self.folder)
    }

    /// Its committed folder under `publish`, if `publish` names one for its task and variant.
    pub fn published(&self, publish: &Publish) -> Option<PathBuf> {
        let run = format!("{}-seed{}", self.method, self.seed);
        match publish {
            Publish::Root(root) => Some(Path::new(root).join(format!("{}-{}", self.task, self.variant)).join(run)),
            Publish::Map(map) => map.get(&format!("{}/{}", self.task, self.variant)).map(|f| Path::new(f).join(run)),
        }
    }

    /// Its config.
    pub fn train_config(&self) -> Result<TrainConfig, SweepError> {
        TrainConfig::from_toml(&self.config, &TrainConfig::default()).map_err(|e| SweepError(format!("{}: {e}", self.id)))
    }
}

/// One resolved evaluation of an entry.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Evaluation {
    pub name: String,
    /// `[start, end)`.
    pub instances: [u64; 2],
    pub episodes: usize,
}

/// What `crisp eval --json` prints, and each evaluation of a sweep run (`eval_<name>.json`).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EvalReport {
    pub checkpoint: String,
    pub task: String,
    pub method: String,
    pub seed: u64,
    pub epoch: usize,
    /// `[start, end)` of the instances.
    pub instances: [u64; 2],
    /// train, test, validation, or mixed splits ([`split_name`]).
    pub split: String,
    pub episodes: usize,
    /// The run's own rule, which `success` reports.
    pub success_rule: crisp::config::SuccessRule,
    pub success: f32,
    pub success_ever: f32,
    pub success_final: f32,
    pub nonstationarity: Option<f32>,
    pub redraw_goals: Option<u64>,
    /// `learned`, or `hand-made: <primitive>`. Reports written before the field existed read
    /// as `learned`, the only low level there was.
    #[serde(default = "learned")]
    pub low_level: String,
}

fn learned() -> String {
    "learned".into()
}

/// One named evaluation in [`RunResult::evals`].
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct NamedEval {
    pub name: String,
    #[serde(flatten)]
    pub report: EvalReport,
}

/// What a sweep run writes when it ends (`result.json`), done or failed.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RunResult {
    pub id: String,
    pub index: usize,
    pub task: String,
    pub variant: String,
    pub method: String,
    pub seed: u64,
    pub epochs: usize,
    /// 0: trained and evaluated; 1: failed (see `error`).
    pub exit_status: i32,
    pub error: Option<String>,
    /// Env steps of training, from the last row of `metrics.csv`.
    pub env_steps: Option<u64>,
    /// The last evaluated `test_success` of `metrics.csv`.
    pub final_test_success: Option<f32>,
    pub evals: Vec<NamedEval>,
    /// Seconds of every attempt of this run together (a resumed run adds to the time before).
    pub wall_seconds: f64,
    pub crisp_version: String,
    /// The commit the binary was built from (`-dirty` when its tree had changes), or `unknown`.
    pub git_commit: String,
    pub host: String,
    pub command_line: Vec<String>,
    /// When it ended, seconds since 1970.
    pub ended_unix: u64,
}

impl RunResult {
    /// The file's name in a run folder.
    pub const FILE: &'static str = "result.json";

    /// A result of `entry` with nothing measured yet: exit status 0, no evaluations, and
    /// `unknown` provenance, for the caller to fill in.
    pub fn of(entry: &Entry) -> Self {
        Self {
            id: entry.id.clone(),
            index: entry.index,
            task: entry.task.clone(),
            variant: entry.variant.clone(),
            method: entry.method.clone(),
            seed: entry.seed,
            epochs: entry.epochs,
            exit_status: 0,
            error: None,
            env_steps: None,
            final_test_success: None,
            evals: Vec::new(),
            wall_seconds: 0.0,
            crisp_version: "unknown".into(),
            git_commit: "unknown".into(),
            host: "unknown".into(),
            command_line: Vec::new(),
            ended_unix: 0,
        }
    }

    /// Reads a run folder's `result.json`.
    pub fn load(run: &Path) -> Result<Self, SweepError> {
        let path = run.join(Self::FILE);
        let text = std::fs::read_to_string(&path).map_err(|e| SweepError::io(&path, &e))?;
        serde_json::from_str(&text).map_err(|e| SweepError(format!("{}: {e}", path.display())))
    }

    /// Writes it into run folder `run` (a temporary file, then renamed).
    pub fn save(&self, run: &Path) -> Result<(), SweepError> {
        let path = run.join(Self::FILE);
        let text = serde_json::to_string_pretty(self).map_err(|e| SweepError(format!("{}: {e}", path.display())))?;
        crisp_expert::write_atomically(&path, format!("{text}\n").as_bytes()).map_err(|e| SweepError::io(&path, &e))
    }
}

/// A name that goes into paths and job names: letters, digits, `.`, `_`, `-`, not starting
/// with `.`.
fn check_name(what: &str, name: &str) -> Result<(), SweepError> {
    if name.is_empty() || name.starts_with('.') || !name.chars().all(|c| c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-')) {
        return Err(SweepError(format!("{what} {name:?}: use letters, digits, '.', '_' and '-' (not starting with '.')")));
    }
    Ok(())
}

fn no_duplicates<T: PartialEq + std::fmt::Debug>(what: &str, items: &[T]) -> Result<(), SweepError> {
    for (i, a) in items.iter().enumerate() {
        if items[..i].contains(a) {
            return Err(SweepError(format!("{what}: {a:?} is listed twice")));
        }
    }
    Ok(())
}

/// A partial config table as the text [`TrainConfig::from_toml`] reads (version 2 layout).
fn overlay_text(table: &toml::Table) -> Result<String, SweepError> {
    for key in ["method", "seed", "version", "resolved"] {
        if table.contains_key(key) {
            return Err(SweepError(format!("`{key}` cannot be set in an overlay: the sweep's lists set method and seed, and overlays are always version 2")));
        }
    }
    if table.get("task").and_then(toml::Value::as_table).is_some_and(|t| t.contains_key("name")) {
        return Err(SweepError::new("`task.name` cannot be set in an overlay: the sweep's `tasks` list sets it"));
    }
    let mut t = table.clone();
    t.insert("version".into(), toml::Value::Integer(crisp::config::CONFIG_VERSION));
    toml::to_string(&t).map_err(|e| SweepError(format!("cannot encode an overlay: {e}")))
}

impl SweepFile {
    /// Reads a sweep file's text; `source` names it in errors.
    pub fn parse(text: &str, source: &str) -> Result<Self, SweepError> {
        toml::from_str(text).map_err(|e| SweepError(format!("{source}: {}", e.to_string().trim_end().replace('\n', " "))))
    }
}

/// Resolves a sweep file into its manifest; `source` (the file's path) names it in errors.
/// Every run's config is resolved and validated here, so a bad overlay is refused before any
/// run starts.
pub fn plan(sweep: &SweepFile, source: &str) -> Result<Manifest, SweepError> {
    let err = |what: String| SweepError(format!("{source}: {what}"));
    check_name("name", &sweep.name).map_err(|e| err(e.0))?;
    if sweep.tasks.is_empty() || sweep.methods.is_empty() || sweep.seeds.is_empty() {
        return Err(err("tasks, methods and seeds must each list at least one".into()));
    }
    let tasks: Vec<TaskKind> = sweep.tasks.iter().map(|t| t.parse().map_err(|e: crisp_env::UnknownTask| err(format!("tasks: {e}")))).collect::<Result<_, _>>()?;
    let methods: Vec<Method> = sweep.methods.iter().map(|m| m.parse().map_err(|e: String| err(format!("methods: {e}")))).collect::<Result<_, _>>()?;
    no_duplicates("tasks", &sweep.tasks).map_err(|e| err(e.0))?;
    no_duplicates("methods", &sweep.methods).map_err(|e| err(e.0))?;
    no_duplicates("seeds", &sweep.seeds).map_err(|e| err(e.0))?;
    if sweep.epochs == Some(0) {
        return Err(err("epochs: must be at least 1".into()));
    }
    for (task, &e) in &sweep.epochs_for {
        if !sweep.tasks.contains(task) {
            return Err(err(format!("epochs_for: {task:?} is not one of the sweep's tasks")));
        }
        if e == 0 {
            return Err(err(format!("epochs_for.{task}: must be at least 1")));
        }
    }
    let checkpoint_every = sweep.checkpoint_every.unwrap_or(DEFAULT_CHECKPOINT_EVERY);
    let keep_last = sweep.keep_last.unwrap_or(DEFAULT_KEEP_LAST);
    if keep_last == 0 {
        return Err(err("keep_last: must be at least 1".into()));
    }
    let default_variant = [Variant { name: "default".into(), config: toml::Table::new() }];
    let variants: &[Variant] = if sweep.variants.is_empty() { &default_variant } else { &sweep.variants };
    for v in variants {
        check_name("variant name", &v.name).map_err(|e| err(e.0))?;
    }
    no_duplicates("variant names", &variants.iter().map(|v| v.name.as_str()).collect::<Vec<_>>()).map_err(|e| err(e.0))?;
    let default_evals = [EvalSpec { name: "train".into(), instances: "train".into(), episodes: None }, EvalSpec { name: "test".into(), instances: "test".into(), episodes: None }];
    let eval_specs: &[EvalSpec] = if sweep.evals.is_empty() { &default_evals } else { &sweep.evals };
    let mut evals = Vec::new();
    for e in eval_specs {
        check_name("eval name", &e.name).map_err(|x| err(x.0))?;
        let range = parse_instances(&e.instances).map_err(|x| err(format!("eval {:?}: {x}", e.name)))?;
        let episodes = e.episodes.unwrap_or((range.end - range.start) as usize);
        if episodes == 0 {
            return Err(err(format!("eval {:?}: episodes must be at least 1", e.name)));
        }
        evals.push(Evaluation { name: e.name.clone(), instances: [range.start, range.end], episodes });
    }
    no_duplicates("eval names", &evals.iter().map(|e| e.name.as_str()).collect::<Vec<_>>()).map_err(|e| err(e.0))?;
    let common = overlay_text(&sweep.config).map_err(|e| err(format!("[config]: {}", e.0)))?;
    let mut entries = Vec::new();
    for (&task, task_name) in tasks.iter().zip(&sweep.tasks) {
        let table = if sweep.paper { TrainConfig::paper() } else { TrainConfig::default() }.with_task(task);
        let base = TrainConfig::from_toml(&common, &table).map_err(|e| err(format!("[config] on {task_name}: {e}")))?;
        for v in variants {
            let text = overlay_text(&v.config).map_err(|e| err(format!("variant {:?}: {}", v.name, e.0)))?;
            let varied = TrainConfig::from_toml(&text, &base).map_err(|e| err(format!("variant {:?} on {task_name}: {e}", v.name)))?;
            for (&method, method_name) in methods.iter().zip(&sweep.methods) {
                for &seed in &sweep.seeds {
                    let mut config = varied.clone();
                    config.method = method;
                    config.seed = seed;
                    if let Some(&e) = sweep.epochs_for.get(task_name).or(sweep.epochs.as_ref()) {
                        config.budget.epochs = e;
                    }
                    let id = format!("{task_name}/{}/{method_name}-seed{seed}", v.name);
                    config.validate().map_err(|e| err(format!("{id}: {e}")))?;
                    let text = config.to_toml().map_err(|e| err(format!("{id}: {e}")))?;
                    entries.push(Entry {
                        index: entries.len(),
                        folder: format!("runs/{id}"),
                        id,
                        task: task_name.clone(),
                        variant: v.name.clone(),
                        method: method_name.clone(),
                        seed,
                        epochs: config.budget.epochs,
                        config: text,
                        evals: evals.clone(),
                    });
                }
            }
        }
    }
    if let Some(Publish::Map(map)) = &sweep.publish {
        for key in map.keys() {
            if !entries.iter().any(|e| format!("{}/{}", e.task, e.variant) == *key) {
                return Err(err(format!("publish: {key:?} is no task/variant of this sweep")));
            }
        }
    }
    Ok(Manifest { format: MANIFEST_FORMAT, sweep: sweep.name.clone(), checkpoint_every, keep_last, publish: sweep.publish.clone(), entries })
}

/// What [`write_plan`] did.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PlanOutcome {
    /// The folder had no manifest; it has now.
    Written,
    /// The folder's manifest is this one already.
    UpToDate,
}

/// Writes `manifest` and the sweep file's text into sweep folder `dir` (created). A folder
/// that holds this manifest already is left as it is; one that holds a different manifest is
/// refused, naming the first run that differs, so that no run's folder is reused for another
/// config.
pub fn write_plan(manifest: &Manifest, sweep_text: &str, dir: &Path) -> Result<PlanOutcome, SweepError> {
    let path = dir.join(MANIFEST);
    if path.exists() {
        let old = Manifest::load(dir)?;
        if old == *manifest {
            return Ok(PlanOutcome::UpToDate);
        }
        let what = if old.sweep != manifest.sweep {
            format!("it plans sweep {:?}, this file {:?}", old.sweep, manifest.sweep)
        } else if let Some((a, b)) = old.entries.iter().zip(&manifest.entries).find(|(a, b)| a != b) {
            if a.id == b.id { format!("run {} has another config", a.id) } else { format!("entry {} is {} there, {} here", a.index, a.id, b.id) }
        } else if old.entries.len() != manifest.entries.len() {
            format!("it has {} runs, this plan {}", old.entries.len(), manifest.entries.len())
        } else {
            "its checkpoint settings differ".into()
        };
        return Err(SweepError(format!("{} holds a different plan ({what}): plan into another folder", path.display())));
    }
    std::fs::create_dir_all(dir).map_err(|e| SweepError::io(dir, &e))?;
    let copy = dir.join(SWEEP_COPY);
    crisp_expert::write_atomically(&copy, sweep_text.as_bytes()).map_err(|e| SweepError::io(&copy, &e))?;
    let text = serde_json::to_string_pretty(manifest).map_err(|e| SweepError(format!("{}: {e}", path.display())))?;
    crisp_expert::write_atomically(&path, format!("{text}\n").as_bytes()).map_err(|e| SweepError::io(&path, &e))?;
    Ok(PlanOutcome::Written)
}

impl Manifest {
    /// Reads sweep folder `dir`'s manifest and checks it: the format, every index in place, and
    /// every folder inside the sweep.
    pub fn load(dir: &Path) -> Result<Self, SweepError> {
        let path = dir.join(MANIFEST);
        let text = std::fs::read_to_string(&path).map_err(|e| {
            if e.kind() == std::io::ErrorKind::NotFound {
                SweepError(format!("{}: no manifest here; write one with `crisp sweep plan FILE --out {}`", path.display(), dir.display()))
            } else {
                SweepError::io(&path, &e)
            }
        })?;
        let m: Manifest = serde_json::from_str(&text).map_err(|e| SweepError(format!("{}: {e}", path.display())))?;
        if m.format != MANIFEST_FORMAT {
            return Err(SweepError(format!("{}: format {} (this build reads {MANIFEST_FORMAT})", path.display(), m.format)));
        }
        for (i, e) in m.entries.iter().enumerate() {
            if e.index != i {
                return Err(SweepError(format!("{}: entry {i} says index {}", path.display(), e.index)));
            }
            let folder = Path::new(&e.folder);
            if folder.is_absolute() || folder.components().any(|c| !matches!(c, std::path::Component::Normal(_))) {
                return Err(SweepError(format!("{}: entry {i}'s folder {:?} leaves the sweep folder", path.display(), e.folder)));
            }
        }
        Ok(m)
    }

    /// The entry at `index`, or an error that says how many there are.
    pub fn entry(&self, index: usize) -> Result<&Entry, SweepError> {
        self.entries.get(index).ok_or_else(|| SweepError(format!("--index {index}: the sweep {:?} has {} runs (0..{})", self.sweep, self.entries.len(), self.entries.len())))
    }
}

#[cfg(test)]
mod tests;
