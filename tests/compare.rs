//! `compare` as a library call and as `rsm compare`: the metrics, the verdicts, and every
//! kind of unusable input.

mod common;
use common::rsm;

use glam::Vec3;
use rsm_reference::compare::{self, CompareOptions, Domain, PixelTolerance, Thresholds};
use rsm_reference::image::{Image, exr, png};

/// A smooth test image, `w x h`, values up to about `scale`.
fn ramp(w: u32, h: u32, scale: f32) -> Image {
    let mut img = Image::new(w, h);
    for j in 0..h {
        for i in 0..w {
            let u = (i as f32 + 0.5) / w as f32;
            let v = (j as f32 + 0.5) / h as f32;
            img.set(i, j, Vec3::new(u, v, 0.5 * (u + v)) * scale);
        }
    }
    img
}

#[test]
fn identical_images_pass_with_zero_error() {
    let a = ramp(16, 12, 0.3);
    let options = CompareOptions {
        thresholds: Thresholds {
            max_rel_mse: Some(0.0),
            max_abs: Some(0.0),
            max_fraction_over: Some(0.0),
            max_flip: Some(0.0),
            ..Thresholds::default()
        },
        ..CompareOptions::default()
    };
    let r = compare::compare(&a, &a, &options).unwrap();
    assert!(r.passed(), "{}", r.summary());
    assert_eq!(r.coverage.compared_pixels, 16 * 12);
    assert_eq!(r.errors.rmse, 0.0);
    assert_eq!(r.errors.relative_mse, 0.0);
    assert_eq!(r.errors.max_abs_error.unwrap().value, 0.0);
    assert_eq!(r.flip.as_ref().unwrap().mean, 0.0);
    assert_eq!(r.verdict.checks.len(), 4);
    assert_eq!(r.means.mean_ratio, Some(1.0));
}

#[test]
fn hand_computed_report() {
    // Reference 2x1: (1, 1, 1), (0.5, 0.5, 0.5). Candidate: (1, 1, 1.5), (0.5, 0.5, 0.5).
    let b = Image {
        width: 2,
        height: 1,
        pixels: vec![Vec3::ONE, Vec3::splat(0.5)],
    };
    let mut a = b.clone();
    a.pixels[0].z = 1.5;
    let options = CompareOptions {
        eps: 0.25,
        pixel_tolerance: PixelTolerance { abs: 0.1, rel: 0.2 },
        flip: None,
        ..CompareOptions::default()
    };
    let r = compare::compare(&a, &b, &options).unwrap();
    assert!((r.errors.mean_abs_error - 0.5 / 6.0).abs() < 1e-12);
    assert!((r.errors.rmse - (0.25f64 / 6.0).sqrt()).abs() < 1e-12);
    // 0.25 / (1 + 0.25) / 6
    assert!((r.errors.relative_mse - 0.2 / 6.0).abs() < 1e-12);
    let m = r.errors.max_abs_error.unwrap();
    assert_eq!((m.i, m.j, m.channel, m.value), (0, 0, 2, 0.5));
    // 0.5 > 0.1 + 0.2 * 1: pixel (0, 0) is over; ratio 0.5 / 0.3.
    assert_eq!(r.over.pixels_over, 1);
    assert_eq!(r.over.first_over, vec![[0, 0]]);
    assert!((r.over.fraction_over - 0.5).abs() < 1e-12);
    assert!((r.over.max_tolerance_ratio - 0.5 / 0.3).abs() < 1e-9);
    // Without limits, a finite candidate passes; with one it fails.
    assert!(r.passed());
    let strict = CompareOptions {
        thresholds: Thresholds {
            max_abs: Some(0.4),
            ..Thresholds::default()
        },
        ..options
    };
    let r = compare::compare(&a, &b, &strict).unwrap();
    assert!(!r.passed());
    assert!(
        r.verdict.failures[0].contains("max_abs_error"),
        "{:?}",
        r.verdict.failures
    );
    let json: serde_json::Value = serde_json::from_str(&r.to_json()).unwrap();
    assert_eq!(json["passed"], false);
    assert_eq!(json["max_abs_error"]["i"], 0);
    assert_eq!(json["checks"][0]["metric"], "max_abs_error");
}

