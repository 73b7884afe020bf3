//! The kitchen (appendix "Franka kitchen Environment"; D4RL's `kitchen` task set).
//!
//! A counter (top at `z = 0`) with the Franka kitchen's parts on rapier3d joints with limits:
//! a **microwave** door on a vertical hinge, four **burner knobs** and a **light switch** (levers
//! turning about vertical axes), a **slide cabinet** door on a slide and a **hinge cabinet** with
//! two doors, and a **kettle** as a free body on the bottom burner. Every articulated part is a
//! multibody (reduced-coordinate) link on a fixed base, so its observed joint position is exact
//! and a state rebuilt from the observation is the state observed. Each joint holds where it is
//! left by a velocity motor with a capped force (joint friction). The robot is the two-finger
//! [`Gripper`] of the table-top tasks, driven at the end effector the same way ([`Drive`]).
//!
//! - **Action** (4-D, each in `[-1, 1]`): xyz offset of the grip point scaled by 0.05 m per
//!   step, and the finger command (`-1` closed, `1` open), as the table-top tasks.
//! - **Observation** (30-D, [`layout`]): 8 robot values then 22 object values, in the D4RL
//!   order of elements (burners, light switch, slide cabinet, hinge cabinet, microwave, kettle):
//!   `0..3` grip point, `3..6` its velocity, `6` finger opening, `7` its rate; `8..16` the four
//!   knobs as (angle, angular rate) pairs (the second pair, `10..12`, is D4RL's *bottom
//!   burner*, the fourth, `14..16`, its *top burner*); `16..18` light switch (angle, rate);
//!   `18` slide cabinet (m); `19, 20` hinge cabinet left and right door angles; `21, 22`
//!   microwave door (angle, rate); `23..26` kettle position, `26..30` its orientation as a
//!   quaternion `(w, x, y, z)` as D4RL's `qpos`. Angles in radians; opening a door or turning
//!   a knob makes its angle negative (the hinge cabinet's right door positive), as D4RL's.
//! - **Goal** ([`KitchenConfig::subgoal_space`]): on `kitchen`, the task elements' values
//!   (2-D: microwave, bottom burner; [`SubgoalSpace::Elements`], the authors' code: their 30-D
//!   subgoal has only these active, the rest scaled by 1e-6); on `kitchen-easy`, a whole 30-D
//!   state ([`SubgoalSpace::Full`]). Success (the paper's reward) when every **task element**
//!   ([`KitchenConfig::task_elements`]: the microwave door at -0.75 and the bottom burner knob
//!   at -0.88, D4RL's values) is within 0.3 of the goal's ([`crate::GoalMetric::Elements`]);
//!   the other values of a goal do not count. D4RL's bottom burner element is a pair
//!   (-0.88, -0.01) whose second value is a second joint of its knob model; ours has one joint,
//!   so the element is its angle (the value after it is the knob's rate, which a subgoal taken
//!   from the middle of a push could never match at rest). Either order of the two subtasks
//!   succeeds. Episodes last 280 steps (paper-settings.md: `H = c = 17`).
//! - **Subgoals** (what the high level proposes and PIP labels). On `kitchen`, element values,
//!   reached when each is within 0.3; the high level's choice is snapped per element to its
//!   closed or its goal value (`EnvSpec::subgoal_snap`), so it in effect chooses which subtask
//!   comes next, as in the authors' code. On `kitchen-easy`, whole states, reached when the task
//!   elements are within 0.3 **and the grip point within 0.05 m**
//!   ([`KitchenConfig::subgoal_grip_tolerance`], `EnvSpec::subgoal_metric`): with the task
//!   elements alone, a whole-state subgoal before the microwave moves would count as reached
//!   from the start. The episode's success is D4RL's on both.
//! - **Motion** ([`KitchenConfig::motion`]): on `kitchen` the grip point tracks its command with
//!   lag, the spring of [`crate::motion`] fitted to the authors' Fetch arm (its velocity at the
//!   step's end is observed, so a reset reproduces it); on `kitchen-easy` it moves exactly
//!   `0.05 * a` per step.
//! - **Instances**: `reset(seed)` draws the gripper's start in front of the kitchen and small
//!   offsets of every joint from its closed position (D4RL likewise perturbs its start); the
//!   goal is the start with the task elements set to their goal values.
//! - **Reset to state**: the world is rebuilt from the 30 values: gripper, every joint
//!   position, the rates of the knobs, the light switch and the microwave, the kettle's pose.
//!   The cabinets' and the kettle's velocities are not observed (as in D4RL's `qpos` half) and
//!   restart at zero; nothing in the task moves them.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rapier3d::prelude::*;

use crate::motion::{Motion, Tracking, Transition};
use crate::tabletop::{Drive, Gripper, GripperConfig};
use crate::{BodyKind, Env, EnvError, EnvSpec, MetricElement, Observation, Scene, SceneBody, SceneMarker, SceneShape, Step};

/// Observation length: 8 robot values and 22 object values.
pub const OBS_DIM: usize = 30;

/// Where each value sits in the observation (and in a goal).
pub mod layout {
    /// Grip point xyz (`0..3`).
    pub const GRIP: usize = 0;
    /// Grip point velocity xyz (`3..6`).
    pub const GRIP_VELOCITY: usize = 3;
    /// Finger opening (m).
    pub const OPENING: usize = 6;
    /// Rate of the finger opening (m/s).
    pub const OPENING_RATE: usize = 7;
    /// The four knobs' angles; each angle is followed by its rate.
    pub const KNOBS: [usize; 4] = [8, 10, 12, 14];
    /// D4RL's bottom burner: the second knob.
    pub const BOTTOM_BURNER: usize = 10;
    /// D4RL's top burner: the fourth knob.
    pub const TOP_BURNER: usize = 14;
    /// Light switch angle (then its rate).
    pub const LIGHT_SWITCH: usize = 16;
    /// Slide cabinet door position (m).
    pub const SLIDE_CABINET: usize = 18;
    /// Hinge cabinet: left door angle, then the right door's.
    pub const HINGE_CABINET: usize = 19;
    /// Microwave door angle (then its rate).
    pub const MICROWAVE: usize = 21;
    /// Kettle position (`23..26`), then its quaternion `(w, x, y, z)` (`26..30`).
    pub const KETTLE: usize = 23;
}

