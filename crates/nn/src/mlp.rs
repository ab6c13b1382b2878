//! A dense multilayer perceptron, batched, with hand-derived first- and second-order
//! backpropagation. Each layer is `Linear → (LayerNorm) → activation`; the parameters of all
//! layers live in one flat vector ([`Mlp::params`]) so optimisers and target-network copies
//! work on a single slice.
//!
//! Passes (all on a [`Cache`] whose buffers are reused, so no allocation after the first call
//! of a given batch size):
//!
//! * [`Mlp::forward`]: `y = f(x)` for a `[batch, in]` batch;
//! * [`Mlp::backward`]: `∂L/∂θ` from `∂L/∂y` (reverse mode);
//! * [`Mlp::backward_input`] / [`Mlp::input_gradient`]: also / only `∂L/∂x` (e.g. `∂Q/∂a`
//!   for a critic that takes the action as input, with `∂L/∂y = 1`);
//! * [`Mlp::penalty_backward`]: the second-order pass. With `g = ∂(Σ c ⊙ f(x))/∂x` the input
//!   gradient for an output cotangent `c`, and `u` any fixed `[batch, in]` weight, it computes
//!   `∂⟨u, g⟩/∂θ`. For a penalty `P(g)` and `u = ∂P/∂g` this is `∂P/∂θ` (chain rule). It runs
//!   reverse-over-forward: `⟨u, g⟩ = ⟨c, J u⟩` is the forward-mode tangent of the network along
//!   `u` dotted with `c`, which is then differentiated in reverse mode through the pair
//!   (primal, tangent) of every layer, using the activations' second derivatives and
//!   LayerNorm's second-order terms ([`LayerNorm::dual_backward`]). Supported for every layer
//!   type of this crate (linear, LayerNorm, identity, ReLU, ELU, tanh).
//! * [`Mlp::gradient_penalty`]: forward, input gradient, a [`GradientPenalty`] and its
//!   parameter gradient in one call (WGAN-GP, Gulrajani et al. 2017; CSIL).

use crate::error::check_len;
use crate::float::mat;
use crate::{Activation, Float, GradientPenalty, Init, LayerNorm, Linear, NnError, Result};
use faer::Accum;
use rand::Rng;

/// One layer of an [`Mlp`]: `Linear(width) → optional LayerNorm → activation`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LayerSpec {
    /// Output width of the linear map.
    pub width: usize,
    /// Apply a [`LayerNorm`] (ε = 1e-5, γ = 1, β = 0 at init) after the linear map.
    pub layer_norm: bool,
    /// The activation after it.
    pub activation: Activation,
    /// How the linear map is initialised.
    pub init: Init,
}

impl LayerSpec {
    /// `Linear(width) → activation`, PyTorch-default initialisation, no LayerNorm.
    pub fn new(width: usize, activation: Activation) -> Self {
        Self {
            width,
            layer_norm: false,
            activation,
            init: Init::TorchDefault,
        }
    }
    /// With a LayerNorm between the linear map and the activation.
    pub fn with_layer_norm(mut self) -> Self {
        self.layer_norm = true;
        self
    }
    /// With another initialisation.
    pub fn with_init(mut self, init: Init) -> Self {
        self.init = init;
        self
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
struct Block {
    lin: Linear,
    /// Offset of `W` (`[fan_in, fan_out]`).
    w: usize,
    /// Offset of `b`.
    b: usize,
    /// LayerNorm and the offset of its gain (its bias follows the gain).
    norm: Option<(LayerNorm, usize)>,
    act: Activation,
}

impl Block {
    fn fo(&self) -> usize {
        self.lin.fan_out
    }
    fn end(&self) -> usize {
        let e = (self.w + self.lin.fan_in * self.lin.fan_out).max(self.b + self.fo());
        match self.norm {
            Some((_, g)) => e.max(g + 2 * self.fo()),
            None => e,
        }
    }
}

/// A multilayer perceptron over `f32` (default) or `f64`.
///
/// Serialised as `{"layers": [{"fan_in", "fan_out", "w", "b"}, ...], "params": [...]}`, the
/// format of the earlier `gprl_rl::nn::Mlp`: a layer's `activation` is written only when it is
/// not ReLU (hidden layers) / identity (last layer), its `layer_norm` only when present.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(
    try_from = "wire::MlpWire<T>",
    into = "wire::MlpWire<T>",
    bound = "T: Float"
)]
pub struct Mlp<T: Float = f32> {
    blocks: Vec<Block>,
    /// All parameters, flat: per layer `W` (`[fan_in, fan_out]` row-major, PyTorch's weight
    /// transposed), `b`, then LayerNorm's `γ` and `β` when present.
    pub params: Vec<T>,
}

