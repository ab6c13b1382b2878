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
use crate::continuous::actor::{actor_step, normals_into, Prior};
use crate::continuous::critic::{action_gradient_penalty, critic_input};
use crate::continuous::nets::{Minibatch, Nets, Work};
use crate::continuous::policy::nn;
use crate::error::{ImitationError, Result};
use gprl_nn::polyak_update;
use gprl_rl::sac::losses::{critic_loss, soft_target, SoftTerms};
use rand::Rng;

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

/// One CSIL step on `mb`; the noise of the two policy draws comes from `rng`. Nothing is
/// allocated once `ws` is warm.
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
    {
        let rp = nets.reward_policy.as_mut().ok_or_else(missing)?;
        coherent_reward(
            rp,
            &mb.obs,
            &mb.actions,
            n,
            cfg.negative,
            &mut ws.prior,
            &mut ws.s.r,
        )?;
        let (lr_, er, kl) = refine_loss(&ws.s.r, ne, cfg.negative, cfg.kl_scale, &mut ws.s.dr);
        st.reward = lr_;
        st.expert_reward = er;
        st.kl = kl;
        let g = ws.rgrads.get_or_insert_with(|| rp.zero_grads());
        refine_grads(rp, &mut ws.prior, &ws.s.dr, g)?;
        for (p, gi) in rp.trunk.params.iter_mut().zip(&g.trunk) {
            *p -= cfg.reward_lr * gi;
        }
        for (p, gi) in rp.head.params.iter_mut().zip(&g.head) {
            *p -= cfg.reward_lr * gi;
        }
    }
    let Nets {
        policy,
        policy_adam,
        critic,
        critic_target,
        critic_adam,
        bc_policy,
        ..
    } = nets;
    let bc = bc_policy.as_ref().ok_or_else(missing)?;
    // 2. the soft target.
    normals_into(rng, n * ad, &mut ws.s.noise);
    policy.sample(&mb.next_obs, n, &ws.s.noise, &mut ws.pass2)?;
    bc.log_prob(&mb.next_obs, &ws.pass2.sample.actions, n, &mut ws.prior)?;
    critic_input(&mb.next_obs, &ws.pass2.sample.actions, od, ad, &mut ws.x);
    let qn = critic_target
        .forward(&ws.x, n, &mut ws.cache2)
        .map_err(nn)?;
    ws.s.qn.clear();
    ws.s.qn.extend_from_slice(qn);
    let max_v = if cfg.negative {
        0.0
    } else {
        MAX_REWARD as f32 / (1.0 - cfg.gamma)
    };
    soft_target(
        &ws.s.r,
        &mb.dones,
        cfg.gamma,
        &ws.s.qn,
        &ws.pass2.sample.log_prob,
        Some(&ws.prior.log_prob),
        cfg.ent_coef,
        &Clip(max_v),
        &mut ws.s.y,
    );
    // 3. the critic.
    critic_input(&mb.obs, &mb.actions, od, ad, &mut ws.x);
    let q = critic.forward(&ws.x, n, &mut ws.cache).map_err(nn)?;
    ws.s.q1.resize_with(1, Vec::new);
    ws.s.q1[0].clear();
    ws.s.q1[0].extend_from_slice(q);
    ws.s.dq1.resize_with(1, Vec::new);
    // SAC's ½ mean; the reference's loss is the mean: twice it, and twice the gradient.
    st.td = 2.0 * critic_loss(&ws.s.q1, &ws.s.y, &mut ws.s.dq1);
    ws.s.dq1[0].iter_mut().for_each(|g| *g *= 2.0);
    ws.cgrad.resize(critic.num_params(), 0.0);
    critic
        .backward(&mut ws.cache, &ws.s.dq1[0], &mut ws.cgrad)
        .map_err(nn)?;
    st.penalty = action_gradient_penalty(
        critic,
        &mb.obs[..ne * od],
        &mb.actions[..ne * ad],
        od,
        ad,
        cfg.grad_penalty,
        &mut ws.penalty,
        &mut ws.cgrad,
    )?;
    critic_adam
        .step(&mut critic.params, &ws.cgrad)
        .map_err(nn)?;
    polyak_update(&mut critic_target.params, &critic.params, cfg.tau).map_err(nn)?;
    // 4. the actor against the updated critic.
    st.actor = actor_step(
        policy,
        policy_adam,
        critic,
        Prior::Policy(bc),
        &mb.obs,
        n,
        cfg.ent_coef,
        ws,
        rng,
    )?;
    if !(st.td.is_finite() && st.actor.is_finite() && st.reward.is_finite()) {
        return Err(ImitationError::Network(format!("CSIL diverged: {st:?}")));
    }
    Ok(st)
}
