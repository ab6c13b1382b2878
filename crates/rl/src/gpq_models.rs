//! Adapters from `gprl_gp`'s [`Svgp`] and [`DeepGp`] to [`QModel`].
//!
//! Settings follow the thesis code: Gaussian likelihood with learned noise, constant prior mean
//! (initialised at the target mean), scaled squared-exponential ARD kernel, `M` inducing points
//! initialised i.i.d. standard normal (`inducing_init`, inputs are normalised) and learned;
//! the deep GP has `hidden_layers` hidden layers of `hidden_units` units with linear means and
//! `mc_samples` Monte Carlo samples. The reported objective is the negative ELBO per datum
//! (GPyTorch's `VariationalELBO` scaling, as the thesis' figure B.4).
//!
//! Speed: the SVGP adapter factors `Kzz` once per refit and reuses it for every prediction and
//! Thompson draw until the next Adam step (`SvgpUnit::factor_kzz` / `forward_with_factor`), so
//! acting costs O(M² · actions) instead of an O(M³) Cholesky per step. The deep-GP adapter does
//! the same for every unit ([`DeepGp::factor`]): predictions and Thompson draws between two
//! Adam steps reuse the factors (same numbers, no per-step factorisations).

use crate::error::{Result, RlError};
use crate::gpq::model::QModel;
use crate::gpq::{GpqConfig, ModelKind};
use faer::MatRef;
use gprl_gp::dgp::{DeepGp, DeepGpConfig, DgpFactors};
use gprl_gp::svgp::{MeanKind, Svgp, SvgpConfig, UnitCache};
use gprl_gp::{GpError, KernelSpec};
use rand::RngCore;
use std::cell::RefCell;

fn gp_err(e: GpError) -> RlError {
    RlError::Gp(e.to_string())
}

/// SVGP config of a GP-Q config.
pub fn svgp_config(cfg: &GpqConfig, dim: usize, seed: u64) -> SvgpConfig {
    SvgpConfig {
        num_inducing: cfg.num_inducing,
        lr: cfg.learning_rate,
        seed,
        init_noise: cfg.noise_variance,
        learn_noise: true,
        learn_inducing: true,
        mean: MeanKind::Constant,
        inducing_init: cfg.inducing_init.into(),
        kernel: Some(KernelSpec::scaled_se(
            dim,
            cfg.lengthscale,
            cfg.signal_variance,
        )),
        ..SvgpConfig::default()
    }
}

/// Deep-GP config of a GP-Q config.
pub fn dgp_config(cfg: &GpqConfig, seed: u64) -> DeepGpConfig {
    DeepGpConfig {
        num_layers: cfg.hidden_layers + 1,
        hidden_units: cfg.hidden_units,
        num_inducing: cfg.num_inducing,
        num_samples: cfg.mc_samples,
        train_samples: cfg.train_mc_samples,
        lr: cfg.learning_rate,
        seed,
        init_noise: cfg.noise_variance,
        learn_noise: true,
        lengthscale: cfg.lengthscale,
        kernel_variance: cfg.signal_variance,
        output_kernel_variance: cfg.output_signal_variance,
        inducing_init: cfg.inducing_init.into(),
        prediction: cfg.dgp_prediction,
        ..DeepGpConfig::default()
    }
}

/// Means, variances and (optionally) the full covariance.
type Prediction = (Vec<f64>, Vec<f64>, Option<faer::Mat<f64>>);

enum Inner {
    Svgp(Box<Svgp>),
    Dgp(Box<DeepGp>),
}

/// A `gprl_gp` model behind [`QModel`]; `None` until built from data or loaded.
pub struct GpQModel {
    dim: usize,
    kind: ModelKind,
    prior_var: f64,
    inner: Option<Inner>,
    /// SVGP: `Kzz` factor valid until the next parameter change (`None` = stale).
    factor: RefCell<Option<UnitCache>>,
    /// DGP: every unit's `Kzz` factor, valid until the next parameter change (`None` = stale).
    dgp_factors: RefCell<Option<DgpFactors>>,
}

impl GpQModel {
    fn mat<'a>(&self, x: &'a [f64]) -> MatRef<'a, f64> {
        MatRef::from_row_major_slice(x, x.len() / self.dim, self.dim)
    }

    /// SVGP predictive mean, variance and (optionally) full covariance with the cached factor.
    fn svgp_predict(&self, g: &Svgp, x: &[f64], full: bool) -> Result<Prediction> {
        let xm = self.mat(x);
        let mut slot = self.factor.borrow_mut();
        if slot.is_none() {
            let mut c = UnitCache::default();
            g.unit().factor_kzz(&mut c).map_err(gp_err)?;
            *slot = Some(c);
        }
        let c = slot.as_mut().expect("set above");
        g.unit().forward_with_factor(xm, c);
        let cov = if full {
            Some(g.unit().full_cov(xm, c))
        } else {
            None
        };
        Ok((
            c.mean.clone(),
            c.var.iter().map(|v| v.max(0.0)).collect(),
            cov,
        ))
    }

    /// Runs `f` with the deep GP's cached factors (computed on first use after a change).
    fn with_dgp_factors<T>(
        &self,
        g: &DeepGp,
        f: impl FnOnce(&mut DgpFactors) -> gprl_gp::Result<T>,
    ) -> Result<T> {
        let mut slot = self.dgp_factors.borrow_mut();
        if slot.is_none() {
            *slot = Some(g.factor().map_err(gp_err)?);
        }
        f(slot.as_mut().expect("set above")).map_err(gp_err)
    }
}

