//! glTF 2.0 scenes (`scene::gltf`): the shipped glTF Cornell box against the OBJ one, the
//! photometric units, node transforms, textures, warnings, and bad files refused with a
//! message naming the file and the glTF object.

use std::path::{Path, PathBuf};
use std::process::Command;

use base64::Engine as _;
use glam::{Mat4, Quat, Vec2, Vec3};
use rsm_reference::scene::file::{self, LoadedScene};
use rsm_reference::scene::gltf::{self, DEFAULT_GLTF_MATERIAL};
use rsm_reference::scene::{Light, Scene, SpotFalloff};
use serde_json::{Value, json};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Little-endian bytes of floats.
fn f32_bytes(values: &[f32]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

fn data_uri(bytes: &[u8]) -> String {
    format!(
        "data:application/octet-stream;base64,{}",
        base64::engine::general_purpose::STANDARD.encode(bytes)
    )
}

/// A glTF document: one mesh of `positions` (drawn three by three) on node 0, a camera on
/// node 1 at z = 3 looking down -z, a point light of 683 cd on node 2 at (0, 0, 2). The
/// buffer is a data URI.
fn document(positions: &[[f32; 3]]) -> Value {
    let flat: Vec<f32> = positions.iter().flatten().copied().collect();
    let bytes = f32_bytes(&flat);
    let bound = |f: fn(f32, f32) -> f32| {
        (0..3)
            .map(|k| positions.iter().map(|p| p[k]).fold(positions[0][k], f))
            .collect::<Vec<f32>>()
    };
    json!({
        "asset": {"version": "2.0"},
        "extensionsUsed": ["KHR_lights_punctual"],
        "scene": 0,
        "scenes": [{"nodes": [0, 1, 2]}],
        "nodes": [
            {"name": "thing", "mesh": 0},
            {"name": "eye", "camera": 0, "translation": [0.0, 0.0, 3.0]},
            {"name": "lamp", "translation": [0.0, 0.0, 2.0],
             "extensions": {"KHR_lights_punctual": {"light": 0}}}
        ],
        "meshes": [{"name": "tri", "primitives": [{"attributes": {"POSITION": 0}, "material": 0}]}],
        "materials": [{"name": "grey", "pbrMetallicRoughness":
            {"baseColorFactor": [0.5, 0.25, 0.125, 1.0], "metallicFactor": 0.0}}],
        "cameras": [{"type": "perspective", "perspective": {"yfov": 0.8, "aspectRatio": 2.0, "znear": 0.01}}],
        "extensions": {"KHR_lights_punctual": {"lights": [
            {"name": "bulb", "type": "point", "color": [1.0, 0.5, 0.25], "intensity": 683.0}
        ]}},
        "buffers": [{"uri": data_uri(&bytes), "byteLength": bytes.len()}],
        "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": bytes.len()}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": positions.len(),
                       "type": "VEC3", "min": bound(f32::min), "max": bound(f32::max)}],
    })
}

/// One triangle in the plane z = 0, facing +z.
const TRIANGLE: [[f32; 3]; 3] = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];

/// Writes `doc` as `name` into a new temporary directory.
fn write(name: &str, doc: &Value) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().expect("temporary directory");
    let path = dir.path().join(name);
    std::fs::write(&path, serde_json::to_vec_pretty(doc).expect("json")).expect("write");
    (dir, path)
}

fn load(doc: &Value) -> rsm_reference::Result<LoadedScene> {
    let (_dir, path) = write("scene.gltf", doc);
    file::load_scene_full(&path)
}

fn loaded(doc: &Value) -> LoadedScene {
    load(doc).unwrap_or_else(|e| panic!("{e}"))
}

/// The error of loading `doc`, which must fail.
fn error(doc: &Value) -> String {
    match load(doc) {
        Ok(_) => panic!("loaded: {doc}"),
        Err(e) => e.to_string(),
    }
}

fn assert_mentions(message: &str, fragments: &[&str]) {
    for f in fragments {
        assert!(message.contains(f), "`{message}` lacks `{f}`");
    }
}

