//! View and projection matrices, written out (right-handed, depth in [0, 1]).
//!
//! These are the matrices the exported files document, so they are spelled out here
//! rather than taken from a library whose conventions might change. All views look down
//! their local `-z`; clip space is `x, y` in `[-w, w]`, `z` in `[0, w]` (near at 0).

use glam::{Mat4, Vec3, Vec4};

/// The world-to-view matrix of a viewer at `eye` looking along the unit vector `forward`,
/// with `up` (not parallel to `forward`) appearing up. The view space is right-handed:
/// `x` right, `y` up, the viewer looking down `-z`.
pub fn look_to(eye: Vec3, forward: Vec3, up: Vec3) -> Mat4 {
    let f = forward.normalize();
    let s = f.cross(up).normalize();
    let u = s.cross(f);
    Mat4::from_cols(
        Vec4::new(s.x, u.x, -f.x, 0.0),
        Vec4::new(s.y, u.y, -f.y, 0.0),
        Vec4::new(s.z, u.z, -f.z, 0.0),
        Vec4::new(-s.dot(eye), -u.dot(eye), f.dot(eye), 1.0),
    )
}

/// The perspective projection with vertical half-angle tangent `tan_half_y`, the given
/// aspect ratio (width over height), and view-space depths `near < far` (metres, positive)
/// mapped to NDC depth 0 and 1. Clip `w` is the view-space distance along the view axis.
pub fn perspective(tan_half_y: f32, aspect: f32, near: f32, far: f32) -> Mat4 {
    let sy = 1.0 / tan_half_y;
    let sx = sy / aspect;
    let r = far / (near - far);
    Mat4::from_cols(
        Vec4::new(sx, 0.0, 0.0, 0.0),
        Vec4::new(0.0, sy, 0.0, 0.0),
        Vec4::new(0.0, 0.0, r, -1.0),
        Vec4::new(0.0, 0.0, r * near, 0.0),
    )
}

/// The orthographic projection of the view-space box `[-half_x, half_x] x [-half_y, half_y]`
/// and depths `near < far` (distances along `-z`, metres) to NDC, depth 0 at `near`.
pub fn orthographic(half_x: f32, half_y: f32, near: f32, far: f32) -> Mat4 {
    let r = 1.0 / (near - far);
    Mat4::from_cols(
        Vec4::new(1.0 / half_x, 0.0, 0.0, 0.0),
        Vec4::new(0.0, 1.0 / half_y, 0.0, 0.0),
        Vec4::new(0.0, 0.0, r, 0.0),
        Vec4::new(0.0, 0.0, r * near, 1.0),
    )
}

/// A unit vector not parallel to `forward`, for use as the `up` of a light's view: world
/// `+y`, or world `+z` when `forward` is within about 8 degrees of vertical.
pub fn default_up(forward: Vec3) -> Vec3 {
    if forward.normalize().y.abs() < 0.99 {
        Vec3::Y
    } else {
        Vec3::Z
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn perspective_maps_near_and_far_to_zero_and_one() {
        let p = perspective(1.0, 1.0, 0.5, 10.0);
        let near = p * Vec4::new(0.0, 0.0, -0.5, 1.0);
        let far = p * Vec4::new(0.0, 0.0, -10.0, 1.0);
        assert!((near.z / near.w).abs() < 1e-6);
        assert!((far.z / far.w - 1.0).abs() < 1e-6);
        assert!((far.w - 10.0).abs() < 1e-6);
        let edge = p * Vec4::new(1.0, 1.0, -1.0, 1.0);
        assert!((edge.x / edge.w - 1.0).abs() < 1e-6 && (edge.y / edge.w - 1.0).abs() < 1e-6);
    }

    #[test]
    fn look_to_puts_the_eye_at_the_origin_looking_down_minus_z() {
        let eye = Vec3::new(1.0, 2.0, 3.0);
        let v = look_to(eye, Vec3::new(0.0, 0.0, -1.0), Vec3::Y);
        assert!(v.transform_point3(eye).length() < 1e-6);
        let ahead = v.transform_point3(eye + Vec3::new(0.0, 0.0, -2.0));
        assert!((ahead - Vec3::new(0.0, 0.0, -2.0)).length() < 1e-6);
        let v2 = look_to(eye, Vec3::X, Vec3::Y);
        let right = v2.transform_point3(eye + Vec3::Z);
        assert!((right - Vec3::X).length() < 1e-6);
    }

    #[test]
    fn orthographic_maps_the_box_to_ndc() {
        let o = orthographic(2.0, 3.0, 1.0, 5.0);
        let a = o * Vec4::new(2.0, -3.0, -1.0, 1.0);
        let b = o * Vec4::new(-2.0, 3.0, -5.0, 1.0);
        assert!((a - Vec4::new(1.0, -1.0, 0.0, 1.0)).length() < 1e-6);
        assert!((b - Vec4::new(-1.0, 1.0, 1.0, 1.0)).length() < 1e-6);
    }
}
