//! Covariance functions (kernels).
//!
//! Every kernel works on inputs stored row-wise, `x: [N, D]` as a [`faer::MatRef`], and exposes its
//! hyperparameters in *unconstrained* space (positive ones through a softplus / log transform, see
//! [`crate::optim::Transform`]) together with reverse-mode gradients: given `dL/dK`, a kernel adds
//! `dL/dθ` (unconstrained) into a gradient buffer and, on request, `dL/dX1`, `dL/dX2` (so inducing
//! points can move). Combinators [`Sum`], [`Product`] and [`Scale`] compose kernels as GPflow does.
//!
//! Kernels serialise through [`KernelSpec`], a serde tree that can be rebuilt with [`KernelSpec::build`].
//!
//! | family | type | spec `type` | parameters (unconstrained, softplus) |
//! |---|---|---|---|
//! | squared exponential | [`SquaredExponential`] | `SquaredExponential` | `lengthscale[d]`, `variance`? |
//! | Matérn 1/2, 3/2, 5/2 | [`Matern12`], [`Matern32`], [`Matern52`] | `Matern12` ... | `lengthscale[d]`, `variance`? |
//! | linear | [`Linear`] | `Linear` | `variance` |
//! | periodic (GPflow form) | [`Periodic`] | `Periodic` | `lengthscale[d]`, `variance`?, `period` |
//! | constant | [`Constant`] | `Constant` | `variance` |
//! | σ² k | [`Scale`] | `Scale` | `variance`, `inner.*` |
//! | Σ k_i / Π k_i | [`Sum`] / [`Product`] | `Sum` / `Product` | `k{i}.*` |
//!
//! ```
//! use gprl_gp::kernels::{Kernel, KernelSpec};
//! // scikit-learn's ConstantKernel * RBF(length_scale=[1, 2])
//! let spec: KernelSpec = serde_json::from_str(
//!     r#"{"type":"Scale","variance":2.0,"inner":{"type":"SquaredExponential","lengthscales":[1.0,2.0]}}"#,
//! )?;
//! let k = spec.build()?;
//! let x = faer::Mat::from_fn(3, 2, |i, j| (i + j) as f64);
//! let kxx = k.k(x.as_ref(), x.as_ref())?;
//! assert!((kxx[(0, 0)] - 2.0).abs() < 1e-12);
//! assert_eq!(k.param_names(), ["variance", "inner.lengthscale[0]", "inner.lengthscale[1]"]);
//! // a wrong input width is an error, not a panic
//! let x3 = faer::Mat::<f64>::zeros(3, 3);
//! assert!(matches!(k.k(x3.as_ref(), x3.as_ref()), Err(gprl_gp::GpError::ShapeMismatch { .. })));
//! # Ok::<(), gprl_gp::GpError>(())
//! ```

mod combinators;
mod constant;
mod linear;
mod periodic;
mod spec;
mod stationary;

pub use combinators::{Product, Scale, Sum};
pub use constant::Constant;
pub use linear::Linear;
pub use periodic::Periodic;
pub use stationary::{
    Matern12, Matern32, Matern52, Profile, Se, SquaredExponential, Stationary, M12, M32, M52,
};

use serde::{Deserialize, Serialize};

use faer::{Mat, MatMut, MatRef};

use crate::error::{check_dim, check_finite, GpError, Result};

