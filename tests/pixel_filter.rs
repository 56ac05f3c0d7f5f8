//! The references' pixel filter: `center` is the G-buffer's receivers bit for bit, `box`
//! averages over each pixel's area (exact-answer cases at an edge), deterministically for
//! any thread count and tile.

mod common;

use glam::Vec3;
use rsm_reference::render::camera_gbuffer;
use rsm_reference::scene::{Camera, DirectionalLight, Light, PointLight, Scene};
use rsm_reference::settings::{PixelFilter, SingularityGuard};
use rsm_reference::study::decomposition::{StudySettings, references, references_of_rows};
use rsm_reference::trace::Receivers;
use rsm_reference::trace::{self, SceneBvh};
use rsm_reference::{Progress, Triangle};

/// A camera at the origin looking down `-z` with a 90-degree vertical field of view, 3 x 1
/// pixels: the film point `x` (pixels) sees the plane `z = -1` at `X = (2 x / 3 - 1) * 3`.
fn strip_camera() -> Camera {
    Camera {
        eye: Vec3::ZERO,
        target: Vec3::new(0.0, 0.0, -1.0),
        up: Vec3::Y,
        fov_y_degrees: 90.0,
        width: 3,
        height: 1,
    }
}

/// The quad `X >= -0.5` of the plane `z = -1` (film `x >= 1.25`), facing the camera, lit
/// head-on by a directional light of irradiance 1 W/m^2: its radiance is `rho / pi`
/// everywhere, and pixel 1 (film `[1, 2)`) sees it on exactly 3/4 of its area.
fn edge_scene(rho: f32) -> Scene {
    let (x0, x1, y) = (-0.5, 10.0, 10.0);
    let z = -1.0;
    let triangles: Vec<Triangle> = common::quad(
        Vec3::new(x0, -y, z),
        Vec3::new(x1, -y, z),
        Vec3::new(x1, y, z),
        Vec3::new(x0, y, z),
        0,
    )
    .to_vec();
    common::scene(
        triangles,
        vec![common::grey(rho)],
        strip_camera(),
        vec![Light::Directional(DirectionalLight {
            direction: Vec3::new(0.0, 0.0, -1.0),
            irradiance: Vec3::ONE,
            region: None,
        })],
    )
}

fn study(spp: u32, filter: PixelFilter) -> StudySettings {
    StudySettings {
        spp,
        seed: 7,
        pixel_filter: filter,
        ..StudySettings::default()
    }
}

/// Box filter at an edge: the ray-traced direct light of each pixel is the radiance times
/// the fraction of its area that sees the lit plane (0, 3/4, 1). Each sample is `L` or 0,
/// so the estimate is `L` times a binomial proportion: its standard deviation
/// `L sqrt(f (1 - f) / n)` is known exactly, and the estimate lies within 5 of them; the
/// pixels covered fully or not at all are exact. The centre filter gives `L` at pixel 1
/// (its centre sees the plane) and no noise.
#[test]
fn box_filter_gives_the_area_fraction_at_an_edge() {
    let rho = 0.6;
    let scene = edge_scene(rho);
    let l = rho * std::f32::consts::FRAC_1_PI;
    let n = 4096;
    let refs = references(
        &scene,
        &study(n, PixelFilter::Box),
        SingularityGuard::None,
        &Progress::none(),
    )
    .unwrap();
    let d = &refs.direct_traced.pixels;
    assert_eq!(d[0], Vec3::ZERO);
    assert_eq!(d[2], Vec3::splat(l));
    let f = 0.75f64;
    let sd = f64::from(l) * (f * (1.0 - f) / f64::from(n)).sqrt();
    let err = (f64::from(d[1].x) - f * f64::from(l)).abs();
    assert!(
        err < 5.0 * sd,
        "pixel 1: {} vs {} (sd {sd})",
        d[1].x,
        f * f64::from(l)
    );
    assert_eq!(d[1].x, d[1].y);
    // The estimate's own standard error agrees with the exact one (one degree of freedom
    // per channel: within a factor of 4, a loose bound that holds with probability > 0.99).
    let est = refs
        .direct_traced_estimate
        .as_ref()
        .expect("box: an estimate");
    let se = f64::from(est.standard_error().pixels[1].x);
    assert!(se > sd / 40.0 && se < 4.0 * sd, "se {se} vs {sd}");
    assert_eq!(est.standard_error().pixels[2], Vec3::ZERO);
    // One plane alone: no bounce, T and U are zero.
    assert!(refs.t.mean.pixels.iter().all(|p| *p == Vec3::ZERO));
    assert!(refs.u.mean.pixels.iter().all(|p| *p == Vec3::ZERO));

    let centre = references(
        &scene,
        &study(8, PixelFilter::Center),
        SingularityGuard::None,
        &Progress::none(),
    )
    .unwrap();
    assert_eq!(
        centre.direct_traced.pixels,
        vec![Vec3::ZERO, Vec3::splat(l), Vec3::splat(l)]
    );
    assert!(centre.direct_traced_estimate.is_none());
}

