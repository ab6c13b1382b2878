//! Continuous imitation in the experiment layer: one run's options made a run file
//! ([`run::ImitationRun`], what `gprl imitate --method` and `gprl.agents.imitate` build), and
//! the CSIL comparison suite ([`suite`], `gprl compare --suite csil`).

pub mod run;
pub mod suite;

pub use run::ImitationRun;
