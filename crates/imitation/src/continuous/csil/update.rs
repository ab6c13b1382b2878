//! One online CSIL gradient step (reference `sil/learning.py`, `update_step`, with
//! `CoherentConfig`'s critic loss), on a minibatch of demonstration and online rows, built on
//! SAC's losses ([`gprl_rl::sac::losses`]: the soft target with a log prior and a future-value
//! transform, the critic's squared error, the actor loss with a log prior):
//!
//! 1. rewards `r = α (log π_R(a|s) − log p)` on every row (stop-gradiented for the critic) and
//!    one SGD step of `π_R` on the refinement loss ([`super::reward`]);
//! 2. `a' ~ π(·|s')`, `V̄(s') = Q̄(s', a') − β (log π(a'|s') − log π_BC(a'|s'))` (β = 0.01 fixed),
//!    clipped above at `MAX_REWARD / (1 − γ)` (0 for the negative reward), `y = r + γ (1 − done) V̄`;
//! 3. critic loss `mean (Q(s, a) − y)² + λ √(mean_E ‖∂Q/∂a‖²)`, Adam; Polyak τ;
//! 4. actor loss `mean [β (log π(ã|s) − log π_BC(ã|s)) − Q(s, ã)]` over all rows, `ã ~ π(·|s)`
//!    reparameterised, with the **updated** critic, Adam.

use super::reward::{coherent_reward, refine_grads, refine_loss, MAX_REWARD};
use crate::continuous::critic::{action_gradient_penalty, critic_input};
use crate::continuous::nets::{Minibatch, Nets, Work};
use crate::continuous::policy::nn;
use crate::error::{ImitationError, Result};
use gprl_nn::polyak_update;
use gprl_rl::sac::losses::{actor_loss, critic_loss, soft_target, SoftTerms};
use rand::Rng;
use rand_distr::StandardNormal;

/// The future-value clip of CSIL as SAC's [`SoftTerms::future_value`].
struct Clip(f32);
impl SoftTerms for Clip {
    fn future_value(&self, v: f32) -> f32 {
        v.min(self.0)
    }
}

/// Settings of a step.
#[derive(Clone, Copy, Debug)]
pub struct StepConfig {
    /// γ.
    pub gamma: f32,
    /// τ.
    pub tau: f32,
    /// β (fixed entropy coefficient).
    pub ent_coef: f32,
    /// Reward SGD learning rate.
    pub reward_lr: f32,
    /// Negative reward variant.
    pub negative: bool,
    /// λ of the action-gradient penalty.
    pub grad_penalty: f32,
    /// κ of the KL estimate.
    pub kl_scale: f32,
}

/// The losses of a step.
#[derive(Clone, Copy, Debug, Default)]
pub struct CsilStats {
    /// Critic squared TD error.
    pub td: f32,
    /// `√(mean ‖∂Q/∂a‖²)` on the demonstrations.
    pub penalty: f32,
    /// Actor loss.
    pub actor: f32,
    /// Reward refinement loss.
    pub reward: f32,
    /// Mean expert reward.
    pub expert_reward: f32,
    /// KL estimate of the online rewards.
    pub kl: f32,
}

pub(crate) fn normals<R: Rng + ?Sized>(rng: &mut R, n: usize) -> Vec<f32> {
    (0..n)
        .map(|_| rng.sample::<f32, _>(StandardNormal))
        .collect()
}

