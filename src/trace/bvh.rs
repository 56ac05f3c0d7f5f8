//! A compressed wide BVH (CWBVH, eight children per node) over the scene's triangles, built
//! with obvhs, and the two ray queries the integrators need: closest hit and occlusion.
//!
//! # Build
//!
//! [`SceneBvh::new`] builds a binary BVH with obvhs's PLOC builder, improves it with the
//! reinsertion optimizer and converts it to a CWBVH (`bvh2_to_cwbvh`, at most
//! [`MAX_PRIMS_PER_LEAF`] triangles per leaf). It works around two defects of obvhs 0.4.0:
//!
//! * **Morton codes on the box's maximum face.** The PLOC builder scales centroids into
//!   `[0, 1]` over the box it is given, and a coordinate of exactly `1.0` is encoded as
//!   `1 << 21`, which the bit interleaving masks to `0`: every triangle whose centroid lies
//!   on the scene box's maximum face (a closed room's ceiling and far walls) is sorted beside
//!   the opposite face, and the tree groups far-apart triangles (about ten times slower
//!   camera rays in a closed room). Here the box used for the Morton codes is padded by
//!   [`MORTON_PADDING`] times its diagonal on every side, so no centroid reaches `1.0`; the
//!   leaves' boxes are the triangles' own, unchanged. [`BuildOptions::pad_morton_box`] turns
//!   the padding off, only to measure the defect.
//! * **Barycentrics and watertightness.** `obvhs::triangle::Triangle::compute_barycentric`
//!   is scaled by the triangle's doubled area, and a Möller–Trumbore test lets rays slip
//!   through the edges between triangles; the intersection here is this module's own
//!   watertight test (Woop, Benthin and Wald, JCGT 2013, with the edge functions in `f64`
//!   so that their signs are exact), which returns the barycentric coordinates with the
//!   distance.
//!
//! obvhs numbers primitives by their slot in the BVH's primitive order; the triangles are
//! stored in that order (for memory locality), each with its *original* index into
//! [`crate::scene::Scene::triangles`] (which every [`Hit`] carries).
//!
//! # Traversal
//!
//! The queries run this module's port of obvhs's `traverse!` loop over obvhs's CWBVH nodes
//! (the same visiting order, so the same hits): a fixed-size stack, the compact triangle
//! records above, and, where the CPU has AVX2 (detected at run time), obvhs's node test
//! done for all eight children at once (`node_hits_avx2`, the same arithmetic and so the
//! same hit masks bit for bit), and the triangle test's three vertex transforms and three
//! edge functions in SIMD lanes (`RtTri::edges_avx2`, the same operations as the scalar
//! test, so the same distances and barycentrics bit for bit); elsewhere obvhs's own SSE or
//! scalar node test and the scalar triangle test.
//!
//! # Queries and precision
//!
//! A ray is `origin + t * direction` for `t` in `[t_min, t_max]`; `t` is in units of the
//! direction's length (metres for a unit direction). Hits closer than
//! [`MIN_HIT_DISTANCE`] are never reported: obvhs's CWBVH node test clamps the ray's
//! start to `1e-4` (in the direction's units), so a nearer hit could be lost in some nodes
//! and found in others; every query clamps `t_min` to it so that the result does not
//! depend on the tree. The queries trace a direction shortened by an exact power of two, so
//! that this clamp is about `1.5e-9` direction lengths, far below any ray offset. Rays leaving a surface should also start slightly above it:
//! [`SceneBvh::epsilon`] is the offset along the geometric normal the integrators use.
//! Both sides of every triangle are hit (two-sided surfaces).
//!
//! [`SceneBvh::closest_hit_brute_force`] and [`SceneBvh::occluded_brute_force`] loop over
//! all triangles with the same intersection test: the slow twins the tests compare with.

use glam::{UVec2, Vec2, Vec3, Vec3A, Vec4};
use obvhs::aabb::Aabb;
use obvhs::bvh2::Bvh2;
use obvhs::bvh2::node::Bvh2Node;
use obvhs::bvh2::reinsertion::ReinsertionOptimizer;
use obvhs::cwbvh::CwBvh;
use obvhs::cwbvh::bvh2_to_cwbvh::bvh2_to_cwbvh;
use obvhs::cwbvh::node::CwBvhNode;
use obvhs::ploc::{PlocBuilder, SortPrecision};
use obvhs::ray::Ray;

use crate::scene::Triangle;

/// Hits nearer than this distance along a ray (in units of the ray direction's length) are
/// not reported; see the module documentation. `1e-4 / 65536`, about `1.5e-9`.
pub const MIN_HIT_DISTANCE: f32 = 1e-4 * DIRECTION_SCALE;

/// The queries trace `direction * DIRECTION_SCALE` (a power of two, so that every distance
/// scales exactly and the hits are the same), so that obvhs's node test's clamp of the
/// entry distance to `1e-4` direction lengths becomes [`MIN_HIT_DISTANCE`]. Unscaled, a
/// shadow ray from a point within 0.1 mm of a wall (a hit in the corner where the wall meets
/// another surface) skipped the wall and let light through it. Directions with components
/// below about `1e-33` lose precision in the scaling.
const DIRECTION_SCALE: f32 = 1.0 / 65536.0;

/// The Morton box is padded on every side by this fraction of its diagonal (and by at
/// least eight f32 steps of its largest coordinate).
pub const MORTON_PADDING: f32 = 1e-4;

/// Every triangle's box is padded on every side by this fraction of the sum of the
/// triangle's largest absolute coordinate and the scene box's diagonal (a few `f32` steps
/// of the coordinates and of the distances a ray travels in the scene). The node test
/// rounds: a box that is flat (a triangle in an axis-aligned plane), or whose edge or
/// corner a ray meets exactly, could be missed by a ray that hits its triangle exactly at
/// an edge or a vertex, and the watertight triangle test would then never see it. With the
/// padding a ray from inside the scene's box (or near it) enters such a box by more than
/// the node test's rounding.
pub const LEAF_BOX_PADDING: f32 = 4.0 * f32::EPSILON;

/// The most triangles a CWBVH leaf holds.
pub const MAX_PRIMS_PER_LEAF: u32 = 3;

