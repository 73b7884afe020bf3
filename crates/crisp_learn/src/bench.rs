//! Throughput measurements of the learners (for `crisp bench`; never asserted in tests).

use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::sac::{Batch, Sac, SacConfig};

/// One SAC throughput measurement.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct SacThroughput {
    /// Hidden widths.
    pub hidden: Vec<usize>,
    /// Hidden activation.
    pub activation: crate::nn::Activation,
    /// Batch rows.
    pub batch: usize,
    /// Learners updating at once, one per thread (2 = both levels of the hierarchy).
    pub learners: usize,
    /// Updates timed per learner.
    pub updates: usize,
    /// Total updates per second, all learners together.
    pub updates_per_s: f64,
}

fn random_batch(rows: usize, obs_dim: usize, action_dim: usize, rng: &mut ChaCha8Rng) -> Batch {
    let mut v = |n: usize| -> Vec<f32> { (0..n).map(|_| rng.random_range(-1.0..1.0)).collect() };
    Batch {
        len: rows,
        obs: v(rows * obs_dim),
        actions: v(rows * action_dim),
        rewards: (0..rows).map(|i| if i % 7 == 0 { 0.0 } else { -1.0 }).collect(),
        next_obs: v(rows * obs_dim),
        dones: vec![0.0; rows],
    }
}

/// Times `updates` SAC updates (actor, twin critics, targets, Adam) of `learners` learners
/// running at once on named threads, after 3 warm-up updates each.
pub fn sac_throughput(hidden: &[usize], activation: crate::nn::Activation, batch: usize, obs_dim: usize, action_dim: usize, updates: usize, learners: usize) -> SacThroughput {
    let config = SacConfig { hidden: hidden.to_vec(), activation, ..SacConfig::default() };
    let mut sacs: Vec<(Sac, Batch)> = (0..learners)
        .map(|i| {
            let mut rng = ChaCha8Rng::seed_from_u64(i as u64);
            (Sac::new(obs_dim, action_dim, config.clone(), i as u64), random_batch(batch, obs_dim, action_dim, &mut rng))
        })
        .collect();
    for (sac, b) in &mut sacs {
        for _ in 0..3 {
            let _ = sac.update(b, None);
        }
    }
    let start = Instant::now();
    std::thread::scope(|scope| {
        let handles: Vec<_> = sacs
            .iter_mut()
            .enumerate()
            .filter_map(|(i, (sac, b))| {
                std::thread::Builder::new()
                    .name(format!("crisp-bench-{i}"))
                    .spawn_scoped(scope, move || {
                        for _ in 0..updates {
                            let _ = sac.update(b, None);
                        }
                    })
                    .ok()
            })
            .collect();
        for h in handles {
            let _ = h.join();
        }
    });
    let secs = start.elapsed().as_secs_f64();
    SacThroughput { hidden: hidden.to_vec(), activation, batch, learners, updates, updates_per_s: (updates * learners) as f64 / secs }
}
