//! Line plots as SVG and PNG, with no system font library at run time.
//!
//! A [`Plot`] is laid out once into a list of shapes (lines, markers, rectangles, text) in
//! pixel coordinates; [`Plot::to_svg`] writes them as SVG (text as `<text>` elements in the
//! viewer's monospace font), and [`Plot::to_png`] rasterizes the same shapes with a small
//! rasterizer of its own: shapes are drawn hard-edged on a canvas at twice the resolution,
//! then averaged down 2x2 (anti-aliasing), and text is drawn with the public-domain 8x8
//! bitmap font of the `font8x8` crate, compiled into the binary.
//!
//! Axes are linear or logarithmic (base 10). On a logarithmic axis, points with a
//! non-positive or non-finite coordinate are left out (they have no place on it); so are
//! non-finite points on a linear axis. [`fit_log_log`] fits a convergence slope.

use std::fmt::Write as _;

use crate::error::Result;
use crate::image::png;
use crate::study::html::escape;

/// Width of every plot, in pixels.
pub const WIDTH: u32 = 800;
/// Height of the plotting area, in pixels (the legend adds to the image's height).
pub const PLOT_HEIGHT: u32 = 420;

const LEFT: f64 = 80.0;
const RIGHT: f64 = 24.0;
const TOP: f64 = 40.0;
const AXIS_BOTTOM: f64 = 52.0;
const LEGEND_ROW: f64 = 18.0;
const TEXT: f64 = 12.0;
const TITLE: f64 = 16.0;
/// The size of the labels beside points.
const POINT_TEXT: f64 = 8.0;
/// The left edge of the vertical y axis title.
const Y_TITLE_X: f64 = 10.0;

/// How far the PNG's bitmap font advances per character at text size `size`, in output
/// pixels ([`Canvas::text`]: glyphs of 8 font pixels at `round(size / 4)` canvas pixels
/// each, the canvas being twice the output's resolution).
fn glyph_advance(size: f64) -> f64 {
    8.0 * ((2.0 * size) / 8.0).round().max(1.0) / 2.0
}

/// The colours of the series, in order (sRGB).
pub const PALETTE: [[u8; 3]; 8] = [
    [31, 119, 180],
    [214, 39, 40],
    [44, 160, 44],
    [255, 127, 14],
    [148, 103, 189],
    [140, 86, 75],
    [227, 119, 194],
    [23, 190, 207],
];

/// One data series: points joined by lines, each point marked.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    /// The legend's text.
    pub label: String,
    /// The points `(x, y)`, in the order they are joined.
    pub points: Vec<(f64, f64)>,
    /// Whether to join the points by lines (otherwise markers only).
    pub line: bool,
    /// A label written beside each point (`samples=64`), in the order of `points`; empty
    /// for none. Labels are written right of their points (left where they would leave
    /// the plot), above them for even-numbered series and below for odd-numbered ones, so
    /// that two series' labels at one point do not overlap.
    pub point_labels: Vec<String>,
}

/// A horizontal reference line across the plot (dashed grey), e.g. a noise floor.
#[derive(Clone, Debug, PartialEq)]
pub struct HLine {
    /// The legend's text.
    pub label: String,
    /// Its height, in the y axis' unit.
    pub y: f64,
}

/// A plot: axes, series and reference lines.
#[derive(Clone, Debug, PartialEq)]
pub struct Plot {
    /// The title, above the plot.
    pub title: String,
    /// The x axis' label.
    pub x_label: String,
    /// The y axis' label.
    pub y_label: String,
    /// Whether the x axis is logarithmic.
    pub log_x: bool,
    /// Whether the y axis is logarithmic.
    pub log_y: bool,
    /// The series, coloured by [`PALETTE`] in order.
    pub series: Vec<Series>,
    /// The reference lines.
    pub hlines: Vec<HLine>,
}

