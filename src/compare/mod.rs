//! Comparing any image against a reference: the engine of `rsm compare`, and a library call
//! for a GPU project's own tests.
//!
//! ```no_run
//! use rsm_reference::compare::{self, CompareOptions, Thresholds};
//! use rsm_reference::image::exr;
//! # fn main() -> rsm_reference::Result<()> {
//! let reference = exr::read_rgb("export/indirect.exr".as_ref(), None)?;
//! let candidate = exr::read_rgb("my_gpu_output.exr".as_ref(), None)?;
//! let options = CompareOptions {
//!     thresholds: Thresholds { max_rel_mse: Some(1e-6), ..Thresholds::default() },
//!     ..CompareOptions::default()
//! };
//! let report = compare::compare(&candidate, &reference, &options)?;
//! assert!(report.passed(), "{}", report.summary());
//! # Ok(()) }
//! ```
//!
//! # What is compared
//!
//! Two images of the same size, channel by channel ([`crate::study::metrics`]), over the
//! pixels the optional mask selects. The *domain* says what the values are: linear
//! radiance (EXR files, [`Domain::Linear`]) or displayed 8-bit code values divided by 255
//! ([`Domain::Display`]: a PNG, or an EXR turned into what a PNG would hold with
//! [`to_display`]).
//!
//! # The report
//!
//! * `mean_error`, `mean_abs_error`, `rmse`, `relative_mse` (`mean((a - b)^2 / (b^2 + eps))`
//!   with `eps` = [`CompareOptions::eps`], default 1e-2), `max_abs_error` with its pixel
//!   `(i, j)` (column, row from the top) and channel: over the selected pixels whose values
//!   are finite in both images; `a` the candidate, `b` the reference.
//! * The pixel tolerance: a pixel is *over* when for some channel
//!   `abs(a - b) > abs + rel * abs(b)` ([`PixelTolerance`], default `abs` 1e-6, `rel` 1e-3);
//!   the report gives their count and fraction of the compared pixels, the first few, and
//!   `max_tolerance_ratio`, the largest `abs(a - b) / (abs + rel * abs(b))` (at most 1 means
//!   no pixel is over).
//! * FLIP ([`crate::study::flip`]) on the displayed images: for linear images at
//!   [`FlipOptions::exposure`] stops, by default the one that maps the reference's mean
//!   luminance to 0.18 ([`crate::study::flip::auto_exposure`]); display images as they are.
//! * NaN or infinite pixels of the candidate inside the mask: counted and located (the
//!   first [`CompareOptions::max_locations`]); they are left out of the metrics and are
//!   *always* a failure. Non-finite reference pixels are counted and left out.
//! * `checks`: each threshold of [`Thresholds`] that was set, with its value and verdict.
//! * `hints`: patterns that point at a cause (a ratio of means of `pi` is a missing `1/pi`;
//!   one channel alone off names that channel).
//! * `gate`: which gate the thresholds are ([`Gate`]).
//!
//! [`Report::passed`] is true when every check passes, the candidate has no non-finite
//! pixel inside the mask, and at least one pixel was compared. `compare` checks exactly
//! the thresholds it is given (none by default); [`default_gate`] is the gate that
//! `rsm compare` applies when given no limit.

use std::path::Path;

use serde::Serialize;

use crate::error::{Error, Result};
use crate::image::{Image, legend};
use crate::study::{flip, metrics};

mod hints;
pub mod layers;
mod load;
mod measure;
mod verdict;

pub use load::{LoadedImage, is_exr, load_image, load_mask, load_pair, to_display};

/// What the pixel values of the compared images are.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Domain {
    /// Linear radiance, W/m^2/sr (EXR files). Default.
    #[default]
    Linear,
    /// Displayed values: 8-bit code values divided by 255, in `[0, 1]` (PNG files).
    Display,
}

/// How an 8-bit PNG was made from linear radiance `L` (after the exposure and the clamp
/// `v = clamp(L * 2^exposure, 0, 1)`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Transfer {
    /// `round(255 * srgb_encode(v))`, as `rsm render`'s previews. Default.
    #[default]
    Srgb,
    /// `round(255 * v)`: no transfer curve.
    Linear,
}

impl Transfer {
    /// Parses `srgb` or `linear`.
    pub fn from_name(name: &str) -> Option<Transfer> {
        match name {
            "srgb" => Some(Transfer::Srgb),
            "linear" => Some(Transfer::Linear),
            _ => None,
        }
    }
}

