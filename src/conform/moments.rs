//! The exact per-pixel expectation and one-sample variance of a sampled gather.
//!
//! A sampled gather draws `K` points `u` of the disc `D` (radius `R` texels, around the
//! receiver's projection) with density `p(u)` and adds, per sample, `X = W(u) c(u) L(u)`
//! over `K`: `L(u)` is the radiance contribution per unit area of the texel that `u` looks
//! up (`rho / pi * Phi_p / pi * G(x, n, x_p, n_p)`), `c(u)` the number of that texel's
//! own texels per unit area of the disc's plane (1 on a planar map and on a cube map's home
//! face, `1 / m^3` beyond a face edge; `gather::cube`) and `W(u)` the estimator's
//! weight times `K`. Then, exactly,
//!
//! ```text
//! E[X]   = sum_p L_p int_{D n T_p} W p c du
//! E[X^2] = sum_p L_p^2 int_{D n T_p} W^2 p c^2 du,      Var[X] = E[X^2] - E[X]^2
//! ```
//!
//! (`T_p`: the set of disc points that look up texel `p`), and a frame of `K` samples has
//! the mean `E[X]` and, for i.i.d. samples, the variance `Var[X] / K`. The pairs
//! (estimator, density) and their profiles, `r = |u - c|`:
//!
//! | estimator | density `p` | `W` | `W p` | `W^2 p` |
//! | --- | --- | --- | --- | --- |
//! | `unbiased` | `uniform-disc`: `1 / (pi R^2)` | `pi R^2` | 1 | `pi R^2` |
//! | `unbiased` | `polar`: `1 / (2 pi R r)` | `2 pi R r` | 1 | `2 pi R r` |
//! | `paper` | `uniform-disc` | `2 pi r^2` | `2 r^2 / R^2` | `4 pi r^4 / R^2` |
//! | `paper` | `polar` | `3 pi r^2` | `3 r / (2 R)` | `9 pi r^3 / (2 R)` |
//!
//! `paper`'s weight `pi R^2 xi1^2 / sum_j xi1_j^2` (`xi1 = r / R`) is taken at its
//! large-`K` limit `pi R^2 xi1^2 / (K E[xi1^2])`, `E[xi1^2] = 1/3` under the polar density
//! and `1/2` under the uniform one, so that a constant field is reproduced; normalising by
//! the pattern's own sum makes a ratio estimator, whose bias is of order `1 / K`
//! (docs/conformance.md). For `unbiased` the expectation is `Dr`, computed
//! with the same overlap weights and in the same order as the `exhaustive-disc` gather, so
//! that it is `Dr` to the bit ([`PixelMoments::expected`]).
//!
//! The integrals are radial moments of the texel's part of the disc: in closed form on a
//! planar map and a cube's home face (`radial::radial_moments`), by adaptive quadrature
//! beyond a face edge (`radial::radial_moments_with_density`).
//!
//! Several lights add: the expectation is the sum; the one-sample standard deviation is
//! bounded by the sum of the lights' (`(sum_l sigma_l)^2`, exact for one light and for
//! perfectly correlated patterns, conservative otherwise).

use std::f64::consts::PI;

use glam::{DVec3, Vec2, Vec3};
use rayon::prelude::*;

use crate::conform::input::{ConformInput, LightMap};
use crate::conform::radial::{self, MOMENTS};
use crate::gather::cube::CubeGather;
use crate::gather::disc::{self, InverseCube};
use crate::gather::vpl;
use crate::rsm::MapKind;
use crate::rsm::faces::FACES;

/// Which weights the sampled gather uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SampledEstimator {
    /// Each sample weighs the inverse of its density over `K`: the expectation is `Dr`.
    Unbiased,
    /// The paper's `xi1^2` weights (radially weighted expectation).
    Paper,
}

impl SampledEstimator {
    /// The name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            SampledEstimator::Unbiased => "unbiased",
            SampledEstimator::Paper => "paper",
        }
    }
}

/// The density of the sample points over the disc.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Density {
    /// Uniform over the disc's area, `p = 1 / (pi R^2)`.
    UniformDisc,
    /// The paper's polar pattern `r = R xi1`, `theta = 2 pi xi2`: `p = 1 / (2 pi R r)`.
    Polar,
}

