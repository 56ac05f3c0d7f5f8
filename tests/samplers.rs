//! The better samplers (`hammersley`, `blue-noise`, `flux-importance`): each is unbiased for
//! its target (`Dr`, `Dr`, `D`), checked against the exhaustive sums over many seeds with
//! tolerances from the measured standard error, on planar and cube maps; exact cases; the
//! same bits for any thread count; and (slow, release) their error against `unbiased`'s at
//! equal sample counts on the Cornell box.

mod common;

use std::f64::consts::PI;

use glam::Vec3;
use rsm_reference::gather::Gatherer;
use rsm_reference::gather::RsmPlanes;
use rsm_reference::image::Image;
use rsm_reference::progress::Progress;
use rsm_reference::raster::{NO_TRIANGLE, SurfaceBuffer};
use rsm_reference::render::camera_gbuffer;
use rsm_reference::rsm::Rsm;
use rsm_reference::scene::generate::closed_room;
use rsm_reference::scene::{Light, PointLight, Scene, SpotLight};
use rsm_reference::settings::{Estimator, GatherSettings, SingularityGuard};
use rsm_reference::testing::{BlueNoiseRotation, FluxImportance, Rotation};

/// A false failure of one comparison has probability below 1e-5 (normal tails).
const SIGMAS: f64 = 4.5;

fn box_scene() -> Scene {
    let (t, m) = common::open_box(2.0, 1.5);
    let light = Light::Spot(SpotLight {
        position: Vec3::new(0.0, 1.4, 0.0),
        direction: Vec3::new(0.0, -1.0, 0.0),
        intensity: Vec3::splat(1.0),
        beam_angle: 50f32.to_radians(),
        cutoff_angle: 60f32.to_radians(),
        falloff: rsm_reference::SpotFalloff::LinearAngle,
    });
    // Inside the box (which is closed on the camera's side), looking at the floor's far
    // corners.
    let cam = common::camera(Vec3::new(0.0, 1.2, 0.9), Vec3::new(0.0, 0.1, -0.6), 32, 24);
    common::scene(t, m, cam, vec![light])
}

fn settings(estimator: Estimator, samples: u32, r_max: f32, seed: u64) -> GatherSettings {
    GatherSettings {
        samples,
        r_max,
        estimator,
        seed,
        guard: SingularityGuard::None,
    }
}

/// Mean and standard error of the mean over `seeds` seeds of the green channel at
/// `(pixel, x, n)`.
fn mean_over_seeds(
    rsm: &Rsm,
    s: &GatherSettings,
    pixel: [u32; 2],
    x: Vec3,
    n: Vec3,
    seeds: u64,
) -> (f64, f64) {
    let values: Vec<f64> = (0..seeds)
        .map(|seed| {
            let g = Gatherer::new(rsm, &GatherSettings { seed, ..s.clone() });
            f64::from(g.irradiance_at(pixel, x, n).y)
        })
        .collect();
    let m = values.iter().sum::<f64>() / seeds as f64;
    let var = values.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (seeds - 1) as f64;
    (m, (var / seeds as f64).sqrt())
}

/// `|mean - exact| < SIGMAS se + 1e-5 exact` (the f32 sums' rounding), with a message.
fn check_unbiased(what: &str, (m, se): (f64, f64), exact: f64) {
    assert!(
        (m - exact).abs() < SIGMAS * se + 1e-5 * exact,
        "{what}: {m} +- {se} vs {exact} ({:.2} standard errors)",
        (m - exact) / se
    );
}

/// Floor points near the walls and in a corner (their discs hold wall texels).
const BOX_RECEIVERS: [([f32; 3], [f32; 3]); 4] = [
    ([-0.9, 0.0, 0.2], [0.0, 1.0, 0.0]),
    ([0.85, 0.0, -0.4], [0.0, 1.0, 0.0]),
    ([0.3, 0.0, -0.9], [0.0, 1.0, 0.0]),
    ([-0.88, 0.0, -0.9], [0.0, 1.0, 0.0]),
];

