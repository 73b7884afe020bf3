//! Soft actor-critic (Haarnoja et al. 2018), as both levels of CRISP use it.
//!
//! - Actor: a tanh-squashed Gaussian `a = tanh(mu + sigma * eps)`, `eps ~ N(0, I)`, with
//!   `log pi(a|s) = sum_i [log N(eps_i) - log sigma_i - log(1 - a_i^2 + 1e-6)]`.
//! - Critic: twin Q networks and their targets; the target is
//!   `y = r + gamma * (1 - done) * (min_j Q'_j(s', a') - alpha * log pi(a'|s'))`, `a' ~ pi(s')`,
//!   clipped to `[-1/(1-gamma), 0]` for the sparse `{-1, 0}` rewards (as HER does).
//! - Actor loss (paper-settings.md): `w_rl * (mean(alpha * log pi - min_j Q_j) + l2 * mean(a^2)) +
//!   w_reg * regularizer`, where the regularizer is the adversarial term of Eq. 3-4
//!   ([`crate::discriminator`]) or BC with the Q-filter ([`crate::bc`]).
//! - Targets: `target = (1 - tau) * target + tau * online` after each update (tau = 0.2).
//!
//! Observations arrive normalized and concatenated with their goal; actions live in `[-1, 1]`.

use burn::module::Module;
use burn::optim::{AdamConfig, GradientsParams, ModuleOptimizer};
use burn::tensor::{Device, Tensor};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::checkpoint::{Archive, CheckpointError};
use crate::nn::{Activation, Mlp};
use crate::{NonFinite, finite, matrix, values};

/// SAC hyperparameters. Defaults are the authors' (paper-settings.md) except the network size,
/// see [`SacConfig::paper`].
#[derive(Clone, Debug, PartialEq, serde::Serialize, schemars::JsonSchema, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SacConfig {
    /// Hidden layer widths (paper: 3 x 512; default CPU preset: 3 x 256).
    pub hidden: Vec<usize>,
    /// Hidden activation (paper: tanh; CPU preset: relu, kept from when burn-flex's scalar
    /// `tanhf` took 41 % of a tanh update; with the vectorized [`crate::nn::tanh`] a
    /// tanh update takes 1.00-1.17 times a relu update's time, `docs/results/sac_vs_pytorch.md`).
    pub activation: Activation,
    /// Actor learning rate (1e-3).
    pub actor_lr: f64,
    /// Critic learning rate (1e-3).
    pub critic_lr: f64,
    /// Adam betas (0.9, 0.999).
    pub betas: (f32, f32),
    /// Discount `gamma` (0.99).
    pub gamma: f32,
    /// Fixed entropy weight `alpha` (0.05).
    pub alpha: f32,
    /// Tune `alpha` automatically toward `target_entropy` (off, as the authors).
    pub auto_alpha: bool,
    /// Target entropy for automatic tuning (`-action_dim` when `None`).
    pub target_entropy: Option<f32>,
    /// Soft target update weight `tau`: `target = (1 - tau) * target + tau * online` (0.2).
    pub tau: f32,
    /// Weight of the RL term in the actor loss (0.001 with a regularizer, else 1).
    pub rl_weight: f32,
    /// Action L2 penalty (1.0).
    pub action_l2: f32,
    /// Clip critic targets to `[-1/(1-gamma), 0]` (sparse rewards; on).
    pub clip_target: bool,
}

impl Default for SacConfig {
    fn default() -> Self {
        Self {
            hidden: vec![256, 256, 256],
            activation: Activation::Relu,
            actor_lr: 1e-3,
            critic_lr: 1e-3,
            betas: (0.9, 0.999),
            gamma: 0.99,
            alpha: 0.05,
            auto_alpha: false,
            target_entropy: None,
            tau: 0.2,
            rl_weight: 1.0,
            action_l2: 1.0,
            clip_target: true,
        }
    }
}

impl SacConfig {
    /// The paper's table: 3 x 512 hidden units, tanh.
    pub fn paper() -> Self {
        Self { hidden: vec![512, 512, 512], activation: Activation::Tanh, ..Self::default() }
    }
}