impl Density {
    /// The name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Density::UniformDisc => "uniform-disc",
            Density::Polar => "polar",
        }
    }
}

/// The profiles of the table in the [module documentation](self): `(n, coefficient)` so
/// that `W p = coefficient * r^n` (first) and `W^2 p = coefficient * r^n` (second).
fn profiles(estimator: SampledEstimator, density: Density, r: f64) -> [(usize, f64); 2] {
    match (estimator, density) {
        (SampledEstimator::Unbiased, Density::UniformDisc) => [(0, 1.0), (0, PI * r * r)],
        (SampledEstimator::Unbiased, Density::Polar) => [(0, 1.0), (1, 2.0 * PI * r)],
        (SampledEstimator::Paper, Density::UniformDisc) => {
            [(2, 2.0 / (r * r)), (4, 4.0 * PI / (r * r))]
        }
        (SampledEstimator::Paper, Density::Polar) => [(1, 1.5 / r), (3, 4.5 * PI / r)],
    }
}

/// The moments of every pixel.
#[derive(Clone, Debug)]
pub struct PixelMoments {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Whether the pixel is tested (it sees a surface).
    pub covered: Vec<bool>,
    /// `E[X]` per channel, W/m^2/sr (f64).
    pub mean: Vec<[f64; 3]>,
    /// One sample's variance `Var[X]` per channel, (W/m^2/sr)^2.
    pub variance: Vec<[f64; 3]>,
    /// The expectation in the gather's own f32 arithmetic: for `unbiased`, `Dr` to the bit.
    pub expected: Vec<Vec3>,
    /// The largest value one sample can take, per channel: `W_max max_p L_p` (`c <= 1`),
    /// summed over the lights; a sample lies in `[0, bound]`.
    pub bound: Vec<[f64; 3]>,
}

/// The largest weight `W` of a sample (at `r = R`): `pi R^2`, `2 pi R^2`, `2 pi R^2`
/// (`paper`, uniform) or `3 pi R^2` (`paper`, polar).
pub fn max_weight(estimator: SampledEstimator, density: Density, r: f64) -> f64 {
    let area = PI * r * r;
    match (estimator, density) {
        (SampledEstimator::Unbiased, Density::UniformDisc) => area,
        (SampledEstimator::Unbiased, Density::Polar) => 2.0 * area,
        (SampledEstimator::Paper, Density::UniformDisc) => 2.0 * area,
        (SampledEstimator::Paper, Density::Polar) => 3.0 * area,
    }
}

/// One light's contribution to one pixel.
#[derive(Clone, Copy, Default)]
struct Sums {
    /// The `exhaustive-disc` irradiance sum, in its order (f64).
    dr: [f64; 3],
    /// `sum L int W p c` (radiance).
    first: [f64; 3],
    /// `sum L^2 int W^2 p c^2` (radiance squared).
    second: [f64; 3],
    /// `max_p L_p` (radiance per unit area).
    max: [f64; 3],
}

/// Computes the [`PixelMoments`] of `input` for `estimator` under `density`.
pub fn pixel_moments(
    input: &ConformInput,
    estimator: SampledEstimator,
    density: Density,
) -> PixelMoments {
    let rec = &input.receivers;
    let r = f64::from(input.radius_texels);
    let d = input.min_distance;
    let min_distance_sq = d * d;
    let cubes: Vec<Option<CubeGather>> = input
        .lights
        .iter()
        .map(|l| (l.frame.kind == MapKind::Cube).then(|| CubeGather::new(&l.frame)))
        .collect();
    let prof = profiles(estimator, density, r);
    let n = rec.position.len();
    let w_max = max_weight(estimator, density, r);
    // Per pixel: (mean, variance, expected, bound).
    type Pixel = ([f64; 3], [f64; 3], Vec3, [f64; 3]);
    let results: Vec<Pixel> = (0..n)
        .into_par_iter()
        .map(|k| {
            if !rec.covered[k] {
                return ([0.0; 3], [0.0; 3], Vec3::ZERO, [0.0; 3]);
            }
            let mut bound = [0.0; 3];
            let (x, nrm, albedo) = (rec.position[k], rec.normal[k], rec.albedo[k]);
            let mut mean = [0.0; 3];
            let mut sd = [0.0; 3];
            let mut expected = Vec3::ZERO;
            for (light, cube) in input.lights.iter().zip(&cubes) {
                let s = light_sums(
                    light,
                    cube.as_ref(),
                    x,
                    nrm,
                    albedo,
                    r,
                    min_distance_sq,
                    prof,
                );
                let e = Vec3::new(s.dr[0] as f32, s.dr[1] as f32, s.dr[2] as f32);
                let radiance = albedo * e * (1.0 / std::f32::consts::PI);
                for c in 0..3 {
                    mean[c] += s.first[c];
                    sd[c] += (s.second[c] - s.first[c] * s.first[c]).max(0.0).sqrt();
                    bound[c] += w_max * s.max[c];
                }
                expected += match estimator {
                    SampledEstimator::Unbiased => radiance,
                    SampledEstimator::Paper => {
                        Vec3::new(s.first[0] as f32, s.first[1] as f32, s.first[2] as f32)
                    }
                };
            }
            (mean, sd.map(|s| s * s), expected, bound)
        })
        .collect();
    PixelMoments {
        width: rec.width,
        height: rec.height,
        covered: rec.covered.clone(),
        mean: results.iter().map(|r| r.0).collect(),
        variance: results.iter().map(|r| r.1).collect(),
        expected: results.iter().map(|r| r.2).collect(),
        bound: results.iter().map(|r| r.3).collect(),
    }
}

