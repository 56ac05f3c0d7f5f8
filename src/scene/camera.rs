//! The pinhole camera.
//!
//! Conventions (`docs/definitions.md`): right-handed world, y up; pixel `(i, j)` has `j = 0` at the top
//! of the image; pixel centres are at `+0.5`. Normalised device coordinates follow glam's
//! [`transform`]: `x` right and `y` up in [-1, 1], depth `z` in [0, 1].

use glam::{Mat4, Vec3};

use crate::error::{Error, Result};
use crate::scene::transform;

/// The largest image side accepted, in pixels.
pub const MAX_IMAGE_SIDE: u32 = 16384;

/// The largest image accepted, in pixels (`width * height`): 8192 x 8192. Larger images
/// are refused before any work starts, with the memory they would need.
pub const MAX_IMAGE_PIXELS: u64 = 1 << 26;

/// An upper estimate of the bytes one image pixel occupies while the heaviest command
/// (`rsm study`: G-buffer, every quantity, its halves and error terms) runs; used only to
/// tell the user how much memory a refused image would need.
pub const BYTES_PER_PIXEL: u64 = 512;

/// A pinhole camera.
#[derive(Clone, Debug, PartialEq)]
pub struct Camera {
    /// Position of the pinhole, metres.
    pub eye: Vec3,
    /// A point the camera looks at, metres.
    pub target: Vec3,
    /// The world direction that appears up in the image (need not be orthogonal to the view).
    pub up: Vec3,
    /// Vertical field of view, degrees, in (0, 180).
    pub fov_y_degrees: f32,
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
}

impl Camera {
    /// Default of [`Camera::up`] (scene-file key `camera.up`): world `+y`.
    pub const DEFAULT_UP: Vec3 = Vec3::Y;
    /// Default of [`Camera::fov_y_degrees`] (scene-file key `camera.fov`), degrees.
    pub const DEFAULT_FOV_Y_DEGREES: f32 = 45.0;
    /// The smallest vertical field of view per pixel row, degrees (`1e-5`, about
    /// `1.7e-7` rad): [`Camera::fov_y_degrees`] must be at least this times
    /// [`Camera::height`] (0.0048 degrees at 480 rows). Below it neighbouring pixels see
    /// points closer than `f32` positions resolve (measured on the Cornell box at 64 x 48:
    /// 1e-4 degrees gives every pixel its own point, 1e-5 only 77 distinct points, and under
    /// about 1e-38 the image is black).
    pub const MIN_FOV_PER_ROW_DEGREES: f32 = 1e-5;
    /// Default of [`Camera::width`] (scene-file key `camera.width`), pixels.
    pub const DEFAULT_WIDTH: u32 = 640;
    /// Default of [`Camera::height`] (scene-file key `camera.height`), pixels.
    pub const DEFAULT_HEIGHT: u32 = 480;

    /// This camera resized to `width` pixels wide with the height that keeps its aspect
    /// (rounded, at least 1), checked ([`Camera::validate`]). `why` says who resizes it, for
    /// the message (`rsm sweep renders 320 pixels wide unless --width or --height is
    /// given`).
    ///
    /// # Errors
    ///
    /// An [`Error::Parameter`] naming what the user wrote, `camera.width` and
    /// `camera.height` with their values, then the size they were turned into and why,
    /// and what is wrong with it: the user never wrote the derived height.
    pub fn resized_to_width(&self, width: u32, why: &str) -> Result<Camera> {
        let aspect = f64::from(self.height) / f64::from(self.width.max(1));
        let height = (f64::from(width) * aspect)
            .round()
            .clamp(1.0, f64::from(u32::MAX)) as u32;
        let resized = Camera {
            width,
            height,
            ..self.clone()
        };
        resized.validate().map_err(|e| match e {
            Error::Parameter { field, message }
                if field == "camera.width" || field == "camera.height" || field == "camera.fov" =>
            {
                Error::parameter(
                    format!(
                        "camera.width and camera.height ({} x {})",
                        self.width, self.height
                    ),
                    format!(
                        "{why}, keeping the aspect, which makes {width} x {height}: {field}: \
                         {message}"
                    ),
                )
            }
            other => other,
        })?;
        Ok(resized)
    }

