//! The known rewards and solve rules of the three swing-up tasks, shared by the "real" plants
//! ([`crate::sim::Plant`]'s env reward) and the planners ([`gprl_control::dynamics::RewardFn`]).
//!
//! - Pendulum: Gymnasium's `Pendulum-v1` reward `−(wrap(φ)² + 0.1 φ̇² + 0.001 u²)` on the state
//!   *before* the step (as Gymnasium computes it), `u` clipped to ±2.
//! - Cart-pole: the saturating reward of PILCO and MC-PILCO on the pole tip (Deisenroth &
//!   Rasmussen 2011; Amadio et al., IEEE T-RO 2022): `exp(−d² / (2 σ_c²))` with `d` the distance
//!   of the tip `(x + l sin φ, l cos φ)` from the upright tip position `(0, l)` and PILCO's
//!   width `σ_c = 0.25` m, on the state *after* the step; `l` the nominal pole length (the reward
//!   is a fixed function of the state, whatever the plant's true length). In `(0, 1]`. (A width
//!   of `l` made the last 0.2 rad to upright nearly free: MPC then left the pole swaying just
//!   outside the solve rule.)
//! - Furuta: `QubeSwingUp-v0`'s exponentiated quadratic error
//!   `exp(−(eᵀ Q e + R V²))`, `e = (θ, wrap(α), θ̇, α̇)`, `Q = diag(0.3, 1, 0.02, 0.005)`,
//!   `R = 0.004` ([`gprl_envs::classic::qube_swingup::qube_reward`], after SimuRLacra's Qube
//!   task). (A reward of the tip alone, `exp(−(1 − cos α))`, let MPC spin the pendulum through
//!   upright and the arm round and round.)
//!
//! Solve rules ([`SwingUpTask::is_upright`]): the pole within 0.2 rad of upright (angles
//! wrapped), and for the cart-pole also the cart within 0.3 m of the origin; the pendulum and
//! the Furuta pendulum check the pole / pendulum angle only (the Furuta arm may sit anywhere).
//! [`SwingUpTask::solved`]: upright at every one of the last `⌈1/dt⌉` states (the last second).

use gprl_control::dynamics::RewardFn;
use gprl_envs::classic::pendulum::angle_normalize;
use gprl_envs::classic::qube_swingup::qube_reward;

use crate::error::{ModelError, Result};
use crate::sim::check_len;

/// Largest angle from upright (rad) that counts as upright.
pub const UPRIGHT_ANGLE: f64 = 0.2;
/// Largest cart distance from the origin (m) that counts as centred.
pub const CENTRED_CART: f64 = 0.3;

/// A swing-up task: a known reward with a solve rule.
pub trait SwingUpTask: RewardFn {
    /// The state dimension the task reads.
    fn state_dim(&self) -> usize;
    /// Whether `s` is upright (see the module docs); `false` for a state of the wrong length.
    fn is_upright(&self, s: &[f64]) -> bool;
    /// Whether the episode `states` (`[T, d_s]` row-major, in time order) ends upright over its
    /// last second: every one of the last `⌈1/dt⌉` states [`SwingUpTask::is_upright`]. `false`
    /// for an episode shorter than that. Errors on a length that is not a multiple of `d_s` or a
    /// non-positive `dt`.
    fn solved(&self, states: &[f64], dt: f64) -> Result<bool> {
        let ds = self.state_dim().max(1);
        if states.len() % ds != 0 {
            return Err(ModelError::ShapeMismatch {
                what: "episode states [T, d_s] (a multiple of d_s)",
                expected: ds * (states.len() / ds + 1),
                got: states.len(),
            });
        }
        if !(dt.is_finite() && dt > 0.0) {
            return Err(ModelError::InvalidConfig {
                field: "dt",
                value: dt.to_string(),
                reason: "must be finite and positive",
            });
        }
        let need = (1.0 / dt).ceil() as usize;
        let t = states.len() / ds;
        if t < need {
            return Ok(false);
        }
        Ok(states[(t - need) * ds..]
            .chunks(ds)
            .all(|s| self.is_upright(s)))
    }
}

/// Gymnasium's `Pendulum-v1` reward (see the module docs). State `(φ, φ̇)`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PendulumReward;

