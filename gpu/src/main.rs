//! `rsm-gpu`: the RSM gather on a GPU, from `rsm export`'s files.
//!
//! ```text
//! rsm-gpu gather EXPORT_DIR --out gpu.exr [--estimator unbiased|paper]
//!     [--bug half-texel|no-inv-pi] [--order sequential|lanes8] [--repeat N] [--json]
//!     [--own-pattern SEED]
//! rsm-gpu adapter
//! ```
//!
//! Exit status: 0 success, 2 unusable input (the message names the file), 3 no GPU adapter,
//! 1 a GPU or write failure.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use clap::{Parser, Subcommand};
use rsm_gpu::device::Gpu;
use rsm_gpu::error::{Error, Result};
use rsm_gpu::export::{Estimator, ExportedFrame};
use rsm_gpu::output;
use rsm_gpu::pass::{self, Bug, GatherOptions, Order};

#[derive(Parser)]
#[command(
    name = "rsm-gpu",
    version,
    about = "The RSM gather as a WGSL compute shader (wgpu), from rsm export's files"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Gathers the indirect radiance of an export and writes it as an EXR.
    Gather(GatherArgs),
    /// Prints the adapter that `gather` would use.
    Adapter,
}

#[derive(clap::Args)]
struct GatherArgs {
    /// The directory `rsm export` wrote.
    export: PathBuf,
    /// The output EXR (plain R, G, B, W/m^2/sr).
    #[arg(long)]
    out: PathBuf,
    /// Recompute the weights for this estimator (`unbiased`, `paper`) from the exported
    /// random numbers, as an engine making its own pattern would (default: the weights of
    /// pattern.bin, the export's estimator).
    #[arg(long)]
    estimator: Option<String>,
    /// Plant a bug (`half-texel`, `no-inv-pi`) to see the comparison catch it.
    #[arg(long)]
    bug: Option<String>,
    /// Summation order: `sequential` (one running sum, default) or `lanes8` (the
    /// reference's eight partial sums).
    #[arg(long, default_value = "sequential")]
    order: String,
    /// Dispatch this many times; the reported gather time is the minimum.
    #[arg(long, default_value_t = 1)]
    repeat: u32,
    /// Print the timings as one JSON object on stdout.
    #[arg(long)]
    json: bool,
    /// Own-pattern mode: rotate the pattern per pixel from a hash of the pixel and this
    /// seed (unbiased weights, polar density), as engines do; judge the result with
    /// `rsm conform EXPORT OUT --samples K --density polar`.
    #[arg(long)]
    own_pattern: Option<u32>,
}

fn parse<T>(
    value: Option<&str>,
    option: &str,
    names: &str,
    f: fn(&str) -> Option<T>,
) -> Result<Option<T>> {
    match value {
        None => Ok(None),
        Some(v) => f(v).map(Some).ok_or_else(|| {
            Error::Reference(rsm_reference::Error::parameter(
                option,
                format!("`{v}`; expected {names}"),
            ))
        }),
    }
}

fn ms(d: std::time::Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

fn run_gather(args: &GatherArgs) -> Result<()> {
    let total = Instant::now();
    let options = GatherOptions {
        estimator: parse(
            args.estimator.as_deref(),
            "--estimator",
            "unbiased or paper",
            Estimator::from_name,
        )?,
        bug: parse(
            args.bug.as_deref(),
            "--bug",
            "half-texel or no-inv-pi",
            Bug::from_name,
        )?,
        order: parse(
            Some(&args.order),
            "--order",
            "sequential or lanes8",
            Order::from_name,
        )?
        .unwrap_or_default(),
        repeat: args.repeat.max(1),
        own_pattern: args.own_pattern,
    };
    // The input first: a bad export is reported whether or not there is a GPU.
    let start = Instant::now();
    let frame = ExportedFrame::read(&args.export)?;
    let read = start.elapsed();
    let start = Instant::now();
    let gpu = Gpu::open()?;
    let open = start.elapsed();
    let (image, t) = pass::gather(&gpu, &frame, &options)?;
    let start = Instant::now();
    output::write(&args.out, &image)?;
    let write = start.elapsed();
    let total = total.elapsed();
    let estimator = options.estimator.unwrap_or(frame.estimator);
    if args.json {
        let doc = serde_json::json!({
            "adapter": gpu.describe(),
            "export": args.export,
            "out": args.out,
            "width": frame.width,
            "height": frame.height,
            "rsm_size": frame.map_size,
            "samples": frame.pattern.len(),
            "lights": frame.lights.len(),
            "estimator": estimator.name(),
            "bug": args.bug,
            "order": args.order,
            "ms": {
                "read_export": ms(read),
                "open_device": ms(open),
                "upload": ms(t.upload),
                "pipeline": ms(t.pipeline),
                "dispatch_readback": ms(t.dispatch_readback),
                "all_dispatches": t.all_dispatches.iter().map(|&d| ms(d)).collect::<Vec<_>>(),
                "write": ms(write),
                "total": ms(total),
            },
        });
        println!("{doc:#}");
    } else {
        println!("rsm-gpu: {}", gpu.describe());
        println!(
            "  {}x{} pixels, RSM {}^2 x {} light(s), {} samples, {}{}",
            frame.width,
            frame.height,
            frame.map_size,
            frame.lights.len(),
            frame.pattern.len(),
            estimator.name(),
            args.bug
                .as_deref()
                .map(|b| format!(", bug {b}"))
                .unwrap_or_default()
        );
        println!("  read export        {:9.1} ms", ms(read));
        println!("  open device        {:9.1} ms", ms(open));
        println!("  upload             {:9.1} ms", ms(t.upload));
        println!("  pipeline           {:9.1} ms", ms(t.pipeline));
        println!(
            "  dispatch+readback  {:9.1} ms (min of {})",
            ms(t.dispatch_readback),
            t.all_dispatches.len()
        );
        println!("  write              {:9.1} ms", ms(write));
        println!("  total              {:9.1} ms", ms(total));
        println!("wrote {}", args.out.display());
    }
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Gather(args) => run_gather(args),
        Command::Adapter => Gpu::open().map(|gpu| println!("{}", gpu.describe())),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("rsm-gpu: error: {e}");
            ExitCode::from(e.exit_code().clamp(1, 255) as u8)
        }
    }
}