#[test]
fn the_gltf_cornell_box_holds_the_obj_cornell_box_bit_for_bit() {
    let gltf = file::load_scene_full(&root().join("scenes/gltf-cornell/cornell.gltf"))
        .unwrap_or_else(|e| panic!("{e}"));
    let (obj, _) = file::load_scene(&root().join("scenes/cornell/scene.toml"))
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(gltf.scene.triangles, obj.triangles);
    assert_eq!(gltf.scene.materials, obj.materials);
    assert_eq!(gltf.scene.textures, obj.textures);
    assert_eq!(gltf.scene.skipped_triangles, obj.skipped_triangles);
    assert!(gltf.warnings.is_empty(), "{:?}", gltf.warnings);
    // With the OBJ scene's camera and light, the scene is the OBJ scene, bit for bit: every
    // stage renders it identically.
    let same = Scene {
        camera: obj.camera.clone(),
        lights: obj.lights.clone(),
        source: obj.source.clone(),
        ..gltf.scene.clone()
    };
    assert_eq!(same.digest(), obj.digest());

    // The camera: the node's translation exactly, looking down +z (a half turn about y).
    let c = &gltf.scene.camera;
    assert_eq!(c.eye, Vec3::new(0.278, 0.273, -0.8));
    assert!((c.forward() - Vec3::Z).length() < 1e-6, "{:?}", c.forward());
    assert!((c.up - Vec3::Y).length() < 1e-6);
    assert!((c.fov_y_degrees - 39.3).abs() < 1e-4);
    assert_eq!((c.width, c.height), (640, 480));

    // The light: 819.6 cd (1.2 W/sr x 683 lm/W), the cones of the TOML scene, glTF falloff.
    let text =
        std::fs::read_to_string(root().join("scenes/gltf-cornell/cornell.gltf")).expect("read");
    let doc: Value = serde_json::from_str(&text).expect("json");
    let candela = doc["extensions"]["KHR_lights_punctual"]["lights"][0]["intensity"]
        .as_f64()
        .expect("intensity") as f32;
    let (Light::Spot(g), Light::Spot(o)) = (&gltf.scene.lights[0], &obj.lights[0]) else {
        panic!("not spots");
    };
    assert_eq!(g.intensity, Vec3::splat(candela / 683.0));
    assert!((g.intensity - o.intensity).abs().max_element() < 1e-6);
    assert_eq!(g.position, o.position);
    assert!((g.direction - o.direction).length() < 1e-6);
    assert!((g.beam_angle - o.beam_angle).abs() < 1e-6);
    assert!((g.cutoff_angle - o.cutoff_angle).abs() < 1e-6);
    assert_eq!(g.falloff, SpotFalloff::Gltf);

    // The scene file beside it names the glTF file as a mesh: the same geometry and light.
    let (wrapped, _) = file::load_scene(&root().join("scenes/gltf-cornell/scene.toml"))
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(wrapped.triangles, obj.triangles);
    assert_eq!(wrapped.lights, gltf.scene.lights);
}

