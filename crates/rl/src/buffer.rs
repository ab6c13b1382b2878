//! Replay buffer with Stable-Baselines3 semantics (`ReplayBuffer` with
//! `handle_timeout_termination=True`): a ring of capacity `buffer_size`, uniform sampling with
//! replacement from the filled part, and `done = terminated` (a truncated step bootstraps).
//! SB3 stores the final observation of a truncated episode from `infos["terminal_observation"]`;
//! here the runner always passes the true `next_obs`. [`ReplayBuffer`] holds discrete actions
//! (DQN), [`ContinuousReplayBuffer`] vectors of them (SAC).

use crate::agent::Transition;
use rand::Rng;

/// Struct-of-arrays ring buffer for discrete-action transitions.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct ReplayBuffer {
    capacity: usize,
    obs_dim: usize,
    pos: usize,
    full: bool,
    obs: Vec<f32>,
    next_obs: Vec<f32>,
    actions: Vec<u32>,
    rewards: Vec<f32>,
    /// 1.0 when terminated (no bootstrap), 0.0 otherwise (including truncation).
    dones: Vec<f32>,
}

/// Indices of a sampled batch, plus gathered arrays.
#[derive(Clone, Debug, Default)]
pub struct Batch {
    /// `[B, obs_dim]` row-major.
    pub obs: Vec<f32>,
    /// `[B, obs_dim]` row-major.
    pub next_obs: Vec<f32>,
    /// `[B]`.
    pub actions: Vec<u32>,
    /// `[B]`.
    pub rewards: Vec<f32>,
    /// `[B]`, 1 = terminated.
    pub dones: Vec<f32>,
}

impl ReplayBuffer {
    /// Empty buffer (capacity >= 1, checked by the config).
    pub fn new(capacity: usize, obs_dim: usize) -> Self {
        let capacity = capacity.max(1);
        Self {
            capacity,
            obs_dim,
            pos: 0,
            full: false,
            obs: vec![0.0; capacity * obs_dim],
            next_obs: vec![0.0; capacity * obs_dim],
            actions: vec![0; capacity],
            rewards: vec![0.0; capacity],
            dones: vec![0.0; capacity],
        }
    }

    /// Number of stored transitions.
    pub fn len(&self) -> usize {
        if self.full {
            self.capacity
        } else {
            self.pos
        }
    }

    /// Whether nothing is stored.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Store one transition (overwrites the oldest when full). Action must be discrete.
    pub fn push(&mut self, t: &Transition, action: usize) {
        let d = self.obs_dim;
        let i = self.pos;
        for k in 0..d {
            self.obs[i * d + k] = t.obs[k] as f32;
            self.next_obs[i * d + k] = t.next_obs[k] as f32;
        }
        self.actions[i] = action as u32;
        self.rewards[i] = t.reward as f32;
        self.dones[i] = if t.terminated { 1.0 } else { 0.0 };
        self.pos += 1;
        if self.pos == self.capacity {
            self.pos = 0;
            self.full = true;
        }
    }

    /// Sample `n` indices uniformly with replacement (SB3: `np.random.randint(0, upper, n)`).
    pub fn sample_indices<R: Rng>(&self, n: usize, rng: &mut R) -> Vec<usize> {
        let mut out = Vec::with_capacity(n);
        self.sample_indices_into(n, rng, &mut out);
        out
    }

    /// [`Self::sample_indices`] into `out` (cleared first; the same draws, no allocation once
    /// `out` is large enough).
    pub fn sample_indices_into<R: Rng>(&self, n: usize, rng: &mut R, out: &mut Vec<usize>) {
        let len = self.len();
        out.clear();
        out.extend((0..n).map(|_| rng.random_range(0..len)));
    }

    /// Gather a batch for the given indices into `out` (reusing its allocations).
    pub fn gather(&self, idx: &[usize], out: &mut Batch) {
        let d = self.obs_dim;
        out.obs.clear();
        out.next_obs.clear();
        out.actions.clear();
        out.rewards.clear();
        out.dones.clear();
        for &i in idx {
            out.obs.extend_from_slice(&self.obs[i * d..(i + 1) * d]);
            out.next_obs
                .extend_from_slice(&self.next_obs[i * d..(i + 1) * d]);
            out.actions.push(self.actions[i]);
            out.rewards.push(self.rewards[i]);
            out.dones.push(self.dones[i]);
        }
    }
}

/// Struct-of-arrays ring buffer for continuous-action transitions, with the semantics of
/// [`ReplayBuffer`]. Actions are stored as the agent passes them (SAC: rescaled to `[−1, 1]`, as
/// SB3 stores `buffer_action`).
#[derive(Clone, Debug)]
pub struct ContinuousReplayBuffer {
    capacity: usize,
    obs_dim: usize,
    act_dim: usize,
    pos: usize,
    full: bool,
    obs: Vec<f32>,
    next_obs: Vec<f32>,
    actions: Vec<f32>,
    rewards: Vec<f32>,
    dones: Vec<f32>,
}

