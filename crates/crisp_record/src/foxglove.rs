//! Foxglove's well-known scene messages (`foxglove.SceneUpdate` and the primitives it holds), as
//! serde types with JSON schemas, and a task's scene, a PIP parse and a curriculum built from
//! them, so that Foxglove's 3-D panel draws an MCAP export. Field names follow Foxglove's
//! message definitions; world frame `"world"`, metres, z up (the scene's own frame).

use crisp_env::projection::palette;
use crisp_env::{Scene, SceneShape, TaskKind, goal_point};
use schemars::JsonSchema;
use serde::Serialize;

/// The frame every entity is in.
pub const FRAME: &str = "world";

/// A time (`foxglove` `time`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, JsonSchema)]
pub struct Timestamp {
    /// Seconds.
    pub sec: u32,
    /// Nanoseconds.
    pub nsec: u32,
}

/// A duration; zero keeps an entity until it is replaced.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, JsonSchema)]
pub struct Duration {
    /// Seconds.
    pub sec: i32,
    /// Nanoseconds.
    pub nsec: u32,
}

/// `foxglove.Vector3`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, JsonSchema)]
pub struct Vector3 {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
}

/// `foxglove.Point3`.
pub type Point3 = Vector3;

/// `foxglove.Quaternion`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, JsonSchema)]
pub struct Quaternion {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
    /// w.
    pub w: f64,
}

impl Default for Quaternion {
    fn default() -> Self {
        Self { x: 0.0, y: 0.0, z: 0.0, w: 1.0 }
    }
}

/// `foxglove.Pose`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, JsonSchema)]
pub struct Pose {
    /// Position.
    pub position: Vector3,
    /// Orientation.
    pub orientation: Quaternion,
}

/// `foxglove.Color`, each channel in `0..=1`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, JsonSchema)]
pub struct Color {
    /// Red.
    pub r: f64,
    /// Green.
    pub g: f64,
    /// Blue.
    pub b: f64,
    /// Alpha.
    pub a: f64,
}

impl Color {
    /// An sRGB byte colour with alpha `a`.
    pub fn rgb(c: [u8; 3], a: f64) -> Self {
        Self { r: f64::from(c[0]) / 255.0, g: f64::from(c[1]) / 255.0, b: f64::from(c[2]) / 255.0, a }
    }
}

/// `foxglove.CubePrimitive`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, JsonSchema)]
pub struct CubePrimitive {
    /// Centre and orientation.
    pub pose: Pose,
    /// Size along each axis.
    pub size: Vector3,
    /// Colour.
    pub color: Color,
}

/// `foxglove.SpherePrimitive`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, JsonSchema)]
pub struct SpherePrimitive {
    /// Centre and orientation.
    pub pose: Pose,
    /// Diameter along each axis.
    pub size: Vector3,
    /// Colour.
    pub color: Color,
}

/// `foxglove.CylinderPrimitive` (its flat faces perpendicular to z).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, JsonSchema)]
pub struct CylinderPrimitive {
    /// Centre and orientation.
    pub pose: Pose,
    /// Size of its bounding box.
    pub size: Vector3,
    /// Bottom face's scale, `0..=1`.
    pub bottom_scale: f64,
    /// Top face's scale, `0..=1`.
    pub top_scale: f64,
    /// Colour.
    pub color: Color,
}

/// `foxglove.LinePrimitive`.
#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
pub struct LinePrimitive {
    /// 0: a line strip, 1: a loop, 2: a list of segments.
    #[serde(rename = "type")]
    pub kind: u8,
    /// Origin of the points.
    pub pose: Pose,
    /// Width, in pixels when `scale_invariant`.
    pub thickness: f64,
    /// Whether `thickness` is in pixels.
    pub scale_invariant: bool,
    /// The points.
    pub points: Vec<Point3>,
    /// One colour for the whole line.
    pub color: Color,
    /// Per-point colours (empty: `color`).
    pub colors: Vec<Color>,
    /// Indices into `points` (empty: all in order).
    pub indices: Vec<u32>,
}

/// `foxglove.KeyValuePair`.
#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
pub struct KeyValuePair {
    /// Key.
    pub key: String,
    /// Value.
    pub value: String,
}