/// Buffers of one forward pass, kept for the backward passes and reused between calls.
#[derive(Clone, Debug, Default)]
pub struct Cache<T: Float = f32> {
    batch: usize,
    /// `acts[0]` = input, `acts[l + 1]` = output of layer `l` (post-activation).
    acts: Vec<Vec<T>>,
    xhat: Vec<Vec<T>>,
    rstd: Vec<Vec<T>>,
    grad_a: Vec<T>,
    grad_b: Vec<T>,
    ln_scratch: Vec<T>,
    // second-order pass
    tacts: Vec<Vec<T>>,
    tlin: Vec<Vec<T>>,
    tpre: Vec<Vec<T>>,
    txhat: Vec<Vec<T>>,
    adj_p: Vec<T>,
    adj_t: Vec<T>,
    tmp_p: Vec<T>,
    tmp_t: Vec<T>,
    gin: Vec<T>,
    u: Vec<T>,
}

impl<T: Float> Cache<T> {
    /// Rows of the last forward pass.
    pub fn batch(&self) -> usize {
        self.batch
    }
    /// Output of the last forward pass (`[batch, out]`; empty before any).
    pub fn output(&self) -> &[T] {
        self.acts.last().map(|v| v.as_slice()).unwrap_or(&[])
    }
    /// Input gradient computed by the last [`Mlp::gradient_penalty`] (`[batch, in]`).
    pub fn penalty_input_gradient(&self) -> &[T] {
        &self.gin
    }

    /// The forward pass of the rows `rows` (indices into the last batch, in that order) into
    /// `out`, as if the network had been run on those rows alone: a backward pass on `out`
    /// then costs only their share (SAC's actor loss sends each row through one critic only).
    pub fn select_rows(&self, rows: &[usize], out: &mut Cache<T>) -> Result<()> {
        let b = self.batch;
        if let Some(&r) = rows.iter().find(|&&r| r >= b) {
            return Err(NnError::ShapeMismatch {
                what: "selected row",
                expected: b,
                got: r,
            });
        }
        let pick = |src: &[T], dst: &mut Vec<T>| {
            dst.clear();
            if b == 0 || src.is_empty() {
                return;
            }
            let w = src.len() / b;
            for &r in rows {
                dst.extend_from_slice(&src[r * w..(r + 1) * w]);
            }
        };
        out.batch = rows.len();
        out.acts.resize_with(self.acts.len(), Vec::new);
        out.xhat.resize_with(self.xhat.len(), Vec::new);
        out.rstd.resize_with(self.rstd.len(), Vec::new);
        for (s, d) in self.acts.iter().zip(out.acts.iter_mut()) {
            pick(s, d);
        }
        for (s, d) in self.xhat.iter().zip(out.xhat.iter_mut()) {
            pick(s, d);
        }
        for (s, d) in self.rstd.iter().zip(out.rstd.iter_mut()) {
            pick(s, d);
        }
        Ok(())
    }
}

fn resize<T: Float>(v: &mut Vec<T>, n: usize) {
    v.clear();
    v.resize(n, T::ZERO);
}

impl<T: Float> Mlp<T> {
    /// `in → hidden… (ReLU) → out (identity)` with PyTorch-default initialisation (the DQN
    /// Q-network of SB3); `hidden = []` is a linear model. `Err` on a zero width.
    pub fn new<R: Rng + ?Sized>(
        input: usize,
        hidden: &[usize],
        output: usize,
        rng: &mut R,
    ) -> Result<Self> {
        let mut specs: Vec<LayerSpec> = hidden
            .iter()
            .map(|&h| LayerSpec::new(h, Activation::Relu))
            .collect();
        specs.push(LayerSpec::new(output, Activation::Identity));
        Self::from_specs(input, &specs, rng)
    }

