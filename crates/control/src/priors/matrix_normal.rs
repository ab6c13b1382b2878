//! Matrix-normal action prior over a horizon, `vec(A) ~ N(vec(mean_fn + M), C(h) ⊗ Σ_out)`, with a
//! time (row) covariance from a [`TimeKernel`] over continuous time and a fixed diagonal output
//! covariance `Σ_out` (CoRL 2022, `ppi/policies.py::BaseKernel`). The white-noise kernel gives the
//! independent Gaussian prior in the same machinery.
//!
//! * Sampling: `X = mean_fn + M + L_in Z L_outᵀ`, `Z` standard normal `[T, d]`.
//! * M-step (`m_projection_mavn` with `Σ_out` fixed): `M = Σ w̄ X`,
//!   `Σ_in = Σ w̄ (X − M) diag(Σ_out)⁻¹ (X − M)ᵀ / d`; when `Σ_in` is not positive definite the
//!   previous one is kept with `1e-6 I` added.
//! * Time shift (slides' appendix; `update_timesteps`): with `K_pp = k(t_old, t_old)`,
//!   `K_np = k(t_new, t_old)`: `M_new = K_np K_pp⁻¹ M_old` (clipped to the action bounds),
//!   `Σ_new = k(t_new, t_new) − anneal · K_np K_pp⁻¹ (K_pp − Σ_old) K_pp⁻¹ K_pn + ε σ I`.

use faer::Mat;
use gprl_gp::linalg::{self, Cholesky};
use rand::Rng;
use rand_distr::StandardNormal;

use super::gaussian::MSTEP_JITTER;
use super::kernel::TimeKernel;
use crate::error::{ControlError, Result};

/// Factor `a` with gp's jitter ladder ([`gprl_gp::linalg::JITTER_LADDER`]); the error names
/// `what`.
fn factor(what: &'static str, a: &Mat<f64>) -> Result<Cholesky> {
    Cholesky::factor(a.as_ref()).map_err(ControlError::factor(what))
}

/// Matrix-normal policy over `[T, d]` action sequences.
#[derive(Debug, Clone)]
pub struct MatrixNormal {
    /// Row (time) kernel.
    pub kernel: TimeKernel,
    /// Times of the rows, seconds.
    pub t: Vec<f64>,
    /// Action dimension d.
    pub d: usize,
    /// Constant mean function (the centre of the action box in MPC), length d.
    pub mean_fn: Vec<f64>,
    /// Mean offset from `mean_fn`, `[T, d]` row-major.
    pub mean: Vec<f64>,
    /// Row covariance `[T, T]`.
    pub cov_in: Mat<f64>,
    chol_in: Mat<f64>,
    /// Diagonal of the output covariance, length d.
    pub cov_out: Vec<f64>,
    sqrt_out: Vec<f64>,
    /// Keep only the diagonal of fitted row covariances (independent-in-time posterior).
    pub diagonal: bool,
    /// Relative jitter `ε` of the time shift (1e-5 in the reference code).
    pub shift_jitter: f64,
    /// `chol_in` copied row-major (dense `[T, T]`) for the sampling loop.
    l_rows: Vec<f64>,
    /// Cached `(key, A = K_np K_pp⁻¹, K_pp, K_nn)` of the last time shift: the kernels are
    /// stationary, so a shift by the same offset on an equally spaced grid reuses them.
    shift_cache: Option<ShiftCache>,
}

/// A cached shift: its key, `A = K_np K_pp⁻¹`, `K_pp`, `K_nn`.
type ShiftCache = (ShiftKey, Mat<f64>, Mat<f64>, Mat<f64>);

/// What a cached time shift depends on: old / new lengths, spacing and offset.
#[derive(Debug, Clone, Copy, PartialEq)]
struct ShiftKey {
    n_old: usize,
    n_new: usize,
    spacing_old: f64,
    spacing_new: f64,
    offset: f64,
}

