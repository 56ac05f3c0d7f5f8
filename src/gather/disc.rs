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
        // The arc's integral (two `asin`) only where an end follows the circle: a texel
        // inside the disc needs none.
        let int_h = || big_h(q) - big_h(p);
        let len = q - p;
        let int_top = if upper_is_h { int_h() } else { y1 * len };
        let int_bottom = if lower_is_h { -int_h() } else { y0 * len };
        area += int_top - int_bottom;
    }
    area.max(0.0)
}

/// [`disc_rectangle_overlap`] for the rectangles of one row `[y0, y1]`, with the row's
/// work done once: `DiscRow::new(cx, cy, r, y0, y1).overlap(x0, x1)` is bit-identical to
/// `disc_rectangle_overlap(cx, cy, r, x0, x1, y0, y1)` for every `x0, x1`. A rectangle
/// that lies inside the disc (no cut of its edges by the circle, neither end following
/// it) takes a short path that performs the same operations as the general one on that
/// case; every other rectangle runs [`disc_rectangle_overlap`].
#[derive(Clone, Copy, Debug)]
pub struct DiscRow {
    cx: f64,
    cy: f64,
    r: f64,
    y0: f64,
    y1: f64,
    /// `y0 - cy`, `y1 - cy`.
    t0: f64,
    t1: f64,
    /// Where the circle crosses the lines `y = y0` and `y = y1` (translated), `+-x`; NaN
    /// (never a cut) where it does not.
    cuts: [f64; 4],
    /// The whole row is empty (or the input is degenerate): every overlap is 0.
    empty: bool,
    /// `max(t1, -t0, 0)^2 (1 + 2^-40)`: `h(m)^2` above it implies `h(m) >= t1, -t0`.
    clear: f64,
}

impl DiscRow {
    /// The row `[y0, y1]` against the disc of radius `r` around `(cx, cy)`.
    #[inline]
    pub fn new(cx: f64, cy: f64, r: f64, y0: f64, y1: f64) -> DiscRow {
        let (t0, t1) = (y0 - cy, y1 - cy);
        let mut cuts = [f64::NAN; 4];
        for (k, y) in [t0, t1].into_iter().enumerate() {
            if y.abs() < r {
                let x = (r * r - y * y).sqrt();
                cuts[2 * k] = -x;
                cuts[2 * k + 1] = x;
            }
        }
        DiscRow {
            cx,
            cy,
            r,
            y0,
            y1,
            t0,
            t1,
            cuts,
            empty: r <= 0.0 || y1 <= y0 || t0 >= r || t1 <= -r,
            clear: {
                let e = t1.max(-t0).max(0.0);
                e * e * (1.0 + 2f64.powi(-40))
            },
        }
    }

    /// The area of the disc inside `[x0, x1] x [y0, y1]`.
    #[inline]
    pub fn overlap(&self, x0: f64, x1: f64) -> f64 {
        if self.empty || x1 <= x0 {
            return 0.0;
        }
        let r = self.r;
        let a = (x0 - self.cx).max(-r);
        let b = (x1 - self.cx).min(r);
        if a >= b {
            return 0.0;
        }
        // NaN compares false: rows the circle does not cross have no cuts.
        let cut = self.cuts.iter().any(|&c| c > a && c < b);
        if !cut {
            // The general path with the cuts `[a, b]`: one piece. Its two tests need
            // `h(m) >= t1` and `h(m) >= -t0`; where `h(m)^2` exceeds the larger square by
            // a margin above rounding, both hold without the square root (`sqrt` is
            // correctly rounded and monotone).
            let m = 0.5 * (a + b);
            let q = (r * r - m * m).max(0.0);
            let (t0, t1) = (self.t0, self.t1);
            if q > self.clear || {
                let hm = q.sqrt();
                // As in the general path (NaN compares false there too).
                let upper_is_h = hm < t1;
                let lower_is_h = -hm > t0;
                !upper_is_h && !lower_is_h
            } {
                if t1 <= t0 {
                    return 0.0;
                }
                let len = b - a;
                let area = 0.0 + (t1 * len - t0 * len);
                return area.max(0.0);
            }
        }
        disc_rectangle_overlap(self.cx, self.cy, r, x0, x1, self.y0, self.y1)
    }

