//! Mean functions `m(x)`: zero, constant, linear (GPflow `gpflow.mean_functions`, GPyTorch
//! `ZeroMean`, `ConstantMean`, `LinearMean`). Parameters are unconstrained (no transform);
//! gradients are available wrt parameters and inputs. [`MeanSpec`] is the serde form.

use faer::{MatMut, MatRef};
use serde::{Deserialize, Serialize};

use crate::error::{check_dim, check_finite, GpError, Result};

/// A scalar mean function over inputs `x: [N, D]`. As with [`crate::kernels::Kernel`], every
/// method checks the shapes it is given and returns [`GpError::ShapeMismatch`] (never panics).
pub trait MeanFunction: Send + Sync + std::fmt::Debug {
    /// Input dimension D (`None`: any).
    fn input_dim(&self) -> Option<usize>;
    /// `m(x_i)` for every row, length N.
    fn eval(&self, x: MatRef<'_, f64>) -> Result<Vec<f64>>;
    /// Number of parameters.
    fn n_params(&self) -> usize;
    /// Parameters (unconstrained), in the order of [`MeanFunction::param_names`].
    fn params(&self) -> Vec<f64>;
    /// Sets the parameters; `ShapeMismatch` unless `p.len() == n_params()`, `NonFinite` if one
    /// is NaN or infinite (the mean is then unchanged).
    fn set_params(&mut self, p: &[f64]) -> Result<()>;
    /// Names, e.g. `"constant"`, `"weight[0]"`, `"bias"`.
    fn param_names(&self) -> Vec<String>;
    /// Reverse mode: given `dm = dL/dm [N]`, adds `dL/dθ` into `grad` (len `n_params`) and
    /// `dL/dx` into `dx` (`[N, D]`).
    fn backward(
        &self,
        x: MatRef<'_, f64>,
        dm: &[f64],
        grad: &mut [f64],
        dx: Option<MatMut<'_, f64>>,
    ) -> Result<()>;
    /// Serialisable description.
    fn spec(&self) -> MeanSpec;
    /// Boxed clone.
    fn boxed_clone(&self) -> Box<dyn MeanFunction>;
}

/// The shape checks of [`MeanFunction::eval`] and [`MeanFunction::backward`].
fn check_x(op: &'static str, dim: Option<usize>, x: MatRef<'_, f64>) -> Result<()> {
    match dim {
        Some(d) => check_dim(op, "input columns D", d, x.ncols()),
        None => Ok(()),
    }
}

fn check_backward(
    op: &'static str,
    m: &dyn MeanFunction,
    x: MatRef<'_, f64>,
    dm: &[f64],
    grad: &[f64],
    dx: Option<&MatMut<'_, f64>>,
) -> Result<()> {
    check_x(op, m.input_dim(), x)?;
    check_dim(op, "len(dL/dm)", x.nrows(), dm.len())?;
    check_dim(op, "len(grad)", m.n_params(), grad.len())?;
    if let Some(d) = dx {
        if d.nrows() != x.nrows() || d.ncols() != x.ncols() {
            return Err(GpError::ShapeMismatch {
                op,
                expected: format!("dL/dx [{}, {}]", x.nrows(), x.ncols()),
                got: format!("[{}, {}]", d.nrows(), d.ncols()),
            });
        }
    }
    Ok(())
}

fn check_params(op: &'static str, n: usize, p: &[f64]) -> Result<()> {
    check_dim(op, "number of parameters", n, p.len())?;
    check_finite(op, p.iter().copied())
}

impl Clone for Box<dyn MeanFunction> {
    fn clone(&self) -> Self {
        self.boxed_clone()
    }
}

/// Serialisable mean function, e.g. `{"type":"Zero"}`, `{"type":"Constant","value":0.5}`,
/// `{"type":"Linear","weights":[1.0,0.0],"bias":0.0}`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(tag = "type")]
pub enum MeanSpec {
    /// `m(x) = 0`.
    #[default]
    Zero,
    /// `m(x) = c`.
    Constant {
        /// c.
        value: f64,
    },
    /// `m(x) = wᵀx + b`.
    Linear {
        /// w, one per input dimension.
        weights: Vec<f64>,
        /// b.
        bias: f64,
    },
}

impl MeanSpec {
    /// Builds the mean function (validating finiteness).
    pub fn build(&self) -> Result<Box<dyn MeanFunction>> {
        Ok(match self {
            MeanSpec::Zero => Box::new(ZeroMean),
            MeanSpec::Constant { value } => Box::new(ConstantMean::new(*value)?),
            MeanSpec::Linear { weights, bias } => Box::new(LinearMean::new(weights, *bias)?),
        })
    }
}

fn finite(what: &str, v: f64) -> Result<()> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(GpError::NonFinite {
            what: what.to_string(),
        })
    }
}

