//! The export format as an import format: `rsm export --recompute` on an unmodified export
//! reproduces the rendered frame's `S`, `Dr` and `D` to the bit; a modified buffer changes
//! them by the factor in closed form; bad buffers are refused with the file, layer and
//! texel named.

mod common;

use std::path::Path;

use glam::Vec3;
use rsm_reference::export::{self, import, recompute};
use rsm_reference::gather::Gatherer;
use rsm_reference::image::{Image, exr};
use rsm_reference::progress::Progress;
use rsm_reference::render::{self, Frame};
use rsm_reference::scene::{Light, Scene, file};
use rsm_reference::settings::{Estimator, Settings, SingularityGuard};

fn small_cornell() -> (Scene, Settings) {
    let (mut scene, mut settings) = file::builtin_cornell().unwrap();
    scene.camera.width = 48;
    scene.camera.height = 36;
    settings.rsm.size = 32;
    settings.gather.samples = 32;
    (scene, settings)
}

/// An open box lit by two point lights (cube maps, discs crossing face edges), with a
/// min-distance guard.
fn point_box() -> (Scene, Settings) {
    let (t, m) = common::open_box(1.0, 0.6);
    let cam = common::camera(Vec3::new(0.0, 0.5, 0.45), Vec3::new(0.0, 0.1, -0.5), 32, 24);
    let point = Light::Point(rsm_reference::scene::PointLight {
        position: Vec3::new(0.05, 0.4, 0.0),
        intensity: Vec3::new(1.0, 0.9, 0.8),
    });
    let second = Light::Point(rsm_reference::scene::PointLight {
        position: Vec3::new(-0.2, 0.3, 0.1),
        intensity: Vec3::new(0.3, 0.5, 0.7),
    });
    let scene = common::scene(t, m, cam, vec![point, second]);
    let mut settings = Settings::default();
    settings.rsm.size = 12;
    settings.gather.samples = 48;
    settings.gather.r_max = 0.3;
    settings.gather.guard = SingularityGuard::MinDistance(0.01);
    (scene, settings)
}

/// One estimator's image over the frame's RSMs, summed over the lights as `rsm render`
/// sums them.
fn from_frame(frame: &Frame, settings: &Settings, estimator: Estimator) -> Image {
    let mut gather = settings.gather.clone();
    gather.estimator = estimator;
    let mut sum = Image::new(frame.gbuffer.width, frame.gbuffer.height);
    for rsm in &frame.rsms {
        let image = Gatherer::new(rsm, &gather)
            .radiance_image(&frame.gbuffer, &Progress::none())
            .unwrap();
        for (a, b) in sum.pixels.iter_mut().zip(&image.pixels) {
            *a += *b;
        }
    }
    sum
}

fn bits(image: &Image) -> Vec<[u32; 3]> {
    image
        .pixels
        .iter()
        .map(|p| [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()])
        .collect()
}

fn read_exhaustive(dir: &Path) -> (Image, Image) {
    let set = exr::read_channels(&dir.join("exhaustive.exr")).unwrap();
    (set.rgb(Some("Dr")).unwrap(), set.rgb(Some("D")).unwrap())
}

#[test]
fn recompute_on_an_unmodified_export_is_the_frame_to_the_bit() {
    for (name, (scene, settings)) in [("cornell", small_cornell()), ("point box", point_box())] {
        for estimator in [Estimator::Unbiased, Estimator::Paper] {
            let mut settings = settings.clone();
            settings.gather.estimator = estimator;
            let tmp = tempfile::tempdir().unwrap();
            let dir = tmp.path().join("ex");
            let exported = export::export(&scene, &settings, &dir, &Progress::none()).unwrap();
            let out = tmp.path().join("re");
            let r = recompute::recompute(&dir, Some(&out), &Progress::none()).unwrap();
            let s_file = exr::read_rgb(&out.join("indirect.exr"), Some("")).unwrap();
            let s_export = export::read_expected(&dir).unwrap();
            assert_eq!(bits(&s_file), bits(&s_export), "{name} {estimator}: S");
            assert_eq!(bits(&r.sampled), bits(&exported.frame.indirect), "{name}");
            let frame = &exported.frame;
            let dr = from_frame(frame, &settings, Estimator::ExhaustiveDisc);
            let d = from_frame(frame, &settings, Estimator::ExhaustiveMap);
            let (dr_file, d_file) = read_exhaustive(&out);
            assert_eq!(bits(&dr_file), bits(&dr), "{name} {estimator}: Dr");
            assert_eq!(bits(&d_file), bits(&d), "{name} {estimator}: D");
            assert!(dr.mean().max_element() > 0.0 && d.mean().max_element() > 0.0);
            let report: serde_json::Value =
                serde_json::from_str(&std::fs::read_to_string(out.join("recompute.json")).unwrap())
                    .unwrap();
            assert_eq!(report["written"]["Dr"]["layer"], "Dr");
            assert_eq!(report["samples"], settings.gather.samples);
        }
    }
}