    /// The unit texels `[i, i + 1] x [y0, y1]` of columns `lo .. hi` split by their
    /// overlap with the disc, so that a sum over the row can skip the empty texels and
    /// treat the inside ones without [`DiscRow::overlap`]'s tests (see [`RowSpan`]).
    ///
    /// Both parts are decided with a margin `delta = 1e-6 r` (texel units) far above the
    /// rounding of the tests in [`DiscRow::overlap`]: a texel whose square lies beyond the
    /// disc's chord of the row by `delta` has overlap exactly 0 (either `a >= b` there, or
    /// the one piece's top `h(m)` lies below its bottom), and a texel inside every chord
    /// by `delta` takes the short path (no cut; `h(m)^2` exceeds the `clear` bound by
    /// more than `2 delta w`, `w >= 1/2`) and its overlap is [`DiscRow::inside_overlap`].
    /// Texels near either boundary stay in the rim, where `overlap` decides them exactly.
    #[inline]
    pub fn span(&self, lo: i64, hi: i64) -> RowSpan {
        let none = RowSpan {
            lo,
            inside: (lo, lo),
            hi: lo,
        };
        if self.empty || hi <= lo {
            return none;
        }
        let r = self.r;
        let delta = 1e-6 * r;
        let cx = self.cx;
        // The row's extent: the chord of the line nearer the centre, or the diameter if the
        // row holds the centre's line.
        let extent = if self.t0 <= 0.0 && self.t1 >= 0.0 {
            r
        } else if self.t0 > 0.0 {
            self.cuts[1]
        } else {
            self.cuts[3]
        };
        if extent.is_nan() {
            return none;
        }
        // Columns `i` whose texel may overlap: not `i - cx >= extent + delta` and not
        // `i + 1 - cx <= -extent - delta`, evaluated as written (from a guess near the
        // real-valued bound, then stepped until the rounded tests hold).
        let beyond_right = |i: i64| i as f64 - cx >= extent + delta;
        let beyond_left = |i: i64| (i as f64 + 1.0) - cx <= -extent - delta;
        // Guesses only: a truncating cast (NaN gives 0).
        let guess = |v: f64| v as i64;
        let first = first_true(guess(cx - extent - delta), lo, hi, |i| !beyond_left(i));
        let last = first_true(guess(cx + extent + delta), first, hi, beyond_right);
        // The inside run: both lines cross the circle and the texel lies within the
        // shorter chord by `delta` on both sides.
        let (w0, w1) = (self.cuts[1], self.cuts[3]);
        let w = w0.min(w1);
        let mut inside = (first, first);
        // (`min` ignores a NaN: both lines must cross.)
        if !w0.is_nan() && !w1.is_nan() && self.t1 > self.t0 && w > 0.5 + delta {
            let fits_left = |i: i64| i as f64 - cx >= -w + delta;
            let fits_right = |i: i64| (i as f64 + 1.0) - cx <= w - delta;
            let a = first_true(guess(cx - w + delta), first, last, fits_left);
            let b = first_true(guess(cx + w - delta), a, last, |i| !fits_right(i));
            if b > a {
                inside = (a, b);
            }
        }
        RowSpan {
            lo: first,
            inside,
            hi: last,
        }
    }

    /// The overlap of an inside texel `[x0, x0 + 1]` ([`RowSpan::inside`]): the operations
    /// of [`DiscRow::overlap`]'s short path for a texel that no cut crosses (exactly 1 for
    /// integer columns and a centre of moderate size, in general the rounded
    /// `(y1 - y0)(x1 - x0)`).
    #[inline]
    pub fn inside_overlap(&self, x0: f64) -> f64 {
        let a = x0 - self.cx;
        let b = (x0 + 1.0) - self.cx;
        let len = b - a;
        let area = 0.0 + (self.t1 * len - self.t0 * len);
        area.max(0.0)
    }
}

