//! Multi-layer 32-bit float OpenEXR files: the program's real output.
//!
//! Every value in these files is a linear quantity in the program's physical units: colour
//! layers hold outgoing radiance (linear RGB, W sr^-1 m^-2 per channel), `position` holds
//! world-space metres, `normal` unit vectors, `depth` distances. Nothing is tone mapped,
//! clamped or scaled.
//!
//! # Layout
//!
//! [`write_layers`] writes one single-part, scan-line EXR in which every layer is a group of
//! channels sharing the prefix `LAYER.`, the convention EXR viewers display as layers:
//!
//! | [`Channels`] variant | channels written |
//! | --- | --- |
//! | [`Channels::Rgb`] | `LAYER.R`, `LAYER.G`, `LAYER.B` |
//! | [`Channels::Xyz`] | `LAYER.X`, `LAYER.Y`, `LAYER.Z` |
//! | [`Channels::Depth`] | `LAYER.Z` |
//!
//! A layer with the empty name writes plain `R`, `G`, `B` (or `X`, `Y`, `Z`, or `Z`), which
//! every viewer shows as the main image. All channels are 32-bit float, compressed
//! losslessly (ZIP, 16 scan lines per block), with the data window equal to the display
//! window `(0, 0)`-`(width - 1, height - 1)`. Row 0 is the top of the image, as everywhere
//! in this crate (EXR's own y axis points down, so no flip is involved).
//!
//! # Determinism
//!
//! The bytes written are a pure function of the arguments: compression runs sequentially in
//! the calling thread (the `exr` crate's parallel compressor builds its own thread pool and,
//! with its default "unspecified" line order, writes blocks in completion order), the line
//! order is "increasing", and no time stamps or other ambient data are stored. The same
//! input therefore gives the same file for any thread count, which lets users compare files
//! by hash.
//!
//! # Reading
//!
//! [`read_channels`] reads every channel of every part of any flat (non-deep) EXR file into a
//! [`ChannelSet`]; [`read_rgb`], [`read_xyz`] and [`read_depth`] are shorthands for its
//! accessors. Half-float and integer channels are converted to `f32`. A single-part file's
//! channels keep their names. In a multi-part file every part must have the same size, and
//! a named part's channels are reported as `PART.CHANNEL` (unless the channel name already
//! starts with `PART.`), so that the multi-part layout other tools write reads like the
//! layered one this module writes. Only the data window is read; the display window is
//! ignored.

use std::io::{BufReader, Seek};
use std::path::{Path, PathBuf};

use ::exr::prelude as x;
use ::exr::prelude::{ReadChannels, ReadLayers, WritableImage};
use glam::Vec3;

use super::Image;
use super::atomic::write_atomically;
use crate::error::{Error, Result};

/// The longest channel name written (OpenEXR's limit for "long names").
const MAX_CHANNEL_NAME: usize = 255;

/// The data of one layer to write, borrowed from the caller. Each slice holds one value per
/// pixel, row-major, row 0 at the top.
#[derive(Clone, Copy, Debug)]
pub enum Channels<'a> {
    /// A colour: channels `LAYER.R`, `LAYER.G`, `LAYER.B` from each vector's `x`, `y`, `z`.
    Rgb(&'a [Vec3]),
    /// A vector (position, normal): channels `LAYER.X`, `LAYER.Y`, `LAYER.Z`.
    Xyz(&'a [Vec3]),
    /// A scalar (depth): the single channel `LAYER.Z`.
    Depth(&'a [f32]),
}

impl Channels<'_> {
    /// The number of pixels this data covers.
    fn len(&self) -> usize {
        match self {
            Channels::Rgb(v) | Channels::Xyz(v) => v.len(),
            Channels::Depth(v) => v.len(),
        }
    }
}

/// One named layer of a multi-layer EXR file.
#[derive(Clone, Copy, Debug)]
pub struct Layer<'a> {
    /// The channel prefix: `direct`, `indirect`, `position`, ... (the empty string writes
    /// unprefixed channels). Printable ASCII only.
    pub name: &'a str,
    /// The pixel data.
    pub channels: Channels<'a>,
}

