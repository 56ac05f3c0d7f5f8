//! The ground truth against Mitsuba 3: two generated scenes exported with
//! `rsm export-scene`, rendered by Mitsuba 3 (`scalar_rgb`) at path depths 2 and 3 and
//! compared with `rsm reference --pixel-filter box` by `tools/mitsuba_check.py`, whose
//! tolerances come from both renderers' per-pixel standard errors (docs/interop.md).
//!
//! Needs Python with `mitsuba` and `numpy`: the interpreter `RSM_MITSUBA_PYTHON` (default
//! `python3`). Without them the test says so and passes, unless `RSM_MITSUBA_REQUIRED=1`
//! (CI sets it), where their absence is a failure.

use std::path::{Path, PathBuf};
use std::process::Command;

use glam::Vec3;
use rsm_reference::image::exr;
use rsm_reference::scene::file::load_scene;

/// A floor split by a wall 0.6 m high along `x = 0`; a spot light 0.5 m above the `+x`
/// floor, 0.3 m from the wall, lights it and the wall's `+x` face. The `-x` floor sees neither the light (the
/// wall is higher than the light) nor any lit surface (every segment from the `+x` side to
/// it crosses the wall below its top): `T` and the direct light are exactly zero there.
/// The camera looks down from above the `-x` side, over the wall.
const SPOT_WALL: &str = r#"
[camera]
eye = [-0.3, 3.0, -1.2]
target = [0.15, 0.0, 0.05]
fov = 28.0
width = 64
height = 48

[[shape]]
type = "quad"
albedo = [0.8, 0.7, 0.6]
material = "floor"
corner = [-1.0, 0.0, -1.0]
u = [2.0, 0.0, 0.0]
v = [0.0, 0.0, 2.0]

[[shape]]
type = "quad"
albedo = [0.5, 0.6, 0.7]
material = "wall"
corner = [0.0, 0.0, -1.0]
u = [0.0, 0.0, 2.0]
v = [0.0, 0.6, 0.0]

[[light]]
type = "spot"
position = [0.3, 0.5, 0.0]
direction = [0.0, -1.0, 0.0]
intensity = [1.0, 1.0, 1.0]
beam_angle = 40.0
cutoff_angle = 60.0
"#;

/// A closed box room with a block, lit by a point light: shadows, corners, colour.
const POINT_ROOM: &str = r#"
[camera]
eye = [0.0, 0.5, -0.58]
target = [0.0, 0.45, 0.0]
fov = 75.0
width = 64
height = 48

[[shape]]
type = "box"
albedo = [0.7, 0.7, 0.7]
material = "room"
min = [-0.6, 0.0, -0.6]
max = [0.6, 1.0, 0.6]

[[shape]]
type = "box"
albedo = [0.6, 0.3, 0.2]
material = "block"
min = [-0.15, 0.0, -0.1]
max = [0.15, 0.35, 0.2]

[[light]]
type = "point"
position = [0.2, 0.85, -0.2]
intensity = [0.5, 0.5, 0.5]
"#;

fn python() -> String {
    std::env::var("RSM_MITSUBA_PYTHON").unwrap_or_else(|_| "python3".into())
}

/// Whether Mitsuba 3 and numpy can be imported; panics when they cannot and
/// `RSM_MITSUBA_REQUIRED=1`.
fn mitsuba_available() -> bool {
    let ok = Command::new(python())
        .args([
            "-c",
            "import mitsuba, numpy; mitsuba.set_variant('scalar_rgb')",
        ])
        .output()
        .is_ok_and(|o| o.status.success());
    if !ok {
        let required = std::env::var("RSM_MITSUBA_REQUIRED").is_ok_and(|v| v == "1");
        assert!(
            !required,
            "RSM_MITSUBA_REQUIRED=1 but `{} -c 'import mitsuba, numpy'` fails",
            python()
        );
        eprintln!(
            "skipped: Mitsuba 3 is not importable by {} (pip install mitsuba numpy; \
             RSM_MITSUBA_PYTHON names the interpreter)",
            python()
        );
    }
    ok
}

