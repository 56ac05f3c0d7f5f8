//! The run's limits seen from the library: the memory estimate accepts the shipped scenes
//! and the README's commands, a light near a surface is judged locally (a huge ground quad
//! elsewhere does not make it "on the surface", and its map does not clip the surface
//! away), and a scene's input files are listed for the output guard.

use std::path::{Path, PathBuf};

use rsm_reference::raster::NO_TRIANGLE;
use rsm_reference::render::budget::{self, Run};
use rsm_reference::rsm::Rsm;
use rsm_reference::scene::file::{load_scene, load_scene_with_inputs, parse_scene_text};
use rsm_reference::scene::mesh::LoadedMesh;

fn scenes() -> Vec<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let mut v: Vec<PathBuf> = std::fs::read_dir(&root)
        .expect("scenes/")
        .map(|e| e.expect("entry").path().join("scene.toml"))
        .filter(|p| p.is_file())
        .collect();
    v.sort();
    assert!(v.len() >= 6, "{v:?}");
    v
}

/// Every shipped scene's study, and the README's largest commands (1280x720 renders with
/// RSM 512 of the Cornell box and of `scenes/large`), fit a machine of 4 GiB at the limit's
/// fraction (3 GiB): the estimate refuses nothing a user is told to run.
#[test]
fn shipped_scenes_and_readme_commands_fit_a_small_machine() {
    let small = rsm_reference::settings::MemoryLimit {
        bytes: 3 << 30,
        source: "a 4 GiB machine".into(),
    };
    for path in scenes() {
        let (scene, settings) = load_scene(&path).expect("shipped scene");
        for run in [Run::Render, Run::Export, Run::Reference, Run::Study] {
            let e = budget::estimate(&scene, &settings, run);
            budget::check_estimate(&e, &small).unwrap_or_else(|err| {
                panic!("{} {run:?}: {err}", path.display());
            });
        }
        if path.ends_with("cornell/scene.toml") || path.ends_with("large/scene.toml") {
            let (mut scene, mut settings) = (scene.clone(), settings.clone());
            scene.camera.width = 1280;
            scene.camera.height = 720;
            settings.rsm.size = 512;
            let e = budget::estimate(&scene, &settings, Run::Render);
            // Measured peaks (README): 131 MB and 208 MB; the estimate is an upper bound
            // within a factor of two of them.
            assert!(
                e.total() < 450 << 20,
                "{}",
                rsm_reference::settings::format_bytes(e.total())
            );
            budget::check_estimate(&e, &small).expect("README render");
        }
    }
}

/// A scene of two quads: a 1000 km ground quad at `y = 0` and a 1 m wall, a spot light
/// `height` metres above the ground pointing down.
fn huge_ground(height: f32) -> String {
    format!(
        r#"
[camera]
eye = [0.0, 0.5, -2.0]
target = [0.0, 0.0, 0.0]
width = 16
height = 12

[[shape]]
type = "quad"
albedo = [0.5, 0.5, 0.5]
corner = [-500000.0, 0.0, -500000.0]
u = [1000000.0, 0.0, 0.0]
v = [0.0, 0.0, 1000000.0]

[[shape]]
type = "quad"
albedo = [0.5, 0.5, 0.5]
corner = [-0.5, 0.0, 1.0]
u = [1.0, 0.0, 0.0]
v = [0.0, 1.0, 0.0]

[[light]]
type = "spot"
position = [0.0, {height}, 0.0]
direction = [0.0, -1.0, 0.0]
intensity = [1.0, 1.0, 1.0]
"#
    )
}

fn no_mesh(_: &str) -> rsm_reference::Result<LoadedMesh> {
    unreachable!("the scenes of this test have no [[mesh]]")
}

/// A light 0.9 m above a floor is not "on" it because a 1000 km ground quad makes the
/// scene's diagonal huge; a light on the floor still is. The light's map reaches the floor
/// (its near plane is not the scene-relative 1e-4 of the diagonal, 141 m, which would clip
/// the whole floor away): every texel of the cone sees it.
#[test]
fn a_light_near_a_huge_floor_is_judged_locally_and_sees_it() {
    let (scene, settings) =
        parse_scene_text(&huge_ground(0.9), "huge.toml", &no_mesh).expect("0.9 m is accepted");
    let light = &scene.lights[0];
    let rsm = Rsm::render(&scene, light, 16);
    let seen = rsm.triangle.iter().filter(|&&t| t != NO_TRIANGLE).count();
    assert_eq!(seen, 16 * 16, "texels that see a surface");
    // The texels sit on the floor, 0.9 m below the light.
    for (p, &t) in rsm.position.iter().zip(&rsm.triangle) {
        if t != NO_TRIANGLE {
            assert!(p.y.abs() < 1e-3, "{p}");
        }
    }
    let frame = rsm_reference::render(&scene, &settings, &rsm_reference::Progress::none())
        .expect("renders");
    let lit = frame.direct.pixels.iter().filter(|p| p.x > 0.0).count();
    assert!(lit > 0, "the floor is lit");

    for height in ["0.0", "0.0000001"] {
        let e = parse_scene_text(
            &huge_ground(0.9).replace(
                "position = [0.0, 0.9, 0.0]",
                &format!("position = [0.0, {height}, 0.0]"),
            ),
            "huge.toml",
            &no_mesh,
        )
        .expect_err("on the floor");
        assert!(e.to_string().contains("inside a wall"), "{e}");
    }
    // A light 10 micrometres above the floor is off it (within the tolerance's 1e-6 m).
    assert!(parse_scene_text(&huge_ground(1e-5), "huge.toml", &no_mesh).is_ok());
}

