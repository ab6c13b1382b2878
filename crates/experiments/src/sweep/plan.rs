//! From a sweep file to its runs: every preset × grid point × random draw × seed, each run's
//! config with the overrides applied by dotted path and validated, and its id.
//!
//! **The id** of a run is the FNV-1a 64-bit hash (offset basis 0xcbf29ce484222325, prime
//! 0x100000001b3, as `gprl_rl::seeding::derive_seed` uses) of the UTF-8 bytes of the canonical
//! JSON of `{"config": CONFIG, "gprl_version": VERSION}`, written as 16 lower-case hex digits.
//! CONFIG is the run's full [`RunConfig`] after the overrides (its seed included), serialised by
//! serde and re-read, so that `1` and `1.0` for a float field hash alike; canonical JSON sorts
//! object keys by their bytes, has no white space, writes integers as integers and floats in
//! serde_json's shortest round-trip form (ryu): the same text on every platform.

use std::collections::BTreeMap;

use rand::{Rng, SeedableRng};
use serde_json::Value;

use super::spec::{Axes, Distribution, Metric, SweepSpec};
use crate::config::RunConfig;
use crate::error::{ExpError, Result};
use crate::presets::preset_config;
use crate::rl_compare::Suite;

/// The gprl version that goes into every run id.
pub const GPRL_VERSION: &str = env!("CARGO_PKG_VERSION");

/// One run of a sweep: what a worker needs to run it and where its folder goes.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PlannedRun {
    /// The run id ([module docs](self)).
    pub id: String,
    /// The run folder's name under the sweep's `runs/`: `PRESET-sSEED-ID`.
    pub folder: String,
    /// The preset (as the sweep file names it).
    pub preset: String,
    /// The report row the run pools into: the preset and its swept values,
    /// `cartpole-dqn-mlp[agent.learning_rate=0.001]` (the preset alone when nothing is swept).
    pub variant: String,
    /// The seed.
    pub seed: u64,
    /// The swept values of this run (grid and random axes), dotted path → value.
    pub point: BTreeMap<String, Value>,
    /// The full config of the run (overrides applied, seed set).
    pub config: RunConfig,
    /// The gprl version that planned it (part of the id).
    pub gprl_version: String,
}

/// The runs of a sweep, in plan order (preset, grid point, random draw, seed).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Plan {
    /// The sweep's name.
    pub name: String,
    /// The report rows, in plan order.
    pub variants: Vec<String>,
    /// Seeds per variant.
    pub seeds: u64,
    /// The suite whose threshold and tables the report uses.
    pub suite: Suite,
    /// The metric the report ranks variants by.
    pub metric: Metric,
    /// The runs.
    pub runs: Vec<PlannedRun>,
}

/// Expand `spec` into its runs: each preset's config is read ([`preset_config`]), the `set`
/// values are applied, then each grid point and random draw, then the seed; every override must
/// name a field the preset's config has (else [`ExpError::UnknownConfigPath`]) and the result
/// must validate. Two runs with the same id (a grid listing a value twice) are refused.
pub fn plan(spec: &SweepSpec) -> Result<Plan> {
    if spec.search.is_some() {
        return Err(ExpError::SweepParse(format!(
            "sweep {} is an Optuna search ([search]): its runs are chosen by the sampler as \
             results come in, so there is no plan to list; `gprl sweep plan` prints its search \
             space and `gprl sweep run FILE --backend ray` runs it",
            spec.name
        )));
    }
    plan_with(spec, &|axes| points(spec, axes))
}

/// The search space of an Optuna sweep (`[search]`), checked against its preset: every axis
/// names a field of the preset's config, and the config validates at each axis' lower end.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SearchSpace {
    /// The sweep's name.
    pub name: String,
    /// The tuned preset.
    pub preset: String,
    /// Dotted config path → where its values come from.
    pub axes: BTreeMap<String, Distribution>,
    /// The seeds every trial runs.
    pub seeds: Vec<u64>,
    /// The `[search]` table.
    pub search: super::spec::SearchSpec,
    /// The sampler's seed (`sampler_seed`).
    pub sampler_seed: u64,
    /// The objective (the report's metric; maximised).
    pub metric: Metric,
}

