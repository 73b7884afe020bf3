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

/// Whether run directory `run` already holds a run's checkpoints.
pub fn holds_run(run: &Path) -> bool {
    run.join("checkpoints").join("latest").exists()
}

/// Removes what a killed writer left in run directory `run`: the temporary files and
/// directories of atomic writes (`*.tmp`, and `.epoch-N.old` of a replaced checkpoint) in the
/// run directory and in `checkpoints/`. Call it only while holding the run's [`RunLock`].
/// Returns what it removed.
pub fn remove_temporaries(run: &Path) -> Result<Vec<PathBuf>, TrainError> {
    let mut removed = Vec::new();
    for dir in [run.to_path_buf(), run.join("checkpoints")] {
        let Ok(entries) = std::fs::read_dir(&dir) else { continue };
        for e in entries.filter_map(Result::ok) {
            let path = e.path();
            let ext = path.extension().map(|x| x.to_string_lossy().into_owned()).unwrap_or_default();
            let hidden = e.file_name().to_string_lossy().starts_with('.');
            // Our writers name them `<name>.<pid>.tmp`, `.<name>.tmp` and `.<name>.old`.
            let stale = ext == "tmp" || (hidden && ext == "old");
            if !stale {
                continue;
            }
            let gone = if path.is_dir() { std::fs::remove_dir_all(&path) } else { std::fs::remove_file(&path) };
            gone.map_err(|source| CheckpointError::Io { path: path.clone(), source })?;
            removed.push(path);
        }
    }
    Ok(removed)
}

/// Removes all but the newest `keep` checkpoints of run directory `run` (`--keep-last`); the
/// one `latest` names always stays. Returns the directories removed.
pub fn prune(run: &Path, keep: usize) -> Result<Vec<PathBuf>, TrainError> {
    let root = run.join("checkpoints");
    let latest = std::fs::read_to_string(root.join("latest")).map(|n| n.trim().to_owned()).unwrap_or_default();
    let mut epochs: Vec<(usize, PathBuf)> = std::fs::read_dir(&root)
        .map_err(|source| CheckpointError::Io { path: root.clone(), source })?
        .filter_map(Result::ok)
        .filter_map(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            let epoch = name.strip_prefix("epoch-")?.parse::<usize>().ok()?;
            e.path().is_dir().then_some((epoch, e.path()))
        })
        .collect();
    epochs.sort();
    let surplus = epochs.len().saturating_sub(keep.max(1));
    let mut removed = Vec::new();
    for (_, dir) in epochs.into_iter().take(surplus) {
        if dir.file_name().is_some_and(|n| n.to_string_lossy() == latest) {
            continue;
        }
        std::fs::remove_dir_all(&dir).map_err(|source| CheckpointError::Io { path: dir.clone(), source })?;
        removed.push(dir);
    }
    Ok(removed)
}

/// The lock of a run directory: `.lock`, holding the writer's process id, made with
/// create-new so that two writers cannot both hold it. Dropping the lock removes the file. A
/// lock left by a process that no longer runs (killed with -9) is taken over; where process ids
/// cannot be checked (not Linux), the file has to be removed by hand.
#[derive(Debug)]
pub struct RunLock {
    path: PathBuf,
}

impl RunLock {
    /// The lock file's name inside a run directory.
    pub const FILE: &'static str = ".lock";

    /// Takes the lock of run directory `run` (creating the directory), or says who holds it.
    pub fn acquire(run: &Path) -> Result<Self, TrainError> {
        use std::io::Write as _;
        std::fs::create_dir_all(run).map_err(|source| CheckpointError::Io { path: run.to_path_buf(), source })?;
        let path = run.join(Self::FILE);
        for _ in 0..2 {
            match std::fs::OpenOptions::new().write(true).create_new(true).open(&path) {
                Ok(mut file) => {
                    writeln!(file, "{}", std::process::id()).and_then(|()| file.sync_all()).map_err(|source| CheckpointError::Io { path: path.clone(), source })?;
                    return Ok(Self { path });
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                    let holder = std::fs::read_to_string(&path).ok().and_then(|t| t.trim().parse::<u32>().ok());
                    match holder {
                        Some(pid) if !process_alive(pid) => {
                            let _ = std::fs::remove_file(&path);
                        }
                        _ => {
                            let who = holder.map_or_else(|| "another process".to_owned(), |pid| format!("process {pid}"));
                            return Err(TrainError::Config(format!(
                                "{} is in use by {who} (its {} file): wait for that run to end, or remove the file if no run is writing there",
                                run.display(),
                                Self::FILE
                            )));
                        }
                    }
                }
                Err(source) => return Err(CheckpointError::Io { path, source }.into()),
            }
        }
        Err(TrainError::Config(format!("{}: cannot take the lock {}", run.display(), path.display())))
    }
}

impl Drop for RunLock {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

/// Whether process `pid` still runs (Linux: `/proc/<pid>`); elsewhere every process counts
/// as running, so a lock is never taken from a live writer.
fn process_alive(pid: u32) -> bool {
    if cfg!(target_os = "linux") { Path::new(&format!("/proc/{pid}")).exists() } else { true }
}
