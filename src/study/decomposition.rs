//! The error study: every quantity of `docs/definitions.md` for one camera, and the error split into
//! its causes.
//!
//! | name | quantity | computed by |
//! | --- | --- | --- |
//! | `S` | sampled RSM (the scene's estimator, `paper` or `unbiased`) | [`Gatherer`] |
//! | `I` | `S` plus screen-space interpolation | [`interpolate`] |
//! | `Dr` | exhaustive RSM over the disc (exact overlap weights) | [`Gatherer`], `exhaustive-disc` |
//! | `D` | exhaustive RSM over the whole map | [`Gatherer`], `exhaustive-map` |
//! | `U` | unoccluded one-bounce (no visibility between `y` and `x`) | [`trace::unoccluded_one_bounce_camera_side`] (cosine rays from `x`, every lit surface crossed, no visibility: bounded samples, unlike the light-side estimator near corners) |
//! | `T` | true one-bounce | [`trace::true_one_bounce`] |
//!
//! and the telescoping split `I - T = (I - S) + (S - Dr) + (Dr - D) + (D - U) + (U - T)`:
//! interpolation, sampling (noise, plus the `paper` weights' bias), truncation to the disc,
//! discretization, visibility (light leaks). `S - T` is reported as well. With several
//! lights every image is the sum over the lights, so the terms still add up; the study
//! also keeps every quantity of each light on its own ([`StudyImages::lights`]), and
//! reports each light's split ([`StudyMetrics::per_light`]) beside the scene's: the
//! quantities are linear in the light, so the scene's terms are the sums of the lights'.
//!
//! `T` and `U` are Monte Carlo estimates: every term that involves them carries a *noise
//! floor*, the standard error of its mean (from the estimates' independent halves, see
//! [`trace::Estimate`]), so a reader can tell which differences are real. `U` uses the
//! gather's singularity guard, so that `D - U` measures discretization alone.

use std::time::Instant;

use glam::Vec3;
use serde::Serialize;

use crate::error::Result;
use crate::gather::Gatherer;
use crate::gather::interpolate::interpolate;
use crate::image::Image;
use crate::progress::Progress;
use crate::raster::{NO_TRIANGLE, SurfaceBuffer};
use crate::render::camera_gbuffer;
use crate::rsm::Rsm;
use crate::scene::Scene;
use crate::settings::{
    Estimator, GatherSettings, InterpolationSettings, PixelFilter, Settings, SingularityGuard,
};
use crate::study::{flip, metrics};
use crate::trace::{self, Estimate, SceneBvh};

/// Parameters of the study that are not scene settings.
#[derive(Clone, Debug, PartialEq)]
pub struct StudySettings {
    /// Samples per pixel of each ground-truth estimate (`T` and `U`). Default 64.
    pub spp: u32,
    /// Seed of the ground truth's random numbers (independent of the gather's). Default 1.
    pub seed: u64,
    /// `eps` of the relative MSE, (W/m^2/sr)^2. Default [`metrics::DEFAULT_RELATIVE_EPS`].
    pub relative_eps: f64,
    /// Exposure in stops of the previews and of FLIP's tone mapping; `None` (the default)
    /// maps the mean luminance of `T` over the covered pixels to 0.18.
    pub exposure: Option<f32>,
    /// Where the references' receivers lie in a pixel (the run's
    /// [`crate::settings::ReferenceSettings::pixel_filter`]). Default
    /// [`PixelFilter::Center`].
    pub pixel_filter: PixelFilter,
}

impl Default for StudySettings {
    fn default() -> Self {
        StudySettings {
            spp: 64,
            seed: 1,
            relative_eps: metrics::DEFAULT_RELATIVE_EPS,
            exposure: None,
            pixel_filter: PixelFilter::Center,
        }
    }
}

/// The images of a study, all outgoing radiance [W/m^2/sr] at the camera's pixels.
pub struct StudyImages {
    /// The camera's G-buffer.
    pub gbuffer: SurfaceBuffer,
    /// Shadow-mapped direct light.
    pub direct: Image,
    /// Ray-traced direct light (exact shadow rays).
    pub direct_traced: Image,
    /// `S`: the sampled RSM.
    pub s: Image,
    /// `I`: the interpolated RSM.
    pub i: Image,
    /// Per pixel, whether the interpolation recomputed it.
    pub recomputed: Vec<bool>,
    /// The fraction of covered pixels the interpolation recomputed.
    pub recomputed_fraction: f64,
    /// `Dr`: the exhaustive sum over the disc.
    pub dr: Image,
    /// `D`: the exhaustive sum over the map.
    pub d: Image,
    /// `U`: unoccluded one-bounce, with its noise.
    pub u: Estimate,
    /// `T`: true one-bounce, with its noise.
    pub t: Estimate,
    /// The same quantities per light, in the scene's order, when the scene has more than
    /// one light; empty for a single light (the fields above are that light's).
    pub lights: Vec<LightStudyImages>,
}