/// The per-pixel tolerance: a pixel is over when some channel has
/// `abs(a - b) > abs + rel * abs(b)`, `a` the candidate and `b` the reference.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct PixelTolerance {
    /// Absolute part, in the images' unit (W/m^2/sr, or code/255). Default 1e-6.
    pub abs: f64,
    /// Relative part, a fraction of `abs(b)`. Default 1e-3.
    pub rel: f64,
}

impl Default for PixelTolerance {
    fn default() -> Self {
        PixelTolerance {
            abs: 1e-6,
            rel: 1e-3,
        }
    }
}

/// Limits that decide pass or fail; each is checked only when set (`value <= limit`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Thresholds {
    /// Largest relative MSE (with [`CompareOptions::eps`]).
    pub max_rel_mse: Option<f64>,
    /// Largest absolute error of any channel of any pixel.
    pub max_abs: Option<f64>,
    /// Largest mean absolute error.
    pub max_mean_abs: Option<f64>,
    /// Largest RMSE.
    pub max_rmse: Option<f64>,
    /// Largest mean FLIP.
    pub max_flip: Option<f64>,
    /// Largest fraction of compared pixels over the [`PixelTolerance`] (0 allows none).
    pub max_fraction_over: Option<f64>,
}

/// Which gate decided the verdict (recorded in the report as `gate`).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Gate {
    /// The limits in [`CompareOptions::thresholds`], as given. Default.
    #[default]
    Explicit,
    /// The documented default gate of [`default_gate`], applied because no limit was given.
    Default {
        /// The gate in words, as printed.
        description: String,
    },
    /// No verdict: the figures only (`rsm compare --report-only`).
    ReportOnly,
}

/// The default gate for `domain` when no limit is given: the per-pixel tolerance and the
/// limits that `docs/validation.md` gives for a GPU gather replaying `pattern.bin`.
///
/// - [`Domain::Linear`]: a pixel is over when some channel has
///   `abs(a - b) > 1e-7 + 1e-4 abs(b)`; at most 0.1% of the compared pixels over, and a
///   relative MSE of at most 1e-8.
/// - [`Domain::Display`]: a pixel is over when some channel differs by more than one 8-bit
///   code value (`abs(a - b) > 1.5/255`); at most 0.1% of the compared pixels over, and no
///   channel of any pixel off by more than 8 code values (`8.5/255`).
pub fn default_gate(domain: Domain) -> (PixelTolerance, Thresholds) {
    match domain {
        Domain::Linear => (
            PixelTolerance {
                abs: 1e-7,
                rel: 1e-4,
            },
            Thresholds {
                max_fraction_over: Some(1e-3),
                max_rel_mse: Some(1e-8),
                ..Thresholds::default()
            },
        ),
        Domain::Display => (
            PixelTolerance {
                abs: 1.5 / 255.0,
                rel: 0.0,
            },
            Thresholds {
                max_fraction_over: Some(1e-3),
                max_abs: Some(8.5 / 255.0),
                ..Thresholds::default()
            },
        ),
    }
}

/// The per-pixel tolerance, the limits and the gate of one comparison: the limits `given`
/// when any is set, else the default gate of `domain` ([`default_gate`]), or no verdict at
/// all when `report_only` (with no limit given). `abs` and `rel` override the chosen
/// tolerance's parts.
pub fn choose_gate(
    domain: Domain,
    given: Thresholds,
    report_only: bool,
    abs: Option<f64>,
    rel: Option<f64>,
) -> (PixelTolerance, Thresholds, Gate) {
    let with = |d: PixelTolerance| PixelTolerance {
        abs: abs.unwrap_or(d.abs),
        rel: rel.unwrap_or(d.rel),
    };
    if given != Thresholds::default() {
        return (with(PixelTolerance::default()), given, Gate::Explicit);
    }
    let (d, limits) = default_gate(domain);
    let tol = with(d);
    if report_only {
        (tol, Thresholds::default(), Gate::ReportOnly)
    } else {
        let description = describe_default_gate(domain, tol);
        (tol, limits, Gate::Default { description })
    }
}