#[test]
fn hammersley_and_blue_noise_are_unbiased_for_the_disc_sum() {
    let scene = box_scene();
    let rsm = Rsm::render(&scene, &scene.lights[0], 64);
    for (k, &(x, n)) in BOX_RECEIVERS.iter().enumerate() {
        let (x, n) = (Vec3::from_array(x), Vec3::from_array(n));
        let exact = f64::from(
            Gatherer::new(&rsm, &settings(Estimator::ExhaustiveDisc, 1, 0.15, 0))
                .irradiance(x, n)
                .y,
        );
        assert!(exact > 0.0, "receiver {k} must see texels in its disc");
        for estimator in [Estimator::Hammersley, Estimator::BlueNoise] {
            // Odd, even and one-sample counts; two pixels (the rotation is per pixel).
            for (samples, pixel) in [(64, [0, 0]), (7, [13, 5]), (1, [200, 3])] {
                let s = settings(estimator, samples, 0.15, 0);
                let got = mean_over_seeds(&rsm, &s, pixel, x, n, 1500);
                check_unbiased(
                    &format!("{estimator}, {samples} samples, receiver {k}"),
                    got,
                    exact,
                );
            }
        }
    }
}

#[test]
fn flux_importance_is_unbiased_for_the_map_sum() {
    let scene = box_scene();
    let rsm = Rsm::render(&scene, &scene.lights[0], 64);
    let mut receivers: Vec<(Vec3, Vec3)> = BOX_RECEIVERS
        .iter()
        .map(|&(x, n)| (Vec3::from_array(x), Vec3::from_array(n)))
        .collect();
    // A point above the light, behind its map plane: no projection, no disc; D and the
    // flux-importance estimate still see the lit floor.
    receivers.push((Vec3::new(0.1, 1.45, 0.0), -Vec3::Y));
    for (k, &(x, n)) in receivers.iter().enumerate() {
        let exact = f64::from(
            Gatherer::new(&rsm, &settings(Estimator::ExhaustiveMap, 1, 0.15, 0))
                .irradiance(x, n)
                .y,
        );
        assert!(exact > 0.0, "receiver {k} must see texels");
        for (samples, pixel) in [(64, [0, 0]), (5, [7, 11])] {
            let s = settings(Estimator::FluxImportance, samples, 0.15, 0);
            let got = mean_over_seeds(&rsm, &s, pixel, x, n, 1500);
            check_unbiased(
                &format!("flux-importance, {samples} samples, receiver {k}"),
                got,
                exact,
            );
        }
    }
}

/// The generated closed room lit by a point light: its RSM is a cube map.
fn room_with_point_light() -> Scene {
    let mut scene = closed_room(2000);
    scene.lights = vec![Light::Point(PointLight {
        position: Vec3::new(3.0, 1.6, 4.1),
        intensity: Vec3::new(2.0, 1.5, 1.0),
    })];
    scene.camera.width = 24;
    scene.camera.height = 18;
    scene
}

/// On a cube map, with discs that cross face edges (`R` = 4.8 texels on 16-texel faces):
/// `hammersley` and `blue-noise` against `Dr`, `flux-importance` against `D`.
#[test]
fn the_samplers_are_unbiased_on_a_cube_map() {
    let scene = room_with_point_light();
    let rsm = Rsm::render(&scene, &scene.lights[0], 16);
    let g = camera_gbuffer(&scene);
    let width = g.width as usize;
    let pixels: Vec<usize> = (0..g.triangle.len())
        .filter(|&p| g.triangle[p] != NO_TRIANGLE)
        .step_by(97)
        .take(4)
        .collect();
    assert_eq!(pixels.len(), 4);
    for p in pixels {
        let (x, n) = (g.position[p], g.normal[p]);
        let pixel = [(p % width) as u32, (p / width) as u32];
        for (estimator, target) in [
            (Estimator::Hammersley, Estimator::ExhaustiveDisc),
            (Estimator::BlueNoise, Estimator::ExhaustiveDisc),
            (Estimator::FluxImportance, Estimator::ExhaustiveMap),
        ] {
            let exact = f64::from(
                Gatherer::new(&rsm, &settings(target, 1, 0.3, 0))
                    .irradiance(x, n)
                    .y,
            );
            let got = mean_over_seeds(&rsm, &settings(estimator, 16, 0.3, 0), pixel, x, n, 1000);
            check_unbiased(&format!("{estimator} at pixel {pixel:?}"), got, exact);
        }
    }
}

