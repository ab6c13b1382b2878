//! `vzeroupper` after faer's AVX-512 kernels.
//!
//! faer's x86 GEMM kernels (private-gemm-x86, selected at run time on AVX-512 machines) return
//! with the upper halves of the vector registers dirty. The rest of the crate is compiled for
//! baseline x86-64, i.e. legacy-SSE encoded, and on Intel cores every SSE instruction executed
//! in that state pays a merge penalty: measured on this project's Xeon (Sapphire Rapids), an
//! `exp` loop over 262 144 values takes 1.1 ms normally and 57 ms right after a faer GEMM.
//! [`clear_upper_simd`] issues `vzeroupper` (when the CPU has AVX) and is called after the
//! faer calls on the SVGP / deep GP hot paths.

#[cfg(target_arch = "x86_64")]
fn has_avx() -> bool {
    use std::sync::OnceLock;
    static AVX: OnceLock<bool> = OnceLock::new();
    *AVX.get_or_init(|| std::arch::is_x86_feature_detected!("avx"))
}

/// Clears the upper halves of the vector registers (x86-64 with AVX; a no-op elsewhere).
#[inline(never)]
pub fn clear_upper_simd() {
    #[cfg(target_arch = "x86_64")]
    {
        if has_avx() {
            // SAFETY: `vzeroupper` only zeroes bits 128.. of the vector registers, all of which
            // are declared clobbered (`clobber_abi("C")`: caller-saved under the System V and
            // Windows x64 ABIs), and the CPU supports it (AVX checked above).
            unsafe {
                std::arch::asm!(
                    "vzeroupper",
                    clobber_abi("C"),
                    options(nomem, nostack, preserves_flags)
                )
            }
        }
    }
}
