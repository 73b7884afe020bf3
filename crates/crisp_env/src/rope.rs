//! Rope manipulation (appendix "Rope Manipulation Environment").
//!
//! Fifteen upright cylinders lie on a table, each linked to the next by a hinge about z at the
//! midpoint between their centres, so the chain bends freely in the plane and friction with the
//! table makes a poke move part of the rope while the rest follows.
//!
//! - **Action** (3-D, each in `[-1, 1]`): one **poke**: start `(x, y) = 0.3 m * (a[0], a[1])`
//!   and direction `theta = pi * a[2]`. A pusher (a small kinematic cylinder) appears at the
//!   start, drags [`RopeConfig::drag_length`] (0.08 m) along `theta` through the physics, and
//!   leaves; the rope then settles. A start inside a cylinder is moved back along `-theta` to
//!   the first free spot (up to 5 cm), so the pusher never appears inside the rope.
//! - **Observation** (30-D): the xy of the 15 cylinders, in chain order. **Goal**: a rope
//!   configuration (30 values). Success within 0.15 (L2 over the 30 values), as the authors'
//!   code.
//! - **Instances**: `reset(seed)` lays a straight rope at a random spot and heading, and makes
//!   the goal by random pokes that hit the rope ([`RopeConfig::goal_pokes`], more until the goal
//!   is three times the threshold away), run through the same physics: every goal is reachable.
//! - **Reset to state**: the chain is rebuilt from the 30 values, at rest, each cylinder
//!   turned along its neighbours (velocities are zero after every poke's settling time, so the
//!   positions are the whole state up to the cylinders' headings).

use std::f32::consts::PI;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rapier3d::prelude::*;

use crate::{BodyKind, Env, EnvError, EnvSpec, Observation, Scene, SceneBody, SceneMarker, SceneShape, Step};

/// Physical and task parameters of the rope. Defaults follow docs/paper-settings.md.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RopeConfig {
    /// Cylinders in the chain (15).
    pub links: usize,
    /// Radius of one cylinder (m).
    pub link_radius: f32,
    /// Half height of one cylinder (m).
    pub link_half_height: f32,
    /// Distance between consecutive centres (m); the hinge sits halfway.
    pub spacing: f32,
    /// Mass of one cylinder (kg).
    pub link_mass: f32,
    /// Friction coefficient of the cylinders and the table.
    pub friction: f32,
    /// Linear and angular damping of the cylinders (1/s), so the rope comes to rest.
    pub damping: f32,
    /// Radius of the pusher (m).
    pub pusher_radius: f32,
    /// Length of every poke (0.08 m).
    pub drag_length: f32,
    /// Substeps the drag takes (16: the pusher moves at 0.5 m/s), and substeps of settling
    /// after it (20: 0.2 s, after which the rope's velocities are cleared).
    pub poke_substeps: usize,
    /// See `poke_substeps`.
    pub settle_substeps: usize,
    /// Duration of one substep (s).
    pub substep_dt: f32,
    /// Half side of the square poke starts are scaled to (0.3 m).
    pub reach: f32,
    /// Success threshold on the 30-D L2 distance (0.15).
    pub distance_threshold: f32,
    /// Random pokes that make an instance's goal from its start (at least this many; more until
    /// the goal is `goal_min_distance` away, at most three times as many).
    pub goal_pokes: usize,
    /// How far (30-D L2) a goal must be from its start (0.45: three times the threshold).
    pub goal_min_distance: f32,
    /// Low-level steps per subgoal `c` (5) and high-level steps `H` (5).
    pub low_level_horizon: usize,
    /// See `low_level_horizon`.
    pub high_level_horizon: usize,
}

impl Default for RopeConfig {
    fn default() -> Self {
        Self {
            links: 15,
            link_radius: 0.012,
            link_half_height: 0.01,
            spacing: 0.03,
            link_mass: 0.01,
            friction: 0.6,
            damping: 2.0,
            pusher_radius: 0.01,
            drag_length: 0.08,
            poke_substeps: 16,
            settle_substeps: 20,
            substep_dt: 0.01,
            reach: 0.3,
            distance_threshold: 0.15,
            goal_pokes: 8,
            goal_min_distance: 0.45,
            low_level_horizon: 5,
            high_level_horizon: 5,
        }
    }
}

