//! Calibration of `rsm conform` (release mode, fixed seeds): correct implementations with
//! their own patterns pass in at least 99 of 100 seeds, and planted bugs fail in at least
//! 99 of 100, on the Cornell box at 160x120 pixels with a 128^2 RSM (disc radius 12.8
//! texels). The expectation and variance are computed once per scene; only the candidate
//! frames (from the independent test sampler) change with the seed. The measured rates are
//! printed (and recorded in docs/conformance.md).
//!
//! `RSM_CALIBRATION_SEEDS` overrides the number of seeds (for exploration only; the
//! assertions scale with it).

#[path = "conform_sampler/mod.rs"]
mod sampler;

use std::sync::OnceLock;

use glam::Vec3;
use rsm_reference::conform::{
    self, ConformInput, Density, PatternSharing, PixelMoments, SampledEstimator, TestOptions,
};
use rsm_reference::progress::Progress;
use rsm_reference::render;
use rsm_reference::scene::{Light, file};
use rsm_reference::settings::Estimator;

use sampler::{Bug, Pattern, Warp};

fn seeds() -> u64 {
    std::env::var("RSM_CALIBRATION_SEEDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(100)
}

/// The calibration scene: the built-in Cornell box at 160x120, a 128^2 RSM, `r_max` 0.1,
/// with the spot's intensity times `scale`.
fn scene_input(scale: f32) -> ConformInput {
    let (mut scene, mut settings) = file::builtin_cornell().unwrap();
    scene.camera.width = 160;
    scene.camera.height = 120;
    settings.rsm.size = 128;
    settings.gather.estimator = Estimator::ExhaustiveDisc;
    for light in &mut scene.lights {
        if let Light::Spot(s) = light {
            s.intensity *= scale;
        }
    }
    let frame = render::render(&scene, &settings, &Progress::none()).unwrap();
    ConformInput::from_frame(&settings, &frame)
}

/// The bright scene (intensity x 30: the brightest indirect pixels exceed 1, so that a
/// clamp to [0, 1] has something to clamp) and its moments for both densities.
fn bright() -> &'static (ConformInput, PixelMoments, PixelMoments) {
    static S: OnceLock<(ConformInput, PixelMoments, PixelMoments)> = OnceLock::new();
    S.get_or_init(|| {
        let input = scene_input(30.0);
        let u = conform::pixel_moments(&input, SampledEstimator::Unbiased, Density::UniformDisc);
        let p = conform::pixel_moments(&input, SampledEstimator::Unbiased, Density::Polar);
        (input, u, p)
    })
}

#[derive(Clone, Copy, Debug)]
struct Case {
    name: &'static str,
    pattern: Pattern,
    warp: Warp,
    samples: u32,
    frames: u64,
    bug: Bug,
}

/// How many of `seeds()` seeds pass.
fn passes(input: &ConformInput, uniform: &PixelMoments, polar: &PixelMoments, case: Case) -> u64 {
    let moments = match case.warp {
        Warp::UniformDisc => uniform,
        Warp::Polar => polar,
    };
    let options = TestOptions {
        samples: case.samples,
        pattern: if case.pattern == Pattern::Shared {
            PatternSharing::Shared
        } else {
            PatternSharing::PerPixel
        },
        ..TestOptions::default()
    };
    let mut pass = 0;
    for seed in 0..seeds() {
        let frames: Vec<_> = (0..case.frames)
            .map(|f| {
                let s = 1 + seed * 1000 + f;
                sampler::frame(input, case.pattern, case.warp, case.samples, s, case.bug)
            })
            .collect();
        let o = conform::evaluate(moments, &frames, &options);
        if o.passed() {
            pass += 1;
        }
    }
    println!(
        "{:<44} {:>4} samples x {} frame(s): passes {pass} / {}",
        case.name,
        case.samples,
        case.frames,
        seeds()
    );
    pass
}

fn correct_cases(samples: u32) -> Vec<Case> {
    let case = |name, pattern, frames| Case {
        name,
        pattern,
        warp: Warp::UniformDisc,
        samples,
        frames,
        bug: Bug::None,
    };
    vec![
        case("(a) i.i.d. uniform over the disc", Pattern::Iid, 1),
        case(
            "(b) Hammersley, per-pixel rotation",
            Pattern::HammersleyRotated,
            1,
        ),
        case(
            "(c) 4 accumulated frames of (b)",
            Pattern::HammersleyRotated,
            4,
        ),
        case("(d) one pattern shared by all pixels", Pattern::Shared, 1),
    ]
}

#[test]
#[ignore = "slow: release"]
fn correct_implementations_pass_in_99_of_100_seeds_at_400_samples() {
    let (input, u, p) = bright();
    for case in correct_cases(400) {
        let n = passes(input, u, p, case);
        assert!(n * 100 >= 99 * seeds(), "{}: {n}", case.name);
    }
}

#[test]
#[ignore = "slow: release"]
fn correct_implementations_pass_in_99_of_100_seeds_at_8_samples() {
    let (input, u, p) = bright();
    let mut cases = correct_cases(8);
    // The polar pattern too, with its own density.
    cases.push(Case {
        name: "(a') i.i.d. polar pattern",
        warp: Warp::Polar,
        ..cases[0]
    });
    for case in cases {
        let n = passes(input, u, p, case);
        assert!(n * 100 >= 99 * seeds(), "{}: {n}", case.name);
    }
}

