//! Residual model `f_RES = f_SIM2GP + f_NLM`: a simulator made Bayesian by the linearised
//! Laplace approximation ([`crate::sim2gp`]) plus a neural linear model ([`crate::nlm`]) of what
//! the simulator misses (Saveriano et al., "Data-efficient control policy search using residual
//! dynamics learning", IROS 2017; the combination with SIM2GP is Watson's "Inference, models and
//! priors for control", "Combining physics and Bayesian function approximation").
//!
//! The two parts are independent Gaussian processes, so their sum is one GP with the
//! concatenated feature map `[J(x), φ(x)]` and the block-diagonal ("factorised") weight
//! covariance `diag(Σ_θ, Σ_w)` of the slides; its effective dimension is bounded by the number
//! of physical parameters plus the NLM's features ([`Residual`]'s `effective_dim`).
//!
//! Fit by **backfitting** (Hastie & Tibshirani, "Generalized additive models", 1990): SIM2GP on
//! the data, the NLM on what SIM2GP's mean misses, then (`backfit_rounds > 1`) SIM2GP again on
//! the data with the NLM's mean removed and the NLM on the new residual. The aleatoric noise is
//! the NLM's (the last stage sees the final residual); SIM2GP's own noise estimate only weights
//! its fit and its Laplace posterior.
//!
//! Before that, a **validation check** ([`ResidualConfig::validation_fraction`]): the NLM is fitted
//! to SIM2GP's residual on 80 % of the transitions and kept only if its mean explains at least
//! 20 % of the residual on the other 20 %; otherwise the model is SIM2GP alone (until a later fit,
//! on more data, passes). A few dozen transitions of a first episode let the network overfit
//! and its posterior samples misguide the planner; the check measured and fixed exactly that
//! (docs/design/sim2gp.md).
//!
//! Samples are consistent across a rollout: one SIM2GP draw (θ, or its linearised function) and
//! one draw of the NLM's last-layer weights, added.

mod file;
mod sample;

use std::sync::Arc;
use std::time::Instant;

use gprl_gp::linalg::Mat;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::data::{check_len, Encoding, Transitions};
use crate::error::{ModelError, Result};
use crate::model::{BoxedStateModel, DynamicsModel, FitSummary};
use crate::nlm::{FsviNeuralLinear, FsviSpec, NeuralLinear, NlmConfig, NlmSample, SeArdPrior};
use crate::sim::Simulator;
use crate::sim2gp::{effective_dim_weight_space, Sim2Gp, Sim2GpConfig};

pub use sample::ResidualFunction;

/// Configuration of a [`Residual`] model.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ResidualConfig {
    /// The physics part.
    pub sim2gp: Sim2GpConfig,
    /// The black-box part (fit to SIM2GP's residual).
    pub nlm: NlmConfig,
    /// Backfitting rounds (≥ 1; default 2: SIM2GP, NLM, SIM2GP without the NLM's mean, NLM).
    pub backfit_rounds: usize,
    /// Fraction of the transitions held out to validate the NLM (default 0.2; 0 turns the check
    /// off). The NLM is fitted to SIM2GP's residual on the rest; it is kept only if its mean
    /// reduces the squared residual of the held-out part to at most `validation_ratio` of the
    /// residual without it — otherwise the model is SIM2GP alone until a later fit passes. The
    /// check guards the first episodes, where a few dozen transitions let the network overfit.
    pub validation_fraction: f64,
    /// The largest ratio of held-out squared residuals (with / without the NLM) that keeps the
    /// NLM (default 0.8).
    pub validation_ratio: f64,
    /// Fit the black-box part by function-space VI against a zero-mean SE-ARD GP prior on the
    /// residual ([`FsviSpec`]; the model is then called `sim2gp-fsvi`) instead of the NLM's
    /// marginal likelihood (`None`, the default). `nlm` still gives the network and optimiser.
    pub fsvi: Option<FsviSpec>,
}

impl Default for ResidualConfig {
    fn default() -> Self {
        Self {
            sim2gp: Sim2GpConfig::default(),
            nlm: NlmConfig::default(),
            backfit_rounds: 2,
            validation_fraction: 0.2,
            validation_ratio: 0.8,
            fsvi: None,
        }
    }
}

