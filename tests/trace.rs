//! The reference integrators: two independent estimators of `T` agree, `T = U` where
//! nothing occludes, `T` against a closed form, `D` converges to `U`, traced direct light
//! against the shadow-mapped one, determinism and cancellation. The tests of the ground
//! truth run for each light type (spot, directional, point).
//!
//! Tolerances come from the estimates' own noise: two quantities `a, b` with standard
//! errors `se_a, se_b` (from the two-halves estimate, see `rsm_reference::trace::Estimate`)
//! must satisfy `|a - b| < 4.5 sqrt(se_a^2 + se_b^2)`, a 4.5-sigma bound (false alarm rate
//! about 7e-6 per comparison for Gaussian noise).

mod common;

use std::f64::consts::PI;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use glam::{DVec3, Vec3};
use rsm_reference::Error;
use rsm_reference::gather::Gatherer;
use rsm_reference::progress::Progress;
use rsm_reference::raster::NO_TRIANGLE;
use rsm_reference::render::camera_gbuffer;
use rsm_reference::rsm::Rsm;
use rsm_reference::scene::{DirectionalLight, Light, PointLight, Scene, SpotLight, Triangle};
use rsm_reference::settings::{Estimator, GatherSettings, ShadowSettings, SingularityGuard};
use rsm_reference::shading::direct::direct_image;
use rsm_reference::trace::{
    Estimate, RegionStat, SceneBvh, direct_traced, light_visibility, true_one_bounce,
    true_one_bounce_light_side, unoccluded_one_bounce, unoccluded_one_bounce_camera_side,
};

const SIGMAS: f64 = 4.5;

fn spot(position: Vec3, direction: Vec3, beam_deg: f32, cutoff_deg: f32) -> Light {
    Light::Spot(SpotLight {
        position,
        direction: direction.normalize(),
        intensity: Vec3::new(1.0, 0.8, 0.6),
        beam_angle: beam_deg.to_radians(),
        cutoff_angle: cutoff_deg.to_radians(),
        falloff: rsm_reference::SpotFalloff::LinearAngle,
    })
}

/// The three light types for the open box of [`open_box_scene`]: its spot, a directional
/// light from above (through the open top) and a point light hanging inside.
fn open_box_lights() -> [Light; 3] {
    [
        spot(
            Vec3::new(0.05, 0.95, 0.0),
            Vec3::new(0.0, -1.0, 0.1),
            35.0,
            55.0,
        ),
        Light::Directional(DirectionalLight {
            direction: Vec3::new(0.15, -1.0, 0.1).normalize(),
            irradiance: Vec3::new(1.0, 2.0, 3.0),
            region: None,
        }),
        Light::Point(PointLight {
            position: Vec3::new(0.05, 0.8, 0.05),
            intensity: Vec3::new(0.6, 0.8, 1.0),
        }),
    ]
}

/// [`open_box_scene`] lit by `light` instead of its spot.
fn open_box_scene_with(light: &Light, with_block: bool, width: u32, height: u32) -> Scene {
    let mut scene = open_box_scene(with_block, width, height);
    scene.lights = vec![light.clone()];
    scene
}

/// An axis-aligned block from `lo` to `hi` (five faces: no bottom).
fn block(lo: Vec3, hi: Vec3, material: u32) -> Vec<Triangle> {
    let p = Vec3::new;
    let mut t = Vec::new();
    t.extend(common::quad(
        p(lo.x, hi.y, hi.z),
        p(hi.x, hi.y, hi.z),
        p(hi.x, hi.y, lo.z),
        p(lo.x, hi.y, lo.z),
        material,
    ));
    t.extend(common::quad(
        p(lo.x, lo.y, hi.z),
        p(hi.x, lo.y, hi.z),
        p(hi.x, hi.y, hi.z),
        p(lo.x, hi.y, hi.z),
        material,
    ));
    t.extend(common::quad(
        p(hi.x, lo.y, lo.z),
        p(lo.x, lo.y, lo.z),
        p(lo.x, hi.y, lo.z),
        p(hi.x, hi.y, lo.z),
        material,
    ));
    t.extend(common::quad(
        p(lo.x, lo.y, lo.z),
        p(lo.x, lo.y, hi.z),
        p(lo.x, hi.y, hi.z),
        p(lo.x, hi.y, lo.z),
        material,
    ));
    t.extend(common::quad(
        p(hi.x, lo.y, hi.z),
        p(hi.x, lo.y, lo.z),
        p(hi.x, hi.y, lo.z),
        p(hi.x, hi.y, hi.z),
        material,
    ));
    t
}

