//! Version 1 of the config file, and its one migration to the grouped version 2.
//!
//! Version 1 (every `config.toml` written before the grouped tables, and the partial files
//! made for it) had no `version` key and kept nearly every field at the top level. A file that
//! holds every key a resolved version-1 file always held ([`RESOLVED_KEYS`]) is read as written,
//! each field it lacks meaning what that field meant before it existed (`grid_scale` 1, 100
//! training instances, the CPU preset's value otherwise); [`migrate`] then moves each key to its
//! version-2 table. A partial version-1 file (`psi = 0.01`) is moved the same way and laid over
//! its base.

use crisp_env::TaskKind;
use crisp_learn::discriminator::DiscriminatorConfig;
use crisp_learn::normalizer::NormalizerConfig;
use crisp_learn::sac::SacConfig;

use crate::method::Method;
use crate::pip::{PipConfig, PipVariant};
use crate::view::GridView;

/// A training run as version 1 wrote it: every field at the top level but the learners,
/// the discriminator, the normalizer and PIP. Kept to read those files; see the module doc.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub(super) struct ConfigV1 {
    /// The task (maze, pick, bin, hollow).
    pub task: TaskKind,
    /// The algorithm.
    pub method: Method,
    /// Seed of everything random in the run.
    pub seed: u64,
    /// Epochs; one epoch = one training episode, then the updates (paper-settings.md).
    pub epochs: usize,
    /// Gradient updates per level per epoch (10).
    pub updates_per_epoch: usize,
    /// Batch rows per update (paper 1024; CPU preset 256).
    pub batch_size: usize,
    /// Rows of each batch's regularizer drawn from the expert data (128).
    pub expert_batch: usize,
    /// Rows of each RL batch (critic and actor) drawn from the expert replay, the rest from the
    /// agent's own: the demos' transitions toward their `D_g` subgoals for the low level, the
    /// `D_g` chains for the high level, HER-relabeled like the agent's own. The authors' code
    /// draws 128 of its 1024 rows there (paper-settings.md; the paper preset does too). The CPU preset
    /// keeps 0, the RL batch on the agent's own experience (the regularizer still sees the
    /// expert rows): 32 of 256 measured no gain on the maze (docs/results/diagnostics/), and 0
    /// keeps the committed runs' configs reproducible.
    pub expert_rl_rows: usize,
    /// Replay capacity in transitions per level (1e7 in the authors' code; 1e6 here).
    pub replay_capacity: usize,
    /// HER relabeling: `k` future goals per real one (4); 0 turns HER off.
    pub her_k: usize,
    /// The primitive's relabeled goals come from at most this many steps ahead in its episode
    /// (0: HER's whole rest of the episode, up to `T = 225` steps on the maze). The primitive
    /// pursues each subgoal for `c` steps, so goals further ahead teach it a reach it is never
    /// asked for. Only hierarchies use it; the flat agent relabels over its whole episode.
    #[serde(default)]
    pub low_her_window: usize,
    /// Store each high-level transition with the subgoal the primitive reached as its action
    /// (HAC's hindsight action transitions) instead of the one proposed, where the primitive
    /// missed. Off in the paper's method.
    #[serde(default)]
    pub high_hindsight_action: bool,
    /// Probability of a uniformly random action while exploring (0.2).
    pub random_eps: f64,
    /// Gaussian noise added to explored actions (0.05).
    pub noise_eps: f32,
    /// Regularizer weight `psi` (paper-settings.md: 0.001 for the maze, 0.005 for pick, bin and
    /// hollow; see [`super::TrainConfig::with_task`]).
    pub psi: f32,
    /// The low level's own regularizer weight, when it should differ from the high level's
    /// `psi` (`None`: both use `psi`, as the paper).
    pub low_psi: Option<f32>,
    /// Weight of the RL term in the actor loss when a regularizer is on (0.001).
    pub rl_weight: f32,
    /// The high-level learner. Its `action_l2` is 0 in both presets: the high level's actions
    /// are subgoal positions (the goal box mapped to `[-1, 1]`), and the authors' action penalty
    /// of 1.0 on them pulls every subgoal toward the workspace's centre (on the maze it proposed
    /// subgoals in a wall cell next to the centre where the goal lay two cells from the start).
    /// Without it crisp-irl went from 0.21 to 0.27 test success at 300 epochs on seed 0
    /// (docs/results/diagnostics/README.md). The low level keeps the penalty (1.0).
    pub high: SacConfig,
    /// The low-level learner (the primitive).
    pub low: SacConfig,
    /// The discriminators of CRISP-IRL and CRISP-RPL.
    pub discriminator: DiscriminatorConfig,
    /// Observation normalization (eps 0.01, clip 5, raw clip 200).
    pub normalizer: NormalizerConfig,
    /// A factor on the normalized wall-grid inputs ([`crisp_env::EnvSpec::grid_dims`], the
    /// maze's 121 cells) of every network, both levels and the discriminators. The paper (and
    /// the paper preset) has 1, every input normalized alike; the CPU preset 0.03. Normalized,
    /// the grid holds nearly all of the input's energy and drowns the gripper position and
    /// goal (6 values) in the first layer: a primitive trained alone on easy reaches gets 0.21
    /// of them after 1000 updates with the grid as it is, 1.00 with it at a tenth, and
    /// crisp-irl on the maze goes from 0.29 to 0.51 test success at 300 epochs with 0.1 and
    /// to 0.57 with 0.03 (3 seeds; docs/results/diagnostics/README.md, the grid-scale runs). A config
    /// written before the field (a resolved config without it) means 1, so those rerun as they
    /// ran; a partial config without it takes its base's value ([`super::TrainConfig::from_toml`]).
    #[serde(default = "unscaled")]
    pub grid_scale: f32,
    /// How every network sees the maze's wall grid: `absolute` (the paper's 11x11 grid as the
    /// observation holds it, and what a config without the field means) or `egocentric` (the
    /// same walls on a 21x21 map centred on the gripper's cell,
    /// [`crisp_env::maze::egocentric_observation`]; maze only). The observation, the demos and
    /// the replay stay as they are; the view is taken where an observation enters a network or
    /// a normalizer. Not the paper's.
    #[serde(default)]
    pub grid_view: GridView,
    /// Training episodes redraw the goal of their training instance
    /// ([`crisp_env::Env::reset_with_redrawn_goal`]: the maze keeps the layout's walls, gates
    /// and start and takes another random room cell), so the agent trains on the 100 training
    /// mazes toward any goal instead of on 100 fixed (maze, goal) pairs. Evaluation keeps the
    /// held-out instances as they are. Off (`false`) is the instances as generated, what a
    /// config without the field means; tasks that cannot redraw a goal refuse `true`.
    pub redraw_train_goals: bool,
    /// How many training instances the training episodes draw from: the paper's 100 (layouts
    /// `0..100`, what a config without the field means), or more, taken from the further blocks
    /// that belong to the training split's class (`300..400`, `600..700`, ...: [`crisp_env::Split::instance`]; for the maze the
    /// fingerprint class that keeps them apart from every test and validation layout). A
    /// diagnostic of how far the agents generalize from 100 mazes. The bundled demos stay on
    /// `0..100`; `crisp demos --instances N` makes demos on the same N instances.
    #[serde(default = "paper_train_instances")]
    pub train_instances: usize,
    /// Hindsight goals for the high level's expert rows (the discriminator's `D_g` of Eq. 1, or
    /// BC's targets): besides its row toward the demo's final goal, every `D_g` transition
    /// `(s, s_g)` is also an expert row toward each later state of its demo, from the subgoal
    /// itself on (a subgoal on a demo's path is as good a subgoal toward any later point of
    /// that path). Multiplies the high level's expert goals about tenfold on the maze's
    /// demos. Off (`false`) is the paper's `D_g`, and what a config without the field means.
    pub relabel_expert_goals: bool,
    /// PIP settings (variant, reach budget `c`).
    pub pip: PipConfig,
    /// `D_g` is rebuilt every `pip_period` epochs (`p`: 50 for the maze).
    pub pip_period: usize,
    /// RPL's window `k` in demo states for fixed-window parsing.
    pub rpl_window: usize,
    /// HIER-NEG's extra reward when the primitive misses its subgoal (-1).
    pub miss_penalty: f32,
    /// HAC's subgoal-testing rate `lambda`: the share of training subgoals tried with the
    /// primitive acting without noise, a miss then penalized by `-H` (0.3, Levy et al.).
    pub subgoal_test_prob: f64,
    /// SAGA's window: the discriminator's "achievable" subgoals are the states the primitive
    /// reached in the newest this many high-level episodes (20; the current primitive's reach,
    /// as SAGA relabels from recent low-level trajectories).
    pub saga_recent_episodes: usize,
    /// Evaluate every this many epochs (and at the end).
    pub eval_every: usize,
    /// Evaluation episodes on the test layouts, deterministic actions (100).
    pub eval_episodes: usize,
    /// The demo file (the task's bundled demos when empty).
    pub demos: Option<std::path::PathBuf>,
    /// How many demos to use (all when `None`; the paper uses 100).
    pub demo_count: Option<usize>,
}

