//! What the workbench is showing and doing, as plain data: the web page's `crispStatus()` hook
//! returns it as JSON (the browser test reads state through it, never from pixels), and native
//! tests read the same struct.

use crate::WorkbenchApp;

/// The workbench's state at a glance.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct WorkbenchStatus {
    /// The task's name.
    pub task: String,
    /// The open tab's name (`scene`, `pip`, `curriculum`, `training`).
    pub tab: String,
    /// Demos on screen.
    pub demos: usize,
    /// Where they came from.
    pub demo_source: String,
    /// A demo file is being read.
    pub loading_demos: bool,
    /// The expert is generating demos.
    pub generating: bool,
    /// Where the last demo generation ran: `thread` (natively), `worker` (the page's worker)
    /// or `page` (in steps on the page's thread, where no worker started).
    pub generated_in: Option<String>,
    /// The last demo load's error.
    pub demo_error: Option<String>,
    /// The selected demo.
    pub selected_demo: Option<usize>,
    /// The PIP stepper.
    pub pip: PipStatus,
    /// Every run in the Training tab, in start order.
    pub runs: Vec<RunView>,
    /// Frame times.
    pub frames: FrameStatus,
    /// The status bar's last message, and whether it is an error.
    pub notice: Option<(String, bool)>,
    /// Where the web build's *Open file…* button was drawn last, `[left, top, width, height]`
    /// in points from the canvas' corner (the browser test clicks it); `None` natively.
    pub open_file_button: Option<[f32; 4]>,
    /// The Scene tab's view as drawn last: `top`, `front`, `side` or `3d`.
    pub scene_view: String,
}

/// The PIP stepper's first side.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct PipStatus {
    /// A parse is running.
    pub parsing: bool,
    /// The parsed demo.
    pub demo: Option<usize>,
    /// Playback position and length, in rollout steps.
    pub frame: usize,
    /// Frames of the parse.
    pub frames: usize,
    /// The attempt on screen (its index in the parse's trace).
    pub attempt: Option<usize>,
    /// Steps still queued (`--pip-steps`, `?pip_steps=`), taken once the parse is there.
    pub pending_steps: usize,
    /// The parse's primitive attempts.
    pub attempts: usize,
    /// Segments (subgoals) found.
    pub segments: usize,
    /// The primitive's label.
    pub primitive: String,
    /// Why the last primitive could not be opened.
    pub error: Option<String>,
}

/// One run.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct RunView {
    /// Its name.
    pub name: String,
    /// Its method.
    pub method: String,
    /// Its status (`running`, `paused`, `finished`, `stopped`, `failed: why`, `loaded`).
    pub status: String,
    /// The last epoch reported, and the configured epochs.
    pub epoch: usize,
    /// Configured epochs.
    pub epochs: usize,
    /// The last evaluated success rate.
    pub success: Option<f64>,
    /// The longest slice of its epochs trained inside the page's frames (the web; 0 natively,
    /// where runs train on their own threads in one go per epoch), ms, and the epoch's phase it
    /// was in.
    pub longest_slice_ms: f32,
    pub longest_slice_phase: String,
    /// Each epoch's longest slice, ms, in epoch order (the web; empty natively).
    pub longest_slice_by_epoch_ms: Vec<f32>,
}

/// CPU time per frame (logic and ui: what the app itself spends, training slices included).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct FrameStatus {
    /// Frames drawn since start.
    pub count: u64,
    /// Mean and max over the last 120 frames, ms.
    pub mean_ms: f32,
    /// Max over the last 120 frames, ms.
    pub max_ms: f32,
    /// The longest frame since the warm-up ([`crate::WARM_UP_FRAMES`] and [`crate::WARM_UP`]: they build fonts and
    /// the first scene), ms.
    pub longest_ms: f32,
    /// The longest `logic` part of a frame since the warm-up (on the web: the training slices
    /// run inside it), ms.
    pub longest_logic_ms: f32,
    /// The longest `ui` part of a frame since the warm-up, ms.
    pub longest_ui_ms: f32,
}

impl WorkbenchApp {
    /// The workbench's state at a glance.
    pub fn status(&self) -> WorkbenchStatus {
        let side = &self.pip.sides[0];
        let (frame, frames) = side.progress();
        let n = self.frame_ms.len().max(1) as f32;
        WorkbenchStatus {
            task: self.state.task.name().to_owned(),
            tab: self.state.tab.name().to_owned(),
            demos: self.demos().map_or(0, |d| d.episodes.len()),
            demo_source: self.demos.source.describe(self.state.task),
            loading_demos: self.loading_demos(),
            generating: self.generating(),
            generated_in: self.demos.generated_in.map(str::to_owned),
            demo_error: self.load_error().map(str::to_owned),
            selected_demo: self.state.selected_demo,
            pip: PipStatus {
                parsing: self.pip.parsing(),
                demo: side.parsed.as_ref().map(|p| p.trace.demo),
                frame,
                frames,
                attempt: side.attempt_shown(),
                pending_steps: self.pip.pending_steps,
                attempts: side.parsed.as_ref().map_or(0, |p| p.trace.attempts.len()),
                segments: side.parsed.as_ref().map_or(0, |p| p.trace.segments.len()),
                primitive: self.pip.primitive_label().to_owned(),
                error: self.pip.error().map(str::to_owned),
            },
            runs: self
                .runs
                .list
                .iter()
                .map(|r| RunView {
                    name: r.name.clone(),
                    method: r.config.method.name().to_owned(),
                    status: match &r.status {
                        crate::training::RunStatus::Failed(why) => format!("failed: {why}"),
                        s => format!("{s:?}").to_lowercase(),
                    },
                    epoch: r.history.metrics.last().map_or(0, |m| m.epoch),
                    epochs: r.config.budget.epochs,
                    success: r.history.success_curve().last().map(|p| p[1]),
                    longest_slice_ms: 1e3 * r.longest_slice.0,
                    longest_slice_phase: r.longest_slice.1.to_owned(),
                    longest_slice_by_epoch_ms: r.slice_by_epoch.iter().map(|s| 1e3 * s).collect(),
                })
                .collect(),
            frames: FrameStatus {
                count: self.frames_seen,
                mean_ms: self.frame_ms.iter().sum::<f32>() / n,
                max_ms: self.frame_ms.iter().copied().fold(0.0, f32::max),
                longest_ms: self.longest_frame_ms,
                longest_logic_ms: self.longest_logic_ms,
                longest_ui_ms: self.longest_ui_ms,
            },
            notice: self.notices.back().cloned(),
            open_file_button: self.demos.open_file_button.map(|r| [r.left(), r.top(), r.width(), r.height()]),
            scene_view: if self.scene_view.camera.is_some() { "3d".to_owned() } else { self.scene_view.projection.label().to_lowercase() },
        }
    }

    /// [`WorkbenchApp::status`] as JSON.
    pub fn status_json(&self) -> String {
        serde_json::to_string(&self.status()).unwrap_or_else(|e| format!("{{\"error\":\"{e}\"}}"))
    }
}
