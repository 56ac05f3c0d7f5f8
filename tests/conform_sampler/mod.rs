//! A small, independent sampled gather for the conformance tests: the candidates that
//! `rsm conform` judges, with their own patterns (i.i.d. per pixel, Hammersley with a
//! per-pixel Cranley–Patterson rotation, one pattern shared by all pixels) and planted
//! bugs. It reads only a [`ConformInput`] (what an export holds) and is written from the
//! conventions in docs/validation.md, not from the reference's gather.

#![allow(dead_code)]

use std::f32::consts::PI;

use glam::Vec3;
use rsm_reference::conform::ConformInput;
use rsm_reference::image::Image;
use rsm_reference::rsm::MapKind;
use rsm_reference::testing::{hash3, plane_direction, project, texel_of_direction, uniform_f64};

/// Where the sample points come from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Pattern {
    /// Independent uniform random numbers per pixel and sample.
    Iid,
    /// The Hammersley set `(k / K, radical_inverse_2(k))` rotated per pixel (toroidally) by
    /// a random offset.
    HammersleyRotated,
    /// One set of i.i.d. random numbers for every pixel.
    Shared,
}

/// How the random numbers become a point of the disc.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Warp {
    /// `r = R sqrt(xi1)`: uniform over the area; weight `pi R^2`.
    UniformDisc,
    /// `r = R xi1`: the polar pattern; weight `2 pi R r`.
    Polar,
}

/// A planted bug.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Bug {
    /// None.
    None,
    /// The texel's Lambertian `1/pi` left out.
    MissingInvPi,
    /// The weight lacks the disc's area: `1` instead of `pi R^2` (uniform) or `2 r / R`
    /// instead of `2 pi R r` (polar).
    MissingDiscArea,
    /// The paper's `3 pi r^2` weight (`xi1^2`) used with the polar pattern while claiming
    /// `unbiased`.
    PaperWeights,
    /// The receiver's cosine `n . (x_p - x)` not clamped at zero.
    UnclampedReceiverCosine,
    /// The output clamped to `[0, 1]`.
    ClampedOutput,
    /// The sample's texel read half a texel off (`floor(s N + o + 0.5)`).
    HalfTexel,
    /// The flux stored as IEEE half floats.
    FluxF16,
    /// The result scaled by this factor.
    Scale(f32),
}

