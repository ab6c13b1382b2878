//! Function-space variational inference for the neural linear model (Sun et al. 2019,
//! "Functional variational Bayesian neural networks"; Rudner et al. 2022, "Tractable
//! function-space variational inference in Bayesian neural networks").
//!
//! Per output `j`, `q(w_j) = N(μ_j, L_j L_jᵀ)` (`L_j` lower triangular, diagonal stored as its
//! log), so on measurement points `X_m` the NLM's function distribution is
//! `q(f_Xm) = N(Φ_m μ_j, Φ_m L_j L_jᵀ Φ_mᵀ)`. With a prior `p(f_Xm) = N(m_p, K_p)` given by a
//! [`FunctionPrior`] (SE-ARD GP, or SIM2GP's linearised-Laplace GP) the objective
//!
//! ```text
//! ELBO = (N / B) Σ_{n ∈ batch} E_q[log N(y_n | φ_nᵀ w, β⁻¹)] − κ KL[q(f_Xm) ‖ p(f_Xm)]
//! E_q[log N(y | φᵀw, β⁻¹)] = ½ log β − ½ log 2π − β/2 ((y − φᵀμ)² + ‖Lᵀφ‖²)
//! KL = ½ [Tr(K⁻¹ S) + rᵀ K⁻¹ r − M + log|K| − log|S|],  r = m_p − Φ_m μ
//! S = τ I + B Bᵀ, K = K_p + τ I, B = Φ_m L
//! ```
//!
//! is maximised over `μ`, `L`, `log β` and the network `ϑ` (through `Φ` and `Φ_m`). `q(f_Xm)`
//! has rank `≤ P`, so the jitter `τ` is added to both covariances (as Rudner et al. do); `log|S|`
//! is `M log τ + log|I + BᵀB / τ|` (determinant lemma, `P × P`). Gradients (by hand, checked by
//! finite differences in `tests/nlm.rs`):
//!
//! ```text
//! ∂KL/∂B = K⁻¹ B − B (τ I + BᵀB)⁻¹,   ∂KL/∂μ = −Φ_mᵀ K⁻¹ r,   ∂KL/∂Φ_m = −K⁻¹ r μᵀ + (∂KL/∂B) Lᵀ
//! ∂KL/∂L = Φ_mᵀ ∂KL/∂B
//! ```
//!
//! Measurement points are drawn fresh each step: uniform in a box of `(s, a)` plus data inputs
//! ([`FsviConfig`]). The prior is evaluated on raw `(s, a)` rows, in original `Δ` units; the
//! model standardises it with its target scaler.

use std::sync::Arc;
use std::time::Instant;

use gprl_gp::linalg::{mm, mm_tn, Cholesky, Mat};
use gprl_nn::{Adam, Cache};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::config::{FsviConfig, FsviSpec};
use super::features::FeatureNet;
use super::fit::{gather, minibatch, prepare, DimCov, Fitted};
use super::objective::Posterior;
use super::predict::Predictor;
use super::sample::NlmSample;
use crate::data::{check_finite, check_len, Encoding, Transitions};
use crate::error::{ModelError, Result};
use crate::model::{BoxedStateModel, DynamicsModel, FitSummary};

const LN_2PI: f64 = 1.837_877_066_409_345_3;

/// A prior over each output's `Δ` function, given by its marginal at any finite set of points:
/// the mean (`[M]`) and covariance (`[M, M]` row-major) of output `output` (in original `Δ`
/// units) at the `M` raw rows `x_m` (`[M, d_s + d_a]`: the state, then the action). Any GP
/// does; SIM2GP's prior (`f_θ0(s, a) − s`, `J Σ_θ Jᵀ`) is the point of Watson et al.'s AABI
/// paper. Closures `Fn(usize, &[f64], usize) -> Result<(Vec<f64>, Vec<f64>)>` implement it.
pub trait FunctionPrior: Send + Sync {
    /// `(mean [M], cov [M, M])` of output `output` at `x_m`.
    fn at(&self, output: usize, x_m: &[f64], m: usize) -> Result<(Vec<f64>, Vec<f64>)>;