/// The quantities of a study for one light of a scene with several.
pub struct LightStudyImages {
    /// The light's kind ([`crate::scene::Light::kind`]).
    pub kind: &'static str,
    /// `S` of this light alone.
    pub s: Image,
    /// `I` of this light alone.
    pub i: Image,
    /// `Dr` of this light alone.
    pub dr: Image,
    /// `D` of this light alone.
    pub d: Image,
    /// `U` of this light alone, with its noise.
    pub u: Estimate,
    /// `T` of this light alone, with its noise.
    pub t: Estimate,
}

impl LightStudyImages {
    /// The error terms of this light, as [`StudyImages::terms`].
    pub fn terms(&self) -> [(&'static str, &'static str, &Image, &Image); 7] {
        terms_of(
            &self.i,
            &self.s,
            &self.dr,
            &self.d,
            &self.u.mean,
            &self.t.mean,
        )
    }
}

/// The error terms `(name, expression, a, b)` of the quantities given, in the order of the
/// decomposition, then the totals `S - T` and `I - T`.
fn terms_of<'a>(
    i: &'a Image,
    s: &'a Image,
    dr: &'a Image,
    d: &'a Image,
    u: &'a Image,
    t: &'a Image,
) -> [(&'static str, &'static str, &'a Image, &'a Image); 7] {
    [
        ("interpolation", "I - S", i, s),
        ("sampling", "S - Dr", s, dr),
        ("truncation", "Dr - D", dr, d),
        ("discretization", "D - U", d, u),
        ("visibility", "U - T", u, t),
        ("total_sampled", "S - T", s, t),
        ("total", "I - T", i, t),
    ]
}

/// The metrics of one error term `a - b`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TermMetrics {
    /// The term's name (`sampling`, `truncation`, ...).
    pub name: String,
    /// The expression, e.g. `S - Dr`.
    pub expression: String,
    /// `mean(a - b)` per channel, W/m^2/sr.
    pub mean: [f64; 3],
    /// `mean(a - b)` over the three channels, as a fraction of `mean(T)` over the three
    /// channels.
    pub share_of_t: f64,
    /// `mean(|a - b|)`, W/m^2/sr.
    pub mean_abs: f64,
    /// `sqrt(mean((a - b)^2))`, W/m^2/sr.
    pub rmse: f64,
    /// `mean((a - b)^2 / (b^2 + eps))`.
    pub relative_mse: f64,
    /// The mean FLIP error of `a` against `b`, both tone mapped with the study's exposure.
    pub flip: f64,
    /// The standard error of `mean(a - b)` (channel average) from the Monte Carlo noise of
    /// `a` and `b`; 0 when both are deterministic.
    pub noise_floor: f64,
}

/// A sampled quantity against `T` after the best single scale factor: structure and scale
/// apart (an engine's own intensity scale moves the factor, not the scaled error).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ScaleFit {
    /// The quantity scaled: `S` or `I`.
    pub quantity: String,
    /// `s* = sum X T / sum X^2` over the covered pixels' channels (`argmin_s sum (s X -
    /// T)^2`; [`metrics::best_scale`]); 0 when `X` is zero everywhere.
    pub factor: f64,
    /// The relative MSE of `s* X` against `T` (the study's `eps`).
    pub relative_mse: f64,
    /// The RMSE of `s* X` against `T`, W/m^2/sr.
    pub rmse: f64,
}

/// A study's numbers.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StudyMetrics {
    /// The mean of each quantity over the covered pixels, per channel.
    pub means: Vec<(String, [f64; 3])>,
    /// The standard error of `mean(T)` and `mean(U)` (channel averages).
    pub t_standard_error: f64,
    /// See `t_standard_error`.
    pub u_standard_error: f64,
    /// The error terms, in the order of the decomposition, then the totals.
    pub terms: Vec<TermMetrics>,
    /// `S` and `I` against `T` after the best single scale factor.
    pub scale_fits: Vec<ScaleFit>,
    /// The `eps` of the relative MSE.
    pub relative_eps: f64,
    /// The exposure (stops) of the tone mapping used for FLIP and the previews.
    pub exposure: f32,
    /// The fraction of covered pixels the interpolation recomputed.
    pub recomputed_fraction: f64,
    /// Covered pixels (those that see a surface): the pixels every metric is taken over.
    pub covered_pixels: usize,
    /// Each light's means and error terms (over the same pixels, FLIP with the same
    /// exposure; `share_of_t` is of that light's `mean(T)`), when the scene has more than
    /// one light; empty otherwise.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub per_light: Vec<LightMetrics>,
}

