//! Posterior function samples: one draw of every output's last-layer weights, fixed for the life
//! of the sample, so a rollout sees one consistent function (PSRL's posterior sample).

use std::sync::Arc;

use gprl_control::dynamics::StateModel;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use super::objective::Posterior;
use super::predict::{delta_mean, Predictor};
use crate::data::check_len;
use crate::error::Result;

/// One function of the NLM posterior (or its mean): weights `w_j` (standardised) fixed,
/// `Δ(s, a) = μ_Δ + σ_Δ ⊙ [φ(x)ᵀ w_j]_j`, no aleatoric noise. As a [`StateModel`] it predicts
/// `s' = s + Δ(s, a)` (angle entries are not re-wrapped). Cheap to clone (the feature map is
/// shared).
#[derive(Clone, Debug)]
pub struct NlmSample {
    pred: Arc<Predictor>,
    /// `[d_s, P]`.
    w: Vec<f64>,
}

impl NlmSample {
    pub(crate) fn mean(pred: Arc<Predictor>, post: &Posterior) -> Self {
        Self {
            pred,
            w: post.mean.clone(),
        }
    }

    /// `w_j = m_j + S_j z_j`, `z_j ~ N(0, I)`, drawn output by output, entry by entry.
    pub(crate) fn draw(pred: Arc<Predictor>, post: &Posterior, rng: &mut ChaCha8Rng) -> Self {
        let (p, d) = (post.p, post.d);
        let mut w = post.mean.clone();
        let mut z = vec![0.0; p];
        for j in 0..d {
            z.iter_mut().for_each(|v| *v = StandardNormal.sample(rng));
            let s = post.factor_of(j);
            for (a, wa) in w[j * p..(j + 1) * p].iter_mut().enumerate() {
                *wa += s[a * p..(a + 1) * p]
                    .iter()
                    .zip(&z)
                    .map(|(x, y)| x * y)
                    .sum::<f64>();
            }
        }
        Self { pred, w }
    }

    /// The weights `[d_s, P]` (standardised units).
    pub fn weights(&self) -> &[f64] {
        &self.w
    }

    /// `Δ` (`out`, `[K, d_s]`) of the batch `s` (`[K, d_s]`), `a` (`[K, d_a]`): the sampled
    /// function's state difference, for residual models (`s' = s + Δ_base + Δ_NLM`).
    pub fn delta(&self, s: &[f64], a: &[f64], out: &mut [f64]) -> Result<()> {
        let ds = self.pred.encoding.state_dim;
        let k = self.pred.check_batch(s, a)?;
        check_len("delta out [K, d_s]", k * ds, out.len())?;
        self.pred
            .with_features(s, a, |_, phi, _| delta_mean(&self.pred, phi, &self.w, out))
    }
}

impl StateModel for NlmSample {
    fn state_dim(&self) -> usize {
        self.pred.encoding.state_dim
    }
    fn action_dim(&self) -> usize {
        self.pred.encoding.action_dim
    }
    fn predict(
        &self,
        states: &[f64],
        actions: &[f64],
        next: &mut [f64],
        _rewards: &mut [f64],
    ) -> gprl_control::Result<()> {
        self.delta(states, actions, next)
            .map_err(to_control_error)?;
        for (n, s) in next.iter_mut().zip(states) {
            *n += s;
        }
        Ok(())
    }
}

/// A model error as the control crate's error (shape and finiteness errors keep their kind).
pub(crate) fn to_control_error(e: crate::error::ModelError) -> gprl_control::ControlError {
    use crate::error::ModelError as M;
    use gprl_control::ControlError as C;
    match e {
        M::ShapeMismatch {
            what,
            expected,
            got,
        } => C::ShapeMismatch {
            op: what,
            expected,
            got,
        },
        M::NonFinite { what, .. } => C::NonFinite { what },
        other => C::InvalidConfig {
            field: "nlm model",
            value: other.to_string(),
            reason: "prediction failed",
        },
    }
}
