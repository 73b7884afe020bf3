//! Expert demonstrations: generators for each task and the `.npz` demo file format.
//!
//! Part of CRISP Workbench. [`generate`] makes demos for a task in parallel (rayon) with
//! results that depend only on the seed; [`replay`] checks a demo by resetting the task to its
//! first state and stepping its actions; [`DemoSet`] reads and writes demo files (see
//! [`demo`] for the format).
//!
//! Generators: the maze's RRT expert ([`maze`]); the scripted experts of pick and place, bin and
//! hollow ([`tabletop`]); the rope's poke expert ([`rope`]); the kitchen's scripted expert ([`kitchen`]).

pub mod demo;
pub mod kitchen;
pub mod maze;
pub mod rope;
pub mod rrt;
pub mod tabletop;

use crisp_env::maze::MazeEnv;
use crisp_env::tabletop::TabletopEnv;
use crisp_env::{Env, EnvError, TaskKind};
pub use demo::{DemoError, DemoErrorKind, DemoSet, Episode, FORMAT_VERSION, LengthReport, MOTION_THRESHOLD, write_atomically};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

/// Why one demo attempt was discarded.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum DemoFailure {
    /// The planner found no path.
    #[error("planner: {0}")]
    Planner(String),
    /// Following the plan did not end within the goal threshold.
    #[error("replay ended {distance:.3} m from the goal")]
    MissedGoal {
        /// Final distance to the goal.
        distance: f32,
    },
    /// The plan needed more steps than the episode allows.
    #[error("not done after {steps} steps ({distance:.3} m from the goal)")]
    TooLong {
        /// The step budget.
        steps: usize,
        /// Distance left.
        distance: f32,
    },
    /// The environment rejected an action or state.
    #[error("environment: {0}")]
    Env(String),
    /// This task has no expert yet.
    #[error("no expert for task `{0}` yet")]
    NoExpert(String),
}

/// The outcome of [`generate`]: the kept demos and every discarded attempt.
#[derive(Clone, Debug)]
pub struct Generated {
    /// The demos that reached their goal, in attempt order.
    pub demos: DemoSet,
    /// `(attempt, layout, why)` for each discarded attempt.
    pub failures: Vec<(u64, u64, DemoFailure)>,
}

/// The name of a task's demo generator, as recorded in demo files.
pub fn generator_name(task: TaskKind) -> &'static str {
    match task.paper_task() {
        TaskKind::Rope => "poke",
        TaskKind::Maze => "rrt",
        _ => "scripted",
    }
}

/// How many training instances the demos cycle over by default: the paper's 100 layouts.
pub const DEFAULT_INSTANCES: usize = 100;

/// One demo attempt: attempt `k` uses training instance `k % 100` and a random stream
/// derived from `(seed, k)`, so results do not depend on threads or order.
pub fn attempt(task: TaskKind, seed: u64, k: u64) -> Result<Episode, DemoFailure> {
    attempt_over(task, seed, k, DEFAULT_INSTANCES)
}

/// The training instance that attempt `k` uses when demos cycle over `instances` of them:
/// `Split::Train.instance(k % instances)`, never a test or validation layout. With the default
/// 100 that is layout `k % 100`.
pub fn instance_of(k: u64, instances: usize) -> u64 {
    crisp_env::Split::Train.instance(k % instances.max(1) as u64)
}

