//! Differentiable simulators with physical parameters `θ`: the physics prior of SIM2GP.
//!
//! A [`Simulator`] is a discrete-time map `s' = f_θ(s, a)` with exact Jacobians `∂f/∂θ`,
//! `∂f/∂s`, `∂f/∂a` (forward-mode dual numbers or derived by hand, checked against finite
//! differences in the tests). States use raw angles; models that need `(sin, cos)` inputs encode
//! them ([`crate::data::Encoding`]).
//!
//! - [`dual`]: forward-mode dual numbers ([`Dual`]) and the [`Scalar`] trait each plant's
//!   equations are written against once ([`PlantEquations`]), so that [`Simulator::step`] runs
//!   them on `f64` and [`Simulator::step_jacobians`] on duals.
//! - [`pendulum`], [`cartpole`], [`furuta`]: the plants ([`Pendulum`], [`CartPole`],
//!   [`Furuta`]).
//! - [`reward`]: the known rewards and solve rules of the swing-up tasks ([`SwingUpTask`]).
//! - [`plant`]: the "real" system of each experiment ([`Plant`]): a simulator at true parameters
//!   the agent does not know, plus effects no simulator models, as a [`gprl_envs::Env`].
//!
//! `docs/design/sim2gp-plants.md` collects the equations, parameters and values.

pub mod cartpole;
pub mod dual;
pub mod furuta;
pub mod pendulum;
pub mod plant;
pub mod reward;

pub use cartpole::{CartPole, CartPoleConfig, Integrator};
pub use dual::{Dual, Scalar, JET};
pub use furuta::Furuta;
pub use pendulum::Pendulum;
pub use plant::{AnySimulator, Plant};
pub use reward::{CartPoleReward, FurutaReward, PendulumReward, SwingUpTask, TaskReward};

use crate::error::{ModelError, Result};

