//! Building the q model a config names ([`build`]; [`from_config`] is the agent's default
//! [`crate::gpq::ModelFactory`]).

use super::dgp::DgpQModel;
use super::exact::ExactQModel;
use super::svgp::SvgpQModel;
use super::QModel;
use crate::error::Result;
use crate::gpq::config::{GpqConfig, GpqModelConfig};

/// Build the model `model` names for `dim`-dimensional inputs from the first data (`x` row-major
/// `[n, dim]`, `lr` the Adam learning rate); with no data, an empty model for [`QModel::load`].
/// The exact model ignores the data (it is fitted in [`QModel::data_changed`]).
pub fn build(
    model: &GpqModelConfig,
    lr: f64,
    dim: usize,
    x: &[f64],
    y: &[f64],
    seed: u64,
) -> Result<Box<dyn QModel>> {
    Ok(match model {
        GpqModelConfig::Svgp(c) => Box::new(SvgpQModel::new(c, lr, dim, x, y, seed)?),
        GpqModelConfig::Dgp(c) => Box::new(DgpQModel::new(c, lr, dim, x, y, seed)?),
        GpqModelConfig::Exact(c) => Box::new(ExactQModel::new(
            dim,
            c.lengthscale,
            c.signal_variance,
            c.noise_variance,
        )?),
    })
}

/// [`build`] with the model and learning rate of a GP-Q config (the signature of
/// [`crate::gpq::ModelFactory`]).
pub fn from_config(
    cfg: &GpqConfig,
    dim: usize,
    x: &[f64],
    y: &[f64],
    seed: u64,
) -> Result<Box<dyn QModel>> {
    build(&cfg.model, cfg.learning_rate, dim, x, y, seed)
}