/// The numbers of one light of a scene with several.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LightMetrics {
    /// The light's index in the scene file (`light[i]`).
    pub light: usize,
    /// The light's kind.
    pub kind: String,
    /// The mean of each quantity of this light over the covered pixels, per channel.
    pub means: Vec<(String, [f64; 3])>,
    /// The standard error of this light's `mean(T)` (channel average).
    pub t_standard_error: f64,
    /// The standard error of this light's `mean(U)` (channel average).
    pub u_standard_error: f64,
    /// This light's error terms, in the order of [`StudyMetrics::terms`].
    pub terms: Vec<TermMetrics>,
}

/// Renders every quantity of the study of `scene` with the run's `settings` (all lights
/// summed; checked first, [`crate::render::check_run`]). Records the seconds of each of
/// [`STAGES`] into the stage log of `progress`, and hands each quantity to its viewer as
/// it is computed (the sums over the lights so far), then the error terms
/// ([`StudyImages::show_errors`]).
///
/// The same as [`references`], then [`RsmStage::render`], [`RsmStage::disc`],
/// [`RsmStage::sampled`] and [`RsmStage::interpolated`] with `settings`, put
/// together by [`StudyImages::assemble`]; a sweep ([`crate::study::sweep`]) calls these
/// pieces itself to reuse what does not change between its configurations.
pub fn render_study(
    scene: &Scene,
    s: &Settings,
    study: &StudySettings,
    progress: &Progress,
) -> Result<StudyImages> {
    crate::render::check_run(scene, s, crate::render::budget::Run::Study)?;
    let refs = references(scene, study, s.gather.guard, progress)?;
    let rsm = RsmStage::render(scene, &refs.gbuffer, s, progress)?;
    let dr = rsm.disc(&refs.gbuffer, &s.gather, progress)?;
    let sampled = rsm.sampled(&refs.gbuffer, &s.gather, progress)?;
    let interpolated =
        rsm.interpolated(scene, &refs.gbuffer, &s.gather, &s.interpolation, progress)?;
    let images = StudyImages::assemble(&refs, &rsm, dr, sampled, interpolated);
    if progress.has_viewer() {
        images.show_errors(progress);
    }
    Ok(images)
}

/// The stages of a study ([`render_study`]) in the order they run, as the progress's
/// stage log names them ([`Progress::with_stages`]): the references' (`gbuffer`, `bvh`,
/// `direct-rt`, `U`, `T`, each of the last three once per light), then per light the RSM,
/// the shadow-mapped direct light and `D`, then `Dr`, `S` and `I`. The metrics
/// ([`StudyImages::metrics`]) and the files are the caller's stages.
pub const STAGES: [&str; 11] = [
    "gbuffer",
    "bvh",
    "direct-rt",
    "U",
    "T",
    "rsm",
    "direct",
    "D",
    "Dr",
    "S",
    "I",
];

/// The ground truth of a study: everything that depends on the scene, its camera, its
/// lights and the singularity guard, but on no gather, RSM or interpolation parameter.
#[derive(Clone)]
pub struct References {
    /// The camera's G-buffer.
    pub gbuffer: SurfaceBuffer,
    /// Ray-traced direct light (exact shadow rays), W/m^2/sr.
    pub direct_traced: Image,
    /// With the box pixel filter, the ray-traced direct light as the Monte Carlo estimate
    /// it then is (its mean is [`References::direct_traced`]), with its halves; `None` at
    /// pixel centres, where it is exact.
    pub direct_traced_estimate: Option<Estimate>,
    /// `U`: unoccluded one-bounce with its noise, W/m^2/sr (with the run's
    /// [`crate::settings::GatherSettings::guard`]).
    pub u: Estimate,
    /// `T`: true one-bounce with its noise, W/m^2/sr.
    pub t: Estimate,
    /// `U` and `T` of each light, in the scene's order, when the scene has more than one
    /// light; empty for a single light.
    pub lights: Vec<LightReferences>,
    /// Wall-clock seconds of the ray-traced direct light, `U` and `T`, all lights.
    pub seconds: [f64; 3],
}

/// The references of one light of a scene with several.
#[derive(Clone)]
pub struct LightReferences {
    /// The light's kind ([`crate::scene::Light::kind`]).
    pub kind: &'static str,
    /// `U` of this light alone.
    pub u: Estimate,
    /// `T` of this light alone.
    pub t: Estimate,
}

/// Renders the references `T`, `U` and the ray-traced direct light of `scene` (all lights
/// summed) with `settings.spp` samples per pixel from `settings.seed`; `U` with the
/// singularity guard `guard` (the run's [`crate::settings::GatherSettings::guard`]).
/// Light `k` draws its random numbers from the seed [`light_seed`]`(settings.seed, k)`.
pub fn references(
    scene: &Scene,
    settings: &StudySettings,
    guard: SingularityGuard,
    progress: &Progress,
) -> Result<References> {
    references_of_rows(scene, settings, guard, 0..scene.camera.height, progress)
}

