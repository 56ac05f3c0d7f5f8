//! The scene file and the OBJ/MTL loader, through the public API.

use std::path::{Path, PathBuf};

use glam::Vec3;
use rsm_reference::Error;
use rsm_reference::scene::file::{self, BUILTIN_CORNELL_SOURCE};
use rsm_reference::scene::{Camera, Light, Scene, SpotFalloff, SpotLight};
use rsm_reference::settings::{
    Estimator, Kind, PARAMETERS, Parameter, PixelFilter, Settings, SingularityGuard, Value,
};

/// Triangles in scenes/cornell/cornell.obj: 15 quads.
const CORNELL_TRIANGLES: usize = 30;

const CAMERA: &str = "[camera]\neye = [0.5, 0.5, 3.0]\ntarget = [0.5, 0.5, 0.0]\n";
const MESH: &str = "[[mesh]]\nfile = \"tri.obj\"\n";
const LIGHT: &str = "[[light]]\ntype = \"spot\"\nposition = [0.5, 0.5, 2.0]\n\
                     direction = [0, 0, -1]\nintensity = [1, 1, 1]\n";
const OBJ: &str = "mtllib tri.mtl\nusemtl grey\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
const MTL: &str = "newmtl grey\nKd 0.5 0.5 0.5\n";

/// What a scene file holds: the scene, and beside it the run's settings (`settings`);
/// the scene's fields read through.
#[derive(Debug)]
struct Loaded {
    scene: Scene,
    settings: Settings,
}

impl std::ops::Deref for Loaded {
    type Target = Scene;
    fn deref(&self) -> &Scene {
        &self.scene
    }
}

fn loaded(r: Result<(Scene, Settings), Error>) -> Result<Loaded, Error> {
    r.map(|(scene, settings)| Loaded { scene, settings })
}

fn load_scene(path: &Path) -> Result<Loaded, Error> {
    loaded(file::load_scene(path))
}

fn builtin_cornell() -> Result<Loaded, Error> {
    loaded(file::builtin_cornell())
}

/// A temporary directory holding `scene.toml` (the given text), `tri.obj` and `tri.mtl`.
struct Dir {
    dir: tempfile::TempDir,
}

impl Dir {
    fn new(scene: &str, obj: &str, mtl: &str) -> Dir {
        let dir = tempfile::tempdir().expect("temporary directory");
        let d = Dir { dir };
        d.write("scene.toml", scene);
        d.write("tri.obj", obj);
        d.write("tri.mtl", mtl);
        d
    }

    fn write(&self, name: &str, text: &str) {
        std::fs::write(self.path(name), text).expect("write a test file");
    }

    fn path(&self, name: &str) -> PathBuf {
        self.dir.path().join(name)
    }

    fn load(&self) -> Result<Loaded, Error> {
        load_scene(&self.path("scene.toml"))
    }

    /// The error message of loading, which must fail.
    fn error(&self) -> String {
        match self.load() {
            Ok(_) => panic!("the scene loaded, an error was expected"),
            Err(e) => e.to_string(),
        }
    }
}

/// A scene of the standard camera, mesh and light, plus `extra`.
fn scene_with(extra: &str) -> String {
    format!("{CAMERA}{MESH}{LIGHT}{extra}")
}

fn scene_error(scene: &str) -> String {
    Dir::new(scene, OBJ, MTL).error()
}

fn obj_error(obj: &str) -> (Dir, String) {
    let d = Dir::new(&scene_with(""), obj, MTL);
    let e = d.error();
    (d, e)
}

fn mtl_error(mtl: &str) -> (Dir, String) {
    let d = Dir::new(&scene_with(""), OBJ, mtl);
    let e = d.error();
    (d, e)
}

fn contains(message: &str, parts: &[&str]) {
    for p in parts {
        assert!(message.contains(p), "`{message}` should contain `{p}`");
    }
}

