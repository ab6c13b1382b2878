//! Stationary kernels with ARD lengthscales: squared exponential and Matérn 1/2, 3/2, 5/2.
//!
//! All are `k(x, x') = σ² f(r²)` with `r² = Σ_d (x_d − x'_d)² / ℓ_d²` (GPflow's `Stationary`
//! / GPyTorch's `RBFKernel`, `MaternKernel` with `ard_num_dims`). The variance σ² is optional:
//! without it `f(0) = 1` and the kernel is meant to sit inside [`super::Scale`] (scikit-learn's
//! `ConstantKernel * RBF`). Parameters (unconstrained, softplus): `lengthscale[0..D]`, then
//! `variance` when present.
//!
//! The squared exponential computes `r²` through the expansion `|a|² + |b|² − 2 a·b` with one
//! GEMM (as GPflow and GPyTorch do); the Matérn kernels, whose `f` is not smooth in `r²` at 0,
//! form the differences explicitly so that `k(x, x) = σ²` exactly and gradients at coincident
//! points are the (sub)gradient 0.

use std::marker::PhantomData;

use faer::{Accum, Mat, MatMut, MatRef};

use super::{
    check_backward, check_backward_diag, check_inputs, check_params, check_same_shape, Kernel,
    KernelSpec,
};
use crate::error::{GpError, Result};
use crate::linalg::matmul;
use crate::optim::Transform;

/// The radial profile `f(s)`, `s = r²`, of a stationary kernel.
pub trait Profile: Send + Sync + std::fmt::Debug + Clone + Copy + Default + 'static {
    /// Whether `r²` must be computed from explicit differences (see the module docs).
    const EXACT_DISTANCE: bool;
    /// `(f(s), df/ds)`.
    fn eval(s: f64) -> (f64, f64);
    /// `df/ds` as a function of `f` alone, when it is one (SE: `−f/2`), so that a backward pass
    /// given `K` skips recomputing distances ([`Kernel::backward_with_k`]).
    #[inline]
    fn g_from_f(_f: f64) -> Option<f64> {
        None
    }
    /// The spec variant for these values.
    fn spec(lengthscales: Vec<f64>, variance: Option<f64>) -> KernelSpec;
}

/// Squared exponential profile: `f = exp(−r²/2)`.
#[derive(Debug, Clone, Copy, Default)]
pub struct Se;
/// Matérn ν = 1/2 profile: `f = exp(−r)`.
#[derive(Debug, Clone, Copy, Default)]
pub struct M12;
/// Matérn ν = 3/2 profile: `f = (1 + √3 r) exp(−√3 r)`.
#[derive(Debug, Clone, Copy, Default)]
pub struct M32;
/// Matérn ν = 5/2 profile: `f = (1 + √5 r + 5r²/3) exp(−√5 r)`.
#[derive(Debug, Clone, Copy, Default)]
pub struct M52;

impl Profile for Se {
    const EXACT_DISTANCE: bool = false;
    #[inline]
    fn eval(s: f64) -> (f64, f64) {
        let f = (-0.5 * s).exp();
        (f, -0.5 * f)
    }
    #[inline]
    fn g_from_f(f: f64) -> Option<f64> {
        Some(-0.5 * f)
    }
    fn spec(lengthscales: Vec<f64>, variance: Option<f64>) -> KernelSpec {
        KernelSpec::SquaredExponential {
            lengthscales,
            variance,
        }
    }
}

impl Profile for M12 {
    const EXACT_DISTANCE: bool = true;
    #[inline]
    fn eval(s: f64) -> (f64, f64) {
        if s <= 0.0 {
            return (1.0, 0.0);
        }
        let r = s.sqrt();
        let e = (-r).exp();
        (e, -0.5 * e / r)
    }
    fn spec(lengthscales: Vec<f64>, variance: Option<f64>) -> KernelSpec {
        KernelSpec::Matern12 {
            lengthscales,
            variance,
        }
    }
}

impl Profile for M32 {
    const EXACT_DISTANCE: bool = true;
    #[inline]
    fn eval(s: f64) -> (f64, f64) {
        let a = (3.0 * s.max(0.0)).sqrt();
        let e = (-a).exp();
        ((1.0 + a) * e, -1.5 * e)
    }
    fn spec(lengthscales: Vec<f64>, variance: Option<f64>) -> KernelSpec {
        KernelSpec::Matern32 {
            lengthscales,
            variance,
        }
    }
}

impl Profile for M52 {
    const EXACT_DISTANCE: bool = true;
    #[inline]
    fn eval(s: f64) -> (f64, f64) {
        let s = s.max(0.0);
        let a = (5.0 * s).sqrt();
        let e = (-a).exp();
        ((1.0 + a + 5.0 * s / 3.0) * e, -(5.0 / 6.0) * (1.0 + a) * e)
    }
    fn spec(lengthscales: Vec<f64>, variance: Option<f64>) -> KernelSpec {
        KernelSpec::Matern52 {
            lengthscales,
            variance,
        }
    }
}

