//! The software rasterizer: the camera's G-buffer and the light's RSM are both made here.
//!
//! [`rasterize`] turns triangles and a view-projection matrix into a [`SurfaceBuffer`]: per
//! pixel, the nearest surface seen through the pixel centre. The algorithm, in the order it
//! runs:
//!
//! 1. **Setup** (parallel over fixed chunks of triangles). Each vertex goes to clip space,
//!    `clip = view_projection * (p, 1)` (`f32`, then exact conversion to `f64`); triangles with
//!    a non-finite coordinate are skipped. The visible volume is `-w <= x, y <= w`,
//!    `0 <= z <= w` (see [`crate::scene::transform`]).
//! 2. **Clipping** (module `clip`): Sutherland–Hodgman in homogeneous coordinates against the
//!    near plane `z >= 0` (so triangles crossing it are cut, not dropped), the far plane
//!    `z <= w`, and a guard band `|x|, |y| <= g w` (`g >= 2`) in place of the screen's side
//!    planes: the screen edge is handled by clamping bounding boxes, and clipping is needed
//!    only to keep the fixed-point coordinates in range. This works alike for perspective
//!    (`w` = view depth) and orthographic (`w = 1`) matrices. A clipped polygon is drawn as
//!    a fan of triangles.
//! 3. **Snapping**: screen coordinates (pixels, `y` down, pixel `(i, j)` centred at
//!    `(i + 0.5, j + 0.5)`, i.e. NDC `x = 2 (i + 0.5) / W - 1`, `y = 1 - 2 (j + 0.5) / H`)
//!    are rounded to 1/256 pixel ([`SUBPIXEL_BITS`] = 8) and held as integers. Triangles of
//!    zero snapped area are dropped; both windings are drawn (surfaces are two-sided).
//! 4. **Binning and scan** (parallel over bands of [`BAND_ROWS`] rows). Coverage is decided
//!    by three edge functions evaluated *exactly* in `i64` at pixel centres, stepped
//!    incrementally along each row, with the **top-left fill rule** of the `y`-down grid: a
//!    centre exactly on an edge belongs to the triangle when the edge is a top edge
//!    (horizontal, interior below) or a left edge; two triangles sharing an edge therefore
//!    cover each centre on it exactly once, and a closed mesh has no cracks or double hits.
//!    The guard band bounds snapped coordinates by `2^29`, so edge functions stay below
//!    `2^61` and cannot overflow.
//! 5. **Depth test**: NDC depth `z/w` is affine in screen space; it is interpolated from the
//!    snapped vertices (plane set up in `f64`, evaluated per pixel in `f32` relative to the
//!    triangle's own reference pixel, never accumulated across bands). The nearest wins; on
//!    an exact tie, the smaller triangle index. Depth and index are packed into one `u64`
//!    key (depth bits high, index low) and the minimum key is kept, so the result does not
//!    depend on the order in which triangles arrive, nor on the number of threads.
//! 6. **Attributes** (per covered pixel, once, after the depth test): the
//!    perspective-correct barycentric coordinates `b` of the pixel centre on the *original*
//!    (unclipped) triangle are computed in `f64` in closed form: with `M` the 3x3 matrix of
//!    the vertices' clip `(x, y, w)` as columns and `q = (ndc_x, ndc_y, 1)` the pixel
//!    centre, `b = adj(M) q / (1 . adj(M) q)`. This is exactly the classic interpolation of
//!    `b/w` and `1/w` in screen space (Olano and Greer 1997), and also holds where vertices
//!    lie behind the viewer, so the clipper's new vertices need no attributes. World
//!    position and shading normal are `sum b_k p_k` and `normalize(sum b_k n_k)`; the stored
//!    position is thus the intersection of the pixel-centre ray with the triangle's plane,
//!    to `f64` precision before the final rounding to `f32`. The normal is then turned to
//!    face the viewpoint ([`Triangle::facing_normal`]). The albedo is
//!    [`crate::scene::albedo`] at `(b_1, b_2)` (rounded to `f32`): the material's `Kd`,
//!    times its texture at the interpolated texture coordinates, the same lookup the path
//!    tracer makes at a ray's hit.
//!
//! Nothing here panics on any input: non-finite or huge coordinates are skipped or clipped,
//! bounding boxes are clamped to the image, an out-of-range material index gives zero
//! albedo, and images with a side above [`MAX_SIDE`] are returned empty.

