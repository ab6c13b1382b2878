//! Demonstrations: the notebook's `simulate` (cell "Setup and define MDPs"), run in cell
//! "Expert (SPI)" as `simulate(initial, transition_matrix, expert_pi, absorbing_state,
//! n_episodes=100)`.
//!
//! The demonstrator acts greedily (`argmax_a π(a | s)`, the first of equal maxima) on the nominal
//! dynamics; an episode ends at an absorbing state (whose pair is recorded), and the next one
//! starts from a fresh draw of the initial distribution. At most `t_max = 5000` steps are
//! recorded (the notebook's experience array). Only the state-action counts are used afterwards
//! (`experience.sum(0)`).
//!
//! The draws: the notebook starts from `key = jax.random.PRNGKey(0)`, draws the first state with
//! it, then before each step replaces the key by `jax.random.split(key)[1]` and uses that key both
//! for the next state and, at an absorbing state, for the reset (the same uniform).
//! [`DemoRng::Threefry`] reproduces that stream bit for bit (seed 0 is the notebook's);
//! [`DemoRng::ChaCha8`] draws the uniforms from `ChaCha8Rng::seed_from_u64(seed)` instead, with
//! the same structure (one uniform for the first state, then one per step).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::jax_random::{choice_with_uniform, ThreefryKey};
use super::mdp::{check_len, Mdp};
use crate::error::{ImitationError, Result};

/// The notebook's step budget (`t_max`).
pub const T_MAX: usize = 5000;
/// The notebook's number of demonstration episodes.
pub const EPISODES: usize = 100;

/// Where the demonstrations' random draws come from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DemoRng {
    /// JAX's Threefry stream from `PRNGKey(seed)`: seed 0 draws the notebook's episodes.
    #[default]
    Threefry,
    /// `ChaCha8Rng::seed_from_u64(seed)`, the RNG of the rest of gprl.
    ChaCha8,
}

impl DemoRng {
    /// `"threefry"` or `"chacha8"`.
    pub fn name(self) -> &'static str {
        match self {
            DemoRng::Threefry => "threefry",
            DemoRng::ChaCha8 => "chacha8",
        }
    }
}

/// The notebook's key stream, or a ChaCha8 stand-in: one uniform now, a new one after each
/// `advance`.
enum Uniforms {
    Threefry(ThreefryKey),
    ChaCha8(Box<ChaCha8Rng>, f64),
}

impl Uniforms {
    fn new(rng: DemoRng, seed: u64) -> Self {
        match rng {
            DemoRng::Threefry => Uniforms::Threefry(ThreefryKey::from_seed(seed)),
            DemoRng::ChaCha8 => {
                let mut r = ChaCha8Rng::seed_from_u64(seed);
                let u = r.random::<f64>();
                Uniforms::ChaCha8(Box::new(r), u)
            }
        }
    }

    fn current(&self) -> f64 {
        match self {
            Uniforms::Threefry(k) => k.uniform(),
            Uniforms::ChaCha8(_, u) => *u,
        }
    }

    fn advance(&mut self) {
        match self {
            Uniforms::Threefry(k) => *k = k.split()[1],
            Uniforms::ChaCha8(r, u) => *u = r.random::<f64>(),
        }
    }
}

/// Recorded demonstrations.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Demonstrations {
    /// The `(state, action)` pairs in order, episodes back to back.
    pub steps: Vec<(usize, usize)>,
    /// Episodes completed.
    pub episodes: usize,
    /// Visits of each pair, `[S, A]` (`experience.sum(0)`).
    pub counts: Vec<f64>,
}

impl Demonstrations {
    /// The empirical state-action distribution `counts / Σ counts` (the notebook's
    /// `expert_distribution`).
    pub fn distribution(&self) -> Vec<f64> {
        let total: f64 = self.counts.iter().sum();
        self.counts.iter().map(|c| c / total).collect()
    }
}

/// The first action of largest probability in each state (`jnp.argmax(policy[state])`).
pub fn greedy_actions(policy: &[f64], n_actions: usize) -> Vec<usize> {
    policy
        .chunks(n_actions)
        .map(|row| {
            let mut best = 0;
            for (a, p) in row.iter().enumerate() {
                if *p > row[best] {
                    best = a;
                }
            }
            best
        })
        .collect()
}

/// The notebook's `simulate`: `episodes` greedy episodes of `policy` on `mdp`, ending at the
/// `absorbing` states, with the draws of `rng` seeded by `seed`; [`ImitationError::DemoBudget`]
/// when they need more than [`T_MAX`] steps.
pub fn simulate(
    mdp: &Mdp,
    policy: &[f64],
    absorbing: &[usize],
    episodes: usize,
    rng: DemoRng,
    seed: u64,
) -> Result<Demonstrations> {
    check_len("policy [S, A]", policy, mdp.n_pairs())?;
    let (s_count, a_count) = (mdp.n_states(), mdp.n_actions());
    let greedy = greedy_actions(policy, a_count);
    let mut uniforms = Uniforms::new(rng, seed);
    let mut state = choice_with_uniform(mdp.initial(), uniforms.current());
    let mut counts = vec![0.0; mdp.n_pairs()];
    let mut steps = Vec::new();
    let mut done = 0;
    while done < episodes {
        if steps.len() == T_MAX {
            return Err(ImitationError::DemoBudget {
                episodes: done,
                wanted: episodes,
                t_max: T_MAX,
            });
        }
        uniforms.advance();
        let action = greedy[state];
        counts[state * a_count + action] += 1.0;
        steps.push((state, action));
        let pair = state * a_count + action;
        let row = &mdp.transition()[pair * s_count..(pair + 1) * s_count];
        let u = uniforms.current();
        let next = choice_with_uniform(row, u);
        if absorbing.contains(&state) {
            state = choice_with_uniform(mdp.initial(), u);
            done += 1;
        } else {
            state = next;
        }
    }
    Ok(Demonstrations {
        steps,
        episodes: done,
        counts,
    })
}
