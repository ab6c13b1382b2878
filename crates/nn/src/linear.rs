//! A dense affine layer `y = x W + b` (`torch.nn.Linear`), batched, through faer's gemm.
//!
//! The weight is stored `[fan_in, fan_out]` row-major, i.e. PyTorch's `weight` (`[out, in]`)
//! transposed, so that a row-major batch `x` (`[batch, fan_in]`) multiplies it directly.

use crate::float::mat;
use crate::Float;
use faer::Accum;

/// Shape of a dense layer; its parameters live in the caller's flat parameter vector.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Linear {
    /// Input width.
    pub fan_in: usize,
    /// Output width.
    pub fan_out: usize,
}

impl Linear {
    /// Number of parameters (`fan_in · fan_out + fan_out`).
    pub fn num_params(&self) -> usize {
        self.fan_in * self.fan_out + self.fan_out
    }

    /// `out = x W + b` for `batch = x.len() / fan_in` rows: `out` is refilled with the bias rows,
    /// then the product is accumulated into it (one gemm, `Accum::Add`).
    pub fn forward<T: Float>(&self, w: &[T], b: &[T], x: &[T], out: &mut Vec<T>) {
        let (fi, fo) = (self.fan_in, self.fan_out);
        let batch = x.len() / fi.max(1);
        out.clear();
        for _ in 0..batch {
            out.extend_from_slice(b);
        }
        T::gemm(out, mat(x, batch, fi), mat(w, fi, fo), Accum::Add);
    }

    /// Tangent of the output for an input tangent `tx` (no bias): `out = tx W`.
    pub fn tangent<T: Float>(&self, w: &[T], tx: &[T], out: &mut Vec<T>) {
        let (fi, fo) = (self.fan_in, self.fan_out);
        let batch = tx.len() / fi.max(1);
        out.clear();
        out.resize(batch * fo, T::ZERO);
        T::gemm(out, mat(tx, batch, fi), mat(w, fi, fo), Accum::Replace);
    }

    /// Weight gradient `dw (=|+=) xᵀ dy` (`[fan_in, fan_out]`).
    pub fn grad_weight<T: Float>(&self, x: &[T], dy: &[T], dw: &mut [T], accum: Accum) {
        let (fi, fo) = (self.fan_in, self.fan_out);
        let batch = dy.len() / fo.max(1);
        T::gemm(dw, mat(x, batch, fi).transpose(), mat(dy, batch, fo), accum);
    }

    /// Bias gradient `db = Σ_rows dy` (overwritten; rows summed in order).
    pub fn grad_bias<T: Float>(&self, dy: &[T], db: &mut [T]) {
        db.iter_mut().for_each(|v| *v = T::ZERO);
        for row in dy.chunks_exact(self.fan_out) {
            for (d, g) in db.iter_mut().zip(row) {
                *d += *g;
            }
        }
    }

    /// Input gradient `dx = dy Wᵀ` (`[batch, fan_in]`, overwritten and resized).
    pub fn grad_input<T: Float>(&self, w: &[T], dy: &[T], dx: &mut Vec<T>) {
        let (fi, fo) = (self.fan_in, self.fan_out);
        let batch = dy.len() / fo.max(1);
        dx.clear();
        dx.resize(batch * fi, T::ZERO);
        T::gemm(
            dx,
            mat(dy, batch, fo),
            mat(w, fi, fo).transpose(),
            Accum::Replace,
        );
    }
}
