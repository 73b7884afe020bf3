//! The trainer: Algorithm 2 of the paper (CRISP) and every baseline, from one loop.
//!
//! One epoch = one training episode collected with both levels exploring, then
//! `updates_per_epoch` gradient updates of each level (the two levels update at the same time on
//! two named threads), a PIP rebuild of `D_g` every `pip_period` epochs for the PIP methods,
//! and an evaluation on the held-out test layouts every `eval_every` epochs.
//!
//! The hierarchy (Problem Formulation): every `c` steps the high level proposes a subgoal `s_g`
//! in achieved-goal space, bounded to the workspace; the low level acts toward it for at most
//! `c` steps (stopping once it is reached) with sparse reward
//! `r_in = -1(||s_t - s_g|| > delta)`; the high level's transition ends in the state the low
//! level reached, with `r_ex = -1(||s_t - g|| > delta)`.

use web_time::Instant;

use crisp_env::{Env, EnvSpec, Observation, Split, TaskKind};
use crisp_expert::{DemoSet, Episode};
use crisp_learn::bc::Bc;
use crisp_learn::discriminator::{Discriminator, DiscriminatorStats};
use crisp_learn::normalizer::Normalizer;
use crisp_learn::replay::{Dims, Replay, ReplayEpisode, future_p};
use crisp_learn::sac::{ActorRegularizer, Batch, Sac, SacConfig, SacLosses};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::config::{GridView, Method, TrainConfig};
use crate::pip::{self, Parsed, PipConfig, PipStats, PipVariant, Primitive, SubgoalTransition};
use crate::primitive::StraightLine;

