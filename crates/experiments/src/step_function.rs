//! Built-in experiments on synthetic data.
//!
//! [`step_function`]: appendix B.5 of the GP value-RL thesis ("Comparing GP Regression for a Step
//! Function"). A step `s(x) = 1 + ε` for `x < 0.5`, `−1 + ε` otherwise, `ε ~ N(0, 0.05)` (read as
//! the variance; [`StepFunctionConfig::noise_std`] = √0.05), 150 training inputs uniform on
//! `[0, 1]`, 50 test inputs uniform on `[−0.2, 0) ∪ (1, 1.2]`; an exact GP, an SVGP and a 4-layer
//! deep GP with one unit per layer, all with squared-exponential kernels (zero mean for the GP and
//! the SVGP, identity means on the deep GP's hidden layers), each fitted by Adam (lr 0.01, 500
//! full-batch steps). Returns the data, every model's predictive mean / variance on a grid over
//! `[−0.2, 1.2]` (plus the deep GP's per-layer predictions, the thesis' figure B.7), and the
//! test RMSEs, for the CLI to tabulate and plot.

use faer::Mat;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};

use crate::error::Result;
use gprl_gp::dgp::{DeepGp, DeepGpConfig};
use gprl_gp::exact::{ExactGp, ExactGpConfig, ExactGpSpec, OptimizerKind};
use gprl_gp::model::GpModel;
use gprl_gp::svgp::{InducingInit, MeanKind, Svgp, SvgpConfig};
use gprl_gp::{GpError, Prediction};

/// Settings of the step-function experiment (defaults: the thesis').
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct StepFunctionConfig {
    /// Training points, uniform on [0, 1] (150).
    pub n_train: usize,
    /// Test points, uniform on [−0.2, 0) ∪ (1, 1.2] (50, half on each side).
    pub n_test: usize,
    /// Noise standard deviation (√0.05).
    pub noise_std: f64,
    /// Seed of the data and of the models (0).
    pub seed: u64,
    /// Adam steps for every model (500).
    pub iters: usize,
    /// Adam learning rate (0.01).
    pub lr: f64,
    /// Inducing points of the SVGP and of every deep-GP unit (50).
    pub num_inducing: usize,
    /// Deep-GP layers (4, one unit each).
    pub dgp_layers: usize,
    /// Monte Carlo samples of the deep GP (10).
    pub dgp_samples: usize,
    /// Points of the prediction grid on [−0.2, 1.2] (281).
    pub grid_points: usize,
    /// Also fit the exact GP (true).
    pub exact_gp: bool,
}

impl Default for StepFunctionConfig {
    fn default() -> Self {
        StepFunctionConfig {
            n_train: 150,
            n_test: 50,
            noise_std: 0.05f64.sqrt(),
            seed: 0,
            iters: 500,
            lr: 0.01,
            num_inducing: 50,
            dgp_layers: 4,
            dgp_samples: 10,
            grid_points: 281,
            exact_gp: true,
        }
    }
}

impl StepFunctionConfig {
    /// Checks the values.
    pub fn validate(&self) -> Result<()> {
        let bad = |w: &str| Err(GpError::InvalidConfig { what: w.into() }.into());
        if self.n_train < 2 || self.n_test < 2 || self.grid_points < 2 {
            return bad("n_train, n_test and grid_points must be at least 2");
        }
        if !(self.noise_std.is_finite() && self.noise_std >= 0.0) {
            return bad("noise_std must be finite and >= 0");
        }
        if !(self.lr.is_finite() && self.lr > 0.0) {
            return bad("lr must be positive");
        }
        if self.num_inducing == 0 || self.dgp_layers == 0 || self.dgp_samples == 0 {
            return bad("num_inducing, dgp_layers and dgp_samples must be at least 1");
        }
        Ok(())
    }
}

/// A data set of the experiment (inputs one-dimensional).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Series {
    /// Inputs.
    pub x: Vec<f64>,
    /// Targets.
    pub y: Vec<f64>,
}

/// One model's predictions.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelCurve {
    /// Model name: `"gp"`, `"svgp"` or `"dgp"`.
    pub name: String,
    /// Predictive mean of f on the grid.
    pub mean: Vec<f64>,
    /// Predictive variance of f on the grid.
    pub var: Vec<f64>,
    /// RMSE of the predictive mean on the test set.
    pub test_rmse: f64,
    /// RMSE of the predictive mean on the training set.
    pub train_rmse: f64,
    /// Final training objective: negative log marginal likelihood (GP) or negative ELBO (nats).
    pub objective: f64,
    /// Wall-clock seconds of the fit.
    pub fit_seconds: f64,
}

/// Everything the experiment produced.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StepFunctionResult {
    /// The settings used.
    pub config: StepFunctionConfig,
    /// Training data.
    pub train: Series,
    /// Test data.
    pub test: Series,
    /// Prediction grid on [−0.2, 1.2].
    pub grid: Vec<f64>,
    /// The noiseless step on the grid.
    pub truth: Vec<f64>,
    /// Exact GP (if fitted), SVGP, deep GP, in that order.
    pub models: Vec<ModelCurve>,
    /// Deep GP per layer on the grid (each layer fed with the previous layer's mean): the
    /// predictive of its unit (figure B.7).
    pub dgp_layers: Vec<Prediction>,
}

impl StepFunctionResult {
    /// The curve of a model by name.
    pub fn model(&self, name: &str) -> Option<&ModelCurve> {
        self.models.iter().find(|m| m.name == name)
    }
}

