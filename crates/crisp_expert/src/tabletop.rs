//! The scripted experts of the table-top tasks (appendix "Generating expert demonstrations":
//! pick and place, bin, hollow): approach the object from above with the fingers open, descend,
//! close, lift, carry, and then hold it at the goal (pick and place), drop it into the bin, or
//! lower the hollow block over the pole and let go.
//!
//! The expert reads only the observation (it is a state-feedback controller with no memory), so
//! it recovers by itself when a grasp slips: it simply approaches again.
//!
//! Two controllers ([`TabletopExpertConfig::gain`]):
//! - the faithful tasks': proportional, as the authors' experts are: the action is about 6x
//!   the error in metres, clipped to the action box, so the command shrinks by about 0.8 per
//!   step on the lagging gripper and each phase ends in decaying steps. The demo runs to the
//!   horizon `T`, the expert holding or refining at the goal, and succeeds when the last step
//!   is within the threshold.
//! - the `-easy` tasks': deadbeat, the action that would close the error in one step at full
//!   speed; the demo ends at the first step within the threshold.

use crisp_env::Env;
use crisp_env::tabletop::{Fixture, TabletopConfig, TabletopEnv, TabletopState, TabletopTask};
use rand::Rng;

use crate::{DemoFailure, Episode};

/// Margins of the scripted experts (metres).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TabletopExpertConfig {
    /// Height above the grasp height at which the gripper travels to the object.
    pub approach_height: f32,
    /// The gripper descends once its xy is this close to the object's.
    pub align: f32,
    /// It closes once it is this close above the grasp height.
    pub grasp_tolerance: f32,
    /// The object is held when the opening is within this of its width and it sits between
    /// the fingers within `held_offset` in x and y (and within the pads' height in z).
    pub held_slack: f32,
    /// See `held_slack`.
    pub held_offset: f32,
    /// Clearance kept over the bin walls or the pole top while carrying.
    pub carry_clearance: f32,
    /// Fraction of the full action used for travel (demos draw one per episode in
    /// `[speed_min, 1]`, and an approach height in `[1, 1.5] * approach_height`, so that retried
    /// instances give different demos, as the maze's RRT does).
    pub speed: f32,
    /// See `speed`.
    pub speed_min: f32,
    /// The action per metre of error, clipped to `speed`: 6 for the faithful tasks (the
    /// authors' experts, REFERENCE facts in docs/results/fidelity.md); `None` for the `-easy`
    /// tasks: the error over the action scale (deadbeat at full speed).
    pub gain: Option<f32>,
    /// Whether the demo runs to the horizon (faithful) or ends at the first success (`-easy`).
    pub to_horizon: bool,
}

impl Default for TabletopExpertConfig {
    /// The `-easy` tasks' expert (deadbeat).
    fn default() -> Self {
        Self {
            approach_height: 0.08,
            align: 0.006,
            grasp_tolerance: 0.004,
            held_slack: 0.004,
            held_offset: 0.015,
            carry_clearance: 0.025,
            speed: 1.0,
            speed_min: 0.8,
            gain: None,
            to_horizon: false,
        }
    }
}

impl TabletopExpertConfig {
    /// The faithful tasks' expert: proportional with gain 6, run to the horizon.
    pub fn proportional() -> Self {
        Self { gain: Some(6.0), to_horizon: true, ..Self::default() }
    }

    /// The expert of a task configuration: proportional on the faithful tasks, deadbeat on the
    /// `-easy` ones.
    pub fn for_task(task: &TabletopConfig) -> Self {
        if task.easy { Self::default() } else { Self::proportional() }
    }
}

/// The scripted expert of one table-top task.
#[derive(Clone, Debug)]
pub struct TabletopExpert {
    task: TabletopConfig,
    config: TabletopExpertConfig,
}

impl TabletopExpert {
    /// The expert for a task configuration.
    pub fn new(task: TabletopConfig, config: TabletopExpertConfig) -> Self {
        Self { task, config }
    }

