//! A renderer-independent description of a task's bodies, for the workbench and recorders, and
//! where a task's goal-space vectors sit in it ([`goal_point`], [`goal_chain`]).

use crate::TaskKind;

/// The shape of one body, in its local frame (metres).
#[derive(Clone, Debug, PartialEq)]
pub enum SceneShape {
    /// An axis-aligned box in the body frame with these half extents.
    Cuboid {
        /// Half extents along x, y, z.
        half_extents: [f32; 3],
    },
    /// A sphere.
    Ball {
        /// Radius.
        radius: f32,
    },
    /// A capsule along the local z axis.
    Capsule {
        /// Half the length of the segment between the two cap centres.
        half_height: f32,
        /// Radius.
        radius: f32,
    },
    /// A cylinder along the local z axis.
    Cylinder {
        /// Half height.
        half_height: f32,
        /// Radius.
        radius: f32,
    },
}

/// What a body is, so viewers can colour it consistently across tasks.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum BodyKind {
    /// The table or floor.
    Table,
    /// A static obstacle (maze walls).
    Wall,
    /// The robot's end effector.
    Gripper,
    /// A movable object.
    Object,
    /// An articulated part with its own colour and legend entry (the kitchen's knobs, doors and
    /// switch): the part's index, into [`crate::projection::palette::PARTS`].
    Part(u8),
}

/// One body of the scene.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneBody {
    /// A readable name (`"wall/3"`, `"gripper"`).
    pub name: String,
    /// What it is.
    pub kind: BodyKind,
    /// Its shape.
    pub shape: SceneShape,
    /// World position of the body frame.
    pub translation: [f32; 3],
    /// World orientation as a unit quaternion `[x, y, z, w]`.
    pub rotation: [f32; 4],
}

/// A point of interest that is not a body (the desired goal).
#[derive(Clone, Debug, PartialEq)]
pub struct SceneMarker {
    /// A readable name (`"goal"`).
    pub name: String,
    /// World position.
    pub position: [f32; 3],
}

/// Every body and marker of a task at one instant. World frame: z up, metres.
#[derive(Clone, Debug, PartialEq)]
pub struct Scene {
    /// The bodies.
    pub bodies: Vec<SceneBody>,
    /// The markers.
    pub markers: Vec<SceneMarker>,
    /// World-space bounds `[min, max]` of the workspace, for fitting a camera.
    pub bounds: [[f32; 3]; 2],
}

/// A goal-space vector of `task` as one world point: the maze's and the table-top tasks' goals
/// are xyz, a `kitchen-easy` state starts with the grip point; a `kitchen` element goal is drawn
/// where its subtask is (`kitchen_point`); a rope configuration (xy pairs) at its centroid.
pub fn goal_point(task: TaskKind, v: &[f32]) -> [f32; 3] {
    if let Some(point) = kitchen_point(task, v) {
        return point;
    }
    match goal_chain(task, v) {
        Some(points) => {
            let n = points.len() as f32;
            [points.iter().map(|p| p[0]).sum::<f32>() / n, points.iter().map(|p| p[1]).sum::<f32>() / n, 0.01]
        }
        None => [0, 1, 2].map(|i| v.get(i).copied().unwrap_or(0.0)),
    }
}

/// A `kitchen` element goal (microwave, bottom burner) as the point of the last element it
/// moves past half way to its goal value (the subtask it asks for last), at that element's
/// handle bar or lever tip; the first element's when it moves none. `None` for other goals.
fn kitchen_point(task: TaskKind, v: &[f32]) -> Option<[f32; 3]> {
    let config = task.element_goals().filter(|c| v.len() == c.goal_dim())?;
    let points = config.element_points(v);
    let moved = |k: usize| {
        let goal = config.task_elements[k].goal[0];
        goal != 0.0 && config.element_value(v, k) / goal > 0.5
    };
    let k = (0..config.task_elements.len()).rev().find(|&k| moved(k)).unwrap_or(0);
    points.get(k).map(|(_, p)| *p)
}

