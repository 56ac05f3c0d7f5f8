//! Triangle setup: projection, clipping, snapping to fixed point, binning into row bands,
//! and the scan of one set-up triangle over one band.
//!
//! Screen space is in pixels with `y` down: NDC `(x, y)` maps to
//! `((x + 1) W / 2, (1 - y) H / 2)`, so pixel `(i, j)` has its centre at `(i + 0.5, j + 0.5)`.
//! Vertices are snapped to [`SUBPIXEL_BITS`] fractional bits (`round(s * 256)`); everything
//! about coverage is then exact integer arithmetic in `i64`.
//!
//! Range: the clipper's guard band keeps `|s| < 2^21` pixels, so snapped coordinates are
//! below `2^29` and every edge function value (a difference of two products of coordinate
//! differences, each `< 2^30`) is below `2^61`: no `i64` overflow is possible.

use std::ops::Range;

use glam::{DVec4, Mat4};
use rayon::prelude::*;

use super::clip::{MAX_POLYGON_VERTICES, clip_crossing, outcode};
use crate::scene::Triangle;

/// Fractional bits of the snapped screen coordinates: vertices land on a 1/256 pixel grid.
pub const SUBPIXEL_BITS: u32 = 8;

/// One pixel in snapped units.
const ONE: i64 = 1 << SUBPIXEL_BITS;
/// Half a pixel in snapped units: pixel centres are at `i * ONE + HALF`.
const HALF: i64 = ONE / 2;

/// The largest image side the rasterizer draws into, pixels. Larger buffers are returned
/// empty (they could not be allocated anyway: 2^40 pixels).
pub const MAX_SIDE: u32 = 1 << 20;

/// Half the width of the guard band, pixels, around the image centre (see `super::clip`).
const GUARD_HALF_PIXELS: f64 = (1u64 << 20) as f64;

/// Rows per band: the unit of parallel work and of binning.
pub const BAND_ROWS: u32 = 16;

/// Triangles per setup chunk. Fixed (not derived from the thread count) so that the bins,
/// and hence everything downstream, do not depend on how many threads run.
const CHUNK_TRIANGLES: usize = 4096;

/// A triangle ready to scan: snapped, oriented so that its three edge functions are
/// positive inside, with its clamped pixel bounding box and its depth plane.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RasterTriangle {
    /// Snapped vertex `x`, units of 1/256 pixel.
    pub x: [i32; 3],
    /// Snapped vertex `y` (down), units of 1/256 pixel.
    pub y: [i32; 3],
    /// First and last pixel column whose centre may be covered, inside the image.
    pub columns: (u32, u32),
    /// First and last pixel row whose centre may be covered, inside the image.
    pub rows: (u32, u32),
    /// NDC depth at the centre of pixel `(columns.0, rows.0)`.
    pub depth_ref: f32,
    /// Change of NDC depth per pixel to the right.
    pub depth_di: f32,
    /// Change of NDC depth per pixel down.
    pub depth_dj: f32,
    /// Index of the scene triangle this came from.
    pub index: u32,
}

/// The set-up triangles, binned by band: `chunks[c][b]` holds the triangles of setup chunk
/// `c` that overlap band `b`, in triangle index order.
#[derive(Debug, Default)]
pub struct Bins {
    /// Per setup chunk, per band.
    pub chunks: Vec<Vec<Vec<RasterTriangle>>>,
}

impl Bins {
    /// The triangles overlapping band `band`, chunk by chunk (index order overall).
    pub fn band(&self, band: usize) -> impl Iterator<Item = &RasterTriangle> {
        self.chunks
            .iter()
            .filter_map(move |c| c.get(band))
            .flat_map(|list| list.iter())
    }
}

/// The image geometry setup needs.
#[derive(Clone, Copy, Debug)]
pub struct Viewport {
    width: u32,
    height: u32,
    guard: (f64, f64),
}

impl Viewport {
    /// The viewport of a `width` x `height` image; `None` when a side is zero or above
    /// [`MAX_SIDE`].
    pub fn new(width: u32, height: u32) -> Option<Self> {
        if width == 0 || height == 0 || width > MAX_SIDE || height > MAX_SIDE {
            return None;
        }
        let guard = (
            2.0 * GUARD_HALF_PIXELS / width as f64,
            2.0 * GUARD_HALF_PIXELS / height as f64,
        );
        Some(Viewport {
            width,
            height,
            guard,
        })
    }

    /// Image width, pixels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Image height, pixels.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// Number of row bands.
    pub fn bands(&self) -> usize {
        self.height.div_ceil(BAND_ROWS) as usize
    }
}

