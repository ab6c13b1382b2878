//! The cart-pole with physical parameters `θ = (cart mass m_c, pole mass m_p, pole length l,
//! cart friction b)`, in two configurations: Barto, Sutton & Anderson's constants as gprl's
//! `CartPoleSwingUp-v0` ([`CartPole::barto`]) and the plant of MC-PILCO ([`CartPole::mc_pilco`];
//! Amadio, Dalla Libera, Antonello, Nikovski, Carli & Romeres, "Model-Based Policy Search Using
//! Monte Carlo Gradient Estimation With Real Systems Application", IEEE T-RO 2022).
//!
//! State `(x, ẋ, φ, φ̇)`: cart position (m), velocity, pole angle (raw, **`φ = 0` upright**,
//! positive when the tip moves towards `+x`, as Gymnasium's `CartPole-v1`; hanging down is
//! `φ = π`), angular velocity. The pole is a uniform rod of full length `l` (centre of mass at
//! `l/2`, inertia `m_p l²/3` about the pivot); the force on the cart is
//! `F = F_u − b ẋ − F_c tanh(ẋ/ε)` (`F_c = 0` in the simulator; [`crate::sim::Plant`] adds
//! Coulomb friction). Gymnasium's equations (`gymnasium/envs/classic_control/cartpole.py`,
//! after Florian, "Correct equations for the dynamics of the cart-pole system", 2007) with
//! `h = l/2`, `M = m_c + m_p`:
//!
//! `t = (F + m_p h φ̇² sin φ) / M`,
//! `φ̈ = (g sin φ − cos φ · t) / (h (4/3 − m_p cos² φ / M))`,
//! `ẍ = t − m_p h φ̈ cos φ / M`,
//!
//! equivalently PILCO's `dynamics_cp.m` (Deisenroth & Rasmussen 2011) with the angle shifted by
//! π and mirrored. `g = 9.8` (Gymnasium's) for Barto's configuration, `9.81` for MC-PILCO's.

use crate::error::Result;
use crate::sim::{
    euler_step, eval_jacobians, eval_step, rk4_step, PlantEquations, Scalar, Simulator,
};

/// Integration scheme of a [`CartPole`] (per substep).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Integrator {
    /// Explicit Euler (Gymnasium's `kinematics_integrator = "euler"`).
    Euler,
    /// Classical fourth-order Runge–Kutta.
    Rk4,
}

/// A cart-pole configuration: everything that is not in `θ`.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CartPoleConfig {
    /// Seconds per control step (the force is held for `dt`: zero-order hold).
    pub dt: f64,
    /// Integrator substeps per control step.
    pub substeps: usize,
    /// The integrator.
    pub integrator: Integrator,
    /// The action box is `[−u_max, u_max]` (the action is clipped to it).
    pub u_max: f64,
    /// Newtons per unit of action.
    pub force_per_unit: f64,
    /// Gravitational acceleration (m/s²).
    pub g: f64,
}

/// The cart-pole simulator (see the module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct CartPole {
    config: CartPoleConfig,
    params: [f64; 4],
    coulomb: f64,
    coulomb_eps: f64,
}

