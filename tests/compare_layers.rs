//! `rsm compare` on two RSM or G-buffer exports, layer by layer: identical exports pass, a
//! planted interior change fails and is counted as interior, a silhouette moved by part of
//! a texel is counted as silhouette and passes.

mod common;

use std::path::Path;

use glam::Vec3;
use rsm_reference::compare::layers::{self, BufferKind, LayerTolerances};
use rsm_reference::export;
use rsm_reference::image::exr;
use rsm_reference::progress::Progress;
use rsm_reference::scene::file;

fn cornell_export(dir: &Path) {
    let (mut scene, mut settings) = file::builtin_cornell().unwrap();
    scene.camera.width = 48;
    scene.camera.height = 36;
    settings.rsm.size = 32;
    settings.gather.samples = 16;
    export::export(&scene, &settings, dir, &Progress::none()).unwrap();
}

fn figures<'a>(r: &'a layers::LayersReport, layer: &str) -> &'a layers::LayerFigures {
    r.layers.iter().find(|l| l.layer == layer).unwrap()
}

#[test]
fn identical_exports_pass_with_nothing_differing() {
    let tmp = tempfile::tempdir().unwrap();
    cornell_export(tmp.path());
    for (file, kind, names) in [
        (
            "rsm.exr",
            BufferKind::Rsm,
            &["coverage", "position", "normal", "depth", "flux"][..],
        ),
        (
            "gbuffer.exr",
            BufferKind::GBuffer,
            &["coverage", "position", "normal", "depth", "albedo"][..],
        ),
    ] {
        let path = tmp.path().join(file);
        assert!(layers::is_buffer_export(&path).unwrap());
        let a = layers::read(&path).unwrap();
        assert_eq!(a.kind, kind);
        let r = layers::compare_layers(&a, &a, &LayerTolerances::default()).unwrap();
        assert!(r.passed, "{}", r.summary());
        let got: Vec<&str> = r.layers.iter().map(|l| l.layer).collect();
        assert_eq!(got, names);
        for l in &r.layers {
            assert_eq!(
                l.interior.differing + l.silhouette.differing,
                0,
                "{}",
                l.layer
            );
            assert_eq!(l.interior.max_difference, 0.0);
        }
        // Both classes are populated: the walls' edges and the boxes' outlines are
        // silhouettes, the walls' insides are interior.
        assert!(r.silhouette_texels > 0 && r.interior_texels > r.silhouette_texels);
        assert!(r.summary().ends_with("PASS"));
        let j: serde_json::Value = serde_json::from_str(&r.to_json()).unwrap();
        assert_eq!(j["passed"], true);
        assert_eq!(j["layers"][1]["layer"], "position");
    }
    assert!(!layers::is_buffer_export(&tmp.path().join("indirect.exr")).unwrap());
}

