//! The software rasterizer: the camera's G-buffer and the light's RSM are both made here.
//!
//! INTERFACE (implementation pending): see the helper's task.

use glam::{Mat4, Vec3};

use crate::scene::{Material, Triangle};

/// Marks a pixel that no triangle covers in [`SurfaceBuffer::triangle`].
pub const NO_TRIANGLE: u32 = u32::MAX;

/// Where the rasterized view is seen from, to orient the two-sided surfaces' normals.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Viewpoint {
    /// A perspective view from this point (camera eye, spot light position), metres.
    Point(Vec3),
    /// An orthographic view looking along this unit direction (a directional light).
    Direction(Vec3),
}

/// What the rasterizer stores per pixel: the nearest surface seen through the pixel centre.
#[derive(Clone, Debug, PartialEq)]
pub struct SurfaceBuffer {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Index of the visible triangle, or [`NO_TRIANGLE`].
    pub triangle: Vec<u32>,
    /// Normalised device depth `z/w` in [0, 1] of the visible surface (1 where empty).
    pub ndc_depth: Vec<f32>,
    /// World position, metres (perspective-correct); zero where empty.
    pub position: Vec<Vec3>,
    /// Unit shading normal, oriented toward the viewpoint; zero where empty.
    pub normal: Vec<Vec3>,
    /// Diffuse albedo of the visible triangle's material; zero where empty.
    pub albedo: Vec<Vec3>,
}

/// Rasterizes `triangles` seen through `view_projection` into a `width` x `height` buffer.
pub fn rasterize(
    triangles: &[Triangle],
    materials: &[Material],
    view_projection: Mat4,
    viewpoint: Viewpoint,
    width: u32,
    height: u32,
) -> SurfaceBuffer {
    let _ = (triangles, materials, view_projection, viewpoint);
    let n = width as usize * height as usize;
    SurfaceBuffer {
        width,
        height,
        triangle: vec![NO_TRIANGLE; n],
        ndc_depth: vec![1.0; n],
        position: vec![Vec3::ZERO; n],
        normal: vec![Vec3::ZERO; n],
        albedo: vec![Vec3::ZERO; n],
    }
}
