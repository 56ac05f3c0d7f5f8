//! `rsm conform`'s exact moments and tests: `unbiased`'s expectation is `Dr` to the bit,
//! closed forms on a field of identical texels, Monte Carlo twins (the mean and the
//! variance of many independently seeded frames of an independent sampler), cube maps
//! across face edges, and the command line (exit codes, outputs, bad input).

mod common;

use common::rsm;
#[path = "conform_sampler/mod.rs"]
mod sampler;

use glam::Vec3;
use rsm_reference::conform::{
    self, ConformInput, Density, PatternSharing, PixelMoments, SampledEstimator, TestOptions,
};
use rsm_reference::export;
use rsm_reference::image::{Image, exr};
use rsm_reference::progress::Progress;
use rsm_reference::render;
use rsm_reference::scene::{Light, Scene, file};
use rsm_reference::settings::{Estimator, Settings, SingularityGuard};
use rsm_reference::testing::geometry_term;

use sampler::{Bug, Pattern, Warp};

/// The built-in Cornell box, small: 64x48 pixels, 32^2 RSM.
fn small_cornell() -> (Scene, Settings) {
    let (mut scene, mut settings) = file::builtin_cornell().unwrap();
    scene.camera.width = 64;
    scene.camera.height = 48;
    settings.rsm.size = 32;
    settings.gather.samples = 32;
    (scene, settings)
}

/// An open box lit by a point light inside it: a cube map of 12^2 per face, discs of
/// radius 3.6 texels crossing face edges; with a min-distance guard.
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
    settings.gather.guard = SingularityGuard::MinDistance(0.01);
    (scene, settings)
}

/// Renders `scene` with `exhaustive-disc` (its `indirect` is `Dr`) and returns the
/// conformance input and `Dr`.
fn input_and_dr((scene, settings): &(Scene, Settings)) -> (ConformInput, Image) {
    let mut s = settings.clone();
    s.gather.estimator = Estimator::ExhaustiveDisc;
    let frame = render::render(scene, &s, &Progress::none()).unwrap();
    (ConformInput::from_frame(&s, &frame), frame.indirect)
}

fn assert_bitwise(m: &PixelMoments, dr: &Image) {
    let mut nonzero = 0;
    for (k, (a, b)) in m.expected.iter().zip(&dr.pixels).enumerate() {
        assert_eq!(
            a.to_array().map(f32::to_bits),
            b.to_array().map(f32::to_bits),
            "pixel {k}"
        );
        nonzero += usize::from(*b != Vec3::ZERO);
        // The f64 expectation is the same sum, to rounding.
        for c in 0..3 {
            let e = m.mean[k][c];
            assert!(
                (e - f64::from(b[c])).abs() <= 1e-6 * e.abs() + 1e-30,
                "{e} vs {}",
                b[c]
            );
        }
    }
    assert!(nonzero > dr.pixels.len() / 4, "{nonzero}");
}

#[test]
fn unbiased_expectation_is_dr_to_the_bit_on_planar_and_cube_maps() {
    for scene in [small_cornell(), point_box()] {
        let (input, dr) = input_and_dr(&scene);
        for density in [Density::UniformDisc, Density::Polar] {
            let m = conform::pixel_moments(&input, SampledEstimator::Unbiased, density);
            assert_bitwise(&m, &dr);
        }
    }
}

#[test]
fn the_export_directory_gives_the_same_moments() {
    let scene = small_cornell();
    let dir = tempfile::tempdir().unwrap();
    export::export(&scene.0, &scene.1, dir.path(), &Progress::none()).unwrap();
    let from_files = conform::read_export(dir.path()).unwrap();
    let (input, dr) = input_and_dr(&scene);
    let a = conform::pixel_moments(&from_files, SampledEstimator::Unbiased, Density::Polar);
    let b = conform::pixel_moments(&input, SampledEstimator::Unbiased, Density::Polar);
    assert_bitwise(&a, &dr);
    assert_eq!(a.variance, b.variance);
}

