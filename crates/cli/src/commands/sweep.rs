//! `gprl sweep plan | run`: preset × seed × hyperparameter sweeps from a TOML description
//! (docs/design/sweeps.md), on a local thread pool or handed over to the Python package's Ray
//! driver; resumable, with the same report as `gprl compare`.

use std::path::{Path, PathBuf};
use std::sync::Mutex;

use anyhow::{bail, Context, Result};
use clap::{Args, Subcommand, ValueEnum};
use gprl_experiments::rl_compare::Interruption;
use gprl_experiments::sweep::{
    check_dir, pending, plan, run_local, sweep_report, write_manifest, Plan, PlannedRun, RunEnd,
    RunState, Shard, SweepSpec, GPRL_VERSION,
};

use crate::interrupt::Interrupted;
use crate::output::Out;

/// `gprl sweep`.
#[derive(Subcommand, Debug)]
pub enum SweepCommand {
    /// Print the runs a sweep plans, each with its id (with --out, and whether it has finished).
    Plan(PlanArgs),
    /// Run a sweep's runs that have not finished, then write its report (tables, tests, figures).
    Run(RunArgs),
}

/// `gprl sweep plan`.
#[derive(Args, Debug)]
pub struct PlanArgs {
    /// A sweep file (TOML, ending in .toml) or a built-in sweep's name (`smoke`).
    pub file: String,
    /// A sweep folder: also say which runs have finished there.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Where the runs go.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Backend {
    /// This machine's cores (a thread pool, one single-threaded run per thread).
    Local,
    /// A Ray cluster, through the gprl Python package's driver (`python -m gprl.sweep`).
    Ray,
}

/// `gprl sweep run`.
#[derive(Args, Debug)]
pub struct RunArgs {
    /// A sweep file (TOML, ending in .toml) or a built-in sweep's name (`smoke`).
    pub file: String,
    /// Where the runs go.
    #[arg(long, value_enum, default_value_t = Backend::Local)]
    pub backend: Backend,
    /// The Ray cluster's address (`ray://HOST:10001`, `HOST:6379` or `auto`; ray backend only).
    #[arg(long)]
    pub address: Option<String>,
    /// The sweep folder (default runs/sweep-NAME): created, or resumed if it holds this sweep.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Worker threads, one run each (local backend; default: one per core).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Run only shard K of N (K in 1..=N), chosen by run id: N invocations together run the
    /// sweep, each reusing the others' finished runs.
    #[arg(long, value_name = "K/N")]
    pub shard: Option<String>,
}

/// Run `gprl sweep ...`.
pub fn run(c: SweepCommand, out: Out) -> Result<()> {
    match c {
        SweepCommand::Plan(a) => run_plan(a, out),
        SweepCommand::Run(a) => run_run(a, out),
    }
}

fn load(file: &str) -> Result<(SweepSpec, Plan)> {
    let spec = SweepSpec::load(file).with_context(|| file.to_string())?;
    let p = plan(&spec).with_context(|| file.to_string())?;
    Ok((spec, p))
}

fn run_plan(a: PlanArgs, out: Out) -> Result<()> {
    let spec = SweepSpec::load(&a.file).with_context(|| a.file.clone())?;
    if spec.search.is_some() {
        return plan_search(&a, &spec, out);
    }
    let (_, p) = load(&a.file)?;
    if let Some(dir) = &a.out {
        check_dir(dir, &p)?;
    }
    let state = |r: &PlannedRun| {
        a.out
            .as_deref()
            .map(|d| gprl_experiments::sweep::folder::run_state(d, r))
    };
    if !out.json {
        out.say(format!(
            "sweep {}: {} runs ({} variants x {} seeds), report: {} suite, best by {}",
            p.name,
            p.runs.len(),
            p.variants.len(),
            p.seeds,
            format!("{:?}", p.suite).to_lowercase(),
            p.metric.name()
        ));
        for r in &p.runs {
            let st = match state(r) {
                Some(RunState::Finished) => "  finished",
                Some(RunState::Unfinished) => "  unfinished",
                Some(RunState::Missing) => "  to run",
                None => "",
            };
            out.say(format!("{}  seed {:<3} {}{st}", r.id, r.seed, r.variant));
        }
    }
    let runs: Vec<serde_json::Value> = p
        .runs
        .iter()
        .map(|r| {
            serde_json::json!({
                "id": r.id, "folder": r.folder, "preset": r.preset, "variant": r.variant,
                "seed": r.seed, "point": r.point, "state": state(r),
            })
        })
        .collect();
    out.summary(&serde_json::json!({
        "sweep": p.name, "gprl_version": GPRL_VERSION, "suite": p.suite, "metric": p.metric,
        "variants": p.variants, "seeds": p.seeds, "runs": runs,
    }))
}