    /// Checks the camera; the error names the field (`camera.<field>`).
    pub fn validate(&self) -> Result<()> {
        for (name, v) in [("eye", self.eye), ("target", self.target), ("up", self.up)] {
            if !v.is_finite() {
                return Err(Error::parameter(
                    format!("camera.{name}"),
                    format!("{v} is not finite"),
                ));
            }
        }
        let forward = self.target - self.eye;
        // A view direction whose length overflows f32 (eye or target beyond about 1e19 m)
        // cannot be normalised: say so, rather than blame `up`.
        if !forward.is_finite() || !forward.length_squared().is_finite() {
            return Err(Error::parameter(
                "camera.eye",
                format!(
                    "the eye {} and target {} are too far apart ({:e} m) for f32 \
                     arithmetic; keep the camera within about 1e18 m of its target",
                    self.eye,
                    self.target,
                    self.target.as_dvec3().distance(self.eye.as_dvec3())
                ),
            ));
        }
        if forward.length_squared() < 1e-12 {
            return Err(Error::parameter(
                "camera.target",
                "the target coincides with the eye",
            ));
        }
        if self.up.length_squared() < 1e-12
            || forward.normalize().cross(self.up.normalize()).length() < 1e-4
        {
            return Err(Error::parameter(
                "camera.up",
                format!("{} is zero or parallel to the view direction", self.up),
            ));
        }
        if !(self.fov_y_degrees.is_finite()
            && self.fov_y_degrees > 0.0
            && self.fov_y_degrees < 180.0)
        {
            return Err(Error::parameter(
                "camera.fov",
                format!("{} is out of range (0, 180) degrees", self.fov_y_degrees),
            ));
        }
        for (name, v) in [("width", self.width), ("height", self.height)] {
            if v == 0 || v > MAX_IMAGE_SIDE {
                return Err(Error::parameter(
                    format!("camera.{name}"),
                    format!("{v} is out of range 1..={MAX_IMAGE_SIDE} pixels"),
                ));
            }
        }
        let per_row = self.fov_y_degrees / self.height as f32;
        if per_row < Self::MIN_FOV_PER_ROW_DEGREES {
            return Err(Error::parameter(
                "camera.fov",
                format!(
                    "{} degrees over {} rows is {per_row:e} degrees per pixel, below the \
                     {:e} at which neighbouring pixels still see different points (f32 \
                     positions); the smallest field of view for this height is {:e} degrees",
                    self.fov_y_degrees,
                    self.height,
                    Self::MIN_FOV_PER_ROW_DEGREES,
                    Self::MIN_FOV_PER_ROW_DEGREES * self.height as f32
                ),
            ));
        }
        let pixels = u64::from(self.width) * u64::from(self.height);
        if pixels > MAX_IMAGE_PIXELS {
            return Err(Error::parameter(
                "camera.width x camera.height",
                format!(
                    "{}x{} = {pixels} pixels is more than the {MAX_IMAGE_PIXELS} (8192x8192) \
                     accepted; it would need about {:.0} GiB",
                    self.width,
                    self.height,
                    (pixels * BYTES_PER_PIXEL) as f64 / (1u64 << 30) as f64
                ),
            ));
        }
        Ok(())
    }

    /// Width over height.
    pub fn aspect(&self) -> f32 {
        self.width as f32 / self.height as f32
    }

    /// The unit view direction.
    pub fn forward(&self) -> Vec3 {
        (self.target - self.eye).normalize()
    }

    /// The world-to-camera matrix (camera looks down its `-z`), see [`transform::look_to`].
    pub fn view(&self) -> Mat4 {
        transform::look_to(self.eye, self.forward(), self.up)
    }

    /// The projection with view-space depth range `[near, far]` in metres mapped to NDC
    /// depth [0, 1], see [`transform::perspective`].
    pub fn projection(&self, near: f32, far: f32) -> Mat4 {
        let tan_half = (0.5 * self.fov_y_degrees.to_radians()).tan();
        transform::perspective(tan_half, self.aspect(), near, far)
    }

    /// The unit direction of the ray through the centre of pixel `(i, j)`.
    pub fn ray_direction(&self, i: u32, j: u32) -> Vec3 {
        self.ray_direction_at(i as f32 + 0.5, j as f32 + 0.5)
    }

    /// The unit direction of the ray through the film point `(x, y)`, in pixels from the
    /// image's top-left corner (pixel `(i, j)` covers `[i, i + 1) x [j, j + 1)`, its centre
    /// at `(i + 0.5, j + 0.5)`).
    pub fn ray_direction_at(&self, x: f32, y: f32) -> Vec3 {
        let tan_half = (0.5 * self.fov_y_degrees.to_radians()).tan();
        let x = (2.0 * x / self.width as f32 - 1.0) * tan_half * self.aspect();
        let y = (1.0 - 2.0 * y / self.height as f32) * tan_half;
        let w = self.forward();
        let u = w.cross(self.up).normalize();
        let v = u.cross(w);
        (w + x * u + y * v).normalize()
    }
}