#[test]
fn different_sizes_are_an_error_naming_both() {
    let e = compare::compare(
        &ramp(4, 3, 1.0),
        &ramp(3, 4, 1.0),
        &CompareOptions::default(),
    )
    .unwrap_err();
    let msg = e.to_string();
    assert!(msg.contains("4x3") && msg.contains("3x4"), "{msg}");
    assert_eq!(e.exit_code(), 2);
}

#[test]
fn nan_and_inf_in_the_candidate_are_counted_located_and_fail() {
    let b = ramp(8, 6, 1.0);
    let mut a = b.clone();
    a.set(3, 1, Vec3::new(f32::NAN, 0.0, 0.0));
    a.set(5, 4, Vec3::new(0.0, f32::INFINITY, 0.0));
    let r = compare::compare(&a, &b, &CompareOptions::default()).unwrap();
    assert!(!r.passed());
    assert_eq!(r.coverage.candidate_nonfinite.count, 2);
    assert_eq!(r.coverage.candidate_nonfinite.first, vec![[3, 1], [5, 4]]);
    assert_eq!(r.coverage.compared_pixels, 46);
    // The other pixels still compare equal.
    assert_eq!(r.errors.rmse, 0.0);
    assert!(
        r.verdict.failures[0].contains("NaN"),
        "{:?}",
        r.verdict.failures
    );
    assert!(r.summary().contains("(3, 1)"));
    // Masked out, the NaN pixels do not count.
    let mut mask = vec![true; 48];
    mask[8 + 3] = false;
    mask[4 * 8 + 5] = false;
    let r = compare::compare(
        &a,
        &b,
        &CompareOptions {
            mask: Some(mask),
            ..CompareOptions::default()
        },
    )
    .unwrap();
    assert!(r.passed(), "{}", r.summary());
    assert_eq!(r.coverage.masked_out, 2);
}

#[test]
fn the_mask_limits_the_comparison() {
    let b = ramp(8, 6, 1.0);
    let mut a = b.clone();
    for i in 0..8 {
        a.set(i, 0, Vec3::splat(9.0));
    }
    let mask: Vec<bool> = (0..48).map(|k| k >= 8).collect();
    let options = CompareOptions {
        mask: Some(mask),
        thresholds: Thresholds {
            max_abs: Some(0.0),
            ..Thresholds::default()
        },
        ..CompareOptions::default()
    };
    let r = compare::compare(&a, &b, &options).unwrap();
    assert!(r.passed(), "{}", r.summary());
    assert_eq!(r.coverage.compared_pixels, 40);
    let bad = CompareOptions {
        mask: Some(vec![false; 48]),
        ..CompareOptions::default()
    };
    assert!(compare::compare(&a, &b, &bad).is_err());
    let short = CompareOptions {
        mask: Some(vec![true; 5]),
        ..CompareOptions::default()
    };
    assert!(compare::compare(&a, &b, &short).is_err());
}

#[test]
fn the_error_map_is_red_where_too_bright_blue_where_too_dark() {
    let b = ramp(4, 2, 1.0);
    let mut a = b.clone();
    a.set(0, 0, b.get(0, 0) + Vec3::splat(0.5));
    a.set(1, 0, b.get(1, 0) - Vec3::splat(0.5));
    a.set(2, 0, Vec3::splat(f32::NAN));
    let mut mask = vec![true; 8];
    mask[7] = false;
    let r = compare::compare(
        &a,
        &b,
        &CompareOptions {
            mask: Some(mask),
            ..CompareOptions::default()
        },
    )
    .unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("err.png");
    let max = compare::write_error_map(&r, &path, None).unwrap();
    assert!((max - 0.5).abs() < 1e-6);
    // The map keeps its pixels' places; its legend lies below and right of it.
    let (w, h, px) = png::read_srgb8(&path).unwrap();
    assert!(w >= 4 && h > 2, "{w}x{h}");
    let at = |i: usize, j: usize| &px[3 * (j * w as usize + i)..3 * (j * w as usize + i) + 3];
    assert_eq!(at(0, 0), &[255, 0, 0]);
    assert_eq!(at(1, 0), &[0, 0, 255]);
    assert_eq!(at(2, 0), &[0, 0, 0]);
    assert_eq!(at(3, 0), &[255, 255, 255]);
    assert_eq!(at(3, 1), &[128, 128, 128]);
}

