// The LunarLander world on Box2D 2.3.0 (the source pybox2d 2.3.10 ships), behind a small C ABI
// for crates/envs/src/lunar_lander/box2d23.rs.
//
// gprl_lunar_new builds the world exactly as Gymnasium's LunarLander.reset does through pybox2d
// (same bodies, fixtures, joints, creation order and float32 conversions); every number comes from
// the Rust side (GprlLunarSpec), so the Gymnasium constants live in one place (consts.rs). The
// contact listener is Gymnasium's ContactDetector. gprl_lunar_clone copies a world completely,
// solver state included (see b2Snapshot below), so a copy evolves bit for bit like the original.
//
// Nothing here throws: Box2D does not, and a failed allocation terminates (as in Rust).

#include <Box2D/Box2D.h>

#include <cstdint>
#include <cstring>
#include <mutex>
#include <vector>

namespace {

struct Detector;

}  // namespace

extern "C" {

/// Everything gprl_lunar_new needs, in Gymnasium's float64 (converted to float32 here, as SWIG
/// converts Python floats). Layout shared with `Spec` in box2d23.rs.
struct GprlLunarSpec {
    double gravity;
    /// The bottom edge's right end (W, 0).
    double width;
    /// The 11 terrain points (chunk_x[i], smooth_y[i]).
    double terrain[11][2];
    double terrain_friction;
    double lander_pos[2];
    double lander_poly[6][2];
    double lander_density;
    double lander_friction;
    double lander_restitution;
    uint16_t lander_category;
    uint16_t lander_mask;
    double force[2];
    /// Per leg (Gymnasium's i = -1, then +1).
    double leg_pos[2][2];
    double leg_angle[2];
    double leg_half[2];
    double leg_density;
    double leg_restitution;
    uint16_t leg_category;
    uint16_t leg_mask;
    double leg_anchor_b[2][2];
    double leg_lower[2];
    double leg_upper[2];
    double leg_motor_speed[2];
    double leg_max_motor_torque;
};

/// Lander, leg 0, leg 1: x, y, angle, vx, vy, omega (float32 values widened), and the flags.
struct GprlLunarState {
    double bodies[3][6];
    uint8_t game_over;
    uint8_t legs[2];
    uint8_t lander_awake;
};

struct GprlLunar;

}  // extern "C"

namespace {

/// Gymnasium's ContactDetector.
struct Detector : public b2ContactListener {
    b2Body* lander = nullptr;
    b2Body* legs[2] = {nullptr, nullptr};
    bool game_over = false;
    bool ground_contact[2] = {false, false};

    void BeginContact(b2Contact* contact) override {
        b2Body* a = contact->GetFixtureA()->GetBody();
        b2Body* b = contact->GetFixtureB()->GetBody();
        if (lander == a || lander == b) {
            game_over = true;
        }
        for (int i = 0; i < 2; ++i) {
            if (legs[i] == a || legs[i] == b) {
                ground_contact[i] = true;
            }
        }
    }

    void EndContact(b2Contact* contact) override {
        b2Body* a = contact->GetFixtureA()->GetBody();
        b2Body* b = contact->GetFixtureB()->GetBody();
        for (int i = 0; i < 2; ++i) {
            if (legs[i] == a || legs[i] == b) {
                ground_contact[i] = false;
            }
        }
    }
};

b2Vec2 vec(const double v[2]) {
    return b2Vec2(static_cast<float32>(v[0]), static_cast<float32>(v[1]));
}

}  // namespace

struct GprlLunar {
    GprlLunarSpec spec;
    b2World world;
    Detector detector;
    b2Body* moon = nullptr;
    b2Body* lander = nullptr;
    b2Body* legs[2] = {nullptr, nullptr};

    explicit GprlLunar(const GprlLunarSpec& s)
        : spec(s), world(b2Vec2(0.0f, static_cast<float32>(s.gravity))) {}
};

