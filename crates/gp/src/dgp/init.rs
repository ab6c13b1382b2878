//! Construction: a deep GP initialised from data (Salimbeni & Deisenroth 2017, section 3:
//! identity / PCA mean functions, almost deterministic hidden layers) or from explicit units.

use faer::{Mat, MatRef, Side};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::{DeepGp, DeepGpConfig, Pass};
use crate::error::{check_dim, check_finite, GpError, Result};
use crate::kernels::KernelSpec;
use crate::likelihood::Gaussian;
use crate::mean::MeanSpec;
use crate::svgp::{init_inducing, SvgpUnit, UnitGrad};

/// PCA / identity projection `W [d_in, d_out]` (Salimbeni & Deisenroth's initialisation): identity
/// when `d_in == d_out`, the top right singular vectors of `x` when narrowing, `[I; 0]` when widening.
fn projection(x: MatRef<'_, f64>, d_out: usize) -> Result<Mat<f64>> {
    let d_in = x.ncols();
    if d_in <= d_out {
        return Ok(Mat::from_fn(
            d_in,
            d_out,
            |i, j| if i == j { 1.0 } else { 0.0 },
        ));
    }
    let xtx = crate::linalg::mm_tn(x, x);
    let evd = xtx
        .self_adjoint_eigen(Side::Lower)
        .map_err(|e| GpError::InvalidConfig {
            what: format!("PCA initialisation failed: {e:?}"),
        })?;
    let u = evd.U();
    // eigenvalues ascending: take the last d_out columns, largest first
    Ok(Mat::from_fn(d_in, d_out, |i, j| u[(i, d_in - 1 - j)]))
}

impl DeepGp {
    /// A deep GP initialised from training data (see the module docs for the scheme).
    pub fn new(config: &DeepGpConfig, x: MatRef<'_, f64>, y: &[f64]) -> Result<Self> {
        config.validate()?;
        check_dim("DeepGp::new", "len(y) vs rows of x", x.nrows(), y.len())?;
        config.check_size(x.nrows(), x.ncols())?;
        if x.nrows() == 0 || x.ncols() == 0 {
            return Err(GpError::InvalidConfig {
                what: "training data is empty".into(),
            });
        }
        check_finite(
            "training inputs",
            (0..x.ncols()).flat_map(|d| (0..x.nrows()).map(move |i| x[(i, d)])),
        )?;
        check_finite("training targets", y.iter().copied())?;
        let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
        let m = config.num_inducing;
        // data propagated through the mean projections (at most 5000 rows)
        let rows = x.nrows().min(5000);
        let mut xl = x.subrows(0, rows).to_owned();
        let mut z = init_inducing(x, m, config.inducing_init, &mut rng);
        let mut layers = Vec::with_capacity(config.num_layers);
        let ybar = y.iter().sum::<f64>() / y.len() as f64;
        for l in 0..config.num_layers {
            let d_in = xl.ncols();
            let last = l + 1 == config.num_layers;
            let d_out = if last { 1 } else { config.hidden_units };
            let variance = if last {
                config
                    .output_kernel_variance
                    .unwrap_or(config.kernel_variance)
            } else {
                config.kernel_variance
            };
            let kernel = KernelSpec::scaled_se(d_in, config.lengthscale, variance).build()?;
            let mut units = Vec::with_capacity(d_out);
            if last {
                let unit = SvgpUnit::new(
                    kernel,
                    z.clone(),
                    MeanSpec::Constant { value: ybar }.build()?,
                    config.jitter,
                )?;
                units.push(unit);
            } else {
                let w = projection(xl.as_ref(), d_out)?;
                for j in 0..d_out {
                    let weights: Vec<f64> = (0..d_in).map(|i| w[(i, j)]).collect();
                    let q_sqrt = Mat::from_fn(m, m, |i, k| {
                        if i == k {
                            config.hidden_q_sqrt_init
                        } else {
                            0.0
                        }
                    });
                    let unit = SvgpUnit::new(
                        kernel.clone(),
                        z.clone(),
                        MeanSpec::Linear { weights, bias: 0.0 }.build()?,
                        config.jitter,
                    )?
                    .with_variational(&vec![0.0; m], q_sqrt.as_ref())?;
                    units.push(unit);
                }
                xl = crate::linalg::mm(xl.as_ref(), w.as_ref());
                z = crate::linalg::mm(z.as_ref(), w.as_ref());
            }
            layers.push(units);
        }
        let mut likelihood = Gaussian::new(config.init_noise)?;
        likelihood.set_trainable(config.learn_noise);
        Self::from_layers(config, layers, likelihood)
    }

    /// A deep GP from explicit units ([`SvgpUnit::new`], layer by layer; the last layer must
    /// have one unit and each layer's input dimension must equal the previous layer's unit
    /// count); `config` is checked by [`DeepGpConfig::validate`].
    pub fn from_layers(
        config: &DeepGpConfig,
        layers: Vec<Vec<SvgpUnit>>,
        likelihood: Gaussian,
    ) -> Result<Self> {
        config.validate()?;
        if layers.is_empty() || layers.last().is_none_or(|l| l.len() != 1) {
            return Err(GpError::InvalidConfig {
                what: "a deep GP needs layers and a single-unit last layer".into(),
            });
        }
        for (l, units) in layers.iter().enumerate() {
            if units.is_empty() {
                return Err(GpError::InvalidConfig {
                    what: format!("layer {l} has no units"),
                });
            }
            let d_in = units[0].input_dim();
            for u in units {
                u.validate()?;
                check_dim(
                    "DeepGp::from_layers",
                    "unit input dimension within a layer",
                    d_in,
                    u.input_dim(),
                )?;
            }
            if l > 0 {
                check_dim(
                    "DeepGp::from_layers",
                    "input dimension vs previous layer's units",
                    layers[l - 1].len(),
                    d_in,
                )?;
            }
        }
        let grads = layers
            .iter()
            .map(|units| units.iter().map(UnitGrad::zeros_like).collect())
            .collect();
        Ok(DeepGp {
            layers,
            likelihood,
            config: config.clone(),
            adam: None,
            grads,
            pass: Pass::default(),
            rng: ChaCha8Rng::seed_from_u64(config.seed.wrapping_add(0xd9)),
            version: 0,
        })
    }
}
