//! The gather: closed-form single texels, constant fields, and the sampled estimators'
//! expectation.

mod common;

use std::f64::consts::PI;

use glam::Vec3;
use rsm_reference::gather::{Gatherer, SamplePattern};
use rsm_reference::rsm::Rsm;
use rsm_reference::scene::{Light, Scene, SpotLight};
use rsm_reference::settings::{Estimator, GatherSettings, SingularityGuard};

fn spot_down(height: f32, cutoff_deg: f32) -> Light {
    Light::Spot(SpotLight {
        position: Vec3::new(0.0, height, 0.0),
        direction: Vec3::new(0.0, -1.0, 0.0),
        intensity: Vec3::splat(1.0),
        beam_angle: (cutoff_deg - 10.0).to_radians(),
        cutoff_angle: cutoff_deg.to_radians(),
        falloff: rsm_reference::SpotFalloff::LinearAngle,
    })
}

fn box_scene() -> Scene {
    let (t, m) = common::open_box(2.0, 1.5);
    let light = spot_down(1.4, 60.0);
    let cam = common::camera(Vec3::new(0.0, 0.9, 2.5), Vec3::new(0.0, 0.5, 0.0), 32, 24);
    common::scene(t, m, cam, vec![light])
}

/// The formula of `docs/definitions.md` in f64, written out independently of `src/gather`.
fn closed_form(x: Vec3, n: Vec3, xp: Vec3, np: Vec3, phi: f64) -> f64 {
    let d = (x - xp).as_dvec3();
    let d2 = d.length_squared();
    let c_p = np.as_dvec3().dot(d).max(0.0);
    let c_x = n.as_dvec3().dot(-d).max(0.0);
    phi / PI * c_p * c_x / (d2 * d2)
}

fn settings(estimator: Estimator, samples: u32, seed: u64) -> GatherSettings {
    GatherSettings {
        samples,
        r_max: 0.15,
        estimator,
        seed,
        guard: SingularityGuard::None,
    }
}

#[test]
fn a_single_texel_gives_the_closed_form() {
    let scene = box_scene();
    let xp = Vec3::new(0.3, 0.0, -0.2);
    let np = Vec3::Y;
    let phi = Vec3::new(0.01, 0.02, 0.03);
    let rsm = common::rsm_with_texels(&scene, 64, &[(64 * 20 + 33, xp, np, phi)]);
    let g = Gatherer::new(&rsm, &settings(Estimator::ExhaustiveMap, 1, 0));
    for (x, n) in [
        (Vec3::new(-1.0, 0.5, 0.1), Vec3::X),
        (
            Vec3::new(0.9, 0.7, 0.9),
            Vec3::new(-1.0, -0.2, -1.0).normalize(),
        ),
        (Vec3::new(0.3, 1.0, -0.2), -Vec3::Y),
    ] {
        let e = g.irradiance(x, n);
        for (c, p) in [phi.x, phi.y, phi.z].into_iter().enumerate() {
            let exact = closed_form(x, n, xp, np, f64::from(p));
            let got = f64::from(e[c]);
            assert!((got / exact - 1.0).abs() < 1e-5, "{got} vs {exact}");
        }
    }
    // A receiver behind the texel, or facing away, gets nothing.
    assert_eq!(g.irradiance(Vec3::new(0.0, -0.5, 0.0), Vec3::Y), Vec3::ZERO);
    assert_eq!(
        g.irradiance(Vec3::new(-1.0, 0.5, 0.1), -Vec3::X),
        Vec3::ZERO
    );
    // A receiver at the texel's position gets nothing (not NaN).
    assert_eq!(g.irradiance(xp, Vec3::Y), Vec3::ZERO);
}

#[test]
fn the_min_distance_guard_clamps_the_denominator() {
    let scene = box_scene();
    let xp = Vec3::ZERO;
    let rsm = common::rsm_with_texels(&scene, 64, &[(100, xp, Vec3::Y, Vec3::ONE)]);
    let x = Vec3::new(0.01, 0.01, 0.0);
    let n = Vec3::new(-1.0, 0.0, 0.0);
    let mut s = settings(Estimator::ExhaustiveMap, 1, 0);
    s.guard = SingularityGuard::MinDistance(0.1);
    let e = f64::from(Gatherer::new(&rsm, &s).irradiance(x, n).x);
    let d = x.as_dvec3();
    let exact = 1.0 / PI * d.y * d.x / (0.1f64 * 0.1).powi(2);
    assert!((e / exact - 1.0).abs() < 1e-5, "{e} vs {exact}");
}

