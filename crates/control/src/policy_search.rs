//! Episodic policy search with Monte Carlo posterior policy iteration (CoRL 2022,
//! `policy_search/`): an open-loop, time-indexed policy `a(t) = clip(mean_fn + φ(t)ᵀ W)` with
//! radial-basis or Fourier time features φ, searched over the weights `W ∈ R^{F×d}` with a full
//! Gaussian. Every candidate is one whole episode from the same seeded initial state.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use gprl_envs::{Env, Space};

use crate::dynamics::EnvDynamics;
use crate::error::{ControlError, Result};
use crate::metrics;
use crate::mpc::{rollout_cost, Rollouts};
use crate::priors::{Gaussian, Policy};
use crate::solver::{iterate, IterStats, MethodConfig, Workspace};

/// Time features of the policy.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FeatureKind {
    /// Normalised Gaussian bumps with centres spread evenly over the episode, width = spacing.
    Rbf,
    /// `[1, cos(2πkt/P), sin(2πkt/P)]`, k = 1..F/2, P = episode duration.
    Fourier,
}

/// Configuration of episodic policy search.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PolicySearchConfig {
    /// Environment (default `Pendulum-v1`).
    pub env: String,
    /// Method.
    pub method: MethodConfig,
    /// Feature family (default RBF).
    pub features: FeatureKind,
    /// Number of features F (default 20).
    pub n_features: usize,
    /// Samples per iteration (default 64).
    pub samples: usize,
    /// Iterations (default 50).
    pub iters: usize,
    /// Seed of the initial state and of the search.
    pub seed: u64,
    /// Initial standard deviation of the weights (default: half the action range).
    pub init_std: Option<f64>,
    /// Episode length (default 100 steps: an open-loop policy cannot hold an unstable
    /// equilibrium for long, so the default covers the swing-up; `None`: the env's time limit).
    pub episode_steps: Option<usize>,
    /// Rollout threads (default 1).
    pub threads: usize,
}

impl PolicySearchConfig {
    /// Defaults on Pendulum-v1.
    pub fn new(method: MethodConfig) -> Self {
        Self {
            env: "Pendulum-v1".into(),
            method,
            features: FeatureKind::Rbf,
            n_features: 20,
            samples: 64,
            iters: 50,
            seed: 0,
            init_std: None,
            episode_steps: Some(100),
            threads: 1,
        }
    }

    /// Range checks.
    pub fn validate(&self) -> Result<()> {
        self.method.validate(self.samples)?;
        let bad = |field: &'static str, v: String| {
            Err(ControlError::InvalidConfig {
                field,
                value: v,
                reason: "must be positive",
            })
        };
        if self.n_features == 0 {
            return bad("n_features", "0".into());
        }
        if self.iters == 0 {
            return bad("iters", "0".into());
        }
        if self.threads == 0 {
            return bad("threads", "0".into());
        }
        if let Some(s) = self.init_std {
            if !(s.is_finite() && s > 0.0) {
                return bad("init_std", s.to_string());
            }
        }
        Ok(())
    }
}

/// Result of policy search.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PolicySearchResult {
    /// Return of the mean policy after each iteration.
    pub return_trace: Vec<f64>,
    /// Iteration log.
    pub trace: Vec<IterStats>,
    /// Return of the final mean policy.
    pub final_return: f64,
    /// Its action sequence `[T][d]`.
    pub actions: Vec<Vec<f64>>,
    /// Smoothness of the final actions.
    pub smoothness: f64,
    /// Power of the final actions.
    pub power: f64,
}

