//! Every setting of a training run, grouped as the config file is: [`TrainConfig`].
//!
//! The file (`config.toml`, version 2):
//!
//! ```toml
//! version = 2
//! preset = "authors"   # optional, partial files only: cpu, paper, authors, or a list
//! method = "crisp-irl"
//! seed = 0
//! device = "cpu"       # where the learners train: cpu or wgpu
//! [task]         # name, demos, demo_count, train_instances
//! [budget]       # epochs, updates, batch rows, replay, evaluation
//! [protocol]     # success rule, the low level's stop, the table-top view, exploration, relabelling
//! [pip]          # the parser, its reach budget and period, RPL's window
//! [regularizer]  # psi, the RL term's weight, the BC reduction, the discriminator's rows, [regularizer.discriminator]
//! [high]         # the high level's SAC
//! [low]          # the low level's SAC
//! [normalizer]   # observation normalization, the maze grid's factor
//! [baselines]    # settings only a baseline reads (HIER-NEG, HAC, SAGA)
//! [diagnostics]  # switches our own diagnostics added; off, none of them is the paper's
//! ```
//!
//! [`TrainConfig::from_toml`] is the one reader (the CLI, the workbench's editor and
//! checkpoints use it). A file `crisp train` writes says `resolved = true` and holds every field;
//! it is read as written. Any other file is **partial**: laid over a base (the task's preset, or
//! the config being edited), table by table, so `[regularizer] psi = 0.01` changes just that. A
//! file without `version` is version 1, today's flat layout before the grouping: it is migrated
//! ([`v1`]), so every committed `config.toml` reruns as it ran.
//!
//! Each field's doc says where its default comes from: the paper (with its section), the
//! authors' code (`docs/paper-settings.md`), or our own measurement (with where it is written).

use std::path::{Path, PathBuf};

use crisp_env::TaskKind;
pub use crisp_learn::Compute;
use crisp_learn::sac::SacConfig;

pub use crate::method::Method;
use crate::method::Regularizer;
pub use crate::view::{GridView, ObservationView, View};

mod groups;
mod v1;
mod validate;

pub use crisp_learn::bc::Reduction;
pub use groups::{BaselineSettings, Budget, Diagnostics, DiscPolicyStates, NormalizerSettings, PipRule, PipSettings, Protocol, RegularizerSettings, SuccessRule, TaskSettings};

/// The version of the config file this build writes.
pub const CONFIG_VERSION: i64 = 2;

/// What is wrong with a config: the file (when it came from one), the field (when one is to
/// blame) and the problem. Shown as `FILE: invalid config: FIELD: PROBLEM`.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{}{}{problem}", file.as_ref().map(|f| format!("{}: invalid config: ", f.display())).unwrap_or_default(), field.as_ref().map(|f| format!("{f}: ")).unwrap_or_default())]
pub struct ConfigError {
    /// The file the config came from.
    pub file: Option<PathBuf>,
    /// The field to blame, as a dotted path (`budget.batch_size`).
    pub field: Option<String>,
    /// What is wrong.
    pub problem: String,
}

impl ConfigError {
    /// An error about `field`.
    pub fn field(field: impl Into<String>, problem: impl Into<String>) -> Self {
        Self { file: None, field: Some(field.into()), problem: problem.into() }
    }

    /// An error about the file as a whole.
    pub fn whole(problem: impl Into<String>) -> Self {
        Self { file: None, field: None, problem: problem.into() }
    }

    /// The same error, naming the file it came from.
    #[must_use]
    pub fn in_file(self, file: &Path) -> Self {
        Self { file: Some(file.to_path_buf()), ..self }
    }
}

/// A named set of choices a config starts from (`--preset NAME`, or `preset = "NAME"` in a
/// partial config file).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, schemars::JsonSchema, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Preset {
    /// Ours: [`TrainConfig::default`], the authors' settings on 3x256 networks and batch 256.
    #[default]
    Cpu,
    /// The paper's table: [`TrainConfig::paper`] (3x512, batch 1024).
    Paper,
    /// The authors' scoring and training choices over the base: [`TrainConfig::authors`].
    Authors,
}

impl Preset {
    /// Every preset, in the order `--help` lists them.
    pub const ALL: [Preset; 3] = [Preset::Cpu, Preset::Paper, Preset::Authors];

