//! False-colour error maps that explain themselves: the colour map, a robust scale, and a
//! legend burnt into the PNG below the map.
//!
//! An error map is opened alone (in an image viewer, in a file browser), far from the
//! README, so the picture carries everything needed to read it:
//!
//! - **Colours.** The map's pixel `(i, j)` is pixel `(i, j)` of the PNG (the legend lies
//!   below the map, and right of it when the map is narrower than [`MIN_WIDTH`]). A value
//!   `v` is drawn as [`png::false_colour`]`(v, scale)`: white at 0, red for positive
//!   values, blue for negative ones, fully saturated at `|v| >= scale`; NaN and infinite
//!   values are black (an infinity saturates, NaN is black: both stand out). Pixels that
//!   are not measured (no surface, masked out) are [`NO_SURFACE`] grey, which the
//!   diverging map never produces, so that "nothing here" is never read as "no error".
//! - **Scale.** [`robust_scale`] picks the [`SCALE_PERCENTILE`] (99th) percentile of
//!   `|v|` over the measured finite pixels, so that a few extreme pixels (a corner, a
//!   firefly) saturate instead of washing the rest of the map out to white. Each map gets
//!   its own scale; the legend states the value and the rule that chose it.
//! - **Legend.** Below the map, on a light grey strip ([`LEGEND_BACKGROUND`]): the map's
//!   title, a colour bar from `-scale` (left) to `+scale` (right) with its end and middle
//!   values written under it, the unit and the sign convention, the scale rule, and
//!   swatches of the "no surface" and the non-finite colours. Text is drawn with the
//!   public-domain 8x8 bitmap font of the `font8x8` crate (no system fonts), ASCII only.
//!
//! Tone-mapped previews get a caption the same way ([`with_caption`],
//! [`preview_caption`]): what they show, the unit, the exposure and the radiance that is
//! white.
//!
//! [`ErrorLegend::colour_bar`] gives the bar's rectangle, so that tests (and users) can
//! read the bar's colours back: column `x` of the bar shows
//! `false_colour(t, 1)` with `t = 2 (x - x0 + 0.5) / w - 1`, i.e. the value `t * scale`.

use std::path::Path;

use super::png;
use crate::error::Result;

/// The colour of pixels that are not measured: no surface under the pixel (the study), or
/// outside the mask (`rsm compare`). Mid grey, a colour the diverging map never produces.
pub const NO_SURFACE: [u8; 3] = [128, 128, 128];

/// The colour of NaN pixels (the diverging map's own choice, [`png::false_colour`]).
pub const NOT_FINITE: [u8; 3] = [0, 0, 0];

/// The legend strip's background: light grey, distinct from the map's white zero.
pub const LEGEND_BACKGROUND: [u8; 3] = [232, 232, 232];

/// The legend's text colour.
pub const TEXT_COLOUR: [u8; 3] = [0, 0, 0];

/// The percentile of `|error|` that [`robust_scale`] saturates at: 0.99.
pub const SCALE_PERCENTILE: f64 = 0.99;

/// The narrowest image the legend is laid out in, pixels: a narrower map is padded on its
/// right with the legend's background.
pub const MIN_WIDTH: u32 = 320;

/// The margin around the legend's elements, pixels (at text size 1).
const PAD: u32 = 6;
/// The height of a line of text, pixels (8-pixel glyphs and 3 pixels of leading, at size 1).
const LINE: u32 = 11;
/// The colour bar's height, pixels (at size 1).
const BAR: u32 = 14;

/// A scale for a false-colour map, with the rule that chose it (stated in the legend).
#[derive(Clone, Debug, PartialEq)]
pub struct Scale {
    /// The value that saturates, in the map's unit; `>= 0`. 0 only when every measured
    /// value is 0 (the map is then white wherever it is measured).
    pub value: f32,
    /// How it was chosen, in words (`99th percentile of |error|`).
    pub rule: String,
}

