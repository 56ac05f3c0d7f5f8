//! The gather on a point light's cube map ([`crate::rsm::cube`]).
//!
//! **Home face.** A receiver `x` projects into the face its direction from the light falls
//! in ([`cube::face_of`]: the largest component, ties to `x`, then `y`, then `z`), at
//! `(s, t)` on that face (its view-projection matrix, as for a spot's map). The sampling
//! disc, of radius `R = r_max N` texels with `N` the side of one face, lies in that face's
//! plane around `(s N, t N)`.
//!
//! **Crossing a face edge: re-projection.** A sample whose offset point `(s N + o.x,
//! t N + o.y)` lies inside the face reads that texel, exactly as on a planar map. One beyond
//! the face's edge lies on the face's *extended plane*; the point defines a direction from
//! the light, and that direction is looked up in the cube: the face it falls in, the texel
//! it hits ([`cube::texel_of_direction`]). Every point of the extended plane has a positive
//! component along the face's axis, so a sample reaches the home face or one of its four
//! neighbours, never the opposite face. The disc is thus the same disc of the home face's
//! plane; only the lookup of points beyond the edge changes, and the weight.
//!
//! **The weight beyond an edge.** A sample's weight is the area of the disc it stands for,
//! in texels: on the home face one unit of area is one texel. On the extended plane it is
//! less: at the point `(u, v)` (face units, the face is `[-1, 1]^2`), direction
//! `d = A + u S + v T`, which lies on the face `g` of axis `A_g`, the texels of `g` are
//! packed `(A . d / A_g . d)^3 = 1 / m^3` per unit of the home plane's area, with
//! `m = A_g . d = max(|u|, |v|)` (a central projection between two planes at unit distance
//! scales areas by the cube of the ratio of the distances along their axes: `d omega =
//! dA / |d|^3` on each). So a sample beyond the edge has weight `w_k / m^3` (in f32,
//! `w_k / (m * m * m)`): each neighbouring texel then counts once in total, as it does in
//! `exhaustive-map`, and `Dr <= D` holds for every receiver.
//!
//! **`exhaustive-disc` (`Dr`).** Each texel is weighted by the number of its own texels
//! (the fraction of the texel) whose points the disc covers, that is, the integral of that
//! density over the set of disc points that look it up, so that `Dr` is exactly the
//! expectation of the `unbiased` estimator (whose samples are uniform over the disc's area):
//!
//! * texels of the home face: their square intersected with the disc
//!   ([`disc::disc_rectangle_overlap`]), as on a planar map;
//! * texels of a neighbouring face: the texel's square, projected through the light's
//!   position onto the home face's plane (a convex quadrilateral: a central projection maps
//!   the square's part in front of the light to a convex polygon), intersected with the
//!   disc, integrated with the density `1 / m^3` ([`disc::disc_polygon_inverse_cube`],
//!   Green's theorem: the edges in closed form, the arcs by quadrature at f64 precision).
//!   Before the projection the square is clipped to the half-space where its direction's
//!   component along the home axis is at least `1 / (rho + 2)`, `rho` the largest distance
//!   of a disc point from the plane's centre (in face units): the part removed projects
//!   outside the disc, so nothing is lost.
//!
//! A texel wholly covered has weight 1, a texel partly covered its fraction (tests check
//! both, and the sum of the weights against the integral of the density over the disc).
//! `exhaustive-map` needs none of this: it sums every texel of all six faces with weight
//! one.
//!
//! Summation order: the sampled loop accumulates exactly as the planar kernel
//! ([`crate::gather::kernel`]: lane `l` takes samples `l, l + 8, ...`, then the fixed
//! reduction), so that a disc inside its face gives the planar loop's bits. A disc that
//! lies inside its face (with a margin of [`INSIDE_MARGIN`] texels) is therefore gathered
//! by the planar kernel itself on that face's texels (its AVX2 version where the CPU has
//! one); a disc that crosses an edge by the portable loop with re-projection. Both give
//! the same bits, which a test checks. `exhaustive-disc` adds home-face texels row by row, then the
//! neighbouring faces in face order, row by row, in f64.

use glam::{DVec3, Vec2, Vec3};

