//! FLIP, NVIDIA's perceptual image difference (Andersson et al. 2020), via the `nv-flip`
//! crate (the LDR variant of the reference C++ implementation).
//!
//! FLIP compares two *displayed* images: 8-bit sRGB, as a viewer sees them. Linear
//! radiance is first turned into such an image exactly as the PNG previews are
//! ([`crate::image::png::to_srgb8`]): `clamp(L * 2^exposure, 0, 1)`, the sRGB transfer
//! function, `round(255 v)`. The exposure (in stops) therefore matters: radiance above
//! `2^-exposure` saturates to white and compares equal, and very dark images hide their
//! differences. [`auto_exposure`] picks the exposure that maps a reference's mean
//! luminance to middle grey (0.18), a neutral choice for images of any brightness.
//!
//! The viewing condition is [`DEFAULT_PIXELS_PER_DEGREE`] = 67 pixels per degree of
//! visual angle (FLIP's default: a 0.7 m wide 4K monitor seen from 0.7 m).
//!
//! The per-pixel FLIP error lies in `[0, 1]` (0 identical); the usual single number is its
//! mean ([`mean`]).

use crate::error::{Error, Result};
use crate::image::{Image, png};

/// FLIP's default viewing condition, pixels per degree of visual angle.
pub const DEFAULT_PIXELS_PER_DEGREE: f32 = nv_flip::DEFAULT_PIXELS_PER_DEGREE;

/// The largest viewing condition accepted, pixels per degree (1000: a print seen from
/// several metres; the default monitor is 67). FLIP's filters are about `0.3` times this
/// many pixels wide, so their memory and time grow with its square: at `1e9` a tiny image
/// took gigabytes and crashed when allocation failed.
pub const MAX_PIXELS_PER_DEGREE: f32 = 1000.0;

/// The luminance the reference's mean is mapped to by [`auto_exposure`].
pub const MIDDLE_GREY: f64 = 0.18;

/// The per-pixel FLIP error map (row-major, `width * height` values in `[0, 1]`) of the
/// 8-bit sRGB image `test` against `reference` (interleaved `R, G, B` bytes), seen at
/// `pixels_per_degree`.
///
/// # Errors
///
/// [`Error::Parameter`] when either buffer does not hold `3 * width * height` bytes, the
/// image is empty, or `pixels_per_degree` is out of range ([`check_pixels_per_degree`]).
pub fn flip_srgb8(
    test: &[u8],
    reference: &[u8],
    width: u32,
    height: u32,
    pixels_per_degree: f32,
) -> Result<Vec<f32>> {
    let n = 3 * width as usize * height as usize;
    if width == 0 || height == 0 {
        return Err(Error::parameter(
            "FLIP image",
            format!("cannot compare empty {width}x{height} images"),
        ));
    }
    if test.len() != n || reference.len() != n {
        return Err(Error::parameter(
            "FLIP image",
            format!(
                "a {width}x{height} image needs {n} bytes; got {} and {}",
                test.len(),
                reference.len()
            ),
        ));
    }
    check_pixels_per_degree(pixels_per_degree)?;
    let r = nv_flip::FlipImageRgb8::with_data(width, height, reference);
    let t = nv_flip::FlipImageRgb8::with_data(width, height, test);
    Ok(nv_flip::flip(r, t, pixels_per_degree).to_vec())
}

/// Checks a viewing condition: positive, finite and at most [`MAX_PIXELS_PER_DEGREE`].
///
/// # Errors
///
/// [`Error::Parameter`] naming `--pixels-per-degree` otherwise.
pub fn check_pixels_per_degree(pixels_per_degree: f32) -> Result<()> {
    if !(pixels_per_degree.is_finite()
        && pixels_per_degree > 0.0
        && pixels_per_degree <= MAX_PIXELS_PER_DEGREE)
    {
        return Err(Error::parameter(
            "--pixels-per-degree",
            format!(
                "{pixels_per_degree} is out of range (0, {MAX_PIXELS_PER_DEGREE}] pixels per \
                 degree (FLIP's filters grow with its square)"
            ),
        ));
    }
    Ok(())
}

/// The FLIP error map of linear-radiance `test` against `reference`, both tone mapped at
/// `exposure` stops (see the [module documentation](self)). Non-finite values display as
/// black (NaN) or white (`+inf`).
///
/// # Errors
///
/// As [`flip_srgb8`]; also [`Error::Parameter`] when the sizes differ.
pub fn flip_linear(
    test: &Image,
    reference: &Image,
    exposure: f32,
    pixels_per_degree: f32,
) -> Result<Vec<f32>> {
    if test.width != reference.width || test.height != reference.height {
        return Err(Error::parameter(
            "FLIP image",
            format!(
                "the images differ in size: {}x{} and {}x{}",
                test.width, test.height, reference.width, reference.height
            ),
        ));
    }
    flip_srgb8(
        &png::to_srgb8(test, exposure),
        &png::to_srgb8(reference, exposure),
        test.width,
        test.height,
        pixels_per_degree,
    )
}