#[test]
fn builtin_cornell_box_loads() {
    let s = builtin_cornell().expect("built-in scene");
    assert_eq!(s.source, BUILTIN_CORNELL_SOURCE);
    assert_eq!(s.triangles.len(), CORNELL_TRIANGLES);
    assert_eq!(s.skipped_triangles, 0);
    let names: Vec<&str> = s.materials.iter().map(|m| m.name.as_str()).collect();
    assert_eq!(names, ["white", "red", "green"]);
    assert_eq!(s.materials[1].albedo, Vec3::new(0.63, 0.065, 0.05));
    let (lo, hi) = s.bounds();
    assert!((lo - Vec3::ZERO).abs().max_element() < 1e-6, "{lo}");
    assert!(
        (hi - Vec3::new(0.556, 0.5488, 0.5592)).abs().max_element() < 1e-6,
        "{hi}"
    );
    assert_eq!(s.camera.eye, Vec3::new(0.278, 0.273, -0.8));
    assert_eq!(s.camera.fov_y_degrees, 39.3);
    assert_eq!((s.camera.width, s.camera.height), (640, 480));
    assert_eq!(s.lights.len(), 1);
    let Light::Spot(spot) = &s.lights[0] else {
        panic!("expected a spot light");
    };
    assert_eq!(spot.direction, -Vec3::Y);
    assert!((spot.beam_angle - 55f32.to_radians()).abs() < 1e-6);
    assert!((spot.cutoff_angle - 70f32.to_radians()).abs() < 1e-6);
    assert_eq!(s.settings, Settings::default());

    // The red wall is at x ~ 0.55, the green one at x = 0; every triangle's normal is a
    // unit vector and the walls' normals point into the room.
    let centre = Vec3::new(0.278, 0.274, 0.28);
    for t in &s.triangles {
        let c = (t.positions[0] + t.positions[1] + t.positions[2]) / 3.0;
        let name = &s.materials[t.material as usize].name;
        match name.as_str() {
            "red" => assert!(c.x > 0.54),
            "green" => assert!(c.x == 0.0),
            _ => {}
        }
        assert!((t.normals[0].length() - 1.0).abs() < 1e-5);
        assert_eq!(t.normals[0], t.geometric_normal());
    }
    let floor = s
        .triangles
        .iter()
        .find(|t| t.positions.iter().all(|p| p.y == 0.0))
        .expect("a floor triangle");
    assert!(floor.geometric_normal().dot(centre) > 0.0);
    assert_eq!(floor.geometric_normal(), Vec3::Y);
}

#[test]
fn cornell_files_on_disk_equal_the_builtin_scene() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/cornell/scene.toml");
    let disk = load_scene(&path).expect("scenes/cornell/scene.toml");
    let builtin = builtin_cornell().expect("built-in scene");
    assert_eq!(disk.source, path.display().to_string());
    assert_eq!(disk.triangles, builtin.triangles);
    assert_eq!(disk.materials, builtin.materials);
    assert_eq!(disk.camera, builtin.camera);
    assert_eq!(disk.lights, builtin.lights);
    assert_eq!(disk.settings, builtin.settings);
    assert_eq!(disk.skipped_triangles, builtin.skipped_triangles);
}

#[test]
fn defaults_apply() {
    let s = Dir::new(&scene_with(""), OBJ, MTL).load().expect("scene");
    assert_eq!(s.camera.up, Camera::DEFAULT_UP);
    assert_eq!(s.camera.fov_y_degrees, Camera::DEFAULT_FOV_Y_DEGREES);
    assert_eq!(s.camera.width, Camera::DEFAULT_WIDTH);
    assert_eq!(s.camera.height, Camera::DEFAULT_HEIGHT);
    assert_eq!((s.camera.width, s.camera.height), (640, 480));
    assert_eq!(s.settings, Settings::default());
    assert_eq!(s.settings.gather.guard, SingularityGuard::None);
    let Light::Spot(spot) = &s.lights[0] else {
        panic!("expected a spot light");
    };
    assert_eq!(
        spot.beam_angle,
        SpotLight::DEFAULT_BEAM_ANGLE_DEGREES.to_radians()
    );
    assert_eq!(
        spot.cutoff_angle,
        SpotLight::DEFAULT_CUTOFF_ANGLE_DEGREES.to_radians()
    );
    assert_eq!(spot.falloff, SpotFalloff::LinearAngle);
    assert_eq!(s.triangles.len(), 1);
    assert_eq!(s.materials.len(), 1);
    assert_eq!(s.materials[0].albedo, Vec3::splat(0.5));
}