namespace {

/// Box2D's lazily built tables (the contact registers, the block-size lookup) are filled on first
/// use without synchronisation: fill them once before any world is built on any thread.
void init_once() {
    static std::once_flag flag;
    std::call_once(flag, [] {
        b2World w(b2Vec2(0.0f, -10.0f));
        b2BodyDef bd;
        b2Body* ground = w.CreateBody(&bd);
        b2EdgeShape e;
        e.Set(b2Vec2(-1.0f, 0.0f), b2Vec2(1.0f, 0.0f));
        ground->CreateFixture(&e, 0.0f);
        bd.type = b2_dynamicBody;
        bd.position.Set(0.0f, 0.0f);
        b2Body* box = w.CreateBody(&bd);
        b2PolygonShape p;
        p.SetAsBox(0.5f, 0.5f);
        box->CreateFixture(&p, 1.0f);
        w.Step(1.0f / 50.0f, 1, 1);  // creates (and registers) an edge-polygon contact
    });
}

/// Gymnasium's LunarLander.reset, from `self.world = Box2D.b2World(...)` to the second leg joint.
void build(GprlLunar* L) {
    const GprlLunarSpec& s = L->spec;
    b2World& w = L->world;
    w.SetContactListener(&L->detector);

    // self.moon = self.world.CreateStaticBody(shapes=edgeShape(vertices=[(0, 0), (W, 0)]))
    {
        b2BodyDef bd;
        bd.type = b2_staticBody;
        L->moon = w.CreateBody(&bd);
        b2EdgeShape e;
        const double zero[2] = {0.0, 0.0};
        const double right[2] = {s.width, 0.0};
        e.m_vertex1 = vec(zero);
        e.m_vertex2 = vec(right);
        e.m_hasVertex0 = false;
        e.m_hasVertex3 = false;
        b2FixtureDef fd;  // pybox2d's CreateFixturesFromShapes: a default b2FixtureDef
        fd.shape = &e;
        L->moon->CreateFixture(&fd);
    }
    // self.moon.CreateEdgeFixture(vertices=[p1, p2], density=0, friction=0.1)
    for (int i = 0; i < 10; ++i) {
        b2EdgeShape e;
        e.m_vertex1 = vec(s.terrain[i]);
        e.m_vertex2 = vec(s.terrain[i + 1]);
        e.m_hasVertex0 = false;
        e.m_hasVertex3 = false;
        b2FixtureDef fd;
        fd.shape = &e;
        fd.density = 0.0f;
        fd.friction = static_cast<float32>(s.terrain_friction);
        L->moon->CreateFixture(&fd);
    }

    // self.lander = self.world.CreateDynamicBody(position=..., angle=0.0, fixtures=fixtureDef(...))
    {
        b2BodyDef bd;
        bd.type = b2_dynamicBody;
        bd.position = vec(s.lander_pos);
        bd.angle = 0.0f;
        L->lander = w.CreateBody(&bd);
        b2PolygonShape p;
        b2Vec2 v[6];
        for (int i = 0; i < 6; ++i) {
            v[i] = vec(s.lander_poly[i]);
        }
        p.Set(v, 6);
        b2FixtureDef fd;
        fd.shape = &p;
        fd.density = static_cast<float32>(s.lander_density);
        fd.friction = static_cast<float32>(s.lander_friction);
        fd.restitution = static_cast<float32>(s.lander_restitution);
        fd.filter.categoryBits = s.lander_category;
        fd.filter.maskBits = s.lander_mask;
        L->lander->CreateFixture(&fd);
    }
    // self.lander.ApplyForceToCenter((uniform, uniform), True)
    L->lander->ApplyForceToCenter(vec(s.force), true);

    for (int k = 0; k < 2; ++k) {
        b2BodyDef bd;
        bd.type = b2_dynamicBody;
        bd.position = vec(s.leg_pos[k]);
        bd.angle = static_cast<float32>(s.leg_angle[k]);
        b2Body* leg = w.CreateBody(&bd);
        b2PolygonShape p;
        p.SetAsBox(static_cast<float32>(s.leg_half[0]), static_cast<float32>(s.leg_half[1]));
        b2FixtureDef fd;
        fd.shape = &p;
        fd.density = static_cast<float32>(s.leg_density);
        fd.restitution = static_cast<float32>(s.leg_restitution);
        fd.filter.categoryBits = s.leg_category;
        fd.filter.maskBits = s.leg_mask;
        leg->CreateFixture(&fd);

        // revoluteJointDef(bodyA=lander, bodyB=leg, ...): pybox2d sets
        // referenceAngle = bodyB.angle - bodyA.angle (in float64, from the float32 angles).
        b2RevoluteJointDef rjd;
        rjd.bodyA = L->lander;
        rjd.bodyB = leg;
        rjd.localAnchorA.Set(0.0f, 0.0f);
        rjd.localAnchorB = vec(s.leg_anchor_b[k]);
        rjd.enableMotor = true;
        rjd.enableLimit = true;
        rjd.maxMotorTorque = static_cast<float32>(s.leg_max_motor_torque);
        rjd.motorSpeed = static_cast<float32>(s.leg_motor_speed[k]);
        rjd.referenceAngle = static_cast<float32>(static_cast<double>(leg->GetAngle()) -
                                                  static_cast<double>(L->lander->GetAngle()));
        rjd.lowerAngle = static_cast<float32>(s.leg_lower[k]);
        rjd.upperAngle = static_cast<float32>(s.leg_upper[k]);
        w.CreateJoint(&rjd);
        L->legs[k] = leg;
    }
    L->detector.lander = L->lander;
    L->detector.legs[0] = L->legs[0];
    L->detector.legs[1] = L->legs[1];
}

}  // namespace

