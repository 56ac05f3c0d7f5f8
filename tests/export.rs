//! `rsm export`: the files it writes, their agreement with `rsm render`, and the proof that
//! they are enough: an independent gather (examples/independent_gather) reading only those
//! files matches the exported `S`, and planted bugs are caught by `compare`.

mod common;

#[allow(dead_code)]
#[path = "../examples/independent_gather/gather.rs"]
mod gather;

use std::path::Path;

use glam::{Mat4, Vec3, Vec4};
use rsm_reference::compare::{self, CompareOptions, PixelTolerance, Report, Thresholds};
use rsm_reference::export;
use rsm_reference::gather::Gatherer;
use rsm_reference::image::{Image, exr};
use rsm_reference::progress::Progress;
use rsm_reference::raster::NO_TRIANGLE;
use rsm_reference::render;
use rsm_reference::scene::{DirectionalLight, Light, MapRegion, Scene, SpotFalloff, file};
use rsm_reference::settings::{Estimator, Settings, SingularityGuard};

/// The built-in Cornell box, small: 64x48 pixels, 32^2 RSM, 32 samples.
fn small_cornell() -> (Scene, Settings) {
    let (mut scene, mut settings) = file::builtin_cornell().unwrap();
    scene.camera.width = 64;
    scene.camera.height = 48;
    settings.rsm.size = 32;
    settings.gather.samples = 32;
    (scene, settings)
}

/// An open box under a tilted directional light, `paper` weights, a min-distance guard.
fn directional_box() -> (Scene, Settings) {
    let (t, m) = common::open_box(1.0, 0.6);
    let cam = common::camera(Vec3::new(0.0, 0.8, 0.7), Vec3::new(0.0, 0.1, 0.0), 48, 40);
    let light = Light::Directional(DirectionalLight {
        direction: Vec3::new(0.3, -1.0, -0.2).normalize(),
        irradiance: Vec3::new(2.0, 1.8, 1.5),
        region: Some(MapRegion {
            center: Vec3::new(0.0, 0.3, 0.0),
            size: 1.6,
        }),
    });
    let scene = common::scene(t, m, cam, vec![light]);
    let mut settings = Settings::default();
    settings.rsm.size = 48;
    settings.gather.samples = 40;
    settings.gather.r_max = 0.15;
    settings.gather.seed = 7;
    settings.gather.estimator = Estimator::Paper;
    settings.gather.guard = SingularityGuard::MinDistance(0.01);
    (scene, settings)
}

/// The open box lit by a point light inside it (a cube map of 12^2 per face, discs
/// crossing face edges).
fn point_box() -> (Scene, Settings) {
    let (t, m) = common::open_box(1.0, 0.6);
    let cam = common::camera(Vec3::new(0.0, 0.5, 0.45), Vec3::new(0.0, 0.1, -0.5), 40, 30);
    let light = Light::Point(rsm_reference::scene::PointLight {
        position: Vec3::new(0.05, 0.4, 0.0),
        intensity: Vec3::new(1.0, 0.9, 0.8),
    });
    let scene = common::scene(t, m, cam, vec![light]);
    let mut settings = Settings::default();
    settings.rsm.size = 12;
    settings.gather.samples = 48;
    settings.gather.r_max = 0.3;
    (scene, settings)
}

fn to_image(g: &gather::Gathered) -> Image {
    Image {
        width: g.width,
        height: g.height,
        pixels: g.pixels.iter().map(|p| Vec3::from_array(*p)).collect(),
    }
}

fn params(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("params.json")).unwrap()).unwrap()
}

fn matrix(v: &serde_json::Value) -> Mat4 {
    let a: Vec<f32> = v
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap() as f32)
        .collect();
    Mat4::from_cols_slice(&a)
}

