//! Gaussian-process models: kernels, exact GP, sparse variational GP (SVGP), deep GP.
//!
//! A tour, bottom-up:
//! - [`linalg`]: faer-backed Cholesky with a jitter ladder, triangular solves, and the
//!   reverse-mode rules of both (Murray 2016), so models differentiate without a tape.
//! - [`kernels`]: the [`Kernel`] trait (values, diagonals, gradients wrt unconstrained
//!   hyperparameters *and* inputs) with squared exponential, Matérn, linear, periodic, constant
//!   kernels and the `Scale` / `Sum` / `Product` combinators; [`KernelSpec`] is their serde form.
//! - [`mean`], [`likelihood`]: mean functions and the Gaussian likelihood.
//! - [`optim`]: softplus / exp parameter transforms, the one Adam and L-BFGS.
//! - [`prediction`], [`model`]: what predictions return ([`Prediction`], [`FullCovPrediction`]),
//!   the [`GpModel`] trait every model implements (prediction, joint samples, hyperparameters,
//!   JSON save / load) and the one [`FitReport`] of every `fit`.
//! - [`exact`], [`svgp`], [`dgp`]: the models, each built from a checked configuration
//!   ([`ExactGpSpec`] + [`ExactGpConfig`], [`svgp::SvgpConfig`], [`dgp::DeepGpConfig`], each
//!   with a `validate()`).
//! - [`io`]: model files of any kind with their column names ([`load_model`],
//!   [`io::save_model`]), above the models.
//!
//! Errors are [`GpError`] values; no function panics on user input (wrong widths and lengths
//! are [`GpError::ShapeMismatch`], bad values `InvalidConfig` or `NonFinite`).
//!
//! Fit an exact GP by L-BFGS on the log marginal likelihood, then predict and draw joint samples:
//!
//! ```
//! use faer::Mat;
//! use gprl_gp::exact::{ExactGp, ExactGpConfig, ExactGpSpec};
//! use gprl_gp::GpModel;
//! use rand::SeedableRng;
//!
//! # fn main() -> gprl_gp::Result<()> {
//! // 30 noisy observations of sin(x), x in [0, 6]
//! let x = Mat::from_fn(30, 1, |i, _| i as f64 * 0.2);
//! let noise = |i: usize| 0.1 * (((i * 7919) % 101) as f64 / 101.0 - 0.5);
//! let y: Vec<f64> = (0..30).map(|i| (i as f64 * 0.2).sin() + noise(i)).collect();
//!
//! // scaled squared-exponential kernel (ARD), zero mean, learned Gaussian noise
//! let mut gp = ExactGp::from_spec(x.as_ref(), &y, &ExactGpSpec::scaled_se(1, 0.1))?;
//! let report = gp.fit(&ExactGpConfig::default())?;
//! assert!(report.objective < report.initial_objective); // NLL went down
//! println!("NLL {:.3} nats, noise {:.4}", report.objective, report.hyperparameters["likelihood.variance"]);
//!
//! let xs = Mat::from_fn(2, 1, |i, _| 1.0 + 2.0 * i as f64);
//! let p = gp.predict_y(xs.as_ref())?;
//! assert!((p.mean[0] - 1f64.sin()).abs() < 0.1 && p.var[0] > 0.0);
//!
//! // joint posterior draws for Thompson sampling: [n_draws, n_points]
//! let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
//! let draws = gp.sample_f(xs.as_ref(), 4, &mut rng)?;
//! assert_eq!((draws.nrows(), draws.ncols()), (4, 2));
//!
//! // save / load through JSON: the same model, bit for bit
//! let back = ExactGp::from_json(&gp.to_json()?)?;
//! assert_eq!(back.predict_y(xs.as_ref())?, p);
//! # Ok(())
//! # }
//! ```
#![warn(missing_docs)]

pub mod dgp;
pub mod error;
pub mod exact;
pub mod io;
pub mod kernels;
pub mod likelihood;
pub mod linalg;
pub mod mean;
pub mod model;
pub mod optim;
pub mod prediction;
pub mod svgp;

pub use dgp::{DeepGp, DeepGpConfig};
pub use error::{human_bytes, GpError, Result, MEMORY_LIMIT_BYTES};
pub use exact::{ExactGp, ExactGpConfig, ExactGpSpec};
pub use io::{load_model, model_from_json, saved_model_kind, ModelMetadata};
pub use kernels::{Kernel, KernelSpec};
pub use likelihood::{Gaussian, Likelihood, LikelihoodSpec};
pub use linalg::Cholesky;
pub use mean::{MeanFunction, MeanSpec};
pub use model::{FitReport, GpModel, ObjectiveKind};
pub use optim::{OptimizerKind, Transform};
pub use prediction::{FullCovPrediction, Prediction};
pub use svgp::{Svgp, SvgpConfig};
