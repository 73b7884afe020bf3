//! A renderer-independent description of a task's bodies, for the workbench and recorders.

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
