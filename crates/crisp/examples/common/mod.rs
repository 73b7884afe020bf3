//! What the maze diagnostics (`maze_difficulty`, `maze_reach`) share: random free points and
//! "does this controller reach that point within so many steps".

use crisp_env::maze::MazeEnv;
use crisp_env::{Env, Observation};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// A random point of the layout `first` was reset on, at least 2.5 cm from every wall, as a full
/// observation (the layout's grid with the gripper moved there).
pub fn free_point(env: &mut MazeEnv, first: &Observation, rng: &mut ChaCha8Rng) -> Vec<f32> {
    loop {
        let mut o = first.observation.clone();
        o[0] = rng.random_range(0.12..0.98f32);
        o[1] = rng.random_range(0.12..0.98f32);
        if env.reset_to_state(&o, &first.desired_goal).is_ok() && env.wall_clearance() > 0.025 {
            return o;
        }
    }
}

/// Whether `act` (observation -> action) brings the gripper from `start` to within the task's
/// 0.05 m of `subgoal` in at most `steps` steps.
pub fn reaches(env: &mut MazeEnv, start: &[f32], desired: &[f32], subgoal: &[f32], steps: usize, mut act: impl FnMut(&[f32]) -> Vec<f32>) -> bool {
    let mut obs = env.reset_to_state(start, desired).expect("a free point resets");
    for _ in 0..steps {
        obs = env.step(&act(&obs.observation)).expect("step").obs;
        if crisp_env::goal_distance(&obs.achieved_goal, subgoal) <= 0.05 {
            return true;
        }
    }
    false
}