/// The step `s(x)` without noise.
pub fn step(x: f64) -> f64 {
    if x < 0.5 {
        1.0
    } else {
        -1.0
    }
}

/// Training and test data of the experiment (deterministic given `cfg.seed`).
pub fn step_function_data(cfg: &StepFunctionConfig) -> Result<(Series, Series)> {
    cfg.validate()?;
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
    let noise = Normal::new(0.0, cfg.noise_std).map_err(|e| GpError::InvalidConfig {
        what: e.to_string(),
    })?;
    let mut xs: Vec<f64> = (0..cfg.n_train)
        .map(|_| rng.random_range(0.0..=1.0))
        .collect();
    xs.sort_by(|a, b| a.total_cmp(b));
    let ys = xs
        .iter()
        .map(|&x| step(x) + noise.sample(&mut rng))
        .collect();
    let mut xt: Vec<f64> = (0..cfg.n_test)
        .map(|i| {
            if i % 2 == 0 {
                -rng.random_range(f64::MIN_POSITIVE..=0.2)
            } else {
                1.0 + rng.random_range(f64::MIN_POSITIVE..=0.2)
            }
        })
        .collect();
    xt.sort_by(|a, b| a.total_cmp(b));
    let yt = xt
        .iter()
        .map(|&x| step(x) + noise.sample(&mut rng))
        .collect();
    Ok((Series { x: xs, y: ys }, Series { x: xt, y: yt }))
}

fn col(v: &[f64]) -> Mat<f64> {
    Mat::from_fn(v.len(), 1, |i, _| v[i])
}

fn rmse(pred: &[f64], y: &[f64]) -> f64 {
    (pred
        .iter()
        .zip(y)
        .map(|(p, t)| (p - t) * (p - t))
        .sum::<f64>()
        / y.len() as f64)
        .sqrt()
}

fn curve(
    name: &str,
    model: &dyn GpModel,
    grid: &Mat<f64>,
    train: &Series,
    test: &Series,
    objective: f64,
    secs: f64,
) -> Result<ModelCurve> {
    let Prediction { mean, var } = model.predict_f(grid.as_ref())?;
    let mt = model.predict_f(col(&test.x).as_ref())?.mean;
    let mtr = model.predict_f(col(&train.x).as_ref())?.mean;
    Ok(ModelCurve {
        name: name.into(),
        mean,
        var,
        test_rmse: rmse(&mt, &test.y),
        train_rmse: rmse(&mtr, &train.y),
        objective,
        fit_seconds: secs,
    })
}

/// Runs the experiment; see the module docs.
pub fn step_function(cfg: &StepFunctionConfig) -> Result<StepFunctionResult> {
    let (train, test) = step_function_data(cfg)?;
    let n = train.x.len();
    let x = col(&train.x);
    let grid_v: Vec<f64> = (0..cfg.grid_points)
        .map(|i| -0.2 + 1.4 * i as f64 / (cfg.grid_points - 1) as f64)
        .collect();
    let grid = col(&grid_v);
    let mut models = Vec::new();

    if cfg.exact_gp {
        let t = std::time::Instant::now();
        let mut spec = ExactGpSpec::scaled_se(1, 0.1);
        spec.mean = gprl_gp::mean::MeanSpec::Zero;
        let mut gp = ExactGp::from_spec(x.as_ref(), &train.y, &spec)?;
        let rep = gp.fit(&ExactGpConfig {
            optimizer: OptimizerKind::Adam,
            iters: cfg.iters,
            lr: cfg.lr,
            seed: cfg.seed,
            ..ExactGpConfig::default()
        })?;
        models.push(curve(
            "gp",
            &gp,
            &grid,
            &train,
            &test,
            rep.objective,
            t.elapsed().as_secs_f64(),
        )?);
    }

    let t = std::time::Instant::now();
    let scfg = SvgpConfig {
        num_inducing: cfg.num_inducing,
        iters: cfg.iters,
        lr: cfg.lr,
        seed: cfg.seed,
        mean: MeanKind::Zero,
        inducing_init: InducingInit::Kmeans,
        ..SvgpConfig::default()
    };
    let mut svgp = Svgp::new(&scfg, x.as_ref(), &train.y)?;
    let rep = svgp.fit(x.as_ref(), &train.y)?;
    models.push(curve(
        "svgp",
        &svgp,
        &grid,
        &train,
        &test,
        rep.objective,
        t.elapsed().as_secs_f64(),
    )?);

    let t = std::time::Instant::now();
    let dcfg = DeepGpConfig {
        num_layers: cfg.dgp_layers,
        hidden_units: 1,
        num_inducing: cfg.num_inducing,
        num_samples: cfg.dgp_samples,
        iters: cfg.iters,
        lr: cfg.lr,
        seed: cfg.seed,
        ..DeepGpConfig::default()
    };
    let mut dgp = DeepGp::new(&dcfg, x.as_ref(), &train.y)?;
    let rep = dgp.fit(x.as_ref(), &train.y)?;
    models.push(curve(
        "dgp",
        &dgp,
        &grid,
        &train,
        &test,
        rep.objective,
        t.elapsed().as_secs_f64(),
    )?);
    let dgp_layers = dgp
        .predict_layers(grid.as_ref())?
        .into_iter()
        .map(|mut l| l.swap_remove(0))
        .collect();
    let _ = n;
    Ok(StepFunctionResult {
        config: cfg.clone(),
        truth: grid_v.iter().map(|&g| step(g)).collect(),
        grid: grid_v,
        train,
        test,
        models,
        dgp_layers,
    })
}
