//! PILCO-style Gaussian-process dynamics: one exact GP per output dimension on state
//! differences, with posterior function samples by random Fourier features and the pathwise
//! (decoupled) update.
//!
//! - **Model** (Deisenroth & Rasmussen 2011, "PILCO: A model-based and data-efficient approach to
//!   policy search", ICML; Deisenroth, Fox & Rasmussen 2015, TPAMI): independent GPs
//!   `Δ_o = s'_o − s_o ~ GP(0, k_o)`, `o = 1…d_s`, on the encoded inputs
//!   `x = [non-angle states, sin θ, cos θ, a]` ([`crate::data::Encoding`]), each with a scaled
//!   squared-exponential ARD kernel `k_o(x, x') = s_o² exp(−½ Σ_d (x_d − x'_d)² / ℓ_{o,d}²)` and
//!   Gaussian noise `σ_o²`. Inputs and targets are standardised (per column) inside the model.
//!   Hyperparameters maximise the log marginal likelihood (gprl-gp's
//!   [`gprl_gp::ExactGp::fit`], L-BFGS).
//! - **Large data**: above [`GpDynamicsConfig::max_points`] transitions the GPs are fitted on a
//!   uniformly random subset of that size (subset of data; Rasmussen & Williams 2006, §8.3.3).
//! - **Predict**: per output the GP predictive mean and variance of `y` (noise included); the
//!   covariance across outputs is diagonal, as in PILCO. `s' = s + Δ` (angle entries are not
//!   re-wrapped).
//! - **Posterior function samples** (Wilson, Borovitskiy, Terenin, Mostowsky & Deisenroth 2020,
//!   "Efficiently sampling functions from Gaussian process posteriors", ICML, eq. 13, the
//!   "decoupled" sampler): a prior draw by random Fourier features (Rahimi & Recht 2007),
//!   `f̃(x) = Σ_i w_i φ_i(x)`, `φ_i(x) = √(2 s²/F) cos(ω_iᵀ (x/ℓ) + b_i)`, `ω_i ~ N(0, I)`,
//!   `b_i ~ U(0, 2π)`, `w_i ~ N(0, 1)`, plus the exact pathwise update
//!   `f(x) = f̃(x) + Σ_j v_j k(x, x_j)`, `v = (K + σ² I)⁻¹ (y − f̃(X) − ε)`, `ε ~ N(0, σ² I)`.
//!   One sample is one deterministic function (the same input always gives the same output),
//!   so rollouts on it are consistent. Each sample draws its own features, so its mean and
//!   variance at any point equal the exact posterior's in expectation over samples (the RFF
//!   kernel is unbiased), whatever `F`.
//! - **Effective dimension**: `d̃ = Σ_o Tr{(K_o + σ_o² I)⁻¹ K_o}` with the fitted *prior* kernel
//!   `K_o` on the (standardised) inputs of the data given (an `O(N³)` dense computation).
//!
//! The mean model and the samples share the fitted state through an [`Arc`], predict batches
//! row by row without allocating (a per-thread scratch buffer holds the encoded input), and
//! cost `O(d_s (N + F) D)` per row.

mod config;
mod file;
mod fit;
mod predict;
mod sample;
mod state;

use std::sync::Arc;

use rand_chacha::ChaCha8Rng;

pub(crate) use config::invalid as config_invalid;
pub use config::GpDynamicsConfig;
pub(crate) use state::{
    check_data_dims, check_predict_args, check_state_model_args, GpFit, Standardiser,
};

use crate::data::Transitions;
use crate::error::{ModelError, Result};
use crate::model::{BoxedStateModel, DynamicsModel, FitSummary};

/// PILCO-style GP dynamics model; see the module docs.
#[derive(Clone, Debug)]
pub struct GpDynamics {
    config: GpDynamicsConfig,
    fitted: Option<Arc<GpFit>>,
}

