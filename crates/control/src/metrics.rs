//! Control-quality metrics of the CoRL 2022 MPC experiments (`mpc/metrics.py`).

/// Smoothness `Sm = 2 Σ_f f · (2 |DFT(‖a_t‖)|_f / n)` over the first `n/2` DFT bins with
/// `f = linspace(0, 0.5/dt, n/2)`, as `fft_smoothness` computes it (after Mysore et al., "Regularizing
/// action policies for smooth control", 2021). `actions` is `[n, d]` row-major. Lower is smoother.
pub fn smoothness(actions: &[f64], d: usize, dt: f64) -> f64 {
    let norms = action_norms(actions, d);
    smoothness_of_signal(&norms, dt)
}

/// [`smoothness`] of a scalar signal.
pub fn smoothness_of_signal(x: &[f64], dt: f64) -> f64 {
    let n = x.len();
    let m = n / 2;
    if m == 0 {
        return 0.0;
    }
    let mut sm = 0.0;
    for k in 0..m {
        let f = if m > 1 {
            0.5 / dt * k as f64 / (m - 1) as f64
        } else {
            0.0
        };
        let (mut re, mut im) = (0.0, 0.0);
        for (t, v) in x.iter().enumerate() {
            let ph = -2.0 * std::f64::consts::PI * (k * t) as f64 / n as f64;
            re += v * ph.cos();
            im += v * ph.sin();
        }
        let sp = 2.0 * (re * re + im * im).sqrt() / n as f64;
        sm += f * sp;
    }
    2.0 * sm
}

/// Power: mean of `‖a_t‖₂`.
pub fn power(actions: &[f64], d: usize) -> f64 {
    let norms = action_norms(actions, d);
    if norms.is_empty() {
        return 0.0;
    }
    norms.iter().sum::<f64>() / norms.len() as f64
}

fn action_norms(actions: &[f64], d: usize) -> Vec<f64> {
    actions
        .chunks(d.max(1))
        .map(|a| a.iter().map(|v| v * v).sum::<f64>().sqrt())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn smoothness_matches_numpy_reference() {
        // numpy: x = [1, -2, 3, 0.5, -1, 2]; n = 6; freq = linspace(0, 0.5/0.1, 3)
        // sp = 2|fft(|x|)[:3]|/6 = [3.1666667, 0.8819171, 0.6009252]; sm = 2 Σ sp·freq
        let x = [1.0, -2.0, 3.0, 0.5, -1.0, 2.0];
        let abs: Vec<f64> = x.iter().map(|v: &f64| v.abs()).collect();
        let sm = smoothness(&x, 1, 0.1);
        let sm_direct = smoothness_of_signal(&abs, 0.1);
        assert!((sm - sm_direct).abs() < 1e-12);
        // hand DFT of |x| = [1, 2, 3, 0.5, 1, 2]
        let n = 6.0;
        let mut expect = 0.0;
        for (k, f) in [(0usize, 0.0), (1, 2.5), (2, 5.0)] {
            let (mut re, mut im) = (0.0f64, 0.0f64);
            for (t, v) in abs.iter().enumerate() {
                let ph = -2.0 * std::f64::consts::PI * (k * t) as f64 / n;
                re += v * ph.cos();
                im += v * ph.sin();
            }
            expect += f * 2.0 * (re * re + im * im).sqrt() / n;
        }
        assert!((sm - 2.0 * expect).abs() < 1e-12);
        // a constant signal is perfectly smooth
        assert!(smoothness(&[1.0; 10], 1, 0.05).abs() < 1e-12);
        assert!((power(&[3.0, 4.0, 0.0, 0.0], 2) - 2.5).abs() < 1e-12);
    }
}
