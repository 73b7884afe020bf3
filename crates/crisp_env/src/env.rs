//! The goal-conditioned environment API every task and every learner uses.

use std::ops::Range;

use crate::Scene;

/// What an environment observes at one instant, split as gymnasium's `GoalEnv` does.
#[derive(Clone, Debug, PartialEq)]
pub struct Observation {
    /// The full observation vector (`EnvSpec::obs_dim` values).
    pub observation: Vec<f32>,
    /// The part of the state the goal is about (`EnvSpec::goal_dim` values).
    pub achieved_goal: Vec<f32>,
    /// The goal of the current episode (`EnvSpec::goal_dim` values).
    pub desired_goal: Vec<f32>,
}

/// The result of one [`Env::step`].
#[derive(Clone, Debug, PartialEq)]
pub struct Step {
    /// The observation after the action.
    pub obs: Observation,
    /// Sparse reward: `0` when the achieved goal is within the task threshold of the desired
    /// goal, `-1` otherwise (the paper's `r_ex`).
    pub reward: f32,
    /// Goal-conditioned tasks never terminate on their own (as in gymnasium-robotics); the
    /// hierarchy decides whether to stop on success. Always `false` for the current tasks.
    pub terminated: bool,
    /// `true` once the episode has run `EnvSpec::max_episode_steps` steps.
    pub truncated: bool,
    /// `true` when the achieved goal is within the threshold of the desired goal.
    pub success: bool,
}

impl Step {
    /// The step that ends in `obs`, the `steps`-th of its episode: sparse reward and success by
    /// the env's threshold, truncated at the env's horizon. Every task's `step` ends with it.
    pub fn scored(env: &(impl Env + ?Sized), obs: Observation, steps: usize) -> Self {
        let success = env.is_success(&obs.achieved_goal, &obs.desired_goal);
        Self { reward: if success { 0.0 } else { -1.0 }, terminated: false, truncated: steps >= env.spec().max_episode_steps, success, obs }
    }
}

/// Dimensions, bounds and the paper's per-task settings of one task.
#[derive(Clone, Debug, PartialEq)]
pub struct EnvSpec {
    /// The task's name as used on the command line and in demo files (`"maze"`).
    pub name: &'static str,
    /// Length of the observation vector.
    pub obs_dim: usize,
    /// Length of a goal (achieved or desired).
    pub goal_dim: usize,
    /// Length of an action.
    pub action_dim: usize,
    /// Lower bound of each action dimension.
    pub action_low: Vec<f32>,
    /// Upper bound of each action dimension.
    pub action_high: Vec<f32>,
    /// Lower bound of each observation dimension.
    pub obs_low: Vec<f32>,
    /// Upper bound of each observation dimension.
    pub obs_high: Vec<f32>,
    /// Lower bound of each goal dimension: the workspace high-level subgoals are bounded to.
    pub goal_low: Vec<f32>,
    /// Upper bound of each goal dimension.
    pub goal_high: Vec<f32>,
    /// Success threshold `delta` on the distance between achieved and desired goal.
    pub distance_threshold: f32,
    /// How that distance is measured for the episode's goal (L2 for every task but the kitchen).
    pub goal_metric: GoalMetric,
    /// How it is measured for a high-level subgoal, a state the primitive is to reach (the low
    /// level's reward, PIP's reachability, the non-stationarity distance); the same threshold
    /// applies. The goal metric for every task but the kitchen.
    pub subgoal_metric: GoalMetric,
    /// Flat horizon `T = H * c` (paper-settings.md): the episode is truncated after this many steps.
    pub max_episode_steps: usize,
    /// Low-level steps per subgoal `c` (paper-settings.md: 15 for the maze).
    pub low_level_horizon: usize,
    /// High-level steps per episode `H` (paper-settings.md: 15 for the maze).
    pub high_level_horizon: usize,
    /// The observation dimensions that hold a wall grid (the maze's 121 cells, `3..124`);
    /// empty for every other task.
    pub grid_dims: std::ops::Range<usize>,
    /// Where a high-level subgoal is snapped, per goal value: `[at or below 0, above 0]` of the
    /// high level's `[-1, 1]` action (the kitchen's element subgoals: each element at its closed
    /// or its goal value, as the authors' code snaps them by sign). `None`: subgoals are
    /// anywhere in the goal box (`goal_low..goal_high`), every task but the kitchen.
    pub subgoal_snap: Option<Vec<[f32; 2]>>,
}

