//! The GPU gather against the reference: exported frames gathered by `gather.wgsl` pass
//! `compare` at the tolerance docs/validation.md states, and planted bugs fail with a
//! report that names the cause.
//!
//! The tests need a GPU adapter (on this machine and in CI Mesa's lavapipe, a software
//! Vulkan driver). Without one they print `SKIPPED` and pass, unless `RSM_GPU_REQUIRED=1`
//! is set (CI sets it), in which case a missing adapter fails them.

use std::f64::consts::PI;
use std::path::Path;

use glam::Vec3;
use rsm_gpu::device::Gpu;
use rsm_gpu::error::Error;
use rsm_gpu::export::{Estimator, ExportedFrame};
use rsm_gpu::pass::{self, Bug, GatherOptions, Order};
use rsm_reference::compare::{self, CompareOptions, PixelTolerance, Report, Thresholds};
use rsm_reference::export;
use rsm_reference::image::Image;
use rsm_reference::progress::Progress;
use rsm_reference::scene::{DirectionalLight, Light, MapRegion, Scene, file};
use rsm_reference::settings::{self, Settings, SingularityGuard};

/// The GPU, or `None` (with a message) when there is no adapter and `RSM_GPU_REQUIRED`
/// is not `1`.
fn gpu() -> Option<Gpu> {
    match Gpu::open() {
        Ok(gpu) => {
            eprintln!("adapter: {}", gpu.describe());
            Some(gpu)
        }
        Err(e @ Error::NoAdapter(_)) => {
            if std::env::var("RSM_GPU_REQUIRED").as_deref() == Ok("1") {
                panic!("RSM_GPU_REQUIRED=1 and there is no GPU adapter: {e}");
            }
            eprintln!(
                "SKIPPED: {e}. The GPU gather was not tested; install a Vulkan driver \
                 (Debian: mesa-vulkan-drivers) or set RSM_GPU_REQUIRED=1 to make this fail."
            );
            None
        }
        Err(e) => panic!("the GPU adapter exists but cannot be used: {e}"),
    }
}

/// The built-in Cornell box at 160x120, a 128^2 RSM, `samples` samples of `estimator`.
fn cornell(estimator: settings::Estimator, samples: u32) -> (Scene, Settings) {
    let (mut scene, mut run) = file::builtin_cornell().expect("the built-in scene loads");
    scene.camera.width = 160;
    scene.camera.height = 120;
    run.rsm.size = 128;
    run.gather.samples = samples;
    run.gather.estimator = estimator;
    (scene, run)
}

/// The Cornell box with a second, directional light (an orthographic map), `paper` weights
/// and a min-distance guard: several lights, both map kinds, the guard.
fn two_lights() -> (Scene, Settings) {
    let (mut scene, mut run) = cornell(settings::Estimator::Paper, 96);
    scene.lights.push(Light::Directional(DirectionalLight {
        direction: Vec3::new(0.3, -1.0, 0.4).normalize(),
        irradiance: Vec3::new(0.8, 0.7, 0.6),
        region: Some(MapRegion {
            center: Vec3::new(0.278, 0.27, 0.28),
            size: 0.9,
        }),
    }));
    run.gather.guard = SingularityGuard::MinDistance(0.02);
    run.gather.seed = 3;
    (scene, run)
}

/// The gate of docs/validation.md ("What to expect from a GPU"): every channel within
/// `1e-9 + 1e-5 |S|` W/m^2/sr except at most 0.1% of the pixels (a sample whose texel
/// coordinate lies within an ulp of a texel edge may land in the neighbour), and a
/// relative MSE of at most 1e-10.
fn gate(mask: Vec<bool>) -> CompareOptions {
    CompareOptions {
        pixel_tolerance: PixelTolerance {
            abs: 1e-9,
            rel: 1e-5,
        },
        mask: Some(mask),
        thresholds: Thresholds {
            max_fraction_over: Some(1e-3),
            max_rel_mse: Some(1e-10),
            ..Thresholds::default()
        },
        ..CompareOptions::default()
    }
}

/// Exports `scene` with its run's settings into a fresh directory.
fn exported((scene, run): &(Scene, Settings)) -> tempfile::TempDir {
    let dir = tempfile::tempdir().expect("a temporary directory");
    export::export(scene, run, dir.path(), &Progress::none()).expect("the export succeeds");
    dir
}

