//! The coherent reward and its online refinement (reference `sil/networks.py` reward
//! architectures `pos_csil` / `neg_csil`, `sil/config.py` `CoherentConfig`).
//!
//! `r(s, a) = α (log π_R(a|s) − log p(a))`, `α = 1/d`, `p` uniform on `[−1, 1]^d` (`log p =
//! −d ln 2`), `π_R` a copy of π_BC; the negative variant for minimum-time tasks subtracts
//! `MAX_REWARD` (= `α · d · MAX_REWARD`, the notes' "− d · MAX_REWARD" inside the log ratio), so
//! every reward is ≤ 0. The refinement loss (a gradient on `π_R` only; the critic sees the reward
//! stop-gradiented):
//!
//! `L_R = −mean_E r + κ · mean_O (e^{−max(x, −5)} − 1 + x)`, `x = r_O (+ MAX_REWARD if negative)`,
//!
//! the "− mean expert reward" (maximum likelihood on the demonstrations) and the non-negative
//! KL estimator of the online rewards (Schulman's `k3`, floored at −5 inside the exponential).

use crate::continuous::policy::{PolicyGrads, PolicyPass, StationaryPolicy};
use crate::error::Result;

/// `MAX_REWARD = −½ ln(MIN_VAR) + ln 2 ≈ 6.45` (reference `sil/config.py`).
pub const MAX_REWARD: f64 = 6.450_785_020_090_057;

/// The coherent reward's scale `α = 1 / d`.
pub fn reward_alpha(d: usize) -> f32 {
    1.0 / d as f32
}

/// Rewards of the rows of `obs`/`actions` (`[n]` into `out`), from `π_R`'s likelihood; the pass
/// keeps the likelihood's derivatives for [`refine_grads`].
pub fn coherent_reward(
    reward_policy: &StationaryPolicy,
    obs: &[f32],
    actions: &[f32],
    n: usize,
    negative: bool,
    pass: &mut PolicyPass,
    out: &mut Vec<f32>,
) -> Result<()> {
    reward_policy.log_prob(obs, actions, n, pass)?;
    let d = reward_policy.act_dim();
    let alpha = reward_alpha(d);
    let log_p = -(d as f32) * std::f32::consts::LN_2;
    let shift = if negative { MAX_REWARD as f32 } else { 0.0 };
    out.clear();
    out.extend(pass.log_prob.iter().map(|lp| alpha * (lp - log_p) - shift));
    Ok(())
}

/// `L_R` on rewards `r` whose first `n_demo` rows are demonstrations; returns `(L_R, mean expert
/// reward, KL estimate)` and writes `∂L_R/∂r` into `dr`.
pub fn refine_loss(
    r: &[f32],
    n_demo: usize,
    negative: bool,
    kl_scale: f32,
    dr: &mut Vec<f32>,
) -> (f32, f32, f32) {
    let ne = n_demo.max(1) as f32;
    let no = (r.len() - n_demo).max(1) as f32;
    let shift = if negative { MAX_REWARD as f32 } else { 0.0 };
    dr.clear();
    let (mut er, mut kl) = (0.0f32, 0.0f32);
    for (b, &rb) in r.iter().enumerate() {
        if b < n_demo {
            er += rb;
            dr.push(-1.0 / ne);
        } else {
            let x = rb + shift;
            let xs = x.max(-5.0);
            kl += (-xs).exp() - 1.0 + x;
            let dexp = if x > -5.0 { -(-xs).exp() } else { 0.0 };
            dr.push(kl_scale * (dexp + 1.0) / no);
        }
    }
    let (er, kl) = (er / ne, kl / no);
    (-er + kl_scale * kl, er, kl)
}

/// The parameter gradient of `L_R` through `π_R` (after [`coherent_reward`] on the same pass):
/// `∂L_R/∂θ = Σ_b ∂L_R/∂r_b · α ∂ log π_R(a_b|s_b)/∂θ`.
pub fn refine_grads(
    reward_policy: &StationaryPolicy,
    pass: &mut PolicyPass,
    dr: &[f32],
    grads: &mut PolicyGrads,
) -> Result<()> {
    let alpha = reward_alpha(reward_policy.act_dim());
    let w: Vec<f32> = dr.iter().map(|g| alpha * g).collect();
    reward_policy.log_prob_backward(pass, &w, grads)
}
