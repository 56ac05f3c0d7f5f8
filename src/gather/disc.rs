//! The exact area of overlap between the sampling disc and a texel.
//!
//! The `exhaustive-disc` estimator weights each texel by the area of its square that lies
//! inside the disc, so that it is exactly the expectation of the sampled `unbiased`
//! estimator (whose samples are uniformly distributed over the disc's area). The area of
//! a disc of radius `r` centred at the origin intersected with `[x0, x1] x [y0, y1]` is
//! `int_x len([y0, y1] n [-h(x), h(x)]) dx` with `h(x) = sqrt(r^2 - x^2)`; between the
//! breakpoints where `h(x)` crosses `y0`, `y1` or `-y0`, `-y1` the integrand is a constant
//! or `+-h(x)` plus a constant, integrated in closed form with
//! `int h = (x h(x) + r^2 asin(x / r)) / 2`.

/// The area of `{|p - c| <= r} n [x0, x1] x [y0, y1]` (all in the same unit), in f64.
pub fn disc_rectangle_overlap(cx: f64, cy: f64, r: f64, x0: f64, x1: f64, y0: f64, y1: f64) -> f64 {
    if r <= 0.0 || x1 <= x0 || y1 <= y0 {
        return 0.0;
    }
    // Translate so that the disc is centred at the origin.
    let (x0, x1, y0, y1) = (x0 - cx, x1 - cx, y0 - cy, y1 - cy);
    let a = x0.max(-r);
    let b = x1.min(r);
    if a >= b || y0 >= r || y1 <= -r {
        return 0.0;
    }
    let mut cuts = [a, b, 0.0, 0.0, 0.0, 0.0];
    let mut n = 2;
    for y in [y0, y1] {
        if y.abs() < r {
            let x = (r * r - y * y).sqrt();
            for c in [-x, x] {
                if c > a && c < b {
                    cuts[n] = c;
                    n += 1;
                }
            }
        }
    }
    let cuts = &mut cuts[..n];
    cuts.sort_by(f64::total_cmp);
    let h = |x: f64| (r * r - x * x).max(0.0).sqrt();
    let big_h = |x: f64| 0.5 * (x * h(x) + r * r * (x / r).clamp(-1.0, 1.0).asin());
    let mut area = 0.0;
    for w in cuts.windows(2) {
        let (p, q) = (w[0], w[1]);
        if q <= p {
            continue;
        }
        let m = 0.5 * (p + q);
        let hm = h(m);
        // On (p, q) the upper end is either y1 or h(x), the lower either y0 or -h(x).
        let upper_is_h = hm < y1;
        let lower_is_h = -hm > y0;
        let top = if upper_is_h { hm } else { y1 };
        let bottom = if lower_is_h { -hm } else { y0 };
        if top <= bottom {
            continue;
        }
        let int_h = big_h(q) - big_h(p);
        let len = q - p;
        let int_top = if upper_is_h { int_h } else { y1 * len };
        let int_bottom = if lower_is_h { -int_h } else { y0 * len };
        area += int_top - int_bottom;
    }
    area.max(0.0)
}