/// `m(x) = 0`.
#[derive(Debug, Clone, Copy, Default)]
pub struct ZeroMean;

impl MeanFunction for ZeroMean {
    fn input_dim(&self) -> Option<usize> {
        None
    }
    fn eval(&self, x: MatRef<'_, f64>) -> Result<Vec<f64>> {
        Ok(vec![0.0; x.nrows()])
    }
    fn n_params(&self) -> usize {
        0
    }
    fn params(&self) -> Vec<f64> {
        Vec::new()
    }
    fn set_params(&mut self, p: &[f64]) -> Result<()> {
        check_params("ZeroMean::set_params", 0, p)
    }
    fn param_names(&self) -> Vec<String> {
        Vec::new()
    }
    fn backward(
        &self,
        x: MatRef<'_, f64>,
        dm: &[f64],
        grad: &mut [f64],
        dx: Option<MatMut<'_, f64>>,
    ) -> Result<()> {
        check_backward("ZeroMean::backward", self, x, dm, grad, dx.as_ref())
    }
    fn spec(&self) -> MeanSpec {
        MeanSpec::Zero
    }
    fn boxed_clone(&self) -> Box<dyn MeanFunction> {
        Box::new(*self)
    }
}

/// `m(x) = c` with a learned constant.
#[derive(Debug, Clone, Copy)]
pub struct ConstantMean {
    c: f64,
}

impl ConstantMean {
    /// New constant mean.
    pub fn new(value: f64) -> Result<Self> {
        finite("constant mean", value)?;
        Ok(Self { c: value })
    }
    /// The constant.
    pub fn value(&self) -> f64 {
        self.c
    }
}

impl MeanFunction for ConstantMean {
    fn input_dim(&self) -> Option<usize> {
        None
    }
    fn eval(&self, x: MatRef<'_, f64>) -> Result<Vec<f64>> {
        Ok(vec![self.c; x.nrows()])
    }
    fn n_params(&self) -> usize {
        1
    }
    fn params(&self) -> Vec<f64> {
        vec![self.c]
    }
    fn set_params(&mut self, p: &[f64]) -> Result<()> {
        check_params("ConstantMean::set_params", 1, p)?;
        self.c = p[0];
        Ok(())
    }
    fn param_names(&self) -> Vec<String> {
        vec!["constant".into()]
    }
    fn backward(
        &self,
        x: MatRef<'_, f64>,
        dm: &[f64],
        grad: &mut [f64],
        dx: Option<MatMut<'_, f64>>,
    ) -> Result<()> {
        check_backward("ConstantMean::backward", self, x, dm, grad, dx.as_ref())?;
        grad[0] += dm.iter().sum::<f64>();
        Ok(())
    }
    fn spec(&self) -> MeanSpec {
        MeanSpec::Constant { value: self.c }
    }
    fn boxed_clone(&self) -> Box<dyn MeanFunction> {
        Box::new(*self)
    }
}

/// `m(x) = wᵀx + b` with learned `w` and `b`.
#[derive(Debug, Clone)]
pub struct LinearMean {
    w: Vec<f64>,
    b: f64,
}

impl LinearMean {
    /// New linear mean; `weights.len()` is the input dimension.
    pub fn new(weights: &[f64], bias: f64) -> Result<Self> {
        if weights.is_empty() {
            return Err(GpError::InvalidConfig {
                what: "linear mean needs at least one weight".into(),
            });
        }
        for &w in weights {
            finite("linear mean weight", w)?;
        }
        finite("linear mean bias", bias)?;
        Ok(Self {
            w: weights.to_vec(),
            b: bias,
        })
    }
    /// Weights w.
    pub fn weights(&self) -> &[f64] {
        &self.w
    }
    /// Bias b.
    pub fn bias(&self) -> f64 {
        self.b
    }
}