/// [`attempt`] over `instances` training instances (see [`instance_of`]): more than 100 gives
/// demos on more training-class mazes (`0..100`, `300..400`, ...), for the trainer's
/// `train_instances` of the same number.
pub fn attempt_over(task: TaskKind, seed: u64, k: u64, instances: usize) -> Result<Episode, DemoFailure> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(k);
    let layout = instance_of(k, instances);
    if let Some(config) = task.maze_config() {
        let mut env = MazeEnv::with_config(config);
        let expert = maze::MazeExpertConfig::for_task(env.config());
        return maze::demo(&mut env, layout, &expert, &mut rng).map(|(e, _)| e);
    }
    if let Some(config) = task.tabletop_config() {
        let mut env = TabletopEnv::with_config(config);
        let expert = tabletop::TabletopExpertConfig::for_task(env.config());
        return tabletop::demo(&mut env, layout, &expert, &mut rng);
    }
    if let Some(config) = task.kitchen_config() {
        let mut env = crisp_env::kitchen::KitchenEnv::with_config(config);
        let expert = kitchen::KitchenExpertConfig::for_task(env.config());
        return kitchen::demo(&mut env, layout, &expert, &mut rng);
    }
    rope::demo(&mut crisp_env::rope::RopeEnv::with_config(task.rope_config().unwrap_or_default()), layout, &rope::RopeExpertConfig::default())
}

/// How many attempts [`generate`] makes at most for `count` demos: failed attempts are
/// replaced by further ones, up to `4 * count + 16` in all.
pub fn max_attempts(count: usize) -> u64 {
    4 * count as u64 + 16
}

/// A demo set of `task` made by its expert with `seed`, holding `episodes`.
pub fn demo_set(task: TaskKind, seed: u64, episodes: Vec<Episode>) -> DemoSet {
    let spec = task.make().spec().clone();
    DemoSet {
        task: task.name().to_owned(),
        generator: generator_name(task).to_owned(),
        generator_seed: seed,
        obs_dim: spec.obs_dim,
        goal_dim: spec.goal_dim,
        action_dim: spec.action_dim,
        episodes,
    }
}

/// Generates `count` demos that reach their goal. Attempts run in parallel; failed attempts
/// are replaced by further ones, up to [`max_attempts`] in all. `progress` is called after each
/// attempt with (attempts done, demos kept).
pub fn generate(task: TaskKind, count: usize, seed: u64, progress: &(dyn Fn(usize, usize) + Sync)) -> Generated {
    generate_over(task, count, seed, DEFAULT_INSTANCES, progress)
}

/// [`generate`] with attempts cycling over `instances` training instances ([`attempt_over`]).
pub fn generate_over(task: TaskKind, count: usize, seed: u64, instances: usize, progress: &(dyn Fn(usize, usize) + Sync)) -> Generated {
    let max_attempts = max_attempts(count);
    let mut kept: Vec<Episode> = Vec::with_capacity(count);
    let mut failures = Vec::new();
    let mut next = 0u64;
    let done = std::sync::atomic::AtomicUsize::new(0);
    while kept.len() < count && next < max_attempts {
        let batch = ((count - kept.len()) as u64).min(max_attempts - next);
        let results: Vec<_> = (next..next + batch)
            .into_par_iter()
            .map(|k| {
                let r = attempt_over(task, seed, k, instances);
                let n = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
                progress(n, kept.len());
                (k, r)
            })
            .collect();
        for (k, r) in results {
            match r {
                Ok(e) if kept.len() < count => kept.push(e),
                Ok(_) => {}
                Err(why) => failures.push((k, instance_of(k, instances), why)),
            }
        }
        next += batch;
    }
    Generated { demos: demo_set(task, seed, kept), failures }
}

/// Steps `env` from `first` with `act` until the goal is reached (then returns the demo) or
/// `budget` actions are spent: the loop of the state-feedback experts (table-top, rope).
pub fn rollout(
    env: &mut dyn Env,
    instance: u64,
    first: crisp_env::Observation,
    budget: usize,
    mut act: impl FnMut(&crisp_env::Observation) -> Vec<f32>,
) -> Result<Episode, DemoFailure> {
    let mut episode = Episode::starting_at(instance, &first);
    let mut obs = first;
    loop {
        if env.is_success(&obs.achieved_goal, &obs.desired_goal) {
            return Ok(episode);
        }
        if episode.actions.len() >= budget {
            return Err(DemoFailure::TooLong { steps: budget, distance: env.distance_to_goal(&obs.achieved_goal, &obs.desired_goal) });
        }
        let action = act(&obs);
        obs = env.step(&action).map_err(|e| DemoFailure::Env(e.to_string()))?.obs;
        episode.record(action, &obs);
    }
}

