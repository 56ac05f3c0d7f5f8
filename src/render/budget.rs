//! The up-front estimate of a run's peak memory, checked against a limit before any work.
//!
//! Each stage's own limits (an image's pixels, an RSM's side, a texture's texels, the
//! shapes' triangles) keep one item sane; their totals need not be: 512 lights at
//! `rsm.size` 1024 are each within the RSM limit and together need 48 GiB. [`estimate`]
//! adds up what a run holds at its peak, term by term, from closed-form counts (each term
//! is a count times a documented size per item below), and [`check`] refuses a run whose
//! total exceeds the [memory limit](crate::settings::memory_limit), naming the estimate and its biggest
//! terms. Every entry point of a run calls it through [`crate::render::check`] (a render)
//! or [`check`] with its own [`Run`] (the study, the references, the sweep), before any
//! work starts.
//!
//! The limit is [`crate::settings::memory_limit`]: 3/4 of the machine's memory, or what the
//! environment variable `RSM_MEMORY_LIMIT` (GiB) says. The sizes per item are upper estimates of this crate's
//! buffers, so the check refuses runs that would exhaust the machine, not runs that fit
//! it. Measured (`/usr/bin/time -v`, peak resident memory): `rsm render` of the Cornell box
//! at 1280x720 with RSM 512, 129 MiB against an estimate of 146 MiB; of `scenes/large`
//! (1M triangles), 205 MiB against 219 MiB. The study's image counts are generous: the
//! default study's estimate, about 298 MiB, is 1.7 times the 181 MB peak the README
//! reports for it.

use std::sync::Arc;

use crate::error::{Error, Result};
use crate::scene::texture::TEXTURE_BYTES_PER_TEXEL;
use crate::scene::{Light, Scene, Triangle};
use crate::settings::{MemoryLimit, RSM_BYTES_PER_TEXEL, Settings, format_bytes, memory_limit};

/// Bytes of the program itself, whatever the run: code, thread stacks, the allocator's
/// reserve (measured: 17 MiB peak for a whole 16x12 render), rounded up.
pub const PROGRAM_BYTES: u64 = 24 << 20;

/// Bytes of one RGB image pixel (three `f32`).
pub const IMAGE_BYTES_PER_PIXEL: u64 = 12;

/// Bytes of one camera G-buffer pixel while it is rasterized: triangle index and NDC depth
/// (4 + 4), position, normal and albedo (3 x 12), the rasterizer's depth key (8).
pub const GBUFFER_BYTES_PER_PIXEL: u64 = 52;

/// Bytes of the ray-tracing BVH per triangle, its build's temporaries included (obvhs's
/// CWBVH nodes and primitive indices, the triangles' copy the traversal reads, the sort
/// keys of the build), rounded up.
pub const BVH_BYTES_PER_TRIANGLE: u64 = 256;

/// Images a render holds at its peak: direct, indirect and combined, and one light's direct
/// and indirect images before they are added.
pub const RENDER_IMAGES: u64 = 5;

/// Images an export holds besides a render's: the G-buffer's fourteen `f32` channels as
/// they are encoded (about five RGB images), `S` and its encoding copy.
pub const EXPORT_EXTRA_IMAGES: u64 = 8;

/// Images the references (`rsm reference`) hold: `T` and `U` each as a mean and two halves
/// and a standard error, the ray-traced and the shadow-mapped direct light, and the
/// encoding copy of the EXR's layers.
pub const REFERENCE_IMAGES: u64 = 20;

/// Images the box pixel filter adds to the references (`reference.pixel_filter = "box"`):
/// the ray-traced direct light's estimate, accumulated and per light (a mean and two halves
/// each), its standard error, and the encoding copy of its three extra layers.
pub const BOX_FILTER_IMAGES: u64 = 10;

/// Images a study holds for the whole scene: the references' ([`REFERENCE_IMAGES`]), `D`,
/// `Dr`, `S`, `I`, the error terms, and the encoding copy of `study.exr`'s layers.
pub const STUDY_IMAGES: u64 = 40;

/// Images a study holds per light besides [`STUDY_IMAGES`]: the light's quantities and
/// error terms (`study.exr`'s `lightL.*` layers) and their encoding copy.
pub const STUDY_IMAGES_PER_LIGHT: u64 = 32;

/// What a run computes, for [`estimate`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Run {
    /// `rsm render`: G-buffer, every light's RSM, the direct and indirect images.
    Render,
    /// `rsm export`: a render and the exported files.
    Export,
    /// `rsm reference`: the G-buffer, the BVH, the path-traced references (no RSM).
    Reference,
    /// `rsm study` or one point of `rsm sweep`: the references and every RSM quantity.
    Study,
}

