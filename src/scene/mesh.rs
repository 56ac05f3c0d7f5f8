//! Wavefront OBJ and MTL files, loaded into a triangle soup with diffuse materials.
//!
//! Geometry is taken as written: world space, metres, no transform. Polygons are fanned
//! into triangles (by [`tobj`], with `triangulate` and `single_index`).
//!
//! # What is read
//!
//! OBJ statements:
//!
//! | statement | meaning | rules |
//! | --- | --- | --- |
//! | `v x y z [w]` / `v x y z r g b` | a vertex position, metres | 3 finite numbers; an optional 4th is the homogeneous `w` (finite, non-zero; `x, y, z` are divided by it); 6 numbers are a position and a vertex colour (the colour is ignored) |
//! | `vn x y z` | a vertex normal | exactly 3 finite numbers |
//! | `vt u [v [w]]` | a texture coordinate (OBJ's `v` runs upward; see [`crate::scene::texture`]) | 1 to 3 finite numbers; a missing `v` is 0, `w` is ignored |
//! | `f a b c ...` | a polygon | at least 3 vertex references `v`, `v/vt`, `v//vn` or `v/vt/vn`; every index a non-zero integer referring to an element defined *above* the line (negative indices count back from the last one, `-1` being the last); the vertices of one face either all have a normal or none has, and either all have a texture coordinate or none has; a face whose material has a texture must have texture coordinates |
//! | `mtllib file` | a material library, relative to the OBJ file's directory | the rest of the line is one file name (it may contain spaces); the file must exist |
//! | `usemtl name` | the material of the faces that follow | the material must be defined in a library named by an earlier `mtllib` |
//!
//! Everything else (`o`, `g`, `s`, `l`, `p`, comments, ...) is ignored, as is anything
//! after a `#` that starts a word. Line continuations (`\` at the end of a line) are not
//! supported and are an error.
//!
//! MTL statements:
//!
//! | statement | meaning | rules |
//! | --- | --- | --- |
//! | `newmtl name` | starts a material | a non-empty name, unique across the libraries of one OBJ file |
//! | `Kd r g b` | the diffuse albedo `rho`, linear RGB | exactly 3 finite numbers, each in [0, 1] |
//! | `Ka`, `Ks`, `Ke` | ambient, specular, emitted colour | exactly 3 finite numbers; checked, then ignored (surfaces are Lambertian) |
//! | `map_Kd file` | a diffuse texture, PNG or JPEG, relative to the MTL file's directory | after a `newmtl`, at most one per material; the rest of the line is one file name (it may contain spaces); options (`-o`, `-s`, `-clamp`, `-mm`, `-bm`, any word starting with `-`) are refused, as they would change the albedo; the file must load ([`Texture::load`]: a missing, unreadable, empty, corrupt or non-image file is an error naming the MTL line, the material and the path) |
//!
//! Everything else (`Ns`, `illum`, the other `map_*`, ...) is ignored. A material without
//! `Kd` has albedo [`DEFAULT_ALBEDO`], or 1 when it has a `map_Kd`: the albedo of a
//! textured material is `Kd` times the texture (as the MTL format defines it), decoded from
//! sRGB to linear at load ([`crate::scene::texture`]). A texture named by several materials
//! of one library is loaded once and shared.
//!
//! Every malformed line is an [`Error::Mesh`] naming the file and the 1-based line, checked
//! before the text reaches [`tobj`] (which panics on some malformed input; a panic there
//! would still be caught and turned into an error).
//!
//! # What is produced
//!
//! * Faces without a material (no `usemtl` before them) get the material
//!   [`DEFAULT_MATERIAL_NAME`] with albedo [`DEFAULT_ALBEDO`], added to the materials only
//!   when some face uses it.
//! * Shading normals are the OBJ's vertex normals, normalised and turned to the side of
//!   the geometric normal (counter-clockwise winding) where they point away from it; a zero
//!   or non-finite vertex normal is replaced by the geometric normal. A face without vertex
//!   normals has the geometric normal at all three vertices, whatever the other faces of
//!   its group have (the text given to tobj refers such faces to a zero normal, so that a
//!   group mixing faces with and without normals keeps the others' normals).
//! * Degenerate triangles (a non-finite vertex, or `|cross| <= 1e-12 * l^2` with `l` the
//!   longest edge) are skipped and counted in [`LoadedMesh::skipped`].
//! * When some material has a texture, every triangle gets its three texture coordinates
//!   in [`LoadedMesh::textures`] (zero for triangles of untextured materials); otherwise
//!   none is stored.

use std::collections::HashMap;
use std::io::Cursor;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use glam::{Vec2, Vec3};

use crate::error::{Error, Result};
use crate::scene::{Material, PunctualLight, Texture, Textures, Triangle};

/// The name of the material given to faces that have none.
pub const DEFAULT_MATERIAL_NAME: &str = "default";

/// The albedo (every channel) of the [`DEFAULT_MATERIAL_NAME`] material, and of MTL
/// materials without `Kd`.
pub const DEFAULT_ALBEDO: f32 = 0.5;

/// A triangle is degenerate when `|cross| <= DEGENERATE_RELATIVE_AREA * l^2`, `l` being its
/// longest edge.
pub const DEGENERATE_RELATIVE_AREA: f32 = 1e-12;

/// The triangles and materials of one OBJ file (or glTF file, [`crate::scene::gltf`]).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LoadedMesh {
    /// The non-degenerate triangles, in file order; [`Triangle::material`] indexes
    /// [`LoadedMesh::materials`].
    pub triangles: Vec<Triangle>,
    /// The materials of the file's libraries in `mtllib` order, then
    /// [`DEFAULT_MATERIAL_NAME`] if some face has no material.
    pub materials: Vec<Material>,
    /// The materials' textures and the triangles' texture coordinates, indexed like
    /// [`LoadedMesh::materials`] and [`LoadedMesh::triangles`] (empty when no material has
    /// a texture).
    pub textures: Textures,
    /// How many degenerate triangles were skipped.
    pub skipped: usize,
    /// The files read for it, as opened: the OBJ file, its material libraries and their
    /// textures ([`load_obj`]); empty for a mesh held in memory. A run refuses to write
    /// an output over any of them ([`crate::image::atomic::OutputGuard`]).
    pub inputs: Vec<PathBuf>,
    /// The lights the file defines, in photometric units (a glTF file's
    /// `KHR_lights_punctual` lights, [`crate::scene::gltf`]; OBJ files have none).
    pub lights: Vec<PunctualLight>,
    /// What the loader read but ignored, one line each, for the program to print (a glTF
    /// material's metallic-roughness terms, ...); empty for OBJ files.
    pub warnings: Vec<String>,
}

