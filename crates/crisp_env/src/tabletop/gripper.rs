//! The two-finger gripper of the table-top tasks.
//!
//! The palm is a kinematic body moved at the end effector (the authors' Fetch arm is likewise
//! position-controlled there). Each finger is a **dynamic** body on a joint to the palm that
//! slides along y, closed and opened by the joint's position motor whose force is capped
//! ([`GripperConfig::finger_force`]). A block is held only by what the physics gives: the two
//! fingers press on its sides with that force and friction carries its weight. No grasp aid.
//!
//! Like a real parallel gripper, the fingers are linked so that they stay symmetric about the
//! palm: a spring-damper on the fingers' midpoint ([`Gripper::center`], equal forces on both
//! fingers, so it never changes the squeeze). Without it, two saturated motors leave a held block
//! free to slide sideways with the fingers.

use rapier3d::parry::bounding_volume::{Aabb, BoundingVolume};
use rapier3d::prelude::*;

/// Dimensions and strengths of the gripper. Metres, kilograms, newtons.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GripperConfig {
    /// Half extents of one finger pad (x depth, y thickness, z height).
    pub finger_half_extents: [f32; 3],
    /// Half extents of the palm box above the fingers.
    pub palm_half_extents: [f32; 3],
    /// Widest opening between the inner faces of the fingers.
    pub max_opening: f32,
    /// The most force each finger motor exerts (N): the grip force on a held block.
    pub finger_force: f32,
    /// Motor stiffness (N/m) and damping (N s/m) of the finger position servo.
    pub finger_stiffness: f32,
    /// See `finger_stiffness`.
    pub finger_damping: f32,
    /// Mass of one finger (kg).
    pub finger_mass: f32,
    /// Friction coefficient of the finger pads.
    pub finger_friction: f32,
    /// Gap kept between the finger bottoms and the table at the lowest gripper position.
    pub table_clearance: f32,
    /// Each finger hangs from the palm on a stiff spring along x and z whose force is capped
    /// (N/m, N s/m, N): the fingers follow the palm closely in free motion, but pressing a block
    /// into the table or a bin wall never pushes harder than `mount_force`, so nothing tunnels.
    pub mount_stiffness: f32,
    /// See `mount_stiffness`.
    pub mount_damping: f32,
    /// See `mount_stiffness`; also caps the symmetry linkage.
    pub mount_force: f32,
    /// Stiffness (N/m) and damping (N s/m) of the linkage that keeps the fingers symmetric.
    pub linkage_stiffness: f32,
    /// See `linkage_stiffness`.
    pub linkage_damping: f32,
}

impl Default for GripperConfig {
    fn default() -> Self {
        Self {
            finger_half_extents: [0.015, 0.006, 0.035],
            palm_half_extents: [0.02, 0.08, 0.01],
            max_opening: 0.12,
            finger_force: 15.0,
            finger_stiffness: 2000.0,
            finger_damping: 40.0,
            finger_mass: 0.2,
            finger_friction: 1.5,
            table_clearance: 0.002,
            mount_stiffness: 20_000.0,
            mount_damping: 250.0,
            mount_force: 40.0,
            linkage_stiffness: 20_000.0,
            linkage_damping: 200.0,
        }
    }
}

impl GripperConfig {
    /// Lowest height of the grip point (the point between the finger centres) above the table.
    pub fn min_height(&self) -> f32 {
        self.finger_half_extents[2] + self.table_clearance
    }

    /// Distance along y from the grip point to a finger's centre at opening `width`.
    pub fn finger_offset(&self, width: f32) -> f32 {
        0.5 * width + self.finger_half_extents[1]
    }

    /// Height of the palm centre above the grip point.
    pub fn palm_offset(&self) -> f32 {
        self.finger_half_extents[2] + self.palm_half_extents[2]
    }

    /// The box around [`GripperConfig::swept_shape`] at opening `width`, in the grip point's
    /// frame, without building the shape.
    pub fn swept_local_aabb(&self, width: f32) -> Aabb {
        let [fx, fy, fz] = self.finger_half_extents;
        let [px, py, pz] = self.palm_half_extents;
        let (off, palm) = (self.finger_offset(width), self.palm_offset());
        let (x, y) = (px.max(fx), py.max(off + fy));
        Aabb::new(Vector::new(-x, -y, (palm - pz).min(-fz)), Vector::new(x, y, (palm + pz).max(fz)))
    }

