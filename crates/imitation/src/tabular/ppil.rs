//! Proximal point imitation learning (Viano et al. 2022; the notebook's cell "Proximal Point
//! Imitation Learning (PPIL)", `proximal_point_imitiation_learning`): gradient descent on the
//! negative of a dual objective in `(Q, r)`, with the current policy as the proximal prior.
//!
//! ```text
//! q = 0, r = 0, π = p (the uniform prior)
//! repeat 25 times:
//!     d_π = diag(stationary_distribution(μ, P, π, γ, n_iters = 10)) π
//!     repeat 250 times:
//!         v   = −α log Σ_a (EPS + π) exp(−q / α)            # the proximal prior is π
//!         be  = r + γ P v − q
//!         w   = stop_gradient(softmax_a(1e-2 · be))
//!         dual = Σ r d_E − Σ d_π w be − (1 − γ) Σ μ v
//!         (q, r) −= 1e-2 · ∇(−dual);   r /= Σ r²
//!     π = softmax(q, α = 1e-3, p)
//! ```
//!
//! The gradients (with `c = d_π w` held fixed and `σ = softmax_a(−q/α + log(EPS + π))`, so that
//! `∂v(s)/∂q(s, a) = σ(s, a)`): `∂(−dual)/∂r = c − d_E` and
//! `∂(−dual)/∂q(s, a) = −c(s, a) + [γ (Pᵀc)(s) + (1 − γ) μ(s)] σ(s, a)`. The reward is divided by
//! its squared norm (not the norm), as the notebook writes it.

use serde::{Deserialize, Serialize};

use super::evaluate::{state_action_distribution, stationary_distribution, NOTEBOOK_TOL};
use super::mdp::{check_len, Mdp};
use super::soft::{softmax, SoftSolution, EPS};
use crate::error::{ImitationError, Result};

/// PPIL's settings; the defaults are the notebook's.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PpilConfig {
    /// Temperature (`alpha_ppil = 1e-3`).
    pub alpha: f64,
    /// Proximal (outer) iterations (25).
    pub outer_iters: usize,
    /// Gradient steps per outer iteration (`n_iters = 250`).
    pub iters: usize,
    /// Step size (`lr = 1e-2`).
    pub lr: f64,
    /// Stationary-distribution steps per outer iteration (10).
    pub rho_iters: usize,
    /// Scale of the Bellman errors inside the stop-gradient softmax weights (1e-2).
    pub weight_scale: f64,
}

impl Default for PpilConfig {
    fn default() -> Self {
        Self {
            alpha: 1e-3,
            outer_iters: 25,
            iters: 250,
            lr: 1e-2,
            rho_iters: 10,
            weight_scale: 1e-2,
        }
    }
}

impl PpilConfig {
    /// Typed error for a value out of range.
    pub fn validate(&self) -> Result<()> {
        for (field, v) in [
            ("ppil.alpha", self.alpha),
            ("ppil.lr", self.lr),
            ("ppil.weight_scale", self.weight_scale),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(ImitationError::InvalidConfig {
                    field,
                    value: v.to_string(),
                    reason: "must be finite and > 0",
                });
            }
        }
        if self.rho_iters == 0 {
            return Err(ImitationError::InvalidConfig {
                field: "ppil.rho_iters",
                value: "0".into(),
                reason: "must be at least 1",
            });
        }
        Ok(())
    }
}

/// PPIL's result.
#[derive(Clone, Debug)]
pub struct Ppil {
    /// The final policy, `Q` and `v = −α log Σ (EPS + π) exp(−q/α)`.
    pub solution: SoftSolution,
    /// The learned reward, `[S, A]`.
    pub reward: Vec<f64>,
}

/// `−α log Σ_a (EPS + prior) exp(−q / α)` per state and the softmax weights `σ` of that sum.
fn soft_min(q: &[f64], prior: &[f64], alpha: f64, n_actions: usize) -> (Vec<f64>, Vec<f64>) {
    let mut sigma = vec![0.0; q.len()];
    let mut v = Vec::with_capacity(q.len() / n_actions);
    for (s, (qs, ps)) in q.chunks(n_actions).zip(prior.chunks(n_actions)).enumerate() {
        let logits: Vec<f64> = qs
            .iter()
            .zip(ps)
            .map(|(q, p)| -q / alpha + (EPS + p).ln())
            .collect();
        let max = logits.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let sum: f64 = logits.iter().map(|l| (l - max).exp()).sum();
        v.push(-alpha * (max + sum.ln()));
        for (a, l) in logits.iter().enumerate() {
            sigma[s * n_actions + a] = (l - max).exp() / sum;
        }
    }
    (v, sigma)
}

