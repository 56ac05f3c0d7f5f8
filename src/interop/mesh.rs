//! The exported scenes' mesh and texture files: OBJ (Mitsuba 3), binary PLY (pbrt-v4) and
//! PFM textures.
//!
//! Every triangle keeps its own three vertices (the scene's triangle soup), so positions,
//! normals and texture coordinates are those of [`crate::scene::Triangle`] and
//! [`crate::scene::Textures::texcoords`] bit for bit (OBJ writes each `f32` as the shortest
//! decimal that reads back as the same value). Texture coordinates keep the OBJ
//! convention our loader reads (`v = 0` at the bottom of the image), which Mitsuba 3's OBJ
//! loader and pbrt-v4's image textures also follow.

use std::io::Write;
use std::path::Path;

use glam::Vec3;

use crate::error::Result;
use crate::image::atomic;
use crate::interop::{MaterialMesh, triple};
use crate::scene::Texture;

/// Writes the triangles of `mesh` as an OBJ file: `v` per vertex, `vt` where the material
/// has a texture, `vn` where its shading normals are written, one `f` per triangle.
pub fn write_obj(path: &Path, mesh: &MaterialMesh<'_>) -> Result<()> {
    atomic::write_atomically(path, |w| {
        writeln!(w, "# rsm export-scene: material {}", mesh.material)?;
        for t in &mesh.triangles {
            for p in t.positions {
                writeln!(w, "v {}", triple(p, " "))?;
            }
        }
        for uv in &mesh.texcoords {
            for c in uv {
                writeln!(w, "vt {} {}", c.x, c.y)?;
            }
        }
        if mesh.normals {
            for t in &mesh.triangles {
                for n in t.normals {
                    writeln!(w, "vn {}", triple(n, " "))?;
                }
            }
        }
        let textured = !mesh.texcoords.is_empty();
        for k in 0..mesh.triangles.len() {
            let v = [3 * k + 1, 3 * k + 2, 3 * k + 3];
            let corner = |i: usize| match (textured, mesh.normals) {
                (false, false) => format!("{i}"),
                (true, false) => format!("{i}/{i}"),
                (false, true) => format!("{i}//{i}"),
                (true, true) => format!("{i}/{i}/{i}"),
            };
            writeln!(w, "f {} {} {}", corner(v[0]), corner(v[1]), corner(v[2]))?;
        }
        Ok(())
    })
}

/// Writes the triangles of `mesh` as a binary little-endian PLY file: vertex properties
/// `x y z`, `nx ny nz` where the shading normals are written, `u v` where the material has
/// a texture; faces as `uchar`-counted `int` index lists.
pub fn write_ply(path: &Path, mesh: &MaterialMesh<'_>) -> Result<()> {
    let textured = !mesh.texcoords.is_empty();
    atomic::write_atomically(path, |w| {
        let vertices = 3 * mesh.triangles.len();
        write!(
            w,
            "ply\nformat binary_little_endian 1.0\ncomment rsm export-scene: material {}\n\
             element vertex {vertices}\nproperty float x\nproperty float y\nproperty float z\n",
            mesh.material
        )?;
        if mesh.normals {
            write!(
                w,
                "property float nx\nproperty float ny\nproperty float nz\n"
            )?;
        }
        if textured {
            write!(w, "property float u\nproperty float v\n")?;
        }
        write!(
            w,
            "element face {}\nproperty list uchar int vertex_indices\nend_header\n",
            mesh.triangles.len()
        )?;
        for (k, t) in mesh.triangles.iter().enumerate() {
            for c in 0..3 {
                for x in t.positions[c].to_array() {
                    w.write_all(&x.to_le_bytes())?;
                }
                if mesh.normals {
                    for x in t.normals[c].to_array() {
                        w.write_all(&x.to_le_bytes())?;
                    }
                }
                if let Some(uv) = mesh.texcoords.get(k) {
                    w.write_all(&uv[c].x.to_le_bytes())?;
                    w.write_all(&uv[c].y.to_le_bytes())?;
                }
            }
        }
        for k in 0..mesh.triangles.len() {
            w.write_all(&[3u8])?;
            for c in 0..3 {
                let i = i32::try_from(3 * k + c).unwrap_or(i32::MAX);
                w.write_all(&i.to_le_bytes())?;
            }
        }
        Ok(())
    })
}

/// Writes `texture` times `albedo` (the material's `Kd`, so that the file alone is the
/// albedo) as a PFM image: linear RGB `f32`, rows from the bottom of the image up, as the
/// format stores them.
pub fn write_pfm(path: &Path, texture: &Texture, albedo: Vec3) -> Result<()> {
    let (w, h) = (texture.width() as usize, texture.height() as usize);
    atomic::write_atomically(path, |out| {
        write!(out, "PF\n{w} {h}\n-1.0\n")?;
        for row in texture.texels().chunks(w.max(1)).rev().take(h) {
            for t in row {
                for x in (*t * albedo).to_array() {
                    out.write_all(&x.to_le_bytes())?;
                }
            }
        }
        Ok(())
    })
}
