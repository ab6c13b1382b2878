//! Thompson sampling (PSRL) for linear-quadratic control on a Bayesian linear regression of
//! `Θ = [A B]`.
//!
//! Model: `x_{t+1} = Θ z_t + w_t`, `z_t = [x_t; u_t]`, `w_t ~ N(0, σ² I)` with `σ²` known. Prior:
//! every row `θ_i` of `Θ` independent, `θ_i ~ N(θ₀_i, λ⁻¹ I)`. Because all rows share the inputs
//! `z_t`, the posterior is matrix normal with one shared row precision
//! `Λ = λ I + Σ_t z_t z_tᵀ / σ²` and row means `Λ⁻¹ (λ θ₀_i + Σ_t z_t x_{t+1, i} / σ²)`.
//!
//! Episodes: [`EpisodeSchedule::Fixed`] resamples every `len` steps; [`EpisodeSchedule::Tsde`]
//! is the dynamic schedule of Ouyang et al. (2017): a new episode starts when the current one is
//! one step longer than the previous one, or when `det Λ` has doubled since the episode began
//! (the posterior covariance determinant halved).
//!
//! Warm-up (optional, `warmup_steps`): before the first sample, `u = e`, `e ~ N(0, warmup_input_var
//! I)` (open loop, white-noise excitation), as certainty-equivalence and Thompson-sampling LQ
//! experiments commonly start; without it the first draws come from the prior alone, and a prior
//! draw's gain can destabilise the true system for a whole episode. Optionally
//! (`max_gain_norm`), draws whose gain has a larger Frobenius norm are rejected (a simple form of
//! the rejection onto an admissible set of Abeille & Lazaric 2017).
//!
//! Regret: the expected stage costs of the gain `K̃_k` played in episode `k` from the episode's
//! start state `x_k`, minus the expected stage costs of the true optimal gain `K*` from the same
//! `x_k` over the same steps (both exact, by mean / covariance propagation on the true system).
//! This is the regret of the episode's policy, free of the noise of the realised trajectory; the
//! realised cost minus `t J*` (with `J* = σ² tr P*`) is reported too.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

use super::lqr::{dare, LqSystem};
use crate::error::{MbrlError, Result};
use crate::linalg::{chol_back, chol_logdet, chol_solve, cholesky, matmul};

/// Bayesian linear regression `y = W z + ε`, `W [d_out, p]`, `ε ~ N(0, σ² I)` with known `σ²`,
/// independent Gaussian priors `N(w₀_i, λ⁻¹ I)` on the rows of `W`: a shared posterior row
/// precision `Λ` and row means.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BayesLinReg {
    /// Input dimension `p`.
    pub dim_in: usize,
    /// Output dimension `d_out`.
    pub dim_out: usize,
    /// Noise variance `σ²`.
    pub noise_var: f64,
    /// Prior precision `λ`.
    pub prior_precision: f64,
    /// Prior mean `W₀ [d_out, p]`.
    pub prior_mean: Vec<f64>,
    /// Posterior precision `Λ [p, p]`.
    pub precision: Vec<f64>,
    /// `λ W₀ᵀ + Σ z yᵀ / σ²` (`[p, d_out]`).
    pub rhs: Vec<f64>,
    /// Observations so far.
    pub count: usize,
}

impl BayesLinReg {
    /// The prior; `prior_mean` `None` is zero. Errors on non-positive `σ²` or `λ`, or a prior
    /// mean of the wrong length.
    pub fn new(
        dim_in: usize,
        dim_out: usize,
        noise_var: f64,
        prior_precision: f64,
        prior_mean: Option<Vec<f64>>,
    ) -> Result<Self> {
        for (field, v) in [
            ("noise_var", noise_var),
            ("prior_precision", prior_precision),
        ] {
            if !(v > 0.0 && v.is_finite()) {
                return Err(MbrlError::InvalidConfig {
                    field,
                    value: v.to_string(),
                    reason: "must be positive and finite",
                });
            }
        }
        let prior_mean = prior_mean.unwrap_or_else(|| vec![0.0; dim_in * dim_out]);
        if prior_mean.len() != dim_in * dim_out {
            return Err(MbrlError::ShapeMismatch {
                what: "prior mean [d_out, p]",
                expected: dim_in * dim_out,
                got: prior_mean.len(),
            });
        }
        let mut precision = vec![0.0; dim_in * dim_in];
        for i in 0..dim_in {
            precision[i * dim_in + i] = prior_precision;
        }
        let mut rhs = vec![0.0; dim_in * dim_out];
        for o in 0..dim_out {
            for j in 0..dim_in {
                rhs[j * dim_out + o] = prior_precision * prior_mean[o * dim_in + j];
            }
        }
        Ok(Self {
            dim_in,
            dim_out,
            noise_var,
            prior_precision,
            prior_mean,
            precision,
            rhs,
            count: 0,
        })
    }

