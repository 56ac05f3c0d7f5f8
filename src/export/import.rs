//! The export format read back as an import format: a directory of `params.json`,
//! `gbuffer.exr`, the lights' RSMs and (for the sampled gather) `pattern.bin`, written by
//! `rsm export` or by a user's own pipeline (docs/import.md states the contract).
//!
//! [`read_buffers`] reads the buffers into the reference's own types ([`SurfaceBuffer`],
//! [`Rsm`]), so that every gather of the reference runs on them unchanged;
//! [`read_pattern`] reads `pattern.bin`. Every value the gather reads is checked, and a bad
//! one is refused with the file, the layer or field, the texel and what is wrong.
//!
//! What is required and what is optional:
//!
//! * `gbuffer.exr`: `position.X/Y/Z`, `normal.X/Y/Z`, `albedo.R/G/B` required;
//!   `coverage.Z` optional (without it a pixel is covered when its normal is not zero);
//!   `depth.Z` and `ndc_depth.Z` optional and not read by the gather.
//! * each RSM: `position.X/Y/Z`, `normal.X/Y/Z`, `flux.R/G/B` required, `depth.Z` optional.
//!   A texel sees a surface when its normal is not zero; an empty texel must hold zero flux,
//!   and its position is not read (it is taken as zero).
//! * covered pixels and texels: finite position, a unit normal (`| |n| - 1 | <=`
//!   [`UNIT_TOLERANCE`]), finite non-negative albedo or flux.
//!
//! Imported buffers carry no triangle indices: a covered pixel or texel gets triangle 0,
//! an empty one [`NO_TRIANGLE`].

use std::path::{Path, PathBuf};

use glam::{Mat4, Vec2, Vec3};
use serde_json::Value;

use crate::error::{Error, Result};
use crate::gather::SamplePattern;
use crate::image::exr::{self, ChannelSet};
use crate::raster::{NO_TRIANGLE, SurfaceBuffer};
use crate::rsm::{LightFrame, MapKind, Rsm};
use crate::settings::{Estimator, MAX_SAMPLES};

/// How far from 1 the length of a covered pixel's or texel's normal may be: `2e-3`
/// (a unit normal stored as f16 passes; the gather uses the normal as given).
pub const UNIT_TOLERANCE: f32 = 2e-3;

/// The gather's parameters as `params.json` gives them.
#[derive(Clone, Debug, PartialEq)]
pub struct ImportedGather {
    /// `gather.estimator`.
    pub estimator: Estimator,
    /// `gather.samples`: the sample count (for a sampled estimator, `pattern.bin`'s).
    pub samples: u32,
    /// `gather.radius_texels`: the disc's radius `R = r_max N`, texels.
    pub radius_texels: f32,
    /// `gather.min_distance`: the singularity guard's `d_min`, metres (0: none).
    pub min_distance: f32,
}

/// The buffers of an export directory.
#[derive(Clone, Debug)]
pub struct Imported {
    /// `params.json` as read.
    pub params: Value,
    /// The camera's G-buffer (triangle 0 where covered; `ndc_depth` the file's, or 1 where
    /// empty and 0 where covered when the file has none).
    pub gbuffer: SurfaceBuffer,
    /// `gbuffer.exr`'s `depth.Z`, when present.
    pub gbuffer_depth: Option<Vec<f32>>,
    /// One RSM per light, in `params.json`'s order (`albedo` zero: the flux holds it;
    /// `depth` the file's, or `+inf` everywhere when it has none).
    pub rsms: Vec<Rsm>,
    /// The RSM files, in the same order.
    pub rsm_files: Vec<PathBuf>,
    /// The gather's parameters.
    pub gather: ImportedGather,
}

fn bad(path: &Path, message: impl Into<String>) -> Error {
    Error::Image {
        path: path.to_path_buf(),
        message: message.into(),
    }
}

