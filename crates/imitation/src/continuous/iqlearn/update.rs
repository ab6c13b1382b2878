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

use crate::continuous::critic::critic_input;
use crate::continuous::csil::update::normals;
use crate::continuous::nets::{Minibatch, Nets, Work};
use crate::continuous::policy::nn;
use crate::error::{ImitationError, Result};
use gprl_rl::sac::losses::actor_loss;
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

/// One IQ-Learn step on `mb` (γ, β).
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
    // V(s') on all rows, V(s) on the demonstration rows (draws fixed).
    let noise = normals(rng, n * ad);
    nets.policy.sample(&mb.next_obs, n, &noise, &mut ws.pass2)?;
    critic_input(&mb.next_obs, &ws.pass2.sample.actions, od, ad, &mut ws.x);
    let qn = nets
        .critic
        .forward(&ws.x, n, &mut ws.cache2)
        .map_err(nn)?
        .to_vec();
    let vn: Vec<f32> = qn
        .iter()
        .zip(&ws.pass2.sample.log_prob)
        .map(|(q, lp)| q - beta * (lp - log_p))
        .collect();
    let noise = normals(rng, ne * ad);
    nets.policy
        .sample(&mb.obs[..ne * od], ne, &noise, &mut ws.pass)?;
    critic_input(
        &mb.obs[..ne * od],
        &ws.pass.sample.actions,
        od,
        ad,
        &mut ws.x,
    );
    let q0 = nets
        .critic
        .forward(&ws.x, ne, &mut ws.cache3)
        .map_err(nn)?
        .to_vec();
    let v0: f32 = q0
        .iter()
        .zip(&ws.pass.sample.log_prob)
        .map(|(q, lp)| q - beta * (lp - log_p))
        .sum::<f32>()
        / ne.max(1) as f32;
    critic_input(&mb.obs, &mb.actions, od, ad, &mut ws.x);
    let q = nets
        .critic
        .forward(&ws.x, n, &mut ws.cache)
        .map_err(nn)?
        .to_vec();
    let (mut dq, mut dqn) = (vec![0.0f32; n], vec![0.0f32; n]);
    let (mut phi, mut reg, mut er) = (0.0f32, 0.0f32, 0.0f32);
    for b in 0..n {
        let disc = gamma * (1.0 - mb.dones[b]);
        let r = q[b] - disc * vn[b];
        let dr = if b < ne {
            phi += r - 0.5 * r * r;
            er += r;
            -(1.0 - r) / ne as f32
        } else {
            reg += 0.5 * r * r;
            r / no.max(1) as f32
        };
        dq[b] = dr;
        dqn[b] = -disc * dr;
    }
    st.critic = -phi / ne as f32 + (1.0 - gamma) * v0 + reg / no.max(1) as f32;
    st.expert_reward = er / ne as f32;
    let np = nets.critic.num_params();
    ws.cgrad.resize(np, 0.0);
    ws.cgrad2.resize(np, 0.0);
    nets.critic
        .backward(&mut ws.cache, &dq, &mut ws.cgrad)
        .map_err(nn)?;
    nets.critic
        .backward(&mut ws.cache2, &dqn, &mut ws.cgrad2)
        .map_err(nn)?;
    for (a, b) in ws.cgrad.iter_mut().zip(&ws.cgrad2) {
        *a += *b;
    }
    let dv0 = vec![(1.0 - gamma) / ne as f32; ne];
    nets.critic
        .backward(&mut ws.cache3, &dv0, &mut ws.cgrad2)
        .map_err(nn)?;
    for (a, b) in ws.cgrad.iter_mut().zip(&ws.cgrad2) {
        *a += *b;
    }
    nets.critic_adam
        .step(&mut nets.critic.params, &ws.cgrad)
        .map_err(nn)?;
    // The actor.
    let noise = normals(rng, n * ad);
    nets.policy.sample(&mb.obs, n, &noise, &mut ws.pass)?;
    critic_input(&mb.obs, &ws.pass.sample.actions, od, ad, &mut ws.x);
    let qa = nets
        .critic
        .forward(&ws.x, n, &mut ws.cache3)
        .map_err(nn)?
        .to_vec();
    let prior = vec![log_p; n];
    let (mut d_logp, mut d_minq) = (Vec::new(), Vec::new());
    st.actor = actor_loss(
        beta,
        &ws.pass.sample.log_prob,
        Some(&prior),
        &qa,
        &mut d_logp,
        &mut d_minq,
    );
    let mut gin = vec![0.0f32; n * (od + ad)];
    nets.critic
        .input_gradient(&mut ws.cache3, &d_minq, &mut gin)
        .map_err(nn)?;
    let d_action: Vec<f32> = gin
        .chunks_exact(od + ad)
        .flat_map(|row| row[od..].to_vec())
        .collect();
    let g = ws.grads.get_or_insert_with(|| nets.policy.zero_grads());
    nets.policy
        .sample_backward(&mut ws.pass, &d_action, &d_logp, g)?;
    nets.policy_adam.step(&mut nets.policy, g)?;
    if !(st.critic.is_finite() && st.actor.is_finite()) {
        return Err(ImitationError::Network(format!(
            "IQ-Learn diverged: {st:?}"
        )));
    }
    Ok(st)
}
