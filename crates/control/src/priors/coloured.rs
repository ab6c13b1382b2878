//! Coloured-noise action distribution of iCEM (Pinneri et al., "Sample-efficient cross-entropy
//! method for real-time planning", CoRL 2020): each action dimension is an independent
//! power-law noise process along time, PSD ∝ 1/f^β (β = 0 white, 2 Brownian-like), scaled by a
//! per-entry standard deviation around a per-entry mean. The M-step fits the weighted mean and
//! the weighted standard deviation of each entry (diagonal).
//!
//! Noise generation follows the `colorednoise` package used by the reference code: Gaussian
//! Fourier coefficients with amplitudes `f^{−β/2}` (frequencies below `1/T` raised to `1/T`),
//! inverse real DFT, normalised to unit variance. With `T ≤` a few hundred a direct DFT with
//! precomputed tables is cheaper than an FFT library.

use rand::Rng;
use rand_distr::StandardNormal;

/// Per-entry mean / standard deviation with power-law correlated noise along time.
#[derive(Debug, Clone)]
pub struct Coloured {
    /// Horizon T.
    pub horizon: usize,
    /// Action dimension d.
    pub d: usize,
    /// Spectral exponent β.
    pub beta: f64,
    /// Mean `[T, d]` (actions).
    pub mean: Vec<f64>,
    /// Standard deviation `[T, d]`.
    pub std: Vec<f64>,
    /// Initial standard deviation (restored each MPC step).
    pub std_init: Vec<f64>,
    /// Mean used to fill the end of the horizon after a shift, length d.
    pub mean_fn: Vec<f64>,
    amp: Vec<f64>,
    cos: Vec<f64>,
    sin: Vec<f64>,
    norm: f64,
}

impl Coloured {
    /// A distribution with mean `mean_fn` and standard deviation `std0` (per dimension).
    pub fn new(horizon: usize, mean_fn: Vec<f64>, std0: Vec<f64>, beta: f64) -> Self {
        let d = mean_fn.len();
        let t = horizon.max(1);
        let nf = t / 2 + 1;
        let fmin = 1.0 / t as f64;
        let amp: Vec<f64> = (0..nf)
            .map(|k| (k as f64 / t as f64).max(fmin).powf(-beta / 2.0))
            .collect();
        let mut cos = vec![0.0; t * nf];
        let mut sin = vec![0.0; t * nf];
        for n in 0..t {
            for k in 0..nf {
                let ph = 2.0 * std::f64::consts::PI * (k * n) as f64 / t as f64;
                cos[n * nf + k] = ph.cos();
                sin[n * nf + k] = ph.sin();
            }
        }
        // variance of y[n] = (1/T²) Σ_k c_k amp_k² with c_0 = 1 (real DC), c_k = 4 (pairs: real and
        // imaginary part, doubled by symmetry), c_{T/2} = 1 for even T (real Nyquist).
        let mut var = amp[0] * amp[0];
        for k in 1..nf {
            let c = if t % 2 == 0 && k == nf - 1 { 1.0 } else { 4.0 };
            var += c * amp[k] * amp[k];
        }
        var /= (t * t) as f64;
        let std: Vec<f64> = (0..horizon * d).map(|i| std0[i % d]).collect();
        let mean: Vec<f64> = (0..horizon * d).map(|i| mean_fn[i % d]).collect();
        Self {
            horizon,
            d,
            beta,
            mean,
            std_init: std.clone(),
            std,
            mean_fn,
            amp,
            cos,
            sin,
            norm: var.sqrt(),
        }
    }

    /// Flat dimension `T · d`.
    pub fn dim(&self) -> usize {
        self.horizon * self.d
    }