#[test]
fn candela_and_lux_become_watts_through_the_luminous_efficacy() {
    // Point: 683 cd x colour (1, 0.5, 0.25) = (1, 0.5, 0.25) W/sr exactly.
    let s = loaded(&document(&TRIANGLE));
    assert_eq!(
        s.scene.lights,
        vec![Light::Point(rsm_reference::scene::PointLight {
            position: Vec3::new(0.0, 0.0, 2.0),
            intensity: Vec3::new(1.0, 0.5, 0.25),
        })]
    );

    // Spot: cd / 683 W/sr; the cones are the beam and cutoff angles.
    let mut doc = document(&TRIANGLE);
    doc["extensions"]["KHR_lights_punctual"]["lights"][0] = json!({"type": "spot",
        "intensity": 100.0, "spot": {"innerConeAngle": 0.25, "outerConeAngle": 0.5}});
    let s = loaded(&doc);
    let Light::Spot(spot) = &s.scene.lights[0] else {
        panic!("not a spot")
    };
    assert_eq!(spot.intensity, Vec3::splat(100.0f32 / 683.0));
    assert_eq!((spot.beam_angle, spot.cutoff_angle), (0.25, 0.5));
    assert_eq!(spot.direction, Vec3::NEG_Z);
    assert_eq!(spot.falloff, SpotFalloff::Gltf);

    // Directional: lux / 683 W/m^2, travelling along the node's -z.
    doc["extensions"]["KHR_lights_punctual"]["lights"][0] =
        json!({"type": "directional", "intensity": 1000.0});
    let s = loaded(&doc);
    let Light::Directional(d) = &s.scene.lights[0] else {
        panic!("not directional")
    };
    assert_eq!(d.irradiance, Vec3::splat(1000.0f32 / 683.0));
    assert_eq!(d.direction, Vec3::NEG_Z);

    // A scene file naming the glTF file sets another efficacy.
    let dir = tempfile::tempdir().expect("temporary directory");
    std::fs::write(
        dir.path().join("m.gltf"),
        serde_json::to_vec(&document(&TRIANGLE)).expect("json"),
    )
    .expect("write");
    let toml = "[camera]\neye = [0, 0, 3]\ntarget = [0, 0, 0]\n\n[[mesh]]\nfile = \"m.gltf\"\n\n\
                [gltf]\nluminous_efficacy = 500\n";
    std::fs::write(dir.path().join("scene.toml"), toml).expect("write");
    let s = file::load_scene_full(&dir.path().join("scene.toml")).unwrap_or_else(|e| panic!("{e}"));
    let Light::Point(p) = &s.scene.lights[0] else {
        panic!("not a point light")
    };
    assert_eq!(p.intensity, Vec3::new(683.0, 341.5, 170.75) / 500.0);
    assert_eq!(s.settings.gltf.luminous_efficacy, 500.0);
    assert!(
        s.warnings.iter().any(|w| w.contains("camera is ignored")),
        "{:?}",
        s.warnings
    );

    // `lights = false` keeps the glTF file's lights out: the scene file's are the scene's.
    let toml = "[camera]\neye = [0, 0, 3]\ntarget = [0, 0, 0]\n\n[[mesh]]\nfile = \"m.gltf\"\n\
                lights = false\n\n[[light]]\ntype = \"point\"\nposition = [0, 0, 1]\n\
                intensity = [1, 1, 1]\n";
    std::fs::write(dir.path().join("scene.toml"), toml).expect("write");
    let s = file::load_scene_full(&dir.path().join("scene.toml")).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(s.scene.lights.len(), 1);
    assert_eq!(s.scene.lights[0].position(), Some(Vec3::new(0.0, 0.0, 1.0)));
}

