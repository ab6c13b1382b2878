//! The "real" system of each SIM2GP experiment: a simulator at **true** parameters the agent
//! does not know, **plus effects no simulator here models**, as a [`gprl_envs::Env`].
//!
//! A [`Plant`] runs its simulator's equations at [`Plant::true_params`] (each physical
//! parameter off from the nominal value of [`Plant::nominal_simulator`] by 20–50 %), with
//!
//! - **Coulomb friction** on the cart / the Furuta arm / the pendulum pivot (the pendulum has no
//!   cart), smoothed as `F_c tanh(v / ε)` inside the equations of motion (so it acts within the
//!   integrator's substeps), and
//! - an **actuator dead zone** of 10 % of the input range: with `δ = 0.1 u_max`, a commanded
//!   `u` (in the action box `[−u_max, u_max]`) is applied as `0` for `|u| ≤ δ` and as
//!   `sign(u) (|u| − δ) u_max / (u_max − δ)` beyond (shifted to start at 0, rescaled so that
//!   `±u_max` still reaches `±u_max`); see [`dead_zone`].
//!
//! | experiment | nominal `θ` | true `θ` | Coulomb `F_c`, `ε` | steps × dt |
//! |---|---|---|---|---|
//! | [`Plant::pendulum_swingup`] (m, l, b, k) | (1, 1, 0, 1) | (1.3, 0.8, 0.05, 0.8) | 0.1 N·m, 0.1 rad/s | 200 × 0.05 s |
//! | [`Plant::cartpole_swingup`] (m_c, m_p, l, b) | (0.5, 0.5, 0.5, 0.1) | (0.7, 0.35, 0.6, 0.15) | 0.5 N, 0.05 m/s | 60 × 0.05 s |
//! | [`Plant::furuta_swingup`] (D_r, D_p, m_p, L_p, R_m) | (5e-6, 1e-6, 0.024, 0.129, 8.4) | (7.5e-6, 7e-7, 0.0288, 0.1032, 10.92) | 0.001 N·m, 0.05 rad/s | 250 × 0.02 s |
//!
//! The pendulum's damping is 0 nominally, so its true value (0.05 N·m·s/rad) is an absolute
//! offset, not a ratio; the other ratios are ×1.3 / ×0.8 (pendulum), ×1.4 / ×0.7 / ×1.2 / ×1.5
//! (cart-pole), ×1.5 / ×0.7 / ×1.2 / ×0.8 / ×1.3 (Furuta). [`Plant::without_unmodelled_effects`]
//! keeps the true `θ` and drops friction and dead zone, so that experiments can separate
//! parameter error from model-class error.
//!
//! As an env: a `Box(−u_max, u_max)` action in physical units (N·m, N, V), the observation is
//! the raw state vector (`Box(−∞, ∞, d_s)`), the reward is the task's known reward
//! ([`crate::sim::reward`]) of the *commanded* action, no termination, truncation after the
//! episode's steps ([`Env::max_episode_steps`]; stepping on is an error until the next reset).
//! `reset(Some(seed))` starts hanging down at rest plus `N(0, 0.01²)` on every state entry from
//! `ChaCha8Rng::seed_from_u64(seed)`; `reset(None)` continues the stream (seed 0 if never
//! seeded).

use gprl_control::dynamics::RewardFn;
use gprl_envs::classic::{CartPoleSwingUp, Pendulum as PendulumEnv, QubeSwingUp};
use gprl_envs::{Action, Env, EnvError, Frame, Obs, Space, Step, Vector};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

use crate::error::Result;
use crate::sim::{
    CartPole, CartPoleReward, Furuta, FurutaReward, Pendulum, PendulumReward, Simulator,
    SwingUpTask, TaskReward,
};

/// Standard deviation of the reset noise on every state entry.
pub const RESET_NOISE: f64 = 0.01;
/// The dead zone's width as a fraction of the input bound.
pub const DEAD_ZONE_FRACTION: f64 = 0.1;

/// The actuator dead zone (see the module docs): `u` with `|u| ≤ δ` ↦ 0, beyond it
/// `sign(u) (|u| − δ) u_max / (u_max − δ)`, `δ = fraction · u_max`. `fraction = 0` is the
/// identity.
pub fn dead_zone(u: f64, u_max: f64, fraction: f64) -> f64 {
    let delta = fraction * u_max;
    if fraction <= 0.0 {
        u
    } else if u.abs() <= delta {
        0.0
    } else {
        u.signum() * (u.abs() - delta) * u_max / (u_max - delta)
    }
}

/// One of the three simulators, by value (what a [`Plant`] holds).
#[derive(Clone, Debug, PartialEq)]
pub enum AnySimulator {
    /// [`Pendulum`].
    Pendulum(Pendulum),
    /// [`CartPole`].
    CartPole(CartPole),
    /// [`Furuta`].
    Furuta(Furuta),
}

