//! Diffuse textures: immutable images of linear albedo, looked up with bilinear filtering
//! and wrap (repeat) addressing.
//!
//! # Conventions
//!
//! * **Decoding.** Image files (PNG or JPEG, through the `image` crate) are taken as sRGB
//!   encoded, whatever colour chunks they carry (`gAMA`, `iCCP`, ... are ignored), and
//!   decoded to linear RGB once, at load, with the exact sRGB curve
//!   ([`srgb_to_linear`]): `c / 12.92` for `c <= 0.04045`, `((c + 0.055) / 1.055)^2.4`
//!   above, `c` being the stored value over 255 (8-bit) or 65535 (16-bit). Grey images
//!   are expanded to RGB; alpha is ignored (no cut-outs).
//! * **Texel grid.** Texel `(i, j)` is column `i` from the left and row `j` from the *top*
//!   of the image file. OBJ texture coordinates `(u, v)` run to the right and *upward*, so
//!   `v` is flipped: the continuous texel coordinates of `(u, v)` are
//!
//!   ```text
//!   x = u * W - 0.5        y = (1 - v) * H - 0.5
//!   ```
//!
//!   and texel `(i, j)`'s centre (`x = i`, `y = j`) is at `u = (i + 0.5) / W`,
//!   `v = 1 - (j + 0.5) / H`: texel centres at `+0.5`. `(0, 0)` is the bottom-left corner
//!   of the image, `(1, 1)` the top-right one.
//! * **Filtering.** Bilinear between the four texels around `(x, y)`: with
//!   `i0 = floor(x)`, `fx = x - i0` (likewise `j0`, `fy`),
//!   `(1-fx)(1-fy) T[i0,j0] + fx(1-fy) T[i0+1,j0] + (1-fx)fy T[i0,j0+1] + fx fy T[i0+1,j0+1]`.
//! * **Addressing.** Wrap: indices are taken modulo `W` and `H` (`rem_euclid`), so the
//!   texture repeats with period 1 in `u` and `v`, and coordinates outside `[0, 1]` tile it.
//!
//! Coordinates are computed in `f64`, so that the period stays exact for large `u, v`.

use std::path::Path;

use glam::{Vec2, Vec3};
use image::{DynamicImage, ImageReader};

/// The largest width or height of a texture, in texels.
pub const MAX_TEXTURE_SIDE: u32 = 16384;

/// The largest number of texels of a texture (`2^26`: 768 MiB of linear RGB floats).
pub const MAX_TEXTURE_TEXELS: u64 = 1 << 26;

/// Bytes of one decoded texture texel as the scene holds it (linear RGB, three `f32`).
pub const TEXTURE_BYTES_PER_TEXEL: u64 = 12;

/// Bytes one texel takes in passing while a texture is decoded, besides
/// [`TEXTURE_BYTES_PER_TEXEL`]: the decoder's image (up to 8 bytes, 16-bit RGBA) and its
/// 16-bit RGB conversion (6 bytes).
pub const TEXTURE_DECODE_BYTES_PER_TEXEL: u64 = 14;

/// The sRGB electro-optical transfer function: an encoded value `c` in `[0, 1]` to linear.
pub fn srgb_to_linear(c: f64) -> f64 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// An immutable image of linear RGB albedo (see the module documentation).
#[derive(Clone, Debug, PartialEq)]
pub struct Texture {
    width: u32,
    height: u32,
    /// Row-major, row 0 at the top of the image file.
    texels: Vec<Vec3>,
}

impl Texture {
    /// A texture of `width` x `height` linear texels, row-major with row 0 at the top.
    /// `None` when a side is zero, the sizes exceed [`MAX_TEXTURE_SIDE`] or
    /// [`MAX_TEXTURE_TEXELS`], or `texels` does not hold `width * height` values.
    pub fn new(width: u32, height: u32, texels: Vec<Vec3>) -> Option<Texture> {
        let ok = width > 0
            && height > 0
            && width <= MAX_TEXTURE_SIDE
            && height <= MAX_TEXTURE_SIDE
            && u64::from(width) * u64::from(height) <= MAX_TEXTURE_TEXELS
            && texels.len() == width as usize * height as usize;
        ok.then_some(Texture {
            width,
            height,
            texels,
        })
    }