impl<'a> Layer<'a> {
    /// A colour layer `name.R/G/B` of `pixels` ([`Channels::Rgb`]).
    pub fn rgb(name: &'a str, pixels: &'a [Vec3]) -> Layer<'a> {
        Layer {
            name,
            channels: Channels::Rgb(pixels),
        }
    }

    /// A vector layer `name.X/Y/Z` of `pixels` ([`Channels::Xyz`]).
    pub fn xyz(name: &'a str, pixels: &'a [Vec3]) -> Layer<'a> {
        Layer {
            name,
            channels: Channels::Xyz(pixels),
        }
    }

    /// A scalar layer `name.Z` of `values` ([`Channels::Depth`]).
    pub fn depth(name: &'a str, values: &'a [f32]) -> Layer<'a> {
        Layer {
            name,
            channels: Channels::Depth(values),
        }
    }
}

/// Writes `layers` as one multi-layer 32-bit float EXR file, atomically (see
/// [`crate::image::atomic`]). See the [module documentation](self) for the layout.
///
/// # Errors
///
/// - [`Error::Image`] naming `path` when `width` or `height` is 0, there are no layers, a
///   layer's data does not hold exactly `width * height` values, a layer name is not
///   printable ASCII or is too long, or two layers would write the same channel.
/// - [`Error::Write`] naming `path` when the file cannot be written.
pub fn write_layers(path: &Path, width: u32, height: u32, layers: &[Layer]) -> Result<()> {
    let invalid = |message: String| Error::Image {
        path: path.to_path_buf(),
        message,
    };
    if width == 0 || height == 0 {
        return Err(invalid(format!(
            "cannot write an empty {width}x{height} EXR image"
        )));
    }
    if layers.is_empty() {
        return Err(invalid("cannot write an EXR image without layers".into()));
    }
    let pixel_count = width as usize * height as usize;

    let mut channels: Vec<x::AnyChannel<x::FlatSamples>> = Vec::new();
    for layer in layers {
        validate_layer_name(layer.name).map_err(&invalid)?;
        if layer.channels.len() != pixel_count {
            return Err(invalid(format!(
                "layer `{}` has {} values, expected {width} x {height} = {pixel_count}",
                layer.name,
                layer.channels.len()
            )));
        }
        let prefix = if layer.name.is_empty() {
            String::new()
        } else {
            format!("{}.", layer.name)
        };
        let mut push = |suffix: &str, values: Vec<f32>| -> Result<()> {
            let name = format!("{prefix}{suffix}");
            if channels.iter().any(|c| c.name.to_string() == name) {
                return Err(invalid(format!("two layers write the channel `{name}`")));
            }
            let text = x::Text::new_or_none(&name)
                .ok_or_else(|| invalid(format!("invalid channel name `{name}`")))?;
            channels.push(x::AnyChannel::new(text, x::FlatSamples::F32(values)));
            Ok(())
        };
        match layer.channels {
            Channels::Rgb(v) => {
                push("R", v.iter().map(|p| p.x).collect())?;
                push("G", v.iter().map(|p| p.y).collect())?;
                push("B", v.iter().map(|p| p.z).collect())?;
            }
            Channels::Xyz(v) => {
                push("X", v.iter().map(|p| p.x).collect())?;
                push("Y", v.iter().map(|p| p.y).collect())?;
                push("Z", v.iter().map(|p| p.z).collect())?;
            }
            Channels::Depth(v) => push("Z", v.to_vec())?,
        }
    }

    let encoding = x::Encoding {
        compression: x::Compression::ZIP16,
        blocks: x::Blocks::ScanLines,
        line_order: x::LineOrder::Increasing,
    };
    let layer = x::Layer::new(
        (width as usize, height as usize),
        x::LayerAttributes::default(),
        encoding,
        x::AnyChannels::sort(x::SmallVec::from_vec(channels)),
    );
    let image = x::Image::from_layer(layer);
    write_atomically(path, |w| {
        image
            .write()
            .non_parallel()
            .to_buffered(w)
            .map_err(exr_to_io)
    })
}

/// Writes `image` as a single RGB layer named `layer` (the empty string for plain `R`, `G`,
/// `B`). Shorthand for [`write_layers`].
///
/// # Errors
///
/// As [`write_layers`].
pub fn write_rgb(path: &Path, image: &Image, layer: &str) -> Result<()> {
    write_layers(
        path,
        image.width,
        image.height,
        &[Layer {
            name: layer,
            channels: Channels::Rgb(&image.pixels),
        }],
    )
}

/// Checks that `name` can prefix an EXR channel name.
fn validate_layer_name(name: &str) -> std::result::Result<(), String> {
    if !name.bytes().all(|b| b.is_ascii_graphic() || b == b' ') {
        return Err(format!(
            "layer name `{name}` must be printable ASCII (EXR channel names)"
        ));
    }
    if name.len() + 2 > MAX_CHANNEL_NAME {
        return Err(format!(
            "layer name `{name}` is longer than {} characters",
            MAX_CHANNEL_NAME - 2
        ));
    }
    if name.starts_with('.') || name.ends_with('.') {
        return Err(format!(
            "layer name `{name}` must not start or end with `.`"
        ));
    }
    Ok(())
}