/// The ray offset, as a fraction of the scene's size (see [`SceneBvh::epsilon`]).
pub const EPSILON_SCALE: f32 = 1e-5;

/// PLOC levels built with search distance 1 before the full search.
const SEARCH_DEPTH_THRESHOLD: usize = 3;

/// Options of [`SceneBvh::with_options`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BuildOptions {
    /// Pad the Morton box (the work-around of the module documentation). Default `true`;
    /// `false` reproduces obvhs 0.4.0's `build_cwbvh_from_tris`, for measurements only.
    pub pad_morton_box: bool,
    /// PLOC's search distance: 1, 2, 6, 14, 24 or 32 (others round down to one of them).
    /// Default 14 (obvhs's `medium_build`).
    pub search_distance: u32,
    /// Fraction of the nodes the reinsertion optimizer moves per iteration, in [0, 1].
    /// Default 0.05 (obvhs's `medium_build`).
    pub reinsertion_batch_ratio: f32,
    /// The most triangles per CWBVH leaf, 1..=3. Default `MAX_PRIMS_PER_LEAF`.
    pub max_prims_per_leaf: u32,
}

impl Default for BuildOptions {
    fn default() -> Self {
        BuildOptions {
            pad_morton_box: true,
            search_distance: 14,
            reinsertion_batch_ratio: 0.05,
            max_prims_per_leaf: MAX_PRIMS_PER_LEAF,
        }
    }
}

/// The closest intersection of a ray with the scene.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    /// Index of the triangle hit, into [`crate::scene::Scene::triangles`].
    pub triangle: u32,
    /// Distance along the ray, in units of the direction's length.
    pub t: f32,
    /// Barycentric coordinates `(b1, b2)` of the hit: the point is
    /// `(1 - b1 - b2) p0 + b1 p1 + b2 p2` for the triangle's vertices `p0, p1, p2`.
    pub barycentric: Vec2,
}

impl Hit {
    /// The hit point on `triangle` (the one [`Hit::triangle`] names), interpolated from its
    /// vertices with the barycentric coordinates: on the triangle's plane to `f32`
    /// precision, whatever the ray's length.
    pub fn point(&self, triangle: &Triangle) -> Vec3 {
        let [p0, p1, p2] = triangle.positions;
        let (b1, b2) = (self.barycentric.x, self.barycentric.y);
        p0 + (p1 - p0) * b1 + (p2 - p0) * b2
    }

    /// The interpolated, normalised shading normal at the hit (the geometric normal where
    /// the interpolation vanishes). Not oriented: see [`Triangle::facing_normal`].
    pub fn shading_normal(&self, triangle: &Triangle) -> Vec3 {
        let [n0, n1, n2] = triangle.normals;
        let (b1, b2) = (self.barycentric.x, self.barycentric.y);
        let n = (n0 * (1.0 - b1 - b2) + n1 * b1 + n2 * b2).normalize_or_zero();
        if n == Vec3::ZERO {
            triangle.geometric_normal()
        } else {
            n
        }
    }
}

/// Work done by one traversal: for tests and diagnostics of the tree's quality.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct TraversalStats {
    /// CWBVH nodes whose children's boxes were tested.
    pub nodes: u32,
    /// Triangles tested.
    pub triangles: u32,
}

/// A triangle laid out for the intersection test: its three vertices (the `xyz`), with the
/// index of the scene triangle it came from in the spare fourth lane of `v0` (as bits), so
/// that the hit's index is read from the cache line the test has just loaded. The vertices
/// are stored as given (not as edge vectors), so that a vertex shared by several triangles
/// is the same three numbers in each: what the watertight test needs.
#[derive(Clone, Copy, Debug)]
struct RtTri {
    v0: Vec4,
    v1: Vec3A,
    v2: Vec3A,
}

/// A ray prepared for the watertight test of Woop, Benthin and Wald ("Watertight
/// ray/triangle intersection", JCGT 2(1), 2013): the axes permuted so that the direction's
/// largest component is `z` (`kx, ky, kz`), and the shear `(sx, sy, sz)` that maps the
/// direction to `(0, 0, 1)`. Built once per query.
#[derive(Clone, Copy, Debug)]
struct WatertightRay {
    /// Origin, permuted to `(kx, ky, kz)`.
    origin: [f32; 3],
    /// Origin, unpermuted (with a zero fourth lane), for the eight-lane test.
    origin_world: Vec4,
    /// `[kx, ky, kz, 3]`: the lanes that permute a vector into the ray's frame.
    permutation: [i32; 4],
    /// `[sx, sy, 0, 0]`.
    shear: Vec4,
    kx: usize,
    ky: usize,
    kz: usize,
    /// `-d[kx] / d[kz]`, `-d[ky] / d[kz]`, `1 / d[kz]`.
    sx: f32,
    sy: f32,
    sz: f32,
}

impl WatertightRay {
    /// `direction` must be finite and non-zero (as [`make_ray`] ensures).
    #[inline(always)]
    fn new(origin: Vec3A, direction: Vec3A) -> WatertightRay {
        let a = direction.abs();
        // The largest component; on ties the first (deterministic).
        let kz = if a.x >= a.y && a.x >= a.z {
            0
        } else if a.y >= a.z {
            1
        } else {
            2
        };
        let kx = (kz + 1) % 3;
        let ky = (kx + 1) % 3;
        let (o, d) = (origin.to_array(), direction.to_array());
        let (sx, sy) = (-d[kx] / d[kz], -d[ky] / d[kz]);
        WatertightRay {
            origin: [o[kx], o[ky], o[kz]],
            origin_world: origin.extend(0.0),
            permutation: [kx as i32, ky as i32, kz as i32, 3],
            shear: Vec4::new(sx, sy, 0.0, 0.0),
            kx,
            ky,
            kz,
            sx,
            sy,
            sz: 1.0 / d[kz],
        }
    }

    /// A vertex in the ray's frame: translated to the origin, permuted and sheared, with
    /// `z` not yet scaled by `sz`. The same vertex gives the same three numbers in every
    /// triangle that shares it.
    #[inline(always)]
    fn transform(&self, p: [f32; 3]) -> (f32, f32, f32) {
        let z = p[self.kz] - self.origin[2];
        let x = (p[self.kx] - self.origin[0]) + self.sx * z;
        let y = (p[self.ky] - self.origin[1]) + self.sy * z;
        (x, y, z)
    }
}

