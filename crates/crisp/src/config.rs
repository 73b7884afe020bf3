//! Every hyperparameter of a training run, in one serde struct per component. Each field's
//! doc gives the paper's or the authors' value (paper-settings.md); `TrainConfig::paper()` is the
//! paper's table, `TrainConfig::default()` a smaller preset that fits two CPU cores.

use crisp_env::TaskKind;
use crisp_learn::discriminator::DiscriminatorConfig;
use crisp_learn::normalizer::NormalizerConfig;
use crisp_learn::sac::SacConfig;

pub use crate::method::Method;
use crate::method::Regularizer;
use crate::pip::{PipConfig, PipVariant};
pub use crate::view::GridView;

/// A training run.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrainConfig {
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
    /// hollow; see [`TrainConfig::with_task`]).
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
    /// ran; a partial config without it takes its base's value ([`TrainConfig::from_toml`]).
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

/// The top-level fields of every `config.toml` that `crisp train` has written since the first
/// version; a file with all of them is a resolved config ([`TrainConfig::from_toml`]).
pub const RESOLVED_KEYS: [&str; 23] = [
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

/// Lays `over` onto `base`: nested tables merge key by key where `over`'s keys are all known to
/// `base`'s table (a partial `[high]`), anything else replaces (values, and tables that name
/// an enum variant `base` does not hold).
fn overlay(base: &mut toml::Table, over: toml::Table) {
    for (key, value) in over {
        match (base.get_mut(&key), value) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) if o.keys().all(|k| b.contains_key(k)) => overlay(b, o),
            (_, value) => {
                base.insert(key, value);
            }
        }
    }
}

/// The paper's 100 training instances.
fn paper_train_instances() -> usize {
    100
}

/// What a config that predates `grid_scale` means: the grid as it is.
fn unscaled() -> f32 {
    1.0
}

impl Default for TrainConfig {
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
            pip: PipConfig { variant: PipVariant::Paper, reach_budget: 15 },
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

impl TrainConfig {
    /// This config on `task`, with the task's settings from paper-settings.md: the regularizer
    /// weight `psi` (maze and kitchen 0.001; pick, bin, hollow, rope 0.005), the epochs of the
    /// published curves (maze and pick 2100, bin 2400, hollow 3500, rope 600, kitchen 1900), the
    /// PIP period `p` (50; rope and kitchen 100) and the PIP reach budget (15; rope 5, kitchen 17).
    #[must_use]
    pub fn with_task(self, task: TaskKind) -> Self {
        let (psi, epochs, pip_period, reach_budget) = match task {
            TaskKind::Maze => (0.001, 2100, 50, 15),
            TaskKind::Pick => (0.005, 2100, 50, 15),
            TaskKind::Bin => (0.005, 2400, 50, 15),
            TaskKind::Hollow => (0.005, 3500, 50, 15),
            TaskKind::Rope => (0.005, 600, 100, 5),
            TaskKind::Kitchen => (0.001, 1900, 100, 17),
        };
        Self { task, psi, epochs, pip_period, pip: PipConfig { reach_budget, ..self.pip }, ..self }
    }

    /// The paper's table: 3 x 512 networks, batch 1024.
    pub fn paper() -> Self {
        Self { batch_size: 1024, expert_rl_rows: 128, grid_scale: 1.0, high: SacConfig { action_l2: 0.0, ..SacConfig::paper() }, low: SacConfig::paper(), ..Self::default() }
    }

    /// A smoke test of the whole loop: 2 x 32 networks, 20 epochs, 2 updates per epoch,
    /// evaluations of 5 episodes every 5 epochs, `D_g` rebuilt every 10 epochs from 10 demos.
    /// Checks that everything runs; it does not learn the task.
    pub fn smoke() -> Self {
        let net = SacConfig { hidden: vec![32, 32], ..SacConfig::default() };
        Self {
            epochs: 20,
            updates_per_epoch: 2,
            batch_size: 32,
            expert_batch: 16,
            expert_rl_rows: 8,
            high: SacConfig { action_l2: 0.0, ..net.clone() },
            low: net,
            eval_every: 5,
            eval_episodes: 5,
            pip_period: 10,
            demo_count: Some(10),
            ..Self::default()
        }
    }

    /// Reads a TOML config. A file that holds every field a resolved `config.toml` has always
    /// held ([`RESOLVED_KEYS`]: one written by `crisp train`, from any version) is read as
    /// written, a field it lacks meaning what it meant before that field existed (so every
    /// committed run reruns as it ran: `grid_scale` 1). Any other file is a **partial** config
    /// laid over `base` (the task's preset, or the config being edited), table by table: a file
    /// with only `psi = 0.01` or only `[high] hidden = [64, 64]` changes just that and keeps
    /// the rest of `base`, including its `grid_scale` and per-task values. Unknown fields are
    /// errors either way.
    pub fn from_toml(text: &str, base: &TrainConfig) -> Result<Self, String> {
        let table: toml::Table = toml::from_str(text).map_err(|e| e.to_string())?;
        if RESOLVED_KEYS.iter().all(|k| table.contains_key(*k)) {
            return toml::Value::Table(table).try_into().map_err(|e: toml::de::Error| e.to_string());
        }
        let toml::Value::Table(mut merged) = toml::Value::try_from(base).map_err(|e| e.to_string())? else {
            return Err("a config encodes as a TOML table".into());
        };
        overlay(&mut merged, table);
        toml::Value::Table(merged).try_into().map_err(|e: toml::de::Error| e.to_string())
    }

