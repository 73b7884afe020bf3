//! The table-top manipulation tasks: pick and place, bin and hollow (appendix "Pick and place,
//! bin and hollow environments").
//!
//! A table (top at `z = 0`, centred on the origin), a two-finger [`gripper`] driven at the end
//! effector, and one object on rapier3d. Grasping is by contact and friction only: the finger
//! motors press with a capped force ([`GripperConfig::finger_force`]) and friction carries the
//! object; there is no grasp aid.
//!
//! - **Action** (4-D, each in `[-1, 1]`): xyz offset of the grip point scaled by 0.05 m per step,
//!   realized as [`TabletopConfig::motion`] says (the faithful tasks: a target that the grip
//!   point tracks with lag, [`crate::motion`]; the `-easy` variants: exactly), and the finger
//!   command: the motors drive the opening to `(a[3] + 1) / 2 * max_opening`
//!   (`-1` closes fully, `1` opens fully). The gripper stops at fixed scenery (bin walls, the
//!   pole) as the maze's does at walls, and never goes below [`GripperConfig::min_height`].
//! - **Observation** (20-D, the appendix's `[dx, o, q, e]` with sizes 3, 3, 3, 11):
//!   `0..3` grip point, `3..6` object position, `6..9` object minus grip point, and `e` =
//!   `9..12` gripper linear velocity (at the step's end under tracking motion; the step's mean
//!   under exact motion), `12..15` object linear velocity, `15..18` object angular
//!   velocity (m/s, rad/s), `18` finger opening (m), `19` its rate (m/s).
//! - **Goal** (3-D): where the object's centre should be. Success within
//!   [`TabletopConfig::distance_threshold`] (L2).
//! - **Instances**: `reset(seed)` draws the object's start (and, for pick and place, the goal)
//!   from a generator seeded by `seed`; the object starts at rest on the table, axis-aligned, the
//!   gripper open at its home position.
//! - **Reset to state**: the world is rebuilt from the 20 values: gripper at `dx` with the given
//!   opening and velocities, object at `o` with its velocities. The observation holds no object
//!   orientation, so the object is placed upright and axis-aligned (the scripted experts keep it
//!   so: they grasp it square and carry it level). A held block (opening equal to the block's
//!   width, block between the fingers) is held again on the next step when the action keeps the
//!   fingers closed, as it was in the demo.

pub mod gripper;

use std::f32::consts::FRAC_PI_2;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rapier3d::prelude::*;

pub use gripper::{Drive, Gripper, GripperConfig};

use crate::motion::{Motion, Tracking, Transition};
use crate::{BodyKind, Env, EnvError, EnvSpec, Observation, Scene, SceneBody, SceneMarker, SceneShape, Step};

/// Half side of the table top (m). Wide enough that the gripper, confined to its workspace
/// (x, y within 0.3 m of the centre), cannot push an object over the edge.
pub const TABLE_HALF: f32 = 0.6;

/// Observation length: `[dx, o, q, e]` = 3 + 3 + 3 + 11.
pub const OBS_DIM: usize = 20;

/// Which of the three table-top tasks.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TabletopTask {
    /// Pick the block up and hold it at a goal in the air.
    Pick,
    /// Put the block into the bin.
    Bin,
    /// Put the square hollow block over the pole.
    Hollow,
}

impl TabletopTask {
    /// The task's name on the command line and in demo files.
    pub fn name(self) -> &'static str {
        match self {
            TabletopTask::Pick => "pick",
            TabletopTask::Bin => "bin",
            TabletopTask::Hollow => "hollow",
        }
    }
}

/// The object the gripper moves.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum ObjectShape {
    /// A solid cube with this half side.
    Cube {
        /// Half side (m).
        half: f32,
    },
    /// A square ring: outer and inner half sides, half height.
    Hollow {
        /// Outer half side (m).
        outer_half: f32,
        /// Half side of the square hole (m).
        inner_half: f32,
        /// Half height (m).
        half_height: f32,
    },
}

impl ObjectShape {
    /// Half the object's height: its centre's height when it rests on the table.
    pub fn half_height(&self) -> f32 {
        match *self {
            ObjectShape::Cube { half } => half,
            ObjectShape::Hollow { half_height, .. } => half_height,
        }
    }

    /// Width across the faces the fingers grasp.
    pub fn grasp_width(&self) -> f32 {
        match *self {
            ObjectShape::Cube { half } => 2.0 * half,
            ObjectShape::Hollow { outer_half, .. } => 2.0 * outer_half,
        }
    }

    /// The object's boxes in its own frame: `(centre, half extents)`.
    pub fn boxes(&self) -> Vec<([f32; 3], [f32; 3])> {
        match *self {
            ObjectShape::Cube { half } => vec![([0.0; 3], [half; 3])],
            ObjectShape::Hollow { outer_half: o, inner_half: i, half_height: h } => {
                let t = 0.5 * (o - i);
                let mid = 0.5 * (o + i);
                vec![([0.0, mid, 0.0], [o, t, h]), ([0.0, -mid, 0.0], [o, t, h]), ([mid, 0.0, 0.0], [t, i, h]), ([-mid, 0.0, 0.0], [t, i, h])]
            }
        }
    }
}

