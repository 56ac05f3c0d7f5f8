//! Two RSM or two G-buffer exports compared layer by layer: is the RSM pass (or the
//! G-buffer pass) wrong, before any gather?
//!
//! A file is an **RSM export** when it has the layers `position.X/Y/Z`, `normal.X/Y/Z` and
//! `flux.R/G/B`, a **G-buffer export** when it has `position`, `normal` and `albedo.R/G/B`
//! (the layers `rsm export` writes, [`crate::export::import`]); `depth.Z` is compared when
//! both files have it. A texel is *covered* when its normal is not zero (a G-buffer's
//! `coverage.Z`, where present, says it instead). An RSM `N` wide and `6N` tall is a cube
//! map: its six faces are kept apart (a texel's neighbours are in its own face).
//!
//! # Per layer, and the tolerances ([`LayerTolerances`])
//!
//! | layer | difference of a texel | a texel *differs* when (defaults) |
//! | --- | --- | --- |
//! | `coverage` | covered in one file only | always |
//! | `position` | `|a - b|`, m | `> 1e-4 L`, `L` the scene size: the diagonal of the bounding box of both files' covered positions |
//! | `normal` | the angle between `a` and `b`, degrees | `> 0.5` |
//! | `depth` | `|a - b|`, m | `> 1e-4 L` |
//! | `flux` | `max_c |a_c - b_c|`, W | `> 1e-3 |b_c| + 1e-6 max(b)` for some channel `c` (`max(b)` the reference's largest flux component) |
//! | `albedo` | `max_c |a_c - b_c|` | `> 4e-3` (one 8-bit code value) for some channel |
//!
//! Every layer but `coverage` is compared on the texels covered in both files.
//!
//! # Silhouettes
//!
//! Two correct rasterizers agree to float precision at every texel centre inside a
//! surface and may legitimately differ where the surface seen changes between neighbouring
//! texels: which side of an edge a centre falls on depends on the fill rule and on the last
//! bit of the edge function. A texel is a **silhouette** texel when, in the *reference*, its
//! 3x3 neighbourhood (clipped to the image, or to its cube face) holds a texel `q` with
//!
//! * a coverage other than the centre `p`'s (an empty texel next to a covered one), or
//! * both covered and a step off `p`'s tangent plane, `|n_p . (x_q - x_p)| > ` the position
//!   tolerance (a depth discontinuity: another surface behind or in front), or
//! * both covered and normals more than the normal tolerance apart (another triangle at a
//!   crease, or a curved surface tessellated coarsely for the map's texels).
//!
//! Every other texel is **interior**. Each layer's counts are given for both classes; the
//! verdict fails only on interior texels (a differing silhouette texel is reported, not
//! judged). On smooth curved surfaces whose normal turns by more than the normal
//! tolerance from one texel to the next, texels count as silhouette, and a difference
//! there is not judged. The silhouettes are the reference's alone, so that a candidate
//! cannot excuse its own errors: noisy normals or a hole of one texel in the candidate are
//! interior differences wherever the reference is smooth.

use std::path::Path;

use glam::Vec3;
use serde::Serialize;

use crate::error::{Error, Result};
use crate::image::exr::{self, ChannelSet};

/// What kind of buffer a file holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum BufferKind {
    /// An RSM: `position`, `normal`, `flux` (and `depth`).
    Rsm,
    /// A G-buffer: `position`, `normal`, `albedo` (and `depth`, `coverage`).
    GBuffer,
}

impl BufferKind {
    /// `RSM` or `G-buffer`.
    pub fn name(self) -> &'static str {
        match self {
            BufferKind::Rsm => "RSM",
            BufferKind::GBuffer => "G-buffer",
        }
    }
}

/// One RSM or G-buffer file's layers.
#[derive(Clone, Debug)]
pub struct Buffers {
    /// RSM or G-buffer.
    pub kind: BufferKind,
    /// Width, texels.
    pub width: u32,
    /// Height, texels (`6 N` for a cube map).
    pub height: u32,
    /// Rows per face: `height`, or `width` for a cube map (an RSM `N x 6N`).
    pub face_rows: u32,
    /// Whether each texel sees a surface.
    pub covered: Vec<bool>,
    /// Positions, metres.
    pub position: Vec<Vec3>,
    /// Normals (unit where covered).
    pub normal: Vec<Vec3>,
    /// Linear depth, metres, when the file has `depth.Z`.
    pub depth: Option<Vec<f32>>,
    /// The RSM's `flux`, W, or the G-buffer's `albedo`.
    pub radiometry: Vec<Vec3>,
}