/// The search space of an Optuna sweep; refused for a sweep without `[search]`.
pub fn search_space(spec: &SweepSpec) -> Result<SearchSpace> {
    let Some(search) = &spec.search else {
        return Err(ExpError::SweepParse(format!(
            "sweep {} has no [search] table: it is a planned sweep (`gprl sweep plan` lists its runs)",
            spec.name
        )));
    };
    let preset = spec.presets[0].clone();
    let own = spec.preset.get(&preset).cloned().unwrap_or_default();
    let axes = merge_axes(&preset, &spec.axes(), &own)?;
    // The lower end of every axis must make a valid run (paths exist, values are accepted).
    let low: BTreeMap<String, Value> = axes
        .random
        .iter()
        .map(|(k, d)| Ok((k.clone(), lower_end(d)?)))
        .collect::<Result<_>>()?;
    plan_trials(spec, &[low])?;
    Ok(SearchSpace {
        name: spec.name.clone(),
        preset,
        axes: axes.random,
        seeds: spec.seeds.list(),
        search: search.clone(),
        sampler_seed: spec.sampler_seed,
        metric: spec.metric(),
    })
}

fn lower_end(d: &Distribution) -> Result<Value> {
    Ok(match d {
        Distribution::Uniform([lo, _]) | Distribution::LogUniform([lo, _]) => Value::from(*lo),
        Distribution::Int([lo, _]) => Value::from(*lo),
        Distribution::Choice(v) => toml_to_json(&v[0])?,
    })
}

/// The runs of an Optuna sweep's trials: each point (a value for every `[random]` axis, from the
/// sampler) × every seed, planned as [`plan`] plans a draw (the same overrides, checks and ids).
/// A point must give every axis a value inside its distribution and nothing else.
pub fn plan_trials(spec: &SweepSpec, trials: &[BTreeMap<String, Value>]) -> Result<Plan> {
    if spec.search.is_none() {
        return Err(ExpError::SweepParse(format!(
            "sweep {} has no [search] table: its runs come from `plan`",
            spec.name
        )));
    }
    plan_with(spec, &|axes| {
        for t in trials {
            check_point(&axes.random, t)?;
        }
        Ok(trials.to_vec())
    })
}

fn check_point(
    axes: &BTreeMap<String, Distribution>,
    point: &BTreeMap<String, Value>,
) -> Result<()> {
    let bad =
        |path: &str, why: String| Err(ExpError::SweepParse(format!("trial point `{path}`: {why}")));
    for path in point.keys() {
        if !axes.contains_key(path) {
            return bad(path, "is not an axis of the search's [random] table".into());
        }
    }
    for (path, d) in axes {
        let Some(v) = point.get(path) else {
            return bad(path, "has no value".into());
        };
        let ok = match d {
            Distribution::Uniform([lo, hi]) | Distribution::LogUniform([lo, hi]) => {
                v.as_f64().is_some_and(|x| x >= *lo && x <= *hi)
            }
            Distribution::Int([lo, hi]) => v.as_i64().is_some_and(|x| x >= *lo && x <= *hi),
            Distribution::Choice(vs) => vs
                .iter()
                .filter_map(|c| toml_to_json(c).ok())
                .any(|c| values_equal(&c, v)),
        };
        if !ok {
            return bad(path, format!("{v} is outside {d:?}"));
        }
    }
    Ok(())
}

type PointsOf<'a> = dyn Fn(&Axes) -> Result<Vec<BTreeMap<String, Value>>> + 'a;

