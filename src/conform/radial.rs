//! Radial moments of a disc clipped to a polygon: `M_n = int_{D n P} |u - c|^n du`.
//!
//! The sampled estimators' expectation and variance under a density that depends on the
//! distance from the disc's centre (the polar pattern's `1 / (2 pi R |u|)`, the `paper`
//! weight's `|u|^2`) need, per texel, the integral of a power of `|u - c|` over the part of
//! the texel inside the disc `D` of radius `R` around `c`. [`radial_moments`] gives
//! `M_0 ..= M_4` in closed form for any simple polygon `P`:
//!
//! * as in [`crate::gather::disc::disc_polygon_overlap`], `D n P` is the signed sum over
//!   `P`'s edges `(a, b)` of `D n triangle(c, a, b)`;
//! * the part of an edge outside the circle adds a circular sector:
//!   `int_sector r^n r dr dtheta = R^(n+2) / (n+2) * angle`;
//! * a piece of an edge inside the circle, at signed distance `d` from `c` and with
//!   `s` its coordinate along the edge from the foot of the perpendicular, adds
//!   `int int_0^{t(theta)} r^(n+1) dr dtheta = d / (n+2) * int r(s)^n ds`, where
//!   `r(s) = sqrt(d^2 + s^2)` (since `dtheta = d ds / r^2`), with the antiderivatives
//!   `s`, `(s r + d^2 asinh(s/|d|)) / 2`, `d^2 s + s^3/3`,
//!   `s r^3 / 4 + 3 d^2 / 8 (s r + d^2 asinh(s/|d|))`, `d^4 s + 2 d^2 s^3 / 3 + s^5 / 5`.
//!
//! [`radial_moments_with_density`] integrates `|u - c|^n rho(u)^j` for the cube gather's
//! neighbouring-face density `rho = (a q + b)^-3` ([`InverseCube`]) in polar coordinates
//! around `c`, by adaptive Gauss–Legendre quadrature with a stated tolerance (there is no
//! closed form); tests check it against the closed forms above (`rho = 1`) and against
//! [`crate::gather::disc::disc_polygon_inverse_cube`] (`n = 0`, `j = 1`).

use crate::gather::disc::InverseCube;

/// The number of moments [`radial_moments`] returns: `M_0 ..= M_4`.
pub const MOMENTS: usize = 5;

/// `int_{D n P} |u - c|^n du` for `n = 0 ..= 4`, `D` the disc of radius `r` around
/// `(cx, cy)`, `P` a simple polygon (either winding); all lengths in one unit. Fewer than
/// three vertices or `r <= 0` give zeros.
pub fn radial_moments(cx: f64, cy: f64, r: f64, polygon: &[(f64, f64)]) -> [f64; MOMENTS] {
    let mut m = [0.0; MOMENTS];
    if polygon.len() < 3 || r <= 0.0 {
        return m;
    }
    let cross = |a: (f64, f64), b: (f64, f64)| a.0 * b.1 - a.1 * b.0;
    let add_sector = |m: &mut [f64; MOMENTS], a: (f64, f64), b: (f64, f64)| {
        let angle = cross(a, b).atan2(a.0 * b.0 + a.1 * b.1);
        let mut rk = r * r;
        for (n, v) in m.iter_mut().enumerate() {
            *v += rk / (n as f64 + 2.0) * angle;
            rk *= r;
        }
    };
    for k in 0..polygon.len() {
        let (p, q) = (polygon[k], polygon[(k + 1) % polygon.len()]);
        let a = (p.0 - cx, p.1 - cy);
        let b = (q.0 - cx, q.1 - cy);
        let d = (b.0 - a.0, b.1 - a.1);
        let qa = d.0 * d.0 + d.1 * d.1;
        if qa <= 0.0 {
            continue;
        }
        let qb = a.0 * d.0 + a.1 * d.1;
        let qc = a.0 * a.0 + a.1 * a.1 - r * r;
        let disc = qb * qb - qa * qc;
        if disc <= 0.0 {
            add_sector(&mut m, a, b);
            continue;
        }
        let root = disc.sqrt();
        let t1 = ((-qb - root) / qa).clamp(0.0, 1.0);
        let t2 = ((-qb + root) / qa).clamp(0.0, 1.0);
        let p1 = (a.0 + d.0 * t1, a.1 + d.1 * t1);
        let p2 = (a.0 + d.0 * t2, a.1 + d.1 * t2);
        add_sector(&mut m, a, p1);
        add_sector(&mut m, p2, b);
        if t2 > t1 {
            let len = qa.sqrt();
            let e = (d.0 / len, d.1 / len);
            let dist = cross(p1, e);
            let (s1, s2) = (p1.0 * e.0 + p1.1 * e.1, p2.0 * e.0 + p2.1 * e.1);
            let prim = primitives(dist, s2);
            let prim1 = primitives(dist, s1);
            for n in 0..MOMENTS {
                m[n] += dist / (n as f64 + 2.0) * (prim[n] - prim1[n]);
            }
        }
    }
    // The signed sum has the polygon's winding; moments of a region are non-negative.
    let sign = if m[0] < 0.0 { -1.0 } else { 1.0 };
    m.map(|v| (v * sign).max(0.0))
}