/// The default gate of [`default_gate`] with the per-pixel tolerance `tol`, in words.
pub fn describe_default_gate(domain: Domain, tol: PixelTolerance) -> String {
    let (_, t) = default_gate(domain);
    // Display values read best in 8-bit code values.
    let value = |v: f64| match domain {
        Domain::Linear => format!("{v:e}"),
        Domain::Display => format!("{}/255", (v * 255.0 * 1e6).round() / 1e6),
    };
    let mut parts = vec![format!(
        "a pixel is over when |a-b| > {} + {:e} |b|",
        value(tol.abs),
        tol.rel
    )];
    if let Some(f) = t.max_fraction_over {
        parts.push(format!("fraction_over <= {f:e}"));
    }
    if let Some(m) = t.max_rel_mse {
        parts.push(format!("relative_mse <= {m:e}"));
    }
    if let Some(m) = t.max_abs {
        parts.push(format!("max_abs_error <= {}", value(m)));
    }
    parts.join(", ")
}

/// The FLIP settings.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct FlipOptions {
    /// Exposure in stops for linear images; `None` (default) picks
    /// [`flip::auto_exposure`] of the reference. Ignored for display images.
    pub exposure: Option<f32>,
    /// Viewing condition; default [`flip::DEFAULT_PIXELS_PER_DEGREE`] (67).
    pub pixels_per_degree: f32,
}

impl Default for FlipOptions {
    fn default() -> Self {
        FlipOptions {
            exposure: None,
            pixels_per_degree: flip::DEFAULT_PIXELS_PER_DEGREE,
        }
    }
}

/// The options of [`compare`]. `Default` gives the documented defaults.
#[derive(Clone, Debug, PartialEq)]
pub struct CompareOptions {
    /// What the values are. Default [`Domain::Linear`].
    pub domain: Domain,
    /// `eps` of the relative MSE, in the images' unit squared. Default 1e-2.
    pub eps: f64,
    /// The per-pixel tolerance.
    pub pixel_tolerance: PixelTolerance,
    /// The pixels to compare (`true`), row-major; `None` compares all. Default `None`.
    pub mask: Option<Vec<bool>>,
    /// The pass/fail limits. Default: none set.
    pub thresholds: Thresholds,
    /// FLIP's settings; `None` skips FLIP. Default `Some(FlipOptions::default())`.
    pub flip: Option<FlipOptions>,
    /// How many pixel locations to list (non-finite, over tolerance). Default 10.
    pub max_locations: usize,
    /// Which gate the thresholds are, for the report. Default [`Gate::Explicit`]; with
    /// [`Gate::ReportOnly`] the report carries no verdict.
    pub gate: Gate,
}

impl Default for CompareOptions {
    fn default() -> Self {
        CompareOptions {
            domain: Domain::Linear,
            eps: metrics::DEFAULT_RELATIVE_EPS,
            pixel_tolerance: PixelTolerance::default(),
            mask: None,
            thresholds: Thresholds::default(),
            flip: Some(FlipOptions::default()),
            max_locations: 10,
            gate: Gate::Explicit,
        }
    }
}

/// Non-finite pixels of one image inside the mask.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct NonFinite {
    /// How many pixels hold a NaN or an infinity in some channel.
    pub count: usize,
    /// The first ones, `[i, j]`, row-major.
    pub first: Vec<[u32; 2]>,
}

/// FLIP's result.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FlipReport {
    /// The mean FLIP error over the compared pixels, in `[0, 1]`.
    pub mean: f64,
    /// The exposure in stops used for linear images (`null` for display images).
    pub exposure: Option<f32>,
    /// `auto` (from the reference's mean), `given`, or `display` (no tone mapping).
    pub exposure_source: &'static str,
    /// The viewing condition.
    pub pixels_per_degree: f32,
}

/// One threshold's verdict.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Check {
    /// The metric's name as in the report (`relative_mse`, `max_abs_error`, ...).
    pub metric: &'static str,
    /// Its value.
    pub value: f64,
    /// The limit.
    pub limit: f64,
    /// `value <= limit`.
    pub passed: bool,
}

