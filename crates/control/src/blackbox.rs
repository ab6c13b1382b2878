//! Black-box optimisation with Monte Carlo posterior policy iteration: the test functions of the
//! CoRL 2022 code (`optimization/functions.py`, after hanyas/reps) with their errors fixed, and
//! [`optimize`], the entry point behind `gprl optimize`.
//!
//! Fixes relative to the reference code: Himmelblau is minimised (the original returned its
//! negation, so "minimising" it diverged), Rosenbrock's optimum is `x* = 1` (the original claimed
//! 0), and Styblinski–Tang's optimum is `−39.16616570377142 d` (the original used −39.16599).
//! Every function is shifted so its global minimum is 0.

use std::str::FromStr;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

use crate::error::{ControlError, Result};
use crate::numpy_normals::NUMPY_SEED0_NORMALS;
use crate::priors::{Gaussian, Policy};
use crate::solver::{iterate, IterStats, Method, MethodConfig, Workspace};

/// Styblinski–Tang: per-dimension minimum value at `x = −2.903534…`.
pub const STYBLINSKI_MIN_PER_DIM: f64 = -39.16616570377142;
/// Styblinski–Tang minimiser (each coordinate).
pub const STYBLINSKI_ARGMIN: f64 = -2.903534027771177;

/// A test function (all shifted to a global minimum of 0).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum TestFunction {
    /// `(x₀² + x₁ − 11)² + (x₀ + x₁² − 7)²` on the first two coordinates (min 0 at (3, 2) and
    /// three other points); needs d ≥ 2.
    Himmelblau,
    /// `Σ 100 (x_{i+1} − x_i²)² + (1 − x_i)²`, min 0 at `x = 1`; needs d ≥ 2.
    Rosenbrock,
    /// `10 d + Σ x_i² − 10 cos(2π x_i)`, min 0 at `x = 0`.
    Rastrigin,
    /// `½ Σ x_i⁴ − 16 x_i² + 5 x_i − d · (−39.166…)`, min 0 at `x = −2.9035…`.
    StyblinskiTang,
    /// `xᵀ A x + σ ε`, `A = C Cᵀ` with `C` the reference's `default_rng(0).standard_normal((d, d))`
    /// (d ≤ 20; a ChaCha8 seed-0 draw beyond), `σ = 0.01`; min 0 at 0.
    NoisySphere,
}

/// Accepted function names.
pub const FUNCTION_NAMES: &str = "himmelblau, rosenbrock, rastrigin, styblinski-tang, noisy-sphere";

impl TestFunction {
    /// All functions.
    pub const ALL: [TestFunction; 5] = [
        TestFunction::Himmelblau,
        TestFunction::Rosenbrock,
        TestFunction::Rastrigin,
        TestFunction::StyblinskiTang,
        TestFunction::NoisySphere,
    ];

    /// Canonical name.
    pub fn name(&self) -> &'static str {
        match self {
            TestFunction::Himmelblau => "himmelblau",
            TestFunction::Rosenbrock => "rosenbrock",
            TestFunction::Rastrigin => "rastrigin",
            TestFunction::StyblinskiTang => "styblinski-tang",
            TestFunction::NoisySphere => "noisy-sphere",
        }
    }

    /// A global minimiser for dimension `d`.
    pub fn argmin(&self, d: usize) -> Vec<f64> {
        match self {
            TestFunction::Himmelblau => {
                let mut x = vec![0.0; d];
                x[0] = 3.0;
                if d > 1 {
                    x[1] = 2.0;
                }
                x
            }
            TestFunction::Rosenbrock => vec![1.0; d],
            TestFunction::Rastrigin | TestFunction::NoisySphere => vec![0.0; d],
            TestFunction::StyblinskiTang => vec![STYBLINSKI_ARGMIN; d],
        }
    }

    /// Smallest supported dimension.
    pub fn min_dim(&self) -> usize {
        match self {
            TestFunction::Himmelblau | TestFunction::Rosenbrock => 2,
            _ => 1,
        }
    }
}