#[test]
fn every_key_is_read() {
    let text = "[camera]\neye = [0.5, 0.5, 3]\ntarget = [0.5, 0.5, 0]\nup = [1, 0, 0]\n\
                fov = 30\nwidth = 32\nheight = 16\n\
                [[mesh]]\nfile = \"tri.obj\"\n\
                [[mesh]]\nfile = \"tri.obj\"\n\
                [[light]]\ntype = \"spot\"\nposition = [0.5, 0.5, 2]\ntarget = [0.5, 0.5, 0]\n\
                intensity = [1, 2, 3]\nbeam_angle = 10\ncutoff_angle = 20\n\
                [[light]]\ntype = \"directional\"\ndirection = [0, 0, -2]\n\
                irradiance = [4, 5, 6]\nregion = { center = [0.5, 0.5, 0], size = 2.0 }\n\
                [[light]]\ntype = \"directional\"\ndirection = [0, -1, -1]\nirradiance = [1, 1, 1]\n\
                [rsm]\nsize = 64\n\
                [gather]\nsamples = 16\nr_max = 0.25\nestimator = \"exhaustive\"\nseed = 7\n\
                min_distance = 0.01\n\
                [shadow]\nconstant_bias = 0.5\nslope_bias = 2.0\npcf_radius = 1\n";
    let s = Dir::new(text, OBJ, MTL).load().expect("scene");
    assert_eq!(s.camera.up, Vec3::X);
    assert_eq!(s.camera.fov_y_degrees, 30.0);
    assert_eq!((s.camera.width, s.camera.height), (32, 16));
    // Two meshes: triangles and materials concatenated, indices offset.
    assert_eq!(s.triangles.len(), 2);
    assert_eq!(s.materials.len(), 2);
    assert_eq!(s.triangles[1].material, 1);
    assert_eq!(s.lights.len(), 3);
    match &s.lights[0] {
        Light::Spot(l) => {
            assert_eq!(l.direction, -Vec3::Z);
            assert_eq!(l.intensity, Vec3::new(1.0, 2.0, 3.0));
            assert!((l.beam_angle - 10f32.to_radians()).abs() < 1e-7);
            assert!((l.cutoff_angle - 20f32.to_radians()).abs() < 1e-7);
        }
        other => panic!("{other:?}"),
    }
    match &s.lights[1] {
        Light::Directional(l) => {
            assert_eq!(l.direction, -Vec3::Z);
            assert_eq!(l.irradiance, Vec3::new(4.0, 5.0, 6.0));
            let r = l.region.as_ref().expect("a region");
            assert_eq!((r.center, r.size), (Vec3::new(0.5, 0.5, 0.0), 2.0));
        }
        other => panic!("{other:?}"),
    }
    match &s.lights[2] {
        Light::Directional(l) => {
            assert!((l.direction.length() - 1.0).abs() < 1e-6);
            assert!(l.region.is_none());
        }
        other => panic!("{other:?}"),
    }
    let g = &s.settings.gather;
    assert_eq!(s.settings.rsm.size, 64);
    assert_eq!((g.samples, g.r_max, g.seed), (16, 0.25, 7));
    assert_eq!(g.estimator, Estimator::ExhaustiveMap);
    assert_eq!(g.guard, SingularityGuard::MinDistance(0.01));
    let sh = &s.settings.shadow;
    assert_eq!(
        (sh.constant_bias, sh.slope_bias, sh.pcf_radius),
        (0.5, 2.0, 1)
    );
}

#[test]
fn unknown_key_is_an_error_naming_it_and_the_file() {
    let d = Dir::new(&scene_with("[rsm]\nsize = 64\nsizes = 3\n"), OBJ, MTL);
    let e = d.error();
    contains(&e, &["sizes", "scene.toml", "line 13"]);
    // In a light, in a region, in the camera, at the top level.
    let light = LIGHT.replace("intensity", "power");
    contains(
        &scene_error(&format!("{CAMERA}{MESH}{light}")),
        &["power", "scene.toml"],
    );
    contains(
        &scene_error(&format!(
            "{CAMERA}{MESH}[[light]]\ntype = \"directional\"\ndirection = [0, 0, -1]\n\
             irradiance = [1, 1, 1]\nregion = {{ centre = [0, 0, 0], size = 1 }}\n"
        )),
        &["centre"],
    );
    contains(&scene_error(&scene_with("[camera2]\n")), &["camera2"]);
    contains(
        &scene_error(&format!("{CAMERA}zoom = 2\n{MESH}{LIGHT}")),
        &["zoom", "line 4"],
    );
    contains(
        &scene_error(&format!("{CAMERA}{MESH}[[light]]\ntype = \"area\"\n")),
        &["area", "spot", "directional", "point"],
    );
}

#[test]
fn duplicate_key_is_an_error() {
    let e = scene_error(&format!("{CAMERA}fov = 30\nfov = 40\n{MESH}{LIGHT}"));
    contains(&e, &["scene.toml", "line 5", "duplicate"]);
}

#[test]
fn syntax_error_names_the_line() {
    let e = scene_error(&format!("{CAMERA}fov = \n{MESH}{LIGHT}"));
    contains(&e, &["scene.toml", "line 4"]);
}

