//! Throughput measurements of the learners (for `crisp bench`; never asserted in tests).

use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::sac::{Batch, Sac, SacConfig};

/// One SAC throughput measurement.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct SacThroughput {
    /// The device the learners trained on.
    pub device: crate::Compute,
    /// Hidden widths.
    pub hidden: Vec<usize>,
    /// Hidden activation.
    pub activation: crate::nn::Activation,
    /// Batch rows.
    pub batch: usize,
    /// Learners updating at once, each on its own thread (2 = both levels of the hierarchy).
    pub learners: usize,
    /// Threads of each learner's own pool (its GEMMs and element-wise ops run there).
    pub threads_per_learner: usize,
    /// Updates timed per learner.
    pub updates: usize,
    /// Total updates per second, all learners together.
    pub updates_per_s: f64,
    /// Matrix-multiply FLOPs of one update ([`sac_update_flops`]).
    pub flops_per_update: f64,
    /// The same update's FLOPs with the critics' weight gradients in the actor step
    /// ([`tracked_critic_sac_update_flops`]): what the `PyTorch` comparison computes.
    pub tracked_critic_flops_per_update: f64,
    /// The sustained GEMM rate of as many learners on as many threads at the update's main shape
    /// (`[batch, hidden] x [hidden, hidden]`, [`gemm_gflops`]): the roofline the update is read
    /// against. Filled by [`with_roofline`]; 0 until then.
    pub gemm_gflops: f64,
    /// `updates_per_s * flops_per_update` as a fraction of `gemm_gflops`.
    pub roofline_fraction: f64,
}

/// Matrix-multiply FLOPs of one forward pass of a fully connected network with layer widths
/// `dims` (input first, output last) at `batch` rows: `2 * batch * sum_i d_i * d_(i+1)`.
pub fn mlp_forward_flops(dims: &[usize], batch: usize) -> f64 {
    2.0 * batch as f64 * dims.windows(2).map(|w| (w[0] * w[1]) as f64).sum::<f64>()
}

/// Matrix-multiply FLOPs of one SAC update ([`Sac::update`]), counting a backward pass as twice
/// its forward pass (the gradients of each layer's input and of its weights):
/// - the target: the actor on `s'` and both target critics, forward only: `F_a + 2 F_c`;
/// - the critic step: both critics forward and backward: `3 * 2 F_c`;
/// - the actor step: the actor and both critics forward, then backward through both, the
///   critics' weights out of the graph (their input gradients only): `3 F_a + 2 * 2 F_c`.
///
/// In all `4 F_a + 12 F_c`, with `F_a` the actor's forward FLOPs (`obs_dim -> hidden ->
/// 2 action_dim`) and `F_c` one critic's (`obs_dim + action_dim -> hidden -> 1`). Bias adds,
/// activations and Adam are left out: Adam's ten-odd FLOPs per parameter are about 0.3 % of the
/// products at 3 x 256, batch 256.
pub fn sac_update_flops(obs_dim: usize, action_dim: usize, hidden: &[usize], batch: usize) -> f64 {
    let (actor, critic) = pass_flops(obs_dim, action_dim, hidden, batch);
    4.0 * actor + 12.0 * critic
}

/// [`sac_update_flops`] of an update whose actor step also computes the critics' weight
/// gradients (`4 F_a + 14 F_c`): a SAC that leaves the critics' parameters in the actor's graph,
/// as `scripts/sac_torch.py` (and most `PyTorch` SACs) do.
pub fn tracked_critic_sac_update_flops(obs_dim: usize, action_dim: usize, hidden: &[usize], batch: usize) -> f64 {
    let (actor, critic) = pass_flops(obs_dim, action_dim, hidden, batch);
    4.0 * actor + 14.0 * critic
}

/// One forward pass's FLOPs of the actor and of one critic.
fn pass_flops(obs_dim: usize, action_dim: usize, hidden: &[usize], batch: usize) -> (f64, f64) {
    let with_ends = |d_in: usize, d_out: usize| -> Vec<usize> { std::iter::once(d_in).chain(hidden.iter().copied()).chain(std::iter::once(d_out)).collect() };
    (mlp_forward_flops(&with_ends(obs_dim, 2 * action_dim), batch), mlp_forward_flops(&with_ends(obs_dim + action_dim, 1), batch))
}

