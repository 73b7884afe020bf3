//! The trainer: Algorithm 2 of the paper (CRISP) and every baseline, from one loop.
//!
//! One epoch = one training episode collected with both levels exploring
//! ([`rollout`](self::rollout)), then `updates_per_epoch` gradient updates of each level
//! ([`update`](self::update); the two levels update at the same time on two named threads), a
//! rebuild of `D_g` every `pip_period` epochs for the PIP methods
//! ([`expert_data`](self::expert_data)), and an evaluation on the held-out test layouts every
//! `eval_every` epochs. What differs between methods is data, [`crate::method::MethodSpec`]:
//! this module never matches on a method's name.
//!
//! The rooms: `epoch.rs` (an epoch's phases, whole or in slices for the web), `level.rs` (one
//! level's learner, normalizers, replays), `rollout.rs` (one episode of the hierarchy, training
//! and evaluation, an env step at a time if need be), `update.rs` (the gradient updates and
//! regularizers), `expert_data.rs` (`D_g`, expert rows and expert replays), `checkpoint.rs`
//! (whole-run checkpoints), `metrics.rs` (what an epoch reports).

use crisp_env::{Env, EnvSpec, Split, TaskKind};
use crisp_expert::{DemoSet, Episode};
use crisp_learn::discriminator::Discriminator;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::config::TrainConfig;
use crate::method::{MethodSpec, PrimitiveKind, Regularizer};
use crate::pip::{self, Parsed, PipConfig, SubgoalTransition};
use crate::primitive::StraightLine;

mod checkpoint;
mod epoch;
mod evaluate;
mod expert_data;
mod level;
mod metrics;
mod rollout;
mod update;

pub use crate::error::TrainError;
pub use epoch::EpochWork;
pub use evaluate::Evaluation;
pub(crate) use level::Level;
pub use metrics::{CurriculumSnapshot, EpochMetrics, EpochProfile, EpochReport, ProposedSubgoals};

/// An expert row of a regularizer: observation, goal, action.
pub(crate) type ExpertRow = (Vec<f32>, Vec<f32>, Vec<f32>);

