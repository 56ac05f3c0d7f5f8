//! One-bounce radiance gathered from points sampled from the light: `U` (no visibility
//! between the bouncing point and the receiver) and a second, independent estimator of `T`
//! (with that visibility).
//!
//! # The estimator
//!
//! A light sample is a ray from the light; its closest hit `y` (geometric normal `n_y`
//! turned toward the light, albedo `rho(y)`) reflects the flux the ray carries,
//! `Phi_y = rho(y) Phi_s max(0, cos_s) / cos_g` (the shading-normal factor of the incident
//! cosine, [`crate::scene::shading_cosine_factor`], 1 on flat faces), as a small Lambertian
//! emitter: exactly an RSM texel ([`crate::gather::vpl`], [`crate::rsm`]). Per receiver
//! `x` with normal `n` and albedo `rho(x)`, with `N` independent light samples per pixel:
//!
//! ```text
//! L(x) ~= rho(x) / pi * (1 / N) * sum_k Phi_y_k / pi * G(x, n, y_k, n_y_k) * V(x, y_k)
//! G    = max(0, n_y . (x - y)) max(0, n . (y - x)) / |x - y|^4                  [1/m^2]
//! ```
//!
//! `G` is the gather's [`crate::transfer::geometry_term`] itself, with the same coincident-point rule
//! (a `y` closer to `x` than [`crate::transfer::COINCIDENT_DISTANCE`] contributes
//! nothing) and the same optional [`SingularityGuard`] (`|x - y|^4` becomes
//! `max(|x - y|^2, d_min^2)^2`). `V` is 1 for `U`; for `T` it is a shadow ray between `x`
//! and `y`, each moved off its surface ([`crate::trace::surface::mutually_visible`]).
//!
//! Light samples (the flux `Phi_s` every sample carries, in watts):
//!
//! * spot light: a direction with density proportional to the intensity over the cone,
//!   `p(w) = falloff(w) / F` ([`SpotCone`]), so `Phi_s = I(w) / p(w) = I_axis * F`, the
//!   spot's whole flux, the same for every sample;
//! * point light: a direction uniform over the sphere, `p(w) = 1 / (4 pi)`
//!   ([`uniform_sphere`]), so `Phi_s = I / p(w) = 4 pi I`, the light's whole flux;
//! * directional light: a point uniform on a square perpendicular to the light that covers
//!   the whole scene (the square a map with `region = None` would cover, whatever the
//!   light's `region`: the ground truth lights the whole scene, while the RSM's map covers
//!   only its region, a difference that shows in `D - U`), `Phi_s = E * A`, `A` the square's
//!   area; the ray starts on the square's plane, in front of the scene.
//!
//! Samples whose ray escapes carry nothing. This is unbiased for any guard setting's
//! integral, but its samples are unbounded near `x = y` (corners): expect heavy-tailed
//! noise there, which the two-halves estimate reports. Random numbers: dimensions 0 and 1
//! of the tags [`TAG_UNOCCLUDED`] and [`TAG_VISIBLE`].

use std::f32::consts::FRAC_1_PI;

use glam::Vec3;

use crate::error::Result;
use crate::progress::Progress;
use crate::raster::SurfaceBuffer;
use crate::rsm::frame::{LightFrame, MapKind};
use crate::scene::{DirectionalLight, Light, Scene, shading_cosine_factor};
use crate::settings::SingularityGuard;
use crate::trace::bvh::SceneBvh;
use crate::trace::estimate::{self, Estimate};
use crate::trace::sampling::{SampleStream, SpotCone, uniform_sphere};
use crate::trace::surface::{SurfacePoint, mutually_visible};
use crate::transfer;

/// The random-number tag of the light-side estimator without visibility (`U`).
pub const TAG_UNOCCLUDED: u64 = 0x200;
/// The random-number tag of the light-side estimator with visibility (`T`).
pub const TAG_VISIBLE: u64 = 0x300;

