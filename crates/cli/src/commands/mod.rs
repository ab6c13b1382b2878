//! One module per command group.
pub mod compare;
pub mod control;
pub mod default;
pub mod demos;
pub mod env;
pub mod gp;
pub mod imitate;
pub mod mbrl;
pub mod rl;
pub mod rl_compare;
pub mod step_function;
pub mod sweep;
