//! Constant kernel `k(x, x') = σ²` (GPflow `Constant`, scikit-learn `ConstantKernel`).
//! One parameter, `variance` (softplus). Accepts any input dimension.

use faer::{Mat, MatMut, MatRef};

use super::stationary::check_positive;
use super::{check_backward, check_backward_diag, check_inputs, check_params, Kernel, KernelSpec};
use crate::error::Result;
use crate::optim::Transform;

const T: Transform = Transform::Softplus;

/// `σ²` for every pair of inputs.
#[derive(Debug, Clone)]
pub struct Constant {
    theta_var: f64,
}

impl Constant {
    /// New constant kernel with variance `variance > 0`.
    pub fn new(variance: f64) -> Result<Self> {
        check_positive("constant variance", variance)?;
        Ok(Self {
            theta_var: T.inverse(variance),
        })
    }
    /// σ².
    pub fn variance(&self) -> f64 {
        T.forward(self.theta_var)
    }
}

impl Kernel for Constant {
    fn input_dim(&self) -> Option<usize> {
        None
    }
    fn k(&self, x1: MatRef<'_, f64>, x2: MatRef<'_, f64>) -> Result<Mat<f64>> {
        check_inputs("Constant::k", None, x1, x2)?;
        let v = self.variance();
        Ok(Mat::from_fn(x1.nrows(), x2.nrows(), |_, _| v))
    }
    fn k_diag(&self, x: MatRef<'_, f64>) -> Result<Vec<f64>> {
        Ok(vec![self.variance(); x.nrows()])
    }
    fn n_params(&self) -> usize {
        1
    }
    fn params(&self) -> Vec<f64> {
        vec![self.theta_var]
    }
    fn set_params(&mut self, p: &[f64]) -> Result<()> {
        check_params("Constant::set_params", 1, p)?;
        self.theta_var = p[0];
        Ok(())
    }
    fn param_names(&self) -> Vec<String> {
        vec!["variance".into()]
    }
    fn natural_params(&self) -> Vec<f64> {
        vec![self.variance()]
    }
    fn backward(
        &self,
        x1: MatRef<'_, f64>,
        x2: MatRef<'_, f64>,
        dk: MatRef<'_, f64>,
        grad: &mut [f64],
        dx1: Option<MatMut<'_, f64>>,
        dx2: Option<MatMut<'_, f64>>,
    ) -> Result<()> {
        check_backward(
            "Constant::backward",
            None,
            1,
            x1,
            x2,
            dk,
            grad,
            dx1.as_ref(),
            dx2.as_ref(),
        )?;
        let mut s = 0.0;
        for j in 0..dk.ncols() {
            for i in 0..dk.nrows() {
                s += dk[(i, j)];
            }
        }
        grad[0] += s * T.derivative(self.theta_var);
        Ok(())
    }
    fn backward_diag(
        &self,
        x: MatRef<'_, f64>,
        dkdiag: &[f64],
        grad: &mut [f64],
        dx: Option<MatMut<'_, f64>>,
    ) -> Result<()> {
        check_backward_diag(
            "Constant::backward_diag",
            None,
            1,
            x,
            dkdiag,
            grad,
            dx.as_ref(),
        )?;
        grad[0] += dkdiag.iter().sum::<f64>() * T.derivative(self.theta_var);
        Ok(())
    }
    fn spec(&self) -> KernelSpec {
        KernelSpec::Constant {
            variance: self.variance(),
        }
    }
    fn boxed_clone(&self) -> Box<dyn Kernel> {
        Box::new(self.clone())
    }
}
