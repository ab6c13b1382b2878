//! Environments faithful to Gymnasium (see each module for spaces, rewards, start and end).
pub mod core;
pub mod error;
pub mod lunar_lander;
pub mod render;

pub use crate::core::{Action, Env, Frame, Obs, Space, Step, Vector, MAX_DIM};
pub use crate::error::{EnvError, Result};
