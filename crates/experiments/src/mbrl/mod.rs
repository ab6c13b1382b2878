//! Model-based RL experiments: run files naming a plant, a dynamics model and the PSRL loop
//! ([`config::MbrlRunConfig`], the presets of `configs/mbrl/`), one run with its folder
//! ([`run::run_to_folder`], `gprl mbrl`), and the comparison suite ([`suite`],
//! `gprl compare --suite mbrl`).

pub mod config;
pub mod run;
pub mod suite;

pub use config::{make_plant, MbrlRunConfig, PLANTS};
pub use run::{run_config, run_to_folder, MbrlOutcome, MbrlSummary};
