//! Four-room maze navigation (appendix "Maze navigation task").
//!
//! A gripper, kept closed at a fixed height over the table, moves through an 11x11 grid
//! maze to a goal cell. Physics is rapier3d: the walls are fixed cuboids, the gripper a
//! kinematic ball moved by rapier's kinematic character controller on each of the 20 substeps.
//! How an action moves it is [`MazeConfig::motion`]:
//! - `maze` ([`MazeConfig::default`]): Fetch-like ([`Motion::Tracking`]): the action sets a
//!   target `0.05 m * action[..2]` away and the gripper follows it with lag (about 33 mm per
//!   step at full action, coasting a few steps after each command). A wall stops it: the axis
//!   that meets the wall loses its velocity, and it does not slide along the face (the
//!   authors' arm is stopped by contact; [`MazeConfig::slide_along_walls`] turns sliding on).
//! - `maze-easy` ([`MazeConfig::easy`]): in free space one action moves it by exactly
//!   `0.05 m * action[..2]`, and at a wall the controller stops it and slides it along the face.
//! - `maze-small` ([`MazeConfig::small`]): the faithful maze at the authors' scale, 0.045 m
//!   cells over 0.495 m and a 0.01 m gripper, where `maze` has 0.1 m cells over 1.1 m.
//!
//! - **Action** (4-D, each in `[-1, 1]`): xy offset scaled by 0.05 m per step (z is ignored:
//!   the height is fixed), and the gripper command, accepted and ignored.
//! - **Observation**: gripper position (xyz, metres) then the wall grid, row-major, 1 for a
//!   wall cell (121 values): 124 values, the paper's. Under tracking motion two more follow,
//!   the gripper's xy velocity (m/s), which an exact reset needs: 126 values.
//! - **Goal** (3-D): the xyz position of the goal cell's centre. Success within 0.05 m.
//! - **Instances**: `reset(seed)` builds layout `seed` ([`MazeLayout::generate`]);
//!   `reset_with_redrawn_goal(seed, g)` the same maze toward another goal
//!   ([`MazeLayout::with_redrawn_goal`]).
//! - **Reset to state**: the grid inside the observation vector rebuilds the walls, the first
//!   three values place the gripper and the last two (tracking motion) set its velocity: its
//!   position and velocity are its whole dynamic state, so stepping after a reset reproduces
//!   the original trajectory exactly.

mod layout;

pub use layout::{GRID, MazeLayout, START_CELL, WALL_COLS, WALL_ROWS};
use rapier3d::control::{CharacterLength, KinematicCharacterController};
use rapier3d::parry::shape::Ball;
use rapier3d::prelude::*;

use crate::env::goal_distance;
use crate::motion::{Motion, Tracking, Transition};
use crate::{BodyKind, Env, EnvError, EnvSpec, Observation, Scene, SceneBody, SceneMarker, SceneShape, Step};

/// Which maze task a [`MazeConfig`] is: its name in specs and demo files.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum MazeVariant {
    /// `maze`: tracking motion, stopped by walls, 0.1 m cells.
    #[default]
    Faithful,
    /// `maze-easy`: exact motion, sliding along walls.
    Easy,
    /// `maze-small`: `maze` at the authors' scale (0.045 m cells, a 0.01 m gripper).
    Small,
}

/// Physical and task parameters of the maze. Defaults follow paper-settings.md; the default is
/// the faithful `maze`, [`MazeConfig::easy`] the `maze-easy` variant and [`MazeConfig::small`]
/// `maze-small`.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MazeConfig {
    /// Which task this configuration is: its name in specs and demo files.
    pub variant: MazeVariant,
    /// How an action moves the gripper: tracking with lag (the authors' arm, fitted in
    /// [`crate::motion`]) or exact (`maze-easy`).
    pub motion: Motion,
    /// Whether a wall that stops the gripper lets it slide along its face (true for
    /// `maze-easy`; false for `maze`: the authors' arm is stopped by contact).
    pub slide_along_walls: bool,
    /// Side of one grid cell in metres (0.1: an 1.1 m square table; our choice, for `maze` and
    /// `maze-easy`. The authors' maze has 0.049 x 0.05 m cells over 0.50 x 0.54 m
    /// (paper-settings.md): `maze-small` has 0.045 m, so that its 0.495 m side fits the same
    /// table. With 0.1 m cells the faithful expert's demos fill the horizon as the authors' do,
    /// docs/results/fidelity.md).
    pub cell_size: f32,
    /// Radius of the gripper's collision ball in metres (0.02; 0.01 on `maze-small`, so that
    /// it passes a 0.045 m gate with the same share of room as a 0.02 m ball in a 0.1 m one,
    /// nearly).
    pub gripper_radius: f32,
    /// Height of the gripper centre above the table in metres (0.05).
    pub gripper_height: f32,
    /// Height of the walls in metres (0.1).
    pub wall_height: f32,
    /// Metres moved per unit of action per step (0.05, as the Fetch tasks).
    pub action_scale: f32,
    /// Physics substeps per action (20, as the authors' `MuJoCo` tasks).
    pub substeps: usize,
    /// Duration of one substep in seconds (0.002: 0.04 s per action).
    pub substep_dt: f32,
    /// Success threshold in metres (0.05, paper-settings.md).
    pub distance_threshold: f32,
    /// Low-level steps per subgoal `c` (15) and high-level steps `H` (15).
    pub low_level_horizon: usize,
    /// High-level steps per episode `H` (15); the flat horizon is `H * c = 225`.
    pub high_level_horizon: usize,
}

