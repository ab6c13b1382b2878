//! One model-based run: build the plant and the model, run the PSRL loop, write the run folder.

use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use gprl_envs::{Action, Env, Vector};
use gprl_mbrl::run::{run_mbrl, EpisodeRecord, MbrlRun, Phase, RunHooks};
use gprl_models::file::ModelFile;
use gprl_models::sim::{Plant, Simulator};
use gprl_models::{DynamicsModel, ModelSpec, Transitions};
use gprl_rl::seeding::derive_seed;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::config::{make_plant, MbrlRunConfig, HELD_OUT_STEPS};
use crate::error::{ExpError, Result};
use crate::results::PendingRun;

/// What a model-based run reports (`summary.json`, and `gprl mbrl --json`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MbrlSummary {
    /// Run name.
    pub name: String,
    /// Plant.
    pub plant: String,
    /// Model (`type`).
    pub model: String,
    /// Strategy (`psrl`, `k-psrl`, `mean`, `psal`).
    pub strategy: String,
    /// Seed.
    pub seed: u64,
    /// Random exploration episodes before the first model.
    pub random_episodes: usize,
    /// Return of every episode, random ones first.
    pub returns: Vec<f64>,
    /// Whether each episode solved the task (the last second upright, see the plant).
    pub solved: Vec<bool>,
    /// The first model-based episode that solved the task, counted from 1 after the random
    /// episodes (MC-PILCO's count); `None` when no episode did.
    pub episodes_to_solve: Option<usize>,
    /// Seconds of interaction with the plant up to the end of that episode, random episodes
    /// included.
    pub interaction_s_to_solve: Option<f64>,
    /// One-step RMSE of the last fitted model on the held-out transitions.
    pub final_rmse: Option<f64>,
    /// Fraction of held-out next-state entries inside the last model's 95 % interval.
    pub final_coverage95: Option<f64>,
    /// `d̃` of the last fitted model on its training data.
    pub final_effective_dim: Option<f64>,
    /// Number of physical parameters of the plant's simulator (the bound on SIM2GP's `d̃`).
    pub physical_params: usize,
    /// Per episode: `d̃` of the model it planned on (`None` for random episodes).
    pub effective_dims: Vec<Option<f64>>,
    /// Per episode: held-out one-step RMSE of that model.
    pub rmse: Vec<Option<f64>>,
    /// Per episode: held-out 95 % coverage of that model.
    pub coverage95: Vec<Option<f64>>,
    /// Per episode: one-step RMSE of the model the episode planned on, on the episode's own
    /// transitions (not in its training data).
    pub episode_rmse: Vec<Option<f64>>,
    /// Per episode: 95 % coverage of that model on the episode's own transitions.
    pub episode_coverage95: Vec<Option<f64>>,
    /// Wall seconds of the whole run (fits, planning and the plant).
    pub wall_s: f64,
    /// Seconds spent fitting models.
    pub fit_s: f64,
    /// Seconds spent planning (and stepping the plant).
    pub plan_s: f64,
    /// The run was stopped (Ctrl-C) after its last recorded episode, before `mbrl.episodes`:
    /// a partial run, which a suite does not reuse as finished.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub interrupted: bool,
}