impl ResidualConfig {
    /// Check every field (and both parts' configs).
    pub fn validate(&self) -> Result<()> {
        self.sim2gp.validate()?;
        self.nlm.validate()?;
        if self.backfit_rounds == 0 || self.backfit_rounds > 20 {
            return Err(ModelError::InvalidConfig {
                field: "backfit_rounds",
                value: self.backfit_rounds.to_string(),
                reason: "must be in 1..=20",
            });
        }
        if !(0.0..0.9).contains(&self.validation_fraction) {
            return Err(ModelError::InvalidConfig {
                field: "validation_fraction",
                value: self.validation_fraction.to_string(),
                reason: "must be in [0, 0.9)",
            });
        }
        if !(self.validation_ratio > 0.0 && self.validation_ratio <= 1.0) {
            return Err(ModelError::InvalidConfig {
                field: "validation_ratio",
                value: self.validation_ratio.to_string(),
                reason: "must be in (0, 1]",
            });
        }
        if let Some(f) = &self.fsvi {
            f.validate(&self.nlm)?;
        }
        Ok(())
    }
}

/// SIM2GP + NLM residual dynamics model (see the [module docs](self)).
pub struct Residual {
    sim: Arc<dyn Simulator>,
    base: Sim2Gp,
    nlm: NeuralLinear,
    /// The FSVI part and its prior (with [`ResidualConfig::fsvi`], after a fit).
    fsvi: Option<(FsviNeuralLinear, SeArdPrior)>,
    encoding: Encoding,
    cfg: ResidualConfig,
    fitted: bool,
    /// Whether the last fit kept the NLM (see [`ResidualConfig::validation_fraction`]).
    active: bool,
}

impl Residual {
    /// An unfitted residual model on `sim`; the NLM sees the simulator's state with its angles
    /// as `(sin, cos)`.
    pub fn new(sim: Arc<dyn Simulator>, cfg: ResidualConfig) -> Result<Self> {
        cfg.validate()?;
        let encoding = Encoding::new(sim.state_dim(), sim.action_dim(), sim.angle_dims())?;
        if let Some(f) = &cfg.fsvi {
            if !f.has_box() {
                return Err(ModelError::InvalidConfig {
                    field: "fsvi.measurement_low/high",
                    value: "empty".into(),
                    reason: "set the measurement box (gprl mbrl sets the plant's)",
                });
            }
            f.fsvi_config(&cfg.nlm)
                .validate(sim.state_dim() + sim.action_dim())?;
        }
        let base = Sim2Gp::new(sim.clone(), cfg.sim2gp.clone())?;
        let nlm = NeuralLinear::new(encoding.clone(), cfg.nlm.clone())?;
        Ok(Self {
            sim,
            base,
            nlm,
            fsvi: None,
            encoding,
            cfg,
            fitted: false,
            active: false,
        })
    }

    /// Whether the last fit kept the NLM part (it passed the validation check).
    pub fn nlm_active(&self) -> bool {
        self.active
    }

    /// The physics part.
    pub fn sim2gp(&self) -> &Sim2Gp {
        &self.base
    }

    /// The black-box part.
    pub fn nlm(&self) -> &NeuralLinear {
        &self.nlm
    }

    /// The configuration.
    pub fn config(&self) -> &ResidualConfig {
        &self.cfg
    }

    fn check_fitted(&self) -> Result<()> {
        if self.fitted {
            Ok(())
        } else {
            Err(ModelError::NotFitted {
                model: "sim2gp-nlm",
            })
        }
    }

    /// Fit the black-box part to `Δ − base_delta` (the NLM's marginal likelihood, or FSVI
    /// against the residual prior of [`FsviSpec`]).
    fn fit_part(
        &mut self,
        data: &Transitions,
        base_delta: &[f64],
        rng: &mut ChaCha8Rng,
    ) -> Result<FitSummary> {
        let Some(f) = self.cfg.fsvi.clone() else {
            return self.nlm.fit_residual(data, base_delta, rng);
        };
        let prior = self.residual_prior(&f, data, base_delta);
        let mut m = FsviNeuralLinear::new(
            self.encoding.clone(),
            f.fsvi_config(&self.cfg.nlm),
            Arc::new(prior.clone()),
        )?;
        let summary = m.fit_residual(data, base_delta, rng)?;
        self.fsvi = Some((m, prior));
        Ok(summary)
    }

