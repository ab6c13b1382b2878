//! PSRL on a tabular MDP (Osband, Russo & Van Roy 2013) and an ε-greedy certainty-equivalent
//! baseline, with the regret of each episode measured against the true optimal value.
//!
//! Prior: each transition row `P(· | s, a) ~ Dirichlet(α₀ 1)`; each mean reward either
//! ([`RewardPrior::KnownVariance`]) `R(s, a) ~ N(μ₀, 1/τ₀)` with the reward noise variance `σ_r²`
//! known (the conjugate Normal–Normal update: precision `τ₀ + n/σ_r²`, mean
//! `(τ₀ μ₀ + Σ r / σ_r²) / precision`), or ([`RewardPrior::NormalGamma`]) with the noise
//! precision `λ` unknown, `λ ~ Gamma(a₀, b₀)`, `R | λ ~ N(μ₀, 1/(τ₀ λ))` (the conjugate
//! Normal–Gamma update: `τ_n = τ₀ + n`, `μ_n = (τ₀ μ₀ + Σ r)/τ_n`, `a_n = a₀ + n/2`,
//! `b_n = b₀ + ½ Σ (r − r̄)² + τ₀ n (r̄ − μ₀)² / (2 τ_n)`).
//!
//! Regret of episode `k` is the expected one, `V*_0(ρ) − V^{π_k}_0(ρ)` in the true MDP, for the
//! policy `π_k` followed in that episode (no sampling noise from the episode's own rollout).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Gamma, StandardNormal};
use serde::{Deserialize, Serialize};

use super::mdp::{dirichlet, TabularMdp};
use crate::error::{MbrlError, Result};

/// The posterior of a tabular PSRL agent: Dirichlet counts and Gaussian reward statistics.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TabularPosterior {
    /// `S`.
    pub n_states: usize,
    /// `A`.
    pub n_actions: usize,
    /// Horizon `τ` of the sampled MDPs.
    pub horizon: usize,
    /// Dirichlet prior concentration `α₀` per next state.
    pub alpha0: f64,
    /// Prior mean reward `μ₀`.
    pub mu0: f64,
    /// Prior precision of a mean reward `τ₀`.
    pub tau0: f64,
    /// Known reward noise variance `σ_r²`.
    pub reward_var: f64,
    /// The reward prior.
    pub reward_prior: RewardPrior,
    /// Transition counts `[S, A, S]`.
    pub counts: Vec<f64>,
    /// Visits `[S, A]`.
    pub visits: Vec<f64>,
    /// Reward sums `[S, A]`.
    pub reward_sum: Vec<f64>,
    /// Reward sums of squares `[S, A]`.
    pub reward_sq_sum: Vec<f64>,
    /// Initial distribution (known; the regret is over the dynamics and rewards).
    pub init: Vec<f64>,
}

impl TabularPosterior {
    /// The prior.
    pub fn new(
        n_states: usize,
        n_actions: usize,
        horizon: usize,
        cfg: &TabularConfig,
        init: Vec<f64>,
    ) -> Self {
        let sa = n_states * n_actions;
        Self {
            n_states,
            n_actions,
            horizon,
            alpha0: cfg.alpha0,
            mu0: cfg.mu0,
            tau0: cfg.tau0,
            reward_var: cfg.reward_var,
            reward_prior: cfg.reward_prior,
            counts: vec![0.0; sa * n_states],
            visits: vec![0.0; sa],
            reward_sum: vec![0.0; sa],
            reward_sq_sum: vec![0.0; sa],
            init,
        }
    }

    /// Add one transition.
    pub fn update(&mut self, s: usize, a: usize, r: f64, next: usize) {
        let i = s * self.n_actions + a;
        self.counts[i * self.n_states + next] += 1.0;
        self.visits[i] += 1.0;
        self.reward_sum[i] += r;
        self.reward_sq_sum[i] += r * r;
    }

    /// Posterior mean and variance of `R(s, a)` under the known-variance prior (under the
    /// Normal–Gamma prior: the mean `μ_n` and `b_n / (a_n τ_n)`, the variance's scale).
    pub fn reward_posterior(&self, s: usize, a: usize) -> (f64, f64) {
        let i = s * self.n_actions + a;
        match self.reward_prior {
            RewardPrior::KnownVariance => {
                let prec = self.tau0 + self.visits[i] / self.reward_var;
                (
                    (self.tau0 * self.mu0 + self.reward_sum[i] / self.reward_var) / prec,
                    1.0 / prec,
                )
            }
            RewardPrior::NormalGamma { .. } => {
                let (mu, tau, a_n, b_n) = self.normal_gamma(i);
                (mu, b_n / (a_n * tau))
            }
        }
    }

