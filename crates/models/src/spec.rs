//! Model specifications: every dynamics model a run file can name (`[model]`, `type = "..."`),
//! and [`ModelSpec::build`], which makes it for a simulator — the one place that knows every
//! model, so that experiment tooling and the CLI need not.
//!
//! ```
//! use std::sync::Arc;
//! use gprl_models::spec::ModelSpec;
//! use gprl_models::sim::Plant;
//! let spec: ModelSpec = toml::from_str("type = \"sim2gp\"\nmax_iters = 50").unwrap();
//! let plant = Plant::pendulum_swingup();
//! let model = spec.build(Arc::new(plant.nominal_simulator().clone()))?;
//! assert_eq!(model.name(), "sim2gp");
//! # Ok::<(), gprl_models::ModelError>(())
//! ```

use std::sync::Arc;

use serde::{Deserialize, Serialize};

use crate::data::Encoding;
use crate::ensemble::{Ensemble, EnsembleConfig};
use crate::error::Result;
use crate::gp_dynamics::{GpDynamics, GpDynamicsConfig};
use crate::model::DynamicsModel;
use crate::nlm::{FsviDynamics, NeuralLinear, NlmConfig, NlmFsviConfig};
use crate::nominal::Nominal;
use crate::residual::{Residual, ResidualConfig};
use crate::sim::Simulator;
use crate::sim2gp::{Sim2Gp, Sim2GpConfig};

/// A dynamics model and its settings (`type = "sim2gp" | "sim2gp-nlm" | "nlm" | "gp" |
/// "ensemble" | "nominal"`; every other key is a field of that model's config, all optional).
/// `sim2gp-fsvi` is `type = "sim2gp-nlm"` with an `[fsvi]` table; `nlm-fsvi` the NLM by FSVI.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "kebab-case", deny_unknown_fields)]
pub enum ModelSpec {
    /// SIM2GP: the simulator with a linearised-Laplace posterior over its parameters.
    Sim2gp(Sim2GpConfig),
    /// SIM2GP + a neural linear model of the residual (with an `[fsvi]` table: fitted by
    /// function-space VI, and then called `sim2gp-fsvi`).
    Sim2gpNlm(ResidualConfig),
    /// A neural linear model alone (black box).
    Nlm(NlmConfig),
    /// A neural linear model fitted by function-space VI against a GP prior (SIM2GP's or an
    /// SE-ARD one).
    NlmFsvi(NlmFsviConfig),
    /// PILCO-style SE-ARD GP per output.
    Gp(GpDynamicsConfig),
    /// PETS-style probabilistic ensemble.
    Ensemble(EnsembleConfig),
    /// The simulator at its nominal (wrong) parameters, no learning of the dynamics.
    Nominal {},
}

impl ModelSpec {
    /// The names accepted as `type`.
    pub const NAMES: [&'static str; 8] = [
        "sim2gp",
        "sim2gp-nlm",
        "sim2gp-fsvi",
        "nlm",
        "nlm-fsvi",
        "gp",
        "ensemble",
        "nominal",
    ];

