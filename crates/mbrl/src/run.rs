//! The deep model-based RL loop: [`run_mbrl`].
//!
//! Per episode `e = 0, 1, …` (seed `cfg.seed + e` for the plant's reset):
//!
//! 1. The first `random_episodes` episodes act uniformly at random in the action box.
//! 2. Every later (model-based) episode first fits the model on **all** transitions so far
//!    (every `refit_every` model-based episodes; always on the first), then builds the planning
//!    model by [`Strategy`]: PSRL draws one posterior function sample for the whole episode, K-PSRL
//!    draws `k` and plans on their mean cost ([`KSampleDynamics`]), Mean plans on the posterior
//!    mean, PSAL plans on the model's predictive uncertainty ([`PsalDynamics`]).
//! 3. It acts by receding-horizon MPC ([`Planner`], Watson & Peters 2022): a warm start at
//!    `t = 0`, then at every control step the planning model is moved to the plant's current
//!    `env.state()` with `steps_left = episode_steps − t`, and [`Planner::step`] (the time shift
//!    of the search distribution, `iters_per_step` iterations) gives the action.
//! 4. Each step's `(s, a, s')` (`s`, `s'` from `env.state()`) joins the data set.
//!
//! All randomness (fits, posterior samples, random actions) comes from one `ChaCha8Rng` seeded
//! by `cfg.seed`, the planners are seeded by the episode's seed, so a run is a function of its
//! configuration (wall times aside).

use std::time::Instant;

use gprl_control::dynamics::{Dynamics, Reward, RewardFn, VectorDynamics};
use gprl_control::mpc::Planner;
use gprl_envs::{Action, Env, Space, Vector};
use gprl_models::{DynamicsModel, FitSummary, Transitions};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::config::{MbrlConfig, Strategy};
use crate::error::{MbrlError, Result};
use crate::planning::{KSampleDynamics, PsalDynamics};

/// One-step error of the model's predictive distribution on a held-out data set.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HeldOutError {
    /// Root mean squared error of the predictive mean of `s'` over all points and entries.
    pub rmse: f64,
    /// Fraction of the `N · d_s` entries of `s'` inside the marginal 95 % interval
    /// `mean ± 1.96 √Σ_ii` (aleatoric noise included).
    pub coverage95: f64,
    /// Held-out transitions `N`.
    pub points: usize,
}

/// Whether an episode acted at random or planned on a model.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Phase {
    /// Uniformly random actions (before the first model).
    Random,
    /// MPC on the planning model of the run's strategy.
    Model,
}

/// What one episode of [`run_mbrl`] records.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpisodeRecord {
    /// Episode index, random episodes included (0-based).
    pub episode: usize,
    /// Random or model-based.
    pub phase: Phase,
    /// Seed of the plant's reset.
    pub seed: u64,
    /// Sum of the plant's rewards.
    pub episode_return: f64,
    /// Steps taken.
    pub length: usize,
    /// `env.state()` at every step, the initial state included (`length + 1` rows).
    pub states: Vec<Vec<f64>>,
    /// Actions taken (`length` rows).
    pub actions: Vec<Vec<f64>>,
    /// The fit before this episode (`None` for random episodes and episodes without a refit).
    pub fit: Option<FitSummary>,
    /// Transitions the planning model was fitted on (0 for random episodes).
    pub data_size: usize,
    /// Wall seconds of the fit.
    pub fit_seconds: f64,
    /// Wall seconds of planning (sampling the planning model, warm start and every step).
    pub plan_seconds: f64,
    /// The model's effective dimension `d̃` on the data it was fitted on (after a refit).
    pub effective_dim: Option<f64>,
    /// The model's error on the held-out set ([`RunHooks::held_out`]), after this episode's fit.
    pub model_error: Option<HeldOutError>,
    /// The error of the model this episode planned on, on the episode's own transitions (held
    /// out from its fit: the data it is about to be refitted on). `None` for random episodes
    /// and for an unfitted model.
    #[serde(default)]
    pub episode_error: Option<HeldOutError>,
    /// Whether the solved predicate held on [`EpisodeRecord::states`] (false without one).
    pub solved: bool,
    /// M-steps of the planner that needed the jitter fallback.
    pub planner_fallbacks: usize,
}

