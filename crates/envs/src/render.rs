//! Drawing helpers shared by every environment's [`Env::render`](crate::Env::render), and a GIF
//! writer for episodes.
//!
//! Gymnasium's pygame renderers draw in pixel coordinates with the y axis pointing *up* and then
//! flip the surface vertically (`pygame.transform.flip(surf, False, True)`). [`Canvas`] takes the
//! same y-up pixel coordinates, so the Gymnasium drawing code ports line by line:
//!
//! ```
//! use gprl_envs::render::{rotate, Canvas, Rgb};
//! let mut c = Canvas::new(600, 400, Rgb(255, 255, 255))?;
//! // A 50 x 30 black box whose centre is 100 px above the bottom edge.
//! let cart = [(-25.0, -15.0), (-25.0, 15.0), (25.0, 15.0), (25.0, -15.0)];
//! c.polygon(&rotate(&cart, 0.0, (300.0, 100.0)), Rgb(0, 0, 0));
//! c.circle(300.0, 100.0, 5.0, Rgb(129, 132, 203));
//! c.hline(100.0, Rgb(0, 0, 0));
//! let frame = c.into_frame();
//! assert_eq!((frame.width, frame.height), (600, 400));
//! // y-up: the pixel 100 px above the bottom edge, in the middle of the cart, is dark.
//! let i = ((400 - 1 - 100) * 600 + 310) * 3;
//! assert!(frame.rgb[i] < 64);
//! # Ok::<(), gprl_envs::EnvError>(())
//! ```

use std::path::Path;

use tiny_skia::{FillRule, Paint, PathBuilder, Pixmap, Stroke, Transform};

use crate::core::Frame;
use crate::error::{EnvError, Result};

/// An opaque RGB colour (0-255 per channel), as Gymnasium's pygame colour tuples.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Rgb(pub u8, pub u8, pub u8);

/// An anti-aliased raster in y-up pixel coordinates (origin at the bottom-left corner).
pub struct Canvas {
    pixmap: Pixmap,
    height: f32,
}

impl Canvas {
    /// A `width x height` canvas filled with `background`; errors on a zero or huge size.
    pub fn new(width: u32, height: u32, background: Rgb) -> Result<Self> {
        if width == 0 || height == 0 || width > u16::MAX as u32 || height > u16::MAX as u32 {
            return Err(EnvError::InvalidOption {
                name: "canvas size",
                value: format!("{width}x{height}"),
                why: "width and height must be in 1..=65535".into(),
            });
        }
        let mut pixmap = Pixmap::new(width, height).ok_or_else(|| EnvError::InvalidOption {
            name: "canvas size",
            value: format!("{width}x{height}"),
            why: "could not allocate the pixmap".into(),
        })?;
        pixmap.fill(tiny_skia::Color::from_rgba8(
            background.0,
            background.1,
            background.2,
            255,
        ));
        Ok(Self {
            pixmap,
            height: height as f32,
        })
    }

    /// Width in pixels.
    pub fn width(&self) -> u32 {
        self.pixmap.width()
    }

    /// Height in pixels.
    pub fn height(&self) -> u32 {
        self.pixmap.height()
    }

