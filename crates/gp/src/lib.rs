//! Gaussian-process models: kernels, exact GP, sparse variational GP (SVGP), deep GP.
//!
//! (Crate tour and runnable example: to be completed by the modules' authors.)
pub mod dgp;
pub mod error;
pub mod exact;
pub mod experiments;
pub mod kernels;
pub mod likelihood;
pub mod linalg;
pub mod mean;
pub mod optim;
pub mod svgp;
