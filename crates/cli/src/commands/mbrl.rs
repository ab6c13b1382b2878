//! `gprl mbrl`: model-based RL on the plants of `gprl_models::sim` — a Bayesian dynamics model
//! (SIM2GP, SIM2GP + NLM, NLM, GP, ensemble, nominal simulator) refitted every episode and
//! planned on by the control crate's MPC (posterior sampling RL by default), into a run folder
//! (config.toml, episodes.csv, bands.csv, run.json, model.json, summary.json).
//!
//! `gprl mbrl --preset NAME --seed S`, or `gprl mbrl --env PLANT --model M [--planner METHOD]
//! [--strategy S] --episodes N` (the plant's SIM2GP preset with the model, planner and strategy
//! replaced); `--init-model FILE` starts from a saved model (a run folder's `model.json`).

use anyhow::{bail, Context, Result};
use clap::Args;
use gprl_experiments::mbrl::{run_config, run_to_folder, MbrlRunConfig, MbrlSummary, PLANTS};
use gprl_experiments::presets::list_mbrl_presets;
use gprl_mbrl::run::{EpisodeRecord, Phase};
use gprl_mbrl::Strategy;
use gprl_models::ModelSpec;
use std::ops::ControlFlow;
use std::path::PathBuf;

use crate::interrupt::Interrupted;
use crate::output::{refuse_non_empty_dir, Out};

