//! Small dense neural networks with hand-derived gradients, in `f32` or `f64`, shared by the
//! deep-RL agents of `gprl` (DQN today; SAC, CSIL and learned dynamics models next).
//!
//! Everything is batched over row-major `[batch, features]` slices, matmuls go through faer's
//! gemm (`Par::Seq`), and the buffers of a pass live in a reusable [`Cache`], so the per-step
//! hot paths do not allocate. Every gradient is checked against finite differences in the
//! tests (`tests/gradients.rs`).
//!
//! Tour (one concept per module, everything re-exported at the crate root, as candle-nn):
//!
//! - [`Float`] (`float`): the scalar trait, implemented for `f32` (PyTorch's default dtype)
//!   and `f64`.
//! - [`Linear`] (`linear`), [`LayerNorm`] (`layer_norm`, Ba et al. 2016), [`Activation`]
//!   (`activation`: identity, ReLU, ELU, tanh, with first and second derivatives).
//! - [`Mlp`] (`mlp`): `Linear → (LayerNorm) → activation` layers built from [`LayerSpec`]s,
//!   with forward, parameter gradients, input gradients (`∂Q/∂a`) and a second-order pass
//!   for gradient penalties ([`Mlp::penalty_backward`], [`GradientPenalty`] in `penalty`:
//!   WGAN-GP of Gulrajani et al. 2017, CSIL's penalty).
//! - [`Init`] (`init`): PyTorch's default (kaiming-uniform, a = √5), Xavier/Glorot uniform,
//!   variance scaling (LeCun, He), orthogonal (Saxe et al. 2014), zeros.
//! - Policy heads: [`TanhGaussian`] (`tanh_gaussian`: the tanh-squashed diagonal Gaussian of
//!   soft actor-critic with its log-likelihood correction, SB3's `SquashedDiagGaussian` and
//!   `TanhBijector`) and [`StateDependentNoise`] (`gsde`: generalized state-dependent
//!   exploration, Raffin et al. 2021), each with its reverse pass; [`StationaryHead`]
//!   (`stationary`: CSIL's `hetstattri` head — triangle-wave stationary features, a mean and a
//!   heteroscedastic std; Watson et al. 2023, Meronen et al. 2021).
//! - [`Adam`], [`clip_grad_norm`] and [`polyak_update`] (`adam`, Kingma & Ba 2015 with
//!   `torch.optim.Adam` semantics; target-network averaging), [`smooth_l1`] and [`mse`] (`loss`).
//! - [`NnError`] (`error`): shape mismatches and invalid configurations are returned, never
//!   panicked on.
//!
//! ```
//! use gprl_nn::{Activation, Adam, Cache, GradientPenalty, LayerSpec, Mlp, mse};
//! use rand::SeedableRng;
//!
//! let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
//! // A critic Q(s, a) on 3 + 1 inputs: LayerNorm + ELU hidden layers, scalar output.
//! let q: Mlp<f64> = Mlp::from_specs(
//!     4,
//!     &[
//!         LayerSpec::new(16, Activation::ELU).with_layer_norm(),
//!         LayerSpec::new(16, Activation::Tanh),
//!         LayerSpec::new(1, Activation::Identity),
//!     ],
//!     &mut rng,
//! )?;
//! let batch = 2;
//! let x = [0.1, -0.2, 0.3, 0.5, -1.0, 0.4, 0.0, 0.2];
//! let mut cache = Cache::default();
//! let pred = q.forward(&x, batch, &mut cache)?.to_vec();
//!
//! // Regression step: loss gradient -> parameter gradient -> Adam.
//! let mut dloss = vec![0.0; batch];
//! let loss = mse(&pred, &[1.0, 0.0], &mut dloss)?;
//! let mut grad = vec![0.0; q.num_params()];
//! let mut dx = vec![0.0; batch * 4]; // dLoss/dx, e.g. the action part for an actor update
//! q.backward_input(&mut cache, &dloss, &mut grad, &mut dx)?;
//! let mut adam = Adam::new(q.num_params(), 1e-3);
//! let mut q2 = q.clone();
//! adam.step(&mut q2.params, &grad)?;
//!
//! // Gradient penalty sum_rows |dQ/dx|^2 and its parameter gradient (second-order pass).
//! let mut gp_grad = vec![0.0; q.num_params()];
//! let p = q.gradient_penalty(&x, batch, &[1.0; 2], GradientPenalty::SquaredNorm,
//!                            &mut cache, &mut gp_grad)?;
//! assert!(p > 0.0 && loss >= 0.0);
//! # Ok::<(), gprl_nn::NnError>(())
//! ```
#![warn(missing_docs)]

pub mod activation;
pub mod adam;
pub mod error;
pub mod float;
pub mod gsde;
pub mod init;
pub mod layer_norm;
pub mod linear;
pub mod loss;
pub mod mlp;
pub mod penalty;
pub mod stationary;
pub mod tanh_gaussian;
pub mod vmath;

pub use activation::Activation;
pub use adam::{clip_grad_norm, polyak_update, Adam};
pub use error::{NnError, Result};
pub use float::Float;
pub use gsde::{SdeSample, StateDependentNoise};
pub use init::{Distribution, FanMode, Init};
pub use layer_norm::{LayerNorm, LAYER_NORM_EPS};
pub use linear::Linear;
pub use loss::{mse, smooth_l1};
pub use mlp::{Cache, LayerSpec, Mlp};
pub use penalty::GradientPenalty;
pub use stationary::{StationaryCache, StationaryHead, StationaryShape};
pub use tanh_gaussian::{SquashedSample, TanhGaussian};