/// Fixed scenery on the table besides the table itself.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Fixture {
    /// An open box: walls around a square floor (the table).
    Bin {
        /// Centre of the floor (xy).
        center: [f32; 2],
        /// Half side of the inside.
        inner_half: f32,
        /// Half thickness of the walls.
        wall_half_thickness: f32,
        /// Height of the walls.
        height: f32,
    },
    /// A vertical cylinder standing on the table.
    Pole {
        /// Its axis (xy).
        center: [f32; 2],
        /// Radius.
        radius: f32,
        /// Height.
        height: f32,
    },
}

impl Fixture {
    /// The fixture's boxes and cylinders in world coordinates, as scene shapes with their
    /// centres.
    pub fn parts(&self) -> Vec<(SceneShape, [f32; 3])> {
        match *self {
            Fixture::Bin { center: [cx, cy], inner_half: i, wall_half_thickness: t, height } => {
                let h = 0.5 * height;
                let along = i + 2.0 * t;
                let off = i + t;
                vec![
                    (SceneShape::Cuboid { half_extents: [along, t, h] }, [cx, cy + off, h]),
                    (SceneShape::Cuboid { half_extents: [along, t, h] }, [cx, cy - off, h]),
                    (SceneShape::Cuboid { half_extents: [t, i, h] }, [cx + off, cy, h]),
                    (SceneShape::Cuboid { half_extents: [t, i, h] }, [cx - off, cy, h]),
                ]
            }
            Fixture::Pole { center: [cx, cy], radius, height } => {
                vec![(SceneShape::Cylinder { half_height: 0.5 * height, radius }, [cx, cy, 0.5 * height])]
            }
        }
    }
}

/// Everything that defines one table-top task. [`TabletopConfig::new`] gives the defaults.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TabletopConfig {
    /// Which task.
    pub task: TabletopTask,
    /// Whether this is the `-easy` variant (its name in specs and demo files).
    pub easy: bool,
    /// How an action moves the grip point: tracking with lag (the authors' arm, fitted in
    /// [`crate::motion`]) or exact (`-easy`).
    pub motion: Motion,
    /// The gripper.
    pub gripper: GripperConfig,
    /// The object.
    pub object: ObjectShape,
    /// Mass of the object (kg).
    pub object_mass: f32,
    /// Friction coefficient of the object (rapier averages the two bodies' coefficients).
    pub object_friction: f32,
    /// Friction coefficient of the table and the fixtures.
    pub table_friction: f32,
    /// Bin walls or the pole.
    pub fixtures: Vec<Fixture>,
    /// The object's start is drawn uniformly from this xy rectangle `[min, max]`.
    pub object_range: [[f32; 2]; 2],
    /// The goal: drawn uniformly from this xy rectangle (pick) or fixed (bin, hollow: min = max).
    pub goal_range: [[f32; 2]; 2],
    /// Height of the goal (the object's centre) above the table.
    pub goal_height: f32,
    /// Where the grip point starts.
    pub gripper_home: [f32; 3],
    /// The grip point stays inside this box `[min, max]` (its z minimum is raised to
    /// [`GripperConfig::min_height`]).
    pub workspace: [[f32; 3]; 2],
    /// Metres moved per unit of action per step (0.05, as the Fetch tasks).
    pub action_scale: f32,
    /// Physics substeps per action (20, as the authors' `MuJoCo` tasks).
    pub substeps: usize,
    /// Duration of one substep in seconds (0.002: 0.04 s per action).
    pub substep_dt: f32,
    /// Natural frequency (Hz) of rapier's soft contacts between moving bodies.
    pub contact_frequency: f32,
    /// Success threshold `delta` in metres.
    pub distance_threshold: f32,
    /// Low-level steps per subgoal `c` (paper-settings.md: pick 7, bin 8, hollow 10).
    pub low_level_horizon: usize,
    /// High-level steps per episode `H` (same values as `c`).
    pub high_level_horizon: usize,
}

