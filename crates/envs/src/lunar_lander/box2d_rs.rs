//! The Box2D world of one LunarLander episode on box2d-rs 0.0.4 (a Rust port of Box2D 2.4.1,
//! f32): the engine before Box2D 2.3 (feature `box2d-rs`, `Engine::Box2dRs`).
//!
//! Built exactly as Gymnasium's `LunarLander.reset` builds it (same bodies, fixtures, joints and
//! creation order, so the broad-phase proxies and contact order match). All handles into the
//! world (`Rc<RefCell<..>>`) live in [`Physics`] and never leave it.

use std::cell::{Cell, RefCell};
use std::rc::Rc;

use box2d_rs::b2_body::{B2body, B2bodyDef, B2bodyType, BodyPtr};
use box2d_rs::b2_contact::B2contactDynTrait;
use box2d_rs::b2_fixture::{B2filter, B2fixtureDef};
use box2d_rs::b2_joint::{B2JointDefEnum, B2jointDef, B2jointPtr, JointAsDerivedMut};
use box2d_rs::b2_math::B2vec2;
use box2d_rs::b2_world::{B2world, B2worldPtr};
use box2d_rs::b2_world_callbacks::B2contactListener;
use box2d_rs::b2rs_common::UserDataType;
use box2d_rs::joints::b2_revolute_joint::B2revoluteJointDef;
use box2d_rs::shapes::b2_edge_shape::B2edgeShape;
use box2d_rs::shapes::b2_polygon_shape::B2polygonShape;

use super::common::{smooth_terrain, BodyState, Contacts};
use super::consts::*;

/// Motor-less copies of a leg joint present while its limit is active
/// ([`Physics::apply_23_limit_rule`]): each adds one Gauss–Seidel pass over the joint per velocity
/// iteration, approximating Box2D 2.3's exact 3×3 block solve of an active limit. Measured against
/// Gymnasium (paired by seed) for 0 / 1 / 2 / 3 copies: continuous-heuristic mean length
/// +7.5 / +1.8 / +2.5 / +0.4 %, random-policy mean return −5.0 / −4.3 / −4.1 / −3.5 %,
/// discrete-heuristic return +4.1 / +3.9 / −1.5 / +0.5 % (paired se ≈ 2.6 %).
const LIMIT_TWINS: usize = 3;

/// Fixture tags (fixture user data): which body a contact touches.
const TAG_MOON: u8 = 0;
const TAG_LANDER: u8 = 1;
const TAG_LEG: [u8; 2] = [2, 3];

#[derive(Default, Clone, Debug)]
pub(crate) struct Ud;
impl UserDataType for Ud {
    type Fixture = u8;
    type Body = ();
    type Joint = ();
}

struct Detector {
    flags: Rc<Cell<Contacts>>,
}

fn tags(contact: &dyn B2contactDynTrait<Ud>) -> (u8, u8) {
    let base = contact.get_base();
    let a = base
        .get_fixture_a()
        .borrow()
        .get_user_data()
        .unwrap_or(TAG_MOON);
    let b = base
        .get_fixture_b()
        .borrow()
        .get_user_data()
        .unwrap_or(TAG_MOON);
    (a, b)
}

impl B2contactListener<Ud> for Detector {
    fn begin_contact(&mut self, contact: &mut dyn B2contactDynTrait<Ud>) {
        let (a, b) = tags(contact);
        let mut f = self.flags.get();
        if a == TAG_LANDER || b == TAG_LANDER {
            f.game_over = true;
        }
        for (leg, tag) in f.legs.iter_mut().zip(TAG_LEG) {
            if a == tag || b == tag {
                *leg = true;
            }
        }
        self.flags.set(f);
    }
    fn end_contact(&mut self, contact: &mut dyn B2contactDynTrait<Ud>) {
        let (a, b) = tags(contact);
        let mut f = self.flags.get();
        for (leg, tag) in f.legs.iter_mut().zip(TAG_LEG) {
            if a == tag || b == tag {
                *leg = false;
            }
        }
        self.flags.set(f);
    }
}

