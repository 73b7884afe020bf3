//! The per-epoch gradient updates of both levels (Algorithm 2, lines 9-14): SAC on a batch of
//! the level's replay (HER-relabeled, with `expert_rl_rows` from its expert replay), the
//! discriminator of Eq. 1 / Eq. 2 where the level's regularizer is the LSGAN one, and the
//! actor's regularized loss (Eq. 3-4 adversarial, Eq. 5-6 BC). The two levels update at the
//! same time, the high level on a named scoped thread.

use crisp_learn::bc::Bc;
use crisp_learn::discriminator::{Discriminator, DiscriminatorStats};
use crisp_learn::replay::future_p;
use crisp_learn::sac::{ActorRegularizer, Batch, SacLosses};
use rand::Rng;

use super::level::Level;
use super::{ExpertRow, TrainError, Trainer, sparse_reward};
use crate::config::TrainConfig;
use crate::method::Regularizer;

/// A reward on (achieved, goal) pairs, shared by the update threads.
type Reward<'a> = &'a (dyn Fn(&[f32], &[f32]) -> f32 + Sync);

/// What one level's updates of an epoch measured: mean losses, and the discriminator's means.
pub(super) type LevelStats = (SacLosses, Option<DiscriminatorStats>);

/// What an epoch's updates measured, per level: the low level's (or the flat agent's) losses,
/// the high level's, and the two discriminators.
pub(super) type UpdateStats = (SacLosses, Option<SacLosses>, Option<DiscriminatorStats>, Option<DiscriminatorStats>);

/// One level's inputs to its updates.
struct LevelUpdate<'a> {
    /// The expert rows of its regularizer.
    rows: &'a [ExpertRow],
    /// Its sparse reward for relabeled goals.
    reward: Reward<'a>,
    /// Its regularizer's weight.
    psi: f32,
    /// Its regularizer.
    regularizer: Regularizer,
}

impl Trainer {
    /// The per-epoch updates of both levels, the high level on a second named thread.
    pub(super) fn update(&mut self) -> Result<UpdateStats, TrainError> {
        let config = &self.config;
        // The high level (and the flat policy) is rewarded on the episode's goal, the low level of
        // a hierarchy on reaching its subgoal.
        let threshold = self.spec.distance_threshold;
        let goal_reward = sparse_reward(&self.spec.goal_metric, threshold);
        let subgoal_reward = sparse_reward(&self.spec.subgoal_metric, threshold);
        let low_job = LevelUpdate {
            rows: &self.low_expert,
            reward: if self.high.is_some() { &subgoal_reward } else { &goal_reward },
            psi: config.regularizer.low_psi.unwrap_or(config.regularizer.psi),
            regularizer: self.method.low,
        };
        let high_job = LevelUpdate { rows: &self.high_expert, reward: &goal_reward, psi: config.regularizer.psi, regularizer: self.method.high };
        let (low, disc_low, high, disc_high) = (&mut self.low, &mut self.disc_low, &mut self.high, &mut self.disc_high);
        // The web has no threads: the levels update one after the other there.
        #[cfg(target_arch = "wasm32")]
        let (low_result, high_result) = (update_level(low, disc_low, &low_job, config), high.as_mut().map(|h| update_level(h, disc_high, &high_job, config)));
        #[cfg(not(target_arch = "wasm32"))]
        let (low_result, high_result) = std::thread::scope(|scope| {
            let high_thread =
                high.as_mut().map(|h| std::thread::Builder::new().name("crisp-update-high".into()).spawn_scoped(scope, || update_level(h, disc_high, &high_job, config)));
            let low_result = update_level(low, disc_low, &low_job, config);
            let high_result = match high_thread {
                Some(Ok(handle)) => Some(handle.join().unwrap_or_else(|_| Err(TrainError::Config("the high-level update thread panicked".into())))),
                Some(Err(e)) => Some(Err(TrainError::Config(format!("cannot start the high-level update thread: {e}")))),
                None => None,
            };
            (low_result, high_result)
        });
        let (low_losses, disc_low_stats) = low_result?;
        let (high_losses, disc_high_stats) = match high_result.transpose()? {
            Some((l, d)) => (Some(l), d),
            None => (None, None),
        };
        Ok((low_losses, high_losses, disc_low_stats, disc_high_stats))
    }
}

