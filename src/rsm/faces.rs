//! The geometry of a cube map's six faces: their order and orientation, which face a
//! direction falls in, and face coordinates. Pure direction arithmetic, below both the
//! light's map frame ([`crate::rsm::frame`]) and the point light's cube RSM
//! ([`crate::rsm::cube`], whose documentation has the table of faces).
//!
//! The faces and their `(s, t)` axes are those of OpenGL and Direct3D cube maps (OpenGL 4.6,
//! table 8.19). For a direction `d` from the light whose face is `f` (major axis `A`,
//! `s`-direction `S`, `t`-direction `T`): `s = (S.d / A.d + 1) / 2`, `t = (T.d / A.d + 1) / 2`.
//! **Which face** ([`face_of`]): the one of the component of `d` with the largest
//! magnitude, ties going to the lowest axis (`x` before `y` before `z`); the positive face
//! when that component is `>= 0`.

use glam::{Vec2, Vec3};

/// One face of the cube: its axis and the directions of increasing `s` and `t`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Face {
    /// The face's name (`+X`, ...).
    pub name: &'static str,
    /// Unit axis `A` (the face's centre direction).
    pub axis: Vec3,
    /// Unit direction `S` of increasing `s` (texel column `i`).
    pub s: Vec3,
    /// Unit direction `T` of increasing `t` (texel row `j`).
    pub t: Vec3,
}

/// The six faces in order (see the module documentation).
pub const FACES: [Face; 6] = [
    Face {
        name: "+X",
        axis: Vec3::X,
        s: Vec3::NEG_Z,
        t: Vec3::NEG_Y,
    },
    Face {
        name: "-X",
        axis: Vec3::NEG_X,
        s: Vec3::Z,
        t: Vec3::NEG_Y,
    },
    Face {
        name: "+Y",
        axis: Vec3::Y,
        s: Vec3::X,
        t: Vec3::Z,
    },
    Face {
        name: "-Y",
        axis: Vec3::NEG_Y,
        s: Vec3::X,
        t: Vec3::NEG_Z,
    },
    Face {
        name: "+Z",
        axis: Vec3::Z,
        s: Vec3::X,
        t: Vec3::NEG_Y,
    },
    Face {
        name: "-Z",
        axis: Vec3::NEG_Z,
        s: Vec3::NEG_X,
        t: Vec3::NEG_Y,
    },
];

/// The face that direction `d` (from the light) falls in, by the rule of the module
/// documentation; `None` for a zero or non-finite `d`.
#[inline]
pub fn face_of(d: Vec3) -> Option<usize> {
    if !d.is_finite() {
        return None;
    }
    let a = d.abs();
    let (axis, value) = if a.x >= a.y && a.x >= a.z {
        (0, d.x)
    } else if a.y >= a.z {
        (1, d.y)
    } else {
        (2, d.z)
    };
    if value == 0.0 {
        return None;
    }
    Some(2 * axis + usize::from(value < 0.0))
}

/// The face coordinates `(S.d / A.d, T.d / A.d)` of direction `d` on face `f`: in
/// `[-1, 1]^2` when `d` falls in the face, beyond it on the face's extended plane.
/// Meaningful for `A.d > 0`.
#[inline]
pub fn face_coordinates(d: Vec3, f: usize) -> Vec2 {
    let face = &FACES[f];
    let m = d.dot(face.axis);
    Vec2::new(d.dot(face.s) / m, d.dot(face.t) / m)
}

/// The direction (not normalised, component 1 along the axis) through the point of face
/// `f`'s extended plane at face coordinates `(u, v)` (see `face_coordinates`).
#[inline]
pub fn plane_direction(f: usize, u: f32, v: f32) -> Vec3 {
    let face = &FACES[f];
    face.axis + face.s * u + face.t * v
}

/// The face-major texel index (`f N^2 + j N + i`) of the texel direction `d` falls in, on a
/// cube of `size` texels per side; `None` for a zero or non-finite `d`. Coordinates that
/// rounding puts on the face's far edge are clamped into the face.
#[inline]
pub fn texel_of_direction(d: Vec3, size: u32) -> Option<usize> {
    let f = face_of(d)?;
    let uv = face_coordinates(d, f);
    let n = size as f32;
    let last = size.saturating_sub(1) as f32;
    let i = ((uv.x + 1.0) * 0.5 * n).floor().clamp(0.0, last) as usize;
    let j = ((uv.y + 1.0) * 0.5 * n).floor().clamp(0.0, last) as usize;
    let n = size as usize;
    Some(f * n * n + j * n + i)
}
