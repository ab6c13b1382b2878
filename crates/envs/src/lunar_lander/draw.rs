//! Drawing a LunarLander frame (600×400) as Gymnasium's `render()` does, with the crate's
//! [`Canvas`]: white background, black sky polygons above the terrain, the lander and legs filled
//! (128, 102, 230) with a (77, 77, 128) outline, two white flag poles with yellow flags at the
//! helipad. Engine particles are not drawn (cosmetic; Gymnasium only makes them when rendering).

use super::common::BodyState;
use super::consts::*;
use crate::core::Frame;
use crate::render::{rotate, Canvas, Rgb};

const FILL: Rgb = Rgb(128, 102, 230);
const EDGE: Rgb = Rgb(77, 77, 128);

fn outline(c: &mut Canvas, pts: &[(f64, f64)], color: Rgb) {
    let mut closed = pts.to_vec();
    if let Some(&p) = pts.first() {
        closed.push(p);
    }
    c.polyline(&closed, 1.0, color);
}

fn body(c: &mut Canvas, b: &BodyState, local_px: &[(f64, f64)]) {
    let pts = rotate(local_px, b.angle, (b.x * SCALE, b.y * SCALE));
    c.polygon(&pts, FILL);
    outline(c, &pts, EDGE);
}

/// Draw terrain, lander, legs and flags; `bodies` is `None` before the first reset.
pub(crate) fn frame(terrain: &[[f64; 2]], bodies: Option<(BodyState, [BodyState; 2])>) -> Frame {
    let (w, h) = (VIEWPORT_W as u32, VIEWPORT_H as u32);
    let Ok(mut c) = Canvas::new(w, h, Rgb(255, 255, 255)) else {
        return Frame {
            width: w,
            height: h,
            rgb: vec![255; (w * h * 3) as usize],
        };
    };
    for seg in terrain.windows(2) {
        let (p1, p2) = (seg[0], seg[1]);
        let sky = [(p1[0], p1[1]), (p2[0], p2[1]), (p2[0], H), (p1[0], H)];
        let px: Vec<(f64, f64)> = sky.iter().map(|&(x, y)| (x * SCALE, y * SCALE)).collect();
        c.polygon(&px, Rgb(0, 0, 0));
        outline(&mut c, &px, Rgb(0, 0, 0));
    }
    if let Some((lander, legs)) = bodies {
        body(&mut c, &lander, &LANDER_POLY);
        let leg_box = [
            (-LEG_W, -LEG_H),
            (LEG_W, -LEG_H),
            (LEG_W, LEG_H),
            (-LEG_W, LEG_H),
        ];
        for leg in &legs {
            body(&mut c, leg, &leg_box);
        }
    }
    for x in [HELIPAD_X1, HELIPAD_X2] {
        let x = x * SCALE;
        let y1 = HELIPAD_Y * SCALE;
        let y2 = y1 + 50.0;
        c.line((x, y1), (x, y2), Rgb(255, 255, 255));
        c.polygon(
            &[(x, y2), (x, y2 - 10.0), (x + 25.0, y2 - 5.0)],
            Rgb(204, 204, 0),
        );
    }
    c.into_frame()
}