impl LoadedMesh {
    /// Appends `other`, offsetting its material indices.
    ///
    /// Fails when the total number of materials no longer fits a `u32`.
    pub fn append(&mut self, other: LoadedMesh) -> Result<()> {
        let offset = u32::try_from(self.materials.len()).map_err(|_| Error::Mesh {
            file: "<scene>".to_owned(),
            line: None,
            message: "too many materials".to_owned(),
        })?;
        // Texture coordinates: one per triangle as soon as either part has a texture.
        let textured = !self.textures.texcoords.is_empty() || !other.textures.texcoords.is_empty();
        if textured {
            let pad = |t: &mut Vec<[Vec2; 3]>, n: usize| t.resize(n, [Vec2::ZERO; 3]);
            pad(&mut self.textures.texcoords, self.triangles.len());
            let mut theirs = other.textures.texcoords;
            pad(&mut theirs, other.triangles.len());
            self.textures.texcoords.extend(theirs);
        }
        if !other.textures.maps.is_empty() {
            self.textures.maps.resize(self.materials.len(), None);
            self.textures.maps.extend(other.textures.maps);
        }
        self.triangles
            .extend(other.triangles.into_iter().map(|mut t| {
                t.material += offset;
                t
            }));
        self.materials.extend(other.materials);
        self.skipped += other.skipped;
        self.inputs.extend(other.inputs);
        self.lights.extend(other.lights);
        self.warnings.extend(other.warnings);
        Ok(())
    }
}

/// The most bytes [`read_text`] reads from one file (scene, OBJ or MTL): 1 GiB. An OBJ of
/// a million triangles is about 60 MB.
pub const MAX_TEXT_FILE_BYTES: u64 = 1 << 30;

/// Reads a text file of at most [`MAX_TEXT_FILE_BYTES`]; a missing file, a directory, a
/// larger file (or an endless stream such as a pipe that never ends), a NUL byte (binary
/// data, `/dev/zero`) or non-UTF-8 content is an [`Error::Read`] naming the path. The file
/// is read in pieces, so an endless stream stops at the limit.
pub fn read_text(path: &Path) -> Result<String> {
    read_text_with_limit(path, MAX_TEXT_FILE_BYTES)
}

/// [`read_text`] with another limit, in bytes.
pub fn read_text_with_limit(path: &Path, limit: u64) -> Result<String> {
    use std::io::Read;
    let invalid = |message: String| {
        Error::read(
            path,
            std::io::Error::new(std::io::ErrorKind::InvalidData, message),
        )
    };
    if path.is_dir() {
        return Err(Error::read(
            path,
            std::io::Error::new(
                std::io::ErrorKind::IsADirectory,
                "is a directory, not a file",
            ),
        ));
    }
    let file = std::fs::File::open(path).map_err(|e| Error::read(path, e))?;
    let mut reader = file.take(limit.saturating_add(1));
    let mut bytes = Vec::new();
    let mut chunk = vec![0u8; 1 << 20];
    loop {
        let n = match reader.read(&mut chunk) {
            Ok(0) => break,
            Ok(n) => n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(e) => return Err(Error::read(path, e)),
        };
        if let Some(k) = chunk[..n].iter().position(|&b| b == 0) {
            return Err(invalid(format!(
                "holds a NUL byte at offset {}: binary data, not a text file",
                bytes.len() + k
            )));
        }
        bytes.extend_from_slice(&chunk[..n]);
        if bytes.len() as u64 > limit {
            return Err(invalid(format!(
                "is larger than the {limit} bytes ({:.1} MiB) accepted for a text file (or \
                 an endless stream)",
                limit as f64 / (1u64 << 20) as f64
            )));
        }
    }
    String::from_utf8(bytes).map_err(|e| {
        invalid(format!(
            "is not UTF-8 text (invalid byte at offset {})",
            e.utf8_error().valid_up_to()
        ))
    })
}

/// Reads a texture: given the `mtllib` file name and the `map_Kd` file name as written,
/// returns the texture's name for messages (its path) and the texture or why it cannot be
/// loaded. See [`load_obj_text_with_textures`].
pub type TextureReader<'a> =
    dyn Fn(&str, &str) -> (String, std::result::Result<Texture, String>) + 'a;

/// Loads an OBJ file and its material libraries (relative to the OBJ file's directory) and
/// their textures (relative to the MTL file's directory).
///
/// Errors: [`Error::Read`] when the OBJ file or a library cannot be read, [`Error::Mesh`]
/// (with the line) when either is malformed or a texture cannot be loaded.
pub fn load_obj(path: &Path) -> Result<LoadedMesh> {
    load_obj_within(path, &std::cell::Cell::new(u64::MAX))
}

/// [`load_obj`], with the bytes its textures may take: each texture is refused before it
/// is decoded when its decoding needs more than `texture_bytes` holds
/// ([`Texture::load_within`]), and what it keeps is taken from `texture_bytes`. The scene
/// loader shares one budget, the run's memory limit, among all its meshes.
pub fn load_obj_within(path: &Path, texture_bytes: &std::cell::Cell<u64>) -> Result<LoadedMesh> {
    let text = read_text(path)?;
    let dir = path.parent().unwrap_or(Path::new(""));
    let name = path.display().to_string();
    let inputs = std::cell::RefCell::new(vec![path.to_path_buf()]);
    let mut mesh = load_obj_text_with_textures(
        &name,
        &text,
        &|lib: &str| {
            let lib_path = dir.join(lib);
            inputs.borrow_mut().push(lib_path.clone());
            let lib_text = read_text(&lib_path)?;
            Ok((lib_path.display().to_string(), lib_text))
        },
        &|lib: &str, file: &str| {
            let lib_path = dir.join(lib);
            let path = lib_path.parent().unwrap_or(Path::new("")).join(file);
            inputs.borrow_mut().push(path.clone());
            let texture = Texture::load_within(&path, texture_bytes.get());
            if let Ok(t) = &texture {
                let kept = u64::from(t.width())
                    * u64::from(t.height())
                    * crate::scene::texture::TEXTURE_BYTES_PER_TEXEL;
                texture_bytes.set(texture_bytes.get().saturating_sub(kept));
            }
            (path.display().to_string(), texture)
        },
    )?;
    mesh.inputs = inputs.into_inner();
    Ok(mesh)
}

/// Loads an OBJ file held in memory, without textures: a `map_Kd` is an error.
///
/// `name` names the file in messages. `read_mtl` is given each `mtllib` file name as
/// written and returns the library's name for messages and its text.
pub fn load_obj_text(
    name: &str,
    text: &str,
    read_mtl: &dyn Fn(&str) -> Result<(String, String)>,
) -> Result<LoadedMesh> {
    load_obj_text_with_textures(name, text, read_mtl, &|_: &str, file: &str| {
        (
            file.to_owned(),
            Err("textures cannot be read for an OBJ file held in memory".to_owned()),
        )
    })
}

