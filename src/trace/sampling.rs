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
use crate::scene::{SpotFalloff, SpotLight};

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
/// its intensity: `p(w) = falloff(theta(w)) / F`, with `F` the integral of the falloff over
/// the sphere (`b` the beam, `c` the cutoff angle, `mu = cos(theta)`):
///
/// ```text
/// linear-angle:   F = 2 pi (1 - (sin c - sin b) / (c - b))          b < c
///                   = 2 pi (1 - cos c)                              b = c
/// smoothstep-cos: F = 2 pi (1 - (cos b + cos c) / 2)
/// gltf:           F = 2 pi (1 - m + (m - cos c)^3 / (3 d^2)),
///                 d = max(0.001, cos b - cos c), m = min(1, cos c + d)
/// ```
///
/// so that a direction sampled from it carries the radiant flux `I_axis * F` (W) (the
/// spot's whole flux): `I(w) / p(w)` is the same for every direction. Each falloff is
/// sampled by its inverse CDF: in closed form inside the beam (uniform in solid angle) and
/// for `gltf` (a cube root), by a safeguarded Newton iteration on the closed-form CDF in
/// the rings of `linear-angle` and `smoothstep-cos`.
#[derive(Clone, Copy, Debug)]
pub struct SpotCone {
    axis: DVec3,
    t: DVec3,
    b: DVec3,
    shape: ConeShape,
    /// Its total mass: `F / (2 pi)`.
    mass: f64,
}

/// The falloff's parameters, as [`SpotCone`] samples it.
#[derive(Clone, Copy, Debug)]
enum ConeShape {
    /// Linear in the angle from `beam` to `cutoff` (radians).
    LinearAngle {
        beam: f64,
        cutoff: f64,
        /// Mass of the `theta` density `falloff(theta) sin(theta)` on `[0, beam]`.
        inner_mass: f64,
    },
    /// `smoothstep((mu - cos_c) / (cos_b - cos_c))` for `mu` in `[cos_c, cos_b]`.
    SmoothstepCos { cos_b: f64, cos_c: f64 },
    /// `((mu - cos_c) / delta)^2` for `mu` in `[cos_c, mu_full]`, 1 above `mu_full`.
    Gltf {
        cos_c: f64,
        delta: f64,
        mu_full: f64,
    },
}

