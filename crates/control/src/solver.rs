//! The Monte Carlo posterior policy iteration loop (CoRL 2022, Algorithm 1 in the slides):
//! sample K candidates from the current search distribution, evaluate their costs
//! (`cost = −return`), drop non-finite costs, weight (E-step, [`crate::weights`]), refit
//! (M-step, [`crate::priors`]), repeat. One function, [`iterate`], serves black-box optimisation,
//! episodic policy search and MPC; the caller supplies the batch evaluator.

use std::str::FromStr;

use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::error::{ControlError, Result};
use crate::priors::Policy;
use crate::weights::WeightRule;

/// A Monte Carlo posterior policy iteration method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// Cross-entropy method (elites).
    Cem,
    /// Improved CEM (Pinneri et al. 2020): coloured noise, elite reuse, decaying population,
    /// executes the best sample.
    Icem,
    /// Model predictive path integral control (fixed α on `c − min c`, fixed covariance).
    Mppi,
    /// Adaptive importance sampling (fixed α on normalised costs).
    Ais,
    /// Relative entropy policy search (KL bound ε).
    Reps,
    /// Lower-bound policy search (δ).
    Lbps,
    /// Effective-sample-size policy search (target ESS = elites).
    Essps,
}

/// Accepted method names.
pub const METHOD_NAMES: &str = "cem, icem, mppi, ais, reps, lbps, essps";

impl Method {
    /// All methods, in table order.
    pub const ALL: [Method; 7] = [
        Method::Cem,
        Method::Icem,
        Method::Mppi,
        Method::Ais,
        Method::Reps,
        Method::Lbps,
        Method::Essps,
    ];

    /// Lower-case name.
    pub fn name(&self) -> &'static str {
        match self {
            Method::Cem => "cem",
            Method::Icem => "icem",
            Method::Mppi => "mppi",
            Method::Ais => "ais",
            Method::Reps => "reps",
            Method::Lbps => "lbps",
            Method::Essps => "essps",
        }
    }
}

impl FromStr for Method {
    type Err = ControlError;
    fn from_str(s: &str) -> Result<Self> {
        Method::ALL
            .iter()
            .copied()
            .find(|m| m.name() == s.to_ascii_lowercase())
            .ok_or(ControlError::UnknownMethod {
                name: s.to_string(),
                expected: METHOD_NAMES,
            })
    }
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Method and its hyperparameters (defaults from the reference code).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MethodConfig {
    /// The method.
    pub method: Method,
    /// Elite count for CEM / iCEM, and the ESSPS target when `essps_target` is unset (10).
    #[serde(default = "MethodConfig::d_elites")]
    pub elites: usize,
    /// MPPI inverse temperature on `c − min c` (1, i.e. pytorch-mppi's λ = 1).
    #[serde(default = "MethodConfig::d_one")]
    pub mppi_alpha: f64,
    /// AIS inverse temperature on normalised costs (10).
    #[serde(default = "MethodConfig::d_ais")]
    pub ais_alpha: f64,
    /// REPS KL bound ε (0.1).
    #[serde(default = "MethodConfig::d_eps")]
    pub reps_epsilon: f64,
    /// LBPS probability δ of the lower bound (0.9 in MPC; the black-box suite uses 0.5).
    #[serde(default = "MethodConfig::d_delta")]
    pub lbps_delta: f64,
    /// ESSPS target ESS (default: `elites`).
    #[serde(default)]
    pub essps_target: Option<f64>,
    /// iCEM: fraction of elites carried to the next iteration / shifted to the next step (0.3).
    #[serde(default = "MethodConfig::d_reuse")]
    pub icem_reuse: f64,
    /// iCEM: population decay factor γ, `K_i = max(K γ^{−i}, 2 elites)` (1.25).
    #[serde(default = "MethodConfig::d_decay")]
    pub icem_decay: f64,
}

impl MethodConfig {
    fn d_elites() -> usize {
        10
    }
    fn d_one() -> f64 {
        1.0
    }
    fn d_ais() -> f64 {
        10.0
    }
    fn d_eps() -> f64 {
        0.1
    }
    fn d_delta() -> f64 {
        0.9
    }
    fn d_reuse() -> f64 {
        0.3
    }
    fn d_decay() -> f64 {
        1.25
    }

