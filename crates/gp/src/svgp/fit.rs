//! Training: Adam with persistent state on the negative ELBO, one minibatch step at a time
//! ([`Svgp::step`], e.g. the warm-started refits of GP-Q) or a whole run ([`Svgp::fit`]).

use faer::MatRef;

use super::Svgp;
use crate::error::{check_finite, GpError, Result};
use crate::likelihood::Likelihood;
use crate::model::{FitReport, GpModel, ObjectiveKind};
use crate::optim::{check_lr, Adam, AdamConfig, OptimizerKind};

impl Svgp {
    /// One Adam step on the negative ELBO of the minibatch `(x_batch, y_batch)` out of `n_total`
    /// points, with persistent optimiser state (warm start across calls). Returns the minibatch
    /// ELBO before the step.
    pub fn step(
        &mut self,
        x_batch: MatRef<'_, f64>,
        y_batch: &[f64],
        n_total: usize,
    ) -> Result<f64> {
        let elbo = self.elbo_and_grad_impl(x_batch, y_batch, n_total, false)?;
        if !elbo.is_finite() {
            return Err(GpError::NonFinite {
                what: "ELBO".into(),
            });
        }
        let n = self.n_params();
        let lr = self.config.lr;
        let mut adam = match self.adam.take() {
            Some(a) if a.len() == n => a,
            _ => Adam::new(
                n,
                AdamConfig {
                    lr,
                    ..AdamConfig::default()
                },
            )?,
        };
        adam.begin();
        let Some(grad) = self.grad.take() else {
            return Err(GpError::InvalidConfig {
                what: "Svgp::step: no gradient was computed".into(),
            });
        };
        let learn_inducing = self.learn_inducing;
        let mut block = 0usize;
        let nz = self.unit.input_dim();
        // blocks: kernel, the D columns of Z, m, the M columns of S, the prior mean
        let first_s = 2 + nz;
        let last_s = first_s + self.unit.num_inducing();
        self.version += 1;
        let visited = self.unit.visit_params(&grad.unit, &mut |p, g| {
            let is_z = block >= 1 && block <= nz;
            if is_z && !learn_inducing {
                adam.skip_block(p.len());
            } else if block >= first_s && block < last_s {
                // S column (diagonal first), with the KL gradient −(S − diag(1/S_jj)) added
                adam.ascend_block_kl(p, g, -1.0);
            } else {
                adam.ascend_block(p, g);
            }
            block += 1;
        });
        let mut lp = self.likelihood.params();
        adam.ascend_block(&mut lp, &grad.likelihood);
        self.grad = Some(grad);
        visited?;
        self.likelihood.set_params(&lp)?;
        self.adam = Some(adam);
        Ok(elbo)
    }

    /// Adam's step count so far.
    pub fn adam_steps(&self) -> u64 {
        self.adam.as_ref().map_or(0, |a| a.steps())
    }

    /// Drops the Adam state (the next [`Svgp::step`] starts with fresh moments).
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

    /// `config.iters` Adam steps on `(x, y)`: full batch when `config.batch_size` is 0 or ≥ N,
    /// else minibatches of that size drawn by shuffled epochs (seeded). The report's objective
    /// is the negative ELBO on the full data (nats); its trace holds the minibatch estimates.
    pub fn fit(&mut self, x: MatRef<'_, f64>, y: &[f64]) -> Result<FitReport> {
        self.check_xy("Svgp::fit", x, y)?;
        check_finite(
            "training inputs",
            (0..x.ncols()).flat_map(|d| (0..x.nrows()).map(move |i| x[(i, d)])),
        )?;
        check_finite("training targets", y.iter().copied())?;
        let n = x.nrows();
        let initial_elbo = self.elbo(x, y, n)?;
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
        let final_elbo = self.elbo(x, y, n)?;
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

#[cfg(test)]
mod tests {
    use faer::Mat;

    use super::*;
    use crate::svgp::{InducingInit, SvgpConfig};

    fn problem() -> (Svgp, Mat<f64>, Vec<f64>) {
        let n = 60;
        let x = Mat::from_fn(n, 2, |i, d| ((i * (d + 3)) % 17) as f64 / 8.0 - 1.0);
        let y: Vec<f64> = (0..n)
            .map(|i| (x[(i, 0)] * 2.0).sin() + x[(i, 1)])
            .collect();
        let cfg = SvgpConfig {
            num_inducing: 23,
            lr: 0.05,
            inducing_init: InducingInit::RandomSubset,
            ..SvgpConfig::default()
        };
        let mut gp = Svgp::new(&cfg, x.as_ref(), &y).expect("svgp");
        for _ in 0..3 {
            gp.step(x.as_ref(), &y, n).expect("step");
        }
        (gp, x, y)
    }

    /// `step` (KL gradient of S folded into the Adam pass, S̄ overwritten instead of cleared)
    /// takes exactly the step that `elbo_and_grad` + a plain Adam pass over its gradient takes.
    #[test]
    fn fused_step_equals_gradient_then_adam() {
        let (mut a, x, y) = problem();
        let mut b = a.clone();
        let n = x.nrows();
        let ea = a.step(x.as_ref(), &y, n).expect("step");
        let (eb, g) = b.elbo_and_grad(x.as_ref(), &y, n).expect("grad");
        let g = g.clone();
        assert_eq!(ea, eb);
        let mut adam = b.adam.take().expect("adam state");
        adam.begin();
        b.unit
            .visit_params(&g.unit, &mut |p, gr| adam.ascend_block(p, gr))
            .unwrap();
        let mut lp = b.likelihood.params();
        adam.ascend_block(&mut lp, &g.likelihood);
        b.likelihood.set_params(&lp).unwrap();
        assert_eq!(a.params(), b.params());
        // and the q_sqrt gradient buffer of the fused path holds the data term's S̄ only
        let m = a.num_inducing();
        let (_, g2) = a.elbo_and_grad(x.as_ref(), &y, n).expect("grad");
        for j in 0..m {
            for i in 0..j {
                assert_eq!(g2.unit.q_sqrt[(i, j)], 0.0);
            }
        }
    }
}