/// The open box of `common::open_box` (1 m, no ceiling) seen from inside, lit by a spot
/// under its open top; optionally with a block on the floor.
fn open_box_scene(with_block: bool, width: u32, height: u32) -> Scene {
    let (mut t, m) = common::open_box(1.0, 1.0);
    if with_block {
        t.extend(block(
            Vec3::new(-0.15, 0.0, -0.2),
            Vec3::new(0.15, 0.35, 0.1),
            0,
        ));
    }
    let light = spot(
        Vec3::new(0.05, 0.95, 0.0),
        Vec3::new(0.0, -1.0, 0.1),
        35.0,
        55.0,
    );
    let cam = common::camera(
        Vec3::new(0.1, 0.55, 0.45),
        Vec3::new(-0.05, 0.25, -0.5),
        width,
        height,
    );
    common::scene(t, m, cam, vec![light])
}

/// The block of [`open_box_scene`].
const BLOCK: (Vec3, Vec3) = (Vec3::new(-0.15, 0.0, -0.2), Vec3::new(0.15, 0.35, 0.1));

/// Per pixel, whether the receiver is farther than `far` metres from every surface of
/// [`open_box_scene`] other than its own face (the block counts when present, and pixels
/// on the block are excluded). The light-side estimators' noise estimate is reliable only
/// there (see `rsm_reference::trace`): near another lit surface their samples are
/// heavy-tailed.
fn far_from_corners(scene: &Scene, with_block: bool, far: f32) -> Vec<bool> {
    let g = camera_gbuffer(scene);
    (0..g.triangle.len())
        .map(|k| {
            if g.triangle[k] == NO_TRIANGLE {
                return false;
            }
            let x = g.position[k];
            let faces = [x.y, 0.5 - x.x, x.x + 0.5, 0.5 - x.z, x.z + 0.5];
            let room = faces
                .iter()
                .filter(|d| d.abs() > 1e-4)
                .fold(f32::INFINITY, |a, d| a.min(d.abs()));
            let (lo, hi) = BLOCK;
            let outside = (lo - x).max(x - hi).max(Vec3::ZERO);
            let on_block = with_block && (lo - x).max(x - hi).max_element() <= 1e-4;
            let block = if with_block {
                outside.length()
            } else {
                f32::INFINITY
            };
            !on_block && room > far && block > far
        })
        .collect()
}

/// The image mean and a 4 x 3 grid of regions of an estimate, over the pixels `mask`
/// admits.
fn regions(e: &Estimate, mask: &[bool]) -> Vec<(String, RegionStat)> {
    let (w, h) = (e.mean.width, e.mean.height);
    let at = |i: u32, j: u32| mask[(j * w + i) as usize];
    let mut out = vec![("image".to_string(), e.region(at))];
    for rj in 0..3 {
        for ri in 0..4 {
            let r = e.region(|i, j| at(i, j) && i * 4 / w == ri && j * 3 / h == rj);
            if r.pixels >= 10 {
                out.push((format!("region ({ri}, {rj})"), r));
            }
        }
    }
    out
}

/// Asserts that two estimates agree within `SIGMAS` combined standard errors on the mean
/// over `mask` and on every region of it, per channel; prints the numbers.
fn assert_agree(name_a: &str, a: &Estimate, name_b: &str, b: &Estimate, mask: &[bool]) {
    let mut worst = 0f64;
    for ((label, ra), (_, rb)) in regions(a, mask).into_iter().zip(regions(b, mask)) {
        for c in 0..3 {
            let (ma, mb) = (f64::from(ra.mean[c]), f64::from(rb.mean[c]));
            let (sa, sb) = (
                f64::from(ra.standard_error[c]),
                f64::from(rb.standard_error[c]),
            );
            let se = (sa * sa + sb * sb).sqrt();
            let z = (ma - mb) / se.max(1e-30);
            worst = worst.max(z.abs());
            if label == "image" {
                println!(
                    "{name_a} vs {name_b}, {} pixels, channel {c}: {ma:.5e} +- {sa:.1e} vs {mb:.5e} +- {sb:.1e}: {z:+.2} sigma",
                    ra.pixels
                );
                assert!(ma > 0.0, "the image is lit");
            }
            assert!(
                z.abs() < SIGMAS,
                "{label} channel {c}: {name_a} {ma} +- {sa} vs {name_b} {mb} +- {sb} ({z:.1} sigma)"
            );
        }
    }
    println!("{name_a} vs {name_b}: worst region {worst:.2} sigma");
}

#[test]
fn two_independent_estimators_of_t_agree_in_an_occluded_box() {
    for light in open_box_lights() {
        println!("{} light:", light.kind());
        two_estimators_of_t_agree(&open_box_scene_with(&light, true, 32, 24));
    }
}

