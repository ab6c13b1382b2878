//! Stationary kernels over continuous time `t = dt · index` for the Gaussian-process action prior
//! (CoRL 2022, `ppi/policies.py`: `SquaredExponentialKernel`, `Matern{12,32,52}Kernel`,
//! `PeriodicKernel`, `WhiteNoiseKernel`).
//!
//! Matrices ([`TimeKernel::cross`], [`TimeKernel::gram`]) are computed by `gprl_gp`'s kernels,
//! built through [`gprl_gp::kernels::KernelSpec::build`] on inputs `[N, 1]`; white noise (not a
//! `gprl_gp` kernel) and the pointwise [`TimeKernel::eval`] use the closed forms (variance `σ`,
//! lengthscale `ℓ`, `r = |t − t'|`), which `tests/kernels_vs_gp.rs` checks against `gprl_gp` to
//! 1e-12. These matrices are built once per prior and per (cached) time shift, never per sample.

use faer::Mat;
use gprl_gp::kernels::KernelSpec;
use serde::{Deserialize, Serialize};

/// The kernel family of a time prior.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum TimeKernelKind {
    /// White noise: `σ [t = t']` (independent actions; the "independent Gaussian" prior).
    White,
    /// Squared exponential `σ exp(−r²/(2ℓ²))`.
    Se,
    /// Matérn 1/2 `σ exp(−r/ℓ)`.
    Matern12,
    /// Matérn 3/2 `σ (1 + √3 r/ℓ) exp(−√3 r/ℓ)`.
    Matern32,
    /// Matérn 5/2 `σ (1 + √5 r/ℓ + 5r²/(3ℓ²)) exp(−√5 r/ℓ)`.
    Matern52,
    /// Periodic `σ exp(−2 sin²(π r / p)/ℓ²)`.
    Periodic,
}

/// A time kernel with its hyperparameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TimeKernel {
    /// Family.
    pub kind: TimeKernelKind,
    /// Lengthscale ℓ in seconds (> 0).
    pub lengthscale: f64,
    /// Variance σ (the reference code's kernel scale, 1000 in MPC).
    pub variance: f64,
    /// Period p in seconds (periodic only).
    pub period: f64,
    /// Relative diagonal jitter added to Gram matrices `k(t, t)` (times `variance`).
    pub jitter: f64,
}

impl TimeKernel {
    /// A kernel with the default jitter of its family (1e-3 for the very smooth SE and periodic
    /// kernels, as in the reference code; 1e-6 for the others; none for white noise).
    pub fn new(kind: TimeKernelKind, lengthscale: f64, variance: f64, period: f64) -> Self {
        let jitter = match kind {
            TimeKernelKind::White => 0.0,
            TimeKernelKind::Se | TimeKernelKind::Periodic => 1e-3,
            _ => 1e-6,
        };
        Self {
            kind,
            lengthscale,
            variance,
            period,
            jitter,
        }
    }

    /// `k(t, t')` for one pair.
    #[inline]
    pub fn eval(&self, t1: f64, t2: f64) -> f64 {
        let r = (t1 - t2).abs();
        let l = self.lengthscale;
        let s = self.variance;
        match self.kind {
            TimeKernelKind::White => {
                if r <= 1e-9 * (1.0 + t1.abs()) {
                    s
                } else {
                    0.0
                }
            }
            TimeKernelKind::Se => s * (-0.5 * (r / l).powi(2)).exp(),
            TimeKernelKind::Matern12 => s * (-r / l).exp(),
            TimeKernelKind::Matern32 => {
                let a = 3f64.sqrt() * r / l;
                s * (1.0 + a) * (-a).exp()
            }
            TimeKernelKind::Matern52 => {
                let a = 5f64.sqrt() * r / l;
                s * (1.0 + a + a * a / 3.0) * (-a).exp()
            }
            TimeKernelKind::Periodic => {
                let sn = (std::f64::consts::PI * r / self.period).sin();
                s * (-2.0 * sn * sn / (l * l)).exp()
            }
        }
    }

    /// The equivalent `gprl_gp` kernel description (`None` for white noise). The periodic
    /// kernel here is `exp(−2 sin²(π r/p)/ℓ²)` (CoRL 2022 / GPyTorch form), GPflow's with ℓ/2.
    pub fn spec(&self) -> Option<KernelSpec> {
        let (l, v) = (vec![self.lengthscale], Some(self.variance));
        Some(match self.kind {
            TimeKernelKind::White => return None,
            TimeKernelKind::Se => KernelSpec::SquaredExponential {
                lengthscales: l,
                variance: v,
            },
            TimeKernelKind::Matern12 => KernelSpec::Matern12 {
                lengthscales: l,
                variance: v,
            },
            TimeKernelKind::Matern32 => KernelSpec::Matern32 {
                lengthscales: l,
                variance: v,
            },
            TimeKernelKind::Matern52 => KernelSpec::Matern52 {
                lengthscales: l,
                variance: v,
            },
            TimeKernelKind::Periodic => KernelSpec::Periodic {
                lengthscales: vec![0.5 * self.lengthscale],
                period: self.period,
                variance: v,
            },
        })
    }

    /// Cross-covariance `k(t1, t2)`, `[len(t1), len(t2)]`, without jitter.
    pub fn cross(&self, t1: &[f64], t2: &[f64]) -> Mat<f64> {
        if let Some(k) = self.spec().and_then(|s| s.build().ok()) {
            let x1 = Mat::from_fn(t1.len(), 1, |i, _| t1[i]);
            let x2 = Mat::from_fn(t2.len(), 1, |i, _| t2[i]);
            // one-column inputs for a one-lengthscale kernel: the shapes always match (the
            // closed form below is the fallback either way)
            if let Ok(k) = k.k(x1.as_ref(), x2.as_ref()) {
                return k;
            }
        }
        Mat::from_fn(t1.len(), t2.len(), |i, j| self.eval(t1[i], t2[j]))
    }

    /// Gram matrix `k(t, t) + jitter · σ · I`.
    pub fn gram(&self, t: &[f64]) -> Mat<f64> {
        let mut k = self.cross(t, t);
        for i in 0..t.len() {
            k[(i, i)] += self.jitter * self.variance;
        }
        k
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kernels_are_one_at_zero_lag_and_decay() {
        for kind in [
            TimeKernelKind::Se,
            TimeKernelKind::Matern12,
            TimeKernelKind::Matern32,
            TimeKernelKind::Matern52,
            TimeKernelKind::White,
        ] {
            let k = TimeKernel::new(kind, 0.5, 2.0, 1.0);
            assert!((k.eval(0.3, 0.3) - 2.0).abs() < 1e-14);
            assert!(k.eval(0.0, 0.2) >= k.eval(0.0, 0.4));
            assert!(k.eval(0.0, 5.0) < 1e-3);
        }
        let p = TimeKernel::new(TimeKernelKind::Periodic, 0.5, 1.0, 0.7);
        assert!((p.eval(0.1, 0.8) - 1.0).abs() < 1e-12);
        // Matérn 3/2 at r = ℓ: (1 + √3) e^{−√3}
        let m = TimeKernel::new(TimeKernelKind::Matern32, 2.0, 1.0, 1.0);
        assert!((m.eval(0.0, 2.0) - (1.0 + 3f64.sqrt()) * (-(3f64.sqrt())).exp()).abs() < 1e-14);
    }
}
