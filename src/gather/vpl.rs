//! One RSM texel as a virtual point light: its irradiance at a receiver, in closed form.
//!
//! A texel `p` is a small Lambertian emitter of flux `Phi_p` at `x_p` with normal `n_p`;
//! its intensity toward `w` is `Phi_p cos / pi`, so its irradiance at `x` with normal `n` is
//! (`docs/definitions.md`; the paper prints it without the `1/pi`)
//!
//! ```text
//! E_p(x, n) = Phi_p / pi * max(0, n_p . (x - x_p)) * max(0, n . (x_p - x)) / |x - x_p|^4
//! ```
//!
//! With [`SingularityGuard::MinDistance`] the denominator is `max(|x - x_p|^2, d_min^2)^2`.
//! A texel closer to the receiver than [`COINCIDENT_DISTANCE`] contributes nothing (the
//! numerator vanishes there as `|x - x_p|^2`, but floats would turn it into `0/0`). The
//! geometric factor and that rule are [`crate::transfer`]'s, which the path tracer uses too.

use std::f32::consts::PI;

use glam::Vec3;

use crate::settings::SingularityGuard;

/// The transfer's geometric factor and coincident-point rule are shared with the ground
/// truth, one level below both ([`crate::transfer`]).
pub use crate::transfer::{COINCIDENT_DISTANCE, geometry_term};

/// The irradiance [W/m^2] `E_p(x, n)` of one texel (see the module docs).
pub fn texel_irradiance(
    x: Vec3,
    n: Vec3,
    x_p: Vec3,
    n_p: Vec3,
    flux: Vec3,
    guard: SingularityGuard,
) -> Vec3 {
    let d_min = guard.min_distance();
    flux * (geometry_term(x, n, x_p, n_p, d_min * d_min) / PI)
}
