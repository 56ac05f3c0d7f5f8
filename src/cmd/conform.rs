//! `rsm conform`: candidate frames of a GPU gather with its own sampling against the exact
//! per-pixel expectation and variance.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;

use rsm_reference::conform::{self, Correction, Density, PatternSharing, SampledEstimator};
use rsm_reference::error::{Error, Result};
use rsm_reference::image::atomic::OutputGuard;

use super::JsonArgs;

/// `rsm conform`'s arguments (docs/conformance.md).
#[derive(Args, Debug)]
pub struct ConformArgs {
    /// The export directory written by `rsm export` (its G-buffer, RSMs and params.json).
    pub export: PathBuf,
    /// One or more candidate frames (EXR, linear radiance, plain R, G, B), each made with an
    /// independent pattern; their mean is tested.
    #[arg(required = true)]
    pub candidates: Vec<PathBuf>,
    /// Samples per pixel in each frame, K.
    #[arg(long)]
    pub samples: u32,
    /// The candidate's weights: unbiased (inverse density) or paper (xi1^2).
    #[arg(long, default_value = "unbiased", value_parser = ["unbiased", "paper"])]
    pub estimator: String,
    /// The density of the candidate's sample points over the disc: uniform-disc or polar
    /// (r = R xi1, theta = 2 pi xi2).
    #[arg(long, value_parser = ["uniform-disc", "polar"])]
    pub density: String,
    /// How the pattern is shared: per-pixel (own rotation per pixel) or shared (one
    /// pattern for all pixels; the global test then needs two or more frames).
    #[arg(long, default_value = "per-pixel", value_parser = ["per-pixel", "shared"])]
    pub pattern: String,
    /// The false-alarm rate of the verdict, in (0, 1).
    #[arg(long, default_value_t = 0.01)]
    pub alpha: f64,
    /// The correction over pixels: bh (Benjamini-Hochberg) or holm-sidak.
    #[arg(long, default_value = "bh", value_parser = ["bh", "holm-sidak"])]
    pub correction: String,
    /// Print the figures without a verdict (exit 0): for denoised or filtered images.
    #[arg(long)]
    pub report_only: bool,
    #[command(flatten)]
    pub json: JsonArgs,
    /// Write report.json and the z and p-value maps (EXR and PNG) into this directory.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Runs `rsm conform` and returns its exit status: 0 pass (or `--report-only`), 1 fail, 2
/// unusable input, 3 when an output cannot be written.
pub fn run(args: &ConformArgs) -> ExitCode {
    match verdict(args) {
        Ok(conform::Verdict::Fail) => ExitCode::from(1),
        Ok(_) => ExitCode::SUCCESS,
        Err(e) => {
            complain!("error: {e}");
            let code = match e {
                Error::Write { .. } => 3,
                e => e.exit_code().clamp(1, 255) as u8,
            };
            ExitCode::from(code)
        }
    }
}

fn verdict(args: &ConformArgs) -> Result<conform::Verdict> {
    let options = conform::ConformOptions {
        export: args.export.clone(),
        candidates: args.candidates.clone(),
        estimator: if args.estimator == "paper" {
            SampledEstimator::Paper
        } else {
            SampledEstimator::Unbiased
        },
        density: if args.density == "polar" {
            Density::Polar
        } else {
            Density::UniformDisc
        },
        tests: conform::TestOptions {
            samples: args.samples,
            alpha: args.alpha,
            correction: if args.correction == "holm-sidak" {
                Correction::HolmSidak
            } else {
                Correction::BenjaminiHochberg
            },
            pattern: if args.pattern == "shared" {
                PatternSharing::Shared
            } else {
                PatternSharing::PerPixel
            },
        },
        report_only: args.report_only,
        out: args.out.clone(),
    };
    // No report replaces a candidate frame or a file of the export (checked before the work).
    let guard = OutputGuard::new(args.candidates.iter());
    args.json.check(&guard)?;
    let run = conform::run(&options)?;
    args.json.emit(&run.json)?;
    if !args.json.on_stdout() {
        say!("rsm conform: {}", args.export.display());
        use std::io::Write as _;
        let _ = write!(std::io::stdout(), "{}", run.summary);
    }
    Ok(run.verdict)
}
