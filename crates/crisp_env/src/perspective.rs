//! A perspective view of a [`Scene`]: an orbiting camera, and the bodies in two forms.
//! Renderer-independent; tests read both.
//! - [`mesh`]: every body as flat-shaded triangles in world coordinates, with
//!   [`OrbitCamera::clip_matrix`], for a renderer with a depth buffer. The desktop workbench
//!   draws it with wgpu inside egui (a paint callback, `app/src/scene_gpu.rs`).
//! - [`faces`]: each body's visible faces as shaded polygons in normalized device coordinates,
//!   sorted far to near (the painter's algorithm), for a renderer without one: the workbench on
//!   the web (egui over WebGL) and in the snapshot tests fills these polygons.
//!
//! Both shade a face alike ([`shade`]).
//!
//! The painter's algorithm sorts whole faces by the depth of their centre, which is exact for the
//! separated boxes, cylinders and spheres of our tasks and can misorder two faces that
//! interpenetrate. Table-like bodies (the floor, the counter, the back wall) lie under or behind
//! everything else, so they are drawn first whatever their depth.

use crate::{BodyKind, Scene, SceneShape, projection::palette};

/// A camera orbiting `target` on a sphere of radius `distance`. World frame: z up.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct OrbitCamera {
    /// The point looked at.
    pub target: [f32; 3],
    /// Angle around z from +x to the eye's direction (radians).
    pub yaw: f32,
    /// Elevation of the eye above the xy plane (radians), within `±MAX_PITCH`.
    pub pitch: f32,
    /// Distance from the target to the eye (metres).
    pub distance: f32,
    /// Vertical field of view (radians).
    pub fov_y: f32,
}

/// The steepest the camera may look (radians): short of straight down, where the up vector
/// degenerates.
pub const MAX_PITCH: f32 = 1.5;

/// Points nearer the eye than this (metres) are not drawn.
pub const NEAR: f32 = 0.01;

/// Points farther from the eye than this (metres) are clipped by [`OrbitCamera::clip_matrix`]:
/// twice the farthest zoom.
pub const FAR: f32 = 100.0;

/// The key light's direction (toward the light), from above and the front-left.
pub const LIGHT: [f32; 3] = [0.35, -0.55, 0.75];