/// Every texel of the map holds the same VPL, so every texel contributes the same `c`.
fn constant_field(scene: &Scene) -> (Rsm, Vec3, Vec3, f64) {
    let x = Vec3::new(0.0, 0.7, 0.0); // on the spot's axis: projects to the map's centre
    let n = Vec3::Y;
    let xp = Vec3::new(0.2, 1.0, 0.1);
    let np = -Vec3::Y;
    let phi = Vec3::splat(1e-3);
    let texels: Vec<_> = (0..64 * 64).map(|k| (k, xp, np, phi)).collect();
    let rsm = common::rsm_with_texels(scene, 64, &texels);
    let c = closed_form(x, n, xp, np, 1e-3);
    (rsm, x, n, c)
}

#[test]
fn every_estimator_reproduces_a_constant_field() {
    let scene = box_scene();
    let (rsm, x, n, c) = constant_field(&scene);
    let radius = 0.15 * 64.0;
    let disc = PI * radius * radius;
    for (estimator, texels) in [
        (Estimator::Paper, disc),
        (Estimator::Unbiased, disc),
        (Estimator::ExhaustiveDisc, disc),
        (Estimator::ExhaustiveMap, 64.0 * 64.0),
    ] {
        for seed in [0, 1, 2] {
            let g = Gatherer::new(&rsm, &settings(estimator, 400, seed));
            let e = f64::from(g.irradiance(x, n).x);
            // f32 sums of 400 terms: rounding error below 400 * 2^-24 relative.
            assert!(
                (e / (c * texels) - 1.0).abs() < 400.0 * 6e-8,
                "{estimator}: {e} vs {}",
                c * texels
            );
        }
    }
}

#[test]
fn pattern_weights_sum_to_the_disc_area_and_offsets_stay_inside() {
    for estimator in [Estimator::Paper, Estimator::Unbiased] {
        for samples in [1u32, 2, 7, 400] {
            let p = SamplePattern::new(samples, 0.1, 256, estimator, 42);
            let r = 0.1 * 256.0;
            let total: f64 = p.weights.iter().map(|&w| f64::from(w)).sum();
            if estimator == Estimator::Unbiased && samples % 2 == 1 {
                // The unpaired last sample: sum = 2 pi R^2 ((K - 1) / 2 + xi1_last) / K.
                let last = f64::from(p.xi[samples as usize - 1].0);
                let expected =
                    2.0 * PI * r * r * ((samples - 1) as f64 / 2.0 + last) / samples as f64;
                assert!((total / expected - 1.0).abs() < 1e-6);
            } else {
                assert!((total / (PI * r * r) - 1.0).abs() < 1e-6);
            }
            assert!(p.offsets.iter().all(|o| o.length() <= r as f32 * 1.000_001));
        }
    }
    // Same seed, same pattern; another seed, another pattern.
    let a = SamplePattern::new(400, 0.1, 256, Estimator::Unbiased, 1);
    assert_eq!(a, SamplePattern::new(400, 0.1, 256, Estimator::Unbiased, 1));
    assert_ne!(a, SamplePattern::new(400, 0.1, 256, Estimator::Unbiased, 2));
    // Antithetic pairs: the unbiased weights are 2 pi R^2 xi1 / K.
    let r = 0.1 * 256.0;
    for (w, (xi1, _)) in a.weights.iter().zip(&a.xi) {
        let expected = 2.0 * PI * r * r * f64::from(*xi1) / 400.0;
        assert!((f64::from(*w) / expected - 1.0).abs() < 1e-5);
    }
}

/// Mean and standard error over seeds of the sampled estimate at one receiver.
fn mean_over_seeds(rsm: &Rsm, estimator: Estimator, x: Vec3, n: Vec3, seeds: u64) -> (f64, f64) {
    mean_over_seeds_with(rsm, estimator, 64, x, n, seeds)
}

/// [`mean_over_seeds`] with `samples` samples per receiver.
fn mean_over_seeds_with(
    rsm: &Rsm,
    estimator: Estimator,
    samples: u32,
    x: Vec3,
    n: Vec3,
    seeds: u64,
) -> (f64, f64) {
    let mut values = Vec::new();
    for seed in 0..seeds {
        let g = Gatherer::new(rsm, &settings(estimator, samples, seed));
        values.push(f64::from(g.irradiance(x, n).y));
    }
    let m = values.iter().sum::<f64>() / seeds as f64;
    let var = values.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (seeds - 1) as f64;
    (m, (var / seeds as f64).sqrt())
}