impl Default for MazeConfig {
    fn default() -> Self {
        Self {
            variant: MazeVariant::Faithful,
            motion: Motion::Tracking(Tracking::default()),
            slide_along_walls: false,
            cell_size: 0.1,
            gripper_radius: 0.02,
            gripper_height: 0.05,
            wall_height: 0.1,
            action_scale: 0.05,
            substeps: 20,
            substep_dt: 0.002,
            distance_threshold: 0.05,
            low_level_horizon: 15,
            high_level_horizon: 15,
        }
    }
}

impl MazeConfig {
    /// The `maze-easy` variant: exact motion, sliding along walls, the 124-D observation.
    pub fn easy() -> Self {
        Self { variant: MazeVariant::Easy, motion: Motion::Exact, slide_along_walls: true, ..Self::default() }
    }

    /// The `maze-small` variant: the faithful maze at the authors' scale, 0.045 m cells and a
    /// 0.01 m gripper, and a gripper that creeps under small actions ([`Tracking::creep`]);
    /// everything else (the spring, the threshold, the horizons) is `maze`'s.
    pub fn small() -> Self {
        Self { variant: MazeVariant::Small, motion: Motion::Tracking(Tracking { creep: true, ..Tracking::default() }), cell_size: 0.045, gripper_radius: 0.01, ..Self::default() }
    }

    /// Whether this is `maze-easy` (exact motion, the constant-speed expert).
    pub fn is_easy(&self) -> bool {
        self.variant == MazeVariant::Easy
    }

    /// The task name of this configuration.
    pub fn name(&self) -> &'static str {
        match self.variant {
            MazeVariant::Faithful => "maze",
            MazeVariant::Easy => "maze-easy",
            MazeVariant::Small => "maze-small",
        }
    }

    /// Length of the observation: 124, plus the xy velocity under tracking motion.
    pub fn obs_dim(&self) -> usize {
        match self.motion {
            Motion::Exact => OBS_DIM,
            Motion::Tracking(_) => OBS_DIM + 2,
        }
    }

    /// World position of the centre of cell `(row, col)` at gripper height.
    pub fn cell_center(&self, (row, col): (usize, usize)) -> [f32; 3] {
        [(col as f32 + 0.5) * self.cell_size, (row as f32 + 0.5) * self.cell_size, self.gripper_height]
    }

    /// The cell `(row, col)` a world xy position lies in, if on the grid.
    pub fn cell_of(&self, x: f32, y: f32) -> Option<(usize, usize)> {
        let side = self.cell_size * GRID as f32;
        if !(0.0..side).contains(&x) || !(0.0..side).contains(&y) {
            return None;
        }
        Some(((y / self.cell_size) as usize, (x / self.cell_size) as usize))
    }

    /// The wall boxes of a layout in world coordinates: `(center, half_extents)`.
    pub fn wall_cuboids(&self, layout: &MazeLayout) -> Vec<([f32; 3], [f32; 3])> {
        let s = self.cell_size;
        layout
            .wall_boxes()
            .into_iter()
            .map(|(r0, c0, r1, c1)| {
                let center = [(c0 + c1 + 1) as f32 * 0.5 * s, (r0 + r1 + 1) as f32 * 0.5 * s, 0.5 * self.wall_height];
                let half = [(c1 + 1 - c0) as f32 * 0.5 * s, (r1 + 1 - r0) as f32 * 0.5 * s, 0.5 * self.wall_height];
                (center, half)
            })
            .collect()
    }
}

/// The maze task. See the module docs.
pub struct MazeEnv {
    config: MazeConfig,
    spec: EnvSpec,
    layout: MazeLayout,
    goal: [f32; 3],
    world: PhysicsWorld,
    gripper: RigidBodyHandle,
    controller: KinematicCharacterController,
    /// The gripper's xy velocity at the end of the last step (tracking motion; zero otherwise).
    velocity: [f32; 2],
    /// One substep of the tracking spring, if the motion tracks.
    transition: Option<Transition>,
    steps: usize,
}

