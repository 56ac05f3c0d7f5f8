//! Hints: patterns in a comparison that point at a cause (a ratio of means of `pi` is a
//! missing `1/pi`).

use std::f64::consts::PI;

/// What the hints read of a comparison.
pub(super) struct Signs {
    /// `sum(candidate_mean) / sum(reference_mean)`.
    pub mean_ratio: Option<f64>,
    pub compared_pixels: usize,
    pub mean_abs_error: f64,
    /// The verdict (`false` when there is none).
    pub passed: bool,
    /// Per channel (R, G, B), the candidate's mean over the compared pixels.
    pub candidate_mean: [f64; 3],
    /// Per channel, the reference's mean.
    pub reference_mean: [f64; 3],
    /// Per channel, the sum of `abs(a - b)` over the compared pixels.
    pub channel_abs_error: [f64; 3],
    /// Compared pixels where the reference is lit (some channel above zero).
    pub lit: usize,
    /// Of those, the pixels where the candidate is exactly zero.
    pub zero_where_lit: usize,
    /// The reference's non-finite pixels inside the mask.
    pub reference_nonfinite: usize,
}

/// The hints of the [module documentation](self), one sentence each.
pub(super) fn hints(s: &Signs) -> Vec<String> {
    let mut hints = Vec::new();
    if let Some(r) = s.mean_ratio
        && s.compared_pixels > 0
        && s.mean_abs_error > 0.0
    {
        let named = [
            (
                PI,
                "pi times the reference: a missing 1/pi (the texel's Lambertian 1/pi, or the receiver's rho/pi)?",
            ),
            (1.0 / PI, "1/pi times the reference: an extra 1/pi?"),
            (
                PI * PI,
                "pi^2 times the reference: both 1/pi factors missing?",
            ),
            (
                1.0 / (PI * PI),
                "1/pi^2 times the reference: two extra 1/pi factors?",
            ),
        ];
        let mut found = false;
        for (k, text) in named {
            if (r / k - 1.0).abs() < 5e-3 {
                hints.push(format!("the candidate's mean is {r:.4} = {text}"));
                found = true;
            }
        }
        if !found && (r - 1.0).abs() < 0.02 && !s.passed {
            hints.push(format!(
                "the means agree within {:.2}% (ratio {r:.5}): not a global scale; look at \
                 where samples land (texel offset, floor versus round, the (s, t) flip) or \
                 at the weights (paper versus unbiased)",
                100.0 * (r - 1.0).abs()
            ));
        } else if !found && !s.passed {
            hints.push(format!(
                "the candidate's mean is {r:.4} times the reference's"
            ));
        }
    }
    if let Some(h) = one_channel(s) {
        hints.push(h);
    }
    let (lit, zero_where_lit) = (s.lit, s.zero_where_lit);
    if lit > 0 && zero_where_lit * 4 > lit {
        hints.push(format!(
            "the candidate is zero in {zero_where_lit} of the {lit} compared pixels where the \
             reference is lit: check the projection into the map, the behind-the-light rule \
             and the coverage"
        ));
    }
    if s.reference_nonfinite > 0 {
        hints.push(format!(
            "the reference has {} non-finite pixels, left out",
            s.reference_nonfinite
        ));
    }
    hints
}

/// The hint when one channel alone is off: its mean ratio departs from 1 by more than 0.5%
/// while the other two channels' ratios stay within a fifth of that departure; or, when the
/// comparison failed, one channel holds more than 90% of the absolute error.
fn one_channel(s: &Signs) -> Option<String> {
    if s.compared_pixels == 0 || s.mean_abs_error <= 0.0 {
        return None;
    }
    one_channel_mean(s).or_else(|| one_channel_error(s))
}

/// The error concentrated in one channel (a failed comparison only).
fn one_channel_error(s: &Signs) -> Option<String> {
    let e = s.channel_abs_error;
    let total: f64 = e.iter().sum();
    if s.passed || !(total.is_finite() && total > 0.0) {
        return None;
    }
    let worst = (0..3).max_by(|&x, &y| e[x].total_cmp(&e[y]))?;
    let share = e[worst] / total;
    if share <= 0.9 {
        return None;
    }
    Some(format!(
        "{:.1}% of the absolute error is in the {} channel: look at what is per channel (a \
         swapped or dropped channel, the albedo's or the flux's {} component, a channel's \
         format)",
        100.0 * share,
        ["R", "G", "B"][worst],
        ["R", "G", "B"][worst]
    ))
}

/// One channel's mean ratio off while the others agree.
fn one_channel_mean(s: &Signs) -> Option<String> {
    let usable = |c: usize| {
        let (a, b) = (s.candidate_mean[c], s.reference_mean[c]);
        a.is_finite() && b.is_finite() && b > 0.0
    };
    if !(0..3).all(usable) {
        return None;
    }
    let ratio = [0, 1, 2].map(|c| s.candidate_mean[c] / s.reference_mean[c]);
    let off = [0, 1, 2].map(|c| (ratio[c] - 1.0).abs());
    let worst = (0..3).max_by(|&x, &y| off[x].total_cmp(&off[y]))?;
    let others = (0..3)
        .filter(|&c| c != worst)
        .map(|c| off[c])
        .fold(0.0, f64::max);
    if off[worst] <= 5e-3 || others > off[worst] / 5.0 {
        return None;
    }
    let names = ["R", "G", "B"];
    let rest: Vec<&str> = (0..3).filter(|&c| c != worst).map(|c| names[c]).collect();
    Some(format!(
        "only the {} channel is off: its mean is {:.4} times the reference's while {} and {} \
         agree within {:.2}%: look at what is per channel (a swapped or dropped channel, the \
         albedo's or the flux's {} component, a channel's format)",
        names[worst],
        ratio[worst],
        rest[0],
        rest[1],
        100.0 * others,
        names[worst]
    ))
}