/// One term of an [`Estimate`].
#[derive(Clone, Debug, PartialEq)]
pub struct Term {
    /// What it counts, with its count (`RSMs: 2 lights, 1 cube map, rsm.size 256`).
    pub what: String,
    /// Bytes.
    pub bytes: u64,
}

/// A run's estimated peak memory, term by term.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Estimate {
    /// The terms, in a fixed order (program, scene, textures, G-buffer, RSMs, images, BVH).
    pub terms: Vec<Term>,
}

impl Estimate {
    /// The sum of the terms, bytes (saturating).
    pub fn total(&self) -> u64 {
        self.terms
            .iter()
            .fold(0u64, |a, t| a.saturating_add(t.bytes))
    }

    /// The terms, biggest first (ties in the fixed order).
    pub fn biggest(&self) -> Vec<&Term> {
        let mut v: Vec<&Term> = self.terms.iter().collect();
        v.sort_by_key(|t| std::cmp::Reverse(t.bytes));
        v
    }
}

/// How many RSM texels `lights` need at side `size`: `size^2` per spot or directional
/// light, `6 size^2` per point light (a cube map).
pub fn rsm_texels(lights: &[Light], size: u32) -> u64 {
    let faces: u64 = lights
        .iter()
        .map(|l| if matches!(l, Light::Point(_)) { 6 } else { 1 })
        .sum();
    faces.saturating_mul(u64::from(size) * u64::from(size))
}

/// The texels of `scene`'s distinct textures (a texture shared by several materials counts
/// once).
pub fn texture_texels(scene: &Scene) -> u64 {
    let mut seen: std::collections::HashSet<*const crate::scene::texture::Texture> =
        std::collections::HashSet::new();
    let mut texels = 0u64;
    for t in scene.textures.maps.iter().flatten() {
        if seen.insert(Arc::as_ptr(t)) {
            texels += u64::from(t.width()) * u64::from(t.height());
        }
    }
    texels
}

/// The estimated peak memory of `run` on `scene` with `settings` (see the module
/// documentation for the sizes per item).
pub fn estimate(scene: &Scene, settings: &Settings, run: Run) -> Estimate {
    let c = &scene.camera;
    let pixels = u64::from(c.width) * u64::from(c.height);
    let n = scene.triangles.len() as u64;
    let lights = scene.lights.len() as u64;
    let cubes = scene
        .lights
        .iter()
        .filter(|l| matches!(l, Light::Point(_)))
        .count();
    let mut terms = vec![
        Term {
            what: "the program (code, stacks, allocator)".to_owned(),
            bytes: PROGRAM_BYTES,
        },
        Term {
            what: format!("scene: {n} triangles"),
            bytes: n * std::mem::size_of::<Triangle>() as u64
                + scene.textures.texcoords.len() as u64 * 24,
        },
        Term {
            what: "textures, decoded".to_owned(),
            bytes: texture_texels(scene) * TEXTURE_BYTES_PER_TEXEL,
        },
        Term {
            what: format!("camera G-buffer: {}x{} pixels", c.width, c.height),
            bytes: pixels * GBUFFER_BYTES_PER_PIXEL,
        },
    ];
    if run != Run::Reference {
        terms.push(Term {
            what: format!(
                "RSMs: {lights} light(s), {cubes} of them cube maps (6 faces), rsm.size {}",
                settings.rsm.size
            ),
            bytes: rsm_texels(&scene.lights, settings.rsm.size).saturating_mul(RSM_BYTES_PER_TEXEL),
        });
    }
    let images = match run {
        Run::Render => RENDER_IMAGES,
        Run::Export => RENDER_IMAGES + EXPORT_EXTRA_IMAGES,
        Run::Reference => REFERENCE_IMAGES,
        Run::Study => STUDY_IMAGES + STUDY_IMAGES_PER_LIGHT * lights,
    };
    terms.push(Term {
        what: format!("images: {images} of {}x{} pixels", c.width, c.height),
        bytes: images * pixels * IMAGE_BYTES_PER_PIXEL,
    });
    if matches!(run, Run::Reference | Run::Study)
        && settings.reference.pixel_filter == crate::settings::PixelFilter::Box
    {
        terms.push(Term {
            what: format!(
                "the box pixel filter's direct light: {BOX_FILTER_IMAGES} images of {}x{} pixels",
                c.width, c.height
            ),
            bytes: BOX_FILTER_IMAGES * pixels * IMAGE_BYTES_PER_PIXEL,
        });
    }
    if matches!(run, Run::Reference | Run::Study) {
        terms.push(Term {
            what: format!("ray-tracing BVH: {n} triangles"),
            bytes: n * BVH_BYTES_PER_TRIANGLE,
        });
    }
    Estimate { terms }
}

