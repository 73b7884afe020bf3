use super::*;
use crisp_env::{EnvSpec, Observation, Scene, Step};

/// A point on a line: `x += clamp(a, -1, 1) * 0.1`; reached within 0.05.
struct Line {
    spec: EnvSpec,
    x: f32,
    goal: f32,
}

impl Line {
    fn new() -> Self {
        let spec = EnvSpec {
            name: "line",
            obs_dim: 1,
            goal_dim: 1,
            action_dim: 1,
            action_low: vec![-1.0],
            action_high: vec![1.0],
            obs_low: vec![-10.0],
            obs_high: vec![10.0],
            goal_low: vec![-10.0],
            goal_high: vec![10.0],
            distance_threshold: 0.05,
            goal_metric: crisp_env::GoalMetric::L2,
            subgoal_metric: crisp_env::GoalMetric::L2,
            max_episode_steps: 100,
            low_level_horizon: 3,
            high_level_horizon: 10,
            grid_dims: 0..0,
            subgoal_snap: None,
        };
        Self { spec, x: 0.0, goal: 1.0 }
    }
}

impl Env for Line {
    fn spec(&self) -> &EnvSpec {
        &self.spec
    }
    fn reset(&mut self, _seed: u64) -> Observation {
        self.x = 0.0;
        self.observe()
    }
    fn step(&mut self, action: &[f32]) -> Result<Step, EnvError> {
        self.x += action[0].clamp(-1.0, 1.0) * 0.1;
        let obs = self.observe();
        let success = self.is_success(&obs.achieved_goal, &obs.desired_goal);
        Ok(Step { obs, reward: if success { 0.0 } else { -1.0 }, terminated: false, truncated: false, success })
    }
    fn reset_to_state(&mut self, observation: &[f32], desired_goal: &[f32]) -> Result<Observation, EnvError> {
        self.x = observation[0];
        self.goal = desired_goal[0];
        Ok(self.observe())
    }
    fn observe(&self) -> Observation {
        Observation { observation: vec![self.x], achieved_goal: vec![self.x], desired_goal: vec![self.goal] }
    }
    fn scene(&self) -> Scene {
        Scene { bodies: vec![], markers: vec![], bounds: [[0.0; 3], [1.0; 3]] }
    }
}

/// Demo states at 0, 0.1, ..., 1.0 (eleven states).
fn demo() -> Episode {
    let xs: Vec<Vec<f32>> = (0..=10).map(|i| vec![i as f32 * 0.1]).collect();
    Episode { layout: 0, observations: xs.clone(), achieved_goals: xs.clone(), desired_goals: vec![vec![1.0]; 11], actions: vec![vec![1.0]; 10] }
}

/// Full speed toward the subgoal: covers 0.1 per step, so with a budget of 3 steps it
/// reaches states up to 3 demo states ahead (0.3 + threshold 0.05) and not 4 (0.4).
fn primitive(obs: &[f32], subgoal: &[f32]) -> Vec<f32> {
    vec![((subgoal[0] - obs[0]) / 0.1).clamp(-1.0, 1.0)]
}

fn segments(variant: PipVariant) -> (Vec<(usize, usize)>, Parsed) {
    let config = PipConfig { variant, reach_budget: 3, ..PipConfig::default() };
    let parsed = parse(&mut Line::new(), &primitive, &demo(), 0, &config).expect("parses");
    (parsed.trace.segments.iter().map(|s| (s.start, s.end)).collect(), parsed)
}

#[test]
fn paper_variant_takes_the_last_reachable_state() {
    let (segs, parsed) = segments(PipVariant::Paper);
    assert_eq!(segs, vec![(0, 3), (3, 6), (6, 9), (9, 10)]);
    // One transition per segment, labelled with the subgoal state's achieved goal.
    let t: Vec<_> = parsed.transitions.iter().map(|t| (t.from, t.to)).collect();
    assert_eq!(t, segs);
    assert!((parsed.transitions[1].subgoal[0] - 0.6).abs() < 1e-6);
    // The failures are the candidates four states ahead; after each, the failed candidate is
    // tried again from the new s_in.
    let failed: Vec<_> = parsed.trace.failed_attempts().map(|a| (a.from, a.candidate)).collect();
    assert_eq!(failed, vec![(0, 4), (3, 7), (6, 10)]);
    let tried: Vec<_> = parsed.trace.attempts.iter().map(|a| (a.from, a.candidate)).collect();
    let want = vec![(0, 1), (0, 2), (0, 3), (0, 4), (3, 4), (3, 5), (3, 6), (3, 7), (6, 7), (6, 8), (6, 9), (6, 10), (9, 10)];
    assert_eq!(tried, want);
    let miss = parsed.trace.failed_attempts().next().expect("a failure");
    assert_eq!(miss.steps_used, 3);
    assert!((miss.closest_distance - 0.1).abs() < 1e-5, "{}", miss.closest_distance);
    assert_eq!(miss.path.len(), 4, "start plus three steps");
}

