//! A second, independent implementation of the RSM gather, written from
//! docs/validation.md and reading nothing but the files `rsm export` wrote: `params.json`,
//! the RSM EXR(s), `gbuffer.exr` and `pattern.bin`. It shares no code with `src/gather/`
//! (nor with the crate's EXR reader: the files are read with the `exr` crate directly), so
//! that agreement with the exported `S` is evidence that the export documents everything.
//!
//! It is plain scalar `f32` code in the order a shader would run it: per pixel, per light,
//! per sample in the pattern's order. A point light's cube map (`map.kind = "cube"`) is
//! handled as docs/validation.md describes: the home face, then re-projection of samples
//! that leave it. [`Variant`] plants the usual GPU bugs, to show that
//! `rsm compare` catches them.

// Written the way a shader reads: index loops over the three channels, and comparisons
// negated on purpose so that NaN takes the "contributes nothing" branch.
#![allow(clippy::needless_range_loop, clippy::neg_cmp_op_on_partial_ord)]

use std::collections::HashMap;
use std::path::Path;

use serde_json::Value;

/// Which gather to run: the correct one, or one with a typical bug planted.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Variant {
    /// As docs/validation.md says.
    Correct,
    /// The texel's `1/pi` left out (the paper's printed formula): `pi` times too bright.
    MissingInvPi,
    /// The `paper` weights (`w ~ xi1^2`, normalised to `pi R^2`) in place of the exported ones.
    PaperWeights,
    /// Texel chosen by rounding, `floor(s N + o + 0.5)`: half a texel off.
    HalfTexel,
}

impl Variant {
    /// Parses `correct`, `missing-inv-pi`, `paper-weights` or `half-texel`.
    pub fn from_name(name: &str) -> Option<Variant> {
        match name {
            "correct" => Some(Variant::Correct),
            "missing-inv-pi" => Some(Variant::MissingInvPi),
            "paper-weights" => Some(Variant::PaperWeights),
            "half-texel" => Some(Variant::HalfTexel),
            _ => None,
        }
    }
}

/// The order in which a receiver's samples are summed (f32 addition is not associative, so
/// the order decides the last bits).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Order {
    /// One running sum, samples in the pattern's order: the obvious shader loop.
    Sequential,
    /// The reference's order (docs/validation.md): eight partial sums, lane `l` taking
    /// samples `l, l + 8, ...`, added as `((l0 + l1) + (l2 + l3)) + ((l4 + l5) + (l6 + l7))`.
    /// Reproduces `S` to the bit.
    Lanes8,
}

/// The gathered image: linear RGB radiance, row-major, row 0 at the top.
pub struct Gathered {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `width * height` pixels.
    pub pixels: Vec<[f32; 3]>,
}

/// Every channel of an EXR file by name.
/// Channel name to values, row-major.
type Channels = HashMap<String, Vec<f32>>;

fn read_exr(path: &Path) -> Result<(usize, usize, Channels), String> {
    let image = exr::prelude::read_all_flat_layers_from_file(path)
        .map_err(|e| format!("{}: {e}", path.display()))?;
    let mut channels = HashMap::new();
    let (mut w, mut h) = (0, 0);
    for layer in &image.layer_data {
        w = layer.size.width();
        h = layer.size.height();
        for c in &layer.channel_data.list {
            channels.insert(c.name.to_string(), c.sample_data.values_as_f32().collect());
        }
    }
    Ok((w, h, channels))
}

fn channel<'a>(set: &'a Channels, name: &str, file: &str) -> Result<&'a [f32], String> {
    set.get(name)
        .map(Vec::as_slice)
        .ok_or_else(|| format!("{file}: no channel {name}"))
}

fn vec3s(set: &Channels, layer: &str, s: [&str; 3], file: &str) -> Result<Vec<[f32; 3]>, String> {
    let a = channel(set, &format!("{layer}.{}", s[0]), file)?;
    let b = channel(set, &format!("{layer}.{}", s[1]), file)?;
    let c = channel(set, &format!("{layer}.{}", s[2]), file)?;
    Ok((0..a.len()).map(|k| [a[k], b[k], c[k]]).collect())
}

