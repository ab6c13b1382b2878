//! Episode rollouts and rendering for the CLI (`gprl env rollout`, `gprl env render`): configs
//! with `validate()`, results that serialise to JSON.

use std::path::PathBuf;

use crate::core::{Action, Env};
use crate::error::{EnvError, Result};
use crate::policy::{Policy, PolicyKind};
use crate::registry::make;
use crate::render::GifWriter;

/// How an episode ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum EpisodeEnd {
    /// The MDP reached a terminal state.
    Terminated,
    /// The time limit cut it.
    Truncated,
    /// The given action list ran out first.
    ActionsExhausted,
}

/// What to roll out: `gprl env rollout --env NAME [--seed S] [--state v1,...]
/// [--actions a1,... | --policy random|heuristic] [--episodes N]`.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RolloutConfig {
    /// Registered env name (see [`crate::list`]).
    pub env: String,
    /// Seed of the first `reset` (later episodes continue the env's stream, as Gymnasium) and of
    /// the random policy. Default 0.
    pub seed: u64,
    /// Set this physical state after each reset (see [`Env::set_state`]).
    pub state: Option<Vec<f64>>,
    /// A fixed action sequence (flat: `dim` numbers per action), replayed from each episode's
    /// start; the episode stops when it runs out. Overrides `policy`.
    pub actions: Option<Vec<f64>>,
    /// Policy when no `actions` are given. Default random.
    pub policy: PolicyKind,
    /// Number of episodes (default 1).
    pub episodes: usize,
}

impl Default for RolloutConfig {
    fn default() -> Self {
        Self {
            env: "CartPole-v1".into(),
            seed: 0,
            state: None,
            actions: None,
            policy: PolicyKind::Random,
            episodes: 1,
        }
    }
}

impl RolloutConfig {
    /// Checks the env name, the state's length, the actions against the action space, and
    /// `episodes >= 1`.
    pub fn validate(&self) -> Result<()> {
        let mut env = make(&self.env)?;
        if self.episodes == 0 {
            return Err(EnvError::InvalidOption {
                name: "episodes",
                value: "0".into(),
                why: "must be at least 1".into(),
            });
        }
        env.reset(Some(self.seed))?;
        if let Some(s) = &self.state {
            env.set_state(s)?;
        }
        if let Some(a) = &self.actions {
            env.action_space().actions_from_values(a)?;
        }
        if self.actions.is_none() {
            Policy::new(self.policy, env.id(), env.action_space(), self.seed)?;
        }
        Ok(())
    }
}

/// One step of a rollout (one JSON line of `gprl env rollout`).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct StepRecord {
    /// Episode index (0-based).
    pub episode: usize,
    /// Step index within the episode (0-based).
    pub t: usize,
    /// Observation the action was chosen from.
    pub obs: Vec<f64>,
    /// The action taken.
    pub action: Action,
    /// Reward received.
    pub reward: f64,
    /// Next observation.
    pub next_obs: Vec<f64>,
    /// Terminated flag of the step.
    pub terminated: bool,
    /// Truncated flag of the step.
    pub truncated: bool,
}

/// The summary of one episode.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct EpisodeSummary {
    /// Episode index (0-based).
    pub episode: usize,
    /// Undiscounted return.
    #[serde(rename = "return")]
    pub episode_return: f64,
    /// Number of steps.
    pub length: usize,
    /// How it ended.
    pub end: EpisodeEnd,
}

/// The summary of a whole rollout (`--json`'s final object).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct RolloutSummary {
    /// Env name.
    pub env: String,
    /// Number of episodes.
    pub episodes: usize,
    /// Mean undiscounted return.
    pub mean_return: f64,
    /// Mean episode length.
    pub mean_length: f64,
    /// Per-episode summaries.
    pub per_episode: Vec<EpisodeSummary>,
}