    /// A network from per-layer specifications (drawn in order, weight before bias).
    pub fn from_specs<R: Rng + ?Sized>(
        input: usize,
        layers: &[LayerSpec],
        rng: &mut R,
    ) -> Result<Self> {
        if layers.is_empty() {
            return Err(NnError::Invalid {
                what: "layers",
                why: "a network needs at least one layer".into(),
            });
        }
        let mut blocks = Vec::with_capacity(layers.len());
        let mut params = Vec::new();
        let mut fi = input;
        for spec in layers {
            spec.activation.validate()?;
            let fo = spec.width;
            let w = params.len();
            let b = w + fi * fo;
            params.resize(b + fo, T::ZERO);
            let (wp, bp) = params[w..].split_at_mut(fi * fo);
            spec.init.fill(fi, fo, wp, bp, rng)?;
            let norm = if spec.layer_norm {
                let g = params.len();
                params.resize(g + fo, T::ONE);
                params.resize(g + 2 * fo, T::ZERO);
                Some((
                    LayerNorm {
                        dim: fo,
                        eps: crate::LAYER_NORM_EPS,
                    },
                    g,
                ))
            } else {
                None
            };
            blocks.push(Block {
                lin: Linear {
                    fan_in: fi,
                    fan_out: fo,
                },
                w,
                b,
                norm,
                act: spec.activation,
            });
            fi = fo;
        }
        Ok(Self { blocks, params })
    }

    /// The same network in another float type (values rounded by `as`).
    pub fn cast<U: Float>(&self) -> Mlp<U> {
        Mlp {
            blocks: self.blocks.clone(),
            params: self
                .params
                .iter()
                .map(|v| U::from_f64(v.to_f64()))
                .collect(),
        }
    }

    /// Number of inputs.
    pub fn input_dim(&self) -> usize {
        self.blocks[0].lin.fan_in
    }
    /// Number of outputs.
    pub fn output_dim(&self) -> usize {
        self.blocks[self.blocks.len() - 1].lin.fan_out
    }
    /// Number of parameters.
    pub fn num_params(&self) -> usize {
        self.params.len()
    }
    /// Number of layers (linear maps).
    pub fn num_layers(&self) -> usize {
        self.blocks.len()
    }
    /// Layer `l`: its linear shape, LayerNorm (if any) and activation.
    pub fn layer(&self, l: usize) -> Option<(Linear, Option<LayerNorm>, Activation)> {
        self.blocks
            .get(l)
            .map(|b| (b.lin, b.norm.map(|(n, _)| n), b.act))
    }
    /// Ranges of layer `l`'s weight and bias in [`params`](Self::params).
    pub fn layer_ranges(
        &self,
        l: usize,
    ) -> Option<(std::ops::Range<usize>, std::ops::Range<usize>)> {
        self.blocks.get(l).map(|b| {
            (
                b.w..b.w + b.lin.fan_in * b.lin.fan_out,
                b.b..b.b + b.lin.fan_out,
            )
        })
    }

    fn expected_params(&self) -> usize {
        self.blocks.iter().map(Block::end).max().unwrap_or(0)
    }

    fn check_params(&self) -> Result<()> {
        check_len("mlp params", self.expected_params(), self.params.len())
    }

    /// Batch size of a forward pass of *this* network held by `cache`.
    fn check_cache(&self, cache: &Cache<T>) -> Result<usize> {
        self.check_params()?;
        let nl = self.blocks.len();
        let batch = cache.batch;
        if cache.acts.len() != nl + 1
            || cache.acts[0].len() != batch * self.input_dim()
            || self.blocks.iter().enumerate().any(|(l, b)| {
                cache.acts[l + 1].len() != batch * b.fo()
                    || (b.norm.is_some()
                        && (cache.xhat[l].len() != batch * b.fo() || cache.rstd[l].len() != batch))
            })
        {
            return Err(NnError::NoForward);
        }
        Ok(batch)
    }

