//! `rsm merge`: tiles of `rsm reference --tile K/N` back into the frame.

use std::path::PathBuf;

use clap::Args;
use serde_json::json;

use rsm_reference::error::Result;
use rsm_reference::image::atomic::OutputGuard;
use rsm_reference::study::merge;

use super::{JsonArgs, check_exposure, path_str};

/// Options of `rsm merge`.
#[derive(Args, Debug)]
pub struct MergeArgs {
    /// The tiles' output directories (each with reference.exr and tile.json), in any order.
    #[arg(required = true, value_name = "TILE_DIR")]
    pub tiles: Vec<PathBuf>,
    /// Output directory, created if needed: reference.exr and the previews of the whole
    /// frame, byte for byte what `rsm reference` without --tile writes.
    #[arg(long, default_value = "out")]
    pub out: PathBuf,
    /// Exposure of the PNG previews in stops (default: the exposure that maps the mean
    /// luminance of T to 0.18, as `rsm reference` chooses it).
    #[arg(long, allow_negative_numbers = true)]
    pub exposure: Option<f32>,
    #[command(flatten)]
    pub json: JsonArgs,
}

/// Runs `rsm merge`.
pub fn run(args: &MergeArgs) -> Result<()> {
    check_exposure(args.exposure)?;
    rsm_reference::image::atomic::check_dir(&args.out)?;
    // The JSON may not replace a tile's file.
    let inputs = args
        .tiles
        .iter()
        .flat_map(|d| [d.join("reference.exr"), d.join(merge::MANIFEST)]);
    args.json.check(&OutputGuard::new(inputs))?;
    let (merged, files) = merge::merge_reference(&args.tiles, &args.out, args.exposure)?;
    let m = &merged.manifest;
    args.json.emit(&json!({
        "tiles": m.tile.count,
        "frame": m.frame,
        "spp": m.spp,
        "parameters": m.parameters,
        "outputs": {
            "exr": path_str(&files.exr),
            "pngs": files.pngs.iter().map(|p| path_str(p)).collect::<Vec<_>>(),
        },
    }))?;
    if !args.json.on_stdout() {
        say!(
            "rsm merge: {} tiles of a {}x{} frame, {} samples per pixel",
            m.tile.count,
            m.frame[0],
            m.frame[1],
            m.spp
        );
        say!("wrote:");
        say!("  {}", files.exr.display());
        for p in &files.pngs {
            say!("  {}", p.display());
        }
    }
    Ok(())
}
