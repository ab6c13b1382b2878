//! `QubeSwingUp-v0` (gprl's own, not a Gymnasium env): the Quanser Qube-Servo 2 rotary
//! inverted (Furuta) pendulum, which starts hanging down and must be swung up by the motor
//! voltage and balanced.
//!
//! - **Dynamics**: Quanser's Qube-Servo 2 rotary-pendulum equations (Quanser, *QUBE-Servo 2
//!   Workbook*; Cazzolato & Prime, "On the dynamics of the Furuta pendulum", J. Control Sci.
//!   Eng. 2011, slender rods, products of inertia dropped), with `α` measured from upright:
//!   `M₁₁ θ̈ + M₁₂ α̈ = τ − D_r θ̇ − ½ m_p L_p² sin α cos α θ̇ α̇ + ½ m_p L_p L_r sin α α̇²`,
//!   `M₁₂ θ̈ + M₂₂ α̈ = −D_p α̇ + ¼ m_p L_p² sin α cos α θ̇² + ½ m_p L_p g sin α`,
//!   `M₁₁ = J_r + m_p L_r² + ¼ m_p L_p² sin² α`, `M₁₂ = ½ m_p L_p L_r cos α`,
//!   `M₂₂ = J_p + ¼ m_p L_p²`, motor torque `τ = k_t (V − k_m θ̇) / R_m`. Constants
//!   ([`QubeParams::default`], Quanser's): `R_m = 8.4` Ω, `k_t = k_m = 0.042`, `m_r = 0.095` kg,
//!   `L_r = 0.085` m, `J_r = m_r L_r²/12`, `m_p = 0.024` kg, `L_p = 0.129` m,
//!   `J_p = m_p L_p²/12`, `g = 9.81`; the dampings `D_r = 5e-6`, `D_p = 1e-6` N·m·s/rad are
//!   those identified on a real Qube by Muratore et al. (SimuRLacra's `QQubeSwingUpSim`;
//!   Quanser's data-sheet 0.0015 / 0.0005 damp the pendulum too much to swing it up at ±5 V). The voltage is
//!   held over the step (`dt = 0.02` s, 50 Hz) and integrated by 4 classical RK4 substeps of
//!   5 ms. These are the equations of gprl-models' `Furuta` simulator, written here in plain
//!   f64 (the envs crate does not depend on the models crate; a test there checks that both
//!   give the same next state).
//! - **Action space**: `Box(-5, 5, (1,))`: the motor voltage in volts (half the Qube's ±10 V).
//! - **Observation space**: `Box(-inf, inf, (6,))`: `cos θ, sin θ, cos α, sin α, θ̇, α̇` (θ the
//!   arm angle, α the pendulum angle, 0 upright), float64. The state ([`Env::state`]) is
//!   `[θ, α, θ̇, α̇]` with raw angles.
//! - **Rewards**: [`qube_reward`], in (0, 1]: the exponentiated quadratic error
//!   `exp(−(eᵀ Q e + R V²))` of the state after the step, `e = (θ, α, θ̇, α̇)` with `α` wrapped
//!   to `(−π, π]` (0 upright) and the arm angle `θ` raw (the real arm's cable limits it), `Q =
//!   diag(0.3, 1, 0.02, 0.005)`, `R = 0.004` per V² — the form of SimuRLacra's Qube swing-up
//!   task (Muratore et al., `QQubeSwingUpSim`). The velocity and arm terms make balancing pay
//!   more than spinning the pendulum through upright (which a reward of `α` alone,
//!   `exp(−(1 − cos α))`, rewards nearly as well). `≈ e^{−π²}` hanging down at rest, 1 upright.
//! - **Starting state**: `θ, θ̇, α̇` uniform in (-0.05, 0.05) and `α = π + U(-0.05, 0.05)`
//!   (hanging down), from the NumPy stream of the seed (as `CartPoleSwingUp-v0`).
//! - **Episode end**: no termination; truncation at 250 steps (5 s) in [`crate::make`].
//! - **Arguments**: [`QubeParams`] ([`QubeSwingUp::new`]); the registry builds the defaults.
//! - **Version notes**: v0, the only version.

use std::f64::consts::PI;

use crate::classic::{check_angles, check_state, scalar_action, Phase, Seeder};
use crate::core::{Action, Env, Frame, Obs, Space, Step, Vector};
use crate::error::{EnvError, Result};
use crate::render::{Canvas, Rgb};

/// Motor torque constant `k_t` (N·m/A).
const KT: f64 = 0.042;
/// Motor back-EMF constant `k_m` (V·s/rad).
const KM: f64 = 0.042;
/// Rotary arm mass (kg).
const MR: f64 = 0.095;
/// Rotary arm length (m).
const LR: f64 = 0.085;
/// Rotary arm inertia `m_r L_r² / 12`.
const JR: f64 = MR * LR * LR / 12.0;
const G: f64 = 9.81;
const DT: f64 = 0.02;
const SUBSTEPS: usize = 4;
/// The voltage bound (V).
pub const MAX_VOLTAGE: f64 = 5.0;