/// An ARD stationary kernel `σ² f(r²)`; see the module docs. Use the aliases
/// [`SquaredExponential`], [`Matern12`], [`Matern32`], [`Matern52`].
#[derive(Debug, Clone)]
pub struct Stationary<P: Profile> {
    /// Unconstrained lengthscales (softplus).
    theta_ls: Vec<f64>,
    /// Unconstrained variance (softplus), if the kernel has one.
    theta_var: Option<f64>,
    _p: PhantomData<P>,
}

/// Squared exponential (RBF) kernel with ARD lengthscales.
pub type SquaredExponential = Stationary<Se>;
/// Matérn 1/2 (exponential / Ornstein–Uhlenbeck) kernel with ARD lengthscales.
pub type Matern12 = Stationary<M12>;
/// Matérn 3/2 kernel with ARD lengthscales.
pub type Matern32 = Stationary<M32>;
/// Matérn 5/2 kernel with ARD lengthscales.
pub type Matern52 = Stationary<M52>;

const T: Transform = Transform::Softplus;

pub(crate) fn check_positive(what: &str, v: f64) -> Result<()> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(GpError::InvalidConfig {
            what: format!("{what} must be positive and finite, got {v}"),
        })
    }
}

impl<P: Profile> Stationary<P> {
    /// New kernel with the given (positive) lengthscales, one per input dimension, and an
    /// optional variance (`None`: unit amplitude, no variance parameter).
    pub fn new(lengthscales: &[f64], variance: Option<f64>) -> Result<Self> {
        if lengthscales.is_empty() {
            return Err(GpError::InvalidConfig {
                what: "a stationary kernel needs at least one lengthscale".into(),
            });
        }
        for &l in lengthscales {
            check_positive("lengthscale", l)?;
        }
        if let Some(v) = variance {
            check_positive("kernel variance", v)?;
        }
        Ok(Self {
            theta_ls: lengthscales.iter().map(|&l| T.inverse(l)).collect(),
            theta_var: variance.map(|v| T.inverse(v)),
            _p: PhantomData,
        })
    }

    /// Constrained lengthscales.
    pub fn lengthscales(&self) -> Vec<f64> {
        self.theta_ls.iter().map(|&t| T.forward(t)).collect()
    }

    /// Constrained variance (1 when the kernel has none).
    pub fn variance(&self) -> f64 {
        self.theta_var.map_or(1.0, |t| T.forward(t))
    }

    /// `x / ℓ` column-wise, `[N, D]`.
    fn scaled(&self, x: MatRef<'_, f64>, ls: &[f64]) -> Mat<f64> {
        Mat::from_fn(x.nrows(), x.ncols(), |i, d| x[(i, d)] / ls[d])
    }

    /// `r²` for all pairs of (already scaled) inputs.
    fn sqdist(a: MatRef<'_, f64>, b: MatRef<'_, f64>) -> Mat<f64> {
        let (n, m, dim) = (a.nrows(), b.nrows(), a.ncols());
        let mut s = Mat::<f64>::zeros(n, m);
        if P::EXACT_DISTANCE {
            for d in 0..dim {
                let ac = a.col(d);
                for j in 0..m {
                    let bj = b[(j, d)];
                    let sc = s.col_as_slice_mut(j);
                    for (i, sv) in sc.iter_mut().enumerate() {
                        let diff = ac[i] - bj;
                        *sv += diff * diff;
                    }
                }
            }
        } else {
            matmul(s.as_mut(), Accum::Replace, a, b.transpose(), -2.0);
            let na: Vec<f64> = (0..n)
                .map(|i| (0..dim).map(|d| a[(i, d)] * a[(i, d)]).sum())
                .collect();
            for j in 0..m {
                let nb: f64 = (0..dim).map(|d| b[(j, d)] * b[(j, d)]).sum();
                let sc = s.col_as_slice_mut(j);
                for (i, sv) in sc.iter_mut().enumerate() {
                    *sv = (*sv + na[i] + nb).max(0.0);
                }
            }
        }
        s
    }
}

impl<P: Profile> Kernel for Stationary<P> {
    fn input_dim(&self) -> Option<usize> {
        Some(self.theta_ls.len())
    }

