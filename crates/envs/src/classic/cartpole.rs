//! `CartPole-v1`: Barto, Sutton & Anderson's cart-pole, as Gymnasium's
//! `gymnasium/envs/classic_control/cartpole.py`.
//!
//! A pole is attached by an un-actuated joint to a cart moving along a frictionless track; the
//! goal is to keep the pole upright by pushing the cart left or right.
//!
//! - **Action space**: `Discrete(2)`: 0 pushes the cart left, 1 right, with a force of 10 N.
//! - **Observation space**: `Box([-4.8, -inf, -0.418, -inf], [4.8, inf, 0.418, inf], float32)`:
//!   cart position, cart velocity, pole angle (rad, 0 = upright), pole angular velocity.
//! - **Rewards**: +1 for every step taken, including the terminating step.
//! - **Starting state**: every state variable uniform in (-0.05, 0.05).
//! - **Episode end**: termination when |pole angle| > 12° or |cart position| > 2.4 (strict);
//!   truncation at 500 steps (`make("CartPole-v1")`).
//! - **Dynamics**: explicit Euler with `tau = 0.02` s (positions updated with the old velocities);
//!   the state is float64, observations are rounded to float32.
//! - **Arguments**: none ([`CartPole::new`]). Gymnasium's `sutton_barto_reward` option (reward 0
//!   per step and -1 on termination) is not offered.
//! - **Version notes**: v1 raised the time limit to 500 (v0: 200).

use crate::classic::{check_state, discrete_action, f32r, Phase, Seeder};
use crate::core::{Action, Env, Frame, Obs, Space, Step, Vector};
use crate::error::Result;
use crate::render::{rotate, Canvas, Rgb};

const GRAVITY: f64 = 9.8;
const MASSCART: f64 = 1.0;
const MASSPOLE: f64 = 0.1;
const TOTAL_MASS: f64 = MASSPOLE + MASSCART;
/// Half the pole's length.
const LENGTH: f64 = 0.5;
const POLEMASS_LENGTH: f64 = MASSPOLE * LENGTH;
const FORCE_MAG: f64 = 10.0;
const TAU: f64 = 0.02;
const X_THRESHOLD: f64 = 2.4;

/// `12 * 2 * pi / 360`, the pole angle at which the episode terminates.
pub fn theta_threshold() -> f64 {
    12.0 * 2.0 * std::f64::consts::PI / 360.0
}

/// One explicit-Euler step of the cart-pole ODE with horizontal `force` on the cart (shared with
/// [`crate::classic::CartPoleSwingUp`]); the expression order follows Gymnasium's.
pub(crate) fn cartpole_euler(s: [f64; 4], force: f64) -> [f64; 4] {
    let [x, x_dot, theta, theta_dot] = s;
    let costheta = theta.cos();
    let sintheta = theta.sin();
    let temp = (force + POLEMASS_LENGTH * (theta_dot * theta_dot) * sintheta) / TOTAL_MASS;
    let thetaacc = (GRAVITY * sintheta - costheta * temp)
        / (LENGTH * (4.0 / 3.0 - MASSPOLE * (costheta * costheta) / TOTAL_MASS));
    let xacc = temp - POLEMASS_LENGTH * thetaacc * costheta / TOTAL_MASS;
    [
        x + TAU * x_dot,
        x_dot + TAU * xacc,
        theta + TAU * theta_dot,
        theta_dot + TAU * thetaacc,
    ]
}

/// Gymnasium's `CartPole-v1` (without the time limit; see [`crate::make`]).
#[derive(Clone, Debug)]
pub struct CartPole {
    state: [f64; 4],
    phase: Phase,
    seeder: Seeder,
}

impl Default for CartPole {
    fn default() -> Self {
        Self::new()
    }
}

impl CartPole {
    /// A new env; call [`Env::reset`] before stepping.
    pub fn new() -> Self {
        Self {
            state: [0.0; 4],
            phase: Phase::NeedsReset,
            seeder: Seeder::new(),
        }
    }

    /// A simple linear-feedback controller (not part of Gymnasium): push right when
    /// `x + 1.5 x_dot + 18 theta + 3 theta_dot > 0`. Balances for the full 500 steps from the
    /// usual starting states.
    pub fn heuristic(obs: &[f64]) -> Action {
        let u = obs[0] + 1.5 * obs[1] + 18.0 * obs[2] + 3.0 * obs[3];
        Action::Discrete(usize::from(u > 0.0))
    }
}

