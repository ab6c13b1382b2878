//! The stationary heteroscedastic policy head of coherent soft imitation learning (Watson, Huang
//! & Heess 2023, "Coherent soft imitation learning", Section 4 and Appendix F; reference code
//! google-deepmind/csil `sil/networks.py`, `StationaryFeatures` and
//! `StationaryHeteroskedasticNormalTanhDistribution`, architecture `hetstattri`), after
//! Meronen et al. 2021, "Periodic activation functions induce stationarity".
//!
//! Per row, from the `k` bottleneck outputs `x` of an ELU trunk:
//!
//! * `z = (x ⊙ e^ℓ) W` (`W` `[k, F/2]`, trainable, N(0, 1) init; `ℓ` the trainable
//!   log-lengthscales, init −5: the reference's `inputs @ diag(exp(ℓ)) @ W`);
//! * features `φ = [tri(z + π/4), tri(z − π/4)] / √F` with the triangle wave
//!   `tri(x) = 1.1107207345 · (x − π n)(−1)^n`, `n = ⌊x/π + ½⌋`;
//! * mean `μ_c = φ · W_μ[:, c]` (`W_μ` `[F, d]`, init 0);
//! * heteroscedastic std `σ_c = √v₀ · tanh(√(ε + ‖L_cᵀ φ‖²))` with a lower-triangular factor
//!   `L_c` (`[F, F]`, init the identity) per action dimension, `v₀ = 0.75` (`prior_variance`),
//!   `ε = 1e-5` (`MIN_VAR`).
//!
//! The reverse pass takes cotangents of `μ` and `σ`; with `features_through_std = false` the
//! std's cotangent reaches only `L` (the reference's `faithful_distributions`, where the
//! features inside the variance are stop-gradiented). The tanh squash and the Gaussian's
//! likelihood are [`crate::TanhGaussian`]'s, on `ln σ`.

// Index loops mirror the formulas (rows, features, action dimensions).
#![allow(clippy::needless_range_loop)]

use crate::error::check_len;
use crate::{Float, NnError, Result};
use rand::Rng;
use rand_distr::StandardNormal;

/// `π / (2√2)`, the reference's scale of the triangle wave (unit second moment).
pub const TRIANGLE_SCALE: f64 = 1.110_720_734_5;
/// The reference's `MIN_VAR` (1e-5) inside the std.
pub const MIN_VAR: f64 = 1e-5;
/// The reference's `prior_variance` of `hetstattri` (0.75).
pub const PRIOR_VARIANCE: f64 = 0.75;

/// The triangle wave `tri(x)` and its derivative (±1.1107, the wave's slope; at the kinks the
/// right-hand one).
pub fn triangle(x: f64) -> (f64, f64) {
    let n = (x / std::f64::consts::PI + 0.5).floor();
    let sign = if (n as i64).rem_euclid(2) == 0 {
        1.0
    } else {
        -1.0
    };
    (
        TRIANGLE_SCALE * (x - std::f64::consts::PI * n) * sign,
        TRIANGLE_SCALE * sign,
    )
}

/// Shape of a [`StationaryHead`]: `k` inputs, `F` features (even), `d` action dimensions.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct StationaryShape {
    /// Bottleneck width `k` (the trunk's output).
    pub inputs: usize,
    /// Feature count `F` (even: `F/2` frequencies, two phases each).
    pub features: usize,
    /// Action dimension `d`.
    pub actions: usize,
}

impl StationaryShape {
    fn validate(&self) -> Result<()> {
        if self.inputs == 0 || self.actions == 0 || self.features < 2 || self.features % 2 != 0 {
            return Err(NnError::Invalid {
                what: "stationary head shape",
                why: format!("{self:?}: inputs and actions must be >= 1, features even and >= 2"),
            });
        }
        Ok(())
    }
    /// Offsets of `W`, `ℓ`, `W_μ`, `L` in the flat parameter vector and its length.
    fn offsets(&self) -> (usize, usize, usize, usize, usize) {
        let (k, f, d) = (self.inputs, self.features, self.actions);
        let w = 0;
        let ls = w + k * f / 2;
        let wm = ls + k;
        let l = wm + f * d;
        (w, ls, wm, l, l + d * f * f)
    }
}

/// The head's parameters, flat: `W` (`[k, F/2]` row-major), `ℓ` (`[k]`), `W_μ` (`[F, d]`),
/// `L` (`[d, F, F]`, `L[c, i, j]` used for `i ≥ j` only; the strict upper triangle is kept at 0
/// and receives no gradient, as the reference's `jnp.tril`).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(bound = "T: Float")]
pub struct StationaryHead<T: Float = f32> {
    /// The shape.
    pub shape: StationaryShape,
    /// All parameters (layout above).
    pub params: Vec<T>,
}