/// A rayon pool of `threads` threads (at least one) named `crisp-bench-<name>-<i>`. burn-flex's
/// GEMM (the `gemm` crate) and its element-wise kernels split their work over the pool they run
/// in, so a learner inside a one-thread pool runs on one core.
fn pool(name: &str, threads: usize) -> rayon::ThreadPool {
    let name = name.to_owned();
    rayon::ThreadPoolBuilder::new().num_threads(threads.max(1)).thread_name(move |i| format!("crisp-bench-{name}-{i}")).build().expect("a thread pool for the benchmark")
}

/// The sustained f32 GEMM rate, in GFLOP/s, of `learners` products at once, each in its own
/// pool of `threads_per_learner` threads, multiplying `[m, k] x [k, n]` on the plain `device`
/// (the GEMM every SAC update runs on: burn-flex's on the CPU) for about `seconds`, after one
/// warm-up product; all together. On the CPU each product's values are read back (as the
/// update's reads are); on a GPU the device is synchronized instead, so the rate is the
/// kernel's, not the transfer's.
pub fn gemm_gflops(m: usize, k: usize, n: usize, learners: usize, threads_per_learner: usize, seconds: f64, device: &burn::tensor::Device) -> f64 {
    use burn::tensor::{Tensor, TensorData};
    let on_cpu = crate::compute::is_cpu(device);
    let product = |a: &Tensor<2>, b: &Tensor<2>| {
        let c = a.clone().matmul(b.clone());
        if on_cpu {
            let _ = crate::values(c);
        } else {
            let _ = device.sync();
        }
    };
    let operands = |seed: u64| {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut v = |len: usize| -> Vec<f32> { (0..len).map(|_| rng.random_range(-1.0..1.0)).collect() };
        let a = Tensor::<2>::from_data(TensorData::new(v(m * k), [m, k]), device);
        let b = Tensor::<2>::from_data(TensorData::new(v(k * n), [k, n]), device);
        (a, b)
    };
    let products = std::sync::atomic::AtomicUsize::new(0);
    let pools: Vec<rayon::ThreadPool> = (0..learners.max(1)).map(|i| pool(&format!("gemm{i}"), threads_per_learner)).collect();
    let start = Instant::now();
    std::thread::scope(|scope| {
        for (i, pool) in pools.iter().enumerate() {
            let (a, b) = operands(i as u64);
            let (products, product) = (&products, &product);
            let _ = std::thread::Builder::new().name(format!("crisp-bench-gemm-{i}")).spawn_scoped(scope, move || {
                pool.install(|| {
                    product(&a, &b);
                    let t = Instant::now();
                    while t.elapsed().as_secs_f64() < seconds {
                        product(&a, &b);
                        products.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                    }
                });
            });
        }
    });
    let secs = start.elapsed().as_secs_f64();
    2.0 * (m * k * n) as f64 * products.into_inner() as f64 / secs / 1e9
}

