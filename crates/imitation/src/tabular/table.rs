//! The method × setting table of returns (the notebook's cell "Report results"), run for both
//! tasks, beside the reference values.
//!
//! For each [`Task`] every method learns on the nominal dynamics from the same demonstrations;
//! each policy is then evaluated on the nominal and the windy dynamics with the notebook's
//! [`notebook_return`] (`policy_eval(π, stationary_distribution(...))`: `(1 − γ)` times the
//! expected discounted return from the initial distribution, the occupancy iterated to the
//! notebook's tolerance of 1e-4). [`TabularTable::converged`] holds the same policies evaluated
//! to a tolerance of 1e-15.
//!
//! "expert" is the notebook's "Soft Expert" row, the α = 0.1 soft-optimal policy (its returns are
//! the reference's 1.237 / 0.266); the notebook's "Greedy Soft Expert" row, the policy the
//! demonstrations actually follow, is [`TabularTable::greedy_expert`].

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::bc::behaviour_cloning;
use super::classifier::classifier_irl;
use super::csil::csil;
use super::demos::{simulate, DemoRng, Demonstrations, EPISODES};
use super::evaluate::{converged_return, notebook_return};
use super::expert::{greedy_policy, soft_expert};
use super::gail::{gail, GailConfig};
use super::grid::{Task, Wind};
use super::iqlearn::{inverse_q_learning, IqLearnConfig};
use super::meirl::{max_ent_irl, MeIrlConfig};
use super::ppil::{proximal_point_imitation_learning, PpilConfig};
use super::soft::uniform_policy;
use crate::error::{ImitationError, Result};

/// The eight methods of the table.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// The demonstrator: the α = 0.1 soft-optimal policy.
    Expert,
    /// Count-based behaviour cloning.
    Bc,
    /// Coherent soft imitation learning.
    Csil,
    /// Inverse soft-Q learning.
    #[serde(rename = "iqlearn")]
    IqLearn,
    /// Proximal point imitation learning.
    Ppil,
    /// Generative adversarial imitation learning.
    Gail,
    /// Maximum-entropy IRL.
    #[serde(rename = "meirl")]
    MeIrl,
    /// Offline classifier-style IRL.
    ClassifierIrl,
}

impl Method {
    /// The table's rows, in order.
    pub const ALL: [Method; 8] = [
        Method::Expert,
        Method::Bc,
        Method::Csil,
        Method::IqLearn,
        Method::Ppil,
        Method::Gail,
        Method::MeIrl,
        Method::ClassifierIrl,
    ];

    /// The name used in the table and its JSON.
    pub fn name(self) -> &'static str {
        match self {
            Method::Expert => "expert",
            Method::Bc => "bc",
            Method::Csil => "csil",
            Method::IqLearn => "iqlearn",
            Method::Ppil => "ppil",
            Method::Gail => "gail",
            Method::MeIrl => "meirl",
            Method::ClassifierIrl => "classifier-irl",
        }
    }

    /// The method called `name`.
    pub fn from_name(name: &str) -> Result<Self> {
        Self::ALL
            .into_iter()
            .find(|m| m.name() == name)
            .ok_or_else(|| ImitationError::UnknownName {
                what: "method",
                name: name.into(),
                expected: Self::ALL.map(Method::name).join(", "),
            })
    }
}

/// A column of the table: the task the methods learn, and the dynamics that evaluate them.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Setting {
    /// Reward, absorbing states and initial distribution.
    pub task: Task,
    /// Evaluation dynamics.
    pub wind: Wind,
}

impl Setting {
    /// The table's columns, in order: sparse-nominal, sparse-windy, dense-nominal, dense-windy.
    pub const ALL: [Setting; 4] = [
        Setting::new(Task::Sparse, Wind::Nominal),
        Setting::new(Task::Sparse, Wind::Windy),
        Setting::new(Task::Dense, Wind::Nominal),
        Setting::new(Task::Dense, Wind::Windy),
    ];

    /// The setting of `task` evaluated under `wind`.
    pub const fn new(task: Task, wind: Wind) -> Self {
        Self { task, wind }
    }

    /// `"sparse-nominal"`, `"sparse-windy"`, `"dense-nominal"` or `"dense-windy"`.
    pub fn name(self) -> String {
        format!("{}-{}", self.task.name(), self.wind.name())
    }
}

/// The experiment's settings. The defaults are the notebook's: seed 0 of JAX's Threefry stream
/// (the notebook's `jax.random.PRNGKey(0)`), 100 demonstration episodes and each baseline's
/// notebook settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TabularConfig {
    /// Seed of the demonstrations' draws.
    pub seed: u64,
    /// Where the demonstrations' draws come from.
    pub demo_rng: DemoRng,
    /// Demonstration episodes.
    pub episodes: usize,
    /// ME-IRL's settings.
    pub meirl: MeIrlConfig,
    /// GAIL's settings.
    pub gail: GailConfig,
    /// IQ-Learn's settings.
    pub iqlearn: IqLearnConfig,
    /// PPIL's settings.
    pub ppil: PpilConfig,
}