#[test]
fn nan_camera_is_an_error_naming_the_field() {
    let camera = CAMERA.replace("eye = [0.5, 0.5, 3.0]", "eye = [nan, 0.5, 3.0]");
    let e = scene_error(&format!("{camera}{MESH}{LIGHT}"));
    contains(&e, &["scene.toml", "camera.eye"]);
    let e = scene_error(&format!("{CAMERA}fov = nan\n{MESH}{LIGHT}"));
    contains(&e, &["camera.fov"]);
}

#[test]
fn out_of_range_values_name_the_field() {
    let cases = [
        ("width = 0\n", "camera.width"),
        ("height = 100000\n", "camera.height"),
        ("fov = 180\n", "camera.fov"),
        ("up = [0, 0, 1]\n", "camera.up"),
    ];
    for (line, field) in cases {
        let e = scene_error(&format!("{CAMERA}{line}{MESH}{LIGHT}"));
        contains(&e, &["scene.toml", field]);
    }
    let cases = [
        ("[rsm]\nsize = 0\n", "rsm.size"),
        ("[gather]\nsamples = 0\n", "gather.samples"),
        ("[gather]\nr_max = nan\n", "gather.r_max"),
        ("[gather]\nmin_distance = -1.0\n", "gather.min_distance"),
        ("[shadow]\nslope_bias = -1\n", "shadow.slope_bias"),
        ("[shadow]\npcf_radius = 17\n", "shadow.pcf_radius"),
    ];
    for (extra, field) in cases {
        contains(&scene_error(&scene_with(extra)), &["scene.toml", field]);
    }
    let cases = [
        (
            "position = [0.5, 0.5, 2.0]",
            "position = [0.5, nan, 2.0]",
            "light[0].position",
        ),
        (
            "direction = [0, 0, -1]",
            "direction = [0, 0, 0]",
            "light[0].direction",
        ),
        (
            "intensity = [1, 1, 1]",
            "intensity = [1, -1, 1]",
            "light[0].intensity",
        ),
        (
            "intensity = [1, 1, 1]",
            "intensity = [1, 1, 1]\ncutoff_angle = 90",
            "light[0].cutoff_angle",
        ),
        (
            "intensity = [1, 1, 1]",
            "intensity = [1, 1, 1]\nbeam_angle = 50",
            "light[0].beam_angle",
        ),
    ];
    for (from, to, field) in cases {
        let light = LIGHT.replace(from, to);
        contains(
            &scene_error(&format!("{CAMERA}{MESH}{light}")),
            &["scene.toml", field],
        );
    }
}

#[test]
fn negative_or_huge_integers_are_errors() {
    for extra in [
        "[rsm]\nsize = -256\n",
        "[rsm]\nsize = 4294967552\n",
        "[gather]\nseed = -1\n",
        "[gather]\nsamples = 1.5\n",
    ] {
        contains(&scene_error(&scene_with(extra)), &["scene.toml", "line "]);
    }
    contains(
        &scene_error(&format!("{CAMERA}width = -640\n{MESH}{LIGHT}")),
        &["line 4"],
    );
}

#[test]
fn missing_sections_are_errors() {
    contains(&scene_error(&format!("{MESH}{LIGHT}")), &["camera"]);
    contains(&scene_error(&format!("{CAMERA}{LIGHT}")), &["mesh"]);
    contains(&scene_error(&format!("{CAMERA}{MESH}")), &["light"]);
    let light = LIGHT.replace("position = [0.5, 0.5, 2.0]\n", "");
    contains(
        &scene_error(&format!("{CAMERA}{MESH}{light}")),
        &["position"],
    );
}

#[test]
fn spot_light_needs_exactly_one_of_direction_and_target() {
    let both = LIGHT.replace("direction", "target = [0, 0, 0]\ndirection");
    contains(
        &scene_error(&format!("{CAMERA}{MESH}{both}")),
        &["light[0]", "direction", "target"],
    );
    let neither = LIGHT.replace("direction = [0, 0, -1]\n", "");
    contains(
        &scene_error(&format!("{CAMERA}{MESH}{neither}")),
        &["light[0]", "direction", "target"],
    );
    let at_itself = LIGHT.replace("direction = [0, 0, -1]", "target = [0.5, 0.5, 2.0]");
    contains(
        &scene_error(&format!("{CAMERA}{MESH}{at_itself}")),
        &["light[0].target"],
    );
}

#[test]
fn unknown_estimator_lists_the_valid_names() {
    let e = scene_error(&scene_with("[gather]\nestimator = \"fast\"\n"));
    contains(
        &e,
        &[
            "scene.toml",
            "gather.estimator",
            "fast",
            "paper",
            "unbiased",
            "exhaustive-disc",
            "exhaustive-map",
        ],
    );
}

