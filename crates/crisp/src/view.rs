//! The learners' view of an observation: what a network and its normalizer take in, taken from
//! the observation where it enters them ([`View`]: the maze's `diagnostics.grid_view` and the
//! table-top tasks' `protocol.observation`). The environment, the demos and the replay keep the
//! observation as the task gives it, so PIP (which resets the task from stored states), the
//! recorders and the workbench see the same data whatever the view.

use std::borrow::Cow;
use std::ops::Range;

use crisp_env::EnvSpec;
use crisp_env::maze::{EGO_OBS_DIM, OBS_DIM, egocentric_observation};
use crisp_env::tabletop::OBS_DIM as TABLETOP_OBS_DIM;

/// How the networks see the maze's wall grid.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, schemars::JsonSchema, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum GridView {
    /// The grid as the observation holds it (the paper's input).
    #[default]
    Absolute,
    /// The grid centred on the gripper ([`crisp_env::maze::egocentric_observation`]): the
    /// gripper position, then a 21x21 map of the walls around its cell (then the faithful
    /// maze's velocity).
    Egocentric,
}

impl GridView {
    /// Whether this view applies to a task of `spec`; the egocentric view needs the maze's
    /// observation (gripper xyz and the 11x11 grid) at its 0.1 m cells (not `maze-small`).
    pub fn check(self, spec: &EnvSpec) -> Result<(), String> {
        match self {
            GridView::Absolute => Ok(()),
            GridView::Egocentric if spec.name == crisp_env::TaskKind::MazeSmall.name() => {
                Err("grid_view = \"egocentric\" reads cells of 0.1 m, and maze-small's are 0.045 m".to_owned())
            }
            GridView::Egocentric if spec.obs_dim >= OBS_DIM && spec.grid_dims == (3..OBS_DIM) => Ok(()),
            GridView::Egocentric => Err(format!("grid_view = \"egocentric\" needs the maze's wall grid, and this task's {}-D observation has none", spec.obs_dim)),
        }
    }

    /// Length of the viewed observation of a `spec` observation.
    pub fn dim(self, spec: &EnvSpec) -> usize {
        match self {
            GridView::Absolute => spec.obs_dim,
            GridView::Egocentric => EGO_OBS_DIM + (spec.obs_dim - OBS_DIM),
        }
    }

    /// Where the wall cells lie in the viewed observation (the range `grid_scale` applies to).
    pub fn grid_dims(self, spec: &EnvSpec) -> Range<usize> {
        match self {
            GridView::Absolute => spec.grid_dims.clone(),
            GridView::Egocentric => 3..EGO_OBS_DIM,
        }
    }

    /// Views rows of observations (`rows * raw_dim` values, row-major).
    pub fn rows(self, observations: &[f32], raw_dim: usize) -> Cow<'_, [f32]> {
        match self {
            GridView::Absolute => Cow::Borrowed(observations),
            GridView::Egocentric => Cow::Owned(observations.chunks_exact(raw_dim).flat_map(egocentric_observation).collect()),
        }
    }
}

/// What the networks see of a table-top observation.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, schemars::JsonSchema, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ObservationView {
    /// The whole observation as the task gives it (ours: the table-top tasks' 20 values, the
    /// appendix's `[dx, o, q, e]`).
    #[default]
    Full,
    /// The authors' 9 values of pick, bin and hollow (`docs/paper-settings.md`): gripper
    /// position, object position, object relative to the gripper (`0..9` of the 20; no
    /// velocities, no finger opening).
    Authors9,
}

/// The tasks whose observation the authors' 9 values are taken from.
const AUTHORS9_TASKS: [&str; 6] = ["pick", "bin", "hollow", "pick-easy", "bin-easy", "hollow-easy"];

/// Length of the authors' table-top observation.
pub const AUTHORS9_DIM: usize = 9;

/// What a level's networks see of an observation: the maze grid's view and the table-top
/// observation's. Each applies to its own tasks only, so at most one of them changes anything.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct View {
    /// How the maze's wall grid is seen.
    pub grid: GridView,
    /// How much of a table-top observation is seen.
    pub observation: ObservationView,
}