    /// `(μ_n, τ_n, a_n, b_n)` of row `i` under the Normal–Gamma prior.
    fn normal_gamma(&self, i: usize) -> (f64, f64, f64, f64) {
        let RewardPrior::NormalGamma { shape, rate } = self.reward_prior else {
            return (self.mu0, self.tau0, 1.0, 1.0);
        };
        let n = self.visits[i];
        let tau = self.tau0 + n;
        let mu = (self.tau0 * self.mu0 + self.reward_sum[i]) / tau;
        let mean = if n > 0.0 { self.reward_sum[i] / n } else { 0.0 };
        let ss = (self.reward_sq_sum[i] - n * mean * mean).max(0.0);
        let b = rate + 0.5 * ss + self.tau0 * n * (mean - self.mu0).powi(2) / (2.0 * tau);
        (mu, tau, shape + 0.5 * n, b)
    }

    fn sample_reward(&self, i: usize, rng: &mut ChaCha8Rng) -> f64 {
        let z: f64 = rng.sample(StandardNormal);
        match self.reward_prior {
            RewardPrior::KnownVariance => {
                let (m, v) = self.reward_posterior(i / self.n_actions, i % self.n_actions);
                m + v.sqrt() * z
            }
            RewardPrior::NormalGamma { .. } => {
                let (mu, tau, a_n, b_n) = self.normal_gamma(i);
                let lambda = Gamma::new(a_n, 1.0 / b_n)
                    .map(|g| g.sample(rng))
                    .unwrap_or(1.0)
                    .max(1e-300);
                mu + z / (tau * lambda).sqrt()
            }
        }
    }

    /// One MDP from the posterior (transition rows from their Dirichlets, mean rewards from
    /// their Gaussians).
    pub fn sample(&self, rng: &mut ChaCha8Rng) -> TabularMdp {
        let (n, a_n) = (self.n_states, self.n_actions);
        let mut p = Vec::with_capacity(n * a_n * n);
        let mut r = Vec::with_capacity(n * a_n);
        for i in 0..n * a_n {
            let alpha: Vec<f64> = self.counts[i * n..(i + 1) * n]
                .iter()
                .map(|c| c + self.alpha0)
                .collect();
            p.extend(dirichlet(&alpha, rng));
            r.push(self.sample_reward(i, rng));
        }
        self.mdp(p, r)
    }

    /// The posterior mean MDP (certainty equivalence).
    pub fn mean(&self) -> TabularMdp {
        let (n, a_n) = (self.n_states, self.n_actions);
        let mut p = Vec::with_capacity(n * a_n * n);
        let mut r = Vec::with_capacity(n * a_n);
        for i in 0..n * a_n {
            let row = &self.counts[i * n..(i + 1) * n];
            let tot: f64 = row.iter().sum::<f64>() + self.alpha0 * n as f64;
            p.extend(row.iter().map(|c| (c + self.alpha0) / tot));
            r.push(self.reward_posterior(i / a_n, i % a_n).0);
        }
        self.mdp(p, r)
    }

    fn mdp(&self, p: Vec<f64>, r: Vec<f64>) -> TabularMdp {
        TabularMdp {
            n_states: self.n_states,
            n_actions: self.n_actions,
            horizon: self.horizon,
            p,
            r,
            reward_std: 0.0,
            init: self.init.clone(),
        }
    }
}

/// The prior on the mean rewards.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum RewardPrior {
    /// `N(μ₀, 1/τ₀)` with the noise variance `reward_var` known.
    #[default]
    KnownVariance,
    /// Normal–Gamma: noise precision `λ ~ Gamma(shape, rate)`, mean `N(μ₀, 1/(τ₀ λ))`.
    NormalGamma {
        /// Gamma shape `a₀`.
        shape: f64,
        /// Gamma rate `b₀`.
        rate: f64,
    },
}

/// Which agent [`run_tabular`] runs.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum TabularAgent {
    /// Posterior sampling: one sampled MDP per episode, solved by backward induction.
    Psrl,
    /// Certainty equivalence with fixed exploration: the mean MDP's optimal policy, each
    /// action replaced by a uniform one with probability `epsilon`.
    EpsilonGreedy {
        /// Exploration probability.
        epsilon: f64,
    },
}

/// Configuration of [`run_tabular`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TabularConfig {
    /// The agent.
    pub agent: TabularAgent,
    /// Episodes.
    pub episodes: usize,
    /// Dirichlet prior concentration `α₀` (1: flat).
    pub alpha0: f64,
    /// Prior mean reward `μ₀`.
    pub mu0: f64,
    /// Prior precision of a mean reward `τ₀`.
    pub tau0: f64,
    /// Known reward noise variance `σ_r²` the agent assumes (known-variance prior).
    pub reward_var: f64,
    /// The reward prior (default: known variance).
    #[serde(default)]
    pub reward_prior: RewardPrior,
    /// Seed of the agent's and the MDP's randomness.
    pub seed: u64,
}