impl TabletopConfig {
    /// The default configuration of `task`.
    ///
    /// Thresholds: bin 0.04 and hollow 0.06 as paper-settings.md; pick and place 0.05, tighter than
    /// the authors' 0.1 (our choice, kept while the task stays solvable: it is the Fetch
    /// tasks' value and the experts reach it). With the hollow block's sizes, a centre within
    /// 0.06 of the goal at table height means the pole goes through the hole: with the pole
    /// outside the hole the ring's centre is at least `outer_half + radius` = 0.065 m away.
    pub fn new(task: TabletopTask) -> Self {
        let cube = ObjectShape::Cube { half: 0.025 };
        let (object, fixtures, object_range, goal_range, goal_height, threshold, horizon) = match task {
            TabletopTask::Pick => (cube, vec![], [[-0.15, -0.15], [0.15, 0.15]], [[-0.15, -0.15], [0.15, 0.15]], 0.125, 0.05, 7),
            TabletopTask::Bin => (
                cube,
                vec![Fixture::Bin { center: [0.15, 0.0], inner_half: 0.05, wall_half_thickness: 0.01, height: 0.04 }],
                [[-0.15, -0.15], [0.02, 0.15]],
                [[0.15, 0.0], [0.15, 0.0]],
                0.025,
                0.04,
                8,
            ),
            TabletopTask::Hollow => (
                ObjectShape::Hollow { outer_half: 0.05, inner_half: 0.025, half_height: 0.015 },
                vec![Fixture::Pole { center: [0.15, 0.0], radius: 0.015, height: 0.1 }],
                [[-0.15, -0.15], [-0.02, 0.15]],
                [[0.15, 0.0], [0.15, 0.0]],
                0.015,
                0.06,
                10,
            ),
        };
        Self {
            task,
            easy: false,
            motion: Motion::Tracking(Tracking::default()),
            gripper: GripperConfig::default(),
            object,
            object_mass: 0.1,
            object_friction: 1.0,
            table_friction: 0.5,
            fixtures,
            object_range,
            goal_range,
            goal_height,
            gripper_home: [0.0, 0.0, 0.15],
            workspace: [[-0.3, -0.3, 0.0], [0.3, 0.3, 0.35]],
            action_scale: 0.05,
            substeps: 20,
            substep_dt: 0.002,
            contact_frequency: 120.0,
            distance_threshold: threshold,
            low_level_horizon: horizon,
            high_level_horizon: horizon,
        }
    }

    /// The `-easy` variant of `task`: exact motion.
    pub fn easy(task: TabletopTask) -> Self {
        Self { easy: true, motion: Motion::Exact, ..Self::new(task) }
    }

    /// The task name of this configuration (`pick`, `pick-easy`, ...).
    pub fn name(&self) -> &'static str {
        match (self.task, self.easy) {
            (TabletopTask::Pick, false) => "pick",
            (TabletopTask::Bin, false) => "bin",
            (TabletopTask::Hollow, false) => "hollow",
            (TabletopTask::Pick, true) => "pick-easy",
            (TabletopTask::Bin, true) => "bin-easy",
            (TabletopTask::Hollow, true) => "hollow-easy",
        }
    }

    /// Duration of one action (s).
    pub fn step_duration(&self) -> f32 {
        self.substeps as f32 * self.substep_dt
    }

    fn workspace_min(&self) -> Vector {
        let [x, y, z] = self.workspace[0];
        Vector::new(x, y, z.max(self.gripper.min_height()))
    }

    fn workspace_max(&self) -> Vector {
        Vector::from_array(self.workspace[1])
    }
}

/// The colliders of a configuration's fixtures, in world coordinates.
fn fixture_colliders(config: &TabletopConfig) -> Vec<ColliderBuilder> {
    let parts = config.fixtures.iter().flat_map(Fixture::parts);
    parts
        .map(|(shape, at)| {
            let builder = match shape {
                SceneShape::Cuboid { half_extents: [x, y, z] } => ColliderBuilder::cuboid(x, y, z),
                // parry's cylinders stand along y; turn them to stand along z.
                SceneShape::Cylinder { half_height, radius } => ColliderBuilder::cylinder(half_height, radius).rotation(Vector::new(FRAC_PI_2, 0.0, 0.0)),
                SceneShape::Ball { radius } => ColliderBuilder::ball(radius),
                SceneShape::Capsule { half_height, radius } => ColliderBuilder::capsule_z(half_height, radius),
            };
            builder.translation(Vector::from_array(at)).friction(config.table_friction)
        })
        .collect()
}

/// The physical state the observation vector describes, unpacked.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TabletopState {
    /// Grip point.
    pub gripper: [f32; 3],
    /// Object centre.
    pub object: [f32; 3],
    /// Gripper linear velocity.
    pub gripper_velocity: [f32; 3],
    /// Object linear velocity.
    pub object_velocity: [f32; 3],
    /// Object angular velocity.
    pub object_angular_velocity: [f32; 3],
    /// Finger opening.
    pub opening: f32,
    /// Rate of change of the opening.
    pub opening_rate: f32,
}

impl TabletopState {
    /// Unpacks an observation vector (which must have [`OBS_DIM`] values).
    pub fn from_observation(o: &[f32]) -> Self {
        let v3 = |i: usize| [o[i], o[i + 1], o[i + 2]];
        Self { gripper: v3(0), object: v3(3), gripper_velocity: v3(9), object_velocity: v3(12), object_angular_velocity: v3(15), opening: o[18], opening_rate: o[19] }
    }

    /// Packs the observation vector.
    pub fn to_observation(&self) -> Vec<f32> {
        let mut o = Vec::with_capacity(OBS_DIM);
        o.extend_from_slice(&self.gripper);
        o.extend_from_slice(&self.object);
        o.extend((0..3).map(|i| self.object[i] - self.gripper[i]));
        o.extend_from_slice(&self.gripper_velocity);
        o.extend_from_slice(&self.object_velocity);
        o.extend_from_slice(&self.object_angular_velocity);
        o.push(self.opening);
        o.push(self.opening_rate);
        o
    }
}

