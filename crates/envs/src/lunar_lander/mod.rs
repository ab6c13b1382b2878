//! LunarLander-v3 — a port of Gymnasium 1.x `gymnasium/envs/box2d/lunar_lander.py` onto the
//! C++ Box2D 2.3.0 source Gymnasium itself runs (through pybox2d 2.3.10), with Gymnasium's
//! `heuristic` controller.
//!
//! ```
//! use gprl_envs::lunar_lander::{heuristic, LunarLander, LunarLanderConfig};
//! use gprl_envs::Env;
//! let mut env = LunarLander::new(LunarLanderConfig::default())?;
//! let mut obs = env.reset(Some(0))?; // Gymnasium's terrain and initial push for seed 0
//! let (mut ret, mut steps) = (0.0, 0);
//! loop {
//!     let s = env.step(&heuristic(&obs, false))?;
//!     ret += s.reward;
//!     steps += 1;
//!     obs = s.obs;
//!     if s.terminated || steps == 1000 {
//!         break;
//!     }
//! }
//! assert!(ret > 200.0, "the heuristic lands: {ret}");
//! # Ok::<(), gprl_envs::EnvError>(())
//! ```
//!
//! ## Description
//! A rocket trajectory optimisation problem: land the lander on the pad at (0, 0). Discrete
//! (engine on/off) or continuous (throttle) actions; fuel is infinite.
//!
//! ## Action space
//! - discrete (`continuous = false`): `Discrete(4)`: 0 no-op, 1 left orientation engine, 2 main
//!   engine, 3 right orientation engine;
//! - continuous: `Box([-1, -1], [1, 1])`, `[main, lateral]`: main engine off for `main <= 0`, else
//!   throttle `(main + 1)/2` (50%..100%); lateral engines off for `|lateral| <= 0.5`, else the left
//!   (`< -0.5`) or right (`> 0.5`) engine at `|lateral|` (50%..100%).
//!   Actions outside the space are an error ([`EnvError::InvalidAction`]), as the [`Env`] trait
//!   requires (Gymnasium clips continuous actions silently).
//!
//! ## Observation space
//! 8 values, float32-rounded as Gymnasium returns them: `x`, `y` (pad at 0, 0), `vx`, `vy`, angle,
//! angular velocity (`20 ω / FPS`), left-leg and right-leg ground contact (1.0 / 0.0). Bounds
//! `[-2.5, -2.5, -10, -10, -2π, -10, 0, 0]` .. `[2.5, 2.5, 10, 10, 2π, 10, 1, 1]`.
//!
//! ## Rewards
//! `shaping_t - shaping_{t-1}` with `shaping = -100·|(x, y)| - 100·|(vx, vy)| - 100·|angle| +
//! 10·leg₀ + 10·leg₁` (from the float64 state, before the float32 rounding), minus `0.3 · m_power`
//! for the main engine and `0.03 · s_power` for a side engine. On termination the reward is
//! replaced: −100 when the body touches the moon or `|x| >= 1`, +100 when the lander is asleep
//! (Box2D put it to rest: landed).
//!
//! ## Starting state
//! A fresh world every reset: 12 terrain heights `U(0, H/2)` with the 5 chunks around the helipad
//! flattened to `H/4` and a 3-point smoothing (`0.33·(h[i-1] + h[i] + h[i+1])`, with Python's
//! `h[-1]` wrap); the lander at the top centre; a force `U(−1000, 1000)²` applied to its centre;
//! with wind, the wind and torque indices `integers(−9999, 9999)`; then one no-op step (which
//! draws its own dispersion), whose observation `reset` returns.
//!
//! ## Episode end
//! Terminated on body contact, `|x| >= 1`, or the lander falling asleep. Never truncated here:
//! Gymnasium's registry adds `TimeLimit(1000)`, which is the crate's `TimeLimit` wrapper.
//!
//! ## Arguments
//! [`LunarLanderConfig`], Gymnasium's `gym.make("LunarLander-v3", continuous=False,
//! gravity=-10.0, enable_wind=False, wind_power=15.0, turbulence_power=1.5)` with the same
//! defaults; [`LunarLanderConfig::validate`] applies Gymnasium's checks.
//! `LunarLanderContinuous-v3` is `continuous = true`.
//!
//! ## Randomness
//! The env's generator is [`NpRandom`], a bit-exact copy of NumPy's `default_rng` (PCG64 through
//! `SeedSequence`), the generator Gymnasium seeds with `reset(seed=...)`. Draws are made in
//! Gymnasium's order (heights, force, wind indices, then two dispersion draws `U(−1, 1)/SCALE`
//! every step including no-ops and the no-op of reset), so `reset(Some(s))` produces Gymnasium's
//! terrain, force and dispersion for seed `s`. Before the first seeded reset the generator is
//! seeded with 0 (Gymnasium would use OS entropy). Particles are skipped: Gymnasium creates them
//! only when rendering, they draw no random numbers and do not collide with the lander.
//!
//! ## Physics engine
//! Gymnasium's `box2d` extra installs pybox2d 2.3.10, which compiles Box2D's C++ source at
//! version 2.3.0 (`b2_version`). The crate vendors exactly that source (`crates/envs/box2d/`,
//! zlib licence, four marked patches that change no physics) and compiles it with the `cc` crate
//! (a C++11 compiler is needed; `-ffp-contract=off` keeps the float32 arithmetic IEEE as in
//! pybox2d's build). A small C ABI (`box2d/gprl_lunar.cpp`) builds the world as Gymnasium's
//! `reset` does — same bodies, fixtures, joints, creation order and float32 conversions, Gymnasium's
//! `ContactDetector` — and the Rust side keeps Gymnasium's float64 arithmetic around it. Measured
//! against Gymnasium (tests/lunar_lander.rs, fixtures from tools/lunar_fixtures.py) everything
//! is bit for bit: every recorded observation, reward and termination of the 7 fixture runs and the
//! controlled landing, and the return and length of each of the 1300 fixture episodes (heuristic
//! discrete / continuous / with wind, uniformly random). This holds where the C library's
//! `sinf` / `cosf` are the ones Gymnasium's process uses (glibc here).
//!
//! The previous engine, box2d-rs 0.0.4 (a Rust port of Box2D 2.4.1, whose revolute-joint limits
//! differ from 2.3's and are emulated), is kept behind the `box2d-rs` feature as
//! `Engine::Box2dRs` for comparison ([`LunarLander::with_engine`]); measurements and the
//! decision: docs/design/lunar-engine.md.
//!
//! Port details that matter: pybox2d's `revoluteJointDef(bodyA=.., bodyB=..)` sets
//! `referenceAngle = bodyB.angle − bodyA.angle` (±0.05 for the legs), not 0; `height[-1]` in the
//! smoothing wraps to the last height; the reward uses the float64 state, the observation is its
//! float32 rounding; the heuristic computes in float32 as NumPy 2 does.
//!
//! ## Snapshots
//! [`Env::boxed_clone`] must copy the full state, including Box2D's solver state (contact
//! manifolds and their warm-start impulses, joint impulses and limit states, the broad-phase tree
//! and its proxy ids, sleep timers), which Box2D 2.3's `b2World` cannot copy by itself. The C++
//! side therefore builds a fresh world from the same terrain (the same bodies, fixtures and
//! joints in the same order) and copies every piece of mutable state onto it, contacts
//! recreated in the same list orders (`b2Snapshot` in `box2d/gprl_lunar.cpp`). The copy evolves
//! bit for bit like the original (tested at every third step of landing and crashing episodes)
//! and costs 6–9 µs on a shared 2-core machine, whatever the episode's length. (On box2d-rs,
//! whose solver state is not reachable, a clone rebuilds the world and replays the episode's
//! inputs: one replayed step per step since reset.)
//!
//! ## Thread safety
//! The C++ world is owned by a private wrapper (`box2d23.rs`) and reachable only through it; Box2D
//! keeps no shared mutable state between worlds (its lazily built tables are filled once before
//! the first world, its solver statistics are per thread), so the wrapper is `Send` by a
//! documented `unsafe impl`. The env is `Send`, not `Sync`.
//!
//! ## Version notes
//! v3 semantics (wind offsets re-drawn every reset; a fresh world every reset; v3 bounds).

