//! Monte Carlo posterior policy iteration with Gaussian-process action priors.
//!
//! Part 1 of J. Watson, "Inference, Models and Priors for Control" (thesis defence), after
//! Watson & Peters, "Inferring smooth control: Monte Carlo posterior policy iteration with
//! Gaussian processes", CoRL 2022 (reference code: github.com/JoeMWatson/
//! monte-carlo-posterior-policy-iteration). Sample action sequences from a prior, weight them by
//! return (a pseudo-posterior), refit the prior, repeat.
//!
//! Layout:
//! - [`weights`]: the E-step — CEM (elites), MPPI (fixed α on `c − min c`), AIS, REPS (KL dual),
//!   LBPS (importance-sampled lower bound), ESSPS (target ESS), with bounded scalar searches.
//! - [`priors`]: search distributions and M-steps — [`priors::Gaussian`] (full / diagonal),
//!   [`priors::Coloured`] (iCEM's 1/f^β noise), [`priors::MatrixNormal`] (GP prior over
//!   continuous time, `C(h) ⊗ Σ_out`, kernels SE, Matérn 1/2, 3/2, 5/2, periodic, white) with the
//!   GP time shift; [`priors::PriorConfig`] builds the MPC prior from the action bounds.
//! - [`solver`]: [`Method`], [`MethodConfig`] and [`solver::iterate`], one iteration of the loop.
//! - [`blackbox`]: test functions with correct optima and [`blackbox::optimize`] (`gprl optimize`).
//! - [`dynamics`]: the model seam of the planners — [`dynamics::Dynamics`] (object-safe batched
//!   rollout costs), [`dynamics::BatchStep`] (one batched transition, driven by
//!   [`dynamics::rollout_batched`]), [`dynamics::EnvDynamics`] (the true dynamics: env snapshots)
//!   and [`dynamics::VectorDynamics`] (a learned or closed-form [`dynamics::StateModel`] on
//!   vector states, reward known or learned).
//! - [`mpc`]: [`mpc::Planner`] on any [`dynamics::Dynamics`], [`mpc::plan`] (`gprl plan`) on env
//!   snapshots, [`mpc::run_episode_with`] on a model of the caller's choice, and the time-shift
//!   figure data [`mpc::time_shift_figure`].
//! - [`policy_search`]: episodic search over RBF / Fourier time-feature policies (rolled out on
//!   [`dynamics::EnvDynamics`]).
//! - [`metrics`]: smoothness Sm and power.
//!
//! ```
//! use gprl_control::blackbox::{optimize, OptimizeConfig, TestFunction};
//! use gprl_control::solver::Method;
//! let mut cfg = OptimizeConfig::new(TestFunction::Rastrigin, Method::Lbps, 0);
//! cfg.iters = 20;
//! let res = optimize(&cfg)?;
//! assert!(res.final_cost < 10.0);
//! # Ok::<(), gprl_control::ControlError>(())
//! ```
#![warn(missing_docs)]
// Index loops mirror the formulas (rows, columns, time steps) and stay readable that way.
#![allow(clippy::needless_range_loop)]

pub mod blackbox;
pub mod dynamics;
pub mod error;
pub mod metrics;
pub mod mpc;
mod numpy_normals;
pub mod policy_search;
pub mod priors;
pub mod solver;
pub mod weights;

pub use error::{ControlError, Result};

/// The most memory a configuration may ask for (8 GiB, the one limit of every gprl crate):
/// `validate()` estimates the buffers a run would allocate (samples, covariances, logs) and
/// refuses larger ones with [`ControlError::TooLarge`] instead of aborting in the allocator.
pub use gprl_gp::MEMORY_LIMIT_BYTES;

/// Bytes in binary units, e.g. `12.3 GiB`.
pub use gprl_gp::human_bytes;

/// [`ControlError::TooLarge`] when `bytes` exceeds [`MEMORY_LIMIT_BYTES`].
pub(crate) fn check_bytes(what: impl FnOnce() -> String, bytes: f64) -> Result<()> {
    if bytes.is_finite() && bytes <= MEMORY_LIMIT_BYTES {
        Ok(())
    } else {
        Err(ControlError::TooLarge {
            what: what(),
            bytes,
            limit: MEMORY_LIMIT_BYTES,
        })
    }
}

/// The seeds of `count` runs (episodes or seeds) that start at `first`: `first, first + 1, …,
/// first + count − 1` — the one rule of every gprl command that runs several seeds. A
/// sequence that would pass `u64::MAX` is refused with [`ControlError::SeedOverflow`] (naming
/// `what`) rather than wrapped around, so no two runs share a seed and debug and release builds
/// agree. `count == 0` gives an empty range.
///
/// ```
/// use gprl_control::seed_sequence;
/// assert_eq!(seed_sequence("episodes", 5, 3)?.collect::<Vec<_>>(), [5, 6, 7]);
/// assert_eq!(seed_sequence("episodes", u64::MAX, 1)?.count(), 1);
/// assert!(seed_sequence("episodes", u64::MAX, 2).is_err());
/// # Ok::<(), gprl_control::ControlError>(())
/// ```
pub fn seed_sequence(
    what: &'static str,
    first: u64,
    count: usize,
) -> Result<std::ops::RangeInclusive<u64>> {
    let Some(last) = (count as u64).checked_sub(1) else {
        #[allow(clippy::reversed_empty_ranges)]
        return Ok(1..=0);
    };
    match first.checked_add(last) {
        Some(end) => Ok(first..=end),
        None => Err(ControlError::SeedOverflow {
            what,
            first,
            count: count as u64,
        }),
    }
}

pub use solver::{IterStats, Method, MethodConfig};

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seed_sequences_stop_at_u64_max_instead_of_wrapping() {
        assert_eq!(seed_sequence("s", 0, 0).unwrap().count(), 0);
        assert_eq!(
            seed_sequence("s", u64::MAX - 9, 10).unwrap().last(),
            Some(u64::MAX)
        );
        let e = seed_sequence("--seeds", u64::MAX - 8, 10).unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.contains("--seeds") && msg.contains(&(u64::MAX - 9).to_string()),
            "{msg}"
        );
        assert!(seed_sequence("s", u64::MAX, usize::MAX).is_err());
    }
}
