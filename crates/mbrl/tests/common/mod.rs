//! Test fixtures: a Bayesian linear dynamics model and a linear plant.
#![allow(dead_code)]

use gprl_control::dynamics::{RewardFn, StateModel};
use gprl_envs::{Action, Env, EnvError, Frame, Obs, Space, Step, Vector};
use gprl_mbrl::linalg::{chol_solve, cholesky, eye};
use gprl_mbrl::lq::BayesLinReg;
use gprl_models::{BoxedStateModel, DynamicsModel, FitSummary, ModelError, Transitions};
use rand::{Rng, SeedableRng};

use rand_chacha::ChaCha8Rng;

/// `s' = W [s; a; 1] + ε`, Bayesian linear regression with known noise (conjugate, so a fit is
/// exact and deterministic).
pub struct LinearModel {
    pub ds: usize,
    pub da: usize,
    pub noise_var: f64,
    pub blr: BayesLinReg,
    pub fitted: bool,
}

impl LinearModel {
    pub fn new(ds: usize, da: usize, noise_var: f64, prior_precision: f64) -> Self {
        Self {
            ds,
            da,
            noise_var,
            blr: BayesLinReg::new(ds + da + 1, ds, noise_var, prior_precision, None).unwrap(),
            fitted: false,
        }
    }
    fn features(&self, s: &[f64], a: &[f64]) -> Vec<f64> {
        let mut z = s.to_vec();
        z.extend_from_slice(a);
        z.push(1.0);
        z
    }
}

/// `s' = W [s; a; 1]` for a fixed `W [d_s, d_s + d_a + 1]`.
pub struct LinearStateModel {
    pub ds: usize,
    pub da: usize,
    pub w: Vec<f64>,
}

impl StateModel for LinearStateModel {
    fn state_dim(&self) -> usize {
        self.ds
    }
    fn action_dim(&self) -> usize {
        self.da
    }
    fn predict(
        &self,
        states: &[f64],
        actions: &[f64],
        next: &mut [f64],
        _rewards: &mut [f64],
    ) -> gprl_control::Result<()> {
        let p = self.ds + self.da + 1;
        for ((s, a), n) in states
            .chunks(self.ds)
            .zip(actions.chunks(self.da))
            .zip(next.chunks_mut(self.ds))
        {
            for (o, v) in n.iter_mut().enumerate() {
                let w = &self.w[o * p..(o + 1) * p];
                *v = w[..self.ds].iter().zip(s).map(|(a, b)| a * b).sum::<f64>()
                    + w[self.ds..self.ds + self.da]
                        .iter()
                        .zip(a)
                        .map(|(a, b)| a * b)
                        .sum::<f64>()
                    + w[p - 1];
            }
        }
        Ok(())
    }
}

fn merr(e: gprl_mbrl::MbrlError) -> ModelError {
    ModelError::InvalidConfig {
        field: "blr",
        value: e.to_string(),
        reason: "linear test model",
    }
}

impl DynamicsModel for LinearModel {
    fn name(&self) -> &'static str {
        "linear-blr"
    }
    fn state_dim(&self) -> usize {
        self.ds
    }
    fn action_dim(&self) -> usize {
        self.da
    }
    fn fit(
        &mut self,
        data: &Transitions,
        _rng: &mut ChaCha8Rng,
    ) -> gprl_models::Result<FitSummary> {
        data.validate()?;
        self.blr.reset();
        for i in 0..data.len() {
            let (s, a, n) = data.row(i);
            let z = self.features(s, a);
            self.blr.push(&z, n);
        }
        self.fitted = true;
        Ok(FitSummary {
            objective: 0.0,
            iterations: 1,
            seconds: 0.0,
        })
    }
    fn predict(
        &self,
        states: &[f64],
        actions: &[f64],
        mean: &mut [f64],
        cov: &mut [f64],
    ) -> gprl_models::Result<()> {
        let w = self.blr.mean().map_err(merr)?;
        let m = LinearStateModel {
            ds: self.ds,
            da: self.da,
            w,
        };
        m.predict(states, actions, mean, &mut [])
            .map_err(|e| ModelError::InvalidConfig {
                field: "predict",
                value: e.to_string(),
                reason: "linear test model",
            })?;
        let zs: Vec<f64> = states
            .chunks(self.ds)
            .zip(actions.chunks(self.da))
            .flat_map(|(s, a)| self.features(s, a))
            .collect();
        let ev = self.blr.epistemic_var(&zs).map_err(merr)?;
        cov.fill(0.0);
        let d = self.ds;
        for (k, v) in ev.iter().enumerate() {
            for i in 0..d {
                cov[k * d * d + i * d + i] = v + self.noise_var;
            }
        }
        Ok(())
    }
    fn sample(&self, rng: &mut ChaCha8Rng) -> gprl_models::Result<BoxedStateModel> {
        Ok(Box::new(LinearStateModel {
            ds: self.ds,
            da: self.da,
            w: self.blr.sample(rng).map_err(merr)?,
        }))
    }
    fn mean_model(&self) -> gprl_models::Result<BoxedStateModel> {
        Ok(Box::new(LinearStateModel {
            ds: self.ds,
            da: self.da,
            w: self.blr.mean().map_err(merr)?,
        }))
    }
    fn effective_dim(&self, _data: &Transitions) -> gprl_models::Result<f64> {
        // d̃ = d_s (p − λ tr Λ⁻¹) for the posterior precision Λ of the data last fitted.
        let p = self.blr.dim_in;
        let l = cholesky(&self.blr.precision, p).ok_or(ModelError::NotPositiveDefinite {
            what: "Λ",
            jitter: 0.0,
        })?;
        let inv = chol_solve(&l, p, &eye(p), p);
        let tr: f64 = (0..p).map(|i| inv[i * p + i]).sum();
        Ok(self.ds as f64 * (p as f64 - self.blr.prior_precision * tr))
    }
    fn noise_var(&self) -> Vec<f64> {
        vec![self.noise_var; self.ds]
    }
}

