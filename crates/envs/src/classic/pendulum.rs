//! `Pendulum-v1`: the inverted-pendulum swing-up, as Gymnasium's
//! `gymnasium/envs/classic_control/pendulum.py`.
//!
//! - **Action space**: `Box(-2, 2, (1,), float32)`: torque at the free end's pivot.
//! - **Observation space**: `Box([-1, -1, -8], [1, 1, 8], float32)`: `cos θ, sin θ, θ̇`
//!   (θ = 0 is upright).
//! - **Rewards**: `-(normalize(θ)² + 0.1 θ̇² + 0.001 u²)` with θ normalised to [-π, π); at best 0,
//!   at worst about -16.27.
//! - **Starting state**: θ uniform in [-π, π], θ̇ uniform in [-1, 1].
//! - **Episode end**: no termination; truncation at 200 steps (`make("Pendulum-v1")`).
//! - **Dynamics**: semi-implicit Euler, `dt = 0.05`, `θ̇ += (3 g / (2 l) sin θ + 3 / (m l²) u) dt`,
//!   θ̇ clipped to ±8, `θ += θ̇ dt`; `g = 10` by default ([`PendulumConfig`]), `m = l = 1`.
//! - **Precision**: the state is float64; the action is float32 (`Box(dtype=float32)`), and NumPy
//!   computes `3 / (m l²) u`, `u²` and `0.001 u²` in float32, as here. Observations are float32.
//! - **Arguments**: [`PendulumConfig`]: `g`, the gravitational acceleration (Gymnasium's
//!   `gym.make("Pendulum-v1", g=10.0)`).
//! - **Version notes**: v1 (Gymnasium 1.x).

use std::f64::consts::PI;

use crate::classic::{check_angles, check_state, f32r, scalar_action, Phase, Seeder};
use crate::core::{Action, Env, Frame, Obs, Space, Step, Vector};
use crate::error::{EnvError, Result};
use crate::render::{rotate, Canvas, Rgb};

const MAX_SPEED: f64 = 8.0;
const MAX_TORQUE: f64 = 2.0;
const DT: f64 = 0.05;
const M: f64 = 1.0;
const L: f64 = 1.0;

/// Options of [`Pendulum`] (Gymnasium's `gymnasium.make("Pendulum-v1", g=...)`).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PendulumConfig {
    /// Gravitational acceleration in m/s² (default 10.0, Gymnasium's default).
    pub g: f64,
}

impl Default for PendulumConfig {
    fn default() -> Self {
        Self { g: 10.0 }
    }
}

impl PendulumConfig {
    /// `g` must be finite.
    pub fn validate(&self) -> Result<()> {
        if !self.g.is_finite() {
            return Err(EnvError::InvalidOption {
                name: "g",
                value: self.g.to_string(),
                why: "must be finite".into(),
            });
        }
        Ok(())
    }
}

/// Gymnasium's `angle_normalize`: `((x + π) mod 2π) - π` with Python's floored modulo.
pub fn angle_normalize(x: f64) -> f64 {
    let b = 2.0 * PI;
    let a = x + PI;
    let mut m = a % b;
    if m != 0.0 {
        if (b < 0.0) != (m < 0.0) {
            m += b;
        }
    } else {
        m = 0.0f64.copysign(b);
    }
    m - PI
}

/// Gymnasium's `Pendulum-v1` (without the time limit; see [`crate::make`]).
#[derive(Clone, Debug)]
pub struct Pendulum {
    g: f64,
    state: [f64; 2],
    last_u: Option<f64>,
    phase: Phase,
    seeder: Seeder,
}

impl Default for Pendulum {
    fn default() -> Self {
        Self {
            g: 10.0,
            state: [0.0; 2],
            last_u: None,
            phase: Phase::NeedsReset,
            seeder: Seeder::new(),
        }
    }
}

impl Pendulum {
    /// A new env with the given options; call [`Env::reset`] before stepping.
    pub fn new(config: PendulumConfig) -> Result<Self> {
        config.validate()?;
        Ok(Self {
            g: config.g,
            ..Self::default()
        })
    }

    /// Energy-pumping swing-up with a PD balance near the top (not part of Gymnasium).
    pub fn heuristic(obs: &[f64]) -> Action {
        let th = obs[1].atan2(obs[0]);
        let thdot = obs[2];
        let u = if obs[0] > 0.85 {
            -(10.0 * th + 2.0 * thdot)
        } else {
            // energy E = thdot²/2 + 15 cos θ; the upright rest energy is 15 (g = 10)
            let e = 0.5 * thdot * thdot + 15.0 * obs[0];
            let s = if thdot >= 0.0 { 1.0 } else { -1.0 };
            s * (15.0 - e)
        };
        Action::Continuous(Vector::from([u.clamp(-MAX_TORQUE, MAX_TORQUE)]))
    }
}