#[allow(clippy::too_many_arguments)]
fn light_sums(
    light: &LightMap,
    cube: Option<&CubeGather>,
    x: Vec3,
    n: Vec3,
    albedo: Vec3,
    r: f64,
    min_distance_sq: f32,
    prof: [(usize, f64); 2],
) -> Sums {
    let mut s = Sums::default();
    let rho_over_pi = albedo.as_dvec3() / PI;
    // Adds texel `k` with exact overlap `a` (the `exhaustive-disc` weight); `moments`
    // gives `[j][n]`-moments of its part of the disc when it contributes.
    let mut add = |k: usize, a: f64, moments: &dyn Fn() -> [[f64; MOMENTS]; 3], beyond: bool| {
        let (x_p, n_p, f) = (light.position[k], light.normal[k], light.flux_over_pi[k]);
        let g = f64::from(vpl::geometry_term(x, n, x_p, n_p, min_distance_sq));
        let wg = a * g;
        s.dr[0] += wg * f64::from(f.x);
        s.dr[1] += wg * f64::from(f.y);
        s.dr[2] += wg * f64::from(f.z);
        if g == 0.0 || f == Vec3::ZERO {
            return;
        }
        let l = f.as_dvec3() * g * rho_over_pi;
        let [(n1, c1), (n2, c2)] = prof;
        let (w1, w2) = if n1 == 0 && n2 == 0 && !beyond {
            (a, c2 * a)
        } else {
            let m = moments();
            let j1 = usize::from(beyond);
            let j2 = 2 * usize::from(beyond);
            let first = if n1 == 0 { a } else { c1 * m[j1][n1] };
            (first, c2 * m[j2][n2])
        };
        for (c, lc) in l.to_array().into_iter().enumerate() {
            s.max[c] = s.max[c].max(lc.abs());
            s.first[c] += w1 * lc;
            s.second[c] += w2 * lc * lc;
        }
    };
    match cube {
        None => {
            let Some(st) = light.frame.project(x) else {
                return s;
            };
            let size = light.frame.size as i64;
            let centre = st * light.frame.size as f32;
            let (cx, cy) = (f64::from(centre.x), f64::from(centre.y));
            let i0 = ((cx - r).floor() as i64).max(0);
            let i1 = ((cx + r).ceil() as i64).min(size);
            let j0 = ((cy - r).floor() as i64).max(0);
            let j1 = ((cy + r).ceil() as i64).min(size);
            for j in j0..j1 {
                for i in i0..i1 {
                    let (x0, y0) = (i as f64, j as f64);
                    let a = disc::disc_rectangle_overlap(cx, cy, r, x0, x0 + 1.0, y0, y0 + 1.0);
                    if a <= 0.0 {
                        continue;
                    }
                    let sq = [
                        (x0, y0),
                        (x0 + 1.0, y0),
                        (x0 + 1.0, y0 + 1.0),
                        (x0, y0 + 1.0),
                    ];
                    let moments = || {
                        let m = radial::radial_moments(cx, cy, r, &sq);
                        [m, m, m]
                    };
                    add((j * size + i) as usize, a, &moments, false);
                }
            }
        }
        Some(cube) => {
            let Some((f, centre)) = cube.home(x) else {
                return s;
            };
            let size = light.frame.size as usize;
            for (k, a) in cube.disc_weights(f, centre, r) {
                let g = k / (size * size);
                let (cx, cy) = (f64::from(centre.x), f64::from(centre.y));
                if g == f {
                    let (i, j) = ((k % (size * size)) % size, (k % (size * size)) / size);
                    let (x0, y0) = (i as f64, j as f64);
                    let sq = [
                        (x0, y0),
                        (x0 + 1.0, y0),
                        (x0 + 1.0, y0 + 1.0),
                        (x0, y0 + 1.0),
                    ];
                    let moments = || {
                        let m = radial::radial_moments(cx, cy, r, &sq);
                        [m, m, m]
                    };
                    add(k, a, &moments, false);
                } else {
                    let moments = || {
                        let (poly, density) = neighbour_texel(f, k, size, centre, r);
                        radial::radial_moments_with_density(cx, cy, r, &poly, density)
                    };
                    add(k, a, &moments, true);
                }
            }
        }
    }
    s
}