/// `updates_per_epoch` updates of one level; returns the mean losses (and discriminator stats).
fn update_level(level: &mut Level, disc: &mut Option<Discriminator>, job: &LevelUpdate<'_>, config: &TrainConfig) -> Result<LevelStats, TrainError> {
    let mut sum = SacLosses::default();
    let mut dsum: Option<DiscriminatorStats> = None;
    let p = if config.protocol.her_k > 0 { future_p(config.protocol.her_k) } else { 0.0 };
    for _ in 0..config.budget.updates_per_epoch {
        if level.replay.is_empty() {
            break;
        }
        let from_expert = if level.expert.is_empty() { 0 } else { config.budget.expert_rl_rows };
        let mut s = level.replay.sample(config.budget.batch_size - from_expert, p, &mut level.rng, job.reward);
        if from_expert > 0 {
            s.append(level.expert.sample(from_expert, p, &mut level.rng, job.reward));
        }
        let batch = Batch { len: s.len, obs: level.input(&s.obs, &s.goals), actions: s.actions, rewards: s.rewards, next_obs: level.input(&s.next_obs, &s.goals), dones: s.dones };
        let losses = if job.regularizer.is_some() && !job.rows.is_empty() {
            let n = config.budget.expert_batch.min(job.rows.len()).max(1);
            let mut eo = Vec::with_capacity(n * level.obs_dim);
            let mut eg = Vec::with_capacity(n * level.goal_dim);
            let mut ea = Vec::with_capacity(n * level.action_dim);
            for _ in 0..n {
                let (o, g, a) = &job.rows[level.rng.random_range(0..job.rows.len())];
                eo.extend_from_slice(o);
                eg.extend_from_slice(g);
                ea.extend_from_slice(a);
            }
            let input = level.input(&eo, &eg);
            match job.regularizer {
                Regularizer::Lsgan => {
                    let d = disc.as_mut().ok_or_else(|| TrainError::Config("an LSGAN regularizer without its discriminator".into()))?;
                    let policy = level.sac.act(&input, n, false, &mut level.rng);
                    let stats = d.update(&input, &ea, &policy, n)?;
                    let acc = dsum.get_or_insert_with(DiscriminatorStats::default);
                    acc.loss += stats.loss;
                    acc.expert_mean += stats.expert_mean;
                    acc.policy_mean += stats.policy_mean;
                    let reg = d.regularizer(&input, n, job.psi);
                    level.sac.update(&batch, Some(&reg as &dyn ActorRegularizer))?
                }
                Regularizer::Bc | Regularizer::Imitation | Regularizer::None => {
                    let device = level.sac.device().clone();
                    // Pure imitation regresses onto the expert everywhere, at unit weight.
                    let pure = job.regularizer == Regularizer::Imitation;
                    let weight = if pure { 1.0 } else { job.psi };
                    let reg = Bc { obs: &input, actions: &ea, rows: n, obs_dim: level.in_dim(), action_dim: level.action_dim, weight, q_filter: !pure, device: &device };
                    level.sac.update(&batch, Some(&reg as &dyn ActorRegularizer))?
                }
            }
        } else {
            level.sac.update(&batch, None)?
        };
        sum.critic += losses.critic;
        sum.actor += losses.actor;
        sum.regularizer += losses.regularizer;
        sum.entropy += losses.entropy;
        sum.q_mean += losses.q_mean;
        sum.alpha = losses.alpha;
    }
    let k = config.budget.updates_per_epoch.max(1) as f32;
    for v in [&mut sum.critic, &mut sum.actor, &mut sum.regularizer, &mut sum.entropy, &mut sum.q_mean] {
        *v /= k;
    }
    if let Some(d) = &mut dsum {
        d.loss /= k;
        d.expert_mean /= k;
        d.policy_mean /= k;
    }
    Ok((sum, dsum))
}