    /// The name on the command line and in files.
    pub fn name(self) -> &'static str {
        match self {
            Preset::Cpu => "cpu",
            Preset::Paper => "paper",
            Preset::Authors => "authors",
        }
    }
}

impl std::fmt::Display for Preset {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Preset {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Self::ALL.into_iter().find(|p| p.name() == s).ok_or_else(|| format!("unknown preset {s:?}; expected one of cpu, paper, authors"))
    }
}

/// A training run.
#[derive(Clone, Debug, PartialEq, serde::Serialize, schemars::JsonSchema, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrainConfig {
    /// The algorithm.
    pub method: Method,
    /// Seed of everything random in the run.
    pub seed: u64,
    /// Where the learners train: `cpu` (burn's flex backend; our default, the one device every
    /// build has) or `wgpu` (burn's GPU backend, in builds with the `wgpu` feature).
    /// Policies act on the CPU whatever this says (`crisp_learn::compute`).
    pub device: Compute,
    /// The task and its instances.
    pub task: TaskSettings,
    /// How much the run trains and evaluates.
    pub budget: Budget,
    /// Exploration and relabelling.
    pub protocol: Protocol,
    /// PIP and RPL's parser.
    pub pip: PipSettings,
    /// The regularizers' weights and the discriminator.
    pub regularizer: RegularizerSettings,
    /// The high-level learner. Its `action_l2` is 0 in every preset: the high level's actions
    /// are subgoal positions (the goal box mapped to `[-1, 1]`), and the authors' penalty of 1.0
    /// pulls every subgoal toward the workspace's centre; without it crisp-irl went from 0.21
    /// to 0.27 test success at 300 epochs on the maze (our measurement,
    /// `docs/results/diagnostics/README.md`). The low level keeps the penalty (1.0).
    pub high: SacConfig,
    /// The low-level learner (the primitive), or the flat agent.
    pub low: SacConfig,
    /// Observation normalization.
    pub normalizer: NormalizerSettings,
    /// Settings only a baseline reads.
    pub baselines: BaselineSettings,
    /// Our diagnostic switches.
    pub diagnostics: Diagnostics,
}

impl Default for TrainConfig {
    /// The CPU preset: the authors' settings on 3x256 networks and batch 256, to fit two cores.
    fn default() -> Self {
        Self {
            method: Method::CrispIrl,
            seed: 0,
            device: Compute::Cpu,
            task: TaskSettings::default(),
            budget: Budget::default(),
            protocol: Protocol::default(),
            pip: PipSettings::default(),
            regularizer: RegularizerSettings::default(),
            high: SacConfig { action_l2: 0.0, ..SacConfig::default() },
            low: SacConfig::default(),
            normalizer: NormalizerSettings::default(),
            baselines: BaselineSettings::default(),
            diagnostics: Diagnostics::default(),
        }
    }
}

/// Lays `over` onto `base`: nested tables merge key by key (a partial `[high]`, or a `[task]`
/// that sets `demos`, which the base leaves unset), anything else replaces: values, and a table
/// that names another variant of an enum than the one `base` holds (both one key, not the same).
fn overlay(base: &mut toml::Table, over: toml::Table) {
    let other_variant = |b: &toml::Table, o: &toml::Table| b.len() == 1 && o.len() == 1 && b.keys().ne(o.keys());
    for (key, value) in over {
        match (base.get_mut(&key), value) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) if !other_variant(b, &o) => overlay(b, o),
            (_, value) => {
                base.insert(key, value);
            }
        }
    }
}

/// A TOML decoding error as a [`ConfigError`], naming the field where serde says which.
fn decode_error(e: &toml::de::Error) -> ConfigError {
    let message = e.message().to_owned();
    // A bad value's message ends in the key's path on a line of its own: "unknown variant `x`,
    // expected ...\nin `protocol.success_rule`"; that path is the field, the first line the problem.
    let text = e.to_string();
    let mut lines = text.trim().lines();
    let first = lines.next().unwrap_or_default().to_owned();
    let path = lines.find_map(|l| l.trim().strip_prefix("in `").and_then(|rest| rest.strip_suffix('`')).map(str::to_owned));
    if let Some(path) = path {
        return ConfigError { file: None, field: Some(path), problem: first };
    }
    // serde names an unknown field in backticks: "unknown field `psy`, expected ...".
    let field = message.strip_prefix("unknown field `").and_then(|rest| rest.split('`').next()).map(str::to_owned);
    // One line: where ("TOML parse error at line 2, column 14", when toml says) and what.
    let problem = if first.starts_with("TOML parse error") && first != message.trim() { format!("{first}: {}", message.trim()) } else { message.trim().to_owned() };
    ConfigError { file: None, field, problem: problem.replace('\n', " ") }
}

