//! The minibatch ELBO `(N/B) Σ_b E_q[log N(y_b | f_b, σ²)] − KL(q(v) ‖ p(v))` (Hensman et al.
//! 2013, eq. 4; 2015) and its analytic gradient through the unit's fused reverse pass.

use faer::MatRef;

use super::{Svgp, SvgpGrad, UnitCache, UnitGrad};
use crate::error::Result;
use crate::likelihood::Likelihood;
use crate::model::GpModel;

impl Svgp {
    /// The ELBO on a batch `(x, y)` taken from `n_total` points:
    /// `(n_total/B) Σ_b E_q[log p(y_b|f_b)] − KL` (nats). Without gradients; the model is not
    /// changed.
    pub fn elbo(&self, x: MatRef<'_, f64>, y: &[f64], n_total: usize) -> Result<f64> {
        self.check_xy("Svgp::elbo", x, y)?;
        let mut cache = UnitCache::default();
        self.unit.forward(x, &mut cache)?;
        let scale = n_total as f64 / x.nrows() as f64;
        let ve = self
            .likelihood
            .variational_expectations(y, &cache.mean, &cache.var)?;
        Ok(scale * ve.value - self.unit.kl())
    }

    /// The ELBO on a batch and its gradient wrt every parameter (in `self`'s gradient buffer,
    /// returned by reference). Parameters that are fixed (noise, inducing inputs when
    /// `learn_inducing` is false) still get their gradient computed here; [`Svgp::step`] skips them.
    pub fn elbo_and_grad(
        &mut self,
        x: MatRef<'_, f64>,
        y: &[f64],
        n_total: usize,
    ) -> Result<(f64, &SvgpGrad)> {
        let elbo = self.elbo_and_grad_impl(x, y, n_total, true)?;
        Ok((elbo, self.grad.as_ref().expect("set by elbo_and_grad_impl")))
    }

    /// The ELBO and its gradient into `self.grad`. With `with_kl_sqrt` false the KL term's
    /// gradient with respect to `S` is left out (and `grad.unit.q_sqrt` is overwritten rather
    /// than cleared and accumulated): [`Svgp::step`] adds it inside the Adam pass.
    pub(super) fn elbo_and_grad_impl(
        &mut self,
        x: MatRef<'_, f64>,
        y: &[f64],
        n_total: usize,
        with_kl_sqrt: bool,
    ) -> Result<f64> {
        self.check_xy("Svgp::elbo_and_grad", x, y)?;
        let b = x.nrows();
        let mut cache = std::mem::take(&mut self.cache);
        if let Err(e) = self.unit.forward(x, &mut cache) {
            self.cache = cache;
            return Err(e);
        }
        let scale = n_total as f64 / b as f64;
        let ve = match self
            .likelihood
            .variational_expectations(y, &cache.mean, &cache.var)
        {
            Ok(ve) => ve,
            Err(e) => {
                self.cache = cache;
                return Err(e);
            }
        };
        let dmu: Vec<f64> = ve.d_mean.iter().map(|g| scale * g).collect();
        let dvar: Vec<f64> = ve.d_var.iter().map(|g| scale * g).collect();
        let elbo = scale * ve.value - self.unit.kl();
        let mut grad = match self.grad.take() {
            Some(g)
                if g.unit.q_mu.len() == self.unit.num_inducing()
                    && g.unit.kernel.len() == self.unit.kernel.n_params() =>
            {
                g
            }
            _ => SvgpGrad {
                unit: UnitGrad::zeros_like(&self.unit),
                likelihood: Vec::new(),
            },
        };
        let r = if with_kl_sqrt {
            grad.unit.clear();
            let r = self
                .unit
                .backward(x, &mut cache, &dmu, &dvar, &mut grad.unit, None);
            self.unit.kl_backward(-1.0, &mut grad.unit);
            r
        } else {
            let g = &mut grad.unit;
            g.kernel.fill(0.0);
            g.z.fill(0.0);
            g.q_mu.fill(0.0);
            g.mean.fill(0.0);
            let r =
                self.unit
                    .backward_impl(x, &mut cache, &dmu, &dvar, g, None, faer::Accum::Replace);
            // the KL's m-gradient (the S part is added in the Adam pass)
            for (gm, &v) in g.q_mu.iter_mut().zip(&self.unit.q_mu) {
                *gm += -v;
            }
            r
        };
        if let Err(e) = r {
            self.cache = cache;
            return Err(e);
        }
        grad.likelihood = ve.d_params.iter().map(|g| scale * g).collect();
        self.cache = cache;
        self.grad = Some(grad);
        Ok(elbo)
    }

    /// The ELBO gradient as a flat vector in the [`GpModel::params`] order (for tests and
    /// generic optimisers).
    /// `ShapeMismatch` if `g` is not shaped like this model's gradient.
    pub fn flat_grad(&self, g: &SvgpGrad) -> Result<Vec<f64>> {
        let op = "Svgp::flat_grad";
        let (m, d) = (self.unit.num_inducing(), self.unit.input_dim());
        let u = &g.unit;
        let shaped = u.kernel.len() == self.unit.kernel.n_params()
            && (u.z.nrows(), u.z.ncols()) == (m, d)
            && u.q_mu.len() == m
            && (u.q_sqrt.nrows(), u.q_sqrt.ncols()) == (m, m)
            && u.mean.len() == self.unit.mean.n_params();
        if !shaped {
            return Err(crate::error::GpError::ShapeMismatch {
                op,
                expected: format!("the gradient of an SVGP with M = {m}, D = {d}"),
                got: format!("M = {}, D = {}", u.q_mu.len(), u.z.ncols()),
            });
        }
        let mut out = Vec::with_capacity(self.n_params());
        self.unit.grad_into(u, &mut out);
        out.extend_from_slice(&g.likelihood);
        crate::error::check_dim(op, "number of parameters", self.n_params(), out.len())?;
        Ok(out)
    }
}
