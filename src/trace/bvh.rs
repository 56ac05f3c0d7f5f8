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
//! * **Barycentrics.** `obvhs::triangle::Triangle::compute_barycentric` is scaled by the
//!   triangle's doubled area; the intersection here is this module's own Möller–Trumbore
//!   test, which returns the barycentric coordinates with the distance.
//!
//! obvhs reports hits by their slot in the BVH's primitive order; the triangles are stored
//! in that order (for memory locality) and every [`Hit`] carries the *original* index into
//! [`crate::scene::Scene::triangles`].
//!
//! # Queries and precision
//!
//! A ray is `origin + t * direction` for `t` in `[t_min, t_max]`; `t` is in units of the
//! direction's length (metres for a unit direction). Hits closer than
//! [`MIN_HIT_DISTANCE`] are never reported: obvhs's CWBVH node test clamps the ray's
//! start to `1e-4` (in the direction's units), so a nearer hit could be lost in some nodes
//! and found in others; every query clamps `t_min` to it so that the result does not
//! depend on the tree. Rays leaving a surface should also start slightly above it:
//! [`SceneBvh::epsilon`] is the offset along the geometric normal the integrators use.
//! Both sides of every triangle are hit (two-sided surfaces).
//!
//! [`SceneBvh::closest_hit_brute_force`] and [`SceneBvh::occluded_brute_force`] loop over
//! all triangles with the same intersection test: the slow twins the tests compare with.

// `UVec2` is named by the `obvhs::traverse!` macro's expansion.
use glam::{UVec2, Vec2, Vec3, Vec3A};
use obvhs::aabb::Aabb;
use obvhs::bvh2::Bvh2;
use obvhs::bvh2::node::Bvh2Node;
use obvhs::bvh2::reinsertion::ReinsertionOptimizer;
use obvhs::cwbvh::CwBvh;
use obvhs::cwbvh::bvh2_to_cwbvh::bvh2_to_cwbvh;
use obvhs::ploc::{PlocBuilder, SortPrecision};
use obvhs::ray::Ray;

use crate::scene::Triangle;

/// Hits nearer than this distance along a ray (in units of the ray direction's length) are
/// not reported; see the module documentation.
pub const MIN_HIT_DISTANCE: f32 = 1e-4;

/// The Morton box is padded on every side by this fraction of its diagonal.
pub const MORTON_PADDING: f32 = 1e-4;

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
    /// The most triangles per CWBVH leaf, 1..=3. Default [`MAX_PRIMS_PER_LEAF`].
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

/// A triangle laid out for the intersection test: `p = v0 + b1 e1 + b2 e2`.
#[derive(Clone, Copy, Debug)]
struct RtTri {
    v0: Vec3A,
    e1: Vec3A,
    e2: Vec3A,
}

impl RtTri {
    fn new(t: &Triangle) -> RtTri {
        let [p0, p1, p2] = t.positions.map(Vec3A::from);
        RtTri {
            v0: p0,
            e1: p1 - p0,
            e2: p2 - p0,
        }
    }

    /// Möller–Trumbore: the distance `t` in `[t_min, t_max]` and the barycentrics `(b1, b2)`
    /// of the intersection, or `t = INFINITY`. Both sides count; a ray in the triangle's
    /// plane misses.
    #[inline(always)]
    fn intersect(&self, o: Vec3A, d: Vec3A, t_min: f32, t_max: f32) -> (f32, f32, f32) {
        let p = d.cross(self.e2);
        let det = self.e1.dot(p);
        if det == 0.0 || !det.is_finite() {
            return (f32::INFINITY, 0.0, 0.0);
        }
        let inv = 1.0 / det;
        let s = o - self.v0;
        let b1 = s.dot(p) * inv;
        let q = s.cross(self.e1);
        let b2 = d.dot(q) * inv;
        let t = self.e2.dot(q) * inv;
        if b1 >= 0.0 && b2 >= 0.0 && b1 + b2 <= 1.0 && t >= t_min && t <= t_max {
            (t, b1, b2)
        } else {
            (f32::INFINITY, 0.0, 0.0)
        }
    }
}