impl MeanFunction for LinearMean {
    fn input_dim(&self) -> Option<usize> {
        Some(self.w.len())
    }
    fn eval(&self, x: MatRef<'_, f64>) -> Result<Vec<f64>> {
        check_x("LinearMean::eval", self.input_dim(), x)?;
        let mut out = vec![self.b; x.nrows()];
        for (d, &w) in self.w.iter().enumerate() {
            let c = x.col(d);
            for (i, o) in out.iter_mut().enumerate() {
                *o += w * c[i];
            }
        }
        Ok(out)
    }
    fn n_params(&self) -> usize {
        self.w.len() + 1
    }
    fn params(&self) -> Vec<f64> {
        let mut p = self.w.clone();
        p.push(self.b);
        p
    }
    fn set_params(&mut self, p: &[f64]) -> Result<()> {
        check_params("LinearMean::set_params", self.n_params(), p)?;
        let d = self.w.len();
        self.w.copy_from_slice(&p[..d]);
        self.b = p[d];
        Ok(())
    }
    fn param_names(&self) -> Vec<String> {
        let mut n: Vec<String> = (0..self.w.len()).map(|d| format!("weight[{d}]")).collect();
        n.push("bias".into());
        n
    }
    fn backward(
        &self,
        x: MatRef<'_, f64>,
        dm: &[f64],
        grad: &mut [f64],
        dx: Option<MatMut<'_, f64>>,
    ) -> Result<()> {
        check_backward("LinearMean::backward", self, x, dm, grad, dx.as_ref())?;
        let d = self.w.len();
        for (c, gc) in grad[..d].iter_mut().enumerate() {
            let col = x.col(c);
            *gc += (0..x.nrows()).map(|i| dm[i] * col[i]).sum::<f64>();
        }
        grad[d] += dm.iter().sum::<f64>();
        if let Some(mut dx) = dx {
            for (c, &w) in self.w.iter().enumerate() {
                for (i, &g) in dm.iter().enumerate() {
                    dx[(i, c)] += g * w;
                }
            }
        }
        Ok(())
    }
    fn spec(&self) -> MeanSpec {
        MeanSpec::Linear {
            weights: self.w.clone(),
            bias: self.b,
        }
    }
    fn boxed_clone(&self) -> Box<dyn MeanFunction> {
        Box::new(self.clone())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use faer::Mat;

    #[test]
    fn gradients_match_finite_differences() {
        let x = Mat::from_fn(4, 2, |i, j| (i as f64 * 0.7 - j as f64).sin());
        let dm = [0.3, -1.0, 0.5, 2.0];
        let loss = |m: &dyn MeanFunction, x: &Mat<f64>| {
            m.eval(x.as_ref())
                .unwrap()
                .iter()
                .zip(&dm)
                .map(|(a, b)| a * b)
                .sum::<f64>()
        };
        for spec in [
            MeanSpec::Zero,
            MeanSpec::Constant { value: 0.4 },
            MeanSpec::Linear {
                weights: vec![0.5, -1.5],
                bias: 0.2,
            },
        ] {
            let mut m = spec.build().unwrap();
            let mut g = vec![0.0; m.n_params()];
            let mut dx = Mat::<f64>::zeros(4, 2);
            m.backward(x.as_ref(), &dm, &mut g, Some(dx.as_mut()))
                .unwrap();
            let p = m.params();
            let h = 1e-6;
            for i in 0..p.len() {
                let mut pp = p.clone();
                pp[i] += h;
                m.set_params(&pp).unwrap();
                let fp = loss(m.as_ref(), &x);
                pp[i] -= 2.0 * h;
                m.set_params(&pp).unwrap();
                let fm = loss(m.as_ref(), &x);
                m.set_params(&p).unwrap();
                assert!(((fp - fm) / (2.0 * h) - g[i]).abs() < 1e-7);
            }
            for i in 0..4 {
                for c in 0..2 {
                    let mut xp = x.clone();
                    xp[(i, c)] += h;
                    let mut xm = x.clone();
                    xm[(i, c)] -= h;
                    let fd = (loss(m.as_ref(), &xp) - loss(m.as_ref(), &xm)) / (2.0 * h);
                    assert!((fd - dx[(i, c)]).abs() < 1e-7);
                }
            }
            let back: MeanSpec =
                serde_json::from_str(&serde_json::to_string(&m.spec()).unwrap()).unwrap();
            assert_eq!(back, m.spec());
        }
        assert!(MeanSpec::Constant { value: f64::NAN }.build().is_err());
    }

    /// Wrong widths and lengths are typed errors, not panics (a linear mean indexes columns).
    #[test]
    fn bad_shapes_are_errors() {
        let mut m = MeanSpec::Linear {
            weights: vec![0.5, -1.5],
            bias: 0.2,
        }
        .build()
        .unwrap();
        let x3 = Mat::<f64>::zeros(4, 3);
        let x1 = Mat::<f64>::zeros(4, 1);
        for x in [&x3, &x1] {
            assert!(matches!(
                m.eval(x.as_ref()),
                Err(GpError::ShapeMismatch { .. })
            ));
        }
        let x = Mat::<f64>::zeros(4, 2);
        let mut g = vec![0.0; 3];
        assert!(matches!(
            m.backward(x.as_ref(), &[1.0; 3], &mut g, None),
            Err(GpError::ShapeMismatch { .. })
        ));
        assert!(matches!(
            m.backward(x.as_ref(), &[1.0; 4], &mut g[..2], None),
            Err(GpError::ShapeMismatch { .. })
        ));
        assert!(matches!(
            m.set_params(&[1.0]),
            Err(GpError::ShapeMismatch { .. })
        ));
        assert!(matches!(
            m.set_params(&[1.0, f64::NAN, 0.0]),
            Err(GpError::NonFinite { .. })
        ));
        assert_eq!(m.params(), [0.5, -1.5, 0.2]);
    }
}
