//! The MAP fit: minimise
//! `E(φ) = ½ Σ_n ‖r_n(φ)‖²_Λ + ½ (φ − φ₀)ᵀ P₀ (φ − φ₀)`,
//! `r_n = wrap(s'_n − f_θ(φ)(s_n, a_n))` (angle entries wrapped to `(−π, π]`), by
//! Levenberg-Marquardt on the exact Jacobians `J_n = ∂f/∂φ` (Gauss-Newton Hessian
//! `H = Σ_n J_nᵀ Λ J_n + P₀`, Marquardt's diagonal damping `H + μ diag(H)`, a rejected step
//! raises `μ` tenfold, an accepted one lowers it tenfold; Nocedal & Wright 2006, §10.3).

use gprl_gp::linalg::{Cholesky, Mat};

use crate::data::{check_len, wrap_angle, Transitions};
use crate::error::{ModelError, Result};
use crate::sim::Simulator;

use super::prior::ParamPrior;

/// The simulator's prediction and the Jacobian `∂f/∂φ` (`[d_s, d_θ]` row-major) at one point.
pub(crate) fn point_jacobian(
    sim: &dyn Simulator,
    theta: &[f64],
    chain: &[f64],
    s: &[f64],
    a: &[f64],
    next: &mut [f64],
    jac: &mut [f64],
) -> Result<()> {
    let p = theta.len();
    sim.step_jacobians(theta, s, a, next, jac, &mut [], &mut [])?;
    for row in jac.chunks_mut(p.max(1)) {
        for (j, c) in row.iter_mut().zip(chain) {
            *j *= c;
        }
    }
    Ok(())
}

/// Residuals and Jacobians of every data point at one `φ`.
pub(crate) struct Linearisation {
    /// `r` `[N, d_s]`: `wrap(s' − f(s, a))` on angle entries.
    pub residual: Vec<f64>,
    /// `J` `[N·d_s, d_θ]` row-major, w.r.t. `φ`.
    pub jac: Vec<f64>,
}

/// Evaluate the simulator at `φ` on every transition of `data`.
pub(crate) fn linearise(
    sim: &dyn Simulator,
    prior: &ParamPrior,
    phi: &[f64],
    data: &Transitions,
) -> Result<Linearisation> {
    let (ds, p, n) = (data.state_dim, prior.dim(), data.len());
    let theta = prior.theta(phi);
    let chain = prior.chain(&theta);
    let angles = sim.angle_dims();
    let mut residual = vec![0.0; n * ds];
    let mut jac = vec![0.0; n * ds * p];
    let mut next = vec![0.0; ds];
    for i in 0..n {
        let (s, a, obs) = data.row(i);
        point_jacobian(
            sim,
            &theta,
            &chain,
            s,
            a,
            &mut next,
            &mut jac[i * ds * p..(i + 1) * ds * p],
        )?;
        for d in 0..ds {
            let r = obs[d] - next[d];
            residual[i * ds + d] = if angles.contains(&d) {
                wrap_angle(r)
            } else {
                r
            };
        }
    }
    Ok(Linearisation { residual, jac })
}

impl Linearisation {
    /// `½ Σ ‖r‖²_Λ` with `Λ = diag(1/σ²)` per output.
    pub fn data_energy(&self, noise_var: &[f64]) -> f64 {
        let ds = noise_var.len().max(1);
        0.5 * self
            .residual
            .iter()
            .enumerate()
            .map(|(k, r)| r * r / noise_var[k % ds])
            .sum::<f64>()
    }

    /// `(G, b) = (Σ Jᵀ Λ J, Σ Jᵀ Λ r)`.
    pub fn normal_equations(&self, noise_var: &[f64], p: usize) -> (Mat<f64>, Vec<f64>) {
        let ds = noise_var.len().max(1);
        let mut g = Mat::<f64>::zeros(p, p);
        let mut b = vec![0.0; p];
        for (k, row) in self.jac.chunks(p.max(1)).enumerate() {
            let w = 1.0 / noise_var[k % ds];
            let r = self.residual[k];
            for i in 0..p {
                let wi = w * row[i];
                b[i] += wi * r;
                for j in 0..=i {
                    g[(i, j)] += wi * row[j];
                }
            }
        }
        for i in 0..p {
            for j in 0..i {
                g[(j, i)] = g[(i, j)];
            }
        }
        (g, b)
    }
}

