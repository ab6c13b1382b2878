//! The exact log marginal likelihood of the Bayesian last layer, its hand-derived gradients, the
//! closed-form weight posterior and the effective dimension, all in the `P × P` weight form.
//!
//! Per output `j` (standardised targets `y_j ∈ R^N`, features `Φ ∈ R^{N×P}`), with
//! `w_j ~ N(0, α_j⁻¹ I)` and `y_j | w_j ~ N(Φ w_j, β_j⁻¹ I)`, Bishop (PRML, eq. 3.86):
//!
//! ```text
//! A = α I + β ΦᵀΦ,   m = β A⁻¹ Φᵀ y,   r = y − Φ m
//! log p(y) = P/2 log α + N/2 log β − β/2 ‖r‖² − α/2 ‖m‖² − ½ log|A| − N/2 log 2π
//! ```
//!
//! which equals `log N(y | 0, α⁻¹ ΦΦᵀ + β⁻¹ I)` (Woodbury), at `O(N P² + P³)`. Because `m`
//! minimises `E(w) = β/2 ‖y − Φ w‖² + α/2 ‖w‖²`, the gradients need no derivative of `m`:
//!
//! ```text
//! ∂/∂ log α = P/2 − α/2 (‖m‖² + Tr A⁻¹)
//! ∂/∂ log β = N/2 − β/2 (‖r‖² + Tr(A⁻¹ ΦᵀΦ))
//! ∂/∂Φ      = β (r mᵀ − Φ A⁻¹)
//! ```
//!
//! (the last from `∂ log|A| / ∂Φ = 2 β Φ A⁻¹`). The posterior is `w_j ~ N(m_j, A_j⁻¹)`.

use gprl_gp::linalg::{mm, mm_tn, Cholesky, Mat};

use crate::error::{ModelError, Result};

const LN_2PI: f64 = 1.837_877_066_409_345_3;

/// Gradients of the log marginal likelihood (summed over outputs).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MllGrad {
    /// `∂/∂Φ` (`[N, P]` row-major).
    pub phi: Vec<f64>,
    /// `∂/∂ log α` (one entry per `log_alpha` entry: shared or per output).
    pub log_alpha: Vec<f64>,
    /// `∂/∂ log β` (`[D]`).
    pub log_beta: Vec<f64>,
}

/// Gaussian weight posteriors of `D` independent outputs, `w_j ~ N(mean_j, S_j S_jᵀ)`.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Posterior {
    /// Number of features `P`.
    pub p: usize,
    /// Number of outputs `D`.
    pub d: usize,
    /// Means `[D, P]`.
    pub mean: Vec<f64>,
    /// Square-root factors `S_j` (`[D, P, P]`, row-major): `Σ_j = S_j S_jᵀ`; `S_j = L_j⁻ᵀ`
    /// (upper triangular) for the closed form with `A_j = L_j L_jᵀ`, the variational Cholesky
    /// factor for FSVI.
    pub factor: Vec<f64>,
}

impl Posterior {
    /// Mean of output `j` (`[P]`).
    pub fn mean_of(&self, j: usize) -> &[f64] {
        &self.mean[j * self.p..(j + 1) * self.p]
    }
    /// Factor `S_j` of output `j` (`[P, P]` row-major).
    pub fn factor_of(&self, j: usize) -> &[f64] {
        let pp = self.p * self.p;
        &self.factor[j * pp..(j + 1) * pp]
    }
    /// The dense covariance `Σ_j = S_j S_jᵀ` (`[P, P]` row-major).
    pub fn cov_of(&self, j: usize) -> Vec<f64> {
        let p = self.p;
        let s = self.factor_of(j);
        let mut c = vec![0.0; p * p];
        for a in 0..p {
            for b in 0..p {
                c[a * p + b] = (0..p).map(|k| s[a * p + k] * s[b * p + k]).sum();
            }
        }
        c
    }
}

fn check(what: &'static str, expected: usize, got: usize) -> Result<()> {
    crate::data::check_len(what, expected, got)
}

fn alpha_idx(log_alpha: &[f64], j: usize) -> usize {
    if log_alpha.len() == 1 {
        0
    } else {
        j
    }
}

fn check_args(
    phi: &[f64],
    n: usize,
    p: usize,
    y: &[f64],
    d: usize,
    log_alpha: &[f64],
    log_beta: &[f64],
) -> Result<()> {
    check("features [N, P]", n * p, phi.len())?;
    check("targets [N, D]", n * d, y.len())?;
    check("log_beta [D]", d, log_beta.len())?;
    if log_alpha.len() != 1 {
        check("log_alpha [1 or D]", d, log_alpha.len())?;
    }
    crate::data::check_finite("features", phi)?;
    crate::data::check_finite("log_alpha", log_alpha)?;
    crate::data::check_finite("log_beta", log_beta)?;
    Ok(())
}

