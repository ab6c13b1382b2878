//! The sweep description: a TOML file (`configs/sweeps/*.toml`, the built-in ones embedded),
//! every table denying unknown keys. See docs/design/sweeps.md for the format.
//!
//! ```toml
//! name = "smoke"                      # the sweep's identity: its output folder belongs to it
//! presets = ["cartpole-random", "cartpole-dqn-mlp"]   # preset names or run-file paths (.toml)
//! seeds = 3                           # 0, 1, 2; or a list: [0, 5, 7]
//! samples = 20                        # random search: points drawn from [random] (per preset)
//! sampler_seed = 0
//! [set]                               # every preset: dotted config path = value
//! episodes = 30
//! [grid]                              # every preset: dotted path = [values]; the product
//! [random]                            # every preset: path = { uniform | log_uniform | int = [lo, hi] } or { choice = [...] }
//! [preset."cartpole-dqn-mlp"]         # one preset's own set / grid / random
//! set = { "agent.total_timesteps" = 2000 }
//! [report]
//! suite = "cartpole"                  # threshold and labels of the tables (default: from the env)
//! metric = "eval_mean"                # the variant reported best
//! ```

use std::collections::BTreeMap;

use crate::error::{ExpError, Result};
use crate::rl_compare::Suite;

macro_rules! sweeps {
    ($($name:literal),* $(,)?) => {
        /// (name, TOML text) of every built-in sweep (`configs/sweeps/NAME.toml`).
        pub const SWEEPS: &[(&str, &str)] = &[
            $(($name, include_str!(concat!("../../configs/sweeps/", $name, ".toml")))),*
        ];
    };
}

sweeps!(
    "smoke",
    "smoke-optuna",
    "lunarlander-dqn-optuna",
    "lunarlander-dqn-confirm"
);

/// Seeds of every variant: a count (`seeds = 3` is 0, 1, 2) or a list.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(untagged)]
pub enum Seeds {
    /// `0..n`.
    Count(u64),
    /// These seeds, in this order.
    List(Vec<u64>),
}

impl Seeds {
    /// The seeds, in order.
    pub fn list(&self) -> Vec<u64> {
        match self {
            Seeds::Count(n) => (0..*n).collect(),
            Seeds::List(v) => v.clone(),
        }
    }
}

/// A random-search axis: where a value of a hyperparameter is drawn from.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum Distribution {
    /// Uniform on `[lo, hi]` (a float).
    Uniform([f64; 2]),
    /// Log-uniform on `[lo, hi]`, `0 < lo <= hi` (a float; learning rates).
    LogUniform([f64; 2]),
    /// Uniform on the integers `lo..=hi`.
    Int([i64; 2]),
    /// One of these values, uniformly.
    Choice(Vec<toml::Value>),
}

/// The `set`, `grid` and `random` tables of a sweep or of one of its presets.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Axes {
    /// Fixed values: dotted config path → value.
    #[serde(default)]
    pub set: BTreeMap<String, toml::Value>,
    /// Grid axes: dotted config path → the values (the plan is their product).
    #[serde(default)]
    pub grid: BTreeMap<String, Vec<toml::Value>>,
    /// Random-search axes: dotted config path → distribution (`samples` points are drawn).
    #[serde(default)]
    pub random: BTreeMap<String, Distribution>,
}

/// What the sweep's report ranks and how it labels its tables.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReportSpec {
    /// The suite whose solve threshold and tables the report uses (`cartpole`, `lunarlander`,
    /// `pendulum`, `mountaincarcontinuous`, `lunarlandercontinuous`); default: the suite of the
    /// presets' common environment.
    #[serde(default)]
    pub suite: Option<String>,
    /// The variant reported best: `eval_mean` (default), `train_mean`, `solved_runs`,
    /// `stable_runs` (higher is better), `steps_to_solve` or `time_to_solve_s` (lower is better).
    #[serde(default)]
    pub metric: Option<String>,
}

