//! `rsm reference`: the path-traced ground truth of a scene on its own, without the RSM
//! method: `T`, `U` and the ray-traced direct light with their noise
//! ([`crate::study::decomposition::references`], the same images and seeds as the study),
//! and beside them the shadow-mapped direct light, and the files they are written to.

use std::path::{Path, PathBuf};

use crate::error::Result;
use crate::image::{Image, atomic, exr, png};
use crate::progress::Progress;
use crate::render::tile::Tile;
use crate::rsm::Rsm;
use crate::scene::Scene;
use crate::settings::Settings;
use crate::shading::direct::direct_image;
use crate::study::decomposition::{Quantities, References, StudySettings, references_only};
use crate::study::flip;
use crate::trace::estimate::Estimate;

/// The ground truth of one run.
pub struct ReferenceRun {
    /// `T`, `U` and the ray-traced direct light, all lights summed.
    pub references: References,
    /// The shadow-mapped direct light (RSM side `settings.rsm.size`, `settings.shadow`),
    /// all lights summed, W/m^2/sr.
    pub direct: Image,
    /// The images computed (the others are zero and are not written).
    pub quantities: Quantities,
}

/// The stages of [`reference_run`] in the order they run, as the progress's stage log
/// names them ([`Progress::with_stages`]): the references' (`gbuffer`, `bvh`,
/// `direct-rt`, `U`, `T`), then per light its RSM and the shadow-mapped direct light.
pub const STAGES: [&str; 7] = ["gbuffer", "bvh", "direct-rt", "U", "T", "rsm", "direct"];

/// Renders the references of `scene` with `study.spp` samples per pixel from `study.seed`
/// (`U` with `settings.gather.guard`), and the shadow-mapped direct light with
/// `settings`. Checks `scene` and `settings` first ([`crate::render::check_run`]). Records
/// the seconds of each of [`STAGES`] into the stage log of `progress` and hands each
/// image to its viewer as it is computed.
pub fn reference_run(
    scene: &Scene,
    settings: &Settings,
    study: &StudySettings,
    progress: &Progress,
) -> Result<ReferenceRun> {
    reference_run_tile(scene, settings, study, None, progress)
}

/// [`reference_run`] for one tile of the frame (`None`: the whole frame): the images of
/// the tile's rows, bit-identical to the frame's ([`crate::render::tile`]).
pub fn reference_run_tile(
    scene: &Scene,
    settings: &Settings,
    study: &StudySettings,
    tile: Option<Tile>,
    progress: &Progress,
) -> Result<ReferenceRun> {
    reference_run_only(scene, settings, study, tile, Quantities::ALL, progress)
}

/// [`reference_run_tile`] computing only the images `only` names (`rsm reference
/// --only`): the others are zero, their stages do not run, and [`write_reference`] leaves
/// them out.
pub fn reference_run_only(
    scene: &Scene,
    settings: &Settings,
    study: &StudySettings,
    tile: Option<Tile>,
    only: Quantities,
    progress: &Progress,
) -> Result<ReferenceRun> {
    crate::render::check_run(scene, settings, crate::render::budget::Run::Reference)?;
    let height = scene.camera.height;
    let band = match tile {
        Some(t) => t.check(height, "--tile")?,
        None => 0..height,
    };
    let refs = references_only(scene, study, settings.gather.guard, band, only, progress)?;
    let g = &refs.gbuffer;
    let mut direct = Image::new(g.width, g.height);
    for light in scene.lights.iter().filter(|_| only.direct) {
        progress.check()?;
        let rsm = progress.timed("rsm", || Rsm::render(scene, light, settings.rsm.size));
        let d = progress.timed("direct", || direct_image(g, light, &rsm, &settings.shadow));
        for (a, b) in direct.pixels.iter_mut().zip(&d.pixels) {
            *a += *b;
        }
        progress.show("direct", g.width, g.height, &direct.pixels);
    }
    Ok(ReferenceRun {
        references: refs,
        direct,
        quantities: only,
    })
}

/// The files [`write_reference`] wrote.
pub struct ReferenceFiles {
    /// `reference.exr`: layers `T`, `T_a`, `T_b`, `T_se`, `U`, `U_a`, `U_b`, `U_se`,
    /// `direct_traced`, `direct` (linear radiance, W/m^2/sr; `_a`/`_b` the independent
    /// half-sample images, `_se` the per-pixel standard error); with the box pixel filter
    /// also `direct_traced_a`, `direct_traced_b` and `direct_traced_se`, the ray-traced
    /// direct light being a Monte Carlo estimate then. The shadow-mapped `direct` is at the
    /// pixels' centres whatever the filter.
    pub exr: PathBuf,
    /// `T.png`, `U.png`, `direct_traced.png`: previews with one exposure.
    pub pngs: Vec<PathBuf>,
}