/// The notebook's `dual` (negated, the loss) and, into `grad_q` and `grad_r`, its gradients.
/// `proximal` is the policy inside the soft minimum (the notebook passes the current policy).
#[allow(clippy::too_many_arguments)]
pub fn dual_loss(
    mdp: &Mdp,
    q: &[f64],
    r: &[f64],
    expert: &[f64],
    policy_distribution: &[f64],
    proximal: &[f64],
    cfg: &PpilConfig,
    grad_q: &mut [f64],
    grad_r: &mut [f64],
) -> f64 {
    let (a, gamma) = (mdp.n_actions(), mdp.gamma());
    let (v, sigma) = soft_min(q, proximal, cfg.alpha, a);
    let next = mdp.expected_next(&v);
    let be: Vec<f64> = (0..q.len())
        .map(|i| r[i] + gamma * next[i] - q[i])
        .collect();
    // c = d_π · softmax_a(scale · be), held fixed.
    let mut c = vec![0.0; q.len()];
    for (s, row) in be.chunks(a).enumerate() {
        let max = row
            .iter()
            .map(|b| cfg.weight_scale * b)
            .fold(f64::NEG_INFINITY, f64::max);
        let e: Vec<f64> = row
            .iter()
            .map(|b| (cfg.weight_scale * b - max).exp())
            .collect();
        let sum: f64 = e.iter().sum();
        for (k, ek) in e.iter().enumerate() {
            let i = s * a + k;
            c[i] = policy_distribution[i] * ek / sum;
        }
    }
    let expert_reward: f64 = r.iter().zip(expert).map(|(r, e)| r * e).sum();
    let sbe: f64 = c.iter().zip(&be).map(|(c, b)| c * b).sum();
    let dual = expert_reward - sbe - (1.0 - gamma) * mdp.initial_mean(&v);
    let pushed = mdp.push_forward(&c);
    for i in 0..q.len() {
        let s = i / a;
        grad_r[i] = c[i] - expert[i];
        grad_q[i] = -c[i] + (gamma * pushed[s] + (1.0 - gamma) * mdp.initial()[s]) * sigma[i];
    }
    -dual
}

/// PPIL from the demonstrations' state-action distribution `expert` (it sums to 1).
pub fn proximal_point_imitation_learning(
    mdp: &Mdp,
    expert: &[f64],
    prior: &[f64],
    cfg: &PpilConfig,
) -> Result<Ppil> {
    cfg.validate()?;
    check_len("expert distribution [S, A]", expert, mdp.n_pairs())?;
    check_len("prior [S, A]", prior, mdp.n_pairs())?;
    let a = mdp.n_actions();
    let n = mdp.n_pairs();
    let (mut q, mut r) = (vec![0.0; n], vec![0.0; n]);
    let mut pi = prior.to_vec();
    let (mut gq, mut gr) = (vec![0.0; n], vec![0.0; n]);
    for _ in 0..cfg.outer_iters {
        let rho = stationary_distribution(mdp, &pi, cfg.rho_iters, NOTEBOOK_TOL)?;
        let d_pi = state_action_distribution(&rho.distribution, &pi, a);
        for _ in 0..cfg.iters {
            dual_loss(mdp, &q, &r, expert, &d_pi, &pi, cfg, &mut gq, &mut gr);
            for i in 0..n {
                q[i] -= cfg.lr * gq[i];
                r[i] -= cfg.lr * gr[i];
            }
            let norm2: f64 = r.iter().map(|x| x * x).sum();
            r.iter_mut().for_each(|x| *x /= norm2);
        }
        pi = softmax(&q, cfg.alpha, prior, a);
    }
    let (v, _) = soft_min(&q, &pi, cfg.alpha, a);
    Ok(Ppil {
        solution: SoftSolution { policy: pi, q, v },
        reward: r,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tabular::grid::{Task, Wind};

    #[test]
    fn dual_gradients_match_finite_differences() {
        let mdp = Task::Sparse.mdp(Wind::Windy).unwrap();
        let n = mdp.n_pairs();
        // The weights w are held fixed in the analytic gradient (stop_gradient); a tiny
        // weight_scale makes their own variation negligible, so finite differences of the loss
        // check the rest of the gradient exactly.
        let cfg = PpilConfig {
            alpha: 0.5,
            weight_scale: 1e-9,
            ..PpilConfig::default()
        };
        let wave = |k: f64| (0..n).map(|i| ((i as f64) * k).sin()).collect::<Vec<f64>>();
        let q = wave(0.7);
        let r: Vec<f64> = wave(1.3).iter().map(|x| 0.1 * x).collect();
        let norm = |x: Vec<f64>| {
            let t: f64 = x.iter().sum();
            x.into_iter().map(|v| v / t).collect::<Vec<f64>>()
        };
        let expert = norm(wave(0.3).iter().map(|x| x.abs()).collect());
        let d_pi = norm(wave(0.9).iter().map(|x| x.abs()).collect());
        let proximal = softmax(&wave(2.1), 1.0, &vec![0.25; n], 4);
        let (mut gq, mut gr) = (vec![0.0; n], vec![0.0; n]);
        dual_loss(
            &mdp, &q, &r, &expert, &d_pi, &proximal, &cfg, &mut gq, &mut gr,
        );
        let (mut sq, mut sr) = (vec![0.0; n], vec![0.0; n]);
        let h = 1e-6;
        for &i in &[0usize, 7, 123, 361, 399] {
            let (mut qp, mut qm) = (q.clone(), q.clone());
            qp[i] += h;
            qm[i] -= h;
            let fd = (dual_loss(
                &mdp, &qp, &r, &expert, &d_pi, &proximal, &cfg, &mut sq, &mut sr,
            ) - dual_loss(
                &mdp, &qm, &r, &expert, &d_pi, &proximal, &cfg, &mut sq, &mut sr,
            )) / (2.0 * h);
            let (mut rp, mut rm) = (r.clone(), r.clone());
            rp[i] += h;
            rm[i] -= h;
            let fdr = (dual_loss(
                &mdp, &q, &rp, &expert, &d_pi, &proximal, &cfg, &mut sq, &mut sr,
            ) - dual_loss(
                &mdp, &q, &rm, &expert, &d_pi, &proximal, &cfg, &mut sq, &mut sr,
            )) / (2.0 * h);
            assert!((fd - gq[i]).abs() < 1e-7, "q[{i}]: fd {fd} vs {}", gq[i]);
            assert!((fdr - gr[i]).abs() < 1e-7, "r[{i}]: fd {fdr} vs {}", gr[i]);
        }
    }
}
