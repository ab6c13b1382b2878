//! `GPRL_SIMD` is read once, at the first kernel call, and [`set_process_isa`] overrides it (one
//! test in its own binary, since the level is process-wide).

use gprl_gp::linalg::dispatch::{detected_isa, isa, set_process_isa, with_isa, Isa};

#[test]
fn env_var_forces_scalar_and_set_process_isa_overrides_it() {
    std::env::set_var("GPRL_SIMD", "scalar");
    assert_eq!(isa(), Isa::Scalar);
    std::env::set_var("GPRL_SIMD", "avx2");
    assert_eq!(isa(), Isa::Scalar, "read once");
    assert_eq!(set_process_isa(Isa::Avx2Fma), detected_isa());
    assert_eq!(isa(), detected_isa());
    with_isa(Isa::Scalar, || assert_eq!(isa(), Isa::Scalar));
    assert_eq!(set_process_isa(Isa::Avx), Isa::Avx.min(detected_isa()));
    assert_eq!(isa(), Isa::Avx.min(detected_isa()));
}
