//! `.rrd` recordings through rerun's SDK (native only).

use std::path::{Path, PathBuf};

use crisp::pip::Parsed;
use crisp::trainer::EpochReport;
use crisp_env::projection::palette;
use crisp_env::{Scene, SceneShape, Split, TaskKind, goal_point};
use crisp_expert::Episode;

use crate::RecordError;

/// The workbench's overlay colours (`crisp_env::projection::palette`), opaque, as the MCAP
/// exports' Foxglove scenes use them.
const fn opaque(rgb: [u8; 3]) -> [u8; 4] {
    [rgb[0], rgb[1], rgb[2], 255]
}
const REACHED: [u8; 4] = opaque(palette::REACHED);
const MISSED: [u8; 4] = opaque(palette::MISSED);
const SUBGOAL: [u8; 4] = opaque(palette::SUBGOAL);
const DG: [u8; 4] = opaque(palette::DG);
const PATH: [u8; 4] = opaque(palette::PATH);
/// The links from a proposed subgoal to the state reached for it.
const LINK: [u8; 4] = [0xa0, 0xa0, 0xa0, 255];

/// A `.rrd` recording being written.
pub struct Recording {
    stream: rerun::RecordingStream,
    /// The task whose goal-space vectors are placed in the scene (`crisp_env::goal_point`, as
    /// the workbench draws them).
    task: TaskKind,
    tmp: PathBuf,
    path: PathBuf,
}

impl std::fmt::Debug for Recording {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Recording").field("path", &self.path).finish_non_exhaustive()
    }
}

impl Recording {
    /// Starts a recording of `task` that will land at `path`.
    pub fn create(path: &Path, name: &str, task: TaskKind) -> Result<Self, RecordError> {
        let mut tmp = path.as_os_str().to_owned();
        tmp.push(".tmp");
        let tmp = PathBuf::from(tmp);
        let err = |e: &dyn std::fmt::Display| RecordError::Rerun { path: path.to_path_buf(), problem: e.to_string() };
        let stream = rerun::RecordingStreamBuilder::new("crisp_workbench").recording_name(name).save(&tmp).map_err(|e| err(&e))?;
        let rec = Self { stream, task, tmp, path: path.to_path_buf() };
        rec.blueprint()?;
        // The scene of the first training instance (the maze's walls differ per instance; a PIP
        // recording adds each demo's own under `pip/demo_<i>/scene`).
        let mut env = task.make();
        env.reset(Split::Train.instance(0));
        rec.scene("scene", &env.scene())?;
        Ok(rec)
    }

    /// The layout a viewer opens with: the metrics as time series beside a 3-D view of the
    /// scene, the curriculum and the PIP traces.
    fn blueprint(&self) -> Result<(), RecordError> {
        use rerun::blueprint::{Blueprint, BlueprintActivation, Horizontal, Spatial3DView, TimeSeriesView};
        let metrics = TimeSeriesView::new("metrics").with_origin("/metrics");
        let scene = Spatial3DView::new("scene, curriculum and PIP").with_origin("/").with_contents(["+ /scene/**", "+ /curriculum/**", "+ /pip/**"]);
        let layout = Blueprint::new(Horizontal::new([metrics.into(), scene.into()]));
        layout.send(&self.stream, BlueprintActivation { make_active: true, make_default: true }).map_err(|e| self.err(&e))
    }

