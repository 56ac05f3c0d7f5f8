//! A Monte Carlo image with its own noise estimate, and the per-pixel loop that makes one.
//!
//! Every pixel's `spp` samples are split into two halves with disjoint sample indices:
//! `A` averages samples `0 .. n_a` and `B` samples `n_a .. spp`, with `n_a = ceil(spp / 2)`
//! and `n_b = spp - n_a`. The estimate is the mean of all samples,
//! `M = (n_a A + n_b B) / spp`. Since `A` and `B` are independent with variances
//! `s^2 / n_a` and `s^2 / n_b` (`s^2` the variance of one sample),
//! `E[(A - B)^2] = s^2 spp / (n_a n_b)` and `Var(M) = s^2 / spp`, so
//!
//! ```text
//! se(M) ~= |A - B| sqrt(n_a n_b) / spp          (= |A - B| / 2 for equal halves)
//! ```
//!
//! is an estimate of the standard error of `M`, per pixel and channel (one degree of
//! freedom each: noisy per pixel, good when summed over many). Pixels are independent, so
//! the standard error of the mean over a set `P` of pixels is `sqrt(sum se_k^2) / |P|`
//! ([`Estimate::region`]).

use glam::{DVec3, Vec3};
use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::image::Image;
use crate::progress::Progress;

/// The largest number of samples per pixel accepted (sample indices are 32-bit).
pub const MAX_SPP: u32 = 1 << 30;

/// A Monte Carlo image of outgoing radiance [W/m^2/sr] with its two independent halves.
#[derive(Clone, Debug, PartialEq)]
pub struct Estimate {
    /// The mean of all samples per pixel.
    pub mean: Image,
    /// The mean of the first `n_a` samples per pixel.
    pub half_a: Image,
    /// The mean of the other `n_b` samples per pixel.
    pub half_b: Image,
    /// Samples per pixel in `half_a`.
    pub n_a: u32,
    /// Samples per pixel in `half_b`.
    pub n_b: u32,
}

/// The mean of an image over a set of pixels, with its standard error.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RegionStat {
    /// The mean pixel over the region, per channel.
    pub mean: Vec3,
    /// The estimated standard error of `mean`, per channel (zero for an exact image).
    pub standard_error: Vec3,
    /// The number of pixels in the region.
    pub pixels: usize,
}

impl RegionStat {
    /// The mean of the three channels of `mean`.
    pub fn luminance_mean(&self) -> f64 {
        (f64::from(self.mean.x) + f64::from(self.mean.y) + f64::from(self.mean.z)) / 3.0
    }

    /// The standard error of [`RegionStat::luminance_mean`], treating the channels'
    /// errors as fully correlated (a bound: `mean of the channels' errors`).
    pub fn luminance_error(&self) -> f64 {
        (f64::from(self.standard_error.x)
            + f64::from(self.standard_error.y)
            + f64::from(self.standard_error.z))
            / 3.0
    }
}

impl Estimate {
    /// Wraps an exact (noise-free) image: both halves equal it.
    pub fn exact(image: Image) -> Estimate {
        Estimate {
            half_a: image.clone(),
            half_b: image.clone(),
            mean: image,
            n_a: 1,
            n_b: 1,
        }
    }

    /// The samples per pixel, `n_a + n_b`.
    pub fn spp(&self) -> u32 {
        self.n_a + self.n_b
    }

    /// The per-pixel, per-channel standard error `|A - B| sqrt(n_a n_b) / spp` (see the
    /// module documentation).
    pub fn standard_error(&self) -> Image {
        let f = self.se_factor();
        Image {
            width: self.mean.width,
            height: self.mean.height,
            pixels: self
                .half_a
                .pixels
                .iter()
                .zip(&self.half_b.pixels)
                .map(|(a, b)| (*a - *b).abs() * f as f32)
                .collect(),
        }
    }

    /// The image mean and its standard error.
    pub fn image_stat(&self) -> RegionStat {
        self.region(|_, _| true)
    }

