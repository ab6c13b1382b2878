//! A finite MDP as dense arrays: rewards `[S, A]`, transitions `[S, A, S]` and an initial-state
//! distribution `[S]`, all row-major `Vec<f64>` (the notebook's `jnp` arrays, one for one).
//!
//! The hot loops (soft policy iteration, stationary distributions, gradients) go through the
//! non-zero successors of each state-action pair, in ascending order, so they add the same terms
//! in the same order as a dense sum over `s'` (a zero term changes no sum) at a fraction of the
//! cost: a grid world has one or two successors per pair.

use crate::error::{ImitationError, Result};

/// How far from 1 a probability row may sum (the notebook normalises its rows by division, so
/// they sum to 1 up to rounding).
const ROW_TOLERANCE: f64 = 1e-9;

/// A finite discounted MDP: `S` states, `A` actions, discount `γ`, reward `r(s, a)`, transition
/// `P(s' | s, a)` and initial distribution `μ(s)`.
#[derive(Clone, Debug)]
pub struct Mdp {
    n_states: usize,
    n_actions: usize,
    gamma: f64,
    reward: Vec<f64>,
    transition: Vec<f64>,
    initial: Vec<f64>,
    /// Non-zero `(s', P(s' | s, a))` of each pair `s · A + a`, `s'` ascending.
    successors: Vec<Vec<(usize, f64)>>,
}

/// Check that `rows` consecutive chunks of `len` values are probability distributions.
pub(crate) fn check_rows(what: &'static str, values: &[f64], len: usize) -> Result<()> {
    for (row, chunk) in values.chunks(len).enumerate() {
        let valid = chunk.iter().all(|p| p.is_finite() && *p >= 0.0);
        let sum: f64 = chunk.iter().sum();
        if !valid || (sum - 1.0).abs() > ROW_TOLERANCE {
            return Err(ImitationError::NotADistribution {
                what,
                row,
                sum: if valid { sum } else { f64::NAN },
            });
        }
    }
    Ok(())
}

/// `Ok` when `values` has `expected` entries.
pub(crate) fn check_len(what: &'static str, values: &[f64], expected: usize) -> Result<()> {
    if values.len() == expected {
        Ok(())
    } else {
        Err(ImitationError::ShapeMismatch {
            what,
            expected,
            got: values.len(),
        })
    }
}

impl Mdp {
    /// An MDP from its arrays, checked: the lengths match `S` and `A`, every transition row and
    /// the initial distribution are probability distributions, `γ ∈ [0, 1)` and the rewards are
    /// finite.
    pub fn new(
        n_states: usize,
        n_actions: usize,
        gamma: f64,
        reward: Vec<f64>,
        transition: Vec<f64>,
        initial: Vec<f64>,
    ) -> Result<Self> {
        if n_states == 0 || n_actions == 0 {
            return Err(ImitationError::InvalidConfig {
                field: "states × actions",
                value: format!("{n_states} × {n_actions}"),
                reason: "needs at least one state and one action",
            });
        }
        if !(0.0..1.0).contains(&gamma) {
            return Err(ImitationError::InvalidConfig {
                field: "gamma",
                value: gamma.to_string(),
                reason: "must be in [0, 1)",
            });
        }
        let pairs = n_states * n_actions;
        check_len("reward [S, A]", &reward, pairs)?;
        check_len("transition [S, A, S]", &transition, pairs * n_states)?;
        check_len("initial [S]", &initial, n_states)?;
        if let Some(i) = reward.iter().position(|r| !r.is_finite()) {
            return Err(ImitationError::InvalidConfig {
                field: "reward",
                value: format!("{} at pair {i}", reward[i]),
                reason: "rewards must be finite",
            });
        }
        check_rows("transition", &transition, n_states)?;
        check_rows("initial", &initial, n_states)?;
        let successors = transition
            .chunks(n_states)
            .map(|row| {
                row.iter()
                    .enumerate()
                    .filter(|(_, p)| **p != 0.0)
                    .map(|(s, p)| (s, *p))
                    .collect()
            })
            .collect();
        Ok(Self {
            n_states,
            n_actions,
            gamma,
            reward,
            transition,
            initial,
            successors,
        })
    }

    /// The same MDP with other transition dynamics (the windy evaluation of a policy learned on
    /// the nominal dynamics).
    pub fn with_transition(&self, transition: Vec<f64>) -> Result<Self> {
        Self::new(
            self.n_states,
            self.n_actions,
            self.gamma,
            self.reward.clone(),
            transition,
            self.initial.clone(),
        )
    }

