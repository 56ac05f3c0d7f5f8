//! The pipeline of one frame: camera G-buffer, then per light the RSM, the shadow-mapped
//! direct light and the gathered indirect light, summed over the lights.

pub mod budget;
pub mod output;
pub mod tile;

use std::time::Instant;

use glam::{Mat4, Vec3};

use crate::error::Result;
use crate::gather::Gatherer;
use crate::image::Image;
use crate::progress::Progress;
use crate::raster::{self, SurfaceBuffer, Viewpoint};
use crate::rsm::Rsm;
use crate::scene::Scene;
use crate::settings::Settings;
use crate::shading::direct;

pub use crate::progress::StageTime;

/// The stages of [`render`], in the order they run (the last three once per light), as
/// [`Frame::timings`] and the progress's stage log ([`Progress::with_stages`]) name them.
pub const STAGES: [&str; 4] = ["gbuffer", "rsm", "direct", "gather"];

/// The result of rendering one frame.
pub struct Frame {
    /// The camera's G-buffer.
    pub gbuffer: SurfaceBuffer,
    /// One RSM per light, in the scene's order.
    pub rsms: Vec<Rsm>,
    /// Shadow-mapped direct radiance, all lights.
    pub direct: Image,
    /// Gathered indirect radiance (one bounce), all lights.
    pub indirect: Image,
    /// `direct + indirect`.
    pub combined: Image,
    /// Time per stage, in the order run (stages of several lights are added up).
    pub timings: Vec<StageTime>,
}

/// The camera's matrices, as the G-buffer was rasterized with them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraMatrices {
    /// World to view ([`crate::scene::transform::look_to`]).
    pub view: Mat4,
    /// View to clip ([`crate::scene::transform::perspective`]).
    pub projection: Mat4,
    /// `projection * view`.
    pub view_projection: Mat4,
    /// Near distance, metres.
    pub near: f32,
    /// Far distance, metres.
    pub far: f32,
}

/// The camera matrices of `scene`, with the near and far distances
/// [`camera_gbuffer`] uses (near `1e-4` of the bounds' diagonal, or half the eye's distance
/// to the nearest triangle where that is smaller; far 1.01 times the farthest bounding-box
/// corner plus `1e-3` of the diagonal).
pub fn camera_matrices(scene: &Scene) -> CameraMatrices {
    let cam = &scene.camera;
    let (lo, hi) = scene.bounds();
    let diagonal = (hi - lo).length().max(1e-3);
    let far = (0..8)
        .map(|k| {
            let c = Vec3::new(
                if k & 1 == 0 { lo.x } else { hi.x },
                if k & 2 == 0 { lo.y } else { hi.y },
                if k & 4 == 0 { lo.z } else { hi.z },
            );
            (c - cam.eye).length()
        })
        .fold(0.0f32, f32::max)
        * 1.01
        + 1e-3 * diagonal;
    // An eye nearer a surface than 1e-4 of the diagonal (a camera above a huge ground
    // quad) must not clip that surface away: then half its distance to the nearest one.
    let near = (1e-4 * diagonal).min(0.5 * scene.clearance(cam.eye, 2e-4 * diagonal));
    let view = cam.view();
    let projection = cam.projection(near, far);
    CameraMatrices {
        view,
        projection,
        view_projection: projection * view,
        near,
        far,
    }
}

/// The camera's G-buffer (position, normal, albedo, depth of the first visible surface),
/// rasterized with [`camera_matrices`].
pub fn camera_gbuffer(scene: &Scene) -> SurfaceBuffer {
    let cam = &scene.camera;
    raster::rasterize_textured(
        &scene.triangles,
        &scene.materials,
        &scene.textures,
        camera_matrices(scene).view_projection,
        Viewpoint::Point(cam.eye),
        cam.width,
        cam.height,
    )
}

/// Checks that `scene` can be rendered with `settings`: [`check_run`] of a
/// [`budget::Run::Render`].
pub fn check(scene: &Scene, settings: &Settings) -> Result<()> {
    check_run(scene, settings, budget::Run::Render)
}

/// Checks that `run` can be done on `scene` with `settings`: the camera's and every
/// parameter's ranges, the checks that need both (the RSM side against a point light's
/// cube map, `rsm::cube::check_size`), and the run's estimated peak memory against
/// the limit ([`budget::check`]). The errors name the field. Every entry point of a run
/// ([`render`], [`crate::export::export`], the study, the references and the sweep) calls
/// it first, with its own `run`.
pub fn check_run(scene: &Scene, settings: &Settings, run: budget::Run) -> Result<()> {
    scene.camera.validate()?;
    settings.validate()?;
    crate::rsm::cube::check_size(&scene.lights, settings.rsm.size)?;
    budget::check(scene, settings, run)
}

/// Renders one frame of `scene` with `settings` (checked first, [`check`]); bars on
/// stderr when `progress` [`shows`](Progress::shows) them, the seconds of each of
/// [`STAGES`] into its stage log, and `direct`, `indirect` (the sums so far, after each
/// light) and `combined` to its viewer ([`Progress::show`]).
pub fn render(scene: &Scene, settings: &Settings, progress: &Progress) -> Result<Frame> {
    check(scene, settings)?;
    let mut timings = Vec::new();
    let mut time = |stage: &str, since: Instant| {
        let seconds = since.elapsed().as_secs_f64();
        progress.record(stage, seconds);
        match timings
            .iter_mut()
            .find(|t: &&mut StageTime| t.stage == stage)
        {
            Some(t) => t.seconds += seconds,
            None => timings.push(StageTime {
                stage: stage.to_string(),
                seconds,
            }),
        }
    };
    let t = Instant::now();
    let gbuffer = camera_gbuffer(scene);
    time("gbuffer", t);
    progress.check()?;

    let (w, h) = (gbuffer.width, gbuffer.height);
    let mut direct = Image::new(w, h);
    let mut indirect = Image::new(w, h);
    let mut rsms = Vec::with_capacity(scene.lights.len());
    for light in &scene.lights {
        let t = Instant::now();
        let rsm = Rsm::render(scene, light, settings.rsm.size);
        time("rsm", t);
        progress.check()?;

        let t = Instant::now();
        let d = direct::direct_image(&gbuffer, light, &rsm, &settings.shadow);
        time("direct", t);
        progress.check()?;

        let t = Instant::now();
        let gatherer = Gatherer::new(&rsm, &settings.gather);
        let bar = progress.stage("gather", u64::from(h));
        let ind = gatherer.radiance_image(&gbuffer, &bar);
        bar.finish();
        let ind = ind?;
        time("gather", t);

        add_into(&mut direct, &d);
        add_into(&mut indirect, &ind);
        progress.show("direct", w, h, &direct.pixels);
        progress.show("indirect", w, h, &indirect.pixels);
        rsms.push(rsm);
    }
    let mut combined = direct.clone();
    add_into(&mut combined, &indirect);
    progress.show("combined", w, h, &combined.pixels);
    Ok(Frame {
        gbuffer,
        rsms,
        direct,
        indirect,
        combined,
        timings,
    })
}

fn add_into(acc: &mut Image, other: &Image) {
    for (a, b) in acc.pixels.iter_mut().zip(&other.pixels) {
        *a += *b;
    }
}