mod box2d23;
#[cfg(feature = "box2d-rs")]
mod box2d_rs;
mod common;
mod consts;
mod draw;
mod world;

pub use crate::np_random::NpRandom;
pub use consts::{FPS, SCALE, VIEWPORT_H, VIEWPORT_W};

use common::BodyState;
use consts::*;
pub use world::Engine;
use world::World;

use crate::core::{Action, Env, Frame, Obs, Space, Step, Vector};
use crate::error::{EnvError, Result};

/// Options of `gym.make("LunarLander-v3", ...)`. Defaults are Gymnasium's.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LunarLanderConfig {
    /// Continuous actions (`Box(-1, 1, (2,))`) instead of `Discrete(4)`. Default false.
    pub continuous: bool,
    /// Gravity, strictly between −12 and 0. Default −10.
    pub gravity: f64,
    /// Apply wind and turbulence while no leg touches the ground. Default false.
    pub enable_wind: bool,
    /// Maximum linear wind force (Gymnasium recommends 0..=20; others only warn there). Default 15.
    pub wind_power: f64,
    /// Maximum turbulence torque (Gymnasium recommends 0..=2). Default 1.5.
    pub turbulence_power: f64,
}

impl Default for LunarLanderConfig {
    fn default() -> Self {
        Self {
            continuous: false,
            gravity: -10.0,
            enable_wind: false,
            wind_power: 15.0,
            turbulence_power: 1.5,
        }
    }
}

