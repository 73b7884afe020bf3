//! SIGTERM and SIGINT as a request to stop: a training run finishes its epoch, writes a
//! checkpoint and the process exits 143, so that Slurm's `--signal=B:TERM@120`, a requeue or a
//! Ctrl-C loses nothing. A second signal ends the process at once.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::Result;

/// The exit code of a run stopped by a signal (128 + SIGTERM, what Slurm and shells expect).
pub const EXIT_CODE: u8 = 143;

/// Whether SIGTERM or SIGINT has arrived since [`Interrupt::install`].
pub struct Interrupt {
    raised: Arc<AtomicBool>,
}

impl Interrupt {
    /// Catches SIGTERM and SIGINT from now on (not on Windows, which has neither).
    pub fn install() -> Result<Self> {
        let raised = Arc::new(AtomicBool::new(false));
        #[cfg(unix)]
        for signal in [signal_hook::consts::SIGTERM, signal_hook::consts::SIGINT] {
            // Registered first, so it sees the flag before this signal sets it: only a second
            // signal exits at once.
            signal_hook::flag::register_conditional_shutdown(signal, i32::from(EXIT_CODE), Arc::clone(&raised))?;
            signal_hook::flag::register(signal, Arc::clone(&raised))?;
        }
        Ok(Self { raised })
    }

    /// Whether a signal has arrived.
    pub fn raised(&self) -> bool {
        self.raised.load(Ordering::SeqCst)
    }
}

/// A run stopped by a signal after writing a checkpoint: `main` prints it and exits
/// [`EXIT_CODE`].
#[derive(Debug)]
pub struct Interrupted {
    /// The epoch its checkpoint holds (one run's), if there is one such epoch.
    pub epoch: Option<usize>,
    /// The command that goes on from there.
    pub resume: String,
}

impl std::fmt::Display for Interrupted {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.epoch {
            Some(epoch) => write!(f, "stopped by a signal at epoch {epoch} with a checkpoint there; `{}` goes on", self.resume),
            None => write!(f, "stopped by a signal, each run with a checkpoint; `{}` goes on", self.resume),
        }
    }
}

impl std::error::Error for Interrupted {}
