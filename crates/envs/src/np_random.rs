//! NumPy's default generator, bit for bit (shared by every env that reproduces Gymnasium's seeded
//! draws): `np.random.Generator(np.random.PCG64(SeedSequence(seed)))`.
//!
//! Gymnasium seeds every env with `gymnasium.utils.seeding.np_random(seed)`, which is exactly this
//! generator. Reproducing it lets `LunarLander::reset(Some(seed))` draw the same terrain, initial
//! force, wind offsets and engine dispersion as Gymnasium's `env.reset(seed=seed)`.
//!
//! Implemented from NumPy 2.x sources: `numpy/random/bit_generator.pyx` (`SeedSequence`:
//! `mix_entropy`, `generate_state`), `numpy/random/src/pcg64/pcg64.h` (PCG64 XSL-RR 128/64,
//! `pcg64_set_seed`, the `has_uint32` half-word buffer) and `numpy/random/src/distributions/`
//! (`random_standard_uniform` = 53-bit double, `random_bounded_uint64_fill` with Lemire's method).

use crate::error::{EnvError, Result};

const INIT_A: u32 = 0x43b0_d7e5;
const MULT_A: u32 = 0x931e_8875;
const INIT_B: u32 = 0x8b51_f9dd;
const MULT_B: u32 = 0x58f3_8ded;
const MIX_MULT_L: u32 = 0xca01_f9dd;
const MIX_MULT_R: u32 = 0x4973_f715;
const XSHIFT: u32 = 16;
const POOL_SIZE: usize = 4;
const PCG_MULT: u128 = 0x2360_ED05_1FC6_5DA4_4385_DF64_9FCC_F645;

fn hashmix(value: u32, hash_const: &mut u32) -> u32 {
    let mut v = value ^ *hash_const;
    *hash_const = hash_const.wrapping_mul(MULT_A);
    v = v.wrapping_mul(*hash_const);
    v ^ (v >> XSHIFT)
}

fn mix(x: u32, y: u32) -> u32 {
    let r = MIX_MULT_L
        .wrapping_mul(x)
        .wrapping_sub(MIX_MULT_R.wrapping_mul(y));
    r ^ (r >> XSHIFT)
}

/// `SeedSequence(seed).generate_state(4, np.uint64)`.
fn seed_sequence_state(seed: u64) -> [u64; 4] {
    // _coerce_to_uint32_array: little-endian 32-bit words, at least one.
    let mut entropy = vec![seed as u32];
    if seed >> 32 != 0 {
        entropy.push((seed >> 32) as u32);
    }
    let mut pool = [0u32; POOL_SIZE];
    let mut hash_const = INIT_A;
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
    // (entropy never exceeds the pool for a u64 seed, so the third mixing loop is empty)
    let mut hash_const = INIT_B;
    let mut words = [0u32; 8];
    for (i, w) in words.iter_mut().enumerate() {
        let mut v = pool[i % POOL_SIZE] ^ hash_const;
        hash_const = hash_const.wrapping_mul(MULT_B);
        v = v.wrapping_mul(hash_const);
        *w = v ^ (v >> XSHIFT);
    }
    let mut out = [0u64; 4];
    for (k, o) in out.iter_mut().enumerate() {
        *o = words[2 * k] as u64 | ((words[2 * k + 1] as u64) << 32);
    }
    out
}

/// The saved state of an [`NpRandom`]: PCG64's 128-bit state and increment (high word first) and
/// the buffered half of a 64-bit draw (NumPy's `has_uint32` / `uinteger`).
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct RngState {
    /// The 128-bit LCG state, `[high, low]`.
    pub state: [u64; 2],
    /// The 128-bit increment (odd), `[high, low]`.
    pub inc: [u64; 2],
    /// Whether a 32-bit half is buffered.
    pub has_u32: bool,
    /// The buffered 32-bit half.
    pub u32_buf: u32,
}

/// NumPy's `default_rng(seed)` (PCG64 seeded through `SeedSequence`), with the draws Gymnasium's
/// LunarLander uses: [`random`](Self::random), [`uniform`](Self::uniform) and
/// [`integers`](Self::integers). Same seed → the same numbers as NumPy.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct NpRandom {
    state: u128,
    inc: u128,
    has_u32: bool,
    u32_buf: u32,
}

