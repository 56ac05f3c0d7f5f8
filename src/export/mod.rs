//! `rsm export`: everything a GPU implementation needs to reproduce the sampled RSM image
//! `S` of a scene, and `S` itself.
//!
//! [`export`] renders the frame exactly as `rsm render` does ([`render::render`]) and
//! writes into a directory (every file atomically; docs/validation.md documents each):
//!
//! | file | contents |
//! | --- | --- |
//! | `params.json` | every parameter, the camera's and each light's matrices (column-major), the conventions |
//! | `rsm.exr` (`rsm-K.exr` for light `K` of several) | the RSM, `N x N` (a point light's cube map: `N x 6N`, the six faces stacked in face order, see `rsm::cube`): `position.X/Y/Z` (m), `normal.X/Y/Z`, `flux.R/G/B` (`Phi_p`, W), `depth.Z` (m along the light's axis, `inf` where empty) |
//! | `gbuffer.exr` | the camera's G-buffer: `position.X/Y/Z` (m), `normal.X/Y/Z`, `albedo.R/G/B`, `depth.Z` (m along the view axis, `inf` where empty), `ndc_depth.Z` (`z/w` in [0, 1], 1 where empty), `coverage.Z` (1 where a surface is seen, else 0) |
//! | `pattern.bin` | the sample pattern, `K` little-endian f32 quadruples `(o.x, o.y, w, 0)`: offset in texels, weight in texels, in the order summed |
//! | `pattern.json` | the same with the random numbers `(xi1, xi2)` of each sample |
//! | `indirect.exr` | `S`, plain `R`, `G`, `B`: indirect outgoing radiance, W/m^2/sr, summed over the lights |

pub mod import;
pub mod recompute;

use std::io::Write;
use std::path::{Path, PathBuf};

use glam::Mat4;
use serde_json::{Value, json};

use crate::error::Result;
use crate::gather::{Gatherer, SamplePattern};
use crate::image::atomic::{ensure_dir, write_atomically};
use crate::image::{Image, exr};
use crate::progress::Progress;
use crate::raster::NO_TRIANGLE;
use crate::render::output::{self, rsm_file_name};
use crate::render::{self, Frame};
use crate::rsm::{LightFrame, MapKind};
use crate::scene::{Light, Scene};
use crate::settings::Settings;
use crate::transfer::COINCIDENT_DISTANCE;

/// The format version written as `params.json`'s `version`; it changes when a file's
/// meaning changes.
pub const FORMAT_VERSION: u32 = 1;

pub use crate::render::{CameraMatrices, camera_matrices};

/// The paths [`export`] wrote.
#[derive(Clone, Debug, PartialEq)]
pub struct ExportedFiles {
    /// `params.json`.
    pub params: PathBuf,
    /// One RSM EXR per light, in the scene's order.
    pub rsm: Vec<PathBuf>,
    /// `gbuffer.exr`.
    pub gbuffer: PathBuf,
    /// `pattern.bin`.
    pub pattern_bin: PathBuf,
    /// `pattern.json`.
    pub pattern_json: PathBuf,
    /// `indirect.exr` (`S`).
    pub indirect: PathBuf,
}

impl ExportedFiles {
    /// Every path, in the order written.
    pub fn all(&self) -> Vec<&Path> {
        let mut v: Vec<&Path> = self.rsm.iter().map(PathBuf::as_path).collect();
        v.extend([
            self.gbuffer.as_path(),
            self.pattern_bin.as_path(),
            self.pattern_json.as_path(),
            self.indirect.as_path(),
            self.params.as_path(),
        ]);
        v
    }
}

/// Whether [`export`] writes a file named `name` for a scene of `lights` lights (the files
/// of the [module documentation](self)): the names an
/// [`OutputGuard`](crate::image::atomic::OutputGuard) checks in the output directory
/// before the work.
pub fn writes_file(name: &str, lights: usize) -> bool {
    matches!(
        name,
        "params.json" | "gbuffer.exr" | "pattern.bin" | "pattern.json" | "indirect.exr"
    ) || (0..lights).any(|k| rsm_file_name(k, lights) == name)
}

/// What [`export`] made.
pub struct Exported {
    /// The files written.
    pub files: ExportedFiles,
    /// The rendered frame (`indirect` is `S`).
    pub frame: Frame,
    /// The sample pattern written.
    pub pattern: SamplePattern,
    /// The contents of `params.json`.
    pub params: Value,
}

