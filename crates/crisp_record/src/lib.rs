//! Recordings of CRISP runs and PIP traces as rerun `.rrd` files, written headless.
//!
//! Part of CRISP Workbench. What goes in (entity paths):
//! - `metrics/<name>`: per-epoch scalars (success, losses, discriminator outputs, PIP
//!   statistics, throughput) on the `epoch` timeline;
//! - `curriculum/proposed` and `curriculum/reached`: the subgoals the high level proposed in the
//!   evaluation episodes and where the primitive got, `curriculum/d_g`: the `D_g` subgoals in
//!   force, at each snapshot epoch;
//! - `pip/demo_<i>/demo` (the demo path), `pip/demo_<i>/attempts` (every primitive rollout, green
//!   when it reached its candidate, red when it missed) and `pip/demo_<i>/subgoals`, at each
//!   PIP rebuild.
//!
//! [`mcap_export`] writes the same runs and traces as MCAP (JSON channels). [`figure`] draws one
//! panel (a scene, histograms, curves) as SVG, PNG or PDF for papers, [`raster`] a scene as
//! pixels and [`video`] a PIP playback as a GIF.
//!
//! A recording is written to `<file>.tmp` and renamed when finished, so a crash never leaves a
//! truncated file under the final name. The `.rrd` side is native only (rerun's SDK does not
//! build for the web, and it is the `rrd` feature, on by default); [`mcap_export`] builds everywhere and can write into memory, which is how
//! the web build offers its exports as downloads.

use std::path::PathBuf;

pub mod figure;
pub mod foxglove;
pub mod mcap_export;
pub mod raster;
#[cfg(all(not(target_arch = "wasm32"), feature = "rrd"))]
mod rrd;
pub mod video;
#[cfg(all(not(target_arch = "wasm32"), feature = "rrd"))]
pub use rrd::{Recording, RunRecorder, record_history, record_pip};

/// Why a recording could not be written.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// rerun refused or failed.
    #[error("{path}: {problem}")]
    Rerun {
        /// The recording.
        path: PathBuf,
        /// What went wrong.
        problem: String,
    },
    /// An MCAP export could not be written.
    #[error("{path}: MCAP: {problem}")]
    Mcap {
        /// The export.
        path: PathBuf,
        /// What went wrong.
        problem: String,
    },
}
