//! What the exact moments are computed from: the camera's receivers and each light's map,
//! from an export directory ([`read_export`]) or from a rendered frame
//! ([`ConformInput::from_frame`]).

use std::path::Path;

use glam::{Mat4, Vec3};
use serde_json::Value;

use crate::error::{Error, Result};
use crate::image::exr;
use crate::render::Frame;
use crate::rsm::{LightFrame, MapKind};
use crate::settings::Settings;

/// The camera's visible points: the G-buffer's pixel centres.
#[derive(Clone, Debug)]
pub struct Receivers {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// World position, metres.
    pub position: Vec<Vec3>,
    /// Unit shading normal, facing the viewer.
    pub normal: Vec<Vec3>,
    /// Diffuse albedo.
    pub albedo: Vec<Vec3>,
    /// Whether the pixel sees a surface (pixels that do not are not tested).
    pub covered: Vec<bool>,
}

/// One light's map, as the gather reads it.
#[derive(Clone, Debug)]
pub struct LightMap {
    /// The map's projection (a cube frame for a point light).
    pub frame: LightFrame,
    /// Texel positions `x_p`, metres (`N^2`, or `6 N^2` face-major for a cube).
    pub position: Vec<Vec3>,
    /// Texel normals `n_p`.
    pub normal: Vec<Vec3>,
    /// Reflected flux over pi, `Phi_p * (1 / pi)` in f32 as the gather stores it, watts.
    pub flux_over_pi: Vec<Vec3>,
}

/// Everything [`crate::conform::moments`] needs.
#[derive(Clone, Debug)]
pub struct ConformInput {
    /// The receivers.
    pub receivers: Receivers,
    /// The lights' maps, in the scene's order.
    pub lights: Vec<LightMap>,
    /// The sampling disc's radius `R = r_max N`, texels (f32, as the gather holds it).
    pub radius_texels: f32,
    /// The singularity guard's minimum distance `d_min`, metres (0: none).
    pub min_distance: f32,
    /// The estimator the export was made with (informative).
    pub exported_estimator: String,
    /// The sample count the export was made with (informative).
    pub exported_samples: u32,
}

fn flux_over_pi(flux: &[Vec3]) -> Vec<Vec3> {
    let s = 1.0 / std::f32::consts::PI;
    flux.iter()
        .map(|p| Vec3::new(p.x * s, p.y * s, p.z * s))
        .collect()
}

impl ConformInput {
    /// The input of a frame rendered by [`crate::render::render`] from `scene` with
    /// `settings`.
    pub fn from_frame(settings: &Settings, frame: &Frame) -> ConformInput {
        let g = &frame.gbuffer;
        let gather = &settings.gather;
        ConformInput {
            receivers: Receivers {
                width: g.width,
                height: g.height,
                position: g.position.clone(),
                normal: g.normal.clone(),
                albedo: g.albedo.clone(),
                covered: g
                    .triangle
                    .iter()
                    .map(|&t| t != crate::raster::NO_TRIANGLE)
                    .collect(),
            },
            lights: frame
                .rsms
                .iter()
                .map(|rsm| LightMap {
                    frame: rsm.frame.clone(),
                    position: rsm.position.clone(),
                    normal: rsm.normal.clone(),
                    flux_over_pi: flux_over_pi(&rsm.flux),
                })
                .collect(),
            radius_texels: (f64::from(gather.r_max) * f64::from(settings.rsm.size)) as f32,
            min_distance: gather.guard.min_distance(),
            exported_estimator: gather.estimator.name().to_string(),
            exported_samples: gather.samples,
        }
    }
}

fn field<'a>(v: &'a Value, path: &Path, name: &str) -> Result<&'a Value> {
    let mut cur = v;
    for part in name.split('.') {
        cur = cur.get(part).ok_or_else(|| Error::Image {
            path: path.to_path_buf(),
            message: format!("missing field `{name}`"),
        })?;
    }
    Ok(cur)
}

fn number(v: &Value, path: &Path, name: &str) -> Result<f64> {
    let x = field(v, path, name)?;
    x.as_f64()
        .filter(|x| x.is_finite())
        .ok_or_else(|| Error::Image {
            path: path.to_path_buf(),
            message: format!("field `{name}` is not a finite number"),
        })
}

fn vec3(v: &Value, path: &Path, name: &str) -> Result<Vec3> {
    let m = floats(v, path, name, 3)?;
    Ok(Vec3::new(m[0], m[1], m[2]))
}

fn floats(v: &Value, path: &Path, name: &str, count: usize) -> Result<Vec<f32>> {
    let bad = || Error::Image {
        path: path.to_path_buf(),
        message: format!("field `{name}` must be an array of {count} finite numbers"),
    };
    let a = field(v, path, name)?.as_array().ok_or_else(bad)?;
    if a.len() != count {
        return Err(bad());
    }
    a.iter()
        .map(|x| {
            x.as_f64()
                .filter(|x| x.is_finite())
                .map(|x| x as f32)
                .ok_or_else(bad)
        })
        .collect()
}

fn matrix(v: &Value, path: &Path, name: &str) -> Result<Mat4> {
    let m = floats(v, path, name, 16)?;
    let mut a = [0f32; 16];
    a.copy_from_slice(&m);
    Ok(Mat4::from_cols_array(&a))
}

