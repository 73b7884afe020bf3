//! CRISP Workbench: the eframe/egui face over the crisp library crates.
//!
//! Panels (each its own module, all `impl WorkbenchApp`):
//! - [`demos`]: open, drop or generate demos; the list; the Scene tab.
//! - [`pip_view`]: the PIP stepper (one or two variants side by side).
//! - [`curriculum`]: subgoals per snapshot, phases, distance histograms, non-stationarity.
//! - [`training`]: the config form, runs on their own threads, live curves.
//! - [`export`]: `.rrd`, MCAP and PNG exports (native).
//! - [`platform`]: what differs between desktop and web: [`platform::BackgroundJob`], the one
//!   way work runs off the UI thread (demo generation, PIP parses, file dialogs).
//!
//! It holds no algorithm: parsing, training and recording come from `crisp`, `crisp_expert` and
//! `crisp_record`; the app only drives them and draws what they report.

mod app;
pub mod curriculum;
pub mod demos;
pub mod export;
#[cfg(not(target_arch = "wasm32"))]
pub mod file_dialog;
pub mod pip_view;
pub mod platform;
pub mod scene_view;
pub mod training;

pub use app::{AppState, Tab, WorkbenchApp};

/// A trained `maze-easy` primitive (`assets/primitives/maze-easy-crisp-irl.safetensors`, see the
/// README next to it), so the PIP stepper has a trained primitive on that task from the first
/// start. The faithful tasks have none bundled yet: the stepper starts with the hand-made one.
pub const BUNDLED_PRIMITIVE: &[u8] = include_bytes!("../../assets/primitives/maze-easy-crisp-irl.safetensors");

/// The task [`BUNDLED_PRIMITIVE`] was trained on.
pub const BUNDLED_PRIMITIVE_TASK: crisp_env::TaskKind = crisp_env::TaskKind::MazeEasy;

/// The history of a finished crisp-irl run (`assets/runs/maze-crisp-irl-seed0.jsonl`), so the
/// curriculum tab has something to show before any training.
pub const BUNDLED_MAZE_RUN: &str = include_str!("../../assets/runs/maze-crisp-irl-seed0.jsonl");
