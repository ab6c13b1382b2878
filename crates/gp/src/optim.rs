//! Parameter transforms (unconstrained ↔ positive) and optimisers on flat parameter vectors.
//!
//! Positive hyperparameters (lengthscales, variances, noise) are stored unconstrained, θ ∈ ℝ,
//! and mapped to the positive reals by a [`Transform`]; gradients are taken with respect to θ
//! (GPflow's `positive()` bijector, GPyTorch's `Positive()` constraint, both softplus by default).

use serde::{Deserialize, Serialize};

use crate::error::{GpError, Result};
use crate::linalg::simd::{adam_block, adam_block_kl};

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

/// Which optimiser a fit used: [`lbfgs`] (the exact GP's default) or [`Adam`] (the exact GP's
/// alternative, and the SVGP's and deep GP's only one).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum OptimizerKind {
    /// L-BFGS with a strong Wolfe line search ([`lbfgs`]).
    #[default]
    Lbfgs,
    /// Adam with PyTorch's defaults except the learning rate ([`Adam`]).
    Adam,
}

/// Adam hyperparameters; defaults are PyTorch's `torch.optim.Adam`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct AdamConfig {
    /// Learning rate (default 1e-3).
    pub lr: f64,
    /// First-moment decay β₁ (default 0.9).
    pub beta1: f64,
    /// Second-moment decay β₂ (default 0.999).
    pub beta2: f64,
    /// ε added to the denominator (default 1e-8).
    pub eps: f64,
}

impl Default for AdamConfig {
    fn default() -> Self {
        Self {
            lr: 1e-3,
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
        }
    }
}

impl AdamConfig {
    /// Checks `lr > 0`, `0 <= β < 1`, `eps >= 0`.
    pub fn validate(&self) -> Result<()> {
        let ok = self.lr > 0.0
            && self.lr.is_finite()
            && (0.0..1.0).contains(&self.beta1)
            && (0.0..1.0).contains(&self.beta2)
            && self.eps >= 0.0;
        if ok {
            Ok(())
        } else {
            Err(GpError::InvalidConfig {
                what: format!("invalid Adam config {self:?}"),
            })
        }
    }
}

/// Adam (Kingma & Ba 2015) with PyTorch's bias-corrected update (`torch.optim.Adam`, no weight
/// decay, no amsgrad), minimising: per parameter `m ← β₁m + (1−β₁)g`, `v ← β₂v + (1−β₂)g²`,
/// `θ ← θ − step · m / (√(v · inv_c2) + ε)` with `step = lr / (1 − β₁ᵗ)` and
/// `inv_c2 = 1 / (1 − β₂ᵗ)` (PyTorch divides `√v` by `√(1 − β₂ᵗ)` instead; the two agree to
/// rounding).
///
/// The one Adam of the crate: the exact GP's [`minimize_adam`] calls [`Adam::step`] on a flat
/// vector, and the SVGP / deep GP update their parameter blocks (kernel, inducing inputs, `q(v)`
/// columns, ...) in place, one block after another within a step, so that no flat copy of the
/// `M²/2` variational parameters is made per step. Both go through the same SIMD-dispatched
/// update (`linalg::simd::adam_block`), so a flat step and a block-wise step over the same
/// numbers give the same bits.
///
/// ```
/// use gprl_gp::optim::{Adam, AdamConfig};
/// // torch.optim.Adam([x], lr=0.1) on f = (x − 3)² from x = 0: the first step is lr · sign(−g)
/// let mut adam = Adam::new(1, AdamConfig { lr: 0.1, ..AdamConfig::default() })?;
/// let mut x = [0.0];
/// let g = [2.0 * (x[0] - 3.0)];
/// adam.step(&mut x, &g)?;
/// assert!((x[0] - 0.1).abs() < 1e-9);
/// assert!(adam.set_lr(f64::NAN).is_err());
/// # Ok::<(), gprl_gp::GpError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Adam {
    cfg: AdamConfig,
    m: Vec<f64>,
    v: Vec<f64>,
    t: u64,
    /// Next parameter of a block-wise step ([`Adam::begin`], then the `*_block` calls).
    cursor: usize,
    /// `1 − β₁ᵗ` and `1 − β₂ᵗ` of the current step.
    c1: f64,
    c2: f64,
}