/// Held-out transitions of `plant`: `episodes` episodes of [`HELD_OUT_STEPS`] uniformly random
/// actions, each from a uniformly random state (angles in `(−π, π]`, the other entries in the
/// plant's range, see [`state_box`]), seeded by `seed`. Returns the transitions and the episodes'
/// state trajectories.
pub fn held_out_transitions(
    plant: &Plant,
    episodes: usize,
    seed: u64,
) -> Result<(Transitions, Vec<Vec<Vec<f64>>>)> {
    let mut env = plant.clone();
    let sim = plant.nominal_simulator();
    let (low, high) = sim.action_bounds();
    let (ds, da) = (sim.state_dim(), sim.action_dim());
    let half = state_box(plant);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut data = Transitions::new(ds, da);
    let mut trajectories = Vec::with_capacity(episodes);
    for e in 0..episodes {
        env.reset(Some(seed.wrapping_add(e as u64)))?;
        let s0: Vec<f64> = half.iter().map(|h| rng.random_range(-h..*h)).collect();
        env.set_state(&s0)?;
        let mut traj = vec![s0];
        for _ in 0..HELD_OUT_STEPS {
            let s = env.state();
            let a: Vec<f64> = (0..da).map(|j| rng.random_range(low[j]..high[j])).collect();
            let step = env.step(&Action::Continuous(Vector::from_slice(&a)?))?;
            let next = env.state();
            data.push(&s, &a, &next)?;
            traj.push(next);
            if step.terminated || step.truncated {
                break;
            }
        }
        trajectories.push(traj);
    }
    Ok((data, trajectories))
}

/// `spec` with an FSVI model's (the residual's or `nlm-fsvi`'s) empty measurement box set to the plant's: the held-out state
/// box ([`state_box`]) and the action bounds. Other specs are returned unchanged.
pub fn with_plant_box(spec: &ModelSpec, plant: &Plant) -> ModelSpec {
    let mut spec = spec.clone();
    let fsvi = match &mut spec {
        ModelSpec::Sim2gpNlm(c) => c.fsvi.as_mut(),
        ModelSpec::NlmFsvi(c) => Some(&mut c.fsvi),
        _ => None,
    };
    if let Some(f) = fsvi.filter(|f| !f.has_box()) {
        let half = state_box(plant);
        let (lo, hi) = plant.nominal_simulator().action_bounds();
        f.measurement_low = half.iter().map(|h| -h).chain(lo).collect();
        f.measurement_high = half.into_iter().chain(hi).collect();
    }
    spec
}

/// Half-widths of the box the held-out start states are drawn from: π for angles; for the
/// others the plant's typical range (pendulum θ̇ 8 rad/s; cart-pole x 1 m, ẋ 3 m/s, θ̇ 10
/// rad/s; Furuta angular rates 15 rad/s).
pub fn state_box(plant: &Plant) -> Vec<f64> {
    let sim = plant.nominal_simulator();
    let angles = sim.angle_dims();
    let rates: &[f64] = match sim.name() {
        "pendulum" => &[0.0, 8.0],
        "cartpole" => &[1.0, 3.0, 0.0, 10.0],
        _ => &[0.0, 0.0, 15.0, 15.0],
    };
    (0..sim.state_dim())
        .map(|i| {
            if angles.contains(&i) {
                std::f64::consts::PI
            } else {
                rates.get(i).copied().filter(|v| *v > 0.0).unwrap_or(1.0)
            }
        })
        .collect()
}

/// One point of a predictive band: step, state entry, true next value, predictive mean and
/// standard deviation.
pub type BandPoint = (usize, usize, f64, f64, f64);

/// The outcome of [`run_config`]: the summary, the loop's full record, the held-out data and
/// the final model's one-step predictions along the first held-out episode.
pub struct MbrlOutcome {
    /// The summary.
    pub summary: MbrlSummary,
    /// Every episode's record.
    pub run: MbrlRun,
    /// The model file (`gprl-dynamics/1`) of the model that planned the last episode.
    pub model_file: String,
    /// One-step predictive bands along held-out episode 0: `(t, dim, true s', mean, std)`.
    pub bands: Vec<BandPoint>,
}

/// What [`run_config`] calls after every episode; `ControlFlow::Break(())` stops the run there
/// (an interruption: the outcome keeps the episodes so far and says
/// [`MbrlSummary::interrupted`]).
pub type EpisodeProgress<'a> = &'a mut dyn FnMut(&EpisodeRecord) -> ControlFlow<()>;

