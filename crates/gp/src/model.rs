//! The interface shared by every GP model ([`crate::exact::ExactGp`], [`crate::svgp::Svgp`],
//! [`crate::dgp::DeepGp`]): prediction ([`Prediction`], [`FullCovPrediction`]), joint samples,
//! hyperparameters, a flat vector of unconstrained parameters, JSON save / load, and the one
//! report every `fit` returns ([`FitReport`]).
//!
//! The training objective (negative log marginal likelihood for the exact GP, negative ELBO for
//! the variational models) and its inputs (full data or minibatches, Monte Carlo samples) differ
//! per model, so `fit` is *not* part of this trait: each model has its own `objective` / `fit`,
//! and all of them report through [`FitReport`].
//!
//! This module sits below the models: it knows none of them. Loading a saved model of any kind
//! ([`crate::io::load_model`]) lives above them, in [`crate::io`].

use std::collections::BTreeMap;
use std::path::Path;

use faer::{Mat, MatRef};
use rand::RngCore;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use crate::error::{GpError, Result};
pub use crate::likelihood::gaussian_log_density;
use crate::linalg::Cholesky;
use crate::optim::OptimizerKind;
pub use crate::prediction::{FullCovPrediction, Prediction};

/// A fitted (or fittable) GP regression model. Inputs `x: [N, D]`, one point per row.
///
/// Every method that takes inputs checks their width against [`GpModel::input_dim`] (and the
/// lengths of targets against the rows) and returns [`GpError::ShapeMismatch`]; none panics on
/// user input.
pub trait GpModel {
    /// The model's kind, the `"model"` tag of its JSON: `"exact"`, `"svgp"` or `"dgp"`.
    fn kind(&self) -> &'static str;

    /// Input dimension D.
    fn input_dim(&self) -> usize;