fn number(v: &Value, path: &[&str]) -> Result<f64, String> {
    let mut cur = v;
    for p in path {
        cur = &cur[*p];
    }
    cur.as_f64()
        .ok_or_else(|| format!("params.json: no number at {}", path.join(".")))
}

fn matrix(v: &Value) -> Result<[f32; 16], String> {
    let a = v
        .as_array()
        .filter(|a| a.len() == 16)
        .ok_or("params.json: a matrix is not 16 numbers")?;
    let mut m = [0f32; 16];
    for (k, x) in a.iter().enumerate() {
        m[k] = x
            .as_f64()
            .ok_or("params.json: a matrix entry is not a number")? as f32;
    }
    Ok(m)
}

fn dot(a: [f32; 3], b: [f32; 3]) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// One face of a cube map, from `params.json`'s `map.faces`.
struct CubeFace {
    view_projection: [f32; 16],
    axis: [f32; 3],
    s: [f32; 3],
    t: [f32; 3],
}

/// A point light's cube: its position and six faces.
struct Cube {
    origin: [f32; 3],
    faces: Vec<CubeFace>,
}

fn vector(v: &Value, what: &str) -> Result<[f32; 3], String> {
    let a = v
        .as_array()
        .filter(|a| a.len() == 3)
        .ok_or_else(|| format!("params.json: {what} is not 3 numbers"))?;
    let mut out = [0f32; 3];
    for (k, x) in a.iter().enumerate() {
        out[k] =
            x.as_f64()
                .ok_or_else(|| format!("params.json: {what} is not 3 numbers"))? as f32;
    }
    Ok(out)
}

fn cube_faces(light: &Value) -> Result<Cube, String> {
    let faces = light["map"]["faces"]
        .as_array()
        .filter(|f| f.len() == 6)
        .ok_or("params.json: a cube map without six faces")?;
    Ok(Cube {
        origin: vector(&light["origin"], "origin")?,
        faces: faces
            .iter()
            .map(|f| {
                Ok(CubeFace {
                    view_projection: matrix(&f["view_projection"])?,
                    axis: vector(&f["axis"], "a face's axis")?,
                    s: vector(&f["s_direction"], "a face's s_direction")?,
                    t: vector(&f["t_direction"], "a face's t_direction")?,
                })
            })
            .collect::<Result<_, String>>()?,
    })
}

/// The face of direction `d` (docs/validation.md): the largest component, ties to x, then
/// y, then z; positive when `>= 0`. `None` for a zero direction.
fn face_of(d: [f32; 3]) -> Option<usize> {
    let a = d.map(f32::abs);
    let (axis, v) = if a[0] >= a[1] && a[0] >= a[2] {
        (0, d[0])
    } else if a[1] >= a[2] {
        (1, d[1])
    } else {
        (2, d[2])
    };
    if !(v != 0.0) {
        return None;
    }
    Some(2 * axis + usize::from(v < 0.0))
}

/// The texel (face-major index) that the point `(qs, qt)` (texels) of face `f`'s plane
/// reads: inside the face directly, outside by re-projection; and `m^3`, the divisor of
/// the sample's weight (`m = max(|u|, |v|)`: the neighbouring face's texels per unit area
/// of this plane are `1 / m^3`; 1 inside the face).
fn cube_texel(cube: &Cube, f: usize, qs: f32, qt: f32, size: usize) -> Option<(usize, f32)> {
    let n = size as f32;
    let fi = qs.floor();
    let fj = qt.floor();
    if fi >= 0.0 && fj >= 0.0 && fi < n && fj < n {
        return Some((f * size * size + fj as usize * size + fi as usize, 1.0));
    }
    let (u, v) = (2.0 * qs / n - 1.0, 2.0 * qt / n - 1.0);
    if !(u.is_finite() && v.is_finite()) {
        return None;
    }
    let face = &cube.faces[f];
    let d: [f32; 3] = std::array::from_fn(|c| face.axis[c] + face.s[c] * u + face.t[c] * v);
    let g = face_of(d)?;
    let h = &cube.faces[g];
    let m = dot(d, h.axis);
    let (sc, tc) = (dot(d, h.s) / m, dot(d, h.t) / m);
    let last = (size - 1) as f32;
    let i = ((sc + 1.0) * 0.5 * n).floor().clamp(0.0, last) as usize;
    let j = ((tc + 1.0) * 0.5 * n).floor().clamp(0.0, last) as usize;
    let m = u.abs().max(v.abs()).max(1.0);
    Some((g * size * size + j * size + i, m * m * m))
}

