//! Importance weights and temperature rules (the E-step of Monte Carlo posterior policy
//! iteration), following Watson & Peters, "Inferring smooth control: Monte Carlo posterior policy
//! iteration with Gaussian processes", CoRL 2022, and its reference code (`ppi/algorithms.py`).
//!
//! All rules except MPPI work on costs normalised to `[0, 1]`, `c̃ = (c − min c)/(max c − min c)`;
//! the weights are `w̄ = softmax(−α c̃)` and the effective sample size is `ESS = 1 / Σ w̄²`.
//! `α` here is an *inverse* temperature, searched on `[ALPHA_MIN, ALPHA_MAX] = [1e-5, 500]`.

pub mod search;

use serde::{Deserialize, Serialize};

/// Smallest inverse temperature searched (the reference code's `alpha_lower`).
pub const ALPHA_MIN: f64 = 1e-5;
/// Largest inverse temperature searched (the reference code's `alpha_upper`).
pub const ALPHA_MAX: f64 = 500.0;

/// How the weights of one iteration are chosen.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "rule", rename_all = "lowercase")]
pub enum WeightRule {
    /// Cross-entropy method (Rubinstein 1999): the `elites` lowest costs get weight 1/elites,
    /// the rest 0.
    Cem {
        /// Number of elites.
        elites: usize,
    },
    /// MPPI (Williams et al. 2017; pytorch-mppi): `log w = −α (c − min c)` with a fixed `α`
    /// (on raw costs).
    Mppi {
        /// Inverse temperature `α = 1/λ`.
        alpha: f64,
    },
    /// Adaptive importance sampling: `log w = −α c̃` with a fixed `α`.
    Ais {
        /// Inverse temperature on the normalised costs `c̃`.
        alpha: f64,
    },
    /// REPS (Peters et al. 2010): `α` minimises the dual `ε/α + log mean exp(−α c̃)/α` of the
    /// KL bound `ε`.
    Reps {
        /// KL bound `ε` between the pseudo-posterior and the sampling distribution.
        epsilon: f64,
    },
    /// Lower-bound policy search (Watson & Peters, CoRL 2022): `α` minimises
    /// `Σ w̄_α c̃ + λ/√ESS_α`, `λ = √((1−δ)/δ)`.
    Lbps {
        /// Probability `δ` of the importance-sampling lower bound.
        delta: f64,
    },
    /// Effective-sample-size policy search (Watson & Peters, CoRL 2022): `α` such that
    /// `ESS_α` equals `target`.
    Essps {
        /// Target effective sample size.
        target: f64,
    },
}

/// The outcome of weighting one batch of costs.
#[derive(Debug, Clone, PartialEq)]
pub struct Weights {
    /// Normalised weights (sum 1), aligned with the costs given.
    pub w: Vec<f64>,
    /// The inverse temperature used (`None` for CEM).
    pub alpha: Option<f64>,
    /// Effective sample size `1 / Σ w̄²`.
    pub ess: f64,
}

/// `(c − min)/(max − min)`; all zeros when the costs are equal.
pub fn normalise_costs(c: &[f64]) -> Vec<f64> {
    let (mn, mx) = c
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    let range = mx - mn;
    if range.is_nan() || range <= 0.0 || !range.is_finite() {
        return vec![0.0; c.len()];
    }
    c.iter().map(|v| (v - mn) / range).collect()
}

/// Normalised softmax of `−α c` (numerically stable) and its ESS, written into `w`.
pub fn softmax_neg(alpha: f64, c: &[f64], w: &mut [f64]) -> f64 {
    let mn = c.iter().cloned().fold(f64::INFINITY, f64::min);
    let mut s = 0.0;
    for (wi, ci) in w.iter_mut().zip(c) {
        *wi = (-alpha * (ci - mn)).exp();
        s += *wi;
    }
    let mut s2 = 0.0;
    for wi in w.iter_mut() {
        *wi /= s;
        s2 += *wi * *wi;
    }
    1.0 / s2
}

/// ESS of `softmax(−α c̃)`.
pub fn ess_at(alpha: f64, c: &[f64]) -> f64 {
    let mut w = vec![0.0; c.len()];
    softmax_neg(alpha, c, &mut w)
}

