//! Fuzz target: glTF and `.glb` parsing (`scene::gltf::load_gltf_slice`).
//!
//! The input is the file's bytes; buffers and images named by a relative URI cannot be
//! read (only `.glb` chunks and `data:` URIs). Any outcome but a panic is fine; a file
//! that loads must be consistent (material indices in range, finite vertices, unit
//! normals, one texture coordinate triple per triangle when textured).
#![no_main]

use std::cell::Cell;

use libfuzzer_sys::fuzz_target;
use rsm_reference::scene::gltf;

fuzz_target!(|data: &[u8]| {
    let read = |_: &str| Err("no files beside a fuzz input".to_owned());
    if let Ok(g) = gltf::load_gltf_slice("fuzz.glb", data, &read, &Cell::new(1 << 28)) {
        let m = &g.mesh;
        for t in &m.triangles {
            assert!((t.material as usize) < m.materials.len());
            assert!(t.positions.iter().all(|p| p.is_finite()));
            for n in t.normals {
                assert!(n.is_finite() && (n.length() - 1.0).abs() < 1e-3, "{n}");
            }
        }
        if !m.textures.maps.is_empty() {
            assert_eq!(m.textures.texcoords.len(), m.triangles.len());
        }
    }
});
