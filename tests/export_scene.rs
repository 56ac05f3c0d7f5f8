//! `rsm export-scene`: the files written for Mitsuba 3 and pbrt-v4 hold the scene exactly
//! (every vertex, normal and texture coordinate reads back as the same `f32`, the lights'
//! parameters in the renderers' units), and what cannot be translated is refused before
//! anything is written.

mod common;

use std::path::Path;

use glam::{Vec2, Vec3};
use rsm_reference::interop::{self, ExportOptions, Format};
use rsm_reference::scene::file::load_scene;
use rsm_reference::scene::{Light, SpotFalloff};

fn repo(path: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(path)
}

/// The `v`, `vt` and `vn` lines of an OBJ file, parsed.
fn obj(path: &Path) -> (Vec<Vec3>, Vec<Vec2>, Vec<Vec3>, usize) {
    let text = std::fs::read_to_string(path).unwrap();
    let (mut v, mut vt, mut vn, mut f) = (Vec::new(), Vec::new(), Vec::new(), 0);
    for line in text.lines() {
        let w: Vec<&str> = line.split_whitespace().collect();
        let num = |k: usize| w[k].parse::<f32>().unwrap();
        match w.first() {
            Some(&"v") => v.push(Vec3::new(num(1), num(2), num(3))),
            Some(&"vt") => vt.push(Vec2::new(num(1), num(2))),
            Some(&"vn") => vn.push(Vec3::new(num(1), num(2), num(3))),
            Some(&"f") => f += 1,
            _ => {}
        }
    }
    (v, vt, vn, f)
}

