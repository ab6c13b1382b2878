//! Small, dependency-light charts for gprl reports: line and scatter series with optional
//! uncertainty bands, written as PNG or SVG (chosen by the file extension), on plotters.
//!
//! # Tour
//! - [`Series`]: one named curve, drawn as a line ([`Series::line`]), dots ([`Series::points`])
//!   or a step line ([`Series::step`]), optionally with a shaded `[lo, hi]` band
//!   ([`Series::band`], e.g. a GP's mean ± 2σ or the spread of returns over seeds).
//! - [`Chart`]: title, axis labels and series, built with [`Chart::new`] / [`Chart::with`];
//!   [`Chart::y_range`] fixes the y axis, [`Chart::legend`] places the legend ([`Legend`]).
//!   Colours come from matplotlib's tab10 palette in series order.
//! - [`Chart::save`]: writes `.png` (bitmap) or `.svg`; anything else is
//!   [`PlotError::Format`]. Series of mismatched lengths, or a chart without finite data, are
//!   [`PlotError::BadSeries`]; non-finite points are skipped.
//!
//! The font (DejaVu Sans, see `assets/DejaVuSans-LICENSE.txt`) is embedded in the binary, so no
//! system fonts are needed.
//!
//! # Example
//! A sine curve with a band, written to a temporary directory as PNG and SVG:
//! ```
//! use gprl_plot::{Chart, Series};
//! let x: Vec<f64> = (0..50).map(|i| i as f64 / 10.0).collect();
//! let y: Vec<f64> = x.iter().map(|v| v.sin()).collect();
//! let lo: Vec<f64> = y.iter().map(|v| v - 0.2).collect();
//! let hi: Vec<f64> = y.iter().map(|v| v + 0.2).collect();
//! let chart = Chart::new("sine", "x", "y")
//!     .with(Series::line("mean", x.clone(), y).band(lo, hi));
//! let dir = std::env::temp_dir().join("gprl_plot_doctest");
//! std::fs::create_dir_all(&dir)?;
//! chart.save(&dir.join("sine.png"))?;
//! chart.save(&dir.join("sine.svg"))?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

#![warn(missing_docs)]

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

static FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");
const FAMILY: &str = "sans-serif";

/// Errors while drawing or writing a chart.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// The extension is neither `.png` nor `.svg`.
    #[error("unsupported plot format for {path}: use .png or .svg")]
    Format {
        /// The path given to [`Chart::save`].
        path: String,
    },
    /// Series with mismatched lengths, or no finite data at all.
    #[error("bad series '{name}': {why}")]
    BadSeries {
        /// The series' name (the chart's title when no series has finite data).
        name: String,
        /// What is wrong.
        why: String,
    },
    /// The drawing backend failed (I/O, font).
    #[error("drawing {path} failed: {why}")]
    Draw {
        /// The output file.
        path: String,
        /// The backend's error message.
        why: String,
    },
}

/// Result alias.
pub type Result<T> = std::result::Result<T, PlotError>;

/// How a series is drawn.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Mark {
    /// Connected line.
    Line,
    /// Dots.
    Points,
    /// Horizontal step line (for discrete time series).
    Step,
}

/// One named series, optionally with a shaded band `[lo, hi]`.
#[derive(Clone, Debug)]
pub struct Series {
    /// Legend label.
    pub name: String,
    /// X values.
    pub x: Vec<f64>,
    /// Y values (same length as `x`).
    pub y: Vec<f64>,
    /// Optional shaded band (lower, upper), same length as `x`.
    pub band: Option<(Vec<f64>, Vec<f64>)>,
    /// Drawing style.
    pub mark: Mark,
}

impl Series {
    /// A line series.
    pub fn line(name: impl Into<String>, x: Vec<f64>, y: Vec<f64>) -> Self {
        Self {
            name: name.into(),
            x,
            y,
            band: None,
            mark: Mark::Line,
        }
    }
    /// A scatter series.
    pub fn points(name: impl Into<String>, x: Vec<f64>, y: Vec<f64>) -> Self {
        Self {
            name: name.into(),
            x,
            y,
            band: None,
            mark: Mark::Points,
        }
    }
    /// A step series.
    pub fn step(name: impl Into<String>, x: Vec<f64>, y: Vec<f64>) -> Self {
        Self {
            name: name.into(),
            x,
            y,
            band: None,
            mark: Mark::Step,
        }
    }
    /// Add a shaded band.
    pub fn band(mut self, lo: Vec<f64>, hi: Vec<f64>) -> Self {
        self.band = Some((lo, hi));
        self
    }
    fn check(&self) -> Result<()> {
        let n = self.x.len();
        let bad = |why: String| {
            Err(PlotError::BadSeries {
                name: self.name.clone(),
                why,
            })
        };
        if self.y.len() != n {
            return bad(format!("x has {n} values, y has {}", self.y.len()));
        }
        if let Some((lo, hi)) = &self.band {
            if lo.len() != n || hi.len() != n {
                return bad(format!(
                    "band lengths {} / {} differ from x ({n})",
                    lo.len(),
                    hi.len()
                ));
            }
        }
        Ok(())
    }
}