    /// [`FunctionPrior::at`] for outputs `0..outputs` at once (a prior that shares work across
    /// outputs, such as SIM2GP's Jacobians, overrides it).
    fn at_outputs(
        &self,
        outputs: usize,
        x_m: &[f64],
        m: usize,
    ) -> Result<Vec<(Vec<f64>, Vec<f64>)>> {
        (0..outputs).map(|j| self.at(j, x_m, m)).collect()
    }
}

impl<F> FunctionPrior for F
where
    F: Fn(usize, &[f64], usize) -> Result<(Vec<f64>, Vec<f64>)> + Send + Sync,
{
    fn at(&self, output: usize, x_m: &[f64], m: usize) -> Result<(Vec<f64>, Vec<f64>)> {
        self(output, x_m, m)
    }
}

/// A zero-mean SE-ARD GP prior on raw `(s, a)`:
/// `k_j(x, x') = σ_j² exp(−½ Σ_i (x_i − x'_i)² / ℓ_i²)`.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SeArdPrior {
    /// `ℓ_i`, one per input (`d_s + d_a`).
    pub lengthscales: Vec<f64>,
    /// `σ_j²`, one per output (`d_s`).
    pub variances: Vec<f64>,
}

impl SeArdPrior {
    /// The data-scaled prior of an [`FsviSpec`]: per output the variance of `targets`
    /// (`[N, d_s]`, the fitted `Δ` or residual) times `variance_scale`, per input a lengthscale
    /// of `lengthscale_fraction` of the measurement box's width.
    pub fn scaled_to(spec: &FsviSpec, targets: &[f64], ds: usize) -> Self {
        let n = (targets.len() / ds.max(1)).max(1) as f64;
        let variances = (0..ds)
            .map(|j| {
                let col = || targets.iter().skip(j).step_by(ds.max(1));
                let mean = col().sum::<f64>() / n;
                let var = col().map(|v| (v - mean) * (v - mean)).sum::<f64>() / n;
                spec.variance_scale * var.max(1e-12)
            })
            .collect();
        let lengthscales = spec
            .measurement_low
            .iter()
            .zip(&spec.measurement_high)
            .map(|(lo, hi)| (spec.lengthscale_fraction * (hi - lo)).max(1e-6))
            .collect();
        Self {
            lengthscales,
            variances,
        }
    }
}

impl FunctionPrior for SeArdPrior {
    fn at(&self, output: usize, x_m: &[f64], m: usize) -> Result<(Vec<f64>, Vec<f64>)> {
        let w = self.lengthscales.len();
        check_len("x_m [M, d_s + d_a]", m * w, x_m.len())?;
        let var = *self
            .variances
            .get(output)
            .ok_or(ModelError::ShapeMismatch {
                what: "SE-ARD variances [d_s]",
                expected: output + 1,
                got: self.variances.len(),
            })?;
        let mut cov = vec![0.0; m * m];
        for a in 0..m {
            for b in 0..m {
                let r2: f64 = (0..w)
                    .map(|i| {
                        let z = (x_m[a * w + i] - x_m[b * w + i]) / self.lengthscales[i];
                        z * z
                    })
                    .sum();
                cov[a * m + b] = var * (-0.5 * r2).exp();
            }
        }
        Ok((vec![0.0; m], cov))
    }
}

/// A prior's marginal at the measurement points, standardised and factored:
/// `K = K_p + τ I = L_K L_Kᵀ`.
#[derive(Clone, Debug)]
pub struct PriorAtM {
    /// `m_p` (`[M]`).
    pub mean: Vec<f64>,
    chol: Cholesky,
    tr_inv: f64,
}

impl PriorAtM {
    /// From a mean (`[M]`) and covariance (`[M, M]` row-major), with jitter `tau`.
    pub fn new(mean: Vec<f64>, cov: &[f64], tau: f64) -> Result<Self> {
        let m = mean.len();
        check_len("prior cov [M, M]", m * m, cov.len())?;
        check_finite("prior mean", &mean)?;
        check_finite("prior cov", cov)?;
        let k = Mat::from_fn(m, m, |a, b| {
            0.5 * (cov[a * m + b] + cov[b * m + a]) + if a == b { tau } else { 0.0 }
        });
        let chol = Cholesky::factor(k.as_ref()).map_err(|_| ModelError::NotPositiveDefinite {
            what: "prior covariance at X_m",
            jitter: tau,
        })?;
        let inv = chol.inverse();
        let tr_inv = (0..m).map(|i| inv[(i, i)]).sum();
        Ok(Self { mean, chol, tr_inv })
    }
}

