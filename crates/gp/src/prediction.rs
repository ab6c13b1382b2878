//! What the models' predictions return: marginal moments ([`Prediction`]) and the joint
//! Gaussian ([`FullCovPrediction`]) of N query points.
//!
//! This module sits below everything else (it knows only faer and serde), so the likelihoods and
//! every model use the same two types.

use faer::Mat;
use serde::{Deserialize, Serialize};

/// Predictive means and marginal variances at N points (one entry per row of the query inputs).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Prediction {
    /// Predictive means, length N.
    pub mean: Vec<f64>,
    /// Predictive marginal variances (≥ 0), length N.
    pub var: Vec<f64>,
}

impl Prediction {
    /// Number of points N.
    pub fn len(&self) -> usize {
        self.mean.len()
    }

    /// Whether there are no points.
    pub fn is_empty(&self) -> bool {
        self.mean.is_empty()
    }

    /// Marginal standard deviations `√var`.
    pub fn std(&self) -> Vec<f64> {
        self.var.iter().map(|v| v.sqrt()).collect()
    }
}

/// The joint Gaussian predictive of N points: the mean `[N]` and the full covariance `[N, N]`.
#[derive(Debug, Clone, PartialEq)]
pub struct FullCovPrediction {
    /// Predictive means, length N.
    pub mean: Vec<f64>,
    /// Predictive covariance, `[N, N]`, symmetric.
    pub cov: Mat<f64>,
}

impl FullCovPrediction {
    /// Number of points N.
    pub fn len(&self) -> usize {
        self.mean.len()
    }

    /// Whether there are no points.
    pub fn is_empty(&self) -> bool {
        self.mean.is_empty()
    }

    /// The marginals: the mean and the diagonal of the covariance.
    pub fn marginals(&self) -> Prediction {
        Prediction {
            mean: self.mean.clone(),
            var: (0..self.cov.nrows()).map(|i| self.cov[(i, i)]).collect(),
        }
    }
}
