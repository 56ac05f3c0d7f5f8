//! Reading the images of a comparison: EXR or 8-bit PNG, a layer, a mask, and the one
//! domain both images are compared in ([`load_pair`]).

use std::io::Read;
use std::path::Path;

use super::{Domain, Transfer};
use crate::error::{Error, Result};
use crate::image::{Image, exr, png};

/// An image read from a file by [`load_image`].
#[derive(Clone, Debug, PartialEq)]
pub struct LoadedImage {
    /// The pixels: radiance for EXR, code values / 255 for PNG.
    pub image: Image,
    /// [`Domain::Linear`] for EXR, [`Domain::Display`] for PNG (and JPEG).
    pub domain: Domain,
}

/// Whether the file at `path` starts with the OpenEXR magic number.
///
/// # Errors
///
/// [`Error::Read`] naming `path` when it cannot be opened or read.
pub fn is_exr(path: &Path) -> Result<bool> {
    let mut f = std::fs::File::open(path).map_err(|e| Error::read(path, e))?;
    let mut magic = [0u8; 4];
    let mut got = 0;
    while got < 4 {
        match f.read(&mut magic[got..]) {
            Ok(0) => break,
            Ok(k) => got += k,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(Error::read(path, e)),
        }
    }
    Ok(got == 4 && magic == [0x76, 0x2f, 0x31, 0x01])
}

/// Reads an image to compare: an EXR file's RGB layer `layer` (`None`: the plain `R`, `G`,
/// `B` channels or the only RGB layer; see [`exr::ChannelSet::rgb`]), or an 8-bit PNG
/// (JPEG too) as code values / 255. The format is detected from the content.
///
/// # Errors
///
/// [`Error::Read`] when the file cannot be read; [`Error::Image`] when it cannot be decoded
/// or lacks the channels (listing those present); [`Error::Parameter`] when `layer` is given
/// for a PNG.
pub fn load_image(path: &Path, layer: Option<&str>) -> Result<LoadedImage> {
    if is_exr(path)? {
        return Ok(LoadedImage {
            image: exr::read_rgb(path, layer)?,
            domain: Domain::Linear,
        });
    }
    if path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("exr"))
    {
        // Named as an EXR but not one by content: say so, not "not a PNG".
        return Err(Error::Image {
            path: path.to_path_buf(),
            message: "not an OpenEXR file (its first bytes are not the OpenEXR magic \
                      number), though its name ends in .exr"
                .into(),
        });
    }
    if let Some(l) = layer {
        return Err(Error::parameter(
            "--layer",
            format!(
                "{} is not an EXR file, so it has no layer `{l}`",
                path.display()
            ),
        ));
    }
    let (width, height, bytes) = png::read_srgb8(path)?;
    let pixels = bytes
        .chunks_exact(3)
        .map(|c| {
            glam::Vec3::new(
                f32::from(c[0]) / 255.0,
                f32::from(c[1]) / 255.0,
                f32::from(c[2]) / 255.0,
            )
        })
        .collect();
    Ok(LoadedImage {
        image: Image {
            width,
            height,
            pixels,
        },
        domain: Domain::Display,
    })
}

/// Loads a candidate and a reference image (each a path and an optional EXR layer, as
/// [`load_image`]) into one domain, the `rsm compare` way: two linear EXRs or two PNGs are
/// compared as they are; a linear image compared with a display-referred one is first
/// made display-referred ([`to_display`] with `exposure` in stops and `transfer`). Returns
/// the candidate, the reference and their common [`Domain`].
///
/// # Errors
///
/// Those of [`load_image`]; [`Error::Parameter`] (`image size`) when the sizes differ,
/// naming both files.
pub fn load_pair(
    (candidate, candidate_layer): (&Path, Option<&str>),
    (reference, reference_layer): (&Path, Option<&str>),
    exposure: f32,
    transfer: Transfer,
) -> Result<(Image, Image, Domain)> {
    let cand = load_image(candidate, candidate_layer)?;
    let refr = load_image(reference, reference_layer)?;
    let (ci, ri) = (&cand.image, &refr.image);
    if ci.width != ri.width || ci.height != ri.height {
        return Err(Error::parameter(
            "image size",
            format!(
                "the candidate {} is {}x{} but the reference {} is {}x{}",
                candidate.display(),
                ci.width,
                ci.height,
                reference.display(),
                ri.width,
                ri.height
            ),
        ));
    }
    Ok(match (cand.domain, refr.domain) {
        (Domain::Linear, Domain::Linear) => (cand.image, refr.image, Domain::Linear),
        (Domain::Display, Domain::Display) => (cand.image, refr.image, Domain::Display),
        (Domain::Display, Domain::Linear) => (
            cand.image,
            to_display(&refr.image, exposure, transfer),
            Domain::Display,
        ),
        (Domain::Linear, Domain::Display) => (
            to_display(&cand.image, exposure, transfer),
            refr.image,
            Domain::Display,
        ),
    })
}

