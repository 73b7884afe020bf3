//! Deterministic evaluation: episodes of the hierarchy ([`Trainer::rollout`]) without
//! exploration, scored under both success rules, with the non-stationarity distance and the
//! proposed subgoals the workbench draws.

use super::metrics::ProposedSubgoals;
use super::{TrainError, Trainer};
use crate::config::SuccessRule;

impl Trainer {
    /// Deterministic evaluation on `episodes` layouts of `range`: success under both rules, the
    /// non-stationarity distance, and the proposed subgoals of the first episodes. Under the
    /// `ever` rule the distance and the proposed subgoals stop where an episode first reaches its
    /// goal (where a training episode ends); the rest of it only scores `final`. With
    /// `redraw_goals`, episode `i` runs its instance toward the goal redrawn by seed
    /// `redraw_goals + i` (a diagnostic: the training mazes toward goals never trained on).
    pub fn evaluate(&mut self, range: std::ops::Range<u64>, episodes: usize, redraw_goals: Option<u64>) -> Result<Evaluation, TrainError> {
        let rule = self.config.protocol.success_rule;
        let (mut ever, mut last) = (0usize, 0usize);
        let mut dist_sum = 0.0f32;
        let mut dist_n = 0usize;
        let mut proposed = Vec::new();
        let span = (range.end - range.start).max(1);
        for i in 0..episodes {
            let layout = range.start + i as u64 % span;
            let mut r = self.rollout(layout, redraw_goals.map(|g| g.wrapping_add(i as u64)), false)?;
            if rule == SuccessRule::Ever
                && let Some(n) = r.subgoals_at_success
            {
                r.subgoals.truncate(n);
                r.reached_states.truncate(n);
                // The subgoal in force when the goal was reached ends there, as in training.
                if let (Some(last), Some(at)) = (r.reached_states.last_mut(), r.achieved_at_success.take()) {
                    *last = at;
                }
            }
            for (subgoal, reached) in r.subgoals.iter().zip(&r.reached_states) {
                dist_sum += self.env.distance_to_subgoal(reached, subgoal);
                dist_n += 1;
            }
            ever += usize::from(r.success_ever);
            last += usize::from(r.success_final);
            if proposed.len() < 10 {
                proposed.push((layout, r.subgoals, r.reached_states));
            }
        }
        let rate = |n: usize| n as f32 / episodes.max(1) as f32;
        Ok(Evaluation { rule, success_ever: rate(ever), success_final: rate(last), nonstationarity: (dist_n > 0).then(|| dist_sum / dist_n as f32), proposed })
    }
}

/// What [`Trainer::evaluate`] measured.
#[derive(Clone, Debug, PartialEq)]
pub struct Evaluation {
    /// The run's success rule, which [`Evaluation::success`] reports.
    pub rule: SuccessRule,
    /// Fraction of episodes that reached the goal at some step.
    pub success_ever: f32,
    /// Fraction of episodes that held the goal at their last step.
    pub success_final: f32,
    /// Mean distance from each subgoal to the state the primitive reached for it.
    pub nonstationarity: Option<f32>,
    /// The first episodes' layouts, subgoals and reached states.
    pub proposed: Vec<ProposedSubgoals>,
}

impl Evaluation {
    /// The success rate under the run's rule.
    pub fn success(&self) -> f32 {
        match self.rule {
            SuccessRule::Ever => self.success_ever,
            SuccessRule::Final => self.success_final,
        }
    }
}
