//! Sutherland–Hodgman clipping of a triangle in homogeneous clip space.
//!
//! A vertex `v = (x, y, z, w)` is inside the clip volume when every plane distance
//! `d_k(v) = P_k . v` is `>= 0`. The planes are, in this order:
//!
//! | plane | distance | why |
//! | --- | --- | --- |
//! | near | `z` | required: beyond it `w` may be zero or negative |
//! | far | `w - z` | the depth range `z/w <= 1` |
//! | left, right | `x + g_x w`, `g_x w - x` | the guard band, see below |
//! | bottom, top | `y + g_y w`, `g_y w - y` | the guard band |
//!
//! The side planes are those of a *guard band*: `|x| <= g_x w` with `g_x >= 2` (set so that
//! snapped screen coordinates stay below `2^29` sub-pixel units, see `super::setup`), rather
//! than the screen's `|x| <= w`. Triangles that leave the screen but stay within the guard
//! band (nearly all of them) are not clipped at all: the rasterizer's bounding box clamp
//! takes care of the screen edge, and no new vertices (which would be snapped and could
//! create slivers) are made. Only the near and far planes, and absurdly large triangles,
//! cause clipping.
//!
//! A new vertex on an edge is computed from the edge's *inside* endpoint toward its
//! outside endpoint, `v = a + t (b - a)` with `t = d(a) / (d(a) - d(b))`, so the two
//! triangles sharing an edge make bit-identical vertices whatever their winding, and the
//! mesh stays watertight after clipping. The coordinate the plane constrains is then set
//! exactly onto the plane (for example `z = 0` on the near plane), so later planes see it
//! inside. Attributes are not carried through the clipper: the rasterizer computes them per
//! pixel from the original triangle (see the module documentation of [`crate::raster`]),
//! which is the same perspective-correct interpolation evaluated in closed form.

use glam::DVec4;

/// The most vertices a clipped polygon may have. A convex triangle clipped by six planes has
/// at most nine; the margin absorbs the sign patterns rounding can produce. A polygon that
/// would exceed it is dropped (it cannot happen with finite, sane input).
pub const MAX_POLYGON_VERTICES: usize = 16;

/// A convex polygon of homogeneous clip-space vertices, stored inline (no allocation).
#[derive(Clone, Copy, Debug)]
pub struct Polygon {
    vertices: [DVec4; MAX_POLYGON_VERTICES],
    len: usize,
}

impl Polygon {
    /// The polygon with no vertices.
    pub fn empty() -> Self {
        Polygon {
            vertices: [DVec4::ZERO; MAX_POLYGON_VERTICES],
            len: 0,
        }
    }

    /// The triangle `v`.
    pub fn triangle(v: [DVec4; 3]) -> Self {
        let mut p = Self::empty();
        p.vertices[..3].copy_from_slice(&v);
        p.len = 3;
        p
    }

    /// The vertices, in order (the winding of the input triangle is kept).
    pub fn vertices(&self) -> &[DVec4] {
        &self.vertices[..self.len]
    }

    /// Appends a vertex; returns false (and leaves the polygon unchanged) when full.
    fn push(&mut self, v: DVec4) -> bool {
        if self.len == MAX_POLYGON_VERTICES {
            return false;
        }
        self.vertices[self.len] = v;
        self.len += 1;
        true
    }
}

/// One clip plane: `distance(v) = normal . v`, with the coordinate it constrains.
#[derive(Clone, Copy, Debug)]
struct Plane {
    normal: DVec4,
    /// Sets a vertex computed on the plane exactly onto it.
    project: fn(DVec4, f64) -> DVec4,
    /// The guard factor the plane uses (1 for near and far), passed to `project`.
    factor: f64,
}

/// The six clip planes for the guard factors `(g_x, g_y)`, in the order of the module docs.
fn planes(guard: (f64, f64)) -> [Plane; 6] {
    let (gx, gy) = guard;
    [
        Plane {
            normal: DVec4::new(0.0, 0.0, 1.0, 0.0),
            project: |v, _| DVec4::new(v.x, v.y, 0.0, v.w),
            factor: 1.0,
        },
        Plane {
            normal: DVec4::new(0.0, 0.0, -1.0, 1.0),
            project: |v, _| DVec4::new(v.x, v.y, v.w, v.w),
            factor: 1.0,
        },
        Plane {
            normal: DVec4::new(1.0, 0.0, 0.0, gx),
            project: |v, g| DVec4::new(-g * v.w, v.y, v.z, v.w),
            factor: gx,
        },
        Plane {
            normal: DVec4::new(-1.0, 0.0, 0.0, gx),
            project: |v, g| DVec4::new(g * v.w, v.y, v.z, v.w),
            factor: gx,
        },
        Plane {
            normal: DVec4::new(0.0, 1.0, 0.0, gy),
            project: |v, g| DVec4::new(v.x, -g * v.w, v.z, v.w),
            factor: gy,
        },
        Plane {
            normal: DVec4::new(0.0, -1.0, 0.0, gy),
            project: |v, g| DVec4::new(v.x, g * v.w, v.z, v.w),
            factor: gy,
        },
    ]
}