#[test]
fn a_planted_interior_change_fails_and_is_counted_as_interior() {
    let tmp = tempfile::tempdir().unwrap();
    cornell_export(tmp.path());
    let reference = layers::read(&tmp.path().join("rsm.exr")).unwrap();
    let tol = LayerTolerances::default();
    let s = layers::compare_layers(&reference, &reference, &tol)
        .unwrap()
        .silhouette;
    // The brightest interior texel.
    let k = (0..s.len())
        .filter(|&k| reference.covered[k] && !s[k])
        .max_by(|&a, &b| {
            let f = |k: usize| reference.radiometry[k].min_element();
            f(a).total_cmp(&f(b))
        })
        .unwrap();
    assert!(reference.radiometry[k].min_element() > 0.0);
    let w = reference.width;
    // Flux 1% too high at one interior texel.
    let mut c = reference.clone();
    c.radiometry[k] *= 1.01;
    let r = layers::compare_layers(&c, &reference, &tol).unwrap();
    assert!(!r.passed);
    let flux = figures(&r, "flux");
    assert_eq!((flux.interior.differing, flux.silhouette.differing), (1, 0));
    assert!(
        (flux.interior.max_difference / f64::from(reference.radiometry[k].max_element()) - 0.01)
            .abs()
            < 1e-6
    );
    assert_eq!(figures(&r, "position").interior.differing, 0);
    assert_eq!(r.first_interior[0].layer, "flux");
    assert_eq!(
        (r.first_interior[0].i, r.first_interior[0].j),
        (k as u32 % w, k as u32 / w)
    );
    assert!(r.summary().ends_with("FAIL"), "{}", r.summary());
    // Within the tolerance (0.05%): passes.
    let mut c = reference.clone();
    c.radiometry[k] *= 1.0005;
    assert!(layers::compare_layers(&c, &reference, &tol).unwrap().passed);
    // A normal turned by 2 degrees at the same texel.
    let mut c = reference.clone();
    let n = c.normal[k];
    let axis = n.any_orthonormal_vector();
    c.normal[k] = glam::Quat::from_axis_angle(axis, 2f32.to_radians()) * n;
    let r = layers::compare_layers(&c, &reference, &tol).unwrap();
    let normal = figures(&r, "normal");
    assert_eq!(normal.interior.differing, 1);
    assert!(
        (normal.interior.max_difference - 2.0).abs() < 1e-3,
        "{}",
        normal.interior.max_difference
    );
    assert!(!r.passed);
    // A texel that lost its surface (a hole of one texel in the candidate): counted under
    // coverage, interior (the silhouettes are the reference's).
    let mut c = reference.clone();
    c.covered[k] = false;
    c.normal[k] = Vec3::ZERO;
    let r = layers::compare_layers(&c, &reference, &tol).unwrap();
    assert_eq!(figures(&r, "coverage").interior.differing, 1);
    assert!(!r.passed);
    // Noisy normals everywhere in the candidate do not turn its texels into silhouettes.
    let mut c = reference.clone();
    for (m, n) in c.normal.iter_mut().enumerate() {
        if *n != Vec3::ZERO && m % 2 == 0 {
            *n = glam::Quat::from_axis_angle(n.any_orthonormal_vector(), 0.1) * *n;
        }
    }
    let r = layers::compare_layers(&c, &reference, &tol).unwrap();
    assert!(figures(&r, "normal").interior.differing > r.interior_texels / 4);
}

/// A synthetic RSM of an orthographic map looking down `-y` over a floor at `y = 0` with a
/// raised square (height 0.5) from `x0` to `x0 + 10` texels along `x` and rows 10..20 along
/// `z`, texel centres at `+0.5`; the top's flux twice the floor's.
fn raised_square(n: u32, x0: f32) -> Vec<(Vec3, Vec3, Vec3, f32)> {
    let mut out = Vec::new();
    for j in 0..n {
        for i in 0..n {
            let (x, z) = (i as f32 + 0.5, j as f32 + 0.5);
            let top = x > x0 && x < x0 + 10.0 && (10.0..20.0).contains(&z);
            let y = if top { 0.5 } else { 0.0 };
            let flux = if top {
                Vec3::new(0.2, 0.1, 0.1)
            } else {
                Vec3::splat(0.1)
            };
            out.push((Vec3::new(x * 0.1, y, z * 0.1), Vec3::Y, flux, 10.0 - y));
        }
    }
    out
}

fn write_rsm(path: &Path, n: u32, texels: &[(Vec3, Vec3, Vec3, f32)]) {
    let position: Vec<Vec3> = texels.iter().map(|t| t.0).collect();
    let normal: Vec<Vec3> = texels.iter().map(|t| t.1).collect();
    let flux: Vec<Vec3> = texels.iter().map(|t| t.2).collect();
    let depth: Vec<f32> = texels.iter().map(|t| t.3).collect();
    exr::write_layers(
        path,
        n,
        n,
        &[
            exr::Layer::xyz("position", &position),
            exr::Layer::xyz("normal", &normal),
            exr::Layer::rgb("flux", &flux),
            exr::Layer::depth("depth", &depth),
        ],
    )
    .unwrap();
}