/// Steps `env` from `first` with `act` for exactly `horizon` actions, the expert holding or
/// refining once there: the demo succeeds when its last state is within the goal threshold
/// (the authors' experts and scoring).
pub fn rollout_to_horizon(
    env: &mut dyn Env,
    instance: u64,
    first: crisp_env::Observation,
    horizon: usize,
    mut act: impl FnMut(&crisp_env::Observation) -> Vec<f32>,
) -> Result<Episode, DemoFailure> {
    let mut episode = Episode::starting_at(instance, &first);
    let mut obs = first;
    for _ in 0..horizon {
        let action = act(&obs);
        obs = env.step(&action).map_err(|e| DemoFailure::Env(e.to_string()))?.obs;
        episode.record(action, &obs);
    }
    if env.is_success(&obs.achieved_goal, &obs.desired_goal) {
        Ok(episode)
    } else {
        Err(DemoFailure::MissedGoal { distance: env.distance_to_goal(&obs.achieved_goal, &obs.desired_goal) })
    }
}

/// The result of replaying one demo.
#[derive(Clone, Debug, PartialEq)]
pub struct Replay {
    /// Whether the final state is within the goal threshold.
    pub success: bool,
    /// Final distance between achieved and desired goal.
    pub final_distance: f32,
    /// The largest difference between a replayed observation and the recorded one.
    pub max_state_error: f32,
}

/// Replays `episode` on `env`: resets to its first state and steps its actions.
pub fn replay(env: &mut dyn Env, episode: &Episode) -> Result<Replay, EnvError> {
    let mut replayer = Replayer::default();
    loop {
        if let Some(done) = replayer.advance(env, episode, usize::MAX)? {
            return Ok(done);
        }
    }
}

/// A [`replay`] in steps, for a caller that must not wait for a whole episode (the web
/// workbench checks loaded demos a few steps per frame). Hand it the same env and episode each
/// time.
#[derive(Debug, Default)]
pub struct Replayer {
    /// The last observation, once reset.
    obs: Option<crisp_env::Observation>,
    /// Actions taken.
    t: usize,
    max_state_error: f32,
}

impl Replayer {
    /// Takes up to `max_steps` of the episode's actions (the first call resets `env` to its
    /// first state); the replay's outcome once every action is taken.
    pub fn advance(&mut self, env: &mut dyn Env, episode: &Episode, max_steps: usize) -> Result<Option<Replay>, EnvError> {
        let mut obs = if let Some(obs) = self.obs.take() {
            obs
        } else {
            let first = episode.observations.first().map_or(&[][..], Vec::as_slice);
            let goal = episode.desired_goals.first().map_or(&[][..], Vec::as_slice);
            env.reset_to_state(first, goal)?
        };
        let end = episode.actions.len().min(episode.observations.len().saturating_sub(1));
        let stop = self.t.saturating_add(max_steps).min(end);
        while self.t < stop {
            obs = env.step(&episode.actions[self.t])?.obs;
            let recorded = &episode.observations[self.t + 1];
            let err = obs.observation.iter().zip(recorded).map(|(a, b)| (a - b).abs()).fold(0.0, f32::max);
            self.max_state_error = self.max_state_error.max(err);
            self.t += 1;
        }
        if self.t < end {
            self.obs = Some(obs);
            return Ok(None);
        }
        let final_distance = env.distance_to_goal(&obs.achieved_goal, &obs.desired_goal);
        Ok(Some(Replay { success: env.is_success(&obs.achieved_goal, &obs.desired_goal), final_distance, max_state_error: self.max_state_error }))
    }
}
