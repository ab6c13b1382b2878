//! The fitted state an ensemble, its mean model and its samples share.

use gprl_nn::Mlp;

use crate::data::Encoding;
use crate::gp_dynamics::Standardiser;

/// One trained member: the network and its log-variance bounds (`d_s` each).
#[derive(Clone, Debug)]
pub(crate) struct Member {
    pub(crate) net: Mlp<f64>,
    pub(crate) max_lv: Vec<f64>,
    pub(crate) min_lv: Vec<f64>,
}

/// What a fitted ensemble, its mean model and its samples share.
#[derive(Clone, Debug)]
pub(crate) struct EnsembleFit {
    pub(crate) encoding: Encoding,
    pub(crate) x_scale: Standardiser,
    pub(crate) y_scale: Standardiser,
    pub(crate) members: Vec<Member>,
    /// Mean aleatoric variance per output on the training inputs (`Δ` units).
    pub(crate) noise_var: Vec<f64>,
}
