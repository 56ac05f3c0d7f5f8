//! The point light: its cube-map RSM conserves flux, its direct light has the closed form
//! `rho / pi * I cos / r^2`, the cube's shadows are lit where nothing blocks (across face
//! edges too), the sampled gather's expectation is the disc-limited exhaustive sum where
//! discs cross face edges, and results do not depend on the thread count. The ground-truth
//! tests for every light type are in `tests/trace.rs`.

mod common;

use std::f64::consts::PI;

use glam::Vec3;
use rsm_reference::gather::Gatherer;
use rsm_reference::progress::Progress;
use rsm_reference::raster::NO_TRIANGLE;
use rsm_reference::render::camera_gbuffer;
use rsm_reference::rsm::Rsm;
use rsm_reference::scene::generate::closed_room;
use rsm_reference::scene::{Light, PointLight, Scene};
use rsm_reference::settings::{Estimator, GatherSettings, ShadowSettings, SingularityGuard};
use rsm_reference::shading::direct::direct_image;
use rsm_reference::testing::CubeGather;

const SIGMAS: f64 = 4.5;

/// The generated closed room (6 x 3 x 8 m, blocks and spheres) lit by a point light in the
/// middle of the room instead of its spot.
fn room_with_point_light(width: u32, height: u32) -> (Scene, PointLight) {
    let mut scene = closed_room(2000);
    let point = PointLight {
        position: Vec3::new(3.0, 1.6, 4.1),
        intensity: Vec3::new(2.0, 1.5, 1.0),
    };
    scene.lights = vec![Light::Point(point.clone())];
    scene.camera.width = width;
    scene.camera.height = height;
    (scene, point)
}

#[test]
fn cube_rsm_flux_in_a_closed_room_is_four_pi_times_the_intensity() {
    // Every direction from the light hits a surface, so every texel is covered and
    // sum_p Phi_p / rho_p = I * sum_p dOmega_p = 4 pi I. Flat-shaded, so that the flux
    // has no shading-normal factor (the room's spheres are smooth-shaded).
    let (mut scene, point) = room_with_point_light(16, 16);
    for t in &mut scene.triangles {
        t.normals = [t.geometric_normal(); 3];
    }
    for size in [7, 64] {
        let rsm = Rsm::render(&scene, &scene.lights[0], size);
        let texels = 6 * (size * size) as usize;
        assert_eq!(rsm.flux.len(), texels);
        assert_eq!(
            rsm.covered_texels(),
            texels,
            "a closed room covers the cube"
        );
        let mut sum = [0f64; 3];
        for (f, a) in rsm.flux.iter().zip(&rsm.albedo) {
            sum[0] += f64::from(f.x) / f64::from(a.x);
            sum[1] += f64::from(f.y) / f64::from(a.y);
            sum[2] += f64::from(f.z) / f64::from(a.z);
        }
        for (c, &total) in sum.iter().enumerate() {
            let exact = 4.0 * PI * f64::from(point.intensity[c]);
            // Each term is I dOmega rounded to f32 (dOmega, then the product), times rho,
            // then divided by rho in f64: at most three f32 roundings, 3 * 2^-24 relative;
            // all terms are positive, so the sum's relative error is within the same bound.
            let bound = 3.0 * f64::from(f32::EPSILON) / 2.0 * exact;
            println!(
                "N = {size}, channel {c}: {total} vs {exact}: {:.1e} (bound {bound:.1e})",
                total - exact
            );
            assert!((total - exact).abs() <= bound);
        }
        // The depth plane is the distance along each face's axis: positive, and at most
        // the texel's distance from the light.
        for (k, (&d, p)) in rsm.depth.iter().zip(&rsm.position).enumerate() {
            let r = (*p - point.position).length();
            assert!(
                d > 0.0 && d <= r * (1.0 + 1e-6),
                "texel {k}: depth {d}, distance {r}"
            );
        }
    }
}

