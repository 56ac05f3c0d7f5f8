//! `rsm`: the command-line program. See `rsm --help` and README.md.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use clap::{Args, Parser, Subcommand};
use serde_json::json;

use rsm_reference::error::{Error, Result};
use rsm_reference::progress::Progress;
use rsm_reference::render::{self, output};
use rsm_reference::scene::{Scene, file};
use rsm_reference::settings::{Estimator, SingularityGuard};

/// Reflective Shadow Maps (Dachsbacher and Stamminger 2005), a CPU reference.
///
/// With no subcommand, renders the built-in Cornell box into `out/`.
#[derive(Parser, Debug)]
#[command(name = "rsm", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Render a scene: direct light (shadow-mapped), indirect light (RSM gather), and the RSM.
    ///
    /// Writes into the output directory: render.exr (layers direct, indirect, combined;
    /// linear radiance in W/m^2/sr), direct.png, indirect.png, combined.png (tone-mapped
    /// previews) and rsm.exr (position, normal, flux, depth).
    Render(RenderArgs),
}

/// Options of `rsm render`. Each option given overrides the scene file.
#[derive(Args, Debug, Default)]
struct RenderArgs {
    /// The scene file (TOML). Default: the built-in Cornell box.
    scene: Option<PathBuf>,
    /// Output directory, created if needed.
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// Image width in pixels (overrides camera.width).
    #[arg(long)]
    width: Option<u32>,
    /// Image height in pixels (overrides camera.height).
    #[arg(long)]
    height: Option<u32>,
    /// RSM side in texels (overrides rsm.size; default 256).
    #[arg(long)]
    rsm_size: Option<u32>,
    /// Gather samples per pixel (overrides gather.samples; default 400).
    #[arg(long)]
    samples: Option<u32>,
    /// Sampling disc radius as a fraction of the map's side (overrides gather.r_max;
    /// default 0.1).
    #[arg(long)]
    r_max: Option<f32>,
    /// Estimator: paper, unbiased, exhaustive-disc or exhaustive-map (overrides
    /// gather.estimator; default unbiased).
    #[arg(long)]
    estimator: Option<String>,
    /// Seed of the sample pattern (overrides gather.seed; default 0).
    #[arg(long)]
    seed: Option<u64>,
    /// Singularity guard: minimum distance in metres between receiver and texel
    /// (overrides gather.min_distance; default none).
    #[arg(long)]
    min_distance: Option<f32>,
    /// Worker threads (default: one per core). Results do not depend on it.
    #[arg(long)]
    threads: Option<usize>,
    /// Exposure of the PNG previews in stops (radiance times 2^exposure, then clamped).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    exposure: f32,
    /// Print one JSON summary on stdout instead of the human-readable report.
    #[arg(long)]
    json: bool,
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    let cancel = Arc::new(AtomicBool::new(false));
    {
        let cancel = cancel.clone();
        // Failing to install the handler only loses Ctrl-C's clean stop, so it is not fatal.
        let _ = ctrlc::set_handler(move || cancel.store(true, Ordering::Relaxed));
    }
    let progress = Progress::with_cancel(cancel);
    let result = match cli.command {
        Some(Command::Render(args)) => run_render(&args, &progress),
        None => run_render(
            &RenderArgs {
                out: PathBuf::from("out"),
                ..RenderArgs::default()
            },
            &progress,
        ),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(e.exit_code().clamp(1, 255) as u8)
        }
    }
}

/// Loads the scene and applies the command-line overrides, then validates everything.
fn load(args: &RenderArgs) -> Result<Scene> {
    let mut scene = match &args.scene {
        Some(path) => file::load_scene(path)?,
        None => file::builtin_cornell()?,
    };
    if let Some(w) = args.width {
        scene.camera.width = w;
    }
    if let Some(h) = args.height {
        scene.camera.height = h;
    }
    let s = &mut scene.settings;
    if let Some(n) = args.rsm_size {
        s.rsm.size = n;
    }
    if let Some(n) = args.samples {
        s.gather.samples = n;
    }
    if let Some(r) = args.r_max {
        s.gather.r_max = r;
    }
    if let Some(name) = &args.estimator {
        s.gather.estimator = Estimator::from_name(name).ok_or_else(|| {
            let names: Vec<&str> = Estimator::ALL.iter().map(|e| e.name()).collect();
            Error::parameter(
                "--estimator",
                format!(
                    "unknown estimator `{name}`; expected one of {}",
                    names.join(", ")
                ),
            )
        })?;
    }
    if let Some(seed) = args.seed {
        s.gather.seed = seed;
    }
    if let Some(d) = args.min_distance {
        s.gather.guard = SingularityGuard::MinDistance(d);
    }
    scene.camera.validate()?;
    scene.settings.validate()?;
    Ok(scene)
}