struct LightMap {
    cube: Option<Cube>,
    view_projection: [f32; 16],
    position: Vec<[f32; 3]>,
    normal: Vec<[f32; 3]>,
    flux: Vec<[f32; 3]>,
}

/// Runs the gather on the export in `dir`.
///
/// # Errors
///
/// A message naming the file when one is missing or malformed, or when the export's
/// estimator is not a sampled one (`paper`, `unbiased`).
pub fn gather(dir: &Path, variant: Variant) -> Result<Gathered, String> {
    gather_in_order(dir, variant, Order::Sequential)
}

/// [`gather`] with the samples summed in `order`.
///
/// # Errors
///
/// As [`gather`].
pub fn gather_in_order(dir: &Path, variant: Variant, order: Order) -> Result<Gathered, String> {
    let text = std::fs::read_to_string(dir.join("params.json"))
        .map_err(|e| format!("params.json: {e}"))?;
    let params: Value = serde_json::from_str(&text).map_err(|e| format!("params.json: {e}"))?;
    let estimator = params["gather"]["estimator"].as_str().unwrap_or("");
    if estimator != "paper" && estimator != "unbiased" {
        return Err(format!("estimator `{estimator}` is not a sampled one"));
    }
    let size = number(&params, &["rsm", "size"])? as usize;
    let d_min = number(&params, &["gather", "min_distance"])? as f32;
    let coincident = number(&params, &["gather", "coincident_distance"])? as f32;
    let radius = number(&params, &["gather", "radius_texels"])?;

    // The pattern: (o.x, o.y, w, 0) little-endian f32 quadruples.
    let bytes = std::fs::read(dir.join("pattern.bin")).map_err(|e| format!("pattern.bin: {e}"))?;
    if bytes.len() % 16 != 0 {
        return Err("pattern.bin: not a whole number of 16-byte samples".into());
    }
    let f = |k: usize| f32::from_le_bytes([bytes[k], bytes[k + 1], bytes[k + 2], bytes[k + 3]]);
    let mut pattern: Vec<(f32, f32, f32)> = (0..bytes.len() / 16)
        .map(|s| (f(16 * s), f(16 * s + 4), f(16 * s + 8)))
        .collect();
    if variant == Variant::PaperWeights {
        // xi1 = |o| / R, w = pi R^2 xi1^2 / sum xi1^2 = pi R^2 |o|^2 / sum |o|^2.
        let r2: Vec<f64> = pattern
            .iter()
            .map(|&(x, y, _)| f64::from(x).powi(2) + f64::from(y).powi(2))
            .collect();
        let total: f64 = r2.iter().sum();
        let area = std::f64::consts::PI * radius * radius;
        for (p, r) in pattern.iter_mut().zip(&r2) {
            p.2 = (area * r / total) as f32;
        }
    }

    let mut lights = Vec::new();
    for light in params["lights"]
        .as_array()
        .ok_or("params.json: no lights")?
    {
        let file = light["rsm_file"]
            .as_str()
            .ok_or("params.json: a light has no rsm_file")?;
        let cube = if light["map"]["kind"].as_str() == Some("cube") {
            Some(cube_faces(light)?)
        } else {
            None
        };
        let rows = if cube.is_some() { 6 * size } else { size };
        let (w, h, set) = read_exr(&dir.join(file))?;
        if w != size || h != rows {
            return Err(format!("{file}: {w}x{h}, expected {size}x{rows}"));
        }
        lights.push(LightMap {
            cube,
            view_projection: matrix(&light["view_projection"])?,
            position: vec3s(&set, "position", ["X", "Y", "Z"], file)?,
            normal: vec3s(&set, "normal", ["X", "Y", "Z"], file)?,
            flux: vec3s(&set, "flux", ["R", "G", "B"], file)?,
        });
    }

    let (width, height, g) = read_exr(&dir.join("gbuffer.exr"))?;
    let position = vec3s(&g, "position", ["X", "Y", "Z"], "gbuffer.exr")?;
    let normal = vec3s(&g, "normal", ["X", "Y", "Z"], "gbuffer.exr")?;
    let albedo = vec3s(&g, "albedo", ["R", "G", "B"], "gbuffer.exr")?;
    let coverage = channel(&g, "coverage.Z", "gbuffer.exr")?;

    let inv_pi = 1.0 / std::f32::consts::PI;
    let texel_inv_pi = if variant == Variant::MissingInvPi {
        1.0
    } else {
        inv_pi
    };
    let shift = if variant == Variant::HalfTexel {
        0.5
    } else {
        0.0
    };
    let n_f = size as f32;
    let mut pixels = vec![[0f32; 3]; width * height];
    for (k, out) in pixels.iter_mut().enumerate() {
        if coverage[k] == 0.0 {
            continue;
        }
        let (x, n, rho) = (position[k], normal[k], albedo[k]);
        for light in &lights {
            // A cube map: the face the receiver's direction falls in.
            let home = match &light.cube {
                Some(cube) => {
                    let d: [f32; 3] = std::array::from_fn(|c| x[c] - cube.origin[c]);
                    let Some(f) = face_of(d) else { continue };
                    Some(f)
                }
                None => None,
            };
            let m = match (&light.cube, home) {
                (Some(cube), Some(f)) => &cube.faces[f].view_projection,
                _ => &light.view_projection,
            };
            // clip = M (x, 1), M column-major: element (r, c) at 4 c + r.
            let clip: [f32; 4] = std::array::from_fn(|r| {
                m[r] * x[0] + m[4 + r] * x[1] + m[8 + r] * x[2] + m[12 + r]
            });
            if !(clip[3] > 0.0) || clip.iter().any(|c| !c.is_finite()) {
                continue;
            }
            let s = 0.5 * (clip[0] / clip[3] + 1.0);
            let t = 0.5 * (1.0 - clip[1] / clip[3]);
            let (cs, ct) = (s * n_f, t * n_f);
            let mut lanes = [[0f32; 3]; 8];
            for (k, &(ox, oy, w)) in pattern.iter().enumerate() {
                let e = match order {
                    Order::Sequential => &mut lanes[0],
                    Order::Lanes8 => &mut lanes[k % 8],
                };
                let (p, w) = if let (Some(cube), Some(f)) = (&light.cube, home) {
                    match cube_texel(cube, f, cs + ox + shift, ct + oy + shift, size) {
                        Some((p, m3)) => (p, if m3 == 1.0 { w } else { w / m3 }),
                        None => continue,
                    }
                } else {
                    let fi = (cs + ox + shift).floor();
                    let fj = (ct + oy + shift).floor();
                    if !(fi >= 0.0 && fj >= 0.0 && fi < n_f && fj < n_f) {
                        continue;
                    }
                    (fj as usize * size + fi as usize, w)
                };
                let (xp, np) = (light.position[p], light.normal[p]);
                let d = [x[0] - xp[0], x[1] - xp[1], x[2] - xp[2]];
                let d2 = dot(d, d);
                if !(d2 > coincident * coincident) {
                    continue;
                }
                let cos_p = dot(np, d).max(0.0);
                let cos_x = (-dot(n, d)).max(0.0);
                let den = d2.max(d_min * d_min);
                let geometry = cos_p * cos_x / (den * den);
                let wg = w * geometry;
                for c in 0..3 {
                    e[c] += light.flux[p][c] * texel_inv_pi * wg;
                }
            }
            let l = &lanes;
            let e: [f32; 3] = std::array::from_fn(|c| {
                ((l[0][c] + l[1][c]) + (l[2][c] + l[3][c]))
                    + ((l[4][c] + l[5][c]) + (l[6][c] + l[7][c]))
            });
            for c in 0..3 {
                out[c] += rho[c] * e[c] * inv_pi;
            }
        }
    }
    Ok(Gathered {
        width: width as u32,
        height: height as u32,
        pixels,
    })
}