#[test]
fn paper_variant_with_a_one_state_primitive_gives_one_state_segments() {
    // A budget of one step reaches exactly the next demo state: every state is a subgoal,
    // and no state is skipped after a miss.
    let config = PipConfig { variant: PipVariant::Paper, reach_budget: 1, ..PipConfig::default() };
    let parsed = parse(&mut Line::new(), &primitive, &demo(), 0, &config).expect("parses");
    let segs: Vec<_> = parsed.trace.segments.iter().map(|s| (s.start, s.end)).collect();
    assert_eq!(segs, (0..10).map(|i| (i, i + 1)).collect::<Vec<_>>());
}

#[test]
fn authors_variant_takes_the_first_unreachable_state_for_every_state_of_the_segment() {
    let (segs, parsed) = segments(PipVariant::Authors);
    assert_eq!(segs, vec![(0, 4), (4, 8), (8, 10)]);
    let t: Vec<_> = parsed.transitions.iter().map(|t| (t.from, t.to)).collect();
    let want: Vec<_> = (0..4).map(|s| (s, 4)).chain((4..8).map(|s| (s, 8))).chain((8..10).map(|s| (s, 10))).collect();
    assert_eq!(t, want);
}

#[test]
fn fixed_window_parsing_gives_windows_of_k() {
    for k in [1, 2, 3, 4, 7, 20] {
        let (segs, parsed) = segments(PipVariant::FixedWindow { k });
        assert!(parsed.trace.attempts.is_empty(), "no rollouts");
        assert_eq!(segs.first().map(|s| s.0), Some(0));
        assert_eq!(segs.last().map(|s| s.1), Some(10));
        for w in segs.windows(2) {
            assert_eq!(w[0].1, w[1].0, "segments chain");
        }
        for &(a, b) in &segs[..segs.len() - 1] {
            assert_eq!(b - a, k.min(10), "k = {k}");
        }
    }
}

#[test]
fn a_primitive_that_cannot_move_adds_no_segment() {
    let config = PipConfig { variant: PipVariant::Paper, reach_budget: 3, ..PipConfig::default() };
    let still = |_: &[f32], _: &[f32]| vec![0.0];
    let parsed = parse(&mut Line::new(), &still, &demo(), 0, &config).expect("parses");
    assert!(parsed.trace.segments.is_empty());
    assert!(parsed.transitions.is_empty());
    assert!(parsed.trace.attempts.iter().all(|a| !a.reached && a.steps_used == 3));
}

#[test]
fn parse_all_is_parallel_and_deterministic() {
    let demos = vec![demo(); 16];
    let make = || -> Box<dyn Env> { Box::new(Line::new()) };
    let config = PipConfig { variant: PipVariant::Paper, reach_budget: 3, ..PipConfig::default() };
    let a = parse_all(&demos, &make, &primitive, &config).expect("parses");
    let b = parse_all(&demos, &make, &primitive, &config).expect("parses");
    assert_eq!(a, b);
    assert!(a.iter().enumerate().all(|(i, p)| p.trace.demo == i));
    let s = stats(&demos, &a, &GoalMetric::L2);
    assert!((s.segments_per_demo - 4.0).abs() < 1e-6);
}

#[test]
fn a_parse_split_into_a_few_env_steps_at_a_time_is_the_whole_parse() {
    for variant in [PipVariant::Paper, PipVariant::Authors] {
        for env_steps in [1, 2] {
            let config = PipConfig { variant, reach_budget: 3, min_subgoal_step: 0.0 };
            let (demo, mut env) = (demo(), Line::new());
            let mut parser = Parser::new(&demo, 0, &config);
            let mut steps = 0;
            while !parser.step_within(&mut env, &primitive, &demo, env_steps).expect("steps") {
                steps += 1;
                assert!(steps < 1000, "{variant}: the parse ends");
            }
            let whole = parse(&mut Line::new(), &primitive, &demo, 0, &config).expect("parses");
            let most = whole.trace.attempts.iter().map(|a| a.steps_used).max().unwrap_or(0);
            assert!(most > env_steps, "{variant}: some attempt is longer than {env_steps} env steps ({most})");
            // Steps that return without ending the parse: more than its attempts, since some
            // stopped inside an attempt.
            assert!(steps > whole.trace.attempts.len(), "{variant}, {env_steps} env steps: {steps} steps for {} attempts", whole.trace.attempts.len());
            assert_eq!(parser.finish(), whole, "{variant}, {env_steps} env steps at a time");
        }
    }
}

