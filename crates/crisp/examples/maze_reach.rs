//! Diagnostic: how fast does SAC + HER learn the maze *primitive* alone, with and without the
//! wall grid in its input? `cargo run -p crisp --example maze_reach -- [grid|nogrid|rawgrid|scaledgrid:F|normgrid:F] [updates] [batch] [relu|tanh] [width]`
//! (`grid`: normalized as the trainer does; `nogrid`: the 121 cells zeroed; `rawgrid`: the cells
//! as 0/1, only the gripper position normalized; `scaledgrid:F`: the cells as 0/F;
//! `normgrid:F`: normalized, then times F, as the trainer's `grid_scale`).
//!
//! Each episode starts at a random free point of a training layout (0..100) with a subgoal at a
//! random free point 0.1-0.35 m away that the straight line reaches within `c` = 15 steps, and
//! runs 15 steps (what the primitive of the hierarchy is asked to do). After each episode,
//! `updates` updates of `batch` rows (10 x 256, the CPU preset). Every 100 episodes the
//! deterministic policy is scored on 200 such pairs on the test layouts (100..200).
mod common;

use crisp::pip::Primitive;
use crisp::primitive::StraightLine;
use crisp_env::Env;
use crisp_env::maze::MazeEnv;
use crisp_learn::normalizer::{Normalizer, NormalizerConfig};
use crisp_learn::replay::{Dims, Replay, ReplayEpisode, future_p};
use crisp_learn::sac::{Batch, Sac, SacConfig};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const C: usize = 15;