/// One episode's Box2D world.
///
/// # Why `Send` is sound
/// box2d-rs uses `Rc<RefCell<..>>` everywhere, so its types are `!Send`: moving one `Rc` to
/// another thread while a clone of it stays behind would race on the reference count. Here every
/// `Rc`/`Weak` of the world's object graph (world, bodies, fixtures, shapes, joints, contacts,
/// the contact listener and its flag cell) is created in [`Physics::build`] and is reachable only
/// through this struct's private fields: no method returns or stores a handle anywhere else, and
/// box2d-rs keeps no thread-local or global handles (its only statics are atomic profiling
/// counters). Moving a `Physics` therefore moves the whole graph at once, and only the thread that
/// owns it can touch it. `Physics` is deliberately not `Sync`.
pub(crate) struct Physics {
    world: B2worldPtr<Ud>,
    lander: BodyPtr<Ud>,
    legs: [BodyPtr<Ud>; 2],
    joints: Vec<B2jointPtr<Ud>>,
    /// Per leg: a motor-less copy of its joint's definition, and the copies while its limit is
    /// active (see [`Physics::apply_23_limit_rule`]).
    twin_defs: Vec<B2revoluteJointDef<Ud>>,
    twins: RefCell<Vec<Vec<B2jointPtr<Ud>>>>,
    contacts: Rc<Cell<Contacts>>,
    /// Terrain polyline (chunk_x, smooth_y), 11 points.
    pub terrain: Vec<[f64; 2]>,
}

// SAFETY: see the type's documentation: the Rc graph is self-contained and moves as a whole.
unsafe impl Send for Physics {}

fn v2(x: f64, y: f64) -> B2vec2 {
    B2vec2::new(x as f32, y as f32)
}

