//! The kitchen's scripted expert: open the microwave, then turn the bottom burner knob.
//!
//! The paper takes D4RL's human demos for the kitchen; ours come from a state-feedback
//! controller, like the table-top experts: it reads only the observation and the goal, so it
//! recovers by itself when a push slips, and pursuing any goal (a PIP subgoal included) means
//! driving each task element toward that goal's value.
//!
//! - **Microwave**: the fingers, half open, come down around the door's handle bar (one finger
//!   between bar and door) and follow the bar's arc as the door turns toward the goal angle.
//! - **Knob**: the closed fingers come down beside the knob's lever, on the side away from the
//!   turn, and push the lever round its axis.
//!
//! Between the two the gripper rises above the handle bar and travels at a safe height.
//!
//! Two controllers ([`KitchenExpertConfig::gain`]), as the table-top experts:
//! - `kitchen`'s: proportional, as the authors' experts are: the action is 6x the error in
//!   metres, clipped to the action box, on the lagging gripper; the demo runs to `T = 280`,
//!   the expert holding still once both elements are done, and succeeds at its last step.
//! - `kitchen-easy`'s: deadbeat at full speed; the demo ends at the first success.

use crisp_env::Env;
use crisp_env::kitchen::{Articulation, KitchenConfig, KitchenEnv, SubgoalSpace, layout};
use rand::Rng;

use crate::{DemoFailure, Episode};

/// Margins of the kitchen expert.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct KitchenExpertConfig {
    /// An element counts as done within this of its goal (rad); the task allows 0.3.
    pub tolerance: f32,
    /// The most a push advances a joint in one step (rad): 0.2 on `kitchen-easy`; 0.35 on
    /// `kitchen`, where the lagging gripper follows a target further ahead (measured with
    /// `demo_lengths kitchen 100`: median active length 117 steps, the authors' demos' 113;
    /// with 0.2 it is 147, with 0.5 4 of 40 instances fail).
    pub advance: f32,
    /// The grip point travels between parts at this height (m), above the handle bar.
    pub travel_height: f32,
    /// It descends once its xy is this close to where it engages a part (m).
    pub align: f32,
    /// It drives a part once it is this close to where it engages it (m).
    pub engaged: f32,
    /// Finger opening around the handle bar (m).
    pub cage_opening: f32,
    /// Height of the grip point when pushing a knob lever (m).
    pub push_height: f32,
    /// Radius on the lever where the fingers push (m).
    pub push_radius: f32,
    /// Fraction of the full action used for travel (demos draw one per episode in
    /// `[speed_min, 1]`, so that retried instances give different demos).
    pub speed: f32,
    /// See `speed`.
    pub speed_min: f32,
    /// The action per metre of error, clipped to `speed`: 6 on `kitchen` (the authors'
    /// experts' gain, as the table-top tasks'); `None` on `kitchen-easy`: the error over the
    /// action scale (deadbeat).
    pub gain: Option<f32>,
    /// Whether the demo runs to the horizon (`kitchen`) or ends at the first success.
    pub to_horizon: bool,
}

impl Default for KitchenExpertConfig {
    fn default() -> Self {
        Self {
            tolerance: 0.08,
            advance: 0.2,
            travel_height: 0.31,
            align: 0.012,
            engaged: 0.03,
            cage_opening: 0.05,
            push_height: 0.045,
            push_radius: 0.04,
            speed: 1.0,
            speed_min: 0.8,
            gain: None,
            to_horizon: false,
        }
    }
}

impl KitchenExpertConfig {
    /// The faithful kitchen's expert: proportional with gain 6, run to the horizon.
    pub fn proportional() -> Self {
        Self { gain: Some(6.0), to_horizon: true, advance: 0.35, ..Self::default() }
    }

    /// The expert of a kitchen configuration: deadbeat on `kitchen-easy`, proportional on
    /// `kitchen`.
    pub fn for_task(kitchen: &KitchenConfig) -> Self {
        if kitchen.easy { Self::default() } else { Self::proportional() }
    }
}

/// The kitchen expert. See the module docs.
#[derive(Clone, Debug)]
pub struct KitchenExpert {
    kitchen: KitchenConfig,
    config: KitchenExpertConfig,
}

impl KitchenExpert {
    /// The expert for a kitchen configuration.
    pub fn new(kitchen: KitchenConfig, config: KitchenExpertConfig) -> Self {
        Self { kitchen, config }
    }

