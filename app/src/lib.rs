//! CRISP Workbench: the eframe/egui face over the crisp library crates.
//!
//! Panels (each its own module, all `impl WorkbenchApp`):
//! - [`demos`]: open, drop or generate demos; the list; the Scene tab.
//! - [`pip_view`]: the PIP stepper (one or two variants side by side).
//! - [`curriculum`]: subgoals per snapshot, phases, distance histograms, non-stationarity.
//! - [`training`]: the config form, runs on their own threads, live curves.
//! - [`export`]: `.rrd`, MCAP and PNG exports (native).
//! - [`platform`]: what differs between desktop and web: [`platform::BackgroundJob`], the one
//!   way work runs off the UI thread (demo generation, PIP parses, file dialogs), drops and the
//!   file picker, and how exports reach the user.
//! - `scene_gpu` (native only): the 3-D view's bodies drawn by wgpu in a paint callback, with a
//!   depth buffer; the web build and the snapshot tests fill the painter's polygons instead.
//! - [`launch`]: what a start opens, from the desktop's flags or the page's URL query.
//! - [`status`]: the state at a glance, which the web page's `crispStatus()` returns as JSON.
//! - `web` (wasm32 only): the page's entry point, `WebHandle`, over `eframe::WebRunner`.
//!
//! It holds no algorithm: parsing, training and recording come from `crisp`, `crisp_expert` and
//! `crisp_record`; the app only drives them and draws what they report.

mod app;
pub mod compare;
pub mod curriculum;
pub mod demos;
pub mod export;
#[cfg(not(target_arch = "wasm32"))]
pub mod file_dialog;
pub mod frame_log;
pub mod launch;
pub mod pip_view;
pub mod platform;
#[cfg(not(target_arch = "wasm32"))]
pub mod scene_gpu;
pub mod scene_view;
pub mod status;
pub mod training;
#[cfg(target_arch = "wasm32")]
pub mod web;

pub use app::{AppState, Tab, WARM_UP, WARM_UP_FRAMES, WorkbenchApp};
pub use launch::Launch;

/// The trained primitives bundled with the workbench (`assets/primitives/`, see the README next
/// to them), so the PIP stepper has a trained primitive on these tasks from the first start: the
/// task, a name for display, and the policy file's bytes. Other tasks start with the hand-made
/// primitive.
pub const BUNDLED_PRIMITIVES: [(crisp_env::TaskKind, &str, &[u8]); 2] = [
    (crisp_env::TaskKind::Maze, "bundled maze primitive", include_bytes!("../../assets/primitives/maze-crisp-irl.safetensors")),
    (crisp_env::TaskKind::MazeEasy, "bundled maze-easy primitive", include_bytes!("../../assets/primitives/maze-easy-crisp-irl.safetensors")),
];

/// The bundled trained primitive of `task`, if one is bundled: its name and bytes.
pub fn bundled_primitive(task: crisp_env::TaskKind) -> Option<(&'static str, &'static [u8])> {
    BUNDLED_PRIMITIVES.iter().find(|(t, ..)| *t == task).map(|&(_, name, bytes)| (name, bytes))
}

/// The history of a finished crisp-irl run (`assets/runs/maze-crisp-irl-seed0.jsonl`), so the
/// curriculum tab has something to show before any training.
pub const BUNDLED_MAZE_RUN: &str = include_str!("../../assets/runs/maze-crisp-irl-seed0.jsonl");
