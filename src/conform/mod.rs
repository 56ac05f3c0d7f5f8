//! Statistical conformance of any sampled RSM gather, whatever its pattern.
//!
//! An implementation that draws its own samples (its own pattern, rotation, count or number
//! of accumulated frames) cannot match the reference's `S` pixel for pixel; it can match its
//! *distribution*. This module computes, from the exported inputs, each pixel's exact
//! expectation and one-sample variance ([`moments`], `radial`) and tests candidate frames
//! against them (`stats`, [`verdict`]), with a report ([`report`]); [`run`] does all of it
//! for `rsm conform`. docs/conformance.md derives every formula and states what each test
//! assumes.

pub mod input;
pub mod moments;
pub(crate) mod radial;
pub mod report;
pub(crate) mod stats;
pub mod verdict;

use std::path::{Path, PathBuf};

use serde_json::Value;

use crate::error::{Error, Result};
use crate::image::{Image, exr};

pub use input::{ConformInput, read_export};
pub use moments::{Density, PixelMoments, SampledEstimator, pixel_moments};
pub use report::Verdict;
pub use verdict::{Correction, Outcome, PatternSharing, TestOptions, evaluate};

/// What `rsm conform` is asked.
#[derive(Clone, Debug, PartialEq)]
pub struct ConformOptions {
    /// The export directory (`rsm export`).
    pub export: PathBuf,
    /// The candidate frames (EXR, plain `R`, `G`, `B`, the export's size).
    pub candidates: Vec<PathBuf>,
    /// The candidate's weights.
    pub estimator: SampledEstimator,
    /// The candidate's sampling density.
    pub density: Density,
    /// The tests' options (samples per frame, level, correction, pattern sharing).
    pub tests: TestOptions,
    /// Figures only, no verdict.
    pub report_only: bool,
    /// Where to write the maps and `report.json` (none: nothing written).
    pub out: Option<PathBuf>,
}

/// What [`run`] found.
#[derive(Clone, Debug)]
pub struct ConformRun {
    /// The verdict.
    pub verdict: Verdict,
    /// The tests' figures.
    pub outcome: Outcome,
    /// The human-readable summary.
    pub summary: String,
    /// The JSON report.
    pub json: Value,
}

/// Reads the export and the candidates, computes the moments, runs the tests and (with
/// `out`) writes `report.json`, `z.exr`, `z.png`, `pvalue.exr` and `pvalue.png`.
///
/// # Errors
///
/// [`Error::Parameter`] for bad options (no candidate, `samples` 0, `alpha` outside
/// (0, 1)); [`Error::Read`] / [`Error::Image`] naming the file for an unreadable or
/// malformed export or candidate (a candidate of the wrong size included);
/// [`Error::Write`] when an output cannot be written.
pub fn run(options: &ConformOptions) -> Result<ConformRun> {
    if options.candidates.is_empty() {
        return Err(Error::parameter(
            "CANDIDATE",
            "give at least one candidate frame",
        ));
    }
    if options.tests.samples == 0 {
        return Err(Error::parameter("--samples", "must be at least 1"));
    }
    let alpha = options.tests.alpha;
    if !(alpha > 0.0 && alpha < 1.0) {
        return Err(Error::parameter("--alpha", "must lie in (0, 1)"));
    }
    let input = read_export(&options.export)?;
    let (w, h) = (input.receivers.width, input.receivers.height);
    let mut frames = Vec::new();
    for path in &options.candidates {
        let image = read_candidate(path)?;
        if image.width != w || image.height != h {
            return Err(Error::Image {
                path: path.clone(),
                message: format!("is {}x{}, the export is {w}x{h}", image.width, image.height),
            });
        }
        frames.push(image);
    }
    let moments = pixel_moments(&input, options.estimator, options.density);
    let outcome = evaluate(&moments, &frames, &options.tests);
    let verdict = if options.report_only {
        Verdict::ReportOnly
    } else if outcome.passed() {
        Verdict::Pass
    } else {
        Verdict::Fail
    };
    let info = report::RunInfo {
        export: options.export.clone(),
        candidates: options.candidates.clone(),
        estimator: options.estimator.name(),
        density: options.density.name(),
        pattern: options.tests.pattern.name(),
        samples: options.tests.samples,
        alpha,
    };
    let mut maps = Vec::new();
    if let Some(dir) = &options.out {
        maps = report::write_maps(dir, w, h, &outcome)?;
    }
    let json = report::to_json(&info, &outcome, verdict, &maps);
    if let Some(dir) = &options.out {
        report::write_json(&dir.join("report.json"), &json)?;
    }
    Ok(ConformRun {
        verdict,
        summary: report::summary(&info, &outcome, verdict),
        outcome,
        json,
    })
}

/// Reads a candidate frame: an EXR with plain `R`, `G`, `B` (or its only RGB layer).
///
/// # Errors
///
/// As [`exr::read_rgb`].
pub fn read_candidate(path: &Path) -> Result<Image> {
    exr::read_rgb(path, None)
}