/// The area of `{|p - c| <= r} n P` for a convex polygon `P` given by its vertices in
/// either winding (all in the same unit), in f64.
///
/// The sum over the edges `(a, b)` of the signed area of the triangle `(c, a, b)`
/// intersected with the disc, each in closed form: the edge is cut where it crosses the
/// circle; a piece inside the disc adds its triangle `cross(a', b') / 2`, a piece outside
/// adds the circular sector `r^2 angle(a', b') / 2` (signed angle). This is exact for any
/// simple polygon; fewer than three vertices give zero.
pub fn disc_polygon_overlap(cx: f64, cy: f64, r: f64, polygon: &[(f64, f64)]) -> f64 {
    if polygon.len() < 3 || r <= 0.0 {
        return 0.0;
    }
    let cross = |a: (f64, f64), b: (f64, f64)| a.0 * b.1 - a.1 * b.0;
    let sector = |a: (f64, f64), b: (f64, f64)| {
        let angle = cross(a, b).atan2(a.0 * b.0 + a.1 * b.1);
        0.5 * r * r * angle
    };
    let mut area = 0.0;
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
            // The edge's line misses the circle: the whole edge lies outside.
            area += sector(a, b);
            continue;
        }
        let root = disc.sqrt();
        let t1 = ((-qb - root) / qa).clamp(0.0, 1.0);
        let t2 = ((-qb + root) / qa).clamp(0.0, 1.0);
        let p1 = (a.0 + d.0 * t1, a.1 + d.1 * t1);
        let p2 = (a.0 + d.0 * t2, a.1 + d.1 * t2);
        area += sector(a, p1) + 0.5 * cross(p1, p2) + sector(p2, b);
    }
    area.abs()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn brute_force(cx: f64, cy: f64, r: f64, x0: f64, x1: f64, y0: f64, y1: f64) -> f64 {
        let n = 2000;
        let mut inside = 0u64;
        for a in 0..n {
            for b in 0..n {
                let x = x0 + (x1 - x0) * (a as f64 + 0.5) / n as f64;
                let y = y0 + (y1 - y0) * (b as f64 + 0.5) / n as f64;
                if (x - cx).powi(2) + (y - cy).powi(2) <= r * r {
                    inside += 1;
                }
            }
        }
        inside as f64 / (n * n) as f64 * (x1 - x0) * (y1 - y0)
    }

    #[test]
    fn whole_disc_inside_a_rectangle_is_pi_r_squared() {
        let a = disc_rectangle_overlap(0.3, -0.2, 1.7, -5.0, 5.0, -5.0, 5.0);
        assert!((a - PI * 1.7 * 1.7).abs() < 1e-12);
    }

    #[test]
    fn rectangle_inside_the_disc_is_its_own_area() {
        let a = disc_rectangle_overlap(0.0, 0.0, 10.0, 1.0, 2.0, 3.0, 3.5);
        assert!((a - 0.5).abs() < 1e-12);
    }

    #[test]
    fn half_and_quarter_discs() {
        let r = 2.0;
        let half = disc_rectangle_overlap(0.0, 0.0, r, 0.0, 9.0, -9.0, 9.0);
        assert!((half - PI * r * r / 2.0).abs() < 1e-12);
        let quarter = disc_rectangle_overlap(0.0, 0.0, r, 0.0, 9.0, 0.0, 9.0);
        assert!((quarter - PI * r * r / 4.0).abs() < 1e-12);
    }

    #[test]
    fn agrees_with_a_brute_force_count_on_rim_texels() {
        // Midpoint-rule counting on a 2000^2 grid: the error is bounded by the cells the
        // circle crosses, about (perimeter inside / cell size) * cell area / 2.
        let cases = [
            (0.37, 0.61, 3.3, 2.0, 3.0, 1.0, 2.0),
            (0.5, 0.5, 2.2, 2.0, 3.0, -1.0, 0.0),
            (0.0, 0.0, 1.0, 0.5, 1.5, 0.5, 1.5),
            (10.25, 7.75, 5.5, 14.0, 15.0, 9.0, 10.0),
        ];
        for (cx, cy, r, x0, x1, y0, y1) in cases {
            let exact = disc_rectangle_overlap(cx, cy, r, x0, x1, y0, y1);
            let approx = brute_force(cx, cy, r, x0, x1, y0, y1);
            let cell = (x1 - x0) / 2000.0;
            let tol = 2.0 * 1.5 * cell; // at most ~1.5 unit-length arcs per texel, cell*len each
            assert!((exact - approx).abs() < tol, "{exact} vs {approx}");
        }
    }

    #[test]
    fn overlaps_of_a_texel_grid_sum_to_the_disc_area() {
        let (cx, cy, r) = (17.3, 21.9, 6.4);
        let mut total = 0.0;
        for j in 0..50 {
            for i in 0..50 {
                let (x, y) = (f64::from(i), f64::from(j));
                total += disc_rectangle_overlap(cx, cy, r, x, x + 1.0, y, y + 1.0);
            }
        }
        assert!((total - PI * r * r).abs() < 1e-9, "{total}");
    }

    fn brute_force_polygon(cx: f64, cy: f64, r: f64, poly: &[(f64, f64)]) -> (f64, f64) {
        // Midpoint-rule count on a 2000^2 grid over the polygon's bounding box; returns the
        // estimate and the cell area.
        let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for &(x, y) in poly {
            (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
        }
        let n = 2000;
        let (dx, dy) = ((x1 - x0) / n as f64, (y1 - y0) / n as f64);
        let inside_poly = |x: f64, y: f64| {
            // Convex: on the same side of every edge.
            let mut sign = 0.0;
            for k in 0..poly.len() {
                let (a, b) = (poly[k], poly[(k + 1) % poly.len()]);
                let c = (b.0 - a.0) * (y - a.1) - (b.1 - a.1) * (x - a.0);
                if sign == 0.0 {
                    sign = c.signum();
                } else if c * sign < 0.0 {
                    return false;
                }
            }
            true
        };
        let mut count = 0u64;
        for a in 0..n {
            for b in 0..n {
                let x = x0 + (a as f64 + 0.5) * dx;
                let y = y0 + (b as f64 + 0.5) * dy;
                if (x - cx).powi(2) + (y - cy).powi(2) <= r * r && inside_poly(x, y) {
                    count += 1;
                }
            }
        }
        (count as f64 * dx * dy, dx.max(dy))
    }

    #[test]
    fn polygon_overlap_is_exact_for_rectangles_and_discs() {
        // A rectangle as a polygon equals the rectangle formula, in both windings.
        let cases = [
            (0.37, 0.61, 3.3, 2.0, 3.0, 1.0, 2.0),
            (0.5, 0.5, 2.2, 2.0, 3.0, -1.0, 0.0),
            (0.0, 0.0, 1.0, -2.0, 2.0, -2.0, 2.0),
            (10.25, 7.75, 5.5, 14.0, 15.0, 9.0, 10.0),
            (0.0, 0.0, 1.0, 3.0, 4.0, 3.0, 4.0),
        ];
        for (cx, cy, r, x0, x1, y0, y1) in cases {
            let rect = disc_rectangle_overlap(cx, cy, r, x0, x1, y0, y1);
            let ccw = [(x0, y0), (x1, y0), (x1, y1), (x0, y1)];
            let cw = [(x0, y0), (x0, y1), (x1, y1), (x1, y0)];
            for poly in [&ccw[..], &cw[..]] {
                let p = disc_polygon_overlap(cx, cy, r, poly);
                assert!((p - rect).abs() < 1e-12 * (1.0 + rect), "{p} vs {rect}");
            }
        }
        // A polygon holding the whole disc gives pi r^2.
        let big = [(-10.0, -9.0), (11.0, -10.0), (12.0, 10.0), (-9.0, 13.0)];
        let a = disc_polygon_overlap(0.5, -0.25, 2.0, &big);
        assert!((a - PI * 4.0).abs() < 1e-12);
    }

    #[test]
    fn polygon_overlap_agrees_with_a_brute_force_count() {
        type Case = (f64, f64, f64, Vec<(f64, f64)>);
        let cases: [Case; 4] = [
            (
                0.0,
                0.0,
                1.0,
                vec![(0.2, -0.3), (1.4, 0.1), (0.9, 1.2), (0.1, 0.8)],
            ),
            (2.0, 1.0, 1.5, vec![(1.0, 0.0), (4.0, 0.5), (2.5, 3.0)]),
            (
                0.3,
                0.4,
                0.7,
                vec![(0.0, 0.0), (0.6, -0.1), (1.0, 0.3), (0.8, 0.9), (0.1, 0.7)],
            ),
            // A thin sliver crossing the circle twice.
            (0.0, 0.0, 1.0, vec![(-1.5, 0.1), (1.5, 0.0), (1.5, 0.2)]),
        ];
        for (cx, cy, r, poly) in cases {
            let exact = disc_polygon_overlap(cx, cy, r, &poly);
            let (approx, cell) = brute_force_polygon(cx, cy, r, &poly);
            // Only cells the region's boundary touches can be misclassified, each by at most
            // its area; a curve of length L touches at most 4 (L / c + 1) cells of side c.
            // L is at most the polygon's perimeter plus the circle's.
            let perimeter: f64 = (0..poly.len())
                .map(|k| {
                    let (a, b) = (poly[k], poly[(k + 1) % poly.len()]);
                    ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt()
                })
                .sum();
            let length = perimeter + 2.0 * PI * r;
            let tol = 4.0 * (length + cell) * cell;
            println!(
                "{exact} vs {approx}: {:.1e} (bound {tol:.1e})",
                exact - approx
            );
            assert!(
                (exact - approx).abs() < tol,
                "{exact} vs {approx} (tol {tol})"
            );
        }
    }
}