    /// The shape swept against fixed scenery when the gripper moves: palm and both fingers at
    /// opening `width`, in the grip point's frame.
    pub fn swept_shape(&self, width: f32) -> SharedShape {
        let [fx, fy, fz] = self.finger_half_extents;
        let [px, py, pz] = self.palm_half_extents;
        let off = self.finger_offset(width);
        SharedShape::compound(vec![
            (Pose::from_translation(Vector::new(0.0, 0.0, self.palm_offset())), SharedShape::cuboid(px, py, pz)),
            (Pose::from_translation(Vector::new(0.0, off, 0.0)), SharedShape::cuboid(fx, fy, fz)),
            (Pose::from_translation(Vector::new(0.0, -off, 0.0)), SharedShape::cuboid(fx, fy, fz)),
        ])
    }
}

/// The gripper's bodies inside a physics world.
#[derive(Clone, Copy, Debug)]
pub struct Gripper {
    /// The kinematic palm; its body origin is the grip point.
    pub palm: RigidBodyHandle,
    /// The finger on the +y side, then the one on the -y side.
    pub fingers: [RigidBodyHandle; 2],
    /// The prismatic joints of the two fingers.
    pub joints: [ImpulseJointHandle; 2],
    /// The opening the motors drive to now.
    pub commanded: f32,
}

impl Gripper {
    /// Builds the gripper with its grip point at `at`, fingers `width` apart moving at
    /// `width_rate` (m/s, positive opening) and the whole gripper moving at `velocity`.
    pub fn insert(world: &mut PhysicsWorld, config: &GripperConfig, at: Vector, width: f32, width_rate: f32, velocity: Vector) -> Self {
        let [fx, fy, fz] = config.finger_half_extents;
        // The palm has no collider in the physics world: a kinematic body pushes with unbounded
        // force and could crush a tilted block into the table. Only the force-capped fingers
        // touch objects; the palm still stops at fixtures (it is part of `swept_shape`).
        let palm = world.insert_body(RigidBodyBuilder::kinematic_position_based().translation(at));
        let finger_volume = 8.0 * fx * fy * fz;
        let mut fingers = [palm; 2];
        let mut joints = [ImpulseJointHandle::invalid(); 2];
        for (i, side) in [1.0f32, -1.0].into_iter().enumerate() {
            let offset = side * config.finger_offset(width);
            let (finger, _) = world.insert(
                RigidBodyBuilder::dynamic().translation(at + Vector::new(0.0, offset, 0.0)).linvel(velocity + Vector::new(0.0, side * 0.5 * width_rate, 0.0)).gravity_scale(0.0),
                ColliderBuilder::cuboid(fx, fy, fz).density(config.finger_mass / finger_volume).friction(config.finger_friction),
            );
            let (lo, hi) = (config.finger_offset(0.0), config.finger_offset(config.max_opening));
            let grip = side * config.finger_offset(width);
            let (wk, wd, wf) = (config.mount_stiffness, config.mount_damping, config.mount_force);
            let joint = GenericJointBuilder::new(JointAxesMask::ANG_AXES)
                .local_anchor1(Vector::ZERO)
                .local_anchor2(Vector::ZERO)
                .limits(JointAxis::LinY, if side > 0.0 { [lo, hi] } else { [-hi, -lo] })
                .motor_model(JointAxis::LinY, MotorModel::ForceBased)
                .motor_position(JointAxis::LinY, grip, config.finger_stiffness, config.finger_damping)
                .motor_max_force(JointAxis::LinY, config.finger_force)
                .motor_model(JointAxis::LinX, MotorModel::ForceBased)
                .motor_position(JointAxis::LinX, 0.0, wk, wd)
                .motor_max_force(JointAxis::LinX, wf)
                .motor_model(JointAxis::LinZ, MotorModel::ForceBased)
                .motor_position(JointAxis::LinZ, 0.0, wk, wd)
                .motor_max_force(JointAxis::LinZ, wf);
            joints[i] = world.insert_impulse_joint(palm, finger, joint);
            fingers[i] = finger;
        }
        Self { palm, fingers, joints, commanded: width }
    }

    /// The palm and both fingers as scene bodies, for viewers.
    pub fn scene_bodies(&self, world: &PhysicsWorld, config: &GripperConfig) -> Vec<crate::SceneBody> {
        use crate::{BodyKind, SceneBody, SceneShape};
        let identity = [0.0, 0.0, 0.0, 1.0];
        let palm = world.bodies[self.palm].translation();
        let mut bodies = vec![SceneBody {
            name: "gripper/palm".into(),
            kind: BodyKind::Gripper,
            shape: SceneShape::Cuboid { half_extents: config.palm_half_extents },
            translation: (palm + Vector::new(0.0, 0.0, config.palm_offset())).to_array(),
            rotation: identity,
        }];
        for (finger, name) in self.fingers.iter().zip(["gripper/finger+y", "gripper/finger-y"]) {
            bodies.push(SceneBody {
                name: name.into(),
                kind: BodyKind::Gripper,
                shape: SceneShape::Cuboid { half_extents: config.finger_half_extents },
                translation: world.bodies[*finger].translation().to_array(),
                rotation: identity,
            });
        }
        bodies
    }