    /// Unit-variance coloured noise of length T into `out`; `coef` (length `2 (T/2 + 1)`) scratch.
    pub fn noise<R: Rng>(&self, rng: &mut R, out: &mut [f64], coef: &mut [f64]) {
        let t = self.horizon;
        let nf = t / 2 + 1;
        for k in 0..nf {
            let re: f64 = rng.sample(StandardNormal);
            let im: f64 = rng.sample(StandardNormal);
            let real_only = k == 0 || (t % 2 == 0 && k == nf - 1);
            coef[2 * k] = re * self.amp[k];
            coef[2 * k + 1] = if real_only { 0.0 } else { im * self.amp[k] };
        }
        for (n, o) in out.iter_mut().enumerate().take(t) {
            let mut s = coef[0];
            for k in 1..nf {
                let mult = if t % 2 == 0 && k == nf - 1 { 1.0 } else { 2.0 };
                s += mult
                    * (coef[2 * k] * self.cos[n * nf + k] - coef[2 * k + 1] * self.sin[n * nf + k]);
            }
            *o = s / (t as f64 * self.norm);
        }
    }

    /// One draw `mean + std ⊙ noise` into `out` (`[T, d]`); `scratch` of length ≥ `T + 2(T/2+1)`.
    pub fn sample_into<R: Rng>(&self, rng: &mut R, out: &mut [f64], scratch: &mut [f64]) {
        let t = self.horizon;
        let (eps, coef) = scratch.split_at_mut(t);
        for j in 0..self.d {
            self.noise(rng, eps, coef);
            for n in 0..t {
                let i = n * self.d + j;
                out[i] = self.mean[i] + self.std[i] * eps[n];
            }
        }
    }

    /// Weighted mean and standard deviation per entry. Returns `false` (never fails).
    pub fn m_step(&mut self, samples: &[f64], w: &[f64], update_cov: bool) -> bool {
        let nd = self.dim();
        let mut m = vec![0.0; nd];
        for (s, &ws) in w.iter().enumerate() {
            for i in 0..nd {
                m[i] += ws * samples[s * nd + i];
            }
        }
        if update_cov {
            let mut v = vec![0.0; nd];
            for (s, &ws) in w.iter().enumerate() {
                for i in 0..nd {
                    let dlt = samples[s * nd + i] - m[i];
                    v[i] += ws * dlt * dlt;
                }
            }
            self.std = v.iter().map(|x| x.sqrt().max(1e-6)).collect();
        }
        self.mean = m;
        false
    }

    /// Shift by `steps` rows: drop the first rows and fill the end with `mean_fn`; the standard
    /// deviation restarts at its initial value (as iCEM does each control step).
    pub fn shift(&mut self, steps: usize) {
        let d = self.d;
        let nd = self.dim();
        let s = (steps * d).min(nd);
        self.mean.copy_within(s.., 0);
        for i in nd - s..nd {
            self.mean[i] = self.mean_fn[i % d];
        }
        self.std = self.std_init.clone();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn lag1_corr(beta: f64) -> (f64, f64) {
        let c = Coloured::new(32, vec![0.0], vec![1.0], beta);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
        let mut out = vec![0.0; 32];
        let mut coef = vec![0.0; 34];
        let (mut v, mut c1, mut cnt) = (0.0, 0.0, 0.0);
        for _ in 0..4000 {
            c.noise(&mut rng, &mut out, &mut coef);
            for n in 0..31 {
                v += out[n] * out[n];
                c1 += out[n] * out[n + 1];
                cnt += 1.0;
            }
        }
        (v / cnt, c1 / v)
    }

    #[test]
    fn unit_variance_and_colour_increases_correlation() {
        let (v0, r0) = lag1_corr(0.0);
        let (v2, r2) = lag1_corr(2.0);
        assert!((v0 - 1.0).abs() < 0.05, "white variance {v0}");
        assert!((v2 - 1.0).abs() < 0.1, "coloured variance {v2}");
        assert!(r0.abs() < 0.05, "white lag-1 correlation {r0}");
        assert!(r2 > 0.7, "beta=2 lag-1 correlation {r2}");
    }
}