/// How an articulated part moves relative to the counter.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum JointKind {
    /// A hinge about the vertical axis through the anchor (radians).
    Hinge,
    /// A slide along x (metres).
    Slide,
}

/// One articulated part: a body on a joint to a fixed anchor.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Articulation {
    /// A readable name (`"microwave"`).
    pub name: String,
    /// Hinge or slide.
    pub joint: JointKind,
    /// Where the joint is (world); the part's boxes are given in this frame at position 0.
    pub anchor: [f32; 3],
    /// Joint limits `[lo, hi]`; the closed position is 0.
    pub limits: [f32; 2],
    /// The part's boxes `(centre, half extents)` in the joint frame.
    pub boxes: Vec<([f32; 3], [f32; 3])>,
    /// Mass (kg).
    pub mass: f32,
    /// The most torque (N m) or force (N) the joint friction exerts.
    pub friction: f32,
    /// Index of its position in the observation.
    pub index: usize,
    /// Index of its rate in the observation, when observed.
    pub rate_index: Option<usize>,
}

impl Articulation {
    /// The pose of the part's frame at joint position `q`.
    pub fn pose(&self, q: f32) -> Pose {
        let at = Vector::from_array(self.anchor);
        match self.joint {
            JointKind::Hinge => Pose::from_parts(at, Rotation::from_rotation_z(q)),
            JointKind::Slide => Pose::from_translation(at + Vector::new(q, 0.0, 0.0)),
        }
    }

    /// The joint's limit on its open side (closed is 0): the one that is not 0.
    pub fn open_limit(&self) -> f32 {
        if self.limits[0] < 0.0 { self.limits[0] } else { self.limits[1] }
    }

    /// A point given in the part's frame, in world coordinates at joint position `q`.
    pub fn point(&self, q: f32, local: [f32; 3]) -> [f32; 3] {
        (self.pose(q) * Vector::from_array(local)).to_array()
    }
}

/// A part of the goal that success is judged on.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TaskElement {
    /// D4RL's name (`"microwave"`).
    pub name: String,
    /// The observation indices of the element.
    pub indices: Vec<usize>,
    /// The goal values of those indices.
    pub goal: Vec<f32>,
}

/// What the kitchen's goals and high-level subgoals are.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SubgoalSpace {
    /// The task elements' values alone (`kitchen`; the authors' code: 3 active dimensions of
    /// their 30, each snapped to its start or goal value).
    #[default]
    Elements,
    /// A whole 30-D state, with the grip point in the subgoal metric (`kitchen-easy`, ours).
    Full,
}

/// Everything that defines the kitchen. [`KitchenConfig::default`] gives the task.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct KitchenConfig {
    /// Whether this is `kitchen-easy` (its name in specs and demo files).
    pub easy: bool,
    /// How an action moves the grip point: tracking with lag (`kitchen`, the authors' arm) or
    /// exactly (`kitchen-easy`).
    pub motion: Motion,
    /// What a goal and a subgoal are (`kitchen`: the elements; `kitchen-easy`: whole states).
    pub subgoal_space: SubgoalSpace,
    /// The gripper (the table-top tasks' own).
    pub gripper: GripperConfig,
    /// Every articulated part: four knobs, the light switch, the slide cabinet, the hinge
    /// cabinet's two doors, the microwave door.
    pub parts: Vec<Articulation>,
    /// Fixed boxes `(centre, half extents)`: the microwave's body, the back wall.
    pub fixtures: Vec<([f32; 3], [f32; 3])>,
    /// Burner plates: `(centre xy, radius)`, 5 mm high on the counter.
    pub burners: Vec<([f32; 2], f32)>,
    /// The kettle's boxes `(centre, half extents)` in its frame (origin at its bottom centre).
    pub kettle_boxes: Vec<([f32; 3], [f32; 3])>,
    /// Where the kettle stands (on the bottom burner's plate).
    pub kettle_home: [f32; 3],
    /// Kettle mass (kg).
    pub kettle_mass: f32,
    /// Friction coefficient of the counter, fixtures, parts and kettle.
    pub friction: f32,
    /// What success is judged on, with D4RL's goal values.
    pub task_elements: Vec<TaskElement>,
    /// Success threshold per task element (0.3, D4RL's `BONUS_THRESH`).
    pub distance_threshold: f32,
    /// A subgoal (a whole state the primitive is to reach) is reached when the task elements
    /// are within `distance_threshold` of it **and** the grip point is within this (m).
    pub subgoal_grip_tolerance: f32,
    /// The gripper starts uniformly inside this box `[min, max]`.
    pub start_range: [[f32; 3]; 2],
    /// Each joint starts up to this far from closed (rad or m), D4RL's start noise.
    pub joint_noise: f32,
    /// The grip point stays inside this box (its z minimum raised to the gripper's lowest).
    pub workspace: [[f32; 3]; 2],
    /// Metres moved per unit of action per step (0.05).
    pub action_scale: f32,
    /// Physics substeps per action.
    pub substeps: usize,
    /// Duration of one substep (s).
    pub substep_dt: f32,
    /// Low-level steps per subgoal `c` (17) and high-level steps `H` (17).
    pub low_level_horizon: usize,
    /// See `low_level_horizon`.
    pub high_level_horizon: usize,
    /// Episode length (280, D4RL's; less than `H * c = 289`).
    pub max_episode_steps: usize,
}

/// The lever of a knob or of the light switch: hub and arm, pointing at the robot (-y).
fn lever(length: f32) -> Vec<([f32; 3], [f32; 3])> {
    vec![([0.0, 0.0, 0.016], [0.012, 0.012, 0.014]), ([0.0, -0.5 * length - 0.005, 0.015], [0.005, 0.5 * length - 0.005, 0.012])]
}

/// A door panel of half width `w` and half height `h` beside its hinge (`side` +1: the panel
/// extends along +x), with a vertical handle bar near the free edge.
fn door(side: f32, w: f32, h: f32, z0: f32) -> Vec<([f32; 3], [f32; 3])> {
    let bar_x = side * (2.0 * w - 0.03);
    vec![([side * w, -0.01, z0 + h], [w, 0.01, h]), ([bar_x, -0.055, z0 + h], [0.008, 0.008, 0.6 * h]), ([bar_x, -0.0335, z0 + 0.4 * h + 0.005], [0.006, 0.0135, 0.005])]
}