impl FromStr for TestFunction {
    type Err = ControlError;
    fn from_str(s: &str) -> Result<Self> {
        let k = match s.to_ascii_lowercase().replace('_', "-").as_str() {
            "himmelblau" => TestFunction::Himmelblau,
            "rosenbrock" => TestFunction::Rosenbrock,
            "rastrigin" => TestFunction::Rastrigin,
            "styblinski-tang" | "styblinski" | "styblinskitang" => TestFunction::StyblinskiTang,
            "noisy-sphere" | "sphere" | "noisysphere" => TestFunction::NoisySphere,
            _ => {
                return Err(ControlError::UnknownFunction {
                    name: s.to_string(),
                    expected: FUNCTION_NAMES,
                })
            }
        };
        Ok(k)
    }
}

/// A test function instance of dimension d (holds the noisy sphere's matrix).
#[derive(Debug, Clone)]
pub struct Objective {
    /// Which function.
    pub function: TestFunction,
    /// Dimension.
    pub dim: usize,
    /// Evaluation noise standard deviation (noisy sphere only).
    pub noise_std: f64,
    a: Vec<f64>,
}

impl Objective {
    /// Instance of `function` in dimension `dim`.
    pub fn new(function: TestFunction, dim: usize) -> Self {
        let mut a = Vec::new();
        if function == TestFunction::NoisySphere {
            // the reference's matrix: C = numpy default_rng(0).standard_normal((d, d))
            let c: Vec<f64> = if dim * dim <= NUMPY_SEED0_NORMALS.len() {
                NUMPY_SEED0_NORMALS[..dim * dim].to_vec()
            } else {
                let mut rng = ChaCha8Rng::seed_from_u64(0);
                (0..dim * dim).map(|_| rng.sample(StandardNormal)).collect()
            };
            a = vec![0.0; dim * dim];
            for i in 0..dim {
                for j in 0..dim {
                    a[i * dim + j] = (0..dim).map(|k| c[i * dim + k] * c[j * dim + k]).sum();
                }
            }
        }
        Self {
            function,
            dim,
            noise_std: 0.01,
            a,
        }
    }

    /// Noise-free value `f(x) − f*`.
    pub fn value(&self, x: &[f64]) -> f64 {
        match self.function {
            TestFunction::Himmelblau => {
                let a = x[0] * x[0] + x[1] - 11.0;
                let b = x[0] + x[1] * x[1] - 7.0;
                a * a + b * b
            }
            TestFunction::Rosenbrock => x
                .windows(2)
                .map(|w| 100.0 * (w[1] - w[0] * w[0]).powi(2) + (1.0 - w[0]).powi(2))
                .sum(),
            TestFunction::Rastrigin => {
                10.0 * x.len() as f64
                    + x.iter()
                        .map(|v| v * v - 10.0 * (2.0 * std::f64::consts::PI * v).cos())
                        .sum::<f64>()
            }
            TestFunction::StyblinskiTang => {
                0.5 * x
                    .iter()
                    .map(|v| v.powi(4) - 16.0 * v * v + 5.0 * v)
                    .sum::<f64>()
                    - STYBLINSKI_MIN_PER_DIM * x.len() as f64
            }
            TestFunction::NoisySphere => {
                let d = self.dim;
                let mut s = 0.0;
                for i in 0..d {
                    for j in 0..d {
                        s += x[i] * self.a[i * d + j] * x[j];
                    }
                }
                s
            }
        }
    }

    /// Observed value (adds evaluation noise for the noisy sphere).
    pub fn observe<R: Rng>(&self, x: &[f64], rng: &mut R) -> f64 {
        let v = self.value(x);
        if self.function == TestFunction::NoisySphere {
            let e: f64 = rng.sample(StandardNormal);
            v + self.noise_std * e
        } else {
            v
        }
    }
}

/// The inverse temperature the reference's black-box runner gives MPPI and AIS (its `--alpha`
/// default, 0.9).
pub const REFERENCE_ALPHA: f64 = 0.9;

