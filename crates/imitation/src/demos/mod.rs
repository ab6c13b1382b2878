//! Demonstrations for continuous-action imitation: the file format ([`mod@format`]) and recording
//! them from gprl's experts ([`mod@record`]: MPC on the true model for Pendulum, trained SAC actors
//! for MountainCarContinuous and LunarLanderContinuous).

pub mod experts;
pub mod format;
pub mod record;

pub use experts::expert_for;
pub use format::{DemoTransitions, Demonstrations, Episode};
pub use record::{record, Expert, MpcExpert, SacActorExpert, SacActorFile};
