//! Fitting: encode, subsample above `max_points`, standardise, one marginal-likelihood fit per
//! output, then the cached factor `K + σ² I = L Lᵀ` and `α = (K + σ² I)⁻¹ y`.

use std::time::Instant;

use gprl_gp::kernels::KernelSpec;
use gprl_gp::likelihood::LikelihoodSpec;
use gprl_gp::linalg::{Cholesky, Mat};
use gprl_gp::{ExactGp, ExactGpSpec};
use rand::RngCore;
use rand_chacha::ChaCha8Rng;

use super::config::invalid;
use super::config::GpDynamicsConfig;
use super::state::{check_data_dims, GpFit, OutputGp, Standardiser};
use crate::data::Transitions;
use crate::error::{ModelError, Result};
use crate::model::FitSummary;

pub(super) fn fit(
    cfg: &GpDynamicsConfig,
    data: &Transitions,
    rng: &mut ChaCha8Rng,
) -> Result<(GpFit, FitSummary)> {
    let start = Instant::now();
    cfg.validate()?;
    let enc = &cfg.encoding;
    check_data_dims(enc, data)?;
    data.validate()?;
    if data.is_empty() {
        return Err(invalid(
            "data",
            "0 transitions",
            "needs at least one transition",
        ));
    }
    let data = if data.len() > cfg.max_points {
        let mut idx = rand::seq::index::sample(rng, data.len(), cfg.max_points).into_vec();
        idx.sort_unstable();
        data.select(&idx)
    } else {
        data.clone()
    };
    let (m, d, ds) = (data.len(), enc.input_dim(), enc.state_dim);
    let mut x = enc.encode_batch(&data.states, &data.actions);
    let mut y = enc.deltas(&data);
    let x_scale = Standardiser::fit(&x, d);
    let y_scale = Standardiser::fit(&y, ds);
    x_scale.apply_rows(&mut x);
    y_scale.apply_rows(&mut y);
    let xm = Mat::from_fn(m, d, |i, j| x[i * d + j]);

    let mut outputs = Vec::with_capacity(ds);
    let mut summary = FitSummary::default();
    for o in 0..ds {
        let yo: Vec<f64> = (0..m).map(|i| y[i * ds + o]).collect();
        let mut spec = ExactGpSpec::scaled_se(d, cfg.init_noise);
        spec.kernel = KernelSpec::scaled_se(d, cfg.init_lengthscale, 1.0);
        let mut gp = ExactGp::from_spec(xm.as_ref(), &yo, &spec)?;
        let mut gcfg = cfg.gp_fit.clone();
        gcfg.seed = rng.next_u64();
        let report = gp.fit(&gcfg)?;
        if !report.objective.is_finite() {
            return Err(ModelError::Diverged {
                model: "gp",
                detail: format!(
                    "output {o}: negative log marginal likelihood {}",
                    report.objective
                ),
            });
        }
        summary.objective += report.objective;
        summary.iterations += report.iters;
        let (lengthscales, signal_var, noise_var) = se_hyperparameters(&gp.spec())?;
        outputs.push(output_gp(
            &x,
            m,
            d,
            yo,
            lengthscales,
            signal_var,
            noise_var,
        )?);
    }
    summary.seconds = start.elapsed().as_secs_f64();
    let fit = GpFit {
        x_scale,
        y_scale,
        m,
        dim: d,
        outputs,
        encoding: enc.clone(),
    };
    Ok((fit, summary))
}

/// `(ℓ, s², σ²)` of a `Scale(SquaredExponential)` spec with a Gaussian likelihood.
fn se_hyperparameters(spec: &ExactGpSpec) -> Result<(Vec<f64>, f64, f64)> {
    let LikelihoodSpec::Gaussian {
        variance: noise, ..
    } = spec.likelihood;
    match &spec.kernel {
        KernelSpec::Scale { variance, inner } => match inner.as_ref() {
            KernelSpec::SquaredExponential {
                lengthscales,
                variance: inner_var,
            } => Ok((
                lengthscales.clone(),
                variance * inner_var.unwrap_or(1.0),
                noise,
            )),
            _ => Err(invalid("kernel", "not squared exponential", "internal")),
        },
        _ => Err(invalid("kernel", "not Scale(SE)", "internal")),
    }
}

/// The cached posterior pieces of one output GP on standardised inputs `x` (`[M, D]`).
pub(super) fn output_gp(
    x: &[f64],
    m: usize,
    d: usize,
    y: Vec<f64>,
    lengthscales: Vec<f64>,
    signal_var: f64,
    noise_var: f64,
) -> Result<OutputGp> {
    let mut xl = x.to_vec();
    for row in xl.chunks_exact_mut(d) {
        for (v, l) in row.iter_mut().zip(&lengthscales) {
            *v /= l;
        }
    }
    output_gp_scaled(xl, m, d, y, lengthscales, signal_var, noise_var)
}

/// As [`output_gp`] from inputs already divided by the lengthscales (`xl`, `[M, D]`): the
/// factorisation and `α` of a model file's stored output, bit for bit the fitted ones.
pub(super) fn output_gp_scaled(
    xl: Vec<f64>,
    m: usize,
    d: usize,
    y: Vec<f64>,
    lengthscales: Vec<f64>,
    signal_var: f64,
    noise_var: f64,
) -> Result<OutputGp> {
    let mut k = Mat::from_fn(m, m, |i, j| {
        se(&xl[i * d..(i + 1) * d], &xl[j * d..(j + 1) * d], signal_var)
    });
    for i in 0..m {
        k[(i, i)] += noise_var;
    }
    let chol = Cholesky::factor(k.as_ref()).map_err(|_| ModelError::NotPositiveDefinite {
        what: "GP dynamics K + σ² I",
        jitter: gprl_gp::linalg::JITTER_LADDER
            .last()
            .copied()
            .unwrap_or(0.0),
    })?;
    let alpha = chol.solve_vec(&y);
    Ok(OutputGp {
        lengthscales,
        signal_var,
        noise_var,
        xl,
        y,
        alpha,
        chol,
    })
}

/// `s² exp(−½ ‖a − b‖²)` for inputs already divided by the lengthscales.
#[inline]
pub(crate) fn se(a: &[f64], b: &[f64], signal_var: f64) -> f64 {
    let mut r2 = 0.0;
    for (p, q) in a.iter().zip(b) {
        let t = p - q;
        r2 += t * t;
    }
    signal_var * (-0.5 * r2).exp()
}