/// A rope configuration as its chain of points: `rope-free`'s xy pairs, or the anchored
/// `rope`'s hinge angles laid out from its anchor (`RopeConfig::chain_of_angles`); `None` for
/// the other tasks' goals.
pub fn goal_chain(task: TaskKind, v: &[f32]) -> Option<Vec<[f32; 3]>> {
    static ANCHORED: std::sync::OnceLock<crate::rope::RopeConfig> = std::sync::OnceLock::new();
    match task {
        TaskKind::RopeFree => v.len().is_multiple_of(2).then(|| v.chunks(2).map(|p| [p[0], p[1], 0.01]).collect()),
        TaskKind::Rope => {
            let rope = ANCHORED.get_or_init(crate::rope::RopeConfig::anchored);
            // A goal (the hinge angles) or an observation (positions first).
            if v.len() == rope.goal_dim() {
                rope.chain_of_angles(v).map(|(points, _)| points.into_iter().map(|p| [p[0], p[1], 0.01]).collect())
            } else {
                Some(v.chunks(2).take(rope.links).map(|p| [p[0], p[1], 0.01]).collect())
            }
        }
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn point_goals_are_points_rope_configurations_chains_and_kitchen_elements_their_parts() {
        assert_eq!(goal_point(TaskKind::Pick, &[0.1, 0.2, 0.3]), [0.1, 0.2, 0.3]);
        assert!(goal_chain(TaskKind::Pick, &[0.1, 0.2, 0.3]).is_none());
        let rope: Vec<f32> = (0..15).flat_map(|i| [i as f32 * 0.03, 0.1]).collect();
        let points = goal_chain(TaskKind::RopeFree, &rope).expect("a chain");
        assert_eq!(points.len(), 15);
        assert_eq!(points[14], [14.0 * 0.03, 0.1, 0.01]);
        let c = goal_point(TaskKind::RopeFree, &rope);
        assert!((c[0] - 0.21).abs() < 1e-6 && (c[1] - 0.1).abs() < 1e-6, "the centroid: {c:?}");
        // A kitchen-easy state has as many values as a rope configuration; it is the grip point.
        assert!(goal_chain(TaskKind::KitchenEasy, &rope).is_none());
        assert_eq!(goal_point(TaskKind::KitchenEasy, &rope), [0.0, 0.1, 0.03]);
        // A kitchen element subgoal sits at the subtask it asks for last.
        let config = TaskKind::Kitchen.kitchen_config().expect("the kitchen");
        let points = config.element_points(&[-0.75, -0.88]);
        assert_eq!(goal_point(TaskKind::Kitchen, &[-0.75, 0.0]), config.element_points(&[-0.75, 0.0])[0].1, "the microwave");
        assert_eq!(goal_point(TaskKind::Kitchen, &[-0.75, -0.88]), points[1].1, "the burner, after the microwave");
        assert_eq!(goal_point(TaskKind::Kitchen, &[0.0, 0.0]), config.element_points(&[0.0, 0.0])[0].1);
        // The anchored rope's hinge angles are laid out from its anchor: straight, 15 cylinders
        // 3 cm apart along +x from (-0.21, 0).
        let straight = goal_chain(TaskKind::Rope, &[0.0; 14]).expect("a chain");
        assert_eq!(straight.len(), 15);
        assert!(straight.iter().enumerate().all(|(i, p)| (p[0] - (-0.21 + 0.03 * i as f32)).abs() < 1e-5 && p[1].abs() < 1e-6), "{straight:?}");
        let bent = goal_chain(TaskKind::Rope, &[0.1; 14]).expect("a chain");
        assert!(bent[14][1] > 0.1, "bending every hinge by +0.1 rad curls the rope to +y: {:?}", bent[14]);
    }
}