#[test]
fn a_field_of_identical_texels_has_the_closed_form_moments() {
    // Every texel at one point with one normal and flux: each receiver sees the same L0
    // from every texel, so E = L0 * pi R^2 (disc inside the map) for every pair, and the
    // one-sample variances are 0 (unbiased, uniform), E^2 / 3 (unbiased, polar: E[X^2] =
    // 2 pi R L0^2 int r = 4/3 (pi R^2 L0)^2), 4 E^2 / 5 (paper, polar: 9 pi / (2R) int r^3)
    // and E^2 / 3 (paper, uniform: 4 pi / R^2 int r^4).
    let scene = small_cornell();
    let (mut input, _) = input_and_dr(&scene);
    let p0 = Vec3::new(0.3, 0.05, 0.25);
    let n0 = Vec3::new(0.0, 1.0, 0.0);
    let f0 = Vec3::new(1e-3, 2e-3, 5e-4);
    let light = &mut input.lights[0];
    light.position.iter_mut().for_each(|p| *p = p0);
    light.normal.iter_mut().for_each(|n| *n = n0);
    light.flux_over_pi.iter_mut().for_each(|f| *f = f0);
    let r = f64::from(input.radius_texels);
    let size = light.frame.size as f32;
    let frame = light.frame.clone();
    let cases = [
        (SampledEstimator::Unbiased, Density::UniformDisc, 0.0),
        (SampledEstimator::Unbiased, Density::Polar, 1.0 / 3.0),
        (SampledEstimator::Paper, Density::Polar, 0.8),
        (SampledEstimator::Paper, Density::UniformDisc, 1.0 / 3.0),
    ];
    for (estimator, density, var_ratio) in cases {
        let m = conform::pixel_moments(&input, estimator, density);
        let mut checked = 0;
        for k in 0..m.mean.len() {
            let rec = &input.receivers;
            if !rec.covered[k] {
                continue;
            }
            let Some(st) = frame.project(rec.position[k]) else {
                continue;
            };
            let c = st * size;
            let margin = input.radius_texels + 0.01;
            if c.min_element() < margin || c.max_element() > size - margin {
                continue;
            }
            let g = f64::from(geometry_term(rec.position[k], rec.normal[k], p0, n0, 0.0));
            if g == 0.0 {
                continue;
            }
            for ch in 0..3 {
                let l0 =
                    f64::from(rec.albedo[k][ch]) / std::f64::consts::PI * f64::from(f0[ch]) * g;
                let e = l0 * std::f64::consts::PI * r * r;
                let got = m.mean[k][ch];
                assert!(
                    (got - e).abs() < 1e-9 * e,
                    "{estimator:?} {density:?}: {got} vs {e}"
                );
                let v = m.variance[k][ch];
                assert!(
                    (v - var_ratio * e * e).abs() < 1e-8 * e * e,
                    "{estimator:?} {density:?}: var {v} vs {}",
                    var_ratio * e * e
                );
            }
            checked += 1;
        }
        assert!(checked > 100, "{checked}");
    }
}

/// The mean and the variance of `frames` independently seeded frames of the sampler
/// against the moments: the standardised deviations of the per-pixel means must have mean
/// 0 and mean square 1, and the frames' per-pixel variance over `Var / K` mean 1, each
/// within four of its standard errors (measured from the spread over pixels of each
/// pixel's channel average).
fn monte_carlo_twin(input: &ConformInput, warp: Warp, density: Density, k: u32, frames: u64) {
    twin_of(
        input,
        SampledEstimator::Unbiased,
        Bug::None,
        warp,
        density,
        k,
        frames,
    );
}

