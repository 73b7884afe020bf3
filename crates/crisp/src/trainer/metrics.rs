//! What an epoch reports: its metrics (one `metrics.csv` row), the curriculum snapshot and the
//! PIP traces of a rebuild.

use crisp_learn::discriminator::DiscriminatorStats;
use crisp_learn::sac::SacLosses;

use crate::pip::{Parsed, PipStats};

/// Averages of what one epoch's updates measured, and the run's evaluation when it ran.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, schemars::JsonSchema, serde::Deserialize)]
pub struct EpochMetrics {
    /// The epoch just finished (1-based).
    pub epoch: usize,
    /// Environment steps so far.
    pub env_steps: u64,
    /// Whether the training episode reached its goal.
    pub train_success: bool,
    /// Fraction of the training episode's subgoals the primitive reached within `c` steps
    /// (`None` for the flat agent): is the primitive learning?
    pub subgoal_reach: Option<f32>,
    /// Success rate on the test layouts (deterministic), when evaluated this epoch, under the
    /// run's success rule (`protocol.success_rule`).
    pub test_success: Option<f32>,
    /// The same evaluation's success at any step (`ever`).
    #[serde(default)]
    pub success_ever: Option<f32>,
    /// The same evaluation's success at the last step (`final`).
    #[serde(default)]
    pub success_final: Option<f32>,
    /// Mean distance between each subgoal and the state the primitive reached (the paper's
    /// non-stationarity metric, Q3), over the evaluation episodes.
    pub nonstationarity: Option<f32>,
    /// The low level's (or the flat agent's) losses.
    pub low: SacLosses,
    /// The high level's losses.
    pub high: Option<SacLosses>,
    /// The low-level discriminator.
    pub disc_low: Option<DiscriminatorStats>,
    /// The high-level discriminator.
    pub disc_high: Option<DiscriminatorStats>,
    /// PIP statistics, when `D_g` was rebuilt this epoch.
    pub pip: Option<PipStats>,
    /// Environment steps per second of this epoch's rollout.
    pub env_steps_per_s: f32,
    /// Gradient updates (both levels) per second this epoch.
    pub updates_per_s: f32,
}

impl EpochMetrics {
    /// The columns of [`EpochMetrics::csv_row`] (`metrics.csv`).
    pub const CSV_HEADER: &'static str = "epoch,env_steps,train_success,subgoal_reach,test_success,nonstationarity,low_critic,low_actor,low_regularizer,low_entropy,high_critic,high_actor,high_regularizer,high_entropy,disc_low_expert,disc_low_policy,disc_high_expert,disc_high_policy,pip_segments_per_demo,pip_mean_subgoal_distance,pip_failed_fraction,env_steps_per_s,updates_per_s,success_ever,success_final";

    /// One `metrics.csv` row; values that were not measured this epoch are empty.
    pub fn csv_row(&self) -> String {
        let opt = |v: Option<f32>| v.map(|x| x.to_string()).unwrap_or_default();
        let high = |f: fn(&SacLosses) -> f32| opt(self.high.as_ref().map(f));
        [
            self.epoch.to_string(),
            self.env_steps.to_string(),
            u8::from(self.train_success).to_string(),
            opt(self.subgoal_reach),
            opt(self.test_success),
            opt(self.nonstationarity),
            self.low.critic.to_string(),
            self.low.actor.to_string(),
            self.low.regularizer.to_string(),
            self.low.entropy.to_string(),
            high(|h| h.critic),
            high(|h| h.actor),
            high(|h| h.regularizer),
            high(|h| h.entropy),
            opt(self.disc_low.as_ref().map(|d| d.expert_mean)),
            opt(self.disc_low.as_ref().map(|d| d.policy_mean)),
            opt(self.disc_high.as_ref().map(|d| d.expert_mean)),
            opt(self.disc_high.as_ref().map(|d| d.policy_mean)),
            opt(self.pip.as_ref().map(|p| p.segments_per_demo)),
            opt(self.pip.as_ref().map(|p| p.mean_subgoal_distance)),
            opt(self.pip.as_ref().map(|p| p.failed_fraction)),
            self.env_steps_per_s.to_string(),
            self.updates_per_s.to_string(),
            opt(self.success_ever),
            opt(self.success_final),
        ]
        .join(",")
    }
}

/// One evaluation episode's curriculum: its layout, the subgoals the high level proposed, and
/// the states the primitive reached for each.
pub type ProposedSubgoals = (u64, Vec<Vec<f32>>, Vec<Vec<f32>>);

/// The subgoals of the curriculum at one point of training.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, schemars::JsonSchema, serde::Deserialize)]
pub struct CurriculumSnapshot {
    /// The epoch.
    pub epoch: usize,
    /// Per evaluation episode: its layout, the subgoals the high level proposed and the states
    /// the primitive reached for each.
    pub proposed: Vec<ProposedSubgoals>,
    /// The `D_g` subgoals in force (with their demo's layout).
    pub d_g: Vec<(u64, Vec<f32>)>,
}

/// Where one epoch's wall time went, in seconds (`crisp train --profile` writes one row per
/// epoch to `profile.csv`). The two levels update at the same time on two threads, so `update`
/// is about the longer of `update_low` and `update_high`, not their sum.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct EpochProfile {
    /// The PIP rebuild of `D_g` (zero in epochs that do not rebuild, and for methods without PIP).
    pub pip: f32,
    /// Collecting the epoch's training episodes (env steps and both levels' actions).
    pub rollout: f32,
    /// Both levels' gradient updates, wall time.
    pub update: f32,
    /// The low level's (or the flat policy's) updates alone.
    pub update_low: f32,
    /// The high level's updates alone (hierarchies only).
    pub update_high: Option<f32>,
    /// The deterministic evaluation (zero in epochs that do not evaluate).
    pub eval: f32,
    /// The longest slice of an epoch trained in slices ([`Trainer::work_on`], the web's
    /// training inside its frames), seconds, and the phase it was in (`start`, `pip`, `collect`,
    /// `update`, `eval`); zero and empty for an epoch trained in one go.
    pub longest_slice: f32,
    pub longest_slice_phase: &'static str,
}

impl EpochProfile {
    /// Header of `profile.csv`.
    pub const CSV_HEADER: &'static str = "epoch,pip_s,rollout_s,update_s,update_low_s,update_high_s,eval_s,total_s";

    /// The epoch's whole time: what the phases above add up to.
    pub fn total(&self) -> f32 {
        self.pip + self.rollout + self.update + self.eval
    }

    /// One `profile.csv` row.
    pub fn csv_row(&self, epoch: usize) -> String {
        let high = self.update_high.map_or(String::new(), |v| format!("{v:.6}"));
        format!("{epoch},{:.6},{:.6},{:.6},{:.6},{high},{:.6},{:.6}", self.pip, self.rollout, self.update, self.update_low, self.eval, self.total())
    }
}

/// What [`Trainer::step_epoch`] produced.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct EpochReport {
    /// Metrics.
    pub metrics: EpochMetrics,
    /// Where the epoch's time went.
    pub profile: EpochProfile,
    /// A curriculum snapshot, at every PIP rebuild and evaluation.
    pub snapshot: Option<CurriculumSnapshot>,
    /// The PIP traces of this epoch's rebuild.
    pub pip: Option<Vec<Parsed>>,
}