/// `foxglove.SceneEntity`: the primitive kinds we draw; the others stay empty.
#[derive(Clone, Debug, Default, PartialEq, Serialize, JsonSchema)]
pub struct SceneEntity {
    /// When.
    pub timestamp: Timestamp,
    /// The frame its primitives are in.
    pub frame_id: String,
    /// Replaces an earlier entity of the same id on the topic.
    pub id: String,
    /// How long it shows (zero: until replaced).
    pub lifetime: Duration,
    /// Whether it follows `frame_id` as that frame moves.
    pub frame_locked: bool,
    /// What it is, for the panel's list.
    pub metadata: Vec<KeyValuePair>,
    /// Arrows (none).
    pub arrows: Vec<serde_json::Value>,
    /// Boxes.
    pub cubes: Vec<CubePrimitive>,
    /// Spheres.
    pub spheres: Vec<SpherePrimitive>,
    /// Cylinders.
    pub cylinders: Vec<CylinderPrimitive>,
    /// Lines.
    pub lines: Vec<LinePrimitive>,
    /// Triangles (none).
    pub triangles: Vec<serde_json::Value>,
    /// Texts (none).
    pub texts: Vec<serde_json::Value>,
    /// Models (none).
    pub models: Vec<serde_json::Value>,
}

/// `foxglove.SceneUpdate`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, JsonSchema)]
pub struct SceneUpdate {
    /// Entities to delete (none).
    pub deletions: Vec<serde_json::Value>,
    /// Entities to add or replace.
    pub entities: Vec<SceneEntity>,
}

/// The timestamp of epoch `epoch` (the exports' timeline: one second per epoch).
pub fn at_epoch(epoch: usize) -> Timestamp {
    Timestamp { sec: u32::try_from(epoch).unwrap_or(u32::MAX), nsec: 0 }
}

fn vector(p: [f32; 3]) -> Vector3 {
    Vector3 { x: f64::from(p[0]), y: f64::from(p[1]), z: f64::from(p[2]) }
}

fn entity(id: String, epoch: usize, what: &str) -> SceneEntity {
    SceneEntity { timestamp: at_epoch(epoch), frame_id: FRAME.to_owned(), id, metadata: vec![KeyValuePair { key: "what".into(), value: what.into() }], ..SceneEntity::default() }
}

/// A polyline through goal-space vectors of `task`, placed as the workbench places them.
pub fn path(task: TaskKind, points: &[Vec<f32>], color: Color, thickness: f64) -> LinePrimitive {
    LinePrimitive {
        kind: 0,
        pose: Pose::default(),
        thickness,
        scale_invariant: true,
        points: points.iter().map(|v| vector(goal_point(task, v))).collect(),
        color,
        colors: vec![],
        indices: vec![],
    }
}

/// Each goal-space vector of `task` that is a chain (the rope's configurations: `rope-free`'s
/// xy pairs, the anchored rope's hinge angles laid out from its anchor) as a line strip through
/// its links, as the workbench draws it; none for point goals.
pub fn chains(task: TaskKind, points: &[Vec<f32>], color: Color, thickness: f64) -> Vec<LinePrimitive> {
    points
        .iter()
        .filter_map(|v| crisp_env::goal_chain(task, v))
        .map(|chain| LinePrimitive {
            kind: 0,
            pose: Pose::default(),
            thickness,
            scale_invariant: true,
            points: chain.into_iter().map(vector).collect(),
            color,
            colors: vec![],
            indices: vec![],
        })
        .collect()
}

/// Spheres of `diameter` metres at goal-space vectors of `task`.
pub fn dots(task: TaskKind, points: &[Vec<f32>], color: Color, diameter: f64) -> Vec<SpherePrimitive> {
    points
        .iter()
        .map(|v| SpherePrimitive { pose: Pose { position: vector(goal_point(task, v)), ..Pose::default() }, size: Vector3 { x: diameter, y: diameter, z: diameter }, color })
        .collect()
}

