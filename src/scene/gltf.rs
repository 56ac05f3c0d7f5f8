//! glTF 2.0 files (`.gltf` with its buffers and images, or a binary `.glb`), loaded into
//! the same triangle soup, diffuse materials, camera and lights as the OBJ and TOML scenes.
//!
//! The document is parsed and validated by the [`gltf`] crate (after a check of the
//! attributes' accessor indices, on which its validation would panic); buffers and images are
//! resolved here (the `.glb` binary chunk, `data:` URIs in base64, files relative to the
//! glTF file, percent-encoded names decoded), so that every file read is a checked input of
//! the run and every error names the file and the glTF object.
//!
//! # What is read
//!
//! * **Geometry.** The nodes of the default scene (`scene`, or the first of `scenes`),
//!   depth first in `children` order, each with its world transform (the product of its
//!   ancestors' `matrix` or `translation`/`rotation`/`scale`). Every primitive of a node's
//!   mesh must have mode `TRIANGLES` (4); `POSITION` is required (`VEC3` of floats), `NORMAL`
//!   optional (`VEC3` of floats; transformed by the inverse transpose of the world matrix and
//!   normalised), `indices` optional (unsigned byte, short or int; without them the vertices
//!   are taken three by three). A non-finite position, normal or texture coordinate, an
//!   index beyond the vertices, an accessor outside its buffer view or buffer, a sparse
//!   accessor or one without a buffer view is an error naming the mesh, the primitive and
//!   the accessor. Degenerate
//!   triangles follow the OBJ rule ([`mesh::face_normal`]): skipped and counted; shading
//!   normals too (turned to the geometric normal's side, the geometric normal where none
//!   is given or a normal is zero).
//! * **Materials.** Each material's `pbrMetallicRoughness.baseColorFactor` (RGB, linear,
//!   in `[0, 1]`; alpha ignored) is the Lambertian albedo `rho`; its `baseColorTexture`,
//!   sRGB-decoded like every texture ([`crate::scene::texture`]), multiplies it, read at
//!   `TEXCOORD_0` with glTF's `v` running downward (`v_ours = 1 - v_glTF`), bilinear and
//!   repeated. A texture on another texture coordinate set, or with
//!   `KHR_texture_transform`, is an error (the albedo would be wrong). A primitive without
//!   a material gets glTF's default material: albedo 1, named [`DEFAULT_GLTF_MATERIAL`].
//!   Everything else (metallic factor and texture, normal, occlusion and emissive maps and
//!   factor, alpha mode, a sampler's clamp or mirror addressing, material extensions) is
//!   ignored, and listed in one warning per material naming it.
//! * **Camera.** The first node with a camera, in traversal order, or the one named
//!   (`rsm render model.glb --camera NAME`: the camera's or its node's name; see
//!   [`LoadedGltf::camera`]): `perspective` with `yfov`
//!   (radians, converted to the vertical field of view) and `aspectRatio` (the image is
//!   [`Camera::DEFAULT_WIDTH`] wide and `width / aspectRatio` high, rounded; without it
//!   [`Camera::DEFAULT_HEIGHT`]); the camera looks down its node's `-Z` with `+Y` up.
//!   `znear`/`zfar` are ignored (the renderer clips at the scene's bounds). Choosing an
//!   `orthographic` camera is an error.
//! * **Lights** (`KHR_lights_punctual`), one per node that names one: `spot` (position and
//!   `-Z` axis from the node; `innerConeAngle` is the beam angle, `outerConeAngle` the cutoff,
//!   at most 89 degrees; falloff [`SpotFalloff::Gltf`], the extension's own attenuation),
//!   `point`, `directional` (travelling along the node's `-Z`, its map fitted to the
//!   scene). `color * intensity` is in candela (spot, point) or lux (directional), kept so
//!   in [`PunctualLight::photometric`] and converted to W/sr and W/m^2 by the scene loader
//!   with the luminous efficacy `gltf.luminous_efficacy` (default 683 lm/W, the efficacy of
//!   555 nm light that defines the candela). `range` is ignored with a warning: the
//!   extension makes it a hint for renderers to window the inverse-square law, which is
//!   not physical light; the light is kept at full inverse-square falloff.
//! * **Ignored with a warning:** skins and morph targets (the static, unskinned mesh is
//!   used), `extensionsUsed` entries other than `KHR_lights_punctual`. Animations are not
//!   read. An `extensionsRequired` entry other than `KHR_lights_punctual` is an error.

use std::cell::{Cell, RefCell};
use std::collections::HashMap;
use std::path::Path;
use std::sync::Arc;

use base64::Engine as _;
use glam::{Mat3, Mat4, Vec2, Vec3};
use gltf::accessor::{DataType, Dimensions};
use gltf::mesh::Mode;

use crate::error::{Error, Result};
use crate::scene::mesh::{self, LoadedMesh};
use crate::scene::texture::TEXTURE_BYTES_PER_TEXEL;
use crate::scene::{
    Camera, DirectionalLight, Light, Material, PointLight, PunctualLight, SpotFalloff, SpotLight,
    Texture, Textures, Triangle,
};

