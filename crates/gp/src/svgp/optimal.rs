//! The optimal Gaussian `q(u)` for the Gaussian likelihood in closed form (Titsias 2009,
//! "Variational Learning of Inducing Variables in Sparse Gaussian Processes").

use faer::{Mat, MatRef};

use super::{Svgp, UnitCache};
use crate::error::Result;

impl Svgp {
    /// Sets `q(v)` to the optimal Gaussian for the Gaussian likelihood on the full data
    /// (Titsias 2009), in whitened form: with `A = L⁻¹ Kzx`,
    /// `Σ = (I + A Aᵀ/σ²)⁻¹`, `m = Σ A (y − μ₀(X)) / σ²`, `S = chol(Σ)`.
    /// With `Z = X` (and no jitter) the ELBO then equals the exact log marginal likelihood.
    pub fn set_optimal_variational(&mut self, x: MatRef<'_, f64>, y: &[f64]) -> Result<()> {
        self.check_xy("Svgp::set_optimal_variational", x, y)?;
        let mut cache = UnitCache::default();
        self.unit.factor_kzz(&mut cache)?;
        let a = {
            let mut a = self.unit.kernel.k(self.unit.z.as_ref(), x)?;
            crate::linalg::solve_lower_in_place(cache.l.as_ref(), a.as_mut());
            a
        };
        let m = self.unit.num_inducing();
        let noise = self.noise();
        let mut prec = crate::linalg::mm_nt(a.as_ref(), a.as_ref());
        for j in 0..m {
            for i in 0..m {
                prec[(i, j)] /= noise;
            }
            prec[(j, j)] += 1.0;
        }
        let pc = crate::linalg::Cholesky::factor(prec.as_ref())?;
        let sigma = pc.inverse();
        let s = crate::linalg::Cholesky::factor(sigma.as_ref())?;
        let mu0 = self.unit.mean.eval(x)?;
        let r = Mat::from_fn(x.nrows(), 1, |i, _| (y[i] - mu0[i]) / noise);
        let ar = crate::linalg::mm(a.as_ref(), r.as_ref());
        let qm = crate::linalg::mm(sigma.as_ref(), ar.as_ref());
        let q_mu: Vec<f64> = (0..m).map(|i| qm[(i, 0)]).collect();
        self.set_variational(&q_mu, s.l())
    }
}
