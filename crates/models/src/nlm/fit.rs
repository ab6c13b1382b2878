//! [`NeuralLinear`]: type-II maximum likelihood of the feature network and `α`, `β` (Adam on the
//! exact log marginal likelihood, gradients backpropagated through the [`gprl_nn::Mlp`]), then
//! the closed-form weight posterior; the [`DynamicsModel`] implementation and the residual hooks.

use std::sync::Arc;
use std::time::Instant;

use gprl_nn::{Adam, Cache};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::config::NlmConfig;
use super::features::{FeatureNet, Scaler};
use super::objective::{
    effective_dim_factor, gram, log_marginal_likelihood, posterior, prior_effective_dim, MllGrad,
    Posterior,
};
use super::predict::{delta_moments, Predictor};
use super::sample::NlmSample;
use crate::data::{check_finite, check_len, Encoding, Transitions};
use crate::error::{ModelError, Result};
use crate::model::{BoxedStateModel, DynamicsModel, FitSummary};

/// Which covariance `C` the effective dimension uses.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum DimCov {
    /// The prior `C_j = α_j⁻¹ ΦΦᵀ` (the NLM's choice; `log α` per entry, one or `d_s`).
    Prior(Vec<f64>),
    /// The (variational) posterior `C_j = Φ Σ_j Φᵀ` (FSVI, which has no weight prior).
    Posterior,
}

/// A fitted last-layer model: feature map, weight posterior, noise.
#[derive(Clone, Debug)]
pub(crate) struct Fitted {
    pub(crate) pred: Arc<Predictor>,
    pub(crate) post: Posterior,
    /// `log β_j` (standardised units).
    pub(crate) log_beta: Vec<f64>,
    pub(crate) dim_cov: DimCov,
}

impl Fitted {
    fn state_dim(&self) -> usize {
        self.pred.encoding.state_dim
    }

    pub(crate) fn predict_delta(
        &self,
        states: &[f64],
        actions: &[f64],
        mean: &mut [f64],
        var: &mut [f64],
    ) -> Result<()> {
        let k = self.pred.check_batch(states, actions)?;
        let ds = self.state_dim();
        check_len("mean [K, d_s]", k * ds, mean.len())?;
        check_len("var [K, d_s]", k * ds, var.len())?;
        self.pred.with_features(states, actions, |_, phi, u| {
            delta_moments(&self.pred, &self.post, phi, u, mean, var)
        })
    }

    pub(crate) fn predict(
        &self,
        states: &[f64],
        actions: &[f64],
        mean: &mut [f64],
        cov: &mut [f64],
    ) -> Result<()> {
        let k = self.pred.check_batch(states, actions)?;
        let ds = self.state_dim();
        check_len("mean [K, d_s]", k * ds, mean.len())?;
        check_len("cov [K, d_s, d_s]", k * ds * ds, cov.len())?;
        let noise = self.noise_var();
        let mut var = vec![0.0; k * ds];
        self.predict_delta(states, actions, mean, &mut var)?;
        cov.iter_mut().for_each(|c| *c = 0.0);
        for (block, v) in cov.chunks_exact_mut(ds * ds).zip(var.chunks_exact(ds)) {
            for j in 0..ds {
                block[j * ds + j] = v[j] + noise[j];
            }
        }
        for (m, s) in mean.iter_mut().zip(states) {
            *m += s;
        }
        Ok(())
    }

    pub(crate) fn noise_var(&self) -> Vec<f64> {
        let sd = &self.pred.y_scaler.std;
        self.log_beta
            .iter()
            .zip(sd)
            .map(|(lb, s)| s * s * (-lb).exp())
            .collect()
    }

    pub(crate) fn effective_dim(&self, data: &Transitions) -> Result<f64> {
        data.validate()?;
        check_len("data state_dim", self.state_dim(), data.state_dim)?;
        check_len(
            "data action_dim",
            self.pred.encoding.action_dim,
            data.action_dim,
        )?;
        let n = data.len();
        if n == 0 {
            return Ok(0.0);
        }
        let p = self.post.p;
        let phi = self.pred.features_vec(&data.states, &data.actions)?;
        let g = gram(&phi, n, p);
        match &self.dim_cov {
            DimCov::Prior(log_alpha) => prior_effective_dim(&g, log_alpha, &self.log_beta),
            DimCov::Posterior => {
                let mut total = 0.0;
                for (j, lb) in self.log_beta.iter().enumerate() {
                    total += effective_dim_factor(&g, self.post.factor_of(j), (-lb).exp())?;
                }
                Ok(total)
            }
        }
    }

