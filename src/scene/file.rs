//! The scene file: a TOML document naming the meshes, the camera, the lights and the
//! pipeline's parameters.
//!
//! [`load_scene`] reads one from disk; [`builtin_cornell`] returns the Cornell box that is
//! embedded in the program (`scenes/cornell/`), so that `rsm` works from any directory.
//!
//! # Format
//!
//! Every table and key is listed below; any other key is an error naming it, as is a
//! duplicate key, a value of the wrong type, a negative or too large integer, or a value
//! out of range. Lengths are metres, angles degrees, colours linear RGB. Defaults are those
//! of [`Camera`]'s `DEFAULT_*` constants, [`SpotLight`]'s `DEFAULT_*` constants and
//! [`Settings::default`].
//!
//! ```toml
//! [camera]                 # required
//! eye = [0.278, 0.273, -0.8]   # position of the pinhole, metres; required
//! target = [0.278, 0.273, 0.0] # a point looked at, metres; required, not at `eye`
//! up = [0, 1, 0]           # the world direction that appears up; default [0, 1, 0];
//!                          # not parallel to the view direction
//! fov = 39.3               # vertical field of view, degrees, in (0, 180), at least 1e-5 per pixel row; default 45
//! width = 640              # image width, pixels, 1..=16384; default 640
//! height = 480             # image height, pixels, 1..=16384; default 480
//!                          # (width x height at most 8192 x 8192 pixels)
//!
//! [[mesh]]                 # zero or more (a scene needs a mesh or a shape)
//! file = "cornell.obj"     # an OBJ file (see `scene::mesh`), or a glTF file (`.gltf` or
//!                          # `.glb`, see `scene::gltf`), relative to the scene file
//! lights = true            # glTF only: whether the file's KHR_lights_punctual lights
//!                          # join the [[light]] tables' (after them); default true. Its
//!                          # cameras are ignored: [camera] is the scene's
//!
//! [[shape]]                # zero or more: procedural geometry (see `scene::shape`),
//!                          # added after the meshes, in file order
//! type = "quad"            # quad | box | sphere
//! albedo = [0.7, 0.7, 0.7] # its material's diffuse albedo, linear RGB in [0, 1]; required
//! material = "divider"     # its material's name; default `shape[i]`
//! corner = [0, 0, 0]       # quad: one corner, metres
//! u = [1, 0, 0]            # quad: the first edge from `corner`, metres
//! v = [0, 0, -1]           # quad: the second edge, metres; the face normal is u x v
//! cells = [1, 1]           # quad: cells along u and v, 1..=4096 each; default [1, 1]
//! # type = "box":    min = [x, y, z], max = [x, y, z] (metres, max > min on every axis),
//! #                  cells = 1 (cells along each edge of each face, 1..=4096; default 1)
//! # type = "sphere": center = [x, y, z] (metres), radius = 0.5 (metres, > 0),
//! #                  rings = 32 (latitude bands, 2..=2048, about 4 rings^2 triangles;
//! #                  default 32; smooth shading normals)
//! # All shapes together make at most 64 million triangles.
//!
//! [[light]]                # one or more (none when a glTF mesh brings its lights);
//!                          # `type` is "spot", "directional" or "point"
//! type = "spot"
//! position = [0.278, 0.538, 0.28]  # metres
//! direction = [0, -1, 0]   # the cone's axis (normalised on load; non-zero) ...
//! # target = [x, y, z]     # ... or a point on the axis, metres: exactly one of the two
//! intensity = [1.2, 1.2, 1.2]      # radiant intensity on the axis, W/sr, >= 0
//! beam_angle = 30.0        # half-angle of the fully lit beam, degrees,
//!                          # in [0, cutoff_angle]; default 30
//! cutoff_angle = 45.0      # half-angle where the intensity reaches 0, degrees,
//!                          # in (0, 89]; default 45
//! falloff = "linear-angle" # the intensity's shape from beam to cutoff (mu = cos theta):
//!                          # "linear-angle": (cutoff - theta) / (cutoff - beam), Mitsuba 3's;
//!                          # "smoothstep-cos": smoothstep(cos cutoff, cos beam, mu), pbrt-v4's;
//!                          # "gltf": clamp((mu - cos cutoff) / max(0.001, cos beam -
//!                          # cos cutoff), 0, 1)^2, glTF KHR_lights_punctual's;
//!                          # default "linear-angle" (see `SpotFalloff`)
//!
//! [[light]]
//! type = "directional"
//! direction = [0, -1, 0]   # the direction the light travels (normalised on load)
//! irradiance = [1, 1, 1]   # on a plane perpendicular to `direction`, W/m^2, >= 0
//! region = { center = [0.28, 0.27, 0.28], size = 1.0 }
//!                          # optional: the square its map covers, centre and side in
//!                          # metres (side > 0); default: fitted to the scene's bounds
//!
//! [[light]]
//! type = "point"           # isotropic: the same intensity in every direction; its RSM is
//!                          # a cube map of six rsm.size x rsm.size faces
//! position = [0, 1.5, 0]   # metres; required, finite, not on a surface
//! intensity = [2, 2, 2]    # radiant intensity, W/sr, >= 0; required (flux 4 pi I)
//!
//! [rsm]                    # optional
//! size = 256               # side of the RSM, texels, 1..=8192; default 256; for a point
//!                          # light the side of each cube face, at most 3344
//!
//! [gather]                 # optional
//! samples = 400            # samples per receiver, 1..=1048576; default 400
//! r_max = 0.1              # radius of the sampling disc, fraction of the map's side,
//!                          # (0, 2]; default 0.1
//! estimator = "unbiased"   # how the gather weights the texels (exhaustive =
//!                          # exhaustive-map): paper, unbiased, exhaustive-disc,
//!                          # exhaustive-map, hammersley, blue-noise,
//!                          # flux-importance, babylon, fwog; default unbiased
//! seed = 0                 # seed of the sample pattern, 0..=2^63-1; default 0
//! min_distance = 0.01      # optional: the singularity guard's minimum distance, metres,
//!                          # (0, infinity); default none (absent: no guard)
//!
//! [shadow]                 # optional
//! constant_bias = 1.0      # depth bias, texel widths, [0, infinity); default 1
//! slope_bias = 1.0         # slope-scaled depth bias, texel widths, [0, infinity);
//!                          # default 1
//! normal_offset = 1.0      # the lookup point moves along the normal, texel widths,
//!                          # [0, infinity); default 1
//! pcf_radius = 0           # percentage-closer filter radius, texels, 0..=16; default 0
//!
//! [interpolation]          # optional: screen-space interpolation (`rsm study`'s I)
//! factor = 4               # one low-resolution sample per factor x factor pixels,
//!                          # 1..=1024; default 4 (1: every pixel is a sample)
//! normal_threshold = 25.0  # a sample is suitable when its normal is within this angle,
//!                          # degrees, [0, 180]; default 25
//! distance_threshold = 0.05 # ... and its position within this fraction of the scene's
//!                          # diagonal, [0, infinity); default 0.05
//! min_suitable = 3         # suitable samples (of 4) needed to interpolate, 1..=4;
//!                          # default 3
//!
//! [gltf]                   # optional: reading the glTF meshes' lights
//! luminous_efficacy = 683  # lm/W: candela / efficacy = W/sr, lux / efficacy = W/m^2,
//!                          # (0, infinity); default 683
//! [reference]              # optional: the path-traced ground truth
//! pixel_filter = "center"  # where its receivers lie in a pixel: center, box; default
//!                          # center (box: averaged over the pixel's area, as Mitsuba and
//!                          # pbrt filter; see `PixelFilter`)
//! ```
//!
//! A glTF file given in place of the scene file (`rsm render model.glb`) is a scene of its
//! own: its geometry, its first camera and its lights ([`load_gltf_scene`]), with the
//! default settings.
//!
//! The scene must hold at least one non-degenerate triangle, and no spot or point light may lie on
//! a surface (within [`light_on_surface_tolerance`] of a triangle: 1 micrometre, or 16
//! `f32` steps of the light's coordinates where those are larger): such a light sits inside a wall, lighting both of its two-sided faces from
//! distance zero, which is almost always a mistake in the file. Errors are
//! [`Error::Scene`] naming the scene file (with the line and column for syntax and type
//! errors, the field for range errors), or the errors of `scene::mesh` naming the mesh
//! file and line.