impl ShiftKey {
    fn of(t_old: &[f64], t_new: &[f64]) -> Option<Self> {
        let spacing = |t: &[f64]| -> Option<f64> {
            if t.len() < 2 {
                return Some(0.0);
            }
            let h = t[1] - t[0];
            t.windows(2)
                .all(|w| ((w[1] - w[0]) - h).abs() <= 1e-9 * h.abs().max(1e-12))
                .then_some(h)
        };
        Some(Self {
            n_old: t_old.len(),
            n_new: t_new.len(),
            spacing_old: spacing(t_old)?,
            spacing_new: spacing(t_new)?,
            offset: t_new.first().copied().unwrap_or(0.0) - t_old.first().copied().unwrap_or(0.0),
        })
    }

    fn matches(&self, o: &Self) -> bool {
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * (1.0 + a.abs());
        self.n_old == o.n_old
            && self.n_new == o.n_new
            && close(self.spacing_old, o.spacing_old)
            && close(self.spacing_new, o.spacing_new)
            && close(self.offset, o.offset)
    }
}

fn rows_of(l: &Mat<f64>) -> Vec<f64> {
    let n = l.nrows();
    let mut v = vec![0.0; n * n];
    for i in 0..n {
        for j in 0..=i {
            v[i * n + j] = l[(i, j)];
        }
    }
    v
}

impl MatrixNormal {
    /// Prior at times `t` with zero mean offset and `Σ_in = k(t, t)`.
    pub fn new(
        kernel: TimeKernel,
        t: Vec<f64>,
        mean_fn: Vec<f64>,
        cov_out: Vec<f64>,
        diagonal: bool,
    ) -> Result<Self> {
        let d = mean_fn.len();
        if cov_out.len() != d {
            return Err(ControlError::ShapeMismatch {
                op: "MatrixNormal::new (cov_out)",
                expected: d,
                got: cov_out.len(),
            });
        }
        let cov_in = kernel.gram(&t);
        let chol_in = factor("time-kernel Gram matrix", &cov_in)?.into_l();
        let n = t.len();
        Ok(Self {
            kernel,
            mean: vec![0.0; n * d],
            sqrt_out: cov_out.iter().map(|v| v.sqrt()).collect(),
            t,
            d,
            mean_fn,
            cov_in,
            cov_out,
            diagonal,
            shift_jitter: 1e-5,
            l_rows: rows_of(&chol_in),
            chol_in,
            shift_cache: None,
        })
    }

    /// Horizon T (rows).
    pub fn horizon(&self) -> usize {
        self.t.len()
    }

    /// Flat dimension `T · d`.
    pub fn dim(&self) -> usize {
        self.t.len() * self.d
    }

    /// Lower Cholesky factor of the row covariance.
    pub fn chol_in(&self) -> &Mat<f64> {
        &self.chol_in
    }

    /// Replace the row covariance (re-factorised with a jitter ladder).
    pub fn set_cov_in(&mut self, cov: Mat<f64>) -> Result<()> {
        let l = factor("row covariance", &cov)?.into_l();
        self.cov_in = cov;
        self.set_chol(l);
        Ok(())
    }

    fn set_chol(&mut self, l: Mat<f64>) {
        self.l_rows = rows_of(&l);
        self.chol_in = l;
    }

    /// One draw into `out` (`[T, d]` row-major); `z` (same length) is scratch.
    pub fn sample_into<R: Rng>(&self, rng: &mut R, out: &mut [f64], z: &mut [f64]) {
        let (n, d) = (self.t.len(), self.d);
        for zi in z.iter_mut().take(n * d) {
            *zi = rng.sample(StandardNormal);
        }
        for i in 0..n {
            let li = &self.l_rows[i * n..i * n + i + 1];
            for j in 0..d {
                let mut s = 0.0;
                if d == 1 {
                    for (l, zk) in li.iter().zip(&z[..=i]) {
                        s += l * zk;
                    }
                } else {
                    for (k, l) in li.iter().enumerate() {
                        s += l * z[k * d + j];
                    }
                }
                out[i * d + j] = self.mean_fn[j] + self.mean[i * d + j] + s * self.sqrt_out[j];
            }
        }
    }

    /// Mean action sequence `mean_fn + M`, `[T, d]`.
    pub fn full_mean(&self) -> Vec<f64> {
        let d = self.d;
        self.mean
            .iter()
            .enumerate()
            .map(|(i, m)| m + self.mean_fn[i % d])
            .collect()
    }

