//! Low-discrepancy samples in the disc: a Hammersley point set mapped onto the disc with
//! the polar pattern's density, rotated per pixel (`hammersley`, `blue-noise`).
//!
//! **The point set.** For `K` samples, point `k` of the unit square is the Hammersley point
//!
//! ```text
//! (u_k, v_k) = (k / K, phi_2(k)),      k = 0 .. K-1
//! ```
//!
//! with `phi_2` the base-2 radical inverse (the bits of `k` mirrored about the binary
//! point: `phi_2(1) = 1/2`, `phi_2(2) = 1/4`, `phi_2(3) = 3/4`, ...; [`radical_inverse_2`]).
//!
//! **The rotation.** Each pixel `(i, j)` has a rotation `(a, b)` in `[0, 1)^2`, and its
//! samples are the Cranley-Patterson rotation of the set (Cranley and Patterson 1976):
//! `(u'_k, v'_k) = (frac(u_k + a), frac(v_k + b))`. Where `(a, b)` comes from:
//!
//! * `hammersley`: `a = uniform(seed, 16, key)`, `b = uniform(seed, 17, key)`
//!   ([`crate::random::uniform_f64`]) with `key = j 2^32 + i`: a random rotation per
//!   pixel, a pure function of the seed and the pixel;
//! * `blue-noise`: the tiled blue-noise texture of [`crate::gather::bluenoise`], shifted by
//!   the seed ([`BlueNoiseRotation`]).
//!
//! **The map onto the disc.** `(u', v')` goes to the offset, in texels, from the receiver's
//! projection
//!
//! ```text
//! o_k = (r_k sin(theta_k), r_k cos(theta_k)),   r_k = R u'_k,   theta_k = 2 pi v'_k
//! ```
//!
//! the paper's polar map, as the shared pattern's (`xi1 = u'`, `xi2 = v'`): when
//! `(u', v')` is uniform on the square, `o_k` has the density `p(o) = 1 / (2 pi R |o|)`
//! over the disc (texels^-2). The angle is computed as a rotation of the precomputed
//! `(sin, cos)(2 pi v_k)` by the angle `2 pi b`, in f64: `sin(A + B) = sin A cos B +
//! cos A sin B`, `cos(A + B) = cos A cos B - sin A sin B` (the same angle as
//! `2 pi frac(v_k + b)` up to a multiple of `2 pi`). Offsets are stored as f32.
//!
//! Why this density and not the area-uniform one (`r_k = R sqrt(u'_k)`, weight
//! `pi R^2 / K`): with the same density as `unbiased`, the two differ only in where the
//! samples lie (stratified here, independent there), which is the comparison these
//! samplers are for; and the polar density puts more samples near the receiver's
//! projection, where texels are closest and their `1 / d^2` contributions largest. The
//! area-uniform map was measured first, on the Cornell box at 16 samples: its relative MSE
//! against `Dr` was 4.6 times `unbiased`'s (a near texel hit with weight `pi R^2 / K` is
//! an outlier), see `docs/estimators.md`.
//!
//! **The weight** of sample `k` is `w_k = 2 pi R^2 u'_k / K` texels (f32): the inverse of
//! the density at `o_k` over `K`, the `unbiased` weight. Their sum is
//! `pi R^2 (1 + (2 frac(K a) - 1) / K)` (the `u'_k` are the lattice
//! `(m + frac(K a)) / K`), so a constant field inside the disc is reproduced within
//! `1 / K`, and exactly in expectation over the rotation.
//!
//! **Expectation.** For every pixel, `(u'_k, v'_k)` is uniform on the unit square when
//! `(a, b)` is, whatever `(u_k, v_k)`: each sample then has the density `p` over the disc,
//! reads the texel that contains it (nearest, as the shared pattern's samples do) with
//! weight `1 / (K p)`, and the estimate's expectation over seeds is `sum_p a_p f_p = Dr`
//! (`a_p` the area of texel `p` inside the disc), for every `K` and every pixel. The
//! samples of one pixel are not independent: they keep the set's stratification, which is
//! what lowers the variance.
//!
//! The sums then run in the planar or cube kernel's order ([`crate::gather::kernel`],
//! [`crate::gather::cube`]), with this pixel's offsets and weights in place of the
//! shared pattern's.

use std::f64::consts::PI;

use glam::Vec2;

use crate::gather::SamplePattern;
use crate::gather::bluenoise::BlueNoise;
use crate::gather::kernel::{LANES, PackedPattern};
use crate::random::uniform_f64;

