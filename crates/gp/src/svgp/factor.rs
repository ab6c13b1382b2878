//! The `Kzz` factor of an SVGP, computed once for repeated predictions and joint draws at the
//! same parameters ([`SvgpFactor`]), as the deep GP's [`crate::dgp::DgpFactors`].

use super::{Svgp, UnitCache};
use crate::error::{GpError, Result};

/// The factor of `Kzz + jitter·I` (and the forward buffers) for repeated predictions with the
/// same parameters ([`Svgp::factor`]); stale once the parameters change, and then refused.
/// Predictions through it equal the unfactored calls bit for bit (the factor is the same number).
#[derive(Debug, Default)]
pub struct SvgpFactor {
    pub(super) cache: UnitCache,
    /// Parameter version of the model the factor belongs to.
    pub(super) version: u64,
}

impl Svgp {
    /// The `Kzz` factor at the current parameters, for [`Svgp::predict_f_with`] and
    /// [`Svgp::predict_f_full_cov_with`] (valid until the next parameter change; the `_with`
    /// calls refuse a stale factor). Acting on a few inputs then costs O(M² N) instead of an
    /// O(M³) factorisation per call.
    pub fn factor(&self) -> Result<SvgpFactor> {
        let mut cache = UnitCache::default();
        self.unit.factor_kzz(&mut cache)?;
        Ok(SvgpFactor {
            cache,
            version: self.version,
        })
    }

    pub(super) fn check_factor(&self, f: &SvgpFactor) -> Result<()> {
        if f.version != self.version {
            return Err(GpError::InvalidConfig {
                what: "Svgp: stale factor (the parameters changed since Svgp::factor)".into(),
            });
        }
        Ok(())
    }
}
