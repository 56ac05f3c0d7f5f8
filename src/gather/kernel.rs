//! The sampled estimators' inner loop, laid out for SIMD.
//!
//! The loop over samples runs in blocks of [`LANES`] samples; every lane does the same
//! arithmetic with no data-dependent branch (a sample outside the map gets weight zero and
//! reads texel 0), so the compiler turns each block into vector instructions with indexed
//! loads. The code is portable Rust: on x86-64 the same function is compiled twice, for
//! the baseline target and with AVX2 enabled, and the faster one is chosen at run time.
//! Rust never fuses multiplications and additions on its own, so both versions perform the
//! same IEEE operations in the same order and give bit-identical results.
//!
//! Summation order (documented for implementations that want to match to the bit): lane
//! `l` accumulates samples `l, l + 8, l + 16, ...`; the eight lane sums are then added in
//! the order `((l0 + l1) + (l2 + l3)) + ((l4 + l5) + (l6 + l7))`.

use glam::{Vec2, Vec3};

use crate::gather::vpl::COINCIDENT_DISTANCE;
use crate::gather::{RsmPlanes, SamplePattern};

/// Samples per block.
pub const LANES: usize = 8;

/// One texel's data interleaved in one 64-byte cache line: a sample's random read touches
/// one line instead of nine (one per plane).
#[repr(C, align(64))]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PackedTexel {
    /// `x_p`, metres.
    pub position: [f32; 3],
    /// `n_p`.
    pub normal: [f32; 3],
    /// `Phi_p / pi`, watts.
    pub flux_over_pi: [f32; 3],
    /// Unused.
    pub padding: [f32; 7],
}

/// f32 values per [`PackedTexel`].
const TEXEL_FLOATS: usize = 16;

/// The sample pattern padded to whole blocks (padding samples have weight zero).
#[derive(Clone, Debug)]
pub struct PackedPattern {
    /// Offsets along `s`, texels.
    pub ox: Vec<f32>,
    /// Offsets along `t`, texels.
    pub oy: Vec<f32>,
    /// Weights, texels.
    pub w: Vec<f32>,
}

impl PackedPattern {
    /// Packs `pattern`, padding with zero-weight samples to a multiple of [`LANES`].
    pub fn new(pattern: &SamplePattern) -> PackedPattern {
        let n = pattern.len().div_ceil(LANES) * LANES;
        let mut p = PackedPattern {
            ox: vec![0.0; n],
            oy: vec![0.0; n],
            w: vec![0.0; n],
        };
        for (k, (o, &w)) in pattern.offsets.iter().zip(&pattern.weights).enumerate() {
            p.ox[k] = o.x;
            p.oy[k] = o.y;
            p.w[k] = w;
        }
        p
    }
}

/// Which compiled version of the loop runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Isa {
    /// Portable Rust, whatever the compiler makes of it.
    Portable,
    /// x86-64 AVX2 intrinsics (eight lanes, hardware gathers).
    #[cfg(target_arch = "x86_64")]
    Avx2,
}

impl Isa {
    /// The fastest version this CPU supports.
    pub fn detect() -> Isa {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx2") {
                return Isa::Avx2;
            }
        }
        Isa::Portable
    }
}

/// `sum_k w_k Phi_k / pi * G(x, n, k)` over the pattern around `centre` (texels), with the
/// version `isa` of the loop (all versions give bit-identical results).
pub fn sampled(
    isa: Isa,
    planes: &RsmPlanes,
    pattern: &PackedPattern,
    x: Vec3,
    n: Vec3,
    centre: Vec2,
    min_distance_sq: f32,
) -> Vec3 {
    match isa {
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2 => {
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU supports AVX2 (checked just above), the only requirement
                // of this `#[target_feature(enable = "avx2")]` function.
                unsafe { avx2::sampled(planes, pattern, x, n, centre, min_distance_sq) }
            } else {
                sampled_body(planes, pattern, x, n, centre, min_distance_sq)
            }
        }
        Isa::Portable => sampled_body(planes, pattern, x, n, centre, min_distance_sq),
    }
}