/// Run `cfg` (its seed replaces `cfg.mbrl.seed`), calling `progress` after every episode.
pub fn run_config(cfg: &MbrlRunConfig, progress: EpisodeProgress<'_>) -> Result<MbrlOutcome> {
    cfg.validate()?;
    let t0 = Instant::now();
    let mut plant = make_plant(&cfg.plant, cfg.unmodelled_effects)?;
    let sim: Arc<dyn Simulator> = Arc::new(plant.nominal_simulator().clone());
    let spec = with_plant_box(&cfg.model, &plant);
    let mut model = match &cfg.init_model {
        None => spec.build(sim.clone())?,
        Some(path) => {
            let (file_spec, model) = gprl_models::file::load_model(path, sim.clone())?;
            if file_spec.name() != spec.name() {
                return Err(ExpError::invalid(
                    "init_model",
                    path.display(),
                    format!(
                        "holds a {} model; the run's [model] is {}",
                        file_spec.name(),
                        spec.name()
                    ),
                ));
            }
            model
        }
    };
    let (held_out, held_traj) = held_out_transitions(
        &plant,
        cfg.held_out_episodes,
        derive_seed(cfg.seed, "held-out"),
    )?;
    let mut loop_cfg = cfg.mbrl.clone();
    loop_cfg.seed = cfg.seed;
    let judge = plant.clone();
    let solved = move |states: &[Vec<f64>]| {
        let flat: Vec<f64> = states.iter().flatten().copied().collect();
        judge.solved(&flat).unwrap_or(false)
    };
    let reward = *plant.task();
    let mut observer = |r: &EpisodeRecord| progress(r);
    let hooks = RunHooks {
        solved: Some(&solved),
        held_out: (!held_out.is_empty()).then_some(&held_out),
        observer: Some(&mut observer),
    };
    let run = run_mbrl(&mut plant, model.as_mut(), &reward, &loop_cfg, hooks)?;
    let first_steps = held_traj.first().map_or(0, |t| t.len().saturating_sub(1));
    let bands = bands(model.as_ref(), first_steps, &held_out)?;
    let last = run.episodes.iter().rev().find(|e| e.phase == Phase::Model);
    let dt = sim.dt();
    let interaction_s_to_solve = run.episodes_to_solve.map(|k| {
        run.episodes[..run.random_episodes + k]
            .iter()
            .map(|e| e.length as f64 * dt)
            .sum()
    });
    let summary = MbrlSummary {
        name: cfg.name.clone(),
        plant: cfg.plant.clone(),
        model: cfg.model.name().to_string(),
        strategy: cfg.mbrl.strategy.name().to_string(),
        seed: cfg.seed,
        random_episodes: run.random_episodes,
        returns: run.episodes.iter().map(|e| e.episode_return).collect(),
        solved: run.episodes.iter().map(|e| e.solved).collect(),
        episodes_to_solve: run.episodes_to_solve,
        interaction_s_to_solve,
        final_rmse: last.and_then(|e| e.model_error.as_ref()).map(|m| m.rmse),
        final_coverage95: last
            .and_then(|e| e.model_error.as_ref())
            .map(|m| m.coverage95),
        final_effective_dim: last.and_then(|e| e.effective_dim),
        physical_params: sim.param_names().len(),
        effective_dims: run.episodes.iter().map(|e| e.effective_dim).collect(),
        rmse: run
            .episodes
            .iter()
            .map(|e| e.model_error.as_ref().map(|m| m.rmse))
            .collect(),
        coverage95: run
            .episodes
            .iter()
            .map(|e| e.model_error.as_ref().map(|m| m.coverage95))
            .collect(),
        episode_rmse: run
            .episodes
            .iter()
            .map(|e| e.episode_error.as_ref().map(|m| m.rmse))
            .collect(),
        episode_coverage95: run
            .episodes
            .iter()
            .map(|e| e.episode_error.as_ref().map(|m| m.coverage95))
            .collect(),
        wall_s: t0.elapsed().as_secs_f64(),
        fit_s: run.episodes.iter().map(|e| e.fit_seconds).sum(),
        plan_s: run.episodes.iter().map(|e| e.plan_seconds).sum(),
        interrupted: run.stopped_early,
    };
    let model_file = ModelFile::of(&spec, model.as_ref(), sim.as_ref())?.to_json()?;
    Ok(MbrlOutcome {
        summary,
        run,
        model_file,
        bands,
    })
}