/// Configuration of `gprl optimize`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OptimizeConfig {
    /// Test function.
    pub function: TestFunction,
    /// Dimension d (default 5).
    #[serde(default = "OptimizeConfig::d_dim")]
    pub dim: usize,
    /// Method and hyperparameters (`lbps_delta` defaults to 0.5 here, as in the reference runs).
    pub method: MethodConfig,
    /// Samples per iteration K (default 100).
    #[serde(default = "OptimizeConfig::d_samples")]
    pub samples: usize,
    /// Iterations (default 50).
    #[serde(default = "OptimizeConfig::d_iters")]
    pub iters: usize,
    /// Seed.
    #[serde(default)]
    pub seed: u64,
    /// Initial mean (each coordinate; default 1).
    #[serde(default = "OptimizeConfig::d_mean")]
    pub init_mean: f64,
    /// Initial isotropic variance (default 0.5).
    #[serde(default = "OptimizeConfig::d_var")]
    pub init_var: f64,
    /// Fit a diagonal covariance (`Some(true)`), a full one (`Some(false)`), or follow the
    /// reference code (`None`: diagonal for CEM / iCEM, full otherwise).
    #[serde(default)]
    pub diagonal: Option<bool>,
}

impl OptimizeConfig {
    fn d_dim() -> usize {
        5
    }
    fn d_samples() -> usize {
        100
    }
    fn d_iters() -> usize {
        50
    }
    fn d_mean() -> f64 {
        1.0
    }
    fn d_var() -> f64 {
        0.5
    }

    /// The reference setting (`optimization/run_opt.py` with its argparse defaults): d = 5,
    /// K = 100, 50 iterations, start `N(1, 0.5 I)` (0.5 is the covariance), 10 elites (also the
    /// ESSPS target), REPS ε = 0.1, LBPS δ = 0.5, MPPI α = 0.9 on `c − min c` (run_opt passes its
    /// `--alpha` default, documented there as "CEM smoothing" but unused by CEM, to MPPI as the
    /// inverse temperature). AIS keeps α = 10 on normalised costs: run_opt hands it the same 0.9,
    /// which leaves the weights nearly uniform (ESS ≈ 97 of 100) and AIS barely moving
    /// (reference, seeds 0–4: Rosenbrock 3.4, Rastrigin 16; set `method.ais_alpha` to
    /// [`REFERENCE_ALPHA`] to run that).
    pub fn new(function: TestFunction, method: Method, seed: u64) -> Self {
        let mut m = MethodConfig::new(method);
        m.lbps_delta = 0.5;
        m.mppi_alpha = REFERENCE_ALPHA;
        Self {
            function,
            dim: 5,
            method: m,
            samples: 100,
            iters: 50,
            seed,
            init_mean: 1.0,
            init_var: 0.5,
            diagonal: None,
        }
    }

    /// Range checks.
    pub fn validate(&self) -> Result<()> {
        if self.dim < self.function.min_dim() {
            return Err(ControlError::InvalidConfig {
                field: "dim",
                value: self.dim.to_string(),
                reason: "too small for this function (Himmelblau / Rosenbrock need d >= 2)",
            });
        }
        if self.iters == 0 {
            return Err(ControlError::InvalidConfig {
                field: "iters",
                value: "0".into(),
                reason: "must be at least 1",
            });
        }
        if !(self.init_var.is_finite() && self.init_var > 0.0) {
            return Err(ControlError::InvalidConfig {
                field: "init_var",
                value: self.init_var.to_string(),
                reason: "must be positive",
            });
        }
        if !self.init_mean.is_finite() {
            return Err(ControlError::InvalidConfig {
                field: "init_mean",
                value: self.init_mean.to_string(),
                reason: "must be finite",
            });
        }
        self.method.validate(self.samples)?;
        // Sizes before allocating: K·d samples (with scratch and clipped copies), the d × d
        // covariance with its factor and M-step scratch (full methods), the noisy sphere's
        // d × d matrix, and the per-iteration logs.
        let (d, k) = (
            self.dim as f64,
            self.method.population(self.samples, 0) as f64,
        );
        let diagonal = self
            .diagonal
            .unwrap_or(matches!(self.method.method, Method::Cem | Method::Icem));
        let cov = if diagonal { 4.0 * d } else { 4.0 * d * d };
        let sphere = if self.function == TestFunction::NoisySphere {
            2.0 * d * d
        } else {
            0.0
        };
        let logs = self.iters as f64 * (std::mem::size_of::<IterStats>() as f64 / 8.0 + 1.0);
        crate::check_bytes(
            || {
                format!(
                    "optimize with d = {}, K = {}, {} iterations",
                    self.dim, self.samples, self.iters
                )
            },
            8.0 * (4.0 * k * d + cov + sphere + logs),
        )
    }
}