/// The 2D edge function `a.x b.y - a.y b.x` of two transformed vertices, in `f64`: the
/// products of two `f32` are exact there and the difference is rounded once, so its sign is
/// the exact sign (and swapping `a` and `b` negates it exactly). The two triangles beside an
/// edge therefore agree on which side of it a ray passes.
#[inline(always)]
fn edge_function(ax: f32, ay: f32, bx: f32, by: f32) -> f64 {
    f64::from(ax) * f64::from(by) - f64::from(ay) * f64::from(bx)
}

impl RtTri {
    fn new(t: &Triangle, original: u32) -> RtTri {
        let [p0, p1, p2] = t.positions.map(Vec3A::from);
        RtTri {
            v0: p0.extend(f32::from_bits(original)),
            v1: p1,
            v2: p2,
        }
    }

    /// The index into [`crate::scene::Scene::triangles`].
    #[inline(always)]
    fn original(&self) -> u32 {
        self.v0.w.to_bits()
    }

    /// The watertight test (Woop, Benthin and Wald 2013; see [`WatertightRay`]): the
    /// distance `t` in `[t_min, t_max]` and the barycentrics `(b1, b2)` of the
    /// intersection, or `t = INFINITY`. A ray through an edge or a vertex hits every
    /// triangle that shares it (the edge functions there are exactly zero), so no ray slips
    /// between the triangles of a closed mesh. Both sides count; a ray in the triangle's
    /// plane, or a degenerate triangle, misses. With `simd` the edge functions are computed
    /// by [`RtTri::edges_avx2`] (the same operations, so the same bits); `simd` must be
    /// true only where the CPU has AVX2.
    #[inline(always)]
    fn intersect(
        &self,
        ray: &WatertightRay,
        t_min: f32,
        t_max: f32,
        simd: bool,
    ) -> (f32, f32, f32) {
        #[cfg(target_arch = "x86_64")]
        if simd {
            // SAFETY: `simd` is true only inside the AVX2 traversal, which runs only where
            // AVX2 was detected.
            let edges = unsafe { self.edges_avx2(ray) };
            return finish(edges, ray, t_min, t_max);
        }
        let _ = simd;
        finish(self.edges(ray), ray, t_min, t_max)
    }

    /// The edge functions `(e0, e1, e2)` of the ray's frame and the vertices' `z` there,
    /// or `None` where the signs of the edge functions already say the ray misses.
    #[inline(always)]
    fn edges(&self, ray: &WatertightRay) -> Option<Edges> {
        let v0 = Vec3A::from_vec4(self.v0);
        let (ax, ay, az) = ray.transform(v0.to_array());
        let (bx, by, bz) = ray.transform(self.v1.to_array());
        let (cx, cy, cz) = ray.transform(self.v2.to_array());
        // e0 is the weight of v0 (the edge v1-v2), e1 of v1, e2 of v2.
        let e0 = edge_function(bx, by, cx, cy);
        let e1 = edge_function(cx, cy, ax, ay);
        let e2 = edge_function(ax, ay, bx, by);
        if (e0 < 0.0 || e1 < 0.0 || e2 < 0.0) && (e0 > 0.0 || e1 > 0.0 || e2 > 0.0) {
            return None;
        }
        Some(Edges {
            e: [e0, e1, e2],
            z: [az, bz, cz],
        })
    }

    /// [`RtTri::edges`] with SIMD: the three vertices translated, permuted and sheared in
    /// four-lane `f32` vectors, the three edge functions in one four-lane `f64` vector.
    /// Every value is computed by the same operations as in [`RtTri::edges`] (a
    /// subtraction, a product then a sum, no fused multiply-add; exact `f64` products and
    /// one rounded difference), so the result is the same bit for bit.
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn edges_avx2(&self, ray: &WatertightRay) -> Option<Edges> {
        use std::arch::x86_64::*;
        let origin = __m128::from(ray.origin_world);
        let [p0, p1, p2, p3] = ray.permutation;
        let permutation = _mm_setr_epi32(p0, p1, p2, p3);
        let shear = __m128::from(ray.shear);
        // A vertex in the ray's frame: (x + sx z, y + sy z, z, _) after the permutation.
        let frame = |v: __m128| {
            let p = _mm_permutevar_ps(_mm_sub_ps(v, origin), permutation);
            let z = _mm_shuffle_ps::<0b10_10_10_10>(p, p);
            (_mm_add_ps(p, _mm_mul_ps(shear, z)), p)
        };
        // v0's fourth lane holds the triangle's index as bits (a subnormal or NaN float):
        // zeroed, so that no lane computes with it.
        let v0 = _mm_blend_ps::<0b1000>(__m128::from(self.v0), _mm_setzero_ps());
        let (a, pa) = frame(v0);
        let (b, pb) = frame(__m128::from(self.v1));
        let (c, pc) = frame(__m128::from(self.v2));
        // (ax, bx, ay, by), then x = (ax, bx, cx, cx), y = (ay, by, cy, cy).
        let ab = _mm_unpacklo_ps(a, b);
        let x = _mm256_cvtps_pd(_mm_shuffle_ps::<0b00_00_01_00>(ab, c));
        let y = _mm256_cvtps_pd(_mm_shuffle_ps::<0b01_01_11_10>(ab, c));
        // Lanes (b, c, a) and (c, a, b): e_i = x[i+1] y[i+2] - y[i+1] x[i+2].
        const NEXT: i32 = 0b11_00_10_01;
        const AFTER: i32 = 0b11_01_00_10;
        let e = _mm256_sub_pd(
            _mm256_mul_pd(
                _mm256_permute4x64_pd::<NEXT>(x),
                _mm256_permute4x64_pd::<AFTER>(y),
            ),
            _mm256_mul_pd(
                _mm256_permute4x64_pd::<NEXT>(y),
                _mm256_permute4x64_pd::<AFTER>(x),
            ),
        );
        let zero = _mm256_setzero_pd();
        let negative = _mm256_movemask_pd(_mm256_cmp_pd::<_CMP_LT_OQ>(e, zero)) & 0b111;
        let positive = _mm256_movemask_pd(_mm256_cmp_pd::<_CMP_GT_OQ>(e, zero)) & 0b111;
        if negative != 0 && positive != 0 {
            return None;
        }
        let (low, high) = (_mm256_castpd256_pd128(e), _mm256_extractf128_pd::<1>(e));
        let e = [
            _mm_cvtsd_f64(low),
            _mm_cvtsd_f64(_mm_unpackhi_pd(low, low)),
            _mm_cvtsd_f64(high),
        ];
        let z = |p: __m128| _mm_cvtss_f32(_mm_shuffle_ps::<0b10_10_10_10>(p, p));
        Some(Edges {
            e,
            z: [z(pa), z(pb), z(pc)],
        })
    }
}

