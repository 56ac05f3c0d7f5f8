//! The `rsm-gpu` program: its output passes `rsm compare`'s gate through the files alone,
//! bad exports exit 2 naming the file (with or without a GPU: the export is read first),
//! and a missing adapter exits 3 with a clear message.

use std::path::Path;
use std::process::Command;

use rsm_reference::compare::{self, CompareOptions, PixelTolerance, Thresholds};
use rsm_reference::export;
use rsm_reference::image::exr;
use rsm_reference::progress::Progress;
use rsm_reference::scene::file;
use rsm_reference::settings::Estimator;

fn rsm_gpu(args: &[&str], envs: &[(&str, &str)]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_rsm-gpu"))
        .args(args)
        .envs(envs.iter().copied())
        .output()
        .expect("rsm-gpu runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// A small export (80x60, 64^2 RSM) of the built-in Cornell box.
fn small_export(dir: &Path, estimator: Estimator) {
    let (mut scene, mut settings) = file::builtin_cornell().expect("the built-in scene loads");
    scene.camera.width = 80;
    scene.camera.height = 60;
    settings.rsm.size = 64;
    settings.gather.samples = 48;
    settings.gather.estimator = estimator;
    export::export(&scene, &settings, dir, &Progress::none()).expect("the export succeeds");
}

fn path(p: &Path) -> &str {
    p.to_str().expect("a UTF-8 temporary path")
}

#[test]
fn the_program_writes_an_exr_that_passes_the_gate() {
    let dir = tempfile::tempdir().expect("a temporary directory");
    small_export(dir.path(), Estimator::Unbiased);
    let out = dir.path().join("gpu.exr");
    let (code, stdout, stderr) = rsm_gpu(
        &["gather", path(dir.path()), "--out", path(&out), "--json"],
        &[],
    );
    if code == 3 && std::env::var("RSM_GPU_REQUIRED").as_deref() != Ok("1") {
        eprintln!("SKIPPED (no GPU adapter): {stderr}");
        return;
    }
    assert_eq!(code, 0, "{stdout}\n{stderr}");
    let doc: serde_json::Value = serde_json::from_str(&stdout).expect("--json prints JSON");
    assert_eq!(doc["samples"], 48);
    assert!(doc["ms"]["dispatch_readback"].as_f64().expect("a time") > 0.0);
    let candidate = exr::read_rgb(&out, Some("")).expect("plain R, G, B");
    let s = export::read_expected(dir.path()).expect("S reads");
    let mask = compare::load_mask(&dir.path().join("gbuffer.exr"), None, s.width, s.height)
        .expect("the mask reads");
    let options = CompareOptions {
        pixel_tolerance: PixelTolerance {
            abs: 1e-9,
            rel: 1e-5,
        },
        mask: Some(mask),
        thresholds: Thresholds {
            max_fraction_over: Some(1e-3),
            max_rel_mse: Some(1e-10),
            ..Thresholds::default()
        },
        ..CompareOptions::default()
    };
    let report = compare::compare(&candidate, &s, &options).expect("compares");
    assert!(report.passed(), "{}", report.summary());
}

#[test]
fn bad_exports_exit_2_and_name_the_file() {
    let dir = tempfile::tempdir().expect("a temporary directory");
    let out = dir.path().join("gpu.exr");
    let gather = |d: &Path| rsm_gpu(&["gather", path(d), "--out", path(&out)], &[]);

    // No export at all.
    let (code, _, stderr) = gather(&dir.path().join("missing"));
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("params.json"), "{stderr}");

    // A truncated pattern.bin.
    let d = dir.path().join("truncated");
    small_export(&d, Estimator::Unbiased);
    let bytes = std::fs::read(d.join("pattern.bin")).expect("reads");
    std::fs::write(d.join("pattern.bin"), &bytes[..bytes.len() - 3]).expect("writes");
    let (code, _, stderr) = gather(&d);
    assert_eq!(code, 2, "{stderr}");
    assert!(
        stderr.contains("pattern.bin") && stderr.contains("16-byte"),
        "{stderr}"
    );

    // An RSM that is not one (the G-buffer: another size, no flux).
    std::fs::write(d.join("pattern.bin"), &bytes).expect("writes");
    std::fs::copy(d.join("gbuffer.exr"), d.join("rsm.exr")).expect("copies");
    let (code, _, stderr) = gather(&d);
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("rsm.exr"), "{stderr}");

    // An exhaustive estimator: not what the shader computes.
    let d = dir.path().join("exhaustive");
    small_export(&d, Estimator::ExhaustiveDisc);
    let (code, _, stderr) = gather(&d);
    assert_eq!(code, 2, "{stderr}");
    assert!(
        stderr.contains("params.json") && stderr.contains("gather.estimator"),
        "{stderr}"
    );

    // A bad option.
    let d = dir.path().join("truncated");
    let (code, _, stderr) = rsm_gpu(
        &["gather", path(&d), "--out", path(&out), "--bug", "nope"],
        &[],
    );
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("--bug"), "{stderr}");
    assert!(!out.exists());
}

#[test]
fn without_an_adapter_the_program_exits_3_and_says_why() {
    let dir = tempfile::tempdir().expect("a temporary directory");
    small_export(dir.path(), Estimator::Paper);
    let out = dir.path().join("gpu.exr");
    // GL is not compiled in: with only it allowed there is no adapter on any machine.
    let (code, _, stderr) = rsm_gpu(
        &["gather", path(dir.path()), "--out", path(&out)],
        &[("WGPU_BACKEND", "gl")],
    );
    assert_eq!(code, 3, "{stderr}");
    assert!(stderr.contains("no GPU adapter"), "{stderr}");
    assert!(stderr.contains("mesa-vulkan-drivers"), "{stderr}");
    assert!(!out.exists());
}
