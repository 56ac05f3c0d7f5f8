//! The RSM gather implemented a second time, from `rsm export`'s files alone.
//!
//! ```text
//! rsm export --out export --width 320 --height 240 --rsm-size 128 --samples 64
//! cargo run --release -p independent-gather -- export independent.exr
//! rsm compare independent.exr export/indirect.exr --mask export/gbuffer.exr \
//!     --pixel-rel 1e-5 --pixel-abs 1e-9 --max-fraction-over 0
//! ```
//!
//! `--bit-exact` sums each receiver's samples in the reference's order (eight partial sums;
//! docs/validation.md), which reproduces `S` to the bit; the default is one running sum.
//! `--variant NAME` plants a typical bug (`missing-inv-pi`,
//! `paper-weights`, `half-texel`), which the comparison then reports. See `gather.rs` for
//! the implementation and docs/validation.md for the conventions it follows.

// `gather::gather` is the entry point `tests/export.rs` uses; this program calls `gather_in_order`.
#[allow(dead_code)]
mod gather;

use std::io::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

use rsm_reference::image::{Image, exr};

/// The program's usage, printed by `--help` (exit 0) and after an argument error (exit 2).
const USAGE: &str = "\
usage: independent_gather EXPORT_DIR [OUT.exr] [--variant NAME] [--bit-exact]

Runs the RSM gather from the files `rsm export` wrote into EXPORT_DIR and writes the
result to OUT.exr (default: EXPORT_DIR/independent.exr).

  --bit-exact     sum each receiver's samples in the reference's order (reproduces S
                  to the bit)
  --variant NAME  plant a typical bug: correct (default), missing-inv-pi,
                  paper-weights, half-texel";

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.iter().any(|a| a == "--help" || a == "-h") {
        // A closed stdout (`| head`) is no error.
        let _ = writeln!(std::io::stdout(), "{USAGE}");
        return ExitCode::SUCCESS;
    }
    let mut positional = Vec::new();
    let mut variant = gather::Variant::Correct;
    let mut order = gather::Order::Sequential;
    let mut k = 0;
    while k < args.len() {
        if args[k] == "--variant" {
            let Some(v) = args.get(k + 1).and_then(|n| gather::Variant::from_name(n)) else {
                let _ = writeln!(
                    std::io::stderr(),
                    "--variant takes correct, missing-inv-pi, paper-weights or half-texel"
                );
                return ExitCode::from(2);
            };
            variant = v;
            k += 2;
        } else if args[k] == "--bit-exact" {
            order = gather::Order::Lanes8;
            k += 1;
        } else if args[k].starts_with('-') {
            let _ = writeln!(
                std::io::stderr(),
                "error: unknown option `{}`\n{USAGE}",
                args[k]
            );
            return ExitCode::from(2);
        } else {
            positional.push(args[k].clone());
            k += 1;
        }
    }
    let Some(dir) = positional.first().map(PathBuf::from) else {
        let _ = writeln!(
            std::io::stderr(),
            "error: no export directory given\n{USAGE}"
        );
        return ExitCode::from(2);
    };
    let out = positional
        .get(1)
        .map_or_else(|| dir.join("independent.exr"), PathBuf::from);
    let g = match gather::gather_in_order(&dir, variant, order) {
        Ok(g) => g,
        Err(e) => {
            let _ = writeln!(std::io::stderr(), "error: {e}");
            return ExitCode::from(2);
        }
    };
    let image = Image {
        width: g.width,
        height: g.height,
        pixels: g
            .pixels
            .iter()
            .map(|p| glam::Vec3::from_array(*p))
            .collect(),
    };
    if let Err(e) = exr::write_rgb(&out, &image, "") {
        let _ = writeln!(std::io::stderr(), "error: {e}");
        return ExitCode::from(1);
    }
    let _ = writeln!(std::io::stdout(), "wrote {} ({variant:?})", out.display());
    ExitCode::SUCCESS
}
