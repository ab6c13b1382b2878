//! CSIL's `hetstattri` policy (reference `sil/networks.py`, `StationaryHeteroskedasticNormal
//! TanhDistribution` with `triangle_activation`): an ELU trunk with orthogonal initialisation
//! whose last (bottleneck) layer is activated too (`hk.nets.MLP(..., activate_final=True)`),
//! gprl-nn's [`StationaryHead`] (features, mean, heteroscedastic std) and the tanh-squashed
//! Gaussian of [`TanhGaussian`] on `(μ, ln σ)`; evaluation acts on the mode `tanh(μ)`.
//!
//! Passes: [`StationaryPolicy::forward`] (μ, σ), [`StationaryPolicy::sample`] (a reparameterised
//! draw and its log-likelihood) with [`StationaryPolicy::sample_backward`], and
//! [`StationaryPolicy::log_prob`], the likelihood of given actions with its derivatives with
//! respect to the mean, the std and the action (the action derivative is what the KL to π_BC in
//! the actor loss needs), with [`StationaryPolicy::backward`] for a parameter gradient.

use crate::error::{ImitationError, Result};
use gprl_nn::{
    Activation, Cache, Float, Init, LayerSpec, Mlp, SquashedSample, StationaryCache,
    StationaryHead, StationaryShape, TanhGaussian,
};
use rand::Rng;

/// The squashed Gaussian's constants (SB3's ϵ = 1e-6 in `ln(1 − a² + ϵ)`; σ ≥ 2.7e-3 keeps the
/// log-std clamp inactive).
pub const GAUSS: TanhGaussian = TanhGaussian::SB3;

pub(crate) fn nn(e: gprl_nn::NnError) -> ImitationError {
    ImitationError::Network(e.to_string())
}

/// Sizes of the policy (the reference: trunk [256, 256], bottleneck 12, 256 features; gprl's
/// default is smaller for two cores, see `docs/design/csil-continuous.md`).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PolicyConfig {
    /// ELU hidden layers of the trunk.
    pub hidden: Vec<usize>,
    /// The trunk's (ELU-activated) bottleneck width `k`.
    pub bottleneck: usize,
    /// Stationary features `F` (even).
    pub features: usize,
}

impl Default for PolicyConfig {
    fn default() -> Self {
        Self {
            hidden: vec![64, 64],
            bottleneck: 8,
            features: 64,
        }
    }
}

/// The policy's parameters.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(bound = "T: Float")]
pub struct StationaryPolicy<T: Float = f32> {
    /// `obs → hidden… → bottleneck`, ELU after every layer.
    pub trunk: Mlp<T>,
    /// The stationary heteroscedastic head.
    pub head: StationaryHead<T>,
}

/// Gradients of a [`StationaryPolicy`] (same layout).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PolicyGrads<T: Float = f32> {
    /// Of the trunk.
    pub trunk: Vec<T>,
    /// Of the head.
    pub head: Vec<T>,
}

impl<T: Float> PolicyGrads<T> {
    /// `self += c · other`.
    pub fn add_scaled(&mut self, other: &Self, c: T) {
        for (a, b) in self.trunk.iter_mut().zip(&other.trunk) {
            *a += c * *b;
        }
        for (a, b) in self.head.iter_mut().zip(&other.head) {
            *a += c * *b;
        }
    }
}

/// Buffers of one batched pass.
#[derive(Clone, Debug, Default)]
pub struct PolicyPass<T: Float = f32> {
    trunk: Cache<T>,
    /// The head's pass (means and stds in `head.mean`, `head.std`).
    pub head: StationaryCache<T>,
    log_std: Vec<T>,
    /// The last draw.
    pub sample: SquashedSample<T>,
    /// `log π` of the last [`StationaryPolicy::log_prob`] call.
    pub log_prob: Vec<T>,
    /// Its `∂ log π / ∂μ` (`[batch, d]`).
    pub dlp_dmean: Vec<T>,
    /// Its `∂ log π / ∂σ`.
    pub dlp_dstd: Vec<T>,
    /// Its `∂ log π / ∂a`.
    pub dlp_daction: Vec<T>,
    d_mean: Vec<T>,
    d_std: Vec<T>,
    d_x: Vec<T>,
}

