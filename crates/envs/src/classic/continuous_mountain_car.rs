//! `MountainCarContinuous-v0`, as Gymnasium's
//! `gymnasium/envs/classic_control/continuous_mountain_car.py`.
//!
//! - **Action space**: `Box(-1, 1, (1,), float32)`: the force on the car (scaled by 0.0015).
//! - **Observation space**: `Box([-1.2, -0.07], [0.6, 0.07], float32)`: position, velocity.
//! - **Rewards**: `-0.1 a²` per step, plus 100 on reaching the goal.
//! - **Starting state**: position uniform in [-0.6, -0.4), velocity 0.
//! - **Episode end**: termination when position >= 0.45 (and velocity >= 0); truncation at 999
//!   steps (`make("MountainCarContinuous-v0")`).
//! - **Dynamics**: `v += a * 0.0015 - 0.0025 cos(3 p)`, clipped to ±0.07; `p += v`, clipped to
//!   [-1.2, 0.6]; at the left wall a negative velocity is zeroed.
//! - **Precision**: Gymnasium stores this env's state as a float32 array after each step, so NumPy
//!   (NEP 50 promotion) computes the next step in float32: `a * 0.0015`, `3 p`, the velocity and
//!   position updates, the clips and the goal test. The first step after `reset` (or
//!   [`Env::set_state`]) starts from a float64 state. Both are reproduced here; actions are
//!   float32 (`Box(dtype=float32)`), so a continuous action is rounded to float32.
//! - **Arguments**: none ([`ContinuousMountainCar::new`]); Gymnasium's `goal_velocity` is fixed
//!   at its default 0.
//! - **Version notes**: v0, the only version.

use crate::classic::mountain_car::{draw_mountain_car, MAX_POSITION, MAX_SPEED, MIN_POSITION};
use crate::classic::{check_state, f32r, scalar_action, Phase, Seeder};
use crate::core::{Action, Env, Frame, Obs, Space, Step, Vector};
use crate::error::Result;

const GOAL_POSITION: f64 = 0.45;
const POWER: f64 = 0.0015;

/// Gymnasium's `MountainCarContinuous-v0` (without the time limit; see [`crate::make`]).
#[derive(Clone, Debug)]
pub struct ContinuousMountainCar {
    state: [f64; 2],
    /// Whether the state is a float32 array (after a step) or float64 (after reset).
    state_f32: bool,
    phase: Phase,
    seeder: Seeder,
}

impl Default for ContinuousMountainCar {
    fn default() -> Self {
        Self::new()
    }
}

impl ContinuousMountainCar {
    /// A new env; call [`Env::reset`] before stepping.
    pub fn new() -> Self {
        Self {
            state: [0.0; 2],
            state_f32: false,
            phase: Phase::NeedsReset,
            seeder: Seeder::new(),
        }
    }

    /// Full force in the direction of motion (not part of Gymnasium).
    pub fn heuristic(obs: &[f64]) -> Action {
        Action::Continuous(Vector::from([if obs[1] >= 0.0 { 1.0 } else { -1.0 }]))
    }

    /// One step in float32 arithmetic (the state was a float32 array).
    #[allow(clippy::manual_clamp)] // Gymnasium's if-chains, kept as written
    fn step_f32(&self, a: f32) -> (f64, f64, bool) {
        let mut position = self.state[0] as f32;
        let mut velocity = self.state[1] as f32;
        let max_speed = MAX_SPEED as f32;
        let t2 = 0.0025 * ((3.0f32 * position) as f64).cos();
        velocity += a * POWER as f32 - t2 as f32;
        if velocity > max_speed {
            velocity = max_speed;
        }
        if velocity < -max_speed {
            velocity = -max_speed;
        }
        position += velocity;
        if position > MAX_POSITION as f32 {
            position = MAX_POSITION as f32;
        }
        if position < MIN_POSITION as f32 {
            position = MIN_POSITION as f32;
        }
        if position == MIN_POSITION as f32 && velocity < 0.0 {
            velocity = 0.0;
        }
        let terminated = position >= GOAL_POSITION as f32 && velocity >= 0.0;
        (position as f64, velocity as f64, terminated)
    }

    /// One step from a float64 state (the first after reset); only `a * 0.0015 - ...` is float32.
    #[allow(clippy::manual_clamp)] // Gymnasium's if-chains, kept as written
    fn step_f64(&self, a: f32) -> (f64, f64, bool) {
        let [mut position, mut velocity] = self.state;
        let t2 = 0.0025 * (3.0 * position).cos();
        velocity += (a * POWER as f32 - t2 as f32) as f64;
        if velocity > MAX_SPEED {
            velocity = MAX_SPEED;
        }
        if velocity < -MAX_SPEED {
            velocity = -MAX_SPEED;
        }
        position += velocity;
        if position > MAX_POSITION {
            position = MAX_POSITION;
        }
        if position < MIN_POSITION {
            position = MIN_POSITION;
        }
        if position == MIN_POSITION && velocity < 0.0 {
            velocity = 0.0;
        }
        let terminated = position >= GOAL_POSITION && velocity >= 0.0;
        (position, velocity, terminated)
    }
}

impl Env for ContinuousMountainCar {
    fn rng_state(&self) -> Option<crate::np_random::RngState> {
        self.seeder.state()
    }
    fn set_rng_state(&mut self, s: &crate::np_random::RngState) -> Result<()> {
        self.seeder.set_state(s)
    }
    fn id(&self) -> &str {
        "MountainCarContinuous-v0"
    }

    fn reset(&mut self, seed: Option<u64>) -> Result<Obs> {
        let rng = self.seeder.reseed(seed);
        self.state = [rng.uniform(-0.6, -0.4), 0.0];
        self.state_f32 = false;
        self.phase = Phase::Running;
        Ok(self.observe())
    }

    fn step(&mut self, action: &Action) -> Result<Step> {
        crate::classic::check_box1(action, -1.0, 1.0)?;
        self.phase.check()?;
        let a = scalar_action(action) as f32;
        let (position, velocity, terminated) = if self.state_f32 {
            self.step_f32(a)
        } else {
            self.step_f64(a)
        };
        let mut reward = if terminated { 100.0 } else { 0.0 };
        reward -= (a as f64).powi(2) * 0.1;
        self.state = [f32r(position), f32r(velocity)];
        self.state_f32 = true;
        if terminated {
            self.phase = Phase::Terminated;
        }
        Ok(Step {
            obs: self.observe(),
            reward,
            terminated,
            truncated: false,
        })
    }

    fn observation_space(&self) -> Space {
        crate::classic::box_f32(&[MIN_POSITION, -MAX_SPEED], &[MAX_POSITION, MAX_SPEED])
    }

    fn action_space(&self) -> Space {
        crate::classic::box_f32(&[-1.0], &[1.0])
    }

    fn state(&self) -> Vec<f64> {
        self.state.to_vec()
    }

    /// Set `[position, velocity]` as a float64 state (as after `reset`).
    fn set_state(&mut self, state: &[f64]) -> Result<()> {
        check_state(state, 2)?;
        self.state.copy_from_slice(state);
        self.state_f32 = false;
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

    /// No physical time step; one step counts as one time unit.
    fn dt(&self) -> f64 {
        1.0
    }

    fn render_fps(&self) -> f64 {
        30.0
    }
}
