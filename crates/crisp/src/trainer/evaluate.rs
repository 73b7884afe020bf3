//! Deterministic evaluation: episodes of the hierarchy ([`Trainer::rollout`]) without
//! exploration, scored under both success rules, with the non-stationarity distance and the
//! proposed subgoals the workbench draws.

use super::metrics::ProposedSubgoals;
use super::rollout::RolloutRun;
use super::{TrainError, Trainer};
use crate::config::SuccessRule;

/// An evaluation in progress, advanced an env step at a time ([`EvalRun::advance`]) for the
/// web build's trainer; [`Trainer::evaluate`] runs one to its end.
pub(super) struct EvalRun {
    range: std::ops::Range<u64>,
    episodes: usize,
    redraw_goals: Option<u64>,
    /// Episodes finished.
    i: usize,
    current: Option<RolloutRun>,
    ever: usize,
    last: usize,
    dist_sum: f32,
    dist_n: usize,
    proposed: Vec<ProposedSubgoals>,
}

impl EvalRun {
    /// An evaluation of `episodes` layouts of `range` (see [`Trainer::evaluate`]).
    pub(super) fn new(range: std::ops::Range<u64>, episodes: usize, redraw_goals: Option<u64>) -> Self {
        Self { range, episodes, redraw_goals, i: 0, current: None, ever: 0, last: 0, dist_sum: 0.0, dist_n: 0, proposed: Vec::new() }
    }

    /// Takes up to `max_steps` env steps (at least one while episodes remain); returns whether
    /// every episode is done.
    pub(super) fn advance(&mut self, t: &mut Trainer, max_steps: usize) -> Result<bool, TrainError> {
        let mut left = max_steps.max(1);
        while self.i < self.episodes && left > 0 {
            let span = (self.range.end - self.range.start).max(1);
            let layout = self.range.start + self.i as u64 % span;
            if self.current.is_none() {
                self.current = Some(RolloutRun::begin(t, layout, self.redraw_goals.map(|g| g.wrapping_add(self.i as u64)), false)?);
            }
            let run = self.current.as_mut().expect("begun above");
            let before = run.steps();
            let done = run.advance(t, left)?;
            left = left.saturating_sub((run.steps() - before).max(1));
            if done {
                let r = self.current.take().expect("running above").finish();
                self.score(t, layout, r);
                self.i += 1;
            }
        }
        Ok(self.i >= self.episodes)
    }

    /// Adds one finished episode. Under the `ever` rule the distance and the proposed subgoals
    /// stop where the episode first reached its goal (where a training episode ends).
    fn score(&mut self, t: &Trainer, layout: u64, mut r: super::rollout::Rollout) {
        if t.config.protocol.success_rule == SuccessRule::Ever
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
            self.dist_sum += t.env.distance_to_subgoal(reached, subgoal);
            self.dist_n += 1;
        }
        self.ever += usize::from(r.success_ever);
        self.last += usize::from(r.success_final);
        if self.proposed.len() < 10 {
            self.proposed.push((layout, r.subgoals, r.reached_states));
        }
    }

    /// What the evaluation measured.
    pub(super) fn finish(self, t: &Trainer) -> Evaluation {
        let rate = |n: usize| n as f32 / self.episodes.max(1) as f32;
        Evaluation {
            rule: t.config.protocol.success_rule,
            success_ever: rate(self.ever),
            success_final: rate(self.last),
            nonstationarity: (self.dist_n > 0).then(|| self.dist_sum / self.dist_n as f32),
            proposed: self.proposed,
        }
    }
}

impl Trainer {
    /// Deterministic evaluation on `episodes` layouts of `range`: success under both rules, the
    /// non-stationarity distance, and the proposed subgoals of the first episodes. Under the
    /// `ever` rule the distance and the proposed subgoals stop where an episode first reaches its
    /// goal (where a training episode ends); the rest of it only scores `final`. With
    /// `redraw_goals`, episode `i` runs its instance toward the goal redrawn by seed
    /// `redraw_goals + i` (a diagnostic: the training mazes toward goals never trained on).
    pub fn evaluate(&mut self, range: std::ops::Range<u64>, episodes: usize, redraw_goals: Option<u64>) -> Result<Evaluation, TrainError> {
        let mut run = EvalRun::new(range, episodes, redraw_goals);
        while !run.advance(self, usize::MAX)? {}
        Ok(run.finish(self))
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