/// The tolerance the independent gather is held to: every channel of every covered pixel
/// within `1e-5 |S| + 1e-9` W/m^2/sr, i.e. a relative error of 1e-5 wherever `S` is not
/// negligible (f32 summation order differs between the two implementations).
fn tight(mask: Vec<bool>) -> CompareOptions {
    CompareOptions {
        pixel_tolerance: PixelTolerance {
            abs: 1e-9,
            rel: 1e-5,
        },
        mask: Some(mask),
        thresholds: Thresholds {
            max_fraction_over: Some(0.0),
            max_rel_mse: Some(1e-10),
            ..Thresholds::default()
        },
        ..CompareOptions::default()
    }
}

fn coverage(dir: &Path, w: u32, h: u32) -> Vec<bool> {
    compare::load_mask(&dir.join("gbuffer.exr"), None, w, h).unwrap()
}

#[test]
fn export_writes_every_file_and_s_is_what_render_computes() {
    let (scene, settings) = small_cornell();
    let dir = tempfile::tempdir().unwrap();
    let out = export::export(&scene, &settings, dir.path(), &Progress::none()).unwrap();
    for f in [
        "params.json",
        "rsm.exr",
        "gbuffer.exr",
        "pattern.bin",
        "pattern.json",
        "indirect.exr",
    ] {
        assert!(dir.path().join(f).is_file(), "{f} missing");
    }
    // S is bit-identical to `rsm render`'s indirect image, and to the file.
    let frame = render::render(&scene, &settings, &Progress::none()).unwrap();
    let s = export::read_expected(dir.path()).unwrap();
    assert_eq!(s, frame.indirect);
    assert_eq!(out.frame.indirect, frame.indirect);

    // The pattern file is the gatherer's pattern, in order.
    let bytes = std::fs::read(dir.path().join("pattern.bin")).unwrap();
    let pattern = Gatherer::new(&frame.rsms[0], &settings.gather)
        .pattern()
        .clone();
    assert_eq!(bytes.len(), 16 * pattern.len());
    for k in 0..pattern.len() {
        let f = |b: usize| f32::from_le_bytes(bytes[b..b + 4].try_into().unwrap());
        assert_eq!(f(16 * k), pattern.offsets[k].x);
        assert_eq!(f(16 * k + 4), pattern.offsets[k].y);
        assert_eq!(f(16 * k + 8), pattern.weights[k]);
        assert_eq!(f(16 * k + 12), 0.0);
    }

    // The parameters.
    let p = params(dir.path());
    assert_eq!(p["rsm"]["size"], 32);
    assert_eq!(p["gather"]["samples"], 32);
    assert_eq!(p["gather"]["estimator"], "unbiased");
    assert_eq!(p["gather"]["guard"], "none");
    assert_eq!(p["lights"][0]["light"]["type"], "spot");
    assert_eq!(p["lights"][0]["light"]["falloff"], "linear-angle");
    assert_eq!(p["lights"][0]["map"]["kind"], "perspective");
    assert_eq!(p["lights"][0]["rsm_file"], "rsm.exr");
    let r = p["gather"]["radius_texels"].as_f64().unwrap();
    assert!((r - 3.2).abs() < 1e-6);
    let pj: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("pattern.json")).unwrap())
            .unwrap();
    assert_eq!(pj["count"], 32);
    let sum = pj["weight_sum"].as_f64().unwrap();
    assert!((sum / (std::f64::consts::PI * r * r) - 1.0).abs() < 1e-5);

    // The RSM file holds the RSM, the G-buffer file the G-buffer and its coverage.
    let rsm = exr::read_channels(&dir.path().join("rsm.exr")).unwrap();
    assert_eq!(rsm.xyz("position").unwrap(), frame.rsms[0].position);
    assert_eq!(rsm.rgb(Some("flux")).unwrap().pixels, frame.rsms[0].flux);
    let g = exr::read_channels(&dir.path().join("gbuffer.exr")).unwrap();
    assert_eq!(g.xyz("normal").unwrap(), frame.gbuffer.normal);
    assert_eq!(g.rgb(Some("albedo")).unwrap().pixels, frame.gbuffer.albedo);
    let cov = g.get("coverage.Z").unwrap();
    for (k, &c) in cov.iter().enumerate() {
        assert_eq!(c == 1.0, frame.gbuffer.triangle[k] != NO_TRIANGLE);
    }
}

