//! The discrete-time LQR of a known linear system: the algebraic Riccati equation
//! `P = Q + Aᵀ P A − Aᵀ P B (R + Bᵀ P B)⁻¹ Bᵀ P A`, the gain `K = (R + Bᵀ P B)⁻¹ Bᵀ P A`
//! (`u = −K x`), and the optimal average cost per step `J* = σ² tr P` (the noise `w ~ N(0, σ² I)`
//! enters every step).

use serde::{Deserialize, Serialize};

use crate::error::{MbrlError, Result};
use crate::linalg::{chol_solve, cholesky, matmul, symmetrize, trace, transpose};

/// A linear system with quadratic cost. Row-major: `a [n, n]`, `b [n, m]`, `q [n, n]`,
/// `r [m, m]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LqSystem {
    /// State dimension `n`.
    pub n: usize,
    /// Control dimension `m`.
    pub m: usize,
    /// `A [n, n]`.
    pub a: Vec<f64>,
    /// `B [n, m]`.
    pub b: Vec<f64>,
    /// `Q [n, n]` (symmetric positive semidefinite).
    pub q: Vec<f64>,
    /// `R [m, m]` (symmetric positive definite).
    pub r: Vec<f64>,
    /// Process noise variance `σ²` per state entry.
    pub noise_var: f64,
}

/// A solution of the Riccati equation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Riccati {
    /// `P [n, n]`.
    pub p: Vec<f64>,
    /// Gain `K [m, n]`, `u = −K x`.
    pub k: Vec<f64>,
    /// Iterations of the value iteration.
    pub iterations: usize,
}

impl LqSystem {
    /// Check shapes, finiteness and `R ≻ 0`, `σ² ≥ 0`.
    pub fn validate(&self) -> Result<()> {
        let (n, m) = (self.n, self.m);
        for (what, expected, got) in [
            ("A [n, n]", n * n, self.a.len()),
            ("B [n, m]", n * m, self.b.len()),
            ("Q [n, n]", n * n, self.q.len()),
            ("R [m, m]", m * m, self.r.len()),
        ] {
            if expected != got {
                return Err(MbrlError::ShapeMismatch {
                    what,
                    expected,
                    got,
                });
            }
        }
        if n == 0 || m == 0 {
            return Err(MbrlError::InvalidConfig {
                field: "n / m",
                value: format!("{n} / {m}"),
                reason: "must be at least 1",
            });
        }
        let all = [&self.a, &self.b, &self.q, &self.r];
        let finite = all.iter().all(|v| v.iter().all(|x| x.is_finite()));
        if !(finite && self.noise_var >= 0.0 && self.noise_var.is_finite()) {
            return Err(MbrlError::InvalidConfig {
                field: "LqSystem",
                value: "entries".into(),
                reason: "must be finite, noise_var ≥ 0",
            });
        }
        if cholesky(&self.r, m).is_none() {
            return Err(MbrlError::NotPositiveDefinite { what: "R" });
        }
        Ok(())
    }

    /// `Θ = [A B]` (`[n, n + m]`).
    pub fn theta(&self) -> Vec<f64> {
        let (n, m) = (self.n, self.m);
        let mut t = Vec::with_capacity(n * (n + m));
        for i in 0..n {
            t.extend_from_slice(&self.a[i * n..(i + 1) * n]);
            t.extend_from_slice(&self.b[i * m..(i + 1) * m]);
        }
        t
    }

    /// The same cost and noise with dynamics `Θ = [A B]`.
    pub fn with_theta(&self, theta: &[f64]) -> Self {
        let (n, m) = (self.n, self.m);
        let mut s = self.clone();
        for i in 0..n {
            s.a[i * n..(i + 1) * n].copy_from_slice(&theta[i * (n + m)..i * (n + m) + n]);
            s.b[i * m..(i + 1) * m].copy_from_slice(&theta[i * (n + m) + n..(i + 1) * (n + m)]);
        }
        s
    }

    /// The optimal infinite-horizon solution ([`dare`]).
    pub fn lqr(&self) -> Result<Riccati> {
        dare(self, 1e-12, 100_000)
    }

    /// The optimal average cost per step `J* = σ² tr P`.
    pub fn optimal_cost(&self) -> Result<f64> {
        Ok(self.noise_var * trace(&self.lqr()?.p, self.n))
    }

    /// `A − B K` for a gain `K [m, n]`.
    pub fn closed_loop(&self, k: &[f64]) -> Vec<f64> {
        let bk = matmul(&self.b, k, self.n, self.m, self.n);
        self.a.iter().zip(&bk).map(|(a, b)| a - b).collect()
    }

    /// The stage cost matrix of `u = −K x`: `Q + Kᵀ R K`.
    pub fn closed_loop_cost(&self, k: &[f64]) -> Vec<f64> {
        let (n, m) = (self.n, self.m);
        let kt = transpose(k, m, n);
        let krk = matmul(&matmul(&kt, &self.r, n, m, m), k, n, m, n);
        self.q.iter().zip(&krk).map(|(q, x)| q + x).collect()
    }

    /// Average cost per step of `u = −K x` on this system, `σ² tr P_K` with
    /// `P_K = Q + Kᵀ R K + (A − BK)ᵀ P_K (A − BK)`; `None` when the closed loop is not stable
    /// (the Lyapunov iteration diverges).
    pub fn gain_cost(&self, k: &[f64]) -> Option<f64> {
        let n = self.n;
        let l = self.closed_loop(k);
        let lt = transpose(&l, n, n);
        let c = self.closed_loop_cost(k);
        let mut p = c.clone();
        for _ in 0..100_000 {
            let next: Vec<f64> = matmul(&matmul(&lt, &p, n, n, n), &l, n, n, n)
                .iter()
                .zip(&c)
                .map(|(x, c)| x + c)
                .collect();
            let diff = next
                .iter()
                .zip(&p)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            let scale = next.iter().map(|x| x.abs()).fold(1.0, f64::max);
            if !scale.is_finite() || scale > 1e12 {
                return None;
            }
            p = next;
            if diff <= 1e-12 * scale {
                return Some(self.noise_var * trace(&p, n));
            }
        }
        None
    }