/// The CWBVH over a scene's triangles; see the module documentation.
#[derive(Clone, Debug)]
pub struct SceneBvh {
    cwbvh: CwBvh,
    /// The triangles in the BVH's primitive order.
    triangles: Vec<RtTri>,
    /// The original index of each slot of `triangles`.
    original: Vec<u32>,
    epsilon: f32,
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
                original: Vec::new(),
                epsilon,
            };
        }
        let n = triangles.len();
        let mut builder = PlocBuilder::with_capacity(n);
        let mut bvh2 = Bvh2::zeroed(n);
        bvh2.reset_for_reuse(n, Some((0..n as u32).collect()));
        builder.current_nodes.clear();
        let mut total = Aabb::empty();
        for (k, t) in triangles.iter().enumerate() {
            let aabb = Aabb::from_points(&t.positions.map(Vec3A::from));
            total = total.union(&aabb);
            builder.current_nodes.push(Bvh2Node::new(aabb, 1, k as u32));
        }
        let morton_box = if options.pad_morton_box {
            let pad = Vec3A::splat(MORTON_PADDING * total.diagonal().length().max(1e-30));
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
        let original = cwbvh.primitive_indices.clone();
        let ordered = original
            .iter()
            .map(|&k| RtTri::new(&triangles[k as usize]))
            .collect();
        SceneBvh {
            cwbvh,
            triangles: ordered,
            original,
            epsilon,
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

    /// The number of CWBVH nodes.
    pub fn node_count(&self) -> usize {
        self.cwbvh.nodes.len()
    }

    /// The distance [m] by which the integrators move a ray's origin off a surface along
    /// its geometric normal, to keep the ray from hitting that surface again:
    /// [`EPSILON_SCALE`] times the sum of the scene box's diagonal and its largest absolute
    /// coordinate (so that it stays about 80 `f32` ulps of the coordinates wherever the
    /// scene sits). 1e-5 m for a scene of one metre at the origin.
    pub fn epsilon(&self) -> f32 {
        self.epsilon
    }

    /// The closest hit of the ray `origin + t direction`, `t` in
    /// `[max(t_min, MIN_HIT_DISTANCE), t_max]`, or `None`.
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
        let Some(ray) = make_ray(origin, direction, t_min, t_max) else {
            return false;
        };
        let (o, d, t0, t1) = (ray.origin, ray.direction, ray.tmin, ray.tmax);
        let mut state = self.cwbvh.new_traversal(ray.direction);
        let mut node;
        let mut hit = false;
        'outer: {
            obvhs::traverse!(
                self.cwbvh,
                node,
                state,
                node.intersect_ray(&ray, state.oct_inv4),
                {
                    let tri = &self.triangles[state.primitive_id as usize];
                    if tri.intersect(o, d, t0, t1).0 < f32::INFINITY {
                        hit = true;
                        break 'outer;
                    }
                }
            );
        }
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
        let Some(ray) = make_ray(origin, direction, t_min, t_max) else {
            return;
        };
        let (o, d, t0, t1) = (ray.origin, ray.direction, ray.tmin, ray.tmax);
        let mut state = self.cwbvh.new_traversal(ray.direction);
        let mut node;
        obvhs::traverse!(
            self.cwbvh,
            node,
            state,
            node.intersect_ray(&ray, state.oct_inv4),
            {
                let slot = state.primitive_id as usize;
                let (t, b1, b2) = self.triangles[slot].intersect(o, d, t0, t1);
                if t < f32::INFINITY {
                    f(Hit {
                        triangle: self.original[slot],
                        t,
                        barycentric: Vec2::new(b1, b2),
                    });
                }
            }
        );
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
        let (o, d, t0) = (ray.origin, ray.direction, ray.tmin);
        let mut best = (f32::INFINITY, 0.0, 0.0);
        let mut best_slot = u32::MAX;
        let mut state = self.cwbvh.new_traversal(ray.direction);
        let mut node;
        obvhs::traverse!(
            self.cwbvh,
            node,
            state,
            {
                if STATS {
                    stats.nodes += 1;
                }
                node.intersect_ray(&ray, state.oct_inv4)
            },
            {
                if STATS {
                    stats.triangles += 1;
                }
                let tri = &self.triangles[state.primitive_id as usize];
                let h = tri.intersect(o, d, t0, ray.tmax);
                if h.0 < ray.tmax {
                    best = h;
                    best_slot = state.primitive_id;
                    ray.tmax = h.0;
                }
            }
        );
        if best_slot == u32::MAX {
            return (None, stats);
        }
        let hit = Hit {
            triangle: self.original[best_slot as usize],
            t: best.0,
            barycentric: Vec2::new(best.1, best.2),
        };
        (Some(hit), stats)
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
        let mut best: Option<Hit> = None;
        for (slot, tri) in self.triangles.iter().enumerate() {
            let (t, b1, b2) = tri.intersect(ray.origin, ray.direction, ray.tmin, ray.tmax);
            if t == f32::INFINITY {
                continue;
            }
            let index = self.original[slot];
            let better = match &best {
                None => true,
                Some(b) => t < b.t || (t == b.t && index < b.triangle),
            };
            if better {
                best = Some(Hit {
                    triangle: index,
                    t,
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
        self.triangles.iter().any(|tri| {
            tri.intersect(ray.origin, ray.direction, ray.tmin, ray.tmax)
                .0
                < f32::INFINITY
        })
    }
}

/// The obvhs ray, or `None` when it cannot hit anything (non-finite or zero direction,
/// empty range).
#[inline(always)]
fn make_ray(origin: Vec3, direction: Vec3, t_min: f32, t_max: f32) -> Option<Ray> {
    let t_min = t_min.max(MIN_HIT_DISTANCE);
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
    Some(Ray::new(origin.into(), direction.into(), t_min, t_max))
}

/// See [`SceneBvh::epsilon`].
fn scene_epsilon(triangles: &[Triangle]) -> f32 {
    let mut lo = Vec3::splat(f32::INFINITY);
    let mut hi = Vec3::splat(f32::NEG_INFINITY);
    for t in triangles {
        for p in t.positions {
            lo = lo.min(p);
            hi = hi.max(p);
        }
    }
    if lo.x > hi.x {
        return EPSILON_SCALE;
    }
    let size = (hi - lo).length() + lo.abs().max(hi.abs()).max_element();
    EPSILON_SCALE * size.max(1e-3)
}
