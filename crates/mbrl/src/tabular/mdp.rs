//! Finite-horizon episodic MDPs with `S` states, `A` actions and horizon `τ`: transitions
//! `P(s' | s, a)`, Gaussian rewards with mean `R(s, a)`, an initial distribution `ρ`.

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Gamma, StandardNormal};
use serde::{Deserialize, Serialize};

use crate::error::{MbrlError, Result};

/// A finite-horizon tabular MDP. Layouts: `p [S, A, S]` (row `(s, a)` sums to one), `r [S, A]`
/// (mean rewards), `init [S]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TabularMdp {
    /// Number of states `S`.
    pub n_states: usize,
    /// Number of actions `A`.
    pub n_actions: usize,
    /// Episode length `τ` (steps).
    pub horizon: usize,
    /// Transition probabilities `[S, A, S]`.
    pub p: Vec<f64>,
    /// Mean rewards `[S, A]`.
    pub r: Vec<f64>,
    /// Standard deviation of the Gaussian reward noise (0: deterministic rewards).
    pub reward_std: f64,
    /// Initial state distribution `[S]`.
    pub init: Vec<f64>,
}

/// The optimal (or a given policy's) values and greedy policy of a finite-horizon MDP.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Solution {
    /// `values[h][s]`: value with `τ − h` steps to go (`values[τ]` is zero).
    pub values: Vec<Vec<f64>>,
    /// `policy[h][s]`: the action at step `h` in state `s`.
    pub policy: Vec<Vec<usize>>,
}

impl Solution {
    /// Expected return from the initial distribution `init`.
    pub fn initial_value(&self, init: &[f64]) -> f64 {
        self.values[0].iter().zip(init).map(|(v, p)| v * p).sum()
    }
}

impl TabularMdp {
    /// Check shapes and that every distribution sums to one (within 1e-9) with nonnegative
    /// entries.
    pub fn validate(&self) -> Result<()> {
        let (s, a) = (self.n_states, self.n_actions);
        let shape = |what, expected, got| {
            if expected == got {
                Ok(())
            } else {
                Err(MbrlError::ShapeMismatch {
                    what,
                    expected,
                    got,
                })
            }
        };
        shape("p [S, A, S]", s * a * s, self.p.len())?;
        shape("r [S, A]", s * a, self.r.len())?;
        shape("init [S]", s, self.init.len())?;
        let bad = |field, value: String, reason| {
            Err(MbrlError::InvalidConfig {
                field,
                value,
                reason,
            })
        };
        if s == 0 || a == 0 || self.horizon == 0 {
            return bad(
                "n_states / n_actions / horizon",
                format!("{s} / {a} / {}", self.horizon),
                "must be at least 1",
            );
        }
        let is_dist = |row: &[f64]| {
            row.iter().all(|&x| x >= 0.0 && x.is_finite())
                && (row.iter().sum::<f64>() - 1.0).abs() < 1e-9
        };
        if !self.p.chunks(s).all(is_dist) {
            return bad("p", "rows".into(), "each row must be a distribution");
        }
        if !is_dist(&self.init) {
            return bad("init", format!("{:?}", self.init), "must be a distribution");
        }
        let finite = self.r.iter().all(|x| x.is_finite());
        if !(finite && self.reward_std >= 0.0 && self.reward_std.is_finite()) {
            return bad(
                "reward",
                self.reward_std.to_string(),
                "must be finite, std ≥ 0",
            );
        }
        Ok(())
    }

    /// A random MDP: transition rows from a flat Dirichlet(1), mean rewards uniform in
    /// `[0, 1]`, reward noise `reward_std`, start in state 0.
    pub fn random(
        n_states: usize,
        n_actions: usize,
        horizon: usize,
        reward_std: f64,
        rng: &mut ChaCha8Rng,
    ) -> Self {
        let mut p = Vec::with_capacity(n_states * n_actions * n_states);
        for _ in 0..n_states * n_actions {
            p.extend(dirichlet(&vec![1.0; n_states], rng));
        }
        let r = (0..n_states * n_actions)
            .map(|_| rng.random::<f64>())
            .collect();
        let mut init = vec![0.0; n_states];
        init[0] = 1.0;
        Self {
            n_states,
            n_actions,
            horizon,
            p,
            r,
            reward_std,
            init,
        }
    }

