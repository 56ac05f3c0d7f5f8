//! `T`, the true one-bounce indirect radiance, by path tracing from the camera's receivers.
//!
//! For a receiver `x` (normal `n` facing the camera, albedo `rho(x)`) the one-bounce
//! radiance toward the camera is
//!
//! ```text
//! T(x) = rho(x) / pi * integral over the hemisphere of n of L_1(y(w), -w) cos(theta) dw
//! L_1(y, -w) = rho(y) / pi * E_d(y)
//! ```
//!
//! where `y(w)` is the closest surface seen from `x` along `w` (normals at `y` turned toward
//! `x`) and `E_d(y)` the light's irradiance at `y` with visibility by a shadow ray
//! ([`crate::trace::surface::shadowed_irradiance`]); `L_1` is the light's directly
//! reflected radiance, so the light has bounced exactly once before reaching `x`. Directions
//! are sampled with the cosine density `p(w) = cos(theta) / pi`, which cancels the cosine
//! and one `pi`:
//!
//! ```text
//! T(x) ~= rho(x) * (1 / N) * sum_k L_1(y(w_k), -w_k)                    [W/m^2/sr]
//! ```
//!
//! A direction that escapes the scene, or that points below `x`'s geometric surface,
//! contributes zero. This estimator's samples are bounded (by `max L_1 * rho(x)`), so its
//! noise is well behaved. Random numbers: dimensions 0 and 1 of the integrator tag
//! [`TAG`] ([`crate::trace::sampling`]).

use glam::Vec3;

use crate::error::Result;
use crate::progress::Progress;
use crate::raster::SurfaceBuffer;
use crate::scene::{Light, Scene};
use crate::trace::bvh::SceneBvh;
use crate::trace::estimate::{self, Estimate};
use crate::trace::sampling::{SampleStream, cosine_hemisphere};
use crate::trace::surface::{SurfacePoint, shadowed_irradiance};

/// The random-number tag of this integrator.
pub const TAG: u64 = 0x100;

/// `T` by camera-side path tracing: an [`Estimate`] of one-bounce outgoing radiance
/// [W/m^2/sr] per pixel of `gbuffer`, `spp` samples per pixel (at least 2; split in two
/// halves for the noise estimate).
///
/// Preconditions: `gbuffer` is `scene`'s camera G-buffer ([`crate::render::camera_gbuffer`])
/// and `bvh` was built over `scene.triangles`. Pixels that see nothing are zero. The result
/// is a pure function of the inputs and `seed`. Errors: [`crate::Error::Parameter`] for a
/// bad `spp`, [`crate::Error::Interrupted`] when `progress` is cancelled (one unit per row).
pub fn true_one_bounce(
    scene: &Scene,
    bvh: &SceneBvh,
    gbuffer: &SurfaceBuffer,
    light: &Light,
    spp: u32,
    seed: u64,
    progress: &Progress,
) -> Result<Estimate> {
    estimate::render(gbuffer.width, gbuffer.height, spp, progress, |k, s| {
        let x = SurfacePoint::receiver(scene, gbuffer, k)?;
        let rng = SampleStream::new(seed, TAG, k, s);
        Some(x.albedo * bounce_sample(scene, bvh, light, &x, rng.get(0), rng.get(1)))
    })
}

/// One sample of `L_1(y(w), -w)` [W/m^2/sr] for the cosine direction `w` made of `u1, u2`
/// at receiver `x` (zero when it escapes or points below the surface).
pub fn bounce_sample(
    scene: &Scene,
    bvh: &SceneBvh,
    light: &Light,
    x: &SurfacePoint,
    u1: f64,
    u2: f64,
) -> Vec3 {
    let w = cosine_hemisphere(x.normal, u1, u2);
    if w.dot(x.geometric) <= 0.0 {
        return Vec3::ZERO;
    }
    let Some(hit) = bvh.closest_hit(x.spawn(bvh), w, 0.0, f32::INFINITY) else {
        return Vec3::ZERO;
    };
    let Some(y) = SurfacePoint::at_hit(scene, &hit, w) else {
        return Vec3::ZERO;
    };
    if y.albedo == Vec3::ZERO {
        return Vec3::ZERO;
    }
    y.albedo * shadowed_irradiance(bvh, light, &y) * std::f32::consts::FRAC_1_PI
}