fn plan_with(spec: &SweepSpec, points_of: &PointsOf<'_>) -> Result<Plan> {
    let mut runs = Vec::new();
    let mut variants = Vec::new();
    let seeds = spec.seeds.list();
    let global = spec.axes();
    for preset in &spec.presets {
        let base = preset_config(preset)?;
        let own = spec.preset.get(preset).cloned().unwrap_or_default();
        let axes = merge_axes(preset, &global, &own)?;
        for path in axes
            .set
            .keys()
            .chain(axes.grid.keys())
            .chain(axes.random.keys())
        {
            refuse_reserved(preset, path)?;
        }
        let mut cfg = to_json(&base)?;
        for (path, v) in &axes.set {
            set_path(preset, &mut cfg, path, toml_to_json(v)?)?;
        }
        let points = points_of(&axes)?;
        for point in points {
            let mut c = cfg.clone();
            for (path, v) in &point {
                set_path(preset, &mut c, path, v.clone())?;
            }
            let variant = variant_label(preset, &point);
            if !variants.contains(&variant) {
                variants.push(variant.clone());
            }
            for &seed in &seeds {
                let mut c = c.clone();
                c["seed"] = Value::from(seed);
                let config = from_json(preset, &c)?;
                // Every override must survive the round trip (serde drops some keys silently).
                let back = to_json(&config)?;
                for (path, v) in axes.set.iter().map(|(p, v)| (p, toml_to_json(v))) {
                    check_kept(preset, &back, path, &v?)?;
                }
                for (path, v) in &point {
                    check_kept(preset, &back, path, v)?;
                }
                let id = run_id(&config)?;
                let folder = format!("{}-s{seed}-{id}", folder_safe(&config.name));
                runs.push(PlannedRun {
                    id,
                    folder,
                    preset: preset.clone(),
                    variant: variant.clone(),
                    seed,
                    point: point.clone(),
                    config,
                    gprl_version: GPRL_VERSION.to_string(),
                });
            }
        }
    }
    let suite = match &spec.report.suite {
        Some(s) => s.parse::<Suite>()?,
        None => {
            let envs: std::collections::BTreeSet<&str> =
                runs.iter().map(|r| r.config.env.as_str()).collect();
            let mut suites: Vec<Option<Suite>> = Vec::new();
            for e in &envs {
                let s = suite_of_env(e);
                if !suites.contains(&s) {
                    suites.push(s);
                }
            }
            match suites[..] {
                [Some(s)] => s,
                _ => {
                    return Err(ExpError::SweepParse(format!(
                        "set report.suite (cartpole, lunarlander, pendulum, \
                         mountaincarcontinuous, lunarlandercontinuous): the presets' \
                         environments ({}) do not name one suite",
                        envs.into_iter().collect::<Vec<_>>().join(", ")
                    )))
                }
            }
        }
    };
    let mut seen = BTreeMap::new();
    for r in &runs {
        if let Some(other) = seen.insert(r.id.clone(), r.variant.clone()) {
            return Err(ExpError::SweepParse(format!(
                "{} seed {} and {other} plan the same run (id {}): a value listed twice?",
                r.variant, r.seed, r.id
            )));
        }
    }
    Ok(Plan {
        name: spec.name.clone(),
        variants,
        seeds: seeds.len() as u64,
        suite,
        metric: spec.metric(),
        runs,
    })
}

/// The suite of an environment's tables.
fn suite_of_env(env: &str) -> Option<Suite> {
    Some(match env {
        "CartPole-v1" => Suite::Cartpole,
        "LunarLander-v3" => Suite::Lunarlander,
        "Pendulum-v1" => Suite::Pendulum,
        "MountainCarContinuous-v0" => Suite::Mountaincarcontinuous,
        "LunarLanderContinuous-v3" => Suite::Lunarlandercontinuous,
        _ => return None,
    })
}

/// The id of a run with config `config` ([module docs](self)).
pub fn run_id(config: &RunConfig) -> Result<String> {
    let v = serde_json::json!({ "config": to_json(config)?, "gprl_version": GPRL_VERSION });
    Ok(format!("{:016x}", fnv1a64(canonical_json(&v).as_bytes())))
}

/// FNV-1a, 64 bits.
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf29ce484222325;
    for b in bytes {
        h = (h ^ u64::from(*b)).wrapping_mul(0x100000001b3);
    }
    h
}

/// Canonical JSON: object keys sorted by their bytes, no white space.
pub fn canonical_json(v: &Value) -> String {
    let mut s = String::new();
    write_canonical(v, &mut s);
    s
}

fn write_canonical(v: &Value, s: &mut String) {
    match v {
        Value::Object(m) => {
            let mut keys: Vec<&String> = m.keys().collect();
            keys.sort();
            s.push('{');
            for (i, k) in keys.iter().enumerate() {
                if i > 0 {
                    s.push(',');
                }
                s.push_str(&Value::String((*k).clone()).to_string());
                s.push(':');
                write_canonical(&m[*k], s);
            }
            s.push('}');
        }
        Value::Array(a) => {
            s.push('[');
            for (i, x) in a.iter().enumerate() {
                if i > 0 {
                    s.push(',');
                }
                write_canonical(x, s);
            }
            s.push(']');
        }
        other => s.push_str(&other.to_string()),
    }
}