    /// Predictive mean and marginal variance of the latent function `f` at `x` (length N each).
    fn predict_f(&self, x: MatRef<'_, f64>) -> Result<Prediction>;

    /// Predictive mean and variance of observations `y = f + noise` (the likelihood's
    /// `predict_mean_var` applied to [`GpModel::predict_f`]).
    fn predict_y(&self, x: MatRef<'_, f64>) -> Result<Prediction>;

    /// Predictive mean `[N]` and full covariance `[N, N]` of `f` at `x`.
    fn predict_f_full_cov(&self, x: MatRef<'_, f64>) -> Result<FullCovPrediction>;

    /// `n` joint draws of `f` at the rows of `x`, returned as `[n, N]` (one draw per row).
    /// The default draws from the Gaussian of [`GpModel::predict_f_full_cov`] via
    /// [`sample_mvn`]; models whose predictive is not Gaussian (deep GP) override it.
    fn sample_f(&self, x: MatRef<'_, f64>, n: usize, rng: &mut dyn RngCore) -> Result<Mat<f64>> {
        let p = self.predict_f_full_cov(x)?;
        sample_mvn(&p.mean, p.cov.as_ref(), n, rng)
    }

    /// Sum over points of `log p(y_i | x_i)` under the marginal Gaussian predictive
    /// `N(y; μ_y, σ²_y)` from [`GpModel::predict_y`] (nats). Models with a non-Gaussian
    /// predictive (deep GP mixture) override it.
    fn log_predictive_density(&self, x: MatRef<'_, f64>, y: &[f64]) -> Result<f64> {
        crate::error::check_dim(
            "log_predictive_density",
            "len(y) vs rows of x",
            x.nrows(),
            y.len(),
        )?;
        let p = self.predict_y(x)?;
        Ok(y.iter()
            .zip(p.mean.iter().zip(&p.var))
            .map(|(&yi, (&mi, &vi))| gaussian_log_density(yi, mi, vi))
            .sum())
    }

    /// Hyperparameters in natural (constrained) units by name: `kernel.*`, `mean.*` and
    /// `likelihood.variance` (the deep GP prefixes each unit's with `layer{l}.unit{j}.`).
    /// Inducing inputs and variational parameters are not included.
    fn hyperparameters(&self) -> BTreeMap<String, f64>;

    /// Number of unconstrained parameters.
    fn n_params(&self) -> usize;
    /// Unconstrained parameters, flat, in the order of [`GpModel::param_names`].
    fn params(&self) -> Vec<f64>;
    /// Sets all unconstrained parameters: `ShapeMismatch` if the length is wrong, `NonFinite`
    /// if one is NaN or infinite (the model is then unchanged).
    fn set_params(&mut self, p: &[f64]) -> Result<()>;
    /// Names of the parameters, e.g. `"kernel.variance"`, `"likelihood.variance"`.
    fn param_names(&self) -> Vec<String>;

    /// The model as JSON text (tagged by `"model"`, see [`GpModel::kind`]). Reloading it with
    /// [`GpModel::from_json`] (or [`crate::io::model_from_json`]) gives the same parameters bit
    /// for bit, hence the same predictions.
    fn to_json(&self) -> Result<String>;

    /// Rebuilds a model from [`GpModel::to_json`] text (validating it as the constructors do).
    fn from_json(json: &str) -> Result<Self>
    where
        Self: Sized;

    /// Writes [`GpModel::to_json`] to `path` (`Io` error naming the path on failure).
    fn save(&self, path: &Path) -> Result<()> {
        let json = self.to_json()?;
        std::fs::write(path, json).map_err(|e| io_error(path, e))
    }

    /// Reads a model written by [`GpModel::save`] (errors name the path).
    fn load(path: &Path) -> Result<Self>
    where
        Self: Sized,
    {
        let json = read_model_file(path)?;
        Self::from_json(&json).map_err(|e| in_file(path, e))
    }
}

/// The most bytes a model file may have (1 GiB): [`GpModel::load`] and
/// [`crate::io::load_model`] refuse a larger file before reading it.
pub const MAX_MODEL_FILE_BYTES: u64 = 1 << 30;

/// Reads a model file of at most [`MAX_MODEL_FILE_BYTES`] (errors name the path).
pub(crate) fn read_model_file(path: &Path) -> Result<String> {
    let meta = std::fs::metadata(path).map_err(|e| io_error(path, e))?;
    if !meta.is_file() {
        return Err(GpError::Io(format!("{}: not a file", path.display())));
    }
    if meta.len() > MAX_MODEL_FILE_BYTES {
        return Err(GpError::Io(format!(
            "{}: {} is larger than a model file may be ({})",
            path.display(),
            crate::error::human_bytes(meta.len() as f64),
            crate::error::human_bytes(MAX_MODEL_FILE_BYTES as f64)
        )));
    }
    std::fs::read_to_string(path).map_err(|e| io_error(path, e))
}

/// An `Io` error naming `path`.
pub(crate) fn io_error(path: &Path, e: std::io::Error) -> GpError {
    GpError::Io(format!("{}: {e}", path.display()))
}

/// `e` with the file it came from in its message (for `Serde` and the others that carry text).
pub(crate) fn in_file(path: &Path, e: GpError) -> GpError {
    match e {
        GpError::Serde(m) => GpError::Serde(format!("{}: {m}", path.display())),
        GpError::InvalidConfig { what } => GpError::InvalidConfig {
            what: format!("{}: {what}", path.display()),
        },
        other => other,
    }
}

/// What a model's `fit` minimised.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ObjectiveKind {
    /// The exact GP's negative log marginal likelihood (nats, summed over the data).
    NegLogMarginalLikelihood,
    /// The variational models' negative ELBO (nats, summed over the data; a Monte Carlo
    /// estimate for the deep GP).
    NegElbo,
}

impl ObjectiveKind {
    /// `"negative log marginal likelihood"` or `"negative ELBO"`.
    pub fn describe(self) -> &'static str {
        match self {
            ObjectiveKind::NegLogMarginalLikelihood => "negative log marginal likelihood",
            ObjectiveKind::NegElbo => "negative ELBO",
        }
    }
}

/// What a `fit` did: the one report of [`crate::exact::ExactGp::fit`], [`crate::svgp::Svgp::fit`]
/// and [`crate::dgp::DeepGp::fit`] (serialisable, for the CLI's `--json` line). Every objective
/// is the *minimised* one ([`ObjectiveKind`]): the variational models report the negative ELBO.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FitReport {
    /// What was minimised.
    pub objective_kind: ObjectiveKind,
    /// The optimiser (the variational models always use Adam).
    pub optimizer: OptimizerKind,
    /// The objective at the starting parameters (on the full data).
    pub initial_objective: f64,
    /// The objective at the final parameters (on the full data).
    pub objective: f64,
    /// The objective along the run. Exact GP: after every iteration of the winning run, its
    /// start first (`iters + 1` values). SVGP / deep GP: the minibatch estimate (scaled to N)
    /// at the parameters before each Adam step (`iters` values).
    pub trace: Vec<f64>,
    /// Final objective of every run: the exact GP's start, then its restarts (NaN for a run
    /// that failed); the variational models' one run.
    pub run_objectives: Vec<f64>,
    /// Iterations (L-BFGS iterations or Adam steps) of the winning run.
    pub iters: usize,
    /// Objective (and gradient) evaluations over all runs.
    pub n_evals: usize,
    /// Whether the winning run met a convergence test (always false for Adam).
    pub converged: bool,
    /// Why the winning run stopped.
    pub message: String,
    /// Fitted hyperparameters by name ([`GpModel::hyperparameters`]).
    pub hyperparameters: BTreeMap<String, f64>,
    /// Number of training points.
    pub n_data: usize,
}

/// `n` draws from `N(mean, cov)` as rows of an `[n, N]` matrix: `mean + L z`, `L` the Cholesky
/// factor of `cov` with the jitter ladder of [`crate::linalg::JITTER_LADDER`].
pub fn sample_mvn(
    mean: &[f64],
    cov: MatRef<'_, f64>,
    n: usize,
    rng: &mut dyn RngCore,
) -> Result<Mat<f64>> {
    let dim = mean.len();
    if cov.nrows() != dim || cov.ncols() != dim {
        return Err(GpError::ShapeMismatch {
            op: "sample_mvn",
            expected: format!("covariance [{dim}, {dim}]"),
            got: format!("[{}, {}]", cov.nrows(), cov.ncols()),
        });
    }
    let chol = Cholesky::factor(cov)?;
    // Z: [N, n] standard normals, drawn draw-by-draw so a draw does not depend on N's layout
    let mut z = Mat::<f64>::zeros(dim, n);
    for s in 0..n {
        for v in z.col_as_slice_mut(s) {
            *v = StandardNormal.sample(rng);
        }
    }
    let lz = crate::linalg::mm(chol.l(), z.as_ref());
    Ok(Mat::from_fn(n, dim, |s, i| mean[i] + lz[(i, s)]))
}