use crate::gather::kernel::{self, Isa, LANES, PackedPattern};
use crate::gather::vpl::{self, COINCIDENT_DISTANCE};
use crate::gather::{RsmPlanes, disc};
use crate::rsm::faces::{self as cube, FACES};
use crate::rsm::frame::LightFrame;

/// The margin (texels) by which a disc must stay inside its face for the planar kernel to
/// gather it: more than the rounding of a sample's offset (`|o_k| <= R (1 + 2^-23)`) and of
/// `s N + o.x` in f32 for any map side up to 8192.
pub const INSIDE_MARGIN: f32 = 0.01;

/// A cube map's six face frames, for projecting receivers, and optionally each face's
/// texels packed for the planar kernel.
#[derive(Clone, Debug)]
pub struct CubeGather {
    origin: Vec3,
    size: u32,
    faces: Vec<LightFrame>,
    face_planes: Vec<RsmPlanes>,
}

impl CubeGather {
    /// The faces of the cube `frame` ([`crate::rsm::MapKind::Cube`]).
    pub fn new(frame: &LightFrame) -> CubeGather {
        CubeGather {
            origin: frame.origin,
            size: frame.size,
            faces: (0..6).map(|f| frame.cube_face(f)).collect(),
            face_planes: Vec::new(),
        }
    }

    /// Keeps each face's packed texels of the face-major `planes` (`6 N^2` texels), so
    /// that [`CubeGather::sampled_with`] can hand discs inside a face to the planar kernel.
    pub fn with_face_planes(mut self, planes: &RsmPlanes) -> CubeGather {
        let n2 = (self.size as usize) * (self.size as usize);
        if n2 > 0 && planes.packed.len() == 6 * n2 {
            self.face_planes = planes
                .packed
                .chunks_exact(n2)
                .map(|face| RsmPlanes {
                    size: self.size,
                    position: [Vec::new(), Vec::new(), Vec::new()],
                    normal: [Vec::new(), Vec::new(), Vec::new()],
                    flux_over_pi: [Vec::new(), Vec::new(), Vec::new()],
                    covered: Vec::new(),
                    packed: face.to_vec(),
                })
                .collect();
        }
        self
    }

    /// [`CubeGather::sampled`], with a disc of radius `radius` texels that lies inside its
    /// face (by [`INSIDE_MARGIN`]) gathered by the planar kernel's version `isa` on that
    /// face (needs [`CubeGather::with_face_planes`]); the same bits either way.
    #[allow(clippy::too_many_arguments)]
    pub fn sampled_with(
        &self,
        isa: Isa,
        planes: &RsmPlanes,
        pattern: &PackedPattern,
        radius: f32,
        x: Vec3,
        n: Vec3,
        f: usize,
        centre: Vec2,
        min_distance_sq: f32,
    ) -> Vec3 {
        let (lo, hi) = (
            radius + INSIDE_MARGIN,
            self.size as f32 - radius - INSIDE_MARGIN,
        );
        let inside = centre.x > lo && centre.y > lo && centre.x < hi && centre.y < hi;
        match self.face_planes.get(f) {
            Some(face) if inside => {
                kernel::sampled(isa, face, pattern, x, n, centre, min_distance_sq)
            }
            _ => self.sampled(planes, pattern, x, n, f, centre, min_distance_sq),
        }
    }

    /// The home face of receiver `x` and its projection `(s N, t N)` in texels of that
    /// face; `None` at the light's position.
    pub fn home(&self, x: Vec3) -> Option<(usize, Vec2)> {
        let f = cube::face_of(x - self.origin)?;
        let st = self.faces[f].project(x)?;
        Some((f, st * self.size as f32))
    }

    /// The face-major texel index that the point `(s, t)` (texels) of face `f`'s extended
    /// plane looks up (see the module documentation); `None` for a non-finite point.
    #[inline]
    pub fn lookup(&self, f: usize, s: f32, t: f32) -> Option<usize> {
        self.lookup_with_density(f, s, t).map(|(k, _)| k)
    }

