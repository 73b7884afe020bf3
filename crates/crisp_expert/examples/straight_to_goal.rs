//! Rung S1 of the fidelity ladder (docs/results/fidelity.md): the no-learning controller on the
//! maze, straight toward the goal (the maze expert's controller, `a = clip(6 (goal - p))` on
//! `maze`; the full-speed `clip((goal - p) / 0.05)` on `maze-easy`), run to `T` on the training
//! instances 0..100 and the test instances 100..200, scored under both success rules:
//! `cargo run --release -p crisp_expert --example straight_to_goal -- [maze|maze-easy]`.
use crisp_env::{Split, TaskKind};

fn main() {
    let task: TaskKind = std::env::args().nth(1).unwrap_or_else(|| "maze".into()).parse().expect("a task name");
    assert!(task.is_maze(), "the straight line is the maze's controller");
    let gain = if task.is_easy() { None } else { crisp_expert::maze::MazeExpertConfig::proportional().gain };
    let mut env = task.make();
    let horizon = env.spec().max_episode_steps;
    for split in [Split::Train, Split::Test] {
        let (mut ever, mut last) = (0, 0);
        for instance in split.range() {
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
        let n = split.range().count() as f64;
        println!("{task} {split:?} instances {:?}: success ever {:.2}, final {:.2}", split.range(), ever as f64 / n, last as f64 / n);
    }
}
