//! 8-bit sRGB PNG previews, for looking at results only.
//!
//! A PNG here is *not* data: it is tone mapped (exposure, then clamp to [0, 1]), sRGB
//! encoded and quantised to 8 bits, so it loses everything outside [0, 1] and most of the
//! precision inside. The numbers live in the EXR files ([`crate::image::exr`]); compare
//! those, not the previews.
//!
//! The pipeline for one channel of one pixel, in linear radiance `L`:
//!
//! 1. [`tone_map`]: `clamp(L * 2^exposure, 0, 1)`, exposure in photographic stops (default
//!    0, so that radiance 1 is white); NaN becomes 0.
//! 2. [`srgb_encode`]: the exact piecewise sRGB transfer function (IEC 61966-2-1).
//! 3. Quantise: `round(255 * v)` ([`to_srgb8`]).
//!
//! Signed quantities (errors, differences) get a diverging false-colour map instead
//! ([`false_colour`], [`write_error_map`]; with a legend: [`crate::image::legend`]).
//! [`encode_rgb8`] is the crate's one PNG encoder. All files are written atomically
//! ([`crate::image::atomic`]).

use std::path::Path;

use image::ImageEncoder;
use image::codecs::png::PngEncoder;

use super::Image;
use super::atomic::write_atomically;
use crate::error::{Error, Result};

/// Exposure then clamp: `clamp(linear * 2^exposure, 0, 1)`, with `exposure` in stops.
///
/// Total: NaN results (a NaN input, or `0 * 2^inf`) map to 0, `+inf` to 1, `-inf` to 0.
#[must_use]
pub fn tone_map(linear: f32, exposure: f32) -> f32 {
    let v = linear * exposure.exp2();
    if v.is_nan() { 0.0 } else { v.clamp(0.0, 1.0) }
}

/// The sRGB transfer function ("gamma" encoding) of a linear value in [0, 1]:
/// `12.92 x` for `x < 0.0031308`, `1.055 x^(1/2.4) - 0.055` otherwise.
///
/// Evaluated in `f64` and rounded once to `f32`. Inputs outside [0, 1] follow the same
/// formulas (negative values use the linear branch); NaN stays NaN.
#[must_use]
pub fn srgb_encode(linear: f32) -> f32 {
    let x = f64::from(linear);
    let e = if x < 0.003_130_8 {
        12.92 * x
    } else {
        1.055 * x.powf(1.0 / 2.4) - 0.055
    };
    e as f32
}

/// The inverse of [`srgb_encode`]: `e / 12.92` for `e <= 0.04045`,
/// `((e + 0.055) / 1.055)^2.4` otherwise.
///
/// Evaluated in `f64` and rounded once to `f32`; NaN stays NaN.
#[must_use]
pub fn srgb_decode(encoded: f32) -> f32 {
    let e = f64::from(encoded);
    let x = if e <= 0.04045 {
        e / 12.92
    } else {
        ((e + 0.055) / 1.055).powf(2.4)
    };
    x as f32
}

/// One linear channel value to an 8-bit sRGB code: tone map, encode, `round(255 v)`.
fn channel_to_u8(linear: f32, exposure: f32) -> u8 {
    // tone_map's output lies in [0, 1], so the product lies in [0, 255].
    (srgb_encode(tone_map(linear, exposure)) * 255.0)
        .round()
        .clamp(0.0, 255.0) as u8
}

/// The image as interleaved 8-bit sRGB bytes (`R, G, B` per pixel, row-major, row 0 at the
/// top), `3 * width * height` bytes: see the [module documentation](self).
#[must_use]
pub fn to_srgb8(image: &Image, exposure: f32) -> Vec<u8> {
    image
        .pixels
        .iter()
        .flat_map(|p| {
            [
                channel_to_u8(p.x, exposure),
                channel_to_u8(p.y, exposure),
                channel_to_u8(p.z, exposure),
            ]
        })
        .collect()
}