    /// Logs `scene`'s bodies under `entity` as static geometry (boxes, spheres, cylinders, in
    /// the workbench's palette, named) and its goal markers.
    pub fn scene(&self, entity: &str, scene: &Scene) -> Result<(), RecordError> {
        let color = |b: &crisp_env::SceneBody| {
            let [r, g, bl] = palette::body(b.kind);
            rerun::Color::from_unmultiplied_rgba(r, g, bl, 255)
        };
        let quat = |b: &crisp_env::SceneBody| rerun::Quaternion::from_xyzw(b.rotation);
        let of = |f: fn(&SceneShape) -> bool| scene.bodies.iter().filter(move |b| f(&b.shape)).collect::<Vec<_>>();
        let boxes = of(|s| matches!(s, SceneShape::Cuboid { .. }));
        let half = |b: &crisp_env::SceneBody| if let SceneShape::Cuboid { half_extents } = b.shape { half_extents } else { [0.0; 3] };
        let log_static = |path: String, what: &dyn rerun::AsComponents| self.stream.log_static(path, what).map_err(|e| self.err(&e));
        if !boxes.is_empty() {
            let arch = rerun::Boxes3D::from_centers_and_half_sizes(boxes.iter().map(|b| b.translation), boxes.iter().map(|b| half(b)))
                .with_quaternions(boxes.iter().map(|b| quat(b)))
                .with_colors(boxes.iter().map(|b| color(b)))
                .with_labels(boxes.iter().map(|b| b.name.clone()))
                .with_show_labels(false)
                .with_fill_mode(rerun::FillMode::Solid);
            log_static(format!("{entity}/boxes"), &arch)?;
        }
        let balls = of(|s| matches!(s, SceneShape::Ball { .. }));
        if !balls.is_empty() {
            let radius = |b: &crisp_env::SceneBody| if let SceneShape::Ball { radius } = b.shape { radius } else { 0.0 };
            let arch = rerun::Ellipsoids3D::from_centers_and_radii(balls.iter().map(|b| b.translation), balls.iter().map(|b| radius(b)))
                .with_colors(balls.iter().map(|b| color(b)))
                .with_labels(balls.iter().map(|b| b.name.clone()))
                .with_fill_mode(rerun::FillMode::Solid);
            log_static(format!("{entity}/spheres"), &arch)?;
        }
        let rods = of(|s| matches!(s, SceneShape::Cylinder { .. } | SceneShape::Capsule { .. }));
        if !rods.is_empty() {
            let dims = |b: &crisp_env::SceneBody| match b.shape {
                SceneShape::Cylinder { half_height, radius } => (2.0 * half_height, radius),
                SceneShape::Capsule { half_height, radius } => (2.0 * (half_height + radius), radius),
                _ => (0.0, 0.0),
            };
            let arch = rerun::Cylinders3D::from_lengths_and_radii(rods.iter().map(|b| dims(b).0), rods.iter().map(|b| dims(b).1))
                .with_centers(rods.iter().map(|b| b.translation))
                .with_quaternions(rods.iter().map(|b| quat(b)))
                .with_colors(rods.iter().map(|b| color(b)))
                .with_labels(rods.iter().map(|b| b.name.clone()));
            log_static(format!("{entity}/cylinders"), &arch)?;
        }
        if !scene.markers.is_empty() {
            let [r, g, b] = palette::GOAL;
            let arch = rerun::Points3D::new(scene.markers.iter().map(|m| m.position))
                .with_colors([rerun::Color::from_unmultiplied_rgba(r, g, b, 255)])
                .with_radii([crisp_env::projection::marker_radius(scene)]);
            log_static(format!("{entity}/goal"), &arch)?;
        }
        Ok(())
    }

    fn err(&self, e: &dyn std::fmt::Display) -> RecordError {
        RecordError::Rerun { path: self.path.clone(), problem: e.to_string() }
    }

    fn log(&self, entity: &str, what: &impl rerun::AsComponents) -> Result<(), RecordError> {
        self.stream.log(entity, what).map_err(|e| self.err(&e))
    }

    /// Sets the `epoch` timeline.
    pub fn set_epoch(&self, epoch: usize) {
        self.stream.set_time_sequence("epoch", epoch as i64);
    }

    /// Logs a scalar under `metrics/<name>` at the current epoch.
    pub fn scalar(&self, name: &str, value: f32) -> Result<(), RecordError> {
        if value.is_finite() { self.log(&format!("metrics/{name}"), &rerun::Scalars::new([f64::from(value)])) } else { Ok(()) }
    }

    /// Logs goal-space vectors as 3-D points, where the workbench draws them; a rope's
    /// configurations also as their chains of links (`<entity>/chains`).
    pub fn points(&self, entity: &str, points: &[Vec<f32>], color: [u8; 4], radius: f32) -> Result<(), RecordError> {
        let pts: Vec<[f32; 3]> = points.iter().map(|p| goal_point(self.task, p)).collect();
        self.log(entity, &rerun::Points3D::new(pts).with_colors([color]).with_radii([radius]))?;
        let chains: Vec<Vec<[f32; 3]>> = points.iter().filter_map(|p| crisp_env::goal_chain(self.task, p)).collect();
        if chains.is_empty() {
            return Ok(());
        }
        self.log(&format!("{entity}/chains"), &rerun::LineStrips3D::new(chains).with_colors([color]).with_radii([0.002]))
    }

