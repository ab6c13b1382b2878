//! Experiment tooling for gprl: the layer between the libraries (`gprl-gp`, `gprl-envs`,
//! `gprl-rl`, `gprl-control`) and the `gprl` command line. Nothing here is needed to *use* the
//! libraries; everything here is needed to *reproduce* the figures of docs/results.md.
//!
//! Tour:
//! - [`config`]: run files ([`config::RunConfig`]: the training loop's
//!   [`gprl_rl::config::TrainConfig`] plus a name, an evaluation length and an `[agent]` table);
//!   unknown keys are errors, `validate()` names the field.
//! - [`registry`]: every agent a run file can name ([`registry::AgentConfig`]) and
//!   [`registry::build_agent`], so that run folders of any agent load back without the agent
//!   crates knowing each other.
//! - [`presets`]: the TOML files of `configs/`, embedded in the binary (`gprl presets`).
//! - [`results`]: run folders, written atomically ([`results::train_and_eval`] is `gprl train`,
//!   [`results::eval_run`] is `gprl eval`).
//! - [`rl_compare`]: the value-based suites (thesis Tables 4.1-4.4: seeds in parallel, pooled
//!   statistics, rank-sum tests, stability counts, curves); [`energy`]: RAPL energy per run.
//! - [`control_compare`]: the black-box (method × function) and MPC (method × prior) suites of
//!   Watson & Peters, CoRL 2022.
//! - [`sweep`]: sweeps of presets × seeds × hyperparameters from a TOML file: the plan and its
//!   run ids, the resumable sweep folder, the local backend and the entry point of a Ray task
//!   (docs/design/sweeps.md).
//! - [`imitation`]: continuous imitation runs (CSIL, BC, IQ-Learn from demonstrations) as
//!   ordinary run files, one builder for `gprl imitate` and the Python package.
//! - [`mbrl`]: model-based runs on the SIM2GP plants and their comparison suite.
//! - [`step_function`]: the thesis's step-function figures (B.6 / B.7) for the exact GP, SVGP
//!   and deep GP.
//!
//! Train a preset (shortened) and read back its run folder:
//!
//! ```
//! use gprl_experiments::{presets::preset_config, results::{train_and_eval, eval_run}};
//! let mut cfg = preset_config("chain-gpq-exact")?;
//! cfg.episodes = 5;
//! cfg.eval_episodes = 3;
//! let dir = std::env::temp_dir().join(format!("gprl-doc-{}", std::process::id()));
//! let (summary, _) = train_and_eval(&cfg, Some(&dir), &mut [])?;
//! assert_eq!(summary.train_episodes, 5);
//! let again = eval_run(&dir, 3)?; // the agent rebuilt by the registry, weights from the folder
//! assert_eq!(again.episodes, 3);
//! # std::fs::remove_dir_all(&dir).ok();
//! # Ok::<(), gprl_experiments::ExpError>(())
//! ```
#![warn(missing_docs)]
// `!(x > 0.0)` is deliberate throughout: it also rejects NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod config;
pub mod control_compare;
pub mod energy;
pub mod error;
pub mod imitation;
pub mod mbrl;
pub mod presets;
pub mod registry;
pub mod results;
pub mod rl_compare;
pub mod step_function;
pub mod sweep;

pub use error::{ExpError, Result};