/// One bright texel among covered texels of zero flux: it is drawn with probability 1 by
/// every sample, so every seed gives the same bits, equal to `D` (the texel's closed form)
/// to the last f32 bit.
#[test]
fn a_single_bright_texel_is_gathered_exactly_with_zero_variance() {
    let scene = box_scene();
    let xp = Vec3::new(0.3, 0.0, -0.2);
    let phi = Vec3::new(0.01, 0.02, 0.03);
    let mut texels = vec![(32 * 10 + 7, xp, Vec3::Y, phi)];
    for k in [3, 500, 777] {
        texels.push((k, Vec3::new(0.0, 0.0, 0.5), Vec3::Y, Vec3::ZERO));
    }
    let rsm = common::rsm_with_texels(&scene, 32, &texels);
    let planes = RsmPlanes::new(&rsm);
    assert_eq!(
        FluxImportance::new(&planes).distribution(),
        vec![(32 * 10 + 7, 1.0)]
    );
    let (x, n) = (
        Vec3::new(0.9, 0.7, 0.9),
        Vec3::new(-1.0, -0.2, -1.0).normalize(),
    );
    let d = Gatherer::new(&rsm, &settings(Estimator::ExhaustiveMap, 1, 0.1, 0)).irradiance(x, n);
    assert!(d.min_element() > 0.0);
    // The closed form of the texel, in f64.
    let dd = (x - xp).as_dvec3();
    let g = (Vec3::Y.as_dvec3().dot(dd) * n.as_dvec3().dot(-dd)) / dd.length_squared().powi(2);
    for c in 0..3 {
        let exact = f64::from(phi[c]) / PI * g;
        assert!((f64::from(d[c]) / exact - 1.0).abs() < 1e-5);
    }
    let first = Gatherer::new(&rsm, &settings(Estimator::FluxImportance, 400, 0.1, 0))
        .irradiance_at([5, 6], x, n);
    for c in 0..3 {
        let (a, b) = (first[c], d[c]);
        assert!(
            (a - b).abs() <= b * f32::EPSILON,
            "channel {c}: {a} vs D {b} (more than one f32 ulp)"
        );
    }
    for seed in 1..20 {
        for samples in [1, 7, 400] {
            let e = Gatherer::new(
                &rsm,
                &settings(Estimator::FluxImportance, samples, 0.1, seed),
            )
            .irradiance_at([seed as u32, 3], x, n);
            let reference =
                Gatherer::new(&rsm, &settings(Estimator::FluxImportance, samples, 0.1, 0))
                    .irradiance_at([5, 6], x, n);
            assert_eq!(
                e, reference,
                "seed {seed}, {samples} samples: not zero variance"
            );
        }
    }
    // A map with no flux anywhere: nothing to draw, the estimate is zero, as D is.
    let dark = common::rsm_with_texels(&scene, 32, &[(9, xp, Vec3::Y, Vec3::ZERO)]);
    let e = Gatherer::new(&dark, &settings(Estimator::FluxImportance, 16, 0.1, 0)).irradiance(x, n);
    assert_eq!(e, Vec3::ZERO);
}

