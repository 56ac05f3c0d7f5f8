//! `rsm export --recompute DIR`: `S`, `Dr` and `D` recomputed from a directory's buffers
//! (an export, or the user's own RSM and G-buffer written in the same files, possibly
//! edited), with the reference's own gathers.
//!
//! [`recompute`] reads the directory ([`super::import::read_buffers`] and, for a sampled
//! estimator, [`super::import::read_pattern`]) and writes, each file atomically, into the
//! directory or another one:
//!
//! | file | contents |
//! | --- | --- |
//! | `indirect.exr` | `S`, plain `R`, `G`, `B`: the gather of `params.json`'s `gather.estimator` (for `paper` and `unbiased`, with the directory's `pattern.bin`), W/m^2/sr, summed over the lights |
//! | `exhaustive.exr` | layers `Dr.R/G/B` (the exhaustive sum over the disc of `gather.radius_texels`: the expectation of `unbiased`) and `D.R/G/B` (the exhaustive sum over the whole map), the names of `rsm study`'s `study.exr` |
//! | `recompute.json` | the files read and written, and the three images' means |
//!
//! `params.json` is not rewritten: its `expected.mean_over_all_pixels` stays that of the
//! export's own `S`. On the buffers `rsm export` wrote, the three images equal the
//! rendered frame's to the bit.

use std::io::Write;
use std::path::{Path, PathBuf};

use serde_json::{Value, json};

use crate::error::{Error, Result};
use crate::gather::{Gatherer, SamplePattern};
use crate::image::atomic::{ensure_dir, write_atomically};
use crate::image::{Image, exr};
use crate::progress::Progress;
use crate::settings::{Estimator, GatherSettings, SingularityGuard};

use super::import::{self, Imported};

/// The images [`recompute`] made and the files it wrote.
#[derive(Clone, Debug)]
pub struct Recomputed {
    /// `S` (the directory's estimator; for a sampled one with `pattern.bin`).
    pub sampled: Image,
    /// `Dr`, the exhaustive sum over the disc.
    pub disc: Image,
    /// `D`, the exhaustive sum over the map.
    pub map: Image,
    /// `indirect.exr` (`S`).
    pub indirect_file: PathBuf,
    /// `exhaustive.exr` (`Dr`, `D`).
    pub exhaustive_file: PathBuf,
    /// `recompute.json`.
    pub report_file: PathBuf,
    /// The contents of `recompute.json`.
    pub report: Value,
}

/// One estimator's image summed over the imported lights, with `pattern` replacing the
/// pattern the settings would make (its radius is also `exhaustive-disc`'s).
fn gather_image(
    imported: &Imported,
    estimator: Estimator,
    pattern: &SamplePattern,
    name: &str,
    progress: &Progress,
) -> Result<Image> {
    let g = &imported.gbuffer;
    let d = imported.gather.min_distance;
    let settings = GatherSettings {
        samples: imported.gather.samples,
        r_max: 0.1,
        estimator,
        seed: 0,
        guard: if d > 0.0 {
            SingularityGuard::MinDistance(d)
        } else {
            SingularityGuard::None
        },
    };
    let mut sum = Image::new(g.width, g.height);
    for rsm in &imported.rsms {
        let gatherer = Gatherer::new(rsm, &settings).with_pattern(pattern.clone());
        let bar = progress.stage(name, u64::from(g.height));
        let image = gatherer.radiance_image(g, &bar);
        bar.finish();
        for (a, b) in sum.pixels.iter_mut().zip(&image?.pixels) {
            *a += *b;
        }
    }
    Ok(sum)
}