use std::path::{Path, PathBuf};

use std::collections::BTreeMap;

use glam::Vec3;
use serde::Deserialize;
use toml::Spanned;

use crate::error::{Error, Result};
use crate::scene::gltf;
use crate::scene::mesh::{self, LoadedMesh};
use crate::scene::shape::{MAX_SHAPE_TRIANGLES, Shape};
use crate::scene::{
    Camera, DirectionalLight, Light, MapRegion, Material, PointLight, PunctualLight, Scene,
    SpotFalloff, SpotLight,
};
use crate::settings::{Kind, PARAMETERS, Parameter, Settings, Value};

/// [`Scene::source`] of the scene returned by [`builtin_cornell`].
pub const BUILTIN_CORNELL_SOURCE: &str = "<built-in cornell>";

const CORNELL_TOML: &str = include_str!("../../scenes/cornell/scene.toml");
const CORNELL_OBJ: &str = include_str!("../../scenes/cornell/cornell.obj");
const CORNELL_MTL: &str = include_str!("../../scenes/cornell/cornell.mtl");

/// Loads a scene file; mesh paths are relative to the scene file's directory. Returns the
/// scene and, beside it, the run's settings the file sets (the defaults for what it leaves
/// out), each range-checked on its own; the checks that need both (a point light's cube map
/// against `rsm.size`) are the run's ([`crate::render::check`]).
///
/// Errors: [`Error::Read`] when the file cannot be read, [`Error::Scene`] when it is
/// malformed or a value is out of range, the errors of [`mesh::load_obj`] for its meshes.
pub fn load_scene(path: &Path) -> Result<(Scene, Settings)> {
    load_scene_full(path).map(|l| (l.scene, l.settings))
}