/// Every texel holds the same VPL: the low-discrepancy sets' weights sum to
/// `pi R^2 (1 + (2 frac(K a) - 1) / K)` for the rotation `(a, b)`, so the estimate is that
/// times one texel's contribution, for every pixel (a receiver whose disc lies inside the
/// map).
#[test]
fn the_low_discrepancy_sets_reproduce_a_constant_field() {
    let scene = box_scene();
    let x = Vec3::new(0.0, 0.7, 0.0);
    let (xp, np, phi) = (Vec3::new(0.2, 1.0, 0.1), -Vec3::Y, Vec3::splat(1e-3));
    let texels: Vec<_> = (0..32 * 32).map(|k| (k, xp, np, phi)).collect();
    let rsm = common::rsm_with_texels(&scene, 32, &texels);
    let dd = (x - xp).as_dvec3();
    let c = 1e-3 / PI * (np.as_dvec3().dot(dd) * Vec3::Y.as_dvec3().dot(-dd))
        / dd.length_squared().powi(2);
    let radius = 0.15 * 32.0;
    let k = 400.0;
    for (estimator, rotation) in [
        (Estimator::Hammersley, Rotation::Random { seed: 3 }),
        (
            Estimator::BlueNoise,
            Rotation::BlueNoise(BlueNoiseRotation::new(3)),
        ),
    ] {
        for pixel in [[0, 0], [17, 40], [1919, 1079]] {
            let g = Gatherer::new(&rsm, &settings(estimator, 400, 0.15, 3));
            let e = f64::from(g.irradiance_at(pixel, x, Vec3::Y).x);
            let (a, _) = rotation.of(pixel);
            let area = PI * radius * radius * (1.0 + (2.0 * (k * a).fract() - 1.0) / k);
            assert!(
                (e / (c * area) - 1.0).abs() < 400.0 * 6e-8,
                "{estimator} at {pixel:?}: {e} vs {}",
                c * area
            );
        }
    }
}

/// The three samplers' images are the same bits with 1 and 3 threads, and with the
/// interpolation's sample pixels gathered one by one.
#[test]
fn the_samplers_images_do_not_depend_on_the_thread_count() {
    let scene = box_scene();
    let rsm = Rsm::render(&scene, &scene.lights[0], 32);
    let g = camera_gbuffer(&scene);
    for estimator in [
        Estimator::Hammersley,
        Estimator::BlueNoise,
        Estimator::FluxImportance,
    ] {
        let gatherer = Gatherer::new(&rsm, &settings(estimator, 32, 0.2, 9));
        let run = |threads: usize| -> Image {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .expect("pool")
                .install(|| gatherer.radiance_image(&g, &Progress::none()))
                .expect("image")
        };
        let one = run(1);
        assert!(one == run(3), "{estimator}: 1 and 3 threads differ");
        assert!(one.mean().max_element() > 0.0);
        // Pixel by pixel, with each pixel's own samples.
        let width = g.width as usize;
        for p in (0..g.triangle.len()).filter(|&p| g.triangle[p] != NO_TRIANGLE) {
            let pixel = [(p % width) as u32, (p / width) as u32];
            let e = gatherer.irradiance_at(pixel, g.position[p], g.normal[p]);
            assert_eq!(
                one.pixels[p],
                g.albedo[p] * e * (1.0 / std::f32::consts::PI)
            );
        }
    }
}

/// The covered pixels' mask.
fn covered(g: &SurfaceBuffer) -> Vec<bool> {
    g.triangle.iter().map(|&t| t != NO_TRIANGLE).collect()
}

/// The mean over covered 4x4 blocks of the squared block-mean error (all channels), over
/// the squared mean of `target`: how much of the error survives a low-pass filter.
fn blocked_relative_mse(a: &Image, target: &Image, mask: &[bool]) -> f64 {
    let (w, h) = (a.width as usize, a.height as usize);
    let mean_t: f64 = target
        .pixels
        .iter()
        .zip(mask)
        .filter(|(_, m)| **m)
        .map(|(p, _)| f64::from(p.x + p.y + p.z) / 3.0)
        .sum::<f64>()
        / mask.iter().filter(|m| **m).count() as f64;
    let (mut sum, mut blocks) = (0f64, 0usize);
    for bj in (0..h - 3).step_by(4) {
        for bi in (0..w - 3).step_by(4) {
            let ps: Vec<usize> = (0..16).map(|k| (bj + k / 4) * w + bi + k % 4).collect();
            if !ps.iter().all(|&p| mask[p]) {
                continue;
            }
            for c in 0..3 {
                let e: f64 = ps
                    .iter()
                    .map(|&p| f64::from(a.pixels[p][c] - target.pixels[p][c]))
                    .sum::<f64>()
                    / 16.0;
                sum += e * e;
            }
            blocks += 3;
        }
    }
    sum / blocks as f64 / (mean_t * mean_t)
}