/// A sweep file.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepSpec {
    /// The sweep's name: its output folder belongs to it.
    pub name: String,
    /// Presets (built-in names or run-file paths ending in `.toml`).
    pub presets: Vec<String>,
    /// Seeds of every variant.
    pub seeds: Seeds,
    /// Random search: points drawn per preset from the `random` tables (needs one).
    #[serde(default)]
    pub samples: Option<u64>,
    /// Seed of the random search's draws (point `i` depends only on it and `i`, so raising
    /// `samples` keeps the earlier points).
    #[serde(default)]
    pub sampler_seed: u64,
    /// Fixed values for every preset.
    #[serde(default)]
    pub set: BTreeMap<String, toml::Value>,
    /// Grid axes for every preset.
    #[serde(default)]
    pub grid: BTreeMap<String, Vec<toml::Value>>,
    /// Random-search axes for every preset.
    #[serde(default)]
    pub random: BTreeMap<String, Distribution>,
    /// Per-preset `set` / `grid` / `random`, keyed by an entry of `presets`.
    #[serde(default)]
    pub preset: BTreeMap<String, Axes>,
    /// The report.
    #[serde(default)]
    pub report: ReportSpec,
    /// An Optuna search instead of a planned grid / random draw: the `[random]` axes are its
    /// search space, each trial runs every seed, and the trials are chosen by the sampler as
    /// results come in (run by the Python package's driver, `python -m gprl.tune`).
    #[serde(default)]
    pub search: Option<SearchSpec>,
}

/// The `[search]` table: an Optuna study over the sweep's `[random]` axes (docs/design/sweeps.md,
/// "The Optuna search"). Its objective is the report's metric (`eval_mean` or `train_mean`),
/// the mean over the trial's seeds, maximised.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SearchSpec {
    /// Trials to finish (complete or pruned); a resumed search runs until this many have.
    pub trials: u64,
    /// The sampler: `tpe` (Optuna's `TPESampler`, seeded by the sweep's `sampler_seed`).
    #[serde(default = "default_sampler")]
    pub sampler: String,
    /// Trials drawn at random before TPE models the results (`n_startup_trials`).
    #[serde(default = "default_startup_trials")]
    pub startup_trials: u64,
    /// Trials running at once (default: the cluster's CPUs / the number of seeds, at least 1).
    #[serde(default)]
    pub concurrency: Option<u64>,
    /// The pruner fed by the solve checks' mean returns.
    #[serde(default)]
    pub pruner: PrunerSpec,
}

/// The `[search.pruner]` table: Optuna's `SuccessiveHalvingPruner` on env steps, or none. The
/// intermediate value of a trial is the mean over its seeds of each seed's latest solve-check
/// return, reported at the smallest of their steps whenever that advances.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PrunerSpec {
    /// `successive-halving` (default) or `none`.
    #[serde(default = "default_pruner")]
    pub kind: String,
    /// Env steps of the first rung (`min_resource`).
    #[serde(default = "default_min_resource")]
    pub min_resource: u64,
    /// `reduction_factor`: rungs at min_resource · η^k, the top 1/η promoted.
    #[serde(default = "default_reduction_factor")]
    pub reduction_factor: u64,
    /// `min_early_stopping_rate`.
    #[serde(default)]
    pub min_early_stopping_rate: u64,
}

impl Default for PrunerSpec {
    fn default() -> Self {
        PrunerSpec {
            kind: default_pruner(),
            min_resource: default_min_resource(),
            reduction_factor: default_reduction_factor(),
            min_early_stopping_rate: 0,
        }
    }
}

fn default_sampler() -> String {
    "tpe".into()
}
fn default_startup_trials() -> u64 {
    10
}
fn default_pruner() -> String {
    "successive-halving".into()
}
fn default_min_resource() -> u64 {
    10_000
}
fn default_reduction_factor() -> u64 {
    3
}

/// A metric a sweep's report ranks its variants by, with its direction.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Metric {
    /// Pooled evaluation mean (higher is better).
    EvalMean,
    /// Pooled training mean (higher is better).
    TrainMean,
    /// Seeds reaching the suite's threshold (higher is better).
    SolvedRuns,
    /// Seeds significantly better than random (higher is better).
    StableRuns,
    /// Mean env steps to solve over the seeds that solved (lower is better).
    StepsToSolve,
    /// Mean wall seconds to solve over the seeds that solved (lower is better).
    TimeToSolveS,
}

