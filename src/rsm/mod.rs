//! Pass 1: the reflective shadow map.
//!
//! The scene is rasterized from the light ([`crate::raster::rasterize`]) into a square map
//! of `N x N` texels. Every texel `p` that sees a surface stores its world position `x_p`,
//! its unit normal `n_p` (facing the light), its linear depth along the light's axis, and
//! its *reflected flux* (`docs/definitions.md`):
//!
//! * spot light: `Phi_p = rho(x_p) * I(w_p) * dOmega_p`, where `w_p` is the direction
//!   through the texel's centre and `dOmega_p` the texel's exact solid angle
//!   ([`frame::rectangle_solid_angle`]; it falls off roughly as `cos^3` of the angle to the
//!   axis, so it is not constant over the map);
//! * directional light: `Phi_p = rho(x_p) * E * A_p`, `A_p` the texel's area perpendicular
//!   to the light;
//! * point light: a cube map of six `N x N` faces (`cube`; the planes hold `6 N^2`
//!   texels, face-major), `Phi_p = rho(x_p) * I * dOmega_p`.
//!
//! The texel's own area and orientation never enter: storing flux is the paper's key
//! choice. Empty texels have zero flux, zero normal and infinite depth.
//!
//! `rho(x_p)` is the albedo at the texel's point, texture included
//! ([`crate::scene::albedo`], through the rasterizer).
//!
//! **Shading normals.** The flux above is `rho E A_p` with the irradiance `E` measured with
//! the *geometric* cosine at the texel (`A_p = d^2 dOmega_p / cos_g`). The light's incident
//! cosine uses the shading normal, as the direct light and the path tracer do
//! ([`crate::scene::shading_cosine_factor`], ARCHITECTURE.md), so the stored flux is
//!
//! ```text
//! Phi_p = rho(x_p) * I(w_p) * dOmega_p * max(0, cos_s) / cos_g      (spot)
//! Phi_p = rho(x_p) * E * A_p * max(0, cos_s) / cos_g                (directional)
//! ```
//!
//! with `cos_s` the interpolated shading normal's cosine and `cos_g` the geometric
//! normal's, both toward the light. On flat-shaded faces the factor is exactly 1 and this
//! is the paper's formula.
//!
//! The stored normal `n_p` is the *face* (geometric) normal of the triangle the texel sees,
//! even on a smooth-shaded mesh. It enters the gather only as the emitter's cosine
//! `n_p . (x - x_p)`, which converts the texel's area into the solid angle it subtends at
//! the receiver: a property of the actual, flat surface (a Lambertian texel's radiance
//! `Phi_p / (pi A_p)` is the same in every direction; there is no shading cosine on the way
//! out). An interpolated normal would also make texels light receivers on their own facet
//! (`n_p . (x - x_p) != 0` for coplanar points) with the `1/d^4` of nearby points: a
//! convex tessellated sphere would light itself. With face normals a convex mesh never
//! does, exactly.

pub(crate) mod cube;
pub(crate) mod faces;
pub(crate) mod frame;
pub(crate) mod shadow;

use glam::Vec3;
use rayon::prelude::*;

use crate::raster::{self, NO_TRIANGLE, Viewpoint};
use crate::scene::{Light, Scene, SpotFalloff, SpotLight};

pub use frame::{LightFrame, MapKind};

/// A reflective shadow map: plain per-texel planes, row-major, row 0 at the top (for a
/// cube map, six faces one after the other: see `cube`).
#[derive(Clone, Debug)]
pub struct Rsm {
    /// The map's geometry (projection, texel solid angles).
    pub frame: LightFrame,
    /// World position `x_p` of the surface each texel sees, metres (zero where empty).
    pub position: Vec<Vec3>,
    /// Unit normal `n_p` of the face the texel sees (the geometric normal, not the
    /// interpolated shading normal), facing the light (zero where empty).
    pub normal: Vec<Vec3>,
    /// Reflected flux `Phi_p`, watts, linear RGB (zero where empty).
    pub flux: Vec<Vec3>,
    /// Linear depth along the light's axis, metres (`+inf` where empty).
    pub depth: Vec<f32>,
    /// Diffuse albedo `rho(x_p)` (zero where empty).
    pub albedo: Vec<Vec3>,
    /// Index of the triangle each texel sees, or [`NO_TRIANGLE`].
    pub triangle: Vec<u32>,
}

