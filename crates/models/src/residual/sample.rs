//! A residual model's function sample: a SIM2GP function plus an NLM `Δ` function.

use std::cell::RefCell;

use crate::model::BoxedStateModel;
use crate::nlm::NlmSample;
use crate::sim2gp::to_control_error;
use gprl_control::dynamics::StateModel;

thread_local! {
    static SCRATCH: RefCell<Vec<f64>> = const { RefCell::new(Vec::new()) };
}

/// `s' = f_SIM2GP(s, a) + Δ_NLM(s, a)`: one draw (or the mean) of each part, so the same
/// function on every call.
pub struct ResidualFunction {
    base: BoxedStateModel,
    delta: NlmSample,
    state_dim: usize,
}

impl ResidualFunction {
    /// The sum of `base` (next states) and `delta` (state differences).
    pub fn new(base: BoxedStateModel, delta: NlmSample, state_dim: usize) -> Self {
        Self {
            base,
            delta,
            state_dim,
        }
    }
}

impl StateModel for ResidualFunction {
    fn state_dim(&self) -> usize {
        self.state_dim
    }
    fn action_dim(&self) -> usize {
        self.base.action_dim()
    }
    fn predict(
        &self,
        states: &[f64],
        actions: &[f64],
        next: &mut [f64],
        rewards: &mut [f64],
    ) -> gprl_control::Result<()> {
        self.base.predict(states, actions, next, rewards)?;
        SCRATCH.with(|buf| {
            let mut d = buf.borrow_mut();
            d.clear();
            d.resize(next.len(), 0.0);
            self.delta
                .delta(states, actions, &mut d)
                .map_err(to_control_error)?;
            for (n, x) in next.iter_mut().zip(d.iter()) {
                *n += x;
            }
            Ok(())
        })
    }
}