    /// Add one observation `(z, y)`.
    pub fn push(&mut self, z: &[f64], y: &[f64]) {
        let (p, d) = (self.dim_in, self.dim_out);
        let w = 1.0 / self.noise_var;
        for i in 0..p {
            for j in 0..p {
                self.precision[i * p + j] += w * z[i] * z[j];
            }
            for o in 0..d {
                self.rhs[i * d + o] += w * z[i] * y[o];
            }
        }
        self.count += 1;
    }

    /// Back to the prior.
    pub fn reset(&mut self) {
        let fresh = Self::new(
            self.dim_in,
            self.dim_out,
            self.noise_var,
            self.prior_precision,
            Some(self.prior_mean.clone()),
        )
        .expect("validated at construction");
        *self = fresh;
    }

    fn chol(&self) -> Result<Vec<f64>> {
        cholesky(&self.precision, self.dim_in).ok_or(MbrlError::NotPositiveDefinite {
            what: "posterior precision Λ",
        })
    }

    /// Posterior mean `W̄ [d_out, p]`.
    pub fn mean(&self) -> Result<Vec<f64>> {
        let (p, d) = (self.dim_in, self.dim_out);
        let l = self.chol()?;
        let mt = chol_solve(&l, p, &self.rhs, d); // [p, d]
        let mut w = vec![0.0; d * p];
        for j in 0..p {
            for o in 0..d {
                w[o * p + j] = mt[j * d + o];
            }
        }
        Ok(w)
    }

    /// One posterior draw of `W [d_out, p]`: each row `w̄_i + L⁻ᵀ ξ_i`, `Λ = L Lᵀ`,
    /// `ξ_i ~ N(0, I)` (rows drawn in order, `p` normals each).
    pub fn sample(&self, rng: &mut ChaCha8Rng) -> Result<Vec<f64>> {
        let p = self.dim_in;
        let l = self.chol()?;
        let mut w = self.mean()?;
        for o in 0..self.dim_out {
            let xi: Vec<f64> = (0..p).map(|_| rng.sample(StandardNormal)).collect();
            let e = chol_back(&l, p, &xi);
            for j in 0..p {
                w[o * p + j] += e[j];
            }
        }
        Ok(w)
    }

    /// `zᵀ Λ⁻¹ z` for each row of `zs [K, p]`: the posterior variance of every output's mean at
    /// `z` (add `σ²` for the predictive variance).
    pub fn epistemic_var(&self, zs: &[f64]) -> Result<Vec<f64>> {
        let p = self.dim_in;
        let l = self.chol()?;
        Ok(zs
            .chunks(p)
            .map(|z| {
                let s = chol_solve(&l, p, z, 1);
                z.iter().zip(&s).map(|(a, b)| a * b).sum()
            })
            .collect())
    }

    /// `log det Λ`.
    pub fn log_det_precision(&self) -> Result<f64> {
        Ok(chol_logdet(&self.chol()?, self.dim_in))
    }
}

/// When [`run_lq_psrl`] draws a new `Θ̃`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum EpisodeSchedule {
    /// Every `len` steps.
    Fixed {
        /// Episode length in steps.
        len: usize,
    },
    /// Ouyang et al.'s TSDE: when the episode is one step longer than the previous one, or
    /// `det Λ` doubled since it began.
    Tsde,
}

