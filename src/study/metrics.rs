//! Error metrics between two linear-RGB images of the same size.
//!
//! Every function compares a *test* image `a` (the candidate, or the approximation) with a
//! *reference* `b`, channel by channel: a pixel contributes its three channels, and the
//! means are over `3 n` values, `n` the number of pixels used. The pixels used are those
//!
//! * that the optional mask selects (`mask[k]` true, row-major like the image), and
//! * whose six values (three in `a`, three in `b`) are all finite.
//!
//! Non-finite pixels are thus left out of every number here; [`nonfinite_pixels`] finds
//! them, and `rsm compare` counts them as a failure on their own. Sums run in `f64` in
//! row-major order, so every result is deterministic. With no pixel used, the means are 0
//! (check [`used_pixels`] first when that matters).
//!
//! | function | definition (over used channel values) |
//! | --- | --- |
//! | [`mean`] | `mean(a)` per channel |
//! | [`mean_error`] | `mean(a - b)` (signed bias) |
//! | [`mean_abs_error`] | `mean(abs(a - b))` |
//! | [`rmse`] | `sqrt(mean((a - b)^2))` |
//! | [`relative_mse`] | `mean((a - b)^2 / (b^2 + eps))`, `eps` default [`DEFAULT_RELATIVE_EPS`] |
//! | [`max_abs_error`] | `max(abs(a - b))`, with its pixel and channel (first in row-major order on ties) |
//!
//! The relative MSE is the one the rendering literature uses (for example Rousselle et al.
//! 2011): the `eps` keeps dark pixels from dominating; it has the units of `b^2`
//! (radiance squared), so it must be stated with every figure.
//!
//! # Errors
//!
//! Every function taking two images returns [`Error::Parameter`] when their sizes differ,
//! and every function taking a mask when the mask does not hold one value per pixel.

use glam::Vec3;
use serde::Serialize;

use crate::error::{Error, Result};
use crate::image::Image;

/// Default `eps` of [`relative_mse`], in the images' unit squared ((W/m^2/sr)^2 for
/// radiance).
pub const DEFAULT_RELATIVE_EPS: f64 = 1e-2;

/// The largest absolute difference between two images, and where it is.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct MaxError {
    /// `abs(a - b)` at that channel.
    pub value: f64,
    /// Column, 0 at the left.
    pub i: u32,
    /// Row, 0 at the top.
    pub j: u32,
    /// Channel: 0 red, 1 green, 2 blue.
    pub channel: usize,
    /// The test image's value there.
    pub candidate: f32,
    /// The reference's value there.
    pub reference: f32,
}

fn check_pair(a: &Image, b: &Image, mask: Option<&[bool]>) -> Result<()> {
    if a.width != b.width || a.height != b.height {
        return Err(Error::parameter(
            "image size",
            format!(
                "the images differ in size: {}x{} and {}x{}",
                a.width, a.height, b.width, b.height
            ),
        ));
    }
    check_image(a)?;
    check_image(b)?;
    check_mask(a, mask)
}

fn check_image(a: &Image) -> Result<()> {
    let n = a.width as usize * a.height as usize;
    if a.pixels.len() != n {
        return Err(Error::parameter(
            "image size",
            format!(
                "an image of {}x{} holds {} pixels",
                a.width,
                a.height,
                a.pixels.len()
            ),
        ));
    }
    Ok(())
}

fn check_mask(a: &Image, mask: Option<&[bool]>) -> Result<()> {
    if let Some(m) = mask
        && m.len() != a.pixels.len()
    {
        return Err(Error::parameter(
            "mask",
            format!(
                "the mask holds {} values, the image {}x{} = {} pixels",
                m.len(),
                a.width,
                a.height,
                a.pixels.len()
            ),
        ));
    }
    Ok(())
}

fn selected(mask: Option<&[bool]>, k: usize) -> bool {
    mask.is_none_or(|m| m[k])
}

/// The used pixels `(index, a, b)` of a checked pair, row-major.
fn pairs<'a>(
    a: &'a Image,
    b: &'a Image,
    mask: Option<&'a [bool]>,
) -> impl Iterator<Item = (usize, Vec3, Vec3)> + 'a {
    a.pixels
        .iter()
        .zip(&b.pixels)
        .enumerate()
        .filter(move |&(k, (p, q))| selected(mask, k) && p.is_finite() && q.is_finite())
        .map(|(k, (p, q))| (k, *p, *q))
}

fn channels(v: Vec3) -> [f64; 3] {
    [f64::from(v.x), f64::from(v.y), f64::from(v.z)]
}