/// The result of [`compare`]; serialises to the JSON `rsm compare --json` writes.
///
/// The fields are grouped by what they say ([`Coverage`], [`Means`], [`Errors`],
/// [`OverTolerance`], [`Verdict`]); the JSON is flat, each group's fields at the top level
/// in this order.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Report {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// What the values are.
    pub domain: Domain,
    /// Which pixels were compared, and the non-finite ones.
    #[serde(flatten)]
    pub coverage: Coverage,
    /// The two images' means.
    #[serde(flatten)]
    pub means: Means,
    /// The error metrics over the compared pixels.
    #[serde(flatten)]
    pub errors: Errors,
    /// The per-pixel tolerance and the pixels over it.
    #[serde(flatten)]
    pub over: OverTolerance,
    /// FLIP, when computed.
    pub flip: Option<FlipReport>,
    /// The checks, the failures, the hints and the verdict.
    #[serde(flatten)]
    pub verdict: Verdict,
    /// What [`write_error_map`] draws (not in the JSON).
    #[serde(skip)]
    pub map: ErrorMap,
}

/// Which pixels a [`Report`] compared.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Coverage {
    /// Pixels the metrics used (selected, finite in both images).
    pub compared_pixels: usize,
    /// Pixels the mask left out.
    pub masked_out: usize,
    /// The candidate's non-finite pixels inside the mask (a failure when any).
    pub candidate_nonfinite: NonFinite,
    /// The reference's non-finite pixels inside the mask (left out).
    pub reference_nonfinite: NonFinite,
}

/// The means of a [`Report`]'s two images over the compared pixels.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Means {
    /// The candidate's mean per channel over the compared pixels.
    pub candidate_mean: [f64; 3],
    /// The reference's mean per channel over the compared pixels.
    pub reference_mean: [f64; 3],
    /// `sum(candidate_mean) / sum(reference_mean)` (`null` when the latter is 0).
    pub mean_ratio: Option<f64>,
}

/// The error metrics of a [`Report`], candidate `a` against reference `b`, over the
/// compared pixels.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Errors {
    /// `mean(a - b)`.
    pub mean_error: f64,
    /// `mean(abs(a - b))`.
    pub mean_abs_error: f64,
    /// `sqrt(mean((a - b)^2))`.
    pub rmse: f64,
    /// `mean((a - b)^2 / (b^2 + eps))`.
    pub relative_mse: f64,
    /// The `eps` of `relative_mse`.
    pub relative_mse_eps: f64,
    /// The largest absolute error and where (`null` when nothing was compared).
    pub max_abs_error: Option<metrics::MaxError>,
}

/// The per-pixel tolerance of a [`Report`] and the compared pixels over it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct OverTolerance {
    /// The per-pixel tolerance used.
    pub pixel_tolerance: PixelTolerance,
    /// Compared pixels over the tolerance.
    pub pixels_over: usize,
    /// `pixels_over / compared_pixels` (0 when nothing was compared).
    pub fraction_over: f64,
    /// The first pixels over the tolerance, `[i, j]`.
    pub first_over: Vec<[u32; 2]>,
    /// The largest `abs(a - b) / (abs + rel * abs(b))` over compared channels.
    pub max_tolerance_ratio: f64,
}

/// The verdict of a [`Report`], with the checks it came from and the hints.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Verdict {
    /// Each threshold set, with its verdict.
    pub checks: Vec<Check>,
    /// Why the comparison failed, one sentence each (empty when it passed).
    pub failures: Vec<String>,
    /// Patterns in the difference that point at a cause.
    pub hints: Vec<String>,
    /// The verdict ([`Report::passed`]); without meaning under [`Gate::ReportOnly`]
    /// (`rsm compare --report-only` writes `null`).
    pub passed: bool,
    /// Which gate decided the verdict.
    pub gate: Gate,
}

/// Per pixel, what [`write_error_map`] draws.
#[derive(Clone, Debug, PartialEq)]
pub struct ErrorMap {
    /// Per pixel, the signed difference `a - b` of the channel whose absolute difference is
    /// largest; NaN where a value is not finite.
    pub signed_error: Vec<f32>,
    /// Per pixel, whether the mask selects it.
    pub selected: Vec<bool>,
}

impl Report {
    /// Whether the comparison passed: every check passed, no non-finite candidate pixel
    /// inside the mask, at least one pixel compared.
    pub fn passed(&self) -> bool {
        self.verdict.passed
    }