/// The images of `reference.exr`, borrowed from a run or from merged tiles.
#[derive(Clone, Copy)]
pub struct ReferenceImages<'a> {
    /// `T` with its halves.
    pub t: &'a Estimate,
    /// `U` with its halves.
    pub u: &'a Estimate,
    /// The ray-traced direct light.
    pub direct_traced: &'a Image,
    /// With the box pixel filter, the ray-traced direct light's halves (its mean is
    /// `direct_traced`): layers `direct_traced_a`, `direct_traced_b`, `direct_traced_se`.
    pub direct_traced_estimate: Option<&'a Estimate>,
    /// The shadow-mapped direct light.
    pub direct: &'a Image,
    /// The images that are written (the others are left out).
    pub quantities: Quantities,
}

impl ReferenceRun {
    /// The images that `reference.exr` holds.
    pub fn images(&self) -> ReferenceImages<'_> {
        ReferenceImages {
            t: &self.references.t,
            u: &self.references.u,
            direct_traced: &self.references.direct_traced,
            direct_traced_estimate: self.references.direct_traced_estimate.as_ref(),
            direct: &self.direct,
            quantities: self.quantities,
        }
    }
}

/// Whether [`write_reference`] writes a file named `name` (`reference.exr`, `T.png`,
/// `U.png`, `direct_traced.png`): the names an
/// [`OutputGuard`](crate::image::atomic::OutputGuard) checks in the output directory
/// before the work.
pub fn writes_file(name: &str) -> bool {
    matches!(
        name,
        "reference.exr" | "T.png" | "U.png" | "direct_traced.png"
    )
}

/// Writes `run` into `dir` (created if needed): `reference.exr` and the previews, at
/// `exposure` stops, or, when `None`, at the exposure that maps the mean luminance of `T`
/// to 0.18 ([`flip::auto_exposure`]; of the first image computed, in the order `U`,
/// `direct_traced`, `direct`, when `T` is not). Only the images the run computed are
/// written ([`ReferenceRun::quantities`]).
pub fn write_reference(
    run: &ReferenceRun,
    exposure: Option<f32>,
    dir: &Path,
) -> Result<ReferenceFiles> {
    write_reference_images(run.images(), exposure, dir)
}

/// [`write_reference`] of the images alone (a run's, or the merged tiles').
pub fn write_reference_images(
    images: ReferenceImages<'_>,
    exposure: Option<f32>,
    dir: &Path,
) -> Result<ReferenceFiles> {
    let exr = write_reference_exr(images, dir)?;
    let (t, u, q) = (images.t, images.u, images.quantities);
    let previews = [
        ("T", &t.mean, q.t),
        ("U", &u.mean, q.u),
        ("direct_traced", images.direct_traced, q.direct_traced),
        ("direct", images.direct, q.direct),
    ];
    let exposure = exposure.unwrap_or_else(|| {
        let first = previews.iter().find(|p| p.2).map_or(&t.mean, |p| p.1);
        flip::auto_exposure(first, None)
    });
    let mut pngs = Vec::new();
    // The shadow-mapped direct light gets no preview.
    for (name, img, _) in previews.iter().take(3).filter(|p| p.2) {
        let p = dir.join(format!("{name}.png"));
        png::write_preview(&p, img, exposure)?;
        pngs.push(p);
    }
    Ok(ReferenceFiles { exr, pngs })
}

/// Writes `reference.exr` alone into `dir` (created if needed); its path. Only the layers
/// of [`ReferenceImages::quantities`] are written (`T` with `T_a`, `T_b`, `T_se`, and so
/// on).
pub fn write_reference_exr(images: ReferenceImages<'_>, dir: &Path) -> Result<PathBuf> {
    atomic::ensure_dir(dir)?;
    let (t, u, q) = (images.t, images.u, images.quantities);
    let (w, h) = (t.mean.width, t.mean.height);
    let (t_se, u_se) = (t.standard_error(), u.standard_error());
    let path = dir.join("reference.exr");
    let direct_se = images.direct_traced_estimate.map(Estimate::standard_error);
    let mut layers = Vec::new();
    if q.t {
        layers.extend([
            exr::Layer::rgb("T", &t.mean.pixels),
            exr::Layer::rgb("T_a", &t.half_a.pixels),
            exr::Layer::rgb("T_b", &t.half_b.pixels),
            exr::Layer::rgb("T_se", &t_se.pixels),
        ]);
    }
    if q.u {
        layers.extend([
            exr::Layer::rgb("U", &u.mean.pixels),
            exr::Layer::rgb("U_a", &u.half_a.pixels),
            exr::Layer::rgb("U_b", &u.half_b.pixels),
            exr::Layer::rgb("U_se", &u_se.pixels),
        ]);
    }
    if q.direct_traced {
        layers.push(exr::Layer::rgb(
            "direct_traced",
            &images.direct_traced.pixels,
        ));
    }
    if q.direct {
        layers.push(exr::Layer::rgb("direct", &images.direct.pixels));
    }
    if let (true, Some(e), Some(se)) = (q.direct_traced, images.direct_traced_estimate, &direct_se)
    {
        layers.push(exr::Layer::rgb("direct_traced_a", &e.half_a.pixels));
        layers.push(exr::Layer::rgb("direct_traced_b", &e.half_b.pixels));
        layers.push(exr::Layer::rgb("direct_traced_se", &se.pixels));
    }
    exr::write_layers(&path, w, h, &layers)?;
    Ok(path)
}
