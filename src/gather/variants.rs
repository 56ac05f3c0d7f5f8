//! Published RSM gathers as named estimators, on the reference's own inputs.
//!
//! Each variant is written from its engine's published shader and documentation (sources,
//! commits and the full statement in `docs/estimators.md`); it reads the same RSM texels
//! as [`super::Gatherer`]'s own estimators (nearest texel, nothing outside the map) and
//! returns irradiance in W/m^2 like them, so that the study can put it beside `paper`,
//! `unbiased`, `Dr`, `D` and `T`. What each engine leaves to its own units (an
//! `intensity` slider, the flux texture's scale) is fixed so that a constant field of
//! texels inside the disc is reproduced in expectation; what remains of the engine's own
//! scale shows in the study's best scale factor.
//!
//! With `R = r_max N` the disc's radius in texels, `K` the sample count, `c` the
//! receiver's projection (texels) and `g(x, x_p) = max(0, n_p . (x - x_p)) max(0, n .
//! (x_p - x)) / |x - x_p|^4` ([`crate::transfer::geometry_term`]):
//!
//! * **`babylon`** (Babylon.js `GIRSMManager`, shader `rsmGlobalIllumination.fragment`):
//!   `K` independent pairs `(xi1, xi2)`, offsets `R xi1 (sin 2 pi xi2, cos 2 pi xi2)`,
//!   rotated per receiver by the angle `a(x)` (radians, in `[0, 1)`), a value noise of the
//!   receiver's world position times [`BABYLON_NOISE_FACTOR`]; each texel read is moved
//!   back along its normal by [`BABYLON_EDGE_CORRECTION`] metres before `g` is taken; no
//!   distance guard; weights proportional to `xi1^2`, unnormalised:
//!   `w_k = 3 pi R^2 xi1_k^2 / K` (`E[xi1^2] = 1/3`, so the weights sum to `pi R^2` in
//!   expectation, not per pattern as `paper`'s do).
//!   `E(x) = sum_k w_k Phi_k / pi g(x, x_k - e n_k)`.
//! * **`fwog`** (Fwog's RSM example, `example/shaders/rsm/Indirect.comp.glsl`): the
//!   Hammersley points `xi_k = (k / K, radical_inverse_2(k))`, the same for every receiver
//!   and every seed, offsets `R xi1 (cos 2 pi xi2, sin 2 pi xi2)`, linear weights
//!   `w_k = 2 pi R^2 xi1_k / K` (Fwog's `2 rMaxWorld^2 / K * xi1` with the flux per unit
//!   area; see `docs/estimators.md` for the mapping), the distance clamped from below at
//!   [`FWOG_MIN_DISTANCE`] metres (or the run's guard, if larger):
//!   `E(x) = sum_k w_k Phi_k / pi g_clamped(x, x_k)`. The weights sum to
//!   `pi R^2 (K - 1) / K`: `xi1 = k / K` takes the left end of each stratum.
//!
//! On a point light's cube map a sample beyond the home face's edge is re-projected into
//! the neighbouring face with its weight divided by `m^3`, the rule of [`super::cube`]
//! (neither engine has cube RSMs). Sums are taken in f64 in sample order, so the image is
//! a pure function of the inputs and the seed.

use std::f64::consts::PI;

use glam::{Vec2, Vec3};

use super::RsmPlanes;
use super::cube::CubeGather;
use super::pattern::SamplePattern;
use crate::random::{hash3, uniform_f64};
use crate::settings::Estimator;
use crate::transfer::geometry_term;

/// Babylon.js's `GIRSM.edgeArtifactCorrection` default: how far (in the scene's units,
/// here metres) each texel's position is moved back along its normal before its light is
/// gathered.
pub const BABYLON_EDGE_CORRECTION: f32 = 0.1;

/// Babylon.js's `GIRSM.noiseFactor` default: the world position is multiplied by it before
/// the rotation's value noise is looked up (lattice spacing `1 / 100` metres).
pub const BABYLON_NOISE_FACTOR: f64 = 100.0;

/// Fwog's singularity clamp in `Indirect.comp.glsl`: `d = max(|x - x_p|, 0.01)` (metres).
pub const FWOG_MIN_DISTANCE: f32 = 0.01;

/// The random streams of the `babylon` pattern (`xi1`, `xi2`) and of its rotation noise's
/// lattice; the paper's pattern uses streams 0 and 1.
const BABYLON_STREAMS: [u64; 3] = [2, 3, 4];