/// Runs the check on `scene` with rsm's pixel filter `filter`, output into `out`; its exit
/// status and its report.
fn check(scene: &Path, filter: &str, out: &Path) -> (i32, String) {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tools/mitsuba_check.py");
    let o = Command::new(python())
        .arg(&script)
        .arg(scene)
        .args(["--spp", "256", "--pixel-filter", filter])
        .args(["--rsm", env!("CARGO_BIN_EXE_rsm"), "--out"])
        .arg(out)
        .output()
        .expect("run tools/mitsuba_check.py");
    let report = format!(
        "{} ({filter}):\n{}{}",
        scene.display(),
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    println!("{report}");
    (o.status.code().unwrap_or(-1), report)
}

/// The pixels of `scene`'s camera whose whole square sees only the `-x` floor of
/// [`SPOT_WALL`]: the four corners' rays meet the plane `y = 0` inside
/// `[-1, 0) x [-1, 1]`. That region is convex and the camera is on its side of the wall, so
/// nothing lies between them and every point of the pixel sees it.
fn dark_floor_pixels(scene: &Path) -> Vec<usize> {
    let (s, _) = load_scene(scene).expect("the scene loads");
    let c = &s.camera;
    let on_dark_floor = |x: f32, y: f32| {
        let d = c.ray_direction_at(x, y);
        if d.y >= 0.0 {
            return false;
        }
        let p: Vec3 = c.eye + d * (-c.eye.y / d.y);
        (-1.0..0.0).contains(&p.x) && (-1.0..=1.0).contains(&p.z)
    };
    let mut out = Vec::new();
    for j in 0..c.height {
        for i in 0..c.width {
            let (x, y) = (i as f32, j as f32);
            if [(x, y), (x + 1.0, y), (x, y + 1.0), (x + 1.0, y + 1.0)]
                .iter()
                .all(|&(a, b)| on_dark_floor(a, b))
            {
                out.push((j * c.width + i) as usize);
            }
        }
    }
    out
}

fn layer(path: &Path, name: &str) -> Vec<Vec3> {
    exr::read_channels(path)
        .and_then(|set| set.rgb(Some(name)))
        .unwrap_or_else(|e| panic!("{}: {name}: {e}", path.display()))
        .pixels
}

#[test]
#[ignore = "slow: release"]
fn the_ground_truth_agrees_with_mitsuba_3() {
    if !mitsuba_available() {
        return;
    }
    let dir = tempfile::tempdir().expect("tempdir");
    let scenes: Vec<(PathBuf, PathBuf)> = [("spot-wall", SPOT_WALL), ("point-room", POINT_ROOM)]
        .iter()
        .map(|(name, text)| {
            let path = dir.path().join(format!("{name}.toml"));
            std::fs::write(&path, text).expect("write the scene");
            (path, dir.path().join(name))
        })
        .collect();
    for (scene, out) in &scenes {
        let (status, report) = check(scene, "box", out);
        assert_eq!(status, 0, "{report}");
    }
    // The check can fail: at pixel centres the room's direct light differs from Mitsuba's
    // pixel averages at every edge.
    let (status, report) = check(&scenes[1].0, "center", &dir.path().join("centre"));
    assert_eq!(status, 1, "the centre filter passed: {report}");

    // Where the truth is exactly zero, both renderers are: every sample of every pixel
    // that sees only the dark floor, in T, the direct light and Mitsuba's full image.
    let (scene, out) = &scenes[0];
    let dark = dark_floor_pixels(scene);
    assert!(dark.len() >= 200, "only {} dark-floor pixels", dark.len());
    let ours = out.join("rsm/reference.exr");
    let theirs = out.join("mitsuba.exr");
    for (path, name) in [
        (&ours, "T"),
        (&ours, "direct_traced"),
        (&theirs, "T"),
        (&theirs, "direct"),
        (&theirs, "max_depth_3"),
    ] {
        let pixels = layer(path, name);
        let lit: Vec<usize> = dark
            .iter()
            .copied()
            .filter(|&k| pixels[k] != Vec3::ZERO)
            .collect();
        assert!(
            lit.is_empty(),
            "{} {name}: {} of {} dark-floor pixels are not zero (first: {})",
            path.display(),
            lit.len(),
            dark.len(),
            lit[0]
        );
    }
    // The lit side is lit: the zero check above is not vacuous.
    let t = layer(&ours, "T");
    assert!(t.iter().filter(|p| p.x > 0.0).count() >= 200);
}
