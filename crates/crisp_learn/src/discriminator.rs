//! The LSGAN discriminator of CRISP's IRL regularizer (Eq. 1 and 2 of the paper).
//!
//! High level (Eq. 1): expert rows are PIP subgoal transitions `(s^e, g^e) -> s^e_g` from
//! `D_g`; policy rows are the high-level policy's subgoals on the same states. Low level
//! (Eq. 2): expert rows are demo state-action pairs with their PIP subgoal; policy rows are the
//! primitive's actions on those states. The discriminator minimizes
//!
//! `J_D = 1/2 E_expert[(D(s, g, a) - 1)^2] + 1/2 E_policy[D(s, g, pi(s, g))^2]`,
//!
//! and the policy's adversarial term (Eq. 3-4, the authors' code) is
//! `mean((D(s, g, pi(s, g)) - 1)^2)`, added to the actor loss with weight `psi`. `D` is an MLP
//! with a sigmoid head over the normalized observation-goal input and the action.
//!
//! The paper labels policy rows 0 (Eq. 1); paper-settings.md notes the authors' code uses -1. With a
//! sigmoid head only 0 is reachable, so 0 it is.

use burn::module::Module;
use burn::optim::{AdamConfig, GradientsParams, ModuleOptimizer};
use burn::tensor::activation::sigmoid;
use burn::tensor::{Device, Tensor};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::checkpoint::{Archive, CheckpointError};
use crate::nn::{Activation, Mlp};
use crate::sac::{Actor, ActorRegularizer, TwinCritic, squashed_gaussian};
use crate::{NonFinite, finite, matrix, values};

/// Discriminator hyperparameters.
#[derive(Clone, Debug, PartialEq, serde::Serialize, schemars::JsonSchema, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DiscriminatorConfig {
    /// Hidden widths (the authors: as the policy networks; CPU default 2 x 256).
    pub hidden: Vec<usize>,
    /// Hidden activation (relu on CPU, as the policies).
    pub activation: Activation,
    /// Adam learning rate (1e-3).
    pub lr: f64,
}

impl Default for DiscriminatorConfig {
    fn default() -> Self {
        Self { hidden: vec![256, 256], activation: Activation::Relu, lr: 1e-3 }
    }
}

/// `J_D` of Eq. 1/2: `1/2 mean((d_expert - 1)^2) + 1/2 mean(d_policy^2)`.
pub fn lsgan_discriminator_loss(d_expert: Tensor<2>, d_policy: Tensor<2>) -> Tensor<1> {
    ((d_expert - 1.0).square().mean() + d_policy.square().mean()) * 0.5
}

/// The policy's adversarial term: `mean((d_policy - 1)^2)`.
pub fn lsgan_generator_loss(d_policy: Tensor<2>) -> Tensor<1> {
    (d_policy - 1.0).square().mean()
}

/// What one discriminator update measured.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, schemars::JsonSchema, serde::Deserialize)]
pub struct DiscriminatorStats {
    /// `J_D`.
    pub loss: f32,
    /// Mean `D` on expert rows (toward 1).
    pub expert_mean: f32,
    /// Mean `D` on policy rows (toward 0).
    pub policy_mean: f32,
}

#[derive(Module, Debug)]
struct Net {
    mlp: Mlp,
}

/// One discriminator batch: expert rows and policy rows, each `[rows, obs_dim]` observations
/// (with goal) and `[rows, action_dim]` actions.
#[derive(Clone, Copy, Debug)]
pub struct ExpertAndPolicy<'a> {
    /// The expert rows' observations.
    pub expert_obs: &'a [f32],
    /// The expert's actions.
    pub expert_actions: &'a [f32],
    /// Expert rows.
    pub expert_rows: usize,
    /// The observations the policy acted on.
    pub policy_obs: &'a [f32],
    /// The policy's actions there.
    pub policy_actions: &'a [f32],
    /// Policy rows.
    pub policy_rows: usize,
}

/// The discriminator `D(s, g, a)` and its optimizer.
pub struct Discriminator {
    config: DiscriminatorConfig,
    obs_dim: usize,
    action_dim: usize,
    device: Device,
    net: Net,
    opt: ModuleOptimizer,
}

impl std::fmt::Debug for Discriminator {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Discriminator").field("config", &self.config).finish_non_exhaustive()
    }
}

impl Discriminator {
    /// A discriminator over `obs_dim` (observation and goal) plus `action_dim` inputs.
    /// On the CPU.
    pub fn new(obs_dim: usize, action_dim: usize, config: DiscriminatorConfig, seed: u64) -> Self {
        Self::on(&crate::train_device(), obs_dim, action_dim, config, seed)
    }

    /// [`Discriminator::new`] training on `device` (an autodiff device,
    /// [`crate::Compute::train_device`]).
    pub fn on(device: &Device, obs_dim: usize, action_dim: usize, config: DiscriminatorConfig, seed: u64) -> Self {
        let device = device.clone();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let net = Net { mlp: Mlp::new(obs_dim + action_dim, &config.hidden, 1, config.activation, &mut rng, &device) };
        Self { opt: AdamConfig::new().with_epsilon(1e-8).init(), config, obs_dim, action_dim, device, net }
    }

    /// `D` in `(0, 1)`, `[batch, 1]`.
    pub fn forward(&self, obs: Tensor<2>, actions: Tensor<2>) -> Tensor<2> {
        sigmoid(self.net.mlp.forward(Tensor::cat(vec![obs, actions], 1)))
    }

    /// `D` for plain rows.
    pub fn score(&self, obs: &[f32], actions: &[f32], rows: usize) -> Vec<f32> {
        let d = &self.device;
        values(self.forward(matrix(obs, rows, self.obs_dim, d), matrix(actions, rows, self.action_dim, d)).detach())
    }