/// The mean over used channel values of `f(a, b)` for a checked pair, or 0 with none.
fn mean_of(a: &Image, b: &Image, mask: Option<&[bool]>, f: impl Fn(f64, f64) -> f64) -> f64 {
    let mut sum = 0.0;
    let mut n = 0usize;
    for (_, p, q) in pairs(a, b, mask) {
        let (p, q) = (channels(p), channels(q));
        for c in 0..3 {
            sum += f(p[c], q[c]);
        }
        n += 3;
    }
    if n == 0 { 0.0 } else { sum / n as f64 }
}

/// The number of pixels the metrics of `a` against `b` use: selected by `mask` and finite
/// in both images.
///
/// # Errors
///
/// See the [module documentation](self).
pub fn used_pixels(a: &Image, b: &Image, mask: Option<&[bool]>) -> Result<usize> {
    check_pair(a, b, mask)?;
    Ok(pairs(a, b, mask).count())
}

/// The mean of each channel of `image` over the pixels `mask` selects whose three values
/// are finite; zero with none.
///
/// # Errors
///
/// [`Error::Parameter`] when the mask's length is not the image's pixel count.
pub fn mean(image: &Image, mask: Option<&[bool]>) -> Result<[f64; 3]> {
    check_image(image)?;
    check_mask(image, mask)?;
    let mut sum = [0.0; 3];
    let mut n = 0usize;
    for (k, p) in image.pixels.iter().enumerate() {
        if selected(mask, k) && p.is_finite() {
            let p = channels(*p);
            for c in 0..3 {
                sum[c] += p[c];
            }
            n += 1;
        }
    }
    if n > 0 {
        for s in &mut sum {
            *s /= n as f64;
        }
    }
    Ok(sum)
}

/// `mean(a - b)`: the signed mean error (bias) of `a` against `b`.
///
/// # Errors
///
/// See the [module documentation](self).
pub fn mean_error(a: &Image, b: &Image, mask: Option<&[bool]>) -> Result<f64> {
    check_pair(a, b, mask)?;
    Ok(mean_of(a, b, mask, |p, q| p - q))
}

/// `mean(abs(a - b))`: the mean absolute error.
///
/// # Errors
///
/// See the [module documentation](self).
pub fn mean_abs_error(a: &Image, b: &Image, mask: Option<&[bool]>) -> Result<f64> {
    check_pair(a, b, mask)?;
    Ok(mean_of(a, b, mask, |p, q| (p - q).abs()))
}

/// `sqrt(mean((a - b)^2))`: the root-mean-square error.
///
/// # Errors
///
/// See the [module documentation](self).
pub fn rmse(a: &Image, b: &Image, mask: Option<&[bool]>) -> Result<f64> {
    check_pair(a, b, mask)?;
    Ok(mean_of(a, b, mask, |p, q| (p - q) * (p - q)).sqrt())
}

/// `mean((a - b)^2 / (b^2 + eps))`: the relative mean squared error, per channel, with
/// `eps` in the images' unit squared ([`DEFAULT_RELATIVE_EPS`] is the usual choice).
///
/// # Errors
///
/// See the [module documentation](self); also [`Error::Parameter`] when `eps` is not
/// positive and finite.
pub fn relative_mse(a: &Image, b: &Image, eps: f64, mask: Option<&[bool]>) -> Result<f64> {
    check_pair(a, b, mask)?;
    if !(eps.is_finite() && eps > 0.0) {
        return Err(Error::parameter(
            "eps",
            format!("{eps} must be positive and finite"),
        ));
    }
    Ok(mean_of(a, b, mask, |p, q| {
        (p - q) * (p - q) / (q * q + eps)
    }))
}

/// The best single scale factor of `a` against `b`: `s* = argmin_s sum (s a - b)^2 =
/// sum a b / sum a^2` over the used channel values (sums in f64), which separates an
/// image's structure from its overall intensity (an engine's own scale); `None` when
/// `a` is zero on every used value.
///
/// # Errors
///
/// See the [module documentation](self).
pub fn best_scale(a: &Image, b: &Image, mask: Option<&[bool]>) -> Result<Option<f64>> {
    check_pair(a, b, mask)?;
    let (mut ab, mut aa) = (0.0f64, 0.0f64);
    for (_, p, q) in pairs(a, b, mask) {
        let (p, q) = (channels(p), channels(q));
        for c in 0..3 {
            ab += p[c] * q[c];
            aa += p[c] * p[c];
        }
    }
    Ok((aa > 0.0).then(|| ab / aa))
}