/// The result of classifying a triangle against the clip volume.
#[cfg(test)]
#[derive(Clone, Debug)]
pub enum Clipped {
    /// Entirely inside every plane: rasterize the triangle as it is.
    Inside,
    /// Entirely outside some plane (or degenerate after clipping): nothing to draw.
    Outside,
    /// Crosses at least one plane: this convex polygon (3 or more vertices) is what remains.
    Polygon(Box<Polygon>),
}

/// The outcode of `v`: bit `k` is set when `v` is outside plane `k` (in the order of the
/// module documentation). Zero means inside the clip volume.
#[inline]
pub fn outcode(v: DVec4, guard: (f64, f64)) -> u8 {
    let (gx, gy) = (guard.0 * v.w, guard.1 * v.w);
    u8::from(v.z < 0.0)
        | u8::from(v.w - v.z < 0.0) << 1
        | u8::from(v.x + gx < 0.0) << 2
        | u8::from(gx - v.x < 0.0) << 3
        | u8::from(v.y + gy < 0.0) << 4
        | u8::from(gy - v.y < 0.0) << 5
}

/// Clips the triangle `v` (homogeneous clip coordinates, finite) against the near and far
/// planes and the guard band `|x| <= guard.0 w`, `|y| <= guard.1 w`. (The rasterizer
/// inlines this classification and calls [`clip_crossing`] itself.)
#[cfg(test)]
pub fn clip_triangle(v: [DVec4; 3], guard: (f64, f64)) -> Clipped {
    let codes = v.map(|v| outcode(v, guard));
    if codes[0] | codes[1] | codes[2] == 0 {
        return Clipped::Inside;
    }
    if codes[0] & codes[1] & codes[2] != 0 {
        return Clipped::Outside;
    }
    match clip_crossing(v, codes[0] | codes[1] | codes[2], guard) {
        Some(p) => Clipped::Polygon(Box::new(p)),
        None => Clipped::Outside,
    }
}

/// Clips the triangle `v` against the planes whose bits are set in `crossed` (an `or` of
/// [`outcode`]s); `None` when nothing remains.
pub fn clip_crossing(v: [DVec4; 3], crossed: u8, guard: (f64, f64)) -> Option<Polygon> {
    let planes = planes(guard);
    let mut polygon = Polygon::triangle(v);
    for (k, plane) in planes.iter().enumerate() {
        if crossed & (1 << k) == 0 {
            continue;
        }
        match clip_polygon(&polygon, plane) {
            Some(p) if p.len >= 3 => polygon = p,
            _ => return None,
        }
    }
    Some(polygon)
}

