//! The shading-normal convention: the incident cosines of the one-bounce integral use the
//! shading normal, areas, solid angles and the Lambertian emitter's cosine the geometric
//! surface (`scene::shading_cosine_factor`, ARCHITECTURE.md).
//! On a smooth-shaded surface whose shading normals differ from its geometric normal, the
//! RSM's exhaustive sum `D`, the light-side `U`, the camera-side `U` and `T` must then agree
//! where nothing occludes; with the paper's flux `rho I dOmega` (the geometric cosine) they
//! would not.
//!
//! Tolerances: two Monte Carlo estimates agree within `SIGMAS` combined standard errors
//! (from their two-halves estimates). `D` is exact for its map but discretised: its error
//! at the finest map `N` is bounded by `|D_N - D_{N/2}|` (the error falls at least as fast
//! as `1/N`, so the error at `N` is at most the change from `N/2` to `N`), and `D` must
//! agree with `U` within `SIGMAS` standard errors of `U` plus that bound.

mod common;

use glam::Vec3;
use rsm_reference::gather::Gatherer;
use rsm_reference::progress::Progress;
use rsm_reference::raster::NO_TRIANGLE;
use rsm_reference::render::camera_gbuffer;
use rsm_reference::rsm::{Rsm, incident_flux};
use rsm_reference::scene::{Light, Scene, SpotLight, Triangle, shading_cosine_factor};
use rsm_reference::settings::{Estimator, GatherSettings, SingularityGuard};
use rsm_reference::trace::{
    Estimate, SceneBvh, true_one_bounce, unoccluded_one_bounce, unoccluded_one_bounce_camera_side,
};

const SIGMAS: f64 = 4.5;

/// The floor's shading normal: the geometric `+y` tilted by 30 degrees toward `-z` (the
/// wall), the same at every vertex, so it differs from the geometric normal everywhere.
fn tilted() -> Vec3 {
    let a = 30f32.to_radians();
    Vec3::new(0.0, a.cos(), -a.sin())
}

/// A lit floor (triangles 0, 1; smooth-shaded with [`tilted`] normals when `smooth`) and a
/// flat wall (triangles 2, 3) standing 10 cm above it, facing the camera; a spot light
/// lights the floor in front of the wall. Nothing stands between floor and wall.
fn scene(smooth: bool) -> Scene {
    let mut tris: Vec<Triangle> = common::floor(0.0, 2.0, 0).to_vec();
    if smooth {
        for t in &mut tris {
            t.normals = [tilted(); 3];
        }
    }
    tris.extend(common::quad(
        Vec3::new(-1.0, 0.1, -0.9),
        Vec3::new(1.0, 0.1, -0.9),
        Vec3::new(1.0, 1.0, -0.9),
        Vec3::new(-1.0, 1.0, -0.9),
        1,
    ));
    let light = Light::Spot(SpotLight {
        position: Vec3::new(0.0, 0.9, 0.2),
        direction: Vec3::new(0.0, -1.0, -0.6).normalize(),
        intensity: Vec3::new(1.0, 2.0, 3.0),
        beam_angle: 30f32.to_radians(),
        cutoff_angle: 40f32.to_radians(),
        falloff: rsm_reference::SpotFalloff::LinearAngle,
    });
    let mut cam = common::camera(Vec3::new(0.0, 0.5, 1.0), Vec3::new(0.0, 0.5, -0.9), 32, 24);
    cam.fov_y_degrees = 45.0;
    common::scene(
        tris,
        vec![common::grey(0.6), common::grey(0.7)],
        cam,
        vec![light],
    )
}

/// `(mean, standard error)` of channel 0 of `e` over the wall's pixels.
fn on_wall(e: &Estimate, wall: &[bool]) -> (f64, f64) {
    let w = e.mean.width;
    let r = e.region(|i, j| wall[(j * w + i) as usize]);
    (f64::from(r.mean.x), f64::from(r.standard_error.x))
}

/// The wall's pixels (triangles 2, 3) of `scene`, and `(mean, standard error)` over them
/// of the camera-side `U`, the light-side `U` and `T`, 2048 samples per pixel each.
#[allow(clippy::type_complexity)]
fn references_on_the_wall(scene: &Scene) -> (Vec<bool>, (f64, f64), (f64, f64), (f64, f64)) {
    let light = &scene.lights[0];
    let bvh = SceneBvh::new(&scene.triangles);
    let g = camera_gbuffer(scene);
    let wall: Vec<bool> = g.triangle.iter().map(|&t| t == 2 || t == 3).collect();
    assert!(wall.iter().filter(|&&w| w).count() > 200);
    let none = Progress::none();
    let spp = 2048;
    let guard = SingularityGuard::None;
    let u_camera = unoccluded_one_bounce_camera_side(scene, &bvh, &g, light, spp, 1, guard, &none)
        .expect("U camera-side");
    let u_light =
        unoccluded_one_bounce(scene, &bvh, &g, light, spp, 2, guard, &none).expect("U light-side");
    let t = true_one_bounce(scene, &bvh, &g, light, spp, 3, &none).expect("T");
    let (uc, ul, tt) = (
        on_wall(&u_camera, &wall),
        on_wall(&u_light, &wall),
        on_wall(&t, &wall),
    );
    (wall, uc, ul, tt)
}