pub(super) const RESOLVED_KEYS: [&str; 23] = [
    "task",
    "method",
    "seed",
    "epochs",
    "updates_per_epoch",
    "batch_size",
    "expert_batch",
    "replay_capacity",
    "her_k",
    "random_eps",
    "noise_eps",
    "psi",
    "rl_weight",
    "pip_period",
    "rpl_window",
    "miss_penalty",
    "eval_every",
    "eval_episodes",
    "high",
    "low",
    "discriminator",
    "normalizer",
    "pip",
];

/// The paper's 100 training instances.
fn paper_train_instances() -> usize {
    100
}

/// What a config that predates `grid_scale` means: the grid as it is.
fn unscaled() -> f32 {
    1.0
}

impl Default for ConfigV1 {
    fn default() -> Self {
        Self {
            task: TaskKind::Maze,
            method: Method::CrispIrl,
            seed: 0,
            epochs: 2100,
            updates_per_epoch: 10,
            batch_size: 256,
            expert_batch: 128,
            expert_rl_rows: 0,
            replay_capacity: 1_000_000,
            her_k: 4,
            low_her_window: 0,
            high_hindsight_action: false,
            random_eps: 0.2,
            noise_eps: 0.05,
            psi: 0.001,
            low_psi: None,
            rl_weight: 0.001,
            high: SacConfig { action_l2: 0.0, ..SacConfig::default() },
            low: SacConfig::default(),
            discriminator: DiscriminatorConfig::default(),
            normalizer: NormalizerConfig::default(),
            grid_scale: 0.03,
            redraw_train_goals: false,
            grid_view: GridView::Absolute,
            train_instances: 100,
            relabel_expert_goals: false,
            pip: PipConfig { variant: PipVariant::Paper, reach_budget: 15, ..PipConfig::default() },
            pip_period: 50,
            rpl_window: 15,
            miss_penalty: -1.0,
            subgoal_test_prob: 0.3,
            saga_recent_episodes: 20,
            eval_every: 50,
            eval_episodes: 100,
            demos: None,
            demo_count: None,
        }
    }
}

