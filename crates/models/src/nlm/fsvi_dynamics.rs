//! The neural linear model with a GP prior in function space as a dynamics model of its own
//! (`type = "nlm-fsvi"`): [`super::FsviNeuralLinear`] fitted to `Δ` against either a zero-mean
//! SE-ARD prior whose scale comes from the data, or the nominal simulator's **SIM2GP prior** —
//! mean `f_θ₀(s, a) − s` and covariance `J Σ₀ Jᵀ`, the linearised-Laplace GP before any data
//! (Watson et al., "Neural linear models with Gaussian process priors", AABI 2021: physics as
//! the function-space prior of a black-box model). The prior is rebuilt at every fit (the SE
//! prior's variances are the targets' on the data).

use std::sync::Arc;

use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::config::{FsviSpec, NlmConfig};
use super::fsvi::{FsviNeuralLinear, FunctionPrior, SeArdPrior};
use crate::data::{check_len, Encoding, Transitions};
use crate::error::{ModelError, Result};
use crate::model::{BoxedStateModel, DynamicsModel, FitSummary};
use crate::sim::Simulator;
use crate::sim2gp::{ParamPrior, Sim2GpConfig};

/// Which function-space prior the standalone FSVI model uses.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FsviPriorKind {
    /// The nominal simulator's SIM2GP prior (`f_θ₀ − s`, `J Σ₀ Jᵀ`).
    #[default]
    Sim2gp,
    /// A zero-mean SE-ARD GP with the data's scale ([`FsviSpec`]).
    Se,
}

/// Settings of the standalone FSVI model.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct NlmFsviConfig {
    /// The prior (default `sim2gp`).
    pub prior: FsviPriorKind,
    /// The network and optimiser.
    pub nlm: NlmConfig,
    /// Measurement points and KL settings; the SE prior's scale.
    pub fsvi: FsviSpec,
    /// The SIM2GP prior's parameter prior (its `prior_scale`, `parameterisation`,
    /// `prior_mean`).
    pub sim2gp: Sim2GpConfig,
}

impl NlmFsviConfig {
    /// Check every field (the measurement box only when set).
    pub fn validate(&self) -> Result<()> {
        self.nlm.validate()?;
        self.fsvi.validate(&self.nlm)?;
        self.sim2gp.validate()
    }
}

/// The linearised SIM2GP prior of `sim` at its prior mean, as a [`FunctionPrior`] on `Δ`:
/// `m_j(x) = Δ_j(x; θ₀)`, `k_j(x, x') = s Σ_q J_jq(x) c_q² / p_q J_jq(x')` (`c = ∂θ/∂φ`, `p`
/// the prior precision in the fitted coordinates, `s` a scale).
pub struct Sim2GpFunctionPrior {
    sim: Arc<dyn Simulator>,
    encoding: Encoding,
    theta0: Vec<f64>,
    /// `c_q² / p_q` per parameter.
    weights: Vec<f64>,
    scale: f64,
}

impl Sim2GpFunctionPrior {
    /// The prior of `sim` under `cfg`'s parameter prior, covariance times `scale`; a flat
    /// prior direction (precision 0) is an error: the function prior would be improper.
    pub fn new(sim: Arc<dyn Simulator>, cfg: &Sim2GpConfig, scale: f64) -> Result<Self> {
        let prior = ParamPrior::new(sim.as_ref(), cfg)?;
        if prior.precision.iter().any(|p| p.is_nan() || *p <= 0.0) {
            return Err(ModelError::InvalidConfig {
                field: "sim2gp.prior_scale",
                value: format!("{:?}", prior.precision),
                reason: "the SIM2GP function prior needs a proper prior on every parameter",
            });
        }
        let theta0 = prior.theta(&prior.mean);
        let chain = prior.chain(&theta0);
        let weights = chain
            .iter()
            .zip(&prior.precision)
            .map(|(c, p)| c * c / p)
            .collect();
        let encoding = Encoding::new(sim.state_dim(), sim.action_dim(), sim.angle_dims())?;
        Ok(Self {
            sim,
            encoding,
            theta0,
            weights,
            scale,
        })
    }
}