/// The random stream of the rotation's first coordinate `a` (`hammersley`).
pub const STREAM_ROTATION_U: u64 = 16;
/// The random stream of the rotation's second coordinate `b` (`hammersley`).
pub const STREAM_ROTATION_V: u64 = 17;

/// The base-2 radical inverse `phi_2(k)`: the bits of `k` mirrored about the binary point,
/// exact in f64 (32 bits).
pub fn radical_inverse_2(k: u32) -> f64 {
    f64::from(k.reverse_bits()) * (1.0 / 4_294_967_296.0)
}

/// The 64-bit key of pixel `(i, j)` (`i` the column, `j` the row from the top) in the
/// random streams: `j 2^32 + i`, independent of the image's width.
pub fn pixel_key(pixel: [u32; 2]) -> u64 {
    (u64::from(pixel[1]) << 32) | u64::from(pixel[0])
}

/// Where a pixel's Cranley-Patterson rotation comes from.
#[derive(Clone, Debug)]
pub enum Rotation {
    /// Uniform random per pixel from the seed (`hammersley`).
    Random {
        /// The gather's seed.
        seed: u64,
    },
    /// The blue-noise texture, shifted by the seed (`blue-noise`).
    BlueNoise(BlueNoiseRotation),
}

impl Rotation {
    /// The rotation `(a, b)` in `[0, 1)^2` of `pixel` (`[i, j]`).
    pub fn of(&self, pixel: [u32; 2]) -> (f64, f64) {
        match self {
            Rotation::Random { seed } => {
                let key = pixel_key(pixel);
                (
                    uniform_f64(*seed, STREAM_ROTATION_U, key),
                    uniform_f64(*seed, STREAM_ROTATION_V, key),
                )
            }
            Rotation::BlueNoise(b) => b.of(pixel),
        }
    }
}

/// The random stream of the blue-noise texture's toroidal offset (index 0: columns, 1: rows).
pub const STREAM_BLUE_OFFSET: u64 = 18;
/// The random stream of the blue-noise values' shift (index 0: `a`, 1: `b`).
pub const STREAM_BLUE_SHIFT: u64 = 19;

/// A pixel's rotation from the tiled blue-noise texture `B` (two channels, side `T`):
///
/// ```text
/// a = frac(B_0((i + dx) mod T, (j + dy) mod T) + c_0)
/// b = frac(B_1((i + dx) mod T, (j + dy) mod T) + c_1)
/// ```
///
/// with the seed's toroidal offset `dx = floor(T uniform(seed, 18, 0))`,
/// `dy = floor(T uniform(seed, 18, 1))` and the seed's shift of the values
/// `c_0 = uniform(seed, 19, 0)`, `c_1 = uniform(seed, 19, 1)`. The shift keeps the
/// differences between neighbouring pixels' values (mod 1), hence the texture's blue-noise
/// spectrum, and makes each pixel's rotation exactly uniform on `[0, 1)^2` over seeds
/// (`frac(v + c)` is uniform for any `v` when `c` is): the estimator stays unbiased for
/// every pixel. The offset decorrelates the seeds' images.
#[derive(Clone, Debug)]
pub struct BlueNoiseRotation {
    texture: BlueNoise,
    offset: [usize; 2],
    shift: [f64; 2],
}

impl BlueNoiseRotation {
    /// The rotation of the texture shipped with the crate ([`BlueNoise::shipped`]) for
    /// `seed`.
    pub fn new(seed: u64) -> BlueNoiseRotation {
        BlueNoiseRotation::with_texture(BlueNoise::shipped(), seed)
    }

    /// The rotation of `texture` for `seed`.
    pub fn with_texture(texture: BlueNoise, seed: u64) -> BlueNoiseRotation {
        let side = texture.side();
        let cell = |index| {
            let u = uniform_f64(seed, STREAM_BLUE_OFFSET, index);
            ((u * side as f64) as usize).min(side.saturating_sub(1))
        };
        BlueNoiseRotation {
            offset: [cell(0), cell(1)],
            shift: [
                uniform_f64(seed, STREAM_BLUE_SHIFT, 0),
                uniform_f64(seed, STREAM_BLUE_SHIFT, 1),
            ],
            texture,
        }
    }

    /// The rotation `(a, b)` of `pixel` (`[i, j]`).
    pub fn of(&self, pixel: [u32; 2]) -> (f64, f64) {
        let side = self.texture.side();
        let i = (pixel[0] as usize % side + self.offset[0]) % side;
        let j = (pixel[1] as usize % side + self.offset[1]) % side;
        (
            wrap(self.texture.value(0, i, j) + self.shift[0]),
            wrap(self.texture.value(1, i, j) + self.shift[1]),
        )
    }
}

