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

/// Which compiled version of the loop runs. All versions perform the same IEEE operations
/// in the same order and give bit-identical results; they differ in how a block of samples
/// reads its texels and in the vector width.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Isa {
    /// Portable Rust, whatever the compiler makes of it.
    Portable,
    /// x86-64 AVX2, eight lanes, nine hardware gathers (`vgatherdps`) per eight samples
    /// (one per float of a texel). Fast where gathers are (recent Intel cores), slow on AMD
    /// Zen 2 and Zen 3, whose gathers are microcoded.
    #[cfg(target_arch = "x86_64")]
    Avx2Gather,
    /// x86-64 AVX2, eight lanes; each sample's `PackedTexel` line is read with three
    /// 16-byte loads and the eight lines are transposed in registers (no gathers).
    #[cfg(target_arch = "x86_64")]
    Avx2Transposed,
    /// x86-64 AVX-512F, sixteen lanes, the transposed loads of [`Isa::Avx2Transposed`] four
    /// texels per register; the sixteen lanes' terms are added into the eight accumulators
    /// as two halves, in sample order, so the sums are those of the eight-lane loop.
    #[cfg(target_arch = "x86_64")]
    Avx512,
}

impl Isa {
    /// Every version, fastest-first on the machines measured (see [`Isa::detect`]).
    #[cfg(target_arch = "x86_64")]
    pub const ALL: [Isa; 4] = [
        Isa::Avx512,
        Isa::Avx2Transposed,
        Isa::Avx2Gather,
        Isa::Portable,
    ];
    /// Every version.
    #[cfg(not(target_arch = "x86_64"))]
    pub const ALL: [Isa; 1] = [Isa::Portable];

    /// The fastest version this CPU supports, by this rule: AVX-512F present: [`Isa::Avx512`];
    /// else AVX2: [`Isa::Avx2Transposed`] (on every CPU, Intel or AMD: it measured faster
    /// than the hardware gathers on an Intel Ice Lake server and removes the gathers that
    /// are slow on AMD Zen 2/3); else [`Isa::Portable`]. `cargo bench --bench gather --
    /// kernel` times every version the CPU supports, to re-check the rule on another
    /// machine, and [`crate::gather::Gatherer::with_isa`] forces one.
    pub fn detect() -> Isa {
        Isa::ALL
            .into_iter()
            .find(|isa| isa.supported())
            .unwrap_or(Isa::Portable)
    }

    /// Whether this CPU can run the version.
    pub fn supported(self) -> bool {
        match self {
            Isa::Portable => true,
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2Gather | Isa::Avx2Transposed => std::arch::is_x86_feature_detected!("avx2"),
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 => {
                std::arch::is_x86_feature_detected!("avx512f")
                    && std::arch::is_x86_feature_detected!("avx2")
            }
        }
    }

    /// A short name: `portable`, `avx2-gather`, `avx2-transposed`, `avx512`.
    pub fn name(self) -> &'static str {
        match self {
            Isa::Portable => "portable",
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2Gather => "avx2-gather",
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2Transposed => "avx2-transposed",
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 => "avx512",
        }
    }
}