/// Loads an OBJ file held in memory, with its textures.
///
/// As [`load_obj_text`]; `read_texture` is given, for each distinct `(mtllib, map_Kd)`
/// pair, the library's and the texture's file names as written (see [`TextureReader`]).
/// A texture that cannot be loaded is an [`Error::Mesh`] at the `map_Kd` line naming the
/// material and the texture's path. A face that uses a textured material but has no
/// texture coordinates is an [`Error::Mesh`] at the face's line.
pub fn load_obj_text_with_textures(
    name: &str,
    text: &str,
    read_mtl: &dyn Fn(&str) -> Result<(String, String)>,
    read_texture: &TextureReader<'_>,
) -> Result<LoadedMesh> {
    let obj = check_obj(name, text)?;

    // Read and check every library, in order; remember which materials are defined by
    // the libraries loaded before each line.
    let mut libraries: HashMap<String, String> = HashMap::new();
    let mut defined: HashMap<String, (String, usize)> = HashMap::new();
    let mut textures: HashMap<String, Arc<Texture>> = HashMap::new();
    let mut loaded_textures: HashMap<(String, String), Arc<Texture>> = HashMap::new();
    let mut usemtl = obj.usemtl.iter().peekable();
    for (lib_line, lib) in &obj.mtllib {
        while let Some(u) = usemtl.next_if(|u| u.0 < *lib_line) {
            check_usemtl(name, u, &defined)?;
        }
        let (lib_name, lib_text) = read_mtl(lib).map_err(|e| match e {
            Error::Read { path, source } => Error::Mesh {
                file: name.to_owned(),
                line: Some(*lib_line),
                message: format!("mtllib: cannot read {}: {source}", path.display()),
            },
            other => other,
        })?;
        let mtl = check_mtl(&lib_name, &lib_text)?;
        for m in &mtl.materials {
            if let Some((first_file, first_line)) = defined.get(&m.name) {
                return Err(Error::Mesh {
                    file: lib_name.clone(),
                    line: Some(m.line),
                    message: format!(
                        "material `{}` is already defined at {first_file}:{first_line}",
                        m.name
                    ),
                });
            }
            defined.insert(m.name.clone(), (lib_name.clone(), m.line));
            let Some((map_line, file)) = &m.map_kd else {
                continue;
            };
            let key = (lib.clone(), file.clone());
            let texture = match loaded_textures.get(&key) {
                Some(t) => t.clone(),
                None => {
                    let (path, texture) = read_texture(lib, file);
                    let texture = texture.map_err(|why| Error::Mesh {
                        file: lib_name.clone(),
                        line: Some(*map_line),
                        message: format!(
                            "`map_Kd` of material `{}`: cannot load the texture {path}: {why}",
                            m.name
                        ),
                    })?;
                    let texture = Arc::new(texture);
                    loaded_textures.insert(key, texture.clone());
                    texture
                }
            };
            textures.insert(m.name.clone(), texture);
        }
        libraries.insert(lib.clone(), mtl.sanitised);
    }
    for u in usemtl {
        check_usemtl(name, u, &defined)?;
    }
    for (line, usemtl) in &obj.faces_without_texcoords {
        let material = usemtl.and_then(|u| obj.usemtl.get(u)).map(|u| &u.1);
        if let Some(m) = material.filter(|m| textures.contains_key(*m)) {
            return Err(Error::Mesh {
                file: name.to_owned(),
                line: Some(*line),
                message: format!(
                    "this face uses material `{m}`, which has a texture (`map_Kd`), but has no \
                     texture coordinates (write its vertices as v/vt or v/vt/vn)"
                ),
            });
        }
    }

    let options = tobj::LoadOptions {
        triangulate: true,
        single_index: true,
        ..Default::default()
    };
    let loader = |p: &Path| match p.to_str().and_then(|s| libraries.get(s)) {
        Some(t) => tobj::load_mtl_buf(&mut Cursor::new(t.as_bytes())),
        None => Err(tobj::LoadError::OpenFileFailed),
    };
    let loaded = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        tobj::load_obj_buf(&mut Cursor::new(obj.sanitised.as_bytes()), &options, loader)
    }));
    let tobj_error = |message: String| Error::Mesh {
        file: name.to_owned(),
        line: None,
        message,
    };
    let (models, materials) = match loaded {
        Ok(Ok((models, materials))) => (models, materials),
        Ok(Err(e)) => return Err(tobj_error(format!("OBJ reader: {e}"))),
        Err(_) => return Err(tobj_error("the OBJ reader failed (panicked)".to_owned())),
    };
    let materials = materials.map_err(|e| tobj_error(format!("MTL reader: {e}")))?;
    convert(name, &models, &materials, &textures)
}