#[test]
fn one_extreme_pixel_does_not_wash_the_error_map_out() {
    // Every pixel 0.01 too bright, one corner 100 too bright: the map's default scale is
    // the 99th percentile of |a - b| (0.01), not the corner's 100, so the map is red, not
    // white, and its legend states the scale.
    let b = ramp(20, 10, 1.0);
    let mut a = b.clone();
    for p in &mut a.pixels {
        *p += Vec3::splat(0.01);
    }
    a.set(19, 9, b.get(19, 9) + Vec3::splat(100.0));
    let r = compare::compare(&a, &b, &CompareOptions::default()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("err.png");
    let max = compare::write_error_map(&r, &path, None).unwrap();
    assert!((max - 0.01).abs() < 1e-4, "{max}");
    let (w, h, px) = png::read_srgb8(&path).unwrap();
    assert!(h > 10);
    let at = |i: usize, j: usize| &px[3 * (j * w as usize + i)..3 * (j * w as usize + i) + 3];
    assert_eq!(at(0, 0), &[255, 0, 0]);
    assert_eq!(at(19, 9), &[255, 0, 0]);
    // With the old maximum-error scale pixel (0, 0) would be (255, 255, 255) to the byte.
    let explicit = compare::write_error_map(&r, &path, Some(100.0)).unwrap();
    assert_eq!(explicit, 100.0);
    let (w, _, px) = png::read_srgb8(&path).unwrap();
    assert_eq!(&px[0..3], &[255, 255, 255], "{w}");
}

/// A directory with `ref.exr` (plain RGB), `same.exr`, `off.exr` (1% brighter),
/// `small.exr` (another size), `layers.exr` (layers `a` and `b`), `nan.exr`.
fn files() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let r = ramp(16, 12, 0.5);
    exr::write_rgb(&d.join("ref.exr"), &r, "").unwrap();
    exr::write_rgb(&d.join("same.exr"), &r, "").unwrap();
    let mut off = r.clone();
    for p in &mut off.pixels {
        *p *= 1.01;
    }
    exr::write_rgb(&d.join("off.exr"), &off, "").unwrap();
    exr::write_rgb(&d.join("small.exr"), &ramp(8, 6, 0.5), "").unwrap();
    exr::write_layers(
        &d.join("layers.exr"),
        16,
        12,
        &[
            exr::Layer {
                name: "a",
                channels: exr::Channels::Rgb(&r.pixels),
            },
            exr::Layer {
                name: "b",
                channels: exr::Channels::Rgb(&off.pixels),
            },
        ],
    )
    .unwrap();
    let mut nan = r.clone();
    nan.set(2, 3, Vec3::splat(f32::NAN));
    exr::write_rgb(&d.join("nan.exr"), &nan, "").unwrap();
    dir
}

