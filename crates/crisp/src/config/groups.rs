//! The tables of a config file, one struct each; [`super::TrainConfig`] holds one of each.

use std::path::PathBuf;

use crisp_env::TaskKind;
use crisp_learn::bc::Reduction;
use crisp_learn::discriminator::DiscriminatorConfig;
use crisp_learn::normalizer::NormalizerConfig;

use crate::method::Parsing;
use crate::pip::{PipConfig, PipVariant};
use crate::view::{GridView, ObservationView};

/// The task and its instances: `[task]`.
#[derive(Clone, Debug, PartialEq, serde::Serialize, schemars::JsonSchema, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TaskSettings {
    /// The task (maze, pick, bin, hollow, rope, kitchen).
    pub name: TaskKind,
    /// The demo file (the task's bundled demos when unset).
    pub demos: Option<PathBuf>,
    /// How many demos to use (all when unset; the paper uses 100, Section 5).
    pub demo_count: Option<usize>,
    /// How many training instances the training episodes draw from: the paper's 100 (layouts
    /// `0..100`), or more, from the further blocks of the training split
    /// ([`crisp_env::Split::instance`]: `300..400`, `600..700`, ...). More is our diagnostic of
    /// how far the agents generalize from 100 mazes; `crisp demos --instances N` makes demos on
    /// the same N instances.
    pub train_instances: usize,
}

impl Default for TaskSettings {
    fn default() -> Self {
        Self { name: TaskKind::Maze, demos: None, demo_count: None, train_instances: 100 }
    }
}

/// How much a run trains and evaluates: `[budget]`.
#[derive(Clone, Debug, PartialEq, serde::Serialize, schemars::JsonSchema, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Budget {
    /// Epochs; one epoch = one training episode, then the updates (the authors' code; the
    /// published curves run 2100 on the maze, [`super::TrainConfig::with_task`]).
    pub epochs: usize,
    /// Gradient updates per level per epoch (10, the authors' code).
    pub updates_per_epoch: usize,
    /// Rows per update (the authors' code 1024; the CPU preset 256, to fit two cores).
    pub batch_size: usize,
    /// Rows of each batch's regularizer drawn from the expert data (128, the authors' code).
    pub expert_batch: usize,
    /// Rows of each RL batch (critic and actor) drawn from the expert replay, the rest from the
    /// agent's own: the demos' transitions toward their `D_g` subgoals for the low level, the
    /// `D_g` chains for the high level, relabeled like the agent's own. The authors' code draws
    /// 128 of its 1024 rows there (the paper preset does too). The CPU preset keeps 0: 32 of 256
    /// measured no gain on the maze (`docs/results/diagnostics/README.md`).
    pub expert_rl_rows: usize,
    /// Replay capacity in transitions per level (the authors' 1e7; 1e6 here, more than a
    /// CPU run fills).
    pub replay_capacity: usize,
    /// Evaluate every this many epochs, and at the end (50, ours: the curves' resolution).
    pub eval_every: usize,
    /// Evaluation episodes on the test instances, deterministic actions (100: one per test
    /// instance of the paper's split, Section 5).
    pub eval_episodes: usize,
}

impl Default for Budget {
    fn default() -> Self {
        Self { epochs: 2100, updates_per_epoch: 10, batch_size: 256, expert_batch: 128, expert_rl_rows: 0, replay_capacity: 1_000_000, eval_every: 50, eval_episodes: 100 }
    }
}

/// When an episode counts as a success.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, schemars::JsonSchema, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SuccessRule {
    /// The goal is reached at any step; a training episode ends there (ours, and the paper's
    /// text: "reaches the goal").
    #[default]
    Ever,
    /// The goal is held at the episode's last step: every episode runs to `T`, the low level
    /// runs all `c` steps of every subgoal (the authors' code, `docs/paper-settings.md`).
    Final,
}

impl SuccessRule {
    /// The name in files and output: `ever` or `final`.
    pub fn name(self) -> &'static str {
        match self {
            SuccessRule::Ever => "ever",
            SuccessRule::Final => "final",
        }
    }
}