    /// The expert of one demo: speed and approach height drawn from `rng` (see
    /// [`TabletopExpertConfig::speed`]).
    pub fn drawn(task: TabletopConfig, config: &TabletopExpertConfig, rng: &mut impl Rng) -> Self {
        let mut config = config.clone();
        if config.speed_min < config.speed {
            config.speed = rng.random_range(config.speed_min..=config.speed);
        }
        config.approach_height *= rng.random_range(1.0..=1.5);
        Self::new(task, config)
    }

    /// Whether the object sits in the closed fingers.
    pub fn holds(&self, s: &TabletopState) -> bool {
        let q = [s.object[0] - s.gripper[0], s.object[1] - s.gripper[1], s.object[2] - s.gripper[2]];
        // Between the pads: centred in xy, and its centre within the pads' height.
        s.opening < self.task.object.grasp_width() + self.config.held_slack
            && q[0].abs() < self.config.held_offset
            && q[1].abs() < self.config.held_offset
            && q[2].abs() < self.task.gripper.finger_half_extents[2]
    }

    /// The action for an observation with goal `goal`.
    pub fn act(&self, observation: &[f32], goal: &[f32]) -> [f32; 4] {
        const OPEN: f32 = 1.0;
        const CLOSE: f32 = -1.0;
        let s = TabletopState::from_observation(observation);
        let c = &self.config;
        let g = s.gripper;
        let o = s.object;
        let grasp_z = o[2].max(self.task.gripper.min_height());
        let xy = |a: [f32; 3], b: [f32; 3]| (a[0] - b[0]).hypot(a[1] - b[1]);
        let toward = |target: [f32; 3], fingers: f32| {
            let limit = c.speed;
            let d = (0..3)
                .map(|i| match c.gain {
                    Some(gain) => (gain * (target[i] - g[i])).clamp(-limit, limit),
                    None => ((target[i] - g[i]) / self.task.action_scale).clamp(-limit, limit),
                })
                .collect::<Vec<_>>();
            [d[0], d[1], d[2], fingers]
        };
        let goal = [goal[0], goal[1], goal[2]];
        if self.holds(&s) {
            // Where the grip point must be for the object to be at `p`.
            let grip_for = |p: [f32; 3]| [p[0] + g[0] - o[0], p[1] + g[1] - o[1], p[2] + g[2] - o[2]];
            return match self.task.task {
                // Any goal away from the bin or the pole (a subgoal, in PIP) is pick and place.
                TabletopTask::Pick => toward(grip_for(goal), CLOSE),
                TabletopTask::Bin | TabletopTask::Hollow if !self.at_fixture(goal) => toward(grip_for(goal), CLOSE),
                TabletopTask::Bin | TabletopTask::Hollow => {
                    let (top, release_z, tolerance) = self.release_plan();
                    let carry_z = top + c.carry_clearance + self.task.object.half_height();
                    if xy(o, goal) > tolerance {
                        // Rise first, then travel over the fixture at the carrying height.
                        let z = carry_z.max(o[2]);
                        let target = if o[2] < carry_z - 0.01 { [o[0], o[1], carry_z] } else { [goal[0], goal[1], z] };
                        toward(grip_for(target), CLOSE)
                    } else if o[2] > release_z {
                        // The proportional expert aims 1 cm lower, or it would only approach the
                        // release height and never cross it.
                        let aim = if c.gain.is_some() { release_z - 0.01 } else { release_z };
                        toward(grip_for([goal[0], goal[1], aim]), CLOSE)
                    } else {
                        toward(g, OPEN)
                    }
                }
            };
        }
        if self.at_fixture(goal) && xy(o, goal) < 0.02 {
            // Released over the goal: open and back off upwards (the proportional expert to a
            // hover height, where it holds).
            if c.gain.is_some() {
                let (top, _, _) = self.release_plan();
                return toward([g[0], g[1], top + c.approach_height + self.task.gripper.min_height()], OPEN);
            }
            return toward([g[0], g[1], g[2] + self.task.action_scale], OPEN);
        }
        let offset = xy(g, o);
        if g[2] <= grasp_z + c.grasp_tolerance && offset <= 2.5 * c.align {
            return toward([o[0], o[1], grasp_z], CLOSE);
        }
        if offset > c.align {
            // Travel above the object (rising first if low, not to sweep it away).
            let z = if offset > 0.02 { grasp_z + c.approach_height } else { g[2] };
            return toward([o[0], o[1], z], OPEN);
        }
        toward([o[0], o[1], grasp_z], OPEN)
    }