impl Default for TabularConfig {
    fn default() -> Self {
        Self {
            seed: 0,
            demo_rng: DemoRng::Threefry,
            episodes: EPISODES,
            meirl: MeIrlConfig::default(),
            gail: GailConfig::default(),
            iqlearn: IqLearnConfig::default(),
            ppil: PpilConfig::default(),
        }
    }
}

impl TabularConfig {
    /// Typed error for a value out of range.
    pub fn validate(&self) -> Result<()> {
        if self.episodes == 0 {
            return Err(ImitationError::InvalidConfig {
                field: "episodes",
                value: "0".into(),
                reason: "needs at least one demonstration episode",
            });
        }
        self.meirl.validate()?;
        self.gail.validate()?;
        self.iqlearn.validate()?;
        self.ppil.validate()
    }
}

/// Every policy of one task, learned on its nominal dynamics.
#[derive(Clone, Debug)]
pub struct TaskRun {
    /// The task.
    pub task: Task,
    /// The demonstrations.
    pub demos: Demonstrations,
    /// The greedy version of the soft expert (what the demonstrations follow).
    pub greedy_expert: Vec<f64>,
    /// Each method's policy, `[S, A]`.
    pub policies: BTreeMap<Method, Vec<f64>>,
}

/// Learn every method's policy for `task`.
pub fn run_task(task: Task, cfg: &TabularConfig) -> Result<TaskRun> {
    cfg.validate()?;
    let mdp = task.mdp(Wind::Nominal)?;
    let (s, a) = (mdp.n_states(), mdp.n_actions());
    let prior = uniform_policy(s, a);
    let expert = soft_expert(&mdp)?;
    let demos = simulate(
        &mdp,
        &expert.policy,
        &task.absorbing(),
        cfg.episodes,
        cfg.demo_rng,
        cfg.seed,
    )?;
    let distribution = demos.distribution();
    let bc = behaviour_cloning(&demos.counts, &prior, a)?;
    let mut policies = BTreeMap::new();
    let greedy_expert = greedy_policy(&expert.policy, a);
    policies.insert(Method::Csil, csil(&mdp, &bc, &prior)?.solution.policy);
    policies.insert(
        Method::ClassifierIrl,
        classifier_irl(&mdp, &demos.counts, &bc, &prior)?.policy,
    );
    policies.insert(
        Method::MeIrl,
        max_ent_irl(&mdp, &distribution, &prior, &cfg.meirl)?
            .solution
            .policy,
    );
    policies.insert(
        Method::Gail,
        gail(&mdp, &demos.counts, &prior, &cfg.gail)?
            .solution
            .policy,
    );
    policies.insert(
        Method::IqLearn,
        inverse_q_learning(&mdp, &distribution, &prior, &cfg.iqlearn)?
            .solution
            .policy,
    );
    policies.insert(
        Method::Ppil,
        proximal_point_imitation_learning(&mdp, &distribution, &prior, &cfg.ppil)?
            .solution
            .policy,
    );
    policies.insert(Method::Bc, bc);
    policies.insert(Method::Expert, expert.policy);
    Ok(TaskRun {
        task,
        demos,
        greedy_expert,
        policies,
    })
}

/// Returns by method, then by setting: `table[method][setting]`.
pub type ReturnTable = BTreeMap<String, BTreeMap<String, f64>>;

/// What the demonstrations of one task were.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct DemoSummary {
    /// Episodes recorded.
    pub episodes: usize,
    /// Steps recorded.
    pub steps: usize,
    /// Distinct states visited.
    pub visited_states: usize,
}

/// The table and everything beside it.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct TabularTable {
    /// The returns as the notebook computes them (occupancy to a tolerance of 1e-4).
    pub table: ReturnTable,
    /// The same policies' returns with the occupancy converged (tolerance 1e-15).
    pub converged: ReturnTable,
    /// The notebook's "Greedy Soft Expert" row by setting (the demonstrator's own policy).
    pub greedy_expert: BTreeMap<String, f64>,
    /// The reference values ([`reference()`]: the nominal columns only).
    pub reference: ReturnTable,
    /// `table − reference` where a reference value exists.
    pub difference: ReturnTable,
    /// The notebook re-run with JAX ([`jax_rerun()`]), every cell (and the greedy expert).
    pub jax_rerun: ReturnTable,
    /// The demonstrations of each task (`"sparse"`, `"dense"`).
    pub demonstrations: BTreeMap<String, DemoSummary>,
    /// The configuration that made the table.
    pub config: TabularConfig,
}

fn cells(rows: &[(Method, [Option<f64>; 4])]) -> ReturnTable {
    rows.iter()
        .map(|(m, vals)| {
            let row = Setting::ALL
                .iter()
                .zip(vals)
                .filter_map(|(s, v)| v.map(|v| (s.name(), v)))
                .collect();
            (m.name().to_string(), row)
        })
        .collect()
}

