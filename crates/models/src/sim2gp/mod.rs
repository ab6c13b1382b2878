//! SIM2GP: a differentiable simulator `f_θ(s, a)` with unknown physical parameters `θ` turned
//! into a Gaussian process by the linearised Laplace approximation,
//!
//! `q(s' | s, a) = N(f_θMAP(s, a), J Σ_φ Jᵀ + diag(σ²))`, `J = ∂f/∂φ` at `φ_MAP`,
//! `Σ_φ = (Σ_n J_nᵀ Λ J_n + P₀)⁻¹`, `Λ = diag(1/σ²)`,
//!
//! where `φ` are the fitted coordinates of `θ` (`θ = exp(φ)` for positive physical constants,
//! see [`Parameterisation`]) with the Gaussian prior `N(φ₀, P₀⁻¹)`.
//!
//! Sources: Khan, Immer, Abedi & Korzepa, "Approximate inference turns deep networks into
//! Gaussian processes" (NeurIPS 2019) — the linearised (GGN) Laplace posterior of a model is the
//! posterior of a GP with kernel `J(x) Σ₀ J(x')ᵀ`; Immer, Korzepa & Bauer, "Improving
//! predictions of Bayesian neural nets via local linearization" (AISTATS 2021) and the
//! `laplace-torch` library (Daxberger et al. 2021) — predict with the linearised model, not the
//! nonlinear one at sampled parameters, for consistency with the GGN posterior. Here the
//! "network" is a physics simulator with a handful of parameters, so every computation is in
//! the `d_θ × d_θ` weight space (the design note `docs/design/sim2gp.md` gives the choices).
//!
//! - [`config`]: [`Sim2GpConfig`] — prior, parameterisation, noise, fit, sample kind.
//! - [`prior`]: [`ParamPrior`], the prior resolved against a simulator and `θ(φ)`.
//! - `fit` (private): the MAP by Levenberg-Marquardt on the exact Jacobians.
//! - [`posterior`]: [`LaplacePosterior`] and the linearised predictive.
//! - [`sample`]: [`SimFunction`], posterior function samples and the mean model.
//! - [`gp_view`]: [`GpView`], the same posterior as an exact multi-output GP.

pub mod config;
mod fit;
pub mod gp_view;
pub mod posterior;
pub mod prior;
pub mod sample;

pub(crate) use posterior::check_data;

use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

use gprl_gp::linalg::{Cholesky, Mat};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

use crate::data::{check_len, Transitions};
use crate::error::{ModelError, Result};
use crate::model::{BoxedStateModel, DynamicsModel, FitSummary};
use crate::sim::Simulator;

pub use config::{NoiseModel, Parameterisation, PriorScale, SampleKind, Sim2GpConfig};
pub use gp_view::GpView;
pub use posterior::LaplacePosterior;
pub use prior::ParamPrior;
pub use sample::{to_control_error, SimFunction};

/// The format tag of a SIM2GP model file.
pub const FILE_FORMAT: &str = "gprl-sim2gp/1";

/// A SIM2GP dynamics model around a simulator (see the [module docs](self)).
pub struct Sim2Gp {
    sim: Arc<dyn Simulator>,
    config: Sim2GpConfig,
    prior: ParamPrior,
    posterior: Option<LaplacePosterior>,
}

/// What a model file holds.
#[derive(Serialize, Deserialize)]
struct Sim2GpFile {
    format: String,
    simulator: String,
    param_names: Vec<String>,
    state_dim: usize,
    action_dim: usize,
    config: Sim2GpConfig,
    prior: ParamPrior,
    posterior: Option<LaplacePosterior>,
}

impl Sim2Gp {
    /// A model for `sim` (unfitted); validates `config` against the simulator.
    pub fn new(sim: Arc<dyn Simulator>, config: Sim2GpConfig) -> Result<Self> {
        let prior = ParamPrior::new(&*sim, &config)?;
        if let NoiseModel::Fixed(v) = &config.noise {
            if v.len() != 1 {
                check_len("noise.fixed [d_s]", sim.state_dim(), v.len())?;
            }
        }
        Ok(Self {
            sim,
            config,
            prior,
            posterior: None,
        })
    }