impl RewardFn for PendulumReward {
    fn reward(&self, s: &[f64], a: &[f64], _next: &[f64]) -> f64 {
        if s.len() < 2 || a.is_empty() {
            return f64::NAN;
        }
        let u = a[0].clamp(-2.0, 2.0);
        -(angle_normalize(s[0]).powi(2) + 0.1 * s[1] * s[1] + 0.001 * u * u)
    }
}

impl SwingUpTask for PendulumReward {
    fn state_dim(&self) -> usize {
        2
    }
    fn is_upright(&self, s: &[f64]) -> bool {
        s.len() == 2 && angle_normalize(s[0]).abs() < UPRIGHT_ANGLE
    }
}

/// The saturating cart-pole reward of PILCO and MC-PILCO, `exp(−d²/(2 σ_c²))` on the distance
/// `d` of the pole tip from its upright position above the origin (see the module docs). State
/// `(x, ẋ, φ, φ̇)`, `φ = 0` upright.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CartPoleReward {
    /// The pole length `l` of the tip position (m).
    pub pole_length: f64,
    /// The reward's width `σ_c` (m): PILCO's cart-pole uses 0.25 m (Deisenroth & Rasmussen
    /// 2011), narrow enough that the last 0.2 rad to upright still pays.
    pub width: f64,
}

impl CartPoleReward {
    /// PILCO's width, `σ_c = 0.25` m.
    pub const PILCO_WIDTH: f64 = 0.25;

    /// The reward of a state (after the step): `exp(−d²/(2 σ_c²))`.
    pub fn of_state(&self, s: &[f64]) -> f64 {
        if s.len() < 4 {
            return f64::NAN;
        }
        let l = self.pole_length;
        let dx = s[0] + l * s[2].sin();
        let dy = l * s[2].cos() - l;
        (-(dx * dx + dy * dy) / (2.0 * self.width * self.width)).exp()
    }
}

impl RewardFn for CartPoleReward {
    fn reward(&self, _s: &[f64], _a: &[f64], next: &[f64]) -> f64 {
        self.of_state(next)
    }
}

impl SwingUpTask for CartPoleReward {
    fn state_dim(&self) -> usize {
        4
    }
    fn is_upright(&self, s: &[f64]) -> bool {
        s.len() == 4 && angle_normalize(s[2]).abs() < UPRIGHT_ANGLE && s[0].abs() < CENTRED_CART
    }
}

/// The Furuta pendulum's saturating tip reward, `QubeSwingUp-v0`'s (see the module docs).
/// State `(θ_arm, α, θ̇_arm, α̇)`, `α = 0` upright.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FurutaReward;

impl RewardFn for FurutaReward {
    fn reward(&self, _s: &[f64], a: &[f64], next: &[f64]) -> f64 {
        if next.len() < 4 || a.is_empty() {
            return f64::NAN;
        }
        qube_reward([next[0], next[1], next[2], next[3]], a[0])
    }
}

impl SwingUpTask for FurutaReward {
    fn state_dim(&self) -> usize {
        4
    }
    fn is_upright(&self, s: &[f64]) -> bool {
        s.len() == 4 && angle_normalize(s[1]).abs() < UPRIGHT_ANGLE
    }
}

/// One of the three tasks, by value (what a [`crate::sim::Plant`] holds).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TaskReward {
    /// [`PendulumReward`].
    Pendulum(PendulumReward),
    /// [`CartPoleReward`].
    CartPole(CartPoleReward),
    /// [`FurutaReward`].
    Furuta(FurutaReward),
}

impl TaskReward {
    fn task(&self) -> &dyn SwingUpTask {
        match self {
            TaskReward::Pendulum(r) => r,
            TaskReward::CartPole(r) => r,
            TaskReward::Furuta(r) => r,
        }
    }
}

impl RewardFn for TaskReward {
    fn reward(&self, s: &[f64], a: &[f64], next: &[f64]) -> f64 {
        self.task().reward(s, a, next)
    }
}

impl SwingUpTask for TaskReward {
    fn state_dim(&self) -> usize {
        self.task().state_dim()
    }
    fn is_upright(&self, s: &[f64]) -> bool {
        self.task().is_upright(s)
    }
}

/// Check that `s` has `d_s` entries (for callers that want a typed error instead of `false`).
pub fn check_state_len(task: &dyn SwingUpTask, s: &[f64]) -> Result<()> {
    check_len("task state [d_s]", task.state_dim(), s.len())
}
