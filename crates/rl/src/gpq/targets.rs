//! TD(0) targets from the current posterior mean (thesis Algorithm 3.1): GP-Q
//! `r + γ max_a' μ(s', a')`, GP-SARSA (Engel et al. 2005) `r + γ μ(s', a')` with a' the action
//! actually taken next (a truncated episode's last transition draws a' from the policy). No
//! bootstrap through termination, bootstrap through truncation. With `targets = "fixed"` (the
//! thesis) a target is computed once, when its transition enters the dataset; with
//! `targets = "refit"` `update.rs` recomputes the targets a refit uses from the pre-refit model.

use super::agent::GpqAgent;
use super::config::Algorithm;
use super::dataset::{Boot, Entry, Pending};
use crate::error::Result;

impl GpqAgent {
    /// TD targets for the pending transitions that are ready; the rest stay pending. All
    /// bootstrap values of one flush come from one batched prediction per model; each ready
    /// transition enters the dataset exactly once.
    pub(super) fn flush_pending(&mut self) -> Result<()> {
        let pending = std::mem::take(&mut self.pending);
        let mut keep = Vec::new();
        // (transition, actions whose q(s', a) is needed: all for GP-Q, a' for GP-SARSA)
        let mut ready: Vec<(Pending, Vec<usize>)> = Vec::new();
        for p in pending {
            if p.terminated {
                ready.push((p, Vec::new()));
                continue;
            }
            match self.cfg.algorithm {
                Algorithm::Q => ready.push((p, (0..self.n_actions).collect())),
                Algorithm::Sarsa => {
                    let a2 = match (p.next_action, p.truncated) {
                        (Some(a2), _) => a2,
                        // truncated: no next action will be taken; draw one from the policy.
                        (None, true) => self.policy_action(&p.next_obs, self.cfg.exploration)?,
                        (None, false) => {
                            keep.push(p);
                            continue;
                        }
                    };
                    ready.push((p, vec![a2]));
                }
            }
        }
        let boots: Vec<Boot> = ready
            .iter()
            .map(|(p, acts)| Boot {
                reward: p.reward,
                next_obs: p.next_obs,
                acts: acts.clone(),
            })
            .collect();
        let ys = self.targets_of(&boots)?;
        for (((p, _), y), boot) in ready.into_iter().zip(ys).zip(boots) {
            let (mi, z) = self.encode(&p.obs, p.action);
            self.data.push(mi, Entry { z, y, boot });
        }
        self.pending = keep;
        Ok(())
    }

    /// TD targets `r + γ max_{a in acts} μ(s', a)` with one batched prediction per model (before
    /// the first refit μ = 0).
    pub(super) fn targets_of(&self, boots: &[Boot]) -> Result<Vec<f64>> {
        let n_models = self.data.n_models();
        let mut rows: Vec<Vec<f64>> = vec![Vec::new(); n_models];
        let mut slots: Vec<Vec<(usize, usize)>> = Vec::with_capacity(boots.len());
        let mut counts = vec![0usize; n_models];
        for b in boots {
            let mut sl = Vec::with_capacity(b.acts.len());
            for &a in &b.acts {
                let (mi, z) = self.encode(&b.next_obs, a);
                rows[mi].extend_from_slice(&z);
                sl.push((mi, counts[mi]));
                counts[mi] += 1;
            }
            slots.push(sl);
        }
        let mut means: Vec<Vec<f64>> = vec![Vec::new(); n_models];
        for mi in 0..n_models {
            if counts[mi] > 0 {
                means[mi] = if self.models.is_empty() {
                    vec![0.0; counts[mi]]
                } else {
                    self.models[mi].predict(&rows[mi])?.0
                };
            }
        }
        Ok(boots
            .iter()
            .zip(slots)
            .map(|(b, sl)| {
                if sl.is_empty() {
                    b.reward
                } else {
                    b.reward
                        + self.cfg.gamma
                            * sl.iter()
                                .map(|&(mi, r)| means[mi][r])
                                .fold(f64::NEG_INFINITY, f64::max)
                }
            })
            .collect())
    }
}
