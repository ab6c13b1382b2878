//! Planning models built from a posterior for the MPC planners ([`gprl_control::dynamics`]):
//!
//! - [`KSampleDynamics`]: `K` posterior function samples; the cost of an action sequence is the
//!   mean over the `K` sampled models of its cost (`−Σ r`) on each, so a planner with `K_plan`
//!   candidate sequences runs `K × K_plan` rollouts per iteration. Each sample's rollout is a
//!   [`VectorDynamics`] rollout, so `K = 1` gives the costs of PSRL's single sample bit for bit.
//! - [`PsalDynamics`]: posterior sampling active learning's exploration objective — the state is
//!   propagated by the model's predictive mean ([`DynamicsModel::predict`]), and each step earns
//!   the uncertainty of the prediction ([`PsalObjective`]) plus `reward_weight` times the known
//!   reward.

use gprl_control::dynamics::{
    rollout_batched, BatchStep, Dynamics, Reward, RewardFn, VectorDynamics,
};
use gprl_control::Result as ControlResult;
use gprl_models::{BoxedStateModel, DynamicsModel};

use crate::config::PsalObjective;
use crate::linalg::{chol_logdet, cholesky, symmetrize};

/// The mean cost over `K` sampled state models (K-sample PSRL). See the module docs.
pub struct KSampleDynamics<'a> {
    models: &'a [BoxedStateModel],
    reward: &'a dyn RewardFn,
    low: &'a [f64],
    high: &'a [f64],
    dt: f64,
    state: Vec<f64>,
    steps_left: Option<usize>,
}

impl<'a> KSampleDynamics<'a> {
    /// `models` (at least one) with the known `reward`, action box `low`/`high`, step `dt`, at
    /// `state`. Errors (as [`VectorDynamics::new`] does) on mismatched dimensions, a
    /// non-positive `dt`, or no models.
    pub fn new(
        models: &'a [BoxedStateModel],
        reward: &'a dyn RewardFn,
        low: &'a [f64],
        high: &'a [f64],
        dt: f64,
        state: Vec<f64>,
    ) -> ControlResult<Self> {
        if models.is_empty() {
            return Err(gprl_control::ControlError::InvalidConfig {
                field: "k",
                value: "0".into(),
                reason: "K-sample planning needs at least one model",
            });
        }
        for m in models {
            VectorDynamics::new(
                m.as_ref(),
                Reward::Known(reward),
                low,
                high,
                dt,
                state.clone(),
            )?;
        }
        Ok(Self {
            models,
            reward,
            low,
            high,
            dt,
            state,
            steps_left: None,
        })
    }

    /// Truncate every rollout after `steps` steps (the plant's remaining time).
    pub fn with_steps_left(mut self, steps: usize) -> Self {
        self.steps_left = Some(steps);
        self
    }

    fn vector(&self, m: &'a BoxedStateModel) -> ControlResult<VectorDynamics<'a>> {
        let v = VectorDynamics::new(
            m.as_ref(),
            Reward::Known(self.reward),
            self.low,
            self.high,
            self.dt,
            self.state.clone(),
        )?;
        Ok(match self.steps_left {
            Some(n) => v.with_steps_left(n),
            None => v,
        })
    }
}

impl Dynamics for KSampleDynamics<'_> {
    fn name(&self) -> &str {
        "vector-state model"
    }
    fn action_dim(&self) -> usize {
        self.low.len()
    }
    fn action_bounds(&self) -> (&[f64], &[f64]) {
        (self.low, self.high)
    }
    fn dt(&self) -> f64 {
        self.dt
    }
    fn rollout_costs(&self, samples: &[f64], costs: &mut [f64]) -> ControlResult<()> {
        let k = self.models.len();
        self.vector(&self.models[0])?
            .rollout_costs(samples, costs)?;
        if k > 1 {
            let mut tmp = vec![0.0; costs.len()];
            for m in &self.models[1..] {
                self.vector(m)?.rollout_costs(samples, &mut tmp)?;
                for (c, t) in costs.iter_mut().zip(&tmp) {
                    *c += t;
                }
            }
        }
        let kf = k as f64;
        costs.iter_mut().for_each(|c| *c /= kf);
        Ok(())
    }
}

/// PSAL's exploration objective as a [`Dynamics`]: see the module docs and [`PsalObjective`].
/// Step rewards are `u(s, a) + w · r(s, a, s')` with `u` the uncertainty measure and `s'` the
/// predictive mean; a step whose prediction fails (or whose covariance is not positive definite
/// under [`PsalObjective::LogDet`]) ends its row with a NaN reward.
pub struct PsalDynamics<'a> {
    model: &'a dyn DynamicsModel,
    reward: &'a dyn RewardFn,
    reward_weight: f64,
    objective: PsalObjective,
    low: &'a [f64],
    high: &'a [f64],
    dt: f64,
    state: Vec<f64>,
    steps_left: Option<usize>,
    noise_offset: f64,
}

/// The batch state of a [`PsalDynamics`] rollout.
pub struct PsalBatch {
    states: Vec<f64>,
    next: Vec<f64>,
    cov: Vec<f64>,
    steps: usize,
}

