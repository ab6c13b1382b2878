//! SAC's actor (SB3 `sac.policies.Actor`): a ReLU trunk `latent_pi` over the observation, then
//! either the squashed Gaussian's two linear heads (`mu`, `log_std`, here one linear layer of
//! width `2·d` whose outputs are `[μ | ℓ]`) or, with gSDE, a linear `mu` head and the log-std
//! *matrix* `L` (`[k, d]`, a parameter, not an output), whose noise reads the trunk's last
//! hidden layer `z` (the latent features). The distributions are `gprl_nn`'s
//! [`TanhGaussian`] and [`StateDependentNoise`].

use super::nn_err;
use crate::error::Result;
use gprl_nn::{Activation, Cache, LayerSpec, Mlp, SdeSample, SquashedSample};
use gprl_nn::{StateDependentNoise, TanhGaussian};
use rand::Rng;

/// The actor's parameters.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Actor {
    /// `obs → net_arch`, ReLU after every layer (SB3 `latent_pi`).
    pub trunk: Mlp,
    /// `k → 2d` (`[μ | ℓ]`) or, with gSDE, `k → d` (μ); identity output.
    pub head: Mlp,
    /// gSDE's log-std matrix `[k, d]` (empty without gSDE).
    pub log_std: Vec<f32>,
    obs_dim: usize,
    act_dim: usize,
    sde: bool,
}

/// Parameter gradients of an [`Actor`] (same layout).
#[derive(Clone, Debug, Default)]
pub struct ActorGrads {
    /// Of the trunk.
    pub trunk: Vec<f32>,
    /// Of the head.
    pub head: Vec<f32>,
    /// Of the gSDE log-std matrix.
    pub log_std: Vec<f32>,
}

/// The buffers of one batched draw, kept for the reverse pass.
#[derive(Clone, Debug, Default)]
pub struct ActorPass {
    trunk: Cache,
    head: Cache,
    mean: Vec<f32>,
    log_std: Vec<f32>,
    gauss: SquashedSample,
    sde: SdeSample,
    d_head: Vec<f32>,
    d_latent: Vec<f32>,
    d_latent2: Vec<f32>,
    d_mean: Vec<f32>,
    d_ls: Vec<f32>,
    is_sde: bool,
}

impl ActorPass {
    /// Actions of the last draw (`[batch, d]`, in `[−1, 1]`).
    pub fn actions(&self) -> &[f32] {
        if self.is_sde {
            &self.sde.actions
        } else {
            &self.gauss.actions
        }
    }
    /// `log π(a | s)` of the last draw (`[batch]`).
    pub fn log_prob(&self) -> &[f32] {
        if self.is_sde {
            &self.sde.log_prob
        } else {
            &self.gauss.log_prob
        }
    }
}

const GAUSS: TanhGaussian = TanhGaussian::SB3;
const SDE: StateDependentNoise = StateDependentNoise::SB3;

impl Actor {
    /// A fresh actor with PyTorch's default initialisation; gSDE's log-std matrix starts at
    /// `log_std_init` everywhere.
    pub fn new<R: Rng + ?Sized>(
        obs_dim: usize,
        act_dim: usize,
        net_arch: &[usize],
        sde: Option<f64>,
        rng: &mut R,
    ) -> Result<Self> {
        let specs: Vec<LayerSpec> = net_arch
            .iter()
            .map(|&h| LayerSpec::new(h, Activation::Relu))
            .collect();
        let trunk = Mlp::from_specs(obs_dim, &specs, rng).map_err(nn_err)?;
        let k = trunk.output_dim();
        let width = if sde.is_some() { act_dim } else { 2 * act_dim };
        let head = Mlp::from_specs(k, &[LayerSpec::new(width, Activation::Identity)], rng)
            .map_err(nn_err)?;
        let log_std = match sde {
            Some(init) => vec![init as f32; k * act_dim],
            None => Vec::new(),
        };
        Ok(Self {
            trunk,
            head,
            log_std,
            obs_dim,
            act_dim,
            sde: sde.is_some(),
        })
    }

    /// Observation width.
    pub fn obs_dim(&self) -> usize {
        self.obs_dim
    }
    /// Action dimension.
    pub fn act_dim(&self) -> usize {
        self.act_dim
    }
    /// Width of the latent features (the trunk's last layer).
    pub fn latent_dim(&self) -> usize {
        self.trunk.output_dim()
    }
    /// Whether the actor explores with gSDE.
    pub fn is_sde(&self) -> bool {
        self.sde
    }
    /// Whether another actor has the same shapes (for checkpoints).
    pub fn same_shape(&self, o: &Actor) -> bool {
        self.sde == o.sde
            && self.obs_dim == o.obs_dim
            && self.act_dim == o.act_dim
            && self.trunk.num_params() == o.trunk.num_params()
            && self.head.num_params() == o.head.num_params()
            && self.log_std.len() == o.log_std.len()
    }

    /// Zeroed gradients of this actor's shape.
    pub fn zero_grads(&self) -> ActorGrads {
        ActorGrads {
            trunk: vec![0.0; self.trunk.num_params()],
            head: vec![0.0; self.head.num_params()],
            log_std: vec![0.0; self.log_std.len()],
        }
    }

