//! The error study: the terms add up, the noise floors are where they belong, and the
//! `study` and `reference` commands write what they claim.

use std::process::Command;

use rsm_reference::progress::Progress;
use rsm_reference::scene::file;
use rsm_reference::study::decomposition::{StudySettings, render_study};

fn small_cornell() -> rsm_reference::scene::Scene {
    let mut scene = file::builtin_cornell().expect("built-in scene");
    scene.camera.width = 48;
    scene.camera.height = 36;
    scene.settings.rsm.size = 32;
    scene.settings.gather.samples = 32;
    scene
}

#[test]
fn the_terms_add_up_to_the_total_and_carry_their_noise() {
    let scene = small_cornell();
    let settings = StudySettings {
        spp: 8,
        ..StudySettings::default()
    };
    let images = render_study(&scene, &settings, &Progress::none()).expect("study");
    let m = images.metrics(&settings).expect("metrics");
    let term = |name: &str| m.terms.iter().find(|t| t.name == name).expect(name);
    let parts = [
        "interpolation",
        "sampling",
        "truncation",
        "discretization",
        "visibility",
    ];
    for c in 0..3 {
        let sum: f64 = parts.iter().map(|p| term(p).mean[c]).sum();
        let total = term("total").mean[c];
        // Differences of f64 means: exact up to f64 rounding of the five means.
        assert!(
            (sum - total).abs() <= 1e-12 * total.abs().max(1e-3),
            "{sum} vs {total}"
        );
    }
    // Terms between deterministic images have no noise floor; terms with T or U do.
    for name in ["interpolation", "sampling", "truncation"] {
        assert_eq!(term(name).noise_floor, 0.0, "{name}");
    }
    for name in ["discretization", "visibility", "total"] {
        assert!(term(name).noise_floor > 0.0, "{name}");
    }
    assert!(m.t_standard_error > 0.0 && m.u_standard_error > 0.0);
    // The truncation term is large and negative on the Cornell box with r_max = 0.1
    // (DESIGN.md: receivers see only the texels near their projection).
    assert!(
        term("truncation").share_of_t < -0.5,
        "{}",
        term("truncation").share_of_t
    );
    assert!(m.covered_pixels > 0 && m.covered_pixels <= 48 * 36);
}

#[test]
fn study_and_reference_commands_write_their_files() {
    let dir = tempfile::tempdir().expect("tempdir");
    let common = [
        "--width",
        "32",
        "--height",
        "24",
        "--rsm-size",
        "32",
        "--samples",
        "16",
        "--spp",
        "4",
        "--json",
        "--threads",
        "2",
    ];
    let out = Command::new(env!("CARGO_BIN_EXE_rsm"))
        .args(["study", "--out", "s"])
        .args(common)
        .current_dir(dir.path())
        .output()
        .expect("run");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    let terms = summary["metrics"]["terms"].as_array().expect("terms");
    assert_eq!(terms.len(), 7);
    let exr =
        rsm_reference::image::exr::read_channels(&dir.path().join("s/study.exr")).expect("exr");
    for layer in [
        "S",
        "I",
        "Dr",
        "D",
        "U",
        "T",
        "direct",
        "direct_traced",
        "T_se",
        "U_se",
        "error_visibility",
        "error_total",
    ] {
        assert!(
            exr.get(&format!("{layer}.R")).is_some(),
            "{layer} missing from study.exr"
        );
    }
    let html = std::fs::read_to_string(dir.path().join("s/report.html")).expect("report");
    assert!(
        html.matches("data:image/png;base64,").count() >= 7 + 7,
        "at least 7 previews and 7 error maps"
    );
    for t in terms {
        assert!(html.contains(t["name"].as_str().expect("name")));
    }
    let metrics: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("s/metrics.json")).expect("read"),
    )
    .expect("json");
    assert_eq!(
        metrics["metrics"]["terms"].as_array().map(Vec::len),
        Some(7)
    );

    let out = Command::new(env!("CARGO_BIN_EXE_rsm"))
        .args(["reference", "--out", "r"])
        .args(common)
        .current_dir(dir.path())
        .output()
        .expect("run");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let exr =
        rsm_reference::image::exr::read_channels(&dir.path().join("r/reference.exr")).expect("exr");
    for layer in [
        "T",
        "T_a",
        "T_b",
        "T_se",
        "U",
        "U_a",
        "U_b",
        "U_se",
        "direct_traced",
        "direct",
    ] {
        assert!(
            exr.get(&format!("{layer}.G")).is_some(),
            "{layer} missing from reference.exr"
        );
    }
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert!(summary["mean"]["T"][0].as_f64().expect("T") > 0.0);
    assert!(summary["standard_error"]["T"][0].as_f64().expect("se") > 0.0);
}

#[test]
fn too_few_reference_samples_are_refused() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = Command::new(env!("CARGO_BIN_EXE_rsm"))
        .args(["study", "--out", "s", "--spp", "1"])
        .current_dir(dir.path())
        .output()
        .expect("run");
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--spp"));
    assert!(!dir.path().join("s").exists());
}
