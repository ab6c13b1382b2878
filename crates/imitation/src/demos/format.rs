//! The demonstration file (`gprl demos record` writes it, `gprl imitate --demos` reads it): one
//! JSON object, versioned, with the environment, its dimensions and action bounds, and whole
//! episodes of observations, actions (in the environment's units), rewards, next observations and
//! how each episode ended. CSIL's critic pretraining needs SARSA tuples (the reference stores the
//! next action with each transition); [`Demonstrations::transitions`] derives the next action from
//! the episode (the last step of an episode repeats its own action: it is never bootstrapped from
//! when the episode terminated, and a truncated episode has no recorded successor).
//!
//! Reading validates everything ([`Demonstrations::validate`]) and returns one typed error naming
//! the episode, step and field; writing is atomic (a temporary sibling renamed into place) and
//! never replaces an existing file.

use crate::error::{ImitationError, Result};
use std::path::Path;

/// The `format` tag of a demonstration file.
pub const FORMAT: &str = "gprl-demos";
/// The current version of the format.
pub const VERSION: u32 = 1;

/// One demonstrated episode.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Episode {
    /// Observations `s_t`, one row per step.
    pub obs: Vec<Vec<f64>>,
    /// Actions `a_t` (environment units, inside the bounds).
    pub actions: Vec<Vec<f64>>,
    /// Rewards `r_t`.
    pub rewards: Vec<f64>,
    /// Next observations `s_{t+1}` (for the last step: the true final observation).
    pub next_obs: Vec<Vec<f64>>,
    /// The episode ended in a terminal state (no bootstrapping from the last `next_obs`).
    pub terminated: bool,
    /// The episode was cut by the time limit.
    pub truncated: bool,
}

impl Episode {
    /// Undiscounted return.
    pub fn episode_return(&self) -> f64 {
        self.rewards.iter().sum()
    }
    /// Steps.
    pub fn len(&self) -> usize {
        self.rewards.len()
    }
    /// No steps.
    pub fn is_empty(&self) -> bool {
        self.rewards.is_empty()
    }
}

/// A demonstration file's content.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Demonstrations {
    /// Always [`FORMAT`].
    pub format: String,
    /// Format version ([`VERSION`]).
    pub version: u32,
    /// Environment id (`gprl_envs::make`).
    pub env: String,
    /// Observation dimension.
    pub obs_dim: usize,
    /// Action dimension.
    pub action_dim: usize,
    /// Lower action bounds.
    pub action_low: Vec<f64>,
    /// Upper action bounds.
    pub action_high: Vec<f64>,
    /// Who demonstrated (e.g. `"mpc:icem"`, `"sac:PATH"`).
    pub expert: String,
    /// First episode seed (episode `i` was reset with `seed + i`).
    pub seed: u64,
    /// The episodes.
    pub episodes: Vec<Episode>,
}

/// SARSA transitions of a demonstration set, flat `f32` rows, actions rescaled to `[−1, 1]`
/// (and kept [`ACTION_MARGIN`] inside it).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DemoTransitions {
    /// `[n, obs_dim]`.
    pub obs: Vec<f32>,
    /// `[n, d]` in `[−1, 1]`.
    pub actions: Vec<f32>,
    /// `[n]`.
    pub rewards: Vec<f32>,
    /// `[n, obs_dim]`.
    pub next_obs: Vec<f32>,
    /// `[n, d]` in `[−1, 1]`: the demonstrator's next action (SARSA).
    pub next_actions: Vec<f32>,
    /// `[n]`: 1 where the episode terminated at this step.
    pub dones: Vec<f32>,
    /// Observation dimension.
    pub obs_dim: usize,
    /// Action dimension.
    pub action_dim: usize,
}

impl DemoTransitions {
    /// Number of transitions.
    pub fn len(&self) -> usize {
        self.rewards.len()
    }
    /// No transitions.
    pub fn is_empty(&self) -> bool {
        self.rewards.is_empty()
    }
}

/// How far inside `[−1, 1]` the scaled actions of the learners are kept (`|a| ≤ 1 − 1e-3`):
/// the squashed Gaussian puts no mass on `±1`, and experts that saturate (MPC, clipped to the
/// bounds) would otherwise give `atanh(±(1 − 1.2e-7)) ≈ ±8.3` and log-likelihoods of −100 and less.
pub const ACTION_MARGIN: f64 = 1e-3;