fn folder_safe(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "-_.".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect()
}

fn variant_label(preset: &str, point: &BTreeMap<String, Value>) -> String {
    if point.is_empty() {
        return preset.to_string();
    }
    let parts: Vec<String> = point
        .iter()
        .map(|(k, v)| format!("{k}={}", canonical_json(v)))
        .collect();
    format!("{preset}[{}]", parts.join(","))
}

/// The sweep-wide axes and the preset's own; a path in both is refused.
fn merge_axes(preset: &str, global: &Axes, own: &Axes) -> Result<Axes> {
    let mut out = global.clone();
    let twice = |path: &str| {
        Err(ExpError::SweepParse(format!(
            "`{path}` is set twice for preset {preset} (sweep-wide and in [preset.\"{preset}\"])"
        )))
    };
    let all_global = |p: &str| {
        global.set.contains_key(p) || global.grid.contains_key(p) || global.random.contains_key(p)
    };
    for (p, v) in &own.set {
        if all_global(p) {
            return twice(p);
        }
        out.set.insert(p.clone(), v.clone());
    }
    for (p, v) in &own.grid {
        if all_global(p) {
            return twice(p);
        }
        out.grid.insert(p.clone(), v.clone());
    }
    for (p, v) in &own.random {
        if all_global(p) {
            return twice(p);
        }
        out.random.insert(p.clone(), v.clone());
    }
    for p in out.grid.keys().chain(out.random.keys()) {
        if out.set.contains_key(p) || (out.grid.contains_key(p) && out.random.contains_key(p)) {
            return twice(p);
        }
    }
    Ok(out)
}

fn refuse_reserved(preset: &str, path: &str) -> Result<()> {
    let why = match path {
        "seed" => "seeds come from the sweep's `seeds`",
        "name" => "a run is named after its preset",
        "agent.type" => "the agent kind is the preset's; list another preset instead",
        _ => return Ok(()),
    };
    Err(ExpError::UnknownConfigPath {
        preset: preset.to_string(),
        path: path.to_string(),
        why: format!("may not be set by a sweep: {why}"),
    })
}

/// The grid's product (axes in path order, values in listed order) × the random draws.
fn points(spec: &SweepSpec, axes: &Axes) -> Result<Vec<BTreeMap<String, Value>>> {
    let mut pts: Vec<BTreeMap<String, Value>> = vec![BTreeMap::new()];
    for (path, values) in &axes.grid {
        let mut next = Vec::with_capacity(pts.len() * values.len());
        for p in &pts {
            for v in values {
                let mut q = p.clone();
                q.insert(path.clone(), toml_to_json(v)?);
                next.push(q);
            }
        }
        pts = next;
    }
    if axes.random.is_empty() {
        return Ok(pts);
    }
    let samples = spec.samples.unwrap_or(0);
    let mut out = Vec::new();
    for p in &pts {
        for i in 0..samples {
            // Draw i depends only on the sampler seed and i: more samples keep the earlier ones.
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(gprl_rl::seeding::derive_seed(
                spec.sampler_seed,
                &format!("sweep-sample-{i}"),
            ));
            let mut q = p.clone();
            for (path, d) in &axes.random {
                let v = match d {
                    Distribution::Uniform([lo, hi]) => {
                        Value::from(lo + (hi - lo) * rng.random::<f64>())
                    }
                    Distribution::LogUniform([lo, hi]) => {
                        let (a, b) = (lo.ln(), hi.ln());
                        Value::from((a + (b - a) * rng.random::<f64>()).exp())
                    }
                    Distribution::Int([lo, hi]) => Value::from(rng.random_range(*lo..=*hi)),
                    Distribution::Choice(vs) => toml_to_json(&vs[rng.random_range(0..vs.len())])?,
                };
                q.insert(path.clone(), v);
            }
            out.push(q);
        }
    }
    Ok(out)
}

fn toml_to_json(v: &toml::Value) -> Result<Value> {
    serde_json::to_value(v).map_err(ExpError::from)
}

fn to_json(cfg: &RunConfig) -> Result<Value> {
    serde_json::to_value(cfg).map_err(ExpError::from)
}

