//! The environment API: Gymnasium's `reset` / `step` semantics in Rust.
//!
//! Observations and actions are small inline vectors ([`Vector`], capacity [`MAX_DIM`]) so that a
//! step never allocates. Truncation (a time limit) is never termination: value targets bootstrap
//! on truncation. Time limits are applied by [`crate::TimeLimit`], as Gymnasium's registry does.

use crate::error::{EnvError, Result};
use crate::np_random::RngState;

/// Largest observation / action dimension of any built-in environment.
pub const MAX_DIM: usize = 8;

/// Fixed-capacity inline vector of f64 (length <= [`MAX_DIM`]); derefs to `[f64]`.
#[derive(Clone, Copy, PartialEq, Default)]
pub struct Vector {
    data: [f64; MAX_DIM],
    len: usize,
}

impl Vector {
    /// Copy from a slice; errors if longer than [`MAX_DIM`].
    pub fn from_slice(v: &[f64]) -> Result<Self> {
        if v.len() > MAX_DIM {
            return Err(EnvError::ShapeMismatch {
                what: "vector",
                expected: MAX_DIM,
                got: v.len(),
            });
        }
        let mut data = [0.0; MAX_DIM];
        data[..v.len()].copy_from_slice(v);
        Ok(Self { data, len: v.len() })
    }
    /// A zero vector of length `len` (panics only if `len > MAX_DIM`, a programming error).
    pub fn zeros(len: usize) -> Self {
        assert!(len <= MAX_DIM);
        Self {
            data: [0.0; MAX_DIM],
            len,
        }
    }
    /// As a Vec.
    pub fn to_vec(&self) -> Vec<f64> {
        self.data[..self.len].to_vec()
    }
}

impl std::ops::Deref for Vector {
    type Target = [f64];
    fn deref(&self) -> &[f64] {
        &self.data[..self.len]
    }
}
impl std::ops::DerefMut for Vector {
    fn deref_mut(&mut self) -> &mut [f64] {
        &mut self.data[..self.len]
    }
}
impl std::fmt::Debug for Vector {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_list().entries(self.iter()).finish()
    }
}
impl<const N: usize> From<[f64; N]> for Vector {
    fn from(a: [f64; N]) -> Self {
        Self::from_slice(&a).expect("array longer than MAX_DIM")
    }
}

/// An observation.
pub type Obs = Vector;

/// An action: an index for `Discrete` spaces, a vector for `Box` spaces.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Action {
    /// Index in `0..n`.
    Discrete(usize),
    /// Point in a box.
    Continuous(Vector),
}

/// Gymnasium's `Discrete(n)` and `Box(low, high)` spaces.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "type", rename_all = "lowercase")]
pub enum Space {
    /// `{0, ..., n-1}`.
    Discrete {
        /// Number of actions.
        n: usize,
    },
    /// Elementwise bounds (may be infinite).
    Box {
        /// Lower bound per dimension.
        low: Vec<f64>,
        /// Upper bound per dimension (same length as `low`).
        high: Vec<f64>,
    },
}

impl Space {
    /// Dimension of a vector in this space (1 for Discrete).
    pub fn dim(&self) -> usize {
        match self {
            Space::Discrete { .. } => 1,
            Space::Box { low, .. } => low.len(),
        }
    }
    /// Whether `a` lies in this space (the typed check `step` performs).
    pub fn contains(&self, a: &Action) -> bool {
        match (self, a) {
            (Space::Discrete { n }, Action::Discrete(i)) => i < n,
            (Space::Box { low, high }, Action::Continuous(v)) => {
                v.len() == low.len()
                    && v.iter()
                        .zip(low.iter().zip(high))
                        .all(|(x, (l, h))| x.is_finite() && *x >= *l && *x <= *h)
            }
            _ => false,
        }
    }
}

