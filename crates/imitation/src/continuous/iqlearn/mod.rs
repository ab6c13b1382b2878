//! IQ-Learn (Garg et al. 2021), online, as the published imitation baseline of CSIL: the inverse
//! soft-Q objective with the χ² divergence ([`update`]).

pub mod update;