/// `frac(s)` for `s` in `[0, 2)`.
#[inline]
fn wrap(s: f64) -> f64 {
    if s >= 1.0 { s - 1.0 } else { s }
}

/// The Hammersley set of `K` samples in a disc of radius `R` texels, with the rotation that
/// turns it into each pixel's pattern.
#[derive(Clone, Debug)]
pub struct RotatedHammersley {
    /// `u_k = k / K`.
    u: Vec<f64>,
    /// `sin(2 pi phi_2(k))`.
    sin: Vec<f64>,
    /// `cos(2 pi phi_2(k))`.
    cos: Vec<f64>,
    radius: f64,
    /// `2 pi R^2 / K`: the weight per unit of `u'`.
    weight: f64,
    rotation: Rotation,
}

impl RotatedHammersley {
    /// `samples` points in the disc of radius `radius` texels, rotated by `rotation`.
    pub fn new(samples: u32, radius: f32, rotation: Rotation) -> RotatedHammersley {
        let k_total = f64::from(samples.max(1));
        let (sin, cos) = (0..samples)
            .map(|k| (2.0 * PI * radical_inverse_2(k)).sin_cos())
            .unzip();
        let radius = f64::from(radius);
        RotatedHammersley {
            u: (0..samples).map(|k| f64::from(k) / k_total).collect(),
            sin,
            cos,
            radius,
            weight: 2.0 * PI * radius * radius / k_total,
            rotation,
        }
    }

    /// The number of samples `K`.
    pub fn len(&self) -> usize {
        self.u.len()
    }

    /// The rotation of `pixel`.
    pub fn rotation(&self, pixel: [u32; 2]) -> (f64, f64) {
        self.rotation.of(pixel)
    }

    /// The pattern of the rotation `(a, b)`, padded to whole blocks of [`LANES`] with
    /// zero-weight samples, written into `out` (its buffers reused).
    pub fn packed_with(&self, (a, b): (f64, f64), out: &mut PackedPattern) {
        let n = self.len().div_ceil(LANES) * LANES;
        for v in [&mut out.ox, &mut out.oy, &mut out.w] {
            v.clear();
            v.resize(n, 0.0);
        }
        let (sb, cb) = (2.0 * PI * b).sin_cos();
        for k in 0..self.len() {
            let u = wrap(self.u[k] + a);
            let r = self.radius * u;
            let s = self.sin[k] * cb + self.cos[k] * sb;
            let c = self.cos[k] * cb - self.sin[k] * sb;
            out.ox[k] = (r * s) as f32;
            out.oy[k] = (r * c) as f32;
            out.w[k] = (self.weight * u) as f32;
        }
    }

    /// The pattern of `pixel`.
    pub fn packed(&self, pixel: [u32; 2]) -> PackedPattern {
        let mut out = PackedPattern {
            ox: Vec::new(),
            oy: Vec::new(),
            w: Vec::new(),
        };
        self.packed_with(self.rotation(pixel), &mut out);
        out
    }

