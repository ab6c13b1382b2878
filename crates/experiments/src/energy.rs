//! Energy, where the machine exposes it: the CPU package counters of Linux's powercap interface
//! (Intel RAPL / AMD RAPL, `/sys/class/powercap/intel-rapl:N/energy_uj`), as the thesis' Tables
//! 4.2 / 4.4 report energy per run. Machines without the counters (most containers and VMs) give
//! `None`, shown as 'n/a'.
//!
//! Only the top-level package domains (`intel-rapl:N`, not the `intel-rapl:N:M` sub-domains,
//! which the package already contains) are summed; a counter that wrapped past
//! `max_energy_range_uj` is unwrapped. The reading covers the whole package, so runs executed in
//! parallel each see the energy of all of them (an upper bound per run, like peak memory).

use std::path::{Path, PathBuf};

/// The default powercap root.
pub const POWERCAP_ROOT: &str = "/sys/class/powercap";

#[derive(Clone, Debug)]
struct Domain {
    counter: PathBuf,
    max_uj: u64,
    start_uj: u64,
}

/// A running energy measurement over the package domains found under a powercap root.
#[derive(Clone, Debug)]
pub struct EnergyMeter {
    domains: Vec<Domain>,
}

fn read_u64(p: &Path) -> Option<u64> {
    std::fs::read_to_string(p).ok()?.trim().parse().ok()
}

impl EnergyMeter {
    /// Start measuring on this machine; `None` where no package counter is readable.
    pub fn start() -> Option<Self> {
        Self::start_at(Path::new(POWERCAP_ROOT))
    }

    /// Start measuring with the counters under `root` (a powercap directory).
    pub fn start_at(root: &Path) -> Option<Self> {
        let mut domains = Vec::new();
        let mut entries: Vec<PathBuf> = std::fs::read_dir(root)
            .ok()?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .collect();
        entries.sort();
        for dir in entries {
            let name = dir.file_name().and_then(|n| n.to_str()).unwrap_or("");
            // Package domains only: "intel-rapl:0" (one colon), not "intel-rapl:0:1".
            let is_package = name
                .strip_prefix("intel-rapl:")
                .or_else(|| name.strip_prefix("amd-rapl:"))
                .is_some_and(|rest| !rest.is_empty() && !rest.contains(':'));
            if !is_package {
                continue;
            }
            let counter = dir.join("energy_uj");
            let (Some(start_uj), Some(max_uj)) = (
                read_u64(&counter),
                read_u64(&dir.join("max_energy_range_uj")),
            ) else {
                continue;
            };
            domains.push(Domain {
                counter,
                max_uj,
                start_uj,
            });
        }
        (!domains.is_empty()).then_some(Self { domains })
    }

    /// Energy (kJ) used by the packages since [`EnergyMeter::start`]; `None` if a counter
    /// became unreadable.
    pub fn kj_since_start(&self) -> Option<f64> {
        let mut uj = 0u128;
        for d in &self.domains {
            let now = read_u64(&d.counter)?;
            uj += if now >= d.start_uj {
                (now - d.start_uj) as u128
            } else {
                // Wrapped once past max_energy_range_uj.
                (d.max_uj.saturating_sub(d.start_uj) + now) as u128
            };
        }
        Some(uj as f64 * 1e-9)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn domain(root: &Path, name: &str, energy: u64, max: u64) {
        let d = root.join(name);
        std::fs::create_dir_all(&d).unwrap();
        std::fs::write(d.join("energy_uj"), format!("{energy}\n")).unwrap();
        std::fs::write(d.join("max_energy_range_uj"), format!("{max}\n")).unwrap();
    }

    #[test]
    fn sums_package_domains_unwraps_and_skips_subdomains() {
        let root = std::env::temp_dir().join(format!("gprl-energy-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        domain(&root, "intel-rapl:0", 1_000_000, 10_000_000);
        domain(&root, "intel-rapl:0:0", 500, 10_000_000);
        domain(&root, "intel-rapl:1", 9_000_000, 10_000_000);
        let m = EnergyMeter::start_at(&root).unwrap();
        assert_eq!(m.domains.len(), 2);
        // Package 0 uses 2 J; package 1 wraps: 1 J to the top, then 0.5 J.
        std::fs::write(root.join("intel-rapl:0/energy_uj"), "3000000").unwrap();
        std::fs::write(root.join("intel-rapl:0:0/energy_uj"), "9999999").unwrap();
        std::fs::write(root.join("intel-rapl:1/energy_uj"), "500000").unwrap();
        let kj = m.kj_since_start().unwrap();
        assert!((kj - 3.5e-3).abs() < 1e-12, "{kj}");
        std::fs::remove_dir_all(&root).unwrap();
        assert!(m.kj_since_start().is_none());
    }

    #[test]
    fn no_counters_means_none() {
        assert!(EnergyMeter::start_at(Path::new("/no/such/powercap")).is_none());
    }
}
