//! One epoch of Algorithm 2 as a short sequence of phases: the `D_g` rebuild (every `p` epochs,
//! for PIP methods), the training episode, the gradient updates, the evaluation. Natively each
//! phase runs whole ([`Trainer::step_epoch`]: PIP over every demo in parallel, the two levels'
//! updates on two threads). The web build has no threads and must give each frame back within
//! its budget, so there an [`EpochWork`] is [`sliced`](EpochWork::sliced): a few env steps
//! (of a PIP attempt or of the episode) or one update of one level per slice. Both forms give
//! the same epoch (`an_epoch_in_slices_is_the_epoch_in_one_go` checks it).

use web_time::{Duration, Instant};

use super::evaluate::EvalRun;
use super::metrics::CurriculumSnapshot;
use super::rollout::RolloutRun;
use super::update::UpdateSums;
use super::{EpochReport, TrainError, Trainer};
use crate::pip::{self, Parsed};
use crate::primitive::TrainedPrimitive;
use crisp_env::{Env, Split};

/// Env steps per slice of an episode in a sliced epoch: a few milliseconds of the slowest task's
/// physics in a browser.
const SLICE_STEPS: usize = 4;

/// The PIP rebuild of a sliced epoch: one demo's parser at a time, on one env, with the
/// primitive frozen at the rebuild's start.
struct PipWork {
    primitive: TrainedPrimitive,
    config: pip::PipConfig,
    env: Box<dyn Env>,
    parser: Option<pip::Parser>,
    parsed: Vec<Parsed>,
}

enum Phase {
    Start,
    Pip(Box<PipWork>),
    Collect(Box<RolloutRun>),
    /// `done` updates of both levels so far, and whether the high level's half of the next one
    /// comes next (sliced epochs update one level per slice).
    Update {
        done: usize,
        high_next: bool,
        sums: UpdateSums,
    },
    Eval(Box<EvalRun>),
    Done,
}

impl Phase {
    /// The phase's name, as `EpochProfile::longest_slice_phase` and `EpochWork`'s `Debug` give it.
    fn name(&self) -> &'static str {
        match self {
            Phase::Start => "start",
            Phase::Pip(_) => "pip",
            Phase::Collect(_) => "collect",
            Phase::Update { .. } => "update",
            Phase::Eval(_) => "eval",
            Phase::Done => "done",
        }
    }
}

/// An epoch in progress ([`EpochWork::new`], [`Trainer::work_on`]).
pub struct EpochWork {
    sliced: bool,
    phase: Phase,
    report: EpochReport,
    rebuild: bool,
    /// The training episode's steps, success and subgoal reach.
    collected: (usize, bool, Option<f32>),
    /// How long the last slice took.
    last_slice: Duration,
}

impl std::fmt::Debug for EpochWork {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("EpochWork").field("sliced", &self.sliced).field("phase", &self.phase.name()).finish_non_exhaustive()
    }
}

impl EpochWork {
    /// An epoch not begun, to be run by [`Trainer::work_on`]: in whole phases, or `sliced` into
    /// pieces of a few milliseconds (what the web build does).
    pub fn new(sliced: bool) -> Self {
        Self { sliced, phase: Phase::Start, report: EpochReport::default(), rebuild: false, collected: (0, false, None), last_slice: Duration::ZERO }
    }

    /// How long the last slice of this epoch took (zero before the first).
    pub fn last_slice(&self) -> Duration {
        self.last_slice
    }

    /// Whether the epoch runs in small slices (the web build) rather than whole phases.
    pub fn sliced(&self) -> bool {
        self.sliced
    }

    /// Whether the epoch is done.
    pub fn done(&self) -> bool {
        matches!(self.phase, Phase::Done)
    }
}

/// Adds the seconds since `t` to `slot`.
fn add_since(slot: &mut f32, t: Instant) {
    *slot += t.elapsed().as_secs_f32();
}

impl Trainer {
    /// Works on `work` for about `budget` (at least one slice); returns the epoch's report once
    /// it is done. A `work` that is done already returns an empty report. A further slice starts
    /// only if one as long as the last would still end within `budget`, so a call overruns its
    /// budget only when a slice is longer than the one before it.
    pub fn work_on(&mut self, work: &mut EpochWork, budget: Duration) -> Result<Option<EpochReport>, TrainError> {
        let start = Instant::now();
        loop {
            if work.done() {
                return Ok(Some(std::mem::take(&mut work.report)));
            }
            let t = Instant::now();
            self.slice(work)?;
            let last = t.elapsed();
            if work.done() {
                return Ok(Some(std::mem::take(&mut work.report)));
            }
            if start.elapsed() + last >= budget {
                return Ok(None);
            }
        }
    }