impl std::fmt::Debug for MazeEnv {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MazeEnv").field("config", &self.config).field("layout", &self.layout).field("goal", &self.goal).field("steps", &self.steps).finish_non_exhaustive()
    }
}

impl Default for MazeEnv {
    fn default() -> Self {
        Self::new()
    }
}

/// Observation length of `maze-easy` (the paper's): gripper xyz plus the 11x11 wall grid. The
/// faithful `maze` appends the gripper's xy velocity ([`MazeConfig::obs_dim`]).
pub const OBS_DIM: usize = 3 + GRID * GRID;

/// Radius of [`egocentric_observation`]'s map: 10 cells each way, so that from any cell the
/// map holds the whole 11x11 grid.
pub const EGO_RADIUS: usize = GRID - 1;

/// Side of [`egocentric_observation`]'s map (21).
pub const EGO_SIDE: usize = 2 * EGO_RADIUS + 1;

/// Length of an egocentric observation: gripper xyz plus the 21x21 map.
pub const EGO_OBS_DIM: usize = 3 + EGO_SIDE * EGO_SIDE;

/// The same observation seen from the gripper: the gripper position, then the wall grid shifted
/// so that the gripper's cell is the centre of a 21x21 map (row-major; map cell `(i, j)` is grid
/// cell `(row + i - 10, col + j - 10)` of the gripper's cell `(row, col)`, cells off the grid
/// count as wall). It carries what the observation carries, arranged so that "a wall just
/// east of the gripper" is the same input in every maze: an MLP trained on 100 mazes
/// generalizes its wall reading better from it (`subgoal_regression` example,
/// docs/results/diagnostics/README.md). Not the paper's input; an option of the trainer
/// (`grid_view`). `observation` is a maze observation with the default cell size; values past
/// the grid (the faithful maze's velocity) follow the map unchanged.
pub fn egocentric_observation(observation: &[f32]) -> Vec<f32> {
    egocentric_map(observation, EGO_RADIUS)
}

/// [`egocentric_observation`] with a map of any radius: the gripper position, then the
/// `(2 radius + 1)^2` cells around the gripper's cell (radius 3: the 7x7 cells nearest it).
pub fn egocentric_map(observation: &[f32], radius: usize) -> Vec<f32> {
    let cell = MazeConfig::default().cell_size;
    let to_cell = |v: f32| ((v / cell).floor() as i64).clamp(0, GRID as i64 - 1);
    let (row, col) = (to_cell(observation[1]), to_cell(observation[0]));
    let (half, side) = (radius as i64, 2 * radius as i64 + 1);
    let mut out = Vec::with_capacity(3 + (side * side) as usize);
    out.extend_from_slice(&observation[..3]);
    for i in 0..side {
        for j in 0..side {
            let (r, c) = (row + i - half, col + j - half);
            let on_grid = (0..GRID as i64).contains(&r) && (0..GRID as i64).contains(&c);
            out.push(if on_grid { observation[3 + r as usize * GRID + c as usize] } else { 1.0 });
        }
    }
    out.extend_from_slice(observation.get(OBS_DIM..).unwrap_or(&[]));
    out
}

impl MazeEnv {
    /// A maze with the default configuration, on layout 0.
    pub fn new() -> Self {
        Self::with_config(MazeConfig::default())
    }

    /// A maze with a custom configuration, on layout 0.
    pub fn with_config(config: MazeConfig) -> Self {
        let side = config.cell_size * GRID as f32;
        let inner_lo = config.cell_size + config.gripper_radius;
        let inner_hi = side - config.cell_size - config.gripper_radius;
        let obs_dim = config.obs_dim();
        let mut obs_low = vec![0.0; obs_dim];
        let mut obs_high = vec![1.0; obs_dim];
        obs_low[..3].copy_from_slice(&[inner_lo, inner_lo, config.gripper_height]);
        obs_high[..3].copy_from_slice(&[inner_hi, inner_hi, config.gripper_height]);
        // The velocity's range: twice the mean speed of a full action.
        let vmax = 2.0 * config.action_scale / (config.substeps as f32 * config.substep_dt);
        for i in OBS_DIM..obs_dim {
            obs_low[i] = -vmax;
            obs_high[i] = vmax;
        }
        let transition = config.motion.transition(config.substep_dt);
        let spec = EnvSpec {
            name: config.name(),
            obs_dim,
            goal_dim: 3,
            action_dim: 4,
            action_low: vec![-1.0; 4],
            action_high: vec![1.0; 4],
            obs_low,
            obs_high,
            goal_low: vec![inner_lo, inner_lo, config.gripper_height],
            goal_high: vec![inner_hi, inner_hi, config.gripper_height],
            distance_threshold: config.distance_threshold,
            goal_metric: crate::GoalMetric::L2,
            subgoal_metric: crate::GoalMetric::L2,
            max_episode_steps: config.low_level_horizon * config.high_level_horizon,
            low_level_horizon: config.low_level_horizon,
            high_level_horizon: config.high_level_horizon,
            grid_dims: 3..OBS_DIM,
            subgoal_snap: None,
        };
        let layout = MazeLayout::generate(0);
        let start = config.cell_center(layout.start);
        let goal = config.cell_center(layout.goal);
        let (world, gripper) = build_world(&config, &layout, start);
        let controller = gripper_controller(&config);
        Self { config, spec, layout, goal, world, gripper, controller, velocity: [0.0; 2], transition, steps: 0 }
    }

