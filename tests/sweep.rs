//! `rsm sweep`: the CSV, the convergence slope of the sampling error, and the HTML report.

mod common;

use glam::Vec3;
use rsm_reference::progress::Progress;
use rsm_reference::scene::{Light, PointLight, Scene, SpotLight};
use rsm_reference::settings::Settings;
use rsm_reference::study::decomposition::StudySettings;
use rsm_reference::study::plot;
use rsm_reference::study::report::{self, fmt_flip, fmt_share, fmt_value};
use rsm_reference::study::sweep::{self, Parameter, SweepSettings, Vary};

/// An open box lit from above by a wide spot light: smooth indirect light everywhere.
fn smooth_scene(width: u32, height: u32, rsm: u32) -> (Scene, Settings) {
    let (tris, mats) = common::open_box(2.0, 1.5);
    let light = Light::Spot(SpotLight {
        position: Vec3::new(0.0, 1.4, 0.0),
        direction: -Vec3::Y,
        intensity: Vec3::splat(4.0),
        beam_angle: 60f32.to_radians(),
        cutoff_angle: 75f32.to_radians(),
        falloff: rsm_reference::SpotFalloff::LinearAngle,
    });
    let cam = common::camera(
        Vec3::new(0.0, 1.3, 0.9),
        Vec3::new(0.0, 0.3, -0.6),
        width,
        height,
    );
    let scene = common::scene(tris, mats, cam, vec![light]);
    let mut settings = Settings::default();
    settings.rsm.size = rsm;
    // A wide disc, so that the walls gather the floor's light within it.
    settings.gather.r_max = 0.5;
    (scene, settings)
}

fn settings(spp: u32, varies: &[&str]) -> SweepSettings {
    SweepSettings {
        study: StudySettings {
            spp,
            ..StudySettings::default()
        },
        varies: varies.iter().map(|v| Vary::parse(v).unwrap()).collect(),
    }
}

#[test]
fn the_csv_has_one_row_per_configuration_and_parses_back() {
    let (scene, base) = smooth_scene(48, 36, 32);
    let s = settings(8, &["samples=4,16,64", "rsm-size=16,32"]);
    let result = sweep::run_sweep(&scene, &base, &s, &Progress::none()).unwrap();
    assert_eq!(result.rows.len(), 6);
    // RSM size is the slowest level: it changes once.
    let sizes: Vec<String> = result
        .rows
        .iter()
        .map(|r| r.value(Parameter::RsmSize).unwrap().to_string())
        .collect();
    assert_eq!(sizes, ["16", "16", "16", "32", "32", "32"]);
    let dir = tempfile::tempdir().unwrap();
    let files = report::write_sweep(&result, "<test>", &serde_json::json!({}), dir.path()).unwrap();
    let text = std::fs::read_to_string(&files.csv).unwrap();
    assert_eq!(text.lines().count(), 1 + 6);
    let parsed = sweep::parse_csv(&text).unwrap();
    assert_eq!(parsed, result.rows);
    for p in &files.plots {
        assert!(std::fs::metadata(p).unwrap().len() > 0, "{}", p.display());
    }
    // A broken row is refused with its line number.
    let broken = text.replacen(",unbiased,", ",nonsense,", 1);
    let e = sweep::parse_csv(&broken).unwrap_err().to_string();
    assert!(e.contains("sweep.csv:2"), "{e}");
}

#[test]
fn bad_vary_specifications_name_the_parameter() {
    for (spec, name) in [
        ("bogus=1,2", "bogus"),
        ("samples=4,x", "--vary samples"),
        ("estimator=exhaustive", "--vary estimator"),
        ("r-max=nan", "--vary r-max"),
    ] {
        let e = Vary::parse(spec).unwrap_err();
        assert_eq!(e.exit_code(), 2);
        assert!(e.to_string().contains(name), "{spec}: {e}");
    }
    let base = Settings::default();
    let v = [Vary::parse("rsm-size=0,32").unwrap()];
    let e = sweep::configurations(&base, &[], &v)
        .unwrap_err()
        .to_string();
    assert!(e.contains("--vary rsm-size"), "{e}");
    // A side a planar map allows but a point light's cube map does not.
    let point = [Light::Point(PointLight {
        position: Vec3::ZERO,
        intensity: Vec3::ONE,
    })];
    let v = [Vary::parse("rsm-size=64,4000").unwrap()];
    assert!(sweep::configurations(&base, &[], &v).is_ok());
    let e = sweep::configurations(&base, &point, &v).unwrap_err();
    assert_eq!(e.exit_code(), 2);
    let e = e.to_string();
    assert!(e.contains("--vary rsm-size") && e.contains("4000"), "{e}");
}

