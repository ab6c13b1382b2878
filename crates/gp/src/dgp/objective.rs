//! The doubly stochastic ELBO (Salimbeni & Deisenroth 2017, eq. 8) and its exact gradient for
//! the drawn `ε`: the reverse pass through every unit, chained through `∂/∂X`.

use faer::{Mat, MatRef};
use rand::{RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::forward::{Hidden, Kzz};
use super::{ensure, DeepGp, Pass};
use crate::error::{check_dim, GpError, Result};
use crate::likelihood::{Likelihood, VariationalExpectations};
use crate::model::GpModel;

/// Added to the model's seed for the `ε` of [`DeepGp::elbo`].
const ELBO_SEED: u64 = 0xe1b0;

impl DeepGp {
    /// The Monte Carlo ELBO on a batch out of `n_total` points with `ε` from `rng`, the forward
    /// intermediates in `pass`: `(elbo, expectations, N/(B·reps))`.
    fn forward_elbo(
        &self,
        x: MatRef<'_, f64>,
        y: &[f64],
        n_total: usize,
        pass: &mut Pass,
        rng: &mut dyn RngCore,
    ) -> Result<(f64, VariationalExpectations, f64)> {
        check_dim("DeepGp", "len(y) vs rows of x", x.nrows(), y.len())?;
        if x.nrows() == 0 {
            return Err(GpError::InvalidConfig {
                what: "DeepGp: empty batch".into(),
            });
        }
        let s = self.config.elbo_samples();
        let b = x.nrows();
        let nl = self.layers.len();
        self.forward(x, s, pass, rng, Kzz::Factor, Hidden::Sample)?;
        let rows = if nl == 1 { b } else { b * s };
        let reps = rows / b;
        pass.yrep.clear();
        pass.yrep.extend((0..rows).map(|r| y[r % b]));
        let fc = &pass.caches[nl - 1][0];
        let ve = self
            .likelihood
            .variational_expectations(&pass.yrep, &fc.mean, &fc.var)?;
        let scale = n_total as f64 / (b * reps) as f64;
        let elbo = scale * ve.value - self.kl();
        Ok((elbo, ve, scale))
    }

    /// Monte Carlo ELBO on a batch out of `n_total` points with `ε` from the model's RNG (which
    /// advances), its gradient in the internal buffers.
    pub(super) fn elbo_grad_inner(
        &mut self,
        x: MatRef<'_, f64>,
        y: &[f64],
        n_total: usize,
        with_grad: bool,
    ) -> Result<(f64, Vec<f64>)> {
        let s = self.config.elbo_samples();
        let b = x.nrows();
        let nl = self.layers.len();
        let mut pass = std::mem::take(&mut self.pass);
        let mut rng = self.rng.clone();
        let r = self.forward_elbo(x, y, n_total, &mut pass, &mut rng);
        self.rng = rng;
        let (elbo, ve, scale) = match r {
            Ok(v) => v,
            Err(e) => {
                self.pass = pass;
                return Err(e);
            }
        };
        if !with_grad {
            self.pass = pass;
            return Ok((elbo, Vec::new()));
        }
        for g in self.grads.iter_mut().flatten() {
            g.clear();
        }
        let Pass {
            caches,
            f,
            eps,
            dx: dxs,
            dmu,
            dvar,
            ..
        } = &mut pass;
        dmu.clear();
        dmu.extend(ve.d_mean.iter().map(|g| scale * g));
        dvar.clear();
        dvar.extend(ve.d_var.iter().map(|g| scale * g));
        let lik_grad: Vec<f64> = ve.d_params.iter().map(|g| scale * g).collect();
        dxs.resize_with(nl, || Mat::zeros(0, 0));
        // reverse through the layers; dxs[l] = ∂/∂(input of layer l), l ≥ 1
        for l in (0..nl).rev() {
            let units = &self.layers[l];
            let rows_in = if l == 0 { b } else { b * s };
            let input: MatRef<'_, f64> = if l == 0 { x } else { f[l - 1].as_ref() };
            let (below, above) = dxs.split_at_mut(l + 1);
            let mut dx = if l > 0 {
                let m = &mut below[l];
                ensure(m, rows_in, input.ncols());
                m.fill(0.0);
                Some(m)
            } else {
                None
            };
            if l + 1 == nl {
                let r = units[0].backward(
                    input,
                    &mut caches[l][0],
                    dmu,
                    dvar,
                    &mut self.grads[l][0],
                    dx.as_mut().map(|m| m.as_mut()),
                );
                if let Err(e) = r {
                    self.pass = pass;
                    return Err(e);
                }
            } else {
                let df = &above[0];
                for (j, u) in units.iter().enumerate() {
                    let c = &mut caches[l][j];
                    dmu.clear();
                    dmu.resize(rows_in, 0.0);
                    dvar.clear();
                    dvar.resize(rows_in, 0.0);
                    let dfc = df.col_as_slice(j);
                    let ec = eps[l].col_as_slice(j);
                    for r in 0..b * s {
                        let src = if rows_in == b { r % b } else { r };
                        let sd = c.var[src].max(1e-12).sqrt();
                        dmu[src] += dfc[r];
                        if c.var[src] > 1e-12 {
                            dvar[src] += dfc[r] * ec[r] * 0.5 / sd;
                        }
                    }
                    let r = u.backward(
                        input,
                        c,
                        dmu,
                        dvar,
                        &mut self.grads[l][j],
                        dx.as_mut().map(|m| m.as_mut()),
                    );
                    if let Err(e) = r {
                        self.pass = pass;
                        return Err(e);
                    }
                }
            }
        }
        for (units, grads) in self.layers.iter().zip(self.grads.iter_mut()) {
            for (u, g) in units.iter().zip(grads.iter_mut()) {
                u.kl_backward(-1.0, g);
            }
        }
        self.pass = pass;
        Ok((elbo, lik_grad))
    }

    /// Monte Carlo ELBO estimate (nats) on a batch out of `n_total` points, with `ε` from a
    /// fixed seed derived from the model's (so repeated calls agree; see
    /// [`DeepGp::elbo_seeded`] for other draws). The model is not changed.
    pub fn elbo(&self, x: MatRef<'_, f64>, y: &[f64], n_total: usize) -> Result<f64> {
        self.elbo_seeded(x, y, n_total, self.config.seed.wrapping_add(ELBO_SEED))
    }

    /// The Monte Carlo ELBO with `ε` from the model's own RNG, which advances (what
    /// [`DeepGp::fit`] reports before and after its steps).
    pub(super) fn elbo_model_rng(
        &mut self,
        x: MatRef<'_, f64>,
        y: &[f64],
        n_total: usize,
    ) -> Result<f64> {
        Ok(self.elbo_grad_inner(x, y, n_total, false)?.0)
    }

    /// Monte Carlo ELBO and its flat gradient (in [`GpModel::params`] order) with `ε` drawn
    /// from a fresh RNG seeded by `seed` (so that finite differences see the same noise).
    pub fn elbo_and_grad_seeded(
        &mut self,
        x: MatRef<'_, f64>,
        y: &[f64],
        n_total: usize,
        seed: u64,
    ) -> Result<(f64, Vec<f64>)> {
        let saved = std::mem::replace(&mut self.rng, ChaCha8Rng::seed_from_u64(seed));
        let r = self.elbo_and_flat_grad(x, y, n_total);
        self.rng = saved;
        r
    }

    /// Monte Carlo ELBO with `ε` from a fresh RNG seeded by `seed` (the model is not changed).
    pub fn elbo_seeded(
        &self,
        x: MatRef<'_, f64>,
        y: &[f64],
        n_total: usize,
        seed: u64,
    ) -> Result<f64> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut pass = Pass::default();
        Ok(self.forward_elbo(x, y, n_total, &mut pass, &mut rng)?.0)
    }

    pub(super) fn elbo_and_flat_grad(
        &mut self,
        x: MatRef<'_, f64>,
        y: &[f64],
        n_total: usize,
    ) -> Result<(f64, Vec<f64>)> {
        let (e, lik) = self.elbo_grad_full(x, y, n_total)?;
        let mut out = Vec::with_capacity(self.n_params());
        for (units, grads) in self.layers.iter().zip(&self.grads) {
            for (u, g) in units.iter().zip(grads) {
                u.grad_into(g, &mut out);
            }
        }
        out.extend(lik);
        Ok((e, out))
    }

    pub(super) fn elbo_grad_full(
        &mut self,
        x: MatRef<'_, f64>,
        y: &[f64],
        n_total: usize,
    ) -> Result<(f64, Vec<f64>)> {
        self.elbo_grad_inner(x, y, n_total, true)
    }
}
