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
use rsm_reference::settings::{Estimator, Parameter, Settings, SingularityGuard};
use rsm_reference::study::decomposition::StudySettings;
use rsm_reference::study::{decomposition, report};

/// `println!` that ignores a closed stdout (a pipe whose reader has gone, `| head`): the
/// output files are written either way, and a summary nobody reads is no error.
macro_rules! say {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout(), $($t)*);
    }};
}

/// `eprintln!` that ignores write errors: a full or closed stderr must not turn an error's
/// exit status into a panic's 101.
macro_rules! complain {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr(), $($t)*);
    }};
}

/// Reflective Shadow Maps (Dachsbacher and Stamminger 2005), a CPU reference.
///
/// With no subcommand, runs the error study on the built-in Cornell box into `out/`.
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
    /// Export everything a GPU implementation needs to reproduce the sampled RSM image S.
    ///
    /// Writes into the output directory (docs/validation.md documents each file):
    /// params.json (parameters, matrices, conventions), rsm.exr (rsm-K.exr per light when
    /// several), gbuffer.exr (camera G-buffer with a coverage mask), pattern.bin and
    /// pattern.json (the sample pattern) and indirect.exr (S, linear radiance).
    Export(ExportArgs),
    /// Compare an image (EXR or 8-bit PNG) against a reference; exit 0 pass, 1 fail, 2
    /// unusable input, 3 when the report cannot be written.
    ///
    /// Prints mean absolute error, RMSE, relative MSE, the maximum absolute error and where,
    /// the fraction of pixels over a per-pixel tolerance, FLIP, and NaN/inf pixels of the
    /// candidate (always a failure). The limits (--tolerance, --max-*) decide pass or fail.
    Compare(Box<CompareArgs>),
    /// Test candidate frames of a sampled gather with its own pattern against the exact
    /// per-pixel expectation and variance computed from an export; exit 0 pass, 1 fail,
    /// 2 unusable input, 3 when an output cannot be written (docs/conformance.md).
    Conform(Box<ConformArgs>),
    /// Render the path-traced ground truth: T (true one-bounce), U (unoccluded one-bounce)
    /// and the ray-traced direct light, each with its noise.
    ///
    /// Writes reference.exr (layers T, T_a, T_b, T_se, U, U_a, U_b, U_se, direct_traced,
    /// direct: linear radiance; _a/_b are the independent half-sample images, _se the
    /// per-pixel standard error) and T.png, U.png, direct_traced.png.
    Reference(ReferenceArgs),
    /// The error study: S, I, Dr, D, U and T, and the error split into its causes
    /// (interpolation, sampling, truncation, discretization, visibility).
    ///
    /// Writes study.exr (every quantity and error term), a PNG per quantity, a false-colour
    /// error map per term, metrics.json and report.html. This is what `rsm` runs with no
    /// arguments (on the built-in Cornell box, into out/).
    Study(ReferenceArgs),
    /// A parameter sweep of the error study: the study at every point of the cartesian
    /// product of the --vary lists, the references T and U computed once.
    ///
    /// Writes sweep.csv (one row per point: every parameter, every term's metrics, seconds
    /// per stage), a plot per term and swept parameter (NAME_vs_PARAM.svg and .png, log-log
    /// with the fitted slope), cost.svg/.png (error against time) and report.html.
    Sweep(SweepArgs),
}

/// Options of `rsm reference` and `rsm study`.
#[derive(Args, Debug, Default)]
struct ReferenceArgs {
    #[command(flatten)]
    render: RenderArgs,
    /// Ground-truth samples per pixel for T and U (at least 2; split into two independent
    /// halves for the noise estimate).
    #[arg(long, default_value_t = 64)]
    spp: u32,
    /// Seed of the ground truth's random numbers.
    #[arg(long, default_value_t = 1)]
    reference_seed: u64,
}

/// The scene and the options that override its file, shared by `render`, `export`,
/// `reference` and `study`.
#[derive(Args, Debug, Default, Clone)]
struct SceneArgs {
    /// The scene file (TOML). Default: the built-in Cornell box.
    #[arg(value_name = "SCENE")]
    file: Option<PathBuf>,
    /// Image width in pixels (overrides camera.width).
    #[arg(long)]
    width: Option<u32>,
    /// Image height in pixels (overrides camera.height).
    #[arg(long)]
    height: Option<u32>,
    // The settings' flags: their help is the declaration in `settings::PARAMETERS`.
    #[arg(long, help = flag_help("rsm-size"))]
    rsm_size: Option<u32>,
    #[arg(long, help = flag_help("samples"))]
    samples: Option<u32>,
    #[arg(long, help = flag_help("r-max"))]
    r_max: Option<f32>,
    #[arg(long, help = flag_help("estimator"))]
    estimator: Option<String>,
    #[arg(long, help = flag_help("seed"))]
    seed: Option<u64>,
    #[arg(long, help = flag_help("min-distance"))]
    min_distance: Option<f32>,
    /// Worker threads (default: one per core). Results do not depend on it.
    #[arg(long)]
    threads: Option<usize>,
}

