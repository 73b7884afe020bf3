//! Primitive-informed parsing (PIP), Algorithm 1 of the paper, and the parsers it is compared
//! with.
//!
//! PIP re-segments state-only expert demos with the **current** low-level primitive: from the
//! segment's initial state `s_in`, each later demo state `s_i` is handed to the primitive as a
//! subgoal after a reset to `s_in`; if the primitive does not reach it within `c` steps
//! (judged by the task's sparse reward: reached when it is 0), the last reachable state
//! `s_{i-1}` becomes the subgoal of the segment `(s_in, s_{i-1}, g)` and parsing restarts from
//! `s_{i-1}`. The resulting subgoal transitions form `D_g`, the expert data of the high level.
//! Two details Algorithm 1 leaves open are settled here: when nothing past `s_in` is reachable
//! no segment is added (Algorithm 1 would label `s_in` with itself) and parsing restarts from
//! the failing state; and the last segment is closed by the final demo state when the
//! primitive reaches it.
//!
//! [`PipVariant`] selects:
//! - [`PipVariant::Paper`]: Algorithm 1 as printed: the **last reachable** state is the subgoal.
//! - [`PipVariant::Authors`]: the authors' code (paper-settings.md): the **first unreachable**
//!   state is the subgoal label, every state inside the segment is paired with it, and parsing
//!   restarts from the failing index.
//! - [`PipVariant::FixedWindow`]: RPL's parsing: a subgoal every `k` demo states, no rollouts.
//!
//! Besides `D_g`, every parse returns a [`PipTrace`]: each attempt (from which index, which
//! candidate, reached or not, the closest distance, the steps used, the rolled-out path) and the
//! resulting segments. It is the tool for debugging a failed segment.

use crisp_env::{Env, EnvError, GoalMetric};
use crisp_expert::Episode;
use rayon::prelude::*;

/// A low-level policy PIP can roll out: deterministic, shareable across parsing threads.
pub trait Primitive: Sync {
    /// The action for `observation` when pursuing `subgoal` (a point in achieved-goal space).
    fn act(&self, observation: &[f32], subgoal: &[f32]) -> Vec<f32>;

    /// The observation and subgoal lengths it takes, where they are fixed (a trained network's
    /// inputs); `None` for controllers that read only what they need. [`check_fits`] compares
    /// them with an env's before any rollout.
    fn input_dims(&self) -> Option<(usize, usize)> {
        None
    }
}

/// An error unless `primitive` takes the observations and goals of `spec`'s task: a policy of
/// one task handed another task's env is refused here, before it acts.
pub fn check_fits(primitive: &dyn Primitive, spec: &crisp_env::EnvSpec) -> Result<(), EnvError> {
    match primitive.input_dims() {
        Some((o, _)) if o != spec.obs_dim => Err(EnvError::WrongDimension { what: "the task's observation (for this primitive)", got: spec.obs_dim, expected: o }),
        Some((_, g)) if g != spec.goal_dim => Err(EnvError::WrongDimension { what: "the task's goal (for this primitive)", got: spec.goal_dim, expected: g }),
        _ => Ok(()),
    }
}

impl<F: Fn(&[f32], &[f32]) -> Vec<f32> + Sync> Primitive for F {
    fn act(&self, observation: &[f32], subgoal: &[f32]) -> Vec<f32> {
        self(observation, subgoal)
    }
}

/// Which parser builds `D_g`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, schemars::JsonSchema, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PipVariant {
    /// Algorithm 1 of the paper: the last reachable state is the subgoal (the default).
    Paper,
    /// The authors' code: the first unreachable state is the subgoal label of every state of
    /// the segment.
    Authors,
    /// RPL's fixed-window parsing: a subgoal every `k` demo states.
    FixedWindow {
        /// Window length in demo states.
        k: usize,
    },
}

impl std::str::FromStr for PipVariant {
    type Err = String;

    /// `paper`, `authors`, or `window:K` (fixed windows of `K` demo states).
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "paper" => Ok(Self::Paper),
            "authors" => Ok(Self::Authors),
            _ => match s.strip_prefix("window:").map(str::parse::<usize>) {
                Some(Ok(k)) if k > 0 => Ok(Self::FixedWindow { k }),
                _ => Err(format!("unknown PIP variant {s:?} (known: paper, authors, window:K with K >= 1)")),
            },
        }
    }
}

impl std::fmt::Display for PipVariant {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Paper => f.write_str("paper"),
            Self::Authors => f.write_str("authors"),
            Self::FixedWindow { k } => write!(f, "window:{k}"),
        }
    }
}