    /// Defaults for `method`.
    pub fn new(method: Method) -> Self {
        Self {
            method,
            elites: 10,
            mppi_alpha: 1.0,
            ais_alpha: 10.0,
            reps_epsilon: 0.1,
            lbps_delta: 0.9,
            essps_target: None,
            icem_reuse: 0.3,
            icem_decay: 1.25,
        }
    }

    /// The E-step rule (iCEM weighs like CEM).
    pub fn rule(&self) -> WeightRule {
        match self.method {
            Method::Cem | Method::Icem => WeightRule::Cem {
                elites: self.elites,
            },
            Method::Mppi => WeightRule::Mppi {
                alpha: self.mppi_alpha,
            },
            Method::Ais => WeightRule::Ais {
                alpha: self.ais_alpha,
            },
            Method::Reps => WeightRule::Reps {
                epsilon: self.reps_epsilon,
            },
            Method::Lbps => WeightRule::Lbps {
                delta: self.lbps_delta,
            },
            Method::Essps => WeightRule::Essps {
                target: self.essps_target.unwrap_or(self.elites as f64),
            },
        }
    }

    /// MPPI keeps its covariance fixed; every other method refits it.
    pub fn updates_covariance(&self) -> bool {
        self.method != Method::Mppi
    }

    /// Number of elites carried by iCEM (0 for other methods).
    pub fn n_reuse(&self) -> usize {
        if self.method == Method::Icem {
            (self.icem_reuse * self.elites as f64) as usize
        } else {
            0
        }
    }

    /// iCEM population at inner iteration `i` (K for the other methods).
    pub fn population(&self, samples: usize, i: usize) -> usize {
        if self.method == Method::Icem {
            let k = (samples as f64 * self.icem_decay.powi(-(i as i32))) as usize;
            k.max(2 * self.elites).min(samples.max(2 * self.elites))
        } else {
            samples
        }
    }

    /// Range checks; `samples` is the population K the method will be run with.
    pub fn validate(&self, samples: usize) -> Result<()> {
        let bad = |field: &'static str, v: f64, reason: &'static str| {
            Err(ControlError::InvalidConfig {
                field,
                value: v.to_string(),
                reason,
            })
        };
        if samples < 2 {
            return bad("samples", samples as f64, "need at least 2 samples");
        }
        if self.elites == 0 {
            return bad("elites", 0.0, "must be at least 1");
        }
        let uses_elites = matches!(self.method, Method::Cem | Method::Icem)
            || (self.method == Method::Essps && self.essps_target.is_none());
        if uses_elites && samples < self.elites {
            return Err(ControlError::TooFewSamples {
                samples,
                elites: self.elites,
            });
        }
        if !(self.mppi_alpha.is_finite() && self.mppi_alpha > 0.0) {
            return bad("mppi_alpha", self.mppi_alpha, "must be positive");
        }
        if !(self.ais_alpha.is_finite() && self.ais_alpha > 0.0) {
            return bad("ais_alpha", self.ais_alpha, "must be positive");
        }
        if !(self.reps_epsilon.is_finite() && self.reps_epsilon > 0.0) {
            return bad("reps_epsilon", self.reps_epsilon, "must be positive");
        }
        if !(self.lbps_delta > 0.0 && self.lbps_delta < 1.0) {
            return bad("lbps_delta", self.lbps_delta, "must lie in (0, 1)");
        }
        if let Some(t) = self.essps_target {
            if !(t >= 1.0 && t <= samples as f64) {
                return bad("essps_target", t, "must lie in [1, samples]");
            }
        }
        if !(0.0..=1.0).contains(&self.icem_reuse) {
            return bad("icem_reuse", self.icem_reuse, "must lie in [0, 1]");
        }
        if !(self.icem_decay.is_finite() && self.icem_decay >= 1.0) {
            return bad("icem_decay", self.icem_decay, "must be >= 1");
        }
        Ok(())
    }
}

/// What one iteration did (the iteration log returned to callers).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IterStats {
    /// Iteration index (within its optimisation or planning step).
    pub iteration: usize,
    /// Inverse temperature chosen (`None` for CEM / iCEM).
    pub alpha: Option<f64>,
    /// Effective sample size of the weights.
    pub ess: f64,
    /// Mean cost of the finite samples.
    pub mean_cost: f64,
    /// Lowest cost.
    pub min_cost: f64,
    /// Samples evaluated.
    pub samples: usize,
    /// Samples with a finite cost.
    pub valid: usize,
    /// The M-step's covariance fit failed and the jitter fallback was used.
    pub fallback: bool,
}