    /// Logs line strips, each with its own colour.
    pub fn strips(&self, entity: &str, strips: &[(Vec<Vec<f32>>, [u8; 4])]) -> Result<(), RecordError> {
        let lines: Vec<Vec<[f32; 3]>> = strips.iter().map(|(s, _)| s.iter().map(|p| goal_point(self.task, p)).collect()).collect();
        let colors: Vec<[u8; 4]> = strips.iter().map(|(_, c)| *c).collect();
        self.log(entity, &rerun::LineStrips3D::new(lines).with_colors(colors).with_radii([0.003]))
    }

    /// Logs one epoch's report: its metrics, and its curriculum snapshot and PIP traces when
    /// it has them.
    pub fn log_epoch(&mut self, report: &EpochReport, demos: &[Episode]) -> Result<(), RecordError> {
        let m = &report.metrics;
        self.set_epoch(m.epoch);
        self.scalar("train_success", f32::from(u8::from(m.train_success)))?;
        for (name, v) in [
            ("test_success", m.test_success),
            ("success_ever", m.success_ever),
            ("success_final", m.success_final),
            ("nonstationarity", m.nonstationarity),
            ("subgoal_reach", m.subgoal_reach),
            ("low/critic", Some(m.low.critic)),
            ("low/actor", Some(m.low.actor)),
            ("low/entropy", Some(m.low.entropy)),
            ("high/critic", m.high.as_ref().map(|h| h.critic)),
            ("high/actor", m.high.as_ref().map(|h| h.actor)),
            ("high/entropy", m.high.as_ref().map(|h| h.entropy)),
            ("disc_low/expert", m.disc_low.as_ref().map(|d| d.expert_mean)),
            ("disc_low/policy", m.disc_low.as_ref().map(|d| d.policy_mean)),
            ("disc_high/expert", m.disc_high.as_ref().map(|d| d.expert_mean)),
            ("disc_high/policy", m.disc_high.as_ref().map(|d| d.policy_mean)),
            ("pip/segments_per_demo", m.pip.as_ref().map(|p| p.segments_per_demo)),
            ("pip/mean_subgoal_distance", m.pip.as_ref().map(|p| p.mean_subgoal_distance)),
            ("pip/failed_fraction", m.pip.as_ref().map(|p| p.failed_fraction)),
            ("env_steps_per_s", Some(m.env_steps_per_s)),
            ("updates_per_s", Some(m.updates_per_s)),
        ] {
            if let Some(v) = v {
                self.scalar(name, v)?;
            }
        }
        if let Some(s) = &report.snapshot {
            let proposed: Vec<Vec<f32>> = s.proposed.iter().flat_map(|(_, p, _)| p.iter().cloned()).collect();
            let reached: Vec<Vec<f32>> = s.proposed.iter().flat_map(|(_, _, r)| r.iter().cloned()).collect();
            let d_g: Vec<Vec<f32>> = s.d_g.iter().map(|(_, g)| g.clone()).collect();
            self.points("curriculum/proposed", &proposed, SUBGOAL, 0.012)?;
            self.points("curriculum/reached", &reached, REACHED, 0.008)?;
            self.points("curriculum/d_g", &d_g, DG, 0.008)?;
            // Each proposed subgoal linked to the state the primitive reached for it.
            let links: Vec<(Vec<Vec<f32>>, [u8; 4])> = proposed.iter().zip(&reached).map(|(p, r)| (vec![p.clone(), r.clone()], LINK)).collect();
            if !links.is_empty() {
                self.strips("curriculum/links", &links)?;
            }
        }
        if let Some(parsed) = &report.pip {
            self.pip(demos, parsed)?;
        }
        Ok(())
    }