    /// The report as pretty-printed JSON.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"))
    }

    /// A human-readable summary, several lines.
    pub fn summary(&self) -> String {
        let mut s = String::new();
        let unit = match self.domain {
            Domain::Linear => "linear radiance",
            Domain::Display => "display values (8-bit code / 255)",
        };
        s += &format!(
            "compared {} of {} pixels ({}x{}, {unit}); {} masked out\n",
            self.coverage.compared_pixels,
            self.width as usize * self.height as usize,
            self.width,
            self.height,
            self.coverage.masked_out
        );
        let m = |v: [f64; 3]| format!("({:.6e}, {:.6e}, {:.6e})", v[0], v[1], v[2]);
        s += &format!("  mean candidate   {}\n", m(self.means.candidate_mean));
        s += &format!("  mean reference   {}\n", m(self.means.reference_mean));
        if let Some(r) = self.means.mean_ratio {
            s += &format!("  mean ratio       {r:.6}\n");
        }
        s += &format!("  mean error       {:.6e}\n", self.errors.mean_error);
        s += &format!("  mean abs error   {:.6e}\n", self.errors.mean_abs_error);
        s += &format!("  RMSE             {:.6e}\n", self.errors.rmse);
        s += &format!(
            "  relative MSE     {:.6e} (eps {})\n",
            self.errors.relative_mse, self.errors.relative_mse_eps
        );
        if let Some(e) = &self.errors.max_abs_error {
            s += &format!(
                "  max abs error    {:.6e} at pixel ({}, {}) channel {}: candidate {:e}, reference {:e}\n",
                e.value,
                e.i,
                e.j,
                ["R", "G", "B"][e.channel.min(2)],
                e.candidate,
                e.reference
            );
        }
        s += &format!(
            "  over tolerance   {} pixels ({:.4}%) with |a-b| > {:e} + {:e} |b|; worst ratio {:.3e}{}\n",
            self.over.pixels_over,
            100.0 * self.over.fraction_over,
            self.over.pixel_tolerance.abs,
            self.over.pixel_tolerance.rel,
            self.over.max_tolerance_ratio,
            locations(&self.over.first_over)
        );
        if let Some(f) = &self.flip {
            let how = match f.exposure {
                Some(e) => format!("exposure {e:.3} stops ({})", f.exposure_source),
                None => "display values".to_string(),
            };
            s += &format!(
                "  FLIP mean        {:.6} ({how}, {} px/degree)\n",
                f.mean, f.pixels_per_degree
            );
        }
        if self.coverage.candidate_nonfinite.count > 0 {
            s += &format!(
                "  NaN/inf          {} candidate pixels{}\n",
                self.coverage.candidate_nonfinite.count,
                locations(&self.coverage.candidate_nonfinite.first)
            );
        }
        if self.coverage.reference_nonfinite.count > 0 {
            s += &format!(
                "  NaN/inf          {} reference pixels (left out){}\n",
                self.coverage.reference_nonfinite.count,
                locations(&self.coverage.reference_nonfinite.first)
            );
        }
        for c in &self.verdict.checks {
            s += &format!(
                "  check {:<18} {:.6e} <= {:e}: {}\n",
                c.metric,
                c.value,
                c.limit,
                if c.passed { "pass" } else { "FAIL" }
            );
        }
        for h in &self.verdict.hints {
            s += &format!("  hint: {h}\n");
        }
        match &self.verdict.gate {
            Gate::Explicit => {}
            Gate::Default { description } => {
                s += &format!("  gate: default (docs/validation.md): {description}\n");
            }
            Gate::ReportOnly => {
                s += "report only: no verdict\n";
                return s;
            }
        }
        if self.verdict.passed {
            s += "PASS\n";
        } else {
            s += &format!("FAIL: {}\n", self.verdict.failures.join("; "));
        }
        s
    }
}

fn locations(first: &[[u32; 2]]) -> String {
    if first.is_empty() {
        return String::new();
    }
    let list: Vec<String> = first.iter().map(|[i, j]| format!("({i}, {j})")).collect();
    format!("; first at {}", list.join(", "))
}

