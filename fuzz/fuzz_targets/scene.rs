//! Fuzz target: scene-file parsing, through the same path as `load_scene`
//! (`scene::file::parse_scene_text`), with the meshes resolved in memory.
//!
//! The input is up to three parts separated by NUL bytes: the scene TOML, an OBJ text
//! (every `[[mesh]]` gets it; default: a small valid quad) and an MTL text (every `mtllib`
//! gets it). Any outcome but a panic is fine: the target checks that errors and scenes are
//! well formed.
#![no_main]

use libfuzzer_sys::fuzz_target;
use rsm_reference::error::Error;
use rsm_reference::scene::{file, mesh};

const QUAD: &str = "v 0 0 0\nv 1 0 0\nv 1 0 1\nv 0 0 1\nf 1 2 3 4\n";

fuzz_target!(|data: &[u8]| {
    let mut parts = data.splitn(3, |&b| b == 0);
    let Ok(scene) = std::str::from_utf8(parts.next().unwrap_or_default()) else {
        return;
    };
    let obj = parts
        .next()
        .map(|b| String::from_utf8_lossy(b).into_owned())
        .unwrap_or_else(|| QUAD.to_owned());
    let mtl = parts
        .next()
        .map(|b| String::from_utf8_lossy(b).into_owned())
        .unwrap_or_default();
    let load_mesh = |name: &str| {
        mesh::load_obj_text(name, &obj, &|lib: &str| Ok((lib.to_owned(), mtl.clone())))
    };
    match file::parse_scene_text(scene, "fuzz.toml", &load_mesh) {
        Ok((s, settings)) => {
            // A loaded scene passed every check: it must be usable as is.
            assert!(!s.triangles.is_empty());
            assert!(!s.lights.is_empty());
            assert!(s.camera.validate().is_ok());
            assert!(settings.validate().is_ok());
            for t in &s.triangles {
                assert!((t.material as usize) < s.materials.len());
                assert!(t.positions.iter().all(|p| p.is_finite()));
                assert!(t.normals.iter().all(|n| n.is_finite()));
            }
            let _ = s.bounds();
        }
        Err(e) => {
            assert!(!e.to_string().is_empty());
            assert!(matches!(e.exit_code(), 1 | 2), "{e}");
            let _ = matches!(e, Error::Interrupted);
        }
    }
});
