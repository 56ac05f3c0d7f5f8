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
//! `x`) and `E_d(y)` the light's irradiance at `y` through its shading normal, with
//! visibility by a shadow ray ([`crate::trace::surface::shadowed_irradiance`]); `L_1` is the
//! light's directly reflected radiance, so the light has bounced exactly once before
//! reaching `x`. A Lambertian `y` reflects the same radiance in every direction, so `L_1`
//! has no cosine at `y`: in area form the solid angle `dw = cos_g dA / r^2` carries `y`'s
//! geometric cosine, which is the RSM's emitter cosine `n_p . (x - x_p)` with the face
//! normal `n_p` (ARCHITECTURE.md). Directions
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
use crate::settings::PixelFilter;
use crate::trace::bvh::SceneBvh;
use crate::trace::estimate::{self, Estimate};
use crate::trace::pixel::Receivers;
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
    let receivers = Receivers {
        scene,
        bvh,
        gbuffer,
        filter: PixelFilter::Center,
        seed,
    };
    true_one_bounce_filtered(&receivers, light, spp, seed, progress)
}

/// [`true_one_bounce`] at the receivers of `receivers` (`trace::pixel`): with
/// [`PixelFilter::Center`] exactly [`true_one_bounce`], with [`PixelFilter::Box`] `T`
/// averaged over each pixel's area.
pub fn true_one_bounce_filtered(
    receivers: &Receivers<'_>,
    light: &Light,
    spp: u32,
    seed: u64,
    progress: &Progress,
) -> Result<Estimate> {
    let Receivers {
        scene,
        bvh,
        gbuffer,
        ..
    } = *receivers;
    estimate::render(
        gbuffer.width,
        gbuffer.height,
        spp,
        progress,
        |k| receivers.pixel(k),
        |pixel, k, s| {
            receivers.sample(pixel, k, s, |x| {
                let rng = SampleStream::new(seed, TAG, gbuffer.frame_index(k), s);
                x.albedo * bounce_sample(scene, bvh, light, x, rng.get(0), rng.get(1))
            })
        },
    )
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
    let Some(y) = SurfacePoint::at_hit(scene, bvh, &hit, w) else {
        return Vec3::ZERO;
    };
    if y.albedo == Vec3::ZERO {
        return Vec3::ZERO;
    }
    y.albedo * shadowed_irradiance(bvh, light, &y) * std::f32::consts::FRAC_1_PI
}

/// The cosine at `y` below which [`unoccluded_one_bounce_camera_side`] counts `x` as lying
/// in `y`'s plane (a crossing of the receiver's own surface): `1e-5`. The emitters it
/// drops contribute in proportion to that cosine, so they would add at most a `1e-5`
/// fraction of a sliver of directions.
pub const COPLANAR_COSINE: f32 = 1e-5;

/// The random-number tag of [`unoccluded_one_bounce_camera_side`].
pub const TAG_UNOCCLUDED: u64 = 0x400;