/// Reusable buffers for [`iterate`] (no allocation per iteration once warm).
#[derive(Debug, Default, Clone)]
pub struct Workspace {
    /// Samples `[K, n]` of the last iteration (clipped when bounds were given).
    pub samples: Vec<f64>,
    /// Their costs.
    pub costs: Vec<f64>,
    /// Normalised weights of the last iteration (0 for dropped samples).
    pub weights: Vec<f64>,
    /// iCEM elites carried into the next iteration, `[m, n]`.
    pub carry: Vec<f64>,
    scratch: Vec<f64>,
    valid_idx: Vec<usize>,
    valid_costs: Vec<f64>,
}

impl Workspace {
    /// The best sample of the last iteration and its cost.
    pub fn best(&self, n: usize) -> Option<(&[f64], f64)> {
        let k = self.costs.len();
        let i = (0..k)
            .filter(|&i| self.costs[i].is_finite())
            .min_by(|&a, &b| self.costs[a].total_cmp(&self.costs[b]))?;
        Some((&self.samples[i * n..(i + 1) * n], self.costs[i]))
    }

    /// Shift the carried iCEM elites by `steps` rows of width `d` (repeating the last row).
    pub fn shift_carry(&mut self, n: usize, d: usize, steps: usize) {
        if n == 0 || self.carry.is_empty() {
            return;
        }
        let s = (steps * d).min(n);
        for e in self.carry.chunks_mut(n) {
            e.copy_within(s.., 0);
            for i in n - s..n {
                e[i] = e[i - d.max(1)];
            }
        }
    }
}