    /// One step on `J_D`: expert `(obs, actions)` against the policy's `policy_actions` on the
    /// same observations.
    pub fn update(&mut self, obs: &[f32], expert_actions: &[f32], policy_actions: &[f32], rows: usize) -> Result<DiscriminatorStats, NonFinite> {
        self.update_on(&ExpertAndPolicy { expert_obs: obs, expert_actions, expert_rows: rows, policy_obs: obs, policy_actions, policy_rows: rows })
    }

    /// One step on `J_D` with the expert and the policy rows on states of their own (the
    /// authors' code: the policy acts on the agent's replay states); each side's mean is over
    /// its own rows.
    pub fn update_on(&mut self, rows: &ExpertAndPolicy<'_>) -> Result<DiscriminatorStats, NonFinite> {
        let d = &self.device;
        let d_expert = self.forward(matrix(rows.expert_obs, rows.expert_rows, self.obs_dim, d), matrix(rows.expert_actions, rows.expert_rows, self.action_dim, d));
        let d_policy = self.forward(matrix(rows.policy_obs, rows.policy_rows, self.obs_dim, d), matrix(rows.policy_actions, rows.policy_rows, self.action_dim, d));
        let expert_mean = values(d_expert.clone().mean().detach())[0];
        let policy_mean = values(d_policy.clone().mean().detach())[0];
        let loss = lsgan_discriminator_loss(d_expert, d_policy);
        let value = finite("discriminator loss", values(loss.clone().detach())[0])?;
        let grads = GradientsParams::from_grads(loss.backward(), &self.net);
        self.net = self.opt.step(self.config.lr, self.net.clone(), grads);
        Ok(DiscriminatorStats { loss: value, expert_mean, policy_mean })
    }

    /// Stores the network and its optimizer under `prefix`.
    pub fn save(&self, prefix: &str, archive: &mut Archive) -> Result<(), CheckpointError> {
        self.net.mlp.save(prefix, archive);
        let bytes = self.opt.into_bytes().map_err(|e| archive.state_error(format!("{prefix} optimizer: {e}")))?;
        archive.blobs.insert(prefix.to_owned(), bytes.to_vec());
        Ok(())
    }

    /// Restores what [`Discriminator::save`] stored.
    pub fn load(&mut self, prefix: &str, archive: &Archive) -> Result<(), CheckpointError> {
        self.net.mlp.load(prefix, archive, true)?;
        let blob = archive.blob(prefix)?;
        self.opt = self.opt.clone().from_bytes(burn::tensor::Bytes::from_bytes_vec(blob.to_vec())).map_err(|e| archive.state_error(format!("{prefix} optimizer record: {e}")))?;
        Ok(())
    }

    /// The adversarial actor term on these (expert) observations, weighted by `weight`.
    pub fn regularizer<'a>(&'a self, obs: &'a [f32], rows: usize, weight: f32) -> Adversarial<'a> {
        Adversarial { disc: self, obs, rows, weight }
    }
}

/// The adversarial regularizer of the actor (Eq. 3-4): `mean((D(s, g, pi(s, g)) - 1)^2)`.
#[derive(Debug)]
pub struct Adversarial<'a> {
    disc: &'a Discriminator,
    obs: &'a [f32],
    rows: usize,
    weight: f32,
}

impl ActorRegularizer for Adversarial<'_> {
    fn weight(&self) -> f32 {
        self.weight
    }

    fn loss(&self, actor: &Actor, _critic: &TwinCritic, noise: &mut dyn FnMut(usize) -> Tensor<2>) -> Tensor<1> {
        let obs = matrix(self.obs, self.rows, self.disc.obs_dim, &self.disc.device);
        let (mu, log_std) = actor.forward(obs.clone());
        let (a, _) = squashed_gaussian(mu, log_std, noise(self.rows));
        lsgan_generator_loss(self.disc.forward(obs, a))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn t(v: &[f32]) -> Tensor<2> {
        matrix(v, v.len(), 1, &Device::flex())
    }

    #[test]
    fn lsgan_terms_match_hand_computation() {
        // 1/2 * mean((0.9-1)^2, (0.5-1)^2) + 1/2 * mean(0.2^2, 0.6^2)
        let l = values(lsgan_discriminator_loss(t(&[0.9, 0.5]), t(&[0.2, 0.6])))[0];
        let want = 0.5 * (0.01 + 0.25) / 2.0 + 0.5 * (0.04 + 0.36) / 2.0;
        assert!((l - want).abs() < 1e-6, "{l} vs {want}");
        let g = values(lsgan_generator_loss(t(&[0.2, 0.6])))[0];
        assert!((g - f32::midpoint(0.64, 0.16)).abs() < 1e-6, "{g}");
    }

    #[test]
    fn the_discriminator_learns_to_tell_expert_from_policy() {
        let mut d = Discriminator::new(2, 1, DiscriminatorConfig { hidden: vec![16], ..Default::default() }, 0);
        let obs: Vec<f32> = (0..32).map(|i| (i as f32 * 0.3).sin()).collect();
        let expert = vec![0.8; 16];
        let policy = vec![-0.8; 16];
        let first = d.update(&obs, &expert, &policy, 16).expect("finite");
        let mut last = first.clone();
        for _ in 0..400 {
            last = d.update(&obs, &expert, &policy, 16).expect("finite");
        }
        assert!(last.loss < first.loss * 0.5, "{first:?} -> {last:?}");
        assert!(last.expert_mean > 0.75 && last.policy_mean < 0.25, "{last:?}");
    }
}