    /// Forward a batch `x` (`[batch, in]` row-major); returns the output (`[batch, out]`),
    /// which stays in `cache` for the backward passes.
    pub fn forward<'c>(&self, x: &[T], batch: usize, cache: &'c mut Cache<T>) -> Result<&'c [T]> {
        self.check_params()?;
        check_len("forward input", batch * self.input_dim(), x.len())?;
        let nl = self.blocks.len();
        cache.batch = batch;
        cache.acts.resize_with(nl + 1, Vec::new);
        cache.xhat.resize_with(nl, Vec::new);
        cache.rstd.resize_with(nl, Vec::new);
        cache.acts[0].clear();
        cache.acts[0].extend_from_slice(x);
        let p = &self.params;
        for (l, blk) in self.blocks.iter().enumerate() {
            let (fi, fo) = (blk.lin.fan_in, blk.fo());
            let (prev, rest) = cache.acts.split_at_mut(l + 1);
            let out = &mut rest[0];
            blk.lin.forward(
                &p[blk.w..blk.w + fi * fo],
                &p[blk.b..blk.b + fo],
                &prev[l],
                out,
            );
            if let Some((ln, g)) = blk.norm {
                resize(&mut cache.xhat[l], batch * fo);
                resize(&mut cache.rstd[l], batch);
                ln.forward(
                    &p[g..g + fo],
                    &p[g + fo..g + 2 * fo],
                    out,
                    &mut cache.xhat[l],
                    &mut cache.rstd[l],
                );
            }
            blk.act.apply(out);
        }
        Ok(&cache.acts[nl])
    }

    /// Backward from `grad_out` (`[batch, out]`, `∂L/∂y`) through the cached forward; writes
    /// `∂L/∂θ` into `grad` (overwritten, same layout as [`params`](Self::params)).
    pub fn backward(&self, cache: &mut Cache<T>, grad_out: &[T], grad: &mut [T]) -> Result<()> {
        self.backward_impl(cache, grad_out, Some(grad), None)
    }

    /// As [`backward`](Self::backward), and also writes `∂L/∂x` into `grad_input`
    /// (`[batch, in]`).
    pub fn backward_input(
        &self,
        cache: &mut Cache<T>,
        grad_out: &[T],
        grad: &mut [T],
        grad_input: &mut [T],
    ) -> Result<()> {
        self.backward_impl(cache, grad_out, Some(grad), Some(grad_input))
    }

    /// Only the input gradient `∂(Σ grad_out ⊙ y)/∂x` (`[batch, in]`), without the parameter
    /// gradients' matmuls; e.g. `∂Q/∂a` with `grad_out = 1`.
    pub fn input_gradient(
        &self,
        cache: &mut Cache<T>,
        grad_out: &[T],
        grad_input: &mut [T],
    ) -> Result<()> {
        self.backward_impl(cache, grad_out, None, Some(grad_input))
    }

    fn backward_impl(
        &self,
        cache: &mut Cache<T>,
        grad_out: &[T],
        mut grad: Option<&mut [T]>,
        grad_input: Option<&mut [T]>,
    ) -> Result<()> {
        let batch = self.check_cache(cache)?;
        check_len("grad_out", batch * self.output_dim(), grad_out.len())?;
        if let Some(g) = &grad {
            check_len("param grad", self.num_params(), g.len())?;
        }
        if let Some(g) = &grad_input {
            check_len("input grad", batch * self.input_dim(), g.len())?;
        }
        let p = &self.params;
        cache.grad_a.clear();
        cache.grad_a.extend_from_slice(grad_out);
        for l in (0..self.blocks.len()).rev() {
            let blk = &self.blocks[l];
            let (fi, fo) = (blk.lin.fan_in, blk.fo());
            let wts = &p[blk.w..blk.w + fi * fo];
            blk.act.backward(&cache.acts[l + 1], &mut cache.grad_a);
            if let Some((ln, g)) = blk.norm {
                resize(&mut cache.grad_b, batch * fo);
                let (dg, db) = match grad.as_deref_mut() {
                    Some(gr) => gr[g..g + 2 * fo].split_at_mut(fo),
                    None => {
                        resize(&mut cache.ln_scratch, 2 * fo);
                        cache.ln_scratch.split_at_mut(fo)
                    }
                };
                dg.iter_mut().for_each(|v| *v = T::ZERO);
                db.iter_mut().for_each(|v| *v = T::ZERO);
                ln.backward(
                    &p[g..g + fo],
                    &cache.xhat[l],
                    &cache.rstd[l],
                    &cache.grad_a,
                    &mut cache.grad_b,
                    dg,
                    db,
                );
                std::mem::swap(&mut cache.grad_a, &mut cache.grad_b);
            }
            if let Some(gr) = grad.as_deref_mut() {
                blk.lin.grad_weight(
                    &cache.acts[l],
                    &cache.grad_a,
                    &mut gr[blk.w..blk.w + fi * fo],
                    Accum::Replace,
                );
                blk.lin.grad_bias(&cache.grad_a, &mut gr[blk.b..blk.b + fo]);
            }
            if l > 0 {
                blk.lin.grad_input(wts, &cache.grad_a, &mut cache.grad_b);
                std::mem::swap(&mut cache.grad_a, &mut cache.grad_b);
            } else if let Some(gi) = grad_input {
                T::gemm(
                    gi,
                    mat(&cache.grad_a, batch, fo),
                    mat(wts, fi, fo).transpose(),
                    Accum::Replace,
                );
                return Ok(());
            }
        }
        Ok(())
    }

    /// Second-order pass: with `g = ∂(Σ grad_out ⊙ f(x))/∂x` the input gradient of the cached
    /// forward pass (what [`input_gradient`](Self::input_gradient) returns for this
    /// `grad_out`), write `∂⟨u, g⟩/∂θ` into `grad` (overwritten). With `u = ∂P/∂g` this is the
    /// parameter gradient of a penalty `P(g)` (see the module docs). `u` is `[batch, in]`.
    /// The cache's forward pass is left intact.
    pub fn penalty_backward(
        &self,
        cache: &mut Cache<T>,
        grad_out: &[T],
        u: &[T],
        grad: &mut [T],
    ) -> Result<()> {
        let batch = self.check_cache(cache)?;
        check_len("grad_out", batch * self.output_dim(), grad_out.len())?;
        check_len("penalty u", batch * self.input_dim(), u.len())?;
        check_len("param grad", self.num_params(), grad.len())?;
        let p = &self.params;
        let nl = self.blocks.len();
        let c = cache;
        c.tacts.resize_with(nl + 1, Vec::new);
        c.tlin.resize_with(nl, Vec::new);
        c.tpre.resize_with(nl, Vec::new);
        c.txhat.resize_with(nl, Vec::new);
        c.tacts[0].clear();
        c.tacts[0].extend_from_slice(u);
        // Tangent forward along u.
        for (l, blk) in self.blocks.iter().enumerate() {
            let (fi, fo) = (blk.lin.fan_in, blk.fo());
            let (tprev, trest) = c.tacts.split_at_mut(l + 1);
            blk.lin
                .tangent(&p[blk.w..blk.w + fi * fo], &tprev[l], &mut c.tlin[l]);
            let pre: &[T] = if let Some((ln, g)) = blk.norm {
                resize(&mut c.txhat[l], batch * fo);
                resize(&mut c.tpre[l], batch * fo);
                ln.jvp(
                    &p[g..g + fo],
                    &c.xhat[l],
                    &c.rstd[l],
                    &c.tlin[l],
                    &mut c.txhat[l],
                    &mut c.tpre[l],
                );
                &c.tpre[l]
            } else {
                &c.tlin[l]
            };
            let out = &mut trest[0];
            out.clear();
            out.extend_from_slice(pre);
            blk.act.backward(&c.acts[l + 1], out);
        }
        // Reverse through (primal, tangent): adjoints adj_p (primal) and adj_t (tangent).
        resize(&mut c.adj_p, batch * self.output_dim());
        c.adj_t.clear();
        c.adj_t.extend_from_slice(grad_out);
        for l in (0..nl).rev() {
            let blk = &self.blocks[l];
            let (fi, fo) = (blk.lin.fan_in, blk.fo());
            let wts = &p[blk.w..blk.w + fi * fo];
            let s: &[T] = if blk.norm.is_some() {
                &c.tpre[l]
            } else {
                &c.tlin[l]
            };
            let act = blk.act;
            if act != Activation::Identity {
                for (((ap, at), a), s) in c
                    .adj_p
                    .iter_mut()
                    .zip(c.adj_t.iter_mut())
                    .zip(&c.acts[l + 1])
                    .zip(s)
                {
                    let d1 = act.d1(*a);
                    let d2 = act.d2(*a);
                    *ap = d1 * *ap + d2 * *s * *at;
                    *at *= d1;
                }
            }
            if let Some((ln, g)) = blk.norm {
                resize(&mut c.tmp_p, batch * fo);
                resize(&mut c.tmp_t, batch * fo);
                let (dg, db) = grad[g..g + 2 * fo].split_at_mut(fo);
                dg.iter_mut().for_each(|v| *v = T::ZERO);
                db.iter_mut().for_each(|v| *v = T::ZERO);
                ln.dual_backward(
                    &p[g..g + fo],
                    &c.xhat[l],
                    &c.rstd[l],
                    &c.tlin[l],
                    &c.txhat[l],
                    &c.adj_p,
                    &c.adj_t,
                    &mut c.tmp_p,
                    &mut c.tmp_t,
                    dg,
                    db,
                );
                std::mem::swap(&mut c.adj_p, &mut c.tmp_p);
                std::mem::swap(&mut c.adj_t, &mut c.tmp_t);
            }
            let gw = &mut grad[blk.w..blk.w + fi * fo];
            blk.lin
                .grad_weight(&c.acts[l], &c.adj_p, gw, Accum::Replace);
            blk.lin.grad_weight(&c.tacts[l], &c.adj_t, gw, Accum::Add);
            blk.lin.grad_bias(&c.adj_p, &mut grad[blk.b..blk.b + fo]);
            if l > 0 {
                blk.lin.grad_input(wts, &c.adj_p, &mut c.tmp_p);
                blk.lin.grad_input(wts, &c.adj_t, &mut c.tmp_t);
                std::mem::swap(&mut c.adj_p, &mut c.tmp_p);
                std::mem::swap(&mut c.adj_t, &mut c.tmp_t);
            }
        }
        Ok(())
    }

    /// Forward `x`, take the input gradient `g = ∂(Σ grad_out ⊙ f(x))/∂x`, evaluate `P =
    /// penalty(g)` and write `∂P/∂θ` into `grad`; returns `P`. `g` is then available from
    /// [`Cache::penalty_input_gradient`]. For a scalar critic pass `grad_out = 1` (`[batch]`).
    pub fn gradient_penalty(
        &self,
        x: &[T],
        batch: usize,
        grad_out: &[T],
        penalty: GradientPenalty,
        cache: &mut Cache<T>,
        grad: &mut [T],
    ) -> Result<T> {
        self.forward(x, batch, cache)?;
        let mut gin = std::mem::take(&mut cache.gin);
        let mut u = std::mem::take(&mut cache.u);
        resize(&mut gin, batch * self.input_dim());
        resize(&mut u, batch * self.input_dim());
        let r = self
            .input_gradient(cache, grad_out, &mut gin)
            .and_then(|_| penalty.value_and_grad(&gin, self.input_dim(), &mut u))
            .and_then(|pv| self.penalty_backward(cache, grad_out, &u, grad).map(|_| pv));
        cache.gin = gin;
        cache.u = u;
        r
    }

    /// Forward a single input (allocates the output; for acting).
    pub fn predict_one(&self, x: &[T]) -> Result<Vec<T>> {
        self.check_params()?;
        check_len("predict_one input", self.input_dim(), x.len())?;
        let p = &self.params;
        let mut cur = x.to_vec();
        for blk in &self.blocks {
            let (fi, fo) = (blk.lin.fan_in, blk.fo());
            let mut out = p[blk.b..blk.b + fo].to_vec();
            for (i, xi) in cur.iter().enumerate().take(fi) {
                if *xi == T::ZERO {
                    continue;
                }
                let row = &p[blk.w + i * fo..blk.w + (i + 1) * fo];
                for (o, w) in out.iter_mut().zip(row) {
                    *o += *xi * *w;
                }
            }
            if let Some((ln, g)) = blk.norm {
                let mut xh = vec![T::ZERO; fo];
                let mut r = [T::ZERO];
                ln.forward(
                    &p[g..g + fo],
                    &p[g + fo..g + 2 * fo],
                    &mut out,
                    &mut xh,
                    &mut r,
                );
            }
            blk.act.apply(&mut out);
            cur = out;
        }
        Ok(cur)
    }
}