#[test]
fn a_silhouette_moved_by_part_of_a_texel_is_silhouette_and_passes() {
    let tmp = tempfile::tempdir().unwrap();
    let n = 32;
    // The square moved by 0.6 texel: its left column (centres at 10.5) is floor now, the
    // column past its right edge (20.5) is top.
    write_rsm(&tmp.path().join("ref.exr"), n, &raised_square(n, 10.0));
    write_rsm(&tmp.path().join("cand.exr"), n, &raised_square(n, 10.6));
    let a = layers::read(&tmp.path().join("cand.exr")).unwrap();
    let b = layers::read(&tmp.path().join("ref.exr")).unwrap();
    let r = layers::compare_layers(&a, &b, &LayerTolerances::default()).unwrap();
    assert!(r.passed, "{}", r.summary());
    for layer in ["position", "depth", "flux"] {
        let f = figures(&r, layer);
        assert_eq!(f.interior.differing, 0, "{layer}");
        assert_eq!(
            f.silhouette.differing, 20,
            "{layer}: two columns of 10 rows"
        );
    }
    assert!(
        r.first_silhouette
            .iter()
            .all(|d| d.silhouette && (d.i == 10 || d.i == 20))
    );
    // The same move with a planted flux error inside the square's top fails on it alone.
    let mut c = a.clone();
    let k = (15 * n + 15) as usize;
    c.radiometry[k] *= 0.5;
    let r = layers::compare_layers(&c, &b, &LayerTolerances::default()).unwrap();
    assert!(!r.passed);
    assert_eq!(figures(&r, "flux").interior.differing, 1);
    assert_eq!(figures(&r, "flux").silhouette.differing, 20);
    assert_eq!((r.first_interior[0].i, r.first_interior[0].j), (15, 15));
}

#[test]
fn buffers_of_another_kind_or_size_are_refused() {
    let tmp = tempfile::tempdir().unwrap();
    cornell_export(tmp.path());
    let rsm = layers::read(&tmp.path().join("rsm.exr")).unwrap();
    let g = layers::read(&tmp.path().join("gbuffer.exr")).unwrap();
    let e = layers::compare_layers(&rsm, &g, &LayerTolerances::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("RSM") && e.contains("G-buffer"), "{e}");
    write_rsm(&tmp.path().join("small.exr"), 8, &raised_square(8, 2.0));
    let small = layers::read(&tmp.path().join("small.exr")).unwrap();
    let e = layers::compare_layers(&small, &rsm, &LayerTolerances::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("8x8") && e.contains("32x32"), "{e}");
    let e = layers::read(&tmp.path().join("indirect.exr"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("indirect.exr") && e.contains("channels present"),
        "{e}"
    );
}

#[test]
fn the_command_line_compares_buffer_exports_layer_by_layer() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    cornell_export(&d.join("a"));
    cornell_export(&d.join("b"));
    let (code, out, err) = common::rsm(&["compare", "a/rsm.exr", "b/rsm.exr"], d);
    assert_eq!(code, 0, "{err}");
    assert!(
        out.contains("layer by layer") && out.contains("flux") && out.ends_with("PASS\n"),
        "{out}"
    );
    let (code, out, _) = common::rsm(&["compare", "a/gbuffer.exr", "b/gbuffer.exr", "--json"], d);
    assert_eq!(code, 0);
    let j: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(
        (j["mode"].as_str(), j["kind"].as_str()),
        (Some("layers"), Some("g-buffer"))
    );
    // A planted flux change inside a wall: FAIL, exit 1, counted as interior.
    let mut c = layers::read(&d.join("a/rsm.exr")).unwrap();
    let s = layers::compare_layers(&c, &c, &LayerTolerances::default())
        .unwrap()
        .silhouette;
    let k = (0..s.len())
        .filter(|&k| c.covered[k] && !s[k])
        .max_by(|&x, &y| c.radiometry[x].x.total_cmp(&c.radiometry[y].x))
        .unwrap();
    c.radiometry[k] *= 1.1;
    let depth = c.depth.clone().unwrap();
    exr::write_layers(
        &d.join("c.exr"),
        c.width,
        c.height,
        &[
            exr::Layer::xyz("position", &c.position),
            exr::Layer::xyz("normal", &c.normal),
            exr::Layer::rgb("flux", &c.radiometry),
            exr::Layer::depth("depth", &depth),
        ],
    )
    .unwrap();
    let (code, out, _) = common::rsm(&["compare", "c.exr", "b/rsm.exr"], d);
    assert_eq!(code, 1, "{out}");
    assert!(out.contains("interior flux differs"), "{out}");
    let (code, out, _) = common::rsm(&["compare", "c.exr", "b/rsm.exr", "--report-only"], d);
    assert_eq!(code, 0);
    assert!(out.contains("no verdict"), "{out}");
    // Image options do not apply; another kind is exit 2.
    let (code, _, err) = common::rsm(&["compare", "c.exr", "b/rsm.exr", "--max-abs", "1"], d);
    assert_eq!(code, 2);
    assert!(err.contains("layer by layer"), "{err}");
    let (code, _, err) = common::rsm(&["compare", "a/gbuffer.exr", "b/rsm.exr"], d);
    assert_eq!(code, 2);
    assert!(err.contains("G-buffer"), "{err}");
    // With --layer, one RGB layer is compared as an image, as before.
    let (code, out, err) = common::rsm(&["compare", "c.exr", "b/rsm.exr", "--layer", "flux"], d);
    assert!(
        code == 1 && out.contains("over tolerance"),
        "{code} {out} {err}"
    );
}

