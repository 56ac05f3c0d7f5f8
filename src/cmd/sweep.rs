//! `rsm sweep`: the error study over a grid of parameters.

use std::path::PathBuf;
use std::time::Instant;

use clap::Args;
use serde_json::json;

use rsm_reference::error::{Error, Result};
use rsm_reference::progress::Progress;
use rsm_reference::study::report;
use rsm_reference::study::sweep::{self, SweepSettings, Vary};

use super::study::TruthArgs;
use super::{
    GatherArgs, GuardArgs, JsonArgs, MapArgs, Overrides, SceneArgs, TevArgs, Uses, load,
    parameters_json_with_reference, path_str, print_parameters_with_reference, stage_log,
    stages_json, thread_pool, without_threads,
};

/// Options of `rsm sweep`. The scene's and the gather's options fix what no `--vary`
/// varies; without --width and --height the image is 320 pixels wide, keeping the camera's
/// aspect.
#[derive(Args, Debug)]
pub struct SweepArgs {
    #[command(flatten)]
    pub scene: SceneArgs,
    #[command(flatten)]
    pub map: MapArgs,
    #[command(flatten)]
    pub gather: GatherArgs,
    #[command(flatten)]
    pub guard: GuardArgs,
    /// Output directory, created if needed.
    #[arg(long, default_value = "out/sweep")]
    pub out: PathBuf,
    /// A parameter to vary and its values, NAME=V1,V2,... (repeatable; the sweep is the
    /// cartesian product). NAME is one of samples, rsm-size, r-max, estimator (any sampled
    /// one: paper, unbiased, hammersley, blue-noise, flux-importance, babylon, fwog), seed,
    /// interp-factor, interp-normal (degrees), interp-distance (fraction of the scene's
    /// diagonal), interp-min. Default: samples=16,64,256,1024. Besides sweep.csv, the sweep
    /// writes the estimator table (estimators.csv, estimators.md).
    #[arg(long = "vary", value_name = "NAME=V1,V2,...")]
    pub vary: Vec<String>,
    /// Ground-truth samples per pixel for T and U (at least 2).
    #[arg(long, default_value_t = 32)]
    pub spp: u32,
    /// Seed of the ground truth's random numbers.
    #[arg(long, default_value_t = 1)]
    pub reference_seed: u64,
    #[command(flatten)]
    pub json: JsonArgs,
    #[command(flatten)]
    pub tev: TevArgs,
}

/// Runs `rsm sweep`.
pub fn run(args: &SweepArgs, progress: &Progress) -> Result<()> {
    let pool = thread_pool(args.scene.threads)?;
    let stages = stage_log(&sweep::STAGES, &["write"]);
    let overrides = Overrides::new(
        &args.scene,
        Some(&args.map),
        Some(&args.gather),
        Some(&args.guard),
    )?;
    let (mut scene, base, guard) = stages.time("load", || {
        load(
            args.scene.file.as_deref(),
            &overrides,
            &args.out,
            &|name, _| report::sweep_writes_file(name),
        )
    })?;
    args.json.check(&guard)?;
    if args.scene.width.is_none() && args.scene.height.is_none() {
        scene.camera = scene.camera.resized_to_width(
            320,
            "rsm sweep renders 320 pixels wide unless --width or --height is given",
        )?;
    }
    let varies = if args.vary.is_empty() {
        vec![Vary::parse("samples=16,64,256,1024")?]
    } else {
        args.vary
            .iter()
            .map(|v| Vary::parse(v))
            .collect::<Result<Vec<_>>>()?
    };
    // A flag for a parameter that is also varied would do nothing.
    for v in &varies {
        let name = v.parameter.name();
        if overrides.sets(name) {
            return Err(Error::parameter(
                format!("--{name}"),
                format!(
                    "is also varied (--vary {name}=...): the flag fixes a parameter only where \
                     it is not varied; give one of them"
                ),
            ));
        }
    }
    let study = TruthArgs {
        spp: args.spp,
        reference_seed: args.reference_seed,
        pixel_filter: None,
    }
    .settings(None, &base)?;
    let points = sweep::configurations(&base, &scene.lights, &varies)?.len();
    let threads = pool.current_num_threads();
    let quiet = args.json.on_stdout();
    let (progress, view) = args
        .tev
        .attach(progress.clone().showing(!quiet).with_stages(stages.clone()))?;
    if !quiet {
        print_parameters_with_reference("sweep", &scene, &base, threads, Uses::Gather, &study);
        for v in &varies {
            let values: Vec<String> = v.values.iter().map(|x| x.to_string()).collect();
            say!(
                "  vary       {} = {}",
                v.parameter.name(),
                values.join(", ")
            );
        }
        say!("  points     {points}");
    }
    let settings = SweepSettings { study, varies };
    let start = Instant::now();
    let result = pool.install(|| sweep::run_sweep(&scene, &base, &settings, &progress))?;
    let seconds = start.elapsed().as_secs_f64();
    TevArgs::finish(view);
    let mut parameters =
        parameters_json_with_reference(&scene, &base, threads, Uses::Gather, &settings.study);
    parameters["vary"] = json!(
        settings
            .varies
            .iter()
            .map(|v| (
                v.parameter.name().to_string(),
                json!(v.values.iter().map(|x| x.to_string()).collect::<Vec<_>>())
            ))
            .collect::<serde_json::Map<_, _>>()
    );
    let files = stages.time("write", || {
        report::write_sweep(
            &result,
            &scene.source,
            &without_threads(&parameters),
            &args.out,
        )
    })?;
    let (stage_seconds, stage_names) = stages_json(&stages);
    args.json.emit(&json!({
        "scene": scene.source,
        "parameters": parameters,
        "points": result.rows.len(),
        "seconds": stage_seconds,
        "stages": stage_names,
        "outputs": {
            "csv": path_str(&files.csv),
            "report": path_str(&files.report),
            "estimators": files.table.iter().map(|p| path_str(p)).collect::<Vec<_>>(),
            "plots": files.plots.iter().map(|p| path_str(p)).collect::<Vec<_>>(),
        },
    }))?;
    if quiet {
        return Ok(());
    }
    say!("relative MSE per point:");
    for row in &result.rows {
        let params: Vec<String> = settings
            .varies
            .iter()
            .filter_map(|v| {
                row.value(v.parameter)
                    .map(|x| format!("{}={x}", v.parameter.name()))
            })
            .collect();
        let terms: Vec<String> = row
            .terms
            .iter()
            .map(|t| format!("{} {:.3e}", t.metrics.name, t.metrics.relative_mse))
            .collect();
        say!("  {:<28} {}", params.join(" "), terms.join("  "));
    }
    say!("sweep took {seconds:.1} s; wrote:");
    say!("  {}", files.csv.display());
    for t in &files.table {
        say!("  {}", t.display());
    }
    say!("  {}", files.report.display());
    say!(
        "  {} plot files in {}",
        files.plots.len(),
        args.out.display()
    );
    Ok(())
}