#[test]
fn point_light_on_a_plane_gives_rho_over_pi_i_cos_over_d_squared() {
    // A floor seen from above, lit by a point light: the shadow map (the cube's -Y face and
    // its four neighbours, the floor reaching far beyond 45 degrees) must find every floor
    // point lit. With PCF (radius 1) too, where the receiver faces the light within 53
    // degrees (tan <= 4/3, so that a tap one texel away differs in depth by less than the
    // slope-scaled bias): that region holds the -Y face's edges (45 degrees), where taps
    // are re-projected into the side faces.
    let point = PointLight {
        position: Vec3::new(0.2, 0.8, -0.1),
        intensity: Vec3::new(3.0, 2.0, 1.0),
    };
    let light = Light::Point(point.clone());
    let rho = 0.6;
    let cam = common::camera(Vec3::new(0.0, 3.0, 2.0), Vec3::ZERO, 96, 72);
    let scene = common::scene(
        common::floor(0.0, 3.0, 0).to_vec(),
        vec![common::grey(rho)],
        cam,
        vec![light.clone()],
    );
    let g = camera_gbuffer(&scene);
    let rsm = Rsm::render(&scene, &light, 128);
    for pcf_radius in [0, 1] {
        let settings = ShadowSettings {
            pcf_radius,
            ..ShadowSettings::default()
        };
        let img = direct_image(&g, &light, &rsm, &settings);
        let (mut checked, mut at_edges) = (0, 0);
        for k in 0..g.triangle.len() {
            if g.triangle[k] == NO_TRIANGLE {
                continue;
            }
            let x = g.position[k].as_dvec3();
            let d = point.position.as_dvec3() - x;
            let dist2 = d.length_squared();
            let cos = (d.y / dist2.sqrt()).max(0.0);
            if pcf_radius > 0 && cos < 0.6 {
                continue;
            }
            if (cos - 0.5f64.sqrt()).abs() < 0.03 {
                at_edges += 1;
            }
            for c in 0..3 {
                let exact = f64::from(rho) / PI * f64::from(point.intensity[c]) * cos / dist2;
                let got = f64::from(img.pixels[k][c]);
                // f32 evaluation of about ten operations: a few ulps.
                assert!(
                    (got - exact).abs() <= 1e-5 * exact,
                    "PCF {pcf_radius}, pixel {k}: {got} vs {exact}"
                );
            }
            checked += 1;
        }
        println!("PCF {pcf_radius}: {checked} pixels, {at_edges} near the -Y face's edges");
        assert!(
            checked > 600,
            "the floor fills the image ({checked} pixels)"
        );
        assert!(at_edges > 50, "{at_edges} pixels near the face edges");
    }
}

/// Whether the disc of radius `r` texels around `centre` leaves the face `[0, n]^2`.
fn crosses_an_edge(centre: glam::Vec2, r: f32, n: f32) -> bool {
    centre.x - r < 0.0 || centre.y - r < 0.0 || centre.x + r > n || centre.y + r > n
}