impl Env for Pendulum {
    fn rng_state(&self) -> Option<crate::np_random::RngState> {
        self.seeder.state()
    }
    fn set_rng_state(&mut self, s: &crate::np_random::RngState) -> Result<()> {
        self.seeder.set_state(s)
    }
    fn id(&self) -> &str {
        "Pendulum-v1"
    }

    fn reset(&mut self, seed: Option<u64>) -> Result<Obs> {
        let rng = self.seeder.reseed(seed);
        self.state = [rng.uniform(-PI, PI), rng.uniform(-1.0, 1.0)];
        self.last_u = None;
        self.phase = Phase::Running;
        Ok(self.observe())
    }

    fn step(&mut self, action: &Action) -> Result<Step> {
        crate::classic::check_box1(action, -MAX_TORQUE, MAX_TORQUE)?;
        self.phase.check()?;
        let [th, thdot] = self.state;
        let (g, m, l, dt) = (self.g, M, L, DT);
        let u = (scalar_action(action) as f32).clamp(-MAX_TORQUE as f32, MAX_TORQUE as f32);
        self.last_u = Some(u as f64);
        let costs = angle_normalize(th).powi(2) + 0.1 * thdot.powi(2) + (0.001f32 * (u * u)) as f64;
        // `3.0 / (m * l**2) * u` is float32 * float32 in NumPy; the sum is promoted to float64.
        let newthdot = thdot
            + (3.0 * g / (2.0 * l) * th.sin() + (((3.0 / (m * l * l)) as f32) * u) as f64) * dt;
        let newthdot = newthdot.clamp(-MAX_SPEED, MAX_SPEED);
        let newth = th + newthdot * dt;
        self.state = [newth, newthdot];
        Ok(Step {
            obs: self.observe(),
            reward: -costs,
            terminated: false,
            truncated: false,
        })
    }

    fn observation_space(&self) -> Space {
        let high = [1.0, 1.0, MAX_SPEED];
        crate::classic::box_f32(&high.map(|x| -x), &high)
    }

    fn action_space(&self) -> Space {
        crate::classic::box_f32(&[-MAX_TORQUE], &[MAX_TORQUE])
    }

    fn state(&self) -> Vec<f64> {
        self.state.to_vec()
    }

    fn set_state(&mut self, state: &[f64]) -> Result<()> {
        check_state(state, 2)?;
        check_angles(state, &[0])?;
        self.state.copy_from_slice(state);
        self.phase = Phase::Running;
        Ok(())
    }

    fn observe(&self) -> Obs {
        let [th, thdot] = self.state;
        Vector::from([th.cos(), th.sin(), thdot].map(f32r))
    }

    /// Gymnasium's drawing (500 x 500): the rod, its ends, the axle (the torque arrow is omitted).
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
        let bound = 2.2;
        let scale = dim / (bound * 2.0);
        let offset = (dim / 2.0).floor();
        let rod_length = scale;
        let rod_width = 0.2 * scale;
        let (l, r, t, b) = (0.0, rod_length, rod_width / 2.0, -rod_width / 2.0);
        let ang = self.state[0] + PI / 2.0;
        let red = Rgb(204, 77, 77);
        c.polygon(
            &rotate(&[(l, b), (l, t), (r, t), (r, b)], ang, (offset, offset)),
            red,
        );
        c.circle(offset, offset, (rod_width / 2.0).trunc(), red);
        let end = rotate(&[(rod_length, 0.0)], ang, (offset, offset))[0];
        c.circle(end.0.trunc(), end.1.trunc(), (rod_width / 2.0).trunc(), red);
        if let Some(u) = self.last_u {
            // a small marker for the applied torque: an arc-free stand-in for Gymnasium's arrow image
            let len = scale * u.abs() / 2.0;
            let dir = if u > 0.0 { 1.0 } else { -1.0 };
            c.polyline(
                &[
                    (offset, offset + 0.6 * scale),
                    (offset + dir * len, offset + 0.6 * scale),
                ],
                3.0,
                Rgb(0, 0, 0),
            );
        }
        c.circle(offset, offset, (0.05 * scale).trunc(), Rgb(0, 0, 0));
        c.into_frame()
    }

    fn boxed_clone(&self) -> Box<dyn Env> {
        Box::new(self.clone())
    }

    fn dt(&self) -> f64 {
        DT
    }

    fn render_fps(&self) -> f64 {
        30.0
    }
}