impl Space {
    /// A uniformly random action (Gymnasium's `space.sample()` distribution, not its stream):
    /// `Discrete(n)` uniform over `0..n`; a `Box` dimension uniform on `[low, high]` when bounded,
    /// `low + Exp(1)` / `high - Exp(1)` when bounded on one side, `N(0, 1)` when unbounded.
    pub fn sample<R: rand::Rng + ?Sized>(&self, rng: &mut R) -> Action {
        match self {
            Space::Discrete { n } => Action::Discrete(rng.random_range(0..(*n).max(1))),
            Space::Box { low, high } => {
                let mut v = Vector::zeros(low.len().min(MAX_DIM));
                for (i, x) in v.iter_mut().enumerate() {
                    let (l, h) = (low[i], high[i]);
                    *x = match (l.is_finite(), h.is_finite()) {
                        (true, true) => l + (h - l) * rng.random::<f64>(),
                        (true, false) => l - (1.0 - rng.random::<f64>()).ln(),
                        (false, true) => h + (1.0 - rng.random::<f64>()).ln(),
                        (false, false) => {
                            // Box-Muller
                            let u1 = 1.0 - rng.random::<f64>();
                            let u2 = rng.random::<f64>();
                            (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
                        }
                    };
                }
                Action::Continuous(v)
            }
        }
    }

    /// Check that `a` lies in this space; [`EnvError::InvalidAction`] otherwise.
    pub fn check(&self, a: &Action) -> Result<()> {
        if self.contains(a) {
            Ok(())
        } else {
            Err(EnvError::InvalidAction {
                action: format!("{a:?}"),
                space: format!("{self:?}"),
            })
        }
    }

    /// Build an action of this space from plain numbers (a CLI's `--actions 0,1,1` or
    /// `--actions 0.5,-0.2`): one integer for `Discrete`, `dim` numbers for a `Box`. Checks
    /// membership. Errors: wrong count, a non-integer for `Discrete`, or out of the space.
    pub fn action_from_values(&self, values: &[f64]) -> Result<Action> {
        let a = match self {
            Space::Discrete { .. } => {
                if values.len() != 1 {
                    return Err(EnvError::ShapeMismatch {
                        what: "discrete action",
                        expected: 1,
                        got: values.len(),
                    });
                }
                let x = values[0];
                if !(x.is_finite() && x >= 0.0 && x.fract() == 0.0 && x < usize::MAX as f64) {
                    return Err(EnvError::InvalidAction {
                        action: x.to_string(),
                        space: format!("{self:?}"),
                    });
                }
                Action::Discrete(x as usize)
            }
            Space::Box { low, .. } => {
                if values.len() != low.len() {
                    return Err(EnvError::ShapeMismatch {
                        what: "continuous action",
                        expected: low.len(),
                        got: values.len(),
                    });
                }
                if values.iter().any(|x| !x.is_finite()) {
                    return Err(EnvError::NonFinite { what: "action" });
                }
                Action::Continuous(Vector::from_slice(values)?)
            }
        };
        self.check(&a)?;
        Ok(a)
    }

    /// Split a flat list of numbers into a sequence of actions of this space (`dim` numbers per
    /// action), checking each; see [`Space::action_from_values`].
    pub fn actions_from_values(&self, values: &[f64]) -> Result<Vec<Action>> {
        let d = self.dim().max(1);
        if values.len() % d != 0 {
            return Err(EnvError::ShapeMismatch {
                what: "action list (a multiple of the action dimension)",
                expected: d,
                got: values.len(),
            });
        }
        values
            .chunks(d)
            .map(|c| self.action_from_values(c))
            .collect()
    }
}

impl Action {
    /// The action as plain numbers: `[i]` for `Discrete(i)`, the vector for `Continuous`.
    pub fn to_vec(&self) -> Vec<f64> {
        match self {
            Action::Discrete(i) => vec![*i as f64],
            Action::Continuous(v) => v.to_vec(),
        }
    }
}

/// Serialised as an integer (`Discrete`) or a list of numbers (`Continuous`).
impl serde::Serialize for Action {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        match self {
            Action::Discrete(i) => s.serialize_u64(*i as u64),
            Action::Continuous(v) => v.serialize(s),
        }
    }
}

/// Serialised as a list of numbers.
impl serde::Serialize for Vector {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        use serde::ser::SerializeSeq;
        let mut seq = s.serialize_seq(Some(self.len()))?;
        for x in self.iter() {
            seq.serialize_element(x)?;
        }
        seq.end()
    }
}

/// What one step returns (Gymnasium's `(obs, reward, terminated, truncated, info)` without info).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Step {
    /// Next observation.
    pub obs: Obs,
    /// Reward for this transition.
    pub reward: f64,
    /// The MDP reached a terminal state (no bootstrapping).
    pub terminated: bool,
    /// The episode was cut (time limit); bootstrap from `obs`.
    pub truncated: bool,
}

/// An RGB frame, row-major, 3 bytes per pixel.
#[derive(Clone, Debug)]
pub struct Frame {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `width * height * 3` bytes.
    pub rgb: Vec<u8>,
}

/// A Gymnasium-style environment. `Clone` through [`Env::boxed_clone`] is the snapshot: a clone
/// holds the full state (RNG included), so planners can roll out copies and restore by cloning back.
pub trait Env: Send {
    /// Registered name, e.g. `"CartPole-v1"`.
    fn id(&self) -> &str;
    /// Start a new episode. `Some(seed)` reseeds the env's RNG (Gymnasium: `reset(seed=...)`),
    /// `None` continues the current RNG stream.
    fn reset(&mut self, seed: Option<u64>) -> Result<Obs>;
    /// Advance one step. Errors on an action outside the action space or a step after the end.
    fn step(&mut self, action: &Action) -> Result<Step>;
    /// Observation space.
    fn observation_space(&self) -> Space;
    /// Action space.
    fn action_space(&self) -> Space;
    /// The full physical state (what `set_state` takes), e.g. CartPole `[x, x_dot, theta, theta_dot]`.
    fn state(&self) -> Vec<f64>;
    /// Set the physical state explicitly (after a reset); errors on a wrong length.
    fn set_state(&mut self, state: &[f64]) -> Result<()>;
    /// The observation of the current state.
    fn observe(&self) -> Obs;
    /// Draw the current state.
    fn render(&self) -> Frame;
    /// Snapshot: a full copy.
    fn boxed_clone(&self) -> Box<dyn Env>;
    /// Seconds per step (for MPC time kernels and smoothness measures); 0.02 for CartPole, etc.
    fn dt(&self) -> f64;
    /// Frames per second for an animation (Gymnasium's `metadata["render_fps"]`).
    fn render_fps(&self) -> f64 {
        (1.0 / self.dt()).round().max(1.0)
    }
    /// The episode step limit of a [`crate::TimeLimit`] wrapper, `None` for a bare env.
    fn max_episode_steps(&self) -> Option<usize> {
        None
    }
    /// The random-number state `reset(None)` continues from (Gymnasium's `np_random`), so that a
    /// training run checkpointed between episodes resumes bit for bit; `None` before the first
    /// reset, or for an env without one.
    fn rng_state(&self) -> Option<RngState> {
        None
    }
    /// Restore what [`rng_state`](Env::rng_state) saved. An env without an RNG refuses.
    fn set_rng_state(&mut self, _state: &RngState) -> Result<()> {
        Err(EnvError::InvalidOption {
            name: "rng_state",
            value: self.id().to_string(),
            why: "this environment has no random-number state to restore".into(),
        })
    }
}

impl Clone for Box<dyn Env> {
    fn clone(&self) -> Self {
        self.boxed_clone()
    }
}
