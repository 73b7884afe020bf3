//! One level of the hierarchy (or the flat agent): its SAC learner, normalizers, replays and
//! random stream, and the map between subgoals and the high level's `[-1, 1]` actions.

use crisp_env::EnvSpec;
use crisp_learn::normalizer::Normalizer;
use crisp_learn::replay::{Dims, Replay};
use crisp_learn::sac::{Sac, SacConfig};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::config::{GridView, TrainConfig};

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
    /// What the networks and `obs_norm` see of an observation ([`TrainConfig::grid_view`]).
    pub(crate) view: GridView,
    /// Length of the viewed observation (`obs_norm`'s).
    pub(crate) view_dim: usize,
}

impl Level {
    /// `her_window`: relabeled goals from at most this many steps ahead (`None`: HER's rest of
    /// the episode).
    pub(crate) fn new(spec: &EnvSpec, action_dim: usize, sac: SacConfig, config: &TrainConfig, her_window: Option<usize>, seed: u64) -> Self {
        let (obs_dim, goal_dim) = (spec.obs_dim, spec.goal_dim);
        let view = config.diagnostics.grid_view;
        let view_dim = view.dim(spec);
        Self {
            sac: Sac::new(view_dim + goal_dim, action_dim, sac, seed),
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
    pub(crate) fn explore(&self, obs: &[f32], goal: &[f32], config: &TrainConfig, rng: &mut ChaCha8Rng) -> Vec<f32> {
        if rng.random_bool(config.protocol.random_eps) {
            return (0..self.action_dim).map(|_| rng.random_range(-1.0..1.0)).collect();
        }
        self.act(obs, goal, false, rng)
            .into_iter()
            .map(|a| {
                let n: f32 = StandardNormal.sample(rng);
                (a + config.protocol.noise_eps * n).clamp(-1.0, 1.0)
            })
            .collect()
    }
}

/// Maps a subgoal between goal space and the high level's `[-1, 1]` actions.
#[derive(Clone, Debug)]
pub(crate) struct GoalBox {
    pub(crate) low: Vec<f32>,
    pub(crate) high: Vec<f32>,
}

impl GoalBox {
    pub(crate) fn to_goal(&self, action: &[f32]) -> Vec<f32> {
        action.iter().zip(self.low.iter().zip(&self.high)).map(|(a, (l, h))| l + (a.clamp(-1.0, 1.0) + 1.0) * 0.5 * (h - l)).collect()
    }

    pub(crate) fn to_action(&self, goal: &[f32]) -> Vec<f32> {
        goal.iter().zip(self.low.iter().zip(&self.high)).map(|(g, (l, h))| if h > l { (2.0 * (g - l) / (h - l) - 1.0).clamp(-1.0, 1.0) } else { 0.0 }).collect()
    }
}
