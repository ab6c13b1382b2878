//! Hyperparameter fitting by maximising the log marginal likelihood.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};

use super::ExactGp;
use crate::error::{GpError, Result};
use crate::model::{FitReport, GpModel, ObjectiveKind};
use crate::optim::{
    lbfgs_with, minimize_adam_with, AdamConfig, LbfgsConfig, OptimResult, OptimizerKind,
};

/// Settings of [`ExactGp::fit`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ExactGpConfig {
    /// Optimiser (default `lbfgs`).
    pub optimizer: OptimizerKind,
    /// Maximum L-BFGS iterations, or the number of Adam steps (default 200).
    pub iters: usize,
    /// Adam learning rate (default 0.05; ignored by L-BFGS).
    pub lr: f64,
    /// Seed of the restart perturbations (default 0).
    pub seed: u64,
    /// Extra runs from the starting point perturbed by `N(0, restart_scale²)` in unconstrained
    /// space, like scikit-learn's `n_restarts_optimizer`; the best run wins (default 0).
    pub restarts: usize,
    /// Standard deviation of the restart perturbation (default 1.0).
    pub restart_scale: f64,
    /// L-BFGS stopping tolerance on `max |∂NLL/∂θ|` (default 1e-5).
    pub grad_tol: f64,
    /// Keep the noise variance fixed at its current value (default false).
    pub fix_noise: bool,
}

impl Default for ExactGpConfig {
    fn default() -> Self {
        Self {
            optimizer: OptimizerKind::Lbfgs,
            iters: 200,
            lr: 0.05,
            seed: 0,
            restarts: 0,
            restart_scale: 1.0,
            grad_tol: 1e-5,
            fix_noise: false,
        }
    }
}

impl ExactGpConfig {
    /// Checks `iters >= 1`, `lr > 0`, `restart_scale >= 0`, `grad_tol >= 0`.
    pub fn validate(&self) -> Result<()> {
        if self.iters == 0 {
            return Err(GpError::InvalidConfig {
                what: "iters must be at least 1".into(),
            });
        }
        if !(self.lr.is_finite() && self.lr > 0.0) {
            return Err(GpError::InvalidConfig {
                what: format!("lr must be positive, got {}", self.lr),
            });
        }
        let ok =
            self.restart_scale.is_finite() && self.restart_scale >= 0.0 && self.grad_tol >= 0.0;
        if !ok {
            return Err(GpError::InvalidConfig {
                what: "restart_scale and grad_tol must be non-negative".into(),
            });
        }
        Ok(())
    }
}

impl ExactGp {
    /// Fits the hyperparameters by minimising [`ExactGp::objective`] from the current values,
    /// leaving the model at the best parameters found; `cfg` is checked first
    /// ([`ExactGpConfig::validate`]). Deterministic for a given `cfg.seed`.
    pub fn fit(&mut self, cfg: &ExactGpConfig) -> Result<FitReport> {
        self.fit_with_progress(cfg, &mut |_, _, _| {})
    }

    /// [`ExactGp::fit`] calling `progress(run, iteration, objective)` after every optimiser
    /// iteration (`run` 0 is the given start, then the restarts), e.g. for a progress bar.
    pub fn fit_with_progress(
        &mut self,
        cfg: &ExactGpConfig,
        progress: &mut dyn FnMut(usize, usize, f64),
    ) -> Result<FitReport> {
        cfg.validate()?;
        let was_trainable = self.likelihood.trainable();
        if cfg.fix_noise {
            self.likelihood.set_trainable(false);
        }
        let result = self.fit_inner(cfg, progress);
        self.likelihood.set_trainable(was_trainable);
        // re-establish the cache for the (possibly changed) parameter layout
        self.cache = std::sync::OnceLock::new();
        result
    }

    fn fit_inner(
        &mut self,
        cfg: &ExactGpConfig,
        progress: &mut dyn FnMut(usize, usize, f64),
    ) -> Result<FitReport> {
        let p0 = self.params();
        let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
        let normal = Normal::new(0.0, cfg.restart_scale.max(1e-300)).map_err(|e| {
            GpError::InvalidConfig {
                what: e.to_string(),
            }
        })?;
        let mut best: Option<OptimResult> = None;
        let mut initial_objective = f64::NAN;
        let mut run_objectives = Vec::new();
        let mut n_evals = 0;
        let mut first_err = None;
        for run in 0..=cfg.restarts {
            let start: Vec<f64> = if run == 0 {
                p0.clone()
            } else {
                p0.iter().map(|v| v + normal.sample(&mut rng)).collect()
            };
            let mut work = self.clone();
            let f = |p: &[f64]| work.objective_at(p);
            let res = match cfg.optimizer {
                OptimizerKind::Lbfgs => {
                    let lc = LbfgsConfig {
                        max_iters: cfg.iters,
                        grad_tol: cfg.grad_tol,
                        ..Default::default()
                    };
                    lbfgs_with(f, &start, &lc, &mut |it, v| progress(run, it, v))
                }
                OptimizerKind::Adam => minimize_adam_with(
                    f,
                    &start,
                    AdamConfig {
                        lr: cfg.lr,
                        ..Default::default()
                    },
                    cfg.iters,
                    &mut |it, v| progress(run, it, v),
                ),
            };
            match res {
                Ok(r) => {
                    if run == 0 {
                        initial_objective = r.trace.first().copied().unwrap_or(f64::NAN);
                    }
                    n_evals += r.n_evals;
                    run_objectives.push(r.f);
                    if best.as_ref().is_none_or(|b| r.f < b.f) {
                        best = Some(r);
                    }
                }
                // a restart from a bad random start may fail; the first run's error is reported
                // only if no run succeeds
                Err(e) => {
                    run_objectives.push(f64::NAN);
                    first_err.get_or_insert(e);
                }
            }
        }
        let Some(best) = best else {
            return Err(first_err.unwrap_or(GpError::InvalidConfig {
                what: "no optimisation run".into(),
            }));
        };
        self.set_params(&best.x)?;
        let objective = self.neg_log_marginal_likelihood()?;
        if initial_objective.is_nan() {
            // the run from the given start failed: its objective, if it can be evaluated
            let mut start = self.clone();
            initial_objective = start.objective_at(&p0).map_or(f64::NAN, |(v, _)| v);
        }
        Ok(FitReport {
            objective_kind: ObjectiveKind::NegLogMarginalLikelihood,
            optimizer: cfg.optimizer,
            initial_objective,
            objective,
            trace: best.trace,
            run_objectives,
            iters: best.iters,
            n_evals,
            converged: best.converged,
            message: best.message,
            hyperparameters: self.hyperparameters(),
            n_data: self.n_data(),
        })
    }
}
