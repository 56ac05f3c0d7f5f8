//! Screen-space interpolation of the gather: the paper's speed-up (Dachsbacher and
//! Stamminger 2005, section 4.2).
//!
//! The indirect irradiance varies slowly over most of a surface, so it is gathered at a low
//! resolution only and interpolated in screen space, except where the interpolation would
//! mix surfaces that do not belong together.
//!
//! # Method
//!
//! With the low-resolution factor `k` ([`InterpolationSettings::factor`]) and a `W x H`
//! camera G-buffer:
//!
//! 1. **Samples.** The sample columns are `0, k, 2k, ...` (every multiple of `k` below
//!    `W`) and, when `W - 1` is not one of them, the last column `W - 1`; the sample rows
//!    likewise. The offset is thus 0: the top-left pixel is a sample, and the extra last
//!    column and row give every pixel four surrounding samples without extrapolation (the
//!    last cell of a row or column is narrower than `k` when `k` does not divide `W - 1`).
//!    At every covered sample pixel the irradiance `E = sum_p w_p E_p` is gathered with
//!    [`Gatherer::irradiance_at`], exactly as [`Gatherer::radiance_image`] does for that pixel.
//! 2. **Interpolation.** A pixel `(i, j)` lies in the cell spanned by the sample columns
//!    `c_a <= i <= c_(a+1)` and rows `r_b <= j <= r_(b+1)`; its bilinear weights are
//!    `(1 - u)(1 - v), u (1 - v), (1 - u) v, u v` with `u = (i - c_a) / (c_(a+1) - c_a)`,
//!    `v` alike. Each of the four corners is **suitable** when it is covered, the angle
//!    between its normal and the pixel's is at most
//!    [`InterpolationSettings::normal_threshold_degrees`] and its world position is within
//!    [`InterpolationSettings::distance_threshold`] times the scene's diagonal of the
//!    pixel's. All four corners are tested and counted, including those of weight zero (for
//!    a pixel on a sample row or column): a zero-weight corner that is unsuitable can force
//!    a recomputation, and one that is suitable counts toward the minimum, so such a pixel
//!    may be interpolated from a single suitable sample of its row (a copy of it). When at least
//!    [`InterpolationSettings::min_suitable`] corners are suitable and their weights sum to
//!    more than zero, `E` is the weighted mean of the suitable corners' irradiance
//!    (bilinear weights renormalised over them); otherwise the pixel is **recomputed**: `E`
//!    is gathered at the pixel itself.
//! 3. **Radiance.** `L = rho / pi * E` with the pixel's *own* albedo `rho`: the irradiance is
//!    interpolated, not the radiance, so texture and material edges stay sharp.
//!
//! A sample pixel takes its own gathered value, so it is exact, and with `k = 1` every
//! pixel is a sample and the image equals [`Gatherer::radiance_image`] bit for bit. Empty
//! pixels ([`NO_TRIANGLE`]) are black; they are neither samples that are gathered nor
//! recomputed, and as corners they are never suitable.
//!
//! # Cost, determinism, progress
//!
//! The gather runs at `samples_computed` sample pixels (about `1/k^2` of the covered
//! pixels) plus the recomputed ones ([`Interpolated::recomputed_fraction`]). The samples
//! are gathered in parallel over square tiles of 8 x 8 samples; the pixels are decided in
//! parallel over bands of `8k` rows, each band in tiles of `8k x 8k` pixels, and the
//! recomputed ones are then gathered in that order, in parallel chunks of 64. Tiles keep
//! consecutive gathers on neighbouring parts of the map while these are in cache (in a
//! simulation of a 2 MiB L2 cache, the gather kernel's misses at factor 4 fall by a third
//! against row order). Each value is a pure function of the G-buffer and the gatherer,
//! summed in a fixed order, so the result is bit-identical for any number of threads and
//! any order. The progress reporter advances one unit per sample row and per image row
//! ([`progress_units`] in all) and the work stops with [`crate::Error::Interrupted`] when it
//! is cancelled.

