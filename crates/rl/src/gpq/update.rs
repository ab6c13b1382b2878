//! Updating (thesis Algorithm 3.1): every `batch_size` env steps the ready transitions get their
//! TD targets and enter the dataset, then `fit_epochs × fit_num_batches` warm-started Adam steps
//! (model and Adam state persist across refits) on minibatches of `fit_batch_size` drawn without
//! replacement within a pass over the whole dataset (`num_data` = dataset size). Optional
//! per-refit learning-rate decay; early stop (thesis section 3.5.1): after `consecutive` training
//! episodes in a row with return ≥ `threshold` the model is frozen (episodes still run and count).

use super::agent::GpqAgent;
use super::config::TargetMode;
use super::dataset::Boot;
use crate::agent::Metrics;
use crate::error::Result;
use rand::seq::SliceRandom;

impl GpqAgent {
    /// [`crate::agent::Agent::update`]: refit if `batch_size` steps have passed since the last
    /// one (and the random start steps are over and the model is not frozen).
    pub(super) fn update_if_due(&mut self) -> Result<Metrics> {
        if self.frozen
            || self.steps < self.cfg.random_starts
            || self.since_refit < self.cfg.batch_size
        {
            return Ok(Metrics::none());
        }
        self.since_refit = 0;
        self.flush_pending()?;
        if self.dataset_len() == 0 {
            return Ok(Metrics::none());
        }
        let lr = self.lr;
        let obj = self.refit()?;
        self.last_neg_elbo = obj;
        let mut m = Metrics {
            updated: true,
            values: Default::default(),
        }
        .with("lr", lr)
        .with("dataset", self.dataset_len() as f64)
        .with("refits", self.refits as f64);
        if obj.is_finite() {
            m = m.with("neg_elbo", obj);
        }
        Ok(m)
    }

    /// [`crate::agent::Agent::end_episode`]: count good training episodes; freeze after
    /// `early_stop.consecutive` in a row.
    pub(super) fn early_stop_check(&mut self, episode_return: f64) {
        if let Some(es) = self.cfg.early_stop {
            if episode_return >= es.threshold {
                self.good_streak += 1;
                if self.good_streak >= es.consecutive {
                    self.frozen = true;
                    self.pending.clear();
                }
            } else {
                self.good_streak = 0;
            }
        }
    }

    /// Refit: `fit_epochs × fit_num_batches` warm-started Adam steps per model; returns the mean
    /// objective (negative ELBO per datum) over the steps, NaN if none was finite.
    fn refit(&mut self) -> Result<f64> {
        let dim = self.input_dim();
        let n_models = self.data.n_models();
        if self.models.is_empty() {
            for mi in 0..n_models {
                let x = self.data.inputs(mi);
                let y = self.data.targets(mi);
                let seed = self.model_seed(mi);
                self.models
                    .push((self.factory)(&self.cfg, dim, &x, &y, seed)?);
            }
        }
        // Minibatch plan per model: shuffled passes, without replacement within a pass.
        let mut plans: Vec<Vec<Vec<usize>>> = Vec::with_capacity(n_models);
        for mi in 0..n_models {
            let n = self.data.model_len(mi);
            let mut plan = Vec::new();
            if n > 0 {
                let b = self.cfg.fit_batch_size.min(n);
                let mut perm: Vec<usize> = (0..n).collect();
                let mut pos = n; // force a shuffle first
                for _ in 0..self.cfg.fit_epochs * self.cfg.fit_num_batches {
                    if pos + b > n {
                        perm.shuffle(&mut self.rng);
                        pos = 0;
                    }
                    plan.push(perm[pos..pos + b].to_vec());
                    pos += b;
                }
            }
            plans.push(plan);
        }
        if self.cfg.targets == TargetMode::Refit && self.refits > 0 {
            // fresh targets for every sample this refit uses, from the model before any step
            // (every sample, for a model fitted to the whole dataset)
            for (mi, plan) in plans.iter().enumerate() {
                let mut used: Vec<usize> = if self.models[mi].fits_whole_dataset() {
                    (0..self.data.model_len(mi)).collect()
                } else {
                    plan.iter().flatten().copied().collect()
                };
                used.sort_unstable();
                used.dedup();
                let boots: Vec<Boot> = used
                    .iter()
                    .map(|&i| self.data.boot(mi, i).clone())
                    .collect();
                let ys = self.targets_of(&boots)?;
                for (&i, y) in used.iter().zip(ys) {
                    self.data.set_target(mi, i, y);
                }
            }
        }
        let mut total = 0.0;
        let mut count = 0usize;
        for (mi, plan) in plans.iter().enumerate() {
            let n = self.data.model_len(mi);
            if n == 0 {
                continue;
            }
            let x_all = self.data.inputs(mi);
            let y_all = self.data.targets(mi);
            self.models[mi].data_changed(&x_all, &y_all)?;
            self.models[mi].set_lr(self.lr)?;
            let mut xb = Vec::new();
            let mut yb = Vec::new();
            for idx in plan {
                xb.clear();
                yb.clear();
                for &i in idx {
                    xb.extend_from_slice(&x_all[i * dim..(i + 1) * dim]);
                    yb.push(y_all[i]);
                }
                let obj = self.models[mi].step(&xb, &yb, n)?;
                if obj.is_finite() {
                    total += obj;
                    count += 1;
                }
            }
        }
        self.refits += 1;
        self.lr *= self.cfg.lr_decay;
        Ok(if count > 0 {
            total / count as f64
        } else {
            f64::NAN
        })
    }
}