#[test]
fn node_transforms_place_vertices_normals_cameras_and_lights() {
    // Parent: translation (1, 2, 3), scale (2, 1, 1); child: a quarter turn about z.
    let mut doc = document(&TRIANGLE);
    let quarter = Quat::from_rotation_z(std::f32::consts::FRAC_PI_2);
    doc["scenes"][0]["nodes"] = json!([3, 1, 2]);
    doc["nodes"][0]["rotation"] = json!(quarter.to_array());
    doc["nodes"].as_array_mut().expect("nodes").push(
        json!({"name": "parent", "children": [0], "translation": [1.0, 2.0, 3.0],
                     "scale": [2.0, 1.0, 1.0]}),
    );
    // Slanted normals, to see the inverse transpose.
    let normals = f32_bytes(&[1.0, 0.0, 1.0, 1.0, 0.0, 1.0, 1.0, 0.0, 1.0]);
    doc["buffers"]
        .as_array_mut()
        .expect("buffers")
        .push(json!({"uri": data_uri(&normals), "byteLength": normals.len()}));
    doc["bufferViews"]
        .as_array_mut()
        .expect("views")
        .push(json!({"buffer": 1, "byteLength": normals.len()}));
    doc["accessors"]
        .as_array_mut()
        .expect("accessors")
        .push(json!({"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC3"}));
    doc["meshes"][0]["primitives"][0]["attributes"]["NORMAL"] = json!(1);
    // The light under the parent too, the camera turned a quarter about y.
    doc["nodes"][3]["children"] = json!([0, 2]);
    doc["scenes"][0]["nodes"] = json!([3, 1]);
    doc["nodes"][1]["rotation"] =
        json!(Quat::from_rotation_y(std::f32::consts::FRAC_PI_2).to_array());
    let s = loaded(&doc);

    let world = Mat4::from_scale_rotation_translation(
        Vec3::new(2.0, 1.0, 1.0),
        Quat::IDENTITY,
        Vec3::new(1.0, 2.0, 3.0),
    ) * Mat4::from_quat(quarter);
    let t = &s.scene.triangles[0];
    for (p, q) in t.positions.iter().zip(TRIANGLE) {
        let expected = world.transform_point3(Vec3::from_array(q));
        assert!((*p - expected).length() < 1e-6, "{p} vs {expected}");
    }
    // (0,0,0) -> (1,2,3); (1,0,0) -> rotated (0,1,0) -> (1,3,3); (0,1,0) -> (-1,0,0) ->
    // scaled (-2,0,0) -> (-1,2,3).
    assert!((t.positions[1] - Vec3::new(1.0, 3.0, 3.0)).length() < 1e-6);
    assert!((t.positions[2] - Vec3::new(-1.0, 2.0, 3.0)).length() < 1e-6);
    // The normal (1, 0, 1): rotated to (0, 1, 1), then the inverse transpose of the scale
    // keeps y and z: (0, 1, 1) / sqrt 2.
    let n = Vec3::new(0.0, 1.0, 1.0).normalize();
    for m in t.normals {
        assert!((m - n).length() < 1e-6, "{m} vs {n}");
    }
    // The light at the parent's translation plus (0, 0, 2).
    assert_eq!(s.scene.lights[0].position(), Some(Vec3::new(1.0, 2.0, 5.0)));
    // The camera at (0, 0, 3) turned a quarter about y: it looks down -x.
    let c = &s.scene.camera;
    assert_eq!(c.eye, Vec3::new(0.0, 0.0, 3.0));
    assert!(
        (c.forward() - Vec3::NEG_X).length() < 1e-6,
        "{}",
        c.forward()
    );
    assert!((c.fov_y_degrees - 0.8f32.to_degrees()).abs() < 1e-5);
    assert_eq!((c.width, c.height), (640, 320));
}

#[test]
fn indices_select_the_vertices_and_degenerate_triangles_are_skipped() {
    let quad = [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [1.0, 1.0, 0.0],
        [0.0, 1.0, 0.0],
    ];
    let mut doc = document(&quad);
    // Two triangles and a degenerate one (a repeated vertex), as unsigned shorts.
    let indices: Vec<u8> = [0u16, 1, 2, 0, 2, 3, 1, 1, 2]
        .iter()
        .flat_map(|i| i.to_le_bytes())
        .collect();
    doc["buffers"]
        .as_array_mut()
        .expect("buffers")
        .push(json!({"uri": data_uri(&indices), "byteLength": indices.len()}));
    doc["bufferViews"]
        .as_array_mut()
        .expect("views")
        .push(json!({"buffer": 1, "byteLength": indices.len()}));
    doc["accessors"]
        .as_array_mut()
        .expect("accessors")
        .push(json!({"bufferView": 1, "componentType": 5123, "count": 9, "type": "SCALAR"}));
    doc["meshes"][0]["primitives"][0]["indices"] = json!(1);
    let s = loaded(&doc);
    assert_eq!(s.scene.triangles.len(), 2);
    assert_eq!(s.scene.skipped_triangles, 1);
    assert_eq!(s.scene.triangles[1].positions[2], Vec3::new(0.0, 1.0, 0.0));
    assert_eq!(s.scene.triangles[0].normals, [Vec3::Z; 3]);
    assert_eq!(s.scene.materials[0].albedo, Vec3::new(0.5, 0.25, 0.125));
}

/// A PNG of `w x h` 8-bit RGB pixels.
fn png(w: u32, h: u32, rgb: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    {
        let mut e = ::png::Encoder::new(&mut out, w, h);
        e.set_color(::png::ColorType::Rgb);
        e.set_depth(::png::BitDepth::Eight);
        let mut w = e.write_header().expect("header");
        w.write_image_data(rgb).expect("data");
    }
    out
}

