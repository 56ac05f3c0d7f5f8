//! Procedural shapes: tessellated parallelograms, boxes and spheres.
//!
//! Scene files describe them in `[[shape]]` tables (see [`crate::scene::file`]), so that a
//! scene of a million triangles is a few lines of text rather than a large OBJ file; the
//! generated benchmark room ([`crate::scene::generate`]) is built from the same pieces.
//! Every shape is deterministic: the same parameters give bit-identical triangles.
//!
//! * [`Shape::Quad`]: the parallelogram `corner + s u + t v`, `(s, t)` in `[0, 1]^2`, as
//!   `nu x nv` cells of two triangles, face normal `u x v`.
//! * [`Shape::Box`]: an axis-aligned box, each of its six faces `n x n` cells (`12 n^2`
//!   triangles), face normals pointing out.
//! * [`Shape::Sphere`]: a UV sphere of `rings` latitude bands and `2 rings` longitude
//!   segments (`4 rings^2 - 4 rings` triangles: the bands at the poles are fans), with the
//!   exact sphere normal as the shading normal at each vertex.
//!
//! Grid vertices are computed from integer grid coordinates, so that neighbouring cells
//! share vertices exactly and a tessellated surface has no cracks.

use std::f32::consts::PI;

use glam::Vec3;

use crate::error::{Error, Result};
use crate::scene::Triangle;

/// The most cells along one edge of a quad or box face (so at most `2 * 4096^2` triangles
/// per quad).
pub const MAX_CELLS: u32 = 4096;
/// The most latitude bands of a sphere (about `4 * 2048^2 = 16.8` million triangles).
pub const MAX_RINGS: u32 = 2048;
/// The fewest latitude bands of a sphere.
pub const MIN_RINGS: u32 = 2;
/// The most triangles all the shapes of one scene may generate together (a larger scene
/// is almost certainly a typo in a cell count). At the limit a small render peaks at about
/// 9.5 GB and takes 40 s (measured: a box of 64M triangles, 32x24 pixels).
pub const MAX_SHAPE_TRIANGLES: u64 = 64_000_000;

/// A procedural shape. Lengths are metres.
#[derive(Clone, Debug, PartialEq)]
pub enum Shape {
    /// A parallelogram.
    Quad {
        /// One corner, metres.
        corner: Vec3,
        /// The first edge from `corner`, metres.
        u: Vec3,
        /// The second edge from `corner`, metres (not parallel to `u`).
        v: Vec3,
        /// Cells along `u` and along `v`, each in `1..=`[`MAX_CELLS`].
        cells: [u32; 2],
    },
    /// An axis-aligned box.
    Box {
        /// The minimum corner, metres.
        min: Vec3,
        /// The maximum corner, metres (greater than `min` on every axis).
        max: Vec3,
        /// Cells along each edge of each face, in `1..=`[`MAX_CELLS`].
        cells: u32,
    },
    /// A UV sphere.
    Sphere {
        /// The centre, metres.
        center: Vec3,
        /// The radius, metres (> 0).
        radius: f32,
        /// Latitude bands, in [`MIN_RINGS`]`..=`[`MAX_RINGS`].
        rings: u32,
    },
}

impl Shape {
    /// The number of triangles [`Shape::triangles`] makes (before degenerate ones are
    /// dropped).
    pub fn triangle_count(&self) -> u64 {
        match *self {
            Shape::Quad { cells, .. } => 2 * u64::from(cells[0]) * u64::from(cells[1]),
            Shape::Box { cells, .. } => 12 * u64::from(cells) * u64::from(cells),
            Shape::Sphere { rings, .. } => 4 * u64::from(rings) * u64::from(rings),
        }
    }

    /// Checks the shape's values; `field` names it in messages (for example `shape[0]`).
    pub fn validate(&self, field: &str) -> Result<()> {
        let bad =
            |name: &str, message: String| Err(Error::parameter(format!("{field}.{name}"), message));
        let finite = |name: &str, v: Vec3| -> Result<()> {
            if !v.is_finite() {
                return bad(name, format!("{v} is not finite"));
            }
            Ok(())
        };
        let cells_ok = |n: u32| (1..=MAX_CELLS).contains(&n);
        match self {
            Shape::Quad {
                corner,
                u,
                v,
                cells,
            } => {
                finite("corner", *corner)?;
                finite("u", *u)?;
                finite("v", *v)?;
                let area = u.cross(*v).length();
                if !(area.is_finite() && area > 0.0) {
                    return bad(
                        "v",
                        format!("the edges {u} and {v} are parallel or zero: the quad is flat"),
                    );
                }
                if !cells.iter().all(|&n| cells_ok(n)) {
                    return bad(
                        "cells",
                        format!("{cells:?}: each count must lie in 1..={MAX_CELLS}"),
                    );
                }
            }
            Shape::Box { min, max, cells } => {
                finite("min", *min)?;
                finite("max", *max)?;
                if !(max.cmpgt(*min).all()) {
                    return bad(
                        "max",
                        format!("{max} must exceed min = {min} on every axis"),
                    );
                }
                if !cells_ok(*cells) {
                    return bad("cells", format!("{cells} must lie in 1..={MAX_CELLS}"));
                }
            }
            Shape::Sphere {
                center,
                radius,
                rings,
            } => {
                finite("center", *center)?;
                if !(radius.is_finite() && *radius > 0.0) {
                    return bad("radius", format!("{radius} must be positive and finite"));
                }
                if !(MIN_RINGS..=MAX_RINGS).contains(rings) {
                    return bad(
                        "rings",
                        format!("{rings} must lie in {MIN_RINGS}..={MAX_RINGS}"),
                    );
                }
            }
        }
        Ok(())
    }