/// Why a run cannot start or go on.
#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    /// The configuration is invalid.
    #[error("invalid config: {0}")]
    Config(String),
    /// The demos could not be loaded.
    #[error(transparent)]
    Demos(#[from] crisp_expert::DemoError),
    /// The environment rejected something.
    #[error("environment: {0}")]
    Env(#[from] crisp_env::EnvError),
    /// A loss went NaN or infinite.
    #[error("training diverged: {0}")]
    NonFinite(#[from] crisp_learn::NonFinite),
    /// A checkpoint could not be written or read.
    #[error("checkpoint: {0}")]
    Checkpoint(#[from] crisp_learn::checkpoint::CheckpointError),
}

/// An expert row of a regularizer: observation, goal, action.
pub(crate) type ExpertRow = (Vec<f32>, Vec<f32>, Vec<f32>);

/// A learner of one level with its normalizers and replay.
pub(crate) struct Level {
    pub(crate) sac: Sac,
    pub(crate) obs_norm: Normalizer,
    pub(crate) goal_norm: Normalizer,
    pub(crate) replay: Replay,
    /// The expert transitions of this level, HER-relabeled like `replay` and mixed into every
    /// RL batch (`expert_rl_rows`); rebuilt with `D_g`.
    pub(crate) expert: Replay,
    pub(crate) rng: ChaCha8Rng,
    /// Length of an observation as the task gives it (the replay's rows).
    pub(crate) obs_dim: usize,
    pub(crate) goal_dim: usize,
    action_dim: usize,
    /// What the networks and `obs_norm` see of an observation ([`TrainConfig::grid_view`]).
    pub(crate) view: GridView,
    /// Length of the viewed observation (`obs_norm`'s).
    pub(crate) view_dim: usize,
}

impl Level {
    /// `her_window`: relabeled goals from at most this many steps ahead (`None`: HER's rest of
    /// the episode).
    fn new(spec: &EnvSpec, action_dim: usize, sac: SacConfig, config: &TrainConfig, her_window: Option<usize>, seed: u64) -> Self {
        let (obs_dim, goal_dim) = (spec.obs_dim, spec.goal_dim);
        let view = config.grid_view;
        let view_dim = view.dim(spec);
        Self {
            sac: Sac::new(view_dim + goal_dim, action_dim, sac, seed),
            obs_norm: Normalizer::new(view_dim, config.normalizer.clone()).with_scale(view.grid_dims(spec), config.grid_scale),
            goal_norm: Normalizer::new(goal_dim, config.normalizer.clone()),
            replay: Replay::new(Dims { obs: obs_dim, goal: goal_dim, action: action_dim }, config.replay_capacity, true).with_future_window(her_window),
            expert: Replay::new(Dims { obs: obs_dim, goal: goal_dim, action: action_dim }, usize::MAX, true).with_future_window(her_window),
            rng: ChaCha8Rng::seed_from_u64(seed ^ 0x5eed),
            obs_dim,
            goal_dim,
            action_dim,
            view,
            view_dim,
        }
    }

    /// Width of a network input row: the viewed observation and the goal.
    pub(crate) fn in_dim(&self) -> usize {
        self.view_dim + self.goal_dim
    }

    /// Feeds rows of observations (as the task gives them) to `obs_norm`'s statistics.
    fn update_obs_norm(&mut self, obs: &[f32]) {
        let viewed = self.view.rows(obs, self.obs_dim);
        self.obs_norm.update(&viewed);
    }

    /// `[norm(view(obs)), norm(goal)]` rows.
    fn input(&self, obs: &[f32], goals: &[f32]) -> Vec<f32> {
        let rows = obs.len() / self.obs_dim;
        let mut o = self.view.rows(obs, self.obs_dim).into_owned();
        let mut g = goals.to_vec();
        self.obs_norm.normalize(&mut o);
        self.goal_norm.normalize(&mut g);
        let d = self.view_dim;
        let mut out = Vec::with_capacity(rows * self.in_dim());
        for r in 0..rows {
            out.extend_from_slice(&o[r * d..(r + 1) * d]);
            out.extend_from_slice(&g[r * self.goal_dim..(r + 1) * self.goal_dim]);
        }
        out
    }

    fn act(&self, obs: &[f32], goal: &[f32], deterministic: bool, rng: &mut ChaCha8Rng) -> Vec<f32> {
        self.sac.act(&self.input(obs, goal), 1, deterministic, rng)
    }

    /// Exploration: SAC's sample plus Gaussian noise, or a uniform action with `random_eps`.
    fn explore(&self, obs: &[f32], goal: &[f32], config: &TrainConfig, rng: &mut ChaCha8Rng) -> Vec<f32> {
        if rng.random_bool(config.random_eps) {
            return (0..self.action_dim).map(|_| rng.random_range(-1.0..1.0)).collect();
        }
        self.act(obs, goal, false, rng)
            .into_iter()
            .map(|a| {
                let n: f32 = StandardNormal.sample(rng);
                (a + config.noise_eps * n).clamp(-1.0, 1.0)
            })
            .collect()
    }
}

/// Maps a subgoal between goal space and the high level's `[-1, 1]` actions.
#[derive(Clone, Debug)]
struct GoalBox {
    low: Vec<f32>,
    high: Vec<f32>,
}

impl GoalBox {
    fn to_goal(&self, action: &[f32]) -> Vec<f32> {
        action.iter().zip(self.low.iter().zip(&self.high)).map(|(a, (l, h))| l + (a.clamp(-1.0, 1.0) + 1.0) * 0.5 * (h - l)).collect()
    }

    fn to_action(&self, goal: &[f32]) -> Vec<f32> {
        goal.iter()
            .zip(self.low.iter().zip(&self.high))
            .map(|(g, (l, h))| if h > l { (2.0 * (g - l) / (h - l) - 1.0).clamp(-1.0, 1.0) } else { 0.0 })
            .collect()
    }
}

/// Averages of what one epoch's updates measured, and the run's evaluation when it ran.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EpochMetrics {
    /// The epoch just finished (1-based).
    pub epoch: usize,
    /// Environment steps so far.
    pub env_steps: u64,
    /// Whether the training episode reached its goal.
    pub train_success: bool,
    /// Fraction of the training episode's subgoals the primitive reached within `c` steps
    /// (`None` for the flat agent): is the primitive learning?
    pub subgoal_reach: Option<f32>,
    /// Success rate on the test layouts (deterministic), when evaluated this epoch.
    pub test_success: Option<f32>,
    /// Mean distance between each subgoal and the state the primitive reached (the paper's
    /// non-stationarity metric, Q3), over the evaluation episodes.
    pub nonstationarity: Option<f32>,
    /// The low level's (or the flat agent's) losses.
    pub low: SacLosses,
    /// The high level's losses.
    pub high: Option<SacLosses>,
    /// The low-level discriminator.
    pub disc_low: Option<DiscriminatorStats>,
    /// The high-level discriminator.
    pub disc_high: Option<DiscriminatorStats>,
    /// PIP statistics, when `D_g` was rebuilt this epoch.
    pub pip: Option<PipStats>,
    /// Environment steps per second of this epoch's rollout.
    pub env_steps_per_s: f32,
    /// Gradient updates (both levels) per second this epoch.
    pub updates_per_s: f32,
}

impl EpochMetrics {
    /// The columns of [`EpochMetrics::csv_row`] (`metrics.csv`).
    pub const CSV_HEADER: &'static str = "epoch,env_steps,train_success,subgoal_reach,test_success,nonstationarity,low_critic,low_actor,low_regularizer,low_entropy,high_critic,high_actor,high_regularizer,high_entropy,disc_low_expert,disc_low_policy,disc_high_expert,disc_high_policy,pip_segments_per_demo,pip_mean_subgoal_distance,pip_failed_fraction,env_steps_per_s,updates_per_s";

    /// One `metrics.csv` row; values that were not measured this epoch are empty.
    pub fn csv_row(&self) -> String {
        let opt = |v: Option<f32>| v.map(|x| x.to_string()).unwrap_or_default();
        let high = |f: fn(&SacLosses) -> f32| opt(self.high.as_ref().map(f));
        [
            self.epoch.to_string(),
            self.env_steps.to_string(),
            u8::from(self.train_success).to_string(),
            opt(self.subgoal_reach),
            opt(self.test_success),
            opt(self.nonstationarity),
            self.low.critic.to_string(),
            self.low.actor.to_string(),
            self.low.regularizer.to_string(),
            self.low.entropy.to_string(),
            high(|h| h.critic),
            high(|h| h.actor),
            high(|h| h.regularizer),
            high(|h| h.entropy),
            opt(self.disc_low.as_ref().map(|d| d.expert_mean)),
            opt(self.disc_low.as_ref().map(|d| d.policy_mean)),
            opt(self.disc_high.as_ref().map(|d| d.expert_mean)),
            opt(self.disc_high.as_ref().map(|d| d.policy_mean)),
            opt(self.pip.as_ref().map(|p| p.segments_per_demo)),
            opt(self.pip.as_ref().map(|p| p.mean_subgoal_distance)),
            opt(self.pip.as_ref().map(|p| p.failed_fraction)),
            self.env_steps_per_s.to_string(),
            self.updates_per_s.to_string(),
        ]
        .join(",")
    }
}

/// One evaluation episode's curriculum: its layout, the subgoals the high level proposed, and
/// the states the primitive reached for each.
pub type ProposedSubgoals = (u64, Vec<Vec<f32>>, Vec<Vec<f32>>);

/// The subgoals of the curriculum at one point of training.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CurriculumSnapshot {
    /// The epoch.
    pub epoch: usize,
    /// Per evaluation episode: its layout, the subgoals the high level proposed and the states
    /// the primitive reached for each.
    pub proposed: Vec<ProposedSubgoals>,
    /// The `D_g` subgoals in force (with their demo's layout).
    pub d_g: Vec<(u64, Vec<f32>)>,
}

/// What [`Trainer::step_epoch`] produced.
#[derive(Clone, Debug, Default)]
pub struct EpochReport {
    /// Metrics.
    pub metrics: EpochMetrics,
    /// A curriculum snapshot, at every PIP rebuild and evaluation.
    pub snapshot: Option<CurriculumSnapshot>,
    /// The PIP traces of this epoch's rebuild.
    pub pip: Option<Vec<Parsed>>,
}

/// A training run of any method.
pub struct Trainer {
    pub(crate) config: TrainConfig,
    pub(crate) env: Box<dyn Env>,
    pub(crate) spec: EnvSpec,
    pub(crate) rng: ChaCha8Rng,
    pub(crate) demos: Vec<Episode>,
    pub(crate) high: Option<Level>,
    pub(crate) low: Level,
    pub(crate) disc_high: Option<Discriminator>,
    pub(crate) disc_low: Option<Discriminator>,
    goals: GoalBox,
    /// RAPS's hand-designed primitive, acting in place of the low-level learner.
    scripted: Option<StraightLine>,
    pub(crate) d_g: Vec<SubgoalTransition>,
    pub(crate) d_g_layouts: Vec<u64>,
    /// Low-level expert rows: observation, subgoal, action (Eq. 2's `D_g^L`).
    pub(crate) low_expert: Vec<ExpertRow>,
    /// High-level expert rows from `D_g`: observation, final goal, subgoal as a `[-1, 1]` action.
    pub(crate) high_expert: Vec<ExpertRow>,
    pub(crate) epoch: usize,
    pub(crate) env_steps: u64,
}

impl std::fmt::Debug for Trainer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Trainer").field("config", &self.config).field("epoch", &self.epoch).finish_non_exhaustive()
    }
}

/// The task's sparse reward on any pair of goals (for relabeled goals): `0` within the
/// threshold under `metric` (the spec's goal or subgoal metric), `-1` otherwise.
fn sparse_reward(metric: &crisp_env::GoalMetric, threshold: f32) -> impl Fn(&[f32], &[f32]) -> f32 + Sync + use<> {
    let metric = metric.clone();
    move |a: &[f32], g: &[f32]| if metric.distance(a, g) <= threshold { 0.0 } else { -1.0 }
}