/// `U` by camera-side sampling: an estimator of the same integral as
/// [`crate::trace::unoccluded_one_bounce`] whose samples are bounded, so its noise is well
/// behaved near corners, where the light-side estimator's is heavy-tailed.
///
/// From `x` a cosine direction `w` is traced through the whole scene and *every* surface
/// `y_i` it crosses contributes, occluded from `x` or not: with `g_i` the geometric normal
/// at `y_i` facing the light (the RSM's `n_p`) and `n_i` the shading normal, a crossing
/// with `x` on the lit side (`g_i . (x - y_i) > 0`) adds `rho(y_i) / pi * E_d(y_i, n_i)`,
/// `E_d` the light's irradiance (through the shading normal) with visibility from the
/// light by a shadow ray. In area form
/// `dw = cos_i dA / r^2`, so this is the light-side integral
/// `rho(x)/pi * sum over lit y of Phi_y/pi * G(x, y) ` with no `x`–`y` visibility:
///
/// ```text
/// U(x) ~= rho(x) * (1 / N) * sum_k sum_i rho(y_ik) / pi * E_d(y_ik) * s(r_ik)
/// s(r) = (r^2 / max(r^2, d_min^2))^2       (1 without a guard)
/// ```
///
/// with the guard's factor `s` (`guard` as in [`crate::trace::unoccluded_one_bounce`]) and
/// the coincident-point rule (a crossing nearer than
/// `transfer::COINCIDENT_DISTANCE` adds nothing). On a smooth-shaded receiver
/// the directions below `x`'s geometric surface but above its shading surface count too:
/// `U` has no visibility, and `x`'s own surface is an occluder like any other (`D` and the
/// light-side `U` count those emitters, [`true_one_bounce`] cannot reach them, so they
/// belong to the visibility term `U - T`). A crossing with `x` (nearly) in `y_i`'s plane,
/// `g_i . (x - y_i) <= COPLANAR_COSINE |x - y_i|` (the receiver's own surface, met by
/// such rays), adds nothing: its exact contribution is zero, its sign rounding. Preconditions, units and errors as
/// [`true_one_bounce`].
#[allow(clippy::too_many_arguments)]
pub fn unoccluded_one_bounce_camera_side(
    scene: &Scene,
    bvh: &SceneBvh,
    gbuffer: &SurfaceBuffer,
    light: &Light,
    spp: u32,
    seed: u64,
    guard: crate::settings::SingularityGuard,
    progress: &Progress,
) -> Result<Estimate> {
    let receivers = Receivers {
        scene,
        bvh,
        gbuffer,
        filter: PixelFilter::Center,
        seed,
    };
    unoccluded_one_bounce_camera_side_filtered(&receivers, light, spp, seed, guard, progress)
}

/// [`unoccluded_one_bounce_camera_side`] at the receivers of `receivers`
/// (`trace::pixel`): with [`PixelFilter::Center`] exactly
/// [`unoccluded_one_bounce_camera_side`], with [`PixelFilter::Box`] `U` averaged over each
/// pixel's area.
pub fn unoccluded_one_bounce_camera_side_filtered(
    receivers: &Receivers<'_>,
    light: &Light,
    spp: u32,
    seed: u64,
    guard: crate::settings::SingularityGuard,
    progress: &Progress,
) -> Result<Estimate> {
    let Receivers {
        scene,
        bvh,
        gbuffer,
        ..
    } = *receivers;
    let d_min = guard.min_distance();
    let d_min_sq = d_min * d_min;
    estimate::render(
        gbuffer.width,
        gbuffer.height,
        spp,
        progress,
        |k| receivers.pixel(k),
        |pixel, k, s| {
            receivers.sample(pixel, k, s, |x| {
                unoccluded_sample(
                    scene,
                    bvh,
                    light,
                    x,
                    seed,
                    d_min_sq,
                    gbuffer.frame_index(k),
                    s,
                )
            })
        },
    )
}

/// One sample of [`unoccluded_one_bounce_camera_side`] at receiver `x`.
#[allow(clippy::too_many_arguments)]
fn unoccluded_sample(
    scene: &Scene,
    bvh: &SceneBvh,
    light: &Light,
    x: &SurfacePoint,
    seed: u64,
    d_min_sq: f32,
    pixel: usize,
    s: u32,
) -> Vec3 {
    {
        let rng = SampleStream::new(seed, TAG_UNOCCLUDED, pixel, s);
        let w = cosine_hemisphere(x.normal, rng.get(0), rng.get(1));
        let mut sum = Vec3::ZERO;
        bvh.for_each_hit(x.spawn(bvh), w, 0.0, f32::INFINITY, |hit| {
            let Some(tri) = scene.triangles.get(hit.triangle as usize) else {
                return;
            };
            let y_pos = hit.point(tri);
            let to_light = light.towards_light(y_pos);
            let Some(y) = SurfacePoint::at_hit_facing(scene, bvh, &hit, to_light) else {
                return;
            };
            let r2 = (x.position - y.position).length_squared();
            if crate::transfer::coincident(r2)
                || y.geometric.dot(x.position - y.position) <= COPLANAR_COSINE * r2.sqrt()
            {
                return;
            }
            let guard_factor = if d_min_sq > r2 {
                let f = r2 / d_min_sq;
                f * f
            } else {
                1.0
            };
            sum += y.albedo
                * shadowed_irradiance(bvh, light, &y)
                * (guard_factor * std::f32::consts::FRAC_1_PI);
        });
        x.albedo * sum
    }
}