/// The help of the flag `--FLAG` that overrides a setting: from its declaration
/// ([`Parameter::help`]).
fn flag_help(flag: &str) -> String {
    Parameter::by_flag(flag).map_or_else(String::new, Parameter::help)
}

/// Options of `rsm render` (and, flattened, of `reference` and `study`).
#[derive(Args, Debug, Default)]
struct RenderArgs {
    #[command(flatten)]
    scene: SceneArgs,
    /// Output directory, created if needed.
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// Exposure of the PNG previews in stops (radiance times 2^exposure, then clamped).
    /// Default: 0 for `render`; for `study` and `reference`, the exposure that maps the
    /// mean luminance of T to 0.18 (also used for FLIP).
    #[arg(long, allow_negative_numbers = true)]
    exposure: Option<f32>,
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
    spawn_watchdog(cancel.clone(), output_dir(&cli));
    let progress = Progress::with_cancel(cancel);
    let result = match cli.command {
        Some(Command::Render(args)) => run_render(&args, &progress),
        Some(Command::Export(args)) => run_export(&args, &progress),
        Some(Command::Compare(args)) => match run_compare(&args) {
            Ok(true) => Ok(()),
            Ok(false) => return ExitCode::from(1),
            // Exit 1 means "differs" for CI: a report that cannot be written is not that.
            Err(e @ Error::Write { .. }) => {
                complain!("error: {e}");
                return ExitCode::from(3);
            }
            Err(e) => Err(e),
        },
        Some(Command::Conform(args)) => return run_conform(&args),
        Some(Command::Reference(args)) => run_reference(&args, &progress),
        Some(Command::Study(args)) => run_study(&args, &progress),
        Some(Command::Sweep(args)) => run_sweep(&args, &progress),
        None => run_study(
            &ReferenceArgs {
                render: RenderArgs {
                    out: PathBuf::from("out"),
                    ..RenderArgs::default()
                },
                spp: 64,
                reference_seed: 1,
            },
            &progress,
        ),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            complain!("error: {e}");
            ExitCode::from(e.exit_code().clamp(1, 255) as u8)
        }
    }
}

/// How long after Ctrl-C the watchdog waits for the work to stop by itself.
const WATCHDOG_GRACE: std::time::Duration = std::time::Duration::from_millis(500);

/// The directory a command writes into (none for `compare`, whose outputs are single files
/// written quickly at the end).
fn output_dir(cli: &Cli) -> Option<PathBuf> {
    match &cli.command {
        Some(Command::Render(a)) => Some(a.out.clone()),
        Some(Command::Export(a)) => Some(a.out.clone()),
        Some(Command::Reference(a)) | Some(Command::Study(a)) => Some(a.render.out.clone()),
        Some(Command::Sweep(a)) => Some(a.out.clone()),
        Some(Command::Compare(_)) | Some(Command::Conform(_)) => None,
        None => Some(PathBuf::from("out")),
    }
}

/// Every stage polls the cancellation flag at least once per pixel or row, but a few
/// cannot (rasterizing a huge RSM, encoding a huge EXR). The watchdog makes Ctrl-C stop the
/// program within about half a second anyway: once the flag is set it waits
/// [`WATCHDOG_GRACE`], then removes this process's temporary files from the output
/// directory (the destinations are written by rename, so they stay absent or complete)
/// and exits with status 130.
fn spawn_watchdog(cancel: Arc<AtomicBool>, out: Option<PathBuf>) {
    let _ = std::thread::Builder::new()
        .name("ctrl-c watchdog".into())
        .spawn(move || {
            while !cancel.load(Ordering::Relaxed) {
                std::thread::sleep(std::time::Duration::from_millis(20));
            }
            std::thread::sleep(WATCHDOG_GRACE);
            if let Some(dir) = &out {
                rsm_reference::image::atomic::remove_own_temp_files(dir);
            }
            complain!("error: {}", Error::Interrupted);
            std::process::exit(130);
        });
}

/// Loads the scene and applies the command-line overrides, then validates everything.
/// Loads the scene of `args` with its overrides, and checks that `out` can be written.
fn load(args: &SceneArgs, out: &Path) -> Result<(Scene, Settings)> {
    let (mut scene, mut settings) = match &args.file {
        Some(path) => file::load_scene(path)?,
        None => file::builtin_cornell()?,
    };
    if let Some(w) = args.width {
        scene.camera.width = w;
    }
    if let Some(h) = args.height {
        scene.camera.height = h;
    }
    let s = &mut settings;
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
        // The scene file's `gather.seed` range (a TOML integer): the same for the flag.
        if i64::try_from(seed).is_err() {
            return Err(Error::parameter(
                "--seed",
                format!("{seed} is out of range 0..=2^63-1 ({})", i64::MAX),
            ));
        }
        s.gather.seed = seed;
    }
    if let Some(d) = args.min_distance {
        s.gather.guard = SingularityGuard::MinDistance(d);
    }
    render::check(&scene, &settings).map_err(|e| name_source(e, args))?;
    // An output directory that can never be written fails now, not after the work.
    rsm_reference::image::atomic::check_dir(out)?;
    Ok((scene, settings))
}