impl Trainer {
    /// Sets up a run: validates the config, loads the demos the method needs, builds the
    /// learners.
    pub fn new(config: TrainConfig) -> Result<Self, TrainError> {
        config.validate().map_err(TrainError::Config)?;
        let mut env = config.task.make();
        if config.redraw_train_goals && env.reset_with_redrawn_goal(Split::Train.range().start, 0).is_none() {
            return Err(cannot_redraw(config.task));
        }
        let scripted = match (config.method.scripted_primitive(), config.task) {
            (false, _) => None,
            (true, TaskKind::Maze) => Some(StraightLine::maze()),
            (true, task) => {
                return Err(TrainError::Config(format!(
                    "{} needs a hand-designed primitive, and the {task} task has none (only the maze has one)",
                    config.method
                )));
            }
        };
        let spec = env.spec().clone();
        config.grid_view.check(&spec).map_err(TrainError::Config)?;
        let demos = if config.method.uses_demos() {
            let set = if let Some(path) = &config.demos {
                DemoSet::load(path, Some(&spec))?
            } else {
                let (name, bytes) = crate::bundled_demos(config.task);
                DemoSet::from_npz_bytes(name, bytes, Some(&spec))?
            };
            let n = config.demo_count.unwrap_or(set.episodes.len()).min(set.episodes.len());
            set.episodes.into_iter().take(n).collect()
        } else {
            Vec::new()
        };
        let rl_weight = |regularized: bool| match (config.method.pure_imitation(), regularized) {
            (true, _) => 0.0,
            (false, true) => config.rl_weight,
            (false, false) => 1.0,
        };
        let sac_for = |base: &SacConfig, regularized: bool| SacConfig { rl_weight: rl_weight(regularized), ..base.clone() };
        let seed = config.seed;
        // The primitive of a hierarchy relabels within its own reach (0: no window, which
        // `with_future_window` takes care of); a flat agent over the whole episode.
        let low_window = config.method.hierarchical().then_some(config.low_her_window);
        let low = Level::new(&spec, spec.action_dim, sac_for(&config.low, config.method.uses_demos()), &config, low_window, seed.wrapping_mul(2).wrapping_add(1));
        let high = config.method.hierarchical().then(|| {
            Level::new(&spec, spec.goal_dim, sac_for(&config.high, config.method.regularizes_high()), &config, None, seed.wrapping_mul(2).wrapping_add(2))
        });
        let in_dim = low.in_dim();
        let disc_low = config.method.adversarial().then(|| Discriminator::new(in_dim, spec.action_dim, config.discriminator.clone(), seed ^ 0xd15c_0001));
        let disc_high = (config.method.high_adversarial() && high.is_some())
            .then(|| Discriminator::new(in_dim, spec.goal_dim, config.discriminator.clone(), seed ^ 0xd15c_0002));
        let goals = GoalBox { low: spec.goal_low.clone(), high: spec.goal_high.clone() };
        let mut trainer = Self {
            rng: ChaCha8Rng::seed_from_u64(seed),
            env,
            spec,
            demos,
            high,
            low,
            disc_high,
            disc_low,
            goals,
            scripted,
            d_g: Vec::new(),
            d_g_layouts: Vec::new(),
            low_expert: Vec::new(),
            high_expert: Vec::new(),
            epoch: 0,
            env_steps: 0,
            config,
        };
        trainer.prime_normalizers();
        Ok(trainer)
    }

    /// The resolved configuration.
    pub fn config(&self) -> &TrainConfig {
        &self.config
    }

    /// Epochs done.
    pub fn epoch(&self) -> usize {
        self.epoch
    }

    /// Whether every configured epoch is done.
    pub fn finished(&self) -> bool {
        self.epoch >= self.config.epochs
    }

    /// The demos in use.
    pub fn demos(&self) -> &[Episode] {
        &self.demos
    }

    /// The demo states update the normalizers first, so expert rows are on the policy's scale.
    fn prime_normalizers(&mut self) {
        for e in &self.demos {
            let obs: Vec<f32> = e.observations.concat();
            let ag: Vec<f32> = e.achieved_goals.concat();
            for level in std::iter::once(&mut self.low).chain(self.high.as_mut()) {
                level.update_obs_norm(&obs);
                level.goal_norm.update(&ag);
            }
        }
    }

    /// Rebuilds `D_g` (and the low level's expert rows) from the demos.
    fn rebuild_d_g(&mut self) -> Result<Vec<Parsed>, TrainError> {
        let config = match self.config.method {
            Method::CrispIrl | Method::CrispBc => self.config.pip.clone(),
            _ => PipConfig { variant: PipVariant::FixedWindow { k: self.config.rpl_window }, ..self.config.pip.clone() },
        };
        let parsed = self.parse(&self.demos, &config)?;
        self.d_g.clear();
        self.d_g_layouts.clear();
        self.low_expert.clear();
        self.high_expert.clear();
        self.low.expert.clear();
        if let Some(high) = &mut self.high {
            high.expert.clear();
        }
        // The expert replays feed only `expert_rl_rows` of each batch: none to build without.
        let expert_replay = self.config.expert_rl_rows > 0;
        for (p, demo) in parsed.iter().zip(&self.demos) {
            if expert_replay {
                for chain in contiguous(&p.trace.segments) {
                    self.low.expert.push(low_expert_episode(demo, chain));
                    if let Some(high) = &mut self.high {
                        high.expert.push(high_expert_episode(demo, chain, &self.goals));
                    }
                }
            }
            self.d_g.extend(p.transitions.iter().cloned());
            self.high_expert.extend(p.transitions.iter().map(|t| (t.observation.clone(), t.goal.clone(), self.goals.to_action(&t.subgoal))));
            if self.config.relabel_expert_goals {
                self.high_expert.extend(hindsight_expert_rows(demo, &p.transitions, &self.goals));
            }
            self.d_g_layouts.extend(p.transitions.iter().map(|_| demo.layout));
            // Every demo state inside a segment is an expert low-level row toward the
            // segment's subgoal (Eq. 2's D_g^L).
            for s in &p.trace.segments {
                for t in s.start..s.end {
                    self.low_expert.push((demo.observations[t].clone(), demo.achieved_goals[s.end].clone(), demo.actions[t].clone()));
                }
            }
        }
        Ok(parsed)
    }