    fn k(&self, x1: MatRef<'_, f64>, x2: MatRef<'_, f64>) -> Result<Mat<f64>> {
        check_inputs("Stationary::k", self.input_dim(), x1, x2)?;
        let ls = self.lengthscales();
        let var = self.variance();
        let a = self.scaled(x1, &ls);
        let b = self.scaled(x2, &ls);
        let mut s = Self::sqdist(a.as_ref(), b.as_ref());
        for j in 0..s.ncols() {
            for v in s.col_as_slice_mut(j) {
                *v = var * P::eval(*v).0;
            }
        }
        Ok(s)
    }

    fn k_diag(&self, x: MatRef<'_, f64>) -> Result<Vec<f64>> {
        super::check_input("Stationary::k_diag", self.input_dim(), x)?;
        Ok(vec![self.variance(); x.nrows()])
    }

    fn n_params(&self) -> usize {
        self.theta_ls.len() + usize::from(self.theta_var.is_some())
    }

    fn params(&self) -> Vec<f64> {
        let mut p = self.theta_ls.clone();
        p.extend(self.theta_var);
        p
    }

    fn set_params(&mut self, p: &[f64]) -> Result<()> {
        check_params("Stationary::set_params", self.n_params(), p)?;
        let d = self.theta_ls.len();
        self.theta_ls.copy_from_slice(&p[..d]);
        if let Some(v) = self.theta_var.as_mut() {
            *v = p[d];
        }
        Ok(())
    }

    fn param_names(&self) -> Vec<String> {
        let mut n: Vec<String> = (0..self.theta_ls.len())
            .map(|d| format!("lengthscale[{d}]"))
            .collect();
        if self.theta_var.is_some() {
            n.push("variance".into());
        }
        n
    }

    fn natural_params(&self) -> Vec<f64> {
        let mut p = self.lengthscales();
        if self.theta_var.is_some() {
            p.push(self.variance());
        }
        p
    }

    fn backward(
        &self,
        x1: MatRef<'_, f64>,
        x2: MatRef<'_, f64>,
        dk: MatRef<'_, f64>,
        grad: &mut [f64],
        dx1: Option<MatMut<'_, f64>>,
        dx2: Option<MatMut<'_, f64>>,
    ) -> Result<()> {
        check_backward(
            "Stationary::backward",
            self.input_dim(),
            self.n_params(),
            x1,
            x2,
            dk,
            grad,
            dx1.as_ref(),
            dx2.as_ref(),
        )?;
        self.backward_impl(x1, x2, None, dk, grad, dx1, dx2);
        Ok(())
    }

    fn backward_with_k(
        &self,
        x1: MatRef<'_, f64>,
        x2: MatRef<'_, f64>,
        k: MatRef<'_, f64>,
        dk: MatRef<'_, f64>,
        grad: &mut [f64],
        dx1: Option<MatMut<'_, f64>>,
        dx2: Option<MatMut<'_, f64>>,
    ) -> Result<()> {
        check_backward(
            "Stationary::backward_with_k",
            self.input_dim(),
            self.n_params(),
            x1,
            x2,
            dk,
            grad,
            dx1.as_ref(),
            dx2.as_ref(),
        )?;
        check_same_shape("Stationary::backward_with_k", "k", k, dk)?;
        self.backward_impl(x1, x2, Some(k), dk, grad, dx1, dx2);
        Ok(())
    }

    fn backward_diag(
        &self,
        x: MatRef<'_, f64>,
        dkdiag: &[f64],
        grad: &mut [f64],
        dx: Option<MatMut<'_, f64>>,
    ) -> Result<()> {
        check_backward_diag(
            "Stationary::backward_diag",
            self.input_dim(),
            self.n_params(),
            x,
            dkdiag,
            grad,
            dx.as_ref(),
        )?;
        if let Some(tv) = self.theta_var {
            let s: f64 = dkdiag.iter().sum();
            grad[self.theta_ls.len()] += s * T.derivative(tv);
        }
        Ok(())
    }

    fn spec(&self) -> KernelSpec {
        P::spec(self.lengthscales(), self.theta_var.map(|t| T.forward(t)))
    }

    fn boxed_clone(&self) -> Box<dyn Kernel> {
        Box::new(self.clone())
    }
}