/// The `q`-quantile (`0 <= q <= 1`) of `|v|` over the finite values that `selected`
/// selects (a value beyond `selected`'s end is not selected): the element of index
/// `floor((n - 1) q)` of the `n` sorted absolute values. `None` when none is selected.
#[must_use]
pub fn percentile_abs(values: &[f32], selected: &[bool], q: f64) -> Option<f32> {
    let mut all: Vec<f32> = values
        .iter()
        .zip(selected)
        .filter(|(v, s)| **s && v.is_finite())
        .map(|(v, _)| v.abs())
        .collect();
    if all.is_empty() {
        return None;
    }
    all.sort_by(f32::total_cmp);
    let k = ((all.len() - 1) as f64 * q.clamp(0.0, 1.0)) as usize;
    Some(all[k])
}

/// The robust scale of an error map: the [`SCALE_PERCENTILE`] percentile of `|v|` over the
/// selected finite values ([`percentile_abs`]). Where that is 0 (more than 99% of the
/// pixels have no error) but some value is not, the maximum `|v|` instead, so that the
/// few non-zero pixels show; where every value is 0 (or none is selected), 0.
#[must_use]
pub fn robust_scale(values: &[f32], selected: &[bool]) -> Scale {
    let p = percentile_abs(values, selected, SCALE_PERCENTILE).unwrap_or(0.0);
    if p > 0.0 {
        return Scale {
            value: p,
            rule: "99th percentile of |error| over the measured pixels".into(),
        };
    }
    let max = percentile_abs(values, selected, 1.0).unwrap_or(0.0);
    if max > 0.0 {
        Scale {
            value: max,
            rule: "maximum |error| (99% of the measured pixels are 0)".into(),
        }
    } else {
        Scale {
            value: 0.0,
            rule: "every measured pixel is 0".into(),
        }
    }
}

/// A number as the legend writes it: four significant digits, `1.234e-3`.
#[must_use]
pub fn format_value(v: f32) -> String {
    format!("{v:.3e}")
}

/// What the legend of one error map says.
#[derive(Clone, Debug, PartialEq)]
pub struct ErrorLegend {
    /// The first line: what the map shows (`sampling error S - Dr`).
    pub title: String,
    /// The values' unit (`W/(m^2 sr)`), written with the sign convention.
    pub unit: String,
    /// What red means (`S brighter than Dr`); blue is the opposite.
    pub positive: String,
    /// The scale and its rule.
    pub scale: Scale,
    /// What grey pixels are (`no surface`, `masked out`).
    pub not_measured: String,
}

/// The rectangle of an element of the legend, in PNG pixels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Rect {
    /// Left column.
    pub x: u32,
    /// Top row.
    pub y: u32,
    /// Width.
    pub w: u32,
    /// Height.
    pub h: u32,
}

/// The legend's layout for a map of `width x height`: the image's size, the text size and
/// the text lines (wrapped), computed once and used for both drawing and [`Rect`]s.
struct Layout {
    width: u32,
    height: u32,
    size: u32,
    title: Vec<String>,
    bar: Rect,
    labels_y: u32,
    notes: Vec<String>,
    notes_y: u32,
    swatches_y: u32,
}

impl ErrorLegend {
    fn layout(&self, map_width: u32, map_height: u32) -> Layout {
        let width = map_width.max(MIN_WIDTH);
        // Text size 1 up to 640 pixels wide, then one step per further 640.
        let size = (width / 640).max(1);
        let columns = ((width - 2 * PAD * size) / (8 * size)).max(1) as usize;
        let title = wrap(&self.title, columns);
        let s = format_value(self.scale.value);
        let notes: Vec<String> = [
            format!(
                "{}; red: {}, blue: the opposite, white: 0",
                self.unit, self.positive
            ),
            format!("scale +-{s}: {}", self.scale.rule),
        ]
        .iter()
        .flat_map(|l| wrap(l, columns))
        .collect();
        let mut y = map_height + PAD * size;
        y += title.len() as u32 * LINE * size;
        let bar = Rect {
            x: PAD * size,
            y,
            w: width - 2 * PAD * size,
            h: BAR * size,
        };
        y += bar.h + 4 * size; // the ticks below the bar
        let labels_y = y;
        y += LINE * size;
        let notes_y = y;
        y += notes.len() as u32 * LINE * size;
        let swatches_y = y;
        y += LINE * size + PAD * size;
        Layout {
            width,
            height: y,
            size,
            title,
            bar,
            labels_y,
            notes,
            notes_y,
            swatches_y,
        }
    }