impl RopeConfig {
    /// Where a poke from `start` along `angle` really begins with the rope at `xy` (30 values):
    /// `start` itself when the pusher fits there, else the first free spot behind it along
    /// `-angle` (2 mm steps, up to 5 cm); `None` when there is none (the poke does nothing).
    pub fn free_start(&self, xy: &[f32], start: [f32; 2], angle: f32) -> Option<[f32; 2]> {
        let clear = self.link_radius + self.pusher_radius + 0.001;
        let blocked = |p: [f32; 2]| xy.chunks(2).any(|q| (q[0] - p[0]).hypot(q[1] - p[1]) < clear);
        let (s, c) = angle.sin_cos();
        (0..=25).map(|k| [start[0] - 0.002 * k as f32 * c, start[1] - 0.002 * k as f32 * s]).find(|&p| !blocked(p))
    }
}

/// A poke in world terms.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Poke {
    /// Where the pusher starts (xy).
    pub start: [f32; 2],
    /// Direction of the drag (radians from +x).
    pub angle: f32,
}

impl Poke {
    /// The poke an action describes.
    pub fn from_action(config: &RopeConfig, a: &[f32]) -> Self {
        let c = |v: f32| v.clamp(-1.0, 1.0);
        Self { start: [c(a[0]) * config.reach, c(a[1]) * config.reach], angle: c(a[2]) * PI }
    }

    /// The action of this poke (the inverse of [`Poke::from_action`]).
    pub fn to_action(&self, config: &RopeConfig) -> Vec<f32> {
        let wrapped = (self.angle + PI).rem_euclid(2.0 * PI) - PI;
        vec![self.start[0] / config.reach, self.start[1] / config.reach, wrapped / PI]
    }
}

/// The rope task. See the module docs.
pub struct RopeEnv {
    config: RopeConfig,
    spec: EnvSpec,
    world: PhysicsWorld,
    links: Vec<RigidBodyHandle>,
    pusher: RigidBodyHandle,
    goal: Vec<f32>,
    steps: usize,
}

impl std::fmt::Debug for RopeEnv {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RopeEnv").field("steps", &self.steps).finish_non_exhaustive()
    }
}

impl Default for RopeEnv {
    fn default() -> Self {
        Self::new()
    }
}

/// Where the pusher waits between pokes: far above the table.
const PARKED: [f32; 3] = [0.0, 0.0, 2.0];

impl RopeEnv {
    /// The rope with the default configuration, on instance 0.
    pub fn new() -> Self {
        Self::with_config(RopeConfig::default())
    }

    /// The rope with a custom configuration, on instance 0.
    pub fn with_config(config: RopeConfig) -> Self {
        let n = 2 * config.links;
        let bound = config.reach + config.links as f32 * config.spacing;
        let spec = EnvSpec {
            name: "rope",
            obs_dim: n,
            goal_dim: n,
            action_dim: 3,
            action_low: vec![-1.0; 3],
            action_high: vec![1.0; 3],
            obs_low: vec![-bound; n],
            obs_high: vec![bound; n],
            goal_low: vec![-bound; n],
            goal_high: vec![bound; n],
            distance_threshold: config.distance_threshold,
            goal_metric: crate::GoalMetric::L2,
            subgoal_metric: crate::GoalMetric::L2,
            max_episode_steps: config.low_level_horizon * config.high_level_horizon,
            low_level_horizon: config.low_level_horizon,
            high_level_horizon: config.high_level_horizon,
            grid_dims: 0..0,
            subgoal_snap: None,
        };
        let mut env = Self { world: PhysicsWorld::new(), links: Vec::new(), pusher: RigidBodyHandle::invalid(), goal: vec![0.0; n], steps: 0, spec, config };
        env.reset(0);
        env
    }

    /// The configuration.
    pub fn config(&self) -> &RopeConfig {
        &self.config
    }

    /// The xy of every cylinder, in chain order.
    pub fn positions(&self) -> Vec<[f32; 2]> {
        self.links
            .iter()
            .map(|&h| {
                let t = self.world.bodies[h].translation();
                [t.x, t.y]
            })
            .collect()
    }

    /// A straight rope centred at `center`, along `heading`.
    pub fn straight(&self, center: [f32; 2], heading: f32) -> Vec<f32> {
        let (s, c) = heading.sin_cos();
        let mid = 0.5 * (self.config.links - 1) as f32;
        (0..self.config.links)
            .flat_map(|i| {
                let d = (i as f32 - mid) * self.config.spacing;
                [center[0] + d * c, center[1] + d * s]
            })
            .collect()
    }