    /// The grip point (world).
    pub fn position(&self, world: &PhysicsWorld) -> Vector {
        world.bodies[self.palm].translation()
    }

    /// Opening between the inner faces of the fingers, and its rate of change (m/s).
    pub fn opening(&self, world: &PhysicsWorld, config: &GripperConfig) -> (f32, f32) {
        let [left, right] = self.fingers.map(|f| &world.bodies[f]);
        let width = left.translation().y - right.translation().y - 2.0 * config.finger_half_extents[1];
        (width, left.linvel().y - right.linvel().y)
    }

    /// The linkage: pulls the fingers' midpoint back to the palm's centre line along y. Call
    /// before every physics substep (it replaces the fingers' user forces).
    pub fn center(&self, world: &mut PhysicsWorld, config: &GripperConfig) {
        let palm = &world.bodies[self.palm];
        let (palm_y, palm_vy) = (palm.translation().y, palm.linvel().y);
        let [left, right] = self.fingers.map(|f| &world.bodies[f]);
        let offset = 0.5 * (left.translation().y + right.translation().y) - palm_y;
        let rate = 0.5 * (left.linvel().y + right.linvel().y) - palm_vy;
        let force = (-config.linkage_stiffness * offset - config.linkage_damping * rate).clamp(-config.mount_force, config.mount_force);
        for finger in self.fingers {
            let body = &mut world.bodies[finger];
            body.reset_forces(false);
            body.add_force(Vector::new(0.0, 0.5 * force, 0.0), true);
        }
    }

    /// Sets the opening the finger motors drive to (clamped to `[0, max_opening]`). Touches the
    /// joints (which makes rapier rebuild its joint graph) only when the target changes.
    pub fn command_opening(&mut self, world: &mut PhysicsWorld, config: &GripperConfig, width: f32) {
        let width = width.clamp(0.0, config.max_opening);
        if width == self.commanded {
            return;
        }
        self.commanded = width;
        let target = config.finger_offset(width);
        for (joint, side) in self.joints.into_iter().zip([1.0, -1.0]) {
            if let Some(joint) = world.impulse_joints.get_mut(joint, true) {
                joint.data.set_motor_position(JointAxis::LinY, side * target, config.finger_stiffness, config.finger_damping);
            }
        }
    }
}

/// How far (m) beyond the box of a sweep a fixture must stay for the sweep to skip the character
/// controller: ten times the controller's 1 mm offset.
const SWEEP_MARGIN: f32 = 0.01;

/// How a gripper task moves its grip point: the end-effector action of every gripper task
/// (table-top, kitchen), with the sweep against fixed scenery and the workspace bounds.
///
/// Each action moves the grip point exactly `d` over `substeps` physics substeps. Its velocity
/// blends from the last step's (part of the observation) to this step's mean along
/// `v(s) = v0 + (v1 - v0) (4s - 3s^2)`, `s` in [0, 1]: it integrates to the commanded offset
/// and ends at `v1`, so a reversal does not jerk a held object out of the fingers in one
/// substep, and no hidden state is left for `reset_to_state` to miss. An axis stopped by the
/// workspace bounds or a fixture loses its carried-over velocity.
pub struct Drive {
    /// The fixed scenery alone, for the gripper's sweeps and overlap checks: a world of fixed
    /// colliders stepped once, so its query structures are filled and never change.
    pub scenery: PhysicsWorld,
    sweeps: bool,
    /// The box around each fixed collider of `scenery`.
    scenery_boxes: Vec<Aabb>,
    controller: rapier3d::control::KinematicCharacterController,
    /// The grip point stays inside `[min, max]`.
    pub min: Vector,
    /// See `min`.
    pub max: Vector,
}

