//! Linear (dot-product) kernel `k(x, x') = σ² xᵀx'` (GPflow `Linear`, GPyTorch `LinearKernel`).
//! One parameter, `variance` (softplus). Accepts any input dimension.

use faer::{Accum, Mat, MatMut, MatRef};

use super::stationary::check_positive;
use super::{check_backward, check_backward_diag, check_inputs, check_params, Kernel, KernelSpec};
use crate::error::Result;
use crate::linalg::matmul;
use crate::optim::Transform;

const T: Transform = Transform::Softplus;

/// `σ² xᵀx'`.
#[derive(Debug, Clone)]
pub struct Linear {
    theta_var: f64,
}

impl Linear {
    /// New linear kernel with variance `variance > 0`.
    pub fn new(variance: f64) -> Result<Self> {
        check_positive("linear variance", variance)?;
        Ok(Self {
            theta_var: T.inverse(variance),
        })
    }
    /// σ².
    pub fn variance(&self) -> f64 {
        T.forward(self.theta_var)
    }
}

impl Kernel for Linear {
    fn input_dim(&self) -> Option<usize> {
        None
    }
    fn k(&self, x1: MatRef<'_, f64>, x2: MatRef<'_, f64>) -> Result<Mat<f64>> {
        check_inputs("Linear::k", None, x1, x2)?;
        let mut k = Mat::zeros(x1.nrows(), x2.nrows());
        matmul(
            k.as_mut(),
            Accum::Replace,
            x1,
            x2.transpose(),
            self.variance(),
        );
        Ok(k)
    }
    fn k_diag(&self, x: MatRef<'_, f64>) -> Result<Vec<f64>> {
        let v = self.variance();
        Ok((0..x.nrows())
            .map(|i| v * (0..x.ncols()).map(|d| x[(i, d)] * x[(i, d)]).sum::<f64>())
            .collect())
    }
    fn n_params(&self) -> usize {
        1
    }
    fn params(&self) -> Vec<f64> {
        vec![self.theta_var]
    }
    fn set_params(&mut self, p: &[f64]) -> Result<()> {
        check_params("Linear::set_params", 1, p)?;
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
            "Linear::backward",
            None,
            1,
            x1,
            x2,
            dk,
            grad,
            dx1.as_ref(),
            dx2.as_ref(),
        )?;
        let v = self.variance();
        // Σ G ∘ (X1 X2ᵀ) = Σ_{i,d} (G X2)_{id} X1_{id}
        let mut gx2 = Mat::<f64>::zeros(x1.nrows(), x1.ncols());
        matmul(gx2.as_mut(), Accum::Replace, dk, x2, 1.0);
        let mut s = 0.0;
        for d in 0..x1.ncols() {
            for i in 0..x1.nrows() {
                s += gx2[(i, d)] * x1[(i, d)];
            }
        }
        grad[0] += s * T.derivative(self.theta_var);
        if let Some(mut dx1) = dx1 {
            for d in 0..x1.ncols() {
                for i in 0..x1.nrows() {
                    dx1[(i, d)] += v * gx2[(i, d)];
                }
            }
        }
        if let Some(dx2) = dx2 {
            matmul(dx2, Accum::Add, dk.transpose(), x1, v);
        }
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
            "Linear::backward_diag",
            None,
            1,
            x,
            dkdiag,
            grad,
            dx.as_ref(),
        )?;
        let v = self.variance();
        let mut s = 0.0;
        for i in 0..x.nrows() {
            s += dkdiag[i] * (0..x.ncols()).map(|d| x[(i, d)] * x[(i, d)]).sum::<f64>();
        }
        grad[0] += s * T.derivative(self.theta_var);
        if let Some(mut dx) = dx {
            for d in 0..x.ncols() {
                for i in 0..x.nrows() {
                    dx[(i, d)] += 2.0 * v * dkdiag[i] * x[(i, d)];
                }
            }
        }
        Ok(())
    }
    fn spec(&self) -> KernelSpec {
        KernelSpec::Linear {
            variance: self.variance(),
        }
    }
    fn boxed_clone(&self) -> Box<dyn Kernel> {
        Box::new(self.clone())
    }
}
