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
//! ).unwrap();
//! let k = spec.build().unwrap();
//! let x = faer::Mat::from_fn(3, 2, |i, j| (i + j) as f64);
//! let kxx = k.k(x.as_ref(), x.as_ref());
//! assert!((kxx[(0, 0)] - 2.0).abs() < 1e-12);
//! assert_eq!(k.param_names(), ["variance", "inner.lengthscale[0]", "inner.lengthscale[1]"]);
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

/// A positive-definite covariance function k(x, x') with differentiable hyperparameters.
///
/// Shapes: `x1: [N, D]`, `x2: [M, D]`, `k(x1, x2): [N, M]`, `k_diag(x): [N]`.
pub trait Kernel: Send + Sync + std::fmt::Debug {
    /// Input dimension D this kernel expects (`None` for kernels that accept any D, e.g. constant).
    fn input_dim(&self) -> Option<usize>;
    /// Cross-covariance matrix `[N, M]`.
    fn k(&self, x1: MatRef<'_, f64>, x2: MatRef<'_, f64>) -> Mat<f64>;
    /// Diagonal of `k(x, x)`, length N.
    fn k_diag(&self, x: MatRef<'_, f64>) -> Vec<f64>;
    /// Number of (unconstrained) hyperparameters.
    fn n_params(&self) -> usize;
    /// Unconstrained hyperparameters, in a fixed order (see [`Kernel::param_names`]).
    fn params(&self) -> Vec<f64>;
    /// Set from unconstrained values; `p.len() == n_params()`.
    fn set_params(&mut self, p: &[f64]);
    /// Human-readable names, e.g. `"lengthscale[0]"`, `"variance"`; combinators prefix children.
    fn param_names(&self) -> Vec<String>;
    /// Constrained (natural) values in the same order as `params`, for reports.
    fn natural_params(&self) -> Vec<f64>;
    /// Reverse mode through `K = k(x1, x2)`: `dk` is `dL/dK [N, M]`. Adds `dL/dθ` into
    /// `grad` (len `n_params`), and `dL/dx1`, `dL/dx2` into the given buffers when `Some`.
    /// Callers that pass the same matrix as `x1` and `x2` get both contributions in separate
    /// buffers and must add them.
    fn backward(
        &self,
        x1: MatRef<'_, f64>,
        x2: MatRef<'_, f64>,
        dk: MatRef<'_, f64>,
        grad: &mut [f64],
        dx1: Option<MatMut<'_, f64>>,
        dx2: Option<MatMut<'_, f64>>,
    );
    /// As [`Kernel::backward`] when the caller already holds `k = self.k(x1, x2)`: kernels that
    /// can reuse it (squared exponential, `Scale`) skip recomputing distances and exponentials.
    /// The default ignores `k`.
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
    ) {
        let _ = k;
        self.backward(x1, x2, dk, grad, dx1, dx2);
    }
    /// Reverse mode through `k_diag(x)`: `dkdiag` is `dL/d diag [N]`.
    fn backward_diag(
        &self,
        x: MatRef<'_, f64>,
        dkdiag: &[f64],
        grad: &mut [f64],
        dx: Option<MatMut<'_, f64>>,
    );
    /// Serialisable description (with current hyperparameter values).
    fn spec(&self) -> KernelSpec;
    /// Boxed clone.
    fn boxed_clone(&self) -> Box<dyn Kernel>;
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
