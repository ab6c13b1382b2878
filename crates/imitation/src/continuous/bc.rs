//! Behaviour cloning with the reference's "faithful" loss (`sil/pretraining.py`,
//! `faithful_loss`): `MSE(tanh(μ), a)` trains the mean (and everything under it), and the
//! negative log-likelihood under the "cut" distribution — mean and features stop-gradiented —
//! trains the heteroscedastic std's factors `L` only:
//!
//! `loss = mean_{b,j} (tanh μ_bj − a_bj)² − mean_b log π_cut(a_b | s_b)`.
//!
//! Adam, minibatches drawn uniformly with replacement from the demonstrations (reference:
//! 25 k steps, lr 1e-3, batch 256).

use super::policy::{PolicyGrads, PolicyPass, StationaryPolicy};
use crate::demos::DemoTransitions;
use crate::error::{ImitationError, Result};
use gprl_nn::{Adam, Float};
use rand::Rng;

/// The faithful loss on one minibatch: returns `(mse, nll)` and writes the loss's gradient into
/// `grads` (overwritten).
pub fn faithful_loss<T: Float>(
    policy: &StationaryPolicy<T>,
    obs: &[T],
    actions: &[T],
    batch: usize,
    pass: &mut PolicyPass<T>,
    grads: &mut PolicyGrads<T>,
) -> Result<(T, T)> {
    policy.log_prob(obs, actions, batch, pass)?;
    let d = policy.act_dim();
    let n = T::from_usize(batch * d);
    let bt = T::from_usize(batch);
    let two = T::from_f64(2.0);
    let mut mse = T::ZERO;
    let mut d_mean = Vec::with_capacity(batch * d);
    for (m, a) in pass.head.mean.iter().zip(actions) {
        let t = m.tanh();
        let e = t - *a;
        mse += e * e;
        d_mean.push(two * e * (T::ONE - t * t) / n);
    }
    let mut nll = T::ZERO;
    for lp in &pass.log_prob {
        nll -= *lp;
    }
    // The NLL's gradient reaches σ only (μ is stop-gradiented inside it).
    let d_std: Vec<T> = pass.dlp_dstd.iter().map(|g| -*g / bt).collect();
    policy.backward(pass, &d_mean, &d_std, false, grads)?;
    Ok((mse / n, nll / bt))
}

/// Settings of BC pretraining.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BcConfig {
    /// Gradient steps (reference 25 000).
    pub steps: usize,
    /// Adam learning rate (reference 1e-3).
    pub learning_rate: f64,
    /// Minibatch (reference 256).
    pub batch_size: usize,
}

impl Default for BcConfig {
    fn default() -> Self {
        Self {
            steps: 10_000,
            learning_rate: 1e-3,
            batch_size: 256,
        }
    }
}

/// Minibatch rows `idx` of `src` (`[n, w]`).
pub(crate) fn gather(src: &[f32], w: usize, idx: &[usize], out: &mut Vec<f32>) {
    out.clear();
    for &i in idx {
        out.extend_from_slice(&src[i * w..(i + 1) * w]);
    }
}

/// Train `policy` on the demonstrations with the faithful loss; returns the last step's
/// `(mse, nll)`.
pub fn train_bc<R: Rng + ?Sized>(
    policy: &mut StationaryPolicy<f32>,
    demos: &DemoTransitions,
    cfg: &BcConfig,
    rng: &mut R,
) -> Result<(f32, f32)> {
    if demos.is_empty() {
        return Err(ImitationError::InvalidConfig {
            field: "demonstrations",
            value: "0 transitions".into(),
            reason: "BC needs at least one transition",
        });
    }
    let lr = cfg.learning_rate as f32;
    let mut adam_t = Adam::new(policy.trunk.num_params(), lr);
    let mut adam_h = Adam::new(policy.head.num_params(), lr);
    let mut pass = PolicyPass::default();
    let mut grads = policy.zero_grads();
    let (mut o, mut a) = (Vec::new(), Vec::new());
    let mut last = (f32::NAN, f32::NAN);
    let n = demos.len();
    for _ in 0..cfg.steps {
        let idx: Vec<usize> = (0..cfg.batch_size)
            .map(|_| rng.random_range(0..n))
            .collect();
        gather(&demos.obs, demos.obs_dim, &idx, &mut o);
        gather(&demos.actions, demos.action_dim, &idx, &mut a);
        last = faithful_loss(policy, &o, &a, idx.len(), &mut pass, &mut grads)?;
        adam_t
            .step(&mut policy.trunk.params, &grads.trunk)
            .map_err(super::policy::nn)?;
        adam_h
            .step(&mut policy.head.params, &grads.head)
            .map_err(super::policy::nn)?;
    }
    if !(last.0.is_finite() && last.1.is_finite()) {
        return Err(ImitationError::Network(format!(
            "BC diverged: mse {}, nll {}",
            last.0, last.1
        )));
    }
    Ok(last)
}