/// Draw a cart-pole state as Gymnasium's renderer does (600 x 400, 4.8 m across).
pub(crate) fn draw_cartpole(state: [f64; 4]) -> Frame {
    let (w, h) = (600.0, 400.0);
    let mut c = match Canvas::new(600, 400, Rgb(255, 255, 255)) {
        Ok(c) => c,
        Err(_) => {
            return Frame {
                width: 0,
                height: 0,
                rgb: Vec::new(),
            }
        }
    };
    let scale = w / (X_THRESHOLD * 2.0);
    let polewidth = 10.0;
    let polelen = scale * (2.0 * LENGTH);
    let (cartwidth, cartheight) = (50.0, 30.0);
    let (l, r, t, b) = (
        -cartwidth / 2.0,
        cartwidth / 2.0,
        cartheight / 2.0,
        -cartheight / 2.0,
    );
    let axleoffset = cartheight / 4.0;
    let cartx = state[0] * scale + w / 2.0;
    let carty = 100.0;
    c.polygon(
        &rotate(&[(l, b), (l, t), (r, t), (r, b)], 0.0, (cartx, carty)),
        Rgb(0, 0, 0),
    );
    let (l, r, t, b) = (
        -polewidth / 2.0,
        polewidth / 2.0,
        polelen - polewidth / 2.0,
        -polewidth / 2.0,
    );
    c.polygon(
        &rotate(
            &[(l, b), (l, t), (r, t), (r, b)],
            -state[2],
            (cartx, carty + axleoffset),
        ),
        Rgb(202, 152, 101),
    );
    c.circle(
        cartx,
        carty + axleoffset,
        polewidth / 2.0,
        Rgb(129, 132, 203),
    );
    c.hline(carty, Rgb(0, 0, 0));
    let _ = h;
    c.into_frame()
}

impl Env for CartPole {
    fn rng_state(&self) -> Option<crate::np_random::RngState> {
        self.seeder.state()
    }
    fn set_rng_state(&mut self, s: &crate::np_random::RngState) -> Result<()> {
        self.seeder.set_state(s)
    }
    fn id(&self) -> &str {
        "CartPole-v1"
    }

    fn reset(&mut self, seed: Option<u64>) -> Result<Obs> {
        let rng = self.seeder.reseed(seed);
        for s in self.state.iter_mut() {
            *s = rng.uniform(-0.05, 0.05);
        }
        self.phase = Phase::Running;
        Ok(self.observe())
    }

    fn step(&mut self, action: &Action) -> Result<Step> {
        crate::classic::check_discrete(action, 2)?;
        self.phase.check()?;
        let force = if discrete_action(action) == 1 {
            FORCE_MAG
        } else {
            -FORCE_MAG
        };
        self.state = cartpole_euler(self.state, force);
        let [x, _, theta, _] = self.state;
        let th = theta_threshold();
        #[allow(clippy::manual_range_contains)] // Gymnasium's expression
        let terminated = x < -X_THRESHOLD || x > X_THRESHOLD || theta < -th || theta > th;
        if terminated {
            self.phase = Phase::Terminated;
        }
        Ok(Step {
            obs: self.observe(),
            reward: 1.0,
            terminated,
            truncated: false,
        })
    }

    fn observation_space(&self) -> Space {
        let high = [
            X_THRESHOLD * 2.0,
            f64::INFINITY,
            theta_threshold() * 2.0,
            f64::INFINITY,
        ];
        crate::classic::box_f32(&high.map(|x| -x), &high)
    }

    fn action_space(&self) -> Space {
        Space::Discrete { n: 2 }
    }

    fn state(&self) -> Vec<f64> {
        self.state.to_vec()
    }

    fn set_state(&mut self, state: &[f64]) -> Result<()> {
        check_state(state, 4)?;
        self.state.copy_from_slice(state);
        self.phase = Phase::Running;
        Ok(())
    }

    fn observe(&self) -> Obs {
        Vector::from(self.state.map(f32r))
    }

    fn render(&self) -> Frame {
        draw_cartpole(self.state)
    }

    fn boxed_clone(&self) -> Box<dyn Env> {
        Box::new(self.clone())
    }

    fn dt(&self) -> f64 {
        TAU
    }

    fn render_fps(&self) -> f64 {
        50.0
    }
}