/// Reads the export directory `dir` written by `rsm export`: `params.json`, `gbuffer.exr`
/// and each light's RSM.
///
/// # Errors
///
/// [`Error::Read`] for a missing or unreadable file, [`Error::Image`] naming the file and
/// field for malformed contents (wrong sizes, missing layers, non-finite values where
/// finite ones are required).
pub fn read_export(dir: &Path) -> Result<ConformInput> {
    let params_path = dir.join("params.json");
    let text = std::fs::read_to_string(&params_path).map_err(|e| Error::read(&params_path, e))?;
    let params: Value = serde_json::from_str(&text).map_err(|e| Error::Image {
        path: params_path.clone(),
        message: format!("not valid JSON: {e}"),
    })?;
    let p = &params_path;
    let width = number(&params, p, "camera.width")?;
    let height = number(&params, p, "camera.height")?;
    let radius = number(&params, p, "gather.radius_texels")?;
    let min_distance = number(&params, p, "gather.min_distance")?;
    if radius <= 0.0 || min_distance < 0.0 {
        return Err(Error::Image {
            path: p.clone(),
            message: "gather.radius_texels must be positive and gather.min_distance >= 0".into(),
        });
    }
    let exported_estimator = field(&params, p, "gather.estimator")?
        .as_str()
        .unwrap_or("")
        .to_string();
    let exported_samples = number(&params, p, "gather.samples")? as u32;

    let gpath = dir.join("gbuffer.exr");
    let g = exr::read_channels(&gpath)?;
    let (w, h) = (g.width, g.height);
    if f64::from(w) != width || f64::from(h) != height {
        return Err(Error::Image {
            path: gpath,
            message: format!("is {w}x{h}, params.json says {width}x{height}"),
        });
    }
    let position = g.xyz("position")?;
    let normal = g.xyz("normal")?;
    let albedo = g.rgb(Some("albedo"))?.pixels;
    let coverage = g.depth("coverage")?;
    let covered: Vec<bool> = coverage.iter().map(|&c| c > 0.5).collect();
    for (k, &c) in covered.iter().enumerate() {
        if c && !(position[k].is_finite() && normal[k].is_finite() && albedo[k].is_finite()) {
            return Err(Error::Image {
                path: gpath,
                message: format!(
                    "pixel ({}, {}) is covered but its position, normal or albedo is not finite",
                    k as u32 % w,
                    k as u32 / w
                ),
            });
        }
    }
    let receivers = Receivers {
        width: w,
        height: h,
        position,
        normal,
        albedo,
        covered,
    };

    let lights_json = field(&params, p, "lights")?
        .as_array()
        .ok_or_else(|| Error::Image {
            path: p.clone(),
            message: "field `lights` must be an array".into(),
        })?;
    let mut lights = Vec::new();
    for (l, lj) in lights_json.iter().enumerate() {
        let name = |f: &str| format!("lights[{l}].{f}");
        let bad = |f: &str, m: &str| Error::Image {
            path: params_path.clone(),
            message: format!("field `{}` {m}", name(f)),
        };
        let size = field(lj, p, "size")?
            .as_u64()
            .filter(|&s| s > 0 && s <= 1 << 14)
            .ok_or_else(|| bad("size", "must be a positive integer"))? as u32;
        let kind_name = field(lj, p, "map.kind")?.as_str().unwrap_or("");
        let kind = match kind_name {
            "perspective" => MapKind::Perspective {
                tan_half: number(lj, p, "map.tan_half")? as f32,
            },
            "orthographic" => MapKind::Orthographic {
                size: number(lj, p, "map.region_size")? as f32,
            },
            "cube" => MapKind::Cube,
            _ => return Err(bad("map.kind", "must be perspective, orthographic or cube")),
        };
        let frame = LightFrame {
            kind,
            size,
            origin: vec3(lj, p, "origin")?,
            axis: vec3(lj, p, "axis")?,
            right: vec3(lj, p, "right")?,
            up: vec3(lj, p, "up")?,
            view: matrix(lj, p, "view")?,
            projection: matrix(lj, p, "projection")?,
            view_projection: matrix(lj, p, "view_projection")?,
            near: number(lj, p, "near")? as f32,
            far: number(lj, p, "far")? as f32,
        };
        let file = field(lj, p, "rsm_file")?
            .as_str()
            .ok_or_else(|| bad("rsm_file", "must be a string"))?;
        let rpath = dir.join(file);
        let rsm = exr::read_channels(&rpath)?;
        let rows = if kind == MapKind::Cube {
            6 * size
        } else {
            size
        };
        if rsm.width != size || rsm.height != rows {
            return Err(Error::Image {
                path: rpath,
                message: format!(
                    "is {}x{}, params.json says {size}x{rows}",
                    rsm.width, rsm.height
                ),
            });
        }
        let position = rsm.xyz("position")?;
        let normal = rsm.xyz("normal")?;
        let flux = rsm.rgb(Some("flux"))?.pixels;
        if let Some(k) = (0..flux.len())
            .find(|&k| !(flux[k].is_finite() && position[k].is_finite() && normal[k].is_finite()))
        {
            return Err(Error::Image {
                path: rpath,
                message: format!(
                    "texel ({}, {}): position, normal or flux is not finite",
                    k as u32 % size,
                    k as u32 / size
                ),
            });
        }
        lights.push(LightMap {
            frame,
            position,
            normal,
            flux_over_pi: flux_over_pi(&flux),
        });
    }
    Ok(ConformInput {
        receivers,
        lights,
        radius_texels: radius as f32,
        min_distance: min_distance as f32,
        exported_estimator,
        exported_samples,
    })
}
