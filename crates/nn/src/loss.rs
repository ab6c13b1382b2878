//! Regression losses with their gradients w.r.t. the prediction (mean reduction, as PyTorch's
//! default `reduction="mean"`).

use crate::error::check_len;
use crate::{Float, Result};

/// Huber / smooth-L1 loss with β = 1 (`torch.nn.functional.smooth_l1_loss`, what SB3's DQN
/// uses): `mean(0.5 d²  if |d| < 1 else |d| − 0.5)`, `d = pred − target`. Writes
/// `∂loss/∂pred` into `grad` and returns the loss. `Err` on length mismatch.
pub fn smooth_l1<T: Float>(pred: &[T], target: &[T], grad: &mut [T]) -> Result<T> {
    check_len("smooth_l1 target", pred.len(), target.len())?;
    check_len("smooth_l1 grad", pred.len(), grad.len())?;
    let n = T::from_usize(pred.len());
    let half = T::from_f64(0.5);
    let mut loss = T::ZERO;
    for ((p, t), g) in pred.iter().zip(target).zip(grad.iter_mut()) {
        let d = *p - *t;
        if d.abs() < T::ONE {
            loss += half * d * d;
            *g = d / n;
        } else {
            loss += d.abs() - half;
            *g = d.signum() / n;
        }
    }
    Ok(loss / n)
}

/// Mean squared error (`torch.nn.functional.mse_loss`): `mean((pred − target)²)`; writes
/// `∂loss/∂pred = 2 (pred − target) / n` into `grad` and returns the loss.
pub fn mse<T: Float>(pred: &[T], target: &[T], grad: &mut [T]) -> Result<T> {
    check_len("mse target", pred.len(), target.len())?;
    check_len("mse grad", pred.len(), grad.len())?;
    let n = T::from_usize(pred.len());
    let two = T::from_f64(2.0);
    let mut loss = T::ZERO;
    for ((p, t), g) in pred.iter().zip(target).zip(grad.iter_mut()) {
        let d = *p - *t;
        loss += d * d;
        *g = two * d / n;
    }
    Ok(loss / n)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn huber_values_and_gradient() {
        let mut g = vec![0.0f32; 2];
        let l = smooth_l1(&[0.5, 3.0], &[0.0, 0.0], &mut g).unwrap();
        assert!((l - (0.125 + 2.5) / 2.0).abs() < 1e-6);
        assert_eq!(g, vec![0.25, 0.5]);
        assert!(smooth_l1(&[0.0f32], &[0.0, 1.0], &mut g).is_err());
    }

    /// Both losses' gradients against central differences (f64).
    #[test]
    fn loss_gradients_match_finite_differences() {
        let pred = [0.3, -2.0, 1.7, 0.05];
        let target = [0.0, 0.5, -0.2, 0.9];
        for f in [smooth_l1::<f64>, mse::<f64>] {
            let mut g = [0.0; 4];
            f(&pred, &target, &mut g).unwrap();
            for i in 0..4 {
                let h = 1e-6;
                let (mut p1, mut p2) = (pred, pred);
                p1[i] += h;
                p2[i] -= h;
                let mut s = [0.0; 4];
                let fd = (f(&p1, &target, &mut s).unwrap() - f(&p2, &target, &mut s).unwrap())
                    / (2.0 * h);
                assert!((fd - g[i]).abs() < 1e-8, "{i}: fd {fd} vs {}", g[i]);
            }
        }
    }
}