#[test]
fn the_report_contains_every_image_and_number_it_claims() {
    let (scene, base) = smooth_scene(48, 36, 32);
    let s = settings(4, &["samples=8,32"]);
    let result = sweep::run_sweep(&scene, &base, &s, &Progress::none()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let files = report::write_sweep(&result, "<test>", &serde_json::json!({}), dir.path()).unwrap();
    let html = std::fs::read_to_string(&files.report).unwrap();
    assert!(
        !html.contains("http://")
            || html.matches("http://").count()
                == html.matches("xmlns=\"http://www.w3.org/2000/svg\"").count(),
        "no network resources"
    );
    // 8 previews and 7 error maps (each with its colour bar burnt in), all PNG data URIs
    // in img tags.
    let imgs = html.matches("<img ").count();
    let uris = html.matches("src=\"data:image/png;base64,").count();
    assert_eq!(imgs, 15);
    assert_eq!(uris, 15);
    for name in ["direct", "S", "I", "T", "Dr", "D", "U"] {
        assert!(html.contains(&format!("alt=\"{name}\"")), "{name}");
    }
    let plots = sweep::plots(&result.rows, &result.varies);
    assert_eq!(html.matches("<svg ").count(), plots.len());
    assert!(plots.iter().any(|p| p.name == "sampling_vs_samples"));
    assert!(html.contains("noise floor"));
    let m = &result.last_metrics;
    for t in &m.terms {
        assert!(html.contains(&format!("<td>{}</td>", t.name)), "{}", t.name);
        let mean = (t.mean[0] + t.mean[1] + t.mean[2]) / 3.0;
        for v in [
            fmt_value(mean),
            fmt_share(t.share_of_t),
            fmt_value(t.rmse),
            fmt_value(t.relative_mse),
            fmt_value(t.noise_floor),
            fmt_flip(t.flip),
        ] {
            assert!(html.contains(&v), "{} {v}", t.name);
        }
    }
    for row in &result.rows {
        for t in &row.terms {
            assert!(html.contains(&fmt_value(t.metrics.relative_mse)));
        }
    }
    // The PNGs decode.
    for p in files
        .plots
        .iter()
        .filter(|p| p.extension().is_some_and(|e| e == "png"))
    {
        let img = image::open(p).unwrap();
        assert_eq!(img.width(), plot::WIDTH);
    }
}

#[test]
fn the_study_report_is_self_contained() {
    let (scene, base) = smooth_scene(48, 36, 32);
    let st = StudySettings {
        spp: 4,
        ..StudySettings::default()
    };
    let images =
        rsm_reference::study::decomposition::render_study(&scene, &base, &st, &Progress::none())
            .unwrap();
    let m = images.metrics(&st).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let files = report::write_study(
        &images,
        &m,
        &st,
        "<test>",
        &serde_json::json!({}),
        dir.path(),
    )
    .unwrap();
    let html = std::fs::read_to_string(files.report).unwrap();
    assert_eq!(html.matches("src=\"data:image/png;base64,").count(), 15);
    // The figure follows the pipeline: direct light, then T, U, D, Dr, S, I, each step's
    // error map after the quantities.
    let at = |alt: &str| {
        html.find(&format!("alt=\"{alt}\""))
            .unwrap_or_else(|| panic!("no image {alt}"))
    };
    let order = [
        "direct",
        "direct_traced",
        "T",
        "U",
        "D",
        "Dr",
        "S",
        "I",
        "visibility: U - T",
        "discretization: D - U",
        "truncation: Dr - D",
        "sampling: S - Dr",
        "interpolation: I - S",
        "total: I - T",
    ];
    for pair in order.windows(2) {
        assert!(at(pair[0]) < at(pair[1]), "{} before {}", pair[0], pair[1]);
    }
    for t in &m.terms {
        assert!(html.contains(&fmt_value(t.relative_mse)), "{}", t.name);
    }
}

/// The fitted log-log slope of the `unbiased` sampling error (relative MSE of `S - Dr`)
/// against the sample count is Monte Carlo's -1.
///
/// slow: CI runs it in release with --ignored
#[test]
#[ignore]
fn unbiased_sampling_error_converges_at_monte_carlo_rate() {
    let (scene, base) = smooth_scene(64, 48, 64);
    let seeds = 8;
    let seed_list: Vec<String> = (0..seeds).map(|s| s.to_string()).collect();
    let s = settings(
        2,
        &[
            "samples=16,64,256,1024",
            &format!("seed={}", seed_list.join(",")),
            "estimator=unbiased",
        ],
    );
    let result = sweep::run_sweep(&scene, &base, &s, &Progress::none()).unwrap();
    let samples = [16.0, 64.0, 256.0, 1024.0];
    let err = |seed: u64, n: f64| -> f64 {
        result
            .rows
            .iter()
            .find(|r| {
                r.value(Parameter::Seed).unwrap().to_string() == seed.to_string()
                    && r.value(Parameter::Samples).unwrap().as_f64() == Some(n)
            })
            .unwrap()
            .term("sampling")
            .unwrap()
            .metrics
            .relative_mse
    };
    // The slope per seed, and the slope of the mean over seeds.
    let per_seed: Vec<f64> = (0..seeds)
        .map(|seed| {
            let pts: Vec<(f64, f64)> = samples.iter().map(|&n| (n, err(seed, n))).collect();
            plot::fit_log_log(&pts).unwrap().0
        })
        .collect();
    let mean_pts: Vec<(f64, f64)> = samples
        .iter()
        .map(|&n| (n, (0..seeds).map(|s| err(s, n)).sum::<f64>() / seeds as f64))
        .collect();
    let slope = plot::fit_log_log(&mean_pts).unwrap().0;
    let m = per_seed.iter().sum::<f64>() / seeds as f64;
    let sd = (per_seed.iter().map(|s| (s - m).powi(2)).sum::<f64>() / (seeds - 1) as f64).sqrt();
    // Four standard errors of the mean slope, and never less than 0.1.
    let tolerance = (4.0 * sd / (seeds as f64).sqrt()).max(0.1);
    eprintln!(
        "sampling slope {slope:.3} (mean of per-seed slopes {m:.3}, sd {sd:.3}); tolerance {tolerance:.3}"
    );
    assert!(
        (slope + 1.0).abs() <= tolerance,
        "slope {slope:.3} is not -1 within {tolerance:.3} (per seed: {per_seed:?})"
    );
}
