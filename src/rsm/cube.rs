//! The point light's omnidirectional RSM: a cube map of six `N x N` faces.
//!
//! Each face is a 90-degree perspective map from the light's position (`tan_half = 1`),
//! rasterized with the ordinary rasterizer ([`face_frame`]). The RSM's planes hold the six
//! faces one after the other, `6 N^2` texels, **face-major**: face `f` occupies the
//! indices `[f N^2, (f + 1) N^2)`, each face row-major with row 0 at `t = 0`. Seen as one
//! image, the planes are an `N x 6N` strip (`N` wide, `6N` tall) with face `f` in rows
//! `[f N, (f + 1) N)`; `rsm.exr` stores exactly that strip.
//!
//! # Faces: order and orientation
//!
//! The faces and their `(s, t)` axes are those of OpenGL and Direct3D cube maps (OpenGL 4.6,
//! table 8.19), with row 0 of each face at `t = 0`. For a direction `d` from the light whose
//! face is `f` (major axis `A`, `s`-direction `S`, `t`-direction `T` below):
//!
//! ```text
//! s = (S.d / A.d + 1) / 2,   t = (T.d / A.d + 1) / 2          (both in [0, 1] on the face)
//!
//! face  f   A     S (s grows)   T (t grows, down the face's image)
//! +X    0   +x    -z            -y
//! -X    1   -x    +z            -y
//! +Y    2   +y    +x            +z
//! -Y    3   -y    +x            -z
//! +Z    4   +z    +x            -y
//! -Z    5   -z    -x            -y
//! ```
//!
//! Texel `(i, j)` of a face covers `s` in `[i/N, (i+1)/N]`, `t` in `[j/N, (j+1)/N]`, as in a
//! planar map ([`crate::rsm::frame`]). A face's frame has `axis = A`, `right = S`,
//! `up = -T`; its view matrix has the rows `S`, `-T`, `-A` (a mirrored, left-handed view:
//! the rasterizer draws both windings, so this changes nothing), its projection is
//! [`crate::scene::transform::perspective`] with `tan_half = 1`.
//!
//! **Which face** ([`face_of`]): the one of the component of `d` with the largest
//! magnitude, ties going to the lowest axis (`x` before `y` before `z`); the positive face
//! when that component is `>= 0`. Directions exactly on a face edge thus go to the
//! `x` faces, then the `y` faces; texel centres never lie on an edge.
//!
//! **Flux**: every texel's solid angle `dOmega_p` is exact
//! ([`crate::rsm::frame::rectangle_solid_angle`], the same `N^2` values on every face); the
//! six faces' solid angles sum to `4 pi`, and `Phi_p = rho(x_p) I dOmega_p`. The depth plane
//! holds the linear depth along the face's axis `A . (x_p - light)`.

use glam::{Vec2, Vec3};
use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::raster::{self, NO_TRIANGLE, Viewpoint};
use crate::rsm::Rsm;
use crate::rsm::faces::{FACES, face_coordinates, face_of, plane_direction, texel_of_direction};
use crate::rsm::frame::{LightFrame, face_frame};
use crate::scene::{Light, PointLight, Scene};
use crate::settings::ShadowSettings;
use crate::settings::{MAX_RSM_SIZE, RSM_BYTES_PER_TEXEL};

/// The largest face side a point light's cube map may have, texels: `6 N^2` texels at most
/// as many as the largest planar map, [`MAX_RSM_SIZE`]`^2` (so `6 * 3344^2 <= 8192^2`).
pub const MAX_CUBE_FACE_SIZE: u32 = 3344;

/// Refuses an RSM side `size` (the setting `rsm.size`) too large for the cube map of a
/// point light among `lights`; the error names `rsm.size` and the memory it would need.
pub fn check_size(lights: &[Light], size: u32) -> Result<()> {
    debug_assert!(6 * u64::from(MAX_CUBE_FACE_SIZE).pow(2) <= u64::from(MAX_RSM_SIZE).pow(2));
    if size > MAX_CUBE_FACE_SIZE && lights.iter().any(|l| matches!(l, Light::Point(_))) {
        let bytes = 6 * u64::from(size) * u64::from(size) * RSM_BYTES_PER_TEXEL;
        return Err(Error::parameter(
            "rsm.size",
            format!(
                "{size} is too large for a point light's cube map: six {size}x{size} faces \
                 would need {:.1} GiB; at most {MAX_CUBE_FACE_SIZE} per face",
                bytes as f64 / (1u64 << 30) as f64
            ),
        ));
    }
    Ok(())
}