mod clip;
mod setup;

use glam::{DVec3, DVec4, Mat4, Vec2, Vec3};
use rayon::prelude::*;

use crate::scene::{self, Material, Textures, Triangle};
pub use setup::{BAND_ROWS, MAX_SIDE, SUBPIXEL_BITS};
use setup::{Bins, Viewport, bin_triangles, scan};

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
    /// The frame row of this buffer's first row: 0 for a whole frame, the band's first row
    /// for a band of rows cut from one ([`SurfaceBuffer::rows`]). Per-pixel random numbers
    /// are keyed by the frame's pixel index ([`SurfaceBuffer::frame_index`]), so that a band
    /// computes exactly the frame's values for its rows.
    pub first_row: u32,
}

impl SurfaceBuffer {
    /// A `width` x `height` buffer with every pixel empty.
    pub fn empty(width: u32, height: u32) -> Self {
        let n = width as usize * height as usize;
        SurfaceBuffer {
            width,
            height,
            triangle: filled(n, NO_TRIANGLE),
            ndc_depth: filled(n, 1.0),
            position: filled(n, Vec3::ZERO),
            normal: filled(n, Vec3::ZERO),
            albedo: filled(n, Vec3::ZERO),
            first_row: 0,
        }
    }

    /// The band of rows `rows` (of this buffer's own rows), as a buffer of its own that
    /// remembers where it lies in the frame ([`SurfaceBuffer::first_row`]).
    ///
    /// # Panics
    ///
    /// When `rows` is not inside `0..height` (a caller's error, not the user's).
    pub fn rows(&self, rows: std::ops::Range<u32>) -> SurfaceBuffer {
        assert!(rows.start <= rows.end && rows.end <= self.height);
        let w = self.width as usize;
        let span = rows.start as usize * w..rows.end as usize * w;
        SurfaceBuffer {
            width: self.width,
            height: rows.end - rows.start,
            triangle: self.triangle[span.clone()].to_vec(),
            ndc_depth: self.ndc_depth[span.clone()].to_vec(),
            position: self.position[span.clone()].to_vec(),
            normal: self.normal[span.clone()].to_vec(),
            albedo: self.albedo[span].to_vec(),
            first_row: self.first_row + rows.start,
        }
    }

    /// The frame's row-major index of this buffer's pixel `k`: the key of the pixel's
    /// random numbers.
    pub fn frame_index(&self, k: usize) -> usize {
        self.first_row as usize * self.width as usize + k
    }

    /// The row-major index of pixel `(i, j)` (`j = 0` at the top).
    pub fn index(&self, i: u32, j: u32) -> usize {
        j as usize * self.width as usize + i as usize
    }

    /// Per pixel, row-major: whether it sees a surface. The pixels every mean, metric and
    /// test of the program is taken over.
    pub fn covered(&self) -> Vec<bool> {
        self.triangle.iter().map(|&t| t != NO_TRIANGLE).collect()
    }
}

/// `n` copies of `value`, written in parallel (a large map's planes are tens of
/// megabytes, and their first touch is what costs).
fn filled<T: Copy + Send + Sync>(n: usize, value: T) -> Vec<T> {
    (0..n).into_par_iter().map(|_| value).collect()
}