/// [`relative_mse`] of `scale * a` against `b`: `mean((scale a - b)^2 / (b^2 + eps))`.
///
/// # Errors
///
/// As [`relative_mse`].
pub fn scaled_relative_mse(
    a: &Image,
    b: &Image,
    scale: f64,
    eps: f64,
    mask: Option<&[bool]>,
) -> Result<f64> {
    check_pair(a, b, mask)?;
    if !(eps.is_finite() && eps > 0.0) {
        return Err(Error::parameter(
            "eps",
            format!("{eps} must be positive and finite"),
        ));
    }
    Ok(mean_of(a, b, mask, |p, q| {
        (scale * p - q) * (scale * p - q) / (q * q + eps)
    }))
}

/// The largest `abs(a - b)` over the used channel values and where it is (the first in
/// row-major, then channel, order on ties); `None` when no pixel is used.
///
/// # Errors
///
/// See the [module documentation](self).
pub fn max_abs_error(a: &Image, b: &Image, mask: Option<&[bool]>) -> Result<Option<MaxError>> {
    check_pair(a, b, mask)?;
    let w = a.width as usize;
    let mut best: Option<MaxError> = None;
    for (k, p, q) in pairs(a, b, mask) {
        let (pc, qc) = (p.to_array(), q.to_array());
        for c in 0..3 {
            let e = (f64::from(pc[c]) - f64::from(qc[c])).abs();
            if best.is_none_or(|m| e > m.value) {
                best = Some(MaxError {
                    value: e,
                    i: (k % w) as u32,
                    j: (k / w) as u32,
                    channel: c,
                    candidate: pc[c],
                    reference: qc[c],
                });
            }
        }
    }
    Ok(best)
}