/// The record of a [`run_mbrl`] run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MbrlRun {
    /// The model's name.
    pub model: String,
    /// The strategy.
    pub strategy: Strategy,
    /// Random exploration episodes at the start.
    pub random_episodes: usize,
    /// Every episode, random ones first.
    pub episodes: Vec<EpisodeRecord>,
    /// The first model-based episode whose states satisfy the solved predicate, counted from 1
    /// after the random episodes (the random episodes are not counted); `None` if none did.
    pub episodes_to_solve: Option<usize>,
    /// Whether the observer stopped the run before its last episode (an interruption).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub stopped_early: bool,
}

/// A solved predicate over an episode's states (`[length + 1][d_s]`).
pub type SolvedFn<'a> = &'a dyn Fn(&[Vec<f64>]) -> bool;

/// An episode observer of [`RunHooks`]: `Break` ends the run after that episode.
pub type Observer<'a> = &'a mut dyn FnMut(&EpisodeRecord) -> std::ops::ControlFlow<()>;

/// An action source of [`act`]: the plant and the step index to an action.
type PolicyFn<'a> = &'a mut dyn FnMut(&dyn Env, usize) -> Result<Vec<f64>>;

/// Optional hooks of [`run_mbrl`]; `RunHooks::default()` has none.
#[derive(Default)]
pub struct RunHooks<'a> {
    /// Whether an episode's states (`[length + 1][d_s]`) solve the task.
    pub solved: Option<SolvedFn<'a>>,
    /// Held-out transitions for [`EpisodeRecord::model_error`].
    pub held_out: Option<&'a Transitions>,
    /// Called with every episode's record as soon as it is complete; returning
    /// `ControlFlow::Break(())` ends the run there (the record is kept and the run returned
    /// with [`MbrlRun::stopped_early`] set: how an interrupted run keeps what it did).
    pub observer: Option<Observer<'a>>,
}

/// One-step RMSE and 95 % coverage of `model`'s predictive distribution on `data`.
pub fn held_out_error(model: &dyn DynamicsModel, data: &Transitions) -> Result<HeldOutError> {
    data.validate()?;
    let (n, d) = (data.len(), data.state_dim);
    let mut mean = vec![0.0; n * d];
    let mut cov = vec![0.0; n * d * d];
    model.predict(&data.states, &data.actions, &mut mean, &mut cov)?;
    let (mut se, mut inside) = (0.0, 0usize);
    for i in 0..n {
        for j in 0..d {
            let e = data.next[i * d + j] - mean[i * d + j];
            se += e * e;
            let sd = cov[i * d * d + j * d + j].max(0.0).sqrt();
            inside += usize::from(e.abs() <= 1.96 * sd);
        }
    }
    let m = (n * d).max(1) as f64;
    Ok(HeldOutError {
        rmse: (se / m).sqrt(),
        coverage95: inside as f64 / m,
        points: n,
    })
}