/// A gathered minibatch of continuous-action transitions.
#[derive(Clone, Debug, Default)]
pub struct ContinuousBatch {
    /// `[B, obs_dim]` row-major.
    pub obs: Vec<f32>,
    /// `[B, obs_dim]` row-major.
    pub next_obs: Vec<f32>,
    /// `[B, act_dim]` row-major.
    pub actions: Vec<f32>,
    /// `[B]`.
    pub rewards: Vec<f32>,
    /// `[B]`, 1 = terminated (no bootstrap), 0 otherwise (including truncation).
    pub dones: Vec<f32>,
}

impl ContinuousBatch {
    /// Number of transitions.
    pub fn len(&self) -> usize {
        self.rewards.len()
    }
    /// Whether the batch is empty.
    pub fn is_empty(&self) -> bool {
        self.rewards.is_empty()
    }
}

/// A [`ContinuousReplayBuffer`]'s contents in a resumable checkpoint: its shape, write position
/// and the stored rows, each array as [`crate::blob`] base64.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct ContinuousBufferState {
    capacity: usize,
    obs_dim: usize,
    act_dim: usize,
    pos: usize,
    full: bool,
    obs: String,
    next_obs: String,
    actions: String,
    rewards: String,
    dones: String,
}

impl ContinuousReplayBuffer {
    /// The stored rows and the write position (see [`ContinuousBufferState`]).
    pub fn to_state(&self) -> ContinuousBufferState {
        let n = self.len();
        let enc = crate::blob::encode_f32;
        ContinuousBufferState {
            capacity: self.capacity,
            obs_dim: self.obs_dim,
            act_dim: self.act_dim,
            pos: self.pos,
            full: self.full,
            obs: enc(&self.obs[..n * self.obs_dim]),
            next_obs: enc(&self.next_obs[..n * self.obs_dim]),
            actions: enc(&self.actions[..n * self.act_dim]),
            rewards: enc(&self.rewards[..n]),
            dones: enc(&self.dones[..n]),
        }
    }

    /// Restore [`to_state`](Self::to_state) into this buffer, which must have the same capacity
    /// and dimensions; any inconsistency is a typed error, and the buffer is left unchanged.
    pub fn load_state(&mut self, s: &ContinuousBufferState) -> crate::error::Result<()> {
        let bad = |why: String| {
            Err(crate::error::RlError::Checkpoint(format!(
                "replay buffer state {why}"
            )))
        };
        if (s.capacity, s.obs_dim, s.act_dim) != (self.capacity, self.obs_dim, self.act_dim) {
            return bad(format!(
                "has capacity {} and dims ({}, {}), this agent's buffer {} and ({}, {})",
                s.capacity, s.obs_dim, s.act_dim, self.capacity, self.obs_dim, self.act_dim
            ));
        }
        if s.pos >= s.capacity {
            return bad(format!(
                "has position {} past capacity {}",
                s.pos, s.capacity
            ));
        }
        let n = if s.full { s.capacity } else { s.pos };
        let dec = |what: &str, text: &str, len: usize| -> crate::error::Result<Vec<f32>> {
            match crate::blob::decode_f32(text) {
                Some(v) if v.len() == len => Ok(v),
                Some(v) => Err(crate::error::RlError::Checkpoint(format!(
                    "replay buffer {what} holds {} values, expected {len}",
                    v.len()
                ))),
                None => Err(crate::error::RlError::Checkpoint(format!(
                    "replay buffer {what} is not valid base64 of f32 values"
                ))),
            }
        };
        let obs = dec("obs", &s.obs, n * s.obs_dim)?;
        let next_obs = dec("next_obs", &s.next_obs, n * s.obs_dim)?;
        let actions = dec("actions", &s.actions, n * s.act_dim)?;
        let rewards = dec("rewards", &s.rewards, n)?;
        let dones = dec("dones", &s.dones, n)?;
        self.obs[..obs.len()].copy_from_slice(&obs);
        self.next_obs[..next_obs.len()].copy_from_slice(&next_obs);
        self.actions[..actions.len()].copy_from_slice(&actions);
        self.rewards[..n].copy_from_slice(&rewards);
        self.dones[..n].copy_from_slice(&dones);
        self.pos = s.pos;
        self.full = s.full;
        Ok(())
    }

    /// Empty buffer (capacity >= 1, checked by the config). The arrays are allocated zeroed up
    /// front, so pages the buffer never reaches are never touched.
    pub fn new(capacity: usize, obs_dim: usize, act_dim: usize) -> Self {
        let capacity = capacity.max(1);
        Self {
            capacity,
            obs_dim,
            act_dim,
            pos: 0,
            full: false,
            obs: vec![0.0; capacity * obs_dim],
            next_obs: vec![0.0; capacity * obs_dim],
            actions: vec![0.0; capacity * act_dim],
            rewards: vec![0.0; capacity],
            dones: vec![0.0; capacity],
        }
    }