/// Which images a ground-truth run computes: `rsm reference --only` (a study needs them
/// all). A quantity left out is neither computed nor timed, and its image stays zero.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Quantities {
    /// The ray-traced direct light (`direct_traced`).
    pub direct_traced: bool,
    /// `U`.
    pub u: bool,
    /// `T`.
    pub t: bool,
    /// The shadow-mapped direct light (`direct`, of `rsm reference`).
    pub direct: bool,
}

impl Quantities {
    /// Every image.
    pub const ALL: Quantities = Quantities {
        direct_traced: true,
        u: true,
        t: true,
        direct: true,
    };

    /// The names [`Quantities::parse`] accepts, as the images' layers are named.
    pub const NAMES: [&str; 4] = ["T", "U", "direct_traced", "direct"];

    /// Parses a comma-separated list of [`Quantities::NAMES`] (`T`, `T,direct_traced`);
    /// errors name `flag` and the unknown or missing name.
    pub fn parse(text: &str, flag: &str) -> Result<Quantities> {
        let mut q = Quantities {
            direct_traced: false,
            u: false,
            t: false,
            direct: false,
        };
        for name in text.split(',').map(str::trim) {
            match name {
                "T" => q.t = true,
                "U" => q.u = true,
                "direct_traced" => q.direct_traced = true,
                "direct" => q.direct = true,
                _ => {
                    return Err(crate::error::Error::parameter(
                        flag,
                        format!(
                            "{name:?} is not a quantity: expected a comma-separated list of {}",
                            Quantities::NAMES.join(", ")
                        ),
                    ));
                }
            }
        }
        Ok(q)
    }

    /// The names of the quantities computed, in [`Quantities::NAMES`]'s order.
    pub fn names(&self) -> Vec<&'static str> {
        let on = [self.t, self.u, self.direct_traced, self.direct];
        Quantities::NAMES
            .iter()
            .zip(on)
            .filter_map(|(name, on)| on.then_some(*name))
            .collect()
    }
}

/// [`references`] for the band of rows `band` of the frame only (a tile,
/// [`crate::render::tile`]): images `width x band.len()` whose pixels are bit-identical to
/// the frame's pixels of those rows; the G-buffer is the band's
/// ([`SurfaceBuffer::rows`]).
pub fn references_of_rows(
    scene: &Scene,
    settings: &StudySettings,
    guard: SingularityGuard,
    band: std::ops::Range<u32>,
    progress: &Progress,
) -> Result<References> {
    references_only(scene, settings, guard, band, Quantities::ALL, progress)
}

/// [`references_of_rows`] computing only the images `only` names (the others stay zero,
/// their stages are not run; `only.direct` is not the references' and is ignored here).
pub fn references_only(
    scene: &Scene,
    settings: &StudySettings,
    guard: SingularityGuard,
    band: std::ops::Range<u32>,
    only: Quantities,
    progress: &Progress,
) -> Result<References> {
    let full = progress.timed("gbuffer", || camera_gbuffer(scene));
    let gbuffer = if band == (0..full.height) {
        full
    } else {
        full.rows(band)
    };
    let (w, h) = (gbuffer.width, gbuffer.height);
    let bvh = progress.timed("bvh", || SceneBvh::new(&scene.triangles));
    let rows = u64::from(h);
    let filter = settings.pixel_filter;
    let mut refs = References {
        direct_traced: Image::new(w, h),
        direct_traced_estimate: match filter {
            PixelFilter::Center => None,
            PixelFilter::Box => Some(Estimate::exact(Image::new(w, h))),
        },
        u: Estimate::exact(Image::new(w, h)),
        t: Estimate::exact(Image::new(w, h)),
        gbuffer,
        lights: Vec::new(),
        seconds: [0.0; 3],
    };
    let several = scene.lights.len() > 1;
    for (index, light) in scene.lights.iter().enumerate() {
        let g = &refs.gbuffer;
        let seed = light_seed(settings.seed, index);
        let receivers = trace::Receivers {
            scene,
            bvh: &bvh,
            gbuffer: g,
            filter,
            seed,
        };
        if only.direct_traced {
            let clock = Instant::now();
            let bar = progress.stage("direct-rt", rows);
            let direct_traced = match filter {
                PixelFilter::Center => {
                    trace::direct_traced(scene, &bvh, g, light, &bar).map(Estimate::exact)
                }
                PixelFilter::Box => {
                    trace::direct_traced_filtered(&receivers, light, settings.spp, &bar)
                }
            };
            bar.finish();
            let direct_traced = direct_traced?;
            let seconds = clock.elapsed().as_secs_f64();
            refs.seconds[0] += seconds;
            progress.record("direct-rt", seconds);
            add(&mut refs.direct_traced, &direct_traced.mean);
            if let Some(acc) = refs.direct_traced_estimate.as_mut() {
                add_estimate(acc, &direct_traced);
            }
            progress.show("direct_traced", w, h, &refs.direct_traced.pixels);
        }
        let zero = || Estimate::exact(Image::new(w, h));
        let u = if only.u {
            let clock = Instant::now();
            let u = stage(progress, "U", rows, |p| {
                trace::unoccluded_one_bounce_camera_side_filtered(
                    &receivers,
                    light,
                    settings.spp,
                    seed,
                    guard,
                    p,
                )
            })?;
            let seconds = clock.elapsed().as_secs_f64();
            refs.seconds[1] += seconds;
            progress.record("U", seconds);
            add_estimate(&mut refs.u, &u);
            progress.show("U", w, h, &refs.u.mean.pixels);
            u
        } else {
            zero()
        };
        let t = if only.t {
            let clock = Instant::now();
            let t = stage(progress, "T", rows, |p| {
                trace::true_one_bounce_filtered(&receivers, light, settings.spp, seed, p)
            })?;
            let seconds = clock.elapsed().as_secs_f64();
            refs.seconds[2] += seconds;
            progress.record("T", seconds);
            add_estimate(&mut refs.t, &t);
            progress.show("T", w, h, &refs.t.mean.pixels);
            t
        } else {
            zero()
        };
        if several {
            refs.lights.push(LightReferences {
                kind: light.kind(),
                u,
                t,
            });
        }
    }
    Ok(refs)
}