    /// SAGA's "achievable" subgoals: from every state of the newest high-level episodes, the
    /// state the primitive reached from it, as a high-level action toward that episode's goal.
    fn saga_rows(&mut self) {
        self.high_expert.clear();
        let Some(high) = &self.high else { return };
        let (od, gd) = (high.obs_dim, high.goal_dim);
        for ep in high.replay.recent(self.config.saga_recent_episodes) {
            for t in 0..ep.len {
                let reached = &ep.achieved[(t + 1) * gd..(t + 2) * gd];
                self.high_expert.push((ep.obs[t * od..(t + 1) * od].to_vec(), ep.goals[..gd].to_vec(), self.goals.to_action(reached)));
            }
        }
    }

    /// The expert rows of a flat method with demos (DAC, BC): every demo step, toward the demo's
    /// final goal.
    fn flat_expert_rows(&mut self) {
        self.low_expert.clear();
        for demo in &self.demos {
            for t in 0..demo.actions.len() {
                self.low_expert.push((demo.observations[t].clone(), demo.desired_goals[t].clone(), demo.actions[t].clone()));
            }
        }
    }

    /// Runs one epoch: maybe rebuild `D_g`, collect an episode, update both levels, maybe
    /// evaluate.
    pub fn step_epoch(&mut self) -> Result<EpochReport, TrainError> {
        let mut report = EpochReport::default();
        if self.epoch == 0 && self.config.method.uses_demos() && !self.config.method.parses_demos() {
            self.flat_expert_rows();
        }
        let rebuild = self.config.method.parses_demos() && (self.epoch == 0 || (self.config.method.uses_pip() && self.epoch.is_multiple_of(self.config.pip_period)));
        if rebuild {
            let parsed = self.rebuild_d_g()?;
            report.metrics.pip = Some(pip::stats(&self.demos, &parsed, &self.spec.subgoal_metric));
            report.pip = Some(parsed);
        }

        let t0 = Instant::now();
        let (steps, success, reach) = self.collect()?;
        let rollout_s = t0.elapsed().as_secs_f32();
        self.env_steps += steps as u64;

        if self.config.method == Method::Saga {
            self.saga_rows();
        }
        let t1 = Instant::now();
        let (low, high, disc_low, disc_high) = self.update()?;
        let update_s = t1.elapsed().as_secs_f32();
        self.epoch += 1;

        let m = &mut report.metrics;
        m.epoch = self.epoch;
        m.env_steps = self.env_steps;
        m.train_success = success;
        m.subgoal_reach = reach;
        m.low = low;
        m.high = high;
        m.disc_low = disc_low;
        m.disc_high = disc_high;
        m.env_steps_per_s = steps as f32 / rollout_s.max(1e-9);
        let updates = self.config.updates_per_epoch * (1 + usize::from(self.high.is_some()));
        m.updates_per_s = updates as f32 / update_s.max(1e-9);
        if self.epoch.is_multiple_of(self.config.eval_every) || self.finished() || rebuild {
            let (success, nonstat, proposed) = self.evaluate(Split::Test.range(), self.config.eval_episodes, None)?;
            if self.epoch.is_multiple_of(self.config.eval_every) || self.finished() {
                report.metrics.test_success = Some(success);
                report.metrics.nonstationarity = nonstat;
            }
            report.snapshot = Some(CurriculumSnapshot {
                epoch: self.epoch,
                proposed,
                d_g: self.d_g.iter().zip(&self.d_g_layouts).map(|(t, &l)| (l, t.subgoal.clone())).collect(),
            });
        }
        Ok(report)
    }

    /// Runs one episode of the hierarchy on `layout`: exploring (training) or with
    /// deterministic actions (evaluation). Both share this loop so that training and evaluation
    /// run exactly the same hierarchy.
    /// One episode on instance `layout`, its goal redrawn by `goal_seed` if one is given.
    fn rollout(&mut self, layout: u64, goal_seed: Option<u64>, explore: bool) -> Result<Rollout, TrainError> {
        let mut obs = match goal_seed {
            Some(g) => self.env.reset_with_redrawn_goal(layout, g).ok_or_else(|| cannot_redraw(self.config.task))?,
            None => self.env.reset(layout),
        };
        let hierarchical = self.high.is_some();
        let (h_steps, low_budget) =
            if hierarchical { (self.spec.high_level_horizon, self.spec.low_level_horizon) } else { (1, self.spec.max_episode_steps) };
        let mut r = Rollout::default();
        push_state(&mut r.low, &obs);
        push_state(&mut r.high, &obs);
        // Deterministic actions draw nothing from the stream, so evaluation leaves it as it was.
        let rng = &mut self.rng;
        let hac = self.config.method == Method::Hac;
        for _ in 0..h_steps {
            // HAC's subgoal testing: this subgoal is tried with the primitive acting as in
            // evaluation, and a miss is penalized.
            let testing = hac && explore && rng.random_bool(self.config.subgoal_test_prob);
            let start = testing.then(|| (obs.observation.clone(), obs.achieved_goal.clone()));
            let (subgoal, high_action) = match &self.high {
                Some(high) => {
                    let a = if explore {
                        high.explore(&obs.observation, &obs.desired_goal, &self.config, rng)
                    } else {
                        high.act(&obs.observation, &obs.desired_goal, true, rng)
                    };
                    (self.goals.to_goal(&a), a)
                }
                None => (obs.desired_goal.clone(), Vec::new()),
            };
            let mut reached = false;
            for _ in 0..low_budget {
                let a = if let Some(primitive) = &self.scripted {
                    primitive.act(&obs.observation, &subgoal)
                } else if explore && !testing {
                    self.low.explore(&obs.observation, &subgoal, &self.config, rng)
                } else {
                    self.low.act(&obs.observation, &subgoal, true, rng)
                };
                let step = self.env.step(&a)?;
                r.steps += 1;
                r.low.goals.extend_from_slice(&subgoal);
                r.low.actions.extend_from_slice(&a);
                r.low.penalties.push(0.0);
                r.low.len += 1;
                push_state(&mut r.low, &step.obs);
                obs = step.obs;
                r.success |= step.success;
                reached = if hierarchical { self.env.subgoal_reached(&obs.achieved_goal, &subgoal) } else { step.success };
                if reached || step.success || step.truncated {
                    break;
                }
            }
            if hierarchical {
                r.reached_count += usize::from(reached);
                r.high.goals.extend_from_slice(&obs.desired_goal);
                // Hindsight action (HAC): the transition says the high level asked for what the
                // primitive reached, so it stays true whatever the primitive becomes.
                if (self.config.high_hindsight_action || hac) && !reached {
                    r.high.actions.extend(self.goals.to_action(&obs.achieved_goal));
                } else {
                    r.high.actions.extend_from_slice(&high_action);
                }
                let miss = if self.config.method == Method::HierNeg && !reached { self.config.miss_penalty } else { 0.0 };
                r.high.penalties.push(miss);
                r.high.len += 1;
                push_state(&mut r.high, &obs);
                if let Some((start_obs, start_achieved)) = start.filter(|_| !reached) {
                    r.high_tests.push(ReplayEpisode {
                        obs: [start_obs, obs.observation.clone()].concat(),
                        achieved: [start_achieved, obs.achieved_goal.clone()].concat(),
                        goals: obs.desired_goal.clone(),
                        actions: high_action.clone(),
                        penalties: vec![-(self.spec.high_level_horizon as f32)],
                        len: 1,
                        terminal: true,
                    });
                }
                r.subgoals.push(subgoal);
                r.reached_states.push(obs.achieved_goal.clone());
            }
            if r.success {
                break;
            }
        }
        Ok(r)
    }