    fn paint(color: Rgb) -> Paint<'static> {
        let mut paint = Paint::default();
        paint.set_color_rgba8(color.0, color.1, color.2, 255);
        paint.anti_alias = true;
        paint
    }

    fn flip(&self, x: f64, y: f64) -> (f32, f32) {
        (x as f32, self.height - y as f32)
    }

    /// Fill a polygon (pygame `gfxdraw.filled_polygon` + `aapolygon`). Fewer than 3 points, or
    /// non-finite points, draw nothing.
    pub fn polygon(&mut self, points: &[(f64, f64)], color: Rgb) {
        if points.len() < 3 || points.iter().any(|p| !p.0.is_finite() || !p.1.is_finite()) {
            return;
        }
        let mut pb = PathBuilder::new();
        let (x0, y0) = self.flip(points[0].0, points[0].1);
        pb.move_to(x0, y0);
        for p in &points[1..] {
            let (x, y) = self.flip(p.0, p.1);
            pb.line_to(x, y);
        }
        pb.close();
        if let Some(path) = pb.finish() {
            self.pixmap.fill_path(
                &path,
                &Self::paint(color),
                FillRule::Winding,
                Transform::identity(),
                None,
            );
        }
    }

    /// Fill a disc of radius `r` centred at `(cx, cy)` (pygame `gfxdraw.filled_circle`).
    pub fn circle(&mut self, cx: f64, cy: f64, r: f64, color: Rgb) {
        if !(cx.is_finite() && cy.is_finite() && r.is_finite() && r > 0.0) {
            return;
        }
        let (x, y) = self.flip(cx, cy);
        if let Some(path) = PathBuilder::from_circle(x, y, r as f32) {
            self.pixmap.fill_path(
                &path,
                &Self::paint(color),
                FillRule::Winding,
                Transform::identity(),
                None,
            );
        }
    }

    /// An open polyline of the given stroke width (pygame `draw.aalines` / `draw.line`).
    pub fn polyline(&mut self, points: &[(f64, f64)], width: f64, color: Rgb) {
        if points.len() < 2 || points.iter().any(|p| !p.0.is_finite() || !p.1.is_finite()) {
            return;
        }
        let mut pb = PathBuilder::new();
        let (x0, y0) = self.flip(points[0].0, points[0].1);
        pb.move_to(x0, y0);
        for p in &points[1..] {
            let (x, y) = self.flip(p.0, p.1);
            pb.line_to(x, y);
        }
        if let Some(path) = pb.finish() {
            let stroke = Stroke {
                width: width.max(0.1) as f32,
                ..Stroke::default()
            };
            self.pixmap.stroke_path(
                &path,
                &Self::paint(color),
                &stroke,
                Transform::identity(),
                None,
            );
        }
    }

    /// A line segment from `a` to `b`, 1 px wide.
    pub fn line(&mut self, a: (f64, f64), b: (f64, f64), color: Rgb) {
        self.polyline(&[a, b], 1.0, color);
    }

    /// A horizontal line across the whole canvas at height `y` (pygame `gfxdraw.hline`).
    pub fn hline(&mut self, y: f64, color: Rgb) {
        let w = self.width() as f64;
        self.line((0.0, y), (w, y), color);
    }

    /// A vertical line at `x` from `y0` to `y1` (pygame `gfxdraw.vline`).
    pub fn vline(&mut self, x: f64, y0: f64, y1: f64, color: Rgb) {
        self.line((x, y0), (x, y1), color);
    }

    /// The RGB frame (alpha dropped; every pixel is opaque).
    pub fn into_frame(self) -> Frame {
        let (width, height) = (self.pixmap.width(), self.pixmap.height());
        let data = self.pixmap.data();
        let mut rgb = Vec::with_capacity((width * height * 3) as usize);
        for px in data.chunks_exact(4) {
            rgb.extend_from_slice(&px[..3]);
        }
        Frame { width, height, rgb }
    }
}

/// Rotate each point by `angle` radians counter-clockwise (pygame `Vector2.rotate_rad` in y-up
/// coordinates) and then translate by `offset`.
pub fn rotate(points: &[(f64, f64)], angle: f64, offset: (f64, f64)) -> Vec<(f64, f64)> {
    let (s, c) = angle.sin_cos();
    points
        .iter()
        .map(|&(x, y)| (x * c - y * s + offset.0, x * s + y * c + offset.1))
        .collect()
}