/// Copies one world's complete state onto a freshly built world of the same spec: bodies
/// (transform, sweep, velocities, accumulated force and torque, sleep time, flags), the
/// broad-phase (its dynamic tree node for node, proxy ids, the move buffer), the joints (their
/// accumulated impulses and limit states) and the contacts (manifolds with their warm-start
/// impulses, flags, TOI counters) in the same list orders, and the world's step bookkeeping
/// (inverse previous dt, flags). Box2D 2.3's b2World cannot be copied by itself (it owns
/// allocators and pointer graphs); this class has friend access to the members it copies
/// (gprl patch 2).
class b2Snapshot {
public:
    static void copy(const GprlLunar& src, GprlLunar& dst) {
        const b2World& ws = src.world;
        b2World& wd = dst.world;
        b2Assert(wd.m_contactManager.m_contactList == NULL);
        b2Assert(ws.m_bodyCount == wd.m_bodyCount && ws.m_jointCount == wd.m_jointCount);

        // World bookkeeping.
        wd.m_flags = ws.m_flags;
        wd.m_gravity = ws.m_gravity;
        wd.m_allowSleep = ws.m_allowSleep;
        wd.m_inv_dt0 = ws.m_inv_dt0;
        wd.m_warmStarting = ws.m_warmStarting;
        wd.m_continuousPhysics = ws.m_continuousPhysics;
        wd.m_subStepping = ws.m_subStepping;
        wd.m_stepComplete = ws.m_stepComplete;

        // Bodies and fixtures, in list order (the same creation order on both sides).
        std::vector<std::pair<const b2Fixture*, b2Fixture*>> fixtures;
        const b2Body* bs = ws.m_bodyList;
        b2Body* bd = wd.m_bodyList;
        for (; bs && bd; bs = bs->m_next, bd = bd->m_next) {
            bd->m_type = bs->m_type;
            bd->m_flags = bs->m_flags;
            bd->m_islandIndex = bs->m_islandIndex;
            bd->m_xf = bs->m_xf;
            bd->m_sweep = bs->m_sweep;
            bd->m_linearVelocity = bs->m_linearVelocity;
            bd->m_angularVelocity = bs->m_angularVelocity;
            bd->m_force = bs->m_force;
            bd->m_torque = bs->m_torque;
            bd->m_mass = bs->m_mass;
            bd->m_invMass = bs->m_invMass;
            bd->m_I = bs->m_I;
            bd->m_invI = bs->m_invI;
            bd->m_linearDamping = bs->m_linearDamping;
            bd->m_angularDamping = bs->m_angularDamping;
            bd->m_gravityScale = bs->m_gravityScale;
            bd->m_sleepTime = bs->m_sleepTime;
            b2Assert(bs->m_fixtureCount == bd->m_fixtureCount);
            const b2Fixture* fs = bs->m_fixtureList;
            b2Fixture* fd = bd->m_fixtureList;
            for (; fs && fd; fs = fs->m_next, fd = fd->m_next) {
                b2Assert(fs->m_proxyCount == fd->m_proxyCount);
                fd->m_density = fs->m_density;
                fd->m_friction = fs->m_friction;
                fd->m_restitution = fs->m_restitution;
                fd->m_filter = fs->m_filter;
                fd->m_isSensor = fs->m_isSensor;
                for (int32 i = 0; i < fs->m_proxyCount; ++i) {
                    fd->m_proxies[i].aabb = fs->m_proxies[i].aabb;
                    fd->m_proxies[i].childIndex = fs->m_proxies[i].childIndex;
                    fd->m_proxies[i].proxyId = fs->m_proxies[i].proxyId;
                }
                fixtures.emplace_back(fs, fd);
            }
        }

        copy_broad_phase(ws.m_contactManager.m_broadPhase, wd.m_contactManager.m_broadPhase,
                         fixtures);

        // Joints (both revolute), in list order.
        const b2Joint* js = ws.m_jointList;
        b2Joint* jd = wd.m_jointList;
        for (; js && jd; js = js->m_next, jd = jd->m_next) {
            b2Assert(js->m_type == e_revoluteJoint && jd->m_type == e_revoluteJoint);
            const b2RevoluteJoint* rs = static_cast<const b2RevoluteJoint*>(js);
            b2RevoluteJoint* rd = static_cast<b2RevoluteJoint*>(jd);
            rd->m_index = rs->m_index;
            rd->m_islandFlag = rs->m_islandFlag;
            rd->m_localAnchorA = rs->m_localAnchorA;
            rd->m_localAnchorB = rs->m_localAnchorB;
            rd->m_impulse = rs->m_impulse;
            rd->m_motorImpulse = rs->m_motorImpulse;
            rd->m_enableMotor = rs->m_enableMotor;
            rd->m_maxMotorTorque = rs->m_maxMotorTorque;
            rd->m_motorSpeed = rs->m_motorSpeed;
            rd->m_enableLimit = rs->m_enableLimit;
            rd->m_referenceAngle = rs->m_referenceAngle;
            rd->m_lowerAngle = rs->m_lowerAngle;
            rd->m_upperAngle = rs->m_upperAngle;
            rd->m_indexA = rs->m_indexA;
            rd->m_indexB = rs->m_indexB;
            rd->m_rA = rs->m_rA;
            rd->m_rB = rs->m_rB;
            rd->m_localCenterA = rs->m_localCenterA;
            rd->m_localCenterB = rs->m_localCenterB;
            rd->m_invMassA = rs->m_invMassA;
            rd->m_invMassB = rs->m_invMassB;
            rd->m_invIA = rs->m_invIA;
            rd->m_invIB = rs->m_invIB;
            rd->m_mass = rs->m_mass;
            rd->m_motorMass = rs->m_motorMass;
            rd->m_limitState = rs->m_limitState;
        }

        copy_contacts(ws, wd, fixtures);

        dst.detector.game_over = src.detector.game_over;
        dst.detector.ground_contact[0] = src.detector.ground_contact[0];
        dst.detector.ground_contact[1] = src.detector.ground_contact[1];
    }

private:
    static b2Fixture* map(const std::vector<std::pair<const b2Fixture*, b2Fixture*>>& fixtures,
                          const b2Fixture* f) {
        for (const auto& p : fixtures) {
            if (p.first == f) {
                return p.second;
            }
        }
        b2Assert(false);
        return NULL;
    }