/// [`load_scene`], and the files it read: the scene file, then every mesh's
/// [`LoadedMesh::inputs`] (OBJ, material libraries, textures), as opened. The commands
/// that write files give them to an [`OutputGuard`](crate::image::atomic::OutputGuard), so
/// that no output replaces an input of the run.
///
/// Errors: as [`load_scene`].
pub fn load_scene_with_inputs(path: &Path) -> Result<(Scene, Settings, Vec<PathBuf>)> {
    load_scene_full(path).map(|l| (l.scene, l.settings, l.inputs))
}

/// A scene loaded, with everything the loader learnt beside it.
#[derive(Clone, Debug)]
pub struct LoadedScene {
    /// The scene.
    pub scene: Scene,
    /// The settings the file sets (the defaults for the rest).
    pub settings: Settings,
    /// The files read, as opened (see [`load_scene_with_inputs`]).
    pub inputs: Vec<PathBuf>,
    /// What the loader read but ignored (a glTF material's metallic terms, a light's
    /// `range`, ...), one line each, for the program to print as warnings.
    pub warnings: Vec<String>,
}

/// [`load_scene_with_inputs`], and the loader's warnings. A path ending in `.gltf` or
/// `.glb` is loaded as a glTF scene ([`load_gltf_scene`]); anything else as a TOML scene
/// file.
///
/// Errors: as [`load_scene`], and [`load_gltf_scene`]'s.
pub fn load_scene_full(path: &Path) -> Result<LoadedScene> {
    if gltf::is_gltf_path(path) {
        return load_gltf_scene(path, None);
    }
    let text = mesh::read_text(path)?;
    let dir = path.parent().unwrap_or(Path::new(""));
    // The textures of all meshes together stay within the run's memory limit.
    let texture_bytes = std::cell::Cell::new(crate::settings::memory_limit()?.bytes);
    let mut loaded = parse_scene(&text, &path.display().to_string(), &|file: &str| {
        let mesh_path = dir.join(file);
        if gltf::is_gltf_path(&mesh_path) {
            let g = gltf::load_gltf_within(&mesh_path, &texture_bytes)?;
            let mut mesh = g.mesh;
            if !g.cameras.is_empty() {
                mesh.warnings.push(format!(
                    "{}: its camera is ignored: the scene file's [camera] is the scene's",
                    mesh_path.display()
                ));
            }
            Ok(mesh)
        } else {
            mesh::load_obj_within(&mesh_path, &texture_bytes)
        }
    })?;
    loaded.inputs.insert(0, path.to_path_buf());
    Ok(loaded)
}

/// Loads a glTF file (`.gltf` or `.glb`, [`gltf::load_gltf`]) as a scene of its own: its
/// geometry and materials, its first camera (at the default image size, or the height its
/// `aspectRatio` gives), and its `KHR_lights_punctual` lights converted with the default
/// luminous efficacy (`gltf.luminous_efficacy`; a scene file that names the glTF file in
/// `[[mesh]]` can set another). The settings are the defaults. `camera` names the camera
/// to use instead of the first ([`gltf::LoadedGltf::camera`]).
///
/// Errors: those of [`gltf::load_gltf`] and [`gltf::LoadedGltf::camera`];
/// [`Error::Scene`] naming the file when it has no camera or no light (saying what to
/// add), no non-degenerate triangle, a light out of range, or a light on a surface.
pub fn load_gltf_scene(path: &Path, camera: Option<&str>) -> Result<LoadedScene> {
    let source = path.display().to_string();
    let scene_error = |message: String| Error::Scene {
        file: source.clone(),
        message,
    };
    let texture_bytes = std::cell::Cell::new(crate::settings::memory_limit()?.bytes);
    let g = gltf::load_gltf_within(path, &texture_bytes)?;
    let settings = Settings::default();
    let mut warnings = Vec::new();
    if g.cameras.len() > 1 && camera.is_none() {
        warnings.push(format!(
            "{source}: {} cameras; using the first, {} (choose another with --camera NAME)",
            g.cameras.len(),
            g.cameras[0].label
        ));
    }
    let camera = g.camera(camera)?.ok_or_else(|| {
        scene_error(
            "the glTF file has no camera: add a node with a perspective camera, or name the \
             file in a scene file's [[mesh]] table beside a [camera] table"
                .to_owned(),
        )
    })?;
    let mut geometry = g.mesh;
    let lights = convert_punctual(&geometry.lights, &settings, &scene_error)?;
    if lights.is_empty() {
        return Err(scene_error(
            "the glTF file has no light: add a KHR_lights_punctual light (spot, point or \
             directional) to a node, or name the file in a scene file's [[mesh]] table beside \
             [[light]] tables"
                .to_owned(),
        ));
    }
    if geometry.triangles.is_empty() {
        return Err(scene_error(format!(
            "empty scene: the glTF file holds no non-degenerate triangle ({} degenerate skipped)",
            geometry.skipped
        )));
    }
    let name = |i: usize| geometry.lights[i].origin.clone();
    check_lights_off_surfaces(&lights, &name, &geometry.triangles).map_err(scene_error)?;
    warnings.append(&mut geometry.warnings);
    Ok(LoadedScene {
        scene: Scene {
            source: source.clone(),
            triangles: geometry.triangles,
            materials: geometry.materials,
            textures: geometry.textures,
            camera,
            lights,
            skipped_triangles: geometry.skipped,
        },
        settings,
        inputs: geometry.inputs,
        warnings,
    })
}