/// Buffers of one forward pass of a [`StationaryHead`], kept for its reverse pass.
#[derive(Clone, Debug, Default)]
pub struct StationaryCache<T: Float = f32> {
    batch: usize,
    x: Vec<T>,
    /// `x ⊙ e^ℓ`.
    xs: Vec<T>,
    /// Slopes of the triangle waves `[batch, F]`.
    slope: Vec<T>,
    /// Features `[batch, F]`.
    pub phi: Vec<T>,
    /// `L_cᵀ φ` `[batch, d, F]`.
    v: Vec<T>,
    /// `√(ε + ‖L_cᵀ φ‖²)` `[batch, d]`.
    r: Vec<T>,
    /// Means `[batch, d]`.
    pub mean: Vec<T>,
    /// Stds `[batch, d]`.
    pub std: Vec<T>,
    dphi: Vec<T>,
}

impl<T: Float> StationaryCache<T> {
    /// Rows of the last forward pass.
    pub fn batch(&self) -> usize {
        self.batch
    }
}

impl<T: Float> StationaryHead<T> {
    /// The reference's initialisation: `W ~ N(0, 1)`, `ℓ = −5`, `W_μ = 0`, `L_c = I`.
    pub fn new<R: Rng + ?Sized>(shape: StationaryShape, rng: &mut R) -> Result<Self> {
        shape.validate()?;
        let (w, ls, wm, l, n) = shape.offsets();
        let mut params = vec![T::ZERO; n];
        for p in &mut params[w..ls] {
            *p = T::from_f64(rng.sample::<f64, _>(StandardNormal));
        }
        for p in &mut params[ls..wm] {
            *p = T::from_f64(-5.0);
        }
        let f = shape.features;
        for c in 0..shape.actions {
            for i in 0..f {
                params[l + c * f * f + i * f + i] = T::ONE;
            }
        }
        Ok(Self { shape, params })
    }

    /// Number of parameters.
    pub fn num_params(&self) -> usize {
        self.shape.offsets().4
    }

    /// Check the parameter vector against the shape (a deserialised head).
    pub fn validate(&self) -> Result<()> {
        self.shape.validate()?;
        check_len(
            "stationary head params",
            self.num_params(),
            self.params.len(),
        )
    }

    /// Forward `[batch, k]` inputs: features, means and stds into `cache`.
    pub fn forward(&self, x: &[T], batch: usize, cache: &mut StationaryCache<T>) -> Result<()> {
        self.validate()?;
        let StationaryShape {
            inputs: k,
            features: f,
            actions: d,
        } = self.shape;
        check_len("stationary head input", batch * k, x.len())?;
        let (w0, ls0, wm0, l0, _) = self.shape.offsets();
        let p = &self.params;
        let h = f / 2;
        let inv = T::from_f64(1.0 / (f as f64).sqrt());
        let q = std::f64::consts::FRAC_PI_4;
        let s0 = T::from_f64(PRIOR_VARIANCE.sqrt());
        let eps = T::from_f64(MIN_VAR);
        let c = cache;
        c.batch = batch;
        c.x.clear();
        c.x.extend_from_slice(x);
        c.xs.clear();
        c.slope.clear();
        c.phi.clear();
        c.v.clear();
        c.r.clear();
        c.mean.clear();
        c.std.clear();
        let mut z = vec![T::ZERO; h];
        for b in 0..batch {
            for i in 0..k {
                c.xs.push(x[b * k + i] * p[ls0 + i].exp());
            }
            z.iter_mut().for_each(|v| *v = T::ZERO);
            for i in 0..k {
                let xi = c.xs[b * k + i];
                let row = &p[w0 + i * h..w0 + (i + 1) * h];
                for (zj, wij) in z.iter_mut().zip(row) {
                    *zj += xi * *wij;
                }
            }
            let base = c.phi.len();
            c.phi.resize(base + f, T::ZERO);
            c.slope.resize(base + f, T::ZERO);
            for (j, zj) in z.iter().enumerate() {
                let (t1, s1) = triangle(zj.to_f64() + q);
                let (t2, s2) = triangle(zj.to_f64() - q);
                c.phi[base + j] = T::from_f64(t1) * inv;
                c.phi[base + h + j] = T::from_f64(t2) * inv;
                c.slope[base + j] = T::from_f64(s1);
                c.slope[base + h + j] = T::from_f64(s2);
            }
            let phi = &c.phi[base..base + f];
            for a in 0..d {
                let mut m = T::ZERO;
                for (i, ph) in phi.iter().enumerate() {
                    m += *ph * p[wm0 + i * d + a];
                }
                c.mean.push(m);
                let la = &p[l0 + a * f * f..l0 + (a + 1) * f * f];
                let mut sq = T::ZERO;
                for j in 0..f {
                    let mut v = T::ZERO;
                    for i in j..f {
                        v += la[i * f + j] * phi[i];
                    }
                    c.v.push(v);
                    sq += v * v;
                }
                let r = (eps + sq).sqrt();
                c.r.push(r);
                c.std.push(s0 * r.tanh());
            }
        }
        Ok(())
    }