/// A floor (side 2 m) with a box of side 0.4 m and height 0.3 m whose corner is at
/// `(x0, -0.2)`, lit straight down by a directional light over a fixed 2 m region: the
/// scene's bounds, and so the map's frame, do not depend on `x0`.
fn box_on_floor(x0: f32) -> rsm_reference::scene::Scene {
    use rsm_reference::scene::{DirectionalLight, MapRegion};
    let mut t: Vec<rsm_reference::scene::Triangle> = common::floor(0.0, 1.0, 0).to_vec();
    let (x1, z0, z1, h) = (x0 + 0.4, -0.2, 0.2, 0.3);
    let p = |x: f32, y: f32, z: f32| Vec3::new(x, y, z);
    for q in [
        common::quad(p(x0, h, z1), p(x1, h, z1), p(x1, h, z0), p(x0, h, z0), 1),
        common::quad(
            p(x0, 0.0, z1),
            p(x1, 0.0, z1),
            p(x1, h, z1),
            p(x0, h, z1),
            1,
        ),
        common::quad(
            p(x1, 0.0, z0),
            p(x0, 0.0, z0),
            p(x0, h, z0),
            p(x1, h, z0),
            1,
        ),
        common::quad(
            p(x1, 0.0, z1),
            p(x1, 0.0, z0),
            p(x1, h, z0),
            p(x1, h, z1),
            1,
        ),
        common::quad(
            p(x0, 0.0, z0),
            p(x0, 0.0, z1),
            p(x0, h, z1),
            p(x0, h, z0),
            1,
        ),
    ] {
        t.extend(q);
    }
    let light = rsm_reference::scene::Light::Directional(DirectionalLight {
        direction: Vec3::new(0.0, -1.0, 0.0),
        irradiance: Vec3::splat(2.0),
        region: Some(MapRegion {
            center: Vec3::ZERO,
            size: 2.0,
        }),
    });
    let camera = common::camera(Vec3::new(0.0, 2.0, 2.0), Vec3::ZERO, 16, 12);
    common::scene(
        t,
        vec![common::grey(0.5), common::grey(0.8)],
        camera,
        vec![light],
    )
}