/// The field `name` (dotted path) of `v`, or an error naming it.
pub(crate) fn field<'a>(v: &'a Value, path: &Path, name: &str) -> Result<&'a Value> {
    let mut cur = v;
    for part in name.split('.') {
        cur = cur
            .get(part)
            .ok_or_else(|| bad(path, format!("missing field `{name}`")))?;
    }
    Ok(cur)
}

fn number(v: &Value, path: &Path, name: &str) -> Result<f64> {
    field(v, path, name)?
        .as_f64()
        .filter(|x| x.is_finite())
        .ok_or_else(|| bad(path, format!("field `{name}` is not a finite number")))
}

fn positive_integer(v: &Value, path: &Path, name: &str, max: u64) -> Result<u32> {
    field(v, path, name)?
        .as_u64()
        .filter(|&s| s > 0 && s <= max)
        .map(|s| s as u32)
        .ok_or_else(|| {
            bad(
                path,
                format!("field `{name}` must be an integer in 1..={max}"),
            )
        })
}

fn floats(v: &Value, path: &Path, name: &str, count: usize) -> Result<Vec<f32>> {
    let wrong = || {
        bad(
            path,
            format!("field `{name}` must be an array of {count} finite numbers"),
        )
    };
    let a = field(v, path, name)?.as_array().ok_or_else(wrong)?;
    if a.len() != count {
        return Err(wrong());
    }
    a.iter()
        .map(|x| {
            x.as_f64()
                .filter(|x| x.is_finite())
                .map(|x| x as f32)
                .ok_or_else(wrong)
        })
        .collect()
}

fn vec3(v: &Value, path: &Path, name: &str) -> Result<Vec3> {
    let m = floats(v, path, name, 3)?;
    Ok(Vec3::new(m[0], m[1], m[2]))
}

fn matrix(v: &Value, path: &Path, name: &str) -> Result<Mat4> {
    let m = floats(v, path, name, 16)?;
    let mut a = [0f32; 16];
    a.copy_from_slice(&m);
    Ok(Mat4::from_cols_array(&a))
}

/// Reads and parses `dir/params.json`.
///
/// # Errors
///
/// [`Error::Read`] when missing or unreadable, [`Error::Image`] when not JSON.
pub fn read_params(dir: &Path) -> Result<Value> {
    let path = dir.join("params.json");
    let text = std::fs::read_to_string(&path).map_err(|e| Error::read(&path, e))?;
    serde_json::from_str(&text).map_err(|e| bad(&path, format!("not valid JSON: {e}")))
}

/// The gather's parameters of `params` (read from `path`).
///
/// # Errors
///
/// [`Error::Image`] naming the field: missing, not a number, out of range, an unknown
/// estimator.
pub fn gather_params(params: &Value, path: &Path) -> Result<ImportedGather> {
    let radius = number(params, path, "gather.radius_texels")?;
    let min_distance = number(params, path, "gather.min_distance")?;
    if radius <= 0.0 || radius > 1e6 {
        return Err(bad(path, "field `gather.radius_texels` must be positive"));
    }
    if min_distance < 0.0 {
        return Err(bad(path, "field `gather.min_distance` must be >= 0"));
    }
    let name = field(params, path, "gather.estimator")?
        .as_str()
        .unwrap_or("");
    let estimator = Estimator::from_name(name)
        .filter(|e| !e.is_sampled() || e.uses_shared_pattern())
        .ok_or_else(|| {
        bad(
            path,
            "field `gather.estimator` must be paper, unbiased, exhaustive-disc or exhaustive-map",
        )
    })?;
    Ok(ImportedGather {
        estimator,
        samples: positive_integer(params, path, "gather.samples", u64::from(MAX_SAMPLES))?,
        radius_texels: radius as f32,
        min_distance: min_distance as f32,
    })
}