/// A published variant.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Variant {
    /// Babylon.js GIRSM.
    Babylon,
    /// Fwog's RSM example.
    Fwog,
}

impl Variant {
    /// The variant an estimator names, if it names one.
    pub fn of(estimator: Estimator) -> Option<Variant> {
        match estimator {
            Estimator::Babylon => Some(Variant::Babylon),
            Estimator::Fwog => Some(Variant::Fwog),
            _ => None,
        }
    }
}

/// The radical inverse of `k` in base 2 (its bits mirrored behind the binary point), the
/// second coordinate of the Hammersley points.
pub fn radical_inverse_2(k: u32) -> f64 {
    f64::from(k.reverse_bits()) * (1.0 / 4_294_967_296.0)
}

/// The pattern of `variant` before any per-receiver rotation: `samples` offsets (texels)
/// and weights (texels) for a disc of radius `r_max` (fraction of the map) on a map of
/// `map_size` texels; `babylon` draws it from `seed`, `fwog` ignores the seed.
pub fn pattern(
    variant: Variant,
    samples: u32,
    r_max: f32,
    map_size: u32,
    seed: u64,
) -> SamplePattern {
    let radius = f64::from(r_max) * f64::from(map_size);
    let area = PI * radius * radius;
    let k_count = f64::from(samples);
    let mut xi = Vec::with_capacity(samples as usize);
    let mut offsets = Vec::with_capacity(samples as usize);
    let mut weights = Vec::with_capacity(samples as usize);
    for k in 0..samples {
        let (xi1, xi2, offset, weight) = match variant {
            Variant::Babylon => {
                let xi1 = uniform_f64(seed, BABYLON_STREAMS[0], u64::from(k));
                let xi2 = uniform_f64(seed, BABYLON_STREAMS[1], u64::from(k));
                let angle = 2.0 * PI * xi2;
                let o = (radius * xi1 * angle.sin(), radius * xi1 * angle.cos());
                (xi1, xi2, o, 3.0 * area * xi1 * xi1 / k_count)
            }
            Variant::Fwog => {
                let xi1 = f64::from(k) / k_count;
                let xi2 = radical_inverse_2(k);
                let angle = 2.0 * PI * xi2;
                let o = (radius * xi1 * angle.cos(), radius * xi1 * angle.sin());
                (xi1, xi2, o, 2.0 * area * xi1 / k_count)
            }
        };
        xi.push((xi1 as f32, xi2 as f32));
        offsets.push(Vec2::new(offset.0 as f32, offset.1 as f32));
        weights.push(weight as f32);
    }
    SamplePattern {
        xi,
        offsets,
        weights,
        radius_texels: radius as f32,
    }
}

/// Babylon's per-receiver rotation angle, radians in `[0, 1)`: a value noise of
/// `x * BABYLON_NOISE_FACTOR` (random values at the integer lattice points from `seed`,
/// blended with the smoothstep `3 t^2 - 2 t^3` along each axis), as Babylon's shader
/// feeds its noise straight into `cos` and `sin`.
pub fn babylon_angle(x: Vec3, seed: u64) -> f64 {
    let p = [
        f64::from(x.x) * BABYLON_NOISE_FACTOR,
        f64::from(x.y) * BABYLON_NOISE_FACTOR,
        f64::from(x.z) * BABYLON_NOISE_FACTOR,
    ];
    let a = p.map(f64::floor);
    let t = [p[0] - a[0], p[1] - a[1], p[2] - a[2]].map(|d| d * d * (3.0 - 2.0 * d));
    let lattice = |i: i64, j: i64, k: i64| {
        let cell = hash3(i as u64, j as u64, k as u64);
        uniform_f64(seed, BABYLON_STREAMS[2], cell)
    };
    let (i, j, k) = (a[0] as i64, a[1] as i64, a[2] as i64);
    let lerp = |u: f64, v: f64, s: f64| u + (v - u) * s;
    let mut yz = [[0.0; 2]; 2];
    for (dj, row) in yz.iter_mut().enumerate() {
        for (dk, value) in row.iter_mut().enumerate() {
            let (j, k) = (j + dj as i64, k + dk as i64);
            *value = lerp(lattice(i, j, k), lattice(i + 1, j, k), t[0]);
        }
    }
    let z0 = lerp(yz[0][0], yz[1][0], t[1]);
    let z1 = lerp(yz[0][1], yz[1][1], t[1]);
    lerp(z0, z1, t[2])
}

