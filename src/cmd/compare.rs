//! `rsm compare`: an image against a reference, with a verdict.

use std::path::PathBuf;

use clap::Args;
use serde_json::json;

use rsm_reference::compare::{self, CompareOptions, FlipOptions, Thresholds, Transfer, layers};
use rsm_reference::error::{Error, Result};
use rsm_reference::image::atomic::OutputGuard;

use super::{JsonArgs, path_str};

/// Options of `rsm compare`.
#[derive(Args, Debug)]
pub struct CompareArgs {
    /// The image to check: an EXR (linear radiance) or an 8-bit PNG.
    pub candidate: PathBuf,
    /// The reference: an EXR (for example `rsm export`'s indirect.exr) or an 8-bit PNG.
    pub reference: PathBuf,
    /// The EXR layer (channel prefix LAYER.R/G/B) to read from both files; "" for plain
    /// R, G, B. Default: plain R, G, B, or the file's only RGB layer.
    #[arg(long)]
    pub layer: Option<String>,
    /// The candidate's EXR layer (overrides --layer).
    #[arg(long)]
    pub candidate_layer: Option<String>,
    /// The reference's EXR layer (overrides --layer).
    #[arg(long)]
    pub reference_layer: Option<String>,
    /// How a PNG was made from radiance: exposure in stops (L * 2^exposure, then clamped
    /// to [0, 1]); an EXR compared with a PNG is tone-mapped the same way. Also the FLIP
    /// exposure for two EXRs (default there: the reference's mean luminance to 0.18).
    #[arg(long, allow_negative_numbers = true)]
    pub exposure: Option<f32>,
    /// How a PNG was made from radiance: srgb (the sRGB curve, as `rsm render`'s previews)
    /// or linear (round(255 v)).
    #[arg(long, default_value = "srgb")]
    pub transfer: String,
    /// Compare only the pixels where this image (EXR or PNG, same size) is nonzero, for
    /// example `rsm export`'s gbuffer.exr (its coverage.Z channel).
    #[arg(long)]
    pub mask: Option<PathBuf>,
    /// The mask's EXR channel (default: coverage.Z, the only channel, R or Y).
    #[arg(long, requires = "mask")]
    pub mask_channel: Option<String>,
    /// eps of the relative MSE mean((a-b)^2 / (b^2 + eps)), in the images' unit squared.
    #[arg(long, default_value_t = 1e-2)]
    pub eps: f64,
    /// Per-pixel tolerance, absolute part, in the images' unit: a pixel is over when some
    /// channel has |a - b| > pixel_abs + pixel_rel * |b|. Default: 1e-6 with explicit
    /// limits; otherwise the default gate's (1e-7 for radiance, 1.5/255 for display values).
    #[arg(long)]
    pub pixel_abs: Option<f64>,
    /// Per-pixel tolerance, relative part, a fraction of |b| (see --pixel-abs). Default:
    /// 1e-3 with explicit limits; otherwise the default gate's (1e-4 for radiance, 0 for
    /// display values).
    #[arg(long)]
    pub pixel_rel: Option<f64>,
    /// Pass/fail on the relative MSE: the same as --max-rel-mse.
    #[arg(long)]
    pub tolerance: Option<f64>,
    /// Fail when the relative MSE exceeds this.
    #[arg(long)]
    pub max_rel_mse: Option<f64>,
    /// Fail when any channel of any pixel differs by more than this.
    #[arg(long)]
    pub max_abs: Option<f64>,
    /// Fail when the mean absolute error exceeds this.
    #[arg(long)]
    pub max_mean_abs: Option<f64>,
    /// Fail when the RMSE exceeds this.
    #[arg(long)]
    pub max_rmse: Option<f64>,
    /// Fail when the mean FLIP exceeds this (in [0, 1]).
    #[arg(long, conflicts_with = "no_flip")]
    pub max_flip: Option<f64>,
    /// Fail when more than this fraction of the compared pixels is over the per-pixel
    /// tolerance (0: none may be).
    #[arg(long)]
    pub max_fraction_over: Option<f64>,
    /// Print the figures without a verdict: exit 0 unless the input is unusable (2). Refused
    /// with a limit (--tolerance, --max-*). Without it and without limits, the default gate
    /// of docs/validation.md decides (radiance: at most 0.1% of the pixels over
    /// 1e-7 + 1e-4 |b| and a relative MSE of at most 1e-8; display values: at most 0.1% of
    /// the pixels off by more than one code value, none by more than 8); any limit
    /// replaces that gate entirely.
    #[arg(long)]
    pub report_only: bool,
    /// Skip FLIP.
    #[arg(long)]
    pub no_flip: bool,
    /// FLIP's viewing condition in pixels per degree.
    #[arg(long, default_value_t = 67.0, conflicts_with = "no_flip")]
    pub pixels_per_degree: f32,
    #[command(flatten)]
    pub json: JsonArgs,
    /// Write a false-colour PNG of the signed error (red: candidate too bright, blue: too
    /// dark, white: equal, black: NaN/inf, grey: masked out), its legend (colour bar,
    /// scale, unit) below the map.
    #[arg(long)]
    pub error_map: Option<PathBuf>,
    /// The error map's saturation value, > 0, in the images' unit (default: the 99th
    /// percentile of the absolute error over the compared pixels).
    #[arg(long, requires = "error_map")]
    pub error_map_max: Option<f32>,
}

