//! The rope's poke expert (appendix "Generating expert demonstrations", rope manipulation):
//! find the cylinder farthest from its goal position and poke it toward the goal; repeat until
//! the rope is within the threshold or the poke budget is spent.

use crisp_env::Env;
use crisp_env::rope::{Poke, RopeConfig, RopeEnv};

use crate::{DemoFailure, Episode};

/// Settings of the poke expert.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RopeExpertConfig {
    /// Pokes allowed per demo (the task's horizon is 25; the expert may use more).
    pub max_pokes: usize,
    /// Gap left between the pusher and the cylinder at the start of a poke (m).
    pub back_off: f32,
}

impl Default for RopeExpertConfig {
    fn default() -> Self {
        Self { max_pokes: 40, back_off: 0.004 }
    }
}

/// The expert's poke for rope state `observation` and goal `goal` (both 30 values): behind the
/// cylinder farthest from its goal, toward that goal. A cylinder nearer its goal than the drag
/// length is pushed only that far: the pusher starts farther back and meets it late. When the
/// rope leaves no room for the pusher behind that cylinder, the next farthest is poked.
pub fn poke(rope: &RopeConfig, expert: &RopeExpertConfig, observation: &[f32], goal: &[f32]) -> Poke {
    let mut order: Vec<(usize, f32)> = (0..rope.links).map(|i| (i, (goal[2 * i] - observation[2 * i]).hypot(goal[2 * i + 1] - observation[2 * i + 1]))).collect();
    order.sort_by(|a, b| b.1.total_cmp(&a.1));
    let aim = |&(i, dist): &(usize, f32)| {
        let (dx, dy) = (goal[2 * i] - observation[2 * i], goal[2 * i + 1] - observation[2 * i + 1]);
        let angle = dy.atan2(dx);
        let back = rope.link_radius + rope.pusher_radius + expert.back_off + (rope.drag_length - dist).max(0.0);
        Poke { start: [observation[2 * i] - back * angle.cos(), observation[2 * i + 1] - back * angle.sin()], angle }
    };
    order.iter().map(aim).find(|p| rope.free_start(observation, p.start, p.angle).is_some()).unwrap_or_else(|| aim(&order[0]))
}

/// Runs the expert on instance `instance` until the rope is within the threshold.
pub fn demo(env: &mut RopeEnv, instance: u64, config: &RopeExpertConfig) -> Result<Episode, DemoFailure> {
    let first = env.reset(instance);
    let rope = env.config().clone();
    crate::rollout(env, instance, first, config.max_pokes, |obs| poke(&rope, config, &obs.observation, &obs.desired_goal).to_action(&rope))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crisp_env::TaskKind;

    #[test]
    fn the_poke_expert_solves_nearly_every_instance_and_its_demos_replay() {
        let mut env = RopeEnv::new();
        let config = RopeExpertConfig::default();
        let demos: Vec<_> = (0..30).filter_map(|k| demo(&mut env, k, &config).ok()).collect();
        assert!(demos.len() >= 28, "{} of 30", demos.len());
        let mut env = TaskKind::Rope.make();
        for d in demos.iter().take(5) {
            let r = crate::replay(env.as_mut(), d).expect("valid demo");
            assert!(r.success && r.max_state_error == 0.0, "{r:?}");
        }
    }

    #[test]
    fn the_expert_pokes_the_farthest_cylinder_toward_its_goal() {
        let rope = RopeConfig::default();
        let env = RopeEnv::new();
        let start = env.straight([0.0, 0.0], 0.0);
        let mut goal = start.clone();
        goal[2 * 14 + 1] += 0.2; // the last cylinder should be 0.2 m up
        let p = poke(&rope, &RopeExpertConfig::default(), &start, &goal);
        assert!((p.angle - std::f32::consts::FRAC_PI_2).abs() < 1e-5, "{p:?}");
        assert!((p.start[0] - start[28]).abs() < 1e-5 && p.start[1] < start[29], "behind it: {p:?}");
    }
}
