//! Direct light at the camera's visible points, shadowed by the shadow map.
//!
//! Outgoing radiance of a two-sided Lambertian receiver `x` (normal `n` facing the camera,
//! albedo `rho`):
//!
//! * spot light at `l`: `L = rho / pi * I(w) * max(0, n . w_x) / |l - x|^2 * V(x)`, with `w`
//!   the direction from the light to `x`, `w_x = -w`, `I(w)` the intensity with falloff;
//! * directional light travelling along `d`: `L = rho / pi * E * max(0, -n . d) * V(x)`;
//! * point light at `l` of intensity `I`: `L = rho / pi * I * max(0, n . w_x) / |l - x|^2 * V(x)`.
//!
//! `V` is the shadow map's visibility (`rsm::shadow::visibility`).

use std::f32::consts::PI;

use glam::Vec3;
use rayon::prelude::*;

use crate::image::Image;
use crate::raster::{NO_TRIANGLE, SurfaceBuffer};
use crate::rsm::{Rsm, shadow};
use crate::scene::Light;
use crate::settings::ShadowSettings;

/// The unshadowed irradiance [W/m^2] that `light` produces at `x` with unit normal `n`,
/// and the unit direction from `x` to the light.
pub fn irradiance(light: &Light, x: Vec3, n: Vec3) -> (Vec3, Vec3) {
    match light {
        Light::Spot(spot) => {
            let d = spot.position - x;
            let dist2 = d.length_squared();
            if dist2 <= 0.0 {
                return (Vec3::ZERO, Vec3::Y);
            }
            let to_light = d / dist2.sqrt();
            let cos = n.dot(to_light).max(0.0);
            (spot.intensity_towards(-to_light) * (cos / dist2), to_light)
        }
        Light::Directional(dir) => {
            let to_light = -dir.direction.normalize();
            (dir.irradiance * n.dot(to_light).max(0.0), to_light)
        }
        Light::Point(point) => {
            let d = point.position - x;
            let dist2 = d.length_squared();
            if dist2 <= 0.0 {
                return (Vec3::ZERO, Vec3::Y);
            }
            let to_light = d / dist2.sqrt();
            let cos = n.dot(to_light).max(0.0);
            (point.intensity * (cos / dist2), to_light)
        }
    }
}

/// The shadow-mapped direct radiance image of one light over the camera's G-buffer.
pub fn direct_image(
    gbuffer: &SurfaceBuffer,
    light: &Light,
    rsm: &Rsm,
    settings: &ShadowSettings,
) -> Image {
    let pixels = (0..gbuffer.triangle.len())
        .into_par_iter()
        .map(|k| {
            if gbuffer.triangle[k] == NO_TRIANGLE {
                return Vec3::ZERO;
            }
            let (x, n) = (gbuffer.position[k], gbuffer.normal[k]);
            let (e, to_light) = irradiance(light, x, n);
            if e == Vec3::ZERO {
                return Vec3::ZERO;
            }
            let v = shadow::visibility(rsm, settings, x, n, to_light);
            gbuffer.albedo[k] / PI * e * v
        })
        .collect();
    Image {
        width: gbuffer.width,
        height: gbuffer.height,
        pixels,
    }
}