/// The Gauss-Newton precision `H = G + P₀` at `φ`, with `G = Σ Jᵀ Λ J`.
pub(crate) fn precision(lin: &Linearisation, prior: &ParamPrior, noise_var: &[f64]) -> Mat<f64> {
    let p = prior.dim();
    let (mut h, _) = lin.normal_equations(noise_var, p);
    for i in 0..p {
        h[(i, i)] += prior.precision[i];
    }
    h
}

/// Relative decrease below which an accepted step counts as no progress.
const FTOL: f64 = 1e-15;

/// What one Levenberg-Marquardt run returns.
pub(crate) struct MapFit {
    pub phi: Vec<f64>,
    pub objective: f64,
    pub iterations: usize,
}

/// Levenberg-Marquardt from `phi` at fixed noise.
pub(crate) fn levenberg_marquardt(
    sim: &dyn Simulator,
    prior: &ParamPrior,
    data: &Transitions,
    noise_var: &[f64],
    mut phi: Vec<f64>,
    max_iters: usize,
    tol: f64,
) -> Result<MapFit> {
    let p = prior.dim();
    check_len("φ [d_θ]", p, phi.len())?;
    let mut lin = linearise(sim, prior, &phi, data)?;
    let mut obj = lin.data_energy(noise_var) + prior.energy(&phi);
    if !obj.is_finite() {
        return Err(ModelError::Diverged {
            model: "sim2gp",
            detail: format!("objective {obj} at the initial parameters"),
        });
    }
    let mut mu = 1e-8;
    let mut iterations = 0;
    'outer: while iterations < max_iters {
        iterations += 1;
        let (g, b) = lin.normal_equations(noise_var, p);
        // gradient of E: P₀(φ − φ₀) − Σ Jᵀ Λ r
        let grad: Vec<f64> = (0..p)
            .map(|i| prior.precision[i] * (phi[i] - prior.mean[i]) - b[i])
            .collect();
        let mut h = g;
        let mut dmax = 0.0f64;
        for i in 0..p {
            h[(i, i)] += prior.precision[i];
            dmax = dmax.max(h[(i, i)]);
        }
        let floor = 1e-12 * dmax.max(1e-300);
        loop {
            let a = Mat::from_fn(p, p, |i, j| {
                if i == j {
                    h[(i, i)] + mu * h[(i, i)].max(floor)
                } else {
                    h[(i, j)]
                }
            });
            let step = match Cholesky::factor_without_jitter(a.as_ref()) {
                Ok(c) => {
                    let mut d = c.solve_vec(&grad);
                    d.iter_mut().for_each(|v| *v = -*v);
                    Some(d)
                }
                Err(_) => None,
            };
            if let Some(d) = step.filter(|d| d.iter().all(|v| v.is_finite())) {
                let trial: Vec<f64> = phi.iter().zip(&d).map(|(f, s)| f + s).collect();
                if let Ok(tl) = linearise(sim, prior, &trial, data) {
                    let to = tl.data_energy(noise_var) + prior.energy(&trial);
                    if to.is_finite() && to <= obj {
                        let decrease = obj - to;
                        let step_norm = d.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                        let phi_norm = trial.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                        phi = trial;
                        lin = tl;
                        obj = to;
                        mu = (mu / 10.0).max(1e-15);
                        // the step test is the one that bounds the error in φ (the decrease
                        // is quadratic in the step); the decrease test stops a fit with no
                        // measurable progress left
                        if step_norm <= tol * (phi_norm + tol) || decrease <= FTOL * obj.abs() {
                            break 'outer;
                        }
                        continue 'outer;
                    }
                }
            }
            mu *= 10.0;
            if mu > 1e16 {
                // no descent step left: at a (numerical) stationary point
                break 'outer;
            }
        }
    }
    Ok(MapFit {
        phi,
        objective: obj,
        iterations,
    })
}

/// Per-output mean squared residual, floored.
pub(crate) fn residual_variance(lin: &Linearisation, ds: usize, floor: f64) -> Vec<f64> {
    let n = lin.residual.len() / ds.max(1);
    let mut v = vec![0.0; ds];
    for row in lin.residual.chunks(ds.max(1)) {
        for (acc, r) in v.iter_mut().zip(row) {
            *acc += r * r;
        }
    }
    v.iter().map(|s| (s / n.max(1) as f64).max(floor)).collect()
}
