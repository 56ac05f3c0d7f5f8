//! Measuring a candidate against a reference over the selected pixels: which pixels were
//! compared, the means, the error metrics, the per-pixel tolerance, and per pixel what the
//! error map draws ([`measure`]); the hints' figures beside them.

use super::{CompareOptions, Coverage, ErrorMap, Errors, Means, NonFinite, OverTolerance};
use crate::error::Result;
use crate::image::Image;
use crate::study::metrics;

/// What [`measure`] found: the report's groups, and the figures only the hints read.
pub(super) struct Measurement {
    pub coverage: Coverage,
    pub means: Means,
    pub errors: Errors,
    pub over: OverTolerance,
    pub map: ErrorMap,
    /// Per channel, the sum of `abs(a - b)` over the compared pixels.
    pub channel_abs_error: [f64; 3],
    /// Compared pixels where the reference has light.
    pub lit: usize,
    /// Of those, the pixels where the candidate is exactly black.
    pub zero_where_lit: usize,
}

/// Measures `a` (the candidate) against `b` (the reference) over the pixels `selected`
/// (the mask's, or every pixel), with the options' `eps`, tolerance and number of
/// locations. The sizes and options were checked by the caller.
pub(super) fn measure(
    a: &Image,
    b: &Image,
    selected: Vec<bool>,
    options: &CompareOptions,
) -> Result<Measurement> {
    let n = selected.len();
    let mask = options.mask.as_deref();
    let tol = options.pixel_tolerance;
    let relative_mse = metrics::relative_mse(a, b, options.eps, mask)?;
    let compared_pixels = metrics::used_pixels(a, b, mask)?;
    let max_abs_error = metrics::max_abs_error(a, b, mask)?;
    let mean_error = metrics::mean_error(a, b, mask)?;
    let mean_abs_error = metrics::mean_abs_error(a, b, mask)?;
    let rmse = metrics::rmse(a, b, mask)?;
    // Means over the compared pixels only (finite in both), so that they are comparable.
    let compared: Vec<bool> = (0..n)
        .map(|k| selected[k] && a.pixels[k].is_finite() && b.pixels[k].is_finite())
        .collect();
    let candidate_mean = metrics::mean(a, Some(&compared))?;
    let reference_mean = metrics::mean(b, Some(&compared))?;
    let sum_ref: f64 = reference_mean.iter().sum();
    let mean_ratio = (sum_ref != 0.0).then(|| candidate_mean.iter().sum::<f64>() / sum_ref);

    let nonfinite = |img: &Image| -> Result<NonFinite> {
        let all = metrics::nonfinite_pixels(img, mask)?;
        Ok(NonFinite {
            count: all.len(),
            first: all
                .iter()
                .take(options.max_locations)
                .map(|&(i, j)| [i, j])
                .collect(),
        })
    };
    let candidate_nonfinite = nonfinite(a)?;
    let reference_nonfinite = nonfinite(b)?;

    // Per-pixel tolerance, and the signed error for the map.
    let w = a.width as usize;
    let mut pixels_over = 0usize;
    let mut first_over = Vec::new();
    let mut max_tolerance_ratio = 0.0f64;
    let mut signed_error = vec![0.0f32; n];
    let mut zero_where_lit = 0usize;
    let mut lit = 0usize;
    let mut channel_abs_error = [0.0f64; 3];
    for k in 0..n {
        let (p, q) = (a.pixels[k], b.pixels[k]);
        if !(p.is_finite() && q.is_finite()) {
            signed_error[k] = f32::NAN;
            continue;
        }
        let (pc, qc) = (p.to_array(), q.to_array());
        let mut worst = 0.0f64;
        let mut over = false;
        let mut ratio = 0.0f64;
        let mut abs_c = [0.0f64; 3];
        for c in 0..3 {
            let d = f64::from(pc[c]) - f64::from(qc[c]);
            abs_c[c] = d.abs();
            if d.abs() > worst.abs() {
                worst = d;
            }
            let allowed = tol.abs + tol.rel * f64::from(qc[c]).abs();
            if d.abs() > allowed {
                over = true;
            }
            let r = if d == 0.0 {
                0.0
            } else if allowed > 0.0 {
                d.abs() / allowed
            } else {
                f64::INFINITY
            };
            ratio = ratio.max(r);
        }
        signed_error[k] = worst as f32;
        if !selected[k] {
            continue;
        }
        max_tolerance_ratio = max_tolerance_ratio.max(ratio);
        for (total, e) in channel_abs_error.iter_mut().zip(abs_c) {
            *total += e;
        }
        if over {
            pixels_over += 1;
            if first_over.len() < options.max_locations {
                first_over.push([(k % w) as u32, (k / w) as u32]);
            }
        }
        if q.max_element() > 0.0 {
            lit += 1;
            if p == glam::Vec3::ZERO {
                zero_where_lit += 1;
            }
        }
    }
    let fraction_over = if compared_pixels == 0 {
        0.0
    } else {
        pixels_over as f64 / compared_pixels as f64
    };

    Ok(Measurement {
        coverage: Coverage {
            compared_pixels,
            masked_out: selected.iter().filter(|&&s| !s).count(),
            candidate_nonfinite,
            reference_nonfinite,
        },
        means: Means {
            candidate_mean,
            reference_mean,
            mean_ratio,
        },
        errors: Errors {
            mean_error,
            mean_abs_error,
            rmse,
            relative_mse,
            relative_mse_eps: options.eps,
            max_abs_error,
        },
        over: OverTolerance {
            pixel_tolerance: tol,
            pixels_over,
            fraction_over,
            first_over,
            max_tolerance_ratio,
        },
        map: ErrorMap {
            signed_error,
            selected,
        },
        channel_abs_error,
        lit,
        zero_where_lit,
    })
}
