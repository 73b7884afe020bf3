//! Rung S1 of the fidelity ladder (docs/results/fidelity.md): the no-learning controller on the
//! maze, straight toward the goal (the maze expert's controller, `a = clip(6 (goal - p))` on
//! `maze`; the full-speed `clip((goal - p) / 0.05)` on `maze-easy`), run to `T` on the training
//! instances 0..100 and the test instances 100..200, scored under both success rules:
//! `cargo run --release -p crisp_expert --example straight_to_goal -- [maze|maze-easy|maze-small] [A..B]`.
use crisp_env::{Split, TaskKind};

fn main() {
    let task: TaskKind = std::env::args().nth(1).unwrap_or_else(|| "maze".into()).parse().expect("a task name");
    assert!(task.is_maze(), "the straight line is the maze's controller");
    let gain = if task.is_easy() { None } else { crisp_expert::maze::MazeExpertConfig::proportional().gain };
    let mut env = task.make();
    let horizon = env.spec().max_episode_steps;
    // An optional range `A..B` scores those instances instead of the two splits.
    let ranges: Vec<(String, std::ops::Range<u64>)> = match std::env::args().nth(2) {
        Some(r) => {
            let (a, b) = r.split_once("..").expect("a range A..B");
            vec![(format!("Instances {r}"), a.parse().expect("A")..b.parse().expect("B"))]
        }
        None => [Split::Train, Split::Test].into_iter().map(|s| (format!("{s:?} instances {:?}", s.range()), s.range())).collect(),
    };
    for (name, range) in ranges {
        let (mut ever, mut last) = (0, 0);
        for instance in range.clone() {
            let mut obs = env.reset(instance);
            let mut reached = false;
            for _ in 0..horizon {
                let (p, g) = (&obs.achieved_goal, &obs.desired_goal);
                let a = |i: usize| match gain {
                    Some(k) => (k * (g[i] - p[i])).clamp(-1.0, 1.0),
                    None => ((g[i] - p[i]) / 0.05).clamp(-1.0, 1.0),
                };
                let step = env.step(&[a(0), a(1), 0.0, 0.0]).expect("a valid action");
                reached |= step.success;
                obs = step.obs;
            }
            ever += usize::from(reached);
            last += usize::from(env.is_success(&obs.achieved_goal, &obs.desired_goal));
        }
        let n = range.count() as f64;
        println!("{task} {name}: success ever {:.2}, final {:.2}", ever as f64 / n, last as f64 / n);
    }
}