/// Runs `rsm compare`; `Ok(passed)`. Nothing is written when an error is returned.
pub fn run(args: &CompareArgs) -> Result<bool> {
    let given = Thresholds {
        max_rel_mse: args.max_rel_mse.or(args.tolerance),
        max_abs: args.max_abs,
        max_mean_abs: args.max_mean_abs,
        max_rmse: args.max_rmse,
        max_flip: args.max_flip,
        max_fraction_over: args.max_fraction_over,
    };
    if args.report_only && given != Thresholds::default() {
        return Err(Error::parameter(
            "--report-only",
            "gives the figures without a verdict; it cannot be combined with a limit \
             (--tolerance, --max-rel-mse, --max-abs, --max-mean-abs, --max-rmse, --max-flip, \
             --max-fraction-over)",
        ));
    }
    if args.tolerance.is_some() && args.max_rel_mse.is_some() {
        return Err(Error::parameter(
            "--tolerance",
            "is the same as --max-rel-mse; give one of them",
        ));
    }
    let transfer = Transfer::from_name(&args.transfer).ok_or_else(|| {
        Error::parameter(
            "--transfer",
            format!(
                "unknown transfer `{}`; expected srgb or linear",
                args.transfer
            ),
        )
    })?;
    super::check_exposure(args.exposure)?;
    if let Some(m) = args.error_map_max
        && !(m.is_finite() && m > 0.0)
    {
        return Err(Error::parameter(
            "--error-map-max",
            format!("{m} must be positive and finite"),
        ));
    }
    if !args.no_flip {
        rsm_reference::study::flip::check_pixels_per_degree(args.pixels_per_degree)?;
    }
    // No output replaces an input or a special file (FIFO, device): checked before the work.
    let inputs = [
        Some(&args.candidate),
        Some(&args.reference),
        args.mask.as_ref(),
    ];
    let guard = OutputGuard::new(inputs.into_iter().flatten());
    args.json.check(&guard)?;
    if let Some(path) = &args.error_map {
        guard.check(path)?;
    }
    let c_layer = args.candidate_layer.as_deref().or(args.layer.as_deref());
    let r_layer = args.reference_layer.as_deref().or(args.layer.as_deref());
    if c_layer.is_none()
        && r_layer.is_none()
        && layers::is_buffer_export(&args.candidate)?
        && layers::is_buffer_export(&args.reference)?
    {
        return run_layers(args, given);
    }
    let (candidate, reference, domain) = compare::load_pair(
        (&args.candidate, c_layer),
        (&args.reference, r_layer),
        args.exposure.unwrap_or(0.0),
        transfer,
    )?;
    let mask = match &args.mask {
        Some(p) => Some(compare::load_mask(
            p,
            args.mask_channel.as_deref(),
            candidate.width,
            candidate.height,
        )?),
        None => None,
    };
    let (pixel_tolerance, thresholds, gate) = compare::choose_gate(
        domain,
        given,
        args.report_only,
        args.pixel_abs,
        args.pixel_rel,
    );
    let options = CompareOptions {
        domain,
        eps: args.eps,
        pixel_tolerance,
        mask,
        thresholds,
        gate,
        flip: (!args.no_flip).then_some(FlipOptions {
            exposure: args.exposure,
            pixels_per_degree: args.pixels_per_degree,
        }),
        max_locations: 10,
    };
    let report = compare::compare(&candidate, &reference, &options)?;
    let mut document =
        serde_json::to_value(&report).map_err(|e| Error::parameter("report", e.to_string()))?;
    if let Some(map) = document.as_object_mut() {
        map.insert("candidate".into(), json!(path_str(&args.candidate)));
        map.insert("reference".into(), json!(path_str(&args.reference)));
        if args.report_only {
            map.insert("passed".into(), serde_json::Value::Null);
        }
    }
    if let Some(path) = &args.error_map {
        let max = compare::write_error_map(&report, path, args.error_map_max)?;
        if let Some(map) = document.as_object_mut() {
            map.insert(
                "error_map".into(),
                json!({"file": path_str(path), "saturation": max}),
            );
        }
    }
    args.json.emit(&document)?;
    if !args.json.on_stdout() {
        say!(
            "rsm compare: {} against {}",
            args.candidate.display(),
            args.reference.display()
        );
        use std::io::Write as _;
        let _ = write!(std::io::stdout(), "{}", report.summary());
    }
    Ok(args.report_only || report.passed())
}

