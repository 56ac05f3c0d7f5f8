//! Screen-space interpolation of the gather: exactness at factor 1, a flat wall, a depth
//! edge, determinism across thread counts, cancellation and validation.

mod common;

use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use glam::Vec3;
use rsm_reference::Error;
use rsm_reference::gather::Gatherer;
use rsm_reference::progress::Progress;
use rsm_reference::raster::{NO_TRIANGLE, SurfaceBuffer};
use rsm_reference::render::camera_gbuffer;
use rsm_reference::rsm::Rsm;
use rsm_reference::scene::{Light, Material, Scene, SpotLight, Triangle};
use rsm_reference::settings::{
    Estimator, GatherSettings, InterpolationSettings, Settings, SingularityGuard,
};
use rsm_reference::testing::{Interpolated, interpolate, progress_units, sample_coordinates};

fn p(x: f32, y: f32, z: f32) -> Vec3 {
    Vec3::new(x, y, z)
}

fn spot(position: Vec3, target: Vec3, intensity: f32, cutoff_deg: f32) -> Light {
    Light::Spot(SpotLight {
        position,
        direction: (target - position).normalize(),
        intensity: Vec3::splat(intensity),
        beam_angle: (cutoff_deg - 10.0).to_radians(),
        cutoff_angle: cutoff_deg.to_radians(),
        falloff: rsm_reference::SpotFalloff::LinearAngle,
    })
}

/// A wall in the plane z = 0 (x in [-5, 5], y in [-1, 5], facing +z, quad 0) and a reddish
/// floor in front of it (y = -1, z in [0, 5], quad 1), both lit by a spot: the floor's
/// texels light the wall indirectly. The camera looks straight at the wall from 3 m and
/// sees nothing else.
fn wall_scene(width: u32, height: u32) -> Scene {
    let mut t: Vec<Triangle> = Vec::new();
    t.extend(common::quad(
        p(-5.0, -1.0, 0.0),
        p(5.0, -1.0, 0.0),
        p(5.0, 5.0, 0.0),
        p(-5.0, 5.0, 0.0),
        0,
    ));
    t.extend(common::quad(
        p(-5.0, -1.0, 5.0),
        p(5.0, -1.0, 5.0),
        p(5.0, -1.0, 0.0),
        p(-5.0, -1.0, 0.0),
        1,
    ));
    let materials = vec![
        common::grey(0.7),
        Material {
            name: "red".into(),
            albedo: p(0.8, 0.3, 0.2),
        },
    ];
    let cam = common::camera(p(0.0, 1.0, 3.0), p(0.0, 1.0, 0.0), width, height);
    let light = spot(p(0.0, 2.5, 3.5), p(0.0, -0.5, 0.5), 10.0, 60.0);
    common::scene(t, materials, cam, vec![light])
}

/// A wall in the plane z = 0 (x in [-5, 5], y in [-3, 5], quad 0) and a unit cube in front
/// of it (x, y, z in [0.5, 1.5], quads 1..=6), lit by a spot; the camera looks at the wall
/// from 3.5 m and sees the cube's front and left faces against it.
fn box_scene(width: u32, height: u32, target: Vec3) -> Scene {
    let mut t: Vec<Triangle> = Vec::new();
    t.extend(common::quad(
        p(-5.0, -3.0, 0.0),
        p(5.0, -3.0, 0.0),
        p(5.0, 5.0, 0.0),
        p(-5.0, 5.0, 0.0),
        0,
    ));
    let (a, b) = (0.5, 1.5);
    let faces = [
        [p(a, a, b), p(b, a, b), p(b, b, b), p(a, b, b)], // front, +z
        [p(b, a, a), p(a, a, a), p(a, b, a), p(b, b, a)], // back, -z
        [p(a, a, a), p(a, a, b), p(a, b, b), p(a, b, a)], // left, -x
        [p(b, a, b), p(b, a, a), p(b, b, a), p(b, b, b)], // right, +x
        [p(a, b, b), p(b, b, b), p(b, b, a), p(a, b, a)], // top, +y
        [p(a, a, a), p(b, a, a), p(b, a, b), p(a, a, b)], // bottom, -y
    ];
    for f in faces {
        t.extend(common::quad(f[0], f[1], f[2], f[3], 1));
    }
    let materials = vec![
        common::grey(0.7),
        Material {
            name: "green".into(),
            albedo: p(0.2, 0.7, 0.3),
        },
    ];
    let cam = common::camera(p(0.0, 1.0, 3.5), target, width, height);
    let light = spot(p(-1.0, 3.0, 3.0), p(0.5, 0.5, 0.5), 10.0, 60.0);
    common::scene(t, materials, cam, vec![light])
}