/// The pixels `(i, j)` of `image` that `mask` selects and that hold a NaN or infinite
/// value, in row-major order.
///
/// # Errors
///
/// [`Error::Parameter`] when the mask's length is not the image's pixel count.
pub fn nonfinite_pixels(image: &Image, mask: Option<&[bool]>) -> Result<Vec<(u32, u32)>> {
    check_image(image)?;
    check_mask(image, mask)?;
    let w = image.width as usize;
    Ok(image
        .pixels
        .iter()
        .enumerate()
        .filter(|&(k, p)| selected(mask, k) && !p.is_finite())
        .map(|(k, _)| ((k % w) as u32, (k / w) as u32))
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn img(w: u32, h: u32, v: &[[f32; 3]]) -> Image {
        Image {
            width: w,
            height: h,
            pixels: v.iter().map(|p| Vec3::from_array(*p)).collect(),
        }
    }

    /// a = [(1,2,3), (0,0,0)], b = [(1,1,1), (2,0,0)]: differences (0,1,2) and (-2,0,0).
    fn pair() -> (Image, Image) {
        (
            img(2, 1, &[[1.0, 2.0, 3.0], [0.0, 0.0, 0.0]]),
            img(2, 1, &[[1.0, 1.0, 1.0], [2.0, 0.0, 0.0]]),
        )
    }

    fn close(a: f64, b: f64) {
        assert!((a - b).abs() <= 1e-12 * b.abs().max(1.0), "{a} vs {b}");
    }

    /// a = [(1,2,3), (0,0,0)], b = [(1,1,1), (2,0,0)]: sum ab = 1 + 2 + 3 = 6,
    /// sum aa = 14, so s* = 3/7; scaled residuals (3/7 - 1, 6/7 - 1, 9/7 - 1, -2, 0, 0)
    /// over b^2 + eps with eps = 1.
    #[test]
    fn best_scale_is_the_least_squares_factor() {
        let (a, b) = pair();
        let s = best_scale(&a, &b, None).unwrap().unwrap();
        close(s, 3.0 / 7.0);
        let r = [3.0 / 7.0 - 1.0, 6.0 / 7.0 - 1.0, 9.0 / 7.0 - 1.0];
        let expected = (r.iter().map(|v| v * v / 2.0).sum::<f64>() + 4.0 / 5.0) / 6.0;
        close(scaled_relative_mse(&a, &b, s, 1.0, None).unwrap(), expected);
        // It is the minimum: any other factor does worse in the squared error.
        let sq = |k: f64| {
            a.pixels
                .iter()
                .zip(&b.pixels)
                .flat_map(|(p, q)| {
                    (0..3).map(move |c| (k * f64::from(p[c]) - f64::from(q[c])).powi(2))
                })
                .sum::<f64>()
        };
        assert!(sq(s) < sq(s * 1.01) && sq(s) < sq(s * 0.99));
        // An exact multiple is found exactly and leaves nothing.
        let twice = Image {
            width: 2,
            height: 1,
            pixels: a.pixels.iter().map(|p| *p * 2.5).collect(),
        };
        close(best_scale(&a, &twice, None).unwrap().unwrap(), 2.5);
        close(
            scaled_relative_mse(&a, &twice, 2.5, 1e-2, None).unwrap(),
            0.0,
        );
        // Nothing to scale: no factor.
        let zero = img(2, 1, &[[0.0; 3], [0.0; 3]]);
        assert_eq!(best_scale(&zero, &b, None).unwrap(), None);
        // The mask selects the pixels: the second pixel alone has a = 0.
        assert_eq!(best_scale(&a, &b, Some(&[false, true])).unwrap(), None);
    }

    #[test]
    fn hand_computed_values() {
        let (a, b) = pair();
        // Differences 0, 1, 2, -2, 0, 0 over 6 values.
        close(mean_error(&a, &b, None).unwrap(), 1.0 / 6.0);
        close(mean_abs_error(&a, &b, None).unwrap(), 5.0 / 6.0);
        close(rmse(&a, &b, None).unwrap(), (9.0f64 / 6.0).sqrt());
        // (0/(1+e) + 1/(1+e) + 4/(1+e) + 4/(4+e) + 0/e + 0/e) / 6 with e = 0.01.
        let e = 0.01;
        let want = (5.0 / (1.0 + e) + 4.0 / (4.0 + e)) / 6.0;
        close(relative_mse(&a, &b, e, None).unwrap(), want);
        let m = max_abs_error(&a, &b, None).unwrap().unwrap();
        // |2| first at pixel (0, 0) channel 2, then again at pixel (1, 0) channel 0.
        assert_eq!((m.i, m.j, m.channel), (0, 0, 2));
        close(m.value, 2.0);
        assert_eq!((m.candidate, m.reference), (3.0, 1.0));
        let mu = mean(&a, None).unwrap();
        assert_eq!(mu, [0.5, 1.0, 1.5]);
        assert_eq!(used_pixels(&a, &b, None).unwrap(), 2);
    }

    #[test]
    fn masked_values_use_only_the_selected_pixels() {
        let (a, b) = pair();
        let mask = [false, true];
        let m = Some(&mask[..]);
        close(mean_error(&a, &b, m).unwrap(), -2.0 / 3.0);
        close(mean_abs_error(&a, &b, m).unwrap(), 2.0 / 3.0);
        close(rmse(&a, &b, m).unwrap(), (4.0f64 / 3.0).sqrt());
        close(relative_mse(&a, &b, 1.0, m).unwrap(), (4.0 / 5.0) / 3.0);
        let max = max_abs_error(&a, &b, m).unwrap().unwrap();
        assert_eq!((max.i, max.j, max.channel), (1, 0, 0));
        assert_eq!(mean(&a, m).unwrap(), [0.0; 3]);
        let none = [false, false];
        assert_eq!(used_pixels(&a, &b, Some(&none)).unwrap(), 0);
        assert_eq!(rmse(&a, &b, Some(&none)).unwrap(), 0.0);
        assert!(max_abs_error(&a, &b, Some(&none)).unwrap().is_none());
    }

    #[test]
    fn nonfinite_pixels_are_left_out_and_found() {
        let a = img(
            3,
            2,
            &[
                [1.0; 3],
                [f32::NAN, 0.0, 0.0],
                [1.0; 3],
                [1.0; 3],
                [1.0; 3],
                [0.0, f32::INFINITY, 0.0],
            ],
        );
        let b = img(3, 2, &[[0.0; 3]; 6]);
        assert_eq!(used_pixels(&a, &b, None).unwrap(), 4);
        close(mean_abs_error(&a, &b, None).unwrap(), 1.0);
        assert_eq!(nonfinite_pixels(&a, None).unwrap(), vec![(1, 0), (2, 1)]);
        let mask = [true, false, true, true, true, true];
        assert_eq!(nonfinite_pixels(&a, Some(&mask)).unwrap(), vec![(2, 1)]);
    }

    #[test]
    fn identical_images_have_zero_error() {
        let (a, _) = pair();
        assert_eq!(rmse(&a, &a, None).unwrap(), 0.0);
        assert_eq!(relative_mse(&a, &a, 1e-2, None).unwrap(), 0.0);
        assert_eq!(max_abs_error(&a, &a, None).unwrap().unwrap().value, 0.0);
    }

    #[test]
    fn mismatched_sizes_and_masks_are_errors() {
        let (a, _) = pair();
        let c = img(1, 2, &[[0.0; 3], [0.0; 3]]);
        let e = rmse(&a, &c, None).unwrap_err().to_string();
        assert!(e.contains("2x1") && e.contains("1x2"), "{e}");
        let short = [true];
        assert!(mean_abs_error(&a, &a, Some(&short)).is_err());
        assert!(relative_mse(&a, &a, 0.0, None).is_err());
        assert!(relative_mse(&a, &a, f64::NAN, None).is_err());
    }
}