/// The exposure in stops that maps the mean luminance (Rec. 709 weights
/// `0.2126 R + 0.7152 G + 0.0722 B`) of the finite pixels of `reference` that `mask`
/// selects to [`MIDDLE_GREY`]; 0 for an image whose mean luminance is not positive.
pub fn auto_exposure(reference: &Image, mask: Option<&[bool]>) -> f32 {
    let mut sum = 0.0f64;
    let mut n = 0usize;
    for (k, p) in reference.pixels.iter().enumerate() {
        if mask.is_none_or(|m| m.get(k).copied().unwrap_or(false)) && p.is_finite() {
            sum += 0.2126 * f64::from(p.x) + 0.7152 * f64::from(p.y) + 0.0722 * f64::from(p.z);
            n += 1;
        }
    }
    let mean = if n == 0 { 0.0 } else { sum / n as f64 };
    if mean > 0.0 && mean.is_finite() {
        (MIDDLE_GREY / mean).log2() as f32
    } else {
        0.0
    }
}

/// The mean of a FLIP error map over the pixels `mask` selects (all with `None`), in f64;
/// 0 with none selected. A mask of the wrong length selects nothing beyond its end.
pub fn mean(map: &[f32], mask: Option<&[bool]>) -> f64 {
    let mut sum = 0.0f64;
    let mut n = 0usize;
    for (k, &v) in map.iter().enumerate() {
        if mask.is_none_or(|m| m.get(k).copied().unwrap_or(false)) {
            sum += f64::from(v);
            n += 1;
        }
    }
    if n == 0 { 0.0 } else { sum / n as f64 }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    fn gradient(w: u32, h: u32, scale: f32) -> Image {
        let mut img = Image::new(w, h);
        for j in 0..h {
            for i in 0..w {
                let v = scale * (i + j) as f32 / (w + h) as f32;
                img.set(i, j, Vec3::new(v, 0.5 * v, 0.25));
            }
        }
        img
    }

    #[test]
    fn identical_images_have_zero_flip() {
        let a = gradient(16, 12, 1.0);
        let map = flip_linear(&a, &a, 0.0, DEFAULT_PIXELS_PER_DEGREE).unwrap();
        assert_eq!(map.len(), 16 * 12);
        assert!(mean(&map, None) < 1e-6);
    }

    #[test]
    fn flip_grows_with_the_difference() {
        let a = gradient(16, 12, 1.0);
        let small = flip_linear(&gradient(16, 12, 1.05), &a, 0.0, 67.0).unwrap();
        let large = flip_linear(&gradient(16, 12, 2.0), &a, 0.0, 67.0).unwrap();
        let (s, l) = (mean(&small, None), mean(&large, None));
        assert!(s > 0.0 && l > s && l <= 1.0, "{s} {l}");
    }

    #[test]
    fn auto_exposure_maps_the_mean_to_middle_grey() {
        let mut a = Image::new(2, 1);
        a.set(0, 0, Vec3::splat(0.09));
        a.set(1, 0, Vec3::splat(f32::NAN));
        let e = auto_exposure(&a, None);
        assert!((e - 1.0).abs() < 1e-5, "{e}");
        assert_eq!(auto_exposure(&Image::new(2, 2), None), 0.0);
    }

    #[test]
    fn bad_buffers_are_errors() {
        assert!(flip_srgb8(&[0; 3], &[0; 6], 1, 1, 67.0).is_err());
        assert!(flip_srgb8(&[], &[], 0, 0, 67.0).is_err());
        assert!(flip_srgb8(&[0; 3], &[0; 3], 1, 1, 0.0).is_err());
        for ppd in [1e9, f32::INFINITY, f32::NAN, -1.0, 1000.001] {
            let e = flip_srgb8(&[0; 3], &[0; 3], 1, 1, ppd).expect_err("out of range");
            assert!(e.to_string().contains("--pixels-per-degree"), "{e}");
        }
        // The largest accepted viewing condition runs on a small image.
        let (w, h) = (8u32, 6u32);
        let a: Vec<u8> = (0..3 * w * h).map(|k| (k * 5) as u8).collect();
        let map = flip_srgb8(&a, &a, w, h, MAX_PIXELS_PER_DEGREE).expect("in range");
        assert!(map.iter().all(|&v| v == 0.0));
    }
}