#[test]
fn base_color_textures_are_srgb_decoded_and_read_with_v_down() {
    let mut doc = document(&TRIANGLE);
    // 1 x 2: top row white (255), bottom row sRGB 128.
    let image = png(1, 2, &[255, 255, 255, 128, 128, 128]);
    let uv = f32_bytes(&[0.5, 0.25, 0.5, 0.75, 0.5, 0.75]);
    doc["buffers"]
        .as_array_mut()
        .expect("buffers")
        .push(json!({"uri": data_uri(&uv), "byteLength": uv.len()}));
    doc["bufferViews"]
        .as_array_mut()
        .expect("views")
        .push(json!({"buffer": 1, "byteLength": uv.len()}));
    doc["accessors"]
        .as_array_mut()
        .expect("accessors")
        .push(json!({"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC2"}));
    doc["meshes"][0]["primitives"][0]["attributes"]["TEXCOORD_0"] = json!(1);
    doc["images"] = json!([{"uri": format!("data:image/png;base64,{}",
        base64::engine::general_purpose::STANDARD.encode(&image))}]);
    doc["textures"] = json!([{"source": 0}]);
    doc["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"] = json!({"index": 0});
    let s = loaded(&doc);
    // glTF v = 0.25 is the top texel's centre (white), v = 0.75 the bottom one's.
    assert_eq!(
        s.scene.textures.texcoords[0],
        [
            Vec2::new(0.5, 0.75),
            Vec2::new(0.5, 0.25),
            Vec2::new(0.5, 0.25)
        ]
    );
    let factor = Vec3::new(0.5, 0.25, 0.125);
    assert_eq!(s.scene.albedo_at(0, Vec2::ZERO), factor);
    let grey = rsm_reference::scene::texture::srgb_to_linear(128.0 / 255.0) as f32;
    assert_eq!(s.scene.albedo_at(0, Vec2::new(1.0, 0.0)), factor * grey);
}

#[test]
fn ignored_material_terms_and_light_range_are_warned_about() {
    let mut doc = document(&TRIANGLE);
    doc["materials"][0] = json!({"name": "brass", "emissiveFactor": [1.0, 0.0, 0.0],
        "alphaMode": "BLEND", "pbrMetallicRoughness": {"baseColorFactor": [0.8, 0.6, 0.2, 0.5]}});
    doc["extensions"]["KHR_lights_punctual"]["lights"][0]["range"] = json!(10.0);
    let s = loaded(&doc);
    let material: Vec<&String> = s.warnings.iter().filter(|w| w.contains("brass")).collect();
    assert_eq!(material.len(), 1, "{:?}", s.warnings);
    assert_mentions(
        material[0],
        &[
            "material 0 \"brass\"",
            "metallicFactor 1",
            "emissiveFactor",
            "alphaMode",
            "alpha 0.5",
        ],
    );
    assert!(
        s.warnings
            .iter()
            .any(|w| w.contains("range 10") && w.contains("\"bulb\""))
    );
    // A primitive without a material: glTF's default, albedo 1.
    let mut doc = document(&TRIANGLE);
    doc["meshes"][0]["primitives"][0]
        .as_object_mut()
        .expect("primitive")
        .remove("material");
    let s = loaded(&doc);
    assert_eq!(
        s.scene.materials.last().map(|m| m.name.as_str()),
        Some(DEFAULT_GLTF_MATERIAL)
    );
    assert_eq!(s.scene.albedo(0), Vec3::ONE);
}

/// The bytes of a `.glb` holding `doc` (with its first buffer moved into the binary
/// chunk).
fn glb(doc: &Value) -> Vec<u8> {
    let mut doc = doc.clone();
    let uri = doc["buffers"][0]["uri"].as_str().expect("uri").to_owned();
    let bin = base64::engine::general_purpose::STANDARD
        .decode(uri.split_once(',').expect("data uri").1)
        .expect("base64");
    doc["buffers"][0]
        .as_object_mut()
        .expect("buffer")
        .remove("uri");
    let mut json = serde_json::to_vec(&doc).expect("json");
    while !json.len().is_multiple_of(4) {
        json.push(b' ');
    }
    let mut bin = bin;
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let total = 12 + 8 + json.len() + 8 + bin.len();
    let mut out = Vec::new();
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(json.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&json);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&bin);
    out
}