/// A positive-definite covariance function k(x, x') with differentiable hyperparameters.
///
/// Shapes: `x1: [N, D]`, `x2: [M, D]`, `k(x1, x2): [N, M]`, `k_diag(x): [N]`. Every method checks
/// the shapes it is given (both inputs with the same number of columns, equal to
/// [`Kernel::input_dim`] when the kernel has one; gradient buffers of the right sizes) and returns
/// [`GpError::ShapeMismatch`] instead of panicking; the models check their inputs once more at
/// their own entry points (`fit`, `predict_f`, `sample_f`), so the error names the model's call.
pub trait Kernel: Send + Sync + std::fmt::Debug {
    /// Input dimension D this kernel expects (`None` for kernels that accept any D, e.g. constant).
    fn input_dim(&self) -> Option<usize>;
    /// Cross-covariance matrix `[N, M]`.
    fn k(&self, x1: MatRef<'_, f64>, x2: MatRef<'_, f64>) -> Result<Mat<f64>>;
    /// Diagonal of `k(x, x)`, length N.
    fn k_diag(&self, x: MatRef<'_, f64>) -> Result<Vec<f64>>;
    /// Number of (unconstrained) hyperparameters.
    fn n_params(&self) -> usize;
    /// Unconstrained hyperparameters, in a fixed order (see [`Kernel::param_names`]).
    fn params(&self) -> Vec<f64>;
    /// Sets the unconstrained values; `ShapeMismatch` unless `p.len() == n_params()`,
    /// `NonFinite` if one is NaN or infinite (the kernel is then unchanged).
    fn set_params(&mut self, p: &[f64]) -> Result<()>;
    /// Human-readable names, e.g. `"lengthscale[0]"`, `"variance"`; combinators prefix children.
    fn param_names(&self) -> Vec<String>;
    /// Constrained (natural) values in the same order as `params`, for reports.
    fn natural_params(&self) -> Vec<f64>;
    /// Reverse mode through `K = k(x1, x2)`: `dk` is `dL/dK [N, M]`. Adds `dL/dθ` into
    /// `grad` (len `n_params`), and `dL/dx1`, `dL/dx2` into the given buffers (`[N, D]`,
    /// `[M, D]`) when `Some`. Callers that pass the same matrix as `x1` and `x2` get both
    /// contributions in separate buffers and must add them.
    fn backward(
        &self,
        x1: MatRef<'_, f64>,
        x2: MatRef<'_, f64>,
        dk: MatRef<'_, f64>,
        grad: &mut [f64],
        dx1: Option<MatMut<'_, f64>>,
        dx2: Option<MatMut<'_, f64>>,
    ) -> Result<()>;
    /// As [`Kernel::backward`] when the caller already holds `k = self.k(x1, x2)`: kernels that
    /// can reuse it (squared exponential, `Scale`) skip recomputing distances and exponentials.
    /// The default ignores `k` (after checking its shape).
    #[allow(clippy::too_many_arguments)]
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
        check_same_shape("Kernel::backward_with_k", "k", k, dk)?;
        self.backward(x1, x2, dk, grad, dx1, dx2)
    }
    /// Reverse mode through `k_diag(x)`: `dkdiag` is `dL/d diag [N]`.
    fn backward_diag(
        &self,
        x: MatRef<'_, f64>,
        dkdiag: &[f64],
        grad: &mut [f64],
        dx: Option<MatMut<'_, f64>>,
    ) -> Result<()>;
    /// Serialisable description (with current hyperparameter values).
    fn spec(&self) -> KernelSpec;
    /// Boxed clone.
    fn boxed_clone(&self) -> Box<dyn Kernel>;
}

/// `ShapeMismatch` unless `x` has `dim` columns (when the kernel has a dimension).
pub(crate) fn check_input(op: &'static str, dim: Option<usize>, x: MatRef<'_, f64>) -> Result<()> {
    match dim {
        Some(d) => check_dim(op, "input columns D", d, x.ncols()),
        None => Ok(()),
    }
}

/// `ShapeMismatch` unless `x1` and `x2` have the same number of columns, `dim` when given.
pub(crate) fn check_inputs(
    op: &'static str,
    dim: Option<usize>,
    x1: MatRef<'_, f64>,
    x2: MatRef<'_, f64>,
) -> Result<()> {
    check_dim(op, "input columns of x2 vs x1", x1.ncols(), x2.ncols())?;
    check_input(op, dim, x1)
}

/// `ShapeMismatch` unless `a` and `b` have the same shape.
pub(crate) fn check_same_shape(
    op: &'static str,
    what: &str,
    a: MatRef<'_, f64>,
    b: MatRef<'_, f64>,
) -> Result<()> {
    if a.nrows() == b.nrows() && a.ncols() == b.ncols() {
        Ok(())
    } else {
        Err(GpError::ShapeMismatch {
            op,
            expected: format!("{what} [{}, {}]", b.nrows(), b.ncols()),
            got: format!("[{}, {}]", a.nrows(), a.ncols()),
        })
    }
}

/// `ShapeMismatch` unless `m` is `[rows, cols]`.
pub(crate) fn check_shape(
    op: &'static str,
    what: &str,
    m: MatRef<'_, f64>,
    rows: usize,
    cols: usize,
) -> Result<()> {
    if m.nrows() == rows && m.ncols() == cols {
        Ok(())
    } else {
        Err(GpError::ShapeMismatch {
            op,
            expected: format!("{what} [{rows}, {cols}]"),
            got: format!("[{}, {}]", m.nrows(), m.ncols()),
        })
    }
}

