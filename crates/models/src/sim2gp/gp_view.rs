//! The function-space view of SIM2GP: the linearised model
//! `f_lin(x; φ) = f(x; φ*) + J(x) (φ − φ*)` (`φ*` the linearisation point, `φ_MAP` for a fitted
//! model) with the prior `φ ~ N(φ₀, Σ₀)`, `Σ₀ = P₀⁻¹`, is the multi-output Gaussian process
//!
//! `f ~ GP(m, k)`, `m(x) = f(x; φ*) + J(x) (φ₀ − φ*)`, `k(x, x') = J(x) Σ₀ J(x')ᵀ`
//!
//! (`[d_s, d_s]` blocks), and with the Gaussian likelihood `s' ~ N(f(x), diag(σ²))` its exact
//! GP posterior equals the weight-space posterior `N(φ̄, (G + P₀)⁻¹)` of the linearised model
//! pushed through `J` (Khan et al. 2019, §4; Rasmussen & Williams 2006, §2.1.2). At a
//! stationary point of the MAP objective `φ̄ = φ*`, so the GP posterior predictive equals the
//! Laplace predictive `N(f_MAP, J Σ_φ Jᵀ + σ²)` of [`crate::sim2gp::Sim2Gp`].
//!
//! The view is dense in `M = N·d_s` (an `M × M` Cholesky): it is the check of the weight view
//! and a kernel for inspection, not the way to predict.

use std::sync::Arc;

use gprl_gp::linalg::{Cholesky, Mat};

use crate::data::{check_len, Transitions};
use crate::error::{ModelError, Result};
use crate::sim::Simulator;

use super::fit::{linearise, point_jacobian};
use super::posterior::batch_len;
use super::prior::ParamPrior;

/// Error unless a dense `[m, m]` matrix fits [`gprl_gp::MEMORY_LIMIT_BYTES`].
fn check_dense(m: usize) -> Result<()> {
    let bytes = (m as f64) * (m as f64) * 8.0;
    if bytes > gprl_gp::MEMORY_LIMIT_BYTES {
        return Err(ModelError::InvalidConfig {
            field: "GP view size N·d_s",
            value: format!("{m} (a dense matrix of {})", gprl_gp::human_bytes(bytes)),
            reason: "the dense GP view needs an (N·d_s)² matrix within the memory limit",
        });
    }
    Ok(())
}

/// The exact GP of the linearised simulator, conditioned on a training set.
pub struct GpView {
    sim: Arc<dyn Simulator>,
    prior: ParamPrior,
    /// Prior covariance `Σ₀ = diag(1/p)`.
    prior_var: Vec<f64>,
    phi_lin: Vec<f64>,
    theta_lin: Vec<f64>,
    chain: Vec<f64>,
    noise_var: Vec<f64>,
    /// Training Jacobians `[M, d_θ]`.
    jac: Vec<f64>,
    /// Training residuals of the linearised model `wrap(s' − f(x; φ*))` `[M]`.
    residual: Vec<f64>,
    /// `K + diag(σ²)` factor, `[M, M]`.
    chol: Cholesky,
    /// `(K + diag(σ²))⁻¹ (y − m)` `[M]`.
    alpha: Vec<f64>,
}