/// Texel `k` (face-major) of a face neighbouring home face `f`, projected through the
/// light onto `f`'s plane (texels of `f`), and the density of its texels there, as
/// [`CubeGather::disc_weights`] does it.
fn neighbour_texel(
    f: usize,
    k: usize,
    size: usize,
    centre: Vec2,
    r: f64,
) -> (Vec<(f64, f64)>, InverseCube) {
    let nf = size as f64;
    let g = k / (size * size);
    let (i, j) = ((k % (size * size)) % size, (k % (size * size)) / size);
    let home = &FACES[f];
    let (a_f, s_f, t_f) = (home.axis.as_dvec3(), home.s.as_dvec3(), home.t.as_dvec3());
    let face = &FACES[g];
    let (a_g, s_g, t_g) = (face.axis.as_dvec3(), face.s.as_dvec3(), face.t.as_dvec3());
    let along_s = a_g.dot(s_f);
    let along_t = a_g.dot(t_f);
    let sign = if along_s.abs() > 0.5 {
        along_s.signum()
    } else {
        along_t.signum()
    };
    let density = InverseCube {
        along_y: along_s.abs() <= 0.5,
        a: sign * 2.0 / nf,
        b: -sign,
    };
    // The clip of the gather's weights: directions whose home-axis component is below
    // 1 / (rho + 2) project outside the disc.
    let to_unit = |v: f64| 2.0 * v / nf - 1.0;
    let (cx, cy) = (f64::from(centre.x), f64::from(centre.y));
    let rho = [to_unit(cx - r), to_unit(cx + r)]
        .iter()
        .flat_map(|&u| [to_unit(cy - r), to_unit(cy + r)].map(|v| (u * u + v * v).sqrt()))
        .fold(0.0f64, f64::max);
    let delta = 1.0 / (rho + 2.0);
    let corner = |a: usize, b: usize| -> DVec3 {
        a_g + s_g * (2.0 * a as f64 / nf - 1.0) + t_g * (2.0 * b as f64 / nf - 1.0)
    };
    let quad = [
        corner(i, j),
        corner(i + 1, j),
        corner(i + 1, j + 1),
        corner(i, j + 1),
    ];
    let mut clipped: Vec<DVec3> = Vec::with_capacity(5);
    for e in 0..4 {
        let (p, q) = (quad[e], quad[(e + 1) % 4]);
        let (dp, dq) = (p.dot(a_f) - delta, q.dot(a_f) - delta);
        if dp >= 0.0 {
            clipped.push(p);
        }
        if (dp >= 0.0) != (dq >= 0.0) {
            clipped.push(p + (q - p) * (dp / (dp - dq)));
        }
    }
    let poly = clipped
        .iter()
        .map(|d| {
            let m = d.dot(a_f);
            let (u, v) = (d.dot(s_f) / m, d.dot(t_f) / m);
            ((u + 1.0) * 0.5 * nf, (v + 1.0) * 0.5 * nf)
        })
        .collect();
    (poly, density)
}
