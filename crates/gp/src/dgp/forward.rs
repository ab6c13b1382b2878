//! The forward pass: every layer's units on the previous layer's output, hidden outputs drawn by
//! the reparameterisation trick `F_l = μ_l + √σ²_l ∘ ε_l` (Salimbeni & Deisenroth 2017, eq. 7).

use faer::{Mat, MatRef};
use rand::RngCore;
use rand_distr::{Distribution, StandardNormal};

use super::{ensure, DeepGp, Pass};
use crate::error::{check_dim, GpError, Result};
use crate::svgp::UnitCache;

/// Where a forward pass gets every unit's factor of `Kzz + jitter·I`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Kzz {
    /// Each unit factors afresh (training: the parameters change from step to step).
    Factor,
    /// The pass's caches already hold the factors ([`DeepGp::factor`]); they are reused.
    Cached,
}

/// What a hidden layer hands on to the next layer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Hidden {
    /// A draw `μ + √σ² ∘ ε`, with `ε` standard normals from the pass's RNG.
    Sample,
    /// Its predictive mean (`ε = 0`, the RNG untouched): mean propagation.
    Mean,
}

impl DeepGp {
    /// Forward pass with `s` samples, standard normals drawn from `rng` (when `hidden` is
    /// [`Hidden::Sample`]). Leaves the final layer's (mean, var) over `rows·s` rows (`rows` if
    /// there is a single layer), sample-major, in `pass.caches[L−1][0]`. With [`Kzz::Cached`],
    /// the caches already hold every unit's `Kzz` factor ([`DeepGp::factor`]) and it is reused
    /// instead of recomputed.
    pub(super) fn forward(
        &self,
        x: MatRef<'_, f64>,
        s: usize,
        pass: &mut Pass,
        rng: &mut dyn RngCore,
        kzz: Kzz,
        hidden: Hidden,
    ) -> Result<()> {
        check_dim(
            "DeepGp",
            "columns of x",
            self.layers[0][0].input_dim(),
            x.ncols(),
        )?;
        let nl = self.layers.len();
        pass.caches.resize_with(nl, Vec::new);
        pass.f
            .resize_with(nl.saturating_sub(1), || Mat::zeros(0, 0));
        pass.eps
            .resize_with(nl.saturating_sub(1), || Mat::zeros(0, 0));
        let b = x.nrows();
        for l in 0..nl {
            let units = &self.layers[l];
            if kzz == Kzz::Cached && pass.caches[l].len() != units.len() {
                return Err(GpError::InvalidConfig {
                    what: "DeepGp: factors do not match the layers".into(),
                });
            }
            pass.caches[l].resize_with(units.len(), UnitCache::default);
            {
                let (prev, _) = pass.f.split_at(l);
                let input: MatRef<'_, f64> = if l == 0 { x } else { prev[l - 1].as_ref() };
                for (u, c) in units.iter().zip(pass.caches[l].iter_mut()) {
                    match kzz {
                        Kzz::Cached => u.forward_with_factor(input, c)?,
                        Kzz::Factor => u.forward(input, c)?,
                    }
                }
            }
            if l + 1 < nl {
                let rows_in = if l == 0 { b } else { b * s };
                let h = units.len();
                ensure(&mut pass.f[l], b * s, h);
                ensure(&mut pass.eps[l], b * s, h);
                for j in 0..h {
                    let c = &pass.caches[l][j];
                    let ec = pass.eps[l].col_as_slice_mut(j);
                    for v in ec.iter_mut() {
                        *v = match hidden {
                            Hidden::Sample => StandardNormal.sample(rng),
                            Hidden::Mean => 0.0,
                        };
                    }
                    let fc = pass.f[l].col_as_slice_mut(j);
                    for r in 0..b * s {
                        let src = if rows_in == b { r % b } else { r };
                        fc[r] = c.mean[src] + c.var[src].max(1e-12).sqrt() * ec[r];
                    }
                }
            }
        }
        Ok(())
    }
}