/// Turns tobj's models into triangles and materials.
fn convert(
    name: &str,
    models: &[tobj::Model],
    tobj_materials: &[tobj::Material],
    textures: &HashMap<String, Arc<Texture>>,
) -> Result<LoadedMesh> {
    let maps: Vec<Option<Arc<Texture>>> = tobj_materials
        .iter()
        .map(|m| textures.get(&m.name).cloned())
        .collect();
    let textured = maps.iter().any(Option::is_some);
    let mut out =
        LoadedMesh {
            materials: tobj_materials
                .iter()
                .zip(&maps)
                .map(|(m, map)| Material {
                    name: m.name.clone(),
                    // Kd multiplies the texture; without Kd a texture is the albedo itself.
                    albedo: m.diffuse.map(Vec3::from_array).unwrap_or(Vec3::splat(
                        if map.is_some() { 1.0 } else { DEFAULT_ALBEDO },
                    )),
                })
                .collect(),
            textures: Textures {
                maps: if textured { maps } else { Vec::new() },
                texcoords: Vec::new(),
            },
            ..Default::default()
        };
    let internal = |what: &str| Error::Mesh {
        file: name.to_owned(),
        line: None,
        message: format!("inconsistent data from the OBJ reader: {what}"),
    };
    let mut default_material: Option<u32> = None;
    for model in models {
        let mesh = &model.mesh;
        let material = match mesh.material_id {
            Some(id) if id < out.materials.len() => {
                u32::try_from(id).map_err(|_| internal("material index"))?
            }
            Some(_) => return Err(internal("material index out of range")),
            None => match default_material {
                Some(m) => m,
                None => {
                    let m = u32::try_from(out.materials.len())
                        .map_err(|_| internal("too many materials"))?;
                    out.materials.push(Material {
                        name: DEFAULT_MATERIAL_NAME.to_owned(),
                        albedo: Vec3::splat(DEFAULT_ALBEDO),
                    });
                    default_material = Some(m);
                    m
                }
            },
        };
        let has_normals = !mesh.normals.is_empty() && mesh.normals.len() == mesh.positions.len();
        let mesh_textured = out.textures.map(material).is_some();
        if mesh_textured && 3 * mesh.texcoords.len() != 2 * mesh.positions.len() {
            return Err(internal("texture coordinates missing"));
        }
        let fetch = |data: &[f32], i: u32| -> Result<Vec3> {
            let i = i as usize;
            data.get(3 * i..3 * i + 3)
                .map(Vec3::from_slice)
                .ok_or_else(|| internal("vertex index out of range"))
        };
        for face in mesh.indices.chunks_exact(3) {
            let mut positions = [Vec3::ZERO; 3];
            for (p, &i) in positions.iter_mut().zip(face) {
                *p = fetch(&mesh.positions, i)?;
            }
            let Some(ng) = face_normal(positions) else {
                out.skipped += 1;
                continue;
            };
            let mut normals = [ng; 3];
            if has_normals {
                for (n, &i) in normals.iter_mut().zip(face) {
                    let v = fetch(&mesh.normals, i)?.normalize_or_zero();
                    if v != Vec3::ZERO {
                        *n = if v.dot(ng) < 0.0 { -v } else { v };
                    }
                }
            }
            out.triangles.push(Triangle {
                positions,
                normals,
                material,
            });
            if textured {
                let mut uv = [Vec2::ZERO; 3];
                if mesh_textured {
                    for (t, &i) in uv.iter_mut().zip(face) {
                        let i = i as usize;
                        *t = mesh
                            .texcoords
                            .get(2 * i..2 * i + 2)
                            .map(Vec2::from_slice)
                            .ok_or_else(|| internal("texture coordinate index out of range"))?;
                    }
                }
                out.textures.texcoords.push(uv);
            }
        }
    }
    Ok(out)
}

/// The unit geometric normal (counter-clockwise winding) of a non-degenerate triangle;
/// `None` for a degenerate one (see the module docs).
pub fn face_normal(positions: [Vec3; 3]) -> Option<Vec3> {
    let [p0, p1, p2] = positions;
    if !(p0.is_finite() && p1.is_finite() && p2.is_finite()) {
        return None;
    }
    let cross = (p1 - p0).cross(p2 - p0);
    let longest = (p1 - p0)
        .length_squared()
        .max((p2 - p1).length_squared())
        .max((p0 - p2).length_squared());
    let length = cross.length();
    if !length.is_finite() || length <= DEGENERATE_RELATIVE_AREA * longest {
        return None;
    }
    let n = cross.normalize_or_zero();
    (n != Vec3::ZERO).then_some(n)
}

// ---------------------------------------------------------------------------------------
// Line validators. They check every statement this module reads and produce a canonical
// ("sanitised") text, one output line per input line after a first line `vn 0 0 0` (the
// zero normal, index 1, which faces without normals refer to), holding only the statements
// tobj needs, so that tobj never sees input it mishandles.

/// The sanitised OBJ text's first line: the zero normal (index 1), which every face
/// written without normals refers to; [`convert`] gives it the geometric normal.
const ZERO_NORMAL_LINE: &str = "vn 0 0 0\n";

/// The result of checking an OBJ text.
#[derive(Debug, Default)]
struct ObjCheck {
    /// The text given to tobj.
    sanitised: String,
    /// `(line, file name)` of each distinct `mtllib`, in order.
    mtllib: Vec<(usize, String)>,
    /// `(line, material name)` of each `usemtl`, in order.
    usemtl: Vec<(usize, String)>,
    /// `(line, index into usemtl of the material in use)` of the first face without texture
    /// coordinates after each `usemtl` (and before the first).
    faces_without_texcoords: Vec<(usize, Option<usize>)>,
}

/// One material found by [`check_mtl`].
#[derive(Debug)]
struct MtlMaterial {
    name: String,
    line: usize,
    /// `(line, file name as written)` of the material's `map_Kd`.
    map_kd: Option<(usize, String)>,
}

/// The result of checking an MTL text.
#[derive(Debug, Default)]
struct MtlCheck {
    /// The text given to tobj.
    sanitised: String,
    /// The materials, in file order.
    materials: Vec<MtlMaterial>,
}

/// Splits a line into its words, dropping a comment (a `#` that starts a word) and a
/// leading byte-order mark on line 1.
fn words(line: &str) -> Vec<&str> {
    let line = line.strip_prefix('\u{feff}').unwrap_or(line);
    let mut out = Vec::new();
    for w in line.split_whitespace() {
        if w.starts_with('#') {
            break;
        }
        out.push(w);
    }
    out
}

/// The rest of a statement after its keyword (comments removed), trimmed: for names that
/// may contain spaces.
fn rest_after_keyword(line: &str, keyword: &str) -> String {
    let line = line.strip_prefix('\u{feff}').unwrap_or(line).trim_start();
    let rest = line.get(keyword.len()..).unwrap_or("");
    let mut cut = rest.len();
    let bytes = rest.as_bytes();
    for (i, &b) in bytes.iter().enumerate() {
        if b == b'#' && (i == 0 || bytes[i - 1].is_ascii_whitespace()) {
            cut = i;
            break;
        }
    }
    rest[..cut].trim().to_owned()
}

/// Parses `values` as finite numbers; `what` names them in the message.
fn finite_numbers(values: &[&str], what: &str) -> std::result::Result<Vec<f32>, String> {
    values
        .iter()
        .map(|s| match s.parse::<f32>() {
            Ok(x) if x.is_finite() => Ok(x),
            Ok(_) => Err(format!("{what}: `{s}` is not a finite number")),
            Err(_) => Err(format!("{what}: `{s}` is not a number")),
        })
        .collect()
}

/// Resolves one OBJ index (1-based, or negative = relative) against `count` elements
/// defined so far; returns the 0-based index.
fn resolve_index(text: &str, count: usize, what: &str) -> std::result::Result<usize, String> {
    let i: i64 = text
        .parse()
        .map_err(|_| format!("{what} index `{text}` is not an integer"))?;
    let resolved = if i > 0 {
        usize::try_from(i - 1).ok().filter(|&r| r < count)
    } else if i < 0 {
        usize::try_from(i.unsigned_abs())
            .ok()
            .and_then(|back| count.checked_sub(back))
    } else {
        return Err(format!(
            "{what} index 0 is invalid (OBJ indices start at 1)"
        ));
    };
    resolved.ok_or_else(|| {
        format!(
            "{what} index {i} is out of range: {count} {} are defined above this line",
            plural(what)
        )
    })
}

