//! The sample pattern shared by every receiver (the paper's polar pattern).
//!
//! Sample `k` of `K` has two random numbers `(xi1_k, xi2_k)` in `[0, 1)` and an offset, in
//! texels, from the receiver's projection `(s N, t N)` into the map:
//!
//! ```text
//! o_k = (R xi1_k sin(2 pi xi2_k), R xi1_k cos(2 pi xi2_k)),   R = r_max * N
//! ```
//!
//! The `xi1` come in antithetic pairs: samples `2m` and `2m + 1` use `u_m` and `1 - u_m`,
//! so that (for even `K`) their sum is `K / 2` up to rounding; every `xi1` is still
//! uniformly distributed, and every `xi2` is independent. With `u_m = uniform(seed, 0, m)`
//! and `xi2_k = uniform(seed, 1, k)` ([`crate::random::uniform_f32`]) the pattern is a pure
//! function of the seed and the count.
//!
//! Weights, in texels per sample:
//!
//! * `paper`: `w_k = pi R^2 xi1_k^2 / sum_j xi1_j^2`, normalised so that they sum to the
//!   disc's area `pi R^2`;
//! * `unbiased`: `w_k = 2 pi R^2 xi1_k / K`, the inverse of the pattern's density
//!   `1 / (2 pi r R)` at radius `r = R xi1_k` over `K`: each sample stands for the area of
//!   the ring it was drawn from, and the estimator's expectation is the exact disc sum for
//!   every `K`. For even `K` the antithetic pairs make the weights sum to `pi R^2` (up to
//!   rounding), so a constant field of texels inside the disc is reproduced exactly; for
//!   odd `K` the unpaired last sample makes the sum `pi R^2` only in expectation.
//!   (Normalising by `sum_j xi1_j` instead, as `paper` does, would bias odd counts: for
//!   `K = 1` every weight would be `pi R^2`, which favours the disc's centre.)
//!
//! Sums are taken in f64 in index order; offsets and weights are stored as f32.

use std::f64::consts::PI;

use glam::Vec2;

use crate::random::uniform_f64;
use crate::settings::Estimator;

/// A sample pattern: offsets in texels and weights in texels per sample.
#[derive(Clone, Debug, PartialEq)]
pub struct SamplePattern {
    /// The random numbers `(xi1, xi2)` of each sample.
    pub xi: Vec<(f32, f32)>,
    /// Offset of each sample from the receiver's projection, in texels.
    pub offsets: Vec<Vec2>,
    /// Weight of each sample, in texels (they sum to `pi R^2`, for `unbiased` and an odd
    /// count in expectation).
    pub weights: Vec<f32>,
    /// The disc's radius `R = r_max * N` in texels.
    pub radius_texels: f32,
}

impl SamplePattern {
    /// The pattern of `samples` samples for `estimator` (`paper` or `unbiased`; any other
    /// estimator gets the `unbiased` weights), a disc of radius `r_max` (fraction of the
    /// map) on a map of `map_size` texels, from `seed`.
    pub fn new(
        samples: u32,
        r_max: f32,
        map_size: u32,
        estimator: Estimator,
        seed: u64,
    ) -> SamplePattern {
        let radius = f64::from(r_max) * f64::from(map_size);
        let mut xi = Vec::with_capacity(samples as usize);
        for k in 0..u64::from(samples) {
            let u = uniform_f64(seed, 0, k / 2);
            let xi1 = if k % 2 == 0 { u } else { 1.0 - u };
            let xi2 = uniform_f64(seed, 1, k);
            xi.push((xi1, xi2));
        }
        let power = match estimator {
            Estimator::Paper => 2,
            _ => 1,
        };
        let total: f64 = xi.iter().map(|&(a, _)| a.powi(power)).sum();
        let area = PI * radius * radius;
        let weights = xi
            .iter()
            .map(|&(a, _)| match estimator {
                Estimator::Paper if total > 0.0 => (area * a.powi(power) / total) as f32,
                Estimator::Paper => (area / f64::from(samples)) as f32,
                _ => (2.0 * area * a / f64::from(samples)) as f32,
            })
            .collect();
        let offsets = xi
            .iter()
            .map(|&(a, b)| {
                let angle = 2.0 * PI * b;
                Vec2::new(
                    (radius * a * angle.sin()) as f32,
                    (radius * a * angle.cos()) as f32,
                )
            })
            .collect();
        SamplePattern {
            xi: xi.iter().map(|&(a, b)| (a as f32, b as f32)).collect(),
            offsets,
            weights,
            radius_texels: radius as f32,
        }
    }

    /// The number of samples.
    pub fn len(&self) -> usize {
        self.offsets.len()
    }

    /// Whether the pattern has no samples.
    pub fn is_empty(&self) -> bool {
        self.offsets.is_empty()
    }
}
