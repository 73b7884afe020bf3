//! One episode of the hierarchy (the problem formulation of Section 3): every `c` steps the
//! high level proposes a subgoal `s_g` in achieved-goal space, the low level acts toward it for
//! at most `c` steps (stopping once it is reached, unless `protocol.low_stop_on_reach` is off or
//! the success rule is `final`) with the sparse reward `r_in = -1(||s_t - s_g|| > delta)`, and
//! the high level's transition ends in the state the low level reached, with
//! `r_ex = -1(||s_t - g|| > delta)`. Training and evaluation run this same loop; training
//! explores and stores the episode, evaluation acts deterministically.
//!
//! Success is counted both ways ([`crate::config::SuccessRule`]): `ever`, the goal reached at
//! any step, and `final`, the goal held at the episode's last step. A training episode under
//! `ever` ends once the goal is reached; evaluation episodes, and every episode under `final`,
//! run to the horizon `T`, so one evaluation yields both numbers.

use crisp_env::{Observation, Split};
use crisp_learn::replay::ReplayEpisode;
use rand::Rng;

use super::{TrainError, Trainer, cannot_redraw};
use crate::config::SuccessRule;

/// One episode of the hierarchy, as [`Trainer::rollout`] ran it.
#[derive(Default)]
pub(super) struct Rollout {
    /// The low level's (or the flat agent's) transitions, with each step's subgoal.
    pub(super) low: ReplayEpisode,
    /// The high level's transitions (empty for the flat agent).
    pub(super) high: ReplayEpisode,
    /// Each proposed subgoal, and the state the primitive reached for it.
    pub(super) subgoals: Vec<Vec<f32>>,
    pub(super) reached_states: Vec<Vec<f32>>,
    /// HAC's penalty transitions: the subgoals tested and missed.
    pub(super) high_tests: Vec<ReplayEpisode>,
    /// How many subgoals the primitive reached.
    pub(super) reached_count: usize,
    pub(super) steps: usize,
    /// The goal was reached at some step.
    pub(super) success_ever: bool,
    /// The goal was held at the episode's last step.
    pub(super) success_final: bool,
    /// How many subgoals the high level had proposed when the goal was first reached, and the
    /// achieved goal at that step (where an episode under `ever` ends).
    pub(super) subgoals_at_success: Option<usize>,
    pub(super) achieved_at_success: Option<Vec<f32>>,
}

impl Rollout {
    /// The episode's success under `rule`.
    pub(super) fn success(&self, rule: SuccessRule) -> bool {
        match rule {
            SuccessRule::Ever => self.success_ever,
            SuccessRule::Final => self.success_final,
        }
    }
}

/// The subgoal the low level is pursuing within a [`RolloutRun`].
struct Pursuit {
    subgoal: Vec<f32>,
    high_action: Vec<f32>,
    /// HAC's subgoal testing: tried with the primitive acting as in evaluation.
    testing: bool,
    /// Where a tested subgoal started (observation, achieved goal).
    start: Option<(Vec<f32>, Vec<f32>)>,
    /// Low-level steps taken toward it.
    steps: usize,
    reached: bool,
    truncated: bool,
}

/// One episode of the hierarchy in progress, advanced an env step at a time
/// ([`RolloutRun::advance`]) so that the web build's trainer can spread an episode over frames.
/// [`Trainer::rollout`] runs one to its end; the steps, and the draws from the trainer's stream,
/// are the same either way.
#[allow(clippy::struct_excessive_bools)] // independent settings of one episode, each read at its own step
pub(super) struct RolloutRun {
    obs: Observation,
    explore: bool,
    hierarchical: bool,
    /// High-level steps allowed, and low-level steps per subgoal.
    h_steps: usize,
    low_budget: usize,
    stop_on_goal: bool,
    stop_on_subgoal: bool,
    /// High-level steps done.
    h: usize,
    pursuit: Option<Pursuit>,
    done: bool,
    r: Rollout,
}

