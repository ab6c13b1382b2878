//! GP-Q / GP-SARSA hyperparameters: the algorithm's ([`GpqConfig`]) and the value model's
//! ([`GpqModelConfig`], one variant per model with that model's own fields).
//!
//! In a run file the algorithm's keys sit in `[agent]` and the model's in `[agent.model]`, tagged
//! by `kind`:
//!
//! ```toml
//! [agent]
//! type = "gpq"
//! algorithm = "sarsa"
//! batch_size = 64
//!
//! [agent.model]
//! kind = "dgp"
//! hidden_layers = 1
//! num_inducing = 64
//! ```
//!
//! Both tables reject unknown keys, so a model key left at the `[agent]` level (the layout before
//! the model table) is an error naming the key.

use crate::error::{Result, RlError};
use crate::exploration::Exploration;

/// Off-policy (Q-learning target) or on-policy (SARSA target).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Algorithm {
    /// GP-Q: y = r + γ max_a' μ(s', a') (thesis Algorithm 3.1).
    Q,
    /// GP-SARSA (Engel, Mannor & Meir 2005, "Reinforcement learning with Gaussian processes"):
    /// y = r + γ μ(s', a'), a' the next action actually taken.
    Sarsa,
}

/// Which GP models q (the `kind` tag of [`GpqModelConfig`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ModelKind {
    /// One sparse variational GP layer (`gprl_gp::svgp`).
    Svgp,
    /// Deep GP: `hidden_layers` layers of `hidden_units` SVGP units + output layer (`gprl_gp::dgp`).
    Dgp,
    /// Exact GP with fixed hyperparameters (small budgets; tests).
    Exact,
}

/// How the action enters the GP input.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ActionEncoding {
    /// `[s, a]` with the index a as a real number (the thesis).
    Index,
    /// `[s, onehot(a)]`.
    OneHot,
    /// One GP per action over `s` (product kernel with a Kronecker-delta action kernel).
    PerAction,
}

/// Initialisation of the inducing inputs (maps to `gprl_gp::svgp::InducingInit`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum InducingInitKind {
    /// i.i.d. standard normal (the thesis code; inputs are normalised).
    StandardNormal,
    /// k-means on the first refit's data.
    Kmeans,
    /// A random subset of the first refit's data.
    RandomSubset,
}

impl From<InducingInitKind> for gprl_gp::svgp::InducingInit {
    fn from(k: InducingInitKind) -> Self {
        match k {
            InducingInitKind::StandardNormal => gprl_gp::svgp::InducingInit::StandardNormal,
            InducingInitKind::Kmeans => gprl_gp::svgp::InducingInit::Kmeans,
            InducingInitKind::RandomSubset => gprl_gp::svgp::InducingInit::RandomSubset,
        }
    }
}

/// Early stopping of updates (thesis section 3.5.1).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EarlyStop {
    /// Return at or above which an episode counts (CartPole 500, Lunar Lander 200).
    pub threshold: f64,
    /// Consecutive episodes needed (thesis: 5).
    #[serde(default = "five")]
    pub consecutive: u32,
}
fn five() -> u32 {
    5
}

/// When TD targets are computed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TargetMode {
    /// Once, when a transition enters the dataset, never recomputed (the thesis).
    Fixed,
    /// Recomputed at every refit for the minibatch samples from the model as it was at the start
    /// of the refit (a target network, as DQN). Stale early targets otherwise pin the value of
    /// rarely taken actions (measured on CartPole: the policy locks onto one action).
    Refit,
}

/// Evaluation policy choice.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EvalPolicy {
    /// argmax of the posterior mean.
    Greedy,
    /// One joint posterior draw per step.
    Thompson,
}

/// A sparse variational GP q model (`[agent.model] kind = "svgp"`; thesis Table D.2).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SvgpModelConfig {
    /// Inducing points M (thesis: 512).
    pub num_inducing: usize,
    /// Inducing-input initialisation (thesis: standard normal).
    pub inducing_init: InducingInitKind,
    /// Initial kernel lengthscale.
    pub lengthscale: f64,
    /// Initial signal variance.
    pub signal_variance: f64,
    /// Initial likelihood noise variance.
    pub noise_variance: f64,
}

impl Default for SvgpModelConfig {
    fn default() -> Self {
        Self {
            num_inducing: 512,
            inducing_init: InducingInitKind::StandardNormal,
            lengthscale: 1.0,
            signal_variance: 1.0,
            noise_variance: 1.0,
        }
    }
}

