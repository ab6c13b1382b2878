//! Joint draws for Thompson sampling: one *joint* Gaussian draw per unit over all query points,
//! fed layer by layer (Salimbeni & Deisenroth 2017, section 3.2, with full covariances).

use faer::{Mat, MatRef};
use rand::RngCore;

use super::{DeepGp, DgpFactors};
use crate::error::{check_dim, Result};
use crate::model::{sample_mvn, FullCovPrediction};

impl DeepGp {
    /// One joint draw of the deep GP's output at the rows of `x`: each layer's units are sampled
    /// jointly over all points (full covariance), and the draw is fed to the next layer.
    pub fn sample_joint_once(&self, x: MatRef<'_, f64>, rng: &mut dyn RngCore) -> Result<Vec<f64>> {
        let mut f = self.factor()?;
        self.sample_joint_with(&mut f, x, rng)
    }

    /// [`DeepGp::sample_joint_once`] with precomputed factors (the same draw for the same
    /// `rng` state): O(M² N) per unit instead of an O(M³) factorisation per unit — the cheap
    /// Thompson draw over the actions of a state.
    pub fn sample_joint_with(
        &self,
        factors: &mut DgpFactors,
        x: MatRef<'_, f64>,
        rng: &mut dyn RngCore,
    ) -> Result<Vec<f64>> {
        let FullCovPrediction { mean, cov } = self.joint_final_gaussian(factors, x, rng)?;
        let d = sample_mvn(&mean, cov.as_ref(), 1, rng)?;
        Ok((0..mean.len()).map(|i| d[(0, i)]).collect())
    }

    /// Joint draws through the hidden layers, then the final layer's Gaussian (mean, full cov).
    pub(super) fn joint_final_gaussian(
        &self,
        factors: &mut DgpFactors,
        x: MatRef<'_, f64>,
        rng: &mut dyn RngCore,
    ) -> Result<FullCovPrediction> {
        check_dim(
            "DeepGp",
            "columns of x",
            self.layers[0][0].input_dim(),
            x.ncols(),
        )?;
        self.check_factors(factors)?;
        let caches = &mut factors.pass.caches;
        let n = x.nrows();
        let mut input = x.to_owned();
        let nl = self.layers.len();
        for (units, cs) in self.layers[..nl - 1].iter().zip(caches.iter_mut()) {
            let mut next = Mat::<f64>::zeros(n, units.len());
            for (j, (u, c)) in units.iter().zip(cs.iter_mut()).enumerate() {
                u.forward_with_factor(input.as_ref(), c)?;
                let cov = u.full_cov(input.as_ref(), c)?;
                let d = sample_mvn(&c.mean, cov.as_ref(), 1, rng)?;
                for i in 0..n {
                    next[(i, j)] = d[(0, i)];
                }
            }
            input = next;
        }
        let u = &self.layers[nl - 1][0];
        let c = &mut caches[nl - 1][0];
        u.forward_with_factor(input.as_ref(), c)?;
        let cov = u.full_cov(input.as_ref(), c)?;
        Ok(FullCovPrediction {
            mean: c.mean.clone(),
            cov,
        })
    }
}