    /// Collects one exploring training episode into the replays. Returns (steps, success,
    /// fraction of subgoals reached).
    fn collect(&mut self) -> Result<(usize, bool, Option<f32>), TrainError> {
        // The same draw as `random_range(Split::Train.range())` for the paper's 100.
        let layout = Split::Train.instance(self.rng.random_range(0..self.config.train_instances as u64));
        let goal_seed = self.config.redraw_train_goals.then(|| self.rng.random::<u64>());
        let r = self.rollout(layout, goal_seed, true)?;
        let reach = (!r.subgoals.is_empty()).then(|| r.reached_count as f32 / r.subgoals.len() as f32);
        if let Some(high) = &mut self.high {
            high.update_obs_norm(&r.high.obs);
            high.goal_norm.update(&r.high.goals);
            high.replay.push(r.high);
            for test in r.high_tests {
                high.replay.push(test);
            }
        }
        // A hand-designed primitive learns nothing: its level keeps an empty replay.
        if self.scripted.is_none() {
            self.low.update_obs_norm(&r.low.obs);
            self.low.goal_norm.update(&r.low.goals);
            self.low.replay.push(r.low);
        }
        Ok((r.steps, r.success, reach))
    }

    /// The per-epoch updates of both levels, the high level on a second named thread.
    #[allow(clippy::type_complexity)]
    fn update(&mut self) -> Result<(SacLosses, Option<SacLosses>, Option<DiscriminatorStats>, Option<DiscriminatorStats>), TrainError> {
        let config = &self.config;
        // The high level (and the flat policy) is rewarded on the episode's goal, the low level of
        // a hierarchy on reaching its subgoal.
        let threshold = self.spec.distance_threshold;
        let goal_reward = sparse_reward(&self.spec.goal_metric, threshold);
        let subgoal_reward = sparse_reward(&self.spec.subgoal_metric, threshold);
        let low_reward: &(dyn Fn(&[f32], &[f32]) -> f32 + Sync) = if self.high.is_some() { &subgoal_reward } else { &goal_reward };
        let high_reward: &(dyn Fn(&[f32], &[f32]) -> f32 + Sync) = &goal_reward;
        let (low_rows, high_rows) = (&self.low_expert, &self.high_expert);
        let low_psi = config.low_psi.unwrap_or(config.psi);
        let (low, disc_low, high, disc_high) = (&mut self.low, &mut self.disc_low, &mut self.high, &mut self.disc_high);
        let (low_flags, high_flags) = ((config.method.uses_demos(), config.method.adversarial()), (config.method.regularizes_high(), config.method.high_adversarial()));
        let run_level = |level: &mut Level,
                         disc: &mut Option<Discriminator>,
                         rows: &[ExpertRow],
                         reward: &(dyn Fn(&[f32], &[f32]) -> f32 + Sync),
                         psi: f32,
                         (regularized, adversarial): (bool, bool)|
         -> Result<(SacLosses, Option<DiscriminatorStats>), TrainError> {
            let mut sum = SacLosses::default();
            let mut dsum: Option<DiscriminatorStats> = None;
            let p = if config.her_k > 0 { future_p(config.her_k) } else { 0.0 };
            for _ in 0..config.updates_per_epoch {
                if level.replay.is_empty() {
                    break;
                }
                let from_expert = if level.expert.is_empty() { 0 } else { config.expert_rl_rows };
                let mut s = level.replay.sample(config.batch_size - from_expert, p, &mut level.rng, reward);
                if from_expert > 0 {
                    s.append(level.expert.sample(from_expert, p, &mut level.rng, reward));
                }
                let batch = Batch {
                    len: s.len,
                    obs: level.input(&s.obs, &s.goals),
                    actions: s.actions,
                    rewards: s.rewards,
                    next_obs: level.input(&s.next_obs, &s.goals),
                    dones: s.dones,
                };
                let losses = if regularized && !rows.is_empty() {
                    let n = config.expert_batch.min(rows.len()).max(1);
                    let mut eo = Vec::with_capacity(n * level.obs_dim);
                    let mut eg = Vec::with_capacity(n * level.goal_dim);
                    let mut ea = Vec::with_capacity(n * level.action_dim);
                    for _ in 0..n {
                        let (o, g, a) = &rows[level.rng.random_range(0..rows.len())];
                        eo.extend_from_slice(o);
                        eg.extend_from_slice(g);
                        ea.extend_from_slice(a);
                    }
                    let input = level.input(&eo, &eg);
                    if adversarial {
                        let d = disc.as_mut().expect("adversarial methods have discriminators");
                        let policy = level.sac.act(&input, n, false, &mut level.rng);
                        let stats = d.update(&input, &ea, &policy, n)?;
                        let acc = dsum.get_or_insert_with(DiscriminatorStats::default);
                        acc.loss += stats.loss;
                        acc.expert_mean += stats.expert_mean;
                        acc.policy_mean += stats.policy_mean;
                        let reg = d.regularizer(&input, n, psi);
                        level.sac.update(&batch, Some(&reg as &dyn ActorRegularizer))?
                    } else {
                        let device = level.sac.device().clone();
                        // BC alone regresses onto the expert everywhere, at unit weight.
                        let pure = config.method.pure_imitation();
                        let weight = if pure { 1.0 } else { psi };
                        let reg = Bc { obs: &input, actions: &ea, rows: n, obs_dim: level.in_dim(), action_dim: level.action_dim, weight, q_filter: !pure, device: &device };
                        level.sac.update(&batch, Some(&reg as &dyn ActorRegularizer))?
                    }
                } else {
                    level.sac.update(&batch, None)?
                };
                sum.critic += losses.critic;
                sum.actor += losses.actor;
                sum.regularizer += losses.regularizer;
                sum.entropy += losses.entropy;
                sum.q_mean += losses.q_mean;
                sum.alpha = losses.alpha;
            }
            let k = config.updates_per_epoch.max(1) as f32;
            for v in [&mut sum.critic, &mut sum.actor, &mut sum.regularizer, &mut sum.entropy, &mut sum.q_mean] {
                *v /= k;
            }
            if let Some(d) = &mut dsum {
                d.loss /= k;
                d.expert_mean /= k;
                d.policy_mean /= k;
            }
            Ok((sum, dsum))
        };
        // The web has no threads: the levels update one after the other there.
        #[cfg(target_arch = "wasm32")]
        let (low_result, high_result) =
            (run_level(low, disc_low, low_rows, low_reward, low_psi, low_flags), high.as_mut().map(|h| run_level(h, disc_high, high_rows, high_reward, config.psi, high_flags)));
        #[cfg(not(target_arch = "wasm32"))]
        let (low_result, high_result) = std::thread::scope(|scope| {
            let high_thread = high.as_mut().map(|h| {
                std::thread::Builder::new()
                    .name("crisp-update-high".into())
                    .spawn_scoped(scope, || run_level(h, disc_high, high_rows, high_reward, config.psi, high_flags))
            });
            let low_result = run_level(low, disc_low, low_rows, low_reward, low_psi, low_flags);
            let high_result = match high_thread {
                Some(Ok(handle)) => Some(handle.join().unwrap_or_else(|_| Err(TrainError::Config("the high-level update thread panicked".into())))),
                Some(Err(e)) => Some(Err(TrainError::Config(format!("cannot start the high-level update thread: {e}")))),
                None => None,
            };
            (low_result, high_result)
        });
        let (low_losses, disc_low_stats) = low_result?;
        let (high_losses, disc_high_stats) = match high_result.transpose()? {
            Some((l, d)) => (Some(l), d),
            None => (None, None),
        };
        Ok((low_losses, high_losses, disc_low_stats, disc_high_stats))
    }