/// The light frame `lights[l]` of `params` describes.
fn light_frame(lj: &Value, path: &Path, l: usize) -> Result<LightFrame> {
    let name = |f: &str| format!("lights[{l}].{f}");
    let at = |f: &str| -> Result<&Value> {
        field(lj, path, f).map_err(|_| bad(path, format!("missing field `{}`", name(f))))
    };
    let num = |f: &str| -> Result<f32> {
        at(f)?
            .as_f64()
            .filter(|x| x.is_finite())
            .map(|x| x as f32)
            .ok_or_else(|| bad(path, format!("field `{}` is not a finite number", name(f))))
    };
    let rename = |e: Error, f: &str| match e {
        Error::Image { path, message } => Error::Image {
            path,
            message: message.replace(&format!("`{f}`"), &format!("`{}`", name(f))),
        },
        other => other,
    };
    let v3 = |f: &str| vec3(lj, path, f).map_err(|e| rename(e, f));
    let m4 = |f: &str| matrix(lj, path, f).map_err(|e| rename(e, f));
    let size = at("size")?
        .as_u64()
        .filter(|&s| s > 0 && s <= 1 << 14)
        .ok_or_else(|| {
            bad(
                path,
                format!("field `{}` must be an integer in 1..=16384", name("size")),
            )
        })? as u32;
    let kind = match at("map.kind")?.as_str().unwrap_or("") {
        "perspective" => MapKind::Perspective {
            tan_half: num("map.tan_half")?,
        },
        "orthographic" => MapKind::Orthographic {
            size: num("map.region_size")?,
        },
        "cube" => MapKind::Cube,
        _ => {
            return Err(bad(
                path,
                format!(
                    "field `{}` must be perspective, orthographic or cube",
                    name("map.kind")
                ),
            ));
        }
    };
    Ok(LightFrame {
        kind,
        size,
        origin: v3("origin")?,
        axis: v3("axis")?,
        right: v3("right")?,
        up: v3("up")?,
        view: m4("view")?,
        projection: m4("projection")?,
        view_projection: m4("view_projection")?,
        near: num("near")?,
        far: num("far")?,
    })
}

/// Whether a covered texel's normal has unit length within [`UNIT_TOLERANCE`].
fn is_unit(n: Vec3) -> bool {
    n.is_finite() && (n.length() - 1.0).abs() <= UNIT_TOLERANCE
}

/// `(i, j)` of row-major index `k` in an image `width` wide.
fn texel(k: usize, width: u32) -> (u32, u32) {
    (k as u32 % width, k as u32 / width)
}

/// The G-buffer layers of a file already read (the layers of the
/// [module documentation](self)), checking every covered pixel; also `depth.Z` when present.
///
/// # Errors
///
/// [`Error::Image`] naming the file: a missing layer (listing the channels present), a
/// covered pixel with a non-finite position, a non-unit normal, a negative or non-finite
/// albedo, a coverage value other than 0 or 1.
pub fn gbuffer_from_channels(g: &ChannelSet) -> Result<(SurfaceBuffer, Option<Vec<f32>>)> {
    let path = &g.path;
    let position = g.xyz("position")?;
    let normal = g.xyz("normal")?;
    let albedo = g.rgb(Some("albedo"))?.pixels;
    let covered: Vec<bool> = match g.get("coverage.Z") {
        Some(c) => {
            if let Some(k) = c.iter().position(|&v| v != 0.0 && v != 1.0) {
                let (i, j) = texel(k, g.width);
                return Err(bad(
                    path,
                    format!(
                        "layer coverage, pixel ({i}, {j}): {} (must be 0 or 1)",
                        c[k]
                    ),
                ));
            }
            c.iter().map(|&v| v == 1.0).collect()
        }
        None => normal.iter().map(|&n| n != Vec3::ZERO).collect(),
    };
    for (k, &c) in covered.iter().enumerate() {
        if !c {
            continue;
        }
        let (i, j) = texel(k, g.width);
        let what = if !position[k].is_finite() {
            Some(("position", format!("{} is not finite", position[k])))
        } else if !is_unit(normal[k]) {
            Some((
                "normal",
                format!(
                    "{} has length {} (must be a unit vector within {UNIT_TOLERANCE})",
                    normal[k],
                    normal[k].length()
                ),
            ))
        } else if !(albedo[k].is_finite() && albedo[k].min_element() >= 0.0) {
            Some(("albedo", format!("{} must be finite and >= 0", albedo[k])))
        } else {
            None
        };
        if let Some((layer, message)) = what {
            return Err(bad(
                path,
                format!("layer {layer}, covered pixel ({i}, {j}): {message}"),
            ));
        }
    }
    let ndc_depth = match g.get("ndc_depth.Z") {
        Some(d) => d.to_vec(),
        None => covered.iter().map(|&c| if c { 0.0 } else { 1.0 }).collect(),
    };
    let depth = g.get("depth.Z").map(<[f32]>::to_vec);
    let zero = |v: Vec<Vec3>| -> Vec<Vec3> {
        v.into_iter()
            .zip(&covered)
            .map(|(x, &c)| if c { x } else { Vec3::ZERO })
            .collect()
    };
    let buffer = SurfaceBuffer {
        width: g.width,
        height: g.height,
        triangle: covered
            .iter()
            .map(|&c| if c { 0 } else { NO_TRIANGLE })
            .collect(),
        ndc_depth,
        position: zero(position),
        normal: zero(normal),
        albedo: zero(albedo),
        first_row: 0,
    };
    Ok((buffer, depth))
}