/// Renders `scene` with `settings` as `rsm render` does and writes the files of the
/// [module documentation](self) into `dir` (created if needed). Shows progress bars when
/// `progress` [`shows`](Progress::shows) them; records the seconds of
/// [`render::STAGES`] and of `write` (every file) into its stage log; stops when `progress`
/// is cancelled (files already written stay, each complete).
///
/// # Errors
///
/// [`crate::Error::Write`] when a file cannot be written; [`crate::Error::Interrupted`]
/// when cancelled; [`crate::Error::Parameter`] for an estimator that draws its samples per
/// pixel (`hammersley`, `blue-noise`, `flux-importance`), which `pattern.bin` cannot
/// describe, before any work.
pub fn export(
    scene: &Scene,
    settings: &Settings,
    dir: &Path,
    progress: &Progress,
) -> Result<Exported> {
    let estimator = settings.gather.estimator;
    if estimator.is_sampled() && !estimator.uses_shared_pattern() {
        return Err(crate::Error::parameter(
            "gather.estimator",
            format!(
                "`{estimator}` draws its own samples (per pixel, or with a published \
                 variant's own weights and clamps), which the export's one shared pattern \
                 (pattern.bin) cannot describe; export with paper, unbiased, \
                 exhaustive-disc or exhaustive-map"
            ),
        ));
    }
    render::check_run(scene, settings, render::budget::Run::Export)?;
    let frame = render::render(scene, settings, progress)?;
    let writing = std::time::Instant::now();
    let pattern = match frame.rsms.first() {
        Some(rsm) => Gatherer::new(rsm, &settings.gather).pattern().clone(),
        None => SamplePattern::new(
            settings.gather.samples,
            settings.gather.r_max,
            settings.rsm.size,
            settings.gather.estimator,
            settings.gather.seed,
        ),
    };
    ensure_dir(dir)?;
    progress.check()?;

    let mut rsm_paths = Vec::new();
    for (k, rsm) in frame.rsms.iter().enumerate() {
        let path = dir.join(rsm_file_name(k, frame.rsms.len()));
        output::write_rsm(&path, rsm)?;
        rsm_paths.push(path);
    }

    let g = &frame.gbuffer;
    let forward = scene.camera.forward();
    let eye = scene.camera.eye;
    let covered = |k: usize| g.triangle[k] != NO_TRIANGLE;
    let depth: Vec<f32> = (0..g.triangle.len())
        .map(|k| {
            if covered(k) {
                (g.position[k] - eye).dot(forward)
            } else {
                f32::INFINITY
            }
        })
        .collect();
    let coverage: Vec<f32> = (0..g.triangle.len())
        .map(|k| if covered(k) { 1.0 } else { 0.0 })
        .collect();
    let gbuffer = dir.join("gbuffer.exr");
    exr::write_layers(
        &gbuffer,
        g.width,
        g.height,
        &[
            exr::Layer::xyz("position", &g.position),
            exr::Layer::xyz("normal", &g.normal),
            exr::Layer::rgb("albedo", &g.albedo),
            exr::Layer::depth("depth", &depth),
            exr::Layer::depth("ndc_depth", &g.ndc_depth),
            exr::Layer::depth("coverage", &coverage),
        ],
    )?;

    let pattern_bin = dir.join("pattern.bin");
    let mut bytes = Vec::with_capacity(16 * pattern.len());
    for (o, w) in pattern.offsets.iter().zip(&pattern.weights) {
        for v in [o.x, o.y, *w, 0.0] {
            bytes.extend_from_slice(&v.to_le_bytes());
        }
    }
    write_atomically(&pattern_bin, |f| f.write_all(&bytes))?;

    let pattern_json = dir.join("pattern.json");
    let pj = pattern_document(&pattern, settings.gather.estimator.name());
    write_json(&pattern_json, &pj)?;

    let indirect = dir.join("indirect.exr");
    exr::write_rgb(&indirect, &frame.indirect, "")?;

    let params_path = dir.join("params.json");
    let params = params_document(scene, settings, &frame, &pattern);
    write_json(&params_path, &params)?;
    progress.record("write", writing.elapsed().as_secs_f64());

    Ok(Exported {
        files: ExportedFiles {
            params: params_path,
            rsm: rsm_paths,
            gbuffer,
            pattern_bin,
            pattern_json,
            indirect,
        },
        frame,
        pattern,
        params,
    })
}