impl OrbitCamera {
    /// A camera that frames `scene`'s bounds from the front-left, 35 degrees up.
    pub fn for_scene(scene: &Scene) -> Self {
        let [lo, hi] = scene.bounds;
        let target = [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), 0.5 * (lo[2] + hi[2])];
        let radius = 0.5 * ((hi[0] - lo[0]).powi(2) + (hi[1] - lo[1]).powi(2) + (hi[2] - lo[2]).powi(2)).sqrt();
        let fov_y = 45f32.to_radians();
        Self { target, yaw: -2.0, pitch: 35f32.to_radians(), distance: (radius / (0.5 * fov_y).sin()).max(0.1), fov_y }
    }

    /// The eye's position.
    pub fn eye(&self) -> [f32; 3] {
        let (cp, sp) = (self.pitch.cos(), self.pitch.sin());
        let t = self.target;
        [t[0] + self.distance * cp * self.yaw.cos(), t[1] + self.distance * cp * self.yaw.sin(), t[2] + self.distance * sp]
    }

    /// The camera's right, up and forward unit vectors.
    fn basis(&self) -> ([f32; 3], [f32; 3], [f32; 3]) {
        let forward = normalize(sub(self.target, self.eye()));
        let right = normalize(cross(forward, [0.0, 0.0, 1.0]));
        let up = cross(right, forward);
        (right, up, forward)
    }

    /// Turns the camera: `dyaw` around z, `dpitch` up (clamped to `±MAX_PITCH`).
    pub fn orbit(&mut self, dyaw: f32, dpitch: f32) {
        self.yaw += dyaw;
        self.pitch = (self.pitch + dpitch).clamp(-MAX_PITCH, MAX_PITCH);
    }

    /// Moves the target by `dx` and `dy` along the view's right and up, as fractions of the
    /// distance (a drag of the whole view's height moves it about one view height).
    pub fn pan(&mut self, dx: f32, dy: f32) {
        let (right, up, _) = self.basis();
        let d = self.distance;
        for i in 0..3 {
            self.target[i] += d * (dx * right[i] + dy * up[i]);
        }
    }

    /// Moves the eye toward the target by `factor` (> 1 nearer), kept within 0.05-50 m.
    pub fn zoom(&mut self, factor: f32) {
        if factor.is_finite() && factor > 0.0 {
            self.distance = (self.distance / factor).clamp(0.05, 50.0);
        }
    }

    /// A world point in normalized device coordinates (`[-1, 1]` across the view, y up) for a
    /// view `aspect` (width / height) wide, with its depth along the view (metres); `None`
    /// behind the eye.
    pub fn project(&self, p: [f32; 3], aspect: f32) -> Option<([f32; 2], f32)> {
        let (right, up, forward) = self.basis();
        let v = sub(p, self.eye());
        let z = dot(v, forward);
        if z < NEAR {
            return None;
        }
        let t = (0.5 * self.fov_y).tan();
        Some(([dot(v, right) / (z * t * aspect.max(1e-6)), dot(v, up) / (z * t)], z))
    }

    /// The matrix (column-major: `m[column][row]`) that takes a world point `[x, y, z, 1]` to
    /// clip coordinates for a view `aspect` wide: after the division by `w`, x and y are
    /// [`Self::project`]'s, and z runs from 0 at [`NEAR`] to 1 at [`FAR`] (wgpu's depth range).
    pub fn clip_matrix(&self, aspect: f32) -> [[f32; 4]; 4] {
        let (right, up, forward) = self.basis();
        let eye = self.eye();
        let t = (0.5 * self.fov_y).tan();
        let sx = 1.0 / (t * aspect.max(1e-6));
        let sy = 1.0 / t;
        let a = FAR / (FAR - NEAR);
        let b = -NEAR * FAR / (FAR - NEAR);
        // Rows: x' = sx (right . (p - eye)), y' = sy (up . (p - eye)), z' = a f + b, w' = f with
        // f = forward . (p - eye).
        let rows = [
            [sx * right[0], sx * right[1], sx * right[2], -sx * dot(right, eye)],
            [sy * up[0], sy * up[1], sy * up[2], -sy * dot(up, eye)],
            [a * forward[0], a * forward[1], a * forward[2], -a * dot(forward, eye) + b],
            [forward[0], forward[1], forward[2], -dot(forward, eye)],
        ];
        std::array::from_fn(|c| std::array::from_fn(|r| rows[r][c]))
    }

    /// The view's forward unit vector (from the eye to the target).
    pub fn forward(&self) -> [f32; 3] {
        self.basis().2
    }

    /// How many pixels a metre at `depth` spans in a view `height` pixels tall.
    pub fn pixels_per_metre(&self, depth: f32, height: f32) -> f32 {
        0.5 * height / (depth.max(NEAR) * (0.5 * self.fov_y).tan())
    }
}

/// One visible face of a body, ready to fill.
#[derive(Clone, Debug, PartialEq)]
pub struct Face {
    /// Its corners in normalized device coordinates, in order around the face.
    pub points: Vec<[f32; 2]>,
    /// The depth of its centre along the view (metres).
    pub depth: f32,
    /// Its shaded colour, sRGB.
    pub rgb: [u8; 3],
    /// The body's index in [`Scene::bodies`].
    pub body: usize,
}

/// How bright a face with outward unit normal `n` is, seen along `forward`: an ambient 0.42, up
/// to 0.43 from the key light [`LIGHT`], and up to 0.15 from the eye. The wgpu renderer's
/// fragment shader (`app/src/scene_gpu.wgsl`) computes the same.
pub fn shade(n: [f32; 3], forward: [f32; 3]) -> f32 {
    0.42 + 0.43 * dot(n, light()).max(0.0) + 0.15 * (-dot(n, forward)).max(0.0)
}

/// [`LIGHT`] as a unit vector, as [`shade`] and the wgpu renderer's uniforms use it.
pub fn light() -> [f32; 3] {
    normalize(LIGHT)
}