    /// The simulator.
    pub fn simulator(&self) -> &Arc<dyn Simulator> {
        &self.sim
    }

    /// The configuration.
    pub fn config(&self) -> &Sim2GpConfig {
        &self.config
    }

    /// The resolved prior.
    pub fn prior(&self) -> &ParamPrior {
        &self.prior
    }

    /// The Laplace posterior (`None` before [`DynamicsModel::fit`]).
    pub fn posterior(&self) -> Option<&LaplacePosterior> {
        self.posterior.as_ref()
    }

    fn fitted(&self) -> Result<&LaplacePosterior> {
        self.posterior
            .as_ref()
            .ok_or(ModelError::NotFitted { model: "sim2gp" })
    }

    /// `θ_MAP` in physical units.
    pub fn theta_map(&self) -> Result<&[f64]> {
        Ok(&self.fitted()?.theta_map)
    }

    /// The noise variances the first fit starts from (`d_s`).
    fn initial_noise(&self) -> Vec<f64> {
        let ds = self.sim.state_dim();
        let floor = self.config.noise_floor;
        match &self.config.noise {
            NoiseModel::Fixed(v) if v.len() == 1 => vec![v[0].max(floor); ds],
            NoiseModel::Fixed(v) => v.iter().map(|x| x.max(floor)).collect(),
            NoiseModel::Residual { init, .. } => vec![init.max(floor); ds],
        }
    }

    /// One posterior function sample of the given kind (see [`DynamicsModel::sample`], which
    /// uses [`Sim2GpConfig::sample_kind`]).
    pub fn sample_kind(&self, kind: SampleKind, rng: &mut ChaCha8Rng) -> Result<SimFunction> {
        let post = self.fitted()?;
        let l = post.cov_factor()?;
        let p = post.dim();
        let z: Vec<f64> = (0..p).map(|_| rng.sample(StandardNormal)).collect();
        let offset: Vec<f64> = (0..p)
            .map(|i| (0..=i).map(|j| l[(i, j)] * z[j]).sum())
            .collect();
        Ok(match kind {
            SampleKind::Nonlinear => {
                let phi: Vec<f64> = post
                    .phi_map
                    .iter()
                    .zip(&offset)
                    .map(|(m, o)| m + o)
                    .collect();
                SimFunction::nonlinear(self.sim.clone(), self.prior.theta(&phi))
            }
            SampleKind::Linearised => SimFunction::linearised(
                self.sim.clone(),
                post.theta_map.clone(),
                self.prior.chain(&post.theta_map),
                offset,
            ),
        })
    }

    /// The posterior as an exact GP on `data` (the training set of the view; usually the data
    /// the model was fitted to), linearised at `φ_MAP`.
    pub fn gp_view(&self, data: &Transitions) -> Result<GpView> {
        let post = self.fitted()?;
        GpView::new(
            self.sim.clone(),
            &self.prior,
            &post.phi_map,
            &post.noise_var,
            data,
        )
    }

    /// The model as JSON: configuration, prior, posterior and the simulator's name.
    pub fn to_json(&self) -> Result<String> {
        Ok(serde_json::to_string_pretty(&self.file())?)
    }

    /// The model-file content.
    fn file(&self) -> Sim2GpFile {
        Sim2GpFile {
            format: FILE_FORMAT.to_string(),
            simulator: self.sim.name().to_string(),
            param_names: self
                .sim
                .param_names()
                .iter()
                .map(|s| s.to_string())
                .collect(),
            state_dim: self.sim.state_dim(),
            action_dim: self.sim.action_dim(),
            config: self.config.clone(),
            prior: self.prior.clone(),
            posterior: self.posterior.clone(),
        }
    }

    /// A model from [`Sim2Gp::to_json`]'s output for `sim`: a file written for another
    /// simulator (name or parameter names) is [`ModelError::WrongEnvironment`].
    pub fn from_json(sim: Arc<dyn Simulator>, json: &str) -> Result<Self> {
        Self::from_file(sim, serde_json::from_str(json)?)
    }