impl<'a> PsalDynamics<'a> {
    /// PSAL on `model` at `state`, with the known `reward` weighted by `reward_weight`.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        model: &'a dyn DynamicsModel,
        reward: &'a dyn RewardFn,
        reward_weight: f64,
        objective: PsalObjective,
        low: &'a [f64],
        high: &'a [f64],
        dt: f64,
        state: Vec<f64>,
    ) -> Self {
        let nv = model.noise_var();
        let noise_offset = match objective {
            PsalObjective::LogDet => nv.iter().map(|v| v.max(1e-300).ln()).sum(),
            PsalObjective::Trace => nv.iter().sum(),
        };
        Self {
            model,
            reward,
            reward_weight,
            objective,
            low,
            high,
            dt,
            state,
            steps_left: None,
            noise_offset,
        }
    }

    /// Truncate every rollout after `steps` steps.
    pub fn with_steps_left(mut self, steps: usize) -> Self {
        self.steps_left = Some(steps);
        self
    }

    /// The uncertainty measure of one predictive covariance `[d_s, d_s]` (NaN if undefined).
    pub fn uncertainty(&self, cov: &[f64]) -> f64 {
        let d = self.state.len();
        match self.objective {
            PsalObjective::LogDet => {
                let mut c = cov.to_vec();
                symmetrize(&mut c, d);
                match cholesky(&c, d) {
                    Some(l) => 0.5 * (chol_logdet(&l, d) - self.noise_offset),
                    None => f64::NAN,
                }
            }
            PsalObjective::Trace => (0..d).map(|i| cov[i * d + i]).sum::<f64>() - self.noise_offset,
        }
    }
}

impl Dynamics for PsalDynamics<'_> {
    fn name(&self) -> &str {
        "psal"
    }
    fn action_dim(&self) -> usize {
        self.low.len()
    }
    fn action_bounds(&self) -> (&[f64], &[f64]) {
        (self.low, self.high)
    }
    fn dt(&self) -> f64 {
        self.dt
    }
    fn rollout_costs(&self, samples: &[f64], costs: &mut [f64]) -> ControlResult<()> {
        rollout_batched(self, samples, costs)
    }
}

impl BatchStep for PsalDynamics<'_> {
    type Batch = PsalBatch;

    fn start(&self, k: usize) -> ControlResult<PsalBatch> {
        let d = self.state.len();
        Ok(PsalBatch {
            states: self.state.repeat(k),
            next: vec![0.0; k * d],
            cov: vec![0.0; k * d * d],
            steps: 0,
        })
    }

    fn step_batch(
        &self,
        b: &mut PsalBatch,
        actions: &[f64],
        rewards: &mut [f64],
        done: &mut [bool],
    ) -> ControlResult<()> {
        let (ds, da) = (self.state.len(), self.low.len());
        let ok = self
            .model
            .predict(&b.states, actions, &mut b.next, &mut b.cov)
            .is_ok();
        b.steps += 1;
        let truncated = self.steps_left.is_some_and(|n| b.steps >= n);
        for i in 0..done.len() {
            if done[i] {
                continue;
            }
            if !ok {
                rewards[i] = f64::NAN;
                done[i] = true;
                continue;
            }
            let s = &b.states[i * ds..(i + 1) * ds];
            let a = &actions[i * da..(i + 1) * da];
            let next = &b.next[i * ds..(i + 1) * ds];
            let mut r = self.uncertainty(&b.cov[i * ds * ds..(i + 1) * ds * ds]);
            if self.reward_weight != 0.0 {
                r += self.reward_weight * self.reward.reward(s, a, next);
            }
            rewards[i] = r;
            done[i] = truncated || self.reward.terminated(next) || !r.is_finite();
            b.states[i * ds..(i + 1) * ds].copy_from_slice(&b.next[i * ds..(i + 1) * ds]);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use gprl_control::dynamics::StateModel;

    /// `s' = 0.9 s + a` on one state.
    struct Lin;
    impl StateModel for Lin {
        fn state_dim(&self) -> usize {
            1
        }
        fn action_dim(&self) -> usize {
            1
        }
        fn predict(
            &self,
            s: &[f64],
            a: &[f64],
            next: &mut [f64],
            _r: &mut [f64],
        ) -> ControlResult<()> {
            for ((s, a), n) in s.iter().zip(a).zip(next.iter_mut()) {
                *n = 0.9 * s + a;
            }
            Ok(())
        }
    }
    struct NegSq;
    impl RewardFn for NegSq {
        fn reward(&self, s: &[f64], _a: &[f64], _n: &[f64]) -> f64 {
            -s[0] * s[0]
        }
    }

    #[test]
    fn k_copies_of_one_model_cost_what_the_model_costs() {
        let (lo, hi) = ([-1.0], [1.0]);
        let one: Vec<BoxedStateModel> = vec![Box::new(Lin)];
        let three: Vec<BoxedStateModel> = vec![Box::new(Lin), Box::new(Lin), Box::new(Lin)];
        let samples = [0.1, -0.2, 0.3, 0.5, 0.5, -1.0];
        let v = VectorDynamics::new(&Lin, Reward::Known(&NegSq), &lo, &hi, 0.1, vec![1.0])
            .unwrap()
            .with_steps_left(2);
        let mut want = [0.0; 2];
        v.rollout_costs(&samples, &mut want).unwrap();
        for models in [&one, &three] {
            let k = KSampleDynamics::new(models, &NegSq, &lo, &hi, 0.1, vec![1.0])
                .unwrap()
                .with_steps_left(2);
            let mut got = [0.0; 2];
            k.rollout_costs(&samples, &mut got).unwrap();
            for (g, w) in got.iter().zip(&want) {
                assert!((g - w).abs() <= 1e-12 * w.abs(), "{got:?} vs {want:?}");
            }
            if models.len() == 1 {
                assert_eq!(got, want, "K = 1 is bit for bit");
            }
        }
        assert!(KSampleDynamics::new(&[], &NegSq, &lo, &hi, 0.1, vec![1.0]).is_err());
    }
}