/// The least-squares fit `ln y = slope ln x + intercept` over the points with positive,
/// finite coordinates: `Some((slope, intercept))`, or `None` with fewer than two such
/// points or when all their `x` are equal.
pub fn fit_log_log(points: &[(f64, f64)]) -> Option<(f64, f64)> {
    let logs: Vec<(f64, f64)> = points
        .iter()
        .filter(|(x, y)| x.is_finite() && y.is_finite() && *x > 0.0 && *y > 0.0)
        .map(|(x, y)| (x.ln(), y.ln()))
        .collect();
    if logs.len() < 2 {
        return None;
    }
    let n = logs.len() as f64;
    let mx = logs.iter().map(|p| p.0).sum::<f64>() / n;
    let my = logs.iter().map(|p| p.1).sum::<f64>() / n;
    let sxx: f64 = logs.iter().map(|p| (p.0 - mx) * (p.0 - mx)).sum();
    let sxy: f64 = logs.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    if sxx <= 1e-12 {
        return None;
    }
    let slope = sxy / sxx;
    Some((slope, my - slope * mx))
}

#[derive(Clone, Copy, PartialEq)]
enum Anchor {
    Start,
    Middle,
    End,
}

enum Shape {
    Rect {
        x: f64,
        y: f64,
        w: f64,
        h: f64,
        fill: [u8; 3],
    },
    Line {
        points: Vec<(f64, f64)>,
        width: f64,
        colour: [u8; 3],
        dash: Option<f64>,
    },
    Circle {
        x: f64,
        y: f64,
        r: f64,
        colour: [u8; 3],
    },
    Text {
        x: f64,
        y: f64,
        text: String,
        size: f64,
        anchor: Anchor,
        vertical: bool,
    },
}

struct Axis {
    log: bool,
    lo: f64,
    hi: f64,
    p0: f64,
    p1: f64,
}

impl Axis {
    fn new(log: bool, values: impl Iterator<Item = f64>, p0: f64, p1: f64) -> Axis {
        let mut lo = f64::INFINITY;
        let mut hi = f64::NEG_INFINITY;
        for v in values {
            if v.is_finite() && (!log || v > 0.0) {
                let v = if log { v.log10() } else { v };
                lo = lo.min(v);
                hi = hi.max(v);
            }
        }
        if !lo.is_finite() {
            (lo, hi) = (0.0, 1.0);
        }
        if hi - lo < 1e-9 {
            let pad = if log { 0.5 } else { lo.abs().max(1.0) * 0.5 };
            lo -= pad;
            hi += pad;
        } else {
            let pad = 0.06 * (hi - lo);
            lo -= pad;
            hi += pad;
        }
        Axis {
            log,
            lo,
            hi,
            p0,
            p1,
        }
    }

    fn accepts(&self, v: f64) -> bool {
        v.is_finite() && (!self.log || v > 0.0)
    }

    fn map(&self, v: f64) -> f64 {
        let u = if self.log { v.log10() } else { v };
        self.p0 + (u - self.lo) / (self.hi - self.lo) * (self.p1 - self.p0)
    }

    /// Tick values (in data units) with their labels.
    fn ticks(&self) -> Vec<(f64, String)> {
        if self.log {
            let (a, b) = (self.lo.ceil() as i64, self.hi.floor() as i64);
            let mut ticks: Vec<(f64, String)> = (a..=b)
                .map(|k| (10f64.powi(k as i32), format_tick(10f64.powi(k as i32))))
                .collect();
            if ticks.len() < 3 {
                // Less than two decades: add 2 and 5 times each decade.
                ticks.clear();
                for k in (self.lo.floor() as i64)..=(self.hi.ceil() as i64) {
                    for m in [1.0, 2.0, 5.0] {
                        let v = m * 10f64.powi(k as i32);
                        let l = v.log10();
                        if l >= self.lo && l <= self.hi {
                            ticks.push((v, format_tick(v)));
                        }
                    }
                }
            }
            if ticks.len() < 3 {
                // A narrow range (less than a factor of 2.5): evenly spaced round values,
                // which a log axis this narrow shows almost evenly.
                ticks = linear_ticks(10f64.powf(self.lo), 10f64.powf(self.hi));
            }
            ticks
        } else {
            linear_ticks(self.lo, self.hi)
        }
    }
}

