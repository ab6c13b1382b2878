//! The environment API: Gymnasium's `reset` / `step` semantics in Rust.
//!
//! Observations and actions are small inline vectors ([`Vector`], capacity [`MAX_DIM`]) so that a
//! step never allocates. Truncation (a time limit) is never termination: value targets bootstrap
//! on truncation. Time limits are applied by [`crate::TimeLimit`], as Gymnasium's registry does.

use crate::error::{EnvError, Result};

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
            return Err(EnvError::ShapeMismatch { what: "vector", expected: MAX_DIM, got: v.len() });
        }
        let mut data = [0.0; MAX_DIM];
        data[..v.len()].copy_from_slice(v);
        Ok(Self { data, len: v.len() })
    }
    /// A zero vector of length `len` (panics only if `len > MAX_DIM`, a programming error).
    pub fn zeros(len: usize) -> Self {
        assert!(len <= MAX_DIM);
        Self { data: [0.0; MAX_DIM], len }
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
    Discrete { n: usize },
    /// Elementwise bounds (may be infinite).
    Box { low: Vec<f64>, high: Vec<f64> },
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
                    && v.iter().zip(low.iter().zip(high)).all(|(x, (l, h))| x.is_finite() && *x >= *l && *x <= *h)
            }
            _ => false,
        }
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
}

impl Clone for Box<dyn Env> {
    fn clone(&self) -> Self {
        self.boxed_clone()
    }
}