    /// Runs one epoch: maybe rebuild `D_g`, collect an episode, update both levels, maybe
    /// evaluate.
    pub fn step_epoch(&mut self) -> Result<EpochReport, TrainError> {
        let mut work = EpochWork::new(false);
        loop {
            if let Some(report) = self.work_on(&mut work, Duration::MAX)? {
                return Ok(report);
            }
        }
    }

    /// One slice of `w` (a whole phase when it is not sliced), its time kept when it is the
    /// epoch's longest (`EpochProfile::longest_slice`).
    fn slice(&mut self, w: &mut EpochWork) -> Result<(), TrainError> {
        let phase = w.phase.name();
        let t = Instant::now();
        let result = self.slice_of_phase(w);
        w.last_slice = t.elapsed();
        let s = w.last_slice.as_secs_f32();
        if w.sliced && s > w.report.profile.longest_slice {
            w.report.profile.longest_slice = s;
            w.report.profile.longest_slice_phase = phase;
        }
        result
    }

    /// [`Self::slice`]'s work.
    fn slice_of_phase(&mut self, w: &mut EpochWork) -> Result<(), TrainError> {
        let t = Instant::now();
        match std::mem::replace(&mut w.phase, Phase::Done) {
            Phase::Start => {
                self.refresh_expert_rows(false);
                w.rebuild = self.rebuilds_d_g();
                w.phase = if w.rebuild && w.sliced {
                    let config = self.config.pip.parser(self.method.parsing);
                    Phase::Pip(Box::new(PipWork { primitive: self.primitive(), config, env: self.config.task.name.make(), parser: None, parsed: Vec::new() }))
                } else {
                    if w.rebuild {
                        let parsed = self.rebuild_d_g()?;
                        add_since(&mut w.report.profile.pip, t);
                        self.pip_rebuilt(w, parsed);
                    }
                    Phase::Collect(Box::new(self.begin_collect()?))
                };
            }
            Phase::Pip(mut p) => {
                let i = p.parsed.len();
                if let Some(demo) = self.demos.get(i) {
                    let parser = p.parser.get_or_insert_with(|| pip::Parser::new(demo, i, &p.config));
                    if parser.step_within(p.env.as_mut(), &p.primitive, demo, SLICE_STEPS)? {
                        let done = p.parser.take().map(pip::Parser::finish).unwrap_or_default();
                        p.parsed.push(done);
                    }
                }
                add_since(&mut w.report.profile.pip, t);
                w.phase = if p.parsed.len() < self.demos.len() {
                    Phase::Pip(p)
                } else {
                    self.install_d_g(&p.parsed);
                    self.pip_rebuilt(w, p.parsed);
                    Phase::Collect(Box::new(self.begin_collect()?))
                };
            }
            Phase::Collect(mut run) => {
                let done = run.advance(self, if w.sliced { SLICE_STEPS } else { usize::MAX })?;
                add_since(&mut w.report.profile.rollout, t);
                w.phase = if done {
                    w.collected = self.store_collected(run.finish());
                    self.env_steps += w.collected.0 as u64;
                    self.refresh_expert_rows(true);
                    Phase::Update { done: 0, high_next: false, sums: UpdateSums::default() }
                } else {
                    Phase::Collect(run)
                };
            }
            Phase::Update { done, high_next, mut sums } => {
                let updates = self.config.budget.updates_per_epoch;
                let ((low, high, disc_low, disc_high), (low_s, high_s)) = if w.sliced {
                    if done < updates {
                        self.update_once(&mut sums, high_next)?;
                    }
                    add_since(&mut w.report.profile.update, t);
                    // One level per slice: the low level's update, then the high level's.
                    let (done, high_next) = if high_next || self.high.is_none() { (done + 1, false) } else { (done, true) };
                    if done < updates {
                        w.phase = Phase::Update { done, high_next, sums };
                        return Ok(());
                    }
                    self.finish_update(sums)
                } else {
                    let stats = self.update()?;
                    add_since(&mut w.report.profile.update, t);
                    stats
                };
                self.epoch += 1;
                let (steps, success, reach) = w.collected;
                let rollout_s = w.report.profile.rollout;
                let update_s = w.report.profile.update;
                let profile = &mut w.report.profile;
                profile.update_low = low_s;
                profile.update_high = high_s;
                let m = &mut w.report.metrics;
                m.epoch = self.epoch;
                m.env_steps = self.env_steps;
                m.train_success = success;
                m.subgoal_reach = reach;
                m.low = low;
                m.high = high;
                m.disc_low = disc_low;
                m.disc_high = disc_high;
                m.env_steps_per_s = steps as f32 / rollout_s.max(1e-9);
                let updates = updates * (1 + usize::from(self.high.is_some()));
                m.updates_per_s = updates as f32 / update_s.max(1e-9);
                w.phase = if self.epoch.is_multiple_of(self.config.budget.eval_every) || self.finished() || w.rebuild {
                    Phase::Eval(Box::new(EvalRun::new(Split::Test.range(), self.config.budget.eval_episodes, None)))
                } else {
                    Phase::Done
                };
            }
            Phase::Eval(mut run) => {
                let done = run.advance(self, if w.sliced { SLICE_STEPS } else { usize::MAX })?;
                add_since(&mut w.report.profile.eval, t);
                if !done {
                    w.phase = Phase::Eval(run);
                    return Ok(());
                }
                let evaluation = run.finish(self);
                if self.epoch.is_multiple_of(self.config.budget.eval_every) || self.finished() {
                    let m = &mut w.report.metrics;
                    m.test_success = Some(evaluation.success());
                    m.success_ever = Some(evaluation.success_ever);
                    m.success_final = Some(evaluation.success_final);
                    m.nonstationarity = evaluation.nonstationarity;
                }
                w.report.snapshot = Some(CurriculumSnapshot {
                    epoch: self.epoch,
                    proposed: evaluation.proposed,
                    d_g: self.d_g.iter().zip(&self.d_g_layouts).map(|(t, &l)| (l, t.subgoal.clone())).collect(),
                });
            }
            Phase::Done => {}
        }
        Ok(())
    }

