//! The verdict of a comparison: each threshold set, checked, and the failures in words.

use super::{Check, NonFinite, Thresholds, locations};
use crate::error::{Error, Result};

/// What the verdict reads of the measurements (see [`super::Report`]'s fields).
pub(super) struct Measured<'a> {
    pub relative_mse: f64,
    /// The largest absolute error (0 when nothing was compared).
    pub max_abs_error: f64,
    pub mean_abs_error: f64,
    pub rmse: f64,
    /// Mean FLIP, when computed.
    pub flip: Option<f64>,
    pub fraction_over: f64,
    pub compared_pixels: usize,
    pub candidate_nonfinite: &'a NonFinite,
}

/// The checks of the thresholds `t` that are set, and the failures: the candidate's
/// non-finite pixels, nothing compared, each failed check. Errors name a limit that is not
/// a finite number `>= 0`, or a FLIP limit without FLIP.
pub(super) fn judge(t: &Thresholds, m: Measured) -> Result<(Vec<Check>, Vec<String>)> {
    let mut checks = Vec::new();
    let mut check = |metric: &'static str, value: f64, limit: Option<f64>| -> Result<()> {
        if let Some(limit) = limit {
            if !(limit.is_finite() && limit >= 0.0) {
                return Err(Error::parameter(
                    format!("limit on {metric}"),
                    format!("{limit} must be finite and >= 0"),
                ));
            }
            checks.push(Check {
                metric,
                value,
                limit,
                passed: value <= limit,
            });
        }
        Ok(())
    };
    check("relative_mse", m.relative_mse, t.max_rel_mse)?;
    check("max_abs_error", m.max_abs_error, t.max_abs)?;
    check("mean_abs_error", m.mean_abs_error, t.max_mean_abs)?;
    check("rmse", m.rmse, t.max_rmse)?;
    if t.max_flip.is_some() {
        let Some(f) = m.flip else {
            return Err(Error::parameter(
                "limit on FLIP",
                "a FLIP limit needs FLIP to be computed",
            ));
        };
        check("flip", f, t.max_flip)?;
    }
    check("fraction_over", m.fraction_over, t.max_fraction_over)?;

    let mut failures = Vec::new();
    if m.candidate_nonfinite.count > 0 {
        failures.push(format!(
            "the candidate has {} NaN or infinite pixels{}",
            m.candidate_nonfinite.count,
            locations(&m.candidate_nonfinite.first)
        ));
    }
    if m.compared_pixels == 0 {
        failures.push("no pixel could be compared".to_string());
    }
    for c in checks.iter().filter(|c| !c.passed) {
        failures.push(format!(
            "{} = {:.6e} exceeds the limit {:e}",
            c.metric, c.value, c.limit
        ));
    }
    Ok((checks, failures))
}