/// Where each version-1 key lives in version 2: `(v1 key, v2 table, v2 key)`; a table of
/// version 1 (`high`, `low`, `pip`, `normalizer`, `discriminator`) moves whole, or key by key
/// into its version-2 table.
const MOVES: [(&str, &str, &str); 32] = [
    ("task", "task", "name"),
    ("demos", "task", "demos"),
    ("demo_count", "task", "demo_count"),
    ("train_instances", "task", "train_instances"),
    ("epochs", "budget", "epochs"),
    ("updates_per_epoch", "budget", "updates_per_epoch"),
    ("batch_size", "budget", "batch_size"),
    ("expert_batch", "budget", "expert_batch"),
    ("expert_rl_rows", "budget", "expert_rl_rows"),
    ("replay_capacity", "budget", "replay_capacity"),
    ("eval_every", "budget", "eval_every"),
    ("eval_episodes", "budget", "eval_episodes"),
    ("her_k", "protocol", "her_k"),
    ("random_eps", "protocol", "random_eps"),
    ("noise_eps", "protocol", "noise_eps"),
    ("psi", "regularizer", "psi"),
    ("low_psi", "regularizer", "low_psi"),
    ("rl_weight", "regularizer", "rl_weight"),
    ("discriminator", "regularizer", "discriminator"),
    ("grid_scale", "normalizer", "grid_scale"),
    ("pip_period", "pip", "period"),
    ("rpl_window", "pip", "window"),
    ("miss_penalty", "baselines", "miss_penalty"),
    ("subgoal_test_prob", "baselines", "subgoal_test_prob"),
    ("saga_recent_episodes", "baselines", "saga_recent_episodes"),
    ("low_her_window", "diagnostics", "low_her_window"),
    ("high_hindsight_action", "diagnostics", "high_hindsight_action"),
    ("grid_view", "diagnostics", "grid_view"),
    ("redraw_train_goals", "diagnostics", "redraw_train_goals"),
    ("relabel_expert_goals", "diagnostics", "relabel_expert_goals"),
    ("normalizer", "normalizer", ""),
    ("pip", "pip", ""),
];

