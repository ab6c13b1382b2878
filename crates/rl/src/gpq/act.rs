//! Acting: the behaviour policy (thesis section 3.3) — Thompson sampling (argmax over actions of
//! **one** draw from the joint posterior of q(s, ·) over the actions of the state), UCB
//! (mean + β sd), ε-greedy with Stable-Baselines3's linear schedule, uniformly random start steps —
//! and the evaluation policy (the behaviour policy, Thompson, or greedy in the posterior mean).
//! GP-SARSA also records here the action actually taken, which completes the previous transition.

use super::agent::GpqAgent;
use super::config::{Algorithm, EvalPolicy};
use crate::agent::Mode;
use crate::error::Result;
use crate::exploration::{Exploration, LinearSchedule};
use rand::Rng;

impl GpqAgent {
    /// Posterior (mean, var) of q(s, a) for every action (the prior before the first refit).
    pub fn q_posterior(&self, s: &[f64]) -> Result<Vec<(f64, f64)>> {
        if self.models.is_empty() {
            return Ok(vec![
                (0.0, self.cfg.model.signal_variance());
                self.n_actions
            ]);
        }
        if self.models.len() == 1 {
            let x: Vec<f64> = (0..self.n_actions)
                .flat_map(|a| self.encode(s, a).1)
                .collect();
            let (m, v) = self.models[0].predict(&x)?;
            return Ok(m.into_iter().zip(v).collect());
        }
        (0..self.n_actions)
            .map(|a| {
                let (m, v) = self.models[a].predict(s)?;
                Ok((m[0], v[0]))
            })
            .collect()
    }

    /// Posterior means of q(s, a) for every action.
    fn mean_q(&self, s: &[f64]) -> Result<Vec<f64>> {
        Ok(self.q_posterior(s)?.into_iter().map(|(m, _)| m).collect())
    }

    /// One joint posterior draw of q(s, ·) over all actions.
    fn thompson(&mut self, s: &[f64]) -> Result<Vec<f64>> {
        if self.models.len() == 1 {
            let x: Vec<f64> = (0..self.n_actions)
                .flat_map(|a| self.encode(s, a).1)
                .collect();
            return self.models[0].sample_joint(&x, &mut self.rng);
        }
        let mut out = Vec::with_capacity(self.n_actions);
        for a in 0..self.n_actions {
            out.push(self.models[a].sample_joint(s, &mut self.rng)?[0]);
        }
        Ok(out)
    }

    /// The action `policy` picks at `s` (uniform before the first refit).
    pub(super) fn policy_action(&mut self, s: &[f64], policy: Exploration) -> Result<usize> {
        if self.models.is_empty() {
            return Ok(self.rng.random_range(0..self.n_actions));
        }
        let scores = match policy {
            Exploration::Thompson => self.thompson(s)?,
            Exploration::Ucb { beta } => self
                .q_posterior(s)?
                .into_iter()
                .map(|(m, v)| m + beta * v.max(0.0).sqrt())
                .collect(),
            Exploration::EpsilonGreedy { start, end, steps } => {
                let eps = LinearSchedule {
                    start,
                    end,
                    fraction: 1.0,
                }
                .value(self.steps as f64 / steps as f64);
                if self.rng.random::<f64>() < eps {
                    return Ok(self.rng.random_range(0..self.n_actions));
                }
                self.mean_q(s)?
            }
        };
        Ok(argmax(&scores))
    }

    /// The action at `obs` in `mode` (the checked entry of [`crate::agent::Agent::act`]).
    pub(super) fn choose(&mut self, obs: &[f64], mode: Mode) -> Result<usize> {
        let a = match mode {
            Mode::Explore if self.steps < self.cfg.random_starts => {
                self.rng.random_range(0..self.n_actions)
            }
            Mode::Explore => self.policy_action(obs, self.cfg.exploration)?,
            Mode::Evaluate => match self.cfg.eval_exploration {
                None => self.policy_action(obs, self.cfg.exploration)?,
                Some(EvalPolicy::Thompson) => self.policy_action(obs, Exploration::Thompson)?,
                Some(EvalPolicy::Greedy) => {
                    if self.models.is_empty() {
                        self.rng.random_range(0..self.n_actions)
                    } else {
                        argmax(&self.mean_q(obs)?)
                    }
                }
            },
        };
        if mode == Mode::Explore && self.cfg.algorithm == Algorithm::Sarsa {
            // SARSA: the action actually taken completes the previous transition of this episode.
            if let Some(p) = self.pending.last_mut() {
                if p.next_action.is_none() && !p.terminated && !p.truncated {
                    p.next_action = Some(a);
                }
            }
        }
        Ok(a)
    }
}

/// Index of the first maximum.
fn argmax(v: &[f64]) -> usize {
    let mut best = 0;
    for (i, x) in v.iter().enumerate() {
        if *x > v[best] {
            best = i;
        }
    }
    best
}
