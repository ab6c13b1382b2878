//! Sweeps (issue 15): preset × seed × hyperparameter runs from one TOML description, resumable,
//! with the same report as `gprl compare`.
//!
//! - [`spec`]: the sweep file ([`SweepSpec`]; unknown keys are errors) and the built-in sweeps
//!   (`configs/sweeps/`, embedded).
//! - [`plan`](mod@plan): its expansion into runs ([`Plan`], [`PlannedRun`]), overrides by dotted
//!   config path checked against each preset's config, and the run ids (FNV-1a 64 of canonical
//!   JSON of the full config and the gprl version).
//! - [`folder`]: the sweep's output folder — the manifest, which runs are finished, writing a run
//!   folder from its files in memory ([`RunFiles`]) atomically.
//! - [`local`]: [`run_planned`] (one run from its description to its files, on any worker) and
//!   the local backend [`run_local`] (a thread pool, one single-threaded run per thread).
//! - [`report`]: the report over the finished runs, through the same code as `gprl compare`
//!   ([`crate::rl_compare::build_report`]).
//! - An Optuna search (a `[search]` table, [`SearchSpec`]): [`search_space`] checks its space
//!   against the preset, [`plan_trials`] plans the sampler's points exactly as a sweep plans its
//!   runs, and [`run_planned_checked`] hands each solve check to the pruner; the study and its
//!   driver live in the Python package (`python -m gprl.tune`).
//!
//! The Ray backend lives in the Python package; the hand-off is specified in
//! docs/design/sweeps.md.
//!
//! Plan the smoke sweep and look at its runs:
//!
//! ```
//! use gprl_experiments::sweep::{plan, SweepSpec};
//! let spec = SweepSpec::load("smoke")?;
//! let p = plan(&spec)?;
//! assert_eq!(p.runs.len(), 6); // 2 presets x 3 seeds
//! assert_eq!(p.runs[0].id.len(), 16); // 64-bit hash, hex
//! assert_eq!(plan(&spec)?, p); // the same ids every time
//! # Ok::<(), gprl_experiments::ExpError>(())
//! ```

pub mod folder;
pub mod local;
pub mod plan;
pub mod report;
pub mod spec;

pub use folder::{check_dir, write_manifest, Manifest, RunFiles, RunState};
pub use local::{
    pending, run_local, run_planned, run_planned_checked, run_planned_json,
    run_planned_json_checked, write_run_files_json, LocalOutcome, RunEnd, Shard,
};
pub use plan::{plan, plan_trials, search_space, Plan, PlannedRun, SearchSpace, GPRL_VERSION};
pub use report::{sweep_report, Best};
pub use spec::{Metric, PrunerSpec, SearchSpec, SweepSpec};