/// The light-side estimator samples the spot's cone by its falloff's inverse CDF with the
/// closed-form flux; the camera-side one evaluates the falloff: they agree for each.
#[test]
fn two_independent_estimators_of_t_agree_for_every_spot_falloff() {
    for falloff in [
        rsm_reference::SpotFalloff::SmoothstepCos,
        rsm_reference::SpotFalloff::Gltf,
    ] {
        let [mut light, _, _] = open_box_lights();
        if let Light::Spot(s) = &mut light {
            s.falloff = falloff;
        }
        println!("{falloff:?}:");
        two_estimators_of_t_agree(&open_box_scene_with(&light, true, 32, 24));
    }
}

fn two_estimators_of_t_agree(scene: &Scene) {
    let scene = scene.clone();
    let bvh = SceneBvh::new(&scene.triangles);
    let g = camera_gbuffer(&scene);
    let light = &scene.lights[0];
    let none = Progress::none();
    let camera_side = true_one_bounce(&scene, &bvh, &g, light, 256, 1, &none).unwrap();
    let light_side = true_one_bounce_light_side(&scene, &bvh, &g, light, 1024, 2, &none).unwrap();
    let mask = far_from_corners(&scene, true, 0.1);
    assert_agree(
        "T camera-side",
        &camera_side,
        "T light-side",
        &light_side,
        &mask,
    );
    // The block occludes: U (camera-side, every pixel) is measurably brighter than T.
    let u = unoccluded_one_bounce_camera_side(
        &scene,
        &bvh,
        &g,
        light,
        256,
        3,
        SingularityGuard::None,
        &none,
    )
    .unwrap();
    let (t, u) = (camera_side.image_stat(), u.image_stat());
    let se = (t.luminance_error().powi(2) + u.luminance_error().powi(2)).sqrt();
    println!(
        "U - T = {:.4e} +- {se:.1e} ({:.1}% of T)",
        u.luminance_mean() - t.luminance_mean(),
        100.0 * (u.luminance_mean() / t.luminance_mean() - 1.0)
    );
    assert!(u.luminance_mean() - t.luminance_mean() > SIGMAS * se);
}

#[test]
fn t_equals_u_where_nothing_occludes() {
    // Inside an open box (a convex room without its ceiling) nothing stands between two
    // surfaces: T = U. The camera-side U is compared everywhere; the light-side U (the
    // RSM's continuous limit) away from corners, where its noise estimate holds.
    for light in open_box_lights() {
        println!("{} light:", light.kind());
        t_equals_u(&open_box_scene_with(&light, false, 32, 24));
    }
}

fn t_equals_u(scene: &Scene) {
    let scene = scene.clone();
    let bvh = SceneBvh::new(&scene.triangles);
    let g = camera_gbuffer(&scene);
    let light = &scene.lights[0];
    let none = Progress::none();
    let t = true_one_bounce(&scene, &bvh, &g, light, 256, 11, &none).unwrap();
    let u_light = unoccluded_one_bounce(
        &scene,
        &bvh,
        &g,
        light,
        1024,
        12,
        SingularityGuard::None,
        &none,
    )
    .unwrap();
    let u_camera = unoccluded_one_bounce_camera_side(
        &scene,
        &bvh,
        &g,
        light,
        256,
        13,
        SingularityGuard::None,
        &none,
    )
    .unwrap();
    let all = vec![true; g.triangle.len()];
    let far = far_from_corners(&scene, false, 0.1);
    assert_agree("T", &t, "U camera-side", &u_camera, &all);
    assert_agree("T", &t, "U light-side", &u_light, &far);
    assert_agree("U camera-side", &u_camera, "U light-side", &u_light, &far);
}

/// Composite 5-point Gauss–Legendre quadrature of `f` over `[a, b]` with `m` panels.
fn gauss(a: f64, b: f64, m: usize, f: impl Fn(f64) -> f64) -> f64 {
    const X: [f64; 5] = [
        0.0,
        -0.538_469_310_105_683_1,
        0.538_469_310_105_683_1,
        -0.906_179_845_938_664,
        0.906_179_845_938_664,
    ];
    const W: [f64; 5] = [
        0.568_888_888_888_888_9,
        0.478_628_670_499_366_5,
        0.478_628_670_499_366_5,
        0.236_926_885_056_189_1,
        0.236_926_885_056_189_1,
    ];
    let h = (b - a) / m as f64;
    (0..m)
        .map(|k| {
            let c = a + (k as f64 + 0.5) * h;
            X.iter()
                .zip(W)
                .map(|(x, w)| w * f(c + 0.5 * h * x))
                .sum::<f64>()
                * 0.5
                * h
        })
        .sum()
}

