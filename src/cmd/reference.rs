//! `rsm reference`: the path-traced ground truth alone.

use std::path::PathBuf;
use std::time::Instant;

use clap::Args;
use serde_json::json;

use rsm_reference::error::Result;
use rsm_reference::progress::{Progress, Stages};
use rsm_reference::render::tile::Tile;
use rsm_reference::scene::Scene;
use rsm_reference::study::decomposition::Quantities;
use rsm_reference::study::merge::TileManifest;
use rsm_reference::study::{metrics, reference};

use super::study::TruthArgs;
use super::{
    GuardArgs, JsonArgs, MapArgs, Overrides, SceneArgs, TevArgs, Uses, load,
    parameters_json_with_reference, path_str, print_parameters_with_reference, stage_log,
    stages_json, thread_pool, without_threads,
};

/// Options of `rsm reference`. The gather's options are not offered: the ground truth does
/// not depend on them.
#[derive(Args, Debug, Default)]
pub struct ReferenceArgs {
    #[command(flatten)]
    pub scene: SceneArgs,
    #[command(flatten)]
    pub map: MapArgs,
    #[command(flatten)]
    pub guard: GuardArgs,
    #[command(flatten)]
    pub truth: TruthArgs,
    /// Output directory, created if needed.
    #[arg(long, default_value = "out")]
    pub out: PathBuf,
    /// Exposure of the PNG previews in stops (radiance times 2^exposure, then clamped).
    /// Default: the exposure that maps the mean luminance of T to 0.18.
    #[arg(long, allow_negative_numbers = true)]
    pub exposure: Option<f32>,
    /// Compute only tile K of N (K from 0): a band of about height/N rows, written as
    /// reference.exr (that band) and tile.json; `rsm merge` puts the tiles together into
    /// the bit-identical whole. No previews are written for a tile.
    #[arg(long, value_name = "K/N", conflicts_with = "exposure")]
    pub tile: Option<String>,
    /// Compute and write only these images: a comma-separated list of T, U, direct_traced
    /// and direct (the shadow-mapped direct light), e.g. `--only T` to time the ground
    /// truth's T alone. The others are not computed, and reference.exr, the previews and
    /// the JSON hold only these. Default: all.
    #[arg(long, value_name = "LIST", conflicts_with = "tile")]
    pub only: Option<String>,
    #[command(flatten)]
    pub json: JsonArgs,
    #[command(flatten)]
    pub tev: TevArgs,
}