/// One step's data: features of a data minibatch and of the measurement points.
#[derive(Clone, Copy, Debug)]
pub struct FsviBatch<'a> {
    /// `Φ_b` (`[B, P]`).
    pub phi_b: &'a [f64],
    /// Standardised targets of the batch (`[B, D]`).
    pub y_b: &'a [f64],
    /// Data-set size `N` (the likelihood is scaled by `N / B`).
    pub n_total: usize,
    /// `Φ_m` (`[M, P]`).
    pub phi_m: &'a [f64],
    /// The prior at the measurement points, one per output.
    pub priors: &'a [PriorAtM],
}

/// Variational parameters.
#[derive(Clone, Copy, Debug)]
pub struct FsviParams<'a> {
    /// `μ` (`[D, P]`).
    pub mu: &'a [f64],
    /// `L` raw (`[D, P, P]` row-major): strict lower part as is, diagonal `log L_ii`, upper
    /// part ignored.
    pub l_raw: &'a [f64],
    /// `log β` (`[D]`).
    pub log_beta: &'a [f64],
}

/// Gradients of the ELBO.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FsviGrad {
    /// `∂/∂Φ_b` (`[B, P]`).
    pub phi_b: Vec<f64>,
    /// `∂/∂Φ_m` (`[M, P]`).
    pub phi_m: Vec<f64>,
    /// `∂/∂μ` (`[D, P]`).
    pub mu: Vec<f64>,
    /// `∂/∂L_raw` (`[D, P, P]`; zero above the diagonal).
    pub l_raw: Vec<f64>,
    /// `∂/∂ log β` (`[D]`).
    pub log_beta: Vec<f64>,
}

/// `L` from its raw parameters (`[P, P]` row-major).
pub fn lower_from_raw(raw: &[f64], p: usize) -> Mat<f64> {
    Mat::from_fn(p, p, |a, b| match a.cmp(&b) {
        std::cmp::Ordering::Greater => raw[a * p + b],
        std::cmp::Ordering::Equal => raw[a * p + a].exp(),
        std::cmp::Ordering::Less => 0.0,
    })
}

fn rows(x: &[f64], n: usize, p: usize) -> Mat<f64> {
    Mat::from_fn(n, p, |i, k| x[i * p + k])
}