/// The face that world point `x` falls in and its texture coordinates `(s, t)` on that
/// face (in `[0, 1]^2` up to rounding), computed with the face's view-projection matrix as
/// for a planar map; `None` at the light's position. `frame` is a cube frame.
pub fn project(frame: &LightFrame, x: Vec3) -> Option<(usize, Vec2)> {
    let f = face_of(x - frame.origin)?;
    let face = face_frame(frame.origin, f, frame.size, frame.near, frame.far);
    face.project(x).map(|st| (f, st))
}

/// Renders the cube RSM of `light` over `scene`, `size x size` texels per face (see the
/// module documentation for the layout). `frame` is the light's cube frame.
pub(crate) fn render(scene: &Scene, light: &PointLight, frame: LightFrame, size: u32) -> Rsm {
    let n = size as usize;
    let texels = 6 * n * n;
    let mut position = Vec::with_capacity(texels);
    let mut normal = Vec::with_capacity(texels);
    let mut albedo = Vec::with_capacity(texels);
    let mut triangle = Vec::with_capacity(texels);
    let mut shading = Vec::with_capacity(texels);
    let viewpoint = Viewpoint::Point(light.position);
    for f in 0..6 {
        let face = frame.cube_face(f);
        let buffer = raster::rasterize_textured(
            &scene.triangles,
            &scene.materials,
            &scene.textures,
            face.view_projection,
            viewpoint,
            size,
            size,
        );
        // As the planar map: face normals, and the shading-normal factor of the flux.
        let normals: Vec<Vec3> = (0..n * n)
            .into_par_iter()
            .map(|k| super::face_normal(scene, &buffer, k, viewpoint))
            .collect();
        let factors: Vec<f32> = (0..n * n)
            .into_par_iter()
            .map(|k| {
                if buffer.triangle[k] == NO_TRIANGLE {
                    0.0
                } else {
                    super::shading_factor(scene, &buffer, k, viewpoint)
                }
            })
            .collect();
        position.extend_from_slice(&buffer.position);
        normal.extend(normals);
        shading.extend(factors);
        albedo.extend_from_slice(&buffer.albedo);
        triangle.extend_from_slice(&buffer.triangle);
    }
    let solid_angles = frame.texel_solid_angles();
    let flux: Vec<Vec3> = (0..texels)
        .into_par_iter()
        .map(|k| {
            if triangle[k] == NO_TRIANGLE {
                return Vec3::ZERO;
            }
            albedo[k] * (light.intensity * solid_angles[k] as f32) * shading[k]
        })
        .collect();
    let depth: Vec<f32> = (0..texels)
        .into_par_iter()
        .map(|k| {
            if triangle[k] == NO_TRIANGLE {
                f32::INFINITY
            } else {
                (position[k] - light.position).dot(FACES[k / (n * n)].axis)
            }
        })
        .collect();
    Rsm {
        frame,
        position,
        normal,
        flux,
        depth,
        albedo,
        triangle,
    }
}