/// Converts an `exr` error into an I/O error for [`write_atomically`].
fn exr_to_io(e: x::Error) -> std::io::Error {
    match e {
        x::Error::Io(io) => io,
        other => std::io::Error::other(other.to_string()),
    }
}

/// Every channel of an EXR file, converted to `f32`, in one flat list.
#[derive(Clone, Debug, PartialEq)]
pub struct ChannelSet {
    /// The file the channels were read from (named in error messages).
    pub path: PathBuf,
    /// Width of the data window in pixels.
    pub width: u32,
    /// Height of the data window in pixels.
    pub height: u32,
    /// `(name, values)` pairs, `width * height` values each, row-major, row 0 at the top;
    /// sorted by name within each part, parts in file order.
    pub channels: Vec<(String, Vec<f32>)>,
}

impl ChannelSet {
    /// The channel names, in the order of [`ChannelSet::channels`].
    #[must_use]
    pub fn names(&self) -> Vec<&str> {
        self.channels.iter().map(|(n, _)| n.as_str()).collect()
    }

    /// The values of the channel named exactly `name`, if present.
    #[must_use]
    pub fn get(&self, name: &str) -> Option<&[f32]> {
        self.channels
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v.as_slice())
    }

    /// The layers that hold all three of `LAYER.R`, `LAYER.G`, `LAYER.B`, in channel order.
    /// Plain `R`, `G`, `B` are reported as the empty name.
    #[must_use]
    pub fn rgb_layers(&self) -> Vec<&str> {
        self.layers_with(&["R", "G", "B"])
    }

    /// The layers that hold all of `suffixes` (`LAYER.SUFFIX` for each), in channel order.
    fn layers_with(&self, suffixes: &[&str]) -> Vec<&str> {
        let mut layers: Vec<&str> = Vec::new();
        for (name, _) in &self.channels {
            let prefix = match name.rsplit_once('.') {
                Some((p, _)) => p,
                None => "",
            };
            if !layers.contains(&prefix)
                && suffixes
                    .iter()
                    .all(|s| self.get(&qualified(prefix, s)).is_some())
            {
                layers.push(prefix);
            }
        }
        layers
    }

    /// The channel `LAYER.SUFFIX` (plain `SUFFIX` for the empty layer) or an error listing
    /// the channels present.
    fn require(&self, layer: &str, suffix: &str) -> Result<&[f32]> {
        let name = qualified(layer, suffix);
        self.get(&name).ok_or_else(|| Error::Image {
            path: self.path.clone(),
            message: format!(
                "no channel `{name}`; channels present: {}",
                self.list_names()
            ),
        })
    }

    /// The channel names as a comma-separated list for error messages.
    fn list_names(&self) -> String {
        if self.channels.is_empty() {
            "none".into()
        } else {
            self.names().join(", ")
        }
    }

    /// Three channels `LAYER.A/B/C` zipped into vectors.
    fn vec3(&self, layer: &str, suffixes: [&str; 3]) -> Result<Vec<Vec3>> {
        let a = self.require(layer, suffixes[0])?;
        let b = self.require(layer, suffixes[1])?;
        let c = self.require(layer, suffixes[2])?;
        Ok(a.iter()
            .zip(b)
            .zip(c)
            .map(|((&a, &b), &c)| Vec3::new(a, b, c))
            .collect())
    }

    /// The colour layer `layer` (`LAYER.R/G/B`) as an image.
    ///
    /// With `layer` `None`: the plain `R`, `G`, `B` channels if present, otherwise the only
    /// RGB layer of the file. `Some("")` asks for the plain channels explicitly.
    ///
    /// # Errors
    ///
    /// [`Error::Image`] naming the file when the channels are missing (listing the channels
    /// present), or when `layer` is `None` and the file holds no RGB layer or several
    /// (listing them).
    pub fn rgb(&self, layer: Option<&str>) -> Result<Image> {
        let layer = match layer {
            Some(l) => l,
            None => {
                let found = self.rgb_layers();
                if found.contains(&"") {
                    ""
                } else if let [only] = found.as_slice() {
                    only
                } else if found.is_empty() {
                    return Err(Error::Image {
                        path: self.path.clone(),
                        message: format!(
                            "no RGB channels (neither `R`, `G`, `B` nor `LAYER.R/G/B`); \
                             channels present: {}",
                            self.list_names()
                        ),
                    });
                } else {
                    return Err(Error::Image {
                        path: self.path.clone(),
                        message: format!(
                            "several RGB layers ({}); name the one to read",
                            found.join(", ")
                        ),
                    });
                }
            }
        };
        Ok(Image {
            width: self.width,
            height: self.height,
            pixels: self.vec3(layer, ["R", "G", "B"])?,
        })
    }

    /// The vector layer `layer` (`LAYER.X/Y/Z`, e.g. `position`, `normal`).
    ///
    /// # Errors
    ///
    /// [`Error::Image`] naming the file and listing the channels present when one of the
    /// channels is missing.
    pub fn xyz(&self, layer: &str) -> Result<Vec<Vec3>> {
        self.vec3(layer, ["X", "Y", "Z"])
    }

    /// The scalar layer `layer` (`LAYER.Z`, e.g. `depth`).
    ///
    /// # Errors
    ///
    /// [`Error::Image`] naming the file and listing the channels present when the channel is
    /// missing.
    pub fn depth(&self, layer: &str) -> Result<Vec<f32>> {
        Ok(self.require(layer, "Z")?.to_vec())
    }
}