    static void copy_broad_phase(const b2BroadPhase& s, b2BroadPhase& d,
                                 const std::vector<std::pair<const b2Fixture*, b2Fixture*>>& fixtures) {
        // The dynamic tree, node for node (its shape decides nothing but query order, which the
        // pair sort removes, yet proxy ids and the free list must match for later insertions).
        const b2DynamicTree& ts = s.m_tree;
        b2DynamicTree& td = d.m_tree;
        b2Free(td.m_nodes);
        td.m_nodes = (b2TreeNode*)b2Alloc(ts.m_nodeCapacity * sizeof(b2TreeNode));
        std::memcpy(td.m_nodes, ts.m_nodes, ts.m_nodeCapacity * sizeof(b2TreeNode));
        td.m_root = ts.m_root;
        td.m_nodeCount = ts.m_nodeCount;
        td.m_nodeCapacity = ts.m_nodeCapacity;
        td.m_freeList = ts.m_freeList;
        td.m_path = ts.m_path;
        td.m_insertionCount = ts.m_insertionCount;
        // Leaves point at their fixture proxies: point them at the copy's.
        for (int32 i = 0; i < td.m_nodeCapacity; ++i) {
            td.m_nodes[i].userData = NULL;
        }
        for (const auto& p : fixtures) {
            for (int32 i = 0; i < p.first->m_proxyCount; ++i) {
                int32 id = p.first->m_proxies[i].proxyId;
                b2Assert(ts.m_nodes[id].userData == &p.first->m_proxies[i]);
                td.m_nodes[id].userData = &p.second->m_proxies[i];
            }
        }
        d.m_proxyCount = s.m_proxyCount;
        if (d.m_moveCapacity < s.m_moveCount) {
            b2Free(d.m_moveBuffer);
            d.m_moveCapacity = s.m_moveCapacity;
            d.m_moveBuffer = (int32*)b2Alloc(d.m_moveCapacity * sizeof(int32));
        }
        std::memcpy(d.m_moveBuffer, s.m_moveBuffer, s.m_moveCount * sizeof(int32));
        d.m_moveCount = s.m_moveCount;
        d.m_pairCount = 0;
    }