impl Metric {
    /// Parse a metric name.
    pub fn parse(s: &str) -> Result<Self> {
        Ok(match s {
            "eval_mean" => Metric::EvalMean,
            "train_mean" => Metric::TrainMean,
            "solved_runs" => Metric::SolvedRuns,
            "stable_runs" => Metric::StableRuns,
            "steps_to_solve" => Metric::StepsToSolve,
            "time_to_solve_s" => Metric::TimeToSolveS,
            _ => {
                return Err(ExpError::SweepParse(format!(
                    "report.metric = \"{s}\": must be eval_mean, train_mean, solved_runs, \
                     stable_runs, steps_to_solve or time_to_solve_s"
                )))
            }
        })
    }
    /// The metric's name in a sweep file (`eval_mean`, ...).
    pub fn name(&self) -> &'static str {
        match self {
            Metric::EvalMean => "eval_mean",
            Metric::TrainMean => "train_mean",
            Metric::SolvedRuns => "solved_runs",
            Metric::StableRuns => "stable_runs",
            Metric::StepsToSolve => "steps_to_solve",
            Metric::TimeToSolveS => "time_to_solve_s",
        }
    }
    /// Whether larger values are better.
    pub fn higher_is_better(&self) -> bool {
        !matches!(self, Metric::StepsToSolve | Metric::TimeToSolveS)
    }
    /// The metric's value in a table row (`None` where the row has none).
    pub fn of(&self, row: &crate::rl_compare::CompareRow) -> Option<f64> {
        match self {
            Metric::EvalMean => Some(row.eval_mean),
            Metric::TrainMean => Some(row.train_mean),
            Metric::SolvedRuns => Some(row.solved_runs as f64),
            Metric::StableRuns => Some(row.stable_runs as f64),
            Metric::StepsToSolve => row.steps_to_solve,
            Metric::TimeToSolveS => row.time_to_solve_s,
        }
        .filter(|v| v.is_finite())
    }
}

impl SweepSpec {
    /// Parse a sweep file (unknown keys are errors naming the key) and check what can be checked
    /// without the presets: a name, at least one preset and seed, a values list in every grid
    /// axis, `samples` with random axes and only with them, preset tables of listed presets.
    pub fn from_toml(text: &str) -> Result<Self> {
        let spec: SweepSpec =
            toml::from_str(text).map_err(|e| ExpError::SweepParse(e.to_string()))?;
        spec.check()?;
        Ok(spec)
    }

    /// A built-in sweep by name, or a sweep file when `name_or_path` ends in `.toml`.
    pub fn load(name_or_path: &str) -> Result<Self> {
        if name_or_path.ends_with(".toml") {
            let p = std::path::Path::new(name_or_path);
            let text = std::fs::read_to_string(p).map_err(|e| ExpError::io(p, e))?;
            return Self::from_toml(&text);
        }
        let text = SWEEPS
            .iter()
            .find(|(n, _)| *n == name_or_path)
            .map(|(_, t)| *t)
            .ok_or_else(|| {
                ExpError::SweepParse(format!(
                    "no built-in sweep '{name_or_path}' (built in: {}; a file path must end in .toml)",
                    SWEEPS.iter().map(|(n, _)| *n).collect::<Vec<_>>().join(", ")
                ))
            })?;
        Self::from_toml(text)
    }