/// PIP settings.
#[derive(Clone, Debug, PartialEq, serde::Serialize, schemars::JsonSchema, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PipConfig {
    /// The parser (default: the paper's).
    pub variant: PipVariant,
    /// Low-level steps the primitive gets per candidate (paper-settings.md: 15 for the maze, = `c`).
    pub reach_budget: usize,
    /// A candidate within this distance (the subgoal metric) of the segment's start, the
    /// previous subgoal, is skipped: no rollout, never a label (the authors' code: 0.4 on the
    /// kitchen, whose element subgoals would otherwise label states where nothing has moved
    /// yet). 0, the default, skips nothing. The demo's last state is never skipped.
    pub min_subgoal_step: f32,
}

impl Default for PipConfig {
    fn default() -> Self {
        Self { variant: PipVariant::Paper, reach_budget: 15, min_subgoal_step: 0.0 }
    }
}

/// One subgoal transition of `D_g`: `(s, s_g, g)` and the state the segment ends in.
#[derive(Clone, Debug, PartialEq)]
pub struct SubgoalTransition {
    /// The observation the segment starts from (`s_in`, or a state inside the segment).
    pub observation: Vec<f32>,
    /// The subgoal label, in achieved-goal space.
    pub subgoal: Vec<f32>,
    /// The episode's final goal `g`.
    pub goal: Vec<f32>,
    /// The observation of the subgoal's demo state.
    pub next_observation: Vec<f32>,
    /// Demo index of the start state.
    pub from: usize,
    /// Demo index of the subgoal state.
    pub to: usize,
}

/// One rollout of the primitive toward a candidate demo state.
#[derive(Clone, Debug, PartialEq, serde::Serialize, schemars::JsonSchema)]
pub struct Attempt {
    /// Demo index the rollout started from (`s_in`).
    pub from: usize,
    /// Demo index of the candidate subgoal (`s_i`).
    pub candidate: usize,
    /// Whether the primitive reached it within the budget.
    pub reached: bool,
    /// The closest the achieved goal came to the candidate.
    pub closest_distance: f32,
    /// Steps taken (stops early once reached).
    pub steps_used: usize,
    /// Achieved goals along the rollout, the start included.
    pub path: Vec<Vec<f32>>,
}

/// A segment of the parsed demo: the subgoal for the states from `start` is state `end`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, schemars::JsonSchema)]
pub struct Segment {
    /// Demo index of the segment's initial state.
    pub start: usize,
    /// Demo index of its subgoal.
    pub end: usize,
}

/// Everything PIP did on one demo.
#[derive(Clone, Debug, PartialEq, Default, serde::Serialize, schemars::JsonSchema)]
pub struct PipTrace {
    /// Index of the demo in its set.
    pub demo: usize,
    /// Every rollout, in order.
    pub attempts: Vec<Attempt>,
    /// The resulting segments, in order.
    pub segments: Vec<Segment>,
}

impl PipTrace {
    /// The attempts that missed their candidate.
    pub fn failed_attempts(&self) -> impl Iterator<Item = &Attempt> {
        self.attempts.iter().filter(|a| !a.reached)
    }
}

/// The result of parsing one demo.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Parsed {
    /// Its subgoal transitions.
    pub transitions: Vec<SubgoalTransition>,
    /// What happened.
    pub trace: PipTrace,
}

/// The achieved goal a reset to demo state `from` gave, kept for the later attempts from `from`.
#[derive(Clone, Debug)]
struct StartGoal {
    from: usize,
    achieved_goal: Vec<f32>,
}

/// An attempt under way: the primitive rolled out for at most `budget` steps from demo state
/// `from` toward demo state `candidate`, a few env steps at a time ([`Rollout::advance`]) so a
/// caller without threads can spread one attempt over frames.
#[derive(Clone, Debug)]
struct Rollout {
    attempt: Attempt,
    /// The last observation (`None` for an attempt judged at its start without a reset).
    obs: Option<crisp_env::Observation>,
    budget: usize,
}

