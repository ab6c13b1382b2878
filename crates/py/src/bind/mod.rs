//! The PyO3 module `gprl._gprl`: one file per family of bindings.

mod agents;
mod control;
mod convert;
mod env;
mod errors;
mod gp;
mod mbrl;
mod planner;
mod sweep;
mod vector;

use pyo3::prelude::*;

/// `gprl._gprl`: the Rust core of the `gprl` package (import `gprl`, not this).
#[pymodule]
fn _gprl(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    errors::register(m)?;
    env::register(m)?;
    vector::register(m)?;
    gp::register(m)?;
    control::register(m)?;
    planner::register(m)?;
    agents::register(m)?;
    mbrl::register(m)?;
    sweep::register(m)?;
    Ok(())
}
