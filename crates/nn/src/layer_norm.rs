//! Layer normalisation (Ba, Kiros & Hinton 2016, "Layer Normalization"; `torch.nn.LayerNorm`
//! over the last dimension with an elementwise affine gain `γ` and bias `β`):
//!
//! `μ = mean(z)`, `σ² = mean((z − μ)²)` (biased, as PyTorch), `r = 1/√(σ² + ε)`,
//! `x̂ = (z − μ) r`, `n = γ ⊙ x̂ + β`,
//!
//! applied per row of a `[batch, dim]` row-major buffer, with its backward pass, its
//! Jacobian-vector product and the reverse pass through that product (for gradient penalties).
//! All routines work on caller-owned buffers and allocate nothing.

use crate::Float;

/// PyTorch's default `eps` of `nn.LayerNorm`.
pub const LAYER_NORM_EPS: f64 = 1e-5;

#[inline]
fn mean<T: Float>(a: &[T]) -> T {
    let mut s = T::ZERO;
    for x in a {
        s += *x;
    }
    s / T::from_usize(a.len())
}

/// The shape of a layer normalisation: `dim` features, `ε` added to the variance. Its
/// parameters (`γ`, `β`, each `dim` long) live in the caller's parameter vector.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LayerNorm {
    /// Number of features normalised together (the row width).
    pub dim: usize,
    /// ε (PyTorch default [`LAYER_NORM_EPS`]).
    pub eps: f64,
}

impl LayerNorm {
    /// Forward in place over `batch` rows: `z` (`[batch, dim]`) becomes `n = γ x̂ + β`; `xhat`
    /// (`[batch, dim]`) and `rstd` (`[batch]`, the `r` above) receive what the backward needs.
    pub fn forward<T: Float>(
        &self,
        gain: &[T],
        bias: &[T],
        z: &mut [T],
        xhat: &mut [T],
        rstd: &mut [T],
    ) {
        let d = self.dim;
        let eps = T::from_f64(self.eps);
        for ((row, xh), r) in z
            .chunks_exact_mut(d)
            .zip(xhat.chunks_exact_mut(d))
            .zip(rstd.iter_mut())
        {
            let mu = mean(row);
            let mut var = T::ZERO;
            for v in row.iter() {
                let c = *v - mu;
                var += c * c;
            }
            var = var / T::from_usize(d);
            let rs = T::ONE / (var + eps).sqrt();
            *r = rs;
            for (((v, x), g), b) in row.iter_mut().zip(xh.iter_mut()).zip(gain).zip(bias) {
                *x = (*v - mu) * rs;
                *v = *g * *x + *b;
            }
        }
    }

    /// Backward: from `dn` (adjoint of the output, `[batch, dim]`) write `dz` (adjoint of the
    /// input, may not alias `dn`) and **accumulate** `dgain += Σ dn ⊙ x̂`, `dbias += Σ dn`.
    /// `dz = r (X − mean X − x̂ mean(X ⊙ x̂))` with `X = γ ⊙ dn`.
    #[allow(clippy::too_many_arguments)]
    pub fn backward<T: Float>(
        &self,
        gain: &[T],
        xhat: &[T],
        rstd: &[T],
        dn: &[T],
        dz: &mut [T],
        dgain: &mut [T],
        dbias: &mut [T],
    ) {
        let d = self.dim;
        for (((dnr, xh), r), dzr) in dn
            .chunks_exact(d)
            .zip(xhat.chunks_exact(d))
            .zip(rstd)
            .zip(dz.chunks_exact_mut(d))
        {
            let mut sx = T::ZERO;
            let mut sxx = T::ZERO;
            for i in 0..d {
                dgain[i] += dnr[i] * xh[i];
                dbias[i] += dnr[i];
                let x = gain[i] * dnr[i];
                dzr[i] = x;
                sx += x;
                sxx += x * xh[i];
            }
            let (mx, mxx) = (sx / T::from_usize(d), sxx / T::from_usize(d));
            for i in 0..d {
                dzr[i] = *r * (dzr[i] - mx - xh[i] * mxx);
            }
        }
    }

