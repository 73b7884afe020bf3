//! Orthographic views of a [`Scene`]: which world axes a view shows, the order bodies are drawn
//! in, each body's footprint, and the palette. One home for the workbench's scene panels and for
//! the Python package's `render()`, so both draw a task the same way.

use crate::{BodyKind, Scene, SceneBody, SceneShape, TaskKind};

/// Which orthographic view of the scene.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Projection {
    /// Looking down: x right, y up.
    #[default]
    Top,
    /// Looking along +y: x right, z up.
    Front,
    /// Looking along -x: y right, z up.
    Side,
}

impl Projection {
    /// All views, in the order of the workbench's selector.
    pub const ALL: [Projection; 3] = [Projection::Top, Projection::Front, Projection::Side];

    /// The view's name.
    pub fn label(self) -> &'static str {
        match self {
            Projection::Top => "Top",
            Projection::Front => "Front",
            Projection::Side => "Side",
        }
    }

    /// The view a task reads best in: top-down for the maze and the rope, from the front for the
    /// table-top tasks and the kitchen (heights matter there).
    pub fn for_task(task: TaskKind) -> Self {
        if task.tabletop().is_some() || task.paper_task() == TaskKind::Kitchen { Projection::Front } else { Projection::Top }
    }

    /// The world axes shown right and up, and the one along the view.
    pub fn axes(self) -> (usize, usize, usize) {
        match self {
            Projection::Top => (0, 1, 2),
            Projection::Front => (0, 2, 1),
            Projection::Side => (1, 2, 0),
        }
    }

    /// Depth of a point: larger is nearer the viewer.
    pub fn depth(self, p: [f32; 3]) -> f32 {
        match self {
            Projection::Top => p[2],
            Projection::Front => -p[1],
            Projection::Side => p[0],
        }
    }

    /// A world point in the view's plane: `[right, up]`.
    pub fn plane(self, p: [f32; 3]) -> [f32; 2] {
        let (ax, ay, _) = self.axes();
        [p[ax], p[ay]]
    }

    /// The scene's bounds in the view's plane: `[[right_min, up_min], [right_max, up_max]]`.
    pub fn bounds(self, scene: &Scene) -> [[f32; 2]; 2] {
        let [lo, hi] = scene.bounds;
        [self.plane(lo), self.plane(hi)]
    }
}

/// A body's footprint in a view's plane (`[right, up]` world coordinates, metres).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Footprint {
    /// An axis-aligned rectangle.
    Rect {
        /// Lower corner.
        min: [f32; 2],
        /// Upper corner.
        max: [f32; 2],
    },
    /// A disc.
    Disc {
        /// Centre.
        center: [f32; 2],
        /// Radius.
        radius: f32,
    },
}

/// One body as a view draws it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Flat<'a> {
    /// The body.
    pub body: &'a SceneBody,
    /// Its footprint.
    pub footprint: Footprint,
    /// Whether it gets an outline (everything but the table).
    pub outlined: bool,
}

/// The bodies of `scene` in drawing order (far first, so nearer ones cover them), each with its
/// footprint in `projection`'s plane. Boxes are drawn axis-aligned, as the tasks' boxes are;
/// cylinders and capsules stand along z: discs from above, bars from the side.
pub fn flat_bodies(scene: &Scene, projection: Projection) -> Vec<Flat<'_>> {
    let mut bodies: Vec<&SceneBody> = scene.bodies.iter().collect();
    bodies.sort_by(|a, b| projection.depth(a.translation).total_cmp(&projection.depth(b.translation)));
    bodies
        .into_iter()
        .map(|body| {
            let c = body.translation;
            let boxed = |h: [f32; 3]| {
                let lo = projection.plane([c[0] - h[0], c[1] - h[1], c[2] - h[2]]);
                let hi = projection.plane([c[0] + h[0], c[1] + h[1], c[2] + h[2]]);
                Footprint::Rect { min: [lo[0].min(hi[0]), lo[1].min(hi[1])], max: [lo[0].max(hi[0]), lo[1].max(hi[1])] }
            };
            let disc = |radius: f32| Footprint::Disc { center: projection.plane(c), radius };
            let footprint = match body.shape {
                SceneShape::Cuboid { half_extents } => boxed(half_extents),
                SceneShape::Ball { radius } => disc(radius),
                SceneShape::Cylinder { radius, .. } | SceneShape::Capsule { radius, .. } if projection == Projection::Top => disc(radius),
                SceneShape::Cylinder { half_height, radius } => boxed([radius, radius, half_height]),
                SceneShape::Capsule { half_height, radius } => boxed([radius, radius, half_height + radius]),
            };
            Flat { body, footprint, outlined: body.kind != BodyKind::Table }
        })
        .collect()
}