#[test]
fn missing_files_are_errors_naming_the_path() {
    let d = Dir::new(&scene_with(""), OBJ, MTL);
    std::fs::remove_file(d.path("tri.obj")).expect("remove");
    let e = d.error();
    contains(&e, &[&d.path("tri.obj").display().to_string()]);

    let d = Dir::new(&scene_with(""), OBJ, MTL);
    std::fs::remove_file(d.path("tri.mtl")).expect("remove");
    contains(
        &d.error(),
        &["tri.obj:1", &d.path("tri.mtl").display().to_string()],
    );

    let d = Dir::new(&scene_with(""), OBJ, MTL);
    std::fs::remove_file(d.path("tri.obj")).expect("remove");
    std::fs::create_dir(d.path("tri.obj")).expect("mkdir");
    contains(&d.error(), &["tri.obj", "directory"]);

    let missing = Path::new("/nonexistent/scene.toml");
    let e = load_scene(missing).expect_err("no such file");
    assert!(matches!(e, Error::Read { .. }));
    contains(&e.to_string(), &["/nonexistent/scene.toml"]);
}

#[test]
fn malformed_obj_line_names_file_and_line() {
    let (d, e) = obj_error("v 0 0 0\nv 1 0 0\nv 1.0 abc 2.0\nf 1 2 3\n");
    let file = d.path("tri.obj").display().to_string();
    contains(&e, &[&format!("{file}:3"), "abc"]);
    let (_, e) = obj_error("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2\n");
    contains(&e, &["tri.obj:4"]);
}

#[test]
fn face_index_out_of_range_is_an_error() {
    let (_, e) = obj_error("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n");
    contains(&e, &["tri.obj:4", "4"]);
    let (_, e) = obj_error("v 0 0 0\nv 1 0 0\nv 0 1 0\nf -1 -2 -4\n");
    contains(&e, &["tri.obj:4", "-4"]);
    let (_, e) = obj_error("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1//1 2//1 3//1\n");
    contains(&e, &["tri.obj:4", "normal"]);
}

#[test]
fn one_value_kd_is_an_error_not_a_panic() {
    let (d, e) = mtl_error("newmtl grey\nKd 0.5\n");
    let file = d.path("tri.mtl").display().to_string();
    contains(&e, &[&format!("{file}:2"), "Kd"]);
    let (_, e) = mtl_error("# c\nnewmtl grey\nKs 0.5\nKd 0.5 0.5 0.5\n");
    contains(&e, &["tri.mtl:3", "Ks"]);
}

#[test]
fn kd_above_one_is_an_error() {
    let (_, e) = mtl_error("newmtl grey\nKd 0.5 1.5 0.5\n");
    contains(&e, &["tri.mtl:2", "grey", "[0, 1]"]);
}