/// The portable loop: the reference for the order of operations.
fn sampled_body(
    planes: &RsmPlanes,
    pattern: &PackedPattern,
    x: Vec3,
    n: Vec3,
    centre: Vec2,
    min_distance_sq: f32,
) -> Vec3 {
    let size = planes.size;
    let texels = (size as usize) * (size as usize);
    if texels == 0 {
        return Vec3::ZERO;
    }
    let last = texels - 1;
    let Some(packed) = planes.packed.get(..texels) else {
        return Vec3::ZERO;
    };
    let side = size as f32;
    let coincident = COINCIDENT_DISTANCE * COINCIDENT_DISTANCE;
    let mut acc_r = [0f32; LANES];
    let mut acc_g = [0f32; LANES];
    let mut acc_b = [0f32; LANES];
    for ((ox, oy), w) in pattern
        .ox
        .chunks_exact(LANES)
        .zip(pattern.oy.chunks_exact(LANES))
        .zip(pattern.w.chunks_exact(LANES))
    {
        let mut index = [0usize; LANES];
        let mut weight = [0f32; LANES];
        for l in 0..LANES {
            let s = centre.x + ox[l];
            let t = centre.y + oy[l];
            let inside = s >= 0.0 && t >= 0.0 && s < side && t < side;
            // For non-negative values `as` truncates, which is `floor`; outside the map the
            // coordinates are replaced by 0 first, so the index arithmetic cannot overflow.
            let (si, ti) = if inside {
                (s as usize, t as usize)
            } else {
                (0, 0)
            };
            let k = ti * (size as usize) + si;
            index[l] = k.min(last);
            weight[l] = if inside { w[l] } else { 0.0 };
        }
        for l in 0..LANES {
            let t = &packed[index[l]];
            let [px, py, pz] = t.position;
            let [nx, ny, nz] = t.normal;
            let [fr, fg, fb] = t.flux_over_pi;
            let dx = x.x - px;
            let dy = x.y - py;
            let dz = x.z - pz;
            let d2 = dx * dx + dy * dy + dz * dz;
            let c_p = (nx * dx + ny * dy + nz * dz).max(0.0);
            let c_x = (-(n.x * dx + n.y * dy + n.z * dz)).max(0.0);
            let den = d2.max(min_distance_sq);
            let g = c_p * c_x / (den * den);
            let g = if d2 > coincident { g } else { 0.0 };
            let wg = weight[l] * g;
            acc_r[l] += fr * wg;
            acc_g[l] += fg * wg;
            acc_b[l] += fb * wg;
        }
    }
    let reduce =
        |a: [f32; LANES]| ((a[0] + a[1]) + (a[2] + a[3])) + ((a[4] + a[5]) + (a[6] + a[7]));
    Vec3::new(reduce(acc_r), reduce(acc_g), reduce(acc_b))
}

/// The covered texels of a map, compacted and padded to whole blocks, for the exhaustive
/// sum (contiguous loads, no gathers). Padding texels have zero normal and flux.
#[derive(Clone, Debug)]
pub struct CompactTexels {
    /// Positions: x, y, z planes.
    pub position: [Vec<f32>; 3],
    /// Normals: x, y, z planes.
    pub normal: [Vec<f32>; 3],
    /// Flux over pi: r, g, b planes.
    pub flux_over_pi: [Vec<f32>; 3],
}

impl CompactTexels {
    /// The covered texels of `planes`, in ascending texel order.
    pub fn new(planes: &RsmPlanes) -> CompactTexels {
        let n = planes.covered.len().div_ceil(LANES) * LANES;
        let pick = |plane: &[f32]| {
            let mut v: Vec<f32> = planes.covered.iter().map(|&k| plane[k as usize]).collect();
            v.resize(n, 0.0);
            v
        };
        let three = |p: &[Vec<f32>; 3]| [pick(&p[0]), pick(&p[1]), pick(&p[2])];
        CompactTexels {
            position: three(&planes.position),
            normal: three(&planes.normal),
            flux_over_pi: three(&planes.flux_over_pi),
        }
    }
}

/// Texels summed in f32 lanes before the partial sums are added into f64.
pub const EXHAUSTIVE_BLOCK: usize = 1024;

