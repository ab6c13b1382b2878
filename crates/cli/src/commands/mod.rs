//! One module per command group.
pub mod default;
pub mod env;
