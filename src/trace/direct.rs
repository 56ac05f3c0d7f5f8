//! Direct light with exact visibility: one shadow ray per receiver.
//!
//! The same outgoing radiance as [`crate::shading::direct`] with the shadow map's
//! visibility replaced by a shadow ray (no bias, no resolution):
//! `L = rho(x) / pi * E(x, n) * V(x)`, with `E` from [`crate::shading::direct::irradiance`]
//! and `V` from [`crate::trace::surface::light_visible`] (zero as well where the light lies
//! below the receiver's geometric surface). Deterministic: no sampling, no noise.

use std::f32::consts::FRAC_1_PI;

use glam::Vec3;
use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::image::Image;
use crate::progress::Progress;
use crate::raster::SurfaceBuffer;
use crate::scene::{Light, Scene};
use crate::trace::bvh::SceneBvh;
use crate::trace::estimate::{self, Estimate};
use crate::trace::pixel::Receivers;
use crate::trace::surface::{SurfacePoint, light_visible, shadowed_irradiance};

/// The ray-traced direct radiance [W/m^2/sr] of `light` at every pixel of `gbuffer` (zero
/// where the pixel sees nothing). Preconditions as [`crate::trace::true_one_bounce`].
/// One unit of progress per row; [`Error::Interrupted`] when cancelled.
pub fn direct_traced(
    scene: &Scene,
    bvh: &SceneBvh,
    gbuffer: &SurfaceBuffer,
    light: &Light,
    progress: &Progress,
) -> Result<Image> {
    let pixels = per_pixel(gbuffer, progress, |k| {
        SurfacePoint::receiver(scene, gbuffer, k).map_or(Vec3::ZERO, |x| {
            x.albedo * shadowed_irradiance(bvh, light, &x) * FRAC_1_PI
        })
    })?;
    Ok(Image {
        width: gbuffer.width,
        height: gbuffer.height,
        pixels,
    })
}

/// The ray-traced direct radiance [W/m^2/sr] of `light` averaged over each pixel's area
/// (`trace::pixel`'s box filter): `spp` jittered camera rays per pixel (at least
/// 2, in two halves for the noise estimate), each shaded as [`direct_traced`] shades a
/// receiver. With [`crate::settings::PixelFilter::Center`] the samples are all equal to
/// [`direct_traced`]'s value (zero noise). Errors as [`crate::trace::true_one_bounce`].
pub fn direct_traced_filtered(
    receivers: &Receivers<'_>,
    light: &Light,
    spp: u32,
    progress: &Progress,
) -> Result<Estimate> {
    let g = receivers.gbuffer;
    estimate::render(
        g.width,
        g.height,
        spp,
        progress,
        |k| receivers.pixel(k),
        |pixel, k, s| {
            receivers.sample(pixel, k, s, |x| {
                x.albedo * shadowed_irradiance(receivers.bvh, light, x) * FRAC_1_PI
            })
        },
    )
}

/// Per pixel of `gbuffer` (row-major), whether `light` is visible from the receiver by a
/// shadow ray (false where the pixel sees nothing or the light lies below the receiver's
/// geometric surface). Ignores the light's cone: a receiver outside a spot's cone can be
/// visible. For masks of shadow edges.
pub fn light_visibility(
    scene: &Scene,
    bvh: &SceneBvh,
    gbuffer: &SurfaceBuffer,
    light: &Light,
    progress: &Progress,
) -> Result<Vec<bool>> {
    per_pixel(gbuffer, progress, |k| {
        SurfacePoint::receiver(scene, gbuffer, k).is_some_and(|x| {
            let to_light = light.towards_light(x.position);
            x.geometric.dot(to_light) > 0.0 && light_visible(bvh, light, &x)
        })
    })
}

fn per_pixel<T: Send + Default + Clone>(
    gbuffer: &SurfaceBuffer,
    progress: &Progress,
    f: impl Fn(usize) -> T + Sync,
) -> Result<Vec<T>> {
    let w = gbuffer.width as usize;
    let mut out = vec![T::default(); gbuffer.triangle.len()];
    out.par_chunks_mut(w.max(1))
        .enumerate()
        .try_for_each(|(j, row)| {
            progress.check()?;
            for (i, o) in row.iter_mut().enumerate() {
                *o = f(j * w + i);
            }
            progress.advance(1);
            Ok::<(), Error>(())
        })?;
    Ok(out)
}
