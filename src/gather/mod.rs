//! Pass 2: the gather of indirect light from the RSM at the camera's visible points.
//!
//! Every receiver `x` (normal `n`, albedo `rho`) of the camera's G-buffer projects into the
//! map at `(s, t)`; the estimators of [`Estimator`] sum the texels' irradiance
//! [`vpl::texel_irradiance`], and the output is outgoing radiance
//! `L_ind(x) = rho(x) / pi * sum_p w_p E_p(x)` (W/m^2/sr), with `w_p` the estimator's weight.
//!
//! * `paper`, `unbiased`: the [`pattern::SamplePattern`] shared by all receivers. Sample
//!   `k` reads texel `(floor(s N + o_k.x), floor(t N + o_k.y))` (nearest, no filtering);
//!   samples outside the map contribute nothing.
//! * `exhaustive-disc`: every texel overlapping the disc of radius `R = r_max N` texels
//!   around `(s N, t N)`, weighted by the exact overlap area (`disc`).
//! * `exhaustive-map`: every texel of the map, weight one.
//! * `hammersley`, `blue-noise`: a Hammersley set in the disc with a per-pixel rotation
//!   (`lowdisc`; the blue-noise texture of `bluenoise`), read and summed as the shared
//!   pattern is.
//! * `flux-importance`: texels of the whole map drawn by flux (`importance`).
//! * `babylon`, `fwog`: published engines' gathers on the same texels, each with its own
//!   pattern and weights (`variants`).
//!
//! A point light's cube map: the receiver projects into the face its direction from the
//! light falls in, and a disc crossing the face's edge is handled by re-projection into the
//! neighbouring faces; `cube` states the rule and what `exhaustive-disc` does there.
//! `r_max` is a fraction of one face's side.
//!
//! A receiver that has no projection (at or behind a spot light's map plane) gets nothing
//! from the disc-based estimators: the disc is undefined there, which is one cause of the
//! truncation error the study reports. Pixels are independent; each one's sum runs in a
//! fixed order, so the image is bit-identical for any thread count.

pub(crate) mod bluenoise;
pub(crate) mod cube;
pub(crate) mod disc;
pub(crate) mod importance;
pub(crate) mod interpolate;
pub(crate) mod kernel;
pub(crate) mod lowdisc;
pub(crate) mod pattern;
pub(crate) mod variants;
pub(crate) mod vpl;

use std::f32::consts::PI;

use glam::{Vec2, Vec3};
use rayon::prelude::*;

use crate::error::Result;
use crate::image::Image;
use crate::progress::Progress;
use crate::raster::{NO_TRIANGLE, SurfaceBuffer};
use crate::rsm::Rsm;
use crate::settings::{Estimator, GatherSettings};

pub use pattern::SamplePattern;

/// The RSM's planes as the gather reads them: structure of arrays, row-major (a cube map's
/// `6 N^2` texels face-major, as in [`Rsm`]).
#[derive(Clone, Debug)]
pub struct RsmPlanes {
    /// Map side `N` in texels.
    pub size: u32,
    /// Positions `x_p`: x, y, z planes.
    pub position: [Vec<f32>; 3],
    /// Normals `n_p`: x, y, z planes.
    pub normal: [Vec<f32>; 3],
    /// Reflected flux `Phi_p` pre-divided by `pi`: r, g, b planes.
    pub flux_over_pi: [Vec<f32>; 3],
    /// Indices of the texels that see a surface, ascending.
    pub covered: Vec<u32>,
    /// The same texels interleaved, one cache line each, for the sampled loop's random
    /// reads (see `kernel::PackedTexel`); filled by [`RsmPlanes::pack`].
    pub packed: Vec<kernel::PackedTexel>,
}

impl RsmPlanes {
    /// Splits the RSM into planes.
    pub fn new(rsm: &Rsm) -> RsmPlanes {
        let split = |v: &[Vec3], scale: f32| -> [Vec<f32>; 3] {
            [
                v.iter().map(|p| p.x * scale).collect(),
                v.iter().map(|p| p.y * scale).collect(),
                v.iter().map(|p| p.z * scale).collect(),
            ]
        };
        let mut planes = RsmPlanes {
            size: rsm.size(),
            position: split(&rsm.position, 1.0),
            normal: split(&rsm.normal, 1.0),
            flux_over_pi: split(&rsm.flux, 1.0 / PI),
            covered: (0..rsm.triangle.len() as u32)
                .filter(|&k| rsm.triangle[k as usize] != NO_TRIANGLE)
                .collect(),
            packed: Vec::new(),
        };
        planes.pack();
        planes
    }

