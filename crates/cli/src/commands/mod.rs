//! One module per command group.
pub mod default;
pub mod env;
pub mod gp;
