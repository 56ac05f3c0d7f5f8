//! The same scene for other renderers: Mitsuba 3 and pbrt-v4 (`rsm export-scene`).
//!
//! A scene is written so that another renderer's path tracer computes the quantities of
//! the reference with its own code: its image at path depth "direct light only" is our
//! ray-traced direct light, and the difference between its images at "one bounce" and
//! "direct only" is our `T`, both averaged over each pixel's area with a box filter of one
//! pixel's width, as `rsm reference --pixel-filter box` averages (`docs/interop.md`).
//!
//! What is translated, exactly:
//!
//! - every triangle, grouped into one mesh file per material (the triangle soup: three
//!   vertices per triangle), with its shading normals where they differ from the face's
//!   (else the renderer's face normals) and its texture coordinates where the material has
//!   a texture;
//! - each material as a two-sided Lambertian reflector of albedo `Kd`, or of
//!   `Kd * texture` with the texture written as a linear float image (`PFM`) with `Kd`
//!   multiplied in, bilinear and repeating as ours;
//! - the camera: eye, target, up, the vertical field of view, the image size;
//! - the lights in their units: a spot's intensity [W/sr] on its axis, its beam and cutoff
//!   half-angles and its falloff, a point light's intensity [W/sr], a directional light's
//!   irradiance [W/m^2] and direction (lighting the whole scene, as in our ground truth);
//! - the box pixel filter of radius half a pixel, an independent sampler with the given
//!   samples per pixel and seed, and the path integrator's depths.
//!
//! What cannot be translated is refused before anything is written, with an error naming
//! the light: Mitsuba 3's spot light falls off linearly in the angle (our `linear-angle`)
//! and pbrt-v4's as a smoothstep in the cosine (our `smoothstep-cos`); neither renderer
//! has the other's falloff or glTF's. Our renderer's own approximations (the RSM, the
//! shadow map's bias) have no counterpart and are not part of what is compared.

pub mod mesh;
pub mod mitsuba;
pub mod pbrt;

use std::path::{Path, PathBuf};

use glam::{Vec2, Vec3};

use crate::error::{Error, Result};
use crate::image::atomic;
use crate::scene::{Light, Scene, SpotFalloff, Triangle};

/// The renderer a scene is written for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// Mitsuba 3's XML scene format (`scene.xml`, OBJ meshes).
    Mitsuba,
    /// pbrt-v4's scene format (`scene.pbrt`, `direct.pbrt`, PLY meshes).
    Pbrt,
}

impl Format {
    /// Every format, in documentation order.
    pub const ALL: [Format; 2] = [Format::Mitsuba, Format::Pbrt];

    /// The name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Format::Mitsuba => "mitsuba",
            Format::Pbrt => "pbrt",
        }
    }

    /// Parses a name written by [`Format::name`].
    pub fn from_name(name: &str) -> Option<Format> {
        Format::ALL.into_iter().find(|f| f.name() == name)
    }

    /// The spot falloff this renderer implements.
    pub fn spot_falloff(self) -> SpotFalloff {
        match self {
            Format::Mitsuba => SpotFalloff::LinearAngle,
            Format::Pbrt => SpotFalloff::SmoothstepCos,
        }
    }

    /// The renderer's name, for messages.
    pub fn renderer(self) -> &'static str {
        match self {
            Format::Mitsuba => "Mitsuba 3",
            Format::Pbrt => "pbrt-v4",
        }
    }
}

/// The sampling parameters written into the exported scene (the renderer's defaults; its
/// own command line can override Mitsuba's).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExportOptions {
    /// Samples per pixel. Default 64 (as `rsm reference`).
    pub spp: u32,
    /// The sampler's seed. Default 0.
    pub seed: u64,
}

impl Default for ExportOptions {
    fn default() -> Self {
        ExportOptions { spp: 64, seed: 0 }
    }
}

/// The files [`export_scene`] wrote.
#[derive(Clone, Debug, Default)]
pub struct ExportedScene {
    /// The scene files, in the order written (`scene.xml`; `scene.pbrt`, `direct.pbrt`).
    pub scenes: Vec<PathBuf>,
    /// The mesh files, one per material that has triangles.
    pub meshes: Vec<PathBuf>,
    /// The texture files, one per textured material.
    pub textures: Vec<PathBuf>,
}

impl ExportedScene {
    /// Every file written.
    pub fn files(&self) -> impl Iterator<Item = &PathBuf> {
        self.scenes.iter().chain(&self.meshes).chain(&self.textures)
    }
}

/// The subdirectory of the meshes.
pub const MESH_DIR: &str = "meshes";
/// The subdirectory of the textures.
pub const TEXTURE_DIR: &str = "textures";

/// Whether [`export_scene`] writes a file or directory named `name` at the top of its
/// directory in format `format` (for the output guard's check before any work).
pub fn writes_file(format: Format, name: &str) -> bool {
    match format {
        Format::Mitsuba => name == mitsuba::SCENE_FILE,
        Format::Pbrt => name == pbrt::SCENE_FILE || name == pbrt::DIRECT_FILE,
    }
}

/// Checks that `scene` can be written for `format` exactly: every spot light's falloff
/// must be the renderer's.
///
/// # Errors
///
/// [`Error::Parameter`] naming `light[i].falloff`, saying which falloff the renderer has.
pub fn check(scene: &Scene, format: Format) -> Result<()> {
    for (i, light) in scene.lights.iter().enumerate() {
        if let Light::Spot(s) = light
            && s.falloff != format.spot_falloff()
        {
            return Err(Error::parameter(
                format!("light[{i}].falloff"),
                format!(
                    "`{}` cannot be written for {}: its spot light falls off as our `{}`; \
                     set falloff = \"{}\" in the scene to compare with it",
                    s.falloff.name(),
                    format.renderer(),
                    format.spot_falloff().name(),
                    format.spot_falloff().name()
                ),
            ));
        }
    }
    Ok(())
}

