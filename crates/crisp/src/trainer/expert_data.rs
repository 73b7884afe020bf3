//! The expert data of a run: `D_g` from PIP (Algorithm 1) or fixed windows, the regularizers'
//! expert rows of each level (Eq. 1's `D_g` and Eq. 2's `D_g^L`), the expert replays mixed into
//! the RL batches, SAGA's recent reach, and the flat methods' demo steps.

use crisp_expert::Episode;
use crisp_learn::replay::ReplayEpisode;

use super::level::GoalBox;
use super::{ExpertRow, TrainError, Trainer};
use crate::method::{ExpertData, Parsing};
use crate::pip::{self, Parsed};

impl Trainer {
    /// The demo states update the normalizers first, so expert rows are on the policy's scale.
    pub(super) fn prime_normalizers(&mut self) {
        for e in &self.demos {
            let obs: Vec<f32> = e.observations.concat();
            let ag: Vec<f32> = e.achieved_goals.concat();
            for level in std::iter::once(&mut self.low).chain(self.high.as_mut()) {
                level.update_obs_norm(&obs);
                level.goal_norm.update(&ag);
            }
        }
    }

    /// The expert rows that do not come from parsing, before the epoch's rollout (the flat
    /// methods' demo steps, once) and after it (SAGA's recent reach, every epoch).
    pub(super) fn refresh_expert_rows(&mut self, after_rollout: bool) {
        match (self.method.expert_data, after_rollout) {
            (ExpertData::DemoSteps, false) if self.epoch == 0 => self.flat_expert_rows(),
            (ExpertData::RecentReach, true) => self.saga_rows(),
            _ => {}
        }
    }

    /// Whether this epoch rebuilds `D_g`: at the first epoch for every parsing method, and
    /// every `pip_period` epochs for PIP (Algorithm 2).
    pub(super) fn rebuilds_d_g(&self) -> bool {
        match self.method.parsing {
            Parsing::None => false,
            Parsing::Window => self.epoch == 0,
            Parsing::Pip => self.epoch == 0 || self.epoch.is_multiple_of(self.config.pip.period),
        }
    }

    /// Rebuilds `D_g` (and the low level's expert rows) from the demos.
    pub(super) fn rebuild_d_g(&mut self) -> Result<Vec<Parsed>, TrainError> {
        let config = self.config.pip.parser(self.method.parsing);
        let parsed = self.parse(&self.demos, &config)?;
        self.install_d_g(&parsed);
        Ok(parsed)
    }

    /// Replaces `D_g`, the expert rows and the expert replays by those of `parsed` (one parse
    /// per demo, in order).
    pub(super) fn install_d_g(&mut self, parsed: &[Parsed]) {
        self.d_g.clear();
        self.d_g_layouts.clear();
        self.low_expert.clear();
        self.high_expert.clear();
        self.low.expert.clear();
        if let Some(high) = &mut self.high {
            high.expert.clear();
        }
        // The expert replays feed only `expert_rl_rows` of each batch: none to build without.
        let expert_replay = self.config.budget.expert_rl_rows > 0;
        for (p, demo) in parsed.iter().zip(&self.demos) {
            if expert_replay {
                for chain in contiguous(&p.trace.segments) {
                    self.low.expert.push(low_expert_episode(demo, chain));
                    if let Some(high) = &mut self.high {
                        high.expert.push(high_expert_episode(demo, chain, &self.goals));
                    }
                }
            }
            self.d_g.extend(p.transitions.iter().cloned());
            self.high_expert.extend(p.transitions.iter().map(|t| (t.observation.clone(), t.goal.clone(), self.goals.to_action(&t.subgoal))));
            if self.config.diagnostics.relabel_expert_goals {
                self.high_expert.extend(hindsight_expert_rows(demo, &p.transitions, &self.goals));
            }
            self.d_g_layouts.extend(p.transitions.iter().map(|_| demo.layout));
            // Every demo state inside a segment is an expert low-level row toward the
            // segment's subgoal (Eq. 2's D_g^L).
            for s in &p.trace.segments {
                for t in s.start..s.end {
                    self.low_expert.push((demo.observations[t].clone(), demo.achieved_goals[s.end].clone(), demo.actions[t].clone()));
                }
            }
        }
    }