impl Rollout {
    /// Begins an attempt. `start` is the achieved goal an earlier reset to some demo state gave:
    /// where it is `from`'s and already within reach of the candidate, the attempt is the one a
    /// reset would give (reached, zero steps, a path of the start alone) without the reset, as
    /// resets are deterministic. Otherwise the attempt resets and `start` becomes `from`'s.
    fn begin(env: &mut dyn Env, demo: &Episode, from: usize, candidate: usize, budget: usize, start: &mut Option<StartGoal>) -> Result<Self, EnvError> {
        let subgoal = &demo.achieved_goals[candidate];
        if let Some(s) = start.as_ref().filter(|s| s.from == from && env.subgoal_reached(&s.achieved_goal, subgoal)) {
            let closest_distance = env.distance_to_subgoal(&s.achieved_goal, subgoal);
            let attempt = Attempt { from, candidate, reached: true, closest_distance, steps_used: 0, path: vec![s.achieved_goal.clone()] };
            return Ok(Self { attempt, obs: None, budget });
        }
        let obs = env.reset_to_state(&demo.observations[from], &demo.desired_goals[from])?;
        *start = Some(StartGoal { from, achieved_goal: obs.achieved_goal.clone() });
        let closest_distance = env.distance_to_subgoal(&obs.achieved_goal, subgoal);
        // A state already within reach counts as reached with zero steps.
        let reached = env.subgoal_reached(&obs.achieved_goal, subgoal);
        let attempt = Attempt { from, candidate, reached, closest_distance, steps_used: 0, path: vec![obs.achieved_goal.clone()] };
        Ok(Self { attempt, obs: Some(obs), budget })
    }

    /// Whether the attempt is over: reached, or its budget spent.
    fn finished(&self) -> bool {
        self.attempt.reached || self.attempt.steps_used >= self.budget
    }

    /// Takes up to `steps` more env steps; returns whether the attempt is over. `env` must be
    /// the one it began on, untouched since.
    fn advance(&mut self, env: &mut dyn Env, primitive: &dyn Primitive, demo: &Episode, steps: usize) -> Result<bool, EnvError> {
        let subgoal = &demo.achieved_goals[self.attempt.candidate];
        let mut taken = 0;
        while !self.finished() && taken < steps {
            let Some(obs) = self.obs.as_mut() else { break };
            let action = primitive.act(&obs.observation, subgoal);
            *obs = env.step(&action)?.obs;
            taken += 1;
            let a = &mut self.attempt;
            a.steps_used += 1;
            a.path.push(obs.achieved_goal.clone());
            a.closest_distance = a.closest_distance.min(env.distance_to_subgoal(&obs.achieved_goal, subgoal));
            a.reached = env.subgoal_reached(&obs.achieved_goal, subgoal);
        }
        Ok(self.finished())
    }
}

/// One attempt run to its end, as a [`Parser`] makes it.
#[cfg(test)]
fn attempt(env: &mut dyn Env, primitive: &dyn Primitive, demo: &Episode, from: usize, candidate: usize, budget: usize, start: &mut Option<StartGoal>) -> Result<Attempt, EnvError> {
    let mut r = Rollout::begin(env, demo, from, candidate, budget, start)?;
    r.advance(env, primitive, demo, usize::MAX)?;
    Ok(r.attempt)
}

/// The `D_g` transition from demo state `from` with subgoal `to`.
pub(crate) fn transition(demo: &Episode, from: usize, to: usize) -> SubgoalTransition {
    SubgoalTransition {
        observation: demo.observations[from].clone(),
        subgoal: demo.achieved_goals[to].clone(),
        goal: demo.desired_goals[from].clone(),
        next_observation: demo.observations[to].clone(),
        from,
        to,
    }
}

/// Where a [`Parser`] is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Stage {
    /// Nothing done yet (the primitive's fit is checked first).
    Start,
    /// Trying candidates `i` from `s_in`.
    Scan,
    /// Every candidate tried: the segment toward the final state remains.
    Close,
    /// Finished.
    Done,
}

/// A parse of one demo that advances one primitive attempt at a time ([`Parser::step`]), so a
/// caller without threads (the web build's PIP stepper and trainer) can spread it over frames.
/// [`parse`] runs one to its end; both give the same [`Parsed`]. The demo is handed to every
/// step rather than held, so a parser can live beside the demo it reads.
#[derive(Clone, Debug)]
pub struct Parser {
    config: PipConfig,
    out: Parsed,
    /// The demo's last index.
    last: usize,
    /// The segment's initial state.
    s_in: usize,
    /// Algorithm 1's last reachable candidate (the paper's variant).
    last_reached: usize,
    /// The next candidate.
    i: usize,
    stage: Stage,
    /// The achieved goal of the last reset, for attempts already within reach of it.
    start: Option<StartGoal>,
    /// The attempt under way, when a step ran out of env steps inside it
    /// ([`Parser::step_within`]).
    pending: Option<Rollout>,
}