/// The shadow test of [`crate::rsm::shadow::visibility`] on a cube RSM.
///
/// The receiver's face is the one its direction from the light falls in; the texel width
/// `w = 2 z / N` is taken at its depth `z` along that face's axis. The lookup point
/// `x' = x + normal_offset * w * n` is looked up in the face *its* direction falls in
/// (nearest texel, clamped into the face against rounding) and compared with its depth along
/// that face's axis. PCF taps that leave the face are re-projected: the tap's texel centre
/// on the face's extended plane defines a direction from the light, which is looked up in
/// the face it falls in, with the lookup point's depth along that face's axis.
pub(crate) fn visibility(
    rsm: &Rsm,
    settings: &ShadowSettings,
    x: Vec3,
    n: Vec3,
    to_light: Vec3,
) -> f32 {
    let frame = &rsm.frame;
    let origin = frame.origin;
    let size = frame.size;
    let Some(home) = face_of(x - origin) else {
        return 0.0;
    };
    let z_home = (x - origin).dot(FACES[home].axis);
    let w = frame.texel_width(z_home).abs();
    let x = x + n * (settings.normal_offset * w);
    let d = x - origin;
    let Some(g) = face_of(d) else {
        return 0.0;
    };
    let uv = face_coordinates(d, g);
    let nf = size as f32;
    let side = i64::from(size);
    let texel = |v: f32| (((v + 1.0) * 0.5 * nf).floor() as i64).clamp(0, side - 1);
    let (ci, cj) = (texel(uv.x), texel(uv.y));
    let cos = n.dot(to_light).clamp(1e-4, 1.0);
    let tan = ((1.0 - cos * cos).sqrt() / cos).min(100.0);
    let bias = (settings.constant_bias + settings.slope_bias * tan) * w;
    let r = i64::from(settings.pcf_radius);
    let n2 = (side * side) as usize;
    let mut lit = 0u32;
    for dj in -r..=r {
        for di in -r..=r {
            let (i, j) = (ci + di, cj + dj);
            let (k, z) = if i >= 0 && j >= 0 && i < side && j < side {
                (g * n2 + (j * side + i) as usize, d.dot(FACES[g].axis))
            } else {
                let u = 2.0 * (i as f32 + 0.5) / nf - 1.0;
                let v = 2.0 * (j as f32 + 0.5) / nf - 1.0;
                let dir = plane_direction(g, u, v);
                let (Some(h), Some(k)) = (face_of(dir), texel_of_direction(dir, size)) else {
                    continue;
                };
                (k, d.dot(FACES[h].axis))
            };
            if z <= rsm.depth[k] + bias {
                lit += 1;
            }
        }
    }
    let taps = (2 * r + 1) * (2 * r + 1);
    lit as f32 / taps as f32
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn faces_are_orthonormal_and_follow_the_table() {
        for (f, face) in FACES.iter().enumerate() {
            assert_eq!(face.s.dot(face.t), 0.0);
            assert_eq!(face.s.dot(face.axis), 0.0);
            assert_eq!(face.t.dot(face.axis), 0.0);
            // The face's own axis falls in it; so does a point near each corner.
            assert_eq!(face_of(face.axis), Some(f));
            for (u, v) in [(-0.99, -0.99), (0.99, -0.99), (0.99, 0.99), (-0.99, 0.99)] {
                assert_eq!(face_of(plane_direction(f, u, v)), Some(f));
                let uv = face_coordinates(plane_direction(f, u, v), f);
                assert!((uv - Vec2::new(u, v)).length() < 1e-6);
            }
        }
        // OpenGL's table: +X at (s, t) = (0, 0) looks toward +z and +y.
        let d = plane_direction(0, -1.0, -1.0);
        assert_eq!(d, Vec3::new(1.0, 1.0, 1.0));
        // Ties go to the lowest axis, the sign to the positive face for +0.
        assert_eq!(face_of(Vec3::new(1.0, 1.0, 1.0)), Some(0));
        assert_eq!(face_of(Vec3::new(0.5, -1.0, 1.0)), Some(3));
        assert_eq!(face_of(Vec3::new(0.0, 0.0, -2.0)), Some(5));
        assert_eq!(face_of(Vec3::ZERO), None);
    }

    #[test]
    fn the_face_frames_project_like_the_table() {
        let origin = Vec3::new(0.3, -0.2, 0.5);
        for f in 0..6 {
            let frame = face_frame(origin, f, 16, 1e-3, 10.0);
            for (u, v) in [(-0.5f32, 0.25f32), (0.7, -0.9), (0.0, 0.0)] {
                let x = origin + plane_direction(f, u, v) * 1.7;
                let st = frame.project(x).unwrap();
                let expected = Vec2::new((u + 1.0) / 2.0, (v + 1.0) / 2.0);
                assert!(
                    (st - expected).length() < 1e-5,
                    "face {f}: {st} vs {expected}"
                );
                // The frame's texel direction is the table's, and the texel lookup finds it.
                let (i, j) = ((st.x * 16.0) as u32, (st.y * 16.0) as u32);
                let w = frame.texel_direction(i, j);
                assert_eq!(
                    texel_of_direction(w, 16),
                    Some(f * 256 + j as usize * 16 + i as usize)
                );
            }
        }
    }

    #[test]
    fn the_six_faces_solid_angles_sum_to_four_pi() {
        for size in [1, 2, 7, 64] {
            let light = crate::scene::Light::Point(PointLight {
                position: Vec3::ZERO,
                intensity: Vec3::ONE,
            });
            let frame = LightFrame::new(&light, (Vec3::splat(-1.0), Vec3::splat(1.0)), size);
            let omega = frame.texel_solid_angles();
            assert_eq!(omega.len(), 6 * (size * size) as usize);
            let total: f64 = omega.iter().sum();
            assert!((total - 4.0 * PI).abs() < 1e-12, "{size}: {total}");
            // Per texel, the grid equals the per-texel formula (strip rows).
            for j in 0..6 * size {
                for i in 0..size {
                    let k = (j * size + i) as usize;
                    assert_eq!(omega[k], frame.texel_solid_angle(i, j));
                }
            }
        }
    }
}
