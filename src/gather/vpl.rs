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
//! numerator vanishes there as `|x - x_p|^2`, but floats would turn it into `0/0`).

use std::f32::consts::PI;

use glam::Vec3;

use crate::settings::SingularityGuard;

/// Below this distance (m) a texel and a receiver are the same point (contribution zero).
pub const COINCIDENT_DISTANCE: f32 = 1e-6;

/// `max(0, n_p . (x - x_p)) * max(0, n . (x_p - x)) / den`: the geometric factor
/// [1/m^2] of a texel at `x_p` with normal `n_p` seen from `x` with normal `n`, with
/// `den = max(d^2, d_min^2)^2`. Multiply by `Phi_p / pi` for the irradiance.
#[inline]
pub fn geometry_term(x: Vec3, n: Vec3, x_p: Vec3, n_p: Vec3, min_distance_sq: f32) -> f32 {
    let d = x - x_p;
    let d2 = d.length_squared();
    let c_p = n_p.dot(d).max(0.0);
    let c_x = (-n.dot(d)).max(0.0);
    let den = d2.max(min_distance_sq);
    if d2 > COINCIDENT_DISTANCE * COINCIDENT_DISTANCE {
        c_p * c_x / (den * den)
    } else {
        0.0
    }
}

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