#[test]
fn usemtl_of_a_missing_material_is_an_error() {
    let (_, e) = obj_error("mtllib tri.mtl\nusemtl gold\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    contains(&e, &["tri.obj:2", "gold", "grey"]);
}

#[test]
fn faces_without_material_get_the_default() {
    let d = Dir::new(&scene_with(""), "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", MTL);
    let s = d.load().expect("scene");
    assert_eq!(s.materials.len(), 1);
    assert_eq!(s.materials[0].name, "default");
    assert_eq!(s.materials[0].albedo, Vec3::splat(0.5));
}

#[test]
fn vertex_normals_are_used() {
    let obj = "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 2\nvn 1 0 1\nvn 0 0 0\n\
               f 1//1 2//2 3//3\n";
    let s = Dir::new(&scene_with(""), obj, MTL).load().expect("scene");
    let n = s.triangles[0].normals;
    assert_eq!(n[0], Vec3::Z);
    assert!((n[1] - Vec3::new(1.0, 0.0, 1.0).normalize()).length() < 1e-6);
    // A zero normal falls back to the face normal.
    assert_eq!(n[2], Vec3::Z);
}

#[test]
fn degenerate_triangles_are_skipped_and_counted() {
    let obj = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 2 0 0\nf 1 2 3\nf 1 2 4\nf 1 1 3\n";
    let s = Dir::new(&scene_with(""), obj, MTL).load().expect("scene");
    assert_eq!(s.triangles.len(), 1);
    assert_eq!(s.skipped_triangles, 2);

    let obj = "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n";
    let e = Dir::new(&scene_with(""), obj, MTL).error();
    contains(&e, &["scene.toml", "empty scene", "1 degenerate"]);
}

#[test]
fn quads_and_polygons_are_triangulated() {
    let obj = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv -1 0.5 0\nf 1 2 3 4\nf 1 2 3 4 5\n";
    let s = Dir::new(&scene_with(""), obj, MTL).load().expect("scene");
    assert_eq!(s.triangles.len(), 5);
    let area: f32 = s.triangles.iter().map(|t| t.area()).sum();
    assert!((area - 2.5).abs() < 1e-6, "{area}");
}

const QUAD: &str = "[[shape]]\ntype = \"quad\"\nalbedo = [0.25, 0.5, 0.75]\n\
                    corner = [0, 0, 0]\nu = [1, 0, 0]\nv = [0, 1, 0]\ncells = [3, 2]\n";

#[test]
fn shapes_make_triangles_and_materials() {
    let sphere = "[[shape]]\ntype = \"sphere\"\nmaterial = \"ball\"\nalbedo = [0.5, 0.5, 0.5]\n\
                  center = [0.5, 0.5, -1]\nradius = 0.25\nrings = 8\n";
    let cube = "[[shape]]\ntype = \"box\"\nalbedo = [0.1, 0.2, 0.3]\n\
                min = [0, 0, -3]\nmax = [1, 1, -2]\ncells = 2\n";
    // Shapes only, no mesh.
    let d = Dir::new(&format!("{CAMERA}{LIGHT}{QUAD}{sphere}{cube}"), OBJ, MTL);
    let scene = d.load().expect("a scene of shapes loads");
    // 2 * 3 * 2 quad triangles, 4 * 8^2 - 4 * 8 sphere triangles (the pole bands are
    // fans), 12 * 2^2 box triangles.
    assert_eq!(scene.triangles.len(), 12 + 224 + 48);
    let names: Vec<&str> = scene.materials.iter().map(|m| m.name.as_str()).collect();
    assert_eq!(names, ["shape[0]", "ball", "shape[2]"]);
    assert_eq!(scene.materials[0].albedo, Vec3::new(0.25, 0.5, 0.75));
    let area: f32 = scene.triangles[..12].iter().map(|t| t.area()).sum();
    assert!((area - 1.0).abs() < 1e-6);
    // With a mesh: the mesh's triangles and materials first.
    let d = Dir::new(&scene_with(QUAD), OBJ, MTL);
    let scene = d.load().expect("mesh and shape");
    assert_eq!(scene.triangles.len(), 13);
    assert_eq!(scene.triangles[0].material, 0);
    assert_eq!(scene.triangles[1].material, 1);
    assert_eq!(scene.materials[1].name, "shape[0]");
}

#[test]
fn bad_shapes_are_errors_naming_the_field() {
    let with = |from: &str, to: &str| scene_with(&QUAD.replace(from, to));
    for (scene, parts) in [
        (with("quad", "cone"), vec!["unknown variant", "cone"]),
        (
            with("cells = [3, 2]", "cells = [0, 2]"),
            vec!["shape[0].cells"],
        ),
        (
            with("cells = [3, 2]", "cells = [5000, 2]"),
            vec!["shape[0].cells", "4096"],
        ),
        (
            with("v = [0, 1, 0]", "v = [2, 0, 0]"),
            vec!["shape[0].v", "parallel"],
        ),
        (
            with("albedo = [0.25, 0.5, 0.75]", "albedo = [0.25, 1.5, 0.75]"),
            vec!["shape[0].albedo"],
        ),
        (with("albedo = [0.25, 0.5, 0.75]\n", ""), vec!["albedo"]),
        (
            with("corner = [0, 0, 0]", "corner = [0, nan, 0]"),
            vec!["shape[0].corner"],
        ),
        (
            with("cells = [3, 2]", "cells = [3, 2]\nradius = 1"),
            vec!["unknown field", "radius"],
        ),
        (
            scene_with(
                "[[shape]]\ntype = \"sphere\"\nalbedo = [0.5, 0.5, 0.5]\ncenter = [0, 0, 0]\nradius = 0\n",
            ),
            vec!["shape[0].radius"],
        ),
        (
            scene_with(
                "[[shape]]\ntype = \"box\"\nalbedo = [0.5, 0.5, 0.5]\nmin = [0, 0, 0]\nmax = [1, 0, 1]\n",
            ),
            vec!["shape[0].max"],
        ),
    ] {
        contains(&scene_error(&scene), &parts);
    }
    // Too many triangles in all: refused before any is made.
    let huge = "[[shape]]\ntype = \"quad\"\nalbedo = [0.5, 0.5, 0.5]\ncorner = [0, 0, 0]\n\
                u = [1, 0, 0]\nv = [0, 1, 0]\ncells = [4096, 4096]\n";
    let e = scene_error(&scene_with(&format!("{huge}{huge}")));
    contains(&e, &["shape[1].cells", "64000000", "scene.toml"]);
}

#[test]
fn scene_files_in_the_repository_load() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let mut count = 0;
    for entry in std::fs::read_dir(&root).expect("scenes/") {
        let path = entry.expect("entry").path().join("scene.toml");
        if !path.exists() {
            continue;
        }
        let scene = load_scene(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert!(!scene.triangles.is_empty() && !scene.lights.is_empty());
        count += 1;
    }
    assert!(count >= 4, "{count} scenes");
}

#[test]
fn the_textured_scene_loads_with_its_texture_and_smooth_sphere() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/textured/scene.toml");
    let s = load_scene(&path).expect("scenes/textured/scene.toml");
    // Floor (2), three walls (6), a UV sphere of 24 segments and 12 rings (24 * 2 cap
    // triangles + 24 * 10 quads): 536 triangles.
    assert_eq!(s.triangles.len(), 536);
    assert_eq!(s.skipped_triangles, 0);
    let names: Vec<&str> = s.materials.iter().map(|m| m.name.as_str()).collect();
    assert_eq!(names, ["checker", "white", "sphere"]);
    let checker = s.textures.map(0).expect("the floor is textured");
    assert_eq!((checker.width(), checker.height()), (128, 128));
    assert!(s.textures.map(1).is_none() && s.textures.map(2).is_none());
    assert_eq!(s.textures.texcoords.len(), s.triangles.len());
    // The floor's corners carry uv 0 and 2 (the texture repeats twice per side); its
    // centre has uv (1, 1), a corner shared by four cells.
    let floor: Vec<usize> = (0..s.triangles.len())
        .filter(|&k| s.triangles[k].material == 0)
        .collect();
    assert_eq!(floor.len(), 2);
    for &k in &floor {
        for (p, uv) in s.triangles[k].positions.iter().zip(s.textures.texcoords[k]) {
            assert_eq!(uv, glam::Vec2::new(p.x, p.z));
        }
    }
    // The sphere is smooth-shaded: its triangles' vertex normals differ.
    let sphere = s.triangles.iter().filter(|t| t.material == 2);
    assert!(sphere.clone().count() == 528);
    assert!(
        sphere
            .clone()
            .all(|t| t.normals[0] != t.normals[1] || t.normals[1] != t.normals[2])
    );
}