/// Compares `candidate` against `reference` (see the [module documentation](self)).
///
/// # Errors
///
/// [`Error::Parameter`] (exit status 2 in the program) when the sizes differ (naming both),
/// an image is empty or its pixel count is not `width * height`, the mask's length is not
/// the pixel count, the mask selects no pixel, or an option is out of range (`eps` and the
/// tolerances must be finite and non-negative, `eps` positive).
pub fn compare(candidate: &Image, reference: &Image, options: &CompareOptions) -> Result<Report> {
    if candidate.width != reference.width || candidate.height != reference.height {
        return Err(Error::parameter(
            "image size",
            format!(
                "the candidate is {}x{} but the reference is {}x{}",
                candidate.width, candidate.height, reference.width, reference.height
            ),
        ));
    }
    if candidate.width == 0 || candidate.height == 0 {
        return Err(Error::parameter(
            "image size",
            format!(
                "cannot compare empty {}x{} images",
                candidate.width, candidate.height
            ),
        ));
    }
    let n = candidate.width as usize * candidate.height as usize;
    if candidate.pixels.len() != n || reference.pixels.len() != n {
        return Err(Error::parameter(
            "image size",
            format!(
                "a {}x{} image must hold {n} pixels; the candidate holds {}, the reference {}",
                candidate.width,
                candidate.height,
                candidate.pixels.len(),
                reference.pixels.len()
            ),
        ));
    }
    let tol = options.pixel_tolerance;
    for (name, v) in [
        ("pixel tolerance (abs)", tol.abs),
        ("pixel tolerance (rel)", tol.rel),
    ] {
        if !(v.is_finite() && v >= 0.0) {
            return Err(Error::parameter(
                name,
                format!("{v} must be finite and >= 0"),
            ));
        }
    }
    let mask = options.mask.as_deref();
    if let Some(m) = mask {
        if m.len() != n {
            return Err(Error::parameter(
                "mask",
                format!(
                    "the mask holds {} values but the images are {}x{} = {n} pixels",
                    m.len(),
                    candidate.width,
                    candidate.height
                ),
            ));
        }
        if !m.iter().any(|&b| b) {
            return Err(Error::parameter("mask", "the mask selects no pixel"));
        }
    }
    let selected: Vec<bool> = mask.map_or_else(|| vec![true; n], <[bool]>::to_vec);
    let (a, b) = (candidate, reference);

    let m = measure::measure(a, b, selected, options)?;

    let flip = match options.flip {
        None => None,
        Some(f) => Some(flip_report(a, b, &m.map.selected, options.domain, f)?),
    };

    let (checks, failures) = verdict::judge(
        &options.thresholds,
        verdict::Measured {
            relative_mse: m.errors.relative_mse,
            max_abs_error: m.errors.max_abs_error.map_or(0.0, |e| e.value),
            mean_abs_error: m.errors.mean_abs_error,
            rmse: m.errors.rmse,
            flip: flip.as_ref().map(|f| f.mean),
            fraction_over: m.over.fraction_over,
            compared_pixels: m.coverage.compared_pixels,
            candidate_nonfinite: &m.coverage.candidate_nonfinite,
        },
    )?;
    let passed = failures.is_empty();

    let hints = hints::hints(&hints::Signs {
        mean_ratio: m.means.mean_ratio,
        compared_pixels: m.coverage.compared_pixels,
        mean_abs_error: m.errors.mean_abs_error,
        passed: passed && options.gate != Gate::ReportOnly,
        candidate_mean: m.means.candidate_mean,
        reference_mean: m.means.reference_mean,
        channel_abs_error: m.channel_abs_error,
        lit: m.lit,
        zero_where_lit: m.zero_where_lit,
        reference_nonfinite: m.coverage.reference_nonfinite.count,
    });

    Ok(Report {
        width: a.width,
        height: a.height,
        domain: options.domain,
        coverage: m.coverage,
        means: m.means,
        errors: m.errors,
        over: m.over,
        flip,
        verdict: Verdict {
            checks,
            failures,
            hints,
            passed,
            gate: options.gate.clone(),
        },
        map: m.map,
    })
}