impl Drive {
    /// A drive that stops at `scenery` (fixed colliders, world coordinates) inside
    /// `[min, max]`.
    pub fn new(scenery: Vec<ColliderBuilder>, min: Vector, max: Vector) -> Self {
        use rapier3d::control::{CharacterLength, KinematicCharacterController};
        let controller = KinematicCharacterController {
            up: Vector::Z,
            offset: CharacterLength::Absolute(0.001),
            slide: true,
            autostep: None,
            snap_to_ground: None,
            max_slope_climb_angle: std::f32::consts::FRAC_PI_2,
            min_slope_slide_angle: std::f32::consts::FRAC_PI_2,
            ..KinematicCharacterController::default()
        };
        let sweeps = !scenery.is_empty();
        let mut world = PhysicsWorld::new();
        let fixed = world.insert_body(RigidBodyBuilder::fixed());
        for collider in scenery {
            world.insert_collider(collider, Some(fixed));
        }
        world.step();
        let scenery_boxes = world.colliders.iter().map(|(_, c)| c.compute_aabb()).collect();
        Self { scenery: world, sweeps, scenery_boxes, controller, min, max }
    }

    /// One action: moves the grip point by `d` from velocity `velocity` over `substeps`
    /// substeps of `dt`. Returns the grip point's mean velocity over the step.
    #[allow(clippy::too_many_arguments)]
    pub fn step(&self, world: &mut PhysicsWorld, gripper: &Gripper, config: &GripperConfig, velocity: Vector, d: Vector, substeps: usize, dt: f32) -> Vector {
        let duration = substeps as f32 * dt;
        let mut v0_t = velocity * duration;
        let n = substeps as f32;
        let profile = |s: f32| 2.0 * s * s - s * s * s;
        let before = gripper.position(world);
        for k in 0..substeps {
            let (s0, s1) = (k as f32 / n, (k + 1) as f32 / n);
            let wanted = v0_t * (s1 - s0) + (d - v0_t) * (profile(s1) - profile(s0));
            let moved = self.move_grip(world, gripper, config, wanted, dt);
            for axis in 0..3 {
                if (moved[axis] - wanted[axis]).abs() > 1e-7 {
                    v0_t[axis] = 0.0;
                }
            }
            gripper.center(world, config);
            world.step();
        }
        (gripper.position(world) - before) / duration
    }

    /// One action of `d` under the task's motion: tracked through the spring `transition`
    /// ([`Drive::track`]) or, with none, exactly `d` ([`Drive::step`]). Returns the grip point's
    /// velocity to observe.
    #[allow(clippy::too_many_arguments)]
    pub fn act(
        &self,
        world: &mut PhysicsWorld,
        gripper: &Gripper,
        config: &GripperConfig,
        transition: Option<&crate::motion::Transition>,
        velocity: Vector,
        d: Vector,
        substeps: usize,
        dt: f32,
    ) -> Vector {
        match transition {
            // The target is `d` from where the step begins; the grip point tracks it.
            Some(transition) => self.track(world, gripper, config, transition, velocity, d, substeps),
            // The grip point moves exactly `d` this step.
            None => self.step(world, gripper, config, velocity, d, substeps, dt),
        }
    }

    /// One action under tracking motion ([`crate::motion::Motion::Tracking`]): the target is `d`
    /// from where the step begins, and on each of `substeps` substeps the grip point moves as
    /// the spring `transition` says from its velocity, stopped by the scenery and the bounds (a
    /// stopped axis loses its velocity). Returns the grip point's velocity at the step's end.
    #[allow(clippy::too_many_arguments)]
    pub fn track(
        &self,
        world: &mut PhysicsWorld,
        gripper: &Gripper,
        config: &GripperConfig,
        transition: &crate::motion::Transition,
        velocity: Vector,
        d: Vector,
        substeps: usize,
    ) -> Vector {
        let dt = world.integration_parameters.dt;
        let target = gripper.position(world) + d;
        let mut v = velocity.to_array();
        for _ in 0..substeps {
            let p = gripper.position(world).to_array();
            let t = target.to_array();
            let mut wanted = [0.0f32; 3];
            let mut next_v = [0.0f32; 3];
            for axis in 0..3 {
                (wanted[axis], next_v[axis]) = transition.advance(p[axis] - t[axis], v[axis]);
            }
            let wanted = Vector::from_array(wanted);
            let moved = self.move_grip(world, gripper, config, wanted, dt);
            for axis in 0..3 {
                v[axis] = if transition.stopped(wanted[axis], moved[axis], wanted.length()) { 0.0 } else { next_v[axis] };
            }
            gripper.center(world, config);
            world.step();
        }
        Vector::from_array(v)
    }

