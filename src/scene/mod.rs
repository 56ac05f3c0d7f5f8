//! The scene: triangles with diffuse materials, a camera and lights.
//!
//! A [`Scene`] is plain data. It is made by [`file::load_scene`] from a scene file (or
//! [`file::builtin_cornell`] for the embedded Cornell box), which returns the run's
//! [`crate::settings::Settings`] beside it, and read by every later stage.
//! Surfaces are two-sided Lambertian reflectors: every stage uses the side that faces the
//! point it is looking from (see [`Triangle::facing_normal`]).

pub mod camera;
pub mod file;
pub mod generate;
pub mod gltf;
pub mod light;
pub mod mesh;
pub mod shape;
pub mod texture;
pub mod transform;

use std::sync::Arc;

use glam::{Vec2, Vec3};

pub use camera::Camera;
pub use light::{
    DirectionalLight, Light, MapRegion, PointLight, PunctualLight, SpotFalloff, SpotLight,
};
pub use texture::Texture;

/// A diffuse material.
#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    /// The material's name (from the MTL file).
    pub name: String,
    /// Diffuse albedo `rho`, linear RGB in [0, 1] (the MTL file's `Kd`). A material with a
    /// texture ([`Textures::maps`]) has albedo `Kd * texture(uv)` ([`albedo`]).
    pub albedo: Vec3,
}

/// The diffuse textures of a scene and the texture coordinates that address them.
///
/// Kept beside [`Scene::materials`] and [`Scene::triangles`] rather than inside
/// [`Material`] and [`Triangle`], so that untextured scenes (and code that builds scenes)
/// carry nothing: [`Textures::default`] is empty. The textures themselves are immutable and
/// shared ([`Arc`]), so a scene stays cheap to clone.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Textures {
    /// The diffuse texture (`map_Kd`) of each material, indexed like [`Scene::materials`].
    /// Shorter than the materials (empty for an untextured scene): the materials past its
    /// end have no texture.
    pub maps: Vec<Option<Arc<Texture>>>,
    /// The texture coordinates `(u, v)` at the three vertices of each triangle, indexed
    /// like [`Scene::triangles`]; empty when no material has a texture, else one entry per
    /// triangle (zero for triangles of untextured materials).
    pub texcoords: Vec<[Vec2; 3]>,
}

impl Textures {
    /// No textures: every material's albedo is its `Kd`.
    pub const NONE: Textures = Textures {
        maps: Vec::new(),
        texcoords: Vec::new(),
    };

    /// Whether no material has a texture.
    pub fn is_empty(&self) -> bool {
        self.maps.iter().all(Option::is_none)
    }

    /// The texture of material `material`, if it has one.
    pub fn map(&self, material: u32) -> Option<&Texture> {
        self.maps.get(material as usize)?.as_deref()
    }
}

/// The diffuse albedo `rho` at barycentric coordinates `barycentric = (b1, b2)` of triangle
/// `triangle` (the point `(1 - b1 - b2) p0 + b1 p1 + b2 p2`), whose material is `material`:
/// the material's `Kd`, times its texture at the interpolated texture coordinates
/// `(1 - b1 - b2) uv0 + b1 uv1 + b2 uv2` when it has one ([`Texture::sample`]).
///
/// The one albedo lookup of the crate: the camera G-buffer and the RSM (both through the
/// rasterizer) and the path tracer's hits call it, so every stage sees the same albedo at
/// the same point. A textured material on a triangle without texture coordinates (the
/// loaders never produce one: a textured material on faces without `vt` is an error) uses
/// `Kd` alone; an unknown material gives zero.
pub fn albedo(
    materials: &[Material],
    textures: &Textures,
    triangle: u32,
    material: u32,
    barycentric: Vec2,
) -> Vec3 {
    let Some(m) = materials.get(material as usize) else {
        return Vec3::ZERO;
    };
    let Some(map) = textures.map(material) else {
        return m.albedo;
    };
    let Some([uv0, uv1, uv2]) = textures.texcoords.get(triangle as usize) else {
        return m.albedo;
    };
    let (b1, b2) = (barycentric.x, barycentric.y);
    let uv = *uv0 * (1.0 - b1 - b2) + *uv1 * b1 + *uv2 * b2;
    m.albedo * map.sample(uv)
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

    /// Turns the geometric normal to the side of the surface that faces `towards` (a
    /// vector from the surface toward the viewer or the light), and `shading` to the same
    /// side as that geometric normal: the two-sided convention every stage follows.
    /// Returns `(geometric, shading)`.
    ///
    /// The shading normal is oriented by the geometric one, not by `towards`, so that it
    /// stays continuous over a smooth surface, and so that a mesh whose winding disagrees
    /// with its vertex normals (common in OBJ files) is shaded the same either way.
    pub fn facing_normal(&self, shading: Vec3, towards: Vec3) -> (Vec3, Vec3) {
        facing_normals(self.geometric_normal(), shading, towards)
    }
}

/// [`Triangle::facing_normal`] for a triangle whose unit geometric normal
/// ([`Triangle::geometric_normal`]) `geometric` is already known: the same two-sided
/// convention and the same bits, without recomputing the normal. Returns
/// `(geometric, shading)`, both turned to the side of `towards`.
#[inline]
pub fn facing_normals(geometric: Vec3, shading: Vec3, towards: Vec3) -> (Vec3, Vec3) {
    let ng = if geometric.dot(towards) < 0.0 {
        -geometric
    } else {
        geometric
    };
    let ns = if shading.dot(ng) < 0.0 {
        -shading
    } else {
        shading
    };
    (ng, ns)
}