    /// The low level's (or the flat policy's) learner: [`TrainConfig::low`] with the RL term's
    /// weight its regularizer asks for ([`TrainConfig::rl_weight`] beside a regularizer, 0 for
    /// pure imitation, 1 without one).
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
            Regularizer::Lsgan | Regularizer::Bc => self.rl_weight,
            Regularizer::Imitation => 0.0,
        };
        SacConfig { rl_weight, ..base.clone() }
    }

    /// Checks the values that would make a run meaningless or panic.
    pub fn validate(&self) -> Result<(), String> {
        let positive = [
            ("epochs", self.epochs),
            ("batch_size", self.batch_size),
            ("pip_period", self.pip_period),
            ("rpl_window", self.rpl_window),
            ("eval_every", self.eval_every),
            ("pip.reach_budget", self.pip.reach_budget),
            ("train_instances", self.train_instances),
            ("saga_recent_episodes", self.saga_recent_episodes),
        ];
        for (name, v) in positive {
            if v == 0 {
                return Err(format!("{name} must be at least 1"));
            }
        }
        if self.expert_rl_rows >= self.batch_size {
            return Err(format!("expert_rl_rows ({}) must be below batch_size ({})", self.expert_rl_rows, self.batch_size));
        }
        for (name, v) in [("random_eps", self.random_eps), ("subgoal_test_prob", self.subgoal_test_prob)] {
            if !(0.0..=1.0).contains(&v) {
                return Err(format!("{name} must be in [0, 1], got {v}"));
            }
        }
        for (name, v) in
            [("psi", self.psi), ("low_psi", self.low_psi.unwrap_or(0.0)), ("rl_weight", self.rl_weight), ("noise_eps", self.noise_eps), ("grid_scale", self.grid_scale)]
        {
            if !v.is_finite() || v < 0.0 {
                return Err(format!("{name} must be finite and non-negative, got {v}"));
            }
        }
        if self.high.hidden.is_empty() || self.low.hidden.is_empty() {
            return Err("networks need at least one hidden layer".into());
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_partial_config_changes_only_what_it_names_and_keeps_its_base() {
        let pick = TrainConfig::default().with_task(TaskKind::Pick);
        let c = TrainConfig::from_toml("psi = 0.01\n[high]\nhidden = [64, 64]\n[pip]\nvariant = \"authors\"\n", &pick).expect("parses");
        assert_eq!(c.psi, 0.01);
        assert_eq!(c.high.hidden, vec![64, 64]);
        assert_eq!(c.high.action_l2, 0.0, "the rest of [high] is the preset's, not SacConfig::default()'s");
        assert_eq!(c.pip.variant, PipVariant::Authors);
        assert_eq!(c.pip.reach_budget, pick.pip.reach_budget);
        assert_eq!(c.grid_scale, 0.03, "a partial file keeps the preset's grid scale");
        assert_eq!(TrainConfig { psi: pick.psi, high: pick.high.clone(), pip: pick.pip.clone(), ..c }, pick);
        let rope = TrainConfig::default().with_task(TaskKind::Rope);
        assert_eq!(TrainConfig::from_toml("seed = 3\n", &rope).expect("parses"), TrainConfig { seed: 3, ..rope }, "rope keeps its own psi, epochs and PIP budget");
    }

    #[test]
    fn a_config_without_train_instances_keeps_the_papers_100() {
        let old = toml::to_string(&TrainConfig::default()).expect("encodes").replace("train_instances = 100\n", "");
        assert!(!old.contains("train_instances"));
        assert_eq!(toml::from_str::<TrainConfig>(&old).expect("parses").train_instances, 100);
    }

    #[test]
    fn a_resolved_config_is_read_as_written_and_bad_fields_are_named() {
        let base = TrainConfig::default();
        let full = toml::to_string(&TrainConfig { seed: 9, ..TrainConfig::paper() }).expect("encodes");
        assert_eq!(TrainConfig::from_toml(&full, &base).expect("parses"), TrainConfig { seed: 9, ..TrainConfig::paper() });
        let old = full.replace("grid_scale = 1.0\n", "");
        assert!(!old.contains("grid_scale"));
        let from_before = TrainConfig { grid_scale: 0.5, ..TrainConfig::default() };
        assert_eq!(TrainConfig::from_toml(&old, &from_before).expect("parses").grid_scale, 1.0, "a resolved config from before grid_scale keeps the grid unscaled");
        for (text, named) in [("psy = 0.01\n", "psy"), ("[high]\nhiden = [8]\n", "hiden"), ("psi = \"much\"\n", "psi"), ("psi = 0.01\nepochs = \n", "epochs")] {
            let e = TrainConfig::from_toml(text, &base).expect_err(text);
            assert!(e.contains(named), "{text:?}: {e}");
        }
    }
}
