//! The point-to-point transfer between two diffuse surface points, shared by the method
//! ([`crate::gather`], where the emitter is an RSM texel) and the ground truth
//! ([`crate::trace`], where it is a light sample's hit): the one geometric factor both use,
//! and the rule for points that coincide.
//!
//! For an emitter at `x_p` with unit normal `n_p` and a receiver at `x` with unit normal
//! `n`, the geometric factor of the transfer is, in 1/m^2,
//!
//! ```text
//! G(x, n, x_p, n_p) = max(0, n_p . (x - x_p)) * max(0, n . (x_p - x)) / den
//! den               = max(|x - x_p|^2, d_min^2)^2
//! ```
//!
//! with `d_min` the optional singularity guard's distance (0 without a guard, so `den` is
//! `|x - x_p|^4`). A Lambertian emitter of flux `Phi_p` gives the receiver the irradiance
//! `Phi_p / pi * G`. Closer than [`COINCIDENT_DISTANCE`] the two points are the same point
//! and `G` is zero: the numerator vanishes there as `|x - x_p|^2`, but in floats the
//! quotient would be `0/0`.

use glam::Vec3;

/// Below this distance, in metres, an emitter and a receiver are the same point (their
/// transfer is zero). 1 micrometre.
pub const COINCIDENT_DISTANCE: f32 = 1e-6;

/// `max(0, n_p . (x - x_p)) * max(0, n . (x_p - x)) / den`: the geometric factor, in
/// 1/m^2, of an emitter at `x_p` (metres) with unit normal `n_p` seen from `x` (metres) with
/// unit normal `n`, with `den = max(d^2, min_distance_sq)^2` and `d = |x - x_p|`;
/// `min_distance_sq` is the guard's squared distance in m^2 (0 for no guard). Zero when
/// `d` is at most `COINCIDENT_DISTANCE`. Multiply by `Phi_p / pi` for the irradiance.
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

/// Whether two points `squared_distance` (m^2) apart count as the same point
/// ([`COINCIDENT_DISTANCE`]). The path tracer's rule (the gather applies the distance
/// inside its loops).
#[inline]
#[cfg_attr(not(feature = "trace"), allow(dead_code))]
pub fn coincident(squared_distance: f32) -> bool {
    squared_distance <= COINCIDENT_DISTANCE * COINCIDENT_DISTANCE
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two points facing each other along their normals, 2 m apart: both dot products are
    /// `2` (the distance times a cosine of 1), so `G = 2 * 2 / 2^4 = cos * cos / d^2`.
    #[test]
    fn facing_points_closed_form() {
        let g = geometry_term(Vec3::ZERO, Vec3::Z, Vec3::new(0.0, 0.0, 2.0), -Vec3::Z, 0.0);
        assert_eq!(g, 0.25);
    }

    /// The guard replaces `d^2` by `d_min^2` below it; coincident points give zero.
    #[test]
    fn guard_and_coincident_rule() {
        let x_p = Vec3::new(0.0, 0.0, 0.5);
        let g = geometry_term(Vec3::ZERO, Vec3::Z, x_p, -Vec3::Z, 1.0);
        assert_eq!(g, 0.5 * 0.5 / 1.0);
        assert_eq!(
            geometry_term(Vec3::ZERO, Vec3::Z, Vec3::ZERO, -Vec3::Z, 0.0),
            0.0
        );
        assert!(coincident(0.0));
        assert!(!coincident(4e-12));
    }
}