/// The name of the material given to primitives without one (glTF's default material,
/// base colour 1).
pub const DEFAULT_GLTF_MATERIAL: &str = "gltf-default";

/// The most bytes read from one glTF, `.glb` or buffer file: 4 GiB.
pub const MAX_GLTF_FILE_BYTES: u64 = 4 << 30;

/// The largest spot-light cone angle accepted, degrees: the RSM's square map has the
/// cutoff as its half-angle ([`SpotLight::cutoff_angle`]).
pub const MAX_SPOT_CUTOFF_DEGREES: f32 = 89.0;

/// Whether `path` names a glTF file: its extension is `gltf` or `glb` (any case).
pub fn is_gltf_path(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("gltf") || e.eq_ignore_ascii_case("glb"))
}

/// A glTF file loaded: its geometry, materials and textures, with its lights in
/// photometric units and its warnings ([`LoadedMesh::lights`], [`LoadedMesh::warnings`]),
/// and its cameras.
#[derive(Clone, Debug)]
pub struct LoadedGltf {
    /// The file's name, for messages.
    pub source: String,
    /// Triangles, materials, textures, lights, warnings and the files read.
    pub mesh: LoadedMesh,
    /// Every node's camera, in traversal order.
    pub cameras: Vec<GltfCamera>,
}

/// A camera of a glTF file, on its node.
#[derive(Clone, Debug)]
pub struct GltfCamera {
    /// For messages: `camera 0 "main" (on node 3 "rig")`.
    pub label: String,
    /// The camera's name and its node's name, those it has: what `--camera` matches.
    pub names: Vec<String>,
    /// The camera at the default image size (see the module documentation), or why it
    /// cannot be used (an orthographic camera, a field of view out of range).
    pub camera: std::result::Result<Camera, String>,
}

impl LoadedGltf {
    /// The camera named `name` (the camera's or its node's name), or with `None` the first
    /// in traversal order; `Ok(None)` when the file has no camera and none is named.
    ///
    /// Errors: [`Error::Mesh`] naming the file when no camera has that name (listing
    /// those there are) or the camera cannot be used.
    pub fn camera(&self, name: Option<&str>) -> Result<Option<Camera>> {
        let fail = |message: String| Error::Mesh {
            file: self.source.clone(),
            line: None,
            message,
        };
        let chosen = match name {
            None => self.cameras.first(),
            Some(n) => Some(
                self.cameras
                    .iter()
                    .find(|c| c.names.iter().any(|m| m == n))
                    .ok_or_else(|| {
                        let known: Vec<String> =
                            self.cameras.iter().map(|c| c.label.clone()).collect();
                        fail(format!(
                            "no camera or camera node is named {n:?}; the cameras: {}",
                            if known.is_empty() {
                                "none".to_owned()
                            } else {
                                known.join(", ")
                            }
                        ))
                    })?,
            ),
        };
        match chosen {
            None => Ok(None),
            Some(c) => c
                .camera
                .clone()
                .map(Some)
                .map_err(|why| fail(format!("{}: {why}", c.label))),
        }
    }
}

/// Loads a glTF or `.glb` file; buffers and images it names by relative URI are read
/// relative to its directory.
///
/// Errors: [`Error::Read`] when the file cannot be read, [`Error::Mesh`] naming the file
/// and the glTF object for a malformed file, a missing buffer or image, a bad accessor,
/// a non-finite position, an unsupported primitive mode, camera or extension.
pub fn load_gltf(path: &Path) -> Result<LoadedGltf> {
    load_gltf_within(path, &Cell::new(u64::MAX))
}

/// [`load_gltf`], with the bytes its textures may take (as [`mesh::load_obj_within`]).
pub fn load_gltf_within(path: &Path, texture_bytes: &Cell<u64>) -> Result<LoadedGltf> {
    let bytes = read_bytes(path)?;
    let dir = path.parent().unwrap_or(Path::new(""));
    let inputs = RefCell::new(vec![path.to_path_buf()]);
    let read = |uri_path: &str| -> std::result::Result<Vec<u8>, String> {
        let p = dir.join(uri_path);
        inputs.borrow_mut().push(p.clone());
        read_bytes(&p).map_err(|e| match e {
            Error::Read { path, source } => format!("cannot read {}: {source}", path.display()),
            other => other.to_string(),
        })
    };
    let mut loaded = load_gltf_slice(&path.display().to_string(), &bytes, &read, texture_bytes)?;
    loaded.mesh.inputs = inputs.into_inner();
    Ok(loaded)
}

/// Loads a glTF or `.glb` file held in memory. `name` names it in messages; `read` is
/// given each relative URI (percent-decoded) of a buffer or image and returns its bytes or
/// why it cannot be read. [`LoadedMesh::inputs`] is left empty.
///
/// Errors: as [`load_gltf`].
pub fn load_gltf_slice(
    name: &str,
    bytes: &[u8],
    read: &dyn Fn(&str) -> std::result::Result<Vec<u8>, String>,
    texture_bytes: &Cell<u64>,
) -> Result<LoadedGltf> {
    let fail = |message: String| Error::Mesh {
        file: name.to_owned(),
        line: None,
        message,
    };
    // The crate's reader is not known to panic on validated input; a panic would still be
    // an error, not a crash.
    let loaded = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        Loader {
            name,
            read,
            texture_bytes,
            fail: &fail,
        }
        .load(bytes)
    }));
    match loaded {
        Ok(result) => result,
        Err(_) => Err(fail("the glTF reader failed (panicked)".to_owned())),
    }
}