    /// The start configuration and goal of instance `seed`.
    pub fn instance(&mut self, seed: u64) -> (Vec<f32>, Vec<f32>) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(u64::from_le_bytes(*b"ropegoal"));
        let center = [rng.random_range(-0.1..0.1), rng.random_range(-0.1..0.1)];
        let start = self.straight(center, rng.random_range(-PI..PI));
        self.build(&start);
        for k in 0..3 * self.config.goal_pokes {
            if k >= self.config.goal_pokes && crate::goal_distance(&start, &self.observe_vector()) >= self.config.goal_min_distance {
                break;
            }
            // A poke that hits: behind a random cylinder, toward a random direction.
            let p = self.positions()[rng.random_range(0..self.config.links)];
            let angle = rng.random_range(-PI..PI);
            let back = self.config.link_radius + self.config.pusher_radius + 0.004;
            let start = [p[0] - back * angle.cos(), p[1] - back * angle.sin()];
            self.poke(Poke { start, angle });
        }
        let goal = self.observe_vector();
        (start, goal)
    }

    fn observe_vector(&self) -> Vec<f32> {
        self.positions().into_iter().flatten().collect()
    }

    /// Rebuilds the world with the chain at `xy` (at rest, each cylinder turned along its
    /// neighbours) and the pusher parked.
    fn build(&mut self, xy: &[f32]) {
        let c = &self.config;
        let mut world = PhysicsWorld::new();
        world.gravity = Vector::new(0.0, 0.0, -9.81);
        world.integration_parameters.dt = c.substep_dt;
        world.integration_parameters.length_unit = 0.05;
        world.insert(RigidBodyBuilder::fixed(), ColliderBuilder::cuboid(1.0, 1.0, 0.1).translation(Vector::new(0.0, 0.0, -0.1)).friction(c.friction));
        let n = c.links;
        let at = |i: usize| [xy[2 * i], xy[2 * i + 1]];
        let volume = PI * c.link_radius * c.link_radius * 2.0 * c.link_half_height;
        let mut links = Vec::with_capacity(n);
        for i in 0..n {
            let (a, b) = (at(i.saturating_sub(1)), at((i + 1).min(n - 1)));
            let heading = (b[1] - a[1]).atan2(b[0] - a[0]);
            let p = at(i);
            // parry's cylinders stand along y: turn the collider to stand along z.
            let (body, _) = world.insert(
                RigidBodyBuilder::dynamic()
                    .translation(Vector::new(p[0], p[1], c.link_half_height))
                    .rotation(Vector::new(0.0, 0.0, heading))
                    .enabled_rotations(false, false, true)
                    .linear_damping(c.damping)
                    .angular_damping(c.damping),
                ColliderBuilder::cylinder(c.link_half_height, c.link_radius)
                    .rotation(Vector::new(std::f32::consts::FRAC_PI_2, 0.0, 0.0))
                    .density(c.link_mass / volume)
                    .friction(c.friction),
            );
            links.push(body);
        }
        for i in 0..n - 1 {
            // The hinge halfway between two centres, in each body's own frame.
            let (p, q) = (at(i), at(i + 1));
            let half = Vector::new(0.5 * (q[0] - p[0]), 0.5 * (q[1] - p[1]), 0.0);
            let r1 = *world.bodies[links[i]].rotation();
            let r2 = *world.bodies[links[i + 1]].rotation();
            let joint = RevoluteJointBuilder::new(Vector::Z).local_anchor1(r1.inverse() * half).local_anchor2(r2.inverse() * -half);
            // A multibody (reduced-coordinate) chain: it cannot stretch, however hard a poke
            // drags one end; impulse joints let a 15-link chain come apart under a push.
            world.insert_multibody_joint(links[i], links[i + 1], joint);
        }
        let pusher = world.insert_body(RigidBodyBuilder::kinematic_position_based().translation(Vector::from_array(PARKED)));
        world.insert_collider(
            ColliderBuilder::cylinder(2.0 * c.link_half_height, c.pusher_radius).rotation(Vector::new(std::f32::consts::FRAC_PI_2, 0.0, 0.0)).friction(c.friction),
            Some(pusher),
        );
        self.world = world;
        self.links = links;
        self.pusher = pusher;
        self.steps = 0;
    }

    /// Runs one poke through the physics, then lets the rope settle.
    pub fn poke(&mut self, poke: Poke) {
        let (s, c) = poke.angle.sin_cos();
        let cfg = self.config.clone();
        if let Some(start) = cfg.free_start(&self.observe_vector(), poke.start, poke.angle) {
            let z = 2.0 * cfg.link_half_height + 0.001;
            let pusher = &mut self.world.bodies[self.pusher];
            pusher.set_translation(Vector::new(start[0], start[1], z), true);
            pusher.set_next_kinematic_translation(Vector::new(start[0], start[1], z));
            let step = cfg.drag_length / cfg.poke_substeps as f32;
            for k in 1..=cfg.poke_substeps {
                let d = step * k as f32;
                self.world.bodies[self.pusher].set_next_kinematic_translation(Vector::new(start[0] + d * c, start[1] + d * s, z));
                self.world.step();
            }
        }
        let pusher = &mut self.world.bodies[self.pusher];
        pusher.set_translation(Vector::from_array(PARKED), true);
        pusher.set_next_kinematic_translation(Vector::from_array(PARKED));
        for _ in 0..cfg.settle_substeps {
            self.world.step();
        }
        // Friction has stopped the rope by now; what motion is left is cleared, so the
        // positions (and the headings they imply) are the whole state, as `reset_to_state`
        // assumes.
        for &h in &self.links {
            let body = &mut self.world.bodies[h];
            body.set_linvel(Vector::ZERO, false);
            body.set_angvel(Vector::ZERO, false);
        }
    }
}

