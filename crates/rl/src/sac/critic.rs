//! SAC's critics (SB3 `ContinuousCritic` with `n_critics` Q-networks, each `create_mlp(obs_dim +
//! act_dim, 1, net_arch, ReLU)` over `[obs | action]`) and their target copies, updated by Polyak
//! averaging (SB3 `polyak_update`).

use super::nn_err;
use crate::error::Result;
use gprl_nn::{polyak_update, Cache, Mlp};
use rand::Rng;

/// The Q-networks and their targets.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Critics {
    /// The online Q-networks.
    pub nets: Vec<Mlp>,
    /// Their targets (copies at construction, then Polyak averages).
    pub targets: Vec<Mlp>,
}

impl Critics {
    /// `n` fresh Q-networks on `obs_dim + act_dim` inputs (PyTorch default init), targets equal.
    pub fn new<R: Rng + ?Sized>(
        obs_dim: usize,
        act_dim: usize,
        net_arch: &[usize],
        n: usize,
        rng: &mut R,
    ) -> Result<Self> {
        let nets = (0..n)
            .map(|_| Mlp::new(obs_dim + act_dim, net_arch, 1, rng).map_err(nn_err))
            .collect::<Result<Vec<_>>>()?;
        Ok(Self {
            targets: nets.clone(),
            nets,
        })
    }

    /// Number of Q-networks.
    pub fn len(&self) -> usize {
        self.nets.len()
    }

    /// Whether there are none (never, for a validated config).
    pub fn is_empty(&self) -> bool {
        self.nets.is_empty()
    }

    /// Whether another set has the same shapes (for checkpoints).
    pub fn same_shape(&self, o: &Critics) -> bool {
        self.nets.len() == o.nets.len()
            && self.targets.len() == o.targets.len()
            && self
                .nets
                .iter()
                .chain(&self.targets)
                .zip(o.nets.iter().chain(&o.targets))
                .all(|(a, b)| a.num_params() == b.num_params() && a.input_dim() == b.input_dim())
    }

    /// `target ← (1 − τ) target + τ online` for every parameter (SB3: `mul_(1 − τ)` then
    /// `add(·, alpha=τ)`).
    pub fn polyak(&mut self, tau: f32) -> Result<()> {
        for (t, n) in self.targets.iter_mut().zip(&self.nets) {
            polyak_update(&mut t.params, &n.params, tau).map_err(nn_err)?;
        }
        Ok(())
    }
}

/// `[obs | action]` rows (`[batch, obs_dim + act_dim]`) into `out`.
pub fn critic_input(
    obs: &[f32],
    actions: &[f32],
    obs_dim: usize,
    act_dim: usize,
    out: &mut Vec<f32>,
) {
    out.clear();
    for (o, a) in obs.chunks_exact(obs_dim).zip(actions.chunks_exact(act_dim)) {
        out.extend_from_slice(o);
        out.extend_from_slice(a);
    }
}

/// Forward every network of `nets` on `x` (`[batch, in]`); returns each one's Q column in
/// `q[i]` and keeps its pass in `caches[i]`.
pub fn forward_all(
    nets: &[Mlp],
    x: &[f32],
    batch: usize,
    caches: &mut [Cache],
    q: &mut [Vec<f32>],
) -> Result<()> {
    for ((net, cache), qi) in nets.iter().zip(caches.iter_mut()).zip(q.iter_mut()) {
        let out = net.forward(x, batch, cache).map_err(nn_err)?;
        qi.clear();
        qi.extend_from_slice(out);
    }
    Ok(())
}

/// Row-wise minimum over the networks' Q columns, and which network attains it (the first of
/// equals, as `torch.min(dim=1)`).
pub fn min_q(q: &[Vec<f32>], min: &mut Vec<f32>, arg: &mut Vec<usize>) {
    min.clear();
    arg.clear();
    let n = q.first().map_or(0, Vec::len);
    for b in 0..n {
        let (mut best, mut who) = (q[0][b], 0);
        for (i, qi) in q.iter().enumerate().skip(1) {
            if qi[b] < best {
                best = qi[b];
                who = i;
            }
        }
        min.push(best);
        arg.push(who);
    }
}