    static void copy_contacts(const b2World& ws, b2World& wd,
                              const std::vector<std::pair<const b2Fixture*, b2Fixture*>>& fixtures) {
        b2ContactManager& cm = wd.m_contactManager;
        std::vector<std::pair<const b2Contact*, b2Contact*>> contacts;
        for (const b2Contact* cs = ws.m_contactManager.m_contactList; cs; cs = cs->m_next) {
            b2Fixture* fa = map(fixtures, cs->m_fixtureA);
            b2Fixture* fb = map(fixtures, cs->m_fixtureB);
            b2Contact* c = b2Contact::Create(fa, cs->m_indexA, fb, cs->m_indexB, cm.m_allocator);
            b2Assert(c != NULL && c->m_fixtureA == fa && c->m_fixtureB == fb);
            c->m_flags = cs->m_flags;
            c->m_manifold = cs->m_manifold;
            c->m_toiCount = cs->m_toiCount;
            c->m_toi = cs->m_toi;
            c->m_friction = cs->m_friction;
            c->m_restitution = cs->m_restitution;
            c->m_tangentSpeed = cs->m_tangentSpeed;
            c->m_nodeA.contact = c;
            c->m_nodeA.other = fb->m_body;
            c->m_nodeB.contact = c;
            c->m_nodeB.other = fa->m_body;
            contacts.emplace_back(cs, c);
        }
        // The world's contact list in the source's order.
        b2Contact* prev = NULL;
        for (auto& p : contacts) {
            p.second->m_prev = prev;
            p.second->m_next = NULL;
            if (prev) {
                prev->m_next = p.second;
            } else {
                cm.m_contactList = p.second;
            }
            prev = p.second;
        }
        cm.m_contactCount = ws.m_contactManager.m_contactCount;
        // Each body's contact edges in the source's order.
        const b2Body* bs = ws.m_bodyList;
        b2Body* bd = wd.m_bodyList;
        for (; bs && bd; bs = bs->m_next, bd = bd->m_next) {
            bd->m_contactList = NULL;
            b2ContactEdge* last = NULL;
            for (const b2ContactEdge* es = bs->m_contactList; es; es = es->next) {
                b2Contact* c = NULL;
                for (auto& p : contacts) {
                    if (p.first == es->contact) {
                        c = p.second;
                        break;
                    }
                }
                b2Assert(c != NULL);
                b2ContactEdge* ed = (es == &es->contact->m_nodeA) ? &c->m_nodeA : &c->m_nodeB;
                ed->prev = last;
                ed->next = NULL;
                if (last) {
                    last->next = ed;
                } else {
                    bd->m_contactList = ed;
                }
                last = ed;
            }
        }
    }
};