/// A chart: title, axis labels, series; PNG or SVG by extension.
#[derive(Clone, Debug)]
pub struct Chart {
    /// Title on top.
    pub title: String,
    /// X axis label.
    pub x_label: String,
    /// Y axis label.
    pub y_label: String,
    /// Series, drawn in order, colours from a fixed palette.
    pub series: Vec<Series>,
    /// Pixel size (width, height).
    pub size: (u32, u32),
    /// Fixed y range instead of the data range.
    pub y_range: Option<(f64, f64)>,
    /// Where the legend goes.
    pub legend: Legend,
}

/// Legend position.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Legend {
    /// Upper left corner (default).
    #[default]
    UpperLeft,
    /// Upper right corner.
    UpperRight,
    /// Lower left corner.
    LowerLeft,
    /// Lower right corner.
    LowerRight,
}

type Ranges = ((f64, f64), (f64, f64));

/// Palette (matplotlib's tab10).
const PALETTE: [(u8, u8, u8); 10] = [
    (31, 119, 180),
    (255, 127, 14),
    (44, 160, 44),
    (214, 39, 40),
    (148, 103, 189),
    (140, 86, 75),
    (227, 119, 194),
    (127, 127, 127),
    (188, 189, 34),
    (23, 190, 207),
];

fn register_font() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        // The embedded font is valid; a failure here would only lose text, never panic.
        let _ = plotters::style::register_font(FAMILY, FontStyle::Normal, FONT);
    });
}

impl Chart {
    /// A new empty chart.
    pub fn new(
        title: impl Into<String>,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
    ) -> Self {
        Self {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            series: Vec::new(),
            size: (900, 540),
            y_range: None,
            legend: Legend::UpperLeft,
        }
    }
    /// Place the legend.
    pub fn legend(mut self, at: Legend) -> Self {
        self.legend = at;
        self
    }
    /// Add a series.
    pub fn with(mut self, s: Series) -> Self {
        self.series.push(s);
        self
    }
    /// Fix the y range.
    pub fn y_range(mut self, lo: f64, hi: f64) -> Self {
        self.y_range = Some((lo, hi));
        self
    }

    fn ranges(&self) -> Result<Ranges> {
        let (mut x0, mut x1, mut y0, mut y1) = (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        );
        for s in &self.series {
            s.check()?;
            for (i, (&x, &y)) in s.x.iter().zip(&s.y).enumerate() {
                if x.is_finite() {
                    x0 = x0.min(x);
                    x1 = x1.max(x);
                }
                let mut ys = vec![y];
                if let Some((lo, hi)) = &s.band {
                    ys.push(lo[i]);
                    ys.push(hi[i]);
                }
                for v in ys.into_iter().filter(|v| v.is_finite()) {
                    y0 = y0.min(v);
                    y1 = y1.max(v);
                }
            }
        }
        if !(x0.is_finite() && y0.is_finite()) {
            return Err(PlotError::BadSeries {
                name: self.title.clone(),
                why: "no finite data".into(),
            });
        }
        if let Some(r) = self.y_range {
            (y0, y1) = r;
        }
        let pad = |a: f64, b: f64| {
            let d = if b > a {
                (b - a) * 0.05
            } else {
                a.abs().max(1.0) * 0.05
            };
            (a - d, b + d)
        };
        Ok((
            pad(x0, x1),
            if self.y_range.is_some() {
                (y0, y1)
            } else {
                pad(y0, y1)
            },
        ))
    }

