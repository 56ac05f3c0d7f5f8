//! The RSM's flux: the sum of `Phi_p / rho` over the map is the light's flux into the map.

mod common;

use std::f64::consts::PI;

use glam::Vec3;
use rsm_reference::rsm::Rsm;
use rsm_reference::scene::{DirectionalLight, Light, MapRegion, SpotLight};
use rsm_reference::testing::rectangle_solid_angle;

fn spot(beam_deg: f32, cutoff_deg: f32) -> SpotLight {
    SpotLight {
        position: Vec3::new(0.0, 1.0, 0.0),
        direction: Vec3::new(0.0, -1.0, 0.0),
        intensity: Vec3::new(2.0, 3.0, 5.0),
        beam_angle: beam_deg.to_radians(),
        cutoff_angle: cutoff_deg.to_radians(),
        falloff: rsm_reference::SpotFalloff::LinearAngle,
    }
}

/// `int I falloff dOmega` over the cone, closed form for the linear-in-angle falloff:
/// `2 pi I [1 - (sin c - sin b) / (c - b)]` (or `2 pi I (1 - cos c)` when `b = c`).
fn cone_flux(intensity: f64, beam: f64, cutoff: f64) -> f64 {
    if cutoff - beam < 1e-12 {
        return 2.0 * PI * intensity * (1.0 - cutoff.cos());
    }
    2.0 * PI * intensity * (1.0 - (cutoff.sin() - beam.sin()) / (cutoff - beam))
}

fn flux_over_albedo(rsm: &Rsm) -> [f64; 3] {
    let mut s = [0f64; 3];
    for (f, a) in rsm.flux.iter().zip(&rsm.albedo) {
        if a.x > 0.0 {
            s[0] += f64::from(f.x / a.x);
            s[1] += f64::from(f.y / a.y);
            s[2] += f64::from(f.z / a.z);
        }
    }
    s
}

#[test]
fn texel_solid_angles_sum_to_the_square_pyramid() {
    // A square pyramid of half-angle a subtends 4 asin(sin^2 a).
    for deg in [10.0f64, 45.0, 70.0, 85.0] {
        let t = deg.to_radians().tan();
        let n = 64;
        let mut total = 0.0;
        for j in 0..n {
            for i in 0..n {
                let u0 = -t + 2.0 * t * i as f64 / n as f64;
                let u1 = -t + 2.0 * t * (i + 1) as f64 / n as f64;
                let v0 = -t + 2.0 * t * j as f64 / n as f64;
                let v1 = -t + 2.0 * t * (j + 1) as f64 / n as f64;
                total += rectangle_solid_angle(u0, u1, v0, v1);
            }
        }
        let exact = 4.0 * (deg.to_radians().sin().powi(2)).asin();
        assert!((total - exact).abs() < 1e-12, "{deg}: {total} vs {exact}");
    }
}

#[test]
fn solid_angle_of_a_small_texel_is_cos_cubed_times_its_area() {
    // Far off axis, a tiny texel at (u, v) subtends dA / (1 + u^2 + v^2)^(3/2).
    let (u, v, h) = (1.3f64, -0.4f64, 1e-4f64);
    let exact = rectangle_solid_angle(u, u + h, v, v + h);
    let (uc, vc) = (u + h / 2.0, v + h / 2.0);
    let approx = h * h / (1.0 + uc * uc + vc * vc).powf(1.5);
    assert!((exact / approx - 1.0).abs() < 1e-6, "{exact} vs {approx}");
}

#[test]
fn spot_rsm_flux_sums_to_the_intensity_integral_over_the_cone() {
    let (beam, cutoff) = (30.0f32, 60.0f32);
    let mut errors = Vec::new();
    for size in [64u32, 128, 256] {
        let light = Light::Spot(spot(beam, cutoff));
        let (t, m) = (
            common::floor(0.0, 100.0, 0).to_vec(),
            vec![common::grey(0.5)],
        );
        let cam = common::camera(Vec3::new(0.0, 2.0, 2.0), Vec3::ZERO, 8, 8);
        let scene = common::scene(t, m, cam, vec![light.clone()]);
        let rsm = Rsm::render(&scene, &light, size);
        assert_eq!(
            rsm.covered_texels(),
            (size * size) as usize,
            "every texel sees the floor"
        );
        let sum = flux_over_albedo(&rsm);
        for (c, intensity) in [2.0, 3.0, 5.0].into_iter().enumerate() {
            let exact = cone_flux(
                intensity,
                f64::from(beam).to_radians(),
                f64::from(cutoff).to_radians(),
            );
            let rel = (sum[c] - exact) / exact;
            if c == 0 {
                errors.push(rel.abs());
            }
            // The texel-centre rule errs only where the falloff's slope changes (at the beam
            // and cutoff circles); the error falls as 1/N^2 (checked below).
            assert!(
                rel.abs() < 2e-3,
                "size {size} channel {c}: {} vs {exact}",
                sum[c]
            );
        }
    }
    // Second order convergence: each doubling of N cuts the error by about 4 (at least 2.5).
    assert!(
        errors[0] / errors[1] > 2.5 && errors[1] / errors[2] > 2.5,
        "{errors:?}"
    );
}

