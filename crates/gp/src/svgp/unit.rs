//! One sparse variational GP unit (Hensman, Matthews & Ghahramani 2015; GPflow `SVGP` with
//! `whiten=True`, GPyTorch `VariationalStrategy` + `CholeskyVariationalDistribution`) as a fused
//! operation with a hand-derived reverse mode.
//!
//! Whitened parametrisation: `u = L v`, `Kzz + jitter·I = L Lᵀ`, `q(v) = N(m, S Sᵀ)` with `S`
//! lower triangular. Its diagonal has a free sign, as in GPyTorch and GPflow (the KL uses
//! `log S_ii²`), so no transform is involved.
//!
//! Forward, for inputs `X [B, D]`:
//! ```text
//! A = L⁻¹ Kzx            [M, B]
//! C = Sᵀ A               [M, B]
//! μ = Aᵀ m + μ₀(X)
//! σ² = kdiag(X) + jitter − Σ_i A_ib² + Σ_i C_ib²
//! ```
//! (GPyTorch adds the same jitter to `Kzz` and to the prior variance of the data.)
//!
//! Reverse, given `μ̄, σ̄²`:
//! ```text
//! m̄ = A μ̄,   Cv = C diag(σ̄²),   S̄ = 2 tril(A Cvᵀ)
//! Ā = m μ̄ᵀ − 2 A diag(σ̄²) + 2 S Cv
//! K̄zx = W = L⁻ᵀ Ā,   L̄ = −tril(W Aᵀ),   K̄zz = chol_rev(L, L̄)
//! ```
//! then the kernel's own backward for `Kzz`, `Kzx` and `kdiag` (hyperparameters, `Z`, and `X`
//! when a deep GP needs `∂/∂X`). Every product is a faer level-3 kernel (`Par::Seq`); there is no
//! `M × M` inverse and no `M × M` triangular solve (the Cholesky reverse is the blocked one of
//! `linalg/cholrev.rs`). KL(q(v) ‖ N(0, I)) = ½(‖S‖²_F + ‖m‖² − M − Σ log S_ii²).

#![allow(clippy::needless_range_loop)] // index loops read closest to the formulas

use faer::linalg::matmul::triangular::BlockStructure;
use faer::prelude::ReborrowMut;
use std::collections::BTreeMap;

use faer::{Accum, Mat, MatMut, MatRef, Par};

use super::sekernel::FastSe;
use crate::error::{GpError, Result};
use crate::kernels::Kernel;
use crate::linalg::cholrev::{
    cholesky_rev_in_place, cholesky_rev_upper_zero, lower_grad_to_symmetric,
};
use crate::linalg::dispatch::multiversion;
use crate::linalg::simd::{dot8, sumsq8};
use crate::linalg::{
    llt_in_place, matmul, solve_lower_in_place, solve_upper_in_place, tri_matmul, JITTER_LADDER,
};
use crate::mean::MeanFunction;

/// A single-output whitened SVGP unit: kernel, inducing inputs, q(v), prior mean. Built checked
/// ([`SvgpUnit::new`], [`SvgpUnit::with_variational`]) and read through its accessors; the
/// models change it only through their checked setters and optimisers.
#[derive(Debug, Clone)]
pub struct SvgpUnit {
    /// Covariance function.
    pub(crate) kernel: Box<dyn Kernel>,
    /// Inducing inputs `Z [M, D]`.
    pub(crate) z: Mat<f64>,
    /// Whitened variational mean `m [M]`.
    pub(crate) q_mu: Vec<f64>,
    /// Lower-triangular `S [M, M]` with `q(v) = N(m, S Sᵀ)` (strict upper triangle zero).
    pub(crate) q_sqrt: Mat<f64>,
    /// Prior mean function.
    pub(crate) mean: Box<dyn MeanFunction>,
    /// Absolute jitter added to `Kzz` and to the prior variance (GPyTorch: 1e-6 in f64).
    pub(crate) jitter: f64,
}