/// `LAYER.SUFFIX`, or `SUFFIX` for the empty layer.
fn qualified(layer: &str, suffix: &str) -> String {
    if layer.is_empty() {
        suffix.to_string()
    } else {
        format!("{layer}.{suffix}")
    }
}

/// The largest image side [`read_channels`] accepts, in pixels.
pub const MAX_READ_SIDE: u32 = 65536;
/// The most channel values (pixels times channels) [`read_channels`] decodes: 2^30 (4 GiB
/// as f32).
pub const MAX_READ_VALUES: u128 = 1 << 30;

/// Reads every channel of the EXR file at `path` (see the [module documentation](self)).
///
/// # Errors
///
/// - [`Error::Read`] naming `path` when the file cannot be opened.
/// - [`Error::Image`] naming `path` when it is not an EXR file, is truncated or corrupt,
///   holds deep data, sub-sampled channels or parts of different sizes, or two parts give
///   the same channel name, or when its header declares a side above [`MAX_READ_SIDE`] or
///   more than [`MAX_READ_VALUES`] values (refused before anything is allocated).
pub fn read_channels(path: &Path) -> Result<ChannelSet> {
    let file = std::fs::File::open(path).map_err(|e| Error::read(path, e))?;
    let bad = |message: String| Error::Image {
        path: path.to_path_buf(),
        message,
    };
    // Refuse absurd sizes from the header before the decoder allocates for them.
    if let Ok(Ok(meta)) = std::panic::catch_unwind(|| {
        ::exr::meta::MetaData::read_from_buffered(BufReader::new(&file), false)
    }) {
        let mut values = 0u128;
        for h in &meta.headers {
            let (w, hgt) = (h.layer_size.width() as u128, h.layer_size.height() as u128);
            if w > u128::from(MAX_READ_SIDE) || hgt > u128::from(MAX_READ_SIDE) {
                return Err(bad(format!(
                    "the header declares a {w}x{hgt} image; sides above {MAX_READ_SIDE} are refused"
                )));
            }
            values += w * hgt * h.channels.list.len() as u128;
        }
        if values > MAX_READ_VALUES {
            return Err(bad(format!(
                "the header declares {values} channel values ({:.1} GiB as f32); at most {MAX_READ_VALUES} are read",
                values as f64 * 4.0 / (1u64 << 30) as f64
            )));
        }
    }
    let file = std::fs::File::open(path).map_err(|e| Error::read(path, e))?;
    let mut reader = BufReader::new(file);
    // A decoder bug must not take the program down: report it as a corrupt file.
    let decoded = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        x::read()
            .no_deep_data()
            .largest_resolution_level()
            .all_channels()
            .all_layers()
            .all_attributes()
            .pedantic()
            .from_buffered(&mut reader)
    }));
    let image = match decoded {
        Ok(Ok(image)) => image,
        Ok(Err(e)) => return Err(bad(describe_exr_error(e, &mut reader))),
        Err(_) => return Err(bad("not a valid EXR file (the decoder failed)".into())),
    };

    let mut size: Option<(usize, usize)> = None;
    let mut channels: Vec<(String, Vec<f32>)> = Vec::new();
    let part_count = image.layer_data.len();
    for (index, part) in image.layer_data.iter().enumerate() {
        let part_size = (part.size.width(), part.size.height());
        let part_label = match &part.attributes.layer_name {
            Some(n) => format!("part `{n}`"),
            None => format!("part {index}"),
        };
        match size {
            None => size = Some(part_size),
            Some(s) if s != part_size => {
                return Err(bad(format!(
                    "the file's parts differ in size ({}x{} and {}x{} for {part_label}); \
                     only parts of one size are supported",
                    s.0, s.1, part_size.0, part_size.1
                )));
            }
            Some(_) => {}
        }
        let prefix = match &part.attributes.layer_name {
            Some(n) if part_count > 1 => Some(n.to_string()),
            _ => None,
        };
        for channel in &part.channel_data.list {
            let raw = channel.name.to_string();
            let name = match &prefix {
                Some(p) if !p.is_empty() && !raw.starts_with(&format!("{p}.")) => {
                    format!("{p}.{raw}")
                }
                _ => raw,
            };
            if channel.sampling != x::Vec2(1, 1) {
                return Err(bad(format!(
                    "channel `{name}` is sub-sampled ({}x{}), which is not supported",
                    channel.sampling.x(),
                    channel.sampling.y()
                )));
            }
            let values: Vec<f32> = match &channel.sample_data {
                x::FlatSamples::F32(v) => v.clone(),
                other => other.values_as_f32().collect(),
            };
            if values.len() != part_size.0 * part_size.1 {
                return Err(bad(format!(
                    "channel `{name}` holds {} samples, expected {}",
                    values.len(),
                    part_size.0 * part_size.1
                )));
            }
            if channels.iter().any(|(n, _)| *n == name) {
                return Err(bad(format!(
                    "the channel `{name}` appears in more than one part"
                )));
            }
            channels.push((name, values));
        }
    }
    let (w, h) = size.unwrap_or((0, 0));
    let to_u32 =
        |v: usize| u32::try_from(v).map_err(|_| bad(format!("image dimension {v} is too large")));
    Ok(ChannelSet {
        path: path.to_path_buf(),
        width: to_u32(w)?,
        height: to_u32(h)?,
        channels,
    })
}