/// `low + ½ (a + 1)(high − low)` (SB3 `unscale_action`).
pub fn unscale(a: f64, low: f64, high: f64) -> f64 {
    low + 0.5 * (a + 1.0) * (high - low)
}

/// `2 (x − low)/(high − low) − 1` (SB3 `scale_action`).
pub fn scale(x: f64, low: f64, high: f64) -> f64 {
    2.0 * (x - low) / (high - low) - 1.0
}

impl Demonstrations {
    /// An empty set for an environment's dimensions and bounds.
    pub fn new(
        env: &str,
        obs_dim: usize,
        low: Vec<f64>,
        high: Vec<f64>,
        expert: &str,
        seed: u64,
    ) -> Self {
        Self {
            format: FORMAT.into(),
            version: VERSION,
            env: env.into(),
            obs_dim,
            action_dim: low.len(),
            action_low: low,
            action_high: high,
            expert: expert.into(),
            seed,
            episodes: Vec::new(),
        }
    }

    /// Mean undiscounted return of the episodes (NaN when there are none).
    pub fn mean_return(&self) -> f64 {
        self.episodes
            .iter()
            .map(Episode::episode_return)
            .sum::<f64>()
            / self.episodes.len() as f64
    }

    /// Every check of a loaded file: format and version, dimensions, bounds, at least one
    /// non-empty episode, rows of the right length, finite values, actions inside the bounds.
    pub fn validate(&self) -> std::result::Result<(), String> {
        if self.format != FORMAT {
            return Err(format!("format = {:?}, expected {FORMAT:?}", self.format));
        }
        if self.version != VERSION {
            return Err(format!(
                "version = {}, this gprl reads version {VERSION}",
                self.version
            ));
        }
        if self.obs_dim == 0 || self.action_dim == 0 {
            return Err(format!(
                "obs_dim = {}, action_dim = {}: must be >= 1",
                self.obs_dim, self.action_dim
            ));
        }
        if self.action_low.len() != self.action_dim || self.action_high.len() != self.action_dim {
            return Err(format!(
                "action_low / action_high have {} / {} entries, action_dim = {}",
                self.action_low.len(),
                self.action_high.len(),
                self.action_dim
            ));
        }
        for (j, (l, h)) in self.action_low.iter().zip(&self.action_high).enumerate() {
            if !(l.is_finite() && h.is_finite() && l < h) {
                return Err(format!(
                    "action bounds [{l}, {h}] of dimension {j} are not a finite interval"
                ));
            }
        }
        if self.episodes.is_empty() {
            return Err("no episodes (empty demonstration set)".into());
        }
        for (e, ep) in self.episodes.iter().enumerate() {
            let n = ep.rewards.len();
            if n == 0 {
                return Err(format!("episode {e} has no steps"));
            }
            for (what, rows) in [
                ("obs", &ep.obs),
                ("actions", &ep.actions),
                ("next_obs", &ep.next_obs),
            ] {
                if rows.len() != n {
                    return Err(format!(
                        "episode {e}: {} rows of {what}, {n} rewards",
                        rows.len()
                    ));
                }
            }
            for t in 0..n {
                for (what, row, dim) in [
                    ("obs", &ep.obs[t], self.obs_dim),
                    ("next_obs", &ep.next_obs[t], self.obs_dim),
                    ("actions", &ep.actions[t], self.action_dim),
                ] {
                    if row.len() != dim {
                        return Err(format!(
                            "episode {e} step {t}: {what} has {} values, expected {dim}",
                            row.len()
                        ));
                    }
                    if let Some(v) = row.iter().find(|v| !v.is_finite()) {
                        return Err(format!(
                            "episode {e} step {t}: {what} holds a non-finite value ({v})"
                        ));
                    }
                }
                if !ep.rewards[t].is_finite() {
                    return Err(format!(
                        "episode {e} step {t}: reward {} is not finite",
                        ep.rewards[t]
                    ));
                }
                for (j, a) in ep.actions[t].iter().enumerate() {
                    let (l, h) = (self.action_low[j], self.action_high[j]);
                    if *a < l || *a > h {
                        return Err(format!(
                            "episode {e} step {t}: action[{j}] = {a} is outside the bounds [{l}, {h}]"
                        ));
                    }
                }
            }
        }
        Ok(())
    }

