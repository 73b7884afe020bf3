//! What a sweep run leaves in its folder to say how it stands, and [`state`], which reads it.
//!
//! - `DONE`: trained and evaluated; `result.json` holds the numbers. Written last.
//! - `FAILED`: the last attempt failed; the file holds why (`result.json` too).
//! - `RUNNING`: an attempt is under way: `HOST PID`. Removed when the attempt ends, however it
//!   ends, except by SIGKILL or a lost node: a `RUNNING` of this host whose process is gone is
//!   reported as failed.
//!
//! A folder with none of them is missing: not started, or stopped by a signal after writing a
//! checkpoint (then `crisp sweep run` resumes it).

use std::path::Path;

/// The marker of a finished run.
pub const DONE: &str = "DONE";
/// What `DONE` holds for a run adopted from its committed folder ([`crate::adopt`]); `collect
/// --publish` leaves such a run's committed folder as it is.
pub const ADOPTED: &str = "adopted\n";

/// Whether run folder `run` is done by adoption.
pub fn adopted(run: &Path) -> bool {
    std::fs::read_to_string(run.join(DONE)).is_ok_and(|t| t == ADOPTED)
}

/// The marker of a failed attempt.
pub const FAILED: &str = "FAILED";
/// The marker of an attempt under way.
pub const RUNNING: &str = "RUNNING";

/// How one run of a sweep stands.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum RunState {
    Done,
    /// An attempt is under way (on `host`, process `pid`).
    Running {
        host: String,
        pid: u32,
    },
    /// The last attempt failed, and why.
    Failed(String),
    /// Not done and not running; `resumable` when a checkpoint is there to go on from.
    Missing {
        resumable: bool,
    },
}

impl RunState {
    /// `done`, `running`, `failed` or `missing`.
    pub fn name(&self) -> &'static str {
        match self {
            RunState::Done => "done",
            RunState::Running { .. } => "running",
            RunState::Failed(_) => "failed",
            RunState::Missing { .. } => "missing",
        }
    }
}

/// How run folder `run` stands, seen from host `this_host`.
pub fn state(run: &Path, this_host: &str) -> RunState {
    if run.join(DONE).is_file() {
        return RunState::Done;
    }
    if let Ok(text) = std::fs::read_to_string(run.join(RUNNING)) {
        let mut words = text.split_whitespace();
        let host = words.next().unwrap_or_default().to_owned();
        let pid = words.next().and_then(|p| p.parse().ok()).unwrap_or(0);
        if host == this_host && !process_alive(pid) {
            return RunState::Failed(format!("process {pid} on {host} ended without finishing (killed?); `crisp sweep run` resumes it from its last checkpoint"));
        }
        return RunState::Running { host, pid };
    }
    if let Ok(text) = std::fs::read_to_string(run.join(FAILED)) {
        return RunState::Failed(text.lines().next().unwrap_or("failed").to_owned());
    }
    RunState::Missing { resumable: crisp::checkpoint::holds_run(run) }
}

/// Whether process `pid` of this host runs (Linux: `/proc/PID`; elsewhere assumed to).
pub fn process_alive(pid: u32) -> bool {
    if cfg!(target_os = "linux") { pid != 0 && Path::new(&format!("/proc/{pid}")).exists() } else { true }
}

/// Writes marker `name` with `text` into run folder `run` (a temporary file, then renamed).
pub fn write(run: &Path, name: &str, text: &str) -> std::io::Result<()> {
    crisp_expert::write_atomically(&run.join(name), text.as_bytes())
}

/// Removes marker `name` from run folder `run`, if it is there.
pub fn remove(run: &Path, name: &str) -> std::io::Result<()> {
    match std::fs::remove_file(run.join(name)) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(e),
        _ => Ok(()),
    }
}