    /// The mean and its standard error over the pixels `(i, j)` for which `include` is
    /// true (`j = 0` at the top).
    pub fn region(&self, include: impl Fn(u32, u32) -> bool) -> RegionStat {
        let f = self.se_factor();
        let w = self.mean.width.max(1);
        let mut sum = DVec3::ZERO;
        let mut var = DVec3::ZERO;
        let mut count = 0usize;
        for (k, m) in self.mean.pixels.iter().enumerate() {
            let (i, j) = ((k % w as usize) as u32, (k / w as usize) as u32);
            if !include(i, j) {
                continue;
            }
            let d = (self.half_a.pixels[k] - self.half_b.pixels[k]).as_dvec3() * f;
            sum += m.as_dvec3();
            var += d * d;
            count += 1;
        }
        if count == 0 {
            return RegionStat {
                mean: Vec3::ZERO,
                standard_error: Vec3::ZERO,
                pixels: 0,
            };
        }
        let n = count as f64;
        RegionStat {
            mean: (sum / n).as_vec3(),
            standard_error: (DVec3::new(var.x.sqrt(), var.y.sqrt(), var.z.sqrt()) / n).as_vec3(),
            pixels: count,
        }
    }

    fn se_factor(&self) -> f64 {
        let (a, b) = (f64::from(self.n_a), f64::from(self.n_b));
        if a + b == 0.0 {
            0.0
        } else {
            (a * b).sqrt() / (a + b)
        }
    }
}

/// Checks a samples-per-pixel count: at least 2 (two halves), at most [`MAX_SPP`].
pub fn check_spp(spp: u32) -> Result<()> {
    if !(2..=MAX_SPP).contains(&spp) {
        return Err(Error::parameter(
            "spp",
            format!(
                "{spp} is out of range 2..={MAX_SPP} (two halves are needed for the noise estimate)"
            ),
        ));
    }
    Ok(())
}

/// Renders an [`Estimate`] of `width x height` pixels with `spp` samples each:
/// `receiver(pixel)` prepares what every sample of pixel `pixel` (row-major index) shares,
/// once per pixel, or returns `None` for a pixel that has no receiver (the pixel is then
/// zero and no samples are taken); `sample(&receiver, pixel, s)` returns sample `s`.
/// Rows run in parallel; each row reports one unit of progress, and the render stops with
/// [`Error::Interrupted`] when `progress` is cancelled. Sums are `f64`, in sample order.
pub fn render<R, P, F>(
    width: u32,
    height: u32,
    spp: u32,
    progress: &Progress,
    receiver: R,
    sample: F,
) -> Result<Estimate>
where
    R: Fn(usize) -> Option<P> + Sync,
    F: Fn(&P, usize, u32) -> Vec3 + Sync,
{
    check_spp(spp)?;
    let n_a = spp.div_ceil(2);
    let n_b = spp - n_a;
    let w = width as usize;
    let n = w * height as usize;
    let mut pixels = vec![(Vec3::ZERO, Vec3::ZERO, Vec3::ZERO); n];
    pixels
        .par_chunks_mut(w.max(1))
        .enumerate()
        .try_for_each(|(j, row)| {
            progress.check()?;
            for (i, out) in row.iter_mut().enumerate() {
                let k = j * w + i;
                let Some(x) = receiver(k) else {
                    continue;
                };
                let mut sum_a = DVec3::ZERO;
                let mut sum_b = DVec3::ZERO;
                for s in 0..n_a {
                    sum_a += sample(&x, k, s).as_dvec3();
                }
                for s in n_a..spp {
                    sum_b += sample(&x, k, s).as_dvec3();
                }
                let mean = (sum_a + sum_b) / f64::from(spp);
                let a = sum_a / f64::from(n_a);
                let b = sum_b / f64::from(n_b.max(1));
                *out = (mean.as_vec3(), a.as_vec3(), b.as_vec3());
            }
            progress.advance(1);
            Ok::<(), Error>(())
        })?;
    let image = |f: fn(&(Vec3, Vec3, Vec3)) -> Vec3| Image {
        width,
        height,
        pixels: pixels.iter().map(f).collect(),
    };
    Ok(Estimate {
        mean: image(|p| p.0),
        half_a: image(|p| p.1),
        half_b: image(|p| p.2),
        n_a,
        n_b,
    })
}