impl TabularConfig {
    /// PSRL with a flat Dirichlet, `N(0, 1)` reward prior, `σ_r² = 1`.
    pub fn new(agent: TabularAgent, episodes: usize, seed: u64) -> Self {
        Self {
            agent,
            episodes,
            alpha0: 1.0,
            mu0: 0.0,
            tau0: 1.0,
            reward_var: 1.0,
            reward_prior: RewardPrior::KnownVariance,
            seed,
        }
    }

    /// Range checks.
    pub fn validate(&self) -> Result<()> {
        let bad = |field, value: f64, reason| {
            Err(MbrlError::InvalidConfig {
                field,
                value: value.to_string(),
                reason,
            })
        };
        if self.episodes == 0 {
            return bad("episodes", 0.0, "must be at least 1");
        }
        for (f, v) in [
            ("alpha0", self.alpha0),
            ("tau0", self.tau0),
            ("reward_var", self.reward_var),
        ] {
            if !(v > 0.0 && v.is_finite()) {
                return bad(f, v, "must be positive and finite");
            }
        }
        if let RewardPrior::NormalGamma { shape, rate } = self.reward_prior {
            for (f, v) in [("reward_prior.shape", shape), ("reward_prior.rate", rate)] {
                if !(v > 0.0 && v.is_finite()) {
                    return bad(f, v, "must be positive and finite");
                }
            }
        }
        if !self.mu0.is_finite() {
            return bad("mu0", self.mu0, "must be finite");
        }
        if let TabularAgent::EpsilonGreedy { epsilon } = self.agent {
            if !(0.0..=1.0).contains(&epsilon) {
                return bad("epsilon", epsilon, "must lie in [0, 1]");
            }
        }
        Ok(())
    }
}

/// What [`run_tabular`] returns.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TabularRun {
    /// The true optimal value `V*_0(ρ)`.
    pub optimal_value: f64,
    /// Expected regret of each episode, `V*_0(ρ) − V^{π_k}_0(ρ)`.
    pub regret: Vec<f64>,
    /// Cumulative regret after each episode.
    pub cumulative_regret: Vec<f64>,
    /// Realised return of each episode.
    pub returns: Vec<f64>,
}

/// Run `cfg.agent` for `cfg.episodes` episodes on the true MDP `mdp`.
pub fn run_tabular(mdp: &TabularMdp, cfg: &TabularConfig) -> Result<TabularRun> {
    mdp.validate()?;
    cfg.validate()?;
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
    let mut post = TabularPosterior::new(
        mdp.n_states,
        mdp.n_actions,
        mdp.horizon,
        cfg,
        mdp.init.clone(),
    );
    let optimal_value = mdp.solve().initial_value(&mdp.init);
    let mut out = TabularRun {
        optimal_value,
        regret: Vec::with_capacity(cfg.episodes),
        cumulative_regret: Vec::with_capacity(cfg.episodes),
        returns: Vec::with_capacity(cfg.episodes),
    };
    let mut cum = 0.0;
    for _ in 0..cfg.episodes {
        let (policy, eps) = match cfg.agent {
            TabularAgent::Psrl => (post.sample(&mut rng).solve().policy, 0.0),
            TabularAgent::EpsilonGreedy { epsilon } => (post.mean().solve().policy, epsilon),
        };
        // Expected regret of the policy actually followed (ε-mixed for the baseline).
        let value = if eps > 0.0 {
            mixed_value(mdp, &policy, eps)
        } else {
            mdp.evaluate(&policy).initial_value(&mdp.init)
        };
        let regret = optimal_value - value;
        cum += regret;
        out.regret.push(regret);
        out.cumulative_regret.push(cum);
        let mut s = mdp.sample_init(&mut rng);
        let mut ret = 0.0;
        for row in policy.iter().take(mdp.horizon) {
            let a = if eps > 0.0 && rng.random::<f64>() < eps {
                rng.random_range(0..mdp.n_actions)
            } else {
                row[s]
            };
            let (r, next) = mdp.step(s, a, &mut rng);
            post.update(s, a, r, next);
            ret += r;
            s = next;
        }
        out.returns.push(ret);
    }
    Ok(out)
}

/// Value from `ρ` of the stochastic policy "`policy` with probability `1 − ε`, uniform
/// otherwise".
fn mixed_value(mdp: &TabularMdp, policy: &[Vec<usize>], eps: f64) -> f64 {
    let (n, a_n) = (mdp.n_states, mdp.n_actions);
    let mut v = vec![0.0; n];
    for h in (0..mdp.horizon).rev() {
        let mut nv = vec![0.0; n];
        for s in 0..n {
            for a in 0..a_n {
                let w = eps / a_n as f64 + if a == policy[h][s] { 1.0 - eps } else { 0.0 };
                let q = mdp.r[s * a_n + a]
                    + mdp
                        .row(s, a)
                        .iter()
                        .zip(&v)
                        .map(|(p, x)| p * x)
                        .sum::<f64>();
                nv[s] += w * q;
            }
        }
        v = nv;
    }
    v.iter().zip(&mdp.init).map(|(x, p)| x * p).sum()
}