    /// Fills [`RsmPlanes::packed`] from the planes.
    pub fn pack(&mut self) {
        let n = self.position[0].len();
        self.packed = (0..n)
            .map(|k| kernel::PackedTexel {
                position: [
                    self.position[0][k],
                    self.position[1][k],
                    self.position[2][k],
                ],
                normal: [self.normal[0][k], self.normal[1][k], self.normal[2][k]],
                flux_over_pi: [
                    self.flux_over_pi[0][k],
                    self.flux_over_pi[1][k],
                    self.flux_over_pi[2][k],
                ],
                padding: [0.0; 7],
            })
            .collect();
    }

    #[inline]
    fn texel(&self, k: usize) -> (Vec3, Vec3, Vec3) {
        (
            Vec3::new(
                self.position[0][k],
                self.position[1][k],
                self.position[2][k],
            ),
            Vec3::new(self.normal[0][k], self.normal[1][k], self.normal[2][k]),
            Vec3::new(
                self.flux_over_pi[0][k],
                self.flux_over_pi[1][k],
                self.flux_over_pi[2][k],
            ),
        )
    }
}

/// Everything the gather needs besides the receivers: the RSM's planes, its projection
/// and the settings, with the sample pattern made once.
pub struct Gatherer<'a> {
    rsm: &'a Rsm,
    planes: RsmPlanes,
    pattern: SamplePattern,
    packed: kernel::PackedPattern,
    compact: Option<kernel::CompactTexels>,
    cube: Option<cube::CubeGather>,
    rotated: Option<lowdisc::RotatedHammersley>,
    importance: Option<importance::FluxImportance>,
    isa: kernel::Isa,
    settings: GatherSettings,
    min_distance_sq: f32,
}

impl<'a> Gatherer<'a> {
    /// Prepares a gather over `rsm` with `settings`.
    pub fn new(rsm: &'a Rsm, settings: &GatherSettings) -> Gatherer<'a> {
        let pattern = match variants::Variant::of(settings.estimator) {
            Some(v) => variants::pattern(
                v,
                settings.samples,
                settings.r_max,
                rsm.size(),
                settings.seed,
            ),
            None => SamplePattern::new(
                settings.samples,
                settings.r_max,
                rsm.size(),
                settings.estimator,
                settings.seed,
            ),
        };
        let d = settings.guard.min_distance();
        let planes = RsmPlanes::new(rsm);
        let compact = (settings.estimator == Estimator::ExhaustiveMap)
            .then(|| kernel::CompactTexels::new(&planes));
        let cube = (rsm.frame.kind == crate::rsm::MapKind::Cube)
            .then(|| cube::CubeGather::new(&rsm.frame).with_face_planes(&planes));
        let rotation = match settings.estimator {
            Estimator::Hammersley => Some(lowdisc::Rotation::Random {
                seed: settings.seed,
            }),
            Estimator::BlueNoise => Some(lowdisc::Rotation::BlueNoise(
                lowdisc::BlueNoiseRotation::new(settings.seed),
            )),
            _ => None,
        };
        let rotated = rotation
            .map(|r| lowdisc::RotatedHammersley::new(settings.samples, pattern.radius_texels, r));
        let pattern = match &rotated {
            Some(r) => r.base_pattern(),
            None => pattern,
        };
        let importance = (settings.estimator == Estimator::FluxImportance)
            .then(|| importance::FluxImportance::new(&planes));
        Gatherer {
            rsm,
            planes,
            compact,
            cube,
            rotated,
            importance,
            packed: kernel::PackedPattern::new(&pattern),
            isa: kernel::Isa::detect(),
            pattern,
            settings: settings.clone(),
            min_distance_sq: d * d,
        }
    }

    /// Forces the version of the SIMD loops (default: the best the CPU supports); every
    /// version gives the same bits, so this only changes the speed (benchmarks use it to
    /// compare the versions on one machine). A version the CPU lacks runs the portable loop.
    #[doc(hidden)]
    pub fn with_isa(mut self, isa: kernel::Isa) -> Gatherer<'a> {
        self.isa = isa;
        self
    }