/// Runs `rsm reference`.
pub fn run(args: &ReferenceArgs, progress: &Progress) -> Result<()> {
    let pool = thread_pool(args.scene.threads)?;
    let stages = stage_log(&reference::STAGES, &["write"]);
    let overrides = Overrides::new(&args.scene, Some(&args.map), None, Some(&args.guard))?
        .with_truth(&args.truth)?;
    let (scene, run_settings, guard) = stages.time("load", || {
        load(
            args.scene.file.as_deref(),
            &overrides,
            &args.out,
            &|name, _| {
                reference::writes_file(name) || name == rsm_reference::study::merge::MANIFEST
            },
        )
    })?;
    args.json.check(&guard)?;
    let settings = args.truth.settings(args.exposure, &run_settings)?;
    let only = match &args.only {
        Some(text) => Quantities::parse(text, "--only")?,
        None => Quantities::ALL,
    };
    let tile = match &args.tile {
        // Its rows are checked against the frame by the run, before any work.
        Some(text) => Some(Tile::parse(text, "--tile")?),
        None => None,
    };
    let threads = pool.current_num_threads();
    let quiet = args.json.on_stdout();
    let (progress, view) = args
        .tev
        .attach(progress.clone().showing(!quiet).with_stages(stages.clone()))?;
    if !quiet {
        print_parameters_with_reference(
            "reference",
            &scene,
            &run_settings,
            threads,
            Uses::MapsAndGuard,
            &settings,
        );
    }
    let parameters = parameters_json_with_reference(
        &scene,
        &run_settings,
        threads,
        Uses::MapsAndGuard,
        &settings,
    );
    let start = Instant::now();
    let run = pool.install(|| {
        reference::reference_run_only(&scene, &run_settings, &settings, tile, only, &progress)
    })?;
    let seconds = start.elapsed().as_secs_f64();
    TevArgs::finish(view);
    if let Some(tile) = tile {
        return write_tile(args, tile, &scene, &run, settings.spp, &parameters, &stages);
    }
    let files = stages.time("write", || {
        reference::write_reference(&run, settings.exposure, &args.out)
    })?;
    let refs = &run.references;
    // Means over the pixels that see a surface, as `study` reports them.
    let mask = refs.gbuffer.covered();
    let covered = mask.iter().filter(|&&c| c).count();
    let w = refs.gbuffer.width as usize;
    let seen = |i: u32, j: u32| mask[j as usize * w + i as usize];
    let (ts, us) = (refs.t.region(seen), refs.u.region(seen));
    let traced = metrics::mean(&refs.direct_traced, Some(&mask))?;
    let direct = metrics::mean(&run.direct, Some(&mask))?;
    let (stage_seconds, stage_names) = stages_json(&stages);
    // Only the images computed (`--only`).
    let mut mean = serde_json::Map::new();
    let mut standard_error = serde_json::Map::new();
    for (name, on, m, se) in [
        (
            "T",
            only.t,
            json!(ts.mean.to_array()),
            Some(ts.standard_error),
        ),
        (
            "U",
            only.u,
            json!(us.mean.to_array()),
            Some(us.standard_error),
        ),
        ("direct_traced", only.direct_traced, json!(traced), None),
        ("direct", only.direct, json!(direct), None),
    ] {
        if on {
            mean.insert(name.into(), m);
            if let Some(se) = se {
                standard_error.insert(name.into(), json!(se.to_array()));
            }
        }
    }
    args.json.emit(&json!({
        "scene": scene.source,
        "parameters": parameters,
        "seconds": stage_seconds,
        "stages": stage_names,
        "quantities": only.names(),
        "spp": settings.spp,
        "covered_pixels": covered,
        "mean": mean,
        "standard_error": standard_error,
        "outputs": {
            "exr": path_str(&files.exr),
            "pngs": files.pngs.iter().map(|p| path_str(p)).collect::<Vec<_>>(),
        },
    }))?;
    if quiet {
        return Ok(());
    }
    say!(
        "mean radiance over the {covered} pixels that see a surface (W/m^2/sr) +- standard error:"
    );
    for (name, st) in [("T", ts), ("U", us)]
        .into_iter()
        .filter(|(name, _)| only.names().contains(name))
    {
        say!(
            "  {name:<3} ({:.5}, {:.5}, {:.5}) +- ({:.1e}, {:.1e}, {:.1e})",
            st.mean.x,
            st.mean.y,
            st.mean.z,
            st.standard_error.x,
            st.standard_error.y,
            st.standard_error.z
        );
    }
    say!(
        "  took {seconds:.1} s; wrote {} and {} PNG files",
        files.exr.display(),
        files.pngs.len()
    );
    Ok(())
}

/// Writes tile `tile` of the run: its band's `reference.exr` and `tile.json`.
fn write_tile(
    args: &ReferenceArgs,
    tile: Tile,
    scene: &Scene,
    run: &reference::ReferenceRun,
    spp: u32,
    parameters: &serde_json::Value,
    stages: &Stages,
) -> Result<()> {
    let rows = tile.rows(scene.camera.height);
    let exr = stages.time("write", || {
        reference::write_reference_exr(run.images(), &args.out)
    })?;
    let manifest = TileManifest {
        tile,
        frame: [scene.camera.width, scene.camera.height],
        rows: [rows.start, rows.end],
        spp,
        parameters: {
            // Everything that decides a pixel, beyond the printed parameters: the scene's
            // exact contents and the program's version.
            let mut p = without_threads(parameters);
            p["scene_digest"] = json!(format!("{:016x}", scene.digest()));
            p["rsm_version"] = json!(env!("CARGO_PKG_VERSION"));
            p
        },
    };
    let path = stages.time("write", || manifest.write(&args.out))?;
    let (stage_seconds, stage_names) = stages_json(stages);
    let seconds = stages.elapsed();
    args.json.emit(&json!({
        "scene": scene.source,
        "parameters": parameters,
        "seconds": stage_seconds,
        "stages": stage_names,
        "tile": manifest.to_json(),
        "outputs": { "exr": path_str(&exr), "manifest": path_str(&path) },
    }))?;
    if !args.json.on_stdout() {
        say!(
            "  tile {tile}: rows {}..{} of {}; took {seconds:.1} s; wrote {} and {}",
            rows.start,
            rows.end,
            scene.camera.height,
            exr.display(),
            path.display()
        );
    }
    Ok(())
}
