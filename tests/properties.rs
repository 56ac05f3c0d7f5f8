//! Property tests over random but valid scenes and parameters (proptest).
//!
//! Scenes: a floor quad and one to three random triangles inside the unit box, random grey
//! or coloured albedos; a random camera outside the box looking at it; a random spot light
//! (inside the box, aimed at a random point), directional light (from above) or point light
//! (inside the box, its RSM a cube map); random RSM
//! size, sample count, `r_max`, estimator, singularity guard, tiny resolutions.
//!
//! * every pixel of the direct, indirect and combined images is finite and non-negative,
//!   for every estimator (the gather reads its buffers through bounds-checked slices, so a
//!   read outside them would panic and fail the test);
//! * the gather at arbitrary receivers (inside, outside or far away from the map) is
//!   finite, non-negative and does not panic;
//! * `exhaustive-map` equals an independent f64 loop over the RSM's texels of the
//!   closed form of `docs/definitions.md`, within a tolerance derived from f32 rounding;
//! * the ground truth T and U (2 samples per pixel) are finite and non-negative.

use std::f64::consts::PI;

use glam::{DVec3, Vec3};
use proptest::prelude::*;
use rsm_reference::gather::Gatherer;
use rsm_reference::progress::Progress;
use rsm_reference::raster::NO_TRIANGLE;
use rsm_reference::render;
use rsm_reference::rsm::Rsm;
use rsm_reference::scene::{
    Camera, DirectionalLight, Light, Material, PointLight, Scene, SpotLight, Triangle,
};
use rsm_reference::settings::{Estimator, GatherSettings, Settings, SingularityGuard};

fn v3() -> impl Strategy<Value = Vec3> {
    (0.0f32..1.0, 0.0f32..1.0, 0.0f32..1.0).prop_map(|(x, y, z)| Vec3::new(x, y, z))
}

fn unit_dir() -> impl Strategy<Value = Vec3> {
    (-1.0f32..1.0, -1.0f32..1.0, -1.0f32..1.0)
        .prop_filter("non-zero", |(x, y, z)| x * x + y * y + z * z > 0.01)
        .prop_map(|(x, y, z)| Vec3::new(x, y, z).normalize())
}

fn triangle(material: u32) -> impl Strategy<Value = Triangle> {
    (v3(), v3(), v3()).prop_filter_map("degenerate", move |(a, b, c)| {
        let n = rsm_reference::scene::mesh::face_normal([a, b, c])?;
        ((b - a).cross(c - a).length() > 1e-3).then_some(Triangle {
            positions: [a, b, c],
            normals: [n; 3],
            material,
        })
    })
}

fn light() -> impl Strategy<Value = Light> {
    prop_oneof![
        (v3(), v3(), 0.0f32..3.0, 1.0f32..89.0, 0.0f32..1.0).prop_filter_map(
            "spot aimed at itself",
            |(p, t, i, cutoff, beam)| {
                let position = Vec3::new(p.x, 0.2 + 0.75 * p.y, p.z);
                let direction = (t - position).try_normalize()?;
                Some(Light::Spot(SpotLight {
                    position,
                    direction,
                    intensity: Vec3::new(i, 0.5 * i, 0.25 * i),
                    beam_angle: (beam * cutoff).to_radians(),
                    cutoff_angle: cutoff.to_radians(),
                    falloff: rsm_reference::SpotFalloff::LinearAngle,
                }))
            }
        ),
        (unit_dir(), 0.0f32..3.0).prop_map(|(d, e)| Light::Directional(DirectionalLight {
            direction: Vec3::new(d.x, -0.2 - d.y.abs(), d.z).normalize(),
            irradiance: Vec3::splat(e),
            region: None,
        })),
        (v3(), 0.0f32..3.0).prop_map(|(p, i)| Light::Point(PointLight {
            position: Vec3::new(p.x, 0.2 + 0.75 * p.y, p.z),
            intensity: Vec3::new(i, 0.5 * i, 0.25 * i),
        })),
    ]
}

fn camera() -> impl Strategy<Value = Camera> {
    (unit_dir(), 1.5f32..3.0, 20.0f32..100.0, 2u32..14, 2u32..14).prop_map(
        |(d, r, fov, width, height)| {
            let target = Vec3::splat(0.5);
            let eye = target + r * d;
            let up = if d.y.abs() > 0.9 { Vec3::Z } else { Vec3::Y };
            Camera {
                eye,
                target,
                up,
                fov_y_degrees: fov,
                width,
                height,
            }
        },
    )
}