fn write_json(path: &Path, value: &Value) -> Result<()> {
    let text = serde_json::to_string_pretty(value)
        .map_err(|e| crate::Error::write(path, std::io::Error::other(e.to_string())))?;
    write_atomically(path, |f| {
        f.write_all(text.as_bytes())?;
        f.write_all(b"\n")
    })
}

fn mat(m: &Mat4) -> Value {
    json!(m.to_cols_array())
}

fn pattern_document(pattern: &SamplePattern, estimator: &str) -> Value {
    let weight_sum: f64 = pattern.weights.iter().map(|&w| f64::from(w)).sum();
    json!({
        "format": "rsm-export pattern",
        "version": FORMAT_VERSION,
        "estimator": estimator,
        "count": pattern.len(),
        "radius_texels": pattern.radius_texels,
        "weight_sum": weight_sum,
        "layout": "samples[k] = [o.x, o.y, w, xi1, xi2]: offset from (s N, t N) in texels, \
                   weight in texels, and the random numbers it was made from; pattern.bin \
                   holds (o.x, o.y, w, 0) as little-endian f32, 16 bytes per sample, same order",
        "samples": pattern.offsets.iter().zip(&pattern.weights).zip(&pattern.xi)
            .map(|((o, w), (a, b))| json!([o.x, o.y, w, a, b]))
            .collect::<Vec<_>>(),
    })
}

fn light_document(light: &Light, frame: &LightFrame, rsm_file: &str) -> Value {
    let source = match light {
        Light::Spot(s) => json!({
            "type": "spot",
            "position": s.position.to_array(),
            "direction": s.direction.to_array(),
            "intensity": s.intensity.to_array(),
            "beam_angle_degrees": s.beam_angle.to_degrees(),
            "cutoff_angle_degrees": s.cutoff_angle.to_degrees(),
            "falloff": s.falloff.name(),
            "falloff_formula": s.falloff.formula(),
        }),
        Light::Point(p) => json!({
            "type": "point",
            "position": p.position.to_array(),
            "intensity": p.intensity.to_array(),
        }),
        Light::Directional(d) => json!({
            "type": "directional",
            "direction": d.direction.to_array(),
            "irradiance": d.irradiance.to_array(),
            "region": d.region.as_ref().map(|r| json!({"center": r.center.to_array(), "size": r.size})),
        }),
    };
    let map = match frame.kind {
        MapKind::Perspective { tan_half } => json!({
            "kind": "perspective",
            "tan_half": tan_half,
        }),
        MapKind::Orthographic { size } => json!({
            "kind": "orthographic",
            "region_size": size,
        }),
        MapKind::Cube => json!({
            "kind": "cube",
            "layout": "six N x N faces stacked as one N x 6N image (N wide, 6N tall): face f in \
                       rows [f N, (f + 1) N); texel (i, j) of face f at row-major index \
                       f N^2 + j N + i",
            "face_rule": "the face of direction d from the light is that of its component of \
                          largest magnitude (ties: x, then y, then z), positive when >= 0",
            "faces": (0..6).map(|f| {
                let face = &crate::rsm::faces::FACES[f];
                let ff = frame.cube_face(f);
                json!({
                    "name": face.name,
                    "axis": face.axis.to_array(),
                    "s_direction": face.s.to_array(),
                    "t_direction": face.t.to_array(),
                    "tan_half": 1.0,
                    "view": mat(&ff.view),
                    "projection": mat(&ff.projection),
                    "view_projection": mat(&ff.view_projection),
                })
            }).collect::<Vec<_>>(),
        }),
    };
    json!({
        "light": source,
        "map": map,
        "size": frame.size,
        "origin": frame.origin.to_array(),
        "axis": frame.axis.to_array(),
        "right": frame.right.to_array(),
        "up": frame.up.to_array(),
        "near": frame.near,
        "far": frame.far,
        "view": mat(&frame.view),
        "projection": mat(&frame.projection),
        "view_projection": mat(&frame.view_projection),
        "rsm_file": rsm_file,
    })
}