/// The Qube's identifiable parameters (the others are fixed constants, see the module docs).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct QubeParams {
    /// Arm viscous damping `D_r` (N·m·s/rad), default 5e-6.
    pub arm_damping: f64,
    /// Pendulum viscous damping `D_p` (N·m·s/rad), default 1e-6.
    pub pendulum_damping: f64,
    /// Pendulum mass `m_p` (kg), default 0.024.
    pub pendulum_mass: f64,
    /// Pendulum length `L_p` (m), default 0.129.
    pub pendulum_length: f64,
    /// Motor resistance `R_m` (Ω), default 8.4.
    pub motor_resistance: f64,
}

impl Default for QubeParams {
    fn default() -> Self {
        Self {
            arm_damping: 5e-6,
            pendulum_damping: 1e-6,
            pendulum_mass: 0.024,
            pendulum_length: 0.129,
            motor_resistance: 8.4,
        }
    }
}

impl QubeParams {
    /// Masses, lengths and the resistance must be finite and positive, dampings finite and
    /// non-negative.
    pub fn validate(&self) -> Result<()> {
        let pos = [
            ("pendulum_mass", self.pendulum_mass),
            ("pendulum_length", self.pendulum_length),
            ("motor_resistance", self.motor_resistance),
        ];
        for (name, v) in pos {
            if !(v.is_finite() && v > 0.0) {
                return Err(EnvError::InvalidOption {
                    name,
                    value: v.to_string(),
                    why: "must be finite and positive".into(),
                });
            }
        }
        for (name, v) in [
            ("arm_damping", self.arm_damping),
            ("pendulum_damping", self.pendulum_damping),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(EnvError::InvalidOption {
                    name,
                    value: v.to_string(),
                    why: "must be finite and non-negative".into(),
                });
            }
        }
        Ok(())
    }

    /// `[D_r, D_p, m_p, L_p, R_m]`, the order of gprl-models' `Furuta` simulator's `θ`.
    pub fn to_array(&self) -> [f64; 5] {
        [
            self.arm_damping,
            self.pendulum_damping,
            self.pendulum_mass,
            self.pendulum_length,
            self.motor_resistance,
        ]
    }
}

/// `[θ̇, α̇, θ̈, α̈]` (see the module docs); `p = [D_r, D_p, m_p, L_p, R_m]`.
fn deriv(p: &[f64; 5], s: &[f64; 4], v: f64) -> [f64; 4] {
    let [dr, dp, mp, lp, rm] = *p;
    let [_, alpha, th_dot, al_dot] = *s;
    let (sa, ca) = (alpha.sin(), alpha.cos());
    let tau = KT * (v - KM * th_dot) / rm;
    let jp = mp * lp * lp / 12.0;
    let m11 = JR + mp * (LR * LR) + 0.25 * mp * lp * lp * sa * sa;
    let m12 = 0.5 * mp * lp * LR * ca;
    let m22 = jp + 0.25 * mp * lp * lp;
    let r1 = tau - dr * th_dot - 0.5 * mp * lp * lp * sa * ca * th_dot * al_dot
        + 0.5 * mp * lp * LR * sa * al_dot * al_dot;
    let r2 = 0.25 * mp * lp * lp * sa * ca * th_dot * th_dot - dp * al_dot + 0.5 * mp * lp * G * sa;
    let det = m11 * m22 - m12 * m12;
    let th_acc = (m22 * r1 - m12 * r2) / det;
    let al_acc = (m11 * r2 - m12 * r1) / det;
    [th_dot, al_dot, th_acc, al_acc]
}

/// One control step of the Qube: the voltage `v` (clipped to ±[`MAX_VOLTAGE`]) held over
/// `dt = 0.02` s, 4 RK4 substeps.
pub fn qube_step(p: &QubeParams, s: [f64; 4], v: f64) -> [f64; 4] {
    let p = p.to_array();
    let v = v.clamp(-MAX_VOLTAGE, MAX_VOLTAGE);
    let h = DT / SUBSTEPS as f64;
    let add = |x: &[f64; 4], k: &[f64; 4], c: f64| {
        let mut y = *x;
        for (yi, ki) in y.iter_mut().zip(k) {
            *yi += ki * c;
        }
        y
    };
    let mut y = s;
    for _ in 0..SUBSTEPS {
        let k1 = deriv(&p, &y, v);
        let k2 = deriv(&p, &add(&y, &k1, h / 2.0), v);
        let k3 = deriv(&p, &add(&y, &k2, h / 2.0), v);
        let k4 = deriv(&p, &add(&y, &k3, h), v);
        for i in 0..4 {
            y[i] += (k1[i] + (k2[i] + k3[i]) * 2.0 + k4[i]) * (h / 6.0);
        }
    }
    y
}

