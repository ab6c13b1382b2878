//! Generative adversarial imitation learning with known dynamics (Ho & Ermon 2016; the
//! notebook's cell "Generative adversarial imitation learning (GAIL)", `gail`): a per-pair
//! logistic discriminator `D = σ(w)` against the current policy's occupancy, its log output as
//! the reward, soft policy iteration on that reward.
//!
//! ```text
//! w = 1 − 1[count(s, a) > 0]            # the notebook's "naive guess at classifier"
//! repeat 100 times:
//!     r = log(EPS + σ(w))
//!     π = soft_policy_iteration(r, α = 1e-3, n_iters = 100)
//!     d_π = diag(stationary_distribution(μ, P, π, γ, n_iters = 100)) π
//!     repeat 200 times:  w −= 1.0 · ∇_w Σ [log(EPS + 1 − σ(w)) d_E + log(EPS + σ(w)) d_π]
//! π = soft_policy_iteration(r, α, n_iters = 100)   # r of the last round, before its classifier steps
//! ```
//!
//! The gradient of the discriminator loss is elementwise, with `σ' = σ (1 − σ)`:
//! `∂/∂w = −d_E σ(1 − σ) / (EPS + 1 − σ) + d_π σ(1 − σ) / (EPS + σ)`.

use serde::{Deserialize, Serialize};

use super::evaluate::{state_action_distribution, stationary_distribution, NOTEBOOK_TOL};
use super::mdp::{check_len, Mdp};
use super::soft::{SoftPolicyIteration, SoftSolution, EPS};
use crate::error::{ImitationError, Result};

/// GAIL's settings; the defaults are the notebook's.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GailConfig {
    /// Temperature of the soft policy iteration (`gail_alpha = 1e-3`).
    pub alpha: f64,
    /// Adversarial rounds (`n_iters = 100`).
    pub iters: usize,
    /// Discriminator step size (`r_lr = 1.`).
    pub lr: f64,
    /// Discriminator gradient steps per round (`classifier_iters = 200`).
    pub classifier_iters: usize,
    /// Soft policy iteration steps per round (100).
    pub spi_iters: usize,
    /// Stationary-distribution steps per round (100).
    pub rho_iters: usize,
}

impl Default for GailConfig {
    fn default() -> Self {
        Self {
            alpha: 1e-3,
            iters: 100,
            lr: 1.0,
            classifier_iters: 200,
            spi_iters: 100,
            rho_iters: 100,
        }
    }
}

impl GailConfig {
    /// Typed error for a value out of range.
    pub fn validate(&self) -> Result<()> {
        for (field, v) in [("gail.alpha", self.alpha), ("gail.lr", self.lr)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(ImitationError::InvalidConfig {
                    field,
                    value: v.to_string(),
                    reason: "must be finite and > 0",
                });
            }
        }
        if self.spi_iters == 0 || self.rho_iters == 0 {
            return Err(ImitationError::InvalidConfig {
                field: "gail.spi_iters / rho_iters",
                value: format!("{} / {}", self.spi_iters, self.rho_iters),
                reason: "must be at least 1",
            });
        }
        Ok(())
    }
}

/// GAIL's result.
#[derive(Clone, Debug)]
pub struct Gail {
    /// The final soft policy iteration's solution.
    pub solution: SoftSolution,
    /// The final discriminator's reward `log(EPS + σ(w))`, `[S, A]`.
    pub reward: Vec<f64>,
    /// The discriminator loss after each round's last step (the notebook prints it).
    pub losses: Vec<f64>,
}

fn sigmoid(x: f64) -> f64 {
    1.0 / (1.0 + (-x).exp())
}

/// The discriminator loss `Σ log(EPS + 1 − σ(w)) d_E + log(EPS + σ(w)) d_π` and, into `grad`,
/// its gradient.
pub fn discriminator_loss(w: &[f64], expert: &[f64], policy: &[f64], grad: &mut [f64]) -> f64 {
    let mut loss = 0.0;
    for (((w, e), p), g) in w.iter().zip(expert).zip(policy).zip(grad.iter_mut()) {
        let s = sigmoid(*w);
        loss += (EPS + 1.0 - s).ln() * e + (EPS + s).ln() * p;
        let ds = s * (1.0 - s);
        *g = -e * ds / (EPS + 1.0 - s) + p * ds / (EPS + s);
    }
    loss
}

/// GAIL from the demonstration counts.
pub fn gail(mdp: &Mdp, counts: &[f64], prior: &[f64], cfg: &GailConfig) -> Result<Gail> {
    cfg.validate()?;
    check_len("counts [S, A]", counts, mdp.n_pairs())?;
    let total: f64 = counts.iter().sum();
    let expert: Vec<f64> = counts.iter().map(|c| c / total).collect();
    let mut w: Vec<f64> = counts
        .iter()
        .map(|c| 1.0 - if *c > 0.0 { 1.0 } else { 0.0 })
        .collect();
    let reward_of =
        |w: &[f64]| -> Vec<f64> { w.iter().map(|w| (EPS + sigmoid(*w)).ln()).collect() };
    let spi = SoftPolicyIteration::new(prior, cfg.alpha).iters(cfg.spi_iters);
    let mut reward = reward_of(&w);
    let mut grad = vec![0.0; w.len()];
    let mut losses = Vec::with_capacity(cfg.iters);
    for _ in 0..cfg.iters {
        reward = reward_of(&w);
        let sol = spi.run(mdp, &reward)?;
        let rho = stationary_distribution(mdp, &sol.policy, cfg.rho_iters, NOTEBOOK_TOL)?;
        let occupancy = state_action_distribution(&rho.distribution, &sol.policy, mdp.n_actions());
        let mut loss = f64::NAN;
        for _ in 0..cfg.classifier_iters {
            loss = discriminator_loss(&w, &expert, &occupancy, &mut grad);
            for (w, g) in w.iter_mut().zip(&grad) {
                *w -= cfg.lr * g;
            }
        }
        losses.push(loss);
    }
    let solution = spi.run(mdp, &reward)?;
    Ok(Gail {
        solution,
        reward: reward_of(&w),
        losses,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn discriminator_gradient_matches_finite_differences() {
        let w = [0.3, -1.2, 2.0, 0.0];
        let e = [0.4, 0.1, 0.5, 0.0];
        let p = [0.1, 0.6, 0.0, 0.3];
        let mut g = [0.0; 4];
        discriminator_loss(&w, &e, &p, &mut g);
        let mut scratch = [0.0; 4];
        for i in 0..4 {
            let h = 1e-6;
            let (mut wp, mut wm) = (w, w);
            wp[i] += h;
            wm[i] -= h;
            let fd = (discriminator_loss(&wp, &e, &p, &mut scratch)
                - discriminator_loss(&wm, &e, &p, &mut scratch))
                / (2.0 * h);
            assert!(
                (fd - g[i]).abs() < 1e-7 * (1.0 + fd.abs()),
                "{i}: {fd} vs {}",
                g[i]
            );
        }
    }
}
