//! `Acrobot-v1`: a two-link pendulum actuated at the second joint, as Gymnasium's
//! `gymnasium/envs/classic_control/acrobot.py` (from RLPy; Sutton & Barto 1998, "book" dynamics).
//!
//! - **Action space**: `Discrete(3)`: torque -1, 0 or +1 N m on the joint between the links.
//! - **Observation space**: `Box([-1, -1, -1, -1, -4π, -9π], [1, 1, 1, 1, 4π, 9π], float32)`:
//!   `cos θ1, sin θ1, cos θ2, sin θ2, θ̇1, θ̇2` (θ1 from straight down, θ2 relative to link 1).
//! - **Rewards**: -1 per step that does not reach the goal, 0 on the terminating step.
//! - **Starting state**: `θ1, θ2, θ̇1, θ̇2` uniform in (-0.1, 0.1), rounded to float32
//!   (Gymnasium's `.astype(np.float32)`); after the first step the state is float64.
//! - **Episode end**: termination when the free end is more than one link length above the base,
//!   `-cos θ1 - cos(θ1 + θ2) > 1`; truncation at 500 steps (`make("Acrobot-v1")`).
//! - **Dynamics**: one classical RK4 step over `dt = 0.2` s (Gymnasium's `rk4` with `t = [0, dt]`),
//!   angles wrapped to [-π, π], velocities clipped to ±4π and ±9π; torque noise 0.
//! - **Arguments**: none ([`Acrobot::new`]); Gymnasium's default `book_or_nips = "book"` and
//!   `torque_noise_max = 0` are fixed.
//! - **Version notes**: v1 (Gymnasium 1.x): the observation gives the cosine and sine of each
//!   angle (v0 gave the angles) and the time limit is 500 (v0: 200).

use std::f64::consts::PI;

use crate::classic::{check_angles, check_state, discrete_action, f32r, Phase, Seeder};
use crate::core::{Action, Env, Frame, Obs, Space, Step, Vector};
use crate::error::Result;
use crate::render::{rotate, Canvas, Rgb};

const DT: f64 = 0.2;
const LINK_LENGTH_1: f64 = 1.0;
const LINK_LENGTH_2: f64 = 1.0;
const LINK_MASS_1: f64 = 1.0;
const LINK_MASS_2: f64 = 1.0;
const LINK_COM_POS_1: f64 = 0.5;
const LINK_COM_POS_2: f64 = 0.5;
const LINK_MOI: f64 = 1.0;
const MAX_VEL_1: f64 = 4.0 * PI;
const MAX_VEL_2: f64 = 9.0 * PI;
const AVAIL_TORQUE: [f64; 3] = [-1.0, 0.0, 1.0];

/// Gymnasium's `AcrobotEnv._dsdt` ("book" dynamics) for the state `[θ1, θ2, θ̇1, θ̇2]` and torque `a`.
fn dsdt(s: [f64; 4], a: f64) -> [f64; 4] {
    let (m1, m2, l1, lc1, lc2, i1, i2) = (
        LINK_MASS_1,
        LINK_MASS_2,
        LINK_LENGTH_1,
        LINK_COM_POS_1,
        LINK_COM_POS_2,
        LINK_MOI,
        LINK_MOI,
    );
    let g = 9.8;
    let [theta1, theta2, dtheta1, dtheta2] = s;
    let d1 = m1 * lc1.powi(2)
        + m2 * (l1.powi(2) + lc2.powi(2) + 2.0 * l1 * lc2 * theta2.cos())
        + i1
        + i2;
    let d2 = m2 * (lc2.powi(2) + l1 * lc2 * theta2.cos()) + i2;
    let phi2 = m2 * lc2 * g * (theta1 + theta2 - PI / 2.0).cos();
    let phi1 = -m2 * l1 * lc2 * dtheta2.powf(2.0) * theta2.sin()
        - 2.0 * m2 * l1 * lc2 * dtheta2 * dtheta1 * theta2.sin()
        + (m1 * lc1 + m2 * l1) * g * (theta1 - PI / 2.0).cos()
        + phi2;
    let ddtheta2 = (a + d2 / d1 * phi1 - m2 * l1 * lc2 * dtheta1.powf(2.0) * theta2.sin() - phi2)
        / (m2 * lc2.powi(2) + i2 - d2.powf(2.0) / d1);
    let ddtheta1 = -(d2 * ddtheta2 + phi1) / d1;
    [dtheta1, dtheta2, ddtheta1, ddtheta2]
}

/// Gymnasium's `rk4(derivs, y0, [0, dt])`: one classical Runge-Kutta step.
fn rk4(y0: [f64; 4], a: f64, dt: f64) -> [f64; 4] {
    let dt2 = dt / 2.0;
    let add =
        |y: [f64; 4], h: f64, k: [f64; 4]| -> [f64; 4] { std::array::from_fn(|i| y[i] + h * k[i]) };
    let k1 = dsdt(y0, a);
    let k2 = dsdt(add(y0, dt2, k1), a);
    let k3 = dsdt(add(y0, dt2, k2), a);
    let k4 = dsdt(add(y0, dt, k3), a);
    std::array::from_fn(|i| y0[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]))
}

/// Gymnasium's `wrap(x, m, M)`.
fn wrap(mut x: f64, m: f64, big_m: f64) -> f64 {
    let diff = big_m - m;
    while x > big_m {
        x -= diff;
    }
    while x < m {
        x += diff;
    }
    x
}

/// Python's `min(max(x, m), M)`.
fn bound(x: f64, m: f64, big_m: f64) -> f64 {
    let y = if m > x { m } else { x };
    if big_m < y {
        big_m
    } else {
        y
    }
}