fn to_mat(phi: &[f64], n: usize, p: usize) -> Mat<f64> {
    Mat::from_fn(n, p, |i, k| phi[i * p + k])
}

fn factor(a: &Mat<f64>, what: &'static str) -> Result<Cholesky> {
    Cholesky::factor(a.as_ref()).map_err(|e| match e {
        gprl_gp::GpError::NotPositiveDefinite { jitter } => {
            ModelError::NotPositiveDefinite { what, jitter }
        }
        other => other.into(),
    })
}

/// `A = α I + β G`.
fn precision(g: &Mat<f64>, alpha: f64, beta: f64) -> Mat<f64> {
    let p = g.nrows();
    Mat::from_fn(p, p, |a, b| {
        beta * g[(a, b)] + if a == b { alpha } else { 0.0 }
    })
}

/// The exact log marginal likelihood `Σ_j log N(y_j | 0, α_j⁻¹ ΦΦᵀ + β_j⁻¹ I)` of targets `y`
/// (`[N, D]` row-major) under features `phi` (`[N, P]`), with `log_alpha` one shared entry or
/// `D`, `log_beta` `D` entries; fills `grad` when given.
#[allow(clippy::too_many_arguments)]
pub fn log_marginal_likelihood(
    phi: &[f64],
    n: usize,
    p: usize,
    y: &[f64],
    d: usize,
    log_alpha: &[f64],
    log_beta: &[f64],
    mut grad: Option<&mut MllGrad>,
) -> Result<f64> {
    check_args(phi, n, p, y, d, log_alpha, log_beta)?;
    let fm = to_mat(phi, n, p);
    let g = mm_tn(fm.as_ref(), fm.as_ref());
    if let Some(gr) = grad.as_deref_mut() {
        gr.phi.clear();
        gr.phi.resize(n * p, 0.0);
        gr.log_alpha.clear();
        gr.log_alpha.resize(log_alpha.len(), 0.0);
        gr.log_beta.clear();
        gr.log_beta.resize(d, 0.0);
    }
    let mut total = 0.0;
    let mut yj = vec![0.0; n];
    for j in 0..d {
        let ai = alpha_idx(log_alpha, j);
        let (alpha, beta) = (log_alpha[ai].exp(), log_beta[j].exp());
        for (i, v) in yj.iter_mut().enumerate() {
            *v = y[i * d + j];
        }
        let chol = factor(&precision(&g, alpha, beta), "A = αI + βΦᵀΦ")?;
        let mut m = vec![0.0; p];
        for (i, &yi) in yj.iter().enumerate() {
            for (mk, f) in m.iter_mut().zip(&phi[i * p..(i + 1) * p]) {
                *mk += f * yi;
            }
        }
        m = chol.solve_vec(&m);
        m.iter_mut().for_each(|v| *v *= beta);
        let mut r = yj.clone();
        let mut rr = 0.0;
        for (i, ri) in r.iter_mut().enumerate() {
            let f = &phi[i * p..(i + 1) * p];
            *ri -= f.iter().zip(&m).map(|(a, b)| a * b).sum::<f64>();
            rr += *ri * *ri;
        }
        let mm2: f64 = m.iter().map(|v| v * v).sum();
        let lp = 0.5 * p as f64 * alpha.ln() + 0.5 * n as f64 * beta.ln()
            - 0.5 * beta * rr
            - 0.5 * alpha * mm2
            - 0.5 * chol.log_det()
            - 0.5 * n as f64 * LN_2PI;
        total += lp;
        if let Some(gr) = grad.as_deref_mut() {
            let ainv = chol.inverse();
            let mut tr_ainv = 0.0;
            let mut tr_ainv_g = 0.0;
            for a in 0..p {
                tr_ainv += ainv[(a, a)];
                for b in 0..p {
                    tr_ainv_g += ainv[(a, b)] * g[(b, a)];
                }
            }
            gr.log_alpha[ai] += 0.5 * p as f64 - 0.5 * alpha * (mm2 + tr_ainv);
            gr.log_beta[j] += 0.5 * n as f64 - 0.5 * beta * (rr + tr_ainv_g);
            let fa = mm(fm.as_ref(), ainv.as_ref());
            for i in 0..n {
                let row = &mut gr.phi[i * p..(i + 1) * p];
                for (k, v) in row.iter_mut().enumerate() {
                    *v += beta * (r[i] * m[k] - fa[(i, k)]);
                }
            }
        }
    }
    Ok(total)
}