/// A deep GP q model (`[agent.model] kind = "dgp"`; doubly stochastic VI, Salimbeni & Deisenroth
/// 2017; thesis Table D.2).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DgpModelConfig {
    /// Inducing points per unit M (thesis: 128).
    pub num_inducing: usize,
    /// Hidden layers (thesis: 4); at least 1 (no default: 0 is refused by `validate`).
    pub hidden_layers: usize,
    /// Units per hidden layer (thesis: CartPole 4, Lunar 9 = input dim).
    pub hidden_units: usize,
    /// Monte Carlo samples in prediction, and in the ELBO unless `train_mc_samples` is set
    /// (thesis: 10).
    pub mc_samples: usize,
    /// Monte Carlo samples in the training ELBO if different from `mc_samples` (default: the
    /// same). Doubly stochastic VI is unbiased for any S ≥ 1 (Salimbeni & Deisenroth train with
    /// S = 1); the cost of an Adam step is proportional to S.
    pub train_mc_samples: Option<usize>,
    /// Inducing-input initialisation (thesis: standard normal).
    pub inducing_init: InducingInitKind,
    /// Initial kernel lengthscale.
    pub lengthscale: f64,
    /// Initial signal variance.
    pub signal_variance: f64,
    /// Initial signal variance of the output layer if different from `signal_variance`
    /// (default: the same), so the output can start at the scale of the Q values while the
    /// hidden layers stay near their (identity / PCA) mean functions.
    pub output_signal_variance: Option<f64>,
    /// Initial likelihood noise variance.
    pub noise_variance: f64,
    /// How posterior means (TD targets, greedy and UCB actions) are formed — `monte_carlo` (the
    /// `mc_samples`-sample mixture, the thesis) or `mean_propagation` (hidden layers fed their
    /// predecessors' means: deterministic, no Monte Carlo noise to bias the max over actions of a
    /// TD target). Thompson draws always sample every layer.
    pub prediction: gprl_gp::dgp::DgpPrediction,
}

impl Default for DgpModelConfig {
    fn default() -> Self {
        Self {
            num_inducing: 512,
            hidden_layers: 0,
            hidden_units: 4,
            mc_samples: 10,
            train_mc_samples: None,
            inducing_init: InducingInitKind::StandardNormal,
            lengthscale: 1.0,
            signal_variance: 1.0,
            output_signal_variance: None,
            noise_variance: 1.0,
            prediction: gprl_gp::dgp::DgpPrediction::MonteCarlo,
        }
    }
}

/// An exact GP q model with fixed hyperparameters (`[agent.model] kind = "exact"`; small budgets
/// and tests; see [`crate::gpq::models::exact::ExactQModel`]).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ExactModelConfig {
    /// Kernel lengthscale (fixed).
    pub lengthscale: f64,
    /// Signal variance (fixed).
    pub signal_variance: f64,
    /// Noise variance (fixed).
    pub noise_variance: f64,
}

impl Default for ExactModelConfig {
    fn default() -> Self {
        Self {
            lengthscale: 1.0,
            signal_variance: 1.0,
            noise_variance: 1.0,
        }
    }
}

/// The value model of GP-Q / GP-SARSA with its own hyperparameters (`[agent.model]`, tagged by
/// `kind`; default: an SVGP with [`SvgpModelConfig::default`]).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum GpqModelConfig {
    /// One sparse variational GP layer (`gprl_gp::svgp`).
    Svgp(SvgpModelConfig),
    /// A deep GP of SVGP units (`gprl_gp::dgp`).
    Dgp(DgpModelConfig),
    /// An exact GP with fixed hyperparameters.
    Exact(ExactModelConfig),
}

/// The deserialisable mirror of [`GpqModelConfig`] (a map with a `kind` tag).
#[derive(serde::Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
enum ModelTable {
    Svgp(SvgpModelConfig),
    Dgp(DgpModelConfig),
    Exact(ExactModelConfig),
}