#[test]
#[ignore = "slow: release"]
fn planted_bugs_fail_in_99_of_100_seeds_at_400_samples() {
    let (input, u, p) = bright();
    let bug = |name, warp, bug| Case {
        name,
        pattern: Pattern::Iid,
        warp,
        samples: 400,
        frames: 1,
        bug,
    };
    let cases = [
        bug("missing 1/pi", Warp::UniformDisc, Bug::MissingInvPi),
        bug(
            "missing disc-area normalisation",
            Warp::UniformDisc,
            Bug::MissingDiscArea,
        ),
        bug(
            "xi1^2 weights claiming unbiased",
            Warp::Polar,
            Bug::PaperWeights,
        ),
        bug(
            "receiver cosine not clamped",
            Warp::UniformDisc,
            Bug::UnclampedReceiverCosine,
        ),
        bug(
            "output clamped to [0, 1]",
            Warp::UniformDisc,
            Bug::ClampedOutput,
        ),
        bug("half-texel offset", Warp::UniformDisc, Bug::HalfTexel),
        bug(
            "uniform 2% scale error",
            Warp::UniformDisc,
            Bug::Scale(1.02),
        ),
    ];
    let mut failures = Vec::new();
    for case in cases {
        let n = passes(input, u, p, case);
        if (seeds() - n) * 100 < 99 * seeds() {
            failures.push((case.name, n));
        }
    }
    assert!(
        failures.is_empty(),
        "bugs that passed too often: {failures:?}"
    );
}

#[test]
#[ignore = "slow: release"]
fn the_frames_a_half_percent_scale_error_needs() {
    // The global test's standard error of one frame, measured on a correct frame, gives the
    // frames F for which a 0.5% error is caught with 99% power at the global level:
    // F = ((z_{alpha/4} + z_{0.01}) se_1 / 0.005)^2.
    let (input, u, _) = bright();
    let one = sampler::frame(input, Pattern::Iid, Warp::UniformDisc, 400, 7, Bug::None);
    let o = conform::evaluate(
        u,
        &[one],
        &TestOptions {
            samples: 400,
            ..TestOptions::default()
        },
    );
    let se1 = o.global.standard_error;
    let z = rsm_reference::testing::normal_quantile_upper(0.01 / 4.0)
        + rsm_reference::testing::normal_quantile_upper(0.01);
    let frames = ((z * se1 / 0.005).powi(2)).ceil().max(1.0) as u64;
    println!("one frame: global standard error {se1:.3e}; a 0.5% error needs {frames} frame(s)");
    let case = Case {
        name: "uniform 0.5% scale error",
        pattern: Pattern::Iid,
        warp: Warp::UniformDisc,
        samples: 400,
        frames,
        bug: Bug::Scale(1.005),
    };
    let s = seeds().min(20);
    let mut fail = 0;
    for seed in 0..s {
        let f: Vec<_> = (0..frames)
            .map(|k| {
                sampler::frame(
                    input,
                    case.pattern,
                    case.warp,
                    400,
                    77 + seed * 100 + k,
                    case.bug,
                )
            })
            .collect();
        let o = conform::evaluate(
            u,
            &f,
            &TestOptions {
                samples: 400,
                ..TestOptions::default()
            },
        );
        fail += u64::from(!o.passed());
    }
    println!("0.5% scale error with {frames} frame(s): fails {fail} / {s}");
    assert!(fail * 10 >= 9 * s);
    let _ = Vec3::ZERO;
}

#[test]
#[ignore = "slow: release"]
fn flux_stored_as_f16_moves_the_expectation_below_what_any_frame_resolves() {
    // IEEE half floats round each texel's flux to nearest (relative error <= 2^-11, of
    // either sign), so the expectation barely moves: the effect, computed exactly from the
    // rounded flux, against one frame's global standard error. Also measured: how often
    // such a candidate passes (it should, at about the level alpha: it is not
    // distinguishable from a correct one by its distribution).
    let (input, u, p) = bright();
    let mut rounded = input.clone();
    let pi = std::f32::consts::PI;
    for light in &mut rounded.lights {
        for f in &mut light.flux_over_pi {
            let flux = *f * pi;
            let h = Vec3::new(
                sampler::to_f16(flux.x),
                sampler::to_f16(flux.y),
                sampler::to_f16(flux.z),
            );
            *f = h * (1.0 / pi);
        }
    }
    let m16 = conform::pixel_moments(&rounded, SampledEstimator::Unbiased, Density::UniformDisc);
    let (mut num, mut den, mut worst) = (0.0f64, 0.0f64, 0.0f64);
    for k in 0..u.mean.len() {
        for c in 0..3 {
            num += m16.mean[k][c] - u.mean[k][c];
            den += u.mean[k][c];
            if u.mean[k][c] > 0.0 {
                worst = worst.max(((m16.mean[k][c] - u.mean[k][c]) / u.mean[k][c]).abs());
            }
        }
    }
    let one = sampler::frame(input, Pattern::Iid, Warp::UniformDisc, 400, 3, Bug::None);
    let options = TestOptions {
        samples: 400,
        ..TestOptions::default()
    };
    let o = conform::evaluate(u, &[one], &options);
    println!(
        "flux as f16: the image's expectation moves by {:.2e} (worst pixel {:.2e}); one \
         frame's global standard error {:.2e}",
        num / den,
        worst,
        o.global.standard_error
    );
    assert!((num / den).abs() < 0.01 * o.global.standard_error);
    let case = Case {
        name: "flux stored as f16 (not distinguishable)",
        pattern: Pattern::Iid,
        warp: Warp::UniformDisc,
        samples: 400,
        frames: 1,
        bug: Bug::FluxF16,
    };
    passes(input, u, p, case);
}