/// The exact one-bounce radiance at a receiver `x` facing straight down at height `h`
/// above an infinite floor (albedo `rho_f`) lit by a spot at height `big_h` pointing down:
/// `T = rho_x / pi * integral rho_f / pi * E_f(y) * h^2 / r^4 dA`, with
/// `E_f = I falloff(theta) cos(theta) / d^2`, in polar coordinates around the spot's foot,
/// split at the beam radius (where the falloff has a kink), `m` panels per piece and a
/// periodic trapezoid rule of `m_phi` points in angle (spectrally accurate).
#[allow(clippy::too_many_arguments)]
fn exact_floor_bounce(
    x: DVec3,
    big_h: f64,
    intensity: f64,
    beam: f64,
    cutoff: f64,
    rho_f: f64,
    m: usize,
    m_phi: usize,
) -> f64 {
    let h = x.y;
    let falloff = |th: f64| {
        if th <= beam {
            1.0
        } else if th >= cutoff {
            0.0
        } else {
            (cutoff - th) / (cutoff - beam)
        }
    };
    let radial = |rho: f64| {
        let d2 = rho * rho + big_h * big_h;
        let th = (rho / big_h).atan();
        let e = intensity * falloff(th) * big_h / (d2 * d2.sqrt());
        let mut s = 0.0;
        for k in 0..m_phi {
            let phi = 2.0 * PI * k as f64 / m_phi as f64;
            let (yx, yz) = (rho * phi.cos(), rho * phi.sin());
            let r2 = (yx - x.x).powi(2) + (yz - x.z).powi(2) + h * h;
            s += h * h / (r2 * r2);
        }
        e * s * 2.0 * PI / m_phi as f64 * rho
    };
    let (rb, rc) = (big_h * beam.tan(), big_h * cutoff.tan());
    rho_f / PI * (gauss(0.0, rb, m, radial) + gauss(rb, rc, m, radial)) / PI
}

/// The exact one-bounce radiance at a receiver `x` facing straight down above the square
/// floor `[-half, half]^2` (albedo `rho_f`) whose irradiance is `e_floor(y_x, y_z)`, minus
/// the square `hole` (a shadow, where the floor receives nothing): `rho_f / pi^2 *
/// integral E_f(y) h^2 / r^4 dA` by composite 5-point Gauss–Legendre quadrature with `m`
/// panels per side (the integrand is smooth: `x` is above the floor).
fn exact_square_floor_bounce(
    x: DVec3,
    e_floor: &dyn Fn(f64, f64) -> f64,
    half: f64,
    hole: Option<[f64; 4]>,
    rho_f: f64,
    m: usize,
) -> f64 {
    let h = x.y;
    let over = |x0: f64, x1: f64, z0: f64, z1: f64| {
        gauss(x0, x1, m, |yx| {
            gauss(z0, z1, m, |yz| {
                let r2 = (yx - x.x).powi(2) + (yz - x.z).powi(2) + h * h;
                e_floor(yx, yz) * h * h / (r2 * r2)
            })
        })
    };
    let mut total = over(-half, half, -half, half);
    if let Some([x0, x1, z0, z1]) = hole {
        total -= over(x0, x1, z0, z1);
    }
    rho_f / PI * total / PI
}

