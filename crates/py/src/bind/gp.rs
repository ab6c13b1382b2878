//! `RustGp`: an exact GP, SVGP or deep GP for the scikit-learn estimators of `gprl.gp`.
//!
//! Configurations cross the boundary as JSON (the crates' serde forms: `ExactGpSpec`,
//! `ExactGpConfig`, `SvgpConfig`, `DeepGpConfig`), arrays as numpy float64. Fits release the GIL.

use std::sync::Mutex;

use faer::Mat;
use gprl_gp::{DeepGp, DeepGpConfig, ExactGp, ExactGpConfig, ExactGpSpec, GpError, GpModel};
use gprl_gp::{Svgp, SvgpConfig};
use numpy::prelude::*;
use numpy::{PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use rand::SeedableRng;

use super::errors::poisoned;

pyo3::create_exception!(
    _gprl,
    GpFitError,
    PyValueError,
    "A GP model could not be built or fitted (not positive definite, bad configuration, ...)."
);

fn gp_err(e: GpError) -> PyErr {
    GpFitError::new_err(e.to_string())
}

fn json_err(e: serde_json::Error) -> PyErr {
    PyValueError::new_err(format!("invalid configuration JSON: {e}"))
}

enum Model {
    Exact(Box<ExactGp>),
    Svgp(Box<Svgp>),
    Dgp(Box<DeepGp>),
}

impl Model {
    fn as_dyn(&self) -> &dyn GpModel {
        match self {
            Model::Exact(m) => m.as_ref(),
            Model::Svgp(m) => m.as_ref(),
            Model::Dgp(m) => m.as_ref(),
        }
    }
}

/// One fitted (or built) GP model.
#[pyclass(module = "gprl._gprl", name = "RustGp")]
pub(super) struct PyGp {
    model: Mutex<Model>,
}

fn mat(x: &PyReadonlyArray2<'_, f64>) -> PyResult<Mat<f64>> {
    let a = x.as_array();
    let (n, d) = a.dim();
    if a.iter().any(|v| !v.is_finite()) {
        return Err(PyValueError::new_err("X contains NaN or infinity"));
    }
    Ok(Mat::from_fn(n, d, |i, j| a[(i, j)]))
}

fn vec1(y: &PyReadonlyArray1<'_, f64>) -> PyResult<Vec<f64>> {
    let v: Vec<f64> = y.as_array().to_vec();
    if v.iter().any(|v| !v.is_finite()) {
        return Err(PyValueError::new_err("y contains NaN or infinity"));
    }
    Ok(v)
}

fn mat_to_numpy<'py>(py: Python<'py>, m: &Mat<f64>) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let (r, c) = (m.nrows(), m.ncols());
    let mut v = Vec::with_capacity(r * c);
    for i in 0..r {
        for j in 0..c {
            v.push(m[(i, j)]);
        }
    }
    PyArray1::from_vec(py, v).reshape([r, c])
}

type Fitted = (PyGp, String);
type MeanVar<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>);
type MeanCov<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray2<f64>>);

impl PyGp {
    /// Run `f` on the model with the GIL released.
    fn detached<R: Send>(
        &self,
        py: Python<'_>,
        f: impl FnOnce(&dyn GpModel) -> gprl_gp::Result<R> + Send,
    ) -> PyResult<R> {
        py.detach(|| match self.model.lock() {
            Ok(m) => Ok(f(m.as_dyn())),
            Err(_) => Err(()),
        })
        .map_err(poisoned)?
        .map_err(gp_err)
    }
}

#[pymethods]
impl PyGp {
    /// Build an exact GP from `spec` (JSON `ExactGpSpec`) on `(x, y)`; fit it with `config`
    /// (JSON `ExactGpConfig`) unless `config` is `None`. Returns `(model, report JSON)`.
    #[staticmethod]
    #[pyo3(signature = (x, y, spec, config = None))]
    fn exact(
        py: Python<'_>,
        x: PyReadonlyArray2<'_, f64>,
        y: PyReadonlyArray1<'_, f64>,
        spec: &str,
        config: Option<&str>,
    ) -> PyResult<Fitted> {
        let (x, y) = (mat(&x)?, vec1(&y)?);
        let spec: ExactGpSpec = serde_json::from_str(spec).map_err(json_err)?;
        let cfg: Option<ExactGpConfig> = config
            .map(serde_json::from_str)
            .transpose()
            .map_err(json_err)?;
        let (gp, report) = py
            .detach(move || -> gprl_gp::Result<_> {
                let mut gp = ExactGp::from_spec(x.as_ref(), &y, &spec)?;
                let report = match cfg {
                    Some(c) => Some(gp.fit(&c)?),
                    None => None,
                };
                Ok((gp, report))
            })
            .map_err(gp_err)?;
        let report = serde_json::to_string(&report).map_err(json_err)?;
        Ok((
            PyGp {
                model: Mutex::new(Model::Exact(Box::new(gp))),
            },
            report,
        ))
    }

    /// Build and fit an SVGP (`config`: JSON `SvgpConfig`). Returns `(model, report JSON)`.
    #[staticmethod]
    fn svgp(
        py: Python<'_>,
        x: PyReadonlyArray2<'_, f64>,
        y: PyReadonlyArray1<'_, f64>,
        config: &str,
    ) -> PyResult<Fitted> {
        let (x, y) = (mat(&x)?, vec1(&y)?);
        let cfg: SvgpConfig = serde_json::from_str(config).map_err(json_err)?;
        let (m, r) = py
            .detach(move || -> gprl_gp::Result<_> {
                let mut m = Svgp::new(&cfg, x.as_ref(), &y)?;
                let r = m.fit(x.as_ref(), &y)?;
                Ok((m, r))
            })
            .map_err(gp_err)?;
        let report = serde_json::to_string(&r).map_err(json_err)?;
        Ok((
            PyGp {
                model: Mutex::new(Model::Svgp(Box::new(m))),
            },
            report,
        ))
    }