/// The pick and place, bin and hollow tasks. See the module docs.
pub struct TabletopEnv {
    config: TabletopConfig,
    spec: EnvSpec,
    world: PhysicsWorld,
    table: ColliderHandle,
    gripper: Gripper,
    object: RigidBodyHandle,
    gripper_velocity: Vector,
    goal: [f32; 3],
    /// Moves the gripper, stopping at the fixtures.
    drive: Drive,
    /// One substep of the tracking spring, if the motion tracks.
    transition: Option<Transition>,
    steps: usize,
}

impl std::fmt::Debug for TabletopEnv {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TabletopEnv").field("task", &self.config.task).field("goal", &self.goal).field("steps", &self.steps).finish_non_exhaustive()
    }
}

impl TabletopEnv {
    /// The task with its default configuration, on instance 0.
    pub fn new(task: TabletopTask) -> Self {
        Self::with_config(TabletopConfig::new(task))
    }

    /// The task with a custom configuration, on instance 0.
    pub fn with_config(config: TabletopConfig) -> Self {
        let lo = config.workspace_min().to_array();
        let hi = config.workspace_max().to_array();
        let vmax = config.action_scale / config.step_duration();
        let mut obs_low = vec![-vmax; OBS_DIM];
        let mut obs_high = vec![vmax; OBS_DIM];
        for i in 0..3 {
            obs_low[i] = lo[i];
            obs_high[i] = hi[i];
            obs_low[3 + i] = config.workspace[0][i];
            obs_high[3 + i] = config.workspace[1][i];
            obs_low[6 + i] = config.workspace[0][i] - hi[i];
            obs_high[6 + i] = config.workspace[1][i] - lo[i];
        }
        obs_low[18] = 0.0;
        obs_high[18] = config.gripper.max_opening;
        let goal_low = config.workspace[0].to_vec();
        let goal_high = config.workspace[1].to_vec();
        let transition = config.motion.transition(config.substep_dt);
        let spec = EnvSpec {
            name: config.name(),
            obs_dim: OBS_DIM,
            goal_dim: 3,
            action_dim: 4,
            action_low: vec![-1.0; 4],
            action_high: vec![1.0; 4],
            obs_low,
            obs_high,
            goal_low,
            goal_high,
            distance_threshold: config.distance_threshold,
            goal_metric: crate::GoalMetric::L2,
            subgoal_metric: crate::GoalMetric::L2,
            max_episode_steps: config.low_level_horizon * config.high_level_horizon,
            low_level_horizon: config.low_level_horizon,
            high_level_horizon: config.high_level_horizon,
            grid_dims: 0..0,
            subgoal_snap: None,
        };
        let drive = Drive::new(fixture_colliders(&config), config.workspace_min(), config.workspace_max());
        let mut env = Self {
            drive,
            transition,
            world: PhysicsWorld::new(),
            table: ColliderHandle::invalid(),
            gripper: Gripper { palm: RigidBodyHandle::invalid(), fingers: [RigidBodyHandle::invalid(); 2], joints: [ImpulseJointHandle::invalid(); 2], commanded: 0.0 },
            object: RigidBodyHandle::invalid(),
            gripper_velocity: Vector::ZERO,
            goal: [0.0; 3],
            steps: 0,
            spec,
            config,
        };
        env.reset(0);
        env
    }

    /// The configuration.
    pub fn config(&self) -> &TabletopConfig {
        &self.config
    }

    /// The current state, unpacked.
    pub fn state(&self) -> TabletopState {
        let (opening, opening_rate) = self.gripper.opening(&self.world, &self.config.gripper);
        let object = &self.world.bodies[self.object];
        TabletopState {
            gripper: self.gripper.position(&self.world).to_array(),
            object: object.translation().to_array(),
            gripper_velocity: self.gripper_velocity.to_array(),
            object_velocity: object.linvel().to_array(),
            object_angular_velocity: object.angvel().to_array(),
            opening,
            opening_rate,
        }
    }

    /// The object's orientation `[x, y, z, w]`.
    pub fn object_rotation(&self) -> [f32; 4] {
        self.world.bodies[self.object].rotation().to_array()
    }

    /// The starting object position and goal of instance `seed`.
    pub fn instance(&self, seed: u64) -> ([f32; 3], [f32; 3]) {
        // One stream per task name, so the tasks do not share their draws.
        let stream = self.config.task.name().bytes().fold(0u64, |h, b| h.wrapping_mul(31).wrapping_add(u64::from(b)));
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(stream);
        let mut draw = |range: [[f32; 2]; 2]| {
            let pick = |i: usize, rng: &mut ChaCha8Rng| {
                if range[0][i] < range[1][i] { rng.random_range(range[0][i]..range[1][i]) } else { range[0][i] }
            };
            let x = pick(0, &mut rng);
            [x, pick(1, &mut rng)]
        };
        let [ox, oy] = draw(self.config.object_range);
        let [gx, gy] = draw(self.config.goal_range);
        ([ox, oy, self.config.object.half_height()], [gx, gy, self.config.goal_height])
    }