impl Default for KitchenConfig {
    fn default() -> Self {
        let hinge = |name: &str, anchor: [f32; 3], limits: [f32; 2], boxes, mass, friction, index, rate| Articulation {
            name: name.into(),
            joint: JointKind::Hinge,
            anchor,
            limits,
            boxes,
            mass,
            friction,
            index,
            rate_index: rate,
        };
        let mut parts: Vec<Articulation> = layout::KNOBS
            .iter()
            .enumerate()
            .map(|(k, &i)| hinge(&format!("knob/{k}"), [0.1 * k as f32, 0.05, 0.0], [-1.57, 0.0], lever(0.055), 0.05, 0.02, i, Some(i + 1)))
            .collect();
        let li = layout::LIGHT_SWITCH;
        parts.push(hinge("light switch", [0.45, 0.05, 0.0], [-1.2, 0.0], lever(0.07), 0.05, 0.02, li, Some(li + 1)));
        parts.push(Articulation {
            name: "slide cabinet".into(),
            joint: JointKind::Slide,
            anchor: [0.25, 0.38, 0.32],
            limits: [0.0, 0.3],
            boxes: vec![([0.0, 0.0, 0.0], [0.12, 0.01, 0.08]), ([-0.09, -0.045, 0.0], [0.008, 0.008, 0.05]), ([-0.09, -0.0235, -0.04], [0.006, 0.0135, 0.005])],
            mass: 0.5,
            friction: 0.5,
            index: layout::SLIDE_CABINET,
            rate_index: None,
        });
        let hc = layout::HINGE_CABINET;
        parts.push(hinge("hinge cabinet/left", [-0.2, 0.38, 0.24], [-1.6, 0.0], door(1.0, 0.05, 0.08, 0.0), 0.3, 0.3, hc, None));
        parts.push(hinge("hinge cabinet/right", [0.0, 0.38, 0.24], [0.0, 1.6], door(-1.0, 0.05, 0.08, 0.0), 0.3, 0.3, hc + 1, None));
        let mw = layout::MICROWAVE;
        parts.push(hinge("microwave", [-0.55, 0.1, 0.0], [-1.6, 0.0], door(1.0, 0.15, 0.125, 0.005), 0.5, 0.3, mw, Some(mw + 1)));
        Self {
            easy: false,
            motion: Motion::Tracking(Tracking::default()),
            subgoal_space: SubgoalSpace::Elements,
            gripper: GripperConfig::default(),
            parts,
            fixtures: vec![([-0.4, 0.265, 0.13], [0.15, 0.135, 0.13]), ([0.0, 0.44, 0.3], [0.7, 0.02, 0.3])],
            burners: (0..4).map(|k| ([0.1 * k as f32, 0.22], 0.045)).collect(),
            kettle_boxes: vec![
                ([0.0, 0.0, 0.04], [0.04, 0.04, 0.04]),
                ([0.024, 0.0, 0.0875], [0.006, 0.006, 0.0075]),
                ([-0.024, 0.0, 0.0875], [0.006, 0.006, 0.0075]),
                ([0.0, 0.0, 0.101], [0.03, 0.006, 0.006]),
            ],
            kettle_home: [0.1, 0.22, 0.005],
            kettle_mass: 0.5,
            friction: 0.8,
            task_elements: vec![
                TaskElement { name: "microwave".into(), indices: vec![mw], goal: vec![-0.75] },
                TaskElement { name: "bottom burner".into(), indices: vec![layout::BOTTOM_BURNER], goal: vec![-0.88] },
            ],
            distance_threshold: 0.3,
            subgoal_grip_tolerance: 0.05,
            start_range: [[-0.3, -0.25, 0.1], [0.3, -0.1, 0.3]],
            joint_noise: 0.05,
            workspace: [[-0.6, -0.3, 0.0], [0.6, 0.3, 0.45]],
            action_scale: 0.05,
            substeps: 10,
            substep_dt: 0.004,
            low_level_horizon: 17,
            high_level_horizon: 17,
            max_episode_steps: 280,
        }
    }
}

impl KitchenConfig {
    /// `kitchen-easy`: exact motion and whole-state subgoals, the kitchen as it was first built.
    pub fn easy() -> Self {
        Self { easy: true, motion: Motion::Exact, subgoal_space: SubgoalSpace::Full, ..Self::default() }
    }

    /// The task name of this configuration (`kitchen` or `kitchen-easy`).
    pub fn name(&self) -> &'static str {
        if self.easy { "kitchen-easy" } else { "kitchen" }
    }

    /// Length of a goal: the task elements' values, or the whole state.
    pub fn goal_dim(&self) -> usize {
        match self.subgoal_space {
            SubgoalSpace::Elements => self.task_elements.iter().map(|e| e.indices.len()).sum(),
            SubgoalSpace::Full => OBS_DIM,
        }
    }

    /// Where the values of task element `k` sit in a goal vector.
    pub fn element_range(&self, k: usize) -> std::ops::Range<usize> {
        match self.subgoal_space {
            SubgoalSpace::Elements => {
                let start: usize = self.task_elements[..k].iter().map(|e| e.indices.len()).sum();
                start..start + self.task_elements[k].indices.len()
            }
            // Full goals are states; our elements are single values.
            SubgoalSpace::Full => self.task_elements[k].indices[0]..self.task_elements[k].indices[0] + 1,
        }
    }

    /// The goal-space value of task element `k`'s first index in `goal`.
    pub fn element_value(&self, goal: &[f32], k: usize) -> f32 {
        goal[self.element_range(k).start]
    }

    /// The achieved goal of a state: its task elements' values, or the state itself.
    pub fn achieved_goal(&self, state: &[f32]) -> Vec<f32> {
        match self.subgoal_space {
            SubgoalSpace::Elements => self.task_elements.iter().flat_map(|e| e.indices.iter().map(|&i| state[i])).collect(),
            SubgoalSpace::Full => state.to_vec(),
        }
    }

    /// Where a goal's task elements are in the scene: each element's part at the goal's value,
    /// at its handle bar or lever tip (`(name, xyz)`); what the workbench and the recordings
    /// draw for a kitchen goal or subgoal.
    pub fn element_points(&self, goal: &[f32]) -> Vec<(String, [f32; 3])> {
        let mut points = Vec::new();
        for (k, element) in self.task_elements.iter().enumerate() {
            let Some(part) = self.part(element.indices[0]) else { continue };
            let Some(&q) = goal.get(self.element_range(k).start) else { continue };
            // The second box is the lever arm or the handle bar.
            let local = part.boxes.get(1).map_or([0.0; 3], |(at, half)| if part.boxes.len() == 2 { [at[0], at[1] - half[1], at[2]] } else { *at });
            points.push((element.name.clone(), part.point(q.clamp(part.limits[0], part.limits[1]), local)));
        }
        points
    }

    /// Duration of one action (s).
    pub fn step_duration(&self) -> f32 {
        self.substeps as f32 * self.substep_dt
    }

    /// The part whose position is observation value `index`.
    pub fn part(&self, index: usize) -> Option<&Articulation> {
        self.parts.iter().find(|p| p.index == index)
    }

    fn workspace_min(&self) -> Vector {
        let [x, y, z] = self.workspace[0];
        Vector::new(x, y, z.max(self.gripper.min_height()))
    }

    fn workspace_max(&self) -> Vector {
        Vector::from_array(self.workspace[1])
    }
}

