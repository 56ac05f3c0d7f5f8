//! Reading what `rsm export` wrote (docs/validation.md documents every file): the parameters,
//! the RSM of each light, the camera's G-buffer and the sample pattern, checked for
//! consistency and laid out as the GPU wants them (four `f32` per texel and per pixel).
//!
//! Like `examples/independent_gather`, this reads nothing but the exported files; it uses
//! the reference crate only for its EXR reader (whose errors name the file and list the
//! channels present).

use std::path::{Path, PathBuf};

use rsm_reference::image::exr;
use serde_json::Value;

use crate::error::{Error, Result};

/// The `params.json` format version this crate reads.
pub const FORMAT_VERSION: u64 = 1;

/// A sampled estimator: the two the GPU gather implements (they differ only in the weights).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Estimator {
    /// `w_k = 2 pi R^2 xi1_k / K` (the default of `rsm`).
    Unbiased,
    /// The paper's `w_k = pi R^2 xi1_k^2 / sum_j xi1_j^2`.
    Paper,
}

impl Estimator {
    /// Parses `unbiased` or `paper` (the names of `rsm --estimator`).
    pub fn from_name(name: &str) -> Option<Estimator> {
        match name {
            "unbiased" => Some(Estimator::Unbiased),
            "paper" => Some(Estimator::Paper),
            _ => None,
        }
    }

    /// The name, as `from_name` takes it.
    pub fn name(self) -> &'static str {
        match self {
            Estimator::Unbiased => "unbiased",
            Estimator::Paper => "paper",
        }
    }
}

/// One light's reflective shadow map.
#[derive(Clone, Debug, PartialEq)]
pub struct LightMap {
    /// The light's `view_projection` matrix, column-major (element (r, c) at `4 c + r`).
    pub view_projection: [f32; 16],
    /// `x_p` (m) per texel, row-major, row 0 at the top; `w` unused (0).
    pub position: Vec<[f32; 4]>,
    /// `n_p` per texel (zero for empty texels); `w` unused (0).
    pub normal: Vec<[f32; 4]>,
    /// `Phi_p` (W, *not* divided by pi) per texel, RGB; `w` unused (0).
    pub flux: Vec<[f32; 4]>,
}

/// Everything the gather reads, from one export directory.
#[derive(Clone, Debug, PartialEq)]
pub struct ExportedFrame {
    /// The export directory.
    pub dir: PathBuf,
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// G-buffer position `x` (m) per pixel, with `coverage.Z` (1 seen, 0 empty) in `w`.
    pub position: Vec<[f32; 4]>,
    /// G-buffer unit normal `n` per pixel; `w` unused (0).
    pub normal: Vec<[f32; 4]>,
    /// G-buffer albedo `rho` per pixel; `w` unused (0).
    pub albedo: Vec<[f32; 4]>,
    /// RSM side `N` in texels (`rsm.size`).
    pub map_size: u32,
    /// The lights' maps, in the export's order.
    pub lights: Vec<LightMap>,
    /// `pattern.bin`: per sample `(o.x, o.y, w, 0)`, offsets and weight in texels.
    pub pattern: Vec<[f32; 4]>,
    /// `xi1` of each sample (from `pattern.json`), to recompute the weights.
    pub xi1: Vec<f32>,
    /// The disc's radius `R` in texels (`gather.radius_texels`).
    pub radius_texels: f64,
    /// The estimator the export was made with (`gather.estimator`).
    pub estimator: Estimator,
    /// `d_min` (m; 0 without a guard), `gather.min_distance`.
    pub min_distance: f32,
    /// Below this distance (m) a texel contributes nothing, `gather.coincident_distance`.
    pub coincident_distance: f32,
}

/// The value at `path` (`["gather", "samples"]`) of a JSON document, or an error naming
/// the file and the field.
fn field<'a>(doc: &'a Value, path: &[&str], file: &Path) -> Result<&'a Value> {
    let mut v = doc;
    for p in path {
        v = v
            .get(p)
            .ok_or_else(|| Error::export(file, format!("no field `{}`", path.join("."))))?;
    }
    Ok(v)
}