mod wire {
    use super::{Block, Mlp};
    use crate::{Activation, Float, LayerNorm, Linear, NnError};

    #[derive(serde::Serialize, serde::Deserialize)]
    pub struct WireNorm {
        gain: usize,
        eps: f64,
    }

    #[derive(serde::Serialize, serde::Deserialize)]
    pub struct WireLayer {
        fan_in: usize,
        fan_out: usize,
        w: usize,
        b: usize,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        layer_norm: Option<WireNorm>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        activation: Option<Activation>,
    }

    #[derive(serde::Serialize, serde::Deserialize)]
    #[serde(bound = "T: Float")]
    pub struct MlpWire<T: Float> {
        layers: Vec<WireLayer>,
        params: Vec<T>,
    }

    fn default_act(l: usize, n: usize) -> Activation {
        if l + 1 == n {
            Activation::Identity
        } else {
            Activation::Relu
        }
    }

    impl<T: Float> From<Mlp<T>> for MlpWire<T> {
        fn from(m: Mlp<T>) -> Self {
            let n = m.blocks.len();
            let layers = m
                .blocks
                .iter()
                .enumerate()
                .map(|(l, b)| WireLayer {
                    fan_in: b.lin.fan_in,
                    fan_out: b.lin.fan_out,
                    w: b.w,
                    b: b.b,
                    layer_norm: b.norm.map(|(ln, g)| WireNorm {
                        gain: g,
                        eps: ln.eps,
                    }),
                    activation: (b.act != default_act(l, n)).then_some(b.act),
                })
                .collect();
            MlpWire {
                layers,
                params: m.params,
            }
        }
    }

