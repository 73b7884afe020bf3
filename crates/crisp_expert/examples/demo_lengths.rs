//! Demo lengths and expert success of a task over its first N training instances, without
//! writing a file: `cargo run --release -p crisp_expert --example demo_lengths -- TASK [N]`.
use crisp_env::TaskKind;

fn main() {
    let task: TaskKind = std::env::args().nth(1).expect("TASK").parse().expect("a task name");
    let n: usize = std::env::args().nth(2).and_then(|a| a.parse().ok()).unwrap_or(100);
    let t0 = std::time::Instant::now();
    // MAZE=clearance,tolerance,waypoints[,corners] tries other maze expert settings.
    let maze: Option<Vec<f32>> = std::env::var("MAZE").ok().map(|v| v.split(',').map(|x| x.parse().expect("a number")).collect());
    // KITCHEN=advance,tolerance,gain tries other kitchen expert settings.
    let kitchen: Option<Vec<f32>> = std::env::var("KITCHEN").ok().map(|v| v.split(',').map(|x| x.parse().expect("a number")).collect());
    let ok: Vec<_> = (0..n as u64)
        .map(|k| match (&maze, &kitchen) {
            (_, Some(m)) if task == TaskKind::Kitchen => {
                let config =
                    crisp_expert::kitchen::KitchenExpertConfig { advance: m[0], tolerance: m[1], gain: Some(m[2]), ..crisp_expert::kitchen::KitchenExpertConfig::proportional() };
                let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(0);
                rng.set_stream(k);
                crisp_expert::kitchen::demo(&mut crisp_env::kitchen::KitchenEnv::new(), k, &config, &mut rng)
            }
            (Some(m), _) if task.is_maze() && !task.is_easy() => {
                let maze = task.maze_config().expect("a maze");
                let mut config = crisp_expert::maze::MazeExpertConfig::for_task(&maze);
                config.rrt.clearance_margin = m[0];
                config.waypoint_tolerance = m[1];
                config.waypoints = m[2] as usize;
                if let Some(&corners) = m.get(3) {
                    config.keep_corners = corners > 0.0;
                }
                let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(0);
                rng.set_stream(k);
                crisp_expert::maze::demo(&mut crisp_env::maze::MazeEnv::with_config(maze), k, &config, &mut rng).map(|(e, _)| e)
            }
            _ => crisp_expert::attempt(task, 0, k),
        })
        .collect();
    let failures: Vec<String> = ok.iter().enumerate().filter_map(|(k, r)| r.as_ref().err().map(|e| format!("{k}: {e}"))).collect();
    let episodes: Vec<_> = ok.into_iter().filter_map(Result::ok).collect();
    let spec = task.make().spec().clone();
    let set = crisp_expert::demo_set(task, 0, episodes);
    println!("{task}: expert succeeds on {}/{n} instances ({:.1} s)", set.episodes.len(), t0.elapsed().as_secs_f32());
    for f in failures.iter().take(10) {
        println!("  failed {f}");
    }
    for line in crisp_expert::LengthReport::of(&set, spec.max_episode_steps, spec.low_level_horizon).lines() {
        println!("{line}");
    }
}