/// The kitchen task. See the module docs.
pub struct KitchenEnv {
    config: KitchenConfig,
    spec: EnvSpec,
    world: PhysicsWorld,
    gripper: Gripper,
    gripper_velocity: Vector,
    /// The parts' bodies and joints, in `config.parts` order.
    parts: Vec<(RigidBodyHandle, MultibodyJointHandle)>,
    kettle: RigidBodyHandle,
    goal: Vec<f32>,
    drive: Drive,
    /// One substep of the tracking spring, if the motion tracks.
    transition: Option<Transition>,
    steps: usize,
}

impl std::fmt::Debug for KitchenEnv {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("KitchenEnv").field("steps", &self.steps).finish_non_exhaustive()
    }
}

impl Default for KitchenEnv {
    fn default() -> Self {
        Self::new()
    }
}

impl KitchenEnv {
    /// The kitchen with its default configuration, on instance 0.
    pub fn new() -> Self {
        Self::with_config(KitchenConfig::default())
    }

    /// The kitchen with a custom configuration, on instance 0.
    pub fn with_config(config: KitchenConfig) -> Self {
        let (lo, hi) = (config.workspace_min().to_array(), config.workspace_max().to_array());
        let vmax = config.action_scale / config.step_duration();
        let mut obs_low = vec![-vmax; OBS_DIM];
        let mut obs_high = vec![vmax; OBS_DIM];
        obs_low[..3].copy_from_slice(&lo);
        obs_high[..3].copy_from_slice(&hi);
        obs_low[layout::OPENING] = 0.0;
        obs_high[layout::OPENING] = config.gripper.max_opening;
        for part in &config.parts {
            obs_low[part.index] = part.limits[0];
            obs_high[part.index] = part.limits[1];
            if let Some(r) = part.rate_index {
                (obs_low[r], obs_high[r]) = (-5.0, 5.0);
            }
        }
        obs_low[layout::KETTLE..layout::KETTLE + 3].copy_from_slice(&config.workspace[0]);
        obs_high[layout::KETTLE..layout::KETTLE + 3].copy_from_slice(&config.workspace[1]);
        for i in layout::KETTLE + 3..OBS_DIM {
            (obs_low[i], obs_high[i]) = (-1.0, 1.0);
        }
        let task: Vec<MetricElement> = (0..config.task_elements.len()).map(|k| MetricElement { indices: config.element_range(k).collect(), scale: 1.0 }).collect();
        let (goal_low, goal_high, subgoal, snap) = match config.subgoal_space {
            SubgoalSpace::Elements => {
                let snap: Vec<[f32; 2]> = config.task_elements.iter().flat_map(|e| e.goal.iter().map(|&g| [0.0, g])).collect();
                (config.achieved_goal(&obs_low), config.achieved_goal(&obs_high), task.clone(), Some(snap))
            }
            SubgoalSpace::Full => {
                let grip = MetricElement { indices: (layout::GRIP..layout::GRIP + 3).collect(), scale: config.distance_threshold / config.subgoal_grip_tolerance };
                (obs_low.clone(), obs_high.clone(), std::iter::once(grip).chain(task.iter().cloned()).collect(), None)
            }
        };
        let transition = config.motion.transition(config.substep_dt);
        let spec = EnvSpec {
            name: config.name(),
            obs_dim: OBS_DIM,
            goal_dim: config.goal_dim(),
            action_dim: 4,
            action_low: vec![-1.0; 4],
            action_high: vec![1.0; 4],
            goal_low,
            goal_high,
            obs_low,
            obs_high,
            distance_threshold: config.distance_threshold,
            goal_metric: crate::GoalMetric::Elements(task),
            subgoal_metric: crate::GoalMetric::Elements(subgoal),
            max_episode_steps: config.max_episode_steps,
            low_level_horizon: config.low_level_horizon,
            high_level_horizon: config.high_level_horizon,
            grid_dims: 0..0,
            subgoal_snap: snap,
        };
        let scenery = config.fixtures.iter().map(|&(at, [x, y, z])| ColliderBuilder::cuboid(x, y, z).translation(Vector::from_array(at))).collect();
        let drive = Drive::new(scenery, config.workspace_min(), config.workspace_max());
        let mut env = Self {
            spec,
            world: PhysicsWorld::new(),
            gripper: Gripper { palm: RigidBodyHandle::invalid(), fingers: [RigidBodyHandle::invalid(); 2], joints: [ImpulseJointHandle::invalid(); 2], commanded: 0.0 },
            gripper_velocity: Vector::ZERO,
            parts: Vec::new(),
            kettle: RigidBodyHandle::invalid(),
            goal: vec![0.0; config.goal_dim()],
            drive,
            transition,
            steps: 0,
            config,
        };
        env.reset(0);
        env
    }

    /// The configuration.
    pub fn config(&self) -> &KitchenConfig {
        &self.config
    }