impl Rsm {
    /// Renders the RSM of `light` over `scene` at `size x size` texels (per face of a point
    /// light's cube map).
    pub fn render(scene: &Scene, light: &Light, size: u32) -> Rsm {
        let bounds = scene.bounds();
        // A light nearer a surface than the default near distance must not clip it away.
        let near_limit = light.position().map_or(f32::INFINITY, |x| {
            0.5 * scene.clearance(x, 2e-4 * (bounds.1 - bounds.0).length().max(1e-3))
        });
        let frame = LightFrame::with_near_limit(light, bounds, size, near_limit);
        let viewpoint = match light {
            Light::Spot(s) => Viewpoint::Point(s.position),
            Light::Directional(d) => Viewpoint::Direction(d.direction),
            Light::Point(p) => return cube::render(scene, p, frame, size),
        };
        let buffer = raster::rasterize_textured(
            &scene.triangles,
            &scene.materials,
            &scene.textures,
            frame.view_projection,
            viewpoint,
            size,
            size,
        );
        let n = size as usize;
        let solid_angles = frame.texel_solid_angles();
        let cones = match light {
            Light::Spot(spot) => Cones::new(spot),
            Light::Directional(_) | Light::Point(_) => Cones::NONE,
        };
        let flux: Vec<Vec3> = (0..n * n)
            .into_par_iter()
            .map(|k| {
                if buffer.triangle[k] == NO_TRIANGLE {
                    return Vec3::ZERO;
                }
                let (i, j) = ((k % n) as u32, (k / n) as u32);
                let incident = match light {
                    Light::Spot(spot) => {
                        let w = frame.texel_direction(i, j);
                        cones.intensity_towards(spot, w) * solid_angles[k] as f32
                    }
                    Light::Directional(_) | Light::Point(_) => incident_flux(&frame, light, i, j),
                };
                buffer.albedo[k] * incident * shading_factor(scene, &buffer, k, viewpoint)
            })
            .collect();
        let depth = (0..n * n)
            .into_par_iter()
            .map(|k| {
                if buffer.triangle[k] == NO_TRIANGLE {
                    f32::INFINITY
                } else {
                    frame.depth(buffer.position[k])
                }
            })
            .collect();
        let normal = (0..n * n)
            .into_par_iter()
            .map(|k| face_normal(scene, &buffer, k, viewpoint))
            .collect();
        Rsm {
            frame,
            position: buffer.position,
            normal,
            flux,
            depth,
            albedo: buffer.albedo,
            triangle: buffer.triangle,
        }
    }

    /// The map's side `N` in texels (of one face, for a cube map).
    pub fn size(&self) -> u32 {
        self.frame.size
    }

    /// The number of texels that see a surface.
    pub fn covered_texels(&self) -> usize {
        self.triangle.iter().filter(|&&t| t != NO_TRIANGLE).count()
    }
}

/// The normal `n_p` stored for texel `k`: the face normal of the triangle it sees, facing
/// the light, not the interpolated one (module docs); zero where empty.
pub(crate) fn face_normal(
    scene: &Scene,
    buffer: &raster::SurfaceBuffer,
    k: usize,
    viewpoint: Viewpoint,
) -> Vec3 {
    let Some(tri) = scene.triangles.get(buffer.triangle[k] as usize) else {
        return Vec3::ZERO;
    };
    let towards = match viewpoint {
        Viewpoint::Point(p) => p - buffer.position[k],
        Viewpoint::Direction(d) => -d,
    };
    tri.facing_normal(buffer.normal[k], towards).0
}

/// The shading-normal factor of texel `k`'s flux: `max(0, cos_s) / cos_g` of the direction
/// toward the light ([`crate::scene::shading_cosine_factor`]; 1 on flat faces).
pub(crate) fn shading_factor(
    scene: &Scene,
    buffer: &raster::SurfaceBuffer,
    k: usize,
    viewpoint: Viewpoint,
) -> f32 {
    let Some(tri) = scene.triangles.get(buffer.triangle[k] as usize) else {
        return 0.0;
    };
    let to_light = match viewpoint {
        Viewpoint::Point(p) => p - buffer.position[k],
        Viewpoint::Direction(d) => -d,
    };
    crate::scene::shading_cosine_factor(buffer.normal[k], tri.geometric_normal(), to_light)
}