/// The ELBO (see the module docs) with jitter `tau` and KL weight `kl_weight`; fills `grad`.
pub fn fsvi_elbo(
    batch: FsviBatch<'_>,
    params: FsviParams<'_>,
    p: usize,
    tau: f64,
    kl_weight: f64,
    mut grad: Option<&mut FsviGrad>,
) -> Result<f64> {
    let d = params.log_beta.len();
    let nb = batch.y_b.len().checked_div(d).unwrap_or(0);
    let m = batch.phi_m.len().checked_div(p).unwrap_or(0);
    check_len("phi_b [B, P]", nb * p, batch.phi_b.len())?;
    check_len("y_b [B, D]", nb * d, batch.y_b.len())?;
    check_len("phi_m [M, P]", m * p, batch.phi_m.len())?;
    check_len("priors [D]", d, batch.priors.len())?;
    check_len("mu [D, P]", d * p, params.mu.len())?;
    check_len("l_raw [D, P, P]", d * p * p, params.l_raw.len())?;
    for pr in batch.priors {
        check_len("prior mean [M]", m, pr.mean.len())?;
    }
    check_finite("phi_b", batch.phi_b)?;
    check_finite("phi_m", batch.phi_m)?;
    let fb = rows(batch.phi_b, nb, p);
    let fm = rows(batch.phi_m, m, p);
    let scale = batch.n_total as f64 / nb.max(1) as f64;
    if let Some(g) = grad.as_deref_mut() {
        for (v, len) in [
            (&mut g.phi_b, nb * p),
            (&mut g.phi_m, m * p),
            (&mut g.mu, d * p),
            (&mut g.l_raw, d * p * p),
            (&mut g.log_beta, d),
        ] {
            v.clear();
            v.resize(len, 0.0);
        }
    }
    let mut elbo = 0.0;
    for j in 0..d {
        let mu = &params.mu[j * p..(j + 1) * p];
        let l = lower_from_raw(&params.l_raw[j * p * p..(j + 1) * p * p], p);
        let beta = params.log_beta[j].exp();
        // Expected log-likelihood.
        let c = mm(fb.as_ref(), l.as_ref());
        let mut e = vec![0.0; nb];
        let (mut ee, mut cc) = (0.0, 0.0);
        for (i, ei) in e.iter_mut().enumerate() {
            let f = &batch.phi_b[i * p..(i + 1) * p];
            *ei = batch.y_b[i * d + j] - f.iter().zip(mu).map(|(a, b)| a * b).sum::<f64>();
            ee += *ei * *ei;
            for k in 0..p {
                cc += c[(i, k)] * c[(i, k)];
            }
        }
        let ell = scale * (0.5 * nb as f64 * (beta.ln() - LN_2PI) - 0.5 * beta * (ee + cc));
        // KL at the measurement points.
        let pr = &batch.priors[j];
        let b = mm(fm.as_ref(), l.as_ref());
        let mut r = pr.mean.clone();
        for (a, ra) in r.iter_mut().enumerate() {
            let f = &batch.phi_m[a * p..(a + 1) * p];
            *ra -= f.iter().zip(mu).map(|(x, y)| x * y).sum::<f64>();
        }
        let kinv_b = pr.chol.solve(b.as_ref());
        let kinv_r = pr.chol.solve_vec(&r);
        let mut tr_kb = 0.0;
        for a in 0..m {
            for k in 0..p {
                tr_kb += b[(a, k)] * kinv_b[(a, k)];
            }
        }
        let quad: f64 = r.iter().zip(&kinv_r).map(|(x, y)| x * y).sum();
        let btb = mm_tn(b.as_ref(), b.as_ref());
        let q = Mat::from_fn(p, p, |x, y| {
            btb[(x, y)] / tau + if x == y { 1.0 } else { 0.0 }
        });
        let qc = Cholesky::factor(q.as_ref()).map_err(|_| ModelError::NotPositiveDefinite {
            what: "I + BᵀB/τ",
            jitter: 0.0,
        })?;
        let log_det_s = m as f64 * tau.ln() + qc.log_det();
        let kl = 0.5 * (tr_kb + tau * pr.tr_inv + quad - m as f64 + pr.chol.log_det() - log_det_s);
        elbo += ell - kl_weight * kl;
        let Some(g) = grad.as_deref_mut() else {
            continue;
        };
        // Likelihood gradients.
        let mut gl = Mat::<f64>::zeros(p, p);
        for (f, ei) in batch.phi_b.chunks_exact(p).zip(&e) {
            for (gm, fk) in g.mu[j * p..(j + 1) * p].iter_mut().zip(f) {
                *gm += scale * beta * fk * ei;
            }
        }
        // C Lᵀ = Φ_b Σ.
        let clt = mm(c.as_ref(), l.transpose());
        for i in 0..nb {
            for k in 0..p {
                g.phi_b[i * p + k] += scale * beta * (e[i] * mu[k] - clt[(i, k)]);
            }
        }
        let ftc = mm_tn(fb.as_ref(), c.as_ref());
        for x in 0..p {
            for y in 0..p {
                gl[(x, y)] -= scale * beta * ftc[(x, y)];
            }
        }
        g.log_beta[j] += scale * (0.5 * nb as f64 - 0.5 * beta * (ee + cc));
        // KL gradients (subtracted with weight κ).
        let qinv = qc.inverse();
        let bq = mm(b.as_ref(), qinv.as_ref());
        let gb = Mat::from_fn(m, p, |a, k| kinv_b[(a, k)] - bq[(a, k)] / tau);
        let gblt = mm(gb.as_ref(), l.transpose());
        for a in 0..m {
            for k in 0..p {
                g.phi_m[a * p + k] -= kl_weight * (-kinv_r[a] * mu[k] + gblt[(a, k)]);
            }
        }
        for k in 0..p {
            let v: f64 = (0..m).map(|a| batch.phi_m[a * p + k] * kinv_r[a]).sum();
            g.mu[j * p + k] += kl_weight * v;
        }
        let fgb = mm_tn(fm.as_ref(), gb.as_ref());
        for x in 0..p {
            for y in 0..p {
                gl[(x, y)] -= kl_weight * fgb[(x, y)];
            }
        }
        // To the raw parameters.
        let gr = &mut g.l_raw[j * p * p..(j + 1) * p * p];
        for x in 0..p {
            for y in 0..x {
                gr[x * p + y] = gl[(x, y)];
            }
            gr[x * p + x] = gl[(x, x)] * l[(x, x)];
        }
    }
    Ok(elbo)
}