impl<'de> serde::Deserialize<'de> for GpqModelConfig {
    /// A table tagged by `kind`; a plain string (the layout before `[agent.model]`, e.g.
    /// `model = "svgp"`) is refused with a hint at the table.
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        struct V;
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = GpqModelConfig;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a model table with `kind = \"svgp\" | \"dgp\" | \"exact\"`")
            }
            fn visit_str<E: serde::de::Error>(
                self,
                v: &str,
            ) -> std::result::Result<Self::Value, E> {
                Err(E::custom(format!(
                    "`model = \"{v}\"`: the model is a table now, `[agent.model]` with \
                     `kind = \"{v}\"` and the model's keys"
                )))
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(
                self,
                map: A,
            ) -> std::result::Result<Self::Value, A::Error> {
                let t: ModelTable = serde::Deserialize::deserialize(
                    serde::de::value::MapAccessDeserializer::new(map),
                )?;
                Ok(match t {
                    ModelTable::Svgp(c) => GpqModelConfig::Svgp(c),
                    ModelTable::Dgp(c) => GpqModelConfig::Dgp(c),
                    ModelTable::Exact(c) => GpqModelConfig::Exact(c),
                })
            }
        }
        d.deserialize_any(V)
    }
}

impl Default for GpqModelConfig {
    fn default() -> Self {
        GpqModelConfig::Svgp(SvgpModelConfig::default())
    }
}

impl GpqModelConfig {
    /// The model's kind (the `kind` tag).
    pub fn kind(&self) -> ModelKind {
        match self {
            GpqModelConfig::Svgp(_) => ModelKind::Svgp,
            GpqModelConfig::Dgp(_) => ModelKind::Dgp,
            GpqModelConfig::Exact(_) => ModelKind::Exact,
        }
    }

    /// Initial (SVGP, DGP) or fixed (exact) kernel lengthscale.
    pub fn lengthscale(&self) -> f64 {
        match self {
            GpqModelConfig::Svgp(c) => c.lengthscale,
            GpqModelConfig::Dgp(c) => c.lengthscale,
            GpqModelConfig::Exact(c) => c.lengthscale,
        }
    }

    /// Initial (SVGP, DGP: of the hidden layers) or fixed (exact) signal variance; also the
    /// prior variance of q the agent reports before its first refit.
    pub fn signal_variance(&self) -> f64 {
        match self {
            GpqModelConfig::Svgp(c) => c.signal_variance,
            GpqModelConfig::Dgp(c) => c.signal_variance,
            GpqModelConfig::Exact(c) => c.signal_variance,
        }
    }

    /// Initial (SVGP, DGP) or fixed (exact) likelihood noise variance.
    pub fn noise_variance(&self) -> f64 {
        match self {
            GpqModelConfig::Svgp(c) => c.noise_variance,
            GpqModelConfig::Dgp(c) => c.noise_variance,
            GpqModelConfig::Exact(c) => c.noise_variance,
        }
    }

    /// Label of the model in the tables (`"SVGP"`, `"DGP"`, `"exact GP"`).
    pub fn label(&self) -> &'static str {
        match self {
            GpqModelConfig::Svgp(_) => "SVGP",
            GpqModelConfig::Dgp(_) => "DGP",
            GpqModelConfig::Exact(_) => "exact GP",
        }
    }

    /// Check ranges; errors name the field (`gpq.model.<key>`).
    pub fn validate(&self) -> Result<()> {
        let f = |n: &str| format!("gpq.model.{n}");
        let pos = |n: &str, v: f64| -> Result<()> {
            if v > 0.0 && v.is_finite() {
                Ok(())
            } else {
                Err(RlError::invalid(f(n), v, "must be > 0"))
            }
        };
        let at_least_one = |list: &[(&str, usize)]| -> Result<()> {
            for &(n, v) in list {
                if v == 0 {
                    return Err(RlError::invalid(f(n), v, "must be >= 1"));
                }
            }
            Ok(())
        };
        pos("lengthscale", self.lengthscale())?;
        pos("signal_variance", self.signal_variance())?;
        pos("noise_variance", self.noise_variance())?;
        match self {
            GpqModelConfig::Svgp(c) => at_least_one(&[("num_inducing", c.num_inducing)]),
            GpqModelConfig::Dgp(c) => {
                if let Some(v) = c.output_signal_variance {
                    pos("output_signal_variance", v)?;
                }
                at_least_one(&[
                    ("num_inducing", c.num_inducing),
                    ("mc_samples", c.mc_samples),
                    ("hidden_units", c.hidden_units),
                ])?;
                if c.train_mc_samples == Some(0) {
                    return Err(RlError::invalid(f("train_mc_samples"), 0, "must be >= 1"));
                }
                if c.hidden_layers == 0 {
                    return Err(RlError::invalid(
                        f("hidden_layers"),
                        0,
                        "a DGP needs >= 1 hidden layer (use kind = \"svgp\")",
                    ));
                }
                Ok(())
            }
            GpqModelConfig::Exact(_) => Ok(()),
        }
    }
}