    /// [`CubeGather::lookup`] and `m^3` (see the module documentation): 1 on the home face,
    /// the factor a sample's weight is divided by beyond its edges.
    #[inline]
    pub fn lookup_with_density(&self, f: usize, s: f32, t: f32) -> Option<(usize, f32)> {
        let n = self.size as usize;
        let side = self.size as f32;
        if s >= 0.0 && t >= 0.0 && s < side && t < side {
            return Some((f * n * n + (t as usize) * n + s as usize, 1.0));
        }
        let (u, v) = (2.0 * s / side - 1.0, 2.0 * t / side - 1.0);
        if !(u.is_finite() && v.is_finite()) {
            return None;
        }
        let k = cube::texel_of_direction(cube::plane_direction(f, u, v), self.size)?;
        let m = u.abs().max(v.abs()).max(1.0);
        Some((k, m * m * m))
    }

    /// The sampled estimator (`paper`, `unbiased`): `sum_k w_k Phi_k / pi * G(x, n, k)`
    /// over the pattern around `centre` (texels of face `f`), with re-projection beyond
    /// the face's edges. `planes` are the RSM's face-major planes (`6 N^2` texels).
    #[allow(clippy::too_many_arguments)]
    pub fn sampled(
        &self,
        planes: &RsmPlanes,
        pattern: &PackedPattern,
        x: Vec3,
        n: Vec3,
        f: usize,
        centre: Vec2,
        min_distance_sq: f32,
    ) -> Vec3 {
        let packed = &planes.packed;
        if packed.is_empty() {
            return Vec3::ZERO;
        }
        let last = packed.len() - 1;
        let coincident = COINCIDENT_DISTANCE * COINCIDENT_DISTANCE;
        let mut acc_r = [0f32; LANES];
        let mut acc_g = [0f32; LANES];
        let mut acc_b = [0f32; LANES];
        for ((ox, oy), w) in pattern
            .ox
            .chunks_exact(LANES)
            .zip(pattern.oy.chunks_exact(LANES))
            .zip(pattern.w.chunks_exact(LANES))
        {
            let mut index = [0usize; LANES];
            let mut weight = [0f32; LANES];
            for l in 0..LANES {
                let s = centre.x + ox[l];
                let t = centre.y + oy[l];
                match self.lookup_with_density(f, s, t) {
                    Some((k, m3)) => {
                        index[l] = k.min(last);
                        // Inside the face m3 is 1 and the weight the planar loop's.
                        weight[l] = if m3 == 1.0 { w[l] } else { w[l] / m3 };
                    }
                    None => {
                        index[l] = 0;
                        weight[l] = 0.0;
                    }
                }
            }
            // The planar kernel's arithmetic, operation for operation.
            for l in 0..LANES {
                let t = &packed[index[l]];
                let [px, py, pz] = t.position;
                let [nx, ny, nz] = t.normal;
                let [fr, fg, fb] = t.flux_over_pi;
                let dx = x.x - px;
                let dy = x.y - py;
                let dz = x.z - pz;
                let d2 = dx * dx + dy * dy + dz * dz;
                let c_p = (nx * dx + ny * dy + nz * dz).max(0.0);
                let c_x = (-(n.x * dx + n.y * dy + n.z * dz)).max(0.0);
                let den = d2.max(min_distance_sq);
                let g = c_p * c_x / (den * den);
                let g = if d2 > coincident { g } else { 0.0 };
                let wg = weight[l] * g;
                acc_r[l] += fr * wg;
                acc_g[l] += fg * wg;
                acc_b[l] += fb * wg;
            }
        }
        let reduce =
            |a: [f32; LANES]| ((a[0] + a[1]) + (a[2] + a[3])) + ((a[4] + a[5]) + (a[6] + a[7]));
        Vec3::new(reduce(acc_r), reduce(acc_g), reduce(acc_b))
    }

