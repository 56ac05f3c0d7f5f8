//! A tiled blue-noise texture for the `blue-noise` estimator's per-pixel rotations.
//!
//! **What is shipped.** `bluenoise64.bin` beside this file: two channels of a `64 x 64`
//! texture, each a permutation of the ranks `0 .. 4095` (little-endian `u16`, channel 0
//! then channel 1, rows from the top, 16 KiB). The value of a texel of rank `r` is
//! `(r + 0.5) / 4096`: the 4096 values are evenly spaced in `[0, 1)`, and neighbouring
//! texels have distant values (little low-frequency energy: a blue-noise spectrum).
//!
//! **How it was made.** By [`void_and_cluster`] (Ulichney, "The void-and-cluster method for
//! dither array generation", SPIE 1993), this module's own code, with side 64, Gaussian
//! `sigma = 1.5` texels, and seeds 0 (channel 0) and 1 (channel 1); a test regenerates both
//! channels and checks them against the file byte for byte. The table is committed rather
//! than generated at run time because the generator's energies go through `exp`, whose
//! last bit may differ between C libraries: the shipped bytes are the same everywhere.
//!
//! The method, as implemented: the energy of texel `p` is `E(p) = sum_q exp(-|p - q|^2 /
//! (2 sigma^2))` over the set texels `q`, with toroidal distances (the texture tiles). An
//! initial set of `n / 10` texels (the first in the order of `hash3(seed, 0, index)`,
//! ties by index) is made uniform by moving, repeatedly, the set texel of highest energy
//! (the tightest cluster) to the empty texel of lowest energy (the largest void), until the
//! one removed is the one put back. From that prototype, phase 1 removes the tightest
//! clusters one by one, giving them the ranks `m - 1` down to `0` (`m` the prototype's
//! size); phases 2 and 3 fill the largest voids one by one with the ranks `m .. n - 1`
//! (with a toroidal kernel, the tightest cluster of empty texels is the largest void of the
//! set ones, so Ulichney's third phase is the second's continuation). Ties go to the lowest
//! texel index; energies are f64, updated incrementally.

use crate::random::hash3;

/// The shipped table (see the module documentation).
const SHIPPED: &[u8; 2 * 64 * 64 * 2] = include_bytes!("bluenoise64.bin");

/// The side of the shipped texture, in texels.
pub const SIDE: usize = 64;

/// The Gaussian's standard deviation used to make the shipped texture, texels.
#[cfg_attr(not(test), allow(dead_code))] // the generator's test regenerates the table
pub const SIGMA: f64 = 1.5;

/// A tiled blue-noise texture of two channels, each a permutation of the ranks
/// `0 .. side^2`.
#[derive(Clone, Debug, PartialEq)]
pub struct BlueNoise {
    side: usize,
    ranks: [Vec<u16>; 2],
}

impl BlueNoise {
    /// The texture shipped with the crate (`bluenoise64.bin`).
    pub fn shipped() -> BlueNoise {
        let n = SIDE * SIDE;
        let channel = |c: usize| -> Vec<u16> {
            SHIPPED[2 * n * c..2 * n * (c + 1)]
                .chunks_exact(2)
                .map(|b| u16::from_le_bytes([b[0], b[1]]))
                .collect()
        };
        BlueNoise {
            side: SIDE,
            ranks: [channel(0), channel(1)],
        }
    }

    /// A texture from two channels of ranks, each `side^2` long, rows from the top, or
    /// `None` when a channel has another length or `side^2` exceeds `u16`'s range.
    pub fn from_ranks(side: usize, ranks: [Vec<u16>; 2]) -> Option<BlueNoise> {
        let n = side * side;
        (n > 0 && n <= 1 << 16 && ranks.iter().all(|r| r.len() == n))
            .then_some(BlueNoise { side, ranks })
    }

    /// The side in texels.
    pub fn side(&self) -> usize {
        self.side
    }

    /// The ranks of `channel` (0 or 1), rows from the top.
    pub fn ranks(&self, channel: usize) -> &[u16] {
        &self.ranks[channel]
    }

    /// The value `(rank + 0.5) / side^2` of texel `(i, j)` (`i < side`, `j < side`) of
    /// `channel`.
    pub fn value(&self, channel: usize, i: usize, j: usize) -> f64 {
        let n = (self.side * self.side) as f64;
        (f64::from(self.ranks[channel][j * self.side + i]) + 0.5) / n
    }

    /// The texture's bytes in the shipped file's format.
    pub fn to_bytes(&self) -> Vec<u8> {
        self.ranks
            .iter()
            .flat_map(|r| r.iter().flat_map(|v| v.to_le_bytes()))
            .collect()
    }
}

