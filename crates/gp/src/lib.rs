//! Gaussian-process models: kernels, exact GP, sparse variational GP (SVGP), deep GP.
//!
//! A tour, bottom-up:
//! - [`linalg`]: faer-backed Cholesky with a jitter ladder, triangular solves, and the
//!   reverse-mode rules of both (Murray 2016), so models differentiate without a tape.
//! - [`kernels`]: the [`Kernel`] trait (values, diagonals, gradients wrt unconstrained
//!   hyperparameters *and* inputs) with squared exponential, Matérn, linear, periodic, constant
//!   kernels and the `Scale` / `Sum` / `Product` combinators; [`KernelSpec`] is their serde form.
//! - [`mean`], [`likelihood`]: mean functions and the Gaussian likelihood.
//! - [`optim`]: softplus / exp parameter transforms, Adam and L-BFGS on flat parameter vectors.
//! - [`model`]: the [`GpModel`] trait every model implements (prediction, joint samples).
//! - [`exact`], [`svgp`], [`dgp`]: the models.
pub mod dgp;
pub mod error;
pub mod exact;
pub mod experiments;
pub mod kernels;
pub mod likelihood;
pub mod linalg;
pub mod mean;
pub mod model;
pub mod optim;
pub mod svgp;

pub use error::{GpError, Result};
pub use kernels::{Kernel, KernelSpec};
pub use linalg::Cholesky;
pub use model::GpModel;
pub use optim::Transform;