#[test]
fn t_agrees_with_a_closed_form_floor_bounce() {
    // A light above a floor of albedo 0.5; a small patch (albedo 0.8) facing down at
    // height 0.5 receives the floor's one bounce. Nothing else is in the scene.
    // * spot (height 1, beam 30, cutoff 45 degrees): its footprint (radius 1) lies inside
    //   the floor (half-side 1.5) and the patch lies outside the cone;
    // * point light at height 1: the patch's shadow falls beyond the floor's edge;
    // * directional light nearly straight down: the patch's shadow is the square below it,
    //   shifted along the light. (Not exactly straight down, so that the shadow is not
    //   aligned with the floor's texel grid; rays with negative-zero components, which
    //   exactly vertical light gives, are covered in tests/trace_bvh.rs.)
    let (big_h, beam, cutoff, intensity) = (1.0f32, 30f32, 45f32, 2.0f32);
    let (px, h, half) = (1.2f32, 0.5f32, 0.1f32);
    let spot = Light::Spot(SpotLight {
        position: Vec3::new(0.0, big_h, 0.0),
        direction: Vec3::NEG_Y,
        intensity: Vec3::splat(intensity),
        beam_angle: beam.to_radians(),
        cutoff_angle: cutoff.to_radians(),
        falloff: rsm_reference::SpotFalloff::LinearAngle,
    });
    let point = Light::Point(PointLight {
        position: Vec3::new(0.0, big_h, 0.0),
        intensity: Vec3::splat(intensity),
    });
    let sun = Vec3::new(0.05, -1.0, 0.02).normalize();
    let directional = Light::Directional(DirectionalLight {
        direction: sun,
        irradiance: Vec3::splat(1.5),
        region: None,
    });
    let sun = sun.as_dvec3();
    // The patch's shadow on the floor: the patch moved along the light by h / |d.y|.
    let (sx, sz) = (f64::from(h) * sun.x / -sun.y, f64::from(h) * sun.z / -sun.y);
    let floor_half = 1.5f64;
    let exact_at = |light: &Light, x: DVec3, fine: bool| -> f64 {
        let (m, m_phi) = if fine { (40, 256) } else { (20, 128) };
        match light {
            Light::Spot(_) => exact_floor_bounce(
                x,
                1.0,
                2.0,
                30f64.to_radians(),
                45f64.to_radians(),
                0.5,
                m,
                m_phi,
            ),
            Light::Point(_) => exact_square_floor_bounce(
                x,
                &|yx, yz| {
                    let d2 = yx * yx + yz * yz + 1.0;
                    2.0 * 1.0 / (d2 * d2.sqrt())
                },
                floor_half,
                None,
                0.5,
                if fine { 60 } else { 30 },
            ),
            Light::Directional(_) => exact_square_floor_bounce(
                x,
                &|_, _| 1.5 * -sun.y,
                floor_half,
                Some([
                    f64::from(px - half) + sx,
                    f64::from(px + half) + sx,
                    f64::from(-half) + sz,
                    f64::from(half) + sz,
                ]),
                0.5,
                if fine { 60 } else { 30 },
            ),
        }
    };
    for light in [spot, point, directional] {
        let mut tris = common::floor(0.0, floor_half as f32, 0).to_vec();
        let patch_first = tris.len() as u32;
        // Facing down (clockwise seen from above).
        tris.extend(common::quad(
            Vec3::new(px - half, h, -half),
            Vec3::new(px + half, h, -half),
            Vec3::new(px + half, h, half),
            Vec3::new(px - half, h, half),
            1,
        ));
        let mut cam = common::camera(Vec3::new(px, 0.2, 0.25), Vec3::new(px, h, 0.0), 24, 24);
        cam.fov_y_degrees = 50.0;
        let scene = common::scene(
            tris,
            vec![common::grey(0.5), common::grey(0.8)],
            cam,
            vec![light.clone()],
        );
        closed_form_case(&scene, patch_first, &|x, fine| exact_at(&light, x, fine));
    }
}

/// Compares the three one-bounce estimators with `exact` on the patch's pixels.
fn closed_form_case(scene: &Scene, patch_first: u32, exact: &dyn Fn(DVec3, bool) -> f64) {
    let light = scene.lights[0].clone();
    let bvh = SceneBvh::new(&scene.triangles);
    let g = camera_gbuffer(scene);
    let none = Progress::none();
    let on_patch: Vec<bool> = g
        .triangle
        .iter()
        .map(|&t| t != NO_TRIANGLE && t >= patch_first)
        .collect();
    let count = on_patch.iter().filter(|&&b| b).count();
    assert!(
        count > 100,
        "the patch fills part of the image ({count} pixels)"
    );

    // The exact mean over the patch's pixels, with its quadrature error shown negligible
    // by halving the panels.
    let mean = |fine: bool| {
        let mut sum = 0.0;
        for (k, _) in on_patch.iter().enumerate().filter(|(_, b)| **b) {
            sum += 0.8 * exact(g.position[k].as_dvec3(), fine);
        }
        sum / count as f64
    };
    let (fine, coarse) = (mean(true), mean(false));
    println!(
        "{} light: exact {fine:.8e}, quadrature change on halving {:.1e}",
        light.kind(),
        (fine - coarse).abs() / fine
    );
    assert!((fine - coarse).abs() < 1e-7 * fine);

    let at = |i: u32, j: u32| on_patch[(j * g.width + i) as usize];
    // Light-side samples of a point light go everywhere, a quarter of them to the floor:
    // more of them for the same precision.
    let light_spp = if matches!(light, Light::Point(_)) {
        8192
    } else {
        2048
    };
    for (name, e) in [
        (
            "T camera-side",
            true_one_bounce(scene, &bvh, &g, &light, 2048, 31, &none).unwrap(),
        ),
        (
            "T light-side",
            true_one_bounce_light_side(scene, &bvh, &g, &light, light_spp, 32, &none).unwrap(),
        ),
        (
            "U light-side",
            unoccluded_one_bounce(
                scene,
                &bvh,
                &g,
                &light,
                light_spp,
                33,
                SingularityGuard::None,
                &none,
            )
            .unwrap(),
        ),
    ] {
        let r = e.region(at);
        let (m, se) = (f64::from(r.mean.x), f64::from(r.standard_error.x));
        println!(
            "{} light, {name}: {m:.6e} +- {se:.1e} vs exact {fine:.6e}: {:+.2} sigma",
            light.kind(),
            (m - fine) / se
        );
        assert!(
            (m - fine).abs() < SIGMAS * se,
            "{} light, {name}: {m} +- {se} vs {fine}",
            light.kind()
        );
        assert!(
            se < 0.01 * fine,
            "{name} is precise enough to mean something ({se} vs {fine})"
        );
    }
}

