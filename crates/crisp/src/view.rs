//! The learners' view of an observation: what a network and its normalizer take in, taken from
//! the observation where it enters them ([`crate::config::TrainConfig::grid_view`]). The
//! environment, the demos and the replay keep the observation as the task gives it, so PIP,
//! the recorders and the workbench see the same data whatever the view.

use std::borrow::Cow;
use std::ops::Range;

use crisp_env::EnvSpec;
use crisp_env::maze::{EGO_OBS_DIM, OBS_DIM, egocentric_observation};

/// How the networks see the maze's wall grid.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum GridView {
    /// The grid as the observation holds it (the paper's input).
    #[default]
    Absolute,
    /// The grid centred on the gripper ([`crisp_env::maze::egocentric_observation`]): the
    /// gripper position, then a 21x21 map of the walls around its cell.
    Egocentric,
}

impl GridView {
    /// Whether this view applies to a task of `spec`; the egocentric view needs the maze's
    /// observation (gripper xyz and the 11x11 grid).
    pub fn check(self, spec: &EnvSpec) -> Result<(), String> {
        match self {
            GridView::Absolute => Ok(()),
            GridView::Egocentric if spec.obs_dim == OBS_DIM && spec.grid_dims == (3..OBS_DIM) => Ok(()),
            GridView::Egocentric => Err(format!("grid_view = \"egocentric\" needs the maze's wall grid, and this task's {}-D observation has none", spec.obs_dim)),
        }
    }

    /// Length of the viewed observation of a `spec` observation.
    pub fn dim(self, spec: &EnvSpec) -> usize {
        match self {
            GridView::Absolute => spec.obs_dim,
            GridView::Egocentric => EGO_OBS_DIM,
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

#[cfg(test)]
mod tests {
    use super::*;
    use crisp_env::TaskKind;

    #[test]
    fn the_egocentric_view_is_the_maze_s_only() {
        let maze = TaskKind::Maze.make().spec().clone();
        assert_eq!(GridView::Egocentric.check(&maze), Ok(()));
        assert_eq!(GridView::Egocentric.dim(&maze), 3 + 21 * 21);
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
        assert_eq!(viewed.len(), 2 * EGO_OBS_DIM);
        assert_eq!(&viewed[..EGO_OBS_DIM], egocentric_observation(&a).as_slice());
        assert_eq!(&viewed[EGO_OBS_DIM..], egocentric_observation(&b).as_slice());
        assert!(matches!(GridView::Absolute.rows(&both, spec.obs_dim), Cow::Borrowed(_)));
    }
}
