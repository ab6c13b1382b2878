//! JAX's default PRNG, bit for bit, as far as the notebook's demonstrations use it:
//! `jax.random.PRNGKey(seed)`, `jax.random.split(key)` and
//! `jax.random.choice(key, jnp.arange(n), p=p)` with `jax_enable_x64` (float64 uniforms).
//!
//! Reproducing it lets [`super::demos::simulate`] draw the same episodes as the notebook's
//! `simulate` (which starts from `jax.random.PRNGKey(0)`), as `gprl_envs`' NumPy generator does for
//! Gymnasium's seeded resets. Implemented from JAX's sources (`jax/_src/random/threefry2x32.py`,
//! `prng.py`, `core.py`) with `jax_threefry_partitionable = True`, the default since JAX 0.5:
//!
//! - the Threefry-2x32 block cipher, 20 rounds (Salmon et al. 2011, "Parallel random numbers:
//!   as easy as 1, 2, 3"), rotations `[13, 15, 26, 6]` and `[17, 29, 16, 24]`, key parity
//!   `0x1BD11BDA`;
//! - `PRNGKey(seed) = [seed >> 32, seed & 0xFFFFFFFF]`;
//! - `split(key)[i] = threefry(key, (0, i))` (the counters of `iota_2x32_shape`);
//! - 64 random bits `hi << 32 | lo` with `(hi, lo) = threefry(key, (0, 0))`; a float64 uniform
//!   sets the 52 top bits as the mantissa of a number in `[1, 2)` and subtracts 1;
//! - `choice` with `p` and replacement: `searchsorted(cumsum(p), cumsum(p)[-1] · (1 − u))`.
//!
//! The fixture test checks the first keys and draws against values printed by JAX 0.10.2.

/// A raw Threefry key, `jax.random.PRNGKey`'s two `uint32` words.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ThreefryKey(pub [u32; 2]);

const ROTATIONS: [[u32; 4]; 2] = [[13, 15, 26, 6], [17, 29, 16, 24]];

/// The Threefry-2x32 hash of the counter pair `x` under `key` (JAX's `threefry2x32_p`).
pub fn threefry2x32(key: [u32; 2], x: [u32; 2]) -> [u32; 2] {
    let ks = [key[0], key[1], key[0] ^ key[1] ^ 0x1BD1_1BDA];
    let mut x = [x[0].wrapping_add(ks[0]), x[1].wrapping_add(ks[1])];
    for i in 0..5 {
        for &r in &ROTATIONS[i % 2] {
            x[0] = x[0].wrapping_add(x[1]);
            x[1] = x[1].rotate_left(r) ^ x[0];
        }
        x[0] = x[0].wrapping_add(ks[(i + 1) % 3]);
        x[1] = x[1]
            .wrapping_add(ks[(i + 2) % 3])
            .wrapping_add(i as u32 + 1);
    }
    x
}

impl ThreefryKey {
    /// `jax.random.PRNGKey(seed)`.
    pub fn from_seed(seed: u64) -> Self {
        Self([(seed >> 32) as u32, seed as u32])
    }

    /// `jax.random.split(key)`: two new keys.
    pub fn split(self) -> [ThreefryKey; 2] {
        [
            ThreefryKey(threefry2x32(self.0, [0, 0])),
            ThreefryKey(threefry2x32(self.0, [0, 1])),
        ]
    }

    /// `jax.random.bits(key, dtype=uint64)`.
    pub fn bits64(self) -> u64 {
        let [hi, lo] = threefry2x32(self.0, [0, 0]);
        (u64::from(hi) << 32) | u64::from(lo)
    }

    /// `jax.random.uniform(key, dtype=float64)`, in `[0, 1)`.
    pub fn uniform(self) -> f64 {
        uniform_from_bits(self.bits64())
    }

    /// `jax.random.choice(key, jnp.arange(p.len()), p=p)`.
    pub fn choice(self, p: &[f64]) -> usize {
        choice_with_uniform(p, self.uniform())
    }
}

/// A float64 in `[0, 1)` from 64 random bits, as `jax.random.uniform`: the top 52 bits as the
/// mantissa of `[1, 2)`, minus 1.
pub fn uniform_from_bits(bits: u64) -> f64 {
    f64::from_bits((bits >> 12) | 0x3FF0_0000_0000_0000) - 1.0
}

/// `jax.random.choice`'s draw with replacement from the weights `p` given its uniform `u`: the
/// first index whose cumulative sum reaches `total · (1 − u)` (`jnp.searchsorted`, side left).
pub fn choice_with_uniform(p: &[f64], u: f64) -> usize {
    let total: f64 = p.iter().sum();
    let target = total * (1.0 - u);
    let mut cumulative = 0.0;
    for (i, w) in p.iter().enumerate() {
        cumulative += w;
        if cumulative >= target {
            return i;
        }
    }
    p.len().saturating_sub(1)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Printed by JAX 0.10.2 (x64) for `key = PRNGKey(0)`, then `_, key = split(key)` three
    /// times: the key, `uniform(key, dtype=float64)` and `choice(key, arange(100), p=ones/100)`
    /// (tools/csil_tabular_reference.py --jax-fixture).
    #[test]
    fn matches_jax() {
        let mut key = ThreefryKey::from_seed(0);
        assert_eq!(key.0, [0, 0]);
        let want = [
            ([928_981_903, 3_453_687_069], 0.08062436666431605, 91),
            ([3_968_330_031, 3_923_691_647], 0.8976629765116264, 10),
            ([2_027_008_842, 610_802_124], 0.6000367178103585, 39),
        ];
        let uniform = vec![0.01; 100];
        for (k, u, c) in want {
            key = key.split()[1];
            assert_eq!(key.0, k);
            assert_eq!(key.uniform(), u);
            assert_eq!(key.choice(&uniform), c);
        }
        assert_eq!(ThreefryKey::from_seed(0).choice(&uniform), 58);
        assert_eq!(ThreefryKey::from_seed((7 << 32) | 9).0, [7, 9]);
    }

    #[test]
    fn choice_of_a_one_hot_row_is_its_index() {
        let mut p = vec![0.0; 5];
        p[3] = 1.0;
        for u in [0.0, 0.3, 0.999_999] {
            assert_eq!(choice_with_uniform(&p, u), 3);
        }
    }
}