    fn build(&mut self, state: &TabletopState) {
        let c = &self.config;
        let mut world = centimetre_world(c.substep_dt, c.contact_frequency);
        let (_, table) =
            world.insert(RigidBodyBuilder::fixed(), ColliderBuilder::cuboid(TABLE_HALF, TABLE_HALF, 0.1).translation(Vector::new(0.0, 0.0, -0.1)).friction(c.table_friction));
        let fixed = world.insert_body(RigidBodyBuilder::fixed());
        for collider in fixture_colliders(c) {
            world.insert_collider(collider, Some(fixed));
        }
        let boxes = c.object.boxes();
        let volume: f32 = boxes.iter().map(|(_, h)| 8.0 * h[0] * h[1] * h[2]).sum();
        let object = world.insert_body(
            RigidBodyBuilder::dynamic()
                .translation(Vector::from_array(state.object))
                .linvel(Vector::from_array(state.object_velocity))
                .angvel(Vector::from_array(state.object_angular_velocity))
                .ccd_enabled(true),
        );
        for (at, [x, y, z]) in boxes {
            world.insert_collider(ColliderBuilder::cuboid(x, y, z).translation(Vector::from_array(at)).density(c.object_mass / volume).friction(c.object_friction), Some(object));
        }
        let gripper = Gripper::insert(
            &mut world,
            &c.gripper,
            Vector::from_array(state.gripper),
            state.opening.clamp(0.0, c.gripper.max_opening),
            state.opening_rate,
            Vector::from_array(state.gripper_velocity),
        );
        self.world = world;
        self.table = table;
        self.gripper = gripper;
        self.object = object;
        self.gripper_velocity = Vector::from_array(state.gripper_velocity);
        self.steps = 0;
    }
}

impl Env for TabletopEnv {
    fn spec(&self) -> &EnvSpec {
        &self.spec
    }

    fn reset(&mut self, seed: u64) -> Observation {
        let (object, goal) = self.instance(seed);
        self.goal = goal;
        let state = TabletopState {
            gripper: self.config.gripper_home,
            object,
            gripper_velocity: [0.0; 3],
            object_velocity: [0.0; 3],
            object_angular_velocity: [0.0; 3],
            opening: self.config.gripper.max_opening,
            opening_rate: 0.0,
        };
        self.build(&state);
        self.observe()
    }

    fn step(&mut self, action: &[f32]) -> Result<Step, EnvError> {
        EnvError::check_vector("action", action, self.spec.action_dim)?;
        let a: Vec<f32> = action.iter().map(|v| v.clamp(-1.0, 1.0)).collect();
        let opening = 0.5 * (a[3] + 1.0) * self.config.gripper.max_opening;
        self.gripper.command_opening(&mut self.world, &self.config.gripper, opening);
        let d = Vector::new(a[0], a[1], a[2]) * self.config.action_scale;
        let c = &self.config;
        // Tracked, or exactly `d` this step (see [`Drive`]).
        self.gripper_velocity = self.drive.act(&mut self.world, &self.gripper, &c.gripper, self.transition.as_ref(), self.gripper_velocity, d, c.substeps, c.substep_dt);
        self.steps += 1;
        Ok(Step::scored(self, self.observe(), self.steps))
    }

    fn reset_to_state(&mut self, observation: &[f32], desired_goal: &[f32]) -> Result<Observation, EnvError> {
        EnvError::check_vector("observation", observation, OBS_DIM)?;
        EnvError::check_vector("desired goal", desired_goal, 3)?;
        let state = TabletopState::from_observation(observation);
        let c = &self.config;
        let (lo, hi) = (c.workspace_min().to_array(), c.workspace_max().to_array());
        let tolerance = 1e-3;
        for i in 0..3 {
            if state.gripper[i] < lo[i] - tolerance || state.gripper[i] > hi[i] + tolerance {
                return Err(EnvError::InfeasibleState(format!("gripper {:?} is outside the workspace {lo:?}..{hi:?}", state.gripper)));
            }
            if state.object[i] < c.workspace[0][i] - 0.05 || state.object[i] > c.workspace[1][i] + 0.05 {
                return Err(EnvError::InfeasibleState(format!("object {:?} is off the table", state.object)));
            }
        }
        if state.object[2] < c.object.half_height() - 0.01 {
            return Err(EnvError::InfeasibleState(format!("object centre at z = {:.3} is inside the table (it rests at {:.3})", state.object[2], c.object.half_height())));
        }
        if !(-tolerance..=c.gripper.max_opening + tolerance).contains(&state.opening) {
            return Err(EnvError::InfeasibleState(format!("finger opening {:.3} is outside 0..{}", state.opening, c.gripper.max_opening)));
        }
        self.goal = [desired_goal[0], desired_goal[1], desired_goal[2]];
        self.build(&state);
        // The object must not start inside fixed scenery (a block inside a bin wall).
        if self.object_overlaps_fixture() {
            return Err(EnvError::InfeasibleState(format!("object at {:?} overlaps a fixture (bin wall or pole)", state.object)));
        }
        Ok(self.observe())
    }

