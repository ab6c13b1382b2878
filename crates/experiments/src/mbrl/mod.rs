//! Model-based RL experiments: run files naming a plant, a dynamics model and the PSRL loop
//! ([`config::MbrlRunConfig`], the presets of `configs/mbrl/`), one run with its folder
//! ([`run::run_to_folder`], `gprl mbrl`), and the comparison suite ([`suite`],
//! `gprl compare --suite mbrl`), and a trained agent reloaded from its folder ([`agent`]).

pub mod agent;
pub mod config;
pub mod run;
pub mod suite;

pub use agent::{AgentEpisode, MbrlAgent};
pub use config::{make_plant, MbrlRunConfig, PLANTS};
pub use run::{run_config, run_to_folder, MbrlOutcome, MbrlSummary};