/// Whether a version-1 table is a resolved file (one `crisp train` wrote).
pub(super) fn is_resolved(table: &toml::Table) -> bool {
    RESOLVED_KEYS.iter().all(|k| table.contains_key(*k))
}

/// A resolved version-1 file, completed with what each field it lacks meant then.
pub(super) fn complete(table: toml::Table) -> Result<toml::Table, String> {
    let v1: ConfigV1 = toml::Value::Table(table).try_into().map_err(|e: toml::de::Error| e.to_string())?;
    match toml::Value::try_from(v1).map_err(|e| e.to_string())? {
        toml::Value::Table(t) => Ok(t),
        _ => Err("a config encodes as a TOML table".into()),
    }
}

/// What a version-1 file's task is called now. Every version-1 file predates the faithful
/// gripper tasks, which took over the names `maze`, `pick`, `bin` and `hollow`; the tasks those
/// files ran are the `-easy` variants (`docs/results/fidelity.md`).
fn task_now(name: &str) -> &str {
    match name {
        "maze" => "maze-easy",
        "pick" => "pick-easy",
        "bin" => "bin-easy",
        "hollow" => "hollow-easy",
        "kitchen" => "kitchen-easy",
        "rope" => "rope-free",
        other => other,
    }
}

/// Moves every key of a version-1 table (resolved or partial) to its version-2 place, and
/// renames its task to what it is called now ([`task_now`]). An unknown key is an error that
/// names it.
pub(super) fn migrate(table: toml::Table) -> Result<toml::Table, String> {
    let mut out = toml::Table::new();
    for (key, mut value) in table {
        if key == "task"
            && let toml::Value::String(name) = &value
        {
            value = toml::Value::String(task_now(name).to_owned());
        }
        if matches!(key.as_str(), "method" | "seed" | "high" | "low") {
            out.insert(key, value);
            continue;
        }
        let Some(&(_, group, to)) = MOVES.iter().find(|(from, _, _)| *from == key) else {
            return Err(format!("unknown field `{key}`"));
        };
        let entry = out.entry(group).or_insert_with(|| toml::Value::Table(toml::Table::new()));
        let toml::Value::Table(target) = entry else { unreachable!("every group is a table") };
        match (to, value) {
            ("", toml::Value::Table(inner)) => {
                if key == "pip" && matches!(inner.get("variant"), Some(toml::Value::Table(_))) {
                    return Err("pip.variant: fixed windows are RPL's parser now; use method `rpl` or `crisp-rpl` and `[pip] window`".into());
                }
                target.extend(inner);
            }
            ("", _) => return Err(format!("`{key}` must be a table")),
            (to, value) => {
                target.insert(to.to_owned(), value);
            }
        }
    }
    Ok(out)
}