    /// The zero-mean SE-ARD prior on the residual: lengthscales a fraction of the measurement
    /// box's widths, variances a multiple of the residual's variance on `data`.
    fn residual_prior(&self, f: &FsviSpec, data: &Transitions, base_delta: &[f64]) -> SeArdPrior {
        let residual: Vec<f64> = self
            .encoding
            .deltas(data)
            .iter()
            .zip(base_delta)
            .map(|(t, b)| t - b)
            .collect();
        SeArdPrior::scaled_to(f, &residual, data.state_dim)
    }

    fn fsvi_part(&self) -> Result<&FsviNeuralLinear> {
        self.fsvi
            .as_ref()
            .map(|(m, _)| m)
            .ok_or(ModelError::NotFitted {
                model: "sim2gp-fsvi",
            })
    }

    /// The black-box part's mean `Δ` and epistemic variance.
    fn part_predict_delta(
        &self,
        states: &[f64],
        actions: &[f64],
        mean: &mut [f64],
        var: &mut [f64],
    ) -> Result<()> {
        match &self.cfg.fsvi {
            None => self.nlm.predict_delta(states, actions, mean, var),
            Some(_) => self.fsvi_part()?.predict_delta(states, actions, mean, var),
        }
    }

    /// The black-box part's noise variance.
    fn part_noise_var(&self) -> Vec<f64> {
        match (&self.cfg.fsvi, &self.fsvi) {
            (None, _) => self.nlm.noise_var(),
            (Some(_), Some((m, _))) => m.noise_var(),
            (Some(_), None) => Vec::new(),
        }
    }

    /// One draw of the black-box part.
    fn part_sample_delta(&self, rng: &mut ChaCha8Rng) -> Result<NlmSample> {
        match &self.cfg.fsvi {
            None => self.nlm.sample_delta(rng),
            Some(_) => self.fsvi_part()?.sample_delta(rng),
        }
    }

    /// The black-box part's mean function.
    fn part_mean_delta(&self) -> Result<NlmSample> {
        match &self.cfg.fsvi {
            None => self.nlm.mean_delta(),
            Some(_) => self.fsvi_part()?.mean_delta(),
        }
    }

    /// SIM2GP's mean `Δ` at the rows of `data` (`[N, d_s]`, wrapped like the targets).
    fn base_delta(&self, data: &Transitions) -> Result<Vec<f64>> {
        let (n, ds) = (data.len(), data.state_dim);
        let mut mean = vec![0.0; n * ds];
        let mut cov = vec![0.0; n * ds * ds];
        self.base
            .predict(&data.states, &data.actions, &mut mean, &mut cov)?;
        let mut delta = vec![0.0; n * ds];
        for i in 0..n {
            let s = &data.states[i * ds..(i + 1) * ds];
            self.encoding.delta(
                s,
                &mean[i * ds..(i + 1) * ds],
                &mut delta[i * ds..(i + 1) * ds],
            );
        }
        Ok(delta)
    }

    /// The validation check of [`ResidualConfig::validation_fraction`]: fit the NLM to SIM2GP's
    /// residual on a random part of `data` and compare the held-out squared residual with and
    /// without its mean.
    fn validate_nlm(&mut self, data: &Transitions, rng: &mut ChaCha8Rng) -> Result<bool> {
        let n = data.len();
        let n_val = (self.cfg.validation_fraction * n as f64).round() as usize;
        if self.cfg.validation_fraction == 0.0 {
            return Ok(true);
        }
        if n_val < 2 || n - n_val < 2 {
            return Ok(false);
        }
        let mut idx: Vec<usize> = (0..n).collect();
        idx.shuffle(rng);
        let (val_idx, train_idx) = idx.split_at(n_val);
        let train = data.select(train_idx);
        let val = data.select(val_idx);
        let base_delta = self.base_delta(&train)?;
        self.fit_part(&train, &base_delta, rng)?;
        let ds = data.state_dim;
        let target = self.encoding.deltas(&val);
        let base_val = self.base_delta(&val)?;
        let (mut mean, mut var) = (vec![0.0; n_val * ds], vec![0.0; n_val * ds]);
        self.part_predict_delta(&val.states, &val.actions, &mut mean, &mut var)?;
        let noise = self.base.noise_var();
        let (mut without, mut with) = (0.0, 0.0);
        for i in 0..n_val * ds {
            // Per output, in units of SIM2GP's noise, so that every state entry counts.
            let w = 1.0 / noise[i % ds].max(1e-300);
            let r = target[i] - base_val[i];
            without += w * r * r;
            with += w * (r - mean[i]) * (r - mean[i]);
        }
        Ok(with <= self.cfg.validation_ratio * without)
    }

