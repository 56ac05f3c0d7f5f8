//! The tests of candidate frames against the exact moments, and the verdict.
//!
//! `F` candidate frames of `K` samples each, every one a full image with its own
//! (independent) pattern; their per-pixel mean `m` is tested. Under a correct
//! implementation with i.i.d. samples, `m` has the expectation `E` and the variance
//! `Var[X] / (K F)` ([`crate::conform::moments`]); stratified, low-discrepancy and
//! blue-noise patterns have less variance, so every test below is conservative for them.
//! The level `alpha` is split in two (Bonferroni), so that a correct implementation fails
//! with probability at most `alpha`:
//!
//! 1. **Per pixel** (`alpha / 2`): for each channel, Bernstein's bound
//!    (`stats::bernstein_p`) with the variance above and the sample's range
//!    `[0, bound]` gives a p-value valid for any distribution of the samples (normal
//!    p-values are far too small in the tails of the gather's heavy-tailed contributions at
//!    8 samples); a pixel's p-value is three times its smallest channel's (Bonferroni over
//!    channels); the pixels' p-values go through Benjamini–Hochberg (default) or
//!    Holm–Šidák, or Holm for a pattern shared by all pixels (valid under any dependence).
//!    A deviation within the f32 summation's error bound `(K + 4) 2^-24 |E|` is not counted.
//! 2. **Global** (`alpha / 2`): the candidate's scale against the expectation, estimated
//!    with inverse-variance weights ([`GlobalTest::ratio`]; a plain image sum would be
//!    dominated by the noisiest pixels). With a per-pixel pattern the pixels' errors are
//!    independent and the estimate's variance is bounded by `sum_pixels (sum_c E_c / s_c)^2
//!    / A^2` (the channels of one sample bounded as perfectly correlated); it catches a 1%
//!    scale error that no pixel shows. With one pattern shared by all pixels the pixels' errors move together,
//!    so the variance comes from the frames (Student's `t` with `F - 1` degrees of freedom
//!    on the frames' ratios), and with one frame the global test cannot judge (it says so
//!    and does not count).
//!
//! With two or more frames the per-pixel variance is also estimated from the frames and
//! compared with the model; a ratio well below 1 is expected of a stratified pattern, well
//! above 1 means the samples are fewer or noisier than `--samples` says.

use glam::Vec3;

use crate::conform::moments::PixelMoments;
use crate::conform::stats;
use crate::image::Image;

/// The multiple-testing correction over pixels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Correction {
    /// Benjamini–Hochberg (false discovery rate); the default.
    BenjaminiHochberg,
    /// Holm–Šidák (family-wise error rate).
    HolmSidak,
}

impl Correction {
    /// The name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Correction::BenjaminiHochberg => "bh",
            Correction::HolmSidak => "holm-sidak",
        }
    }
}

/// How the candidate's pattern is shared between pixels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PatternSharing {
    /// Each pixel has its own pattern or rotation (independent errors); the default.
    PerPixel,
    /// One pattern for all pixels (errors correlated across the image).
    Shared,
}

impl PatternSharing {
    /// The name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            PatternSharing::PerPixel => "per-pixel",
            PatternSharing::Shared => "shared",
        }
    }
}

/// What the tests are told about the candidate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TestOptions {
    /// Samples per pixel per frame, `K` (no default: the candidate's own count).
    pub samples: u32,
    /// The false-alarm rate of the whole verdict. Default 0.01.
    pub alpha: f64,
    /// The correction over pixels. Default Benjamini–Hochberg.
    pub correction: Correction,
    /// How the pattern is shared. Default per pixel.
    pub pattern: PatternSharing,
}

impl Default for TestOptions {
    fn default() -> Self {
        TestOptions {
            samples: 1,
            alpha: 0.01,
            correction: Correction::BenjaminiHochberg,
            pattern: PatternSharing::PerPixel,
        }
    }
}

/// The global test's result.
#[derive(Clone, Debug, PartialEq)]
pub struct GlobalTest {
    /// The candidate's scale relative to the expectation, `1 + B / A` with
    /// `A = sum E^2 / s^2`, `B = sum E (m - E) / s^2` over pixels and channels (`s^2` the
    /// frame mean's variance): the inverse-variance weighted (minimum-variance linear)
    /// estimate of a uniform scale error.
    pub ratio: f64,
    /// The standard error of `ratio` (NaN where it cannot be estimated).
    pub standard_error: f64,
    /// `(ratio - 1) / standard_error`.
    pub z: f64,
    /// The two-sided p-value (NaN where not judged).
    pub p: f64,
    /// Where the variance came from: `"model"` or `"frames"`, or `"none"`.
    pub variance_from: &'static str,
    /// Whether the test counts toward the verdict.
    pub judged: bool,
    /// Whether it rejects (only when judged).
    pub rejects: bool,
}