fn gather_settings(estimator: Estimator, samples: u32, r_max: f32) -> GatherSettings {
    GatherSettings {
        samples,
        r_max,
        estimator,
        seed: 7,
        guard: SingularityGuard::None,
    }
}

fn diagonal(scene: &Scene) -> f32 {
    let (lo, hi) = scene.bounds();
    (hi - lo).length()
}

fn covered(g: &SurfaceBuffer) -> usize {
    g.triangle.iter().filter(|&&t| t != NO_TRIANGLE).count()
}

/// The four cell corners (pixel indices) of pixel `(i, j)`, and whether it is a sample.
fn corners(g: &SurfaceBuffer, k: u32, i: u32, j: u32) -> ([usize; 4], bool) {
    let cols = sample_coordinates(g.width, k);
    let rows = sample_coordinates(g.height, k);
    let span = |c: &[u32], q: u32| {
        let lo = ((q / k) as usize).min(c.len() - 2);
        (c[lo], c[lo + 1])
    };
    let (i0, i1) = span(&cols, i);
    let (j0, j1) = span(&rows, j);
    let is_sample = cols.contains(&i) && rows.contains(&j);
    (
        [
            g.index(i0, j0),
            g.index(i1, j0),
            g.index(i0, j1),
            g.index(i1, j1),
        ],
        is_sample,
    )
}

fn run(
    gatherer: &Gatherer,
    g: &SurfaceBuffer,
    s: &InterpolationSettings,
    scene: &Scene,
) -> Interpolated {
    interpolate(gatherer, g, s, diagonal(scene), &Progress::none()).expect("interpolate")
}

#[test]
fn factor_one_equals_the_full_gather_bit_for_bit() {
    // Looking at the wall's right edge: some pixels are empty.
    let scene = box_scene(90, 70, p(4.0, 1.0, 0.0));
    let g = camera_gbuffer(&scene);
    let n_covered = covered(&g);
    assert!(n_covered > 0 && n_covered < g.triangle.len(), "{n_covered}");
    let rsm = Rsm::render(&scene, &scene.lights[0], 64);
    for estimator in [Estimator::Unbiased, Estimator::Paper] {
        let gatherer = Gatherer::new(&rsm, &gather_settings(estimator, 100, 0.1));
        let s = gatherer
            .radiance_image(&g, &Progress::none())
            .expect("gather");
        let settings = InterpolationSettings {
            factor: 1,
            ..InterpolationSettings::default()
        };
        let out = run(&gatherer, &g, &settings, &scene);
        assert_eq!(out.image.width, s.width);
        assert_eq!(out.image.height, s.height);
        for (a, b) in out.image.pixels.iter().zip(&s.pixels) {
            assert_eq!(
                a.to_array().map(f32::to_bits),
                b.to_array().map(f32::to_bits)
            );
        }
        assert_eq!(out.recomputed_pixels, 0);
        assert_eq!(out.recomputed_fraction, 0.0);
        assert!(out.recomputed.iter().all(|&r| !r));
        assert_eq!(out.samples_computed, n_covered);
    }
}

