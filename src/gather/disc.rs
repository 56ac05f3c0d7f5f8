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
}