/// One-step predictive mean and standard deviation of `model` along the first held-out
/// trajectory (teacher-forced: each prediction starts from the true state).
fn bands(
    model: &dyn DynamicsModel,
    first_episode_steps: usize,
    held_out: &Transitions,
) -> Result<Vec<BandPoint>> {
    let ds = held_out.state_dim;
    let steps = first_episode_steps.min(held_out.len());
    let mut out = Vec::with_capacity(steps * ds);
    let mut mean = vec![0.0; ds];
    let mut cov = vec![0.0; ds * ds];
    for t in 0..steps {
        let (s, a, next) = held_out.row(t);
        model.predict(s, a, &mut mean, &mut cov)?;
        for j in 0..ds {
            out.push((t, j, next[j], mean[j], cov[j * ds + j].max(0.0).sqrt()));
        }
    }
    Ok(out)
}

/// The files of a model-based run folder besides `config.toml`: `episodes.csv` (one row per
/// episode), `bands.csv` (the held-out predictive bands), `run.json` (every episode's states and
/// actions), `model.json` (the model that planned the last episode, [`gprl_models::file`]) and
/// `summary.json`.
pub fn run_files(out: &MbrlOutcome) -> Result<Vec<(&'static str, String)>> {
    let mut csv = String::from(
        "episode,phase,return,length,solved,data_size,fit_s,plan_s,effective_dim,rmse,coverage95,episode_rmse,episode_coverage95\n",
    );
    let opt = |v: Option<f64>| v.map(|x| format!("{x}")).unwrap_or_default();
    for e in &out.run.episodes {
        csv.push_str(&format!(
            "{},{},{},{},{},{},{:.6},{:.6},{},{},{},{},{}\n",
            e.episode,
            match e.phase {
                Phase::Random => "random",
                Phase::Model => "model",
            },
            e.episode_return,
            e.length,
            e.solved,
            e.data_size,
            e.fit_seconds,
            e.plan_seconds,
            opt(e.effective_dim),
            opt(e.model_error.as_ref().map(|m| m.rmse)),
            opt(e.model_error.as_ref().map(|m| m.coverage95)),
            opt(e.episode_error.as_ref().map(|m| m.rmse)),
            opt(e.episode_error.as_ref().map(|m| m.coverage95)),
        ));
    }
    let mut bands = String::from("t,dim,true,mean,std\n");
    for (t, j, y, m, s) in &out.bands {
        bands.push_str(&format!("{t},{j},{y},{m},{s}\n"));
    }
    Ok(vec![
        ("episodes.csv", csv),
        ("bands.csv", bands),
        ("run.json", serde_json::to_string(&out.run)?),
        ("model.json", out.model_file.clone()),
        ("summary.json", serde_json::to_string_pretty(&out.summary)?),
    ])
}

/// Run `cfg` and write its run folder `dir` atomically (refusing an existing non-empty folder
/// before anything runs). Returns the outcome and the folder.
pub fn run_to_folder(
    cfg: &MbrlRunConfig,
    dir: &Path,
    progress: EpisodeProgress<'_>,
) -> Result<(MbrlOutcome, PathBuf)> {
    let pending = PendingRun::create_with_config(dir, &cfg.to_toml()?)?;
    let out = run_config(cfg, progress)?;
    let files = run_files(&out)?;
    let dir = pending.publish(&files)?;
    Ok((out, dir))
}

/// Read a model-based run folder's summary.
pub fn read_summary(dir: &Path) -> Result<MbrlSummary> {
    let p = dir.join("summary.json");
    let text = std::fs::read_to_string(&p).map_err(|e| ExpError::io(&p, e))?;
    Ok(serde_json::from_str(&text)?)
}