    /// RiverSwim (Strehl & Littman 2008) with `n` states, rewards rescaled as in Osband et al.
    /// (2013): action 0 (left) moves left deterministically, reward `0.005` in the leftmost
    /// state; action 1 (right) swims against the current — from the leftmost state right 0.6 /
    /// stay 0.4, in the middle right 0.35 / stay 0.6 / left 0.05, in the rightmost state stay
    /// 0.6 / left 0.4 with reward 1. Start in state 0 (Osband et al.: the leftmost state).
    pub fn river_swim(n: usize, horizon: usize, reward_std: f64) -> Self {
        let n = n.max(2);
        let (s_n, a_n) = (n, 2);
        let mut p = vec![0.0; s_n * a_n * s_n];
        let mut r = vec![0.0; s_n * a_n];
        let idx = |s: usize, a: usize, t: usize| (s * a_n + a) * s_n + t;
        for s in 0..n {
            p[idx(s, 0, s.saturating_sub(1))] = 1.0;
            if s == 0 {
                p[idx(s, 1, 0)] = 0.4;
                p[idx(s, 1, 1)] = 0.6;
            } else if s == n - 1 {
                p[idx(s, 1, s)] = 0.6;
                p[idx(s, 1, s - 1)] = 0.4;
            } else {
                p[idx(s, 1, s + 1)] = 0.35;
                p[idx(s, 1, s)] = 0.6;
                p[idx(s, 1, s - 1)] = 0.05;
            }
        }
        r[0] = 0.005;
        r[(n - 1) * a_n + 1] = 1.0;
        let mut init = vec![0.0; n];
        init[0] = 1.0;
        Self {
            n_states: s_n,
            n_actions: a_n,
            horizon,
            p,
            r,
            reward_std,
            init,
        }
    }

    /// `P(· | s, a)`.
    pub fn row(&self, s: usize, a: usize) -> &[f64] {
        let n = self.n_states;
        &self.p[(s * self.n_actions + a) * n..(s * self.n_actions + a + 1) * n]
    }

    /// Optimal values and a greedy optimal policy by backward induction,
    /// `Q_h(s, a) = R(s, a) + Σ_{s'} P(s' | s, a) V_{h+1}(s')`, `V_τ = 0` (ties to the lowest
    /// action index).
    pub fn solve(&self) -> Solution {
        let (n, a_n, tau) = (self.n_states, self.n_actions, self.horizon);
        let mut values = vec![vec![0.0; n]; tau + 1];
        let mut policy = vec![vec![0; n]; tau];
        for h in (0..tau).rev() {
            let (head, tail) = values.split_at_mut(h + 1);
            let next = &tail[0];
            for s in 0..n {
                let mut best = (f64::NEG_INFINITY, 0);
                for a in 0..a_n {
                    let q = self.r[s * a_n + a] + dot(self.row(s, a), next);
                    if q > best.0 {
                        best = (q, a);
                    }
                }
                head[h][s] = best.0;
                policy[h][s] = best.1;
            }
        }
        Solution { values, policy }
    }

    /// Values of a given (time-dependent, deterministic) `policy[h][s]` in this MDP.
    pub fn evaluate(&self, policy: &[Vec<usize>]) -> Solution {
        let (n, a_n, tau) = (self.n_states, self.n_actions, self.horizon);
        let mut values = vec![vec![0.0; n]; tau + 1];
        for h in (0..tau).rev() {
            let (head, tail) = values.split_at_mut(h + 1);
            for s in 0..n {
                let a = policy[h][s];
                head[h][s] = self.r[s * a_n + a] + dot(self.row(s, a), &tail[0]);
            }
        }
        Solution {
            values,
            policy: policy.to_vec(),
        }
    }

    /// Draw an initial state.
    pub fn sample_init(&self, rng: &mut ChaCha8Rng) -> usize {
        categorical(&self.init, rng)
    }

    /// One step: `(reward, next state)`.
    pub fn step(&self, s: usize, a: usize, rng: &mut ChaCha8Rng) -> (f64, usize) {
        let next = categorical(self.row(s, a), rng);
        let noise: f64 = rng.sample(StandardNormal);
        (
            self.r[s * self.n_actions + a] + self.reward_std * noise,
            next,
        )
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Draw an index from the distribution `p`.
pub(crate) fn categorical(p: &[f64], rng: &mut ChaCha8Rng) -> usize {
    let u: f64 = rng.random::<f64>() * p.iter().sum::<f64>();
    let mut acc = 0.0;
    for (i, &x) in p.iter().enumerate() {
        acc += x;
        if u < acc {
            return i;
        }
    }
    p.iter().rposition(|&x| x > 0.0).unwrap_or(0)
}

/// A Dirichlet(`alpha`) draw (normalised Gamma(α_i, 1) draws).
pub(crate) fn dirichlet(alpha: &[f64], rng: &mut ChaCha8Rng) -> Vec<f64> {
    let mut g: Vec<f64> = alpha
        .iter()
        .map(|&a| {
            Gamma::new(a, 1.0)
                .map(|d| d.sample(rng))
                .unwrap_or(0.0)
                .max(f64::MIN_POSITIVE)
        })
        .collect();
    let s: f64 = g.iter().sum();
    g.iter_mut().for_each(|x| *x /= s);
    g
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn river_swim_optimum_swims_right_and_policies_evaluate_consistently() {
        let m = TabularMdp::river_swim(6, 20, 0.0);
        m.validate().unwrap();
        let sol = m.solve();
        assert_eq!(sol.policy[0][0], 1, "swim right at the start");
        let ev = m.evaluate(&sol.policy);
        assert_eq!(ev.values, sol.values);
        let left = vec![vec![0; 6]; 20];
        assert!((m.evaluate(&left).initial_value(&m.init) - 0.1).abs() < 1e-12);
        assert!(sol.initial_value(&m.init) > 0.1);
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        TabularMdp::random(5, 3, 10, 0.1, &mut rng)
            .validate()
            .unwrap();
    }
}
