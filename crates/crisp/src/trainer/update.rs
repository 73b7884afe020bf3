//! The per-epoch gradient updates of both levels (Algorithm 2, lines 9-14): SAC on a batch of
//! the level's replay (HER-relabeled, with `expert_rl_rows` from its expert replay), the
//! discriminator of Eq. 1 / Eq. 2 where the level's regularizer is the LSGAN one, and the
//! actor's regularized loss (Eq. 3-4 adversarial, Eq. 5-6 BC). The two levels update at the
//! same time, the high level on a named scoped thread; the web build's epochs in slices update
//! them one batch of one level at a time ([`Trainer::update_once`]).

use crisp_learn::bc::{Bc, Reduction};
use crisp_learn::discriminator::{Discriminator, DiscriminatorStats, ExpertAndPolicy};
use crisp_learn::replay::future_p;
use crisp_learn::sac::{ActorRegularizer, Batch, SacLosses};
use rand::Rng;

use super::level::Level;
use super::{ExpertRow, TrainError, Trainer, sparse_reward};
use crate::config::{DiscPolicyStates, TrainConfig};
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

/// Running sums of one level's updates within an epoch, and the seconds they took.
#[derive(Default)]
pub(super) struct LevelSums {
    losses: SacLosses,
    disc: Option<DiscriminatorStats>,
    seconds: f32,
}

impl LevelSums {
    /// The means over an epoch's `updates_per_epoch` updates.
    fn mean(mut self, config: &TrainConfig) -> LevelStats {
        let k = config.budget.updates_per_epoch.max(1) as f32;
        let sum = &mut self.losses;
        for v in [&mut sum.critic, &mut sum.actor, &mut sum.regularizer, &mut sum.entropy, &mut sum.q_mean] {
            *v /= k;
        }
        if let Some(d) = &mut self.disc {
            d.loss /= k;
            d.expert_mean /= k;
            d.policy_mean /= k;
        }
        (self.losses, self.disc)
    }
}

/// Both levels' running sums within an epoch updated in slices ([`Trainer::update_once`]).
#[derive(Default)]
pub(super) struct UpdateSums {
    low: LevelSums,
    high: LevelSums,
}

impl Trainer {
    /// Runs `work` on each level's learner, discriminator and update inputs (the high level's
    /// only in a hierarchy).
    fn with_levels<R>(&mut self, work: impl FnOnce(LevelJob<'_>, Option<LevelJob<'_>>, &TrainConfig) -> R) -> R {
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
        let low = LevelJob { level: &mut self.low, disc: &mut self.disc_low, job: low_job };
        let high = self.high.as_mut().map(|level| LevelJob { level, disc: &mut self.disc_high, job: high_job });
        work(low, high, config)
    }

    /// The per-epoch updates of both levels, the high level on a second named thread.
    /// Returns the stats and each level's seconds (low, high).
    pub(super) fn update(&mut self) -> Result<(UpdateStats, (f32, Option<f32>)), TrainError> {
        let epoch = self.epoch + 1;
        let (low_result, high_result) = self.with_levels(update_both);
        let (low_result, low_s) = low_result;
        let (high_result, high_s) = high_result.map_or((None, None), |(r, s)| (Some(r), Some(s)));
        let (low_losses, disc_low_stats) = low_result.map_err(|e| e.in_level("low", epoch))?;
        let (high_losses, disc_high_stats) = match high_result.transpose().map_err(|e| e.in_level("high", epoch))? {
            Some((l, d)) => (Some(l), d),
            None => (None, None),
        };
        Ok(((low_losses, high_losses, disc_low_stats, disc_high_stats), (low_s, high_s)))
    }

    /// One update of one level (the high level's when `high`, which a flat agent has not),
    /// added to `sums`: an epoch's updates in slices for the web build, each level's update in a
    /// slice of its own. Each level draws only from its own stream, so the order of the levels'
    /// updates changes nothing.
    pub(super) fn update_once(&mut self, sums: &mut UpdateSums, high: bool) -> Result<(), TrainError> {
        let epoch = self.epoch + 1;
        self.with_levels(|low, high_job, config| {
            let (job, sums, name) = match (high, high_job) {
                (false, _) => (low, &mut sums.low, "low"),
                (true, Some(h)) => (h, &mut sums.high, "high"),
                (true, None) => return Ok(()),
            };
            let t0 = web_time::Instant::now();
            update_once(job.level, job.disc, &job.job, config, sums).map_err(|e| e.in_level(name, epoch))?;
            sums.seconds += t0.elapsed().as_secs_f32();
            Ok(())
        })
    }