    /// Whether `goal` is at the bin or the pole (within 3 cm of its axis, below its top plus the
    /// object's height): the goals the drop and release moves are for.
    fn at_fixture(&self, goal: [f32; 3]) -> bool {
        let near = |[cx, cy]: [f32; 2], top: f32| (goal[0] - cx).hypot(goal[1] - cy) < 0.03 && goal[2] < top + 2.0 * self.task.object.half_height();
        self.task.fixtures.iter().any(|f| match f {
            Fixture::Bin { center, height, .. } | Fixture::Pole { center, height, .. } => near(*center, *height),
        })
    }

    /// `(height the carried object's bottom must clear, object centre height at release, xy
    /// tolerance over the goal)` of the bin or the pole.
    fn release_plan(&self) -> (f32, f32, f32) {
        let half = self.task.object.half_height();
        match self.task.fixtures.first() {
            Some(Fixture::Bin { height, .. }) => (*height, height + half - 0.01, 0.008),
            Some(Fixture::Pole { height, .. }) => (*height, height + half - 0.02, 0.003),
            None => (0.0, half, 0.01),
        }
    }
}

/// Runs the expert on instance `instance` of `env` with its speed and approach height drawn
/// from `rng`: until success or the task's horizon (`-easy`), or to the horizon, succeeding at
/// its last step (`to_horizon`).
pub fn demo(env: &mut TabletopEnv, instance: u64, config: &TabletopExpertConfig, rng: &mut impl Rng) -> Result<Episode, DemoFailure> {
    let expert = TabletopExpert::drawn(env.config().clone(), config, rng);
    let first = env.reset(instance);
    let budget = env.spec().max_episode_steps;
    let act = |obs: &crisp_env::Observation| expert.act(&obs.observation, &obs.desired_goal).to_vec();
    if config.to_horizon { crate::rollout_to_horizon(env, instance, first, budget, act) } else { crate::rollout(env, instance, first, budget, act) }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crisp_env::TaskKind;

    #[test]
    fn each_expert_succeeds_on_at_least_95_of_100_instances() {
        for task in [TaskKind::Pick, TaskKind::Bin, TaskKind::Hollow] {
            let ok = (0..100).filter(|&k| crate::attempt(task, 0, k).is_ok()).count();
            assert!(ok >= 95, "{task}: {ok}/100");
        }
    }

    #[test]
    fn demos_replay_exactly_from_their_first_state() {
        for task in [TaskKind::Pick, TaskKind::Bin, TaskKind::Hollow] {
            let mut env = task.make();
            for k in 0..3 {
                let demo = crate::attempt(task, 0, k).expect("expert succeeds");
                let replay = crate::replay(env.as_mut(), &demo).expect("valid demo");
                assert!(replay.success, "{task} demo {k}");
                assert!(replay.max_state_error < 1e-4, "{task} demo {k}: {}", replay.max_state_error);
            }
        }
    }

    #[test]
    fn the_expert_holds_only_a_block_between_closed_fingers() {
        let env = TabletopEnv::new(TabletopTask::Pick);
        let expert = TabletopExpert::new(env.config().clone(), TabletopExpertConfig::default());
        let mut s = env.state();
        s.gripper = s.object;
        s.opening = 0.05;
        assert!(expert.holds(&s));
        s.opening = 0.1;
        assert!(!expert.holds(&s), "open fingers");
        s.opening = 0.05;
        s.gripper[0] += 0.03;
        assert!(!expert.holds(&s), "block beside the fingers");
    }
}