/// The plural of an OBJ element's name in messages.
fn plural(what: &str) -> String {
    match what {
        "vertex" => "vertices".to_owned(),
        _ => format!("{what}s"),
    }
}

/// Checks an OBJ text line by line (see the module docs).
fn check_obj(file: &str, text: &str) -> Result<ObjCheck> {
    let mut out = ObjCheck {
        sanitised: ZERO_NORMAL_LINE.to_owned(),
        ..ObjCheck::default()
    };
    let (mut nv, mut nvt, mut nvn) = (0usize, 0usize, 0usize);
    for (index, line) in text.lines().enumerate() {
        let number = index + 1;
        let fail = |message: String| Error::Mesh {
            file: file.to_owned(),
            line: Some(number),
            message,
        };
        let w = words(line);
        if w.last().is_some_and(|l| l.ends_with('\\')) {
            return Err(fail(
                "line continuations (`\\`) are not supported".to_owned(),
            ));
        }
        let canonical = match w.first().copied() {
            Some("v") => {
                let n = w.len() - 1;
                if !matches!(n, 3 | 4 | 6) {
                    return Err(fail(format!(
                        "`v` needs 3 coordinates (optionally w, or r g b), found {n} values"
                    )));
                }
                let values = finite_numbers(&w[1..], "vertex").map_err(fail)?;
                nv += 1;
                if n == 4 {
                    if values[3] == 0.0 {
                        return Err(fail("vertex: w must not be 0".to_owned()));
                    }
                    w[..5].join(" ")
                } else {
                    w[..4].join(" ")
                }
            }
            Some("vn") => {
                if w.len() != 4 {
                    return Err(fail(format!(
                        "`vn` needs exactly 3 numbers, found {}",
                        w.len() - 1
                    )));
                }
                finite_numbers(&w[1..], "normal").map_err(fail)?;
                nvn += 1;
                w.join(" ")
            }
            Some("vt") => {
                if !(2..=4).contains(&w.len()) {
                    return Err(fail(format!(
                        "`vt` needs 1 to 3 numbers, found {}",
                        w.len() - 1
                    )));
                }
                let uvw = finite_numbers(&w[1..], "texture coordinate").map_err(fail)?;
                nvt += 1;
                // tobj wants exactly `u v`: a missing `v` is 0 (the OBJ default), `w` is
                // dropped. Written back from the parsed numbers, which print exactly.
                let v = uvw.get(1).copied().unwrap_or(0.0);
                format!("vt {:?} {v:?}", uvw[0])
            }
            Some("f") => {
                if w.len() < 4 {
                    return Err(fail(format!(
                        "a face needs at least 3 vertices, found {}",
                        w.len() - 1
                    )));
                }
                let (mut with_normal, mut with_texcoord) = (0, 0);
                let mut refs = Vec::with_capacity(w.len() - 1);
                for r in &w[1..] {
                    let parts: Vec<&str> = r.split('/').collect();
                    if parts.len() > 3 || parts[0].is_empty() {
                        return Err(fail(format!(
                            "`{r}` is not a vertex reference (v, v/vt, v//vn or v/vt/vn)"
                        )));
                    }
                    let v = resolve_index(parts[0], nv, "vertex").map_err(fail)?;
                    let mut texcoord = String::new();
                    if let Some(t) = parts.get(1).filter(|t| !t.is_empty()) {
                        let t = resolve_index(t, nvt, "texture coordinate").map_err(fail)?;
                        with_texcoord += 1;
                        texcoord = (t + 1).to_string();
                    }
                    let mut reference = (v + 1).to_string();
                    if let Some(n) = parts.get(2) {
                        if n.is_empty() {
                            return Err(fail(format!(
                                "`{r}` is not a vertex reference (v, v/vt, v//vn or v/vt/vn)"
                            )));
                        }
                        let n = resolve_index(n, nvn, "normal").map_err(fail)?;
                        with_normal += 1;
                        // +2: one-based, after the zero normal.
                        reference = format!("{reference}/{texcoord}/{}", n + 2);
                    } else {
                        reference = format!("{reference}/{texcoord}/1");
                    }
                    refs.push(reference);
                }
                if with_normal != 0 && with_normal != refs.len() {
                    return Err(fail(
                        "a face mixes vertices with and without normals".to_owned(),
                    ));
                }
                if with_texcoord != 0 && with_texcoord != refs.len() {
                    return Err(fail(
                        "a face mixes vertices with and without texture coordinates".to_owned(),
                    ));
                }
                // Only the first such face after each `usemtl` is needed (for the message).
                let current = out.usemtl.len().checked_sub(1);
                if with_texcoord == 0
                    && out.faces_without_texcoords.last().map(|f| f.1) != Some(current)
                {
                    out.faces_without_texcoords.push((number, current));
                }
                format!("f {}", refs.join(" "))
            }
            Some(kw @ ("o" | "g")) => {
                let name = rest_after_keyword(line, kw);
                if name.is_empty() {
                    kw.to_owned()
                } else {
                    format!("{kw} {name}")
                }
            }
            Some("mtllib") => {
                let lib = rest_after_keyword(line, "mtllib");
                if lib.is_empty() {
                    return Err(fail("`mtllib` needs a file name".to_owned()));
                }
                if out.mtllib.iter().any(|(_, l)| *l == lib) {
                    String::new()
                } else {
                    out.mtllib.push((number, lib.clone()));
                    format!("mtllib {lib}")
                }
            }
            Some("usemtl") => {
                let name = rest_after_keyword(line, "usemtl");
                if name.is_empty() {
                    return Err(fail("`usemtl` needs a material name".to_owned()));
                }
                out.usemtl.push((number, name.clone()));
                format!("usemtl {name}")
            }
            _ => String::new(),
        };
        out.sanitised.push_str(&canonical);
        out.sanitised.push('\n');
    }
    Ok(out)
}

/// Checks that a `usemtl` names a material defined by an earlier library.
fn check_usemtl(
    file: &str,
    (line, name): &(usize, String),
    defined: &HashMap<String, (String, usize)>,
) -> Result<()> {
    if defined.contains_key(name) {
        return Ok(());
    }
    let mut known: Vec<&str> = defined.keys().map(String::as_str).collect();
    known.sort_unstable();
    let known = if known.is_empty() {
        "no material is defined above this line (is an `mtllib` missing?)".to_owned()
    } else {
        format!(
            "the materials defined above this line are: {}",
            known.join(", ")
        )
    };
    Err(Error::Mesh {
        file: file.to_owned(),
        line: Some(*line),
        message: format!("usemtl `{name}`: no such material; {known}"),
    })
}