impl<T: Float> StationaryPolicy<T> {
    /// A fresh policy (orthogonal trunk, the head's reference initialisation).
    pub fn new<R: Rng + ?Sized>(
        obs_dim: usize,
        act_dim: usize,
        cfg: &PolicyConfig,
        rng: &mut R,
    ) -> Result<Self> {
        let mut specs: Vec<LayerSpec> = cfg
            .hidden
            .iter()
            .map(|&h| LayerSpec::new(h, Activation::ELU).with_init(Init::Orthogonal { gain: 1.0 }))
            .collect();
        specs.push(
            LayerSpec::new(cfg.bottleneck, Activation::ELU)
                .with_init(Init::Orthogonal { gain: 1.0 }),
        );
        let trunk = Mlp::from_specs(obs_dim, &specs, rng).map_err(nn)?;
        let head = StationaryHead::new(
            StationaryShape {
                inputs: cfg.bottleneck,
                features: cfg.features,
                actions: act_dim,
            },
            rng,
        )
        .map_err(nn)?;
        Ok(Self { trunk, head })
    }

    /// Observation dimension.
    pub fn obs_dim(&self) -> usize {
        self.trunk.input_dim()
    }
    /// Action dimension.
    pub fn act_dim(&self) -> usize {
        self.head.shape.actions
    }
    /// Zero gradients.
    pub fn zero_grads(&self) -> PolicyGrads<T> {
        PolicyGrads {
            trunk: vec![T::ZERO; self.trunk.num_params()],
            head: vec![T::ZERO; self.head.num_params()],
        }
    }
    /// Same shapes as `o`, finite parameters.
    pub fn check(&self) -> Result<()> {
        self.head.validate().map_err(nn)?;
        if self.trunk.output_dim() != self.head.shape.inputs {
            return Err(ImitationError::Network(format!(
                "trunk outputs {} values, the head takes {}",
                self.trunk.output_dim(),
                self.head.shape.inputs
            )));
        }
        if !self
            .trunk
            .params
            .iter()
            .chain(&self.head.params)
            .all(|v| v.is_finite())
        {
            return Err(ImitationError::Network(
                "non-finite policy parameters".into(),
            ));
        }
        Ok(())
    }

    /// Means and stds of `[batch, obs_dim]` observations into `pass.head`.
    pub fn forward(&self, obs: &[T], batch: usize, pass: &mut PolicyPass<T>) -> Result<()> {
        let x = self
            .trunk
            .forward(obs, batch, &mut pass.trunk)
            .map_err(nn)?
            .to_vec();
        self.head.forward(&x, batch, &mut pass.head).map_err(nn)
    }

    /// Reverse pass from `∂L/∂μ`, `∂L/∂σ` of the last forward pass; `std_through_features =
    /// false` is the faithful loss's stop-gradient. Overwrites `grads`.
    pub fn backward(
        &self,
        pass: &mut PolicyPass<T>,
        d_mean: &[T],
        d_std: &[T],
        std_through_features: bool,
        grads: &mut PolicyGrads<T>,
    ) -> Result<()> {
        let b = pass.head.batch();
        pass.d_x.clear();
        pass.d_x.resize(b * self.head.shape.inputs, T::ZERO);
        self.head
            .backward(
                &mut pass.head,
                d_mean,
                d_std,
                std_through_features,
                &mut grads.head,
                &mut pass.d_x,
            )
            .map_err(nn)?;
        self.trunk
            .backward(&mut pass.trunk, &pass.d_x, &mut grads.trunk)
            .map_err(nn)
    }

    /// A reparameterised draw `a = tanh(μ + σ ε)` with `log π(a|s)` (in `pass.sample`).
    pub fn sample(
        &self,
        obs: &[T],
        batch: usize,
        noise: &[T],
        pass: &mut PolicyPass<T>,
    ) -> Result<()> {
        self.forward(obs, batch, pass)?;
        pass.log_std.clear();
        pass.log_std.extend(pass.head.std.iter().map(|s| s.ln()));
        GAUSS
            .sample(
                &pass.head.mean,
                &pass.log_std,
                noise,
                self.act_dim(),
                &mut pass.sample,
            )
            .map_err(nn)
    }

