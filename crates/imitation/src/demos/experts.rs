//! gprl's default demonstrator per task, and the `--expert` choice of `gprl demos record`:
//!
//! | task | default expert |
//! | --- | --- |
//! | Pendulum-v1 | the committed SAC actor `experts/pendulum-sac-actor.json` (a smooth swing-up; MPC on the true model, `mpc`, saturates its actions and makes BC's coherent reward peak at the bounds, docs/design/csil-continuous.md) |
//! | MountainCarContinuous-v0 | the committed SAC actor `experts/mountaincarcontinuous-sac-actor.json` (gSDE) |
//! | LunarLanderContinuous-v3 | none committed: `--expert PATH` (a SAC run folder, its `checkpoint.json`, or a `gprl-sac-actor` file) |
//!
//! The committed actors are compiled in (`include_str!`) and were exported from SAC run folders
//! by `gprl demos actor --run RUN --env ENV --out FILE`.

use super::record::{Expert, MpcExpert, SacActorExpert};
use crate::error::{ImitationError, Result};
use std::path::Path;

/// The committed Pendulum-v1 SAC actor (the default expert of that task).
pub const PENDULUM_ACTOR: &str = include_str!("../../experts/pendulum-sac-actor.json");
/// The committed MountainCarContinuous-v0 SAC actor (the default expert of that task).
pub const MCC_ACTOR: &str = include_str!("../../experts/mountaincarcontinuous-sac-actor.json");

/// The expert named by `spec` for `env`: `None` is the task's default (module docs), `mpc` is
/// MPC on the true model (Pendulum-v1 only), anything else a path to a SAC run folder, its
/// `checkpoint.json` or a `gprl-sac-actor` file.
pub fn expert_for(env: &str, spec: Option<&str>) -> Result<Box<dyn Expert>> {
    let e = gprl_envs::make(env).map_err(|e| ImitationError::Expert(format!("{env}: {e}")))?;
    let space = e.action_space();
    match spec {
        Some("mpc") if env == "Pendulum-v1" => Ok(Box::new(MpcExpert::pendulum())),
        Some("mpc") => Err(ImitationError::Expert(format!(
            "--expert mpc is an expert of Pendulum-v1 only; for {env} pass a SAC run folder or checkpoint"
        ))),
        Some(path) => Ok(Box::new(SacActorExpert::load(Path::new(path), &space)?)),
        None => match env {
            "Pendulum-v1" => Ok(Box::new(SacActorExpert::from_text(
                PENDULUM_ACTOR,
                "crates/imitation/experts/pendulum-sac-actor.json",
                &space,
            )?)),
            "MountainCarContinuous-v0" => Ok(Box::new(SacActorExpert::from_text(
                MCC_ACTOR,
                "crates/imitation/experts/mountaincarcontinuous-sac-actor.json",
                &space,
            )?)),
            "LunarLanderContinuous-v3" => Err(ImitationError::Expert(
                "no default expert for LunarLanderContinuous-v3 is committed yet: pass --expert PATH (a SAC run folder, e.g. from gprl train --preset lunarlandercontinuous-sac, its checkpoint.json, or a gprl-sac-actor file)".into(),
            )),
            other => Err(ImitationError::Expert(format!(
                "no default expert for {other}: pass --expert PATH (a SAC run folder or checkpoint)"
            ))),
        },
    }
}