impl RolloutRun {
    /// Resets the env for an episode on instance `layout` (its goal redrawn by `goal_seed` if
    /// one is given), exploring (training) or acting deterministically (evaluation).
    pub(super) fn begin(t: &mut Trainer, layout: u64, goal_seed: Option<u64>, explore: bool) -> Result<Self, TrainError> {
        let obs = match goal_seed {
            Some(g) => t.env.reset_with_redrawn_goal(layout, g).ok_or_else(|| cannot_redraw(t.config.task.name))?,
            None => t.env.reset(layout),
        };
        let hierarchical = t.high.is_some();
        let (h_steps, low_budget) = if hierarchical { (t.spec.high_level_horizon, t.spec.low_level_horizon) } else { (1, t.spec.max_episode_steps) };
        let protocol = &t.config.protocol;
        let mut r = Rollout::default();
        push_state(&mut r.low, &obs);
        push_state(&mut r.high, &obs);
        Ok(Self {
            obs,
            explore,
            hierarchical,
            h_steps,
            low_budget,
            stop_on_goal: explore && protocol.success_rule == SuccessRule::Ever,
            stop_on_subgoal: hierarchical && protocol.low_stops_on_reach(),
            h: 0,
            pursuit: None,
            done: false,
            r,
        })
    }

    /// Env steps taken so far.
    pub(super) fn steps(&self) -> usize {
        self.r.steps
    }

    /// The finished episode.
    pub(super) fn finish(self) -> Rollout {
        self.r
    }

    /// Takes up to `max_steps` env steps (at least one when the episode goes on); returns
    /// whether the episode has ended.
    pub(super) fn advance(&mut self, t: &mut Trainer, max_steps: usize) -> Result<bool, TrainError> {
        let target = self.r.steps.saturating_add(max_steps.max(1));
        while !self.done && self.r.steps < target {
            self.step(t)?;
        }
        Ok(self.done)
    }

    /// The next bit of the episode: a subgoal proposed, one env step, or a subgoal closed.
    fn step(&mut self, t: &mut Trainer) -> Result<(), TrainError> {
        let Some(p) = self.pursuit.as_mut() else {
            if self.h >= self.h_steps {
                self.done = true;
                return Ok(());
            }
            self.pursuit = Some(self.propose(t));
            return Ok(());
        };
        if p.steps < self.low_budget {
            let obs = &self.obs;
            let a = if let Some(primitive) = &t.scripted {
                primitive.act(&obs.observation, &p.subgoal)
            } else if self.explore && !p.testing {
                t.low.explore(&obs.observation, &p.subgoal, &t.config, &mut t.rng)
            } else {
                t.low.act(&obs.observation, &p.subgoal, true, &mut t.rng)
            };
            let step = t.env.step(&a)?;
            let r = &mut self.r;
            r.steps += 1;
            r.low.goals.extend_from_slice(&p.subgoal);
            r.low.actions.extend_from_slice(&a);
            r.low.penalties.push(0.0);
            r.low.len += 1;
            push_state(&mut r.low, &step.obs);
            self.obs = step.obs;
            if step.success && !r.success_ever {
                r.achieved_at_success = Some(self.obs.achieved_goal.clone());
            }
            r.success_ever |= step.success;
            r.success_final = step.success;
            p.steps += 1;
            p.truncated = step.truncated;
            p.reached = if self.hierarchical { t.env.subgoal_reached(&self.obs.achieved_goal, &p.subgoal) } else { step.success };
            if !((self.stop_on_subgoal && p.reached) || (self.stop_on_goal && step.success) || p.truncated || p.steps >= self.low_budget) {
                return Ok(());
            }
        }
        let p = self.pursuit.take().expect("pursued above");
        self.close(t, p);
        Ok(())
    }

    /// The high level's next subgoal (the episode's goal for a flat agent).
    fn propose(&self, t: &mut Trainer) -> Pursuit {
        let obs = &self.obs;
        // HAC's subgoal testing: this subgoal is tried with the primitive acting as in
        // evaluation, and a miss is penalized. Deterministic actions draw nothing from the
        // stream, so evaluation leaves it as it was.
        let testing = t.method.subgoal_testing && self.explore && t.rng.random_bool(t.config.baselines.subgoal_test_prob);
        let start = testing.then(|| (obs.observation.clone(), obs.achieved_goal.clone()));
        let (subgoal, high_action) = match &t.high {
            Some(high) => {
                let a = if self.explore {
                    high.explore(&obs.observation, &obs.desired_goal, &t.config, &mut t.rng)
                } else {
                    high.act(&obs.observation, &obs.desired_goal, true, &mut t.rng)
                };
                (t.goals.to_goal(&a), a)
            }
            None => (obs.desired_goal.clone(), Vec::new()),
        };
        Pursuit { subgoal, high_action, testing, start, steps: 0, reached: false, truncated: false }
    }