/// One Sutherland–Hodgman pass: the part of `polygon` with `plane` distance `>= 0`.
/// `None` when the output would overflow [`MAX_POLYGON_VERTICES`].
fn clip_polygon(polygon: &Polygon, plane: &Plane) -> Option<Polygon> {
    let vs = polygon.vertices();
    let mut out = Polygon::empty();
    let Some(&last) = vs.last() else {
        return Some(out);
    };
    let mut prev = last;
    let mut d_prev = plane.normal.dot(prev);
    for &cur in vs {
        let d_cur = plane.normal.dot(cur);
        let prev_in = d_prev >= 0.0;
        let cur_in = d_cur >= 0.0;
        if prev_in != cur_in {
            // Always from the inside endpoint, so both windings give the same vertex.
            let (a, da, b, db) = if prev_in {
                (prev, d_prev, cur, d_cur)
            } else {
                (cur, d_cur, prev, d_prev)
            };
            let t = da / (da - db);
            let v = (plane.project)(a + (b - a) * t, plane.factor);
            if !out.push(v) {
                return None;
            }
        }
        if cur_in && !out.push(cur) {
            return None;
        }
        prev = cur;
        d_prev = d_cur;
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    const G: (f64, f64) = (2.0, 2.0);

    fn polygon(c: Clipped) -> Polygon {
        match c {
            Clipped::Polygon(p) => *p,
            other => panic!("expected a polygon, got {other:?}"),
        }
    }

    #[test]
    fn outcodes_agree_with_the_plane_distances() {
        let ps = planes(G);
        for k in 0..200u32 {
            let f =
                |s: u32| (k.wrapping_mul(2_654_435_761).rotate_left(s) % 1000) as f64 / 250.0 - 2.0;
            let v = DVec4::new(3.0 * f(0), 3.0 * f(7), f(13), f(21));
            let expected = ps
                .iter()
                .enumerate()
                .fold(0u8, |c, (i, p)| c | u8::from(p.normal.dot(v) < 0.0) << i);
            assert_eq!(outcode(v, G), expected, "{v}");
        }
    }

    #[test]
    fn inside_and_outside_triangles_are_classified() {
        let inside = [
            DVec4::new(0.0, 0.0, 0.5, 1.0),
            DVec4::new(1.0, 0.0, 0.5, 1.0),
            DVec4::new(0.0, 1.0, 0.5, 1.0),
        ];
        assert!(matches!(clip_triangle(inside, G), Clipped::Inside));
        let behind = inside.map(|v| DVec4::new(v.x, v.y, -0.5, 1.0));
        assert!(matches!(clip_triangle(behind, G), Clipped::Outside));
        let beyond_far = inside.map(|v| DVec4::new(v.x, v.y, 1.5, 1.0));
        assert!(matches!(clip_triangle(beyond_far, G), Clipped::Outside));
        // Outside the screen but inside the guard band: not clipped.
        let off_screen = inside.map(|v| DVec4::new(v.x + 0.9, v.y, v.z, v.w));
        assert!(matches!(clip_triangle(off_screen, G), Clipped::Inside));
    }

    #[test]
    fn a_triangle_crossing_the_near_plane_becomes_a_quad_on_it() {
        // One vertex behind the near plane (z < 0), two in front.
        let v = [
            DVec4::new(0.0, 0.0, -1.0, 1.0),
            DVec4::new(1.0, 0.0, 1.0, 2.0),
            DVec4::new(0.0, 1.0, 1.0, 2.0),
        ];
        let p = polygon(clip_triangle(v, G));
        let vs = p.vertices();
        assert_eq!(vs.len(), 4);
        let on_plane = vs.iter().filter(|v| v.z == 0.0).count();
        assert_eq!(on_plane, 2);
        for v in vs {
            assert!(v.z >= 0.0 && v.z <= v.w);
        }
        // The new vertex on edge 0-1 is at t = 1/2 (z from -1 to 1), linear in clip space.
        assert!(
            vs.iter()
                .any(|q| (*q - DVec4::new(0.5, 0.0, 0.0, 1.5)).length() < 1e-12)
        );
    }

    #[test]
    fn two_vertices_behind_leave_a_triangle() {
        let v = [
            DVec4::new(0.0, 0.0, 1.0, 2.0),
            DVec4::new(1.0, 0.0, -1.0, 1.0),
            DVec4::new(0.0, 1.0, -3.0, 1.0),
        ];
        let p = polygon(clip_triangle(v, G));
        assert_eq!(p.vertices().len(), 3);
        assert!(p.vertices().iter().all(|v| v.z >= 0.0));
    }

    #[test]
    fn shared_edges_clip_to_identical_vertices_in_both_windings() {
        let a = DVec4::new(0.1, 0.2, -0.7, 1.0);
        let b = DVec4::new(0.9, -0.3, 0.9, 1.9);
        let c = DVec4::new(-0.4, 0.5, 0.5, 1.5);
        let d = DVec4::new(0.8, 0.8, 0.6, 1.6);
        let p = polygon(clip_triangle([a, b, c], G));
        let q = polygon(clip_triangle([b, a, d], G));
        let new_p: Vec<_> = p.vertices().iter().filter(|v| v.z == 0.0).collect();
        let new_q: Vec<_> = q.vertices().iter().filter(|v| v.z == 0.0).collect();
        // The vertex on the shared edge a-b is bit-identical.
        assert!(new_p.iter().any(|v| new_q.iter().any(|u| u == v)));
    }

    #[test]
    fn clipping_by_several_planes_keeps_the_polygon_inside_all() {
        let v = [
            DVec4::new(-10.0, -10.0, -1.0, 1.0),
            DVec4::new(10.0, -10.0, 0.5, 1.0),
            DVec4::new(0.0, 10.0, 2.0, 1.0),
        ];
        let p = polygon(clip_triangle(v, G));
        assert!(p.vertices().len() >= 3);
        for v in p.vertices() {
            assert!(v.z >= 0.0 && v.z <= v.w);
            assert!(v.x.abs() <= 2.0 * v.w + 1e-12 && v.y.abs() <= 2.0 * v.w + 1e-12);
        }
    }
}