/// Reads a binary file of at most [`MAX_GLTF_FILE_BYTES`]; errors as [`mesh::read_text`].
fn read_bytes(path: &Path) -> Result<Vec<u8>> {
    use std::io::Read;
    let invalid = |message: String| {
        Error::read(
            path,
            std::io::Error::new(std::io::ErrorKind::InvalidData, message),
        )
    };
    if path.is_dir() {
        return Err(invalid("is a directory, not a file".to_owned()));
    }
    let file = std::fs::File::open(path).map_err(|e| Error::read(path, e))?;
    let mut bytes = Vec::new();
    file.take(MAX_GLTF_FILE_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| Error::read(path, e))?;
    if bytes.len() as u64 > MAX_GLTF_FILE_BYTES {
        return Err(invalid(format!(
            "is larger than the {MAX_GLTF_FILE_BYTES} bytes accepted for a glTF file or \
             buffer (or an endless stream)"
        )));
    }
    Ok(bytes)
}

/// `name` or `index` of a glTF object for messages: `mesh 2 "chair"`.
fn object(kind: &str, index: usize, name: Option<&str>) -> String {
    match name {
        Some(n) => format!("{kind} {index} {n:?}"),
        None => format!("{kind} {index}"),
    }
}

/// A URI's percent-encoding decoded (`%20` to a space); `None` when malformed.
fn percent_decode(uri: &str) -> Option<String> {
    let bytes = uri.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' {
            let hex = uri.get(i + 1..i + 3)?;
            out.push(u8::from_str_radix(hex, 16).ok()?);
            i += 3;
        } else {
            out.push(bytes[i]);
            i += 1;
        }
    }
    String::from_utf8(out).ok()
}

/// The glTF file being loaded.
struct Loader<'a> {
    name: &'a str,
    read: &'a dyn Fn(&str) -> std::result::Result<Vec<u8>, String>,
    texture_bytes: &'a Cell<u64>,
    fail: &'a dyn Fn(String) -> Error,
}

/// A node reached in the traversal, with its world transform.
struct Placed<'d> {
    node: gltf::Node<'d>,
    world: Mat4,
}