/// The LBPS objective `Σ w̄_α c̃ + λ / √ESS_α` (to be minimised; its negation is the
/// importance-sampled lower bound on the normalised return, Metelli et al. 2020).
pub fn lbps_objective(alpha: f64, c: &[f64], lambda: f64) -> f64 {
    let mut w = vec![0.0; c.len()];
    let ess = softmax_neg(alpha, c, &mut w);
    let ec: f64 = w.iter().zip(c).map(|(a, b)| a * b).sum();
    ec + lambda / ess.sqrt()
}

/// The REPS dual `g(α) = ε/α + log mean exp(−α c̃) / α` (convex in the temperature 1/α).
pub fn reps_dual(alpha: f64, c: &[f64], epsilon: f64) -> f64 {
    let mn = c.iter().cloned().fold(f64::INFINITY, f64::min);
    let lse = c
        .iter()
        .map(|ci| (-alpha * (ci - mn)).exp())
        .sum::<f64>()
        .ln()
        - alpha * mn;
    (epsilon + lse - (c.len() as f64).ln()) / alpha
}

/// LBPS inverse temperature: bounded search on `log α ∈ [ln 1e-5, ln 500]`.
pub fn lbps_alpha(c: &[f64], delta: f64) -> f64 {
    let lambda = ((1.0 - delta) / delta).sqrt();
    let (la, _) = search::minimize_bounded(
        |la| lbps_objective(la.exp(), c, lambda),
        ALPHA_MIN.ln(),
        ALPHA_MAX.ln(),
        25,
        1e-6,
    );
    la.exp().clamp(ALPHA_MIN, ALPHA_MAX)
}

/// REPS inverse temperature: bounded search of the dual on `log α`.
pub fn reps_alpha(c: &[f64], epsilon: f64) -> f64 {
    let (la, _) = search::minimize_bounded(
        |la| reps_dual(la.exp(), c, epsilon),
        ALPHA_MIN.ln(),
        ALPHA_MAX.ln(),
        41,
        1e-8,
    );
    la.exp().clamp(ALPHA_MIN, ALPHA_MAX)
}

/// ESSPS inverse temperature: ESS is non-increasing in `α`, so bisection on `log α` for
/// `ESS_α = target`, clamped to the bounds when the target is out of reach.
pub fn essps_alpha(c: &[f64], target: f64) -> f64 {
    let la = search::bisect_bounded(
        |la| ess_at(la.exp(), c) - target,
        ALPHA_MIN.ln(),
        ALPHA_MAX.ln(),
        1e-10,
    );
    la.exp().clamp(ALPHA_MIN, ALPHA_MAX)
}

