//! Scenes built in code for the tests, the small scene file the command-line tests share,
//! and the runner of the `rsm` program.
#![allow(dead_code)]

use std::ffi::OsStr;
use std::path::Path;
use std::process::Command;

use glam::Vec3;
use rsm_reference::scene::{Camera, Light, Material, Scene, Triangle};

/// The two triangles of the quad `a, b, c, d` (counter-clockwise seen from its front).
pub fn quad(a: Vec3, b: Vec3, c: Vec3, d: Vec3, material: u32) -> [Triangle; 2] {
    let n = (b - a).cross(c - a).normalize();
    [
        Triangle {
            positions: [a, b, c],
            normals: [n; 3],
            material,
        },
        Triangle {
            positions: [a, c, d],
            normals: [n; 3],
            material,
        },
    ]
}

/// A horizontal square floor at height `y`, side `2 half`, centred on the origin, facing up.
pub fn floor(y: f32, half: f32, material: u32) -> [Triangle; 2] {
    quad(
        Vec3::new(-half, y, half),
        Vec3::new(half, y, half),
        Vec3::new(half, y, -half),
        Vec3::new(-half, y, -half),
        material,
    )
}

/// A scene from parts (its runs use [`rsm_reference::settings::Settings::default`] unless
/// a test says otherwise).
pub fn scene(
    triangles: Vec<Triangle>,
    materials: Vec<Material>,
    camera: Camera,
    lights: Vec<Light>,
) -> Scene {
    Scene {
        source: "<test>".into(),
        triangles,
        materials,
        textures: Default::default(),
        camera,
        lights,
        skipped_triangles: 0,
    }
}

/// A material of grey albedo `a`.
pub fn grey(a: f32) -> Material {
    Material {
        name: format!("grey{a}"),
        albedo: Vec3::splat(a),
    }
}

/// A camera at `eye` looking at `target`.
pub fn camera(eye: Vec3, target: Vec3, width: u32, height: u32) -> Camera {
    let up = if (target - eye).normalize().y.abs() > 0.99 {
        Vec3::Z
    } else {
        Vec3::Y
    };
    Camera {
        eye,
        target,
        up,
        fov_y_degrees: 60.0,
        width,
        height,
    }
}

/// An open-topped box room (floor and four walls, no ceiling): `side` wide, `height` high,
/// floor at y = 0 centred on the origin, walls coloured to give colour bleeding.
pub fn open_box(side: f32, height: f32) -> (Vec<Triangle>, Vec<Material>) {
    let h = side / 2.0;
    let p = |x: f32, y: f32, z: f32| Vec3::new(x, y, z);
    let mut t = Vec::new();
    t.extend(floor(0.0, h, 0));
    t.extend(quad(
        p(-h, 0.0, -h),
        p(-h, 0.0, h),
        p(-h, height, h),
        p(-h, height, -h),
        1,
    ));
    t.extend(quad(
        p(h, 0.0, h),
        p(h, 0.0, -h),
        p(h, height, -h),
        p(h, height, h),
        2,
    ));
    t.extend(quad(
        p(h, 0.0, -h),
        p(-h, 0.0, -h),
        p(-h, height, -h),
        p(h, height, -h),
        0,
    ));
    t.extend(quad(
        p(-h, 0.0, h),
        p(h, 0.0, h),
        p(h, height, h),
        p(-h, height, h),
        0,
    ));
    let materials = vec![
        grey(0.7),
        Material {
            name: "red".into(),
            albedo: Vec3::new(0.7, 0.1, 0.1),
        },
        Material {
            name: "green".into(),
            albedo: Vec3::new(0.1, 0.6, 0.1),
        },
    ];
    (t, materials)
}

/// Runs the `rsm` program with `args` in `dir`: its exit status (-1 when killed by a
/// signal), stdout and stderr.
pub fn rsm<S: AsRef<OsStr>>(args: &[S], dir: &Path) -> (i32, String, String) {
    rsm_env(args, dir, &[])
}

/// [`rsm`] with the environment variables `env` set for the run.
pub fn rsm_env<S: AsRef<OsStr>>(
    args: &[S],
    dir: &Path,
    env: &[(&str, &str)],
) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_rsm"))
        .args(args)
        .envs(env.iter().copied())
        .current_dir(dir)
        .output()
        .expect("run rsm");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// The small scene file of the command-line tests: the Cornell box's camera at
/// `width x height` pixels, the mesh `box.obj`, the Cornell box's spot light, then
/// `extra_lights` (TOML `[[light]]` tables, or empty), an RSM of `rsm_size` texels and
/// `samples` gather samples.
pub fn scene_toml(
    width: u32,
    height: u32,
    extra_lights: &str,
    rsm_size: u32,
    samples: u32,
) -> String {
    format!(
        r#"
[camera]
eye = [0.278, 0.273, -0.8]
target = [0.278, 0.273, 0.0]
fov = 39.3
width = {width}
height = {height}

[[mesh]]
file = "box.obj"

[[light]]
type = "spot"
position = [0.278, 0.538, 0.2796]
direction = [0.0, -1.0, 0.0]
intensity = [1.2, 1.2, 1.2]
beam_angle = 55.0
cutoff_angle = 70.0
{extra_lights}
[rsm]
size = {rsm_size}

[gather]
samples = {samples}
"#
    )
}

/// The shipped Cornell box's OBJ (it names `cornell.mtl`) and MTL.
pub const CORNELL_OBJ: &str = include_str!("../../scenes/cornell/cornell.obj");
/// See [`CORNELL_OBJ`].
pub const CORNELL_MTL: &str = include_str!("../../scenes/cornell/cornell.mtl");

/// A fresh directory holding `scene.toml` (the text `scene`), `box.obj` and `box.mtl`.
pub fn scene_dir(scene: &str, obj: &str, mtl: &str) -> tempfile::TempDir {
    let dir = tempfile::tempdir().expect("tempdir");
    std::fs::write(dir.path().join("scene.toml"), scene).expect("write");
    std::fs::write(dir.path().join("box.obj"), obj).expect("write");
    std::fs::write(dir.path().join("box.mtl"), mtl).expect("write");
    dir
}

/// A fresh directory holding `scene.toml` (the text `scene`, usually [`scene_toml`]) and
/// the shipped Cornell box's geometry as the `box.obj` it names.
pub fn cornell_dir(scene: &str) -> tempfile::TempDir {
    scene_dir(
        scene,
        &CORNELL_OBJ.replace("mtllib cornell.mtl", "mtllib box.mtl"),
        CORNELL_MTL,
    )
}

/// An RSM of side `size` of `scene`'s first light whose texels are all empty but those
/// listed: `(index, position, normal, flux)`, flux in W.
pub fn rsm_with_texels(
    scene: &Scene,
    size: u32,
    texels: &[(usize, Vec3, Vec3, Vec3)],
) -> rsm_reference::rsm::Rsm {
    let mut rsm = rsm_reference::rsm::Rsm::render(scene, &scene.lights[0], size);
    for k in 0..rsm.triangle.len() {
        rsm.triangle[k] = rsm_reference::raster::NO_TRIANGLE;
        rsm.flux[k] = Vec3::ZERO;
        rsm.normal[k] = Vec3::ZERO;
        rsm.position[k] = Vec3::ZERO;
    }
    for &(k, x, n, phi) in texels {
        rsm.triangle[k] = 0;
        rsm.position[k] = x;
        rsm.normal[k] = n;
        rsm.flux[k] = phi;
    }
    rsm
}