#[test]
fn an_exhaustive_export_recomputes_its_s_as_dr_or_d() {
    let (scene, mut settings) = small_cornell();
    for estimator in [Estimator::ExhaustiveDisc, Estimator::ExhaustiveMap] {
        settings.gather.estimator = estimator;
        let tmp = tempfile::tempdir().unwrap();
        let exported = export::export(&scene, &settings, tmp.path(), &Progress::none()).unwrap();
        std::fs::remove_file(tmp.path().join("pattern.bin")).unwrap();
        let r = recompute::recompute(tmp.path(), None, &Progress::none()).unwrap();
        assert_eq!(
            bits(&r.sampled),
            bits(&exported.frame.indirect),
            "{estimator}"
        );
        let other = if estimator == Estimator::ExhaustiveDisc {
            &r.disc
        } else {
            &r.map
        };
        assert_eq!(bits(&r.sampled), bits(other));
    }
}

/// Rewrites `dir/rsm.exr` (or `name`) with `edit` applied to the imported RSM.
fn edit_rsm(dir: &Path, name: &str, edit: impl Fn(&mut rsm_reference::rsm::Rsm)) {
    let imported = import::read_buffers(dir).unwrap();
    let k = imported
        .rsm_files
        .iter()
        .position(|p| p.file_name().unwrap() == name)
        .unwrap();
    let mut rsm = imported.rsms[k].clone();
    edit(&mut rsm);
    rsm_reference::render::output::write_rsm(&dir.join(name), &rsm).unwrap();
}

#[test]
fn halving_the_flux_halves_s_dr_and_d_exactly() {
    // Halving is exact in binary floating point (no value here is subnormal), and every
    // image is linear in the flux: each of S, Dr and D is halved to the bit.
    for (scene, settings) in [small_cornell(), point_box()] {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path();
        export::export(&scene, &settings, dir, &Progress::none()).unwrap();
        let before = recompute::recompute(dir, Some(&dir.join("a")), &Progress::none()).unwrap();
        let names: Vec<String> = import::read_buffers(dir)
            .unwrap()
            .rsm_files
            .iter()
            .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
            .collect();
        for name in &names {
            edit_rsm(dir, name, |rsm| {
                for f in &mut rsm.flux {
                    *f *= 0.5;
                }
            });
        }
        let after = recompute::recompute(dir, Some(&dir.join("b")), &Progress::none()).unwrap();
        let half = |im: &Image| Image {
            width: im.width,
            height: im.height,
            pixels: im.pixels.iter().map(|p| *p * 0.5).collect(),
        };
        assert_eq!(bits(&after.sampled), bits(&half(&before.sampled)));
        assert_eq!(bits(&after.disc), bits(&half(&before.disc)));
        assert_eq!(bits(&after.map), bits(&half(&before.map)));
        assert!(before.sampled.mean().max_element() > 0.0);
    }
}

#[test]
fn zeroing_one_light_leaves_the_other_lights_image() {
    let (scene, settings) = point_box();
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let exported = export::export(&scene, &settings, dir, &Progress::none()).unwrap();
    edit_rsm(dir, "rsm-1.exr", |rsm| {
        for f in &mut rsm.flux {
            *f = Vec3::ZERO;
        }
    });
    let r = recompute::recompute(dir, Some(&dir.join("out")), &Progress::none()).unwrap();
    // Light 0 alone, as the frame's own gather of light 0 computes it (adding light 1's
    // zeros changes no bit).
    let gatherer = Gatherer::new(&exported.frame.rsms[0], &settings.gather);
    let light0 = gatherer
        .radiance_image(&exported.frame.gbuffer, &Progress::none())
        .unwrap();
    assert_eq!(bits(&r.sampled), bits(&light0));
}