/// The glTF lights in radiometric units (`gltf.luminous_efficacy` of `settings`), each
/// range-checked; an error names the light's origin.
fn convert_punctual(
    lights: &[PunctualLight],
    settings: &Settings,
    scene_error: &dyn Fn(String) -> Error,
) -> Result<Vec<Light>> {
    lights
        .iter()
        .map(|l| {
            let light = l.radiometric(settings.gltf.luminous_efficacy);
            light.validate(&l.origin).map_err(|e| match e {
                Error::Parameter { field, message } => scene_error(format!(
                    "{field}: {message} (after dividing by gltf.luminous_efficacy = {} lm/W)",
                    settings.gltf.luminous_efficacy
                )),
                other => other,
            })?;
            Ok(light)
        })
        .collect()
}

/// The Cornell box embedded in the program (`scenes/cornell/`): the geometry Cornell
/// University published, in metres, lit by a spot light under the ceiling.
/// Its [`Scene::source`] is [`BUILTIN_CORNELL_SOURCE`]; its settings are the defaults.
pub fn builtin_cornell() -> Result<(Scene, Settings)> {
    let loaded = parse_scene(CORNELL_TOML, BUILTIN_CORNELL_SOURCE, &|file: &str| {
        if file != "cornell.obj" {
            return Err(Error::Scene {
                file: BUILTIN_CORNELL_SOURCE.to_owned(),
                message: format!("mesh `{file}` is not part of the built-in scene"),
            });
        }
        mesh::load_obj_text(
            &format!("{BUILTIN_CORNELL_SOURCE}/cornell.obj"),
            CORNELL_OBJ,
            &|lib: &str| {
                if lib == "cornell.mtl" {
                    Ok((
                        format!("{BUILTIN_CORNELL_SOURCE}/cornell.mtl"),
                        CORNELL_MTL.to_owned(),
                    ))
                } else {
                    Err(Error::Scene {
                        file: BUILTIN_CORNELL_SOURCE.to_owned(),
                        message: format!(
                            "material library `{lib}` is not part of the built-in scene"
                        ),
                    })
                }
            },
        )
    })?;
    Ok((loaded.scene, loaded.settings))
}

// ---------------------------------------------------------------------------------------
// The document, as serde sees it.