    /// Jacobian-vector product: for an input tangent `tz` write `txhat = ∂x̂·tz =
    /// r (tz_c − x̂ mean(x̂ ⊙ tz_c))` (`tz_c = tz − mean tz`) and the output tangent `tn = γ ⊙ txhat`.
    pub fn jvp<T: Float>(
        &self,
        gain: &[T],
        xhat: &[T],
        rstd: &[T],
        tz: &[T],
        txhat: &mut [T],
        tn: &mut [T],
    ) {
        let d = self.dim;
        for ((((tzr, xh), r), txr), tnr) in tz
            .chunks_exact(d)
            .zip(xhat.chunks_exact(d))
            .zip(rstd)
            .zip(txhat.chunks_exact_mut(d))
            .zip(tn.chunks_exact_mut(d))
        {
            let mt = mean(tzr);
            let mut k = T::ZERO;
            for i in 0..d {
                k += xh[i] * (tzr[i] - mt);
            }
            k = k / T::from_usize(d);
            for i in 0..d {
                txr[i] = *r * ((tzr[i] - mt) - xh[i] * k);
                tnr[i] = gain[i] * txr[i];
            }
        }
    }

    /// Reverse pass through the pair (forward, [`jvp`](Self::jvp)): given the adjoints `np` of
    /// the output `n` and `nt` of the output tangent `ṅ`, write the adjoints `zp` of the input
    /// and `zt` of the input tangent, and accumulate `dgain += Σ np ⊙ x̂ + nt ⊙ ẋ̂`,
    /// `dbias += Σ np`. With `q = γ ⊙ nt`, `k = mean(x̂ ⊙ ż_c)`:
    ///
    /// * `zt = r (q − mean q − x̂ mean(q ⊙ x̂))` (the Jacobian is symmetric);
    /// * `X = γ ⊙ np − r k q − r mean(q ⊙ x̂) ż_c` (adjoint of `x̂`),
    ///   `zp = r (X − mean X − x̂ mean(X ⊙ x̂)) − r mean(q ⊙ ẋ̂) x̂` (the last term: through `r`).
    #[allow(clippy::too_many_arguments)]
    pub fn dual_backward<T: Float>(
        &self,
        gain: &[T],
        xhat: &[T],
        rstd: &[T],
        tz: &[T],
        txhat: &[T],
        np: &[T],
        nt: &[T],
        zp: &mut [T],
        zt: &mut [T],
        dgain: &mut [T],
        dbias: &mut [T],
    ) {
        let d = self.dim;
        let nd = T::from_usize(d);
        for (row, &r) in rstd.iter().enumerate() {
            let s = row * d..(row + 1) * d;
            let (xh, tzr, txr) = (&xhat[s.clone()], &tz[s.clone()], &txhat[s.clone()]);
            let (npr, ntr) = (&np[s.clone()], &nt[s.clone()]);
            let (zpr, ztr) = (&mut zp[s.clone()], &mut zt[s]);
            let mt = mean(tzr);
            let (mut k, mut sq, mut sqx, mut sqt) = (T::ZERO, T::ZERO, T::ZERO, T::ZERO);
            for i in 0..d {
                dgain[i] += npr[i] * xh[i] + ntr[i] * txr[i];
                dbias[i] += npr[i];
                let q = gain[i] * ntr[i];
                ztr[i] = q;
                k += xh[i] * (tzr[i] - mt);
                sq += q;
                sqx += q * xh[i];
                sqt += q * txr[i];
            }
            let (k, mq, mqx, mqt) = (k / nd, sq / nd, sqx / nd, sqt / nd);
            let (mut sx, mut sxx) = (T::ZERO, T::ZERO);
            for i in 0..d {
                let q = ztr[i];
                let x = gain[i] * npr[i] - r * k * q - r * mqx * (tzr[i] - mt);
                zpr[i] = x;
                sx += x;
                sxx += x * xh[i];
                ztr[i] = r * (q - mq - xh[i] * mqx);
            }
            let (mx, mxx) = (sx / nd, sxx / nd);
            for i in 0..d {
                zpr[i] = r * (zpr[i] - mx - xh[i] * mxx) - r * mqt * xh[i];
            }
        }
    }
}
