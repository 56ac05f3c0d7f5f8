//! The command line as a user's habits expect it: the default command takes the study's
//! options, a command offers only the options that change its result, `--json` means the
//! same everywhere, and every mean is over the pixels that see a surface.

use std::path::Path;

mod common;

use common::rsm;

/// A scene file of 48x36 pixels on the shipped Cornell box's geometry.
fn scene_dir() -> tempfile::TempDir {
    common::cornell_dir(&common::scene_toml(48, 36, "", 32, 8))
}

fn json(text: &str) -> serde_json::Value {
    serde_json::from_str(text.trim()).unwrap_or_else(|e| panic!("{e}: {text}"))
}

#[test]
fn with_no_command_rsm_runs_the_study_with_its_options() {
    let dir = scene_dir();
    let d = dir.path();
    // A scene file and the study's flags, no command.
    let (code, stdout, stderr) = rsm(&["scene.toml", "--spp", "2", "--out", "o", "--json"], d);
    assert_eq!(code, 0, "{stderr}");
    let v = json(&stdout);
    assert_eq!(v["parameters"]["camera"]["width"], 48);
    assert_eq!(v["parameters"]["reference"]["spp"], 2);
    assert!(d.join("o/study.exr").is_file());
    // Flags alone: the built-in Cornell box at that size.
    let (code, stdout, stderr) = rsm(
        &[
            "--width", "24", "--height", "18", "--spp", "2", "--out", "p",
        ],
        d,
    );
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.contains("rsm study: <built-in cornell>"), "{stdout}");
    assert!(d.join("p/report.html").is_file());
}

#[test]
fn a_mistyped_command_is_named_as_neither_scene_nor_command() {
    let dir = tempfile::tempdir().expect("tempdir");
    let (code, _, stderr) = rsm(&["stduy"], dir.path());
    assert_eq!(code, 2);
    assert!(
        stderr.contains("stduy") && stderr.contains("not a command"),
        "{stderr}"
    );
    assert!(stderr.contains("study"), "{stderr}");
    assert!(!dir.path().join("out").exists());
}

#[test]
fn a_command_refuses_the_flags_that_would_not_change_its_result() {
    let dir = scene_dir();
    let d = dir.path();
    // The ground truth does not depend on the gather.
    for flag in [
        &["--samples", "1"][..],
        &["--estimator", "paper"],
        &["--r-max", "0.5"],
        &["--seed", "3"],
    ] {
        let mut args = vec!["reference", "scene.toml", "--spp", "2", "--out", "r"];
        args.extend(flag);
        let (code, _, stderr) = rsm(&args, d);
        assert_eq!(code, 2, "{flag:?}");
        assert!(stderr.contains(flag[0]), "{flag:?}: {stderr}");
    }
    assert!(!d.join("r").exists());
    // What it does depend on is offered, and named in its header (not the gather's line).
    let (code, stdout, stderr) = rsm(
        &[
            "reference",
            "scene.toml",
            "--spp",
            "2",
            "--out",
            "r",
            "--rsm-size",
            "16",
            "--min-distance",
            "0.01",
        ],
        d,
    );
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.contains("shadow map 16x16"), "{stdout}");
    assert!(stdout.contains("min-distance 0.01 m"), "{stdout}");
    assert!(!stdout.contains("estimator"), "{stdout}");
    // A sweep's fixed flag for a parameter it also varies.
    let (code, _, stderr) = rsm(
        &[
            "sweep",
            "scene.toml",
            "--vary",
            "samples=4,8",
            "--samples",
            "16",
            "--spp",
            "2",
            "--out",
            "s",
        ],
        d,
    );
    assert_eq!(code, 2);
    assert!(
        stderr.contains("--samples") && stderr.contains("varied"),
        "{stderr}"
    );
    // compare: options of an output or a metric that is not asked for.
    // (Refused by the parser, before the files are read: they need not exist.)
    for (args, named) in [
        (
            &["compare", "a.exr", "b.exr", "--error-map-max", "1"][..],
            "--error-map",
        ),
        (
            &["compare", "a.exr", "b.exr", "--mask-channel", "R"],
            "--mask",
        ),
        (
            &[
                "compare",
                "a.exr",
                "b.exr",
                "--no-flip",
                "--pixels-per-degree",
                "30",
            ],
            "--pixels-per-degree",
        ),
        (
            &[
                "compare",
                "a.exr",
                "b.exr",
                "--no-flip",
                "--max-flip",
                "0.1",
            ],
            "--max-flip",
        ),
    ] {
        let (code, _, stderr) = rsm(args, d);
        assert_eq!(code, 2, "{args:?}: {stderr}");
        assert!(stderr.contains(named), "{args:?}: {stderr}");
        assert!(!stderr.contains("a.exr"), "{args:?}: {stderr}");
    }
}

#[test]
fn json_alone_prints_it_and_json_file_writes_it_beside_the_report() {
    let dir = scene_dir();
    let d = dir.path();
    let (code, stdout, stderr) = rsm(&["render", "scene.toml", "--out", "o", "--json"], d);
    assert_eq!(code, 0, "{stderr}");
    let on_stdout = json(&stdout);
    let (code, stdout, stderr) = rsm(
        &["render", "scene.toml", "--out", "o", "--json=summary.json"],
        d,
    );
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.contains("mean radiance over the"), "{stdout}");
    let in_file = json(&std::fs::read_to_string(d.join("summary.json")).expect("written"));
    assert_eq!(in_file["mean"], on_stdout["mean"]);
    assert_eq!(in_file["outputs"], on_stdout["outputs"]);
    // The old form `--json FILE` is not read as a file: FILE is a second scene.
    let (code, _, _) = rsm(&["render", "scene.toml", "--json", "x.json"], d);
    assert_eq!(code, 2);
    assert!(!Path::new(&d.join("x.json")).exists());
}

#[test]
fn reference_and_study_report_means_over_the_same_covered_pixels() {
    let dir = scene_dir();
    let d = dir.path();
    let (code, r, stderr) = rsm(
        &[
            "reference",
            "scene.toml",
            "--spp",
            "4",
            "--out",
            "r",
            "--json",
        ],
        d,
    );
    assert_eq!(code, 0, "{stderr}");
    let (code, s, stderr) = rsm(
        &["study", "scene.toml", "--spp", "4", "--out", "s", "--json"],
        d,
    );
    assert_eq!(code, 0, "{stderr}");
    let (r, s) = (json(&r), json(&s));
    let covered = s["metrics"]["covered_pixels"].as_u64().expect("count");
    assert_eq!(r["covered_pixels"].as_u64(), Some(covered));
    assert!(covered < 48 * 36, "the scene leaves pixels uncovered");
    // The same T (same seeds), averaged over the same pixels: f32 and f64 sums agree to
    // their rounding.
    let study_t = s["metrics"]["means"]
        .as_array()
        .and_then(|m| m.iter().find(|q| q[0] == "T"))
        .map(|q| q[1].clone())
        .expect("T's mean");
    for c in 0..3 {
        let (a, b) = (
            r["mean"]["T"][c].as_f64().expect("r"),
            study_t[c].as_f64().expect("s"),
        );
        assert!((a - b).abs() <= 1e-6 * b.abs(), "{a} {b}");
    }
}