    /// Write the chart; the format follows the extension (`.png` or `.svg`).
    pub fn save(&self, path: &Path) -> Result<()> {
        register_font();
        let ps = path.display().to_string();
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(|e| e.to_ascii_lowercase());
        let draw_err = |e: String| PlotError::Draw {
            path: ps.clone(),
            why: e,
        };
        let ranges = self.ranges()?;
        match ext.as_deref() {
            Some("png") => {
                let root = BitMapBackend::new(path, self.size).into_drawing_area();
                self.draw(&root, ranges).map_err(draw_err)?;
                root.present().map_err(|e| PlotError::Draw {
                    path: ps.clone(),
                    why: e.to_string(),
                })
            }
            Some("svg") => {
                let root = SVGBackend::new(path, self.size).into_drawing_area();
                self.draw(&root, ranges).map_err(draw_err)?;
                root.present().map_err(|e| PlotError::Draw {
                    path: ps.clone(),
                    why: e.to_string(),
                })
            }
            _ => Err(PlotError::Format { path: ps }),
        }
    }

    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        ranges: Ranges,
    ) -> std::result::Result<(), String>
    where
        DB::ErrorType: 'static,
    {
        let ((x0, x1), (y0, y1)) = ranges;
        let e = |err: DrawingAreaErrorKind<DB::ErrorType>| err.to_string();
        root.fill(&WHITE).map_err(e)?;
        let mut chart = ChartBuilder::on(root)
            .caption(&self.title, (FAMILY, 22))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(e)?;
        chart
            .configure_mesh()
            .x_desc(&self.x_label)
            .y_desc(&self.y_label)
            .label_style((FAMILY, 14))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(e)?;
        for (k, s) in self.series.iter().enumerate() {
            let (r, g, b) = PALETTE[k % PALETTE.len()];
            let colour = RGBColor(r, g, b);
            if let Some((lo, hi)) = &s.band {
                let mut poly: Vec<(f64, f64)> =
                    s.x.iter().copied().zip(hi.iter().copied()).collect();
                poly.extend(s.x.iter().copied().zip(lo.iter().copied()).rev());
                let poly: Vec<(f64, f64)> = poly
                    .into_iter()
                    .filter(|(a, b)| a.is_finite() && b.is_finite())
                    .collect();
                chart
                    .draw_series(std::iter::once(Polygon::new(
                        poly,
                        colour.mix(0.2).filled(),
                    )))
                    .map_err(e)?;
            }
            let pts: Vec<(f64, f64)> =
                s.x.iter()
                    .copied()
                    .zip(s.y.iter().copied())
                    .filter(|(a, b)| a.is_finite() && b.is_finite())
                    .collect();
            let anno = match s.mark {
                Mark::Line => chart
                    .draw_series(LineSeries::new(pts, colour.stroke_width(2)))
                    .map_err(e)?,
                Mark::Step => {
                    let mut st = Vec::with_capacity(pts.len() * 2);
                    for w in pts.windows(2) {
                        st.push(w[0]);
                        st.push((w[1].0, w[0].1));
                    }
                    if let Some(l) = pts.last() {
                        st.push(*l);
                    }
                    chart
                        .draw_series(LineSeries::new(st, colour.stroke_width(2)))
                        .map_err(e)?
                }
                Mark::Points => chart
                    .draw_series(pts.into_iter().map(|p| Circle::new(p, 2, colour.filled())))
                    .map_err(e)?,
            };
            anno.label(s.name.clone()).legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 18, y)], RGBColor(r, g, b).stroke_width(3))
            });
        }
        chart
            .configure_series_labels()
            .label_font((FAMILY, 14))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(match self.legend {
                Legend::UpperLeft => SeriesLabelPosition::UpperLeft,
                Legend::UpperRight => SeriesLabelPosition::UpperRight,
                Legend::LowerLeft => SeriesLabelPosition::LowerLeft,
                Legend::LowerRight => SeriesLabelPosition::LowerRight,
            })
            .draw()
            .map_err(e)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_unknown_extension_and_bad_lengths() {
        let c = Chart::new("t", "x", "y").with(Series::line("a", vec![0.0, 1.0], vec![0.0, 1.0]));
        assert!(matches!(
            c.save(Path::new("/tmp/x.jpg")),
            Err(PlotError::Format { .. })
        ));
        let bad = Chart::new("t", "x", "y").with(Series::line("a", vec![0.0, 1.0], vec![0.0]));
        assert!(matches!(
            bad.save(Path::new("/tmp/gprl_bad.png")),
            Err(PlotError::BadSeries { .. })
        ));
    }

    #[test]
    fn writes_png_and_svg() {
        let dir = std::env::temp_dir().join(format!("gprl_plot_test_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let x: Vec<f64> = (0..20).map(f64::from).collect();
        let y: Vec<f64> = x.iter().map(|v| v * v).collect();
        let c = Chart::new("squares", "x", "y")
            .with(Series::line("y", x.clone(), y.clone()).band(
                y.iter().map(|v| v - 5.0).collect(),
                y.iter().map(|v| v + 5.0).collect(),
            ))
            .with(Series::points("p", x.clone(), y.clone()))
            .with(Series::step("s", x, y));
        for f in ["a.png", "a.svg"] {
            let p = dir.join(f);
            c.save(&p).unwrap();
            let bytes = std::fs::read(&p).unwrap();
            assert!(bytes.len() > 1000, "{f} too small: {}", bytes.len());
        }
        let svg = std::fs::read_to_string(dir.join("a.svg")).unwrap();
        assert!(svg.contains("squares"), "title text missing from svg");
    }
}