/// The antiderivatives in `s` of `(d^2 + s^2)^(n/2)`, `n = 0 ..= 4`, at `s`.
fn primitives(d: f64, s: f64) -> [f64; MOMENTS] {
    let h2 = d * d;
    let rr = (h2 + s * s).sqrt();
    let ash = if d != 0.0 { (s / d.abs()).asinh() } else { 0.0 };
    let p1 = 0.5 * (s * rr + h2 * ash);
    [
        s,
        p1,
        h2 * s + s * s * s / 3.0,
        0.25 * s * rr * rr * rr + 0.75 * h2 * p1,
        h2 * h2 * s + 2.0 / 3.0 * h2 * s * s * s + s.powi(5) / 5.0,
    ]
}

/// Gauss–Legendre nodes and weights on `[-1, 1]`, 8 points (positive half; symmetric).
const GAUSS_8: [(f64, f64); 4] = [
    (0.183_434_642_495_649_8, 0.362_683_783_378_362),
    (0.525_532_409_916_329, 0.313_706_645_877_887_3),
    (0.796_666_477_413_626_7, 0.222_381_034_453_374_5),
    (0.960_289_856_497_536_3, 0.101_228_536_290_376_3),
];

/// The relative tolerance of [`radial_moments_with_density`]'s adaptive quadrature.
pub const DENSITY_TOLERANCE: f64 = 1e-9;