impl LunarLanderConfig {
    /// Gymnasium's assert `-12 < gravity < 0`; wind and turbulence powers must be finite
    /// (Gymnasium only warns outside the recommended ranges, so do we: they are accepted).
    pub fn validate(&self) -> Result<()> {
        if !(self.gravity > -12.0 && self.gravity < 0.0) {
            return Err(EnvError::InvalidOption {
                name: "gravity",
                value: self.gravity.to_string(),
                why: "must be between -12 and 0 (exclusive)".into(),
            });
        }
        for (name, v) in [
            ("wind_power", self.wind_power),
            ("turbulence_power", self.turbulence_power),
        ] {
            if !v.is_finite() {
                return Err(EnvError::InvalidOption {
                    name,
                    value: v.to_string(),
                    why: "must be finite".into(),
                });
            }
        }
        Ok(())
    }
}

/// The random inputs of one episode.
#[derive(Clone, Copy, Debug, PartialEq)]
struct ResetRecord {
    heights: [f64; CHUNKS + 1],
    force: [f64; 2],
    wind_idx: i64,
    torque_idx: i64,
}

/// What a clone replays.
#[derive(Clone, Debug, PartialEq)]
enum Event {
    Step {
        action: Action,
        dispersion: [f64; 2],
    },
    SetState(Vec<f64>),
}

/// One episode: the world plus the episode's bookkeeping.
struct Episode {
    physics: World,
    record: ResetRecord,
    /// What a replay needs, kept only for an engine whose world cannot be copied (box2d-rs).
    log: Option<Vec<Event>>,
    prev_shaping: Option<f64>,
    wind_idx: i64,
    torque_idx: i64,
    done: bool,
    obs: Obs,
}

/// `(state, reward, terminated)` of one step, state in float64.
struct Outcome {
    state: [f64; 8],
    reward: f64,
    terminated: bool,
}

fn observation(l: &BodyState, legs: [bool; 2]) -> [f64; 8] {
    [
        (l.x - VIEWPORT_W / SCALE / 2.0) / (VIEWPORT_W / SCALE / 2.0),
        (l.y - (HELIPAD_Y + LEG_DOWN / SCALE)) / (VIEWPORT_H / SCALE / 2.0),
        l.vx * (VIEWPORT_W / SCALE / 2.0) / FPS,
        l.vy * (VIEWPORT_H / SCALE / 2.0) / FPS,
        l.angle,
        20.0 * l.omega / FPS,
        if legs[0] { 1.0 } else { 0.0 },
        if legs[1] { 1.0 } else { 0.0 },
    ]
}

fn shaping(s: &[f64; 8]) -> f64 {
    -100.0 * (s[0] * s[0] + s[1] * s[1]).sqrt()
        - 100.0 * (s[2] * s[2] + s[3] * s[3]).sqrt()
        - 100.0 * s[4].abs()
        + 10.0 * s[6]
        + 10.0 * s[7]
}

fn to_obs(s: &[f64; 8]) -> Obs {
    let mut o = Vector::zeros(8);
    for (d, v) in o.iter_mut().zip(s) {
        *d = *v as f32 as f64;
    }
    o
}

impl Episode {
    fn start(cfg: &LunarLanderConfig, engine: Engine, record: ResetRecord) -> Self {
        let physics = World::build(engine, cfg.gravity, &record.heights, record.force);
        let log = (!physics.copyable()).then(Vec::new);
        Self {
            physics,
            record,
            log,
            prev_shaping: None,
            wind_idx: record.wind_idx,
            torque_idx: record.torque_idx,
            done: false,
            obs: Vector::zeros(8),
        }
    }