/// Gymnasium's `Acrobot-v1` (without the time limit; see [`crate::make`]).
#[derive(Clone, Debug)]
pub struct Acrobot {
    state: [f64; 4],
    phase: Phase,
    seeder: Seeder,
}

impl Default for Acrobot {
    fn default() -> Self {
        Self::new()
    }
}

impl Acrobot {
    /// A new env; call [`Env::reset`] before stepping.
    pub fn new() -> Self {
        Self {
            state: [0.0; 4],
            phase: Phase::NeedsReset,
            seeder: Seeder::new(),
        }
    }

    /// An energy-pumping controller (not part of Gymnasium): torque in the direction of the
    /// second joint's angular velocity, `+1` if `θ̇2 > 0`, `-1` otherwise. Reaches the goal in
    /// about 65-125 steps from Gymnasium's starting states.
    pub fn heuristic(obs: &[f64]) -> Action {
        Action::Discrete(if obs[5] > 0.0 { 2 } else { 0 })
    }

    fn terminal(&self) -> bool {
        let s = self.state;
        -s[0].cos() - (s[1] + s[0]).cos() > 1.0
    }
}

impl Env for Acrobot {
    fn rng_state(&self) -> Option<crate::np_random::RngState> {
        self.seeder.state()
    }
    fn set_rng_state(&mut self, s: &crate::np_random::RngState) -> Result<()> {
        self.seeder.set_state(s)
    }
    fn id(&self) -> &str {
        "Acrobot-v1"
    }

    fn reset(&mut self, seed: Option<u64>) -> Result<Obs> {
        let rng = self.seeder.reseed(seed);
        for s in self.state.iter_mut() {
            *s = f32r(rng.uniform(-0.1, 0.1));
        }
        self.phase = Phase::Running;
        Ok(self.observe())
    }

    fn step(&mut self, action: &Action) -> Result<Step> {
        crate::classic::check_discrete(action, 3)?;
        self.phase.check()?;
        let torque = AVAIL_TORQUE[discrete_action(action)];
        let mut ns = rk4(self.state, torque, DT);
        ns[0] = wrap(ns[0], -PI, PI);
        ns[1] = wrap(ns[1], -PI, PI);
        ns[2] = bound(ns[2], -MAX_VEL_1, MAX_VEL_1);
        ns[3] = bound(ns[3], -MAX_VEL_2, MAX_VEL_2);
        self.state = ns;
        let terminated = self.terminal();
        if terminated {
            self.phase = Phase::Terminated;
        }
        Ok(Step {
            obs: self.observe(),
            reward: if terminated { 0.0 } else { -1.0 },
            terminated,
            truncated: false,
        })
    }

    fn observation_space(&self) -> Space {
        let high = [1.0, 1.0, 1.0, 1.0, MAX_VEL_1, MAX_VEL_2];
        crate::classic::box_f32(&high.map(|x| -x), &high)
    }

    fn action_space(&self) -> Space {
        Space::Discrete { n: 3 }
    }

    fn state(&self) -> Vec<f64> {
        self.state.to_vec()
    }

    fn set_state(&mut self, state: &[f64]) -> Result<()> {
        check_state(state, 4)?;
        check_angles(state, &[0, 1])?;
        self.state.copy_from_slice(state);
        self.phase = Phase::Running;
        Ok(())
    }

    fn observe(&self) -> Obs {
        let s = self.state;
        Vector::from([s[0].cos(), s[0].sin(), s[1].cos(), s[1].sin(), s[2], s[3]].map(f32r))
    }

    /// Gymnasium's drawing: 500 x 500, links as bars, joints as discs, the goal height as a line.
    fn render(&self) -> Frame {
        let dim: f64 = 500.0;
        let mut c = match Canvas::new(500, 500, Rgb(255, 255, 255)) {
            Ok(c) => c,
            Err(_) => {
                return Frame {
                    width: 0,
                    height: 0,
                    rgb: Vec::new(),
                }
            }
        };
        let s = self.state;
        let bound = LINK_LENGTH_1 + LINK_LENGTH_2 + 0.2;
        let scale = dim / (bound * 2.0);
        let offset = dim / 2.0;
        let p1 = (
            -LINK_LENGTH_1 * s[0].cos() * scale,
            LINK_LENGTH_1 * s[0].sin() * scale,
        );
        // Gymnasium reverses each point's coordinates: xys = [[0, 0], p1][:, ::-1]
        let xys = [(0.0, 0.0), (p1.1, p1.0)];
        let thetas = [s[0] - PI / 2.0, s[0] + s[1] - PI / 2.0];
        let lens = [LINK_LENGTH_1 * scale, LINK_LENGTH_2 * scale];
        c.line(
            (-2.2 * scale + offset, scale + offset),
            (2.2 * scale + offset, scale + offset),
            Rgb(0, 0, 0),
        );
        for k in 0..2 {
            let (x, y) = (xys[k].0 + offset, xys[k].1 + offset);
            let (l, r, t, b) = (0.0, lens[k], 0.1 * scale, -0.1 * scale);
            c.polygon(
                &rotate(&[(l, b), (l, t), (r, t), (r, b)], thetas[k], (x, y)),
                Rgb(0, 204, 204),
            );
            c.circle(x, y, 0.1 * scale, Rgb(204, 204, 0));
        }
        c.into_frame()
    }

    fn boxed_clone(&self) -> Box<dyn Env> {
        Box::new(self.clone())
    }

    fn dt(&self) -> f64 {
        DT
    }

    fn render_fps(&self) -> f64 {
        15.0
    }
}