    /// SAGA's "achievable" subgoals: from every state of the newest high-level episodes, the
    /// state the primitive reached from it, as a high-level action toward that episode's goal.
    fn saga_rows(&mut self) {
        self.high_expert.clear();
        let Some(high) = &self.high else { return };
        let (od, gd) = (high.obs_dim, high.goal_dim);
        for ep in high.replay.recent(self.config.baselines.saga_recent_episodes) {
            for t in 0..ep.len {
                let reached = &ep.achieved[(t + 1) * gd..(t + 2) * gd];
                self.high_expert.push((ep.obs[t * od..(t + 1) * od].to_vec(), ep.goals[..gd].to_vec(), self.goals.to_action(reached)));
            }
        }
    }

    /// The expert rows of a flat method with demos (DAC, BC): every demo step, toward the demo's
    /// final goal.
    fn flat_expert_rows(&mut self) {
        self.low_expert.clear();
        for demo in &self.demos {
            for t in 0..demo.actions.len() {
                self.low_expert.push((demo.observations[t].clone(), demo.desired_goals[t].clone(), demo.actions[t].clone()));
            }
        }
    }
}

/// The high level's expert rows of `relabel_expert_goals`: each `D_g` transition `(s, s_g)` of
/// `demo` toward every demo state from its subgoal on but the last (whose row toward the final
/// goal is already there), as `(observation, goal, subgoal action)`.
fn hindsight_expert_rows<'a>(demo: &'a Episode, transitions: &'a [pip::SubgoalTransition], goals: &'a GoalBox) -> impl Iterator<Item = ExpertRow> + 'a {
    let last = demo.achieved_goals.len().saturating_sub(1);
    transitions.iter().flat_map(move |t| {
        let action = goals.to_action(&t.subgoal);
        (t.to..last).map(move |k| (t.observation.clone(), demo.achieved_goals[k].clone(), action.clone()))
    })
}

/// Splits parsed segments into runs where each segment starts where the previous one ended.
fn contiguous(segments: &[pip::Segment]) -> Vec<&[pip::Segment]> {
    let mut chains = Vec::new();
    let mut start = 0;
    for i in 1..=segments.len() {
        if i == segments.len() || segments[i].start != segments[i - 1].end {
            if i > start {
                chains.push(&segments[start..i]);
            }
            start = i;
        }
    }
    chains
}

/// The demo's steps through a chain of segments, each step's goal its segment's subgoal: the
/// low level's expert episode (Eq. 2's `D_g^L` as transitions).
fn low_expert_episode(demo: &Episode, chain: &[pip::Segment]) -> ReplayEpisode {
    let (first, last) = (chain[0].start, chain[chain.len() - 1].end);
    let mut ep = ReplayEpisode { len: last - first, ..ReplayEpisode::default() };
    for t in first..=last {
        ep.obs.extend_from_slice(&demo.observations[t]);
        ep.achieved.extend_from_slice(&demo.achieved_goals[t]);
    }
    for s in chain {
        for t in s.start..s.end {
            ep.goals.extend_from_slice(&demo.achieved_goals[s.end]);
            ep.actions.extend_from_slice(&demo.actions[t]);
        }
    }
    ep.penalties = vec![0.0; ep.len];
    ep
}

