//! The registry of tasks by name.

use std::fmt;
use std::str::FromStr;

use crate::Env;
use crate::kitchen::{KitchenConfig, KitchenEnv};
use crate::maze::{MazeConfig, MazeEnv};
use crate::rope::{RopeConfig, RopeEnv};
use crate::tabletop::{TabletopConfig, TabletopEnv, TabletopTask};

/// The tasks this crate provides: the paper's six, the `-easy` variants of the four gripper
/// tasks and the kitchen, `rope-free` and `maze-small`.
///
/// The paper's names are the faithful tasks: a gripper that tracks its command with lag
/// ([`crate::motion::Motion::Tracking`]) and experts that are proportional controllers, so
/// that demos fill most of the horizon, as the authors' do. The `-easy` variants are the
/// earlier tasks, kept with their demos: the gripper moves exactly `0.05 * a` per step and
/// the experts go at full speed until they land, so demos fill 7-22 % of the horizon;
/// `kitchen-easy` also keeps whole 30-D states as its goals and subgoals, where `kitchen` has
/// the task elements' values ([`crate::kitchen::SubgoalSpace`]). `rope` is the authors'
/// anchored rope with hinge-angle goals; `rope-free`, the free chain first built, keeps its
/// demos. `maze-small` is `maze` at the authors' scale (0.045 m cells where `maze` has 0.1 m).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, schemars::JsonSchema, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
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
    /// The maze with exact motion and a full-speed expert.
    MazeEasy,
    /// The faithful maze at the authors' scale: 0.045 m cells over 0.495 m, where `maze` has
    /// 0.1 m cells over 1.1 m ([`MazeConfig::small`]).
    MazeSmall,
    /// Pick and place with exact motion and a full-speed expert.
    PickEasy,
    /// Bin with exact motion and a full-speed expert.
    BinEasy,
    /// Hollow with exact motion and a full-speed expert.
    HollowEasy,
    /// The kitchen with exact motion, a full-speed expert and whole-state subgoals.
    KitchenEasy,
    /// The rope with no anchor and no joint limits, its goals 30 positions.
    RopeFree,
}

impl TaskKind {
    /// All tasks: the paper's six, then the variants.
    pub const ALL: [TaskKind; 13] = [
        TaskKind::Maze,
        TaskKind::Pick,
        TaskKind::Bin,
        TaskKind::Hollow,
        TaskKind::Rope,
        TaskKind::Kitchen,
        TaskKind::MazeEasy,
        TaskKind::PickEasy,
        TaskKind::BinEasy,
        TaskKind::HollowEasy,
        TaskKind::KitchenEasy,
        TaskKind::RopeFree,
        TaskKind::MazeSmall,
    ];

    /// The paper's six tasks.
    pub const PAPER: [TaskKind; 6] = [TaskKind::Maze, TaskKind::Pick, TaskKind::Bin, TaskKind::Hollow, TaskKind::Rope, TaskKind::Kitchen];