    fn observe(&self) -> Observation {
        let state = self.state();
        Observation { observation: state.to_observation(), achieved_goal: state.object.to_vec(), desired_goal: self.goal.to_vec() }
    }

    fn scene(&self) -> Scene {
        let identity = [0.0, 0.0, 0.0, 1.0];
        let mut bodies = vec![SceneBody {
            name: "table".into(),
            kind: BodyKind::Table,
            shape: SceneShape::Cuboid { half_extents: [TABLE_HALF, TABLE_HALF, 0.1] },
            translation: [0.0, 0.0, -0.1],
            rotation: identity,
        }];
        for (i, fixture) in self.config.fixtures.iter().enumerate() {
            for (j, (shape, at)) in fixture.parts().into_iter().enumerate() {
                bodies.push(SceneBody { name: format!("fixture/{i}/{j}"), kind: BodyKind::Wall, shape, translation: at, rotation: identity });
            }
        }
        bodies.extend(self.gripper.scene_bodies(&self.world, &self.config.gripper));
        let object = &self.world.bodies[self.object];
        let (at, rot) = (object.translation(), *object.rotation());
        for (i, (centre, half)) in self.config.object.boxes().into_iter().enumerate() {
            bodies.push(SceneBody {
                name: format!("object/{i}"),
                kind: BodyKind::Object,
                shape: SceneShape::Cuboid { half_extents: half },
                translation: (at + rot * Vector::from_array(centre)).to_array(),
                rotation: rot.to_array(),
            });
        }
        Scene { bodies, markers: vec![SceneMarker { name: "goal".into(), position: self.goal }], bounds: [[-0.3, -0.3, 0.0], [0.3, 0.3, 0.3]] }
    }
}