use std::f32::consts::PI;

use glam::Vec3;
use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::gather::Gatherer;
use crate::image::Image;
use crate::progress::Progress;
use crate::raster::{NO_TRIANGLE, SurfaceBuffer};
use crate::settings::InterpolationSettings;

/// The result of [`interpolate`].
#[derive(Clone, Debug, PartialEq)]
pub struct Interpolated {
    /// The interpolated indirect radiance `I`, W/(m^2 sr), the G-buffer's size.
    pub image: Image,
    /// Per pixel, row-major: whether the pixel was recomputed (gathered fully because too
    /// few of its surrounding samples were suitable). False for samples and empty pixels.
    pub recomputed: Vec<bool>,
    /// How many pixels were recomputed (the `true`s of [`Interpolated::recomputed`]).
    pub recomputed_pixels: usize,
    /// `recomputed_pixels` divided by the number of covered pixels (sample pixels
    /// included in the denominator); 0 when no pixel is covered.
    pub recomputed_fraction: f64,
    /// How many low-resolution samples were gathered (the covered sample pixels).
    pub samples_computed: usize,
}

impl Interpolated {
    /// The fraction of covered pixels at which the gather ran (samples and recomputed
    /// pixels): the cost relative to the full gather, ignoring the interpolation itself.
    /// 0 when no pixel is covered.
    pub fn gathered_fraction(&self, covered_pixels: usize) -> f64 {
        if covered_pixels == 0 {
            0.0
        } else {
            (self.samples_computed + self.recomputed_pixels) as f64 / covered_pixels as f64
        }
    }
}

/// The side, in samples, of the square tiles in which the samples are gathered, and in
/// low-resolution cells, of the tiles in which the pixels are interpolated or recomputed:
/// an order with better cache locality than plain rows. It changes no value.
const TILE: usize = 8;

/// Recomputed pixels per parallel work item.
const RECOMPUTE_CHUNK: usize = 64;

/// A low-resolution sample: the G-buffer's position and normal at the sample pixel and the
/// irradiance gathered there; `covered` is false (and the rest zero) for an empty pixel.
#[derive(Clone, Copy, Debug)]
struct Sample {
    position: Vec3,
    normal: Vec3,
    irradiance: Vec3,
    covered: bool,
}

impl Sample {
    const EMPTY: Sample = Sample {
        position: Vec3::ZERO,
        normal: Vec3::ZERO,
        irradiance: Vec3::ZERO,
        covered: false,
    };
}

/// The suitability test of one pixel (position `x`, normal `n`) against its corners.
struct Suitability {
    x: Vec3,
    n: Vec3,
    cos_min: f32,
    d_max_sq: f32,
}

impl Suitability {
    /// The weighted mean irradiance of the suitable ones among `corners` (sample index,
    /// bilinear weight), or `None` when fewer than `min_suitable` are suitable or their
    /// weights sum to zero (the pixel is then recomputed).
    #[inline(always)]
    fn interpolate(
        &self,
        samples: &[Sample],
        corners: &[(usize, f32); 4],
        min_suitable: usize,
    ) -> Option<Vec3> {
        let mut suitable = 0usize;
        let mut weight = 0f32;
        let mut sum = Vec3::ZERO;
        for &(q, wt) in corners {
            let s = &samples[q];
            if !s.covered
                || s.normal.dot(self.n) < self.cos_min
                || (s.position - self.x).length_squared() > self.d_max_sq
            {
                continue;
            }
            suitable += 1;
            weight += wt;
            sum += s.irradiance * wt;
        }
        (suitable >= min_suitable && weight > 0.0).then(|| sum / weight)
    }
}

