//! Oracle hierarchies: rung S4a of the fidelity ladder (docs/results/fidelity.md).
//!
//! The high level is replaced by the demos' own PIP subgoals, and the low level by the task's
//! hand-made primitive. Each bundled demo is parsed with that primitive (Algorithm 1, the task's
//! default PIP settings). The oracle then runs on the demo's training instance for `H` windows
//! of `c` steps. Each window pursues the first of the demo's subgoals not yet reached, and then
//! the goal. It gives the success a hierarchy can have when both of its levels are as good as
//! the demos and the hand-made primitive allow.

use crisp_env::{Env, TaskKind};
use crisp_expert::Episode;

use crate::pip::{self, PipConfig, Primitive};

/// One oracle measurement over a demo set.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct OracleScore {
    /// Whether the low level stopped a window once its subgoal was reached (ours), or ran all
    /// `c` steps (the authors').
    pub stop_on_reach: bool,
    /// PIP subgoals per demo.
    pub subgoals_per_demo: f64,
    /// Fraction of episodes that reached the goal at any step.
    pub success_ever: f64,
    /// Fraction that held it at the last step.
    pub success_final: f64,
}

/// The hand-made PIP setup of a task: its reference primitive ([`crate::primitive::reference`])
/// and the task's default PIP settings under Algorithm 1. What `crisp parse --hand-made`,
/// `crisp oracle` and the ladder's S0 segment counts use.
pub struct HandMade {
    /// The primitive.
    pub primitive: std::sync::Arc<dyn Primitive + Send + Sync>,
    /// Its name, for display.
    pub label: &'static str,
    /// The task's PIP settings (Algorithm 1).
    pub pip: PipConfig,
}

impl HandMade {
    /// `task`'s hand-made setup.
    pub fn for_task(task: TaskKind) -> Self {
        let (primitive, label) = crate::primitive::reference(task);
        let pip = crate::config::TrainConfig::default().with_task(task).pip.parser(crate::method::Parsing::Pip);
        Self { primitive, label, pip }
    }
}

/// The oracle of the module docs on `demos` of `task`: the demos parsed with `parser` (PIP,
/// `config`), and their subgoals pursued by `actor` as the low level; one score for each
/// low-level rule. S4a passes the hand-made primitive as both; S4b the hand-made one as the
/// parser and a run's learned primitive as the actor (the same subgoals, the learned low level).
pub fn subgoal_oracle(task: TaskKind, demos: &[Episode], parser: &dyn Primitive, actor: &dyn Primitive, config: &PipConfig) -> Result<[OracleScore; 2], crisp_env::EnvError> {
    let make = move || task.make();
    let parsed = pip::parse_all(demos, &make, parser, config)?;
    let mut env = task.make();
    pip::check_fits(actor, env.spec())?;
    let (h, c) = (env.spec().high_level_horizon, env.spec().low_level_horizon);
    let score = |stop_on_reach: bool, env: &mut dyn Env| -> Result<OracleScore, crisp_env::EnvError> {
        let (mut ever, mut last, mut subgoals) = (0usize, 0usize, 0usize);
        for (demo, p) in demos.iter().zip(&parsed) {
            let mut obs = env.reset(demo.layout);
            let mut targets: Vec<Vec<f32>> = p.trace.segments.iter().map(|s| demo.achieved_goals[s.end].clone()).collect();
            subgoals += targets.len();
            targets.push(obs.desired_goal.clone());
            let (mut next, mut reached_goal) = (0usize, false);
            for _ in 0..h {
                while next + 1 < targets.len() && env.subgoal_reached(&obs.achieved_goal, &targets[next]) {
                    next += 1;
                }
                for _ in 0..c {
                    let step = env.step(&actor.act(&obs.observation, &targets[next]))?;
                    reached_goal |= step.success;
                    obs = step.obs;
                    if stop_on_reach && next + 1 < targets.len() && env.subgoal_reached(&obs.achieved_goal, &targets[next]) {
                        break;
                    }
                }
            }
            ever += usize::from(reached_goal);
            last += usize::from(env.is_success(&obs.achieved_goal, &obs.desired_goal));
        }
        let n = demos.len().max(1) as f64;
        Ok(OracleScore { stop_on_reach, subgoals_per_demo: subgoals as f64 / n, success_ever: ever as f64 / n, success_final: last as f64 / n })
    };
    Ok([score(true, env.as_mut())?, score(false, env.as_mut())?])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_pick_oracle_follows_the_demos_subgoals_to_the_goal() {
        let task = TaskKind::Pick;
        let (name, bytes) = crate::bundled_demos(task);
        let demos = crisp_expert::DemoSet::from_npz_bytes(name, bytes, None).expect("bundled demos");
        let hand_made = HandMade::for_task(task);
        let p = hand_made.primitive.as_ref();
        let [stop, full] = subgoal_oracle(task, &demos.episodes[..10], p, p, &hand_made.pip).expect("oracle");
        assert!(stop.stop_on_reach && !full.stop_on_reach);
        assert!(stop.subgoals_per_demo >= 1.0, "PIP cuts each demo at least once: {stop:?}");
        // On pick the scripted expert carries the block through the demos' subgoals to the goal
        // (1.00 on all 100 demos, docs/results/fidelity/s4a.txt).
        assert!(stop.success_final >= 0.9 && full.success_final >= 0.9, "{stop:?} {full:?}");
        assert!(full.success_final <= full.success_ever);
    }

    #[test]
    fn a_learned_primitive_pursues_the_hand_made_parse_and_another_tasks_is_refused() {
        let task = TaskKind::Maze;
        let (name, bytes) = crate::bundled_demos(task);
        let demos = crisp_expert::DemoSet::from_npz_bytes(name, bytes, None).expect("bundled demos");
        let hand_made = HandMade::for_task(task);
        let trainer = crate::trainer::Trainer::new(crate::config::TrainConfig::smoke()).expect("trainer");
        let learned = trainer.primitive();
        let p = hand_made.primitive.as_ref();
        let [with_hand_made, _] = subgoal_oracle(task, &demos.episodes[..3], p, p, &hand_made.pip).expect("oracle");
        let [with_learned, _] = subgoal_oracle(task, &demos.episodes[..3], p, &learned, &hand_made.pip).expect("oracle");
        assert_eq!(with_learned.subgoals_per_demo, with_hand_made.subgoals_per_demo, "the same parse, the same subgoals");
        // A maze primitive cannot pursue pick subgoals.
        let (name, bytes) = crate::bundled_demos(TaskKind::Pick);
        let pick = crisp_expert::DemoSet::from_npz_bytes(name, bytes, None).expect("bundled demos");
        let pick_hand = HandMade::for_task(TaskKind::Pick);
        let e = subgoal_oracle(TaskKind::Pick, &pick.episodes[..1], pick_hand.primitive.as_ref(), &learned, &pick_hand.pip).expect_err("refused");
        assert!(e.to_string().contains("observation"), "{e}");
    }
}
