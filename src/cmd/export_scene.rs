//! `rsm export-scene`: the scene written for Mitsuba 3 or pbrt-v4, to check the ground
//! truth with another renderer.

use std::path::PathBuf;

use clap::Args;
use serde_json::json;

use rsm_reference::error::{Error, Result};
use rsm_reference::interop::{self, ExportOptions, Format};

use super::{JsonArgs, Overrides, SceneArgs, load, path_str};

/// Options of `rsm export-scene`.
#[derive(Args, Debug)]
pub struct ExportSceneArgs {
    #[command(flatten)]
    pub scene: SceneArgs,
    /// The renderer: mitsuba (Mitsuba 3 XML, OBJ meshes) or pbrt (pbrt-v4, PLY meshes).
    #[arg(long, value_name = "mitsuba|pbrt")]
    pub format: String,
    /// Output directory, created if needed.
    #[arg(long)]
    pub out: PathBuf,
    /// Samples per pixel written into the scene (the renderer's sampler).
    #[arg(long, default_value_t = 64)]
    pub spp: u32,
    /// The renderer's sampler seed written into the scene.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    #[command(flatten)]
    pub json: JsonArgs,
}

/// Runs `rsm export-scene`.
pub fn run(args: &ExportSceneArgs) -> Result<()> {
    let format = Format::from_name(&args.format).ok_or_else(|| {
        Error::parameter(
            "--format",
            format!("unknown format `{}`; expected mitsuba or pbrt", args.format),
        )
    })?;
    if args.spp == 0 {
        return Err(Error::parameter(
            "--spp",
            "0 is out of range 1..=4294967295",
        ));
    }
    let overrides = Overrides::new(&args.scene, None, None, None)?;
    let writes = |name: &str, _| interop::writes_file(format, name);
    let (scene, _settings, guard) =
        load(args.scene.file.as_deref(), &overrides, &args.out, &writes)?;
    args.json.check(&guard)?;
    // The scene's own files (meshes, textures) may not be overwritten by the export's.
    let meshes = interop::material_meshes(&scene);
    for m in &meshes {
        guard.check(&args.out.join(interop::mesh_file(format, m.material)))?;
        if interop::texture_of(&scene, m.material).is_some() {
            guard.check(&args.out.join(interop::texture_file(m.material)))?;
        }
    }
    let options = ExportOptions {
        spp: args.spp,
        seed: args.seed,
    };
    let files = interop::export_scene(&scene, format, &options, &args.out)?;
    let list = |v: &[PathBuf]| v.iter().map(|p| path_str(p)).collect::<Vec<_>>();
    args.json.emit(&json!({
        "scene": scene.source,
        "format": format.name(),
        "spp": args.spp,
        "seed": args.seed,
        "scenes": list(&files.scenes),
        "meshes": list(&files.meshes),
        "textures": list(&files.textures),
    }))?;
    if !args.json.on_stdout() {
        say!(
            "rsm export-scene: {} for {}",
            scene.source,
            format.renderer()
        );
        for p in files.files() {
            say!("  wrote  {}", p.display());
        }
        match format {
            Format::Mitsuba => say!(
                "  render mitsuba -D max_depth=2 (direct light) and -D max_depth=3 (plus one \
                 bounce) {}; their difference is rsm reference --pixel-filter box's T",
                files.scenes[0].display()
            ),
            Format::Pbrt => say!(
                "  render pbrt {} (direct light) and {} (plus one bounce); their difference \
                 is rsm reference --pixel-filter box's T",
                args.out.join(interop::pbrt::DIRECT_FILE).display(),
                args.out.join(interop::pbrt::SCENE_FILE).display()
            ),
        }
    }
    Ok(())
}