    /// Records a rebuild's traces and statistics in the epoch's report.
    fn pip_rebuilt(&self, w: &mut EpochWork, parsed: Vec<Parsed>) {
        w.report.metrics.pip = Some(pip::stats(&self.demos, &parsed, &self.spec.subgoal_metric));
        w.report.pip = Some(parsed);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{Method, TrainConfig};

    /// An epoch's report without its timings (which differ run to run).
    fn untimed(mut r: EpochReport) -> EpochReport {
        r.profile = super::super::EpochProfile::default();
        r.metrics.env_steps_per_s = 0.0;
        r.metrics.updates_per_s = 0.0;
        r
    }

    #[test]
    fn an_epoch_in_slices_is_the_epoch_in_one_go() {
        for method in [Method::CrispIrl, Method::Bc] {
            // Epoch 0 rebuilds D_g (PIP over 4 demos); epochs 2 and 4 evaluate.
            let config = TrainConfig::smoke().with(|w| {
                w.method = method;
                w.budget.epochs = 4;
                w.budget.eval_every = 2;
                w.budget.eval_episodes = 2;
                w.budget.updates_per_epoch = 3;
                w.task.demo_count = Some(4);
            });
            let mut whole = Trainer::new(config.clone()).expect("valid");
            let mut sliced = Trainer::new(config).expect("valid");
            for epoch in 0..4 {
                let a = whole.step_epoch().expect("an epoch");
                let mut work = EpochWork::new(true);
                assert!(work.sliced());
                let mut slices = 0;
                let b = loop {
                    slices += 1;
                    if let Some(report) = sliced.work_on(&mut work, Duration::ZERO).expect("a slice") {
                        break report;
                    }
                    assert!(slices < 100_000, "the epoch ends");
                };
                assert!(work.done());
                // Each slice is an attempt, a few env steps or one update: an epoch is many.
                assert!(slices > 10, "{method} epoch {epoch}: {slices} slices");
                // The sliced epoch names its longest slice; the epoch in one go has none.
                let names = ["start", "pip", "collect", "update", "eval"];
                assert!(b.profile.longest_slice > 0.0 && names.contains(&b.profile.longest_slice_phase), "{:?}", b.profile);
                assert_eq!((a.profile.longest_slice, a.profile.longest_slice_phase), (0.0, ""));
                assert_eq!(untimed(a), untimed(b), "{method} epoch {epoch}");
            }
        }
    }
}