impl TabletopEnv {
    /// What the object touches now (`"table"`, `"fixture"`, `"palm"`, `"finger+y"`,
    /// `"finger-y"`), with the total normal impulse of the last substep (N s), for debugging
    /// grasps.
    pub fn object_contacts(&self) -> Vec<(&'static str, f32)> {
        let mut out: Vec<(&'static str, f32)> = Vec::new();
        for &handle in self.world.bodies[self.object].colliders() {
            for pair in self.world.narrow_phase.contact_pairs_with(handle) {
                if !pair.has_any_active_contact() {
                    continue;
                }
                let other = if pair.collider1 == handle { pair.collider2 } else { pair.collider1 };
                let body = self.world.colliders[other].parent();
                let name = if other == self.table {
                    "table"
                } else if body == Some(self.gripper.palm) {
                    "palm"
                } else if body == Some(self.gripper.fingers[0]) {
                    "finger+y"
                } else if body == Some(self.gripper.fingers[1]) {
                    "finger-y"
                } else {
                    "fixture"
                };
                let impulse: f32 = pair.manifolds().iter().flat_map(|m| m.points.iter()).map(|p| p.data.impulse).sum();
                match out.iter_mut().find(|(n, _)| *n == name) {
                    Some(entry) => entry.1 += impulse,
                    None => out.push((name, impulse)),
                }
            }
        }
        out
    }

    /// Whether one of the object's boxes intersects a fixture (the table does not count).
    fn object_overlaps_fixture(&self) -> bool {
        self.drive.overlaps_scenery(&self.world, self.object)
    }
}

/// A world for centimetre-sized parts under gravity (the table-top tasks and the kitchen): substeps
/// of `substep_dt`, 8 solver iterations, contacts of `contact_frequency` Hz.
pub(crate) fn centimetre_world(substep_dt: f32, contact_frequency: f32) -> PhysicsWorld {
    let mut world = PhysicsWorld::new();
    world.gravity = Vector::new(0.0, 0.0, -9.81);
    world.integration_parameters.dt = substep_dt;
    world.integration_parameters.num_solver_iterations = 8;
    // Objects here are centimetres across: rapier's tolerances (prediction distance, contact
    // recycling distance) scale with `length_unit`, and at its default of 1 m a recycled
    // contact between a finger and the hollow block 1 cm away kept pushing the block.
    world.integration_parameters.length_unit = 0.05;
    // Stiffer contacts than rapier's default 30 Hz: its soft contacts scale with the bodies'
    // masses, and a 100 g block squeezed by the fingers sank centimetres into them.
    world.integration_parameters.contact_softness.natural_frequency = contact_frequency;
    world
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::goal_distance;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    const TASKS: [TabletopTask; 3] = [TabletopTask::Pick, TabletopTask::Bin, TabletopTask::Hollow];

    /// The pick task with the gripper open around the block at grasp height.
    fn around_block(seed: u64) -> TabletopEnv {
        let mut env = TabletopEnv::new(TabletopTask::Pick);
        let obs = env.reset(seed);
        let mut s = env.state();
        s.gripper = [s.object[0], s.object[1], env.config().gripper.min_height()];
        env.reset_to_state(&s.to_observation(), &obs.desired_goal).expect("feasible");
        env
    }

    fn step(env: &mut TabletopEnv, a: [f32; 4]) -> TabletopState {
        env.step(&a).expect("valid action");
        env.state()
    }

    #[test]
    fn dimensions_and_horizons_match_the_paper() {
        for (task, horizon) in TASKS.into_iter().zip([49, 64, 100]) {
            let mut env = TabletopEnv::new(task);
            let obs = env.reset(7);
            assert_eq!(obs.observation.len(), 20);
            assert_eq!((obs.achieved_goal.len(), obs.desired_goal.len()), (3, 3));
            assert_eq!(env.spec().action_dim, 4);
            assert_eq!(env.spec().max_episode_steps, horizon, "{task:?}");
            assert_eq!(&obs.observation[3..6], &obs.achieved_goal[..], "the achieved goal is the object");
        }
    }

    #[test]
    fn a_small_action_from_rest_moves_a_sweeping_gripper_only_under_creep() {
        // The first step's x displacement from rest at action 0.05 (an offset of 2.5 mm). Bin's
        // gripper moves through the character controller (its fixtures are scenery to sweep
        // against), which drops moves under 1e-5 m; pick has no scenery, so no dead band.
        let first_step = |task: TabletopTask, creep: bool| {
            let mut config = TabletopConfig::new(task);
            let Motion::Tracking(tracking) = config.motion else { panic!("{task:?} tracks its command") };
            config.motion = Motion::Tracking(crate::motion::Tracking { creep, ..tracking });
            let mut env = TabletopEnv::with_config(config);
            env.reset(3);
            let before = env.state().gripper;
            step(&mut env, [0.05, 0.0, 0.0, 0.0]).gripper[0] - before[0]
        };
        assert_eq!(first_step(TabletopTask::Bin, false), 0.0, "the dead band bin was built with");
        for (task, creep) in [(TabletopTask::Bin, true), (TabletopTask::Pick, false), (TabletopTask::Pick, true)] {
            let moved = first_step(task, creep);
            assert!((0.0013..0.0015).contains(&moved), "{task:?}, creep {creep}: {moved}");
        }
    }

    #[test]
    fn a_dropped_block_comes_to_rest_on_the_table() {
        let mut env = TabletopEnv::new(TabletopTask::Pick);
        let obs = env.reset(1);
        let mut s = env.state();
        s.object[2] = 0.1;
        env.reset_to_state(&s.to_observation(), &obs.desired_goal).expect("feasible");
        for _ in 0..40 {
            step(&mut env, [0.0, 0.0, 0.0, 1.0]);
        }
        let s = env.state();
        assert!((s.object[2] - 0.025).abs() < 0.002, "rests at z = {}", s.object[2]);
        let speed = s.object_velocity.iter().map(|v| v * v).sum::<f32>().sqrt();
        assert!(speed < 0.01, "still moving at {speed} m/s");
    }

    #[test]
    fn closed_fingers_lift_and_carry_a_block_then_open_fingers_release_it() {
        let mut env = around_block(4);
        for _ in 0..3 {
            step(&mut env, [0.0, 0.0, 0.0, -1.0]);
        }
        for _ in 0..3 {
            step(&mut env, [0.0, 0.0, 1.0, -1.0]);
        }
        // 50 steps of carrying: circles, reversals, up and down, fingers closed.
        for t in 0..50 {
            let phase = t as f32 * 0.4;
            let a = [phase.cos(), phase.sin(), if t % 10 < 5 { 0.4 } else { -0.4 }, -1.0];
            let s = step(&mut env, a);
            let q = [s.object[0] - s.gripper[0], s.object[1] - s.gripper[1]];
            assert!(q[0].abs() < 0.01 && q[1].abs() < 0.01, "step {t}: block slid to {q:?} in the fingers");
            assert!(s.object[2] > 0.05, "step {t}: block dropped to z = {}", s.object[2]);
        }
        for _ in 0..20 {
            step(&mut env, [0.0, 0.0, 0.0, 1.0]);
        }
        let s = env.state();
        assert!(s.opening > 0.11, "fingers open to {}", s.opening);
        assert!(s.object[2] < 0.03, "released block at z = {}", s.object[2]);
    }

    #[test]
    fn reset_to_a_held_block_state_behaves_like_the_original() {
        let mut env = around_block(9);
        let goal = env.observe().desired_goal;
        let plan: Vec<[f32; 4]> =
            [[0.0, 0.0, 0.0, -1.0]; 2].into_iter().chain([[0.0, 0.0, 1.0, -1.0]; 2]).chain((0..12).map(|t| [0.8 * (t as f32 * 0.5).cos(), 0.6, 0.1, -1.0])).collect();
        for a in &plan[..6] {
            env.step(a).expect("valid");
        }
        let held = env.observe();
        assert!(held.observation[18] < 0.051, "the block is held: opening {}", held.observation[18]);
        let mut copy = TabletopEnv::new(TabletopTask::Pick);
        copy.reset(50);
        let back = copy.reset_to_state(&held.observation, &goal).expect("feasible");
        for (a, b) in back.observation.iter().zip(&held.observation) {
            assert!((a - b).abs() < 1e-5, "round trip {:?} vs {:?}", back.observation, held.observation);
        }
        for a in &plan[6..] {
            let x = env.step(a).expect("valid").obs;
            let y = copy.step(a).expect("valid").obs;
            let d = goal_distance(&x.achieved_goal, &y.achieved_goal);
            assert!(d < 0.005, "object paths part by {d} m");
            assert!(y.observation[18] < 0.051, "the copy still holds the block");
        }
    }

    #[test]
    fn stepping_is_deterministic() {
        for task in TASKS {
            let run = || {
                let mut env = TabletopEnv::new(task);
                env.reset(3);
                (0..60)
                    .map(|i| {
                        let t = i as f32 * 0.3;
                        env.step(&[t.sin(), t.cos(), -0.3, (2.0 * t).sin()]).expect("valid").obs.observation
                    })
                    .collect::<Vec<_>>()
            };
            assert_eq!(run(), run(), "{task:?}");
        }
    }

    #[test]
    fn random_actions_keep_the_physics_finite_and_on_the_table() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        for task in TASKS {
            let mut env = TabletopEnv::new(task);
            for episode in 0..10 {
                env.reset(episode);
                for _ in 0..100 {
                    let a: Vec<f32> = (0..4).map(|_| rng.random_range(-1.0..1.0)).collect();
                    let obs = env.step(&a).expect("valid").obs;
                    assert!(obs.observation.iter().all(|v: &f32| v.is_finite()), "{task:?}: {:?}", obs.observation);
                    // No tunnelling into the table, no explosions. (A fast sweep may fling an
                    // object off the table; that is physics, not a fault.)
                    let o = &obs.achieved_goal;
                    if o[0].abs() < TABLE_HALF - 0.05 && o[1].abs() < TABLE_HALF - 0.05 {
                        assert!(o[2] > -0.005 && o[2] < 0.5, "{task:?}: object at z = {}", o[2]);
                    }
                    let speed = obs.observation[12..15].iter().map(|v| v * v).sum::<f32>().sqrt();
                    assert!(speed < 5.0, "{task:?}: object moving at {speed} m/s");
                }
            }
        }
    }

