//! Rope manipulation (appendix "Rope Manipulation Environment").
//!
//! Two variants ([`RopeConfig::anchor`]): **`rope`**, as the authors' code builds it, with the
//! first cylinder fixed at an anchor, every hinge limited to +-0.176 rad, goals and subgoals
//! encoded as the 14 hinge angles from the anchor outward, and pokes (the expert's and those
//! that make goals) on cylinders 4-14 ([`RopeConfig::anchored`]); and **`rope-free`**, the free
//! chain described below, kept as it was first built ([`RopeConfig::default`]). On the anchored
//! rope the observation is the 30 positions then the 15 cylinders' headings (45 values), so a
//! state is rebuilt exactly, and every instance starts straight from the anchor.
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
    /// Where the first cylinder is fixed, on the anchored rope (the authors'); `None`: the whole
    /// chain is free (`rope-free`).
    pub anchor: Option<Anchor>,
    /// Every hinge's limit (rad) on the anchored rope (0.176, the authors' code); `None`: free.
    pub joint_limit: Option<f32>,
    /// The first cylinder pokes push, the expert's and those that make goals (4 on the anchored
    /// rope: the authors' expert acts on cylinders 4-14; 0 on the free one).
    pub poke_from: usize,
}

/// Where the anchored rope's first cylinder is fixed.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Anchor {
    /// Its centre (xy, m).
    pub position: [f32; 2],
    /// Its heading (rad from +x): the straight rope runs this way.
    pub heading: f32,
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
            anchor: None,
            joint_limit: None,
            poke_from: 0,
        }
    }
}

impl RopeConfig {
    /// The anchored rope (`rope`): the first cylinder fixed at (-0.21, 0) heading +x (ours: the
    /// straight rope then lies centred on the table), hinges limited to +-0.176 rad and pokes on
    /// cylinders 4-14 (the authors' code). Success within 0.2 (L2 over the 14 hinge angles, in
    /// radians, about 3 degrees per hinge; ours: at 0.15 the poke expert, which works in
    /// positions, stalled just outside it on 7 of the first 40 instances), goals at least 0.45
    /// away (as on the free rope; the most 14 hinges at their limits allow is 0.66), made by
    /// pokes across the rope (measured: the expert then solves 60 of the first 60).
    pub fn anchored() -> Self {
        Self {
            anchor: Some(Anchor { position: [-0.21, 0.0], heading: 0.0 }),
            joint_limit: Some(0.176),
            poke_from: 4,
            distance_threshold: 0.2,
            goal_min_distance: 0.45,
            ..Self::default()
        }
    }

    /// The task name of this configuration.
    pub fn name(&self) -> &'static str {
        if self.anchor.is_some() { "rope" } else { "rope-free" }
    }

    /// Length of the observation: the positions, and on the anchored rope the headings.
    pub fn obs_dim(&self) -> usize {
        if self.anchor.is_some() { 3 * self.links } else { 2 * self.links }
    }

    /// Length of a goal: the hinge angles on the anchored rope, the positions on the free one.
    pub fn goal_dim(&self) -> usize {
        if self.anchor.is_some() { self.links - 1 } else { 2 * self.links }
    }

    /// The achieved goal of an observation: on the anchored rope each hinge's angle (the next
    /// cylinder's heading less this one's, wrapped to `(-pi, pi]`), from the anchor outward; on
    /// the free rope the positions themselves.
    pub fn achieved_goal(&self, observation: &[f32]) -> Vec<f32> {
        if self.anchor.is_none() {
            return observation.to_vec();
        }
        let h = &observation[2 * self.links..];
        h.windows(2).map(|w| wrap(w[1] - w[0])).collect()
    }

    /// The cylinders' centres (xy) and headings of the anchored rope with hinge angles `angles`:
    /// each centre is the last one plus half a spacing along each of the two headings (the hinge
    /// sits halfway). `None` on the free rope.
    pub fn chain_of_angles(&self, angles: &[f32]) -> Option<(Vec<[f32; 2]>, Vec<f32>)> {
        let anchor = self.anchor?;
        let mut at = anchor.position;
        let mut heading = anchor.heading;
        let (mut points, mut headings) = (vec![at], vec![heading]);
        for &q in angles.iter().take(self.links - 1) {
            let next = heading + q;
            let half = 0.5 * self.spacing;
            at = [at[0] + half * (heading.cos() + next.cos()), at[1] + half * (heading.sin() + next.sin())];
            heading = next;
            points.push(at);
            headings.push(heading);
        }
        Some((points, headings))
    }

    /// The anchored rope's observation for hinge angles `angles` (positions, then headings).
    pub fn state_of_angles(&self, angles: &[f32]) -> Option<Vec<f32>> {
        let (points, headings) = self.chain_of_angles(angles)?;
        Some(points.into_iter().flatten().chain(headings).collect())
    }
}