impl DiscRow {
    /// `Some(w)` where [`DiscRow::inside_overlap`] is the same `w` for every column of
    /// `a .. b` (integers of magnitude below 2^40): where the offsets `x0 - cx` and
    /// `x0 + 1 - cx` are exact in f64, their difference is exactly 1 and the overlap is
    /// that of column `a`. That holds when `cx` has no bits below
    /// `2^-(52 - log2 max(|x0| + 1, |cx|) - 1)`: the case of every centre from an f32 of
    /// magnitude above about 2^-14 on maps of up to 2^14 texels. `None` otherwise.
    #[inline]
    pub fn uniform_inside_overlap(&self, a: i64, b: i64) -> Option<f64> {
        let bound = (a.unsigned_abs().max(b.unsigned_abs()) + 1) as f64;
        let c = self.cx;
        if b <= a || !c.is_finite() || bound > (1u64 << 40) as f64 {
            return None;
        }
        let exact = if c == 0.0 {
            true
        } else {
            let bits = c.to_bits();
            let exponent = ((bits >> 52) & 0x7ff) as i32;
            if exponent == 0 {
                return None;
            }
            let significand = (bits & ((1u64 << 52) - 1)) | (1u64 << 52);
            // The weight of `c`'s lowest set bit, and of the results' (integers' is 1).
            let lowest = (exponent - 1075 + significand.trailing_zeros() as i32).min(0);
            // `|x0 - c|, |x0 + 1 - c| <= 2 max(bound, |c|)` must fit 53 bits above `lowest`.
            // (`2^e` from its bits; `e >= -1022` here as `lowest >= -1074`.)
            let e = 52 + lowest;
            e > -1000 && bound.max(c.abs()) < f64::from_bits(((1023 + e) as u64) << 52)
        };
        exact.then(|| self.inside_overlap(a as f64))
    }
}

/// The first `i` of `lo .. hi` where `p` holds (`hi` if none), for `p` false then true
/// over `lo .. hi`, searched from `guess`: a step or two for a good guess (a plain loop;
/// the long walks are out of line).
#[inline]
fn first_true(guess: i64, lo: i64, hi: i64, p: impl Fn(i64) -> bool) -> i64 {
    #[cold]
    #[inline(never)]
    fn walk(mut i: i64, lo: i64, hi: i64, p: &dyn Fn(i64) -> bool) -> i64 {
        while i < hi && !p(i) {
            i += 1;
        }
        while i > lo && p(i - 1) {
            i -= 1;
        }
        i
    }
    let i = guess.clamp(lo, hi);
    if i < hi && !p(i) {
        let i = i + 1;
        if i < hi && !p(i) {
            walk(i, lo, hi, &p)
        } else {
            i
        }
    } else if i > lo && p(i - 1) {
        let i = i - 1;
        if i > lo && p(i - 1) {
            walk(i, lo, hi, &p)
        } else {
            i
        }
    } else {
        i
    }
}

/// A row's columns split by [`DiscRow::span`]: the texels of columns outside `lo .. hi`
/// have overlap 0; those of `inside.0 .. inside.1` (within `lo .. hi`) have the overlap
/// [`DiscRow::inside_overlap`]; the rest (the rim) need [`DiscRow::overlap`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RowSpan {
    /// The first column that may overlap the disc.
    pub lo: i64,
    /// The columns wholly inside the disc (empty: `inside.0 == inside.1`).
    pub inside: (i64, i64),
    /// One past the last column that may overlap the disc.
    pub hi: i64,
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