/// The RSM layers of a file already read, checked texel by texel, as an [`Rsm`] of
/// `frame`.
///
/// # Errors
///
/// [`Error::Image`] naming the file: a missing layer, a wrong size, a covered texel with a
/// non-finite position, a non-unit normal, a negative or non-finite flux; an empty texel
/// (zero normal) with nonzero flux.
pub fn rsm_from_channels(set: &ChannelSet, frame: LightFrame) -> Result<Rsm> {
    let path = &set.path;
    let size = frame.size;
    let rows = if frame.kind == MapKind::Cube {
        6 * size
    } else {
        size
    };
    if set.width != size || set.height != rows {
        return Err(bad(
            path,
            format!(
                "is {}x{}, params.json says {size}x{rows}",
                set.width, set.height
            ),
        ));
    }
    let position = set.xyz("position")?;
    let normal = set.xyz("normal")?;
    let flux = set.rgb(Some("flux"))?.pixels;
    for k in 0..flux.len() {
        let (i, j) = texel(k, size);
        let covered = normal[k] != Vec3::ZERO;
        let what = if !covered {
            (flux[k] != Vec3::ZERO).then(|| {
                (
                    "flux",
                    format!(
                        "{} on an empty texel (normal 0): an empty texel must hold zero flux",
                        flux[k]
                    ),
                )
            })
        } else if !position[k].is_finite() {
            Some(("position", format!("{} is not finite", position[k])))
        } else if !is_unit(normal[k]) {
            Some((
                "normal",
                format!(
                    "{} has length {} (must be a unit vector within {UNIT_TOLERANCE}, or 0 \
                     for an empty texel)",
                    normal[k],
                    normal[k].length()
                ),
            ))
        } else if !(flux[k].is_finite() && flux[k].min_element() >= 0.0) {
            Some(("flux", format!("{} must be finite and >= 0", flux[k])))
        } else {
            None
        };
        if let Some((layer, message)) = what {
            return Err(bad(
                path,
                format!("layer {layer}, texel ({i}, {j}): {message}"),
            ));
        }
    }
    let triangle: Vec<u32> = normal
        .iter()
        .map(|&n| if n != Vec3::ZERO { 0 } else { NO_TRIANGLE })
        .collect();
    let position = position
        .into_iter()
        .zip(&triangle)
        .map(|(x, &t)| if t != NO_TRIANGLE { x } else { Vec3::ZERO })
        .collect();
    let n = flux.len();
    Ok(Rsm {
        frame,
        position,
        normal,
        flux,
        depth: set
            .get("depth.Z")
            .map_or_else(|| vec![f32::INFINITY; n], <[f32]>::to_vec),
        albedo: vec![Vec3::ZERO; n],
        triangle,
    })
}

