//! The pixel filter of the references: where each sample's receiver lies in its pixel.
//!
//! With [`PixelFilter::Center`] (the default) every sample of a pixel shades the receiver
//! of the camera G-buffer ([`SurfacePoint::receiver`]): the point the pixel's centre sees,
//! where the RSM gathers. With [`PixelFilter::Box`] sample `s` of pixel `(i, j)` shades
//! the first hit of its own camera ray, from the eye through the film point
//! `(i + u1, j + u2)` with `u1, u2` uniform in `[0, 1)` ([`crate::scene::Camera::ray_direction_at`]),
//! its normals turned toward the camera as a receiver's are ([`SurfacePoint::at_hit`]). The
//! mean over the samples then estimates the pixel's value averaged over its square, the
//! box filter of one pixel's width that Mitsuba 3 and pbrt-v4 use:
//!
//! ```text
//! L_box(i, j) = integral over [0,1)^2 of L(x(i + u1, j + u2)) du1 du2
//! ```
//!
//! A sample whose ray sees nothing contributes zero (the pixel is then covered in part),
//! so under the box filter every pixel is sampled, also those whose centre sees nothing.
//! The jitter is a pure function of `(seed, TAG, pixel, sample)`
//! ([`crate::trace::sampling::SampleStream`], keyed by the frame's pixel index), so the
//! images are bit-identical for any thread count and any tile.

use glam::Vec3;

use crate::raster::SurfaceBuffer;
use crate::scene::Scene;
use crate::settings::PixelFilter;
use crate::trace::bvh::SceneBvh;
use crate::trace::sampling::SampleStream;
use crate::trace::surface::SurfacePoint;

/// The random-number tag of the pixel jitter (dimensions 0 and 1).
pub const TAG: u64 = 0x500;

/// The receivers of one image: the G-buffer's, or jittered camera rays' hits.
#[derive(Clone, Copy)]
pub struct Receivers<'a> {
    /// The scene.
    pub scene: &'a Scene,
    /// Its BVH (for the box filter's camera rays).
    pub bvh: &'a SceneBvh,
    /// The camera G-buffer of the image's rows.
    pub gbuffer: &'a SurfaceBuffer,
    /// Where the receivers lie in a pixel.
    pub filter: PixelFilter,
    /// The seed of the jitter.
    pub seed: u64,
}

/// What every sample of one pixel shares ([`Receivers::pixel`]): with
/// [`PixelFilter::Center`] the pixel centre's receiver, found once per pixel; with
/// [`PixelFilter::Box`] nothing (each sample finds its own).
pub enum PixelReceiver {
    /// The G-buffer's receiver at the pixel centre.
    Center(SurfacePoint),
    /// Each sample's own jittered camera ray.
    Box,
}

impl Receivers<'_> {
    /// What the samples of row-major pixel `k` of the G-buffer share; `None` where, with
    /// [`PixelFilter::Center`], the pixel sees nothing (no samples are taken there,
    /// `trace::estimate::render`). The box filter never returns `None`.
    pub fn pixel(&self, k: usize) -> Option<PixelReceiver> {
        match self.filter {
            PixelFilter::Center => {
                SurfacePoint::receiver(self.scene, self.gbuffer, k).map(PixelReceiver::Center)
            }
            PixelFilter::Box => Some(PixelReceiver::Box),
        }
    }

    /// Sample `s` of pixel `k` (whose shared part is `pixel`, [`Receivers::pixel`]): `f` of
    /// the sample's receiver, or zero when the sample's jittered ray sees nothing.
    pub fn sample(
        &self,
        pixel: &PixelReceiver,
        k: usize,
        s: u32,
        f: impl FnOnce(&SurfacePoint) -> Vec3,
    ) -> Vec3 {
        match pixel {
            PixelReceiver::Center(x) => f(x),
            PixelReceiver::Box => self.jittered(k, s).map_or(Vec3::ZERO, |x| f(&x)),
        }
    }

    /// The first hit of sample `s`'s jittered camera ray through pixel `k`, normals facing
    /// the camera; `None` when the ray escapes.
    pub fn jittered(&self, k: usize, s: u32) -> Option<SurfacePoint> {
        let frame = self.gbuffer.frame_index(k);
        let width = self.scene.camera.width.max(1) as usize;
        let (i, j) = (frame % width, frame / width);
        let rng = SampleStream::new(self.seed, TAG, frame, s);
        let camera = &self.scene.camera;
        // `as f32` may round a number just below 1 up to 1: keep the point in its pixel.
        let below_one = 1.0f32.next_down();
        let (u1, u2) = (
            (rng.get(0) as f32).min(below_one),
            (rng.get(1) as f32).min(below_one),
        );
        let w = camera.ray_direction_at(i as f32 + u1, j as f32 + u2);
        let hit = self.bvh.closest_hit(camera.eye, w, 0.0, f32::INFINITY)?;
        SurfacePoint::at_hit(self.scene, self.bvh, &hit, w)
    }
}
