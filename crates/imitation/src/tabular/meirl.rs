//! Maximum-entropy IRL with indicator features (Ziebart et al. 2008; the notebook's cell
//! "Maximum Entropy IRL", `max_ent_irl`): the reward is the Lagrange multiplier of the
//! occupancy-matching constraint, raised by gradient ascent on the constraint violation.
//!
//! ```text
//! d_E = demonstration counts / their sum;  r = 0
//! repeat at most 500 times:
//!     π = soft_policy_iteration(r, α = 1, n_iters = 100)        # from scratch each time
//!     ρ = stationary_distribution(μ, P, π, γ, n_iters = 100)
//!     error = d_E − diag(ρ) π;   violation = mean(error²)
//!     stop when |violation − previous| / previous < 1e-5
//!     r += 1.0 · error
//! return π (of the last soft policy iteration), r
//! ```

use serde::{Deserialize, Serialize};

use super::evaluate::{state_action_distribution, stationary_distribution, NOTEBOOK_TOL};
use super::mdp::{check_len, Mdp};
use super::soft::{SoftPolicyIteration, SoftSolution};
use crate::error::{ImitationError, Result};

/// ME-IRL's settings; the defaults are the notebook's.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MeIrlConfig {
    /// Temperature of the inner soft policy iteration (`alpha_meirl = 1.`).
    pub alpha: f64,
    /// Outer iterations at most (`n_iters = 500`).
    pub iters: usize,
    /// Step size of the reward (multiplier) update (`r_lr = 1.`).
    pub lr: f64,
    /// Soft policy iteration steps per outer iteration (100).
    pub spi_iters: usize,
    /// Stationary-distribution steps per outer iteration (100).
    pub rho_iters: usize,
    /// Relative change of the violation that stops the loop (1e-5).
    pub tol: f64,
}

impl Default for MeIrlConfig {
    fn default() -> Self {
        Self {
            alpha: 1.0,
            iters: 500,
            lr: 1.0,
            spi_iters: 100,
            rho_iters: 100,
            tol: 1e-5,
        }
    }
}

impl MeIrlConfig {
    /// Typed error for a value out of range.
    pub fn validate(&self) -> Result<()> {
        if !(self.alpha.is_finite() && self.alpha > 0.0) {
            return Err(ImitationError::InvalidConfig {
                field: "meirl.alpha",
                value: self.alpha.to_string(),
                reason: "must be finite and > 0",
            });
        }
        if !(self.lr.is_finite() && self.lr > 0.0) {
            return Err(ImitationError::InvalidConfig {
                field: "meirl.lr",
                value: self.lr.to_string(),
                reason: "must be finite and > 0",
            });
        }
        if self.iters == 0 || self.spi_iters == 0 || self.rho_iters == 0 {
            return Err(ImitationError::InvalidConfig {
                field: "meirl.iters / spi_iters / rho_iters",
                value: format!("{} / {} / {}", self.iters, self.spi_iters, self.rho_iters),
                reason: "must be at least 1",
            });
        }
        Ok(())
    }
}

/// ME-IRL's result.
#[derive(Clone, Debug)]
pub struct MeIrl {
    /// The last inner soft policy iteration's solution.
    pub solution: SoftSolution,
    /// The learned reward, `[S, A]`.
    pub reward: Vec<f64>,
    /// Outer iterations run (the last one stopped before its reward update when converged).
    pub iters: usize,
    /// The occupancy-matching violation `mean(error²)` of each outer iteration.
    pub violations: Vec<f64>,
}

/// ME-IRL from the demonstrations' state-action counts (or distribution) `demo`.
pub fn max_ent_irl(mdp: &Mdp, demo: &[f64], prior: &[f64], cfg: &MeIrlConfig) -> Result<MeIrl> {
    cfg.validate()?;
    check_len("demonstrations [S, A]", demo, mdp.n_pairs())?;
    let total: f64 = demo.iter().sum();
    let demo: Vec<f64> = demo.iter().map(|d| d / total).collect();
    let mut reward = vec![0.0; mdp.n_pairs()];
    let mut violations: Vec<f64> = Vec::new();
    let mut last = None;
    for _ in 0..cfg.iters {
        let sol = SoftPolicyIteration::new(prior, cfg.alpha)
            .iters(cfg.spi_iters)
            .run(mdp, &reward)?;
        let rho = stationary_distribution(mdp, &sol.policy, cfg.rho_iters, NOTEBOOK_TOL)?;
        let occupancy = state_action_distribution(&rho.distribution, &sol.policy, mdp.n_actions());
        let error: Vec<f64> = demo.iter().zip(&occupancy).map(|(d, o)| d - o).collect();
        let violation = error.iter().map(|e| e * e).sum::<f64>() / error.len() as f64;
        violations.push(violation);
        last = Some(sol);
        if let [.., prev, cur] = violations[..] {
            if (cur - prev).abs() / prev.abs() < cfg.tol {
                break;
            }
        }
        for (r, e) in reward.iter_mut().zip(&error) {
            *r += cfg.lr * e;
        }
    }
    Ok(MeIrl {
        solution: last.expect("at least one iteration (validated)"),
        reward,
        iters: violations.len(),
        violations,
    })
}