/// Reads the export directory `dir`: `params.json`, `gbuffer.exr` and each light's RSM
/// (the layers of the [module documentation](self)).
///
/// # Errors
///
/// [`Error::Read`] for a missing or unreadable file; [`Error::Image`] naming the file and
/// the field, layer or texel for malformed contents (a missing field or layer, a size that
/// disagrees with `params.json`, a bad value as listed at [`gbuffer_from_channels`] and
/// [`rsm_from_channels`]).
pub fn read_buffers(dir: &Path) -> Result<Imported> {
    let params_path = dir.join("params.json");
    let params = read_params(dir)?;
    let p = &params_path;
    let width = positive_integer(&params, p, "camera.width", 1 << 16)?;
    let height = positive_integer(&params, p, "camera.height", 1 << 16)?;
    let gather = gather_params(&params, p)?;

    let gpath = dir.join("gbuffer.exr");
    let set = exr::read_channels(&gpath)?;
    if set.width != width || set.height != height {
        return Err(bad(
            &gpath,
            format!(
                "is {}x{}, params.json says {width}x{height}",
                set.width, set.height
            ),
        ));
    }
    let (gbuffer, gbuffer_depth) = gbuffer_from_channels(&set)?;

    let lights = field(&params, p, "lights")?
        .as_array()
        .ok_or_else(|| bad(p, "field `lights` must be an array"))?;
    let mut rsms = Vec::with_capacity(lights.len());
    let mut rsm_files = Vec::with_capacity(lights.len());
    for (l, lj) in lights.iter().enumerate() {
        let frame = light_frame(lj, p, l)?;
        let file = lj
            .get("rsm_file")
            .ok_or_else(|| bad(p, format!("missing field `lights[{l}].rsm_file`")))?
            .as_str()
            .filter(|f| !f.is_empty())
            .ok_or_else(|| {
                bad(
                    p,
                    format!("field `lights[{l}].rsm_file` must be a file name"),
                )
            })?;
        let rpath = dir.join(file);
        let set = exr::read_channels(&rpath)?;
        rsms.push(rsm_from_channels(&set, frame)?);
        rsm_files.push(rpath);
    }
    Ok(Imported {
        params,
        gbuffer,
        gbuffer_depth,
        rsms,
        rsm_files,
        gather,
    })
}

/// Reads `dir/pattern.bin`: `K` little-endian f32 quadruples `(o.x, o.y, w, 0)` (offset and
/// weight in texels), as the pattern of a disc of `radius_texels`. The random numbers
/// (`xi`) are not in the file: they are left zero.
///
/// # Errors
///
/// [`Error::Read`] when missing; [`Error::Image`] when empty, not a multiple of 16 bytes,
/// longer than [`MAX_SAMPLES`] samples, or holding a non-finite value (the sample named).
pub fn read_pattern(dir: &Path, radius_texels: f32) -> Result<SamplePattern> {
    let path = dir.join("pattern.bin");
    let bytes = std::fs::read(&path).map_err(|e| Error::read(&path, e))?;
    if bytes.is_empty() || bytes.len() % 16 != 0 {
        return Err(bad(
            &path,
            format!(
                "is {} bytes: must be a positive multiple of 16 (one (o.x, o.y, w, 0) f32 \
                 quadruple per sample)",
                bytes.len()
            ),
        ));
    }
    let count = bytes.len() / 16;
    if count > MAX_SAMPLES as usize {
        return Err(bad(
            &path,
            format!("holds {count} samples, more than {MAX_SAMPLES}"),
        ));
    }
    let mut offsets = Vec::with_capacity(count);
    let mut weights = Vec::with_capacity(count);
    for (k, chunk) in bytes.chunks_exact(16).enumerate() {
        let v: Vec<f32> = chunk
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .collect();
        if !v[..3].iter().all(|x| x.is_finite()) {
            return Err(bad(
                &path,
                format!("sample {k}: ({}, {}, {}) is not finite", v[0], v[1], v[2]),
            ));
        }
        offsets.push(Vec2::new(v[0], v[1]));
        weights.push(v[2]);
    }
    Ok(SamplePattern {
        xi: vec![(0.0, 0.0); count],
        offsets,
        weights,
        radius_texels,
    })
}