/// The ground truth's seed for light `index` (0-based, in the scene's order) of a run whose
/// reference seed is `seed`: each light gets its own stream of random numbers, and light 0
/// that of `seed` itself.
pub fn light_seed(seed: u64, index: usize) -> u64 {
    seed.wrapping_add(index as u64 * 0x9E37_79B9)
}

/// The RSMs of every light, with what depends on them and the singularity guard alone:
/// the shadow-mapped direct light and `D`.
pub struct RsmStage {
    /// One RSM per light, in the scene's order.
    pub rsms: Vec<Rsm>,
    /// Shadow-mapped direct light, W/m^2/sr.
    pub direct: Image,
    /// `D`: the exhaustive sum over the map, W/m^2/sr.
    pub d: Image,
    /// `D` of each light when there are several (empty for one light).
    pub d_lights: Vec<Image>,
    /// Wall-clock seconds of rendering the RSMs, the direct light and `D`.
    pub seconds: [f64; 3],
}

/// An image with the wall-clock seconds it took.
#[derive(Clone)]
pub struct Timed<T> {
    /// The result.
    pub value: T,
    /// Wall-clock seconds.
    pub seconds: f64,
}

impl RsmStage {
    /// Renders an RSM of side `settings.rsm.size` per light, the direct light with
    /// `settings.shadow` and `D` with `settings.gather.guard` over `gbuffer`.
    pub fn render(
        scene: &Scene,
        gbuffer: &SurfaceBuffer,
        settings: &Settings,
        progress: &Progress,
    ) -> Result<RsmStage> {
        let (w, h) = (gbuffer.width, gbuffer.height);
        let rows = u64::from(h);
        let mut out = RsmStage {
            rsms: Vec::with_capacity(scene.lights.len()),
            direct: Image::new(w, h),
            d: Image::new(w, h),
            d_lights: Vec::new(),
            seconds: [0.0; 3],
        };
        for light in &scene.lights {
            progress.check()?;
            let clock = Instant::now();
            let rsm = Rsm::render(scene, light, settings.rsm.size);
            let seconds = clock.elapsed().as_secs_f64();
            out.seconds[0] += seconds;
            progress.record("rsm", seconds);
            let clock = Instant::now();
            let direct =
                crate::shading::direct::direct_image(gbuffer, light, &rsm, &settings.shadow);
            let seconds = clock.elapsed().as_secs_f64();
            out.seconds[1] += seconds;
            progress.record("direct", seconds);
            let clock = Instant::now();
            let mut map = settings.gather.clone();
            map.estimator = Estimator::ExhaustiveMap;
            let gather_d = Gatherer::new(&rsm, &map);
            let d = stage(progress, "D", rows, |p| gather_d.radiance_image(gbuffer, p))?;
            let seconds = clock.elapsed().as_secs_f64();
            out.seconds[2] += seconds;
            progress.record("D", seconds);
            add(&mut out.direct, &direct);
            add(&mut out.d, &d);
            progress.show("direct", w, h, &out.direct.pixels);
            progress.show("D", w, h, &out.d.pixels);
            if scene.lights.len() > 1 {
                out.d_lights.push(d);
            }
            out.rsms.push(rsm);
        }
        Ok(out)
    }