#[test]
fn the_unbiased_estimator_converges_to_exhaustive_disc_across_face_edges() {
    // S (unbiased) with independent patterns (seeds) averages to Dr: its expectation, also
    // where the disc crosses a face edge and is re-projected into the neighbouring faces.
    // The tolerance is the seed-to-seed spread of the region means. A singularity guard
    // keeps the samples bounded (both estimators use it, so Dr is still S's expectation).
    let (scene, _) = room_with_point_light(48, 36);
    let light = &scene.lights[0];
    let size = 32;
    let rsm = Rsm::render(&scene, light, size);
    let g = camera_gbuffer(&scene);
    let none = Progress::none();
    let base = GatherSettings {
        samples: 400,
        r_max: 0.2,
        guard: SingularityGuard::MinDistance(0.1),
        ..GatherSettings::default()
    };
    let cube = CubeGather::new(&rsm.frame);
    let r = base.r_max * size as f32;
    // Regions: receivers whose disc crosses an edge, by home face, and those inside.
    let region: Vec<Option<usize>> = (0..g.triangle.len())
        .map(|k| {
            if g.triangle[k] == NO_TRIANGLE {
                return None;
            }
            let (face, centre) = cube.home(g.position[k])?;
            Some(if crosses_an_edge(centre, r, size as f32) {
                face
            } else {
                6
            })
        })
        .collect();
    let counts: Vec<usize> = (0..7)
        .map(|f| region.iter().filter(|&&r| r == Some(f)).count())
        .collect();
    println!("pixels per region (faces 0-5 crossing, 6 inside): {counts:?}");
    assert!(
        counts[..6].iter().sum::<usize>() > 300,
        "many receivers' discs cross an edge"
    );
    let mean_over = |img: &rsm_reference::image::Image, f: usize| -> [f64; 3] {
        let mut s = [0f64; 3];
        for (k, p) in img.pixels.iter().enumerate() {
            if region[k] == Some(f) {
                for c in 0..3 {
                    s[c] += f64::from(p[c]);
                }
            }
        }
        s.map(|v| v / counts[f] as f64)
    };
    let dr = Gatherer::new(
        &rsm,
        &GatherSettings {
            estimator: Estimator::ExhaustiveDisc,
            ..base.clone()
        },
    )
    .radiance_image(&g, &none)
    .unwrap();
    let seeds = 64u64;
    let samples: Vec<Vec<[f64; 3]>> = (0..seeds)
        .map(|seed| {
            let s = Gatherer::new(
                &rsm,
                &GatherSettings {
                    estimator: Estimator::Unbiased,
                    seed,
                    ..base.clone()
                },
            )
            .radiance_image(&g, &none)
            .unwrap();
            (0..7).map(|f| mean_over(&s, f)).collect()
        })
        .collect();
    let mut worst = 0f64;
    for f in 0..7 {
        if counts[f] < 20 {
            continue;
        }
        let d = mean_over(&dr, f);
        for c in 0..3 {
            let m = samples.iter().map(|v| v[f][c]).sum::<f64>() / seeds as f64;
            let var =
                samples.iter().map(|v| (v[f][c] - m).powi(2)).sum::<f64>() / (seeds - 1) as f64;
            let se = (var / seeds as f64).sqrt();
            if d[c] == 0.0 {
                // Receivers that see only coplanar texels in their discs (the ceiling):
                // every term is zero, sampled or not.
                println!("region {f} ({} px), channel {c}: S = Dr = 0", counts[f]);
                assert_eq!(m, 0.0);
                continue;
            }
            let z = (m - d[c]) / se.max(1e-30);
            worst = worst.max(z.abs());
            println!(
                "region {f} ({} px), channel {c}: S {m:.5e} +- {se:.1e} vs Dr {:.5e}: {z:+.2} sigma",
                counts[f], d[c]
            );
            assert!(z.abs() < SIGMAS, "region {f} channel {c}: {z:.2} sigma");
        }
    }
    println!("worst {worst:.2} sigma");
}

#[test]
fn exhaustive_map_sums_all_six_faces() {
    // exhaustive-map against an f64 sum of the closed form over every texel of the cube.
    let (scene, _) = room_with_point_light(8, 6);
    let light = &scene.lights[0];
    let rsm = Rsm::render(&scene, light, 12);
    let g = camera_gbuffer(&scene);
    let settings = GatherSettings {
        estimator: Estimator::ExhaustiveMap,
        ..GatherSettings::default()
    };
    let gatherer = Gatherer::new(&rsm, &settings);
    for k in (0..g.triangle.len()).filter(|&k| g.triangle[k] != NO_TRIANGLE) {
        let (x, n) = (g.position[k], g.normal[k]);
        let e = gatherer.irradiance(x, n);
        let mut twin = [0f64; 3];
        for p in 0..rsm.flux.len() {
            if rsm.triangle[p] == NO_TRIANGLE {
                continue;
            }
            let gt = f64::from(rsm_reference::testing::geometry_term(
                x,
                n,
                rsm.position[p],
                rsm.normal[p],
                0.0,
            ));
            for (c, t) in twin.iter_mut().enumerate() {
                *t += gt * f64::from(rsm.flux[p][c]) / PI;
            }
        }
        for c in 0..3 {
            // f32 lanes within blocks of 1024 texels: at most 1024 * 2^-24 relative of the
            // sum of non-negative terms.
            assert!(
                (f64::from(e[c]) - twin[c]).abs() <= 1024.0 * 6e-8 * twin[c] + 1e-30,
                "pixel {k}: {} vs {}",
                e[c],
                twin[c]
            );
        }
    }
}