/// The reference table of the implementation notes (a re-run of the notebook on CPU, three
/// decimals; nominal columns only): sparse nominal / dense nominal.
pub fn reference() -> ReturnTable {
    let nominal = |sparse: f64, dense: f64| [Some(sparse), None, Some(dense), None];
    cells(&[
        (Method::Expert, nominal(1.237, 0.266)),
        (Method::Bc, nominal(1.237, 0.210)),
        (Method::Csil, nominal(1.237, 0.257)),
        (Method::IqLearn, nominal(1.237, 0.250)),
        (Method::Ppil, nominal(1.237, 0.239)),
        (Method::Gail, nominal(1.237, 0.253)),
        (Method::MeIrl, nominal(1.131, 0.254)),
    ])
}

/// Every cell of the notebook's table as its own code computes it with JAX 0.10.2 (CPU, x64),
/// both tasks, printed by `python3 tools/csil_tabular_reference.py` (nine decimals): the eight
/// methods and, as `"greedy-expert"`, the notebook's "Greedy Soft Expert" row.
pub fn jax_rerun() -> ReturnTable {
    let mut t = cells(&[
        (
            Method::Expert,
            [
                Some(1.237265660),
                Some(0.051637645),
                Some(0.265719497),
                Some(0.122558087),
            ],
        ),
        (
            Method::Bc,
            [
                Some(1.237352633),
                Some(0.002071129),
                Some(0.209619917),
                Some(0.083243664),
            ],
        ),
        (
            Method::Csil,
            [
                Some(1.237369645),
                Some(0.043883895),
                Some(0.257337384),
                Some(0.115893888),
            ],
        ),
        (
            Method::IqLearn,
            [
                Some(1.237369645),
                Some(0.002071414),
                Some(0.249916835),
                Some(0.108121791),
            ],
        ),
        (
            Method::Ppil,
            [
                Some(1.237369645),
                Some(0.001964121),
                Some(0.238978108),
                Some(0.100361273),
            ],
        ),
        (
            Method::Gail,
            [
                Some(1.237369645),
                Some(0.042756009),
                Some(0.252974436),
                Some(0.108269104),
            ],
        ),
        (
            Method::MeIrl,
            [
                Some(1.131054962),
                Some(0.035839932),
                Some(0.254044520),
                Some(0.117789906),
            ],
        ),
        (
            Method::ClassifierIrl,
            [
                Some(1.237369645),
                Some(0.043883895),
                Some(0.251631108),
                Some(0.106712479),
            ],
        ),
    ]);
    let greedy = [1.237369645, 0.051891746, 0.270709753, 0.121351574];
    t.insert(
        "greedy-expert".into(),
        Setting::ALL
            .iter()
            .zip(greedy)
            .map(|(s, v)| (s.name(), v))
            .collect(),
    );
    t
}

/// Run the experiment: both tasks, every method, all four settings.
pub fn tabular_table(cfg: &TabularConfig) -> Result<TabularTable> {
    cfg.validate()?;
    let runs = std::thread::scope(|scope| {
        let handles: Vec<_> = Task::ALL
            .iter()
            .map(|&task| scope.spawn(move || run_task(task, cfg)))
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().expect("a task's thread panicked"))
            .collect::<Result<Vec<_>>>()
    })?;
    let mut table = ReturnTable::new();
    let mut converged = ReturnTable::new();
    let mut greedy = BTreeMap::new();
    let mut demonstrations = BTreeMap::new();
    for run in &runs {
        demonstrations.insert(
            run.task.name().to_string(),
            DemoSummary {
                episodes: run.demos.episodes,
                steps: run.demos.steps.len(),
                visited_states: {
                    let mut s: Vec<usize> = run.demos.steps.iter().map(|p| p.0).collect();
                    s.sort_unstable();
                    s.dedup();
                    s.len()
                },
            },
        );
        for wind in Wind::ALL {
            let setting = Setting::new(run.task, wind).name();
            let mdp = run.task.mdp(wind)?;
            for (method, policy) in &run.policies {
                let name = method.name().to_string();
                table
                    .entry(name.clone())
                    .or_default()
                    .insert(setting.clone(), notebook_return(&mdp, policy)?);
                converged
                    .entry(name)
                    .or_default()
                    .insert(setting.clone(), converged_return(&mdp, policy)?);
            }
            greedy.insert(setting, notebook_return(&mdp, &run.greedy_expert)?);
        }
    }
    let reference = reference();
    let difference = reference
        .iter()
        .map(|(m, row)| {
            let diffs = row
                .iter()
                .filter_map(|(s, r)| {
                    table
                        .get(m)
                        .and_then(|t| t.get(s))
                        .map(|v| (s.clone(), v - r))
                })
                .collect();
            (m.clone(), diffs)
        })
        .collect();
    Ok(TabularTable {
        table,
        converged,
        greedy_expert: greedy,
        reference,
        difference,
        jax_rerun: jax_rerun(),
        demonstrations,
        config: cfg.clone(),
    })
}