fn params_document(scene: &Scene, s: &Settings, frame: &Frame, pattern: &SamplePattern) -> Value {
    let cam = &scene.camera;
    let m = camera_matrices(scene);
    let lights: Vec<Value> = frame
        .rsms
        .iter()
        .zip(&scene.lights)
        .enumerate()
        .map(|(k, (rsm, light))| {
            light_document(light, &rsm.frame, &rsm_file_name(k, frame.rsms.len()))
        })
        .collect();
    let mean = frame.indirect.mean();
    let mut doc = json!({
        "format": "rsm-export",
        "version": FORMAT_VERSION,
        "scene": scene.source,
        "conventions": {
            "matrices": "16 f32 values, column-major: element (row r, column c) at index 4 c + r; \
                         clip = view_projection * (x, y, z, 1)",
            "clip_space": "right-handed view looking down -z; x, y in [-w, w], z in [0, w] (depth 0 at near)",
            "texture_coordinates": "s = (ndc_x + 1) / 2, t = (1 - ndc_y) / 2 with ndc = clip.xy / clip.w; \
                                    (s, t) in [0, 1]^2 over the map, t = 0 at the top row",
            "texels": "texel (i, j), i the column, j the row from the top, covers [i/N, (i+1)/N] x [j/N, (j+1)/N]; \
                       its centre is ((i + 0.5)/N, (j + 0.5)/N); row-major index j N + i",
            "behind_light": "a receiver with clip.w <= 0 (or a non-finite clip) has no projection and receives nothing",
            "sample_texel": "sample k reads texel (floor(s N + o_k.x), floor(t N + o_k.y)), nearest, no filtering; \
                             outside [0, N)^2 it contributes nothing",
            "estimator": "E = sum_k (Phi_p * (1/pi)) * (w_k * G); L = (albedo * E) * (1/pi); \
                          G = max(0, n_p.(x - x_p)) * max(0, n.(x_p - x)) / max(d^2, d_min^2)^2, \
                          G = 0 when d = |x - x_p| <= coincident_distance; \
                          docs/validation.md gives the summation order that matches to the bit",
            "pixels": "pixel (i, j), j = 0 at the top; pixel centres at +0.5",
            "units": "metres, watts; radiance in W/m^2/sr, linear RGB",
        },
        "camera": {
            "eye": cam.eye.to_array(),
            "target": cam.target.to_array(),
            "up": cam.up.to_array(),
            "fov_y_degrees": cam.fov_y_degrees,
            "width": cam.width,
            "height": cam.height,
            "near": m.near,
            "far": m.far,
            "view": mat(&m.view),
            "projection": mat(&m.projection),
            "view_projection": mat(&m.view_projection),
        },
        "lights": lights,
        "files": {
            "params": "params.json",
            "rsm": (0..frame.rsms.len()).map(|k| rsm_file_name(k, frame.rsms.len())).collect::<Vec<_>>(),
            "gbuffer": "gbuffer.exr",
            "pattern_bin": "pattern.bin",
            "pattern_json": "pattern.json",
            "expected": "indirect.exr",
        },
        "expected": {
            "file": "indirect.exr",
            "channels": ["R", "G", "B"],
            "quantity": "indirect outgoing radiance S, W/m^2/sr, summed over the lights",
            "width": frame.indirect.width,
            "height": frame.indirect.height,
            "mean_over_all_pixels": mean.to_array(),
        },
    });
    // The settings as declared (`settings::PARAMETERS`), and what the gather derives.
    let settings = s.json(|p| matches!(p.table(), "rsm" | "gather"));
    doc["rsm"] = settings["rsm"].clone();
    let mut gather = settings["gather"].clone();
    gather["radius_texels"] = json!(pattern.radius_texels);
    gather["guard"] = json!(s.gather.guard.name());
    gather["coincident_distance"] = json!(COINCIDENT_DISTANCE);
    gather["pattern_used"] = json!(s.gather.estimator.uses_shared_pattern());
    doc["gather"] = gather;
    doc
}

/// Reads an exported `indirect.exr` (`S`) back.
///
/// # Errors
///
/// As [`exr::read_rgb`].
pub fn read_expected(dir: &Path) -> Result<Image> {
    exr::read_rgb(&dir.join("indirect.exr"), Some(""))
}