fn from_json(preset: &str, v: &Value) -> Result<RunConfig> {
    let cfg: RunConfig = serde_json::from_value(v.clone()).map_err(|e| {
        ExpError::SweepParse(format!("preset {preset} with the sweep's values: {e}"))
    })?;
    cfg.validate()?;
    Ok(cfg)
}

/// Set `path` (dotted) in `cfg` to `value`. Every part but the last must exist and be a table;
/// the last must exist, or be a field the config takes (checked by parsing the result).
fn set_path(preset: &str, cfg: &mut Value, path: &str, value: Value) -> Result<()> {
    let unknown = |why: String| ExpError::UnknownConfigPath {
        preset: preset.to_string(),
        path: path.to_string(),
        why,
    };
    let parts: Vec<&str> = path.split('.').collect();
    if parts.iter().any(|p| p.is_empty()) {
        return Err(unknown("an empty part".into()));
    }
    let (last, head) = parts.split_last().expect("split has one part");
    let mut at = &mut *cfg;
    let mut walked = String::new();
    for p in head {
        if !walked.is_empty() {
            walked.push('.');
        }
        walked.push_str(p);
        at = match at {
            Value::Object(m) => match m.get_mut(*p) {
                Some(v @ Value::Object(_)) => v,
                Some(Value::Null) => {
                    return Err(unknown(format!(
                        "`{walked}` is not set in the preset; set the whole table (`{walked}` = {{ ... }})"
                    )))
                }
                Some(_) => return Err(unknown(format!("`{walked}` is not a table"))),
                None => return Err(unknown(format!("the config has no field `{walked}`"))),
            },
            _ => return Err(unknown(format!("`{walked}` is not a table"))),
        };
    }
    let Value::Object(m) = at else {
        return Err(unknown("not a table".into()));
    };
    let existed = m.contains_key(*last);
    m.insert(last.to_string(), value);
    if !existed {
        // A field that was not serialised (a default skipped): the config must take it.
        if let Err(e) = serde_json::from_value::<RunConfig>(cfg.clone()) {
            return Err(unknown(format!("the config has no such field ({e})")));
        }
    }
    Ok(())
}

/// After parsing, `path` must read back as `want` (numbers compared as numbers).
fn check_kept(preset: &str, cfg: &Value, path: &str, want: &Value) -> Result<()> {
    let got = path.split('.').try_fold(cfg, |v, p| v.get(p));
    let same = match (got, want) {
        (Some(Value::Number(a)), Value::Number(b)) => a.as_f64() == b.as_f64(),
        (Some(g), w) => values_equal(g, w),
        (None, _) => false,
    };
    if same {
        Ok(())
    } else {
        Err(ExpError::UnknownConfigPath {
            preset: preset.to_string(),
            path: path.to_string(),
            why: format!(
                "the config does not keep the value {} (it reads back as {}); not a field of this agent?",
                canonical_json(want),
                got.map(canonical_json).unwrap_or_else(|| "nothing".into())
            ),
        })
    }
}

fn values_equal(a: &Value, b: &Value) -> bool {
    match (a, b) {
        (Value::Number(x), Value::Number(y)) => x.as_f64() == y.as_f64(),
        (Value::Array(x), Value::Array(y)) => {
            x.len() == y.len() && x.iter().zip(y).all(|(p, q)| values_equal(p, q))
        }
        (Value::Object(x), Value::Object(y)) => y
            .iter()
            .all(|(k, v)| x.get(k).is_some_and(|w| values_equal(w, v))),
        _ => a == b,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn canonical_json_sorts_keys_and_fnv_matches_its_reference_values() {
        let v = serde_json::json!({"b": [1, 2.5, {"z": null, "a": "x"}], "a": true});
        assert_eq!(
            canonical_json(&v),
            r#"{"a":true,"b":[1,2.5,{"a":"x","z":null}]}"#
        );
        // FNV-1a 64 test vectors (Fowler / Noll / Vo).
        assert_eq!(fnv1a64(b""), 0xcbf29ce484222325);
        assert_eq!(fnv1a64(b"a"), 0xaf63dc4c8601ec8c);
        assert_eq!(fnv1a64(b"foobar"), 0x85944171f73967e8);
    }
}