/// Rays from a light, each carrying the same flux.
#[derive(Clone, Debug)]
pub enum LightSampler {
    /// A spot light's cone, sampled in proportion to its intensity.
    Spot {
        /// The light's position, metres.
        position: Vec3,
        /// The cone.
        cone: SpotCone,
        /// The flux every sample carries, `I_axis * F` (W).
        flux: Vec3,
    },
    /// A point light, its directions sampled uniformly over the sphere.
    Point {
        /// The light's position, metres.
        position: Vec3,
        /// The flux every sample carries, `4 pi I` (W).
        flux: Vec3,
    },
    /// A square perpendicular to a directional light, sampled uniformly.
    Directional {
        /// The square's centre, on a plane in front of the scene, metres.
        center: Vec3,
        /// Unit vectors spanning the square.
        right: Vec3,
        /// See `right`.
        up: Vec3,
        /// The square's side, metres.
        size: f32,
        /// Unit direction of travel.
        direction: Vec3,
        /// The flux every sample carries, `E * size^2` (W).
        flux: Vec3,
    },
}

impl LightSampler {
    /// The sampler of `light` over `scene` (whose bounds fix a directional light's square).
    pub fn new(scene: &Scene, light: &Light) -> LightSampler {
        match light {
            Light::Spot(s) => {
                let cone = SpotCone::new(s);
                LightSampler::Spot {
                    position: s.position,
                    flux: s.intensity * cone.solid_angle_weight() as f32,
                    cone,
                }
            }
            Light::Directional(d) => {
                let whole = Light::Directional(DirectionalLight {
                    region: None,
                    ..d.clone()
                });
                let frame = LightFrame::new(&whole, scene.bounds(), 1);
                let size = match frame.kind {
                    MapKind::Orthographic { size } => size,
                    MapKind::Perspective { .. } | MapKind::Cube => 0.0,
                };
                LightSampler::Directional {
                    center: frame.origin,
                    right: frame.right,
                    up: frame.up,
                    size,
                    direction: frame.axis,
                    flux: d.irradiance * (size * size),
                }
            }
            Light::Point(p) => LightSampler::Point {
                position: p.position,
                flux: p.intensity * (4.0 * std::f64::consts::PI) as f32,
            },
        }
    }

    /// The total flux (W) the samples stand for: the flux each carries.
    pub fn flux(&self) -> Vec3 {
        match self {
            LightSampler::Spot { flux, .. }
            | LightSampler::Directional { flux, .. }
            | LightSampler::Point { flux, .. } => *flux,
        }
    }

    /// The ray `(origin, unit direction)` of the sample made of `u1, u2` in `[0, 1)`.
    pub fn ray(&self, u1: f64, u2: f64) -> (Vec3, Vec3) {
        match self {
            LightSampler::Spot { position, cone, .. } => (*position, cone.sample(u1, u2)),
            LightSampler::Point { position, .. } => (*position, uniform_sphere(u1, u2)),
            LightSampler::Directional {
                center,
                right,
                up,
                size,
                direction,
                ..
            } => {
                let a = (u1 as f32 - 0.5) * size;
                let b = (u2 as f32 - 0.5) * size;
                (*center + *right * a + *up * b, *direction)
            }
        }
    }

    /// The surface point the sample made of `u1, u2` reaches (normals facing the light) and
    /// the flux it reflects, `rho(y) Phi_s` (W); `None` when the ray escapes.
    pub fn bounce(
        &self,
        scene: &Scene,
        bvh: &SceneBvh,
        u1: f64,
        u2: f64,
    ) -> Option<(SurfacePoint, Vec3)> {
        let (origin, w) = self.ray(u1, u2);
        let hit = bvh.closest_hit(origin, w, 0.0, f32::INFINITY)?;
        let y = SurfacePoint::at_hit(scene, bvh, &hit, w)?;
        // The incident cosine with the shading normal, as the RSM's flux.
        let flux = y.albedo * self.flux() * shading_cosine_factor(y.normal, y.geometric, -w);
        Some((y, flux))
    }
}