fn parse_shard(s: &str) -> Result<Shard> {
    let bad = || anyhow::anyhow!("--shard {s}: must be K/N with 1 <= K <= N (for example 2/4)");
    let (k, n) = s.split_once('/').ok_or_else(bad)?;
    let (k, n): (u64, u64) = (k.parse().map_err(|_| bad())?, n.parse().map_err(|_| bad())?);
    if k == 0 || n == 0 || k > n {
        return Err(bad());
    }
    Ok(Shard {
        index: k - 1,
        count: n,
    })
}

/// The Python interpreter of the Ray backend: `$GPRL_PYTHON`, else `python3`.
fn python() -> String {
    std::env::var("GPRL_PYTHON")
        .ok()
        .filter(|s| !s.trim().is_empty())
        .unwrap_or_else(|| "python3".into())
}

/// Refuse the Ray backend, before anything is written, when the Python package cannot be imported.
fn check_ray_backend() -> Result<String> {
    let py = python();
    let probe = std::process::Command::new(&py)
        .args(["-c", "import gprl.sweep"])
        .stdin(std::process::Stdio::null())
        .output();
    let why = match probe {
        Ok(o) if o.status.success() => return Ok(py),
        Ok(o) => String::from_utf8_lossy(&o.stderr)
            .lines()
            .rev()
            .find(|l| !l.trim().is_empty())
            .unwrap_or("import failed")
            .trim()
            .to_string(),
        Err(e) => format!("cannot start it: {e}"),
    };
    bail!(
        "--backend ray needs the gprl Python package with Ray: run `pip install .` in the \
         repository root (and `pip install ray`), or set GPRL_PYTHON to the interpreter that has \
         it; {py} cannot import gprl.sweep ({why}). Nothing was run or written; --backend local \
         runs the same sweep on this machine"
    )
}

