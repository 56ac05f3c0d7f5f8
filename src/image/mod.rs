//! Float image buffers and their files: multi-layer EXR (linear radiance), PNG previews,
//! and false-colour error maps with their legend ([`legend`]).

pub mod atomic;
pub mod exr;
pub mod legend;
pub mod png;
#[cfg(feature = "tev")]
pub mod tev;

use glam::Vec3;

/// A linear-RGB float image, row-major, row 0 at the top.
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `width * height` pixels, row-major, row 0 at the top.
    pub pixels: Vec<Vec3>,
}

impl Image {
    /// A black image.
    pub fn new(width: u32, height: u32) -> Image {
        Image {
            width,
            height,
            pixels: vec![Vec3::ZERO; width as usize * height as usize],
        }
    }

    /// The pixel at column `i`, row `j`.
    pub fn get(&self, i: u32, j: u32) -> Vec3 {
        self.pixels[j as usize * self.width as usize + i as usize]
    }

    /// Sets the pixel at column `i`, row `j`.
    pub fn set(&mut self, i: u32, j: u32, v: Vec3) {
        let w = self.width as usize;
        self.pixels[j as usize * w + i as usize] = v;
    }

    /// The mean pixel, summed in f64 in row-major order (deterministic).
    pub fn mean(&self) -> Vec3 {
        if self.pixels.is_empty() {
            return Vec3::ZERO;
        }
        let mut s = [0f64; 3];
        for p in &self.pixels {
            s[0] += f64::from(p.x);
            s[1] += f64::from(p.y);
            s[2] += f64::from(p.z);
        }
        let n = self.pixels.len() as f64;
        Vec3::new((s[0] / n) as f32, (s[1] / n) as f32, (s[2] / n) as f32)
    }
}