impl Physics {
    /// A fresh world with terrain from the raw `heights`, the lander and legs, and the initial
    /// `force` applied to the lander's centre (not yet integrated: the first step does that).
    pub fn build(gravity: f64, heights: &[f64; CHUNKS + 1], force: [f64; 2]) -> Self {
        let world: B2worldPtr<Ud> = B2world::new(v2(0.0, gravity));
        let contacts = Rc::new(Cell::new(Contacts::default()));
        world
            .borrow_mut()
            .set_contact_listener(Rc::new(RefCell::new(Detector {
                flags: contacts.clone(),
            })));

        // Moon: a static body with the bottom edge, then the 10 terrain edges.
        let terrain = smooth_terrain(heights);
        let moon = B2world::create_body(world.clone(), &B2bodyDef::default());
        let mut bottom = B2edgeShape::default();
        bottom.set_two_sided(v2(0.0, 0.0), v2(W, 0.0));
        let fd = B2fixtureDef::<Ud> {
            shape: Some(Rc::new(RefCell::new(bottom))),
            user_data: Some(TAG_MOON),
            ..Default::default()
        };
        B2body::create_fixture(moon.clone(), &fd);
        for w in terrain.windows(2) {
            let mut e = B2edgeShape::default();
            e.set_two_sided(v2(w[0][0], w[0][1]), v2(w[1][0], w[1][1]));
            let fd = B2fixtureDef::<Ud> {
                shape: Some(Rc::new(RefCell::new(e))),
                user_data: Some(TAG_MOON),
                density: 0.0,
                friction: 0.1,
                ..Default::default()
            };
            B2body::create_fixture(moon.clone(), &fd);
        }

        // Lander.
        let lander = B2world::create_body(
            world.clone(),
            &B2bodyDef {
                body_type: B2bodyType::B2DynamicBody,
                position: v2(INITIAL_X, INITIAL_Y),
                angle: 0.0,
                ..Default::default()
            },
        );
        let mut poly = B2polygonShape::default();
        let pts: Vec<B2vec2> = LANDER_POLY
            .iter()
            .map(|&(x, y)| v2(x / SCALE, y / SCALE))
            .collect();
        poly.set(&pts);
        let fd = B2fixtureDef::<Ud> {
            shape: Some(Rc::new(RefCell::new(poly))),
            user_data: Some(TAG_LANDER),
            density: 5.0,
            friction: 0.1,
            restitution: 0.0,
            filter: B2filter {
                category_bits: 0x0010,
                mask_bits: 0x001,
                group_index: 0,
            },
            ..Default::default()
        };
        B2body::create_fixture(lander.clone(), &fd);
        lander
            .borrow_mut()
            .apply_force_to_center(v2(force[0], force[1]), true);

        // Legs, i = -1 then +1.
        let mut legs = Vec::with_capacity(2);
        let mut joints = Vec::with_capacity(2);
        let mut twin_defs = Vec::with_capacity(2);
        for (k, i) in [-1.0f64, 1.0].into_iter().enumerate() {
            let leg = B2world::create_body(
                world.clone(),
                &B2bodyDef {
                    body_type: B2bodyType::B2DynamicBody,
                    position: v2(INITIAL_X - i * LEG_AWAY / SCALE, INITIAL_Y),
                    angle: (i * 0.05) as f32,
                    ..Default::default()
                },
            );
            let mut boxs = B2polygonShape::default();
            boxs.set_as_box((LEG_W / SCALE) as f32, (LEG_H / SCALE) as f32);
            let fd = B2fixtureDef::<Ud> {
                shape: Some(Rc::new(RefCell::new(boxs))),
                user_data: Some(TAG_LEG[k]),
                density: 1.0,
                restitution: 0.0,
                filter: B2filter {
                    category_bits: 0x0020,
                    mask_bits: 0x001,
                    group_index: 0,
                },
                ..Default::default()
            };
            B2body::create_fixture(leg.clone(), &fd);
            let (lower, upper) = if k == 0 {
                (0.9 - 0.5, 0.9)
            } else {
                (-0.9, -0.9 + 0.5)
            };
            let rjd = B2revoluteJointDef::<Ud> {
                base: B2jointDef {
                    body_a: Some(lander.clone()),
                    body_b: Some(leg.clone()),
                    ..B2revoluteJointDef::<Ud>::default().base
                },
                local_anchor_a: v2(0.0, 0.0),
                local_anchor_b: v2(i * LEG_AWAY / SCALE, LEG_DOWN / SCALE),
                // pybox2d's `revoluteJointDef(bodyA=..., bodyB=...)` sets
                // referenceAngle = bodyB.angle - bodyA.angle (here i * 0.05), not 0.
                reference_angle: (i * 0.05) as f32,
                enable_motor: true,
                enable_limit: true,
                max_motor_torque: LEG_SPRING_TORQUE as f32,
                motor_speed: (0.3 * i) as f32,
                lower_angle: lower as f32,
                upper_angle: upper as f32,
            };
            twin_defs.push(B2revoluteJointDef::<Ud> {
                enable_motor: false,
                max_motor_torque: 0.0,
                ..rjd.clone()
            });
            let joint = world
                .borrow_mut()
                .create_joint(&B2JointDefEnum::RevoluteJoint(rjd));
            joints.push(joint);
            legs.push(leg);
        }
        let legs = [legs[0].clone(), legs[1].clone()];
        Self {
            world,
            lander,
            legs,
            joints,
            twin_defs,
            twins: RefCell::new(vec![Vec::new(), Vec::new()]),
            contacts,
            terrain,
        }
    }

    /// `body.ApplyForceToCenter(force, True)` on the lander.
    pub fn apply_force_to_center(&self, force: [f64; 2]) {
        self.lander
            .borrow_mut()
            .apply_force_to_center(v2(force[0], force[1]), true);
    }

    /// `body.ApplyTorque(torque, True)` on the lander.
    pub fn apply_torque(&self, torque: f64) {
        self.lander.borrow_mut().apply_torque(torque as f32, true);
    }

    /// `body.ApplyLinearImpulse(impulse, point, True)` on the lander.
    pub fn apply_linear_impulse(&self, impulse: [f64; 2], point: [f64; 2]) {
        self.lander.borrow_mut().apply_linear_impulse(
            v2(impulse[0], impulse[1]),
            v2(point[0], point[1]),
            true,
        );
    }