    /// A reparameterised draw for a batch of observations (`[batch, obs_dim]`): `noise` is
    /// `[batch, d]` standard normals (squashed Gaussian) or `[k, d]` (gSDE's matrix `E`, one for
    /// the whole batch, as SB3's `reset_noise()` before a gradient step).
    pub fn sample(
        &self,
        obs: &[f32],
        batch: usize,
        noise: &[f32],
        p: &mut ActorPass,
    ) -> Result<()> {
        let d = self.act_dim;
        self.trunk
            .forward(obs, batch, &mut p.trunk)
            .map_err(nn_err)?;
        let out = self
            .head
            .forward(p.trunk.output(), batch, &mut p.head)
            .map_err(nn_err)?;
        p.is_sde = self.sde;
        if self.sde {
            SDE.sample(p.trunk.output(), out, &self.log_std, noise, d, &mut p.sde)
                .map_err(nn_err)
        } else {
            p.mean.clear();
            p.log_std.clear();
            for row in out.chunks_exact(2 * d) {
                p.mean.extend_from_slice(&row[..d]);
                p.log_std.extend_from_slice(&row[d..]);
            }
            GAUSS
                .sample(&p.mean, &p.log_std, noise, d, &mut p.gauss)
                .map_err(nn_err)
        }
    }

    /// Reverse pass of the last [`sample`](Self::sample): from `∂L/∂a` (`[batch, d]`) and
    /// `∂L/∂log π` (`[batch]`), write the parameter gradients into `g` (overwritten).
    pub fn backward(
        &self,
        p: &mut ActorPass,
        d_action: &[f32],
        d_log_prob: &[f32],
        g: &mut ActorGrads,
    ) -> Result<()> {
        let d = self.act_dim;
        let batch = p.trunk.batch();
        let k = self.latent_dim();
        let n = batch * d;
        resize(&mut p.d_latent, batch * k);
        if self.sde {
            resize(&mut p.d_latent2, batch * k);
            resize(&mut p.d_mean, n);
            SDE.sample_backward(
                &p.sde,
                d_action,
                d_log_prob,
                &mut p.d_latent2,
                &mut p.d_mean,
                &mut g.log_std,
            )
            .map_err(nn_err)?;
            self.head
                .backward_input(&mut p.head, &p.d_mean, &mut g.head, &mut p.d_latent)
                .map_err(nn_err)?;
            for (a, b) in p.d_latent.iter_mut().zip(&p.d_latent2) {
                *a += *b;
            }
        } else {
            resize(&mut p.d_mean, n);
            resize(&mut p.d_ls, n);
            GAUSS
                .sample_backward(&p.gauss, d_action, d_log_prob, &mut p.d_mean, &mut p.d_ls)
                .map_err(nn_err)?;
            p.d_head.clear();
            for (m, l) in p.d_mean.chunks_exact(d).zip(p.d_ls.chunks_exact(d)) {
                p.d_head.extend_from_slice(m);
                p.d_head.extend_from_slice(l);
            }
            self.head
                .backward_input(&mut p.head, &p.d_head, &mut g.head, &mut p.d_latent)
                .map_err(nn_err)?;
        }
        self.trunk
            .backward(&mut p.trunk, &p.d_latent, &mut g.trunk)
            .map_err(nn_err)
    }

    /// Latent features and head output for one observation.
    fn features(&self, obs: &[f32]) -> Result<(Vec<f32>, Vec<f32>)> {
        let z = self.trunk.predict_one(obs).map_err(nn_err)?;
        let out = self.head.predict_one(&z).map_err(nn_err)?;
        Ok((z, out))
    }

    /// The deterministic action (the mode: `tanh(μ)`, gSDE `tanh(clip(μ))`) for one
    /// observation, in `[−1, 1]`.
    pub fn mode(&self, obs: &[f32]) -> Result<Vec<f32>> {
        let (_, out) = self.features(obs)?;
        let d = self.act_dim;
        let mut a = vec![0.0; d];
        if self.sde {
            SDE.mode(&out, &mut a).map_err(nn_err)?;
        } else {
            TanhGaussian::mode(&out[..d], &mut a).map_err(nn_err)?;
        }
        Ok(a)
    }

    /// A stochastic action for one observation: the squashed Gaussian with `noise` (`[d]`
    /// standard normals), or with gSDE the behaviour `tanh(clip(μ) + z W)` for the noise matrix
    /// `noise = W` (`[k, d]`).
    pub fn explore(
        &self,
        obs: &[f32],
        noise: &[f32],
        scratch: &mut SquashedSample,
    ) -> Result<Vec<f32>> {
        let (z, out) = self.features(obs)?;
        let d = self.act_dim;
        if self.sde {
            let mut a = vec![0.0; d];
            SDE.act(&z, &out, noise, d, &mut a).map_err(nn_err)?;
            Ok(a)
        } else {
            GAUSS
                .sample(&out[..d], &out[d..], noise, d, scratch)
                .map_err(nn_err)?;
            Ok(scratch.actions.clone())
        }
    }
}

fn resize(v: &mut Vec<f32>, n: usize) {
    v.clear();
    v.resize(n, 0.0);
}
