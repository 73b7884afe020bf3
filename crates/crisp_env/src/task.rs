//! The registry of tasks by name.

use std::fmt;
use std::str::FromStr;

use crate::Env;
use crate::kitchen::KitchenEnv;
use crate::maze::MazeEnv;
use crate::rope::RopeEnv;
use crate::tabletop::{TabletopEnv, TabletopTask};

/// The tasks this crate provides.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TaskKind {
    /// Four-room maze navigation (appendix "Maze navigation task").
    Maze,
    /// Pick and place: lift a block to a goal in the air.
    Pick,
    /// Bin: put a block into a bin.
    Bin,
    /// Hollow: put a square hollow block over a pole.
    Hollow,
    /// Rope: poke a chain of 15 cylinders into a goal shape.
    Rope,
    /// Kitchen: open the microwave and turn the bottom burner knob.
    Kitchen,
}

impl TaskKind {
    /// All tasks.
    pub const ALL: [TaskKind; 6] = [TaskKind::Maze, TaskKind::Pick, TaskKind::Bin, TaskKind::Hollow, TaskKind::Rope, TaskKind::Kitchen];

    /// The name used on the command line and in demo files.
    pub fn name(self) -> &'static str {
        match self {
            TaskKind::Maze => "maze",
            TaskKind::Pick => "pick",
            TaskKind::Bin => "bin",
            TaskKind::Hollow => "hollow",
            TaskKind::Rope => "rope",
            TaskKind::Kitchen => "kitchen",
        }
    }

    /// A fresh environment of this task with its default configuration.
    pub fn make(self) -> Box<dyn Env> {
        match (self, self.tabletop()) {
            (_, Some(task)) => Box::new(TabletopEnv::new(task)),
            (TaskKind::Rope, None) => Box::new(RopeEnv::new()),
            (TaskKind::Kitchen, None) => Box::new(KitchenEnv::new()),
            _ => Box::new(MazeEnv::new()),
        }
    }

    /// The table-top task this is, if it is one.
    pub fn tabletop(self) -> Option<TabletopTask> {
        match self {
            TaskKind::Maze | TaskKind::Rope | TaskKind::Kitchen => None,
            TaskKind::Pick => Some(TabletopTask::Pick),
            TaskKind::Bin => Some(TabletopTask::Bin),
            TaskKind::Hollow => Some(TabletopTask::Hollow),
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
#[error("unknown task {0:?} (known: maze, pick, bin, hollow, rope, kitchen)")]
pub struct UnknownTask(pub String);

impl FromStr for TaskKind {
    type Err = UnknownTask;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        TaskKind::ALL.into_iter().find(|t| t.name() == s).ok_or_else(|| UnknownTask(s.to_owned()))
    }
}