/// `U`, the unoccluded one-bounce radiance, by light-side sampling without visibility
/// between the bouncing point and the receiver: the continuous limit of the RSM with the
/// same `guard` (use [`SingularityGuard::None`] for the plain integral; pass the gather's
/// guard to compare with an RSM that uses one). See the module documentation for the
/// estimator; preconditions, units and errors as [`crate::trace::true_one_bounce`].
#[allow(clippy::too_many_arguments)]
pub fn unoccluded_one_bounce(
    scene: &Scene,
    bvh: &SceneBvh,
    gbuffer: &SurfaceBuffer,
    light: &Light,
    spp: u32,
    seed: u64,
    guard: SingularityGuard,
    progress: &Progress,
) -> Result<Estimate> {
    light_side(
        scene,
        bvh,
        gbuffer,
        light,
        spp,
        seed,
        Visibility::Unoccluded,
        guard,
        progress,
    )
}

/// `T`, the true one-bounce radiance, by light-side sampling with a shadow ray between the
/// receiver `x` and every bouncing point `y`: an estimator of `T` independent of the
/// camera-side [`crate::trace::true_one_bounce`] (no singularity guard). An [`Estimate`] of
/// outgoing radiance [W/m^2/sr] per pixel of `gbuffer`, `spp` light samples per pixel (at
/// least 2), independent for every pixel. See the module documentation for the estimator;
/// preconditions, units and errors as [`crate::trace::true_one_bounce`].
pub fn true_one_bounce_light_side(
    scene: &Scene,
    bvh: &SceneBvh,
    gbuffer: &SurfaceBuffer,
    light: &Light,
    spp: u32,
    seed: u64,
    progress: &Progress,
) -> Result<Estimate> {
    light_side(
        scene,
        bvh,
        gbuffer,
        light,
        spp,
        seed,
        Visibility::Traced,
        SingularityGuard::None,
        progress,
    )
}

/// Whether the light-side estimator traces the visibility between `x` and `y`.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Visibility {
    /// A shadow ray between `x` and every `y`: `T`.
    Traced,
    /// No visibility: `U`.
    Unoccluded,
}

/// The light-side estimator of the module documentation, `T` or `U` by `visibility`.
#[allow(clippy::too_many_arguments)]
fn light_side(
    scene: &Scene,
    bvh: &SceneBvh,
    gbuffer: &SurfaceBuffer,
    light: &Light,
    spp: u32,
    seed: u64,
    visibility: Visibility,
    guard: SingularityGuard,
    progress: &Progress,
) -> Result<Estimate> {
    let visibility = visibility == Visibility::Traced;
    let sampler = LightSampler::new(scene, light);
    let tag = if visibility {
        TAG_VISIBLE
    } else {
        TAG_UNOCCLUDED
    };
    let d_min = guard.min_distance();
    let min_distance_sq = d_min * d_min;
    let receiver = |k| SurfacePoint::receiver(scene, gbuffer, k);
    estimate::render(
        gbuffer.width,
        gbuffer.height,
        spp,
        progress,
        receiver,
        |x, k, s| {
            let rng = SampleStream::new(seed, tag, gbuffer.frame_index(k), s);
            let Some((y, flux)) = sampler.bounce(scene, bvh, rng.get(0), rng.get(1)) else {
                return Vec3::ZERO;
            };
            // The emitter's cosine with y's face normal, as the RSM's n_p (crate::rsm).
            let g = transfer::geometry_term(
                x.position,
                x.normal,
                y.position,
                y.geometric,
                min_distance_sq,
            );
            if g == 0.0 || flux == Vec3::ZERO {
                return Vec3::ZERO;
            }
            if visibility && !mutually_visible(bvh, x, &y) {
                return Vec3::ZERO;
            }
            x.albedo * flux * (g * FRAC_1_PI * FRAC_1_PI)
        },
    )
}