#[test]
fn exported_matrices_reproduce_the_rasterized_buffers() {
    let (scene, settings) = small_cornell();
    let dir = tempfile::tempdir().unwrap();
    let out = export::export(&scene, &settings, dir.path(), &Progress::none()).unwrap();
    let p = params(dir.path());
    let (w, h) = (scene.camera.width, scene.camera.height);
    // Camera: every covered pixel's position projects to its pixel centre.
    let vp = matrix(&p["camera"]["view_projection"]);
    let g = &out.frame.gbuffer;
    let mut checked = 0;
    for j in 0..h {
        for i in 0..w {
            let k = g.index(i, j);
            if g.triangle[k] == NO_TRIANGLE {
                continue;
            }
            let c = vp * g.position[k].extend(1.0);
            let px = (c.x / c.w + 1.0) * 0.5 * w as f32;
            let py = (1.0 - c.y / c.w) * 0.5 * h as f32;
            assert!(
                (px - (i as f32 + 0.5)).abs() < 2e-3 && (py - (j as f32 + 0.5)).abs() < 2e-3,
                "pixel ({i}, {j}) projects to ({px}, {py})"
            );
            checked += 1;
        }
    }
    assert!(checked > 1000);
    // Light: every covered texel's position projects, by the documented (s, t) rule, to
    // its texel centre.
    let lvp = matrix(&p["lights"][0]["view_projection"]);
    let rsm = &out.frame.rsms[0];
    let n = rsm.size();
    for j in 0..n {
        for i in 0..n {
            let k = (j * n + i) as usize;
            if rsm.triangle[k] == NO_TRIANGLE {
                continue;
            }
            let c: Vec4 = lvp * rsm.position[k].extend(1.0);
            let s = 0.5 * (c.x / c.w + 1.0) * n as f32;
            let t = 0.5 * (1.0 - c.y / c.w) * n as f32;
            assert!(
                (s - (i as f32 + 0.5)).abs() < 2e-3 && (t - (j as f32 + 0.5)).abs() < 2e-3,
                "texel ({i}, {j}) at ({s}, {t})"
            );
        }
    }
}

/// Exports `scene`, runs the independent gather with `variant`, compares at the tight
/// tolerance.
fn independent((scene, settings): &(Scene, Settings), variant: gather::Variant) -> Report {
    let dir = tempfile::tempdir().unwrap();
    export::export(scene, settings, dir.path(), &Progress::none()).unwrap();
    let g = gather::gather(dir.path(), variant).unwrap();
    let s = export::read_expected(dir.path()).unwrap();
    let mask = coverage(dir.path(), s.width, s.height);
    compare::compare(&to_image(&g), &s, &tight(mask)).unwrap()
}

#[test]
fn the_independent_gather_matches_s_at_a_tight_tolerance() {
    for run in [small_cornell(), directional_box(), point_box()] {
        let report = independent(&run, gather::Variant::Correct);
        assert!(report.passed(), "{}", report.summary());
        // Measured: the two implementations agree to a few f32 ulps (max relative error
        // about 3e-7 on the Cornell box); the test allows 1e-5.
        assert!(
            report.over.max_tolerance_ratio < 0.2,
            "{}",
            report.summary()
        );
        assert!(
            report.coverage.compared_pixels > 800,
            "{}",
            report.summary()
        );
        eprintln!("{}", report.summary());
        assert!(report.means.reference_mean.iter().sum::<f64>() > 0.0);
    }
}