/// One corner of a [`SceneMesh`] triangle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MeshVertex {
    /// World position (metres).
    pub position: [f32; 3],
    /// The face's outward unit normal (flat shading: every corner of a face has its normal).
    pub normal: [f32; 3],
    /// The body's colour, sRGB.
    pub rgb: [u8; 3],
}

/// A scene's bodies as triangles: `indices` in threes into `vertices`, counter-clockwise seen
/// from outside.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SceneMesh {
    /// The corners, each face's own (flat shading).
    pub vertices: Vec<MeshVertex>,
    /// Three per triangle.
    pub indices: Vec<u32>,
}

/// Every face of every body of `scene`, as flat-shaded triangles (fans over each face's corners)
/// in world coordinates. Unlike [`faces`], nothing is culled or sorted: a depth buffer does that.
pub fn mesh(scene: &Scene) -> SceneMesh {
    let mut out = SceneMesh::default();
    for body in &scene.bodies {
        let rgb = palette::body(body.kind);
        for (corners, normal) in polygons(&body.shape) {
            let normal = rotate(body.rotation, normal);
            let first = u32::try_from(out.vertices.len()).unwrap_or(u32::MAX);
            out.vertices.extend(corners.iter().map(|&c| MeshVertex { position: add(rotate(body.rotation, c), body.translation), normal, rgb }));
            for k in 1..corners.len().saturating_sub(1) as u32 {
                out.indices.extend([first, first + k, first + k + 1]);
            }
        }
    }
    out
}

/// The faces of `scene` that face `camera`, shaded, in drawing order: table-like bodies first,
/// then the rest far to near. Faces with a corner behind the eye are left out.
pub fn faces(scene: &Scene, camera: &OrbitCamera, aspect: f32) -> Vec<Face> {
    let eye = camera.eye();
    let (_, _, forward) = camera.basis();
    let mut out: Vec<(bool, Face)> = Vec::new();
    for (index, body) in scene.bodies.iter().enumerate() {
        let base = palette::body(body.kind);
        for (corners, normal) in polygons(&body.shape) {
            let world: Vec<[f32; 3]> = corners.iter().map(|&c| add(rotate(body.rotation, c), body.translation)).collect();
            let n = rotate(body.rotation, normal);
            let centre = world.iter().fold([0.0; 3], |a, &p| add(a, p)).map(|v| v / world.len() as f32);
            if dot(n, sub(eye, centre)) <= 0.0 {
                continue;
            }
            let projected: Option<Vec<([f32; 2], f32)>> = world.iter().map(|&p| camera.project(p, aspect)).collect();
            let Some(projected) = projected else { continue };
            let Some((_, depth)) = camera.project(centre, aspect) else { continue };
            let intensity = shade(n, forward);
            let rgb = base.map(|c| (f32::from(c) * intensity).round().clamp(0.0, 255.0) as u8);
            out.push((body.kind == BodyKind::Table, Face { points: projected.into_iter().map(|(q, _)| q).collect(), depth, rgb, body: index }));
        }
    }
    // Table-like bodies first, then far to near.
    out.sort_by(|(ta, a), (tb, b)| tb.cmp(ta).then(b.depth.total_cmp(&a.depth)));
    out.into_iter().map(|(_, f)| f).collect()
}

/// Segments around a cylinder, a capsule or a sphere's rings.
const SIDES: usize = 16;

