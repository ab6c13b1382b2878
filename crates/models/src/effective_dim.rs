//! The effective dimension `d̃ = Tr{(C + σ² I)⁻¹ C}` of a covariance `C` on a set of points: the
//! model-complexity term of PSRL's Bayesian regret bound
//! `Õ(H^{3/2} (d_s + d_a) √(d̃ T))` (Watson et al., "Posterior sampling reinforcement learning for
//! continuous control with function approximation", in preparation; Janz et al. 2020 write it
//! as `σ⁻² Σ_n σ²(x_n)`).
//!
//! For a covariance with a finite feature map, `C = Φ Σ Φᵀ` (`Φ` `[N, P]`), the trace equals
//! `Tr{Σ ΦᵀΦ (σ² I + Σ ΦᵀΦ)⁻¹}`, a `P × P` computation, and `d̃ ≤ rank(Φ) ≤ P`: SIM2GP's `d̃` is
//! bounded by its number of physical parameters.

use gprl_gp::linalg::{Cholesky, Mat};

use crate::error::{ModelError, Result};

/// `Tr{(C + σ² I)⁻¹ C}` for a symmetric PSD `C` (`[N, N]` row-major) and noise `σ² > 0`, by a
/// Cholesky factor of `C + σ² I`: `d̃ = N − σ² Tr{(C + σ² I)⁻¹}`.
pub fn effective_dim_dense(c: &[f64], n: usize, noise_var: f64) -> Result<f64> {
    if c.len() != n * n {
        return Err(ModelError::ShapeMismatch {
            what: "covariance [N, N]",
            expected: n * n,
            got: c.len(),
        });
    }
    if !(noise_var.is_finite() && noise_var > 0.0) {
        return Err(ModelError::InvalidConfig {
            field: "noise_var",
            value: noise_var.to_string(),
            reason: "must be positive",
        });
    }
    if n == 0 {
        return Ok(0.0);
    }
    let a = Mat::from_fn(n, n, |i, j| {
        c[i * n + j] + if i == j { noise_var } else { 0.0 }
    });
    let chol = Cholesky::factor_without_jitter(a.as_ref()).map_err(|_| {
        ModelError::NotPositiveDefinite {
            what: "C + σ² I",
            jitter: 0.0,
        }
    })?;
    // Tr{A⁻¹} = ‖L⁻¹‖_F².
    let mut inv_l = Mat::<f64>::identity(n, n);
    chol.solve_lower_in_place(inv_l.as_mut());
    let mut tr = 0.0;
    for j in 0..n {
        for i in 0..n {
            tr += inv_l[(i, j)] * inv_l[(i, j)];
        }
    }
    Ok(n as f64 - noise_var * tr)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rank_one_covariance_has_dimension_below_one() {
        // C = φφᵀ with ‖φ‖² = 3: d̃ = 3 / (3 + σ²).
        let phi = [1.0, 1.0, 1.0];
        let c: Vec<f64> = (0..9).map(|k| phi[k / 3] * phi[k % 3]).collect();
        let d = effective_dim_dense(&c, 3, 0.5).unwrap();
        assert!((d - 3.0 / 3.5).abs() < 1e-12, "{d}");
        assert!(effective_dim_dense(&c, 3, 0.0).is_err());
        assert!(effective_dim_dense(&c[..8], 3, 0.1).is_err());
    }
}
