//! The nominal simulator as a dynamics model: the plant's equations at their (possibly wrong)
//! nominal parameters, with no epistemic uncertainty and an aleatoric noise `σ²` per output
//! estimated from the residuals `wrap(s' − f_θ₀(s, a))` of the data. The baseline SIM2GP must
//! beat: certainty-equivalent control on the uncalibrated physics model.

use std::sync::Arc;
use std::time::Instant;

use rand_chacha::ChaCha8Rng;

use crate::data::{wrap_angle, Transitions};
use crate::error::{ModelError, Result};
use crate::model::{BoxedStateModel, DynamicsModel, FitSummary};
use crate::sim::Simulator;
use crate::sim2gp::posterior::batch_len;
use crate::sim2gp::SimFunction;

/// The simulator at fixed parameters; `fit` only estimates the noise.
pub struct Nominal {
    sim: Arc<dyn Simulator>,
    theta: Vec<f64>,
    noise_floor: f64,
    noise_var: Option<Vec<f64>>,
}

impl Nominal {
    /// Restore [`DynamicsModel::state_json`]'s output (`d_s` positive finite variances).
    pub fn restore_state(&mut self, state: &serde_json::Value) -> Result<()> {
        if state.is_null() {
            self.noise_var = None;
            return Ok(());
        }
        #[derive(serde::Deserialize)]
        #[serde(deny_unknown_fields)]
        struct St {
            noise_var: Vec<f64>,
        }
        let st: St = serde_json::from_value(state.clone())?;
        crate::data::check_len(
            "model file noise_var",
            self.sim.state_dim(),
            st.noise_var.len(),
        )?;
        if st.noise_var.iter().any(|v| !(v.is_finite() && *v > 0.0)) {
            return Err(crate::ModelError::InvalidConfig {
                field: "model file noise_var",
                value: format!("{:?}", st.noise_var),
                reason: "variances must be positive and finite",
            });
        }
        self.noise_var = Some(st.noise_var);
        Ok(())
    }

    /// The simulator at its nominal parameters [`Simulator::params`], noise floor `1e-8`.
    pub fn new(sim: Arc<dyn Simulator>) -> Self {
        let theta = sim.params().to_vec();
        Self {
            sim,
            theta,
            noise_floor: 1e-8,
            noise_var: None,
        }
    }

    /// The simulator at `theta` instead (`d_θ` finite entries).
    pub fn with_params(sim: Arc<dyn Simulator>, theta: Vec<f64>) -> Result<Self> {
        crate::data::check_len("θ [d_θ]", sim.params().len(), theta.len())?;
        crate::data::check_finite("θ", &theta)?;
        Ok(Self {
            sim,
            theta,
            noise_floor: 1e-8,
            noise_var: None,
        })
    }

    /// The parameters the simulator runs at.
    pub fn theta(&self) -> &[f64] {
        &self.theta
    }
}

impl DynamicsModel for Nominal {
    fn name(&self) -> &'static str {
        "nominal"
    }

    fn state_dim(&self) -> usize {
        self.sim.state_dim()
    }

    fn action_dim(&self) -> usize {
        self.sim.action_dim()
    }

    /// `σ²_d = max(1e-8, mean_n r_{n,d}²)`; the objective is the mean squared residual.
    fn fit(&mut self, data: &Transitions, _rng: &mut ChaCha8Rng) -> Result<FitSummary> {
        let start = Instant::now();
        crate::sim2gp::check_data(&*self.sim, data)?;
        let ds = self.sim.state_dim();
        let angles = self.sim.angle_dims();
        let mut acc = vec![0.0; ds];
        let mut next = vec![0.0; ds];
        for i in 0..data.len() {
            let (s, a, obs) = data.row(i);
            self.sim.step(&self.theta, s, a, &mut next)?;
            for d in 0..ds {
                let r = obs[d] - next[d];
                let r = if angles.contains(&d) {
                    wrap_angle(r)
                } else {
                    r
                };
                acc[d] += r * r;
            }
        }
        let n = data.len().max(1) as f64;
        let var: Vec<f64> = acc.iter().map(|s| (s / n).max(self.noise_floor)).collect();
        let objective = var.iter().sum::<f64>() / ds.max(1) as f64;
        self.noise_var = Some(var);
        Ok(FitSummary {
            objective,
            iterations: 1,
            seconds: start.elapsed().as_secs_f64(),
        })
    }

    fn predict(
        &self,
        states: &[f64],
        actions: &[f64],
        mean: &mut [f64],
        cov: &mut [f64],
    ) -> Result<()> {
        let noise = self
            .noise_var
            .as_ref()
            .ok_or(ModelError::NotFitted { model: "nominal" })?;
        let (ds, da) = (self.sim.state_dim(), self.sim.action_dim());
        let k = batch_len(
            ds,
            da,
            states,
            actions,
            &[
                ("mean [K, d_s]", ds, mean.len()),
                ("cov [K, d_s, d_s]", ds * ds, cov.len()),
            ],
        )?;
        cov.fill(0.0);
        for i in 0..k {
            self.sim.step(
                &self.theta,
                &states[i * ds..(i + 1) * ds],
                &actions[i * da..(i + 1) * da],
                &mut mean[i * ds..(i + 1) * ds],
            )?;
            for d in 0..ds {
                cov[i * ds * ds + d * ds + d] = noise[d];
            }
        }
        Ok(())
    }

    /// The mean model: a point model has one function.
    fn sample(&self, _rng: &mut ChaCha8Rng) -> Result<BoxedStateModel> {
        self.mean_model()
    }

    fn mean_model(&self) -> Result<BoxedStateModel> {
        Ok(Box::new(SimFunction::nonlinear(
            self.sim.clone(),
            self.theta.clone(),
        )))
    }

    /// 0: no parameter uncertainty.
    fn effective_dim(&self, data: &Transitions) -> Result<f64> {
        crate::sim2gp::check_data(&*self.sim, data)?;
        Ok(0.0)
    }

    /// The fitted noise (the floor before a fit).
    /// The fitted noise variances (`{"noise_var": [...]}`), `null` before a fit.
    fn state_json(&self) -> Result<serde_json::Value> {
        Ok(match &self.noise_var {
            Some(v) => serde_json::json!({ "noise_var": v }),
            None => serde_json::Value::Null,
        })
    }
    fn noise_var(&self) -> Vec<f64> {
        self.noise_var
            .clone()
            .unwrap_or_else(|| vec![self.noise_floor; self.sim.state_dim()])
    }
}