/// Write `frames` as a looping GIF animation at `fps` frames per second.
///
/// Each frame gets its own palette: the exact colours when a frame has at most 256 of them
/// (typical for these flat drawings), otherwise a NeuQuant quantisation
/// (`gif::Frame::from_rgb_speed`). GIF delays are in centiseconds, so `fps` is rounded to the
/// nearest representable delay. Errors: no frames, frames of different sizes, a bad `fps`, or I/O.
pub fn write_gif(path: impl AsRef<Path>, frames: &[Frame], fps: f64) -> Result<()> {
    let path = path.as_ref();
    let first = frames.first().ok_or(EnvError::InvalidOption {
        name: "frames",
        value: "0".into(),
        why: "a GIF needs at least one frame".into(),
    })?;
    if !(fps.is_finite() && fps > 0.0) {
        return Err(EnvError::InvalidOption {
            name: "fps",
            value: fps.to_string(),
            why: "must be positive".into(),
        });
    }
    let (w, h) = (first.width, first.height);
    if w == 0 || h == 0 || w > u16::MAX as u32 || h > u16::MAX as u32 {
        return Err(EnvError::InvalidOption {
            name: "frame size",
            value: format!("{w}x{h}"),
            why: "GIF frames must be 1..=65535 pixels a side".into(),
        });
    }
    for f in frames {
        if f.width != w || f.height != h || f.rgb.len() != (w * h * 3) as usize {
            return Err(EnvError::ShapeMismatch {
                what: "GIF frame bytes",
                expected: (w * h * 3) as usize,
                got: f.rgb.len(),
            });
        }
    }
    let io = |e: std::io::Error| EnvError::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    };
    let enc = |e: gif::EncodingError| EnvError::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    };
    let file = std::fs::File::create(path).map_err(io)?;
    let mut encoder =
        gif::Encoder::new(std::io::BufWriter::new(file), w as u16, h as u16, &[]).map_err(enc)?;
    encoder.set_repeat(gif::Repeat::Infinite).map_err(enc)?;
    let delay = (100.0 / fps).round().clamp(1.0, u16::MAX as f64) as u16;
    for f in frames {
        let mut frame = exact_palette_frame(f)
            .unwrap_or_else(|| gif::Frame::from_rgb_speed(w as u16, h as u16, &f.rgb, 10));
        frame.delay = delay;
        encoder.write_frame(&frame).map_err(enc)?;
    }
    Ok(())
}

/// A GIF file written frame by frame (so long episodes need not be held in memory).
pub struct GifWriter {
    encoder: gif::Encoder<std::io::BufWriter<std::fs::File>>,
    path: String,
    width: u32,
    height: u32,
    delay: u16,
    frames: usize,
}

impl GifWriter {
    /// Create `path` for `width x height` frames at `fps` frames per second (looping).
    pub fn create(path: impl AsRef<Path>, width: u32, height: u32, fps: f64) -> Result<Self> {
        let p = path.as_ref().display().to_string();
        if !(fps.is_finite() && fps > 0.0) {
            return Err(EnvError::InvalidOption {
                name: "fps",
                value: fps.to_string(),
                why: "must be positive".into(),
            });
        }
        if width == 0 || height == 0 || width > u16::MAX as u32 || height > u16::MAX as u32 {
            return Err(EnvError::InvalidOption {
                name: "frame size",
                value: format!("{width}x{height}"),
                why: "GIF frames must be 1..=65535 pixels a side".into(),
            });
        }
        let file = std::fs::File::create(path.as_ref()).map_err(|e| EnvError::Io {
            path: p.clone(),
            message: e.to_string(),
        })?;
        let mut encoder = gif::Encoder::new(
            std::io::BufWriter::new(file),
            width as u16,
            height as u16,
            &[],
        )
        .map_err(|e| EnvError::Io {
            path: p.clone(),
            message: e.to_string(),
        })?;
        encoder
            .set_repeat(gif::Repeat::Infinite)
            .map_err(|e| EnvError::Io {
                path: p.clone(),
                message: e.to_string(),
            })?;
        let delay = (100.0 / fps).round().clamp(1.0, u16::MAX as f64) as u16;
        Ok(Self {
            encoder,
            path: p,
            width,
            height,
            delay,
            frames: 0,
        })
    }