fn assert_agree(name_a: &str, (a, sa): (f64, f64), name_b: &str, (b, sb): (f64, f64)) {
    let se = (sa * sa + sb * sb).sqrt();
    let z = (a - b) / se;
    println!("{name_a} {a:.5e} +- {sa:.1e} vs {name_b} {b:.5e} +- {sb:.1e}: {z:+.2} sigma");
    assert!(a > 0.0 && b > 0.0, "lit");
    assert!(z.abs() < SIGMAS, "{name_a} vs {name_b}: {z:.1} sigma");
}

/// `D` (the exhaustive sum over the whole map) on the wall for a map of `size` texels; with
/// `paper_flux` the flux is divided back by the shading factor, `rho I dOmega` as printed.
fn exhaustive(scene: &Scene, size: u32, paper_flux: bool, wall: &[bool]) -> f64 {
    let light = &scene.lights[0];
    let mut rsm = Rsm::render(scene, light, size);
    if paper_flux {
        let Light::Spot(spot) = light else {
            unreachable!()
        };
        for k in 0..rsm.flux.len() {
            let t = rsm.triangle[k];
            if t == NO_TRIANGLE {
                continue;
            }
            // The floor's shading normal is the same at every vertex (the RSM stores the
            // face normal).
            let tri = &scene.triangles[t as usize];
            let (ng, ns) = tri.facing_normal(tri.normals[0], spot.position - rsm.position[k]);
            let f = shading_cosine_factor(ns, ng, spot.position - rsm.position[k]);
            if f > 0.0 {
                rsm.flux[k] /= f;
            }
        }
    }
    let settings = GatherSettings {
        estimator: Estimator::ExhaustiveMap,
        guard: SingularityGuard::None,
        ..GatherSettings::default()
    };
    let g = camera_gbuffer(scene);
    let d = Gatherer::new(&rsm, &settings)
        .radiance_image(&g, &Progress::none())
        .expect("gather");
    on_wall(&Estimate::exact(d), wall).0
}

#[test]
fn the_shading_factor_is_one_on_flat_faces_and_a_cosine_ratio_otherwise() {
    let n = Vec3::Y;
    let w = Vec3::new(0.3, 0.8, -0.2);
    assert!((shading_cosine_factor(n, n, w) - 1.0).abs() < 1e-7);
    let s = tilted();
    let expected = s.dot(w) / n.dot(w);
    assert_eq!(shading_cosine_factor(s, n, w), expected);
    // The geometric cosine counts by its magnitude; a shading normal facing away gives 0.
    assert_eq!(shading_cosine_factor(s, -n, w), expected);
    assert_eq!(shading_cosine_factor(-s, n, w), 0.0);
    assert_eq!(shading_cosine_factor(s, n, Vec3::X), 0.0);
    // Scale-free in w.
    assert!((shading_cosine_factor(s, n, 7.0 * w) - expected).abs() < 1e-6);
}

#[test]
fn flat_faces_keep_the_papers_flux_bit_for_bit() {
    // The Cornell box has no vertex normals: every texel's flux is rho I dOmega exactly.
    let (scene, _) = rsm_reference::scene::file::builtin_cornell().expect("cornell");
    let light = &scene.lights[0];
    let rsm = Rsm::render(&scene, light, 64);
    let mut covered = 0;
    for j in 0..64 {
        for i in 0..64 {
            let k = (j * 64 + i) as usize;
            if rsm.triangle[k] == NO_TRIANGLE {
                continue;
            }
            let paper = rsm.albedo[k] * incident_flux(&rsm.frame, light, i, j);
            assert_eq!(rsm.flux[k], paper, "texel ({i}, {j})");
            covered += 1;
        }
    }
    assert!(covered > 1000);
}