    impl<T: Float> TryFrom<MlpWire<T>> for Mlp<T> {
        type Error = NnError;
        fn try_from(w: MlpWire<T>) -> Result<Self, NnError> {
            let n = w.layers.len();
            let bad = |why: String| NnError::Invalid {
                what: "serialised mlp",
                why,
            };
            if n == 0 {
                return Err(bad("no layers".into()));
            }
            let mut blocks = Vec::with_capacity(n);
            for (l, wl) in w.layers.into_iter().enumerate() {
                if wl.fan_in == 0 || wl.fan_out == 0 {
                    return Err(bad(format!("layer {l} has a zero width")));
                }
                if let Some(prev) = blocks.last().map(|b: &Block| b.lin.fan_out) {
                    if prev != wl.fan_in {
                        return Err(bad(format!("layer {l} fan_in {} != {prev}", wl.fan_in)));
                    }
                }
                if let Some(nm) = &wl.layer_norm {
                    if !(nm.eps.is_finite() && nm.eps >= 0.0) {
                        return Err(bad(format!("layer {l} LayerNorm eps {}", nm.eps)));
                    }
                }
                let act = wl.activation.unwrap_or(default_act(l, n));
                act.validate()?;
                let blk = Block {
                    lin: Linear {
                        fan_in: wl.fan_in,
                        fan_out: wl.fan_out,
                    },
                    w: wl.w,
                    b: wl.b,
                    norm: wl.layer_norm.map(|nm| {
                        (
                            LayerNorm {
                                dim: wl.fan_out,
                                eps: nm.eps,
                            },
                            nm.gain,
                        )
                    }),
                    act,
                };
                if blk.end() > w.params.len() {
                    return Err(bad(format!(
                        "layer {l} needs {} parameters, {} given",
                        blk.end(),
                        w.params.len()
                    )));
                }
                blocks.push(blk);
            }
            Ok(Mlp {
                blocks,
                params: w.params,
            })
        }
    }
}