/// `sum_k w_k Phi_k / pi * G(x, n, k)` over the pattern around `centre` (texels), with the
/// version `isa` of the loop (all versions give bit-identical results; a version the CPU
/// does not support runs the portable loop).
pub fn sampled(
    isa: Isa,
    planes: &RsmPlanes,
    pattern: &PackedPattern,
    x: Vec3,
    n: Vec3,
    centre: Vec2,
    min_distance_sq: f32,
) -> Vec3 {
    #[cfg(target_arch = "x86_64")]
    if isa != Isa::Portable && isa.supported() {
        // SAFETY: the CPU supports the features each function enables (checked just
        // above by `supported`), their only requirement.
        return unsafe {
            match isa {
                Isa::Avx2Gather => {
                    avx2::sampled::<false>(planes, pattern, x, n, centre, min_distance_sq)
                }
                Isa::Avx2Transposed => {
                    avx2::sampled::<true>(planes, pattern, x, n, centre, min_distance_sq)
                }
                _ => avx512::sampled(planes, pattern, x, n, centre, min_distance_sq),
            }
        };
    }
    let _ = isa;
    sampled_body(planes, pattern, x, n, centre, min_distance_sq)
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

/// Receivers summed together by [`exhaustive_many`]: each block of
/// [`EXHAUSTIVE_BLOCK`] texels (36 KiB of planes) is read once from memory and then from
/// L1/L2 by this many receivers.
pub const RECEIVER_TILE: usize = 64;

/// `sum_p Phi_p / pi * G(x, n, p)` over every texel of `texels`. Each lane accumulates in
/// f32 within blocks of [`EXHAUSTIVE_BLOCK`] texels; the block sums are added in f64 in
/// texel order. The same bits as one receiver's entry of [`exhaustive_many`].
pub fn exhaustive(
    isa: Isa,
    texels: &CompactTexels,
    x: Vec3,
    n: Vec3,
    min_distance_sq: f32,
) -> Vec3 {
    let mut out = [Vec3::ZERO];
    exhaustive_many(isa, texels, &[(x, n)], min_distance_sq, &mut out);
    out[0]
}

/// [`exhaustive`] for each receiver `(x, n)` of `receivers`, into `out` (the same length;
/// extra entries of either are ignored). The loop is cache-blocked: receivers in tiles of
/// [`RECEIVER_TILE`], texels in blocks of [`EXHAUSTIVE_BLOCK`]; every receiver's sum runs
/// in the order [`exhaustive`] documents, so the results are bit-identical to one call
/// per receiver, for every `isa`.
pub fn exhaustive_many(
    isa: Isa,
    texels: &CompactTexels,
    receivers: &[(Vec3, Vec3)],
    min_distance_sq: f32,
    out: &mut [Vec3],
) {
    #[cfg(target_arch = "x86_64")]
    if isa != Isa::Portable && isa.supported() {
        // SAFETY: the CPU supports the features each function enables (checked just
        // above by `supported`; AVX-512F implies AVX2).
        unsafe {
            if isa == Isa::Avx512 {
                avx512::exhaustive_many(texels, receivers, min_distance_sq, out);
            } else {
                avx2::exhaustive_many(texels, receivers, min_distance_sq, out);
            }
        }
        return;
    }
    let _ = isa;
    exhaustive_tiles(texels, receivers, out, |start, end, x, n| {
        exhaustive_block_portable(texels, start, end, x, n, min_distance_sq)
    });
}

/// The cache-blocked loop around `block(start, end, x, n)`, which returns the eight lane
/// sums (r, g, b) of texels `start..end` for receiver `(x, n)`.
#[inline(always)]
fn exhaustive_tiles(
    texels: &CompactTexels,
    receivers: &[(Vec3, Vec3)],
    out: &mut [Vec3],
    mut block: impl FnMut(usize, usize, Vec3, Vec3) -> [[f32; LANES]; 3],
) {
    let len = texels.position[0].len();
    for (tile, out_tile) in receivers
        .chunks(RECEIVER_TILE)
        .zip(out.chunks_mut(RECEIVER_TILE))
    {
        let mut totals = [[0f64; 3]; RECEIVER_TILE];
        let mut start = 0;
        while start < len {
            let end = (start + EXHAUSTIVE_BLOCK).min(len);
            for (&(x, n), total) in tile.iter().zip(totals.iter_mut()) {
                let acc = block(start, end, x, n);
                for (t, acc) in total.iter_mut().zip(acc) {
                    for a in acc {
                        *t += f64::from(a);
                    }
                }
            }
            start = end;
        }
        for (o, t) in out_tile.iter_mut().zip(&totals) {
            *o = Vec3::new(t[0] as f32, t[1] as f32, t[2] as f32);
        }
    }
}

/// The lane sums of texels `start..end` (whole blocks of [`LANES`]): lane `l` adds texels
/// `start + l, start + l + 8, ...`.
#[inline(always)]
fn exhaustive_block_portable(
    texels: &CompactTexels,
    start: usize,
    end: usize,
    x: Vec3,
    n: Vec3,
    min_distance_sq: f32,
) -> [[f32; LANES]; 3] {
    let len = texels.position[0].len();
    let [px, py, pz] = texels.position.each_ref().map(|v| &v[..len]);
    let [nx, ny, nz] = texels.normal.each_ref().map(|v| &v[..len]);
    let [fr, fg, fb] = texels.flux_over_pi.each_ref().map(|v| &v[..len]);
    let coincident = COINCIDENT_DISTANCE * COINCIDENT_DISTANCE;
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
    [acc_r, acc_g, acc_b]
}

/// The geometric factor [`crate::gather::vpl::geometry_term`] of the texels
/// `k0 .. k0 + out.len()` of `planes` (one contiguous run, e.g. part of a map row) seen
/// from `(x, n)`, into `out`: the same operations per texel, vectorised over the run
/// (AVX-512 for [`Isa::Avx512`], else AVX2 where `isa` is not [`Isa::Portable`]), so
/// bit-identical to one call per texel.
/// Texels past the end of the planes get 0.
pub fn geometry_run(
    isa: Isa,
    planes: &RsmPlanes,
    k0: usize,
    x: Vec3,
    n: Vec3,
    min_distance_sq: f32,
    out: &mut [f32],
) {
    #[cfg(target_arch = "x86_64")]
    if isa == Isa::Avx512 && isa.supported() {
        // SAFETY: the CPU supports AVX-512F and AVX2 (checked just above).
        unsafe { geometry_run_avx512(planes, k0, x, n, min_distance_sq, out) };
        return;
    }
    #[cfg(target_arch = "x86_64")]
    if isa != Isa::Portable && std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2 (checked just above).
        unsafe { geometry_run_avx2(planes, k0, x, n, min_distance_sq, out) };
        return;
    }
    let _ = isa;
    geometry_run_body(planes, k0, x, n, min_distance_sq, out);
}