    /// The size of the PNG of a `map_width x map_height` map with this legend: at least
    /// [`MIN_WIDTH`] wide, the map's height plus the legend's.
    #[must_use]
    pub fn image_size(&self, map_width: u32, map_height: u32) -> (u32, u32) {
        let l = self.layout(map_width, map_height);
        (l.width, l.height)
    }

    /// Where the colour bar lies in the PNG of a `map_width x map_height` map.
    #[must_use]
    pub fn colour_bar(&self, map_width: u32, map_height: u32) -> Rect {
        self.layout(map_width, map_height).bar
    }

    /// Where the "not measured" swatch lies in the PNG of a `map_width x map_height` map.
    #[must_use]
    pub fn not_measured_swatch(&self, map_width: u32, map_height: u32) -> Rect {
        let l = self.layout(map_width, map_height);
        Rect {
            x: PAD * l.size,
            y: l.swatches_y,
            w: 8 * l.size,
            h: 8 * l.size,
        }
    }

    /// The error map with its legend as interleaved 8-bit RGB: `(width, height, bytes)`.
    /// `values` and `selected` are row-major, row 0 at the top, `map_width * map_height`
    /// long (missing entries count as not selected); see the [module documentation](self).
    #[must_use]
    pub fn render(
        &self,
        values: &[f32],
        selected: &[bool],
        map_width: u32,
        map_height: u32,
    ) -> (u32, u32, Vec<u8>) {
        let l = self.layout(map_width, map_height);
        let mut c = Canvas {
            w: l.width,
            h: l.height,
            px: vec![LEGEND_BACKGROUND; l.width as usize * l.height as usize],
        };
        let scale = self.scale.value;
        for j in 0..map_height {
            for i in 0..map_width {
                let k = j as usize * map_width as usize + i as usize;
                let colour = match (values.get(k), selected.get(k)) {
                    (Some(&v), Some(true)) => png::false_colour(v, scale),
                    _ => NO_SURFACE,
                };
                c.set(i, j, colour);
            }
        }
        let z = l.size;
        for (n, line) in l.title.iter().enumerate() {
            c.text(
                PAD * z,
                map_height + PAD * z + n as u32 * LINE * z,
                line,
                z,
                Anchor::Start,
            );
        }
        let b = l.bar;
        for x in 0..b.w {
            let t = 2.0 * (x as f32 + 0.5) / b.w as f32 - 1.0;
            let colour = png::false_colour(t, 1.0);
            for y in 0..b.h {
                c.set(b.x + x, b.y + y, colour);
            }
        }
        // Ticks under the two ends and the middle.
        for x in [b.x, b.x + b.w / 2, b.x + b.w - z] {
            for dx in 0..z {
                for dy in 0..3 * z {
                    c.set(x + dx, b.y + b.h + dy, TEXT_COLOUR);
                }
            }
        }
        let s = format_value(scale);
        c.text(b.x, l.labels_y, &format!("-{s}"), z, Anchor::Start);
        c.text(b.x + b.w / 2, l.labels_y, "0", z, Anchor::Middle);
        c.text(b.x + b.w, l.labels_y, &format!("+{s}"), z, Anchor::End);
        for (n, line) in l.notes.iter().enumerate() {
            c.text(
                PAD * z,
                l.notes_y + n as u32 * LINE * z,
                line,
                z,
                Anchor::Start,
            );
        }
        let swatch = |c: &mut Canvas, x: u32, colour: [u8; 3]| {
            for dy in 0..8 * z {
                for dx in 0..8 * z {
                    c.set(x + dx, l.swatches_y + dy, colour);
                }
            }
        };
        let mut x = PAD * z;
        swatch(&mut c, x, NO_SURFACE);
        x += 10 * z;
        let text = format!("{}   ", self.not_measured);
        c.text(x, l.swatches_y, &text, z, Anchor::Start);
        x += 8 * z * text.len() as u32;
        swatch(&mut c, x, NOT_FINITE);
        c.text(x + 10 * z, l.swatches_y, "NaN", z, Anchor::Start);
        (l.width, l.height, c.px.into_iter().flatten().collect())
    }