/// Sets up every triangle (in parallel, deterministically) and bins the results by band.
pub fn bin_triangles(triangles: &[Triangle], view_projection: Mat4, viewport: Viewport) -> Bins {
    let bands = viewport.bands();
    // The last index is NO_TRIANGLE, which cannot be stored.
    let triangles = &triangles[..triangles.len().min(u32::MAX as usize)];
    let chunks = triangles
        .par_chunks(CHUNK_TRIANGLES)
        .enumerate()
        .map(|(c, chunk)| {
            // Two passes, so that every bin is allocated once at its final size: set up the
            // chunk's triangles while counting them per band, then distribute them.
            let mut set_up: Vec<RasterTriangle> = Vec::with_capacity(chunk.len());
            let mut counts = vec![0usize; bands];
            for (k, tri) in chunk.iter().enumerate() {
                let index = (c * CHUNK_TRIANGLES + k) as u32;
                setup_triangle(tri, index, view_projection, viewport, &mut |t| {
                    let first = (t.rows.0 / BAND_ROWS) as usize;
                    let last = (t.rows.1 / BAND_ROWS) as usize;
                    for count in &mut counts[first..=last] {
                        *count += 1;
                    }
                    set_up.push(t);
                });
            }
            let mut bins: Vec<Vec<RasterTriangle>> =
                counts.iter().map(|&n| Vec::with_capacity(n)).collect();
            for t in set_up {
                let first = (t.rows.0 / BAND_ROWS) as usize;
                let last = (t.rows.1 / BAND_ROWS) as usize;
                for bin in &mut bins[first..=last] {
                    bin.push(t);
                }
            }
            bins
        })
        .collect();
    Bins { chunks }
}

/// A polygon vertex in screen space: snapped `x`, `y` and the NDC depth.
#[derive(Clone, Copy, Debug, Default)]
struct ScreenVertex {
    x: i64,
    y: i64,
    depth: f64,
}

/// Projects, clips and snaps one triangle, calling `emit` for each raster triangle (one,
/// or a fan of several when clipping made a polygon; none when nothing is visible).
pub fn setup_triangle(
    triangle: &Triangle,
    index: u32,
    view_projection: Mat4,
    viewport: Viewport,
    emit: &mut impl FnMut(RasterTriangle),
) {
    let clip = triangle.positions.map(|p| view_projection * p.extend(1.0));
    if !clip.iter().all(|c| c.is_finite()) {
        return;
    }
    let clip = clip.map(|c| c.as_dvec4());
    let codes = clip.map(|c| outcode(c, viewport.guard));
    if codes[0] | codes[1] | codes[2] == 0 {
        // The common case: inside the guard band, between near and far.
        if off_screen(&clip) {
            return;
        }
        let [Some(a), Some(b), Some(c)] = clip.map(|c| snap(c, viewport)) else {
            return;
        };
        if let Some(t) = raster_triangle([a, b, c], index, viewport) {
            emit(t);
        }
    } else if codes[0] & codes[1] & codes[2] == 0
        && let Some(p) = clip_crossing(clip, codes[0] | codes[1] | codes[2], viewport.guard)
    {
        fan(p.vertices(), index, viewport, emit);
    }
}

/// Whether the three vertices (clip space, `w > 0`) all lie beyond the same side of the
/// screen (`x > w`, `x < -w`, `y > w` or `y < -w`): then the snapped triangle's pixel
/// bounding box is empty and [`raster_triangle`] would return `None`, so the snapping can
/// be skipped. (Beyond the right side, for instance, `x / w >= 1` after rounding, so every
/// snapped `x` is at least `W * ONE`, and the first column whose centre
/// `i * ONE + HALF` is not left of the triangle is `W`, outside the image.)
#[inline]
fn off_screen(clip: &[DVec4; 3]) -> bool {
    let side = |c: &DVec4| {
        u8::from(c.x > c.w)
            | u8::from(c.x < -c.w) << 1
            | u8::from(c.y > c.w) << 2
            | u8::from(c.y < -c.w) << 3
    };
    side(&clip[0]) & side(&clip[1]) & side(&clip[2]) != 0
}