/// A start observation and a subgoal on `layout` that the straight line joins within `C` steps.
fn pair(env: &mut MazeEnv, layout: u64, rng: &mut ChaCha8Rng) -> (Vec<f32>, Vec<f32>, Vec<f32>) {
    let first = env.reset(layout);
    let line = StraightLine::maze();
    loop {
        let (start, target) = (common::free_point(env, &first, rng), common::free_point(env, &first, rng));
        let d = crisp_env::goal_distance(&start[..3], &target[..3]);
        if !(0.1..0.35).contains(&d) {
            continue;
        }
        let sub = target[..3].to_vec();
        if common::reaches(env, &start, &first.desired_goal, &sub, C, |o| line.act(o, &sub)) {
            return (start, sub, first.desired_goal.clone());
        }
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let mode = args.get(1).map_or("grid", String::as_str).to_owned();
    // `nogrid`, `rawgrid` and `scaledgrid:F` all feed the cells as 0/F (F = 0, 1, F) in place of
    // their normalized values; `normgrid:F` scales the normalized values as the trainer does.
    let parse = |f: &str| f.parse::<f32>().unwrap_or_else(|_| panic!("{mode}: F must be a number"));
    let (raw_scale, norm_scale) = match mode.as_str() {
        "grid" => (None, 1.0),
        "nogrid" => (Some(0.0), 1.0),
        "rawgrid" => (Some(1.0), 1.0),
        m => match (m.strip_prefix("scaledgrid:"), m.strip_prefix("normgrid:")) {
            (Some(f), _) => (Some(parse(f)), 1.0),
            (_, Some(f)) => (None, parse(f)),
            _ => panic!("mode: grid, nogrid, rawgrid, scaledgrid:F or normgrid:F"),
        },
    };
    let updates: usize = args.get(2).and_then(|v| v.parse().ok()).unwrap_or(10);
    let batch: usize = args.get(3).and_then(|v| v.parse().ok()).unwrap_or(256);
    let net = SacConfig {
        activation: if args.get(4).is_some_and(|a| a == "tanh") { crisp_learn::nn::Activation::Tanh } else { crisp_learn::nn::Activation::Relu },
        hidden: vec![args.get(5).and_then(|v| v.parse().ok()).unwrap_or(256); 3],
        ..SacConfig::default()
    };
    let od = 124;
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let mut env = MazeEnv::new();
    let mut sac = Sac::new(od + 3, 4, net, 1);
    let mut on = Normalizer::new(od, NormalizerConfig::default()).with_scale(3..od, norm_scale);
    let mut gn = Normalizer::new(3, NormalizerConfig::default());
    let mut replay = Replay::new(Dims { obs: od, goal: 3, action: 4 }, 1_000_000, true);
    let reward = |a: &[f32], g: &[f32]| if crisp_env::goal_distance(a, g) <= 0.05 { 0.0 } else { -1.0 };
    let input = |on: &Normalizer, gn: &Normalizer, o: &[f32], g: &[f32]| {
        let raw = o.to_vec();
        let (mut o, mut g) = (o.to_vec(), g.to_vec());
        on.normalize(&mut o);
        gn.normalize(&mut g);
        let rows = o.len() / od;
        let mut out = Vec::with_capacity(rows * (od + 3));
        for r in 0..rows {
            let row = &mut o[r * od..(r + 1) * od];
            if let Some(f) = raw_scale {
                for (v, &w) in row[3..].iter_mut().zip(&raw[r * od + 3..(r + 1) * od]) {
                    *v = w * f;
                }
            }
            out.extend_from_slice(row);
            out.extend_from_slice(&g[3 * r..3 * r + 3]);
        }
        out
    };
    let mut eval_rng = ChaCha8Rng::seed_from_u64(99);
    let probes: Vec<_> = (0..200)
        .map(|_| {
            let layout = eval_rng.random_range(100..200);
            let (s, g, d) = pair(&mut env, layout, &mut eval_rng);
            (s, g, d)
        })
        .collect();
    let started = std::time::Instant::now();
    for episode in 1..=2000 {
        let layout = rng.random_range(0..100);
        let (start, sub, desired) = pair(&mut env, layout, &mut rng);
        let mut obs = env.reset_to_state(&start, &desired).expect("reset");
        let mut ep = ReplayEpisode::default();
        ep.obs.extend_from_slice(&obs.observation);
        ep.achieved.extend_from_slice(&obs.achieved_goal);
        for _ in 0..C {
            let x = input(&on, &gn, &obs.observation, &sub);
            let a: Vec<f32> = if rng.random_bool(0.2) { (0..4).map(|_| rng.random_range(-1.0..1.0)).collect() } else { sac.act(&x, 1, false, &mut rng) };
            obs = env.step(&a).expect("step").obs;
            ep.goals.extend_from_slice(&sub);
            ep.actions.extend_from_slice(&a);
            ep.penalties.push(0.0);
            ep.len += 1;
            ep.obs.extend_from_slice(&obs.observation);
            ep.achieved.extend_from_slice(&obs.achieved_goal);
            if reward(&obs.achieved_goal, &sub) == 0.0 {
                break;
            }
        }
        on.update(&ep.obs);
        gn.update(&ep.goals);
        replay.push(ep);
        let mut last = None;
        for _ in 0..updates {
            let s = replay.sample(batch, future_p(4), &mut rng, &reward);
            let b = Batch {
                len: s.len,
                obs: input(&on, &gn, &s.obs, &s.goals),
                actions: s.actions,
                rewards: s.rewards,
                next_obs: input(&on, &gn, &s.next_obs, &s.goals),
                dones: vec![0.0; s.len],
            };
            last = Some(sac.update(&b, None).expect("finite"));
        }
        if episode % 100 == 0 {
            let mut hits = 0;
            for (s, g, d) in &probes {
                hits += usize::from(common::reaches(&mut env, s, d, g, C, |o| sac.act(&input(&on, &gn, o, g), 1, true, &mut rng)));
            }
            let l = last.expect("updated");
            println!(
                "episode {episode} ({} updates, {:.0} s): reach {:.2}  critic {:.3} q {:.1}",
                episode * updates,
                started.elapsed().as_secs_f32(),
                hits as f32 / probes.len() as f32,
                l.critic,
                l.q_mean
            );
        }
    }
}
