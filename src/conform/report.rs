//! What `rsm conform` prints and writes: the verdict in words, the JSON report, the maps.

use std::io::Write;
use std::path::{Path, PathBuf};

use serde_json::{Value, json};

use crate::conform::verdict::Outcome;
use crate::error::Result;
use crate::image::atomic::{ensure_dir, write_atomically};
use crate::image::{exr, png};

/// The verdict.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verdict {
    /// Consistent with the expectation at the chosen level.
    Pass,
    /// A test rejects.
    Fail,
    /// `--report-only`: figures without a verdict.
    ReportOnly,
}

impl Verdict {
    /// `"pass"`, `"fail"` or `"report-only"`.
    pub fn name(self) -> &'static str {
        match self {
            Verdict::Pass => "pass",
            Verdict::Fail => "fail",
            Verdict::ReportOnly => "report-only",
        }
    }
}

/// What the run was asked, for the report.
#[derive(Clone, Debug, PartialEq)]
pub struct RunInfo {
    /// The export directory.
    pub export: PathBuf,
    /// The candidate frames.
    pub candidates: Vec<PathBuf>,
    /// `unbiased` or `paper`.
    pub estimator: &'static str,
    /// `uniform-disc` or `polar`.
    pub density: &'static str,
    /// `per-pixel` or `shared`.
    pub pattern: &'static str,
    /// Samples per pixel per frame.
    pub samples: u32,
    /// The level.
    pub alpha: f64,
}

/// The global ratio in words: "0.60% +- 0.20% below the expectation" (95% interval).
pub fn ratio_words(ratio: f64, standard_error: f64) -> String {
    let dev = 100.0 * (ratio - 1.0);
    let half = 100.0 * 1.959_963_985 * standard_error;
    let side = if dev >= 0.0 { "above" } else { "below" };
    if half.is_finite() {
        format!(
            "{:.2}% +- {:.2}% {side} the expectation (95% interval)",
            dev.abs(),
            half
        )
    } else {
        format!("{:.2}% {side} the expectation (no interval)", dev.abs())
    }
}

/// The human-readable summary.
pub fn summary(info: &RunInfo, outcome: &Outcome, verdict: Verdict) -> String {
    let mut s = String::new();
    let g = &outcome.global;
    s += &format!(
        "tested {} pixels, {} frame(s) of {} samples, {} weights, {} density, {} pattern\n",
        outcome.pixels_tested,
        outcome.frames,
        info.samples,
        info.estimator,
        info.density,
        info.pattern
    );
    s += &format!(
        "  mean candidate   ({:.6e}, {:.6e}, {:.6e})\n  mean expectation ({:.6e}, {:.6e}, {:.6e})\n",
        outcome.means.0.x,
        outcome.means.0.y,
        outcome.means.0.z,
        outcome.means.1.x,
        outcome.means.1.y,
        outcome.means.1.z
    );
    s += &format!(
        "  global ratio     {:.6}: your image is {}\n  plain sum ratio  {:.6}\n",
        g.ratio,
        ratio_words(g.ratio, g.standard_error),
        outcome.plain_ratio
    );
    if g.judged {
        s += &format!(
            "  global test      z {:.2}, p {:.3e} (variance from the {}), level {:.3e}: {}\n",
            g.z,
            g.p,
            g.variance_from,
            0.5 * info.alpha,
            if g.rejects { "reject" } else { "consistent" }
        );
    } else {
        s += "  global test      cannot judge: one frame of a pattern shared by all pixels \
              moves the whole image together; give two or more frames\n";
    }
    s += &format!(
        "  per pixel        {} failing (correction {}, level {:.3e}); smallest p {:.3e}\n",
        outcome.failing_pixels, outcome.correction, outcome.pixel_alpha, outcome.min_p
    );
    if outcome.non_finite_pixels > 0 {
        s += &format!(
            "  non-finite       {} pixels are NaN or infinite\n",
            outcome.non_finite_pixels
        );
    }
    if let Some(v) = &outcome.frame_variance {
        let note = if !v.disagree {
            "agrees with the model"
        } else if v.ratio < 1.0 {
            "below the i.i.d. model: expected of a stratified or low-discrepancy pattern"
        } else {
            "ABOVE the i.i.d. model: the samples are fewer or noisier than --samples says, \
             so the tests above understate the noise"
        };
        s += &format!(
            "  frame variance   {:.3} +- {:.3} of the model's: {note}\n",
            v.ratio, v.standard_error
        );
    }
    s += match verdict {
        Verdict::Pass => "PASS\n",
        Verdict::Fail => "FAIL\n",
        Verdict::ReportOnly => "REPORT ONLY (no verdict)\n",
    };
    s
}

