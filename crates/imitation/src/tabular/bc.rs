//! Count-based behaviour cloning (the notebook's cell "Behavoural Cloning (BC)"):
//!
//! ```text
//! fit_policy(data, prior) = softmax_a(counts(s, a) + log prior(s, a))
//! bc_pi = fit_policy(experience, prior_policy) + EPS
//! ```
//!
//! The counts enter as logits (a visited pair's count, not its frequency), so a state seen `n`
//! times with one action gives that action `e^n / (e^n + 3)`; unvisited states keep the prior.
//! The `+ EPS` (1e-6) is kept, as the notebook keeps it: the rows then sum to `1 + 4·10⁻⁶`, which
//! every later use (CSIL's `log π_BC`, the evaluation) sees as the notebook does.

use super::mdp::check_len;
use super::soft::EPS;
use crate::error::Result;

/// The notebook's `fit_policy(data, prior) + EPS`: `counts` and `prior` are `[S, A]`.
pub fn behaviour_cloning(counts: &[f64], prior: &[f64], n_actions: usize) -> Result<Vec<f64>> {
    check_len("prior [S, A]", prior, counts.len())?;
    let mut out: Vec<f64> = counts.iter().zip(prior).map(|(c, p)| c + p.ln()).collect();
    for row in out.chunks_mut(n_actions) {
        // exp(x − logsumexp(x)), logsumexp max-shifted (jax.scipy.special.logsumexp).
        let max = row.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let lse = max + row.iter().map(|x| (x - max).exp()).sum::<f64>().ln();
        row.iter_mut().for_each(|x| *x = (*x - lse).exp() + EPS);
    }
    Ok(out)
}