/// [`geometry_run_body`] compiled for AVX-512F (sixteen lanes; the same IEEE operations).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2")]
fn geometry_run_avx512(
    planes: &RsmPlanes,
    k0: usize,
    x: Vec3,
    n: Vec3,
    min_distance_sq: f32,
    out: &mut [f32],
) {
    geometry_run_body(planes, k0, x, n, min_distance_sq, out);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn geometry_run_avx2(
    planes: &RsmPlanes,
    k0: usize,
    x: Vec3,
    n: Vec3,
    min_distance_sq: f32,
    out: &mut [f32],
) {
    geometry_run_body(planes, k0, x, n, min_distance_sq, out);
}

#[inline(always)]
fn geometry_run_body(
    planes: &RsmPlanes,
    k0: usize,
    x: Vec3,
    n: Vec3,
    min_distance_sq: f32,
    out: &mut [f32],
) {
    let len = out.len();
    fn run(p: &[Vec<f32>; 3], k0: usize, len: usize) -> [Option<&[f32]>; 3] {
        p.each_ref().map(|v| v.get(k0..k0 + len))
    }
    let ([Some(px), Some(py), Some(pz)], [Some(nx), Some(ny), Some(nz)]) =
        (run(&planes.position, k0, len), run(&planes.normal, k0, len))
    else {
        out.fill(0.0);
        return;
    };
    let coincident = COINCIDENT_DISTANCE * COINCIDENT_DISTANCE;
    for (k, g) in out.iter_mut().enumerate() {
        let dx = x.x - px[k];
        let dy = x.y - py[k];
        let dz = x.z - pz[k];
        let d2 = dx * dx + dy * dy + dz * dz;
        let c_p = (nx[k] * dx + ny[k] * dy + nz[k] * dz).max(0.0);
        let c_x = (-(n.x * dx + n.y * dy + n.z * dz)).max(0.0);
        let den = d2.max(min_distance_sq);
        let v = c_p * c_x / (den * den);
        *g = if d2 > coincident { v } else { 0.0 };
    }
}

/// The nine planes of `texels`, checked to have one length, a multiple of [`LANES`].
#[cfg(target_arch = "x86_64")]
fn plane_pointers(texels: &CompactTexels) -> Option<([*const f32; 9], usize)> {
    let len = texels.position[0].len();
    let planes = [
        &texels.position[0],
        &texels.position[1],
        &texels.position[2],
        &texels.normal[0],
        &texels.normal[1],
        &texels.normal[2],
        &texels.flux_over_pi[0],
        &texels.flux_over_pi[1],
        &texels.flux_over_pi[2],
    ];
    (len.is_multiple_of(LANES) && planes.iter().all(|p| p.len() == len))
        .then(|| (planes.map(|p| p.as_ptr()), len))
}

#[cfg(target_arch = "x86_64")]
mod avx2 {
    //! The same loop with AVX2 intrinsics: one lane per sample, the same IEEE operations
    //! in the same order as [`super::sampled_body`].

    use std::arch::x86_64::*;

    use glam::{Vec2, Vec3};

    use super::{LANES, PackedPattern, PackedTexel, TEXEL_FLOATS};
    use crate::gather::RsmPlanes;
    use crate::gather::vpl::COINCIDENT_DISTANCE;

    /// The per-receiver constants of the loop, broadcast to eight lanes.
    #[derive(Clone, Copy)]
    pub(super) struct Receiver {
        side: __m256,
        size_i: __m256i,
        centre: [__m256; 2],
        x: [__m256; 3],
        n: [__m256; 3],
        min_d2: __m256,
    }

    impl Receiver {
        #[target_feature(enable = "avx2")]
        pub(super) fn new(size: u32, x: Vec3, n: Vec3, centre: Vec2, min_d2: f32) -> Receiver {
            Receiver {
                side: _mm256_set1_ps(size as f32),
                size_i: _mm256_set1_epi32(size as i32),
                centre: [_mm256_set1_ps(centre.x), _mm256_set1_ps(centre.y)],
                x: [
                    _mm256_set1_ps(x.x),
                    _mm256_set1_ps(x.y),
                    _mm256_set1_ps(x.z),
                ],
                n: [
                    _mm256_set1_ps(n.x),
                    _mm256_set1_ps(n.y),
                    _mm256_set1_ps(n.z),
                ],
                min_d2: _mm256_set1_ps(min_d2),
            }
        }
    }

    /// The texel index of each sample (0 outside the map) and its weight (0 outside).
    #[target_feature(enable = "avx2")]
    #[inline]
    pub(super) fn indices(r: &Receiver, ox: __m256, oy: __m256, w: __m256) -> (__m256i, __m256) {
        let zero = _mm256_setzero_ps();
        let s = _mm256_add_ps(r.centre[0], ox);
        let t = _mm256_add_ps(r.centre[1], oy);
        let inside = _mm256_and_ps(
            _mm256_and_ps(
                _mm256_cmp_ps::<_CMP_GE_OQ>(s, zero),
                _mm256_cmp_ps::<_CMP_GE_OQ>(t, zero),
            ),
            _mm256_and_ps(
                _mm256_cmp_ps::<_CMP_LT_OQ>(s, r.side),
                _mm256_cmp_ps::<_CMP_LT_OQ>(t, r.side),
            ),
        );
        let k = _mm256_add_epi32(
            _mm256_mullo_epi32(_mm256_cvttps_epi32(t), r.size_i),
            _mm256_cvttps_epi32(s),
        );
        let k = _mm256_and_si256(k, _mm256_castps_si256(inside));
        (k, _mm256_and_ps(w, inside))
    }

    /// The nine floats of the texels `k` by hardware gathers.
    ///
    /// # Safety
    /// Every lane of `k` must index a texel of `packed`.
    #[target_feature(enable = "avx2")]
    #[inline]
    pub(super) unsafe fn load_gather(packed: &[PackedTexel], k: __m256i) -> [__m256; 9] {
        // Float offsets of the texels: k * 16 (texels <= 2^26, so no overflow).
        let f = _mm256_slli_epi32::<4>(k);
        let base = packed.as_ptr().cast::<f32>();
        // SAFETY: every lane of `k` indexes a texel (the caller's contract) and every read
        // is of float `c < 9` of that texel, inside the allocation.
        std::array::from_fn(|c| unsafe { _mm256_i32gather_ps::<4>(base.add(c), f) })
    }

    /// Four floats from `p`, as one 128-bit register.
    ///
    /// # Safety
    /// `p` must be valid for reading four floats.
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn four(p: *const f32) -> __m128 {
        // SAFETY: the caller's contract.
        unsafe { _mm_loadu_ps(p) }
    }

    /// Columns of four 4x4 blocks held in the 128-bit halves of `r`: lane `j` of column
    /// `c` is float `c` of row `j` (within each half).
    #[target_feature(enable = "avx2")]
    #[inline]
    fn transpose4(r: [__m256; 4]) -> [__m256; 4] {
        let t0 = _mm256_unpacklo_ps(r[0], r[1]);
        let t1 = _mm256_unpackhi_ps(r[0], r[1]);
        let t2 = _mm256_unpacklo_ps(r[2], r[3]);
        let t3 = _mm256_unpackhi_ps(r[2], r[3]);
        [
            _mm256_shuffle_ps::<0x44>(t0, t2),
            _mm256_shuffle_ps::<0xEE>(t0, t2),
            _mm256_shuffle_ps::<0x44>(t1, t3),
            _mm256_shuffle_ps::<0xEE>(t1, t3),
        ]
    }

    /// The nine floats of the texels `k`: each texel's line read as floats 0-3, 4-7 and
    /// 8-11 (16-byte loads), texels `l` and `l + 4` paired in one register, transposed.
    ///
    /// # Safety
    /// Every lane of `k` must index a texel of `packed`.
    #[target_feature(enable = "avx2")]
    #[inline]
    pub(super) unsafe fn load_transposed(packed: &[PackedTexel], k: __m256i) -> [__m256; 9] {
        let mut idx = [0i32; LANES];
        // SAFETY: `idx` holds exactly eight i32.
        unsafe { _mm256_storeu_si256(idx.as_mut_ptr().cast(), k) };
        let base = packed.as_ptr().cast::<f32>();
        // SAFETY: every index is a texel of `packed` (the caller's contract), and the reads
        // are floats 0..12 of that texel's 16, inside the allocation.
        let row = |l: usize, o: usize| unsafe {
            let a = base.add(idx[l] as usize * TEXEL_FLOATS + o);
            let b = base.add(idx[l + 4] as usize * TEXEL_FLOATS + o);
            _mm256_insertf128_ps::<1>(_mm256_castps128_ps256(four(a)), four(b))
        };
        let [px, py, pz, nx] = transpose4([row(0, 0), row(1, 0), row(2, 0), row(3, 0)]);
        let [ny, nz, fr, fg] = transpose4([row(0, 4), row(1, 4), row(2, 4), row(3, 4)]);
        let h = [row(0, 8), row(1, 8), row(2, 8), row(3, 8)];
        let fb = _mm256_shuffle_ps::<0x44>(
            _mm256_unpacklo_ps(h[0], h[1]),
            _mm256_unpacklo_ps(h[2], h[3]),
        );
        [px, py, pz, nx, ny, nz, fr, fg, fb]
    }

    /// The three terms `Phi / pi * w * G` of eight samples.
    #[target_feature(enable = "avx2")]
    #[inline]
    pub(super) fn terms(r: &Receiver, t: [__m256; 9], weight: __m256) -> [__m256; 3] {
        let zero = _mm256_setzero_ps();
        let sign = _mm256_set1_ps(-0.0);
        let coincident = _mm256_set1_ps(COINCIDENT_DISTANCE * COINCIDENT_DISTANCE);
        let [px, py, pz, nx, ny, nz, fr, fg, fb] = t;
        let dx = _mm256_sub_ps(r.x[0], px);
        let dy = _mm256_sub_ps(r.x[1], py);
        let dz = _mm256_sub_ps(r.x[2], pz);
        let d2 = _mm256_add_ps(
            _mm256_add_ps(_mm256_mul_ps(dx, dx), _mm256_mul_ps(dy, dy)),
            _mm256_mul_ps(dz, dz),
        );
        let dot_p = _mm256_add_ps(
            _mm256_add_ps(_mm256_mul_ps(nx, dx), _mm256_mul_ps(ny, dy)),
            _mm256_mul_ps(nz, dz),
        );
        let dot_x = _mm256_add_ps(
            _mm256_add_ps(_mm256_mul_ps(r.n[0], dx), _mm256_mul_ps(r.n[1], dy)),
            _mm256_mul_ps(r.n[2], dz),
        );
        let c_p = _mm256_max_ps(dot_p, zero);
        let c_x = _mm256_max_ps(_mm256_xor_ps(dot_x, sign), zero);
        let den = _mm256_max_ps(d2, r.min_d2);
        let g = _mm256_div_ps(_mm256_mul_ps(c_p, c_x), _mm256_mul_ps(den, den));
        let g = _mm256_and_ps(g, _mm256_cmp_ps::<_CMP_GT_OQ>(d2, coincident));
        let wg = _mm256_mul_ps(weight, g);
        [
            _mm256_mul_ps(fr, wg),
            _mm256_mul_ps(fg, wg),
            _mm256_mul_ps(fb, wg),
        ]
    }

    /// `((l0 + l1) + (l2 + l3)) + ((l4 + l5) + (l6 + l7))`.
    #[target_feature(enable = "avx2")]
    #[inline]
    pub(super) fn reduce(v: __m256) -> f32 {
        let mut a = [0f32; LANES];
        // SAFETY: `a` holds exactly eight f32.
        unsafe { _mm256_storeu_ps(a.as_mut_ptr(), v) };
        ((a[0] + a[1]) + (a[2] + a[3])) + ((a[4] + a[5]) + (a[6] + a[7]))
    }

    /// Whether the fast loops may run on these inputs (else the portable loop does): the
    /// texel offsets fit in i32 and the planes are consistent.
    pub(super) fn usable(planes: &RsmPlanes, pattern: &PackedPattern) -> bool {
        let texels = (planes.size as usize) * (planes.size as usize);
        texels != 0
            && texels <= (i32::MAX as usize) / TEXEL_FLOATS
            && planes.packed.len() >= texels
            && pattern.oy.len() == pattern.ox.len()
            && pattern.w.len() == pattern.ox.len()
    }

    /// The lane sums of texels `start..end` for receiver `(x, n)`, as
    /// [`super::exhaustive_block_portable`].
    ///
    /// # Safety
    /// The CPU must support AVX2; the nine planes `p` must be valid for reading `end`
    /// floats, `end - start` a multiple of [`LANES`].
    #[target_feature(enable = "avx2")]
    #[inline]
    pub(super) unsafe fn exhaustive_block(
        p: &[*const f32; 9],
        start: usize,
        end: usize,
        x: Vec3,
        n: Vec3,
        min_d2: f32,
    ) -> [[f32; LANES]; 3] {
        let r = Receiver::new(0, x, n, Vec2::ZERO, min_d2);
        let one = _mm256_set1_ps(1.0);
        let mut acc = [_mm256_setzero_ps(); 3];
        let mut b = start;
        while b + LANES <= end {
            // SAFETY: `b + LANES <= end`, within every plane (the caller's contract).
            let t = std::array::from_fn(|c| unsafe { _mm256_loadu_ps(p[c].add(b)) });
            // `1 * g` is `g`: the terms are the portable loop's `Phi / pi * g`.
            let terms = terms(&r, t, one);
            for c in 0..3 {
                acc[c] = _mm256_add_ps(acc[c], terms[c]);
            }
            b += LANES;
        }
        acc.map(|v| {
            let mut a = [0f32; LANES];
            // SAFETY: `a` holds exactly eight f32.
            unsafe { _mm256_storeu_ps(a.as_mut_ptr(), v) };
            a
        })
    }

    /// See [`super::exhaustive_many`].
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[target_feature(enable = "avx2")]
    pub unsafe fn exhaustive_many(
        texels: &super::CompactTexels,
        receivers: &[(Vec3, Vec3)],
        min_d2: f32,
        out: &mut [Vec3],
    ) {
        let Some((p, _)) = super::plane_pointers(texels) else {
            return super::exhaustive_tiles(texels, receivers, out, |start, end, x, n| {
                super::exhaustive_block_portable(texels, start, end, x, n, min_d2)
            });
        };
        super::exhaustive_tiles(texels, receivers, out, |start, end, x, n| {
            // SAFETY: the CPU supports AVX2 (the caller's contract); the planes hold
            // `len >= end` floats and blocks are whole multiples of `LANES` (`len` is).
            unsafe { exhaustive_block(&p, start, end, x, n, min_d2) }
        });
    }

    /// See [`super::sampled`]; `TRANSPOSED` picks [`load_transposed`] over
    /// [`load_gather`].
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[target_feature(enable = "avx2")]
    pub unsafe fn sampled<const TRANSPOSED: bool>(
        planes: &RsmPlanes,
        pattern: &PackedPattern,
        x: Vec3,
        n: Vec3,
        centre: Vec2,
        min_distance_sq: f32,
    ) -> Vec3 {
        if !usable(planes, pattern) {
            return super::sampled_body(planes, pattern, x, n, centre, min_distance_sq);
        }
        let r = Receiver::new(planes.size, x, n, centre, min_distance_sq);
        let blocks = pattern.ox.len() / LANES;
        let mut acc = [_mm256_setzero_ps(); 3];
        for b in 0..blocks {
            let o = b * LANES;
            // SAFETY: `o + LANES <= len` for the three pattern planes (checked by
            // `usable`); unaligned loads have no alignment requirement.
            let (ox, oy, w) = unsafe {
                (
                    _mm256_loadu_ps(pattern.ox.as_ptr().add(o)),
                    _mm256_loadu_ps(pattern.oy.as_ptr().add(o)),
                    _mm256_loadu_ps(pattern.w.as_ptr().add(o)),
                )
            };
            let (k, weight) = indices(&r, ox, oy, w);
            // SAFETY: every lane of `k` is 0 or `floor(t) * size + floor(s)` with
            // `0 <= s, t < size`, so `0 <= k < texels <= packed.len()`.
            let t = unsafe {
                if TRANSPOSED {
                    load_transposed(&planes.packed, k)
                } else {
                    load_gather(&planes.packed, k)
                }
            };
            let terms = terms(&r, t, weight);
            for c in 0..3 {
                acc[c] = _mm256_add_ps(acc[c], terms[c]);
            }
        }
        Vec3::new(reduce(acc[0]), reduce(acc[1]), reduce(acc[2]))
    }
}

#[cfg(target_arch = "x86_64")]
mod avx512 {
    //! The loop with AVX-512F intrinsics, sixteen samples per step. Lane `j` of a step over
    //! samples `16 b .. 16 b + 16` holds sample `16 b + j`; the terms of lanes 0-7 are
    //! added into the eight accumulators first, then those of lanes 8-15, so that
    //! accumulator `l` sums samples `l, l + 8, l + 16, ...` in that order, as in
    //! [`super::sampled_body`]. An odd last block of eight runs the AVX2 step.

    use std::arch::x86_64::*;

    use glam::{Vec2, Vec3};

    use super::avx2;
    use super::{LANES, PackedPattern, TEXEL_FLOATS};
    use crate::gather::RsmPlanes;
    use crate::gather::vpl::COINCIDENT_DISTANCE;

    /// Sixteen lanes.
    const WIDE: usize = 16;

    /// Columns of the 4x4 blocks held in the four 128-bit quarters of `r`.
    #[target_feature(enable = "avx512f")]
    #[inline]
    fn transpose4(r: [__m512; 4]) -> [__m512; 4] {
        let t0 = _mm512_unpacklo_ps(r[0], r[1]);
        let t1 = _mm512_unpackhi_ps(r[0], r[1]);
        let t2 = _mm512_unpacklo_ps(r[2], r[3]);
        let t3 = _mm512_unpackhi_ps(r[2], r[3]);
        [
            _mm512_shuffle_ps::<0x44>(t0, t2),
            _mm512_shuffle_ps::<0xEE>(t0, t2),
            _mm512_shuffle_ps::<0x44>(t1, t3),
            _mm512_shuffle_ps::<0xEE>(t1, t3),
        ]
    }

    /// The lower and upper eight lanes.
    #[target_feature(enable = "avx512f")]
    #[inline]
    fn halves(v: __m512) -> (__m256, __m256) {
        (
            _mm512_castps512_ps256(v),
            _mm256_castpd_ps(_mm512_extractf64x4_pd::<1>(_mm512_castps_pd(v))),
        )
    }

    /// The per-receiver constants, broadcast to sixteen lanes.
    struct Receiver16 {
        x: [__m512; 3],
        n: [__m512; 3],
        min_d2: __m512,
    }

    impl Receiver16 {
        #[target_feature(enable = "avx512f")]
        fn new(x: Vec3, n: Vec3, min_d2: f32) -> Receiver16 {
            Receiver16 {
                x: [
                    _mm512_set1_ps(x.x),
                    _mm512_set1_ps(x.y),
                    _mm512_set1_ps(x.z),
                ],
                n: [
                    _mm512_set1_ps(n.x),
                    _mm512_set1_ps(n.y),
                    _mm512_set1_ps(n.z),
                ],
                min_d2: _mm512_set1_ps(min_d2),
            }
        }
    }

    /// The three terms `Phi / pi * w * G` of sixteen texels (the operations of
    /// [`avx2::terms`]).
    #[target_feature(enable = "avx512f")]
    #[inline]
    fn terms16(r: &Receiver16, t: [__m512; 9], weight: __m512) -> [__m512; 3] {
        let zero = _mm512_setzero_ps();
        let sign = _mm512_castps_si512(_mm512_set1_ps(-0.0));
        let coincident = _mm512_set1_ps(COINCIDENT_DISTANCE * COINCIDENT_DISTANCE);
        let [px, py, pz, nx, ny, nz, fr, fg, fb] = t;
        let dx = _mm512_sub_ps(r.x[0], px);
        let dy = _mm512_sub_ps(r.x[1], py);
        let dz = _mm512_sub_ps(r.x[2], pz);
        let d2 = _mm512_add_ps(
            _mm512_add_ps(_mm512_mul_ps(dx, dx), _mm512_mul_ps(dy, dy)),
            _mm512_mul_ps(dz, dz),
        );
        let dot_p = _mm512_add_ps(
            _mm512_add_ps(_mm512_mul_ps(nx, dx), _mm512_mul_ps(ny, dy)),
            _mm512_mul_ps(nz, dz),
        );
        let dot_x = _mm512_add_ps(
            _mm512_add_ps(_mm512_mul_ps(r.n[0], dx), _mm512_mul_ps(r.n[1], dy)),
            _mm512_mul_ps(r.n[2], dz),
        );
        let c_p = _mm512_max_ps(dot_p, zero);
        let minus_dot_x = _mm512_castsi512_ps(_mm512_xor_si512(_mm512_castps_si512(dot_x), sign));
        let c_x = _mm512_max_ps(minus_dot_x, zero);
        let den = _mm512_max_ps(d2, r.min_d2);
        let g = _mm512_div_ps(_mm512_mul_ps(c_p, c_x), _mm512_mul_ps(den, den));
        let g = _mm512_maskz_mov_ps(_mm512_cmp_ps_mask::<_CMP_GT_OQ>(d2, coincident), g);
        let wg = _mm512_mul_ps(weight, g);
        [
            _mm512_mul_ps(fr, wg),
            _mm512_mul_ps(fg, wg),
            _mm512_mul_ps(fb, wg),
        ]
    }

    /// Adds the sixteen lanes of `terms` into the eight of `acc`: lanes 0-7, then 8-15.
    #[target_feature(enable = "avx512f")]
    #[inline]
    fn accumulate(acc: &mut [__m256; 3], terms: [__m512; 3]) {
        for (a, t) in acc.iter_mut().zip(terms) {
            let (lo, hi) = halves(t);
            *a = _mm256_add_ps(_mm256_add_ps(*a, lo), hi);
        }
    }

    /// See [`super::sampled`].
    ///
    /// # Safety
    /// The CPU must support AVX-512F (and so AVX2).
    #[target_feature(enable = "avx512f")]
    pub unsafe fn sampled(
        planes: &RsmPlanes,
        pattern: &PackedPattern,
        x: Vec3,
        n: Vec3,
        centre: Vec2,
        min_distance_sq: f32,
    ) -> Vec3 {
        if !avx2::usable(planes, pattern) {
            return super::sampled_body(planes, pattern, x, n, centre, min_distance_sq);
        }
        let size = planes.size;
        let side = _mm512_set1_ps(size as f32);
        let size_i = _mm512_set1_epi32(size as i32);
        let zero = _mm512_setzero_ps();
        let (cx, cy) = (_mm512_set1_ps(centre.x), _mm512_set1_ps(centre.y));
        let r = Receiver16::new(x, n, min_distance_sq);
        let base = planes.packed.as_ptr().cast::<f32>();
        let len = pattern.ox.len();
        let mut acc = [_mm256_setzero_ps(); 3];
        let mut o = 0;
        while o + WIDE <= len {
            // SAFETY: `o + WIDE <= len` for the three pattern planes (checked by `usable`).
            let (ox, oy, w) = unsafe {
                (
                    _mm512_loadu_ps(pattern.ox.as_ptr().add(o)),
                    _mm512_loadu_ps(pattern.oy.as_ptr().add(o)),
                    _mm512_loadu_ps(pattern.w.as_ptr().add(o)),
                )
            };
            let s = _mm512_add_ps(cx, ox);
            let t = _mm512_add_ps(cy, oy);
            let inside = _mm512_cmp_ps_mask::<_CMP_GE_OQ>(s, zero)
                & _mm512_cmp_ps_mask::<_CMP_GE_OQ>(t, zero)
                & _mm512_cmp_ps_mask::<_CMP_LT_OQ>(s, side)
                & _mm512_cmp_ps_mask::<_CMP_LT_OQ>(t, side);
            let k = _mm512_add_epi32(
                _mm512_mullo_epi32(_mm512_cvttps_epi32(t), size_i),
                _mm512_cvttps_epi32(s),
            );
            let k = _mm512_maskz_mov_epi32(inside, k);
            let weight = _mm512_maskz_mov_ps(inside, w);
            let mut idx = [0i32; WIDE];
            // SAFETY: `idx` holds exactly sixteen i32.
            unsafe { _mm512_storeu_si512(idx.as_mut_ptr().cast(), k) };
            // SAFETY: every lane of `k` is 0 or `floor(t) * size + floor(s)` with
            // `0 <= s, t < size`, so it indexes a texel of `packed`; the reads are floats
            // 0..12 of that texel's 16.
            let row = |l: usize, f: usize| unsafe {
                let p = |j: usize| _mm_loadu_ps(base.add(idx[j] as usize * TEXEL_FLOATS + f));
                let v = _mm512_castps128_ps512(p(l));
                let v = _mm512_insertf32x4::<1>(v, p(l + 4));
                let v = _mm512_insertf32x4::<2>(v, p(l + 8));
                _mm512_insertf32x4::<3>(v, p(l + 12))
            };
            let [px, py, pz, nx] = transpose4([row(0, 0), row(1, 0), row(2, 0), row(3, 0)]);
            let [ny, nz, fr, fg] = transpose4([row(0, 4), row(1, 4), row(2, 4), row(3, 4)]);
            let fb = _mm512_shuffle_ps::<0x44>(
                _mm512_unpacklo_ps(row(0, 8), row(1, 8)),
                _mm512_unpacklo_ps(row(2, 8), row(3, 8)),
            );
            let t = [px, py, pz, nx, ny, nz, fr, fg, fb];
            accumulate(&mut acc, terms16(&r, t, weight));
            o += WIDE;
        }
        if o + LANES <= len {
            let r = avx2::Receiver::new(size, x, n, centre, min_distance_sq);
            // SAFETY: `o + LANES <= len` for the three pattern planes.
            let (ox, oy, w) = unsafe {
                (
                    _mm256_loadu_ps(pattern.ox.as_ptr().add(o)),
                    _mm256_loadu_ps(pattern.oy.as_ptr().add(o)),
                    _mm256_loadu_ps(pattern.w.as_ptr().add(o)),
                )
            };
            let (k, weight) = avx2::indices(&r, ox, oy, w);
            // SAFETY: as above, every lane of `k` indexes a texel of `packed`.
            let t = unsafe { avx2::load_transposed(&planes.packed, k) };
            let terms = avx2::terms(&r, t, weight);
            for c in 0..3 {
                acc[c] = _mm256_add_ps(acc[c], terms[c]);
            }
        }
        Vec3::new(
            avx2::reduce(acc[0]),
            avx2::reduce(acc[1]),
            avx2::reduce(acc[2]),
        )
    }

    /// The lane sums of texels `start..end` for receiver `(x, n)`, sixteen texels a step
    /// (an odd last eight by the AVX2 step), in the order of
    /// [`super::exhaustive_block_portable`].
    ///
    /// # Safety
    /// The CPU must support AVX-512F; the nine planes `p` must be valid for reading `end`
    /// floats, `end - start` a multiple of [`LANES`].
    #[target_feature(enable = "avx512f")]
    #[inline]
    unsafe fn exhaustive_block(
        p: &[*const f32; 9],
        start: usize,
        end: usize,
        x: Vec3,
        n: Vec3,
        min_d2: f32,
    ) -> [[f32; LANES]; 3] {
        let r = Receiver16::new(x, n, min_d2);
        let one = _mm512_set1_ps(1.0);
        let mut acc = [_mm256_setzero_ps(); 3];
        let mut b = start;
        while b + WIDE <= end {
            // SAFETY: `b + WIDE <= end`, within every plane (the caller's contract).
            let t = std::array::from_fn(|c| unsafe { _mm512_loadu_ps(p[c].add(b)) });
            accumulate(&mut acc, terms16(&r, t, one));
            b += WIDE;
        }
        if b + LANES <= end {
            let r = avx2::Receiver::new(0, x, n, Vec2::ZERO, min_d2);
            // SAFETY: `b + LANES <= end`, within every plane.
            let t = std::array::from_fn(|c| unsafe { _mm256_loadu_ps(p[c].add(b)) });
            let terms = avx2::terms(&r, t, _mm256_set1_ps(1.0));
            for c in 0..3 {
                acc[c] = _mm256_add_ps(acc[c], terms[c]);
            }
        }
        acc.map(|v| {
            let mut a = [0f32; LANES];
            // SAFETY: `a` holds exactly eight f32.
            unsafe { _mm256_storeu_ps(a.as_mut_ptr(), v) };
            a
        })
    }

    /// See [`super::exhaustive_many`].
    ///
    /// # Safety
    /// The CPU must support AVX-512F.
    #[target_feature(enable = "avx512f")]
    pub unsafe fn exhaustive_many(
        texels: &super::CompactTexels,
        receivers: &[(Vec3, Vec3)],
        min_d2: f32,
        out: &mut [Vec3],
    ) {
        let Some((p, _)) = super::plane_pointers(texels) else {
            return super::exhaustive_tiles(texels, receivers, out, |start, end, x, n| {
                super::exhaustive_block_portable(texels, start, end, x, n, min_d2)
            });
        };
        super::exhaustive_tiles(texels, receivers, out, |start, end, x, n| {
            // SAFETY: the CPU supports AVX-512F (the caller's contract); the planes hold
            // `len >= end` floats and blocks are whole multiples of `LANES` (`len` is).
            unsafe { exhaustive_block(&p, start, end, x, n, min_d2) }
        });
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
                    for isa in Isa::ALL.into_iter().filter(|isa| isa.supported()) {
                        let b = exhaustive(isa, &compact, x, n, guard);
                        assert_eq!(
                            a.to_array().map(f32::to_bits),
                            b.to_array().map(f32::to_bits),
                            "{}",
                            isa.name()
                        );
                    }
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
                for isa in Isa::ALL.into_iter().filter(|isa| isa.supported()) {
                    let b = sampled(isa, &planes, &packed, x, n, centre, guard);
                    assert_eq!(
                        a.to_array().map(f32::to_bits),
                        b.to_array().map(f32::to_bits),
                        "{}",
                        isa.name()
                    );
                }
                assert!(a.is_finite());
            }
        }
    }

    #[test]
    fn blocked_exhaustive_sums_are_the_one_receiver_sums() {
        // 62^2 = 3844 texels, padded to 3848: the last block ends with an odd eight.
        let planes = random_planes(62);
        let compact = CompactTexels::new(&planes);
        assert_eq!(compact.position[0].len() % 16, 8);
        // More receivers than two tiles, the last tile partly filled.
        let receivers: Vec<(Vec3, Vec3)> = (0..2 * RECEIVER_TILE as u64 + 13)
            .map(|k| {
                let x = Vec3::new(
                    uniform_f32(2, 0, k) * 2.0 - 1.0,
                    uniform_f32(2, 1, k) * 2.0 - 1.0,
                    uniform_f32(2, 2, k) * 2.0 - 1.0,
                );
                let n = Vec3::new(uniform_f32(2, 3, k) - 0.5, 0.3, uniform_f32(2, 4, k) - 0.5)
                    .normalize();
                (x, n)
            })
            .collect();
        for guard in [0.0, 0.01] {
            let one: Vec<Vec3> = receivers
                .iter()
                .map(|&(x, n)| exhaustive(Isa::Portable, &compact, x, n, guard))
                .collect();
            for isa in Isa::ALL.into_iter().filter(|isa| isa.supported()) {
                let mut many = vec![Vec3::NAN; receivers.len()];
                exhaustive_many(isa, &compact, &receivers, guard, &mut many);
                for (a, b) in one.iter().zip(&many) {
                    assert_eq!(
                        a.to_array().map(f32::to_bits),
                        b.to_array().map(f32::to_bits),
                        "{}",
                        isa.name()
                    );
                }
            }
        }
    }

    #[test]
    fn geometry_runs_are_the_geometry_terms() {
        let planes = random_planes(40);
        for k in 0..50u64 {
            let x = Vec3::new(
                uniform_f32(3, 0, k),
                uniform_f32(3, 1, k),
                uniform_f32(3, 2, k),
            );
            let n = Vec3::new(uniform_f32(3, 3, k) - 0.5, 0.3, -0.2).normalize();
            let guard = if k % 2 == 0 { 0.0 } else { 0.01 };
            let k0 = (k as usize * 31) % 1500;
            let len = 1 + (k as usize * 7) % 70;
            for isa in Isa::ALL.into_iter().filter(|isa| isa.supported()) {
                let mut g = vec![f32::NAN; len];
                geometry_run(isa, &planes, k0, x, n, guard, &mut g);
                for (i, g) in g.iter().enumerate() {
                    let t = planes.texel(k0 + i);
                    let want = crate::gather::vpl::geometry_term(x, n, t.0, t.1, guard);
                    assert_eq!(g.to_bits(), want.to_bits(), "{}", isa.name());
                }
            }
            // Past the end of the planes: zeros, no panic.
            let mut g = vec![f32::NAN; 8];
            geometry_run(Isa::detect(), &planes, 1600 - 4, x, n, guard, &mut g);
            assert!(g.iter().all(|&g| g == 0.0));
        }
    }
}