#[test]
fn summed_in_the_reference_order_the_independent_gather_is_bit_identical() {
    // The order is documented in docs/validation.md (and src/gather/kernel.rs); if the
    // reference's summation order changes, the documentation and this test change with it.
    // The point light's cube map too: home face and re-projection across face edges.
    for (scene, settings) in [small_cornell(), directional_box(), point_box()] {
        let dir = tempfile::tempdir().unwrap();
        export::export(&scene, &settings, dir.path(), &Progress::none()).unwrap();
        let g =
            gather::gather_in_order(dir.path(), gather::Variant::Correct, gather::Order::Lanes8)
                .unwrap();
        let s = export::read_expected(dir.path()).unwrap();
        let r = compare::compare(&to_image(&g), &s, &CompareOptions::default()).unwrap();
        assert_eq!(
            r.errors.max_abs_error.unwrap().value,
            0.0,
            "{}",
            r.summary()
        );
        assert_eq!(to_image(&g), s);
    }
}

#[test]
fn planted_bugs_fail_with_a_report_that_points_at_them() {
    let run = small_cornell();
    let pi = independent(&run, gather::Variant::MissingInvPi);
    assert!(!pi.passed());
    let ratio = pi.means.mean_ratio.unwrap();
    assert!((ratio / std::f64::consts::PI - 1.0).abs() < 1e-4, "{ratio}");
    assert!(
        pi.verdict.hints.iter().any(|h| h.contains("missing 1/pi")),
        "{}",
        pi.summary()
    );
    assert!(pi.summary().contains("FAIL"));

    for variant in [gather::Variant::PaperWeights, gather::Variant::HalfTexel] {
        let r = independent(&run, variant);
        assert!(!r.passed(), "{variant:?} passed:\n{}", r.summary());
        assert!(r.over.fraction_over > 0.1, "{variant:?}: {}", r.summary());
        assert!(r.errors.relative_mse > 1e-4, "{variant:?}: {}", r.summary());
        assert!(!r.verdict.failures.is_empty());
    }
    // The directional scene with `paper` weights: the bugs fail there too.
    let r = independent(&directional_box(), gather::Variant::HalfTexel);
    assert!(!r.passed(), "{}", r.summary());
}

#[test]
fn the_export_command_writes_the_files_and_compare_passes_on_them() {
    let dir = tempfile::tempdir().unwrap();
    let (code, stdout, stderr) = common::rsm(
        &[
            "export",
            "--out",
            "e",
            "--width",
            "40",
            "--height",
            "30",
            "--rsm-size",
            "24",
            "--samples",
            "16",
            "--estimator",
            "paper",
            "--seed",
            "3",
            "--min-distance",
            "0.005",
            "--json",
        ],
        dir.path(),
    );
    assert_eq!(code, 0, "{stderr}");
    let v: serde_json::Value = serde_json::from_str(stdout.trim()).unwrap();
    assert_eq!(v["params"]["gather"]["estimator"], "paper");
    assert_eq!(v["params"]["gather"]["seed"], 3);
    assert_eq!(v["params"]["gather"]["guard"], "min-distance");
    assert_eq!(v["params"]["camera"]["width"], 40);
    let e = dir.path().join("e");
    let g = gather::gather(&e, gather::Variant::Correct).unwrap();
    exr::write_rgb(&dir.path().join("mine.exr"), &to_image(&g), "").unwrap();
    let (code, stdout, stderr) = common::rsm(
        &[
            "compare",
            "mine.exr",
            "e/indirect.exr",
            "--mask",
            "e/gbuffer.exr",
            "--pixel-rel",
            "1e-5",
            "--pixel-abs",
            "1e-9",
            "--max-fraction-over",
            "0",
        ],
        dir.path(),
    );
    assert_eq!(code, 0, "{stdout}{stderr}");
    assert!(stdout.contains("PASS"), "{stdout}");
}

#[test]
fn a_bad_export_option_exits_2_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let (code, _, stderr) = common::rsm(
        &["export", "--out", "e", "--estimator", "nonsense"],
        dir.path(),
    );
    assert_eq!(code, 2);
    assert!(stderr.contains("--estimator"), "{stderr}");
    assert!(!dir.path().join("e").exists());
    let (code, _, stderr) = common::rsm(&["export", "--out", "e", "--rsm-size", "0"], dir.path());
    assert_eq!(code, 2, "{stderr}");
    assert!(!dir.path().join("e").exists());
}