/// The density `(a q + b)^-3` over the plane, with `q` the first coordinate (`along_y`
/// false) or the second (`along_y` true): how many texels of a neighbouring cube face lie
/// in a unit area of the home face's extended plane (see [`crate::gather::cube`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InverseCube {
    /// Whether `q` is the second coordinate.
    pub along_y: bool,
    /// The slope `a` (per unit of `q`); must not be zero.
    pub a: f64,
    /// The offset `b`.
    pub b: f64,
}

impl InverseCube {
    /// `a q + b` at `(x, y)`.
    fn w(&self, x: f64, y: f64) -> f64 {
        self.a * if self.along_y { y } else { x } + self.b
    }
}

/// The part of a polygon edge inside the disc, in [`disc_polygon_inverse_cube`].
#[derive(Clone, Copy)]
struct Piece {
    start: (f64, f64),
    end: (f64, f64),
    /// Whether it starts on the circle (the boundary enters the disc there).
    enters: bool,
    /// Whether it ends on the circle (the boundary leaves the disc there).
    leaves: bool,
}

/// Gauss–Legendre nodes and weights, 8 points on `[-1, 1]` (positive half; symmetric).
const GAUSS_8: [(f64, f64); 4] = [
    (0.183_434_642_495_649_8, 0.362_683_783_378_362),
    (0.525_532_409_916_329, 0.313_706_645_877_887_3),
    (0.796_666_477_413_626_7, 0.222_381_034_453_374_5),
    (0.960_289_856_497_536_3, 0.101_228_536_290_376_3),
];