/// Checks an MTL text line by line (see the module docs).
fn check_mtl(file: &str, text: &str) -> Result<MtlCheck> {
    let mut out = MtlCheck::default();
    for (index, line) in text.lines().enumerate() {
        let number = index + 1;
        let fail = |message: String| Error::Mesh {
            file: file.to_owned(),
            line: Some(number),
            message,
        };
        let w = words(line);
        let canonical = match w.first().copied() {
            Some("newmtl") => {
                let name = rest_after_keyword(line, "newmtl");
                if name.is_empty() {
                    return Err(fail("`newmtl` needs a material name".to_owned()));
                }
                if let Some(first) = out.materials.iter().find(|m| m.name == name) {
                    return Err(fail(format!(
                        "material `{name}` is already defined on line {}",
                        first.line
                    )));
                }
                out.materials.push(MtlMaterial {
                    name: name.clone(),
                    line: number,
                    map_kd: None,
                });
                format!("newmtl {name}")
            }
            Some(kw @ ("Kd" | "Ka" | "Ks" | "Ke")) => {
                let material = out.materials.last().map(|m| m.name.as_str());
                let of = material
                    .map(|m| format!(" of material `{m}`"))
                    .unwrap_or_default();
                if w.len() != 4 {
                    return Err(fail(format!(
                        "`{kw}`{of} needs exactly 3 numbers (r g b), found {} values",
                        w.len() - 1
                    )));
                }
                let rgb = finite_numbers(&w[1..], kw).map_err(fail)?;
                if kw == "Kd" {
                    let Some(material) = material else {
                        return Err(fail("`Kd` before any `newmtl`".to_owned()));
                    };
                    if rgb.iter().any(|&c| !(0.0..=1.0).contains(&c)) {
                        return Err(fail(format!(
                            "`Kd` of material `{material}`: {} {} {} is out of range [0, 1] \
                             (an albedo cannot exceed 1)",
                            rgb[0], rgb[1], rgb[2]
                        )));
                    }
                    w.join(" ")
                } else {
                    String::new()
                }
            }
            Some("map_Kd") => {
                let Some(material) = out.materials.last_mut() else {
                    return Err(fail("`map_Kd` before any `newmtl`".to_owned()));
                };
                let of = format!("`map_Kd` of material `{}`", material.name);
                if let Some((first, _)) = &material.map_kd {
                    return Err(fail(format!(
                        "{of}: a second `map_Kd` (the first is on line {first})"
                    )));
                }
                if let Some(option) = w.get(1).filter(|o| o.starts_with('-')) {
                    return Err(fail(format!(
                        "{of}: the option `{option}` is not supported (options such as -o, \
                         -s, -clamp, -mm or -bm would change the albedo; remove it and write \
                         only the file name)"
                    )));
                }
                let file = rest_after_keyword(line, "map_Kd");
                if file.is_empty() {
                    return Err(fail(format!("{of} needs a file name")));
                }
                material.map_kd = Some((number, file));
                // tobj does not see the texture: this module loads it.
                String::new()
            }
            _ => String::new(),
        };
        out.sanitised.push_str(&canonical);
        out.sanitised.push('\n');
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn no_mtl(_: &str) -> Result<(String, String)> {
        Err(Error::Mesh {
            file: "none".to_owned(),
            line: None,
            message: "no library".to_owned(),
        })
    }

    fn line_of(e: &Error) -> Option<usize> {
        match e {
            Error::Mesh { line, .. } => *line,
            _ => None,
        }
    }

    fn obj_error(text: &str) -> Error {
        match check_obj("t.obj", text) {
            Ok(_) => panic!("accepted: {text:?}"),
            Err(e) => e,
        }
    }

    fn mtl_error(text: &str) -> Error {
        match check_mtl("t.mtl", text) {
            Ok(_) => panic!("accepted: {text:?}"),
            Err(e) => e,
        }
    }

    #[test]
    fn vertex_lines() {
        assert!(check_obj("t.obj", "v 1 2 3\nv 1 2 3 1\nv 1 2 3 0.5 0.5 0.5\n").is_ok());
        for bad in [
            "v 1 2",
            "v 1 abc 3",
            "v 1 2 nan",
            "v 1 2 inf",
            "v 1 2 3 4 5",
            "v 1 2 3 0",
            "v 1 2 3 4 5 6 7",
            "v 1 2 1e39",
        ] {
            let e = obj_error(&format!("# c\n{bad}\n"));
            assert_eq!(line_of(&e), Some(2), "{bad}: {e}");
        }
        assert!(check_obj("t.obj", "vn 0 1 0\nvt 0.5\nvt 0.5 0.5\nvt 0 0 0\n").is_ok());
        for bad in [
            "vn 0 1",
            "vn 0 1 0 0",
            "vn 0 x 0",
            "vt",
            "vt 1 2 3 4",
            "vt a",
        ] {
            assert_eq!(line_of(&obj_error(bad)), Some(1), "{bad}");
        }
    }

    #[test]
    fn face_lines() {
        let head = "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvn 0 0 1\n";
        for good in [
            "f 1 2 3",
            "f -3 -2 -1",
            "f 1/1 2/1 3/1",
            "f 1//1 2//1 3//1",
            "f 1/1/1 2/1/1 3/-1/-1",
            "f 1 2 3 # comment",
        ] {
            assert!(
                check_obj("t.obj", &format!("{head}{good}\n")).is_ok(),
                "{good}"
            );
        }
        for bad in [
            "f 1 2",
            "f 1 2 4",
            "f 0 1 2",
            "f -4 1 2",
            "f 1 2 x",
            "f 1/2 2 3",
            "f 1//2 2//1 3//1",
            "f 1//1 2 3",
            "f 1/1/1/1 2 3",
            "f /1 2 3",
            "f 1/1/ 2 3",
            "f 99999999999999999999 2 3",
        ] {
            let e = obj_error(&format!("{head}{bad}\n"));
            assert_eq!(line_of(&e), Some(6), "{bad}: {e}");
        }
        // A face may not refer to a vertex defined below it.
        assert_eq!(
            line_of(&obj_error("v 0 0 0\nv 1 0 0\nf 1 2 3\nv 0 1 0\n")),
            Some(3)
        );
    }

    #[test]
    fn other_obj_lines() {
        let ok = check_obj(
            "t.obj",
            "\u{feff}# hi\no box\ng\ns off\nl 1 2\nmtllib a b.mtl # c\nmtllib a b.mtl\nusemtl red\n",
        );
        let ok = match ok {
            Ok(ok) => ok,
            Err(e) => panic!("{e}"),
        };
        assert_eq!(ok.mtllib, vec![(6, "a b.mtl".to_owned())]);
        assert_eq!(ok.usemtl, vec![(8, "red".to_owned())]);
        // The zero normal, then one line per input line.
        assert_eq!(ok.sanitised.lines().count(), 9);
        assert_eq!(line_of(&obj_error("mtllib\n")), Some(1));
        assert_eq!(line_of(&obj_error("\nusemtl  \n")), Some(2));
        assert_eq!(line_of(&obj_error("v 1 2 \\\n3\n")), Some(1));
    }

    #[test]
    fn mtl_lines() {
        let ok = check_mtl(
            "t.mtl",
            "newmtl a\nKd 0 0.5 1\nKa 1 1 1\nKs 2 2 2\nNs 10\nillum 2\nmap_Ks x.png\nnewmtl b c\n",
        );
        let ok = match ok {
            Ok(ok) => ok,
            Err(e) => panic!("{e}"),
        };
        let names: Vec<&str> = ok.materials.iter().map(|m| m.name.as_str()).collect();
        assert_eq!(names, ["a", "b c"]);
        for bad in [
            "Kd 0.5",
            "Kd 0.5 0.5",
            "Kd 0.5 0.5 0.5 0.5",
            "Kd 0.5 x 0.5",
            "Kd 0.5 nan 0.5",
            "Kd 1.5 0.5 0.5",
            "Kd -0.1 0.5 0.5",
            "Kd spectral a.rfl",
            "Ka 1",
            "Ks 1 2",
            "Ke 1",
            "newmtl",
            "newmtl m",
            "map_Kd -o 1 1 1 wood.png",
            "map_Kd -clamp on wood.png",
            "map_Kd",
        ] {
            let e = mtl_error(&format!("newmtl m\n{bad}\n"));
            assert_eq!(line_of(&e), Some(2), "{bad}: {e}");
        }
        assert_eq!(line_of(&mtl_error("Kd 0.5 0.5 0.5\n")), Some(1));
    }

    #[test]
    fn text_reads_stop_at_the_limit_and_at_binary_data() {
        let dir = tempfile::tempdir().expect("temp dir");
        let path = dir.path().join("a.obj");
        std::fs::write(&path, "v 0 0 0\n".repeat(1000)).expect("write");
        assert!(read_text_with_limit(&path, 8000).is_ok());
        let e = read_text_with_limit(&path, 7999).expect_err("over the limit");
        assert!(e.to_string().contains("larger than the 7999 bytes"), "{e}");
        std::fs::write(&path, b"v 0 0 0\n\0v 1 0 0\n").expect("write");
        let e = read_text(&path).expect_err("a NUL byte");
        assert!(e.to_string().contains("NUL byte at offset 8"), "{e}");
        std::fs::write(&path, b"v 0 0 0\n\xff\n").expect("write");
        let e = read_text(&path).expect_err("not UTF-8");
        assert!(
            e.to_string()
                .contains("not UTF-8 text (invalid byte at offset 8)"),
            "{e}"
        );
        #[cfg(unix)]
        {
            let e = read_text(Path::new("/dev/zero")).expect_err("/dev/zero");
            assert!(e.to_string().contains("NUL byte at offset 0"), "{e}");
        }
    }

    /// An endless stream of text (a FIFO fed forever) stops at the limit.
    #[cfg(unix)]
    #[test]
    fn an_endless_stream_stops_at_the_limit() {
        let dir = tempfile::tempdir().expect("temp dir");
        let fifo = dir.path().join("endless.obj");
        let made = std::process::Command::new("mkfifo").arg(&fifo).status();
        if !made.is_ok_and(|s| s.success()) {
            return; // no mkfifo here
        }
        let writer_path = fifo.clone();
        let writer = std::thread::spawn(move || {
            use std::io::Write;
            let Ok(mut f) = std::fs::OpenOptions::new().write(true).open(&writer_path) else {
                return;
            };
            let line = "v 0 0 0\n".repeat(1024);
            // Until the reader closes its end (a broken pipe).
            while f.write_all(line.as_bytes()).is_ok() {}
        });
        let e = read_text_with_limit(&fifo, 1 << 20).expect_err("endless");
        assert!(
            e.to_string().contains("larger than the 1048576 bytes"),
            "{e}"
        );
        drop(e);
        writer.join().expect("writer");
    }

    #[test]
    fn a_face_without_normals_keeps_the_normals_of_its_group() {
        // Two faces of one group with a tilted vertex normal, one between them without:
        // the first two keep it, the third has the geometric normal.
        let obj = "g one\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvn 0.6 0 0.8\n\
                   f 1//1 2//1 3//1\nf 1 3 4\nf 1//1 3//1 4//1\n";
        let mesh = match load_obj_text("g.obj", obj, &no_mtl) {
            Ok(m) => m,
            Err(e) => panic!("{e}"),
        };
        assert_eq!(mesh.triangles.len(), 3);
        let tilted = Vec3::new(0.6, 0.0, 0.8).normalize();
        assert_eq!(mesh.triangles[0].normals, [tilted; 3]);
        assert_eq!(mesh.triangles[1].normals, [Vec3::Z; 3]);
        assert_eq!(mesh.triangles[2].normals, [tilted; 3]);
        // Texture coordinates with and without normals in one group, negative indices.
        let obj = "v 0 0 0\nv 1 0 0\nv 1 1 0\nvt 0 0\nvn 0 0.6 0.8\n\
                   f 1/1 2/1 3/1\nf -3/-1/-1 -2/-1/-1 -1/-1/-1\n";
        let mesh = match load_obj_text("t.obj", obj, &no_mtl) {
            Ok(m) => m,
            Err(e) => panic!("{e}"),
        };
        assert_eq!(mesh.triangles[0].normals, [Vec3::Z; 3]);
        assert_eq!(
            mesh.triangles[1].normals,
            [Vec3::new(0.0, 0.6, 0.8).normalize(); 3]
        );
    }

    #[test]
    fn loads_quads_with_normals_and_default_material() {
        let obj = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvn 0 0 -2\nf 1//1 2//1 3//1 4//1\n\
                   f 1 2 3\nf 1 1 2\n";
        let mesh = match load_obj_text("q.obj", obj, &no_mtl) {
            Ok(m) => m,
            Err(e) => panic!("{e}"),
        };
        assert_eq!(mesh.triangles.len(), 3);
        assert_eq!(mesh.skipped, 1);
        assert_eq!(mesh.materials.len(), 1);
        assert_eq!(mesh.materials[0].name, DEFAULT_MATERIAL_NAME);
        for t in &mesh.triangles {
            assert_eq!(t.geometric_normal(), Vec3::Z);
            // The vertex normal (0, 0, -1) is turned to the geometric normal's side.
            assert_eq!(t.normals, [Vec3::Z; 3]);
        }
    }

    #[test]
    fn usemtl_needs_an_earlier_library() {
        let mtl = |_: &str| Ok(("m.mtl".to_owned(), "newmtl red\nKd 1 0 0\n".to_owned()));
        let obj = "v 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl red\nmtllib m.mtl\nf 1 2 3\n";
        let e = match load_obj_text("o.obj", obj, &mtl) {
            Ok(_) => panic!("accepted"),
            Err(e) => e,
        };
        assert_eq!(line_of(&e), Some(4), "{e}");
        let obj = "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl red\nf 1 2 3\n";
        let mesh = match load_obj_text("o.obj", obj, &mtl) {
            Ok(m) => m,
            Err(e) => panic!("{e}"),
        };
        assert_eq!(mesh.materials.len(), 1);
        assert_eq!(mesh.materials[0].albedo, Vec3::X);
        assert_eq!(mesh.triangles[0].material, 0);
    }

    #[test]
    fn texture_coordinates_and_maps() {
        let mtl = |lib: &str| {
            Ok((
                lib.to_owned(),
                "newmtl checker\nmap_Kd tex/c.png # comment\nnewmtl tinted\nKd 0.5 1 1\n\
                 map_Kd tex/c.png\nnewmtl plain\nKd 0.2 0.2 0.2\n"
                    .to_owned(),
            ))
        };
        let calls = std::cell::Cell::new(0);
        let texture = |lib: &str, file: &str| {
            calls.set(calls.get() + 1);
            assert_eq!((lib, file), ("m.mtl", "tex/c.png"));
            (
                file.to_owned(),
                Texture::from_srgb8(1, 1, &[255, 0, 0]).ok_or_else(|| "bad".to_owned()),
            )
        };
        let obj = "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0.25\nvt 0.5 0.75 1\nvt 1 1\n\
                   vn 0 0 1\nusemtl checker\nf 1/1 2/2 3/-1\nusemtl plain\nf 1 2 3\n\
                   usemtl tinted\nf 1/1/1 2/2/1 3/3/1\n";
        let mesh = match load_obj_text_with_textures("o.obj", obj, &mtl, &texture) {
            Ok(m) => m,
            Err(e) => panic!("{e}"),
        };
        // One texture, loaded once and shared by the two materials that name it.
        assert_eq!(calls.get(), 1);
        let names: Vec<&str> = mesh.materials.iter().map(|m| m.name.as_str()).collect();
        assert_eq!(names, ["checker", "tinted", "plain"]);
        let maps = &mesh.textures.maps;
        assert_eq!(maps.len(), 3);
        match (&maps[0], &maps[1]) {
            (Some(a), Some(b)) => assert!(Arc::ptr_eq(a, b)),
            _ => panic!("maps: {maps:?}"),
        }
        assert!(maps[2].is_none());
        // Without Kd a texture is the albedo itself; with Kd, Kd multiplies it.
        assert_eq!(mesh.materials[0].albedo, Vec3::ONE);
        assert_eq!(mesh.materials[1].albedo, Vec3::new(0.5, 1.0, 1.0));
        assert_eq!(mesh.materials[2].albedo, Vec3::splat(0.2));
        // Per triangle, in file order; `vt u` has v = 0, `w` is dropped; zero where untextured.
        let uv = [Vec2::new(0.25, 0.0), Vec2::new(0.5, 0.75), Vec2::ONE];
        assert_eq!(mesh.textures.texcoords, vec![uv, [Vec2::ZERO; 3], uv]);
        let by_material: Vec<u32> = mesh.triangles.iter().map(|t| t.material).collect();
        assert_eq!(by_material, [0, 2, 1]);

        // Appending pads the texture coordinates of untextured parts.
        let plain = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
        let mut all = match load_obj_text("p.obj", plain, &no_mtl) {
            Ok(m) => m,
            Err(e) => panic!("{e}"),
        };
        assert!(all.textures.texcoords.is_empty() && all.textures.maps.is_empty());
        if let Err(e) = all.append(mesh.clone()) {
            panic!("{e}");
        }
        assert_eq!(all.textures.texcoords.len(), 4);
        assert_eq!(all.textures.texcoords[0], [Vec2::ZERO; 3]);
        assert_eq!(all.textures.texcoords[1], uv);
        assert_eq!(all.textures.maps.len(), 4);
        assert!(all.textures.maps[0].is_none() && all.textures.maps[1].is_some());
        if let Err(e) = all.append(match load_obj_text("p.obj", plain, &no_mtl) {
            Ok(m) => m,
            Err(e) => panic!("{e}"),
        }) {
            panic!("{e}");
        }
        assert_eq!(all.textures.texcoords.len(), 5);
        assert_eq!(all.triangles.len(), 5);

        // A textured material on a face without texture coordinates: an error at the face,
        // also after untextured faces of another material.
        let bad = "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl plain\nf 1 2 3\nf 1 2 3\n\
                   usemtl checker\nf 1 2 3\n";
        let e = match load_obj_text_with_textures("o.obj", bad, &mtl, &texture) {
            Ok(_) => panic!("accepted"),
            Err(e) => e,
        };
        assert_eq!(line_of(&e), Some(9), "{e}");
        assert!(e.to_string().contains("`checker`"), "{e}");

        // In memory without a texture reader, map_Kd is an error at its line.
        let e = match load_obj_text("o.obj", obj, &mtl) {
            Ok(_) => panic!("accepted"),
            Err(e) => e,
        };
        assert_eq!(line_of(&e), Some(2), "{e}");
        assert!(e.to_string().contains("`checker`"), "{e}");
    }

    #[test]
    fn degenerate_triangles() {
        let tri = |a: Vec3, b: Vec3, c: Vec3| face_normal([a, b, c]);
        assert_eq!(tri(Vec3::ZERO, Vec3::X, Vec3::Y), Some(Vec3::Z));
        assert_eq!(tri(Vec3::ZERO, Vec3::X, 2.0 * Vec3::X), None);
        assert_eq!(tri(Vec3::ZERO, Vec3::ZERO, Vec3::ZERO), None);
        assert_eq!(tri(Vec3::ZERO, Vec3::X, Vec3::NAN), None);
        assert_eq!(tri(Vec3::ZERO, Vec3::X, Vec3::INFINITY), None);
        // Tiny but well-shaped triangles are kept.
        assert!(tri(Vec3::ZERO, 1e-6 * Vec3::X, 1e-6 * Vec3::Y).is_some());
    }
}