/// A training run of any method.
pub struct Trainer {
    pub(crate) config: TrainConfig,
    /// What the configured method does.
    method: MethodSpec,
    pub(crate) env: Box<dyn Env>,
    pub(crate) spec: EnvSpec,
    pub(crate) rng: ChaCha8Rng,
    pub(crate) demos: Vec<Episode>,
    pub(crate) high: Option<Level>,
    pub(crate) low: Level,
    pub(crate) disc_high: Option<Discriminator>,
    pub(crate) disc_low: Option<Discriminator>,
    goals: level::GoalBox,
    /// RAPS's hand-designed primitive, acting in place of the low-level learner (or the flat
    /// agent, in tests that script an episode).
    scripted: Option<std::sync::Arc<dyn pip::Primitive + Send + Sync>>,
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

/// The error for `redraw_train_goals` (or a redrawn evaluation) on a task whose goal is part of
/// its instance.
fn cannot_redraw(task: TaskKind) -> TrainError {
    TrainError::Config(format!("the {task} task cannot redraw a goal apart from its instance (redraw_train_goals and `crisp eval --redraw-goals` need the maze)"))
}

impl Trainer {
    /// Sets up a run: validates the config, loads the demos the method needs, builds the
    /// learners.
    pub fn new(config: TrainConfig) -> Result<Self, TrainError> {
        config.validate().map_err(|e| TrainError::Config(e.to_string()))?;
        let method = config.method.spec();
        let mut env = config.task.name.make();
        if config.diagnostics.redraw_train_goals && env.reset_with_redrawn_goal(Split::Train.range().start, 0).is_none() {
            return Err(cannot_redraw(config.task.name));
        }
        let scripted = match (method.primitive, config.task.name) {
            (PrimitiveKind::Learned, _) => None,
            (PrimitiveKind::HandMade, task) if task.is_maze() => Some(std::sync::Arc::new(StraightLine::for_task(task)) as std::sync::Arc<dyn pip::Primitive + Send + Sync>),
            (PrimitiveKind::HandMade, task) => {
                return Err(TrainError::Config(format!("{} needs a hand-designed primitive, and the {task} task has none (only the maze has one)", config.method)));
            }
        };
        let spec = env.spec().clone();
        config.view().check(&spec).map_err(TrainError::Config)?;
        let demos = if method.uses_demos() {
            let set = if let Some(path) = &config.task.demos {
                DemoSet::load(path, Some(&spec))?
            } else {
                let (name, bytes) = crate::bundled_demos(config.task.name);
                DemoSet::from_npz_bytes(name, bytes, Some(&spec))?
            };
            let n = config.task.demo_count.unwrap_or(set.episodes.len()).min(set.episodes.len());
            set.episodes.into_iter().take(n).collect()
        } else {
            Vec::new()
        };
        let seed = config.seed;
        // The primitive of a hierarchy relabels within its own reach (0: no window, which
        // `with_future_window` takes care of); a flat agent over the whole episode.
        let low_window = method.hierarchical().then_some(config.diagnostics.low_her_window);
        // Every learner of the run trains on one device; a machine without it is a config error.
        let device = config.device.train_device().map_err(|e| TrainError::Config(format!("device: {e}")))?;
        let low = Level::new(&device, &spec, spec.action_dim, config.low_sac(), &config, low_window, seed.wrapping_mul(2).wrapping_add(1));
        let high = method.hierarchical().then(|| Level::new(&device, &spec, spec.goal_dim, config.high_sac(), &config, None, seed.wrapping_mul(2).wrapping_add(2)));
        let in_dim = low.in_dim();
        let disc = config.regularizer.discriminator.clone();
        let disc_low = (method.low == Regularizer::Lsgan).then(|| Discriminator::on(&device, in_dim, spec.action_dim, disc.clone(), seed ^ 0xd15c_0001));
        let disc_high = (method.high == Regularizer::Lsgan && high.is_some()).then(|| Discriminator::on(&device, in_dim, spec.goal_dim, disc, seed ^ 0xd15c_0002));
        let goals = level::GoalBox::of(&spec);
        let mut trainer = Self {
            rng: ChaCha8Rng::seed_from_u64(seed),
            method,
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
        self.epoch >= self.config.budget.epochs
    }

    /// The demos in use.
    pub fn demos(&self) -> &[Episode] {
        &self.demos
    }

    /// Replaces a hierarchy's learned low level by the task's hand-made primitive
    /// ([`crate::primitive::reference`]) for every later episode, training and evaluation alike:
    /// rung S4c of the fidelity ladder scores a trained high level over it (`crisp eval
    /// --hand-made-low`). A flat method has no low level to replace.
    pub fn use_hand_made_low_level(&mut self) -> Result<&'static str, TrainError> {
        if self.high.is_none() {
            return Err(TrainError::Config(format!("{} is flat: it has no low level to replace", self.config.method)));
        }
        let (primitive, label) = crate::primitive::reference(self.config.task.name);
        self.scripted = Some(primitive);
        Ok(label)
    }

    /// A frozen copy of the current primitive (the low-level policy and its normalizers).
    pub fn primitive(&self) -> crate::primitive::TrainedPrimitive {
        let c = &self.config;
        crate::primitive::TrainedPrimitive::new(
            c.task.name,
            &self.spec,
            crate::primitive::run_label(c, self.epoch),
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
        let task = self.config.task.name;
        let make = move || task.make();
        Ok(pip::parse_all(demos, &make, &self.primitive(), config)?)
    }
}

#[cfg(test)]
mod tests {
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    use super::*;
    use crate::config::{GridView, Method};

