//! Sample generation: random numbers per (pixel, sample, dimension), directions on the
//! hemisphere, directions in a spot light's cone, directions on the sphere (a point light)
//! and points on a directional light's square.
//!
//! Every random number is [`crate::random::uniform_f64`] of `(seed, stream, index)` with
//! `index = pixel << 32 | sample` and `stream = integrator tag + dimension`, so that a value
//! depends on nothing but the seed, the pixel, the sample index and its use: the images are
//! bit-identical for any thread count, and two integrators run with the same seed draw
//! independent numbers.

use std::f64::consts::PI;

use glam::{DVec3, Vec3};

use crate::random::uniform_f64;
use crate::scene::SpotLight;

/// Where one sample's random numbers come from.
#[derive(Clone, Copy, Debug)]
pub struct SampleStream {
    /// The user's seed.
    pub seed: u64,
    /// The integrator's tag (a multiple of 256), plus nothing: dimensions are added.
    pub tag: u64,
    /// `pixel << 32 | sample`.
    pub index: u64,
}

impl SampleStream {
    /// The stream of sample `sample` of pixel `pixel` for the integrator `tag`.
    pub fn new(seed: u64, tag: u64, pixel: usize, sample: u32) -> SampleStream {
        SampleStream {
            seed,
            tag,
            index: (pixel as u64) << 32 | u64::from(sample),
        }
    }

    /// The uniform number in `[0, 1)` of dimension `dim`.
    #[inline]
    pub fn get(&self, dim: u64) -> f64 {
        uniform_f64(self.seed, self.tag + dim, self.index)
    }
}

/// An orthonormal basis `(t, b)` completing the unit vector `n` (Duff et al. 2017,
/// "Building an orthonormal basis, revisited").
pub fn basis(n: DVec3) -> (DVec3, DVec3) {
    let sign = 1f64.copysign(n.z);
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    (
        DVec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x),
        DVec3::new(b, sign + n.y * n.y * a, -n.y),
    )
}

/// A cosine-distributed unit direction on the hemisphere around the unit normal `n`, pdf
/// `cos(theta) / pi` per steradian (Malley's method: a uniform point on the unit disc
/// lifted to the hemisphere). `u1, u2` uniform in `[0, 1)`.
pub fn cosine_hemisphere(n: Vec3, u1: f64, u2: f64) -> Vec3 {
    let r = u1.sqrt();
    let phi = 2.0 * PI * u2;
    let (x, y) = (r * phi.cos(), r * phi.sin());
    let z = (1.0 - u1).max(0.0).sqrt();
    let n = n.as_dvec3();
    let (t, b) = basis(n);
    (t * x + b * y + n * z).normalize().as_vec3()
}

/// A unit direction uniformly distributed over the sphere, pdf `1 / (4 pi)` per
/// steradian (`cos(theta) = 1 - 2 u1`, `phi = 2 pi u2`), from two uniform numbers in
/// `[0, 1)`.
pub fn uniform_sphere(u1: f64, u2: f64) -> Vec3 {
    let z = 1.0 - 2.0 * u1;
    let r = (1.0 - z * z).max(0.0).sqrt();
    let phi = 2.0 * PI * u2;
    DVec3::new(r * phi.cos(), r * phi.sin(), z)
        .normalize()
        .as_vec3()
}

/// The cone of a spot light as a distribution of directions with density proportional to
/// its intensity: `p(w) = falloff(theta(w)) / F`, with
///
/// ```text
/// F = integral of falloff over the sphere
///   = 2 pi (1 - (sin c - sin b) / (c - b))      beam b < cutoff c (linear falloff)
///   = 2 pi (1 - cos c)                          b = c
/// ```
///
/// so that a direction sampled from it carries the radiant flux `I_axis * F` (W) (the
/// spot's whole flux): `I(w) / p(w)` is the same for every direction.
#[derive(Clone, Copy, Debug)]
pub struct SpotCone {
    axis: DVec3,
    t: DVec3,
    b: DVec3,
    beam: f64,
    cutoff: f64,
    /// Mass of the `theta` density `falloff(theta) sin(theta)` on `[0, beam]`.
    inner_mass: f64,
    /// Its total mass: `F / (2 pi)`.
    mass: f64,
}

impl SpotCone {
    /// The cone of `spot` (angles as in [`SpotLight`]; `direction` need not be unit).
    pub fn new(spot: &SpotLight) -> SpotCone {
        let axis = spot.direction.as_dvec3().normalize_or(DVec3::NEG_Y);
        let (t, b) = basis(axis);
        let cutoff = f64::from(spot.cutoff_angle).clamp(0.0, PI);
        let beam = f64::from(spot.beam_angle).clamp(0.0, cutoff);
        let inner_mass = 1.0 - beam.cos();
        let mass = if cutoff > beam {
            1.0 - (cutoff.sin() - beam.sin()) / (cutoff - beam)
        } else {
            1.0 - cutoff.cos()
        };
        SpotCone {
            axis,
            t,
            b,
            beam,
            cutoff,
            inner_mass,
            mass,
        }
    }

    /// `F` (sr): the integral of the falloff over all directions; the spot's radiant flux is
    /// `intensity * F`.
    pub fn solid_angle_weight(&self) -> f64 {
        2.0 * PI * self.mass
    }

    /// The angle from the axis of the direction with `theta`-CDF value `u` in `[0, 1)`.
    pub fn theta(&self, u: f64) -> f64 {
        let target = u.clamp(0.0, 1.0) * self.mass;
        if target <= self.inner_mass || self.cutoff <= self.beam {
            // Uniform in solid angle inside the beam: 1 - cos(theta) = target.
            return (1.0 - target).clamp(-1.0, 1.0).acos();
        }
        // In the falloff ring: G(theta) = target - inner_mass, with
        // G(theta) = ((c - b) cos b + sin b - (c - theta) cos theta - sin theta) / (c - b),
        // G' = (c - theta) sin theta / (c - b) >= 0: safeguarded Newton iteration.
        let (b, c) = (self.beam, self.cutoff);
        let goal = target - self.inner_mass;
        let g = |th: f64| ((c - b) * b.cos() + b.sin() - (c - th) * th.cos() - th.sin()) / (c - b);
        let (mut lo, mut hi) = (b, c);
        let mut th = 0.5 * (b + c);
        for _ in 0..100 {
            let f = g(th) - goal;
            if f > 0.0 {
                hi = th;
            } else {
                lo = th;
            }
            let slope = (c - th) * th.sin() / (c - b);
            let mut next = if slope > 0.0 {
                th - f / slope
            } else {
                f64::NAN
            };
            if !(next > lo && next < hi) {
                next = 0.5 * (lo + hi);
            }
            if (next - th).abs() <= 1e-14 * (1.0 + th) || hi - lo <= 1e-15 {
                th = next;
                break;
            }
            th = next;
        }
        th
    }

    /// A unit direction from the light with density `p(w)` (see the type's documentation),
    /// from two uniform numbers in `[0, 1)`.
    pub fn sample(&self, u1: f64, u2: f64) -> Vec3 {
        let theta = self.theta(u1);
        let phi = 2.0 * PI * u2;
        let (s, c) = theta.sin_cos();
        (self.axis * c + (self.t * phi.cos() + self.b * phi.sin()) * s)
            .normalize()
            .as_vec3()
    }
}