impl View {
    /// Whether this view applies to a task of `spec`; the error names the config field.
    pub fn check(self, spec: &EnvSpec) -> Result<(), String> {
        self.grid.check(spec)?;
        match self.observation {
            ObservationView::Full => Ok(()),
            ObservationView::Authors9 if AUTHORS9_TASKS.contains(&spec.name) && spec.obs_dim == TABLETOP_OBS_DIM => Ok(()),
            ObservationView::Authors9 => {
                Err(format!("protocol.observation: \"authors9\" is the 9 values of pick, bin and hollow; task {} has its own {}-D observation only", spec.name, spec.obs_dim))
            }
        }
    }

    /// Length of the viewed observation.
    pub fn dim(self, spec: &EnvSpec) -> usize {
        match self.observation {
            ObservationView::Full => self.grid.dim(spec),
            ObservationView::Authors9 => AUTHORS9_DIM,
        }
    }

    /// Where the wall cells lie in the viewed observation.
    pub fn grid_dims(self, spec: &EnvSpec) -> Range<usize> {
        match self.observation {
            ObservationView::Full => self.grid.grid_dims(spec),
            ObservationView::Authors9 => 0..0,
        }
    }

    /// Views rows of observations (`rows * raw_dim` values, row-major).
    pub fn rows(self, observations: &[f32], raw_dim: usize) -> Cow<'_, [f32]> {
        match self.observation {
            ObservationView::Full => self.grid.rows(observations, raw_dim),
            ObservationView::Authors9 => Cow::Owned(observations.chunks_exact(raw_dim).flat_map(|row| row[..AUTHORS9_DIM].iter().copied()).collect()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crisp_env::TaskKind;

    #[test]
    fn the_egocentric_view_is_the_maze_s_only() {
        let maze = TaskKind::Maze.make().spec().clone();
        assert_eq!(GridView::Egocentric.check(&maze), Ok(()));
        assert_eq!(GridView::Egocentric.dim(&maze), 3 + 21 * 21 + 2, "the velocity follows the map");
        let easy = TaskKind::MazeEasy.make().spec().clone();
        assert_eq!(GridView::Egocentric.check(&easy), Ok(()));
        assert_eq!(GridView::Egocentric.dim(&easy), 3 + 21 * 21);
        let pick = TaskKind::Pick.make().spec().clone();
        let err = GridView::Egocentric.check(&pick).expect_err("pick has no grid");
        assert!(err.contains("egocentric") && err.contains(&format!("{}-D", pick.obs_dim)), "{err}");
        assert_eq!(GridView::Absolute.check(&pick), Ok(()));
    }

    #[test]
    fn rows_are_viewed_one_by_one() {
        let mut env = TaskKind::Maze.make();
        let spec = env.spec().clone();
        let (a, b) = (env.reset(3).observation, env.reset(150).observation);
        let both = [a.clone(), b.clone()].concat();
        let viewed = GridView::Egocentric.rows(&both, spec.obs_dim);
        let dim = GridView::Egocentric.dim(&spec);
        assert_eq!(viewed.len(), 2 * dim);
        assert_eq!(&viewed[..dim], egocentric_observation(&a).as_slice());
        assert_eq!(&viewed[dim..], egocentric_observation(&b).as_slice());
        assert!(matches!(GridView::Absolute.rows(&both, spec.obs_dim), Cow::Borrowed(_)));
    }

    #[test]
    fn the_authors9_view_is_the_first_nine_values_of_the_table_top_tasks_only() {
        let authors = View { observation: ObservationView::Authors9, ..View::default() };
        for task in [TaskKind::Pick, TaskKind::Bin, TaskKind::Hollow] {
            let mut env = task.make();
            let spec = env.spec().clone();
            assert_eq!(authors.check(&spec), Ok(()));
            assert_eq!(authors.dim(&spec), 9);
            let (a, b) = (env.reset(1).observation, env.reset(2).observation);
            let viewed = authors.rows(&[a.clone(), b.clone()].concat(), spec.obs_dim).into_owned();
            assert_eq!(viewed, [&a[..9], &b[..9]].concat(), "{task:?}");
            // Object relative to the gripper, as the authors' third block.
            assert!((0..3).all(|i| (a[6 + i] - (a[3 + i] - a[i])).abs() < 1e-5), "{a:?}");
        }
        for task in [TaskKind::Maze, TaskKind::Rope, TaskKind::Kitchen] {
            let spec = task.make().spec().clone();
            let err = authors.check(&spec).expect_err("not a table-top task");
            assert!(err.contains("protocol.observation") && err.contains(spec.name), "{err}");
        }
    }
}
