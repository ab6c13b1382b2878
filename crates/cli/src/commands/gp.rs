//! `gprl gp fit | predict | step-function`: the GP library on CSV data, and the thesis's
//! step-function experiment (appendix B.5 of the GP value-RL document).

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use clap::{Subcommand, ValueEnum};
use faer::Mat;
use gprl_gp::dgp::{DeepGp, DeepGpConfig};
use gprl_gp::exact::{ExactGp, ExactGpConfig, ExactGpSpec, OptimizerKind};
use gprl_gp::io::{load_model_with_metadata, save_model, ModelMetadata, SavedModel};
use gprl_gp::model::{FitReport, GpModel};
use gprl_gp::svgp::{Svgp, SvgpConfig};
use serde::{Deserialize, Serialize};

use crate::data::Table;
use crate::output::{refuse_existing_file, write_new_file, Out};

/// Which model `gp fit` trains.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ModelKind {
    /// Exact GP, hyperparameters by maximising the log marginal likelihood.
    Exact,
    /// Sparse variational GP (Hensman et al. 2015), Adam on the ELBO.
    Svgp,
    /// Deep GP (Salimbeni & Deisenroth 2017), doubly stochastic ELBO.
    Dgp,
}

/// GP commands.
#[derive(Subcommand, Debug)]
pub enum GpCommand {
    /// Fit a GP to a CSV file (header row; numeric cells) and save it as JSON.
    Fit {
        /// Training data (CSV with a header).
        #[arg(long)]
        data: PathBuf,
        /// Target column.
        #[arg(long)]
        target: String,
        /// Input columns, comma separated (default: every column but the target).
        #[arg(long, value_delimiter = ',')]
        inputs: Option<Vec<String>>,
        /// Model.
        #[arg(long, value_enum, default_value = "exact")]
        model: ModelKind,
        /// Kernel expression (se, matern12/32/52, periodic, linear, constant; + and *), or a JSON
        /// KernelSpec. Default: scaled squared exponential with ARD lengthscales.
        #[arg(long)]
        kernel: Option<String>,
        /// Inducing points per unit (svgp, dgp; default 128, at most the number of rows).
        #[arg(long)]
        inducing: Option<usize>,
        /// Layers, the output layer included (dgp; default 3).
        #[arg(long)]
        layers: Option<usize>,
        /// Units per hidden layer (dgp; default: the input dimension).
        #[arg(long)]
        hidden: Option<usize>,
        /// Optimiser iterations (exact: L-BFGS iterations; svgp/dgp: Adam steps).
        #[arg(long)]
        iters: Option<usize>,
        /// Adam learning rate (svgp, dgp, exact with --optimizer adam).
        #[arg(long)]
        lr: Option<f64>,
        /// Minibatch size for svgp/dgp (default 0: full batch).
        #[arg(long)]
        batch: Option<usize>,
        /// Exact GP optimiser: lbfgs (default) or adam.
        #[arg(long)]
        optimizer: Option<String>,
        /// Random restarts of the exact GP's optimiser (default 0).
        #[arg(long)]
        restarts: Option<usize>,
        /// Seed.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Where to save the fitted model.
        #[arg(long, default_value = "model.json")]
        out: PathBuf,
    },
    /// Predict with a saved model: writes the inputs with mean and variance columns.
    Predict {
        /// Model file written by `gp fit`.
        #[arg(long)]
        model: PathBuf,
        /// Inputs (CSV with the model's input columns; a target column, if present, is scored).
        #[arg(long)]
        data: PathBuf,
        /// Output CSV.
        #[arg(long, default_value = "pred.csv")]
        out: PathBuf,
    },
    /// The step-function experiment (thesis appendix B.5): exact GP, SVGP and a 4-layer deep GP
    /// on a noisy step; writes the figures (PNG and SVG) and the RMSEs.
    StepFunction {
        /// Output folder.
        #[arg(long, default_value = "runs/step-function")]
        out: PathBuf,
        /// Seed.
        #[arg(long, default_value_t = 0)]
        seed: u64,
    },
}