/// The void-and-cluster ranks of a `side x side` texture (`side^2 <= 65536`) with a
/// Gaussian of standard deviation `sigma` texels, from `seed` (see the module
/// documentation). Row-major, rows from the top; a permutation of `0 .. side^2`.
#[cfg_attr(not(test), allow(dead_code))] // run by the test that regenerates the table
pub fn void_and_cluster(side: usize, sigma: f64, seed: u64) -> Vec<u16> {
    let n = side * side;
    assert!(n > 0 && n <= 1 << 16, "side {side} out of range");
    // The toroidal kernel by offset (dx, dy), both mod side.
    let kernel: Vec<f64> = (0..n)
        .map(|k| {
            let (dx, dy) = (k % side, k / side);
            let dx = dx.min(side - dx) as f64;
            let dy = dy.min(side - dy) as f64;
            (-(dx * dx + dy * dy) / (2.0 * sigma * sigma)).exp()
        })
        .collect();
    let mut set = vec![false; n];
    let mut energy = vec![0f64; n];
    let update = |energy: &mut [f64], q: usize, sign: f64| {
        let (qx, qy) = (q % side, q / side);
        for (p, e) in energy.iter_mut().enumerate() {
            let (px, py) = (p % side, p / side);
            let dx = (px + side - qx) % side;
            let dy = (py + side - qy) % side;
            *e += sign * kernel[dy * side + dx];
        }
    };
    // The tightest cluster (highest energy among set texels) or the largest void (lowest
    // energy among empty ones); ties to the lowest index.
    let tightest = |set: &[bool], energy: &[f64]| -> usize {
        let mut best = usize::MAX;
        for p in 0..n {
            if set[p] && (best == usize::MAX || energy[p] > energy[best]) {
                best = p;
            }
        }
        best
    };
    let largest_void = |set: &[bool], energy: &[f64]| -> usize {
        let mut best = usize::MAX;
        for p in 0..n {
            if !set[p] && (best == usize::MAX || energy[p] < energy[best]) {
                best = p;
            }
        }
        best
    };
    // The initial set.
    let m = (n / 10).max(1);
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by_key(|&p| (hash3(seed, 0, p as u64), p));
    for &p in &order[..m] {
        set[p] = true;
        update(&mut energy, p, 1.0);
    }
    // The prototype: move tightest clusters into largest voids until stable.
    for _ in 0..n {
        let c = tightest(&set, &energy);
        set[c] = false;
        update(&mut energy, c, -1.0);
        let v = largest_void(&set, &energy);
        set[v] = true;
        update(&mut energy, v, 1.0);
        if v == c {
            break;
        }
    }
    let mut ranks = vec![0u16; n];
    // Phase 1: remove the tightest clusters, ranks m - 1 down to 0.
    let (mut set1, mut energy1) = (set.clone(), energy.clone());
    for rank in (0..m).rev() {
        let c = tightest(&set1, &energy1);
        set1[c] = false;
        update(&mut energy1, c, -1.0);
        ranks[c] = rank as u16;
    }
    // Phases 2 and 3: fill the largest voids, ranks m .. n - 1.
    for rank in m..n {
        let v = largest_void(&set, &energy);
        set[v] = true;
        update(&mut energy, v, 1.0);
        ranks[v] = rank as u16;
    }
    ranks
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each channel is a permutation of the ranks: its values are evenly spaced in [0, 1).
    #[test]
    fn each_channel_is_a_permutation() {
        let b = BlueNoise::shipped();
        for c in 0..2 {
            let mut r = b.ranks(c).to_vec();
            r.sort_unstable();
            assert!(r.iter().enumerate().all(|(i, &v)| v as usize == i));
        }
        assert_ne!(b.ranks(0), b.ranks(1));
        assert_eq!(b.value(0, 0, 0), (f64::from(b.ranks(0)[0]) + 0.5) / 4096.0);
    }

    /// The power spectrum's low frequencies hold little energy: for white noise (any
    /// random permutation) each frequency's expected power is the variance times `n`; the
    /// texture's mean power over the frequencies `0 < |f| <= 8` (of 64) is below a tenth
    /// of that (a deterministic check of deterministic data).
    #[test]
    fn the_spectrum_is_blue() {
        let b = BlueNoise::shipped();
        let side = b.side();
        let n = side * side;
        for c in 0..2 {
            let v: Vec<f64> = (0..n)
                .map(|k| b.value(c, k % side, k / side) - 0.5)
                .collect();
            let variance = v.iter().map(|x| x * x).sum::<f64>() / n as f64;
            let (mut power, mut count) = (0f64, 0usize);
            for fy in -8i32..=8 {
                for fx in -8i32..=8 {
                    let f2 = fx * fx + fy * fy;
                    if f2 == 0 || f2 > 64 {
                        continue;
                    }
                    let (mut re, mut im) = (0f64, 0f64);
                    for (k, x) in v.iter().enumerate() {
                        let phase = 2.0
                            * std::f64::consts::PI
                            * (f64::from(fx) * (k % side) as f64
                                + f64::from(fy) * (k / side) as f64)
                            / side as f64;
                        re += x * phase.cos();
                        im -= x * phase.sin();
                    }
                    power += re * re + im * im;
                    count += 1;
                }
            }
            let ratio = power / count as f64 / (variance * n as f64);
            assert!(
                ratio < 0.1,
                "channel {c}: low-frequency power {ratio} of white noise's"
            );
        }
    }

    /// The shipped file is what the generator makes (see the module documentation). On a
    /// mismatch the generated table is written beside the target directory's temporary
    /// files, and the message names it.
    #[test]
    fn the_shipped_table_is_the_generators() {
        let made = BlueNoise::from_ranks(
            SIDE,
            [
                void_and_cluster(SIDE, SIGMA, 0),
                void_and_cluster(SIDE, SIGMA, 1),
            ],
        )
        .expect("64 x 64");
        if made != BlueNoise::shipped() {
            let path = std::env::temp_dir().join("bluenoise64.bin");
            std::fs::write(&path, made.to_bytes()).expect("write the generated table");
            panic!(
                "src/gather/bluenoise64.bin differs from void_and_cluster's output, written to {}",
                path.display()
            );
        }
    }
}