    /// The start state of instance `seed` (its goal is this with the task elements set).
    pub fn instance(&self, seed: u64) -> Vec<f32> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(0x006b_6974_6368_656e); // "kitchen"
        let c = &self.config;
        let mut s = vec![0.0; OBS_DIM];
        for i in 0..3 {
            s[layout::GRIP + i] = rng.random_range(c.start_range[0][i]..c.start_range[1][i]);
        }
        s[layout::OPENING] = c.gripper.max_opening;
        for part in &c.parts {
            // Toward the open side: the limit that is not 0.
            let open = if part.limits[0] < 0.0 { -1.0 } else { 1.0 };
            s[part.index] = open * rng.random_range(0.0..c.joint_noise);
        }
        s[layout::KETTLE..layout::KETTLE + 3].copy_from_slice(&c.kettle_home);
        s[layout::KETTLE + 3] = 1.0;
        s
    }

    /// The goal of a start state: every task element at its goal values (on `kitchen-easy`,
    /// the start state with its task elements set so).
    pub fn goal_of(&self, start: &[f32]) -> Vec<f32> {
        let mut g = start.to_vec();
        for element in &self.config.task_elements {
            for (&i, &v) in element.indices.iter().zip(&element.goal) {
                g[i] = v;
            }
        }
        self.config.achieved_goal(&g)
    }

    fn build(&mut self, s: &[f32]) {
        let c = &self.config;
        let mut world = crate::tabletop::centimetre_world(c.substep_dt, 120.0);
        let fixed = world.insert_body(RigidBodyBuilder::fixed());
        world.insert_collider(ColliderBuilder::cuboid(0.7, 0.45, 0.1).translation(Vector::new(0.0, 0.0, -0.1)).friction(c.friction), Some(fixed));
        for &(at, [x, y, z]) in &c.fixtures {
            world.insert_collider(ColliderBuilder::cuboid(x, y, z).translation(Vector::from_array(at)).friction(c.friction), Some(fixed));
        }
        for &([x, y], r) in &c.burners {
            let plate = ColliderBuilder::cylinder(0.0025, r).rotation(Vector::new(std::f32::consts::FRAC_PI_2, 0.0, 0.0));
            world.insert_collider(plate.translation(Vector::new(x, y, 0.0025)).friction(c.friction), Some(fixed));
        }
        let mut parts = Vec::with_capacity(c.parts.len());
        for part in &c.parts {
            let q = s[part.index].clamp(part.limits[0], part.limits[1]);
            let base = world.insert_body(RigidBodyBuilder::fixed().translation(Vector::from_array(part.anchor)));
            let body = world.insert_body(RigidBodyBuilder::dynamic().pose(part.pose(q)).angular_damping(0.5).linear_damping(0.5));
            let volume: f32 = part.boxes.iter().map(|(_, h)| 8.0 * h[0] * h[1] * h[2]).sum();
            for &(at, [x, y, z]) in &part.boxes {
                world.insert_collider(ColliderBuilder::cuboid(x, y, z).translation(Vector::from_array(at)).density(part.mass / volume).friction(c.friction), Some(body));
            }
            let joint: GenericJoint = match part.joint {
                JointKind::Hinge => RevoluteJointBuilder::new(Vector::Z)
                    .limits(part.limits)
                    .motor_model(MotorModel::ForceBased)
                    .motor_velocity(0.0, 20.0 * part.friction)
                    .motor_max_force(part.friction)
                    .into(),
                JointKind::Slide => PrismaticJointBuilder::new(Vector::X)
                    .limits(part.limits)
                    .motor_model(MotorModel::ForceBased)
                    .motor_velocity(0.0, 20.0 * part.friction)
                    .motor_max_force(part.friction)
                    .into(),
            };
            let handle = world.insert_multibody_joint(base, body, joint).expect("a fixed base and a new body make a valid multibody");
            let rate = part.rate_index.map_or(0.0, |r| s[r]);
            if let Some((multibody, link)) = world.multibody_joints.get_mut(handle) {
                let dof = multibody.link(link).map_or(0, rapier3d::dynamics::MultibodyLink::assembly_id);
                let mut coords = vec![0.0; multibody.ndofs()];
                coords[dof] = q;
                multibody.apply_displacements(&coords);
                multibody.generalized_velocity_mut()[dof] = rate;
                multibody.forward_kinematics(&world.bodies, true);
                multibody.update_rigid_bodies(&mut world.bodies, false);
            }
            parts.push((body, handle));
        }
        let k = layout::KETTLE;
        let quat = Rotation::from_xyzw(s[k + 4], s[k + 5], s[k + 6], s[k + 3]).normalize();
        let kettle = world.insert_body(RigidBodyBuilder::dynamic().pose(Pose::from_parts(Vector::new(s[k], s[k + 1], s[k + 2]), quat)));
        let volume: f32 = c.kettle_boxes.iter().map(|(_, h)| 8.0 * h[0] * h[1] * h[2]).sum();
        for &(at, [x, y, z]) in &c.kettle_boxes {
            world.insert_collider(ColliderBuilder::cuboid(x, y, z).translation(Vector::from_array(at)).density(c.kettle_mass / volume).friction(c.friction), Some(kettle));
        }
        let g = layout::GRIP;
        let v = layout::GRIP_VELOCITY;
        let velocity = Vector::new(s[v], s[v + 1], s[v + 2]);
        let opening = s[layout::OPENING].clamp(0.0, c.gripper.max_opening);
        self.gripper = Gripper::insert(&mut world, &c.gripper, Vector::new(s[g], s[g + 1], s[g + 2]), opening, s[layout::OPENING_RATE], velocity);
        self.gripper_velocity = velocity;
        self.world = world;
        self.parts = parts;
        self.kettle = kettle;
        self.steps = 0;
    }

    /// Joint position and rate of part `i` (of `config.parts`).
    pub fn joint(&self, i: usize) -> (f32, f32) {
        let part = &self.config.parts[i];
        let body = &self.world.bodies[self.parts[i].0];
        match part.joint {
            JointKind::Hinge => {
                let q = body.rotation();
                (2.0 * q.z.atan2(q.w), body.angvel().z)
            }
            JointKind::Slide => (body.translation().x - part.anchor[0], body.linvel().x),
        }
    }

    fn state(&self) -> Vec<f32> {
        let mut s = vec![0.0; OBS_DIM];
        s[layout::GRIP..layout::GRIP + 3].copy_from_slice(&self.gripper.position(&self.world).to_array());
        s[layout::GRIP_VELOCITY..layout::GRIP_VELOCITY + 3].copy_from_slice(&self.gripper_velocity.to_array());
        let (opening, rate) = self.gripper.opening(&self.world, &self.config.gripper);
        (s[layout::OPENING], s[layout::OPENING_RATE]) = (opening, rate);
        for (i, part) in self.config.parts.iter().enumerate() {
            let (q, rate) = self.joint(i);
            s[part.index] = q;
            if let Some(r) = part.rate_index {
                s[r] = rate;
            }
        }
        let kettle = &self.world.bodies[self.kettle];
        let k = layout::KETTLE;
        s[k..k + 3].copy_from_slice(&kettle.translation().to_array());
        let q = kettle.rotation();
        s[k + 3..k + 7].copy_from_slice(&[q.w, q.x, q.y, q.z]);
        s
    }

    /// Where the goal's task elements are, for markers: each element's part at its goal
    /// position, at the handle bar or lever tip.
    fn goal_markers(&self) -> Vec<SceneMarker> {
        self.config.element_points(&self.goal).into_iter().map(|(name, position)| SceneMarker { name: format!("goal/{name}"), position }).collect()
    }
}