/// Gradients of a unit, same shapes as its parameters (kernel and mean parameters unconstrained).
#[derive(Debug, Clone)]
pub struct UnitGrad {
    /// `∂/∂θ_kernel` (unconstrained).
    pub kernel: Vec<f64>,
    /// `∂/∂Z`.
    pub z: Mat<f64>,
    /// `∂/∂m`.
    pub q_mu: Vec<f64>,
    /// `∂/∂S` (lower triangle).
    pub q_sqrt: Mat<f64>,
    /// `∂/∂θ_mean`.
    pub mean: Vec<f64>,
}

impl UnitGrad {
    /// Zero gradient shaped like `unit`.
    pub(crate) fn zeros_like(unit: &SvgpUnit) -> Self {
        let m = unit.num_inducing();
        UnitGrad {
            kernel: vec![0.0; unit.kernel.n_params()],
            z: Mat::zeros(m, unit.z.ncols()),
            q_mu: vec![0.0; m],
            q_sqrt: Mat::zeros(m, m),
            mean: vec![0.0; unit.mean.n_params()],
        }
    }

    /// Sets every entry to zero (keeps the allocations).
    pub(crate) fn clear(&mut self) {
        self.kernel.fill(0.0);
        self.z.fill(0.0);
        self.q_mu.fill(0.0);
        self.q_sqrt.fill(0.0);
        self.mean.fill(0.0);
    }
}

/// Forward intermediates of a unit, kept for its backward pass (and reused between calls).
/// Cloning gives an empty cache (it is scratch space).
pub(crate) struct UnitCache {
    /// Cholesky factor of `Kzz + jitter·I` (plus any escalation).
    pub(crate) l: Mat<f64>,
    /// Extra jitter the escalation ladder had to add (0 normally).
    pub(crate) extra_jitter: f64,
    /// `A = L⁻¹ Kzx [M, B]`.
    pub(crate) a: Mat<f64>,
    /// `C = Sᵀ A [M, B]`.
    pub(crate) c: Mat<f64>,
    /// Predictive mean `[B]`.
    pub(crate) mean: Vec<f64>,
    /// Predictive marginal variance `[B]`.
    pub(crate) var: Vec<f64>,
    kzz: Mat<f64>,
    kzx: Mat<f64>,
    w: Mat<f64>,
    fast: Option<FastSe>,
    abar: Mat<f64>,
    cv: Mat<f64>,
    lbar: Mat<f64>,
    /// Whether the strict upper triangle of `lbar` is known to be zero.
    lbar_upper_zero: bool,
    dz: Mat<f64>,
    tmp: Mat<f64>,
    chol_buf: Option<faer::dyn_stack::MemBuffer>,
    chol_dim: usize,
}

impl Default for UnitCache {
    fn default() -> Self {
        let e = || Mat::zeros(0, 0);
        UnitCache {
            l: e(),
            extra_jitter: 0.0,
            a: e(),
            c: e(),
            mean: Vec::new(),
            var: Vec::new(),
            kzz: e(),
            kzx: e(),
            w: e(),
            fast: None,
            abar: e(),
            cv: e(),
            lbar: e(),
            lbar_upper_zero: false,
            dz: e(),
            tmp: e(),
            chol_buf: None,
            chol_dim: 0,
        }
    }
}

impl Clone for UnitCache {
    fn clone(&self) -> Self {
        UnitCache::default()
    }
}

impl std::fmt::Debug for UnitCache {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("UnitCache")
            .field("batch", &self.mean.len())
            .field("extra_jitter", &self.extra_jitter)
            .finish()
    }
}

fn ensure(m: &mut Mat<f64>, r: usize, c: usize) {
    if m.nrows() != r || m.ncols() != c {
        *m = Mat::zeros(r, c);
    }
}

impl SvgpUnit {
    /// A unit with kernel `kernel`, inducing inputs `z [M, D]`, prior mean `mean` and absolute
    /// jitter `jitter`, and `q(v) = N(0, I)` (GPyTorch's initialisation). Checks the shapes
    /// (kernel and mean input dimension = D, M ≥ 1) and finiteness.
    pub fn new(
        kernel: Box<dyn Kernel>,
        z: Mat<f64>,
        mean: Box<dyn MeanFunction>,
        jitter: f64,
    ) -> Result<Self> {
        let m = z.nrows();
        let unit = SvgpUnit {
            kernel,
            z,
            q_mu: vec![0.0; m],
            q_sqrt: Mat::identity(m, m),
            mean,
            jitter,
        };
        unit.validate()?;
        Ok(unit)
    }

