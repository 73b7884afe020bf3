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

    /// Articulated parts (the kitchen's knobs, switch, cabinets and microwave door), one colour
    /// each, in the parts' order: a categorical set that avoids the walls' yellow, the goal's red,
    /// the gripper's blue and the object's orange.
    pub const PARTS: [[u8; 3]; 10] = [
        [0x17, 0xbe, 0xcf],
        [0x2c, 0xa0, 0x2c],
        [0x94, 0x67, 0xbd],
        [0x8c, 0x56, 0x4b],
        [0xbc, 0xbd, 0x22],
        [0x7f, 0x7f, 0x7f],
        [0xf7, 0x81, 0xbf],
        [0x00, 0x6d, 0x5b],
        [0xa6, 0xcf, 0xe3],
        [0xb1, 0x59, 0x28],
    ];
    /// The colour of a body of `kind`.
    pub const fn body(kind: BodyKind) -> [u8; 3] {
        match kind {
            BodyKind::Wall => WALL,
            BodyKind::Table => TABLE,
            BodyKind::Gripper => GRIPPER,
            BodyKind::Object => OBJECT,
            BodyKind::Part(k) => PARTS[k as usize % PARTS.len()],
        }
    }
}

/// One entry of a scene's colour legend: what is drawn in a colour.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LegendEntry {
    /// What it is (`"walls"`, `"gripper"`, `"microwave"`).
    pub label: String,
    /// Its colour, sRGB.
    pub rgb: [u8; 3],
}

/// The colour legend of `scene`: one entry per colour its bodies are drawn in, in the order the
/// bodies first use it, then the goal marker. A part is named as the task names it (its body's
/// name without the trailing `/k` of its box); walls are "walls" when every wall body is named so
/// (the maze), "fixtures" otherwise (the kitchen's microwave body and burners).
pub fn legend(scene: &Scene) -> Vec<LegendEntry> {
    let walls_only = scene.bodies.iter().filter(|b| b.kind == BodyKind::Wall).all(|b| b.name.starts_with("wall"));
    let mut entries: Vec<LegendEntry> = Vec::new();
    for body in &scene.bodies {
        let label = match body.kind {
            BodyKind::Wall if walls_only => "walls".to_owned(),
            BodyKind::Wall => "fixtures".to_owned(),
            BodyKind::Table => "table".to_owned(),
            BodyKind::Gripper => "gripper".to_owned(),
            BodyKind::Object => "object".to_owned(),
            BodyKind::Part(_) => part_name(&body.name).to_owned(),
        };
        let rgb = palette::body(body.kind);
        if !entries.iter().any(|e| e.rgb == rgb && e.label == label) {
            entries.push(LegendEntry { label, rgb });
        }
    }
    if !scene.markers.is_empty() {
        entries.push(LegendEntry { label: "goal".into(), rgb: palette::GOAL });
    }
    entries
}

/// What an overlay drawn in a palette colour means, for legends: `None` for a colour that is not
/// one of the overlay colours. Faded variants (an overlay at half opacity) match their colour
/// within 3 levels per channel once unmultiplied.
pub fn overlay_meaning(rgb: [u8; 3]) -> Option<&'static str> {
    const MEANINGS: [([u8; 3], &str); 7] = [
        (palette::PATH, "trajectory"),
        (palette::START, "start, s_in"),
        (palette::SUBGOAL, "subgoals"),
        (palette::REACHED, "reached"),
        (palette::MISSED, "missed, subgoal-to-reached gap"),
        (palette::RUNNING, "rollout, candidate"),
        (palette::DG, "D_g subgoals"),
    ];
    MEANINGS.iter().find(|(c, _)| c.iter().zip(rgb).all(|(&a, b)| a.abs_diff(b) <= 3)).map(|&(_, name)| name)
}

/// The palette colour of an overlay meaning ([`overlay_meaning`]'s inverse), for legends drawn
/// from faded overlays.
pub fn palette_rgb_of(meaning: &str) -> Option<[u8; 3]> {
    [palette::PATH, palette::START, palette::SUBGOAL, palette::REACHED, palette::MISSED, palette::RUNNING, palette::DG].into_iter().find(|&c| overlay_meaning(c) == Some(meaning))
}

/// A part body's name without the index of its box: `"hinge cabinet/left/1"` is
/// `"hinge cabinet/left"`.
fn part_name(name: &str) -> &str {
    match name.rsplit_once('/') {
        Some((head, tail)) if !tail.is_empty() && tail.bytes().all(|b| b.is_ascii_digit()) => head,
        _ => name,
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
    fn the_legend_names_each_colour_once_and_each_kitchen_part_apart() {
        let maze = legend(&TaskKind::Maze.make().scene());
        let labels: Vec<&str> = maze.iter().map(|e| e.label.as_str()).collect();
        assert_eq!(labels, ["table", "walls", "gripper", "goal"], "{maze:?}");

        let kitchen = TaskKind::Kitchen.make().scene();
        let entries = legend(&kitchen);
        let labels: Vec<&str> = entries.iter().map(|e| e.label.as_str()).collect();
        for part in
            ["knob/0", "knob/3", "light switch", "slide cabinet", "hinge cabinet/left", "hinge cabinet/right", "microwave", "object", "fixtures", "table", "gripper", "goal"]
        {
            assert!(labels.contains(&part), "{part} missing from {labels:?}");
        }
        // Nine parts, nine colours, none of them a colour the other bodies or the goal use.
        let parts: Vec<[u8; 3]> = kitchen.bodies.iter().filter(|b| matches!(b.kind, BodyKind::Part(_))).map(|b| palette::body(b.kind)).collect();
        let distinct: std::collections::HashSet<[u8; 3]> = parts.iter().copied().collect();
        assert_eq!(distinct.len(), 9);
        for other in [palette::WALL, palette::TABLE, palette::GRIPPER, palette::OBJECT, palette::GOAL] {
            assert!(!distinct.contains(&other), "{other:?}");
        }
        assert_eq!(part_name("knob/2/0"), "knob/2");
        assert_eq!(overlay_meaning(palette::DG), Some("D_g subgoals"));
        assert_eq!(overlay_meaning([0xfe, 0x79, 0xd9]), Some("trajectory"), "a faded path still reads as one");
        assert_eq!(overlay_meaning(palette::WALL), None);
        assert_eq!(part_name("light switch"), "light switch");
    }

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