/// How an achieved goal is compared with a desired one.
#[derive(Clone, Debug, PartialEq)]
pub enum GoalMetric {
    /// The L2 distance over all values (the paper's `||s_t - g||_2`).
    L2,
    /// Per element, as D4RL's kitchen: the distance is the largest of the elements' scaled L2
    /// distances (so within the threshold means every element is), and values in no element do
    /// not count.
    Elements(Vec<MetricElement>),
}

/// One element of [`GoalMetric::Elements`].
#[derive(Clone, Debug, PartialEq)]
pub struct MetricElement {
    /// The goal indices of the element.
    pub indices: Vec<usize>,
    /// Its L2 distance is multiplied by this before the threshold applies (1 for the task's own
    /// elements; 6 puts a grip point within 0.05 m under a 0.3 threshold).
    pub scale: f32,
}

impl GoalMetric {
    /// The distance between `a` and `b` under this metric.
    pub fn distance(&self, a: &[f32], b: &[f32]) -> f32 {
        match self {
            GoalMetric::L2 => goal_distance(a, b),
            GoalMetric::Elements(elements) => elements.iter().map(|e| e.scale * e.indices.iter().map(|&i| (a[i] - b[i]) * (a[i] - b[i])).sum::<f32>().sqrt()).fold(0.0, f32::max),
        }
    }
}

/// Errors an environment reports instead of panicking.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum EnvError {
    /// A vector had the wrong length.
    #[error("{what} has {got} values, expected {expected}")]
    WrongDimension {
        /// Which vector (action, observation, goal).
        what: &'static str,
        /// Its length.
        got: usize,
        /// The length the task expects.
        expected: usize,
    },
    /// A vector held NaN or an infinite value.
    #[error("{what}[{index}] is not finite ({value})")]
    NotFinite {
        /// Which vector.
        what: &'static str,
        /// The index of the first bad value.
        index: usize,
        /// The value itself.
        value: f32,
    },
    /// The state cannot be set up physically (a gripper inside a wall, a malformed grid).
    #[error("infeasible state: {0}")]
    InfeasibleState(String),
}

impl EnvError {
    /// Checks that `values` has `expected` finite entries.
    pub fn check_vector(what: &'static str, values: &[f32], expected: usize) -> Result<(), Self> {
        if values.len() != expected {
            return Err(Self::WrongDimension { what, got: values.len(), expected });
        }
        if let Some((index, &value)) = values.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(Self::NotFinite { what, index, value });
        }
        Ok(())
    }
}

/// The task-instance splits of the paper: 100 instances each for training, testing and
/// validation (appendix, "Maze navigation task"). An instance is selected by the `seed` of
/// [`Env::reset`]; for the maze it is the layout index.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Split {
    /// Instances `0..100`.
    Train,
    /// Instances `100..200`: the held-out instances success is reported on.
    Test,
    /// Instances `200..300`.
    Validation,
}

impl Split {
    /// All splits, in index order.
    pub const ALL: [Split; 3] = [Split::Train, Split::Test, Split::Validation];

    /// The instance indices of this split.
    pub fn range(self) -> Range<u64> {
        match self {
            Split::Train => 0..100,
            Split::Test => 100..200,
            Split::Validation => 200..300,
        }
    }

    /// The split an instance index belongs to, if any.
    pub fn of(index: u64) -> Option<Split> {
        Split::ALL.into_iter().find(|s| s.range().contains(&index))
    }