/// The kind of buffer `set`'s layer names say, if any.
pub fn detect(set: &ChannelSet) -> Option<BufferKind> {
    let has = |names: &[&str]| names.iter().all(|n| set.get(n).is_some());
    if !has(&[
        "position.X",
        "position.Y",
        "position.Z",
        "normal.X",
        "normal.Y",
        "normal.Z",
    ]) {
        return None;
    }
    if has(&["flux.R", "flux.G", "flux.B"]) {
        Some(BufferKind::Rsm)
    } else if has(&["albedo.R", "albedo.G", "albedo.B"]) {
        Some(BufferKind::GBuffer)
    } else {
        None
    }
}

/// Whether `path` is an EXR file holding an RSM or G-buffer export (by its layer names).
/// Reads the file.
///
/// # Errors
///
/// As [`exr::read_channels`] for an EXR that cannot be read. A file that is not an EXR
/// is `Ok(false)`.
pub fn is_buffer_export(path: &Path) -> Result<bool> {
    if !crate::compare::is_exr(path)? {
        return Ok(false);
    }
    Ok(detect(&exr::read_channels(path)?).is_some())
}

/// The buffers of the channels `set`.
///
/// # Errors
///
/// [`Error::Image`] naming the file when its layers are neither an RSM's nor a
/// G-buffer's (the channels present listed).
pub fn from_channels(set: &ChannelSet) -> Result<Buffers> {
    let kind = detect(set).ok_or_else(|| Error::Image {
        path: set.path.clone(),
        message: format!(
            "is neither an RSM export (position, normal, flux) nor a G-buffer export \
             (position, normal, albedo); channels present: {}",
            set.names().join(", ")
        ),
    })?;
    let position = set.xyz("position")?;
    let normal = set.xyz("normal")?;
    let radiometry = match kind {
        BufferKind::Rsm => set.rgb(Some("flux"))?.pixels,
        BufferKind::GBuffer => set.rgb(Some("albedo"))?.pixels,
    };
    let covered = match (kind, set.get("coverage.Z")) {
        (BufferKind::GBuffer, Some(c)) => c.iter().map(|&v| v > 0.5).collect(),
        _ => normal.iter().map(|&n| n != Vec3::ZERO).collect(),
    };
    let cube = kind == BufferKind::Rsm && set.height == 6 * set.width && set.width > 0;
    Ok(Buffers {
        kind,
        width: set.width,
        height: set.height,
        face_rows: if cube { set.width } else { set.height },
        covered,
        position,
        normal,
        depth: set.get("depth.Z").map(<[f32]>::to_vec),
        radiometry,
    })
}

/// Reads an RSM or G-buffer export.
///
/// # Errors
///
/// As [`exr::read_channels`] and [`from_channels`].
pub fn read(path: &Path) -> Result<Buffers> {
    from_channels(&exr::read_channels(path)?)
}

/// When a texel differs; the defaults of the [module documentation](self).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct LayerTolerances {
    /// Position and depth tolerance as a fraction of the scene size `L`. Default `1e-4`.
    pub position_of_scene: f32,
    /// Normal tolerance, degrees. Default `0.5`.
    pub normal_degrees: f32,
    /// Flux tolerance relative to the reference's value. Default `1e-3`.
    pub flux_rel: f32,
    /// Flux tolerance's absolute part, as a fraction of the reference's largest flux
    /// component. Default `1e-6`.
    pub flux_of_max: f32,
    /// Albedo tolerance, absolute. Default `4e-3`.
    pub albedo_abs: f32,
}

impl Default for LayerTolerances {
    fn default() -> Self {
        LayerTolerances {
            position_of_scene: 1e-4,
            normal_degrees: 0.5,
            flux_rel: 1e-3,
            flux_of_max: 1e-6,
            albedo_abs: 4e-3,
        }
    }
}

