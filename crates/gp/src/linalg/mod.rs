//! Dense linear algebra on top of faer (single-threaded, `Par::Seq`): Cholesky with a jitter
//! ladder, triangular solves, log-determinants, the inverse from a factor, and the reverse-mode
//! (backward) rules of the Cholesky decomposition and of triangular solves, so models can
//! differentiate through them without a tape.
//!
//! Conventions: matrices are faer column-major [`Mat`]s; data sets are `[N, D]` with one point per
//! row. Every "backward" takes the upstream gradient `dL/d(output)` and returns `dL/d(inputs)`.
//!
//! References: I. Murray (2016), "Differentiation of the Cholesky decomposition",
//! arXiv:1602.07527 (its blocked reverse algorithm, in `cholrev.rs`, behind [`cholesky_backward`];
//! the result equals PyTorch's `cholesky_backward`, which uses the unblocked "Φ" formula). M. Giles (2008), "An extended
//! collection of matrix derivative results for forward and reverse mode AD" (triangular solves).

mod backward;
mod cholesky;
pub(crate) mod cholrev;
pub mod dispatch;
pub(crate) mod simd;
mod triangular;

pub use backward::{cholesky_backward, solve_lower_backward, solve_lower_transpose_backward};
pub(crate) use cholesky::llt_in_place;
pub use cholesky::{cholesky, cholesky_with_ladder, Cholesky, JITTER_LADDER};
/// Vectorised elementwise kernels at the dispatched SIMD level ([`dispatch`]): `cos` for random
/// Fourier features, squared-exponential values from squared distances, `axpy`, squared
/// differences, an 8-lane dot product.
pub use simd::{add_sq_diff, axpy, cos_in_place, dot8, se_from_sq_dists};
pub use triangular::{
    log_det_from_factor, matmul, mm, mm_nt, mm_tn, solve_lower_in_place,
    solve_lower_transpose_in_place, symmetrize, symmetrize_from_lower,
};
pub(crate) use triangular::{solve_upper_in_place, tri_matmul};

pub use faer::{Accum, Mat, MatMut, MatRef, Par};