/// The Cornell box for Mitsuba: one OBJ per material whose vertices are the scene's
/// triangles bit for bit, flat shading left to Mitsuba's face normals, the spot light in
/// degrees and W/sr, the camera's vertical field of view on the y axis.
#[test]
fn the_cornell_box_for_mitsuba_is_the_same_scene() {
    let (scene, _) = load_scene(&repo("scenes/cornell/scene.toml")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let files = interop::export_scene(
        &scene,
        Format::Mitsuba,
        &ExportOptions::default(),
        dir.path(),
    )
    .unwrap();
    assert_eq!(files.scenes, vec![dir.path().join("scene.xml")]);
    assert_eq!(files.meshes.len(), scene.materials.len());
    for (m, path) in files.meshes.iter().enumerate() {
        let (v, vt, vn, faces) = obj(path);
        let tris: Vec<_> = scene
            .triangles
            .iter()
            .filter(|t| t.material as usize == m)
            .collect();
        assert_eq!(faces, tris.len());
        assert!(vt.is_empty() && vn.is_empty(), "flat and untextured");
        let expected: Vec<Vec3> = tris.iter().flat_map(|t| t.positions).collect();
        assert_eq!(v, expected, "material {m}: positions bit for bit");
    }
    let xml = std::fs::read_to_string(&files.scenes[0]).unwrap();
    let Light::Spot(spot) = &scene.lights[0] else {
        panic!("the Cornell box has a spot light")
    };
    assert_eq!(spot.falloff, SpotFalloff::LinearAngle);
    for needle in [
        r#"<string name="fov_axis" value="y"/>"#.to_string(),
        format!(
            r#"<float name="fov" value="{}"/>"#,
            scene.camera.fov_y_degrees
        ),
        r#"<rfilter type="box"/>"#.to_string(),
        r#"<bsdf type="twosided">"#.to_string(),
        r#"<emitter type="spot">"#.to_string(),
        format!(
            r#"<float name="cutoff_angle" value="{}"/>"#,
            f64::from(spot.cutoff_angle).to_degrees()
        ),
        format!(
            r#"<float name="beam_width" value="{}"/>"#,
            f64::from(spot.beam_angle).to_degrees()
        ),
        r#"<rgb name="intensity" value="1.2, 1.2, 1.2"/>"#.to_string(),
        r#"<integer name="max_depth" value="$max_depth"/>"#.to_string(),
        r#"<boolean name="face_normals" value="true"/>"#.to_string(),
    ] {
        assert!(xml.contains(&needle), "scene.xml lacks {needle}");
    }
    // The angles are the scene's 55 and 70 degrees (to the f32 they were stored in).
    assert!((f64::from(spot.cutoff_angle).to_degrees() - 70.0).abs() < 1e-5);
}

/// A PLY file's header and binary body, read back.
fn ply(path: &Path) -> (String, Vec<u8>) {
    let bytes = std::fs::read(path).unwrap();
    let end = bytes
        .windows(11)
        .position(|w| w == b"end_header\n")
        .unwrap()
        + 11;
    let header = String::from_utf8(bytes[..end].to_vec()).unwrap();
    (header, bytes[end..].to_vec())
}

/// The textured scene for pbrt-v4 (its spot light made pbrt's falloff): PLY meshes whose
/// vertices, normals and texture coordinates are the scene's bit for bit, a PFM texture of
/// `Kd` times the texels with its rows from the bottom, the spot's `coneangle` the cutoff
/// and `conedelta` the cutoff minus the beam angle, two files (`maxdepth` 2 and 1).
#[test]
fn the_textured_scene_for_pbrt_is_the_same_scene() {
    let (mut scene, _) = load_scene(&repo("scenes/textured/scene.toml")).unwrap();
    for light in &mut scene.lights {
        if let Light::Spot(s) = light {
            s.falloff = SpotFalloff::SmoothstepCos;
        }
    }
    let dir = tempfile::tempdir().unwrap();
    let files =
        interop::export_scene(&scene, Format::Pbrt, &ExportOptions::default(), dir.path()).unwrap();
    assert_eq!(
        files.scenes,
        vec![
            dir.path().join("scene.pbrt"),
            dir.path().join("direct.pbrt")
        ]
    );
    let meshes = interop::material_meshes(&scene);
    assert_eq!(files.meshes.len(), meshes.len());
    assert!(!files.textures.is_empty(), "the scene has a texture");
    for (m, path) in meshes.iter().zip(&files.meshes) {
        let (header, body) = ply(path);
        let n = m.triangles.len();
        assert!(
            header.contains(&format!("element vertex {}\n", 3 * n)),
            "{header}"
        );
        assert!(header.contains(&format!("element face {n}\n")), "{header}");
        let textured = !m.texcoords.is_empty();
        assert_eq!(header.contains("property float u\n"), textured);
        assert_eq!(header.contains("property float nx\n"), m.normals);
        let per_vertex = 3 + if m.normals { 3 } else { 0 } + if textured { 2 } else { 0 };
        let floats: Vec<f32> = body[..3 * n * per_vertex * 4]
            .chunks(4)
            .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .collect();
        let mut expected = Vec::new();
        for (k, t) in m.triangles.iter().enumerate() {
            for c in 0..3 {
                expected.extend(t.positions[c].to_array());
                if m.normals {
                    expected.extend(t.normals[c].to_array());
                }
                if textured {
                    expected.extend(m.texcoords[k][c].to_array());
                }
            }
        }
        assert_eq!(floats, expected, "material {}", m.material);
        assert_eq!(body.len(), 3 * n * per_vertex * 4 + n * 13);
    }
    // The texture: Kd times the texels, bottom row first.
    let m = meshes.iter().find(|m| !m.texcoords.is_empty()).unwrap();
    let texture = interop::texture_of(&scene, m.material).unwrap();
    let kd = scene.materials[m.material].albedo;
    let pfm = std::fs::read(dir.path().join(interop::texture_file(m.material))).unwrap();
    let (w, h) = (texture.width() as usize, texture.height() as usize);
    let head = format!("PF\n{w} {h}\n-1.0\n");
    assert!(pfm.starts_with(head.as_bytes()));
    let px = |k: usize| {
        let b = &pfm[head.len() + 12 * k..];
        Vec3::new(
            f32::from_le_bytes([b[0], b[1], b[2], b[3]]),
            f32::from_le_bytes([b[4], b[5], b[6], b[7]]),
            f32::from_le_bytes([b[8], b[9], b[10], b[11]]),
        )
    };
    // File pixel 0 is the image's bottom-left texel; the last is its top-right.
    assert_eq!(px(0), texture.texels()[(h - 1) * w] * kd);
    assert_eq!(px(w * h - 1), texture.texels()[w - 1] * kd);

    let pbrt = std::fs::read_to_string(&files.scenes[0]).unwrap();
    let direct = std::fs::read_to_string(&files.scenes[1]).unwrap();
    assert!(pbrt.contains(r#""integer maxdepth" [ 2 ]"#));
    assert!(direct.contains(r#""integer maxdepth" [ 1 ]"#));
    assert!(pbrt.contains("Scale -1 1 1"));
    assert!(pbrt.contains(r#"PixelFilter "box""#));
    for light in &scene.lights {
        if let Light::Spot(s) = light {
            let (c, b) = (
                f64::from(s.cutoff_angle).to_degrees(),
                f64::from(s.beam_angle).to_degrees(),
            );
            assert!(pbrt.contains(&format!(
                r#""float coneangle" [ {c} ] "float conedelta" [ {} ]"#,
                c - b
            )));
        }
    }
}

/// A spot light with a falloff the renderer does not have is refused, naming the light's
/// key and the falloff to use, before anything is written; the program exits with 2.
#[test]
fn an_untranslatable_falloff_is_refused_before_writing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let scene = repo("scenes/cornell/scene.toml");
    let (code, _, stderr) = common::rsm(
        &[
            "export-scene",
            scene.to_str().unwrap(),
            "--format",
            "pbrt",
            "--out",
            out.to_str().unwrap(),
        ],
        dir.path(),
    );
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("light[0].falloff"), "{stderr}");
    assert!(stderr.contains("smoothstep-cos"), "{stderr}");
    assert!(!out.join("scene.pbrt").exists() && !out.join("meshes").exists());
    let (code, _, stderr) = common::rsm(
        &[
            "export-scene",
            "--format",
            "blender",
            "--out",
            out.to_str().unwrap(),
        ],
        dir.path(),
    );
    assert_eq!(code, 2, "{stderr}");
    assert!(
        stderr.contains("--format") && stderr.contains("mitsuba or pbrt"),
        "{stderr}"
    );
    let (code, stdout, stderr) = common::rsm(
        &[
            "export-scene",
            "--format",
            "mitsuba",
            "--out",
            out.to_str().unwrap(),
            "--json",
        ],
        dir.path(),
    );
    assert_eq!(code, 0, "{stderr}");
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(v["format"], "mitsuba");
    assert!(out.join("scene.xml").exists());
}
