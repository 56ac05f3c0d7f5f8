//! Fuzz target: OBJ and MTL parsing (`scene::mesh::load_obj_text`).
//!
//! The input is an OBJ text, optionally followed by a NUL byte and an MTL text that every
//! `mtllib` statement resolves to. Any outcome but a panic is fine; a mesh that loads must
//! be consistent (material indices in range, finite vertices, unit normals).
#![no_main]

use libfuzzer_sys::fuzz_target;
use rsm_reference::scene::mesh;

fuzz_target!(|data: &[u8]| {
    let mut parts = data.splitn(2, |&b| b == 0);
    let obj = String::from_utf8_lossy(parts.next().unwrap_or_default()).into_owned();
    let mtl = parts
        .next()
        .map(|b| String::from_utf8_lossy(b).into_owned());
    let read_mtl = |lib: &str| match &mtl {
        Some(text) => Ok((lib.to_owned(), text.clone())),
        None => Err(rsm_reference::error::Error::read(
            lib,
            std::io::Error::new(std::io::ErrorKind::NotFound, "no MTL in this input"),
        )),
    };
    match mesh::load_obj_text("fuzz.obj", &obj, &read_mtl) {
        Ok(m) => {
            for t in &m.triangles {
                assert!((t.material as usize) < m.materials.len());
                assert!(t.positions.iter().all(|p| p.is_finite()));
                for n in t.normals {
                    assert!(n.is_finite() && (n.length() - 1.0).abs() < 1e-3, "{n}");
                }
                assert!(mesh::face_normal(t.positions).is_some());
            }
            for mat in &m.materials {
                assert!(mat.albedo.is_finite());
                assert!(mat.albedo.min_element() >= 0.0 && mat.albedo.max_element() <= 1.0);
            }
        }
        Err(e) => assert!(!e.to_string().is_empty()),
    }
});