/// A small room with a point light: the scene of the determinism checks.
fn room() -> Scene {
    let (triangles, materials) = common::open_box(1.0, 0.8);
    let mut camera = common::camera(Vec3::new(0.0, 0.9, -1.4), Vec3::new(0.0, 0.3, 0.0), 20, 14);
    camera.fov_y_degrees = 55.0;
    common::scene(
        triangles,
        materials,
        camera,
        vec![Light::Point(PointLight {
            position: Vec3::new(0.1, 0.6, 0.1),
            intensity: Vec3::splat(0.4),
        })],
    )
}

/// The `_filtered` integrators with the centre filter are the G-buffer integrators bit for
/// bit (the default references are unchanged), and the centre direct light is exact.
#[test]
fn centre_filter_is_the_gbuffer_receivers_bit_for_bit() {
    let scene = room();
    let g = camera_gbuffer(&scene);
    let bvh = SceneBvh::new(&scene.triangles);
    let light = &scene.lights[0];
    let p = Progress::none();
    let receivers = Receivers {
        scene: &scene,
        bvh: &bvh,
        gbuffer: &g,
        filter: PixelFilter::Center,
        seed: 3,
    };
    let t = trace::true_one_bounce(&scene, &bvh, &g, light, 6, 3, &p).unwrap();
    let tf = trace::true_one_bounce_filtered(&receivers, light, 6, 3, &p).unwrap();
    assert_eq!(t, tf);
    let guard = SingularityGuard::None;
    let u =
        trace::unoccluded_one_bounce_camera_side(&scene, &bvh, &g, light, 6, 3, guard, &p).unwrap();
    let uf = trace::unoccluded_one_bounce_camera_side_filtered(&receivers, light, 6, 3, guard, &p)
        .unwrap();
    assert_eq!(u, uf);
    let d = trace::direct_traced(&scene, &bvh, &g, light, &p).unwrap();
    let df = trace::direct_traced_filtered(&receivers, light, 4, &p).unwrap();
    assert_eq!(d, df.mean);
    assert!(df.standard_error().pixels.iter().all(|p| *p == Vec3::ZERO));
}

/// The box filter's images are the same bits for one thread and two, and a band of rows
/// (a tile) is the frame's rows; its T differs from the centre filter's (the receivers
/// moved), with the same mean within the noise over the image.
#[test]
fn box_filter_is_deterministic_for_threads_and_tiles() {
    let scene = room();
    let settings = study(8, PixelFilter::Box);
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| {
                references(&scene, &settings, SingularityGuard::None, &Progress::none()).unwrap()
            })
    };
    let (one, two) = (run(1), run(2));
    assert_eq!(one.t, two.t);
    assert_eq!(one.u, two.u);
    assert_eq!(one.direct_traced, two.direct_traced);
    let band = references_of_rows(
        &scene,
        &settings,
        SingularityGuard::None,
        5..9,
        &Progress::none(),
    )
    .unwrap();
    let w = scene.camera.width as usize;
    assert_eq!(band.t.mean.pixels, one.t.mean.pixels[5 * w..9 * w]);
    assert_eq!(band.u.half_b.pixels, one.u.half_b.pixels[5 * w..9 * w]);
    assert_eq!(
        band.direct_traced_estimate.unwrap().half_a.pixels,
        one.direct_traced_estimate.as_ref().unwrap().half_a.pixels[5 * w..9 * w]
    );
    let centre = references(
        &scene,
        &study(8, PixelFilter::Center),
        SingularityGuard::None,
        &Progress::none(),
    )
    .unwrap();
    assert_ne!(centre.t.mean, one.t.mean);
}