impl Loader<'_> {
    fn load(&self, bytes: &[u8]) -> Result<LoadedGltf> {
        let fail = self.fail;
        if bytes.is_empty() {
            return Err(fail("the file is empty (0 bytes)".to_owned()));
        }
        let gltf = gltf::Gltf::from_slice_without_validation(bytes).map_err(|e| {
            fail(match e {
                gltf::Error::Binary(b) => format!("invalid or truncated .glb: {b}"),
                gltf::Error::Deserialize(d) => format!("invalid glTF JSON: {d}"),
                other => format!("invalid glTF: {other}"),
            })
        })?;
        validate(gltf.document.as_json()).map_err(|m| fail(format!("invalid glTF: {m}")))?;
        let doc = &gltf.document;
        let mut warnings = Vec::new();
        let ignored: Vec<&str> = doc
            .extensions_used()
            .filter(|e| *e != "KHR_lights_punctual")
            .collect();
        if !ignored.is_empty() {
            warnings.push(format!(
                "{}: extensionsUsed: ignored: {}",
                self.name,
                ignored.join(", ")
            ));
        }

        let buffers = self.buffers(doc, gltf.blob.as_deref())?;
        let scene = doc
            .default_scene()
            .or_else(|| doc.scenes().next())
            .ok_or_else(|| fail("the file has no scene (`scenes` is empty)".to_owned()))?;
        let placed = self.traverse(doc, scene)?;

        let (materials, maps, material_warnings) = self.materials(doc, &buffers)?;
        warnings.extend(material_warnings);
        let mut out = LoadedMesh {
            materials,
            ..Default::default()
        };
        let textured = maps.iter().any(Option::is_some);
        if textured {
            out.textures = Textures {
                maps,
                texcoords: Vec::new(),
            };
        }
        let mut default_material = None;
        for p in &placed {
            let Some(m) = p.node.mesh() else {
                continue;
            };
            if p.node.skin().is_some() {
                warnings.push(format!(
                    "{}: {}: its skin is ignored (the static mesh is used)",
                    self.name,
                    object("node", p.node.index(), p.node.name())
                ));
            }
            self.mesh(
                &m,
                p.world,
                &buffers,
                &mut out,
                &mut default_material,
                &mut warnings,
            )?;
        }

        let mut cameras = Vec::new();
        for p in &placed {
            if let Some(c) = p.node.camera() {
                cameras.push(GltfCamera {
                    label: format!(
                        "{} (on {})",
                        object("camera", c.index(), c.name()),
                        object("node", p.node.index(), p.node.name())
                    ),
                    names: c
                        .name()
                        .into_iter()
                        .chain(p.node.name())
                        .map(str::to_owned)
                        .collect(),
                    camera: self.camera(&c, p.world),
                });
            }
        }
        for p in &placed {
            if let Some(l) = p.node.light() {
                let (light, warning) = self.light(&l, &p.node, p.world)?;
                out.lights.push(light);
                warnings.extend(warning);
            }
        }
        out.warnings = warnings;
        Ok(LoadedGltf {
            source: self.name.to_owned(),
            mesh: out,
            cameras,
        })
    }

    /// Every buffer's bytes: the `.glb` binary chunk, a `data:` URI or a file.
    fn buffers(&self, doc: &gltf::Document, blob: Option<&[u8]>) -> Result<Vec<Vec<u8>>> {
        let fail = self.fail;
        let mut out = Vec::new();
        for b in doc.buffers() {
            let what = object("buffer", b.index(), b.name());
            let data = match b.source() {
                gltf::buffer::Source::Bin => blob
                    .ok_or_else(|| {
                        fail(format!(
                            "{what} refers to the .glb binary chunk, but the file has none"
                        ))
                    })?
                    .to_vec(),
                gltf::buffer::Source::Uri(uri) => self
                    .uri(uri)
                    .map_err(|why| fail(format!("{what}: uri {}: {why}", short(uri))))?,
            };
            if data.len() < b.length() {
                return Err(fail(format!(
                    "{what}: holds {} bytes, fewer than its byteLength {} (truncated?)",
                    data.len(),
                    b.length()
                )));
            }
            out.push(data);
        }
        Ok(out)
    }

    /// The bytes a URI names: a base64 `data:` URI, or a file relative to the glTF file.
    fn uri(&self, uri: &str) -> std::result::Result<Vec<u8>, String> {
        if let Some(rest) = uri.strip_prefix("data:") {
            let (_, data) = rest
                .split_once(";base64,")
                .ok_or("a data: URI must be base64 (`data:...;base64,...`)")?;
            return base64::engine::general_purpose::STANDARD
                .decode(data)
                .map_err(|e| format!("invalid base64: {e}"));
        }
        let scheme = uri.split_once(':').map(|(s, _)| s);
        if scheme.is_some_and(|s| {
            !s.is_empty()
                && s.chars()
                    .all(|c| c.is_ascii_alphanumeric() || "+-.".contains(c))
        }) {
            return Err("only data: URIs and relative file names are supported".to_owned());
        }
        let path = percent_decode(uri).ok_or("malformed percent-encoding")?;
        (self.read)(&path)
    }

    /// The nodes of `scene`, depth first, with their world transforms.
    fn traverse<'d>(
        &self,
        doc: &'d gltf::Document,
        scene: gltf::Scene<'d>,
    ) -> Result<Vec<Placed<'d>>> {
        let limit = doc.nodes().len();
        let mut out = Vec::new();
        let mut stack: Vec<(gltf::Node<'d>, Mat4, usize)> = scene
            .nodes()
            .map(|n| (n, Mat4::IDENTITY, 0))
            .collect::<Vec<_>>();
        stack.reverse();
        while let Some((node, parent, depth)) = stack.pop() {
            if depth > limit || out.len() > limit * limit.max(1) {
                return Err((self.fail)(format!(
                    "{}: the node hierarchy has a cycle",
                    object("node", node.index(), node.name())
                )));
            }
            let local = Mat4::from_cols_array_2d(&node.transform().matrix());
            if !local.is_finite() {
                return Err((self.fail)(format!(
                    "{}: its transform is not finite",
                    object("node", node.index(), node.name())
                )));
            }
            let world = if parent == Mat4::IDENTITY {
                local
            } else if local == Mat4::IDENTITY {
                parent
            } else {
                parent * local
            };
            let children: Vec<_> = node.children().collect();
            for c in children.into_iter().rev() {
                stack.push((c, world, depth + 1));
            }
            out.push(Placed { node, world });
        }
        Ok(out)
    }

    /// The materials in file order with their textures, then the warnings listing what
    /// each ignores.
    #[allow(clippy::type_complexity)]
    fn materials(
        &self,
        doc: &gltf::Document,
        buffers: &[Vec<u8>],
    ) -> Result<(Vec<Material>, Vec<Option<Arc<Texture>>>, Vec<String>)> {
        let fail = self.fail;
        let mut materials = Vec::new();
        let mut maps = Vec::new();
        let mut warnings = Vec::new();
        let mut images: HashMap<usize, Arc<Texture>> = HashMap::new();
        for m in doc.materials() {
            let index = m.index().unwrap_or(materials.len());
            let what = object("material", index, m.name());
            let pbr = m.pbr_metallic_roughness();
            let [r, g, b, a] = pbr.base_color_factor();
            let albedo = Vec3::new(r, g, b);
            if !albedo.is_finite() || albedo.min_element() < 0.0 || albedo.max_element() > 1.0 {
                return Err(fail(format!(
                    "{what}: baseColorFactor {albedo} must lie in [0, 1]"
                )));
            }
            let mut ignored = Vec::new();
            if a != 1.0 {
                ignored.push(format!("baseColorFactor alpha {a}"));
            }
            let map = match pbr.base_color_texture() {
                None => None,
                Some(info) => {
                    if info.tex_coord() != 0 {
                        return Err(fail(format!(
                            "{what}: baseColorTexture uses TEXCOORD_{}; only TEXCOORD_0 is \
                             supported",
                            info.tex_coord()
                        )));
                    }
                    if info
                        .extensions()
                        .is_some_and(|e| e.contains_key("KHR_texture_transform"))
                    {
                        return Err(fail(format!(
                            "{what}: baseColorTexture has KHR_texture_transform, which is not \
                             supported (the albedo would be read at the wrong place)"
                        )));
                    }
                    let texture = info.texture();
                    let sampler = texture.sampler();
                    let repeat = gltf::texture::WrappingMode::Repeat;
                    if sampler.wrap_s() != repeat || sampler.wrap_t() != repeat {
                        ignored.push(format!(
                            "sampler wrapS {:?} / wrapT {:?} (read as REPEAT)",
                            sampler.wrap_s(),
                            sampler.wrap_t()
                        ));
                    }
                    let image = texture.source();
                    let t = match images.get(&image.index()) {
                        Some(t) => t.clone(),
                        None => {
                            let t = Arc::new(self.image(&image, buffers).map_err(|why| {
                                fail(format!(
                                    "{what}: baseColorTexture: {}: {why}",
                                    object("image", image.index(), image.name())
                                ))
                            })?);
                            images.insert(image.index(), t.clone());
                            t
                        }
                    };
                    Some(t)
                }
            };
            if pbr.metallic_factor() != 0.0 {
                ignored.push(format!("metallicFactor {}", pbr.metallic_factor()));
            }
            if pbr.metallic_roughness_texture().is_some() {
                ignored.push("metallicRoughnessTexture".to_owned());
            }
            if m.normal_texture().is_some() {
                ignored.push("normalTexture".to_owned());
            }
            if m.occlusion_texture().is_some() {
                ignored.push("occlusionTexture".to_owned());
            }
            if m.emissive_factor() != [0.0; 3] {
                ignored.push(format!("emissiveFactor {:?}", m.emissive_factor()));
            }
            if m.emissive_texture().is_some() {
                ignored.push("emissiveTexture".to_owned());
            }
            if m.alpha_mode() != gltf::material::AlphaMode::Opaque {
                ignored.push(format!("alphaMode {:?}", m.alpha_mode()));
            }
            if let Some(e) = m.extensions() {
                ignored.extend(e.keys().cloned());
            }
            if !ignored.is_empty() {
                warnings.push(format!(
                    "{}: {what}: ignored (surfaces are Lambertian with albedo \
                     baseColorFactor x baseColorTexture): {}",
                    self.name,
                    ignored.join(", ")
                ));
            }
            materials.push(Material {
                name: m
                    .name()
                    .map_or_else(|| format!("material[{index}]"), str::to_owned),
                albedo,
            });
            maps.push(map);
        }
        Ok((materials, maps, warnings))
    }

    /// An image decoded: from a buffer view or a URI.
    fn image(
        &self,
        image: &gltf::image::Image<'_>,
        buffers: &[Vec<u8>],
    ) -> std::result::Result<Texture, String> {
        let bytes = match image.source() {
            gltf::image::Source::View { view, .. } => {
                let data = &buffers[view.buffer().index()];
                let end = view.offset().saturating_add(view.length());
                data.get(view.offset()..end)
                    .ok_or_else(|| {
                        format!(
                            "buffer view {} lies outside its buffer ({} bytes)",
                            view.index(),
                            data.len()
                        )
                    })?
                    .to_vec()
            }
            gltf::image::Source::Uri { uri, .. } => self
                .uri(uri)
                .map_err(|why| format!("uri {}: {why}", short(uri)))?,
        };
        let texture = Texture::decode_within(&bytes, self.texture_bytes.get())?;
        let kept =
            u64::from(texture.width()) * u64::from(texture.height()) * TEXTURE_BYTES_PER_TEXEL;
        self.texture_bytes
            .set(self.texture_bytes.get().saturating_sub(kept));
        Ok(texture)
    }

    /// Appends the triangles of `m`'s primitives placed by `world`.
    fn mesh(
        &self,
        m: &gltf::Mesh<'_>,
        world: Mat4,
        buffers: &[Vec<u8>],
        out: &mut LoadedMesh,
        default_material: &mut Option<u32>,
        warnings: &mut Vec<String>,
    ) -> Result<()> {
        let fail = self.fail;
        let normal_matrix = Mat3::from_mat4(world).inverse().transpose();
        for prim in m.primitives() {
            let what = format!(
                "{}, primitive {}",
                object("mesh", m.index(), m.name()),
                prim.index()
            );
            if prim.mode() != Mode::Triangles {
                return Err(fail(format!(
                    "{what}: mode {:?} ({}) is not supported; only TRIANGLES (4)",
                    prim.mode(),
                    prim.mode().as_gl_enum()
                )));
            }
            if prim.morph_targets().next().is_some() {
                warnings.push(format!(
                    "{}: {what}: its morph targets are ignored (the base mesh is used)",
                    self.name
                ));
            }
            let material = match prim.material().index() {
                Some(i) => u32::try_from(i).map_err(|_| fail(format!("{what}: material index")))?,
                None => match *default_material {
                    Some(k) => k,
                    None => {
                        let k = u32::try_from(out.materials.len())
                            .map_err(|_| fail("too many materials".to_owned()))?;
                        out.materials.push(Material {
                            name: DEFAULT_GLTF_MATERIAL.to_owned(),
                            albedo: Vec3::ONE,
                        });
                        if !out.textures.maps.is_empty() {
                            out.textures.maps.push(None);
                        }
                        *default_material = Some(k);
                        k
                    }
                },
            };
            let textured = out.textures.map(material).is_some();

            let positions_accessor = prim
                .get(&gltf::Semantic::Positions)
                .ok_or_else(|| fail(format!("{what}: has no POSITION attribute")))?;
            self.check_accessor(
                &what,
                "POSITION",
                &positions_accessor,
                buffers,
                &[DataType::F32],
                Dimensions::Vec3,
            )?;
            let count = positions_accessor.count();
            let normals_accessor = prim.get(&gltf::Semantic::Normals);
            if let Some(a) = &normals_accessor {
                self.check_accessor(
                    &what,
                    "NORMAL",
                    a,
                    buffers,
                    &[DataType::F32],
                    Dimensions::Vec3,
                )?;
                if a.count() != count {
                    return Err(fail(format!(
                        "{what}: NORMAL accessor {} has {} elements, POSITION has {count}",
                        a.index(),
                        a.count()
                    )));
                }
            }
            let uv_accessor = prim.get(&gltf::Semantic::TexCoords(0));
            if textured {
                let a = uv_accessor.as_ref().ok_or_else(|| {
                    fail(format!(
                        "{what}: its material has a baseColorTexture but the primitive has no \
                         TEXCOORD_0"
                    ))
                })?;
                self.check_accessor(
                    &what,
                    "TEXCOORD_0",
                    a,
                    buffers,
                    &[DataType::F32, DataType::U8, DataType::U16],
                    Dimensions::Vec2,
                )?;
                if a.count() != count {
                    return Err(fail(format!(
                        "{what}: TEXCOORD_0 accessor {} has {} elements, POSITION has {count}",
                        a.index(),
                        a.count()
                    )));
                }
            }
            if let Some(a) = prim.indices() {
                self.check_accessor(
                    &what,
                    "indices",
                    &a,
                    buffers,
                    &[DataType::U8, DataType::U16, DataType::U32],
                    Dimensions::Scalar,
                )?;
            }

            let reader = prim.reader(|b| buffers.get(b.index()).map(Vec::as_slice));
            let internal = |attr: &str| fail(format!("{what}: cannot read {attr}"));
            let positions: Vec<Vec3> = reader
                .read_positions()
                .ok_or_else(|| internal("POSITION"))?
                .map(Vec3::from_array)
                .collect();
            if let Some(k) = positions.iter().position(|p| !p.is_finite()) {
                return Err(fail(format!(
                    "{what}: POSITION accessor {}: vertex {k} is not finite ({})",
                    positions_accessor.index(),
                    positions[k]
                )));
            }
            let normals: Option<Vec<Vec3>> = match reader.read_normals() {
                Some(n) => {
                    let n: Vec<Vec3> = n.map(Vec3::from_array).collect();
                    if let Some(k) = n.iter().position(|v| !v.is_finite()) {
                        return Err(fail(format!(
                            "{what}: NORMAL accessor {}: normal {k} is not finite ({})",
                            normals_accessor.as_ref().map_or(0, |a| a.index()),
                            n[k]
                        )));
                    }
                    Some(n)
                }
                None => None,
            };
            let uvs: Option<Vec<Vec2>> = if textured {
                let t: Vec<Vec2> = reader
                    .read_tex_coords(0)
                    .ok_or_else(|| internal("TEXCOORD_0"))?
                    .into_f32()
                    .map(|[u, v]| Vec2::new(u, 1.0 - v))
                    .collect();
                if let Some(k) = t.iter().position(|v| !v.is_finite()) {
                    return Err(fail(format!(
                        "{what}: TEXCOORD_0: coordinate {k} is not finite"
                    )));
                }
                Some(t)
            } else {
                None
            };
            let indices: Vec<u32> = match reader.read_indices() {
                Some(i) => i.into_u32().collect(),
                None => (0..u32::try_from(count).map_err(|_| internal("POSITION"))?).collect(),
            };
            if !indices.len().is_multiple_of(3) {
                return Err(fail(format!(
                    "{what}: {} {} do not make whole triangles (not a multiple of 3)",
                    indices.len(),
                    if prim.indices().is_some() {
                        "indices"
                    } else {
                        "vertices"
                    }
                )));
            }
            if let Some(k) = indices.iter().position(|&i| i as usize >= count) {
                return Err(fail(format!(
                    "{what}: indices accessor {}: index {k} is {}, beyond the {count} vertices",
                    prim.indices().map_or(0, |a| a.index()),
                    indices[k]
                )));
            }

            let identity = world == Mat4::IDENTITY;
            let place = |p: Vec3| {
                if identity {
                    p
                } else {
                    world.transform_point3(p)
                }
            };
            let turn = |n: Vec3| {
                if identity { n } else { normal_matrix * n }
            };
            for face in indices.chunks_exact(3) {
                let idx = [face[0] as usize, face[1] as usize, face[2] as usize];
                let p = idx.map(|i| place(positions[i]));
                let Some(ng) = mesh::face_normal(p) else {
                    out.skipped += 1;
                    continue;
                };
                let mut n = [ng; 3];
                if let Some(normals) = &normals {
                    for (n, &i) in n.iter_mut().zip(&idx) {
                        let v = turn(normals[i]).normalize_or_zero();
                        if v != Vec3::ZERO && v.is_finite() {
                            *n = if v.dot(ng) < 0.0 { -v } else { v };
                        }
                    }
                }
                out.triangles.push(Triangle {
                    positions: p,
                    normals: n,
                    material,
                });
                if !out.textures.maps.is_empty() {
                    let uv = match &uvs {
                        Some(t) => idx.map(|i| t[i]),
                        None => [Vec2::ZERO; 3],
                    };
                    out.textures.texcoords.push(uv);
                }
            }
        }
        Ok(())
    }

    /// Checks that accessor `a` (the `attr` of `what`) has one of `types`, `dims`, a buffer
    /// view, no sparse part, and lies inside its view and buffer.
    fn check_accessor(
        &self,
        what: &str,
        attr: &str,
        a: &gltf::Accessor<'_>,
        buffers: &[Vec<u8>],
        types: &[DataType],
        dims: Dimensions,
    ) -> Result<()> {
        let bad =
            |why: String| (self.fail)(format!("{what}: {attr} accessor {}: {why}", a.index()));
        if a.dimensions() != dims || !types.contains(&a.data_type()) {
            return Err(bad(format!(
                "is {:?} of {:?}; expected {dims:?} of {}",
                a.dimensions(),
                a.data_type(),
                types
                    .iter()
                    .map(|t| format!("{t:?}"))
                    .collect::<Vec<_>>()
                    .join(" or ")
            )));
        }
        if a.sparse().is_some() {
            return Err(bad("sparse accessors are not supported".to_owned()));
        }
        let view = a
            .view()
            .ok_or_else(|| bad("has no bufferView".to_owned()))?;
        let data = &buffers[view.buffer().index()];
        let view_end = view.offset().checked_add(view.length());
        if view_end.is_none_or(|e| e > data.len()) {
            return Err(bad(format!(
                "buffer view {} (offset {}, length {}) lies outside buffer {} ({} bytes)",
                view.index(),
                view.offset(),
                view.length(),
                view.buffer().index(),
                data.len()
            )));
        }
        if a.count() == 0 {
            return Ok(());
        }
        let stride = view.stride().unwrap_or(a.size());
        let end = (a.count() - 1)
            .checked_mul(stride)
            .and_then(|x| x.checked_add(a.offset()))
            .and_then(|x| x.checked_add(a.size()));
        if end.is_none_or(|e| e > view.length()) {
            return Err(bad(format!(
                "{} elements of {} bytes (stride {stride}, offset {}) do not fit in buffer \
                 view {} ({} bytes)",
                a.count(),
                a.size(),
                a.offset(),
                view.index(),
                view.length()
            )));
        }
        Ok(())
    }

    /// The camera `c` placed by `world`, or why it cannot be used.
    fn camera(&self, c: &gltf::Camera<'_>, world: Mat4) -> std::result::Result<Camera, String> {
        let gltf::camera::Projection::Perspective(p) = c.projection() else {
            return Err(
                "orthographic cameras are not supported; use a perspective camera".to_owned(),
            );
        };
        let eye = world.transform_point3(Vec3::ZERO);
        let forward = world.transform_vector3(Vec3::NEG_Z).normalize_or_zero();
        let up = world.transform_vector3(Vec3::Y).normalize_or_zero();
        let width = Camera::DEFAULT_WIDTH;
        let height = match p.aspect_ratio() {
            Some(a) if a.is_finite() && a > 0.0 => (f64::from(width) / f64::from(a))
                .round()
                .clamp(1.0, f64::from(u32::MAX))
                as u32,
            Some(a) => return Err(format!("aspectRatio {a} must be positive")),
            None => Camera::DEFAULT_HEIGHT,
        };
        let camera = Camera {
            eye,
            target: eye + forward,
            up,
            fov_y_degrees: p.yfov().to_degrees(),
            width,
            height,
        };
        camera.validate().map_err(|e| match e {
            Error::Parameter { field, message } => format!("{field}: {message}"),
            other => other.to_string(),
        })?;
        Ok(camera)
    }

    /// The light of a node placed by `world`, in photometric units, and a warning for its
    /// `range`.
    fn light(
        &self,
        l: &gltf::khr_lights_punctual::Light<'_>,
        node: &gltf::Node<'_>,
        world: Mat4,
    ) -> Result<(PunctualLight, Option<String>)> {
        use gltf::khr_lights_punctual::Kind;
        let origin = format!(
            "{}: KHR_lights_punctual {} (on {})",
            self.name,
            object("light", l.index(), l.name()),
            object("node", node.index(), node.name())
        );
        let fail = |m: String| Error::Mesh {
            file: self.name.to_owned(),
            line: None,
            message: format!(
                "KHR_lights_punctual {} (on {}): {m}",
                object("light", l.index(), l.name()),
                object("node", node.index(), node.name())
            ),
        };
        let value = Vec3::from_array(l.color()) * l.intensity();
        if !value.is_finite() || value.min_element() < 0.0 {
            return Err(fail(format!(
                "color {:?} x intensity {} must be finite and non-negative",
                l.color(),
                l.intensity()
            )));
        }
        let position = world.transform_point3(Vec3::ZERO);
        let axis = world.transform_vector3(Vec3::NEG_Z).normalize_or_zero();
        if axis == Vec3::ZERO && !matches!(l.kind(), Kind::Point) {
            return Err(fail(
                "its node's transform collapses the -Z axis".to_owned(),
            ));
        }
        let photometric = match l.kind() {
            Kind::Point => Light::Point(PointLight {
                position,
                intensity: value,
            }),
            Kind::Directional => Light::Directional(DirectionalLight {
                direction: axis,
                irradiance: value,
                region: None,
            }),
            Kind::Spot {
                inner_cone_angle,
                outer_cone_angle,
            } => {
                let max = MAX_SPOT_CUTOFF_DEGREES.to_radians();
                if !(outer_cone_angle > 0.0 && outer_cone_angle <= max) {
                    return Err(fail(format!(
                        "outerConeAngle {outer_cone_angle} rad ({} degrees) must lie in (0, \
                         {MAX_SPOT_CUTOFF_DEGREES} degrees]: the spot's map covers its cone with \
                         a planar projection",
                        outer_cone_angle.to_degrees()
                    )));
                }
                if !(inner_cone_angle >= 0.0 && inner_cone_angle <= outer_cone_angle) {
                    return Err(fail(format!(
                        "innerConeAngle {inner_cone_angle} rad must lie in [0, outerConeAngle \
                         = {outer_cone_angle}]"
                    )));
                }
                Light::Spot(SpotLight {
                    position,
                    direction: axis,
                    intensity: value,
                    beam_angle: inner_cone_angle,
                    cutoff_angle: outer_cone_angle,
                    falloff: SpotFalloff::Gltf,
                })
            }
        };
        let warning = l.range().map(|r| {
            format!(
                "{origin}: range {r} m is ignored: the light keeps its inverse-square falloff \
                 to any distance (a range window is not physical light)"
            )
        });
        Ok((
            PunctualLight {
                origin,
                photometric,
            },
            warning,
        ))
    }
}