    /// Appends the shape's non-degenerate triangles, all of material `material`, to `out`;
    /// returns how many degenerate ones were dropped. Call [`Shape::validate`] first.
    pub fn triangles(&self, material: u32, out: &mut Vec<Triangle>) -> usize {
        let before = out.len();
        match *self {
            Shape::Quad {
                corner,
                u,
                v,
                cells,
            } => grid(
                out,
                corner,
                u,
                v,
                cells[0] as usize,
                cells[1] as usize,
                material,
            ),
            Shape::Box { min, max, cells } => cuboid(out, min, max - min, cells as usize, material),
            Shape::Sphere {
                center,
                radius,
                rings,
            } => sphere(out, center, radius, rings as usize, material),
        }
        let made = self.triangle_count() as usize;
        made.saturating_sub(out.len() - before)
    }
}

fn flat(a: Vec3, b: Vec3, c: Vec3, material: u32) -> Triangle {
    let n = (b - a).cross(c - a).normalize_or_zero();
    Triangle {
        positions: [a, b, c],
        normals: [n; 3],
        material,
    }
}

/// The parallelogram `corner + s u + t v`, `(s, t)` in `[0, 1]^2`, as `nu x nv` cells of two
/// triangles, wound so that the face normal is `u x v`. Vertices are computed from integer
/// grid coordinates so that neighbours share them exactly.
pub(crate) fn grid(
    out: &mut Vec<Triangle>,
    corner: Vec3,
    u: Vec3,
    v: Vec3,
    nu: usize,
    nv: usize,
    material: u32,
) {
    let at = |i: usize, j: usize| {
        // Exactly on the far edge at i = nu (no accumulated rounding).
        let s = if i == nu { 1.0 } else { i as f32 / nu as f32 };
        let t = if j == nv { 1.0 } else { j as f32 / nv as f32 };
        corner + u * s + v * t
    };
    out.reserve(2 * nu * nv);
    for j in 0..nv {
        for i in 0..nu {
            let (a, b, c, d) = (at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
            for t in [flat(a, b, c, material), flat(a, c, d, material)] {
                if t.area() > 0.0 {
                    out.push(t);
                }
            }
        }
    }
}

/// An axis-aligned box with corner `lo` and size `size`, each face `n x n` cells, face
/// normals pointing out of the box.
pub(crate) fn cuboid(out: &mut Vec<Triangle>, lo: Vec3, size: Vec3, n: usize, material: u32) {
    let (x, y, z) = (Vec3::X * size.x, Vec3::Y * size.y, Vec3::Z * size.z);
    let hi = lo + size;
    grid(out, lo, x, z, n, n, material);
    grid(out, hi, -z, -x, n, n, material);
    grid(out, lo, y, x, n, n, material);
    grid(out, hi, -x, -y, n, n, material);
    grid(out, lo, z, y, n, n, material);
    grid(out, hi, -y, -z, n, n, material);
}

/// A UV sphere of `rings` latitude bands and `2 rings` longitude segments, smooth normals
/// (the exact sphere normal at each vertex), faces wound with their normals pointing out.
pub(crate) fn sphere(
    out: &mut Vec<Triangle>,
    center: Vec3,
    radius: f32,
    rings: usize,
    material: u32,
) {
    let segments = 2 * rings;
    let dir = |i: usize, j: usize| {
        // The poles exactly (sin(PI) is not 0 in f32), so that their fans have no slivers.
        let (sin_theta, cos_theta) = match i {
            0 => (0.0, 1.0),
            _ if i == rings => (0.0, -1.0),
            _ => (PI * i as f32 / rings as f32).sin_cos(),
        };
        let phi = 2.0 * PI * (j % segments) as f32 / segments as f32;
        Vec3::new(sin_theta * phi.cos(), cos_theta, sin_theta * phi.sin())
    };
    out.reserve(4 * rings * rings);
    for i in 0..rings {
        for j in 0..segments {
            let n = [dir(i, j), dir(i + 1, j), dir(i + 1, j + 1), dir(i, j + 1)];
            let p = n.map(|d| center + d * radius);
            // (i, j) -> (i + 1, j) runs down, (i, j) -> (i, j + 1) east: this order is
            // counter-clockwise seen from outside.
            for (a, b, c) in [(0, 2, 1), (0, 3, 2)] {
                let t = Triangle {
                    positions: [p[a], p[b], p[c]],
                    normals: [n[a], n[b], n[c]],
                    material,
                };
                if t.area() > 1e-12 {
                    out.push(t);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn total_area(t: &[Triangle]) -> f64 {
        t.iter().map(|t| f64::from(t.area())).sum()
    }

    #[test]
    fn quad_has_its_area_and_normal() {
        let q = Shape::Quad {
            corner: Vec3::ZERO,
            u: Vec3::new(2.0, 0.0, 0.0),
            v: Vec3::new(0.0, 0.0, -3.0),
            cells: [4, 5],
        };
        q.validate("q").unwrap();
        let mut t = Vec::new();
        assert_eq!(q.triangles(0, &mut t), 0);
        assert_eq!(t.len() as u64, q.triangle_count());
        assert!((total_area(&t) - 6.0).abs() < 1e-5);
        // u x v = (2,0,0) x (0,0,-3) = (0, 6, 0): up.
        assert!(
            t.iter()
                .all(|t| t.geometric_normal().abs_diff_eq(Vec3::Y, 1e-6))
        );
    }

    #[test]
    fn box_is_closed_with_outward_normals() {
        let b = Shape::Box {
            min: Vec3::new(-1.0, 0.0, 2.0),
            max: Vec3::new(1.0, 3.0, 2.5),
            cells: 3,
        };
        b.validate("b").unwrap();
        let mut t = Vec::new();
        b.triangles(1, &mut t);
        assert_eq!(t.len(), 108);
        let expected = 2.0 * (2.0 * 3.0 + 2.0 * 0.5 + 3.0 * 0.5);
        assert!((total_area(&t) - expected).abs() < 1e-4);
        // Closed: the sum of the area vectors vanishes; outward: the divergence theorem
        // gives the volume from sum(centroid . n A) / 3.
        let centre = Vec3::new(0.0, 1.5, 2.25);
        let mut flux = glam::DVec3::ZERO;
        let mut volume = 0.0f64;
        for t in &t {
            let c = (t.positions[0] + t.positions[1] + t.positions[2]) / 3.0;
            let a = (t.cross() * 0.5).as_dvec3();
            flux += a;
            volume += (c - centre).as_dvec3().dot(a) / 3.0;
        }
        assert!(flux.length() < 1e-5);
        assert!((volume - 2.0 * 3.0 * 0.5).abs() < 1e-4);
    }

    #[test]
    fn sphere_converges_to_its_area_with_exact_normals() {
        let (c, r) = (Vec3::new(0.5, 1.0, -2.0), 0.75f32);
        let mut last = f64::INFINITY;
        for rings in [8u32, 32, 128] {
            let s = Shape::Sphere {
                center: c,
                radius: r,
                rings,
            };
            s.validate("s").unwrap();
            let mut t = Vec::new();
            s.triangles(0, &mut t);
            assert!(t.len() as u64 <= s.triangle_count());
            let exact = 4.0 * std::f64::consts::PI * f64::from(r * r);
            let err = (total_area(&t) - exact).abs() / exact;
            assert!(err < last, "area error {err} at {rings} rings");
            last = err;
            for t in &t {
                for (p, n) in t.positions.iter().zip(t.normals) {
                    assert!(((*p - c) / r).abs_diff_eq(n, 1e-5));
                }
                // Outward winding.
                let centroid = (t.positions[0] + t.positions[1] + t.positions[2]) / 3.0;
                assert!(t.cross().dot(centroid - c) > 0.0);
            }
        }
        assert!(last < 1e-3);
    }

    #[test]
    fn bad_shapes_are_refused_with_their_field() {
        let cases = [
            (
                Shape::Quad {
                    corner: Vec3::ZERO,
                    u: Vec3::X,
                    v: Vec3::X * 2.0,
                    cells: [1, 1],
                },
                "s.v",
            ),
            (
                Shape::Quad {
                    corner: Vec3::ZERO,
                    u: Vec3::X,
                    v: Vec3::Y,
                    cells: [0, 1],
                },
                "s.cells",
            ),
            (
                Shape::Box {
                    min: Vec3::ZERO,
                    max: Vec3::new(1.0, 0.0, 1.0),
                    cells: 1,
                },
                "s.max",
            ),
            (
                Shape::Sphere {
                    center: Vec3::new(f32::NAN, 0.0, 0.0),
                    radius: 1.0,
                    rings: 4,
                },
                "s.center",
            ),
            (
                Shape::Sphere {
                    center: Vec3::ZERO,
                    radius: 1.0,
                    rings: MAX_RINGS + 1,
                },
                "s.rings",
            ),
        ];
        for (shape, field) in cases {
            let e = shape.validate("s").unwrap_err().to_string();
            assert!(e.contains(field), "{e}");
        }
    }
}