fn thread_pool(threads: Option<usize>) -> Result<rayon::ThreadPool> {
    if threads == Some(0) || threads.is_some_and(|t| t > 1024) {
        return Err(Error::parameter(
            "--threads",
            format!("{} is out of range 1..=1024", threads.unwrap_or(0)),
        ));
    }
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(0))
        .build()
        .map_err(|e| Error::parameter("--threads", e.to_string()))
}

fn run_render(args: &RenderArgs, progress: &Progress) -> Result<()> {
    if !args.exposure.is_finite() {
        return Err(Error::parameter("--exposure", "must be finite"));
    }
    let pool = thread_pool(args.threads)?;
    let start = Instant::now();
    let scene = load(args)?;
    let load_seconds = start.elapsed().as_secs_f64();
    let show = !args.json;
    if show {
        print_parameters(&scene, pool.current_num_threads());
    }
    let frame = pool.install(|| render::render(&scene, progress, show))?;
    let t = Instant::now();
    let files = output::write_frame(&frame, &args.out, args.exposure)?;
    let write_seconds = t.elapsed().as_secs_f64();
    let mut timings: Vec<(String, f64)> = vec![("load".into(), load_seconds)];
    timings.extend(frame.timings.iter().map(|t| (t.stage.clone(), t.seconds)));
    timings.push(("write".into(), write_seconds));
    let means = [
        ("direct", frame.direct.mean()),
        ("indirect", frame.indirect.mean()),
        ("combined", frame.combined.mean()),
    ];
    if args.json {
        let summary = json!({
            "scene": scene.source,
            "parameters": parameters_json(&scene, pool.current_num_threads()),
            "seconds": timings.iter().map(|(k, v)| (k.clone(), json!(v))).collect::<serde_json::Map<_, _>>(),
            "outputs": {
                "render_exr": path_str(&files.render_exr),
                "previews": files.previews.iter().map(|(k, p)| (k.clone(), json!(path_str(p)))).collect::<serde_json::Map<_, _>>(),
                "rsm_exr": files.rsm_exr.iter().map(|p| path_str(p)).collect::<Vec<_>>(),
            },
            "mean": means.iter().map(|(k, v)| (k.to_string(), json!([v.x, v.y, v.z]))).collect::<serde_json::Map<_, _>>(),
            "skipped_triangles": scene.skipped_triangles,
        });
        println!("{summary}");
    } else {
        println!("stages:");
        for (stage, seconds) in &timings {
            println!("  {stage:<10} {seconds:>9.3} s");
        }
        println!("mean radiance (W/m^2/sr, linear RGB):");
        for (name, m) in means {
            println!("  {name:<10} ({:.5}, {:.5}, {:.5})", m.x, m.y, m.z);
        }
        println!("wrote:");
        println!("  {}", files.render_exr.display());
        for (_, p) in &files.previews {
            println!("  {}", p.display());
        }
        for p in &files.rsm_exr {
            println!("  {}", p.display());
        }
    }
    Ok(())
}

fn path_str(p: &Path) -> String {
    p.display().to_string()
}

fn parameters_json(scene: &Scene, threads: usize) -> serde_json::Value {
    let c = &scene.camera;
    let s = &scene.settings;
    json!({
        "camera": {
            "eye": c.eye.to_array(), "target": c.target.to_array(), "up": c.up.to_array(),
            "fov": c.fov_y_degrees, "width": c.width, "height": c.height,
        },
        "lights": scene.lights.iter().map(|l| l.kind()).collect::<Vec<_>>(),
        "triangles": scene.triangles.len(),
        "rsm": { "size": s.rsm.size },
        "gather": {
            "samples": s.gather.samples, "r_max": s.gather.r_max,
            "estimator": s.gather.estimator.name(), "seed": s.gather.seed,
            "guard": s.gather.guard.name(), "min_distance": s.gather.guard.min_distance(),
        },
        "shadow": {
            "constant_bias": s.shadow.constant_bias, "slope_bias": s.shadow.slope_bias,
            "pcf_radius": s.shadow.pcf_radius,
        },
        "threads": threads,
    })
}

fn print_parameters(scene: &Scene, threads: usize) {
    let c = &scene.camera;
    let s = &scene.settings;
    println!("rsm render: {}", scene.source);
    println!(
        "  scene      {} triangles ({} skipped), {} light(s): {}",
        scene.triangles.len(),
        scene.skipped_triangles,
        scene.lights.len(),
        scene
            .lights
            .iter()
            .map(|l| l.kind())
            .collect::<Vec<_>>()
            .join(", ")
    );
    println!(
        "  camera     {}x{}, fov {} deg",
        c.width, c.height, c.fov_y_degrees
    );
    println!("  rsm        {0}x{0} texels", s.rsm.size);
    println!(
        "  gather     {} estimator, {} samples, r_max {}, seed {}, guard {}",
        s.gather.estimator,
        s.gather.samples,
        s.gather.r_max,
        s.gather.seed,
        match s.gather.guard {
            SingularityGuard::None => "none".to_string(),
            SingularityGuard::MinDistance(d) => format!("min-distance {d} m"),
        }
    );
    println!("  threads    {threads}");
}