    /// The name used on the command line and in demo files.
    pub fn name(self) -> &'static str {
        match self {
            TaskKind::Maze => "maze",
            TaskKind::Pick => "pick",
            TaskKind::Bin => "bin",
            TaskKind::Hollow => "hollow",
            TaskKind::Rope => "rope",
            TaskKind::Kitchen => "kitchen",
            TaskKind::MazeEasy => "maze-easy",
            TaskKind::PickEasy => "pick-easy",
            TaskKind::BinEasy => "bin-easy",
            TaskKind::HollowEasy => "hollow-easy",
            TaskKind::KitchenEasy => "kitchen-easy",
            TaskKind::RopeFree => "rope-free",
            TaskKind::MazeSmall => "maze-small",
        }
    }

    /// The paper's task this is a variant of (itself for the paper's six): the settings of
    /// paper-settings.md (`c`, `T`, `psi`, thresholds) are the paper task's.
    #[must_use]
    pub fn paper_task(self) -> TaskKind {
        match self {
            TaskKind::MazeEasy | TaskKind::MazeSmall => TaskKind::Maze,
            TaskKind::PickEasy => TaskKind::Pick,
            TaskKind::BinEasy => TaskKind::Bin,
            TaskKind::HollowEasy => TaskKind::Hollow,
            TaskKind::KitchenEasy => TaskKind::Kitchen,
            TaskKind::RopeFree => TaskKind::Rope,
            other => other,
        }
    }

    /// Whether this is an `-easy` variant (`rope-free` and `maze-small` are variants, not easy
    /// ones).
    pub fn is_easy(self) -> bool {
        self != self.paper_task() && !matches!(self, TaskKind::RopeFree | TaskKind::MazeSmall)
    }

    /// Whether this is a maze (faithful or easy).
    pub fn is_maze(self) -> bool {
        self.paper_task() == TaskKind::Maze
    }

    /// A fresh environment of this task with its default configuration.
    pub fn make(self) -> Box<dyn Env> {
        if let Some(config) = self.tabletop_config() {
            return Box::new(TabletopEnv::with_config(config));
        }
        match (self, self.maze_config()) {
            (_, Some(config)) => Box::new(MazeEnv::with_config(config)),
            (TaskKind::Rope | TaskKind::RopeFree, None) => Box::new(RopeEnv::with_config(self.rope_config().unwrap_or_default())),
            _ => Box::new(KitchenEnv::with_config(self.kitchen_config().unwrap_or_default())),
        }
    }

    /// The rope configuration of a rope variant: [`RopeConfig::anchored`] for `rope`, the free
    /// chain ([`RopeConfig::default`]) for `rope-free`; `None` for the other tasks.
    pub fn rope_config(self) -> Option<RopeConfig> {
        match self {
            TaskKind::Rope => Some(RopeConfig::anchored()),
            TaskKind::RopeFree => Some(RopeConfig::default()),
            _ => None,
        }
    }

    /// The kitchen configuration of a kitchen variant: [`KitchenConfig::easy`] for
    /// `kitchen-easy`, the faithful default for `kitchen`; `None` for the other tasks.
    pub fn kitchen_config(self) -> Option<KitchenConfig> {
        match self {
            TaskKind::Kitchen => Some(KitchenConfig::default()),
            TaskKind::KitchenEasy => Some(KitchenConfig::easy()),
            _ => None,
        }
    }

    /// The maze configuration of a maze variant: [`MazeConfig::easy`] for `maze-easy`,
    /// [`MazeConfig::small`] for `maze-small`, the faithful default for `maze`; `None` for the
    /// other tasks. The one place where a maze
    /// variant's configuration is chosen (envs, experts, reference primitives).
    pub fn maze_config(self) -> Option<MazeConfig> {
        match self {
            TaskKind::MazeEasy => Some(MazeConfig::easy()),
            TaskKind::MazeSmall => Some(MazeConfig::small()),
            TaskKind::Maze => Some(MazeConfig::default()),
            _ => None,
        }
    }

    /// The table-top configuration of a table-top variant: [`TabletopConfig::easy`] for the
    /// `-easy` ones, [`TabletopConfig::new`] for the faithful ones; `None` for the other tasks.
    pub fn tabletop_config(self) -> Option<TabletopConfig> {
        let task = self.tabletop()?;
        Some(if self.is_easy() { TabletopConfig::easy(task) } else { TabletopConfig::new(task) })
    }

    /// The kitchen configuration of a task whose goals and subgoals are task-element values
    /// (`kitchen`, [`crate::kitchen::SubgoalSpace::Elements`]), built once and shared: what the
    /// viewers read every frame. `None` for every other task.
    pub fn element_goals(self) -> Option<&'static KitchenConfig> {
        static KITCHEN: std::sync::OnceLock<Option<KitchenConfig>> = std::sync::OnceLock::new();
        if self != TaskKind::Kitchen {
            return None;
        }
        KITCHEN.get_or_init(|| TaskKind::Kitchen.kitchen_config().filter(|c| c.subgoal_space == crate::kitchen::SubgoalSpace::Elements)).as_ref()
    }

    /// The unit of the task's goal and subgoal distances, for display: metres, but radians on
    /// the kitchen and the anchored rope (their goals are joint angles); `kitchen-easy`'s
    /// subgoal metric scales a grip distance in beside the angles, so it has none (its
    /// threshold is 0.3).
    pub fn distance_unit(self) -> &'static str {
        match self {
            TaskKind::Kitchen | TaskKind::Rope => "rad",
            TaskKind::KitchenEasy => "",
            _ => "m",
        }
    }

    /// The table-top task this is, if it is one (faithful or easy).
    pub fn tabletop(self) -> Option<TabletopTask> {
        match self.paper_task() {
            TaskKind::Pick => Some(TabletopTask::Pick),
            TaskKind::Bin => Some(TabletopTask::Bin),
            TaskKind::Hollow => Some(TabletopTask::Hollow),
            _ => None,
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
#[error("unknown task {0:?} (known: maze, pick, bin, hollow, rope, kitchen, maze-easy, pick-easy, bin-easy, hollow-easy, kitchen-easy, rope-free)")]
pub struct UnknownTask(pub String);

impl FromStr for TaskKind {
    type Err = UnknownTask;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        TaskKind::ALL.into_iter().find(|t| t.name() == s).ok_or_else(|| UnknownTask(s.to_owned()))
    }
}
