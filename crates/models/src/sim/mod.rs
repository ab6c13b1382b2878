//! Differentiable simulators with physical parameters `θ`: the physics prior of SIM2GP.
//!
//! A [`Simulator`] is a discrete-time map `s' = f_θ(s, a)` with exact Jacobians `∂f/∂θ`,
//! `∂f/∂s`, `∂f/∂a` (forward-mode dual numbers or derived by hand, checked against finite
//! differences in the tests). States use raw angles; models that need `(sin, cos)` inputs encode
//! them ([`crate::data::Encoding`]).

use crate::error::Result;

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
}
