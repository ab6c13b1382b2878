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
use crate::float::mat;
use crate::{Float, NnError, Result};
use faer::Accum;
use rand::Rng;
use rand_distr::StandardNormal;

/// `π / (2√2)`, the reference's scale of the triangle wave (unit second moment).
pub const TRIANGLE_SCALE: f64 = 1.110_720_734_5;
/// The reference's `MIN_VAR` (1e-5) inside the std.
pub const MIN_VAR: f64 = 1e-5;
/// The reference's `prior_variance` of `hetstattri` (0.75).
pub const PRIOR_VARIANCE: f64 = 0.75;

/// `1.5 · 2⁵²`: `(y + ROUND) − ROUND` is `y` rounded to the nearest integer for `|y| < 2⁵¹`.
const ROUND: f64 = 6_755_399_441_055_744.0;

/// `⌊y⌋` without libm (`floor` is a library call on the baseline x86-64 target, and was two thirds
/// of the head's forward pass) and without branches, so that a batch of them vectorises: exact
/// for `|y| < 2⁵¹`; beyond, `y` itself (an integer from `2⁵²` on).
#[inline(always)]
fn floor_branchless(y: f64) -> f64 {
    let r = (y + ROUND) - ROUND;
    let r = r - if r > y { 1.0 } else { 0.0 };
    if y.abs() < 2_251_799_813_685_248.0 {
        r
    } else {
        y
    }
}

/// The triangle wave `tri(x)` and its derivative (±1.1107, the wave's slope; at the kinks the
/// right-hand one).
#[inline(always)]
pub fn triangle(x: f64) -> (f64, f64) {
    let n = floor_branchless(x / std::f64::consts::PI + 0.5);
    // (−1)ⁿ: n/2 minus its floor is 0 for even n, ½ for odd n
    let half = 0.5 * n;
    let sign = 1.0 - 4.0 * (half - floor_branchless(half));
    (
        TRIANGLE_SCALE * (x - std::f64::consts::PI * n) * sign,
        TRIANGLE_SCALE * sign,
    )
}