    /// The configuration.
    pub fn config(&self) -> &MazeConfig {
        &self.config
    }

    /// The current layout.
    pub fn layout(&self) -> &MazeLayout {
        &self.layout
    }

    /// The gripper's current position.
    pub fn gripper_position(&self) -> [f32; 3] {
        self.world.bodies[self.gripper].translation().to_array()
    }

    /// The distance from the gripper centre to the nearest wall surface (negative inside).
    pub fn wall_clearance(&self) -> f32 {
        let p = self.gripper_position();
        clearance(&self.config, &self.layout, p)
    }

    /// A new episode on `layout`, the gripper at its start cell.
    fn start(&mut self, layout: MazeLayout) -> Observation {
        let start = self.config.cell_center(layout.start);
        self.goal = self.config.cell_center(layout.goal);
        self.set_layout(layout, start);
        self.observe()
    }

    fn set_layout(&mut self, layout: MazeLayout, gripper_at: [f32; 3]) {
        let (world, gripper) = build_world(&self.config, &layout, gripper_at);
        self.world = world;
        self.gripper = gripper;
        self.layout = layout;
        self.velocity = [0.0; 2];
        self.steps = 0;
    }

    /// Moves the ball by `delta` over one substep, stopped (and, if configured, slid) by the
    /// walls; returns the displacement made.
    fn move_ball(&mut self, delta: Vector) -> Vector {
        let ball = Ball::new(self.config.gripper_radius);
        let pose = *self.world.bodies[self.gripper].position();
        let movement = {
            let filter = QueryFilter::default().exclude_rigid_body(self.gripper);
            let queries = self.world.query_pipeline_with_filter(filter);
            self.controller.move_shape(self.config.substep_dt, &queries, &ball, &pose, delta, |_| {})
        };
        let mut next = pose.translation + movement.translation;
        next.z = self.config.gripper_height;
        self.world.bodies[self.gripper].set_next_kinematic_translation(next);
        self.world.step();
        next - pose.translation
    }
}

/// Distance from point `p` to the nearest wall box surface in the xy plane (negative inside).
fn clearance(config: &MazeConfig, layout: &MazeLayout, p: [f32; 3]) -> f32 {
    config
        .wall_cuboids(layout)
        .iter()
        .map(|(c, h)| {
            let dx = (p[0] - c[0]).abs() - h[0];
            let dy = (p[1] - c[1]).abs() - h[1];
            let outside = (dx.max(0.0).powi(2) + dy.max(0.0).powi(2)).sqrt();
            outside + dx.max(dy).min(0.0)
        })
        .fold(f32::INFINITY, f32::min)
}

/// The gripper's mover: rapier's kinematic character controller, which shape-casts the ball
/// along the commanded displacement and slides it along any wall it meets.
fn gripper_controller(config: &MazeConfig) -> KinematicCharacterController {
    KinematicCharacterController {
        up: Vector::Z,
        // Gap kept between the ball and a wall it slides along.
        offset: CharacterLength::Absolute(0.1 * config.gripper_radius),
        slide: config.slide_along_walls,
        autostep: None,
        snap_to_ground: None,
        ..KinematicCharacterController::default()
    }
}

fn build_world(config: &MazeConfig, layout: &MazeLayout, gripper_at: [f32; 3]) -> (PhysicsWorld, RigidBodyHandle) {
    let mut world = PhysicsWorld::new();
    world.gravity = Vector::new(0.0, 0.0, -9.81);
    world.integration_parameters.dt = config.substep_dt;
    let walls = world.insert_body(RigidBodyBuilder::fixed());
    for (c, h) in config.wall_cuboids(layout) {
        world.insert_collider(ColliderBuilder::cuboid(h[0], h[1], h[2]).translation(Vector::from_array(c)), Some(walls));
    }
    let (gripper, _) = world.insert(
        RigidBodyBuilder::kinematic_position_based().translation(Vector::new(gripper_at[0], gripper_at[1], config.gripper_height)),
        ColliderBuilder::ball(config.gripper_radius),
    );
    // One step puts the walls into the broad phase that scene queries use.
    world.step();
    (world, gripper)
}

