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
//! - [`sim`]: differentiable simulators with exact Jacobians (dual numbers): Pendulum,
//!   cart-pole (Barto's and MC-PILCO's), Furuta (Qube-Servo 2); the "real" plants ([`Plant`]:
//!   true parameters, Coulomb friction, a dead zone) with their rewards and solve rules.
//! - [`sim2gp`]: SIM2GP — MAP fit, linearised-Laplace posterior, the GP view; [`nominal`]: the
//!   simulator at its nominal parameters.
//! - [`nlm`]: neural linear models (marginal likelihood) and their FSVI variant.
//! - [`residual`]: SIM2GP + NLM.
//! - [`gp_dynamics`], [`ensemble`]: the PILCO-style GP and PETS-style ensemble baselines.
//! - [`spec`]: every model by name ([`ModelSpec`]), as run files name them.
//! - [`effective_dim`]: `d̃ = Tr{(C + σ² I)⁻¹ C}`.
//!
//! SIM2GP on transitions of the real pendulum (wrong mass, length, damping and torque gain):
//!
//! ```
//! use std::sync::Arc;
//! use gprl_envs::{Action, Env, Vector};
//! use gprl_models::{DynamicsModel, Plant, Sim2Gp, Simulator, Transitions};
//! use rand::SeedableRng;
//! let mut plant = Plant::pendulum_swingup().without_unmodelled_effects();
//! let sim: Arc<dyn Simulator> = Arc::new(plant.nominal_simulator().clone());
//! let mut data = Transitions::new(2, 1);
//! plant.reset(Some(0))?;
//! for t in 0..100 {
//!     let s = plant.state();
//!     let a = [2.0 * (t as f64 * 0.3).sin()];
//!     plant.step(&Action::Continuous(Vector::from_slice(&a)?))?;
//!     data.push(&s, &a, &plant.state())?;
//! }
//! let mut model = Sim2Gp::new(sim, Default::default())?;
//! model.fit(&data, &mut rand_chacha::ChaCha8Rng::seed_from_u64(0))?;
//! let d = model.effective_dim(&data)?;
//! assert!(d > 1.0 && d <= 4.0, "d̃ = {d}"); // bounded by the 4 physical parameters
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod data;
pub mod effective_dim;
pub mod ensemble;
pub mod error;
pub mod file;
pub mod gp_dynamics;
mod io;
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
pub use nlm::{FsviConfig, FsviNeuralLinear, FsviSpec, NeuralLinear, NlmConfig, NlmSample};
pub use nominal::Nominal;
pub use residual::{Residual, ResidualConfig};
pub use sim::{Plant, Simulator, SwingUpTask};
pub use sim2gp::{GpView, LaplacePosterior, SampleKind, Sim2Gp, Sim2GpConfig};
pub use spec::ModelSpec;
