//! The actor step shared by CSIL and IQ-Learn: SAC's actor loss with a log prior,
//! `mean [β (log π(ã|s) − log p(ã|s)) − Q(s, ã)]`, `ã ~ π(·|s)` reparameterised, through the
//! critic's input gradient and the policy's reverse pass, then Adam. The methods differ only in
//! the prior: CSIL's π_BC (whose action gradient enters the reparameterised path) and
//! IQ-Learn's uniform density on `[−1, 1]^d` (a constant).

use super::critic::critic_input;
use super::nets::{PolicyAdam, Work};
use super::policy::{nn, StationaryPolicy};
use crate::error::Result;
use gprl_nn::Mlp;
use gprl_rl::sac::losses::actor_loss;
use rand::Rng;
use rand_distr::StandardNormal;

/// The prior `p` of the actor's KL term.
pub(crate) enum Prior<'a> {
    /// A fixed policy (CSIL's π_BC): its log-density and action gradient at the draws.
    Policy(&'a StationaryPolicy),
    /// A constant log-density (IQ-Learn's uniform prior).
    Constant(f32),
}

/// `n` standard normal draws into `out` (cleared first).
pub(crate) fn normals_into<R: Rng + ?Sized>(rng: &mut R, n: usize, out: &mut Vec<f32>) {
    out.clear();
    out.extend((0..n).map(|_| rng.sample::<f32, _>(StandardNormal)));
}

/// One actor step on the `n` states `obs` against `critic` (module docs); returns the loss.
/// The draws' noise comes from `rng`; nothing is allocated once `ws` is warm.
#[allow(clippy::too_many_arguments)]
pub(crate) fn actor_step<R: Rng + ?Sized>(
    policy: &mut StationaryPolicy,
    adam: &mut PolicyAdam,
    critic: &Mlp,
    prior: Prior<'_>,
    obs: &[f32],
    n: usize,
    beta: f32,
    ws: &mut Work,
    rng: &mut R,
) -> Result<f32> {
    let (od, ad) = (policy.obs_dim(), policy.act_dim());
    normals_into(rng, n * ad, &mut ws.s.noise);
    policy.sample(obs, n, &ws.s.noise, &mut ws.pass)?;
    let with_gradient = match prior {
        Prior::Policy(p) => {
            p.log_prob(obs, &ws.pass.sample.actions, n, &mut ws.prior)?;
            ws.s.prior_lp.clear();
            ws.s.prior_lp.extend_from_slice(&ws.prior.log_prob);
            true
        }
        Prior::Constant(lp) => {
            ws.s.prior_lp.clear();
            ws.s.prior_lp.resize(n, lp);
            false
        }
    };
    critic_input(obs, &ws.pass.sample.actions, od, ad, &mut ws.x);
    let q = critic.forward(&ws.x, n, &mut ws.cache3).map_err(nn)?;
    ws.s.qa.clear();
    ws.s.qa.extend_from_slice(q);
    let loss = actor_loss(
        beta,
        &ws.pass.sample.log_prob,
        Some(&ws.s.prior_lp),
        &ws.s.qa,
        &mut ws.s.d_logp,
        &mut ws.s.d_minq,
    );
    ws.s.gin.clear();
    ws.s.gin.resize(n * (od + ad), 0.0);
    critic
        .input_gradient(&mut ws.cache3, &ws.s.d_minq, &mut ws.s.gin)
        .map_err(nn)?;
    // d loss / d ã: the critic's path, and for a policy prior its own (−β/n ∂ log p/∂ã).
    let c = beta / n as f32;
    ws.s.d_action.clear();
    for b in 0..n {
        for j in 0..ad {
            let g = ws.s.gin[b * (od + ad) + od + j];
            ws.s.d_action.push(if with_gradient {
                g - c * ws.prior.dlp_daction[b * ad + j]
            } else {
                g
            });
        }
    }
    let g = ws.grads.get_or_insert_with(|| policy.zero_grads());
    policy.sample_backward(&mut ws.pass, &ws.s.d_action, &ws.s.d_logp, g)?;
    adam.step(policy, g)?;
    Ok(loss)
}