    /// A model from its parsed model-file content (every check of [`Sim2Gp::from_json`]).
    fn from_file(sim: Arc<dyn Simulator>, file: Sim2GpFile) -> Result<Self> {
        if file.format != FILE_FORMAT {
            return Err(ModelError::InvalidConfig {
                field: "format",
                value: file.format,
                reason: "not a gprl-sim2gp/1 model file",
            });
        }
        if file.simulator != sim.name() {
            return Err(ModelError::WrongEnvironment {
                expected: sim.name().to_string(),
                found: file.simulator,
            });
        }
        if file
            .param_names
            .iter()
            .map(String::as_str)
            .ne(sim.param_names().iter().copied())
        {
            return Err(ModelError::WrongEnvironment {
                expected: format!("{} with parameters {:?}", sim.name(), sim.param_names()),
                found: format!("{} with parameters {:?}", file.simulator, file.param_names),
            });
        }
        check_len("model file state_dim", sim.state_dim(), file.state_dim)?;
        check_len("model file action_dim", sim.action_dim(), file.action_dim)?;
        let mut model = Self::new(sim, file.config)?;
        let p = model.prior.dim();
        check_len("model file prior log [d_θ]", p, file.prior.log.len())?;
        check_len("model file prior mean [d_θ]", p, file.prior.mean.len())?;
        check_len(
            "model file prior precision [d_θ]",
            p,
            file.prior.precision.len(),
        )?;
        crate::data::check_finite("model file prior mean", &file.prior.mean)?;
        crate::data::check_finite("model file prior precision", &file.prior.precision)?;
        model.prior = file.prior;
        if let Some(post) = &file.posterior {
            post.check(p, model.sim.state_dim())?;
        }
        model.posterior = file.posterior;
        Ok(model)
    }

    /// The model-file content ([`Sim2Gp::to_json`]) as a JSON value, for [`crate::file`].
    pub fn state_json(&self) -> Result<serde_json::Value> {
        Ok(serde_json::to_value(self.file())?)
    }

    /// [`Sim2Gp::from_json`] from a JSON value.
    pub fn from_state_json(sim: Arc<dyn Simulator>, state: &serde_json::Value) -> Result<Self> {
        Self::from_file(sim, serde_json::from_value(state.clone())?)
    }

    /// Write [`Sim2Gp::to_json`] to `path` atomically (a temporary sibling renamed into place).
    pub fn save(&self, path: &Path) -> Result<()> {
        crate::io::write_atomic(path, &self.to_json()?)
    }

    /// Read a model file written by [`Sim2Gp::save`] for `sim`.
    pub fn load(sim: Arc<dyn Simulator>, path: &Path) -> Result<Self> {
        Self::from_json(sim, &crate::io::read_text(path)?)
    }
}

