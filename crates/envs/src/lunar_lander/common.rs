//! What both physics engines share: body states, contact flags, Gymnasium's terrain smoothing.

use super::consts::*;

/// What Gymnasium's `ContactDetector` records.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct Contacts {
    /// The lander body touched the moon.
    pub game_over: bool,
    /// `legs[i].ground_contact`.
    pub legs: [bool; 2],
}

/// Position, angle and velocities of one body (world units, body origin).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct BodyState {
    pub x: f64,
    pub y: f64,
    pub angle: f64,
    pub vx: f64,
    pub vy: f64,
    pub omega: f64,
}

/// Gymnasium's terrain: 3-point smoothing of the drawn heights with the helipad chunks flattened.
/// `height[-1]` in the `i = 0` term wraps to the last height, as in Python.
pub(crate) fn smooth_terrain(raw: &[f64; CHUNKS + 1]) -> Vec<[f64; 2]> {
    let mut h = *raw;
    h[(CHUNKS / 2 - 2)..=(CHUNKS / 2 + 2)].fill(HELIPAD_Y);
    (0..CHUNKS)
        .map(|i| {
            let prev = if i == 0 { h[CHUNKS] } else { h[i - 1] };
            let x = W / (CHUNKS as f64 - 1.0) * i as f64;
            [x, 0.33 * (prev + h[i] + h[i + 1])]
        })
        .collect()
}
