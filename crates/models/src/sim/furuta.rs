//! The rotary inverted (Furuta) pendulum of the Quanser Qube-Servo 2, with physical parameters
//! `θ = (arm damping D_r, pendulum damping D_p, pendulum mass m_p, pendulum length L_p, motor
//! resistance R_m)`.
//!
//! State `(θ_arm, α, θ̇_arm, α̇)`: arm angle, pendulum angle (raw; **`α = 0` upright**, hanging
//! down is `α = π`), their rates. Action: the motor voltage `V_m ∈ [−5, 5]` V (clipped). The
//! equations are Quanser's Qube-Servo 2 rotary-pendulum model (Quanser, *QUBE-Servo 2
//! Workbook*, "Rotary pendulum modelling"; Cazzolato & Prime, "On the dynamics of the Furuta
//! pendulum", J. Control Sci. Eng. 2011, with the arm and pendulum as slender rods and the
//! products of inertia dropped) with `α` measured from upright — the equations of the open
//! Qube simulator of Blue River Technology's `gym-brt` (`qube_simulator.py`) up to its sign
//! convention (it counts the arm angle and the torque the other way round). With
//! `J_p = m_p L_p²/12` (pendulum about its centre) and `J_r = m_r L_r²/12`:
//!
//! - `M₁₁ = J_r + m_p L_r² + ¼ m_p L_p² sin² α`, `M₁₂ = ½ m_p L_p L_r cos α`,
//!   `M₂₂ = J_p + ¼ m_p L_p²`;
//! - `M₁₁ θ̈ + M₁₂ α̈ = τ − D_r θ̇ − ½ m_p L_p² sin α cos α · θ̇ α̇ + ½ m_p L_p L_r sin α · α̇²`;
//! - `M₁₂ θ̈ + M₂₂ α̈ = −D_p α̇ + ¼ m_p L_p² sin α cos α · θ̇² + ½ m_p L_p g sin α`;
//! - motor torque `τ = k_t (V_m − k_m θ̇) / R_m` (minus a Coulomb term `F_c tanh(θ̇/ε)`, zero in
//!   the simulator; [`crate::sim::Plant`] adds it).
//!
//! `J_r = m_r L_r²/12` as Quanser's workbook and `gym-brt` take it (the Qube's arm hub sits at
//! the arm's centre); the `/3` (a rod about its end) of some codes would roughly double the
//! arm-side inertia. The arm parameters `m_r`, `L_r`, `J_r` and the motor constants `k_t`, `k_m`
//! are fixed: they are measured precisely on the real device, while the damping coefficients
//! (nominal: the values identified on a real Qube by Muratore et al.'s SimuRLacra, see
//! [`Furuta::NOMINAL`], not Quanser's 300–500 times larger data-sheet values)
//! are hard to identify, the pendulum's mass and length set its energy and period (what
//! swing-up depends on), and the winding resistance drifts with temperature by tens of percent
//! (and scales both the drive torque and the back-EMF damping). Control step `dt = 0.02` s
//! (50 Hz) with **4 RK4 substeps of 5 ms** each: open simulators use 250 Hz explicit Euler;
//! RK4 at 200 Hz is far more accurate than that and keeps the energy of the frictionless,
//! unforced pendulum (a check in the tests). Voltage bound ±5 V: half the Qube's ±10 V range,
//! enough to swing up in a few pumps, as open swing-up set-ups limit it to a few volts.

use crate::error::Result;
use crate::sim::{eval_jacobians, eval_step, rk4_step, PlantEquations, Scalar, Simulator};

/// Motor torque constant `k_t` (N·m/A), Quanser's Qube-Servo 2.
pub const KT: f64 = 0.042;
/// Motor back-EMF constant `k_m` (V·s/rad).
pub const KM: f64 = 0.042;
/// Rotary arm mass `m_r` (kg).
pub const MR: f64 = 0.095;
/// Rotary arm length `L_r` (m), pivot to the pendulum joint.
pub const LR: f64 = 0.085;
/// Rotary arm inertia `J_r = m_r L_r² / 12` (kg·m²).
pub const JR: f64 = MR * LR * LR / 12.0;
/// Gravitational acceleration (m/s²).
pub const G: f64 = 9.81;
/// Seconds per control step.
pub const DT: f64 = 0.02;
/// RK4 substeps per control step.
pub const SUBSTEPS: usize = 4;
/// Voltage bound (V).
pub const MAX_VOLTAGE: f64 = 5.0;

/// The Furuta-pendulum simulator (see the module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct Furuta {
    params: [f64; 5],
    coulomb: f64,
    coulomb_eps: f64,
}

impl Default for Furuta {
    fn default() -> Self {
        Self::new()
    }
}