impl Parser {
    /// A parse of `demo` (number `index` in its set) under `config`, nothing done yet.
    pub fn new(demo: &Episode, index: usize, config: &PipConfig) -> Self {
        let last = demo.observations.len().saturating_sub(1);
        let out = Parsed { transitions: Vec::new(), trace: PipTrace { demo: index, ..PipTrace::default() } };
        Self { config: config.clone(), out, last, s_in: 0, last_reached: 0, i: 1, stage: Stage::Start, start: None, pending: None }
    }

    /// Whether the parse has ended ([`Parser::finish`] then holds everything).
    pub fn done(&self) -> bool {
        self.stage == Stage::Done
    }

    /// Attempts made so far.
    pub fn attempts(&self) -> usize {
        self.out.trace.attempts.len()
    }

    /// The parse so far (all of it once [`Parser::done`]).
    pub fn finish(self) -> Parsed {
        self.out
    }

    fn push_segment(&mut self, demo: &Episode, start: usize, end: usize, all_pairs: bool) {
        self.out.trace.segments.push(Segment { start, end });
        let starts = if all_pairs { start..end } else { start..start + 1 };
        self.out.transitions.extend(starts.map(|s| transition(demo, s, end)));
    }

    /// The authors' skip of candidates too close to the previous subgoal.
    fn skipped(&self, env: &dyn Env, demo: &Episode, i: usize) -> bool {
        self.config.min_subgoal_step > 0.0 && i < self.last && env.distance_to_subgoal(&demo.achieved_goals[i], &demo.achieved_goals[self.s_in]) < self.config.min_subgoal_step
    }

    /// Goes on until one primitive attempt has been made or the parse ends; returns whether it
    /// has ended. `env`, `primitive` and `demo` must be the same at every step.
    pub fn step(&mut self, env: &mut dyn Env, primitive: &dyn Primitive, demo: &Episode) -> Result<bool, EnvError> {
        self.step_within(env, primitive, demo, usize::MAX)
    }

    /// [`Parser::step`], taking at most `env_steps` env steps of the primitive's attempt: a step
    /// that runs out inside an attempt returns `false` and the next goes on with that attempt
    /// where it stopped (`env` untouched in between). Any split of the steps gives the same parse.
    pub fn step_within(&mut self, env: &mut dyn Env, primitive: &dyn Primitive, demo: &Episode, env_steps: usize) -> Result<bool, EnvError> {
        loop {
            match self.stage {
                Stage::Done => return Ok(true),
                Stage::Start => {
                    check_fits(primitive, env.spec())?;
                    if self.last == 0 {
                        self.stage = Stage::Done;
                        continue;
                    }
                    if let PipVariant::FixedWindow { k } = self.config.variant {
                        let k = k.max(1);
                        let mut start = 0;
                        while start < self.last {
                            let end = (start + k).min(self.last);
                            self.push_segment(demo, start, end, false);
                            start = end;
                        }
                        self.stage = Stage::Done;
                        continue;
                    }
                    self.stage = Stage::Scan;
                }
                Stage::Scan => {
                    if self.pending.is_none() {
                        if self.i > self.last {
                            self.stage = Stage::Close;
                            continue;
                        }
                        let i = self.i;
                        if self.skipped(env, demo, i) {
                            self.i += 1;
                            continue;
                        }
                        self.pending = Some(Rollout::begin(env, demo, self.s_in, i, self.config.reach_budget, &mut self.start)?);
                    }
                    let Some(a) = self.advance_pending(env, primitive, demo, env_steps)? else {
                        return Ok(false);
                    };
                    let (i, reached) = (a.candidate, a.reached);
                    self.out.trace.attempts.push(a);
                    if self.config.variant == PipVariant::Authors {
                        if !reached {
                            // The first unreachable state labels every state of the segment;
                            // parsing restarts from it.
                            self.push_segment(demo, self.s_in, i, true);
                            self.s_in = i;
                        }
                        self.i += 1;
                    } else if reached {
                        self.last_reached = i;
                        self.i += 1;
                    } else if self.last_reached > self.s_in {
                        // Unreachable: the last reachable state closes the segment and parsing
                        // goes on from it (Algorithm 1's `s_in <- s_{i-1}`), trying `s_i` again
                        // from there.
                        self.push_segment(demo, self.s_in, self.last_reached, false);
                        self.s_in = self.last_reached;
                    } else {
                        // Not even the next demo state is reachable from s_in: Algorithm 1 would
                        // label s_in with itself. No segment; restart from the failing state, as
                        // the authors' code does. The trace keeps the failed attempt.
                        self.s_in = i;
                        self.last_reached = i;
                        self.i += 1;
                    }
                    return Ok(false);
                }
                Stage::Close => {
                    let (s_in, last) = (self.s_in, self.last);
                    if self.pending.is_none() {
                        if s_in >= last {
                            self.stage = Stage::Done;
                            continue;
                        }
                        if self.config.variant == PipVariant::Authors {
                            self.push_segment(demo, s_in, last, true);
                            self.stage = Stage::Done;
                            continue;
                        }
                        // The scan ends without a segment toward the final state: close it with
                        // one when the primitive reaches the final state from s_in (reusing the
                        // last attempt when it was exactly that one).
                        let tried = self.out.trace.attempts.last().filter(|a| a.from == s_in && a.candidate == last).map(|a| a.reached);
                        if let Some(reached) = tried {
                            if reached {
                                self.push_segment(demo, s_in, last, false);
                            }
                            self.stage = Stage::Done;
                            continue;
                        }
                        self.pending = Some(Rollout::begin(env, demo, s_in, last, self.config.reach_budget, &mut self.start)?);
                    }
                    let Some(a) = self.advance_pending(env, primitive, demo, env_steps)? else {
                        return Ok(false);
                    };
                    let reached = a.reached;
                    self.out.trace.attempts.push(a);
                    if reached {
                        self.push_segment(demo, s_in, last, false);
                    }
                    self.stage = Stage::Done;
                    return Ok(true);
                }
            }
        }
    }

