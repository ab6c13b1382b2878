#![allow(dead_code, missing_docs)]
//! VERBATIM copy of the former `gprl_rl::nn` (crates/rl/src/nn.rs, before the move to gprl-nn),
//! kept only as the reference of the bit-identity test. Original docs follow.
//!
//! A small dense multilayer perceptron with hand-derived backpropagation, batched, in **f32**
//! (PyTorch's default dtype, which the Stable-Baselines3 DQN of the thesis used; f32 halves the
//! cost of the 256x256 matmuls that dominate DQN training). Matmuls go through faer's gemm
//! (`Par::Seq`); the gradients are checked against finite differences in the tests.
//!
//! Initialisation is PyTorch's `nn.Linear` default: kaiming-uniform with a = √5 for the weights
//! and U(-1/√fan_in, 1/√fan_in) for the biases, both of which reduce to U(-1/√fan_in, 1/√fan_in).

use faer::linalg::matmul::matmul;
use faer::{Accum, MatMut, MatRef, Par};
use rand::Rng;

/// Layer shapes and where its parameters live in the flat parameter vector.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
struct Layer {
    fan_in: usize,
    fan_out: usize,
    /// Offset of `W` (`[fan_in, fan_out]` row-major, i.e. PyTorch's weight transposed).
    w: usize,
    /// Offset of `b` (`[fan_out]`).
    b: usize,
}

/// MLP `in -> hidden... (ReLU) -> out (identity)`; `hidden = []` is a linear model.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Mlp {
    layers: Vec<Layer>,
    /// All parameters, flat.
    pub params: Vec<f32>,
}

/// Activations kept by [`Mlp::forward`] for [`Mlp::backward`].
#[derive(Clone, Debug, Default)]
pub struct Cache {
    batch: usize,
    /// `acts[0]` = input, `acts[l+1]` = output of layer l (post-ReLU for hidden layers).
    acts: Vec<Vec<f32>>,
    grad_a: Vec<f32>,
    grad_b: Vec<f32>,
}

fn mm(
    dst: &mut [f32],
    a: MatRef<'_, f32>,
    b: MatRef<'_, f32>,
    rows: usize,
    cols: usize,
    accum: Accum,
) {
    let d = MatMut::from_row_major_slice_mut(dst, rows, cols);
    matmul(d, accum, a, b, 1.0f32, Par::Seq);
}

impl Mlp {
    /// New network with PyTorch-default initialisation.
    pub fn new<R: Rng>(input: usize, hidden: &[usize], output: usize, rng: &mut R) -> Self {
        let mut sizes = vec![input];
        sizes.extend_from_slice(hidden);
        sizes.push(output);
        let mut layers = Vec::new();
        let mut params = Vec::new();
        for win in sizes.windows(2) {
            let (fi, fo) = (win[0], win[1]);
            let bound = 1.0 / (fi as f32).sqrt();
            let w = params.len();
            // PyTorch draws weight[out, in] row-major; we store the transpose [in, out].
            let mut wt = vec![0.0f32; fi * fo];
            for o in 0..fo {
                for i in 0..fi {
                    wt[i * fo + o] = rng.random_range(-bound..bound);
                }
            }
            params.extend_from_slice(&wt);
            let b = params.len();
            for _ in 0..fo {
                params.push(rng.random_range(-bound..bound));
            }
            layers.push(Layer {
                fan_in: fi,
                fan_out: fo,
                w,
                b,
            });
        }
        Self { layers, params }
    }

    /// Number of inputs.
    pub fn input_dim(&self) -> usize {
        self.layers[0].fan_in
    }
    /// Number of outputs.
    pub fn output_dim(&self) -> usize {
        self.layers[self.layers.len() - 1].fan_out
    }
    /// Number of parameters.
    pub fn num_params(&self) -> usize {
        self.params.len()
    }

