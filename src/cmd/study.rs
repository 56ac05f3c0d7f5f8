//! `rsm study` (and `rsm` with no command): the error study, `S` against the ground truth
//! with the error split into its causes.

use std::path::PathBuf;
use std::time::Instant;

use clap::Args;
use serde_json::json;

use rsm_reference::error::{Error, Result};
use rsm_reference::progress::Progress;
use rsm_reference::settings::Settings;
use rsm_reference::study::decomposition::{self, StudySettings};
use rsm_reference::study::report;
use rsm_reference::trace::MAX_SPP;

use super::{
    GatherArgs, GuardArgs, JsonArgs, MapArgs, Overrides, SceneArgs, TevArgs, Uses, check_exposure,
    load, parameters_json_with_reference, path_str, print_parameters_with_reference, stage_log,
    stages_json, thread_pool, without_threads,
};

/// The path-traced ground truth's options (`reference`, `study`).
#[derive(Args, Debug, Clone)]
pub struct TruthArgs {
    /// Ground-truth samples per pixel for T and U (at least 2; split into two independent
    /// halves for the noise estimate).
    #[arg(long, default_value_t = 64)]
    pub spp: u32,
    /// Seed of the ground truth's random numbers.
    #[arg(long, default_value_t = 1)]
    pub reference_seed: u64,
    #[arg(long, value_name = "center|box", help = super::flag_help("pixel-filter"))]
    pub pixel_filter: Option<String>,
}

impl Default for TruthArgs {
    fn default() -> Self {
        TruthArgs {
            spp: 64,
            reference_seed: 1,
            pixel_filter: None,
        }
    }
}

impl TruthArgs {
    /// The study's settings of these options, with the previews' `exposure` (stops) and
    /// the run's pixel filter (`--pixel-filter` is applied to `run` by [`Overrides`]).
    pub fn settings(&self, exposure: Option<f32>, run: &Settings) -> Result<StudySettings> {
        if self.spp < 2 || self.spp > MAX_SPP {
            return Err(Error::parameter(
                "--spp",
                format!("{} is out of range 2..={MAX_SPP}", self.spp),
            ));
        }
        check_exposure(exposure)?;
        Ok(StudySettings {
            spp: self.spp,
            seed: self.reference_seed,
            exposure,
            pixel_filter: run.reference.pixel_filter,
            ..StudySettings::default()
        })
    }
}

/// Options of `rsm study`, and of `rsm` with no command.
#[derive(Args, Debug, Default)]
pub struct StudyArgs {
    #[command(flatten)]
    pub scene: SceneArgs,
    #[command(flatten)]
    pub map: MapArgs,
    #[command(flatten)]
    pub gather: GatherArgs,
    #[command(flatten)]
    pub guard: GuardArgs,
    #[command(flatten)]
    pub truth: TruthArgs,
    /// Output directory, created if needed.
    #[arg(long, default_value = "out")]
    pub out: PathBuf,
    /// Exposure of the PNG previews in stops (radiance times 2^exposure, then clamped).
    /// Default: the exposure that maps the mean luminance of T to 0.18 (also used for FLIP).
    #[arg(long, allow_negative_numbers = true)]
    pub exposure: Option<f32>,
    #[command(flatten)]
    pub json: JsonArgs,
    #[command(flatten)]
    pub tev: TevArgs,
}

/// Runs `rsm study`.
pub fn run(args: &StudyArgs, progress: &Progress) -> Result<()> {
    let pool = thread_pool(args.scene.threads)?;
    let stages = stage_log(&decomposition::STAGES, &["metrics", "write"]);
    let overrides = Overrides::new(
        &args.scene,
        Some(&args.map),
        Some(&args.gather),
        Some(&args.guard),
    )?
    .with_truth(&args.truth)?;
    let (scene, run_settings, guard) = stages.time("load", || {
        load(
            args.scene.file.as_deref(),
            &overrides,
            &args.out,
            &|name, _| report::study_writes_file(name),
        )
    })?;
    args.json.check(&guard)?;
    let settings = args.truth.settings(args.exposure, &run_settings)?;
    let threads = pool.current_num_threads();
    let quiet = args.json.on_stdout();
    let (progress, view) = args
        .tev
        .attach(progress.clone().showing(!quiet).with_stages(stages.clone()))?;
    if !quiet {
        print_parameters_with_reference(
            "study",
            &scene,
            &run_settings,
            threads,
            Uses::Gather,
            &settings,
        );
    }
    let start = Instant::now();
    let images =
        pool.install(|| decomposition::render_study(&scene, &run_settings, &settings, &progress))?;
    TevArgs::finish(view);
    let metrics = stages.time("metrics", || pool.install(|| images.metrics(&settings)))?;
    let seconds = start.elapsed().as_secs_f64();
    let parameters =
        parameters_json_with_reference(&scene, &run_settings, threads, Uses::Gather, &settings);
    let files = stages.time("write", || {
        report::write_study(
            &images,
            &metrics,
            &settings,
            &scene.source,
            &without_threads(&parameters),
            &args.out,
        )
    })?;
    let (stage_seconds, stage_names) = stages_json(&stages);
    args.json.emit(&json!({
        "scene": scene.source,
        "parameters": parameters,
        "seconds": stage_seconds,
        "stages": stage_names,
        "metrics": metrics,
        "outputs": {
            "exr": path_str(&files.exr),
            "metrics": path_str(&files.metrics),
            "report": path_str(&files.report),
        },
    }))?;
    if quiet {
        return Ok(());
    }
    say!(
        "error split over {} covered pixels (mean radiance, W/m^2/sr; share of mean(T)):",
        metrics.covered_pixels
    );
    for t in &metrics.terms {
        let mean = (t.mean[0] + t.mean[1] + t.mean[2]) / 3.0;
        say!(
            "  {:<15} {:<7} {:>+11.4e}  {:>+8.2}%  (noise floor {:.1e}, rel. MSE {:.3e})",
            t.name,
            t.expression,
            mean,
            100.0 * t.share_of_t,
            t.noise_floor,
            t.relative_mse
        );
    }
    say!(
        "  interpolation recomputed {:.2}% of the pixels; study took {seconds:.1} s",
        100.0 * metrics.recomputed_fraction
    );
    say!("wrote:");
    say!("  {}", files.exr.display());
    say!("  {}", files.metrics.display());
    say!("  {}", files.report.display());
    say!("  {} PNG files in {}", files.pngs.len(), args.out.display());
    Ok(())
}