/// One differing texel.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Difference {
    /// The layer.
    pub layer: &'static str,
    /// Column.
    pub i: u32,
    /// Row from the top (of the whole image; a cube map's face is `j / N`).
    pub j: u32,
    /// The difference, in the layer's unit.
    pub difference: f64,
    /// Whether the texel is a silhouette texel.
    pub silhouette: bool,
}

/// Counts and sizes of one class of texels (interior or silhouette) for one layer.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct ClassFigures {
    /// Texels compared.
    pub compared: usize,
    /// Texels that differ beyond the tolerance.
    pub differing: usize,
    /// The largest difference (0 when none compared).
    pub max_difference: f64,
    /// The mean difference over the texels compared (0 when none).
    pub mean_difference: f64,
}

/// One layer's figures.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LayerFigures {
    /// `coverage`, `position`, `normal`, `depth`, `flux` or `albedo`.
    pub layer: &'static str,
    /// The unit of the differences.
    pub unit: &'static str,
    /// The tolerance, in words.
    pub tolerance: String,
    /// Interior texels.
    pub interior: ClassFigures,
    /// Silhouette texels.
    pub silhouette: ClassFigures,
}

/// The comparison of two buffers.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LayersReport {
    /// RSM or G-buffer.
    pub kind: BufferKind,
    /// Width, texels.
    pub width: u32,
    /// Height, texels.
    pub height: u32,
    /// The scene size `L`, metres.
    pub scene_size: f64,
    /// The tolerances.
    pub tolerances: LayerTolerances,
    /// Silhouette texels.
    pub silhouette_texels: usize,
    /// Interior texels.
    pub interior_texels: usize,
    /// Per layer.
    pub layers: Vec<LayerFigures>,
    /// The first differing interior texels (at most [`MAX_LOCATIONS`]), layer by layer.
    pub first_interior: Vec<Difference>,
    /// The first differing silhouette texels (at most [`MAX_LOCATIONS`]).
    pub first_silhouette: Vec<Difference>,
    /// `true` when no interior texel differs in any layer.
    pub passed: bool,
    /// Per texel, row-major: whether it is a silhouette texel (not in the JSON).
    #[serde(skip)]
    pub silhouette: Vec<bool>,
}

/// How many differing texels of each class a report locates.
pub const MAX_LOCATIONS: usize = 10;

/// Which texels are silhouette texels in `b` (see the [module documentation](self)):
/// `position_tol` metres, `normal_cos` the cosine of the normal tolerance.
pub fn silhouettes(b: &Buffers, position_tol: f32, normal_cos: f32) -> Vec<bool> {
    let (w, h) = (b.width as i64, b.height as i64);
    let face = i64::from(b.face_rows.max(1));
    let mut out = vec![false; b.covered.len()];
    for j in 0..h {
        let f0 = (j / face) * face;
        for i in 0..w {
            let p = (j * w + i) as usize;
            'neighbours: for dj in -1..=1 {
                for di in -1..=1 {
                    let (qi, qj) = (i + di, j + dj);
                    if (di == 0 && dj == 0) || qi < 0 || qi >= w || qj < f0 || qj >= f0 + face {
                        continue;
                    }
                    let q = (qj * w + qi) as usize;
                    let edge = if b.covered[p] != b.covered[q] {
                        true
                    } else if b.covered[p] {
                        let (np, nq) = (b.normal[p], b.normal[q]);
                        let step = np.dot(b.position[q] - b.position[p]).abs();
                        !within(f64::from(step), f64::from(position_tol))
                            || !within(
                                f64::from(normal_cos * np.length() * nq.length()),
                                f64::from(np.dot(nq)),
                            )
                    } else {
                        false
                    };
                    if edge {
                        out[p] = true;
                        break 'neighbours;
                    }
                }
            }
        }
    }
    out
}

/// `a <= b`, false when either is NaN (a NaN difference is a difference).
fn within(a: f64, b: f64) -> bool {
    a <= b
}