    /// Expected stage costs `E[x_tᵀ (Q + Kᵀ R K) x_t]`, `t = 0, …, steps − 1`, of `u = −K x`
    /// from the known state `x0`: the mean `μ_{t+1} = (A − BK) μ_t` and covariance
    /// `Σ_{t+1} = (A − BK) Σ_t (A − BK)ᵀ + σ² I` propagated exactly.
    pub fn expected_stage_costs(&self, k: &[f64], x0: &[f64], steps: usize) -> Vec<f64> {
        self.expected_stage_costs_dithered(k, x0, steps, 0.0)
    }

    /// [`LqSystem::expected_stage_costs`] of the dithered policy `u = −K x + e`,
    /// `e ~ N(0, input_var I)` independent of everything: the covariance gains
    /// `input_var B Bᵀ` per step and every stage cost `input_var tr R`.
    pub fn expected_stage_costs_dithered(
        &self,
        k: &[f64],
        x0: &[f64],
        steps: usize,
        input_var: f64,
    ) -> Vec<f64> {
        let (n, m) = (self.n, self.m);
        let l = self.closed_loop(k);
        let lt = transpose(&l, n, n);
        let c = self.closed_loop_cost(k);
        let bbt = matmul(&self.b, &transpose(&self.b, n, m), n, m, n);
        let input_cost = input_var * trace(&self.r, m);
        let mut mu = x0.to_vec();
        let mut sig = vec![0.0; n * n];
        let mut out = Vec::with_capacity(steps);
        for _ in 0..steps {
            let cm = matmul(&c, &mu, n, n, 1);
            let mean_part: f64 = mu.iter().zip(&cm).map(|(a, b)| a * b).sum();
            out.push(mean_part + trace(&matmul(&c, &sig, n, n, n), n) + input_cost);
            mu = matmul(&l, &mu, n, n, 1);
            sig = matmul(&matmul(&l, &sig, n, n, n), &lt, n, n, n);
            for i in 0..n * n {
                sig[i] += input_var * bbt[i];
            }
            for i in 0..n {
                sig[i * n + i] += self.noise_var;
            }
        }
        out
    }
}

/// The stabilising solution of the discrete algebraic Riccati equation of `sys` by value
/// iteration from `P = Q` (the infinite-horizon limit of the finite-horizon recursion), stopping
/// when no entry moves by more than `tol` relative to the largest entry. Errors with
/// [`MbrlError::NoConvergence`] after `max_iter` iterations or on divergence (an unstabilisable
/// pair, as a posterior sample may be).
pub fn dare(sys: &LqSystem, tol: f64, max_iter: usize) -> Result<Riccati> {
    sys.validate()?;
    let (n, m) = (sys.n, sys.m);
    let (a, b) = (&sys.a, &sys.b);
    let at = transpose(a, n, n);
    let bt = transpose(b, n, m);
    let mut p = sys.q.clone();
    for it in 1..=max_iter {
        let pa = matmul(&p, a, n, n, n);
        let pb = matmul(&p, b, n, n, m);
        let mut s = matmul(&bt, &pb, m, n, m);
        for (x, r) in s.iter_mut().zip(&sys.r) {
            *x += r;
        }
        symmetrize(&mut s, m);
        let ls = cholesky(&s, m).ok_or(MbrlError::NotPositiveDefinite {
            what: "R + Bᵀ P B"
        })?;
        let btpa = matmul(&bt, &pa, m, n, n);
        let k = chol_solve(&ls, m, &btpa, n);
        // P' = Q + Aᵀ P A − Aᵀ P B K
        let atpa = matmul(&at, &pa, n, n, n);
        let atpb = matmul(&at, &pb, n, n, m);
        let corr = matmul(&atpb, &k, n, m, n);
        let mut next: Vec<f64> = (0..n * n).map(|i| sys.q[i] + atpa[i] - corr[i]).collect();
        symmetrize(&mut next, n);
        let scale = next.iter().map(|x| x.abs()).fold(1.0, f64::max);
        if !scale.is_finite() || scale > 1e14 {
            break;
        }
        let diff = next
            .iter()
            .zip(&p)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max);
        p = next;
        if diff <= tol * scale {
            let pa = matmul(&p, a, n, n, n);
            let pb = matmul(&p, b, n, n, m);
            let mut s = matmul(&bt, &pb, m, n, m);
            for (x, r) in s.iter_mut().zip(&sys.r) {
                *x += r;
            }
            symmetrize(&mut s, m);
            let ls = cholesky(&s, m).ok_or(MbrlError::NotPositiveDefinite {
                what: "R + Bᵀ P B",
            })?;
            let k = chol_solve(&ls, m, &matmul(&bt, &pa, m, n, n), n);
            return Ok(Riccati {
                p,
                k,
                iterations: it,
            });
        }
    }
    Err(MbrlError::NoConvergence {
        what: "Riccati value iteration",
        iterations: max_iter,
    })
}

/// The scalar Riccati solution in closed form: the positive root of
/// `b² P² + (r − a² r − q b²) P − q r = 0` (for `b ≠ 0`, `q, r > 0`).
pub fn scalar_riccati(a: f64, b: f64, q: f64, r: f64) -> f64 {
    let c1 = r - a * a * r - q * b * b;
    (-c1 + (c1 * c1 + 4.0 * b * b * q * r).sqrt()) / (2.0 * b * b)
}