    /// A texture from 8-bit sRGB-encoded RGB triples (row-major, row 0 at the top),
    /// decoded with [`srgb_to_linear`]. `None` as for [`Texture::new`].
    pub fn from_srgb8(width: u32, height: u32, rgb: &[u8]) -> Option<Texture> {
        let table: Vec<f32> = (0..=255u8)
            .map(|c| srgb_to_linear(f64::from(c) / 255.0) as f32)
            .collect();
        let texels = rgb
            .chunks_exact(3)
            .map(|c| {
                Vec3::new(
                    table[c[0] as usize],
                    table[c[1] as usize],
                    table[c[2] as usize],
                )
            })
            .collect::<Vec<_>>();
        if texels.len() * 3 != rgb.len() {
            return None;
        }
        Texture::new(width, height, texels)
    }

    /// A texture from a decoded image: 8-bit images through [`Texture::from_srgb8`], deeper
    /// ones (16-bit PNG) with their values over 65535. Errors name the problem (not the
    /// file: the caller does).
    pub fn from_image(image: &DynamicImage) -> Result<Texture, String> {
        let (width, height) = (image.width(), image.height());
        if width == 0 || height == 0 {
            return Err(format!("the image is empty ({width} x {height} texels)"));
        }
        if width > MAX_TEXTURE_SIDE
            || height > MAX_TEXTURE_SIDE
            || u64::from(width) * u64::from(height) > MAX_TEXTURE_TEXELS
        {
            return Err(format!(
                "the image is too large ({width} x {height} texels; at most \
                 {MAX_TEXTURE_SIDE} per side and {MAX_TEXTURE_TEXELS} in all)"
            ));
        }
        let deep = matches!(
            image,
            DynamicImage::ImageLuma16(_)
                | DynamicImage::ImageLumaA16(_)
                | DynamicImage::ImageRgb16(_)
                | DynamicImage::ImageRgba16(_)
        );
        let texture = if deep {
            let rgb = image.to_rgb16();
            let texels = rgb
                .pixels()
                .map(|p| {
                    let f = |c: u16| srgb_to_linear(f64::from(c) / 65535.0) as f32;
                    Vec3::new(f(p.0[0]), f(p.0[1]), f(p.0[2]))
                })
                .collect();
            Texture::new(width, height, texels)
        } else {
            Texture::from_srgb8(width, height, image.to_rgb8().as_raw())
        };
        texture.ok_or_else(|| "inconsistent image data from the decoder".to_owned())
    }

    /// Loads a PNG or JPEG file (the format is taken from the content, not the name).
    /// Errors (a message naming the problem, for the caller to put beside the file's name):
    /// the file cannot be read, is not a regular file (`/dev/zero`, a pipe), is not a PNG or
    /// JPEG image, is corrupt, empty or too large,
    /// or is a palette PNG with a pixel whose index lies beyond its palette (decoders make
    /// such pixels black; the albedo would be silently wrong).
    pub fn load(path: &Path) -> Result<Texture, String> {
        Texture::load_within(path, u64::MAX)
    }

    /// [`Texture::load`], refusing before decoding a texture whose decoding would take more
    /// than `available` bytes: [`TEXTURE_BYTES_PER_TEXEL`] plus
    /// [`TEXTURE_DECODE_BYTES_PER_TEXEL`] per texel, from the
    /// image's header. The scene loader gives it what remains of the run's memory limit
    /// after the textures already loaded, so that many textures, each within its own limit,
    /// cannot together exhaust the machine.
    pub fn load_within(path: &Path, available: u64) -> Result<Texture, String> {
        if path.is_dir() {
            return Err("is a directory, not an image file".to_owned());
        }
        let file = std::fs::File::open(path).map_err(|e| e.to_string())?;
        let metadata = file.metadata().map_err(|e| e.to_string())?;
        if !metadata.is_file() {
            return Err(
                "is not a regular file (a device, pipe or socket), not an image file".to_owned(),
            );
        }
        if metadata.len() == 0 {
            return Err("the file is empty (0 bytes)".to_owned());
        }
        // No format from the file name: only the content decides.
        let reader = ImageReader::new(std::io::BufReader::new(file))
            .with_guessed_format()
            .map_err(|e| e.to_string())?;
        if reader.format().is_none() {
            return Err("not a PNG or JPEG image (unrecognised content)".to_owned());
        }
        let (width, height) = ImageReader::new(std::io::BufReader::new(
            std::fs::File::open(path).map_err(|e| e.to_string())?,
        ))
        .with_guessed_format()
        .map_err(|e| e.to_string())?
        .into_dimensions()
        .map_err(|e| e.to_string())?;
        decode_checked(reader, (width, height), available, || {
            let file = std::fs::File::open(path).map_err(|e| e.to_string())?;
            check_palette_indices(std::io::BufReader::new(file))
        })
    }