/// The shape checks of [`Kernel::backward`]: inputs, `dk [N, M]`, `grad [n_params]`,
/// `dx1 [N, D]`, `dx2 [M, D]`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn check_backward(
    op: &'static str,
    dim: Option<usize>,
    n_params: usize,
    x1: MatRef<'_, f64>,
    x2: MatRef<'_, f64>,
    dk: MatRef<'_, f64>,
    grad: &[f64],
    dx1: Option<&MatMut<'_, f64>>,
    dx2: Option<&MatMut<'_, f64>>,
) -> Result<()> {
    check_inputs(op, dim, x1, x2)?;
    check_shape(op, "dL/dK", dk, x1.nrows(), x2.nrows())?;
    check_dim(op, "len(grad)", n_params, grad.len())?;
    if let Some(d) = dx1 {
        check_shape(op, "dL/dx1", d.as_ref(), x1.nrows(), x1.ncols())?;
    }
    if let Some(d) = dx2 {
        check_shape(op, "dL/dx2", d.as_ref(), x2.nrows(), x2.ncols())?;
    }
    Ok(())
}

/// The shape checks of [`Kernel::backward_diag`]: input, `dkdiag [N]`, `grad [n_params]`,
/// `dx [N, D]`.
pub(crate) fn check_backward_diag(
    op: &'static str,
    dim: Option<usize>,
    n_params: usize,
    x: MatRef<'_, f64>,
    dkdiag: &[f64],
    grad: &[f64],
    dx: Option<&MatMut<'_, f64>>,
) -> Result<()> {
    check_input(op, dim, x)?;
    check_dim(op, "len(dL/d diag)", x.nrows(), dkdiag.len())?;
    check_dim(op, "len(grad)", n_params, grad.len())?;
    if let Some(d) = dx {
        check_shape(op, "dL/dx", d.as_ref(), x.nrows(), x.ncols())?;
    }
    Ok(())
}

/// The checks of [`Kernel::set_params`]: `n` finite values.
pub(crate) fn check_params(op: &'static str, n: usize, p: &[f64]) -> Result<()> {
    check_dim(op, "number of parameters", n, p.len())?;
    check_finite(op, p.iter().copied())
}

/// Serialisable kernel description with hyperparameter values in natural (constrained) units.
///
/// JSON form: internally tagged by `"type"`, e.g.
/// `{"type":"SquaredExponential","lengthscales":[1.0,1.0],"variance":1.0}` (`variance` optional),
/// `{"type":"Scale","variance":1.0,"inner":{...}}`, `{"type":"Sum","kernels":[{...},{...}]}`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type")]
pub enum KernelSpec {
    /// [`SquaredExponential`]; `variance: None` means unit amplitude and no variance parameter.
    SquaredExponential {
        /// One per input dimension (ARD).
        lengthscales: Vec<f64>,
        /// Optional amplitude σ².
        #[serde(default, skip_serializing_if = "Option::is_none")]
        variance: Option<f64>,
    },
    /// [`Matern12`].
    Matern12 {
        /// One per input dimension (ARD).
        lengthscales: Vec<f64>,
        /// Optional amplitude σ².
        #[serde(default, skip_serializing_if = "Option::is_none")]
        variance: Option<f64>,
    },
    /// [`Matern32`].
    Matern32 {
        /// One per input dimension (ARD).
        lengthscales: Vec<f64>,
        /// Optional amplitude σ².
        #[serde(default, skip_serializing_if = "Option::is_none")]
        variance: Option<f64>,
    },
    /// [`Matern52`].
    Matern52 {
        /// One per input dimension (ARD).
        lengthscales: Vec<f64>,
        /// Optional amplitude σ².
        #[serde(default, skip_serializing_if = "Option::is_none")]
        variance: Option<f64>,
    },
    /// [`Linear`] `σ² xᵀx'`.
    Linear {
        /// σ².
        variance: f64,
    },
    /// [`Periodic`] (GPflow convention).
    Periodic {
        /// One per input dimension (ARD).
        lengthscales: Vec<f64>,
        /// Period p (shared by all dimensions).
        period: f64,
        /// Optional amplitude σ².
        #[serde(default, skip_serializing_if = "Option::is_none")]
        variance: Option<f64>,
    },
    /// [`Constant`] `σ²`.
    Constant {
        /// σ².
        variance: f64,
    },
    /// [`Scale`] `σ² k`.
    Scale {
        /// σ².
        variance: f64,
        /// The scaled kernel.
        inner: Box<KernelSpec>,
    },
    /// [`Sum`].
    Sum {
        /// Summands (at least one).
        kernels: Vec<KernelSpec>,
    },
    /// [`Product`].
    Product {
        /// Factors (at least one).
        kernels: Vec<KernelSpec>,
    },
}

impl Clone for Box<dyn Kernel> {
    fn clone(&self) -> Self {
        self.boxed_clone()
    }
}