/// The neural linear model fitted by function-space VI against a [`FunctionPrior`]. Same
/// feature network, standardisation, prediction and samples as [`super::NeuralLinear`]; the
/// weight posterior is the variational `N(μ_j, L_j L_jᵀ)`.
#[derive(Clone)]
pub struct FsviNeuralLinear {
    encoding: Encoding,
    cfg: FsviConfig,
    prior: Arc<dyn FunctionPrior>,
    fitted: Option<Fitted>,
}

impl std::fmt::Debug for FsviNeuralLinear {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FsviNeuralLinear")
            .field("encoding", &self.encoding)
            .field("cfg", &self.cfg)
            .field("fitted", &self.fitted.is_some())
            .finish()
    }
}

impl FsviNeuralLinear {
    /// An unfitted model; `Err` on an invalid config (the measurement box must have
    /// `d_s + d_a` entries).
    pub fn new(encoding: Encoding, cfg: FsviConfig, prior: Arc<dyn FunctionPrior>) -> Result<Self> {
        cfg.validate(encoding.state_dim + encoding.action_dim)?;
        Ok(Self {
            encoding,
            cfg,
            prior,
            fitted: None,
        })
    }

    fn fitted(&self) -> Result<&Fitted> {
        self.fitted
            .as_ref()
            .ok_or(ModelError::NotFitted { model: "nlm-fsvi" })
    }

    /// The variational weight posterior (standardised units).
    pub fn posterior(&self) -> Result<&Posterior> {
        Ok(&self.fitted()?.post)
    }

    /// `Δ` mean and epistemic variance, as [`super::NeuralLinear::predict_delta`].
    pub fn predict_delta(
        &self,
        states: &[f64],
        actions: &[f64],
        mean: &mut [f64],
        var: &mut [f64],
    ) -> Result<()> {
        self.fitted()?.predict_delta(states, actions, mean, var)
    }

    /// One variational draw as a `Δ` function.
    pub fn sample_delta(&self, rng: &mut ChaCha8Rng) -> Result<NlmSample> {
        Ok(self.fitted()?.sample(rng))
    }

    /// The variational mean `Δ` function.
    pub fn mean_delta(&self) -> Result<NlmSample> {
        Ok(self.fitted()?.mean_sample())
    }

    /// The fitted state, if any (for the model file).
    pub(crate) fn fitted_state(&self) -> Option<&Fitted> {
        self.fitted.as_ref()
    }

    /// Replace the fitted state (the model file's restore).
    pub(crate) fn set_fitted(&mut self, fitted: Option<Fitted>) {
        self.fitted = fitted;
    }

    /// The input encoding.
    pub fn encoding(&self) -> &Encoding {
        &self.encoding
    }

    /// Residual fit: as [`super::NeuralLinear::fit_residual`], to `Δ − base_delta`
    /// (`[N, d_s]`); the [`FunctionPrior`] is then a prior on the residual.
    pub fn fit_residual(
        &mut self,
        data: &Transitions,
        base_delta: &[f64],
        rng: &mut ChaCha8Rng,
    ) -> Result<FitSummary> {
        self.fit_impl(data, Some(base_delta), rng)
    }