/// A triangle's edge functions in a ray's frame (`e[i]` the weight of vertex `i`) and its
/// vertices' `z` there (not yet scaled by `sz`): what [`finish`] needs.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Edges {
    e: [f64; 3],
    z: [f32; 3],
}

/// The distance and barycentrics from a triangle's [`Edges`] (see [`RtTri::intersect`]).
#[inline(always)]
fn finish(edges: Option<Edges>, ray: &WatertightRay, t_min: f32, t_max: f32) -> (f32, f32, f32) {
    let Some(Edges {
        e: [e0, e1, e2],
        z: [az, bz, cz],
    }) = edges
    else {
        return (f32::INFINITY, 0.0, 0.0);
    };
    let det = e0 + e1 + e2;
    if det == 0.0 || !det.is_finite() {
        return (f32::INFINITY, 0.0, 0.0);
    }
    let sz = f64::from(ray.sz);
    let t_scaled = (e0 * f64::from(az) + e1 * f64::from(bz) + e2 * f64::from(cz)) * sz;
    let inv = 1.0 / det;
    let t = (t_scaled * inv) as f32;
    if t >= t_min && t <= t_max {
        (t, (e1 * inv) as f32, (e2 * inv) as f32)
    } else {
        (f32::INFINITY, 0.0, 0.0)
    }
}

/// The CWBVH over a scene's triangles; see the module documentation.
#[derive(Clone, Debug)]
pub struct SceneBvh {
    cwbvh: CwBvh,
    /// The triangles in the BVH's primitive order.
    triangles: Vec<RtTri>,
    /// Per scene triangle (by its original index), [`Triangle::geometric_normal`]: computed
    /// once here rather than at every hit.
    geometric: Vec<Vec3>,
    epsilon: f32,
    /// Whether the CPU runs AVX2 (detected once, at build time): the node test then uses
    /// it.
    avx2: bool,
}

impl SceneBvh {
    /// Builds the BVH over `triangles` (typically [`crate::scene::Scene::triangles`]) with
    /// the default [`BuildOptions`]. Degenerate triangles are allowed (never hit).
    pub fn new(triangles: &[Triangle]) -> SceneBvh {
        SceneBvh::with_options(triangles, BuildOptions::default())
    }

    /// Builds the BVH with explicit options.
    pub fn with_options(triangles: &[Triangle], options: BuildOptions) -> SceneBvh {
        let epsilon = scene_epsilon(triangles);
        if triangles.is_empty() {
            return SceneBvh {
                cwbvh: CwBvh::default(),
                triangles: Vec::new(),
                geometric: Vec::new(),
                epsilon,
                avx2: detect_avx2(),
            };
        }
        let n = triangles.len();
        let mut builder = PlocBuilder::with_capacity(n);
        let mut bvh2 = Bvh2::zeroed(n);
        bvh2.reset_for_reuse(n, Some((0..n as u32).collect()));
        builder.current_nodes.clear();
        let diagonal = scene_bounds(triangles).map_or(0.0, |(lo, hi)| (hi - lo).length());
        let mut total = Aabb::empty();
        for (k, t) in triangles.iter().enumerate() {
            let aabb = Aabb::from_points(&t.positions.map(Vec3A::from));
            let far = aabb.min.abs().max(aabb.max.abs()).max_element();
            let pad = Vec3A::splat(LEAF_BOX_PADDING * (far + diagonal));
            let aabb = Aabb::new(aabb.min - pad, aabb.max + pad);
            total = total.union(&aabb);
            builder.current_nodes.push(Bvh2Node::new(aabb, 1, k as u32));
        }
        let morton_box = if options.pad_morton_box {
            // At least a few f32 steps of the box's coordinates, so that the padding
            // survives rounding in a scene far from the origin (a 1 m room at 2 km).
            let far = total.min.abs().max(total.max.abs()).max_element();
            let step = f32::from_bits(far.to_bits() + 1) - far;
            let pad = (MORTON_PADDING * total.diagonal().length())
                .max(8.0 * step)
                .max(1e-30);
            let pad = Vec3A::splat(pad);
            Aabb::new(total.min - pad, total.max + pad)
        } else {
            total
        };
        let (bvh, sort, depth) = (&mut bvh2, SortPrecision::U64, SEARCH_DEPTH_THRESHOLD);
        match options.search_distance {
            0..=1 => builder.build_ploc_from_leaves::<1, false>(bvh, morton_box, sort, depth),
            2..=5 => builder.build_ploc_from_leaves::<2, false>(bvh, morton_box, sort, depth),
            6..=13 => builder.build_ploc_from_leaves::<6, false>(bvh, morton_box, sort, depth),
            14..=23 => builder.build_ploc_from_leaves::<14, false>(bvh, morton_box, sort, depth),
            24..=31 => builder.build_ploc_from_leaves::<24, false>(bvh, morton_box, sort, depth),
            _ => builder.build_ploc_from_leaves::<32, false>(bvh, morton_box, sort, depth),
        }
        let ratio = options.reinsertion_batch_ratio.clamp(0.0, 1.0);
        ReinsertionOptimizer::default().run(&mut bvh2, ratio, None);
        let leaf = options.max_prims_per_leaf.clamp(1, MAX_PRIMS_PER_LEAF);
        let cwbvh = bvh2_to_cwbvh(&bvh2, leaf, true, false);
        let ordered = cwbvh
            .primitive_indices
            .iter()
            .map(|&k| RtTri::new(&triangles[k as usize], k))
            .collect();
        SceneBvh {
            cwbvh,
            triangles: ordered,
            geometric: triangles.iter().map(Triangle::geometric_normal).collect(),
            epsilon,
            avx2: detect_avx2(),
        }
    }