/// The scene's input files: the scene file, the OBJ, its MTL and its texture.
#[test]
fn a_scene_lists_its_input_files() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/textured/scene.toml");
    let (_, _, inputs) = load_scene_with_inputs(&path).expect("textured");
    let names: Vec<String> = inputs
        .iter()
        .map(|p| p.file_name().expect("name").to_string_lossy().into_owned())
        .collect();
    assert_eq!(
        names,
        ["scene.toml", "textured.obj", "textured.mtl", "checker.png"],
        "{inputs:?}"
    );
    for p in &inputs {
        assert!(p.is_file(), "{}", p.display());
    }
}

/// Resizing a camera to a width keeps the aspect, and an impossible result names the
/// size the user wrote and why it was resized, not only the derived height.
#[test]
fn a_resized_camera_names_the_size_the_user_wrote() {
    let (scene, _) = rsm_reference::scene::file::builtin_cornell().expect("cornell");
    let mut c = scene.camera.clone();
    c.width = 640;
    c.height = 480;
    let r = c.resized_to_width(320, "resized").expect("fits");
    assert_eq!((r.width, r.height), (320, 240));
    c.width = 1;
    c.height = 16384;
    let e = c
        .resized_to_width(
            320,
            "rsm sweep renders 320 pixels wide unless --width or --height is given",
        )
        .expect_err("too tall")
        .to_string();
    for part in [
        "camera.width and camera.height (1 x 16384)",
        "320 x 5242880",
        "--width",
    ] {
        assert!(e.contains(part), "`{part}` not in: {e}");
    }
}

/// The shipped scenes keep their near planes (1e-4 of the diagonal, for the camera and
/// every spot or point light): each viewpoint is at least twice that from every surface,
/// so the near planes' local limit changes none of their results.
#[test]
fn shipped_viewpoints_keep_their_near_planes() {
    for path in scenes() {
        let (scene, _) = load_scene(&path).expect("shipped scene");
        let (lo, hi) = scene.bounds();
        let within = 2e-4 * (hi - lo).length().max(1e-3);
        let viewpoints = std::iter::once(scene.camera.eye)
            .chain(scene.lights.iter().filter_map(|l| l.position()));
        for x in viewpoints {
            assert_eq!(
                scene.clearance(x, within),
                within,
                "{}: {x}",
                path.display()
            );
        }
    }
}

/// Every file each writing command writes is among the names its output guard checks
/// (`writes_file` and its kin): run each command and compare its output directory with
/// the predicate.
#[test]
fn the_guards_know_every_file_a_command_writes() {
    use rsm_reference::study::{reference, report};
    let tmp = tempfile::tempdir().expect("tempdir");
    let tiny = ["--width", "16", "--height", "12", "--rsm-size", "16"];
    type Writes = Box<dyn Fn(&str) -> bool>;
    let lights = 1;
    let commands: [(&str, Vec<&str>, Writes); 5] = [
        (
            "render",
            vec!["--samples", "4"],
            Box::new(move |n| rsm_reference::render::output::writes_file(n, lights)),
        ),
        (
            "export",
            vec!["--samples", "4"],
            Box::new(move |n| rsm_reference::export::writes_file(n, lights)),
        ),
        (
            "reference",
            vec!["--spp", "2"],
            Box::new(reference::writes_file),
        ),
        (
            "study",
            vec!["--spp", "2", "--samples", "4"],
            Box::new(report::study_writes_file),
        ),
        (
            "sweep",
            vec![
                "--spp",
                "2",
                "--vary",
                "samples=2,4",
                "--vary",
                "r-max=0.1,0.2",
            ],
            Box::new(report::sweep_writes_file),
        ),
    ];
    for (command, extra, writes) in commands {
        let out = tmp.path().join(command);
        let status = std::process::Command::new(env!("CARGO_BIN_EXE_rsm"))
            .arg(command)
            .args(tiny)
            .args(&extra)
            .arg("--out")
            .arg(&out)
            .output()
            .expect("run rsm");
        assert!(
            status.status.success(),
            "{command}: {}",
            String::from_utf8_lossy(&status.stderr)
        );
        let names: Vec<String> = std::fs::read_dir(&out)
            .expect("output directory")
            .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
            .collect();
        assert!(names.len() >= 4, "{command}: {names:?}");
        for name in &names {
            assert!(
                writes(name),
                "{command} wrote {name}, which its guard does not check"
            );
        }
        assert!(!writes("wood.png") && !writes("scene.toml"), "{command}");
    }
}