    /// A frozen copy of the current primitive (the low-level policy and its normalizers).
    pub fn primitive(&self) -> crate::primitive::TrainedPrimitive {
        let c = &self.config;
        crate::primitive::TrainedPrimitive::new(
            c.task,
            format!("{} seed {}, epoch {}", c.method, c.seed, self.epoch),
            self.epoch,
            self.low.sac.policy_snapshot(),
            self.low.obs_norm.clone(),
            self.low.goal_norm.clone(),
            self.low.view,
        )
    }

    /// Runs PIP over `demos` with the current primitive (deterministic low-level actions) and
    /// `config`, without touching the run's `D_g`: what `crisp parse` and the PIP stepper show.
    pub fn parse(&self, demos: &[Episode], config: &PipConfig) -> Result<Vec<Parsed>, TrainError> {
        let task = self.config.task;
        let make = move || task.make();
        Ok(pip::parse_all(demos, &make, &self.primitive(), config)?)
    }

    /// Deterministic evaluation on `episodes` layouts of `range`: success rate, the
    /// non-stationarity distance, and the proposed subgoals of the first episodes. With
    /// `redraw_goals`, episode `i` runs its instance toward the goal redrawn by seed
    /// `redraw_goals + i` (a diagnostic: the training mazes toward goals never trained on).
    pub fn evaluate(&mut self, range: std::ops::Range<u64>, episodes: usize, redraw_goals: Option<u64>) -> Result<(f32, Option<f32>, Vec<ProposedSubgoals>), TrainError> {
        let mut successes = 0;
        let mut dist_sum = 0.0f32;
        let mut dist_n = 0usize;
        let mut proposed = Vec::new();
        let span = (range.end - range.start).max(1);
        for i in 0..episodes {
            let layout = range.start + i as u64 % span;
            let r = self.rollout(layout, redraw_goals.map(|g| g.wrapping_add(i as u64)), false)?;
            for (subgoal, reached) in r.subgoals.iter().zip(&r.reached_states) {
                dist_sum += self.env.distance_to_subgoal(reached, subgoal);
                dist_n += 1;
            }
            successes += usize::from(r.success);
            if proposed.len() < 10 {
                proposed.push((layout, r.subgoals, r.reached_states));
            }
        }
        let rate = successes as f32 / episodes.max(1) as f32;
        Ok((rate, (dist_n > 0).then(|| dist_sum / dist_n as f32), proposed))
    }
}

/// One episode of the hierarchy, as [`Trainer::rollout`] ran it.
#[derive(Default)]
struct Rollout {
    /// The low level's (or the flat agent's) transitions, with each step's subgoal.
    low: ReplayEpisode,
    /// The high level's transitions (empty for the flat agent).
    high: ReplayEpisode,
    /// Each proposed subgoal, and the state the primitive reached for it.
    subgoals: Vec<Vec<f32>>,
    reached_states: Vec<Vec<f32>>,
    /// HAC's penalty transitions: the subgoals tested and missed.
    high_tests: Vec<ReplayEpisode>,
    /// How many subgoals the primitive reached.
    reached_count: usize,
    steps: usize,
    success: bool,
}

/// The high level's expert rows of `relabel_expert_goals`: each `D_g` transition `(s, s_g)` of
/// `demo` toward every demo state from its subgoal on but the last (whose row toward the final
/// goal is already there), as `(observation, goal, subgoal action)`.
fn hindsight_expert_rows<'a>(demo: &'a Episode, transitions: &'a [pip::SubgoalTransition], goals: &'a GoalBox) -> impl Iterator<Item = ExpertRow> + 'a {
    let last = demo.achieved_goals.len().saturating_sub(1);
    transitions.iter().flat_map(move |t| {
        let action = goals.to_action(&t.subgoal);
        (t.to..last).map(move |k| (t.observation.clone(), demo.achieved_goals[k].clone(), action.clone()))
    })
}

/// The error for `redraw_train_goals` (or a redrawn evaluation) on a task whose goal is part of
/// its instance.
fn cannot_redraw(task: TaskKind) -> TrainError {
    TrainError::Config(format!("the {task} task cannot redraw a goal apart from its instance (redraw_train_goals and `crisp eval --redraw-goals` need the maze)"))
}

/// Splits parsed segments into runs where each segment starts where the previous one ended.
fn contiguous(segments: &[pip::Segment]) -> Vec<&[pip::Segment]> {
    let mut chains = Vec::new();
    let mut start = 0;
    for i in 1..=segments.len() {
        if i == segments.len() || segments[i].start != segments[i - 1].end {
            if i > start {
                chains.push(&segments[start..i]);
            }
            start = i;
        }
    }
    chains
}

/// The demo's steps through a chain of segments, each step's goal its segment's subgoal: the
/// low level's expert episode (Eq. 2's `D_g^L` as transitions).
fn low_expert_episode(demo: &Episode, chain: &[pip::Segment]) -> ReplayEpisode {
    let (first, last) = (chain[0].start, chain[chain.len() - 1].end);
    let mut ep = ReplayEpisode { len: last - first, ..ReplayEpisode::default() };
    for t in first..=last {
        ep.obs.extend_from_slice(&demo.observations[t]);
        ep.achieved.extend_from_slice(&demo.achieved_goals[t]);
    }
    for s in chain {
        for t in s.start..s.end {
            ep.goals.extend_from_slice(&demo.achieved_goals[s.end]);
            ep.actions.extend_from_slice(&demo.actions[t]);
        }
    }
    ep.penalties = vec![0.0; ep.len];
    ep
}