    /// Reverse pass of [`sample`](Self::sample) from `∂L/∂a` and `∂L/∂log π`; overwrites
    /// `grads`.
    pub fn sample_backward(
        &self,
        pass: &mut PolicyPass<T>,
        d_action: &[T],
        d_log_prob: &[T],
        grads: &mut PolicyGrads<T>,
    ) -> Result<()> {
        let n = pass.head.mean.len();
        let mut dm = vec![T::ZERO; n];
        let mut dl = vec![T::ZERO; n];
        GAUSS
            .sample_backward(&pass.sample, d_action, d_log_prob, &mut dm, &mut dl)
            .map_err(nn)?;
        for (d, s) in dl.iter_mut().zip(&pass.head.std) {
            *d = *d / *s; // ∂/∂σ = ∂/∂ln σ / σ
        }
        self.backward(pass, &dm, &dl, true, grads)
    }

    /// `log π(a|s)` of given actions in `[−1, 1]` into `pass.log_prob`, with the per-element
    /// derivatives with respect to μ, σ and a (`pass.dlp_*`). `u = atanh(clamp(a, ±(1 − eps)))`
    /// as [`TanhGaussian::log_prob`]; `∂/∂a = −(u − μ)/σ² · du/da + 2a/(1 − a² + ϵ)` (0 through
    /// `u` where the clamp is active).
    #[allow(clippy::needless_range_loop)]
    pub fn log_prob(
        &self,
        obs: &[T],
        actions: &[T],
        batch: usize,
        pass: &mut PolicyPass<T>,
    ) -> Result<()> {
        self.forward(obs, batch, pass)?;
        let d = self.act_dim();
        let n = batch * d;
        if actions.len() != n {
            return Err(ImitationError::ShapeMismatch {
                what: "policy log_prob actions",
                expected: n,
                got: actions.len(),
            });
        }
        pass.log_std.clear();
        pass.log_std.extend(pass.head.std.iter().map(|s| s.ln()));
        pass.log_prob.resize(batch, T::ZERO);
        pass.dlp_dmean.resize(n, T::ZERO);
        pass.dlp_dstd.resize(n, T::ZERO);
        GAUSS
            .log_prob(
                &pass.head.mean,
                &pass.log_std,
                actions,
                d,
                &mut pass.log_prob,
                Some((&mut pass.dlp_dmean, &mut pass.dlp_dstd)),
            )
            .map_err(nn)?;
        pass.dlp_daction.clear();
        let edge = T::ONE - T::EPSILON;
        let eps = T::from_f64(GAUSS.epsilon);
        let two = T::from_f64(2.0);
        for i in 0..n {
            let s = pass.head.std[i];
            pass.dlp_dstd[i] = pass.dlp_dstd[i] / s;
            let a = actions[i];
            let inside = a > -edge && a < edge;
            // ∂ log N(u; μ, σ)/∂u = −(u − μ)/σ² = −dlp_dmean
            let du_da = if inside {
                T::ONE / (T::ONE - a * a)
            } else {
                T::ZERO
            };
            pass.dlp_daction
                .push(-pass.dlp_dmean[i] * du_da + two * a / (T::ONE - a * a + eps));
        }
        Ok(())
    }

    /// The parameter gradient of `Σ_b w_b log π(a_b|s_b)` after [`log_prob`](Self::log_prob);
    /// overwrites `grads`.
    pub fn log_prob_backward(
        &self,
        pass: &mut PolicyPass<T>,
        w: &[T],
        grads: &mut PolicyGrads<T>,
    ) -> Result<()> {
        let d = self.act_dim();
        pass.d_mean.clear();
        pass.d_std.clear();
        for (i, (m, s)) in pass.dlp_dmean.iter().zip(&pass.dlp_dstd).enumerate() {
            pass.d_mean.push(w[i / d] * *m);
            pass.d_std.push(w[i / d] * *s);
        }
        let (dm, ds) = (
            std::mem::take(&mut pass.d_mean),
            std::mem::take(&mut pass.d_std),
        );
        let r = self.backward(pass, &dm, &ds, true, grads);
        pass.d_mean = dm;
        pass.d_std = ds;
        r
    }

    /// The mode `tanh(μ)` of one observation (in `[−1, 1]`).
    pub fn mode(&self, obs: &[T]) -> Result<Vec<T>> {
        let mut pass = PolicyPass::default();
        self.forward(obs, 1, &mut pass)?;
        Ok(pass.head.mean.iter().map(|m| m.tanh()).collect())
    }
}
