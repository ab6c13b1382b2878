//! Posterior function samples of SIM2GP as planner state models: one draw
//! `φ ~ N(φ_MAP, Σ_φ)`, fixed for the life of the sample, so that a rollout sees one function.

use std::sync::Arc;

use gprl_control::dynamics::StateModel;
use gprl_control::ControlError;

use crate::error::ModelError;
use crate::sim::Simulator;

use super::config::SampleKind;
use super::fit::point_jacobian;
use super::posterior::batch_len;

/// A [`ModelError`] as the planners' error type (shapes, non-finite entries and environment
/// errors keep their kind; anything else becomes a non-finite result of the model step).
pub fn to_control_error(e: ModelError) -> ControlError {
    match e {
        ModelError::ShapeMismatch {
            what,
            expected,
            got,
        } => ControlError::ShapeMismatch {
            op: what,
            expected,
            got,
        },
        ModelError::NonFinite { what, .. } => ControlError::NonFinite { what },
        ModelError::NotPositiveDefinite { what, jitter } => {
            ControlError::NotPositiveDefinite { what, jitter }
        }
        ModelError::Env(e) => ControlError::Env(e),
        _ => ControlError::NonFinite {
            what: "simulator step of a dynamics model",
        },
    }
}

/// One SIM2GP function: the simulator at fixed parameters ([`SampleKind::Nonlinear`]; also the
/// mean model, at `θ_MAP`) or the linearisation `f_MAP(x) + J(x) (φ − φ_MAP)`
/// ([`SampleKind::Linearised`]). Owns a clone of the simulator handle.
pub struct SimFunction {
    sim: Arc<dyn Simulator>,
    kind: SampleKind,
    /// The parameters the simulator runs at: the sample's `θ` (nonlinear) or `θ_MAP`
    /// (linearised).
    theta: Vec<f64>,
    /// `∂θ/∂φ` at `theta` (linearised only).
    chain: Vec<f64>,
    /// `φ − φ_MAP` (linearised only; empty otherwise).
    offset: Vec<f64>,
}

impl SimFunction {
    /// The simulator at `theta`.
    pub fn nonlinear(sim: Arc<dyn Simulator>, theta: Vec<f64>) -> Self {
        Self {
            sim,
            kind: SampleKind::Nonlinear,
            theta,
            chain: Vec::new(),
            offset: Vec::new(),
        }
    }

    /// The linearisation at `θ_MAP` moved by `offset = φ − φ_MAP`; `chain = ∂θ/∂φ` at `θ_MAP`.
    pub fn linearised(
        sim: Arc<dyn Simulator>,
        theta_map: Vec<f64>,
        chain: Vec<f64>,
        offset: Vec<f64>,
    ) -> Self {
        Self {
            sim,
            kind: SampleKind::Linearised,
            theta: theta_map,
            chain,
            offset,
        }
    }

    /// Which kind of function this is.
    pub fn kind(&self) -> SampleKind {
        self.kind
    }

    /// The physical parameters the simulator is evaluated at.
    pub fn theta(&self) -> &[f64] {
        &self.theta
    }

    fn predict_model(
        &self,
        states: &[f64],
        actions: &[f64],
        next: &mut [f64],
    ) -> crate::Result<()> {
        let (ds, da, p) = (
            self.sim.state_dim(),
            self.sim.action_dim(),
            self.theta.len(),
        );
        let k = batch_len(
            ds,
            da,
            states,
            actions,
            &[("next [K, d_s]", ds, next.len())],
        )?;
        let mut jac = vec![
            0.0;
            if self.kind == SampleKind::Linearised {
                ds * p
            } else {
                0
            }
        ];
        for i in 0..k {
            let (s, a) = (
                &states[i * ds..(i + 1) * ds],
                &actions[i * da..(i + 1) * da],
            );
            let out = &mut next[i * ds..(i + 1) * ds];
            match self.kind {
                SampleKind::Nonlinear => self.sim.step(&self.theta, s, a, out)?,
                SampleKind::Linearised => {
                    point_jacobian(&*self.sim, &self.theta, &self.chain, s, a, out, &mut jac)?;
                    for (d, o) in out.iter_mut().enumerate() {
                        *o += (0..p).map(|m| jac[d * p + m] * self.offset[m]).sum::<f64>();
                    }
                }
            }
        }
        Ok(())
    }
}

impl StateModel for SimFunction {
    fn state_dim(&self) -> usize {
        self.sim.state_dim()
    }

    fn action_dim(&self) -> usize {
        self.sim.action_dim()
    }

    fn predict(
        &self,
        states: &[f64],
        actions: &[f64],
        next: &mut [f64],
        _rewards: &mut [f64],
    ) -> gprl_control::Result<()> {
        self.predict_model(states, actions, next)
            .map_err(to_control_error)
    }
}
