//! Predictive mean and (diagonal) covariance, and the effective dimension.

use gprl_gp::linalg::{dot8, Mat};

use super::fit::se;
use super::sample::{by_dimension, kernel_column};
use super::state::GpFit;
use crate::data::Transitions;
use crate::effective_dim::effective_dim_dense;
use crate::error::Result;

/// Standardised, lengthscale-free encoded inputs `[K, D]` of a batch.
fn standardised_inputs(f: &GpFit, states: &[f64], actions: &[f64]) -> Vec<f64> {
    let mut x = f.encoding.encode_batch(states, actions);
    f.x_scale.apply_rows(&mut x);
    x
}

/// Shapes are checked by the caller.
pub(super) fn predict(
    f: &GpFit,
    states: &[f64],
    actions: &[f64],
    mean: &mut [f64],
    cov: &mut [f64],
) -> Result<()> {
    let (ds, d, m) = (f.encoding.state_dim, f.dim, f.m);
    let k = states.len() / ds;
    let x = standardised_inputs(f, states, actions);
    cov.iter_mut().for_each(|c| *c = 0.0);
    let mut zl = vec![0.0; d];
    let mut r = Vec::with_capacity(m);
    for (o, g) in f.outputs.iter().enumerate() {
        // K* = k(X, X*) [M, K], by the samples' kernel columns
        let xt = by_dimension(&g.xl, d);
        let mut ks = Mat::<f64>::zeros(m, k);
        let mut mu = Vec::with_capacity(k);
        for c in 0..k {
            for (z, (v, l)) in zl
                .iter_mut()
                .zip(x[c * d..(c + 1) * d].iter().zip(&g.lengthscales))
            {
                *z = v / l;
            }
            kernel_column(&zl, &xt, m, g.signal_var, &mut r);
            ks.col_as_slice_mut(c).copy_from_slice(&r);
            mu.push(dot8(&r, &g.alpha));
        }
        g.chol.solve_lower_in_place(ks.as_mut());
        let (ym, ysd) = (f.y_scale.mean[o], f.y_scale.std[o]);
        for c in 0..k {
            let q: f64 = ks.col_as_slice(c).iter().map(|v| v * v).sum();
            let var = (g.signal_var - q).max(0.0) + g.noise_var;
            mean[c * ds + o] = states[c * ds + o] + ym + ysd * mu[c];
            cov[c * ds * ds + o * ds + o] = ysd * ysd * var;
        }
    }
    Ok(())
}

/// `Σ_o Tr{(K_o + σ_o² I)⁻¹ K_o}` on the inputs of `data` (prior kernels).
pub(super) fn effective_dim(f: &GpFit, data: &Transitions) -> Result<f64> {
    let n = data.len();
    if n == 0 {
        return Ok(0.0);
    }
    let d = f.dim;
    let x = standardised_inputs(f, &data.states, &data.actions);
    let mut total = 0.0;
    let mut c = vec![0.0; n * n];
    let mut xl = x.clone();
    for g in &f.outputs {
        for (row, src) in xl.chunks_exact_mut(d).zip(x.chunks_exact(d)) {
            for ((v, s), l) in row.iter_mut().zip(src).zip(&g.lengthscales) {
                *v = s / l;
            }
        }
        for i in 0..n {
            for j in 0..=i {
                let v = se(
                    &xl[i * d..(i + 1) * d],
                    &xl[j * d..(j + 1) * d],
                    g.signal_var,
                );
                c[i * n + j] = v;
                c[j * n + i] = v;
            }
        }
        total += effective_dim_dense(&c, n, g.noise_var)?;
    }
    Ok(total)
}
