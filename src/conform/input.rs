//! What the exact moments are computed from: the camera's receivers and each light's map,
//! from an export directory ([`read_export`]) or from a rendered frame
//! ([`ConformInput::from_frame`]).

use std::path::Path;

use glam::Vec3;

use crate::error::Result;
use crate::export::import;
use crate::raster::NO_TRIANGLE;
use crate::render::Frame;
use crate::rsm::LightFrame;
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
                covered: g.triangle.iter().map(|&t| t != NO_TRIANGLE).collect(),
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

/// Reads the export directory `dir` (written by `rsm export` or by the user's own
/// pipeline: the contract is [`crate::export::import`]'s): `params.json`, `gbuffer.exr` and
/// each light's RSM.
///
/// # Errors
///
/// As [`import::read_buffers`]: [`crate::Error::Read`] for a missing or unreadable file,
/// [`crate::Error::Image`] naming the file and the field, layer or texel for malformed contents
/// (a missing field or layer, a wrong size, a non-finite position or flux, a non-unit
/// normal).
pub fn read_export(dir: &Path) -> Result<ConformInput> {
    let imported = import::read_buffers(dir)?;
    let g = &imported.gbuffer;
    Ok(ConformInput {
        receivers: Receivers {
            width: g.width,
            height: g.height,
            position: g.position.clone(),
            normal: g.normal.clone(),
            albedo: g.albedo.clone(),
            covered: g.triangle.iter().map(|&t| t != NO_TRIANGLE).collect(),
        },
        lights: imported
            .rsms
            .iter()
            .map(|rsm| LightMap {
                frame: rsm.frame.clone(),
                position: rsm.position.clone(),
                normal: rsm.normal.clone(),
                flux_over_pi: flux_over_pi(&rsm.flux),
            })
            .collect(),
        radius_texels: imported.gather.radius_texels,
        min_distance: imported.gather.min_distance,
        exported_estimator: imported.gather.estimator.name().to_string(),
        exported_samples: imported.gather.samples,
    })
}