/// A message for a failed EXR decode, distinguishing a non-EXR file and a truncated one.
fn describe_exr_error<R: std::io::Read + Seek>(e: x::Error, reader: &mut R) -> String {
    // The magic number tells an EXR file from anything else.
    let mut magic = [0u8; 4];
    let is_exr = reader.rewind().is_ok() && reader.read_exact(&mut magic).is_ok() && {
        magic == [0x76, 0x2f, 0x31, 0x01]
    };
    if !is_exr {
        return "not an EXR file".into();
    }
    match e {
        // `exr` reports an unexpected end of file as this `Invalid` message.
        x::Error::Invalid(what) if what == "reference to missing bytes" => {
            "truncated or corrupt EXR file (the data ends early)".into()
        }
        x::Error::Invalid(what) => format!("corrupt EXR file: {what}"),
        x::Error::Io(io) => format!("cannot read EXR data: {io}"),
        x::Error::NotSupported(what) => format!("unsupported EXR feature: {what}"),
        x::Error::Aborted => "reading the EXR file was aborted".into(),
    }
}

/// Reads the colour layer `layer` of the EXR file at `path` as an image. With `None`, reads
/// the plain `R`, `G`, `B` channels if present, otherwise the file's only RGB layer.
///
/// # Errors
///
/// As [`read_channels`] and [`ChannelSet::rgb`]; a missing layer's error lists the channels
/// present.
pub fn read_rgb(path: &Path, layer: Option<&str>) -> Result<Image> {
    read_channels(path)?.rgb(layer)
}

/// Reads the vector layer `layer` (`LAYER.X/Y/Z`) of the EXR file at `path`, returning
/// `(width, height, values)`.
///
/// # Errors
///
/// As [`read_channels`] and [`ChannelSet::xyz`].
pub fn read_xyz(path: &Path, layer: &str) -> Result<(u32, u32, Vec<Vec3>)> {
    let set = read_channels(path)?;
    let values = set.xyz(layer)?;
    Ok((set.width, set.height, values))
}

/// Reads the scalar layer `layer` (`LAYER.Z`) of the EXR file at `path`, returning
/// `(width, height, values)`.
///
/// # Errors
///
/// As [`read_channels`] and [`ChannelSet::depth`].
pub fn read_depth(path: &Path, layer: &str) -> Result<(u32, u32, Vec<f32>)> {
    let set = read_channels(path)?;
    let values = set.depth(layer)?;
    Ok((set.width, set.height, values))
}
