//! The one run-time SIMD dispatch of the crate: which instruction-set level the vectorised
//! kernels of `linalg::simd` (and the fused SVGP loops built with its macros) run at, and the
//! `vzeroupper` that every linalg wrapper around faer issues on return.
//!
//! The level is an [`Isa`]: the best one the CPU has is detected once ([`detected_isa`]); the
//! process-wide level starts there, lowered by the environment variable `GPRL_SIMD`
//! (`scalar`, `avx` or `avx2`; read once, at the first kernel call), and can be set with
//! [`set_process_isa`]; [`with_isa`] overrides it on the current thread for the duration of a
//! closure (the tests run every kernel at every level this way). [`isa`] reports the level in
//! effect. A level above what the CPU has is never used: requests are capped at
//! [`detected_isa`].
//!
//! Every level computes the same bits, except `exp` at [`Isa::Avx2Fma`] (fused multiply-adds;
//! within 2 ulp of `f64::exp`, like the other levels).
//!
//! AVX-512 is not a level: its target features (`avx512f`, …) are stable only from Rust 1.89,
//! above the workspace's `rust-version` (1.85). faer's own kernels still use AVX-512 through
//! their own detection.
//!
//! `pulp` (already linked through faer) was considered and not used: its dispatch has no
//! AVX-only level, no process- or thread-wide switch to force a lower level, and the kernels
//! here are plain scalar loops that LLVM vectorises under `#[target_feature]`, which two small
//! macros do with less machinery.

use std::cell::Cell;
use std::sync::atomic::{AtomicU8, Ordering};
use std::sync::OnceLock;

/// A SIMD instruction-set level of the kernels, ordered from the baseline up.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Isa {
    /// The baseline target (x86-64: SSE2), no run-time features.
    Scalar,
    /// AVX (256-bit `f64` vectors, no FMA).
    Avx,
    /// AVX2 and FMA.
    Avx2Fma,
}

impl Isa {
    /// Every level, from the baseline up.
    pub const ALL: [Isa; 3] = [Isa::Scalar, Isa::Avx, Isa::Avx2Fma];

    /// Parses `scalar`, `avx` or `avx2` (also `avx2fma`; case-insensitive).
    pub fn parse(s: &str) -> Option<Isa> {
        match s.trim().to_ascii_lowercase().as_str() {
            "scalar" | "none" | "baseline" => Some(Isa::Scalar),
            "avx" => Some(Isa::Avx),
            "avx2" | "avx2fma" | "avx2+fma" => Some(Isa::Avx2Fma),
            _ => None,
        }
    }

    fn code(self) -> u8 {
        self as u8 + 1
    }

    fn from_code(c: u8) -> Isa {
        match c {
            1 => Isa::Scalar,
            2 => Isa::Avx,
            _ => Isa::Avx2Fma,
        }
    }
}

/// The best level this CPU supports (detected once).
pub fn detected_isa() -> Isa {
    static DETECTED: OnceLock<Isa> = OnceLock::new();
    *DETECTED.get_or_init(detect)
}

/// The levels this CPU can run, from the baseline up (what tests iterate over with [`with_isa`]).
pub fn supported_isas() -> Vec<Isa> {
    Isa::ALL
        .into_iter()
        .filter(|&l| l <= detected_isa())
        .collect()
}

fn detect() -> Isa {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            return Isa::Avx2Fma;
        }
        if std::arch::is_x86_feature_detected!("avx") {
            return Isa::Avx;
        }
    }
    Isa::Scalar
}

/// The process-wide level: 0 until first read, else `Isa::code`.
static PROCESS: AtomicU8 = AtomicU8::new(0);

thread_local! {
    /// This thread's override: 0 for none, else `Isa::code`.
    static THREAD: Cell<u8> = const { Cell::new(0) };
}

#[cold]
fn init_process() -> Isa {
    let env = std::env::var("GPRL_SIMD").ok();
    let want = env.as_deref().and_then(Isa::parse).unwrap_or(Isa::Avx2Fma);
    let isa = want.min(detected_isa());
    // a concurrent `set_process_isa` wins
    match PROCESS.compare_exchange(0, isa.code(), Ordering::Relaxed, Ordering::Relaxed) {
        Ok(_) => isa,
        Err(c) => Isa::from_code(c),
    }
}