impl Env for MazeEnv {
    fn spec(&self) -> &EnvSpec {
        &self.spec
    }

    fn reset(&mut self, seed: u64) -> Observation {
        self.start(MazeLayout::generate(seed))
    }

    fn reset_with_redrawn_goal(&mut self, seed: u64, goal_seed: u64) -> Option<Observation> {
        Some(self.start(MazeLayout::with_redrawn_goal(seed, goal_seed)))
    }

    fn step(&mut self, action: &[f32]) -> Result<Step, EnvError> {
        EnvError::check_vector("action", action, self.spec.action_dim)?;
        let [ax, ay] = [action[0].clamp(-1.0, 1.0), action[1].clamp(-1.0, 1.0)];
        // Each substep shape-casts the ball against the walls, so it never enters one.
        if let Some(transition) = self.transition {
            // The target is set from where the step begins; the spring pulls the ball toward it.
            let start = self.gripper_position();
            let target = [start[0] + ax * self.config.action_scale, start[1] + ay * self.config.action_scale];
            for _ in 0..self.config.substeps {
                let p = self.gripper_position();
                let (dx, vx) = transition.advance(p[0] - target[0], self.velocity[0]);
                let (dy, vy) = transition.advance(p[1] - target[1], self.velocity[1]);
                let moved = self.move_ball(Vector::new(dx, dy, 0.0));
                // An axis the wall stopped loses its velocity.
                let wanted = dx.hypot(dy);
                self.velocity = [if transition.stopped(dx, moved.x, wanted) { 0.0 } else { vx }, if transition.stopped(dy, moved.y, wanted) { 0.0 } else { vy }];
            }
        } else {
            // The commanded xy offset, spread evenly over the substeps.
            let scale = self.config.action_scale / self.config.substeps as f32;
            let delta = Vector::new(ax * scale, ay * scale, 0.0);
            for _ in 0..self.config.substeps {
                self.move_ball(delta);
            }
        }
        self.steps += 1;
        Ok(Step::scored(self, self.observe(), self.steps))
    }

    fn reset_to_state(&mut self, observation: &[f32], desired_goal: &[f32]) -> Result<Observation, EnvError> {
        EnvError::check_vector("observation", observation, self.spec.obs_dim)?;
        EnvError::check_vector("desired goal", desired_goal, self.spec.goal_dim)?;
        let mut walls = [[false; GRID]; GRID];
        for (i, &v) in observation[3..OBS_DIM].iter().enumerate() {
            walls[i / GRID][i % GRID] = match v {
                0.0 => false,
                1.0 => true,
                _ => {
                    return Err(EnvError::InfeasibleState(format!("wall grid value {v} at cell {i} is neither 0 nor 1")));
                }
            };
        }
        let mut layout = MazeLayout::from_walls(walls).ok_or_else(|| EnvError::InfeasibleState("the wall grid is not a closed four-room maze".into()))?;
        let p = [observation[0], observation[1], self.config.gripper_height];
        let margin = clearance(&self.config, &layout, p);
        if margin < 0.5 * self.config.gripper_radius {
            return Err(EnvError::InfeasibleState(format!(
                "gripper at ({:.3}, {:.3}) overlaps a wall (clearance {margin:.3} m, radius {} m)",
                p[0], p[1], self.config.gripper_radius
            )));
        }
        if let Some(cell) = self.config.cell_of(p[0], p[1]) {
            layout.start = cell;
        }
        if let Some(cell) = self.config.cell_of(desired_goal[0], desired_goal[1]) {
            layout.goal = cell;
        }
        self.goal = [desired_goal[0], desired_goal[1], desired_goal[2]];
        self.set_layout(layout, p);
        if self.transition.is_some() {
            self.velocity = [observation[OBS_DIM], observation[OBS_DIM + 1]];
        }
        Ok(self.observe())
    }

    fn observe(&self) -> Observation {
        let p = self.gripper_position();
        let mut observation = Vec::with_capacity(self.spec.obs_dim);
        observation.extend_from_slice(&p);
        observation.extend(self.layout.wall_vector());
        if self.transition.is_some() {
            observation.extend_from_slice(&self.velocity);
        }
        Observation { observation, achieved_goal: p.to_vec(), desired_goal: self.goal.to_vec() }
    }