/// A floor lit by a spot and a wall beside the cone that does not touch the floor: the
/// wall receives the floor's bounce with no singular corner.
/// Lit by `light` in place of the spot when given.
fn floor_and_wall_scene_with(light: Option<Light>) -> Scene {
    let mut tris = common::floor(0.0, 2.0, 0).to_vec();
    let wall_first = tris.len();
    tris.extend(common::quad(
        Vec3::new(-1.0, 0.02, -0.9),
        Vec3::new(1.0, 0.02, -0.9),
        Vec3::new(1.0, 1.0, -0.9),
        Vec3::new(-1.0, 1.0, -0.9),
        1,
    ));
    assert_eq!(wall_first, 2);
    let light = light.unwrap_or_else(|| {
        spot(
            Vec3::new(0.0, 0.9, 0.2),
            Vec3::new(0.0, -0.9, -0.9),
            25.0,
            40.0,
        )
    });
    let mut cam = common::camera(Vec3::new(0.0, 0.4, 1.0), Vec3::new(0.0, 0.2, -0.9), 32, 24);
    cam.fov_y_degrees = 45.0;
    common::scene(
        tris,
        vec![common::grey(0.6), common::grey(0.7)],
        cam,
        vec![light],
    )
}

#[test]
#[ignore]
// slow: run in release by CI (`cargo test --release -- --ignored`)
fn exhaustive_rsm_converges_to_u_as_the_map_grows() {
    // The wall's bottom edge is 2 cm above the lit floor: a near field that the RSM's
    // texels resolve only once they are smaller than the gap, but no corner (no guard is
    // needed). U is the camera-side estimator, whose noise estimate is reliable here.
    // For each light type: the scene's spot, a point light at the spot's position and a
    // directional light slanting toward the wall.
    for light in [
        None,
        Some(Light::Point(PointLight {
            position: Vec3::new(0.0, 0.9, 0.2),
            intensity: Vec3::new(1.0, 0.8, 0.6),
        })),
        Some(Light::Directional(DirectionalLight {
            direction: Vec3::new(0.0, -1.0, -0.4).normalize(),
            irradiance: Vec3::new(1.0, 0.8, 0.6),
            region: None,
        })),
    ] {
        d_converges_to_u(&floor_and_wall_scene_with(light));
    }
}

fn d_converges_to_u(scene: &Scene) {
    let scene = scene.clone();
    println!("{} light:", scene.lights[0].kind());
    let light = &scene.lights[0];
    let bvh = SceneBvh::new(&scene.triangles);
    let g = camera_gbuffer(&scene);
    let none = Progress::none();
    let u = unoccluded_one_bounce_camera_side(
        &scene,
        &bvh,
        &g,
        light,
        16384,
        41,
        SingularityGuard::None,
        &none,
    )
    .unwrap();
    let wall: Vec<bool> = g.triangle.iter().map(|&t| t != NO_TRIANGLE).collect();
    let at = |i: u32, j: u32| wall[(j * g.width + i) as usize];
    let ru = u.region(at);
    let (mu, se) = (f64::from(ru.mean.x), f64::from(ru.standard_error.x));
    println!("U = {mu:.6e} +- {se:.1e} over {} wall pixels", ru.pixels);
    let settings = GatherSettings {
        estimator: Estimator::ExhaustiveMap,
        guard: SingularityGuard::None,
        ..GatherSettings::default()
    };
    let mut errors = Vec::new();
    // Measured (spot): |D - U| = 2.4e-4, 1.4e-4, 1.8e-5 for N = 32, 64, 128 (U's se 6e-6);
    // at N = 16 it is 1.9e-4 (not yet asymptotic) and at N = 256 7.8e-6, within U's noise.
    // Point light (N per cube face): 2.4e-4, 8.4e-5, 2.1e-5 (se 9e-6). The directional
    // light's map covers the whole scene's bounds (4.3 m): at N = 32, 64, 128 its texels
    // are 2 to 8 times the spot's near the wall and the error oscillates as texel rows
    // cross the 2 cm gap (2.3e-4, 4.0e-5, 1.8e-4, se 1.4e-5); from N = 256 it is within
    // U's noise (9.3e-6, then 2.5e-5 at 512), so only 128 -> 256 is a measurable step.
    let sizes: &[u32] = match light {
        Light::Directional(_) => &[128, 256],
        _ => &[32, 64, 128],
    };
    for &size in sizes {
        let rsm = Rsm::render(&scene, light, size);
        let d = Gatherer::new(&rsm, &settings)
            .radiance_image(&g, &none)
            .unwrap();
        let md = Estimate::exact(d).region(at).mean.x as f64;
        let err = (md - mu).abs();
        println!(
            "N = {size:4}: D = {md:.6e}, |D - U| = {err:.2e} ({:.1} sigma of U)",
            err / se
        );
        errors.push((size, err));
    }
    for w in errors.windows(2) {
        // Each step must fall by more than the noise of U could explain.
        assert!(
            w[1].1 + SIGMAS * se < w[0].1,
            "{:?} then {:?} (U's se {se:.1e})",
            w[0],
            w[1]
        );
    }
    // And the finest map's D is within a few tenths of a percent of U.
    assert!(errors[errors.len() - 1].1 < 0.01 * mu);
}