    /// Gymnasium's `step` after the action check and the dispersion draw.
    fn advance(
        &mut self,
        cfg: &LunarLanderConfig,
        action: &Action,
        dispersion: [f64; 2],
    ) -> Outcome {
        if let Some(log) = &mut self.log {
            log.push(Event::Step {
                action: *action,
                dispersion,
            });
        }
        let p = &mut self.physics;
        let c = p.contacts();
        if cfg.enable_wind && !(c.legs[0] || c.legs[1]) {
            let wi = self.wind_idx as f64;
            let wind_mag = ((0.02 * wi).sin() + (std::f64::consts::PI * 0.01 * wi).sin()).tanh()
                * cfg.wind_power;
            self.wind_idx += 1;
            p.apply_force_to_center([wind_mag, 0.0]);
            let ti = self.torque_idx as f64;
            let torque_mag = ((0.02 * ti).sin() + (std::f64::consts::PI * 0.01 * ti).sin()).tanh()
                * cfg.turbulence_power;
            self.torque_idx += 1;
            p.apply_torque(torque_mag);
        }

        let l = p.lander();
        let tip = (l.angle.sin(), l.angle.cos());
        let side = (-tip.1, tip.0);

        let (main_on, side_dir, m_cont, s_cont) = match action {
            Action::Discrete(a) => (
                *a == 2,
                if *a == 1 || *a == 3 {
                    Some(*a as f64 - 2.0)
                } else {
                    None
                },
                1.0,
                1.0,
            ),
            Action::Continuous(v) => {
                let a0 = v[0].clamp(-1.0, 1.0);
                let a1 = v[1].clamp(-1.0, 1.0);
                let m = (a0.clamp(0.0, 1.0) + 1.0) * 0.5;
                let s = a1.abs().clamp(0.5, 1.0);
                (
                    a0 > 0.0,
                    if a1.abs() > 0.5 {
                        Some(a1.signum())
                    } else {
                        None
                    },
                    m,
                    s,
                )
            }
        };

        let mut m_power = 0.0;
        if main_on {
            m_power = m_cont;
            let ox = tip.0 * (MAIN_ENGINE_Y_LOCATION / SCALE + 2.0 * dispersion[0])
                + side.0 * dispersion[1];
            let oy = -tip.1 * (MAIN_ENGINE_Y_LOCATION / SCALE + 2.0 * dispersion[0])
                - side.1 * dispersion[1];
            let pos = [l.x + ox, l.y + oy];
            p.apply_linear_impulse(
                [
                    -ox * MAIN_ENGINE_POWER * m_power,
                    -oy * MAIN_ENGINE_POWER * m_power,
                ],
                pos,
            );
        }

        let mut s_power = 0.0;
        if let Some(direction) = side_dir {
            s_power = s_cont;
            let ox = tip.0 * dispersion[0]
                + side.0 * (3.0 * dispersion[1] + direction * SIDE_ENGINE_AWAY / SCALE);
            let oy = -tip.1 * dispersion[0]
                - side.1 * (3.0 * dispersion[1] + direction * SIDE_ENGINE_AWAY / SCALE);
            // Gymnasium's 17 (not SIDE_ENGINE_HEIGHT) in x: an orientation-dependent torque.
            let pos = [
                l.x + ox - tip.0 * 17.0 / SCALE,
                l.y + oy + tip.1 * SIDE_ENGINE_HEIGHT / SCALE,
            ];
            p.apply_linear_impulse(
                [
                    -ox * SIDE_ENGINE_POWER * s_power,
                    -oy * SIDE_ENGINE_POWER * s_power,
                ],
                pos,
            );
        }

        p.step();

        let c = p.contacts();
        let state = observation(&p.lander(), c.legs);
        let sh = shaping(&state);
        let mut reward = match self.prev_shaping {
            Some(prev) => sh - prev,
            None => 0.0,
        };
        self.prev_shaping = Some(sh);
        reward -= m_power * 0.30;
        reward -= s_power * 0.03;

        let mut terminated = false;
        if c.game_over || state[0].abs() >= 1.0 {
            terminated = true;
            reward = -100.0;
        }
        if !p.lander_awake() {
            terminated = true;
            reward = 100.0;
        }
        self.obs = to_obs(&state);
        self.done = terminated;
        Outcome {
            state,
            reward,
            terminated,
        }
    }

