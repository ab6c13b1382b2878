//! Neural linear models: a Bayesian last layer on learned features, fitted by the exact log
//! marginal likelihood ([`NeuralLinear`]) or by function-space variational inference against a
//! GP (or SIM2GP) prior ([`FsviNeuralLinear`]).
//!
//! **Model.** Inputs are the encoded state-action `x` ([`crate::data::Encoding`]: angles as
//! `(sin, cos)`), targets the state differences `Δ = s' − s`; both are standardised inside the
//! model (scalers fitted on the training data and stored). Features
//! `φ_ϑ(x) = [h_ϑ(x), 1] ∈ R^P` are the last hidden layer of a [`gprl_nn::Mlp`] (`f64`) plus a
//! bias feature; per output `j`, `Δ_j = w_jᵀ φ(x) + ε`, `w_j ~ N(0, α_j⁻¹ I)`,
//! `ε ~ N(0, β_j⁻¹)`. Outputs share the features and are otherwise independent.
//!
//! **Fit** ([`objective`]). `ϑ`, `log α`, `log β` maximise the exact log marginal likelihood
//! `Σ_j log N(y_j | 0, α_j⁻¹ ΦΦᵀ + β_j⁻¹ I)` in its `P × P` weight form (Cholesky of
//! `A_j = α_j I + β_j ΦᵀΦ`), with hand-derived gradients w.r.t. `Φ`, `log α`, `log β`
//! backpropagated through the network, by Adam — the NLM of Riquelme et al. (2018, "Deep
//! Bayesian bandits showdown"), Ober & Rasmussen (2019, "Benchmarking the neural linear
//! model for regression") and Watson et al. (2021, "Neural linear models with Gaussian process
//! priors", AABI). The posterior is `w_j ~ N(m_j, A_j⁻¹)`, `m_j = β_j A_j⁻¹ Φᵀ y_j`.
//!
//! **Predict** ([`predict`]). `Δ_j ~ N(φᵀ m_j, φᵀ A_j⁻¹ φ + β_j⁻¹)` (unstandardised), the next
//! state `s + Δ`, covariance diagonal over outputs. **Samples** ([`sample`]) draw every `w_j`
//! once ([`NlmSample`]), so a rollout sees one function.
//!
//! **Effective dimension.** `d̃ = Σ_j Tr{(C_j + β_j⁻¹ I)⁻¹ C_j}` with the **prior**
//! `C_j = α_j⁻¹ Φ Φᵀ` (the covariance the regret bound is stated for), `= Σ_j (P − α_j Tr A_j⁻¹)`
//! in `P × P` form; FSVI, which has no weight prior, uses its variational posterior.
//!
//! **FSVI** ([`fsvi`]). Sun et al. (2019, "Functional variational Bayesian neural networks") and
//! Rudner et al. (2022, "Tractable function-space variational inference in Bayesian neural
//! networks"): maximise `E_q[log p(D | f)] − KL[q(f_Xm) ‖ p(f_Xm)]` at measurement points `X_m`,
//! with the prior given by a [`FunctionPrior`] (an SE-ARD GP, [`SeArdPrior`], or SIM2GP).
//!
//! **As a dynamics model of its own** ([`fsvi_dynamics`], `type = "nlm-fsvi"`): FSVI against a
//! zero-mean SE-ARD prior with the data's scale or the nominal simulator's SIM2GP prior
//! ([`Sim2GpFunctionPrior`]).
//!
//! **Residual hooks.** [`NeuralLinear::fit_residual`] fits the NLM to what a base model misses,
//! [`NeuralLinear::predict_delta`] and [`NeuralLinear::sample_delta`] return the NLM's `Δ`
//! alone, for a residual model `f_SIM2GP + f_NLM`.
//!
//! Design note: `docs/design/nlm.md`.

pub mod config;
pub mod features;
mod file;
pub mod fit;
pub mod fsvi;
pub mod fsvi_dynamics;
pub mod objective;
pub mod predict;
pub mod sample;

pub use config::{FsviConfig, FsviSpec, NlmConfig};
pub use features::{FeatureNet, Scaler};
pub use fit::NeuralLinear;
pub use fsvi::{FsviNeuralLinear, FunctionPrior, SeArdPrior};
pub use fsvi_dynamics::{FsviDynamics, FsviPriorKind, NlmFsviConfig, Sim2GpFunctionPrior};
pub use objective::Posterior;
pub use predict::Predictor;
pub use sample::NlmSample;