/// A transition batch: observations already normalized and joined with their goal.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Batch {
    /// Rows.
    pub len: usize,
    /// `[len, obs_dim]`.
    pub obs: Vec<f32>,
    /// `[len, action_dim]`, in `[-1, 1]`.
    pub actions: Vec<f32>,
    /// `[len]`.
    pub rewards: Vec<f32>,
    /// `[len, obs_dim]`.
    pub next_obs: Vec<f32>,
    /// `[len]`, 1 where the episode ended for good (no bootstrap).
    pub dones: Vec<f32>,
}

/// The squashed Gaussian: `(a, log pi(a))` from the actor's `mu`, `log sigma` and noise `eps`.
pub fn squashed_gaussian(mean: Tensor<2>, log_std: Tensor<2>, eps: Tensor<2>) -> (Tensor<2>, Tensor<2>) {
    let u = mean + log_std.clone().exp() * eps.clone();
    let a = u.tanh();
    let half_log_2pi = 0.5 * (2.0 * std::f32::consts::PI).ln();
    let log_normal = eps.square() * -0.5 - log_std - half_log_2pi;
    let log_jacobian = (a.clone().square().neg() + 1.0 + 1e-6).log();
    let logp = (log_normal - log_jacobian).sum_dim(1);
    (a, logp)
}

/// The critic target `y = r + gamma (1 - done) (min(q1', q2') - alpha log pi')`, optionally
/// clipped to `[-1/(1-gamma), 0]`. All inputs `[batch, 1]`.
#[allow(clippy::too_many_arguments)] // the equation's own terms, named as in it
pub fn critic_target(reward: Tensor<2>, done: Tensor<2>, q1_next: Tensor<2>, q2_next: Tensor<2>, logp_next: Tensor<2>, gamma: f32, alpha: f32, clip: bool) -> Tensor<2> {
    let soft_v = q1_next.min_pair(q2_next) - logp_next * alpha;
    let y = reward + (done.neg() + 1.0) * soft_v * gamma;
    if clip { y.clamp(-1.0 / (1.0 - gamma), 0.0) } else { y }
}

/// Twin-critic loss: `mean((q1 - y)^2) + mean((q2 - y)^2)`.
pub fn critic_loss(q1: Tensor<2>, q2: Tensor<2>, target: Tensor<2>) -> Tensor<1> {
    (q1 - target.clone()).square().mean() + (q2 - target).square().mean()
}

/// The RL part of the actor loss: `mean(alpha log pi - min(q1, q2)) + l2 mean(a^2)`.
pub fn actor_rl_loss(q1_pi: Tensor<2>, q2_pi: Tensor<2>, logp: Tensor<2>, actions: Tensor<2>, alpha: f32, l2: f32) -> Tensor<1> {
    (logp * alpha - q1_pi.min_pair(q2_pi)).mean() + actions.square().mean() * l2
}

/// `[obs, action] -> Q`, twice, in one module (burn's `Gradients` is not `Clone`).
#[derive(Module, Debug)]
pub struct TwinCritic {
    q1: Mlp,
    q2: Mlp,
}

impl TwinCritic {
    fn new(obs_dim: usize, action_dim: usize, c: &SacConfig, rng: &mut ChaCha8Rng, device: &Device) -> Self {
        Self { q1: Mlp::new(obs_dim + action_dim, &c.hidden, 1, c.activation, rng, device), q2: Mlp::new(obs_dim + action_dim, &c.hidden, 1, c.activation, rng, device) }
    }

    /// Both Q values, `[batch, 1]` each.
    pub fn forward(&self, obs: Tensor<2>, actions: Tensor<2>) -> (Tensor<2>, Tensor<2>) {
        let x = Tensor::cat(vec![obs, actions], 1);
        (self.q1.forward(x.clone()), self.q2.forward(x))
    }

    fn copy_of(online: &Self) -> Self {
        Self { q1: Mlp::copy_of(&online.q1), q2: Mlp::copy_of(&online.q2) }
    }