    /// Number of states `S`.
    pub fn n_states(&self) -> usize {
        self.n_states
    }

    /// Number of actions `A`.
    pub fn n_actions(&self) -> usize {
        self.n_actions
    }

    /// Number of state-action pairs `S · A` (the length of a policy, a reward or a Q table).
    pub fn n_pairs(&self) -> usize {
        self.n_states * self.n_actions
    }

    /// The discount `γ`.
    pub fn gamma(&self) -> f64 {
        self.gamma
    }

    /// The true reward `r(s, a)`, `[S, A]`.
    pub fn reward(&self) -> &[f64] {
        &self.reward
    }

    /// The transitions `P(s' | s, a)`, `[S, A, S]`.
    pub fn transition(&self) -> &[f64] {
        &self.transition
    }

    /// The initial-state distribution `μ(s)`, `[S]`.
    pub fn initial(&self) -> &[f64] {
        &self.initial
    }

    /// The non-zero successors `(s', P(s' | s, a))` of the pair `s · A + a`, `s'` ascending.
    pub fn successors(&self, pair: usize) -> &[(usize, f64)] {
        &self.successors[pair]
    }

    /// `Σ_s' P(s' | s, a) v(s')` for every pair, `[S, A]` (the notebook's
    /// `jnp.sum(transition * jnp.tile(v, (d_state, d_action, 1)), 2)`).
    pub fn expected_next(&self, v: &[f64]) -> Vec<f64> {
        debug_assert_eq!(v.len(), self.n_states);
        self.successors
            .iter()
            .map(|succ| succ.iter().map(|&(s, p)| p * v[s]).sum())
            .collect()
    }

    /// `Σ_{s, a} c(s, a) P(s' | s, a)` for every `s'`, `[S]`: the transpose of
    /// [`Mdp::expected_next`] (the push-forward of a state-action measure).
    pub fn push_forward(&self, c: &[f64]) -> Vec<f64> {
        debug_assert_eq!(c.len(), self.n_pairs());
        let mut out = vec![0.0; self.n_states];
        for (succ, &w) in self.successors.iter().zip(c) {
            if w != 0.0 {
                for &(s, p) in succ {
                    out[s] += w * p;
                }
            }
        }
        out
    }

    /// `Σ_s μ(s) v(s)`.
    pub fn initial_mean(&self, v: &[f64]) -> f64 {
        self.initial.iter().zip(v).map(|(m, x)| m * x).sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_arrays_are_refused() {
        let ok = Mdp::new(1, 1, 0.9, vec![0.0], vec![1.0], vec![1.0]);
        assert!(ok.is_ok());
        assert!(matches!(
            Mdp::new(1, 1, 0.9, vec![0.0, 1.0], vec![1.0], vec![1.0]),
            Err(ImitationError::ShapeMismatch { .. })
        ));
        assert!(matches!(
            Mdp::new(
                2,
                1,
                0.9,
                vec![0.0; 2],
                vec![0.5, 0.6, 1.0, 0.0],
                vec![1.0, 0.0]
            ),
            Err(ImitationError::NotADistribution { row: 0, .. })
        ));
        assert!(matches!(
            Mdp::new(1, 1, 1.0, vec![0.0], vec![1.0], vec![1.0]),
            Err(ImitationError::InvalidConfig { field: "gamma", .. })
        ));
        assert!(Mdp::new(1, 1, 0.5, vec![f64::NAN], vec![1.0], vec![1.0]).is_err());
    }

    #[test]
    fn push_forward_is_the_transpose_of_expected_next() {
        // <c, P v> = <Pᵀ c, v> on a 2-state, 2-action MDP.
        let p = vec![0.2, 0.8, 1.0, 0.0, 0.5, 0.5, 0.0, 1.0];
        let mdp = Mdp::new(2, 2, 0.9, vec![0.0; 4], p, vec![1.0, 0.0]).unwrap();
        let v = [1.5, -2.0];
        let c = [0.1, 0.7, -0.3, 2.0];
        let lhs: f64 = mdp
            .expected_next(&v)
            .iter()
            .zip(&c)
            .map(|(a, b)| a * b)
            .sum();
        let rhs: f64 = mdp
            .push_forward(&c)
            .iter()
            .zip(&v)
            .map(|(a, b)| a * b)
            .sum();
        assert!((lhs - rhs).abs() < 1e-12, "{lhs} vs {rhs}");
    }
}
