//! Penalties on the input gradient `g = ∂f/∂x` of a network, the regularisers of WGAN-GP
//! (Gulrajani et al. 2017, "Improved training of Wasserstein GANs": `(‖g‖ − 1)²`) and of
//! coherent soft imitation learning (Watson, Huang & Heess 2023, "Coherent soft imitation
//! learning": a gradient penalty on the critic/reward). Used with
//! [`Mlp::penalty_backward`](crate::Mlp::penalty_backward) /
//! [`Mlp::gradient_penalty`](crate::Mlp::gradient_penalty).

use crate::error::check_len;
use crate::{Float, Result};

/// A penalty `P = Σ_rows p(g_row)` on the per-row input gradients (summed over the batch;
/// scale by `λ / batch` for the papers' mean).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GradientPenalty {
    /// `‖g‖²` (zero-centred penalty, e.g. CSIL, R1 of Mescheder et al. 2018).
    SquaredNorm,
    /// `(‖g‖ − 1)²` (one-centred, WGAN-GP). Its gradient at `g = 0` is taken as 0.
    OneCentered,
}

impl GradientPenalty {
    /// `P` for `g` (`[batch, dim]` row-major) and `u = ∂P/∂g` written into `u`.
    pub fn value_and_grad<T: Float>(&self, g: &[T], dim: usize, u: &mut [T]) -> Result<T> {
        check_len("penalty grad", g.len(), u.len())?;
        if dim == 0 || g.len() % dim != 0 {
            return Err(crate::NnError::Invalid {
                what: "penalty dim",
                why: format!("{} values are not rows of {dim}", g.len()),
            });
        }
        let two = T::from_f64(2.0);
        let mut p = T::ZERO;
        for (gr, ur) in g.chunks_exact(dim).zip(u.chunks_exact_mut(dim)) {
            let mut sq = T::ZERO;
            for v in gr {
                sq += *v * *v;
            }
            match self {
                GradientPenalty::SquaredNorm => {
                    p += sq;
                    for (u, v) in ur.iter_mut().zip(gr) {
                        *u = two * *v;
                    }
                }
                GradientPenalty::OneCentered => {
                    let n = sq.sqrt();
                    let d = n - T::ONE;
                    p += d * d;
                    let c = if n > T::ZERO { two * d / n } else { T::ZERO };
                    for (u, v) in ur.iter_mut().zip(gr) {
                        *u = c * *v;
                    }
                }
            }
        }
        Ok(p)
    }
}
