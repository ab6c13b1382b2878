//! `CartPoleSwingUp-v0` (gprl's own, not a Gymnasium env): a continuous-force cart-pole that
//! starts hanging down and must swing the pole up and balance it, for MPC.
//!
//! - **Dynamics**: exactly [`crate::classic::CartPole`]'s (Barto et al. constants, explicit Euler,
//!   `tau = 0.02` s) with a continuous force `a * force_mag` (`force_mag = 10` N by default) and no
//!   track limit.
//! - **Action space**: `Box(-1, 1, (1,))`.
//! - **Observation space**: `Box(-inf, inf, (5,))`: `x, ẋ, cos θ, sin θ, θ̇` (θ = 0 upright),
//!   float64 (no float32 rounding: this is not a Gymnasium env).
//! - **Rewards**: the smooth reward of the DeepMind Control Suite's `cartpole-swingup`
//!   (`dm_control/suite/cartpole.py`, `_get_reward(sparse=False)`, Tassa et al. 2018), in [0, 1]:
//!   `upright · centered · small_control · small_velocity` with `upright = (cos θ + 1) / 2`,
//!   `centered = (1 + tol(x, margin 2)) / 2`, `small_control = (4 + tolq(a, margin 1)) / 5`,
//!   `small_velocity = (1 + tol(θ̇, margin 5)) / 2`, where `tol` is dm_control's
//!   `rewards.tolerance` with bounds (0, 0), Gaussian sigmoid and value 0.1 at the margin, and
//!   `tolq` the quadratic sigmoid with value 0 at the margin (`1 - a²` for |a| < 1).
//! - **Starting state**: `x, ẋ, θ̇` uniform in (-0.05, 0.05) and `θ = π + U(-0.05, 0.05)` (hanging
//!   down; the CartPole starting distribution shifted by π), from the NumPy stream of the seed.
//! - **Episode end**: no termination; truncation at 500 steps (10 s) in [`crate::make`].
//! - **Arguments**: [`CartPoleSwingUpConfig`]: `force_mag`, the force at `|a| = 1`.
//! - **Version notes**: v0, the only version. The dynamics follow Gymnasium's
//!   `gymnasium/envs/classic_control/cartpole.py`; the reward follows dm_control.

use std::f64::consts::PI;

use crate::classic::cartpole::{cartpole_euler, draw_cartpole};
use crate::classic::{check_angles, check_state, scalar_action, Phase, Seeder};
use crate::core::{Action, Env, Frame, Obs, Space, Step, Vector};
use crate::error::{EnvError, Result};

/// Options of [`CartPoleSwingUp`].
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CartPoleSwingUpConfig {
    /// Force in newtons at `|a| = 1` (default 10.0, CartPole's `force_mag`).
    pub force_mag: f64,
}

impl Default for CartPoleSwingUpConfig {
    fn default() -> Self {
        Self { force_mag: 10.0 }
    }
}

impl CartPoleSwingUpConfig {
    /// `force_mag` must be finite and positive.
    pub fn validate(&self) -> Result<()> {
        if !(self.force_mag.is_finite() && self.force_mag > 0.0) {
            return Err(EnvError::InvalidOption {
                name: "force_mag",
                value: self.force_mag.to_string(),
                why: "must be finite and positive".into(),
            });
        }
        Ok(())
    }
}

/// dm_control's `rewards.tolerance(x, bounds=(0, 0), margin, sigmoid='gaussian', value_at_margin=0.1)`.
fn tolerance_gaussian(x: f64, margin: f64) -> f64 {
    if x == 0.0 {
        return 1.0;
    }
    let d = x.abs() / margin;
    let scale = (-2.0 * 0.1f64.ln()).sqrt();
    (-0.5 * (d * scale).powi(2)).exp()
}

/// dm_control's `rewards.tolerance(x, bounds=(0, 0), margin, sigmoid='quadratic', value_at_margin=0)`.
fn tolerance_quadratic(x: f64, margin: f64) -> f64 {
    if x == 0.0 {
        return 1.0;
    }
    let d = x.abs() / margin;
    if d < 1.0 {
        1.0 - d * d
    } else {
        0.0
    }
}

/// The DeepMind Control Suite's smooth cart-pole swing-up reward (see the module docs).
pub fn swingup_reward(state: [f64; 4], action: f64) -> f64 {
    let [x, _, theta, theta_dot] = state;
    let upright = (theta.cos() + 1.0) / 2.0;
    let centered = (1.0 + tolerance_gaussian(x, 2.0)) / 2.0;
    let small_control = (4.0 + tolerance_quadratic(action, 1.0)) / 5.0;
    let small_velocity = (1.0 + tolerance_gaussian(theta_dot, 5.0)) / 2.0;
    upright * small_control * small_velocity * centered
}

