//! Training: Adam on the negative Monte Carlo ELBO, one minibatch step at a time
//! ([`DeepGp::step`]) or a whole run ([`DeepGp::fit`]).

use faer::MatRef;

use super::DeepGp;
use crate::error::{check_dim, check_finite, GpError, Result};
use crate::likelihood::Likelihood;
use crate::model::{FitReport, GpModel, ObjectiveKind};
use crate::optim::{check_lr, Adam, AdamConfig, OptimizerKind};

impl DeepGp {
    /// One Adam step on the negative Monte Carlo ELBO of a minibatch out of `n_total` points
    /// (persistent optimiser state). Returns the ELBO estimate before the step.
    pub fn step(
        &mut self,
        x_batch: MatRef<'_, f64>,
        y_batch: &[f64],
        n_total: usize,
    ) -> Result<f64> {
        let (elbo, lik) = self.elbo_grad_full(x_batch, y_batch, n_total)?;
        if !elbo.is_finite() {
            return Err(GpError::NonFinite {
                what: "deep GP ELBO".into(),
            });
        }
        let n = self.n_params();
        let mut adam = match self.adam.take() {
            Some(a) if a.len() == n => a,
            _ => Adam::new(
                n,
                AdamConfig {
                    lr: self.config.lr,
                    ..AdamConfig::default()
                },
            )?,
        };
        adam.begin();
        self.version += 1;
        for (units, grads) in self.layers.iter_mut().zip(&self.grads) {
            for (u, g) in units.iter_mut().zip(grads) {
                u.visit_params(g, &mut |p, gr| adam.ascend_block(p, gr))?;
            }
        }
        let mut lp = self.likelihood.params();
        adam.ascend_block(&mut lp, &lik);
        self.likelihood.set_params(&lp)?;
        self.adam = Some(adam);
        Ok(elbo)
    }

    /// Adam steps so far.
    pub fn adam_steps(&self) -> u64 {
        self.adam.as_ref().map_or(0, |a| a.steps())
    }

    /// Drops the Adam state.
    pub fn reset_optimizer(&mut self) {
        self.adam = None;
    }

    /// Sets the Adam learning rate (keeps the moments); `InvalidConfig` unless `lr` is positive
    /// and finite (the model is then unchanged).
    pub fn set_lr(&mut self, lr: f64) -> Result<()> {
        check_lr(lr)?;
        self.config.lr = lr;
        if let Some(a) = self.adam.as_mut() {
            a.set_lr(lr)?;
        }
        Ok(())
    }

    /// `config.iters` Adam steps (full batch, or shuffled minibatches of `config.batch_size`).
    /// The report's objective is the Monte Carlo negative ELBO on the full data (nats), drawn
    /// with the model's RNG; its trace holds the minibatch estimates.
    pub fn fit(&mut self, x: MatRef<'_, f64>, y: &[f64]) -> Result<FitReport> {
        check_dim("DeepGp::fit", "columns of x", self.input_dim(), x.ncols())?;
        check_dim("DeepGp::fit", "len(y) vs rows of x", x.nrows(), y.len())?;
        check_finite(
            "training inputs",
            (0..x.ncols()).flat_map(|d| (0..x.nrows()).map(move |i| x[(i, d)])),
        )?;
        check_finite("training targets", y.iter().copied())?;
        let n = x.nrows();
        let initial_elbo = self.elbo_model_rng(x, y, n)?;
        let mut batches = crate::optim::Minibatches::new(n, x.ncols(), self.config.batch_size);
        let mut trace = Vec::with_capacity(self.config.iters);
        for _ in 0..self.config.iters {
            let e = if batches.is_full() {
                self.step(x, y, n)?
            } else {
                let (xb, yb) = batches.next_batch(x, y, &mut self.rng);
                self.step(xb, yb, n)?
            };
            trace.push(-e);
        }
        let final_elbo = self.elbo_model_rng(x, y, n)?;
        let iters = self.config.iters;
        Ok(FitReport {
            objective_kind: ObjectiveKind::NegElbo,
            optimizer: OptimizerKind::Adam,
            initial_objective: -initial_elbo,
            objective: -final_elbo,
            trace,
            run_objectives: vec![-final_elbo],
            iters,
            n_evals: iters + 2,
            converged: false,
            message: format!("ran {iters} Adam steps"),
            hyperparameters: self.hyperparameters(),
            n_data: n,
        })
    }
}