/// How episodes are run, scored, explored and relabeled: `[protocol]`.
#[derive(Clone, Debug, PartialEq, serde::Serialize, schemars::JsonSchema, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Protocol {
    /// Which success training episodes and the headline `test_success` use (`ever`, ours;
    /// `final` in the authors' preset). Evaluation always runs its episodes to `T` and reports
    /// both (`success_ever`, `success_final` in `metrics.csv`).
    pub success_rule: SuccessRule,
    /// Under `ever`, the low level stops a subgoal once it reaches it (true, ours); false runs
    /// all `c` steps of every subgoal, as the authors' code does. Under `final` the low level
    /// always runs its `c` steps.
    pub low_stop_on_reach: bool,
    /// What the networks see of a pick, bin or hollow observation (`full`, ours; `authors9` in
    /// the authors' preset). Every other task has `full` only.
    pub observation: ObservationView,
    /// Probability of a uniformly random action while exploring (0.2, the authors' arguments;
    /// their sampler ignores it, so the authors' preset has 0, `docs/paper-settings.md`).
    pub random_eps: f64,
    /// Gaussian noise added to explored actions (0.05, as `random_eps`; 0 in the authors'
    /// preset). With both at 0 an explored action is the policy's own sample.
    pub noise_eps: f32,
    /// HER relabeling: `k` future goals per real one (4, the authors' code); 0 turns HER off.
    pub her_k: usize,
}

impl Default for Protocol {
    fn default() -> Self {
        Self { success_rule: SuccessRule::Ever, low_stop_on_reach: true, observation: ObservationView::Full, random_eps: 0.2, noise_eps: 0.05, her_k: 4 }
    }
}

impl Protocol {
    /// Whether the low level of a hierarchy ends a subgoal early once it reaches it.
    pub fn low_stops_on_reach(&self) -> bool {
        self.low_stop_on_reach && self.success_rule == SuccessRule::Ever
    }
}

/// Which rule PIP parses the demos with.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, schemars::JsonSchema, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PipRule {
    /// Algorithm 1 of the paper: the last reachable state is the subgoal.
    #[default]
    Paper,
    /// The authors' code: the first unreachable state labels every state of the segment.
    Authors,
}

/// The parsers: `[pip]`.
#[derive(Clone, Debug, PartialEq, serde::Serialize, schemars::JsonSchema, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PipSettings {
    /// PIP's rule (the paper's by default, Algorithm 1; the authors' on the kitchen, whose
    /// element subgoals Algorithm 1 does not segment: [`super::TrainConfig::with_task`]).
    pub variant: PipRule,
    /// Low-level steps the primitive gets per candidate (`c`, the authors' code: 15 on the maze;
    /// [`super::TrainConfig::with_task`]).
    pub reach_budget: usize,
    /// `D_g` is rebuilt every `period` epochs (`p`, Algorithm 2: 50 on the maze, the authors'
    /// code).
    pub period: usize,
    /// RPL's (and CRISP-RPL's) fixed window `k` in demo states (15, as `c`).
    pub window: usize,
    /// PIP skips candidates within this of the previous subgoal ([`PipConfig::min_subgoal_step`]):
    /// 0.4 on the kitchen (the authors' code, [`super::TrainConfig::with_task`]), 0 elsewhere.
    pub min_subgoal_step: f32,
}

impl Default for PipSettings {
    fn default() -> Self {
        Self { variant: PipRule::Paper, reach_budget: 15, period: 50, window: 15, min_subgoal_step: 0.0 }
    }
}

impl PipSettings {
    /// The parser a method's parsing runs: PIP by `variant`, or RPL's fixed windows.
    pub fn parser(&self, parsing: Parsing) -> PipConfig {
        let variant = match (parsing, self.variant) {
            (Parsing::Pip, PipRule::Paper) => PipVariant::Paper,
            (Parsing::Pip, PipRule::Authors) => PipVariant::Authors,
            (Parsing::Window | Parsing::None, _) => PipVariant::FixedWindow { k: self.window },
        };
        PipConfig { variant, reach_budget: self.reach_budget, min_subgoal_step: self.min_subgoal_step }
    }
}

/// The regularizers of Eq. 3-6: `[regularizer]`.
#[derive(Clone, Debug, PartialEq, serde::Serialize, schemars::JsonSchema, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RegularizerSettings {
    /// The regularizer's weight `psi` (the authors' code: 0.001 on the maze and the kitchen,
    /// 0.005 elsewhere; [`super::TrainConfig::with_task`]).
    pub psi: f32,
    /// The low level's own weight, where it should differ from `psi` (unset: both use `psi`, as
    /// the paper).
    pub low_psi: Option<f32>,
    /// Weight of the RL term in the actor loss beside a regularizer (0.001, the authors' code).
    pub rl_weight: f32,
    /// How the BC term of Eq. 5-6 reduces over its expert rows: `mean` (ours, the paper's
    /// `1/N`) or `sum` (the authors' code and preset: at the same `psi`, 128 rows make it 128x
    /// stronger). Pure imitation (the BC baseline) always takes the mean: it has no RL term to
    /// weigh against, and Adam's steps do not depend on the scale.
    pub bc_reduction: Reduction,
    /// Which states the discriminator of Eq. 1-2 sees the policy act on: `expert` (ours: the
    /// expert rows' own states) or `replay` (the authors' code and preset: the agent's own
    /// replay rows of the RL batch, `batch_size - expert_rl_rows` of them, against
    /// `expert_batch` expert rows; the actor's adversarial term runs over both).
    pub disc_policy_states: DiscPolicyStates,
    /// The discriminators of the LSGAN regularizer (Eq. 1-2).
    pub discriminator: DiscriminatorConfig,
}