    /// The number of triangles.
    pub fn len(&self) -> usize {
        self.triangles.len()
    }

    /// Whether there are no triangles.
    pub fn is_empty(&self) -> bool {
        self.triangles.is_empty()
    }

    /// The unit geometric normal of the scene triangle `triangle` (an index into the
    /// triangles the BVH was built over, as [`Hit::triangle`]), exactly
    /// [`Triangle::geometric_normal`]; `None` for an index out of range.
    #[inline]
    pub fn geometric_normal(&self, triangle: u32) -> Option<Vec3> {
        self.geometric.get(triangle as usize).copied()
    }

    /// The number of CWBVH nodes.
    pub fn node_count(&self) -> usize {
        self.cwbvh.nodes.len()
    }

    /// The distance (m) by which the integrators move a ray's origin off a surface along
    /// its geometric normal, to keep the ray from hitting that surface again:
    /// `EPSILON_SCALE` times the sum of the scene box's diagonal and its largest absolute
    /// coordinate (so that it stays about 80 `f32` ulps of the coordinates wherever the
    /// scene sits). 1e-5 m for a scene of one metre at the origin.
    pub fn epsilon(&self) -> f32 {
        self.epsilon
    }

    /// The closest hit of the ray `origin + t direction`, `t` in
    /// `[max(t_min, MIN_HIT_DISTANCE), t_max]` (both ends included), or `None`. Of
    /// triangles hit at the same distance, the first the traversal reaches wins (the
    /// brute-force twin takes the smallest index).
    pub fn closest_hit(
        &self,
        origin: Vec3,
        direction: Vec3,
        t_min: f32,
        t_max: f32,
    ) -> Option<Hit> {
        self.closest::<false>(origin, direction, t_min, t_max).0
    }

    /// [`SceneBvh::closest_hit`] with a count of the work done.
    pub fn closest_hit_with_stats(
        &self,
        origin: Vec3,
        direction: Vec3,
        t_min: f32,
        t_max: f32,
    ) -> (Option<Hit>, TraversalStats) {
        self.closest::<true>(origin, direction, t_min, t_max)
    }

    /// Whether any triangle is hit by the ray for `t` in `[max(t_min, MIN_HIT_DISTANCE),
    /// t_max]` (a shadow ray; stops at the first hit found).
    pub fn occluded(&self, origin: Vec3, direction: Vec3, t_min: f32, t_max: f32) -> bool {
        let Some(mut ray) = make_ray(origin, direction, t_min, t_max) else {
            return false;
        };
        let (w, t0, t1) = (
            WatertightRay::new(ray.origin, ray.direction),
            ray.tmin,
            ray.tmax,
        );
        let mut hit = false;
        self.run::<false>(&mut ray, &mut TraversalStats::default(), |_, tri, simd| {
            hit = tri.intersect(&w, t0, t1, simd).0 < f32::INFINITY;
            hit
        });
        hit
    }

    /// Calls `f` with every hit of the ray for `t` in `[max(t_min, MIN_HIT_DISTANCE),
    /// t_max]`, in no particular order (each triangle at most once).
    pub fn for_each_hit(
        &self,
        origin: Vec3,
        direction: Vec3,
        t_min: f32,
        t_max: f32,
        mut f: impl FnMut(Hit),
    ) {
        let Some(mut ray) = make_ray(origin, direction, t_min, t_max) else {
            return;
        };
        let (w, t0, t1) = (
            WatertightRay::new(ray.origin, ray.direction),
            ray.tmin,
            ray.tmax,
        );
        self.run::<false>(&mut ray, &mut TraversalStats::default(), |_, tri, simd| {
            let (t, b1, b2) = tri.intersect(&w, t0, t1, simd);
            if t < f32::INFINITY {
                f(Hit {
                    triangle: tri.original(),
                    t: t * DIRECTION_SCALE,
                    barycentric: Vec2::new(b1, b2),
                });
            }
            false
        });
    }

    fn closest<const STATS: bool>(
        &self,
        origin: Vec3,
        direction: Vec3,
        t_min: f32,
        t_max: f32,
    ) -> (Option<Hit>, TraversalStats) {
        let mut stats = TraversalStats::default();
        let Some(mut ray) = make_ray(origin, direction, t_min, t_max) else {
            return (None, stats);
        };
        let (w, t0) = (WatertightRay::new(ray.origin, ray.direction), ray.tmin);
        let mut best = (f32::INFINITY, 0.0, 0.0);
        let mut best_triangle = u32::MAX;
        self.run::<STATS>(&mut ray, &mut stats, |ray, tri, simd| {
            let h = tri.intersect(&w, t0, ray.tmax, simd);
            if h.0 < best.0 {
                best = h;
                best_triangle = tri.original();
                ray.tmax = h.0;
            }
            false
        });
        if best_triangle == u32::MAX {
            return (None, stats);
        }
        let hit = Hit {
            triangle: best_triangle,
            t: best.0 * DIRECTION_SCALE,
            barycentric: Vec2::new(best.1, best.2),
        };
        (Some(hit), stats)
    }