    fn soft_update(self, online: &Self, tau: f32) -> Self {
        Self { q1: self.q1.soft_update(&online.q1, tau), q2: self.q2.soft_update(&online.q2, tau) }
    }
}

/// The tanh-squashed Gaussian policy.
#[derive(Module, Debug)]
pub struct Actor {
    body: Mlp,
}

impl Actor {
    fn new(obs_dim: usize, action_dim: usize, c: &SacConfig, rng: &mut ChaCha8Rng, device: &Device) -> Self {
        // One network outputs [mu, log sigma].
        Self { body: Mlp::new(obs_dim, &c.hidden, 2 * action_dim, c.activation, rng, device) }
    }

    /// `(mu, log sigma)`, `log sigma` clamped to `[-20, 2]`.
    pub fn forward(&self, obs: Tensor<2>) -> (Tensor<2>, Tensor<2>) {
        let out = self.body.forward(obs);
        let [n, d] = out.dims();
        let mean = out.clone().slice([0..n, 0..d / 2]);
        let log_std = out.slice([0..n, d / 2..d]).clamp(-20.0, 2.0);
        (mean, log_std)
    }
}

/// The acting copy of an actor that trains on `device`: off the autodiff graph and on the CPU,
/// where a policy acts one row at a time ([`crate::compute`]). On the CPU there is no move.
fn acting_copy(actor: &Actor, device: &Device) -> Actor {
    let plain = actor.valid();
    if crate::compute::is_cpu(device) { plain } else { plain.to_device(&Device::flex()) }
}

/// What one update measured.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, schemars::JsonSchema, serde::Deserialize)]
pub struct SacLosses {
    /// Twin-critic loss.
    pub critic: f32,
    /// Total actor loss.
    pub actor: f32,
    /// Regularizer term alone (0 without one).
    pub regularizer: f32,
    /// Mean `-log pi` of the sampled actions (an entropy estimate).
    pub entropy: f32,
    /// Mean Q of the batch's actions.
    pub q_mean: f32,
    /// Current `alpha`.
    pub alpha: f32,
}

/// The scalar state of a [`Sac`] learner in a checkpoint.
#[derive(serde::Serialize, serde::Deserialize)]
struct SacScalars {
    log_alpha: f32,
    alpha_adam: (f32, f32, u32),
    rng: ChaCha8Rng,
}

/// An extra actor loss term computed from the actor's own actions on some states.
pub trait ActorRegularizer {
    /// Weight `w_reg` of the term in the actor loss.
    fn weight(&self) -> f32;
    /// The term, given the actor (so it can evaluate its actions on its own states) and the
    /// critic (for the Q-filter). Returns a scalar tensor on the training device.
    fn loss(&self, actor: &Actor, critic: &TwinCritic, noise: &mut dyn FnMut(usize) -> Tensor<2>) -> Tensor<1>;
}

/// A frozen SAC policy: the actor alone, on the plain CPU device. Cheap to clone (tensors are
/// shared), `Send + Sync`, and storable in an [`Archive`] without the critics or optimizers.
#[derive(Clone, Debug)]
pub struct Policy {
    config: SacConfig,
    obs_dim: usize,
    action_dim: usize,
    actor: Actor,
}

impl Policy {
    /// Input width (normalized observation and goal).
    pub fn obs_dim(&self) -> usize {
        self.obs_dim
    }

    /// Action width.
    pub fn action_dim(&self) -> usize {
        self.action_dim
    }

    /// The learner configuration the actor was built with.
    pub fn config(&self) -> &SacConfig {
        &self.config
    }

    /// Deterministic actions `tanh(mu)` for a batch of rows.
    pub fn act_deterministic(&self, obs: &[f32], rows: usize) -> Vec<f32> {
        let (mean, _) = self.actor.forward(matrix(obs, rows, self.obs_dim, &Device::flex()));
        values(mean.tanh())
    }

    /// Stores the actor's weights under `<prefix>.actor` and its shape under `<prefix>.policy`.
    pub fn save(&self, prefix: &str, archive: &mut Archive) {
        self.actor.body.save(&format!("{prefix}.actor"), archive);
        archive.put_state(&format!("{prefix}.policy"), &(self.config.clone(), self.obs_dim, self.action_dim));
    }

