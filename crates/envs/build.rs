//! Compiles Box2D 2.3.0 (box2d/Box2D, the C++ source pybox2d 2.3.10 ships: Gymnasium's engine) and
//! the LunarLander shim (box2d/gprl_lunar.cpp) into a static library.
//!
//! Needs a C++11 compiler (`c++`/`g++`/`clang++`, or `CXX`). The flags keep the engine's float32
//! arithmetic exactly IEEE: always optimised (the same code in dev and release builds), no
//! fast-math, and no fused multiply-adds (`-ffp-contract=off`: GCC contracts by default wherever
//! the target has FMA, e.g. with `-C target-cpu=native` or on aarch64, which would change results).

use std::path::{Path, PathBuf};

fn sources(dir: &Path, out: &mut Vec<PathBuf>) {
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("reading {}: {e}", dir.display()))
        .map(|e| e.expect("directory entry").path())
        .collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            sources(&p, out);
        } else if p.extension().is_some_and(|e| e == "cpp") {
            out.push(p);
        }
    }
}

fn main() {
    let root = Path::new("box2d");
    println!("cargo:rerun-if-changed=box2d");
    let mut files = Vec::new();
    sources(&root.join("Box2D"), &mut files);
    files.push(root.join("gprl_lunar.cpp"));
    cc::Build::new()
        .cpp(true)
        .std("c++11")
        .include(root)
        .files(&files)
        .opt_level(2)
        .debug(false)
        .warnings(false)
        .flag_if_supported("-ffp-contract=off")
        .flag_if_supported("-fno-fast-math")
        .compile("gprl_box2d23");
}
