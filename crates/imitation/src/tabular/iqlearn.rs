//! Inverse soft-Q learning (Garg et al. 2021; the notebook's cell "Inverse Soft Q Learning
//! (IQLearn)", `inverse_q_learning`): gradient ascent on the inverse soft-Q objective with the
//! χ² regulariser `φ(x) = x − x²/4`, the policy the softmax of `Q`.
//!
//! ```text
//! q = 0, π = uniform
//! repeat 1000 times:
//!     v  = stop_gradient(Σ_a q π + α Σ_a π (log p − log(EPS + π)))
//!     J(q) = Σ d_E φ(q − γ P v) − (1 − γ) Σ μ v
//!     q += 1e-2 · ∇_q J        (∇_q J = d_E (1 − (q − γ P v) / 2), v held fixed)
//!     π = softmax(q, α = 1e-3, p)
//! ```
//!
//! Only the pairs the demonstrations visit get a gradient; every other `q(s, a)` stays 0.

use serde::{Deserialize, Serialize};

use super::mdp::{check_len, Mdp};
use super::soft::{softmax, uniform_policy, SoftSolution, EPS};
use crate::error::{ImitationError, Result};

/// IQ-Learn's settings; the defaults are the notebook's.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct IqLearnConfig {
    /// Temperature (`iq_alpha = 1e-3`).
    pub alpha: f64,
    /// Gradient steps (`n_iters = 1000`).
    pub iters: usize,
    /// Step size (`q_lr = 1e-2`).
    pub lr: f64,
}

impl Default for IqLearnConfig {
    fn default() -> Self {
        Self {
            alpha: 1e-3,
            iters: 1000,
            lr: 1e-2,
        }
    }
}

impl IqLearnConfig {
    /// Typed error for a value out of range.
    pub fn validate(&self) -> Result<()> {
        for (field, v) in [("iqlearn.alpha", self.alpha), ("iqlearn.lr", self.lr)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(ImitationError::InvalidConfig {
                    field,
                    value: v.to_string(),
                    reason: "must be finite and > 0",
                });
            }
        }
        Ok(())
    }
}

/// IQ-Learn's result.
#[derive(Clone, Debug)]
pub struct IqLearn {
    /// The final policy, `Q` and `v = Σ q π − α KL(π ‖ p)`.
    pub solution: SoftSolution,
    /// The implied reward `q − γ P v`, `[S, A]`.
    pub reward: Vec<f64>,
}

/// `Σ_a q π + α Σ_a π (log p − log(EPS + π))` per state.
fn soft_value(q: &[f64], pi: &[f64], log_prior: &[f64], alpha: f64, n_actions: usize) -> Vec<f64> {
    (0..q.len() / n_actions)
        .map(|s| {
            let row = s * n_actions..(s + 1) * n_actions;
            let qpi: f64 = q[row.clone()]
                .iter()
                .zip(&pi[row.clone()])
                .map(|(q, p)| q * p)
                .sum();
            let kl: f64 = pi[row.clone()]
                .iter()
                .zip(&log_prior[row])
                .map(|(p, lp)| p * (lp - (EPS + p).ln()))
                .sum();
            qpi + alpha * kl
        })
        .collect()
}

/// The notebook's `iq_learn_loss` (the negative objective) and, into `grad`, its gradient in `q`
/// with `v` held fixed.
pub fn iq_learn_loss(mdp: &Mdp, q: &[f64], expert: &[f64], v: &[f64], grad: &mut [f64]) -> f64 {
    let next = mdp.expected_next(v);
    let mut objective = 0.0;
    for (((q, e), n), g) in q.iter().zip(expert).zip(&next).zip(grad.iter_mut()) {
        let x = q - mdp.gamma() * n;
        objective += e * (x - 0.25 * x * x);
        *g = -e * (1.0 - 0.5 * x);
    }
    objective -= (1.0 - mdp.gamma()) * mdp.initial_mean(v);
    -objective
}

/// IQ-Learn from the demonstrations' state-action distribution `expert` (it sums to 1).
pub fn inverse_q_learning(
    mdp: &Mdp,
    expert: &[f64],
    prior: &[f64],
    cfg: &IqLearnConfig,
) -> Result<IqLearn> {
    cfg.validate()?;
    check_len("expert distribution [S, A]", expert, mdp.n_pairs())?;
    check_len("prior [S, A]", prior, mdp.n_pairs())?;
    let a = mdp.n_actions();
    let log_prior: Vec<f64> = prior.iter().map(|p| p.ln()).collect();
    let mut q = vec![0.0; mdp.n_pairs()];
    let mut pi = uniform_policy(mdp.n_states(), a);
    let mut grad = vec![0.0; q.len()];
    for _ in 0..cfg.iters {
        let v = soft_value(&q, &pi, &log_prior, cfg.alpha, a);
        iq_learn_loss(mdp, &q, expert, &v, &mut grad);
        for (q, g) in q.iter_mut().zip(&grad) {
            *q -= cfg.lr * g;
        }
        pi = softmax(&q, cfg.alpha, prior, a);
    }
    let v = soft_value(&q, &pi, &log_prior, cfg.alpha, a);
    let next = mdp.expected_next(&v);
    let reward = q
        .iter()
        .zip(&next)
        .map(|(q, n)| q - mdp.gamma() * n)
        .collect();
    Ok(IqLearn {
        solution: SoftSolution { policy: pi, q, v },
        reward,
    })
}