    fn set_state(&mut self, s: &[f64]) {
        if let Some(log) = &mut self.log {
            log.push(Event::SetState(s.to_vec()));
        }
        let b = |k: usize| BodyState {
            x: s[6 * k],
            y: s[6 * k + 1],
            angle: s[6 * k + 2],
            vx: s[6 * k + 3],
            vy: s[6 * k + 4],
            omega: s[6 * k + 5],
        };
        self.physics.set_bodies(&[b(0), b(1), b(2)]);
        let state = observation(&self.physics.lander(), self.physics.contacts().legs);
        self.prev_shaping = Some(shaping(&state));
        self.obs = to_obs(&state);
        self.done = false;
    }
}

/// Bounds on injected values (Box2D is f32; far larger values overflow its arithmetic).
/// Gymnasium's draws: heights in `[0, H/2]` (H ≈ 13.3), force components in `[-1000, 1000]`,
/// dispersion in `[-1/30, 1/30]`.
const MAX_HEIGHT: f64 = 1e3;
const MAX_FORCE: f64 = 1e6;
const MAX_DISPERSION: f64 = 1.0;
/// Bound on every [`Env::set_state`] value (positions, angles, velocities).
const MAX_STATE: f64 = 1e4;

fn check_range(what: &'static str, v: &[f64], max: f64) -> Result<()> {
    if v.iter().any(|x| !x.is_finite()) {
        return Err(EnvError::NonFinite { what });
    }
    if let Some(x) = v.iter().find(|x| x.abs() > max) {
        return Err(EnvError::InvalidOption {
            name: what,
            value: x.to_string(),
            why: format!("|value| must be <= {max}"),
        });
    }
    Ok(())
}

/// Random inputs of [`LunarLander::reset_with_options`] given explicitly (`None`: drawn).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ResetOptions {
    /// The 12 raw terrain heights (before flattening and smoothing; Gymnasium draws `U(0, H/2)`).
    pub heights: Option<Vec<f64>>,
    /// The initial force on the lander's centre (Gymnasium draws `U(-1000, 1000)²`).
    pub force: Option<[f64; 2]>,
    /// Wind and torque indices (used only with `enable_wind`; Gymnasium draws `integers(-9999, 9999)`).
    pub wind_torque_idx: Option<[i64; 2]>,
    /// Dispersion of reset's no-op step (Gymnasium draws `U(-1, 1)/SCALE` twice).
    pub dispersion: Option<[f64; 2]>,
}

/// LunarLander-v3 (see the module docs). Build with [`LunarLander::new`].
pub struct LunarLander {
    config: LunarLanderConfig,
    engine: Engine,
    rng: NpRandom,
    ep: Option<Episode>,
}

/// Length of [`Env::state`]: `[x, y, angle, vx, vy, ω]` of the lander, leg 0 and leg 1 (world
/// units, body origins; leg 0 is Gymnasium's `legs[0]`, the one whose contact is `obs[6]`).
pub const STATE_DIM: usize = 18;

impl LunarLander {
    /// `gym.make("LunarLander-v3", **config)` without the time limit. Errors like Gymnasium's
    /// asserts ([`LunarLanderConfig::validate`]).
    pub fn new(config: LunarLanderConfig) -> Result<Self> {
        Self::with_engine(config, Engine::default())
    }

    /// [`LunarLander::new`] on a chosen physics [`Engine`] (the default is Box2D 2.3, Gymnasium's).
    pub fn with_engine(config: LunarLanderConfig, engine: Engine) -> Result<Self> {
        config.validate()?;
        Ok(Self {
            config,
            engine,
            rng: NpRandom::new(0),
            ep: None,
        })
    }

    /// The options this env was built with.
    pub fn config(&self) -> &LunarLanderConfig {
        &self.config
    }

    /// The physics engine this env runs on.
    pub fn engine(&self) -> Engine {
        self.engine
    }

    /// `reset`, optionally with the terrain `heights` (12 raw values before flattening and
    /// smoothing, each in `[0, H/2]` in Gymnasium) and the initial `force` given explicitly (for
    /// fixture tests); see [`LunarLander::reset_with_options`].
    pub fn reset_with(
        &mut self,
        seed: Option<u64>,
        heights: Option<&[f64]>,
        force: Option<[f64; 2]>,
    ) -> Result<Obs> {
        let opts = ResetOptions {
            heights: heights.map(|h| h.to_vec()),
            force,
            ..Default::default()
        };
        self.reset_with_options(seed, &opts)
    }