    /// Writes the error map with its legend as a PNG, atomically ([`Self::render`]).
    ///
    /// # Errors
    ///
    /// [`crate::error::Error::Image`] naming `path` for an empty map;
    /// [`crate::error::Error::Write`] naming `path` when it cannot be written.
    pub fn write_png(
        &self,
        path: &Path,
        values: &[f32],
        selected: &[bool],
        map_width: u32,
        map_height: u32,
    ) -> Result<()> {
        let (w, h, rgb) = self.png_input(path, values, selected, map_width, map_height)?;
        png::write_rgb8(path, w, h, &rgb)
    }

    /// The PNG file's bytes of the error map with its legend ([`Self::render`]); `name`
    /// names the image in errors.
    ///
    /// # Errors
    ///
    /// [`crate::error::Error::Image`] naming `name` for an empty map.
    pub fn encode_png(
        &self,
        name: &Path,
        values: &[f32],
        selected: &[bool],
        map_width: u32,
        map_height: u32,
    ) -> Result<Vec<u8>> {
        let (w, h, rgb) = self.png_input(name, values, selected, map_width, map_height)?;
        png::encode_rgb8(name, w, h, &rgb)
    }

    fn png_input(
        &self,
        path: &Path,
        values: &[f32],
        selected: &[bool],
        map_width: u32,
        map_height: u32,
    ) -> Result<(u32, u32, Vec<u8>)> {
        if map_width == 0 || map_height == 0 {
            return Err(crate::error::Error::Image {
                path: path.to_path_buf(),
                message: format!("cannot write an empty {map_width}x{map_height} error map"),
            });
        }
        Ok(self.render(values, selected, map_width, map_height))
    }
}

/// The caption of a tone-mapped preview: what it shows, its unit, and its exposure with
/// the radiance that reaches white (`2^-exposure` W/(m^2 sr)).
#[must_use]
pub fn preview_caption(title: &str, exposure: f32) -> Vec<String> {
    vec![
        title.to_string(),
        format!(
            "radiance W/(m^2 sr), exposure {exposure:+.2} stops: white at {} and above, sRGB",
            format_value((-exposure).exp2())
        ),
    ]
}

/// An 8-bit RGB image (`3 * width * height` bytes, row 0 at the top) with `lines` of text
/// burnt in below it, on the [`LEGEND_BACKGROUND`]: `(width, height, bytes)` of the result,
/// at least [`MIN_WIDTH`] wide. The image's pixel `(i, j)` stays pixel `(i, j)`. Lines
/// longer than the width are wrapped at spaces.
#[must_use]
pub fn with_caption(rgb: &[u8], width: u32, height: u32, lines: &[String]) -> (u32, u32, Vec<u8>) {
    let w = width.max(MIN_WIDTH);
    let size = (w / 640).max(1);
    let columns = ((w - 2 * PAD * size) / (8 * size)).max(1) as usize;
    let wrapped: Vec<String> = lines.iter().flat_map(|l| wrap(l, columns)).collect();
    let h = height + 2 * PAD * size + wrapped.len() as u32 * LINE * size;
    let mut c = Canvas {
        w,
        h,
        px: vec![LEGEND_BACKGROUND; w as usize * h as usize],
    };
    for j in 0..height {
        for i in 0..width {
            let k = 3 * (j as usize * width as usize + i as usize);
            if let Some(p) = rgb.get(k..k + 3) {
                c.set(i, j, [p[0], p[1], p[2]]);
            }
        }
    }
    for (n, line) in wrapped.iter().enumerate() {
        c.text(
            PAD * size,
            height + PAD * size + n as u32 * LINE * size,
            line,
            size,
            Anchor::Start,
        );
    }
    (w, h, c.px.into_iter().flatten().collect())
}

/// Splits `text` into lines of at most `columns` characters at spaces (a longer word is
/// cut).
fn wrap(text: &str, columns: usize) -> Vec<String> {
    let mut lines = Vec::new();
    let mut line = String::new();
    for word in text.split(' ') {
        let mut word = word.to_string();
        while word.chars().count() > columns {
            if !line.is_empty() {
                lines.push(std::mem::take(&mut line));
            }
            let head: String = word.chars().take(columns).collect();
            word = word.chars().skip(columns).collect();
            lines.push(head);
        }
        let needed = line.chars().count() + usize::from(!line.is_empty()) + word.chars().count();
        if needed > columns && !line.is_empty() {
            lines.push(std::mem::take(&mut line));
        }
        if !line.is_empty() {
            line.push(' ');
        }
        line.push_str(&word);
    }
    if !line.is_empty() || lines.is_empty() {
        lines.push(line);
    }
    lines
}

