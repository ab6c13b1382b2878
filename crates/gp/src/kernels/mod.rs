//! Covariance functions (kernels).
//!
//! Every kernel works on inputs stored row-wise, `x: [N, D]` as a [`faer::MatRef`], and exposes its
//! hyperparameters in *unconstrained* space (positive ones through a softplus / log transform, see
//! [`crate::optim::Transform`]) together with reverse-mode gradients: given `dL/dK`, a kernel adds
//! `dL/dθ` (unconstrained) into a gradient buffer and, on request, `dL/dX1`, `dL/dX2` (so inducing
//! points can move). Combinators [`Sum`], [`Product`] and [`Scale`] compose kernels as GPflow does.
//!
//! Kernels serialise through [`KernelSpec`], a serde tree that can be rebuilt with [`KernelSpec::build`].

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
    /// Reverse mode through `k_diag(x)`: `dkdiag` is `dL/d diag [N]`.
    fn backward_diag(&self, x: MatRef<'_, f64>, dkdiag: &[f64], grad: &mut [f64], dx: Option<MatMut<'_, f64>>);
    /// Serialisable description (with current hyperparameter values).
    fn spec(&self) -> KernelSpec;
    /// Boxed clone.
    fn boxed_clone(&self) -> Box<dyn Kernel>;
}

/// Serialisable kernel description (filled in by the kernel implementations).
#[derive(Debug, Clone)]
pub enum KernelSpec {}