#[test]
fn geometry_moved_by_half_a_texel_differs_only_on_silhouettes() {
    let n = 64;
    let texel = 2.0 / n as f32;
    let tmp = tempfile::tempdir().unwrap();
    let read = |x0: f32, name: &str| {
        let scene = box_on_floor(x0);
        let rsm = rsm_reference::rsm::Rsm::render(&scene, &scene.lights[0], n);
        let path = tmp.path().join(name);
        rsm_reference::render::output::write_rsm(&path, &rsm).unwrap();
        layers::read(&path).unwrap()
    };
    let reference = read(-0.21, "ref.exr");
    let moved = read(-0.21 + 0.5 * texel, "moved.exr");
    let r = layers::compare_layers(&moved, &reference, &LayerTolerances::default()).unwrap();
    println!("{}", r.summary());
    assert!(r.passed, "{}", r.summary());
    // Some texels did change, all of them on the box's outline.
    let position = figures(&r, "position");
    assert!(position.silhouette.differing > 0, "{}", r.summary());
    assert_eq!(position.interior.differing, 0);
    assert!(r.first_silhouette.iter().all(|d| d.silhouette));
    // Moved by two texels instead, the box's new edge columns lie inside the reference's
    // floor and top: interior texels differ and the comparison fails.
    let far = read(-0.21 + 2.0 * texel, "far.exr");
    let r = layers::compare_layers(&far, &reference, &LayerTolerances::default()).unwrap();
    assert!(!r.passed);
    assert!(figures(&r, "position").interior.differing > 0);
}

#[test]
fn a_cube_maps_faces_are_compared_apart() {
    // A point light in an open box: its RSM is N x 6N, six faces stacked; a texel's
    // neighbourhood stays inside its face, so the rows where two faces meet in the file
    // are not silhouettes for that reason alone.
    let (t, m) = common::open_box(1.0, 0.6);
    let cam = common::camera(Vec3::new(0.0, 0.5, 0.45), Vec3::new(0.0, 0.1, -0.5), 16, 12);
    let light = rsm_reference::scene::Light::Point(rsm_reference::scene::PointLight {
        position: Vec3::new(0.05, 0.3, 0.0),
        intensity: Vec3::ONE,
    });
    let scene = common::scene(t, m, cam, vec![light]);
    let n = 16;
    let rsm = rsm_reference::rsm::Rsm::render(&scene, &scene.lights[0], n);
    let tmp = tempfile::tempdir().unwrap();
    let path = tmp.path().join("cube.exr");
    rsm_reference::render::output::write_rsm(&path, &rsm).unwrap();
    let b = layers::read(&path).unwrap();
    assert_eq!((b.width, b.height, b.face_rows), (n, 6 * n, n));
    let r = layers::compare_layers(&b, &b, &LayerTolerances::default()).unwrap();
    assert!(r.passed);
    // The same texels with the faces' boundaries ignored (one 16 x 96 image) have more
    // silhouettes: the faces' seams.
    let mut flat = b.clone();
    flat.face_rows = flat.height;
    let seams = layers::compare_layers(&flat, &flat, &LayerTolerances::default()).unwrap();
    assert!(seams.silhouette_texels > r.silhouette_texels);
    // A planted flux change in the middle of face 3 (-Y, the floor below the light).
    let k = ((3 * n + n / 2) * n + n / 2) as usize;
    assert!(b.covered[k] && !r.silhouette[k]);
    let mut c = b.clone();
    c.radiometry[k] *= 1.01;
    let r = layers::compare_layers(&c, &b, &LayerTolerances::default()).unwrap();
    assert!(!r.passed);
    assert_eq!(figures(&r, "flux").interior.differing, 1);
    assert_eq!(r.first_interior[0].j, 3 * n + n / 2);
}
