//! One episode of the hierarchy (the problem formulation of Section 3): every `c` steps the
//! high level proposes a subgoal `s_g` in achieved-goal space, the low level acts toward it for
//! at most `c` steps (stopping once it is reached) with the sparse reward
//! `r_in = -1(||s_t - s_g|| > delta)`, and the high level's transition ends in the state the
//! low level reached, with `r_ex = -1(||s_t - g|| > delta)`. Training and evaluation run this
//! same loop; training explores and stores the episode, evaluation acts deterministically.

use crisp_env::{Observation, Split};
use crisp_learn::replay::ReplayEpisode;
use rand::Rng;

use super::metrics::ProposedSubgoals;
use super::{TrainError, Trainer, cannot_redraw};
use crate::pip::Primitive;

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
    pub(super) success: bool,
}

impl Trainer {
    /// One episode on instance `layout`, its goal redrawn by `goal_seed` if one is given:
    /// exploring (training) or with deterministic actions (evaluation). Both share this loop so
    /// that training and evaluation run exactly the same hierarchy.
    pub(super) fn rollout(&mut self, layout: u64, goal_seed: Option<u64>, explore: bool) -> Result<Rollout, TrainError> {
        let mut obs = match goal_seed {
            Some(g) => self.env.reset_with_redrawn_goal(layout, g).ok_or_else(|| cannot_redraw(self.config.task.name))?,
            None => self.env.reset(layout),
        };
        let hierarchical = self.high.is_some();
        let (h_steps, low_budget) = if hierarchical { (self.spec.high_level_horizon, self.spec.low_level_horizon) } else { (1, self.spec.max_episode_steps) };
        let mut r = Rollout::default();
        push_state(&mut r.low, &obs);
        push_state(&mut r.high, &obs);
        // Deterministic actions draw nothing from the stream, so evaluation leaves it as it was.
        let rng = &mut self.rng;
        let method = self.method;
        for _ in 0..h_steps {
            // HAC's subgoal testing: this subgoal is tried with the primitive acting as in
            // evaluation, and a miss is penalized.
            let testing = method.subgoal_testing && explore && rng.random_bool(self.config.baselines.subgoal_test_prob);
            let start = testing.then(|| (obs.observation.clone(), obs.achieved_goal.clone()));
            let (subgoal, high_action) = match &self.high {
                Some(high) => {
                    let a = if explore { high.explore(&obs.observation, &obs.desired_goal, &self.config, rng) } else { high.act(&obs.observation, &obs.desired_goal, true, rng) };
                    (self.goals.to_goal(&a), a)
                }
                None => (obs.desired_goal.clone(), Vec::new()),
            };
            let mut reached = false;
            for _ in 0..low_budget {
                let a = if let Some(primitive) = &self.scripted {
                    primitive.act(&obs.observation, &subgoal)
                } else if explore && !testing {
                    self.low.explore(&obs.observation, &subgoal, &self.config, rng)
                } else {
                    self.low.act(&obs.observation, &subgoal, true, rng)
                };
                let step = self.env.step(&a)?;
                r.steps += 1;
                r.low.goals.extend_from_slice(&subgoal);
                r.low.actions.extend_from_slice(&a);
                r.low.penalties.push(0.0);
                r.low.len += 1;
                push_state(&mut r.low, &step.obs);
                obs = step.obs;
                r.success |= step.success;
                reached = if hierarchical { self.env.subgoal_reached(&obs.achieved_goal, &subgoal) } else { step.success };
                if reached || step.success || step.truncated {
                    break;
                }
            }
            if hierarchical {
                r.reached_count += usize::from(reached);
                r.high.goals.extend_from_slice(&obs.desired_goal);
                // Hindsight action (HAC): the transition says the high level asked for what the
                // primitive reached, so it stays true whatever the primitive becomes.
                if (self.config.diagnostics.high_hindsight_action || method.hindsight_actions) && !reached {
                    r.high.actions.extend(self.goals.to_action(&obs.achieved_goal));
                } else {
                    r.high.actions.extend_from_slice(&high_action);
                }
                let miss = if method.miss_penalty && !reached { self.config.baselines.miss_penalty } else { 0.0 };
                r.high.penalties.push(miss);
                r.high.len += 1;
                push_state(&mut r.high, &obs);
                if let Some((start_obs, start_achieved)) = start.filter(|_| !reached) {
                    r.high_tests.push(ReplayEpisode {
                        obs: [start_obs, obs.observation.clone()].concat(),
                        achieved: [start_achieved, obs.achieved_goal.clone()].concat(),
                        goals: obs.desired_goal.clone(),
                        actions: high_action.clone(),
                        penalties: vec![-(self.spec.high_level_horizon as f32)],
                        len: 1,
                        terminal: true,
                    });
                }
                r.subgoals.push(subgoal);
                r.reached_states.push(obs.achieved_goal.clone());
            }
            if r.success {
                break;
            }
        }
        Ok(r)
    }

    /// Collects one exploring training episode into the replays. Returns (steps, success,
    /// fraction of subgoals reached).
    pub(super) fn collect(&mut self) -> Result<(usize, bool, Option<f32>), TrainError> {
        // The same draw as `random_range(Split::Train.range())` for the paper's 100.
        let layout = Split::Train.instance(self.rng.random_range(0..self.config.task.train_instances as u64));
        let goal_seed = self.config.diagnostics.redraw_train_goals.then(|| self.rng.random::<u64>());
        let r = self.rollout(layout, goal_seed, true)?;
        let reach = (!r.subgoals.is_empty()).then(|| r.reached_count as f32 / r.subgoals.len() as f32);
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
        Ok((r.steps, r.success, reach))
    }

    /// Deterministic evaluation on `episodes` layouts of `range`: success rate, the
    /// non-stationarity distance, and the proposed subgoals of the first episodes. With
    /// `redraw_goals`, episode `i` runs its instance toward the goal redrawn by seed
    /// `redraw_goals + i` (a diagnostic: the training mazes toward goals never trained on).
    pub fn evaluate(&mut self, range: std::ops::Range<u64>, episodes: usize, redraw_goals: Option<u64>) -> Result<(f32, Option<f32>, Vec<ProposedSubgoals>), TrainError> {
        let mut successes = 0;
        let mut dist_sum = 0.0f32;
        let mut dist_n = 0usize;
        let mut proposed = Vec::new();
        let span = (range.end - range.start).max(1);
        for i in 0..episodes {
            let layout = range.start + i as u64 % span;
            let r = self.rollout(layout, redraw_goals.map(|g| g.wrapping_add(i as u64)), false)?;
            for (subgoal, reached) in r.subgoals.iter().zip(&r.reached_states) {
                dist_sum += self.env.distance_to_subgoal(reached, subgoal);
                dist_n += 1;
            }
            successes += usize::from(r.success);
            if proposed.len() < 10 {
                proposed.push((layout, r.subgoals, r.reached_states));
            }
        }
        let rate = successes as f32 / episodes.max(1) as f32;
        Ok((rate, (dist_n > 0).then(|| dist_sum / dist_n as f32), proposed))
    }
}

fn push_state(ep: &mut ReplayEpisode, obs: &Observation) {
    ep.obs.extend_from_slice(&obs.observation);
    ep.achieved.extend_from_slice(&obs.achieved_goal);
}

#[cfg(test)]
mod tests {
    use crisp_env::{Env, TaskKind};

    use crate::config::{Method, TrainConfig};
    use crate::trainer::{TrainError, Trainer};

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