    /// The high level's transition for a subgoal whose pursuit has ended.
    fn close(&mut self, t: &Trainer, p: Pursuit) {
        let (obs, r) = (&self.obs, &mut self.r);
        if self.hierarchical {
            r.reached_count += usize::from(p.reached);
            r.high.goals.extend_from_slice(&obs.desired_goal);
            // Hindsight action (HAC): the transition says the high level asked for what the
            // primitive reached, so it stays true whatever the primitive becomes.
            if (t.config.diagnostics.high_hindsight_action || t.method.hindsight_actions) && !p.reached {
                r.high.actions.extend(t.goals.to_action(&obs.achieved_goal));
            } else {
                r.high.actions.extend_from_slice(&p.high_action);
            }
            let miss = if t.method.miss_penalty && !p.reached { t.config.baselines.miss_penalty } else { 0.0 };
            r.high.penalties.push(miss);
            r.high.len += 1;
            push_state(&mut r.high, obs);
            if let Some((start_obs, start_achieved)) = p.start.filter(|_| !p.reached) {
                r.high_tests.push(ReplayEpisode {
                    obs: [start_obs, obs.observation.clone()].concat(),
                    achieved: [start_achieved, obs.achieved_goal.clone()].concat(),
                    goals: obs.desired_goal.clone(),
                    actions: p.high_action.clone(),
                    penalties: vec![-(t.spec.high_level_horizon as f32)],
                    len: 1,
                    terminal: true,
                });
            }
            r.subgoals.push(p.subgoal);
            r.reached_states.push(obs.achieved_goal.clone());
            if r.success_ever && r.subgoals_at_success.is_none() {
                r.subgoals_at_success = Some(r.subgoals.len());
            }
        }
        self.h += 1;
        if (self.stop_on_goal && r.success_ever) || p.truncated {
            self.done = true;
        }
    }
}

impl Trainer {
    /// One episode on instance `layout`, its goal redrawn by `goal_seed` if one is given:
    /// exploring (training) or with deterministic actions (evaluation). Both share this loop so
    /// that training and evaluation run exactly the same hierarchy. A training episode under the
    /// `ever` rule ends when it reaches the goal; every other episode runs to `T`. (The trainer
    /// itself runs episodes as [`RolloutRun`]s, which its phases advance.)
    #[cfg(test)]
    pub(super) fn rollout(&mut self, layout: u64, goal_seed: Option<u64>, explore: bool) -> Result<Rollout, TrainError> {
        let mut run = RolloutRun::begin(self, layout, goal_seed, explore)?;
        while !run.advance(self, usize::MAX)? {}
        Ok(run.finish())
    }

    /// The training episode an epoch collects, begun: an instance drawn from the training
    /// set (and a goal seed under `redraw_train_goals`).
    pub(super) fn begin_collect(&mut self) -> Result<RolloutRun, TrainError> {
        // The same draw as `random_range(Split::Train.range())` for the paper's 100.
        let layout = Split::Train.instance(self.rng.random_range(0..self.config.task.train_instances as u64));
        let goal_seed = self.config.diagnostics.redraw_train_goals.then(|| self.rng.random::<u64>());
        RolloutRun::begin(self, layout, goal_seed, true)
    }

    /// Stores a finished training episode in the replays. Returns (steps, success under the
    /// run's success rule, fraction of subgoals reached).
    pub(super) fn store_collected(&mut self, r: Rollout) -> (usize, bool, Option<f32>) {
        let reach = (!r.subgoals.is_empty()).then(|| r.reached_count as f32 / r.subgoals.len() as f32);
        let (steps, success) = (r.steps, r.success(self.config.protocol.success_rule));
        if let Some(high) = &mut self.high {
            high.update_obs_norm(&r.high.obs);
            high.goal_norm.update(&r.high.goals);
            high.replay.push(r.high);
            for test in r.high_tests {
                high.replay.push(test);
            }
        }
        // A hand-designed primitive learns nothing: its level keeps an empty replay.
        if self.scripted.is_none() {
            self.low.update_obs_norm(&r.low.obs);
            self.low.goal_norm.update(&r.low.goals);
            self.low.replay.push(r.low);
        }
        (steps, success, reach)
    }
}

fn push_state(ep: &mut ReplayEpisode, obs: &Observation) {
    ep.obs.extend_from_slice(&obs.observation);
    ep.achieved.extend_from_slice(&obs.achieved_goal);
}

#[cfg(test)]
mod tests {
    use crisp_env::{Env, TaskKind};

    use std::sync::Mutex;