/// The `gltf` crate's validation of the document (references in range, required fields,
/// `extensionsRequired`), after the check it lacks: its validation of a primitive indexes
/// the accessors by the `POSITION` attribute unchecked (and panics on a bad index), so
/// every attribute's accessor index is checked first. The error lists what is wrong,
/// by JSON path.
fn validate(root: &gltf::json::Root) -> std::result::Result<(), String> {
    use gltf::json::validation::Validate;
    for (m, mesh) in root.meshes.iter().enumerate() {
        for (p, prim) in mesh.primitives.iter().enumerate() {
            for (semantic, index) in &prim.attributes {
                if index.value() >= root.accessors.len() {
                    let name = semantic.to_string();
                    return Err(format!(
                        "meshes[{m}].primitives[{p}].attributes[\"{name}\"]: accessor {} does \
                         not exist (the file has {} accessors)",
                        index.value(),
                        root.accessors.len()
                    ));
                }
            }
        }
    }
    let mut errors = Vec::new();
    root.validate(root, gltf::json::Path::new, &mut |path, error| {
        errors.push(format!("{}: {error}", path()));
    });
    if errors.is_empty() {
        Ok(())
    } else {
        Err(errors.join("; "))
    }
}

/// A URI for messages: `data:` URIs cut short.
fn short(uri: &str) -> String {
    if uri.len() > 60 {
        format!("{:?}...", uri.chars().take(40).collect::<String>())
    } else {
        format!("{uri:?}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percent_decoding() {
        assert_eq!(percent_decode("a%20b.bin").as_deref(), Some("a b.bin"));
        assert_eq!(percent_decode("plain.bin").as_deref(), Some("plain.bin"));
        assert_eq!(percent_decode("bad%2"), None);
        assert_eq!(percent_decode("bad%zz"), None);
    }

    #[test]
    fn gltf_paths() {
        assert!(is_gltf_path(Path::new("a/b.GLB")));
        assert!(is_gltf_path(Path::new("x.gltf")));
        assert!(!is_gltf_path(Path::new("x.obj")));
        assert!(!is_gltf_path(Path::new("gltf")));
    }
}