/// Build the SVGP / DGP model of `cfg` for `dim`-dimensional inputs from the first data
/// (`x` row-major `[n, dim]`); with no data, an empty model for [`QModel::load`].
pub fn build(
    cfg: &GpqConfig,
    dim: usize,
    x: &[f64],
    y: &[f64],
    seed: u64,
) -> Result<Box<dyn QModel>> {
    let mut m = GpQModel {
        dim,
        kind: cfg.model,
        prior_var: match cfg.model {
            ModelKind::Dgp => cfg.output_signal_variance.unwrap_or(cfg.signal_variance),
            _ => cfg.signal_variance,
        },
        inner: None,
        factor: RefCell::new(None),
        dgp_factors: RefCell::new(None),
    };
    if !y.is_empty() {
        let xm = m.mat(x);
        m.inner = Some(match cfg.model {
            ModelKind::Svgp => Inner::Svgp(Box::new(
                Svgp::new(&svgp_config(cfg, dim, seed), xm, y).map_err(gp_err)?,
            )),
            ModelKind::Dgp => Inner::Dgp(Box::new(
                DeepGp::new(&dgp_config(cfg, seed), xm, y).map_err(gp_err)?,
            )),
            ModelKind::Exact => {
                return Err(RlError::invalid(
                    "gpq.model",
                    "exact",
                    "not a gprl-gp model",
                ))
            }
        });
    }
    Ok(Box::new(m))
}

impl QModel for GpQModel {
    fn input_dim(&self) -> usize {
        self.dim
    }
    fn step(&mut self, x: &[f64], y: &[f64], n_total: usize) -> Result<f64> {
        let xm = MatRef::from_row_major_slice(x, y.len(), self.dim);
        *self.factor.borrow_mut() = None;
        *self.dgp_factors.borrow_mut() = None;
        let elbo = match self.inner.as_mut() {
            Some(Inner::Svgp(g)) => g.step(xm, y, n_total).map_err(gp_err)?,
            Some(Inner::Dgp(g)) => g.step(xm, y, n_total).map_err(gp_err)?,
            None => return Ok(f64::NAN),
        };
        Ok(-elbo / n_total.max(1) as f64)
    }
    fn predict(&self, x: &[f64]) -> Result<(Vec<f64>, Vec<f64>)> {
        let n = x.len() / self.dim;
        match &self.inner {
            Some(Inner::Svgp(g)) => self.svgp_predict(g, x, false).map(|(m, v, _)| (m, v)),
            Some(Inner::Dgp(g)) => self.with_dgp_factors(g, |f| g.predict_f_with(f, self.mat(x))),
            None => Ok((vec![0.0; n], vec![self.prior_var; n])),
        }
    }
    fn sample_joint(&self, x: &[f64], rng: &mut dyn RngCore) -> Result<Vec<f64>> {
        match &self.inner {
            Some(Inner::Svgp(g)) => {
                let (m, _, cov) = self.svgp_predict(g, x, true)?;
                crate::gpq::model::joint_draw(&m, &cov.expect("full covariance requested"), rng)
            }
            Some(Inner::Dgp(g)) => {
                self.with_dgp_factors(g, |f| g.sample_joint_with(f, self.mat(x), rng))
            }
            None => {
                let (m, c) = {
                    let n = x.len() / self.dim;
                    (
                        vec![0.0; n],
                        faer::Mat::from_fn(n, n, |i, j| if i == j { self.prior_var } else { 0.0 }),
                    )
                };
                crate::gpq::model::joint_draw(&m, &c, rng)
            }
        }
    }
    fn set_lr(&mut self, lr: f64) {
        match self.inner.as_mut() {
            Some(Inner::Svgp(g)) => g.set_lr(lr),
            Some(Inner::Dgp(g)) => g.set_lr(lr),
            None => {}
        }
    }
    fn save(&self) -> Result<serde_json::Value> {
        let text = match &self.inner {
            Some(Inner::Svgp(g)) => g.to_json().map_err(gp_err)?,
            Some(Inner::Dgp(g)) => g.to_json().map_err(gp_err)?,
            None => return Ok(serde_json::Value::Null),
        };
        Ok(serde_json::from_str(&text)?)
    }
    fn load(&mut self, v: &serde_json::Value) -> Result<()> {
        if v.is_null() {
            self.inner = None;
            return Ok(());
        }
        let text = v.to_string();
        *self.factor.borrow_mut() = None;
        *self.dgp_factors.borrow_mut() = None;
        self.inner = Some(match self.kind {
            ModelKind::Svgp => Inner::Svgp(Box::new(Svgp::from_json(&text).map_err(gp_err)?)),
            ModelKind::Dgp => Inner::Dgp(Box::new(DeepGp::from_json(&text).map_err(gp_err)?)),
            ModelKind::Exact => {
                return Err(RlError::Checkpoint(
                    "exact model in a gprl-gp adapter".into(),
                ))
            }
        });
        Ok(())
    }
}