/// Configuration of [`run_lq_psrl`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LqPsrlConfig {
    /// Total steps `T`.
    pub steps: usize,
    /// Episode schedule.
    pub schedule: EpisodeSchedule,
    /// Prior precision `λ` of each entry of `Θ`.
    pub prior_precision: f64,
    /// Prior mean of `Θ = [A B]` (`[n, n + m]`; `None`: zero).
    #[serde(default)]
    pub prior_mean: Option<Vec<f64>>,
    /// Draws tried when a sample's Riccati equation has no stabilising solution before the
    /// previous gain is kept (default 10).
    pub max_resample: usize,
    /// Initial state (`None`: zero).
    #[serde(default)]
    pub x0: Option<Vec<f64>>,
    /// Steps of white-noise excitation `u ~ N(0, warmup_input_var I)` before the first sample
    /// (default 0). They count as one episode (gain zero) in the regret.
    #[serde(default)]
    pub warmup_steps: usize,
    /// Input variance of the warm-up (default 1).
    #[serde(default = "LqPsrlConfig::d_one")]
    pub warmup_input_var: f64,
    /// Reject draws whose gain's Frobenius norm exceeds this (counted as failed draws; `None`:
    /// no bound).
    #[serde(default)]
    pub max_gain_norm: Option<f64>,
    /// Seed.
    pub seed: u64,
}

impl LqPsrlConfig {
    /// `steps` steps of fixed episodes of `len`, prior `N(0, I)`.
    pub fn new(steps: usize, schedule: EpisodeSchedule, seed: u64) -> Self {
        Self {
            steps,
            schedule,
            prior_precision: 1.0,
            prior_mean: None,
            max_resample: 10,
            x0: None,
            warmup_steps: 0,
            warmup_input_var: 1.0,
            max_gain_norm: None,
            seed,
        }
    }

    fn d_one() -> f64 {
        1.0
    }

    /// Range checks.
    pub fn validate(&self) -> Result<()> {
        let bad = |field, value: String, reason| {
            Err(MbrlError::InvalidConfig {
                field,
                value,
                reason,
            })
        };
        if self.steps == 0 {
            return bad("steps", "0".into(), "must be at least 1");
        }
        if let EpisodeSchedule::Fixed { len: 0 } = self.schedule {
            return bad("schedule.len", "0".into(), "must be at least 1");
        }
        if self.max_resample == 0 {
            return bad("max_resample", "0".into(), "must be at least 1");
        }
        if !(self.warmup_input_var >= 0.0 && self.warmup_input_var.is_finite()) {
            return bad(
                "warmup_input_var",
                self.warmup_input_var.to_string(),
                "must be finite and ≥ 0",
            );
        }
        if let Some(g) = self.max_gain_norm {
            if g.is_nan() || g <= 0.0 {
                return bad("max_gain_norm", g.to_string(), "must be positive");
            }
        }
        if !(self.prior_precision > 0.0 && self.prior_precision.is_finite()) {
            return bad(
                "prior_precision",
                self.prior_precision.to_string(),
                "must be positive and finite",
            );
        }
        Ok(())
    }
}

/// What [`run_lq_psrl`] returns.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LqRun {
    /// `J* = σ² tr P*` of the true system.
    pub optimal_cost: f64,
    /// The true optimal gain `K* [m, n]`.
    pub optimal_gain: Vec<f64>,
    /// Start step of each episode.
    pub episode_starts: Vec<usize>,
    /// Gain played in each episode.
    pub gains: Vec<Vec<f64>>,
    /// Episodes where no draw had a stabilising Riccati solution (the previous gain was kept).
    pub failed_samples: usize,
    /// Cumulative expected regret after each step `t = 1, …, T` (see the module docs).
    pub cumulative_regret: Vec<f64>,
    /// Realised cumulative cost minus `t J*` after each step.
    pub realised_regret: Vec<f64>,
}