/// The level the kernels run at on this thread: the thread's [`with_isa`] override if any,
/// else the process-wide level.
#[inline]
pub fn isa() -> Isa {
    let t = THREAD.with(Cell::get);
    if t != 0 {
        return Isa::from_code(t);
    }
    match PROCESS.load(Ordering::Relaxed) {
        0 => init_process(),
        c => Isa::from_code(c),
    }
}

/// Sets the process-wide level (capped at [`detected_isa`]; overrides `GPRL_SIMD`) and returns
/// the level set. Threads inside [`with_isa`] keep their override.
pub fn set_process_isa(want: Isa) -> Isa {
    let isa = want.min(detected_isa());
    PROCESS.store(isa.code(), Ordering::Relaxed);
    isa
}

/// Runs `f` with the kernels of this thread at `want` (capped at [`detected_isa`]), restoring
/// the previous setting afterwards (also on panic). Other threads are not affected.
pub fn with_isa<R>(want: Isa, f: impl FnOnce() -> R) -> R {
    struct Restore(u8);
    impl Drop for Restore {
        fn drop(&mut self) {
            THREAD.with(|t| t.set(self.0));
        }
    }
    let isa = want.min(detected_isa());
    let _restore = Restore(THREAD.with(|t| t.replace(isa.code())));
    f()
}

#[cfg(test)]
thread_local! {
    /// The variant the last dispatched kernel on this thread ran (tests only).
    static RAN: Cell<u8> = const { Cell::new(0) };
}

/// Records that a kernel ran its `isa` variant (tests only; a no-op otherwise).
#[inline(always)]
pub(crate) fn note_ran(_isa: Isa) {
    #[cfg(test)]
    RAN.with(|r| r.set(_isa.code()));
}

/// The variant the last dispatched kernel on this thread ran, if any (tests only).
#[cfg(test)]
pub(crate) fn last_ran() -> Option<Isa> {
    match RAN.with(|r| r.replace(0)) {
        0 => None,
        c => Some(Isa::from_code(c)),
    }
}