fn finite_or_null(x: f64) -> Value {
    if x.is_finite() { json!(x) } else { Value::Null }
}

/// The JSON report.
pub fn to_json(info: &RunInfo, outcome: &Outcome, verdict: Verdict, maps: &[PathBuf]) -> Value {
    let g = &outcome.global;
    json!({
        "command": "conform",
        "verdict": verdict.name(),
        "passed": verdict != Verdict::Fail,
        "export": info.export.display().to_string(),
        "candidates": info.candidates.iter().map(|p| p.display().to_string()).collect::<Vec<_>>(),
        "estimator": info.estimator,
        "density": info.density,
        "pattern": info.pattern,
        "samples": info.samples,
        "frames": outcome.frames,
        "alpha": info.alpha,
        "pixels_tested": outcome.pixels_tested,
        "mean_candidate": outcome.means.0.to_array(),
        "mean_expectation": outcome.means.1.to_array(),
        "plain_sum_ratio": finite_or_null(outcome.plain_ratio),
        "global": {
            "ratio": finite_or_null(g.ratio),
            "standard_error": finite_or_null(g.standard_error),
            "ci95": [finite_or_null(g.ratio - 1.959_963_985 * g.standard_error),
                     finite_or_null(g.ratio + 1.959_963_985 * g.standard_error)],
            "z": finite_or_null(g.z),
            "p": finite_or_null(g.p),
            "variance_from": g.variance_from,
            "judged": g.judged,
            "rejects": g.rejects,
            "level": 0.5 * info.alpha,
            "words": ratio_words(g.ratio, g.standard_error),
        },
        "per_pixel": {
            "failing": outcome.failing_pixels,
            "non_finite": outcome.non_finite_pixels,
            "correction": outcome.correction,
            "level": outcome.pixel_alpha,
            "min_p": outcome.min_p,
        },
        "frame_variance": outcome.frame_variance.as_ref().map(|v| json!({
            "ratio": finite_or_null(v.ratio),
            "standard_error": finite_or_null(v.standard_error),
            "disagree": v.disagree,
        })),
        "maps": maps.iter().map(|p| p.display().to_string()).collect::<Vec<_>>(),
    })
}

/// Writes `z.exr`, `z.png` (signed, saturated at +-5), `pvalue.exr` and `pvalue.png`
/// (`-log10 p`, saturated at 10) into `dir`; returns the paths.
///
/// # Errors
///
/// [`crate::Error::Write`] when a file cannot be written.
pub fn write_maps(dir: &Path, width: u32, height: u32, outcome: &Outcome) -> Result<Vec<PathBuf>> {
    ensure_dir(dir)?;
    let z = dir.join("z.exr");
    exr::write_layers(&z, width, height, &[exr::Layer::depth("z", &outcome.z)])?;
    let zp = dir.join("z.png");
    png::write_error_map(&zp, &outcome.z, width, height, 5.0)?;
    let p = dir.join("pvalue.exr");
    exr::write_layers(&p, width, height, &[exr::Layer::depth("p", &outcome.p)])?;
    let lp: Vec<f32> = outcome
        .p
        .iter()
        .map(|&v| {
            if v.is_nan() {
                f32::NAN
            } else {
                -v.max(1e-30).log10()
            }
        })
        .collect();
    let pp = dir.join("pvalue.png");
    png::write_error_map(&pp, &lp, width, height, 10.0)?;
    Ok(vec![z, zp, p, pp])
}

/// Writes `value` as pretty JSON to `path`.
///
/// # Errors
///
/// [`crate::Error::Write`] when the file cannot be written.
pub fn write_json(path: &Path, value: &Value) -> Result<()> {
    let text = serde_json::to_string_pretty(value)
        .map_err(|e| crate::Error::write(path, std::io::Error::other(e.to_string())))?;
    write_atomically(path, |f| {
        f.write_all(text.as_bytes())?;
        f.write_all(b"\n")
    })
}