/// One CSIL step on `mb`; the noise of the two policy draws comes from `rng`.
pub fn csil_step<R: Rng + ?Sized>(
    nets: &mut Nets,
    mb: &Minibatch,
    cfg: &StepConfig,
    ws: &mut Work,
    rng: &mut R,
) -> Result<CsilStats> {
    let n = mb.len();
    let od = nets.policy.obs_dim();
    let ad = nets.policy.act_dim();
    let ne = mb.n_demo;
    let missing =
        || ImitationError::Network("CSIL needs π_BC and the reward policy (pretrain first)".into());
    let mut st = CsilStats::default();
    // 1. rewards and the reward refinement.
    let mut r = Vec::new();
    {
        let rp = nets.reward_policy.as_mut().ok_or_else(missing)?;
        coherent_reward(
            rp,
            &mb.obs,
            &mb.actions,
            n,
            cfg.negative,
            &mut ws.prior,
            &mut r,
        )?;
        let mut dr = Vec::new();
        let (lr_, er, kl) = refine_loss(&r, ne, cfg.negative, cfg.kl_scale, &mut dr);
        st.reward = lr_;
        st.expert_reward = er;
        st.kl = kl;
        let g = ws.rgrads.get_or_insert_with(|| rp.zero_grads());
        refine_grads(rp, &mut ws.prior, &dr, g)?;
        for (p, gi) in rp.trunk.params.iter_mut().zip(&g.trunk) {
            *p -= cfg.reward_lr * gi;
        }
        for (p, gi) in rp.head.params.iter_mut().zip(&g.head) {
            *p -= cfg.reward_lr * gi;
        }
    }
    let bc = nets.bc_policy.as_ref().ok_or_else(missing)?;
    // 2. the soft target.
    let noise = normals(rng, n * ad);
    nets.policy.sample(&mb.next_obs, n, &noise, &mut ws.pass2)?;
    bc.log_prob(&mb.next_obs, &ws.pass2.sample.actions, n, &mut ws.prior)?;
    critic_input(&mb.next_obs, &ws.pass2.sample.actions, od, ad, &mut ws.x);
    let qn = nets
        .critic_target
        .forward(&ws.x, n, &mut ws.cache2)
        .map_err(nn)?
        .to_vec();
    let max_v = if cfg.negative {
        0.0
    } else {
        MAX_REWARD as f32 / (1.0 - cfg.gamma)
    };
    let mut y = Vec::new();
    soft_target(
        &r,
        &mb.dones,
        cfg.gamma,
        &qn,
        &ws.pass2.sample.log_prob,
        Some(&ws.prior.log_prob),
        cfg.ent_coef,
        &Clip(max_v),
        &mut y,
    );
    // 3. the critic.
    critic_input(&mb.obs, &mb.actions, od, ad, &mut ws.x);
    let q = nets
        .critic
        .forward(&ws.x, n, &mut ws.cache)
        .map_err(nn)?
        .to_vec();
    let mut dq = vec![Vec::new()];
    // SAC's ½ mean; the reference's loss is the mean: twice it, and twice the gradient.
    st.td = 2.0 * critic_loss(&[q], &y, &mut dq);
    dq[0].iter_mut().for_each(|g| *g *= 2.0);
    ws.cgrad.resize(nets.critic.num_params(), 0.0);
    nets.critic
        .backward(&mut ws.cache, &dq[0], &mut ws.cgrad)
        .map_err(nn)?;
    st.penalty = action_gradient_penalty(
        &nets.critic,
        &mb.obs[..ne * od],
        &mb.actions[..ne * ad],
        od,
        ad,
        cfg.grad_penalty,
        &mut ws.penalty,
        &mut ws.cgrad,
    )?;
    nets.critic_adam
        .step(&mut nets.critic.params, &ws.cgrad)
        .map_err(nn)?;
    polyak_update(&mut nets.critic_target.params, &nets.critic.params, cfg.tau).map_err(nn)?;
    // 4. the actor against the updated critic.
    let noise = normals(rng, n * ad);
    nets.policy.sample(&mb.obs, n, &noise, &mut ws.pass)?;
    bc.log_prob(&mb.obs, &ws.pass.sample.actions, n, &mut ws.prior)?;
    critic_input(&mb.obs, &ws.pass.sample.actions, od, ad, &mut ws.x);
    let qa = nets
        .critic
        .forward(&ws.x, n, &mut ws.cache3)
        .map_err(nn)?
        .to_vec();
    let (mut d_logp, mut d_minq) = (Vec::new(), Vec::new());
    st.actor = actor_loss(
        cfg.ent_coef,
        &ws.pass.sample.log_prob,
        Some(&ws.prior.log_prob),
        &qa,
        &mut d_logp,
        &mut d_minq,
    );
    let mut gin = vec![0.0f32; n * (od + ad)];
    nets.critic
        .input_gradient(&mut ws.cache3, &d_minq, &mut gin)
        .map_err(nn)?;
    let c = cfg.ent_coef / n as f32;
    let mut d_action = Vec::with_capacity(n * ad);
    for b in 0..n {
        for j in 0..ad {
            d_action.push(gin[b * (od + ad) + od + j] - c * ws.prior.dlp_daction[b * ad + j]);
        }
    }
    let g = ws.grads.get_or_insert_with(|| nets.policy.zero_grads());
    nets.policy
        .sample_backward(&mut ws.pass, &d_action, &d_logp, g)?;
    nets.policy_adam.step(&mut nets.policy, g)?;
    if !(st.td.is_finite() && st.actor.is_finite() && st.reward.is_finite()) {
        return Err(ImitationError::Network(format!("CSIL diverged: {st:?}")));
    }
    Ok(st)
}
