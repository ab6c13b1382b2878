//! The deep-GP q model (`[agent.model] kind = "dgp"`): `gprl_gp`'s [`DeepGp`] (doubly stochastic
//! VI, Salimbeni & Deisenroth 2017) behind [`QModel`].
//!
//! `hidden_layers` hidden layers of `hidden_units` SVGP units with linear means and an output
//! layer, `mc_samples` Monte Carlo samples (thesis Table D.2); the reported objective is the
//! negative ELBO per datum. Speed: every unit's `Kzz` factor is computed once after an Adam step
//! ([`DeepGp::factor`]) and reused by predictions and Thompson draws until the next step (same
//! numbers, no per-step factorisations).

use super::{gp_err, prior_draw, QModel};
use crate::error::Result;
use crate::gpq::config::DgpModelConfig;
use faer::MatRef;
use gprl_gp::dgp::{DeepGp, DeepGpConfig, DgpFactors};
use gprl_gp::GpModel;
use rand::RngCore;
use std::cell::RefCell;

/// `gprl_gp`'s deep-GP config of a GP-Q deep-GP model with Adam learning rate `lr`.
pub fn dgp_config(cfg: &DgpModelConfig, lr: f64, seed: u64) -> DeepGpConfig {
    DeepGpConfig {
        num_layers: cfg.hidden_layers + 1,
        hidden_units: cfg.hidden_units,
        num_inducing: cfg.num_inducing,
        num_samples: cfg.mc_samples,
        train_samples: cfg.train_mc_samples,
        lr,
        seed,
        init_noise: cfg.noise_variance,
        learn_noise: true,
        lengthscale: cfg.lengthscale,
        kernel_variance: cfg.signal_variance,
        output_kernel_variance: cfg.output_signal_variance,
        inducing_init: cfg.inducing_init.into(),
        prediction: cfg.prediction,
        ..DeepGpConfig::default()
    }
}

/// A deep-GP q model; the prior (zero mean, the output layer's signal variance) until built from
/// data or loaded.
pub struct DgpQModel {
    dim: usize,
    prior_var: f64,
    inner: Option<Box<DeepGp>>,
    /// Every unit's `Kzz` factor, valid until the next parameter change (`None` = stale).
    factors: RefCell<Option<DgpFactors>>,
}

impl DgpQModel {
    /// Build the deep GP of `cfg` from the first data (`x` row-major `[n, dim]`); with no data,
    /// an empty model for [`QModel::load`].
    pub fn new(
        cfg: &DgpModelConfig,
        lr: f64,
        dim: usize,
        x: &[f64],
        y: &[f64],
        seed: u64,
    ) -> Result<Self> {
        let inner = if y.is_empty() {
            None
        } else {
            let xm = MatRef::from_row_major_slice(x, x.len() / dim, dim);
            Some(Box::new(
                DeepGp::new(&dgp_config(cfg, lr, seed), xm, y).map_err(gp_err)?,
            ))
        };
        Ok(Self {
            dim,
            prior_var: cfg.output_signal_variance.unwrap_or(cfg.signal_variance),
            inner,
            factors: RefCell::new(None),
        })
    }

    fn mat<'a>(&self, x: &'a [f64]) -> MatRef<'a, f64> {
        MatRef::from_row_major_slice(x, x.len() / self.dim, self.dim)
    }

    /// Runs `f` with the deep GP's cached factors (computed on first use after a change).
    fn with_factors<T>(
        &self,
        g: &DeepGp,
        f: impl FnOnce(&mut DgpFactors) -> gprl_gp::Result<T>,
    ) -> Result<T> {
        let mut slot = self.factors.borrow_mut();
        let factors = match slot.take() {
            Some(factors) => factors,
            None => g.factor().map_err(gp_err)?,
        };
        f(slot.insert(factors)).map_err(gp_err)
    }
}

impl QModel for DgpQModel {
    fn input_dim(&self) -> usize {
        self.dim
    }
    fn step(&mut self, x: &[f64], y: &[f64], n_total: usize) -> Result<f64> {
        let xm = MatRef::from_row_major_slice(x, y.len(), self.dim);
        *self.factors.borrow_mut() = None;
        let elbo = match self.inner.as_mut() {
            Some(g) => g.step(xm, y, n_total).map_err(gp_err)?,
            None => return Ok(f64::NAN),
        };
        Ok(-elbo / n_total.max(1) as f64)
    }
    fn predict(&self, x: &[f64]) -> Result<(Vec<f64>, Vec<f64>)> {
        let n = x.len() / self.dim;
        match &self.inner {
            Some(g) => self
                .with_factors(g, |f| g.predict_f_with(f, self.mat(x)))
                .map(|p| (p.mean, p.var)),
            None => Ok((vec![0.0; n], vec![self.prior_var; n])),
        }
    }
    fn sample_joint(&self, x: &[f64], rng: &mut dyn RngCore) -> Result<Vec<f64>> {
        match &self.inner {
            Some(g) => self.with_factors(g, |f| g.sample_joint_with(f, self.mat(x), rng)),
            None => prior_draw(x.len() / self.dim, self.prior_var, rng),
        }
    }
    fn set_lr(&mut self, lr: f64) -> Result<()> {
        match self.inner.as_mut() {
            Some(g) => g.set_lr(lr).map_err(gp_err),
            None => Ok(()),
        }
    }
    fn save(&self) -> Result<serde_json::Value> {
        match &self.inner {
            Some(g) => Ok(serde_json::from_str(&g.to_json().map_err(gp_err)?)?),
            None => Ok(serde_json::Value::Null),
        }
    }
    fn load(&mut self, v: &serde_json::Value) -> Result<()> {
        if v.is_null() {
            self.inner = None;
            return Ok(());
        }
        *self.factors.borrow_mut() = None;
        self.inner = Some(Box::new(DeepGp::from_json(&v.to_string()).map_err(gp_err)?));
        Ok(())
    }
}