type Vec3Array = [f32; 3];

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SceneDoc {
    camera: CameraDoc,
    #[serde(default)]
    mesh: Vec<MeshDoc>,
    #[serde(default)]
    shape: Vec<ShapeDoc>,
    #[serde(default)]
    light: Vec<LightDoc>,
    // The settings' tables; the names are those of the keys of `PARAMETERS` (a test
    // checks that every table of the declaration is read).
    #[serde(default)]
    rsm: SettingsTable,
    #[serde(default)]
    gather: SettingsTable,
    #[serde(default)]
    shadow: SettingsTable,
    #[serde(default)]
    interpolation: SettingsTable,
    #[serde(default)]
    gltf: SettingsTable,
    #[serde(default)]
    reference: SettingsTable,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct CameraDoc {
    eye: Vec3Array,
    target: Vec3Array,
    up: Option<Vec3Array>,
    fov: Option<f32>,
    width: Option<u32>,
    height: Option<u32>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct MeshDoc {
    file: String,
    lights: Option<bool>,
}

#[derive(Deserialize)]
#[serde(tag = "type", deny_unknown_fields)]
enum ShapeDoc {
    #[serde(rename = "quad")]
    Quad {
        albedo: Vec3Array,
        material: Option<String>,
        corner: Vec3Array,
        u: Vec3Array,
        v: Vec3Array,
        cells: Option<[u32; 2]>,
    },
    #[serde(rename = "box")]
    Box {
        albedo: Vec3Array,
        material: Option<String>,
        min: Vec3Array,
        max: Vec3Array,
        cells: Option<u32>,
    },
    #[serde(rename = "sphere")]
    Sphere {
        albedo: Vec3Array,
        material: Option<String>,
        center: Vec3Array,
        radius: f32,
        rings: Option<u32>,
    },
}

/// Default of a sphere shape's `rings`.
pub const DEFAULT_SPHERE_RINGS: u32 = 32;

impl ShapeDoc {
    /// The shape, its albedo and its material's name (`None`: the default name).
    fn convert(self) -> (Shape, Vec3, Option<String>) {
        let v = Vec3::from_array;
        match self {
            ShapeDoc::Quad {
                albedo,
                material,
                corner,
                u,
                v: edge,
                cells,
            } => (
                Shape::Quad {
                    corner: v(corner),
                    u: v(u),
                    v: v(edge),
                    cells: cells.unwrap_or([1, 1]),
                },
                v(albedo),
                material,
            ),
            ShapeDoc::Box {
                albedo,
                material,
                min,
                max,
                cells,
            } => (
                Shape::Box {
                    min: v(min),
                    max: v(max),
                    cells: cells.unwrap_or(1),
                },
                v(albedo),
                material,
            ),
            ShapeDoc::Sphere {
                albedo,
                material,
                center,
                radius,
                rings,
            } => (
                Shape::Sphere {
                    center: v(center),
                    radius,
                    rings: rings.unwrap_or(DEFAULT_SPHERE_RINGS),
                },
                v(albedo),
                material,
            ),
        }
    }
}

#[derive(Deserialize)]
#[serde(tag = "type", deny_unknown_fields)]
enum LightDoc {
    #[serde(rename = "spot")]
    Spot {
        position: Vec3Array,
        direction: Option<Vec3Array>,
        target: Option<Vec3Array>,
        intensity: Vec3Array,
        beam_angle: Option<f32>,
        cutoff_angle: Option<f32>,
        falloff: Option<String>,
    },
    #[serde(rename = "directional")]
    Directional {
        direction: Vec3Array,
        irradiance: Vec3Array,
        region: Option<RegionDoc>,
    },
    #[serde(rename = "point")]
    Point {
        position: Vec3Array,
        intensity: Vec3Array,
    },
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RegionDoc {
    center: Vec3Array,
    size: f32,
}

/// One of the settings' tables (`[gather]`, ...): its keys are read by their declarations
/// in [`PARAMETERS`] ([`read_settings`]), not by a struct of their own.
type SettingsTable = BTreeMap<Spanned<String>, Spanned<toml::Value>>;

// ---------------------------------------------------------------------------------------

/// The 1-based line and column of byte `offset` in `text`.
fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let before = text.get(..offset.min(text.len())).unwrap_or(text);
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}

/// Parses a scene file held in memory, exactly as [`load_scene`] does after reading it:
/// `source` names it in messages and becomes [`Scene::source`]; `load_mesh` resolves each
/// `[[mesh]]` table's `file` (for example with [`mesh::load_obj_text`] over in-memory
/// text). The entry point of the scene-file fuzz target.
///
/// Errors: as [`load_scene`], plus whatever `load_mesh` returns.
pub fn parse_scene_text(
    text: &str,
    source: &str,
    load_mesh: &dyn Fn(&str) -> Result<LoadedMesh>,
) -> Result<(Scene, Settings)> {
    parse_scene(text, source, load_mesh).map(|l| (l.scene, l.settings))
}

/// Parses a scene document. `source` names it in messages and becomes [`Scene::source`];
/// `load_mesh` loads the mesh named by a `[[mesh]]` table's `file`. Returns the scene, the
/// settings, the meshes' [`LoadedMesh::inputs`] and their warnings.
pub(crate) fn parse_scene(
    text: &str,
    source: &str,
    load_mesh: &dyn Fn(&str) -> Result<LoadedMesh>,
) -> Result<LoadedScene> {
    let scene_error = |message: String| Error::Scene {
        file: source.to_owned(),
        message,
    };
    // A range error found by a `validate` method: name the file too.
    let in_file = |e: Error| match e {
        Error::Parameter { field, message } => scene_error(format!("{field}: {message}")),
        other => other,
    };

    let doc: SceneDoc = toml::from_str(text).map_err(|e| {
        let message = e.message().trim_end().to_owned();
        match e.span() {
            Some(span) => {
                let (line, column) = line_column(text, span.start);
                // Quote the offending text when it is short and the message does not.
                let quoted = text
                    .get(span)
                    .map(str::trim)
                    .filter(|t| !t.is_empty() && t.len() <= 40 && !t.contains('\n'))
                    .filter(|t| !message.contains(t))
                    .map(|t| format!(" (at `{t}`)"))
                    .unwrap_or_default();
                scene_error(format!("line {line}, column {column}{quoted}: {message}"))
            }
            None => scene_error(message),
        }
    })?;

    let c = doc.camera;
    let camera = Camera {
        eye: Vec3::from_array(c.eye),
        target: Vec3::from_array(c.target),
        up: c.up.map_or(Camera::DEFAULT_UP, Vec3::from_array),
        fov_y_degrees: c.fov.unwrap_or(Camera::DEFAULT_FOV_Y_DEGREES),
        width: c.width.unwrap_or(Camera::DEFAULT_WIDTH),
        height: c.height.unwrap_or(Camera::DEFAULT_HEIGHT),
    };
    camera.validate().map_err(in_file)?;

    if doc.mesh.is_empty() && doc.shape.is_empty() {
        return Err(scene_error(
            "no [[mesh]] or [[shape]] table: a scene needs geometry".to_owned(),
        ));
    }
    let gltf_lights = doc
        .mesh
        .iter()
        .any(|m| gltf::is_gltf_path(Path::new(&m.file)) && m.lights != Some(false));
    if doc.light.is_empty() && !gltf_lights {
        return Err(scene_error(
            "no [[light]] table: a scene needs at least one light".to_owned(),
        ));
    }
    let mut lights = Vec::with_capacity(doc.light.len());
    for (i, l) in doc.light.into_iter().enumerate() {
        let field = format!("light[{i}]");
        let light = convert_light(l).map_err(|m| scene_error(format!("{field}.{m}")))?;
        light.validate(&field).map_err(in_file)?;
        lights.push(light);
    }

    let tables = [
        ("rsm", doc.rsm),
        ("gather", doc.gather),
        ("shadow", doc.shadow),
        ("interpolation", doc.interpolation),
        ("gltf", doc.gltf),
        ("reference", doc.reference),
    ];
    let settings = read_settings(text, tables).map_err(scene_error)?;

    let mut geometry = LoadedMesh::default();
    for (i, m) in doc.mesh.iter().enumerate() {
        if m.file.trim().is_empty() {
            return Err(scene_error(format!(
                "mesh[{i}].file: the file name is empty"
            )));
        }
        let is_gltf = gltf::is_gltf_path(Path::new(&m.file));
        if m.lights.is_some() && !is_gltf {
            return Err(scene_error(format!(
                "mesh[{i}].lights: only a glTF file (.gltf, .glb) has lights; {:?} is not one",
                m.file
            )));
        }
        let mut loaded = load_mesh(&m.file)?;
        if m.lights == Some(false) {
            loaded.lights.clear();
        }
        geometry.append(loaded)?;
    }
    lights.extend(convert_punctual(&geometry.lights, &settings, &scene_error)?);
    if lights.is_empty() {
        return Err(scene_error(
            "no light: the scene has no [[light]] table and its glTF meshes define no \
             KHR_lights_punctual light"
                .to_owned(),
        ));
    }
    geometry.append(shapes(doc.shape).map_err(|e| match e {
        Error::Parameter { .. } => in_file(e),
        other => other,
    })?)?;
    if geometry.triangles.is_empty() {
        return Err(scene_error(format!(
            "empty scene: the meshes hold no non-degenerate triangle ({} degenerate skipped)",
            geometry.skipped
        )));
    }
    let tables = lights.len() - geometry.lights.len();
    let name = |i: usize| match i.checked_sub(tables) {
        Some(k) => geometry.lights[k].origin.clone(),
        None => format!("light[{i}]"),
    };
    check_lights_off_surfaces(&lights, &name, &geometry.triangles).map_err(scene_error)?;

    Ok(LoadedScene {
        scene: Scene {
            source: source.to_owned(),
            triangles: geometry.triangles,
            materials: geometry.materials,
            textures: geometry.textures,
            camera,
            lights,
            skipped_triangles: geometry.skipped,
        },
        settings,
        inputs: geometry.inputs,
        warnings: geometry.warnings,
    })
}

/// The settings of the tables `[rsm]`, `[gather]`, ... of a scene document (each with its
/// table's name), every key read, type- and range-checked by its declaration in
/// [`PARAMETERS`]; the defaults for what the document leaves out. A key that is not
/// declared is an error naming it, as is a value of the wrong type or out of range
/// (`line 12, column 9: gather.r_max: ...`). The error is the message, for the caller to
/// name the file.
fn read_settings<const N: usize>(
    text: &str,
    tables: [(&str, SettingsTable); N],
) -> std::result::Result<Settings, String> {
    let mut settings = Settings::default();
    for (table, entries) in tables {
        for (key, value) in entries {
            let at = |span: std::ops::Range<usize>| {
                let (line, column) = line_column(text, span.start);
                format!("line {line}, column {column}")
            };
            let full = format!("{table}.{}", key.get_ref());
            let Some(p) = Parameter::by_key(&full) else {
                let known: Vec<&str> = PARAMETERS
                    .iter()
                    .filter(|p| p.table() == table)
                    .map(|p| p.field())
                    .collect();
                return Err(format!(
                    "{}: unknown key `{full}`; the keys of [{table}]: {}",
                    at(key.span()),
                    known.join(", ")
                ));
            };
            let written = text.get(value.span()).unwrap_or("").trim();
            let v = toml_value(p, value.get_ref(), written)
                .map_err(|m| format!("{}: {}: {m}", at(value.span()), p.key))?;
            p.set(&mut settings, v).map_err(|e| match e {
                Error::Parameter { field, message } => {
                    format!("{}: {field}: {message}", at(value.span()))
                }
                other => other.to_string(),
            })?;
        }
    }
    Ok(settings)
}

/// A TOML value as a value of parameter `p`'s kind (the range is checked by the caller):
/// an integer for an integer, a float or an integer for a real (rounded to the nearest
/// `f32`, as `as` rounds), a string for an estimator or a pixel filter. `written` is the value's text in the
/// document, for the message. The error is the message alone.
fn toml_value(p: &Parameter, v: &toml::Value, written: &str) -> std::result::Result<Value, String> {
    let wrong = || {
        format!(
            "expected {}, found {} `{written}`",
            p.kind_words(),
            v.type_str()
        )
    };
    match (p.kind, v) {
        (Kind::Int { .. }, toml::Value::Integer(n)) => u64::try_from(*n)
            .map(Value::Int)
            .map_err(|_| format!("{n} is out of range {}", p.kind)),
        (Kind::Real(_) | Kind::OptionalReal(_), toml::Value::Float(x)) => {
            Ok(Value::Real(*x as f32))
        }
        (Kind::Real(_) | Kind::OptionalReal(_), toml::Value::Integer(n)) => {
            Ok(Value::Real(*n as f32))
        }
        (Kind::Estimator | Kind::PixelFilter, toml::Value::String(name)) => p.parse(name),
        _ => Err(wrong()),
    }
}

/// The triangles and materials of the `[[shape]]` tables: one material per shape.
fn shapes(docs: Vec<ShapeDoc>) -> Result<LoadedMesh> {
    let mut out = LoadedMesh::default();
    let mut total = 0u64;
    for (i, doc) in docs.into_iter().enumerate() {
        let field = format!("shape[{i}]");
        let (shape, albedo, name) = doc.convert();
        shape.validate(&field)?;
        if !albedo.is_finite() || albedo.min_element() < 0.0 || albedo.max_element() > 1.0 {
            return Err(Error::parameter(
                format!("{field}.albedo"),
                format!("{albedo} must lie in [0, 1] (an albedo cannot exceed 1)"),
            ));
        }
        total += shape.triangle_count();
        if total > MAX_SHAPE_TRIANGLES {
            return Err(Error::parameter(
                format!("{field}.cells"),
                format!(
                    "the shapes up to this one make {total} triangles, more than the limit \
                     of {MAX_SHAPE_TRIANGLES}"
                ),
            ));
        }
        let material = out.materials.len() as u32;
        out.materials.push(Material {
            name: name.unwrap_or(field),
            albedo,
        });
        out.skipped += shape.triangles(material, &mut out.triangles);
    }
    Ok(out)
}

/// A spot or point light closer to a triangle than this many metres lies on that surface,
/// and is refused (see the module docs): 1 micrometre.
pub const LIGHT_ON_SURFACE_DISTANCE: f64 = 1e-6;

/// ... or closer than this many `f32` steps of its own position's largest coordinate
/// (where `f32` cannot place it on one side of the surface): 16.
pub const LIGHT_ON_SURFACE_STEPS: f64 = 16.0;

/// The distance within which a light at `x` lies on a surface: the larger of
/// [`LIGHT_ON_SURFACE_DISTANCE`] and [`LIGHT_ON_SURFACE_STEPS`] `f32` steps at `x`. It is
/// local to the light: a huge ground quad elsewhere in the scene does not widen it.
pub fn light_on_surface_tolerance(x: Vec3) -> f64 {
    let largest = f64::from(x.abs().max_element());
    LIGHT_ON_SURFACE_DISTANCE.max(LIGHT_ON_SURFACE_STEPS * f64::from(f32::EPSILON) * largest)
}

/// Refuses a spot or point light that lies on a triangle ([`light_on_surface_tolerance`]);
/// the error is `<name(i)>.position: ...` (`light[i]`, or a glTF light's origin).
fn check_lights_off_surfaces(
    lights: &[Light],
    name: &dyn Fn(usize) -> String,
    triangles: &[crate::scene::Triangle],
) -> std::result::Result<(), String> {
    for (i, light) in lights.iter().enumerate() {
        let Some(position) = light.position() else {
            continue;
        };
        let tolerance = light_on_surface_tolerance(position);
        let x = position.as_dvec3();
        for (k, t) in triangles.iter().enumerate() {
            let d = point_triangle_distance(x, t.positions.map(|p| p.as_dvec3()));
            if d <= tolerance {
                return Err(format!(
                    "{}.position: {} lies on the surface of triangle {k} \
                     (distance {d:.1e} m, within {tolerance:.1e} m): the light would sit \
                     inside a wall; move it off the surface",
                    name(i),
                    position
                ));
            }
        }
    }
    Ok(())
}

/// The distance from `x` to the triangle `t` (Ericson, Real-Time Collision Detection 5.1.5).
pub(crate) fn point_triangle_distance(x: glam::DVec3, t: [glam::DVec3; 3]) -> f64 {
    let [a, b, c] = t;
    let (ab, ac, ap) = (b - a, c - a, x - a);
    let (d1, d2) = (ab.dot(ap), ac.dot(ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return (x - a).length();
    }
    let bp = x - b;
    let (d3, d4) = (ab.dot(bp), ac.dot(bp));
    if d3 >= 0.0 && d4 <= d3 {
        return (x - b).length();
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return (x - (a + v * ab)).length();
    }
    let cp = x - c;
    let (d5, d6) = (ab.dot(cp), ac.dot(cp));
    if d6 >= 0.0 && d5 <= d6 {
        return (x - c).length();
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return (x - (a + w * ac)).length();
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return (x - (b + w * (c - b))).length();
    }
    let denom = va + vb + vc;
    if denom.abs() < 1e-300 || !denom.is_finite() {
        return (x - a).length().min((x - b).length()).min((x - c).length());
    }
    let (v, w) = (vb / denom, vc / denom);
    (x - (a + ab * v + ac * w)).length()
}

/// A finite, non-zero vector normalised; the error is `<key>: ...` for the caller to
/// prefix with the light's name.
fn unit(v: Vec3, key: &str) -> std::result::Result<Vec3, String> {
    let n = v.normalize_or_zero();
    if !v.is_finite() || n == Vec3::ZERO {
        return Err(format!("{key}: {v} must be a finite, non-zero vector"));
    }
    Ok(n)
}

/// Turns a `[[light]]` table into a [`Light`]; the error is `<key>: ...`.
fn convert_light(doc: LightDoc) -> std::result::Result<Light, String> {
    Ok(match doc {
        LightDoc::Spot {
            position,
            direction,
            target,
            intensity,
            beam_angle,
            cutoff_angle,
            falloff,
        } => {
            let falloff = match falloff {
                None => SpotFalloff::default(),
                Some(name) => SpotFalloff::from_name(&name).ok_or_else(|| {
                    format!(
                        "falloff: {name:?} is not a spot falloff; accepted: {}",
                        SpotFalloff::NAMES.map(|n| format!("{n:?}")).join(", ")
                    )
                })?,
            };
            let position = Vec3::from_array(position);
            let direction = match (direction, target) {
                (Some(_), Some(_)) => {
                    return Err(
                        "direction: give either `direction` or `target`, not both".to_owned()
                    );
                }
                (None, None) => {
                    return Err("direction: a spot light needs `direction` or `target`".to_owned());
                }
                (Some(d), None) => unit(Vec3::from_array(d), "direction")?,
                (None, Some(t)) => {
                    let t = Vec3::from_array(t);
                    if t.is_finite() && position.is_finite() && t == position {
                        return Err(format!("target: {t} coincides with the light's position"));
                    }
                    unit(t - position, "target")?
                }
            };
            Light::Spot(SpotLight {
                position,
                direction,
                intensity: Vec3::from_array(intensity),
                beam_angle: beam_angle
                    .unwrap_or(SpotLight::DEFAULT_BEAM_ANGLE_DEGREES)
                    .to_radians(),
                cutoff_angle: cutoff_angle
                    .unwrap_or(SpotLight::DEFAULT_CUTOFF_ANGLE_DEGREES)
                    .to_radians(),
                falloff,
            })
        }
        LightDoc::Directional {
            direction,
            irradiance,
            region,
        } => Light::Directional(DirectionalLight {
            direction: unit(Vec3::from_array(direction), "direction")?,
            irradiance: Vec3::from_array(irradiance),
            region: region.map(|r| MapRegion {
                center: Vec3::from_array(r.center),
                size: r.size,
            }),
        }),
        LightDoc::Point {
            position,
            intensity,
        } => Light::Point(PointLight {
            position: Vec3::from_array(position),
            intensity: Vec3::from_array(intensity),
        }),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn point_triangle_distance_is_exact_in_each_region() {
        use glam::DVec3;
        let t = [DVec3::ZERO, DVec3::X, DVec3::Y];
        assert_eq!(point_triangle_distance(DVec3::new(0.25, 0.25, 0.0), t), 0.0);
        assert_eq!(point_triangle_distance(DVec3::new(0.25, 0.25, 2.0), t), 2.0);
        assert_eq!(point_triangle_distance(DVec3::new(-3.0, -4.0, 0.0), t), 5.0);
        assert_eq!(point_triangle_distance(DVec3::new(0.5, -1.0, 0.0), t), 1.0);
        assert!(
            (point_triangle_distance(DVec3::new(1.0, 1.0, 0.0), t) - 0.5f64.sqrt()).abs() < 1e-15
        );
    }

    /// The format above quotes each settings key's range and default as declared in
    /// [`PARAMETERS`] (`1..=8192; default 256`), so that the documentation cannot drift
    /// from the declaration.
    #[test]
    fn the_format_documents_each_setting_as_declared() {
        let doc: Vec<&str> = include_str!("file.rs")
            .lines()
            .take_while(|l| l.starts_with("//!"))
            .map(|l| l.trim_start_matches("//!").trim())
            .collect();
        for p in &PARAMETERS {
            let table = doc
                .iter()
                .position(|l| l.starts_with(&format!("[{}]", p.table())))
                .unwrap_or_else(|| panic!("no [{}] in the format", p.table()));
            let at = doc[table..]
                .iter()
                .position(|l| l.starts_with(&format!("{} = ", p.field())))
                .map(|k| table + k)
                .unwrap_or_else(|| panic!("{} is not in the format", p.key));
            // The comment of the key's line and of its continuation lines, joined.
            let mut comment = doc[at].split_once('#').map_or("", |(_, c)| c).to_owned();
            for l in doc[at + 1..].iter().take_while(|l| l.starts_with('#')) {
                comment.push(' ');
                comment.push_str(l.trim_start_matches('#'));
            }
            let comment = comment.split_whitespace().collect::<Vec<_>>().join(" ");
            let expected = format!("{}; default {}", p.kind, p.default);
            assert!(
                comment.contains(&expected),
                "{}: `{comment}` lacks `{expected}`",
                p.key
            );
        }
    }

    #[test]
    fn line_column_counts_from_one() {
        let text = "a\nbc\nd";
        assert_eq!(line_column(text, 0), (1, 1));
        assert_eq!(line_column(text, 3), (2, 2));
        assert_eq!(line_column(text, 5), (3, 1));
        assert_eq!(line_column(text, 99), (3, 2));
    }
}