/// Names what the user wrote in a range error of the run's checks: the flag when the
/// value came from one (`invalid --rsm-size (rsm.size): ...`), else the scene file and its
/// key (`scene.toml: rsm.size: ...`).
fn name_source(e: Error, args: &SceneArgs) -> Error {
    let Error::Parameter { field, message } = e else {
        return e;
    };
    let given = [
        ("width", args.width.is_some()),
        ("height", args.height.is_some()),
        ("rsm-size", args.rsm_size.is_some()),
        ("samples", args.samples.is_some()),
        ("r-max", args.r_max.is_some()),
        ("estimator", args.estimator.is_some()),
        ("seed", args.seed.is_some()),
        ("min-distance", args.min_distance.is_some()),
    ];
    for (flag, set) in given {
        let key = match flag {
            "width" => Some("camera.width"),
            "height" => Some("camera.height"),
            _ => Parameter::by_flag(flag).map(|p| p.key),
        };
        if set && key == Some(field.as_str()) {
            return Error::parameter(format!("--{flag} ({field})"), message);
        }
    }
    match &args.file {
        Some(path) => Error::Scene {
            file: path.display().to_string(),
            message: format!("{field}: {message}"),
        },
        None => Error::Parameter { field, message },
    }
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
    if args.exposure.is_some_and(|e| !e.is_finite()) {
        return Err(Error::parameter("--exposure", "must be finite"));
    }
    let pool = thread_pool(args.scene.threads)?;
    let start = Instant::now();
    let (scene, settings) = load(&args.scene, &args.out)?;
    let load_seconds = start.elapsed().as_secs_f64();
    let progress = progress.clone().showing(!args.json);
    if !args.json {
        print_parameters("render", &scene, &settings, pool.current_num_threads());
    }
    let frame = pool.install(|| render::render(&scene, &settings, &progress))?;
    let t = Instant::now();
    let files = output::write_frame(&frame, &args.out, args.exposure.unwrap_or(0.0))?;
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
            "parameters": parameters_json(&scene, &settings, pool.current_num_threads()),
            "seconds": timings.iter().map(|(k, v)| (k.clone(), json!(v))).collect::<serde_json::Map<_, _>>(),
            "outputs": {
                "render_exr": path_str(&files.render_exr),
                "previews": files.previews.iter().map(|(k, p)| (k.clone(), json!(path_str(p)))).collect::<serde_json::Map<_, _>>(),
                "rsm_exr": files.rsm_exr.iter().map(|p| path_str(p)).collect::<Vec<_>>(),
            },
            "mean": means.iter().map(|(k, v)| (k.to_string(), json!([v.x, v.y, v.z]))).collect::<serde_json::Map<_, _>>(),
            "skipped_triangles": scene.skipped_triangles,
        });
        say!("{summary}");
    } else {
        say!("stages:");
        for (stage, seconds) in &timings {
            say!("  {stage:<10} {seconds:>9.3} s");
        }
        say!("mean radiance (W/m^2/sr, linear RGB):");
        for (name, m) in means {
            say!("  {name:<10} ({:.5}, {:.5}, {:.5})", m.x, m.y, m.z);
        }
        say!("wrote:");
        say!("  {}", files.render_exr.display());
        for (_, p) in &files.previews {
            say!("  {}", p.display());
        }
        for p in &files.rsm_exr {
            say!("  {}", p.display());
        }
    }
    Ok(())
}

/// The parameters as written into output files: without the thread count, which does not
/// change any result, so that the files are bit-identical for any `--threads`.
fn without_threads(parameters: &serde_json::Value) -> serde_json::Value {
    let mut p = parameters.clone();
    if let Some(map) = p.as_object_mut() {
        map.remove("threads");
    }
    p
}

fn path_str(p: &Path) -> String {
    p.display().to_string()
}

fn parameters_json(scene: &Scene, s: &Settings, threads: usize) -> serde_json::Value {
    let c = &scene.camera;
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
            "normal_offset": s.shadow.normal_offset,
            "pcf_radius": s.shadow.pcf_radius,
        },
        "threads": threads,
    })
}