    /// `Dr`: the exhaustive sum over the disc of `gather.r_max` (with `gather.guard`).
    pub fn disc(
        &self,
        gbuffer: &SurfaceBuffer,
        gather: &GatherSettings,
        progress: &Progress,
    ) -> Result<Timed<LightSum>> {
        let mut disc = gather.clone();
        disc.estimator = Estimator::ExhaustiveDisc;
        self.sum_over_lights("Dr", gbuffer, &disc, progress)
    }

    /// `S`: the sampled RSM with `gather` (an estimator that is not sampled is replaced
    /// by [`Estimator::Unbiased`]).
    pub fn sampled(
        &self,
        gbuffer: &SurfaceBuffer,
        gather: &GatherSettings,
        progress: &Progress,
    ) -> Result<Timed<LightSum>> {
        self.sum_over_lights("S", gbuffer, &sampled_settings(gather), progress)
    }

    /// `I`: the sampled RSM with `gather` (as [`RsmStage::sampled`]) interpolated in screen
    /// space with `interpolation`; also the pixels recomputed.
    pub fn interpolated(
        &self,
        scene: &Scene,
        gbuffer: &SurfaceBuffer,
        gather: &GatherSettings,
        interpolation: &InterpolationSettings,
        progress: &Progress,
    ) -> Result<Timed<InterpolatedSum>> {
        let (lo, hi) = scene.bounds();
        let diagonal = (hi - lo).length().max(1e-6);
        let sampled = sampled_settings(gather);
        let clock = Instant::now();
        let mut image = Image::new(gbuffer.width, gbuffer.height);
        let mut lights = Vec::new();
        let mut recomputed = vec![false; gbuffer.triangle.len()];
        for rsm in &self.rsms {
            let gather_s = Gatherer::new(rsm, &sampled);
            let bar = progress.stage("I", u64::from(gbuffer.height));
            let interpolated = interpolate(&gather_s, gbuffer, interpolation, diagonal, &bar);
            bar.finish();
            let interpolated = interpolated?;
            add(&mut image, &interpolated.image);
            for (r, &x) in recomputed.iter_mut().zip(&interpolated.recomputed) {
                *r |= x;
            }
            if self.rsms.len() > 1 {
                lights.push(interpolated.image);
            }
            progress.show("I", image.width, image.height, &image.pixels);
        }
        let seconds = clock.elapsed().as_secs_f64();
        progress.record("I", seconds);
        Ok(Timed {
            value: InterpolatedSum {
                image,
                lights,
                recomputed,
            },
            seconds,
        })
    }

    fn sum_over_lights(
        &self,
        name: &str,
        gbuffer: &SurfaceBuffer,
        gather: &GatherSettings,
        progress: &Progress,
    ) -> Result<Timed<LightSum>> {
        let clock = Instant::now();
        let rows = u64::from(gbuffer.height);
        let mut sum = LightSum {
            total: Image::new(gbuffer.width, gbuffer.height),
            lights: Vec::new(),
        };
        for rsm in &self.rsms {
            let gatherer = Gatherer::new(rsm, gather);
            let image = stage(progress, name, rows, |p| {
                gatherer.radiance_image(gbuffer, p)
            })?;
            add(&mut sum.total, &image);
            if self.rsms.len() > 1 {
                sum.lights.push(image);
            }
            let t = &sum.total;
            progress.show(name, t.width, t.height, &t.pixels);
        }
        let seconds = clock.elapsed().as_secs_f64();
        progress.record(name, seconds);
        Ok(Timed {
            value: sum,
            seconds,
        })
    }
}

/// A quantity summed over the lights, and per light when there are several.
#[derive(Clone)]
pub struct LightSum {
    /// The sum over the lights (added in the scene's order), W/m^2/sr.
    pub total: Image,
    /// Each light's image, in the scene's order, when there are several; empty for one
    /// light (`total` is its image).
    pub lights: Vec<Image>,
}

/// `I` summed over the lights, with the pixels the interpolation recomputed for any light.
#[derive(Clone)]
pub struct InterpolatedSum {
    /// `I`, W/m^2/sr.
    pub image: Image,
    /// Each light's `I` when there are several (empty for one light).
    pub lights: Vec<Image>,
    /// Per pixel, row-major: whether it was recomputed (gathered fully) for some light.
    pub recomputed: Vec<bool>,
}

fn sampled_settings(gather: &GatherSettings) -> GatherSettings {
    let mut sampled = gather.clone();
    if !sampled.estimator.is_sampled() {
        sampled.estimator = Estimator::Unbiased;
    }
    sampled
}