/// Encodes `rgb` (interleaved 8-bit RGB, `3 * width * height` bytes, row 0 at the top) as
/// the bytes of a PNG file. The one PNG encoder of the crate: every PNG it writes (previews,
/// error maps, plots, the images inlined in reports) goes through here.
///
/// # Errors
///
/// [`Error::Image`] naming `path` (used only in the message) for an empty image or a
/// buffer whose length is not `3 * width * height`.
pub fn encode_rgb8(path: &Path, width: u32, height: u32, rgb: &[u8]) -> Result<Vec<u8>> {
    let mut out = Vec::new();
    encode_into(&mut out, width, height, rgb).map_err(|e| Error::Image {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    Ok(out)
}

/// Checks the size and encodes into `w`.
fn encode_into<W: std::io::Write>(
    w: W,
    width: u32,
    height: u32,
    rgb: &[u8],
) -> std::io::Result<()> {
    if width == 0 || height == 0 {
        return Err(std::io::Error::other(format!(
            "cannot write an empty {width}x{height} PNG image"
        )));
    }
    if rgb.len() != 3 * width as usize * height as usize {
        return Err(std::io::Error::other(format!(
            "{} bytes of RGB, expected 3 x {width} x {height}",
            rgb.len()
        )));
    }
    PngEncoder::new(w)
        .write_image(rgb, width, height, image::ExtendedColorType::Rgb8)
        .map_err(|e| match e {
            image::ImageError::IoError(io) => io,
            other => std::io::Error::other(other.to_string()),
        })
}

/// Writes `rgb` (interleaved 8-bit RGB, `3 * width * height` bytes, row 0 at the top) as a
/// PNG file, atomically ([`crate::image::atomic`]).
///
/// # Errors
///
/// [`Error::Image`] naming `path` for an empty image or a buffer of the wrong length;
/// [`Error::Write`] naming `path` when the file cannot be written.
pub fn write_rgb8(path: &Path, width: u32, height: u32, rgb: &[u8]) -> Result<()> {
    if width == 0 || height == 0 || rgb.len() != 3 * width as usize * height as usize {
        // The same checks as the encoder, reported as a bad image rather than a failed write.
        encode_rgb8(path, width, height, rgb)?;
    }
    write_atomically(path, |w| encode_into(w, width, height, rgb))
}

/// Writes an 8-bit RGB PNG preview of `image` (linear radiance) at `exposure` stops, as
/// [`to_srgb8`] converts it. For viewing only.
///
/// # Errors
///
/// [`Error::Image`] naming `path` for an empty image or one whose pixel count is not
/// `width * height`; [`Error::Write`] naming `path` when the file cannot be written.
pub fn write_preview(path: &Path, image: &Image, exposure: f32) -> Result<()> {
    let expected = image.width as usize * image.height as usize;
    if image.pixels.len() != expected {
        return Err(Error::Image {
            path: path.to_path_buf(),
            message: format!(
                "image has {} pixels, expected {} x {} = {expected}",
                image.pixels.len(),
                image.width,
                image.height
            ),
        });
    }
    write_rgb8(path, image.width, image.height, &to_srgb8(image, exposure))
}

/// The diverging false colour of a signed `value`, saturating at `±max`.
///
/// With `t = clamp(value / max, -1, 1)`, the colour is interpolated linearly in 8-bit sRGB
/// code values between white `(255, 255, 255)` at `t = 0`, pure red `(255, 0, 0)` at
/// `t = 1` and pure blue `(0, 0, 255)` at `t = -1`:
///
/// - `t >= 0`: `(255, round(255 (1 - t)), round(255 (1 - t)))`
/// - `t < 0`: `(round(255 (1 + t)), round(255 (1 + t)), 255)`
///
/// So positive values are red, negative blue, zero white, and anything beyond `±max` is
/// fully saturated. NaN is black `(0, 0, 0)`, so that invalid values stand out. If `max`
/// is not positive (0, negative or NaN), the map shows only the sign: red, blue, or white
/// for zero.
#[must_use]
pub fn false_colour(value: f32, max: f32) -> [u8; 3] {
    if value.is_nan() {
        return [0, 0, 0];
    }
    let t = if max > 0.0 {
        (value / max).clamp(-1.0, 1.0)
    } else if value > 0.0 {
        1.0
    } else if value < 0.0 {
        -1.0
    } else {
        0.0
    };
    // `1 - |t|` lies in [0, 1].
    let fade = ((1.0 - t.abs()) * 255.0).round().clamp(0.0, 255.0) as u8;
    if t >= 0.0 {
        [255, fade, fade]
    } else {
        [fade, fade, 255]
    }
}

/// Writes a signed per-pixel quantity (an error map) as an 8-bit RGB PNG through
/// [`false_colour`]: red positive, blue negative, white zero, saturated at `±max`.
/// `values` is row-major, row 0 at the top, `width * height` long. The bare map, with no
/// legend: the maps the program writes for people to open carry theirs
/// ([`crate::image::legend::ErrorLegend`]).
///
/// # Errors
///
/// [`Error::Image`] naming `path` when `values.len() != width * height` or the image is
/// empty; [`Error::Write`] naming `path` when the file cannot be written.
pub fn write_error_map(
    path: &Path,
    values: &[f32],
    width: u32,
    height: u32,
    max: f32,
) -> Result<()> {
    let expected = width as usize * height as usize;
    if values.len() != expected {
        return Err(Error::Image {
            path: path.to_path_buf(),
            message: format!(
                "error map has {} values, expected {width} x {height} = {expected}",
                values.len()
            ),
        });
    }
    let rgb: Vec<u8> = values.iter().flat_map(|&v| false_colour(v, max)).collect();
    write_rgb8(path, width, height, &rgb)
}

/// Reads a PNG (or JPEG) as 8-bit RGB: `(width, height, bytes)` with 3 bytes per pixel,
/// row-major, row 0 at the top. The format is detected from the content. Alpha is
/// dropped, grey is expanded, 16-bit samples are reduced to 8 bits; the values are
/// returned as stored (still sRGB encoded).
///
/// # Errors
///
/// [`Error::Read`] naming `path` when the file cannot be opened; [`Error::Image`] naming
/// `path` when it is not a decodable PNG or JPEG file.
pub fn read_srgb8(path: &Path) -> Result<(u32, u32, Vec<u8>)> {
    let reader = image::ImageReader::open(path)
        .map_err(|e| Error::read(path, e))?
        .with_guessed_format()
        .map_err(|e| Error::read(path, e))?;
    let decoded = reader.decode().map_err(|e| Error::Image {
        path: path.to_path_buf(),
        message: match e {
            image::ImageError::Unsupported(_) => format!("not a PNG or JPEG file ({e})"),
            other => format!("cannot decode the image: {other}"),
        },
    })?;
    let rgb = decoded.to_rgb8();
    let (w, h) = rgb.dimensions();
    Ok((w, h, rgb.into_raw()))
}