    /// Draw the measurement points (raw `(s, a)` rows, `[M, d_s + d_a]`).
    fn measurement_points(&self, data: &Transitions, rng: &mut ChaCha8Rng, out: &mut Vec<f64>) {
        let (ds, da) = (self.encoding.state_dim, self.encoding.action_dim);
        out.clear();
        for _ in 0..self.cfg.measurement_uniform {
            for (lo, hi) in self
                .cfg
                .measurement_low
                .iter()
                .zip(&self.cfg.measurement_high)
            {
                let u: f64 = rng.random();
                out.push(lo + (hi - lo) * u);
            }
        }
        let n = data.len();
        let mut idx = Vec::new();
        minibatch(n, self.cfg.measurement_data.min(n), rng, &mut idx);
        idx.truncate(self.cfg.measurement_data.min(n));
        for &i in &idx {
            out.extend_from_slice(&data.states[i * ds..(i + 1) * ds]);
            out.extend_from_slice(&data.actions[i * da..(i + 1) * da]);
        }
    }

    fn fit_impl(
        &mut self,
        data: &Transitions,
        base_delta: Option<&[f64]>,
        rng: &mut ChaCha8Rng,
    ) -> Result<FitSummary> {
        let t0 = Instant::now();
        let prep = prepare(&self.encoding, data, base_delta)?;
        let (n, d, dx) = (prep.n, self.encoding.state_dim, self.encoding.input_dim());
        let (ds, da) = (self.encoding.state_dim, self.encoding.action_dim);
        let cfg = self.cfg.clone();
        let mut net = FeatureNet::new(dx, &cfg.nlm, rng)?;
        let p = net.num_features();
        // Variational parameters [μ (D P), L_raw (D P P), log β (D)].
        let (o_l, o_b) = (d * p, d * p + d * p * p);
        let mut theta = vec![0.0; o_b + d];
        for j in 0..d {
            for k in 0..p {
                theta[o_l + j * p * p + k * p + k] = cfg.init_weight_std.ln();
            }
        }
        theta[o_b..]
            .iter_mut()
            .for_each(|v| *v = -cfg.nlm.init_noise_var.ln());
        let max_lb = -cfg.nlm.min_noise_var.ln();
        let mut adam_net = Adam::new(net.mlp.num_params(), cfg.nlm.lr);
        let mut adam_var = Adam::new(theta.len(), cfg.nlm.lr);
        let mut cache = Cache::default();
        let (mut phi, mut scratch, mut xb, mut yb, mut idx, mut xm_raw, mut xall) = (
            Vec::new(),
            Vec::new(),
            Vec::new(),
            Vec::new(),
            Vec::new(),
            Vec::new(),
            Vec::new(),
        );
        let mut grad = FsviGrad::default();
        let mut gnet = vec![0.0; net.mlp.num_params()];
        let mut gtheta = vec![0.0; theta.len()];
        let mut gphi = Vec::new();
        let mut xm = Vec::new();
        let mut objective = f64::NAN;
        let ysc = prep.y_scaler.clone();
        for _ in 0..cfg.nlm.iterations {
            minibatch(n, cfg.nlm.batch_size, rng, &mut idx);
            let nb = idx.len();
            gather(&prep.x, dx, &idx, &mut xb);
            gather(&prep.y, d, &idx, &mut yb);
            self.measurement_points(data, rng, &mut xm_raw);
            let m = xm_raw.len() / (ds + da);
            xm.clear();
            xm.resize(m * dx, 0.0);
            for a in 0..m {
                let row = &xm_raw[a * (ds + da)..(a + 1) * (ds + da)];
                self.encoding
                    .encode(&row[..ds], &row[ds..], &mut xm[a * dx..(a + 1) * dx]);
            }
            prep.x_scaler.apply(&mut xm);
            let mut priors = Vec::with_capacity(d);
            let at_m = self.prior.at_outputs(d, &xm_raw, m)?;
            check_len("prior outputs [d_s]", d, at_m.len())?;
            for (j, (mean, cov)) in at_m.into_iter().enumerate() {
                check_len("prior mean [M]", m, mean.len())?;
                let (mu_j, sd) = (ysc.mean[j], ysc.std[j]);
                let mean = mean.iter().map(|v| (v - mu_j) / sd).collect();
                let cov: Vec<f64> = cov.iter().map(|v| v / (sd * sd)).collect();
                priors.push(PriorAtM::new(mean, &cov, cfg.kl_jitter)?);
            }
            xall.clear();
            xall.extend_from_slice(&xb);
            xall.extend_from_slice(&xm);
            net.features(&xall, nb + m, &mut cache, &mut phi)?;
            let (phi_b, phi_m) = phi.split_at(nb * p);
            let elbo = fsvi_elbo(
                FsviBatch {
                    phi_b,
                    y_b: &yb,
                    n_total: n,
                    phi_m,
                    priors: &priors,
                },
                FsviParams {
                    mu: &theta[..o_l],
                    l_raw: &theta[o_l..o_b],
                    log_beta: &theta[o_b..],
                },
                p,
                cfg.kl_jitter,
                cfg.kl_weight,
                Some(&mut grad),
            )?;
            objective = -elbo / n as f64;
            if !objective.is_finite() {
                return Err(ModelError::Diverged {
                    model: "nlm-fsvi",
                    detail: format!("negative ELBO {objective}"),
                });
            }
            let s = -1.0 / n as f64;
            gphi.clear();
            gphi.extend(grad.phi_b.iter().chain(&grad.phi_m).map(|g| s * g));
            net.backward(&mut cache, &gphi, &mut scratch, &mut gnet)?;
            adam_net.step(&mut net.mlp.params, &gnet)?;
            for (dst, src) in gtheta
                .iter_mut()
                .zip(grad.mu.iter().chain(&grad.l_raw).chain(&grad.log_beta))
            {
                *dst = s * src;
            }
            adam_var.step(&mut theta, &gtheta)?;
            theta[o_b..].iter_mut().for_each(|v| *v = v.min(max_lb));
        }
        let mut factor = vec![0.0; d * p * p];
        for j in 0..d {
            let l = lower_from_raw(&theta[o_l + j * p * p..o_l + (j + 1) * p * p], p);
            for a in 0..p {
                for b in 0..p {
                    factor[j * p * p + a * p + b] = l[(a, b)];
                }
            }
        }
        self.fitted = Some(Fitted {
            pred: Arc::new(Predictor::new(
                self.encoding.clone(),
                prep.x_scaler,
                prep.y_scaler,
                net,
            )),
            post: Posterior {
                p,
                d,
                mean: theta[..o_l].to_vec(),
                factor,
            },
            log_beta: theta[o_b..].to_vec(),
            dim_cov: DimCov::Posterior,
        });
        Ok(FitSummary {
            objective,
            iterations: cfg.nlm.iterations,
            seconds: t0.elapsed().as_secs_f64(),
        })
    }
}

