//! CRISP Workbench: the eframe/egui face over the crisp library crates.
//!
//! This first window loads a demo file (the bundled maze demos by default, or one dropped
//! onto the window), lets the user pick a maze layout and a demo, and draws the maze top-down
//! from the task's scene description with the demo's path, start and goal. It holds no
//! algorithm: everything it shows comes from `crisp_env` and `crisp_expert`.

mod app;
mod scene_view;

pub use app::{AppState, WorkbenchApp};

/// The bundled maze demos (`assets/demos/maze.npz`), compiled in so the workbench has data
/// on every platform, the web included.
pub const BUNDLED_MAZE_DEMOS: &[u8] = include_bytes!("../../assets/demos/maze.npz");