/// `r` with its roofline: the GEMM rate of `r.learners` products at once on as many threads as
/// the update had, at the update's main shape, measured for `seconds`, and the fraction of it
/// the update reaches, on the update's device.
pub fn with_roofline(mut r: SacThroughput, seconds: f64) -> Result<SacThroughput, crate::compute::ComputeError> {
    let width = r.hidden.first().copied().unwrap_or(1);
    let device = r.device.plain_device()?;
    r.gemm_gflops = gemm_gflops(r.batch, width, width, r.learners, r.threads_per_learner, seconds, &device);
    r.roofline_fraction = if r.gemm_gflops > 0.0 { r.updates_per_s * r.flops_per_update / (r.gemm_gflops * 1e9) } else { 0.0 };
    Ok(r)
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
/// running at once on named threads, each inside its own pool of `threads_per_learner`
/// threads (on a GPU the pool runs only the host's side), after 3 warm-up updates each, on
/// `compute`'s device.
#[allow(clippy::too_many_arguments)]
pub fn sac_throughput(
    hidden: &[usize],
    activation: crate::nn::Activation,
    batch: usize,
    obs_dim: usize,
    action_dim: usize,
    updates: usize,
    learners: usize,
    threads_per_learner: usize,
    compute: crate::Compute,
) -> Result<SacThroughput, crate::compute::ComputeError> {
    let device = compute.train_device()?;
    let config = SacConfig { hidden: hidden.to_vec(), activation, ..SacConfig::default() };
    let mut sacs: Vec<(Sac, Batch)> = (0..learners)
        .map(|i| {
            let mut rng = ChaCha8Rng::seed_from_u64(i as u64);
            (Sac::on(&device, obs_dim, action_dim, config.clone(), i as u64), random_batch(batch, obs_dim, action_dim, &mut rng))
        })
        .collect();
    let pools: Vec<rayon::ThreadPool> = (0..learners).map(|i| pool(&format!("sac{i}"), threads_per_learner)).collect();
    for ((sac, b), pool) in sacs.iter_mut().zip(&pools) {
        pool.install(|| {
            for _ in 0..3 {
                let _ = sac.update(b, None);
            }
        });
    }
    let start = Instant::now();
    std::thread::scope(|scope| {
        let handles: Vec<_> = sacs
            .iter_mut()
            .zip(&pools)
            .enumerate()
            .filter_map(|(i, ((sac, b), pool))| {
                std::thread::Builder::new()
                    .name(format!("crisp-bench-{i}"))
                    .spawn_scoped(scope, move || {
                        pool.install(|| {
                            for _ in 0..updates {
                                let _ = sac.update(b, None);
                            }
                        });
                    })
                    .ok()
            })
            .collect();
        for h in handles {
            let _ = h.join();
        }
    });
    let secs = start.elapsed().as_secs_f64();
    let flops_per_update = sac_update_flops(obs_dim, action_dim, hidden, batch);
    Ok(SacThroughput {
        device: compute,
        hidden: hidden.to_vec(),
        activation,
        batch,
        learners,
        threads_per_learner: threads_per_learner.max(1),
        updates,
        updates_per_s: (updates * learners) as f64 / secs,
        flops_per_update,
        tracked_critic_flops_per_update: tracked_critic_sac_update_flops(obs_dim, action_dim, hidden, batch),
        gemm_gflops: 0.0,
        roofline_fraction: 0.0,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_updates_flops_are_four_actor_passes_and_twelve_critic_passes() {
        // 127 -> 256 -> 256 -> 8 and 131 -> 256 -> 256 -> 1 at 10 rows, counted by hand.
        let actor = 2.0 * 10.0 * (127.0 * 256.0 + 256.0 * 256.0 + 256.0 * 8.0);
        let critic = 2.0 * 10.0 * (131.0 * 256.0 + 256.0 * 256.0 + 256.0 * 1.0);
        assert_eq!(mlp_forward_flops(&[127, 256, 256, 8], 10), actor);
        assert_eq!(sac_update_flops(127, 4, &[256, 256], 10), 4.0 * actor + 12.0 * critic);
        assert_eq!(tracked_critic_sac_update_flops(127, 4, &[256, 256], 10), 4.0 * actor + 14.0 * critic);
    }

    #[test]
    fn a_gemm_rate_and_a_roofline_come_out_positive_and_finite() {
        let g = gemm_gflops(64, 64, 64, 1, 1, 0.02, &burn::tensor::Device::flex());
        assert!(g.is_finite() && g > 0.0, "{g}");
        let compute = crate::compute::test_compute();
        let r = with_roofline(sac_throughput(&[16], crate::nn::Activation::Relu, 8, 6, 2, 2, 1, 1, compute).expect("the test device opens"), 0.02).expect("the test device opens");
        assert_eq!(r.device, compute);
        assert_eq!(r.threads_per_learner, 1);
        assert!(r.gemm_gflops > 0.0 && r.roofline_fraction > 0.0 && r.roofline_fraction.is_finite(), "{r:?}");
        assert_eq!(r.flops_per_update, sac_update_flops(6, 2, &[16], 8));
    }
}