/// A double integrator `x' = x + dt v`, `v' = v + dt a`, `a ∈ [−1, 1]`, optional Gaussian
/// process noise (seeded by `reset`); reset to `x = 1`, `v = 0`.
#[derive(Clone)]
pub struct DoubleIntegrator {
    pub state: [f64; 2],
    pub dt: f64,
    pub noise: f64,
    pub rng: ChaCha8Rng,
}

impl DoubleIntegrator {
    pub fn new(noise: f64) -> Self {
        Self {
            state: [1.0, 0.0],
            dt: 0.1,
            noise,
            rng: ChaCha8Rng::seed_from_u64(0),
        }
    }
}

/// `−(x² + 0.1 v² + 0.01 a²)` of the state before the step.
pub struct QuadraticReward;

impl RewardFn for QuadraticReward {
    fn reward(&self, s: &[f64], a: &[f64], _next: &[f64]) -> f64 {
        -(s[0] * s[0] + 0.1 * s[1] * s[1] + 0.01 * a[0] * a[0])
    }
}

impl Env for DoubleIntegrator {
    fn id(&self) -> &str {
        "DoubleIntegrator-test"
    }
    fn reset(&mut self, seed: Option<u64>) -> gprl_envs::Result<Obs> {
        if let Some(s) = seed {
            self.rng = ChaCha8Rng::seed_from_u64(s);
        }
        self.state = [1.0, 0.0];
        Ok(self.observe())
    }
    fn step(&mut self, action: &Action) -> gprl_envs::Result<Step> {
        let Action::Continuous(a) = action else {
            return Err(EnvError::NonFinite { what: "action" });
        };
        let u = a.to_vec()[0].clamp(-1.0, 1.0);
        let s = self.state;
        let r = QuadraticReward.reward(&s, &[u], &s);
        let (n1, n2): (f64, f64) = if self.noise > 0.0 {
            (
                self.rng.sample(rand_distr::StandardNormal),
                self.rng.sample(rand_distr::StandardNormal),
            )
        } else {
            (0.0, 0.0)
        };
        self.state = [
            s[0] + self.dt * s[1] + self.noise * n1,
            s[1] + self.dt * u + self.noise * n2,
        ];
        Ok(Step {
            obs: self.observe(),
            reward: r,
            terminated: false,
            truncated: false,
        })
    }
    fn observation_space(&self) -> Space {
        Space::Box {
            low: vec![f64::NEG_INFINITY; 2],
            high: vec![f64::INFINITY; 2],
        }
    }
    fn action_space(&self) -> Space {
        Space::Box {
            low: vec![-1.0],
            high: vec![1.0],
        }
    }
    fn state(&self) -> Vec<f64> {
        self.state.to_vec()
    }
    fn set_state(&mut self, state: &[f64]) -> gprl_envs::Result<()> {
        self.state = [state[0], state[1]];
        Ok(())
    }
    fn observe(&self) -> Obs {
        Vector::from_slice(&self.state).expect("2 entries")
    }
    fn render(&self) -> Frame {
        Frame {
            width: 1,
            height: 1,
            rgb: vec![0; 3],
        }
    }
    fn boxed_clone(&self) -> Box<dyn Env> {
        Box::new(self.clone())
    }
    fn dt(&self) -> f64 {
        self.dt
    }
}