/// Two RSM or two G-buffer exports (detected by their layer names): compared layer by
/// layer with the tolerances of `compare::layers`; the image options do not apply.
fn run_layers(args: &CompareArgs, given: Thresholds) -> Result<bool> {
    let image_only = [
        ("--mask", args.mask.is_some()),
        ("--error-map", args.error_map.is_some()),
        ("--pixel-abs", args.pixel_abs.is_some()),
        ("--pixel-rel", args.pixel_rel.is_some()),
        ("--exposure", args.exposure.is_some()),
        ("--tolerance, --max-*", given != Thresholds::default()),
    ];
    if let Some((flag, _)) = image_only.iter().find(|f| f.1) {
        return Err(Error::parameter(
            *flag,
            "applies to images; two RSM or G-buffer exports are compared layer by layer with \
             the tolerances of docs/validation.md (give --layer to compare one RGB layer as an \
             image)",
        ));
    }
    let candidate = layers::read(&args.candidate)?;
    let reference = layers::read(&args.reference)?;
    let report = layers::compare_layers(&candidate, &reference, &Default::default())?;
    let mut document =
        serde_json::to_value(&report).map_err(|e| Error::parameter("report", e.to_string()))?;
    if let Some(map) = document.as_object_mut() {
        map.insert("mode".into(), json!("layers"));
        map.insert("candidate".into(), json!(path_str(&args.candidate)));
        map.insert("reference".into(), json!(path_str(&args.reference)));
        if args.report_only {
            map.insert("passed".into(), serde_json::Value::Null);
        }
    }
    args.json.emit(&document)?;
    if !args.json.on_stdout() {
        say!(
            "rsm compare: {} against {}",
            args.candidate.display(),
            args.reference.display()
        );
        let summary = report.summary();
        let summary = if args.report_only {
            summary
                .trim_end_matches("PASS")
                .trim_end_matches("FAIL")
                .to_string()
                + "report only: no verdict"
        } else {
            summary
        };
        say!("{summary}");
    }
    Ok(args.report_only || report.passed)
}