    /// What [`Trainer::update_once`]'s `updates_per_epoch` calls measured, as [`Trainer::update`]
    /// reports it.
    pub(super) fn finish_update(&self, sums: UpdateSums) -> (UpdateStats, (f32, Option<f32>)) {
        let (low_s, high_s) = (sums.low.seconds, self.high.is_some().then_some(sums.high.seconds));
        let (low, disc_low) = sums.low.mean(&self.config);
        let (high, disc_high) = if self.high.is_some() {
            let (l, d) = sums.high.mean(&self.config);
            (Some(l), d)
        } else {
            (None, None)
        };
        ((low, high, disc_low, disc_high), (low_s, high_s))
    }
}

/// What one level's epoch of updates gave, and its seconds.
type Timed = (Result<LevelStats, TrainError>, f32);

/// Both levels' updates of an epoch, each level's own time measured. The web has no threads:
/// there the levels update one after the other.
#[cfg(target_arch = "wasm32")]
fn update_both(low: LevelJob<'_>, high: Option<LevelJob<'_>>, config: &TrainConfig) -> (Timed, Option<Timed>) {
    (timed_update(low, config), high.map(|h| timed_update(h, config)))
}

/// Both levels' updates of an epoch, the high level on a named scoped thread, each level's own
/// time measured.
#[cfg(not(target_arch = "wasm32"))]
fn update_both(low: LevelJob<'_>, high: Option<LevelJob<'_>>, config: &TrainConfig) -> (Timed, Option<Timed>) {
    std::thread::scope(|scope| {
        let high_thread = high.map(|h| std::thread::Builder::new().name("crisp-update-high".into()).spawn_scoped(scope, || timed_update(h, config)));
        let low_result = timed_update(low, config);
        let high_result = match high_thread {
            Some(Ok(handle)) => Some(handle.join().unwrap_or_else(|_| (Err(TrainError::Config("the high-level update thread panicked".into())), 0.0))),
            Some(Err(e)) => Some((Err(TrainError::Config(format!("cannot start the high-level update thread: {e}"))), 0.0)),
            None => None,
        };
        (low_result, high_result)
    })
}

/// One level's epoch of updates and the seconds it took (for the epoch profile).
fn timed_update(j: LevelJob<'_>, config: &TrainConfig) -> Timed {
    let LevelJob { level, disc, job } = j;
    let t0 = web_time::Instant::now();
    let result = update_level(level, disc, &job, config);
    (result, t0.elapsed().as_secs_f32())
}

/// One level's learner, discriminator and update inputs.
struct LevelJob<'a> {
    level: &'a mut Level,
    disc: &'a mut Option<Discriminator>,
    job: LevelUpdate<'a>,
}

/// One RL batch of a level: `batch_size - expert_rl_rows` rows of its own replay first, then
/// `expert_rl_rows` of its expert replay (where it has one), HER-relabeled. Returns the batch
/// and how many of its rows are the agent's own.
fn sample_batch(level: &mut Level, config: &TrainConfig, reward: Reward<'_>) -> (Batch, usize) {
    let p = if config.protocol.her_k > 0 { future_p(config.protocol.her_k) } else { 0.0 };
    let from_expert = if level.expert.is_empty() { 0 } else { config.budget.expert_rl_rows };
    let mut s = level.replay.sample(config.budget.batch_size - from_expert, p, &mut level.rng, reward);
    let own = s.len;
    if from_expert > 0 {
        s.append(level.expert.sample(from_expert, p, &mut level.rng, reward));
    }
    (Batch { len: s.len, obs: level.input(&s.obs, &s.goals), actions: s.actions, rewards: s.rewards, next_obs: level.input(&s.next_obs, &s.goals), dones: s.dones }, own)
}