    /// Logs PIP traces at the current time: per demo its instance's scene, its path, every
    /// attempt and the subgoals; and each attempt alone on the `pip_attempt` timeline
    /// (`pip/demo_<i>/attempt`, step through a parse as the workbench's stepper does).
    pub fn pip(&self, demos: &[Episode], parsed: &[Parsed]) -> Result<(), RecordError> {
        let mut env = self.task.make();
        for p in parsed {
            let i = p.trace.demo;
            let Some(demo) = demos.get(i) else { continue };
            env.reset(demo.layout);
            self.scene(&format!("pip/demo_{i}/scene"), &env.scene())?;
            for (k, a) in p.trace.attempts.iter().enumerate() {
                self.stream.set_time_sequence("pip_attempt", k as i64);
                self.strips(&format!("pip/demo_{i}/attempt"), &[(a.path.clone(), if a.reached { REACHED } else { MISSED })])?;
            }
            self.stream.disable_timeline("pip_attempt");
            self.strips(&format!("pip/demo_{i}/demo"), &[(demo.achieved_goals.clone(), PATH)])?;
            let attempts: Vec<(Vec<Vec<f32>>, [u8; 4])> = p.trace.attempts.iter().map(|a| (a.path.clone(), if a.reached { REACHED } else { MISSED })).collect();
            if !attempts.is_empty() {
                self.strips(&format!("pip/demo_{i}/attempts"), &attempts)?;
            }
            let subgoals: Vec<Vec<f32>> = p.trace.segments.iter().map(|s| demo.achieved_goals[s.end].clone()).collect();
            self.points(&format!("pip/demo_{i}/subgoals"), &subgoals, DG, 0.012)?;
        }
        Ok(())
    }

    /// Flushes and moves the recording to its final name.
    pub fn finish(self) -> Result<(), RecordError> {
        self.stream.flush_blocking().map_err(|e| self.err(&e))?;
        drop(self.stream);
        std::fs::rename(&self.tmp, &self.path).map_err(|e| RecordError::Rerun { path: self.path.clone(), problem: e.to_string() })
    }
}

/// A training run's recording: [`Recording`] plus the demos its PIP traces refer to.
#[derive(Debug)]
pub struct RunRecorder {
    recording: Recording,
    demos: Vec<Episode>,
}

impl RunRecorder {
    /// Starts a run recording of `task` at `path`; `demos` are the run's demos (for PIP traces).
    pub fn create(path: &Path, name: &str, task: TaskKind, demos: Vec<Episode>) -> Result<Self, RecordError> {
        Ok(Self { recording: Recording::create(path, name, task)?, demos })
    }

    /// Logs one epoch.
    pub fn log_epoch(&mut self, report: &EpochReport) -> Result<(), RecordError> {
        let Self { recording, demos } = self;
        recording.log_epoch(report, demos)
    }

    /// Finishes the file.
    pub fn finish(self) -> Result<(), RecordError> {
        self.recording.finish()
    }
}

/// Writes the PIP traces of `parsed` over `demos` of `task` as a recording at `path`.
pub fn record_pip(path: &Path, task: TaskKind, demos: &[Episode], parsed: &[Parsed], variant: &str) -> Result<(), RecordError> {
    let rec = Recording::create(path, &format!("PIP ({variant})"), task)?;
    rec.set_epoch(0);
    rec.pip(demos, parsed)?;
    rec.finish()
}

/// Writes a run's history (metrics and curriculum snapshots, as the workbench holds them) as a
/// recording at `path`; `last_pip`, when given, is logged at the last epoch.
pub fn record_history(path: &Path, name: &str, task: TaskKind, history: &crisp::history::RunHistory, demos: &[Episode], last_pip: Option<&[Parsed]>) -> Result<(), RecordError> {
    let mut rec = Recording::create(path, name, task)?;
    let mut snapshots = history.snapshots.iter().peekable();
    for m in &history.metrics {
        let mut report = EpochReport { metrics: m.clone(), ..EpochReport::default() };
        while let Some(s) = snapshots.next_if(|s| s.epoch <= m.epoch) {
            report.snapshot = Some(s.clone());
        }
        rec.log_epoch(&report, demos)?;
    }
    if let (Some(parsed), Some(last)) = (last_pip, history.metrics.last()) {
        rec.set_epoch(last.epoch);
        rec.pip(demos, parsed)?;
    }
    rec.finish()
}