/// A shape's faces in its body frame: corners (in order, counter-clockwise seen from outside)
/// and the outward normal.
fn polygons(shape: &SceneShape) -> Vec<(Vec<[f32; 3]>, [f32; 3])> {
    match *shape {
        SceneShape::Cuboid { half_extents: [x, y, z] } => {
            let c = |sx: f32, sy: f32, sz: f32| [sx * x, sy * y, sz * z];
            vec![
                (vec![c(1.0, -1.0, -1.0), c(1.0, 1.0, -1.0), c(1.0, 1.0, 1.0), c(1.0, -1.0, 1.0)], [1.0, 0.0, 0.0]),
                (vec![c(-1.0, -1.0, -1.0), c(-1.0, -1.0, 1.0), c(-1.0, 1.0, 1.0), c(-1.0, 1.0, -1.0)], [-1.0, 0.0, 0.0]),
                (vec![c(-1.0, 1.0, -1.0), c(-1.0, 1.0, 1.0), c(1.0, 1.0, 1.0), c(1.0, 1.0, -1.0)], [0.0, 1.0, 0.0]),
                (vec![c(-1.0, -1.0, -1.0), c(1.0, -1.0, -1.0), c(1.0, -1.0, 1.0), c(-1.0, -1.0, 1.0)], [0.0, -1.0, 0.0]),
                (vec![c(-1.0, -1.0, 1.0), c(1.0, -1.0, 1.0), c(1.0, 1.0, 1.0), c(-1.0, 1.0, 1.0)], [0.0, 0.0, 1.0]),
                (vec![c(-1.0, -1.0, -1.0), c(-1.0, 1.0, -1.0), c(1.0, 1.0, -1.0), c(1.0, -1.0, -1.0)], [0.0, 0.0, -1.0]),
            ]
        }
        SceneShape::Cylinder { half_height, radius } => prism(half_height, radius),
        SceneShape::Capsule { half_height, radius } => prism(half_height + radius, radius),
        SceneShape::Ball { radius } => sphere(radius),
    }
}

/// A `SIDES`-sided prism along z: the sides and both caps.
fn prism(half_height: f32, radius: f32) -> Vec<(Vec<[f32; 3]>, [f32; 3])> {
    let ring = |k: usize| {
        let a = std::f32::consts::TAU * k as f32 / SIDES as f32;
        (a.cos(), a.sin())
    };
    let mut out = Vec::with_capacity(SIDES + 2);
    for k in 0..SIDES {
        let ((c0, s0), (c1, s1)) = (ring(k), ring(k + 1));
        // The side's normal points out through its middle.
        let a = std::f32::consts::PI * (2 * k + 1) as f32 / SIDES as f32;
        let mid = [a.cos(), a.sin(), 0.0];
        out.push((
            vec![
                [radius * c0, radius * s0, -half_height],
                [radius * c1, radius * s1, -half_height],
                [radius * c1, radius * s1, half_height],
                [radius * c0, radius * s0, half_height],
            ],
            mid,
        ));
    }
    out.push(((0..SIDES).map(ring).map(|(c, s)| [radius * c, radius * s, half_height]).collect(), [0.0, 0.0, 1.0]));
    out.push(((0..SIDES).rev().map(ring).map(|(c, s)| [radius * c, radius * s, -half_height]).collect(), [0.0, 0.0, -1.0]));
    out
}

/// A sphere as `SIDES` x `SIDES / 2` latitude-longitude quads.
fn sphere(radius: f32) -> Vec<(Vec<[f32; 3]>, [f32; 3])> {
    let rings = SIDES / 2;
    let point = |i: usize, k: usize| {
        let theta = std::f32::consts::PI * i as f32 / rings as f32 - std::f32::consts::FRAC_PI_2;
        let phi = std::f32::consts::TAU * k as f32 / SIDES as f32;
        [theta.cos() * phi.cos(), theta.cos() * phi.sin(), theta.sin()]
    };
    let mut out = Vec::with_capacity(SIDES * rings);
    for i in 0..rings {
        for k in 0..SIDES {
            let corners = [point(i, k), point(i, k + 1), point(i + 1, k + 1), point(i + 1, k)];
            let normal = normalize(corners.iter().fold([0.0; 3], |a, &p| add(a, p)));
            out.push((corners.iter().map(|p| p.map(|v| v * radius)).collect(), normal));
        }
    }
    out
}