#[test]
fn a_flat_wall_is_interpolated_everywhere_and_matches_the_full_gather() {
    let scene = wall_scene(160, 120);
    let g = camera_gbuffer(&scene);
    assert!(
        g.triangle.iter().all(|&t| t == 0 || t == 1),
        "only the wall is seen"
    );
    let rsm = Rsm::render(&scene, &scene.lights[0], 128);
    // The exhaustive disc: the smooth expectation of the sampled estimators, so that the
    // interpolation error is measured against a smooth S, not the pattern's aliasing.
    let gatherer = Gatherer::new(&rsm, &gather_settings(Estimator::ExhaustiveDisc, 1, 0.3));
    let s = gatherer
        .radiance_image(&g, &Progress::none())
        .expect("gather");
    let settings = InterpolationSettings::default();
    let out = run(&gatherer, &g, &settings, &scene);
    assert_eq!(out.recomputed_pixels, 0);
    assert_eq!(out.recomputed_fraction, 0.0);
    let cols = sample_coordinates(g.width, settings.factor);
    let rows = sample_coordinates(g.height, settings.factor);
    assert_eq!(out.samples_computed, cols.len() * rows.len());

    let (mut num, mut den, mut max_rel) = (0f64, 0f64, 0f64);
    let s_max = s
        .pixels
        .iter()
        .map(|v| v.max_element())
        .fold(0.0f32, f32::max);
    assert!(s_max > 0.0, "the wall receives indirect light");
    for (k, (a, b)) in out.image.pixels.iter().zip(&s.pixels).enumerate() {
        let d = (*a - *b).as_dvec3();
        num += d.length_squared();
        den += b.as_dvec3().length_squared();
        max_rel = max_rel.max(d.abs().max_element() / f64::from(s_max));
        // The samples themselves are exact.
        let (i, j) = (k as u32 % g.width, k as u32 / g.width);
        if cols.contains(&i) && rows.contains(&j) {
            assert_eq!(a, b);
        }
    }
    let rel_mse = num / den;
    let s_min = s
        .pixels
        .iter()
        .map(|v| v.max_element())
        .fold(f32::INFINITY, f32::min);
    eprintln!(
        "flat wall: S from {s_min:.3e} to {s_max:.3e}; relative MSE sum |I - S|^2 / sum |S|^2 \
         {rel_mse:.3e}, max |I - S| / max S {max_rel:.3e}"
    );
    // S varies over the wall (so the interpolation has work to do) ...
    assert!(s_min < 0.5 * s_max, "S from {s_min} to {s_max}");
    // ... smoothly: measured relative MSE 4.5e-7 and max error 1.2e-3 of max S (bilinear
    // interpolation of a smooth field over 4-pixel cells: error ~ h^2/8 |f''|). The bounds
    // leave a factor of about 10 for other platforms' rounding and changes of the gather.
    assert!(rel_mse < 5e-6, "relative MSE {rel_mse}");
    assert!(max_rel < 1e-2, "max relative error {max_rel}");
}

#[test]
fn a_depth_edge_is_recomputed_and_flat_regions_are_not() {
    let scene = box_scene(200, 150, p(0.0, 1.0, 0.0));
    let g = camera_gbuffer(&scene);
    let rsm = Rsm::render(&scene, &scene.lights[0], 64);
    let gatherer = Gatherer::new(&rsm, &gather_settings(Estimator::Unbiased, 64, 0.1));
    let s = gatherer
        .radiance_image(&g, &Progress::none())
        .expect("gather");
    let settings = InterpolationSettings::default();
    let k = settings.factor;
    let out = run(&gatherer, &g, &settings, &scene);
    // Quads: 0 the wall, 1 the cube's front (+z), 3 its left face (-x); faces of different
    // quads differ by 90 degrees in normal or by 1.5 m in position, so they are never
    // suitable for one another.
    let quad = |q: usize| g.triangle[q] / 2;
    let (mut edge, mut flat) = (0, 0);
    for j in 0..g.height {
        for i in 0..g.width {
            let q = g.index(i, j);
            assert_ne!(g.triangle[q], NO_TRIANGLE, "the wall fills the view");
            let (c, is_sample) = corners(&g, k, i, j);
            if is_sample {
                assert!(!out.recomputed[q]);
                assert_eq!(out.image.pixels[q], s.pixels[q]);
                continue;
            }
            let same = c.iter().filter(|&&c| quad(c) == quad(q)).count();
            if same < settings.min_suitable as usize {
                // The cell straddles an edge and too few corners are on the pixel's face.
                assert!(out.recomputed[q], "({i}, {j}) should be recomputed");
                edge += 1;
            } else if same == 4 && (quad(q) == 0 || quad(q) == 1) {
                // Inside the wall or the cube's front, facing the camera.
                assert!(!out.recomputed[q], "({i}, {j}) should be interpolated");
                flat += 1;
            }
            if out.recomputed[q] {
                // Recomputed pixels are gathered fully: exactly S.
                assert_eq!(out.image.pixels[q], s.pixels[q]);
            }
        }
    }
    let n = g.triangle.len();
    eprintln!(
        "depth edge: {edge} edge pixels, {flat} flat pixels of {n}; recomputed fraction {:.4}",
        out.recomputed_fraction
    );
    assert!(edge > 100, "{edge} edge pixels");
    assert!(flat > n / 2, "{flat} flat pixels");
    assert_eq!(
        out.recomputed_pixels,
        out.recomputed.iter().filter(|&&r| r).count()
    );
    assert!((out.recomputed_fraction - out.recomputed_pixels as f64 / n as f64).abs() < 1e-12);
    assert!(out.recomputed_fraction > 0.0 && out.recomputed_fraction < 0.2);
}