fn stage<T>(
    progress: &Progress,
    name: &str,
    rows: u64,
    f: impl FnOnce(&Progress) -> Result<T>,
) -> Result<T> {
    let bar = progress.stage(name, rows);
    let r = f(&bar);
    bar.finish();
    r
}

fn add(acc: &mut Image, x: &Image) {
    for (a, b) in acc.pixels.iter_mut().zip(&x.pixels) {
        *a += *b;
    }
}

fn add_estimate(acc: &mut Estimate, x: &Estimate) {
    add(&mut acc.mean, &x.mean);
    add(&mut acc.half_a, &x.half_a);
    add(&mut acc.half_b, &x.half_b);
    acc.n_a = x.n_a;
    acc.n_b = x.n_b;
}

impl StudyImages {
    /// Puts a study's images together from its pieces (cloning the references and the
    /// RSM stage's images).
    pub fn assemble(
        refs: &References,
        rsm: &RsmStage,
        dr: Timed<LightSum>,
        s: Timed<LightSum>,
        i: Timed<InterpolatedSum>,
    ) -> StudyImages {
        let covered = refs
            .gbuffer
            .triangle
            .iter()
            .filter(|&&t| t != NO_TRIANGLE)
            .count();
        let recomputed_pixels = i.value.recomputed.iter().filter(|&&r| r).count();
        let lights = (0..refs.lights.len())
            .filter_map(|l| {
                let r = &refs.lights[l];
                Some(LightStudyImages {
                    kind: r.kind,
                    s: s.value.lights.get(l)?.clone(),
                    i: i.value.lights.get(l)?.clone(),
                    dr: dr.value.lights.get(l)?.clone(),
                    d: rsm.d_lights.get(l)?.clone(),
                    u: r.u.clone(),
                    t: r.t.clone(),
                })
            })
            .collect();
        StudyImages {
            gbuffer: refs.gbuffer.clone(),
            direct: rsm.direct.clone(),
            direct_traced: refs.direct_traced.clone(),
            s: s.value.total,
            i: i.value.image,
            recomputed: i.value.recomputed,
            recomputed_fraction: if covered == 0 {
                0.0
            } else {
                recomputed_pixels as f64 / covered as f64
            },
            dr: dr.value.total,
            d: rsm.d.clone(),
            u: refs.u.clone(),
            t: refs.t.clone(),
            lights,
        }
    }

    /// The covered pixels (those that see a surface), row-major.
    pub fn mask(&self) -> Vec<bool> {
        self.gbuffer.covered()
    }