fn run_run(a: RunArgs, out: Out) -> Result<()> {
    let spec = SweepSpec::load(&a.file).with_context(|| a.file.clone())?;
    if spec.search.is_some() {
        return run_search(a, &spec, out);
    }
    let (_, p) = load(&a.file)?;
    if a.address.is_some() && a.backend != Backend::Ray {
        bail!("--address applies to --backend ray only");
    }
    if a.threads.is_some() && a.backend != Backend::Local {
        bail!(
            "--threads applies to --backend local only (a Ray task runs one single-threaded run)"
        );
    }
    let threads = match a.threads {
        Some(0) => bail!("--threads must be at least 1"),
        Some(t) => t,
        None => std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1),
    };
    let shard = a
        .shard
        .as_deref()
        .map(parse_shard)
        .transpose()?
        .unwrap_or_default();
    let dir = a
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("runs/sweep-{}", p.name)));
    let manifest = check_dir(&dir, &p)?;
    let py = match a.backend {
        Backend::Ray => Some(check_ray_backend()?),
        Backend::Local => None,
    };
    write_manifest(&dir, &manifest)?;
    let runs_dir = gprl_experiments::sweep::folder::runs_dir(&dir);
    // A second interrupt removes the unfinished run folders before it ends the process.
    crate::interrupt::watch_dir(&runs_dir);
    crate::interrupt::watch_dir(&dir);
    let stop = crate::interrupt::stop_flag();
    let todo = pending(&dir, &p, shard).len();
    out.progress(format!(
        "sweep {}: {} runs planned, {} to run ({} backend{}) -> {}",
        p.name,
        p.runs.len(),
        todo,
        format!("{:?}", a.backend).to_lowercase(),
        if a.backend == Backend::Local {
            format!(", {threads} threads")
        } else {
            String::new()
        },
        dir.display()
    ));
    let t0 = std::time::Instant::now();
    let ends: Vec<(String, RunEnd)> = match py {
        None => {
            let progress = |r: &PlannedRun, e: &RunEnd| {
                if out.quiet {
                    return;
                }
                match e {
                    RunEnd::Done => {
                        let res = gprl_experiments::sweep::folder::read_result(&dir, r).ok();
                        let mean = res
                            .as_ref()
                            .map(|x| gprl_rl::stats::mean_std(&x.eval_returns).0)
                            .unwrap_or(f64::NAN);
                        let wall = res.as_ref().map(|x| x.train_wall_s).unwrap_or(f64::NAN);
                        eprintln!(
                            "  done: {:<40} seed {:>3}: eval mean {mean:>8.1}, {wall:>6.1} s train",
                            r.variant, r.seed
                        );
                    }
                    RunEnd::Failed { error } => {
                        eprintln!("  FAILED: {} seed {}: {error}", r.variant, r.seed)
                    }
                    _ => {}
                }
            };
            run_local(&dir, &p, shard, threads, &progress, stop)?.ends
        }
        Some(py) => run_ray(&py, &dir, &p, shard, a.address.as_deref(), out)?,
    };
    let wall = t0.elapsed().as_secs_f64();
    let count = |f: &dyn Fn(&RunEnd) -> bool| ends.iter().filter(|(_, e)| f(e)).count();
    let done = count(&|e| *e == RunEnd::Done);
    let skipped = count(&|e| *e == RunEnd::Skipped);
    let abandoned = count(&|e| *e == RunEnd::Abandoned);
    let not_started = count(&|e| *e == RunEnd::NotStarted);
    let other_shards = count(&|e| *e == RunEnd::OtherShard);
    let failed: Vec<serde_json::Value> = ends
        .iter()
        .zip(&p.runs)
        .filter_map(|((id, e), r)| match e {
            RunEnd::Failed { error } => Some(serde_json::json!({
                "id": id, "variant": r.variant, "seed": r.seed, "error": error,
            })),
            _ => None,
        })
        .collect();
    let interrupted = (abandoned + not_started > 0).then_some(Interruption {
        finished: done + skipped,
        abandoned,
        not_started,
    });
    let (best, figures, report_path) = write_report(&dir, &p, interrupted, out)?;
    for f in &failed {
        out.progress(format!(
            "warning: run {} ({} seed {}) failed: {}",
            f["id"].as_str().unwrap_or(""),
            f["variant"].as_str().unwrap_or(""),
            f["seed"],
            f["error"].as_str().unwrap_or("")
        ));
    }
    if let Some(i) = interrupted {
        return Err(Interrupted(format!(
            "kept the {} finished run(s) of {} in {} (the report is over those only); dropped \
             the {} run(s) in flight and the {} not started: run the same command again to \
             finish the sweep",
            i.finished,
            p.runs.len(),
            dir.display(),
            i.abandoned,
            i.not_started
        ))
        .into());
    }
    out.say(format!(
        "sweep {}: {done} run(s) done, {skipped} skipped (finished before), {} failed{}; wrote {} ({wall:.1} s)",
        p.name,
        failed.len(),
        if other_shards > 0 {
            format!(", {other_shards} left to other shards")
        } else {
            String::new()
        },
        dir.display()
    ));
    out.summary(&serde_json::json!({
        "sweep": p.name, "out": dir, "backend": format!("{:?}", a.backend).to_lowercase(),
        "runs_planned": p.runs.len(), "runs_done": done, "runs_skipped": skipped,
        "runs_failed": failed.len(), "runs_other_shards": other_shards, "failed": failed,
        "best": best, "report": report_path, "figures": figures, "wall_s": wall,
    }))
}

/// The best variant, the figures and the report folder of [`write_report`].
type ReportOut = (
    Option<gprl_experiments::sweep::Best>,
    Vec<PathBuf>,
    Option<PathBuf>,
);

/// The sweep's report over its finished runs (the tables, tests and figures of `gprl compare`,
/// plus the best variant) into `DIR/report/`, rebuilt whole; printed unless `--quiet`.
fn write_report(
    dir: &Path,
    p: &Plan,
    interrupted: Option<Interruption>,
    out: Out,
) -> Result<ReportOut> {
    let report_dir = dir.join("report");
    let r = match sweep_report(dir, p, interrupted)? {
        Some((report, best)) => {
            let mut md = format!(
                "Sweep {} ({} runs planned, {} finished).\n\n{}",
                p.name,
                p.runs.len(),
                report.runs.len(),
                report.to_markdown()
            );
            if let Some(b) = &best {
                md.push_str(&format!(
                    "\nBest by {}: {} ({:.3} over {} seeds).\n",
                    b.metric.name(),
                    b.variant,
                    b.value,
                    b.seeds
                ));
            }
            md.push_str(&super::rl_compare::interruption_note(&report));
            let figures = replace_dir(&report_dir, |tmp| {
                super::rl_compare::write_report_files(tmp, &report, &md)
            })?;
            out.say(md.trim_end());
            (best, figures, Some(report_dir))
        }
        None => (None, Vec::new(), None),
    };
    Ok(r)
}