    pub(crate) fn sample(&self, rng: &mut ChaCha8Rng) -> NlmSample {
        NlmSample::draw(self.pred.clone(), &self.post, rng)
    }

    pub(crate) fn mean_sample(&self) -> NlmSample {
        NlmSample::mean(self.pred.clone(), &self.post)
    }
}

/// Standardised inputs and targets of a data set, with the scalers.
pub(crate) struct Prepared {
    pub(crate) x: Vec<f64>,
    pub(crate) y: Vec<f64>,
    pub(crate) n: usize,
    pub(crate) x_scaler: Scaler,
    pub(crate) y_scaler: Scaler,
}

pub(crate) fn prepare(
    encoding: &Encoding,
    data: &Transitions,
    base_delta: Option<&[f64]>,
) -> Result<Prepared> {
    data.validate()?;
    check_len("data state_dim", encoding.state_dim, data.state_dim)?;
    check_len("data action_dim", encoding.action_dim, data.action_dim)?;
    let n = data.len();
    if n == 0 {
        return Err(ModelError::InvalidConfig {
            field: "data",
            value: "0 transitions".into(),
            reason: "fit needs at least one transition",
        });
    }
    let mut y = encoding.deltas(data);
    if let Some(b) = base_delta {
        check_len("base_delta [N, d_s]", y.len(), b.len())?;
        check_finite("base_delta", b)?;
        y.iter_mut().zip(b).for_each(|(t, b)| *t -= b);
    }
    let mut x = encoding.encode_batch(&data.states, &data.actions);
    let x_scaler = Scaler::fit(&x, encoding.input_dim());
    x_scaler.apply(&mut x);
    let y_scaler = Scaler::fit(&y, encoding.state_dim);
    y_scaler.apply(&mut y);
    Ok(Prepared {
        x,
        y,
        n,
        x_scaler,
        y_scaler,
    })
}

/// Indices of a minibatch of `b` of `n` rows (without replacement), or all rows.
pub(crate) fn minibatch(n: usize, b: usize, rng: &mut ChaCha8Rng, idx: &mut Vec<usize>) {
    idx.clear();
    idx.extend(0..n);
    if b == 0 || b >= n {
        return;
    }
    for i in 0..b {
        let k = rng.random_range(i..n);
        idx.swap(i, k);
    }
    idx.truncate(b);
}

pub(crate) fn gather(src: &[f64], width: usize, idx: &[usize], dst: &mut Vec<f64>) {
    dst.clear();
    for &i in idx {
        dst.extend_from_slice(&src[i * width..(i + 1) * width]);
    }
}

/// Neural linear model (Bayesian last layer) of the state difference: features
/// `φ_ϑ(x) = [MLP_ϑ(x), 1]` of the encoded, standardised input, and per output `j`
/// `Δ_j = w_jᵀ φ(x) + ε`, `w_j ~ N(0, α_j⁻¹ I)`, `ε ~ N(0, β_j⁻¹)` (standardised units).
/// `ϑ`, `log α`, `log β` maximise the exact log marginal likelihood; the weights get their
/// closed-form posterior. See the [module docs](super) and `docs/design/nlm.md`.
#[derive(Clone, Debug)]
pub struct NeuralLinear {
    encoding: Encoding,
    cfg: NlmConfig,
    fitted: Option<Fitted>,
}