    /// The model's short name (its `type`).
    pub fn name(&self) -> &'static str {
        match self {
            ModelSpec::Sim2gp(_) => "sim2gp",
            ModelSpec::Sim2gpNlm(c) if c.fsvi.is_some() => "sim2gp-fsvi",
            ModelSpec::Sim2gpNlm(_) => "sim2gp-nlm",
            ModelSpec::Nlm(_) => "nlm",
            ModelSpec::NlmFsvi(_) => "nlm-fsvi",
            ModelSpec::Gp(_) => "gp",
            ModelSpec::Ensemble(_) => "ensemble",
            ModelSpec::Nominal {} => "nominal",
        }
    }

    /// The default settings of the model called `name`.
    pub fn default_for(name: &str) -> Result<Self> {
        Ok(match name {
            "sim2gp" => ModelSpec::Sim2gp(Sim2GpConfig::default()),
            "sim2gp-nlm" => ModelSpec::Sim2gpNlm(ResidualConfig::default()),
            "sim2gp-fsvi" => ModelSpec::Sim2gpNlm(ResidualConfig {
                fsvi: Some(crate::nlm::FsviSpec::default()),
                ..ResidualConfig::default()
            }),
            "nlm" => ModelSpec::Nlm(NlmConfig::default()),
            "nlm-fsvi" => ModelSpec::NlmFsvi(NlmFsviConfig::default()),
            "gp" => ModelSpec::Gp(GpDynamicsConfig::default()),
            "ensemble" => ModelSpec::Ensemble(EnsembleConfig::default()),
            "nominal" => ModelSpec::Nominal {},
            other => {
                return Err(crate::ModelError::UnknownName {
                    what: "model",
                    name: other.to_string(),
                    expected: Self::NAMES.join(", "),
                })
            }
        })
    }

    /// Whether the model uses the simulator (the physics-based ones).
    pub fn uses_simulator(&self) -> bool {
        matches!(
            self,
            ModelSpec::Sim2gp(_) | ModelSpec::Sim2gpNlm(_) | ModelSpec::Nominal {}
        ) || matches!(self, ModelSpec::NlmFsvi(c) if c.prior == crate::nlm::FsviPriorKind::Sim2gp)
    }

    /// Validate the settings (the encoding of the black-box models is set by [`Self::build`]).
    pub fn validate(&self) -> Result<()> {
        match self {
            ModelSpec::Sim2gp(c) => c.validate(),
            ModelSpec::Sim2gpNlm(c) => c.validate(),
            ModelSpec::Nlm(c) => c.validate(),
            ModelSpec::NlmFsvi(c) => c.validate(),
            ModelSpec::Gp(c) => {
                let mut c = c.clone();
                c.encoding = Encoding::new(1, 1, &[])?;
                c.validate()
            }
            ModelSpec::Ensemble(c) => {
                let mut c = c.clone();
                c.encoding = Encoding::new(1, 1, &[])?;
                c.validate()
            }
            ModelSpec::Nominal {} => Ok(()),
        }
    }

    /// An unfitted model for the plant that `sim` describes (its nominal simulator): the
    /// physics-based models use `sim`; the black-box ones take its state and action sizes and
    /// angle entries (encoded as `(sin, cos)`).
    pub fn build(&self, sim: Arc<dyn Simulator>) -> Result<Box<dyn DynamicsModel>> {
        let encoding = Encoding::new(sim.state_dim(), sim.action_dim(), sim.angle_dims())?;
        Ok(match self {
            ModelSpec::Sim2gp(c) => Box::new(Sim2Gp::new(sim, c.clone())?),
            ModelSpec::Sim2gpNlm(c) => Box::new(Residual::new(sim, c.clone())?),
            ModelSpec::Nlm(c) => Box::new(NeuralLinear::new(encoding, c.clone())?),
            ModelSpec::NlmFsvi(c) => Box::new(FsviDynamics::new(sim, c.clone())?),
            ModelSpec::Gp(c) => {
                let mut c = c.clone();
                c.encoding = encoding;
                Box::new(GpDynamics::new(c)?)
            }
            ModelSpec::Ensemble(c) => {
                let mut c = c.clone();
                c.encoding = encoding;
                Box::new(Ensemble::new(c)?)
            }
            ModelSpec::Nominal {} => Box::new(Nominal::new(sim)),
        })
    }

    /// The model for `sim` with the fitted state `state` of a model file ([`crate::file`]):
    /// sizes are checked against the simulator before anything is built.
    pub fn restore(
        &self,
        sim: Arc<dyn Simulator>,
        state: &serde_json::Value,
    ) -> Result<Box<dyn DynamicsModel>> {
        let encoding = Encoding::new(sim.state_dim(), sim.action_dim(), sim.angle_dims())?;
        Ok(match self {
            ModelSpec::Sim2gp(_) => Box::new(Sim2Gp::from_state_json(sim, state)?),
            ModelSpec::Sim2gpNlm(c) => {
                let mut m = Residual::new(sim, c.clone())?;
                m.restore_state(state)?;
                Box::new(m)
            }
            ModelSpec::Nlm(c) => {
                let mut m = NeuralLinear::new(encoding, c.clone())?;
                m.restore_state(state)?;
                Box::new(m)
            }
            ModelSpec::NlmFsvi(c) => {
                let mut m = FsviDynamics::new(sim, c.clone())?;
                m.restore_state(state)?;
                Box::new(m)
            }
            ModelSpec::Gp(c) => {
                let mut c = c.clone();
                c.encoding = encoding;
                let mut m = GpDynamics::new(c)?;
                m.restore_state(state)?;
                Box::new(m)
            }
            ModelSpec::Ensemble(c) => {
                let mut c = c.clone();
                c.encoding = encoding;
                let mut m = Ensemble::new(c)?;
                m.restore_state(state)?;
                Box::new(m)
            }
            ModelSpec::Nominal {} => {
                let mut m = Nominal::new(sim);
                m.restore_state(state)?;
                Box::new(m)
            }
        })
    }
}