fn add(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

fn sub(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn dot(a: [f32; 3], b: [f32; 3]) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn cross(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

fn normalize(a: [f32; 3]) -> [f32; 3] {
    let n = dot(a, a).sqrt();
    if n > 0.0 { a.map(|v| v / n) } else { a }
}

/// `v` rotated by the unit quaternion `q = [x, y, z, w]`.
fn rotate(q: [f32; 4], v: [f32; 3]) -> [f32; 3] {
    let u = [q[0], q[1], q[2]];
    let w = q[3];
    let t = cross(u, v).map(|c| 2.0 * c);
    add(add(v, t.map(|c| w * c)), cross(u, t))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{SceneBody, TaskKind};

    fn one_box() -> Scene {
        Scene {
            bodies: vec![SceneBody {
                name: "box".into(),
                kind: BodyKind::Object,
                shape: SceneShape::Cuboid { half_extents: [0.1, 0.1, 0.1] },
                translation: [0.0; 3],
                rotation: [0.0, 0.0, 0.0, 1.0],
            }],
            markers: vec![],
            bounds: [[-0.5; 3], [0.5; 3]],
        }
    }

    #[test]
    fn the_target_projects_to_the_centre_and_the_camera_stays_upright() {
        let mut camera = OrbitCamera::for_scene(&one_box());
        let (q, depth) = camera.project(camera.target, 1.5).expect("in front");
        assert!(q[0].abs() < 1e-5 && q[1].abs() < 1e-5, "{q:?}");
        assert!((depth - camera.distance).abs() < 1e-4);
        // A point above the target is drawn above the centre, from any orbit.
        for _ in 0..8 {
            camera.orbit(0.9, 0.4);
            let (up, _) = camera.project([0.0, 0.0, 0.2], 1.0).expect("in front");
            assert!(up[1] > 0.0, "{up:?} at pitch {}", camera.pitch);
        }
        assert!(camera.pitch <= MAX_PITCH);
        // Nothing behind the eye.
        let eye = camera.eye();
        let behind = [2.0 * eye[0] - camera.target[0], 2.0 * eye[1] - camera.target[1], 2.0 * eye[2] - camera.target[2]];
        assert_eq!(camera.project(behind, 1.0), None);
    }

    #[test]
    fn a_box_shows_at_most_three_faces_and_the_lit_top_is_brightest() {
        let scene = one_box();
        let camera = OrbitCamera::for_scene(&scene);
        let faces = faces(&scene, &camera, 1.0);
        assert_eq!(faces.len(), 3, "from above a corner: top and two sides");
        let top = faces.iter().max_by_key(|f| f.rgb.iter().map(|&c| u32::from(c)).sum::<u32>()).expect("faces");
        // The top face's corners are the highest on screen of the three faces' centres.
        let centre_y = |f: &Face| f.points.iter().map(|p| p[1]).sum::<f32>() / f.points.len() as f32;
        assert!(faces.iter().all(|f| centre_y(f) <= centre_y(top) + 1e-6), "{faces:?}");
        // Far first.
        assert!(faces.windows(2).all(|w| w[0].depth >= w[1].depth));
    }

    #[test]
    fn every_task_is_drawn_with_the_table_first_and_every_body_seen() {
        for task in [TaskKind::Pick, TaskKind::Bin, TaskKind::Hollow, TaskKind::Kitchen, TaskKind::Rope, TaskKind::Maze] {
            let mut env = task.make();
            env.reset(0);
            let scene = env.scene();
            let camera = OrbitCamera::for_scene(&scene);
            let faces = faces(&scene, &camera, 1.6);
            assert!(!faces.is_empty(), "{task}");
            let first_other = faces.iter().position(|f| scene.bodies[f.body].kind != BodyKind::Table).unwrap_or(faces.len());
            assert!(faces[first_other..].iter().all(|f| scene.bodies[f.body].kind != BodyKind::Table), "{task}: a table face after the others");
            // Every body but those hidden inside another shows some face from the default view.
            let seen: std::collections::HashSet<usize> = faces.iter().map(|f| f.body).collect();
            assert!(seen.len() * 10 >= scene.bodies.len() * 7, "{task}: {} of {} bodies seen", seen.len(), scene.bodies.len());
            assert!(faces.iter().flat_map(|f| &f.points).all(|p| p[0].is_finite() && p[1].is_finite()), "{task}");
        }
    }

    #[test]
    fn the_clip_matrix_projects_as_project_does_with_depth_from_near_to_far() {
        let mut camera = OrbitCamera::for_scene(&one_box());
        camera.orbit(0.7, -0.2);
        camera.pan(0.05, 0.02);
        let aspect = 1.7;
        let m = camera.clip_matrix(aspect);
        let clip = |p: [f32; 3]| -> [f32; 4] { std::array::from_fn(|r| m[0][r] * p[0] + m[1][r] * p[1] + m[2][r] * p[2] + m[3][r]) };
        for p in [[0.1, -0.2, 0.05], [0.3, 0.3, -0.1], camera.target, [-0.4, 0.1, 0.2]] {
            let (q, depth) = camera.project(p, aspect).expect("in front");
            let c = clip(p);
            assert!((c[3] - depth).abs() < 1e-4, "w {} is the depth {depth}", c[3]);
            assert!((c[0] / c[3] - q[0]).abs() < 1e-4 && (c[1] / c[3] - q[1]).abs() < 1e-4, "{c:?} vs {q:?}");
            let z = c[2] / c[3];
            assert!(z > 0.0 && z < 1.0, "{z}");
        }
        // Depth grows away from the eye, 0 at NEAR and 1 at FAR along the view.
        let eye = camera.eye();
        let f = camera.forward();
        let along = |d: f32| clip(std::array::from_fn(|i| eye[i] + d * f[i]));
        let (n, far) = (along(NEAR), along(FAR));
        assert!((n[2] / n[3]).abs() < 1e-4 && (far[2] / far[3] - 1.0).abs() < 1e-4);
        assert!(along(0.5)[2] / along(0.5)[3] < along(2.0)[2] / along(2.0)[3]);
    }

    #[test]
    fn the_mesh_holds_every_face_as_a_fan_with_the_faces_shading() {
        let scene = one_box();
        let m = mesh(&scene);
        assert_eq!((m.vertices.len(), m.indices.len()), (24, 36), "6 quads, 2 triangles each");
        assert!(m.indices.iter().all(|&i| (i as usize) < m.vertices.len()));
        assert!(m.vertices.iter().all(|v| v.rgb == palette::body(BodyKind::Object)));
        // Each triangle winds counter-clockwise seen from outside: its normal is the face's.
        for t in m.indices.chunks(3) {
            let [a, b, c] = [0, 1, 2].map(|k| m.vertices[t[k] as usize].position);
            let n = cross(sub(b, a), sub(c, a));
            assert!(dot(n, m.vertices[t[0] as usize].normal) > 0.0);
        }
        // The faces the painter's algorithm shows are shaded as `shade` says.
        let camera = OrbitCamera::for_scene(&scene);
        let base = palette::body(BodyKind::Object);
        for face in faces(&scene, &camera, 1.0) {
            let lit = (0..6).map(|k| m.vertices[4 * k].normal).map(|n| base.map(|c| (f32::from(c) * shade(n, camera.forward())).round() as u8));
            assert!(lit.into_iter().any(|rgb| rgb == face.rgb), "{face:?}");
        }
        // Every task's scene makes a finite mesh.
        for task in [crate::TaskKind::Pick, crate::TaskKind::Kitchen, crate::TaskKind::Rope] {
            let mut env = task.make();
            env.reset(0);
            let m = mesh(&env.scene());
            assert!(!m.indices.is_empty() && m.vertices.iter().all(|v| v.position.iter().all(|x| x.is_finite())), "{task}");
        }
    }

    #[test]
    fn rotations_turn_a_box_and_zoom_is_bounded() {
        let quarter = [0.0, 0.0, std::f32::consts::FRAC_1_SQRT_2, std::f32::consts::FRAC_1_SQRT_2];
        let v = rotate(quarter, [1.0, 0.0, 0.0]);
        assert!((v[0]).abs() < 1e-6 && (v[1] - 1.0).abs() < 1e-6, "{v:?}");
        let mut camera = OrbitCamera::for_scene(&one_box());
        camera.zoom(1e9);
        assert!((camera.distance - 0.05).abs() < 1e-6);
        camera.zoom(f32::NAN);
        assert!((camera.distance - 0.05).abs() < 1e-6);
        let before = camera.target;
        camera.pan(0.1, 0.0);
        assert_ne!(before, camera.target);
    }
}
