//! Behaviour cloning with the Q-filter: the CRISP-BC regularizer (paper-settings.md; Nair et al.
//! 2018).
//!
//! `L_BC = 1/N sum_rows 1[Q(s, a_e) > Q(s, pi(s))] * ||pi(s) - a_e||^2` (Eq. 5-6), with `pi(s)`
//! the actor's deterministic action `tanh(mu(s))` and `Q = min(Q_1, Q_2)`. The filter only
//! imitates the expert where the critic thinks the expert's action is better. The authors' code
//! sums over the rows instead of dividing by `N` ([`Reduction::Sum`]).

use burn::tensor::{Device, Tensor};

use crate::matrix;
use crate::sac::{Actor, ActorRegularizer, TwinCritic};

/// How the BC loss reduces over its rows.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, schemars::JsonSchema, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Reduction {
    /// `1/N sum_rows` (the paper's Eq. 5-6).
    #[default]
    Mean,
    /// `sum_rows` (the authors' code): `N` times the mean.
    Sum,
}

/// The BC loss with an optional Q-filter. `pi_actions`, `expert_actions`: `[N, A]`;
/// `q_expert`, `q_pi`: `[N, 1]`.
pub fn bc_loss(pi_actions: Tensor<2>, expert_actions: Tensor<2>, q_expert: Tensor<2>, q_pi: Tensor<2>, q_filter: bool, reduction: Reduction) -> Tensor<1> {
    let [n, _] = pi_actions.dims();
    let sq = (pi_actions - expert_actions).square().sum_dim(1);
    let masked = if q_filter { sq * q_expert.greater(q_pi).float() } else { sq };
    match reduction {
        Reduction::Mean => masked.sum() / n.max(1) as f32,
        Reduction::Sum => masked.sum(),
    }
}

/// The BC regularizer on expert rows.
#[derive(Debug)]
pub struct Bc<'a> {
    /// `[rows, obs_dim]` normalized expert observations (with goal).
    pub obs: &'a [f32],
    /// `[rows, action_dim]` expert actions in `[-1, 1]`.
    pub actions: &'a [f32],
    /// Rows.
    pub rows: usize,
    /// `obs_dim`.
    pub obs_dim: usize,
    /// `action_dim`.
    pub action_dim: usize,
    /// Weight `psi`.
    pub weight: f32,
    /// Apply the Q-filter (on).
    pub q_filter: bool,
    /// Mean or sum over the rows.
    pub reduction: Reduction,
    /// The training device.
    pub device: &'a Device,
}

impl ActorRegularizer for Bc<'_> {
    fn weight(&self) -> f32 {
        self.weight
    }

    fn loss(&self, actor: &Actor, critic: &TwinCritic, _noise: &mut dyn FnMut(usize) -> Tensor<2>) -> Tensor<1> {
        let obs = matrix(self.obs, self.rows, self.obs_dim, self.device);
        let expert = matrix(self.actions, self.rows, self.action_dim, self.device);
        let (mu, _) = actor.forward(obs.clone());
        let pi = mu.tanh();
        let (qe1, qe2) = critic.forward(obs.clone(), expert.clone());
        let (qp1, qp2) = critic.forward(obs, pi.clone().detach());
        bc_loss(pi, expert, qe1.min_pair(qe2).detach(), qp1.min_pair(qp2).detach(), self.q_filter, self.reduction)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::values;

    #[test]
    fn bc_with_q_filter_matches_hand_computation() {
        let d = Device::flex();
        let pi = matrix(&[0.0, 0.0, 1.0, 1.0, 0.5, -0.5], 3, 2, &d);
        let expert = matrix(&[1.0, 0.0, 0.0, 0.0, 0.5, 0.5], 3, 2, &d);
        // Rows 0 and 2 pass the filter (expert Q higher); row 1 does not.
        let q_e = matrix(&[-1.0, -5.0, -2.0], 3, 1, &d);
        let q_pi = matrix(&[-2.0, -1.0, -3.0], 3, 1, &d);
        let filtered = values(bc_loss(pi.clone(), expert.clone(), q_e.clone(), q_pi.clone(), true, Reduction::Mean))[0];
        assert!((filtered - (1.0 + 1.0) / 3.0).abs() < 1e-6, "{filtered}");
        let plain = values(bc_loss(pi.clone(), expert.clone(), q_e.clone(), q_pi.clone(), false, Reduction::Mean))[0];
        assert!((plain - (1.0 + 2.0 + 1.0) / 3.0).abs() < 1e-6, "{plain}");
        // The authors' sum: the same rows without the 1/N, so N times the mean.
        let filtered_sum = values(bc_loss(pi.clone(), expert.clone(), q_e.clone(), q_pi.clone(), true, Reduction::Sum))[0];
        assert!((filtered_sum - (1.0 + 1.0)).abs() < 1e-6, "{filtered_sum}");
        let plain_sum = values(bc_loss(pi, expert, q_e, q_pi, false, Reduction::Sum))[0];
        assert!((plain_sum - (1.0 + 2.0 + 1.0)).abs() < 1e-6, "{plain_sum}");
        assert!((plain_sum - 3.0 * plain).abs() < 1e-6 && (filtered_sum - 3.0 * filtered).abs() < 1e-6);
    }
}