    /// `reset` with any of its random inputs given explicitly ([`ResetOptions`]). The generator
    /// still makes the draws it replaces, so the rest of the stream stays Gymnasium's for the
    /// same seed.
    pub fn reset_with_options(&mut self, seed: Option<u64>, opts: &ResetOptions) -> Result<Obs> {
        if let Some(h) = &opts.heights {
            if h.len() != CHUNKS + 1 {
                return Err(EnvError::ShapeMismatch {
                    what: "terrain heights",
                    expected: CHUNKS + 1,
                    got: h.len(),
                });
            }
            check_range("terrain heights", h, MAX_HEIGHT)?;
        }
        if let Some(f) = &opts.force {
            check_range("initial force", f, MAX_FORCE)?;
        }
        if let Some(d) = &opts.dispersion {
            check_range("dispersion", d, MAX_DISPERSION)?;
        }
        if let Some(s) = seed {
            self.rng = NpRandom::new(s);
        }
        let mut drawn = [0.0; CHUNKS + 1];
        for d in drawn.iter_mut() {
            *d = self.rng.uniform(0.0, H / 2.0);
        }
        let fx = self.rng.uniform(-INITIAL_RANDOM, INITIAL_RANDOM);
        let fy = self.rng.uniform(-INITIAL_RANDOM, INITIAL_RANDOM);
        let (wind_idx, torque_idx) = if self.config.enable_wind {
            let w = self.rng.integers(-9999, 9999);
            (w, self.rng.integers(-9999, 9999))
        } else {
            (0, 0)
        };
        let [wind_idx, torque_idx] = opts.wind_torque_idx.unwrap_or([wind_idx, torque_idx]);
        if let Some(h) = &opts.heights {
            drawn.copy_from_slice(h);
        }
        let record = ResetRecord {
            heights: drawn,
            force: opts.force.unwrap_or([fx, fy]),
            wind_idx,
            torque_idx,
        };
        let mut ep = Episode::start(&self.config, self.engine, record);
        let noop = self.noop();
        let drawn_dispersion = self.draw_dispersion();
        ep.advance(
            &self.config,
            &noop,
            opts.dispersion.unwrap_or(drawn_dispersion),
        );
        ep.done = false;
        let obs = ep.obs;
        self.ep = Some(ep);
        Ok(obs)
    }

    /// `step` with the two dispersion values (`U(−1, 1)/SCALE` in Gymnasium) given explicitly; the
    /// generator still advances past the two draws.
    pub fn step_with_dispersion(&mut self, action: &Action, dispersion: [f64; 2]) -> Result<Step> {
        check_range("dispersion", &dispersion, MAX_DISPERSION)?;
        self.check_step(action)?;
        self.draw_dispersion();
        Ok(self.advance(action, dispersion))
    }

    /// The raw terrain heights (before flattening/smoothing) and initial force of this episode.
    pub fn episode_inputs(&self) -> Option<([f64; CHUNKS + 1], [f64; 2])> {
        self.ep.as_ref().map(|e| (e.record.heights, e.record.force))
    }

    /// The smoothed terrain polyline `(x, y)` of this episode (11 points).
    pub fn terrain(&self) -> Option<&[[f64; 2]]> {
        self.ep.as_ref().map(|e| e.physics.terrain())
    }

    fn noop(&self) -> Action {
        if self.config.continuous {
            Action::Continuous(Vector::from([0.0, 0.0]))
        } else {
            Action::Discrete(0)
        }
    }

    fn draw_dispersion(&mut self) -> [f64; 2] {
        let a = self.rng.uniform(-1.0, 1.0) / SCALE;
        let b = self.rng.uniform(-1.0, 1.0) / SCALE;
        [a, b]
    }

    fn check_step(&self, action: &Action) -> Result<()> {
        let ep = self.ep.as_ref().ok_or(EnvError::NeedsReset {
            when: "before reset",
        })?;
        if ep.done {
            return Err(EnvError::NeedsReset {
                when: "after the episode ended",
            });
        }
        let space = self.action_space();
        if !space.contains(action) {
            return Err(EnvError::InvalidAction {
                action: format!("{action:?}"),
                space: format!("{space:?}"),
            });
        }
        Ok(())
    }

    fn advance(&mut self, action: &Action, dispersion: [f64; 2]) -> Step {
        let cfg = &self.config;
        let ep = self.ep.as_mut().expect("checked by check_step");
        let o = ep.advance(cfg, action, dispersion);
        let _ = o.state;
        Step {
            obs: ep.obs,
            reward: o.reward,
            terminated: o.terminated,
            truncated: false,
        }
    }