    /// Reads what [`Policy::save`] stored.
    pub fn load(prefix: &str, archive: &Archive) -> Result<Self, CheckpointError> {
        let (config, obs_dim, action_dim): (SacConfig, usize, usize) = archive.state(&format!("{prefix}.policy"))?;
        Self::from_learner(prefix, config, obs_dim, action_dim, archive)
    }

    /// The actor of a [`Sac`] that [`Sac::save`] stored under `prefix`, built as `config`
    /// for `obs_dim` inputs and `action_dim` outputs: a checkpoint's policy without its critics,
    /// optimizers or replays.
    pub fn from_learner(prefix: &str, config: SacConfig, obs_dim: usize, action_dim: usize, archive: &Archive) -> Result<Self, CheckpointError> {
        if config.hidden.is_empty() || obs_dim == 0 || action_dim == 0 {
            return Err(archive.state_error(format!("{prefix}.policy: empty network shape")));
        }
        let outputs = action_dim.checked_mul(2).ok_or_else(|| archive.state_error(format!("{prefix}.policy: {action_dim} actions")))?;
        Mlp::check_stored(&format!("{prefix}.actor"), archive, obs_dim, &config.hidden, outputs)?;
        let device = Device::flex();
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let mut actor = Actor::new(obs_dim, action_dim, &config, &mut rng, &device);
        actor.body.load(&format!("{prefix}.actor"), archive, false)?;
        Ok(Self { config, obs_dim, action_dim, actor })
    }
}

/// One SAC learner: actor, twin critics, targets and their optimizers.
pub struct Sac {
    config: SacConfig,
    obs_dim: usize,
    action_dim: usize,
    device: Device,
    actor: Actor,
    /// The actor on the plain (non-autodiff) device, refreshed after every update: acting
    /// through the tracked actor would record autodiff graph nodes that no backward pass ever
    /// consumes, and the next backward pass then pays for all of them (an evaluation's ~45k
    /// forward passes made the following update take minutes).
    policy: Actor,
    critic: TwinCritic,
    target: TwinCritic,
    actor_opt: ModuleOptimizer,
    critic_opt: ModuleOptimizer,
    log_alpha: f32,
    alpha_adam: (f32, f32, u32),
    rng: ChaCha8Rng,
}

impl std::fmt::Debug for Sac {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Sac").field("config", &self.config).field("obs_dim", &self.obs_dim).field("action_dim", &self.action_dim).finish_non_exhaustive()
    }
}

impl Sac {
    /// A learner for `obs_dim` inputs (observation and goal) and `action_dim` outputs, on the
    /// CPU.
    pub fn new(obs_dim: usize, action_dim: usize, config: SacConfig, seed: u64) -> Self {
        Self::on(&crate::train_device(), obs_dim, action_dim, config, seed)
    }

    /// [`Sac::new`] training on `device` (an autodiff device, [`crate::Compute::train_device`]).
    /// The same seed draws the same initial weights on every device; the acting copy of the
    /// actor stays on the CPU.
    pub fn on(device: &Device, obs_dim: usize, action_dim: usize, config: SacConfig, seed: u64) -> Self {
        let device = device.clone();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let actor = Actor::new(obs_dim, action_dim, &config, &mut rng, &device);
        let critic = TwinCritic::new(obs_dim, action_dim, &config, &mut rng, &device);
        let target = TwinCritic::copy_of(&critic);
        let policy = acting_copy(&actor, &device);
        let adam = |_lr: f64| AdamConfig::new().with_beta_1(config.betas.0).with_beta_2(config.betas.1).with_epsilon(1e-8).init();
        Self {
            actor_opt: adam(config.actor_lr),
            critic_opt: adam(config.critic_lr),
            log_alpha: config.alpha.ln(),
            alpha_adam: (0.0, 0.0, 0),
            config,
            obs_dim,
            action_dim,
            device,
            actor,
            policy,
            critic,
            target,
            rng,
        }
    }