/// The diagonal of the bounding box of the covered, finite positions of `a` and `b`
/// (1 m when there are none).
fn scene_size(a: &Buffers, b: &Buffers) -> f64 {
    let mut lo = Vec3::splat(f32::INFINITY);
    let mut hi = Vec3::splat(f32::NEG_INFINITY);
    for buf in [a, b] {
        for (x, &c) in buf.position.iter().zip(&buf.covered) {
            if c && x.is_finite() {
                lo = lo.min(*x);
                hi = hi.max(*x);
            }
        }
    }
    let d = f64::from((hi - lo).length());
    if d.is_finite() && d > 0.0 { d } else { 1.0 }
}

/// Compares `candidate` with `reference` layer by layer.
///
/// # Errors
///
/// [`Error::Parameter`] when the two are not of the same kind or size (both named), or
/// when a tolerance is negative or not finite.
pub fn compare_layers(
    candidate: &Buffers,
    reference: &Buffers,
    tolerances: &LayerTolerances,
) -> Result<LayersReport> {
    if candidate.kind != reference.kind {
        return Err(Error::parameter(
            "CANDIDATE",
            format!(
                "is an {} export, the reference a {} export",
                candidate.kind.name(),
                reference.kind.name()
            ),
        ));
    }
    if (candidate.width, candidate.height) != (reference.width, reference.height) {
        return Err(Error::parameter(
            "CANDIDATE",
            format!(
                "is {}x{}, the reference {}x{}",
                candidate.width, candidate.height, reference.width, reference.height
            ),
        ));
    }
    let t = tolerances;
    if ![
        t.position_of_scene,
        t.normal_degrees,
        t.flux_rel,
        t.flux_of_max,
        t.albedo_abs,
    ]
    .iter()
    .all(|v| v.is_finite() && *v >= 0.0)
    {
        return Err(Error::parameter(
            "tolerances",
            "every layer tolerance must be finite and >= 0",
        ));
    }
    let size = scene_size(candidate, reference);
    let pos_tol = (f64::from(t.position_of_scene) * size) as f32;
    let normal_cos = t.normal_degrees.to_radians().cos();
    let silhouette = silhouettes(reference, pos_tol, normal_cos);
    let flux_max = reference
        .radiometry
        .iter()
        .zip(&reference.covered)
        .filter(|(_, c)| **c)
        .map(|(v, _)| v.max_element())
        .filter(|v| v.is_finite())
        .fold(0.0f32, f32::max);

    let w = reference.width;
    let n = reference.covered.len();
    let mut layers = Vec::new();
    let mut first_interior = Vec::new();
    let mut first_silhouette = Vec::new();
    // Each layer: per texel, `Some((difference, differs))` where compared.
    let mut layer = |name: &'static str,
                     unit: &'static str,
                     tolerance: String,
                     f: &dyn Fn(usize) -> Option<(f64, bool)>| {
        let mut fig = [ClassFigures::default(), ClassFigures::default()];
        for (k, &s) in silhouette.iter().enumerate() {
            let Some((d, differs)) = f(k) else { continue };
            let c = &mut fig[usize::from(s)];
            c.compared += 1;
            c.mean_difference += d;
            if d.is_nan() || d > c.max_difference {
                c.max_difference = d;
            }
            if differs {
                c.differing += 1;
                let list = if s {
                    &mut first_silhouette
                } else {
                    &mut first_interior
                };
                if list.len() < MAX_LOCATIONS {
                    list.push(Difference {
                        layer: name,
                        i: k as u32 % w,
                        j: k as u32 / w,
                        difference: d,
                        silhouette: s,
                    });
                }
            }
        }
        for c in &mut fig {
            if c.compared > 0 {
                c.mean_difference /= c.compared as f64;
            }
        }
        let [interior, silhouette] = fig;
        layers.push(LayerFigures {
            layer: name,
            unit,
            tolerance,
            interior,
            silhouette,
        });
    };
    let (a, b) = (candidate, reference);
    let both = |k: usize| a.covered[k] && b.covered[k];
    layer(
        "coverage",
        "texels",
        "covered in one file only".into(),
        &|k| {
            let d = a.covered[k] != b.covered[k];
            Some((f64::from(u8::from(d)), d))
        },
    );
    layer(
        "position",
        "m",
        format!("|a - b| > {pos_tol:.3e} m ({} of L)", t.position_of_scene),
        &|k| {
            both(k).then(|| {
                let d = f64::from((a.position[k] - b.position[k]).length());
                (d, !within(d, f64::from(pos_tol)))
            })
        },
    );
    layer(
        "normal",
        "degrees",
        format!("angle > {} degrees", t.normal_degrees),
        &|k| {
            both(k).then(|| {
                let (x, y) = (a.normal[k].as_dvec3(), b.normal[k].as_dvec3());
                let d = x.cross(y).length().atan2(x.dot(y)).to_degrees();
                (d, !within(d, f64::from(t.normal_degrees)))
            })
        },
    );
    if let (Some(da), Some(db)) = (&a.depth, &b.depth) {
        layer("depth", "m", format!("|a - b| > {pos_tol:.3e} m"), &|k| {
            both(k).then(|| {
                let d = (f64::from(da[k]) - f64::from(db[k])).abs();
                (d, !within(d, f64::from(pos_tol)))
            })
        });
    }
    match a.kind {
        BufferKind::Rsm => {
            let floor = t.flux_of_max * flux_max;
            layer(
                "flux",
                "W",
                format!(
                    "|a - b| > {} |b| + {floor:.3e} W in some channel",
                    t.flux_rel
                ),
                &|k| {
                    both(k).then(|| {
                        let (x, y) = (a.radiometry[k], b.radiometry[k]);
                        let d = (x - y).abs();
                        let tol = y.abs() * t.flux_rel + Vec3::splat(floor);
                        let differs = !(d.cmple(tol).all());
                        (f64::from(d.max_element()), differs || !x.is_finite())
                    })
                },
            );
        }
        BufferKind::GBuffer => {
            layer(
                "albedo",
                "",
                format!("|a - b| > {} in some channel", t.albedo_abs),
                &|k| {
                    both(k).then(|| {
                        let d = (a.radiometry[k] - b.radiometry[k]).abs();
                        let differs = !(d.cmple(Vec3::splat(t.albedo_abs)).all()) || !d.is_finite();
                        (f64::from(d.max_element()), differs)
                    })
                },
            );
        }
    }
    let silhouette_texels = silhouette.iter().filter(|&&s| s).count();
    let passed = layers.iter().all(|l| l.interior.differing == 0);
    Ok(LayersReport {
        kind: reference.kind,
        width: reference.width,
        height: reference.height,
        scene_size: size,
        tolerances: *tolerances,
        silhouette_texels,
        interior_texels: n - silhouette_texels,
        layers,
        first_interior,
        first_silhouette,
        passed,
        silhouette,
    })
}