#[test]
fn exit_status_0_on_pass_1_on_fail() {
    let dir = files();
    let d = dir.path();
    let (code, stdout, stderr) = rsm(
        &["compare", "same.exr", "ref.exr", "--tolerance", "1e-9"],
        d,
    );
    assert_eq!(code, 0, "{stdout}{stderr}");
    assert!(stdout.contains("PASS"));
    let (code, stdout, _) = rsm(
        &[
            "compare",
            "off.exr",
            "ref.exr",
            "--tolerance",
            "1e-9",
            "--json=r.json",
            "--error-map",
            "e.png",
        ],
        d,
    );
    assert_eq!(code, 1, "{stdout}");
    assert!(
        stdout.contains("FAIL") && stdout.contains("relative_mse"),
        "{stdout}"
    );
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("r.json")).unwrap()).unwrap();
    assert_eq!(v["passed"], false);
    assert_eq!(v["candidate"], "off.exr");
    assert!((v["mean_ratio"].as_f64().unwrap() - 1.01).abs() < 1e-5);
    assert!(v["flip"]["mean"].as_f64().unwrap() > 0.0);
    assert!(d.join("e.png").is_file());
    // Within a 2% per-pixel tolerance the same files pass.
    let (code, stdout, _) = rsm(
        &[
            "compare",
            "off.exr",
            "ref.exr",
            "--pixel-rel",
            "0.02",
            "--max-fraction-over",
            "0",
        ],
        d,
    );
    assert_eq!(code, 0, "{stdout}");
    // A report that cannot be written (its directory is a file) exits 3, not 1.
    std::fs::write(d.join("plain"), b"a file").unwrap();
    for option in [&["--json=plain/r.out"][..], &["--error-map", "plain/r.out"]] {
        let mut args = vec!["compare", "same.exr", "ref.exr"];
        args.extend(option);
        let (code, _, err) = rsm(&args, d);
        assert_eq!(code, 3, "{option:?}: {err}");
        assert!(err.contains("plain"), "{err}");
    }
    // A NaN candidate fails even without limits; `--json` prints only JSON.
    let (code, stdout, _) = rsm(&["compare", "nan.exr", "ref.exr", "--json"], d);
    assert_eq!(code, 1);
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(v["candidate_nonfinite"]["count"], 1);
    assert_eq!(
        v["candidate_nonfinite"]["first"][0],
        serde_json::json!([2, 3])
    );
}

#[test]
fn layers_are_chosen_per_file() {
    let dir = files();
    let d = dir.path();
    let (code, out, err) = rsm(
        &[
            "compare",
            "layers.exr",
            "ref.exr",
            "--candidate-layer",
            "a",
            "--max-abs",
            "0",
        ],
        d,
    );
    assert_eq!(code, 0, "{out}{err}");
    let (code, out, _) = rsm(
        &[
            "compare",
            "layers.exr",
            "layers.exr",
            "--candidate-layer",
            "b",
            "--reference-layer",
            "a",
            "--max-abs",
            "0",
        ],
        d,
    );
    assert_eq!(code, 1, "{out}");
    // Two RGB layers and none named: unusable, listing them.
    let (code, _, err) = rsm(&["compare", "layers.exr", "ref.exr"], d);
    assert_eq!(code, 2);
    assert!(err.contains("a, b"), "{err}");
}