    /// The configuration.
    pub fn config(&self) -> &SacConfig {
        &self.config
    }

    /// The training device.
    pub fn device(&self) -> &Device {
        &self.device
    }

    /// The actor.
    pub fn actor(&self) -> &Actor {
        &self.actor
    }

    /// The online critic.
    pub fn critic(&self) -> &TwinCritic {
        &self.critic
    }

    /// Current entropy weight.
    pub fn alpha(&self) -> f32 {
        self.log_alpha.exp()
    }

    /// Standard normal noise `[rows, action_dim]` from the learner's own stream.
    pub fn noise(&mut self, rows: usize) -> Tensor<2> {
        let v: Vec<f32> = (0..rows * self.action_dim).map(|_| StandardNormal.sample(&mut self.rng)).collect();
        matrix(&v, rows, self.action_dim, &self.device)
    }

    /// Actions for a batch of observations: `tanh(mu)` when deterministic, else sampled with
    /// noise from `rng`. Values in `[-1, 1]`, row-major.
    pub fn act(&self, obs: &[f32], rows: usize, deterministic: bool, rng: &mut ChaCha8Rng) -> Vec<f32> {
        if deterministic {
            return self.act_deterministic(obs, rows);
        }
        let plain = Device::flex();
        let (mean, log_std) = self.policy.forward(matrix(obs, rows, self.obs_dim, &plain));
        let eps: Vec<f32> = (0..rows * self.action_dim).map(|_| StandardNormal.sample(rng)).collect();
        values(squashed_gaussian(mean, log_std, matrix(&eps, rows, self.action_dim, &plain)).0)
    }

    /// Deterministic actions `tanh(mu)` for a batch of observations.
    pub fn act_deterministic(&self, obs: &[f32], rows: usize) -> Vec<f32> {
        let (mean, _) = self.policy.forward(matrix(obs, rows, self.obs_dim, &Device::flex()));
        values(mean.tanh())
    }

    /// A frozen copy of the current policy (plain device, no autodiff): what PIP, the
    /// workbench and exports act with while training goes on.
    pub fn policy_snapshot(&self) -> Policy {
        Policy { config: self.config.clone(), obs_dim: self.obs_dim, action_dim: self.action_dim, actor: self.policy.clone() }
    }

    /// One gradient step of the critics, then of the actor (with an optional regularizer),
    /// then the soft target update.
    pub fn update(&mut self, batch: &Batch, regularizer: Option<&dyn ActorRegularizer>) -> Result<SacLosses, NonFinite> {
        let n = batch.len;
        let d = &self.device;
        let obs = matrix(&batch.obs, n, self.obs_dim, d);
        let next_obs = matrix(&batch.next_obs, n, self.obs_dim, d);
        let actions = matrix(&batch.actions, n, self.action_dim, d);
        let rewards = matrix(&batch.rewards, n, 1, d);
        let dones = matrix(&batch.dones, n, 1, d);
        let alpha = self.alpha();

        // target
        let eps_next = self.noise(n);
        let (mu_next, log_std_next) = self.actor.forward(next_obs.clone());
        let (a_next, logp_next) = squashed_gaussian(mu_next, log_std_next, eps_next);
        let (q1_next, q2_next) = self.target.forward(next_obs, a_next.detach());
        let y = critic_target(rewards, dones, q1_next, q2_next, logp_next, self.config.gamma, alpha, self.config.clip_target).detach();

        // prediction and loss
        let (q1, q2) = self.critic.forward(obs.clone(), actions);
        let q_mean = values(q1.clone().mean().detach())[0];
        let loss_q = critic_loss(q1, q2, y);
        let critic_value = finite("critic loss", values(loss_q.clone().detach())[0])?;
        let grads = GradientsParams::from_grads(loss_q.backward(), &self.critic);
        self.critic = self.critic_opt.step(self.config.critic_lr, self.critic.clone(), grads);

        // actor, through the just-updated critics with their weights out of the graph: the
        // actor's gradient needs the critics' input gradients, not their weight gradients,
        // which a tracked critic would compute in the backward pass and the actor's step would
        // throw away (2 of the update's 14 critic passes of FLOPs, `bench::sac_update_flops`).
        let critic = self.critic.clone().no_grad();
        let eps = self.noise(n);
        let (mu, log_std) = self.actor.forward(obs.clone());
        let (a_pi, logp) = squashed_gaussian(mu, log_std, eps);
        let (q1_pi, q2_pi) = critic.forward(obs, a_pi.clone());
        let entropy = -values(logp.clone().mean().detach())[0];
        let rl = actor_rl_loss(q1_pi, q2_pi, logp.clone(), a_pi, alpha, self.config.action_l2) * self.config.rl_weight;
        let (loss_pi, reg_value) = match regularizer {
            Some(r) => {
                let device = self.device.clone();
                let action_dim = self.action_dim;
                let rng = &mut self.rng;
                let mut noise = |rows: usize| {
                    let v: Vec<f32> = (0..rows * action_dim).map(|_| StandardNormal.sample(rng)).collect();
                    matrix(&v, rows, action_dim, &device)
                };
                let term = r.loss(&self.actor, &critic, &mut noise);
                let value = values(term.clone().detach())[0];
                (rl + term * r.weight(), value)
            }
            None => (rl, 0.0),
        };
        let actor_value = finite("actor loss", values(loss_pi.clone().detach())[0])?;
        let grads = GradientsParams::from_grads(loss_pi.backward(), &self.actor);
        self.actor = self.actor_opt.step(self.config.actor_lr, self.actor.clone(), grads);

        self.policy = acting_copy(&self.actor, &self.device);
        if self.config.auto_alpha {
            self.tune_alpha(entropy);
        }
        self.target = self.target.clone().soft_update(&self.critic, self.config.tau);

        Ok(SacLosses { critic: critic_value, actor: actor_value, regularizer: reg_value, entropy, q_mean, alpha })
    }