impl Default for RegularizerSettings {
    fn default() -> Self {
        Self {
            psi: 0.001,
            low_psi: None,
            rl_weight: 0.001,
            bc_reduction: Reduction::Mean,
            disc_policy_states: DiscPolicyStates::Expert,
            discriminator: DiscriminatorConfig::default(),
        }
    }
}

/// Which states the discriminator sees the policy act on ([`RegularizerSettings::disc_policy_states`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, schemars::JsonSchema, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DiscPolicyStates {
    /// The expert rows' states.
    #[default]
    Expert,
    /// The agent's own replay states of the RL batch.
    Replay,
}

/// Observation normalization: `[normalizer]`.
#[derive(Clone, Debug, PartialEq, serde::Serialize, schemars::JsonSchema, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct NormalizerSettings {
    /// Floor of the standard deviation (0.01, the authors' code).
    pub eps: f32,
    /// Normalized values are clipped to `[-clip, clip]` (5, the authors' code).
    pub clip: f32,
    /// Raw values are clipped to `[-raw_clip, raw_clip]` first (200, the authors' code).
    pub raw_clip: f32,
    /// A factor on the normalized wall-grid inputs ([`crisp_env::EnvSpec::grid_dims`], the
    /// maze's 121 cells) of every network. The paper (and the paper preset) has 1; the CPU
    /// preset 0.03, our measurement: normalized, the grid drowns the gripper position and goal
    /// in the first layer, and crisp-irl on the maze goes from 0.29 to 0.57 test success at 300
    /// epochs with 0.03 (3 seeds; `docs/results/diagnostics/README.md`).
    pub grid_scale: f32,
}

impl Default for NormalizerSettings {
    fn default() -> Self {
        let n = NormalizerConfig::default();
        Self { eps: n.eps, clip: n.clip, raw_clip: n.raw_clip, grid_scale: 0.03 }
    }
}

impl NormalizerSettings {
    /// The learners' normalizer settings.
    pub fn learner(&self) -> NormalizerConfig {
        NormalizerConfig { eps: self.eps, clip: self.clip, raw_clip: self.raw_clip }
    }
}

/// Settings only a baseline reads: `[baselines]`.
#[derive(Clone, Debug, PartialEq, serde::Serialize, schemars::JsonSchema, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BaselineSettings {
    /// HIER-NEG's extra reward when the primitive misses its subgoal (-1, the paper's
    /// description of HIER-NEG).
    pub miss_penalty: f32,
    /// HAC's subgoal-testing rate `lambda` (0.3, Levy et al.).
    pub subgoal_test_prob: f64,
    /// SAGA's window: the discriminator's "achievable" subgoals are the states the primitive
    /// reached in the newest this many high-level episodes (20, ours: the current primitive's
    /// reach, as SAGA relabels from recent low-level trajectories).
    pub saga_recent_episodes: usize,
}

impl Default for BaselineSettings {
    fn default() -> Self {
        Self { miss_penalty: -1.0, subgoal_test_prob: 0.3, saga_recent_episodes: 20 }
    }
}

/// Switches our own diagnostics added, each off by default and none of them the paper's:
/// `[diagnostics]`. Their results are in `docs/results/diagnostics/README.md`; none of them
/// closed the gap, and committed runs use each of them, so they stay.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, schemars::JsonSchema, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Diagnostics {
    /// The primitive's relabeled goals come from at most this many steps ahead in its episode
    /// (0: HER's whole rest of the episode). Only hierarchies use it.
    pub low_her_window: usize,
    /// Store each high-level transition with the subgoal the primitive reached as its action
    /// (HAC's hindsight actions) where the primitive missed, for any method.
    pub high_hindsight_action: bool,
    /// How every network sees the maze's wall grid: `absolute` (the paper's 11x11 grid) or
    /// `egocentric` (the same walls on a 21x21 map centred on the gripper's cell,
    /// [`crisp_env::maze::egocentric_observation`]; maze only).
    pub grid_view: GridView,
    /// Training episodes redraw the goal of their training instance
    /// ([`crisp_env::Env::reset_with_redrawn_goal`]; maze only), so the agent trains on the
    /// training mazes toward any goal. Evaluation keeps the held-out instances as they are.
    pub redraw_train_goals: bool,
    /// Hindsight goals for the high level's expert rows: every `D_g` transition `(s, s_g)` is
    /// also an expert row toward each later state of its demo.
    pub relabel_expert_goals: bool,
}
