//! The `rsm` program end to end: a successful render, and bad input refused cleanly.

use std::path::Path;
use std::process::Command;

mod common;

use common::{CORNELL_OBJ, rsm, scene_dir};

/// The scene file of these tests: 64x48 pixels, one spot light, a 32^2 RSM, 16 samples.
fn scene() -> String {
    common::scene_toml(64, 48, "", 32, 16)
}

const MTL: &str = "newmtl white\nKd 0.7 0.7 0.7\n";

const OBJ: &str = "mtllib box.mtl\nusemtl white\nv 0 0 0\nv 0.556 0 0\nv 0.556 0 0.559\nv 0 0 0.559\nf 1 2 3\nf 1 3 4\n";

#[test]
fn render_writes_every_output_and_a_json_summary() {
    let dir = scene_dir(&scene(), OBJ, MTL);
    let (code, stdout, stderr) = rsm(
        &[
            "render",
            "scene.toml",
            "--out",
            "o",
            "--json",
            "--threads",
            "1",
        ],
        dir.path(),
    );
    assert_eq!(code, 0, "{stderr}");
    let v: serde_json::Value =
        serde_json::from_str(stdout.trim()).expect("one JSON object on stdout");
    for f in [
        "render.exr",
        "direct.png",
        "indirect.png",
        "combined.png",
        "rsm.exr",
    ] {
        assert!(dir.path().join("o").join(f).is_file(), "{f} missing");
    }
    assert_eq!(v["parameters"]["rsm"]["size"], 32);
    assert_eq!(v["parameters"]["gather"]["samples"], 16);
    assert!(v["seconds"]["gather"].as_f64().is_some());
    assert!(v["mean"]["direct"][0].as_f64().expect("mean") > 0.0);
    assert_eq!(v["outputs"]["render_exr"], "o/render.exr");
    let layers =
        rsm_reference::image::exr::read_channels(&dir.path().join("o/render.exr")).expect("exr");
    for c in ["direct.R", "indirect.G", "combined.B"] {
        assert!(layers.get(c).is_some(), "{c}");
    }
    let rsm_layers =
        rsm_reference::image::exr::read_channels(&dir.path().join("o/rsm.exr")).expect("exr");
    for c in ["position.X", "normal.Y", "flux.R", "depth.Z"] {
        assert!(rsm_layers.get(c).is_some(), "{c}");
    }
}

#[test]
fn command_line_options_override_the_scene_file() {
    let dir = scene_dir(&scene(), OBJ, MTL);
    let (code, stdout, stderr) = rsm(
        &[
            "render",
            "scene.toml",
            "--out",
            "o",
            "--json",
            "--width",
            "20",
            "--height",
            "10",
            "--rsm-size",
            "16",
            "--samples",
            "8",
            "--r-max",
            "0.2",
            "--estimator",
            "paper",
            "--seed",
            "7",
            "--threads",
            "2",
        ],
        dir.path(),
    );
    assert_eq!(code, 0, "{stderr}");
    let v: serde_json::Value = serde_json::from_str(stdout.trim()).expect("json");
    let p = &v["parameters"];
    assert_eq!(p["camera"]["width"], 20);
    assert_eq!(p["camera"]["height"], 10);
    assert_eq!(p["rsm"]["size"], 16);
    assert_eq!(p["gather"]["samples"], 8);
    assert_eq!(p["gather"]["estimator"], "paper");
    assert_eq!(p["gather"]["seed"], 7);
    assert_eq!(p["threads"], 2);
    assert!((p["gather"]["r_max"].as_f64().expect("r_max") - 0.2).abs() < 1e-6);
}

#[test]
fn render_help_documents_every_option() {
    let dir = tempfile::tempdir().expect("tempdir");
    let (code, stdout, _) = rsm(&["render", "--help"], dir.path());
    assert_eq!(code, 0);
    for opt in [
        "--out",
        "--width",
        "--height",
        "--rsm-size",
        "--samples",
        "--r-max",
        "--estimator",
        "--seed",
        "--threads",
        "--json",
    ] {
        assert!(stdout.contains(opt), "{opt} undocumented");
    }
}

/// One bad input: the files, the arguments, and fragments the message must contain.
struct Case {
    name: &'static str,
    scene: String,
    obj: &'static str,
    mtl: &'static str,
    args: &'static [&'static str],
    expect: &'static [&'static str],
}

