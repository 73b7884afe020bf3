//! CRISP: primitive-informed parsing, the two-level hierarchy, the trainer and its baselines.
//!
//! Part of CRISP Workbench. Headless: the CLI, the workbench and the tests drive it the same
//! way.
//! - [`pip`]: Algorithm 1 of the paper, the authors' variant, and RPL's fixed-window parsing,
//!   with the full per-attempt trace the workbench's PIP stepper shows.
//! - [`primitive`]: the primitives PIP rolls out (a frozen trained policy, storable as one
//!   safetensors file; RAPS's straight-line maze primitive).
//! - [`config`]: every hyperparameter ([`config::TrainConfig`]) and the methods
//!   ([`config::Method`]).
//! - [`trainer`]: Algorithm 2 (CRISP) and every baseline from one loop.
//! - [`history`]: a run's metrics and curriculum snapshots (`history.jsonl`), with the
//!   paper's initial/mid/final phases.
//! - [`checkpoint`]: whole-run checkpoints and resume.
//! - [`run`]: a run behind a handle (own thread natively, ticked on the web): pause, resume,
//!   stop, checkpoint, and a bounded channel of events.

pub mod checkpoint;
pub mod config;
pub mod history;
pub mod pip;
pub mod primitive;
pub mod run;
pub mod trainer;

/// The bundled maze demos, so a run has data with no file at hand.
pub const BUNDLED_MAZE_DEMOS: &[u8] = include_bytes!("../../../assets/demos/maze.npz");