/// The frames' own variance against the model's (two or more frames).
#[derive(Clone, Debug, PartialEq)]
pub struct FrameVariance {
    /// Mean over pixels and channels of (frames' sample variance) / (model variance of one
    /// frame).
    pub ratio: f64,
    /// Its standard error (from the spread of the per-pixel ratios).
    pub standard_error: f64,
    /// Whether the two disagree (more than four standard errors).
    pub disagree: bool,
}

/// Everything the tests found.
#[derive(Clone, Debug)]
pub struct Outcome {
    /// Candidate frames tested.
    pub frames: usize,
    /// Pixels tested (covered ones).
    pub pixels_tested: usize,
    /// Covered pixels whose candidate value is not finite (each fails).
    pub non_finite_pixels: usize,
    /// Pixels the per-pixel test rejects (non-finite ones included).
    pub failing_pixels: usize,
    /// The smallest per-pixel p-value.
    pub min_p: f64,
    /// The per-pixel level (`alpha / 2`).
    pub pixel_alpha: f64,
    /// The correction actually used (`"bh"`, `"holm-sidak"` or `"holm"`).
    pub correction: &'static str,
    /// The global test.
    pub global: GlobalTest,
    /// The frames' variance, with two or more frames.
    pub frame_variance: Option<FrameVariance>,
    /// Per pixel, the signed `z` of its channel of largest `|z|` (NaN where not tested).
    pub z: Vec<f32>,
    /// Per pixel, its p-value (NaN where not tested).
    pub p: Vec<f32>,
    /// Per pixel, whether it fails.
    pub failing: Vec<bool>,
    /// The mean candidate and the mean expectation over tested pixels.
    pub means: (Vec3, Vec3),
    /// The plain ratio of the candidate's image sum to the expectation's (informative;
    /// the global test uses the weighted [`GlobalTest::ratio`]).
    pub plain_ratio: f64,
}

impl Outcome {
    /// Whether the candidate passes: no failing pixel and the global test (where judged)
    /// does not reject.
    pub fn passed(&self) -> bool {
        self.failing_pixels == 0 && !self.global.rejects
    }
}

