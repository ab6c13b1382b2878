//! The SVGP q model (`[agent.model] kind = "svgp"`): `gprl_gp`'s [`Svgp`] behind [`QModel`].
//!
//! Settings follow the thesis code: Gaussian likelihood with learned noise, constant prior mean
//! (initialised at the target mean), scaled squared-exponential ARD kernel, `M` inducing points
//! initialised i.i.d. standard normal (`inducing_init`, inputs are normalised) and learned. The
//! reported objective is the negative ELBO per datum (GPyTorch's `VariationalELBO` scaling, as
//! the thesis' figure B.4).
//!
//! Speed: the adapter factors `Kzz` once per refit and reuses it for every prediction and
//! Thompson draw until the next Adam step ([`Svgp::factor`] / [`Svgp::predict_f_with`]), so
//! acting costs O(M² · actions) instead of an O(M³) Cholesky per step.

use super::{draw, gp_err, prior_draw, QModel};
use crate::error::Result;
use crate::gpq::config::SvgpModelConfig;
use faer::MatRef;
use gprl_gp::svgp::{MeanKind, Svgp, SvgpConfig, SvgpFactor};
use gprl_gp::GpModel;
use gprl_gp::KernelSpec;
use rand::RngCore;
use std::cell::RefCell;

/// `gprl_gp`'s SVGP config of a GP-Q SVGP model with Adam learning rate `lr`, for `dim`-dimensional
/// inputs.
pub fn svgp_config(cfg: &SvgpModelConfig, lr: f64, dim: usize, seed: u64) -> SvgpConfig {
    SvgpConfig {
        num_inducing: cfg.num_inducing,
        lr,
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

/// An SVGP q model; the prior (zero mean, `signal_variance`) until built from data or loaded.
pub struct SvgpQModel {
    dim: usize,
    prior_var: f64,
    inner: Option<Box<Svgp>>,
    /// `Kzz` factor valid until the next parameter change (`None` = stale).
    factor: RefCell<Option<SvgpFactor>>,
}

impl SvgpQModel {
    /// Build the SVGP of `cfg` from the first data (`x` row-major `[n, dim]`); with no data, an
    /// empty model for [`QModel::load`].
    pub fn new(
        cfg: &SvgpModelConfig,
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
                Svgp::new(&svgp_config(cfg, lr, dim, seed), xm, y).map_err(gp_err)?,
            ))
        };
        Ok(Self {
            dim,
            prior_var: cfg.signal_variance,
            inner,
            factor: RefCell::new(None),
        })
    }

    fn mat<'a>(&self, x: &'a [f64]) -> MatRef<'a, f64> {
        MatRef::from_row_major_slice(x, x.len() / self.dim, self.dim)
    }

    /// Runs `f` with the SVGP's cached `Kzz` factor (computed on first use after a change).
    fn with_factor<T>(
        &self,
        g: &Svgp,
        f: impl FnOnce(&mut SvgpFactor) -> gprl_gp::Result<T>,
    ) -> Result<T> {
        let mut slot = self.factor.borrow_mut();
        let factor = match slot.take() {
            Some(factor) => factor,
            None => g.factor().map_err(gp_err)?,
        };
        f(slot.insert(factor)).map_err(gp_err)
    }
}

impl QModel for SvgpQModel {
    fn input_dim(&self) -> usize {
        self.dim
    }
    fn step(&mut self, x: &[f64], y: &[f64], n_total: usize) -> Result<f64> {
        let xm = MatRef::from_row_major_slice(x, y.len(), self.dim);
        *self.factor.borrow_mut() = None;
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
                .with_factor(g, |f| g.predict_f_with(f, self.mat(x)))
                .map(|p| (p.mean, p.var)),
            None => Ok((vec![0.0; n], vec![self.prior_var; n])),
        }
    }
    fn sample_joint(&self, x: &[f64], rng: &mut dyn RngCore) -> Result<Vec<f64>> {
        match &self.inner {
            Some(g) => {
                let p = self.with_factor(g, |f| g.predict_f_full_cov_with(f, self.mat(x)))?;
                draw(&p.mean, p.cov.as_ref(), rng)
            }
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
        *self.factor.borrow_mut() = None;
        self.inner = Some(Box::new(Svgp::from_json(&v.to_string()).map_err(gp_err)?));
        Ok(())
    }
}