#[test]
fn traced_direct_light_equals_the_shadow_mapped_one_away_from_shadow_edges() {
    let scene = open_box_scene(true, 96, 72);
    let bvh = SceneBvh::new(&scene.triangles);
    let g = camera_gbuffer(&scene);
    let none = Progress::none();
    for light in open_box_lights() {
        let traced = direct_traced(&scene, &bvh, &g, &light, &none).unwrap();
        let visible = light_visibility(&scene, &bvh, &g, &light, &none).unwrap();
        // The point light's cube has six faces of 90 degrees: 768^2 per face resolves
        // about as finely per steradian as the spot's 2048^2 over its 110-degree map.
        let size = if matches!(light, Light::Point(_)) {
            768
        } else {
            2048
        };
        let rsm = Rsm::render(&scene, &light, size);
        let mapped = direct_image(&g, &light, &rsm, &ShadowSettings::default());
        let (w, h) = (g.width as i32, g.height as i32);
        // A pixel is near a shadow edge when the traced visibility differs anywhere in its
        // 5 x 5 neighbourhood (2 pixels), or the surface's normal does (a crease: where an
        // occluder touches the receiver, the shadow map's depth bias lets light leak into
        // the contact shadow, the other side of the crease being unlit back faces).
        let near_edge = |i: i32, j: i32| {
            let k = (j * w + i) as usize;
            (-2..=2).any(|dj| {
                (-2..=2).any(|di| {
                    let (a, b) = (i + di, j + dj);
                    let o = (b * w + a) as usize;
                    a >= 0
                        && b >= 0
                        && a < w
                        && b < h
                        && (visible[o] != visible[k] || g.normal[o].dot(g.normal[k]) < 0.999)
                })
            })
        };
        let (mut compared, mut lit, mut masked) = (0, 0, 0);
        for j in 0..h {
            for i in 0..w {
                let k = (j * w + i) as usize;
                if g.triangle[k] == NO_TRIANGLE {
                    continue;
                }
                if near_edge(i, j) {
                    masked += 1;
                    continue;
                }
                let (a, b) = (traced.pixels[k], mapped.pixels[k]);
                // The same formula in the same f32 arithmetic; only the visibility differs.
                assert!(
                    (a - b).abs().max_element() <= 1e-6 * a.max(b).max_element(),
                    "{} pixel ({i}, {j}): traced {a} vs shadow-mapped {b}",
                    light.kind()
                );
                compared += 1;
                if a.max_element() > 0.0 {
                    lit += 1;
                }
            }
        }
        println!(
            "{}: {compared} pixels equal ({lit} lit), {masked} near shadow edges",
            light.kind()
        );
        assert!(
            lit > 500 && compared > 3 * masked,
            "{compared} compared, {lit} lit, {masked} masked"
        );
    }
}

#[test]
fn results_do_not_depend_on_the_thread_count() {
    let scene = open_box_scene(true, 24, 16);
    let bvh = SceneBvh::new(&scene.triangles);
    let g = camera_gbuffer(&scene);
    let light = &scene.lights[0];
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let none = Progress::none();
            (
                true_one_bounce(&scene, &bvh, &g, light, 8, 5, &none).unwrap(),
                unoccluded_one_bounce(&scene, &bvh, &g, light, 8, 5, SingularityGuard::None, &none)
                    .unwrap(),
                true_one_bounce_light_side(&scene, &bvh, &g, light, 8, 5, &none).unwrap(),
                unoccluded_one_bounce_camera_side(
                    &scene,
                    &bvh,
                    &g,
                    light,
                    8,
                    5,
                    SingularityGuard::None,
                    &none,
                )
                .unwrap(),
                direct_traced(&scene, &bvh, &g, light, &none).unwrap(),
            )
        })
    };
    let (one, two) = (run(1), run(2));
    assert_eq!(one, two, "bit-identical for 1 and 2 threads");
    assert!(one.0.mean.mean().max_element() > 0.0);
    // Another seed gives another image.
    let none = Progress::none();
    let other = true_one_bounce(&scene, &bvh, &g, light, 8, 6, &none).unwrap();
    assert_ne!(other.mean, one.0.mean);
}