/// A chain of `D_g` transitions as a high-level episode: from each segment's start, the subgoal
/// (its end state, as a `[-1, 1]` action) leads to that state, toward the demo's goal.
fn high_expert_episode(demo: &Episode, chain: &[pip::Segment], goals: &GoalBox) -> ReplayEpisode {
    let mut ep = ReplayEpisode { len: chain.len(), ..ReplayEpisode::default() };
    ep.obs.extend_from_slice(&demo.observations[chain[0].start]);
    ep.achieved.extend_from_slice(&demo.achieved_goals[chain[0].start]);
    for s in chain {
        ep.obs.extend_from_slice(&demo.observations[s.end]);
        ep.achieved.extend_from_slice(&demo.achieved_goals[s.end]);
        ep.goals.extend_from_slice(&demo.desired_goals[s.start]);
        ep.actions.extend(goals.to_action(&demo.achieved_goals[s.end]));
    }
    ep.penalties = vec![0.0; ep.len];
    ep
}

fn push_state(ep: &mut ReplayEpisode, obs: &Observation) {
    ep.obs.extend_from_slice(&obs.observation);
    ep.achieved.extend_from_slice(&obs.achieved_goal);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pip::Segment;

    /// A 1-D demo whose state at step `t` is `t`, with action `10 t` and goal 99.
    fn line_demo(len: usize) -> Episode {
        let state = |t: usize| vec![t as f32];
        Episode {
            layout: 0,
            observations: (0..=len).map(state).collect(),
            achieved_goals: (0..=len).map(state).collect(),
            desired_goals: vec![vec![99.0]; len + 1],
            actions: (0..len).map(|t| vec![10.0 * t as f32]).collect(),
        }
    }

    #[test]
    fn hac_penalizes_each_tested_and_missed_subgoal_with_minus_h_and_no_bootstrap() {
        let config = |method, p| TrainConfig { method, subgoal_test_prob: p, ..TrainConfig::smoke() };
        let mut hac = Trainer::new(config(Method::Hac, 1.0)).expect("hac");
        let r = hac.rollout(0, None, true).expect("rollout");
        let missed = r.subgoals.len() - r.reached_count;
        assert!(missed > 0, "an untrained primitive misses subgoals");
        assert_eq!(r.high_tests.len(), missed, "every subgoal is tested, every miss penalized");
        let h = hac.spec.high_level_horizon as f32;
        for t in &r.high_tests {
            assert!(t.terminal && t.len == 1 && t.penalties == [-h], "{t:?}");
        }
        // The penalty keeps the subgoal asked for; the hindsight transition says what was reached.
        let missed_at: Vec<usize> = r.subgoals.iter().zip(&r.reached_states).enumerate().filter(|(_, (g, s))| !hac.env.subgoal_reached(s, g)).map(|(i, _)| i).collect();
        let ad = hac.spec.goal_dim;
        for (t, &i) in r.high_tests.iter().zip(&missed_at) {
            assert_eq!(r.high.actions[i * ad..(i + 1) * ad], hac.goals.to_action(&r.reached_states[i])[..]);
            assert_eq!(hac.goals.to_goal(&t.actions), r.subgoals[i]);
        }
        let mut untested = Trainer::new(config(Method::Hac, 0.0)).expect("hac");
        assert!(untested.rollout(0, None, true).expect("rollout").high_tests.is_empty());
        let mut hier = Trainer::new(config(Method::Hier, 1.0)).expect("hier");
        assert!(hier.rollout(0, None, true).expect("rollout").high_tests.is_empty(), "only HAC tests subgoals");
        let evaluation = hac.rollout(0, None, false).expect("rollout");
        assert!(evaluation.high_tests.is_empty(), "evaluation tests nothing");
    }

    #[test]
    fn sagas_discriminator_learns_from_what_the_primitive_reached_in_the_newest_episodes() {
        let mut saga = Trainer::new(TrainConfig { method: Method::Saga, saga_recent_episodes: 2, epochs: 3, ..TrainConfig::smoke() }).expect("saga");
        let mut reached = Vec::new();
        for _ in 0..3 {
            let report = saga.step_epoch().expect("epoch");
            assert!(report.metrics.disc_high.is_some() && report.pip.is_none(), "a high-level discriminator, no demos to parse");
            let newest: Vec<_> = saga.high.as_ref().expect("high").replay.recent(2).cloned().collect();
            reached.push(newest);
        }
        // The rows of the last update: the newest two episodes, each state toward what was reached.
        let newest = reached.last().expect("epochs");
        let gd = saga.spec.goal_dim;
        let want: Vec<Vec<f32>> = newest.iter().flat_map(|ep| (0..ep.len).map(move |t| ep.achieved[(t + 1) * gd..(t + 2) * gd].to_vec())).collect();
        assert_eq!(saga.high_expert.len(), want.len());
        for (row, w) in saga.high_expert.iter().zip(&want) {
            assert_eq!(row.2, saga.goals.to_action(w));
        }
        assert!(saga.low_expert.is_empty() && saga.disc_low.is_none(), "SAGA's primitive is plain SAC");
    }

    #[test]
    fn only_a_hierarchys_primitive_relabels_within_its_window() {
        let config = |method| TrainConfig { method, low_her_window: 15, ..TrainConfig::smoke() };
        let hier = Trainer::new(config(Method::Hier)).expect("hier");
        assert_eq!(hier.low.replay.future_window(), Some(15));
        assert_eq!(hier.high.as_ref().expect("high level").replay.future_window(), None);
        let flat = Trainer::new(config(Method::Flat)).expect("flat");
        assert_eq!(flat.low.replay.future_window(), None, "the flat agent pursues the goal for the whole episode");
        let off = Trainer::new(TrainConfig { low_her_window: 0, ..config(Method::Hier) }).expect("hier");
        assert_eq!(off.low.replay.future_window(), None);
    }

    #[test]
    fn grid_scale_multiplies_the_maze_grid_inputs_of_both_levels_only() {
        let trainer = Trainer::new(TrainConfig { method: Method::Hier, grid_scale: 0.1, ..TrainConfig::smoke() }).expect("hier");
        let obs = trainer.env.observe();
        let unscaled = Trainer::new(TrainConfig { method: Method::Hier, grid_scale: 1.0, ..TrainConfig::smoke() }).expect("hier");
        for (level, plain) in [(&trainer.low, &unscaled.low), (trainer.high.as_ref().expect("high"), unscaled.high.as_ref().expect("high"))] {
            let (a, b) = (level.input(&obs.observation, &obs.desired_goal), plain.input(&obs.observation, &obs.desired_goal));
            assert_eq!(a[..3], b[..3], "the gripper position is untouched");
            assert_eq!(a[124..], b[124..], "the goal is untouched");
            for (x, y) in a[3..124].iter().zip(&b[3..124]) {
                assert!((x - 0.1 * y).abs() < 1e-6, "{x} vs {y}");
            }
            assert!(b[3..124].iter().any(|v| v.abs() > 0.1), "the grid inputs are not all zero");
        }
        assert_eq!((TrainConfig::default().grid_scale, TrainConfig::paper().grid_scale), (0.03, 1.0), "the CPU preset scales, the paper's does not");
        let toml = toml::to_string(&TrainConfig::default()).expect("serializes").replace("grid_scale = 0.03\n", "");
        assert!(!toml.contains("grid_scale"));
        assert_eq!(toml::from_str::<TrainConfig>(&toml).expect("parses").grid_scale, 1.0, "a config from before the field keeps the grid as it was");
    }

    #[test]
    fn the_egocentric_view_feeds_every_network_and_its_primitive_round_trips() {
        let pick = TrainConfig { task: TaskKind::Pick, method: Method::Hier, grid_view: GridView::Egocentric, ..TrainConfig::smoke() };
        assert!(matches!(Trainer::new(pick), Err(TrainError::Config(m)) if m.contains("egocentric")));
        let config = TrainConfig { method: Method::CrispIrl, grid_view: GridView::Egocentric, epochs: 3, ..TrainConfig::smoke() };
        let mut trainer = Trainer::new(config).expect("maze");
        let ego = crisp_env::maze::EGO_OBS_DIM;
        let obs = trainer.env.reset(5);
        for level in [&trainer.low, trainer.high.as_ref().expect("high")] {
            assert_eq!((level.obs_dim, level.view_dim, level.obs_norm.dim(), level.in_dim()), (124, ego, ego, ego + 3));
            assert_eq!(level.input(&obs.observation, &obs.desired_goal).len(), ego + 3);
        }
        while !trainer.finished() {
            trainer.step_epoch().expect("an epoch with the egocentric view");
        }
        // The primitive sees the task's observations as the run did, also read back from bytes.
        let primitive = trainer.primitive();
        let restored = crate::primitive::TrainedPrimitive::from_bytes("test", &primitive.to_bytes().expect("bytes")).expect("reads back");
        let a = crate::pip::Primitive::act(&primitive, &obs.observation, &obs.desired_goal);
        assert_eq!(a, crate::pip::Primitive::act(&restored, &obs.observation, &obs.desired_goal));
        assert_eq!(a, trainer.low.act(&obs.observation, &obs.desired_goal, true, &mut ChaCha8Rng::seed_from_u64(0)));
    }

    #[test]
    fn redrawn_training_goals_keep_the_maze_and_need_a_task_that_can_redraw() {
        let pick = TrainConfig { task: TaskKind::Pick, method: Method::Hier, redraw_train_goals: true, ..TrainConfig::smoke() };
        assert!(matches!(Trainer::new(pick), Err(TrainError::Config(m)) if m.contains("redraw_train_goals") && m.contains("pick")));
        let mut trainer = Trainer::new(TrainConfig { method: Method::Hier, redraw_train_goals: true, ..TrainConfig::smoke() }).expect("maze");
        let mut env = crisp_env::maze::MazeEnv::new();
        let own = env.reset(3);
        let (mut redrawn_goals, mut same_grid) = (std::collections::HashSet::new(), true);
        for goal_seed in 0..8 {
            let r = trainer.rollout(3, Some(goal_seed), false).expect("rollout");
            let expected = env.reset_with_redrawn_goal(3, goal_seed).expect("the maze redraws goals");
            assert_eq!(r.high.goals[..3], expected.desired_goal[..], "the episode pursues the redrawn goal");
            same_grid &= r.high.obs[3..124] == own.observation[3..124];
            redrawn_goals.insert(expected.desired_goal.iter().map(|v| v.to_bits()).collect::<Vec<_>>());
        }
        assert!(same_grid, "a redrawn goal keeps the layout's walls");
        assert!(redrawn_goals.len() > 1, "the goal seeds draw different goals");
        let own_only = trainer.rollout(3, None, false).expect("rollout");
        assert_eq!(own_only.high.goals[..3], own.desired_goal[..]);
    }

    #[test]
    fn hindsight_expert_rows_aim_each_subgoal_at_every_later_demo_state() {
        let demo = line_demo(6);
        let goals = GoalBox { low: vec![0.0], high: vec![10.0] };
        let rows: Vec<ExpertRow> = hindsight_expert_rows(&demo, &[pip::transition(&demo, 0, 2), pip::transition(&demo, 2, 6)], &goals).collect();
        // (0 -> 2) toward states 2, 3, 4, 5 (6 is the final state); (2 -> 6) toward none.
        let expected: Vec<ExpertRow> = (2..6).map(|k| (vec![0.0], vec![k as f32], vec![-0.6])).collect();
        assert_eq!(rows.len(), expected.len());
        for (r, e) in rows.iter().zip(&expected) {
            assert_eq!((&r.0, &r.1), (&e.0, &e.1));
            assert!((r.2[0] - e.2[0]).abs() < 1e-6, "subgoal 2 in [0, 10] is action -0.6, got {}", r.2[0]);
        }
    }

    #[test]
    fn segments_split_into_contiguous_chains_at_gaps() {
        let segs = [Segment { start: 0, end: 2 }, Segment { start: 2, end: 3 }, Segment { start: 4, end: 6 }];
        let chains = contiguous(&segs);
        assert_eq!(chains, vec![&segs[..2], &segs[2..]]);
        assert!(contiguous(&[]).is_empty());
    }

    #[test]
    fn expert_episodes_follow_the_demo_toward_each_segments_subgoal() {
        let demo = line_demo(6);
        let chain = [Segment { start: 1, end: 3 }, Segment { start: 3, end: 4 }];
        let low = low_expert_episode(&demo, &chain);
        assert_eq!(low.len, 3);
        assert_eq!(low.obs, vec![1.0, 2.0, 3.0, 4.0]);
        assert_eq!(low.actions, vec![10.0, 20.0, 30.0]);
        // Steps 1 and 2 head for state 3, step 3 for state 4.
        assert_eq!(low.goals, vec![3.0, 3.0, 4.0]);

        let boxed = GoalBox { low: vec![0.0], high: vec![8.0] };
        let high = high_expert_episode(&demo, &chain, &boxed);
        assert_eq!(high.len, 2);
        assert_eq!(high.obs, vec![1.0, 3.0, 4.0]);
        assert_eq!(high.achieved, vec![1.0, 3.0, 4.0]);
        assert_eq!(high.goals, vec![99.0, 99.0]);
        // Subgoals 3 and 4 in [0, 8] as [-1, 1] actions.
        assert_eq!(high.actions, vec![-0.25, 0.0]);
    }
}