/// [`decode_error`] for an error in parsing `text`, quoting the line it points at.
fn parse_error(e: &toml::de::Error, text: &str) -> ConfigError {
    let mut error = decode_error(e);
    if let Some(span) = e.span() {
        let start = text[..span.start.min(text.len())].rfind('\n').map_or(0, |i| i + 1);
        let line = text[start..].lines().next().unwrap_or_default().trim();
        if !line.is_empty() {
            error.problem = format!("{} (in `{line}`)", error.problem);
        }
    }
    error
}

impl TrainConfig {
    /// This config on `task`, with the task's settings from the authors' code
    /// (`docs/paper-settings.md`): the regularizer weight `psi` (maze and kitchen 0.001; pick,
    /// bin, hollow, rope 0.005), the epochs of the published curves (maze and pick 2100, bin
    /// 2400, hollow 3500, rope 600, kitchen 1900), the PIP period `p` (50; rope and kitchen 100),
    /// the PIP reach budget (15; rope 5, kitchen 17), and PIP's rule: the paper's, but on the
    /// kitchen the authors' PIP, their rule and their skip of candidates near the previous
    /// subgoal (0.4). Like the others these are the task's, whatever `self` held.
    #[must_use]
    pub fn with_task(self, task: TaskKind) -> Self {
        // `paper_task` maps each variant to its paper task; the variants are listed for the
        // match to be exhaustive.
        let (psi, epochs, period, reach_budget) = match task.paper_task() {
            TaskKind::Maze | TaskKind::MazeEasy | TaskKind::MazeSmall => (0.001, 2100, 50, 15),
            TaskKind::Pick | TaskKind::PickEasy => (0.005, 2100, 50, 15),
            TaskKind::Bin | TaskKind::BinEasy => (0.005, 2400, 50, 15),
            TaskKind::Hollow | TaskKind::HollowEasy => (0.005, 3500, 50, 15),
            TaskKind::Rope | TaskKind::RopeFree => (0.005, 600, 100, 5),
            TaskKind::Kitchen | TaskKind::KitchenEasy => (0.001, 1900, 100, 17),
        };
        // The kitchen's element subgoals take the authors' PIP: their skip of candidates near the
        // previous subgoal, and their rule (the first unreachable state labels the segment).
        // Under Algorithm 1's rule the first state 0.4 away is out of the primitive's reach in
        // `c` steps, so nothing is labelled before the goal: 1.00 segment per demo with the
        // hand-made primitive against the authors' rule's 3.00 (our measurement,
        // docs/results/fidelity.md). kitchen-easy keeps the whole-state subgoals it ran with.
        let (min_subgoal_step, variant) = if task == TaskKind::Kitchen { (0.4, PipRule::Authors) } else { (0.0, PipRule::Paper) };
        Self {
            task: TaskSettings { name: task, ..self.task },
            regularizer: RegularizerSettings { psi, ..self.regularizer },
            budget: Budget { epochs, ..self.budget },
            pip: PipSettings { variant, reach_budget, period, min_subgoal_step, ..self.pip },
            ..self
        }
    }

    /// The paper's table (Appendix; the authors' code): 3 x 512 networks, batch 1024 with 128
    /// expert rows in the RL batch, the grid unscaled.
    pub fn paper() -> Self {
        let base = Self::default();
        Self {
            budget: Budget { batch_size: 1024, expert_rl_rows: 128, ..base.budget.clone() },
            normalizer: NormalizerSettings { grid_scale: 1.0, ..base.normalizer.clone() },
            high: SacConfig { action_l2: 0.0, ..SacConfig::paper() },
            low: SacConfig::paper(),
            ..base
        }
    }