/// Run the rollout, calling `on_step` after every step and `on_episode` after every episode (so a
/// CLI can print JSON lines as they come). Deterministic: the same config gives the same records.
pub fn rollout_with(
    cfg: &RolloutConfig,
    mut on_step: impl FnMut(&StepRecord),
    mut on_episode: impl FnMut(&EpisodeSummary),
) -> Result<RolloutSummary> {
    cfg.validate()?;
    let mut env = make(&cfg.env)?;
    let fixed: Option<Vec<Action>> = cfg
        .actions
        .as_ref()
        .map(|a| env.action_space().actions_from_values(a))
        .transpose()?;
    let mut policy = Policy::new(cfg.policy, env.id(), env.action_space(), cfg.seed)?;
    let mut per_episode = Vec::with_capacity(cfg.episodes);
    for ep in 0..cfg.episodes {
        let mut obs = env.reset(if ep == 0 { Some(cfg.seed) } else { None })?;
        if let Some(s) = &cfg.state {
            env.set_state(s)?;
            obs = env.observe();
        }
        let (mut ret, mut t) = (0.0, 0usize);
        let end = loop {
            let action = match &fixed {
                Some(list) => match list.get(t) {
                    Some(a) => *a,
                    None => break EpisodeEnd::ActionsExhausted,
                },
                None => policy.act(&obs)?,
            };
            let step = env.step(&action)?;
            // A state far outside the physical range (e.g. `--state 0,1e300`) overflows the
            // dynamics: stop with an error rather than report a NaN / null return.
            if !step.reward.is_finite() {
                return Err(EnvError::NonFinite {
                    what: "reward (is the initial state within the physical range?)",
                });
            }
            if !step.obs.iter().all(|v| v.is_finite()) {
                return Err(EnvError::NonFinite {
                    what: "observation (is the initial state within the physical range?)",
                });
            }
            ret += step.reward;
            on_step(&StepRecord {
                episode: ep,
                t,
                obs: obs.to_vec(),
                action,
                reward: step.reward,
                next_obs: step.obs.to_vec(),
                terminated: step.terminated,
                truncated: step.truncated,
            });
            t += 1;
            obs = step.obs;
            if step.terminated {
                break EpisodeEnd::Terminated;
            }
            if step.truncated {
                break EpisodeEnd::Truncated;
            }
        };
        let summary = EpisodeSummary {
            episode: ep,
            episode_return: ret,
            length: t,
            end,
        };
        on_episode(&summary);
        per_episode.push(summary);
    }
    let n = per_episode.len() as f64;
    Ok(RolloutSummary {
        env: cfg.env.clone(),
        episodes: per_episode.len(),
        mean_return: per_episode.iter().map(|e| e.episode_return).sum::<f64>() / n,
        mean_length: per_episode.iter().map(|e| e.length as f64).sum::<f64>() / n,
        per_episode,
    })
}

/// [`rollout_with`] collecting every step.
pub fn rollout(cfg: &RolloutConfig) -> Result<(Vec<StepRecord>, RolloutSummary)> {
    let mut steps = Vec::new();
    let summary = rollout_with(cfg, |s| steps.push(s.clone()), |_| {})?;
    Ok((steps, summary))
}

/// What to render: `gprl env render --env NAME --policy random|heuristic --seed S --out episode.gif`.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RenderConfig {
    /// Registered env name.
    pub env: String,
    /// Policy (default random).
    pub policy: PolicyKind,
    /// Seed of the reset and of the random policy (default 0).
    pub seed: u64,
    /// Where to write the GIF.
    pub out: PathBuf,
    /// Optional physical state set after the reset.
    pub state: Option<Vec<f64>>,
    /// Keep every `frame_skip`-th frame (default 1: all).
    pub frame_skip: usize,
    /// Frames per second of the GIF (default: the env's `render_fps / frame_skip`).
    pub fps: Option<f64>,
}

impl Default for RenderConfig {
    fn default() -> Self {
        Self {
            env: "CartPole-v1".into(),
            policy: PolicyKind::Random,
            seed: 0,
            out: PathBuf::from("episode.gif"),
            state: None,
            frame_skip: 1,
            fps: None,
        }
    }
}

/// What `render_episode` did.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct RenderReport {
    /// Env name.
    pub env: String,
    /// The GIF written.
    pub out: PathBuf,
    /// Frames in the GIF.
    pub frames: usize,
    /// Episode return.
    #[serde(rename = "return")]
    pub episode_return: f64,
    /// Episode length.
    pub length: usize,
    /// How the episode ended.
    pub end: EpisodeEnd,
}

/// Roll out one episode with the policy and write it as a GIF (first frame after the reset, then
/// one after every `frame_skip` steps, and the last).
pub fn render_episode(cfg: &RenderConfig) -> Result<RenderReport> {
    if cfg.frame_skip == 0 {
        return Err(EnvError::InvalidOption {
            name: "frame_skip",
            value: "0".into(),
            why: "must be at least 1".into(),
        });
    }
    let mut env = make(&cfg.env)?;
    let mut policy = Policy::new(cfg.policy, env.id(), env.action_space(), cfg.seed)?;
    let mut obs = env.reset(Some(cfg.seed))?;
    if let Some(s) = &cfg.state {
        env.set_state(s)?;
        obs = env.observe();
    }
    let first = env.render();
    let fps = cfg.fps.unwrap_or(env.render_fps() / cfg.frame_skip as f64);
    let mut gif = GifWriter::create(&cfg.out, first.width, first.height, fps)?;
    gif.push(&first)?;
    let (mut ret, mut t) = (0.0, 0usize);
    let end = loop {
        let step = env.step(&policy.act(&obs)?)?;
        ret += step.reward;
        t += 1;
        obs = step.obs;
        let done = step.terminated || step.truncated;
        if t % cfg.frame_skip == 0 || done {
            gif.push(&env.render())?;
        }
        if step.terminated {
            break EpisodeEnd::Terminated;
        }
        if step.truncated {
            break EpisodeEnd::Truncated;
        }
    };
    let frames = gif.frames();
    gif.finish()?;
    Ok(RenderReport {
        env: cfg.env.clone(),
        out: cfg.out.clone(),
        frames,
        episode_return: ret,
        length: t,
        end,
    })
}