impl Sim2GpFunctionPrior {
    /// Mean `Δ` (`[M, d_s]`) and the Jacobian rows `∂Δ/∂θ` (`[M, d_s, d_θ]`) at `x_m`.
    fn linearise(&self, x_m: &[f64], m: usize) -> Result<(Vec<f64>, Vec<f64>)> {
        let (ds, da, dt) = (
            self.sim.state_dim(),
            self.sim.action_dim(),
            self.theta0.len(),
        );
        check_len(
            "measurement points [M, d_s + d_a]",
            m * (ds + da),
            x_m.len(),
        )?;
        let mut next = vec![0.0; ds];
        let mut delta = vec![0.0; m * ds];
        let mut jac = vec![0.0; m * ds * dt];
        for (i, r) in x_m.chunks_exact(ds + da).enumerate() {
            let (s, a) = r.split_at(ds);
            self.sim.step_jacobians(
                &self.theta0,
                s,
                a,
                &mut next,
                &mut jac[i * ds * dt..(i + 1) * ds * dt],
                &mut [],
                &mut [],
            )?;
            self.encoding
                .delta(s, &next, &mut delta[i * ds..(i + 1) * ds]);
        }
        Ok((delta, jac))
    }

    /// Output `output`'s mean and covariance from [`Self::linearise`]'s numbers.
    fn output_of(
        &self,
        delta: &[f64],
        jac: &[f64],
        output: usize,
        m: usize,
    ) -> (Vec<f64>, Vec<f64>) {
        let (ds, dt) = (self.sim.state_dim(), self.theta0.len());
        let mean = (0..m).map(|i| delta[i * ds + output]).collect();
        let row = |i: usize| &jac[(i * ds + output) * dt..(i * ds + output + 1) * dt];
        let mut cov = vec![0.0; m * m];
        for a in 0..m {
            for b in 0..=a {
                let (ra, rb) = (row(a), row(b));
                let v: f64 = (0..dt)
                    .map(|q| ra[q] * self.weights[q] * rb[q])
                    .sum::<f64>()
                    * self.scale;
                cov[a * m + b] = v;
                cov[b * m + a] = v;
            }
        }
        (mean, cov)
    }
}

impl FunctionPrior for Sim2GpFunctionPrior {
    fn at(&self, output: usize, x_m: &[f64], m: usize) -> Result<(Vec<f64>, Vec<f64>)> {
        let ds = self.sim.state_dim();
        if output >= ds {
            return Err(ModelError::ShapeMismatch {
                what: "SIM2GP prior output",
                expected: ds,
                got: output + 1,
            });
        }
        let (delta, jac) = self.linearise(x_m, m)?;
        Ok(self.output_of(&delta, &jac, output, m))
    }

    /// One linearisation for every output (the FSVI fit asks for all of them each step).
    fn at_outputs(
        &self,
        outputs: usize,
        x_m: &[f64],
        m: usize,
    ) -> Result<Vec<(Vec<f64>, Vec<f64>)>> {
        check_len("SIM2GP prior outputs", self.sim.state_dim(), outputs)?;
        let (delta, jac) = self.linearise(x_m, m)?;
        Ok((0..outputs)
            .map(|j| self.output_of(&delta, &jac, j, m))
            .collect())
    }
}

/// The standalone FSVI dynamics model. See the module docs.
pub struct FsviDynamics {
    sim: Arc<dyn Simulator>,
    encoding: Encoding,
    cfg: NlmFsviConfig,
    /// The fitted model and, for the SE prior, the prior it was fitted against.
    fitted: Option<(FsviNeuralLinear, Option<SeArdPrior>)>,
}

impl FsviDynamics {
    /// An unfitted model for the plant `sim` describes; the measurement box must be set
    /// (`gprl mbrl` sets the plant's).
    pub fn new(sim: Arc<dyn Simulator>, cfg: NlmFsviConfig) -> Result<Self> {
        cfg.validate()?;
        if !cfg.fsvi.has_box() {
            return Err(ModelError::InvalidConfig {
                field: "fsvi.measurement_low/high",
                value: "empty".into(),
                reason: "set the measurement box (gprl mbrl sets the plant's)",
            });
        }
        cfg.fsvi
            .fsvi_config(&cfg.nlm)
            .validate(sim.state_dim() + sim.action_dim())?;
        let encoding = Encoding::new(sim.state_dim(), sim.action_dim(), sim.angle_dims())?;
        Ok(Self {
            sim,
            encoding,
            cfg,
            fitted: None,
        })
    }

