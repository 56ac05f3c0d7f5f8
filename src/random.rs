//! Counter-based random numbers: every value is a pure function of `(seed, stream, index)`.
//!
//! There is no generator state to carry between pixels or threads, so results are
//! bit-identical for any thread count and any work order (`docs/definitions.md`, conventions). The mixer
//! is SplitMix64's finaliser applied to a combination of the three inputs.

/// A 64-bit hash of `(seed, stream, index)` with good avalanche behaviour.
pub fn hash3(seed: u64, stream: u64, index: u64) -> u64 {
    let mut z = seed
        .wrapping_mul(0x9E37_79B9_7F4A_7C15)
        .wrapping_add(stream.wrapping_mul(0xD1B5_4A32_D192_ED03))
        .wrapping_add(index.wrapping_mul(0x8CB9_2BA7_2F3D_8DD7))
        .wrapping_add(0x2545_F491_4F6C_DD1D);
    z = mix(z);
    mix(z ^ seed.rotate_left(32))
}

fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A uniform `f32` in `[0, 1)` (24 random bits) from `(seed, stream, index)`.
pub fn uniform_f32(seed: u64, stream: u64, index: u64) -> f32 {
    (hash3(seed, stream, index) >> 40) as f32 * (1.0 / (1u64 << 24) as f32)
}

/// A uniform `f64` in `[0, 1)` (53 random bits) from `(seed, stream, index)`.
pub fn uniform_f64(seed: u64, stream: u64, index: u64) -> f64 {
    (hash3(seed, stream, index) >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uniform_values_lie_in_the_unit_interval_and_have_the_right_moments() {
        let n = 100_000;
        let (mut s1, mut s2) = (0f64, 0f64);
        for i in 0..n {
            let u = uniform_f32(7, 3, i);
            assert!((0.0..1.0).contains(&u));
            s1 += f64::from(u);
            s2 += f64::from(u) * f64::from(u);
        }
        let mean = s1 / n as f64;
        let var = s2 / n as f64 - mean * mean;
        // Standard error of the mean of U(0,1) over 1e5 samples is 0.29/316 = 9.1e-4; 5 sigma.
        assert!((mean - 0.5).abs() < 5.0 * 9.2e-4, "mean {mean}");
        assert!((var - 1.0 / 12.0).abs() < 2e-3, "var {var}");
    }

    #[test]
    fn streams_and_seeds_are_independent() {
        // Correlation between two streams over 1e5 values: standard error 1/sqrt(n) = 3.2e-3.
        let n = 100_000;
        let mut c = 0f64;
        for i in 0..n {
            let a = f64::from(uniform_f32(1, 0, i)) - 0.5;
            let b = f64::from(uniform_f32(2, 0, i)) - 0.5;
            c += a * b;
        }
        let corr = c / n as f64 * 12.0;
        assert!(corr.abs() < 5.0 * 3.2e-3, "correlation {corr}");
        assert_ne!(hash3(0, 0, 1), hash3(0, 1, 0));
        assert_ne!(hash3(1, 0, 0), hash3(0, 0, 1));
    }
}
