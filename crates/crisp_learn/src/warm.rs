//! A warm-up of the learners' code: one gradient update of every learner on tiny networks.
//!
//! The browser compiles the WebAssembly module's functions lazily, the first time each is
//! called, and a gradient update is the first caller of most of burn's autodiff code. So on the
//! web the first update of a run also paid for compiling that code: the first epoch's longest
//! slice was one update of 53-79 ms where the next epochs' were 8-16 ms
//! (`docs/results/workbench.md`). [`warm_up`] makes those first calls while the page loads,
//! before any frame is drawn, on networks of 4 units and a batch of 4, whose arithmetic costs
//! next to nothing. Natively it is harmless and unused.

use crate::bc::{Bc, Reduction};
use crate::discriminator::{Discriminator, DiscriminatorConfig};
use crate::nn::Activation;
use crate::sac::{Batch, Sac, SacConfig};
use crate::{Device, NonFinite};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// One SAC update with each regularizer (the LSGAN term of Eq. 3-4 with its discriminator's own
/// step of Eq. 1-2, and the Q-filtered BC term of Eq. 5-6 in both reductions) and without one,
/// for each hidden activation, on `device`. The learners are thrown away; nothing outside them
/// changes, and no global RNG is touched.
///
/// # Errors
/// A loss that is not finite, which on these fixed inputs would mean a broken learner.
pub fn warm_up(device: &Device) -> Result<(), NonFinite> {
    const ROWS: usize = 4;
    const OBS: usize = 3;
    const ACT: usize = 2;
    let obs: Vec<f32> = (0..ROWS * OBS).map(|i| (i as f32 * 0.37).sin()).collect();
    let next_obs: Vec<f32> = obs.iter().map(|v| v * 0.9).collect();
    let actions: Vec<f32> = (0..ROWS * ACT).map(|i| (i as f32 * 0.61).cos() * 0.5).collect();
    let batch = Batch { len: ROWS, obs: obs.clone(), actions: actions.clone(), rewards: vec![-1.0; ROWS], next_obs, dones: vec![0.0; ROWS] };
    for activation in [Activation::Relu, Activation::Tanh] {
        let config = SacConfig { hidden: vec![4, 4], activation, ..SacConfig::default() };
        let mut sac = Sac::on(device, OBS, ACT, config, 0);
        sac.update(&batch, None)?;
        let mut disc = Discriminator::on(device, OBS, ACT, DiscriminatorConfig { hidden: vec![4], activation, lr: 1e-3 }, 0);
        let policy_actions = sac.act(&obs, ROWS, true, &mut ChaCha8Rng::seed_from_u64(0));
        disc.update(&obs, &actions, &policy_actions, ROWS)?;
        sac.update(&batch, Some(&disc.regularizer(&obs, ROWS, 0.005)))?;
        for reduction in [Reduction::Mean, Reduction::Sum] {
            let bc = Bc { obs: &obs, actions: &actions, rows: ROWS, obs_dim: OBS, action_dim: ACT, weight: 0.005, q_filter: true, reduction, device };
            sac.update(&batch, Some(&bc))?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_warm_up_updates_every_learner_without_a_non_finite_loss() {
        let device = crate::compute::test_compute().train_device().expect("the test device");
        assert_eq!(warm_up(&device), Ok(()));
    }
}