/// A chain of `D_g` transitions as a high-level episode: from each segment's start, the subgoal
/// (its end state, as a `[-1, 1]` action) leads to that state, toward the demo's goal.
fn high_expert_episode(demo: &Episode, chain: &[pip::Segment], goals: &GoalBox) -> ReplayEpisode {
    let mut ep = ReplayEpisode { len: chain.len(), ..ReplayEpisode::default() };
    ep.obs.extend_from_slice(&demo.observations[chain[0].start]);
    ep.achieved.extend_from_slice(&demo.achieved_goals[chain[0].start]);
    for s in chain {
        ep.obs.extend_from_slice(&demo.observations[s.end]);
        ep.achieved.extend_from_slice(&demo.achieved_goals[s.end]);
        ep.goals.extend_from_slice(&demo.desired_goals[s.start]);
        ep.actions.extend(goals.to_action(&demo.achieved_goals[s.end]));
    }
    ep.penalties = vec![0.0; ep.len];
    ep
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pip::Segment;

    /// A 1-D demo whose state at step `t` is `t`, with action `10 t` and goal 99.
    fn line_demo(len: usize) -> Episode {
        let state = |t: usize| vec![t as f32];
        Episode {
            layout: 0,
            observations: (0..=len).map(state).collect(),
            achieved_goals: (0..=len).map(state).collect(),
            desired_goals: vec![vec![99.0]; len + 1],
            actions: (0..len).map(|t| vec![10.0 * t as f32]).collect(),
        }
    }

    #[test]
    fn hindsight_expert_rows_aim_each_subgoal_at_every_later_demo_state() {
        let demo = line_demo(6);
        let goals = GoalBox { low: vec![0.0], high: vec![10.0], snap: None };
        let rows: Vec<ExpertRow> = hindsight_expert_rows(&demo, &[pip::transition(&demo, 0, 2), pip::transition(&demo, 2, 6)], &goals).collect();
        // (0 -> 2) toward states 2, 3, 4, 5 (6 is the final state); (2 -> 6) toward none.
        let expected: Vec<ExpertRow> = (2..6).map(|k| (vec![0.0], vec![k as f32], vec![-0.6])).collect();
        assert_eq!(rows.len(), expected.len());
        for (r, e) in rows.iter().zip(&expected) {
            assert_eq!((&r.0, &r.1), (&e.0, &e.1));
            assert!((r.2[0] - e.2[0]).abs() < 1e-6, "subgoal 2 in [0, 10] is action -0.6, got {}", r.2[0]);
        }
    }

    #[test]
    fn segments_split_into_contiguous_chains_at_gaps() {
        let segs = [Segment { start: 0, end: 2 }, Segment { start: 2, end: 3 }, Segment { start: 4, end: 6 }];
        let chains = contiguous(&segs);
        assert_eq!(chains, vec![&segs[..2], &segs[2..]]);
        assert!(contiguous(&[]).is_empty());
    }

    #[test]
    fn expert_episodes_follow_the_demo_toward_each_segments_subgoal() {
        let demo = line_demo(6);
        let chain = [Segment { start: 1, end: 3 }, Segment { start: 3, end: 4 }];
        let low = low_expert_episode(&demo, &chain);
        assert_eq!(low.len, 3);
        assert_eq!(low.obs, vec![1.0, 2.0, 3.0, 4.0]);
        assert_eq!(low.actions, vec![10.0, 20.0, 30.0]);
        // Steps 1 and 2 head for state 3, step 3 for state 4.
        assert_eq!(low.goals, vec![3.0, 3.0, 4.0]);

        let boxed = GoalBox { low: vec![0.0], high: vec![8.0], snap: None };
        let high = high_expert_episode(&demo, &chain, &boxed);
        assert_eq!(high.len, 2);
        assert_eq!(high.obs, vec![1.0, 3.0, 4.0]);
        assert_eq!(high.achieved, vec![1.0, 3.0, 4.0]);
        assert_eq!(high.goals, vec![99.0, 99.0]);
        // Subgoals 3 and 4 in [0, 8] as [-1, 1] actions.
        assert_eq!(high.actions, vec![-0.25, 0.0]);
    }
}