impl GpView {
    /// The GP of the model linearised at `phi_lin` with `prior` (every prior precision must be
    /// positive: a flat prior has no kernel), conditioned on `data` with noise `noise_var`
    /// (`d_s` entries).
    pub fn new(
        sim: Arc<dyn Simulator>,
        prior: &ParamPrior,
        phi_lin: &[f64],
        noise_var: &[f64],
        data: &Transitions,
    ) -> Result<Self> {
        let (ds, p) = (sim.state_dim(), prior.dim());
        check_len("φ* [d_θ]", p, phi_lin.len())?;
        check_len("noise_var [d_s]", ds, noise_var.len())?;
        if let Some(&bad) = noise_var.iter().find(|v| !(v.is_finite() && **v > 0.0)) {
            return Err(ModelError::InvalidConfig {
                field: "noise_var",
                value: bad.to_string(),
                reason: "must be positive",
            });
        }
        if let Some(&bad) = prior.precision.iter().find(|v| **v <= 0.0) {
            return Err(ModelError::InvalidConfig {
                field: "prior precision",
                value: bad.to_string(),
                reason: "the GP view needs a proper prior (every precision > 0)",
            });
        }
        super::posterior::check_data(&*sim, data)?;
        check_dense(data.len() * ds)?;
        let lin = linearise(&*sim, prior, phi_lin, data)?;
        let m = lin.residual.len();
        let prior_var: Vec<f64> = prior.precision.iter().map(|q| 1.0 / q).collect();
        // y − m(x) = wrap(s' − f(x; φ*)) − J (φ₀ − φ*)
        let shift: Vec<f64> = (0..p).map(|i| prior.mean[i] - phi_lin[i]).collect();
        let centred: Vec<f64> = (0..m)
            .map(|r| lin.residual[r] - (0..p).map(|c| lin.jac[r * p + c] * shift[c]).sum::<f64>())
            .collect();
        let jac = &lin.jac;
        let k = Mat::from_fn(m, m, |i, j| {
            let v: f64 = (0..p)
                .map(|c| jac[i * p + c] * prior_var[c] * jac[j * p + c])
                .sum();
            v + if i == j { noise_var[i % ds] } else { 0.0 }
        });
        let chol = Cholesky::factor_without_jitter(k.as_ref()).map_err(|_| {
            ModelError::NotPositiveDefinite {
                what: "GP view K + σ² I",
                jitter: 0.0,
            }
        })?;
        let alpha = chol.solve_vec(&centred);
        let theta_lin = prior.theta(phi_lin);
        Ok(Self {
            chain: prior.chain(&theta_lin),
            theta_lin,
            sim,
            prior: prior.clone(),
            prior_var,
            phi_lin: phi_lin.to_vec(),
            noise_var: noise_var.to_vec(),
            jac: lin.jac,
            residual: lin.residual,
            chol,
            alpha,
        })
    }

    /// `f(x; φ*)` and `J(x)` (`[d_s, d_θ]`) at one point.
    fn features(&self, s: &[f64], a: &[f64]) -> Result<(Vec<f64>, Vec<f64>)> {
        let (ds, p) = (self.sim.state_dim(), self.prior.dim());
        check_len("state [d_s]", ds, s.len())?;
        check_len("action [d_a]", self.sim.action_dim(), a.len())?;
        let mut f = vec![0.0; ds];
        let mut j = vec![0.0; ds * p];
        point_jacobian(
            &*self.sim,
            &self.theta_lin,
            &self.chain,
            s,
            a,
            &mut f,
            &mut j,
        )?;
        Ok((f, j))
    }

    /// The prior mean `m(x) = f(x; φ*) + J(x) (φ₀ − φ*)` (`d_s`).
    pub fn prior_mean(&self, s: &[f64], a: &[f64]) -> Result<Vec<f64>> {
        let (f, j) = self.features(s, a)?;
        let p = self.prior.dim();
        Ok((0..f.len())
            .map(|d| {
                f[d] + (0..p)
                    .map(|c| j[d * p + c] * (self.prior.mean[c] - self.phi_lin[c]))
                    .sum::<f64>()
            })
            .collect())
    }

    /// The kernel block `k(x, x') = J(x) Σ₀ J(x')ᵀ` (`[d_s, d_s]` row-major).
    pub fn kernel(&self, s: &[f64], a: &[f64], s2: &[f64], a2: &[f64]) -> Result<Vec<f64>> {
        let (_, j1) = self.features(s, a)?;
        let (_, j2) = self.features(s2, a2)?;
        let (ds, p) = (self.sim.state_dim(), self.prior.dim());
        Ok((0..ds * ds)
            .map(|k| {
                let (r, c) = (k / ds, k % ds);
                (0..p)
                    .map(|m| j1[r * p + m] * self.prior_var[m] * j2[c * p + m])
                    .sum()
            })
            .collect())
    }