    #[test]
    fn sagas_discriminator_learns_from_what_the_primitive_reached_in_the_newest_episodes() {
        let mut saga = Trainer::new(TrainConfig::smoke().with(|w| {
            w.method = Method::Saga;
            w.baselines.saga_recent_episodes = 2;
            w.budget.epochs = 3;
        }))
        .expect("saga");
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
    fn an_authors9_network_sees_9_inputs_and_pip_resets_from_the_full_state() {
        use crate::pip::Primitive as _;
        let config = TrainConfig::smoke().with_task(TaskKind::Pick).authors().with(|w| {
            w.budget.epochs = 2;
            w.budget.eval_episodes = 2;
        });
        assert_eq!(config.protocol.observation, crate::config::ObservationView::Authors9);
        let mut trainer = Trainer::new(config.clone()).expect("pick with the authors' observation");
        let high = trainer.high.as_ref().expect("a hierarchy");
        for level in [&trainer.low, high] {
            assert_eq!((level.obs_dim, level.view_dim, level.obs_norm.dim(), level.in_dim()), (20, 9, 9, 12), "the replay keeps 20 values, the networks see 9 and the goal");
        }
        // PIP runs over the demos' full 20-D states, and the levels train.
        let report = trainer.step_epoch().expect("an epoch");
        assert!(report.pip.is_some() && !trainer.d_g.is_empty(), "PIP built D_g");
        let primitive = trainer.primitive();
        let back = crate::primitive::TrainedPrimitive::from_bytes("authors9", &primitive.to_bytes().expect("bytes")).expect("reads back");
        let obs = trainer.env.reset(0);
        assert_eq!(back.act(&obs.observation, &obs.desired_goal), primitive.act(&obs.observation, &obs.desired_goal));
        let maze = Trainer::new(TrainConfig::smoke().with(|w| w.protocol.observation = crate::config::ObservationView::Authors9));
        assert!(matches!(maze, Err(TrainError::Config(m)) if m.contains("protocol.observation")));
        assert_eq!(TrainConfig::smoke().authors().protocol.observation, crate::config::ObservationView::Full, "the maze keeps its observation under the authors' preset");
    }

    #[test]
    fn only_a_hierarchys_primitive_relabels_within_its_window() {
        let config = |method| {
            TrainConfig::smoke().with(|w| {
                w.method = method;
                w.diagnostics.low_her_window = 15;
            })
        };
        let hier = Trainer::new(config(Method::Hier)).expect("hier");
        assert_eq!(hier.low.replay.future_window(), Some(15));
        assert_eq!(hier.high.as_ref().expect("high level").replay.future_window(), None);
        let flat = Trainer::new(config(Method::Flat)).expect("flat");
        assert_eq!(flat.low.replay.future_window(), None, "the flat agent pursues the goal for the whole episode");
        let off = Trainer::new(config(Method::Hier).with(|w| w.diagnostics.low_her_window = 0)).expect("hier");
        assert_eq!(off.low.replay.future_window(), None);
    }

    #[test]
    fn grid_scale_multiplies_the_maze_grid_inputs_of_both_levels_only() {
        let trainer = Trainer::new(TrainConfig::smoke().with(|w| {
            w.method = Method::Hier;
            w.normalizer.grid_scale = 0.1;
        }))
        .expect("hier");
        let obs = trainer.env.observe();
        let unscaled = Trainer::new(TrainConfig::smoke().with(|w| {
            w.method = Method::Hier;
            w.normalizer.grid_scale = 1.0;
        }))
        .expect("hier");
        for (level, plain) in [(&trainer.low, &unscaled.low), (trainer.high.as_ref().expect("high"), unscaled.high.as_ref().expect("high"))] {
            let (a, b) = (level.input(&obs.observation, &obs.desired_goal), plain.input(&obs.observation, &obs.desired_goal));
            assert_eq!(a[..3], b[..3], "the gripper position is untouched");
            assert_eq!(a[124..], b[124..], "the goal is untouched");
            for (x, y) in a[3..124].iter().zip(&b[3..124]) {
                assert!((x - 0.1 * y).abs() < 1e-6, "{x} vs {y}");
            }
            assert!(b[3..124].iter().any(|v| v.abs() > 0.1), "the grid inputs are not all zero");
        }
        assert_eq!((TrainConfig::default().normalizer.grid_scale, TrainConfig::paper().normalizer.grid_scale), (0.03, 1.0), "the CPU preset scales, the paper's does not");
    }

    #[test]
    fn the_egocentric_view_feeds_every_network_and_its_primitive_round_trips() {
        let pick = TrainConfig::smoke().with(|w| {
            w.task.name = TaskKind::Pick;
            w.method = Method::Hier;
            w.diagnostics.grid_view = GridView::Egocentric;
        });
        assert!(matches!(Trainer::new(pick), Err(TrainError::Config(m)) if m.contains("egocentric")));
        let config = TrainConfig::smoke().with(|w| {
            w.method = Method::CrispIrl;
            w.diagnostics.grid_view = GridView::Egocentric;
            w.budget.epochs = 3;
        });
        let mut trainer = Trainer::new(config).expect("maze");
        // The faithful maze's 126 values: the map, then the velocity.
        let ego = crisp_env::maze::EGO_OBS_DIM + 2;
        let obs = trainer.env.reset(5);
        for level in [&trainer.low, trainer.high.as_ref().expect("high")] {
            assert_eq!((level.obs_dim, level.view_dim, level.obs_norm.dim(), level.in_dim()), (126, ego, ego, ego + 3));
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
}