    /// An exact copy (see the module docs): the world copied where the engine can (Box2D 2.3),
    /// else rebuilt and the episode replayed (box2d-rs).
    fn snapshot(&self) -> LunarLander {
        let ep = self.ep.as_ref().map(|ep| {
            if let Some(physics) = ep.physics.try_clone() {
                return Episode {
                    physics,
                    record: ep.record,
                    log: None,
                    prev_shaping: ep.prev_shaping,
                    wind_idx: ep.wind_idx,
                    torque_idx: ep.torque_idx,
                    done: ep.done,
                    obs: ep.obs,
                };
            }
            let mut e = Episode::start(&self.config, self.engine, ep.record);
            for ev in ep.log.iter().flatten() {
                match ev {
                    Event::Step { action, dispersion } => {
                        e.advance(&self.config, action, *dispersion);
                    }
                    Event::SetState(s) => e.set_state(s),
                }
            }
            e.done = ep.done;
            e
        });
        LunarLander {
            config: self.config.clone(),
            engine: self.engine,
            rng: self.rng.clone(),
            ep,
        }
    }
}

impl Env for LunarLander {
    fn rng_state(&self) -> Option<crate::np_random::RngState> {
        Some(self.rng.to_state())
    }
    fn set_rng_state(&mut self, s: &crate::np_random::RngState) -> Result<()> {
        self.rng = NpRandom::from_state(s)?;
        Ok(())
    }
    fn id(&self) -> &str {
        "LunarLander-v3"
    }

    fn reset(&mut self, seed: Option<u64>) -> Result<Obs> {
        self.reset_with(seed, None, None)
    }

    fn step(&mut self, action: &Action) -> Result<Step> {
        self.check_step(action)?;
        let d = self.draw_dispersion();
        Ok(self.advance(action, d))
    }

    fn observation_space(&self) -> Space {
        let tau = (2.0 * std::f64::consts::PI) as f32 as f64;
        Space::Box {
            low: vec![-2.5, -2.5, -10.0, -10.0, -tau, -10.0, 0.0, 0.0],
            high: vec![2.5, 2.5, 10.0, 10.0, tau, 10.0, 1.0, 1.0],
        }
    }

    fn action_space(&self) -> Space {
        if self.config.continuous {
            Space::Box {
                low: vec![-1.0, -1.0],
                high: vec![1.0, 1.0],
            }
        } else {
            Space::Discrete { n: 4 }
        }
    }

    /// `[x, y, angle, vx, vy, ω]` of the lander, leg 0 and leg 1 ([`STATE_DIM`] values, world
    /// units); zeros before the first reset.
    fn state(&self) -> Vec<f64> {
        match &self.ep {
            None => vec![0.0; STATE_DIM],
            Some(ep) => {
                let l = ep.physics.lander();
                let [a, b] = ep.physics.legs();
                [l, a, b]
                    .iter()
                    .flat_map(|s| [s.x, s.y, s.angle, s.vx, s.vy, s.omega])
                    .collect()
            }
        }
    }

    /// Teleport the lander and legs to `state` (as [`Env::state`] returns it) and wake them.
    /// Needs a reset first (the terrain). The shaping baseline becomes the new state's, so the
    /// next reward measures progress from it; the leg-contact flags update at the next step.
    fn set_state(&mut self, state: &[f64]) -> Result<()> {
        if state.len() != STATE_DIM {
            return Err(EnvError::ShapeMismatch {
                what: "LunarLander state",
                expected: STATE_DIM,
                got: state.len(),
            });
        }
        check_range("LunarLander state", state, MAX_STATE)?;
        let ep = self.ep.as_mut().ok_or(EnvError::NeedsReset {
            when: "before reset (set_state)",
        })?;
        ep.set_state(state);
        Ok(())
    }

    fn observe(&self) -> Obs {
        self.ep
            .as_ref()
            .map(|e| e.obs)
            .unwrap_or_else(|| Vector::zeros(8))
    }

    fn render(&self) -> Frame {
        match &self.ep {
            Some(ep) => draw::frame(
                ep.physics.terrain(),
                Some((ep.physics.lander(), ep.physics.legs())),
            ),
            None => draw::frame(&[], None),
        }
    }

    fn boxed_clone(&self) -> Box<dyn Env> {
        Box::new(self.snapshot())
    }

    fn dt(&self) -> f64 {
        1.0 / FPS
    }
}