    /// Stores networks, optimizer states, `alpha` and the noise stream under `prefix`.
    pub fn save(&self, prefix: &str, archive: &mut Archive) -> Result<(), CheckpointError> {
        self.actor.body.save(&format!("{prefix}.actor"), archive);
        self.critic.q1.save(&format!("{prefix}.critic.q1"), archive);
        self.critic.q2.save(&format!("{prefix}.critic.q2"), archive);
        self.target.q1.save(&format!("{prefix}.target.q1"), archive);
        self.target.q2.save(&format!("{prefix}.target.q2"), archive);
        for (name, opt) in [("actor", &self.actor_opt), ("critic", &self.critic_opt)] {
            let bytes = opt.into_bytes().map_err(|e| archive.state_error(format!("{prefix}.{name} optimizer: {e}")))?;
            archive.blobs.insert(format!("{prefix}.{name}"), bytes.to_vec());
        }
        archive.put_state(&format!("{prefix}.scalars"), &SacScalars { log_alpha: self.log_alpha, alpha_adam: self.alpha_adam, rng: self.rng.clone() });
        Ok(())
    }

    /// Restores what [`Sac::save`] stored into a learner built with the same configuration.
    pub fn load(&mut self, prefix: &str, archive: &Archive) -> Result<(), CheckpointError> {
        self.actor.body.load(&format!("{prefix}.actor"), archive, true)?;
        self.policy = acting_copy(&self.actor, &self.device);
        self.critic.q1.load(&format!("{prefix}.critic.q1"), archive, true)?;
        self.critic.q2.load(&format!("{prefix}.critic.q2"), archive, true)?;
        self.target.q1.load(&format!("{prefix}.target.q1"), archive, false)?;
        self.target.q2.load(&format!("{prefix}.target.q2"), archive, false)?;
        for (name, opt) in [("actor", &mut self.actor_opt), ("critic", &mut self.critic_opt)] {
            let blob = archive.blob(&format!("{prefix}.{name}"))?;
            *opt = opt.clone().from_bytes(burn::tensor::Bytes::from_bytes_vec(blob.to_vec())).map_err(|e| archive.state_error(format!("{prefix}.{name} optimizer record: {e}")))?;
        }
        let s: SacScalars = archive.state(&format!("{prefix}.scalars"))?;
        self.log_alpha = s.log_alpha;
        self.alpha_adam = s.alpha_adam;
        self.rng = s.rng;
        Ok(())
    }

