//! Bayesian dynamics models for model-based control.
//!
//! The third method of Watson's "Inference, models and priors for control" ("distributions over
//! predictions"): a differentiable simulator with unknown physical parameters `θ` becomes a
//! Gaussian process by the linearised Laplace approximation (SIM2GP),
//! `q(s' | s, a) = N(f_θMAP(s, a), J Σ_θ Jᵀ + σ² I)`, `J = ∂f_θ/∂θ` at `θ_MAP`, combined with
//! black-box function approximation (neural linear models, residual models, function-space VI).
//!
//! - [`data`]: transition data sets, the `(sin, cos)` input encoding, state-difference targets.
//! - [`model`]: the [`DynamicsModel`] seam — fit, predict (mean and covariance), posterior
//!   function samples and the mean model as [`gprl_control::dynamics::StateModel`]s, `d̃`.
//! - [`sim`]: differentiable simulators with exact Jacobians.
//! - [`effective_dim`]: `d̃ = Tr{(C + σ² I)⁻¹ C}`.

pub mod data;
pub mod effective_dim;
pub mod ensemble;
pub mod error;
pub mod gp_dynamics;
pub mod model;
pub mod nlm;
pub mod nominal;
pub mod residual;
pub mod sim;
pub mod sim2gp;
pub mod spec;

pub use data::{Encoding, Transitions};
pub use ensemble::{Ensemble, EnsembleConfig};
pub use error::{ModelError, Result};
pub use gp_dynamics::{GpDynamics, GpDynamicsConfig};
pub use model::{BoxedStateModel, DynamicsModel, FitSummary};
pub use nlm::{FsviConfig, FsviNeuralLinear, NeuralLinear, NlmConfig, NlmSample};
pub use nominal::Nominal;
pub use residual::{Residual, ResidualConfig};
pub use sim::{Plant, Simulator, SwingUpTask};
pub use sim2gp::{GpView, LaplacePosterior, SampleKind, Sim2Gp, Sim2GpConfig};
pub use spec::ModelSpec;