#[derive(Clone, Copy, PartialEq)]
enum Anchor {
    Start,
    Middle,
    End,
}

/// An RGB canvas; writes outside it are dropped.
struct Canvas {
    w: u32,
    h: u32,
    px: Vec<[u8; 3]>,
}

impl Canvas {
    fn set(&mut self, x: u32, y: u32, c: [u8; 3]) {
        if x < self.w && y < self.h {
            self.px[y as usize * self.w as usize + x as usize] = c;
        }
    }

    /// ASCII text with its top at `y`, glyphs `8 size` pixels square; other characters
    /// are drawn as `?`.
    fn text(&mut self, x: u32, y: u32, text: &str, size: u32, anchor: Anchor) {
        let advance = 8 * size;
        let total = advance * text.chars().count() as u32;
        let x = match anchor {
            Anchor::Start => x,
            Anchor::Middle => x.saturating_sub(total / 2),
            Anchor::End => x.saturating_sub(total),
        };
        for (n, ch) in text.chars().enumerate() {
            let glyph = font8x8::legacy::BASIC_LEGACY
                .get(ch as usize)
                .copied()
                .unwrap_or(font8x8::legacy::BASIC_LEGACY[b'?' as usize]);
            let left = x + n as u32 * advance;
            for (row, bits) in glyph.iter().enumerate() {
                for col in 0..8u32 {
                    if bits & (1 << col) == 0 {
                        continue;
                    }
                    for sy in 0..size {
                        for sx in 0..size {
                            self.set(
                                left + col * size + sx,
                                y + row as u32 * size + sy,
                                TEXT_COLOUR,
                            );
                        }
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn legend(scale: f32) -> ErrorLegend {
        ErrorLegend {
            title: "sampling error S - Dr".into(),
            unit: "W/(m^2 sr)".into(),
            positive: "S > Dr".into(),
            scale: Scale {
                value: scale,
                rule: "test".into(),
            },
            not_measured: "no surface".into(),
        }
    }

    fn pixel(rgb: &[u8], width: u32, x: u32, y: u32) -> [u8; 3] {
        let k = 3 * (y as usize * width as usize + x as usize);
        [rgb[k], rgb[k + 1], rgb[k + 2]]
    }

    #[test]
    fn the_percentile_scale_ignores_one_outlier() {
        // 1000 errors of magnitude up to 1e-3 and one corner pixel of 50.
        let mut values: Vec<f32> = (0..1000).map(|k| (k as f32 - 500.0) * 2e-6).collect();
        values.push(50.0);
        let selected = vec![true; values.len()];
        let s = robust_scale(&values, &selected);
        // Sorted |v|: 0, 2e-6, 2e-6, ..., 1e-3, 50; index floor(1000 * 0.99) = 990.
        let mut sorted: Vec<f32> = values.iter().map(|v| v.abs()).collect();
        sorted.sort_by(f32::total_cmp);
        assert_eq!(s.value, sorted[990]);
        assert!(s.value < 1.1e-3, "{s:?}");
        assert!(s.rule.contains("99th"));
    }

    #[test]
    fn the_scale_skips_unselected_and_non_finite_values() {
        let values = [1.0, -2.0, f32::NAN, f32::INFINITY, 100.0];
        let selected = [true, true, true, true, false];
        assert_eq!(percentile_abs(&values, &selected, 1.0), Some(2.0));
        assert_eq!(percentile_abs(&values, &selected, 0.0), Some(1.0));
        assert_eq!(percentile_abs(&values, &[false; 5], 0.5), None);
    }

    #[test]
    fn a_mostly_zero_map_scales_to_its_maximum_and_an_all_zero_one_to_zero() {
        let mut values = vec![0.0f32; 1000];
        values[3] = -0.25;
        let s = robust_scale(&values, &vec![true; 1000]);
        assert_eq!(s.value, 0.25);
        assert!(s.rule.contains("maximum"));
        let z = robust_scale(&[0.0; 10], &[true; 10]);
        assert_eq!(z.value, 0.0);
    }

    #[test]
    fn the_colour_bar_runs_from_blue_through_white_to_red() {
        let l = legend(0.5);
        let (w, h, rgb) = l.render(&[0.0; 400 * 10], &[true; 400 * 10], 400, 10);
        assert_eq!((w, h), l.image_size(400, 10));
        let b = l.colour_bar(400, 10);
        assert!(b.y >= 10 && b.y + b.h <= h && b.x + b.w <= w);
        let y = b.y + b.h / 2;
        for x in 0..b.w {
            let t = 2.0 * (x as f32 + 0.5) / b.w as f32 - 1.0;
            assert_eq!(
                pixel(&rgb, w, b.x + x, y),
                png::false_colour(t, 1.0),
                "x {x}"
            );
        }
        // The ends are (almost) fully saturated, the middle (almost) white.
        let left = pixel(&rgb, w, b.x, y);
        let right = pixel(&rgb, w, b.x + b.w - 1, y);
        let mid = pixel(&rgb, w, b.x + b.w / 2, y);
        assert!(left[2] == 255 && left[0] <= 2, "{left:?}");
        assert!(right[0] == 255 && right[2] <= 2, "{right:?}");
        assert!(mid.iter().all(|&c| c >= 253), "{mid:?}");
    }

    #[test]
    fn map_pixels_keep_their_place_and_unmeasured_ones_are_grey() {
        let l = legend(1.0);
        let values = [1.0, -1.0, 0.0, f32::NAN, 0.5, 0.0];
        let selected = [true, true, true, true, true, false];
        let (w, _, rgb) = l.render(&values, &selected, 3, 2);
        assert_eq!(w, MIN_WIDTH);
        assert_eq!(pixel(&rgb, w, 0, 0), [255, 0, 0]);
        assert_eq!(pixel(&rgb, w, 1, 0), [0, 0, 255]);
        assert_eq!(pixel(&rgb, w, 2, 0), [255, 255, 255]);
        assert_eq!(pixel(&rgb, w, 0, 1), NOT_FINITE);
        assert_eq!(pixel(&rgb, w, 1, 1), png::false_colour(0.5, 1.0));
        assert_eq!(pixel(&rgb, w, 2, 1), NO_SURFACE);
        // Right of a narrow map: the legend's background, not white.
        assert_eq!(pixel(&rgb, w, 3, 0), LEGEND_BACKGROUND);
        let s = l.not_measured_swatch(3, 2);
        assert_eq!(pixel(&rgb, w, s.x + s.w / 2, s.y + s.h / 2), NO_SURFACE);
        // The grey is not a colour of the map.
        for k in -255..=255 {
            assert_ne!(png::false_colour(k as f32 / 255.0, 1.0), NO_SURFACE);
        }
    }

    #[test]
    fn the_legend_has_text_in_it() {
        let l = legend(1.0);
        let (w, h, rgb) = l.render(&[0.0; 4], &[true; 4], 2, 2);
        let black = (0..h)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .filter(|&(x, y)| y >= 2 && pixel(&rgb, w, x, y) == TEXT_COLOUR)
            .count();
        // Title, three bar labels, two notes and the swatch labels: hundreds of pixels.
        assert!(black > 500, "{black}");
    }

    #[test]
    fn a_caption_keeps_the_image_and_adds_text_below() {
        let rgb: Vec<u8> = (0..4 * 3 * 3).map(|k| (k * 7 % 256) as u8).collect();
        let lines = preview_caption("S: sampled RSM", 1.0);
        assert!(lines[1].contains("5.000e-1"), "{lines:?}");
        let (w, h, out) = with_caption(&rgb, 4, 3, &lines);
        assert_eq!(w, MIN_WIDTH);
        for j in 0..3u32 {
            for i in 0..4u32 {
                let k = 3 * (j * 4 + i) as usize;
                assert_eq!(pixel(&out, w, i, j), [rgb[k], rgb[k + 1], rgb[k + 2]]);
            }
        }
        let text = (3..h)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .filter(|&(x, y)| pixel(&out, w, x, y) == TEXT_COLOUR)
            .count();
        assert!(text > 200, "{text}");
    }

    #[test]
    fn wrap_breaks_at_spaces_and_cuts_long_words() {
        assert_eq!(wrap("aa bb cc", 5), ["aa bb", "cc"]);
        assert_eq!(wrap("abcdefg", 3), ["abc", "def", "g"]);
        assert_eq!(wrap("", 3), [""]);
    }
}