/// A differentiable simulator `s' = f_θ(s, a)` with physical parameters `θ`.
///
/// Layouts: `s` `[d_s]`, `a` `[d_a]`, `θ` `[d_θ]`; Jacobians row-major with one row per output
/// state entry: `∂f/∂θ` `[d_s, d_θ]`, `∂f/∂s` `[d_s, d_s]`, `∂f/∂a` `[d_s, d_a]`.
pub trait Simulator: Send + Sync {
    /// Name of the plant (`"pendulum"`, `"cartpole"`, `"furuta"`).
    fn name(&self) -> &'static str;
    /// State dimension `d_s`.
    fn state_dim(&self) -> usize;
    /// Action dimension `d_a`.
    fn action_dim(&self) -> usize;
    /// Seconds per step.
    fn dt(&self) -> f64;
    /// Names of the physical parameters, in the order of `θ`.
    fn param_names(&self) -> &[&'static str];
    /// The parameter values the simulator is built with (its nominal `θ`).
    fn params(&self) -> &[f64];
    /// Indices of the state entries that are angles.
    fn angle_dims(&self) -> &[usize];
    /// The action box `(low, high)`.
    fn action_bounds(&self) -> (Vec<f64>, Vec<f64>);
    /// `next = f_θ(s, a)`.
    fn step(&self, theta: &[f64], s: &[f64], a: &[f64], next: &mut [f64]) -> Result<()>;
    /// `next = f_θ(s, a)` and its Jacobians (any of the three outputs may be empty slices when the
    /// caller does not need it).
    #[allow(clippy::too_many_arguments)]
    fn step_jacobians(
        &self,
        theta: &[f64],
        s: &[f64],
        a: &[f64],
        next: &mut [f64],
        d_theta: &mut [f64],
        d_state: &mut [f64],
        d_action: &mut [f64],
    ) -> Result<()>;
    /// Parameter dimension `d_θ` (`params().len()`).
    fn param_dim(&self) -> usize {
        self.params().len()
    }
    /// `next = f_θ(s, a)` at the simulator's own (nominal) parameters [`Simulator::params`].
    fn step_nominal(&self, s: &[f64], a: &[f64], next: &mut [f64]) -> Result<()> {
        self.step(self.params(), s, a, next)
    }
}

/// The equations of one plant, written once for any [`Scalar`] (`f64` or [`Dual`]); a
/// simulator implements [`Simulator::step`] with [`eval_step`] and
/// [`Simulator::step_jacobians`] with [`eval_jacobians`]. Sizes are checked by those helpers
/// before [`PlantEquations::next_state`] runs, so it may index freely.
pub trait PlantEquations: Send + Sync {
    /// State dimension `d_s` (at most 8).
    const DS: usize;
    /// Action dimension `d_a` (at most 2).
    const DA: usize;
    /// Parameter dimension `d_θ` (at most 8; `d_θ + d_s + d_a <= JET`).
    const DP: usize;
    /// `next = f_θ(s, a)`: `theta` has `DP`, `s` and `next` `DS`, `a` `DA` entries.
    fn next_state<T: Scalar>(&self, theta: &[T], s: &[T], a: &[T], next: &mut [T]);
}

/// `Ok` when `got == expected`, [`ModelError::ShapeMismatch`] otherwise.
pub(crate) fn check_len(what: &'static str, expected: usize, got: usize) -> Result<()> {
    if got == expected {
        Ok(())
    } else {
        Err(ModelError::ShapeMismatch {
            what,
            expected,
            got,
        })
    }
}

fn check_inputs<P: PlantEquations>(
    theta: &[f64],
    s: &[f64],
    a: &[f64],
    next: &[f64],
) -> Result<()> {
    check_len("simulator θ [d_θ]", P::DP, theta.len())?;
    check_len("simulator state [d_s]", P::DS, s.len())?;
    check_len("simulator action [d_a]", P::DA, a.len())?;
    check_len("simulator next state [d_s]", P::DS, next.len())
}

/// [`Simulator::step`] from a plant's [`PlantEquations`], with shape checks.
pub fn eval_step<P: PlantEquations>(
    plant: &P,
    theta: &[f64],
    s: &[f64],
    a: &[f64],
    next: &mut [f64],
) -> Result<()> {
    check_inputs::<P>(theta, s, a, next)?;
    plant.next_state(theta, s, a, next);
    Ok(())
}

/// [`Simulator::step_jacobians`] from a plant's [`PlantEquations`]: one forward pass with
/// [`Dual<JET>`] numbers seeded on `θ`, `s` and `a` (in that order of directions), with shape
/// checks (each Jacobian output is empty or of its full size).
#[allow(clippy::too_many_arguments)]
pub fn eval_jacobians<P: PlantEquations>(
    plant: &P,
    theta: &[f64],
    s: &[f64],
    a: &[f64],
    next: &mut [f64],
    d_theta: &mut [f64],
    d_state: &mut [f64],
    d_action: &mut [f64],
) -> Result<()> {
    check_inputs::<P>(theta, s, a, next)?;
    let (ds, da, dp) = (P::DS, P::DA, P::DP);
    for (what, out, cols) in [
        ("∂f/∂θ [d_s, d_θ]", &*d_theta, dp),
        ("∂f/∂s [d_s, d_s]", &*d_state, ds),
        ("∂f/∂a [d_s, d_a]", &*d_action, da),
    ] {
        if !out.is_empty() {
            check_len(what, ds * cols, out.len())?;
        }
    }
    if dp + ds + da > JET || ds > 8 || da > 2 || dp > 8 {
        return Err(ModelError::InvalidConfig {
            field: "simulator dimensions",
            value: format!("d_θ {dp}, d_s {ds}, d_a {da}"),
            reason: "d_θ + d_s + d_a must be at most JET (12), d_s, d_θ <= 8, d_a <= 2",
        });
    }
    type D = Dual<JET>;
    let mut th = [D::constant(0.0); 8];
    let mut st = [D::constant(0.0); 8];
    let mut ac = [D::constant(0.0); 2];
    for (i, (x, &v)) in th.iter_mut().zip(theta).enumerate() {
        *x = D::variable(v, i);
    }
    for (i, (x, &v)) in st.iter_mut().zip(s).enumerate() {
        *x = D::variable(v, dp + i);
    }
    for (i, (x, &v)) in ac.iter_mut().zip(a).enumerate() {
        *x = D::variable(v, dp + ds + i);
    }
    let mut out = [D::constant(0.0); 8];
    plant.next_state(&th[..dp], &st[..ds], &ac[..da], &mut out[..ds]);
    for (r, o) in out[..ds].iter().enumerate() {
        next[r] = o.v;
        if !d_theta.is_empty() {
            d_theta[r * dp..(r + 1) * dp].copy_from_slice(&o.d[..dp]);
        }
        if !d_state.is_empty() {
            d_state[r * ds..(r + 1) * ds].copy_from_slice(&o.d[dp..dp + ds]);
        }
        if !d_action.is_empty() {
            d_action[r * da..(r + 1) * da].copy_from_slice(&o.d[dp + ds..dp + ds + da]);
        }
    }
    Ok(())
}

/// One classical fourth-order Runge–Kutta step of `ṡ = f(s)` with step `h` (Kutta 1901; e.g.
/// Hairer, Nørsett & Wanner, *Solving Ordinary Differential Equations I*, §II.1).
pub fn rk4_step<T: Scalar, const D: usize>(
    s: [T; D],
    h: f64,
    f: impl Fn(&[T; D]) -> [T; D],
) -> [T; D] {
    let add = |x: &[T; D], k: &[T; D], c: f64| {
        let mut y = *x;
        for (yi, ki) in y.iter_mut().zip(k) {
            *yi += ki.scale(c);
        }
        y
    };
    let k1 = f(&s);
    let k2 = f(&add(&s, &k1, h / 2.0));
    let k3 = f(&add(&s, &k2, h / 2.0));
    let k4 = f(&add(&s, &k3, h));
    let mut y = s;
    for i in 0..D {
        y[i] += (k1[i] + (k2[i] + k3[i]).scale(2.0) + k4[i]).scale(h / 6.0);
    }
    y
}

/// One explicit (forward) Euler step of `ṡ = f(s)` with step `h`: `s + h f(s)` (Gymnasium's
/// `kinematics_integrator = "euler"`).
pub fn euler_step<T: Scalar, const D: usize>(
    s: [T; D],
    h: f64,
    f: impl Fn(&[T; D]) -> [T; D],
) -> [T; D] {
    let k = f(&s);
    let mut y = s;
    for (yi, ki) in y.iter_mut().zip(k) {
        *yi += ki.scale(h);
    }
    y
}
