//! `MountainCar-v0`: Moore's mountain car (Sutton & Barto), as Gymnasium's
//! `gymnasium/envs/classic_control/mountain_car.py`.
//!
//! An under-powered car in a valley must build momentum to reach the flag on the right hill.
//!
//! - **Action space**: `Discrete(3)`: accelerate left, don't accelerate, accelerate right.
//! - **Observation space**: `Box([-1.2, -0.07], [0.6, 0.07], float32)`: position, velocity.
//! - **Rewards**: -1 per step.
//! - **Starting state**: position uniform in [-0.6, -0.4), velocity 0.
//! - **Episode end**: termination when position >= 0.5 (and velocity >= 0); truncation at 200
//!   steps (`make("MountainCar-v0")`).
//! - **Dynamics**: `v += (a - 1) * 0.001 - 0.0025 cos(3 p)`, clipped to ±0.07; `p += v`, clipped
//!   to [-1.2, 0.6]; at the left wall a negative velocity is zeroed. State float64, observations
//!   float32.
//! - **Arguments**: none ([`MountainCar::new`]); Gymnasium's `goal_velocity` is fixed at its
//!   default 0.
//! - **Version notes**: v0, the only version.

use crate::classic::{check_state, discrete_action, f32r, Phase, Seeder};
use crate::core::{Action, Env, Frame, Obs, Space, Step, Vector};
use crate::error::Result;
use crate::render::{rotate, Canvas, Rgb};

pub(crate) const MIN_POSITION: f64 = -1.2;
pub(crate) const MAX_POSITION: f64 = 0.6;
pub(crate) const MAX_SPEED: f64 = 0.07;
const GOAL_POSITION: f64 = 0.5;
const FORCE: f64 = 0.001;
const GRAVITY: f64 = 0.0025;

/// NumPy's `np.clip(x, lo, hi)` for scalars.
pub(crate) fn clip(x: f64, lo: f64, hi: f64) -> f64 {
    if x < lo {
        lo
    } else if x > hi {
        hi
    } else {
        x
    }
}

/// Gymnasium's `MountainCar-v0` (without the time limit; see [`crate::make`]).
#[derive(Clone, Debug)]
pub struct MountainCar {
    state: [f64; 2],
    phase: Phase,
    seeder: Seeder,
}

impl Default for MountainCar {
    fn default() -> Self {
        Self::new()
    }
}

impl MountainCar {
    /// A new env; call [`Env::reset`] before stepping.
    pub fn new() -> Self {
        Self {
            state: [0.0; 2],
            phase: Phase::NeedsReset,
            seeder: Seeder::new(),
        }
    }

    /// Push in the direction of motion (not part of Gymnasium): right when velocity >= 0.
    pub fn heuristic(obs: &[f64]) -> Action {
        Action::Discrete(if obs[1] >= 0.0 { 2 } else { 0 })
    }
}

/// Gymnasium's mountain-car drawing (600 x 400), shared by both variants.
pub(crate) fn draw_mountain_car(pos: f64, goal_position: f64) -> Frame {
    let (w, _h) = (600.0, 400.0);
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
    let height = |x: f64| (3.0 * x).sin() * 0.45 + 0.55;
    let scale = w / (MAX_POSITION - MIN_POSITION);
    let (carwidth, carheight) = (40.0, 20.0);
    let xys: Vec<(f64, f64)> = (0..100)
        .map(|i| {
            let x = MIN_POSITION + (MAX_POSITION - MIN_POSITION) * i as f64 / 99.0;
            ((x - MIN_POSITION) * scale, height(x) * scale)
        })
        .collect();
    c.polyline(&xys, 1.0, Rgb(0, 0, 0));
    let clearance = 10.0;
    let (l, r, t, b) = (-carwidth / 2.0, carwidth / 2.0, carheight, 0.0);
    let ang = (3.0 * pos).cos();
    let origin = (
        (pos - MIN_POSITION) * scale,
        clearance + height(pos) * scale,
    );
    c.polygon(
        &rotate(&[(l, b), (l, t), (r, t), (r, b)], ang, origin),
        Rgb(0, 0, 0),
    );
    for wheel in rotate(
        &[(carwidth / 4.0, 0.0), (-carwidth / 4.0, 0.0)],
        ang,
        origin,
    ) {
        c.circle(
            wheel.0.trunc(),
            wheel.1.trunc(),
            (carheight / 2.5f64).trunc(),
            Rgb(128, 128, 128),
        );
    }
    let flagx = ((goal_position - MIN_POSITION) * scale).trunc();
    let flagy1 = (height(goal_position) * scale).trunc();
    let flagy2 = flagy1 + 50.0;
    c.vline(flagx, flagy1, flagy2, Rgb(0, 0, 0));
    c.polygon(
        &[
            (flagx, flagy2),
            (flagx, flagy2 - 10.0),
            (flagx + 25.0, flagy2 - 5.0),
        ],
        Rgb(204, 204, 0),
    );
    c.into_frame()
}

impl Env for MountainCar {
    fn rng_state(&self) -> Option<crate::np_random::RngState> {
        self.seeder.state()
    }
    fn set_rng_state(&mut self, s: &crate::np_random::RngState) -> Result<()> {
        self.seeder.set_state(s)
    }
    fn id(&self) -> &str {
        "MountainCar-v0"
    }

    fn reset(&mut self, seed: Option<u64>) -> Result<Obs> {
        let rng = self.seeder.reseed(seed);
        self.state = [rng.uniform(-0.6, -0.4), 0.0];
        self.phase = Phase::Running;
        Ok(self.observe())
    }

    fn step(&mut self, action: &Action) -> Result<Step> {
        crate::classic::check_discrete(action, 3)?;
        self.phase.check()?;
        let a = discrete_action(action) as f64;
        let [mut position, mut velocity] = self.state;
        velocity += (a - 1.0) * FORCE + (3.0 * position).cos() * (-GRAVITY);
        velocity = clip(velocity, -MAX_SPEED, MAX_SPEED);
        position += velocity;
        position = clip(position, MIN_POSITION, MAX_POSITION);
        if position == MIN_POSITION && velocity < 0.0 {
            velocity = 0.0;
        }
        let terminated = position >= GOAL_POSITION && velocity >= 0.0;
        self.state = [position, velocity];
        if terminated {
            self.phase = Phase::Terminated;
        }
        Ok(Step {
            obs: self.observe(),
            reward: -1.0,
            terminated,
            truncated: false,
        })
    }

    fn observation_space(&self) -> Space {
        crate::classic::box_f32(&[MIN_POSITION, -MAX_SPEED], &[MAX_POSITION, MAX_SPEED])
    }

    fn action_space(&self) -> Space {
        Space::Discrete { n: 3 }
    }

    fn state(&self) -> Vec<f64> {
        self.state.to_vec()
    }

    fn set_state(&mut self, state: &[f64]) -> Result<()> {
        check_state(state, 2)?;
        self.state.copy_from_slice(state);
        self.phase = Phase::Running;
        Ok(())
    }

    fn observe(&self) -> Obs {
        Vector::from(self.state.map(f32r))
    }

    fn render(&self) -> Frame {
        draw_mountain_car(self.state[0], GOAL_POSITION)
    }

    fn boxed_clone(&self) -> Box<dyn Env> {
        Box::new(self.clone())
    }

    /// MountainCar has no physical time step; one step counts as one time unit.
    fn dt(&self) -> f64 {
        1.0
    }

    fn render_fps(&self) -> f64 {
        30.0
    }
}