/// Rebuild the sweep's `report/` folder: written whole into a hidden temporary sibling, then
/// swapped in (the old one moved aside and removed). The folder is the sweep's own, rebuilt from
/// its run folders at every invocation.
fn replace_dir(
    dir: &Path,
    write: impl FnOnce(&Path) -> Result<Vec<PathBuf>>,
) -> Result<Vec<PathBuf>> {
    let parent = dir.parent().unwrap_or(Path::new("."));
    let name = dir
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "report".into());
    let tag = format!(
        "{}-{}",
        std::process::id(),
        std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_nanos())
            .unwrap_or(0)
    );
    let tmp = parent.join(format!(".{name}.tmp-{tag}"));
    std::fs::create_dir(&tmp).with_context(|| format!("cannot create {}", tmp.display()))?;
    let published = write(&tmp).and_then(|paths| {
        if dir.exists() {
            let old = parent.join(format!(".{name}.tmp-{tag}-old"));
            std::fs::rename(dir, &old)
                .with_context(|| format!("cannot replace {}", dir.display()))?;
            std::fs::rename(&tmp, dir)
                .with_context(|| format!("cannot write {}", dir.display()))?;
            let _ = std::fs::remove_dir_all(&old);
        } else {
            std::fs::rename(&tmp, dir)
                .with_context(|| format!("cannot write {}", dir.display()))?;
        }
        Ok(paths
            .into_iter()
            .map(|p| p.strip_prefix(&tmp).map(|r| dir.join(r)).unwrap_or(p))
            .collect())
    });
    if published.is_err() {
        let _ = std::fs::remove_dir_all(&tmp);
    }
    published
}

/// Start a Python driver (`cmd`, running `PYTHON -m MODULE`), hand each JSON event line of its
/// stdout to `on_event`, wait for it, and turn its `error` event or a silent failure into one
/// error line (`what` names it). Returns whether it reported an interruption (`end` with
/// `"interrupted": true`).
fn drive(
    mut cmd: std::process::Command,
    py: &str,
    module: &str,
    what: &str,
    dir: &Path,
    on_event: &mut dyn FnMut(&serde_json::Value),
) -> Result<bool> {
    use std::io::BufRead;
    let mut child = cmd
        .stdin(std::process::Stdio::null())
        .stdout(std::process::Stdio::piped())
        .spawn()
        .with_context(|| format!("cannot start {py} -m {module}"))?;
    let mut driver_error: Option<String> = None;
    let mut interrupted = false;
    if let Some(stdout) = child.stdout.take() {
        for line in std::io::BufReader::new(stdout).lines() {
            let Ok(line) = line else { break };
            let Ok(ev) = serde_json::from_str::<serde_json::Value>(&line) else {
                continue; // not an event line
            };
            match ev["event"].as_str() {
                Some("error") => driver_error = ev["error"].as_str().map(str::to_string),
                Some("end") => interrupted = ev["interrupted"].as_bool().unwrap_or(false),
                _ => {}
            }
            on_event(&ev);
        }
    }
    let status = child
        .wait()
        .with_context(|| format!("waiting for {what}"))?;
    if let Some(e) = driver_error {
        bail!(
            "{what} stopped: {e} (finished runs are kept in {})",
            dir.display()
        );
    }
    if !status.success() && !interrupted && !crate::interrupt::requested() {
        bail!(
            "{what} ({py} -m {module}) exited with {status} without saying why \
             (finished runs are kept in {})",
            dir.display()
        );
    }
    Ok(interrupted)
}