/// [`monte_carlo_twin`] for `estimator`, the sampler's weights changed by `bug` (the
/// `paper` weights are the sampler's `Bug::PaperWeights`).
fn twin_of(
    input: &ConformInput,
    estimator: SampledEstimator,
    bug: Bug,
    warp: Warp,
    density: Density,
    k: u32,
    frames: u64,
) {
    let m = conform::pixel_moments(input, estimator, density);
    let images: Vec<Image> = (0..frames)
        .map(|f| sampler::frame(input, Pattern::Iid, warp, k, 1000 + f, bug))
        .collect();
    let nf = frames as f64;
    // Per pixel, the average over its channels (which share the samples, so they are not
    // independent of each other); pixels are independent, so the spread of these averages
    // gives the standard errors.
    let (mut zs, mut z2s, mut ratios) = (Vec::new(), Vec::new(), Vec::new());
    for p in 0..m.mean.len() {
        if !m.covered[p] {
            continue;
        }
        let (mut z, mut z2, mut ratio, mut count) = (0.0, 0.0, 0.0, 0.0);
        for c in 0..3 {
            let var = m.variance[p][c];
            if var <= 0.0 {
                continue;
            }
            let vals: Vec<f64> = images.iter().map(|i| f64::from(i.pixels[p][c])).collect();
            let mean = vals.iter().sum::<f64>() / nf;
            let zc = (mean - m.mean[p][c]) / (var / (f64::from(k) * nf)).sqrt();
            let s2 = vals.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (nf - 1.0);
            z += zc;
            z2 += zc * zc;
            ratio += s2 / (var / f64::from(k));
            count += 1.0;
        }
        if count > 0.0 {
            zs.push(z / count);
            z2s.push(z2 / count);
            ratios.push(ratio / count);
        }
    }
    let stats = |v: &[f64]| {
        let n = v.len() as f64;
        let mean = v.iter().sum::<f64>() / n;
        let sd = (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
        (mean, sd / n.sqrt())
    };
    let (zm, zse) = stats(&zs);
    let (z2m, z2se) = stats(&z2s);
    let (rm, rse) = stats(&ratios);
    println!(
        "{warp:?}: {} pixels, mean z {zm:.4} +- {zse:.4}, mean z^2 {z2m:.4} +- {z2se:.4}, \
         variance ratio {rm:.4} +- {rse:.4}",
        zs.len()
    );
    assert!(zs.len() > 300);
    assert!(zm.abs() < 4.0 * zse, "mean z {zm} (se {zse})");
    assert!((z2m - 1.0).abs() < 4.0 * z2se, "mean z^2 {z2m} (se {z2se})");
    assert!(
        (rm - 1.0).abs() < 4.0 * rse,
        "variance ratio {rm} (se {rse})"
    );
}

#[test]
fn frames_of_an_independent_sampler_have_the_computed_mean_and_variance() {
    let (input, _) = input_and_dr(&small_cornell());
    monte_carlo_twin(&input, Warp::UniformDisc, Density::UniformDisc, 16, 200);
    monte_carlo_twin(&input, Warp::Polar, Density::Polar, 16, 200);
}

#[test]
fn paper_weights_frames_have_the_computed_mean_and_variance() {
    // The paper's weight at its large-K limit, 3 pi r^2 per sample under the polar density
    // (the sampler's `PaperWeights`), planar and cube maps.
    for scene in [small_cornell(), point_box()] {
        let (input, _) = input_and_dr(&scene);
        let (p, b) = (SampledEstimator::Paper, Bug::PaperWeights);
        twin_of(&input, p, b, Warp::Polar, Density::Polar, 16, 200);
    }
}

#[test]
fn cube_map_frames_across_face_edges_have_the_computed_mean_and_variance() {
    let (input, _) = input_and_dr(&point_box());
    monte_carlo_twin(&input, Warp::UniformDisc, Density::UniformDisc, 16, 300);
    monte_carlo_twin(&input, Warp::Polar, Density::Polar, 16, 300);
}

#[test]
fn a_correct_candidate_passes_and_planted_bugs_fail() {
    let (input, _) = input_and_dr(&small_cornell());
    let m = conform::pixel_moments(&input, SampledEstimator::Unbiased, Density::UniformDisc);
    let opts = TestOptions {
        samples: 64,
        ..TestOptions::default()
    };
    let good = sampler::frame(&input, Pattern::Iid, Warp::UniformDisc, 64, 5, Bug::None);
    let o = conform::evaluate(&m, &[good], &opts);
    assert!(o.passed(), "{o:?}");
    for bug in [Bug::MissingInvPi, Bug::Scale(1.2)] {
        let bad = sampler::frame(&input, Pattern::Iid, Warp::UniformDisc, 64, 5, bug);
        let o = conform::evaluate(&m, &[bad], &opts);
        assert!(!o.passed(), "{bug:?}");
        assert!(o.global.rejects, "{bug:?}");
    }
    // A pattern shared by all pixels: one frame cannot be judged globally, two can.
    let shared: Vec<Image> = (0..2)
        .map(|s| {
            sampler::frame(
                &input,
                Pattern::Shared,
                Warp::UniformDisc,
                64,
                9 + s,
                Bug::None,
            )
        })
        .collect();
    let opts_shared = TestOptions {
        pattern: PatternSharing::Shared,
        ..opts
    };
    let one = conform::evaluate(&m, &shared[..1], &opts_shared);
    assert!(!one.global.judged && one.passed());
    let two = conform::evaluate(&m, &shared, &opts_shared);
    assert!(two.global.judged && two.global.variance_from == "frames");
}

#[test]
fn the_command_line_judges_reports_and_refuses_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let scene = small_cornell();
    export::export(&scene.0, &scene.1, &d.join("ex"), &Progress::none()).unwrap();
    let input = conform::read_export(&d.join("ex")).unwrap();
    let good = sampler::frame(&input, Pattern::Iid, Warp::Polar, 64, 3, Bug::None);
    let bad = sampler::frame(&input, Pattern::Iid, Warp::Polar, 64, 3, Bug::MissingInvPi);
    exr::write_rgb(&d.join("good.exr"), &good, "").unwrap();
    exr::write_rgb(&d.join("bad.exr"), &bad, "").unwrap();
    let base = ["conform", "ex", "--samples", "64", "--density", "polar"];
    let with = |extra: &[&str]| {
        let mut v: Vec<&str> = base.to_vec();
        v.extend_from_slice(extra);
        rsm(&v, d)
    };
    let (code, out, err) = with(&["good.exr", "--out", "maps", "--json=r.json"]);
    assert_eq!(code, 0, "{out}{err}");
    assert!(
        out.contains("PASS") && out.contains("global ratio"),
        "{out}"
    );
    for f in ["z.exr", "z.png", "pvalue.exr", "pvalue.png", "report.json"] {
        assert!(d.join("maps").join(f).is_file(), "{f}");
    }
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("r.json")).unwrap()).unwrap();
    assert_eq!(report["verdict"], "pass");
    let (code, out, _) = with(&["bad.exr"]);
    assert_eq!(code, 1, "{out}");
    assert!(
        out.contains("FAIL") && out.contains("% above the expectation"),
        "{out}"
    );
    let (code, out, _) = with(&["bad.exr", "--report-only", "--json"]);
    assert_eq!(code, 0);
    let j: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(j["verdict"], "report-only");
    // Unusable input: exit 2 with the file named.
    std::fs::write(d.join("text.exr"), "not an image").unwrap();
    let (code, _, err) = with(&["text.exr"]);
    assert_eq!(code, 2);
    assert!(err.contains("text.exr"), "{err}");
    let small = Image::new(8, 8);
    exr::write_rgb(&d.join("small.exr"), &small, "").unwrap();
    let (code, _, err) = with(&["small.exr"]);
    assert_eq!(code, 2);
    assert!(err.contains("small.exr") && err.contains("is 8x8"), "{err}");
    let (code, _, err) = rsm(
        &[
            "conform",
            "nowhere",
            "good.exr",
            "--samples",
            "64",
            "--density",
            "polar",
        ],
        d,
    );
    assert_eq!(code, 2);
    assert!(err.contains("params.json"), "{err}");
    let (code, _, err) = with(&["good.exr", "--alpha", "2"]);
    assert_eq!(code, 2);
    assert!(err.contains("--alpha"), "{err}");
    let (code, _, _) = rsm(&["conform", "ex", "good.exr", "--samples", "64"], d);
    assert_eq!(code, 2, "--density is required");
}
