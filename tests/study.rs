//! The error study: the terms add up, the noise floors are where they belong, and the
//! `study` and `reference` commands write what they claim.

mod common;

use rsm_reference::progress::Progress;
use rsm_reference::scene::file;
use rsm_reference::study::decomposition::{StudySettings, render_study};

fn small_cornell() -> (
    rsm_reference::scene::Scene,
    rsm_reference::settings::Settings,
) {
    let (mut scene, mut run) = file::builtin_cornell().expect("built-in scene");
    scene.camera.width = 48;
    scene.camera.height = 36;
    run.rsm.size = 32;
    run.gather.samples = 32;
    (scene, run)
}

#[test]
fn the_terms_add_up_to_the_total_and_carry_their_noise() {
    let (scene, run) = small_cornell();
    let settings = StudySettings {
        spp: 8,
        ..StudySettings::default()
    };
    let images = render_study(&scene, &run, &settings, &Progress::none()).expect("study");
    let m = images.metrics(&settings).expect("metrics");
    let term = |name: &str| m.terms.iter().find(|t| t.name == name).expect(name);
    let parts = [
        "interpolation",
        "sampling",
        "truncation",
        "discretization",
        "visibility",
    ];
    for c in 0..3 {
        let sum: f64 = parts.iter().map(|p| term(p).mean[c]).sum();
        let total = term("total").mean[c];
        // Differences of f64 means: exact up to f64 rounding of the five means.
        assert!(
            (sum - total).abs() <= 1e-12 * total.abs().max(1e-3),
            "{sum} vs {total}"
        );
    }
    // Terms between deterministic images have no noise floor; terms with T or U do.
    for name in ["interpolation", "sampling", "truncation"] {
        assert_eq!(term(name).noise_floor, 0.0, "{name}");
    }
    for name in ["discretization", "visibility", "total"] {
        assert!(term(name).noise_floor > 0.0, "{name}");
    }
    assert!(m.t_standard_error > 0.0 && m.u_standard_error > 0.0);
    // The truncation term is large and negative on the Cornell box with r_max = 0.1
    // (`docs/definitions.md`: receivers see only the texels near their projection).
    assert!(
        term("truncation").share_of_t < -0.5,
        "{}",
        term("truncation").share_of_t
    );
    assert!(m.covered_pixels > 0 && m.covered_pixels <= 48 * 36);
}

#[test]
fn study_and_reference_commands_write_their_files() {
    let dir = tempfile::tempdir().expect("tempdir");
    let tiny = [
        "--width",
        "32",
        "--height",
        "24",
        "--rsm-size",
        "32",
        "--samples",
        "16",
        "--spp",
        "4",
        "--json",
        "--threads",
        "2",
    ];
    let study: Vec<&str> = ["study", "--out", "s"]
        .iter()
        .chain(&tiny)
        .copied()
        .collect();
    let (code, stdout, stderr) = common::rsm(&study, dir.path());
    assert_eq!(code, 0, "{stderr}");
    let summary: serde_json::Value = serde_json::from_str(&stdout).expect("json");
    let terms = summary["metrics"]["terms"].as_array().expect("terms");
    assert_eq!(terms.len(), 7);
    let exr =
        rsm_reference::image::exr::read_channels(&dir.path().join("s/study.exr")).expect("exr");
    for layer in [
        "S",
        "I",
        "Dr",
        "D",
        "U",
        "T",
        "direct",
        "direct_traced",
        "T_se",
        "U_se",
        "error_visibility",
        "error_total",
    ] {
        assert!(
            exr.get(&format!("{layer}.R")).is_some(),
            "{layer} missing from study.exr"
        );
    }
    let html = std::fs::read_to_string(dir.path().join("s/report.html")).expect("report");
    assert!(
        html.matches("data:image/png;base64,").count() >= 7 + 7,
        "at least 7 previews and 7 error maps"
    );
    for t in terms {
        assert!(html.contains(t["name"].as_str().expect("name")));
    }
    let metrics: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("s/metrics.json")).expect("read"),
    )
    .expect("json");
    assert_eq!(
        metrics["metrics"]["terms"].as_array().map(Vec::len),
        Some(7)
    );

    // `reference` does not offer the gather's `--samples` (the pair at 6..8).
    let reference: Vec<&str> = ["reference", "--out", "r"]
        .iter()
        .chain(&tiny[..6])
        .chain(&tiny[8..])
        .copied()
        .collect();
    let (code, stdout, stderr) = common::rsm(&reference, dir.path());
    assert_eq!(code, 0, "{stderr}");
    let exr =
        rsm_reference::image::exr::read_channels(&dir.path().join("r/reference.exr")).expect("exr");
    for layer in [
        "T",
        "T_a",
        "T_b",
        "T_se",
        "U",
        "U_a",
        "U_b",
        "U_se",
        "direct_traced",
        "direct",
    ] {
        assert!(
            exr.get(&format!("{layer}.G")).is_some(),
            "{layer} missing from reference.exr"
        );
    }
    let summary: serde_json::Value = serde_json::from_str(&stdout).expect("json");
    assert!(summary["mean"]["T"][0].as_f64().expect("T") > 0.0);
    assert!(summary["standard_error"]["T"][0].as_f64().expect("se") > 0.0);
}

#[test]
fn too_few_reference_samples_are_refused() {
    let dir = tempfile::tempdir().expect("tempdir");
    let (code, _, stderr) = common::rsm(&["study", "--out", "s", "--spp", "1"], dir.path());
    assert_eq!(code, 2);
    assert!(stderr.contains("--spp"));
    assert!(!dir.path().join("s").exists());
}