extern "C" {

/// A new world built from `spec` (Gymnasium's reset up to its no-op step). Never null.
GprlLunar* gprl_lunar_new(const GprlLunarSpec* spec) noexcept {
    init_once();
    GprlLunar* L = new GprlLunar(*spec);
    build(L);
    return L;
}

/// A complete, independent copy of `src` (solver state included).
GprlLunar* gprl_lunar_clone(const GprlLunar* src) noexcept {
    GprlLunar* L = new GprlLunar(src->spec);
    build(L);
    b2Snapshot::copy(*src, *L);
    return L;
}

void gprl_lunar_free(GprlLunar* L) noexcept { delete L; }

/// `lander.ApplyForceToCenter((fx, fy), True)`.
void gprl_lunar_apply_force_to_center(GprlLunar* L, double fx, double fy) noexcept {
    const double f[2] = {fx, fy};
    L->lander->ApplyForceToCenter(vec(f), true);
}

/// `lander.ApplyTorque(torque, True)`.
void gprl_lunar_apply_torque(GprlLunar* L, double torque) noexcept {
    L->lander->ApplyTorque(static_cast<float32>(torque), true);
}

/// `lander.ApplyLinearImpulse((ix, iy), (px, py), True)`.
void gprl_lunar_apply_linear_impulse(GprlLunar* L, double ix, double iy, double px,
                                     double py) noexcept {
    const double i[2] = {ix, iy};
    const double p[2] = {px, py};
    L->lander->ApplyLinearImpulse(vec(i), vec(p), true);
}

/// `world.Step(dt, velocity_iterations, position_iterations)`.
void gprl_lunar_step(GprlLunar* L, double dt, int32_t velocity_iterations,
                     int32_t position_iterations) noexcept {
    L->world.Step(static_cast<float32>(dt), velocity_iterations, position_iterations);
}

/// The three bodies' states and the contact / sleep flags.
void gprl_lunar_state(const GprlLunar* L, GprlLunarState* out) noexcept {
    const b2Body* bodies[3] = {L->lander, L->legs[0], L->legs[1]};
    for (int k = 0; k < 3; ++k) {
        const b2Body* b = bodies[k];
        const b2Vec2& p = b->GetPosition();
        const b2Vec2& v = b->GetLinearVelocity();
        out->bodies[k][0] = p.x;
        out->bodies[k][1] = p.y;
        out->bodies[k][2] = b->GetAngle();
        out->bodies[k][3] = v.x;
        out->bodies[k][4] = v.y;
        out->bodies[k][5] = b->GetAngularVelocity();
    }
    out->game_over = L->detector.game_over ? 1 : 0;
    out->legs[0] = L->detector.ground_contact[0] ? 1 : 0;
    out->legs[1] = L->detector.ground_contact[1] ? 1 : 0;
    out->lander_awake = L->lander->IsAwake() ? 1 : 0;
}

/// Per body (lander, leg 0, leg 1), as pybox2d's property setters do it: `position` /
/// `angle` (SetTransform), `linearVelocity`, `angularVelocity`, `awake = True`.
void gprl_lunar_set_bodies(GprlLunar* L, const double bodies[3][6]) noexcept {
    b2Body* bs[3] = {L->lander, L->legs[0], L->legs[1]};
    for (int k = 0; k < 3; ++k) {
        const double* s = bodies[k];
        const double p[2] = {s[0], s[1]};
        const double v[2] = {s[3], s[4]};
        bs[k]->SetTransform(vec(p), static_cast<float32>(s[2]));
        bs[k]->SetLinearVelocity(vec(v));
        bs[k]->SetAngularVelocity(static_cast<float32>(s[5]));
        bs[k]->SetAwake(true);
    }
}

/// Box2D's version triple (2.3.0 for pybox2d 2.3.10's source).
void gprl_lunar_box2d_version(int32_t out[3]) noexcept {
    out[0] = b2_version.major;
    out[1] = b2_version.minor;
    out[2] = b2_version.revision;
}

}  // extern "C"