/// The Ray hand-off (docs/design/sweeps.md): write `DIR/ray-plan.json` with the pending runs,
/// start `PYTHON -m gprl.sweep run --plan DIR/ray-plan.json [--address A]`, read its JSON
/// event lines, and after it exits read the run folders it wrote.
fn run_ray(
    py: &str,
    dir: &Path,
    p: &Plan,
    shard: Shard,
    address: Option<&str>,
    out: Out,
) -> Result<Vec<(String, RunEnd)>> {
    let before: Vec<RunState> = p
        .runs
        .iter()
        .map(|r| gprl_experiments::sweep::folder::run_state(dir, r))
        .collect();
    let todo: Vec<&PlannedRun> = pending(dir, p, shard);
    if todo.is_empty() {
        // Nothing to hand over: no driver, no cluster.
        return Ok(p
            .runs
            .iter()
            .zip(before)
            .map(|(r, b)| {
                let end = if b == RunState::Finished {
                    RunEnd::Skipped
                } else {
                    RunEnd::OtherShard
                };
                (r.id.clone(), end)
            })
            .collect());
    }
    let abs = std::path::absolute(dir).unwrap_or_else(|_| dir.to_path_buf());
    let plan_file = dir.join("ray-plan.json");
    let doc = serde_json::json!({
        "format": 1, "sweep": p.name, "gprl_version": GPRL_VERSION,
        "out": abs, "runs_dir": abs.join("runs"), "address": address,
        "num_cpus_per_task": 1, "max_retries": 3, "runs": todo,
    });
    let tmp = dir.join(format!(".ray-plan.json.tmp-{}-0", std::process::id()));
    std::fs::write(&tmp, serde_json::to_string_pretty(&doc)?)
        .with_context(|| format!("cannot write {}", tmp.display()))?;
    std::fs::rename(&tmp, &plan_file)
        .with_context(|| format!("cannot write {}", plan_file.display()))?;
    let mut cmd = std::process::Command::new(py);
    cmd.args(["-m", "gprl.sweep", "run", "--plan"])
        .arg(&plan_file);
    if let Some(a) = address {
        cmd.args(["--address", a]);
    }
    if out.quiet {
        cmd.arg("--quiet");
    }
    let failures: Mutex<std::collections::BTreeMap<String, String>> = Mutex::default();
    let interrupted = drive(cmd, py, "gprl.sweep", "the Ray driver", dir, &mut |ev| {
        if ev["event"].as_str() == Some("run_failed") {
            if let (Some(id), Some(e)) = (ev["id"].as_str(), ev["error"].as_str()) {
                if let Ok(mut f) = failures.lock() {
                    f.insert(id.to_string(), e.to_string());
                }
            }
        }
    })?;
    let failures = failures.into_inner().unwrap_or_default();
    let stopped = interrupted || crate::interrupt::requested();
    Ok(p.runs
        .iter()
        .zip(before)
        .map(|(r, b)| {
            let now = gprl_experiments::sweep::folder::run_state(dir, r);
            let end = if b == RunState::Finished {
                RunEnd::Skipped
            } else if now == RunState::Finished {
                RunEnd::Done
            } else if let Some(e) = failures.get(&r.id) {
                RunEnd::Failed { error: e.clone() }
            } else if !shard.contains(&r.id) {
                RunEnd::OtherShard
            } else if stopped {
                RunEnd::NotStarted
            } else {
                RunEnd::Failed {
                    error: "the Ray driver returned no result for it".into(),
                }
            };
            (r.id.clone(), end)
        })
        .collect())
}

/// `gprl sweep plan` of an Optuna search: its search space (the runs are chosen as it goes).
fn plan_search(a: &PlanArgs, spec: &SweepSpec, out: Out) -> Result<()> {
    let space = gprl_experiments::sweep::search_space(spec).with_context(|| a.file.clone())?;
    let s = &space.search;
    if !out.json {
        out.say(format!(
            "search {}: Optuna {} over {} axes of {}, {} trials x {} seeds (runs chosen by the \
             sampler as results come in), maximising {}, pruner {}{}",
            space.name,
            s.sampler,
            space.axes.len(),
            space.preset,
            s.trials,
            space.seeds.len(),
            space.metric.name(),
            s.pruner.kind,
            if s.pruner.kind == "none" {
                String::new()
            } else {
                format!(
                    " (min_resource {} env steps, reduction factor {})",
                    s.pruner.min_resource, s.pruner.reduction_factor
                )
            }
        ));
        for (path, d) in &space.axes {
            out.say(format!("  {path}: {}", serde_json::to_string(d)?));
        }
        if let Some(dir) = &a.out {
            let p = dir.join("search.json");
            if let Ok(text) = std::fs::read_to_string(&p) {
                let v: serde_json::Value = serde_json::from_str(&text).unwrap_or_default();
                let n = v["trials"].as_array().map(|t| t.len()).unwrap_or(0);
                out.say(format!("{}: {n} trials recorded", dir.display()));
            }
        }
    }
    out.summary(&serde_json::json!({
        "sweep": space.name, "gprl_version": GPRL_VERSION, "search": space,
    }))
}

