//! Points on surfaces as the integrators see them: the camera's receivers (from the
//! G-buffer), the points rays hit, and shadow rays toward the light.
//!
//! Surfaces are two-sided Lambertian reflectors ([`crate::scene::Triangle::facing_normal`]): at a hit the
//! normals are turned toward the ray's origin, at a receiver toward the camera. A ray
//! leaving a surface starts at `p + epsilon * n_g` ([`SceneBvh::epsilon`], `n_g` the facing
//! geometric normal) and never goes below the geometric surface: a direction with
//! `n_g . w <= 0` carries nothing (the surface is opaque), even where an interpolated
//! shading normal would allow it.

use glam::Vec3;

use crate::raster::{NO_TRIANGLE, SurfaceBuffer};
use crate::scene::{Light, PointLight, Scene, SpotLight, facing_normals};
use crate::shading::direct;
use crate::trace::bvh::{Hit, SceneBvh};

/// A point on a surface with its facing normals and albedo.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfacePoint {
    /// Position, metres.
    pub position: Vec3,
    /// Unit shading normal, turned to the side that is looked at.
    pub normal: Vec3,
    /// Unit geometric normal, same side.
    pub geometric: Vec3,
    /// Diffuse albedo `rho`.
    pub albedo: Vec3,
}

impl SurfacePoint {
    /// The camera's receiver at row-major pixel `k` of `gbuffer`, or `None` where the pixel
    /// sees nothing (or names a triangle `scene` does not have).
    pub fn receiver(scene: &Scene, gbuffer: &SurfaceBuffer, k: usize) -> Option<SurfacePoint> {
        let t = *gbuffer.triangle.get(k)?;
        if t == NO_TRIANGLE {
            return None;
        }
        let tri = scene.triangles.get(t as usize)?;
        let position = gbuffer.position[k];
        let normal = gbuffer.normal[k];
        let (geometric, _) = tri.facing_normal(normal, scene.camera.eye - position);
        Some(SurfacePoint {
            position,
            normal,
            geometric,
            albedo: gbuffer.albedo[k],
        })
    }

    /// The point `hit` of a ray travelling along `direction`, normals facing the ray's
    /// origin. `bvh` is the tree the hit came from (built over `scene.triangles`: its
    /// geometric normals are the triangles'). `None` when the hit names a triangle `scene`
    /// does not have.
    #[inline]
    pub fn at_hit(
        scene: &Scene,
        bvh: &SceneBvh,
        hit: &Hit,
        direction: Vec3,
    ) -> Option<SurfacePoint> {
        let tri = scene.triangles.get(hit.triangle as usize)?;
        let geometric = bvh
            .geometric_normal(hit.triangle)
            .unwrap_or_else(|| tri.geometric_normal());
        let position = hit.point(tri);
        let [n0, n1, n2] = tri.normals;
        let shading = if n0 == n1 && n1 == n2 && n0.is_normalized() {
            // Flat shading: the vertex normal as is, as the rasterizer takes it.
            n0
        } else {
            hit.shading_normal(tri)
        };
        let (geometric, normal) = facing_normals(geometric, shading, -direction);
        let albedo = scene.albedo_at(hit.triangle, hit.barycentric);
        Some(SurfacePoint {
            position,
            normal,
            geometric,
            albedo,
        })
    }

    /// The point `hit` with its normals turned toward `towards` (a vector from the point,
    /// for example toward the light). `None` when the hit names a triangle `scene` does not
    /// have.
    #[inline]
    pub fn at_hit_facing(
        scene: &Scene,
        bvh: &SceneBvh,
        hit: &Hit,
        towards: Vec3,
    ) -> Option<SurfacePoint> {
        SurfacePoint::at_hit(scene, bvh, hit, -towards)
    }

    /// The origin of rays leaving this point on its facing side.
    pub fn spawn(&self, bvh: &SceneBvh) -> Vec3 {
        self.position + self.geometric * bvh.epsilon()
    }
}

/// The irradiance [W/m^2] `light` delivers to `p` through its shading normal, with
/// visibility by a shadow ray: [`direct::irradiance`] when the segment from `p` (moved off
/// its surface) to the light is free (toward infinity for a directional light), zero
/// otherwise or when the light lies below `p`'s geometric surface.
pub fn shadowed_irradiance(bvh: &SceneBvh, light: &Light, p: &SurfacePoint) -> Vec3 {
    let (e, to_light) = direct::irradiance(light, p.position, p.normal);
    if e == Vec3::ZERO || p.geometric.dot(to_light) <= 0.0 {
        return Vec3::ZERO;
    }
    if light_visible(bvh, light, p) {
        e
    } else {
        Vec3::ZERO
    }
}

/// Whether the light is visible from `p` (moved off its surface along its facing geometric
/// normal): a shadow ray toward the spot or point light's position (stopping `epsilon` short of it)
/// or along the directional light's reverse direction, to infinity.
pub fn light_visible(bvh: &SceneBvh, light: &Light, p: &SurfacePoint) -> bool {
    let origin = p.spawn(bvh);
    match light {
        Light::Spot(SpotLight { position, .. }) | Light::Point(PointLight { position, .. }) => {
            let d = *position - origin;
            let dist = d.length();
            if dist <= bvh.epsilon() {
                return true;
            }
            !bvh.occluded(origin, d / dist, 0.0, dist - bvh.epsilon())
        }
        Light::Directional(d) => {
            let w = -d.direction.normalize_or_zero();
            !bvh.occluded(origin, w, 0.0, f32::INFINITY)
        }
    }
}

/// Whether the segment between two surface points (each moved off its surface along its
/// facing geometric normal) is free of triangles.
pub fn mutually_visible(bvh: &SceneBvh, a: &SurfacePoint, b: &SurfacePoint) -> bool {
    let (pa, pb) = (a.spawn(bvh), b.spawn(bvh));
    let d = pb - pa;
    let dist = d.length();
    if dist <= 2.0 * bvh.epsilon() {
        return true;
    }
    !bvh.occluded(pa, d / dist, 0.0, dist - bvh.epsilon())
}