    /// Box2D 2.3's revolute-limit handling, emulated on box2d-rs's (2.4.1) solver.
    ///
    /// 1. Activation. 2.3 (`b2RevoluteJoint::InitVelocityConstraints`) makes a limit active for a
    ///    step only when the joint angle at the start of the step is at or beyond it (`<= lower`
    ///    / `>= upper`), and otherwise applies no limit impulse; 2.4.1 always applies speculative
    ///    impulses that stop a leg *before* it reaches a limit. The box2d-rs limit is enabled
    ///    exactly when 2.3's would be active. Toggling zeroes the limit's accumulated impulse, as
    ///    2.3 does on a limit-state change (box2d-rs also wakes the two bodies, which 2.3 does not;
    ///    it happens only when a leg crosses its limit, i.e. while it moves).
    /// 2. Stiffness. With the limit active, 2.3 solves the point and limit constraints together
    ///    (one 3×3 block), exactly in each iteration; 2.4.1 solves them one after the other, which
    ///    converges slowly for a light leg on a heavy lander (a leg hitting its limit overshoots
    ///    it). While the limit is active, [`LIMIT_TWINS`] motor-less copies of the joint are
    ///    added (and removed when it is not), each one more pass per velocity iteration. Inactive
    ///    limits and everything else (contacts, the motor) keep Gymnasium's 180 iterations, so
    ///    flight and touchdown still match Gymnasium step by step.
    fn apply_23_limit_rule(&self) {
        let mut twins = self.twins.borrow_mut();
        for (k, j) in self.joints.iter().enumerate() {
            let mut active = false;
            {
                let mut j = j.borrow_mut();
                if let JointAsDerivedMut::ERevoluteJoint(r) = j.as_derived_mut() {
                    let a = r.get_joint_angle();
                    active = a <= r.get_lower_limit() || a >= r.get_upper_limit();
                    if active != r.is_limit_enabled() {
                        r.enable_limit(active);
                    }
                }
            }
            match (active, twins[k].is_empty()) {
                (true, true) => {
                    for _ in 0..LIMIT_TWINS {
                        let def = B2JointDefEnum::RevoluteJoint(self.twin_defs[k].clone());
                        twins[k].push(self.world.borrow_mut().create_joint(&def));
                    }
                }
                (false, false) => {
                    for t in twins[k].drain(..) {
                        self.world.borrow_mut().destroy_joint(t);
                    }
                }
                _ => {}
            }
        }
    }

    /// `world.Step(1/FPS, 6*30, 2*30)`.
    pub fn step(&self) {
        self.apply_23_limit_rule();
        self.world
            .borrow_mut()
            .step((1.0 / FPS) as f32, 6 * 30, 2 * 30);
    }

    /// The contact flags.
    pub fn contacts(&self) -> Contacts {
        self.contacts.get()
    }

    /// `lander.awake`.
    pub fn lander_awake(&self) -> bool {
        self.lander.borrow().is_awake()
    }

    fn body_state(b: &BodyPtr<Ud>) -> BodyState {
        let b = b.borrow();
        let p = b.get_position();
        let v = b.get_linear_velocity();
        BodyState {
            x: p.x as f64,
            y: p.y as f64,
            angle: b.get_angle() as f64,
            vx: v.x as f64,
            vy: v.y as f64,
            omega: b.get_angular_velocity() as f64,
        }
    }

    /// Lander state.
    pub fn lander(&self) -> BodyState {
        Self::body_state(&self.lander)
    }

    /// Leg states.
    pub fn legs(&self) -> [BodyState; 2] {
        [
            Self::body_state(&self.legs[0]),
            Self::body_state(&self.legs[1]),
        ]
    }

    /// Teleport the three bodies (lander, leg 0, leg 1) and wake them.
    pub fn set_bodies(&self, s: &[BodyState; 3]) {
        for (b, s) in [&self.lander, &self.legs[0], &self.legs[1]]
            .into_iter()
            .zip(s)
        {
            let mut b = b.borrow_mut();
            b.set_transform(v2(s.x, s.y), s.angle as f32);
            b.set_linear_velocity(v2(s.vx, s.vy));
            b.set_angular_velocity(s.omega as f32);
            b.set_awake(true);
        }
    }
}