/// The rows one update's regularizer sees.
pub(super) struct RegularizerRows {
    /// `expert_batch` expert rows drawn from the level's expert data: network inputs
    /// (`[norm(view(s)), norm(g)]`) and actions.
    pub(super) expert_input: Vec<f32>,
    pub(super) expert_actions: Vec<f32>,
    pub(super) expert_rows: usize,
    /// The inputs the discriminator sees the policy act on: the expert rows' own
    /// (`disc_policy_states = "expert"`) or the RL batch's replay rows (`"replay"`).
    pub(super) policy_input: Vec<f32>,
    pub(super) policy_rows: usize,
}

impl RegularizerRows {
    /// The inputs of the actor's adversarial term (Eq. 3-4): the expert rows' states, or with
    /// replay states every row the discriminator saw, the replay rows and then the expert's.
    pub(super) fn adversarial_input(&self, mode: DiscPolicyStates) -> (Vec<f32>, usize) {
        match mode {
            DiscPolicyStates::Expert => (self.expert_input.clone(), self.expert_rows),
            DiscPolicyStates::Replay => ([self.policy_input.as_slice(), &self.expert_input].concat(), self.policy_rows + self.expert_rows),
        }
    }
}

/// Draws a level's regularizer rows for one update: `expert_batch` rows of `rows` (with
/// replacement), and the policy's states as `disc_policy_states` says, from `batch`'s first `own`
/// rows (the agent's replay rows) under `"replay"`.
pub(super) fn regularizer_rows(level: &mut Level, rows: &[ExpertRow], config: &TrainConfig, batch: &Batch, own: usize) -> RegularizerRows {
    let n = config.budget.expert_batch.min(rows.len()).max(1);
    let mut eo = Vec::with_capacity(n * level.obs_dim);
    let mut eg = Vec::with_capacity(n * level.goal_dim);
    let mut ea = Vec::with_capacity(n * level.action_dim);
    for _ in 0..n {
        let (o, g, a) = &rows[level.rng.random_range(0..rows.len())];
        eo.extend_from_slice(o);
        eg.extend_from_slice(g);
        ea.extend_from_slice(a);
    }
    let expert_input = level.input(&eo, &eg);
    let (policy_input, policy_rows) = match config.regularizer.disc_policy_states {
        DiscPolicyStates::Expert => (expert_input.clone(), n),
        DiscPolicyStates::Replay => (batch.obs[..own * level.in_dim()].to_vec(), own),
    };
    RegularizerRows { expert_input, expert_actions: ea, expert_rows: n, policy_input, policy_rows }
}

/// `updates_per_epoch` updates of one level; returns the mean losses (and discriminator stats).
fn update_level(level: &mut Level, disc: &mut Option<Discriminator>, job: &LevelUpdate<'_>, config: &TrainConfig) -> Result<LevelStats, TrainError> {
    let mut sums = LevelSums::default();
    for _ in 0..config.budget.updates_per_epoch {
        update_once(level, disc, job, config, &mut sums)?;
    }
    Ok(sums.mean(config))
}

