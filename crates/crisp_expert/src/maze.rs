//! The maze expert: an RRT path from the start to the goal, followed by really stepping the
//! task (appendix "Generating expert demonstrations", maze navigation).

use crisp_env::Env;
use crisp_env::maze::{GRID, MazeEnv, distance_to_goal};
use rand_chacha::ChaCha8Rng;

use crate::rrt::{self, CollisionChecker, RrtConfig, path_length, point_at};
use crate::{DemoFailure, Episode};

/// Settings of the maze expert.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MazeExpertConfig {
    /// The planner.
    pub rrt: RrtConfig,
    /// Path length covered per step, as a fraction of the action scale (0.96: the action stays
    /// just inside `[-1, 1]` so it is never clipped).
    pub speed: f32,
}

impl Default for MazeExpertConfig {
    fn default() -> Self {
        Self { rrt: RrtConfig::default(), speed: 0.96 }
    }
}

/// The collision checker of a maze layout, with the gripper radius plus the margin.
pub fn checker(env: &MazeEnv, margin: f32) -> CollisionChecker {
    let cfg = env.config();
    let lo = cfg.cell_size;
    let hi = cfg.cell_size * (GRID - 1) as f32;
    CollisionChecker::new(&cfg.wall_cuboids(env.layout()), cfg.gripper_radius + margin, cfg.gripper_height, [[lo, lo], [hi, hi]])
}

/// Plans a path on `layout` and turns it into a demo by stepping `env`. The path is followed
/// at constant speed; the recorded states are the ones the physics produced.
pub fn demo(env: &mut MazeEnv, layout: u64, config: &MazeExpertConfig, rng: &mut ChaCha8Rng) -> Result<(Episode, Vec<[f32; 2]>), DemoFailure> {
    let first = env.reset(layout);
    let start = [first.achieved_goal[0], first.achieved_goal[1]];
    let goal = [first.desired_goal[0], first.desired_goal[1]];
    let path = rrt::plan(&checker(env, config.rrt.clearance_margin), start, goal, &config.rrt, rng).map_err(|e| DemoFailure::Planner(e.to_string()))?;
    let scale = env.config().action_scale;
    let step_len = config.speed * scale;
    let total = path_length(&path);
    let budget = env.spec().max_episode_steps;
    let mut episode = Episode::starting_at(layout, &first);
    let mut covered = 0.0f32;
    let mut obs = first;
    while covered < total {
        if episode.actions.len() >= budget {
            return Err(DemoFailure::TooLong { steps: budget, distance: distance_to_goal(&obs) });
        }
        covered = (covered + step_len).min(total);
        let target = point_at(&path, covered);
        let p = &obs.achieved_goal;
        let action = vec![(target[0] - p[0]) / scale, (target[1] - p[1]) / scale, 0.0, 0.0];
        let step = env.step(&action).map_err(|e| DemoFailure::Env(e.to_string()))?;
        obs = step.obs;
        episode.record(action, &obs);
    }
    let distance = distance_to_goal(&obs);
    if !env.is_success(&obs.achieved_goal, &obs.desired_goal) {
        return Err(DemoFailure::MissedGoal { distance });
    }
    Ok((episode, path))
}