/// Rasterizes `triangles` seen through `view_projection` into a `width` x `height` buffer.
///
/// `view_projection` maps world points to clip space as in [`crate::scene::transform`];
/// `viewpoint` orients the normals (it should be the eye of a perspective matrix, or the
/// view direction of an orthographic one). `materials` is indexed by
/// [`Triangle::material`]. See the module documentation for the exact rules (clipping,
/// fill rule, depth ties). The output is bit-identical for any number of threads.
///
/// Without textures: every material's albedo is its `Kd`. A scene's views use
/// [`rasterize_textured`] with [`crate::scene::Scene::textures`].
pub fn rasterize(
    triangles: &[Triangle],
    materials: &[Material],
    view_projection: Mat4,
    viewpoint: Viewpoint,
    width: u32,
    height: u32,
) -> SurfaceBuffer {
    rasterize_textured(
        triangles,
        materials,
        &Textures::NONE,
        view_projection,
        viewpoint,
        width,
        height,
    )
}

/// [`rasterize`] with diffuse textures: `textures` holds the materials' textures and the
/// triangles' texture coordinates ([`Textures`]), and the albedo at each pixel is
/// [`crate::scene::albedo`].
pub fn rasterize_textured(
    triangles: &[Triangle],
    materials: &[Material],
    textures: &Textures,
    view_projection: Mat4,
    viewpoint: Viewpoint,
    width: u32,
    height: u32,
) -> SurfaceBuffer {
    let mut out = SurfaceBuffer::empty(width, height);
    let Some(viewport) = Viewport::new(width, height) else {
        return out;
    };
    let bins = bin_triangles(triangles, view_projection, viewport);
    let resolver = Resolver {
        triangles,
        materials,
        textures,
        clip_rows: {
            let m = view_projection.as_dmat4();
            [m.row(0), m.row(1), m.row(3)]
        },
        viewpoint,
        width,
        height,
    };
    let band = BAND_ROWS as usize * width as usize;
    let SurfaceBuffer {
        triangle,
        ndc_depth,
        position,
        normal,
        albedo,
        ..
    } = &mut out;
    triangle
        .par_chunks_mut(band)
        .zip(ndc_depth.par_chunks_mut(band))
        .zip(position.par_chunks_mut(band))
        .zip(normal.par_chunks_mut(band))
        .zip(albedo.par_chunks_mut(band))
        .enumerate()
        .for_each(|(b, ((((triangle, depth), position), normal), albedo))| {
            let keys = depth_test(&bins, b, viewport);
            let first_row = b as u32 * BAND_ROWS;
            let mut cache = None;
            for (o, &key) in keys.iter().enumerate() {
                if key == u64::MAX {
                    continue;
                }
                let index = key as u32;
                let i = (o % width as usize) as u32;
                let j = first_row + (o / width as usize) as u32;
                let surface = resolver.resolve(index, i, j, &mut cache);
                triangle[o] = index;
                depth[o] = f32::from_bits((key >> 32) as u32);
                position[o] = surface.position;
                normal[o] = surface.normal;
                albedo[o] = surface.albedo;
            }
        });
    out
}

/// Counts, per pixel (row-major, `j = 0` at the top), the fragments every triangle produces,
/// with no depth test: the raw coverage of the fill rule, after clipping. A closed or
/// screen-covering mesh gives exactly 1 everywhere. For tests and diagnostics.
pub fn coverage_count(
    triangles: &[Triangle],
    view_projection: Mat4,
    width: u32,
    height: u32,
) -> Vec<u32> {
    let mut count = vec![0u32; width as usize * height as usize];
    let Some(viewport) = Viewport::new(width, height) else {
        return count;
    };
    let bins = bin_triangles(triangles, view_projection, viewport);
    count
        .par_chunks_mut(BAND_ROWS as usize * width as usize)
        .enumerate()
        .for_each(|(b, count)| {
            let rows = band_rows(b, viewport);
            for t in bins.band(b) {
                scan(t, rows.clone(), width, |o, _| count[o] += 1);
            }
        });
    count
}

/// The rows of band `b`.
fn band_rows(b: usize, viewport: Viewport) -> std::ops::Range<u32> {
    let start = b as u32 * BAND_ROWS;
    start..(start + BAND_ROWS).min(viewport.height())
}