    /// Append a frame; errors if its size differs from the file's.
    pub fn push(&mut self, f: &Frame) -> Result<()> {
        if f.width != self.width
            || f.height != self.height
            || f.rgb.len() != (self.width * self.height * 3) as usize
        {
            return Err(EnvError::ShapeMismatch {
                what: "GIF frame bytes",
                expected: (self.width * self.height * 3) as usize,
                got: f.rgb.len(),
            });
        }
        let mut frame = exact_palette_frame(f).unwrap_or_else(|| {
            gif::Frame::from_rgb_speed(f.width as u16, f.height as u16, &f.rgb, 10)
        });
        frame.delay = self.delay;
        self.encoder.write_frame(&frame).map_err(|e| EnvError::Io {
            path: self.path.clone(),
            message: e.to_string(),
        })?;
        self.frames += 1;
        Ok(())
    }

    /// Frames written so far.
    pub fn frames(&self) -> usize {
        self.frames
    }

    /// Flush and close the file.
    pub fn finish(self) -> Result<()> {
        let path = self.path.clone();
        let mut w = self.encoder.into_inner().map_err(|e| EnvError::Io {
            path: path.clone(),
            message: e.to_string(),
        })?;
        use std::io::Write;
        w.flush().map_err(|e| EnvError::Io {
            path,
            message: e.to_string(),
        })
    }
}

/// A GIF frame with the frame's own colours as its palette, if it has at most 256 of them.
fn exact_palette_frame(f: &Frame) -> Option<gif::Frame<'static>> {
    let mut palette: Vec<[u8; 3]> = Vec::new();
    let mut index = std::collections::HashMap::<[u8; 3], u8>::new();
    let mut pixels = Vec::with_capacity((f.width * f.height) as usize);
    let mut last: Option<([u8; 3], u8)> = None;
    for px in f.rgb.chunks_exact(3) {
        let c = [px[0], px[1], px[2]];
        if let Some((lc, li)) = last {
            if lc == c {
                pixels.push(li);
                continue;
            }
        }
        let i = match index.get(&c) {
            Some(&i) => i,
            None => {
                if palette.len() == 256 {
                    return None;
                }
                let i = palette.len() as u8;
                palette.push(c);
                index.insert(c, i);
                i
            }
        };
        last = Some((c, i));
        pixels.push(i);
    }
    let flat: Vec<u8> = palette.iter().flatten().copied().collect();
    Some(gif::Frame::from_palette_pixels(
        f.width as u16,
        f.height as u16,
        pixels,
        flat,
        None,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotate_quarter_turn() {
        let p = rotate(&[(1.0, 0.0)], std::f64::consts::FRAC_PI_2, (10.0, 20.0));
        assert!((p[0].0 - 10.0).abs() < 1e-12 && (p[0].1 - 21.0).abs() < 1e-12);
    }

    #[test]
    fn gif_round_trip_size() {
        let mut frames = Vec::new();
        for k in 0..3 {
            let mut c = Canvas::new(60, 40, Rgb(255, 255, 255)).unwrap();
            c.circle(10.0 + 10.0 * k as f64, 20.0, 5.0, Rgb(200, 0, 0));
            frames.push(c.into_frame());
        }
        let dir = std::env::temp_dir().join(format!("gprl-envs-gif-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("t.gif");
        write_gif(&path, &frames, 30.0).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        assert_eq!(&bytes[..6], b"GIF89a");
        assert_eq!(u16::from_le_bytes([bytes[6], bytes[7]]), 60);
        std::fs::remove_dir_all(&dir).ok();
        assert!(write_gif(dir.join("x.gif"), &[], 30.0).is_err());
    }

    #[test]
    fn bad_canvas_is_an_error() {
        assert!(Canvas::new(0, 10, Rgb(0, 0, 0)).is_err());
    }
}