#[test]
fn a_pattern_of_another_count_or_a_missing_one_is_refused() {
    let (scene, settings) = small_cornell();
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    export::export(&scene, &settings, dir, &Progress::none()).unwrap();
    let bytes = std::fs::read(dir.join("pattern.bin")).unwrap();
    std::fs::write(dir.join("pattern.bin"), &bytes[..bytes.len() - 16]).unwrap();
    let e = recompute::recompute(dir, Some(&dir.join("o")), &Progress::none())
        .unwrap_err()
        .to_string();
    assert!(e.contains("pattern.bin") && e.contains("31 samples"), "{e}");
    std::fs::write(dir.join("pattern.bin"), &bytes[..bytes.len() - 3]).unwrap();
    let e = recompute::recompute(dir, None, &Progress::none())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("pattern.bin") && e.contains("multiple of 16"),
        "{e}"
    );
    std::fs::remove_file(dir.join("pattern.bin")).unwrap();
    let e = recompute::recompute(dir, None, &Progress::none())
        .unwrap_err()
        .to_string();
    assert!(e.contains("pattern.bin"), "{e}");
    assert!(!dir.join("o").exists() && !dir.join("exhaustive.exr").exists());
}

/// Writes a G-buffer of `layers` (name, values) of `w x h`.
fn write_gbuffer(path: &Path, w: u32, h: u32, xyz: &[(&str, &[Vec3])], scalars: &[(&str, &[f32])]) {
    let mut layers: Vec<exr::Layer> = xyz
        .iter()
        .map(|(n, v)| {
            if *n == "albedo" {
                exr::Layer::rgb(n, v)
            } else {
                exr::Layer::xyz(n, v)
            }
        })
        .collect();
    layers.extend(scalars.iter().map(|(n, v)| exr::Layer::depth(n, v)));
    exr::write_layers(path, w, h, &layers).unwrap();
}

#[test]
fn bad_buffers_are_refused_naming_file_layer_and_texel() {
    let (scene, settings) = small_cornell();
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    export::export(&scene, &settings, dir, &Progress::none()).unwrap();
    let original = import::read_buffers(dir).unwrap();
    let rsm0 = original.rsms[0].clone();
    let covered = rsm0.normal.iter().position(|n| *n != Vec3::ZERO).unwrap();
    let empty = rsm0.normal.iter().position(|n| *n == Vec3::ZERO);
    let n = rsm0.frame.size as usize;
    let at = |k: usize| format!("texel ({}, {})", k % n, k / n);
    let expect = |needles: &[&str]| {
        let e = import::read_buffers(dir).unwrap_err().to_string();
        for s in needles {
            assert!(e.contains(s), "`{s}` not in: {e}");
        }
        assert!(recompute::recompute(dir, None, &Progress::none()).is_err());
        let c = rsm_reference::conform::read_export(dir)
            .unwrap_err()
            .to_string();
        assert_eq!(c, e);
    };
    let write = |rsm: &rsm_reference::rsm::Rsm| {
        rsm_reference::render::output::write_rsm(&dir.join("rsm.exr"), rsm).unwrap();
    };

    let mut r = rsm0.clone();
    r.flux[covered].y = f32::NAN;
    write(&r);
    expect(&["rsm.exr", "layer flux", &at(covered), "finite"]);

    let mut r = rsm0.clone();
    r.position[covered].x = f32::INFINITY;
    write(&r);
    expect(&["rsm.exr", "layer position", &at(covered)]);

    let mut r = rsm0.clone();
    r.normal[covered] *= 1.01;
    write(&r);
    expect(&["rsm.exr", "layer normal", &at(covered), "unit vector"]);

    let mut r = rsm0.clone();
    r.flux[covered].x = -1.0;
    write(&r);
    expect(&["rsm.exr", "layer flux", ">= 0"]);

    if let Some(k) = empty {
        let mut r = rsm0.clone();
        r.flux[k] = Vec3::ONE;
        write(&r);
        expect(&["rsm.exr", "layer flux", &at(k), "empty texel"]);
    }

    // A missing layer: the channels present are listed.
    exr::write_layers(
        &dir.join("rsm.exr"),
        rsm0.frame.size,
        rsm0.frame.size,
        &[
            exr::Layer::xyz("position", &rsm0.position),
            exr::Layer::xyz("normal", &rsm0.normal),
        ],
    )
    .unwrap();
    expect(&["rsm.exr", "flux.R", "channels present", "normal.X"]);

    // A wrong size.
    let small: Vec<Vec3> = rsm0.position[..16].to_vec();
    exr::write_layers(
        &dir.join("rsm.exr"),
        4,
        4,
        &[
            exr::Layer::xyz("position", &small),
            exr::Layer::xyz("normal", &small),
            exr::Layer::rgb("flux", &small),
        ],
    )
    .unwrap();
    expect(&["rsm.exr", "is 4x4", "32x32"]);

    // Only the required layers (no depth.Z): accepted, and S unchanged to the bit.
    exr::write_layers(
        &dir.join("rsm.exr"),
        rsm0.frame.size,
        rsm0.frame.size,
        &[
            exr::Layer::xyz("position", &rsm0.position),
            exr::Layer::xyz("normal", &rsm0.normal),
            exr::Layer::rgb("flux", &rsm0.flux),
        ],
    )
    .unwrap();
    let g = &original.gbuffer;
    write_gbuffer(
        &dir.join("gbuffer.exr"),
        g.width,
        g.height,
        &[
            ("position", &g.position),
            ("normal", &g.normal),
            ("albedo", &g.albedo),
        ],
        &[],
    );
    let r = recompute::recompute(dir, Some(&dir.join("minimal")), &Progress::none()).unwrap();
    assert_eq!(bits(&r.sampled), bits(&export::read_expected(dir).unwrap()));

    // G-buffer: a covered pixel with a non-unit normal, then a NaN albedo.
    let pixel = g.normal.iter().position(|n| *n != Vec3::ZERO).unwrap();
    let w = g.width as usize;
    let where_ = format!("pixel ({}, {})", pixel % w, pixel / w);
    let mut normal = g.normal.clone();
    normal[pixel] = Vec3::new(0.0, 0.5, 0.0);
    write_gbuffer(
        &dir.join("gbuffer.exr"),
        g.width,
        g.height,
        &[
            ("position", &g.position),
            ("normal", &normal),
            ("albedo", &g.albedo),
        ],
        &[],
    );
    expect(&["gbuffer.exr", "layer normal", &where_, "unit vector"]);
    let mut albedo = g.albedo.clone();
    albedo[pixel].z = f32::NAN;
    write_gbuffer(
        &dir.join("gbuffer.exr"),
        g.width,
        g.height,
        &[
            ("position", &g.position),
            ("normal", &g.normal),
            ("albedo", &albedo),
        ],
        &[],
    );
    expect(&["gbuffer.exr", "layer albedo", &where_]);
    // A coverage value other than 0 or 1.
    let mut coverage = vec![0.0f32; g.position.len()];
    coverage[pixel] = 0.5;
    write_gbuffer(
        &dir.join("gbuffer.exr"),
        g.width,
        g.height,
        &[
            ("position", &g.position),
            ("normal", &g.normal),
            ("albedo", &g.albedo),
        ],
        &[("coverage", &coverage)],
    );
    expect(&["gbuffer.exr", "layer coverage", &where_, "0 or 1"]);
    // A G-buffer of another size than params.json's camera.
    write_gbuffer(
        &dir.join("gbuffer.exr"),
        4,
        4,
        &[("position", &small), ("normal", &small), ("albedo", &small)],
        &[],
    );
    expect(&["gbuffer.exr", "is 4x4", "48x36"]);
}