/// The closed-form posterior `w_j ~ N(β_j A_j⁻¹ Φᵀ y_j, A_j⁻¹)` with `A_j = α_j I + β_j ΦᵀΦ`
/// (arguments as [`log_marginal_likelihood`]).
pub fn posterior(
    phi: &[f64],
    n: usize,
    p: usize,
    y: &[f64],
    d: usize,
    log_alpha: &[f64],
    log_beta: &[f64],
) -> Result<Posterior> {
    check_args(phi, n, p, y, d, log_alpha, log_beta)?;
    let fm = to_mat(phi, n, p);
    let g = mm_tn(fm.as_ref(), fm.as_ref());
    let mut mean = vec![0.0; d * p];
    let mut fac = vec![0.0; d * p * p];
    for j in 0..d {
        let (alpha, beta) = (log_alpha[alpha_idx(log_alpha, j)].exp(), log_beta[j].exp());
        let chol = factor(&precision(&g, alpha, beta), "A = αI + βΦᵀΦ")?;
        let mut b = vec![0.0; p];
        for i in 0..n {
            let yi = y[i * d + j];
            for (bk, f) in b.iter_mut().zip(&phi[i * p..(i + 1) * p]) {
                *bk += f * yi;
            }
        }
        let m = chol.solve_vec(&b);
        for (dst, v) in mean[j * p..(j + 1) * p].iter_mut().zip(&m) {
            *dst = beta * v;
        }
        // S = L⁻ᵀ: solve Lᵀ S = I.
        let mut s = Mat::<f64>::identity(p, p);
        chol.solve_lower_transpose_in_place(s.as_mut());
        let f = &mut fac[j * p * p..(j + 1) * p * p];
        for a in 0..p {
            for c in 0..p {
                f[a * p + c] = s[(a, c)];
            }
        }
    }
    Ok(Posterior {
        p,
        d,
        mean,
        factor: fac,
    })
}

/// `Tr{(B Bᵀ + σ² I)⁻¹ B Bᵀ} = P − σ² Tr{(σ² I + BᵀB)⁻¹}` for `B = Φ S` given
/// `G = ΦᵀΦ` and `S` (`[P, P]` row-major): the effective dimension of the covariance
/// `C = Φ S Sᵀ Φᵀ` on the rows of `Φ`, in `P × P` form.
pub fn effective_dim_factor(g: &Mat<f64>, s: &[f64], noise_var: f64) -> Result<f64> {
    let p = g.nrows();
    check("factor [P, P]", p * p, s.len())?;
    let sm = Mat::from_fn(p, p, |a, b| s[a * p + b]);
    let gs = mm(g.as_ref(), sm.as_ref());
    let q = mm_tn(sm.as_ref(), gs.as_ref());
    let a = Mat::from_fn(p, p, |i, k| {
        0.5 * (q[(i, k)] + q[(k, i)]) + if i == k { noise_var } else { 0.0 }
    });
    let inv = factor(&a, "σ²I + SᵀΦᵀΦS")?.inverse();
    let tr: f64 = (0..p).map(|i| inv[(i, i)]).sum();
    Ok(p as f64 - noise_var * tr)
}

/// `ΦᵀΦ` of `phi` (`[n, P]` row-major).
pub fn gram(phi: &[f64], n: usize, p: usize) -> Mat<f64> {
    let fm = to_mat(phi, n, p);
    mm_tn(fm.as_ref(), fm.as_ref())
}

/// The prior effective dimension `Σ_j Tr{(C_j + β_j⁻¹ I)⁻¹ C_j}` with `C_j = α_j⁻¹ ΦΦᵀ`,
/// `= Σ_j (P − α_j Tr A_j⁻¹)`, `A_j = α_j I + β_j ΦᵀΦ`.
pub fn prior_effective_dim(g: &Mat<f64>, log_alpha: &[f64], log_beta: &[f64]) -> Result<f64> {
    let p = g.nrows();
    if log_alpha.len() != 1 {
        check("log_alpha [1 or D]", log_beta.len(), log_alpha.len())?;
    }
    let mut total = 0.0;
    for (j, lb) in log_beta.iter().enumerate() {
        let alpha = log_alpha[alpha_idx(log_alpha, j)].exp();
        let inv = factor(&precision(g, alpha, lb.exp()), "A = αI + βΦᵀΦ")?.inverse();
        let tr: f64 = (0..p).map(|i| inv[(i, i)]).sum();
        total += p as f64 - alpha * tr;
    }
    Ok(total)
}