/// `sum_p Phi_p / pi * G(x, n, p)` over every texel of `texels`. Each lane accumulates in
/// f32 within blocks of [`EXHAUSTIVE_BLOCK`] texels; the block sums are added in f64 in
/// texel order.
pub fn exhaustive(
    isa: Isa,
    texels: &CompactTexels,
    x: Vec3,
    n: Vec3,
    min_distance_sq: f32,
) -> Vec3 {
    match isa {
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2 => {
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU supports AVX2 (checked just above).
                unsafe { exhaustive_avx2(texels, x, n, min_distance_sq) }
            } else {
                exhaustive_body(texels, x, n, min_distance_sq)
            }
        }
        Isa::Portable => exhaustive_body(texels, x, n, min_distance_sq),
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn exhaustive_avx2(texels: &CompactTexels, x: Vec3, n: Vec3, min_distance_sq: f32) -> Vec3 {
    exhaustive_body(texels, x, n, min_distance_sq)
}

#[inline(always)]
fn exhaustive_body(texels: &CompactTexels, x: Vec3, n: Vec3, min_distance_sq: f32) -> Vec3 {
    let len = texels.position[0].len();
    let [px, py, pz] = texels.position.each_ref().map(|v| &v[..len]);
    let [nx, ny, nz] = texels.normal.each_ref().map(|v| &v[..len]);
    let [fr, fg, fb] = texels.flux_over_pi.each_ref().map(|v| &v[..len]);
    let coincident = COINCIDENT_DISTANCE * COINCIDENT_DISTANCE;
    let mut total = [0f64; 3];
    let mut start = 0;
    while start < len {
        let end = (start + EXHAUSTIVE_BLOCK).min(len);
        let mut acc_r = [0f32; LANES];
        let mut acc_g = [0f32; LANES];
        let mut acc_b = [0f32; LANES];
        let mut b = start;
        while b + LANES <= end {
            for l in 0..LANES {
                let k = b + l;
                let dx = x.x - px[k];
                let dy = x.y - py[k];
                let dz = x.z - pz[k];
                let d2 = dx * dx + dy * dy + dz * dz;
                let c_p = (nx[k] * dx + ny[k] * dy + nz[k] * dz).max(0.0);
                let c_x = (-(n.x * dx + n.y * dy + n.z * dz)).max(0.0);
                let den = d2.max(min_distance_sq);
                let g = c_p * c_x / (den * den);
                let g = if d2 > coincident { g } else { 0.0 };
                acc_r[l] += fr[k] * g;
                acc_g[l] += fg[k] * g;
                acc_b[l] += fb[k] * g;
            }
            b += LANES;
        }
        for (t, acc) in total.iter_mut().zip([acc_r, acc_g, acc_b]) {
            for a in acc {
                *t += f64::from(a);
            }
        }
        start = end;
    }
    Vec3::new(total[0] as f32, total[1] as f32, total[2] as f32)
}

#[cfg(target_arch = "x86_64")]
mod avx2 {
    //! The same loop with AVX2 intrinsics: one lane per sample, the same IEEE operations
    //! in the same order as [`super::sampled_body`].

    use std::arch::x86_64::*;

    use glam::{Vec2, Vec3};

    use super::{LANES, PackedPattern, TEXEL_FLOATS};
    use crate::gather::RsmPlanes;
    use crate::gather::vpl::COINCIDENT_DISTANCE;

    /// See [`super::sampled`].
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[target_feature(enable = "avx2")]
    pub unsafe fn sampled(
        planes: &RsmPlanes,
        pattern: &PackedPattern,
        x: Vec3,
        n: Vec3,
        centre: Vec2,
        min_distance_sq: f32,
    ) -> Vec3 {
        let size = planes.size;
        let texels = (size as usize) * (size as usize);
        if texels == 0 || texels > (i32::MAX as usize) / TEXEL_FLOATS {
            return super::sampled_body(planes, pattern, x, n, centre, min_distance_sq);
        }
        if planes.packed.len() < texels
            || pattern.oy.len() != pattern.ox.len()
            || pattern.w.len() != pattern.ox.len()
        {
            return super::sampled_body(planes, pattern, x, n, centre, min_distance_sq);
        }
        let blocks = pattern.ox.len() / LANES;
        let side = _mm256_set1_ps(size as f32);
        let size_i = _mm256_set1_epi32(size as i32);
        let zero = _mm256_setzero_ps();
        let sign = _mm256_set1_ps(-0.0);
        let coincident = _mm256_set1_ps(COINCIDENT_DISTANCE * COINCIDENT_DISTANCE);
        let min_d2 = _mm256_set1_ps(min_distance_sq);
        let (cx, cy) = (_mm256_set1_ps(centre.x), _mm256_set1_ps(centre.y));
        let (xx, xy, xz) = (
            _mm256_set1_ps(x.x),
            _mm256_set1_ps(x.y),
            _mm256_set1_ps(x.z),
        );
        let (nnx, nny, nnz) = (
            _mm256_set1_ps(n.x),
            _mm256_set1_ps(n.y),
            _mm256_set1_ps(n.z),
        );
        let mut acc_r = zero;
        let mut acc_g = zero;
        let mut acc_b = zero;
        for b in 0..blocks {
            let o = b * LANES;
            // SAFETY: `o + LANES <= len` for the three pattern planes (checked above);
            // unaligned loads have no alignment requirement.
            let (ox, oy, w) = unsafe {
                (
                    _mm256_loadu_ps(pattern.ox.as_ptr().add(o)),
                    _mm256_loadu_ps(pattern.oy.as_ptr().add(o)),
                    _mm256_loadu_ps(pattern.w.as_ptr().add(o)),
                )
            };
            let s = _mm256_add_ps(cx, ox);
            let t = _mm256_add_ps(cy, oy);
            let inside = _mm256_and_ps(
                _mm256_and_ps(
                    _mm256_cmp_ps::<_CMP_GE_OQ>(s, zero),
                    _mm256_cmp_ps::<_CMP_GE_OQ>(t, zero),
                ),
                _mm256_and_ps(
                    _mm256_cmp_ps::<_CMP_LT_OQ>(s, side),
                    _mm256_cmp_ps::<_CMP_LT_OQ>(t, side),
                ),
            );
            let k = _mm256_add_epi32(
                _mm256_mullo_epi32(_mm256_cvttps_epi32(t), size_i),
                _mm256_cvttps_epi32(s),
            );
            let k = _mm256_and_si256(k, _mm256_castps_si256(inside));
            let weight = _mm256_and_ps(w, inside);
            // Float offsets of the texels: k * 16 (texels <= 2^26, so no overflow).
            let f = _mm256_slli_epi32::<4>(k);
            let base = planes.packed.as_ptr().cast::<f32>();
            // SAFETY: every lane of `k` is 0 or `floor(t) * size + floor(s)` with
            // `0 <= s, t < size`, so `0 <= k < texels <= packed.len()`, and every read is
            // of float `c < 9` of texel `k`, inside the allocation.
            let [px, py, pz, nx, ny, nz, fr, fg, fb] = std::array::from_fn::<_, 9, _>(|c| unsafe {
                _mm256_i32gather_ps::<4>(base.add(c), f)
            });
            let dx = _mm256_sub_ps(xx, px);
            let dy = _mm256_sub_ps(xy, py);
            let dz = _mm256_sub_ps(xz, pz);
            let d2 = _mm256_add_ps(
                _mm256_add_ps(_mm256_mul_ps(dx, dx), _mm256_mul_ps(dy, dy)),
                _mm256_mul_ps(dz, dz),
            );
            let dot_p = _mm256_add_ps(
                _mm256_add_ps(_mm256_mul_ps(nx, dx), _mm256_mul_ps(ny, dy)),
                _mm256_mul_ps(nz, dz),
            );
            let dot_x = _mm256_add_ps(
                _mm256_add_ps(_mm256_mul_ps(nnx, dx), _mm256_mul_ps(nny, dy)),
                _mm256_mul_ps(nnz, dz),
            );
            let c_p = _mm256_max_ps(dot_p, zero);
            let c_x = _mm256_max_ps(_mm256_xor_ps(dot_x, sign), zero);
            let den = _mm256_max_ps(d2, min_d2);
            let g = _mm256_div_ps(_mm256_mul_ps(c_p, c_x), _mm256_mul_ps(den, den));
            let g = _mm256_and_ps(g, _mm256_cmp_ps::<_CMP_GT_OQ>(d2, coincident));
            let wg = _mm256_mul_ps(weight, g);
            acc_r = _mm256_add_ps(acc_r, _mm256_mul_ps(fr, wg));
            acc_g = _mm256_add_ps(acc_g, _mm256_mul_ps(fg, wg));
            acc_b = _mm256_add_ps(acc_b, _mm256_mul_ps(fb, wg));
        }
        let lanes = |v: __m256| {
            let mut a = [0f32; LANES];
            // SAFETY: `a` holds exactly eight f32.
            unsafe { _mm256_storeu_ps(a.as_mut_ptr(), v) };
            ((a[0] + a[1]) + (a[2] + a[3])) + ((a[4] + a[5]) + (a[6] + a[7]))
        };
        Vec3::new(lanes(acc_r), lanes(acc_g), lanes(acc_b))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gather::RsmPlanes;
    use crate::random::uniform_f32;
    use crate::settings::Estimator;

    /// A map of random texels (some empty), and random receivers around and outside it.
    fn random_planes(size: u32) -> RsmPlanes {
        let n = (size * size) as usize;
        let r = |s: u64, k: usize| uniform_f32(99, s, k as u64) * 2.0 - 1.0;
        let plane = |s: u64, scale: f32| (0..n).map(|k| r(s, k) * scale).collect::<Vec<_>>();
        let mut p = RsmPlanes {
            size,
            position: [plane(0, 1.0), plane(1, 1.0), plane(2, 1.0)],
            normal: [plane(3, 1.0), plane(4, 1.0), plane(5, 1.0)],
            flux_over_pi: [plane(6, 1e-3), plane(7, 1e-3), plane(8, 1e-3)],
            covered: (0..n as u32).collect(),
            packed: Vec::new(),
        };
        for k in (0..n).step_by(7) {
            for c in 0..3 {
                p.position[c][k] = 0.0;
                p.normal[c][k] = 0.0;
                p.flux_over_pi[c][k] = 0.0;
            }
        }
        p.pack();
        p
    }

    #[test]
    fn every_version_of_the_loop_gives_the_same_bits() {
        let planes = random_planes(64);
        for (samples, estimator) in [(400, Estimator::Unbiased), (37, Estimator::Paper)] {
            let pattern = SamplePattern::new(samples, 0.3, 64, estimator, 5);
            let packed = PackedPattern::new(&pattern);
            for k in 0..300u64 {
                let x = Vec3::new(
                    uniform_f32(1, 0, k) * 2.0 - 1.0,
                    uniform_f32(1, 1, k) * 2.0 - 1.0,
                    uniform_f32(1, 2, k) * 2.0 - 1.0,
                );
                let n = Vec3::new(uniform_f32(1, 3, k) - 0.5, 0.3, uniform_f32(1, 4, k) - 0.5)
                    .normalize();
                let centre = Vec2::new(
                    uniform_f32(1, 5, k) * 100.0 - 18.0,
                    uniform_f32(1, 6, k) * 100.0 - 18.0,
                );
                // Far outside the map (a receiver whose projection has a tiny w): every
                // sample is outside, and the index arithmetic must not overflow.
                let centre = match k {
                    0 => Vec2::new(f32::INFINITY, 3.0),
                    1 => Vec2::new(5.0, 1e30),
                    2 => Vec2::new(-1e30, f32::MAX),
                    _ => centre,
                };
                let guard = if k % 2 == 0 { 0.0 } else { 0.01 };
                if samples == 400 {
                    let compact = CompactTexels::new(&planes);
                    let a = exhaustive(Isa::Portable, &compact, x, n, guard);
                    let b = exhaustive(Isa::detect(), &compact, x, n, guard);
                    assert_eq!(
                        a.to_array().map(f32::to_bits),
                        b.to_array().map(f32::to_bits)
                    );
                    // The brute-force twin: every texel in f64, in texel order.
                    let mut twin = [0f64; 3];
                    for k in 0..planes.covered.len() {
                        let xp = Vec3::new(
                            planes.position[0][k],
                            planes.position[1][k],
                            planes.position[2][k],
                        );
                        let np = Vec3::new(
                            planes.normal[0][k],
                            planes.normal[1][k],
                            planes.normal[2][k],
                        );
                        let g = f64::from(crate::gather::vpl::geometry_term(x, n, xp, np, guard));
                        for (c, t) in twin.iter_mut().enumerate() {
                            *t += g * f64::from(planes.flux_over_pi[c][k]);
                        }
                    }
                    for c in 0..3 {
                        // f32 partial sums of 1024 terms: relative error below 1024 * 2^-24
                        // of the sum of magnitudes (all terms are non-negative here).
                        assert!(
                            (f64::from(a[c]) - twin[c]).abs()
                                <= 1024.0 * 6e-8 * twin[c].abs() + 1e-30
                        );
                    }
                }
                let a = sampled(Isa::Portable, &planes, &packed, x, n, centre, guard);
                let b = sampled(Isa::detect(), &planes, &packed, x, n, centre, guard);
                assert_eq!(
                    a.to_array().map(f32::to_bits),
                    b.to_array().map(f32::to_bits)
                );
                assert!(a.is_finite());
            }
        }
    }
}