    /// The weights of `exhaustive-disc` for the disc of radius `r` texels around `centre`
    /// (texels of face `f`): `(face-major texel index, the covered fraction of the
    /// texel)` for every texel with a positive overlap, in summation order (see the module
    /// documentation).
    pub fn disc_weights(&self, f: usize, centre: Vec2, r: f64) -> Vec<(usize, f64)> {
        let n = self.size as usize;
        let side = self.size as i64;
        let nf = f64::from(self.size);
        let (cx, cy) = (f64::from(centre.x), f64::from(centre.y));
        let mut out = Vec::new();
        if !(cx.is_finite() && cy.is_finite()) || r <= 0.0 {
            return out;
        }
        // The home face.
        let i0 = ((cx - r).floor() as i64).max(0);
        let i1 = ((cx + r).ceil() as i64).min(side);
        let j0 = ((cy - r).floor() as i64).max(0);
        let j1 = ((cy + r).ceil() as i64).min(side);
        for j in j0..j1 {
            for i in i0..i1 {
                let (x0, y0) = (i as f64, j as f64);
                let a = disc::disc_rectangle_overlap(cx, cy, r, x0, x0 + 1.0, y0, y0 + 1.0);
                if a > 0.0 {
                    out.push((f * n * n + (j * side + i) as usize, a));
                }
            }
        }
        if cx - r >= 0.0 && cy - r >= 0.0 && cx + r <= nf && cy + r <= nf {
            return out;
        }
        // The disc and its bounding box in face units of the home plane ([-1, 1] = face).
        let to_unit = |v: f64| 2.0 * v / nf - 1.0;
        let (u0, u1) = (to_unit(cx - r), to_unit(cx + r));
        let (v0, v1) = (to_unit(cy - r), to_unit(cy + r));
        let home = &FACES[f];
        let (a_f, s_f, t_f) = (home.axis.as_dvec3(), home.s.as_dvec3(), home.t.as_dvec3());
        let rho = [u0, u1]
            .iter()
            .flat_map(|&u| [v0, v1].map(|v| (u * u + v * v).sqrt()))
            .fold(0.0f64, f64::max);
        let delta = 1.0 / (rho + 2.0);
        for (g, face) in FACES.iter().enumerate() {
            let a_g = face.axis.as_dvec3();
            if a_g.dot(a_f).abs() > 0.5 {
                continue; // the home face itself, or the opposite face
            }
            // Points of the home plane in face g have a_g . d >= a_f . d = 1: clip the
            // disc's box to that half-plane (a_g is +-s_f or +-t_f).
            let (mut lo_u, mut hi_u, mut lo_v, mut hi_v) = (u0, u1, v0, v1);
            let along_s = a_g.dot(s_f);
            let along_t = a_g.dot(t_f);
            if along_s > 0.5 {
                lo_u = lo_u.max(1.0);
            } else if along_s < -0.5 {
                hi_u = hi_u.min(-1.0);
            } else if along_t > 0.5 {
                lo_v = lo_v.max(1.0);
            } else {
                hi_v = hi_v.min(-1.0);
            }
            if lo_u >= hi_u || lo_v >= hi_v {
                continue;
            }
            // Face g's texels per unit area of the home plane, `1 / m^3` with `m = A_g . d`
            // `= +-u` or `+-v`, in the home plane's texel coordinates `u = 2 x / N - 1`.
            let sign = if along_s.abs() > 0.5 {
                along_s.signum()
            } else {
                along_t.signum()
            };
            let density = disc::InverseCube {
                along_y: along_s.abs() <= 0.5,
                a: sign * 2.0 / nf,
                b: -sign,
            };
            // The clipped box's corners on face g's plane bound the candidate texels.
            let (s_g, t_g) = (face.s.as_dvec3(), face.t.as_dvec3());
            let (mut a0, mut a1, mut b0, mut b1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
            for (u, v) in [(lo_u, lo_v), (hi_u, lo_v), (hi_u, hi_v), (lo_u, hi_v)] {
                let d = a_f + s_f * u + t_f * v;
                let m = d.dot(a_g);
                let (su, tv) = (d.dot(s_g) / m, d.dot(t_g) / m);
                a0 = a0.min(su);
                a1 = a1.max(su);
                b0 = b0.min(tv);
                b1 = b1.max(tv);
            }
            let texel = |w: f64| (w + 1.0) * 0.5 * nf;
            let gi0 = (texel(a0).floor() as i64).clamp(0, side);
            let gi1 = (texel(a1).ceil() as i64).clamp(0, side);
            let gj0 = (texel(b0).floor() as i64).clamp(0, side);
            let gj1 = (texel(b1).ceil() as i64).clamp(0, side);
            for j in gj0..gj1 {
                for i in gi0..gi1 {
                    let corner = |a: i64, b: i64| {
                        let su = 2.0 * a as f64 / nf - 1.0;
                        let tv = 2.0 * b as f64 / nf - 1.0;
                        a_g + s_g * su + t_g * tv
                    };
                    let quad = [
                        corner(i, j),
                        corner(i + 1, j),
                        corner(i + 1, j + 1),
                        corner(i, j + 1),
                    ];
                    let poly = project_onto_plane(&quad, a_f, s_f, t_f, delta, nf);
                    let a = disc::disc_polygon_inverse_cube(cx, cy, r, &poly, density);
                    if a > 0.0 {
                        out.push((g * n * n + (j * side + i) as usize, a));
                    }
                }
            }
        }
        out
    }

    /// The `exhaustive-disc` estimator: `sum_p a_p Phi_p / pi * G(x, n, p)` with the
    /// fractions `a_p` of [`CubeGather::disc_weights`], in f64.
    #[allow(clippy::too_many_arguments)]
    pub fn exhaustive_disc(
        &self,
        planes: &RsmPlanes,
        r: f64,
        x: Vec3,
        n: Vec3,
        f: usize,
        centre: Vec2,
        min_distance_sq: f32,
    ) -> Vec3 {
        let mut sum = [0f64; 3];
        for (k, a) in self.disc_weights(f, centre, r) {
            let (x_p, n_p, flux) = planes.texel(k);
            let g = f64::from(vpl::geometry_term(x, n, x_p, n_p, min_distance_sq));
            let wg = a * g;
            sum[0] += wg * f64::from(flux.x);
            sum[1] += wg * f64::from(flux.y);
            sum[2] += wg * f64::from(flux.z);
        }
        Vec3::new(sum[0] as f32, sum[1] as f32, sum[2] as f32)
    }
}

/// The polygon (texels of the home plane) that the square with corner directions `quad`
/// projects to through the light onto the home face's plane (axis `a`, `s`, `t`), after
/// clipping it to `a . d >= delta` (Sutherland–Hodgman against one plane).
fn project_onto_plane(
    quad: &[DVec3; 4],
    a: DVec3,
    s: DVec3,
    t: DVec3,
    delta: f64,
    nf: f64,
) -> Vec<(f64, f64)> {
    let mut clipped: Vec<DVec3> = Vec::with_capacity(5);
    for k in 0..4 {
        let (p, q) = (quad[k], quad[(k + 1) % 4]);
        let (dp, dq) = (p.dot(a) - delta, q.dot(a) - delta);
        if dp >= 0.0 {
            clipped.push(p);
        }
        if (dp >= 0.0) != (dq >= 0.0) {
            let w = dp / (dp - dq);
            clipped.push(p + (q - p) * w);
        }
    }
    clipped
        .iter()
        .map(|d| {
            let m = d.dot(a);
            let (u, v) = (d.dot(s) / m, d.dot(t) / m);
            ((u + 1.0) * 0.5 * nf, (v + 1.0) * 0.5 * nf)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gather::SamplePattern;
    use crate::random::uniform_f32;
    use crate::scene::{Light, PointLight};
    use crate::settings::Estimator;
    use std::f64::consts::PI;

    fn cube(size: u32) -> CubeGather {
        let light = Light::Point(PointLight {
            position: Vec3::new(0.1, 0.2, -0.3),
            intensity: Vec3::ONE,
        });
        CubeGather::new(&LightFrame::new(
            &light,
            (Vec3::splat(-2.0), Vec3::splat(2.0)),
            size,
        ))
    }

    /// Random face-major planes of a cube of `size`, some texels empty.
    fn random_planes(size: u32) -> RsmPlanes {
        let n = 6 * (size * size) as usize;
        let r = |s: u64, k: usize| uniform_f32(77, s, k as u64) * 2.0 - 1.0;
        let plane = |s: u64, scale: f32| (0..n).map(|k| r(s, k) * scale).collect::<Vec<_>>();
        let mut p = RsmPlanes {
            size,
            position: [plane(0, 1.0), plane(1, 1.0), plane(2, 1.0)],
            normal: [plane(3, 1.0), plane(4, 1.0), plane(5, 1.0)],
            flux_over_pi: [plane(6, 1e-3), plane(7, 1e-3), plane(8, 1e-3)],
            covered: (0..n as u32).collect(),
            packed: Vec::new(),
        };
        p.pack();
        p
    }

    /// The integral over the disc of radius `r` around `centre` (texels of face `f`'s plane)
    /// of the texel density `1 / max(1, |u|, |v|)^3`: midpoint rule in polar coordinates
    /// (the integrand is continuous, with kinks only along the face edges and diagonals).
    fn density_over_disc(size: u32, centre: Vec2, r: f64) -> f64 {
        let nf = f64::from(size);
        let (n_rho, n_theta) = (800, 4000);
        let (h_rho, h_theta) = (r / n_rho as f64, 2.0 * PI / n_theta as f64);
        let mut sum = 0.0;
        for a in 0..n_rho {
            let rho = (a as f64 + 0.5) * h_rho;
            for b in 0..n_theta {
                let theta = (b as f64 + 0.5) * h_theta;
                let x = f64::from(centre.x) + rho * theta.cos();
                let y = f64::from(centre.y) + rho * theta.sin();
                let (u, v) = (2.0 * x / nf - 1.0, 2.0 * y / nf - 1.0);
                let m = u.abs().max(v.abs()).max(1.0);
                sum += rho / (m * m * m);
            }
        }
        sum * h_rho * h_theta
    }

    #[test]
    fn disc_weights_count_each_texel_once_across_edges_and_corners() {
        let c = cube(32);
        let r = 6.4;
        for (f, centre, r) in [
            (0, Vec2::new(16.0, 16.0), r),    // inside
            (0, Vec2::new(30.5, 12.3), r),    // across the s = 1 edge
            (2, Vec2::new(1.2, 17.0), r),     // across s = 0
            (3, Vec2::new(29.7, 31.1), r),    // across a corner
            (5, Vec2::new(0.4, 0.9), r),      // across the other corner
            (4, Vec2::new(15.0, -0.01), r),   // centre just beyond the edge (rounding)
            (0, Vec2::new(31.0, 31.0), 24.0), // r_max = 0.75 over a corner
            (1, Vec2::new(16.0, 16.0), 32.0), // r_max = 1: the whole face and beyond
        ] {
            let w = c.disc_weights(f, centre, r);
            let total: f64 = w.iter().map(|&(_, a)| a).sum();
            let faces: std::collections::BTreeSet<usize> =
                w.iter().map(|&(k, _)| k / (32 * 32)).collect();
            let twin = density_over_disc(32, centre, r);
            println!("face {f} centre {centre} r {r}: {total} vs {twin} on faces {faces:?}");
            // The twin's midpoint rule errs by O(h^2): about 1e-7 relative here.
            assert!(
                (total - twin).abs() < 1e-6 * twin,
                "face {f} centre {centre}: {total} vs {twin}"
            );
            assert!(!faces.contains(&(f ^ 1)), "never the opposite face");
            // Each texel counts at most once, and wholly covered ones exactly once.
            let mut whole = 0;
            for &(k, a) in &w {
                assert!(a <= 1.0 + 1e-12, "texel {k}: weight {a}");
                if a > 1.0 - 1e-12 && k / (32 * 32) != f {
                    whole += 1;
                }
            }
            let crosses = centre.x as f64 - r < 0.0
                || centre.y as f64 - r < 0.0
                || centre.x as f64 + r > 32.0
                || centre.y as f64 + r > 32.0;
            if crosses && r > 6.0 {
                assert!(whole > 0, "some neighbouring texels are wholly covered");
            }
        }
    }

    #[test]
    fn disc_weights_are_the_measure_of_the_disc_points_that_look_each_texel_up() {
        // Brute-force twin: a fine grid of points over the disc, each looked up by the
        // sampled estimator's rule with its density, sums the covered texels per texel.
        let c = cube(8);
        let (f, centre, r) = (1, Vec2::new(7.1, 6.6), 2.3f64);
        let exact = c.disc_weights(f, centre, r);
        let m = 1200;
        let cell = 2.0 * r / m as f64;
        let mut counted = std::collections::BTreeMap::<usize, f64>::new();
        for a in 0..m {
            for b in 0..m {
                let dx = -r + (a as f64 + 0.5) * cell;
                let dy = -r + (b as f64 + 0.5) * cell;
                if dx * dx + dy * dy > r * r {
                    continue;
                }
                let s = (f64::from(centre.x) + dx) as f32;
                let t = (f64::from(centre.y) + dy) as f32;
                if let Some((k, m3)) = c.lookup_with_density(f, s, t) {
                    *counted.entry(k).or_default() += cell * cell / f64::from(m3);
                }
            }
        }
        let exact: std::collections::BTreeMap<usize, f64> = exact.into_iter().collect();
        let faces: std::collections::BTreeSet<usize> = exact.keys().map(|k| k / 64).collect();
        assert_eq!(faces.len(), 3, "the disc reaches two neighbours: {faces:?}");
        let keys: std::collections::BTreeSet<usize> =
            exact.keys().chain(counted.keys()).copied().collect();
        for k in keys {
            let a = exact.get(&k).copied().unwrap_or(0.0);
            let b = counted.get(&k).copied().unwrap_or(0.0);
            // Only grid cells the region's boundary touches are misclassified: at most
            // 4 (L / cell + 1) of them for a boundary of length L (each texel's projected
            // outline is under 4 * 2 texels here, the circle's share at most its length),
            // each by at most its area (the density is at most 1); inside the region the
            // midpoint rule's error on the smooth density is far smaller.
            let tol = 4.0 * (8.0 + 2.0 * PI * r + cell) * cell;
            assert!((a - b).abs() < tol, "texel {k}: exact {a} vs counted {b}");
        }
    }

    #[test]
    fn a_disc_inside_its_face_gives_the_planar_kernels_bits() {
        let size = 16;
        let planes = random_planes(size);
        let c = cube(size);
        let pattern = SamplePattern::new(64, 0.1, size, Estimator::Unbiased, 3);
        let packed = PackedPattern::new(&pattern);
        for f in 0..6 {
            // Face f's planes alone, as a planar map.
            let n2 = (size * size) as usize;
            let take = |p: &[Vec<f32>; 3]| p.clone().map(|v| v[f * n2..(f + 1) * n2].to_vec());
            let mut face = RsmPlanes {
                size,
                position: take(&planes.position),
                normal: take(&planes.normal),
                flux_over_pi: take(&planes.flux_over_pi),
                covered: (0..n2 as u32).collect(),
                packed: Vec::new(),
            };
            face.pack();
            for k in 0..20u64 {
                let x = Vec3::new(uniform_f32(5, 0, k), uniform_f32(5, 1, k), 0.3);
                let nn = Vec3::new(0.2, uniform_f32(5, 2, k) - 0.5, 1.0).normalize();
                let centre = Vec2::new(
                    2.0 + 12.0 * uniform_f32(5, 3, k),
                    2.0 + 12.0 * uniform_f32(5, 4, k),
                );
                let a = c.sampled(&planes, &packed, x, nn, f, centre, 0.0);
                let b = kernel::sampled(Isa::Portable, &face, &packed, x, nn, centre, 0.0);
                assert_eq!(
                    a.to_array().map(f32::to_bits),
                    b.to_array().map(f32::to_bits)
                );
                // And the dispatching version, whichever loop it picks (the pattern's disc
                // of radius 1.6 is inside here; one of radius 8 would cross an edge).
                let fast = c.clone().with_face_planes(&planes);
                for radius in [pattern.radius_texels, 8.0] {
                    let d = fast.sampled_with(
                        Isa::detect(),
                        &planes,
                        &packed,
                        radius,
                        x,
                        nn,
                        f,
                        centre,
                        0.0,
                    );
                    assert_eq!(
                        a.to_array().map(f32::to_bits),
                        d.to_array().map(f32::to_bits)
                    );
                }
            }
        }
    }

    #[test]
    fn samples_beyond_an_edge_read_the_neighbouring_face() {
        let c = cube(8);
        // Just beyond +X's s = 1 edge (s grows toward -z): the -Z face, at its s = 0 edge
        // (-Z's s grows toward -x).
        let k = c.lookup(0, 8.2, 3.5).unwrap();
        assert_eq!(k / 64, 5);
        assert_eq!(k % 8, 0);
        assert_eq!((k % 64) / 8, 3);
        // Beyond +X's t = 0 edge (t grows toward -y): +Y, whose t grows toward +z and
        // whose s = 1 edge is +x.
        let k = c.lookup(0, 4.5, -0.3).unwrap();
        assert_eq!(k / 64, 2);
        assert_eq!(k % 8, 7);
        assert_eq!(c.lookup(0, f32::NAN, 0.0), None);
    }
}
