//! One online IQ-Learn step (Garg et al. 2021, "IQ-Learn: inverse soft-Q learning for
//! imitation", Eq. 10 with the χ² divergence; the CSIL reference's `InverseSoftQConfig`, which
//! follows `IQ-Learn/iq_learn/iq.py`):
//!
//! * `V(s) = Q(s, ã) − β (log π(ã|s) − log p(ã))`, `ã ~ π(·|s)`, `p` uniform on `[−1, 1]^d`;
//! * the implicit reward `r(s, a, s') = Q(s, a) − γ (1 − done) V(s')`;
//! * critic loss `−mean_E φ(r) + (1 − γ) mean_E V(s) + ½ mean_O r²`, `φ(x) = x − x²/2` (χ²),
//!   gradients through every `Q` (the policy's draws held fixed), no target network;
//! * actor loss `mean [β (log π(ã|s) − log p) − Q(s, ã)]` over all rows (SAC's with a uniform
//!   prior), with the updated critic.

use crate::continuous::actor::{actor_step, normals_into, Prior};
use crate::continuous::critic::critic_input;
use crate::continuous::nets::{Minibatch, Nets, Work};
use crate::continuous::policy::nn;
use crate::error::{ImitationError, Result};
use rand::Rng;

/// The losses of a step.
#[derive(Clone, Copy, Debug, Default)]
pub struct IqStats {
    /// The inverse soft-Q objective.
    pub critic: f32,
    /// Mean implicit expert reward.
    pub expert_reward: f32,
    /// The actor loss.
    pub actor: f32,
}

/// One IQ-Learn step on `mb` (γ, β); nothing is allocated once `ws` is warm.
pub fn iqlearn_step<R: Rng + ?Sized>(
    nets: &mut Nets,
    mb: &Minibatch,
    gamma: f32,
    beta: f32,
    ws: &mut Work,
    rng: &mut R,
) -> Result<IqStats> {
    let n = mb.len();
    let (od, ad) = (nets.policy.obs_dim(), nets.policy.act_dim());
    let ne = mb.n_demo;
    let no = n - ne;
    let log_p = -(ad as f32) * std::f32::consts::LN_2;
    let mut st = IqStats::default();
    let Nets {
        policy,
        policy_adam,
        critic,
        critic_adam,
        ..
    } = nets;
    // V(s') on all rows, V(s) on the demonstration rows (draws fixed).
    normals_into(rng, n * ad, &mut ws.s.noise);
    policy.sample(&mb.next_obs, n, &ws.s.noise, &mut ws.pass2)?;
    critic_input(&mb.next_obs, &ws.pass2.sample.actions, od, ad, &mut ws.x);
    let qn = critic.forward(&ws.x, n, &mut ws.cache2).map_err(nn)?;
    ws.s.vn.clear();
    ws.s.vn.extend(
        qn.iter()
            .zip(&ws.pass2.sample.log_prob)
            .map(|(q, lp)| q - beta * (lp - log_p)),
    );
    normals_into(rng, ne * ad, &mut ws.s.noise);
    policy.sample(&mb.obs[..ne * od], ne, &ws.s.noise, &mut ws.pass)?;
    critic_input(
        &mb.obs[..ne * od],
        &ws.pass.sample.actions,
        od,
        ad,
        &mut ws.x,
    );
    let q0 = critic.forward(&ws.x, ne, &mut ws.cache3).map_err(nn)?;
    let v0: f32 = q0
        .iter()
        .zip(&ws.pass.sample.log_prob)
        .map(|(q, lp)| q - beta * (lp - log_p))
        .sum::<f32>()
        / ne.max(1) as f32;
    critic_input(&mb.obs, &mb.actions, od, ad, &mut ws.x);
    let q = critic.forward(&ws.x, n, &mut ws.cache).map_err(nn)?;
    ws.s.dq.clear();
    ws.s.dq.resize(n, 0.0);
    ws.s.dqn.clear();
    ws.s.dqn.resize(n, 0.0);
    let (mut phi, mut reg, mut er) = (0.0f32, 0.0f32, 0.0f32);
    for (b, &qb) in q.iter().enumerate().take(n) {
        let disc = gamma * (1.0 - mb.dones[b]);
        let r = qb - disc * ws.s.vn[b];
        let dr = if b < ne {
            phi += r - 0.5 * r * r;
            er += r;
            -(1.0 - r) / ne as f32
        } else {
            reg += 0.5 * r * r;
            r / no.max(1) as f32
        };
        ws.s.dq[b] = dr;
        ws.s.dqn[b] = -disc * dr;
    }
    st.critic = -phi / ne as f32 + (1.0 - gamma) * v0 + reg / no.max(1) as f32;
    st.expert_reward = er / ne as f32;
    let np = critic.num_params();
    ws.cgrad.resize(np, 0.0);
    ws.cgrad2.resize(np, 0.0);
    critic
        .backward(&mut ws.cache, &ws.s.dq, &mut ws.cgrad)
        .map_err(nn)?;
    critic
        .backward(&mut ws.cache2, &ws.s.dqn, &mut ws.cgrad2)
        .map_err(nn)?;
    for (a, b) in ws.cgrad.iter_mut().zip(&ws.cgrad2) {
        *a += *b;
    }
    ws.s.dv0.clear();
    ws.s.dv0.resize(ne, (1.0 - gamma) / ne as f32);
    critic
        .backward(&mut ws.cache3, &ws.s.dv0, &mut ws.cgrad2)
        .map_err(nn)?;
    for (a, b) in ws.cgrad.iter_mut().zip(&ws.cgrad2) {
        *a += *b;
    }
    critic_adam
        .step(&mut critic.params, &ws.cgrad)
        .map_err(nn)?;
    // The actor, against the updated critic, with the uniform prior.
    st.actor = actor_step(
        policy,
        policy_adam,
        critic,
        Prior::Constant(log_p),
        &mb.obs,
        n,
        beta,
        ws,
        rng,
    )?;
    if !(st.critic.is_finite() && st.actor.is_finite()) {
        return Err(ImitationError::Network(format!(
            "IQ-Learn diverged: {st:?}"
        )));
    }
    Ok(st)
}
