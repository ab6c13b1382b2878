//! The notebook's 10 × 10 grid world (`soft_policy_iteration.ipynb`, cell "Setup and define
//! MDPs"): 100 states `s = 10 y + x`, 4 actions (0: x + 1, 1: x − 1, 2: y + 1, 3: y − 1, moves
//! into a wall stay put), γ = 0.95.
//!
//! Two tasks, the paper's "Sparse" and "Dense" environments (Section 5.1 and Appendix M):
//!
//! | task | reward | absorbing states | initial distribution |
//! | --- | --- | --- | --- |
//! | [`Task::Sparse`] | `+1/(1−γ)` at state 90, `−1/(1−γ)` at state 30, every action | 90 | state 0 |
//! | [`Task::Dense`] | `+1` at states 32, 37, 72, 77 (`13w/4, 15w/4, 29w/4, 31w/4`) | those four | uniform |
//!
//! (the notebook's flags: Sparse is `SPARSE_INITIAL_STATES = True, EASY_REWARD = False`, Dense is
//! `SPARSE_INITIAL_STATES = False, EASY_REWARD = True`). An absorbing state is left, whatever the
//! action, for a draw from the initial distribution (the next episode starts).
//!
//! Two dynamics ([`Wind`], `make_dynamics(..., windy)`): nominal moves deterministically; windy
//! adds, in every state but 90 (`d_state − width`, for both tasks, as the notebook writes it), an
//! equal-weight push to `x + 1` before the rows are normalised, so an action goes where it
//! points or one cell to the right with probability ½ each (action 0 always goes right). In the
//! sparse task's absorbing state 90 the reset is not windy; in the dense task's absorbing states
//! the push lands on a state the uniform reset already holds, which changes nothing. Every method
//! learns on the nominal dynamics; the windy dynamics only evaluate.

use serde::{Deserialize, Serialize};

use super::mdp::Mdp;
use crate::error::Result;

/// Grid width and height.
pub const WIDTH: usize = 10;
/// Number of states, `WIDTH²`.
pub const N_STATES: usize = WIDTH * WIDTH;
/// Number of actions: right, left, up, down (`x + 1, x − 1, y + 1, y − 1`).
pub const N_ACTIONS: usize = 4;
/// The notebook's discount.
pub const GAMMA: f64 = 0.95;

/// The reward, absorbing states and initial distribution: the paper's two environments.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Task {
    /// `±1/(1−γ)` at states 90 (absorbing, the goal) and 30, start in state 0.
    Sparse,
    /// `+1` at four absorbing states, start anywhere (uniform).
    Dense,
}

/// Transition dynamics.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Wind {
    /// Deterministic moves (training and the "nominal" evaluation).
    Nominal,
    /// Every move is pushed one cell to the right with probability ½ (evaluation only).
    Windy,
}

impl Task {
    /// Both tasks, sparse first.
    pub const ALL: [Task; 2] = [Task::Sparse, Task::Dense];