/// Feature matrix `Φ [T, F]` (row-major) for `t = dt · index`.
pub fn features(kind: FeatureKind, n_features: usize, steps: usize, dt: f64) -> Vec<f64> {
    let dur = dt * steps as f64;
    let mut phi = vec![0.0; steps * n_features];
    for i in 0..steps {
        let t = dt * i as f64;
        let row = &mut phi[i * n_features..(i + 1) * n_features];
        match kind {
            FeatureKind::Rbf => {
                let h = dur / (n_features.max(2) - 1) as f64;
                let mut s = 0.0;
                for (f, v) in row.iter_mut().enumerate() {
                    let c = h * f as f64;
                    *v = (-0.5 * ((t - c) / h).powi(2)).exp();
                    s += *v;
                }
                row.iter_mut().for_each(|v| *v /= s);
            }
            FeatureKind::Fourier => {
                for (f, v) in row.iter_mut().enumerate() {
                    let k = f.div_ceil(2) as f64;
                    let ph = 2.0 * std::f64::consts::PI * k * t / dur;
                    *v = if f == 0 {
                        1.0
                    } else if f % 2 == 1 {
                        ph.cos()
                    } else {
                        ph.sin()
                    };
                }
            }
        }
    }
    phi
}

/// Run episodic policy search.
pub fn policy_search(cfg: &PolicySearchConfig) -> Result<PolicySearchResult> {
    cfg.validate()?;
    let mut env: Box<dyn Env> = gprl_envs::make(&cfg.env)?;
    env.reset(Some(cfg.seed))?;
    let (lo, hi) = match env.action_space() {
        Space::Box { low, high } => (low, high),
        _ => {
            return Err(ControlError::UnsupportedActionSpace {
                env: cfg.env.clone(),
            })
        }
    };
    let d = lo.len();
    let dt = env.dt();
    let steps = cfg.episode_steps.unwrap_or_else(|| {
        gprl_envs::registry::max_episode_steps(&cfg.env)
            .unwrap_or(200)
            .min(1000)
    });
    let f = cfg.n_features;
    let phi = features(cfg.features, f, steps, dt);
    let mean_fn: Vec<f64> = (0..d).map(|j| 0.5 * (lo[j] + hi[j])).collect();
    let std0 = cfg.init_std.unwrap_or(0.5 * (hi[0] - lo[0]));
    let mut policy = Policy::Gaussian(Gaussian::isotropic(vec![0.0; f * d], std0 * std0, false)?);
    let to_actions = |w: &[f64], out: &mut [f64]| {
        for i in 0..steps {
            for j in 0..d {
                let mut a = mean_fn[j];
                for k in 0..f {
                    a += phi[i * f + k] * w[k * d + j];
                }
                out[i * d + j] = a.clamp(lo[j], hi[j]);
            }
        }
    };
    let rollouts = Rollouts::new(cfg.threads);
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed ^ 0x5eed);
    let mut ws = Workspace::default();
    let n = steps * d;
    let mut acts = Vec::new();
    let mut trace = Vec::new();
    let mut return_trace = Vec::new();
    let snap: &dyn Env = &*env;
    let model = EnvDynamics::new(snap)?;
    for it in 0..cfg.iters {
        let mut failed = None;
        let st = {
            let mut eval = |ws_: &[f64], cs: &mut [f64]| {
                let k = cs.len();
                acts.resize(k * n, 0.0);
                for s in 0..k {
                    to_actions(
                        &ws_[s * f * d..(s + 1) * f * d],
                        &mut acts[s * n..(s + 1) * n],
                    );
                }
                if let Err(e) = rollouts.evaluate(&model, &acts, cs) {
                    cs.fill(f64::NAN);
                    failed.get_or_insert(e);
                }
            };
            iterate(
                &mut policy,
                &cfg.method,
                cfg.method.population(cfg.samples, it),
                it,
                &mut rng,
                None,
                &mut ws,
                &mut eval,
            )
        };
        if let Some(e) = failed {
            return Err(e);
        }
        trace.push(st?);
        let mut a = vec![0.0; n];
        to_actions(&policy.mean(), &mut a);
        return_trace.push(-rollout_cost(&mut *snap.boxed_clone(), &a, d));
    }
    let mut a = vec![0.0; n];
    to_actions(&policy.mean(), &mut a);
    let final_return = -rollout_cost(&mut *snap.boxed_clone(), &a, d);
    Ok(PolicySearchResult {
        return_trace,
        trace,
        final_return,
        smoothness: metrics::smoothness(&a, d, dt),
        power: metrics::power(&a, d),
        actions: a.chunks(d).map(|c| c.to_vec()).collect(),
    })
}
