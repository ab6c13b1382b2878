//! Gymnasium's classic-control environments (`gymnasium/envs/classic_control/*.py`, Gymnasium 1.x),
//! ported expression by expression, a continuous cart-pole swing-up for MPC, and the Quanser
//! Qube-Servo 2 (Furuta pendulum) swing-up.
//!
//! What "faithful" means here, and is tested against fixtures written by `tools/env_fixtures.py`:
//! the same constants, integrator, reward, termination and clipping; observations rounded to
//! float32 where Gymnasium returns float32 arrays; float32 arithmetic where Gymnasium's NumPy code
//! computes in float32 (MountainCarContinuous's state, the float32 action terms of Pendulum); and
//! `reset(Some(seed))` draws the starting state from NumPy's PCG64 stream exactly as
//! `env.reset(seed=seed)` does ([`crate::np_random`]).
//!
//! Differences: stepping after termination is an error ([`crate::EnvError::NeedsReset`]) rather
//! than Gymnasium's warning; `reset(None)` on an env that was never seeded seeds with 0 (Gymnasium
//! would draw OS entropy); Gymnasium's `reset(options=...)` bounds are not offered (use
//! [`crate::Env::set_state`]).

pub mod acrobot;
pub mod cartpole;
pub mod cartpole_swingup;
pub mod continuous_mountain_car;
pub mod mountain_car;
pub mod pendulum;
pub mod qube_swingup;

pub use acrobot::Acrobot;
pub use cartpole::CartPole;
pub use cartpole_swingup::{CartPoleSwingUp, CartPoleSwingUpConfig};
pub use continuous_mountain_car::ContinuousMountainCar;
pub use mountain_car::MountainCar;
pub use pendulum::{Pendulum, PendulumConfig};
pub use qube_swingup::{QubeParams, QubeSwingUp};

use crate::error::{EnvError, Result};
use crate::np_random::{NpRandom, RngState};

/// Round to float32 and back (NumPy's `np.array(..., dtype=np.float32)`).
#[inline]
pub(crate) fn f32r(x: f64) -> f64 {
    x as f32 as f64
}

/// Where an episode stands.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Phase {
    NeedsReset,
    Running,
    Terminated,
}

impl Phase {
    pub(crate) fn check(self) -> Result<()> {
        match self {
            Phase::Running => Ok(()),
            Phase::NeedsReset => Err(EnvError::NeedsReset {
                when: "before reset",
            }),
            Phase::Terminated => Err(EnvError::NeedsReset {
                when: "after the episode terminated",
            }),
        }
    }
}

/// The env's `np_random`: reseeded by `reset(Some(seed))`, continued by `reset(None)`.
#[derive(Clone, Debug)]
pub(crate) struct Seeder {
    rng: Option<NpRandom>,
}

impl Seeder {
    pub(crate) fn new() -> Self {
        Self { rng: None }
    }
    pub(crate) fn reseed(&mut self, seed: Option<u64>) -> &mut NpRandom {
        if let Some(s) = seed {
            self.rng = Some(NpRandom::new(s));
        }
        self.rng.get_or_insert_with(|| NpRandom::new(0))
    }
    /// The generator's state (`None` before the first reset).
    pub(crate) fn state(&self) -> Option<RngState> {
        self.rng.as_ref().map(NpRandom::to_state)
    }
    /// Restore [`state`](Self::state).
    pub(crate) fn set_state(&mut self, s: &RngState) -> Result<()> {
        self.rng = Some(NpRandom::from_state(s)?);
        Ok(())
    }
}

/// Check a state vector's length and finiteness.
pub(crate) fn check_state(state: &[f64], n: usize) -> Result<()> {
    if state.len() != n {
        return Err(EnvError::ShapeMismatch {
            what: "state",
            expected: n,
            got: state.len(),
        });
    }
    if state.iter().any(|x| !x.is_finite()) {
        return Err(EnvError::NonFinite { what: "state" });
    }
    Ok(())
}

/// The largest angle (radians) a state may hold: angles count modulo 2π, and beyond ±1e6 rad an
/// f64 keeps less than 1e-9 rad of it (at 1e300 nothing at all), so a larger one is a typo, not
/// a state.
pub(crate) const MAX_ANGLE: f64 = 1e6;

/// Refuse a state whose angles (`state[i]` for `i` in `angles`) exceed [`MAX_ANGLE`].
pub(crate) fn check_angles(state: &[f64], angles: &[usize]) -> Result<()> {
    for &i in angles {
        if let Some(a) = state.get(i).filter(|a| a.abs() > MAX_ANGLE) {
            return Err(EnvError::InvalidOption {
                name: "state",
                value: format!("{a:e} at index {i}"),
                why: "an angle must lie within ±1e6 rad (it counts modulo 2π; a larger float \
                      has lost its precision)"
                    .into(),
            });
        }
    }
    Ok(())
}

/// The single value of a 1-D continuous action (after the space check).
pub(crate) fn scalar_action(a: &crate::Action) -> f64 {
    match a {
        crate::Action::Continuous(v) => v[0],
        crate::Action::Discrete(i) => *i as f64,
    }
}

/// The index of a discrete action (after the space check).
pub(crate) fn discrete_action(a: &crate::Action) -> usize {
    match a {
        crate::Action::Discrete(i) => *i,
        crate::Action::Continuous(v) => v[0] as usize,
    }
}

/// Gymnasium's `Box(low, high, dtype=float32)`: the bounds as float32 values.
pub(crate) fn box_f32(low: &[f64], high: &[f64]) -> crate::Space {
    crate::Space::Box {
        low: low.iter().map(|&x| f32r(x)).collect(),
        high: high.iter().map(|&x| f32r(x)).collect(),
    }
}

/// Fast membership check of a `Discrete(n)` action (no allocation); the error names the space.
#[inline]
pub(crate) fn check_discrete(a: &crate::Action, n: usize) -> Result<()> {
    match a {
        crate::Action::Discrete(i) if *i < n => Ok(()),
        _ => crate::Space::Discrete { n }.check(a),
    }
}

/// Fast membership check of a 1-D `Box(low, high)` action (no allocation on success).
#[inline]
pub(crate) fn check_box1(a: &crate::Action, low: f64, high: f64) -> Result<()> {
    match a {
        crate::Action::Continuous(v)
            if v.len() == 1 && v[0].is_finite() && v[0] >= low && v[0] <= high =>
        {
            Ok(())
        }
        _ => crate::Space::Box {
            low: vec![low],
            high: vec![high],
        }
        .check(a),
    }
}
