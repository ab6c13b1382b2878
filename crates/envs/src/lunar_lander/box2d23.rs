//! The Box2D world of one LunarLander episode on Box2D 2.3.0 (C++, f32): the engine and source
//! Gymnasium runs (pybox2d 2.3.10), compiled by `build.rs` from `crates/envs/box2d/`, behind the
//! small C ABI of `box2d/gprl_lunar.cpp`.
//!
//! The C++ side builds the world as Gymnasium's `LunarLander.reset` does (same bodies, fixtures,
//! joints, creation order and float32 conversions) from a [`Spec`] filled here from `consts.rs`,
//! runs Gymnasium's `ContactDetector`, and copies a world completely (solver state included:
//! contact manifolds with their warm-start impulses, joint impulses and limit states, the
//! broad-phase tree, sleep timers), so [`Physics::clone`] is an exact snapshot.

use std::ptr::NonNull;

use super::common::{smooth_terrain, BodyState, Contacts};
use super::consts::*;

mod ffi {
    /// `GprlLunarSpec` of gprl_lunar.cpp (same field order and types).
    #[repr(C)]
    pub struct Spec {
        pub gravity: f64,
        pub width: f64,
        pub terrain: [[f64; 2]; 11],
        pub terrain_friction: f64,
        pub lander_pos: [f64; 2],
        pub lander_poly: [[f64; 2]; 6],
        pub lander_density: f64,
        pub lander_friction: f64,
        pub lander_restitution: f64,
        pub lander_category: u16,
        pub lander_mask: u16,
        pub force: [f64; 2],
        pub leg_pos: [[f64; 2]; 2],
        pub leg_angle: [f64; 2],
        pub leg_half: [f64; 2],
        pub leg_density: f64,
        pub leg_restitution: f64,
        pub leg_category: u16,
        pub leg_mask: u16,
        pub leg_anchor_b: [[f64; 2]; 2],
        pub leg_lower: [f64; 2],
        pub leg_upper: [f64; 2],
        pub leg_motor_speed: [f64; 2],
        pub leg_max_motor_torque: f64,
    }

    /// `GprlLunarState` of gprl_lunar.cpp.
    #[repr(C)]
    #[derive(Clone, Copy, Default)]
    pub struct State {
        pub bodies: [[f64; 6]; 3],
        pub game_over: u8,
        pub legs: [u8; 2],
        pub lander_awake: u8,
    }

    /// `GprlLunar` (opaque).
    #[repr(C)]
    pub struct Lunar {
        _private: [u8; 0],
    }

    extern "C" {
        pub fn gprl_lunar_new(spec: *const Spec) -> *mut Lunar;
        pub fn gprl_lunar_clone(src: *const Lunar) -> *mut Lunar;
        pub fn gprl_lunar_free(l: *mut Lunar);
        pub fn gprl_lunar_apply_force_to_center(l: *mut Lunar, fx: f64, fy: f64);
        pub fn gprl_lunar_apply_torque(l: *mut Lunar, torque: f64);
        pub fn gprl_lunar_apply_linear_impulse(l: *mut Lunar, ix: f64, iy: f64, px: f64, py: f64);
        pub fn gprl_lunar_step(
            l: *mut Lunar,
            dt: f64,
            velocity_iterations: i32,
            position_iterations: i32,
        );
        pub fn gprl_lunar_state(l: *const Lunar, out: *mut State);
        pub fn gprl_lunar_set_bodies(l: *mut Lunar, bodies: *const [f64; 6]);
        pub fn gprl_lunar_box2d_version(out: *mut i32);
    }
}

/// The linked Box2D's version triple: `[2, 3, 0]` (pybox2d 2.3.10's source).
#[cfg_attr(not(test), allow(dead_code))]
pub(crate) fn box2d_version() -> [i32; 3] {
    let mut v = [0i32; 3];
    // SAFETY: writes exactly three i32 into `v`.
    unsafe { ffi::gprl_lunar_box2d_version(v.as_mut_ptr()) };
    v
}

/// One episode's Box2D 2.3 world (an owned C++ object).
///
/// # Why `Send` is sound
/// The C++ world is reachable only through this struct's pointer (no handle into it leaves this
/// module), owns all its memory, and uses no thread-local or global state that another world
/// could touch at the same time: Box2D's lazily built tables are filled once under a
/// `std::call_once` before any world exists, and its solver statistics are per thread
/// (gprl patch 3 in `box2d/README.md`). Moving a `Physics` moves the whole world. It is not
/// `Sync` (the C++ side is not synchronised), and every mutation takes `&mut self`.
pub(crate) struct Physics {
    raw: NonNull<ffi::Lunar>,
    /// Terrain polyline (chunk_x, smooth_y), 11 points.
    pub terrain: Vec<[f64; 2]>,
    /// The state after the last step / teleport (read once per change, not per query).
    state: ffi::State,
}

// SAFETY: see the type's documentation.
unsafe impl Send for Physics {}

