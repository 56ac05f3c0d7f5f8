//! The scene: triangles with diffuse materials, a camera and lights.
//!
//! A [`Scene`] is plain data. It is made by [`file::load_scene`] from a scene file (or
//! [`file::builtin_cornell`] for the embedded Cornell box) and read by every later stage.
//! Surfaces are two-sided Lambertian reflectors: every stage uses the side that faces the
//! point it is looking from (see [`Triangle::facing_normal`]).

pub mod camera;
pub mod file;
pub mod generate;
pub mod light;
pub mod mesh;
pub mod transform;

use glam::Vec3;

pub use camera::Camera;
pub use light::{DirectionalLight, Light, MapRegion, PointLight, SpotLight};

use crate::settings::Settings;

/// A diffuse material.
#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    /// The material's name (from the MTL file).
    pub name: String,
    /// Diffuse albedo `rho`, linear RGB in [0, 1] (the MTL file's `Kd`).
    pub albedo: Vec3,
}

/// One triangle with per-vertex shading normals.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Triangle {
    /// Vertex positions in world space, metres.
    pub positions: [Vec3; 3],
    /// Unit shading normals at the vertices (the face normal at all three when the OBJ
    /// file has none).
    pub normals: [Vec3; 3],
    /// Index into [`Scene::materials`].
    pub material: u32,
}

impl Triangle {
    /// The unnormalised geometric normal `(p1 - p0) x (p2 - p0)` (counter-clockwise winding).
    pub fn cross(&self) -> Vec3 {
        let [p0, p1, p2] = self.positions;
        (p1 - p0).cross(p2 - p0)
    }

    /// The unit geometric normal (counter-clockwise winding); zero for a degenerate triangle.
    pub fn geometric_normal(&self) -> Vec3 {
        self.cross().normalize_or_zero()
    }

    /// The triangle's area in square metres.
    pub fn area(&self) -> f32 {
        0.5 * self.cross().length()
    }

    /// Flips `shading` (and the geometric normal) to the side of the surface that faces
    /// `towards` (a vector from the surface toward the viewer or the light): the two-sided
    /// convention every stage follows. Returns `(geometric, shading)`.
    pub fn facing_normal(&self, shading: Vec3, towards: Vec3) -> (Vec3, Vec3) {
        let ng = self.geometric_normal();
        if ng.dot(towards) < 0.0 {
            (-ng, -shading)
        } else {
            (ng, shading)
        }
    }
}

/// A complete scene, ready to render.
#[derive(Clone, Debug)]
pub struct Scene {
    /// Where the scene came from (a path, or `<built-in cornell>`), for messages.
    pub source: String,
    /// Every triangle of every mesh, in file order. Degenerate triangles are not here.
    pub triangles: Vec<Triangle>,
    /// The materials that [`Triangle::material`] indexes.
    pub materials: Vec<Material>,
    /// The camera.
    pub camera: Camera,
    /// The lights (at least one).
    pub lights: Vec<Light>,
    /// The RSM, gather and shadow parameters from the scene file.
    pub settings: Settings,
    /// How many zero-area or non-finite triangles the loader skipped.
    pub skipped_triangles: usize,
}

impl Scene {
    /// The axis-aligned bounds `(min, max)` of all triangles, metres. `(0, 0)` when empty.
    pub fn bounds(&self) -> (Vec3, Vec3) {
        let mut lo = Vec3::splat(f32::INFINITY);
        let mut hi = Vec3::splat(f32::NEG_INFINITY);
        for t in &self.triangles {
            for p in t.positions {
                lo = lo.min(p);
                hi = hi.max(p);
            }
        }
        if lo.x > hi.x {
            (Vec3::ZERO, Vec3::ZERO)
        } else {
            (lo, hi)
        }
    }

    /// The albedo of a triangle.
    pub fn albedo(&self, triangle: u32) -> Vec3 {
        self.materials[self.triangles[triangle as usize].material as usize].albedo
    }
}
