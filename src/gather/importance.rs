//! Importance sampling of the whole map by reflected flux (`flux-importance`): texels drawn
//! from an alias table, weighted by the inverse of their exact probability.
//!
//! **The distribution.** Over the map's covered texels, texel `p` has the importance
//! `w_p = Phi_p,R + Phi_p,G + Phi_p,B` (the sum of the three channels of its reflected
//! flux, so that no channel is under-sampled relative to the others), and texels with
//! `w_p = 0` are left out (they contribute nothing). An alias table (Vose, "A linear
//! algorithm for generating random numbers with a given distribution", IEEE TSE 1991) over
//! the remaining `n` texels, in ascending texel order, draws texel `p` with probability
//! `P_p`, computed from the table itself ([`AliasTable::probabilities`]):
//! `P_i = (q_i + sum_{j : alias_j = i} (1 - q_j)) / n`, `q_j` column `j`'s threshold. That is
//! `w_p / sum w` up to the rounding of building the table (f64), and it is the probability
//! the weights use, so the estimator's expectation is exact for the table as built. The
//! table is built once per RSM (per light), not per pixel, and stored as one 64-byte line
//! per column (threshold, alias, the column's texel and the inverse of its probability), so
//! that a draw reads one line, or two when it takes the alias.
//!
//! **The draw.** A number `u` in `[0, 1)` gives the column `i = floor(n u)` and
//! `v = n u - i`; the draw is `i` if `v < q_i`, else `alias_i`.
//!
//! **The estimator.** Pixel `(i, j)` draws `K` texels with the jittered-stratified numbers
//! `u_k = (k + xi_k) / K`, `xi_k = uniform(s, 0, k)` and `s = hash3(seed, 20, key)`,
//! `key = j 2^32 + i` ([`crate::random`]): each `u_k` is uniform on `[0, 1)`, and together
//! they stratify the columns (never worse than independent draws). With `p_k` the texel of
//! draw `k`,
//!
//! ```text
//! E(x) = 1/K sum_k Phi_{p_k} / pi * G(x, n, x_{p_k}, n_{p_k}) / P_{p_k}
//! ```
//!
//! whose expectation is `sum_p Phi_p / pi * G = D` (the exhaustive sum over the map), for
//! every receiver: no disc, so neither truncation nor a projection is needed (a receiver
//! behind a spot light's map plane is gathered too). `G` is [`crate::transfer`]'s factor
//! in f32 (the singularity guard and coincident rule included); each term
//! `f64(G) * f64(Phi / pi) * (1 / P)` is added in f64 in draw order, and the sum is
//! divided by `K` at the end. A map of one bright texel is drawn with probability 1 by every
//! sample: the estimate is then that texel's exact contribution, with no variance.

use glam::Vec3;

use crate::gather::RsmPlanes;
use crate::random::{hash3, uniform_f64};
use crate::transfer::geometry_term;

/// The random stream of a pixel's sub-seed.
pub const STREAM_PIXEL: u64 = 20;

/// Walker's alias table in Vose's construction: `n` columns, each a threshold `q_i` and an
/// alias.
#[derive(Clone, Debug, PartialEq)]
pub struct AliasTable {
    threshold: Vec<f64>,
    alias: Vec<u32>,
}

impl AliasTable {
    /// The table of the distribution proportional to `weights`, or `None` when there is no
    /// weight, more than `u32::MAX` of them, or one is negative or not finite, or they sum
    /// to zero.
    ///
    /// Vose's construction, in f64: the scaled weights `n w_i / sum w` (the sum in index
    /// order) are split into `small` (< 1) and `large` (>= 1) stacks, pushed in index order;
    /// while both hold columns, the last small column `l` gets its own value as threshold
    /// and the last large column `g` as alias, and `g`'s value becomes `(g + l) - 1`, moving
    /// to `small` if below 1. Columns left in either stack (rounding leftovers) get
    /// threshold 1.
    pub fn new(weights: &[f64]) -> Option<AliasTable> {
        let n = weights.len();
        if n == 0 || n > u32::MAX as usize || weights.iter().any(|w| !(w.is_finite() && *w >= 0.0))
        {
            return None;
        }
        let total: f64 = weights.iter().sum();
        if !(total > 0.0 && total.is_finite()) {
            return None;
        }
        let scale = n as f64 / total;
        let mut q: Vec<f64> = weights.iter().map(|w| w * scale).collect();
        let mut threshold = vec![1.0; n];
        let mut alias: Vec<u32> = (0..n as u32).collect();
        let (mut small, mut large): (Vec<usize>, Vec<usize>) = (0..n).partition(|&i| q[i] < 1.0);
        while let (Some(&l), Some(&g)) = (small.last(), large.last()) {
            small.pop();
            large.pop();
            threshold[l] = q[l];
            alias[l] = g as u32;
            q[g] = (q[g] + q[l]) - 1.0;
            if q[g] < 1.0 {
                small.push(g);
            } else {
                large.push(g);
            }
        }
        Some(AliasTable { threshold, alias })
    }