    fn check(&self) -> Result<()> {
        if self.name.trim().is_empty()
            || !self
                .name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || "-_.".contains(c))
        {
            return Err(ExpError::SweepParse(format!(
                "name = \"{}\": must be non-empty letters, digits, '-', '_' or '.'",
                self.name
            )));
        }
        if self.presets.is_empty() {
            return Err(ExpError::EmptySweep("presets = [] lists no preset".into()));
        }
        let mut seen = std::collections::BTreeSet::new();
        for p in &self.presets {
            if !seen.insert(p) {
                return Err(ExpError::SweepParse(format!("presets lists \"{p}\" twice")));
            }
        }
        let seeds = self.seeds.list();
        if seeds.is_empty() {
            return Err(ExpError::EmptySweep("seeds: no seed".into()));
        }
        let mut seen = std::collections::BTreeSet::new();
        for s in &seeds {
            if !seen.insert(s) {
                return Err(ExpError::SweepParse(format!("seeds lists {s} twice")));
            }
        }
        for name in self.preset.keys() {
            if !self.presets.contains(name) {
                return Err(ExpError::SweepParse(format!(
                    "[preset.\"{name}\"]: \"{name}\" is not in presets"
                )));
            }
        }
        let mut any_random = !self.random.is_empty();
        for (scope, axes) in std::iter::once(("", self.axes()))
            .chain(self.preset.iter().map(|(n, a)| (n.as_str(), a.clone())))
        {
            let at = |k: &str| {
                if scope.is_empty() {
                    k.to_string()
                } else {
                    format!("preset.\"{scope}\".{k}")
                }
            };
            for (path, values) in &axes.grid {
                if values.is_empty() {
                    return Err(ExpError::EmptySweep(format!(
                        "{} = [] has no values (an empty grid axis)",
                        at(&format!("grid.\"{path}\""))
                    )));
                }
            }
            for (path, d) in &axes.random {
                check_distribution(&at(&format!("random.\"{path}\"")), d)?;
            }
            any_random |= !axes.random.is_empty();
        }
        if let Some(search) = &self.search {
            self.check_search(search, any_random)?;
        } else {
            match (self.samples, any_random) {
                (Some(0), _) => Err(ExpError::EmptySweep("samples = 0".into())),
                (Some(_), false) => Err(ExpError::SweepParse(
                    "samples is set but no [random] table names an axis to draw".into(),
                )),
                (None, true) => Err(ExpError::SweepParse(
                    "a [random] table needs samples = N (points to draw)".into(),
                )),
                _ => Ok(()),
            }?;
        }
        if let Some(m) = &self.report.metric {
            Metric::parse(m)?;
        }
        if let Some(s) = &self.report.suite {
            s.parse::<Suite>()
                .map_err(|e| ExpError::SweepParse(format!("report.suite: {e}")))?;
        }
        Ok(())
    }

    fn check_search(&self, search: &SearchSpec, any_random: bool) -> Result<()> {
        let bad = |why: String| Err(ExpError::SweepParse(format!("[search]: {why}")));
        if self.presets.len() != 1 {
            return bad(format!(
                "a search tunes one preset; presets lists {}",
                self.presets.len()
            ));
        }
        if !any_random {
            return bad("needs a [random] table: its axes are the search space".into());
        }
        let grids = !self.grid.is_empty() || self.preset.values().any(|a| !a.grid.is_empty());
        if grids {
            return bad("a [grid] table does not apply to a search (list the values as { choice = [...] } in [random])".into());
        }
        if self.samples.is_some() {
            return bad(
                "samples does not apply to a search: [search] trials = N counts its points".into(),
            );
        }
        if search.trials == 0 {
            return Err(ExpError::EmptySweep("[search]: trials = 0".into()));
        }
        if search.sampler != "tpe" {
            return bad(format!("sampler = \"{}\": must be \"tpe\"", search.sampler));
        }
        if search.concurrency == Some(0) {
            return bad("concurrency = 0: must be at least 1".into());
        }
        let p = &search.pruner;
        match p.kind.as_str() {
            "successive-halving" | "none" => {}
            k => {
                return bad(format!(
                    "pruner.kind = \"{k}\": must be \"successive-halving\" or \"none\""
                ))
            }
        }
        if p.min_resource == 0 {
            return bad("pruner.min_resource = 0: must be at least 1 env step".into());
        }
        if p.reduction_factor < 2 {
            return bad(format!(
                "pruner.reduction_factor = {}: must be at least 2",
                p.reduction_factor
            ));
        }
        match self.metric() {
            Metric::EvalMean | Metric::TrainMean => Ok(()),
            m => bad(format!(
                "report.metric = \"{}\": a search maximises eval_mean or train_mean",
                m.name()
            )),
        }
    }

    /// The sweep-wide axes.
    pub fn axes(&self) -> Axes {
        Axes {
            set: self.set.clone(),
            grid: self.grid.clone(),
            random: self.random.clone(),
        }
    }

    /// The report's metric (default `eval_mean`).
    pub fn metric(&self) -> Metric {
        self.report
            .metric
            .as_deref()
            .and_then(|m| Metric::parse(m).ok())
            .unwrap_or(Metric::EvalMean)
    }
}