    use crate::config::{Method, SuccessRule, TrainConfig};
    use crate::trainer::{TrainError, Trainer};

    /// A flat episode scripted from a maze demo: its actions to the goal, then the same actions
    /// reversed, back to the start, then standing still until `T`.
    struct ThereAndBack {
        actions: Vec<Vec<f32>>,
        next: Mutex<usize>,
    }

    impl crate::pip::Primitive for ThereAndBack {
        fn act(&self, _observation: &[f32], _subgoal: &[f32]) -> Vec<f32> {
            let mut next = self.next.lock().expect("not poisoned");
            let n = self.actions.len();
            let a = match *next {
                i if i < n => self.actions[i].clone(),
                i if i < 2 * n => self.actions[2 * n - 1 - i].iter().map(|v| -v).collect(),
                _ => vec![0.0; self.actions[0].len()],
            };
            *next += 1;
            a
        }
    }

    #[test]
    fn an_episode_that_passes_through_the_goal_and_leaves_scores_ever_1_and_final_0() {
        // maze-easy's demos end at the goal, leaving time to walk back out before T.
        let (name, bytes) = crate::bundled_demos(TaskKind::MazeEasy);
        let demos = crisp_expert::DemoSet::from_npz_bytes(name, bytes, None).expect("bundled demos");
        let demo = &demos.episodes[0];
        for rule in [SuccessRule::Ever, SuccessRule::Final] {
            let mut flat = Trainer::new(TrainConfig::smoke().with(|w| {
                w.task.name = TaskKind::MazeEasy;
                w.method = Method::Flat;
                w.protocol.success_rule = rule;
            }))
            .expect("flat");
            flat.scripted = Some(std::sync::Arc::new(ThereAndBack { actions: demo.actions.clone(), next: Mutex::new(0) }));
            let r = flat.rollout(demo.layout, None, false).expect("rollout");
            assert!(r.success_ever, "the demo's actions reach the goal");
            assert!(!r.success_final, "and the episode ends away from it");
            assert_eq!(r.steps, flat.spec.max_episode_steps, "an evaluation runs to T under either rule");
            assert_eq!((r.success(SuccessRule::Ever), r.success(SuccessRule::Final)), (true, false));
            // A training episode under `ever` ends at the goal; under `final` it runs on.
            flat.scripted = Some(std::sync::Arc::new(ThereAndBack { actions: demo.actions.clone(), next: Mutex::new(0) }));
            let trained = flat.rollout(demo.layout, None, true).expect("rollout");
            if rule == SuccessRule::Ever {
                assert!(trained.steps <= demo.actions.len() && trained.success_final, "ends on the step that reaches the goal: {}", trained.steps);
            } else {
                assert_eq!((trained.steps, trained.success_final), (flat.spec.max_episode_steps, false));
            }
        }
    }

    #[test]
    fn under_final_the_low_level_takes_exactly_c_steps_per_subgoal() {
        for (rule, stop) in [(SuccessRule::Final, true), (SuccessRule::Final, false), (SuccessRule::Ever, false)] {
            let mut hier = Trainer::new(TrainConfig::smoke().with(|w| {
                w.method = Method::Hier;
                w.protocol.success_rule = rule;
                w.protocol.low_stop_on_reach = stop;
            }))
            .expect("hier");
            let (c, h, gd) = (hier.spec.low_level_horizon, hier.spec.high_level_horizon, hier.spec.goal_dim);
            for explore in [true, false] {
                let r = hier.rollout(5, None, explore).expect("rollout");
                if rule == SuccessRule::Ever && r.success_ever {
                    continue;
                }
                assert_eq!((r.subgoals.len(), r.steps, r.low.len), (h, h * c, h * c), "{rule:?} stop {stop} explore {explore}");
                // Each subgoal is the low level's goal for exactly c consecutive steps.
                for (k, subgoal) in r.subgoals.iter().enumerate() {
                    for step in k * c..(k + 1) * c {
                        assert_eq!(&r.low.goals[step * gd..(step + 1) * gd], subgoal.as_slice(), "step {step} pursues subgoal {k}");
                    }
                }
            }
        }
        // RAPS's straight-line primitive reaches many of its subgoals: under our protocol it
        // stops there, so some segment is shorter than c; under `final` none is.
        let raps = |rule| {
            Trainer::new(TrainConfig::smoke().with(|w| {
                w.method = Method::Raps;
                w.protocol.success_rule = rule;
            }))
            .expect("raps")
        };
        let (mut ours, mut authors) = (raps(SuccessRule::Ever), raps(SuccessRule::Final));
        let c = ours.spec.low_level_horizon;
        let shorter = (0..20).any(|layout| {
            let r = ours.rollout(layout, None, false).expect("rollout");
            r.reached_count > 0 && r.steps < r.subgoals.len() * c
        });
        assert!(shorter, "with low_stop_on_reach a reached subgoal ends its segment");
        for layout in 0..20 {
            let r = authors.rollout(layout, None, false).expect("rollout");
            assert_eq!(r.steps, r.subgoals.len() * c, "layout {layout}: {} subgoals, {} reached", r.subgoals.len(), r.reached_count);
        }
    }