#[test]
fn cancellation_and_bad_sample_counts_are_errors() {
    let scene = open_box_scene(false, 8, 6);
    let bvh = SceneBvh::new(&scene.triangles);
    let g = camera_gbuffer(&scene);
    let light = &scene.lights[0];
    let cancelled = Progress::with_cancel(Arc::new(AtomicBool::new(true)));
    assert!(matches!(
        true_one_bounce(&scene, &bvh, &g, light, 4, 0, &cancelled),
        Err(Error::Interrupted)
    ));
    assert!(matches!(
        unoccluded_one_bounce(
            &scene,
            &bvh,
            &g,
            light,
            4,
            0,
            SingularityGuard::None,
            &cancelled
        ),
        Err(Error::Interrupted)
    ));
    assert!(matches!(
        direct_traced(&scene, &bvh, &g, light, &cancelled),
        Err(Error::Interrupted)
    ));
    let none = Progress::none();
    for spp in [0, 1] {
        assert!(matches!(
            true_one_bounce(&scene, &bvh, &g, light, spp, 0, &none),
            Err(Error::Parameter { .. })
        ));
    }
    // Odd counts split unevenly and are accepted.
    let e = true_one_bounce(&scene, &bvh, &g, light, 3, 0, &none).unwrap();
    assert_eq!((e.n_a, e.n_b), (2, 1));
}

#[test]
fn the_standard_error_follows_the_two_halves() {
    // A synthetic estimate: halves differing by 2 in one pixel, equal elsewhere.
    let mut a = rsm_reference::image::Image::new(2, 2);
    let mut b = a.clone();
    a.set(0, 0, Vec3::splat(3.0));
    b.set(0, 0, Vec3::splat(1.0));
    let e = Estimate {
        mean: a.clone(),
        half_a: a,
        half_b: b,
        n_a: 4,
        n_b: 4,
    };
    // |A - B| sqrt(n_a n_b) / spp = 2 * 4 / 8 = 1.
    assert_eq!(e.standard_error().get(0, 0), Vec3::ONE);
    assert_eq!(e.standard_error().get(1, 1), Vec3::ZERO);
    // Over the image: sqrt(1^2) / 4 pixels.
    assert_eq!(e.image_stat().standard_error, Vec3::splat(0.25));
    assert_eq!(e.image_stat().pixels, 4);
    let _unused: DVec3 = DVec3::ZERO;
}

#[test]
fn the_standard_error_matches_the_spread_of_the_mean_over_seeds() {
    // The standard error that T and U report for an image's mean (from the two halves,
    // per pixel, combined over the pixels) against the spread of that mean over K
    // independent seeds. The sample standard deviation of K means has a relative error of
    // about 1 / sqrt(2 (K - 1)), 0.089 for K = 64 (the means, over 768 pixels, are close
    // to normal); the reported errors, averaged over the seeds in quadrature, are far less
    // noisy. So the ratio must lie within 4 x 0.089 of 1.
    let (mut scene, _) = rsm_reference::scene::file::builtin_cornell().unwrap();
    scene.camera.width = 32;
    scene.camera.height = 24;
    let bvh = SceneBvh::new(&scene.triangles);
    let g = camera_gbuffer(&scene);
    let light = &scene.lights[0];
    let none = Progress::none();
    let k = 64u64;
    for name in ["T", "U"] {
        let (mut means, mut se2) = (Vec::new(), 0f64);
        for seed in 0..k {
            let e = if name == "T" {
                true_one_bounce(&scene, &bvh, &g, light, 8, seed, &none)
            } else {
                unoccluded_one_bounce_camera_side(
                    &scene,
                    &bvh,
                    &g,
                    light,
                    8,
                    seed,
                    SingularityGuard::None,
                    &none,
                )
            }
            .unwrap();
            let stat = e.image_stat();
            means.push(f64::from(stat.mean.x));
            se2 += f64::from(stat.standard_error.x).powi(2);
        }
        let m = means.iter().sum::<f64>() / k as f64;
        let spread = (means.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (k - 1) as f64).sqrt();
        let reported = (se2 / k as f64).sqrt();
        let ratio = spread / reported;
        println!(
            "{name}: mean {m:.4e}, spread over seeds {spread:.3e}, reported {reported:.3e}, ratio {ratio:.3}"
        );
        let tol = 4.0 / (2.0 * (k - 1) as f64).sqrt();
        assert!(
            (ratio - 1.0).abs() < tol,
            "{name}: ratio {ratio:.3} (tolerance {tol:.3})"
        );
    }
}