/// `gprl sweep run` of an Optuna search: hand it to `PYTHON -m gprl.tune run FILE --out DIR`
/// (docs/design/sweeps.md, "The Optuna search"), read its event lines, then make the report over
/// the finished trials' runs from the plan it wrote (`DIR/search-plan.json`).
fn run_search(a: RunArgs, spec: &SweepSpec, out: Out) -> Result<()> {
    let space = gprl_experiments::sweep::search_space(spec).with_context(|| a.file.clone())?;
    if a.backend != Backend::Ray {
        bail!(
            "sweep {} is an Optuna search: its trials run as Ray tasks of the Python package's \
             driver. Use --backend ray (without --address it starts a private Ray instance on \
             this machine); nothing was run or written",
            space.name
        );
    }
    if a.threads.is_some() {
        bail!(
            "--threads applies to --backend local only (a Ray task runs one single-threaded run)"
        );
    }
    if a.shard.is_some() {
        bail!("--shard does not apply to an Optuna search (its trials depend on each other's results)");
    }
    let py = check_ray_backend()?;
    let dir = a
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("runs/sweep-{}", space.name)));
    // Ctrl-C reaches the driver too (the same process group): it cancels the trials in flight,
    // writes what finished and exits 130; this process waits for it, then reports.
    let _ = crate::interrupt::stop_flag();
    let file = if a.file.ends_with(".toml") {
        std::path::absolute(&a.file)
            .unwrap_or_else(|_| PathBuf::from(&a.file))
            .display()
            .to_string()
    } else {
        a.file.clone()
    };
    out.progress(format!(
        "search {}: {} trials x {} seeds on Ray -> {}",
        space.name,
        space.search.trials,
        space.seeds.len(),
        dir.display()
    ));
    let mut cmd = std::process::Command::new(&py);
    cmd.args(["-m", "gprl.tune", "run", &file, "--out"])
        .arg(&dir);
    if let Some(addr) = &a.address {
        cmd.args(["--address", addr]);
    }
    if out.quiet {
        cmd.arg("--quiet");
    }
    let t0 = std::time::Instant::now();
    let (mut done, mut reused, mut finished) = (0u64, 0u64, 0u64);
    let mut failed: Vec<serde_json::Value> = Vec::new();
    let interrupted = drive(
        cmd,
        &py,
        "gprl.tune",
        "the Optuna driver",
        &dir,
        &mut |ev| match ev["event"].as_str() {
            Some("run_failed") => failed.push(ev.clone()),
            Some("end") => {
                done = ev["runs_done"].as_u64().unwrap_or(0);
                reused = ev["runs_reused"].as_u64().unwrap_or(0);
                finished = ev["trials_finished"].as_u64().unwrap_or(0);
            }
            _ => {}
        },
    )?;
    let wall = t0.elapsed().as_secs_f64();
    let plan_file = dir.join("search-plan.json");
    let (best, figures, report_path) = match std::fs::read_to_string(&plan_file) {
        Ok(text) => {
            let p: Plan = serde_json::from_str(&text)
                .with_context(|| format!("{} does not parse", plan_file.display()))?;
            write_report(&dir, &p, None, out)?
        }
        Err(_) => (None, Vec::new(), None),
    };
    let search: serde_json::Value = std::fs::read_to_string(dir.join("search.json"))
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .unwrap_or_default();
    for f in &failed {
        out.progress(format!(
            "warning: run {} (trial {}) failed: {}",
            f["id"].as_str().unwrap_or(""),
            f["trial"],
            f["error"].as_str().unwrap_or("")
        ));
    }
    if interrupted || crate::interrupt::requested() {
        let kept = search["trials"]
            .as_array()
            .map(|t| {
                t.iter()
                    .filter(|x| matches!(x["state"].as_str(), Some("COMPLETE" | "PRUNED")))
                    .count()
            })
            .unwrap_or(0);
        return Err(Interrupted(format!(
            "kept the {kept} finished trial(s) of {} in {}: run the same command again to \
             finish the search",
            space.search.trials,
            dir.display()
        ))
        .into());
    }
    out.say(format!(
        "search {}: {finished} trial(s) finished, {done} run(s) done, {reused} reused, {} \
         failed; best trial {} ({} {}); wrote {} ({wall:.1} s)",
        space.name,
        failed.len(),
        search["best"]["number"],
        space.metric.name(),
        search["best"]["value"],
        dir.display()
    ));
    out.summary(&serde_json::json!({
        "sweep": space.name, "out": dir, "backend": "ray", "trials_finished": finished,
        "runs_done": done, "runs_skipped": reused, "runs_failed": failed.len(), "failed": failed,
        "best_trial": search["best"], "best": best, "report": report_path, "figures": figures,
        "wall_s": wall,
    }))
}