impl NeuralLinear {
    /// An unfitted model for inputs encoded by `encoding`; `Err` on an invalid config.
    pub fn new(encoding: Encoding, cfg: NlmConfig) -> Result<Self> {
        cfg.validate()?;
        Ok(Self {
            encoding,
            cfg,
            fitted: None,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &NlmConfig {
        &self.cfg
    }

    /// The encoding.
    pub fn encoding(&self) -> &Encoding {
        &self.encoding
    }

    /// Whether [`fit`](DynamicsModel::fit) (or [`fit_residual`](Self::fit_residual)) has run.
    pub fn is_fitted(&self) -> bool {
        self.fitted.is_some()
    }

    /// The fitted state, if any (for the model file).
    pub(crate) fn fitted_state(&self) -> Option<&Fitted> {
        self.fitted.as_ref()
    }

    /// Replace the fitted state (the model file's restore).
    pub(crate) fn set_fitted(&mut self, fitted: Option<Fitted>) {
        self.fitted = fitted;
    }

    fn fitted(&self) -> Result<&Fitted> {
        self.fitted
            .as_ref()
            .ok_or(ModelError::NotFitted { model: "nlm" })
    }

    /// `log α` (one entry if shared, else `d_s`) and `log β` (`d_s`), standardised units.
    pub fn log_alpha_beta(&self) -> Result<(Vec<f64>, Vec<f64>)> {
        let f = self.fitted()?;
        match &f.dim_cov {
            DimCov::Prior(a) => Ok((a.clone(), f.log_beta.clone())),
            DimCov::Posterior => Ok((Vec::new(), f.log_beta.clone())),
        }
    }

    /// The features `φ(x)` (`[K, P]`) of the encoded, standardised inputs of a raw batch
    /// (`states [K, d_s]`, `actions [K, d_a]`): the design matrix of the last layer.
    pub fn features(&self, states: &[f64], actions: &[f64]) -> Result<Vec<f64>> {
        self.fitted()?.pred.features_vec(states, actions)
    }

    /// The target scaler's standard deviation per output (`Δ_j = m_j + s_j · (standardised
    /// Δ_j)`), so that `s_j φ` are the features in original units.
    pub fn target_std(&self) -> Result<Vec<f64>> {
        Ok(self.fitted()?.pred.target_scaler().std.clone())
    }

    /// The weight posterior (standardised units).
    pub fn posterior(&self) -> Result<&Posterior> {
        Ok(&self.fitted()?.post)
    }

    /// Residual fit: fit the NLM to `Δ − base_delta`, what a base model (e.g. SIM2GP's mean)
    /// misses. `base_delta` is `[N, d_s]`, the base model's predicted `Δ` at the rows of `data`
    /// (angle entries in the same wrapped convention as [`Encoding::delta`]). Afterwards
    /// [`predict_delta`](Self::predict_delta) and [`sample_delta`](Self::sample_delta) give the
    /// residual; the [`DynamicsModel`] methods then predict `s + residual`, which is meaningful
    /// only inside the residual model that adds the base back.
    pub fn fit_residual(
        &mut self,
        data: &Transitions,
        base_delta: &[f64],
        rng: &mut ChaCha8Rng,
    ) -> Result<FitSummary> {
        self.fit_impl(data, Some(base_delta), rng)
    }

    /// The NLM's `Δ` mean (`[K, d_s]`) and epistemic variance `φᵀ Σ_j φ` (`[K, d_s]`,
    /// aleatoric noise **not** included: see [`DynamicsModel::noise_var`]) at `states`
    /// (`[K, d_s]`), `actions` (`[K, d_a]`), in original units.
    pub fn predict_delta(
        &self,
        states: &[f64],
        actions: &[f64],
        mean: &mut [f64],
        var: &mut [f64],
    ) -> Result<()> {
        self.fitted()?.predict_delta(states, actions, mean, var)
    }

    /// One posterior draw of the last-layer weights as a `Δ` function ([`NlmSample::delta`]).
    pub fn sample_delta(&self, rng: &mut ChaCha8Rng) -> Result<NlmSample> {
        Ok(self.fitted()?.sample(rng))
    }

    /// The posterior-mean `Δ` function.
    pub fn mean_delta(&self) -> Result<NlmSample> {
        Ok(self.fitted()?.mean_sample())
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
        let cfg = &self.cfg;
        let net = FeatureNet::new(dx, cfg, rng)?;
        let p = net.num_features();
        let na = if cfg.shared_alpha { 1 } else { d };
        let mut log_alpha = vec![-cfg.init_prior_var.ln(); na];
        let mut log_beta = vec![-cfg.init_noise_var.ln(); d];
        let max_la = -cfg.min_prior_var.ln();
        let max_lb = -cfg.min_noise_var.ln();
        let mut net = net;
        let mut adam_net = Adam::new(net.mlp.num_params(), cfg.lr);
        let mut adam_hyp = Adam::new(na + d, cfg.lr);
        let mut cache = Cache::default();
        let (mut phi, mut scratch, mut xb, mut yb, mut idx) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let mut grad = MllGrad::default();
        let mut gnet = vec![0.0; net.mlp.num_params()];
        let mut hyp = vec![0.0; na + d];
        let mut ghyp = vec![0.0; na + d];
        let mut last = f64::NAN;
        for _ in 0..cfg.iterations {
            minibatch(n, cfg.batch_size, rng, &mut idx);
            let nb = idx.len();
            gather(&prep.x, dx, &idx, &mut xb);
            gather(&prep.y, d, &idx, &mut yb);
            net.features(&xb, nb, &mut cache, &mut phi)?;
            let lml = log_marginal_likelihood(
                &phi,
                nb,
                p,
                &yb,
                d,
                &log_alpha,
                &log_beta,
                Some(&mut grad),
            )?;
            let loss = -lml / nb as f64;
            if !loss.is_finite() {
                return Err(ModelError::Diverged {
                    model: "nlm",
                    detail: format!("negative log marginal likelihood {loss}"),
                });
            }
            last = loss;
            let scale = -1.0 / nb as f64;
            grad.phi.iter_mut().for_each(|g| *g *= scale);
            net.backward(&mut cache, &grad.phi, &mut scratch, &mut gnet)?;
            adam_net.step(&mut net.mlp.params, &gnet)?;
            hyp[..na].copy_from_slice(&log_alpha);
            hyp[na..].copy_from_slice(&log_beta);
            for (g, v) in ghyp
                .iter_mut()
                .zip(grad.log_alpha.iter().chain(&grad.log_beta))
            {
                *g = scale * v;
            }
            adam_hyp.step(&mut hyp, &ghyp)?;
            for (a, h) in log_alpha.iter_mut().zip(&hyp[..na]) {
                *a = h.min(max_la);
            }
            for (b, h) in log_beta.iter_mut().zip(&hyp[na..]) {
                *b = h.min(max_lb);
            }
        }
        net.features(&prep.x, n, &mut cache, &mut phi)?;
        let lml = log_marginal_likelihood(&phi, n, p, &prep.y, d, &log_alpha, &log_beta, None)?;
        let post = posterior(&phi, n, p, &prep.y, d, &log_alpha, &log_beta)?;
        let objective = -lml / n as f64;
        if !objective.is_finite() {
            return Err(ModelError::Diverged {
                model: "nlm",
                detail: format!("final objective {objective} (last step {last})"),
            });
        }
        self.fitted = Some(Fitted {
            pred: Arc::new(Predictor::new(
                self.encoding.clone(),
                prep.x_scaler,
                prep.y_scaler,
                net,
            )),
            post,
            log_beta,
            dim_cov: DimCov::Prior(log_alpha),
        });
        Ok(FitSummary {
            objective,
            iterations: cfg.iterations,
            seconds: t0.elapsed().as_secs_f64(),
        })
    }
}

impl DynamicsModel for NeuralLinear {
    fn name(&self) -> &'static str {
        "nlm"
    }
    fn state_dim(&self) -> usize {
        self.encoding.state_dim
    }
    fn action_dim(&self) -> usize {
        self.encoding.action_dim
    }
    /// Re-initialises the network from `rng` and fits all of `data` (no warm start, so the same
    /// seed and data give the same model). The objective is the negative log marginal
    /// likelihood per data point (standardised targets) at the final parameters.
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
    /// `Σ_j Tr{(C_j + β_j⁻¹ I)⁻¹ C_j}` with the **prior** `C_j = α_j⁻¹ Φ Φᵀ` on the inputs of
    /// `data` (standardised units, computed as `Σ_j (P − α_j Tr A_j⁻¹)`); `≤ d_s P`.
    fn effective_dim(&self, data: &Transitions) -> Result<f64> {
        self.fitted()?.effective_dim(data)
    }
    fn state_json(&self) -> Result<serde_json::Value> {
        NeuralLinear::state_json(self)
    }
    fn noise_var(&self) -> Vec<f64> {
        self.fitted
            .as_ref()
            .map(|f| f.noise_var())
            .unwrap_or_default()
    }
}