/// Snaps the convex polygon `vertices` (clip space, inside the clip volume) and emits its
/// fan `(0, k, k + 1)`. The fan's inner edges are shared with opposite directions, so the
/// fill rule covers pixel centres on them once.
fn fan(vertices: &[DVec4], index: u32, viewport: Viewport, emit: &mut impl FnMut(RasterTriangle)) {
    let mut screen = [ScreenVertex::default(); MAX_POLYGON_VERTICES];
    let n = vertices.len().min(MAX_POLYGON_VERTICES);
    for (s, v) in screen.iter_mut().zip(&vertices[..n]) {
        match snap(*v, viewport) {
            Some(p) => *s = p,
            None => return,
        }
    }
    for k in 1..n.saturating_sub(1) {
        if let Some(t) = raster_triangle([screen[0], screen[k], screen[k + 1]], index, viewport) {
            emit(t);
        }
    }
}

/// The snapped screen position and depth of a clip-space vertex; `None` when `w <= 0` or
/// the result is not finite (possible only for degenerate projection matrices).
#[inline]
fn snap(v: DVec4, viewport: Viewport) -> Option<ScreenVertex> {
    // Also rejects a NaN w.
    if v.w.is_nan() || v.w <= 0.0 {
        return None;
    }
    let inv_w = 1.0 / v.w;
    let sx = (v.x * inv_w + 1.0) * 0.5 * viewport.width as f64;
    let sy = (1.0 - v.y * inv_w) * 0.5 * viewport.height as f64;
    let depth = v.z * inv_w;
    if !(sx.is_finite() && sy.is_finite() && depth.is_finite()) {
        return None;
    }
    // The guard band bounds these already; the clamp makes the i64 range a local fact.
    let limit = (1u64 << (21 + SUBPIXEL_BITS)) as f64;
    let scale = ONE as f64;
    Some(ScreenVertex {
        x: round((sx * scale).clamp(-limit, limit)),
        y: round((sy * scale).clamp(-limit, limit)),
        depth: depth.clamp(0.0, 1.0),
    })
}

/// Rounds half away from zero (like `f64::round`, without a library call): `as` truncates
/// toward zero.
#[inline]
fn round(v: f64) -> i64 {
    (v + 0.5f64.copysign(v)) as i64
}

/// Twice the signed area of the snapped triangle, `edge(v0 -> v1) at v2`.
fn area2(v: &[ScreenVertex; 3]) -> i64 {
    (v[1].x - v[0].x) * (v[2].y - v[0].y) - (v[1].y - v[0].y) * (v[2].x - v[0].x)
}

/// `floor(a / ONE)`.
fn floor_div(a: i64) -> i64 {
    a.div_euclid(ONE)
}

/// `ceil(a / ONE)`.
fn ceil_div(a: i64) -> i64 {
    -(-a).div_euclid(ONE)
}

/// Orients, bounds and sets up the depth plane of one snapped triangle; `None` when it
/// has zero area or covers no pixel centre's bounding box inside the image.
fn raster_triangle(
    mut v: [ScreenVertex; 3],
    index: u32,
    viewport: Viewport,
) -> Option<RasterTriangle> {
    let mut area = area2(&v);
    if area == 0 {
        return None;
    }
    if area < 0 {
        v.swap(1, 2);
        area = -area;
    }
    let (min_x, max_x) = (
        v[0].x.min(v[1].x).min(v[2].x),
        v[0].x.max(v[1].x).max(v[2].x),
    );
    let (min_y, max_y) = (
        v[0].y.min(v[1].y).min(v[2].y),
        v[0].y.max(v[1].y).max(v[2].y),
    );
    // Pixel centres i * ONE + HALF within [min, max], clamped to the image.
    let i0 = ceil_div(min_x - HALF).max(0);
    let i1 = floor_div(max_x - HALF).min(viewport.width as i64 - 1);
    let j0 = ceil_div(min_y - HALF).max(0);
    let j1 = floor_div(max_y - HALF).min(viewport.height as i64 - 1);
    if i0 > i1 || j0 > j1 {
        return None;
    }
    // Depth plane z = z0 + gx (x - x0) + gy (y - y0), x and y in snapped units.
    let (ux, uy) = ((v[1].x - v[0].x) as f64, (v[1].y - v[0].y) as f64);
    let (wx, wy) = ((v[2].x - v[0].x) as f64, (v[2].y - v[0].y) as f64);
    let (dz1, dz2) = (v[1].depth - v[0].depth, v[2].depth - v[0].depth);
    let det = area as f64;
    let gx = (dz1 * wy - dz2 * uy) / det;
    let gy = (ux * dz2 - wx * dz1) / det;
    let px = (i0 * ONE + HALF - v[0].x) as f64;
    let py = (j0 * ONE + HALF - v[0].y) as f64;
    let depth_ref = v[0].depth + gx * px + gy * py;
    let scale = ONE as f64;
    Some(RasterTriangle {
        x: v.map(|p| p.x as i32),
        y: v.map(|p| p.y as i32),
        columns: (i0 as u32, i1 as u32),
        rows: (j0 as u32, j1 as u32),
        depth_ref: depth_ref as f32,
        depth_di: (gx * scale) as f32,
        depth_dj: (gy * scale) as f32,
        index,
    })
}