#[test]
fn glb_files_load_like_their_gltf() {
    let doc = document(&TRIANGLE);
    let dir = tempfile::tempdir().expect("temporary directory");
    let path = dir.path().join("scene.glb");
    std::fs::write(&path, glb(&doc)).expect("write");
    let from_glb = file::load_scene_full(&path).unwrap_or_else(|e| panic!("{e}"));
    let from_gltf = loaded(&doc);
    assert_eq!(from_glb.scene.digest(), from_gltf.scene.digest());
    assert_eq!(from_glb.inputs, vec![path]);
}

#[test]
fn external_buffers_are_read_beside_the_file_and_are_inputs() {
    let mut doc = document(&TRIANGLE);
    let bytes = f32_bytes(&TRIANGLE.concat());
    doc["buffers"][0]["uri"] = json!("geometry%20data.bin");
    let dir = tempfile::tempdir().expect("temporary directory");
    std::fs::write(dir.path().join("geometry data.bin"), &bytes).expect("write");
    let path = dir.path().join("scene.gltf");
    std::fs::write(&path, serde_json::to_vec(&doc).expect("json")).expect("write");
    let s = file::load_scene_full(&path).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(s.scene.triangles.len(), 1);
    assert_eq!(s.inputs, vec![path, dir.path().join("geometry data.bin")]);
}