/// One update of one level, added to `sums`; none while its replay is empty.
fn update_once(level: &mut Level, disc: &mut Option<Discriminator>, job: &LevelUpdate<'_>, config: &TrainConfig, sums: &mut LevelSums) -> Result<(), TrainError> {
    if level.replay.is_empty() {
        return Ok(());
    }
    let (batch, own) = sample_batch(level, config, job.reward);
    let losses = if job.regularizer.is_some() && !job.rows.is_empty() {
        let rows = regularizer_rows(level, job.rows, config, &batch, own);
        match job.regularizer {
            Regularizer::Lsgan => {
                let d = disc.as_mut().ok_or_else(|| TrainError::Config("an LSGAN regularizer without its discriminator".into()))?;
                let policy = level.sac.act(&rows.policy_input, rows.policy_rows, false, &mut level.rng);
                let stats = d.update_on(&ExpertAndPolicy {
                    expert_obs: &rows.expert_input,
                    expert_actions: &rows.expert_actions,
                    expert_rows: rows.expert_rows,
                    policy_obs: &rows.policy_input,
                    policy_actions: &policy,
                    policy_rows: rows.policy_rows,
                })?;
                let acc = sums.disc.get_or_insert_with(DiscriminatorStats::default);
                acc.loss += stats.loss;
                acc.expert_mean += stats.expert_mean;
                acc.policy_mean += stats.policy_mean;
                let (input, n) = rows.adversarial_input(config.regularizer.disc_policy_states);
                let reg = d.regularizer(&input, n, job.psi);
                level.sac.update(&batch, Some(&reg as &dyn ActorRegularizer))?
            }
            Regularizer::Bc | Regularizer::Imitation | Regularizer::None => {
                let device = level.sac.device().clone();
                // Pure imitation regresses onto the expert everywhere, at unit weight and
                // by the mean.
                let pure = job.regularizer == Regularizer::Imitation;
                let (weight, reduction) = if pure { (1.0, Reduction::Mean) } else { (job.psi, config.regularizer.bc_reduction) };
                let reg = Bc {
                    obs: &rows.expert_input,
                    actions: &rows.expert_actions,
                    rows: rows.expert_rows,
                    obs_dim: level.in_dim(),
                    action_dim: level.action_dim,
                    weight,
                    q_filter: !pure,
                    reduction,
                    device: &device,
                };
                level.sac.update(&batch, Some(&reg as &dyn ActorRegularizer))?
            }
        }
    } else {
        level.sac.update(&batch, None)?
    };
    let sum = &mut sums.losses;
    sum.critic += losses.critic;
    sum.actor += losses.actor;
    sum.regularizer += losses.regularizer;
    sum.entropy += losses.entropy;
    sum.q_mean += losses.q_mean;
    sum.alpha = losses.alpha;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{DiscPolicyStates, Method};

    /// A crisp-irl trainer at the paper's batch shape (1024 rows, 128 of them from the expert
    /// replay, 128 expert rows for the regularizer) on small networks, after one epoch.
    fn trained_one_epoch(mode: DiscPolicyStates) -> Trainer {
        let mut trainer = Trainer::new(TrainConfig::smoke().with(|w| {
            w.method = Method::CrispIrl;
            w.budget.batch_size = 1024;
            w.budget.expert_rl_rows = 128;
            w.budget.expert_batch = 128;
            w.regularizer.disc_policy_states = mode;
        }))
        .expect("crisp-irl");
        trainer.step_epoch().expect("an epoch");
        trainer
    }

    #[test]
    fn on_replay_states_the_discriminator_sees_896_replay_rows_against_128_expert_rows() {
        let mut trainer = trained_one_epoch(DiscPolicyStates::Replay);
        let reward = sparse_reward(&trainer.spec.subgoal_metric, trainer.spec.distance_threshold);
        let config = trainer.config.clone();
        assert!(!trainer.low.expert.is_empty() && trainer.low_expert.len() >= 2, "D_g gave the primitive expert rows");
        let (batch, own) = sample_batch(&mut trainer.low, &config, &reward);
        assert_eq!((batch.len, own), (1024, 896));
        let rows = regularizer_rows(&mut trainer.low, &trainer.low_expert, &config, &batch, own);
        let width = trainer.low.in_dim();
        assert_eq!((rows.policy_rows, rows.expert_rows), (896, 128));
        assert_eq!(rows.policy_input, batch.obs[..896 * width], "the policy rows are the batch's own replay rows");
        let (adversarial, n) = rows.adversarial_input(DiscPolicyStates::Replay);
        assert_eq!(n, 1024, "the actor's adversarial term runs over every row the discriminator saw");
        assert_eq!(adversarial.len(), 1024 * width);
        assert_eq!(adversarial[896 * width..], rows.expert_input[..]);
        // The update itself runs on those rows.
        trainer.step_epoch().expect("an epoch on replay states");
    }

    #[test]
    fn on_expert_states_the_discriminator_judges_the_policy_on_the_expert_rows_own_states() {
        let mut trainer = trained_one_epoch(DiscPolicyStates::Expert);
        let reward = sparse_reward(&trainer.spec.subgoal_metric, trainer.spec.distance_threshold);
        let config = trainer.config.clone();
        let (batch, own) = sample_batch(&mut trainer.low, &config, &reward);
        let rows = regularizer_rows(&mut trainer.low, &trainer.low_expert, &config, &batch, own);
        assert_eq!((rows.policy_rows, rows.expert_rows), (128, 128));
        assert_eq!(rows.policy_input, rows.expert_input);
        assert_eq!(rows.adversarial_input(DiscPolicyStates::Expert), (rows.expert_input.clone(), 128));
    }
}
