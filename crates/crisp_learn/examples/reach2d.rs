//! Sanity check of SAC + HER on a 2-D point: start at the origin, goal uniform in [-0.5, 0.5]^2,
//! action * 0.05 per step, threshold 0.05, 50 steps. Prints deterministic success as it learns.
//! `cargo run --release -p crisp_learn --example reach2d`
use crisp_learn::normalizer::{Normalizer, NormalizerConfig};
use crisp_learn::replay::{Dims, Replay, ReplayEpisode, future_p};
use crisp_learn::sac::{Batch, Sac, SacConfig};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn main() {
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let mut sac = Sac::new(4, 2, SacConfig::default(), 1);
    let mut on = Normalizer::new(2, NormalizerConfig::default());
    let mut gn = Normalizer::new(2, NormalizerConfig::default());
    let mut replay = Replay::new(Dims { obs: 2, goal: 2, action: 2 }, 1_000_000, true);
    let reward = |a: &[f32], g: &[f32]| if ((a[0] - g[0]).powi(2) + (a[1] - g[1]).powi(2)).sqrt() <= 0.05 { 0.0 } else { -1.0 };
    let input = |on: &Normalizer, gn: &Normalizer, o: &[f32], g: &[f32]| {
        let (mut o, mut g) = (o.to_vec(), g.to_vec());
        on.normalize(&mut o);
        gn.normalize(&mut g);
        let rows = o.len() / 2;
        (0..rows).flat_map(|r| [o[2 * r], o[2 * r + 1], g[2 * r], g[2 * r + 1]]).collect::<Vec<f32>>()
    };
    let episode = |sac: &Sac, on: &Normalizer, gn: &Normalizer, rng: &mut ChaCha8Rng, explore: bool| {
        let g = [rng.random_range(-0.5..0.5f32), rng.random_range(-0.5..0.5f32)];
        let mut p = [0.0f32, 0.0];
        let mut ep = ReplayEpisode::default();
        ep.obs.extend_from_slice(&p);
        ep.achieved.extend_from_slice(&p);
        let mut ok = false;
        for _ in 0..50 {
            let x = input(on, gn, &p, &g);
            let a = if explore && rng.random_bool(0.2) { vec![rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)] } else { sac.act(&x, 1, !explore, rng) };
            p[0] = (p[0] + 0.05 * a[0]).clamp(-1.0, 1.0);
            p[1] = (p[1] + 0.05 * a[1]).clamp(-1.0, 1.0);
            ep.goals.extend_from_slice(&g);
            ep.actions.extend_from_slice(&a);
            ep.penalties.push(0.0);
            ep.len += 1;
            ep.obs.extend_from_slice(&p);
            ep.achieved.extend_from_slice(&p);
            if reward(&p, &g) == 0.0 {
                ok = true;
                if !explore {
                    break;
                }
            }
        }
        (ep, ok)
    };
    for epoch in 1..=300 {
        let (ep, _) = episode(&sac, &on, &gn, &mut rng, true);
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
            let wins = (0..50).filter(|_| episode(&sac, &on, &gn, &mut eval_rng, false).1).count();
            println!("epoch {epoch}: success {:.2} {:?}", wins as f32 / 50.0, last);
        }
    }
}