impl Env for KitchenEnv {
    fn spec(&self) -> &EnvSpec {
        &self.spec
    }

    fn reset(&mut self, seed: u64) -> Observation {
        let start = self.instance(seed);
        self.goal = self.goal_of(&start);
        self.build(&start);
        self.observe()
    }

    fn step(&mut self, action: &[f32]) -> Result<Step, EnvError> {
        EnvError::check_vector("action", action, self.spec.action_dim)?;
        let a: Vec<f32> = action.iter().map(|v| v.clamp(-1.0, 1.0)).collect();
        let c = &self.config;
        self.gripper.command_opening(&mut self.world, &c.gripper, 0.5 * (a[3] + 1.0) * c.gripper.max_opening);
        let d = Vector::new(a[0], a[1], a[2]) * c.action_scale;
        self.gripper_velocity = self.drive.act(&mut self.world, &self.gripper, &c.gripper, self.transition.as_ref(), self.gripper_velocity, d, c.substeps, c.substep_dt);
        self.steps += 1;
        Ok(Step::scored(self, self.observe(), self.steps))
    }

    fn reset_to_state(&mut self, observation: &[f32], desired_goal: &[f32]) -> Result<Observation, EnvError> {
        EnvError::check_vector("observation", observation, OBS_DIM)?;
        EnvError::check_vector("desired goal", desired_goal, self.spec.goal_dim)?;
        let c = &self.config;
        let (lo, hi) = (c.workspace_min().to_array(), c.workspace_max().to_array());
        let tolerance = 1e-3;
        for i in 0..3 {
            let g = observation[layout::GRIP + i];
            if g < lo[i] - tolerance || g > hi[i] + tolerance {
                return Err(EnvError::InfeasibleState(format!("gripper {:?} is outside the workspace {lo:?}..{hi:?}", &observation[..3])));
            }
        }
        let opening = observation[layout::OPENING];
        if !(-tolerance..=c.gripper.max_opening + tolerance).contains(&opening) {
            return Err(EnvError::InfeasibleState(format!("finger opening {opening:.3} is outside 0..{}", c.gripper.max_opening)));
        }
        for part in &c.parts {
            let q = observation[part.index];
            if q < part.limits[0] - 0.02 || q > part.limits[1] + 0.02 {
                return Err(EnvError::InfeasibleState(format!("{} at {q:.3} is outside its limits {:?}", part.name, part.limits)));
            }
        }
        let g = layout::GRIP;
        let grip = Vector::new(observation[g], observation[g + 1], observation[g + 2]);
        if self.drive.gripper_overlaps_scenery(&c.gripper, grip, opening.clamp(0.0, c.gripper.max_opening)) {
            return Err(EnvError::InfeasibleState(format!("gripper at {:?} is inside the microwave or the back wall", &observation[g..g + 3])));
        }
        let k = layout::KETTLE;
        let norm = observation[k + 3..k + 7].iter().map(|v| v * v).sum::<f32>().sqrt();
        if (norm - 1.0).abs() > 0.05 {
            return Err(EnvError::InfeasibleState(format!("kettle quaternion has norm {norm:.3}, not 1")));
        }
        let kettle = &observation[k..k + 3];
        if kettle[2] < -0.01 || kettle[0].abs() > 0.7 || kettle[1].abs() > 0.45 {
            return Err(EnvError::InfeasibleState(format!("kettle at {kettle:?} is off the counter")));
        }
        self.goal = desired_goal.to_vec();
        self.build(observation);
        if self.drive.overlaps_scenery(&self.world, self.kettle) {
            return Err(EnvError::InfeasibleState(format!("kettle at {kettle:?} overlaps the microwave or the wall")));
        }
        Ok(self.observe())
    }

    fn observe(&self) -> Observation {
        let s = self.state();
        Observation { achieved_goal: self.config.achieved_goal(&s), observation: s, desired_goal: self.goal.clone() }
    }

