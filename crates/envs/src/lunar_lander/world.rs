//! The physics engine of an episode: Box2D 2.3 (the default, Gymnasium's) or box2d-rs.

use super::box2d23;
#[cfg(feature = "box2d-rs")]
use super::box2d_rs;
use super::common::{BodyState, Contacts};
use super::consts::CHUNKS;

/// Which Box2D runs a [`super::LunarLander`]'s physics (docs/design/lunar-engine.md).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Engine {
    /// Box2D 2.3.0 (C++), the source Gymnasium's pybox2d 2.3.10 ships, compiled with the crate:
    /// Gymnasium's trajectories bit for bit, exact snapshots by copying the world.
    #[default]
    Box2d23,
    /// box2d-rs 0.0.4, a Rust port of Box2D 2.4.1, with an emulation of 2.3's joint limits
    /// (feature `box2d-rs`); snapshots replay the episode.
    #[cfg(feature = "box2d-rs")]
    Box2dRs,
}

impl Engine {
    /// The engines compiled into this build (Box2D 2.3 first; box2d-rs with its feature).
    pub fn available() -> &'static [Engine] {
        #[cfg(feature = "box2d-rs")]
        {
            &[Engine::Box2d23, Engine::Box2dRs]
        }
        #[cfg(not(feature = "box2d-rs"))]
        {
            &[Engine::Box2d23]
        }
    }

    /// A short name: `box2d-2.3.0` or `box2d-rs-0.0.4`.
    pub fn name(self) -> &'static str {
        match self {
            Engine::Box2d23 => "box2d-2.3.0",
            #[cfg(feature = "box2d-rs")]
            Engine::Box2dRs => "box2d-rs-0.0.4",
        }
    }
}

/// One episode's world on either engine.
pub(crate) enum World {
    B23(box2d23::Physics),
    #[cfg(feature = "box2d-rs")]
    Rs(box2d_rs::Physics),
}

impl World {
    /// A fresh world (see the engines' `build`).
    pub fn build(
        engine: Engine,
        gravity: f64,
        heights: &[f64; CHUNKS + 1],
        force: [f64; 2],
    ) -> Self {
        match engine {
            Engine::Box2d23 => World::B23(box2d23::Physics::build(gravity, heights, force)),
            #[cfg(feature = "box2d-rs")]
            Engine::Box2dRs => World::Rs(box2d_rs::Physics::build(gravity, heights, force)),
        }
    }

    /// Whether [`World::try_clone`] copies (Box2D 2.3) rather than returning `None` (box2d-rs).
    pub fn copyable(&self) -> bool {
        match self {
            World::B23(_) => true,
            #[cfg(feature = "box2d-rs")]
            World::Rs(_) => false,
        }
    }

    /// An exact copy, where the engine can copy its world (Box2D 2.3); `None` for box2d-rs, whose
    /// solver state is not reachable (the env replays the episode instead).
    pub fn try_clone(&self) -> Option<Self> {
        match self {
            World::B23(p) => Some(World::B23(p.clone())),
            #[cfg(feature = "box2d-rs")]
            World::Rs(_) => None,
        }
    }

    /// The smoothed terrain polyline (11 points).
    pub fn terrain(&self) -> &[[f64; 2]] {
        match self {
            World::B23(p) => &p.terrain,
            #[cfg(feature = "box2d-rs")]
            World::Rs(p) => &p.terrain,
        }
    }

    /// `lander.ApplyForceToCenter(force, True)`.
    pub fn apply_force_to_center(&mut self, force: [f64; 2]) {
        match self {
            World::B23(p) => p.apply_force_to_center(force),
            #[cfg(feature = "box2d-rs")]
            World::Rs(p) => p.apply_force_to_center(force),
        }
    }

    /// `lander.ApplyTorque(torque, True)`.
    pub fn apply_torque(&mut self, torque: f64) {
        match self {
            World::B23(p) => p.apply_torque(torque),
            #[cfg(feature = "box2d-rs")]
            World::Rs(p) => p.apply_torque(torque),
        }
    }

    /// `lander.ApplyLinearImpulse(impulse, point, True)`.
    pub fn apply_linear_impulse(&mut self, impulse: [f64; 2], point: [f64; 2]) {
        match self {
            World::B23(p) => p.apply_linear_impulse(impulse, point),
            #[cfg(feature = "box2d-rs")]
            World::Rs(p) => p.apply_linear_impulse(impulse, point),
        }
    }

    /// `world.Step(1/FPS, 6*30, 2*30)`.
    pub fn step(&mut self) {
        match self {
            World::B23(p) => p.step(),
            #[cfg(feature = "box2d-rs")]
            World::Rs(p) => p.step(),
        }
    }

    /// The contact flags.
    pub fn contacts(&self) -> Contacts {
        match self {
            World::B23(p) => p.contacts(),
            #[cfg(feature = "box2d-rs")]
            World::Rs(p) => p.contacts(),
        }
    }

    /// `lander.awake`.
    pub fn lander_awake(&self) -> bool {
        match self {
            World::B23(p) => p.lander_awake(),
            #[cfg(feature = "box2d-rs")]
            World::Rs(p) => p.lander_awake(),
        }
    }

    /// Lander state.
    pub fn lander(&self) -> BodyState {
        match self {
            World::B23(p) => p.lander(),
            #[cfg(feature = "box2d-rs")]
            World::Rs(p) => p.lander(),
        }
    }

    /// Leg states.
    pub fn legs(&self) -> [BodyState; 2] {
        match self {
            World::B23(p) => p.legs(),
            #[cfg(feature = "box2d-rs")]
            World::Rs(p) => p.legs(),
        }
    }

    /// Teleport the three bodies (lander, leg 0, leg 1) and wake them.
    pub fn set_bodies(&mut self, s: &[BodyState; 3]) {
        match self {
            World::B23(p) => p.set_bodies(s),
            #[cfg(feature = "box2d-rs")]
            World::Rs(p) => p.set_bodies(s),
        }
    }
}