fn flip_report(
    a: &Image,
    b: &Image,
    selected: &[bool],
    domain: Domain,
    options: FlipOptions,
) -> Result<FlipReport> {
    // Outside the mask the candidate shows the reference, so that the mask's edge is no
    // difference.
    let mut shown = a.clone();
    for (k, s) in selected.iter().enumerate() {
        if !s {
            shown.pixels[k] = b.pixels[k];
        }
    }
    // The exposure and the mean over the compared pixels: selected, and finite in both
    // images (as every other metric).
    let compared: Vec<bool> = (0..selected.len())
        .map(|k| selected[k] && a.pixels[k].is_finite() && b.pixels[k].is_finite())
        .collect();
    let ppd = options.pixels_per_degree;
    let (map, exposure, source) = match domain {
        Domain::Linear => {
            let (e, source) = match options.exposure {
                Some(e) if e.is_finite() => (e, "given"),
                Some(e) => {
                    return Err(Error::parameter(
                        "FLIP exposure",
                        format!("{e} must be finite"),
                    ));
                }
                None => (flip::auto_exposure(b, Some(&compared)), "auto"),
            };
            (flip::flip_linear(&shown, b, e, ppd)?, Some(e), source)
        }
        Domain::Display => {
            let bytes = |img: &Image| -> Vec<u8> {
                img.pixels
                    .iter()
                    .flat_map(|p| p.to_array())
                    .map(|v| {
                        let v = if v.is_nan() { 0.0 } else { v };
                        (v * 255.0).round().clamp(0.0, 255.0) as u8
                    })
                    .collect()
            };
            let map = flip::flip_srgb8(&bytes(&shown), &bytes(b), a.width, a.height, ppd)?;
            (map, None, "display")
        }
    };
    Ok(FlipReport {
        mean: flip::mean(&map, Some(&compared)),
        exposure,
        exposure_source: source,
        pixels_per_degree: ppd,
    })
}

/// Writes the report's error map as an 8-bit PNG with its legend burnt in below it
/// ([`legend`]), atomically: the signed error `a - b` of each pixel's worst channel
/// through [`false_colour`](crate::image::png::false_colour) (red where the candidate is too bright, blue where too
/// dark, white where equal), saturated at `max` (default: [`legend::robust_scale`], the
/// 99th percentile of `|a - b|` over the compared pixels); non-finite pixels black; pixels
/// outside the mask [`legend::NO_SURFACE`] grey. The map's pixel `(i, j)` is the PNG's.
/// Returns the saturation value used.
///
/// # Errors
///
/// [`Error::Write`] naming `path` when it cannot be written; [`Error::Image`] for a report
/// without pixels.
pub fn write_error_map(report: &Report, path: &Path, max: Option<f32>) -> Result<f32> {
    let n = report.width as usize * report.height as usize;
    if n == 0 || report.map.signed_error.len() != n || report.map.selected.len() != n {
        return Err(Error::Image {
            path: path.to_path_buf(),
            message: "the report holds no error map".into(),
        });
    }
    let scale = match max {
        Some(value) => legend::Scale {
            value,
            rule: "set by --error-map-max".into(),
        },
        None => legend::robust_scale(&report.map.signed_error, &report.map.selected),
    };
    let unit = match report.domain {
        Domain::Linear => "linear units (radiance: W/(m^2 sr))",
        Domain::Display => "displayed code value / 255",
    };
    let value = scale.value;
    legend::ErrorLegend {
        title: "candidate - reference, per pixel the channel of largest |difference|".into(),
        unit: unit.into(),
        positive: "candidate brighter".into(),
        scale,
        not_measured: "masked out".into(),
    }
    .write_png(
        path,
        &report.map.signed_error,
        &report.map.selected,
        report.width,
        report.height,
    )?;
    Ok(value)
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    #[test]
    fn to_display_follows_the_preview_pipeline() {
        let img = Image {
            width: 3,
            height: 1,
            pixels: vec![Vec3::splat(0.5), Vec3::splat(2.0), Vec3::splat(f32::NAN)],
        };
        let lin = to_display(&img, 0.0, Transfer::Linear);
        assert_eq!(lin.pixels[0].x, 128.0 / 255.0);
        assert_eq!(lin.pixels[1].x, 1.0);
        assert!(lin.pixels[2].x.is_nan(), "non-finite stays non-finite");
        let inf = Image {
            width: 1,
            height: 1,
            pixels: vec![Vec3::new(f32::INFINITY, f32::NEG_INFINITY, 1.0)],
        };
        let d = to_display(&inf, 0.0, Transfer::Srgb);
        assert!(d.pixels[0].x.is_nan() && d.pixels[0].y.is_nan() && d.pixels[0].z == 1.0);
        let s = to_display(&img, -1.0, Transfer::Srgb);
        let bytes = crate::image::png::to_srgb8(&img, -1.0);
        assert_eq!(s.pixels[0].x, f32::from(bytes[0]) / 255.0);
        assert_eq!(s.pixels[1].x, f32::from(bytes[3]) / 255.0);
    }
}