    fn scene(&self) -> Scene {
        let identity = [0.0, 0.0, 0.0, 1.0];
        let c = &self.config;
        let mut bodies = vec![SceneBody {
            name: "counter".into(),
            kind: BodyKind::Table,
            shape: SceneShape::Cuboid { half_extents: [0.7, 0.45, 0.1] },
            translation: [0.0, 0.0, -0.1],
            rotation: identity,
        }];
        for (i, &(at, half)) in c.fixtures.iter().enumerate() {
            // The microwave's body is an obstacle; the back wall is drawn like the counter, so
            // the front view is not one wall colour.
            let (name, kind) = if i == 0 { ("microwave/body".to_owned(), BodyKind::Wall) } else { (format!("fixture/{i}"), BodyKind::Table) };
            bodies.push(SceneBody { name, kind, shape: SceneShape::Cuboid { half_extents: half }, translation: at, rotation: identity });
        }
        for (i, &([x, y], radius)) in c.burners.iter().enumerate() {
            bodies.push(SceneBody {
                name: format!("burner/{i}"),
                kind: BodyKind::Wall,
                shape: SceneShape::Cylinder { half_height: 0.0025, radius },
                translation: [x, y, 0.0025],
                rotation: identity,
            });
        }
        let mut boxes_of = |name: &str, kind: BodyKind, body: RigidBodyHandle, boxes: &[([f32; 3], [f32; 3])]| {
            let body = &self.world.bodies[body];
            let (at, rot) = (body.translation(), *body.rotation());
            for (j, &(centre, half)) in boxes.iter().enumerate() {
                bodies.push(SceneBody {
                    name: format!("{name}/{j}"),
                    kind,
                    shape: SceneShape::Cuboid { half_extents: half },
                    translation: (at + rot * Vector::from_array(centre)).to_array(),
                    rotation: rot.to_array(),
                });
            }
        };
        // Each part in its own colour (and legend entry); the kettle is the object moved.
        for (k, (part, &(body, _))) in c.parts.iter().zip(&self.parts).enumerate() {
            boxes_of(&part.name, BodyKind::Part(u8::try_from(k).unwrap_or(u8::MAX)), body, &part.boxes);
        }
        boxes_of("kettle", BodyKind::Object, self.kettle, &c.kettle_boxes);
        bodies.extend(self.gripper.scene_bodies(&self.world, &c.gripper));
        Scene { bodies, markers: self.goal_markers(), bounds: [[-0.6, -0.3, 0.0], [0.6, 0.45, 0.5]] }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn easy() -> KitchenEnv {
        KitchenEnv::with_config(KitchenConfig::easy())
    }

    #[test]
    fn dimensions_horizon_and_goal_follow_d4rl() {
        let mut env = easy();
        let obs = env.reset(3);
        assert_eq!(env.spec().name, "kitchen-easy");
        assert_eq!((obs.observation.len(), obs.desired_goal.len(), env.spec().action_dim), (30, 30, 4));
        assert_eq!(env.spec().max_episode_steps, 280);
        assert_eq!((env.spec().low_level_horizon, env.spec().high_level_horizon), (17, 17));
        assert_eq!(obs.desired_goal[layout::MICROWAVE], -0.75);
        assert_eq!(obs.desired_goal[layout::BOTTOM_BURNER], -0.88);
        assert!(!env.is_success(&obs.achieved_goal, &obs.desired_goal), "the start is not solved");
        assert_eq!(env.spec().subgoal_snap, None);
    }

    #[test]
    fn the_element_space_goal_is_the_microwave_and_the_bottom_burner_snapped_to_closed_or_goal() {
        let mut env = KitchenEnv::new();
        let obs = env.reset(3);
        assert_eq!(env.spec().name, "kitchen");
        assert_eq!((obs.observation.len(), obs.achieved_goal.len(), env.spec().goal_dim), (30, 2, 2));
        assert_eq!(obs.desired_goal, vec![-0.75, -0.88]);
        assert_eq!(obs.achieved_goal, vec![obs.observation[layout::MICROWAVE], obs.observation[layout::BOTTOM_BURNER]]);
        assert_eq!(env.spec().subgoal_snap, Some(vec![[0.0, -0.75], [0.0, -0.88]]));
        assert_eq!((env.spec().goal_low.clone(), env.spec().goal_high.clone()), (vec![-1.6, -1.57], vec![0.0, 0.0]));
        // Each element within 0.3, whatever the gripper does; the subgoal metric is the same.
        assert!(env.is_success(&[-0.5, -0.6], &obs.desired_goal));
        assert!(!env.is_success(&[-0.5, -0.5], &obs.desired_goal), "burner 0.38 off");
        assert!(env.subgoal_reached(&[-0.7, 0.1], &[-0.75, 0.0]));
        assert!(!env.subgoal_reached(&[-0.2, 0.0], &[-0.75, 0.0]));
        // Its markers sit on the microwave's handle and the knob's lever.
        let names: Vec<String> = env.config().element_points(&obs.desired_goal).into_iter().map(|(n, _)| n).collect();
        assert_eq!(names, ["microwave", "bottom burner"]);
        assert!(matches!(env.reset_to_state(&obs.observation, &[0.0; 30]), Err(EnvError::WrongDimension { got: 30, expected: 2, .. })));
    }

    #[test]
    fn under_tracking_motion_a_reset_mid_motion_reproduces_the_trajectory() {
        let mut env = KitchenEnv::new();
        env.reset(4);
        let actions: Vec<[f32; 4]> = (0..24).map(|t| [(t as f32 * 0.4).sin(), (t as f32 * 0.3).cos(), -0.3, 1.0]).collect();
        for a in &actions[..8] {
            env.step(a).expect("valid");
        }
        let mid = env.observe();
        let speed = mid.observation[layout::GRIP_VELOCITY..layout::GRIP_VELOCITY + 3].iter().map(|v| v * v).sum::<f32>().sqrt();
        assert!(speed > 0.1, "the gripper is moving: {speed} m/s");
        let rest: Vec<Vec<f32>> = actions[8..].iter().map(|a| env.step(a).expect("valid").obs.observation).collect();
        env.reset_to_state(&mid.observation, &mid.desired_goal).expect("feasible");
        // The grip point, its velocity (the spring's state) and every joint follow to 1e-4; the
        // fingers' opening to 1 mm (their joint solver's warm start is not observed, as on the
        // table-top tasks), and its rate is not compared.
        for (t, a) in actions[8..].iter().enumerate() {
            let again = env.step(a).expect("valid").obs.observation;
            for (i, (x, y)) in again.iter().zip(&rest[t]).enumerate().filter(|&(i, _)| i != layout::OPENING_RATE) {
                let tolerance = if i == layout::OPENING { 1e-3 } else { 1e-4 };
                assert!((x - y).abs() < tolerance, "step {t}, value {i}: {x} vs {y}");
            }
        }
        // A step at full action moves about 3 cm, not the 5 cm of exact motion.
        let mut env = KitchenEnv::new();
        env.reset(4);
        let moved: Vec<f32> = (0..4)
            .map(|_| {
                let before = env.observe().observation[0];
                env.step(&[1.0, 0.0, 0.0, 1.0]).expect("valid").obs.observation[0] - before
            })
            .collect();
        assert!(moved.iter().skip(1).all(|d| (0.025..0.04).contains(d)), "{moved:?}");
    }

    #[test]
    fn success_needs_both_elements_within_the_threshold_and_ignores_the_rest() {
        let env = easy();
        let goal = env.goal_of(&env.instance(0));
        let mut s = goal.clone();
        s[layout::GRIP] += 0.5;
        s[layout::KETTLE] += 0.2;
        s[layout::MICROWAVE] += 0.29;
        assert!(env.is_success(&s, &goal), "microwave within 0.3, the rest ignored");
        s[layout::BOTTOM_BURNER] += 0.31;
        assert!(!env.is_success(&s, &goal), "bottom burner off by 0.31");
        s[layout::BOTTOM_BURNER] = goal[layout::BOTTOM_BURNER];
        s[layout::MICROWAVE] = 0.0;
        assert!(!env.is_success(&s, &goal), "microwave closed");
    }

    #[test]
    fn a_subgoal_also_needs_the_grip_point_within_5_cm() {
        let env = easy();
        let goal = env.goal_of(&env.instance(0));
        let mut s = goal.clone();
        s[layout::MICROWAVE] += 0.2;
        assert!(env.subgoal_reached(&s, &goal));
        s[layout::GRIP] += 0.04;
        assert!(env.subgoal_reached(&s, &goal), "4 cm off");
        s[layout::GRIP] += 0.02;
        assert!(!env.subgoal_reached(&s, &goal), "6 cm off");
        assert!(env.is_success(&s, &goal), "the episode's goal ignores the gripper");
    }

    #[test]
    fn joints_start_where_reset_puts_them_and_stay_there_at_rest() {
        let mut env = KitchenEnv::new();
        let start = env.instance(5);
        let mut s = start.clone();
        s[layout::MICROWAVE] = -0.6;
        s[layout::BOTTOM_BURNER] = -0.4;
        s[layout::SLIDE_CABINET] = 0.1;
        s[layout::HINGE_CABINET + 1] = 0.8;
        let goal = env.goal_of(&start);
        let obs = env.reset_to_state(&s, &goal).expect("feasible");
        for i in [layout::MICROWAVE, layout::BOTTOM_BURNER, layout::SLIDE_CABINET, layout::HINGE_CABINET + 1] {
            assert!((obs.observation[i] - s[i]).abs() < 1e-5, "value {i}: {} vs {}", obs.observation[i], s[i]);
        }
        for _ in 0..20 {
            env.step(&[0.0, 0.0, 0.0, 1.0]).expect("valid");
        }
        let after = env.observe().observation;
        for i in [layout::MICROWAVE, layout::BOTTOM_BURNER, layout::SLIDE_CABINET, layout::HINGE_CABINET + 1, layout::KETTLE + 2] {
            assert!((after[i] - s[i]).abs() < 2e-3, "value {i} drifted from {} to {}", s[i], after[i]);
        }
    }

    #[test]
    fn reset_to_state_round_trips_and_rejects_bad_states() {
        let mut env = KitchenEnv::new();
        let obs = env.reset(2);
        for _ in 0..5 {
            env.step(&[0.3, 0.5, -0.2, 0.0]).expect("valid");
        }
        let mid = env.observe();
        let again = env.reset_to_state(&mid.observation, &mid.desired_goal).expect("feasible");
        let err = again.observation.iter().zip(&mid.observation).map(|(a, b)| (a - b).abs()).fold(0.0, f32::max);
        assert!(err < 1e-5, "round trip error {err}");
        let mut bad = obs.observation.clone();
        bad[layout::MICROWAVE] = 0.5;
        assert!(matches!(env.reset_to_state(&bad, &obs.desired_goal), Err(EnvError::InfeasibleState(m)) if m.contains("microwave")));
        let mut bad = obs.observation.clone();
        bad[layout::GRIP..layout::GRIP + 3].copy_from_slice(&[-0.4, 0.25, 0.13]);
        assert!(matches!(env.reset_to_state(&bad, &obs.desired_goal), Err(EnvError::InfeasibleState(m)) if m.contains("inside the microwave")));
        let mut bad = obs.observation.clone();
        bad[layout::KETTLE + 3] = 3.0;
        assert!(matches!(env.reset_to_state(&bad, &obs.desired_goal), Err(EnvError::InfeasibleState(m)) if m.contains("quaternion")));
        bad = obs.observation.clone();
        bad[4] = f32::NAN;
        assert!(matches!(env.reset_to_state(&bad, &obs.desired_goal), Err(EnvError::NotFinite { index: 4, .. })));
        assert!(matches!(env.reset_to_state(&bad[..29], &obs.desired_goal), Err(EnvError::WrongDimension { got: 29, .. })));
    }

    #[test]
    fn random_actions_keep_the_physics_finite_and_every_part_in_its_limits() {
        let mut env = KitchenEnv::new();
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        for episode in 0..4 {
            env.reset(episode);
            for _ in 0..250 {
                let a: Vec<f32> = (0..4).map(|_| rng.random_range(-1.0..1.0)).collect();
                let s = env.step(&a).expect("valid").obs.observation;
                assert!(s.iter().all(|v: &f32| v.is_finite()), "{s:?}");
                for part in &env.config().parts {
                    let q = s[part.index];
                    assert!(q >= part.limits[0] - 0.03 && q <= part.limits[1] + 0.03, "{} at {q}", part.name);
                }
                let kettle = &s[layout::KETTLE..layout::KETTLE + 3];
                assert!(kettle[2] > -0.01 && kettle[0].abs() < 0.7 && kettle[1].abs() < 0.45, "kettle at {kettle:?}");
            }
        }
    }

    #[test]
    fn same_seed_same_actions_same_trajectory() {
        let run = || {
            let mut env = KitchenEnv::new();
            env.reset(9);
            (0..30).map(|t| env.step(&[(t as f32 * 0.3).sin(), 0.8, -0.5, -1.0]).expect("valid").obs.observation).collect::<Vec<_>>()
        };
        assert_eq!(run(), run());
    }
}
