//! Prediction (marginals in chunks, full covariance, with or without a precomputed
//! [`SvgpFactor`]) and the [`GpModel`] implementation.

use std::collections::BTreeMap;

use faer::MatRef;

use super::{Svgp, SvgpFactor, UnitCache};
use crate::error::{check_dim, Result};
use crate::likelihood::Likelihood;
use crate::model::{FullCovPrediction, GpModel, Prediction};

impl Svgp {
    /// Marginals at `x` from the factor in `cache`, in chunks of 2048 rows.
    fn predict_chunked(&self, x: MatRef<'_, f64>, cache: &mut UnitCache) -> Result<Prediction> {
        let n = x.nrows();
        let mut mean = Vec::with_capacity(n);
        let mut var = Vec::with_capacity(n);
        let chunk = 2048;
        let mut s = 0;
        while s < n {
            let e = (s + chunk).min(n);
            self.unit.forward_with_factor(x.subrows(s, e - s), cache)?;
            mean.extend_from_slice(&cache.mean);
            var.extend(cache.var.iter().map(|v| v.max(0.0)));
            s = e;
        }
        Ok(Prediction { mean, var })
    }

    fn check_x(&self, op: &'static str, x: MatRef<'_, f64>) -> Result<()> {
        check_dim(op, "columns of x", self.unit.input_dim(), x.ncols())
    }

    /// [`GpModel::predict_f`] with a precomputed factor ([`Svgp::factor`]), all rows in one
    /// block (`[M, N]` buffers: a caller with a very large N splits it). The same numbers as
    /// [`GpModel::predict_f`] for N ≤ 2048, which works in chunks of 2048 rows.
    pub fn predict_f_with(
        &self,
        factor: &mut SvgpFactor,
        x: MatRef<'_, f64>,
    ) -> Result<Prediction> {
        self.check_x("Svgp::predict_f_with", x)?;
        self.check_factor(factor)?;
        let cache = &mut factor.cache;
        self.unit.forward_with_factor(x, cache)?;
        Ok(Prediction {
            mean: cache.mean.clone(),
            var: cache.var.iter().map(|v| v.max(0.0)).collect(),
        })
    }

    /// [`GpModel::predict_f_full_cov`] with a precomputed factor ([`Svgp::factor`]): the same
    /// numbers.
    pub fn predict_f_full_cov_with(
        &self,
        factor: &mut SvgpFactor,
        x: MatRef<'_, f64>,
    ) -> Result<FullCovPrediction> {
        self.check_x("Svgp::predict_f_full_cov_with", x)?;
        self.check_factor(factor)?;
        let cache = &mut factor.cache;
        self.unit.forward_with_factor(x, cache)?;
        let cov = self.unit.full_cov(x, cache)?;
        Ok(FullCovPrediction {
            mean: cache.mean.clone(),
            cov,
        })
    }
}

impl GpModel for Svgp {
    fn kind(&self) -> &'static str {
        super::io::MODEL_TAG
    }

    fn input_dim(&self) -> usize {
        self.unit.input_dim()
    }

    fn predict_f(&self, x: MatRef<'_, f64>) -> Result<Prediction> {
        self.check_x("Svgp::predict_f", x)?;
        let mut cache = UnitCache::default();
        self.unit.factor_kzz(&mut cache)?;
        self.predict_chunked(x, &mut cache)
    }

    fn predict_y(&self, x: MatRef<'_, f64>) -> Result<Prediction> {
        let f = self.predict_f(x)?;
        self.likelihood.predict_mean_var(f)
    }

    fn predict_f_full_cov(&self, x: MatRef<'_, f64>) -> Result<FullCovPrediction> {
        self.check_x("Svgp::predict_f_full_cov", x)?;
        let mut cache = UnitCache::default();
        self.unit.forward(x, &mut cache)?;
        let cov = self.unit.full_cov(x, &cache)?;
        Ok(FullCovPrediction {
            mean: cache.mean,
            cov,
        })
    }

    fn hyperparameters(&self) -> BTreeMap<String, f64> {
        self.hyperparameter_map()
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
        crate::error::check_finite("Svgp::set_params", p.iter().copied())?;
        self.version += 1;
        let used = self.unit.set_params_from(p)?;
        self.likelihood.set_params(&p[used..])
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

    fn to_json(&self) -> Result<String> {
        self.to_json_impl()
    }

    fn from_json(json: &str) -> Result<Self> {
        Self::from_json_impl(json)
    }
}