    /// One Adam step on `log alpha` for `J(alpha) = -alpha (log pi + H_target)`.
    fn tune_alpha(&mut self, entropy: f32) {
        let target = self.config.target_entropy.unwrap_or(-(self.action_dim as f32));
        // dJ/dlog_alpha = -alpha * (log pi + H_target) = alpha * (entropy - H_target)
        let g = self.alpha() * (entropy - target);
        let (b1, b2) = self.config.betas;
        let (m, v, t) = &mut self.alpha_adam;
        *t += 1;
        *m = b1 * *m + (1.0 - b1) * g;
        *v = b2 * *v + (1.0 - b2) * g * g;
        let m_hat = *m / (1.0 - b1.powi(*t as i32));
        let v_hat = *v / (1.0 - b2.powi(*t as i32));
        self.log_alpha -= self.config.actor_lr as f32 * m_hat / (v_hat.sqrt() + 1e-8);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// On the test device ([`crate::Compute::for_tests`]), without autodiff.
    fn t(v: &[f32], rows: usize, cols: usize) -> Tensor<2> {
        matrix(v, rows, cols, &crate::compute::test_compute().plain_device().expect("the test device opens"))
    }

    fn close(a: &[f32], b: &[f32]) {
        assert_eq!(a.len(), b.len());
        for (x, y) in a.iter().zip(b) {
            assert!((x - y).abs() <= 1e-5 * y.abs().max(1.0), "{a:?} vs {b:?}");
        }
    }

    #[test]
    fn critic_target_matches_hand_computation() {
        // y = r + 0.99 * (1 - done) * (min(q1, q2) - 0.05 * logp)
        let y = critic_target(t(&[-1.0, 0.0], 2, 1), t(&[0.0, 1.0], 2, 1), t(&[-3.0, -2.0], 2, 1), t(&[-4.0, -1.0], 2, 1), t(&[2.0, 2.0], 2, 1), 0.99, 0.05, false);
        close(&values(y), &[-1.0 + 0.99 * (-4.0 - 0.1), 0.0]);
        // Clipped to [-100, 0].
        let y = critic_target(t(&[0.0], 1, 1), t(&[0.0], 1, 1), t(&[5.0], 1, 1), t(&[6.0], 1, 1), t(&[0.0], 1, 1), 0.99, 0.05, true);
        close(&values(y), &[0.0]);
        let y = critic_target(t(&[-1.0], 1, 1), t(&[0.0], 1, 1), t(&[-500.0], 1, 1), t(&[-400.0], 1, 1), t(&[0.0], 1, 1), 0.99, 0.05, true);
        close(&values(y), &[-100.0]);
    }

    #[test]
    fn critic_loss_matches_hand_computation() {
        // ((1-0)^2 + (2-1)^2)/2 + ((0-0)^2 + (3-1)^2)/2 = 1 + 2
        let l = critic_loss(t(&[1.0, 2.0], 2, 1), t(&[0.0, 3.0], 2, 1), t(&[0.0, 1.0], 2, 1));
        close(&values(l), &[3.0]);
    }

    #[test]
    fn actor_loss_matches_hand_computation() {
        // mean(0.05 * logp - min q) + 1.0 * mean(a^2)
        let l = actor_rl_loss(t(&[-1.0, -2.0], 2, 1), t(&[-1.5, -1.0], 2, 1), t(&[1.0, -1.0], 2, 1), t(&[0.5, -0.5, 0.0, 1.0], 2, 2), 0.05, 1.0);
        let want = ((0.05 + 1.5) + (-0.05 + 2.0)) / 2.0 + (0.25 + 0.25 + 0.0 + 1.0) / 4.0;
        close(&values(l), &[want]);
    }

    #[test]
    fn squashed_gaussian_log_prob_matches_hand_computation() {
        let (a, logp) = squashed_gaussian(t(&[0.3, -0.2], 1, 2), t(&[-1.0, 0.5], 1, 2), t(&[0.5, -1.5], 1, 2));
        let u = [0.3 + (-1.0f32).exp() * 0.5, -0.2 + 0.5f32.exp() * -1.5];
        let want_a = [u[0].tanh(), u[1].tanh()];
        close(&values(a), &want_a);
        let lognorm = |e: f32, ls: f32| -0.5 * e * e - ls - 0.5 * (2.0 * std::f32::consts::PI).ln();
        let want = lognorm(0.5, -1.0) - (1.0 - want_a[0] * want_a[0] + 1e-6).ln() + lognorm(-1.5, 0.5) - (1.0 - want_a[1] * want_a[1] + 1e-6).ln();
        close(&values(logp), &[want]);
    }

    #[test]
    fn updates_are_deterministic_and_finite() {
        let batch = Batch {
            len: 4,
            obs: (0..4 * 5).map(|i| (i as f32 * 0.37).sin()).collect(),
            actions: (0..4 * 2).map(|i| (i as f32 * 0.11).cos() * 0.5).collect(),
            rewards: vec![-1.0, 0.0, -1.0, -1.0],
            next_obs: (0..4 * 5).map(|i| (i as f32 * 0.41).cos()).collect(),
            dones: vec![0.0; 4],
        };
        let device = crate::compute::test_compute().train_device().expect("the test device opens");
        let run = || {
            let mut sac = Sac::on(&device, 5, 2, SacConfig { hidden: vec![16, 16], ..SacConfig::default() }, 3);
            (0..5).map(|_| sac.update(&batch, None).expect("finite")).collect::<Vec<_>>()
        };
        let a = run();
        assert_eq!(a, run());
        assert!(a[4].critic < a[0].critic, "the critic learns the batch: {a:?}");
    }

    /// The same learner on the test device ([`crate::Compute::for_tests`]: a GPU where the build
    /// has its backend and the machine a device, else the CPU) and on the CPU: the same losses
    /// and actions to float rounding, with the acting copy on the CPU either way.
    #[test]
    fn updates_on_the_test_device_track_the_cpus() {
        let compute = crate::compute::test_compute();
        let device = compute.train_device().expect("the test device opens");
        eprintln!("SAC tests on {compute}");
        let batch = Batch {
            len: 8,
            obs: (0..8 * 5).map(|i| (i as f32 * 0.37).sin()).collect(),
            actions: (0..8 * 2).map(|i| (i as f32 * 0.11).cos() * 0.5).collect(),
            rewards: (0..8).map(|i| if i % 3 == 0 { 0.0 } else { -1.0 }).collect(),
            next_obs: (0..8 * 5).map(|i| (i as f32 * 0.41).cos()).collect(),
            dones: vec![0.0; 8],
        };
        let near = |a: f32, b: f32| (a - b).abs() <= 1e-3 * b.abs().max(1.0);
        for activation in [Activation::Relu, Activation::Tanh] {
            let config = SacConfig { hidden: vec![16, 16], activation, ..SacConfig::default() };
            let mut cpu = Sac::new(5, 2, config.clone(), 3);
            let mut there = Sac::on(&device, 5, 2, config, 3);
            for step in 0..5 {
                let (a, b) = (cpu.update(&batch, None).expect("finite"), there.update(&batch, None).expect("finite"));
                let pairs = [(a.critic, b.critic), (a.actor, b.actor), (a.entropy, b.entropy), (a.q_mean, b.q_mean)];
                assert!(pairs.iter().all(|&(x, y)| near(y, x)), "{activation:?} update {step} on {compute}: {b:?} against the CPU's {a:?}");
            }
            let obs = &batch.obs;
            let (x, y) = (cpu.act_deterministic(obs, 8), there.act_deterministic(obs, 8));
            assert!(x.iter().zip(&y).all(|(&p, &q)| near(q, p)), "{activation:?} actions on {compute}: {y:?} against {x:?}");
            let snapshot = there.policy_snapshot();
            assert!(snapshot.actor.devices().iter().all(crate::compute::is_cpu), "the acting copy is on the CPU");
        }
    }
}