/// Weights `Q` of the reward's state error `(θ, α, θ̇, α̇)` (see the module docs).
pub const REWARD_Q: [f64; 4] = [0.3, 1.0, 0.02, 0.005];
/// Weight `R` of the reward's voltage term (per V²).
pub const REWARD_R: f64 = 0.004;

/// The Qube swing-up reward `exp(−(eᵀ Q e + R V²))` of the state `[θ, α, θ̇, α̇]` after the
/// step and the voltage `V` (see the module docs).
pub fn qube_reward(state: [f64; 4], voltage: f64) -> f64 {
    let alpha = (state[1] + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI)
        - std::f64::consts::PI;
    let e = [state[0], alpha, state[2], state[3]];
    let cost: f64 =
        e.iter().zip(REWARD_Q).map(|(x, q)| q * x * x).sum::<f64>() + REWARD_R * voltage * voltage;
    (-cost).exp()
}

/// The Qube-Servo 2 swing-up (see the module docs).
#[derive(Clone, Debug)]
pub struct QubeSwingUp {
    params: QubeParams,
    state: [f64; 4],
    phase: Phase,
    seeder: Seeder,
}

impl Default for QubeSwingUp {
    fn default() -> Self {
        Self {
            params: QubeParams::default(),
            state: [0.0, PI, 0.0, 0.0],
            phase: Phase::NeedsReset,
            seeder: Seeder::new(),
        }
    }
}

impl QubeSwingUp {
    /// A new env with the given parameters; call [`Env::reset`] before stepping.
    pub fn new(params: QubeParams) -> Result<Self> {
        params.validate()?;
        Ok(Self {
            params,
            ..Self::default()
        })
    }

    /// The parameters.
    pub fn params(&self) -> &QubeParams {
        &self.params
    }
}

impl Env for QubeSwingUp {
    fn rng_state(&self) -> Option<crate::np_random::RngState> {
        self.seeder.state()
    }
    fn set_rng_state(&mut self, s: &crate::np_random::RngState) -> Result<()> {
        self.seeder.set_state(s)
    }
    fn id(&self) -> &str {
        "QubeSwingUp-v0"
    }

    fn reset(&mut self, seed: Option<u64>) -> Result<Obs> {
        let rng = self.seeder.reseed(seed);
        for s in self.state.iter_mut() {
            *s = rng.uniform(-0.05, 0.05);
        }
        self.state[1] += PI;
        self.phase = Phase::Running;
        Ok(self.observe())
    }

    fn step(&mut self, action: &Action) -> Result<Step> {
        crate::classic::check_box1(action, -MAX_VOLTAGE, MAX_VOLTAGE)?;
        self.phase.check()?;
        let v = scalar_action(action);
        self.state = qube_step(&self.params, self.state, v);
        if self.state.iter().any(|x| !x.is_finite()) {
            return Err(EnvError::NonFinite {
                what: "QubeSwingUp state",
            });
        }
        Ok(Step {
            obs: self.observe(),
            reward: qube_reward(self.state, v),
            terminated: false,
            truncated: false,
        })
    }

    fn observation_space(&self) -> Space {
        Space::Box {
            low: vec![f64::NEG_INFINITY; 6],
            high: vec![f64::INFINITY; 6],
        }
    }

    fn action_space(&self) -> Space {
        Space::Box {
            low: vec![-MAX_VOLTAGE],
            high: vec![MAX_VOLTAGE],
        }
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
        let [th, al, th_dot, al_dot] = self.state;
        Vector::from([th.cos(), th.sin(), al.cos(), al.sin(), th_dot, al_dot])
    }

    /// A front view (500 x 500): the arm seen from its side (its end at `L_r sin θ`), the
    /// pendulum from the arm's end, the motor hub as a disc.
    fn render(&self) -> Frame {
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
        let [th, al, _, _] = self.state;
        let scale = 1.2 * 250.0 / (LR + self.params.pendulum_length);
        let (cx, cy) = (250.0, 250.0);
        let arm_end = (cx + scale * LR * th.sin(), cy);
        let lp = self.params.pendulum_length;
        let tip = (
            arm_end.0 + scale * lp * al.sin() * th.cos(),
            arm_end.1 + scale * lp * al.cos(),
        );
        c.polygon(
            &[
                (cx - 40.0, cy - 120.0),
                (cx + 40.0, cy - 120.0),
                (cx + 40.0, cy - 20.0),
                (cx - 40.0, cy - 20.0),
            ],
            Rgb(60, 60, 60),
        );
        c.polyline(&[(cx, cy), arm_end], 12.0, Rgb(150, 150, 150));
        c.polyline(&[arm_end, tip], 8.0, Rgb(204, 77, 77));
        c.circle(cx, cy, 10.0, Rgb(0, 0, 0));
        c.circle(arm_end.0, arm_end.1, 6.0, Rgb(0, 0, 0));
        c.into_frame()
    }

    fn boxed_clone(&self) -> Box<dyn Env> {
        Box::new(self.clone())
    }

    fn dt(&self) -> f64 {
        DT
    }

    fn render_fps(&self) -> f64 {
        50.0
    }
}