/// The integral of `density` over `{|p - c| <= r} n P` for a convex polygon `P` (vertices
/// in either winding) on which `a q + b > 0`, in f64.
///
/// Green's theorem over the boundary of the intersection: the pieces of the polygon's
/// edges inside the disc, in closed form (along `x`: `int F(x) dy` with
/// `F = -1 / (2 a w^2)`, over a segment `-dy / (2 a w0 w1)`; along `y`: `dx / (2 a w0 w1)`),
/// and the arcs of the circle inside the polygon (from where the boundary leaves the disc
/// to where it re-enters it, counter-clockwise) by Gauss–Legendre quadrature, 8 points per
/// eleventh of a quarter turn at most: the integrand is analytic there, its poles (`w = 0`)
/// outside the polygon, so the quadrature error is at the level of f64 rounding for the
/// texel-sized arcs of the cube gather (a test checks it against a brute-force sum).
pub fn disc_polygon_inverse_cube(
    cx: f64,
    cy: f64,
    r: f64,
    polygon: &[(f64, f64)],
    density: InverseCube,
) -> f64 {
    if polygon.len() < 3 || r <= 0.0 || density.a == 0.0 {
        return 0.0;
    }
    let doubled: f64 = (0..polygon.len())
        .map(|k| {
            let (p, q) = (polygon[k], polygon[(k + 1) % polygon.len()]);
            p.0 * q.1 - p.1 * q.0
        })
        .sum();
    if doubled == 0.0 || !doubled.is_finite() {
        return 0.0;
    }
    let mut vertices = polygon.to_vec();
    if doubled < 0.0 {
        vertices.reverse();
    }
    let (a, along_y) = (density.a, density.along_y);
    let segment = |p: (f64, f64), q: (f64, f64)| {
        let (w0, w1) = (density.w(p.0, p.1), density.w(q.0, q.1));
        if along_y {
            (q.0 - p.0) / (2.0 * a * w0 * w1)
        } else {
            -(q.1 - p.1) / (2.0 * a * w0 * w1)
        }
    };
    let arc = |theta0: f64, dtheta: f64| {
        let pieces = (dtheta / (std::f64::consts::FRAC_PI_2 / 11.0))
            .ceil()
            .max(1.0);
        let h = dtheta / pieces;
        let mut sum = 0.0;
        for k in 0..pieces as usize {
            let mid = theta0 + (k as f64 + 0.5) * h;
            for &(x, g) in &GAUSS_8 {
                for theta in [mid - 0.5 * h * x, mid + 0.5 * h * x] {
                    let (cos, sin) = (theta.cos(), theta.sin());
                    let w = density.w(cx + r * cos, cy + r * sin);
                    let f = if along_y {
                        -r * sin / (2.0 * a * w * w)
                    } else {
                        -r * cos / (2.0 * a * w * w)
                    };
                    sum += g * 0.5 * h * f;
                }
            }
        }
        sum
    };
    // The pieces of the edges inside the disc.
    let mut pieces: Vec<Piece> = Vec::new();
    for k in 0..vertices.len() {
        let (p, q) = (vertices[k], vertices[(k + 1) % vertices.len()]);
        let (ax, ay) = (p.0 - cx, p.1 - cy);
        let (dx, dy) = (q.0 - p.0, q.1 - p.1);
        let qa = dx * dx + dy * dy;
        if qa <= 0.0 {
            continue;
        }
        let qb = ax * dx + ay * dy;
        let qc = ax * ax + ay * ay - r * r;
        let disc = qb * qb - qa * qc;
        if disc <= 0.0 {
            continue;
        }
        let root = disc.sqrt();
        let t1 = ((-qb - root) / qa).max(0.0);
        let t2 = ((-qb + root) / qa).min(1.0);
        if t2 <= t1 {
            continue;
        }
        let at = |t: f64| (p.0 + dx * t, p.1 + dy * t);
        pieces.push(Piece {
            start: at(t1),
            end: at(t2),
            enters: t1 > 0.0,
            leaves: t2 < 1.0,
        });
    }
    if pieces.is_empty() {
        // No edge reaches into the disc: the disc lies inside the polygon, or they are
        // apart.
        let inside = (0..vertices.len()).all(|k| {
            let (p, q) = (vertices[k], vertices[(k + 1) % vertices.len()]);
            (q.0 - p.0) * (cy - p.1) - (q.1 - p.1) * (cx - p.0) >= 0.0
        });
        return if inside {
            arc(0.0, std::f64::consts::TAU)
        } else {
            0.0
        };
    }
    let mut total = 0.0;
    for k in 0..pieces.len() {
        let Piece {
            start, end, leaves, ..
        } = pieces[k];
        total += segment(start, end);
        let Piece {
            start: next,
            enters,
            ..
        } = pieces[(k + 1) % pieces.len()];
        if leaves || enters {
            let (ex, ey) = (end.0 - cx, end.1 - cy);
            let (nx, ny) = (next.0 - cx, next.1 - cy);
            let mut angle = (ex * ny - ey * nx).atan2(ex * nx + ey * ny);
            if angle < 0.0 {
                // Counter-clockwise from `end` to `next`; a tiny negative angle is the
                // same point seen through rounding.
                angle = if angle > -1e-12 {
                    0.0
                } else {
                    angle + std::f64::consts::TAU
                };
            }
            if angle > 0.0 {
                total += arc(ey.atan2(ex), angle);
            }
        }
    }
    total.max(0.0)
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

    /// The twin of [`disc_polygon_inverse_cube`] along `x`: the midpoint rule over `x` of the
    /// exact chord of `P n D` at `x` times the density, on 400000 strips.
    fn inverse_cube_by_strips(
        cx: f64,
        cy: f64,
        r: f64,
        poly: &[(f64, f64)],
        a: f64,
        b: f64,
    ) -> f64 {
        let x0 = poly
            .iter()
            .map(|p| p.0)
            .fold(f64::MAX, f64::min)
            .max(cx - r);
        let x1 = poly
            .iter()
            .map(|p| p.0)
            .fold(f64::MIN, f64::max)
            .min(cx + r);
        if x1 <= x0 {
            return 0.0;
        }
        let n = 400_000;
        let h = (x1 - x0) / n as f64;
        let mut sum = 0.0;
        for k in 0..n {
            let x = x0 + (k as f64 + 0.5) * h;
            // The polygon's interval at x: its edges crossing the vertical line.
            let (mut lo, mut hi) = (f64::MAX, f64::MIN);
            for e in 0..poly.len() {
                let (p, q) = (poly[e], poly[(e + 1) % poly.len()]);
                if (p.0 <= x && x <= q.0) || (q.0 <= x && x <= p.0) {
                    if p.0 == q.0 {
                        (lo, hi) = (lo.min(p.1.min(q.1)), hi.max(p.1.max(q.1)));
                    } else {
                        let y = p.1 + (q.1 - p.1) * (x - p.0) / (q.0 - p.0);
                        (lo, hi) = (lo.min(y), hi.max(y));
                    }
                }
            }
            let half = (r * r - (x - cx).powi(2)).max(0.0).sqrt();
            let len = (hi.min(cy + half) - lo.max(cy - half)).max(0.0);
            sum += len * (a * x + b).powi(-3) * h;
        }
        sum
    }

    #[test]
    fn inverse_cube_over_a_rectangle_inside_the_disc_is_its_closed_form() {
        // int_x0^x1 (a x + b)^-3 dx = (w0^-2 - w1^-2) / (2 a), times the height.
        let (a, b) = (0.25, -1.0);
        let rect = [(5.0, 1.0), (7.5, 1.0), (7.5, 1.4), (5.0, 1.4)];
        let w = |x: f64| a * x + b;
        let exact = 0.4 * (w(5.0).powi(-2) - w(7.5).powi(-2)) / (2.0 * a);
        for along_y in [false, true] {
            // Along y: the same rectangle with its coordinates swapped.
            let poly: Vec<(f64, f64)> = rect
                .iter()
                .map(|&(x, y)| if along_y { (y, x) } else { (x, y) })
                .collect();
            let (cx, cy) = if along_y { (1.2, 6.0) } else { (6.0, 1.2) };
            let d = InverseCube { along_y, a, b };
            let got = disc_polygon_inverse_cube(cx, cy, 10.0, &poly, d);
            assert!((got - exact).abs() < 1e-14 * exact, "{got} vs {exact}");
        }
    }

    #[test]
    fn inverse_cube_over_a_disc_inside_the_polygon_is_the_disc_integral() {
        // The disc lies inside the polygon: the arcs alone (a full turn); twin: the 1D
        // integral over x = cx + r sin(phi) of the chord 2 r cos(phi), Simpson's rule.
        let (cx, cy, r, a, b) = (7.0, 3.0, 1.5, -0.5, 5.0);
        let poly = [(4.0, 0.0), (9.5, 0.5), (9.0, 6.0), (4.5, 5.5)];
        let got = disc_polygon_inverse_cube(
            cx,
            cy,
            r,
            &poly,
            InverseCube {
                along_y: false,
                a,
                b,
            },
        );
        let n = 20_000;
        let h = PI / n as f64;
        let f =
            |phi: f64| 2.0 * r * r * phi.cos().powi(2) * (a * (cx + r * phi.sin()) + b).powi(-3);
        let mut simpson = f(-PI / 2.0) + f(PI / 2.0);
        for k in 1..n {
            simpson += f(-PI / 2.0 + k as f64 * h) * if k % 2 == 1 { 4.0 } else { 2.0 };
        }
        let twin = simpson * h / 3.0;
        assert!((got - twin).abs() < 1e-12 * twin, "{got} vs {twin}");
    }

    #[test]
    fn inverse_cube_agrees_with_strips_on_polygons_crossing_the_circle() {
        // Projected-texel-like quadrilaterals beyond a face edge (w = x / 8 - 1 >= 1 there),
        // cut by the circle in every way: one arc, two arcs, a vertex inside, a sliver.
        let (a, b) = (1.0 / 8.0, -1.0);
        type Case = (f64, f64, f64, Vec<(f64, f64)>);
        let cases: Vec<Case> = vec![
            (
                15.0,
                4.0,
                2.5,
                vec![(16.0, 3.0), (17.2, 3.1), (17.5, 4.6), (16.1, 4.4)],
            ),
            (
                15.0,
                4.0,
                2.0,
                vec![(16.0, 2.0), (18.0, 2.0), (18.0, 6.0), (16.0, 6.0)],
            ),
            (14.0, 4.0, 3.1, vec![(16.0, 3.5), (17.5, 3.6), (17.0, 4.5)]),
            (
                10.0,
                4.0,
                6.5,
                vec![(16.0, 0.0), (16.6, 0.0), (16.6, 9.0), (16.0, 9.0)],
            ),
            (
                16.5,
                4.0,
                0.3,
                vec![(16.0, 3.0), (17.5, 3.0), (17.5, 5.0), (16.0, 5.0)],
            ),
        ];
        for (cx, cy, r, poly) in cases {
            let twin = inverse_cube_by_strips(cx, cy, r, &poly, a, b);
            let got = disc_polygon_inverse_cube(
                cx,
                cy,
                r,
                &poly,
                InverseCube {
                    along_y: false,
                    a,
                    b,
                },
            );
            // Reversed winding and the transposed problem along y give the same value.
            let reversed: Vec<_> = poly.iter().rev().copied().collect();
            let rev = disc_polygon_inverse_cube(
                cx,
                cy,
                r,
                &reversed,
                InverseCube {
                    along_y: false,
                    a,
                    b,
                },
            );
            let transposed: Vec<_> = poly.iter().map(|&(x, y)| (y, x)).collect();
            let tr = disc_polygon_inverse_cube(
                cy,
                cx,
                r,
                &transposed,
                InverseCube {
                    along_y: true,
                    a,
                    b,
                },
            );
            println!("{got} vs strips {twin}: {:.1e}", (got - twin) / twin);
            // The strips' midpoint rule errs by O(h^1.5) at the circle's tangent strips and
            // O(h^2) at kinks: under 1e-7 relative for these sizes.
            assert!((got - twin).abs() < 1e-7 * twin, "{got} vs {twin}");
            assert!((got - rev).abs() < 1e-14 * got && (got - tr).abs() < 1e-13 * got);
        }
    }

    #[test]
    fn row_spans_hold_what_they_claim() {
        // Outside the span the overlap is 0; inside the inside run it is `inside_overlap`
        // (and exactly 1 for these centres); random discs, with centres on texel edges and
        // radii putting the circle through texel corners.
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let (mut inside, mut rim) = (0usize, 0usize);
        for case in 0..600 {
            let r = match case % 6 {
                0 => 0.2 + 3.0 * next(),
                1 => 5.0 + 60.0 * next(),
                2 => 0.5,
                3 => 5.0, // through the corners (3, 4) and (4, 3)
                4 => f64::from(2f32.sqrt() * 7.0),
                _ => 25.6f32.into(),
            };
            let centre = |v: f64| -> f64 {
                match case % 3 {
                    0 => (v.round() as f32).into(),
                    _ => (v as f32).into(),
                }
            };
            let (cx, cy) = (centre(64.0 * next() - 8.0), centre(64.0 * next() - 8.0));
            let (lo, hi) = (-80, 150);
            for j in -80..150 {
                let row = DiscRow::new(cx, cy, r, j as f64, j as f64 + 1.0);
                let span = row.span(lo, hi);
                assert!(
                    lo <= span.lo && span.lo <= span.inside.0 && span.inside.0 <= span.inside.1
                );
                assert!(span.inside.1 <= span.hi.max(span.lo) && span.hi <= hi);
                for i in lo..hi {
                    let x0 = i as f64;
                    let a = row.overlap(x0, x0 + 1.0);
                    if i < span.lo || i >= span.hi {
                        assert_eq!(a.to_bits(), 0f64.to_bits(), "{cx} {cy} {r} {i} {j}");
                    } else if i >= span.inside.0 && i < span.inside.1 {
                        assert_eq!(a.to_bits(), row.inside_overlap(x0).to_bits());
                        assert_eq!(a, 1.0);
                        inside += 1;
                    } else {
                        rim += 1;
                    }
                }
            }
        }
        // The rim is a thin ring: most overlapping texels take the inside run.
        assert!(inside > 5 * rim, "{inside} inside, {rim} rim");
        // Degenerate rows: empty spans.
        let row = DiscRow::new(0.5, 0.5, 0.0, 0.0, 1.0);
        assert_eq!(row.span(-4, 4).hi, row.span(-4, 4).lo);
        let row = DiscRow::new(0.5, 0.5, 2.0, 5.0, 6.0);
        assert_eq!(row.span(-4, 4).hi, row.span(-4, 4).lo);
    }

    #[test]
    fn uniform_inside_overlaps_are_every_columns() {
        let mut state = 0x1234_5678_9abc_def1u64;
        let mut next = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut uniform = 0;
        for case in 0..3000 {
            let scale = [1e-12, 1e-6, 1e-3, 0.1, 1.0, 100.0, 3e4, 1e7, 1e12][case % 9];
            let sign = if case % 2 == 0 { 1.0 } else { -1.0 };
            let cx = f64::from((sign * scale * next()) as f32);
            let cx = if case % 5 == 0 {
                cx
            } else {
                cx + 1e-9 * next()
            };
            let cy: f64 = ((256.0 * next()) as f32).into();
            let row = DiscRow::new(cx, cy, 1e3, cy.floor(), cy.floor() + 1.0);
            let a = (cx.floor() as i64).clamp(-(1 << 20), 1 << 20) - 600;
            let b = a + 1200;
            if let Some(w) = row.uniform_inside_overlap(a, b) {
                uniform += 1;
                for i in a..b {
                    assert_eq!(
                        row.inside_overlap(i as f64).to_bits(),
                        w.to_bits(),
                        "{cx} {i}"
                    );
                }
            }
        }
        assert!(uniform > 1000, "{uniform}");
    }

    #[test]
    fn row_overlaps_are_the_rectangle_overlaps_to_the_bit() {
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut inside = 0;
        for case in 0..400 {
            let r = match case % 4 {
                0 => 0.3 + 3.0 * next(),
                1 => 5.0 + 40.0 * next(),
                2 => 0.5,
                _ => 25.6,
            };
            let (cx, cy) = (64.0 * next() - 8.0, 64.0 * next() - 8.0);
            let j0 = (cy - r).floor() as i64 - 1;
            let i0 = (cx - r).floor() as i64 - 1;
            let span = (2.0 * r).ceil() as i64 + 3;
            for j in j0..j0 + span {
                let row = DiscRow::new(cx, cy, r, j as f64, j as f64 + 1.0);
                for i in i0..i0 + span {
                    let (x0, x1) = (i as f64, i as f64 + 1.0);
                    let a = disc_rectangle_overlap(cx, cy, r, x0, x1, j as f64, j as f64 + 1.0);
                    let b = row.overlap(x0, x1);
                    assert_eq!(a.to_bits(), b.to_bits(), "{cx} {cy} {r} {i} {j}");
                    inside += usize::from(a == 1.0);
                }
            }
        }
        assert!(inside > 1000);
        // Degenerate input: zero radius, empty rectangles.
        let row = DiscRow::new(0.0, 0.0, 0.0, 0.0, 1.0);
        assert_eq!(row.overlap(0.0, 1.0), 0.0);
        let row = DiscRow::new(0.0, 0.0, 2.0, 0.0, 1.0);
        assert_eq!(row.overlap(1.0, 1.0), 0.0);
        assert_eq!(row.overlap(3.0, 4.0), 0.0);
    }
}