    /// The number of columns `n`.
    pub fn len(&self) -> usize {
        self.threshold.len()
    }

    /// The index drawn by `u` in `[0, 1)` (see the module documentation).
    /// (The gather draws through the packed columns; this is their twin in the tests.)
    #[cfg_attr(not(test), allow(dead_code))]
    #[inline]
    pub fn sample(&self, u: f64) -> usize {
        let n = self.threshold.len();
        let x = u * n as f64;
        let i = (x as usize).min(n - 1);
        let v = x - i as f64;
        if v < self.threshold[i] {
            i
        } else {
            self.alias[i] as usize
        }
    }

    /// The probability of each index under [`AliasTable::sample`] with `u` uniform:
    /// `(q_i + sum_{j : alias_j = i} (1 - q_j)) / n`, summed in f64 in column order.
    pub fn probabilities(&self) -> Vec<f64> {
        let n = self.threshold.len();
        let mut p = self.threshold.clone();
        for (j, &a) in self.alias.iter().enumerate() {
            if a as usize != j {
                p[a as usize] += 1.0 - self.threshold[j];
            }
        }
        p.iter().map(|v| v / n as f64).collect()
    }
}

/// One column of the flux-importance sampler in one 64-byte line: the alias table's
/// threshold and alias, and the column's own texel with the inverse of its probability, so
/// that a draw reads one line (two when it takes the alias).
#[repr(C, align(64))]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Column {
    threshold: f64,
    inverse_probability: f64,
    alias: u32,
    texel: u32,
    position: [f32; 3],
    normal: [f32; 3],
    flux_over_pi: [f32; 3],
}

/// The flux-importance sampler of one RSM: per column of the alias table, its threshold,
/// alias, texel and the inverse of the texel's probability.
#[derive(Clone, Debug)]
pub struct FluxImportance {
    columns: Vec<Column>,
}

impl FluxImportance {
    /// The sampler of `planes`' covered texels (none to draw from when every texel's flux is
    /// zero: the estimate is then zero, as `D` is).
    pub fn new(planes: &RsmPlanes) -> FluxImportance {
        let mut texel = Vec::new();
        let mut weights = Vec::new();
        for &k in &planes.covered {
            let k = k as usize;
            let w = f64::from(planes.flux_over_pi[0][k])
                + f64::from(planes.flux_over_pi[1][k])
                + f64::from(planes.flux_over_pi[2][k]);
            if w > 0.0 {
                texel.push(k as u32);
                weights.push(w);
            }
        }
        let Some(table) = AliasTable::new(&weights) else {
            return FluxImportance {
                columns: Vec::new(),
            };
        };
        let probabilities = table.probabilities();
        let columns = (0..table.len())
            .map(|i| {
                let k = texel[i] as usize;
                let t = &planes.packed[k];
                Column {
                    threshold: table.threshold[i],
                    inverse_probability: 1.0 / probabilities[i],
                    alias: table.alias[i],
                    texel: texel[i],
                    position: t.position,
                    normal: t.normal,
                    flux_over_pi: t.flux_over_pi,
                }
            })
            .collect();
        FluxImportance { columns }
    }

    /// Each drawable texel's index and its probability `P`, in column order.
    pub fn distribution(&self) -> Vec<(u32, f64)> {
        self.columns
            .iter()
            .map(|c| (c.texel, 1.0 / c.inverse_probability))
            .collect()
    }

    /// The column drawn by `u` in `[0, 1)`: [`AliasTable::sample`] on the packed columns
    /// (needs a column).
    #[inline]
    fn column(&self, u: f64) -> &Column {
        let n = self.columns.len();
        let at = u * n as f64;
        let i = (at as usize).min(n - 1);
        let v = at - i as f64;
        let home = &self.columns[i];
        if v < home.threshold {
            home
        } else {
            &self.columns[home.alias as usize]
        }
    }