#[test]
fn bad_gltf_files_are_refused_naming_the_file_and_the_object() {
    let base = document(&TRIANGLE);
    let edit = |f: &dyn Fn(&mut Value)| {
        let mut d = base.clone();
        f(&mut d);
        d
    };
    let cases: Vec<(&str, Value, Vec<&str>)> = vec![
        (
            "nan position",
            edit(&|d| {
                let b = f32_bytes(&[0.0, 0.0, 0.0, f32::NAN, 0.0, 0.0, 0.0, 1.0, 0.0]);
                d["buffers"][0]["uri"] = json!(data_uri(&b));
            }),
            vec![
                "scene.gltf",
                "mesh 0 \"tri\", primitive 0",
                "POSITION accessor 0",
                "vertex 1 is not finite",
            ],
        ),
        (
            "accessor beyond its view",
            edit(&|d| d["accessors"][0]["count"] = json!(4)),
            vec![
                "mesh 0 \"tri\"",
                "POSITION accessor 0",
                "do not fit in buffer view 0",
            ],
        ),
        (
            "buffer shorter than its byteLength",
            edit(&|d| d["buffers"][0]["byteLength"] = json!(100)),
            vec!["buffer 0", "fewer than its byteLength 100"],
        ),
        (
            "lines",
            edit(&|d| d["meshes"][0]["primitives"][0]["mode"] = json!(1)),
            vec!["mesh 0 \"tri\", primitive 0", "Lines", "only TRIANGLES"],
        ),
        (
            "no position",
            edit(&|d| d["meshes"][0]["primitives"][0]["attributes"] = json!({"NORMAL": 0})),
            vec!["meshes[0].primitives[0]", "POSITION", "Missing data"],
        ),
        (
            "integer positions",
            edit(&|d| d["accessors"][0]["componentType"] = json!(5123)),
            vec!["POSITION accessor 0", "expected Vec3 of F32"],
        ),
        (
            "no camera",
            edit(&|d| {
                d["nodes"][1]
                    .as_object_mut()
                    .expect("node")
                    .remove("camera");
            }),
            vec![
                "scene.gltf",
                "no camera",
                "add a node with a perspective camera",
            ],
        ),
        (
            "no light",
            edit(&|d| {
                d["nodes"][2]
                    .as_object_mut()
                    .expect("node")
                    .remove("extensions");
            }),
            vec!["no light", "KHR_lights_punctual"],
        ),
        (
            "orthographic camera",
            edit(&|d| {
                d["cameras"][0] = json!({"type": "orthographic", "orthographic":
                    {"xmag": 1.0, "ymag": 1.0, "znear": 0.01, "zfar": 10.0}});
            }),
            vec!["camera 0 (on node 1 \"eye\")", "orthographic"],
        ),
        (
            "wide spot",
            edit(&|d| {
                d["extensions"]["KHR_lights_punctual"]["lights"][0] = json!({"type": "spot",
                    "intensity": 1.0, "spot": {"outerConeAngle": 1.56}});
            }),
            vec![
                "light 0 (on node 2 \"lamp\")",
                "outerConeAngle",
                "89 degrees",
            ],
        ),
        (
            "missing buffer file",
            edit(&|d| d["buffers"][0]["uri"] = json!("nowhere.bin")),
            vec!["buffer 0", "nowhere.bin", "cannot read"],
        ),
        (
            "unsupported required extension",
            edit(&|d| d["extensionsRequired"] = json!(["KHR_draco_mesh_compression"])),
            vec!["extensionsRequired", "KHR_draco_mesh_compression"],
        ),
        (
            "second texture coordinate set",
            edit(&|d| {
                d["images"] = json!([{"uri": "t.png"}]);
                d["textures"] = json!([{"source": 0}]);
                d["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"] =
                    json!({"index": 0, "texCoord": 1});
            }),
            vec!["material 0 \"grey\"", "TEXCOORD_1"],
        ),
        (
            "index beyond the vertices",
            edit(&|d| {
                let i: Vec<u8> = [0u16, 1, 7, 0]
                    .iter()
                    .flat_map(|i| i.to_le_bytes())
                    .collect();
                d["buffers"]
                    .as_array_mut()
                    .expect("b")
                    .push(json!({"uri": data_uri(&i), "byteLength": 8}));
                d["bufferViews"]
                    .as_array_mut()
                    .expect("v")
                    .push(json!({"buffer": 1, "byteLength": 6}));
                d["accessors"].as_array_mut().expect("a").push(
                    json!({"bufferView": 1, "componentType": 5123, "count": 3, "type": "SCALAR"}),
                );
                d["meshes"][0]["primitives"][0]["indices"] = json!(1);
            }),
            vec!["indices accessor 1", "index 2 is 7, beyond the 3 vertices"],
        ),
        (
            "light on the surface",
            edit(&|d| d["nodes"][2]["translation"] = json!([0.25, 0.25, 0.0])),
            vec![
                "KHR_lights_punctual light 0 \"bulb\" (on node 2 \"lamp\").position",
                "lies on the surface",
            ],
        ),
        (
            "attribute of a missing accessor",
            edit(&|d| d["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = json!(9)),
            vec![
                "meshes[0].primitives[0].attributes[\"POSITION\"]",
                "accessor 9 does not exist",
            ],
        ),
        (
            "invalid json",
            json!("not a glTF document"),
            vec!["scene.gltf", "invalid glTF"],
        ),
    ];
    for (what, doc, fragments) in cases {
        let message = error(&doc);
        println!("{what}: {message}");
        for f in fragments {
            assert!(message.contains(f), "{what}: `{message}` lacks `{f}`");
        }
    }
}

#[test]
fn truncated_and_missing_files_are_refused() {
    let dir = tempfile::tempdir().expect("temporary directory");
    let bytes = glb(&document(&TRIANGLE));
    let path = dir.path().join("cut.glb");
    std::fs::write(&path, &bytes[..bytes.len() - 10]).expect("write");
    let message = match gltf::load_gltf(&path) {
        Ok(_) => panic!("loaded a truncated .glb"),
        Err(e) => e.to_string(),
    };
    assert_mentions(&message, &["cut.glb", ".glb"]);
    let message = match file::load_scene_full(&dir.path().join("absent.gltf")) {
        Ok(_) => panic!("loaded a missing file"),
        Err(e) => e.to_string(),
    };
    assert_mentions(&message, &["absent.gltf"]);
}

/// The program refuses a bad glTF file with exit status 2, a message and no output.
#[test]
fn the_program_refuses_a_bad_gltf_file_cleanly() {
    let mut doc = document(&TRIANGLE);
    doc["meshes"][0]["primitives"][0]["mode"] = json!(0);
    let (dir, path) = write("points.gltf", &doc);
    let out_dir = dir.path().join("out");
    let out = Command::new(env!("CARGO_BIN_EXE_rsm"))
        .args(["render", path.to_str().expect("path"), "--out"])
        .arg(&out_dir)
        .output()
        .expect("run rsm");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert_mentions(
        &stderr,
        &["points.gltf", "mesh 0 \"tri\", primitive 0", "Points"],
    );
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(!out_dir.exists() || std::fs::read_dir(&out_dir).expect("dir").next().is_none());
}

/// `rsm render model.gltf` renders the file's own camera and lights, and prints its
/// warnings.
#[test]
fn the_program_renders_a_gltf_file_directly() {
    let mut doc = document(&TRIANGLE);
    doc["extensions"]["KHR_lights_punctual"]["lights"][0]["range"] = json!(5.0);
    let (dir, path) = write("model.gltf", &doc);
    let out_dir = dir.path().join("out");
    let out = Command::new(env!("CARGO_BIN_EXE_rsm"))
        .args(["render", path.to_str().expect("path")])
        .args([
            "--width",
            "16",
            "--height",
            "8",
            "--rsm-size",
            "8",
            "--samples",
            "4",
            "--out",
        ])
        .arg(&out_dir)
        .output()
        .expect("run rsm");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    assert_mentions(&stderr, &["warning:", "range 5 m is ignored"]);
    assert!(Path::new(&out_dir.join("render.exr")).is_file());
}

#[test]
fn a_named_camera_is_chosen_and_several_cameras_are_warned_about() {
    let mut doc = document(&TRIANGLE);
    doc["cameras"].as_array_mut().expect("cameras").push(
        json!({"name": "side", "type": "perspective", "perspective": {"yfov": 0.5, "znear": 0.1}}),
    );
    doc["nodes"].as_array_mut().expect("nodes").push(
        json!({"name": "side rig", "camera": 1, "translation": [3.0, 0.0, 0.0],
                     "rotation": Quat::from_rotation_y(std::f32::consts::FRAC_PI_2).to_array()}),
    );
    doc["scenes"][0]["nodes"] = json!([0, 1, 2, 3]);
    let (_dir, path) = write("two.gltf", &doc);
    let first = file::load_gltf_scene(&path, None).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(first.scene.camera.eye, Vec3::new(0.0, 0.0, 3.0));
    assert!(
        first
            .warnings
            .iter()
            .any(|w| w.contains("2 cameras; using the first")),
        "{:?}",
        first.warnings
    );
    for name in ["side", "side rig"] {
        let s = file::load_gltf_scene(&path, Some(name)).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(s.scene.camera.eye, Vec3::new(3.0, 0.0, 0.0));
        assert_eq!((s.scene.camera.width, s.scene.camera.height), (640, 480));
    }
    let message = match file::load_gltf_scene(&path, Some("top")) {
        Ok(_) => panic!("found a camera that is not there"),
        Err(e) => e.to_string(),
    };
    assert_mentions(
        &message,
        &[
            "two.gltf",
            "\"top\"",
            "camera 0 (on node 1 \"eye\")",
            "camera 1 \"side\" (on node 3 \"side rig\")",
        ],
    );
}

/// Every truncation and every byte set to one of five values, of the shipped Cornell box as a
/// `.glb` load or fail with a message: never a panic (the loader turns one into the error
/// "the glTF reader failed (panicked)", which would fail this test).
#[test]
fn cut_and_corrupted_glb_files_never_panic() {
    let bytes = std::fs::read(root().join("fuzz/seeds/gltf/cornell.glb")).expect("seed");
    let read = |_: &str| Err("no files".to_owned());
    let budget = std::cell::Cell::new(1 << 28);
    let check = |data: &[u8], what: &str| {
        if let Err(e) = gltf::load_gltf_slice("cut.glb", data, &read, &budget) {
            let m = e.to_string();
            assert!(!m.contains("panicked"), "{what}: {m}");
        }
    };
    let whole = gltf::load_gltf_slice("cornell.glb", &bytes, &read, &budget)
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(whole.mesh.triangles.len(), 30);
    for n in 0..bytes.len() {
        check(&bytes[..n], &format!("cut at {n}"));
    }
    for k in 0..bytes.len() {
        for v in [0u8, 0x7f, 0xff, b'9', b'"'] {
            let mut d = bytes.clone();
            d[k] = v;
            check(&d, &format!("byte {k} = {v}"));
        }
    }
}