/// Run a GP command.
pub fn run(cmd: GpCommand, out: Out) -> Result<()> {
    match cmd {
        GpCommand::Fit {
            data,
            target,
            inputs,
            model,
            kernel,
            inducing,
            layers,
            hidden,
            iters,
            lr,
            batch,
            optimizer,
            restarts,
            seed,
            out: path,
        } => {
            refuse_existing_file(&path, "--out")?;
            // Options that do not apply to the chosen model are refused, not ignored.
            let given = |name: &'static str, set: bool| set.then_some(name);
            let not_for: Vec<&str> = match model {
                ModelKind::Exact => [
                    given("--inducing", inducing.is_some()),
                    given("--layers", layers.is_some()),
                    given("--hidden", hidden.is_some()),
                    given("--batch", batch.is_some()),
                ]
                .into_iter()
                .flatten()
                .collect(),
                ModelKind::Svgp | ModelKind::Dgp => [
                    given("--layers", model == ModelKind::Svgp && layers.is_some()),
                    given("--hidden", model == ModelKind::Svgp && hidden.is_some()),
                    given("--optimizer", optimizer.is_some()),
                    given("--restarts", restarts.is_some()),
                ]
                .into_iter()
                .flatten()
                .collect(),
            };
            if let Some(flag) = not_for.first() {
                bail!(
                    "{flag} does not apply to --model {} ({})",
                    model_flag(model),
                    match model {
                        ModelKind::Exact => "inducing points, layers and minibatches are for svgp / dgp",
                        ModelKind::Svgp => "layers and hidden units are for dgp; --optimizer and --restarts for exact",
                        ModelKind::Dgp => "--optimizer and --restarts are for the exact GP",
                    }
                );
            }
            let optimizer = match optimizer.as_deref().unwrap_or("lbfgs") {
                "lbfgs" => OptimizerKind::Lbfgs,
                "adam" => OptimizerKind::Adam,
                o => bail!("--optimizer: unknown optimiser '{o}' (lbfgs or adam)"),
            };
            if model == ModelKind::Exact && optimizer == OptimizerKind::Lbfgs && lr.is_some() {
                bail!("--lr does not apply to L-BFGS (it takes no learning rate): add --optimizer adam, or drop --lr");
            }
            let (inducing, layers, batch, restarts) = (
                inducing.unwrap_or(128),
                layers.unwrap_or(3),
                batch.unwrap_or(0),
                restarts.unwrap_or(0),
            );
            let table = Table::read(&data)?;
            let inputs = match inputs {
                Some(cols) => cols,
                None => table
                    .columns
                    .iter()
                    .filter(|c| **c != target)
                    .cloned()
                    .collect(),
            };
            if inputs.is_empty() {
                bail!("no input columns: the file has only the target column '{target}'");
            }
            if inputs.contains(&target) {
                bail!("the target column '{target}' is also an input");
            }
            let (x, y) = table.split(&inputs, Some(&target))?;
            let y = y.unwrap_or_default();
            let d = x.ncols();
            let kernel = kernel
                .map(|k| gprl_gp::kernels::KernelSpec::parse(&k, d))
                .transpose()
                .context("--kernel")?;
            out.progress(format!(
                "fitting {} GP on {} points, {d} inputs ({})",
                model_name(model),
                x.nrows(),
                inputs.join(", ")
            ));
            let t0 = std::time::Instant::now();
            let (gp, rep): (Box<dyn GpModel>, FitReport) = match model {
                ModelKind::Exact => {
                    let mut spec = ExactGpSpec::default_for_data(x.as_ref(), &y);
                    if let Some(k) = kernel {
                        spec.kernel = k;
                    }
                    let mut gp = ExactGp::from_spec(x.as_ref(), &y, &spec)?;
                    let mut cfg = ExactGpConfig {
                        optimizer,
                        seed,
                        restarts,
                        ..ExactGpConfig::default()
                    };
                    if let Some(i) = iters {
                        cfg.iters = i;
                    }
                    if let Some(lr) = lr {
                        cfg.lr = lr;
                    }
                    let rep = gp.fit(&cfg)?;
                    (Box::new(gp), rep)
                }
                ModelKind::Svgp => {
                    let mut cfg = SvgpConfig {
                        num_inducing: inducing.min(x.nrows()),
                        batch_size: batch,
                        seed,
                        kernel,
                        ..SvgpConfig::default()
                    };
                    if let Some(i) = iters {
                        cfg.iters = i;
                    }
                    if let Some(lr) = lr {
                        cfg.lr = lr;
                    }
                    cfg.validate()?;
                    let mut gp = Svgp::new(&cfg, x.as_ref(), &y)?;
                    let rep = gp.fit(x.as_ref(), &y)?;
                    (Box::new(gp), rep)
                }
                ModelKind::Dgp => {
                    if kernel.is_some() {
                        bail!(
                            "--kernel is not supported for dgp: every unit uses a scaled SE kernel"
                        );
                    }
                    let mut cfg = DeepGpConfig {
                        num_layers: layers,
                        hidden_units: hidden.unwrap_or(d),
                        num_inducing: inducing.min(x.nrows()),
                        batch_size: batch,
                        seed,
                        ..DeepGpConfig::default()
                    };
                    if let Some(i) = iters {
                        cfg.iters = i;
                    }
                    if let Some(lr) = lr {
                        cfg.lr = lr;
                    }
                    cfg.validate()?;
                    let mut gp = DeepGp::new(&cfg, x.as_ref(), &y)?;
                    let rep = gp.fit(x.as_ref(), &y)?;
                    (Box::new(gp), rep)
                }
            };
            let wall = t0.elapsed().as_secs_f64();
            // the model's own JSON with the columns it was fitted to (gprl_gp::io's format)
            let meta = ModelMetadata {
                inputs,
                target: Some(target),
            };
            write_new_file(&path, "--out", |tmp| {
                save_model(tmp, gp.as_ref(), Some(&meta))?;
                Ok(())
            })?;
            let what = rep.objective_kind.describe();
            let (objective, iters_done, hyper) = (rep.objective, rep.iters, &rep.hyperparameters);
            out.say(format!(
                "{what}: {objective:.6} nats ({iters_done} iterations, {wall:.2} s)"
            ));
            if model == ModelKind::Exact {
                for (k, v) in hyper {
                    out.say(format!("  {k:<28} {v:.6}"));
                }
            }
            out.say(format!("saved {}", path.display()));
            out.summary(&serde_json::json!({
                "model": model,
                "objective": objective,
                "objective_kind": what,
                "hyperparameters": hyper,
                "n_data": x.nrows(),
                "iters": iters_done,
                "wall_s": wall,
                "out": path,
            }))
        }
        GpCommand::StepFunction { out: dir, seed } => super::step_function::run(&dir, seed, out),
        GpCommand::Predict {
            model,
            data,
            out: path,
        } => {
            refuse_existing_file(&path, "--out")?;
            let (gp, ModelMetadata { inputs, target }) = load_model(&model)?;
            let table = Table::read(&data)?;
            let (x, y) = table.split(
                &inputs,
                target
                    .as_deref()
                    .filter(|t| table.columns.iter().any(|c| c == t)),
            )?;
            let pf = gp.predict_f(x.as_ref())?;
            let py = gp.predict_y(x.as_ref())?;
            let (mf, vf, vy) = (&pf.mean, &pf.var, &py.var);
            write_new_file(&path, "--out", |tmp| {
                write_predictions(tmp, &inputs, &x, mf, vf, vy)
            })?;
            let mut summary =
                serde_json::json!({ "n": x.nrows(), "out": path, "model": gp.kind() });
            if let (Some(y), Some(target)) = (&y, &target) {
                let rmse = (y.iter().zip(mf).map(|(a, b)| (a - b).powi(2)).sum::<f64>()
                    / y.len() as f64)
                    .sqrt();
                let lpd = gp.log_predictive_density(x.as_ref(), y)? / y.len() as f64;
                out.say(format!(
                    "{target}: RMSE {rmse:.6}, mean log predictive density {lpd:.6}"
                ));
                summary["rmse"] = rmse.into();
                summary["mean_log_predictive_density"] = lpd.into();
            }
            out.say(format!(
                "wrote {} ({} rows: mean, variance, variance_y)",
                path.display(),
                x.nrows()
            ));
            out.summary(&summary)
        }
    }
}

