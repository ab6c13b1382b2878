//! CSIL's critic pretraining (reference `sil/pretraining.py`, `critic_pretraining`): SARSA on
//! the demonstrations with the coherent reward, `y = r(s, a) + γ (1 − done) Q̄(s', a'_E)` with the
//! demonstrator's next action and a Polyak-averaged target (τ = 0.005), loss `mean (Q − y)² +
//! √(mean ‖∂Q/∂a‖²)`, Adam (reference 5 k steps, lr 1e-4 in the notes' configuration).

use super::reward::coherent_reward;
use crate::continuous::bc::gather;
use crate::continuous::critic::{action_gradient_penalty, critic_input};
use crate::continuous::nets::{Nets, Work};
use crate::continuous::policy::nn;
use crate::demos::DemoTransitions;
use crate::error::{ImitationError, Result};
use gprl_nn::{polyak_update, Adam};
use rand::Rng;

/// Pretrain `nets.critic` (and its target) for `steps` steps; returns the last `(TD loss,
/// penalty)`.
#[allow(clippy::too_many_arguments)]
pub fn pretrain_critic<R: Rng + ?Sized>(
    nets: &mut Nets,
    demos: &DemoTransitions,
    steps: usize,
    lr: f64,
    gamma: f32,
    tau: f32,
    batch: usize,
    negative: bool,
    penalty: f32,
    ws: &mut Work,
    rng: &mut R,
) -> Result<(f32, f32)> {
    let rp = nets
        .reward_policy
        .as_ref()
        .ok_or_else(|| ImitationError::Network("no reward policy".into()))?;
    let (od, ad) = (demos.obs_dim, demos.action_dim);
    let mut adam = Adam::new(nets.critic.num_params(), lr as f32);
    let (mut o, mut a, mut o2, mut a2, mut r, mut y) =
        (vec![], vec![], vec![], vec![], vec![], vec![]);
    let mut last = (f32::NAN, f32::NAN);
    for _ in 0..steps {
        let idx: Vec<usize> = (0..batch)
            .map(|_| rng.random_range(0..demos.len()))
            .collect();
        gather(&demos.obs, od, &idx, &mut o);
        gather(&demos.actions, ad, &idx, &mut a);
        gather(&demos.next_obs, od, &idx, &mut o2);
        gather(&demos.next_actions, ad, &idx, &mut a2);
        coherent_reward(rp, &o, &a, batch, negative, &mut ws.prior, &mut r)?;
        critic_input(&o2, &a2, od, ad, &mut ws.x);
        let qn = nets
            .critic_target
            .forward(&ws.x, batch, &mut ws.cache2)
            .map_err(nn)?;
        y.clear();
        for (k, &i) in idx.iter().enumerate() {
            y.push(r[k] + gamma * (1.0 - demos.dones[i]) * qn[k]);
        }
        critic_input(&o, &a, od, ad, &mut ws.x);
        let q = nets
            .critic
            .forward(&ws.x, batch, &mut ws.cache)
            .map_err(nn)?
            .to_vec();
        let mut dq = Vec::with_capacity(batch);
        let mut td = 0.0f32;
        for (qi, yi) in q.iter().zip(&y) {
            td += (qi - yi) * (qi - yi);
            dq.push(2.0 * (qi - yi) / batch as f32);
        }
        ws.cgrad.resize(nets.critic.num_params(), 0.0);
        nets.critic
            .backward(&mut ws.cache, &dq, &mut ws.cgrad)
            .map_err(nn)?;
        let p = action_gradient_penalty(
            &nets.critic,
            &o,
            &a,
            od,
            ad,
            penalty,
            &mut ws.penalty,
            &mut ws.cgrad,
        )?;
        adam.step(&mut nets.critic.params, &ws.cgrad).map_err(nn)?;
        polyak_update(&mut nets.critic_target.params, &nets.critic.params, tau).map_err(nn)?;
        last = (td / batch as f32, p);
    }
    if !(last.0.is_finite() || steps == 0) {
        return Err(ImitationError::Network(format!(
            "critic pretraining diverged: {last:?}"
        )));
    }
    Ok(last)
}