    /// Marginal standard deviations `sqrt(Σ_in[t,t] Σ_out[j])`, `[T, d]`.
    pub fn std(&self) -> Vec<f64> {
        let d = self.d;
        (0..self.dim())
            .map(|i| (self.cov_in[(i / d, i / d)] * self.cov_out[i % d]).sqrt())
            .collect()
    }

    /// Weighted M-step on `samples` (`[K, T·d]`, actions including `mean_fn`) with normalised
    /// weights `w`. Returns `true` when the row-covariance fit failed and the fallback was used.
    pub fn m_step(&mut self, samples: &[f64], w: &[f64], update_cov: bool) -> bool {
        let (n, d) = (self.t.len(), self.d);
        let nd = n * d;
        let mut m = vec![0.0; nd];
        for (s, &ws) in w.iter().enumerate() {
            if ws == 0.0 {
                continue;
            }
            let x = &samples[s * nd..(s + 1) * nd];
            for i in 0..nd {
                m[i] += ws * (x[i] - self.mean_fn[i % d]);
            }
        }
        self.mean = m;
        if !update_cov {
            return false;
        }
        let inv_out: Vec<f64> = self.cov_out.iter().map(|v| 1.0 / v).collect();
        let mut cov = Mat::<f64>::zeros(n, n);
        let mut diff = vec![0.0; nd];
        for (s, &ws) in w.iter().enumerate() {
            if ws == 0.0 {
                continue;
            }
            let x = &samples[s * nd..(s + 1) * nd];
            for i in 0..nd {
                diff[i] = x[i] - self.mean_fn[i % d] - self.mean[i];
            }
            for a in 0..n {
                let lo = if self.diagonal { a } else { 0 };
                for b in lo..=a {
                    let mut acc = 0.0;
                    for j in 0..d {
                        acc += diff[a * d + j] * inv_out[j] * diff[b * d + j];
                    }
                    cov[(a, b)] += ws * acc / d as f64;
                }
            }
        }
        for a in 0..n {
            for b in 0..a {
                cov[(b, a)] = cov[(a, b)];
            }
        }
        match Cholesky::factor_without_jitter(cov.as_ref()) {
            Ok(c) => {
                self.cov_in = cov;
                self.set_chol(c.into_l());
                false
            }
            Err(_) => {
                for a in 0..n {
                    self.cov_in[(a, a)] += MSTEP_JITTER;
                }
                if let Ok(c) = factor("row covariance", &self.cov_in) {
                    self.set_chol(c.into_l());
                }
                true
            }
        }
    }

    /// Reset the row covariance to the prior `k(t, t)`.
    pub fn reset_covariance(&mut self) {
        let g = self.kernel.gram(&self.t);
        if let Ok(c) = factor("time-kernel Gram matrix", &g) {
            self.cov_in = g;
            self.set_chol(c.into_l());
        }
    }

    /// The GP time shift to `t_new` (any length): condition the time-extended prior on the
    /// current posterior as an (unknown) likelihood over `t_old = self.t`. `bounds` clips the
    /// shifted mean (`mean_fn + M_new`). See the module docs for the equations.
    pub fn shift_to(
        &mut self,
        t_new: &[f64],
        anneal: f64,
        bounds: Option<(&[f64], &[f64])>,
    ) -> Result<()> {
        let key = ShiftKey::of(&self.t, t_new);
        let cached = match (&self.shift_cache, key) {
            (Some((k, ..)), Some(key)) => k.matches(&key),
            _ => false,
        };
        if !cached {
            let (a, k_pp, k_nn) = self.shift_operators(t_new)?;
            self.shift_cache = key.map(|k| (k, a, k_pp, k_nn));
        }
        let (m_new, cov_new) = match &self.shift_cache {
            Some((_, a, k_pp, k_nn)) => {
                self.apply_shift(a, k_pp, k_nn, t_new.len(), anneal, bounds)
            }
            None => self.shifted_moments(t_new, anneal, bounds)?,
        };
        self.t = t_new.to_vec();
        self.mean = m_new;
        self.set_cov_in(cov_new)
    }