    #[test]
    fn the_gripper_stops_at_the_pole_and_the_bin_walls() {
        for task in [TabletopTask::Bin, TabletopTask::Hollow] {
            let mut env = TabletopEnv::new(task);
            let obs = env.reset(0);
            let mut s = env.state();
            s.gripper = [-0.1, 0.0, env.config().gripper.min_height() + 0.005];
            env.reset_to_state(&s.to_observation(), &obs.desired_goal).expect("feasible");
            for _ in 0..15 {
                step(&mut env, [1.0, 0.0, 0.0, 1.0]);
            }
            // The fingers (x half 0.015) end up outside the fixture, not through it.
            let x = env.state().gripper[0];
            let stop = match &env.config().fixtures[0] {
                Fixture::Bin { center, inner_half, wall_half_thickness, .. } => center[0] - inner_half - 2.0 * wall_half_thickness,
                Fixture::Pole { center, radius, .. } => center[0] - radius,
            };
            assert!(x < stop - 0.01 && x > stop - 0.03, "{task:?}: gripper at x = {x}, fixture face at {stop}");
        }
    }

    #[test]
    fn bad_actions_and_states_are_errors() {
        let mut env = TabletopEnv::new(TabletopTask::Bin);
        let obs = env.reset(0);
        assert!(matches!(env.step(&[0.0; 3]), Err(EnvError::WrongDimension { .. })));
        assert!(matches!(env.step(&[0.0, f32::NAN, 0.0, 0.0]), Err(EnvError::NotFinite { index: 1, .. })));
        assert!(matches!(env.reset_to_state(&obs.observation[..19], &obs.desired_goal), Err(EnvError::WrongDimension { .. })));
        let mut sunk = obs.observation.clone();
        sunk[5] = -0.02;
        assert!(matches!(env.reset_to_state(&sunk, &obs.desired_goal), Err(EnvError::InfeasibleState(_))));
        let mut in_wall = obs.observation.clone();
        in_wall[3] = 0.15 - 0.05 - 0.01; // the bin's -x wall
        in_wall[4] = 0.0;
        let err = env.reset_to_state(&in_wall, &obs.desired_goal).expect_err("inside a wall");
        assert!(err.to_string().contains("fixture"), "{err}");
        let mut wide = obs.observation.clone();
        wide[18] = 0.3;
        assert!(matches!(env.reset_to_state(&wide, &obs.desired_goal), Err(EnvError::InfeasibleState(_))));
        let mut away = obs.observation;
        away[0] = 2.0;
        assert!(matches!(env.reset_to_state(&away, &obs.desired_goal), Err(EnvError::InfeasibleState(_))));
    }

    #[test]
    fn instances_differ_and_repeat() {
        let env = TabletopEnv::new(TabletopTask::Pick);
        assert_eq!(env.instance(5), env.instance(5));
        assert_ne!(env.instance(5), env.instance(6));
        let bin = TabletopEnv::new(TabletopTask::Bin);
        assert_eq!(bin.instance(5).1, [0.15, 0.0, 0.025], "the bin goal is fixed");
    }
}
