//! One level of the hierarchy (or the flat agent): its SAC learner, normalizers, replays and
//! random stream, and the map between subgoals and the high level's `[-1, 1]` actions.

use crisp_env::EnvSpec;
use crisp_learn::normalizer::Normalizer;
use crisp_learn::replay::{Dims, Replay};
use crisp_learn::sac::{Sac, SacConfig};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::config::TrainConfig;
use crate::view::View;

/// A learner of one level with its normalizers and replay.
pub(crate) struct Level {
    pub(crate) sac: Sac,
    pub(crate) obs_norm: Normalizer,
    pub(crate) goal_norm: Normalizer,
    pub(crate) replay: Replay,
    /// The expert transitions of this level, HER-relabeled like `replay` and mixed into every
    /// RL batch (`expert_rl_rows`); rebuilt with `D_g`.
    pub(crate) expert: Replay,
    pub(crate) rng: ChaCha8Rng,
    /// Length of an observation as the task gives it (the replay's rows).
    pub(crate) obs_dim: usize,
    pub(crate) goal_dim: usize,
    pub(crate) action_dim: usize,
    /// What the networks and `obs_norm` see of an observation ([`TrainConfig::view`]).
    pub(crate) view: View,
    /// Length of the viewed observation (`obs_norm`'s).
    pub(crate) view_dim: usize,
}

impl Level {
    /// `her_window`: relabeled goals from at most this many steps ahead (`None`: HER's rest of
    /// the episode).
    /// The learner trains on `device` (the run's, [`TrainConfig::device`]).
    pub(crate) fn new(device: &crisp_learn::Device, spec: &EnvSpec, action_dim: usize, sac: SacConfig, config: &TrainConfig, her_window: Option<usize>, seed: u64) -> Self {
        let (obs_dim, goal_dim) = (spec.obs_dim, spec.goal_dim);
        let view = config.view();
        let view_dim = view.dim(spec);
        Self {
            sac: Sac::on(device, view_dim + goal_dim, action_dim, sac, seed),
            obs_norm: Normalizer::new(view_dim, config.normalizer.learner()).with_scale(view.grid_dims(spec), config.normalizer.grid_scale),
            goal_norm: Normalizer::new(goal_dim, config.normalizer.learner()),
            replay: Replay::new(Dims { obs: obs_dim, goal: goal_dim, action: action_dim }, config.budget.replay_capacity, true).with_future_window(her_window),
            expert: Replay::new(Dims { obs: obs_dim, goal: goal_dim, action: action_dim }, usize::MAX, true).with_future_window(her_window),
            rng: ChaCha8Rng::seed_from_u64(seed ^ 0x5eed),
            obs_dim,
            goal_dim,
            action_dim,
            view,
            view_dim,
        }
    }

    /// Width of a network input row: the viewed observation and the goal.
    pub(crate) fn in_dim(&self) -> usize {
        self.view_dim + self.goal_dim
    }

    /// Feeds rows of observations (as the task gives them) to `obs_norm`'s statistics.
    pub(crate) fn update_obs_norm(&mut self, obs: &[f32]) {
        let viewed = self.view.rows(obs, self.obs_dim);
        self.obs_norm.update(&viewed);
    }

    /// `[norm(view(obs)), norm(goal)]` rows.
    pub(crate) fn input(&self, obs: &[f32], goals: &[f32]) -> Vec<f32> {
        let rows = obs.len() / self.obs_dim;
        let mut o = self.view.rows(obs, self.obs_dim).into_owned();
        let mut g = goals.to_vec();
        self.obs_norm.normalize(&mut o);
        self.goal_norm.normalize(&mut g);
        let d = self.view_dim;
        let mut out = Vec::with_capacity(rows * self.in_dim());
        for r in 0..rows {
            out.extend_from_slice(&o[r * d..(r + 1) * d]);
            out.extend_from_slice(&g[r * self.goal_dim..(r + 1) * self.goal_dim]);
        }
        out
    }

    pub(crate) fn act(&self, obs: &[f32], goal: &[f32], deterministic: bool, rng: &mut ChaCha8Rng) -> Vec<f32> {
        self.sac.act(&self.input(obs, goal), 1, deterministic, rng)
    }

    /// Exploration: SAC's sample plus Gaussian noise, or a uniform action with `random_eps`.
    /// Where a rate is 0 it draws nothing, so with both at 0 (the authors' sampler) an explored
    /// action is exactly the policy's own sample.
    pub(crate) fn explore(&self, obs: &[f32], goal: &[f32], config: &TrainConfig, rng: &mut ChaCha8Rng) -> Vec<f32> {
        let (random_eps, noise_eps) = (config.protocol.random_eps, config.protocol.noise_eps);
        if random_eps > 0.0 && rng.random_bool(random_eps) {
            return (0..self.action_dim).map(|_| rng.random_range(-1.0..1.0)).collect();
        }
        let sample = self.act(obs, goal, false, rng);
        if noise_eps == 0.0 {
            return sample;
        }
        sample
            .into_iter()
            .map(|a| {
                let n: f32 = StandardNormal.sample(rng);
                (a + noise_eps * n).clamp(-1.0, 1.0)
            })
            .collect()
    }
}