fn check_distribution(at: &str, d: &Distribution) -> Result<()> {
    let bad = |why: &str| Err(ExpError::SweepParse(format!("{at}: {why}")));
    match d {
        Distribution::Uniform([lo, hi]) if !(lo.is_finite() && hi.is_finite() && lo <= hi) => {
            bad("uniform = [lo, hi] needs finite lo <= hi")
        }
        Distribution::LogUniform([lo, hi])
            if !(lo.is_finite() && hi.is_finite() && *lo > 0.0 && lo <= hi) =>
        {
            bad("log_uniform = [lo, hi] needs finite 0 < lo <= hi")
        }
        Distribution::Int([lo, hi]) if lo > hi => bad("int = [lo, hi] needs lo <= hi"),
        Distribution::Choice(v) if v.is_empty() => Err(ExpError::EmptySweep(format!(
            "{at}: choice = [] has no values"
        ))),
        _ => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MIN: &str = "name = \"t\"\npresets = [\"cartpole-random\"]\nseeds = 2\n";

    #[test]
    fn the_built_in_sweeps_parse() {
        for (name, _) in SWEEPS {
            let s = SweepSpec::load(name).unwrap();
            assert_eq!(&s.name, name);
        }
        assert!(SweepSpec::load("nope").is_err());
    }

    #[test]
    fn unknown_keys_empty_axes_and_stray_tables_are_refused() {
        SweepSpec::from_toml(MIN).unwrap();
        let e = SweepSpec::from_toml(&format!("{MIN}bogus = 1\n")).unwrap_err();
        assert!(e.to_string().contains("bogus"), "{e}");
        let e = SweepSpec::from_toml(&format!("{MIN}[grid]\n\"agent.x\" = []\n")).unwrap_err();
        assert!(matches!(e, ExpError::EmptySweep(_)), "{e}");
        let e = SweepSpec::from_toml(&MIN.replace("seeds = 2", "seeds = 0")).unwrap_err();
        assert!(matches!(e, ExpError::EmptySweep(_)), "{e}");
        let e = SweepSpec::from_toml(&MIN.replace("[\"cartpole-random\"]", "[]")).unwrap_err();
        assert!(matches!(e, ExpError::EmptySweep(_)), "{e}");
        let e = SweepSpec::from_toml(&format!("{MIN}[preset.other]\nset = {{ episodes = 1 }}\n"))
            .unwrap_err();
        assert!(e.to_string().contains("not in presets"), "{e}");
        let e = SweepSpec::from_toml(&format!("{MIN}samples = 3\n")).unwrap_err();
        assert!(e.to_string().contains("no [random]"), "{e}");
        let e = SweepSpec::from_toml(&format!(
            "{MIN}[random]\n\"agent.lr\" = {{ log_uniform = [1e-4, 1.0] }}\n"
        ))
        .unwrap_err();
        assert!(e.to_string().contains("samples"), "{e}");
        let e = SweepSpec::from_toml(&format!(
            "{MIN}samples = 2\n[random]\n\"agent.lr\" = {{ log_uniform = [0.0, 1.0] }}\n"
        ))
        .unwrap_err();
        assert!(e.to_string().contains("0 < lo"), "{e}");
        let e = SweepSpec::from_toml(&format!("{MIN}[report]\nmetric = \"speed\"\n")).unwrap_err();
        assert!(e.to_string().contains("speed"), "{e}");
        assert!(SweepSpec::from_toml("name = \"t\"\npresets = [").is_err());
    }
}