#[test]
fn a_parser_makes_one_attempt_per_step_and_ends_where_parse_ends() {
    for variant in [PipVariant::Paper, PipVariant::Authors, PipVariant::FixedWindow { k: 3 }] {
        for min_subgoal_step in [0.0, 0.25] {
            let config = PipConfig { variant, reach_budget: 3, min_subgoal_step };
            let (demo, mut env) = (demo(), Line::new());
            let mut parser = Parser::new(&demo, 0, &config);
            let mut steps = 0;
            loop {
                let before = parser.attempts();
                let done = parser.step(&mut env, &primitive, &demo).expect("steps");
                steps += 1;
                assert!(parser.attempts() - before <= 1, "{variant}: one attempt per step");
                if done {
                    break;
                }
                assert_eq!(parser.attempts(), before + 1, "{variant}: a step that does not end the parse makes an attempt");
                assert!(steps < 100, "{variant}: the parse ends");
            }
            assert!(parser.done());
            // Stepping on after the end changes nothing.
            assert!(parser.step(&mut env, &primitive, &demo).expect("done"));
            let attempts = parser.attempts();
            assert!(steps >= attempts && steps <= attempts + 1, "{variant}: {steps} steps for {attempts} attempts");
            let stepped = parser.finish();
            assert_eq!(stepped, parse(&mut Line::new(), &primitive, &demo, 0, &config).expect("parses"));
            assert_eq!(stepped.trace.segments.last().map(|s| s.end), Some(10), "{variant}: the last segment ends at the final state");
        }
    }
}

/// `Line`, counting its resets.
struct CountingLine {
    line: Line,
    resets: usize,
}

impl Env for CountingLine {
    fn spec(&self) -> &EnvSpec {
        self.line.spec()
    }
    fn reset(&mut self, seed: u64) -> Observation {
        self.line.reset(seed)
    }
    fn step(&mut self, action: &[f32]) -> Result<Step, EnvError> {
        self.line.step(action)
    }
    fn reset_to_state(&mut self, observation: &[f32], desired_goal: &[f32]) -> Result<Observation, EnvError> {
        self.resets += 1;
        self.line.reset_to_state(observation, desired_goal)
    }
    fn observe(&self) -> Observation {
        self.line.observe()
    }
    fn scene(&self) -> Scene {
        self.line.scene()
    }
}

#[test]
fn attempts_within_reach_of_a_start_already_reset_skip_the_reset_and_match_a_fresh_one() {
    // The achieved goal rests at 0 for four states (an object before the gripper reaches it),
    // then moves 0.1 per state.
    let xs: Vec<Vec<f32>> = [0.0, 0.0, 0.0, 0.0, 0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7].iter().map(|&x| vec![x]).collect();
    let n = xs.len();
    let demo = Episode { layout: 0, observations: xs.clone(), achieved_goals: xs, desired_goals: vec![vec![0.7]; n], actions: vec![vec![1.0]; n - 1] };
    let config = PipConfig { variant: PipVariant::Paper, reach_budget: 3, ..PipConfig::default() };
    let mut env = CountingLine { line: Line::new(), resets: 0 };
    let parsed = parse(&mut env, &primitive, &demo, 0, &config).expect("parses");
    // Every attempt is the one a reset to its start gives.
    for a in &parsed.trace.attempts {
        let fresh = attempt(&mut Line::new(), &primitive, &demo, a.from, a.candidate, config.reach_budget, &mut None).expect("rolls out");
        assert_eq!(a, &fresh);
    }
    // Only the first attempt from each start, and those that must roll out, reset.
    let zero_step_repeats = parsed.trace.attempts.windows(2).filter(|w| w[1].from == w[0].from && w[1].steps_used == 0).count();
    // From state 0: candidates 2, 3 and 4 (still at 0) after candidate 1, which reset.
    assert_eq!(zero_step_repeats, 3, "{:?}", parsed.trace.attempts);
    assert_eq!(env.resets, parsed.trace.attempts.len() - zero_step_repeats);
}
