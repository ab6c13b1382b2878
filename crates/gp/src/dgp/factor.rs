//! Every unit's `Kzz` factor, computed once for repeated predictions and joint draws at the same
//! parameters ([`DgpFactors`]).

use super::{DeepGp, Pass};
use crate::error::{GpError, Result};
use crate::svgp::UnitCache;

/// Every unit's factor of `Kzz + jitter·I` for repeated predictions and joint draws with the
/// same parameters ([`DeepGp::factor`]); stale once the parameters change. Results computed
/// through it are identical to the unfactored calls (the factor is the same number).
#[derive(Debug, Default)]
pub struct DgpFactors {
    pub(super) pass: Pass,
    /// Parameter version of the model these factors belong to.
    pub(super) version: u64,
}

impl DeepGp {
    /// Every unit's `Kzz` factor at the current parameters, for [`DeepGp::predict_samples_with`],
    /// [`DeepGp::predict_f_with`] and [`DeepGp::sample_joint_with`] (valid until the next
    /// parameter change; the `_with` calls refuse stale factors).
    pub fn factor(&self) -> Result<DgpFactors> {
        let caches = self
            .layers
            .iter()
            .map(|units| {
                units
                    .iter()
                    .map(|u| {
                        let mut c = UnitCache::default();
                        u.factor_kzz(&mut c)?;
                        Ok(c)
                    })
                    .collect::<Result<Vec<_>>>()
            })
            .collect::<Result<Vec<_>>>()?;
        let pass = Pass {
            caches,
            ..Pass::default()
        };
        Ok(DgpFactors {
            pass,
            version: self.version,
        })
    }

    pub(super) fn check_factors(&self, f: &DgpFactors) -> Result<()> {
        if f.version != self.version {
            return Err(GpError::InvalidConfig {
                what: "DeepGp: stale factors (the parameters changed since DeepGp::factor)".into(),
            });
        }
        Ok(())
    }
}