impl GpDynamics {
    /// An unfitted model; errors if `config` is invalid ([`GpDynamicsConfig::validate`]).
    pub fn new(config: GpDynamicsConfig) -> Result<Self> {
        config.validate()?;
        Ok(Self {
            config,
            fitted: None,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &GpDynamicsConfig {
        &self.config
    }

    /// Whether [`DynamicsModel::fit`] has succeeded.
    pub fn is_fitted(&self) -> bool {
        self.fitted.is_some()
    }

    /// Number of training points the GPs hold (at most `max_points`; 0 before a fit).
    pub fn n_train(&self) -> usize {
        self.fitted.as_ref().map_or(0, |f| f.m)
    }

    /// Fitted hyperparameters of output `o` in standardised units:
    /// `(lengthscales, kernel variance, noise variance)`; `None` before a fit or for `o ≥ d_s`.
    pub fn hyperparameters(&self, o: usize) -> Option<(Vec<f64>, f64, f64)> {
        let g = self.fitted.as_ref()?.outputs.get(o)?;
        Some((g.lengthscales.clone(), g.signal_var, g.noise_var))
    }

    fn fitted(&self) -> Result<&Arc<GpFit>> {
        self.fitted
            .as_ref()
            .ok_or(ModelError::NotFitted { model: "gp" })
    }
}

impl DynamicsModel for GpDynamics {
    fn name(&self) -> &'static str {
        "gp"
    }

    fn state_dim(&self) -> usize {
        self.config.encoding.state_dim
    }

    fn action_dim(&self) -> usize {
        self.config.encoding.action_dim
    }

    fn fit(&mut self, data: &Transitions, rng: &mut ChaCha8Rng) -> Result<FitSummary> {
        let (fit, summary) = fit::fit(&self.config, data, rng)?;
        self.fitted = Some(Arc::new(fit));
        Ok(summary)
    }

    fn predict(
        &self,
        states: &[f64],
        actions: &[f64],
        mean: &mut [f64],
        cov: &mut [f64],
    ) -> Result<()> {
        let f = self.fitted()?;
        check_predict_args(&f.encoding, states, actions, mean, cov)?;
        predict::predict(f, states, actions, mean, cov)
    }

    fn sample(&self, rng: &mut ChaCha8Rng) -> Result<BoxedStateModel> {
        let f = self.fitted()?;
        Ok(Box::new(sample::GpFunction::sample(
            f,
            self.config.num_features,
            rng,
        )))
    }

    fn mean_model(&self) -> Result<BoxedStateModel> {
        Ok(Box::new(sample::GpFunction::mean(self.fitted()?)))
    }

    fn effective_dim(&self, data: &Transitions) -> Result<f64> {
        let f = self.fitted()?;
        check_data_dims(&f.encoding, data)?;
        data.validate()?;
        predict::effective_dim(f, data)
    }

    fn state_json(&self) -> Result<serde_json::Value> {
        GpDynamics::state_json(self)
    }
    fn noise_var(&self) -> Vec<f64> {
        match &self.fitted {
            None => vec![0.0; self.state_dim()],
            Some(f) => f
                .outputs
                .iter()
                .zip(&f.y_scale.std)
                .map(|(g, s)| g.noise_var * s * s)
                .collect(),
        }
    }
}

#[cfg(test)]
mod tests {
    use gprl_gp::kernels::KernelSpec;
    use gprl_gp::likelihood::{Gaussian, LikelihoodSpec};
    use gprl_gp::linalg::Mat;
    use gprl_gp::mean::MeanSpec;
    use gprl_gp::{ExactGp, ExactGpSpec, GpModel};
    use rand::{Rng, SeedableRng};

    use super::*;
    use crate::data::Encoding;

    /// The model's own posterior (SE kernel evaluated from the fitted hyperparameters, its
    /// factor and `α`) equals gprl-gp's `ExactGp::predict_f` with the same parts and data.
    #[test]
    fn predictions_equal_gprl_gp_exact_posterior() {
        let enc = Encoding::new(2, 1, &[0]).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let mut data = Transitions::new(2, 1);
        for _ in 0..40 {
            let (th, om, u) = (
                rng.random_range(-3.0..3.0),
                rng.random_range(-2.0..2.0),
                rng.random_range(-1.0..1.0),
            );
            let om2: f64 = om + 0.05 * (-9.81 * f64::sin(th) + u);
            data.push(&[th, om], &[u], &[th + 0.05 * om2, om2]).unwrap();
        }
        let mut cfg = GpDynamicsConfig::new(enc.clone());
        cfg.gp_fit.iters = 30;
        let mut gp = GpDynamics::new(cfg).unwrap();
        gp.fit(&data, &mut rng).unwrap();
        let f = gp.fitted().unwrap().clone();
        let (n, d) = (data.len(), enc.input_dim());
        let mut x = enc.encode_batch(&data.states, &data.actions);
        f.x_scale.apply_rows(&mut x);
        let mut y = enc.deltas(&data);
        f.y_scale.apply_rows(&mut y);
        let (ts, ta) = ([0.3, -0.5, 2.0, 1.0], [0.2, -0.7]);
        let (mut mean, mut cov) = ([0.0; 4], [0.0; 8]);
        gp.predict(&ts, &ta, &mut mean, &mut cov).unwrap();
        let mut xs = enc.encode_batch(&ts, &ta);
        f.x_scale.apply_rows(&mut xs);
        for (o, g) in f.outputs.iter().enumerate() {
            let spec = ExactGpSpec {
                kernel: KernelSpec::Scale {
                    variance: g.signal_var,
                    inner: Box::new(KernelSpec::SquaredExponential {
                        lengthscales: g.lengthscales.clone(),
                        variance: None,
                    }),
                },
                mean: MeanSpec::Zero,
                likelihood: LikelihoodSpec::Gaussian {
                    variance: g.noise_var,
                    lower_bound: Gaussian::DEFAULT_LOWER_BOUND,
                    trainable: true,
                },
            };
            let yo: Vec<f64> = (0..n).map(|i| y[i * 2 + o]).collect();
            let xm = Mat::from_fn(n, d, |i, j| x[i * d + j]);
            let exact = ExactGp::from_spec(xm.as_ref(), &yo, &spec).unwrap();
            let p = exact
                .predict_f(Mat::from_fn(2, d, |i, j| xs[i * d + j]).as_ref())
                .unwrap();
            let (ym, ysd) = (f.y_scale.mean[o], f.y_scale.std[o]);
            for c in 0..2 {
                let mu = (mean[c * 2 + o] - ts[c * 2 + o] - ym) / ysd;
                let var_f = cov[c * 4 + o * 2 + o] / (ysd * ysd) - g.noise_var;
                assert!((mu - p.mean[c]).abs() < 1e-8, "{mu} vs {}", p.mean[c]);
                assert!((var_f - p.var[c]).abs() < 1e-8, "{var_f} vs {}", p.var[c]);
            }
        }
    }
}