/// Clears the upper halves of the SIMD registers (`vzeroupper`) when the CPU has AVX.
///
/// faer's AVX / AVX-512 kernels return with dirty upper register state; on this workplace's
/// Xeon (AVX-512) every later non-VEX SSE instruction — all scalar `f64` code built for the
/// baseline x86-64 target, e.g. `f64::exp` loops — then pays a transition penalty: measured 25×
/// slower (an `exp` over a 2000×2000 matrix: 1.3 s instead of 52 ms). Every linalg function that
/// calls faer calls this before returning, so code outside linalg needs no care as long as it
/// reaches faer through linalg. Keyed on the CPU ([`detected_isa`]), not on the kernel level,
/// since faer dispatches on its own. A no-op elsewhere.
#[inline]
pub(crate) fn clear_simd_upper() {
    #[cfg(target_arch = "x86_64")]
    {
        if detected_isa() >= Isa::Avx {
            // SAFETY: the CPU supports AVX (detected), which is all vzeroupper needs.
            unsafe { vzeroupper() }
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
unsafe fn vzeroupper() {
    std::arch::x86_64::_mm256_zeroupper();
}

/// Defines `$vis fn $name(args)` that runs `$body` compiled for the level [`isa`] reports:
/// AVX2 (no FMA contraction: the body has no `mul_add`), AVX, or the baseline target. The body
/// is written so that every variant computes the same bits.
macro_rules! multiversion {
    ($(#[$meta:meta])* $vis:vis fn $name:ident($($arg:ident : $ty:ty),* $(,)?) $(-> $ret:ty)? $body:block) => {
        $(#[$meta])*
        #[allow(clippy::too_many_arguments)]
        $vis fn $name($($arg: $ty),*) $(-> $ret)? {
            #[inline(always)]
            #[allow(clippy::too_many_arguments)]
            fn body($($arg: $ty),*) $(-> $ret)? $body
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx2")]
                #[allow(clippy::too_many_arguments)]
                unsafe fn avx2($($arg: $ty),*) $(-> $ret)? {
                    body($($arg),*)
                }
                #[target_feature(enable = "avx")]
                #[allow(clippy::too_many_arguments)]
                unsafe fn avx($($arg: $ty),*) $(-> $ret)? {
                    body($($arg),*)
                }
                let isa = $crate::linalg::dispatch::isa();
                $crate::linalg::dispatch::note_ran(isa);
                match isa {
                    // SAFETY: `isa()` never exceeds what the CPU supports.
                    $crate::linalg::dispatch::Isa::Avx2Fma => return unsafe { avx2($($arg),*) },
                    // SAFETY: as above.
                    $crate::linalg::dispatch::Isa::Avx => return unsafe { avx($($arg),*) },
                    $crate::linalg::dispatch::Isa::Scalar => {}
                }
            }
            #[cfg(not(target_arch = "x86_64"))]
            $crate::linalg::dispatch::note_ran($crate::linalg::dispatch::Isa::Scalar);
            body($($arg),*)
        }
    };
}
pub(crate) use multiversion;

/// Runs `$body` (which may use `FMA` as a const bool) with `FMA = true` compiled for AVX2 + FMA
/// at [`Isa::Avx2Fma`], else with `FMA = false` compiled for AVX or the baseline target. Unlike
/// [`multiversion`] the FMA variant may differ in the last bit.
macro_rules! multiversion_fma {
    ($(#[$meta:meta])* $vis:vis fn $name:ident($($arg:ident : $ty:ty),* $(,)?) $body:block) => {
        $(#[$meta])*
        $vis fn $name($($arg: $ty),*) {
            #[inline(always)]
            fn body<const FMA: bool>($($arg: $ty),*) $body
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx2,fma")]
                unsafe fn avx2_fma($($arg: $ty),*) {
                    body::<true>($($arg),*)
                }
                #[target_feature(enable = "avx")]
                unsafe fn avx($($arg: $ty),*) {
                    body::<false>($($arg),*)
                }
                let isa = $crate::linalg::dispatch::isa();
                $crate::linalg::dispatch::note_ran(isa);
                match isa {
                    // SAFETY: `isa()` never exceeds what the CPU supports.
                    $crate::linalg::dispatch::Isa::Avx2Fma => return unsafe { avx2_fma($($arg),*) },
                    // SAFETY: as above.
                    $crate::linalg::dispatch::Isa::Avx => return unsafe { avx($($arg),*) },
                    $crate::linalg::dispatch::Isa::Scalar => {}
                }
            }
            #[cfg(not(target_arch = "x86_64"))]
            $crate::linalg::dispatch::note_ran($crate::linalg::dispatch::Isa::Scalar);
            body::<false>($($arg),*)
        }
    };
}
pub(crate) use multiversion_fma;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn levels_parse_and_order() {
        assert_eq!(Isa::parse("scalar"), Some(Isa::Scalar));
        assert_eq!(Isa::parse(" AVX "), Some(Isa::Avx));
        assert_eq!(Isa::parse("avx2"), Some(Isa::Avx2Fma));
        assert_eq!(Isa::parse("sse9"), None);
        assert!(Isa::Scalar < Isa::Avx && Isa::Avx < Isa::Avx2Fma);
        for l in Isa::ALL {
            assert_eq!(Isa::from_code(l.code()), l);
        }
    }

    #[test]
    fn with_isa_overrides_this_thread_and_restores() {
        let before = isa();
        assert!(before <= detected_isa());
        with_isa(Isa::Scalar, || {
            assert_eq!(isa(), Isa::Scalar);
            with_isa(Isa::Avx2Fma, || assert_eq!(isa(), detected_isa()));
            assert_eq!(isa(), Isa::Scalar);
            // other threads keep the process level
            let other = std::thread::spawn(isa).join().unwrap();
            assert_eq!(other, before);
        });
        assert_eq!(isa(), before);
        let r = std::panic::catch_unwind(|| with_isa(Isa::Scalar, || panic!("boom")));
        assert!(r.is_err());
        assert_eq!(isa(), before);
    }

    multiversion! {
        /// Doubles `x` (tests only: which variant ran is recorded by the macro).
        fn twice(x: f64) -> f64 {
            2.0 * x
        }
    }

    #[test]
    fn forcing_scalar_runs_the_baseline_variant() {
        for l in Isa::ALL {
            with_isa(l, || {
                assert_eq!(twice(1.5), 3.0);
                assert_eq!(last_ran(), Some(l.min(detected_isa())));
            });
        }
    }
}