    #[test]
    fn hac_penalizes_each_tested_and_missed_subgoal_with_minus_h_and_no_bootstrap() {
        let config = |method, p| {
            TrainConfig::smoke().with(|w| {
                w.method = method;
                w.baselines.subgoal_test_prob = p;
            })
        };
        let mut hac = Trainer::new(config(Method::Hac, 1.0)).expect("hac");
        let r = hac.rollout(0, None, true).expect("rollout");
        let missed = r.subgoals.len() - r.reached_count;
        assert!(missed > 0, "an untrained primitive misses subgoals");
        assert_eq!(r.high_tests.len(), missed, "every subgoal is tested, every miss penalized");
        let h = hac.spec.high_level_horizon as f32;
        for t in &r.high_tests {
            assert!(t.terminal && t.len == 1 && t.penalties == [-h], "{t:?}");
        }
        // The penalty keeps the subgoal asked for; the hindsight transition says what was reached.
        let missed_at: Vec<usize> = r.subgoals.iter().zip(&r.reached_states).enumerate().filter(|(_, (g, s))| !hac.env.subgoal_reached(s, g)).map(|(i, _)| i).collect();
        let ad = hac.spec.goal_dim;
        for (t, &i) in r.high_tests.iter().zip(&missed_at) {
            assert_eq!(r.high.actions[i * ad..(i + 1) * ad], hac.goals.to_action(&r.reached_states[i])[..]);
            assert_eq!(hac.goals.to_goal(&t.actions), r.subgoals[i]);
        }
        let mut untested = Trainer::new(config(Method::Hac, 0.0)).expect("hac");
        assert!(untested.rollout(0, None, true).expect("rollout").high_tests.is_empty());
        let mut hier = Trainer::new(config(Method::Hier, 1.0)).expect("hier");
        assert!(hier.rollout(0, None, true).expect("rollout").high_tests.is_empty(), "only HAC tests subgoals");
        let evaluation = hac.rollout(0, None, false).expect("rollout");
        assert!(evaluation.high_tests.is_empty(), "evaluation tests nothing");
    }

    #[test]
    fn redrawn_training_goals_keep_the_maze_and_need_a_task_that_can_redraw() {
        let pick = TrainConfig::smoke().with(|w| {
            w.task.name = TaskKind::Pick;
            w.method = Method::Hier;
            w.diagnostics.redraw_train_goals = true;
        });
        assert!(matches!(Trainer::new(pick), Err(TrainError::Config(m)) if m.contains("redraw_train_goals") && m.contains("pick")));
        let mut trainer = Trainer::new(TrainConfig::smoke().with(|w| {
            w.method = Method::Hier;
            w.diagnostics.redraw_train_goals = true;
        }))
        .expect("maze");
        let mut env = crisp_env::maze::MazeEnv::new();
        let own = env.reset(3);
        let (mut redrawn_goals, mut same_grid) = (std::collections::HashSet::new(), true);
        for goal_seed in 0..8 {
            let r = trainer.rollout(3, Some(goal_seed), false).expect("rollout");
            let expected = env.reset_with_redrawn_goal(3, goal_seed).expect("the maze redraws goals");
            assert_eq!(r.high.goals[..3], expected.desired_goal[..], "the episode pursues the redrawn goal");
            same_grid &= r.high.obs[3..124] == own.observation[3..124];
            redrawn_goals.insert(expected.desired_goal.iter().map(|v| v.to_bits()).collect::<Vec<_>>());
        }
        assert!(same_grid, "a redrawn goal keeps the layout's walls");
        assert!(redrawn_goals.len() > 1, "the goal seeds draw different goals");
        let own_only = trainer.rollout(3, None, false).expect("rollout");
        assert_eq!(own_only.high.goals[..3], own.desired_goal[..]);
    }
}