impl LayersReport {
    /// The report as JSON (the `--json` of `rsm compare`).
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"))
    }

    /// A human-readable summary, ending with `PASS` or `FAIL`.
    pub fn summary(&self) -> String {
        let mut s = format!(
            "layer by layer: two {} exports, {}x{}; scene size L = {:.4} m\n\
             texels: {} interior, {} silhouette (reported apart, not judged)\n",
            self.kind.name(),
            self.width,
            self.height,
            self.scene_size,
            self.interior_texels,
            self.silhouette_texels
        );
        s += &format!(
            "  {:<9} {:>17} {:>12} {:>12}   {:>17} {:>12}   tolerance\n",
            "layer", "interior differ", "max", "mean", "silhouette differ", "max"
        );
        for l in &self.layers {
            s += &format!(
                "  {:<9} {:>8} of {:>6} {:>12.4e} {:>12.4e}   {:>8} of {:>6} {:>12.4e}   {}{}\n",
                l.layer,
                l.interior.differing,
                l.interior.compared,
                l.interior.max_difference,
                l.interior.mean_difference,
                l.silhouette.differing,
                l.silhouette.compared,
                l.silhouette.max_difference,
                l.tolerance,
                if l.unit.is_empty() || l.unit == "texels" {
                    String::new()
                } else {
                    format!(" (differences in {})", l.unit)
                }
            );
        }
        for d in &self.first_interior {
            s += &format!(
                "  interior {} differs at texel ({}, {}): {:.4e}\n",
                d.layer, d.i, d.j, d.difference
            );
        }
        s += if self.passed { "PASS" } else { "FAIL" };
        s
    }
}