    /// The unit with `q(v) = N(q_mu, S Sᵀ)`, `S` the lower triangle of `q_sqrt [M, M]`
    /// (`ShapeMismatch` / `NonFinite` otherwise).
    pub fn with_variational(mut self, q_mu: &[f64], q_sqrt: MatRef<'_, f64>) -> Result<Self> {
        self.set_variational(q_mu, q_sqrt)?;
        Ok(self)
    }

    /// Sets `q(v)` (see [`SvgpUnit::with_variational`]); the unit is unchanged on error.
    pub(crate) fn set_variational(&mut self, q_mu: &[f64], q_sqrt: MatRef<'_, f64>) -> Result<()> {
        let m = self.num_inducing();
        crate::error::check_dim("SvgpUnit::set_variational", "len(q_mu)", m, q_mu.len())?;
        if q_sqrt.nrows() != m || q_sqrt.ncols() != m {
            return Err(GpError::ShapeMismatch {
                op: "SvgpUnit::set_variational",
                expected: format!("q_sqrt [{m}, {m}]"),
                got: format!("[{}, {}]", q_sqrt.nrows(), q_sqrt.ncols()),
            });
        }
        let lower = Mat::from_fn(m, m, |i, j| if i >= j { q_sqrt[(i, j)] } else { 0.0 });
        crate::error::check_finite(
            "variational parameters",
            q_mu.iter().copied().chain(
                (0..m)
                    .flat_map(|j| (j..m).map(move |i| (i, j)))
                    .map(|(i, j)| lower[(i, j)]),
            ),
        )?;
        self.q_mu.copy_from_slice(q_mu);
        self.q_sqrt = lower;
        Ok(())
    }

    /// Number of inducing points M.
    pub fn num_inducing(&self) -> usize {
        self.z.nrows()
    }

    /// Input dimension D.
    pub fn input_dim(&self) -> usize {
        self.z.ncols()
    }

    /// The covariance function.
    pub fn kernel(&self) -> &dyn Kernel {
        self.kernel.as_ref()
    }