    /// `"sparse"` or `"dense"`.
    pub fn name(self) -> &'static str {
        match self {
            Task::Sparse => "sparse",
            Task::Dense => "dense",
        }
    }

    /// The absorbing states.
    pub fn absorbing(self) -> Vec<usize> {
        match self {
            Task::Sparse => vec![N_STATES - WIDTH],
            Task::Dense => vec![
                13 * WIDTH / 4,
                15 * WIDTH / 4,
                29 * WIDTH / 4,
                31 * WIDTH / 4,
            ],
        }
    }

    /// The states an episode starts from (the support of the initial distribution, where an
    /// absorbing state resets to).
    pub fn initial_states(self) -> Vec<usize> {
        match self {
            Task::Sparse => vec![0],
            Task::Dense => (0..N_STATES).collect(),
        }
    }

    /// The initial distribution `μ`: uniform over [`Task::initial_states`].
    pub fn initial(self) -> Vec<f64> {
        let states = self.initial_states();
        let mut mu = vec![0.0; N_STATES];
        for &s in &states {
            mu[s] = 1.0;
        }
        let total: f64 = mu.iter().sum();
        mu.iter().map(|m| m / total).collect()
    }

    /// The true reward `r(s, a)`, `[S, A]` (the same for every action of a state).
    pub fn reward(self) -> Vec<f64> {
        let mut r = vec![0.0; N_STATES * N_ACTIONS];
        let mut set = |s: usize, value: f64| r[s * N_ACTIONS..(s + 1) * N_ACTIONS].fill(value);
        match self {
            Task::Sparse => {
                set(N_STATES - WIDTH, 1.0 / (1.0 - GAMMA));
                set(3 * WIDTH, -1.0 / (1.0 - GAMMA));
            }
            Task::Dense => {
                for s in Task::Dense.absorbing() {
                    set(s, 1.0);
                }
            }
        }
        r
    }

    /// The transitions `P(s' | s, a)`, `[S, A, S]`, as `make_dynamics` builds them.
    pub fn transition(self, wind: Wind) -> Vec<f64> {
        let absorbing = self.absorbing();
        let initial = self.initial_states();
        let clamp = |c: isize| c.clamp(0, WIDTH as isize - 1) as usize;
        let idx = |x: isize, y: isize| clamp(y) * WIDTH + clamp(x);
        let mut t = vec![0.0; N_STATES * N_ACTIONS * N_STATES];
        for s in 0..N_STATES {
            let (x, y) = ((s % WIDTH) as isize, (s / WIDTH) as isize);
            let next = [idx(x + 1, y), idx(x - 1, y), idx(x, y + 1), idx(x, y - 1)];
            for (a, &k) in next.iter().enumerate() {
                let row = &mut t[(s * N_ACTIONS + a) * N_STATES..][..N_STATES];
                if absorbing.contains(&s) {
                    for &i in &initial {
                        row[i] = 1.0;
                    }
                } else {
                    row[k] = 1.0;
                }
            }
            if wind == Wind::Windy && s != N_STATES - WIDTH {
                let push = idx(x + 1, y);
                for a in 0..N_ACTIONS {
                    t[(s * N_ACTIONS + a) * N_STATES + push] = 1.0;
                }
            }
        }
        for row in t.chunks_mut(N_STATES) {
            let total: f64 = row.iter().sum();
            row.iter_mut().for_each(|p| *p /= total);
        }
        t
    }

    /// The task's MDP under `wind`.
    pub fn mdp(self, wind: Wind) -> Result<Mdp> {
        Mdp::new(
            N_STATES,
            N_ACTIONS,
            GAMMA,
            self.reward(),
            self.transition(wind),
            self.initial(),
        )
    }
}

impl Wind {
    /// Nominal first.
    pub const ALL: [Wind; 2] = [Wind::Nominal, Wind::Windy];

    /// `"nominal"` or `"windy"`.
    pub fn name(self) -> &'static str {
        match self {
            Wind::Nominal => "nominal",
            Wind::Windy => "windy",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn moves_walls_and_resets() {
        let t = Task::Sparse.transition(Wind::Nominal);
        let p = |s: usize, a: usize, s2: usize| t[(s * N_ACTIONS + a) * N_STATES + s2];
        // State 11 = (1, 1): right 12, left 10, up 21, down 1.
        assert_eq!(
            [p(11, 0, 12), p(11, 1, 10), p(11, 2, 21), p(11, 3, 1)],
            [1.0; 4]
        );
        // Corner 0: left and down stay.
        assert_eq!([p(0, 1, 0), p(0, 3, 0)], [1.0; 2]);
        // The goal 90 resets to 0 whatever the action.
        assert!((0..N_ACTIONS).all(|a| p(90, a, 0) == 1.0));
        let w = Task::Sparse.transition(Wind::Windy);
        let pw = |s: usize, a: usize, s2: usize| w[(s * N_ACTIONS + a) * N_STATES + s2];
        assert_eq!([pw(11, 2, 21), pw(11, 2, 12)], [0.5, 0.5]);
        assert_eq!(pw(11, 0, 12), 1.0);
        // Right wall: the push stays put.
        assert_eq!([pw(19, 2, 29), pw(19, 2, 19)], [0.5, 0.5]);
        assert_eq!(pw(90, 3, 0), 1.0);
        let d = Task::Dense.transition(Wind::Windy);
        assert!((d[(32 * N_ACTIONS) * N_STATES + 5] - 0.01).abs() < 1e-15);
        assert_eq!(Task::Dense.absorbing(), vec![32, 37, 72, 77]);
    }
}