    fn prior(&self, se: Option<&SeArdPrior>) -> Result<Arc<dyn FunctionPrior>> {
        Ok(match (self.cfg.prior, se) {
            (FsviPriorKind::Sim2gp, _) => Arc::new(Sim2GpFunctionPrior::new(
                self.sim.clone(),
                &self.cfg.sim2gp,
                self.cfg.fsvi.variance_scale,
            )?),
            (FsviPriorKind::Se, Some(p)) => Arc::new(p.clone()),
            (FsviPriorKind::Se, None) => {
                return Err(ModelError::InvalidConfig {
                    field: "prior",
                    value: "se".into(),
                    reason: "an SE prior needs its fitted scale",
                })
            }
        })
    }

    fn inner(&self) -> Result<&FsviNeuralLinear> {
        self.fitted
            .as_ref()
            .map(|(m, _)| m)
            .ok_or(ModelError::NotFitted { model: "nlm-fsvi" })
    }

    /// The fitted state as JSON (`null` before the first fit).
    pub fn state_json(&self) -> Result<serde_json::Value> {
        Ok(match &self.fitted {
            None => serde_json::Value::Null,
            Some((m, se)) => serde_json::json!({ "model": m.state_json()?, "se_prior": se }),
        })
    }

    /// Restore [`FsviDynamics::state_json`]'s output.
    pub fn restore_state(&mut self, state: &serde_json::Value) -> Result<()> {
        if state.is_null() {
            self.fitted = None;
            return Ok(());
        }
        #[derive(Deserialize)]
        #[serde(deny_unknown_fields)]
        struct St {
            model: serde_json::Value,
            se_prior: Option<SeArdPrior>,
        }
        let st: St = serde_json::from_value(state.clone())?;
        if let Some(p) = &st.se_prior {
            check_len(
                "model file se_prior variances",
                self.sim.state_dim(),
                p.variances.len(),
            )?;
            check_len(
                "model file se_prior lengthscales",
                self.sim.state_dim() + self.sim.action_dim(),
                p.lengthscales.len(),
            )?;
        }
        let prior = self.prior(st.se_prior.as_ref())?;
        let mut m = FsviNeuralLinear::new(
            self.encoding.clone(),
            self.cfg.fsvi.fsvi_config(&self.cfg.nlm),
            prior,
        )?;
        m.restore_state(&st.model)?;
        self.fitted = Some((m, st.se_prior));
        Ok(())
    }
}

impl DynamicsModel for FsviDynamics {
    fn name(&self) -> &'static str {
        "nlm-fsvi"
    }
    fn state_dim(&self) -> usize {
        self.encoding.state_dim
    }
    fn action_dim(&self) -> usize {
        self.encoding.action_dim
    }
    /// Builds the prior (the SE prior from `data`'s scale) and fits from scratch.
    fn fit(&mut self, data: &Transitions, rng: &mut ChaCha8Rng) -> Result<FitSummary> {
        data.validate()?;
        check_len("data state_dim", self.state_dim(), data.state_dim)?;
        check_len("data action_dim", self.action_dim(), data.action_dim)?;
        let se = match self.cfg.prior {
            FsviPriorKind::Se => Some(SeArdPrior::scaled_to(
                &self.cfg.fsvi,
                &self.encoding.deltas(data),
                data.state_dim,
            )),
            FsviPriorKind::Sim2gp => None,
        };
        let prior = self.prior(se.as_ref())?;
        let mut m = FsviNeuralLinear::new(
            self.encoding.clone(),
            self.cfg.fsvi.fsvi_config(&self.cfg.nlm),
            prior,
        )?;
        let summary = m.fit(data, rng)?;
        self.fitted = Some((m, se));
        Ok(summary)
    }
    fn predict(
        &self,
        states: &[f64],
        actions: &[f64],
        mean: &mut [f64],
        cov: &mut [f64],
    ) -> Result<()> {
        self.inner()?.predict(states, actions, mean, cov)
    }
    fn sample(&self, rng: &mut ChaCha8Rng) -> Result<BoxedStateModel> {
        self.inner()?.sample(rng)
    }
    fn mean_model(&self) -> Result<BoxedStateModel> {
        self.inner()?.mean_model()
    }
    /// The FSVI posterior's `d̃` ([`FsviNeuralLinear`]'s).
    fn effective_dim(&self, data: &Transitions) -> Result<f64> {
        self.inner()?.effective_dim(data)
    }
    fn state_json(&self) -> Result<serde_json::Value> {
        FsviDynamics::state_json(self)
    }
    fn noise_var(&self) -> Vec<f64> {
        self.fitted
            .as_ref()
            .map(|(m, _)| m.noise_var())
            .unwrap_or_default()
    }
}