impl Clone for LunarLander {
    /// Same as [`Env::boxed_clone`]: an exact, independent copy.
    fn clone(&self) -> Self {
        self.snapshot()
    }
}

/// Gymnasium's `heuristic(env, s)`: a PD controller on angle and hover height. `obs` is the
/// 8-value observation (missing entries read as 0); `continuous` picks the action type.
///
/// The arithmetic is float32, as NumPy 2 evaluates Gymnasium's code on its float32 observation
/// (Python float constants are weak scalars there: `s[0] * 0.5` stays float32, and `0.05` in a
/// comparison becomes `float32(0.05)`), so the actions are Gymnasium's bit for bit; observation
/// values that are not float32 numbers are rounded to float32 first.
pub fn heuristic(obs: &[f64], continuous: bool) -> Action {
    let s = |i: usize| obs.get(i).copied().unwrap_or(0.0) as f32;
    let angle_targ = (s(0) * 0.5 + s(2) * 1.0).clamp(-0.4, 0.4);
    let hover_targ = 0.55 * s(0).abs();
    let mut angle_todo = (angle_targ - s(4)) * 0.5 - s(5) * 1.0;
    let mut hover_todo = (hover_targ - s(1)) * 0.5 - s(3) * 0.5;
    let legs = s(6) != 0.0 || s(7) != 0.0;
    if legs {
        angle_todo = 0.0;
        hover_todo = -s(3) * 0.5;
    }
    if continuous {
        let a0 = (hover_todo * 20.0 - 1.0).clamp(-1.0, 1.0);
        // With a leg down Gymnasium's `angle_todo` is the int 0, so `-angle_todo * 20` is +0.
        let a1 = if legs {
            0.0
        } else {
            (-angle_todo * 20.0).clamp(-1.0, 1.0)
        };
        Action::Continuous(Vector::from([a0 as f64, a1 as f64]))
    } else {
        let a = if hover_todo > angle_todo.abs() && hover_todo > 0.05 {
            2
        } else if angle_todo < -0.05 {
            3
        } else if angle_todo > 0.05 {
            1
        } else {
            0
        };
        Action::Discrete(a)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numpy_rng_matches_numpy() {
        // tools/.venv/bin/python: seeding.np_random(0)[0].bit_generator.random_raw(3)
        let mut r = NpRandom::new(0);
        assert_eq!(
            [r.next_u64(), r.next_u64(), r.next_u64()],
            [
                11749869230777074271,
                4976686463289251617,
                755828109848996024
            ]
        );
        // default_rng(42): random(), random(), uniform(-1000, 1000), integers(-9999, 9999) x2, random()
        let mut r = NpRandom::new(42);
        assert_eq!(r.random(), 0.7739560485559633);
        assert_eq!(r.random(), 0.4388784397520523);
        assert_eq!(r.uniform(-1000.0, 1000.0), 717.1958398227648);
        assert_eq!(r.integers(-9999, 9999), -8281);
        assert_eq!(r.integers(-9999, 9999), 3946);
        assert_eq!(r.random(), 0.09417734788764953);
        // default_rng(2**40 + 5).random(): a two-word seed
        assert_eq!(NpRandom::new((1 << 40) + 5).random(), 0.004739459374490829);
    }

    #[test]
    fn config_validation() {
        assert!(LunarLander::new(LunarLanderConfig::default()).is_ok());
        for g in [0.0, -12.0, 1.0, f64::NAN] {
            let e = LunarLander::new(LunarLanderConfig {
                gravity: g,
                ..Default::default()
            });
            assert!(
                matches!(
                    e,
                    Err(EnvError::InvalidOption {
                        name: "gravity",
                        ..
                    })
                ),
                "{g}"
            );
        }
        let e = LunarLander::new(LunarLanderConfig {
            wind_power: f64::INFINITY,
            ..Default::default()
        });
        assert!(matches!(
            e,
            Err(EnvError::InvalidOption {
                name: "wind_power",
                ..
            })
        ));
    }

    #[test]
    fn smoothing_wraps_like_python() {
        let raw: [f64; 12] = std::array::from_fn(|i| i as f64 * 0.5);
        let t = common::smooth_terrain(&raw);
        assert_eq!(t.len(), 11);
        // i = 0 uses height[-1] = height[11]
        assert_eq!(t[0][1], 0.33 * (5.5 + 0.0 + 0.5));
        assert_eq!(t[5][1], 0.33 * 3.0 * HELIPAD_Y);
        assert_eq!(t[10][0], 20.0);
    }
}
