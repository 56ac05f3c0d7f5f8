//! `rsm render`: direct light, the RSM gather `S`, and the RSM.

use std::path::PathBuf;

use clap::Args;
use serde_json::json;

use rsm_reference::error::Result;
use rsm_reference::progress::Progress;
use rsm_reference::render::{self, output};
use rsm_reference::study::metrics;

use super::{
    GatherArgs, GuardArgs, JsonArgs, MapArgs, Overrides, SceneArgs, TevArgs, Uses, check_exposure,
    load, parameters_json, path_str, print_parameters, stage_log, stages_json, thread_pool,
};

/// Options of `rsm render`.
#[derive(Args, Debug, Default)]
pub struct RenderArgs {
    #[command(flatten)]
    pub scene: SceneArgs,
    #[command(flatten)]
    pub map: MapArgs,
    #[command(flatten)]
    pub gather: GatherArgs,
    #[command(flatten)]
    pub guard: GuardArgs,
    /// Output directory, created if needed.
    #[arg(long, default_value = "out")]
    pub out: PathBuf,
    /// Exposure of the PNG previews in stops (radiance times 2^exposure, then clamped).
    #[arg(long, allow_negative_numbers = true, default_value_t = 0.0)]
    pub exposure: f32,
    #[command(flatten)]
    pub json: JsonArgs,
    #[command(flatten)]
    pub tev: TevArgs,
}

/// Runs `rsm render`.
pub fn run(args: &RenderArgs, progress: &Progress) -> Result<()> {
    check_exposure(Some(args.exposure))?;
    let pool = thread_pool(args.scene.threads)?;
    let stages = stage_log(&render::STAGES, &["write"]);
    let overrides = Overrides::new(
        &args.scene,
        Some(&args.map),
        Some(&args.gather),
        Some(&args.guard),
    )?;
    let (scene, settings, guard) = stages.time("load", || {
        load(
            args.scene.file.as_deref(),
            &overrides,
            &args.out,
            &output::writes_file,
        )
    })?;
    args.json.check(&guard)?;
    let quiet = args.json.on_stdout();
    let (progress, view) = args
        .tev
        .attach(progress.clone().showing(!quiet).with_stages(stages.clone()))?;
    let threads = pool.current_num_threads();
    if !quiet {
        print_parameters("render", &scene, &settings, threads, Uses::Gather);
    }
    let frame = pool.install(|| render::render(&scene, &settings, &progress))?;
    TevArgs::finish(view);
    let files = stages.time("write", || {
        output::write_frame(&frame, &args.out, args.exposure)
    })?;
    let (seconds, stage_names) = stages_json(&stages);
    let mask = frame.gbuffer.covered();
    let covered = mask.iter().filter(|&&c| c).count();
    let means = [
        ("direct", metrics::mean(&frame.direct, Some(&mask))?),
        ("indirect", metrics::mean(&frame.indirect, Some(&mask))?),
        ("combined", metrics::mean(&frame.combined, Some(&mask))?),
    ];
    args.json.emit(&json!({
        "scene": scene.source,
        "parameters": parameters_json(&scene, &settings, threads, Uses::Gather),
        "seconds": seconds,
        "stages": stage_names,
        "outputs": {
            "render_exr": path_str(&files.render_exr),
            "previews": files.previews.iter().map(|(k, p)| (k.clone(), json!(path_str(p)))).collect::<serde_json::Map<_, _>>(),
            "rsm_exr": files.rsm_exr.iter().map(|p| path_str(p)).collect::<Vec<_>>(),
        },
        "mean": means.iter().map(|(k, v)| (k.to_string(), json!(v))).collect::<serde_json::Map<_, _>>(),
        "covered_pixels": covered,
        "skipped_triangles": scene.skipped_triangles,
    }))?;
    if quiet {
        return Ok(());
    }
    say!("stages:");
    for t in stages.timings() {
        say!("  {:<10} {:>9.3} s", t.stage, t.seconds);
    }
    say!("mean radiance over the {covered} pixels that see a surface (W/m^2/sr, linear RGB):");
    for (name, m) in means {
        say!("  {name:<10} ({:.5}, {:.5}, {:.5})", m[0], m[1], m[2]);
    }
    say!("wrote:");
    say!("  {}", files.render_exr.display());
    for (_, p) in &files.previews {
        say!("  {}", p.display());
    }
    for p in &files.rsm_exr {
        say!("  {}", p.display());
    }
    Ok(())
}