#[test]
fn unusable_input_exits_2_and_writes_nothing() {
    let dir = files();
    let d = dir.path();
    let outputs = ["--json=r.json", "--error-map", "e.png"];
    let check_nothing_written = || {
        assert!(!d.join("r.json").exists());
        assert!(!d.join("e.png").exists());
    };
    // Sizes differ: both named.
    let mut args = vec!["compare", "small.exr", "ref.exr"];
    args.extend(outputs);
    let (code, _, err) = rsm(&args, d);
    assert_eq!(code, 2);
    assert!(err.contains("8x6") && err.contains("16x12"), "{err}");
    check_nothing_written();
    // A missing layer: the channels present are listed.
    let mut args = vec!["compare", "ref.exr", "ref.exr", "--layer", "indirect"];
    args.extend(outputs);
    let (code, _, err) = rsm(&args, d);
    assert_eq!(code, 2);
    assert!(
        err.contains("indirect.R") && err.contains("B, G, R"),
        "{err}"
    );
    check_nothing_written();
    // A missing file, and a file that is no image.
    let mut args = vec!["compare", "missing.exr", "ref.exr"];
    args.extend(outputs);
    let (code, _, err) = rsm(&args, d);
    assert_eq!(code, 2);
    assert!(err.contains("missing.exr"), "{err}");
    std::fs::write(d.join("junk.png"), b"not an image").unwrap();
    let mut args = vec!["compare", "junk.png", "ref.exr"];
    args.extend(outputs);
    let (code, _, err) = rsm(&args, d);
    assert_eq!(code, 2);
    assert!(err.contains("junk.png"), "{err}");
    // A text file named .exr is called what it is not: an OpenEXR file.
    std::fs::write(d.join("text.exr"), b"not an image").unwrap();
    let mut args = vec!["compare", "text.exr", "ref.exr"];
    args.extend(outputs);
    let (code, _, err) = rsm(&args, d);
    assert_eq!(code, 2);
    assert!(
        err.contains("text.exr") && err.contains("not an OpenEXR file"),
        "{err}"
    );
    check_nothing_written();
    // A bad option value.
    let mut args = vec!["compare", "ref.exr", "ref.exr", "--transfer", "gamma"];
    args.extend(outputs);
    let (code, _, err) = rsm(&args, d);
    assert_eq!(code, 2);
    assert!(err.contains("--transfer"), "{err}");
    check_nothing_written();
    for bad in ["0", "-1", "nan"] {
        let option = format!("--error-map-max={bad}");
        let mut args = vec!["compare", "ref.exr", "ref.exr", option.as_str()];
        args.extend(outputs);
        let (code, _, err) = rsm(&args, d);
        assert_eq!(code, 2, "{bad}");
        assert!(err.contains("--error-map-max"), "{err}");
        check_nothing_written();
    }
    // A mask of another size, and a mask that selects nothing.
    exr::write_rgb(&d.join("m.exr"), &Image::new(8, 6), "").unwrap();
    let mut args = vec!["compare", "ref.exr", "ref.exr", "--mask", "m.exr"];
    args.extend(outputs);
    let (code, _, err) = rsm(&args, d);
    assert_eq!(code, 2);
    assert!(err.contains("8x6") && err.contains("16x12"), "{err}");
    check_nothing_written();
    exr::write_rgb(&d.join("m0.exr"), &Image::new(16, 12), "").unwrap();
    let mut args = vec!["compare", "ref.exr", "ref.exr", "--mask", "m0.exr"];
    args.extend(outputs);
    let (code, _, err) = rsm(&args, d);
    assert_eq!(code, 2);
    assert!(err.contains("no pixel"), "{err}");
    check_nothing_written();
    // And the same run with a good mask writes both (so the checks above could fail).
    let mut args = vec!["compare", "ref.exr", "ref.exr"];
    args.extend(outputs);
    let (code, _, err) = rsm(&args, d);
    assert_eq!(code, 0, "{err}");
    assert!(d.join("r.json").is_file() && d.join("e.png").is_file());
}

#[test]
fn a_coverage_mask_from_an_exr_limits_the_comparison() {
    let dir = files();
    let d = dir.path();
    let r = ramp(16, 12, 0.5);
    let mut a = r.clone();
    let mut coverage = vec![1.0f32; 16 * 12];
    for i in 0..16 {
        a.set(i, 11, Vec3::splat(5.0));
        coverage[(11 * 16 + i) as usize] = 0.0;
    }
    exr::write_rgb(&d.join("a.exr"), &a, "").unwrap();
    exr::write_layers(
        &d.join("g.exr"),
        16,
        12,
        &[
            exr::Layer {
                name: "albedo",
                channels: exr::Channels::Rgb(&r.pixels),
            },
            exr::Layer {
                name: "coverage",
                channels: exr::Channels::Depth(&coverage),
            },
        ],
    )
    .unwrap();
    let (code, out, _) = rsm(&["compare", "a.exr", "ref.exr", "--max-abs", "0"], d);
    assert_eq!(code, 1, "{out}");
    let (code, out, err) = rsm(
        &[
            "compare",
            "a.exr",
            "ref.exr",
            "--max-abs",
            "0",
            "--mask",
            "g.exr",
        ],
        d,
    );
    assert_eq!(code, 0, "{out}{err}");
    assert!(out.contains("16 masked out"), "{out}");
    // A named channel that is missing lists those present.
    let (code, _, err) = rsm(
        &[
            "compare",
            "a.exr",
            "ref.exr",
            "--mask",
            "g.exr",
            "--mask-channel",
            "cov.Y",
        ],
        d,
    );
    assert_eq!(code, 2);
    assert!(err.contains("coverage.Z"), "{err}");
}