/// `S`, `Dr` and `D` of `imported`; `pattern` is required when `gather.estimator` is
/// sampled (`paper`, `unbiased`) and must hold `gather.samples` samples.
///
/// # Errors
///
/// [`Error::Parameter`] when a sampled estimator has no pattern or one of another count;
/// [`Error::Interrupted`] when cancelled.
pub fn recompute_images(
    imported: &Imported,
    pattern: Option<&SamplePattern>,
    progress: &Progress,
) -> Result<(Image, Image, Image)> {
    let radius = imported.gather.radius_texels;
    let disc_only = SamplePattern {
        xi: Vec::new(),
        offsets: Vec::new(),
        weights: Vec::new(),
        radius_texels: radius,
    };
    let dr = gather_image(
        imported,
        Estimator::ExhaustiveDisc,
        &disc_only,
        "Dr",
        progress,
    )?;
    let d = gather_image(
        imported,
        Estimator::ExhaustiveMap,
        &disc_only,
        "D",
        progress,
    )?;
    let s = match imported.gather.estimator {
        Estimator::ExhaustiveDisc => dr.clone(),
        Estimator::ExhaustiveMap => d.clone(),
        estimator if !estimator.uses_shared_pattern() => {
            return Err(Error::parameter(
                "gather.estimator",
                format!("`{estimator}` draws per pixel; only paper and unbiased read pattern.bin"),
            ));
        }
        estimator => {
            let pattern = pattern.ok_or_else(|| {
                Error::parameter(
                    "pattern.bin",
                    "a sampled estimator (gather.estimator) needs the pattern",
                )
            })?;
            if pattern.len() != imported.gather.samples as usize {
                return Err(Error::parameter(
                    "pattern.bin",
                    format!(
                        "holds {} samples, params.json's gather.samples says {}",
                        pattern.len(),
                        imported.gather.samples
                    ),
                ));
            }
            gather_image(imported, estimator, pattern, "S", progress)?
        }
    };
    Ok((s, dr, d))
}

/// Reads the buffers of `dir`, recomputes `S`, `Dr` and `D` and writes the files of the
/// [module documentation](self) into `out` (default: `dir` itself; created if needed).
///
/// # Errors
///
/// As [`import::read_buffers`] and [`import::read_pattern`] for unusable input (nothing is
/// written then), [`recompute_images`]'s, and [`Error::Write`] when a file cannot be
/// written.
pub fn recompute(dir: &Path, out: Option<&Path>, progress: &Progress) -> Result<Recomputed> {
    let imported = import::read_buffers(dir)?;
    let pattern = if imported.gather.estimator.uses_shared_pattern() {
        Some(import::read_pattern(dir, imported.gather.radius_texels)?)
    } else {
        None
    };
    let out = out.unwrap_or(dir);
    let (sampled, disc, map) = recompute_images(&imported, pattern.as_ref(), progress)?;
    ensure_dir(out)?;
    progress.check()?;
    let indirect_file = out.join("indirect.exr");
    exr::write_rgb(&indirect_file, &sampled, "")?;
    let exhaustive_file = out.join("exhaustive.exr");
    exr::write_layers(
        &exhaustive_file,
        disc.width,
        disc.height,
        &[
            exr::Layer::rgb("Dr", &disc.pixels),
            exr::Layer::rgb("D", &map.pixels),
        ],
    )?;
    let files: Vec<String> = std::iter::once(dir.join("params.json"))
        .chain(std::iter::once(dir.join("gbuffer.exr")))
        .chain(imported.rsm_files.iter().cloned())
        .chain(pattern.is_some().then(|| dir.join("pattern.bin")))
        .map(|p| p.display().to_string())
        .collect();
    // Means over the pixels that see a surface, as every command reports them.
    let covered = imported.gbuffer.covered();
    let mean = |image: &Image| crate::study::metrics::mean(image, Some(&covered));
    let report = json!({
        "format": "rsm-export recompute",
        "version": super::FORMAT_VERSION,
        "read": files,
        "estimator": imported.gather.estimator.name(),
        "samples": pattern.as_ref().map(SamplePattern::len),
        "radius_texels": imported.gather.radius_texels,
        "min_distance": imported.gather.min_distance,
        "written": {
            "S": {"file": "indirect.exr", "layer": "", "mean": mean(&sampled)?},
            "Dr": {"file": "exhaustive.exr", "layer": "Dr", "mean": mean(&disc)?},
            "D": {"file": "exhaustive.exr", "layer": "D", "mean": mean(&map)?},
        },
        "mean_over": "the pixels that see a surface (coverage.Z)",
        "covered_pixels": covered.iter().filter(|&&c| c).count(),
        "units": "indirect outgoing radiance, W/m^2/sr, linear RGB, summed over the lights",
    });
    let report_file = out.join("recompute.json");
    let text = serde_json::to_string_pretty(&report)
        .map_err(|e| Error::write(&report_file, std::io::Error::other(e.to_string())))?;
    write_atomically(&report_file, |f| {
        f.write_all(text.as_bytes())?;
        f.write_all(b"\n")
    })?;
    Ok(Recomputed {
        sampled,
        disc,
        map,
        indirect_file,
        exhaustive_file,
        report_file,
        report,
    })
}