/// Every body of `scene` as one entity each (`scene/<body name>`), in the panels' palette, and
/// the goal markers as red spheres.
pub fn scene_update(scene: &Scene, epoch: usize) -> SceneUpdate {
    let mut entities = Vec::with_capacity(scene.bodies.len() + 1);
    for body in &scene.bodies {
        let [x, y, z, w] = body.rotation.map(f64::from);
        let pose = Pose { position: vector(body.translation), orientation: Quaternion { x, y, z, w } };
        let color = Color::rgb(palette::body(body.kind), 1.0);
        let mut e = entity(format!("scene/{}", body.name), epoch, &format!("{:?}", body.kind).to_lowercase());
        match body.shape {
            SceneShape::Cuboid { half_extents: h } => e.cubes.push(CubePrimitive { pose, size: vector([2.0 * h[0], 2.0 * h[1], 2.0 * h[2]]), color }),
            SceneShape::Ball { radius } => {
                let d = 2.0 * f64::from(radius);
                e.spheres.push(SpherePrimitive { pose, size: Vector3 { x: d, y: d, z: d }, color });
            }
            SceneShape::Cylinder { half_height, radius } | SceneShape::Capsule { half_height, radius } => {
                let caps = if matches!(body.shape, SceneShape::Capsule { .. }) { radius } else { 0.0 };
                let size = vector([2.0 * radius, 2.0 * radius, 2.0 * (half_height + caps)]);
                e.cylinders.push(CylinderPrimitive { pose, size, bottom_scale: 1.0, top_scale: 1.0, color });
            }
        }
        entities.push(e);
    }
    let mut goal = entity("scene/goal".into(), epoch, "goal");
    let d = 2.0 * f64::from(crisp_env::projection::marker_radius(scene));
    for marker in &scene.markers {
        goal.spheres.push(SpherePrimitive {
            pose: Pose { position: vector(marker.position), ..Pose::default() },
            size: Vector3 { x: d, y: d, z: d },
            color: Color::rgb(palette::GOAL, 0.6),
        });
    }
    entities.push(goal);
    SceneUpdate { deletions: vec![], entities }
}

/// One entity per demo of a PIP parse (`pip/demo_<i>`): the demo's achieved-goal path, every
/// attempt's path (green reached, red missed) and the `D_g` subgoals (purple spheres).
pub fn pip_entity(task: TaskKind, epoch: usize, demo: usize, demo_path: &[Vec<f32>], parsed: &crisp::pip::Parsed) -> SceneEntity {
    use palette::{DG, MISSED, PATH, REACHED};
    let mut e = entity(format!("pip/demo_{demo}"), epoch, "PIP parse of one demo");
    e.lines.push(path(task, demo_path, Color::rgb(PATH, 1.0), 3.0));
    for a in &parsed.trace.attempts {
        e.lines.push(path(task, &a.path, Color::rgb(if a.reached { REACHED } else { MISSED }, 0.8), 1.5));
    }
    let subgoals: Vec<Vec<f32>> = parsed.transitions.iter().map(|t| t.subgoal.clone()).collect();
    e.spheres = dots(task, &subgoals, Color::rgb(DG, 1.0), 0.03);
    e.lines.extend(chains(task, &subgoals, Color::rgb(DG, 1.0), 2.0));
    e
}

/// The curriculum at one snapshot (`curriculum`): the subgoals the high level proposed (blue)
/// and where the primitive got (green), linked pairwise, and the `D_g` subgoals (purple).
pub fn curriculum_entity(task: TaskKind, snapshot: &crisp::trainer::CurriculumSnapshot) -> SceneEntity {
    let mut e = entity("curriculum".into(), snapshot.epoch, "curriculum snapshot");
    let proposed: Vec<Vec<f32>> = snapshot.proposed.iter().flat_map(|(_, p, _)| p.iter().cloned()).collect();
    let reached: Vec<Vec<f32>> = snapshot.proposed.iter().flat_map(|(_, _, r)| r.iter().cloned()).collect();
    e.spheres = dots(task, &proposed, Color::rgb(palette::SUBGOAL, 1.0), 0.025);
    e.spheres.extend(dots(task, &reached, Color::rgb(palette::REACHED, 1.0), 0.02));
    let d_g: Vec<Vec<f32>> = snapshot.d_g.iter().map(|(_, g)| g.clone()).collect();
    e.spheres.extend(dots(task, &d_g, Color::rgb(palette::DG, 0.7), 0.015));
    e.lines.extend(chains(task, &proposed, Color::rgb(palette::SUBGOAL, 0.8), 1.5));
    let pairs: Vec<Point3> = proposed.iter().zip(&reached).flat_map(|(p, r)| [vector(goal_point(task, p)), vector(goal_point(task, r))]).collect();
    if !pairs.is_empty() {
        e.lines.push(LinePrimitive {
            kind: 2,
            pose: Pose::default(),
            thickness: 1.0,
            scale_invariant: true,
            points: pairs,
            color: Color::rgb([0xa0, 0xa0, 0xa0], 0.8),
            colors: vec![],
            indices: vec![],
        });
    }
    e
}