    /// [`Texture::load_within`] for an image held in memory (a glTF file's embedded or
    /// `data:` image): PNG or JPEG by content, refused before decoding when it would take
    /// more than `available` bytes. Errors as [`Texture::load_within`]'s.
    pub fn decode_within(bytes: &[u8], available: u64) -> Result<Texture, String> {
        if bytes.is_empty() {
            return Err("the image is empty (0 bytes)".to_owned());
        }
        let reader = || {
            ImageReader::new(std::io::Cursor::new(bytes))
                .with_guessed_format()
                .map_err(|e| e.to_string())
        };
        let decoder = reader()?;
        if decoder.format().is_none() {
            return Err("not a PNG or JPEG image (unrecognised content)".to_owned());
        }
        let (width, height) = reader()?.into_dimensions().map_err(|e| e.to_string())?;
        decode_checked(decoder, (width, height), available, || {
            check_palette_indices(std::io::Cursor::new(bytes))
        })
    }

    /// The linear texels, row-major with row 0 at the top.
    pub fn texels(&self) -> &[Vec3] {
        &self.texels
    }

    /// The width `W` in texels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// The height `H` in texels.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// The linear value of texel `(i, j)` (column `i`, row `j` from the top), with wrap
    /// addressing.
    pub fn texel(&self, i: i64, j: i64) -> Vec3 {
        let i = i.rem_euclid(i64::from(self.width)) as usize;
        let j = j.rem_euclid(i64::from(self.height)) as usize;
        self.texels[j * self.width as usize + i]
    }

    /// The bilinearly filtered, wrapped value at texture coordinates `uv` (see the module
    /// documentation). Non-finite coordinates give zero.
    pub fn sample(&self, uv: Vec2) -> Vec3 {
        if !uv.is_finite() {
            return Vec3::ZERO;
        }
        let x = f64::from(uv.x) * f64::from(self.width) - 0.5;
        let y = (1.0 - f64::from(uv.y)) * f64::from(self.height) - 0.5;
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = ((x - x0) as f32, (y - y0) as f32);
        // Reduce before converting, so that huge coordinates keep their place in the period.
        let i0 = x0.rem_euclid(f64::from(self.width)) as i64;
        let j0 = y0.rem_euclid(f64::from(self.height)) as i64;
        let t00 = self.texel(i0, j0);
        let t10 = self.texel(i0 + 1, j0);
        let t01 = self.texel(i0, j0 + 1);
        let t11 = self.texel(i0 + 1, j0 + 1);
        (t00 * (1.0 - fx) + t10 * fx) * (1.0 - fy) + (t01 * (1.0 - fx) + t11 * fx) * fy
    }

    /// The mean of all texels (in `f64`, in row-major order): the mean albedo of a surface
    /// that the texture covers a whole number of times.
    pub fn mean(&self) -> Vec3 {
        let mut s = [0f64; 3];
        for t in &self.texels {
            s[0] += f64::from(t.x);
            s[1] += f64::from(t.y);
            s[2] += f64::from(t.z);
        }
        let n = self.texels.len() as f64;
        Vec3::new((s[0] / n) as f32, (s[1] / n) as f32, (s[2] / n) as f32)
    }
}

/// The part of [`Texture::load_within`] and [`Texture::decode_within`] after the header:
/// refuses an image of `width x height` texels whose decoding would take more than `available`
/// bytes, decodes it within [`MAX_TEXTURE_SIDE`], and runs `palette_check` on a PNG.
fn decode_checked<R: std::io::BufRead + std::io::Seek>(
    mut reader: ImageReader<R>,
    (width, height): (u32, u32),
    available: u64,
    palette_check: impl FnOnce() -> Result<(), String>,
) -> Result<Texture, String> {
    let needed = (u64::from(width) * u64::from(height))
        .saturating_mul(TEXTURE_BYTES_PER_TEXEL + TEXTURE_DECODE_BYTES_PER_TEXEL);
    if needed > available {
        return Err(format!(
            "decoding its {width}x{height} texels would need about {}, beyond the {} \
             left of the run's memory limit after the textures loaded before it (set {} \
             in GiB to change the limit)",
            crate::settings::format_bytes(needed),
            crate::settings::format_bytes(available),
            crate::settings::MEMORY_LIMIT_ENV
        ));
    }
    let mut limits = image::Limits::default();
    limits.max_image_width = Some(MAX_TEXTURE_SIDE);
    limits.max_image_height = Some(MAX_TEXTURE_SIDE);
    reader.limits(limits);
    let is_png = reader.format() == Some(image::ImageFormat::Png);
    let image = reader.decode().map_err(|e| e.to_string())?;
    if is_png {
        palette_check()?;
    }
    Texture::from_image(&image)
}

