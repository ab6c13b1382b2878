//! Seeding: one independent random stream per named component of a run, derived from its seed.

/// Derive an independent seed for a named component from the run seed (SplitMix64 of a hash).
///
/// The components of a run (`"env"`, `"agent"`, `"eval"`, `"solve"`, `"model0"`, ...) each get
/// their own seed, so adding a component never shifts another one's random stream.
pub fn derive_seed(seed: u64, component: &str) -> u64 {
    let mut h: u64 = 0xcbf29ce484222325;
    for b in component.bytes() {
        h = (h ^ b as u64).wrapping_mul(0x100000001b3);
    }
    let mut z = seed ^ h;
    z = z.wrapping_add(0x9e3779b97f4a7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58476d1ce4e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d049bb133111eb);
    z ^ (z >> 31)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn components_get_distinct_stable_seeds() {
        assert_ne!(derive_seed(0, "env"), derive_seed(0, "agent"));
        assert_ne!(derive_seed(0, "env"), derive_seed(1, "env"));
        assert_eq!(derive_seed(7, "eval"), derive_seed(7, "eval"));
    }
}