#[test]
fn spot_rsm_with_beam_covering_the_whole_map_is_exact() {
    // Beam = cutoff = 60 degrees: a texel whose centre lies within 60 degrees of the axis
    // gets the full intensity (2 W/sr in red), any other none, so the sum is exactly twice
    // the sum of those texels' exact solid angles (up to the f32 rounding of the flux).
    let light = Light::Spot(spot(60.0, 60.0));
    let (t, m) = (
        common::floor(0.0, 1000.0, 0).to_vec(),
        vec![common::grey(0.25)],
    );
    let cam = common::camera(Vec3::new(0.0, 2.0, 2.0), Vec3::ZERO, 8, 8);
    let scene = common::scene(t, m, cam, vec![light.clone()]);
    let size = 32;
    let rsm = Rsm::render(&scene, &light, size);
    let tan = 60f64.to_radians().tan();
    let mut expected = 0.0;
    for j in 0..size {
        for i in 0..size {
            let u = -tan + 2.0 * tan * (f64::from(i) + 0.5) / f64::from(size);
            let v = tan - 2.0 * tan * (f64::from(j) + 0.5) / f64::from(size);
            if (u * u + v * v).sqrt().atan() < 60f64.to_radians() {
                expected += 2.0 * rsm.frame.texel_solid_angle(i, j);
            }
        }
    }
    let sum = flux_over_albedo(&rsm)[0];
    assert!((sum / expected - 1.0).abs() < 1e-5, "{sum} vs {expected}");
}

#[test]
fn directional_rsm_flux_is_irradiance_times_area() {
    let irradiance = Vec3::new(1.5, 2.0, 0.5);
    let light = Light::Directional(DirectionalLight {
        direction: Vec3::new(0.0, -1.0, 0.0),
        irradiance,
        region: Some(MapRegion {
            center: Vec3::ZERO,
            size: 2.0,
        }),
    });
    let (t, m) = (
        common::floor(0.0, 10.0, 0).to_vec(),
        vec![common::grey(0.8)],
    );
    let cam = common::camera(Vec3::new(0.0, 2.0, 2.0), Vec3::ZERO, 8, 8);
    let scene = common::scene(t, m, cam, vec![light.clone()]);
    let rsm = Rsm::render(&scene, &light, 128);
    assert_eq!(rsm.covered_texels(), 128 * 128);
    let sum = flux_over_albedo(&rsm);
    for (c, e) in [1.5f64, 2.0, 0.5].into_iter().enumerate() {
        let exact = e * 4.0;
        assert!((sum[c] / exact - 1.0).abs() < 1e-5, "{} vs {exact}", sum[c]);
    }
}

#[test]
fn directional_map_fitted_to_the_bounds_covers_a_tilted_scene() {
    // No region: the map is fitted to the scene, so every texel of a light-facing square
    // sees it, and the flux is E times the square's projected area.
    let dir = Vec3::new(0.3, -1.0, 0.2).normalize();
    let light = Light::Directional(DirectionalLight {
        direction: dir,
        irradiance: Vec3::ONE,
        region: None,
    });
    let (t, m) = (common::floor(0.0, 1.0, 0).to_vec(), vec![common::grey(0.5)]);
    let cam = common::camera(Vec3::new(0.0, 2.0, 2.0), Vec3::ZERO, 8, 8);
    let scene = common::scene(t, m, cam, vec![light.clone()]);
    let rsm = Rsm::render(&scene, &light, 256);
    let sum = flux_over_albedo(&rsm)[0];
    // Projected area of the 2x2 floor perpendicular to the light: 4 |cos|.
    let exact = 4.0 * f64::from(dir.y.abs());
    // The texel grid resolves the floor's slanted outline to about one texel along its
    // perimeter: relative error below perimeter * texel / area, about 4 / 256.
    assert!((sum / exact - 1.0).abs() < 4.0 / 256.0, "{sum} vs {exact}");
}

#[test]
fn the_solid_angle_grid_equals_the_per_texel_formula_bit_for_bit() {
    let light = Light::Spot(spot(30.0, 70.0));
    let (t, m) = (
        common::floor(0.0, 10.0, 0).to_vec(),
        vec![common::grey(0.5)],
    );
    let cam = common::camera(Vec3::new(0.0, 2.0, 2.0), Vec3::ZERO, 8, 8);
    let scene = common::scene(t, m, cam, vec![light.clone()]);
    let rsm = Rsm::render(&scene, &light, 37);
    let grid = rsm.frame.texel_solid_angles();
    for j in 0..37 {
        for i in 0..37 {
            let a = rsm.frame.texel_solid_angle(i, j);
            assert_eq!(
                grid[(j * 37 + i) as usize].to_bits(),
                a.to_bits(),
                "texel ({i}, {j})"
            );
        }
    }
}