/// The figures of `docs/estimators.md` ("Samplers"): on the built-in Cornell box (default
/// settings: 256^2 RSM, `r_max` 0.1), the relative MSE (eps 1e-2, covered pixels, mean
/// over 3 seeds) of each sampler against its own target, beside `unbiased`'s at the same
/// sample count: `hammersley`, `blue-noise` against `Dr`; `flux-importance` against `D`,
/// beside `unbiased` with a disc that covers the whole map (`r_max` = 2, so that its
/// target is `D` too). Also the error after averaging 4x4 pixel blocks (blue noise's
/// point). Prints the table; asserts only what holds with a wide margin. Run with
/// `cargo test --release --test samplers -- --ignored --nocapture`.
#[test]
#[ignore = "slow: release"]
fn the_samplers_error_against_unbiased_on_the_cornell_box() {
    use rsm_reference::study::metrics::{DEFAULT_RELATIVE_EPS, relative_mse};
    let (scene, base) = rsm_reference::scene::file::builtin_cornell().expect("cornell");
    let g = camera_gbuffer(&scene);
    let mask = covered(&g);
    let rsm = Rsm::render(&scene, &scene.lights[0], base.rsm.size);
    let none = Progress::none();
    let image = |estimator, samples, r_max, seed| {
        let mut s = base.gather.clone();
        s.estimator = estimator;
        s.samples = samples;
        s.r_max = r_max;
        s.seed = seed;
        Gatherer::new(&rsm, &s)
            .radiance_image(&g, &none)
            .expect("image")
    };
    let r = base.gather.r_max;
    let dr = image(Estimator::ExhaustiveDisc, 1, r, 0);
    let d = image(Estimator::ExhaustiveMap, 1, r, 0);
    let seeds = 3;
    println!("estimator        r_max  K    target  rel.MSE    vs unbiased  4x4-block rel.MSE");
    for samples in [16u32, 64, 400] {
        let mut rows = Vec::new();
        for (estimator, r_max, target, name) in [
            (Estimator::Unbiased, r, &dr, "Dr"),
            (Estimator::Hammersley, r, &dr, "Dr"),
            (Estimator::BlueNoise, r, &dr, "Dr"),
            (Estimator::Unbiased, 2.0, &d, "D"),
            (Estimator::FluxImportance, r, &d, "D"),
        ] {
            let (mut rel, mut blocked) = (0f64, 0f64);
            for seed in 0..seeds {
                let s = image(estimator, samples, r_max, seed);
                rel += relative_mse(&s, target, DEFAULT_RELATIVE_EPS, Some(&mask)).expect("mse");
                blocked += blocked_relative_mse(&s, target, &mask);
            }
            rows.push((
                estimator,
                r_max,
                name,
                rel / seeds as f64,
                blocked / seeds as f64,
            ));
        }
        for &(estimator, r_max, name, rel, blocked) in &rows {
            let unbiased = if name == "Dr" { rows[0].3 } else { rows[3].3 };
            println!(
                "{:<16} {:<6} {:<4} {:<7} {:<10.3e} {:<12.3} {:.3e}",
                estimator.name(),
                r_max,
                samples,
                name,
                rel,
                rel / unbiased,
                blocked
            );
        }
        // Wide-margin claims: the stratified set beats independent polar samples, and
        // flux importance beats a uniform disc over the whole map, on this scene.
        assert!(
            rows[1].3 < rows[0].3,
            "hammersley vs unbiased at K = {samples}"
        );
        assert!(
            rows[4].3 < rows[3].3,
            "flux-importance vs unbiased r_max 2 at K = {samples}"
        );
    }
}