fn number(doc: &Value, path: &[&str], file: &Path) -> Result<f64> {
    field(doc, path, file)?
        .as_f64()
        .ok_or_else(|| Error::export(file, format!("field `{}` is not a number", path.join("."))))
}

fn count(doc: &Value, path: &[&str], file: &Path) -> Result<u64> {
    field(doc, path, file)?.as_u64().ok_or_else(|| {
        Error::export(
            file,
            format!("field `{}` is not a non-negative integer", path.join(".")),
        )
    })
}

fn text<'a>(doc: &'a Value, path: &[&str], file: &Path) -> Result<&'a str> {
    field(doc, path, file)?
        .as_str()
        .ok_or_else(|| Error::export(file, format!("field `{}` is not a string", path.join("."))))
}

fn read_json(path: &Path) -> Result<Value> {
    let text = std::fs::read_to_string(path).map_err(|e| rsm_reference::Error::read(path, e))?;
    serde_json::from_str(&text).map_err(|e| Error::export(path, format!("not valid JSON: {e}")))
}

/// The 16 numbers of a matrix field.
fn matrix(v: &Value, what: &str, file: &Path) -> Result<[f32; 16]> {
    let bad = || Error::export(file, format!("`{what}` is not an array of 16 numbers"));
    let a = v.as_array().filter(|a| a.len() == 16).ok_or_else(bad)?;
    let mut m = [0f32; 16];
    for (k, x) in a.iter().enumerate() {
        m[k] = x.as_f64().ok_or_else(bad)? as f32;
    }
    Ok(m)
}

/// Vectors (and optionally a fourth channel `w`, else 0) as `[x, y, z, w]` quadruples.
fn quads(xyz: &[glam::Vec3], w: Option<&[f32]>) -> Vec<[f32; 4]> {
    xyz.iter()
        .enumerate()
        .map(|(k, v)| [v.x, v.y, v.z, w.map_or(0.0, |w| w[k])])
        .collect()
}

/// Reads `pattern.bin`: `K` little-endian `(o.x, o.y, w, 0)` quadruples.
fn read_pattern(path: &Path) -> Result<Vec<[f32; 4]>> {
    let bytes = std::fs::read(path).map_err(|e| rsm_reference::Error::read(path, e))?;
    if bytes.len() % 16 != 0 {
        return Err(Error::export(
            path,
            format!(
                "{} bytes is not a whole number of 16-byte samples",
                bytes.len()
            ),
        ));
    }
    Ok(bytes
        .chunks_exact(16)
        .map(|s| {
            std::array::from_fn(|c| {
                f32::from_le_bytes([s[4 * c], s[4 * c + 1], s[4 * c + 2], s[4 * c + 3]])
            })
        })
        .collect())
}

/// Reads `xi1` of every sample from `pattern.json` (`samples[k] = [o.x, o.y, w, xi1, xi2]`).
fn read_xi1(path: &Path) -> Result<Vec<f32>> {
    let doc = read_json(path)?;
    let samples = field(&doc, &["samples"], path)?
        .as_array()
        .ok_or_else(|| Error::export(path, "field `samples` is not an array"))?;
    samples
        .iter()
        .enumerate()
        .map(|(k, s)| {
            s.get(3)
                .and_then(Value::as_f64)
                .map(|x| x as f32)
                .ok_or_else(|| {
                    Error::export(path, format!("samples[{k}] has no number xi1 at index 3"))
                })
        })
        .collect()
}