    /// The unrotated set (`(a, b) = (0, 0)`) as a [`SamplePattern`]: `xi` holds
    /// `(u_k, phi_2(k))`, offsets and weights as above.
    pub fn base_pattern(&self) -> SamplePattern {
        let mut packed = PackedPattern {
            ox: Vec::new(),
            oy: Vec::new(),
            w: Vec::new(),
        };
        self.packed_with((0.0, 0.0), &mut packed);
        let k = self.len();
        SamplePattern {
            xi: (0..k)
                .map(|i| (self.u[i] as f32, radical_inverse_2(i as u32) as f32))
                .collect(),
            offsets: (0..k)
                .map(|i| Vec2::new(packed.ox[i], packed.oy[i]))
                .collect(),
            weights: packed.w[..k].to_vec(),
            radius_texels: self.radius as f32,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The radical inverse's exact values: the bits of `k` mirrored.
    #[test]
    fn radical_inverse_exact_values() {
        let expected = [
            (0, 0.0),
            (1, 0.5),
            (2, 0.25),
            (3, 0.75),
            (4, 0.125),
            (5, 0.625),
            (6, 0.375),
            (7, 0.875),
            (8, 0.0625),
            (11, 0.8125),
        ];
        for (k, v) in expected {
            assert_eq!(radical_inverse_2(k), v, "phi_2({k})");
        }
        assert_eq!(radical_inverse_2(u32::MAX), 1.0 - 2f64.powi(-32));
        // The first 2^m values are the multiples of 2^-m, each once.
        let mut first: Vec<f64> = (0..64).map(radical_inverse_2).collect();
        first.sort_by(f64::total_cmp);
        for (i, v) in first.iter().enumerate() {
            assert_eq!(*v, i as f64 / 64.0);
        }
    }

    /// The unrotated set: `u_k = k / K`, `v_k = phi_2(k)`, offsets at radius `R u_k` and
    /// angle `2 pi v_k`, weights `2 pi R^2 u_k / K` summing to `pi R^2 (1 - 1 / K)`.
    #[test]
    fn the_unrotated_set_is_hammersley() {
        let r = 12.5f32;
        let h = RotatedHammersley::new(8, r, Rotation::Random { seed: 0 });
        let p = h.base_pattern();
        assert_eq!(p.len(), 8);
        for (k, (&(u, v), o)) in p.xi.iter().zip(&p.offsets).enumerate() {
            assert_eq!(u, k as f32 / 8.0);
            assert_eq!(f64::from(v), radical_inverse_2(k as u32));
            let radius = f64::from(r) * f64::from(u);
            let angle = 2.0 * PI * f64::from(v);
            assert!((f64::from(o.x) - radius * angle.sin()).abs() < 1e-5);
            assert!((f64::from(o.y) - radius * angle.cos()).abs() < 1e-5);
            let w = 2.0 * PI * f64::from(r * r) * f64::from(u) / 8.0;
            assert!((f64::from(p.weights[k]) - w).abs() <= 1e-6 * w);
        }
        // Sample 2: u = 1/4, v = 1/4: radius R/4 at 90 degrees, along +s.
        assert!((p.offsets[2].x - r / 4.0).abs() < 1e-6 && p.offsets[2].y.abs() < 1e-6);
        let total: f64 = p.weights.iter().map(|&w| f64::from(w)).sum();
        assert!((total / (PI * f64::from(r * r) * (1.0 - 1.0 / 8.0)) - 1.0).abs() < 1e-6);
    }

    /// A rotation shifts both coordinates modulo one; offsets stay inside the disc.
    #[test]
    fn a_rotation_is_a_shift_modulo_one() {
        let r = 10.0f32;
        let h = RotatedHammersley::new(16, r, Rotation::Random { seed: 3 });
        let (a, b) = (0.8, 0.3);
        let mut packed = PackedPattern {
            ox: Vec::new(),
            oy: Vec::new(),
            w: Vec::new(),
        };
        h.packed_with((a, b), &mut packed);
        assert_eq!(packed.ox.len(), 16);
        for k in 0..16 {
            let u = (k as f64 / 16.0 + a).fract();
            let v = (radical_inverse_2(k) + b).fract();
            let radius = f64::from(r) * u;
            let angle = 2.0 * PI * v;
            let (ox, oy) = (
                f64::from(packed.ox[k as usize]),
                f64::from(packed.oy[k as usize]),
            );
            let w = 2.0 * PI * f64::from(r * r) * u / 16.0;
            assert!((f64::from(packed.w[k as usize]) - w).abs() <= 1e-6 * w);
            assert!((ox - radius * angle.sin()).abs() < 1e-5, "{k}");
            assert!((oy - radius * angle.cos()).abs() < 1e-5, "{k}");
            assert!(ox.hypot(oy) <= f64::from(r) * (1.0 + 1e-6));
        }
        // Padding to a whole block has zero weight.
        let h = RotatedHammersley::new(5, r, Rotation::Random { seed: 3 });
        h.packed_with((a, b), &mut packed);
        assert_eq!(packed.w.len(), LANES);
        assert!(packed.w[5..].iter().all(|&w| w == 0.0));
    }

    /// Rotations are a pure function of the seed and the pixel, and lie in `[0, 1)^2`.
    #[test]
    fn rotations_depend_on_seed_and_pixel_only() {
        let a = Rotation::Random { seed: 5 };
        assert_eq!(a.of([3, 7]), a.of([3, 7]));
        assert_ne!(a.of([3, 7]), a.of([7, 3]));
        assert_ne!(a.of([3, 7]), Rotation::Random { seed: 6 }.of([3, 7]));
        let b = Rotation::BlueNoise(BlueNoiseRotation::new(5));
        for pixel in [[0, 0], [63, 0], [64, 1], [1000, 2000]] {
            let (u, v) = b.of(pixel);
            assert!((0.0..1.0).contains(&u) && (0.0..1.0).contains(&v));
        }
        // The texture tiles: pixels one tile apart share their rotation.
        assert_eq!(b.of([5, 9]), b.of([5 + 64, 9 + 128]));
    }
}