fn print_parameters(command: &str, scene: &Scene, s: &Settings, threads: usize) {
    let c = &scene.camera;
    say!("rsm {command}: {}", scene.source);
    say!(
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
    say!(
        "  camera     {}x{}, fov {} deg",
        c.width,
        c.height,
        c.fov_y_degrees
    );
    if scene
        .lights
        .iter()
        .any(|l| matches!(l, rsm_reference::scene::Light::Point(_)))
    {
        say!(
            "  rsm        {0}x{0} texels (per face of a point light's cube map)",
            s.rsm.size
        );
    } else {
        say!("  rsm        {0}x{0} texels", s.rsm.size);
    }
    say!(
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
    say!("  threads    {threads}");
}

// ---------------------------------------------------------------------------------------
// `rsm export` and `rsm compare`. Self-contained: the work is in the library
// (`rsm_reference::export`, `rsm_reference::compare`); these functions only parse options.

/// Options of `rsm export`. Each option given overrides the scene file.
#[derive(Args, Debug, Default)]
struct ExportArgs {
    #[command(flatten)]
    scene: SceneArgs,
    /// Output directory, created if needed.
    #[arg(long, default_value = "export")]
    out: PathBuf,
    /// Print one JSON summary on stdout instead of the human-readable report.
    #[arg(long)]
    json: bool,
}

fn run_export(args: &ExportArgs, progress: &Progress) -> Result<()> {
    let pool = thread_pool(args.scene.threads)?;
    let (scene, settings) = load(&args.scene, &args.out)?;
    let progress = progress.clone().showing(!args.json);
    let exported =
        pool.install(|| rsm_reference::export::export(&scene, &settings, &args.out, &progress))?;
    let files: Vec<String> = exported.files.all().iter().map(|p| path_str(p)).collect();
    let mean = exported.frame.indirect.mean();
    if args.json {
        let summary = json!({
            "scene": scene.source,
            "out": path_str(&args.out),
            "files": files,
            "expected_mean": [mean.x, mean.y, mean.z],
            "params": exported.params,
        });
        say!("{summary}");
    } else {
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
            "  expected S mean (W/m^2/sr): ({:.6}, {:.6}, {:.6})",
            mean.x,
            mean.y,
            mean.z
        );
        say!("wrote:");
        for f in &files {
            say!("  {f}");
        }
    }
    Ok(())
}

/// Options of `rsm compare`.
#[derive(Args, Debug)]
struct CompareArgs {
    /// The image to check: an EXR (linear radiance) or an 8-bit PNG.
    candidate: PathBuf,
    /// The reference: an EXR (for example `rsm export`'s indirect.exr) or an 8-bit PNG.
    reference: PathBuf,
    /// The EXR layer (channel prefix LAYER.R/G/B) to read from both files; "" for plain
    /// R, G, B. Default: plain R, G, B, or the file's only RGB layer.
    #[arg(long)]
    layer: Option<String>,
    /// The candidate's EXR layer (overrides --layer).
    #[arg(long)]
    candidate_layer: Option<String>,
    /// The reference's EXR layer (overrides --layer).
    #[arg(long)]
    reference_layer: Option<String>,
    /// How a PNG was made from radiance: exposure in stops (L * 2^exposure, then clamped
    /// to [0, 1]); an EXR compared with a PNG is tone-mapped the same way. Also the FLIP
    /// exposure for two EXRs (default there: the reference's mean luminance to 0.18).
    #[arg(long, allow_negative_numbers = true)]
    exposure: Option<f32>,
    /// How a PNG was made from radiance: srgb (the sRGB curve, as `rsm render`'s previews)
    /// or linear (round(255 v)).
    #[arg(long, default_value = "srgb")]
    transfer: String,
    /// Compare only the pixels where this image (EXR or PNG, same size) is nonzero, for
    /// example `rsm export`'s gbuffer.exr (its coverage.Z channel).
    #[arg(long)]
    mask: Option<PathBuf>,
    /// The mask's EXR channel (default: coverage.Z, the only channel, R or Y).
    #[arg(long)]
    mask_channel: Option<String>,
    /// eps of the relative MSE mean((a-b)^2 / (b^2 + eps)), in the images' unit squared.
    #[arg(long, default_value_t = 1e-2)]
    eps: f64,
    /// Per-pixel tolerance, absolute part, in the images' unit: a pixel is over when some
    /// channel has |a - b| > pixel_abs + pixel_rel * |b|. Default: 1e-6 with explicit
    /// limits; otherwise the default gate's (1e-7 for radiance, 1.5/255 for display values).
    #[arg(long)]
    pixel_abs: Option<f64>,
    /// Per-pixel tolerance, relative part, a fraction of |b| (see --pixel-abs). Default:
    /// 1e-3 with explicit limits; otherwise the default gate's (1e-4 for radiance, 0 for
    /// display values).
    #[arg(long)]
    pixel_rel: Option<f64>,
    /// Pass/fail on the relative MSE: the same as --max-rel-mse.
    #[arg(long)]
    tolerance: Option<f64>,
    /// Fail when the relative MSE exceeds this.
    #[arg(long)]
    max_rel_mse: Option<f64>,
    /// Fail when any channel of any pixel differs by more than this.
    #[arg(long)]
    max_abs: Option<f64>,
    /// Fail when the mean absolute error exceeds this.
    #[arg(long)]
    max_mean_abs: Option<f64>,
    /// Fail when the RMSE exceeds this.
    #[arg(long)]
    max_rmse: Option<f64>,
    /// Fail when the mean FLIP exceeds this (in [0, 1]).
    #[arg(long)]
    max_flip: Option<f64>,
    /// Fail when more than this fraction of the compared pixels is over the per-pixel
    /// tolerance (0: none may be).
    #[arg(long)]
    max_fraction_over: Option<f64>,
    /// Print the figures without a verdict: exit 0 unless the input is unusable (2). Refused
    /// with a limit (--tolerance, --max-*). Without it and without limits, the default gate
    /// of docs/validation.md decides (radiance: at most 0.1% of the pixels over
    /// 1e-7 + 1e-4 |b| and a relative MSE of at most 1e-8; display values: at most 0.1% of
    /// the pixels off by more than one code value, none by more than 8); any limit
    /// replaces that gate entirely.
    #[arg(long)]
    report_only: bool,
    /// Skip FLIP.
    #[arg(long)]
    no_flip: bool,
    /// FLIP's viewing condition in pixels per degree.
    #[arg(long, default_value_t = 67.0)]
    pixels_per_degree: f32,
    /// Write the report as JSON to this file; "-" prints only the JSON on stdout.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Write a false-colour PNG of the signed error (red: candidate too bright, blue: too
    /// dark, white: equal, black: NaN/inf, grey: masked out), its legend (colour bar,
    /// scale, unit) below the map.
    #[arg(long)]
    error_map: Option<PathBuf>,
    /// The error map's saturation value, > 0, in the images' unit (default: the 99th
    /// percentile of the absolute error over the compared pixels).
    #[arg(long)]
    error_map_max: Option<f32>,
}

/// Runs `rsm compare`; `Ok(passed)`. Nothing is written when an error is returned.
fn run_compare(args: &CompareArgs) -> Result<bool> {
    use rsm_reference::compare::{self, CompareOptions, FlipOptions, Gate, Thresholds};
    let given = Thresholds {
        max_rel_mse: args.max_rel_mse.or(args.tolerance),
        max_abs: args.max_abs,
        max_mean_abs: args.max_mean_abs,
        max_rmse: args.max_rmse,
        max_flip: args.max_flip,
        max_fraction_over: args.max_fraction_over,
    };
    let explicit = given != Thresholds::default();
    if args.report_only && explicit {
        return Err(Error::parameter(
            "--report-only",
            "gives the figures without a verdict; it cannot be combined with a limit \
             (--tolerance, --max-rel-mse, --max-abs, --max-mean-abs, --max-rmse, --max-flip, \
             --max-fraction-over)",
        ));
    }
    let transfer = compare::Transfer::from_name(&args.transfer).ok_or_else(|| {
        Error::parameter(
            "--transfer",
            format!(
                "unknown transfer `{}`; expected srgb or linear",
                args.transfer
            ),
        )
    })?;
    if let Some(e) = args.exposure
        && !e.is_finite()
    {
        return Err(Error::parameter("--exposure", "must be finite"));
    }
    if let Some(m) = args.error_map_max
        && !(m.is_finite() && m > 0.0)
    {
        return Err(Error::parameter(
            "--error-map-max",
            format!("{m} must be positive and finite"),
        ));
    }
    if !args.no_flip {
        rsm_reference::study::flip::check_pixels_per_degree(args.pixels_per_degree)?;
    }
    // No output replaces an input or a special file (FIFO, device): checked before the work.
    let guard = rsm_reference::image::atomic::OutputGuard::new([&args.candidate, &args.reference]);
    for path in [args.json.as_deref(), args.error_map.as_deref()]
        .into_iter()
        .flatten()
        .filter(|p| *p != Path::new("-"))
    {
        guard.check(path)?;
    }
    let c_layer = args.candidate_layer.as_deref().or(args.layer.as_deref());
    let r_layer = args.reference_layer.as_deref().or(args.layer.as_deref());
    let (candidate, reference, domain) = compare::load_pair(
        (&args.candidate, c_layer),
        (&args.reference, r_layer),
        args.exposure.unwrap_or(0.0),
        transfer,
    )?;
    let mask = match &args.mask {
        Some(p) => Some(compare::load_mask(
            p,
            args.mask_channel.as_deref(),
            candidate.width,
            candidate.height,
        )?),
        None => None,
    };
    let (pixel_tolerance, thresholds, gate) = if explicit {
        let d = compare::PixelTolerance::default();
        let tol = compare::PixelTolerance {
            abs: args.pixel_abs.unwrap_or(d.abs),
            rel: args.pixel_rel.unwrap_or(d.rel),
        };
        (tol, given, Gate::Explicit)
    } else {
        let (d, limits) = compare::default_gate(domain);
        let tol = compare::PixelTolerance {
            abs: args.pixel_abs.unwrap_or(d.abs),
            rel: args.pixel_rel.unwrap_or(d.rel),
        };
        if args.report_only {
            (tol, Thresholds::default(), Gate::ReportOnly)
        } else {
            let description = compare::describe_default_gate(domain, tol);
            (tol, limits, Gate::Default { description })
        }
    };
    let options = CompareOptions {
        domain,
        eps: args.eps,
        pixel_tolerance,
        mask,
        thresholds,
        gate,
        flip: (!args.no_flip).then_some(FlipOptions {
            exposure: args.exposure,
            pixels_per_degree: args.pixels_per_degree,
        }),
        max_locations: 10,
    };
    if args.tolerance.is_some() && args.max_rel_mse.is_some() {
        return Err(Error::parameter(
            "--tolerance",
            "is the same as --max-rel-mse; give one of them",
        ));
    }
    let report = compare::compare(&candidate, &reference, &options)?;
    let mut document =
        serde_json::to_value(&report).map_err(|e| Error::parameter("report", e.to_string()))?;
    if let Some(map) = document.as_object_mut() {
        map.insert("candidate".into(), json!(path_str(&args.candidate)));
        map.insert("reference".into(), json!(path_str(&args.reference)));
        if args.report_only {
            map.insert("passed".into(), serde_json::Value::Null);
        }
    }
    let json_stdout = args.json.as_deref() == Some(Path::new("-"));
    if let Some(path) = &args.error_map {
        let max = compare::write_error_map(&report, path, args.error_map_max)?;
        if let Some(map) = document.as_object_mut() {
            map.insert(
                "error_map".into(),
                json!({"file": path_str(path), "saturation": max}),
            );
        }
    }
    let text = serde_json::to_string_pretty(&document)
        .map_err(|e| Error::parameter("report", e.to_string()))?;
    match &args.json {
        Some(_) if json_stdout => say!("{text}"),
        Some(path) => rsm_reference::image::atomic::write_atomically(path, |w| {
            use std::io::Write;
            w.write_all(text.as_bytes())?;
            w.write_all(b"\n")
        })?,
        None => {}
    }
    if !json_stdout {
        say!(
            "rsm compare: {} against {}",
            args.candidate.display(),
            args.reference.display()
        );
        {
            use std::io::Write as _;
            let _ = write!(std::io::stdout(), "{}", report.summary());
        }
    }
    Ok(args.report_only || report.passed())
}

fn study_settings(args: &ReferenceArgs) -> Result<StudySettings> {
    if args.spp < 2 || args.spp > rsm_reference::trace::estimate::MAX_SPP {
        return Err(Error::parameter(
            "--spp",
            format!(
                "{} is out of range 2..={}",
                args.spp,
                rsm_reference::trace::estimate::MAX_SPP
            ),
        ));
    }
    if args.render.exposure.is_some_and(|e| !e.is_finite()) {
        return Err(Error::parameter("--exposure", "must be finite"));
    }
    Ok(StudySettings {
        spp: args.spp,
        seed: args.reference_seed,
        exposure: args.render.exposure,
        ..StudySettings::default()
    })
}

fn run_study(args: &ReferenceArgs, progress: &Progress) -> Result<()> {
    let pool = thread_pool(args.render.scene.threads)?;
    let (scene, run_settings) = load(&args.render.scene, &args.render.out)?;
    let settings = study_settings(args)?;
    let threads = pool.current_num_threads();
    let progress = progress.clone().showing(!args.render.json);
    if !args.render.json {
        print_parameters("study", &scene, &run_settings, threads);
        say!(
            "  reference  {} samples per pixel, seed {}",
            settings.spp,
            settings.seed
        );
    }
    let start = Instant::now();
    let images =
        pool.install(|| decomposition::render_study(&scene, &run_settings, &settings, &progress))?;
    let metrics = pool.install(|| images.metrics(&settings))?;
    let seconds = start.elapsed().as_secs_f64();
    let mut parameters = parameters_json(&scene, &run_settings, threads);
    parameters["reference"] = json!({ "spp": settings.spp, "seed": settings.seed });
    let files = report::write_study(
        &images,
        &metrics,
        &settings,
        &scene.source,
        &without_threads(&parameters),
        &args.render.out,
    )?;
    if args.render.json {
        let summary = json!({
            "scene": scene.source,
            "parameters": parameters,
            "seconds": seconds,
            "metrics": metrics,
            "outputs": {
                "exr": path_str(&files.exr),
                "metrics": path_str(&files.metrics),
                "report": path_str(&files.report),
            },
        });
        say!("{summary}");
    } else {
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
        say!(
            "  {} PNG files in {}",
            files.pngs.len(),
            args.render.out.display()
        );
    }
    Ok(())
}

fn run_reference(args: &ReferenceArgs, progress: &Progress) -> Result<()> {
    use rsm_reference::study::reference;
    let pool = thread_pool(args.render.scene.threads)?;
    let (scene, run_settings) = load(&args.render.scene, &args.render.out)?;
    let settings = study_settings(args)?;
    let threads = pool.current_num_threads();
    let progress = progress.clone().showing(!args.render.json);
    if !args.render.json {
        print_parameters("reference", &scene, &run_settings, threads);
        say!(
            "  reference  {} samples per pixel, seed {}",
            settings.spp,
            settings.seed
        );
    }
    let start = Instant::now();
    let run =
        pool.install(|| reference::reference_run(&scene, &run_settings, &settings, &progress))?;
    let seconds = start.elapsed().as_secs_f64();
    let files = reference::write_reference(&run, settings.exposure, &args.render.out)?;
    let (path, pngs) = (&files.exr, &files.pngs);
    let (t, u, traced) = (
        &run.references.t,
        &run.references.u,
        &run.references.direct_traced,
    );
    let (ts, us) = (t.image_stat(), u.image_stat());
    if args.render.json {
        say!(
            "{}",
            json!({
                "scene": scene.source,
                "seconds": seconds,
                "spp": settings.spp,
                "mean": { "T": ts.mean.to_array(), "U": us.mean.to_array(), "direct_traced": traced.mean().to_array() },
                "standard_error": { "T": ts.standard_error.to_array(), "U": us.standard_error.to_array() },
                "outputs": { "exr": path_str(path), "pngs": pngs.iter().map(|p| path_str(p)).collect::<Vec<_>>() },
            })
        );
    } else {
        say!("mean radiance over the image (W/m^2/sr) +- standard error:");
        for (name, st) in [("T", ts), ("U", us)] {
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
            path.display(),
            pngs.len()
        );
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------
// `rsm sweep`. Self-contained: the work is in `rsm_reference::study::sweep`.

/// Options of `rsm sweep`. Each option given overrides the scene file.
#[derive(Args, Debug, Default)]
struct SweepArgs {
    /// The scene file (TOML). Default: the built-in Cornell box.
    scene: Option<PathBuf>,
    /// Output directory, created if needed.
    #[arg(long, default_value = "out/sweep")]
    out: PathBuf,
    /// A parameter to vary and its values, NAME=V1,V2,... (repeatable; the sweep is the
    /// cartesian product). NAME is one of samples, rsm-size, r-max, estimator (paper,
    /// unbiased), seed, interp-factor, interp-normal (degrees), interp-distance (fraction
    /// of the scene's diagonal), interp-min. Default: samples=16,64,256,1024.
    #[arg(long = "vary", value_name = "NAME=V1,V2,...")]
    vary: Vec<String>,
    /// Image width in pixels. Default: 320, with the height keeping the camera's aspect.
    #[arg(long)]
    width: Option<u32>,
    /// Image height in pixels (see --width).
    #[arg(long)]
    height: Option<u32>,
    /// RSM side in texels for the points that do not vary it (overrides rsm.size).
    #[arg(long)]
    rsm_size: Option<u32>,
    /// Gather samples per pixel for the points that do not vary it.
    #[arg(long)]
    samples: Option<u32>,
    /// Sampling disc radius, a fraction of the map's side, where not varied.
    #[arg(long)]
    r_max: Option<f32>,
    /// Estimator (paper or unbiased) where not varied.
    #[arg(long)]
    estimator: Option<String>,
    /// Seed of the sample pattern where not varied.
    #[arg(long)]
    seed: Option<u64>,
    /// Singularity guard: minimum distance in metres (not varied: T and U depend on it).
    #[arg(long)]
    min_distance: Option<f32>,
    /// Ground-truth samples per pixel for T and U (at least 2).
    #[arg(long, default_value_t = 32)]
    spp: u32,
    /// Seed of the ground truth's random numbers.
    #[arg(long, default_value_t = 1)]
    reference_seed: u64,
    /// Worker threads (default: one per core). Results do not depend on it.
    #[arg(long)]
    threads: Option<usize>,
    /// Print one JSON summary on stdout instead of the human-readable report.
    #[arg(long)]
    json: bool,
}

fn run_sweep(args: &SweepArgs, progress: &Progress) -> Result<()> {
    use rsm_reference::study::sweep::{self, SweepSettings, Vary};
    let pool = thread_pool(args.threads)?;
    let scene_args = SceneArgs {
        file: args.scene.clone(),
        width: args.width,
        height: args.height,
        rsm_size: args.rsm_size,
        samples: args.samples,
        r_max: args.r_max,
        estimator: args.estimator.clone(),
        seed: args.seed,
        min_distance: args.min_distance,
        threads: args.threads,
    };
    let render_args = RenderArgs {
        scene: scene_args,
        out: args.out.clone(),
        json: args.json,
        ..RenderArgs::default()
    };
    let (mut scene, base) = load(&render_args.scene, &render_args.out)?;
    if args.width.is_none() && args.height.is_none() {
        let c = &mut scene.camera;
        let aspect = f64::from(c.height) / f64::from(c.width.max(1));
        c.width = 320;
        c.height = ((320.0 * aspect).round() as u32).max(1);
        c.validate()?;
    }
    let varies = if args.vary.is_empty() {
        vec![Vary::parse("samples=16,64,256,1024")?]
    } else {
        args.vary
            .iter()
            .map(|v| Vary::parse(v))
            .collect::<Result<Vec<_>>>()?
    };
    let study = study_settings(&ReferenceArgs {
        render: render_args,
        spp: args.spp,
        reference_seed: args.reference_seed,
    })?;
    let points = sweep::configurations(&base, &scene.lights, &varies)?.len();
    let threads = pool.current_num_threads();
    let progress = progress.clone().showing(!args.json);
    if !args.json {
        print_parameters("sweep", &scene, &base, threads);
        say!(
            "  reference  {} samples per pixel, seed {}",
            study.spp,
            study.seed
        );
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
    let mut parameters = parameters_json(&scene, &base, threads);
    parameters["reference"] = json!({ "spp": settings.study.spp, "seed": settings.study.seed });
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
    let files = report::write_sweep(
        &result,
        &scene.source,
        &without_threads(&parameters),
        &args.out,
    )?;
    if args.json {
        say!(
            "{}",
            json!({
                "scene": scene.source,
                "parameters": parameters,
                "points": result.rows.len(),
                "seconds": seconds,
                "outputs": {
                    "csv": path_str(&files.csv),
                    "report": path_str(&files.report),
                    "plots": files.plots.iter().map(|p| path_str(p)).collect::<Vec<_>>(),
                },
            })
        );
    } else {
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
        say!("  {}", files.report.display());
        say!(
            "  {} plot files in {}",
            files.plots.len(),
            args.out.display()
        );
    }
    Ok(())
}

/// `rsm conform`'s arguments (docs/conformance.md).
#[derive(Args, Debug)]
struct ConformArgs {
    /// The export directory written by `rsm export` (its G-buffer, RSMs and params.json).
    export: PathBuf,
    /// One or more candidate frames (EXR, linear radiance, plain R, G, B), each made with an
    /// independent pattern; their mean is tested.
    #[arg(required = true)]
    candidates: Vec<PathBuf>,
    /// Samples per pixel in each frame, K.
    #[arg(long)]
    samples: u32,
    /// The candidate's weights: unbiased (inverse density) or paper (xi1^2).
    #[arg(long, default_value = "unbiased", value_parser = ["unbiased", "paper"])]
    estimator: String,
    /// The density of the candidate's sample points over the disc: uniform-disc or polar
    /// (r = R xi1, theta = 2 pi xi2).
    #[arg(long, value_parser = ["uniform-disc", "polar"])]
    density: String,
    /// How the pattern is shared: per-pixel (own rotation per pixel) or shared (one
    /// pattern for all pixels; the global test then needs two or more frames).
    #[arg(long, default_value = "per-pixel", value_parser = ["per-pixel", "shared"])]
    pattern: String,
    /// The false-alarm rate of the verdict, in (0, 1).
    #[arg(long, default_value_t = 0.01)]
    alpha: f64,
    /// The correction over pixels: bh (Benjamini-Hochberg) or holm-sidak.
    #[arg(long, default_value = "bh", value_parser = ["bh", "holm-sidak"])]
    correction: String,
    /// Print the figures without a verdict (exit 0): for denoised or filtered images.
    #[arg(long)]
    report_only: bool,
    /// Write the report as JSON to this file; "-" prints only the JSON on stdout.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Write report.json and the z and p-value maps (EXR and PNG) into this directory.
    #[arg(long)]
    out: Option<PathBuf>,
}

/// Runs `rsm conform` and returns its exit status.
fn run_conform(args: &ConformArgs) -> ExitCode {
    use rsm_reference::conform::{self, Correction, Density, PatternSharing, SampledEstimator};
    let options = conform::ConformOptions {
        export: args.export.clone(),
        candidates: args.candidates.clone(),
        estimator: if args.estimator == "paper" {
            SampledEstimator::Paper
        } else {
            SampledEstimator::Unbiased
        },
        density: if args.density == "polar" {
            Density::Polar
        } else {
            Density::UniformDisc
        },
        tests: conform::TestOptions {
            samples: args.samples,
            alpha: args.alpha,
            correction: if args.correction == "holm-sidak" {
                Correction::HolmSidak
            } else {
                Correction::BenjaminiHochberg
            },
            pattern: if args.pattern == "shared" {
                PatternSharing::Shared
            } else {
                PatternSharing::PerPixel
            },
        },
        report_only: args.report_only,
        out: args.out.clone(),
    };
    // No report replaces a candidate frame or a file of the export (checked before the work).
    let guard = rsm_reference::image::atomic::OutputGuard::new(args.candidates.iter());
    let guarded = match &args.json {
        Some(path) if path != Path::new("-") => guard.check(path),
        _ => Ok(()),
    };
    let result = guarded
        .and_then(|()| conform::run(&options))
        .and_then(|run| {
            let json_stdout = args.json.as_deref() == Some(Path::new("-"));
            match &args.json {
                Some(_) if json_stdout => say!(
                    "{}",
                    serde_json::to_string_pretty(&run.json).unwrap_or_default()
                ),
                Some(path) => conform::report::write_json(path, &run.json)?,
                None => {}
            }
            if !json_stdout {
                say!("rsm conform: {}", args.export.display());
                use std::io::Write as _;
                let _ = write!(std::io::stdout(), "{}", run.summary);
            }
            Ok(run.verdict)
        });
    match result {
        Ok(conform::Verdict::Fail) => ExitCode::from(1),
        Ok(_) => ExitCode::SUCCESS,
        Err(e) => {
            complain!("error: {e}");
            let code = match e {
                Error::Write { .. } => 3,
                e => e.exit_code().clamp(1, 255) as u8,
            };
            ExitCode::from(code)
        }
    }
}