    /// A smoke test of the whole loop: 2 x 32 networks, 20 epochs, 2 updates per epoch,
    /// evaluations of 5 episodes every 5 epochs, `D_g` rebuilt every 10 epochs from 10 demos.
    /// Checks that everything runs; it does not learn the task.
    pub fn smoke() -> Self {
        let net = SacConfig { hidden: vec![32, 32], ..SacConfig::default() };
        let base = Self::default();
        Self {
            budget: Budget { epochs: 20, updates_per_epoch: 2, batch_size: 32, expert_batch: 16, expert_rl_rows: 8, eval_every: 5, eval_episodes: 5, ..base.budget.clone() },
            task: TaskSettings { demo_count: Some(10), ..base.task.clone() },
            pip: PipSettings { period: 10, ..base.pip.clone() },
            high: SacConfig { action_l2: 0.0, ..net.clone() },
            low: net,
            ..base
        }
    }

    /// The authors' preset laid over this config (`--preset authors`, `preset = "authors"`):
    /// every scoring and training choice of the authors' code (`docs/paper-settings.md`, "How
    /// the authors' code scores"), and nothing else: network sizes, batch, budget and the task's
    /// settings stay this config's (the CPU preset's, or the paper's 3x512 with `--paper`).
    /// Success at the last step with the low level running all `c` steps, the BC term summed
    /// over its rows, the discriminator on the agent's replay states, no exploration but SAC's
    /// own sampling, and on pick, bin and hollow the 9-value observation.
    #[must_use]
    pub fn authors(self) -> Self {
        let tabletop = self.task.name.tabletop().is_some();
        self.with(|c| {
            c.protocol.success_rule = SuccessRule::Final;
            c.protocol.low_stop_on_reach = false;
            c.protocol.random_eps = 0.0;
            c.protocol.noise_eps = 0.0;
            c.protocol.observation = if tabletop { ObservationView::Authors9 } else { ObservationView::Full };
            c.regularizer.bc_reduction = Reduction::Sum;
            c.regularizer.disc_policy_states = DiscPolicyStates::Replay;
        })
    }

    /// `preset` laid over this config: [`Preset::Cpu`] and [`Preset::Paper`] set the tables the
    /// two differ in (networks, batch, expert RL rows, grid scale), [`Preset::Authors`] the
    /// authors' scoring and training choices ([`TrainConfig::authors`]); so `paper` then
    /// `authors` is the authors' protocol on the paper's networks.
    #[must_use]
    pub fn with_preset(self, preset: Preset) -> Self {
        match preset {
            Preset::Cpu => self.with_tables_of(&Self::default()),
            Preset::Paper => self.with_tables_of(&Self::paper()),
            Preset::Authors => self.authors(),
        }
    }

    /// This config with the tables the CPU and paper presets differ in (the networks, the batch,
    /// its expert RL rows, the grid scale) taken from `preset`.
    fn with_tables_of(self, preset: &TrainConfig) -> Self {
        Self {
            budget: Budget { batch_size: preset.budget.batch_size, expert_rl_rows: preset.budget.expert_rl_rows, ..self.budget },
            normalizer: NormalizerSettings { grid_scale: preset.normalizer.grid_scale, ..self.normalizer },
            high: preset.high.clone(),
            low: preset.low.clone(),
            ..self
        }
    }

    /// What the networks see of an observation: `diagnostics.grid_view` on the maze,
    /// `protocol.observation` on the table-top tasks.
    pub fn view(&self) -> View {
        View { grid: self.diagnostics.grid_view, observation: self.protocol.observation }
    }

    /// This config with `f` applied: `TrainConfig::smoke().with(|c| c.budget.epochs = 3)`.
    #[must_use]
    pub fn with(mut self, f: impl FnOnce(&mut Self)) -> Self {
        f(&mut self);
        self
    }