/// Runs the tests of the [module documentation](self) on `frames` (each the size of
/// `moments`; the caller checks) with `options`.
pub fn evaluate(moments: &PixelMoments, frames: &[Image], options: &TestOptions) -> Outcome {
    let nf = frames.len();
    let k = f64::from(options.samples.max(1));
    let n_total = k * nf as f64;
    let pixel_alpha = 0.5 * options.alpha;
    let global_alpha = 0.5 * options.alpha;
    let npix = moments.mean.len();
    let rounding = (k + 4.0) * f64::from(f32::EPSILON) * 0.5;
    let mut z = vec![f32::NAN; npix];
    let mut p = vec![f32::NAN; npix];
    let mut p_tested = Vec::new();
    let mut tested_index = Vec::new();
    let mut non_finite = 0;
    let (mut sum_m, mut sum_e) = (0.0f64, 0.0f64);
    // The inverse-variance weighted scale: A = sum E^2 / s^2, B = sum E (m - E) / s^2,
    // V = sum_pixels (sum_c E_c / s_c)^2 >= Var[B] (channels bounded as fully correlated).
    let (mut a_sum, mut b_sum, mut v_sum) = (0.0f64, 0.0f64, 0.0f64);
    let mut frame_b = vec![0.0f64; nf];
    let (mut mean_c, mut mean_e) = ([0.0f64; 3], [0.0f64; 3]);
    let mut ratios = Vec::new();
    for i in 0..npix {
        if !moments.covered[i] {
            continue;
        }
        let vals: Vec<Vec3> = frames.iter().map(|f| f.pixels[i]).collect();
        let e = moments.mean[i];
        let var = moments.variance[i];
        let bound = moments.bound[i];
        tested_index.push(i);
        if vals.iter().any(|v| !v.is_finite()) {
            non_finite += 1;
            p[i] = 0.0;
            z[i] = f32::NAN;
            p_tested.push(0.0);
            continue;
        }
        let mut best_p = 1.0f64;
        let mut best_z = 0.0f64;
        let mut snr_sum = 0.0;
        for c in 0..3 {
            let m = vals.iter().map(|v| f64::from(v[c])).sum::<f64>() / nf as f64;
            sum_m += m;
            sum_e += e[c];
            mean_c[c] += m;
            mean_e[c] += e[c];
            let dev = m - e[c];
            let slack = rounding * e[c].abs();
            // The frame mean's variance, with the f32 arithmetic's error as a floor.
            let s2 = var[c] / n_total + slack * slack;
            if s2 > 0.0 && e[c] != 0.0 {
                a_sum += e[c] * e[c] / s2;
                b_sum += e[c] * dev / s2;
                snr_sum += e[c].abs() / s2.sqrt();
                let s2_frame = var[c] / k + slack * slack;
                for (f, v) in vals.iter().enumerate() {
                    frame_b[f] += e[c] * (f64::from(v[c]) - e[c]) / s2_frame;
                }
            }
            let dev_eff = (dev.abs() - slack).max(0.0);
            let sd = (var[c] / n_total).sqrt();
            let zc = if dev_eff == 0.0 {
                0.0
            } else if sd > 0.0 {
                dev.signum() * dev_eff / sd
            } else {
                dev.signum() * f64::INFINITY
            };
            let range = (bound[c] - e[c]).max(e[c]).max(0.0);
            let pc = stats::bernstein_p(dev_eff, var[c], range, n_total);
            if pc < best_p {
                best_p = pc;
            }
            if zc.abs() > best_z.abs() || best_z.is_nan() {
                best_z = zc;
            }
            if nf >= 2 && var[c] > 0.0 {
                let s2 = vals
                    .iter()
                    .map(|v| (f64::from(v[c]) - m).powi(2))
                    .sum::<f64>()
                    / (nf - 1) as f64;
                ratios.push(s2 / (var[c] / k));
            }
        }
        v_sum += snr_sum * snr_sum;
        let pp = (3.0 * best_p).min(1.0);
        p[i] = pp as f32;
        z[i] = best_z as f32;
        p_tested.push(pp);
    }
    let (reject, correction) = match (options.pattern, options.correction) {
        (PatternSharing::Shared, _) => (stats::holm(&p_tested, pixel_alpha), "holm"),
        (_, Correction::HolmSidak) => (stats::holm_sidak(&p_tested, pixel_alpha), "holm-sidak"),
        (_, Correction::BenjaminiHochberg) => {
            (stats::benjamini_hochberg(&p_tested, pixel_alpha), "bh")
        }
    };
    let mut failing = vec![false; npix];
    for (&i, &r) in tested_index.iter().zip(&reject) {
        failing[i] = r;
    }
    let failing_pixels = reject.iter().filter(|&&r| r).count();
    let min_p = p_tested.iter().copied().fold(1.0, f64::min);

    let plain_ratio = if sum_e > 0.0 { sum_m / sum_e } else { f64::NAN };
    let ratio = if a_sum > 0.0 {
        1.0 + b_sum / a_sum
    } else {
        f64::NAN
    };
    let global = if non_finite > 0 || a_sum <= 0.0 {
        GlobalTest {
            ratio,
            standard_error: f64::NAN,
            z: f64::NAN,
            p: f64::NAN,
            variance_from: "none",
            judged: false,
            rejects: false,
        }
    } else if options.pattern == PatternSharing::PerPixel {
        let se = v_sum.sqrt() / a_sum;
        let zg = (ratio - 1.0) / se;
        let pg = stats::normal_two_sided(zg);
        GlobalTest {
            ratio,
            standard_error: se,
            z: zg,
            p: pg,
            variance_from: "model",
            judged: true,
            rejects: pg <= global_alpha,
        }
    } else if nf >= 2 {
        // Each frame's weighted scale (its own weights use one frame's variance, which
        // scales every weight alike and leaves the estimate unchanged).
        let a_frame = a_sum * n_total / k;
        let r: Vec<f64> = frame_b.iter().map(|b| 1.0 + b / a_frame).collect();
        let mean = r.iter().sum::<f64>() / nf as f64;
        let s2 = r.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (nf - 1) as f64;
        let se = (s2 / nf as f64).sqrt();
        let t = (mean - 1.0) / se;
        let pg = stats::student_t_two_sided(t, (nf - 1) as f64);
        GlobalTest {
            ratio,
            standard_error: se,
            z: t,
            p: pg,
            variance_from: "frames",
            judged: true,
            rejects: pg <= global_alpha,
        }
    } else {
        GlobalTest {
            ratio,
            standard_error: f64::NAN,
            z: f64::NAN,
            p: f64::NAN,
            variance_from: "none",
            judged: false,
            rejects: false,
        }
    };
    let frame_variance = (nf >= 2 && !ratios.is_empty()).then(|| {
        let n = ratios.len() as f64;
        let mean = ratios.iter().sum::<f64>() / n;
        let var = ratios.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0).max(1.0);
        let se = (var / n).sqrt();
        FrameVariance {
            ratio: mean,
            standard_error: se,
            disagree: (mean - 1.0).abs() > 4.0 * se,
        }
    });
    let tested = tested_index.len().max(1) as f64;
    Outcome {
        plain_ratio,
        frames: nf,
        pixels_tested: tested_index.len(),
        non_finite_pixels: non_finite,
        failing_pixels,
        min_p,
        pixel_alpha,
        correction,
        global,
        frame_variance,
        z,
        p,
        failing,
        means: (
            Vec3::new(
                (mean_c[0] / tested) as f32,
                (mean_c[1] / tested) as f32,
                (mean_c[2] / tested) as f32,
            ),
            Vec3::new(
                (mean_e[0] / tested) as f32,
                (mean_e[1] / tested) as f32,
                (mean_e[2] / tested) as f32,
            ),
        ),
    }
}