/// The workbench's palette (the paper's curriculum figure: walls yellow, final goal red,
/// subgoals blue, trajectories pink), as sRGB bytes: the panels, the recordings and the videos
/// all draw with it.
pub mod palette {
    use crate::BodyKind;

    /// Walls.
    pub const WALL: [u8; 3] = [0xd8, 0xb4, 0x3c];
    /// The table.
    pub const TABLE: [u8; 3] = [0x2a, 0x2d, 0x33];
    /// The gripper.
    pub const GRIPPER: [u8; 3] = [0x4a, 0x9e, 0xff];
    /// Objects the gripper moves.
    pub const OBJECT: [u8; 3] = [0xe0, 0x8a, 0x3a];
    /// The final goal.
    pub const GOAL: [u8; 3] = [0xe8, 0x44, 0x44];
    /// The dark background of the scene panels.
    pub const BACKGROUND: [u8; 3] = [0x1b, 0x1b, 0x1b];
    /// Start positions.
    pub const START: [u8; 3] = [0x44, 0xc0, 0x6a];
    /// Demo trajectories.
    pub const PATH: [u8; 3] = [0xff, 0x7a, 0xd9];
    /// Subgoals the high level proposes.
    pub const SUBGOAL: [u8; 3] = [0x3c, 0x78, 0xff];
    /// Reached / success.
    pub const REACHED: [u8; 3] = [0x3c, 0xc8, 0x5a];
    /// Missed / failure.
    pub const MISSED: [u8; 3] = [0xe6, 0x46, 0x3c];
    /// A rollout still running; the candidate a PIP attempt aims at.
    pub const RUNNING: [u8; 3] = [0xf0, 0xa0, 0x28];
    /// `D_g` subgoals.
    pub const DG: [u8; 3] = [0x9a, 0x6c, 0xff];

    /// The colour of a body of `kind`.
    pub const fn body(kind: BodyKind) -> [u8; 3] {
        match kind {
            BodyKind::Wall => WALL,
            BodyKind::Table => TABLE,
            BodyKind::Gripper => GRIPPER,
            BodyKind::Object => OBJECT,
        }
    }
}

/// The radius (metres) a view draws the scene's goal markers with: one marker (a point goal) or
/// many (a rope configuration, drawn smaller).
pub fn marker_radius(scene: &Scene) -> f32 {
    if scene.markers.len() > 1 { 0.012 } else { 0.025 }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bodies_are_drawn_far_first_with_their_footprints() {
        let env = TaskKind::Pick.make();
        let scene = env.scene();
        let flat = flat_bodies(&scene, Projection::Front);
        assert_eq!(flat.len(), scene.bodies.len());
        let depths: Vec<f32> = flat.iter().map(|f| Projection::Front.depth(f.body.translation)).collect();
        assert!(depths.windows(2).all(|w| w[0] <= w[1]), "{depths:?}");
        for f in &flat {
            if let Footprint::Rect { min, max } = f.footprint {
                assert!(min[0] <= max[0] && min[1] <= max[1], "{}: {min:?} {max:?}", f.body.name);
            }
        }
        // Seen from above, a maze's walls are rectangles inside the maze's bounds.
        let maze = TaskKind::Maze.make().scene();
        let [lo, hi] = Projection::Top.bounds(&maze);
        for f in flat_bodies(&maze, Projection::Top) {
            if let Footprint::Rect { min, max } = f.footprint {
                assert!(min[0] >= lo[0] - 1e-4 && max[0] <= hi[0] + 1e-4 && min[1] >= lo[1] - 1e-4 && max[1] <= hi[1] + 1e-4, "{}", f.body.name);
            }
        }
    }

    #[test]
    fn each_task_has_its_view() {
        assert_eq!(Projection::for_task(TaskKind::Maze), Projection::Top);
        assert_eq!(Projection::for_task(TaskKind::Rope), Projection::Top);
        assert_eq!(Projection::for_task(TaskKind::PickEasy), Projection::Front);
        assert_eq!(Projection::for_task(TaskKind::Kitchen), Projection::Front);
        assert_eq!(Projection::Side.plane([1.0, 2.0, 3.0]), [2.0, 3.0]);
    }
}