#[test]
fn a_point_lights_cube_map_is_exported_as_an_n_by_6n_strip() {
    let (scene, settings) = point_box();
    let dir = tempfile::tempdir().unwrap();
    let out = export::export(&scene, &settings, dir.path(), &Progress::none()).unwrap();
    let p = params(dir.path());
    let l = &p["lights"][0];
    assert_eq!(l["light"]["type"], "point");
    assert_eq!(l["map"]["kind"], "cube");
    let faces = l["map"]["faces"].as_array().unwrap();
    assert_eq!(faces.len(), 6);
    // Each face's matrix projects its own axis to the face's centre, (s, t) = (1/2, 1/2),
    // and its s and t directions as the table says.
    let origin = Vec3::new(0.05, 0.4, 0.0);
    for face in faces {
        let vp = matrix(&face["view_projection"]);
        let v3 = |k: &str| {
            let a = face[k].as_array().unwrap();
            Vec3::new(
                a[0].as_f64().unwrap() as f32,
                a[1].as_f64().unwrap() as f32,
                a[2].as_f64().unwrap() as f32,
            )
        };
        let (axis, s_dir, t_dir) = (v3("axis"), v3("s_direction"), v3("t_direction"));
        let st = |x: Vec3| {
            let c = vp * Vec4::new(x.x, x.y, x.z, 1.0);
            (0.5 * (c.x / c.w + 1.0), 0.5 * (1.0 - c.y / c.w))
        };
        let (s0, t0) = st(origin + axis);
        assert!((s0 - 0.5).abs() < 1e-6 && (t0 - 0.5).abs() < 1e-6);
        let (s1, t1) = st(origin + axis + s_dir * 0.5 + t_dir * 0.25);
        assert!(
            (s1 - 0.75).abs() < 1e-6 && (t1 - 0.625).abs() < 1e-6,
            "{s1} {t1}"
        );
    }
    // The RSM file: N wide, 6N tall, the planes in face-major order.
    let rsm_path = &out.files.rsm[0];
    let flux = exr::read_rgb(rsm_path, Some("flux")).unwrap();
    assert_eq!((flux.width, flux.height), (12, 72));
    assert_eq!(flux.pixels, out.frame.rsms[0].flux);
    // Most receivers' discs cross a face edge: the bit-exact test above covers the
    // re-projection, not only the in-face lookups.
    let cube = rsm_reference::testing::CubeGather::new(&out.frame.rsms[0].frame);
    let g = &out.frame.gbuffer;
    let r = out.pattern.radius_texels;
    let crossing = (0..g.triangle.len())
        .filter(|&k| g.triangle[k] != NO_TRIANGLE)
        .filter_map(|k| cube.home(g.position[k]))
        .filter(|(_, c)| c.x < r || c.y < r || c.x + r > 12.0 || c.y + r > 12.0)
        .count();
    assert!(crossing > 400, "{crossing} receivers' discs cross an edge");
}

#[test]
fn a_spot_lights_falloff_is_exported_by_name_with_its_formula() {
    for falloff in [SpotFalloff::SmoothstepCos, SpotFalloff::Gltf] {
        let (mut scene, settings) = small_cornell();
        let Light::Spot(spot) = &mut scene.lights[0] else {
            panic!("the Cornell box has a spot light");
        };
        spot.falloff = falloff;
        let dir = tempfile::tempdir().unwrap();
        let out = export::export(&scene, &settings, dir.path(), &Progress::none()).unwrap();
        let frame = render::render(&scene, &settings, &Progress::none()).unwrap();
        assert_eq!(out.frame.indirect, frame.indirect);
        let p = params(dir.path());
        let light = &p["lights"][0]["light"];
        assert_eq!(light["falloff"], falloff.name());
        assert_eq!(light["falloff_formula"], falloff.formula());
    }
}