#[test]
fn a_params_json_without_a_required_field_names_it() {
    let (scene, settings) = small_cornell();
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    export::export(&scene, &settings, dir, &Progress::none()).unwrap();
    let text = std::fs::read_to_string(dir.join("params.json")).unwrap();
    let params: serde_json::Value = serde_json::from_str(&text).unwrap();
    for (path, field) in [
        (&["gather", "radius_texels"][..], "gather.radius_texels"),
        (&["gather", "min_distance"][..], "gather.min_distance"),
        (&["camera", "width"][..], "camera.width"),
        (&["lights"][..], "lights"),
    ] {
        let mut p = params.clone();
        let mut cur = &mut p;
        for key in &path[..path.len() - 1] {
            cur = &mut cur[*key];
        }
        cur.as_object_mut().unwrap().remove(path[path.len() - 1]);
        std::fs::write(dir.join("params.json"), p.to_string()).unwrap();
        let e = import::read_buffers(dir).unwrap_err().to_string();
        assert!(
            e.contains("params.json") && e.contains(field),
            "{field}: {e}"
        );
    }
    let mut p = params.clone();
    p["lights"][0]["view_projection"] = serde_json::json!([1, 2, 3]);
    std::fs::write(dir.join("params.json"), p.to_string()).unwrap();
    let e = import::read_buffers(dir).unwrap_err().to_string();
    assert!(
        e.contains("lights[0].view_projection") && e.contains("16"),
        "{e}"
    );
    // The minimal params.json of docs/import.md: only the fields the gather reads.
    let minimal = serde_json::json!({
        "camera": {"width": params["camera"]["width"], "height": params["camera"]["height"]},
        "gather": {
            "estimator": params["gather"]["estimator"],
            "samples": params["gather"]["samples"],
            "radius_texels": params["gather"]["radius_texels"],
            "min_distance": params["gather"]["min_distance"],
        },
        "lights": params["lights"].as_array().unwrap().iter().map(|l| serde_json::json!({
            "size": l["size"], "map": {"kind": l["map"]["kind"], "tan_half": l["map"]["tan_half"]},
            "origin": l["origin"], "axis": l["axis"], "right": l["right"], "up": l["up"],
            "near": l["near"], "far": l["far"], "view": l["view"],
            "projection": l["projection"], "view_projection": l["view_projection"],
            "rsm_file": l["rsm_file"],
        })).collect::<Vec<_>>(),
    });
    std::fs::write(dir.join("params.json"), minimal.to_string()).unwrap();
    let r = recompute::recompute(dir, Some(&dir.join("m")), &Progress::none()).unwrap();
    assert_eq!(bits(&r.sampled), bits(&export::read_expected(dir).unwrap()));
}