    /// Reverse pass: from `∂L/∂μ` and `∂L/∂σ` (`[batch, d]`) of the cached forward pass, write
    /// `∂L/∂θ` into `grad` (overwritten) and `∂L/∂x` into `grad_input` (`[batch, k]`). With
    /// `features_through_std = false`, `∂L/∂σ` reaches `L` only (the faithful loss's stop-gradient
    /// on the features inside the variance).
    pub fn backward(
        &self,
        cache: &mut StationaryCache<T>,
        d_mean: &[T],
        d_std: &[T],
        features_through_std: bool,
        grad: &mut [T],
        grad_input: &mut [T],
    ) -> Result<()> {
        let StationaryShape {
            inputs: k,
            features: f,
            actions: d,
        } = self.shape;
        let c = cache;
        let batch = c.batch;
        if c.mean.len() != batch * d || c.phi.len() != batch * f {
            return Err(NnError::NoForward);
        }
        check_len("d_mean", batch * d, d_mean.len())?;
        check_len("d_std", batch * d, d_std.len())?;
        check_len("stationary head grad", self.num_params(), grad.len())?;
        check_len("stationary head grad_input", batch * k, grad_input.len())?;
        let (w0, ls0, wm0, l0, _) = self.shape.offsets();
        let p = &self.params;
        let h = f / 2;
        let inv = T::from_f64(1.0 / (f as f64).sqrt());
        let s0 = T::from_f64(PRIOR_VARIANCE.sqrt());
        grad.iter_mut().for_each(|g| *g = T::ZERO);
        c.dphi.clear();
        c.dphi.resize(f, T::ZERO);
        let mut dz = vec![T::ZERO; h];
        for b in 0..batch {
            let phi = &c.phi[b * f..(b + 1) * f];
            c.dphi.iter_mut().for_each(|v| *v = T::ZERO);
            for a in 0..d {
                let dm = d_mean[b * d + a];
                for (i, ph) in phi.iter().enumerate() {
                    grad[wm0 + i * d + a] += *ph * dm;
                    c.dphi[i] += p[wm0 + i * d + a] * dm;
                }
                // σ = s0 tanh(r), r = √(ε + Σ v²): ∂σ/∂v_j = s0 (1 − tanh² r) v_j / r.
                let r = c.r[b * d + a];
                let t = r.tanh();
                let dq = d_std[b * d + a] * s0 * (T::ONE - t * t) / r;
                let la = &p[l0 + a * f * f..l0 + (a + 1) * f * f];
                let v = &c.v[(b * d + a) * f..(b * d + a + 1) * f];
                for j in 0..f {
                    let dv = dq * v[j];
                    if dv == T::ZERO {
                        continue;
                    }
                    for i in j..f {
                        grad[l0 + a * f * f + i * f + j] += phi[i] * dv;
                        if features_through_std {
                            c.dphi[i] += la[i * f + j] * dv;
                        }
                    }
                }
            }
            for j in 0..h {
                dz[j] =
                    (c.slope[b * f + j] * c.dphi[j] + c.slope[b * f + h + j] * c.dphi[h + j]) * inv;
            }
            for i in 0..k {
                let xs = c.xs[b * k + i];
                let row = &p[w0 + i * h..w0 + (i + 1) * h];
                let mut dxs = T::ZERO;
                for j in 0..h {
                    grad[w0 + i * h + j] += xs * dz[j];
                    dxs += row[j] * dz[j];
                }
                // xs = x e^ℓ
                grad[ls0 + i] += dxs * xs;
                grad_input[b * k + i] = dxs * p[ls0 + i].exp();
            }
        }
        Ok(())
    }
}