#[test]
fn bad_input_is_refused_with_a_message_exit_2_and_no_output() {
    let s = scene();
    let cases = vec![
        Case {
            name: "missing mesh file",
            scene: s.replace("box.obj", "nothere.obj"),
            obj: OBJ,
            mtl: MTL,
            args: &[],
            expect: &["nothere.obj"],
        },
        Case {
            name: "malformed OBJ line",
            scene: s.clone(),
            obj: "mtllib box.mtl\nusemtl white\nv 0 0 0\nv 1 zz 0\nv 0 0 1\nf 1 2 3\n",
            mtl: MTL,
            args: &[],
            expect: &["box.obj", ":4"],
        },
        Case {
            name: "one-value Kd (tobj panics on it)",
            scene: s.clone(),
            obj: OBJ,
            mtl: "newmtl white\nKd 0.5\n",
            args: &[],
            expect: &["box.mtl", ":2", "Kd"],
        },
        Case {
            name: "unknown scene key",
            scene: s.replace("[rsm]\nsize = 32", "[rsm]\nsize = 32\nsizee = 3"),
            obj: OBJ,
            mtl: MTL,
            args: &[],
            expect: &["scene.toml", "sizee"],
        },
        Case {
            name: "NaN in the camera",
            scene: s.replace("eye = [0.278, 0.273, -0.8]", "eye = [nan, 0.273, -0.8]"),
            obj: OBJ,
            mtl: MTL,
            args: &[],
            expect: &["scene.toml", "camera.eye"],
        },
        Case {
            name: "zero resolution in the file",
            scene: s.replace("width = 64", "width = 0"),
            obj: OBJ,
            mtl: MTL,
            args: &[],
            expect: &["camera.width"],
        },
        Case {
            name: "zero resolution on the command line",
            scene: s.clone(),
            obj: OBJ,
            mtl: MTL,
            args: &["--height", "0"],
            expect: &["camera.height"],
        },
        Case {
            name: "absurd RSM size",
            scene: s.clone(),
            obj: OBJ,
            mtl: MTL,
            args: &["--rsm-size", "100000"],
            expect: &["rsm.size", "GiB"],
        },
        Case {
            name: "zero samples",
            scene: s.clone(),
            obj: OBJ,
            mtl: MTL,
            args: &["--samples", "0"],
            expect: &["gather.samples"],
        },
        Case {
            name: "unknown estimator",
            scene: s.clone(),
            obj: OBJ,
            mtl: MTL,
            args: &["--estimator", "magic"],
            expect: &["magic", "unbiased"],
        },
        Case {
            name: "NaN r_max",
            scene: s.clone(),
            obj: OBJ,
            mtl: MTL,
            args: &["--r-max", "NaN"],
            expect: &["r_max"],
        },
        Case {
            name: "zero threads",
            scene: s.clone(),
            obj: OBJ,
            mtl: MTL,
            args: &["--threads", "0"],
            expect: &["--threads"],
        },
    ];
    for case in cases {
        let dir = scene_dir(&case.scene, case.obj, case.mtl);
        let mut args = vec!["render", "scene.toml", "--out", "o"];
        args.extend_from_slice(case.args);
        let (code, _, stderr) = rsm(&args, dir.path());
        assert_eq!(code, 2, "{}: exit code {code}, stderr: {stderr}", case.name);
        for fragment in case.expect {
            assert!(
                stderr.contains(fragment),
                "{}: `{fragment}` not in: {stderr}",
                case.name
            );
        }
        assert!(!stderr.contains("panicked"), "{}: {stderr}", case.name);
        assert!(
            !dir.path().join("o").exists(),
            "{}: output written",
            case.name
        );
    }
}

#[test]
fn the_built_in_scene_matches_the_files_in_scenes() {
    assert!(CORNELL_OBJ.lines().any(|l| l.starts_with("f ")));
}

#[test]
fn the_scenes_in_the_repository_render() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    for scene in ["scenes/cornell/scene.toml", "scenes/textured/scene.toml"] {
        let out = tempfile::tempdir().expect("tempdir");
        let out_dir = out.path().display().to_string();
        let (code, _, stderr) = rsm(
            &[
                "render",
                scene,
                "--out",
                &out_dir,
                "--width",
                "32",
                "--height",
                "24",
                "--rsm-size",
                "32",
                "--samples",
                "8",
            ],
            root,
        );
        assert_eq!(code, 0, "{scene}: {stderr}");
        assert!(out.path().join("render.exr").is_file(), "{scene}");
    }
}

#[test]
fn a_closed_or_full_stdout_is_no_panic() {
    // The summary goes to stdout; when it cannot be written (a full device here, a pipe
    // whose reader has gone in practice) the files are still written and the run succeeds.
    let dir = tempfile::tempdir().unwrap();
    let full = std::fs::OpenOptions::new().write(true).open("/dev/full");
    let Ok(full) = full else {
        println!("SKIPPED: no /dev/full");
        return;
    };
    let out = Command::new(env!("CARGO_BIN_EXE_rsm"))
        .args(["render", "--width", "16", "--height", "12", "--out", "o"])
        .current_dir(dir.path())
        .stdout(full)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(dir.path().join("o/render.exr").is_file());
}
