//! Transition data sets and the input / target encodings every model shares.
//!
//! Models predict **state differences** `Δ = s' − s` (angle entries wrapped to `(−π, π]`), and
//! black-box models (NLM, GP, ensemble) see their inputs with **angles as `(sin, cos)`**, as
//! PILCO and MC-PILCO feed them: `x = [non-angle states, sin(angles), cos(angles), actions]`.
//! Simulator-based models (SIM2GP, the nominal simulator) take the raw state.

use std::f64::consts::PI;

use serde::{Deserialize, Serialize};

use crate::error::{ModelError, Result};

/// `N` transitions `(s, a, s')`, row-major: `states` and `next` `[N, d_s]`, `actions` `[N, d_a]`.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct Transitions {
    /// State dimension `d_s`.
    pub state_dim: usize,
    /// Action dimension `d_a`.
    pub action_dim: usize,
    /// `[N, d_s]`.
    pub states: Vec<f64>,
    /// `[N, d_a]`.
    pub actions: Vec<f64>,
    /// `[N, d_s]`.
    pub next: Vec<f64>,
}

impl Transitions {
    /// An empty data set for states of `state_dim` and actions of `action_dim` entries.
    pub fn new(state_dim: usize, action_dim: usize) -> Self {
        Self {
            state_dim,
            action_dim,
            ..Self::default()
        }
    }

    /// Number of transitions `N`.
    pub fn len(&self) -> usize {
        self.states.len().checked_div(self.state_dim).unwrap_or(0)
    }

    /// Whether there are no transitions.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Append one transition; errors on a wrong length or a non-finite entry (nothing is added).
    pub fn push(&mut self, s: &[f64], a: &[f64], next: &[f64]) -> Result<()> {
        check_len("state", self.state_dim, s.len())?;
        check_len("action", self.action_dim, a.len())?;
        check_len("next state", self.state_dim, next.len())?;
        check_finite("state", s)?;
        check_finite("action", a)?;
        check_finite("next state", next)?;
        self.states.extend_from_slice(s);
        self.actions.extend_from_slice(a);
        self.next.extend_from_slice(next);
        Ok(())
    }

    /// Append every transition of `other` (same dimensions).
    pub fn extend(&mut self, other: &Transitions) -> Result<()> {
        check_len("state_dim", self.state_dim, other.state_dim)?;
        check_len("action_dim", self.action_dim, other.action_dim)?;
        self.states.extend_from_slice(&other.states);
        self.actions.extend_from_slice(&other.actions);
        self.next.extend_from_slice(&other.next);
        Ok(())
    }

    /// Check shapes and finiteness: every model's `fit` calls this first.
    pub fn validate(&self) -> Result<()> {
        let n = self.len();
        check_len("states [N, d_s]", n * self.state_dim, self.states.len())?;
        check_len("actions [N, d_a]", n * self.action_dim, self.actions.len())?;
        check_len("next states [N, d_s]", n * self.state_dim, self.next.len())?;
        check_finite("states", &self.states)?;
        check_finite("actions", &self.actions)?;
        check_finite("next states", &self.next)?;
        Ok(())
    }

    /// Row `i`: `(s, a, s')`.
    pub fn row(&self, i: usize) -> (&[f64], &[f64], &[f64]) {
        let (ds, da) = (self.state_dim, self.action_dim);
        (
            &self.states[i * ds..(i + 1) * ds],
            &self.actions[i * da..(i + 1) * da],
            &self.next[i * ds..(i + 1) * ds],
        )
    }

    /// The rows `idx`, in that order, as a new data set.
    pub fn select(&self, idx: &[usize]) -> Transitions {
        let mut out = Transitions::new(self.state_dim, self.action_dim);
        for &i in idx {
            let (s, a, n) = self.row(i);
            out.states.extend_from_slice(s);
            out.actions.extend_from_slice(a);
            out.next.extend_from_slice(n);
        }
        out
    }
}

/// Error unless `got == expected`.
pub fn check_len(what: &'static str, expected: usize, got: usize) -> Result<()> {
    if expected == got {
        Ok(())
    } else {
        Err(ModelError::ShapeMismatch {
            what,
            expected,
            got,
        })
    }
}

/// Error at the first non-finite entry of `x`.
pub fn check_finite(what: &'static str, x: &[f64]) -> Result<()> {
    match x.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(index) => Err(ModelError::NonFinite {
            what,
            index,
            value: x[index],
        }),
    }
}

/// Wrap an angle to `(−π, π]`.
pub fn wrap_angle(x: f64) -> f64 {
    let y = (x + PI).rem_euclid(2.0 * PI) - PI;
    if y <= -PI {
        y + 2.0 * PI
    } else {
        y
    }
}