    /// The index of this split's instance `k`: its 100 (`range()`) first, then the further
    /// blocks of 100 that belong to it, every third block from 300 on (train `300..400`,
    /// `600..700`, ...; test `400..500`, ...). Generators that keep splits apart do so by this
    /// block class (`(index / 100) % 3`, see [`Split::class_of`]), so any `k` stays in the split.
    pub fn instance(self, k: u64) -> u64 {
        (k / 100) * 300 + self.range().start + k % 100
    }

    /// The block class of an instance index (`0` train, `1` test, `2` validation), for any
    /// index, also those past 300.
    pub fn class_of(index: u64) -> u64 {
        (index / 100) % 3
    }
}

/// A goal-conditioned task. See the crate docs for the invariants every implementation keeps.
pub trait Env: Send {
    /// Dimensions, bounds and horizons.
    fn spec(&self) -> &EnvSpec;

    /// Starts a new episode on task instance `seed` (for the maze: layout `seed`, with its
    /// start and goal). The same seed always gives the same initial observation.
    fn reset(&mut self, seed: u64) -> Observation;

    /// Starts an episode on task instance `seed` with its goal redrawn by `goal_seed`: the same
    /// instance (for the maze: walls, gates and start) toward another goal of the task's goal
    /// distribution, never one of another split's instances. Deterministic in both seeds.
    /// `None` where the task's goal is not separable from its instance (the default).
    fn reset_with_redrawn_goal(&mut self, seed: u64, goal_seed: u64) -> Option<Observation> {
        let _ = (seed, goal_seed);
        None
    }

    /// Applies one action (values outside the bounds are clipped).
    fn step(&mut self, action: &[f32]) -> Result<Step, EnvError>;

    /// Sparse reward for any pair of goals: `0` within the threshold, `-1` otherwise. Usable
    /// on relabeled goals.
    fn compute_reward(&self, achieved_goal: &[f32], desired_goal: &[f32]) -> f32 {
        if self.is_success(achieved_goal, desired_goal) { 0.0 } else { -1.0 }
    }

    /// Whether `achieved_goal` is within the task threshold of `desired_goal`.
    fn is_success(&self, achieved_goal: &[f32], desired_goal: &[f32]) -> bool {
        self.distance_to_goal(achieved_goal, desired_goal) <= self.spec().distance_threshold
    }

    /// The task's distance between two goals ([`EnvSpec::goal_metric`]), the one the success
    /// threshold applies to.
    fn distance_to_goal(&self, achieved_goal: &[f32], desired_goal: &[f32]) -> f32 {
        self.spec().goal_metric.distance(achieved_goal, desired_goal)
    }

    /// Whether `achieved_goal` has reached `subgoal` ([`EnvSpec::subgoal_metric`]).
    fn subgoal_reached(&self, achieved_goal: &[f32], subgoal: &[f32]) -> bool {
        self.distance_to_subgoal(achieved_goal, subgoal) <= self.spec().distance_threshold
    }

    /// The task's distance between an achieved goal and a subgoal ([`EnvSpec::subgoal_metric`]).
    fn distance_to_subgoal(&self, achieved_goal: &[f32], subgoal: &[f32]) -> f32 {
        self.spec().subgoal_metric.distance(achieved_goal, subgoal)
    }

    /// Rebuilds the physics so that the task is in the state `observation` describes (for
    /// example a state of a demo) with goal `desired_goal`; stepping from there behaves as it
    /// did when that state was first reached. Resets the step counter.
    fn reset_to_state(&mut self, observation: &[f32], desired_goal: &[f32]) -> Result<Observation, EnvError>;

    /// The current observation.
    fn observe(&self) -> Observation;

    /// Every body with its shape and pose, for viewers and recorders.
    fn scene(&self) -> Scene;
}

/// L2 distance between two goals (the paper's `||s_t - g||_2`).
pub fn goal_distance(a: &[f32], b: &[f32]) -> f32 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum::<f32>().sqrt()
}