    /// The quantities by name, in the order `S, I, Dr, D, U, T`.
    pub fn quantities(&self) -> [(&'static str, &Image); 6] {
        [
            ("S", &self.s),
            ("I", &self.i),
            ("Dr", &self.dr),
            ("D", &self.d),
            ("U", &self.u.mean),
            ("T", &self.t.mean),
        ]
    }

    /// The error terms `(name, expression, a, b)` in the order of the decomposition, then
    /// the totals `S - T` and `I - T`.
    pub fn terms(&self) -> [(&'static str, &'static str, &Image, &Image); 7] {
        terms_of(
            &self.i,
            &self.s,
            &self.dr,
            &self.d,
            &self.u.mean,
            &self.t.mean,
        )
    }

    /// Hands each error term's per-pixel difference `a - b` to the viewer of `progress`,
    /// named `error NAME (EXPRESSION)`, e.g. `error sampling (S - Dr)`.
    pub fn show_errors(&self, progress: &Progress) {
        for (name, expression, a, b) in self.terms() {
            let diff = StudyImages::difference(a, b);
            progress.show(
                &format!("error {name} ({expression})"),
                diff.width,
                diff.height,
                &diff.pixels,
            );
        }
    }

    /// The per-pixel difference `a - b` of a term.
    pub fn difference(a: &Image, b: &Image) -> Image {
        Image {
            width: a.width,
            height: a.height,
            pixels: a
                .pixels
                .iter()
                .zip(&b.pixels)
                .map(|(x, y)| *x - *y)
                .collect(),
        }
    }

    /// Computes the study's metrics over the covered pixels.
    pub fn metrics(&self, settings: &StudySettings) -> Result<StudyMetrics> {
        let mask = self.mask();
        let m = Some(mask.as_slice());
        let covered = mask.iter().filter(|&&b| b).count();
        let exposure = settings
            .exposure
            .unwrap_or_else(|| flip::auto_exposure(&self.t.mean, m));
        let mut means = Vec::new();
        for (name, img) in self.quantities() {
            means.push((name.to_string(), metrics::mean(img, m)?));
        }
        means.push(("direct".into(), metrics::mean(&self.direct, m)?));
        means.push((
            "direct_traced".into(),
            metrics::mean(&self.direct_traced, m)?,
        ));
        let (terms, t_se, u_se) =
            term_metrics(&self.terms(), &self.t, &self.u, &mask, exposure, settings)?;
        let mut per_light = Vec::with_capacity(self.lights.len());
        for (l, light) in self.lights.iter().enumerate() {
            let quantities = [
                ("S", &light.s),
                ("I", &light.i),
                ("Dr", &light.dr),
                ("D", &light.d),
                ("U", &light.u.mean),
                ("T", &light.t.mean),
            ];
            let mut means = Vec::with_capacity(quantities.len());
            for (name, img) in quantities {
                means.push((name.to_string(), metrics::mean(img, m)?));
            }
            let (terms, t_standard_error, u_standard_error) = term_metrics(
                &light.terms(),
                &light.t,
                &light.u,
                &mask,
                exposure,
                settings,
            )?;
            per_light.push(LightMetrics {
                light: l,
                kind: light.kind.to_string(),
                means,
                t_standard_error,
                u_standard_error,
                terms,
            });
        }
        let mut scale_fits = Vec::with_capacity(2);
        for (name, x) in [("S", &self.s), ("I", &self.i)] {
            let factor = metrics::best_scale(x, &self.t.mean, m)?.unwrap_or(0.0);
            let scaled = Image {
                width: x.width,
                height: x.height,
                pixels: x.pixels.iter().map(|p| *p * factor as f32).collect(),
            };
            scale_fits.push(ScaleFit {
                quantity: name.to_string(),
                factor,
                relative_mse: metrics::scaled_relative_mse(
                    x,
                    &self.t.mean,
                    factor,
                    settings.relative_eps,
                    m,
                )?,
                rmse: metrics::rmse(&scaled, &self.t.mean, m)?,
            });
        }
        Ok(StudyMetrics {
            means,
            t_standard_error: t_se,
            u_standard_error: u_se,
            terms,
            scale_fits,
            relative_eps: settings.relative_eps,
            exposure,
            recomputed_fraction: self.recomputed_fraction,
            covered_pixels: covered,
            per_light,
        })
    }
}

/// The metrics of `terms` over the pixels of `mask`, with the noise floors from `t` and
/// `u`; also the standard errors of `mean(T)` and `mean(U)`.
fn term_metrics(
    terms: &[(&'static str, &'static str, &Image, &Image)],
    t: &Estimate,
    u: &Estimate,
    mask: &[bool],
    exposure: f32,
    settings: &StudySettings,
) -> Result<(Vec<TermMetrics>, f64, f64)> {
    let m = Some(mask);
    let t_mean = channel_mean(metrics::mean(&t.mean, m)?);
    let t_se = noise_of_mean(t, mask);
    let u_se = noise_of_mean(u, mask);
    let mut out = Vec::with_capacity(terms.len());
    for &(name, expression, a, b) in terms {
        let mean = channel_means_of_difference(a, b, m)?;
        let involves_t = expression.contains('T');
        let involves_u = expression.contains('U');
        let noise = (if involves_t { t_se * t_se } else { 0.0 }
            + if involves_u { u_se * u_se } else { 0.0 })
        .sqrt();
        let flip_map = flip::flip_linear(a, b, exposure, flip::DEFAULT_PIXELS_PER_DEGREE)?;
        out.push(TermMetrics {
            name: name.to_string(),
            expression: expression.to_string(),
            mean,
            share_of_t: if t_mean != 0.0 {
                channel_mean(mean) / t_mean
            } else {
                0.0
            },
            mean_abs: metrics::mean_abs_error(a, b, m)?,
            rmse: metrics::rmse(a, b, m)?,
            relative_mse: metrics::relative_mse(a, b, settings.relative_eps, m)?,
            flip: flip::mean(&flip_map, m),
            noise_floor: noise,
        });
    }
    Ok((out, t_se, u_se))
}

fn channel_mean(v: [f64; 3]) -> f64 {
    (v[0] + v[1] + v[2]) / 3.0
}

fn channel_means_of_difference(a: &Image, b: &Image, mask: Option<&[bool]>) -> Result<[f64; 3]> {
    let ma = metrics::mean(a, mask)?;
    let mb = metrics::mean(b, mask)?;
    Ok([ma[0] - mb[0], ma[1] - mb[1], ma[2] - mb[2]])
}

/// The standard error of the channel-averaged mean of an estimate over the masked pixels.
fn noise_of_mean(e: &Estimate, mask: &[bool]) -> f64 {
    let stat = e.region(|i, j| {
        let k = j as usize * e.mean.width as usize + i as usize;
        mask.get(k).copied().unwrap_or(false)
    });
    let se: Vec3 = stat.standard_error;
    // Channels are strongly correlated (the same paths carry all three), so the channel
    // average's error is bounded by the average of the channels' errors.
    (f64::from(se.x) + f64::from(se.y) + f64::from(se.z)) / 3.0
}