/// Maps a subgoal between goal space and the high level's `[-1, 1]` actions: linearly onto the
/// goal box, or, where the task snaps subgoals (`EnvSpec::subgoal_snap`, the kitchen's
/// elements), each value to one of its two by the action's sign.
#[derive(Clone, Debug)]
pub(crate) struct GoalBox {
    pub(crate) low: Vec<f32>,
    pub(crate) high: Vec<f32>,
    /// Per value: `[at or below 0, above 0]`.
    pub(crate) snap: Option<Vec<[f32; 2]>>,
}

impl GoalBox {
    /// The box of a task's goals.
    pub(crate) fn of(spec: &crisp_env::EnvSpec) -> Self {
        Self { low: spec.goal_low.clone(), high: spec.goal_high.clone(), snap: spec.subgoal_snap.clone() }
    }

    pub(crate) fn to_goal(&self, action: &[f32]) -> Vec<f32> {
        if let Some(snap) = &self.snap {
            return action.iter().zip(snap).map(|(a, [off, on])| if *a > 0.0 { *on } else { *off }).collect();
        }
        action.iter().zip(self.low.iter().zip(&self.high)).map(|(a, (l, h))| l + (a.clamp(-1.0, 1.0) + 1.0) * 0.5 * (h - l)).collect()
    }

    /// The action of a goal-space point: the inverse of the linear map; under snapping, the
    /// linear map from the `off` value (-1) to the `on` value (1), so a snapped subgoal maps to
    /// +-1 and a value between the two (a demo state mid-push) in between.
    pub(crate) fn to_action(&self, goal: &[f32]) -> Vec<f32> {
        if let Some(snap) = &self.snap {
            return goal.iter().zip(snap).map(|(g, [off, on])| if on == off { 0.0 } else { (2.0 * (g - off) / (on - off) - 1.0).clamp(-1.0, 1.0) }).collect();
        }
        goal.iter().zip(self.low.iter().zip(&self.high)).map(|(g, (l, h))| if h > l { (2.0 * (g - l) / (h - l) - 1.0).clamp(-1.0, 1.0) } else { 0.0 }).collect()
    }
}

#[cfg(test)]
mod tests {
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    use super::*;

    #[test]
    fn kitchen_subgoals_snap_each_element_to_closed_or_goal_by_the_action_s_sign() {
        let spec = crisp_env::TaskKind::Kitchen.make().spec().clone();
        let goals = GoalBox::of(&spec);
        assert_eq!(goals.to_goal(&[0.3, -0.2]), vec![-0.75, 0.0]);
        assert_eq!(goals.to_goal(&[-1.0, 1.0]), vec![0.0, -0.88]);
        assert_eq!(goals.to_goal(&[0.0, 0.01]), vec![0.0, -0.88], "0 is the closed side");
        // Back: the snapped values are +-1, a half-open microwave in between.
        assert_eq!(goals.to_action(&[-0.75, 0.0]), vec![1.0, -1.0]);
        assert!((goals.to_action(&[-0.375, -0.88])[0]).abs() < 1e-6);
        // Every other task keeps the linear box.
        let maze = crisp_env::TaskKind::Maze.make().spec().clone();
        let boxed = GoalBox::of(&maze);
        let back = boxed.to_goal(&boxed.to_action(&[0.3, 0.4, 0.02]));
        assert!((back[0] - 0.3).abs() < 1e-5 && (back[1] - 0.4).abs() < 1e-5, "{back:?}");
    }

    #[test]
    fn with_both_rates_at_0_an_explored_action_is_the_policy_s_own_sample() {
        let spec = crisp_env::TaskKind::Pick.make().spec().clone();
        let quiet = TrainConfig::smoke().with(|w| {
            w.protocol.random_eps = 0.0;
            w.protocol.noise_eps = 0.0;
        });
        let level = Level::new(&crisp_learn::train_device(), &spec, spec.action_dim, quiet.low_sac(), &quiet, None, 3);
        let obs: Vec<f32> = (0..spec.obs_dim).map(|i| (i as f32 * 0.37).sin()).collect();
        let goal = vec![0.1, -0.1, 0.3];
        let (mut a, mut b) = (ChaCha8Rng::seed_from_u64(9), ChaCha8Rng::seed_from_u64(9));
        for _ in 0..20 {
            assert_eq!(level.explore(&obs, &goal, &quiet, &mut a), level.act(&obs, &goal, false, &mut b));
        }
        // Our default perturbs the samples.
        let ours = TrainConfig::smoke();
        let (mut a, mut b) = (ChaCha8Rng::seed_from_u64(9), ChaCha8Rng::seed_from_u64(9));
        let differ = (0..20).filter(|_| level.explore(&obs, &goal, &ours, &mut a) != level.act(&obs, &goal, false, &mut b)).count();
        assert!(differ > 0);
    }
}