/// Result of `gprl optimize`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OptimizeResult {
    /// Function name.
    pub function: String,
    /// Method name.
    pub method: String,
    /// Dimension.
    pub dim: usize,
    /// Seed.
    pub seed: u64,
    /// Noise-free `f(μ_final) − f*` at the final search mean: the figure the thresholds use.
    pub final_cost: f64,
    /// Mean observed cost of the K samples drawn in the last iteration: the figure the reference
    /// code logs and saves (`trace["mean"][-1]`, `costs.mean()` before the last update).
    pub final_mean_sample_cost: f64,
    /// Lowest noise-free cost of any sample evaluated.
    pub best_cost: f64,
    /// Final mean.
    pub final_mean: Vec<f64>,
    /// Noise-free cost of the search mean after each iteration.
    pub cost_trace: Vec<f64>,
    /// Per-iteration log: α, ESS, mean / min sampled cost.
    pub trace: Vec<IterStats>,
}

/// Run Monte Carlo posterior policy iteration on a test function (`gprl optimize`). CEM and iCEM
/// use a diagonal covariance, the other methods a full one (as the reference code does).
pub fn optimize(cfg: &OptimizeConfig) -> Result<OptimizeResult> {
    cfg.validate()?;
    let d = cfg.dim;
    let obj = Objective::new(cfg.function, d);
    let diagonal = cfg
        .diagonal
        .unwrap_or(matches!(cfg.method.method, Method::Cem | Method::Icem));
    let mut policy = Policy::Gaussian(Gaussian::isotropic(
        vec![cfg.init_mean; d],
        cfg.init_var,
        diagonal,
    )?);
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
    let mut noise_rng = ChaCha8Rng::seed_from_u64(cfg.seed ^ 0x9e37_79b9_7f4a_7c15);
    let mut ws = Workspace::default();
    let mut trace = Vec::with_capacity(cfg.iters);
    let mut cost_trace = Vec::with_capacity(cfg.iters);
    let mut best = f64::INFINITY;
    for it in 0..cfg.iters {
        let k = cfg.method.population(cfg.samples, it);
        let mut eval = |xs: &[f64], cs: &mut [f64]| {
            for (x, c) in xs.chunks(d).zip(cs.iter_mut()) {
                *c = obj.observe(x, &mut noise_rng);
                best = best.min(obj.value(x));
            }
        };
        let st = iterate(
            &mut policy,
            &cfg.method,
            k,
            it,
            &mut rng,
            None,
            &mut ws,
            &mut eval,
        )?;
        trace.push(st);
        cost_trace.push(obj.value(&policy.mean()));
    }
    let mean = policy.mean();
    Ok(OptimizeResult {
        function: cfg.function.name().to_string(),
        method: cfg.method.method.name().to_string(),
        dim: d,
        seed: cfg.seed,
        final_cost: obj.value(&mean),
        final_mean_sample_cost: trace.last().map(|s| s.mean_cost).unwrap_or(f64::NAN),
        best_cost: best,
        final_mean: mean,
        cost_trace,
        trace,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn optima_are_zero_at_the_stated_minimisers() {
        for f in TestFunction::ALL {
            let o = Objective::new(f, 5);
            let v = o.value(&f.argmin(5));
            assert!(v.abs() < 1e-9, "{f:?}: {v}");
            // and positive elsewhere
            assert!(o.value(&[0.5, -0.7, 0.2, 1.3, -2.0]) > 0.0);
        }
        // Himmelblau's other minima
        let h = Objective::new(TestFunction::Himmelblau, 2);
        for x in [
            [-2.805118, 3.131312],
            [-3.779310, -3.283186],
            [3.584428, -1.848126],
        ] {
            assert!(h.value(&x) < 1e-9);
        }
    }

    #[test]
    fn names_parse_and_unknown_is_an_error() {
        for f in TestFunction::ALL {
            assert_eq!(f.name().parse::<TestFunction>().unwrap(), f);
        }
        assert!(matches!(
            "sphere9".parse::<TestFunction>(),
            Err(ControlError::UnknownFunction { .. })
        ));
    }
}