    /// Moves the grip point by `delta` over one substep: stopped by the scenery (the swept
    /// palm and fingers) and kept inside the bounds. Returns the displacement made.
    fn move_grip(&self, world: &mut PhysicsWorld, gripper: &Gripper, config: &GripperConfig, delta: Vector, dt: f32) -> Vector {
        let pose = *world.bodies[gripper.palm].position();
        let mut movement = delta;
        if self.sweeps {
            let (opening, _) = gripper.opening(world, config);
            movement = if self.clear_of_scenery(config, opening, &pose, delta) {
                // What the character controller returns when nothing is within reach of the
                // sweep: the whole move, or none below its 1e-5 m threshold.
                if delta.length() > crate::motion::CONTROLLER_THRESHOLD { Vector::ZERO + delta } else { Vector::ZERO }
            } else {
                let shape = config.swept_shape(opening);
                let queries = self.scenery.query_pipeline();
                self.controller.move_shape(dt, &queries, &*shape, &pose, delta, |_| {}).translation
            };
        }
        let next = (pose.translation + movement).clamp(self.min, self.max);
        world.bodies[gripper.palm].set_next_kinematic_translation(next);
        next - pose.translation
    }

    /// Whether the box around the gripper's sweep from `pose` by `delta` at opening `width`,
    /// grown by [`SWEEP_MARGIN`], misses the box of every fixture. The character controller
    /// then finds nothing to stop at (its shape cast reports hits within its 1 mm offset, its
    /// depenetration looks within the same offset of the shape), so a move can skip it.
    fn clear_of_scenery(&self, config: &GripperConfig, width: f32, pose: &Pose, delta: Vector) -> bool {
        let local = config.swept_local_aabb(width);
        let start = local.transform_by(pose);
        let end = local.transform_by(&(Pose::from_translation(delta) * *pose));
        let swept = start.merged(&end).loosened(SWEEP_MARGIN);
        !self.scenery_boxes.iter().any(|b| b.intersects(&swept))
    }

    /// Whether the gripper (palm and fingers at opening `width`) with its grip point at `at`
    /// intersects the scenery.
    pub fn gripper_overlaps_scenery(&self, config: &GripperConfig, at: Vector, width: f32) -> bool {
        let shape = config.swept_shape(width);
        self.scenery.intersect_shape(Pose::from_translation(at), &*shape, QueryFilter::default()).next().is_some()
    }

    /// Whether any of `body`'s colliders intersects the scenery.
    pub fn overlaps_scenery(&self, world: &PhysicsWorld, body: RigidBodyHandle) -> bool {
        let body = &world.bodies[body];
        body.colliders().iter().any(|&handle| {
            let collider = &world.colliders[handle];
            let pose = *body.position() * *collider.position_wrt_parent().unwrap_or(&Pose::IDENTITY);
            self.scenery.intersect_shape(pose, collider.shape(), QueryFilter::default()).next().is_some()
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_swept_box_is_the_swept_shapes_box() {
        let config = GripperConfig::default();
        for width in [0.0, 0.013, 0.05, config.max_opening] {
            let ours = config.swept_local_aabb(width);
            let shapes = config.swept_shape(width).compute_local_aabb();
            assert!((ours.mins - shapes.mins).abs().max_element() < 1e-6 && (ours.maxs - shapes.maxs).abs().max_element() < 1e-6, "{width}: {ours:?} against {shapes:?}");
        }
    }

    #[test]
    fn a_sweep_far_from_the_scenery_skips_the_controller_and_one_near_it_does_not() {
        let config = GripperConfig::default();
        // A wall 1 cm thick at x = 0.3, from the table up.
        let wall = ColliderBuilder::cuboid(0.005, 0.5, 0.2).translation(Vector::new(0.3, 0.0, 0.2));
        let drive = Drive::new(vec![wall], Vector::splat(-1.0), Vector::splat(1.0));
        let at = |x: f32| Pose::from_translation(Vector::new(x, 0.0, 0.1));
        let step = Vector::new(0.002, 0.0, 0.0);
        assert!(drive.clear_of_scenery(&config, 0.05, &at(0.0), step));
        // Within the margin of the wall's face: the controller decides.
        let half = config.swept_local_aabb(0.05).maxs.x;
        assert!(!drive.clear_of_scenery(&config, 0.05, &at(0.295 - half - 0.5 * SWEEP_MARGIN), step));
        // The controller, asked, agrees far away: the whole move.
        let shape = config.swept_shape(0.05);
        let queries = drive.scenery.query_pipeline();
        let moved = drive.controller.move_shape(0.002, &queries, &*shape, &at(0.0), step, |_| {}).translation;
        assert_eq!(moved, Vector::ZERO + step);
        let tiny = Vector::new(5e-6, 0.0, 0.0);
        assert_eq!(drive.controller.move_shape(0.002, &queries, &*shape, &at(0.0), tiny, |_| {}).translation, Vector::ZERO);
    }
}