/// Gathers the export in `dir` on `gpu` with `options` and compares with its `S`.
fn run(gpu: &Gpu, dir: &Path, options: &GatherOptions) -> (Image, Report) {
    let frame = ExportedFrame::read(dir).expect("the export reads");
    let (image, _) = pass::gather(gpu, &frame, options).expect("the gather runs");
    let s = export::read_expected(dir).expect("S reads");
    let mask = compare::load_mask(&dir.join("gbuffer.exr"), None, s.width, s.height)
        .expect("the mask reads");
    let report = compare::compare(&image, &s, &gate(mask)).expect("the images compare");
    (image, report)
}

#[test]
fn the_gpu_gather_passes_the_gate_for_both_estimators() {
    let Some(gpu) = gpu() else { return };
    for (estimator, samples) in [
        (settings::Estimator::Unbiased, 64),
        (settings::Estimator::Unbiased, 400),
        (settings::Estimator::Paper, 64),
        (settings::Estimator::Paper, 400),
    ] {
        let dir = exported(&cornell(estimator, samples));
        for order in [Order::Sequential, Order::Lanes8] {
            let options = GatherOptions {
                order,
                ..GatherOptions::default()
            };
            let (_, r) = run(&gpu, dir.path(), &options);
            eprintln!(
                "{estimator:?}, {samples} samples, {order:?}:\n{}",
                r.summary()
            );
            assert!(
                r.passed(),
                "{estimator:?} {samples} {order:?}:\n{}",
                r.summary()
            );
            assert!(r.coverage.compared_pixels > 10_000, "{}", r.summary());
            assert!(r.means.reference_mean.iter().sum::<f64>() > 0.0);
        }
    }
}

#[test]
fn several_lights_an_orthographic_map_and_the_guard_pass_the_gate() {
    let Some(gpu) = gpu() else { return };
    let dir = exported(&two_lights());
    let (_, r) = run(&gpu, dir.path(), &GatherOptions::default());
    eprintln!("{}", r.summary());
    assert!(r.passed(), "{}", r.summary());
    // The second light matters: leaving it out is far outside the gate.
    let mut frame = ExportedFrame::read(dir.path()).expect("the export reads");
    assert_eq!(frame.lights.len(), 2);
    assert!(frame.min_distance > 0.0);
    frame.lights.truncate(1);
    let (one, _) = pass::gather(&gpu, &frame, &GatherOptions::default()).expect("gathers");
    let s = export::read_expected(dir.path()).expect("S reads");
    let mask = compare::load_mask(&dir.path().join("gbuffer.exr"), None, s.width, s.height)
        .expect("the mask reads");
    assert!(
        !compare::compare(&one, &s, &gate(mask))
            .expect("compares")
            .passed()
    );
}

#[test]
fn weights_recomputed_for_the_exports_estimator_pass_and_the_other_estimators_fail() {
    let Some(gpu) = gpu() else { return };
    for (exported_as, same, other) in [
        (
            settings::Estimator::Unbiased,
            Estimator::Unbiased,
            Estimator::Paper,
        ),
        (
            settings::Estimator::Paper,
            Estimator::Paper,
            Estimator::Unbiased,
        ),
    ] {
        let dir = exported(&cornell(exported_as, 400));
        let frame = ExportedFrame::read(dir.path()).expect("the export reads");
        // The host's weights agree with pattern.bin's to about one f32 rounding.
        for (a, b) in frame.pattern_with_weights(same).iter().zip(&frame.pattern) {
            assert!(
                (a[2] - b[2]).abs() <= 4.0 * f32::EPSILON * b[2],
                "{a:?} {b:?}"
            );
            assert_eq!((a[0], a[1]), (b[0], b[1]));
        }
        let options = |e| GatherOptions {
            estimator: Some(e),
            ..GatherOptions::default()
        };
        let (_, r) = run(&gpu, dir.path(), &options(same));
        assert!(r.passed(), "{same:?} weights:\n{}", r.summary());
        let (_, r) = run(&gpu, dir.path(), &options(other));
        assert!(
            !r.passed(),
            "{other:?} weights on a {exported_as:?} export:\n{}",
            r.summary()
        );
        assert!(
            r.over.fraction_over > 0.3 && r.errors.relative_mse > 1e-3,
            "{}",
            r.summary()
        );
    }
}