impl NpRandom {
    /// `np.random.default_rng(seed)`.
    pub fn new(seed: u64) -> Self {
        let v = seed_sequence_state(seed);
        let initstate = ((v[0] as u128) << 64) | v[1] as u128;
        let initseq = ((v[2] as u128) << 64) | v[3] as u128;
        let mut r = Self {
            state: 0,
            inc: (initseq << 1) | 1,
            has_u32: false,
            u32_buf: 0,
        };
        r.step();
        r.state = r.state.wrapping_add(initstate);
        r.step();
        r
    }

    fn step(&mut self) {
        self.state = self.state.wrapping_mul(PCG_MULT).wrapping_add(self.inc);
    }

    /// The generator's full state, for a resumable run's checkpoint
    /// ([`crate::Env::rng_state`]).
    pub fn to_state(&self) -> RngState {
        let split = |x: u128| [(x >> 64) as u64, x as u64];
        RngState {
            state: split(self.state),
            inc: split(self.inc),
            has_u32: self.has_u32,
            u32_buf: self.u32_buf,
        }
    }

    /// The generator [`to_state`](Self::to_state) saved; an even increment (no PCG64 stream
    /// has one) is an error.
    pub fn from_state(s: &RngState) -> Result<Self> {
        let join = |w: [u64; 2]| ((w[0] as u128) << 64) | w[1] as u128;
        let inc = join(s.inc);
        if inc & 1 == 0 {
            return Err(EnvError::InvalidOption {
                name: "rng_state",
                value: format!("{:?}", s.inc),
                why: "a PCG64 increment is odd".into(),
            });
        }
        Ok(Self {
            state: join(s.state),
            inc,
            has_u32: s.has_u32,
            u32_buf: s.u32_buf,
        })
    }

    /// Next raw 64-bit output (`bit_generator.random_raw()`).
    pub fn next_u64(&mut self) -> u64 {
        self.step();
        let s = self.state;
        let xorshifted = ((s >> 64) as u64) ^ (s as u64);
        let rot = (s >> 122) as u32;
        xorshifted.rotate_right(rot)
    }

    /// Next 32-bit output: halves of one 64-bit draw, low half first (NumPy's buffering).
    pub fn next_u32(&mut self) -> u32 {
        if self.has_u32 {
            self.has_u32 = false;
            return self.u32_buf;
        }
        let n = self.next_u64();
        self.has_u32 = true;
        self.u32_buf = (n >> 32) as u32;
        n as u32
    }

    /// `Generator.random()`: a double in [0, 1) with 53 random bits.
    pub fn random(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / 9_007_199_254_740_992.0)
    }

    /// `Generator.uniform(low, high)`: `low + (high - low) * random()`.
    pub fn uniform(&mut self, low: f64, high: f64) -> f64 {
        low + (high - low) * self.random()
    }

    /// `Generator.integers(low, high)` (int64, `high` exclusive). Requires `high - low <= 2^32`
    /// (ranges this env uses); wider ranges fall back to rejection on 64-bit draws.
    pub fn integers(&mut self, low: i64, high: i64) -> i64 {
        if high <= low + 1 {
            return low;
        }
        let rng = (high - low - 1) as u64;
        let v = if rng == 0xFFFF_FFFF {
            self.next_u32() as u64
        } else if rng < 0xFFFF_FFFF {
            // buffered_bounded_lemire_uint32
            let rng_excl = rng as u32 + 1;
            let mut m = self.next_u32() as u64 * rng_excl as u64;
            let mut leftover = m as u32;
            if leftover < rng_excl {
                let threshold = (u32::MAX - rng as u32) % rng_excl;
                while leftover < threshold {
                    m = self.next_u32() as u64 * rng_excl as u64;
                    leftover = m as u32;
                }
            }
            m >> 32
        } else {
            // bounded_lemire_uint64
            let rng_excl = rng.wrapping_add(1);
            let mut m = self.next_u64() as u128 * rng_excl as u128;
            let mut leftover = m as u64;
            if leftover < rng_excl {
                let threshold = (u64::MAX - rng) % rng_excl;
                while leftover < threshold {
                    m = self.next_u64() as u128 * rng_excl as u128;
                    leftover = m as u64;
                }
            }
            (m >> 64) as u64
        };
        low.wrapping_add(v as i64)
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
