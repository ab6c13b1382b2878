//! GP-Q and GP-SARSA: value-based model-free RL with a Gaussian-process action-value function —
//! Algorithm 3.1 of the thesis ("Interpretable function approximation with Gaussian processes in
//! value-based model-free reinforcement learning", "Adjusted GP-Q/GP-SARSA"), with the original
//! code's mistakes fixed. GP-SARSA (Engel, Mannor & Meir 2005) is the same agent with
//! [`Algorithm::Sarsa`] ([`GpSarsa`] names it); the two differ only in the TD target.
//!
//! The module is split by verb:
//!
//! | file | what |
//! |---|---|
//! | `config.rs` | [`GpqConfig`] (the algorithm) and [`GpqModelConfig`] (the value model, `[agent.model]`) |
//! | `agent.rs` | [`GpqAgent`]: state, construction, (s, a) encoding, the [`crate::agent::Agent`] impl |
//! | `dataset.rs` | the replay data: pending transitions and the FIFO dataset (one ring per model) |
//! | `act.rs` | behaviour / evaluation policies: Thompson, UCB, ε-greedy, greedy |
//! | `targets.rs` | TD targets: GP-Q vs GP-SARSA, fixed vs refit |
//! | `update.rs` | the refit schedule, minibatch Adam steps, lr decay, early stop |
//! | `io.rs` | save / load |
//! | `models/` | the [`QModel`] interface and the SVGP, deep-GP and exact models, built by kind |
//!
//! * Behaviour policy: Thompson sampling (default) — argmax over actions of **one** draw from the
//!   joint posterior of q(s, a) over all actions of the state (the original averaged 10 draws);
//!   UCB (mean + β sd); ε-greedy with a linear schedule; optional uniformly random start steps.
//! * Every `batch_size` env steps: TD(0) targets for the newest transitions from the current
//!   posterior mean — GP-Q `r + γ max_a' μ(s', a')`, GP-SARSA `r + γ μ(s', a')` with a' the action
//!   actually taken next (the original drew a separate a') — with **no bootstrap through
//!   termination** but bootstrapping through truncation; each transition enters the FIFO dataset
//!   exactly once (capped at `budget`; recomputed only with `targets = "refit"`); then
//!   `fit_epochs × fit_num_batches` Adam steps on minibatches of `fit_batch_size` drawn without
//!   replacement from the whole dataset (`num_data` = dataset size), warm-started (model and Adam
//!   state persist).
//! * Early stop: after `consecutive` training episodes in a row with return ≥ `threshold` the
//!   model is frozen (episodes still run and count). Optional per-refit learning-rate decay.
//! * Action encoding: `index` (the thesis: action index appended as one more continuous input),
//!   `one_hot`, or `per_action` (one GP per action = a product kernel k_s(s, s') · δ(a, a'); the
//!   joint over the actions of a state is then block diagonal, so independent draws are exact).
//!
//! The design and its measurements: docs/design/gpq.md.
//!
//! ```
//! use gprl_rl::gpq::{Algorithm, DgpModelConfig, GpSarsa, GpqConfig, GpqModelConfig};
//! let cfg = GpqConfig {
//!     algorithm: Algorithm::Sarsa,
//!     model: GpqModelConfig::Dgp(DgpModelConfig { hidden_layers: 1, ..Default::default() }),
//!     ..GpqConfig::default()
//! };
//! assert_eq!(cfg.label(), "GP-SARSA (DGP)");
//! let agent = GpSarsa::new(cfg, 4, &gprl_envs::Space::Discrete { n: 2 }, 0)?;
//! assert_eq!(agent.input_dim(), 5);
//! # Ok::<(), gprl_rl::RlError>(())
//! ```

mod act;
mod agent;
pub mod config;
mod dataset;
mod io;
pub mod models;
mod targets;
mod update;

pub use agent::{GpqAgent, ModelFactory};
pub use config::{
    ActionEncoding, Algorithm, DgpModelConfig, EarlyStop, EvalPolicy, ExactModelConfig, GpqConfig,
    GpqModelConfig, InducingInitKind, ModelKind, SvgpModelConfig, TargetMode,
};
pub use models::exact::ExactQModel;
pub use models::QModel;

/// GP-SARSA (Engel et al. 2005; thesis Algorithm 3.1 with the SARSA target): the same agent as
/// GP-Q, [`GpqAgent`], built from a config with `algorithm = "sarsa"` ([`Algorithm::Sarsa`]).
pub type GpSarsa = GpqAgent;