impl Env for RopeEnv {
    fn spec(&self) -> &EnvSpec {
        &self.spec
    }

    fn reset(&mut self, seed: u64) -> Observation {
        let (start, goal) = self.instance(seed);
        self.goal = goal;
        self.build(&start);
        self.observe()
    }

    fn step(&mut self, action: &[f32]) -> Result<Step, EnvError> {
        EnvError::check_vector("action", action, 3)?;
        self.poke(Poke::from_action(&self.config, action));
        self.steps += 1;
        let obs = self.observe();
        if let Some((index, &value)) = obs.observation.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(EnvError::NotFinite { what: "rope state after a poke", index, value });
        }
        Ok(Step::scored(self, obs, self.steps))
    }

    fn reset_to_state(&mut self, observation: &[f32], desired_goal: &[f32]) -> Result<Observation, EnvError> {
        let n = self.spec.obs_dim;
        EnvError::check_vector("observation", observation, n)?;
        EnvError::check_vector("desired goal", desired_goal, n)?;
        let c = &self.config;
        for i in 0..c.links - 1 {
            let d = (observation[2 * i + 2] - observation[2 * i]).hypot(observation[2 * i + 3] - observation[2 * i + 1]);
            if d > 1.5 * c.spacing || d < 0.5 * c.spacing {
                return Err(EnvError::InfeasibleState(format!("cylinders {i} and {} are {d:.3} m apart; the chain holds them {:.3} m apart", i + 1, c.spacing)));
            }
        }
        self.goal = desired_goal.to_vec();
        self.build(observation);
        Ok(self.observe())
    }

    fn observe(&self) -> Observation {
        let v = self.observe_vector();
        Observation { achieved_goal: v.clone(), observation: v, desired_goal: self.goal.clone() }
    }

    fn scene(&self) -> Scene {
        let identity = [0.0, 0.0, 0.0, 1.0];
        let c = &self.config;
        let mut bodies = vec![SceneBody {
            name: "table".into(),
            kind: BodyKind::Table,
            shape: SceneShape::Cuboid { half_extents: [0.5, 0.5, 0.02] },
            translation: [0.0, 0.0, -0.02],
            rotation: identity,
        }];
        for (i, p) in self.positions().into_iter().enumerate() {
            bodies.push(SceneBody {
                name: format!("rope/{i}"),
                kind: BodyKind::Object,
                shape: SceneShape::Cylinder { half_height: c.link_half_height, radius: c.link_radius },
                translation: [p[0], p[1], c.link_half_height],
                rotation: identity,
            });
        }
        // The goal configuration as markers, one per cylinder.
        let markers = self.goal.chunks(2).enumerate().map(|(i, g)| SceneMarker { name: format!("goal/{i}"), position: [g[0], g[1], c.link_half_height] }).collect();
        Scene { bodies, markers, bounds: [[-0.4, -0.4, 0.0], [0.4, 0.4, 0.05]] }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::goal_distance;

    #[test]
    fn dimensions_and_horizons() {
        let mut env = RopeEnv::new();
        let obs = env.reset(3);
        assert_eq!((obs.observation.len(), obs.desired_goal.len()), (30, 30));
        assert_eq!(env.spec().action_dim, 3);
        assert_eq!(env.spec().max_episode_steps, 25);
    }

    #[test]
    fn a_poke_moves_part_of_the_rope_and_the_rest_follows_or_stays() {
        let mut env = RopeEnv::new();
        let goal = env.reset(0).desired_goal;
        let straight = env.straight([0.0, 0.0], 0.0);
        env.reset_to_state(&straight, &goal).expect("feasible");
        // Push the end cylinder (x = +0.21) along +y.
        let end = env.positions()[14];
        env.poke(Poke { start: [end[0], end[1] - 0.03], angle: PI / 2.0 });
        let after = env.positions();
        assert!(after[14][1] > 0.04, "the poked end moved: {:?}", after[14]);
        assert!(after[13][1] > 0.01, "its neighbour followed: {:?}", after[13]);
        assert!(after[0][1].abs() < 0.01, "the far end stayed: {:?}", after[0]);
        for w in after.windows(2) {
            let d = (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]);
            assert!((d - 0.03).abs() < 0.005, "the chain holds together: {d}");
        }
    }

    #[test]
    fn goals_are_reachable_configurations_and_instances_repeat() {
        let mut env = RopeEnv::new();
        let a = env.reset(5);
        let b = env.reset(5);
        assert_eq!(a, b);
        assert!(goal_distance(&a.observation, &a.desired_goal) > 0.0, "the goal differs from the start");
        assert_ne!(env.reset(6).desired_goal, a.desired_goal);
    }

    #[test]
    fn a_thousand_random_pokes_keep_the_rope_whole_and_on_the_table() {
        let mut env = RopeEnv::new();
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        env.reset(1);
        for k in 0..1000 {
            if k % 25 == 0 {
                env.reset(k);
            }
            let a: Vec<f32> = (0..3).map(|_| rng.random_range(-1.0..1.0)).collect();
            let obs = env.step(&a).expect("a poke").obs;
            assert!(obs.observation.iter().all(|v| v.is_finite() && v.abs() < 0.9), "poke {k}: {:?}", obs.observation);
            for i in 0..14 {
                let d = (obs.observation[2 * i + 2] - obs.observation[2 * i]).hypot(obs.observation[2 * i + 3] - obs.observation[2 * i + 1]);
                assert!(d < 0.04, "poke {k}: links {i}, {} are {d} m apart", i + 1);
            }
            for &h in &env.links {
                let z = env.world.bodies[h].translation().z;
                assert!((z - env.config.link_half_height).abs() < 0.005, "poke {k}: a cylinder at z = {z}");
            }
        }
    }

    #[test]
    fn reset_to_state_rebuilds_the_chain_at_rest() {
        let mut env = RopeEnv::new();
        let obs = env.reset(2);
        env.step(&[0.1, 0.0, 0.5]).expect("poke");
        let mid = env.observe();
        let mut other = RopeEnv::new();
        let back = other.reset_to_state(&mid.observation, &obs.desired_goal).expect("feasible");
        assert_eq!(back.observation, mid.observation);
        // Stepping on from there follows the original closely.
        let x = env.step(&[0.0, 0.1, -0.3]).expect("poke").obs;
        let y = other.step(&[0.0, 0.1, -0.3]).expect("poke").obs;
        assert!(goal_distance(&x.observation, &y.observation) < 0.02, "{}", goal_distance(&x.observation, &y.observation));
        let mut broken = mid.observation.clone();
        broken[4] += 0.2;
        assert!(matches!(other.reset_to_state(&broken, &obs.desired_goal), Err(EnvError::InfeasibleState(_))));
        assert!(matches!(other.step(&[0.0; 2]), Err(EnvError::WrongDimension { .. })));
    }

    #[test]
    fn a_poke_starting_inside_the_rope_begins_behind_it() {
        let env = RopeEnv::new();
        let c = env.config();
        let rope = env.straight([0.0, 0.0], 0.0);
        let free = [0.0, 0.1];
        assert_eq!(c.free_start(&rope, free, 0.0), Some(free), "a free start stays");
        // On a cylinder, poking along -y: the start moves back along +y until the pusher fits.
        let start = c.free_start(&rope, [0.0, 0.0], -PI / 2.0).expect("room behind");
        assert!(start[1] >= c.link_radius + c.pusher_radius && start[1] < 0.03 && start[0].abs() < 1e-6, "{start:?}");
        // Along the rope there is no room within 5 cm.
        assert_eq!(c.free_start(&rope, [0.0, 0.0], 0.0), None);
    }

    #[test]
    fn actions_and_pokes_round_trip() {
        let c = RopeConfig::default();
        let p = Poke::from_action(&c, &[0.5, -0.25, 0.75]);
        let a = p.to_action(&c);
        assert!((a[0] - 0.5).abs() < 1e-6 && (a[1] + 0.25).abs() < 1e-6 && (a[2] - 0.75).abs() < 1e-6, "{a:?}");
    }
}