/// Run model-based RL on `plant` with `model` and the known `reward` (the planning reward; the
/// recorded returns are the plant's own rewards). See the module docs for the loop.
///
/// Errors: an invalid `cfg` ([`MbrlError::InvalidConfig`], or the planner's), a plant whose
/// action space is not a bounded box, a model whose dimensions differ from the plant's
/// ([`MbrlError::ShapeMismatch`]), and any error of the plant, the model or the planner.
pub fn run_mbrl(
    plant: &mut dyn Env,
    model: &mut dyn DynamicsModel,
    reward: &dyn RewardFn,
    cfg: &MbrlConfig,
    mut hooks: RunHooks<'_>,
) -> Result<MbrlRun> {
    cfg.validate()?;
    let Space::Box { low, high } = plant.action_space() else {
        return Err(gprl_control::ControlError::UnsupportedActionSpace {
            env: plant.id().to_string(),
        }
        .into());
    };
    if !low.iter().chain(&high).all(|v| v.is_finite()) {
        return Err(gprl_control::ControlError::UnsupportedActionSpace {
            env: plant.id().to_string(),
        }
        .into());
    }
    let (ds, da) = (plant.state().len(), low.len());
    for (what, expected, got) in [
        ("model state_dim (the plant's state)", ds, model.state_dim()),
        (
            "model action_dim (the plant's actions)",
            da,
            model.action_dim(),
        ),
    ] {
        if expected != got {
            return Err(MbrlError::ShapeMismatch {
                what,
                expected,
                got,
            });
        }
    }
    let dt = plant.dt();
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
    let mut data = Transitions::new(ds, da);
    let seeds = gprl_control::seed_sequence("episodes", cfg.seed, cfg.total_episodes())?;
    let mut run = MbrlRun {
        model: model.name().to_string(),
        strategy: cfg.strategy.clone(),
        random_episodes: cfg.random_episodes,
        episodes: Vec::with_capacity(cfg.total_episodes()),
        episodes_to_solve: None,
        stopped_early: false,
    };
    let mut last_error = None;
    for (episode, seed) in seeds.enumerate() {
        plant.reset(Some(seed))?;
        let random = episode < cfg.random_episodes;
        let mut rec = EpisodeRecord {
            episode,
            phase: if random { Phase::Random } else { Phase::Model },
            seed,
            episode_return: 0.0,
            length: 0,
            states: vec![plant.state()],
            actions: Vec::new(),
            fit: None,
            data_size: 0,
            fit_seconds: 0.0,
            plan_seconds: 0.0,
            effective_dim: None,
            model_error: None,
            episode_error: None,
            solved: false,
            planner_fallbacks: 0,
        };
        if random {
            let mut policy = |_: &dyn Env, _: usize| -> Result<Vec<f64>> {
                Ok(low
                    .iter()
                    .zip(&high)
                    .map(|(l, h)| l + (h - l) * rng.random::<f64>())
                    .collect())
            };
            act(plant, cfg.episode_steps, &mut data, &mut rec, &mut policy)?;
        } else {
            let mb = episode - cfg.random_episodes;
            if mb % cfg.refit_every == 0 && !data.is_empty() {
                let tic = Instant::now();
                rec.fit = Some(model.fit(&data, &mut rng)?);
                rec.fit_seconds = tic.elapsed().as_secs_f64();
                rec.effective_dim = Some(model.effective_dim(&data)?);
                last_error = match hooks.held_out {
                    Some(h) => Some(held_out_error(&*model, h)?),
                    None => None,
                };
            }
            rec.data_size = data.len();
            rec.model_error = last_error.clone();
            let fitted_on = data.len();
            let m: &dyn DynamicsModel = &*model;
            let tic = Instant::now();
            // The plant's own time limit (a `TimeLimit` wrapper) caps the planning horizon too.
            let steps = cfg
                .episode_steps
                .min(plant.max_episode_steps().unwrap_or(usize::MAX));
            match &cfg.strategy {
                Strategy::Psrl => {
                    let sample = m.sample(&mut rng)?;
                    mpc_episode(plant, cfg, seed, steps, &mut data, &mut rec, |s, left| {
                        let v = VectorDynamics::new(
                            sample.as_ref(),
                            Reward::Known(reward),
                            &low,
                            &high,
                            dt,
                            s,
                        )?;
                        Ok(v.with_steps_left(left))
                    })?;
                }
                Strategy::Mean => {
                    let mean = m.mean_model()?;
                    mpc_episode(plant, cfg, seed, steps, &mut data, &mut rec, |s, left| {
                        let v = VectorDynamics::new(
                            mean.as_ref(),
                            Reward::Known(reward),
                            &low,
                            &high,
                            dt,
                            s,
                        )?;
                        Ok(v.with_steps_left(left))
                    })?;
                }
                Strategy::KPsrl { k } => {
                    let samples = (0..*k)
                        .map(|_| m.sample(&mut rng))
                        .collect::<std::result::Result<Vec<_>, _>>()?;
                    mpc_episode(plant, cfg, seed, steps, &mut data, &mut rec, |s, left| {
                        let v = KSampleDynamics::new(&samples, reward, &low, &high, dt, s)?;
                        Ok(v.with_steps_left(left))
                    })?;
                }
                Strategy::Psal {
                    objective,
                    reward_weight,
                } => {
                    mpc_episode(plant, cfg, seed, steps, &mut data, &mut rec, |s, left| {
                        let v = PsalDynamics::new(
                            m,
                            reward,
                            *reward_weight,
                            *objective,
                            &low,
                            &high,
                            dt,
                            s,
                        );
                        Ok(v.with_steps_left(left))
                    })?;
                }
            }
            // Planning time: the whole episode's wall time less the plant's steps (negligible
            // for a simulated plant; documented as planning).
            rec.plan_seconds = tic.elapsed().as_secs_f64();
            if fitted_on > 0 && data.len() > fitted_on {
                let new: Vec<usize> = (fitted_on..data.len()).collect();
                rec.episode_error = Some(held_out_error(m, &data.select(&new))?);
            }
        }
        if let Some(solved) = hooks.solved {
            rec.solved = solved(&rec.states);
        }
        if !random && rec.solved && run.episodes_to_solve.is_none() {
            run.episodes_to_solve = Some(episode - cfg.random_episodes + 1);
        }
        let flow = hooks
            .observer
            .as_mut()
            .map_or(std::ops::ControlFlow::Continue(()), |obs| obs(&rec));
        run.episodes.push(rec);
        if flow.is_break() {
            run.stopped_early = true;
            break;
        }
    }
    Ok(run)
}

