//! `rsm`: the command-line program. See `rsm --help` and README.md.
//!
//! This file parses the command line, installs Ctrl-C, and hands each command to its module
//! under `cmd/`, which calls the library and prints.

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use clap::{Parser, Subcommand};

use rsm_reference::error::Error;
use rsm_reference::progress::Progress;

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

mod cmd;

/// Reflective Shadow Maps (Dachsbacher and Stamminger 2005), a CPU reference.
///
/// With no command, `rsm [SCENE] [OPTIONS]` runs the error study (`rsm study`, with the
/// same options) on SCENE, by default the built-in Cornell box, into `out/`.
#[derive(Parser, Debug)]
#[command(
    name = "rsm",
    version,
    about,
    long_about,
    args_conflicts_with_subcommands = true,
    subcommand_value_name = "COMMAND",
    subcommand_help_heading = "Commands"
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    /// With no command: the study's options (see `rsm study --help`).
    #[command(flatten)]
    study: cmd::study::StudyArgs,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Render a scene: direct light (shadow-mapped), indirect light (RSM gather), and the RSM.
    ///
    /// Writes into the output directory: render.exr (layers direct, indirect, combined;
    /// linear radiance in W/m^2/sr), direct.png, indirect.png, combined.png (tone-mapped
    /// previews) and rsm.exr (position, normal, flux, depth).
    Render(cmd::render::RenderArgs),
    /// Export everything a GPU implementation needs to reproduce the sampled RSM image S.
    ///
    /// Writes into the output directory (docs/validation.md documents each file):
    /// params.json (parameters, matrices, conventions), rsm.exr (rsm-K.exr per light when
    /// several), gbuffer.exr (camera G-buffer with a coverage mask), pattern.bin and
    /// pattern.json (the sample pattern) and indirect.exr (S, linear radiance).
    Export(cmd::export::ExportArgs),
    /// Write the scene for Mitsuba 3 (--format mitsuba) or pbrt-v4 (--format pbrt), to
    /// check the ground truth with another renderer (docs/interop.md).
    ///
    /// Writes scene.xml (Mitsuba: path max_depth $max_depth, default 3; 2 is the direct
    /// light) or scene.pbrt and direct.pbrt (pbrt: maxdepth 2 and 1), the meshes under
    /// meshes/ and the textures under textures/. The renderer's image with one bounce minus
    /// its direct light is `rsm reference --pixel-filter box`'s T. A spot light whose
    /// falloff the renderer does not have is refused (Mitsuba: linear-angle, pbrt:
    /// smoothstep-cos).
    ExportScene(cmd::export_scene::ExportSceneArgs),
    /// Compare an image (EXR or 8-bit PNG) against a reference; exit 0 pass, 1 fail, 2
    /// unusable input, 3 when the report cannot be written.
    ///
    /// Prints mean absolute error, RMSE, relative MSE, the maximum absolute error and where,
    /// the fraction of pixels over a per-pixel tolerance, FLIP, and NaN/inf pixels of the
    /// candidate (always a failure). The limits (--tolerance, --max-*) decide pass or fail;
    /// without any, a documented default gate does.
    Compare(Box<cmd::compare::CompareArgs>),
    /// Test candidate frames of a sampled gather with its own pattern against the exact
    /// per-pixel expectation and variance computed from an export; exit 0 pass, 1 fail,
    /// 2 unusable input, 3 when an output cannot be written (docs/conformance.md).
    Conform(Box<cmd::conform::ConformArgs>),
    /// Render the path-traced ground truth: T (true one-bounce), U (unoccluded one-bounce)
    /// and the ray-traced direct light, each with its noise.
    ///
    /// Writes reference.exr (layers T, T_a, T_b, T_se, U, U_a, U_b, U_se, direct_traced,
    /// direct: linear radiance; _a/_b are the independent half-sample images, _se the
    /// per-pixel standard error) and T.png, U.png, direct_traced.png. With --pixel-filter
    /// box the references are averages over each pixel's area, and reference.exr also holds
    /// direct_traced_a, direct_traced_b and direct_traced_se (docs/interop.md).
    Reference(cmd::reference::ReferenceArgs),
    /// Put the tiles of `rsm reference --tile K/N` (one directory each) back together into
    /// the frame: reference.exr and the previews, byte for byte those of the whole run.
    Merge(cmd::merge::MergeArgs),
    /// The error study: S, I, Dr, D, U and T, and the error split into its causes
    /// (interpolation, sampling, truncation, discretization, visibility).
    ///
    /// Writes study.exr (every quantity and error term), a PNG per quantity, a false-colour
    /// error map per term, metrics.json and report.html. `rsm` with no command runs this,
    /// with the same options (on the built-in Cornell box, into out/, by default).
    Study(cmd::study::StudyArgs),
    /// A parameter sweep of the error study: the study at every point of the cartesian
    /// product of the --vary lists, the references T and U computed once.
    ///
    /// Writes sweep.csv (one row per point: every parameter, every term's metrics, seconds
    /// per stage), a plot per term and swept parameter (NAME_vs_PARAM.svg and .png, log-log
    /// with the fitted slope), cost.svg/.png (error against time) and report.html.
    Sweep(cmd::sweep::SweepArgs),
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
    let result = match &cli.command {
        Some(Command::Render(args)) => cmd::render::run(args, &progress),
        Some(Command::Export(args)) => cmd::export::run(args, &progress),
        Some(Command::ExportScene(args)) => cmd::export_scene::run(args),
        Some(Command::Compare(args)) => match cmd::compare::run(args) {
            Ok(true) => Ok(()),
            Ok(false) => return ExitCode::from(1),
            // Exit 1 means "differs" for CI: a report that cannot be written is not that.
            Err(e @ Error::Write { .. }) => {
                complain!("error: {e}");
                return ExitCode::from(3);
            }
            Err(e) => Err(e),
        },
        Some(Command::Conform(args)) => return cmd::conform::run(args),
        Some(Command::Reference(args)) => cmd::reference::run(args, &progress),
        Some(Command::Merge(args)) => cmd::merge::run(args),
        Some(Command::Study(args)) => cmd::study::run(args, &progress),
        Some(Command::Sweep(args)) => cmd::sweep::run(args, &progress),
        None => cmd::study::run(&cli.study, &progress),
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

/// The directory a command writes into (none for `compare` and `conform`, whose outputs
/// are single files written quickly at the end).
fn output_dir(cli: &Cli) -> Option<PathBuf> {
    match &cli.command {
        Some(Command::Render(a)) => Some(a.out.clone()),
        Some(Command::Export(a)) => Some(a.out_dir()),
        Some(Command::ExportScene(a)) => Some(a.out.clone()),
        Some(Command::Reference(a)) => Some(a.out.clone()),
        Some(Command::Merge(a)) => Some(a.out.clone()),
        Some(Command::Study(a)) => Some(a.out.clone()),
        Some(Command::Sweep(a)) => Some(a.out.clone()),
        Some(Command::Compare(_)) | Some(Command::Conform(_)) => None,
        None => Some(cli.study.out.clone()),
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
