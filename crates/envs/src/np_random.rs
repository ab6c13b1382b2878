//! NumPy's default generator, bit for bit: `np.random.default_rng(seed)` =
//! `Generator(PCG64(SeedSequence(seed)))`, which is what Gymnasium's `reset(seed=...)` uses
//! (`gymnasium.utils.seeding.np_random`).
//!
//! With it, `reset(Some(seed))` gives exactly the starting state Gymnasium gives for the same seed.
//! Only what the environments need is here: [`NpRandom::next_u64`], [`NpRandom::next_double`] and
//! [`NpRandom::uniform`].
//!
//! Sources: NumPy `numpy/random/bit_generator.pyx` (`SeedSequence`, after M. E. O'Neill's
//! `randutils` seed_seq), `numpy/random/src/pcg64/pcg64.{c,h}` (PCG XSL-RR 128/64) and
//! `numpy/random/src/distributions/distributions.c` (`next_double`, `random_uniform`).

const INIT_A: u32 = 0x43b0_d7e5;
const MULT_A: u32 = 0x931e_8875;
const INIT_B: u32 = 0x8b51_f9dd;
const MULT_B: u32 = 0x58f3_8ded;
const MIX_MULT_L: u32 = 0xca01_f9dd;
const MIX_MULT_R: u32 = 0x4973_f715;
const XSHIFT: u32 = 16;
const POOL_SIZE: usize = 4;

/// PCG64's 128-bit LCG multiplier (`PCG_DEFAULT_MULTIPLIER_128`).
const PCG_MULT: u128 = (2_549_297_995_355_413_924u128 << 64) + 4_865_540_595_714_422_341u128;

/// `SeedSequence(seed).generate_state(n_words, np.uint32)` for a non-negative integer seed.
pub fn seed_sequence_state(seed: u64, n_words: usize) -> Vec<u32> {
    // _coerce_to_uint32_array: little-endian 32-bit words, at least one.
    let entropy: Vec<u32> = if seed >> 32 == 0 {
        vec![seed as u32]
    } else {
        vec![seed as u32, (seed >> 32) as u32]
    };
    let mut hash_const = INIT_A;
    let hashmix = |value: u32, hc: &mut u32| -> u32 {
        let mut v = value ^ *hc;
        *hc = hc.wrapping_mul(MULT_A);
        v = v.wrapping_mul(*hc);
        v ^ (v >> XSHIFT)
    };
    let mix = |x: u32, y: u32| -> u32 {
        let r = MIX_MULT_L
            .wrapping_mul(x)
            .wrapping_sub(MIX_MULT_R.wrapping_mul(y));
        r ^ (r >> XSHIFT)
    };
    let mut pool = [0u32; POOL_SIZE];
    for (i, p) in pool.iter_mut().enumerate() {
        *p = hashmix(entropy.get(i).copied().unwrap_or(0), &mut hash_const);
    }
    for i_src in 0..POOL_SIZE {
        for i_dst in 0..POOL_SIZE {
            if i_src != i_dst {
                let h = hashmix(pool[i_src], &mut hash_const);
                pool[i_dst] = mix(pool[i_dst], h);
            }
        }
    }
    // (entropy longer than the pool would be mixed in here; a u64 seed has at most 2 words)
    let mut hc = INIT_B;
    (0..n_words)
        .map(|i| {
            let mut v = pool[i % POOL_SIZE] ^ hc;
            hc = hc.wrapping_mul(MULT_B);
            v = v.wrapping_mul(hc);
            v ^ (v >> XSHIFT)
        })
        .collect()
}

/// NumPy's `PCG64` bit generator (XSL-RR output), seeded as `PCG64(SeedSequence(seed))`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct NpRandom {
    state: u128,
    inc: u128,
}

impl NpRandom {
    /// `np.random.default_rng(seed)`.
    pub fn new(seed: u64) -> Self {
        let w = seed_sequence_state(seed, 8);
        let u = |k: usize| (w[2 * k] as u64) | ((w[2 * k + 1] as u64) << 32);
        // pcg64_set_seed(state, &val[0], &val[2]): PCG_128BIT_CONSTANT(high, low)
        let init_state = ((u(0) as u128) << 64) | u(1) as u128;
        let init_seq = ((u(2) as u128) << 64) | u(3) as u128;
        let mut r = Self {
            state: 0,
            inc: (init_seq << 1) | 1,
        };
        r.step();
        r.state = r.state.wrapping_add(init_state);
        r.step();
        r
    }

    fn step(&mut self) {
        self.state = self.state.wrapping_mul(PCG_MULT).wrapping_add(self.inc);
    }

    /// `bit_generator.random_raw()`: the next 64-bit output.
    pub fn next_u64(&mut self) -> u64 {
        self.step();
        let s = self.state;
        let x = ((s >> 64) as u64) ^ (s as u64);
        x.rotate_right((s >> 122) as u32)
    }

    /// `next_double`: a uniform double in [0, 1) from the top 53 bits.
    pub fn next_double(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / 9_007_199_254_740_992.0)
    }

    /// `Generator.uniform(low, high)`: `low + (high - low) * next_double()`.
    pub fn uniform(&mut self, low: f64, high: f64) -> f64 {
        low + (high - low) * self.next_double()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Reference numbers from NumPy 2.4 (tools/.venv):
    /// `np.random.SeedSequence(s).generate_state(4)` and
    /// `np.random.default_rng(s).bit_generator.random_raw(2)`.
    #[test]
    fn matches_numpy() {
        assert_eq!(
            seed_sequence_state(0, 4),
            vec![2_968_811_710, 3_677_149_159, 745_650_761, 2_884_920_346]
        );
        let mut r = NpRandom::new(0);
        assert_eq!(r.next_u64(), 11_749_869_230_777_074_271);
        assert_eq!(r.next_u64(), 4_976_686_463_289_251_617);
        let mut r = NpRandom::new(5_000_000_000);
        assert_eq!(r.next_u64(), 13_612_822_108_948_717_442);
        // np.random.default_rng(42).uniform(-0.05, 0.05, 4)[0]
        let mut r = NpRandom::new(42);
        assert!((r.uniform(-0.05, 0.05) - 0.0273956).abs() < 1e-7);
    }
}