/// `[θ̇, α̇, θ̈, α̈]` of the Qube at parameters `(D_r, D_p, m_p, L_p, R_m)`, state `s`, voltage
/// `v` and Coulomb arm friction `(f_c, eps)` (see the module docs). The expression order is the
/// one of `gprl_envs::classic::qube_swingup` (its plain-f64 copy).
pub fn furuta_deriv<T: Scalar>(theta: &[T], s: &[T; 4], v: T, f_c: f64, eps: f64) -> [T; 4] {
    let (dr, dp, mp, lp, rm) = (theta[0], theta[1], theta[2], theta[3], theta[4]);
    let [_, alpha, th_dot, al_dot] = *s;
    let (sa, ca) = (alpha.sin(), alpha.cos());
    let mut tau = T::cst(KT) * (v - T::cst(KM) * th_dot) / rm;
    if f_c != 0.0 {
        tau -= (th_dot.scale(1.0 / eps)).tanh().scale(f_c);
    }
    let jp = mp * lp * lp / T::cst(12.0);
    let m11 = T::cst(JR) + mp * T::cst(LR * LR) + T::cst(0.25) * mp * lp * lp * sa * sa;
    let m12 = T::cst(0.5) * mp * lp * T::cst(LR) * ca;
    let m22 = jp + T::cst(0.25) * mp * lp * lp;
    let r1 = tau - dr * th_dot - T::cst(0.5) * mp * lp * lp * sa * ca * th_dot * al_dot
        + T::cst(0.5) * mp * lp * T::cst(LR) * sa * al_dot * al_dot;
    let r2 = T::cst(0.25) * mp * lp * lp * sa * ca * th_dot * th_dot - dp * al_dot
        + T::cst(0.5) * mp * lp * T::cst(G) * sa;
    let det = m11 * m22 - m12 * m12;
    let th_acc = (m22 * r1 - m12 * r2) / det;
    let al_acc = (m11 * r2 - m12 * r1) / det;
    [th_dot, al_dot, th_acc, al_acc]
}

impl Furuta {
    /// Names of `θ`.
    pub const PARAM_NAMES: [&'static str; 5] = [
        "arm_damping",
        "pendulum_damping",
        "pendulum_mass",
        "pendulum_length",
        "motor_resistance",
    ];
    /// The nominal values: the dampings identified on a real Qube-Servo 2 by Muratore et al.
    /// (SimuRLacra's `QQubeSwingUpSim`: `D_r = 5e-6`, `D_p = 1e-6` N·m·s/rad), Quanser's
    /// `m_p = 0.024` kg, `L_p = 0.129` m, `R_m = 8.4` Ω. Quanser's data-sheet dampings
    /// ([`Furuta::QUANSER_DAMPING`]) are 300–500 times larger; with them the pendulum is so
    /// damped that ±5 V cannot swing it up (open-loop resonant square waves reach less than 90°).
    pub const NOMINAL: [f64; 5] = [5e-6, 1e-6, 0.024, 0.129, 8.4];
    /// Quanser's data-sheet dampings `(D_r, D_p) = (0.0015, 0.0005)` N·m·s/rad.
    pub const QUANSER_DAMPING: [f64; 2] = [0.0015, 0.0005];

    /// The simulator at [`Furuta::NOMINAL`].
    pub fn new() -> Self {
        Self::with_params(Self::NOMINAL)
    }

    /// The simulator with its own `θ` set to `params`.
    pub fn with_params(params: [f64; 5]) -> Self {
        Self {
            params,
            coulomb: 0.0,
            coulomb_eps: 0.05,
        }
    }

    /// Add Coulomb friction `F_c tanh(θ̇ / ε)` (N·m) on the arm: an effect outside `θ`, used by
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

    /// Total mechanical energy (J) at parameters `theta`:
    /// `½ M₁₁ θ̇² + M₁₂ θ̇ α̇ + ½ M₂₂ α̇² + ½ m_p g L_p cos α`.
    pub fn energy(theta: &[f64], s: &[f64]) -> f64 {
        let (mp, lp) = (theta[2], theta[3]);
        let (alpha, td, ad) = (s[1], s[2], s[3]);
        let m11 = JR + mp * LR * LR + 0.25 * mp * lp * lp * alpha.sin().powi(2);
        let m12 = 0.5 * mp * lp * LR * alpha.cos();
        let m22 = mp * lp * lp / 12.0 + 0.25 * mp * lp * lp;
        0.5 * m11 * td * td + m12 * td * ad + 0.5 * m22 * ad * ad + 0.5 * mp * G * lp * alpha.cos()
    }
}

impl PlantEquations for Furuta {
    const DS: usize = 4;
    const DA: usize = 1;
    const DP: usize = 5;

    fn next_state<T: Scalar>(&self, theta: &[T], s: &[T], a: &[T], next: &mut [T]) {
        let v = a[0].clamp_value(-MAX_VOLTAGE, MAX_VOLTAGE);
        let h = DT / SUBSTEPS as f64;
        let mut y = [s[0], s[1], s[2], s[3]];
        for _ in 0..SUBSTEPS {
            y = rk4_step(y, h, |z| {
                furuta_deriv(theta, z, v, self.coulomb, self.coulomb_eps)
            });
        }
        next.copy_from_slice(&y);
    }
}

impl Simulator for Furuta {
    fn name(&self) -> &'static str {
        "furuta"
    }
    fn state_dim(&self) -> usize {
        4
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
        &[0, 1]
    }
    fn action_bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (vec![-MAX_VOLTAGE], vec![MAX_VOLTAGE])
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