/// `int_{D n P} |u - c|^n rho(u)^j du` for `n = 0 ..= 4` and `j = 0 ..= 2`
/// (`[j][n]`), with `rho = (a q + b)^-3` ([`InverseCube`]), for a convex polygon `P`
/// (either winding) on which `a q + b > 0`.
///
/// Polar coordinates `(t, theta)` around `c`: for each `theta` the ray meets `P n D` in
/// one interval `[t0, t1]` (clipping against `P`'s edges and the circle); the inner
/// integral over `t` of `t^(n+1) rho^j` is an 8-point Gauss–Legendre rule (`rho` is
/// analytic and slowly varying there, `a q + b >= 1` on a neighbouring face), the outer one
/// over `theta` is split where the interval's ends change formula (at the polygon's
/// vertices and where its edges cross the circle) and bisected adaptively until 8 and
/// 2 x 8 points agree to [`DENSITY_TOLERANCE`] of the piece's `M_0`.
pub fn radial_moments_with_density(
    cx: f64,
    cy: f64,
    r: f64,
    polygon: &[(f64, f64)],
    density: InverseCube,
) -> [[f64; MOMENTS]; 3] {
    let mut out = [[0.0; MOMENTS]; 3];
    if polygon.len() < 3 || r <= 0.0 {
        return out;
    }
    let doubled: f64 = (0..polygon.len())
        .map(|k| {
            let (p, q) = (polygon[k], polygon[(k + 1) % polygon.len()]);
            p.0 * q.1 - p.1 * q.0
        })
        .sum();
    if doubled == 0.0 || !doubled.is_finite() {
        return out;
    }
    // Counter-clockwise, relative to the centre.
    let mut v: Vec<(f64, f64)> = polygon.iter().map(|p| (p.0 - cx, p.1 - cy)).collect();
    if doubled < 0.0 {
        v.reverse();
    }
    let nv = v.len();
    // The ray's interval inside P n D at angle theta.
    let interval = |theta: f64| -> (f64, f64) {
        let dir = (theta.cos(), theta.sin());
        let (mut t0, mut t1) = (0.0f64, r);
        for k in 0..nv {
            let (p, q) = (v[k], v[(k + 1) % nv]);
            // Inside is to the left of p -> q: cross(q - p, x - p) >= 0.
            let e = (q.0 - p.0, q.1 - p.1);
            let c0 = e.0 * (-p.1) - e.1 * (-p.0); // at t = 0
            let cd = e.0 * dir.1 - e.1 * dir.0; // per unit t
            if cd == 0.0 {
                if c0 < 0.0 {
                    return (0.0, 0.0);
                }
            } else {
                let t = -c0 / cd;
                if cd > 0.0 {
                    t0 = t0.max(t);
                } else {
                    t1 = t1.min(t);
                }
            }
        }
        (t0, t1.max(t0))
    };
    let rho = |x: f64, y: f64| {
        let q = if density.along_y { y + cy } else { x + cx };
        (density.a * q + density.b).powi(-3)
    };
    // The integrand over theta: [j][n] of int_{t0}^{t1} t^(n+1) rho^j dt.
    let inner = |theta: f64| -> [[f64; MOMENTS]; 3] {
        let (t0, t1) = interval(theta);
        let mut acc = [[0.0; MOMENTS]; 3];
        if t1 <= t0 {
            return acc;
        }
        let (cos, sin) = (theta.cos(), theta.sin());
        let (mid, half) = (0.5 * (t0 + t1), 0.5 * (t1 - t0));
        for &(x, g) in &GAUSS_8 {
            for t in [mid - half * x, mid + half * x] {
                let w = g * half;
                let c = rho(t * cos, t * sin);
                for (row, cj) in acc.iter_mut().zip([1.0, c, c * c]) {
                    let mut tn = t;
                    for v in row.iter_mut() {
                        *v += w * tn * cj;
                        tn *= t;
                    }
                }
            }
        }
        acc
    };
    let rule = |a: f64, b: f64| -> [[f64; MOMENTS]; 3] {
        let (mid, half) = (0.5 * (a + b), 0.5 * (b - a));
        let mut acc = [[0.0; MOMENTS]; 3];
        for &(x, g) in &GAUSS_8 {
            for theta in [mid - half * x, mid + half * x] {
                let f = inner(theta);
                for j in 0..3 {
                    for n in 0..MOMENTS {
                        acc[j][n] += g * half * f[j][n];
                    }
                }
            }
        }
        acc
    };
    // Breakpoints: the vertices' angles and the edges' crossings of the circle.
    let mut cuts: Vec<f64> = v.iter().map(|p| p.1.atan2(p.0)).collect();
    for k in 0..nv {
        let (a, b) = (v[k], v[(k + 1) % nv]);
        let d = (b.0 - a.0, b.1 - a.1);
        let qa = d.0 * d.0 + d.1 * d.1;
        let qb = a.0 * d.0 + a.1 * d.1;
        let qc = a.0 * a.0 + a.1 * a.1 - r * r;
        let disc = qb * qb - qa * qc;
        if qa > 0.0 && disc > 0.0 {
            for t in [(-qb - disc.sqrt()) / qa, (-qb + disc.sqrt()) / qa] {
                if (0.0..=1.0).contains(&t) {
                    cuts.push((a.1 + d.1 * t).atan2(a.0 + d.0 * t));
                }
            }
        }
    }
    cuts.sort_by(f64::total_cmp);
    cuts.dedup();
    let tau = std::f64::consts::TAU;
    let mut pieces: Vec<(f64, f64)> = cuts.windows(2).map(|w| (w[0], w[1])).collect();
    if let (Some(&first), Some(&last)) = (cuts.first(), cuts.last()) {
        pieces.push((last, first + tau));
    }
    if cuts.len() < 2 {
        pieces = vec![(-std::f64::consts::PI, std::f64::consts::PI)];
    }
    for (a, b) in pieces {
        // Split pieces wider than a sixteenth of a turn, then refine adaptively.
        let parts = ((b - a) / (tau / 16.0)).ceil().max(1.0) as usize;
        let h = (b - a) / parts as f64;
        for p in 0..parts {
            let lo = a + p as f64 * h;
            let piece = adaptive(&rule, lo, lo + h, 0);
            for j in 0..3 {
                for n in 0..MOMENTS {
                    out[j][n] += piece[j][n];
                }
            }
        }
    }
    out.map(|row| row.map(|x| x.max(0.0)))
}