/// Thompson sampling for the LQ system `sys` (the truth, unknown to the agent except for `Q`,
/// `R` and `σ²`).
pub fn run_lq_psrl(sys: &LqSystem, cfg: &LqPsrlConfig) -> Result<LqRun> {
    sys.validate()?;
    cfg.validate()?;
    let (n, m) = (sys.n, sys.m);
    let p_in = n + m;
    let star = sys.lqr()?;
    let j_star = sys.noise_var * crate::linalg::trace(&star.p, n);
    let mut blr = BayesLinReg::new(
        p_in,
        n,
        sys.noise_var.max(1e-12),
        cfg.prior_precision,
        cfg.prior_mean.clone(),
    )?;
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
    let mut x = cfg.x0.clone().unwrap_or_else(|| vec![0.0; n]);
    if x.len() != n {
        return Err(MbrlError::ShapeMismatch {
            what: "x0",
            expected: n,
            got: x.len(),
        });
    }
    let noise_std = sys.noise_var.sqrt();
    let mut out = LqRun {
        optimal_cost: j_star,
        optimal_gain: star.k.clone(),
        episode_starts: Vec::new(),
        gains: Vec::new(),
        failed_samples: 0,
        cumulative_regret: Vec::with_capacity(cfg.steps),
        realised_regret: Vec::with_capacity(cfg.steps),
    };
    let mut gain = vec![0.0; m * n];
    let (mut cum, mut real) = (0.0, 0.0);
    let (mut t, mut prev_len) = (0usize, 0usize);
    let input_std = cfg.warmup_input_var.sqrt();
    while t < cfg.steps {
        let warmup = t == 0 && cfg.warmup_steps > 0;
        if !warmup {
            // Sample Θ̃ and solve its Riccati equation.
            let mut found = false;
            for _ in 0..cfg.max_resample {
                let theta = blr.sample(&mut rng)?;
                if let Ok(ric) = dare(&sys.with_theta(&theta), 1e-10, 10_000) {
                    let norm = ric.k.iter().map(|x| x * x).sum::<f64>().sqrt();
                    if cfg.max_gain_norm.is_none_or(|g| norm <= g) {
                        gain = ric.k;
                        found = true;
                        break;
                    }
                }
            }
            out.failed_samples += usize::from(!found);
        }
        out.episode_starts.push(t);
        out.gains.push(gain.clone());
        let start_logdet = blr.log_det_precision()?;
        let max_len = match cfg.schedule {
            _ if warmup => cfg.warmup_steps,
            EpisodeSchedule::Fixed { len } => len,
            EpisodeSchedule::Tsde => prev_len + 1,
        };
        let dither = if warmup { input_std } else { 0.0 };
        let x_start = x.clone();
        let mut len = 0;
        while t < cfg.steps && len < max_len {
            let u: Vec<f64> = matmul(&gain, &x, m, n, 1)
                .iter()
                .map(|v| -v + dither * rng.sample::<f64, _>(StandardNormal))
                .collect();
            let qx = matmul(&sys.q, &x, n, n, 1);
            let ru = matmul(&sys.r, &u, m, m, 1);
            let cost: f64 = x.iter().zip(&qx).map(|(a, b)| a * b).sum::<f64>()
                + u.iter().zip(&ru).map(|(a, b)| a * b).sum::<f64>();
            let mut z = x.clone();
            z.extend_from_slice(&u);
            let mut next = matmul(&sys.a, &x, n, n, 1);
            let bu = matmul(&sys.b, &u, n, m, 1);
            for i in 0..n {
                let w: f64 = rng.sample(StandardNormal);
                next[i] += bu[i] + noise_std * w;
            }
            if !next.iter().chain(&u).all(|v| v.is_finite()) {
                return Err(MbrlError::Diverged {
                    what: "LQ closed loop on the true system",
                    step: t,
                });
            }
            blr.push(&z, &next);
            real += cost - j_star;
            out.realised_regret.push(real);
            x = next;
            t += 1;
            len += 1;
            if !warmup
                && cfg.schedule == EpisodeSchedule::Tsde
                && blr.log_det_precision()? > start_logdet + std::f64::consts::LN_2
            {
                break;
            }
        }
        // Expected regret of this episode's gain against K* from the same start state.
        let played = sys.expected_stage_costs_dithered(&gain, &x_start, len, dither * dither);
        let best = sys.expected_stage_costs(&star.k, &x_start, len);
        for (c, b) in played.iter().zip(&best) {
            cum += c - b;
            out.cumulative_regret.push(cum);
        }
        if !warmup {
            prev_len = len;
        }
    }
    Ok(out)
}

/// Least-squares slope of `log y` against `log x` over the pairs with `x, y > 0`.
pub fn log_log_slope(x: &[f64], y: &[f64]) -> f64 {
    let pts: Vec<(f64, f64)> = x
        .iter()
        .zip(y)
        .filter(|(a, b)| **a > 0.0 && **b > 0.0)
        .map(|(a, b)| (a.ln(), b.ln()))
        .collect();
    let k = pts.len() as f64;
    let (mx, my) = (
        pts.iter().map(|p| p.0).sum::<f64>() / k,
        pts.iter().map(|p| p.1).sum::<f64>() / k,
    );
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx) * (p.0 - mx)).sum();
    sxy / sxx
}