    /// `data` with the NLM's mean `Δ` taken off every next state (what SIM2GP should explain).
    fn without_nlm_mean(&self, data: &Transitions) -> Result<Transitions> {
        let (n, ds) = (data.len(), data.state_dim);
        let mut mean = vec![0.0; n * ds];
        let mut var = vec![0.0; n * ds];
        self.part_predict_delta(&data.states, &data.actions, &mut mean, &mut var)?;
        let mut out = data.clone();
        for (x, m) in out.next.iter_mut().zip(&mean) {
            *x -= m;
        }
        Ok(out)
    }
}

impl DynamicsModel for Residual {
    /// `sim2gp-nlm`, or `sim2gp-fsvi` with [`ResidualConfig::fsvi`].
    fn name(&self) -> &'static str {
        if self.cfg.fsvi.is_some() {
            "sim2gp-fsvi"
        } else {
            "sim2gp-nlm"
        }
    }
    fn state_dim(&self) -> usize {
        self.sim.state_dim()
    }
    fn action_dim(&self) -> usize {
        self.sim.action_dim()
    }

    fn fit(&mut self, data: &Transitions, rng: &mut ChaCha8Rng) -> Result<FitSummary> {
        data.validate()?;
        check_len("data state_dim", self.state_dim(), data.state_dim)?;
        check_len("data action_dim", self.action_dim(), data.action_dim)?;
        let t0 = Instant::now();
        let mut iterations = self.base.fit(data, rng)?.iterations;
        let mut objective = f64::NAN;
        self.active = self.validate_nlm(data, rng)?;
        if self.active {
            for round in 0..self.cfg.backfit_rounds {
                if round > 0 {
                    let physics_data = self.without_nlm_mean(data)?;
                    iterations += self.base.fit(&physics_data, rng)?.iterations;
                }
                let base_delta = self.base_delta(data)?;
                let f = self.fit_part(data, &base_delta, rng)?;
                iterations += f.iterations;
                objective = f.objective;
            }
        }
        self.fitted = true;
        Ok(FitSummary {
            objective,
            iterations,
            seconds: t0.elapsed().as_secs_f64(),
        })
    }

    /// Mean `f_SIM2GP + f_NLM`; covariance `J Σ_θ Jᵀ` (SIM2GP's epistemic part, its own noise
    /// removed) `+ diag(φᵀ Σ_w φ)` (the NLM's) `+ diag(σ²)` (the NLM's noise).
    fn predict(
        &self,
        states: &[f64],
        actions: &[f64],
        mean: &mut [f64],
        cov: &mut [f64],
    ) -> Result<()> {
        self.check_fitted()?;
        let ds = self.state_dim();
        let k = states.len() / ds.max(1);
        check_len("mean [K, d_s]", k * ds, mean.len())?;
        check_len("cov [K, d_s, d_s]", k * ds * ds, cov.len())?;
        self.base.predict(states, actions, mean, cov)?;
        if !self.active {
            return Ok(());
        }
        let base_noise = self.base.noise_var();
        let noise = self.part_noise_var();
        let mut dm = vec![0.0; k * ds];
        let mut dv = vec![0.0; k * ds];
        self.part_predict_delta(states, actions, &mut dm, &mut dv)?;
        for i in 0..k {
            for j in 0..ds {
                mean[i * ds + j] += dm[i * ds + j];
                let c = &mut cov[i * ds * ds + j * ds + j];
                *c += dv[i * ds + j] + noise[j] - base_noise[j];
            }
        }
        Ok(())
    }

    fn sample(&self, rng: &mut ChaCha8Rng) -> Result<BoxedStateModel> {
        self.check_fitted()?;
        if !self.active {
            return self.base.sample(rng);
        }
        let base = self.base.sample(rng)?;
        let delta = self.part_sample_delta(rng)?;
        Ok(Box::new(ResidualFunction::new(
            base,
            delta,
            self.state_dim(),
        )))
    }

    fn mean_model(&self) -> Result<BoxedStateModel> {
        self.check_fitted()?;
        if !self.active {
            return self.base.mean_model();
        }
        Ok(Box::new(ResidualFunction::new(
            self.base.mean_model()?,
            self.part_mean_delta()?,
            self.state_dim(),
        )))
    }

    /// `d̃` of the summed prior GP on the inputs of `data`, in weight space: the whitened
    /// design `G = Λ^{1/2} [J_φ | blockdiag_j(s_j φ)]` (SIM2GP's Jacobian in its
    /// parameterisation, the NLM's features in original units; `Λ` the NLM's noise precision)
    /// with the factorised prior precision `diag(P₀, α_1 I, …, α_{d_s} I)`:
    /// `d̃ = Tr{(GᵀG + P)⁻¹ GᵀG} ≤ d_θ + d_s · P`.
    fn effective_dim(&self, data: &Transitions) -> Result<f64> {
        self.check_fitted()?;
        if !self.active {
            return self.base.effective_dim(data);
        }
        data.validate()?;
        check_len("data state_dim", self.state_dim(), data.state_dim)?;
        check_len("data action_dim", self.action_dim(), data.action_dim)?;
        if self.cfg.fsvi.is_some() {
            // FSVI has no weight prior: the sum of the parts' d̃ (SIM2GP's prior, the FSVI
            // posterior's), an upper bound on the summed GP's (d̃ is subadditive: Rotfel'd).
            return Ok(self.base.effective_dim(data)? + self.fsvi_part()?.effective_dim(data)?);
        }
        let (n, ds) = (data.len(), self.state_dim());
        let prior = self.base.prior();
        let dt = prior.dim();
        let theta = self.base.theta_map()?.to_vec();
        let chain = prior.chain(&theta);
        let phi = self.nlm.features(&data.states, &data.actions)?;
        let p = phi.len().checked_div(n).unwrap_or(0);
        let (log_alpha, _) = self.nlm.log_alpha_beta()?;
        if log_alpha.is_empty() {
            return Err(ModelError::InvalidConfig {
                field: "nlm",
                value: "no weight prior".into(),
                reason: "the residual model's d̃ needs the NLM's prior precision α",
            });
        }
        let std = self.nlm.target_std()?;
        let noise = self.nlm.noise_var();
        let width = dt + ds * p;
        let mut g = Mat::<f64>::zeros(width, width);
        let mut next = vec![0.0; ds];
        let mut jac = vec![0.0; ds * dt];
        let mut row = vec![0.0; width];
        let mut cols = Vec::with_capacity(dt + p);
        for i in 0..n {
            let (s, a, _) = data.row(i);
            self.sim
                .step_jacobians(&theta, s, a, &mut next, &mut jac, &mut [], &mut [])?;
            for j in 0..ds {
                let w = 1.0 / noise[j].sqrt();
                row.fill(0.0);
                for q in 0..dt {
                    row[q] = jac[j * dt + q] * chain[q] * w;
                }
                let off = dt + j * p;
                for q in 0..p {
                    row[off + q] = std[j] * phi[i * p + q] * w;
                }
                // Rank-one update of GᵀG on the non-zero columns (physics block and block j).
                cols.clear();
                cols.extend((0..dt).chain(off..off + p));
                for &u in &cols {
                    for &v in &cols {
                        g[(u, v)] += row[u] * row[v];
                    }
                }
            }
        }
        let mut precision = prior.precision.clone();
        for j in 0..ds {
            let la = if log_alpha.len() == 1 {
                log_alpha[0]
            } else {
                log_alpha[j]
            };
            precision.extend(std::iter::repeat_n(la.exp(), p));
        }
        effective_dim_weight_space(&g, &precision)
    }

    fn state_json(&self) -> Result<serde_json::Value> {
        Residual::state_json(self)
    }
    fn noise_var(&self) -> Vec<f64> {
        if self.active {
            self.part_noise_var()
        } else {
            self.base.noise_var()
        }
    }
}