    /// The CWBVH traversal of Ylitie et al. 2017 as obvhs's `traverse!` runs it (children
    /// in the order of the ray's octant, a node's leaf triangles before its inner
    /// children, obvhs's node test), so hits and their order are the same, with three
    /// differences for speed: with `AVX2` the node test is [`node_hits_avx2`], the stack is
    /// a fixed array (with a heap overflow, never needed for trees up to [`STACK_DEPTH`]
    /// levels; obvhs's overwrites its last entry), and the triangles are this module's
    /// records, which carry their original index. `primitive` is called with the ray
    /// (whose `tmax` it may shorten) and each triangle whose leaf box is hit; it returns
    /// `true` to stop. (Software prefetching of the named nodes and triangles was tried
    /// and measured no faster.)
    #[inline(always)]
    fn traverse<const STATS: bool, const AVX2: bool>(
        &self,
        ray: &mut Ray,
        stats: &mut TraversalStats,
        mut primitive: impl FnMut(&mut Ray, &RtTri, bool) -> bool,
    ) {
        let nodes = &self.cwbvh.nodes;
        if nodes.is_empty() {
            return;
        }
        let oct_inv4 = octant_inv4(ray.direction);
        let mut stack = [UVec2::ZERO; STACK_DEPTH];
        let mut overflow: Vec<UVec2> = Vec::new();
        let mut depth = 0usize;
        // (first child node, hit mask of inner children << 24 | inner-child mask)
        let mut current = UVec2::new(0, 0x8000_0000);
        // (first triangle slot, hit mask of the triangle slots)
        let mut prims = UVec2::ZERO;
        loop {
            while prims.y != 0 {
                let local = 31 - prims.y.leading_zeros();
                prims.y &= !(1u32 << local);
                let slot = (prims.x + local) as usize;
                if STATS {
                    stats.triangles += 1;
                }
                if primitive(ray, &self.triangles[slot], AVX2) {
                    return;
                }
            }
            if current.y & 0xff00_0000 != 0 {
                let hits_imask = current.y;
                let child_index_offset = 31 - hits_imask.leading_zeros();
                current.y &= !(1u32 << child_index_offset);
                if current.y & 0xff00_0000 != 0 {
                    if depth < STACK_DEPTH {
                        stack[depth] = current;
                        depth += 1;
                    } else {
                        overflow.push(current);
                    }
                }
                let slot_index = (child_index_offset - 24) ^ (oct_inv4 & 0xff);
                let relative = (hits_imask & !(0xffff_ffffu32 << slot_index)).count_ones();
                let node = &nodes[(current.x + relative) as usize];
                if STATS {
                    stats.nodes += 1;
                }
                let hitmask = node_hits::<AVX2>(node, ray, oct_inv4);
                current = UVec2::new(
                    node.child_base_idx,
                    (hitmask & 0xff00_0000) | u32::from(node.imask),
                );
                prims = UVec2::new(node.primitive_base_idx, hitmask & 0x00ff_ffff);
            } else {
                current = UVec2::ZERO;
            }
            if prims.y == 0 && current.y & 0xff00_0000 == 0 {
                if let Some(group) = overflow.pop() {
                    current = group;
                } else if depth > 0 {
                    depth -= 1;
                    current = stack[depth];
                } else {
                    break;
                }
            }
        }
    }

    /// [`SceneBvh::traverse`] with the node test that the machine supports best.
    #[inline(always)]
    fn run<const STATS: bool>(
        &self,
        ray: &mut Ray,
        stats: &mut TraversalStats,
        primitive: impl FnMut(&mut Ray, &RtTri, bool) -> bool,
    ) {
        #[cfg(target_arch = "x86_64")]
        if self.avx2 {
            // SAFETY: AVX2 was detected at run time when the BVH was built.
            return unsafe { self.traverse_avx2::<STATS>(ray, stats, primitive) };
        }
        self.traverse::<STATS, false>(ray, stats, primitive)
    }

    /// [`SceneBvh::traverse`] compiled for AVX2, with [`node_hits_avx2`].
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn traverse_avx2<const STATS: bool>(
        &self,
        ray: &mut Ray,
        stats: &mut TraversalStats,
        primitive: impl FnMut(&mut Ray, &RtTri, bool) -> bool,
    ) {
        self.traverse::<STATS, true>(ray, stats, primitive)
    }

    /// The closest hit by testing every triangle (same test and same `t` range as
    /// [`SceneBvh::closest_hit`]); on equal distances the smallest original index wins.
    pub fn closest_hit_brute_force(
        &self,
        origin: Vec3,
        direction: Vec3,
        t_min: f32,
        t_max: f32,
    ) -> Option<Hit> {
        let ray = make_ray(origin, direction, t_min, t_max)?;
        let w = WatertightRay::new(ray.origin, ray.direction);
        let mut best: Option<Hit> = None;
        for tri in &self.triangles {
            let (t, b1, b2) = tri.intersect(&w, ray.tmin, ray.tmax, false);
            if t == f32::INFINITY {
                continue;
            }
            let index = tri.original();
            let better = match &best {
                None => true,
                Some(b) => {
                    let t = t * DIRECTION_SCALE;
                    t < b.t || (t == b.t && index < b.triangle)
                }
            };
            if better {
                best = Some(Hit {
                    triangle: index,
                    t: t * DIRECTION_SCALE,
                    barycentric: Vec2::new(b1, b2),
                });
            }
        }
        best
    }

    /// [`SceneBvh::occluded`] by testing every triangle.
    pub fn occluded_brute_force(
        &self,
        origin: Vec3,
        direction: Vec3,
        t_min: f32,
        t_max: f32,
    ) -> bool {
        let Some(ray) = make_ray(origin, direction, t_min, t_max) else {
            return false;
        };
        let w = WatertightRay::new(ray.origin, ray.direction);
        self.triangles
            .iter()
            .any(|tri| tri.intersect(&w, ray.tmin, ray.tmax, false).0 < f32::INFINITY)
    }
}

/// The hit mask of `node`'s children for `ray`: obvhs's `CwBvhNode::intersect_ray`, or with
/// `AVX2` the same test on all eight children at once ([`node_hits_avx2`]).
#[inline(always)]
fn node_hits<const AVX2: bool>(node: &CwBvhNode, ray: &Ray, oct_inv4: u32) -> u32 {
    #[cfg(target_arch = "x86_64")]
    if AVX2 {
        // SAFETY: `AVX2` is true only inside `SceneBvh::traverse_avx2`, which runs only
        // where AVX2 was detected.
        return unsafe { node_hits_avx2(node, ray, oct_inv4) };
    }
    node.intersect_ray(ray, oct_inv4)
}