    /// The kernel matrix `C(X, X)` of a batch (`states [K, d_s]`, `actions [K, d_a]`):
    /// `[K·d_s, K·d_s]` row-major, row `k·d_s + i` for output `i` of point `k`.
    pub fn kernel_matrix(&self, states: &[f64], actions: &[f64]) -> Result<Vec<f64>> {
        let (ds, da, p) = (
            self.sim.state_dim(),
            self.sim.action_dim(),
            self.prior.dim(),
        );
        let k = batch_len(ds, da, states, actions, &[])?;
        check_dense(k * ds)?;
        let mut jac = Vec::with_capacity(k * ds * p);
        for i in 0..k {
            let (_, j) = self.features(
                &states[i * ds..(i + 1) * ds],
                &actions[i * da..(i + 1) * da],
            )?;
            jac.extend_from_slice(&j);
        }
        let m = k * ds;
        let mut out = vec![0.0; m * m];
        for r in 0..m {
            for c in 0..m {
                out[r * m + c] = (0..p)
                    .map(|q| jac[r * p + q] * self.prior_var[q] * jac[c * p + q])
                    .sum();
            }
        }
        Ok(out)
    }

    /// The GP posterior predictive of `s'` at a batch: `mean [K, d_s]` and
    /// `cov [K, d_s, d_s]` (`k** − k*ᵀ (K + σ²)⁻¹ k* + diag(σ²)`).
    pub fn predict(
        &self,
        states: &[f64],
        actions: &[f64],
        mean: &mut [f64],
        cov: &mut [f64],
    ) -> Result<()> {
        let (ds, da, p) = (
            self.sim.state_dim(),
            self.sim.action_dim(),
            self.prior.dim(),
        );
        let k = batch_len(
            ds,
            da,
            states,
            actions,
            &[
                ("mean [K, d_s]", ds, mean.len()),
                ("cov [K, d_s, d_s]", ds * ds, cov.len()),
            ],
        )?;
        let m = self.alpha.len();
        for i in 0..k {
            let (s, a) = (
                &states[i * ds..(i + 1) * ds],
                &actions[i * da..(i + 1) * da],
            );
            let mu = self.prior_mean(s, a)?;
            let (_, js) = self.features(s, a)?;
            // cross-covariance k(X, x*) [M, d_s]
            let kx = Mat::from_fn(m, ds, |r, d| {
                (0..p)
                    .map(|q| self.jac[r * p + q] * self.prior_var[q] * js[d * p + q])
                    .sum()
            });
            let mut v = kx.clone();
            self.chol.solve_lower_in_place(v.as_mut());
            for d in 0..ds {
                mean[i * ds + d] = mu[d] + (0..m).map(|r| kx[(r, d)] * self.alpha[r]).sum::<f64>();
            }
            let kss = self.kernel(s, a, s, a)?;
            for r in 0..ds {
                for c in 0..ds {
                    let red: f64 = (0..m).map(|q| v[(q, r)] * v[(q, c)]).sum();
                    cov[i * ds * ds + r * ds + c] =
                        kss[r * ds + c] - red + if r == c { self.noise_var[r] } else { 0.0 };
                }
            }
        }
        Ok(())
    }

    /// The exact weight-space posterior of the linearised model, `N(φ̄, Σ)`:
    /// `Σ = (G + P₀)⁻¹`, `φ̄ = Σ (Jᵀ Λ (r + J φ*) + P₀ φ₀)` (`r` the training residuals at
    /// `φ*`). Returns `(φ̄ [d_θ], Σ [d_θ, d_θ] row-major)`.
    pub fn weight_posterior(&self) -> Result<(Vec<f64>, Vec<f64>)> {
        let (ds, p) = (self.sim.state_dim(), self.prior.dim());
        let mut h = Mat::<f64>::zeros(p, p);
        let mut b = vec![0.0; p];
        for (r, row) in self.jac.chunks(p.max(1)).enumerate() {
            let w = 1.0 / self.noise_var[r % ds];
            let t = self.residual[r] + (0..p).map(|c| row[c] * self.phi_lin[c]).sum::<f64>();
            for i in 0..p {
                b[i] += w * row[i] * t;
                for j in 0..p {
                    h[(i, j)] += w * row[i] * row[j];
                }
            }
        }
        for i in 0..p {
            h[(i, i)] += self.prior.precision[i];
            b[i] += self.prior.precision[i] * self.prior.mean[i];
        }
        let chol = Cholesky::factor_without_jitter(h.as_ref()).map_err(|_| {
            ModelError::NotPositiveDefinite {
                what: "GP view weight-space precision G + P₀",
                jitter: 0.0,
            }
        })?;
        let mean = chol.solve_vec(&b);
        let inv = chol.inverse();
        Ok((mean, (0..p * p).map(|k| inv[(k / p, k % p)]).collect()))
    }
}
