//! Constants of Gymnasium 1.x `gymnasium/envs/box2d/lunar_lander.py`.

/// Frames per second; one step is `1/FPS` s.
pub const FPS: f64 = 50.0;
/// Pixels per world unit.
pub const SCALE: f64 = 30.0;
/// Main engine power.
pub const MAIN_ENGINE_POWER: f64 = 13.0;
/// Side engine power.
pub const SIDE_ENGINE_POWER: f64 = 0.6;
/// Bound of the initial random force components.
pub const INITIAL_RANDOM: f64 = 1000.0;
/// Lander polygon in pixels.
pub const LANDER_POLY: [(f64, f64); 6] = [
    (-14.0, 17.0),
    (-17.0, 0.0),
    (-17.0, -10.0),
    (17.0, -10.0),
    (17.0, 0.0),
    (14.0, 17.0),
];
/// Leg offset (pixels).
pub const LEG_AWAY: f64 = 20.0;
/// Leg drop (pixels).
pub const LEG_DOWN: f64 = 18.0;
/// Leg half-width (pixels).
pub const LEG_W: f64 = 2.0;
/// Leg half-height (pixels).
pub const LEG_H: f64 = 8.0;
/// Leg joint motor torque.
pub const LEG_SPRING_TORQUE: f64 = 40.0;
/// Side engine height (pixels).
pub const SIDE_ENGINE_HEIGHT: f64 = 14.0;
/// Side engine offset (pixels).
pub const SIDE_ENGINE_AWAY: f64 = 12.0;
/// Main engine y location on the body (pixels).
pub const MAIN_ENGINE_Y_LOCATION: f64 = 4.0;
/// Viewport width (pixels).
pub const VIEWPORT_W: f64 = 600.0;
/// Viewport height (pixels).
pub const VIEWPORT_H: f64 = 400.0;
/// Number of terrain chunks; `CHUNKS + 1` heights are drawn.
pub const CHUNKS: usize = 11;
/// World width.
pub const W: f64 = VIEWPORT_W / SCALE;
/// World height.
pub const H: f64 = VIEWPORT_H / SCALE;
/// Helipad height.
pub const HELIPAD_Y: f64 = H / 4.0;
/// Helipad left x (`chunk_x[CHUNKS/2 - 1]`).
pub const HELIPAD_X1: f64 = W / (CHUNKS as f64 - 1.0) * (CHUNKS / 2 - 1) as f64;
/// Helipad right x (`chunk_x[CHUNKS/2 + 1]`).
pub const HELIPAD_X2: f64 = W / (CHUNKS as f64 - 1.0) * (CHUNKS / 2 + 1) as f64;
/// Lander start x.
pub const INITIAL_X: f64 = VIEWPORT_W / SCALE / 2.0;
/// Lander start y.
pub const INITIAL_Y: f64 = VIEWPORT_H / SCALE;