/// obvhs's `CwBvhNode::intersect_ray_simd` with eight lanes: the children's quantised
/// planes are widened from bytes in one instruction per plane instead of one per value, and
/// the slab test runs once for all eight children. Every operation is the same as obvhs's,
/// in the same order (multiply then add, no fused multiply-add; `max`/`min` with the same
/// operand order, so NaNs resolve alike), so the hit mask is the same bit for bit.
///
/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn node_hits_avx2(node: &CwBvhNode, ray: &Ray, oct_inv4: u32) -> u32 {
    use std::arch::x86_64::*;
    let adj_dir_inv = node.compute_extent() * ray.inv_direction;
    let adj_origin = (Vec3A::from(node.p) - ray.origin) * ray.inv_direction;
    // SAFETY: each plane is 8 bytes, exactly what `_mm_loadl_epi64` reads.
    let plane = |q: &[u8; 8]| unsafe {
        _mm256_cvtepi32_ps(_mm256_cvtepu8_epi32(_mm_loadl_epi64(
            q.as_ptr().cast::<__m128i>(),
        )))
    };
    let slab = |lo: &[u8; 8], hi: &[u8; 8], negative: bool, scale: f32, offset: f32| {
        let (near, far) = if negative { (hi, lo) } else { (lo, hi) };
        let (scale, offset) = (_mm256_set1_ps(scale), _mm256_set1_ps(offset));
        (
            _mm256_add_ps(_mm256_mul_ps(plane(near), scale), offset),
            _mm256_add_ps(_mm256_mul_ps(plane(far), scale), offset),
        )
    };
    let d = ray.direction;
    let (tmin_x, tmax_x) = slab(
        &node.child_min_x,
        &node.child_max_x,
        d.x < 0.0,
        adj_dir_inv.x,
        adj_origin.x,
    );
    let (tmin_y, tmax_y) = slab(
        &node.child_min_y,
        &node.child_max_y,
        d.y < 0.0,
        adj_dir_inv.y,
        adj_origin.y,
    );
    let (tmin_z, tmax_z) = slab(
        &node.child_min_z,
        &node.child_max_z,
        d.z < 0.0,
        adj_dir_inv.z,
        adj_origin.z,
    );
    let tmin = _mm256_max_ps(tmin_x, _mm256_max_ps(tmin_y, tmin_z));
    let tmax = _mm256_min_ps(tmax_x, _mm256_min_ps(tmax_y, tmax_z));
    let tmin = _mm256_max_ps(tmin, _mm256_set1_ps(NODE_EPSILON));
    let tmax = _mm256_min_ps(tmax, _mm256_set1_ps(ray.tmax));
    let mut mask = _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_LE_OQ>(tmin, tmax)) as u32;
    let (child_bits8, bit_index8) = node.get_child_and_index_bits(oct_inv4);
    let mut hit_mask = 0u32;
    while mask != 0 {
        let child = mask.trailing_zeros() as u64;
        mask &= mask - 1;
        let child_bits = ((child_bits8 >> (child * 8)) as u32) & 0xff;
        let bit_index = ((bit_index8 >> (child * 8)) as u32) & 0xff;
        hit_mask |= child_bits << bit_index;
    }
    hit_mask
}

/// obvhs's node test clamps the entry distance to this (`cwbvh::node::EPSILON`, private
/// there); see [`MIN_HIT_DISTANCE`].
#[cfg(target_arch = "x86_64")]
const NODE_EPSILON: f32 = 1e-4;

/// The traversal stack's fixed size, in levels of the tree (deeper trees spill to the heap).
const STACK_DEPTH: usize = 32;

/// obvhs's `ray_get_octant_inv4` (private there): per byte, the slot-order flip for the
/// ray's octant.
#[inline(always)]
fn octant_inv4(dir: Vec3A) -> u32 {
    (if dir.x < 0.0 { 0 } else { 0x0404_0404 })
        | (if dir.y < 0.0 { 0 } else { 0x0202_0202 })
        | (if dir.z < 0.0 { 0 } else { 0x0101_0101 })
}

/// The obvhs ray, or `None` when it cannot hit anything (non-finite or zero direction,
/// empty range). Its direction and range are scaled by [`DIRECTION_SCALE`]: distances `t`
/// found along it are multiplied by [`DIRECTION_SCALE`] (exactly) for the caller.
#[inline(always)]
fn make_ray(origin: Vec3, direction: Vec3, t_min: f32, t_max: f32) -> Option<Ray> {
    let t_min = t_min.max(MIN_HIT_DISTANCE) / DIRECTION_SCALE;
    let t_max = t_max / DIRECTION_SCALE;
    if !(origin.is_finite() && direction.is_finite())
        || direction == Vec3::ZERO
        || t_min.is_nan()
        || t_max.is_nan()
        || t_min > t_max
    {
        return None;
    }
    // `+ 0.0` turns a -0 component into +0: obvhs derives the traversal octant from the
    // direction's sign bits and its reciprocal's infinities, and misses every node along an
    // axis-aligned ray whose zero components are negative (say `-Vec3::NEG_Y`).
    let direction = direction + Vec3::ZERO;
    // obvhs's inverse direction clamps components below `f32::EPSILON` in magnitude; that of
    // the unscaled direction, scaled (exactly), keeps the node test's distances those of the
    // unscaled ray times `1 / DIRECTION_SCALE`, whatever the clamp does.
    let unscaled = Ray::new(origin.into(), direction.into(), t_min, t_max);
    Some(Ray {
        direction: unscaled.direction * DIRECTION_SCALE,
        inv_direction: unscaled.inv_direction / DIRECTION_SCALE,
        ..unscaled
    })
}

/// Whether this CPU supports AVX2 (always false off x86-64).
fn detect_avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// See [`SceneBvh::epsilon`].
fn scene_epsilon(triangles: &[Triangle]) -> f32 {
    let Some((lo, hi)) = scene_bounds(triangles) else {
        return EPSILON_SCALE;
    };
    let size = (hi - lo).length() + lo.abs().max(hi.abs()).max_element();
    EPSILON_SCALE * size.max(1e-3)
}