impl DynamicsModel for Sim2Gp {
    fn name(&self) -> &'static str {
        "sim2gp"
    }

    fn state_dim(&self) -> usize {
        self.sim.state_dim()
    }

    fn action_dim(&self) -> usize {
        self.sim.action_dim()
    }

    /// The MAP by Levenberg-Marquardt (with the residual-variance noise rounds of
    /// [`NoiseModel::Residual`]), then the Laplace posterior at the MAP. The fit is
    /// deterministic: `rng` is not used. The summary's objective is `E(φ_MAP)`.
    fn fit(&mut self, data: &Transitions, _rng: &mut ChaCha8Rng) -> Result<FitSummary> {
        let start = Instant::now();
        check_data(&*self.sim, data)?;
        let rounds = match self.config.noise {
            NoiseModel::Fixed(_) => 1,
            NoiseModel::Residual { rounds, .. } => rounds,
        };
        let ds = self.sim.state_dim();
        let mut noise = self.initial_noise();
        let mut phi = self.prior.mean.clone();
        let mut iterations = 0;
        let mut objective = f64::NAN;
        for round in 0..rounds {
            if round > 0 && !data.is_empty() {
                let lin = fit::linearise(&*self.sim, &self.prior, &phi, data)?;
                noise = fit::residual_variance(&lin, ds, self.config.noise_floor);
            }
            let m = fit::levenberg_marquardt(
                &*self.sim,
                &self.prior,
                data,
                &noise,
                phi,
                self.config.max_iters,
                self.config.tol,
            )?;
            phi = m.phi;
            iterations += m.iterations;
            objective = m.objective;
        }
        let lin = fit::linearise(&*self.sim, &self.prior, &phi, data)?;
        self.posterior = Some(LaplacePosterior::new(
            &self.prior,
            &lin,
            phi,
            noise,
            objective,
        )?);
        Ok(FitSummary {
            objective,
            iterations,
            seconds: start.elapsed().as_secs_f64(),
        })
    }

    fn predict(
        &self,
        states: &[f64],
        actions: &[f64],
        mean: &mut [f64],
        cov: &mut [f64],
    ) -> Result<()> {
        posterior::predict(
            &*self.sim,
            &self.prior,
            self.fitted()?,
            states,
            actions,
            mean,
            cov,
        )
    }

    fn sample(&self, rng: &mut ChaCha8Rng) -> Result<BoxedStateModel> {
        Ok(Box::new(self.sample_kind(self.config.sample_kind, rng)?))
    }

    fn mean_model(&self) -> Result<BoxedStateModel> {
        let post = self.fitted()?;
        Ok(Box::new(SimFunction::nonlinear(
            self.sim.clone(),
            post.theta_map.clone(),
        )))
    }

    /// `d̃ = Tr{(C̃ + I)⁻¹ C̃}` of the prior kernel `C̃ = Λ^{1/2} J Σ₀ Jᵀ Λ^{1/2}` on the
    /// inputs of `data` (`J` at `φ_MAP`, stacked over points and outputs, `Λ` the fitted noise
    /// precision), computed in weight space as `Tr{(G + P₀)⁻¹ G}`, `G = Σ_n J_nᵀ Λ J_n` — which
    /// also holds for a flat prior direction; `d̃ ≤ d_θ`.
    fn effective_dim(&self, data: &Transitions) -> Result<f64> {
        let post = self.fitted()?;
        check_data(&*self.sim, data)?;
        let lin = fit::linearise(&*self.sim, &self.prior, &post.phi_map, data)?;
        let p = self.prior.dim();
        let (g, _) = lin.normal_equations(&post.noise_var, p);
        effective_dim_weight_space(&g, &self.prior.precision)
    }

    fn state_json(&self) -> Result<serde_json::Value> {
        Sim2Gp::state_json(self)
    }
    fn noise_var(&self) -> Vec<f64> {
        match &self.posterior {
            Some(p) => p.noise_var.clone(),
            None => self.initial_noise(),
        }
    }
}

/// `Tr{(G + P₀)⁻¹ G} = d_θ − Tr{(G + P₀)⁻¹ P₀}` for a whitened Gauss-Newton matrix `G`
/// (`[d_θ, d_θ]`) and a diagonal prior precision `P₀`.
pub fn effective_dim_weight_space(g: &Mat<f64>, prior_precision: &[f64]) -> Result<f64> {
    let p = prior_precision.len();
    check_len("G [d_θ, d_θ]", p * p, g.nrows() * g.ncols())?;
    if p == 0 {
        return Ok(0.0);
    }
    let h = Mat::from_fn(p, p, |i, j| {
        g[(i, j)] + if i == j { prior_precision[i] } else { 0.0 }
    });
    let chol = Cholesky::factor_without_jitter(h.as_ref()).map_err(|_| {
        ModelError::NotPositiveDefinite {
            what: "G + P₀ (effective dimension)",
            jitter: 0.0,
        }
    })?;
    let inv = chol.inverse();
    let tr: f64 = (0..p).map(|i| inv[(i, i)] * prior_precision[i]).sum();
    Ok(p as f64 - tr)
}