impl ExportedFrame {
    /// Reads the export in `dir`.
    ///
    /// # Errors
    ///
    /// [`Error::Reference`] for a file that cannot be read or an EXR without a channel
    /// (both name the file); [`Error::Export`] naming the file and field when
    /// `params.json` lacks a field, has another format version, names an estimator other
    /// than `paper` or `unbiased`, or when the files disagree with it (sizes, sample count).
    pub fn read(dir: &Path) -> Result<ExportedFrame> {
        let params_path = dir.join("params.json");
        let params = read_json(&params_path)?;
        let p = params_path.as_path();
        let version = count(&params, &["version"], p)?;
        if version != FORMAT_VERSION {
            return Err(Error::export(
                p,
                format!("format version {version}; this program reads version {FORMAT_VERSION}"),
            ));
        }
        let name = text(&params, &["gather", "estimator"], p)?;
        let estimator = Estimator::from_name(name).ok_or_else(|| {
            Error::export(
                p,
                format!(
                    "gather.estimator is `{name}`; the GPU gather runs the sampled estimators \
                     (`unbiased`, `paper`): export with --estimator unbiased or paper"
                ),
            )
        })?;
        let map_size = u32::try_from(count(&params, &["rsm", "size"], p)?)
            .map_err(|_| Error::export(p, "rsm.size is too large"))?;
        let samples = count(&params, &["gather", "samples"], p)?;
        let radius_texels = number(&params, &["gather", "radius_texels"], p)?;
        let min_distance = number(&params, &["gather", "min_distance"], p)? as f32;
        let coincident_distance = number(&params, &["gather", "coincident_distance"], p)? as f32;

        let pattern_path = dir.join("pattern.bin");
        let pattern = read_pattern(&pattern_path)?;
        if pattern.len() as u64 != samples {
            return Err(Error::export(
                &pattern_path,
                format!(
                    "{} samples, but params.json says gather.samples = {samples}",
                    pattern.len()
                ),
            ));
        }
        let xi_path = dir.join("pattern.json");
        let xi1 = read_xi1(&xi_path)?;
        if xi1.len() != pattern.len() {
            return Err(Error::export(
                &xi_path,
                format!(
                    "{} samples, but pattern.bin holds {}",
                    xi1.len(),
                    pattern.len()
                ),
            ));
        }

        let list = field(&params, &["lights"], p)?
            .as_array()
            .ok_or_else(|| Error::export(p, "field `lights` is not an array"))?;
        let mut lights = Vec::with_capacity(list.len());
        for (k, light) in list.iter().enumerate() {
            let file = light
                .get("rsm_file")
                .and_then(Value::as_str)
                .ok_or_else(|| Error::export(p, format!("lights[{k}] has no string `rsm_file`")))?;
            let vp = light
                .get("view_projection")
                .ok_or_else(|| Error::export(p, format!("lights[{k}] has no `view_projection`")))?;
            let view_projection = matrix(vp, &format!("lights[{k}].view_projection"), p)?;
            let path = dir.join(file);
            let set = exr::read_channels(&path)?;
            if set.width != map_size || set.height != map_size {
                return Err(Error::export(
                    &path,
                    format!(
                        "{}x{} texels, but params.json says rsm.size = {map_size}",
                        set.width, set.height
                    ),
                ));
            }
            let flux = set.rgb(Some("flux"))?.pixels;
            lights.push(LightMap {
                view_projection,
                position: quads(&set.xyz("position")?, None),
                normal: quads(&set.xyz("normal")?, None),
                flux: quads(&flux, None),
            });
        }

        let g_path = dir.join("gbuffer.exr");
        let g = exr::read_channels(&g_path)?;
        let width = count(&params, &["camera", "width"], p)?;
        let height = count(&params, &["camera", "height"], p)?;
        if u64::from(g.width) != width || u64::from(g.height) != height {
            return Err(Error::export(
                &g_path,
                format!(
                    "{}x{} pixels, but params.json says camera {width}x{height}",
                    g.width, g.height
                ),
            ));
        }
        let coverage = g.depth("coverage")?;
        let position = quads(&g.xyz("position")?, Some(&coverage));
        let normal = quads(&g.xyz("normal")?, None);
        let albedo = quads(&g.rgb(Some("albedo"))?.pixels, None);

        Ok(ExportedFrame {
            dir: dir.to_path_buf(),
            width: g.width,
            height: g.height,
            position,
            normal,
            albedo,
            map_size,
            lights,
            pattern,
            xi1,
            radius_texels,
            estimator,
            min_distance,
            coincident_distance,
        })
    }

