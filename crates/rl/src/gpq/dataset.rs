//! The replay data of GP-Q / GP-SARSA: transitions waiting for their TD target ([`Pending`]) and
//! the FIFO dataset the model is fitted to ([`Dataset`]: one ring of entries per model, capped at
//! the budget, oldest evicted first; thesis Algorithm 3.1).

use gprl_envs::Obs;
use std::collections::VecDeque;

/// A transition waiting for its TD target (SARSA: for the next action).
#[derive(Clone, Debug)]
pub(crate) struct Pending {
    pub(crate) obs: Obs,
    pub(crate) action: usize,
    pub(crate) reward: f64,
    pub(crate) next_obs: Obs,
    pub(crate) terminated: bool,
    /// SARSA: the action taken at `next_obs` (None until known).
    pub(crate) next_action: Option<usize>,
    /// The episode ended here by truncation (SARSA bootstraps with a policy draw at `next_obs`).
    pub(crate) truncated: bool,
}

/// The parts of a TD target: `reward + γ · max over acts of q(next_obs, a)` (no bootstrap if
/// `acts` is empty, i.e. terminated).
#[derive(Clone, Debug)]
pub(crate) struct Boot {
    pub(crate) reward: f64,
    pub(crate) next_obs: Obs,
    pub(crate) acts: Vec<usize>,
}

/// One dataset entry: the encoded input z = (s, a), its TD target and what the target is made of
/// (to recompute it, `TargetMode::Refit`).
#[derive(Clone, Debug)]
pub(crate) struct Entry {
    pub(crate) z: Vec<f64>,
    pub(crate) y: f64,
    pub(crate) boot: Boot,
}

/// The FIFO dataset: one ring of entries per model (one model, or one per action with
/// `per_action`), each capped at `budget` (split evenly between per-action models).
#[derive(Clone, Debug)]
pub(crate) struct Dataset {
    rings: Vec<VecDeque<Entry>>,
    cap: usize,
}

impl Dataset {
    /// Empty dataset for `n_models` models sharing `budget` entries.
    pub(crate) fn new(n_models: usize, budget: usize) -> Self {
        let cap = if n_models > 1 {
            budget.div_ceil(n_models)
        } else {
            budget
        };
        Self {
            rings: vec![VecDeque::new(); n_models],
            cap,
        }
    }

    /// Number of models.
    pub(crate) fn n_models(&self) -> usize {
        self.rings.len()
    }

    /// Entries summed over models.
    pub(crate) fn len(&self) -> usize {
        self.rings.iter().map(|r| r.len()).sum()
    }

    /// Entries of model `mi`.
    pub(crate) fn model_len(&self, mi: usize) -> usize {
        self.rings[mi].len()
    }

    /// Append to model `mi`'s ring, evicting its oldest entries beyond the cap.
    pub(crate) fn push(&mut self, mi: usize, e: Entry) {
        let ring = &mut self.rings[mi];
        ring.push_back(e);
        while ring.len() > self.cap {
            ring.pop_front();
        }
    }

    /// Model `mi`'s inputs, row-major `[n, dim]`, oldest first.
    pub(crate) fn inputs(&self, mi: usize) -> Vec<f64> {
        self.rings[mi]
            .iter()
            .flat_map(|e| e.z.iter().copied())
            .collect()
    }

    /// Model `mi`'s targets, oldest first.
    pub(crate) fn targets(&self, mi: usize) -> Vec<f64> {
        self.rings[mi].iter().map(|e| e.y).collect()
    }

    /// The target parts of model `mi`'s entry `i`.
    pub(crate) fn boot(&self, mi: usize, i: usize) -> &Boot {
        &self.rings[mi][i].boot
    }

    /// Replace the target of model `mi`'s entry `i`.
    pub(crate) fn set_target(&mut self, mi: usize, i: usize, y: f64) {
        self.rings[mi][i].y = y;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn entry(y: f64) -> Entry {
        Entry {
            z: vec![y, -y],
            y,
            boot: Boot {
                reward: y,
                next_obs: Obs::from_slice(&[0.0]).unwrap(),
                acts: Vec::new(),
            },
        }
    }

    #[test]
    fn rings_evict_oldest_first_and_split_the_budget() {
        let mut d = Dataset::new(2, 5); // 3 per model
        for k in 0..5 {
            d.push(0, entry(k as f64));
        }
        d.push(1, entry(9.0));
        assert_eq!(d.len(), 4);
        assert_eq!(d.model_len(0), 3);
        assert_eq!(d.targets(0), vec![2.0, 3.0, 4.0]);
        assert_eq!(d.inputs(0), vec![2.0, -2.0, 3.0, -3.0, 4.0, -4.0]);
        d.set_target(0, 1, 7.0);
        assert_eq!(d.targets(0), vec![2.0, 7.0, 4.0]);
        assert_eq!(d.boot(0, 1).reward, 3.0);
        let mut one = Dataset::new(1, 5);
        for k in 0..7 {
            one.push(0, entry(k as f64));
        }
        assert_eq!(one.targets(0), vec![2.0, 3.0, 4.0, 5.0, 6.0]);
    }
}