/// GP-Q / GP-SARSA hyperparameters of the algorithm (thesis Algorithm 3.1 and Table D.2); the
/// value model's own are in [`GpqConfig::model`].
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GpqConfig {
    /// `q` or `sarsa`.
    pub algorithm: Algorithm,
    /// The value model and its hyperparameters (`[agent.model]`, `kind = "svgp" | "dgp" |
    /// "exact"`).
    pub model: GpqModelConfig,
    /// Discount γ (0.99).
    pub gamma: f64,
    /// Refit every this many env steps (CartPole 32, Lunar 128).
    pub batch_size: u64,
    /// FIFO dataset capacity (CartPole 10 000-20 000, Lunar 20 000).
    pub budget: usize,
    /// Minibatch size of a refit (CartPole 128, Lunar 512).
    pub fit_batch_size: usize,
    /// Minibatches per refit (CartPole 30, Lunar 7).
    pub fit_num_batches: usize,
    /// Passes per refit (1).
    pub fit_epochs: usize,
    /// Adam learning rate of the refits (CartPole 1e-3, Lunar 5e-3; unused by the exact model).
    pub learning_rate: f64,
    /// Multiply the learning rate by this after every refit (1 = no decay).
    pub lr_decay: f64,
    /// Uniformly random actions at the start, with no fitting until they run out (CartPole 100).
    pub random_starts: u64,
    /// Behaviour policy.
    pub exploration: Exploration,
    /// Evaluation policy; `None` = the behaviour policy (what the thesis did). `greedy` = argmax of
    /// the posterior mean.
    pub eval_exploration: Option<EvalPolicy>,
    /// Stop updates after consecutive good episodes.
    pub early_stop: Option<EarlyStop>,
    /// Action encoding.
    pub action_encoding: ActionEncoding,
    /// When TD targets are computed (see [`TargetMode`]).
    pub targets: TargetMode,
}

impl Default for GpqConfig {
    fn default() -> Self {
        Self {
            algorithm: Algorithm::Q,
            model: GpqModelConfig::default(),
            gamma: 0.99,
            batch_size: 32,
            budget: 10_000,
            fit_batch_size: 128,
            fit_num_batches: 30,
            fit_epochs: 1,
            learning_rate: 1e-3,
            lr_decay: 1.0,
            random_starts: 100,
            exploration: Exploration::Thompson,
            eval_exploration: None,
            early_stop: None,
            action_encoding: ActionEncoding::Index,
            targets: TargetMode::Fixed,
        }
    }
}

impl GpqConfig {
    /// Table label, e.g. `"GP-Q (SVGP)"`, `"GP-SARSA (DGP, refit targets)"`.
    pub fn label(&self) -> String {
        let a = match self.algorithm {
            Algorithm::Q => "GP-Q",
            Algorithm::Sarsa => "GP-SARSA",
        };
        let m = self.model.label();
        match self.targets {
            TargetMode::Fixed => format!("{a} ({m})"),
            TargetMode::Refit => format!("{a} ({m}, refit targets)"),
        }
    }

