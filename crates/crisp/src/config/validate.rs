//! [`TrainConfig::validate`]: every field against its meaning and a bound on memory, before any
//! network or replay is built. The error names the field.

use crisp_learn::sac::SacConfig;

use super::{ConfigError, TrainConfig};

impl TrainConfig {
    /// Checks the values that would make a run meaningless or panic; the error names the field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if !self.device.is_built() {
            return Err(ConfigError::field("device", crisp_learn::compute::ComputeError::NotBuilt(self.device).to_string()));
        }
        let (b, p) = (&self.budget, &self.pip);
        let positive = [
            ("budget.epochs", b.epochs),
            ("budget.batch_size", b.batch_size),
            ("budget.eval_every", b.eval_every),
            ("pip.period", p.period),
            ("pip.window", p.window),
            ("pip.reach_budget", p.reach_budget),
            ("budget.expert_batch", b.expert_batch),
            ("budget.eval_episodes", b.eval_episodes),
            ("budget.replay_capacity", b.replay_capacity),
            ("task.train_instances", self.task.train_instances),
            ("baselines.saga_recent_episodes", self.baselines.saga_recent_episodes),
        ];
        for (name, v) in positive {
            if v == 0 {
                return Err(ConfigError::field(name, "must be at least 1"));
            }
        }
        if b.expert_rl_rows >= b.batch_size {
            return Err(ConfigError::field("budget.expert_rl_rows", format!("({}) must be below budget.batch_size ({})", b.expert_rl_rows, b.batch_size)));
        }
        for (name, v) in [("protocol.random_eps", self.protocol.random_eps), ("baselines.subgoal_test_prob", self.baselines.subgoal_test_prob)] {
            if !(0.0..=1.0).contains(&v) {
                return Err(ConfigError::field(name, format!("must be in [0, 1], got {v}")));
            }
        }
        let r = &self.regularizer;
        for (name, v) in [
            ("regularizer.psi", r.psi),
            ("regularizer.low_psi", r.low_psi.unwrap_or(0.0)),
            ("regularizer.rl_weight", r.rl_weight),
            ("protocol.noise_eps", self.protocol.noise_eps),
            ("normalizer.grid_scale", self.normalizer.grid_scale),
        ] {
            if !v.is_finite() || v < 0.0 {
                return Err(ConfigError::field(name, format!("must be finite and non-negative, got {v}")));
            }
        }
        let at_most = [
            ("budget.batch_size", b.batch_size, MAX_ROWS),
            ("budget.expert_batch", b.expert_batch, MAX_ROWS),
            ("budget.updates_per_epoch", b.updates_per_epoch, 100_000),
            ("budget.eval_episodes", b.eval_episodes, 100_000),
            ("budget.replay_capacity", b.replay_capacity, 100_000_000),
            ("task.train_instances", self.task.train_instances, 100_000),
            ("pip.reach_budget", p.reach_budget, 10_000),
            ("pip.window", p.window, 10_000),
        ];
        for (name, v, max) in at_most {
            if v > max {
                return Err(ConfigError::field(name, format!("({v}) must be at most {max}")));
            }
        }
        for (name, level) in [("high", &self.high), ("low", &self.low)] {
            check_widths(&format!("{name}.hidden"), &level.hidden)?;
            check_learner(name, level)?;
        }
        let d = &self.regularizer.discriminator;
        check_widths("regularizer.discriminator.hidden", &d.hidden)?;
        check_rate("regularizer.discriminator.lr", d.lr)?;
        let step = self.pip.min_subgoal_step;
        if !step.is_finite() || step < 0.0 {
            return Err(ConfigError::field("pip.min_subgoal_step", format!("a distance, finite and non-negative, got {step}")));
        }
        let n = &self.normalizer;
        for (name, v) in [("normalizer.eps", n.eps), ("normalizer.clip", n.clip), ("normalizer.raw_clip", n.raw_clip)] {
            if !v.is_finite() || v <= 0.0 {
                return Err(ConfigError::field(name, format!("must be finite and positive, got {v}")));
            }
        }
        Ok(())
    }
}

/// The most rows a batch may have (a bound on memory: 65536 rows of 3x4096 layers is about 3 GiB
/// of activations; ours).
const MAX_ROWS: usize = 65_536;
/// The widest hidden layer and the deepest network a config may ask for (ours: a bound on
/// memory, 16x the paper's 512).
const MAX_WIDTH: usize = 8192;
const MAX_LAYERS: usize = 16;

fn check_widths(name: &str, hidden: &[usize]) -> Result<(), ConfigError> {
    if hidden.is_empty() {
        return Err(ConfigError::field(name, "networks need at least one hidden layer"));
    }
    if hidden.len() > MAX_LAYERS {
        return Err(ConfigError::field(name, format!("{} layers; at most {MAX_LAYERS}", hidden.len())));
    }
    if let Some(w) = hidden.iter().find(|&&w| w == 0 || w > MAX_WIDTH) {
        return Err(ConfigError::field(name, format!("a layer of width {w}; widths are 1..={MAX_WIDTH}")));
    }
    Ok(())
}

/// A learning rate is finite and positive. A large one is not refused: it costs no memory, and a
/// run it makes diverge stops with an error naming the non-finite loss.
fn check_rate(name: &str, lr: f64) -> Result<(), ConfigError> {
    if !lr.is_finite() || lr <= 0.0 {
        return Err(ConfigError::field(name, format!("a learning rate is finite and positive, got {lr}")));
    }
    Ok(())
}

/// A level's SAC settings, each against its meaning (`crisp_learn::sac::SacConfig`).
fn check_learner(level: &str, c: &SacConfig) -> Result<(), ConfigError> {
    check_rate(&format!("{level}.actor_lr"), c.actor_lr)?;
    check_rate(&format!("{level}.critic_lr"), c.critic_lr)?;
    let unit = |name: &str, v: f32, what: &str, ok: bool| if v.is_finite() && ok { Ok(()) } else { Err(ConfigError::field(format!("{level}.{name}"), format!("{what}, got {v}"))) };
    unit("betas", c.betas.0, "Adam's betas are in [0, 1)", (0.0..1.0).contains(&c.betas.0))?;
    unit("betas", c.betas.1, "Adam's betas are in [0, 1)", (0.0..1.0).contains(&c.betas.1))?;
    unit("gamma", c.gamma, "a discount in [0, 1)", (0.0..1.0).contains(&c.gamma))?;
    unit("tau", c.tau, "a target update weight in (0, 1]", c.tau > 0.0 && c.tau <= 1.0)?;
    unit("alpha", c.alpha, "an entropy weight, finite and non-negative", c.alpha >= 0.0)?;
    unit("rl_weight", c.rl_weight, "finite and non-negative", c.rl_weight >= 0.0)?;
    unit("action_l2", c.action_l2, "finite and non-negative", c.action_l2 >= 0.0)?;
    if let Some(t) = c.target_entropy {
        unit("target_entropy", t, "finite", true)?;
    }
    Ok(())
}