    /// The shifted moments `(M_new [T_new, d], Σ_new [T_new, T_new])` without changing `self`.
    pub fn shifted_moments(
        &self,
        t_new: &[f64],
        anneal: f64,
        bounds: Option<(&[f64], &[f64])>,
    ) -> Result<(Vec<f64>, Mat<f64>)> {
        let (a, k_pp, k_nn) = self.shift_operators(t_new)?;
        Ok(self.apply_shift(&a, &k_pp, &k_nn, t_new.len(), anneal, bounds))
    }

    /// `(A = K_np K_pp⁻¹, K_pp, K_nn)` for a shift from `self.t` to `t_new`.
    fn shift_operators(&self, t_new: &[f64]) -> Result<(Mat<f64>, Mat<f64>, Mat<f64>)> {
        let k_pp = self.kernel.gram(&self.t);
        let l_pp = factor("time shift K_pp", &k_pp)?;
        let k_np = self.kernel.cross(t_new, &self.t);
        // Aᵀ = K_pp⁻¹ K_pn, A = K_np K_pp⁻¹  [T_new, T_old]
        let a_t = l_pp.solve(k_np.transpose());
        Ok((a_t.transpose().to_owned(), k_pp, self.kernel.gram(t_new)))
    }

    fn apply_shift(
        &self,
        a: &Mat<f64>,
        k_pp: &Mat<f64>,
        k_nn: &Mat<f64>,
        n_new: usize,
        anneal: f64,
        bounds: Option<(&[f64], &[f64])>,
    ) -> (Vec<f64>, Mat<f64>) {
        let d = self.d;
        let t_new_len = n_new;
        let n_old = self.t.len();
        let m_old = Mat::from_fn(n_old, d, |i, j| self.mean[i * d + j]);
        let m_new = linalg::mm(a.as_ref(), m_old.as_ref());
        let mut mean = vec![0.0; t_new_len * d];
        for i in 0..t_new_len {
            for j in 0..d {
                let mut v = m_new[(i, j)] + self.mean_fn[j];
                if let Some((lo, hi)) = bounds {
                    v = v.clamp(lo[j], hi[j]);
                }
                mean[i * d + j] = v - self.mean_fn[j];
            }
        }
        let diff = k_pp - &self.cov_in;
        let a_diff = linalg::mm(a.as_ref(), diff.as_ref());
        let mut cov = k_nn - linalg::mm(a_diff.as_ref(), a.transpose()) * faer::Scale(anneal);
        for i in 0..t_new_len {
            cov[(i, i)] += self.shift_jitter * self.kernel.variance;
        }
        linalg::symmetrize(cov.as_mut());
        (mean, cov)
    }

    /// GP regression of the prior on noisy observations `y` (`[len(t_obs), d]` row-major, actions
    /// including `mean_fn`) at times `t_obs` with noise variance `noise` (in units of the row
    /// covariance): sets `M` and `Σ_in` to the posterior at `self.t`. Used to build reference
    /// posteriors (tests, figures) and to warm-start from a given action sequence.
    pub fn condition(&mut self, t_obs: &[f64], y: &[f64], noise: f64) -> Result<()> {
        let d = self.d;
        let m = t_obs.len();
        if y.len() != m * d {
            return Err(ControlError::ShapeMismatch {
                op: "MatrixNormal::condition",
                expected: m * d,
                got: y.len(),
            });
        }
        let mut k_oo = self.kernel.gram(t_obs);
        for i in 0..m {
            k_oo[(i, i)] += noise;
        }
        let l = factor("conditioning Gram", &k_oo)?;
        let k_to = self.kernel.cross(&self.t, t_obs);
        let yc = Mat::from_fn(m, d, |i, j| y[i * d + j] - self.mean_fn[j]);
        let alpha = l.solve(yc.as_ref());
        let mean = linalg::mm(k_to.as_ref(), alpha.as_ref());
        let v = l.solve(k_to.transpose());
        let mut cov = self.kernel.gram(&self.t) - linalg::mm(k_to.as_ref(), v.as_ref());
        linalg::symmetrize(cov.as_mut());
        let n = self.t.len();
        self.mean = (0..n * d).map(|i| mean[(i / d, i % d)]).collect();
        self.set_cov_in(cov)
    }
}