    /// Check ranges; errors name the field (`gpq.<key>`, `gpq.model.<key>`).
    pub fn validate(&self) -> Result<()> {
        let f = |n: &str| format!("gpq.{n}");
        self.model.validate()?;
        if !(self.learning_rate > 0.0 && self.learning_rate.is_finite()) {
            return Err(RlError::invalid(
                f("learning_rate"),
                self.learning_rate,
                "must be > 0",
            ));
        }
        if !(self.lr_decay > 0.0 && self.lr_decay <= 1.0) {
            return Err(RlError::invalid(
                f("lr_decay"),
                self.lr_decay,
                "must be in (0, 1]",
            ));
        }
        if !(0.0..=1.0).contains(&self.gamma) {
            return Err(RlError::invalid(
                f("gamma"),
                self.gamma,
                "must be in [0, 1]",
            ));
        }
        for (n, v) in [
            ("budget", self.budget),
            ("fit_batch_size", self.fit_batch_size),
            ("fit_num_batches", self.fit_num_batches),
            ("fit_epochs", self.fit_epochs),
        ] {
            if v == 0 {
                return Err(RlError::invalid(f(n), v, "must be >= 1"));
            }
        }
        if self.batch_size == 0 {
            return Err(RlError::invalid(
                f("batch_size"),
                self.batch_size,
                "must be >= 1",
            ));
        }
        if self.model.kind() == ModelKind::Exact && self.budget > 3000 {
            return Err(RlError::invalid(
                f("budget"),
                self.budget,
                "exact GP: at most 3000 (O(N^3) refits)",
            ));
        }
        match self.exploration {
            Exploration::Ucb { beta } if !(beta >= 0.0) => {
                return Err(RlError::invalid(
                    f("exploration.beta"),
                    beta,
                    "must be >= 0",
                ))
            }
            Exploration::EpsilonGreedy { start, end, steps } => {
                if !(0.0..=1.0).contains(&start) || !(0.0..=1.0).contains(&end) {
                    return Err(RlError::invalid(
                        f("exploration.start/end"),
                        format!("{start}/{end}"),
                        "must be in [0, 1]",
                    ));
                }
                if steps == 0 {
                    return Err(RlError::invalid(f("exploration.steps"), 0, "must be >= 1"));
                }
            }
            _ => {}
        }
        if let Some(es) = self.early_stop {
            if es.consecutive == 0 {
                return Err(RlError::invalid(
                    f("early_stop.consecutive"),
                    0,
                    "must be >= 1",
                ));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dgp(c: DgpModelConfig) -> GpqConfig {
        GpqConfig {
            model: GpqModelConfig::Dgp(c),
            ..GpqConfig::default()
        }
    }

    #[test]
    fn train_mc_samples_out_of_range_is_refused() {
        let bad = DgpModelConfig {
            hidden_layers: 1,
            train_mc_samples: Some(0),
            ..DgpModelConfig::default()
        };
        match dgp(bad.clone()).validate() {
            Err(RlError::InvalidConfig { field, .. }) => {
                assert_eq!(field, "gpq.model.train_mc_samples")
            }
            other => panic!("expected an InvalidConfig error, got {other:?}"),
        }
        let ok = DgpModelConfig {
            train_mc_samples: Some(1),
            ..bad
        };
        assert!(dgp(ok.clone()).validate().is_ok());
        for v in [0.0, -2.0, f64::INFINITY] {
            let bad = DgpModelConfig {
                output_signal_variance: Some(v),
                ..ok.clone()
            };
            match dgp(bad).validate() {
                Err(RlError::InvalidConfig { field, .. }) => {
                    assert_eq!(field, "gpq.model.output_signal_variance")
                }
                other => panic!("expected an InvalidConfig error, got {other:?}"),
            }
        }
        // the key parses from TOML and unknown keys are still refused
        let c: GpqConfig = toml::from_str("[model]\nkind = \"dgp\"\ntrain_mc_samples = 2").unwrap();
        match c.model {
            GpqModelConfig::Dgp(d) => assert_eq!(d.train_mc_samples, Some(2)),
            other => panic!("expected a DGP, got {other:?}"),
        }
        assert!(toml::from_str::<GpqConfig>("[model]\nkind = \"dgp\"\ntrain_samples = 2").is_err());
    }

    #[test]
    fn model_tables_default_reject_unknown_keys_and_the_old_layout() {
        let c: GpqConfig = toml::from_str("gamma = 0.9").unwrap();
        assert_eq!(c.model, GpqModelConfig::default());
        // a key of another model is unknown to this one
        let e = toml::from_str::<GpqConfig>("[model]\nkind = \"svgp\"\nhidden_layers = 2")
            .unwrap_err()
            .to_string();
        assert!(e.contains("hidden_layers"), "{e}");
        // model keys at the algorithm level (the old layout)
        let e = toml::from_str::<GpqConfig>("num_inducing = 64")
            .unwrap_err()
            .to_string();
        assert!(e.contains("num_inducing"), "{e}");
        let e = toml::from_str::<GpqConfig>("model = \"dgp\"")
            .unwrap_err()
            .to_string();
        assert!(e.contains("[agent.model]"), "{e}");
        // a table needs its kind
        assert!(toml::from_str::<GpqConfig>("[model]\nnum_inducing = 64").is_err());
        // labels
        let mut c = GpqConfig::default();
        assert_eq!(c.label(), "GP-Q (SVGP)");
        c.algorithm = Algorithm::Sarsa;
        c.targets = TargetMode::Refit;
        c.model = GpqModelConfig::Dgp(DgpModelConfig::default());
        assert_eq!(c.label(), "GP-SARSA (DGP, refit targets)");
        c.model = GpqModelConfig::Exact(ExactModelConfig::default());
        c.targets = TargetMode::Fixed;
        assert_eq!(c.label(), "GP-SARSA (exact GP)");
    }
}