    /// Check the set against an environment's observation dimension and action bounds.
    pub fn check_env(
        &self,
        env: &str,
        obs_dim: usize,
        low: &[f64],
        high: &[f64],
    ) -> std::result::Result<(), String> {
        if self.env != env {
            return Err(format!("recorded on {:?}, not on {env:?}", self.env));
        }
        if self.obs_dim != obs_dim || self.action_dim != low.len() {
            return Err(format!(
                "dimensions obs {} / action {} do not match {env}'s obs {obs_dim} / action {}",
                self.obs_dim,
                self.action_dim,
                low.len()
            ));
        }
        if self.action_low != low || self.action_high != high {
            return Err(format!(
                "action bounds {:?}..{:?} do not match {env}'s {low:?}..{high:?}",
                self.action_low, self.action_high
            ));
        }
        Ok(())
    }

    /// Parse and validate a file's text; `path` names it in the error.
    pub fn from_json(text: &str, path: &str) -> Result<Self> {
        let bad = |why: String| ImitationError::Demos {
            path: path.into(),
            why,
        };
        if text.trim().is_empty() {
            return Err(bad("the file is empty".into()));
        }
        let d: Demonstrations = serde_json::from_str(text).map_err(|e| {
            if e.is_eof() {
                bad(format!("truncated JSON ({e})"))
            } else {
                bad(format!("not a demonstration file ({e})"))
            }
        })?;
        d.validate().map_err(bad)?;
        Ok(d)
    }

    /// Read and validate a file.
    pub fn read(path: &Path) -> Result<Self> {
        let p = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| ImitationError::Demos {
            path: p.clone(),
            why: format!("cannot read: {e}"),
        })?;
        Self::from_json(&text, &p)
    }

    /// Write atomically (temporary sibling, then a rename that refuses to replace: the file
    /// must not exist). Validates first; nothing is written on any error.
    pub fn write(&self, path: &Path) -> Result<()> {
        let p = path.display().to_string();
        let bad = |why: String| ImitationError::Demos {
            path: p.clone(),
            why,
        };
        self.validate()
            .map_err(|w| bad(format!("refusing to write an invalid set: {w}")))?;
        let text = serde_json::to_string(self).map_err(|e| bad(e.to_string()))?;
        write_new(path, &text).map_err(bad)
    }

    /// The first `n` episodes (all when `n` is larger).
    pub fn take(&self, n: usize) -> Self {
        let mut d = self.clone();
        d.episodes.truncate(n);
        d
    }

    /// The SARSA transitions, actions rescaled to `[−1, 1]`.
    pub fn transitions(&self) -> DemoTransitions {
        let mut t = DemoTransitions {
            obs_dim: self.obs_dim,
            action_dim: self.action_dim,
            ..Default::default()
        };
        let sc = |row: &[f64], out: &mut Vec<f32>| {
            for (j, a) in row.iter().enumerate() {
                let edge = 1.0 - ACTION_MARGIN;
                out.push(
                    scale(*a, self.action_low[j], self.action_high[j]).clamp(-edge, edge) as f32,
                );
            }
        };
        for ep in &self.episodes {
            let n = ep.len();
            for s in 0..n {
                t.obs.extend(ep.obs[s].iter().map(|v| *v as f32));
                t.next_obs.extend(ep.next_obs[s].iter().map(|v| *v as f32));
                sc(&ep.actions[s], &mut t.actions);
                sc(&ep.actions[(s + 1).min(n - 1)], &mut t.next_actions);
                t.rewards.push(ep.rewards[s] as f32);
                t.dones.push((s + 1 == n && ep.terminated) as u8 as f32);
            }
        }
        t
    }
}

/// Write `text` to `path`, which must not exist: a temporary sibling, then a hard link that
/// refuses to replace (no overwrite race), then the temporary name removed; the parent folder is
/// created. Nothing is left on any error. The error is a sentence (the caller names the file).
pub(crate) fn write_new(path: &Path, text: &str) -> std::result::Result<(), String> {
    if path.exists() {
        return Err("exists; refusing to overwrite".into());
    }
    let parent = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(parent)
        .map_err(|e| format!("cannot create {}: {e}", parent.display()))?;
    let name = path
        .file_name()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_else(|| "file".into());
    let tmp = parent.join(format!(".{name}.tmp-{}", std::process::id()));
    std::fs::write(&tmp, text).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        format!("cannot write: {e}")
    })?;
    let r = std::fs::hard_link(&tmp, path);
    let _ = std::fs::remove_file(&tmp);
    r.map_err(|e| format!("cannot publish: {e}"))
}
