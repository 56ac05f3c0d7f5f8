//! `rsm export`: the inputs and the result of the sampled gather, for a GPU
//! implementation to reproduce.

use std::path::PathBuf;

use clap::Args;
use serde_json::json;

use rsm_reference::error::Result;
use rsm_reference::export;
use rsm_reference::progress::Progress;
use rsm_reference::study::metrics;

use super::{
    GatherArgs, GuardArgs, JsonArgs, MapArgs, Overrides, SceneArgs, load, path_str, thread_pool,
};

/// Options of `rsm export`. Each option given overrides the scene file.
#[derive(Args, Debug, Default)]
pub struct ExportArgs {
    #[command(flatten)]
    pub scene: SceneArgs,
    #[command(flatten)]
    pub map: MapArgs,
    #[command(flatten)]
    pub gather: GatherArgs,
    #[command(flatten)]
    pub guard: GuardArgs,
    /// Output directory, created if needed.
    #[arg(long, default_value = "export")]
    pub out: PathBuf,
    #[command(flatten)]
    pub json: JsonArgs,
}

/// Runs `rsm export`.
pub fn run(args: &ExportArgs, progress: &Progress) -> Result<()> {
    let pool = thread_pool(args.scene.threads)?;
    let overrides = Overrides::new(
        &args.scene,
        Some(&args.map),
        Some(&args.gather),
        Some(&args.guard),
    )?;
    let (scene, settings) = load(args.scene.file.as_deref(), &overrides, &args.out)?;
    let quiet = args.json.on_stdout();
    let progress = progress.clone().showing(!quiet);
    let exported = pool.install(|| export::export(&scene, &settings, &args.out, &progress))?;
    let files: Vec<String> = exported.files.all().iter().map(|p| path_str(p)).collect();
    let mask = exported.frame.gbuffer.covered();
    let mean = metrics::mean(&exported.frame.indirect, Some(&mask))?;
    args.json.emit(&json!({
        "scene": scene.source,
        "out": path_str(&args.out),
        "files": files,
        "expected_mean": mean,
        "covered_pixels": mask.iter().filter(|&&c| c).count(),
        "params": exported.params,
    }))?;
    if quiet {
        return Ok(());
    }
    let g = &settings.gather;
    say!("rsm export: {}", scene.source);
    say!(
        "  {}x{} pixels, {2}x{2} RSM, {3} estimator, {4} samples, r_max {5}, seed {6}",
        scene.camera.width,
        scene.camera.height,
        settings.rsm.size,
        g.estimator,
        g.samples,
        g.r_max,
        g.seed
    );
    say!(
        "  expected S mean over the pixels that see a surface (W/m^2/sr): ({:.6}, {:.6}, {:.6})",
        mean[0],
        mean[1],
        mean[2]
    );
    say!("wrote:");
    for f in &files {
        say!("  {f}");
    }
    Ok(())
}
