//! The torque-limited pendulum of Gymnasium's `Pendulum-v1`
//! (`gymnasium/envs/classic_control/pendulum.py`) with physical parameters
//! `θ = (mass m, length l, damping b, torque gain k)`.
//!
//! State `(φ, φ̇)` (raw angle, `φ = 0` upright, positive counter-clockwise as Gymnasium), action
//! the torque `u ∈ [−2, 2]` N·m (clipped, as Gymnasium clips it). A uniform rod pivoted at one
//! end (inertia `m l²/3`) under gravity `g = 10`:
//!
//! `φ̈ = 3 g / (2 l) · sin φ + 3 / (m l²) · (k u − b φ̇ − τ_c(φ̇))`,
//!
//! integrated as Gymnasium does, one **semi-implicit (symplectic) Euler** step per control step
//! (`dt = 0.05` s): `φ̇' = clip(φ̇ + φ̈ dt, ±8)`, `φ' = φ + φ̇' dt`. Semi-implicit Euler because it
//! is Gymnasium's integrator: at the nominal `θ = (1, 1, 0, 1)` a step is Gymnasium's step
//! (in f64: Gymnasium computes the `3/(m l²) u` term in float32). The viscous term is the
//! physical torque `−b φ̇` divided by the rod's inertia `m l²/3`. `τ_c(φ̇) = F_c tanh(φ̇/ε)` is a
//! Coulomb friction torque, zero in the simulator the agent gets (`F_c = 0`); the
//! [`crate::sim::Plant`] switches it on.

use crate::error::Result;
use crate::sim::{eval_jacobians, eval_step, PlantEquations, Scalar, Simulator};

/// Gravitational acceleration (Gymnasium's default `g = 10`).
pub const G: f64 = 10.0;
/// Seconds per step (Gymnasium's `dt`).
pub const DT: f64 = 0.05;
/// Largest torque (Gymnasium's `max_torque`).
pub const MAX_TORQUE: f64 = 2.0;
/// Angular speed clip (Gymnasium's `max_speed`).
pub const MAX_SPEED: f64 = 8.0;

/// The pendulum simulator (see the module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct Pendulum {
    params: [f64; 4],
    coulomb: f64,
    coulomb_eps: f64,
}

impl Default for Pendulum {
    fn default() -> Self {
        Self::new()
    }
}

impl Pendulum {
    /// Names of `θ`.
    pub const PARAM_NAMES: [&'static str; 4] = ["mass", "length", "damping", "torque_gain"];
    /// Gymnasium's values: `m = 1` kg, `l = 1` m, `b = 0` N·m·s/rad, `k = 1`.
    pub const NOMINAL: [f64; 4] = [1.0, 1.0, 0.0, 1.0];

    /// The simulator at Gymnasium's parameters [`Pendulum::NOMINAL`].
    pub fn new() -> Self {
        Self::with_params(Self::NOMINAL)
    }

    /// The simulator with its own `θ` set to `params` (what [`Simulator::params`] returns).
    pub fn with_params(params: [f64; 4]) -> Self {
        Self {
            params,
            coulomb: 0.0,
            coulomb_eps: 0.1,
        }
    }

    /// Add the Coulomb friction torque `f_c tanh(φ̇ / ε)` (N·m) at the pivot: an effect outside
    /// `θ`, used by [`crate::sim::Plant`] for the "real" system.
    pub fn with_coulomb_friction(mut self, f_c: f64, eps: f64) -> Self {
        self.coulomb = f_c;
        self.coulomb_eps = eps;
        self
    }

    /// The Coulomb friction `(f_c, ε)`.
    pub fn coulomb_friction(&self) -> (f64, f64) {
        (self.coulomb, self.coulomb_eps)
    }

    /// Total mechanical energy `m l²/6 · φ̇² + m g l/2 · cos φ` (J) at parameters `theta`.
    pub fn energy(theta: &[f64], s: &[f64]) -> f64 {
        let (m, l) = (theta[0], theta[1]);
        m * l * l / 6.0 * s[1] * s[1] + m * G * l / 2.0 * s[0].cos()
    }
}

impl PlantEquations for Pendulum {
    const DS: usize = 2;
    const DA: usize = 1;
    const DP: usize = 4;

    fn next_state<T: Scalar>(&self, theta: &[T], s: &[T], a: &[T], next: &mut [T]) {
        let (m, l, b, k) = (theta[0], theta[1], theta[2], theta[3]);
        let (th, thdot) = (s[0], s[1]);
        let u = a[0].clamp_value(-MAX_TORQUE, MAX_TORQUE);
        let mut tau = k * u - b * thdot;
        if self.coulomb != 0.0 {
            tau -= (thdot.scale(1.0 / self.coulomb_eps))
                .tanh()
                .scale(self.coulomb);
        }
        let acc = T::cst(3.0 * G) / (l.scale(2.0)) * th.sin() + T::cst(3.0) / (m * l * l) * tau;
        let newthdot = (thdot + acc.scale(DT)).clamp_value(-MAX_SPEED, MAX_SPEED);
        next[0] = th + newthdot.scale(DT);
        next[1] = newthdot;
    }
}

impl Simulator for Pendulum {
    fn name(&self) -> &'static str {
        "pendulum"
    }
    fn state_dim(&self) -> usize {
        2
    }
    fn action_dim(&self) -> usize {
        1
    }
    fn dt(&self) -> f64 {
        DT
    }
    fn param_names(&self) -> &[&'static str] {
        &Self::PARAM_NAMES
    }
    fn params(&self) -> &[f64] {
        &self.params
    }
    fn angle_dims(&self) -> &[usize] {
        &[0]
    }
    fn action_bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (vec![-MAX_TORQUE], vec![MAX_TORQUE])
    }
    fn step(&self, theta: &[f64], s: &[f64], a: &[f64], next: &mut [f64]) -> Result<()> {
        eval_step(self, theta, s, a, next)
    }
    fn step_jacobians(
        &self,
        theta: &[f64],
        s: &[f64],
        a: &[f64],
        next: &mut [f64],
        d_theta: &mut [f64],
        d_state: &mut [f64],
        d_action: &mut [f64],
    ) -> Result<()> {
        eval_jacobians(self, theta, s, a, next, d_theta, d_state, d_action)
    }
}