/// How states become model inputs and targets: which state entries are angles.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Encoding {
    /// State dimension `d_s`.
    pub state_dim: usize,
    /// Action dimension `d_a`.
    pub action_dim: usize,
    /// Indices of the state entries that are angles (encoded as `(sin, cos)`, differences
    /// wrapped).
    pub angle_dims: Vec<usize>,
}

impl Encoding {
    /// An encoding; errors if an angle index is out of range or repeated.
    pub fn new(state_dim: usize, action_dim: usize, angle_dims: &[usize]) -> Result<Self> {
        for (i, &d) in angle_dims.iter().enumerate() {
            if d >= state_dim || angle_dims[..i].contains(&d) {
                return Err(ModelError::InvalidConfig {
                    field: "angle_dims",
                    value: format!("{angle_dims:?}"),
                    reason: "indices must be distinct state entries",
                });
            }
        }
        Ok(Self {
            state_dim,
            action_dim,
            angle_dims: angle_dims.to_vec(),
        })
    }

    /// Width of an encoded input: `d_s + #angles + d_a`.
    pub fn input_dim(&self) -> usize {
        self.state_dim + self.angle_dims.len() + self.action_dim
    }

    /// Encode one `(s, a)` into `x` (`input_dim` entries): the non-angle states in order, then
    /// `sin` of each angle, then `cos` of each angle, then the action.
    pub fn encode(&self, s: &[f64], a: &[f64], x: &mut [f64]) {
        let mut j = 0;
        for (i, &v) in s.iter().enumerate() {
            if !self.angle_dims.contains(&i) {
                x[j] = v;
                j += 1;
            }
        }
        for &d in &self.angle_dims {
            x[j] = s[d].sin();
            j += 1;
        }
        for &d in &self.angle_dims {
            x[j] = s[d].cos();
            j += 1;
        }
        x[j..j + a.len()].copy_from_slice(a);
    }

    /// Encode a batch (`states [K, d_s]`, `actions [K, d_a]`) into `[K, input_dim]`.
    pub fn encode_batch(&self, states: &[f64], actions: &[f64]) -> Vec<f64> {
        let (ds, da, dx) = (self.state_dim, self.action_dim, self.input_dim());
        let k = states.len() / ds.max(1);
        let mut x = vec![0.0; k * dx];
        for i in 0..k {
            self.encode(
                &states[i * ds..(i + 1) * ds],
                &actions[i * da..(i + 1) * da],
                &mut x[i * dx..(i + 1) * dx],
            );
        }
        x
    }

    /// The target `Δ = s' − s` of one transition, angle entries wrapped to `(−π, π]`.
    pub fn delta(&self, s: &[f64], next: &[f64], out: &mut [f64]) {
        for i in 0..s.len() {
            let d = next[i] - s[i];
            out[i] = if self.angle_dims.contains(&i) {
                wrap_angle(d)
            } else {
                d
            };
        }
    }

    /// Targets `[N, d_s]` of a data set.
    pub fn deltas(&self, data: &Transitions) -> Vec<f64> {
        let ds = self.state_dim;
        let mut out = vec![0.0; data.next.len()];
        for i in 0..data.len() {
            let (s, _, n) = data.row(i);
            self.delta(s, n, &mut out[i * ds..(i + 1) * ds]);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn encoding_puts_angles_as_sin_cos_and_wraps_differences() {
        let e = Encoding::new(4, 1, &[2]).unwrap();
        assert_eq!(e.input_dim(), 6);
        let mut x = [0.0; 6];
        e.encode(&[1.0, 2.0, PI / 2.0, 3.0], &[0.5], &mut x);
        let want = [1.0, 2.0, 3.0, 1.0, (PI / 2.0).cos(), 0.5];
        for (a, b) in x.iter().zip(want) {
            assert!((a - b).abs() < 1e-15, "{x:?}");
        }
        let mut d = [0.0; 4];
        e.delta(&[0.0, 0.0, 3.1, 0.0], &[1.0, 0.0, -3.1, 0.0], &mut d);
        assert!((d[0] - 1.0).abs() < 1e-15);
        assert!((d[2] - (2.0 * PI - 6.2)).abs() < 1e-12, "{d:?}");
        assert!(Encoding::new(2, 1, &[2]).is_err());
        assert!(Encoding::new(3, 1, &[1, 1]).is_err());
    }

    #[test]
    fn push_refuses_nan_and_wrong_sizes() {
        let mut t = Transitions::new(2, 1);
        assert!(t.push(&[0.0, f64::NAN], &[0.0], &[0.0, 0.0]).is_err());
        assert!(t.push(&[0.0], &[0.0], &[0.0, 0.0]).is_err());
        assert!(t.is_empty());
        t.push(&[0.0, 1.0], &[0.5], &[0.1, 1.1]).unwrap();
        assert_eq!(t.len(), 1);
        t.validate().unwrap();
    }
}