    /// Replaces the sample pattern made from the settings by `pattern` (a pattern read back
    /// from a file, `pattern.bin`); its `radius_texels` is also the `exhaustive-disc` disc's
    /// radius. With the pattern [`Gatherer::new`] made, the image is unchanged to the bit.
    /// The estimators that draw per pixel (`hammersley`, `blue-noise`, `flux-importance`)
    /// do not read it.
    pub fn with_pattern(mut self, pattern: SamplePattern) -> Gatherer<'a> {
        self.packed = kernel::PackedPattern::new(&pattern);
        self.pattern = pattern;
        self
    }

    /// The sample pattern in use (for `hammersley` and `blue-noise`, the unrotated set of
    /// `lowdisc`).
    pub fn pattern(&self) -> &SamplePattern {
        &self.pattern
    }

    /// The indirect irradiance `sum_p w_p E_p(x, n)` [W/m^2] at receiver `x` with unit
    /// normal `n` (facing the viewer), with pixel `(0, 0)`'s samples for the estimators
    /// that draw per pixel ([`Gatherer::irradiance_at`]).
    pub fn irradiance(&self, x: Vec3, n: Vec3) -> Vec3 {
        self.irradiance_at([0, 0], x, n)
    }

    /// [`Gatherer::irradiance`] of pixel `pixel` (`[i, j]`: column, row from the top),
    /// whose samples `hammersley`, `blue-noise` and `flux-importance` draw from the seed
    /// and the pixel; the other estimators do not depend on the pixel.
    pub fn irradiance_at(&self, pixel: [u32; 2], x: Vec3, n: Vec3) -> Vec3 {
        let own;
        let packed = match &self.rotated {
            Some(r) => {
                own = r.packed(pixel);
                &own
            }
            None => &self.packed,
        };
        match self.settings.estimator {
            Estimator::ExhaustiveMap => self.exhaustive_map(x, n),
            Estimator::FluxImportance => match &self.importance {
                Some(sampler) => sampler.irradiance(
                    self.settings.seed,
                    self.settings.samples,
                    lowdisc::pixel_key(pixel),
                    x,
                    n,
                    self.min_distance_sq,
                ),
                None => Vec3::ZERO,
            },
            estimator if variants::Variant::of(estimator).is_some() => {
                self.variant(estimator, x, n)
            }
            estimator => {
                if let Some(cube) = &self.cube {
                    let Some((face, centre)) = cube.home(x) else {
                        return Vec3::ZERO;
                    };
                    return if estimator == Estimator::ExhaustiveDisc {
                        let r = f64::from(self.pattern.radius_texels);
                        cube.exhaustive_disc(
                            &self.planes,
                            r,
                            x,
                            n,
                            face,
                            centre,
                            self.min_distance_sq,
                        )
                    } else {
                        cube.sampled_with(
                            self.isa,
                            &self.planes,
                            packed,
                            self.pattern.radius_texels,
                            x,
                            n,
                            face,
                            centre,
                            self.min_distance_sq,
                        )
                    };
                }
                let Some(st) = self.rsm.frame.project(x) else {
                    return Vec3::ZERO;
                };
                let centre = st * self.planes.size as f32;
                if estimator == Estimator::ExhaustiveDisc {
                    self.exhaustive_disc(x, n, centre)
                } else {
                    kernel::sampled(
                        self.isa,
                        &self.planes,
                        packed,
                        x,
                        n,
                        centre,
                        self.min_distance_sq,
                    )
                }
            }
        }
    }

    fn variant(&self, estimator: Estimator, x: Vec3, n: Vec3) -> Vec3 {
        let Some(variant) = variants::Variant::of(estimator) else {
            return Vec3::ZERO;
        };
        let (home, centre) = match &self.cube {
            Some(cube) => {
                let Some((face, centre)) = cube.home(x) else {
                    return Vec3::ZERO;
                };
                (Some((cube, face)), centre)
            }
            None => {
                let Some(st) = self.rsm.frame.project(x) else {
                    return Vec3::ZERO;
                };
                (None, st * self.planes.size as f32)
            }
        };
        variants::irradiance(
            variant,
            &self.planes,
            &self.pattern,
            self.settings.seed,
            home,
            x,
            n,
            centre,
            self.min_distance_sq,
        )
    }

    /// `sum_p a_p G_p Phi_p / pi` over the texels `p` overlapping the disc of radius `R`
    /// around `centre` (texel units), `a_p` the exact overlap area: in f64, texel after
    /// texel in row-major order (texels of overlap 0 skipped). Each map row is split by
    /// [`disc::DiscRow::span`]: the rim texels get [`disc::DiscRow::overlap`], the run
    /// inside the disc its short-path weight without the tests (one number for the whole
    /// run where [`disc::DiscRow::uniform_inside_overlap`] allows, usually 1); the bits are
    /// those of the sum over every texel of the bounding box with `overlap` (a test
    /// compares them).
    fn exhaustive_disc(&self, x: Vec3, n: Vec3, centre: Vec2) -> Vec3 {
        let sum = self.exhaustive_disc_f64(x, n, centre);
        Vec3::new(sum[0] as f32, sum[1] as f32, sum[2] as f32)
    }

    /// [`Gatherer::exhaustive_disc`] before the rounding to f32.
    fn exhaustive_disc_f64(&self, x: Vec3, n: Vec3, centre: Vec2) -> [f64; 3] {
        #[cfg(target_arch = "x86_64")]
        if self.isa != kernel::Isa::Portable && std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2 (checked just above).
            return unsafe { self.exhaustive_disc_avx2(x, n, centre) };
        }
        self.exhaustive_disc_body(x, n, centre)
    }

    /// [`Gatherer::exhaustive_disc_body`] compiled for AVX2 (rounding instructions for the
    /// rows' bounds, wider conversions): the same IEEE operations, so the same bits.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn exhaustive_disc_avx2(&self, x: Vec3, n: Vec3, centre: Vec2) -> [f64; 3] {
        self.exhaustive_disc_body(x, n, centre)
    }

    #[inline(always)]
    fn exhaustive_disc_body(&self, x: Vec3, n: Vec3, centre: Vec2) -> [f64; 3] {
        let size = self.planes.size as i64;
        let r = f64::from(self.pattern.radius_texels);
        let (cx, cy) = (f64::from(centre.x), f64::from(centre.y));
        let i0 = ((cx - r).floor() as i64).max(0);
        let i1 = ((cx + r).ceil() as i64).min(size);
        let j0 = ((cy - r).floor() as i64).max(0);
        let j1 = ((cy + r).ceil() as i64).min(size);
        let mut sum = [0f64; 3];
        let width = (i1 - i0).max(0) as usize;
        let mut g_row = vec![0f32; width];
        let [fr, fg, fb] = &self.planes.flux_over_pi;
        for j in j0..j1 {
            let y0 = j as f64;
            let row = disc::DiscRow::new(cx, cy, r, y0, y0 + 1.0);
            let span = row.span(i0, i1);
            if span.hi <= span.lo {
                continue;
            }
            let k0 = (j * size + span.lo) as usize;
            let len = (span.hi - span.lo) as usize;
            let g_row = &mut g_row[..len];
            kernel::geometry_run(
                self.isa,
                &self.planes,
                k0,
                x,
                n,
                self.min_distance_sq,
                g_row,
            );
            let rim = |i: i64, sum: &mut [f64; 3]| {
                let x0 = i as f64;
                let a = row.overlap(x0, x0 + 1.0);
                if a <= 0.0 {
                    return;
                }
                let k = (j * size + i) as usize;
                let wg = a * f64::from(g_row[(i - span.lo) as usize]);
                sum[0] += wg * f64::from(fr[k]);
                sum[1] += wg * f64::from(fg[k]);
                sum[2] += wg * f64::from(fb[k]);
            };
            let (a, b) = span.inside;
            for i in span.lo..a {
                rim(i, &mut sum);
            }
            if b > a {
                // The inside run: the same operations as the rim's without the overlap's
                // tests (the ordered sums bound the loop: their additions' latency).
                let (ka, m) = ((j * size + a) as usize, (b - a) as usize);
                let g = &g_row[(a - span.lo) as usize..][..m];
                let (fr, fg, fb) = (&fr[ka..ka + m], &fg[ka..ka + m], &fb[ka..ka + m]);
                let [mut sr, mut sg, mut sb] = sum;
                match row.uniform_inside_overlap(a, b) {
                    // `1 G` is `G`: the terms are the exact products `G Phi` (the usual
                    // case: integer columns, a centre of moderate size).
                    Some(1.0) => {
                        for q in 0..m {
                            let g = f64::from(g[q]);
                            sr += g * f64::from(fr[q]);
                            sg += g * f64::from(fg[q]);
                            sb += g * f64::from(fb[q]);
                        }
                    }
                    uniform => {
                        for q in 0..m {
                            let w = uniform
                                .unwrap_or_else(|| row.inside_overlap((a + q as i64) as f64));
                            // Never false (inside texels overlap); skipped as in the rim.
                            if w > 0.0 {
                                let wg = w * f64::from(g[q]);
                                sr += wg * f64::from(fr[q]);
                                sg += wg * f64::from(fg[q]);
                                sb += wg * f64::from(fb[q]);
                            }
                        }
                    }
                }
                sum = [sr, sg, sb];
            }
            for i in b.max(span.lo)..span.hi {
                rim(i, &mut sum);
            }
        }
        sum
    }

    /// The `exhaustive-disc` sum texel by texel over the disc's bounding box, each weight
    /// from [`disc::DiscRow::overlap`]: the brute-force twin of
    /// [`Gatherer::exhaustive_disc`], which must give the same bits.
    #[cfg(test)]
    fn exhaustive_disc_per_texel(&self, x: Vec3, n: Vec3, centre: Vec2) -> [f64; 3] {
        let size = self.planes.size as i64;
        let r = f64::from(self.pattern.radius_texels);
        let (cx, cy) = (f64::from(centre.x), f64::from(centre.y));
        let i0 = ((cx - r).floor() as i64).max(0);
        let i1 = ((cx + r).ceil() as i64).min(size);
        let j0 = ((cy - r).floor() as i64).max(0);
        let j1 = ((cy + r).ceil() as i64).min(size);
        let mut sum = [0f64; 3];
        // The geometric factors of a row's texels, vectorised (the same bits as
        // `vpl::geometry_term` per texel).
        let mut g_row = vec![0f32; (i1 - i0).max(0) as usize];
        for j in j0..j1 {
            let y0 = j as f64;
            let row = disc::DiscRow::new(cx, cy, r, y0, y0 + 1.0);
            let k0 = (j * size + i0) as usize;
            kernel::geometry_run(
                self.isa,
                &self.planes,
                k0,
                x,
                n,
                self.min_distance_sq,
                &mut g_row,
            );
            for (i, &g) in (i0..i1).zip(&g_row) {
                let x0 = i as f64;
                let a = row.overlap(x0, x0 + 1.0);
                if a <= 0.0 {
                    continue;
                }
                let k = (j * size + i) as usize;
                let f = Vec3::new(
                    self.planes.flux_over_pi[0][k],
                    self.planes.flux_over_pi[1][k],
                    self.planes.flux_over_pi[2][k],
                );
                let wg = a * f64::from(g);
                sum[0] += wg * f64::from(f.x);
                sum[1] += wg * f64::from(f.y);
                sum[2] += wg * f64::from(f.z);
            }
        }
        sum
    }

    fn exhaustive_map(&self, x: Vec3, n: Vec3) -> Vec3 {
        if let Some(compact) = &self.compact {
            return kernel::exhaustive(self.isa, compact, x, n, self.min_distance_sq);
        }
        let mut sum = [0f64; 3];
        for &k in &self.planes.covered {
            let (x_p, n_p, f) = self.planes.texel(k as usize);
            let g = f64::from(vpl::geometry_term(x, n, x_p, n_p, self.min_distance_sq));
            sum[0] += g * f64::from(f.x);
            sum[1] += g * f64::from(f.y);
            sum[2] += g * f64::from(f.z);
        }
        Vec3::new(sum[0] as f32, sum[1] as f32, sum[2] as f32)
    }

    /// The indirect radiance image `L_ind = rho / pi * E` over the camera's G-buffer.
    /// Reports one unit of progress per image row; stops when cancelled.
    pub fn radiance_image(&self, gbuffer: &SurfaceBuffer, progress: &Progress) -> Result<Image> {
        let width = gbuffer.width as usize;
        let mut pixels = vec![Vec3::ZERO; gbuffer.triangle.len()];
        if let (Estimator::ExhaustiveMap, Some(compact)) = (self.settings.estimator, &self.compact)
        {
            // Cache-blocked: a row's receivers in tiles share each block of texels (the
            // same bits as one receiver at a time).
            pixels
                .par_chunks_mut(width.max(1))
                .enumerate()
                .try_for_each(|(j, row)| {
                    let covered: Vec<usize> = (0..row.len())
                        .filter(|&i| gbuffer.triangle[j * width + i] != NO_TRIANGLE)
                        .collect();
                    for tile in covered.chunks(kernel::RECEIVER_TILE) {
                        progress.check()?;
                        let receivers: Vec<(Vec3, Vec3)> = tile
                            .iter()
                            .map(|&i| {
                                (
                                    gbuffer.position[j * width + i],
                                    gbuffer.normal[j * width + i],
                                )
                            })
                            .collect();
                        let mut e = vec![Vec3::ZERO; tile.len()];
                        kernel::exhaustive_many(
                            self.isa,
                            compact,
                            &receivers,
                            self.min_distance_sq,
                            &mut e,
                        );
                        for (&i, e) in tile.iter().zip(e) {
                            row[i] = gbuffer.albedo[j * width + i] * e * (1.0 / PI);
                        }
                    }
                    progress.advance(1);
                    Ok(())
                })?;
            return Ok(Image {
                width: gbuffer.width,
                height: gbuffer.height,
                pixels,
            });
        }
        pixels
            .par_chunks_mut(width.max(1))
            .enumerate()
            .try_for_each(|(j, row)| {
                progress.check()?;
                for (i, out) in row.iter_mut().enumerate() {
                    let k = j * width + i;
                    if gbuffer.triangle[k] == NO_TRIANGLE {
                        continue;
                    }
                    // A row of exhaustive gathers over a large map takes seconds: look at
                    // the cancellation flag (one relaxed load) every pixel, so that Ctrl-C
                    // stops within a fraction of a second.
                    progress.check()?;
                    let pixel = [i as u32, j as u32];
                    let e = self.irradiance_at(pixel, gbuffer.position[k], gbuffer.normal[k]);
                    *out = gbuffer.albedo[k] * e * (1.0 / PI);
                }
                progress.advance(1);
                Ok(())
            })?;
        Ok(Image {
            width: gbuffer.width,
            height: gbuffer.height,
            pixels,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::random::uniform_f32;
    use proptest::prelude::*;

    /// A Cornell-box RSM of side 48 whose texels are then replaced by random ones (every
    /// seventh empty), so that every flux, normal and distance occurs.
    fn random_rsm(seed: u64) -> Rsm {
        let (scene, _) = crate::scene::file::builtin_cornell().expect("built-in scene");
        let mut rsm = Rsm::render(&scene, &scene.lights[0], 48);
        let u = |k: usize, c: u64| uniform_f32(seed, c, k as u64);
        for k in 0..rsm.triangle.len() {
            if k % 7 == 3 {
                rsm.triangle[k] = NO_TRIANGLE;
                rsm.flux[k] = Vec3::ZERO;
                rsm.normal[k] = Vec3::ZERO;
                continue;
            }
            rsm.position[k] = Vec3::new(u(k, 0), u(k, 1), u(k, 2)) * 2.0 - 1.0;
            rsm.normal[k] =
                (Vec3::new(u(k, 3), u(k, 4), u(k, 5)) * 2.0 - 1.0).normalize_or(Vec3::Y);
            rsm.flux[k] = Vec3::new(u(k, 6), u(k, 7), u(k, 8)) * 1e-3;
        }
        rsm
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(128))]

        /// The split rows give the bits of the texel-by-texel sum over the bounding box,
        /// for discs inside, across and outside the map, centres on texel edges or not.
        #[test]
        fn the_split_disc_sum_is_the_per_texel_sum(
            seed in 0u64..1000,
            r_max in prop_oneof![0.001f32..0.05, 0.05f32..0.6, Just(0.1f32), Just(1.0f32)],
            cx in -20f32..68.0,
            cy in -20f32..68.0,
            on_edge in any::<bool>(),
            guard in prop_oneof![Just(0.0f32), 0.01f32..0.3],
            x in prop::array::uniform3(-1.2f32..1.2),
            n in prop::array::uniform3(-1f32..1.0),
        ) {
            let rsm = random_rsm(seed);
            let settings = GatherSettings {
                samples: 1,
                r_max,
                estimator: Estimator::ExhaustiveDisc,
                seed: 0,
                guard: if guard > 0.0 {
                    crate::settings::SingularityGuard::MinDistance(guard)
                } else {
                    crate::settings::SingularityGuard::None
                },
            };
            let centre = if on_edge {
                Vec2::new(cx.round(), cy.round())
            } else {
                Vec2::new(cx, cy)
            };
            let n = Vec3::from(n).normalize_or(Vec3::Z);
            for isa in kernel::Isa::ALL {
                let g = Gatherer::new(&rsm, &settings).with_isa(isa);
                let fast = g.exhaustive_disc_f64(Vec3::from(x), n, centre);
                let slow = g.exhaustive_disc_per_texel(Vec3::from(x), n, centre);
                for c in 0..3 {
                    prop_assert_eq!(fast[c].to_bits(), slow[c].to_bits(), "{:?} {:?}", fast, slow);
                }
            }
        }
    }
}