/// Round tick values from `lo` to `hi` (about six: steps of 1, 2 or 5 times a power of
/// ten), labelled with as many digits as the step needs.
fn linear_ticks(lo: f64, hi: f64) -> Vec<(f64, String)> {
    let span = hi - lo;
    let raw = span / 6.0;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * mag);
    let mut v = (lo / step).ceil() * step;
    let mut ticks = Vec::new();
    while v <= hi + 1e-9 * span && ticks.len() < 20 {
        let shown = if v.abs() < step * 1e-6 { 0.0 } else { v };
        ticks.push((shown, format_tick_with_step(shown, step)));
        v += step;
    }
    ticks
}

/// A tick label precise enough that neighbours `step` apart differ: [`format_tick`]
/// where that suffices, more digits otherwise.
fn format_tick_with_step(v: f64, step: f64) -> String {
    let a = v.abs();
    if a == 0.0 || !step.is_finite() || step <= 0.0 {
        return format_tick(v);
    }
    let step_exp = step.log10().floor() as i32;
    if (1e-2..1e5).contains(&a) {
        let decimals = (-step_exp).max(0) as usize;
        let s = format!("{v:.decimals$}");
        if decimals > 0 {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    } else {
        let e = a.log10().floor() as i32;
        let digits = (e - step_exp).max(1) as usize;
        let m = v / 10f64.powi(e);
        format!("{m:.digits$}e{e}")
    }
}

/// A compact tick label: plain for moderate magnitudes, `1e-3` style otherwise.
fn format_tick(v: f64) -> String {
    let a = v.abs();
    if a == 0.0 {
        "0".into()
    } else if (1e-2..1e5).contains(&a) {
        let s = format!("{v:.3}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        s.to_string()
    } else {
        let e = a.log10().floor() as i32;
        let m = v / 10f64.powi(e);
        if (m.abs() - 1.0).abs() < 1e-6 {
            format!("{}1e{e}", if v < 0.0 { "-" } else { "" })
        } else {
            format!("{m:.1}e{e}")
        }
    }
}

impl Plot {
    /// The image's size in pixels: [`WIDTH`] by the plotting area plus one legend row per
    /// series and reference line.
    pub fn size(&self) -> (u32, u32) {
        let rows = (self.series.len() + self.hlines.len()) as f64;
        let h = f64::from(PLOT_HEIGHT) + 8.0 + rows * LEGEND_ROW;
        (WIDTH, h.ceil() as u32)
    }

    fn shapes(&self) -> Vec<Shape> {
        let (w, h) = self.size();
        let (w, h) = (f64::from(w), f64::from(h));
        let y0 = TOP;
        let y1 = f64::from(PLOT_HEIGHT) - AXIS_BOTTOM;
        let ys = self
            .series
            .iter()
            .flat_map(|s| s.points.iter().map(|p| p.1))
            .chain(self.hlines.iter().map(|l| l.y));
        let ay = Axis::new(self.log_y, ys, y1, y0);
        // Room on the left for the vertical axis title and the widest y tick label (as
        // wide as the PNG's bitmap font draws it; the SVG's font is narrower).
        let widest = ay
            .ticks()
            .iter()
            .map(|(_, l)| l.chars().count())
            .max()
            .unwrap_or(0) as f64;
        let x0 = LEFT.max(Y_TITLE_X + TEXT + 8.0 + widest * glyph_advance(TEXT) + 8.0);
        let x1 = w - RIGHT;
        let xs = self
            .series
            .iter()
            .flat_map(|s| s.points.iter().map(|p| p.0));
        let ax = Axis::new(self.log_x, xs, x0, x1);
        let grid = [225, 225, 225];
        let black = [0, 0, 0];
        let mut out = vec![Shape::Rect {
            x: 0.0,
            y: 0.0,
            w,
            h,
            fill: [255, 255, 255],
        }];
        for (v, label) in ax.ticks() {
            let x = ax.map(v);
            out.push(Shape::Line {
                points: vec![(x, y0), (x, y1)],
                width: 1.0,
                colour: grid,
                dash: None,
            });
            out.push(Shape::Line {
                points: vec![(x, y1), (x, y1 + 5.0)],
                width: 1.0,
                colour: black,
                dash: None,
            });
            out.push(Shape::Text {
                x,
                y: y1 + 8.0,
                text: label,
                size: TEXT,
                anchor: Anchor::Middle,
                vertical: false,
            });
        }
        for (v, label) in ay.ticks() {
            let y = ay.map(v);
            out.push(Shape::Line {
                points: vec![(x0, y), (x1, y)],
                width: 1.0,
                colour: grid,
                dash: None,
            });
            out.push(Shape::Line {
                points: vec![(x0 - 5.0, y), (x0, y)],
                width: 1.0,
                colour: black,
                dash: None,
            });
            out.push(Shape::Text {
                x: x0 - 8.0,
                y: y - TEXT / 2.0,
                text: label,
                size: TEXT,
                anchor: Anchor::End,
                vertical: false,
            });
        }
        out.push(Shape::Line {
            points: vec![(x0, y0), (x1, y0), (x1, y1), (x0, y1), (x0, y0)],
            width: 1.0,
            colour: black,
            dash: None,
        });
        out.push(Shape::Text {
            x: w / 2.0,
            y: 12.0,
            text: self.title.clone(),
            size: TITLE,
            anchor: Anchor::Middle,
            vertical: false,
        });
        out.push(Shape::Text {
            x: (x0 + x1) / 2.0,
            y: y1 + 28.0,
            text: self.x_label.clone(),
            size: TEXT,
            anchor: Anchor::Middle,
            vertical: false,
        });
        out.push(Shape::Text {
            x: Y_TITLE_X,
            y: (y0 + y1) / 2.0,
            text: self.y_label.clone(),
            size: TEXT,
            anchor: Anchor::Middle,
            vertical: true,
        });
        let mut legend_y = f64::from(PLOT_HEIGHT) + 4.0;
        for line in &self.hlines {
            if ay.accepts(line.y) {
                let y = ay.map(line.y);
                out.push(Shape::Line {
                    points: vec![(x0, y), (x1, y)],
                    width: 1.5,
                    colour: [110, 110, 110],
                    dash: Some(6.0),
                });
            }
            out.push(Shape::Line {
                points: vec![(x0, legend_y + 6.0), (x0 + 28.0, legend_y + 6.0)],
                width: 1.5,
                colour: [110, 110, 110],
                dash: Some(6.0),
            });
            out.push(Shape::Text {
                x: x0 + 36.0,
                y: legend_y,
                text: line.label.clone(),
                size: TEXT,
                anchor: Anchor::Start,
                vertical: false,
            });
            legend_y += LEGEND_ROW;
        }
        for (k, s) in self.series.iter().enumerate() {
            let colour = PALETTE[k % PALETTE.len()];
            let pts: Vec<(f64, f64)> = s
                .points
                .iter()
                .filter(|(x, y)| ax.accepts(*x) && ay.accepts(*y))
                .map(|&(x, y)| (ax.map(x), ay.map(y)))
                .collect();
            if s.line && pts.len() > 1 {
                out.push(Shape::Line {
                    points: pts.clone(),
                    width: 2.0,
                    colour,
                    dash: None,
                });
            }
            for &(x, y) in &pts {
                out.push(Shape::Circle {
                    x,
                    y,
                    r: 3.5,
                    colour,
                });
            }
            let labelled = s
                .points
                .iter()
                .zip(&s.point_labels)
                .filter(|((x, y), _)| ax.accepts(*x) && ay.accepts(*y));
            for (&(x, y), label) in labelled {
                let (px, py) = (ax.map(x), ay.map(y));
                // Right of the point, or left where it would leave the plot.
                let width = label.chars().count() as f64 * glyph_advance(POINT_TEXT);
                let (x, anchor) = if px + 5.0 + width <= x1 {
                    (px + 5.0, Anchor::Start)
                } else {
                    (px - 5.0, Anchor::End)
                };
                // Even-numbered series above their points, odd ones below.
                let y = if k % 2 == 0 {
                    py - POINT_TEXT - 3.0
                } else {
                    py + 4.0
                };
                out.push(Shape::Text {
                    x,
                    y,
                    text: label.clone(),
                    size: POINT_TEXT,
                    anchor,
                    vertical: false,
                });
            }
            out.push(Shape::Line {
                points: vec![(x0, legend_y + 6.0), (x0 + 28.0, legend_y + 6.0)],
                width: 2.0,
                colour,
                dash: None,
            });
            out.push(Shape::Circle {
                x: x0 + 14.0,
                y: legend_y + 6.0,
                r: 3.5,
                colour,
            });
            out.push(Shape::Text {
                x: x0 + 36.0,
                y: legend_y,
                text: s.label.clone(),
                size: TEXT,
                anchor: Anchor::Start,
                vertical: false,
            });
            legend_y += LEGEND_ROW;
        }
        out
    }

    /// The plot as a standalone SVG document (text in the viewer's monospace font).
    pub fn to_svg(&self) -> String {
        let (w, h) = self.size();
        let mut s = String::new();
        let _ = write!(
            s,
            "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" \
             viewBox=\"0 0 {w} {h}\" font-family=\"monospace\">"
        );
        let _ = write!(s, "<title>{}</title>", escape(&self.title));
        let hex = |c: [u8; 3]| format!("#{:02x}{:02x}{:02x}", c[0], c[1], c[2]);
        for shape in self.shapes() {
            match shape {
                Shape::Rect { x, y, w, h, fill } => {
                    let _ = write!(
                        s,
                        "<rect x=\"{x:.1}\" y=\"{y:.1}\" width=\"{w:.1}\" height=\"{h:.1}\" fill=\"{}\"/>",
                        hex(fill)
                    );
                }
                Shape::Line {
                    points,
                    width,
                    colour,
                    dash,
                } => {
                    let pts: Vec<String> = points
                        .iter()
                        .map(|(x, y)| format!("{x:.2},{y:.2}"))
                        .collect();
                    let dash = dash
                        .map(|d| format!(" stroke-dasharray=\"{d} {d}\""))
                        .unwrap_or_default();
                    let _ = write!(
                        s,
                        "<polyline points=\"{}\" fill=\"none\" stroke=\"{}\" stroke-width=\"{width}\"{dash}/>",
                        pts.join(" "),
                        hex(colour)
                    );
                }
                Shape::Circle { x, y, r, colour } => {
                    let _ = write!(
                        s,
                        "<circle cx=\"{x:.2}\" cy=\"{y:.2}\" r=\"{r}\" fill=\"{}\"/>",
                        hex(colour)
                    );
                }
                Shape::Text {
                    x,
                    y,
                    text,
                    size,
                    anchor,
                    vertical,
                } => {
                    let a = match anchor {
                        Anchor::Start => "start",
                        Anchor::Middle => "middle",
                        Anchor::End => "end",
                    };
                    // `y` is the text's top; SVG places the baseline.
                    let transform = if vertical {
                        format!(
                            " transform=\"rotate(-90 {x:.1} {y:.1})\" dominant-baseline=\"hanging\""
                        )
                    } else {
                        String::new()
                    };
                    let by = if vertical { y } else { y + 0.8 * size };
                    let _ = write!(
                        s,
                        "<text x=\"{x:.1}\" y=\"{by:.1}\" font-size=\"{size}\" text-anchor=\"{a}\"{transform}>{}</text>",
                        escape(&text)
                    );
                }
            }
        }
        s.push_str("</svg>\n");
        s
    }

    /// The plot as an 8-bit sRGB PNG file's bytes.
    pub fn to_png(&self) -> Result<Vec<u8>> {
        let (w, h) = self.size();
        let mut canvas = Canvas::new(w * 2, h * 2);
        for shape in self.shapes() {
            canvas.draw(&shape);
        }
        let rgb = canvas.downsample();
        png::encode_rgb8(std::path::Path::new("plot.png"), w, h, &rgb)
    }
}

/// An RGB canvas at twice the output resolution; every shape's coordinates are doubled.
struct Canvas {
    w: usize,
    h: usize,
    px: Vec<[u8; 3]>,
}

impl Canvas {
    fn new(w: u32, h: u32) -> Canvas {
        Canvas {
            w: w as usize,
            h: h as usize,
            px: vec![[255, 255, 255]; w as usize * h as usize],
        }
    }

    fn set(&mut self, x: i64, y: i64, c: [u8; 3]) {
        if x >= 0 && y >= 0 && (x as usize) < self.w && (y as usize) < self.h {
            self.px[y as usize * self.w + x as usize] = c;
        }
    }

    fn draw(&mut self, shape: &Shape) {
        match shape {
            Shape::Rect { x, y, w, h, fill } => {
                let (x0, y0) = ((2.0 * x) as i64, (2.0 * y) as i64);
                let (x1, y1) = ((2.0 * (x + w)) as i64, (2.0 * (y + h)) as i64);
                for j in y0..y1 {
                    for i in x0..x1 {
                        self.set(i, j, *fill);
                    }
                }
            }
            Shape::Line {
                points,
                width,
                colour,
                dash,
            } => {
                let mut travelled = 0.0;
                for seg in points.windows(2) {
                    let a = (2.0 * seg[0].0, 2.0 * seg[0].1);
                    let b = (2.0 * seg[1].0, 2.0 * seg[1].1);
                    self.segment(a, b, *width, *colour, dash.map(|d| (2.0 * d, travelled)));
                    travelled += ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt();
                }
            }
            Shape::Circle { x, y, r, colour } => {
                let (cx, cy, r) = (2.0 * x, 2.0 * y, 2.0 * r);
                for j in (cy - r).floor() as i64..=(cy + r).ceil() as i64 {
                    for i in (cx - r).floor() as i64..=(cx + r).ceil() as i64 {
                        let (dx, dy) = (i as f64 + 0.5 - cx, j as f64 + 0.5 - cy);
                        if dx * dx + dy * dy <= r * r {
                            self.set(i, j, *colour);
                        }
                    }
                }
            }
            Shape::Text {
                x,
                y,
                text,
                size,
                anchor,
                vertical,
            } => self.text(2.0 * x, 2.0 * y, text, *size, *anchor, *vertical),
        }
    }

    /// A segment of width `width` (output pixels); `dash`: (period half-length, distance
    /// already travelled along the polyline), both in canvas pixels.
    fn segment(
        &mut self,
        a: (f64, f64),
        b: (f64, f64),
        width: f64,
        c: [u8; 3],
        dash: Option<(f64, f64)>,
    ) {
        let half = width; // `width` output pixels are `2 width` canvas pixels.
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let len2 = dx * dx + dy * dy;
        let len = len2.sqrt();
        let i0 = (a.0.min(b.0) - half).floor() as i64;
        let i1 = (a.0.max(b.0) + half).ceil() as i64;
        let j0 = (a.1.min(b.1) - half).floor() as i64;
        let j1 = (a.1.max(b.1) + half).ceil() as i64;
        for j in j0..=j1 {
            for i in i0..=i1 {
                let (px, py) = (i as f64 + 0.5, j as f64 + 0.5);
                let t = if len2 > 0.0 {
                    (((px - a.0) * dx + (py - a.1) * dy) / len2).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                let (qx, qy) = (a.0 + t * dx - px, a.1 + t * dy - py);
                if qx * qx + qy * qy > half * half {
                    continue;
                }
                if let Some((d, start)) = dash
                    && ((start + t * len) / d) as i64 % 2 == 1
                {
                    continue;
                }
                self.set(i, j, c);
            }
        }
    }

    /// Text with its top at `y`; `size` is the output glyph height in pixels.
    fn text(&mut self, x: f64, y: f64, text: &str, size: f64, anchor: Anchor, vertical: bool) {
        // On the 2x canvas an 8-pixel glyph drawn at `scale` is `4 scale` output pixels.
        let scale = ((2.0 * size) / 8.0).round().max(1.0) as i64;
        let advance = 8 * scale;
        let chars: Vec<char> = text.chars().collect();
        let total = advance * chars.len() as i64;
        let shift = match anchor {
            Anchor::Start => 0,
            Anchor::Middle => total / 2,
            Anchor::End => total,
        };
        let (x, y) = (x.round() as i64, y.round() as i64);
        for (n, ch) in chars.iter().enumerate() {
            let code = *ch as usize;
            let glyph = font8x8::legacy::BASIC_LEGACY
                .get(code)
                .copied()
                .unwrap_or(font8x8::legacy::BASIC_LEGACY[b'?' as usize]);
            let offset = n as i64 * advance - shift;
            for (row, bits) in glyph.iter().enumerate() {
                for col in 0..8 {
                    if bits & (1 << col) == 0 {
                        continue;
                    }
                    for sy in 0..scale {
                        for sx in 0..scale {
                            let gx = offset + col * scale + sx;
                            let gy = row as i64 * scale + sy;
                            if vertical {
                                // Rotated a quarter turn anticlockwise about (x, y), the
                                // text's centre line on the left edge.
                                self.set(x + gy, y - gx, [0, 0, 0]);
                            } else {
                                self.set(x + gx, y + gy, [0, 0, 0]);
                            }
                        }
                    }
                }
            }
        }
    }

    /// Averages 2x2 blocks into the output's 8-bit RGB.
    fn downsample(&self) -> Vec<u8> {
        let (w, h) = (self.w / 2, self.h / 2);
        let mut out = Vec::with_capacity(w * h * 3);
        for j in 0..h {
            for i in 0..w {
                for c in 0..3 {
                    let s: u32 = [(0, 0), (1, 0), (0, 1), (1, 1)]
                        .iter()
                        .map(|(di, dj)| u32::from(self.px[(2 * j + dj) * self.w + 2 * i + di][c]))
                        .sum();
                    out.push(((s + 2) / 4) as u8);
                }
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plot(ys: &[f64]) -> Plot {
        Plot {
            title: "t".into(),
            x_label: "samples".into(),
            y_label: "relative MSE".into(),
            log_x: true,
            log_y: true,
            series: vec![Series {
                label: "s".into(),
                points: ys
                    .iter()
                    .enumerate()
                    .map(|(k, &y)| (16.0 * 4f64.powi(k as i32), y))
                    .collect(),
                line: true,
                point_labels: vec!["samples=16".into()],
            }],
            hlines: Vec::new(),
        }
    }

    #[test]
    fn a_narrow_log_axis_has_at_least_three_distinct_ticks() {
        for (lo, hi) in [(0.286, 0.301), (2.86e-3, 3.01e-3), (0.9, 1.1), (17.0, 19.0)] {
            let axis = Axis::new(true, [lo, hi].into_iter(), 0.0, 1.0);
            let ticks = axis.ticks();
            assert!(ticks.len() >= 3, "{lo}..{hi}: {ticks:?}");
            let mut labels: Vec<&str> = ticks.iter().map(|(_, l)| l.as_str()).collect();
            labels.dedup();
            assert_eq!(labels.len(), ticks.len(), "{ticks:?}");
            for (v, _) in &ticks {
                let l = v.log10();
                assert!(l >= axis.lo && l <= axis.hi, "{v} outside {lo}..{hi}");
            }
        }
    }

    #[test]
    fn y_tick_labels_stay_clear_of_the_axis_title() {
        for ys in [
            [1.234e-3, 1.3e-3, 1.5e-3],
            [0.5, 0.2, 0.01],
            [123.0, 4.0, 0.5],
        ] {
            let shapes = plot(&ys).shapes();
            let title_right = Y_TITLE_X + TEXT;
            let mut checked = 0;
            for s in &shapes {
                if let Shape::Text {
                    x,
                    text,
                    size,
                    anchor: Anchor::End,
                    vertical: false,
                    ..
                } = s
                {
                    let left = x - text.chars().count() as f64 * glyph_advance(*size);
                    assert!(left > title_right, "{text:?} at {left} for {ys:?}");
                    checked += 1;
                }
            }
            assert!(checked >= 3, "{checked} y tick labels for {ys:?}");
        }
    }

    #[test]
    fn point_labels_are_drawn_beside_their_points() {
        let shapes = plot(&[1e-2, 1e-3, 1e-4]).shapes();
        let n = shapes
            .iter()
            .filter(|s| matches!(s, Shape::Text { text, .. } if text == "samples=16"))
            .count();
        assert_eq!(n, 1);
        assert!(plot(&[1e-2, 1e-3]).to_svg().contains(">samples=16</text>"));
    }
}