    /// The inducing inputs `Z [M, D]`.
    pub fn inducing_inputs(&self) -> MatRef<'_, f64> {
        self.z.as_ref()
    }

    /// The whitened variational mean `m [M]`.
    pub fn q_mu(&self) -> &[f64] {
        &self.q_mu
    }

    /// The lower-triangular `S [M, M]` of `q(v) = N(m, S Sᵀ)`.
    pub fn q_sqrt(&self) -> MatRef<'_, f64> {
        self.q_sqrt.as_ref()
    }

    /// The prior mean function.
    pub fn mean(&self) -> &dyn MeanFunction {
        self.mean.as_ref()
    }

    /// The absolute jitter added to `Kzz` and to the prior variance.
    pub fn jitter(&self) -> f64 {
        self.jitter
    }

    /// Checks shapes and finiteness of the parameters.
    pub(crate) fn validate(&self) -> Result<()> {
        let m = self.num_inducing();
        if m == 0 {
            return Err(GpError::InvalidConfig {
                what: "an SVGP unit needs at least one inducing point".into(),
            });
        }
        if let Some(kd) = self.kernel.input_dim() {
            crate::error::check_dim(
                "SvgpUnit",
                "kernel input dimension vs columns of Z",
                kd,
                self.input_dim(),
            )?;
        }
        if let Some(md) = self.mean.input_dim() {
            crate::error::check_dim(
                "SvgpUnit",
                "mean input dimension vs columns of Z",
                md,
                self.input_dim(),
            )?;
        }
        crate::error::check_dim("SvgpUnit", "len(q_mu)", m, self.q_mu.len())?;
        if self.q_sqrt.nrows() != m || self.q_sqrt.ncols() != m {
            return Err(GpError::ShapeMismatch {
                op: "SvgpUnit",
                expected: format!("q_sqrt [{m}, {m}]"),
                got: format!("[{}, {}]", self.q_sqrt.nrows(), self.q_sqrt.ncols()),
            });
        }
        if !(self.jitter.is_finite() && self.jitter >= 0.0) {
            return Err(GpError::InvalidConfig {
                what: format!("jitter must be finite and >= 0, got {}", self.jitter),
            });
        }
        let mut vals = Vec::with_capacity(m * (m + 3) / 2);
        for j in 0..m {
            vals.extend_from_slice(&self.q_sqrt.col_as_slice(j)[j..]);
        }
        vals.extend_from_slice(&self.q_mu);
        crate::error::check_finite("variational parameters", vals)?;
        crate::error::check_finite(
            "inducing inputs",
            (0..self.z.ncols()).flat_map(|d| self.z.col_as_slice(d).to_vec()),
        )?;
        Ok(())
    }

    /// Factorises `Kzz + jitter·I` into `cache.l` (escalating the jitter on failure).
    pub(crate) fn factor_kzz(&self, cache: &mut UnitCache) -> Result<()> {
        let m = self.num_inducing();
        cache.fast = FastSe::detect(self.kernel.as_ref());
        let mut kzz = std::mem::replace(&mut cache.kzz, Mat::zeros(0, 0));
        match &cache.fast {
            Some(f) => f.k_sym_lower(self.z.as_ref(), &mut kzz),
            None => kzz = self.kernel.k(self.z.as_ref(), self.z.as_ref())?,
        }
        ensure(&mut cache.l, m, m);
        if cache.chol_buf.is_none() || cache.chol_dim != m {
            cache.chol_buf = Some(faer::dyn_stack::MemBuffer::new(
                faer::linalg::cholesky::llt::factor::cholesky_in_place_scratch::<f64>(
                    m,
                    Par::Seq,
                    Default::default(),
                ),
            ));
            cache.chol_dim = m;
        }
        for j in 0..m {
            if !kzz.col_as_slice(j)[j..].iter().all(|v| v.is_finite()) {
                return Err(GpError::NonFinite {
                    what: "inducing covariance Kzz".into(),
                });
            }
        }
        let mut scale = (0..m).map(|i| kzz[(i, i)]).sum::<f64>() / m as f64;
        if !(scale.is_finite() && scale > 0.0) {
            scale = 1.0;
        }
        let mut last = self.jitter;
        for &rel in JITTER_LADDER.iter() {
            let extra = rel * scale;
            let jit = self.jitter + extra;
            last = jit;
            for j in 0..m {
                let src = kzz.col_as_slice(j);
                let dst = cache.l.col_as_slice_mut(j);
                dst[..j].fill(0.0);
                dst[j..].copy_from_slice(&src[j..]);
                dst[j] += jit;
            }
            let buf = cache.chol_buf.as_mut().expect("allocated above");
            let ok = llt_in_place(cache.l.as_mut(), buf);
            if ok {
                cache.extra_jitter = extra;
                cache.kzz = kzz;
                return Ok(());
            }
        }
        cache.kzz = kzz;
        Err(GpError::NotPositiveDefinite { jitter: last })
    }

    /// Forward pass at `x [B, D]`: fills `cache` (mean, var and the intermediates).
    pub(crate) fn forward(&self, x: MatRef<'_, f64>, cache: &mut UnitCache) -> Result<()> {
        crate::error::check_dim(
            "SvgpUnit::forward",
            "columns of x",
            self.input_dim(),
            x.ncols(),
        )?;
        self.factor_kzz(cache)?;
        self.forward_with_factor(x, cache)
    }

    /// Forward pass reusing the factor already in `cache.l` (`ShapeMismatch` unless `x` has D
    /// columns and the factor is `[M, M]`).
    pub(crate) fn forward_with_factor(
        &self,
        x: MatRef<'_, f64>,
        cache: &mut UnitCache,
    ) -> Result<()> {
        crate::error::check_dim(
            "SvgpUnit::forward",
            "columns of x",
            self.input_dim(),
            x.ncols(),
        )?;
        let m = self.num_inducing();
        crate::error::check_dim(
            "SvgpUnit::forward",
            "size of the Kzz factor",
            m,
            cache.l.nrows(),
        )?;
        let b = x.nrows();
        match &cache.fast {
            Some(f) => {
                f.k(self.z.as_ref(), x, &mut cache.kzx);
                ensure(&mut cache.a, m, b);
                cache.a.copy_from(&cache.kzx);
            }
            None => cache.a = self.kernel.k(self.z.as_ref(), x)?,
        }
        solve_lower_in_place(cache.l.as_ref(), cache.a.as_mut());
        ensure(&mut cache.c, m, b);
        tri_matmul(
            cache.c.as_mut(),
            BlockStructure::Rectangular,
            Accum::Replace,
            self.q_sqrt.transpose(),
            BlockStructure::TriangularUpper,
            cache.a.as_ref(),
            BlockStructure::Rectangular,
            1.0,
        );
        cache.mean = self.mean.eval(x)?;
        let kdiag = self.kernel.k_diag(x)?;
        cache.var.resize(b, 0.0);
        let jit = self.jitter;
        for i in 0..b {
            let (dot_m, sa, sc) =
                forward_column(cache.a.col_as_slice(i), cache.c.col_as_slice(i), &self.q_mu);
            cache.mean[i] += dot_m;
            cache.var[i] = kdiag[i] + jit - sa + sc;
        }
        Ok(())
    }

    /// Reverse pass: given `dmu = ∂L/∂μ` and `dvar = ∂L/∂σ²` at the inputs of the last
    /// [`SvgpUnit::forward`], adds `∂L/∂(parameters)` into `grad` and, when `dx` is given,
    /// `∂L/∂x` into it.
    pub(crate) fn backward(
        &self,
        x: MatRef<'_, f64>,
        cache: &mut UnitCache,
        dmu: &[f64],
        dvar: &[f64],
        grad: &mut UnitGrad,
        dx: Option<MatMut<'_, f64>>,
    ) -> Result<()> {
        self.backward_impl(x, cache, dmu, dvar, grad, dx, Accum::Add)
    }

    /// [`SvgpUnit::backward`], with `q_sqrt_accum = Accum::Replace` writing `∂L/∂S` over the
    /// lower triangle of `grad.q_sqrt` instead of adding to it (saves clearing it first).
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn backward_impl(
        &self,
        x: MatRef<'_, f64>,
        cache: &mut UnitCache,
        dmu: &[f64],
        dvar: &[f64],
        grad: &mut UnitGrad,
        mut dx: Option<MatMut<'_, f64>>,
        q_sqrt_accum: Accum,
    ) -> Result<()> {
        let m = self.num_inducing();
        let b = x.nrows();
        let d = self.input_dim();
        // the shapes the forward pass at `x` left (callers run it first)
        let op = "SvgpUnit::backward";
        crate::error::check_dim(op, "columns of x", d, x.ncols())?;
        crate::error::check_dim(op, "rows of the forward pass", cache.a.ncols(), b)?;
        crate::error::check_dim(op, "len(dL/dmean)", b, dmu.len())?;
        crate::error::check_dim(op, "len(dL/dvar)", b, dvar.len())?;
        crate::error::check_dim(op, "len(grad.q_mu)", m, grad.q_mu.len())?;
        // m̄ = A μ̄;  Cv = C diag(σ̄²);  Ā = m μ̄ᵀ − 2 A diag(σ̄²)
        ensure(&mut cache.cv, m, b);
        ensure(&mut cache.abar, m, b);
        for i in 0..b {
            backward_column(
                cache.a.col_as_slice(i),
                cache.c.col_as_slice(i),
                &self.q_mu,
                dmu[i],
                dvar[i],
                &mut grad.q_mu,
                cache.cv.col_as_slice_mut(i),
                cache.abar.col_as_slice_mut(i),
            );
        }
        // S̄ += 2 tril(A Cvᵀ)
        tri_matmul(
            grad.q_sqrt.as_mut(),
            BlockStructure::TriangularLower,
            q_sqrt_accum,
            cache.a.as_ref(),
            BlockStructure::Rectangular,
            cache.cv.as_ref().transpose(),
            BlockStructure::Rectangular,
            2.0,
        );
        // Ā += 2 S Cv
        tri_matmul(
            cache.abar.as_mut(),
            BlockStructure::Rectangular,
            Accum::Add,
            self.q_sqrt.as_ref(),
            BlockStructure::TriangularLower,
            cache.cv.as_ref(),
            BlockStructure::Rectangular,
            2.0,
        );
        // W = L⁻ᵀ Ā  (= K̄zx)
        solve_upper_in_place(cache.l.as_ref().transpose(), cache.abar.as_mut());
        // L̄ = −tril(W Aᵀ)
        if cache.lbar.nrows() != m || cache.lbar.ncols() != m {
            cache.lbar = Mat::zeros(m, m);
            cache.lbar_upper_zero = true;
        }
        tri_matmul(
            cache.lbar.as_mut(),
            BlockStructure::TriangularLower,
            Accum::Replace,
            cache.abar.as_ref(),
            BlockStructure::Rectangular,
            cache.a.as_ref().transpose(),
            BlockStructure::Rectangular,
            -1.0,
        );
        // (the product above writes only the lower triangle)
        if cache.lbar_upper_zero {
            cholesky_rev_upper_zero(cache.l.as_ref(), cache.lbar.as_mut(), &mut cache.tmp);
        } else {
            cholesky_rev_in_place(cache.l.as_ref(), cache.lbar.as_mut(), &mut cache.tmp);
            cache.lbar_upper_zero = true;
        }
        if let Some(fast) = cache.fast.take() {
            // fused SE path: Kzz from the lower-triangle gradient, Kzx from W
            fast.backward_sym_lower(
                self.z.as_ref(),
                cache.lbar.as_ref(),
                cache.kzz.as_ref(),
                &mut grad.kernel,
                grad.z.as_mut(),
                &mut cache.w,
            );
            fast.backward_cross(
                self.z.as_ref(),
                x,
                cache.abar.as_ref(),
                cache.kzx.as_ref(),
                &mut grad.kernel,
                Some(grad.z.as_mut()),
                dx.as_mut().map(|v| v.rb_mut()),
                &mut cache.w,
            );
            cache.fast = Some(fast);
        } else {
            lower_grad_to_symmetric(cache.lbar.as_mut());
            cache.lbar_upper_zero = false;
            // Kzz (both arguments are Z: for a symmetric kernel and a symmetric K̄ the two
            // input contributions are equal, so take one and double it)
            ensure(&mut cache.dz, m, d);
            cache.dz.fill(0.0);
            self.kernel.backward(
                self.z.as_ref(),
                self.z.as_ref(),
                cache.lbar.as_ref(),
                &mut grad.kernel,
                Some(cache.dz.as_mut()),
                None,
            )?;
            for j in 0..d {
                let src = cache.dz.col_as_slice(j);
                let dst = grad.z.col_as_slice_mut(j);
                for k in 0..m {
                    dst[k] += 2.0 * src[k];
                }
            }
            // Kzx
            self.kernel.backward(
                self.z.as_ref(),
                x,
                cache.abar.as_ref(),
                &mut grad.kernel,
                Some(grad.z.as_mut()),
                dx.as_mut().map(|v| v.rb_mut()),
            )?;
        }
        // kdiag
        self.kernel
            .backward_diag(x, dvar, &mut grad.kernel, dx.as_mut().map(|v| v.rb_mut()))?;
        // prior mean
        self.mean.backward(x, dmu, &mut grad.mean, dx)
    }

    /// `KL(q(v) ‖ N(0, I))`.
    pub fn kl(&self) -> f64 {
        let m = self.num_inducing();
        let tr = lower_sumsq(&self.q_sqrt);
        let mut logdet = 0.0;
        for j in 0..m {
            let d = self.q_sqrt[(j, j)];
            logdet += (d * d).ln();
        }
        let mm: f64 = self.q_mu.iter().map(|v| v * v).sum();
        0.5 * (tr + mm - m as f64 - logdet)
    }

    /// Adds `scale · ∂KL/∂(m, S)` into `grad`.
    pub(crate) fn kl_backward(&self, scale: f64, grad: &mut UnitGrad) {
        let m = self.num_inducing();
        for (g, &v) in grad.q_mu.iter_mut().zip(&self.q_mu) {
            *g += scale * v;
        }
        for j in 0..m {
            let src = self.q_sqrt.col_as_slice(j);
            let dst = grad.q_sqrt.col_as_slice_mut(j);
            for k in j..m {
                dst[k] += scale * src[k];
            }
            dst[j] -= scale / src[j];
        }
    }

    /// Full predictive covariance of `f` at `x` from a cache filled by [`SvgpUnit::forward`] at
    /// the same `x`: `Kxx + jitter·I − AᵀA + CᵀC`.
    pub(crate) fn full_cov(&self, x: MatRef<'_, f64>, cache: &UnitCache) -> Result<Mat<f64>> {
        crate::error::check_dim(
            "SvgpUnit::full_cov",
            "rows of the forward pass",
            cache.a.ncols(),
            x.nrows(),
        )?;
        let mut k = self.kernel.k(x, x)?;
        let n = x.nrows();
        for i in 0..n {
            k[(i, i)] += self.jitter;
        }
        matmul(
            k.as_mut(),
            Accum::Add,
            cache.a.as_ref().transpose(),
            cache.a.as_ref(),
            -1.0,
        );
        matmul(
            k.as_mut(),
            Accum::Add,
            cache.c.as_ref().transpose(),
            cache.c.as_ref(),
            1.0,
        );
        // exact symmetry
        for j in 0..n {
            for i in (j + 1)..n {
                let v = 0.5 * (k[(i, j)] + k[(j, i)]);
                k[(i, j)] = v;
                k[(j, i)] = v;
            }
        }
        Ok(k)
    }

    /// Kernel and mean hyperparameters in natural units, names prefixed by `prefix`
    /// (`"{prefix}kernel.variance"`, `"{prefix}mean.constant"`, ...), into `out`; not `Z` or
    /// `q(v)`.
    pub(crate) fn hyperparameters_into(&self, prefix: &str, out: &mut BTreeMap<String, f64>) {
        out.extend(
            self.kernel
                .param_names()
                .into_iter()
                .zip(self.kernel.natural_params())
                .map(|(n, v)| (format!("{prefix}kernel.{n}"), v)),
        );
        out.extend(
            self.mean
                .param_names()
                .into_iter()
                .zip(self.mean.params())
                .map(|(n, v)| (format!("{prefix}mean.{n}"), v)),
        );
    }

    /// Number of parameters in the flat layout: kernel, Z (column-major), m, the lower triangle
    /// of S (column-major), prior mean.
    pub fn n_params(&self) -> usize {
        let m = self.num_inducing();
        self.kernel.n_params() + m * self.input_dim() + m + m * (m + 1) / 2 + self.mean.n_params()
    }

    /// Parameter names in the flat layout, prefixed by `prefix`.
    pub fn param_names(&self, prefix: &str) -> Vec<String> {
        let m = self.num_inducing();
        let mut n: Vec<String> = self
            .kernel
            .param_names()
            .into_iter()
            .map(|s| format!("{prefix}kernel.{s}"))
            .collect();
        for d in 0..self.input_dim() {
            for i in 0..m {
                n.push(format!("{prefix}inducing[{i},{d}]"));
            }
        }
        for i in 0..m {
            n.push(format!("{prefix}q_mu[{i}]"));
        }
        for j in 0..m {
            for i in j..m {
                n.push(format!("{prefix}q_sqrt[{i},{j}]"));
            }
        }
        n.extend(
            self.mean
                .param_names()
                .into_iter()
                .map(|s| format!("{prefix}mean.{s}")),
        );
        n
    }

    /// Calls `f(params, grads)` on each parameter block with the matching gradient block, in the
    /// flat layout order. Kernel and mean parameters are copied out and written back (an error
    /// if `f` made one non-finite).
    pub(crate) fn visit_params(
        &mut self,
        grad: &UnitGrad,
        f: &mut dyn FnMut(&mut [f64], &[f64]),
    ) -> Result<()> {
        let mut kp = self.kernel.params();
        f(&mut kp, &grad.kernel);
        self.kernel.set_params(&kp)?;
        for d in 0..self.input_dim() {
            f(self.z.col_as_slice_mut(d), grad.z.col_as_slice(d));
        }
        f(&mut self.q_mu, &grad.q_mu);
        let m = self.num_inducing();
        for j in 0..m {
            f(
                &mut self.q_sqrt.col_as_slice_mut(j)[j..],
                &grad.q_sqrt.col_as_slice(j)[j..],
            );
        }
        let mut mp = self.mean.params();
        f(&mut mp, &grad.mean);
        self.mean.set_params(&mp)
    }

    /// Appends the flat parameters to `out`.
    pub(crate) fn params_into(&self, out: &mut Vec<f64>) {
        out.extend(self.kernel.params());
        for d in 0..self.input_dim() {
            out.extend_from_slice(self.z.col_as_slice(d));
        }
        out.extend_from_slice(&self.q_mu);
        let m = self.num_inducing();
        for j in 0..m {
            out.extend_from_slice(&self.q_sqrt.col_as_slice(j)[j..]);
        }
        out.extend(self.mean.params());
    }

    /// Appends the flat gradient to `out`.
    pub(crate) fn grad_into(&self, g: &UnitGrad, out: &mut Vec<f64>) {
        out.extend_from_slice(&g.kernel);
        for d in 0..self.input_dim() {
            out.extend_from_slice(g.z.col_as_slice(d));
        }
        out.extend_from_slice(&g.q_mu);
        let m = self.num_inducing();
        for j in 0..m {
            out.extend_from_slice(&g.q_sqrt.col_as_slice(j)[j..]);
        }
        out.extend_from_slice(&g.mean);
    }

    /// Sets the flat parameters from the first [`SvgpUnit::n_params`] entries of `p` (the
    /// caller checks the length and finiteness), returning how many were consumed.
    pub(crate) fn set_params_from(&mut self, p: &[f64]) -> Result<usize> {
        crate::error::check_dim(
            "SvgpUnit::set_params",
            "number of parameters (at least)",
            self.n_params(),
            p.len().min(self.n_params()),
        )?;
        let mut o = 0;
        let nk = self.kernel.n_params();
        self.kernel.set_params(&p[o..o + nk])?;
        o += nk;
        let m = self.num_inducing();
        for d in 0..self.input_dim() {
            self.z.col_as_slice_mut(d).copy_from_slice(&p[o..o + m]);
            o += m;
        }
        self.q_mu.copy_from_slice(&p[o..o + m]);
        o += m;
        for j in 0..m {
            let len = m - j;
            self.q_sqrt.col_as_slice_mut(j)[j..].copy_from_slice(&p[o..o + len]);
            o += len;
        }
        let nm = self.mean.n_params();
        self.mean.set_params(&p[o..o + nm])?;
        Ok(o + nm)
    }
}