fn estimator() -> impl Strategy<Value = Estimator> {
    prop::sample::select(Estimator::ALL.to_vec())
}

fn gather_settings() -> impl Strategy<Value = GatherSettings> {
    (
        1u32..48,
        0.005f32..2.0,
        estimator(),
        any::<u64>(),
        prop::option::of(0.0005f32..0.2),
    )
        .prop_map(|(samples, r_max, estimator, seed, d)| GatherSettings {
            samples,
            r_max,
            estimator,
            seed: seed >> 1,
            guard: d.map_or(SingularityGuard::None, SingularityGuard::MinDistance),
        })
}

fn scene() -> impl Strategy<Value = (Scene, Settings)> {
    (
        prop::collection::vec((0u32..3).prop_flat_map(triangle), 1..4),
        prop::collection::vec((0.0f32..=1.0, 0.0f32..=1.0, 0.0f32..=1.0), 3),
        camera(),
        prop::collection::vec(light(), 1..3),
        2u32..24,
        gather_settings(),
    )
        .prop_map(|(extra, albedos, camera, lights, size, gather)| {
            let (a, b, c, d) = (
                Vec3::ZERO,
                Vec3::new(0.0, 0.0, 1.0),
                Vec3::new(1.0, 0.0, 1.0),
                Vec3::X,
            );
            let mut triangles = vec![
                Triangle {
                    positions: [a, b, c],
                    normals: [Vec3::Y; 3],
                    material: 0,
                },
                Triangle {
                    positions: [a, c, d],
                    normals: [Vec3::Y; 3],
                    material: 0,
                },
            ];
            triangles.extend(extra);
            let materials = albedos
                .into_iter()
                .enumerate()
                .map(|(k, (r, g, b))| Material {
                    name: format!("m{k}"),
                    albedo: Vec3::new(r, g, b),
                })
                .collect();
            let mut settings = Settings::default();
            settings.rsm.size = size;
            settings.gather = gather;
            let scene = Scene {
                source: "<proptest>".into(),
                triangles,
                materials,
                textures: Default::default(),
                camera,
                lights,
                skipped_triangles: 0,
            };
            (scene, settings)
        })
}

fn finite_non_negative(name: &str, pixels: &[Vec3]) -> Result<(), TestCaseError> {
    for (k, p) in pixels.iter().enumerate() {
        prop_assert!(
            p.is_finite() && p.min_element() >= 0.0,
            "{name} pixel {k} is {p}"
        );
    }
    Ok(())
}

