//! Element-wise activations with first and second derivatives, both expressed through the
//! activation's **output** `a = σ(z)` (so the forward pass need not keep `z`).

use crate::Float;

/// An element-wise nonlinearity (PyTorch `nn.Identity`, `nn.ReLU`, `nn.ELU`, `nn.Tanh`).
///
/// Serialised externally tagged in snake case: `"relu"`, `"tanh"`, `{"elu": {"alpha": 1.0}}`.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Activation {
    /// `a = z`.
    Identity,
    /// `a = max(z, 0)` (Nair & Hinton 2010; `torch.nn.ReLU`). The derivative at 0 is taken as 0,
    /// as PyTorch does; the second derivative is 0 everywhere.
    Relu,
    /// `a = z` for `z > 0`, else `α (e^z − 1)` (Clevert et al. 2016, "Fast and accurate deep
    /// network learning by exponential linear units"; `torch.nn.ELU`, default α = 1).
    Elu {
        /// α (PyTorch default 1.0); must be > 0 for the output-based derivatives.
        alpha: f64,
    },
    /// `a = tanh(z)` (`torch.nn.Tanh`).
    Tanh,
}

impl Activation {
    /// ELU with PyTorch's default α = 1.
    pub const ELU: Activation = Activation::Elu { alpha: 1.0 };

    /// Apply in place: `x ← σ(x)` (`f32`: vectorised `tanh` / `expm1` of a few ulp,
    /// [`crate::vmath`]; `f64`: libm's).
    #[inline]
    pub fn apply<T: Float>(self, x: &mut [T]) {
        match self {
            Activation::Identity => {}
            Activation::Relu => x.iter_mut().for_each(|v| *v = v.max(T::ZERO)),
            Activation::Elu { alpha } => T::elu_slice(x, T::from_f64(alpha)),
            Activation::Tanh => T::tanh_slice(x),
        }
    }

    /// `σ'(z)` from the output `a = σ(z)`.
    #[inline(always)]
    pub fn d1<T: Float>(self, a: T) -> T {
        match self {
            Activation::Identity => T::ONE,
            Activation::Relu => {
                if a > T::ZERO {
                    T::ONE
                } else {
                    T::ZERO
                }
            }
            Activation::Elu { alpha } => {
                if a > T::ZERO {
                    T::ONE
                } else {
                    a + T::from_f64(alpha)
                }
            }
            Activation::Tanh => T::ONE - a * a,
        }
    }

    /// `σ''(z)` from the output `a = σ(z)` (ReLU: 0; ELU: `α e^z` for `z ≤ 0`; tanh:
    /// `−2a(1 − a²)`).
    #[inline(always)]
    pub fn d2<T: Float>(self, a: T) -> T {
        match self {
            Activation::Identity | Activation::Relu => T::ZERO,
            Activation::Elu { alpha } => {
                if a > T::ZERO {
                    T::ZERO
                } else {
                    a + T::from_f64(alpha)
                }
            }
            Activation::Tanh => -(a + a) * (T::ONE - a * a),
        }
    }

    /// Backward in place: `g ← g ⊙ σ'(z)` given the outputs `a` (same length as `g`).
    /// For ReLU this keeps `g` where `a > 0` and writes 0 elsewhere, without multiplying
    /// (bit-identical to the masked form, since a ReLU output is never NaN), as a select the
    /// compiler vectorises (a conditional store it does not: that loop took 17 % of a SAC
    /// update).
    #[inline]
    pub fn backward<T: Float>(self, a: &[T], g: &mut [T]) {
        match self {
            Activation::Identity => {}
            Activation::Relu => {
                for (g, a) in g.iter_mut().zip(a) {
                    *g = if *a > T::ZERO { *g } else { T::ZERO };
                }
            }
            _ => {
                for (g, a) in g.iter_mut().zip(a) {
                    *g *= self.d1(*a);
                }
            }
        }
    }

    /// `Err` unless the parameters are valid (ELU needs a finite α > 0).
    pub fn validate(self) -> crate::Result<()> {
        match self {
            Activation::Elu { alpha } if !(alpha > 0.0 && alpha.is_finite()) => {
                Err(crate::NnError::Invalid {
                    what: "ELU alpha",
                    why: format!("{alpha} must be finite and > 0"),
                })
            }
            _ => Ok(()),
        }
    }
}