#[test]
fn the_point_light_scene_loads_and_point_lights_are_parsed() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/point/scene.toml");
    let scene = load_scene(&path).expect("scenes/point/scene.toml");
    assert_eq!(scene.triangles.len(), 32);
    assert_eq!(scene.settings.rsm.size, 96);
    match &scene.lights[..] {
        [Light::Point(p)] => {
            assert_eq!(p.position, Vec3::new(0.0, 2.2, -0.3));
            assert_eq!(p.intensity, Vec3::splat(4.0));
        }
        other => panic!("expected one point light, got {other:?}"),
    }
    // In a small file: both keys required, nothing else allowed.
    let point = "[[light]]\ntype = \"point\"\nposition = [0.5, 0.5, 2.0]\nintensity = [1, 2, 3]\n";
    let d = Dir::new(&format!("{CAMERA}{MESH}{point}"), OBJ, MTL);
    let scene = d.load().unwrap();
    assert_eq!(scene.lights[0].kind(), "point");
    let d = Dir::new(
        &format!("{CAMERA}{MESH}{point}beam_angle = 30.0\n"),
        OBJ,
        MTL,
    );
    let e = d.error();
    assert!(e.contains("beam_angle"), "{e}");
    let d = Dir::new(
        &format!("{CAMERA}{MESH}[[light]]\ntype = \"point\"\nposition = [0.5, 0.5, 2.0]\n"),
        OBJ,
        MTL,
    );
    let e = d.error();
    assert!(e.contains("intensity"), "{e}");
    let d = Dir::new(
        &format!(
            "{CAMERA}{MESH}[[light]]\ntype = \"point\"\nposition = [0.5, 0.5, nan]\nintensity = [1, 1, 1]\n"
        ),
        OBJ,
        MTL,
    );
    let e = d.error();
    assert!(e.contains("light[0].position"), "{e}");
}