/// The sample coordinates along an axis of `n` pixels with factor `k`: `0, k, 2k, ...` below
/// `n`, then `n - 1` if it is not among them. Empty when `n == 0`.
pub fn sample_coordinates(n: u32, k: u32) -> Vec<u32> {
    if n == 0 {
        return Vec::new();
    }
    let k = k.max(1);
    let mut c: Vec<u32> = (0..n).step_by(k as usize).collect();
    if c.last() != Some(&(n - 1)) {
        c.push(n - 1);
    }
    c
}

/// The progress units [`interpolate`] reports for an image `height` rows high with factor
/// `factor`: one per sample row, one per image row.
pub fn progress_units(height: u32, factor: u32) -> u64 {
    sample_coordinates(height, factor).len() as u64 + u64::from(height)
}

/// Where pixel `p` lies between the sample coordinates `c`: the indices of the two
/// surrounding samples, the weight of the second (`0` at the first, `1` at the second),
/// and the index of the sample at `p` if `p` is a sample coordinate.
#[derive(Clone, Copy, Debug)]
struct Span {
    lo: usize,
    hi: usize,
    t: f32,
    at: Option<usize>,
}

fn spans(n: u32, c: &[u32], k: u32) -> Vec<Span> {
    let k = k.max(1);
    (0..n)
        .map(|p| {
            if c.len() < 2 {
                return Span {
                    lo: 0,
                    hi: 0,
                    t: 0.0,
                    at: (p == 0).then_some(0),
                };
            }
            let lo = ((p / k) as usize).min(c.len() - 2);
            let hi = lo + 1;
            let (a, b) = (c[lo], c[hi]);
            let t = (p - a) as f32 / (b - a) as f32;
            let at = if p == a {
                Some(lo)
            } else if p == b {
                Some(hi)
            } else {
                None
            };
            Span { lo, hi, t, at }
        })
        .collect()
}