    /// Reads a config file's text. A file that says `resolved = true` (one `crisp train`
    /// wrote) is read as written. Any other file is partial, laid over `base` table by table. A
    /// file without `version` is version 1 and is migrated first ([`v1`]). Unknown fields are
    /// errors that name them.
    pub fn from_toml(text: &str, base: &TrainConfig) -> Result<Self, ConfigError> {
        let mut table: toml::Table = toml::from_str(text).map_err(|e| parse_error(&e, text))?;
        let version = match table.remove("version") {
            None => 1,
            Some(toml::Value::Integer(v)) => v,
            Some(other) => return Err(ConfigError::field("version", format!("must be an integer, got {other}"))),
        };
        let resolved = match table.remove("resolved") {
            None => false,
            Some(toml::Value::Boolean(b)) => b,
            Some(other) => return Err(ConfigError::field("resolved", format!("must be true or false, got {other}"))),
        };
        // `preset = "authors"` (or a list, `["paper", "authors"]`) in a partial file is laid over
        // the base before the file's own fields; a resolved file holds every field as written.
        let presets = match table.remove("preset") {
            None => Vec::new(),
            Some(toml::Value::String(p)) => vec![p],
            Some(toml::Value::Array(list)) => list
                .into_iter()
                .map(|v| v.as_str().map(str::to_owned).ok_or_else(|| ConfigError::field("preset", format!("expected preset names, got {v}"))))
                .collect::<Result<_, _>>()?,
            Some(other) => return Err(ConfigError::field("preset", format!("expected a preset name (cpu, paper, authors), got {other}"))),
        };
        let presets: Vec<Preset> = presets.iter().map(|p| p.parse().map_err(|e: String| ConfigError::field("preset", e))).collect::<Result<_, _>>()?;
        let (table, resolved) = match version {
            1 if v1::is_resolved(&table) => (v1::migrate(v1::complete(table).map_err(ConfigError::whole)?).map_err(ConfigError::whole)?, true),
            1 => (v1::migrate(table).map_err(ConfigError::whole)?, resolved),
            CONFIG_VERSION => (table, resolved),
            v => return Err(ConfigError::field("version", format!("version {v} is newer than this build reads ({CONFIG_VERSION})"))),
        };
        if resolved {
            return toml::Value::Table(table).try_into().map_err(|e: toml::de::Error| decode_error(&e));
        }
        let base = presets.into_iter().fold(base.clone(), Self::with_preset);
        let toml::Value::Table(mut merged) = toml::Value::try_from(&base).map_err(|e| ConfigError::whole(e.to_string()))? else {
            return Err(ConfigError::whole("a config encodes as a TOML table"));
        };
        overlay(&mut merged, table);
        toml::Value::Table(merged).try_into().map_err(|e: toml::de::Error| decode_error(&e))
    }

    /// Reads a config file: [`TrainConfig::from_toml`] with errors that name the file.
    pub fn from_file(path: &Path, base: &TrainConfig) -> Result<Self, ConfigError> {
        let text = std::fs::read_to_string(path).map_err(|e| ConfigError::whole(format!("cannot read: {e}")).in_file(path))?;
        Self::from_toml(&text, base).map_err(|e| e.in_file(path))
    }

    /// The config as a resolved file (`version = 2`, `resolved = true`, every field): what
    /// `crisp train` writes beside a run and into each checkpoint.
    pub fn to_toml(&self) -> Result<String, ConfigError> {
        let body = toml::to_string_pretty(self).map_err(|e| ConfigError::whole(format!("cannot encode the config: {e}")))?;
        Ok(format!("version = {CONFIG_VERSION}\nresolved = true\n{body}"))
    }

    /// The low level's (or the flat policy's) learner: [`TrainConfig::low`] with the RL term's
    /// weight its regularizer asks for (`rl_weight` beside a regularizer, 0 for pure imitation,
    /// 1 without one).
    pub fn low_sac(&self) -> SacConfig {
        self.level_sac(&self.low, self.method.spec().low)
    }

    /// The high level's learner, as [`TrainConfig::low_sac`] for the low one.
    pub fn high_sac(&self) -> SacConfig {
        self.level_sac(&self.high, self.method.spec().high)
    }

    fn level_sac(&self, base: &SacConfig, regularizer: Regularizer) -> SacConfig {
        let rl_weight = match regularizer {
            Regularizer::None => 1.0,
            Regularizer::Lsgan | Regularizer::Bc => self.regularizer.rl_weight,
            Regularizer::Imitation => 0.0,
        };
        SacConfig { rl_weight, ..base.clone() }
    }
}

#[cfg(test)]
mod tests;