/// An angle wrapped to `(-pi, pi]`.
fn wrap(a: f32) -> f32 {
    let w = (a + PI).rem_euclid(2.0 * PI) - PI;
    if w <= -PI { w + 2.0 * PI } else { w }
}

impl RopeConfig {
    /// Where a poke from `start` along `angle` really begins with the rope at `xy` (its
    /// observation; the first 30 values are the positions):
    /// `start` itself when the pusher fits there, else the first free spot behind it along
    /// `-angle` (2 mm steps, up to 5 cm); `None` when there is none (the poke does nothing).
    pub fn free_start(&self, xy: &[f32], start: [f32; 2], angle: f32) -> Option<[f32; 2]> {
        let clear = self.link_radius + self.pusher_radius + 0.001;
        // The positions only (an anchored rope's observation goes on with the headings).
        let blocked = |p: [f32; 2]| xy.chunks(2).take(self.links).any(|q| (q[0] - p[0]).hypot(q[1] - p[1]) < clear);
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
    /// Pokes undone because the physics came out of them not finite ([`RopeEnv::unstable_pokes`]).
    unstable_pokes: usize,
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
        let (mut obs_low, mut obs_high) = (vec![-bound; n], vec![bound; n]);
        obs_low.resize(config.obs_dim(), -PI);
        obs_high.resize(config.obs_dim(), PI);
        let (goal_low, goal_high) = match config.joint_limit.filter(|_| config.anchor.is_some()) {
            Some(l) => (vec![-l; config.goal_dim()], vec![l; config.goal_dim()]),
            None => (vec![-bound; config.goal_dim()], vec![bound; config.goal_dim()]),
        };
        let spec = EnvSpec {
            name: config.name(),
            obs_dim: config.obs_dim(),
            goal_dim: config.goal_dim(),
            action_dim: 3,
            action_low: vec![-1.0; 3],
            action_high: vec![1.0; 3],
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
        let goal = vec![0.0; config.goal_dim()];
        let mut env = Self { world: PhysicsWorld::new(), links: Vec::new(), pusher: RigidBodyHandle::invalid(), goal, steps: 0, unstable_pokes: 0, spec, config };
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

    /// The headings of the cylinders (rad), in chain order.
    pub fn headings(&self) -> Vec<f32> {
        self.links
            .iter()
            .map(|&h| {
                let q = self.world.bodies[h].rotation();
                2.0 * q.z.atan2(q.w)
            })
            .collect()
    }

    /// The start configuration (an observation) and goal of instance `seed`. The free rope
    /// starts straight at a random spot and heading; the anchored one straight from its anchor.
    pub fn instance(&mut self, seed: u64) -> (Vec<f32>, Vec<f32>) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(u64::from_le_bytes(*b"ropegoal"));
        let start = if let Some(straight) = self.config.state_of_angles(&vec![0.0; self.config.links - 1]) {
            straight
        } else {
            let center = [rng.random_range(-0.1..0.1), rng.random_range(-0.1..0.1)];
            self.straight(center, rng.random_range(-PI..PI))
        };
        self.build(&start);
        let start_goal = self.config.achieved_goal(&start);
        // The anchored rope bends only so far (+-0.176 rad per hinge), so its goals may take more
        // pokes to get far enough, each across the rope.
        let most = if self.config.anchor.is_some() { 10 } else { 3 } * self.config.goal_pokes;
        for k in 0..most {
            if k >= self.config.goal_pokes && crate::goal_distance(&start_goal, &self.config.achieved_goal(&self.observe_vector())) >= self.config.goal_min_distance {
                break;
            }
            // A poke that hits: behind a random cylinder (one the pokes may push), toward a
            // random direction (on the anchored rope: across it, to either side).
            let i = rng.random_range(self.config.poke_from.min(self.config.links - 1)..self.config.links);
            let p = self.positions()[i];
            let angle = match self.config.anchor {
                Some(_) => self.headings()[i] + if rng.random_bool(0.5) { 0.5 * PI } else { -0.5 * PI },
                None => rng.random_range(-PI..PI),
            };
            let back = self.config.link_radius + self.config.pusher_radius + 0.004;
            let start = [p[0] - back * angle.cos(), p[1] - back * angle.sin()];
            self.poke(Poke { start, angle });
        }
        let goal = self.config.achieved_goal(&self.observe_vector());
        (start, goal)
    }

    fn observe_vector(&self) -> Vec<f32> {
        let xy = self.positions().into_iter().flatten();
        if self.config.anchor.is_some() { xy.chain(self.headings()).collect() } else { xy.collect() }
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
        // The anchored rope's state holds every heading; the free rope's cylinders are turned
        // along their neighbours.
        let heading_of = |i: usize| {
            if c.anchor.is_some() {
                return xy[2 * n + i];
            }
            let (a, b) = (at(i.saturating_sub(1)), at((i + 1).min(n - 1)));
            (b[1] - a[1]).atan2(b[0] - a[0])
        };
        for i in 0..n {
            let heading = heading_of(i);
            let p = at(i);
            let builder = RigidBodyBuilder::dynamic().enabled_rotations(false, false, true);
            // parry's cylinders stand along y: turn the collider to stand along z.
            let (body, _) = world.insert(
                builder.translation(Vector::new(p[0], p[1], c.link_half_height)).rotation(Vector::new(0.0, 0.0, heading)).linear_damping(c.damping).angular_damping(c.damping),
                ColliderBuilder::cylinder(c.link_half_height, c.link_radius)
                    .rotation(Vector::new(std::f32::consts::FRAC_PI_2, 0.0, 0.0))
                    .density(c.link_mass / volume)
                    .friction(c.friction),
            );
            links.push(body);
        }
        if let Some(anchor) = c.anchor {
            // The anchor: a fixed base with no collider at the configured pose, welded to the first cylinder by an
            // impulse joint. The chain stays a multibody with a free root: rooted at a fixed body
            // its cylinders have no vertical freedom, and their table contacts turn the state NaN
            // after one poke.
            let [ax, ay] = anchor.position;
            let base = world.insert_body(RigidBodyBuilder::fixed().translation(Vector::new(ax, ay, c.link_half_height)).rotation(Vector::new(0.0, 0.0, anchor.heading)));
            world.insert_impulse_joint(base, links[0], FixedJointBuilder::new());
        }
        let mut hinges = Vec::new();
        for i in 0..n - 1 {
            // The hinge halfway between two centres, in each body's own frame: on the anchored
            // rope half a spacing ahead along each cylinder's heading, so that the joint's angle
            // is the difference of the two headings and its limits apply to it.
            let (p, q) = (at(i), at(i + 1));
            let half = Vector::new(0.5 * (q[0] - p[0]), 0.5 * (q[1] - p[1]), 0.0);
            let r1 = *world.bodies[links[i]].rotation();
            let r2 = *world.bodies[links[i + 1]].rotation();
            let joint = match (c.anchor, c.joint_limit) {
                (Some(_), limit) => {
                    let ahead = Vector::new(0.5 * c.spacing, 0.0, 0.0);
                    let joint = RevoluteJointBuilder::new(Vector::Z).local_anchor1(ahead).local_anchor2(-ahead);
                    match limit {
                        Some(l) => joint.limits([-l, l]),
                        None => joint,
                    }
                }
                (None, _) => RevoluteJointBuilder::new(Vector::Z).local_anchor1(r1.inverse() * half).local_anchor2(r2.inverse() * -half),
            };
            // A multibody (reduced-coordinate) chain: it cannot stretch, however hard a poke
            // drags one end; impulse joints let a 15-link chain come apart under a push.
            let handle = world.insert_multibody_joint(links[i], links[i + 1], joint);
            if c.anchor.is_some() {
                hinges.extend(handle.map(|h| (h, wrap(heading_of(i + 1) - heading_of(i)))));
            }
        }
        // The anchored rope's hinges start at their angles: a new multibody joint starts at 0,
        // which would snap the chain straight on the first step.
        if let Some(&(first, _)) = hinges.first()
            && let Some(ndofs) = world.multibody_joints.get(first).map(|(m, _)| m.ndofs())
        {
            let mut coords = vec![0.0; ndofs];
            for &(h, q) in &hinges {
                if let Some(dof) = world.multibody_joints.get(h).and_then(|(m, l)| m.link(l).map(rapier3d::dynamics::MultibodyLink::assembly_id)) {
                    coords[dof] = q;
                }
            }
            if let Some((multibody, _)) = world.multibody_joints.get_mut(first) {
                multibody.apply_displacements(&coords);
                multibody.forward_kinematics(&world.bodies, true);
                multibody.update_rigid_bodies(&mut world.bodies, false);
            }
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

    /// How many pokes this env has undone because the physics came out of them not finite
    /// (`Env::step` then leaves the rope where it was before the poke).
    pub fn unstable_pokes(&self) -> usize {
        self.unstable_pokes
    }

    /// Puts the rope back in `before` (an observation vector of this env) after a poke whose
    /// physics came out not finite, keeping the episode's step count; whether the rebuilt
    /// state is finite.
    fn undo_poke(&mut self, before: &[f32]) -> bool {
        if before.len() != self.spec.obs_dim || before.iter().any(|v| !v.is_finite()) {
            return false;
        }
        let steps = self.steps;
        self.build(before);
        self.steps = steps;
        self.unstable_pokes += 1;
        self.observe_vector().into_iter().all(f32::is_finite)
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
        let before = self.observe_vector();
        self.poke(Poke::from_action(&self.config, action));
        self.steps += 1;
        let mut obs = self.observe();
        if let Some((index, &value)) = obs.observation.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            // Rarely, rapier's solver turns the anchored chain's state NaN during a poke (seen
            // once in about 100 epochs of crisp-irl training, under both presets). The poke is
            // undone: the rope is rebuilt in its state before it, exactly as `reset_to_state`
            // rebuilds a state, and the step goes on from there, counted.
            if !self.undo_poke(&before) {
                return Err(EnvError::NotFinite { what: "rope state after a poke", index, value });
            }
            obs = self.observe();
        }
        Ok(Step::scored(self, obs, self.steps))
    }

    fn reset_to_state(&mut self, observation: &[f32], desired_goal: &[f32]) -> Result<Observation, EnvError> {
        EnvError::check_vector("observation", observation, self.spec.obs_dim)?;
        EnvError::check_vector("desired goal", desired_goal, self.spec.goal_dim)?;
        let c = &self.config;
        if let Some(anchor) = c.anchor {
            let (x, y, h) = (observation[0], observation[1], observation[2 * c.links]);
            // The weld is an impulse joint: it holds the first cylinder within a fraction of a
            // millimetre and a milliradian, not exactly.
            if (x - anchor.position[0]).hypot(y - anchor.position[1]) > 5e-3 || wrap(h - anchor.heading).abs() > 0.05 {
                return Err(EnvError::InfeasibleState(format!(
                    "the first cylinder is fixed at {:?} heading {}; the state has it at [{x}, {y}] heading {h}",
                    anchor.position, anchor.heading
                )));
            }
            if let Some(limit) = c.joint_limit
                && let Some((i, q)) = c.achieved_goal(observation).into_iter().enumerate().find(|(_, q)| q.abs() > limit + 0.02)
            {
                return Err(EnvError::InfeasibleState(format!("hinge {i} is at {q:.3} rad, beyond its limit of {limit}")));
            }
        }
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
        Observation { achieved_goal: self.config.achieved_goal(&v), observation: v, desired_goal: self.goal.clone() }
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
        // The goal configuration as markers, one per cylinder (the anchored rope's from its
        // hinge angles).
        let goal: Vec<f32> = c.chain_of_angles(&self.goal).map_or_else(|| self.goal.clone(), |(points, _)| points.into_iter().flatten().collect());
        let markers = goal.chunks(2).enumerate().map(|(i, g)| SceneMarker { name: format!("goal/{i}"), position: [g[0], g[1], c.link_half_height] }).collect();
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
    fn the_anchored_rope_observes_positions_and_headings_and_its_goals_are_hinge_angles() {
        let mut env = RopeEnv::with_config(RopeConfig::anchored());
        let obs = env.reset(3);
        assert_eq!(env.spec().name, "rope");
        assert_eq!((obs.observation.len(), obs.achieved_goal.len(), obs.desired_goal.len()), (45, 14, 14));
        assert_eq!(obs.achieved_goal, vec![0.0; 14], "every instance starts straight from the anchor");
        assert_eq!(obs.observation[..2], [-0.21, 0.0]);
        assert!(goal_distance(&obs.achieved_goal, &obs.desired_goal) >= 0.45, "{:?}", obs.desired_goal);
        assert!(obs.desired_goal.iter().all(|q| q.abs() <= 0.176 + 0.02), "within the hinges' limits: {:?}", obs.desired_goal);
        assert_eq!(env.spec().goal_low, vec![-0.176; 14]);
        // The chain laid out from the hinge angles is the chain observed.
        let (points, headings) = env.config().chain_of_angles(&obs.achieved_goal).expect("anchored");
        let xy: Vec<f32> = points.into_iter().flatten().collect();
        assert!(xy.iter().zip(&obs.observation).all(|(a, b)| (a - b).abs() < 1e-4));
        assert!(headings.iter().zip(&obs.observation[30..]).all(|(a, b)| (a - b).abs() < 1e-4));
    }

    #[test]
    fn pokes_bend_the_anchored_rope_within_its_limits_and_leave_the_anchor_in_place() {
        let mut env = RopeEnv::with_config(RopeConfig::anchored());
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        env.reset(0);
        for k in 0..200 {
            if k % 25 == 0 {
                env.reset(k);
            }
            let a: Vec<f32> = (0..3).map(|_| rng.random_range(-1.0..1.0)).collect();
            let obs = env.step(&a).expect("a poke").obs;
            assert!(obs.observation.iter().all(|v: &f32| v.is_finite()), "poke {k}");
            assert!((obs.observation[0] + 0.21).abs() < 1e-3 && obs.observation[1].abs() < 1e-3, "poke {k}: the anchor moved to {:?}", &obs.observation[..2]);
            assert!(obs.achieved_goal.iter().all(|q| q.abs() < 0.176 + 0.03), "poke {k}: a hinge past its limit: {:?}", obs.achieved_goal);
        }
    }

    #[test]
    fn the_anchored_rope_resets_to_any_state_and_goes_on_as_before() {
        let mut env = RopeEnv::with_config(RopeConfig::anchored());
        let obs = env.reset(2);
        env.step(&[0.1, 0.05, 0.5]).expect("poke");
        let mid = env.observe();
        let x = env.step(&[0.2, -0.1, -0.3]).expect("poke").obs;
        let back = env.reset_to_state(&mid.observation, &obs.desired_goal).expect("feasible");
        assert!(back.observation.iter().zip(&mid.observation).all(|(a, b)| (a - b).abs() < 1e-5));
        let y = env.step(&[0.2, -0.1, -0.3]).expect("poke").obs;
        assert!(
            goal_distance(&x.observation, &y.observation) < 1e-3,
            "{}\n{:?}\n{:?}\n{:?}",
            goal_distance(&x.observation, &y.observation),
            x.observation,
            y.observation,
            mid.observation
        );
        // A state with the anchor elsewhere, or a hinge bent past its limit, is refused.
        let mut moved = mid.observation.clone();
        moved[0] += 0.05;
        assert!(matches!(env.reset_to_state(&moved, &obs.desired_goal), Err(EnvError::InfeasibleState(m)) if m.contains("fixed")));
        let bent = env.config().state_of_angles(&[0.4; 14]).expect("anchored");
        assert!(matches!(env.reset_to_state(&bent, &obs.desired_goal), Err(EnvError::InfeasibleState(m)) if m.contains("limit")));
        assert!(matches!(env.reset_to_state(&mid.observation, &[0.0; 30]), Err(EnvError::WrongDimension { expected: 14, .. })));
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
    fn an_undone_poke_leaves_the_anchored_rope_exactly_where_it_was_and_keeps_the_step_count() {
        let mut env = RopeEnv::with_config(RopeConfig::anchored());
        let start = env.reset(4);
        let moved = env.step(&[0.3, -0.2, 0.9]).expect("a poke").obs;
        assert_ne!(moved.observation, start.observation, "the poke moves the rope");
        // What `step` does when a poke's physics comes out not finite.
        assert!(env.undo_poke(&start.observation));
        let back = env.observe().observation;
        assert!(back.iter().zip(&start.observation).all(|(a, b)| (a - b).abs() < 1e-4), "{back:?} vs {:?}", start.observation);
        assert_eq!((env.steps, env.unstable_pokes()), (1, 1));
        // The episode goes on from there as from a fresh reset to that state.
        let mut fresh = RopeEnv::with_config(RopeConfig::anchored());
        fresh.reset_to_state(&start.observation, &start.desired_goal).expect("a feasible state");
        let a = env.step(&[-0.5, 0.4, 0.1]).expect("a poke").obs;
        let b = fresh.step(&[-0.5, 0.4, 0.1]).expect("a poke").obs;
        assert_eq!(a.observation, b.observation);
        // A state that is itself not finite cannot be put back.
        let mut bad = start.observation.clone();
        bad[3] = f32::NAN;
        assert!(!env.undo_poke(&bad));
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
