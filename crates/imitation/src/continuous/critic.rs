//! The critic of CSIL and IQ-Learn (reference: acme's `LayerNormMLP`, `Linear → LayerNorm → tanh`
//! then ELU layers, orthogonal initialisation, one head) and the critic's action-gradient penalty
//! `P = √(mean_b ‖∂Q(s_b, a_b)/∂a‖²)` (reference `sil/pretraining.py` and `CoherentConfig`:
//! `grad_norm = sqrt((dqda**2).sum(axis=1).mean())`).
//!
//! The penalty's parameter gradient is second order. With `g_b = ∂Q(x_b)/∂x` (x = [s, a]) and
//! `P = √(Σ_b ‖g_b^a‖² / B)`: `∂P/∂g_b^a = g_b^a / (B P)`, and for a fixed weight `u_b` (that
//! vector on the action inputs, 0 on the observation inputs) `∂P/∂θ = ∂ ⟨u, g⟩/∂θ` — the
//! reverse-over-forward pass of [`Mlp::penalty_backward`], the directional derivative of the
//! input gradient along `u`. `P = 0` (a critic flat in the action) has no gradient; it is taken
//! as 0 there.

use super::policy::nn;
use crate::error::Result;
use gprl_nn::{Activation, Cache, Init, LayerSpec, Mlp};
use rand::Rng;

/// A new critic `Q(s, a)` on `obs_dim + act_dim` inputs with hidden widths `hidden` (at least
/// one): the first layer LayerNorm + tanh, the others ELU, a linear scalar output.
pub fn new_critic<R: Rng + ?Sized>(
    obs_dim: usize,
    act_dim: usize,
    hidden: &[usize],
    rng: &mut R,
) -> Result<Mlp> {
    let ortho = Init::Orthogonal { gain: 1.0 };
    let mut specs = Vec::new();
    for (i, &h) in hidden.iter().enumerate() {
        specs.push(if i == 0 {
            LayerSpec::new(h, Activation::Tanh)
                .with_layer_norm()
                .with_init(ortho)
        } else {
            LayerSpec::new(h, Activation::ELU).with_init(ortho)
        });
    }
    specs.push(LayerSpec::new(1, Activation::Identity).with_init(ortho));
    Mlp::from_specs(obs_dim + act_dim, &specs, rng).map_err(nn)
}

/// `[s | a]` rows.
pub fn critic_input(obs: &[f32], actions: &[f32], od: usize, ad: usize, out: &mut Vec<f32>) {
    out.clear();
    for (o, a) in obs.chunks_exact(od).zip(actions.chunks_exact(ad)) {
        out.extend_from_slice(o);
        out.extend_from_slice(a);
    }
}

/// Buffers of the penalty pass.
#[derive(Clone, Debug, Default)]
pub struct PenaltyWork {
    cache: Cache,
    x: Vec<f32>,
    gin: Vec<f32>,
    u: Vec<f32>,
    ones: Vec<f32>,
    tmp: Vec<f32>,
}

/// `P = √(mean_b ‖∂Q/∂a‖²)` at `(obs, actions)`; adds `scale · ∂P/∂θ` into `grad`.
#[allow(clippy::too_many_arguments)]
pub fn action_gradient_penalty(
    net: &Mlp,
    obs: &[f32],
    actions: &[f32],
    od: usize,
    ad: usize,
    scale: f32,
    w: &mut PenaltyWork,
    grad: &mut [f32],
) -> Result<f32> {
    let b = obs.len() / od;
    critic_input(obs, actions, od, ad, &mut w.x);
    net.forward(&w.x, b, &mut w.cache).map_err(nn)?;
    w.ones.clear();
    w.ones.resize(b, 1.0);
    w.gin.resize(b * (od + ad), 0.0);
    net.input_gradient(&mut w.cache, &w.ones, &mut w.gin)
        .map_err(nn)?;
    let mut sq = 0.0f32;
    for row in w.gin.chunks_exact(od + ad) {
        sq += row[od..].iter().map(|g| g * g).sum::<f32>();
    }
    let p = (sq / b as f32).sqrt();
    if p > 0.0 && scale != 0.0 {
        w.u.clear();
        for row in w.gin.chunks_exact(od + ad) {
            w.u.extend(std::iter::repeat_n(0.0, od));
            w.u.extend(row[od..].iter().map(|g| scale * g / (b as f32 * p)));
        }
        w.tmp.resize(net.num_params(), 0.0);
        net.penalty_backward(&mut w.cache, &w.ones, &w.u, &mut w.tmp)
            .map_err(nn)?;
        for (g, t) in grad.iter_mut().zip(&w.tmp) {
            *g += *t;
        }
    }
    Ok(p)
}