/// A spot light's beam and cutoff cones as cosines, with a margin: inside the beam cone
/// the linear-angle falloff is exactly 1 and outside the cutoff cone exactly 0, so there
/// [`Cones::intensity_towards`] skips the arc cosine of [`SpotLight::intensity_towards`]
/// and returns the same value bit for bit. The falloffs in the cosine need no arc cosine,
/// so they take no shortcut ([`Cones::NONE`]).
struct Cones {
    /// `cos(beam - MARGIN)`: a larger cosine is surely within the beam angle.
    cos_inside: f32,
    /// `cos(cutoff + MARGIN)`: a smaller cosine is surely beyond the cutoff angle.
    cos_outside: f32,
}

impl Cones {
    /// Radians, far above `acos`'s rounding error (about 1e-7 rad).
    const MARGIN: f64 = 1e-4;
    /// No shortcut.
    const NONE: Cones = Cones {
        cos_inside: f32::INFINITY,
        cos_outside: f32::NEG_INFINITY,
    };

    fn new(spot: &SpotLight) -> Cones {
        if spot.falloff != SpotFalloff::LinearAngle {
            return Cones::NONE;
        }
        let beam = f64::from(spot.beam_angle) - Cones::MARGIN;
        let cutoff = f64::from(spot.cutoff_angle) + Cones::MARGIN;
        Cones {
            cos_inside: if beam > 0.0 {
                beam.cos() as f32
            } else {
                f32::INFINITY
            },
            cos_outside: if cutoff < std::f64::consts::PI {
                cutoff.cos() as f32
            } else {
                f32::NEG_INFINITY
            },
        }
    }

    /// [`SpotLight::intensity_towards`], bit for bit.
    #[inline]
    fn intensity_towards(&self, spot: &SpotLight, w: Vec3) -> Vec3 {
        let c = w.dot(spot.direction);
        if c > self.cos_inside {
            spot.intensity * 1.0
        } else if c < self.cos_outside {
            spot.intensity * 0.0
        } else {
            spot.intensity_towards(w)
        }
    }
}

/// The radiant flux (W) the light sends through texel `(i, j)` of its map, before
/// reflection: `I(w_p) dOmega_p` for a spot, `E A_p` for a directional light, `I dOmega_p`
/// for a point light (`j` the strip row of the cube, see `frame`).
pub fn incident_flux(frame: &LightFrame, light: &Light, i: u32, j: u32) -> Vec3 {
    match light {
        Light::Spot(spot) => {
            let w = frame.texel_direction(i, j);
            spot.intensity_towards(w) * frame.texel_solid_angle(i, j) as f32
        }
        Light::Directional(dir) => dir.irradiance * frame.texel_area() as f32,
        Light::Point(point) => point.intensity * frame.texel_solid_angle(i, j) as f32,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The shortcut agrees with the arc-cosine path bit for bit, in particular at directions
    /// a hair inside and outside both cone boundaries.
    #[test]
    fn cones_give_the_spot_intensity_bit_for_bit() {
        let cases = [(30.0f32, 45.0f32), (0.0, 10.0), (5.0, 5.0), (60.0, 180.0)];
        for ((beam, cutoff), falloff) in cases
            .into_iter()
            .flat_map(|c| SpotFalloff::ALL.map(|f| (c, f)))
        {
            let spot = SpotLight {
                position: Vec3::ZERO,
                direction: Vec3::new(0.0, -1.0, 0.0),
                intensity: Vec3::new(3.0, 2.0, 1.0),
                beam_angle: beam.to_radians(),
                cutoff_angle: cutoff.to_radians(),
                falloff,
            };
            let cones = Cones::new(&spot);
            let mut angles: Vec<f32> = (0..=20_000).map(|k| k as f32 * 0.009).collect();
            for edge in [beam, cutoff] {
                let e = edge.to_radians();
                angles.extend((-2000..=2000).map(|k| e + k as f32 * 1e-7));
            }
            for theta in angles {
                let w = Vec3::new(theta.sin(), -theta.cos(), 0.0).normalize();
                let (a, b) = (cones.intensity_towards(&spot, w), spot.intensity_towards(w));
                assert_eq!(
                    a.to_array().map(f32::to_bits),
                    b.to_array().map(f32::to_bits),
                    "beam {beam}, cutoff {cutoff}, {falloff:?}, theta {theta}"
                );
            }
        }
    }
}