#[test]
fn pngs_compare_against_the_reference_tone_mapped_the_same_way() {
    let dir = files();
    let d = dir.path();
    let r = ramp(16, 12, 0.5);
    // An sRGB PNG at +1 stop, as `rsm render` writes its previews.
    png::write_preview(&d.join("srgb.png"), &r, 1.0).unwrap();
    let (code, out, err) = rsm(
        &[
            "compare",
            "srgb.png",
            "ref.exr",
            "--exposure",
            "1",
            "--max-abs",
            "0",
        ],
        d,
    );
    assert_eq!(code, 0, "{out}{err}");
    assert!(out.contains("display values"), "{out}");
    // A NaN or infinite EXR candidate fails against a PNG reference too (tone mapping
    // must not turn it into a valid code value), and where the reference is black.
    let mut bad = r.clone();
    bad.set(0, 0, Vec3::splat(f32::NAN));
    bad.set(3, 2, Vec3::new(f32::INFINITY, 0.0, 0.0));
    exr::write_rgb(&d.join("bad.exr"), &bad, "").unwrap();
    let (code, out, _) = rsm(
        &[
            "compare",
            "bad.exr",
            "srgb.png",
            "--exposure",
            "1",
            "--json",
        ],
        d,
    );
    assert_eq!(code, 1, "{out}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["candidate_nonfinite"]["count"], 2, "{out}");
    // Stating the wrong exposure fails.
    let (code, out, _) = rsm(
        &[
            "compare",
            "srgb.png",
            "ref.exr",
            "--exposure",
            "0",
            "--max-abs",
            "0.01",
        ],
        d,
    );
    assert_eq!(code, 1, "{out}");
    // A PNG made without the sRGB curve: round(255 clamp(L 2^e)).
    let disp = compare::to_display(&r, 1.0, compare::Transfer::Linear);
    let bytes: Vec<u8> = disp
        .pixels
        .iter()
        .flat_map(|p| p.to_array())
        .map(|v| (v * 255.0).round() as u8)
        .collect();
    image::save_buffer(d.join("lin.png"), &bytes, 16, 12, image::ColorType::Rgb8).unwrap();
    let (code, out, err) = rsm(
        &[
            "compare",
            "lin.png",
            "ref.exr",
            "--exposure",
            "1",
            "--transfer",
            "linear",
            "--max-abs",
            "0",
        ],
        d,
    );
    assert_eq!(code, 0, "{out}{err}");
    let (code, out, _) = rsm(
        &[
            "compare",
            "lin.png",
            "ref.exr",
            "--exposure",
            "1",
            "--max-abs",
            "0.01",
        ],
        d,
    );
    assert_eq!(code, 1, "{out}");
    // Two PNGs compare directly, in code values.
    let (code, out, err) = rsm(
        &[
            "compare",
            "srgb.png",
            "srgb.png",
            "--max-abs",
            "0",
            "--max-flip",
            "0",
        ],
        d,
    );
    assert_eq!(code, 0, "{out}{err}");
    let (code, out, _) = rsm(
        &["compare", "lin.png", "srgb.png", "--report-only", "--json"],
        d,
    );
    assert_eq!(code, 0);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["domain"], "display");
    assert!(v["max_abs_error"]["value"].as_f64().unwrap() > 0.01);
    // --layer makes no sense for a PNG.
    let (code, _, err) = rsm(&["compare", "srgb.png", "ref.exr", "--layer", "a"], d);
    assert_eq!(code, 2, "{err}");
    // The library: display domain for a loaded PNG.
    let loaded = compare::load_image(&d.join("srgb.png"), None).unwrap();
    assert_eq!(loaded.domain, Domain::Display);
}