/// The interpolated indirect radiance image over `gbuffer`: see the module documentation
/// for the method.
///
/// `scene_diagonal` is the diagonal of the scene's bounding box in metres (the unit of
/// [`InterpolationSettings::distance_threshold`]). Reports [`progress_units`] units of
/// progress; stops with [`Error::Interrupted`] when cancelled.
///
/// Errors: [`Error::Parameter`] when `settings` is out of range
/// ([`InterpolationSettings::validate`]) or `scene_diagonal` is not finite and positive, or
/// when the G-buffer's planes do not match its size.
pub fn interpolate(
    gatherer: &Gatherer,
    gbuffer: &SurfaceBuffer,
    settings: &InterpolationSettings,
    scene_diagonal: f32,
    progress: &Progress,
) -> Result<Interpolated> {
    settings.validate()?;
    if !(scene_diagonal.is_finite() && scene_diagonal > 0.0) {
        return Err(Error::parameter(
            "scene diagonal",
            format!("{scene_diagonal} must be a positive, finite length in metres"),
        ));
    }
    let (w, h) = (gbuffer.width, gbuffer.height);
    let n = w as usize * h as usize;
    if [
        gbuffer.triangle.len(),
        gbuffer.position.len(),
        gbuffer.normal.len(),
        gbuffer.albedo.len(),
    ]
    .iter()
    .any(|&len| len != n)
    {
        return Err(Error::parameter(
            "gbuffer",
            format!("its planes do not all hold {w}x{h} pixels"),
        ));
    }
    let k = settings.factor;
    let cols = sample_coordinates(w, k);
    let rows = sample_coordinates(h, k);
    let width = w as usize;
    let ncols = cols.len();

    // Pass 1: the low-resolution samples (irradiance zero where empty), in square tiles of
    // `TILE` x `TILE` samples, in parallel over tiles (fine-grained enough to keep both
    // threads busy to the end): the gathers of one tile read overlapping neighbourhoods of
    // the map, which then stay in cache.
    let (tile_rows, tile_cols) = (rows.len().div_ceil(TILE), ncols.div_ceil(TILE));
    let tiles: Vec<Vec<Sample>> = (0..tile_rows * tile_cols)
        .into_par_iter()
        .map(|t| {
            let (r0, c0) = ((t / tile_cols) * TILE, (t % tile_cols) * TILE);
            let (r1, c1) = ((r0 + TILE).min(rows.len()), (c0 + TILE).min(ncols));
            let mut out = Vec::with_capacity((r1 - r0) * (c1 - c0));
            for &j in &rows[r0..r1] {
                for &i in &cols[c0..c1] {
                    let p = j as usize * width + i as usize;
                    if gbuffer.triangle[p] == NO_TRIANGLE {
                        out.push(Sample::EMPTY);
                        continue;
                    }
                    progress.check()?;
                    let (x, n) = (gbuffer.position[p], gbuffer.normal[p]);
                    out.push(Sample {
                        position: x,
                        normal: n,
                        irradiance: gatherer.irradiance_at([i, j], x, n),
                        covered: true,
                    });
                }
            }
            if c1 == ncols {
                // The last tile of a band of sample rows reports the band.
                progress.advance((r1 - r0) as u64);
            }
            Ok(out)
        })
        .collect::<Result<_>>()?;
    let mut samples = vec![Sample::EMPTY; ncols * rows.len()];
    for (t, tile) in tiles.iter().enumerate() {
        let (r0, c0) = ((t / tile_cols) * TILE, (t % tile_cols) * TILE);
        let c1 = (c0 + TILE).min(ncols);
        for (r, row) in tile.chunks(c1 - c0).enumerate() {
            let start = (r0 + r) * ncols + c0;
            samples[start..start + row.len()].copy_from_slice(row);
        }
    }
    let samples_computed = samples.iter().filter(|s| s.covered).count();

    // Pass 2: every pixel, from the samples or recomputed, in bands of `TILE * k` rows,
    // each band in tiles of `TILE * k` columns (so that the recomputed pixels of a tile,
    // which lie along the same edges, read neighbouring parts of the map one after the
    // other).
    let x_spans = spans(w, &cols, k);
    let y_spans = spans(h, &rows, k);
    let cos_min = settings.normal_threshold_degrees.to_radians().cos();
    let d_max = settings.distance_threshold * scene_diagonal;
    let d_max_sq = d_max * d_max;
    let min_suitable = settings.min_suitable as usize;
    let band = (TILE * k as usize).max(1);
    let mut pixels = vec![Vec3::ZERO; n];
    let mut recomputed = vec![false; n];
    let todo: Vec<Vec<usize>> = pixels
        .par_chunks_mut((band * width).max(1))
        .zip(y_spans.par_chunks(band))
        .enumerate()
        .map(|(b, (out, band_spans))| {
            let j0 = b * band;
            // The band's pixels to recompute, tile after tile.
            let mut todo: Vec<usize> = Vec::new();
            for i0 in (0..width).step_by(band) {
                let i1 = (i0 + band).min(width);
                for (r, ys) in band_spans.iter().enumerate() {
                    let row = r * width;
                    let (lo, hi) = (ys.lo * ncols, ys.hi * ncols);
                    for (i, xs) in x_spans.iter().enumerate().take(i1).skip(i0) {
                        let p = (j0 + r) * width + i;
                        if gbuffer.triangle[p] == NO_TRIANGLE {
                            continue;
                        }
                        let e = if let (Some(a), Some(b)) = (xs.at, ys.at) {
                            samples[b * ncols + a].irradiance
                        } else {
                            let corners = [
                                (lo + xs.lo, (1.0 - xs.t) * (1.0 - ys.t)),
                                (lo + xs.hi, xs.t * (1.0 - ys.t)),
                                (hi + xs.lo, (1.0 - xs.t) * ys.t),
                                (hi + xs.hi, xs.t * ys.t),
                            ];
                            let suitability = Suitability {
                                x: gbuffer.position[p],
                                n: gbuffer.normal[p],
                                cos_min,
                                d_max_sq,
                            };
                            match suitability.interpolate(&samples, &corners, min_suitable) {
                                Some(e) => e,
                                None => {
                                    todo.push(p);
                                    continue;
                                }
                            }
                        };
                        // The same expression as `Gatherer::radiance_image`, so that samples
                        // and recomputed pixels are bit-identical to it.
                        out[row + i] = gbuffer.albedo[p] * e * (1.0 / PI);
                    }
                }
            }
            todo
        })
        .collect();
    // The recomputed pixels, gathered in that order in small parallel chunks; the progress
    // reporter advances the image's rows in proportion.
    let todo: Vec<usize> = todo.concat();
    let chunks = todo.len().div_ceil(RECOMPUTE_CHUNK);
    let rows_done = |c: usize| (c as u64 * u64::from(h)) / chunks.max(1) as u64;
    let gathered: Vec<Vec<Vec3>> = todo
        .par_chunks(RECOMPUTE_CHUNK)
        .enumerate()
        .map(|(c, chunk)| {
            let mut out = Vec::with_capacity(chunk.len());
            for &p in chunk {
                progress.check()?;
                let pixel = [(p % width) as u32, (p / width) as u32];
                let e = gatherer.irradiance_at(pixel, gbuffer.position[p], gbuffer.normal[p]);
                out.push(gbuffer.albedo[p] * e * (1.0 / PI));
            }
            progress.advance(rows_done(c + 1) - rows_done(c));
            Ok(out)
        })
        .collect::<Result<_>>()?;
    if chunks == 0 {
        progress.advance(u64::from(h));
    }
    for (&p, l) in todo.iter().zip(gathered.iter().flatten()) {
        recomputed[p] = true;
        pixels[p] = *l;
    }

    let covered = gbuffer
        .triangle
        .iter()
        .filter(|&&t| t != NO_TRIANGLE)
        .count();
    let recomputed_pixels = recomputed.iter().filter(|&&r| r).count();
    let recomputed_fraction = if covered == 0 {
        0.0
    } else {
        recomputed_pixels as f64 / covered as f64
    };
    Ok(Interpolated {
        image: Image {
            width: w,
            height: h,
            pixels,
        },
        recomputed,
        recomputed_pixels,
        recomputed_fraction,
        samples_computed,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sample_coordinates_cover_both_ends() {
        assert_eq!(sample_coordinates(0, 4), Vec::<u32>::new());
        assert_eq!(sample_coordinates(1, 4), vec![0]);
        assert_eq!(sample_coordinates(9, 4), vec![0, 4, 8]);
        assert_eq!(sample_coordinates(10, 4), vec![0, 4, 8, 9]);
        assert_eq!(sample_coordinates(3, 1), vec![0, 1, 2]);
    }

    #[test]
    fn spans_are_bilinear() {
        let c = sample_coordinates(10, 4);
        let s = spans(10, &c, 4);
        assert_eq!((s[0].lo, s[0].hi, s[0].at), (0, 1, Some(0)));
        assert_eq!((s[2].lo, s[2].hi, s[2].t, s[2].at), (0, 1, 0.5, None));
        assert_eq!((s[4].lo, s[4].at), (1, Some(1)));
        assert_eq!((s[8].lo, s[8].hi, s[8].at), (2, 3, Some(2)));
        assert_eq!((s[9].lo, s[9].hi, s[9].t, s[9].at), (2, 3, 1.0, Some(3)));
        let c = sample_coordinates(9, 4);
        let s = spans(9, &c, 4);
        assert_eq!((s[8].lo, s[8].hi, s[8].t, s[8].at), (1, 2, 1.0, Some(2)));
        let s = spans(1, &sample_coordinates(1, 4), 4);
        assert_eq!((s[0].lo, s[0].hi, s[0].at), (0, 0, Some(0)));
    }
}
