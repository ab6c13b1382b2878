//! Adapters from `gprl_gp`'s SVGP and deep GP to [`crate::gpq::model::QModel`].

use crate::error::{Result, RlError};
use crate::gpq::model::QModel;
use crate::gpq::GpqConfig;

/// Build the SVGP / DGP model of `cfg` for `dim`-dimensional inputs.
pub fn build(
    cfg: &GpqConfig,
    _dim: usize,
    _x: &[f64],
    _y: &[f64],
    _seed: u64,
) -> Result<Box<dyn QModel>> {
    Err(RlError::Gp(format!(
        "model {:?} is not available yet in gprl-gp",
        cfg.model
    )))
}