impl WeightRule {
    /// Weights for costs `c` (all finite; at least one).
    pub fn weigh(&self, c: &[f64]) -> Weights {
        let n = c.len();
        let mut w = vec![0.0; n];
        match *self {
            WeightRule::Cem { elites } => {
                let e = elites.clamp(1, n);
                let mut idx: Vec<usize> = (0..n).collect();
                idx.sort_by(|&a, &b| c[a].total_cmp(&c[b]));
                for &i in &idx[..e] {
                    w[i] = 1.0 / e as f64;
                }
                Weights {
                    w,
                    alpha: None,
                    ess: e as f64,
                }
            }
            WeightRule::Mppi { alpha } => {
                let ess = softmax_neg(alpha, c, &mut w);
                Weights {
                    w,
                    alpha: Some(alpha),
                    ess,
                }
            }
            WeightRule::Ais { alpha } => {
                let ct = normalise_costs(c);
                let ess = softmax_neg(alpha, &ct, &mut w);
                Weights {
                    w,
                    alpha: Some(alpha),
                    ess,
                }
            }
            WeightRule::Reps { epsilon } => {
                let ct = normalise_costs(c);
                let a = reps_alpha(&ct, epsilon);
                let ess = softmax_neg(a, &ct, &mut w);
                Weights {
                    w,
                    alpha: Some(a),
                    ess,
                }
            }
            WeightRule::Lbps { delta } => {
                let ct = normalise_costs(c);
                let a = lbps_alpha(&ct, delta);
                let ess = softmax_neg(a, &ct, &mut w);
                Weights {
                    w,
                    alpha: Some(a),
                    ess,
                }
            }
            WeightRule::Essps { target } => {
                let ct = normalise_costs(c);
                let a = essps_alpha(&ct, target);
                let ess = softmax_neg(a, &ct, &mut w);
                Weights {
                    w,
                    alpha: Some(a),
                    ess,
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn costs(seed: u64, n: usize) -> Vec<f64> {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        (0..n)
            .map(|_| rng.random::<f64>().powi(3) * 50.0 - 10.0)
            .collect()
    }

    #[test]
    fn ess_is_within_one_and_k_for_every_rule() {
        let c = costs(1, 64);
        for rule in [
            WeightRule::Cem { elites: 10 },
            WeightRule::Mppi { alpha: 0.3 },
            WeightRule::Ais { alpha: 5.0 },
            WeightRule::Reps { epsilon: 0.5 },
            WeightRule::Lbps { delta: 0.9 },
            WeightRule::Essps { target: 10.0 },
        ] {
            let w = rule.weigh(&c);
            let s: f64 = w.w.iter().sum();
            assert!((s - 1.0).abs() < 1e-12, "{rule:?}");
            assert!(
                w.ess >= 1.0 - 1e-9 && w.ess <= 64.0 + 1e-9,
                "{rule:?} {}",
                w.ess
            );
            let direct = 1.0 / w.w.iter().map(|x| x * x).sum::<f64>();
            assert!((direct - w.ess).abs() < 1e-8 * direct);
            if let Some(a) = w.alpha {
                assert!((ALPHA_MIN..=ALPHA_MAX).contains(&a));
            }
        }
        assert_eq!(WeightRule::Cem { elites: 10 }.weigh(&c).ess, 10.0);
    }

    #[test]
    fn lbps_alpha_is_bounded_and_minimises_the_bound_against_a_grid() {
        for seed in 0..5 {
            let ct = normalise_costs(&costs(seed, 50));
            for delta in [0.5f64, 0.9, 0.99] {
                let lambda = ((1.0 - delta) / delta).sqrt();
                let a = lbps_alpha(&ct, delta);
                assert!((ALPHA_MIN..=ALPHA_MAX).contains(&a));
                let fa = lbps_objective(a, &ct, lambda);
                let grid_min = (0..4000)
                    .map(|i| {
                        let la =
                            ALPHA_MIN.ln() + (ALPHA_MAX.ln() - ALPHA_MIN.ln()) * i as f64 / 3999.0;
                        lbps_objective(la.exp(), &ct, lambda)
                    })
                    .fold(f64::INFINITY, f64::min);
                assert!(
                    fa <= grid_min + 1e-9,
                    "seed {seed} delta {delta}: {fa} vs grid {grid_min}"
                );
            }
        }
    }

    #[test]
    fn essps_hits_target_and_reps_satisfies_kl_bound() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let c: Vec<f64> = (0..100).map(|_| rng.random::<f64>() * 7.0).collect();
        let w = WeightRule::Essps { target: 10.0 }.weigh(&c);
        assert!((w.ess - 10.0).abs() < 1e-6, "{}", w.ess);
        // unreachable target -> clamped at the bound
        let a = essps_alpha(&normalise_costs(&c), 1000.0);
        assert_eq!(a, ALPHA_MIN);
        // REPS: the optimal dual makes KL(w || uniform) = ε (when the bound is active)
        for eps in [0.1, 0.5, 1.0] {
            let w = WeightRule::Reps { epsilon: eps }.weigh(&c);
            let kl: f64 =
                w.w.iter()
                    .filter(|x| **x > 0.0)
                    .map(|x| x * (x * 100.0).ln())
                    .sum();
            assert!((kl - eps).abs() < 1e-4, "eps {eps}: kl {kl}");
        }
    }

    #[test]
    fn cem_picks_the_lowest_costs() {
        let c = [5.0, 1.0, 3.0, 0.0, 9.0];
        let w = WeightRule::Cem { elites: 2 }.weigh(&c);
        assert_eq!(w.w, vec![0.0, 0.5, 0.0, 0.5, 0.0]);
    }
}
