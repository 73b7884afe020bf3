//! The rope's poke expert (appendix "Generating expert demonstrations", rope manipulation):
//! find the cylinder farthest from its goal position and poke it toward the goal; repeat until
//! the rope is within the threshold or the poke budget is spent. On the anchored rope the goal's
//! hinge angles are turned into positions from the anchor, and only cylinders 4-14 are poked
//! (`RopeConfig::poke_from`), as the authors' expert does.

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

/// The expert's poke for rope state `observation` and goal `goal` (the free rope's 30 positions,
/// or the anchored rope's hinge angles): behind the cylinder farthest from its goal position,
/// toward it. A cylinder nearer its goal than the drag length is pushed only that far: the
/// pusher starts farther back and meets it late. When the rope leaves no room for the pusher
/// behind that cylinder, the next farthest is poked.
pub fn poke(rope: &RopeConfig, expert: &RopeExpertConfig, observation: &[f32], goal: &[f32]) -> Poke {
    let goal: Vec<f32> = rope.chain_of_angles(goal).map_or_else(|| goal.to_vec(), |(points, _)| points.into_iter().flatten().collect());
    let mut order: Vec<(usize, f32)> =
        (rope.poke_from.min(rope.links - 1)..rope.links).map(|i| (i, (goal[2 * i] - observation[2 * i]).hypot(goal[2 * i + 1] - observation[2 * i + 1]))).collect();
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
    fn on_the_anchored_rope_the_expert_solves_nearly_every_instance_poking_only_the_free_end() {
        let rope = RopeConfig::anchored();
        let mut env = RopeEnv::with_config(rope.clone());
        let config = RopeExpertConfig::default();
        let demos: Vec<_> = (0..20).filter_map(|k| demo(&mut env, k, &config).ok()).collect();
        assert!(demos.len() >= 19, "{} of 20", demos.len());
        for d in &demos {
            for (obs, a) in d.observations.iter().zip(&d.actions) {
                let p = Poke::from_action(&rope, a);
                // Behind a cylinder of 4..15: nearer one of those than any of 0..4.
                let near = |i: usize| (obs[2 * i] - p.start[0]).hypot(obs[2 * i + 1] - p.start[1]);
                let best = (0..15).min_by(|&a, &b| near(a).total_cmp(&near(b))).expect("cylinders");
                assert!(best >= 3, "a poke at cylinder {best}");
            }
        }
        let mut env = TaskKind::Rope.make();
        for d in demos.iter().take(5) {
            let r = crate::replay(env.as_mut(), d).expect("valid demo");
            assert!(r.success && r.max_state_error < 1e-4, "{r:?}");
        }
    }

    #[test]
    fn the_poke_expert_solves_nearly_every_instance_and_its_demos_replay() {
        let mut env = RopeEnv::new();
        let config = RopeExpertConfig::default();
        let demos: Vec<_> = (0..30).filter_map(|k| demo(&mut env, k, &config).ok()).collect();
        assert!(demos.len() >= 28, "{} of 30", demos.len());
        let mut env = TaskKind::RopeFree.make();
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
