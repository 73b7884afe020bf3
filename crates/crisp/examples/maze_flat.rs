//! Diagnostic: flat SAC + HER on the maze with a bare loop, optionally without the grid.
//! `cargo run --release -p crisp --example maze_flat -- [grid|nogrid] [horizon]`
use crisp_env::{Env, maze::MazeEnv};
use crisp_learn::normalizer::{Normalizer, NormalizerConfig};
use crisp_learn::replay::{Dims, Replay, ReplayEpisode, future_p};
use crisp_learn::sac::{Batch, Sac, SacConfig};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let grid = args.get(1).is_none_or(|a| a == "grid");
    let horizon: usize = args.get(2).and_then(|h| h.parse().ok()).unwrap_or(225);
    let od = if grid { 124 } else { 3 };
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let mut env = MazeEnv::new();
    let mut sac = Sac::new(od + 3, 4, SacConfig::default(), 1);
    let mut on = Normalizer::new(od, NormalizerConfig::default());
    let mut gn = Normalizer::new(3, NormalizerConfig::default());
    let mut replay = Replay::new(Dims { obs: od, goal: 3, action: 4 }, 1_000_000, true);
    let reward = |a: &[f32], g: &[f32]| if crisp_env::goal_distance(a, g) <= 0.05 { 0.0 } else { -1.0 };
    let input = |on: &Normalizer, gn: &Normalizer, o: &[f32], g: &[f32]| {
        let (mut o, mut g) = (o.to_vec(), g.to_vec());
        on.normalize(&mut o);
        gn.normalize(&mut g);
        let rows = o.len() / od;
        (0..rows).flat_map(|r| o[r * od..(r + 1) * od].iter().chain(&g[3 * r..3 * r + 3]).copied().collect::<Vec<_>>()).collect::<Vec<f32>>()
    };
    let mut episode = |sac: &Sac, on: &Normalizer, gn: &Normalizer, rng: &mut ChaCha8Rng, explore: bool, layout: u64| {
        let mut obs = env.reset(layout);
        let g = obs.desired_goal.clone();
        let mut ep = ReplayEpisode::default();
        ep.obs.extend_from_slice(&obs.observation[..od]);
        ep.achieved.extend_from_slice(&obs.achieved_goal);
        let mut ok = false;
        for _ in 0..horizon {
            let x = input(on, gn, &obs.observation[..od], &g);
            let a = if explore && rng.random_bool(0.2) { (0..4).map(|_| rng.random_range(-1.0..1.0)).collect() } else { sac.act(&x, 1, !explore, rng) };
            obs = env.step(&a).expect("step").obs;
            ep.goals.extend_from_slice(&g);
            ep.actions.extend_from_slice(&a);
            ep.penalties.push(0.0);
            ep.len += 1;
            ep.obs.extend_from_slice(&obs.observation[..od]);
            ep.achieved.extend_from_slice(&obs.achieved_goal);
            if reward(&obs.achieved_goal, &g) == 0.0 {
                ok = true;
                break;
            }
        }
        (ep, ok)
    };
    for epoch in 1..=400 {
        let layout = rng.random_range(0..100);
        let (ep, _) = episode(&sac, &on, &gn, &mut rng, true, layout);
        on.update(&ep.obs);
        gn.update(&ep.goals);
        replay.push(ep);
        let mut last = None;
        for _ in 0..10 {
            let s = replay.sample(256, future_p(4), &mut rng, &reward);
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
        if epoch % 25 == 0 {
            let mut eval_rng = ChaCha8Rng::seed_from_u64(99);
            let wins = (0..50).filter(|i| episode(&sac, &on, &gn, &mut eval_rng, false, 100 + i).1).count();
            println!("epoch {epoch}: test success {:.2} {:?}", wins as f32 / 50.0, last.map(|l| (l.critic, l.q_mean, l.entropy)));
        }
    }
}