/// `gprl mbrl`.
#[derive(Args, Debug)]
pub struct MbrlArgs {
    /// A model-based preset (`gprl presets` lists them) or a run file (`.toml`).
    #[arg(long, conflicts_with = "env")]
    pub preset: Option<String>,
    /// The plant: pendulum-swingup, cartpole-swingup (MC-PILCO's cart-pole) or qube-swingup.
    #[arg(long)]
    pub env: Option<String>,
    /// The dynamics model: sim2gp, sim2gp-nlm, sim2gp-fsvi, nlm, nlm-fsvi, gp, ensemble or nominal.
    #[arg(long)]
    pub model: Option<String>,
    /// The planner: a method of the control crate (cem, icem, mppi, ais, reps, lbps, essps).
    #[arg(long)]
    pub planner: Option<String>,
    /// How each episode's planning model comes from the posterior: psrl, mean, k-psrl, psal.
    #[arg(long)]
    pub strategy: Option<String>,
    /// Posterior samples of k-psrl.
    #[arg(long, default_value_t = 4)]
    pub k: usize,
    /// Model-based episodes (after the random one).
    #[arg(long)]
    pub episodes: Option<usize>,
    /// Random-action episodes before the first model-based one (default: the preset's; 0 with
    /// --init-model).
    #[arg(long)]
    pub random_episodes: Option<usize>,
    /// Start from a saved model (a run folder's model.json): the first model-based episode
    /// plans on it (no random episode unless --random-episodes says so); refits as usual.
    #[arg(long)]
    pub init_model: Option<PathBuf>,
    /// Seed.
    #[arg(long)]
    pub seed: Option<u64>,
    /// The real plant without the effects its simulator lacks (friction, dead zone).
    #[arg(long)]
    pub no_unmodelled_effects: bool,
    /// Run folder to write (must not exist or be empty). Without it nothing is written.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

fn config(args: &MbrlArgs) -> Result<MbrlRunConfig> {
    let mut cfg = match (&args.preset, &args.env) {
        (Some(p), _) => MbrlRunConfig::from_preset(p)?,
        (None, Some(env)) => {
            if !PLANTS.contains(&env.as_str()) {
                bail!(
                    "unknown plant `{env}` (expected one of: {})",
                    PLANTS.join(", ")
                );
            }
            let base = format!("{env}-sim2gp");
            let mut cfg = MbrlRunConfig::from_preset(&base)
                .with_context(|| format!("the plant's base preset {base}"))?;
            cfg.name = format!("{env}-{}", args.model.as_deref().unwrap_or("sim2gp"));
            cfg
        }
        (None, None) => bail!(
            "gprl mbrl: pass --preset NAME (one of: {}) or --env PLANT --model MODEL",
            list_mbrl_presets().join(", ")
        ),
    };
    if let Some(m) = &args.model {
        cfg.model = ModelSpec::default_for(m)?;
    }
    if let Some(p) = &args.planner {
        let method: gprl_control::Method = p.parse()?;
        cfg.mbrl.planner.method = gprl_control::solver::MethodConfig::new(method);
    }
    if let Some(s) = &args.strategy {
        cfg.mbrl.strategy = match s.as_str() {
            "psrl" => Strategy::Psrl,
            "mean" => Strategy::Mean,
            "k-psrl" => Strategy::KPsrl { k: args.k },
            "psal" => Strategy::Psal {
                objective: Default::default(),
                reward_weight: 0.0,
            },
            other => bail!("unknown strategy `{other}` (expected psrl, mean, k-psrl or psal)"),
        };
    }
    if let Some(e) = args.episodes {
        cfg.mbrl.episodes = e;
    }
    if let Some(p) = &args.init_model {
        cfg.init_model = Some(p.clone());
        cfg.mbrl.random_episodes = 0;
    }
    if let Some(r) = args.random_episodes {
        cfg.mbrl.random_episodes = r;
    }
    if let Some(s) = args.seed {
        cfg.seed = s;
    }
    if args.no_unmodelled_effects {
        cfg.unmodelled_effects = false;
    }
    cfg.validate()?;
    Ok(cfg)
}

/// `gprl mbrl`.
pub fn run(args: MbrlArgs, out: Out) -> Result<()> {
    let cfg = config(&args)?;
    if let Some(dir) = &args.out {
        refuse_non_empty_dir(dir, "--out")?;
    }
    out.progress(format!(
        "{}: {} on {}{}, {} with {} ({} model-based episodes after {} random), seed {}",
        cfg.name,
        cfg.model.name(),
        cfg.plant,
        if cfg.unmodelled_effects {
            " (with friction and dead zone)"
        } else {
            ""
        },
        cfg.mbrl.strategy.name(),
        cfg.mbrl.planner.method.method,
        cfg.mbrl.episodes,
        cfg.mbrl.random_episodes,
        cfg.seed
    ));
    // Ctrl-C stops the run after the episode in progress; the run folder keeps the episodes so
    // far (its summary says `interrupted`).
    if let Some(dir) = &args.out {
        crate::interrupt::watch_dir(dir.parent().unwrap_or(std::path::Path::new(".")));
    }
    let stop = crate::interrupt::stop_flag();
    let mut progress = |e: &EpisodeRecord| {
        let phase = match e.phase {
            Phase::Random => "random",
            Phase::Model => "model ",
        };
        let err = e
            .model_error
            .as_ref()
            .map(|m| {
                format!(
                    ", held-out RMSE {:.4}, 95% coverage {:.2}",
                    m.rmse, m.coverage95
                )
            })
            .unwrap_or_default();
        let dim = e
            .effective_dim
            .map(|d| format!(", d̃ {d:.2}"))
            .unwrap_or_default();
        out.progress(format!(
            "episode {:>2} ({phase}): return {:>8.2}{}, {} transitions, fit {:.1} s, plan {:.1} s{dim}{err}",
            e.episode,
            e.episode_return,
            if e.solved { " SOLVED" } else { "" },
            e.data_size,
            e.fit_seconds,
            e.plan_seconds,
        ));
        if stop.load(std::sync::atomic::Ordering::SeqCst) {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    };
    let summary: MbrlSummary = match &args.out {
        Some(dir) => {
            let (o, dir) = run_to_folder(&cfg, dir, &mut progress)?;
            out.progress(format!("wrote {}", dir.display()));
            o.summary
        }
        None => run_config(&cfg, &mut progress)?.summary,
    };
    if summary.interrupted {
        let kept = match &args.out {
            Some(dir) => format!("kept the partial run in {}", dir.display()),
            None => "nothing written (no --out)".to_string(),
        };
        return Err(Interrupted(format!(
            "stopped after {} of {} episodes; {kept}",
            summary.returns.len(),
            cfg.mbrl.total_episodes()
        ))
        .into());
    }
    out.say(format!(
        "episodes to solve: {} ({} model-based episodes; wall {:.1} s)",
        summary
            .episodes_to_solve
            .map(|k| format!(
                "{k} ({:.1} s of interaction)",
                summary.interaction_s_to_solve.unwrap_or(0.0)
            ))
            .unwrap_or_else(|| "not solved".into()),
        cfg.mbrl.episodes,
        summary.wall_s
    ));
    let mut json = serde_json::to_value(&summary)?;
    if let Some(dir) = &args.out {
        json["run_dir"] = serde_json::Value::String(dir.display().to_string());
    }
    out.summary(&json)
}

/// The angle entry of a plant's state whose predictive band the suite draws (the pole).
fn pole_dim(plant: &str) -> usize {
    match plant {
        "pendulum-swingup" => 0,
        "cartpole-swingup" => 2,
        _ => 1,
    }
}

/// `gprl compare --suite mbrl`: presets × seeds, the table, `report.json` and the figures
/// (`returns.png`: mean return per episode; `effective_dim.png`: mean `d̃` per episode;
/// `bands-PRESET.png`: the last model's one-step predictive band of the pole angle along a
/// held-out rollout, seed of the first run).
pub fn compare_suite(
    presets: Option<Vec<String>>,
    seeds: usize,
    episodes: Option<usize>,
    threads: Option<usize>,
    dir: &std::path::Path,
    out: Out,
) -> Result<()> {
    use gprl_experiments::mbrl::suite::{run_suite, table, DEFAULT_PRESETS};
    use gprl_plot::{Chart, Legend, Series};

    let presets: Vec<String> =
        presets.unwrap_or_else(|| DEFAULT_PRESETS.iter().map(|s| s.to_string()).collect());
    let seeds: Vec<u64> = (0..seeds as u64).collect();
    let threads = threads.unwrap_or_else(|| {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    });
    out.progress(format!(
        "mbrl suite: {} presets × {} seeds, {threads} at a time, into {}",
        presets.len(),
        seeds.len(),
        dir.display()
    ));
    std::fs::create_dir_all(dir)?;
    let report = run_suite(&presets, &seeds, episodes, threads, dir, &|s, reused| {
        out.progress(format!(
            "{} seed {}: episodes to solve {}{}",
            s.name,
            s.seed,
            s.episodes_to_solve
                .map(|k| k.to_string())
                .unwrap_or_else(|| "–".into()),
            if reused { " (finished earlier)" } else { "" }
        ))
    })?;
    let md = table(&report);
    out.say(&md);
    write_atomic(
        &dir.join("report.json"),
        &serde_json::to_string_pretty(&report)?,
    )?;
    write_atomic(&dir.join("mbrl.md"), &md)?;
    // Figures.
    let mut returns = Chart::new("Return per episode (mean over seeds)", "episode", "return")
        .legend(Legend::LowerRight);
    let mut dims = Chart::new(
        "Effective dimension d̃ per episode (mean over seeds)",
        "episode",
        "d̃",
    )
    .legend(Legend::UpperLeft);
    for (c, dirs) in report.cells.iter().zip(&report.run_dirs) {
        let x: Vec<f64> = (0..c.mean_returns.len()).map(|i| i as f64).collect();
        returns = returns.with(Series::line(
            c.model.clone(),
            x.clone(),
            c.mean_returns.clone(),
        ));
        dims = dims.with(Series::line(
            c.model.clone(),
            x,
            c.mean_effective_dims.clone(),
        ));
        if let Some(first) = dirs.first() {
            let text = std::fs::read_to_string(std::path::Path::new(first).join("bands.csv"))?;
            let j = pole_dim(&c.plant);
            let (mut t, mut y, mut m, mut lo, mut hi) =
                (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
            for line in text.lines().skip(1) {
                let v: Vec<f64> = line.split(',').filter_map(|x| x.parse().ok()).collect();
                if v.len() == 5 && v[1] as usize == j {
                    t.push(v[0]);
                    y.push(v[2]);
                    m.push(v[3]);
                    lo.push(v[3] - 1.96 * v[4]);
                    hi.push(v[3] + 1.96 * v[4]);
                }
            }
            if !t.is_empty() {
                Chart::new(
                    format!(
                        "{}: one-step predictions of the pole angle on a held-out rollout",
                        c.model
                    ),
                    "step",
                    "pole angle (rad)",
                )
                .with(Series::line("mean ± 1.96 σ", t.clone(), m).band(lo, hi))
                .with(Series::points("true next state", t, y))
                .save(&dir.join(format!("bands-{}.png", c.preset)))?;
            }
        }
    }
    returns.save(&dir.join("returns.png"))?;
    dims.save(&dir.join("effective_dim.png"))?;
    out.progress(format!(
        "wrote {0}/mbrl.md, report.json, returns.png, effective_dim.png, bands-*.png",
        dir.display()
    ));
    out.summary(&serde_json::json!({ "report": report, "dir": dir.display().to_string() }))
}

/// Write `text` to `path` through a temporary file and a rename (a resumed suite rewrites its
/// report; a reader never sees half of one).
pub(super) fn write_atomic(path: &std::path::Path, text: &str) -> Result<()> {
    let tmp = path.with_extension(format!("tmp-{}", std::process::id()));
    std::fs::write(&tmp, text).with_context(|| format!("cannot write {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("cannot write {}", path.display()))?;
    Ok(())
}
