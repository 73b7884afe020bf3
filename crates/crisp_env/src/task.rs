//! The registry of tasks by name.

use std::fmt;
use std::str::FromStr;

use crate::Env;
use crate::maze::MazeEnv;

/// The tasks this crate provides.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TaskKind {
    /// Four-room maze navigation (appendix "Maze navigation task").
    Maze,
}

impl TaskKind {
    /// All tasks.
    pub const ALL: [TaskKind; 1] = [TaskKind::Maze];

    /// The name used on the command line and in demo files.
    pub fn name(self) -> &'static str {
        match self {
            TaskKind::Maze => "maze",
        }
    }

    /// A fresh environment of this task with its default configuration.
    pub fn make(self) -> Box<dyn Env> {
        match self {
            TaskKind::Maze => Box::new(MazeEnv::new()),
        }
    }
}

impl fmt::Display for TaskKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A task name that is not one of [`TaskKind::ALL`].
#[derive(Debug, thiserror::Error)]
#[error("unknown task {0:?} (known: maze)")]
pub struct UnknownTask(pub String);

impl FromStr for TaskKind {
    type Err = UnknownTask;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        TaskKind::ALL
            .into_iter()
            .find(|t| t.name() == s)
            .ok_or_else(|| UnknownTask(s.to_owned()))
    }
}