/// A continuous cart-pole swing-up (see the module docs).
#[derive(Clone, Debug)]
pub struct CartPoleSwingUp {
    force_mag: f64,
    state: [f64; 4],
    phase: Phase,
    seeder: Seeder,
}

impl Default for CartPoleSwingUp {
    fn default() -> Self {
        Self {
            force_mag: 10.0,
            state: [0.0, 0.0, PI, 0.0],
            phase: Phase::NeedsReset,
            seeder: Seeder::new(),
        }
    }
}

impl CartPoleSwingUp {
    /// A new env with the given options; call [`Env::reset`] before stepping.
    pub fn new(config: CartPoleSwingUpConfig) -> Result<Self> {
        config.validate()?;
        Ok(Self {
            force_mag: config.force_mag,
            ..Self::default()
        })
    }

    /// Energy pumping far from upright, linear feedback near it (gprl's own, tuned on this env):
    /// for `cos θ > 0.8`, `u = 0.1 (0.5 x + ẋ + 20 θ + 3 θ̇)`; otherwise push against
    /// `sign(θ̇ cos θ)` with strength `min(0.5 |E|, 1)`, `E = (2/3) l² θ̇² + g l (cos θ - 1)` the
    /// pole's energy relative to upright rest (per unit mass, `l = 0.5`), minus `0.1 (x + ẋ)` to
    /// stay near the centre; clipped to [-1, 1]. Swings up and balances, returning about 391-394
    /// over 500 steps from the seeded starting states.
    pub fn heuristic(obs: &[f64]) -> Action {
        let (x, x_dot, c, s, th_dot) = (obs[0], obs[1], obs[2], obs[3], obs[4]);
        let theta = s.atan2(c);
        let u = if c > 0.8 {
            0.1 * (0.5 * x + x_dot + 20.0 * theta + 3.0 * th_dot)
        } else {
            let e = 0.5 * (4.0 / 3.0) * 0.25 * th_dot * th_dot + 9.8 * 0.5 * (c - 1.0);
            let pump = if th_dot * c >= 0.0 { -1.0 } else { 1.0 };
            pump * (-e * 0.5).clamp(-1.0, 1.0) - 0.1 * (x + x_dot)
        };
        Action::Continuous(Vector::from([u.clamp(-1.0, 1.0)]))
    }
}

impl Env for CartPoleSwingUp {
    fn rng_state(&self) -> Option<crate::np_random::RngState> {
        self.seeder.state()
    }
    fn set_rng_state(&mut self, s: &crate::np_random::RngState) -> Result<()> {
        self.seeder.set_state(s)
    }
    fn id(&self) -> &str {
        "CartPoleSwingUp-v0"
    }

    fn reset(&mut self, seed: Option<u64>) -> Result<Obs> {
        let rng = self.seeder.reseed(seed);
        for s in self.state.iter_mut() {
            *s = rng.uniform(-0.05, 0.05);
        }
        self.state[2] += PI;
        self.phase = Phase::Running;
        Ok(self.observe())
    }

    fn step(&mut self, action: &Action) -> Result<Step> {
        crate::classic::check_box1(action, -1.0, 1.0)?;
        self.phase.check()?;
        let a = scalar_action(action);
        self.state = cartpole_euler(self.state, a * self.force_mag);
        if self.state.iter().any(|x| !x.is_finite()) {
            return Err(EnvError::NonFinite {
                what: "CartPoleSwingUp state",
            });
        }
        Ok(Step {
            obs: self.observe(),
            reward: swingup_reward(self.state, a),
            terminated: false,
            truncated: false,
        })
    }

    fn observation_space(&self) -> Space {
        Space::Box {
            low: vec![f64::NEG_INFINITY; 5],
            high: vec![f64::INFINITY; 5],
        }
    }

    fn action_space(&self) -> Space {
        Space::Box {
            low: vec![-1.0],
            high: vec![1.0],
        }
    }

    fn state(&self) -> Vec<f64> {
        self.state.to_vec()
    }

    fn set_state(&mut self, state: &[f64]) -> Result<()> {
        check_state(state, 4)?;
        check_angles(state, &[2])?;
        self.state.copy_from_slice(state);
        self.phase = Phase::Running;
        Ok(())
    }

    fn observe(&self) -> Obs {
        let [x, x_dot, theta, theta_dot] = self.state;
        Vector::from([x, x_dot, theta.cos(), theta.sin(), theta_dot])
    }

    fn render(&self) -> Frame {
        draw_cartpole(self.state)
    }

    fn boxed_clone(&self) -> Box<dyn Env> {
        Box::new(self.clone())
    }

    fn dt(&self) -> f64 {
        0.02
    }

    fn render_fps(&self) -> f64 {
        50.0
    }
}