    /// Number of stored transitions.
    pub fn len(&self) -> usize {
        if self.full {
            self.capacity
        } else {
            self.pos
        }
    }

    /// Whether nothing is stored.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Store one transition (overwrites the oldest when full): `action` has `act_dim` entries,
    /// `done` = the MDP terminated.
    pub fn push(&mut self, obs: &[f64], action: &[f32], reward: f64, next_obs: &[f64], done: bool) {
        let (d, a, i) = (self.obs_dim, self.act_dim, self.pos);
        for k in 0..d {
            self.obs[i * d + k] = obs[k] as f32;
            self.next_obs[i * d + k] = next_obs[k] as f32;
        }
        self.actions[i * a..(i + 1) * a].copy_from_slice(&action[..a]);
        self.rewards[i] = reward as f32;
        self.dones[i] = if done { 1.0 } else { 0.0 };
        self.pos += 1;
        if self.pos == self.capacity {
            self.pos = 0;
            self.full = true;
        }
    }

    /// Sample `n` indices uniformly with replacement (SB3: `np.random.randint(0, upper, n)`).
    pub fn sample_indices<R: Rng>(&self, n: usize, rng: &mut R) -> Vec<usize> {
        let mut out = Vec::with_capacity(n);
        self.sample_indices_into(n, rng, &mut out);
        out
    }

    /// [`Self::sample_indices`] into `out` (cleared first; the same draws, no allocation once
    /// `out` is large enough).
    pub fn sample_indices_into<R: Rng>(&self, n: usize, rng: &mut R, out: &mut Vec<usize>) {
        let len = self.len();
        out.clear();
        out.extend((0..n).map(|_| rng.random_range(0..len)));
    }

    /// Gather the transitions at `idx` into `out` (reusing its allocations).
    pub fn gather(&self, idx: &[usize], out: &mut ContinuousBatch) {
        let (d, a) = (self.obs_dim, self.act_dim);
        out.obs.clear();
        out.next_obs.clear();
        out.actions.clear();
        out.rewards.clear();
        out.dones.clear();
        for &i in idx {
            out.obs.extend_from_slice(&self.obs[i * d..(i + 1) * d]);
            out.next_obs
                .extend_from_slice(&self.next_obs[i * d..(i + 1) * d]);
            out.actions
                .extend_from_slice(&self.actions[i * a..(i + 1) * a]);
            out.rewards.push(self.rewards[i]);
            out.dones.push(self.dones[i]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use gprl_envs::{Action, Obs};
    use rand::SeedableRng;

    fn tr(x: f64, terminated: bool, truncated: bool) -> Transition {
        Transition {
            obs: Obs::from([x, 0.0]),
            action: Action::Discrete(1),
            reward: x,
            next_obs: Obs::from([x + 1.0, 0.0]),
            terminated,
            truncated,
        }
    }

    #[test]
    fn ring_overwrites_oldest_and_truncation_is_not_done() {
        let mut b = ReplayBuffer::new(3, 2);
        b.push(&tr(0.0, false, false), 1);
        b.push(&tr(1.0, true, false), 1);
        b.push(&tr(2.0, false, true), 0);
        assert_eq!(b.len(), 3);
        b.push(&tr(3.0, false, false), 1);
        assert_eq!(b.len(), 3);
        let mut batch = Batch::default();
        b.gather(&[0, 1, 2], &mut batch);
        assert_eq!(batch.rewards, vec![3.0, 1.0, 2.0]);
        assert_eq!(batch.dones, vec![0.0, 1.0, 0.0]); // truncation bootstraps
        assert_eq!(batch.actions, vec![1, 1, 0]);
        assert_eq!(batch.next_obs[0], 4.0);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
        assert!(b.sample_indices(100, &mut rng).iter().all(|&i| i < 3));
    }

    #[test]
    fn continuous_ring_keeps_action_rows_and_truncation_bootstraps() {
        let mut b = ContinuousReplayBuffer::new(2, 1, 2);
        b.push(&[0.0], &[0.1, -0.1], 1.0, &[1.0], false);
        b.push(&[1.0], &[0.2, -0.2], 2.0, &[2.0], true);
        b.push(&[2.0], &[0.3, -0.3], 3.0, &[3.0], false);
        assert_eq!(b.len(), 2);
        let mut batch = ContinuousBatch::default();
        b.gather(&[0, 1, 0], &mut batch);
        assert_eq!(batch.len(), 3);
        assert_eq!(batch.actions, vec![0.3, -0.3, 0.2, -0.2, 0.3, -0.3]);
        assert_eq!(batch.dones, vec![0.0, 1.0, 0.0]);
        assert_eq!(batch.next_obs, vec![3.0, 2.0, 3.0]);
    }
}
