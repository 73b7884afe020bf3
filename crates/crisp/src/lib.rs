//! CRISP: primitive-informed parsing, the two-level hierarchy, the trainer and its baselines.
//!
//! Part of CRISP Workbench. Headless: the CLI, the workbench and the tests drive it the same
//! way.
//! - [`pip`]: Algorithm 1 of the paper, the authors' variant, and RPL's fixed-window parsing,
//!   with the full per-attempt trace the workbench's PIP stepper shows.
//! - [`primitive`]: the primitives PIP rolls out (a frozen trained policy, storable as one
//!   safetensors file; RAPS's straight-line maze primitive).
//! - [`method`]: the methods the paper compares, each as data ([`method::MethodSpec`]).
//! - [`config`]: every hyperparameter ([`config::TrainConfig`]).
//! - [`error`]: why a run cannot start or go on ([`error::TrainError`]).
//! - [`trainer`]: Algorithm 2 (CRISP) and every baseline from one loop.
//! - [`history`]: a run's metrics and curriculum snapshots (`history.jsonl`), with the
//!   paper's initial/mid/final phases.
//! - [`checkpoint`]: the layout of checkpoints and run directories on disk.
//! - [`run`]: a run behind a handle (own thread natively, ticked on the web): pause, resume,
//!   stop, checkpoint, and a bounded channel of events.

pub mod checkpoint;
pub mod config;
pub mod error;
pub mod history;
pub mod method;
pub mod oracle;
pub mod pip;
pub mod primitive;
pub mod run;
pub mod trainer;
pub mod view;

/// The bundled demos of a task (`assets/demos/<task>.npz`, 100 demos each, made by
/// `crisp demos`; the kitchen's 28, the paper's count; the `-easy` variants' too): its file name and bytes, compiled in so a run, a test or the web workbench
/// has data with no file at hand.
pub fn bundled_demos(task: crisp_env::TaskKind) -> (&'static str, &'static [u8]) {
    use crisp_env::TaskKind;
    match task {
        TaskKind::Maze => ("bundled maze.npz", include_bytes!("../../../assets/demos/maze.npz")),
        TaskKind::Pick => ("bundled pick.npz", include_bytes!("../../../assets/demos/pick.npz")),
        TaskKind::Bin => ("bundled bin.npz", include_bytes!("../../../assets/demos/bin.npz")),
        TaskKind::Hollow => ("bundled hollow.npz", include_bytes!("../../../assets/demos/hollow.npz")),
        TaskKind::Rope => ("bundled rope.npz", include_bytes!("../../../assets/demos/rope.npz")),
        TaskKind::Kitchen => ("bundled kitchen.npz", include_bytes!("../../../assets/demos/kitchen.npz")),
        TaskKind::MazeEasy => ("bundled maze-easy.npz", include_bytes!("../../../assets/demos/maze-easy.npz")),
        TaskKind::PickEasy => ("bundled pick-easy.npz", include_bytes!("../../../assets/demos/pick-easy.npz")),
        TaskKind::BinEasy => ("bundled bin-easy.npz", include_bytes!("../../../assets/demos/bin-easy.npz")),
        TaskKind::HollowEasy => ("bundled hollow-easy.npz", include_bytes!("../../../assets/demos/hollow-easy.npz")),
        TaskKind::KitchenEasy => ("bundled kitchen-easy.npz", include_bytes!("../../../assets/demos/kitchen-easy.npz")),
        TaskKind::RopeFree => ("bundled rope-free.npz", include_bytes!("../../../assets/demos/rope-free.npz")),
        TaskKind::MazeSmall => ("bundled maze-small.npz", include_bytes!("../../../assets/demos/maze-small.npz")),
    }
}