#[test]
fn the_result_is_bit_identical_for_any_thread_count() {
    let scene = box_scene(123, 77, p(1.0, 1.0, 0.0));
    let g = camera_gbuffer(&scene);
    let rsm = Rsm::render(&scene, &scene.lights[0], 64);
    let gatherer = Gatherer::new(&rsm, &gather_settings(Estimator::Unbiased, 64, 0.1));
    let settings = InterpolationSettings {
        factor: 5,
        ..InterpolationSettings::default()
    };
    let runs: Vec<Interpolated> = [1, 2, 5]
        .into_iter()
        .map(|threads| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .expect("thread pool")
                .install(|| run(&gatherer, &g, &settings, &scene))
        })
        .collect();
    assert!(runs[0].recomputed_pixels > 0);
    for r in &runs[1..] {
        assert_eq!(r.recomputed, runs[0].recomputed);
        assert_eq!(r.samples_computed, runs[0].samples_computed);
        for (a, b) in r.image.pixels.iter().zip(&runs[0].image.pixels) {
            assert_eq!(
                a.to_array().map(f32::to_bits),
                b.to_array().map(f32::to_bits)
            );
        }
    }
}

#[test]
fn it_stops_when_cancelled() {
    let scene = box_scene(40, 30, p(0.0, 1.0, 0.0));
    let g = camera_gbuffer(&scene);
    let rsm = Rsm::render(&scene, &scene.lights[0], 32);
    let gatherer = Gatherer::new(&rsm, &gather_settings(Estimator::Unbiased, 16, 0.1));
    let progress = Progress::with_cancel(Arc::new(AtomicBool::new(true)));
    let r = interpolate(
        &gatherer,
        &g,
        &InterpolationSettings::default(),
        diagonal(&scene),
        &progress,
    );
    assert!(matches!(r, Err(Error::Interrupted)));
    assert_eq!(progress_units(30, 4), 9 + 30);
    assert_eq!(progress_units(0, 4), 0);
}

fn field_of(r: rsm_reference::Result<()>) -> String {
    match r {
        Err(Error::Parameter { field, .. }) => field,
        other => panic!("expected a parameter error, got {other:?}"),
    }
}

#[test]
fn invalid_settings_are_refused_naming_the_field() {
    assert!(Settings::default().validate().is_ok());
    let d = InterpolationSettings::default();
    assert_eq!(
        (
            d.factor,
            d.normal_threshold_degrees,
            d.distance_threshold,
            d.min_suitable
        ),
        (4, 25.0, 0.05, 3)
    );
    assert!(d.validate().is_ok());
    let cases = [
        (
            InterpolationSettings {
                factor: 0,
                ..d.clone()
            },
            "interpolation.factor",
        ),
        (
            InterpolationSettings {
                factor: 5000,
                ..d.clone()
            },
            "interpolation.factor",
        ),
        (
            InterpolationSettings {
                normal_threshold_degrees: -1.0,
                ..d.clone()
            },
            "interpolation.normal_threshold",
        ),
        (
            InterpolationSettings {
                normal_threshold_degrees: f32::NAN,
                ..d.clone()
            },
            "interpolation.normal_threshold",
        ),
        (
            InterpolationSettings {
                normal_threshold_degrees: 181.0,
                ..d.clone()
            },
            "interpolation.normal_threshold",
        ),
        (
            InterpolationSettings {
                distance_threshold: -0.1,
                ..d.clone()
            },
            "interpolation.distance_threshold",
        ),
        (
            InterpolationSettings {
                distance_threshold: f32::INFINITY,
                ..d.clone()
            },
            "interpolation.distance_threshold",
        ),
        (
            InterpolationSettings {
                min_suitable: 0,
                ..d.clone()
            },
            "interpolation.min_suitable",
        ),
        (
            InterpolationSettings {
                min_suitable: 5,
                ..d.clone()
            },
            "interpolation.min_suitable",
        ),
    ];
    let scene = box_scene(8, 6, p(0.0, 1.0, 0.0));
    let g = camera_gbuffer(&scene);
    let rsm = Rsm::render(&scene, &scene.lights[0], 16);
    let gatherer = Gatherer::new(&rsm, &gather_settings(Estimator::Unbiased, 4, 0.1));
    for (bad, field) in cases {
        assert_eq!(field_of(bad.validate()), field);
        let settings = Settings {
            interpolation: bad.clone(),
            ..Settings::default()
        };
        assert_eq!(field_of(settings.validate()), field);
        let r = interpolate(&gatherer, &g, &bad, 1.0, &Progress::none()).map(|_| ());
        assert_eq!(field_of(r), field);
    }
    // The scene diagonal must be a positive length.
    for diag in [0.0, -1.0, f32::NAN] {
        let r = interpolate(&gatherer, &g, &d, diag, &Progress::none()).map(|_| ());
        assert_eq!(field_of(r), "scene diagonal");
    }
}