/// For a palette (indexed) PNG, an error naming the first pixel whose index lies beyond
/// the palette (`PLTE`'s entries); `Ok` for any other PNG. The file is read again (from
/// `source`), rows decoded without expansion.
fn check_palette_indices<R: std::io::BufRead + std::io::Seek>(source: R) -> Result<(), String> {
    let mut decoder = png::Decoder::new(source);
    decoder.set_transformations(png::Transformations::IDENTITY);
    let mut reader = decoder.read_info().map_err(|e| e.to_string())?;
    let info = reader.info();
    if info.color_type != png::ColorType::Indexed {
        return Ok(());
    }
    let entries = info.palette.as_ref().map_or(0, |p| p.len() / 3);
    let bits = match info.bit_depth {
        png::BitDepth::One => 1,
        png::BitDepth::Two => 2,
        png::BitDepth::Four => 4,
        _ => 8,
    };
    let width = info.width;
    let (Some(size), Some(line)) = (reader.output_buffer_size(), reader.output_line_size(width))
    else {
        return Err("the image is too large to decode".to_owned());
    };
    let mut buffer = vec![0u8; size];
    reader.next_frame(&mut buffer).map_err(|e| e.to_string())?;
    let per_byte = 8 / bits;
    let mask = ((1u16 << bits) - 1) as u8;
    for (y, row) in buffer.chunks_exact(line.max(1)).enumerate() {
        for x in 0..width as usize {
            let shift = 8 - bits * (x % per_byte + 1);
            let index = usize::from((row[x / per_byte] >> shift) & mask);
            if index >= entries {
                return Err(format!(
                    "the pixel at column {x}, row {y} has palette index {index}, beyond the \
                     palette's {entries} entries"
                ));
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 2 x 2 texture: top row red, green; bottom row blue, white (8-bit sRGB values).
    fn two_by_two() -> Texture {
        let rgb = [
            255, 0, 0, /**/ 0, 255, 0, //
            0, 0, 255, /**/ 255, 255, 255,
        ];
        match Texture::from_srgb8(2, 2, &rgb) {
            Some(t) => t,
            None => panic!("rejected"),
        }
    }

    #[test]
    fn srgb_decode_exact_values() {
        assert_eq!(srgb_to_linear(0.0), 0.0);
        assert_eq!(srgb_to_linear(1.0), 1.0);
        // Linear segment.
        assert_eq!(srgb_to_linear(10.0 / 255.0), 10.0 / 255.0 / 12.92);
        // Power segment: 128/255 decodes to ((128/255 + 0.055) / 1.055)^2.4 = 0.2158605001.
        assert!((srgb_to_linear(128.0 / 255.0) - 0.215_860_500_114).abs() < 1e-12);
        // The two segments meet (continuity at the threshold to 1e-7).
        let c = 0.04045;
        assert!((c / 12.92 - ((c + 0.055) / 1.055f64).powf(2.4)).abs() < 1e-7);
        let t = match Texture::from_srgb8(1, 1, &[10, 128, 255]) {
            Some(t) => t,
            None => panic!("rejected"),
        };
        let v = t.texel(0, 0);
        assert_eq!(v.x, (10.0 / 255.0 / 12.92) as f32);
        assert_eq!(v.y, srgb_to_linear(128.0 / 255.0) as f32);
        assert_eq!(v.z, 1.0);
    }

    #[test]
    fn texel_centres_return_the_texels_v_flipped() {
        let t = two_by_two();
        // Texel (0, 0) is the top-left (red): u = 0.25, v = 0.75.
        assert_eq!(t.sample(Vec2::new(0.25, 0.75)), Vec3::X);
        assert_eq!(t.sample(Vec2::new(0.75, 0.75)), Vec3::Y);
        assert_eq!(t.sample(Vec2::new(0.25, 0.25)), Vec3::Z);
        assert_eq!(t.sample(Vec2::new(0.75, 0.25)), Vec3::ONE);
        // Whole periods away: the same values (wrap).
        assert_eq!(t.sample(Vec2::new(3.25, -1.25)), Vec3::X);
        assert_eq!(t.sample(Vec2::new(-0.25, 1.75)), Vec3::Y);
    }

    #[test]
    fn bilinear_weights_and_wrap_at_the_edges() {
        let t = two_by_two();
        // Midway between all four texel centres: their mean.
        assert_eq!(t.sample(Vec2::new(0.5, 0.5)), Vec3::new(0.5, 0.5, 0.5));
        // u = 0 on the top row's centre line: midway between column 1 (wrapped) and 0.
        assert_eq!(t.sample(Vec2::new(0.0, 0.75)), Vec3::new(0.5, 0.5, 0.0));
        // The corner (0, 0) = (1, 1): all four texels, wrapped both ways.
        assert_eq!(t.sample(Vec2::ZERO), Vec3::splat(0.5));
        assert_eq!(t.sample(Vec2::ONE), Vec3::splat(0.5));
        // A quarter of the way from red's centre to green's: weights 3/4, 1/4.
        assert_eq!(t.sample(Vec2::new(0.375, 0.75)), Vec3::new(0.75, 0.25, 0.0));
        // Bilinear in both: fx = 1/4, fy = 1/2 from red's centre.
        let expected =
            (Vec3::X * 0.75 + Vec3::Y * 0.25) * 0.5 + (Vec3::Z * 0.75 + Vec3::ONE * 0.25) * 0.5;
        assert_eq!(t.sample(Vec2::new(0.375, 0.5)), expected);
        // Far away the period is kept exactly (coordinates in f64).
        assert_eq!(t.sample(Vec2::new(1_000_000.25, 0.75)), Vec3::X);
        assert_eq!(t.sample(Vec2::new(f32::NAN, 0.0)), Vec3::ZERO);
    }

    #[test]
    fn mean_and_bad_sizes() {
        assert_eq!(two_by_two().mean(), Vec3::splat(0.5));
        assert!(Texture::new(0, 1, vec![]).is_none());
        assert!(Texture::new(2, 1, vec![Vec3::ZERO]).is_none());
        assert!(Texture::from_srgb8(1, 1, &[1, 2]).is_none());
        assert!(Texture::new(MAX_TEXTURE_SIDE + 1, 1, vec![Vec3::ZERO; 16385]).is_none());
    }

    /// A palette PNG of `width x 1` pixels with the given indices and palette entries.
    fn palette_png(path: &Path, bits: png::BitDepth, indices: &[u8], entries: usize) {
        let file = std::fs::File::create(path).expect("create");
        let width = indices.len() as u32;
        let mut encoder = png::Encoder::new(std::io::BufWriter::new(file), width, 1);
        encoder.set_color(png::ColorType::Indexed);
        encoder.set_depth(bits);
        encoder.set_palette((0..entries * 3).map(|k| (k * 7) as u8).collect::<Vec<u8>>());
        let per_byte = 8 / bits as usize;
        let mut packed = vec![0u8; indices.len().div_ceil(per_byte)];
        for (x, &v) in indices.iter().enumerate() {
            packed[x / per_byte] |= v << (8 - bits as usize * (x % per_byte + 1));
        }
        let mut writer = encoder.write_header().expect("header");
        writer.write_image_data(&packed).expect("data");
    }

    #[test]
    fn palette_indices_beyond_the_palette_are_refused() {
        let dir = tempfile::tempdir().expect("temp dir");
        let path = dir.path().join("p.png");
        // In range: loads, with the palette's colours.
        palette_png(&path, png::BitDepth::Two, &[0, 1, 2, 1, 0], 3);
        let t = Texture::load(&path).expect("a valid palette PNG");
        assert_eq!(t.width(), 5);
        // Index 3 of a 3-entry palette (2 bits), index 200 of 16 (8 bits), index 1 of a
        // one-entry palette (1 bit).
        for (bits, indices, entries, bad) in [
            (png::BitDepth::Two, vec![0u8, 1, 3, 2], 3usize, "column 2"),
            (png::BitDepth::Eight, vec![5, 200], 16, "index 200"),
            (png::BitDepth::One, vec![0, 0, 0, 1], 1, "column 3"),
        ] {
            palette_png(&path, bits, &indices, entries);
            let e = Texture::load(&path).expect_err("an index beyond the palette");
            assert!(e.contains("beyond the palette") && e.contains(bad), "{e}");
        }
    }
}
