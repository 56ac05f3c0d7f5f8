//! The distributions and multiple-testing procedures the verdict uses.
//!
//! * [`normal_upper_tail`]: `Q(z) = P(Z > z)` for a standard normal `Z`, from a Chebyshev
//!   fit of `erfc` whose relative error is below `1.2e-7` everywhere (tests check it
//!   against tabulated values and a quadrature twin); [`normal_quantile_upper`] inverts it.
//! * [`student_t_two_sided`]: the two-sided p-value of Student's `t` with `nu` degrees of
//!   freedom, through the regularised incomplete beta function (continued fraction).
//! * [`bernstein_p`]: Bernstein's inequality as a p-value for a mean of `n` i.i.d.
//!   samples bounded around their expectation: valid for any distribution, which the
//!   heavy-tailed contributions of a sampled gather need (a normal p-value would be far too
//!   small in the tails at 8 samples).
//! * [`holm_sidak`] (controls the family-wise error rate; valid under independence or
//!   positive dependence, [`holm`] under any) and [`benjamini_hochberg`] (controls the false
//!   discovery rate; under the global null, which is the case of a correct implementation,
//!   the FDR is the probability of any rejection, so it bounds the false-alarm rate too).

/// `erfc(x)` with relative error below `1.2e-7` (Chebyshev fit, Numerical Recipes' `erfcc`).
pub fn erfc(x: f64) -> f64 {
    let z = x.abs();
    let t = 1.0 / (1.0 + 0.5 * z);
    let poly = -z * z - 1.265_512_23
        + t * (1.000_023_68
            + t * (0.374_091_96
                + t * (0.096_784_18
                    + t * (-0.186_288_06
                        + t * (0.278_868_07
                            + t * (-1.135_203_98
                                + t * (1.488_515_87 + t * (-0.822_152_23 + t * 0.170_872_77))))))));
    let r = t * poly.exp();
    if x >= 0.0 { r } else { 2.0 - r }
}

/// `P(Z > z)` for a standard normal `Z`.
pub fn normal_upper_tail(z: f64) -> f64 {
    if z.is_nan() {
        return f64::NAN;
    }
    0.5 * erfc(z / std::f64::consts::SQRT_2)
}

/// The two-sided p-value `P(|Z| >= |z|)`.
pub fn normal_two_sided(z: f64) -> f64 {
    (2.0 * normal_upper_tail(z.abs())).min(1.0)
}

