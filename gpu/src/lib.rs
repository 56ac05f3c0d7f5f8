//! `rsm-gpu`: the RSM gather as a WGSL compute shader driven by wgpu, the first client of
//! `rsm-reference`'s validation kit (docs/validation.md).
//!
//! It reads what `rsm export` wrote, runs the `paper` or `unbiased` gather on any Vulkan
//! (or Metal, DX12) device, headless, and writes the indirect radiance as an EXR that
//! `rsm compare` diffs against the exported `S`:
//!
//! ```text
//! rsm export --out export --width 320 --height 240 --rsm-size 128 --samples 64
//! rsm-gpu gather export --out gpu.exr
//! rsm compare gpu.exr export/indirect.exr --mask export/gbuffer.exr --pixel-rel 1e-4 ...
//! ```
//!
//! Modules, in the order the work runs: [`export`] reads and checks the files, [`device`]
//! opens the adapter, [`pass`] uploads, dispatches `gather.wgsl` and reads back, [`output`]
//! writes the EXR. The main crate never depends on a graphics API; this one depends on it
//! (for its EXR reader and writer, its error type and, in the tests, `compare`).

pub mod device;
pub mod error;
pub mod export;
pub mod output;
pub mod pass;

pub use error::{Error, Result};