    fn scene(&self) -> Scene {
        let side = self.config.cell_size * GRID as f32;
        let identity = [0.0, 0.0, 0.0, 1.0];
        let mut bodies = vec![SceneBody {
            name: "table".into(),
            kind: BodyKind::Table,
            shape: SceneShape::Cuboid { half_extents: [0.5 * side, 0.5 * side, 0.01] },
            translation: [0.5 * side, 0.5 * side, -0.01],
            rotation: identity,
        }];
        for (i, (c, h)) in self.config.wall_cuboids(&self.layout).into_iter().enumerate() {
            bodies.push(SceneBody { name: format!("wall/{i}"), kind: BodyKind::Wall, shape: SceneShape::Cuboid { half_extents: h }, translation: c, rotation: identity });
        }
        bodies.push(SceneBody {
            name: "gripper".into(),
            kind: BodyKind::Gripper,
            shape: SceneShape::Ball { radius: self.config.gripper_radius },
            translation: self.gripper_position(),
            rotation: identity,
        });
        Scene { bodies, markers: vec![SceneMarker { name: "goal".into(), position: self.goal }], bounds: [[0.0, 0.0, 0.0], [side, side, self.config.wall_height]] }
    }
}

/// Distance from the gripper to the goal of an observation (for tests and experts).
pub fn distance_to_goal(obs: &Observation) -> f32 {
    goal_distance(&obs.achieved_goal, &obs.desired_goal)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn a_redrawn_goal_keeps_walls_and_start_and_only_the_maze_redraws() {
        let mut env = MazeEnv::new();
        let own = env.reset(7);
        let again = env.reset_with_redrawn_goal(7, 11).expect("the maze redraws goals");
        assert_eq!(own.observation, again.observation, "same walls, gripper at the same start");
        assert_eq!(env.layout().goal, MazeLayout::with_redrawn_goal(7, 11).goal);
        assert_eq!(again.desired_goal, env.config().cell_center(env.layout().goal).to_vec());
        let others: Vec<Box<dyn Env>> = vec![crate::TaskKind::Pick.make(), crate::TaskKind::Rope.make(), crate::TaskKind::Kitchen.make()];
        for mut other in others {
            assert!(other.reset_with_redrawn_goal(0, 1).is_none());
        }
    }

    #[test]
    fn dimensions_match_the_paper() {
        for (config, dim, name) in [(MazeConfig::easy(), 124, "maze-easy"), (MazeConfig::default(), 126, "maze"), (MazeConfig::small(), 126, "maze-small")] {
            let mut env = MazeEnv::with_config(config);
            let obs = env.reset(3);
            assert_eq!(obs.observation.len(), dim);
            assert_eq!(env.spec().obs_dim, dim);
            assert_eq!(env.spec().name, name);
            assert_eq!(obs.achieved_goal.len(), 3);
            assert_eq!(obs.desired_goal.len(), 3);
            assert_eq!(env.spec().max_episode_steps, 225);
        }
    }

    #[test]
    fn tracking_motion_lags_the_command_and_coasts_after_it() {
        let mut env = MazeEnv::new();
        let start = env.reset(0).achieved_goal;
        let mut x = start[0];
        let mut moved = Vec::new();
        for a in [1.0, 1.0, 1.0, 0.0, 0.0] {
            let obs = env.step(&[a, 0.0, 0.0, 0.0]).expect("valid action").obs;
            moved.push(obs.achieved_goal[0] - x);
            x = obs.achieved_goal[0];
            assert_eq!(obs.achieved_goal[1], start[1], "no motion across the command");
            assert_eq!(obs.observation[OBS_DIM + 1], 0.0);
        }
        // 28 mm on the first step from rest, 33 mm once moving, a few mm of coasting after.
        assert!((0.027..0.030).contains(&moved[0]), "{moved:?}");
        assert!((0.032..0.035).contains(&moved[2]), "{moved:?}");
        assert!((0.002..0.008).contains(&moved[3]), "{moved:?}");
        assert!(moved[4].abs() < 0.002, "{moved:?}");
    }

    #[test]
    fn a_small_action_from_rest_moves_only_a_creeping_gripper() {
        // The first step's displacement from rest at action `a` along x.
        let first_step = |config: MazeConfig, a: f32| {
            let mut env = MazeEnv::with_config(config);
            let start = env.reset(0).achieved_goal;
            env.step(&[a, 0.0, 0.0, 0.0]).expect("valid action").obs.achieved_goal[0] - start[0]
        };
        // `maze`: the controller drops each substep's first move (under 1e-5 m), the axis counts
        // as stopped, and the spring never builds up: a dead band.
        for a in [0.02, 0.05] {
            assert_eq!(first_step(MazeConfig::default(), a), 0.0, "maze at {a}");
        }
        assert!((0.0027..0.0030).contains(&first_step(MazeConfig::default(), 0.1)));
        // `maze-small` creeps: the first step covers 56 % of the offset at any action.
        for a in [0.02f32, 0.05, 0.1] {
            let moved = first_step(MazeConfig::small(), a);
            assert!((moved / (0.05 * a) - 0.564).abs() < 0.01, "maze-small at {a}: {moved}");
        }
    }

    #[test]
    fn a_wall_stops_the_tracking_gripper_and_only_the_easy_one_slides() {
        // Layout 0's start cell (1, 3) has the border wall one row down: push down and sideways.
        let slid = |config: MazeConfig| {
            let mut env = MazeEnv::with_config(config);
            let start = env.reset(0).achieved_goal;
            let mut obs = None;
            for _ in 0..6 {
                obs = Some(env.step(&[0.5, -1.0, 0.0, 0.0]).expect("valid action").obs);
            }
            let p = obs.expect("stepped").achieved_goal;
            assert!(p[1] > start[1] - 0.05, "never into the wall row: {p:?}");
            p[0] - start[0]
        };
        let easy = slid(MazeConfig::easy());
        let faithful = slid(MazeConfig::default());
        assert!(easy > 0.1, "the easy gripper slides along the wall: {easy}");
        assert!(faithful < 0.06, "the faithful gripper stops at the wall: {faithful}");
    }

    #[test]
    fn reset_to_a_moving_state_continues_the_trajectory_exactly() {
        let mut env = MazeEnv::new();
        env.reset(4);
        for _ in 0..3 {
            env.step(&[1.0, 0.6, 0.0, 0.0]).expect("valid action");
        }
        let mid = env.observe();
        assert!(mid.observation[OBS_DIM] > 0.1, "moving: {:?}", &mid.observation[OBS_DIM..]);
        let mut other = MazeEnv::new();
        assert_eq!(other.reset_to_state(&mid.observation, &mid.desired_goal).expect("feasible"), mid);
        for a in [[0.0, 0.0], [-1.0, 0.3], [0.2, 0.2]] {
            let action = [a[0], a[1], 0.0, 0.0];
            assert_eq!(env.step(&action).expect("valid").obs, other.step(&action).expect("valid").obs);
        }
    }

    #[test]
    fn one_action_moves_exactly_the_action_scale_in_free_space() {
        let mut env = MazeEnv::with_config(MazeConfig::easy());
        let before = env.reset(0).achieved_goal;
        let after = env.step(&[0.5, 0.0, 1.0, -1.0]).expect("valid action").obs.achieved_goal;
        assert!((after[0] - before[0] - 0.025).abs() < 1e-5, "{before:?} -> {after:?}");
        assert!((after[1] - before[1]).abs() < 1e-6);
        assert_eq!(after[2], before[2], "the height is fixed");
    }

    #[test]
    fn the_gripper_never_passes_through_a_wall() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let mut env = MazeEnv::new();
        let mut worst = f32::INFINITY;
        let mut blocked = 0usize;
        for layout in 0..12 {
            env.reset(layout);
            for _ in 0..600 {
                // Long pushes in one direction drive the gripper into walls and along them.
                let a = [rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), 0.0, 0.0];
                let repeat = rng.random_range(1..8);
                for _ in 0..repeat {
                    let before = env.gripper_position();
                    let step = env.step(&a).expect("valid action");
                    let moved = (step.obs.achieved_goal[0] - before[0]).hypot(step.obs.achieved_goal[1] - before[1]);
                    blocked += usize::from(moved < 0.9 * 0.05 * a[0].hypot(a[1]));
                    let p = &step.obs.achieved_goal;
                    let cell = env.config().cell_of(p[0], p[1]).expect("stays on the table");
                    assert!(!env.layout().is_wall(cell.0, cell.1), "layout {layout}: centre in wall cell {cell:?}");
                    worst = worst.min(env.wall_clearance());
                }
            }
        }
        // The controller keeps the ball at the wall face (within a millimetre or so of contact
        // skin), never inside: a pass-through would show a clearance near or below zero.
        assert!(worst > MazeConfig::default().gripper_radius - 0.0015, "min clearance {worst}");
        assert!(blocked > 1000, "the random walk met walls only {blocked} times");
    }

    #[test]
    fn stepping_is_deterministic() {
        let run = || {
            let mut env = MazeEnv::new();
            env.reset(5);
            (0..100)
                .map(|i| {
                    let t = i as f32 * 0.37;
                    env.step(&[t.sin(), t.cos(), 0.0, 0.0]).expect("valid").obs.observation
                })
                .collect::<Vec<_>>()
        };
        assert_eq!(run(), run());
    }

    #[test]
    fn bad_actions_and_states_are_errors() {
        let mut env = MazeEnv::new();
        let obs = env.reset(0);
        assert!(matches!(env.step(&[0.0; 3]), Err(EnvError::WrongDimension { .. })));
        assert!(matches!(env.step(&[f32::NAN, 0.0, 0.0, 0.0]), Err(EnvError::NotFinite { index: 0, .. })));
        let mut inside_wall = obs.observation.clone();
        inside_wall[0] = 0.05; // the border wall column
        assert!(matches!(env.reset_to_state(&inside_wall, &obs.desired_goal), Err(EnvError::InfeasibleState(_))));
        let mut bad_grid = obs.observation.clone();
        bad_grid[10] = 0.5;
        assert!(matches!(env.reset_to_state(&bad_grid, &obs.desired_goal), Err(EnvError::InfeasibleState(_))));
        assert!(matches!(env.reset_to_state(&obs.observation[..10], &obs.desired_goal), Err(EnvError::WrongDimension { .. })));
    }

    #[test]
    fn reset_to_state_restores_layout_position_and_goal() {
        let mut env = MazeEnv::new();
        let obs = env.reset(42);
        for _ in 0..5 {
            env.step(&[1.0, 0.3, 0.0, 0.0]).expect("valid");
        }
        let mid = env.observe();
        let mut other = MazeEnv::new();
        other.reset(7);
        let back = other.reset_to_state(&mid.observation, &obs.desired_goal).expect("feasible");
        assert_eq!(back, mid);
        assert_eq!(other.layout().walls, env.layout().walls);
        let a = env.step(&[0.2, 1.0, 0.0, 0.0]).expect("valid").obs;
        let b = other.step(&[0.2, 1.0, 0.0, 0.0]).expect("valid").obs;
        assert_eq!(a, b);
    }

    #[test]
    fn compute_reward_works_on_relabeled_goals() {
        let env = MazeEnv::new();
        assert_eq!(env.compute_reward(&[0.5, 0.5, 0.05], &[0.53, 0.5, 0.05]), 0.0);
        assert_eq!(env.compute_reward(&[0.5, 0.5, 0.05], &[0.56, 0.5, 0.05]), -1.0);
    }
    #[test]
    fn egocentric_observation_centres_the_grid_on_the_gripper() {
        let mut faithful = MazeEnv::new();
        let with_velocity = faithful.reset(7).observation;
        let ego = egocentric_observation(&with_velocity);
        assert_eq!(ego.len(), EGO_OBS_DIM + 2);
        assert_eq!(&ego[EGO_OBS_DIM..], &with_velocity[OBS_DIM..], "the velocity follows the map");
        let mut env = MazeEnv::with_config(MazeConfig::easy());
        let obs = env.reset(7).observation;
        let ego = egocentric_observation(&obs);
        assert_eq!(ego.len(), EGO_OBS_DIM);
        assert_eq!(&ego[..3], &obs[..3], "the position is kept");
        let (row, col) = MazeConfig::default().cell_of(obs[0], obs[1]).expect("on the grid");
        let at = |di: i64, dj: i64| ego[3 + ((EGO_RADIUS as i64 + di) as usize) * EGO_SIDE + (EGO_RADIUS as i64 + dj) as usize];
        for di in -(EGO_RADIUS as i64)..=EGO_RADIUS as i64 {
            for dj in -(EGO_RADIUS as i64)..=EGO_RADIUS as i64 {
                let (r, c) = (row as i64 + di, col as i64 + dj);
                let expected = if (0..GRID as i64).contains(&r) && (0..GRID as i64).contains(&c) { obs[3 + r as usize * GRID + c as usize] } else { 1.0 };
                assert_eq!(at(di, dj), expected, "offset ({di}, {dj})");
            }
        }
        assert_eq!(at(0, 0), 0.0, "the gripper's own cell is free");
        // The border: the start cell (1, 3) has the border wall one row down (row 0).
        assert_eq!((row, col), START_CELL);
        assert_eq!(at(-1, 0), 1.0);
        assert_eq!(at(-(EGO_RADIUS as i64), 0), 1.0, "off the grid counts as wall");
        // A smaller map is the centre of the full one.
        let small = egocentric_map(&obs, 2);
        assert_eq!(small.len(), 3 + 25);
        for i in 0..5 {
            for j in 0..5 {
                assert_eq!(small[3 + i * 5 + j], at(i as i64 - 2, j as i64 - 2));
            }
        }
    }
}