/// The depth-test result of band `b`: per pixel, the minimum `(depth bits << 32) | index`
/// key over all fragments, or `u64::MAX` where none.
fn depth_test(bins: &Bins, b: usize, viewport: Viewport) -> Vec<u64> {
    let rows = band_rows(b, viewport);
    let width = viewport.width();
    let mut keys = vec![u64::MAX; (rows.end - rows.start) as usize * width as usize];
    for t in bins.band(b) {
        let index = t.index as u64;
        scan(t, rows.clone(), width, |o, z| {
            // z is in [0, 1] and not -0, so its bits order like its value.
            let key = (z.to_bits() as u64) << 32 | index;
            if let Some(k) = keys.get_mut(o)
                && key < *k
            {
                *k = key;
            }
        });
    }
    keys
}

/// The attributes of the visible surface at one pixel.
struct Surface {
    position: Vec3,
    normal: Vec3,
    albedo: Vec3,
}

/// Per-triangle data reused while consecutive pixels see the same triangle.
struct Cached {
    index: u32,
    /// Rows of `adj(M)`: `b_k` is proportional to `rows[k] . q`.
    rows: [DVec3; 3],
}

/// Computes the perspective-correct attributes of the visible triangle at a pixel centre.
struct Resolver<'a> {
    triangles: &'a [Triangle],
    materials: &'a [Material],
    textures: &'a Textures,
    /// The rows of the view-projection matrix giving clip `x`, `y` and `w`.
    clip_rows: [DVec4; 3],
    viewpoint: Viewpoint,
    width: u32,
    height: u32,
}

impl Resolver<'_> {
    /// The surface of triangle `index` seen through the centre of pixel `(i, j)`.
    fn resolve(&self, index: u32, i: u32, j: u32, cache: &mut Option<Cached>) -> Surface {
        let tri = &self.triangles[index as usize];
        let rows = match cache {
            Some(c) if c.index == index => c.rows,
            _ => {
                let [rx, ry, rw] = self.clip_rows;
                let c = tri.positions.map(|p| {
                    let p = DVec4::from((p.as_dvec3(), 1.0));
                    DVec3::new(rx.dot(p), ry.dot(p), rw.dot(p))
                });
                let rows = [c[1].cross(c[2]), c[2].cross(c[0]), c[0].cross(c[1])];
                *cache = Some(Cached { index, rows });
                rows
            }
        };
        let q = DVec3::new(
            2.0 * (i as f64 + 0.5) / self.width as f64 - 1.0,
            1.0 - 2.0 * (j as f64 + 0.5) / self.height as f64,
            1.0,
        );
        let b = DVec3::new(rows[0].dot(q), rows[1].dot(q), rows[2].dot(q));
        let sum = b.x + b.y + b.z;
        let b = b * (1.0 / sum);
        let b = if b.is_finite() {
            b
        } else {
            // The triangle's plane contains the eye: it is seen edge-on.
            DVec3::splat(1.0 / 3.0)
        };
        let [p0, p1, p2] = tri.positions.map(|p| p.as_dvec3());
        let [n0, n1, n2] = tri.normals.map(|n| n.as_dvec3());
        let position = (p0 * b.x + p1 * b.y + p2 * b.z).as_vec3();
        let [m0, m1, m2] = tri.normals;
        let shading = if m0 == m1 && m1 == m2 && m0.is_normalized() {
            // Flat shading: the vertex normal itself (re-normalising could move it by an ulp).
            m0
        } else {
            // Normalised in f32: a unit vector needs no more.
            (n0 * b.x + n1 * b.y + n2 * b.z)
                .as_vec3()
                .normalize_or_zero()
        };
        let shading = if shading == Vec3::ZERO {
            tri.geometric_normal()
        } else {
            shading
        };
        let towards = match self.viewpoint {
            Viewpoint::Point(eye) => eye - position,
            Viewpoint::Direction(d) => -d,
        };
        let (_, normal) = tri.facing_normal(shading, towards);
        let albedo = scene::albedo(
            self.materials,
            self.textures,
            index,
            tri.material,
            Vec2::new(b.y as f32, b.z as f32),
        );
        Surface {
            position,
            normal,
            albedo,
        }
    }
}