fn model_flag(m: ModelKind) -> &'static str {
    match m {
        ModelKind::Exact => "exact",
        ModelKind::Svgp => "svgp",
        ModelKind::Dgp => "dgp",
    }
}

fn model_name(m: ModelKind) -> &'static str {
    match m {
        ModelKind::Exact => "an exact",
        ModelKind::Svgp => "a sparse variational",
        ModelKind::Dgp => "a deep",
    }
}

/// A model file (`gp fit`'s, any `gprl_gp::io::save_model` file with column names, or the
/// older `gprl-cli/gp-model/v1` files) and its input columns and target name.
fn load_model(path: &Path) -> Result<(Box<dyn GpModel>, ModelMetadata)> {
    let SavedModel { model, metadata } = load_model_with_metadata(path)?;
    let meta = metadata.unwrap_or_default();
    if meta.inputs.len() != model.input_dim() {
        bail!(
            "{}: the model has {} inputs but the file names {} input columns ({}); gp predict \
             needs a model saved with its column names (gprl gp fit, or \
             gprl_gp::io::save_model with ModelMetadata)",
            path.display(),
            model.input_dim(),
            meta.inputs.len(),
            if meta.inputs.is_empty() {
                "none".to_string()
            } else {
                meta.inputs.join(", ")
            }
        );
    }
    Ok((model, meta))
}

fn write_predictions(
    path: &Path,
    inputs: &[String],
    x: &Mat<f64>,
    m: &[f64],
    v: &[f64],
    vy: &[f64],
) -> Result<()> {
    let mut w =
        csv::Writer::from_path(path).with_context(|| format!("cannot write {}", path.display()))?;
    let mut header: Vec<String> = inputs.to_vec();
    header.extend(["mean".into(), "variance".into(), "variance_y".into()]);
    w.write_record(&header)?;
    for i in 0..x.nrows() {
        let mut row: Vec<String> = (0..x.ncols()).map(|j| x[(i, j)].to_string()).collect();
        row.extend([m[i].to_string(), v[i].to_string(), vy[i].to_string()]);
        w.write_record(&row)?;
    }
    w.flush()?;
    Ok(())
}