impl SpotCone {
    /// The cone of `spot` (angles as in [`SpotLight`]; `direction` need not be unit).
    pub fn new(spot: &SpotLight) -> SpotCone {
        let axis = spot.direction.as_dvec3().normalize_or(DVec3::NEG_Y);
        let (t, b) = basis(axis);
        let cutoff = f64::from(spot.cutoff_angle).clamp(0.0, PI);
        let beam = f64::from(spot.beam_angle).clamp(0.0, cutoff);
        let (shape, mass) = match spot.falloff {
            SpotFalloff::LinearAngle => {
                let inner_mass = 1.0 - beam.cos();
                let mass = if cutoff > beam {
                    1.0 - (cutoff.sin() - beam.sin()) / (cutoff - beam)
                } else {
                    1.0 - cutoff.cos()
                };
                let shape = ConeShape::LinearAngle {
                    beam,
                    cutoff,
                    inner_mass,
                };
                (shape, mass)
            }
            SpotFalloff::SmoothstepCos => {
                let (cos_b, cos_c) = (beam.cos(), cutoff.cos());
                let cos_b = cos_b.max(cos_c);
                let shape = ConeShape::SmoothstepCos { cos_b, cos_c };
                (shape, 1.0 - 0.5 * (cos_b + cos_c))
            }
            SpotFalloff::Gltf => {
                let cos_c = cutoff.cos();
                let delta = (beam.cos() - cos_c).max(SpotFalloff::GLTF_MIN_COS_DELTA);
                let mu_full = (cos_c + delta).min(1.0);
                let mass = 1.0 - mu_full + (mu_full - cos_c).powi(3) / (3.0 * delta * delta);
                let shape = ConeShape::Gltf {
                    cos_c,
                    delta,
                    mu_full,
                };
                (shape, mass)
            }
        };
        SpotCone {
            axis,
            t,
            b,
            shape,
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
        match self.shape {
            ConeShape::LinearAngle {
                beam,
                cutoff,
                inner_mass,
            } => linear_angle_theta(u.clamp(0.0, 1.0) * self.mass, beam, cutoff, inner_mass),
            ConeShape::SmoothstepCos { .. } | ConeShape::Gltf { .. } => {
                self.cos_theta(u).clamp(-1.0, 1.0).acos()
            }
        }
    }

    /// The cosine of [`SpotCone::theta`]`(u)`, computed without an angle where the falloff
    /// is one in the cosine.
    pub fn cos_theta(&self, u: f64) -> f64 {
        let target = u.clamp(0.0, 1.0) * self.mass;
        match self.shape {
            ConeShape::LinearAngle { .. } => self.theta(u).cos(),
            ConeShape::SmoothstepCos { cos_b, cos_c } => {
                let inner = 1.0 - cos_b;
                let ring = cos_b - cos_c;
                if target <= inner || ring <= 0.0 {
                    return 1.0 - target;
                }
                // Below the beam the mass between mu and cos_b is ring (1/2 - H(t)), with
                // t = (mu - cos_c) / ring and H(t) = t^3 - t^4 / 2 the integral of
                // smoothstep on [0, t].
                let h = (0.5 - (target - inner) / ring).clamp(0.0, 0.5);
                cos_c + ring * smoothstep_integral_inverse(h)
            }
            ConeShape::Gltf {
                cos_c,
                delta,
                mu_full,
            } => {
                let inner = 1.0 - mu_full;
                if target <= inner {
                    return 1.0 - target;
                }
                // Below mu_full the mass between mu and mu_full is
                // ((mu_full - cos_c)^3 - (mu - cos_c)^3) / (3 delta^2).
                let cube = (mu_full - cos_c).powi(3) - 3.0 * delta * delta * (target - inner);
                cos_c + cube.max(0.0).cbrt()
            }
        }
    }

    /// A unit direction from the light with density `p(w)` (see the type's documentation),
    /// from two uniform numbers in `[0, 1)`.
    pub fn sample(&self, u1: f64, u2: f64) -> Vec3 {
        let (s, c) = match self.shape {
            ConeShape::LinearAngle { .. } => self.theta(u1).sin_cos(),
            ConeShape::SmoothstepCos { .. } | ConeShape::Gltf { .. } => {
                let c = self.cos_theta(u1).clamp(-1.0, 1.0);
                ((1.0 - c * c).max(0.0).sqrt(), c)
            }
        };
        let phi = 2.0 * PI * u2;
        (self.axis * c + (self.t * phi.cos() + self.b * phi.sin()) * s)
            .normalize()
            .as_vec3()
    }
}

/// The linear-angle falloff's inverse `theta`-CDF at the mass `target` in `[0, F / (2 pi)]`.
fn linear_angle_theta(target: f64, beam: f64, cutoff: f64, inner_mass: f64) -> f64 {
    if target <= inner_mass || cutoff <= beam {
        // Uniform in solid angle inside the beam: 1 - cos(theta) = target.
        return (1.0 - target).clamp(-1.0, 1.0).acos();
    }
    // In the falloff ring: G(theta) = target - inner_mass, with
    // G(theta) = ((c - b) cos b + sin b - (c - theta) cos theta - sin theta) / (c - b),
    // G' = (c - theta) sin theta / (c - b) >= 0: safeguarded Newton iteration.
    let (b, c) = (beam, cutoff);
    let goal = target - inner_mass;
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

/// The `t` in `[0, 1]` with `H(t) = t^3 - t^4 / 2 = h` (`h` in `[0, 1/2]`), `H` the
/// integral of smoothstep `3 t^2 - 2 t^3` from 0: safeguarded Newton iteration (`H' =
/// smoothstep >= 0`), started at the cube root that solves `t^3 = h` near 0.
fn smoothstep_integral_inverse(h: f64) -> f64 {
    let h = h.clamp(0.0, 0.5);
    let big_h = |t: f64| t * t * t * (1.0 - 0.5 * t);
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    let mut t = h.cbrt().min(1.0);
    for _ in 0..100 {
        let f = big_h(t) - h;
        if f == 0.0 {
            return t;
        }
        if f > 0.0 {
            hi = t;
        } else {
            lo = t;
        }
        let slope = t * t * (3.0 - 2.0 * t);
        let mut next = if slope > 0.0 { t - f / slope } else { f64::NAN };
        if !(next >= lo && next <= hi) {
            next = 0.5 * (lo + hi);
        }
        if (next - t).abs() <= 1e-15 || hi - lo <= 1e-15 {
            return next;
        }
        t = next;
    }
    t
}