/// The `z` with `P(Z > z) = p`, `p` in `(0, 1)` (bisection to the tail's precision).
pub fn normal_quantile_upper(p: f64) -> f64 {
    if !(p > 0.0 && p < 1.0) {
        return f64::NAN;
    }
    let (mut lo, mut hi) = (-40.0f64, 40.0f64);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if normal_upper_tail(mid) > p {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// `ln Gamma(x)` for `x > 0` (Lanczos, 15 digits).
fn ln_gamma(x: f64) -> f64 {
    const G: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        let pi = std::f64::consts::PI;
        return (pi / (pi * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut a = G[0];
    let t = x + 7.5;
    for (k, &g) in G.iter().enumerate().skip(1) {
        a += g / (x + k as f64);
    }
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

/// The regularised incomplete beta function `I_x(a, b)`, `x` in `[0, 1]`.
pub fn incomplete_beta(a: f64, b: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    if x >= 1.0 {
        return 1.0;
    }
    let front =
        (ln_gamma(a + b) - ln_gamma(a) - ln_gamma(b) + a * x.ln() + b * (1.0 - x).ln()).exp();
    // The continued fraction converges fast for x < (a + 1) / (a + b + 2).
    if x < (a + 1.0) / (a + b + 2.0) {
        front * beta_fraction(a, b, x) / a
    } else {
        1.0 - front * beta_fraction(b, a, 1.0 - x) / b
    }
}

/// Lentz's evaluation of the incomplete beta function's continued fraction.
fn beta_fraction(a: f64, b: f64, x: f64) -> f64 {
    let tiny = 1e-300;
    let (qab, qap, qam) = (a + b, a + 1.0, a - 1.0);
    let mut c = 1.0;
    let mut d = 1.0 - qab * x / qap;
    if d.abs() < tiny {
        d = tiny;
    }
    d = 1.0 / d;
    let mut h = d;
    for m in 1..400 {
        let m = f64::from(m);
        let m2 = 2.0 * m;
        let aa = m * (b - m) * x / ((qam + m2) * (a + m2));
        d = 1.0 + aa * d;
        if d.abs() < tiny {
            d = tiny;
        }
        c = 1.0 + aa / c;
        if c.abs() < tiny {
            c = tiny;
        }
        d = 1.0 / d;
        h *= d * c;
        let aa = -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2));
        d = 1.0 + aa * d;
        if d.abs() < tiny {
            d = tiny;
        }
        c = 1.0 + aa / c;
        if c.abs() < tiny {
            c = tiny;
        }
        d = 1.0 / d;
        let del = d * c;
        h *= del;
        if (del - 1.0).abs() < 1e-15 {
            break;
        }
    }
    h
}

/// `P(|T| >= |t|)` for Student's `t` with `nu > 0` degrees of freedom.
pub fn student_t_two_sided(t: f64, nu: f64) -> f64 {
    if t.is_nan() || nu <= 0.0 {
        return f64::NAN;
    }
    if t.is_infinite() {
        return 0.0;
    }
    incomplete_beta(0.5 * nu, 0.5, nu / (nu + t * t))
}

/// The `t` with `P(|T| >= t) = p` for `nu` degrees of freedom (bisection).
pub fn student_t_quantile_two_sided(p: f64, nu: f64) -> f64 {
    if !(p > 0.0 && p < 1.0) {
        return f64::NAN;
    }
    let (mut lo, mut hi) = (0.0f64, 1e6f64);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if student_t_two_sided(mid, nu) > p {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// Bernstein's inequality as a two-sided p-value: for the mean of `n` i.i.d. samples with
/// variance `variance` and `|X - E[X]| <= bound`, `P(|mean - E| >= t) <=
/// 2 exp(-n t^2 / (2 variance + 2 bound t / 3))`, capped at 1. `t = 0` gives 1; a
/// deviation with zero variance and bound gives 0.
pub fn bernstein_p(deviation: f64, variance: f64, bound: f64, n: f64) -> f64 {
    let t = deviation.abs();
    if t.is_nan() {
        return 0.0;
    }
    if t == 0.0 {
        return 1.0;
    }
    let den = 2.0 * variance + 2.0 * bound * t / 3.0;
    if den <= 0.0 {
        return 0.0;
    }
    (2.0 * (-n * t * t / den).exp()).min(1.0)
}

/// Which pixels Holm's step-down procedure rejects at family-wise level `alpha`, with the
/// per-step threshold `threshold(alpha, m_remaining)`.
fn step_down(p: &[f64], alpha: f64, threshold: impl Fn(f64, usize) -> f64) -> Vec<bool> {
    let mut order: Vec<usize> = (0..p.len()).collect();
    order.sort_by(|&a, &b| p[a].total_cmp(&p[b]));
    let m = p.len();
    let mut reject = vec![false; m];
    for (k, &i) in order.iter().enumerate() {
        if p[i] <= threshold(alpha, m - k) {
            reject[i] = true;
        } else {
            break;
        }
    }
    reject
}

/// Holm–Šidák: reject the `k`-th smallest p-value (1-based) while
/// `p <= 1 - (1 - alpha)^(1 / (m - k + 1))`.
pub fn holm_sidak(p: &[f64], alpha: f64) -> Vec<bool> {
    step_down(p, alpha, |a, rest| -((-a).ln_1p() / rest as f64).exp_m1())
}

/// Holm (Bonferroni step-down): valid under any dependence between the tests.
pub fn holm(p: &[f64], alpha: f64) -> Vec<bool> {
    step_down(p, alpha, |a, rest| a / rest as f64)
}

/// Benjamini–Hochberg at false discovery rate `alpha`: reject the `k` smallest p-values,
/// `k` the largest with `p_(k) <= k alpha / m`.
pub fn benjamini_hochberg(p: &[f64], alpha: f64) -> Vec<bool> {
    let mut order: Vec<usize> = (0..p.len()).collect();
    order.sort_by(|&a, &b| p[a].total_cmp(&p[b]));
    let m = p.len() as f64;
    let mut last = None;
    for (k, &i) in order.iter().enumerate() {
        if p[i] <= (k + 1) as f64 * alpha / m {
            last = Some(k);
        }
    }
    let mut reject = vec![false; p.len()];
    if let Some(last) = last {
        for &i in &order[..=last] {
            reject[i] = true;
        }
    }
    reject
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normal_tail_matches_tabulated_values() {
        // Abramowitz & Stegun, table 26.1 (upper tails).
        for (z, q) in [
            (0.0, 0.5),
            (1.0, 0.158_655_253_9),
            (1.959_963_985, 0.025),
            (3.0, 1.349_898_032e-3),
            (5.0, 2.866_515_719e-7),
            (8.0, 6.220_960_574e-16),
        ] {
            let got = normal_upper_tail(z);
            assert!((got - q).abs() <= 1.3e-7 * q, "{z}: {got} vs {q}");
            assert!((normal_upper_tail(-z) - (1.0 - q)).abs() < 1e-7);
        }
    }

    #[test]
    fn normal_tail_matches_a_quadrature_of_the_density() {
        // Simpson's rule of the density from z to z + 12 (the rest is below 1e-40).
        for z in [0.3, 1.7, 2.5, 4.2] {
            let n = 20_000;
            let h = 12.0 / n as f64;
            let f = |x: f64| (-0.5 * x * x).exp() / (2.0 * std::f64::consts::PI).sqrt();
            let mut s = f(z) + f(z + 12.0);
            for k in 1..n {
                s += f(z + k as f64 * h) * if k % 2 == 1 { 4.0 } else { 2.0 };
            }
            let twin = s * h / 3.0;
            assert!((normal_upper_tail(z) - twin).abs() < 1.3e-7 * twin);
        }
        assert!((normal_quantile_upper(0.025) - 1.959_963_985).abs() < 1e-6);
    }

    #[test]
    fn student_t_matches_closed_forms() {
        // nu = 1 (Cauchy): P(|T| >= t) = 1 - 2 atan(t) / pi; nu = 2: 1 - t / sqrt(2 + t^2).
        for t in [0.2f64, 1.0, 3.0, 12.0] {
            let c = 1.0 - 2.0 * t.atan() / std::f64::consts::PI;
            assert!((student_t_two_sided(t, 1.0) - c).abs() < 1e-10);
            let two = 1.0 - t / (2.0 + t * t).sqrt();
            assert!((student_t_two_sided(t, 2.0) - two).abs() < 1e-10);
        }
        // Large nu tends to the normal.
        let p = student_t_two_sided(2.0, 1e6);
        assert!((p - normal_two_sided(2.0)).abs() < 1e-5);
        assert!((student_t_quantile_two_sided(0.05, 3.0) - 3.182_446_305).abs() < 1e-6);
    }

    #[test]
    fn corrections_reject_what_they_should() {
        let p = [0.001, 0.02, 0.03, 0.5, 0.009];
        // Holm at 0.05: 0.001 <= 0.01, 0.009 <= 0.0125, 0.02 > 0.0167: two.
        assert_eq!(holm(&p, 0.05), vec![true, false, false, false, true]);
        assert_eq!(holm_sidak(&p, 0.05), vec![true, false, false, false, true]);
        // BH at 0.05: sorted 0.001, 0.009, 0.02, 0.03, 0.5 vs 0.01, 0.02, 0.03, 0.04, 0.05:
        // the largest k with p_(k) <= k alpha / m is 4.
        assert_eq!(
            benjamini_hochberg(&p, 0.05),
            vec![true, true, true, false, true]
        );
        assert!(bernstein_p(0.0, 1.0, 1.0, 10.0) == 1.0);
        assert!(bernstein_p(1.0, 0.0, 0.0, 10.0) == 0.0);
    }
}
