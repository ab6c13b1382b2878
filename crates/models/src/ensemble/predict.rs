//! Member forward passes, the moment-matched mixture and the effective dimension.

use gprl_nn::Cache;

use super::state::{EnsembleFit, Member};
use crate::data::Transitions;
use crate::effective_dim::effective_dim_dense;
use crate::error::Result;

/// `ln(1 + eˣ)`, overflow-safe.
#[inline]
pub(super) fn softplus(x: f64) -> f64 {
    if x > 30.0 {
        x
    } else {
        x.exp().ln_1p()
    }
}

/// `1 / (1 + e⁻ˣ)`.
#[inline]
pub(super) fn sigmoid(x: f64) -> f64 {
    1.0 / (1.0 + (-x).exp())
}

/// PETS' soft bounds: `lv = max − softplus(max − raw)`, then `min + softplus(lv − min)`.
#[inline]
pub(super) fn bounded_logvar(raw: f64, max: f64, min: f64) -> f64 {
    let l1 = max - softplus(max - raw);
    min + softplus(l1 - min)
}

/// Forward member `m` on standardised inputs `x` (`[K, D]`): the standardised means `mu`
/// (`[K, d_s]`) and, when given, the bounded log-variances `lv` (`[K, d_s]`).
pub(crate) fn member_forward(
    m: &Member,
    x: &[f64],
    k: usize,
    cache: &mut Cache<f64>,
    mu: &mut [f64],
    lv: Option<&mut [f64]>,
) -> Result<()> {
    let ds = m.max_lv.len();
    let out = m.net.forward(x, k, cache)?;
    for (row, dst) in out.chunks_exact(2 * ds).zip(mu.chunks_exact_mut(ds)) {
        dst.copy_from_slice(&row[..ds]);
    }
    if let Some(lv) = lv {
        for (row, dst) in out.chunks_exact(2 * ds).zip(lv.chunks_exact_mut(ds)) {
            for o in 0..ds {
                dst[o] = bounded_logvar(row[ds + o], m.max_lv[o], m.min_lv[o]);
            }
        }
    }
    Ok(())
}

/// Standardised encoded inputs `[K, D]`.
pub(super) fn inputs(f: &EnsembleFit, states: &[f64], actions: &[f64]) -> Vec<f64> {
    let mut x = f.encoding.encode_batch(states, actions);
    f.x_scale.apply_rows(&mut x);
    x
}

/// Per member, `K · d_s` means and `K · d_s` log-variances.
type MemberOutputs = (Vec<Vec<f64>>, Vec<Vec<f64>>);

/// Every member's means and log-variances on `x`.
fn all_members(f: &EnsembleFit, x: &[f64], k: usize) -> Result<MemberOutputs> {
    let ds = f.encoding.state_dim;
    let mut cache = Cache::default();
    let mut mus = Vec::with_capacity(f.members.len());
    let mut lvs = Vec::with_capacity(f.members.len());
    for m in &f.members {
        let mut mu = vec![0.0; k * ds];
        let mut lv = vec![0.0; k * ds];
        member_forward(m, x, k, &mut cache, &mut mu, Some(&mut lv))?;
        mus.push(mu);
        lvs.push(lv);
    }
    Ok((mus, lvs))
}

/// Shapes are checked by the caller.
pub(super) fn predict(
    f: &EnsembleFit,
    states: &[f64],
    actions: &[f64],
    mean: &mut [f64],
    cov: &mut [f64],
) -> Result<()> {
    let ds = f.encoding.state_dim;
    let k = states.len() / ds;
    let x = inputs(f, states, actions);
    let (mus, lvs) = all_members(f, &x, k)?;
    let e = f.members.len() as f64;
    cov.iter_mut().for_each(|c| *c = 0.0);
    for i in 0..k * ds {
        let (c, o) = (i / ds, i % ds);
        let m = mus.iter().map(|mu| mu[i]).sum::<f64>() / e;
        let epi = mus.iter().map(|mu| (mu[i] - m).powi(2)).sum::<f64>() / e;
        let ale = lvs.iter().map(|lv| lv[i].exp()).sum::<f64>() / e;
        let sd = f.y_scale.std[o];
        mean[i] = states[i] + f.y_scale.mean[o] + sd * m;
        cov[c * ds * ds + o * ds + o] = sd * sd * (epi + ale);
    }
    Ok(())
}

/// `Σ_o Tr{(C_o + σ_o² I)⁻¹ C_o}` with `C_o` the members' empirical covariance on the inputs of
/// `data`, in the rank-`E` form (see the module docs).
pub(super) fn effective_dim(f: &EnsembleFit, data: &Transitions) -> Result<f64> {
    let (n, ds) = (data.len(), f.encoding.state_dim);
    if n == 0 {
        return Ok(0.0);
    }
    let x = inputs(f, &data.states, &data.actions);
    let (mus, lvs) = all_members(f, &x, n)?;
    let ne = f.members.len();
    let e = ne as f64;
    let mut total = 0.0;
    let mut centred = vec![vec![0.0; n]; ne];
    for o in 0..ds {
        let mut noise = 0.0;
        for i in 0..n {
            let idx = i * ds + o;
            let m = mus.iter().map(|mu| mu[idx]).sum::<f64>() / e;
            for (c, mu) in centred.iter_mut().zip(&mus) {
                c[i] = mu[idx] - m;
            }
            noise += lvs.iter().map(|lv| lv[idx].exp()).sum::<f64>() / (e * n as f64);
        }
        let mut g = vec![0.0; ne * ne];
        for a in 0..ne {
            for b in 0..=a {
                let v = centred[a]
                    .iter()
                    .zip(&centred[b])
                    .map(|(p, q)| p * q)
                    .sum::<f64>()
                    / e;
                g[a * ne + b] = v;
                g[b * ne + a] = v;
            }
        }
        total += effective_dim_dense(&g, ne, noise.max(1e-300))?;
    }
    Ok(total)
}
