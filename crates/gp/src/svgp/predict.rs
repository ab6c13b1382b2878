//! Prediction (marginals in chunks, full covariance) and the [`GpModel`] implementation.

use faer::{Mat, MatRef};

use super::{Svgp, UnitCache};
use crate::error::{check_dim, Result};
use crate::likelihood::Likelihood;
use crate::model::GpModel;

impl Svgp {
    fn predict_chunked(&self, x: MatRef<'_, f64>) -> Result<(Vec<f64>, Vec<f64>)> {
        check_dim(
            "Svgp::predict_f",
            "columns of x",
            self.unit.input_dim(),
            x.ncols(),
        )?;
        let mut cache = UnitCache::default();
        self.unit.factor_kzz(&mut cache)?;
        let n = x.nrows();
        let mut mean = Vec::with_capacity(n);
        let mut var = Vec::with_capacity(n);
        let chunk = 2048;
        let mut s = 0;
        while s < n {
            let e = (s + chunk).min(n);
            self.unit
                .forward_with_factor(x.subrows(s, e - s), &mut cache);
            mean.extend_from_slice(&cache.mean);
            var.extend(cache.var.iter().map(|v| v.max(0.0)));
            s = e;
        }
        Ok((mean, var))
    }
}

impl GpModel for Svgp {
    fn input_dim(&self) -> usize {
        self.unit.input_dim()
    }

    fn predict_f(&self, x: MatRef<'_, f64>) -> Result<(Vec<f64>, Vec<f64>)> {
        self.predict_chunked(x)
    }

    fn predict_y(&self, x: MatRef<'_, f64>) -> Result<(Vec<f64>, Vec<f64>)> {
        let (m, mut v) = self.predict_chunked(x)?;
        let noise = self.noise();
        for vi in &mut v {
            *vi += noise;
        }
        Ok((m, v))
    }

    fn predict_f_full_cov(&self, x: MatRef<'_, f64>) -> Result<(Vec<f64>, Mat<f64>)> {
        check_dim(
            "Svgp::predict_f_full_cov",
            "columns of x",
            self.unit.input_dim(),
            x.ncols(),
        )?;
        let mut cache = UnitCache::default();
        self.unit.forward(x, &mut cache)?;
        let cov = self.unit.full_cov(x, &cache);
        Ok((cache.mean.clone(), cov))
    }

    fn n_params(&self) -> usize {
        self.unit.n_params() + self.likelihood.n_params()
    }

    fn params(&self) -> Vec<f64> {
        let mut p = Vec::with_capacity(self.n_params());
        self.unit.params_into(&mut p);
        p.extend(self.likelihood.params());
        p
    }

    fn set_params(&mut self, p: &[f64]) -> Result<()> {
        check_dim(
            "Svgp::set_params",
            "number of parameters",
            self.n_params(),
            p.len(),
        )?;
        let used = self.unit.set_params_from(p);
        self.likelihood.set_params(&p[used..]);
        Ok(())
    }

    fn param_names(&self) -> Vec<String> {
        let mut n = self.unit.param_names("");
        n.extend(
            self.likelihood
                .param_names()
                .into_iter()
                .map(|s| format!("likelihood.{s}")),
        );
        n
    }
}