#[test]
fn point_light_frames_and_references_do_not_depend_on_the_thread_count() {
    use rsm_reference::render;
    use rsm_reference::trace::{SceneBvh, true_one_bounce, unoccluded_one_bounce};
    let (scene, _) = room_with_point_light(24, 18);
    let mut settings = rsm_reference::settings::Settings::default();
    settings.rsm.size = 16;
    settings.gather.samples = 64;
    settings.gather.r_max = 0.3;
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let none = Progress::none();
            let mut images = Vec::new();
            for estimator in Estimator::ALL {
                let mut s = settings.clone();
                s.gather.estimator = estimator;
                let frame = render::render(&scene, &s, &none).unwrap();
                images.push(frame.combined);
            }
            let bvh = SceneBvh::new(&scene.triangles);
            let g = camera_gbuffer(&scene);
            let light = &scene.lights[0];
            let t = true_one_bounce(&scene, &bvh, &g, light, 4, 9, &none).unwrap();
            let u =
                unoccluded_one_bounce(&scene, &bvh, &g, light, 4, 9, SingularityGuard::None, &none)
                    .unwrap();
            (images, t, u)
        })
    };
    let (one, two) = (run(1), run(2));
    assert!(one.0 == two.0, "frames bit-identical for 1 and 2 threads");
    assert!(one.1 == two.1 && one.2 == two.2, "T and U bit-identical");
    assert!(one.0.iter().all(|i| i.mean().max_element() > 0.0));
}

#[test]
fn a_disc_across_face_edges_never_sums_more_than_the_whole_cube() {
    // Dr counts every texel at most once (a neighbouring face's texels by the fraction the
    // disc covers), D every texel once: Dr <= D for every receiver, also with a disc as
    // large as the map (r_max = 1), which reaches far into the neighbouring faces; and a
    // larger disc covers more, so Dr grows with r_max for every receiver.
    let (scene, _) = room_with_point_light(40, 30);
    let light = &scene.lights[0];
    let rsm = Rsm::render(&scene, light, 16);
    let g = camera_gbuffer(&scene);
    let none = Progress::none();
    let image = |estimator, r_max| {
        let settings = GatherSettings {
            estimator,
            r_max,
            ..GatherSettings::default()
        };
        Gatherer::new(&rsm, &settings)
            .radiance_image(&g, &none)
            .unwrap()
    };
    let d = image(Estimator::ExhaustiveMap, 0.1);
    let mut previous: Option<rsm_reference::image::Image> = None;
    for r_max in [0.1, 0.3, 1.0] {
        let dr = image(Estimator::ExhaustiveDisc, r_max);
        let (mut sum_dr, mut sum_d) = (0f64, 0f64);
        for (k, (a, b)) in dr.pixels.iter().zip(&d.pixels).enumerate() {
            for c in 0..3 {
                // Both are sums of the same non-negative f32 terms, in f64 and in f32
                // blocks: 1e-5 relative covers the difference in rounding.
                assert!(
                    a[c] <= b[c] * (1.0 + 1e-5) + 1e-30,
                    "pixel {k} channel {c}, r_max {r_max}: Dr {} > D {}",
                    a[c],
                    b[c]
                );
                if let Some(p) = &previous {
                    let q = p.pixels[k][c];
                    assert!(
                        q <= a[c] * (1.0 + 1e-9) + 1e-30,
                        "pixel {k}: Dr fell: {q} -> {}",
                        a[c]
                    );
                }
            }
            sum_dr += f64::from(a[0]);
            sum_d += f64::from(b[0]);
        }
        println!("r_max {r_max}: mean Dr / D = {:.4}", sum_dr / sum_d);
        previous = Some(dr);
    }
}