#[test]
fn planted_bugs_fail_and_the_report_points_at_the_cause() {
    let Some(gpu) = gpu() else { return };
    let dir = exported(&cornell(settings::Estimator::Unbiased, 400));
    let bug = |b| GatherOptions {
        bug: Some(b),
        ..GatherOptions::default()
    };

    let (_, r) = run(&gpu, dir.path(), &bug(Bug::NoInvPi));
    eprintln!("no-inv-pi:\n{}", r.summary());
    assert!(!r.passed());
    let ratio = r.means.mean_ratio.expect("a mean ratio");
    assert!((ratio / PI - 1.0).abs() < 1e-5, "{ratio}");
    assert!(
        r.verdict.hints.iter().any(|h| h.contains("missing 1/pi")),
        "{}",
        r.summary()
    );

    let (_, r) = run(&gpu, dir.path(), &bug(Bug::HalfTexel));
    eprintln!("half-texel:\n{}", r.summary());
    assert!(!r.passed());
    // Most lit pixels are off, yet the means agree: the hint sends the reader to where
    // the samples land, not to a constant factor.
    assert!(r.over.fraction_over > 0.3, "{}", r.summary());
    assert!(r.errors.relative_mse > 1e-4, "{}", r.summary());
    let ratio = r.means.mean_ratio.expect("a mean ratio");
    assert!((ratio - 1.0).abs() < 0.01, "{ratio}");
    assert!(
        r.verdict
            .hints
            .iter()
            .any(|h| h.contains("not a global scale") && h.contains("floor versus round")),
        "{}",
        r.summary()
    );
}

#[test]
fn the_gpu_result_is_deterministic() {
    let Some(gpu) = gpu() else { return };
    let dir = exported(&cornell(settings::Estimator::Unbiased, 64));
    let frame = ExportedFrame::read(dir.path()).expect("the export reads");
    let options = GatherOptions {
        repeat: 2,
        ..GatherOptions::default()
    };
    let (a, t) = pass::gather(&gpu, &frame, &options).expect("gathers");
    assert_eq!(t.all_dispatches.len(), 2);
    let (b, _) = pass::gather(&gpu, &frame, &GatherOptions::default()).expect("gathers");
    let bits = |i: &Image| -> Vec<[u32; 3]> {
        i.pixels
            .iter()
            .map(|p| p.to_array().map(f32::to_bits))
            .collect()
    };
    assert_eq!(bits(&a), bits(&b));
    // Uncovered pixels are exactly zero, as in S.
    for (p, x) in a.pixels.iter().zip(&frame.position) {
        if x[3] == 0.0 {
            assert_eq!(*p, Vec3::ZERO);
        }
    }
}

#[test]
fn the_own_pattern_mode_passes_rsm_conform_and_its_planted_bugs_fail() {
    use rsm_reference::conform::{self, Density, SampledEstimator, TestOptions};
    let Some(gpu) = gpu() else { return };
    let dir = exported(&cornell(settings::Estimator::Unbiased, 400));
    let frame = ExportedFrame::read(dir.path()).expect("the export reads");
    let input = conform::read_export(dir.path()).expect("the export reads");
    let moments = conform::pixel_moments(&input, SampledEstimator::Unbiased, Density::Polar);
    let tests = TestOptions {
        samples: 400,
        ..TestOptions::default()
    };
    let gather = |seed: u32, bug: Option<Bug>| {
        let options = GatherOptions {
            own_pattern: Some(seed),
            bug,
            ..GatherOptions::default()
        };
        pass::gather(&gpu, &frame, &options)
            .expect("the gather runs")
            .0
    };
    // Its own pattern: no longer S, but distributed as the expectation says.
    let one = gather(1, None);
    let s = export::read_expected(dir.path()).expect("S reads");
    assert_ne!(one.pixels, s.pixels);
    let o = conform::evaluate(&moments, std::slice::from_ref(&one), &tests);
    eprintln!(
        "own pattern, seed 1: ratio {:.5} +- {:.5}",
        o.global.ratio, o.global.standard_error
    );
    assert!(o.passed(), "{o:?}");
    // Four frames with independent rotations, accumulated.
    let frames: Vec<Image> = (2..6).map(|seed| gather(seed, None)).collect();
    let o = conform::evaluate(&moments, &frames, &tests);
    assert!(o.passed(), "{o:?}");
    let v = o.frame_variance.expect("four frames estimate the variance");
    eprintln!(
        "four frames: frame variance {:.3} +- {:.3} of the i.i.d. model",
        v.ratio, v.standard_error
    );
    for bug in [Bug::NoInvPi, Bug::HalfTexel] {
        let o = conform::evaluate(&moments, &[gather(1, Some(bug))], &tests);
        eprintln!(
            "{bug:?}: ratio {:.5}, failing pixels {}",
            o.global.ratio, o.failing_pixels
        );
        assert!(!o.passed(), "{bug:?}");
    }
}