/// The per-step constants of one block update (see [`Adam::next_block`]).
struct BlockConsts {
    beta1: f64,
    beta2: f64,
    eps: f64,
    step: f64,
    inv_c2: f64,
}

impl Adam {
    /// New optimiser state (zero moments) for `n` parameters; `InvalidConfig` if `cfg` is not
    /// valid ([`AdamConfig::validate`]).
    pub fn new(n: usize, cfg: AdamConfig) -> Result<Self> {
        cfg.validate()?;
        Ok(Self {
            cfg,
            m: vec![0.0; n],
            v: vec![0.0; n],
            t: 0,
            cursor: 0,
            c1: 1.0,
            c2: 1.0,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &AdamConfig {
        &self.cfg
    }

    /// Changes the learning rate (e.g. a schedule) keeping the moments; `InvalidConfig` unless
    /// `lr` is positive and finite.
    pub fn set_lr(&mut self, lr: f64) -> Result<()> {
        check_lr(lr)?;
        self.cfg.lr = lr;
        Ok(())
    }

    /// Number of parameters.
    pub fn len(&self) -> usize {
        self.m.len()
    }

    /// Whether there are no parameters.
    pub fn is_empty(&self) -> bool {
        self.m.is_empty()
    }

    /// Number of steps taken.
    pub fn steps(&self) -> u64 {
        self.t
    }

    /// One update of all `params` given the gradient `grad` of the minimised loss;
    /// `ShapeMismatch` unless both have [`Adam::len`] entries.
    pub fn step(&mut self, params: &mut [f64], grad: &[f64]) -> Result<()> {
        crate::error::check_dim("Adam::step", "len(params)", self.len(), params.len())?;
        crate::error::check_dim("Adam::step", "len(grad)", self.len(), grad.len())?;
        self.begin();
        self.update_block(params, grad);
        Ok(())
    }

    /// Starts a block-wise step: increments the step count and rewinds the block cursor. The
    /// blocks that follow must together cover the [`Adam::len`] parameters, in the same order
    /// at every step.
    pub(crate) fn begin(&mut self) {
        self.t += 1;
        self.cursor = 0;
        self.c1 = 1.0 - self.cfg.beta1.powi(self.t as i32);
        self.c2 = 1.0 - self.cfg.beta2.powi(self.t as i32);
    }

    /// The moments of the next `n` parameters (advancing the cursor past them) and this step's
    /// constants: `step = lr / (1 − β₁ᵗ)`, `inv_c2 = 1 / (1 − β₂ᵗ)`.
    fn next_block(&mut self, n: usize) -> (&mut [f64], &mut [f64], BlockConsts) {
        let o = self.cursor;
        self.cursor += n;
        let b = BlockConsts {
            beta1: self.cfg.beta1,
            beta2: self.cfg.beta2,
            eps: self.cfg.eps,
            step: self.cfg.lr / self.c1,
            inv_c2: 1.0 / self.c2,
        };
        (&mut self.m[o..o + n], &mut self.v[o..o + n], b)
    }

    /// Updates the next block `p` with its gradient `g` of the *minimised* objective.
    pub(crate) fn update_block(&mut self, p: &mut [f64], g: &[f64]) {
        let (m, v, b) = self.next_block(p.len());
        adam_block(p, g, m, v, 1.0, b.beta1, b.beta2, b.step, b.inv_c2, b.eps);
    }

    /// Updates the next block `p` whose gradient `g` is that of a *maximised* objective (the
    /// ELBO).
    pub(crate) fn ascend_block(&mut self, p: &mut [f64], g: &[f64]) {
        let (m, v, b) = self.next_block(p.len());
        adam_block(p, g, m, v, -1.0, b.beta1, b.beta2, b.step, b.inv_c2, b.eps);
    }

    /// [`Adam::ascend_block`] for one column `p = S[j.., j]` of a variational square root, its
    /// data gradient `g` and the KL term `kl_scale · ∂KL/∂S` added on the fly, exactly as
    /// `SvgpUnit::kl_backward(kl_scale, ·)` followed by `ascend_block` would (same operations,
    /// same bits): `g_i + kl_scale · p_i`, minus `kl_scale / p_0` on the diagonal `p_0`.
    pub(crate) fn ascend_block_kl(&mut self, p: &mut [f64], g: &[f64], kl_scale: f64) {
        let (m, v, b) = self.next_block(p.len());
        adam_block_kl(
            p, g, m, v, kl_scale, b.beta1, b.beta2, b.step, b.inv_c2, b.eps,
        );
    }

    /// Skips a block of `n` parameters that is held fixed (its moments stay untouched).
    pub(crate) fn skip_block(&mut self, n: usize) {
        self.cursor += n;
    }
}

/// `InvalidConfig` unless the learning rate `lr` is positive and finite.
pub(crate) fn check_lr(lr: f64) -> Result<()> {
    if lr.is_finite() && lr > 0.0 {
        Ok(())
    } else {
        Err(GpError::InvalidConfig {
            what: format!("lr must be positive and finite, got {lr}"),
        })
    }
}

/// What an optimiser run did.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OptimResult {
    /// Final parameters.
    pub x: Vec<f64>,
    /// Objective at `x`.
    pub f: f64,
    /// Objective after every iteration (first entry: the starting point).
    pub trace: Vec<f64>,
    /// Iterations done.
    pub iters: usize,
    /// Objective evaluations.
    pub n_evals: usize,
    /// `max_i |g_i|` at `x`.
    pub grad_inf_norm: f64,
    /// Whether a convergence test was met (as opposed to running out of iterations).
    pub converged: bool,
    /// Why it stopped.
    pub message: String,
}

/// Runs `iters` Adam steps on `f` from `x0`, returning the last iterate (and its objective).
/// `f` returns `(value, gradient)`; an error from `f` is returned.
pub fn minimize_adam<F>(f: F, x0: &[f64], cfg: AdamConfig, iters: usize) -> Result<OptimResult>
where
    F: FnMut(&[f64]) -> Result<(f64, Vec<f64>)>,
{
    minimize_adam_with(f, x0, cfg, iters, &mut |_, _| {})
}

/// [`minimize_adam`] calling `progress(step, objective)` after every step (for progress bars).
pub fn minimize_adam_with<F>(
    mut f: F,
    x0: &[f64],
    cfg: AdamConfig,
    iters: usize,
    progress: &mut dyn FnMut(usize, f64),
) -> Result<OptimResult>
where
    F: FnMut(&[f64]) -> Result<(f64, Vec<f64>)>,
{
    cfg.validate()?;
    let mut x = x0.to_vec();
    let mut adam = Adam::new(x.len(), cfg)?;
    let (mut fx, mut g) = f(&x)?;
    let mut trace = vec![fx];
    for _ in 0..iters {
        crate::error::check_dim("minimize_adam", "len(gradient)", x.len(), g.len())?;
        adam.step(&mut x, &g)?;
        let (fv, gv) = f(&x)?;
        fx = fv;
        g = gv;
        trace.push(fx);
        progress(trace.len() - 1, fx);
    }
    Ok(OptimResult {
        f: fx,
        grad_inf_norm: g.iter().fold(0.0f64, |a, b| a.max(b.abs())),
        x,
        trace,
        iters,
        n_evals: iters + 1,
        converged: false,
        message: format!("ran {iters} Adam steps"),
    })
}

/// L-BFGS settings (defaults close to SciPy's `L-BFGS-B`: memory 10, `pgtol` 1e-5, `ftol` 2.2e-9).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct LbfgsConfig {
    /// Maximum iterations (default 200).
    pub max_iters: usize,
    /// History size m (default 10).
    pub history: usize,
    /// Stop when `max |g| <= grad_tol` (default 1e-5).
    pub grad_tol: f64,
    /// Stop when `(f_k − f_{k+1}) / max(|f_k|, |f_{k+1}|, 1) <= f_tol` (default 2.2e-9).
    pub f_tol: f64,
    /// Sufficient-decrease constant c₁ (default 1e-4).
    pub c1: f64,
    /// Curvature constant c₂ of the strong Wolfe conditions (default 0.9).
    pub c2: f64,
    /// Maximum objective evaluations per line search (default 25).
    pub max_line_search: usize,
}

impl Default for LbfgsConfig {
    fn default() -> Self {
        Self {
            max_iters: 200,
            history: 10,
            grad_tol: 1e-5,
            f_tol: 2.2e-9,
            c1: 1e-4,
            c2: 0.9,
            max_line_search: 25,
        }
    }
}

impl LbfgsConfig {
    /// Checks `0 < c₁ < c₂ < 1`, `history >= 1`.
    pub fn validate(&self) -> Result<()> {
        if self.history >= 1
            && self.c1 > 0.0
            && self.c1 < self.c2
            && self.c2 < 1.0
            && self.max_line_search >= 1
        {
            Ok(())
        } else {
            Err(GpError::InvalidConfig {
                what: format!("invalid L-BFGS config {self:?}"),
            })
        }
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// One evaluated point of the line search: step, value, directional derivative, gradient.
struct Pt {
    a: f64,
    f: f64,
    d: f64,
    g: Vec<f64>,
}

/// Evaluates `φ(a) = f(x + a p)`; a failed or non-finite evaluation becomes `+∞` (so the line
/// search backs off, e.g. from hyperparameters whose kernel matrix cannot be factored).
fn eval_at<F>(f: &mut F, x: &[f64], p: &[f64], a: f64, evals: &mut usize) -> Pt
where
    F: FnMut(&[f64]) -> Result<(f64, Vec<f64>)>,
{
    *evals += 1;
    let xa: Vec<f64> = x.iter().zip(p).map(|(xi, pi)| xi + a * pi).collect();
    match f(&xa) {
        Ok((fv, g)) if fv.is_finite() && g.iter().all(|v| v.is_finite()) => Pt {
            a,
            f: fv,
            d: dot(&g, p),
            g,
        },
        _ => Pt {
            a,
            f: f64::INFINITY,
            d: f64::NAN,
            g: Vec::new(),
        },
    }
}

/// Minimiser of the cubic interpolating (a, f, d) at both ends, safeguarded to the middle 80% of
/// the bracket (bisection when the cubic is unusable).
fn interpolate(lo: &Pt, hi: &Pt) -> f64 {
    let (a0, a1) = (lo.a, hi.a);
    let (lo_b, hi_b) = (a0.min(a1), a0.max(a1));
    let w = hi_b - lo_b;
    let mid = 0.5 * (a0 + a1);
    if !(hi.f.is_finite() && hi.d.is_finite()) {
        return mid;
    }
    let d1 = lo.d + hi.d - 3.0 * (lo.f - hi.f) / (a0 - a1);
    let disc = d1 * d1 - lo.d * hi.d;
    if disc < 0.0 {
        return mid;
    }
    let d2 = (a1 - a0).signum() * disc.sqrt();
    let a = a1 - (a1 - a0) * (hi.d + d2 - d1) / (hi.d - lo.d + 2.0 * d2);
    if a.is_finite() && a > lo_b + 0.1 * w && a < hi_b - 0.1 * w {
        a
    } else {
        mid
    }
}

/// Line search for the strong Wolfe conditions (Nocedal & Wright 2006, Algorithms 3.5 and 3.6).
/// Returns the accepted point, or `None` when no point with sufficient decrease was found.
#[allow(clippy::too_many_arguments)]
fn strong_wolfe<F>(
    f: &mut F,
    x: &[f64],
    p: &[f64],
    f0: f64,
    d0: f64,
    a_init: f64,
    cfg: &LbfgsConfig,
    evals: &mut usize,
) -> Option<Pt>
where
    F: FnMut(&[f64]) -> Result<(f64, Vec<f64>)>,
{
    let armijo = |pt: &Pt| pt.f <= f0 + cfg.c1 * pt.a * d0;
    let curvature = |pt: &Pt| pt.d.abs() <= -cfg.c2 * d0;
    let mut prev = Pt {
        a: 0.0,
        f: f0,
        d: d0,
        g: Vec::new(),
    };
    let mut a = a_init;
    let mut best: Option<Pt> = None;
    let mut n = 0;
    let (mut lo, mut hi);
    loop {
        let cur = eval_at(f, x, p, a, evals);
        n += 1;
        if !armijo(&cur) || (n > 1 && cur.f >= prev.f) {
            lo = prev;
            hi = cur;
            break;
        }
        if curvature(&cur) {
            return Some(cur);
        }
        if cur.d >= 0.0 {
            lo = cur;
            hi = prev;
            break;
        }
        if n >= cfg.max_line_search {
            return Some(cur);
        }
        a *= 2.0;
        prev = cur;
    }
    // zoom between lo (satisfies Armijo, lowest so far) and hi
    if lo.a > 0.0 {
        best = Some(Pt {
            a: lo.a,
            f: lo.f,
            d: lo.d,
            g: lo.g.clone(),
        });
    }
    while n < cfg.max_line_search {
        let a = interpolate(&lo, &hi);
        let cur = eval_at(f, x, p, a, evals);
        n += 1;
        if !armijo(&cur) || cur.f >= lo.f {
            hi = cur;
        } else {
            if curvature(&cur) {
                return Some(cur);
            }
            if cur.d * (hi.a - lo.a) >= 0.0 {
                hi = lo;
            }
            best = Some(Pt {
                a: cur.a,
                f: cur.f,
                d: cur.d,
                g: cur.g.clone(),
            });
            lo = cur;
        }
        if (hi.a - lo.a).abs() < 1e-16 * lo.a.abs().max(1.0) {
            break;
        }
    }
    best
}

/// Minimises `f` from `x0` with L-BFGS (Nocedal 1980; Nocedal & Wright 2006, Algorithm 7.5) and
/// a strong Wolfe line search. `f` returns `(value, gradient)`. Evaluations that fail or return
/// non-finite values during a line search are treated as `+∞`; an error at `x0` is returned.
pub fn lbfgs<F>(f: F, x0: &[f64], cfg: &LbfgsConfig) -> Result<OptimResult>
where
    F: FnMut(&[f64]) -> Result<(f64, Vec<f64>)>,
{
    lbfgs_with(f, x0, cfg, &mut |_, _| {})
}

/// [`lbfgs`] calling `progress(iteration, objective)` after every iteration.
pub fn lbfgs_with<F>(
    mut f: F,
    x0: &[f64],
    cfg: &LbfgsConfig,
    progress: &mut dyn FnMut(usize, f64),
) -> Result<OptimResult>
where
    F: FnMut(&[f64]) -> Result<(f64, Vec<f64>)>,
{
    cfg.validate()?;
    let n = x0.len();
    let mut x = x0.to_vec();
    let (mut fx, mut g) = f(&x)?;
    if !fx.is_finite() || g.iter().any(|v| !v.is_finite()) {
        return Err(GpError::NonFinite {
            what: "objective or gradient at the starting point".into(),
        });
    }
    let mut evals = 1;
    let mut trace = vec![fx];
    let mut s_hist: Vec<Vec<f64>> = Vec::new();
    let mut y_hist: Vec<Vec<f64>> = Vec::new();
    let mut rho: Vec<f64> = Vec::new();
    let ginf = |g: &[f64]| g.iter().fold(0.0f64, |a, b| a.max(b.abs()));
    let mut converged = false;
    let mut message = String::from("reached max_iters");
    let mut iters = 0;
    let mut restarted = false;
    while iters < cfg.max_iters {
        if ginf(&g) <= cfg.grad_tol {
            converged = true;
            message = "gradient norm below grad_tol".into();
            break;
        }
        // two-loop recursion: p = −H g
        let mut q = g.clone();
        let k = s_hist.len();
        let mut alpha = vec![0.0; k];
        for i in (0..k).rev() {
            alpha[i] = rho[i] * dot(&s_hist[i], &q);
            for j in 0..n {
                q[j] -= alpha[i] * y_hist[i][j];
            }
        }
        let gamma = if k > 0 {
            dot(&s_hist[k - 1], &y_hist[k - 1]) / dot(&y_hist[k - 1], &y_hist[k - 1])
        } else {
            1.0
        };
        for v in q.iter_mut() {
            *v *= gamma;
        }
        for i in 0..k {
            let beta = rho[i] * dot(&y_hist[i], &q);
            for j in 0..n {
                q[j] += s_hist[i][j] * (alpha[i] - beta);
            }
        }
        let mut p: Vec<f64> = q.iter().map(|v| -v).collect();
        let mut d0 = dot(&g, &p);
        let descent = d0 < 0.0;
        if !descent {
            // not a descent direction (or NaN): reset to steepest descent
            s_hist.clear();
            y_hist.clear();
            rho.clear();
            p = g.iter().map(|v| -v).collect();
            d0 = dot(&g, &p);
        }
        // first step: scale so the initial move has unit length (SciPy / N&W practice)
        let a_init = if s_hist.is_empty() {
            (1.0 / ginf(&g).max(1e-300)).min(1.0)
        } else {
            1.0
        };
        let Some(pt) = strong_wolfe(&mut f, &x, &p, fx, d0, a_init, cfg, &mut evals) else {
            if !s_hist.is_empty() && !restarted {
                // drop the curvature history and retry along −g
                s_hist.clear();
                y_hist.clear();
                rho.clear();
                restarted = true;
                continue;
            }
            message = "line search failed to find a decrease".into();
            break;
        };
        restarted = false;
        let s: Vec<f64> = p.iter().map(|v| v * pt.a).collect();
        let y: Vec<f64> = pt.g.iter().zip(&g).map(|(a, b)| a - b).collect();
        for j in 0..n {
            x[j] += s[j];
        }
        let f_old = fx;
        fx = pt.f;
        g = pt.g;
        iters += 1;
        trace.push(fx);
        progress(iters, fx);
        let sy = dot(&s, &y);
        if sy > 1e-12 * dot(&y, &y).sqrt() * dot(&s, &s).sqrt() && sy > 0.0 {
            if s_hist.len() == cfg.history {
                s_hist.remove(0);
                y_hist.remove(0);
                rho.remove(0);
            }
            rho.push(1.0 / sy);
            s_hist.push(s);
            y_hist.push(y);
        }
        if (f_old - fx) / f_old.abs().max(fx.abs()).max(1.0) <= cfg.f_tol {
            converged = true;
            message = "relative reduction of f below f_tol".into();
            break;
        }
    }
    Ok(OptimResult {
        grad_inf_norm: ginf(&g),
        x,
        f: fx,
        trace,
        iters,
        n_evals: evals,
        converged,
        message,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rosenbrock(x: &[f64]) -> Result<(f64, Vec<f64>)> {
        let mut f = 0.0;
        let mut g = vec![0.0; x.len()];
        for i in 0..x.len() - 1 {
            let a = x[i + 1] - x[i] * x[i];
            let b = 1.0 - x[i];
            f += 100.0 * a * a + b * b;
            g[i] += -400.0 * a * x[i] - 2.0 * b;
            g[i + 1] += 200.0 * a;
        }
        Ok((f, g))
    }

    #[test]
    fn lbfgs_solves_rosenbrock() {
        let cfg = LbfgsConfig {
            grad_tol: 1e-8,
            f_tol: 0.0,
            ..Default::default()
        };
        let r = lbfgs(rosenbrock, &[-1.2, 1.0, -0.5, 0.8], &cfg).unwrap();
        assert!(r.converged, "{}", r.message);
        for v in &r.x {
            assert!((v - 1.0).abs() < 1e-6, "{:?}", r.x);
        }
        // monotone decrease
        assert!(r.trace.windows(2).all(|w| w[1] <= w[0]));
    }

    #[test]
    fn lbfgs_backs_off_from_failed_evaluations() {
        // f = (x − 3)² but evaluations beyond x > 4 fail, and the first step overshoots there
        let f = |x: &[f64]| -> Result<(f64, Vec<f64>)> {
            if x[0] > 4.0 {
                Err(GpError::NotPositiveDefinite { jitter: 1e-2 })
            } else {
                Ok(((x[0] - 3.0).powi(2), vec![2.0 * (x[0] - 3.0)]))
            }
        };
        let r = lbfgs(f, &[-20.0], &LbfgsConfig::default()).unwrap();
        assert!((r.x[0] - 3.0).abs() < 1e-4, "{r:?}");
    }

    #[test]
    fn adam_matches_pytorch_update() {
        // torch.optim.Adam([p], lr=0.1) on f = p² from p = 1: after 1 step p = 0.9 (normalised
        // first step = lr·sign(g)); after 2 steps p = 0.8 + small (bias-corrected moments).
        let mut p = [1.0f64];
        let mut adam = Adam::new(
            1,
            AdamConfig {
                lr: 0.1,
                ..Default::default()
            },
        )
        .unwrap();
        let g0 = 2.0 * p[0];
        adam.step(&mut p, &[g0]).unwrap();
        assert!((p[0] - 0.9).abs() < 1e-7);
        let p1 = p[0];
        let g = 2.0 * p1;
        adam.step(&mut p, &[g]).unwrap();
        // hand computation of PyTorch's formula
        let m = 0.9 * (0.1 * 2.0) + 0.1 * g;
        let v = 0.999 * (0.001 * 4.0) + 0.001 * g * g;
        let expect = p1 - 0.1 / (1.0 - 0.81) * m / (v.sqrt() / (1.0f64 - 0.998001).sqrt() + 1e-8);
        assert!((p[0] - expect).abs() < 1e-12);
        assert_eq!(adam.steps(), 2);
        let r = minimize_adam(
            rosenbrock,
            &[0.0, 0.0],
            AdamConfig {
                lr: 0.02,
                ..Default::default()
            },
            3000,
        )
        .unwrap();
        assert!(r.f < 1e-3, "{}", r.f);
        assert!(AdamConfig {
            lr: -1.0,
            ..Default::default()
        }
        .validate()
        .is_err());
    }

    #[test]
    fn adam_refuses_bad_learning_rates_and_lengths() {
        let mut adam = Adam::new(2, AdamConfig::default()).unwrap();
        for lr in [f64::NAN, f64::INFINITY, 0.0, -1e-3] {
            assert!(matches!(
                adam.set_lr(lr),
                Err(GpError::InvalidConfig { .. })
            ));
            assert!(Adam::new(
                2,
                AdamConfig {
                    lr,
                    ..AdamConfig::default()
                }
            )
            .is_err());
        }
        assert_eq!(adam.config().lr, 1e-3);
        adam.set_lr(0.5).unwrap();
        assert_eq!(adam.config().lr, 0.5);
        let mut p = [0.0; 3];
        assert!(matches!(
            adam.step(&mut p, &[1.0; 3]),
            Err(GpError::ShapeMismatch { .. })
        ));
        let mut p = [0.0; 2];
        assert!(matches!(
            adam.step(&mut p, &[1.0]),
            Err(GpError::ShapeMismatch { .. })
        ));
        assert_eq!(adam.steps(), 0);
    }

    /// A block-wise step (the SVGP's) is the flat step over the concatenated blocks, bit for bit,
    /// and a skipped block keeps its parameters and moments.
    #[test]
    fn block_steps_equal_the_flat_step() {
        let cfg = AdamConfig {
            lr: 0.07,
            ..AdamConfig::default()
        };
        let g: Vec<f64> = (0..7).map(|i| (i as f64 - 3.2) * 0.37).collect();
        let mut flat = Adam::new(7, cfg).unwrap();
        let mut blocks = flat.clone();
        let mut pf: Vec<f64> = (0..7).map(|i| i as f64 * 0.1).collect();
        let mut pb = pf.clone();
        for _ in 0..5 {
            flat.step(&mut pf, &g).unwrap();
            blocks.begin();
            let (a, rest) = pb.split_at_mut(3);
            blocks.update_block(a, &g[..3]);
            let neg: Vec<f64> = g[3..].iter().map(|v| -v).collect();
            blocks.ascend_block(rest, &neg);
        }
        assert_eq!(pf, pb);
        let mut skip = Adam::new(4, cfg).unwrap();
        let mut p = [1.0, 2.0, 3.0, 4.0];
        skip.begin();
        skip.skip_block(2);
        let (_, b) = p.split_at_mut(2);
        skip.update_block(b, &[1.0, 1.0]);
        assert_eq!(&p[..2], &[1.0, 2.0]);
        assert!(p[2] < 3.0 && p[3] < 4.0);
    }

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

/// Minibatches for the variational models' `fit`: shuffled epochs of `batch_size` rows (seeded by
/// the caller's RNG), or the full data when `batch_size` is 0 or at least N. The batch buffers are
/// allocated once and reused.
#[derive(Debug, Clone)]
pub(crate) struct Minibatches {
    order: Vec<usize>,
    pos: usize,
    xb: faer::Mat<f64>,
    yb: Vec<f64>,
}

impl Minibatches {
    /// Batches of `batch_size` (0 = full batch) over `n` rows of dimension `d`.
    pub(crate) fn new(n: usize, d: usize, batch_size: usize) -> Self {
        let bsz = if batch_size == 0 || batch_size >= n {
            n
        } else {
            batch_size
        };
        Self {
            order: (0..n).collect(),
            pos: n,
            xb: faer::Mat::zeros(bsz, d),
            yb: vec![0.0; bsz],
        }
    }

    /// Whether every batch is the whole data set.
    pub(crate) fn is_full(&self) -> bool {
        self.yb.len() == self.order.len()
    }

    /// The next minibatch of `(x, y)` (the caller passes the `[n, d]` data it was built
    /// for); reshuffles (with `rng`) when an epoch runs out.
    pub(crate) fn next_batch<R: rand::Rng + ?Sized>(
        &mut self,
        x: faer::MatRef<'_, f64>,
        y: &[f64],
        rng: &mut R,
    ) -> (faer::MatRef<'_, f64>, &[f64]) {
        use rand::seq::SliceRandom;
        let (n, bsz) = (self.order.len(), self.yb.len());
        if self.pos + bsz > n {
            self.order.shuffle(rng);
            self.pos = 0;
        }
        for (r, &i) in self.order[self.pos..self.pos + bsz].iter().enumerate() {
            self.yb[r] = y[i];
            for d in 0..x.ncols() {
                self.xb[(r, d)] = x[(i, d)];
            }
        }
        self.pos += bsz;
        (self.xb.as_ref(), &self.yb)
    }
}