multiversion! {
    /// One column of the forward pass: `(a · m, |a|², |c|²)`.
    fn forward_column(a: &[f64], c: &[f64], q_mu: &[f64]) -> (f64, f64, f64) {
        (dot8(a, q_mu), sumsq8(a), sumsq8(c))
    }
}

multiversion! {
    /// One column `b` of the reverse pass' elementwise part: `m̄ += a μ̄_b`, `cv = c σ̄²_b`,
    /// `ā = m μ̄_b − 2 σ̄²_b a`.
    fn backward_column(
        a: &[f64],
        c: &[f64],
        q_mu: &[f64],
        g: f64,
        dv: f64,
        q_mu_bar: &mut [f64],
        cv: &mut [f64],
        abar: &mut [f64],
    ) {
        let n = a.len();
        let (c, q_mu, q_mu_bar, cv, abar) =
            (&c[..n], &q_mu[..n], &mut q_mu_bar[..n], &mut cv[..n], &mut abar[..n]);
        for k in 0..n {
            q_mu_bar[k] += a[k] * g;
            cv[k] = c[k] * dv;
            abar[k] = q_mu[k] * g - 2.0 * dv * a[k];
        }
    }
}

multiversion! {
    /// `Σ_{i ≥ j} S_ij²` over the lower triangle.
    fn lower_sumsq(s: &Mat<f64>) -> f64 {
        let mut tr = 0.0;
        for j in 0..s.ncols() {
            tr += sumsq8(&s.col_as_slice(j)[j..]);
        }
        tr
    }
}