/// The two phases' features `tri(z ± π/4) / √F` and slopes of `[batch, F/2]` pre-activations
/// into `[batch, F]` rows (first half `+π/4`, second `−π/4`), compiled for AVX2 where the CPU has
/// it (the same bits in every variant).
fn triangle_features<T: Float>(z: &[T], h: usize, phi: &mut [T], slope: &mut [T]) {
    #[inline(always)]
    fn body<T: Float>(z: &[T], h: usize, phi: &mut [T], slope: &mut [T]) {
        let q = std::f64::consts::FRAC_PI_4;
        let inv = T::from_f64(1.0 / ((2 * h) as f64).sqrt());
        for ((zr, pr), sr) in z
            .chunks_exact(h)
            .zip(phi.chunks_exact_mut(2 * h))
            .zip(slope.chunks_exact_mut(2 * h))
        {
            let (p1, p2) = pr.split_at_mut(h);
            let (s1, s2) = sr.split_at_mut(h);
            for ((((zj, p1), p2), s1), s2) in zr.iter().zip(p1).zip(p2).zip(s1).zip(s2) {
                let zj = zj.to_f64();
                let (t1, d1) = triangle(zj + q);
                let (t2, d2) = triangle(zj - q);
                *p1 = T::from_f64(t1) * inv;
                *p2 = T::from_f64(t2) * inv;
                *s1 = T::from_f64(d1);
                *s2 = T::from_f64(d2);
            }
        }
    }
    crate::float::dispatch_wide!(body::<T>(z, h, phi, slope)
        with (z: &[T], h: usize, phi: &mut [T], slope: &mut [T]))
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

/// Buffers of one forward pass of a [`StationaryHead`], kept for its reverse pass (and the
/// scratch of both passes, so that a step allocates nothing once the buffers have grown).
#[derive(Clone, Debug, Default)]
pub struct StationaryCache<T: Float = f32> {
    batch: usize,
    /// `x ⊙ e^ℓ` `[batch, k]`.
    xs: Vec<T>,
    /// `z = (x ⊙ e^ℓ) W` `[batch, F/2]`; in the reverse pass its cotangent.
    z: Vec<T>,
    /// Slopes of the triangle waves `[batch, F]`.
    slope: Vec<T>,
    /// Features `[batch, F]`.
    pub phi: Vec<T>,
    /// `L_cᵀ φ` `[d, batch, F]` (one `[batch, F]` block per action dimension).
    v: Vec<T>,
    /// `√(ε + ‖L_cᵀ φ‖²)` `[batch, d]`.
    r: Vec<T>,
    /// Means `[batch, d]`.
    pub mean: Vec<T>,
    /// Stds `[batch, d]`.
    pub std: Vec<T>,
    /// Reverse-pass scratch: `∂L/∂φ` `[batch, F]`, `∂L/∂(L_cᵀφ)` `[batch, F]`, `∂L/∂xs`
    /// `[batch, k]`, `∂L/∂L_c` `[F, F]`.
    dphi: Vec<T>,
    dv: Vec<T>,
    dxs: Vec<T>,
    dl: Vec<T>,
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

    /// Check the parameter vector against the shape and the strict upper triangles of the
    /// `L_c` against zero (a deserialised head; the passes use `L_c` as a dense matrix).
    pub fn validate(&self) -> Result<()> {
        self.shape.validate()?;
        check_len(
            "stationary head params",
            self.num_params(),
            self.params.len(),
        )?;
        let (_, _, _, l0, _) = self.shape.offsets();
        let f = self.shape.features;
        for (a, la) in self.params[l0..].chunks_exact(f * f).enumerate() {
            for i in 0..f {
                if la[i * f + i + 1..(i + 1) * f].iter().any(|v| *v != T::ZERO) {
                    return Err(NnError::Invalid {
                        what: "stationary head params",
                        why: format!(
                            "the scale factor L_{a} has a non-zero entry above its diagonal in \
                             row {i} (it must be lower triangular)"
                        ),
                    });
                }
            }
        }
        Ok(())
    }

    /// Forward `[batch, k]` inputs: features, means and stds into `cache`. The three linear
    /// maps (`z`, `μ`, `L_cᵀφ`) are batched matrix products (the strict upper triangle of `L_c`
    /// is zero, so the dense product is the triangular one).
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
        let s0 = T::from_f64(PRIOR_VARIANCE.sqrt());
        let eps = T::from_f64(MIN_VAR);
        let c = cache;
        c.batch = batch;
        c.xs.clear();
        for row in x.chunks_exact(k) {
            for (xi, li) in row.iter().zip(&p[ls0..wm0]) {
                c.xs.push(*xi * li.exp());
            }
        }
        refill(&mut c.z, batch * h);
        T::gemm(
            &mut c.z,
            mat(&c.xs, batch, k),
            mat(&p[w0..ls0], k, h),
            Accum::Replace,
        );
        refill(&mut c.phi, batch * f);
        refill(&mut c.slope, batch * f);
        triangle_features(&c.z, h, &mut c.phi, &mut c.slope);
        refill(&mut c.mean, batch * d);
        T::gemm(
            &mut c.mean,
            mat(&c.phi, batch, f),
            mat(&p[wm0..l0], f, d),
            Accum::Replace,
        );
        refill(&mut c.v, d * batch * f);
        for a in 0..d {
            let la = &p[l0 + a * f * f..l0 + (a + 1) * f * f];
            let va = &mut c.v[a * batch * f..(a + 1) * batch * f];
            T::gemm(va, mat(&c.phi, batch, f), mat(la, f, f), Accum::Replace);
        }
        refill(&mut c.r, batch * d);
        refill(&mut c.std, batch * d);
        for a in 0..d {
            for b in 0..batch {
                let v = &c.v[(a * batch + b) * f..(a * batch + b + 1) * f];
                let sq = v.iter().fold(T::ZERO, |acc, vj| acc + *vj * *vj);
                let r = (eps + sq).sqrt();
                c.r[b * d + a] = r;
                c.std[b * d + a] = s0 * r.tanh();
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
        // W_μ: φᵀ ∂μ; ∂φ = ∂μ W_μᵀ.
        T::gemm(
            &mut grad[wm0..l0],
            mat(&c.phi, batch, f).transpose(),
            mat(d_mean, batch, d),
            Accum::Replace,
        );
        refill(&mut c.dphi, batch * f);
        T::gemm(
            &mut c.dphi,
            mat(d_mean, batch, d),
            mat(&p[wm0..l0], f, d).transpose(),
            Accum::Replace,
        );
        // σ = s0 tanh(r), r = √(ε + Σ v²): ∂σ/∂v_j = s0 (1 − tanh² r) v_j / r; then
        // ∂L_c = φᵀ ∂v (its strict upper triangle dropped) and ∂φ += ∂v L_cᵀ.
        refill(&mut c.dv, batch * f);
        refill(&mut c.dl, f * f);
        for a in 0..d {
            for b in 0..batch {
                let r = c.r[b * d + a];
                let t = r.tanh();
                let dq = d_std[b * d + a] * s0 * (T::ONE - t * t) / r;
                let v = &c.v[(a * batch + b) * f..(a * batch + b + 1) * f];
                for (dvj, vj) in c.dv[b * f..(b + 1) * f].iter_mut().zip(v) {
                    *dvj = dq * *vj;
                }
            }
            T::gemm(
                &mut c.dl,
                mat(&c.phi, batch, f).transpose(),
                mat(&c.dv, batch, f),
                Accum::Replace,
            );
            let gl = &mut grad[l0 + a * f * f..l0 + (a + 1) * f * f];
            for i in 0..f {
                for j in 0..f {
                    gl[i * f + j] = if j <= i { c.dl[i * f + j] } else { T::ZERO };
                }
            }
            if features_through_std {
                let la = &p[l0 + a * f * f..l0 + (a + 1) * f * f];
                T::gemm(
                    &mut c.dphi,
                    mat(&c.dv, batch, f),
                    mat(la, f, f).transpose(),
                    Accum::Add,
                );
            }
        }
        // through the triangle waves: ∂z_j = (s⁺_j ∂φ_j + s⁻_j ∂φ_{h+j}) / √F
        refill(&mut c.z, batch * h);
        for b in 0..batch {
            for j in 0..h {
                c.z[b * h + j] = (c.slope[b * f + j] * c.dphi[b * f + j]
                    + c.slope[b * f + h + j] * c.dphi[b * f + h + j])
                    * inv;
            }
        }
        // W: xsᵀ ∂z; ∂xs = ∂z Wᵀ; xs = x e^ℓ.
        T::gemm(
            &mut grad[w0..ls0],
            mat(&c.xs, batch, k).transpose(),
            mat(&c.z, batch, h),
            Accum::Replace,
        );
        refill(&mut c.dxs, batch * k);
        T::gemm(
            &mut c.dxs,
            mat(&c.z, batch, h),
            mat(&p[w0..ls0], k, h).transpose(),
            Accum::Replace,
        );
        for i in 0..k {
            let e = p[ls0 + i].exp();
            let mut gl = T::ZERO;
            for b in 0..batch {
                let dxs = c.dxs[b * k + i];
                gl += dxs * c.xs[b * k + i];
                grad_input[b * k + i] = dxs * e;
            }
            grad[ls0 + i] = gl;
        }
        Ok(())
    }
}

/// Clear `v` and fill it with `n` zeros (no allocation once it has grown to `n`).
fn refill<T: Float>(v: &mut Vec<T>, n: usize) {
    v.clear();
    v.resize(n, T::ZERO);
}