fn adaptive(
    rule: &dyn Fn(f64, f64) -> [[f64; MOMENTS]; 3],
    a: f64,
    b: f64,
    depth: u32,
) -> [[f64; MOMENTS]; 3] {
    let whole = rule(a, b);
    let m = 0.5 * (a + b);
    let (left, right) = (rule(a, m), rule(m, b));
    let mut halves = [[0.0; MOMENTS]; 3];
    for j in 0..3 {
        for n in 0..MOMENTS {
            halves[j][n] = left[j][n] + right[j][n];
        }
    }
    let scale = halves[0][0].abs().max(whole[0][0].abs());
    let err = (0..3)
        .map(|j| (halves[j][0] - whole[j][0]).abs())
        .fold(0.0, f64::max);
    if depth >= 30 || err <= DENSITY_TOLERANCE * scale.max(f64::MIN_POSITIVE) {
        return halves;
    }
    let l = adaptive(rule, a, m, depth + 1);
    let r = adaptive(rule, m, b, depth + 1);
    let mut sum = [[0.0; MOMENTS]; 3];
    for j in 0..3 {
        for n in 0..MOMENTS {
            sum[j][n] = l[j][n] + r[j][n];
        }
    }
    sum
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gather::disc::{disc_polygon_inverse_cube, disc_polygon_overlap};
    use std::f64::consts::PI;

    fn square(x0: f64, y0: f64, s: f64) -> [(f64, f64); 4] {
        [(x0, y0), (x0 + s, y0), (x0 + s, y0 + s), (x0, y0 + s)]
    }

    #[test]
    fn whole_disc_gives_two_pi_r_to_the_n_plus_two_over_n_plus_two() {
        let r = 3.7;
        let m = radial_moments(0.4, -0.3, r, &square(-10.0, -10.0, 20.0));
        for (n, &v) in m.iter().enumerate() {
            let exact = 2.0 * PI * r.powi(n as i32 + 2) / (n as f64 + 2.0);
            assert!((v - exact).abs() < 1e-12 * exact, "n {n}: {v} vs {exact}");
        }
    }

    #[test]
    fn zeroth_moment_is_the_overlap_area() {
        let cases = [
            (0.37, 0.61, 3.3, square(2.0, 1.0, 1.0)),
            (0.5, 0.5, 2.2, square(2.0, -1.0, 1.0)),
            (0.25, 0.75, 5.0, square(0.0, 0.0, 1.0)),
            (10.25, 7.75, 5.5, square(14.0, 9.0, 1.0)),
        ];
        for (cx, cy, r, sq) in cases {
            let m = radial_moments(cx, cy, r, &sq);
            let a = disc_polygon_overlap(cx, cy, r, &sq);
            assert!((m[0] - a).abs() < 1e-13, "{} vs {a}", m[0]);
            let rev: Vec<_> = sq.iter().rev().copied().collect();
            let mr = radial_moments(cx, cy, r, &rev);
            for n in 0..MOMENTS {
                assert!((mr[n] - m[n]).abs() <= 1e-13 * (1.0 + m[n]));
            }
        }
    }

    #[test]
    fn even_moments_of_a_square_inside_the_disc_are_polynomials() {
        // int int (x^2 + y^2) and (x^2 + y^2)^2 over [x0, x1] x [y0, y1], relative to c.
        let (cx, cy, r) = (0.3, -0.2, 20.0);
        let (x0, y0) = (2.0 - cx, -3.0 - cy);
        let (x1, y1) = (x0 + 1.0, y0 + 1.0);
        let p = |k: i32, a: f64, b: f64| (b.powi(k + 1) - a.powi(k + 1)) / f64::from(k + 1);
        let m2 = p(2, x0, x1) * p(0, y0, y1) + p(0, x0, x1) * p(2, y0, y1);
        let m4 = p(4, x0, x1) * p(0, y0, y1)
            + 2.0 * p(2, x0, x1) * p(2, y0, y1)
            + p(0, x0, x1) * p(4, y0, y1);
        let m = radial_moments(cx, cy, r, &square(2.0, -3.0, 1.0));
        assert!((m[2] - m2).abs() < 1e-12 * m2, "{} vs {m2}", m[2]);
        assert!((m[4] - m4).abs() < 1e-12 * m4, "{} vs {m4}", m[4]);
    }

    /// Midpoint rule on a `n x n` grid over the square: the twin, with its error bound.
    fn brute(cx: f64, cy: f64, r: f64, x0: f64, y0: f64, n: usize) -> [f64; MOMENTS] {
        let h = 1.0 / n as f64;
        let mut m = [0.0; MOMENTS];
        for a in 0..n {
            for b in 0..n {
                let (x, y) = (
                    x0 + (a as f64 + 0.5) * h - cx,
                    y0 + (b as f64 + 0.5) * h - cy,
                );
                let d = (x * x + y * y).sqrt();
                if d <= r {
                    let mut dn = 1.0;
                    for v in m.iter_mut() {
                        *v += dn * h * h;
                        dn *= d;
                    }
                }
            }
        }
        m
    }

    #[test]
    fn moments_agree_with_a_dense_grid_on_rim_and_centre_texels() {
        // The centre's own texel (|u| has its kink there), rim texels cut by the circle.
        let cases = [
            (0.37, 0.61, 3.3, 0.0, 0.0),
            (0.5, 0.5, 2.2, 2.0, -1.0),
            (10.25, 7.75, 5.5, 14.0, 9.0),
            (0.1, 0.9, 0.45, 0.0, 0.0),
        ];
        let n = 2000;
        for (cx, cy, r, x0, y0) in cases {
            let m = radial_moments(cx, cy, r, &square(x0, y0, 1.0));
            let b = brute(cx, cy, r, x0, y0, n);
            for k in 0..MOMENTS {
                // Misclassified cells lie along the circle (at most ~4 / h of them per unit
                // length, length <= 2 inside a unit texel), each of area h^2 and weight
                // <= r^k; the midpoint rule's own error is O(h^2) on smooth parts.
                let h = 1.0 / n as f64;
                let tol = 4.0 * (2.0 / h + 4.0) * h * h * r.powi(k as i32) + 1e-6 * b[k];
                assert!(
                    (m[k] - b[k]).abs() < tol,
                    "k {k}: {} vs {} (tol {tol})",
                    m[k],
                    b[k]
                );
            }
        }
    }

    #[test]
    fn density_quadrature_with_unit_density_matches_the_closed_forms() {
        // rho = (0 * q + 1)^-3 = 1 is not allowed (a != 0): use a tiny slope instead and
        // compare j = 0, which ignores rho.
        let d = InverseCube {
            along_y: false,
            a: 1e-3,
            b: 1.0,
        };
        let cases = [
            (0.37, 0.61, 3.3, square(2.0, 1.0, 1.0)),
            (0.5, 0.5, 2.2, square(0.0, 0.0, 1.0)),
            (0.5, 0.0005, 4.0, square(1.0, 0.0, 1.0)),
            (10.25, 7.75, 5.5, square(14.0, 9.0, 1.0)),
        ];
        for (cx, cy, r, sq) in cases {
            let exact = radial_moments(cx, cy, r, &sq);
            let q = radial_moments_with_density(cx, cy, r, &sq, d);
            for n in 0..MOMENTS {
                assert!(
                    (q[0][n] - exact[n]).abs() < 1e-8 * exact[n].max(1e-12),
                    "n {n}: {} vs {}",
                    q[0][n],
                    exact[n]
                );
            }
        }
    }

    #[test]
    fn density_quadrature_matches_the_inverse_cube_overlap() {
        let (a, b) = (1.0 / 8.0, -1.0);
        let quad = vec![(16.0, 3.0), (17.2, 3.1), (17.5, 4.6), (16.1, 4.4)];
        for (cx, cy, r) in [(15.0, 4.0, 2.5), (15.9, 3.5, 2.0), (14.0, 4.0, 3.1)] {
            let d = InverseCube {
                along_y: false,
                a,
                b,
            };
            let exact = disc_polygon_inverse_cube(cx, cy, r, &quad, d);
            let q = radial_moments_with_density(cx, cy, r, &quad, d);
            assert!(
                (q[1][0] - exact).abs() < 1e-8 * exact,
                "{} vs {exact}",
                q[1][0]
            );
        }
    }
}
