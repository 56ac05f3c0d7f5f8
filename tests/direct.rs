//! Direct light against its closed form, and the frame's determinism.

mod common;

use std::f64::consts::PI;

use glam::Vec3;
use rsm_reference::progress::Progress;
use rsm_reference::raster::NO_TRIANGLE;
use rsm_reference::render::{self, camera_gbuffer};
use rsm_reference::rsm::Rsm;
use rsm_reference::scene::{DirectionalLight, Light, SpotLight, file};
use rsm_reference::settings::ShadowSettings;
use rsm_reference::shading::direct::direct_image;

#[test]
fn spot_light_on_a_plane_gives_rho_over_pi_i_cos_over_d_squared() {
    let spot = SpotLight {
        position: Vec3::new(0.2, 1.5, -0.1),
        direction: Vec3::new(0.1, -1.0, 0.05).normalize(),
        intensity: Vec3::new(3.0, 2.0, 1.0),
        beam_angle: 35f32.to_radians(),
        cutoff_angle: 50f32.to_radians(),
        falloff: rsm_reference::SpotFalloff::LinearAngle,
    };
    let light = Light::Spot(spot.clone());
    let rho = 0.6;
    let cam = common::camera(Vec3::new(0.0, 3.0, 2.0), Vec3::ZERO, 96, 72);
    let scene = common::scene(
        common::floor(0.0, 3.0, 0).to_vec(),
        vec![common::grey(rho)],
        cam,
        vec![light.clone()],
    );
    let g = camera_gbuffer(&scene);
    let rsm = Rsm::render(&scene, &light, 256);
    let img = direct_image(&g, &light, &rsm, &ShadowSettings::default());
    let mut checked = 0;
    for k in 0..g.triangle.len() {
        if g.triangle[k] == NO_TRIANGLE {
            continue;
        }
        let x = g.position[k].as_dvec3();
        let l = spot.position.as_dvec3();
        let d = l - x;
        let dist2 = d.length_squared();
        let w = -d / dist2.sqrt();
        let theta = w.dot(spot.direction.as_dvec3()).clamp(-1.0, 1.0).acos();
        let falloff = if theta <= f64::from(spot.beam_angle) {
            1.0
        } else if theta >= f64::from(spot.cutoff_angle) {
            0.0
        } else {
            (f64::from(spot.cutoff_angle) - theta) / f64::from(spot.cutoff_angle - spot.beam_angle)
        };
        let cos = (d.y / dist2.sqrt()).max(0.0);
        for (c, i) in [3.0, 2.0, 1.0].into_iter().enumerate() {
            let exact = f64::from(rho) / PI * i * falloff * cos / dist2;
            let got = f64::from(img.pixels[k][c]);
            // f32 evaluation: a few ulps of the ~10 operations involved; the falloff's
            // acos near the axis is the least precise part (about 1e-4 rad absolute).
            assert!(
                (got - exact).abs() <= 2e-4 * exact.max(1e-3),
                "pixel {k}: {got} vs {exact} (theta {theta})"
            );
        }
        checked += 1;
    }
    assert!(
        checked > 1000,
        "the floor fills the image ({checked} pixels)"
    );
}

#[test]
fn directional_light_on_a_plane_gives_rho_over_pi_e_cos() {
    let dir = Vec3::new(0.4, -1.0, 0.3).normalize();
    let light = Light::Directional(DirectionalLight {
        direction: dir,
        irradiance: Vec3::new(1.0, 2.0, 3.0),
        region: None,
    });
    let rho = 0.5;
    let cam = common::camera(Vec3::new(0.0, 3.0, 2.0), Vec3::ZERO, 64, 48);
    let scene = common::scene(
        common::floor(0.0, 1.0, 0).to_vec(),
        vec![common::grey(rho)],
        cam,
        vec![light.clone()],
    );
    let g = camera_gbuffer(&scene);
    let rsm = Rsm::render(&scene, &light, 256);
    let img = direct_image(&g, &light, &rsm, &ShadowSettings::default());
    let exact = f64::from(rho) / PI * 2.0 * f64::from(-dir.y);
    let mut checked = 0;
    for k in 0..g.triangle.len() {
        if g.triangle[k] == NO_TRIANGLE {
            continue;
        }
        let got = f64::from(img.pixels[k].y);
        assert!((got / exact - 1.0).abs() < 1e-5, "{got} vs {exact}");
        checked += 1;
    }
    assert!(checked > 200, "{checked} floor pixels");
}

#[test]
fn a_blocker_casts_a_shadow() {
    let light = Light::Spot(SpotLight {
        position: Vec3::new(0.0, 2.0, 0.0),
        direction: -Vec3::Y,
        intensity: Vec3::ONE,
        beam_angle: 40f32.to_radians(),
        cutoff_angle: 45f32.to_radians(),
        falloff: rsm_reference::SpotFalloff::LinearAngle,
    });
    let mut tris = common::floor(0.0, 3.0, 0).to_vec();
    tris.extend(common::floor(1.0, 0.25, 0)); // a small square halfway up
    let cam = common::camera(Vec3::new(0.0, 0.5, 0.01), Vec3::new(0.0, 0.0, 0.0), 16, 16);
    let scene = common::scene(tris, vec![common::grey(0.5)], cam, vec![light.clone()]);
    let g = camera_gbuffer(&scene);
    let rsm = Rsm::render(&scene, &light, 128);
    let img = direct_image(&g, &light, &rsm, &ShadowSettings::default());
    // The camera looks straight down at the floor under the blocker: all in shadow.
    let centre = img.get(8, 8);
    assert_eq!(centre, Vec3::ZERO);
}

#[test]
fn a_render_is_bit_identical_with_one_and_two_threads() {
    let (mut scene, mut settings) = file::builtin_cornell().expect("built-in scene");
    scene.camera.width = 96;
    scene.camera.height = 72;
    settings.rsm.size = 64;
    settings.gather.samples = 64;
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("pool");
        pool.install(|| render::render(&scene, &settings, &Progress::none()).expect("render"))
    };
    let a = run(1);
    let b = run(2);
    let bits = |v: &[Vec3]| {
        v.iter()
            .flat_map(|p| p.to_array().map(f32::to_bits))
            .collect::<Vec<_>>()
    };
    assert_eq!(bits(&a.direct.pixels), bits(&b.direct.pixels));
    assert_eq!(bits(&a.indirect.pixels), bits(&b.indirect.pixels));
    assert_eq!(bits(&a.rsms[0].flux), bits(&b.rsms[0].flux));
    assert!(a.indirect.mean().x > 0.0);
}
