//! Diagnostic: how hard is each maze layout, which ones does a checkpoint solve, and how well
//! does its primitive reach easy subgoals?
//! `cargo run -p crisp --example maze_difficulty -- [RUN_OR_CHECKPOINT_DIR...]`
//! (`SHOW=1` also prints the first subgoals of the first checkpoint's failed episodes).
//!
//! - For the test layouts 100..200: the room relation of start and goal (same room, adjacent
//!   rooms, diagonal rooms), whether the straight-line controller (full speed toward the goal,
//!   sliding along walls) solves it in 225 steps, and whether each checkpoint's deterministic
//!   agent does.
//! - A reach probe: 300 pairs of random free points 0.1-0.35 m apart on test layouts where the
//!   straight line gets from one to the other within `c` = 15 steps; how many of them each
//!   checkpoint's primitive reaches in 15 steps.
mod common;

use crisp::pip::Primitive;
use crisp::primitive::StraightLine;
use crisp_env::Env;
use crisp_env::maze::{MazeEnv, MazeLayout};
use rand::{Rng, SeedableRng};

fn relation(l: &MazeLayout) -> usize {
    let room = |(r, c): (usize, usize)| (r < l.wall_row, c < l.wall_col);
    let (a, b) = (room(l.start), room(l.goal));
    usize::from(a.0 != b.0) + usize::from(a.1 != b.1)
}

fn main() {
    let dirs: Vec<String> = std::env::args().skip(1).collect();
    let mut trainers: Vec<_> = dirs
        .iter()
        .map(|d| {
            let dir = crisp::checkpoint::resolve(std::path::Path::new(d)).expect("checkpoint");
            crisp::trainer::Trainer::from_checkpoint(&dir).expect("trainer")
        })
        .collect();
    let mut env = MazeEnv::new();
    let line = StraightLine::maze();
    // [relation][0: count, 1: straight line, 2..: checkpoints]
    let mut table = vec![vec![0usize; 2 + trainers.len()]; 3];
    for layout in 100..200u64 {
        let mut obs = env.reset(layout);
        let rel = relation(env.layout());
        let mut ok = false;
        for _ in 0..225 {
            let a = line.act(&obs.observation, &obs.desired_goal);
            let s = env.step(&a).expect("step");
            obs = s.obs;
            if s.success {
                ok = true;
                break;
            }
        }
        table[rel][0] += 1;
        table[rel][1] += usize::from(ok);
        for (k, t) in trainers.iter_mut().enumerate() {
            let evaluation = t.evaluate(layout..layout + 1, 1, None).expect("eval");
            let (rate, proposed) = (evaluation.success(), evaluation.proposed);
            table[rel][2 + k] += usize::from(rate > 0.5);
            if std::env::var("SHOW").is_ok() && rate < 0.5 && k == 0 {
                let l = env.layout();
                println!(
                    "layout {layout} rel {rel} wall row {} col {} gates {:?} start {:?} goal {:?} goal xy {:?}",
                    l.wall_row,
                    l.wall_col,
                    l.gates,
                    l.start,
                    l.goal,
                    &obs.desired_goal[..2]
                );
                for (_, subs, reached) in &proposed {
                    for (s, r) in subs.iter().zip(reached).take(6) {
                        println!("   sub ({:.2},{:.2}) -> ({:.2},{:.2})", s[0], s[1], r[0], r[1]);
                    }
                }
            }
        }
    }
    // Reach probe: from a random free point, a subgoal that the straight line reaches within
    // c = 15 steps at 0.1..0.35 m; how often does each checkpoint's primitive reach it?
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let prims: Vec<_> = trainers.iter().map(crisp::trainer::Trainer::primitive).collect();
    let mut probes = 0usize;
    let mut hits = vec![0usize; prims.len()];
    while probes < 300 {
        let layout = rng.random_range(100..200u64);
        let first = env.reset(layout);
        let start = common::free_point(&mut env, &first, &mut rng);
        let target = common::free_point(&mut env, &first, &mut rng);
        let d = ((start[0] - target[0]).powi(2) + (start[1] - target[1]).powi(2)).sqrt();
        if !(0.1..0.35).contains(&d) {
            continue;
        }
        let sub = &target[..3];
        let mut reaches = |p: &dyn Primitive| common::reaches(&mut env, &start, &first.desired_goal, sub, 15, |o| p.act(o, sub));
        if !reaches(&line) {
            continue;
        }
        probes += 1;
        for (k, p) in prims.iter().enumerate() {
            hits[k] += usize::from(reaches(p));
        }
    }
    println!("reach probe: {probes} straight-line-reachable subgoals 0.1-0.35 m away, primitive hits: {hits:?}");
    println!("relation   layouts  straight-line  {}", dirs.join("  "));
    for (rel, row) in table.iter().enumerate() {
        let name = ["same room", "adjacent", "diagonal"][rel];
        println!("{name:<10} {:>7}  {:>13}  {}", row[0], row[1], row[2..].iter().map(ToString::to_string).collect::<Vec<_>>().join("  "));
    }
}