impl CartPole {
    /// Names of `θ`.
    pub const PARAM_NAMES: [&'static str; 4] =
        ["cart_mass", "pole_mass", "pole_length", "cart_friction"];
    /// Barto et al.'s constants (Gymnasium's `CartPole-v1`): `m_c = 1` kg, `m_p = 0.1` kg, full
    /// pole length `l = 1` m (Gymnasium's `length = 0.5` is half of it), no friction.
    pub const BARTO: [f64; 4] = [1.0, 0.1, 1.0, 0.0];
    /// MC-PILCO's simulated cart-pole: `m_c = 0.5` kg, `m_p = 0.5` kg, `l = 0.5` m,
    /// `b = 0.1` N·s/m.
    pub const MC_PILCO: [f64; 4] = [0.5, 0.5, 0.5, 0.1];

    /// gprl's `CartPoleSwingUp-v0` (`crates/envs/src/classic/cartpole_swingup.rs`): Barto's
    /// constants, `g = 9.8`, `dt = 0.02` s, one explicit-Euler step per control step (the env's
    /// integrator, so that a step equals the env's step), action `a ∈ [−1, 1]`, force `10 a` N.
    pub fn barto() -> Self {
        Self::new(
            CartPoleConfig {
                dt: 0.02,
                substeps: 1,
                integrator: Integrator::Euler,
                u_max: 1.0,
                force_per_unit: 10.0,
                g: 9.8,
            },
            Self::BARTO,
        )
    }

    /// MC-PILCO's plant: `dt = 0.05` s, force `u ∈ [−10, 10]` N held over the step, `g = 9.81`,
    /// integrated by **RK4 with 10 substeps** (5 ms; MC-PILCO integrates the ODE with an
    /// adaptive solver, and RK4 at 5 ms agrees with it far below the noise level while keeping
    /// the step a fixed, differentiable sequence of operations).
    pub fn mc_pilco() -> Self {
        Self::new(
            CartPoleConfig {
                dt: 0.05,
                substeps: 10,
                integrator: Integrator::Rk4,
                u_max: 10.0,
                force_per_unit: 1.0,
                g: 9.81,
            },
            Self::MC_PILCO,
        )
    }

    /// A cart-pole with `config` and its own `θ = params`.
    pub fn new(config: CartPoleConfig, params: [f64; 4]) -> Self {
        Self {
            config,
            params,
            coulomb: 0.0,
            coulomb_eps: 0.05,
        }
    }

    /// The same configuration with its own `θ` set to `params`.
    pub fn with_params(mut self, params: [f64; 4]) -> Self {
        self.params = params;
        self
    }

    /// Add Coulomb friction `F_c tanh(ẋ / ε)` (N) on the cart: an effect outside `θ`, used by
    /// [`crate::sim::Plant`] for the "real" system.
    pub fn with_coulomb_friction(mut self, f_c: f64, eps: f64) -> Self {
        self.coulomb = f_c;
        self.coulomb_eps = eps;
        self
    }

    /// The Coulomb friction `(F_c, ε)`.
    pub fn coulomb_friction(&self) -> (f64, f64) {
        (self.coulomb, self.coulomb_eps)
    }

    /// The configuration.
    pub fn config(&self) -> &CartPoleConfig {
        &self.config
    }

    /// Total mechanical energy (J) at parameters `theta`:
    /// `½ M ẋ² + m_p h cos φ ẋ φ̇ + ½ m_p l²/3 φ̇² + m_p g h cos φ`.
    pub fn energy(&self, theta: &[f64], s: &[f64]) -> f64 {
        let (mc, mp, l) = (theta[0], theta[1], theta[2]);
        let h = l / 2.0;
        let (xd, ph, phd) = (s[1], s[2], s[3]);
        0.5 * (mc + mp) * xd * xd
            + mp * h * ph.cos() * xd * phd
            + 0.5 * mp * l * l / 3.0 * phd * phd
            + mp * self.config.g * h * ph.cos()
    }

    fn deriv<T: Scalar>(&self, theta: &[T], s: &[T; 4], force: T) -> [T; 4] {
        let (mc, mp, l, b) = (theta[0], theta[1], theta[2], theta[3]);
        let [_, x_dot, th, th_dot] = *s;
        let mut f = force - b * x_dot;
        if self.coulomb != 0.0 {
            f -= (x_dot.scale(1.0 / self.coulomb_eps))
                .tanh()
                .scale(self.coulomb);
        }
        let half = l.scale(0.5);
        let total = mc + mp;
        let polemass_length = mp * half;
        let (costh, sinth) = (th.cos(), th.sin());
        let temp = (f + polemass_length * (th_dot * th_dot) * sinth) / total;
        let thetaacc = (T::cst(self.config.g) * sinth - costh * temp)
            / (half * (T::cst(4.0 / 3.0) - mp * (costh * costh) / total));
        let xacc = temp - polemass_length * thetaacc * costh / total;
        [x_dot, xacc, th_dot, thetaacc]
    }
}

impl PlantEquations for CartPole {
    const DS: usize = 4;
    const DA: usize = 1;
    const DP: usize = 4;

    fn next_state<T: Scalar>(&self, theta: &[T], s: &[T], a: &[T], next: &mut [T]) {
        let c = &self.config;
        let u = a[0].clamp_value(-c.u_max, c.u_max);
        let force = u.scale(c.force_per_unit);
        let n = c.substeps.max(1);
        let h = c.dt / n as f64;
        let mut y = [s[0], s[1], s[2], s[3]];
        let f = |z: &[T; 4]| self.deriv(theta, z, force);
        for _ in 0..n {
            y = match c.integrator {
                Integrator::Euler => euler_step(y, h, f),
                Integrator::Rk4 => rk4_step(y, h, f),
            };
        }
        next.copy_from_slice(&y);
    }
}

impl Simulator for CartPole {
    fn name(&self) -> &'static str {
        "cartpole"
    }
    fn state_dim(&self) -> usize {
        4
    }
    fn action_dim(&self) -> usize {
        1
    }
    fn dt(&self) -> f64 {
        self.config.dt
    }
    fn param_names(&self) -> &[&'static str] {
        &Self::PARAM_NAMES
    }
    fn params(&self) -> &[f64] {
        &self.params
    }
    fn angle_dims(&self) -> &[usize] {
        &[2]
    }
    fn action_bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (vec![-self.config.u_max], vec![self.config.u_max])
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
