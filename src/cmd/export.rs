//! `rsm export`: the inputs and the result of the sampled gather, for a GPU
//! implementation to reproduce.

use std::path::PathBuf;

use clap::Args;
use serde_json::json;

use rsm_reference::error::{Error, Result};
use rsm_reference::export::{self, recompute};
use rsm_reference::progress::Progress;
use rsm_reference::study::metrics;

use super::{
    GatherArgs, GuardArgs, JsonArgs, MapArgs, Overrides, SceneArgs, load, path_str, stage_log,
    stages_json, thread_pool,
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
    /// Output directory, created if needed. Default: export (with --recompute: DIR).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Recompute S (indirect.exr), Dr and D (exhaustive.exr, layers Dr and D) from the
    /// buffers of DIR (an export, or your own RSM and G-buffer written in its files, see
    /// docs/import.md) instead of rendering a scene; writes into DIR, or --out when given.
    #[arg(long, value_name = "DIR")]
    pub recompute: Option<PathBuf>,
    #[command(flatten)]
    pub json: JsonArgs,
}

impl ExportArgs {
    /// The directory written: `--out`, else the `--recompute` directory, else `export`.
    pub fn out_dir(&self) -> PathBuf {
        self.out
            .clone()
            .or_else(|| self.recompute.clone())
            .unwrap_or_else(|| PathBuf::from("export"))
    }
}

/// Runs `rsm export`.
pub fn run(args: &ExportArgs, progress: &Progress) -> Result<()> {
    let pool = thread_pool(args.scene.threads)?;
    let stages = stage_log(&rsm_reference::render::STAGES, &["write"]);
    let overrides = Overrides::new(
        &args.scene,
        Some(&args.map),
        Some(&args.gather),
        Some(&args.guard),
    )?;
    let out = args.out_dir();
    if let Some(dir) = &args.recompute {
        if args.scene.file.is_some() || overrides.any() {
            return Err(Error::parameter(
                "--recompute",
                "reads DIR/params.json and DIR's buffers; a scene file and its options \
                 (--width, --rsm-size, --samples, ...) do not apply",
            ));
        }
        let quiet = args.json.on_stdout();
        let progress = progress.clone().showing(!quiet);
        let r = pool.install(|| recompute::recompute(dir, Some(&out), &progress))?;
        args.json.emit(&r.report)?;
        if !quiet {
            say!("rsm export --recompute: {}", dir.display());
            for name in ["S", "Dr", "D"] {
                let m = &r.report["written"][name]["mean"];
                let c = |k: usize| m[k].as_f64().unwrap_or(f64::NAN);
                say!(
                    "  {name:<2} mean over the pixels that see a surface (W/m^2/sr): \
                     ({:.6}, {:.6}, {:.6})",
                    c(0),
                    c(1),
                    c(2)
                );
            }
            say!("wrote:");
            for f in [&r.indirect_file, &r.exhaustive_file, &r.report_file] {
                say!("  {}", path_str(f));
            }
        }
        return Ok(());
    }
    let (scene, settings, guard) = stages.time("load", || {
        load(
            args.scene.file.as_deref(),
            &overrides,
            &out,
            &export::writes_file,
        )
    })?;
    args.json.check(&guard)?;
    let quiet = args.json.on_stdout();
    let progress = progress.clone().showing(!quiet).with_stages(stages.clone());
    let exported = pool.install(|| export::export(&scene, &settings, &out, &progress))?;
    let files: Vec<String> = exported.files.all().iter().map(|p| path_str(p)).collect();
    let mask = exported.frame.gbuffer.covered();
    let mean = metrics::mean(&exported.frame.indirect, Some(&mask))?;
    let (seconds, stage_names) = stages_json(&stages);
    args.json.emit(&json!({
        "scene": scene.source,
        "seconds": seconds,
        "stages": stage_names,
        "out": path_str(&out),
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