/// Where a sample lands: the texel's index and the factor its weight is divided by
/// (`m^3` beyond a cube face's edge, 1 on a planar map); `None` outside the map.
#[inline]
fn lookup(planes: &RsmPlanes, cube: Option<(&CubeGather, usize)>, p: Vec2) -> Option<(usize, f32)> {
    match cube {
        Some((cube, face)) => cube.lookup_with_density(face, p.x.floor(), p.y.floor()),
        None => {
            let n = planes.size as f32;
            if !(p.x >= 0.0 && p.y >= 0.0 && p.x < n && p.y < n) {
                return None;
            }
            let (i, j) = (p.x as usize, p.y as usize);
            Some((j * planes.size as usize + i, 1.0))
        }
    }
}

/// The irradiance [W/m^2] of `variant` at receiver `x` with normal `n`, whose projection
/// is `centre` (texels) on the planar map, or on face `cube.1` of a cube map; `pattern`
/// is [`pattern`]'s, `seed` the gather's (Babylon's rotation noise), `min_distance_sq`
/// the run's singularity guard (m^2).
#[allow(clippy::too_many_arguments)]
pub fn irradiance(
    variant: Variant,
    planes: &RsmPlanes,
    pattern: &SamplePattern,
    seed: u64,
    cube: Option<(&CubeGather, usize)>,
    x: Vec3,
    n: Vec3,
    centre: Vec2,
    min_distance_sq: f32,
) -> Vec3 {
    let mut sum = [0f64; 3];
    let (cos_a, sin_a) = match variant {
        Variant::Babylon => {
            let a = babylon_angle(x, seed);
            (a.cos() as f32, a.sin() as f32)
        }
        Variant::Fwog => (1.0, 0.0),
    };
    let (shift, guard_sq) = match variant {
        Variant::Babylon => (BABYLON_EDGE_CORRECTION, min_distance_sq),
        Variant::Fwog => (
            0.0,
            min_distance_sq.max(FWOG_MIN_DISTANCE * FWOG_MIN_DISTANCE),
        ),
    };
    for (o, &w) in pattern.offsets.iter().zip(&pattern.weights) {
        // Babylon's rotation: (x c + y s, -x s + y c); the identity for Fwog.
        let o = Vec2::new(o.x * cos_a + o.y * sin_a, -o.x * sin_a + o.y * cos_a);
        let Some((k, density)) = lookup(planes, cube, centre + o) else {
            continue;
        };
        // One cache line per texel read ([`super::kernel::PackedTexel`]).
        let Some(t) = planes.packed.get(k) else {
            continue;
        };
        let (x_p, n_p, f) = (
            Vec3::from_array(t.position),
            Vec3::from_array(t.normal),
            Vec3::from_array(t.flux_over_pi),
        );
        let g = geometry_term(x, n, x_p - n_p * shift, n_p, guard_sq);
        let wg = f64::from(w / density) * f64::from(g);
        sum[0] += wg * f64::from(f.x);
        sum[1] += wg * f64::from(f.y);
        sum[2] += wg * f64::from(f.z);
    }
    Vec3::new(sum[0] as f32, sum[1] as f32, sum[2] as f32)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A map of `size^2` texels that all sit at one point `x_p` with normal `n_p` and
    /// carry the flux `flux` (times `pi`, as the planes store `Phi / pi`): every sample
    /// that lands in the map contributes the same `g Phi / pi`.
    fn uniform_planes(size: u32, x_p: Vec3, n_p: Vec3, flux: f32) -> RsmPlanes {
        let n = (size * size) as usize;
        let mut planes = RsmPlanes {
            size,
            position: [vec![x_p.x; n], vec![x_p.y; n], vec![x_p.z; n]],
            normal: [vec![n_p.x; n], vec![n_p.y; n], vec![n_p.z; n]],
            flux_over_pi: [vec![flux; n], vec![flux; n], vec![flux; n]],
            covered: (0..n as u32).collect(),
            packed: Vec::new(),
        };
        planes.pack();
        planes
    }

    #[test]
    fn radical_inverse_mirrors_the_bits() {
        assert_eq!(radical_inverse_2(0), 0.0);
        assert_eq!(radical_inverse_2(1), 0.5);
        assert_eq!(radical_inverse_2(2), 0.25);
        assert_eq!(radical_inverse_2(3), 0.75);
        assert_eq!(radical_inverse_2(5), 0.625);
    }

    /// The Hammersley pattern of 4 samples, written out by hand: `xi = (0, 0), (1/4, 1/2),
    /// (1/2, 1/4), (3/4, 3/4)`, radius `R = 0.25 * 64 = 16` texels.
    #[test]
    fn fwog_pattern_is_the_hammersley_set_with_linear_weights() {
        let p = pattern(Variant::Fwog, 4, 0.25, 64, 123);
        let r = 16.0f64;
        let expected_xi = [(0.0, 0.0), (0.25, 0.5), (0.5, 0.25), (0.75, 0.75)];
        for (k, &(a, b)) in expected_xi.iter().enumerate() {
            assert_eq!(p.xi[k], (a as f32, b as f32));
            let angle = 2.0 * PI * b;
            let o = Vec2::new((r * a * angle.cos()) as f32, (r * a * angle.sin()) as f32);
            assert!(
                (p.offsets[k] - o).length() < 1e-5,
                "{k}: {:?} {o:?}",
                p.offsets[k]
            );
            let w = 2.0 * PI * r * r * a / 4.0;
            assert!((f64::from(p.weights[k]) - w).abs() < 1e-4 * w.max(1.0));
        }
        // Sum of the weights: pi R^2 (K - 1) / K, the left-endpoint rule's shortfall.
        let total: f64 = p.weights.iter().map(|&w| f64::from(w)).sum();
        let exact = PI * r * r * 3.0 / 4.0;
        assert!((total - exact).abs() < 1e-5 * exact, "{total} {exact}");
        // No seed in it.
        assert_eq!(p, pattern(Variant::Fwog, 4, 0.25, 64, 9));
    }

    #[test]
    fn babylon_pattern_weights_are_three_pi_r_squared_xi1_squared_over_k() {
        let p = pattern(Variant::Babylon, 50, 0.1, 100, 7);
        let r = 10.0f64;
        for k in 0..50 {
            let (a, b) = p.xi[k];
            let (a, b) = (f64::from(a), f64::from(b));
            let w = 3.0 * PI * r * r * a * a / 50.0;
            assert!((f64::from(p.weights[k]) - w).abs() < 1e-5 * w.max(1e-3));
            let angle = 2.0 * PI * b;
            let o = Vec2::new((r * a * angle.sin()) as f32, (r * a * angle.cos()) as f32);
            assert!((p.offsets[k] - o).length() < 1e-4);
        }
        assert_eq!(p, pattern(Variant::Babylon, 50, 0.1, 100, 7));
        assert_ne!(p, pattern(Variant::Babylon, 50, 0.1, 100, 8));
    }

    /// A receiver facing a point emitter 1 m away along both normals: `g = 1`. Every
    /// sample lands in the map, so Fwog's sum is `g Phi/pi * pi R^2 (K - 1) / K` exactly.
    #[test]
    fn fwog_on_a_constant_field_gives_the_weight_sum_times_one_texel() {
        let size = 64;
        let x_p = Vec3::ZERO;
        let n_p = Vec3::Y;
        let x = Vec3::new(0.0, 1.0, 0.0);
        let n = -Vec3::Y;
        let planes = uniform_planes(size, x_p, n_p, 2.0);
        let k = 64;
        let p = pattern(Variant::Fwog, k, 0.2, size, 0);
        let e = irradiance(
            Variant::Fwog,
            &planes,
            &p,
            0,
            None,
            x,
            n,
            Vec2::splat(32.0),
            0.0,
        );
        let r = 0.2 * 64.0;
        let exact = 2.0 * PI * r * r * f64::from(k - 1) / f64::from(k);
        for c in 0..3 {
            assert!(
                (f64::from(e[c]) - exact).abs() < 1e-5 * exact,
                "{e} {exact}"
            );
        }
    }

    /// Fwog's clamp: an emitter 5 mm away counts as 10 mm away: `g = 0.005^2 / 0.01^4`.
    #[test]
    fn fwog_clamps_the_distance_at_one_centimetre() {
        let planes = uniform_planes(8, Vec3::ZERO, Vec3::Y, 1.0);
        let p = pattern(Variant::Fwog, 2, 0.01, 8, 0);
        // Sample 1 (xi1 = 1/2) lands in the receiver's texel; sample 0 has zero weight.
        let x = Vec3::new(0.0, 0.005, 0.0);
        let e = irradiance(
            Variant::Fwog,
            &planes,
            &p,
            0,
            None,
            x,
            -Vec3::Y,
            Vec2::splat(4.5),
            0.0,
        );
        let g = 0.005f64 * 0.005 / 0.01f64.powi(4);
        let w = f64::from(p.weights[1]);
        assert!(
            (f64::from(e.x) - w * g).abs() < 1e-4 * w * g,
            "{e} {}",
            w * g
        );
    }

    /// Babylon on a constant field: per pattern, `g' Phi/pi * sum_k w_k` with `g'` taken
    /// at the emitter moved back by 0.1 m (`g' = 1 / 1.1^2`); over seeds, the weight sum's
    /// mean is `pi R^2`, checked against its measured standard error.
    #[test]
    fn babylon_on_a_constant_field_is_unbiased_for_the_disc_area() {
        let size = 64;
        let planes = uniform_planes(size, Vec3::ZERO, Vec3::Y, 1.0);
        let x = Vec3::new(0.0, 1.0, 0.0);
        let r = 0.2 * 64.0;
        let g = 1.0 / (1.1f64 * 1.1);
        let seeds = 400;
        let mut values = Vec::with_capacity(seeds);
        for seed in 0..seeds as u64 {
            let p = pattern(Variant::Babylon, 16, 0.2, size, seed);
            let e = irradiance(
                Variant::Babylon,
                &planes,
                &p,
                seed,
                None,
                x,
                -Vec3::Y,
                Vec2::splat(32.0),
                0.0,
            );
            let total: f64 = p.weights.iter().map(|&w| f64::from(w)).sum();
            assert!((f64::from(e.y) - g * total).abs() < 1e-5 * g * total);
            values.push(f64::from(e.y) / g);
        }
        let mean = values.iter().sum::<f64>() / seeds as f64;
        let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (seeds - 1) as f64;
        let se = (var / seeds as f64).sqrt();
        let exact = PI * r * r;
        assert!((mean - exact).abs() < 4.0 * se, "{mean} {exact} +- {se}");
    }

    /// One lit texel: Babylon's sum is the weights of the samples whose rotated offset
    /// lands in it, times its `g' Phi / pi`; the twin rotates the offsets itself.
    #[test]
    fn babylon_one_texel_matches_a_brute_force_twin() {
        let size = 32u32;
        let mut planes = uniform_planes(size, Vec3::ZERO, Vec3::Y, 0.0);
        let lit = (17 * size + 14) as usize;
        for c in 0..3 {
            planes.flux_over_pi[c][lit] = 3.0;
        }
        planes.pack();
        let x = Vec3::new(0.013, 0.5, -0.021);
        let centre = Vec2::new(15.3, 16.1);
        let p = pattern(Variant::Babylon, 400, 0.15, size, 5);
        let e = irradiance(
            Variant::Babylon,
            &planes,
            &p,
            5,
            None,
            x,
            -Vec3::Y,
            centre,
            0.0,
        );
        let a = babylon_angle(x, 5);
        let mut w_sum = 0.0f64;
        for (o, &w) in p.offsets.iter().zip(&p.weights) {
            let (ox, oy) = (f64::from(o.x), f64::from(o.y));
            let rx = ox * a.cos() + oy * a.sin();
            let ry = -ox * a.sin() + oy * a.cos();
            let (sx, sy) = (f64::from(centre.x) + rx, f64::from(centre.y) + ry);
            if sx.floor() == 14.0 && sy.floor() == 17.0 {
                w_sum += f64::from(w);
            }
        }
        assert!(w_sum > 0.0, "the pattern misses the lit texel");
        let x_p = Vec3::new(0.0, -0.1, 0.0);
        let g = f64::from(geometry_term(x, -Vec3::Y, x_p, Vec3::Y, 0.0));
        let exact = w_sum * g * 3.0;
        assert!((f64::from(e.x) - exact).abs() < 1e-5 * exact, "{e} {exact}");
    }

    #[test]
    fn babylon_angle_is_a_deterministic_value_noise_in_the_unit_interval() {
        let mut seen_low = false;
        let mut seen_high = false;
        for k in 0..2000 {
            let x = Vec3::new(k as f32 * 0.0037, 0.2 - k as f32 * 0.0011, 0.5);
            let a = babylon_angle(x, 3);
            assert!((0.0..1.0).contains(&a), "{a}");
            assert_eq!(a.to_bits(), babylon_angle(x, 3).to_bits());
            seen_low |= a < 0.3;
            seen_high |= a > 0.7;
        }
        assert!(seen_low && seen_high);
        // At a lattice point the noise is that point's random value.
        let at = babylon_angle(Vec3::new(0.03, 0.07, 0.0), 3);
        let lattice = uniform_f64(3, BABYLON_STREAMS[2], hash3(3, 7, 0));
        assert!((at - lattice).abs() < 1e-5, "{at} {lattice}");
    }
}