impl Physics {
    /// A fresh world with terrain from the raw `heights`, the lander and legs, and the initial
    /// `force` applied to the lander's centre (not yet integrated: the first step does that).
    pub fn build(gravity: f64, heights: &[f64; CHUNKS + 1], force: [f64; 2]) -> Self {
        let terrain = smooth_terrain(heights);
        let mut t = [[0.0; 2]; 11];
        t.copy_from_slice(&terrain);
        let poly = LANDER_POLY.map(|(x, y)| [x / SCALE, y / SCALE]);
        let leg = |i: f64| [INITIAL_X - i * LEG_AWAY / SCALE, INITIAL_Y];
        let spec = ffi::Spec {
            gravity,
            width: W,
            terrain: t,
            terrain_friction: 0.1,
            lander_pos: [INITIAL_X, INITIAL_Y],
            lander_poly: poly,
            lander_density: 5.0,
            lander_friction: 0.1,
            lander_restitution: 0.0,
            lander_category: 0x0010,
            lander_mask: 0x001,
            force,
            leg_pos: [leg(-1.0), leg(1.0)],
            leg_angle: [-0.05, 0.05],
            leg_half: [LEG_W / SCALE, LEG_H / SCALE],
            leg_density: 1.0,
            leg_restitution: 0.0,
            leg_category: 0x0020,
            leg_mask: 0x001,
            leg_anchor_b: [
                [-LEG_AWAY / SCALE, LEG_DOWN / SCALE],
                [LEG_AWAY / SCALE, LEG_DOWN / SCALE],
            ],
            leg_lower: [0.9 - 0.5, -0.9],
            leg_upper: [0.9, -0.9 + 0.5],
            leg_motor_speed: [-0.3, 0.3],
            leg_max_motor_torque: LEG_SPRING_TORQUE,
        };
        // SAFETY: `spec` is a valid GprlLunarSpec; the C++ side copies it and never returns null
        // (a failed allocation terminates).
        let raw = unsafe { ffi::gprl_lunar_new(&spec) };
        let mut p = Self {
            raw: NonNull::new(raw).expect("gprl_lunar_new never returns null"),
            terrain,
            state: ffi::State::default(),
        };
        p.refresh();
        p
    }

    fn refresh(&mut self) {
        // SAFETY: `raw` is a live world; `state` is a valid GprlLunarState.
        unsafe { ffi::gprl_lunar_state(self.raw.as_ptr(), &mut self.state) };
    }

    /// `body.ApplyForceToCenter(force, True)` on the lander.
    pub fn apply_force_to_center(&mut self, force: [f64; 2]) {
        // SAFETY: `raw` is a live world, exclusively borrowed.
        unsafe { ffi::gprl_lunar_apply_force_to_center(self.raw.as_ptr(), force[0], force[1]) };
    }

    /// `body.ApplyTorque(torque, True)` on the lander.
    pub fn apply_torque(&mut self, torque: f64) {
        // SAFETY: as above.
        unsafe { ffi::gprl_lunar_apply_torque(self.raw.as_ptr(), torque) };
    }

    /// `body.ApplyLinearImpulse(impulse, point, True)` on the lander.
    pub fn apply_linear_impulse(&mut self, impulse: [f64; 2], point: [f64; 2]) {
        // SAFETY: as above.
        unsafe {
            ffi::gprl_lunar_apply_linear_impulse(
                self.raw.as_ptr(),
                impulse[0],
                impulse[1],
                point[0],
                point[1],
            )
        };
    }

    /// `world.Step(1/FPS, 6*30, 2*30)`.
    pub fn step(&mut self) {
        // SAFETY: as above. The cached state is refreshed after every step and teleport, the
        // calls that move bodies or change the contact flags (forces and impulses also wake the
        // lander, but `lander_awake` is read only after a step, as Gymnasium reads it).
        unsafe { ffi::gprl_lunar_step(self.raw.as_ptr(), 1.0 / FPS, 6 * 30, 2 * 30) };
        self.refresh();
    }

    /// The contact flags.
    pub fn contacts(&self) -> Contacts {
        Contacts {
            game_over: self.state.game_over != 0,
            legs: [self.state.legs[0] != 0, self.state.legs[1] != 0],
        }
    }

    /// `lander.awake` after the last step.
    pub fn lander_awake(&self) -> bool {
        self.state.lander_awake != 0
    }

    fn body(&self, k: usize) -> BodyState {
        let b = &self.state.bodies[k];
        BodyState {
            x: b[0],
            y: b[1],
            angle: b[2],
            vx: b[3],
            vy: b[4],
            omega: b[5],
        }
    }

    /// Lander state.
    pub fn lander(&self) -> BodyState {
        self.body(0)
    }

    /// Leg states.
    pub fn legs(&self) -> [BodyState; 2] {
        [self.body(1), self.body(2)]
    }

    /// Teleport the three bodies (lander, leg 0, leg 1) and wake them.
    pub fn set_bodies(&mut self, s: &[BodyState; 3]) {
        let rows = s.map(|b| [b.x, b.y, b.angle, b.vx, b.vy, b.omega]);
        // SAFETY: `rows` holds the three rows of six doubles the C++ side reads.
        unsafe { ffi::gprl_lunar_set_bodies(self.raw.as_ptr(), rows.as_ptr()) };
        self.refresh();
    }
}

impl Clone for Physics {
    /// A complete copy of the world, solver state included: it evolves bit for bit like `self`.
    fn clone(&self) -> Self {
        // SAFETY: `raw` is a live world; the copy is a new, independently owned one (never null).
        let raw = unsafe { ffi::gprl_lunar_clone(self.raw.as_ptr()) };
        Self {
            raw: NonNull::new(raw).expect("gprl_lunar_clone never returns null"),
            terrain: self.terrain.clone(),
            state: self.state,
        }
    }
}

impl Drop for Physics {
    fn drop(&mut self) {
        // SAFETY: `raw` came from gprl_lunar_new / gprl_lunar_clone and is freed once.
        unsafe { ffi::gprl_lunar_free(self.raw.as_ptr()) };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn links_box2d_2_3_0() {
        assert_eq!(box2d_version(), [2, 3, 0]);
    }
}
