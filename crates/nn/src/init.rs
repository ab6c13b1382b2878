//! Weight initialisation schemes of PyTorch / JAX / Stable-Baselines3.
//!
//! Weights are drawn in PyTorch's `weight[out, in]` row-major order and stored transposed
//! (`[in, out]`, see [`Linear`](crate::Linear)).

use crate::{Float, NnError, Result};
use rand::Rng;
use rand_distr::{Distribution as _, StandardNormal};

/// Which fan a variance-scaling initialiser divides by.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FanMode {
    /// `fan_in` (LeCun, He).
    FanIn,
    /// `fan_out`.
    FanOut,
    /// `(fan_in + fan_out) / 2` (Glorot).
    FanAvg,
}

/// The distribution of a variance-scaling initialiser.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Distribution {
    /// Uniform on `±√(3 scale / n)`.
    Uniform,
    /// Normal with variance `scale / n`.
    Normal,
    /// Normal truncated at two standard deviations, rescaled to variance `scale / n` (JAX's
    /// `variance_scaling(..., "truncated_normal")`, std divided by 0.87962566103423978).
    TruncatedNormal,
}

/// How a dense layer's weight and bias are initialised.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Init {
    /// PyTorch's `nn.Linear.reset_parameters`: `kaiming_uniform_(a = √5)` for the weight and
    /// `U(−1/√fan_in, 1/√fan_in)` for the bias; both reduce to `U(±1/√fan_in)`.
    TorchDefault,
    /// Glorot & Bengio 2010, "Understanding the difficulty of training deep feedforward neural
    /// networks" (`torch.nn.init.xavier_uniform_`): `U(±gain·√(6/(fan_in+fan_out)))`; bias 0.
    XavierUniform {
        /// Gain (1 for linear/sigmoid, 5/3 for tanh, √2 for ReLU: `calculate_gain`).
        gain: f64,
    },
    /// Variance scaling (`jax.nn.initializers.variance_scaling`; LeCun et al. 1998 "Efficient
    /// BackProp" is `scale 1, fan_in`; He et al. 2015 is `scale 2, fan_in`); bias 0.
    VarianceScaling {
        /// Variance scale.
        scale: f64,
        /// Which fan.
        mode: FanMode,
        /// Which distribution.
        distribution: Distribution,
    },
    /// Saxe, McClelland & Ganguli 2014, "Exact solutions to the nonlinear dynamics of learning
    /// in deep linear neural networks" (`torch.nn.init.orthogonal_`: QR of a Gaussian matrix,
    /// signs fixed by `diag(R)`), times `gain`; bias 0 (SB3's `ortho_init`, gain √2 hidden,
    /// 0.01 policy head, 1 value head).
    Orthogonal {
        /// Gain.
        gain: f64,
    },
    /// All zeros (weight and bias).
    Zeros,
}

impl Init {
    /// LeCun normal (`jax.nn.initializers.lecun_normal`: truncated normal, variance `1/fan_in`).
    pub const LECUN_NORMAL: Init = Init::VarianceScaling {
        scale: 1.0,
        mode: FanMode::FanIn,
        distribution: Distribution::TruncatedNormal,
    };
    /// LeCun uniform (`U(±√(3/fan_in))`).
    pub const LECUN_UNIFORM: Init = Init::VarianceScaling {
        scale: 1.0,
        mode: FanMode::FanIn,
        distribution: Distribution::Uniform,
    };
    /// He / Kaiming normal (`torch.nn.init.kaiming_normal_`, ReLU gain: variance `2/fan_in`).
    pub const HE_NORMAL: Init = Init::VarianceScaling {
        scale: 2.0,
        mode: FanMode::FanIn,
        distribution: Distribution::Normal,
    };
    /// Glorot / Xavier uniform with gain 1.
    pub const XAVIER_UNIFORM: Init = Init::XavierUniform { gain: 1.0 };

    /// `Err` for non-finite or negative gains / scales.
    pub fn validate(&self) -> Result<()> {
        let bad = |v: f64| !(v.is_finite() && v >= 0.0);
        match *self {
            Init::XavierUniform { gain } | Init::Orthogonal { gain } if bad(gain) => {
                Err(NnError::Invalid {
                    what: "init gain",
                    why: format!("{gain} must be finite and >= 0"),
                })
            }
            Init::VarianceScaling { scale, .. } if bad(scale) => Err(NnError::Invalid {
                what: "init scale",
                why: format!("{scale} must be finite and >= 0"),
            }),
            _ => Ok(()),
        }
    }