    /// The expert with its travel speed drawn from `rng` (see [`KitchenExpertConfig::speed`]).
    pub fn drawn(kitchen: KitchenConfig, config: &KitchenExpertConfig, rng: &mut impl Rng) -> Self {
        let speed = rng.random_range(config.speed_min..=1.0);
        Self::new(kitchen, KitchenExpertConfig { speed, ..config.clone() })
    }

    /// The action toward `goal` (a goal or subgoal of the kitchen's goal space) from
    /// `observation`: the first task element not yet within [`KitchenExpertConfig::tolerance`]
    /// of the goal is driven; when all are, on whole-state goals the gripper goes to the goal's
    /// grip point (what a subgoal asks for too) with its finger opening, and on element goals
    /// it holds still.
    pub fn act(&self, observation: &[f32], goal: &[f32]) -> [f32; 4] {
        for (k, element) in self.kitchen.task_elements.iter().enumerate() {
            let i = element.indices[0];
            let Some(part) = self.kitchen.part(i) else { continue };
            let target = self.kitchen.element_value(goal, k);
            if (target - observation[i]).abs() > self.config.tolerance {
                return if part.boxes.len() == 2 { self.push_lever(part, observation, target) } else { self.pull_handle(part, observation, target) };
            }
        }
        if self.kitchen.subgoal_space == SubgoalSpace::Elements {
            return [0.0, 0.0, 0.0, self.finger_command(observation[layout::OPENING])];
        }
        let g = layout::GRIP;
        let fingers = self.finger_command(goal[layout::OPENING]);
        self.approach(observation, [goal[g], goal[g + 1], goal[g + 2]], fingers)
    }

    fn finger_command(&self, opening: f32) -> f32 {
        2.0 * opening / self.kitchen.gripper.max_opening - 1.0
    }

    /// The next joint position on the way from `q` to `target`.
    fn advanced(&self, q: f32, target: f32) -> f32 {
        q + (target - q).clamp(-self.config.advance, self.config.advance)
    }

    /// Caging the handle bar of a door: the grip point for door angle `q`.
    fn cage_point(&self, part: &Articulation, q: f32) -> [f32; 3] {
        let (bar, _) = part.boxes[1];
        let [x, y, _] = part.point(q, bar);
        // The +y finger sits between the bar and the door, its centre 0.021 m behind the bar.
        let finger = self.kitchen.gripper.finger_offset(self.config.cage_opening);
        [x, y + 0.021 - finger, bar[2] + part.anchor[2] - 0.005]
    }

    fn pull_handle(&self, part: &Articulation, o: &[f32], target: f32) -> [f32; 4] {
        let q = o[part.index];
        let fingers = self.finger_command(self.config.cage_opening);
        let here = self.cage_point(part, q);
        if self.engaged(o, here) {
            let next = self.advanced(q, target);
            return self.toward(o, self.cage_point(part, next), 1.0, fingers);
        }
        self.approach(o, here, fingers)
    }

    /// Beside a lever at angle `q`, on the side away from turning it in direction `s` (-1 or 1).
    fn push_point(&self, part: &Articulation, q: f32, s: f32) -> [f32; 3] {
        let (sin, cos) = q.sin_cos();
        // Along the lever (it points to -y at 0), and the direction its tip moves.
        let along = [sin, -cos];
        let moving = [s * cos, s * sin];
        let g = &self.kitchen.gripper;
        let half = g.finger_half_extents;
        let reach = moving[0].abs() * half[0] + moving[1].abs() * (2.0 * half[1]);
        let off = 0.005 + reach + 0.004;
        let r = self.config.push_radius;
        [part.anchor[0] + r * along[0] - off * moving[0], part.anchor[1] + r * along[1] - off * moving[1], self.config.push_height]
    }

    fn push_lever(&self, part: &Articulation, o: &[f32], target: f32) -> [f32; 4] {
        let q = o[part.index];
        let s = if target < q { -1.0 } else { 1.0 };
        let here = self.push_point(part, q, s);
        if self.engaged(o, here) {
            let next = self.advanced(q, target);
            return self.toward(o, self.push_point(part, next, s), 1.0, -1.0);
        }
        self.approach(o, here, -1.0)
    }