#[test]
fn several_lights_are_split_per_light_and_add_up() {
    // Two copies of the Cornell spot, the second twice as bright: everything the RSM
    // computes for it is exactly twice the first's (a factor of two is exact in floating
    // point), its T and U twice the first's within their noise (they use their own random
    // numbers), and the scene's images are the sums of the lights'.
    let (mut scene, run) = small_cornell();
    let rsm_reference::scene::Light::Spot(spot) = scene.lights[0].clone() else {
        panic!("the Cornell box has a spot light");
    };
    let mut brighter = spot.clone();
    brighter.intensity *= 2.0;
    scene
        .lights
        .push(rsm_reference::scene::Light::Spot(brighter));
    let settings = StudySettings {
        spp: 8,
        ..StudySettings::default()
    };
    let images = render_study(&scene, &run, &settings, &Progress::none()).expect("study");
    assert_eq!(images.lights.len(), 2);
    let [a, b] = [&images.lights[0], &images.lights[1]];
    for (name, x, y, total) in [
        ("S", &a.s, &b.s, &images.s),
        ("I", &a.i, &b.i, &images.i),
        ("Dr", &a.dr, &b.dr, &images.dr),
        ("D", &a.d, &b.d, &images.d),
    ] {
        for k in 0..x.pixels.len() {
            assert_eq!(y.pixels[k], x.pixels[k] * 2.0, "{name} at pixel {k}");
            assert_eq!(total.pixels[k], x.pixels[k] + y.pixels[k], "{name} at {k}");
        }
    }
    for k in 0..a.t.mean.pixels.len() {
        assert_eq!(
            images.t.mean.pixels[k],
            a.t.mean.pixels[k] + b.t.mean.pixels[k]
        );
        assert_eq!(
            images.u.mean.pixels[k],
            a.u.mean.pixels[k] + b.u.mean.pixels[k]
        );
    }
    let m = images.metrics(&settings).expect("metrics");
    assert_eq!(m.per_light.len(), 2);
    let mean = |l: usize, q: &str| {
        let v = m.per_light[l]
            .means
            .iter()
            .find(|(n, _)| n == q)
            .expect(q)
            .1;
        (v[0] + v[1] + v[2]) / 3.0
    };
    for q in ["T", "U"] {
        let (se_a, se_b) = match q {
            "T" => (
                m.per_light[0].t_standard_error,
                m.per_light[1].t_standard_error,
            ),
            _ => (
                m.per_light[0].u_standard_error,
                m.per_light[1].u_standard_error,
            ),
        };
        let noise = ((2.0 * se_a).powi(2) + se_b.powi(2)).sqrt();
        let diff = mean(1, q) - 2.0 * mean(0, q);
        assert!(
            diff.abs() < 4.0 * noise,
            "{q}: light 1 {} vs twice light 0 {}, noise {noise}",
            mean(1, q),
            2.0 * mean(0, q)
        );
    }
    // Each light's terms add up to its total, and the scene's terms are the lights' sums.
    for (t, scene_term) in m.terms.iter().enumerate() {
        for c in 0..3 {
            let sum = m.per_light[0].terms[t].mean[c] + m.per_light[1].terms[t].mean[c];
            assert!(
                (sum - scene_term.mean[c]).abs() <= 1e-6 * scene_term.mean[c].abs().max(1e-6),
                "{}: {sum} vs {}",
                scene_term.name,
                scene_term.mean[c]
            );
        }
        // The lights' shares of their own mean(T) agree within noise: the second light is
        // the first, doubled. (The deterministic terms are exactly proportional, checked
        // pixel by pixel above; here the noisy ones, whose floors give the tolerance, with
        // the noise of each mean(T) in the denominator neglected: it is below 1%.)
        let (la, lb) = (&m.per_light[0].terms[t], &m.per_light[1].terms[t]);
        if la.noise_floor > 0.0 {
            let (ta, tb) = (mean(0, "T"), mean(1, "T"));
            let noise = ((la.noise_floor / ta).powi(2) + (lb.noise_floor / tb).powi(2)).sqrt();
            let z = (la.share_of_t - lb.share_of_t) / noise;
            println!(
                "{}: shares {:+.4} and {:+.4}, {z:+.2} sigma",
                scene_term.name, la.share_of_t, lb.share_of_t
            );
            assert!(z.abs() < 4.5, "{}: {z:.2} sigma", scene_term.name);
        }
    }
}

#[test]
fn the_report_of_several_lights_has_their_layers_and_numbers() {
    let (mut scene, run) = small_cornell();
    let first = scene.lights[0].clone();
    scene.lights.push(first);
    let settings = StudySettings {
        spp: 4,
        ..StudySettings::default()
    };
    let images = render_study(&scene, &run, &settings, &Progress::none()).expect("study");
    let m = images.metrics(&settings).expect("metrics");
    let dir = tempfile::tempdir().expect("temp dir");
    rsm_reference::study::report::write_study(
        &images,
        &m,
        &settings,
        "two spots",
        &serde_json::json!({}),
        dir.path(),
    )
    .expect("write");
    let json = std::fs::read_to_string(dir.path().join("metrics.json")).expect("json");
    let doc: serde_json::Value = serde_json::from_str(&json).expect("parse");
    let per_light = doc["metrics"]["per_light"].as_array().expect("per_light");
    assert_eq!(per_light.len(), 2);
    assert_eq!(per_light[1]["kind"], "spot");
    assert_eq!(per_light[1]["terms"].as_array().map(Vec::len), Some(7));
    let html = std::fs::read_to_string(dir.path().join("report.html")).expect("html");
    assert!(html.contains("Error terms per light") && html.contains("light[1]"));
    let exr = std::fs::read(dir.path().join("study.exr")).expect("exr");
    let has = |name: &str| exr.windows(name.len()).any(|w| w == name.as_bytes());
    assert!(has("light0.S.R") && has("light1.error_visibility.B"));
}