    /// Build and fit a deep GP (`config`: JSON `DeepGpConfig`). Returns `(model, report JSON)`.
    #[staticmethod]
    fn dgp(
        py: Python<'_>,
        x: PyReadonlyArray2<'_, f64>,
        y: PyReadonlyArray1<'_, f64>,
        config: &str,
    ) -> PyResult<Fitted> {
        let (x, y) = (mat(&x)?, vec1(&y)?);
        let cfg: DeepGpConfig = serde_json::from_str(config).map_err(json_err)?;
        let (m, r) = py
            .detach(move || -> gprl_gp::Result<_> {
                let mut m = DeepGp::new(&cfg, x.as_ref(), &y)?;
                let r = m.fit(x.as_ref(), &y)?;
                Ok((m, r))
            })
            .map_err(gp_err)?;
        let report = serde_json::to_string(&r).map_err(json_err)?;
        Ok((
            PyGp {
                model: Mutex::new(Model::Dgp(Box::new(m))),
            },
            report,
        ))
    }

    /// The model from its JSON (`to_json`): the same model, bit for bit.
    #[staticmethod]
    fn from_json(text: &str) -> PyResult<Self> {
        let kind = gprl_gp::saved_model_kind(text).map_err(gp_err)?;
        let m = match kind.as_str() {
            "exact" => Model::Exact(Box::new(ExactGp::from_json(text).map_err(gp_err)?)),
            "svgp" => Model::Svgp(Box::new(Svgp::from_json(text).map_err(gp_err)?)),
            _ => Model::Dgp(Box::new(DeepGp::from_json(text).map_err(gp_err)?)),
        };
        Ok(Self {
            model: Mutex::new(m),
        })
    }

    /// The model as JSON (what pickling stores).
    fn to_json(&self) -> PyResult<String> {
        self.model
            .lock()
            .map_err(poisoned)?
            .as_dyn()
            .to_json()
            .map_err(gp_err)
    }

    /// `"exact"`, `"svgp"` or `"dgp"`.
    #[getter]
    fn kind(&self) -> PyResult<String> {
        Ok(self
            .model
            .lock()
            .map_err(poisoned)?
            .as_dyn()
            .kind()
            .to_string())
    }

    /// Input dimension.
    #[getter]
    fn input_dim(&self) -> PyResult<usize> {
        Ok(self.model.lock().map_err(poisoned)?.as_dyn().input_dim())
    }

    /// Posterior mean and variance at `x` (`noise`: of `y`, else of `f`).
    fn predict<'py>(
        &self,
        py: Python<'py>,
        x: PyReadonlyArray2<'py, f64>,
        noise: bool,
    ) -> PyResult<MeanVar<'py>> {
        let x = mat(&x)?;
        let p = self.detached(py, |model| {
            if noise {
                model.predict_y(x.as_ref())
            } else {
                model.predict_f(x.as_ref())
            }
        })?;
        Ok((
            PyArray1::from_vec(py, p.mean),
            PyArray1::from_vec(py, p.var),
        ))
    }

    /// Posterior mean and full covariance of `f` at `x`.
    fn predict_full_cov<'py>(
        &self,
        py: Python<'py>,
        x: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<MeanCov<'py>> {
        let x = mat(&x)?;
        let p = self.detached(py, |model| model.predict_f_full_cov(x.as_ref()))?;
        Ok((PyArray1::from_vec(py, p.mean), mat_to_numpy(py, &p.cov)?))
    }

    /// `n` joint draws of `f` at `x`, `[n, len(x)]`, from a ChaCha8 stream seeded by `seed`.
    fn sample_f<'py>(
        &self,
        py: Python<'py>,
        x: PyReadonlyArray2<'py, f64>,
        n: usize,
        seed: u64,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let x = mat(&x)?;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let s = self.detached(py, |model| model.sample_f(x.as_ref(), n, &mut rng))?;
        mat_to_numpy(py, &s)
    }

    /// Log marginal likelihood (exact GP only).
    fn log_marginal_likelihood(&self) -> PyResult<f64> {
        match &*self.model.lock().map_err(poisoned)? {
            Model::Exact(m) => m.log_marginal_likelihood().map_err(gp_err),
            _ => Err(PyValueError::new_err(
                "the log marginal likelihood is an exact GP's; variational models have an ELBO",
            )),
        }
    }

    /// The exact GP's parts with their current (fitted) values, as JSON `ExactGpSpec`.
    fn spec_json(&self) -> PyResult<String> {
        match &*self.model.lock().map_err(poisoned)? {
            Model::Exact(m) => serde_json::to_string(&m.spec()).map_err(json_err),
            _ => Err(PyValueError::new_err("spec_json is an exact GP's")),
        }
    }

    /// Hyperparameters in natural units (`kernel.*`, `mean.*`, `likelihood.variance`).
    fn hyperparameters(&self) -> PyResult<std::collections::BTreeMap<String, f64>> {
        Ok(self
            .model
            .lock()
            .map_err(poisoned)?
            .as_dyn()
            .hyperparameters())
    }
}

pub(super) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyGp>()?;
    m.add("GpFitError", m.py().get_type::<GpFitError>())?;
    Ok(())
}