    /// Forward a batch `x` (`[batch, in]` row-major); the output is `cache`'s last activation
    /// (`[batch, out]`), returned as a slice.
    pub fn forward<'c>(&self, x: &[f32], batch: usize, cache: &'c mut Cache) -> &'c [f32] {
        let nl = self.layers.len();
        cache.batch = batch;
        cache.acts.resize_with(nl + 1, Vec::new);
        cache.acts[0].clear();
        cache.acts[0].extend_from_slice(x);
        for (l, layer) in self.layers.iter().enumerate() {
            let (fi, fo) = (layer.fan_in, layer.fan_out);
            let (prev, rest) = cache.acts.split_at_mut(l + 1);
            let input = &prev[l];
            let out = &mut rest[0];
            out.clear();
            // init with bias, then accumulate x W
            let bias = &self.params[layer.b..layer.b + fo];
            for _ in 0..batch {
                out.extend_from_slice(bias);
            }
            let a = MatRef::from_row_major_slice(input.as_slice(), batch, fi);
            let w = MatRef::from_row_major_slice(&self.params[layer.w..layer.w + fi * fo], fi, fo);
            mm(out, a, w, batch, fo, Accum::Add);
            if l + 1 < nl {
                for v in out.iter_mut() {
                    *v = v.max(0.0);
                }
            }
        }
        &cache.acts[nl]
    }

    /// Backward from `grad_out` (`[batch, out]`, dLoss/dOutput) through the cached forward;
    /// writes dLoss/dParams into `grad` (overwritten, same layout as `params`).
    pub fn backward(&self, cache: &mut Cache, grad_out: &[f32], grad: &mut [f32]) {
        let batch = cache.batch;
        let nl = self.layers.len();
        cache.grad_a.clear();
        cache.grad_a.extend_from_slice(grad_out);
        for l in (0..nl).rev() {
            let layer = &self.layers[l];
            let (fi, fo) = (layer.fan_in, layer.fan_out);
            let input = &cache.acts[l];
            // dW = X^T dY  ([fi, fo])
            {
                let xt = MatRef::from_row_major_slice(input.as_slice(), batch, fi).transpose();
                let dy = MatRef::from_row_major_slice(cache.grad_a.as_slice(), batch, fo);
                mm(
                    &mut grad[layer.w..layer.w + fi * fo],
                    xt,
                    dy,
                    fi,
                    fo,
                    Accum::Replace,
                );
            }
            // db = sum_rows dY
            {
                let db = &mut grad[layer.b..layer.b + fo];
                db.iter_mut().for_each(|v| *v = 0.0);
                for r in 0..batch {
                    for (d, g) in db.iter_mut().zip(&cache.grad_a[r * fo..(r + 1) * fo]) {
                        *d += *g;
                    }
                }
            }
            if l > 0 {
                // dX = dY W^T, then through the ReLU of the previous layer (input > 0)
                cache.grad_b.clear();
                cache.grad_b.resize(batch * fi, 0.0);
                let dy = MatRef::from_row_major_slice(cache.grad_a.as_slice(), batch, fo);
                let wt =
                    MatRef::from_row_major_slice(&self.params[layer.w..layer.w + fi * fo], fi, fo)
                        .transpose();
                mm(&mut cache.grad_b, dy, wt, batch, fi, Accum::Replace);
                for (g, a) in cache.grad_b.iter_mut().zip(input.iter()) {
                    if *a <= 0.0 {
                        *g = 0.0;
                    }
                }
                std::mem::swap(&mut cache.grad_a, &mut cache.grad_b);
            }
        }
    }

    /// Forward a single input (allocation-light, for acting).
    pub fn predict_one(&self, x: &[f32]) -> Vec<f32> {
        let mut cur = x.to_vec();
        let nl = self.layers.len();
        for (l, layer) in self.layers.iter().enumerate() {
            let (fi, fo) = (layer.fan_in, layer.fan_out);
            let mut out = self.params[layer.b..layer.b + fo].to_vec();
            for (i, xi) in cur.iter().enumerate().take(fi) {
                if *xi == 0.0 {
                    continue;
                }
                let row = &self.params[layer.w + i * fo..layer.w + (i + 1) * fo];
                for (o, w) in out.iter_mut().zip(row) {
                    *o += xi * w;
                }
            }
            if l + 1 < nl {
                out.iter_mut().for_each(|v| *v = v.max(0.0));
            }
            cur = out;
        }
        cur
    }
}

/// Adam as `torch.optim.Adam` (β = (0.9, 0.999), eps = 1e-8, no weight decay).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Adam {
    /// Step size.
    pub lr: f32,
    /// β1.
    pub beta1: f32,
    /// β2.
    pub beta2: f32,
    /// ε.
    pub eps: f32,
    t: u64,
    m: Vec<f32>,
    v: Vec<f32>,
}

impl Adam {
    /// Fresh state for `n` parameters.
    pub fn new(n: usize, lr: f32) -> Self {
        Self {
            lr,
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
            t: 0,
            m: vec![0.0; n],
            v: vec![0.0; n],
        }
    }
    /// One step (PyTorch's formulation: `p -= lr/bc1 * m / (sqrt(v)/sqrt(bc2) + eps)`).
    pub fn step(&mut self, params: &mut [f32], grad: &[f32]) {
        self.t += 1;
        let bc1 = 1.0 - self.beta1.powi(self.t as i32);
        let bc2 = 1.0 - self.beta2.powi(self.t as i32);
        let step = self.lr / bc1;
        let bc2s = bc2.sqrt();
        let (b1, b2, eps) = (self.beta1, self.beta2, self.eps);
        for (((p, g), m), v) in params
            .iter_mut()
            .zip(grad)
            .zip(self.m.iter_mut())
            .zip(self.v.iter_mut())
        {
            // Flush to zero below 1e-30: moments of parameters with zero gradient (dead ReLU
            // units) otherwise decay into f32 subnormals, which made this loop ~50x slower.
            let mm = b1 * *m + (1.0 - b1) * g;
            let vv = b2 * *v + (1.0 - b2) * g * g;
            *m = if mm.abs() < 1e-30 { 0.0 } else { mm };
            *v = if vv < 1e-30 { 0.0 } else { vv };
            *p -= step * *m / (v.sqrt() / bc2s + eps);
        }
    }
}

/// `torch.nn.utils.clip_grad_norm_`: scale `grad` so its L2 norm is at most `max_norm`
/// (coefficient `max_norm / (norm + 1e-6)`, applied only when < 1). Returns the norm before.
pub fn clip_grad_norm(grad: &mut [f32], max_norm: f32) -> f32 {
    let norm = grad
        .iter()
        .map(|g| (*g as f64) * (*g as f64))
        .sum::<f64>()
        .sqrt() as f32;
    let coef = max_norm / (norm + 1e-6);
    if coef < 1.0 {
        grad.iter_mut().for_each(|g| *g *= coef);
    }
    norm
}

/// Huber / smooth-L1 loss (β = 1, mean over the batch) and its gradient w.r.t. `pred`.
pub fn smooth_l1(pred: &[f32], target: &[f32], grad: &mut [f32]) -> f32 {
    let n = pred.len() as f32;
    let mut loss = 0.0f32;
    for ((p, t), g) in pred.iter().zip(target).zip(grad.iter_mut()) {
        let d = p - t;
        if d.abs() < 1.0 {
            loss += 0.5 * d * d;
            *g = d / n;
        } else {
            loss += d.abs() - 0.5;
            *g = d.signum() / n;
        }
    }
    loss / n
}