    /// The irradiance estimate `E(x)` (W/m^2) of the pixel with key `key` at receiver `x`
    /// with normal `n`, from `samples` draws with `seed` (see the module documentation).
    pub fn irradiance(
        &self,
        seed: u64,
        samples: u32,
        key: u64,
        x: Vec3,
        n: Vec3,
        min_distance_sq: f32,
    ) -> Vec3 {
        let columns = self.columns.len();
        if columns == 0 || samples == 0 {
            return Vec3::ZERO;
        }
        let sub = hash3(seed, STREAM_PIXEL, key);
        let mut sum = [0f64; 3];
        for k in 0..samples {
            let xi = uniform_f64(sub, 0, u64::from(k));
            let u = ((f64::from(k) + xi) / f64::from(samples)).min(1.0 - f64::EPSILON / 2.0);
            let c = self.column(u);
            let g = geometry_term(
                x,
                n,
                Vec3::from_array(c.position),
                Vec3::from_array(c.normal),
                min_distance_sq,
            );
            if g == 0.0 {
                continue;
            }
            let wg = f64::from(g) * c.inverse_probability;
            for (s, f) in sum.iter_mut().zip(c.flux_over_pi) {
                *s += wg * f64::from(f);
            }
        }
        let k = f64::from(samples);
        Vec3::new(
            (sum[0] / k) as f32,
            (sum[1] / k) as f32,
            (sum[2] / k) as f32,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Dyadic weights make every step of Vose's construction exact: the table's
    /// probabilities are the weights over their sum, exactly, and a regular grid of `u`
    /// draws each index exactly that often.
    #[test]
    fn the_alias_table_reproduces_dyadic_weights_exactly() {
        let weights = [1.0, 2.0, 3.0, 2.0, 0.0, 4.0, 1.5, 2.5];
        let total: f64 = weights.iter().sum();
        let t = AliasTable::new(&weights).expect("a table");
        let p = t.probabilities();
        for (w, p) in weights.iter().zip(&p) {
            assert_eq!(*p, w / total);
        }
        // u on the grid (m + 0.5) / M, M = n * 64: each column sees 64 values of v.
        let m = weights.len() * 64;
        let mut counts = vec![0usize; weights.len()];
        for i in 0..m {
            counts[t.sample((i as f64 + 0.5) / m as f64)] += 1;
        }
        for (c, p) in counts.iter().zip(&p) {
            assert_eq!(*c as f64, p * m as f64);
        }
    }

    /// Arbitrary weights: the table's probabilities are the normalised weights to f64
    /// rounding, sum to one, and a zero weight is never drawn.
    #[test]
    fn the_alias_table_matches_arbitrary_weights() {
        let weights: Vec<f64> = (0..1000)
            .map(|k| {
                if k % 7 == 3 {
                    0.0
                } else {
                    uniform_f64(9, 0, k).powi(3) * 1e-3
                }
            })
            .collect();
        let total: f64 = weights.iter().sum();
        let t = AliasTable::new(&weights).expect("a table");
        let p = t.probabilities();
        let sum: f64 = p.iter().sum();
        assert!((sum - 1.0).abs() < 1e-12, "{sum}");
        for (w, p) in weights.iter().zip(&p) {
            assert!(
                (p - w / total).abs() <= 1e-12 * (w / total) + 1e-15,
                "{p} vs {}",
                w / total
            );
        }
        for i in 0..100_000 {
            let k = t.sample(uniform_f64(4, 0, i));
            assert!(weights[k] > 0.0);
        }
    }

    /// The sampler's packed columns draw what the alias table draws, with the table's
    /// probabilities, texels and data.
    #[test]
    fn the_packed_columns_are_the_alias_table() {
        let n = 5usize;
        let flux: Vec<f32> = (0..n * n).map(|k| [0.0, 0.5, 2.0, 0.25][k % 4]).collect();
        let mut planes = RsmPlanes {
            size: n as u32,
            position: [
                (0..n * n).map(|k| k as f32).collect(),
                vec![1.0; n * n],
                vec![2.0; n * n],
            ],
            normal: [vec![0.0; n * n], vec![1.0; n * n], vec![0.0; n * n]],
            flux_over_pi: [flux.clone(), flux.clone(), flux],
            covered: (0..(n * n) as u32).filter(|k| k % 3 != 0).collect(),
            packed: Vec::new(),
        };
        planes.pack();
        let sampler = FluxImportance::new(&planes);
        let drawable: Vec<u32> = planes
            .covered
            .iter()
            .copied()
            .filter(|&k| planes.flux_over_pi[0][k as usize] > 0.0)
            .collect();
        let weights: Vec<f64> = drawable
            .iter()
            .map(|&k| 3.0 * f64::from(planes.flux_over_pi[0][k as usize]))
            .collect();
        let table = AliasTable::new(&weights).expect("a table");
        let p = table.probabilities();
        let d = sampler.distribution();
        assert_eq!(d.len(), drawable.len());
        for (i, &(k, q)) in d.iter().enumerate() {
            assert_eq!(k, drawable[i]);
            assert!((q - p[i]).abs() <= 1e-15, "{q} vs {}", p[i]);
        }
        for m in 0..10_000 {
            let u = uniform_f64(2, 0, m);
            let c = sampler.column(u);
            let t = table.sample(u);
            assert_eq!(c.texel, drawable[t]);
            assert_eq!(c.position, planes.packed[drawable[t] as usize].position);
        }
    }

    #[test]
    fn degenerate_weights_have_no_table() {
        assert!(AliasTable::new(&[]).is_none());
        assert!(AliasTable::new(&[0.0, 0.0]).is_none());
        assert!(AliasTable::new(&[1.0, -1.0]).is_none());
        assert!(AliasTable::new(&[1.0, f64::NAN]).is_none());
        assert!(AliasTable::new(&[f64::INFINITY]).is_none());
        let one = AliasTable::new(&[0.0, 5.0, 0.0]).expect("a table");
        assert_eq!(one.probabilities(), vec![0.0, 1.0, 0.0]);
        for u in [0.0, 0.1, 0.5, 0.999_999] {
            assert_eq!(one.sample(u), 1);
        }
    }
}
