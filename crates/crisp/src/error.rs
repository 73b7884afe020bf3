//! Why a run cannot start or go on: the one error type of the trainer, checkpoints and the run
//! handle.

/// Why a run cannot start or go on.
#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    /// The configuration is invalid.
    #[error("invalid config: {0}")]
    Config(String),
    /// The demos could not be loaded.
    #[error(transparent)]
    Demos(#[from] crisp_expert::DemoError),
    /// The environment rejected something.
    #[error("environment: {0}")]
    Env(#[from] crisp_env::EnvError),
    /// A loss went NaN or infinite.
    #[error("training diverged: {0}")]
    NonFinite(#[from] crisp_learn::NonFinite),
    /// A loss of one level went NaN or infinite during an epoch's updates.
    #[error("training diverged in epoch {epoch}, {level} level: {source}")]
    Diverged {
        /// The epoch being trained.
        epoch: usize,
        /// `"low"` or `"high"`.
        level: &'static str,
        /// Which network's loss, and its value.
        source: crisp_learn::NonFinite,
    },
    /// A checkpoint could not be written or read.
    #[error("checkpoint: {0}")]
    Checkpoint(#[from] crisp_learn::checkpoint::CheckpointError),
}

impl TrainError {
    /// Names the level and epoch of a divergence (other errors pass unchanged).
    #[must_use]
    pub fn in_level(self, level: &'static str, epoch: usize) -> Self {
        match self {
            Self::NonFinite(source) => Self::Diverged { epoch, level, source },
            other => other,
        }
    }
}
