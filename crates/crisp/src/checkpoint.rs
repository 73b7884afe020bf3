//! Checkpoints of a whole training run: resume exactly where it stopped.
//!
//! A checkpoint is a directory ([`crisp_learn::checkpoint::Archive`]): `weights.safetensors`
//! (every network of both levels and the discriminators), `optim/*.bpk` (each Adam state),
//! `buffers.safetensors` (both replays, both expert replays, `D_g`, the expert rows), `state.json` (epoch, step
//! count, every RNG stream, the normalizers, `alpha`) and `config.toml` (the resolved config).
//! It is written to a temporary directory and renamed into place.
//!
//! A run directory keeps its checkpoints under `checkpoints/epoch-NNNNNN/` and names the newest
//! in `checkpoints/latest` (one line, written atomically). [`resolve`] accepts either a
//! checkpoint directory or a run directory. This module is the layout on disk; the trainer's
//! own state is written and read by `Trainer::save_checkpoint` and `Trainer::from_checkpoint`
//! (`trainer/checkpoint.rs`), and a primitive alone by
//! [`crate::primitive::TrainedPrimitive::from_checkpoint`], which reads no more than the actor
//! and its normalizers.

use std::path::{Path, PathBuf};

use crisp_learn::checkpoint::CheckpointError;

use crate::config::TrainConfig;
use crate::error::TrainError;

/// Format version of the checkpoint layout.
pub const CHECKPOINT_VERSION: u32 = 1;

/// The resolved config's file name inside a checkpoint (and a run directory).
pub const CONFIG: &str = "config.toml";

/// The resolved config stored in a checkpoint.
pub fn read_config(dir: &Path) -> Result<TrainConfig, TrainError> {
    let path = dir.join(CONFIG);
    let text = std::fs::read_to_string(&path).map_err(|source| CheckpointError::Io { path: path.clone(), source })?;
    // A checkpoint's config is resolved (any version); the base is never consulted for one.
    TrainConfig::from_toml(&text, &TrainConfig::default()).map_err(|e| TrainError::Checkpoint(CheckpointError::Format { path, problem: format!("invalid config: {e}") }))
}

/// The checkpoint directory of `epoch` inside a run directory.
pub fn epoch_dir(run: &Path, epoch: usize) -> PathBuf {
    run.join("checkpoints").join(format!("epoch-{epoch:06}"))
}

/// Points `checkpoints/latest` of run directory `run` at checkpoint `dir` (atomically).
pub fn point_latest(run: &Path, dir: &Path) -> Result<(), TrainError> {
    let name = dir.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let latest = run.join("checkpoints").join("latest");
    crisp_expert::write_atomically(&latest, format!("{name}\n").as_bytes()).map_err(|source| CheckpointError::Io { path: latest, source })?;
    Ok(())
}

/// A checkpoint directory from a path that is either one, or a run directory (its latest).
pub fn resolve(path: &Path) -> Result<PathBuf, TrainError> {
    if path.join("state.json").is_file() {
        return Ok(path.to_path_buf());
    }
    let latest = path.join("checkpoints").join("latest");
    match std::fs::read_to_string(&latest) {
        Ok(name) => {
            let dir = path.join("checkpoints").join(name.trim());
            if dir.join("state.json").is_file() {
                Ok(dir)
            } else {
                Err(CheckpointError::Format { path: latest, problem: format!("names {:?}, which holds no checkpoint", name.trim()) }.into())
            }
        }
        Err(_) => {
            Err(CheckpointError::Format { path: path.to_path_buf(), problem: "neither a checkpoint (no state.json) nor a run directory with checkpoints/latest".into() }.into())
        }
    }
}