/// One Monte Carlo posterior policy iteration with `k` fresh samples (plus carried iCEM elites).
/// `eval(samples [K, n], costs [K])` fills the costs. `bounds` (per flat entry pattern of width
/// `d = lo.len()`) clips samples before evaluation.
#[allow(clippy::too_many_arguments)]
pub fn iterate<R: Rng>(
    policy: &mut Policy,
    cfg: &MethodConfig,
    k: usize,
    iteration: usize,
    rng: &mut R,
    bounds: Option<(&[f64], &[f64])>,
    ws: &mut Workspace,
    eval: &mut dyn FnMut(&[f64], &mut [f64]),
) -> Result<IterStats> {
    let n = policy.dim();
    let n_carry = ws.carry.len().checked_div(n).unwrap_or(0);
    let fresh = k.saturating_sub(n_carry).max(1);
    let total = fresh + n_carry;
    ws.samples.resize(total * n, 0.0);
    ws.costs.resize(total, 0.0);
    ws.weights.resize(total, 0.0);
    ws.scratch.resize(policy.scratch_len(), 0.0);
    for s in 0..fresh {
        policy.sample_into(rng, &mut ws.samples[s * n..(s + 1) * n], &mut ws.scratch);
    }
    if n_carry > 0 {
        ws.samples[fresh * n..].copy_from_slice(&ws.carry);
    }
    if let Some((lo, hi)) = bounds {
        let d = lo.len();
        for (i, v) in ws.samples.iter_mut().enumerate() {
            *v = v.clamp(lo[i % d], hi[i % d]);
        }
    }
    eval(&ws.samples, &mut ws.costs);
    ws.valid_idx.clear();
    ws.valid_costs.clear();
    for (i, &c) in ws.costs.iter().enumerate() {
        if c.is_finite() {
            ws.valid_idx.push(i);
            ws.valid_costs.push(c);
        }
    }
    if ws.valid_idx.is_empty() {
        return Err(ControlError::AllCostsNonFinite { count: total });
    }
    let wts = cfg.rule().weigh(&ws.valid_costs);
    ws.weights.iter_mut().for_each(|w| *w = 0.0);
    for (j, &i) in ws.valid_idx.iter().enumerate() {
        ws.weights[i] = wts.w[j];
    }
    let fallback = policy.m_step(&ws.samples, &ws.weights, cfg.updates_covariance());
    let nv = ws.valid_costs.len();
    let mean_cost = ws.valid_costs.iter().sum::<f64>() / nv as f64;
    let min_cost = ws.valid_costs.iter().cloned().fold(f64::INFINITY, f64::min);
    let n_reuse = cfg.n_reuse().min(nv);
    ws.carry.clear();
    if n_reuse > 0 {
        let mut order = ws.valid_idx.clone();
        order.sort_by(|&a, &b| ws.costs[a].total_cmp(&ws.costs[b]));
        for &i in &order[..n_reuse] {
            ws.carry.extend_from_slice(&ws.samples[i * n..(i + 1) * n]);
        }
    }
    Ok(IterStats {
        iteration,
        alpha: wts.alpha,
        ess: wts.ess,
        mean_cost,
        min_cost,
        samples: total,
        valid: nv,
        fallback,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::priors::Gaussian;
    use rand::SeedableRng;

    #[test]
    fn icem_population_decays_to_twice_the_elites_and_carries_elites() {
        let cfg = MethodConfig::new(Method::Icem);
        assert_eq!(cfg.population(64, 0), 64);
        assert_eq!(cfg.population(64, 1), 51);
        assert_eq!(cfg.population(64, 10), 20);
        assert_eq!(cfg.n_reuse(), 3);
        assert_eq!(MethodConfig::new(Method::Lbps).population(64, 5), 64);
        let mut policy = Policy::Gaussian(Gaussian::isotropic(vec![0.0; 2], 1.0, true).unwrap());
        let mut ws = Workspace::default();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
        let mut eval = |xs: &[f64], cs: &mut [f64]| {
            for (x, c) in xs.chunks(2).zip(cs.iter_mut()) {
                *c = x[0] * x[0] + x[1] * x[1];
            }
        };
        let st = iterate(&mut policy, &cfg, 30, 0, &mut rng, None, &mut ws, &mut eval).unwrap();
        assert_eq!((st.samples, ws.carry.len()), (30, 6));
        // the carried elites are the three best samples, best first
        let best = ws.best(2).unwrap().1;
        assert!((ws.carry[0] * ws.carry[0] + ws.carry[1] * ws.carry[1] - best).abs() < 1e-12);
        let st = iterate(&mut policy, &cfg, 30, 1, &mut rng, None, &mut ws, &mut eval).unwrap();
        assert_eq!(st.samples, 30);
    }

    #[test]
    fn carried_elites_shift_by_whole_rows() {
        let mut ws = Workspace {
            carry: vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0],
            ..Default::default()
        };
        ws.shift_carry(6, 2, 1);
        assert_eq!(ws.carry, vec![3.0, 4.0, 5.0, 6.0, 5.0, 6.0]);
    }

    #[test]
    fn non_finite_costs_are_dropped_and_all_non_finite_is_an_error() {
        let cfg = MethodConfig::new(Method::Lbps);
        let mut policy = Policy::Gaussian(Gaussian::isotropic(vec![0.0; 1], 1.0, false).unwrap());
        let mut ws = Workspace::default();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let mut half = |xs: &[f64], cs: &mut [f64]| {
            for (i, (x, c)) in xs.iter().zip(cs.iter_mut()).enumerate() {
                *c = if i % 2 == 0 { f64::NAN } else { x * x };
            }
        };
        let st = iterate(&mut policy, &cfg, 20, 0, &mut rng, None, &mut ws, &mut half).unwrap();
        assert_eq!(st.valid, 10);
        assert!(ws.weights.iter().step_by(2).all(|w| *w == 0.0));
        let mut none = |_: &[f64], cs: &mut [f64]| cs.iter_mut().for_each(|c| *c = f64::INFINITY);
        assert!(matches!(
            iterate(&mut policy, &cfg, 20, 1, &mut rng, None, &mut ws, &mut none),
            Err(ControlError::AllCostsNonFinite { count: 20 })
        ));
    }
}