/// `max(0, n_s . w) / |n_g . w|`: the factor that turns a quantity measured with the
/// geometric cosine toward `w` into the same quantity with the shading cosine, for a
/// surface with unit shading normal `shading` (`n_s`) and unit geometric normal `geometric`
/// (`n_g`). `w` need not be normalised. Zero where `n_g . w = 0` (the direction grazes the
/// surface) or the shading normal faces away from `w`.
///
/// The crate's shading-normal convention (ARCHITECTURE.md): the incident cosines of the
/// one-bounce integral (the light's at the bouncing point `y`, and `y`'s light arriving at
/// the receiver `x`) use the shading normal, while areas and solid angles are measured on
/// the geometric surface, and a Lambertian `y` emits the same radiance in every direction
/// (so its emitter cosine is the geometric one). Where a quantity comes with the geometric
/// incident cosine built in (the RSM's flux `rho I dOmega`, a light ray's flux), this
/// factor converts it. It is exactly 1 where the shading normal is the geometric one
/// (flat-shaded faces: the rasterizer and the path tracer then use the vertex normal as is,
/// not re-normalised).
pub fn shading_cosine_factor(shading: Vec3, geometric: Vec3, w: Vec3) -> f32 {
    if shading == geometric || shading == -geometric {
        // Flat shading: exactly the geometric quantity (the paper's formula, bit for bit).
        return if shading.dot(w) > 0.0 { 1.0 } else { 0.0 };
    }
    let cos_g = geometric.dot(w).abs();
    let cos_s = shading.dot(w);
    if cos_g > 0.0 && cos_s > 0.0 {
        cos_s / cos_g
    } else {
        0.0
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
    /// The materials' diffuse textures and the triangles' texture coordinates
    /// ([`Textures::default`] when the scene has none).
    pub textures: Textures,
    /// The camera.
    pub camera: Camera,
    /// The lights (at least one).
    pub lights: Vec<Light>,
    /// How many zero-area or non-finite triangles the loader skipped.
    pub skipped_triangles: usize,
}

impl Scene {
    /// A 64-bit digest of everything that decides a rendered value: every triangle's
    /// positions, normals and material, the materials' albedos, the textures' texels and
    /// coordinates, the camera and the lights (their exact bits: FNV-1a). Two runs whose
    /// scenes differ in any of these have different digests (up to hash collisions); the
    /// file names and [`Scene::source`] do not enter it. Tiles of one run carry the same
    /// digest ([`crate::render::tile`]).
    pub fn digest(&self) -> u64 {
        let mut h = Fnv1a::default();
        let vec = |h: &mut Fnv1a, v: Vec3| {
            for x in v.to_array() {
                h.write(&x.to_bits().to_le_bytes());
            }
        };
        h.write(&(self.triangles.len() as u64).to_le_bytes());
        for t in &self.triangles {
            for &p in t.positions.iter().chain(&t.normals) {
                vec(&mut h, p);
            }
            h.write(&t.material.to_le_bytes());
        }
        h.write(&(self.materials.len() as u64).to_le_bytes());
        for m in &self.materials {
            vec(&mut h, m.albedo);
        }
        for map in &self.textures.maps {
            match map {
                Some(t) => {
                    h.write(&[1]);
                    h.write(&t.width().to_le_bytes());
                    h.write(&t.height().to_le_bytes());
                    for &v in t.texels() {
                        vec(&mut h, v);
                    }
                }
                None => h.write(&[0]),
            }
        }
        for uv in self.textures.texcoords.iter().flatten() {
            for x in uv.to_array() {
                h.write(&x.to_bits().to_le_bytes());
            }
        }
        // The camera and lights through their exact `Debug` form (shortest round-trip
        // floats: equal text means equal bits).
        h.write(format!("{:?}", self.camera).as_bytes());
        h.write(format!("{:?}", self.lights).as_bytes());
        h.0
    }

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

    /// The distance from `x` to the nearest triangle, metres, when it is below `within`;
    /// `within` otherwise. Triangles whose bounding box lies `within` or farther from `x`
    /// are skipped without the exact test, so the common case costs a pass of box tests.
    pub fn clearance(&self, x: Vec3, within: f32) -> f32 {
        let mut best = f64::from(within);
        let xd = x.as_dvec3();
        for t in &self.triangles {
            let lo = t.positions[0].min(t.positions[1]).min(t.positions[2]);
            let hi = t.positions[0].max(t.positions[1]).max(t.positions[2]);
            let gap = (lo - x).max(x - hi).max(Vec3::ZERO).as_dvec3().length();
            if gap >= best {
                continue;
            }
            let d = file::point_triangle_distance(xd, t.positions.map(|p| p.as_dvec3()));
            best = best.min(d);
        }
        best as f32
    }

    /// The constant albedo `Kd` of a triangle's material (without its texture: see
    /// [`Scene::albedo_at`]).
    pub fn albedo(&self, triangle: u32) -> Vec3 {
        self.materials[self.triangles[triangle as usize].material as usize].albedo
    }

    /// The albedo at barycentric coordinates `(b1, b2)` of triangle `triangle`, texture
    /// included ([`albedo`]); zero for an unknown triangle.
    pub fn albedo_at(&self, triangle: u32, barycentric: Vec2) -> Vec3 {
        let Some(t) = self.triangles.get(triangle as usize) else {
            return Vec3::ZERO;
        };
        albedo(
            &self.materials,
            &self.textures,
            triangle,
            t.material,
            barycentric,
        )
    }
}

/// The 64-bit FNV-1a hash, for [`Scene::digest`]: fixed constants, the same on every
/// machine and toolchain.
struct Fnv1a(u64);

impl Default for Fnv1a {
    fn default() -> Self {
        Fnv1a(0xcbf2_9ce4_8422_2325)
    }
}

impl Fnv1a {
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 ^= u64::from(b);
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
}
