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
//!
//! The discriminator is `float32` in the notebook (its initial weights come from a `float32`
//! array, and JAX keeps the dtype through the sigmoid, the reward, the gradient and the update),
//! so by default it is `f32` here too ([`GailConfig::float32_discriminator`]); everything else,
//! the soft policy iteration on its reward included, is `f64`.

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
    /// Keep the discriminator in `f32`, as the notebook does (true): its initial weights are
    /// `1. − (counts > 0).astype(np.float32)`, and JAX keeps `float32` through the sigmoid, the
    /// reward, the gradient and the update. `false` runs it in `f64`.
    pub float32_discriminator: bool,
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
            float32_discriminator: true,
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
/// its gradient, in `f64`.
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

/// The same loss and gradient with the discriminator in `f32`, operation for operation as JAX
/// evaluates the notebook's `discrimator_loss` and its `jax.value_and_grad` on `float32`
/// weights: `σ(w) = 1 / (1 + exp(−w))`; the constants `EPS + 1.` and `EPS` rounded to `f32`; the
/// logarithms in `f32`, widened to `f64` to be weighted by the (`f64`) distributions and summed;
/// the backward pass in `f32` (`ct · (σ (1 − σ))`, the cotangents `f32(d_E)` and `f32(d_π)`).
pub fn discriminator_loss_f32(w: &[f32], expert: &[f64], policy: &[f64], grad: &mut [f32]) -> f64 {
    let (eps, one_eps) = (EPS as f32, (EPS + 1.0) as f32);
    let mut loss = 0.0;
    for (((w, e), p), g) in w.iter().zip(expert).zip(policy).zip(grad.iter_mut()) {
        let s = sigmoid_f32(*w);
        loss += f64::from((one_eps - s).ln()) * e + f64::from((eps + s).ln()) * p;
        let ct = -((*e as f32) / (one_eps - s)) + (*p as f32) / (eps + s);
        *g = ct * (s * (1.0 - s));
    }
    loss
}

fn sigmoid_f32(x: f32) -> f32 {
    1.0 / (1.0 + (-x).exp())
}

/// The discriminator's weights: `f32` as in the notebook, or `f64`.
enum Weights {
    F32(Vec<f32>),
    F64(Vec<f64>),
}

impl Weights {
    /// `log(EPS + σ(w))`, the reward (computed in the weights' precision).
    fn reward(&self) -> Vec<f64> {
        match self {
            Weights::F32(w) => w
                .iter()
                .map(|w| f64::from(((EPS as f32) + sigmoid_f32(*w)).ln()))
                .collect(),
            Weights::F64(w) => w.iter().map(|w| (EPS + sigmoid(*w)).ln()).collect(),
        }
    }

    /// One gradient step of size `lr`; the loss before it.
    fn step(&mut self, expert: &[f64], policy: &[f64], lr: f64) -> f64 {
        match self {
            Weights::F32(w) => {
                let mut g = vec![0.0; w.len()];
                let loss = discriminator_loss_f32(w, expert, policy, &mut g);
                let lr = lr as f32;
                w.iter_mut().zip(&g).for_each(|(w, g)| *w -= lr * g);
                loss
            }
            Weights::F64(w) => {
                let mut g = vec![0.0; w.len()];
                let loss = discriminator_loss(w, expert, policy, &mut g);
                w.iter_mut().zip(&g).for_each(|(w, g)| *w -= lr * g);
                loss
            }
        }
    }
}

/// GAIL from the demonstration counts.
pub fn gail(mdp: &Mdp, counts: &[f64], prior: &[f64], cfg: &GailConfig) -> Result<Gail> {
    cfg.validate()?;
    check_len("counts [S, A]", counts, mdp.n_pairs())?;
    let total: f64 = counts.iter().sum();
    let expert: Vec<f64> = counts.iter().map(|c| c / total).collect();
    let init = counts
        .iter()
        .map(|c| 1.0 - if *c > 0.0 { 1.0 } else { 0.0 });
    let mut w = if cfg.float32_discriminator {
        Weights::F32(init.map(|x| x as f32).collect())
    } else {
        Weights::F64(init.collect())
    };
    let spi = SoftPolicyIteration::new(prior, cfg.alpha).iters(cfg.spi_iters);
    let mut reward = w.reward();
    let mut losses = Vec::with_capacity(cfg.iters);
    for _ in 0..cfg.iters {
        reward = w.reward();
        let sol = spi.run(mdp, &reward)?;
        let rho = stationary_distribution(mdp, &sol.policy, cfg.rho_iters, NOTEBOOK_TOL)?;
        let occupancy = state_action_distribution(&rho.distribution, &sol.policy, mdp.n_actions());
        let mut loss = f64::NAN;
        for _ in 0..cfg.classifier_iters {
            loss = w.step(&expert, &occupancy, cfg.lr);
        }
        losses.push(loss);
    }
    let solution = spi.run(mdp, &reward)?;
    Ok(Gail {
        solution,
        reward: w.reward(),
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
        // The f32 version is the same gradient to f32 precision.
        let w32 = w.map(|x| x as f32);
        let mut g32 = [0.0_f32; 4];
        let loss32 = discriminator_loss_f32(&w32, &e, &p, &mut g32);
        let loss = discriminator_loss(&w, &e, &p, &mut g);
        assert!(
            (loss32 - loss).abs() < 1e-6 * loss.abs(),
            "{loss32} vs {loss}"
        );
        for i in 0..4 {
            let d = (f64::from(g32[i]) - g[i]).abs();
            assert!(d < 1e-6 * (1.0 + g[i].abs()), "{i}: {} vs {}", g32[i], g[i]);
        }
    }
}