/// What an 8-bit PNG made from the radiance image `image` would hold, as code values / 255:
/// `round(255 * T(clamp(L * 2^exposure, 0, 1))) / 255` with `T` the sRGB transfer function
/// or the identity ([`Transfer`]). A non-finite value stays non-finite (NaN), although a
/// PNG cannot hold one, so that [`compare`](super::compare()) counts it: a NaN or infinite candidate pixel
/// fails against a PNG reference as against an EXR.
pub fn to_display(image: &Image, exposure: f32, transfer: Transfer) -> Image {
    let code = |l: f32| -> f32 {
        if !l.is_finite() {
            return f32::NAN;
        }
        let v = png::tone_map(l, exposure);
        let v = match transfer {
            Transfer::Srgb => png::srgb_encode(v),
            Transfer::Linear => v,
        };
        (v * 255.0).round().clamp(0.0, 255.0) / 255.0
    };
    Image {
        width: image.width,
        height: image.height,
        pixels: image
            .pixels
            .iter()
            .map(|p| glam::Vec3::new(code(p.x), code(p.y), code(p.z)))
            .collect(),
    }
}

/// Reads a mask of `width x height` pixels: nonzero (and not NaN) values select a pixel.
///
/// For an EXR, the channel `channel`, by default `coverage.Z` (the G-buffer coverage
/// `rsm export` writes) if present, else the file's only channel, else `R`, else `Y`. For a
/// PNG, a pixel is selected when any of its bytes is nonzero.
///
/// # Errors
///
/// [`Error::Read`] / [`Error::Image`] as [`load_image`], naming the channels present when
/// the channel is missing; [`Error::Parameter`] when the mask's size is not
/// `width x height` (naming both) or `channel` is given for a PNG.
pub fn load_mask(path: &Path, channel: Option<&str>, width: u32, height: u32) -> Result<Vec<bool>> {
    let size_error = |w: u32, h: u32| {
        Error::parameter(
            "--mask",
            format!(
                "the mask {} is {w}x{h} but the images are {width}x{height}",
                path.display()
            ),
        )
    };
    if is_exr(path)? {
        let set = exr::read_channels(path)?;
        if set.width != width || set.height != height {
            return Err(size_error(set.width, set.height));
        }
        let names = set.names();
        let chosen: Option<&str> = match channel {
            Some(c) => Some(c),
            None => ["coverage.Z"]
                .into_iter()
                .find(|c| names.contains(c))
                .or(if names.len() == 1 {
                    Some(names[0])
                } else {
                    None
                })
                .or_else(|| ["R", "Y"].into_iter().find(|c| names.contains(c))),
        };
        let values = chosen
            .and_then(|c| set.get(c))
            .ok_or_else(|| Error::Image {
                path: path.to_path_buf(),
                message: format!(
                    "no mask channel {}; channels present: {}",
                    chosen.map_or_else(
                        || "(coverage.Z, R or Y, or a single channel)".to_string(),
                        |c| format!("`{c}`")
                    ),
                    if names.is_empty() {
                        "none".to_string()
                    } else {
                        names.join(", ")
                    }
                ),
            })?;
        return Ok(values.iter().map(|&v| v != 0.0 && !v.is_nan()).collect());
    }
    if channel.is_some() {
        return Err(Error::parameter(
            "--mask-channel",
            format!("{} is not an EXR file", path.display()),
        ));
    }
    let (w, h, bytes) = png::read_srgb8(path)?;
    if w != width || h != height {
        return Err(size_error(w, h));
    }
    Ok(bytes
        .chunks_exact(3)
        .map(|c| c.iter().any(|&b| b != 0))
        .collect())
}