    /// The pattern with the weights of `estimator` recomputed from the exported `xi1`, as
    /// an engine that makes its own pattern would (`src/gather/pattern.rs`): `unbiased`
    /// `w_k = 2 pi R^2 xi1_k / K`, `paper` `w_k = pi R^2 xi1_k^2 / sum_j xi1_j^2` (sum in
    /// f64 in index order); the offsets are kept. With the export's own estimator the
    /// weights agree with `pattern.bin` to about one f32 rounding (the reference rounds
    /// `xi1` to f32 only after computing them).
    pub fn pattern_with_weights(&self, estimator: Estimator) -> Vec<[f32; 4]> {
        let area = std::f64::consts::PI * self.radius_texels * self.radius_texels;
        let n = self.pattern.len().max(1) as f64;
        let squares: Vec<f64> = self.xi1.iter().map(|&x| f64::from(x).powi(2)).collect();
        let total: f64 = squares.iter().sum();
        self.pattern
            .iter()
            .zip(self.xi1.iter().zip(&squares))
            .map(|(s, (&xi1, &sq))| {
                let w = match estimator {
                    Estimator::Unbiased => 2.0 * area * f64::from(xi1) / n,
                    Estimator::Paper if total > 0.0 => area * sq / total,
                    Estimator::Paper => area / n,
                };
                [s[0], s[1], w as f32, 0.0]
            })
            .collect()
    }

    /// How many pixels see a surface.
    pub fn covered_pixels(&self) -> usize {
        self.position.iter().filter(|p| p[3] != 0.0).count()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(xi1: Vec<f32>, radius: f64) -> ExportedFrame {
        ExportedFrame {
            dir: PathBuf::new(),
            width: 0,
            height: 0,
            position: Vec::new(),
            normal: Vec::new(),
            albedo: Vec::new(),
            map_size: 1,
            lights: Vec::new(),
            pattern: xi1.iter().map(|&x| [x, -x, 0.0, 0.0]).collect(),
            xi1,
            radius_texels: radius,
            estimator: Estimator::Unbiased,
            min_distance: 0.0,
            coincident_distance: 1e-6,
        }
    }

    #[test]
    fn recomputed_weights_have_the_closed_form() {
        // R = 2, xi1 = (1/4, 3/4): unbiased w = 4 pi xi1 / 1 = (pi, 3 pi); paper
        // w = 4 pi xi1^2 / (10/16) = (0.4 pi, 3.6 pi). Both sum to pi R^2 = 4 pi.
        let f = frame(vec![0.25, 0.75], 2.0);
        let pi = std::f64::consts::PI;
        let u = f.pattern_with_weights(Estimator::Unbiased);
        assert_eq!(u[0][2], pi as f32);
        assert_eq!(u[1][2], (3.0 * pi) as f32);
        let p = f.pattern_with_weights(Estimator::Paper);
        assert_eq!(p[0][2], (0.4 * pi) as f32);
        assert_eq!(p[1][2], (3.6 * pi) as f32);
        // Offsets kept.
        assert_eq!((p[1][0], p[1][1]), (0.75, -0.75));
        // All-zero xi1: equal weights, pi R^2 / K.
        let z = frame(vec![0.0, 0.0], 2.0).pattern_with_weights(Estimator::Paper);
        assert_eq!(z[0][2], (2.0 * pi) as f32);
    }

    #[test]
    fn estimator_names_round_trip() {
        for e in [Estimator::Unbiased, Estimator::Paper] {
            assert_eq!(Estimator::from_name(e.name()), Some(e));
        }
        assert_eq!(Estimator::from_name("exhaustive-map"), None);
    }
}