#[test]
fn unbiased_converges_to_the_exhaustive_disc_and_paper_does_not() {
    let scene = box_scene();
    let rsm = Rsm::render(&scene, &scene.lights[0], 64);
    let receivers = [
        // Floor points near the walls: their discs hold wall texels.
        (Vec3::new(-0.9, 0.0, 0.2), Vec3::Y),
        (Vec3::new(0.85, 0.0, -0.4), Vec3::Y),
        (Vec3::new(0.3, 0.0, -0.9), Vec3::Y),
    ];
    let mut paper_off = 0;
    for (x, n) in receivers {
        let exact = f64::from(
            Gatherer::new(&rsm, &settings(Estimator::ExhaustiveDisc, 1, 0))
                .irradiance(x, n)
                .y,
        );
        assert!(exact > 0.0, "the receiver must see texels in its disc");
        let seeds = 2000;
        let (m, se) = mean_over_seeds(&rsm, Estimator::Unbiased, x, n, seeds);
        // 4.5 standard errors: a false failure has probability below 1e-5 per receiver.
        // The float rounding of the f32 sums adds a relative 1e-5.
        assert!(
            (m - exact).abs() < 4.5 * se + 1e-5 * exact,
            "unbiased {m} +- {se} vs exhaustive-disc {exact}"
        );
        // Odd counts too: the unpaired sample keeps its ring's weight.
        for samples in [1, 7] {
            let (m, se) = mean_over_seeds_with(&rsm, Estimator::Unbiased, samples, x, n, seeds);
            assert!(
                (m - exact).abs() < 4.5 * se + 1e-5 * exact,
                "unbiased, {samples} samples: {m} +- {se} vs exhaustive-disc {exact}"
            );
        }
        let (mp, sep) = mean_over_seeds(&rsm, Estimator::Paper, x, n, seeds);
        if (mp - exact).abs() > 6.0 * sep {
            paper_off += 1;
        }
    }
    assert!(
        paper_off >= 1,
        "the paper's weights are biased; the test must see it"
    );
}

/// The published variants (`gather::variants`) on the constant field, through the
/// gatherer: every sample lands in the map (the disc of 9.6 texels around the map's
/// centre), so `fwog` gives `c pi R^2 (K - 1) / K` (the Hammersley weights' sum) and
/// `babylon` gives `c' sum_k w_k`, with `c'` the texel's contribution after Babylon moves
/// it 0.1 m back along its normal.
#[test]
fn the_published_variants_on_a_constant_field() {
    let scene = box_scene();
    let (rsm, x, n, c) = constant_field(&scene);
    let radius = 0.15f64 * 64.0;
    let k = 400.0;
    let g = Gatherer::new(&rsm, &settings(Estimator::Fwog, 400, 3));
    let e = f64::from(g.irradiance(x, n).x);
    let exact = c * PI * radius * radius * (k - 1.0) / k;
    assert!(
        (e / exact - 1.0).abs() < 400.0 * 6e-8,
        "fwog: {e} vs {exact}"
    );
    let xp = Vec3::new(0.2, 1.0, 0.1);
    let np = -Vec3::Y;
    let moved = closed_form(x, n, xp - np * 0.1, np, 1e-3);
    for seed in [0, 1, 2] {
        let g = Gatherer::new(&rsm, &settings(Estimator::Babylon, 400, seed));
        let total: f64 = g.pattern().weights.iter().map(|&w| f64::from(w)).sum();
        let e = f64::from(g.irradiance(x, n).x);
        let exact = moved * total;
        assert!(
            (e / exact - 1.0).abs() < 400.0 * 6e-8,
            "babylon: {e} vs {exact}"
        );
        // The weights sum to the disc's area only in expectation: within a few standard
        // deviations of one pattern's sum (`3 pi R^2 / K * sum xi1^2`, `Var xi1^2 = 4/45`).
        let sd = 3.0 * PI * radius * radius / k * (k * 4.0 / 45.0).sqrt();
        assert!((total - PI * radius * radius).abs() < 4.0 * sd, "{total}");
    }
}

/// The variants' images are bit-identical for one and two threads and on a rerun. The
/// camera is inside the box and the disc covers the map (`r_max` = 1), so that the walls
/// light the floor.
#[test]
fn the_published_variants_are_deterministic() {
    let mut scene = box_scene();
    scene.camera = common::camera(Vec3::new(0.0, 1.0, 0.9), Vec3::new(0.0, 0.3, -0.6), 32, 24);
    let wide = |estimator, seed| GatherSettings {
        r_max: 1.0,
        ..settings(estimator, 64, seed)
    };
    use rsm_reference::progress::Progress;
    let rsm = Rsm::render(&scene, &scene.lights[0], 64);
    let gbuffer = rsm_reference::render::camera_gbuffer(&scene);
    for estimator in [Estimator::Babylon, Estimator::Fwog] {
        let image = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                Gatherer::new(&rsm, &wide(estimator, 5))
                    .radiance_image(&gbuffer, &Progress::none())
                    .unwrap()
            })
        };
        let one = image(1);
        assert!(one == image(2), "{estimator}: 1 and 2 threads differ");
        assert!(one == image(1), "{estimator}: a rerun differs");
        assert!(one.mean().max_element() > 0.0, "{estimator}: no light");
        // Another seed changes Babylon's pattern and rotation, not Fwog's Hammersley set.
        let other = Gatherer::new(&rsm, &wide(estimator, 6))
            .radiance_image(&gbuffer, &Progress::none())
            .unwrap();
        assert_eq!(one == other, estimator == Estimator::Fwog, "{estimator}");
    }
}