impl AnySimulator {
    /// As a trait object.
    pub fn as_dyn(&self) -> &dyn Simulator {
        match self {
            AnySimulator::Pendulum(s) => s,
            AnySimulator::CartPole(s) => s,
            AnySimulator::Furuta(s) => s,
        }
    }

    /// The same simulator with Coulomb friction `(f_c, eps)` (0 removes it).
    fn with_coulomb(self, f_c: f64, eps: f64) -> Self {
        match self {
            AnySimulator::Pendulum(s) => AnySimulator::Pendulum(s.with_coulomb_friction(f_c, eps)),
            AnySimulator::CartPole(s) => AnySimulator::CartPole(s.with_coulomb_friction(f_c, eps)),
            AnySimulator::Furuta(s) => AnySimulator::Furuta(s.with_coulomb_friction(f_c, eps)),
        }
    }
}

impl Simulator for AnySimulator {
    fn name(&self) -> &'static str {
        self.as_dyn().name()
    }
    fn state_dim(&self) -> usize {
        self.as_dyn().state_dim()
    }
    fn action_dim(&self) -> usize {
        self.as_dyn().action_dim()
    }
    fn dt(&self) -> f64 {
        self.as_dyn().dt()
    }
    fn param_names(&self) -> &[&'static str] {
        self.as_dyn().param_names()
    }
    fn params(&self) -> &[f64] {
        self.as_dyn().params()
    }
    fn angle_dims(&self) -> &[usize] {
        self.as_dyn().angle_dims()
    }
    fn action_bounds(&self) -> (Vec<f64>, Vec<f64>) {
        self.as_dyn().action_bounds()
    }
    fn step(&self, theta: &[f64], s: &[f64], a: &[f64], next: &mut [f64]) -> Result<()> {
        self.as_dyn().step(theta, s, a, next)
    }
    fn step_jacobians(
        &self,
        theta: &[f64],
        s: &[f64],
        a: &[f64],
        next: &mut [f64],
        d_theta: &mut [f64],
        d_state: &mut [f64],
        d_action: &mut [f64],
    ) -> Result<()> {
        self.as_dyn()
            .step_jacobians(theta, s, a, next, d_theta, d_state, d_action)
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Phase {
    NeedsReset,
    Running,
    Ended,
}

/// The "real" system of an experiment (see the module docs).
#[derive(Clone, Debug)]
pub struct Plant {
    id: &'static str,
    nominal: AnySimulator,
    truth: AnySimulator,
    true_params: Vec<f64>,
    coulomb: (f64, f64),
    dead_zone: f64,
    u_max: f64,
    task: TaskReward,
    start: Vec<f64>,
    max_steps: usize,
    state: Vec<f64>,
    steps: usize,
    phase: Phase,
    rng: Option<ChaCha8Rng>,
}

impl Plant {
    #[allow(clippy::too_many_arguments)]
    fn build(
        id: &'static str,
        nominal: AnySimulator,
        true_sim: AnySimulator,
        coulomb: (f64, f64),
        task: TaskReward,
        start: Vec<f64>,
        max_steps: usize,
    ) -> Self {
        let u_max = nominal.action_bounds().1.first().copied().unwrap_or(1.0);
        let true_params = true_sim.params().to_vec();
        Self {
            id,
            truth: true_sim.with_coulomb(coulomb.0, coulomb.1),
            nominal,
            true_params,
            coulomb,
            dead_zone: DEAD_ZONE_FRACTION,
            u_max,
            task,
            state: start.clone(),
            start,
            max_steps,
            steps: 0,
            phase: Phase::NeedsReset,
            rng: None,
        }
    }

    /// The pendulum swing-up: Gymnasium's `Pendulum-v1` physics at true `θ = (1.3, 0.8, 0.05,
    /// 0.8)` (nominal `(1, 1, 0, 1)`), Coulomb friction 0.1 N·m (`ε = 0.1` rad/s) at the pivot,
    /// the dead zone, torque in `[−2, 2]` N·m, Gymnasium's reward, 200 steps of 0.05 s from
    /// hanging down.
    pub fn pendulum_swingup() -> Self {
        Self::build(
            "PendulumPlant-v0",
            AnySimulator::Pendulum(Pendulum::new()),
            AnySimulator::Pendulum(Pendulum::with_params([1.3, 0.8, 0.05, 0.8])),
            (0.1, 0.1),
            TaskReward::Pendulum(PendulumReward),
            vec![std::f64::consts::PI, 0.0],
            200,
        )
    }

    /// The cart-pole swing-up on MC-PILCO's plant ([`CartPole::mc_pilco`]) at true
    /// `θ = (0.7, 0.35, 0.6, 0.15)` (nominal `(0.5, 0.5, 0.5, 0.1)`), Coulomb friction 0.5 N
    /// (`ε = 0.05` m/s) on the cart, the dead zone, force in `[−10, 10]` N, MC-PILCO's tip reward
    /// with the nominal pole length 0.5 m, 60 steps of 0.05 s (3 s) from hanging down.
    pub fn cartpole_swingup() -> Self {
        let nominal = CartPole::mc_pilco();
        let truth = nominal.clone().with_params([0.7, 0.35, 0.6, 0.15]);
        Self::build(
            "CartPolePlant-v0",
            AnySimulator::CartPole(nominal),
            AnySimulator::CartPole(truth),
            (0.5, 0.05),
            TaskReward::CartPole(CartPoleReward {
                pole_length: CartPole::MC_PILCO[2],
                width: CartPoleReward::PILCO_WIDTH,
            }),
            vec![0.0, 0.0, std::f64::consts::PI, 0.0],
            60,
        )
    }

    /// The Qube-Servo 2 (Furuta) swing-up at true `θ = (7.5e-6, 7e-7, 0.0288, 0.1032, 10.92)`
    /// (nominal [`Furuta::NOMINAL`] `(5e-6, 1e-6, 0.024, 0.129, 8.4)`), Coulomb friction
    /// 0.001 N·m (`ε = 0.05` rad/s) on the arm, the dead zone, voltage in `[−5, 5]` V,
    /// `QubeSwingUp-v0`'s reward, 250 steps of 0.02 s (5 s) from hanging down.
    pub fn furuta_swingup() -> Self {
        Self::build(
            "FurutaPlant-v0",
            AnySimulator::Furuta(Furuta::new()),
            AnySimulator::Furuta(Furuta::with_params([7.5e-6, 7e-7, 0.0288, 0.1032, 10.92])),
            (0.001, 0.05),
            TaskReward::Furuta(FurutaReward),
            vec![0.0, std::f64::consts::PI, 0.0, 0.0],
            250,
        )
    }

    /// The same plant at its true `θ` without the unmodelled effects (no Coulomb friction, no
    /// dead zone): then the nominal simulator's model class contains the plant.
    pub fn without_unmodelled_effects(mut self) -> Self {
        self.truth = self.truth.with_coulomb(0.0, self.coulomb.1);
        self.coulomb.0 = 0.0;
        self.dead_zone = 0.0;
        self
    }

    /// The simulator the agent is given: the right equations at the nominal (wrong) `θ`
    /// ([`Simulator::params`]), without the unmodelled effects.
    pub fn nominal_simulator(&self) -> &AnySimulator {
        &self.nominal
    }

    /// The plant's true `θ` (what the agent does not know), in the order of
    /// [`Simulator::param_names`].
    pub fn true_params(&self) -> &[f64] {
        &self.true_params
    }

    /// The simulator the plant runs: the true `θ` as its parameters, with the Coulomb friction
    /// (the dead zone acts on the action before it).
    pub fn true_simulator(&self) -> &AnySimulator {
        &self.truth
    }

    /// The known reward and solve rule.
    pub fn task(&self) -> &TaskReward {
        &self.task
    }

    /// The Coulomb friction `(F_c, ε)` (`F_c = 0` without unmodelled effects).
    pub fn coulomb_friction(&self) -> (f64, f64) {
        self.coulomb
    }

    /// The dead zone's width as a fraction of the input bound (0.1, or 0 without unmodelled
    /// effects).
    pub fn dead_zone_fraction(&self) -> f64 {
        self.dead_zone
    }

    /// The input bound `u_max` (N·m, N or V).
    pub fn u_max(&self) -> f64 {
        self.u_max
    }

    /// The input the plant applies for the commanded `u` ([`dead_zone`]).
    pub fn applied_input(&self, u: f64) -> f64 {
        dead_zone(u, self.u_max, self.dead_zone)
    }

    /// The episode length in steps.
    pub fn episode_steps(&self) -> usize {
        self.max_steps
    }

    /// Whether an episode's states (`[T, d_s]`) end upright over the last second
    /// ([`SwingUpTask::solved`]).
    pub fn solved(&self, states: &[f64]) -> Result<bool> {
        self.task.solved(states, self.nominal.dt())
    }
}

impl Env for Plant {
    fn id(&self) -> &str {
        self.id
    }

    fn reset(&mut self, seed: Option<u64>) -> gprl_envs::Result<Obs> {
        if let Some(s) = seed {
            self.rng = Some(ChaCha8Rng::seed_from_u64(s));
        }
        let rng = self.rng.get_or_insert_with(|| ChaCha8Rng::seed_from_u64(0));
        for (x, s0) in self.state.iter_mut().zip(&self.start) {
            let z: f64 = rng.sample(StandardNormal);
            *x = s0 + RESET_NOISE * z;
        }
        self.steps = 0;
        self.phase = Phase::Running;
        Ok(self.observe())
    }

    fn step(&mut self, action: &Action) -> gprl_envs::Result<Step> {
        let u = match action {
            Action::Continuous(v)
                if v.len() == 1 && v[0].is_finite() && v[0].abs() <= self.u_max =>
            {
                v[0]
            }
            _ => {
                return Err(EnvError::InvalidAction {
                    action: format!("{action:?}"),
                    space: format!("{:?}", self.action_space()),
                })
            }
        };
        match self.phase {
            Phase::Running => {}
            Phase::NeedsReset => {
                return Err(EnvError::NeedsReset {
                    when: "before reset",
                })
            }
            Phase::Ended => {
                return Err(EnvError::NeedsReset {
                    when: "after the episode's time limit",
                })
            }
        }
        let applied = [self.applied_input(u)];
        let mut next = vec![0.0; self.state.len()];
        self.truth
            .step(&self.true_params, &self.state, &applied, &mut next)
            .map_err(|e| EnvError::InvalidOption {
                name: "plant state",
                value: format!("{:?}", self.state),
                why: e.to_string(),
            })?;
        if next.iter().any(|x| !x.is_finite()) {
            return Err(EnvError::NonFinite {
                what: "plant state",
            });
        }
        let reward = self.task.reward(&self.state, &[u], &next);
        self.state = next;
        self.steps += 1;
        let truncated = self.steps >= self.max_steps;
        if truncated {
            self.phase = Phase::Ended;
        }
        Ok(Step {
            obs: self.observe(),
            reward,
            terminated: false,
            truncated,
        })
    }

    fn observation_space(&self) -> Space {
        Space::Box {
            low: vec![f64::NEG_INFINITY; self.state.len()],
            high: vec![f64::INFINITY; self.state.len()],
        }
    }

    fn action_space(&self) -> Space {
        Space::Box {
            low: vec![-self.u_max],
            high: vec![self.u_max],
        }
    }

    fn state(&self) -> Vec<f64> {
        self.state.clone()
    }

    fn set_state(&mut self, state: &[f64]) -> gprl_envs::Result<()> {
        if state.len() != self.state.len() {
            return Err(EnvError::ShapeMismatch {
                what: "plant state",
                expected: self.state.len(),
                got: state.len(),
            });
        }
        if state.iter().any(|x| !x.is_finite()) {
            return Err(EnvError::NonFinite {
                what: "plant state",
            });
        }
        self.state.copy_from_slice(state);
        if self.phase == Phase::NeedsReset {
            self.phase = Phase::Running;
        }
        Ok(())
    }

    fn observe(&self) -> Obs {
        Vector::from_slice(&self.state).unwrap_or_default()
    }

    /// Drawn by the matching gprl env at this state (`Pendulum-v1`, `CartPoleSwingUp-v0`,
    /// `QubeSwingUp-v0`; their geometry, not the plant's true lengths).
    fn render(&self) -> Frame {
        let mut env: Box<dyn Env> = match self.nominal {
            AnySimulator::Pendulum(_) => Box::new(PendulumEnv::default()),
            AnySimulator::CartPole(_) => Box::new(CartPoleSwingUp::default()),
            AnySimulator::Furuta(_) => Box::new(QubeSwingUp::default()),
        };
        let wrapped: Vec<f64> = self
            .state
            .iter()
            .enumerate()
            .map(|(i, &x)| {
                if self.nominal.angle_dims().contains(&i) {
                    gprl_envs::classic::pendulum::angle_normalize(x)
                } else {
                    x
                }
            })
            .collect();
        match env.set_state(&wrapped) {
            Ok(()) => env.render(),
            Err(_) => Frame {
                width: 0,
                height: 0,
                rgb: Vec::new(),
            },
        }
    }

    fn boxed_clone(&self) -> Box<dyn Env> {
        Box::new(self.clone())
    }

    fn dt(&self) -> f64 {
        self.nominal.dt()
    }

    fn max_episode_steps(&self) -> Option<usize> {
        Some(self.max_steps)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dead_zone_is_as_documented() {
        assert_eq!(dead_zone(0.05, 1.0, 0.1), 0.0);
        assert_eq!(dead_zone(-0.1, 1.0, 0.1), 0.0);
        assert!((dead_zone(1.0, 1.0, 0.1) - 1.0).abs() < 1e-15);
        assert!((dead_zone(-10.0, 10.0, 0.1) + 10.0).abs() < 1e-12);
        assert!((dead_zone(5.5, 10.0, 0.1) - 4.5 * 10.0 / 9.0).abs() < 1e-12);
        assert_eq!(dead_zone(0.3, 1.0, 0.0), 0.3);
    }
}