#[test]
fn no_limit_applies_the_default_gate_and_says_so() {
    let dir = files();
    let d = dir.path();
    // A clearly wrong candidate: every pixel 1% too bright (relative error 1e-2, far over
    // the default gate's 1e-4 per pixel).
    let (code, out, err) = rsm(&["compare", "off.exr", "ref.exr"], d);
    assert_eq!(code, 1, "{out}{err}");
    assert!(out.contains("gate: default (docs/validation.md)"), "{out}");
    assert!(out.contains("FAIL"), "{out}");
    assert!(out.contains("fraction_over"), "{out}");
    // The JSON report records the gate and its checks.
    let (code, out, _) = rsm(&["compare", "off.exr", "ref.exr", "--json"], d);
    assert_eq!(code, 1, "{out}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["gate"]["kind"], "default", "{out}");
    assert!(
        v["gate"]["description"]
            .as_str()
            .unwrap()
            .contains("relative_mse <= 1e-8"),
        "{out}"
    );
    assert_eq!(v["passed"], false);
    assert_eq!(v["pixel_tolerance"]["rel"], 1e-4);
    // Identical images pass it.
    let (code, out, err) = rsm(&["compare", "same.exr", "ref.exr"], d);
    assert_eq!(code, 0, "{out}{err}");
    assert!(out.contains("gate: default"), "{out}");
    assert!(out.contains("PASS"), "{out}");
    // An explicit limit replaces the default gate entirely.
    let (code, out, _) = rsm(
        &[
            "compare",
            "off.exr",
            "ref.exr",
            "--max-rel-mse",
            "1",
            "--json",
        ],
        d,
    );
    assert_eq!(code, 0, "{out}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["gate"]["kind"], "explicit", "{out}");
    assert_eq!(v["checks"].as_array().unwrap().len(), 1, "{out}");
    // Two PNGs off by several code values fail the display-domain default gate.
    let r = ramp(16, 12, 0.5);
    png::write_preview(&d.join("a.png"), &r, 0.0).unwrap();
    png::write_preview(&d.join("b.png"), &r, 0.5).unwrap();
    let (code, out, _) = rsm(&["compare", "a.png", "b.png"], d);
    assert_eq!(code, 1, "{out}");
    assert!(out.contains("gate: default"), "{out}");
    let (code, out, _) = rsm(&["compare", "a.png", "a.png"], d);
    assert_eq!(code, 0, "{out}");
}

#[test]
fn report_only_gives_figures_without_a_verdict() {
    let dir = files();
    let d = dir.path();
    let (code, out, err) = rsm(&["compare", "off.exr", "ref.exr", "--report-only"], d);
    assert_eq!(code, 0, "{out}{err}");
    assert!(out.contains("relative MSE"), "{out}");
    assert!(out.contains("report only: no verdict"), "{out}");
    assert!(!out.contains("PASS") && !out.contains("FAIL"), "{out}");
    assert!(!out.contains("check "), "{out}");
    let (code, out, _) = rsm(
        &["compare", "off.exr", "ref.exr", "--report-only", "--json"],
        d,
    );
    assert_eq!(code, 0, "{out}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["gate"]["kind"], "report_only", "{out}");
    assert!(v["passed"].is_null(), "{out}");
    assert!(v["relative_mse"].as_f64().unwrap() > 0.0, "{out}");
    // With a limit it is refused, before anything is read.
    for limit in ["--tolerance", "--max-abs", "--max-fraction-over"] {
        let (code, out, err) = rsm(
            &[
                "compare",
                "off.exr",
                "ref.exr",
                "--report-only",
                limit,
                "0.1",
            ],
            d,
        );
        assert_eq!(code, 2, "{limit}: {out}{err}");
        assert!(err.contains("--report-only"), "{err}");
    }
    // Unusable input is still exit 2.
    let (code, _, err) = rsm(&["compare", "missing.exr", "ref.exr", "--report-only"], d);
    assert_eq!(code, 2, "{err}");
}

#[test]
fn a_hint_names_the_one_channel_that_is_off() {
    let b = ramp(16, 12, 0.5);
    let mut a = b.clone();
    for p in &mut a.pixels {
        p.y *= 0.9;
    }
    let r = compare::compare(&a, &b, &CompareOptions::default()).unwrap();
    assert!(
        r.verdict
            .hints
            .iter()
            .any(|h| h.contains("only the G channel")),
        "{:?}",
        r.verdict.hints
    );
    // A global scale names no channel.
    let mut s = b.clone();
    for p in &mut s.pixels {
        *p *= 0.9;
    }
    let r = compare::compare(&s, &b, &CompareOptions::default()).unwrap();
    assert!(
        !r.verdict.hints.iter().any(|h| h.contains("channel is off")),
        "{:?}",
        r.verdict.hints
    );
    // Error in G alone that leaves its mean unchanged (a spatial shift) names G too.
    let mut shifted = b.clone();
    for j in 0..b.height {
        for i in 0..b.width {
            let mut p = b.get(i, j);
            p.y = b.get(i, b.height - 1 - j).y;
            shifted.set(i, j, p);
        }
    }
    let r = compare::compare(
        &shifted,
        &b,
        &CompareOptions {
            thresholds: Thresholds {
                max_rel_mse: Some(0.0),
                ..Thresholds::default()
            },
            ..CompareOptions::default()
        },
    )
    .unwrap();
    assert!(!r.passed());
    assert!(
        r.verdict
            .hints
            .iter()
            .any(|h| h.contains("in the G channel")),
        "{:?}",
        r.verdict.hints
    );
    // Through the program, with the default gate.
    let dir = files();
    let d = dir.path();
    exr::write_rgb(&d.join("green.exr"), &a, "").unwrap();
    let (code, out, _) = rsm(&["compare", "green.exr", "ref.exr"], d);
    assert_eq!(code, 1, "{out}");
    assert!(out.contains("only the G channel is off"), "{out}");
}

/// The report's JSON (`rsm compare --json`) keeps its keys, in order, and their nesting:
/// the `Report` struct groups its fields, the JSON stays flat.
#[test]
fn the_json_report_keeps_its_flat_keys() {
    let b = ramp(8, 6, 1.0);
    let mut a = b.clone();
    a.set(3, 1, Vec3::new(f32::NAN, 0.0, 0.0));
    a.set(5, 4, Vec3::new(0.9, 0.1, 0.2));
    let options = CompareOptions {
        thresholds: Thresholds {
            max_abs: Some(0.1),
            ..Thresholds::default()
        },
        ..CompareOptions::default()
    };
    let r = compare::compare(&a, &b, &options).unwrap();
    let text = r.to_json();
    // The top-level keys: lines indented by exactly two spaces.
    let keys: Vec<&str> = text
        .lines()
        .filter(|l| l.starts_with("  \"") && !l.starts_with("   "))
        .map(|l| l.trim_start().split('"').nth(1).unwrap())
        .collect();
    let expected = [
        "width",
        "height",
        "domain",
        "compared_pixels",
        "masked_out",
        "candidate_nonfinite",
        "reference_nonfinite",
        "candidate_mean",
        "reference_mean",
        "mean_ratio",
        "mean_error",
        "mean_abs_error",
        "rmse",
        "relative_mse",
        "relative_mse_eps",
        "max_abs_error",
        "pixel_tolerance",
        "pixels_over",
        "fraction_over",
        "first_over",
        "max_tolerance_ratio",
        "flip",
        "checks",
        "failures",
        "hints",
        "passed",
        "gate",
    ];
    assert_eq!(keys, expected, "{text}");
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(v["candidate_nonfinite"]["first"][0][0], 3);
    assert_eq!(
        v["pixel_tolerance"]["abs"].as_f64(),
        Some(r.over.pixel_tolerance.abs)
    );
    assert_eq!(v["flip"]["exposure_source"], "auto");
    assert_eq!(v["checks"][0]["metric"], "max_abs_error");
    assert_eq!(v["gate"]["kind"], "explicit");
}