/// The top-left rule's bias for the edge `(dx, dy)` of a positively oriented triangle in
/// the `y`-down grid: 0 for a top edge (horizontal, pointing right: the interior is below)
/// or a left edge (pointing up: `dy < 0`, the interior to its right), which own the pixel
/// centres exactly on them; -1 for the others, which do not. Of an edge and its reverse
/// exactly one is top-left, so two triangles sharing an edge cover each centre on it once.
fn top_left_bias(dx: i64, dy: i64) -> i64 {
    if dy < 0 || (dy == 0 && dx > 0) { 0 } else { -1 }
}

/// Calls `fragment(offset, depth)` for every pixel centre of `band_rows` (a row range of a
/// `width`-pixel image) that `t` covers, where `offset` is the pixel's index counted from
/// the band's first row. `depth` is the NDC depth, clamped to `[0, 1]`, with `-0` made `+0`.
///
/// Coverage: a centre is covered when all three edge functions, biased by the top-left
/// rule, are `>= 0`; they are exact integers, stepped incrementally along a row. What a
/// pixel receives depends on the triangle and the pixel only, never on the band.
#[inline]
pub fn scan(
    t: &RasterTriangle,
    band_rows: Range<u32>,
    width: u32,
    mut fragment: impl FnMut(usize, f32),
) {
    let j_first = t.rows.0.max(band_rows.start);
    let j_last = t.rows.1.min(band_rows.end.saturating_sub(1));
    if j_first > j_last {
        return;
    }
    let (i0, i1) = t.columns;
    let px = i0 as i64 * ONE + HALF;
    let py = t.rows.0 as i64 * ONE + HALF;
    let mut e = [0i64; 3];
    let mut step_i = [0i64; 3];
    let mut step_j = [0i64; 3];
    for k in 0..3 {
        // Edge k is opposite vertex k: from vertex k + 1 to vertex k + 2.
        let (a, b) = ((k + 1) % 3, (k + 2) % 3);
        let (ax, ay) = (t.x[a] as i64, t.y[a] as i64);
        let dx = t.x[b] as i64 - ax;
        let dy = t.y[b] as i64 - ay;
        e[k] = dx * (py - ay) - dy * (px - ax) + top_left_bias(dx, dy);
        step_i[k] = -dy * ONE;
        step_j[k] = dx * ONE;
    }
    for j in j_first..=j_last {
        let dj = (j - t.rows.0) as i64;
        let mut e0 = e[0] + dj * step_j[0];
        let mut e1 = e[1] + dj * step_j[1];
        let mut e2 = e[2] + dj * step_j[2];
        let depth_row = t.depth_ref + t.depth_dj * dj as f32;
        let row = (j - band_rows.start) as usize * width as usize;
        let mut entered = false;
        for i in i0..=i1 {
            if (e0 | e1 | e2) >= 0 {
                let z = depth_row + t.depth_di * (i - i0) as f32;
                let z = if z > 0.0 { z.min(1.0) } else { 0.0 };
                fragment(row + i as usize, z);
                entered = true;
            } else if entered {
                // A triangle's coverage of a row is one run.
                break;
            }
            e0 += step_i[0];
            e1 += step_i[1];
            e2 += step_i[2];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn vertex(x: f64, y: f64) -> ScreenVertex {
        ScreenVertex {
            x: (x * ONE as f64) as i64,
            y: (y * ONE as f64) as i64,
            depth: 0.5,
        }
    }

    fn covered(t: &RasterTriangle, width: u32, height: u32) -> Vec<u32> {
        let mut count = vec![0; (width * height) as usize];
        scan(t, 0..height, width, |o, _| count[o] += 1);
        count
    }

    #[test]
    fn a_pixel_centre_on_a_shared_edge_is_covered_once() {
        let vp = Viewport::new(4, 4).unwrap();
        // The square [1, 3]^2 split along its diagonal, which passes through the centres
        // (1.5, 1.5) and (2.5, 2.5); the other edges pass through none.
        let (a, b, c, d) = (
            vertex(1.0, 1.0),
            vertex(3.0, 1.0),
            vertex(3.0, 3.0),
            vertex(1.0, 3.0),
        );
        for (t1, t2) in [([a, b, c], [a, c, d]), ([c, b, a], [d, c, a])] {
            let t1 = raster_triangle(t1, 0, vp).unwrap();
            let t2 = raster_triangle(t2, 1, vp).unwrap();
            let c1 = covered(&t1, 4, 4);
            let c2 = covered(&t2, 4, 4);
            let total: Vec<u32> = c1.iter().zip(&c2).map(|(x, y)| x + y).collect();
            let expected: Vec<u32> = (0..16)
                .map(|p| u32::from((1..3).contains(&(p % 4)) && (1..3).contains(&(p / 4))))
                .collect();
            assert_eq!(total, expected);
        }
    }

    #[test]
    fn top_and_left_edges_own_their_centres() {
        let vp = Viewport::new(4, 4).unwrap();
        // A right triangle with its left edge on x = 0.5 and its top edge on y = 0.5.
        let t = raster_triangle(
            [vertex(0.5, 0.5), vertex(3.5, 0.5), vertex(0.5, 3.5)],
            0,
            vp,
        )
        .unwrap();
        let c = covered(&t, 4, 4);
        // Centres (0.5, 0.5), (1.5, 0.5), (2.5, 0.5), (0.5, 1.5), ...; the hypotenuse
        // x + y = 4 is a bottom-right edge and owns none.
        assert_eq!(c, vec![1, 1, 1, 0, 1, 1, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0]);
    }

    /// The early rejection of off-screen triangles skips only triangles that the full
    /// setup would drop too, including those touching the screen's sides.
    #[test]
    fn off_screen_triangles_would_have_been_dropped() {
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut uniform = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut rejected = 0;
        for (width, height) in [(7u32, 5u32), (64, 64), (1024, 1024)] {
            let vp = Viewport::new(width, height).unwrap();
            for _ in 0..20_000 {
                // All three vertices near one side of the screen, mostly beyond it, some
                // within a hair of it.
                let (axis, sign) = (uniform() < 0.5, if uniform() < 0.5 { 1.0 } else { -1.0 });
                let scale = [1e-9, 1e-3, 0.5][(uniform() * 3.0) as usize % 3];
                let clip: [DVec4; 3] = std::array::from_fn(|_| {
                    let w = 0.1 + 3.0 * uniform();
                    let across = sign * w * (1.0 + (uniform() - 0.2) * scale);
                    let along = (2.0 * uniform() - 1.0) * 1.5 * w;
                    let (x, y) = if axis {
                        (across, along)
                    } else {
                        (along, across)
                    };
                    DVec4::new(x, y, 0.5 * w, w)
                });
                if !off_screen(&clip) {
                    continue;
                }
                rejected += 1;
                let [Some(a), Some(b), Some(c)] = clip.map(|c| snap(c, vp)) else {
                    continue;
                };
                assert!(raster_triangle([a, b, c], 0, vp).is_none(), "{clip:?}");
            }
        }
        assert!(rejected > 10_000, "{rejected}");
    }

    #[test]
    fn zero_area_triangles_produce_nothing() {
        let vp = Viewport::new(4, 4).unwrap();
        let t = raster_triangle(
            [vertex(0.0, 0.0), vertex(2.0, 2.0), vertex(4.0, 4.0)],
            0,
            vp,
        );
        assert!(t.is_none());
    }

    #[test]
    fn the_depth_plane_interpolates_the_vertices() {
        let vp = Viewport::new(8, 8).unwrap();
        let mut v = [vertex(0.5, 0.5), vertex(7.5, 0.5), vertex(0.5, 7.5)];
        v[0].depth = 0.1;
        v[1].depth = 0.8;
        v[2].depth = 0.3;
        let t = raster_triangle(v, 0, vp).unwrap();
        let mut depth = vec![f32::NAN; 64];
        scan(&t, 0..8, 8, |o, z| depth[o] = z);
        assert!((depth[0] - 0.1).abs() < 1e-6);
        // Vertices 1 and 2 are on the hypotenuse, which owns no centres.
        assert!(depth[7].is_nan() && depth[56].is_nan());
        assert!((depth[6] - (0.1 + 0.7 * 6.0 / 7.0)).abs() < 1e-6);
        assert!((depth[48] - (0.1 + 0.2 * 6.0 / 7.0)).abs() < 1e-6);
        assert!((depth[3 * 8 + 2] - (0.1 + 0.7 * 2.0 / 7.0 + 0.2 * 3.0 / 7.0)).abs() < 1e-6);
    }
}