/// The scene's box (m), `None` without triangles.
fn scene_bounds(triangles: &[Triangle]) -> Option<(Vec3, Vec3)> {
    let mut lo = Vec3::splat(f32::INFINITY);
    let mut hi = Vec3::splat(f32::NEG_INFINITY);
    for t in triangles {
        for p in t.positions {
            lo = lo.min(p);
            hi = hi.max(p);
        }
    }
    (lo.x <= hi.x).then_some((lo, hi))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::random::uniform_f32;

    fn soup(n: u64) -> Vec<Triangle> {
        (0..n)
            .map(|k| {
                let u = |s| uniform_f32(5, s, k);
                let c = Vec3::new(u(0), u(1), u(2)) * 4.0 - 2.0;
                let p = [0u64, 1, 2]
                    .map(|v| c + (Vec3::new(u(3 + 3 * v), u(4 + 3 * v), u(5 + 3 * v)) - 0.5));
                let n = (p[1] - p[0]).cross(p[2] - p[0]).normalize_or_zero();
                Triangle {
                    positions: p,
                    normals: [n; 3],
                    material: 0,
                }
            })
            .collect()
    }

    fn ray(k: u64) -> (Vec3, Vec3) {
        let u = |s| uniform_f32(6, s, k);
        let o = Vec3::new(u(0), u(1), u(2)) * 6.0 - 3.0;
        let d = Vec3::new(u(3), u(4), u(5)) * 2.0 - 1.0;
        // Some axis-parallel directions, whose inverse components are infinite.
        let d = match k % 7 {
            0 => Vec3::new(d.x, 0.0, 0.0),
            1 => Vec3::new(0.0, d.y, d.z),
            _ => d,
        };
        (o, d)
    }

    /// The eight-lane node test gives obvhs's hit mask bit for bit, at every node a ray
    /// reaches.
    #[test]
    fn the_avx2_node_test_equals_obvhs() {
        if !detect_avx2() {
            return;
        }
        let bvh = SceneBvh::new(&soup(2000));
        for k in 0..3000 {
            let (o, d) = ray(k);
            let Some(mut ray) = make_ray(o, d, 0.0, if k % 3 == 0 { 1.5 } else { f32::INFINITY })
            else {
                continue;
            };
            ray.tmax = ray.tmax.min(1e30);
            let oct = octant_inv4(ray.direction);
            for node in &bvh.cwbvh.nodes {
                assert_eq!(
                    node_hits::<true>(node, &ray, oct),
                    node.intersect_ray(&ray, oct)
                );
            }
        }
    }

    /// The SIMD edge functions equal the scalar ones bit for bit (misses included), for
    /// random rays and for rays aimed exactly at the shared vertices and edge midpoints of
    /// a grid, where edge functions are zero or tiny.
    #[test]
    fn the_avx2_triangle_test_equals_the_scalar_one() {
        if !detect_avx2() {
            return;
        }
        let mut tris: Vec<RtTri> = soup(500)
            .iter()
            .enumerate()
            .map(|(k, t)| RtTri::new(t, k as u32))
            .collect();
        let mut targets = Vec::new();
        for i in 0..6 {
            for j in 0..6 {
                let p = |a: f32, b: f32| Vec3::new(0.1 * a - 0.2, 0.37 * b, 0.05 * a * b);
                let (a, b) = (i as f32, j as f32);
                let quad = [p(a, b), p(a + 1.0, b), p(a + 1.0, b + 1.0), p(a, b + 1.0)];
                for t in [[quad[0], quad[1], quad[2]], [quad[0], quad[2], quad[3]]] {
                    let n = (t[1] - t[0]).cross(t[2] - t[0]).normalize_or_zero();
                    let tri = Triangle {
                        positions: t,
                        normals: [n; 3],
                        material: 0,
                    };
                    tris.push(RtTri::new(&tri, tris.len() as u32));
                    targets.extend([t[0], t[1], (t[0] + t[2]) * 0.5, (t[1] + t[2]) * 0.5]);
                }
            }
        }
        let mut rays: Vec<(Vec3, Vec3)> = (0..400).map(ray).collect();
        for (k, target) in targets.iter().enumerate() {
            let (o, _) = ray(k as u64 + 10_000);
            rays.push((o, *target - o));
        }
        let mut hits = 0;
        for (o, d) in rays {
            let Some(r) = make_ray(o, d, 0.0, f32::INFINITY) else {
                continue;
            };
            let w = WatertightRay::new(r.origin, r.direction);
            for tri in &tris {
                let scalar = tri.edges(&w);
                // SAFETY: AVX2 was detected above.
                let simd = unsafe { tri.edges_avx2(&w) };
                let bits =
                    |e: Option<Edges>| e.map(|e| (e.e.map(f64::to_bits), e.z.map(f32::to_bits)));
                assert_eq!(bits(scalar), bits(simd));
                hits += usize::from(scalar.is_some());
            }
        }
        assert!(hits > 1000, "{hits} rays pass the sign test");
    }

    /// With and without AVX2 the queries give the same hits, equal to the brute force's.
    #[test]
    fn both_node_tests_give_the_brute_force_hits() {
        let mut bvh = SceneBvh::new(&soup(1500));
        for avx2 in [false, detect_avx2()] {
            bvh.avx2 = avx2;
            for k in 0..2000 {
                let (o, d) = ray(k);
                let fast = bvh.closest_hit(o, d, 0.0, f32::INFINITY);
                let slow = bvh.closest_hit_brute_force(o, d, 0.0, f32::INFINITY);
                match (fast, slow) {
                    (None, None) => {}
                    (Some(f), Some(s)) => assert_eq!(f.t, s.t, "ray {k}"),
                    (f, s) => panic!("ray {k}: {f:?} vs {s:?}"),
                }
                assert_eq!(
                    bvh.occluded(o, d, 0.0, 2.0),
                    bvh.occluded_brute_force(o, d, 0.0, 2.0),
                    "ray {k}"
                );
                let mut n = 0;
                bvh.for_each_hit(o, d, 0.0, f32::INFINITY, |_| n += 1);
                let brute = bvh
                    .triangles
                    .iter()
                    .filter(|t| {
                        let ray = make_ray(o, d, 0.0, f32::INFINITY).expect("finite ray");
                        let w = WatertightRay::new(ray.origin, ray.direction);
                        t.intersect(&w, ray.tmin, ray.tmax, false).0 < f32::INFINITY
                    })
                    .count();
                assert_eq!(n, brute, "ray {k}");
            }
        }
    }
}