/// Step `plant` for up to `steps` steps with the actions of `policy(plant, t)`, recording into
/// `data` and `rec`.
fn act(
    plant: &mut dyn Env,
    steps: usize,
    data: &mut Transitions,
    rec: &mut EpisodeRecord,
    policy: PolicyFn<'_>,
) -> Result<()> {
    for t in 0..steps {
        let a = policy(&*plant, t)?;
        let s = plant.state();
        let step = plant.step(&Action::Continuous(Vector::from_slice(&a)?))?;
        let next = plant.state();
        data.push(&s, &a, &next)?;
        rec.episode_return += step.reward;
        rec.length += 1;
        rec.states.push(next);
        rec.actions.push(a);
        if step.terminated || step.truncated {
            break;
        }
    }
    Ok(())
}

/// One MPC episode: the planner on `at(state, steps_left)`, re-made at every control step.
fn mpc_episode<D: Dynamics>(
    plant: &mut dyn Env,
    cfg: &MbrlConfig,
    seed: u64,
    steps: usize,
    data: &mut Transitions,
    rec: &mut EpisodeRecord,
    at: impl Fn(Vec<f64>, usize) -> gprl_control::Result<D>,
) -> Result<()> {
    let first = at(plant.state(), steps)?;
    let mut planner = Planner::new(&cfg.planner, &first, seed)?;
    planner.warm_start(&first)?;
    let mut first = Some(first);
    let mut policy = |env: &dyn Env, t: usize| -> Result<Vec<f64>> {
        let dynamics = match first.take() {
            Some(d) => d,
            None => at(env.state(), steps - t)?,
        };
        Ok(planner.step(&dynamics)?.0)
    };
    act(plant, steps, data, rec, &mut policy)?;
    rec.planner_fallbacks = planner.fallbacks;
    Ok(())
}
