//! Parameter transforms (unconstrained ↔ positive) and optimisers on flat parameter vectors.
//!
//! Positive hyperparameters (lengthscales, variances, noise) are stored unconstrained, θ ∈ ℝ,
//! and mapped to the positive reals by a [`Transform`]; gradients are taken with respect to θ
//! (GPflow's `positive()` bijector, GPyTorch's `Positive()` constraint, both softplus by default).

use serde::{Deserialize, Serialize};

/// A bijection from ℝ to (0, ∞).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Transform {
    /// `softplus(θ) = log(1 + e^θ)` (GPflow / GPyTorch default), numerically stable both ways.
    #[default]
    Softplus,
    /// `exp(θ)` (scikit-learn optimises log-hyperparameters).
    Exp,
}

impl Transform {
    /// Constrained value `y = t(θ)`.
    #[inline]
    pub fn forward(self, x: f64) -> f64 {
        match self {
            Transform::Softplus => softplus(x),
            Transform::Exp => x.exp(),
        }
    }

    /// Unconstrained value `θ = t⁻¹(y)` for `y > 0`. Returns NaN for `y <= 0` (callers validate).
    #[inline]
    pub fn inverse(self, y: f64) -> f64 {
        match self {
            Transform::Softplus => softplus_inv(y),
            Transform::Exp => {
                if y > 0.0 {
                    y.ln()
                } else {
                    f64::NAN
                }
            }
        }
    }

    /// `dy/dθ` at unconstrained `θ = x`.
    #[inline]
    pub fn derivative(self, x: f64) -> f64 {
        match self {
            Transform::Softplus => sigmoid(x),
            Transform::Exp => x.exp(),
        }
    }
}

/// `log(1 + e^x)` without overflow.
#[inline]
pub fn softplus(x: f64) -> f64 {
    if x > 0.0 {
        x + (-x).exp().ln_1p()
    } else {
        x.exp().ln_1p()
    }
}

/// Inverse of [`softplus`]: `log(e^y − 1) = y + log(1 − e^{−y})`; NaN for `y <= 0`.
#[inline]
pub fn softplus_inv(y: f64) -> f64 {
    if y > 0.0 {
        y + (-(-y).exp_m1()).ln()
    } else {
        f64::NAN
    }
}

/// Logistic sigmoid, the derivative of [`softplus`].
#[inline]
pub fn sigmoid(x: f64) -> f64 {
    if x >= 0.0 {
        1.0 / (1.0 + (-x).exp())
    } else {
        let e = x.exp();
        e / (1.0 + e)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn transforms_round_trip_and_differentiate() {
        for t in [Transform::Softplus, Transform::Exp] {
            for &y in &[1e-9, 1e-3, 0.5, 1.0, 7.0, 300.0] {
                let x = t.inverse(y);
                assert!((t.forward(x) - y).abs() <= 1e-12 * y, "{t:?} {y}");
            }
            for &x in &[-30.0, -2.0, 0.0, 0.7, 40.0] {
                let h = 1e-6;
                let fd = (t.forward(x + h) - t.forward(x - h)) / (2.0 * h);
                assert!((fd - t.derivative(x)).abs() < 1e-6 * (1.0 + fd.abs()));
            }
        }
        assert!(Transform::Softplus.inverse(0.0).is_nan());
        assert!(softplus(800.0).is_finite() && softplus(-800.0) >= 0.0);
    }
}