    /// Fill `w` (`[fan_in, fan_out]`, PyTorch's weight transposed) and `b` (`[fan_out]`).
    pub fn fill<T: Float, R: Rng + ?Sized>(
        &self,
        fan_in: usize,
        fan_out: usize,
        w: &mut [T],
        b: &mut [T],
        rng: &mut R,
    ) -> Result<()> {
        self.validate()?;
        crate::error::check_len("init weight", fan_in * fan_out, w.len())?;
        crate::error::check_len("init bias", fan_out, b.len())?;
        if fan_in == 0 || fan_out == 0 {
            return Err(NnError::Invalid {
                what: "layer width",
                why: format!("fan_in {fan_in}, fan_out {fan_out} must be >= 1"),
            });
        }
        let fo = fan_out;
        match *self {
            Init::TorchDefault => {
                let bound = T::ONE / T::from_usize(fan_in).sqrt();
                for o in 0..fo {
                    for i in 0..fan_in {
                        w[i * fo + o] = rng.random_range(-bound..bound);
                    }
                }
                for v in b.iter_mut() {
                    *v = rng.random_range(-bound..bound);
                }
                return Ok(());
            }
            Init::XavierUniform { gain } => {
                let bound = gain * (6.0 / (fan_in + fan_out) as f64).sqrt();
                fill_uniform(w, fan_in, fo, bound, rng);
            }
            Init::VarianceScaling {
                scale,
                mode,
                distribution,
            } => {
                let n = match mode {
                    FanMode::FanIn => fan_in as f64,
                    FanMode::FanOut => fan_out as f64,
                    FanMode::FanAvg => (fan_in + fan_out) as f64 / 2.0,
                };
                let var = scale / n;
                match distribution {
                    Distribution::Uniform => fill_uniform(w, fan_in, fo, (3.0 * var).sqrt(), rng),
                    Distribution::Normal => {
                        let std = var.sqrt();
                        for o in 0..fo {
                            for i in 0..fan_in {
                                let z: f64 = StandardNormal.sample(rng);
                                w[i * fo + o] = T::from_f64(std * z);
                            }
                        }
                    }
                    Distribution::TruncatedNormal => {
                        let std = var.sqrt() / 0.879_625_661_034_239_8;
                        for o in 0..fo {
                            for i in 0..fan_in {
                                let z = loop {
                                    let z: f64 = StandardNormal.sample(rng);
                                    if z.abs() <= 2.0 {
                                        break z;
                                    }
                                };
                                w[i * fo + o] = T::from_f64(std * z);
                            }
                        }
                    }
                }
            }
            Init::Orthogonal { gain } => orthogonal(w, fan_in, fo, gain, rng),
            Init::Zeros => w.iter_mut().for_each(|v| *v = T::ZERO),
        }
        b.iter_mut().for_each(|v| *v = T::ZERO);
        Ok(())
    }
}

fn fill_uniform<T: Float, R: Rng + ?Sized>(
    w: &mut [T],
    fan_in: usize,
    fo: usize,
    bound: f64,
    rng: &mut R,
) {
    for o in 0..fo {
        for i in 0..fan_in {
            w[i * fo + o] = if bound > 0.0 {
                T::from_f64(rng.random_range(-bound..bound))
            } else {
                T::ZERO
            };
        }
    }
}

/// `torch.nn.init.orthogonal_` for `weight[rows = fan_out, cols = fan_in]`: a Gaussian matrix,
/// made tall by transposing if needed, orthonormalised by (twice-iterated) modified
/// Gram-Schmidt, which yields the QR factor with a positive `diag(R)`, as PyTorch's sign fix.
fn orthogonal<T: Float, R: Rng + ?Sized>(
    w: &mut [T],
    fan_in: usize,
    fan_out: usize,
    gain: f64,
    rng: &mut R,
) {
    let (rows, cols) = (fan_out, fan_in);
    let mut a: Vec<f64> = (0..rows * cols)
        .map(|_| StandardNormal.sample(rng))
        .collect();
    // Tall matrix n x k (n >= k), column-major in `q`.
    let transpose = rows < cols;
    let (n, k) = if transpose {
        (cols, rows)
    } else {
        (rows, cols)
    };
    let mut q = vec![0.0f64; n * k];
    for r in 0..rows {
        for c in 0..cols {
            let (i, j) = if transpose { (c, r) } else { (r, c) };
            q[j * n + i] = a[r * cols + c];
        }
    }
    for j in 0..k {
        for _pass in 0..2 {
            for p in 0..j {
                let (qp, qj) = q.split_at_mut(j * n);
                let qp = &qp[p * n..(p + 1) * n];
                let qj = &mut qj[..n];
                let d: f64 = qp.iter().zip(qj.iter()).map(|(x, y)| x * y).sum();
                qj.iter_mut().zip(qp).for_each(|(y, x)| *y -= d * x);
            }
        }
        let col = &mut q[j * n..(j + 1) * n];
        let norm = col.iter().map(|x| x * x).sum::<f64>().sqrt();
        if norm > 0.0 {
            col.iter_mut().for_each(|x| *x /= norm);
        }
    }
    a.clear();
    for r in 0..rows {
        for c in 0..cols {
            let (i, j) = if transpose { (c, r) } else { (r, c) };
            // weight[r, c] -> stored w[c * fan_out + r]
            w[c * fan_out + r] = T::from_f64(gain * q[j * n + i]);
        }
    }
}