/// A value of parameter `p` inside its range and not its default, and how a scene file
/// writes it.
fn other_value(p: &Parameter) -> (Value, String) {
    let v = match p.kind {
        Kind::Int { min, max } => {
            let n = if p.default == Value::Int(min) {
                max.min(min + 1)
            } else {
                min
            };
            Value::Int(n)
        }
        Kind::Real(i) | Kind::OptionalReal(i) => {
            let x = if i.max.is_finite() {
                0.5 * (i.min + i.max)
            } else {
                i.min + 0.75
            };
            Value::Real(x)
        }
        Kind::Estimator => Value::Estimator(Estimator::Paper),
        Kind::PixelFilter => Value::PixelFilter(PixelFilter::Box),
    };
    let written = match v {
        Value::Real(x) => format!("{x:?}"),
        Value::Estimator(e) => format!("\"{}\"", e.name()),
        Value::PixelFilter(f) => format!("\"{}\"", f.name()),
        other => other.to_string(),
    };
    assert_ne!(v, p.default, "{}", p.key);
    (v, written)
}

/// Every declared parameter is read from the scene file at its key: a file that sets each
/// to a value other than its default loads with exactly those values.
#[test]
fn every_declared_parameter_is_read_at_its_key() {
    let mut extra = String::new();
    let mut table = "";
    for p in &PARAMETERS {
        if p.table() != table {
            table = p.table();
            extra.push_str(&format!("[{table}]\n"));
        }
        extra.push_str(&format!("{} = {}\n", p.field(), other_value(p).1));
    }
    let d = Dir::new(&scene_with(&extra), OBJ, MTL);
    let s = load_scene(&d.path("scene.toml")).expect(&extra).settings;
    for p in &PARAMETERS {
        assert_eq!(p.get(&s), other_value(p).0, "{}", p.key);
    }
}

/// A key that is not declared, a value of the wrong type, and a negative integer in a
/// settings table are errors naming the key and its line.
#[test]
fn bad_keys_and_types_in_settings_tables_name_the_key_and_line() {
    // The scene's lines before `extra`.
    let line = scene_with("").lines().count() + 2;
    let cases = [
        ("[gather]\nradius = 0.1\n", vec!["gather.radius", "r_max"]),
        (
            "[gather]\nsamples = \"4\"\n",
            vec!["gather.samples", "integer"],
        ),
        ("[gather]\nr_max = true\n", vec!["gather.r_max", "number"]),
        ("[gather]\nestimator = 3\n", vec!["gather.estimator"]),
        (
            "[shadow]\npcf_radius = -1\n",
            vec!["shadow.pcf_radius", "0..=16"],
        ),
        ("[rsm]\nsize = 1.5\n", vec!["rsm.size", "integer"]),
    ];
    for (extra, parts) in cases {
        let e = scene_error(&scene_with(extra));
        contains(&e, &parts);
        contains(&e, &["scene.toml", &format!("line {line}")]);
    }
    // An integer is a real number where one is declared.
    let d = Dir::new(&scene_with("[gather]\nr_max = 1\n"), OBJ, MTL);
    let s = load_scene(&d.path("scene.toml"))
        .expect("r_max = 1")
        .settings;
    assert_eq!(s.gather.r_max, 1.0);
}

#[test]
fn spot_falloff_is_read_by_name() {
    for (name, falloff) in SpotFalloff::NAMES.into_iter().zip(SpotFalloff::ALL) {
        let s = Dir::new(&scene_with(&format!("falloff = \"{name}\"\n")), OBJ, MTL)
            .load()
            .expect("scene");
        let Light::Spot(spot) = &s.lights[0] else {
            panic!("expected a spot light");
        };
        assert_eq!(spot.falloff, falloff, "{name}");
        assert_eq!(falloff.name(), name);
        assert_eq!(SpotFalloff::from_name(name), Some(falloff));
    }
}

#[test]
fn unknown_spot_falloff_is_an_error_naming_the_key_and_the_accepted_names() {
    let e = scene_error(&scene_with("falloff = \"cosine\"\n"));
    contains(
        &e,
        &[
            "scene.toml",
            "falloff",
            "\"cosine\"",
            "\"linear-angle\"",
            "\"smoothstep-cos\"",
            "\"gltf\"",
        ],
    );
    // A falloff is a spot light's key only.
    let e = scene_error(&format!(
        "{CAMERA}{MESH}[[light]]\ntype = \"point\"\nposition = [0.5, 0.5, 2]\n\
         intensity = [1, 1, 1]\nfalloff = \"gltf\"\n"
    ));
    contains(&e, &["scene.toml", "falloff"]);
}