/// The triangles of one material, as the exporters write them.
pub struct MaterialMesh<'a> {
    /// The material's index in [`Scene::materials`].
    pub material: usize,
    /// Its triangles, in the scene's order.
    pub triangles: Vec<&'a Triangle>,
    /// Their texture coordinates (empty when the material has no texture).
    pub texcoords: Vec<[Vec2; 3]>,
    /// Whether the shading normals are written (some triangle's vertex normals differ from
    /// its face normal); otherwise the renderer uses the face normals, as we do.
    pub normals: bool,
}

/// Whether a triangle's shading is its face's: three equal vertex normals along the face
/// normal (to `1e-6` in the cosine).
fn is_flat(t: &Triangle) -> bool {
    let [n0, n1, n2] = t.normals;
    let face = t.cross().normalize_or_zero();
    n0 == n1 && n1 == n2 && n0.dot(face).abs() >= 1.0 - 1e-6
}

/// The triangles of `scene` grouped by material (the materials with no triangle left
/// out), in material order.
pub fn material_meshes(scene: &Scene) -> Vec<MaterialMesh<'_>> {
    let mut meshes: Vec<MaterialMesh<'_>> = (0..scene.materials.len())
        .map(|material| MaterialMesh {
            material,
            triangles: Vec::new(),
            texcoords: Vec::new(),
            normals: false,
        })
        .collect();
    for (k, t) in scene.triangles.iter().enumerate() {
        let Some(m) = meshes.get_mut(t.material as usize) else {
            continue;
        };
        m.triangles.push(t);
        m.normals |= !is_flat(t);
        if texture_of(scene, m.material).is_some() {
            m.texcoords
                .push(scene.textures.texcoords.get(k).copied().unwrap_or_default());
        }
    }
    meshes.retain(|m| !m.triangles.is_empty());
    meshes
}

/// The texture of material `m`, if it has one.
pub fn texture_of(scene: &Scene, m: usize) -> Option<&crate::scene::texture::Texture> {
    scene.textures.maps.get(m).and_then(|t| t.as_deref())
}

/// Writes `scene` into `dir` (created if needed) for `format`, with the sampling
/// parameters `options`: the scene files and the meshes and textures beside them
/// ([`MESH_DIR`], [`TEXTURE_DIR`]). Every file is written atomically; the scene is
/// checked ([`check`]) before any is.
///
/// # Errors
///
/// Those of [`check`], and [`Error::Write`] naming a file that cannot be written.
pub fn export_scene(
    scene: &Scene,
    format: Format,
    options: &ExportOptions,
    dir: &Path,
) -> Result<ExportedScene> {
    check(scene, format)?;
    atomic::ensure_dir(dir)?;
    let meshes = material_meshes(scene);
    let mut out = ExportedScene::default();
    atomic::ensure_dir(&dir.join(MESH_DIR))?;
    if meshes.iter().any(|m| !m.texcoords.is_empty()) {
        atomic::ensure_dir(&dir.join(TEXTURE_DIR))?;
    }
    for m in &meshes {
        if let Some(texture) = texture_of(scene, m.material) {
            let albedo = scene.materials[m.material].albedo;
            let path = dir.join(texture_file(m.material));
            mesh::write_pfm(&path, texture, albedo)?;
            out.textures.push(path);
        }
        let path = dir.join(mesh_file(format, m.material));
        match format {
            Format::Mitsuba => mesh::write_obj(&path, m)?,
            Format::Pbrt => mesh::write_ply(&path, m)?,
        }
        out.meshes.push(path);
    }
    match format {
        Format::Mitsuba => {
            let path = dir.join(mitsuba::SCENE_FILE);
            let text = mitsuba::scene_xml(scene, &meshes, options);
            write_text(&path, &text)?;
            out.scenes.push(path);
        }
        Format::Pbrt => {
            for (name, depth) in [(pbrt::SCENE_FILE, 2), (pbrt::DIRECT_FILE, 1)] {
                let path = dir.join(name);
                let text = pbrt::scene_pbrt(scene, &meshes, options, depth);
                write_text(&path, &text)?;
                out.scenes.push(path);
            }
        }
    }
    Ok(out)
}

/// The mesh file of material `m`, relative to the export's directory.
pub fn mesh_file(format: Format, m: usize) -> String {
    let ext = match format {
        Format::Mitsuba => "obj",
        Format::Pbrt => "ply",
    };
    format!("{MESH_DIR}/material{m}.{ext}")
}

/// The texture file of material `m`, relative to the export's directory.
pub fn texture_file(m: usize) -> String {
    format!("{TEXTURE_DIR}/material{m}.pfm")
}

fn write_text(path: &Path, text: &str) -> Result<()> {
    atomic::write_atomically(path, |w| std::io::Write::write_all(w, text.as_bytes()))
}

/// A vector as three numbers separated by `sep`, each the shortest decimal that reads back
/// as the same `f32`.
pub(crate) fn triple(v: Vec3, sep: &str) -> String {
    format!("{}{sep}{}{sep}{}", v.x, v.y, v.z)
}

/// A point on the scene's far side: the largest distance from `eye` to a vertex (at least 1
/// metre), for the renderers' clipping planes.
pub(crate) fn scene_extent(scene: &Scene, eye: Vec3) -> f32 {
    scene
        .triangles
        .iter()
        .flat_map(|t| t.positions)
        .map(|p| (p - eye).length())
        .fold(1.0f32, f32::max)
}