impl DynamicsModel for FsviNeuralLinear {
    fn name(&self) -> &'static str {
        "nlm-fsvi"
    }
    fn state_dim(&self) -> usize {
        self.encoding.state_dim
    }
    fn action_dim(&self) -> usize {
        self.encoding.action_dim
    }
    /// Re-initialises and fits; the objective is the negative ELBO per data point of the last
    /// step (a stochastic estimate: fresh measurement points every step).
    fn fit(&mut self, data: &Transitions, rng: &mut ChaCha8Rng) -> Result<FitSummary> {
        self.fit_impl(data, None, rng)
    }
    fn predict(
        &self,
        states: &[f64],
        actions: &[f64],
        mean: &mut [f64],
        cov: &mut [f64],
    ) -> Result<()> {
        self.fitted()?.predict(states, actions, mean, cov)
    }
    fn sample(&self, rng: &mut ChaCha8Rng) -> Result<BoxedStateModel> {
        Ok(Box::new(self.fitted()?.sample(rng)))
    }
    fn mean_model(&self) -> Result<BoxedStateModel> {
        Ok(Box::new(self.fitted()?.mean_sample()))
    }
    /// `Σ_j Tr{(C_j + β_j⁻¹ I)⁻¹ C_j}` with the variational posterior `C_j = Φ L_j L_jᵀ Φᵀ`.
    fn effective_dim(&self, data: &Transitions) -> Result<f64> {
        self.fitted()?.effective_dim(data)
    }
    fn state_json(&self) -> Result<serde_json::Value> {
        FsviNeuralLinear::state_json(self)
    }
    fn noise_var(&self) -> Vec<f64> {
        self.fitted
            .as_ref()
            .map(|f| f.noise_var())
            .unwrap_or_default()
    }
}