impl<P: Profile> Stationary<P> {
    /// Backward through `K`; with `k = Some(K)` and a profile with [`Profile::g_from_f`] the
    /// distances and exponentials are not recomputed.
    #[allow(clippy::too_many_arguments)]
    fn backward_impl(
        &self,
        x1: MatRef<'_, f64>,
        x2: MatRef<'_, f64>,
        k: Option<MatRef<'_, f64>>,
        dk: MatRef<'_, f64>,
        grad: &mut [f64],
        dx1: Option<MatMut<'_, f64>>,
        dx2: Option<MatMut<'_, f64>>,
    ) {
        let ls = self.lengthscales();
        let var = self.variance();
        let dim = ls.len();
        let (n, m) = (x1.nrows(), x2.nrows());
        let a = self.scaled(x1, &ls);
        let b = self.scaled(x2, &ls);
        // W = dL/dK ∘ σ² f'(s) (the gradient wrt s), and Σ dL/dK ∘ f for the variance
        let mut w = Mat::<f64>::zeros(n, m);
        let mut gvar = 0.0;
        match k {
            Some(k) if P::g_from_f(1.0).is_some() => {
                let inv_var = 1.0 / var;
                for j in 0..m {
                    let (kc, gc) = (k.col(j), dk.col(j));
                    let wc = w.col_as_slice_mut(j);
                    for i in 0..n {
                        let f = kc[i] * inv_var;
                        let gij = gc[i];
                        gvar += gij * f;
                        wc[i] = gij * var * P::g_from_f(f).unwrap_or(0.0);
                    }
                }
            }
            _ => {
                let s = Self::sqdist(a.as_ref(), b.as_ref());
                for j in 0..m {
                    let sc = s.col_as_slice(j);
                    let wc = w.col_as_slice_mut(j);
                    let gc = dk.col(j);
                    for i in 0..n {
                        let (f, g) = P::eval(sc[i]);
                        let gij = gc[i];
                        gvar += gij * f;
                        wc[i] = gij * var * g;
                    }
                }
            }
        }
        // per-dimension sums Σ_ij W_ij Δ̃_ijd² and the input gradients (Δ̃ = a_i − b_j)
        let mut gls = vec![0.0; dim];
        let want_x = dx1.is_some() || dx2.is_some();
        let mut g1 = if dx1.is_some() {
            Some(Mat::<f64>::zeros(n, dim))
        } else {
            None
        };
        let mut g2 = if dx2.is_some() {
            Some(Mat::<f64>::zeros(m, dim))
        } else {
            None
        };
        if P::EXACT_DISTANCE {
            for d in 0..dim {
                let ac = a.col(d);
                let mut acc = 0.0;
                for j in 0..m {
                    let bj = b[(j, d)];
                    let wc = w.col_as_slice(j);
                    let mut cj = 0.0;
                    for i in 0..n {
                        let diff = ac[i] - bj;
                        let wd = wc[i] * diff;
                        acc += wd * diff;
                        if want_x {
                            cj += wd;
                            if let Some(g1) = g1.as_mut() {
                                g1[(i, d)] += wd;
                            }
                        }
                    }
                    if let Some(g2) = g2.as_mut() {
                        g2[(j, d)] -= cj;
                    }
                }
                gls[d] = acc;
            }
        } else {
            let mut rows = vec![0.0; n];
            for j in 0..m {
                for (r, v) in rows.iter_mut().zip(w.col_as_slice(j)) {
                    *r += v;
                }
            }
            let cols: Vec<f64> = (0..m).map(|j| w.col_as_slice(j).iter().sum()).collect();
            let mut wb = Mat::<f64>::zeros(n, dim);
            matmul(wb.as_mut(), Accum::Replace, w.as_ref(), b.as_ref(), 1.0);
            let mut wta = Mat::<f64>::zeros(m, dim);
            matmul(wta.as_mut(), Accum::Replace, w.transpose(), a.as_ref(), 1.0);
            for d in 0..dim {
                let mut acc = 0.0;
                for i in 0..n {
                    let ai = a[(i, d)];
                    acc += ai * ai * rows[i] - 2.0 * ai * wb[(i, d)];
                    if let Some(g1) = g1.as_mut() {
                        g1[(i, d)] = ai * rows[i] - wb[(i, d)];
                    }
                }
                for j in 0..m {
                    let bj = b[(j, d)];
                    acc += bj * bj * cols[j];
                    if let Some(g2) = g2.as_mut() {
                        g2[(j, d)] = bj * cols[j] - wta[(j, d)];
                    }
                }
                gls[d] = acc;
            }
        }
        for d in 0..dim {
            // ds/dℓ_d = −2 Δ̃²/ℓ_d
            grad[d] += -2.0 / ls[d] * gls[d] * T.derivative(self.theta_ls[d]);
        }
        if let Some(tv) = self.theta_var {
            grad[dim] += gvar * T.derivative(tv);
        }
        // ds/dx1_id = 2 Δ̃/ℓ_d
        if let (Some(mut dx1), Some(g1)) = (dx1, g1) {
            for d in 0..dim {
                for i in 0..n {
                    dx1[(i, d)] += 2.0 / ls[d] * g1[(i, d)];
                }
            }
        }
        if let (Some(mut dx2), Some(g2)) = (dx2, g2) {
            for d in 0..dim {
                for j in 0..m {
                    dx2[(j, d)] += 2.0 / ls[d] * g2[(j, d)];
                }
            }
        }
    }
}