/// One candidate frame: `samples` samples per pixel, frame seed `seed`.
pub fn frame(
    input: &ConformInput,
    pattern: Pattern,
    warp: Warp,
    samples: u32,
    seed: u64,
    bug: Bug,
) -> Image {
    use rayon::prelude::*;
    let rec = &input.receivers;
    let r = input.radius_texels;
    let d2min = input.min_distance * input.min_distance;
    let k = samples as usize;
    let shared: Vec<(f32, f32)> = (0..k as u64)
        .map(|j| {
            (
                uniform_f64(seed, 0, 2 * j) as f32,
                uniform_f64(seed, 0, 2 * j + 1) as f32,
            )
        })
        .collect();
    let pixels: Vec<Vec3> = (0..rec.position.len())
        .into_par_iter()
        .map(|p| {
            if !rec.covered[p] {
                return Vec3::ZERO;
            }
            let (x, n, albedo) = (rec.position[p], rec.normal[p], rec.albedo[p]);
            let stream = p as u64 + 1;
            let rot = (
                uniform_f64(seed, stream, u64::MAX) as f32,
                uniform_f64(seed, stream, u64::MAX - 1) as f32,
            );
            let mut total = Vec3::ZERO;
            for light in &input.lights {
                let size = light.frame.size;
                let side = size as f32;
                // The home plane and the centre (texels).
                let (face, centre) = if light.frame.kind == MapKind::Cube {
                    match project(&light.frame, x) {
                        Some((f, st)) => (Some(f), st * side),
                        None => continue,
                    }
                } else {
                    match light.frame.project(x) {
                        Some(st) => (None, st * side),
                        None => continue,
                    }
                };
                let mut sum = Vec3::ZERO;
                for j in 0..k {
                    let (xi1, xi2) = match pattern {
                        Pattern::Iid => {
                            // Two 24-bit uniforms from one 64-bit hash.
                            let h = hash3(seed, stream, j as u64);
                            let scale = 1.0 / (1u32 << 24) as f32;
                            (
                                ((h >> 40) as f32) * scale,
                                (((h >> 8) & 0xFF_FFFF) as f32) * scale,
                            )
                        }
                        Pattern::HammersleyRotated => {
                            let a = (j as f32 + 0.5) / k as f32;
                            let b = (j as u32).reverse_bits() as f32 * (1.0 / 4_294_967_296.0);
                            ((a + rot.0).fract(), (b + rot.1).fract())
                        }
                        Pattern::Shared => shared.get(j).copied().unwrap_or_default(),
                    };
                    let (radius, mut w) = match warp {
                        Warp::UniformDisc => {
                            let rr = r * xi1.sqrt();
                            (
                                rr,
                                if bug == Bug::MissingDiscArea {
                                    1.0
                                } else {
                                    PI * r * r
                                },
                            )
                        }
                        Warp::Polar => {
                            let rr = r * xi1;
                            let w = match bug {
                                Bug::MissingDiscArea => 2.0 * rr / r,
                                Bug::PaperWeights => 3.0 * PI * rr * rr,
                                _ => 2.0 * PI * r * rr,
                            };
                            (rr, w)
                        }
                    };
                    let angle = 2.0 * PI * xi2;
                    let mut s = centre.x + radius * angle.sin();
                    let mut t = centre.y + radius * angle.cos();
                    if bug == Bug::HalfTexel {
                        s += 0.5;
                        t += 0.5;
                    }
                    let index = match face {
                        None => {
                            if !(s >= 0.0 && t >= 0.0 && s < side && t < side) {
                                continue;
                            }
                            (t as usize) * size as usize + s as usize
                        }
                        Some(f) => {
                            if s >= 0.0 && t >= 0.0 && s < side && t < side {
                                f * (size * size) as usize
                                    + (t as usize) * size as usize
                                    + s as usize
                            } else {
                                let (u, v) = (2.0 * s / side - 1.0, 2.0 * t / side - 1.0);
                                let Some(i) = texel_of_direction(plane_direction(f, u, v), size)
                                else {
                                    continue;
                                };
                                let m = u.abs().max(v.abs());
                                w /= m * m * m;
                                i
                            }
                        }
                    };
                    let (xp, np) = (light.position[index], light.normal[index]);
                    let mut flux = light.flux_over_pi[index] * PI;
                    if bug == Bug::FluxF16 {
                        flux = Vec3::new(to_f16(flux.x), to_f16(flux.y), to_f16(flux.z));
                    }
                    let dv = x - xp;
                    let dd = dv.length_squared();
                    if dd <= 1e-12 {
                        continue;
                    }
                    let cp = np.dot(dv).max(0.0);
                    let cx = if bug == Bug::UnclampedReceiverCosine {
                        -n.dot(dv)
                    } else {
                        (-n.dot(dv)).max(0.0)
                    };
                    let den = dd.max(d2min);
                    let g = cp * cx / (den * den);
                    let inv_pi = if bug == Bug::MissingInvPi {
                        1.0
                    } else {
                        1.0 / PI
                    };
                    sum += flux * (inv_pi * g * w);
                }
                total += albedo * (1.0 / PI) * sum / k as f32;
            }
            match bug {
                Bug::ClampedOutput => total.clamp(Vec3::ZERO, Vec3::ONE),
                Bug::Scale(f) => total * f,
                _ => total,
            }
        })
        .collect();
    Image {
        width: rec.width,
        height: rec.height,
        pixels,
    }
}

/// `x` rounded to the nearest IEEE binary16 value (subnormals included), back in f32.
pub fn to_f16(x: f32) -> f32 {
    if !x.is_finite() || x == 0.0 {
        return x;
    }
    let a = x.abs();
    // The spacing of binary16 values around `a`: 2^(e - 10) for normals, 2^-24 below 2^-14.
    let e = a.log2().floor().max(-14.0);
    let step = (e - 10.0).exp2();
    let q = (a / step).round_ties_even() * step;
    if q > 65504.0 {
        f32::INFINITY.copysign(x)
    } else {
        q.copysign(x)
    }
}
