//! The ray-traced ground truth: a BVH over the scene and the reference integrators.
//!
//! Every integrator shades the receivers of the camera's G-buffer
//! ([`crate::render::camera_gbuffer`]): the same points `x`, normals `n` (facing the camera)
//! and albedos `rho(x)` as the RSM's images, so that the images differ only by what they
//! compute. Every image is outgoing radiance [W/m^2/sr] toward the camera, for one light.
//!
//! | function | quantity (`docs/definitions.md`) | how |
//! | --- | --- | --- |
//! | [`true_one_bounce`] | `T` | camera-side: cosine-sampled bounce, shadow ray at `y` (`one_bounce`) |
//! | [`true_one_bounce_light_side`] | `T`, independently | light-side samples `y`, shadow ray `x`–`y` (`light_side`) |
//! | [`unoccluded_one_bounce`] | `U` | light-side samples `y`, no `x`–`y` visibility (`light_side`) |
//! | [`unoccluded_one_bounce_camera_side`] | `U`, independently | cosine-sampled rays from `x`, every lit surface they cross (`one_bounce`) |
//! | [`direct_traced`] | direct light | one exact shadow ray per receiver (`direct`) |
//!
//! Each has a `_filtered` twin ([`true_one_bounce_filtered`],
//! [`unoccluded_one_bounce_camera_side_filtered`], [`direct_traced_filtered`]) that takes
//! its receivers from [`pixel::Receivers`]: the G-buffer's pixel centres (the same
//! bits), or, with the box pixel filter, each sample's own jittered camera ray, so that the
//! images are averages over the pixels' areas.
//!
//! The Monte Carlo ones return an [`Estimate`]: the image, its two independent halves and,
//! from them, its standard error per pixel and over any region (`estimate`). Randomness
//! is a pure function of `(seed, pixel, sample, dimension)` (`sampling`): results are
//! bit-identical for any number of threads. Rows run in parallel with rayon, report
//! progress and stop on cancellation.
//!
//! The light-side estimators' samples are unbounded where a receiver meets a lit surface
//! (the `1/|x - y|^2` of corners): their noise is heavy-tailed there, and the two-halves
//! error estimate can miss rare large samples at low sample counts. The camera-side
//! estimators' samples are bounded; prefer [`unoccluded_one_bounce_camera_side`] for a
//! low-noise `U` near corners.
//!
//! The lights are the scene's: a spot light (intensity with its falloff), a point light
//! (isotropic; light-side samples uniform over the sphere) or a directional light, which for the ground truth lights the *whole* scene (its map `region` is an RSM
//! parameter, not part of the light).

pub(crate) mod bvh;
pub(crate) mod direct;
pub(crate) mod estimate;
pub(crate) mod light_side;
pub(crate) mod one_bounce;
pub(crate) mod pixel;
pub(crate) mod sampling;
pub(crate) mod surface;

pub use bvh::{Hit, SceneBvh};
pub use direct::{direct_traced, direct_traced_filtered, light_visibility};
pub use estimate::{Estimate, MAX_SPP, RegionStat};
pub use light_side::{true_one_bounce_light_side, unoccluded_one_bounce};
pub use one_bounce::{
    true_one_bounce, true_one_bounce_filtered, unoccluded_one_bounce_camera_side,
    unoccluded_one_bounce_camera_side_filtered,
};
pub use pixel::{PixelReceiver, Receivers};