#[test]
fn d_t_and_both_u_agree_on_a_smooth_shaded_floor() {
    let scene = scene(true);
    let (wall, uc, ul, tt) = references_on_the_wall(&scene);
    // Two independent estimators of U: from the receiver (camera side) and from the light
    // (light side, whose samples' flux carries the incident shading factor).
    assert_agree("U camera-side", uc, "U light-side", ul);
    // Nothing occludes: T = U.
    assert_agree("T", tt, "U camera-side", uc);

    let d_coarse = exhaustive(&scene, 128, false, &wall);
    let d = exhaustive(&scene, 256, false, &wall);
    let discretisation = (d - d_coarse).abs();
    let tolerance = SIGMAS * uc.1 + discretisation;
    println!(
        "D(256) = {d:.5e}, D(128) = {d_coarse:.5e}: |D - U| = {:.2e}, tolerance {tolerance:.2e} \
         ({SIGMAS} sigma of U + {discretisation:.1e})",
        (d - uc.0).abs()
    );
    assert!((d - uc.0).abs() < tolerance, "D {d} vs U {}", uc.0);
    let tolerance_light = SIGMAS * ul.1 + discretisation;
    println!(
        "|D - U light-side| = {:.2e}, tolerance {tolerance_light:.2e}",
        (d - ul.0).abs()
    );
    assert!((d - ul.0).abs() < tolerance_light, "D {d} vs U {}", ul.0);

    // With the paper's flux (geometric cosine at the texel), D misses U by far more.
    let d_paper = exhaustive(&scene, 256, true, &wall);
    println!(
        "D with rho I dOmega: {d_paper:.5e} ({:+.1}% of U)",
        100.0 * (d_paper / uc.0 - 1.0)
    );
    assert!((d_paper - uc.0).abs() > 10.0 * tolerance);

    // And the smooth shading matters: the flat-shaded floor gives a different U.
    let flat = self::scene(false);
    let flat_bvh = SceneBvh::new(&flat.triangles);
    let flat_g = camera_gbuffer(&flat);
    let u_flat = unoccluded_one_bounce_camera_side(
        &flat,
        &flat_bvh,
        &flat_g,
        &flat.lights[0],
        2048,
        1,
        SingularityGuard::None,
        &Progress::none(),
    )
    .expect("U flat");
    let uf = on_wall(&u_flat, &wall);
    println!("U flat-shaded {:.5e} +- {:.1e}", uf.0, uf.1);
    assert!((uf.0 - uc.0).abs() > 10.0 * (uf.1 * uf.1 + uc.1 * uc.1).sqrt());
}

/// A lit floor (triangles 0, 1) and a smooth-shaded wall (triangles 2, 3) standing on it
/// at `z = -0.2`, facing the camera (`+z`), its shading normal tilted 30 degrees down
/// from the geometric one; the spot light hangs straight above the wall, in its plane, so
/// the wall casts no shadow and the floor is lit on both sides.
fn smooth_wall_scene() -> Scene {
    let mut tris: Vec<Triangle> = common::floor(0.0, 2.0, 0).to_vec();
    let mut wall = common::quad(
        Vec3::new(-1.0, 0.1, -0.2),
        Vec3::new(1.0, 0.1, -0.2),
        Vec3::new(1.0, 1.0, -0.2),
        Vec3::new(-1.0, 1.0, -0.2),
        1,
    );
    let a = 30f32.to_radians();
    for t in &mut wall {
        t.normals = [Vec3::new(0.0, -a.sin(), a.cos()); 3];
    }
    tris.extend(wall);
    let light = Light::Spot(SpotLight {
        position: Vec3::new(0.0, 2.0, -0.2),
        direction: Vec3::NEG_Y,
        intensity: Vec3::new(3.0, 2.0, 1.0),
        beam_angle: 40f32.to_radians(),
        cutoff_angle: 50f32.to_radians(),
        falloff: rsm_reference::SpotFalloff::LinearAngle,
    });
    let mut cam = common::camera(
        Vec3::new(0.0, 0.55, 1.5),
        Vec3::new(0.0, 0.55, -0.2),
        32,
        24,
    );
    cam.fov_y_degrees = 40.0;
    common::scene(
        tris,
        vec![common::grey(0.6), common::grey(0.7)],
        cam,
        vec![light],
    )
}

#[test]
fn on_a_smooth_receiver_u_counts_the_emitters_below_its_geometric_surface() {
    // Seen from the wall's receivers, the directions between the geometric and the tilted
    // shading hemisphere point down behind the wall, at the lit floor there. U (no
    // visibility) counts that floor, as D does: both U estimators and D agree. T cannot
    // reach it through the wall: U - T is that (visibility) share, far above the noise.
    let scene = smooth_wall_scene();
    let (wall, uc, ul, tt) = references_on_the_wall(&scene);
    assert_agree("U camera-side", uc, "U light-side", ul);
    let d_coarse = exhaustive(&scene, 128, false, &wall);
    let d = exhaustive(&scene, 256, false, &wall);
    let discretisation = (d - d_coarse).abs();
    let tolerance = SIGMAS * uc.1 + discretisation;
    println!(
        "D(256) = {d:.5e}, D(128) = {d_coarse:.5e}: |D - U| = {:.2e}, tolerance {tolerance:.2e}",
        (d - uc.0).abs()
    );
    assert!((d - uc.0).abs() < tolerance, "D {d} vs U {}", uc.0);
    let z = (uc.0 - tt.0) / (uc.1 * uc.1 + tt.1 * tt.1).sqrt();
    println!(
        "U - T = {:.3e} ({:.1}% of U, {z:.1} sigma)",
        uc.0 - tt.0,
        100.0 * (uc.0 - tt.0) / uc.0
    );
    assert!(z > 10.0, "the floor behind the wall is out of T's reach");
}