    fn engaged(&self, o: &[f32], at: [f32; 3]) -> bool {
        let d = |i: usize| (o[layout::GRIP + i] - at[i]).abs();
        d(0).hypot(d(1)) < self.config.engaged && d(2) < self.config.engaged
    }

    /// Gets to `at` from wherever the gripper is: up to the travel height unless it is out in
    /// front of the kitchen, across, then straight down.
    fn approach(&self, o: &[f32], at: [f32; 3], fingers: f32) -> [f32; 4] {
        let [x, y, z] = [o[0], o[1], o[2]];
        let horizontal = (at[0] - x).hypot(at[1] - y);
        if horizontal < self.config.align {
            return self.toward(o, at, self.config.speed, fingers);
        }
        let high = self.config.travel_height;
        let in_front = y < -0.03 && x > -0.25;
        if z < high - 0.02 && !in_front {
            // Rising off a handle bar: the fingers stay as wide as the cage, never squeezing
            // the bar (which would drag the door along).
            let wide = self.finger_command(self.config.cage_opening.max(o[layout::OPENING]));
            return self.toward(o, [x, y, high], self.config.speed, wide);
        }
        self.toward(o, [at[0], at[1], high], self.config.speed, fingers)
    }

    fn toward(&self, o: &[f32], at: [f32; 3], speed: f32, fingers: f32) -> [f32; 4] {
        let error: Vec<f32> = (0..3).map(|i| at[i] - o[layout::GRIP + i]).collect();
        if let Some(gain) = self.config.gain {
            // Proportional, each axis clipped, as the authors' experts.
            let d: Vec<f32> = error.iter().map(|e| (gain * e).clamp(-speed, speed)).collect();
            return [d[0], d[1], d[2], fingers];
        }
        let step = self.kitchen.action_scale;
        let d: Vec<f32> = error.iter().map(|e| e / step).collect();
        let norm = d.iter().map(|v| v * v).sum::<f32>().sqrt();
        let scale = if norm > speed { speed / norm } else { 1.0 };
        [d[0] * scale, d[1] * scale, d[2] * scale, fingers]
    }
}

/// Runs the expert on instance `instance` with its speed drawn from `rng`: until success or the
/// horizon (`kitchen-easy`), or to the horizon, succeeding at its last step (`to_horizon`).
pub fn demo(env: &mut KitchenEnv, instance: u64, config: &KitchenExpertConfig, rng: &mut impl Rng) -> Result<Episode, DemoFailure> {
    let expert = KitchenExpert::drawn(env.config().clone(), config, rng);
    let first = env.reset(instance);
    let budget = env.spec().max_episode_steps;
    let act = |obs: &crisp_env::Observation| expert.act(&obs.observation, &obs.desired_goal).to_vec();
    if config.to_horizon { crate::rollout_to_horizon(env, instance, first, budget, act) } else { crate::rollout(env, instance, first, budget, act) }
}

#[cfg(test)]
mod tests {
    use crisp_env::TaskKind;

    #[test]
    fn the_expert_solves_at_least_95_percent_of_instances() {
        for task in [TaskKind::Kitchen, TaskKind::KitchenEasy] {
            let ok = (0..40).filter(|&k| crate::attempt(task, 0, k).is_ok()).count();
            assert!(ok >= 38, "{task}: {ok}/40");
        }
    }

    #[test]
    fn demos_replay_exactly_from_their_first_state() {
        for task in [TaskKind::Kitchen, TaskKind::KitchenEasy] {
            let mut env = task.make();
            for k in 0..3 {
                let demo = crate::attempt(task, 0, k).expect("expert succeeds");
                let replay = crate::replay(env.as_mut(), &demo).expect("valid demo");
                assert!(replay.success, "{task} demo {k}");
                assert!(replay.max_state_error < 2e-4, "{task} demo {k}: {}", replay.max_state_error);
            }
        }
    }

    #[test]
    fn the_faithful_demos_run_to_the_horizon_and_fill_most_of_it() {
        let demos: Vec<_> = (0..12).filter_map(|k| crate::attempt(TaskKind::Kitchen, 0, k).ok()).collect();
        assert!(demos.len() >= 11);
        assert!(demos.iter().all(|d| d.actions.len() == 280));
        let mut lengths: Vec<usize> = demos.iter().map(|d| d.active_length(0.002)).collect();
        lengths.sort_unstable();
        let median = lengths[lengths.len() / 2];
        assert!((100..=140).contains(&median), "{lengths:?}");
    }
}