    /// Advances the attempt under way by up to `env_steps`; its [`Attempt`] once it is over.
    fn advance_pending(&mut self, env: &mut dyn Env, primitive: &dyn Primitive, demo: &Episode, env_steps: usize) -> Result<Option<Attempt>, EnvError> {
        let Some(r) = self.pending.as_mut() else { return Ok(None) };
        if r.advance(env, primitive, demo, env_steps)? { Ok(self.pending.take().map(|r| r.attempt)) } else { Ok(None) }
    }
}

/// Parses one demo (see the module docs for the variants): a [`Parser`] run to its end.
pub fn parse(env: &mut dyn Env, primitive: &dyn Primitive, demo: &Episode, index: usize, config: &PipConfig) -> Result<Parsed, EnvError> {
    let mut parser = Parser::new(demo, index, config);
    while !parser.step(env, primitive, demo)? {}
    Ok(parser.finish())
}

/// Parses every demo in parallel. Each worker builds its own env with `make_env`; results are
/// in demo order and do not depend on scheduling.
pub fn parse_all(demos: &[Episode], make_env: &(dyn Fn() -> Box<dyn Env> + Sync), primitive: &dyn Primitive, config: &PipConfig) -> Result<Vec<Parsed>, EnvError> {
    demos.par_iter().enumerate().map_init(make_env, |env, (i, demo)| parse(env.as_mut(), primitive, demo, i, config)).collect()
}

/// Summary statistics of a parse, as logged every PIP rebuild.
#[derive(Clone, Debug, PartialEq, Default, serde::Serialize, schemars::JsonSchema, serde::Deserialize)]
pub struct PipStats {
    /// Mean number of segments per demo.
    pub segments_per_demo: f32,
    /// Mean distance, under the task's subgoal metric, between a segment's start and its
    /// subgoal.
    pub mean_subgoal_distance: f32,
    /// Fraction of attempts that missed.
    pub failed_fraction: f32,
    /// Total primitive steps spent.
    pub rollout_steps: usize,
}

/// Statistics over parsed demos; distances under `metric` (the task's subgoal metric,
/// `EnvSpec::subgoal_metric`).
pub fn stats(demos: &[Episode], parsed: &[Parsed], metric: &GoalMetric) -> PipStats {
    let segments: usize = parsed.iter().map(|p| p.trace.segments.len()).sum();
    let attempts: usize = parsed.iter().map(|p| p.trace.attempts.len()).sum();
    let failed: usize = parsed.iter().map(|p| p.trace.failed_attempts().count()).sum();
    let distances: Vec<f32> =
        parsed.iter().zip(demos).flat_map(|(p, d)| p.trace.segments.iter().map(move |s| metric.distance(&d.achieved_goals[s.start], &d.achieved_goals[s.end]))).collect();
    PipStats {
        segments_per_demo: segments as f32 / parsed.len().max(1) as f32,
        mean_subgoal_distance: distances.iter().sum::<f32>() / distances.len().max(1) as f32,
        failed_fraction: failed as f32 / attempts.max(1) as f32,
        rollout_steps: parsed.iter().flat_map(|p| &p.trace.attempts).map(|a| a.steps_used).sum(),
    }
}

#[cfg(test)]
mod tests;