#[test]
fn the_frame_of_an_export_and_render_agree() {
    // Guards the premise of the tests above: export's S is render's.
    let (scene, settings) = small_cornell();
    let tmp = tempfile::tempdir().unwrap();
    let exported = export::export(&scene, &settings, tmp.path(), &Progress::none()).unwrap();
    let frame = render::render(&scene, &settings, &Progress::none()).unwrap();
    assert_eq!(bits(&exported.frame.indirect), bits(&frame.indirect));
}

#[test]
fn the_command_line_recomputes_into_the_directory_or_out() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let (code, _, err) = common::rsm(
        &[
            "export",
            "--out",
            "ex",
            "--width",
            "40",
            "--height",
            "30",
            "--rsm-size",
            "32",
            "--samples",
            "16",
        ],
        d,
    );
    assert_eq!(code, 0, "{err}");
    let s = exr::read_rgb(&d.join("ex/indirect.exr"), Some("")).unwrap();
    let (code, out, err) = common::rsm(&["export", "--recompute", "ex", "--out", "re"], d);
    assert_eq!(code, 0, "{err}");
    assert!(
        out.contains("Dr") && out.contains("exhaustive.exr"),
        "{out}"
    );
    let again = exr::read_rgb(&d.join("re/indirect.exr"), Some("")).unwrap();
    assert_eq!(bits(&again), bits(&s));
    assert!(d.join("re/exhaustive.exr").exists() && d.join("re/recompute.json").exists());
    // Into the directory itself, with the JSON on stdout.
    let (code, out, err) = common::rsm(&["export", "--recompute", "ex", "--json"], d);
    assert_eq!(code, 0, "{err}");
    let j: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(j["written"]["D"]["file"], "exhaustive.exr");
    assert!(d.join("ex/exhaustive.exr").exists());
    // Scene options do not apply; a bad directory is exit 2 with the file named.
    let (code, _, err) = common::rsm(&["export", "--recompute", "ex", "--samples", "8"], d);
    assert_eq!(code, 2);
    assert!(err.contains("--recompute"), "{err}");
    std::fs::remove_file(d.join("ex/gbuffer.exr")).unwrap();
    let (code, _, err) = common::rsm(&["export", "--recompute", "ex", "--out", "bad"], d);
    assert_eq!(code, 2);
    assert!(err.contains("gbuffer.exr"), "{err}");
    assert!(!d.join("bad").exists());
}

#[test]
fn conform_judges_the_gather_on_the_users_own_buffers() {
    // The user's RSM pass differs (flux x 0.75 and one texel's normal turned): `rsm conform`'s
    // expectation on the edited directory is the recomputed `Dr` of that directory, to the
    // bit, and no longer the original export's.
    let (scene, settings) = small_cornell();
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    export::export(&scene, &settings, dir, &Progress::none()).unwrap();
    let original = recompute::recompute(dir, Some(&dir.join("a")), &Progress::none()).unwrap();
    edit_rsm(dir, "rsm.exr", |rsm| {
        for f in &mut rsm.flux {
            *f *= 0.75;
        }
        let k = rsm.normal.iter().position(|n| n.y > 0.9).unwrap();
        rsm.normal[k] = Vec3::new(0.6, 0.8, 0.0);
    });
    let edited = recompute::recompute(dir, Some(&dir.join("b")), &Progress::none()).unwrap();
    let input = rsm_reference::conform::read_export(dir).unwrap();
    let m = rsm_reference::conform::pixel_moments(
        &input,
        rsm_reference::conform::SampledEstimator::Unbiased,
        rsm_reference::conform::Density::Polar,
    );
    let expected = Image {
        width: m.width,
        height: m.height,
        pixels: m.expected.clone(),
    };
    assert_eq!(bits(&expected), bits(&edited.disc));
    assert_ne!(bits(&expected), bits(&original.disc));
}