/// Refuses `estimate` when its total exceeds `limit`: an [`Error::Parameter`] of the
/// field `memory` quoting the total, the limit and where it came from, and the three
/// biggest terms.
pub fn check_estimate(estimate: &Estimate, limit: &MemoryLimit) -> Result<()> {
    let total = estimate.total();
    if total <= limit.bytes {
        return Ok(());
    }
    let biggest: Vec<String> = estimate
        .biggest()
        .iter()
        .take(3)
        .map(|t| format!("{} {}", format_bytes(t.bytes), t.what))
        .collect();
    Err(Error::parameter(
        "memory",
        format!(
            "the run would need about {} at its peak, more than the limit of {} ({}); \
             biggest terms: {}",
            format_bytes(total),
            format_bytes(limit.bytes),
            limit.source,
            biggest.join("; ")
        ),
    ))
}

/// [`estimate`] of `run`, checked against [`memory_limit`] ([`check_estimate`]).
///
/// # Errors
///
/// As [`memory_limit`] and [`check_estimate`].
pub fn check(scene: &Scene, settings: &Settings, run: Run) -> Result<()> {
    check_estimate(&estimate(scene, settings, run), &memory_limit()?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::file::builtin_cornell;
    use crate::scene::{PointLight, texture::Texture};
    use glam::{Vec2, Vec3};

    fn cornell() -> (Scene, Settings) {
        builtin_cornell().expect("cornell")
    }

    #[test]
    fn the_estimate_is_its_closed_form_counts() {
        let (mut scene, mut settings) = cornell();
        scene.camera.width = 100;
        scene.camera.height = 50;
        settings.rsm.size = 256;
        // One spot (the Cornell box's) and two point lights.
        for _ in 0..2 {
            scene.lights.push(Light::Point(PointLight {
                position: Vec3::new(0.3, 0.3, 0.3),
                intensity: Vec3::ONE,
            }));
        }
        // A 4x3 texture shared by two materials, and one of 2x2: 16 texels.
        let a = Arc::new(Texture::new(4, 3, vec![Vec3::ONE; 12]).expect("texture"));
        let b = Arc::new(Texture::new(2, 2, vec![Vec3::ONE; 4]).expect("texture"));
        scene.textures.maps = vec![Some(a.clone()), None, Some(a), Some(b)];
        scene.textures.texcoords = vec![[Vec2::ZERO; 3]; scene.triangles.len()];
        let n = scene.triangles.len() as u64;
        let pixels = 100 * 50;
        let scene_bytes = n * std::mem::size_of::<Triangle>() as u64 + n * 24;
        let rsm = (1 + 2 * 6) * 256 * 256 * RSM_BYTES_PER_TEXEL;
        let fixed = (24 << 20) + scene_bytes + 16 * 12 + pixels * GBUFFER_BYTES_PER_PIXEL;

        let render = estimate(&scene, &settings, Run::Render);
        assert_eq!(render.terms.len(), 6);
        assert_eq!(render.total(), fixed + rsm + 5 * pixels * 12);
        assert_eq!(
            estimate(&scene, &settings, Run::Export).total(),
            fixed + rsm + 13 * pixels * 12
        );
        assert_eq!(
            estimate(&scene, &settings, Run::Reference).total(),
            fixed + 20 * pixels * 12 + n * 256
        );
        assert_eq!(
            estimate(&scene, &settings, Run::Study).total(),
            fixed + rsm + (40 + 32 * 3) * pixels * 12 + n * 256
        );
        assert_eq!(render.biggest()[0].bytes, rsm);
    }

    #[test]
    fn a_run_over_the_limit_is_refused_with_its_biggest_terms() {
        let (mut scene, mut settings) = cornell();
        let spot = scene.lights[0].clone();
        scene.lights = vec![spot; 512];
        settings.rsm.size = 1024;
        let e = estimate(&scene, &settings, Run::Render);
        // 512 maps of 1024^2 texels at 96 bytes: 48 GiB.
        assert_eq!(e.biggest()[0].bytes, 48 << 30);
        let limit = MemoryLimit {
            bytes: 8 << 30,
            source: "a test".into(),
        };
        let message = check_estimate(&e, &limit).expect_err("refused").to_string();
        for part in [
            "memory",
            "48.",
            "GiB",
            "8.0 GiB",
            "a test",
            "RSMs: 512 light(s)",
        ] {
            assert!(message.contains(part), "`{part}` not in: {message}");
        }
        // Within the limit: accepted.
        settings.rsm.size = 16;
        let small = estimate(&scene, &settings, Run::Render);
        assert!(check_estimate(&small, &limit).is_ok());
    }

    #[test]
    fn the_shipped_defaults_fit_a_small_machine() {
        // The default study of the built-in scene, against 1 GiB.
        let (scene, settings) = cornell();
        let e = estimate(&scene, &settings, Run::Study);
        assert!(e.total() < 1 << 30, "{}", format_bytes(e.total()));
    }
}