/// The closed form of `docs/definitions.md` in f64, summed over every covered texel of `rsm`:
/// `(L, B)` with `L = rho/pi * sum_p Phi_p/pi * max(0, n_p.(x-x_p)) max(0, n.(x_p-x)) / den^2`
/// and `B` the same sum with both cosines replaced by `|x - x_p|` (the scale of the f32
/// rounding error of the cosines).
fn closed_form(rsm: &Rsm, x: Vec3, n: Vec3, rho: Vec3, guard: SingularityGuard) -> (DVec3, DVec3) {
    let (x, n) = (x.as_dvec3(), n.as_dvec3());
    let d_min = f64::from(guard.min_distance());
    let mut sum = DVec3::ZERO;
    let mut bound = DVec3::ZERO;
    for k in 0..rsm.triangle.len() {
        if rsm.triangle[k] == NO_TRIANGLE {
            continue;
        }
        let (x_p, n_p, phi) = (
            rsm.position[k].as_dvec3(),
            rsm.normal[k].as_dvec3(),
            rsm.flux[k].as_dvec3(),
        );
        let d = x - x_p;
        let d2 = d.length_squared();
        if d2 <= 1e-12 {
            continue; // the receiver is at the texel: no contribution (settings.rs)
        }
        let den = d2.max(d_min * d_min);
        let g = n_p.dot(d).max(0.0) * (-n.dot(d)).max(0.0) / (den * den);
        sum += phi / PI * g;
        bound += phi / PI * d2 / (den * den);
    }
    let rho = rho.as_dvec3() / PI;
    (rho * sum, rho * bound)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(1024))]

    /// Every output pixel of a render is finite and non-negative, for every estimator.
    #[test]
    fn rendered_pixels_are_finite_and_non_negative((scene, settings) in scene()) {
        let frame = render::render(&scene, &settings, &Progress::none()).expect("render");
        finite_non_negative("direct", &frame.direct.pixels)?;
        finite_non_negative("indirect", &frame.indirect.pixels)?;
        finite_non_negative("combined", &frame.combined.pixels)?;
        for rsm in &frame.rsms {
            finite_non_negative("rsm flux", &rsm.flux)?;
        }
    }

    /// `exhaustive-map` equals the sum of the per-texel closed forms, computed in f64.
    ///
    /// Tolerance: each f32 term is off by a few ulps in its distance and by about
    /// `4 eps |d|` in each cosine (a dot product of three products), so by at most
    /// `16 eps` times the term's bound `Phi/pi |d|^2 / den^2`; the f32 partial sums add at most
    /// `n eps` of the total over `n` texels. With `eps = 2^-24`, the test allows
    /// `64 eps B + 2 n eps L + 1e-30`, a little over twice the derived bound.
    #[test]
    fn exhaustive_map_equals_the_closed_form((scene, mut settings) in scene()) {
        settings.gather.estimator = Estimator::ExhaustiveMap;
        let frame = render::render(&scene, &settings, &Progress::none()).expect("render");
        let g = &frame.gbuffer;
        let eps = f64::from(f32::EPSILON) / 2.0;
        let mut worst = 0.0f64;
        for k in 0..g.triangle.len() {
            let got = frame.indirect.pixels[k].as_dvec3();
            if g.triangle[k] == NO_TRIANGLE {
                prop_assert_eq!(got, DVec3::ZERO);
                continue;
            }
            let mut want = DVec3::ZERO;
            let mut tol = DVec3::splat(1e-30);
            for rsm in &frame.rsms {
                let n = rsm.covered_texels() as f64;
                let (l, b) = closed_form(rsm, g.position[k], g.normal[k], g.albedo[k], settings.gather.guard);
                want += l;
                tol += 64.0 * eps * b + 2.0 * n * eps * l;
            }
            for c in 0..3 {
                let err = (got[c] - want[c]).abs();
                prop_assert!(
                    err <= tol[c],
                    "pixel {k} channel {c}: gather {} closed form {} (error {err:.3e} > tolerance {:.3e})",
                    got[c], want[c], tol[c]
                );
                worst = worst.max(err / tol[c]);
            }
        }
        prop_assert!(worst <= 1.0);
    }

    /// The gather at arbitrary receivers, inside or far outside the map, with arbitrary
    /// normals, is finite and non-negative (and does not read outside its buffers).
    #[test]
    fn gather_at_arbitrary_receivers_is_finite(
        (scene, settings) in scene(),
        receivers in prop::collection::vec(((-5.0f32..6.0, -5.0f32..6.0, -5.0f32..6.0), unit_dir()), 16),
    ) {
        for light in &scene.lights {
            let rsm = Rsm::render(&scene, light, settings.rsm.size);
            for estimator in Estimator::ALL {
                let settings = GatherSettings { estimator, ..settings.gather.clone() };
                let gatherer = Gatherer::new(&rsm, &settings);
                for &((x, y, z), n) in &receivers {
                    let e = gatherer.irradiance(Vec3::new(x, y, z), n);
                    prop_assert!(e.is_finite() && e.min_element() >= 0.0, "{estimator}: {e} at ({x}, {y}, {z})");
                }
                // Receivers exactly at texels (the singularity).
                for k in (0..rsm.triangle.len()).filter(|&k| rsm.triangle[k] != NO_TRIANGLE).take(8) {
                    let e = gatherer.irradiance(rsm.position[k], rsm.normal[k]);
                    prop_assert!(e.is_finite() && e.min_element() >= 0.0, "{estimator}: {e} at texel {k}");
                }
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// The ground truth T and U are finite and non-negative.
    #[test]
    fn ground_truth_is_finite_and_non_negative((scene, settings) in scene(), seed in any::<u64>()) {
        use rsm_reference::trace::{self, SceneBvh};
        let g = render::camera_gbuffer(&scene);
        let bvh = SceneBvh::new(&scene.triangles);
        let none = Progress::none();
        for light in &scene.lights {
            let t = trace::true_one_bounce(&scene, &bvh, &g, light, 2, seed, &none).expect("T");
            let u = trace::unoccluded_one_bounce(&scene, &bvh, &g, light, 2, seed, settings.gather.guard, &none).expect("U");
            finite_non_negative("T", &t.mean.pixels)?;
            finite_non_negative("U", &u.mean.pixels)?;
            let d = trace::direct_traced(&scene, &bvh, &g, light, &none).expect("direct");
            finite_non_negative("direct traced", &d.pixels)?;
        }
    }
}
