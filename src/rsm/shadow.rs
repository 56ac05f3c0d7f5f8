//! The shadow map: the RSM's depth plane used to decide whether a receiver sees the light.
//!
//! A receiver `x` with normal `n` is moved along its normal to
//! `x' = x + normal_offset * w * n`, which projects into texel `(i, j)` (nearest, no
//! filtering). It is lit when `depth(x') <= depth_p + bias`, with the slope-scaled bias of
//! [`ShadowSettings`]: `bias = (constant_bias + slope_bias * min(tan(theta), 100)) * w`,
//! where `theta` is the angle between `n` and the direction to the light and `w` the
//! texel's world width at the receiver ([`crate::rsm::frame::LightFrame::texel_width`]). With PCF the result
//! is the fraction of lit texels in the `(2 r + 1)^2` neighbourhood (texels outside the map
//! count as unlit). Receivers outside the map (outside a spot's cone, outside a
//! directional light's region, behind a spot) are unlit; a lookup point that the normal
//! offset moves outside the map reads the nearest edge texel.
//!
//! A point light's cube map: the face the receiver's direction from the light falls in,
//! with the same bias, normal offset and PCF; PCF taps that leave the face are re-projected
//! into the neighbouring face (see [`crate::rsm::cube`]'s `visibility`).

use glam::Vec3;

use crate::rsm::{MapKind, Rsm, cube};
use crate::settings::ShadowSettings;

/// The fraction in [0, 1] of the light that reaches receiver `x` with unit normal `n`;
/// `to_light` is the unit direction from `x` toward the light.
pub fn visibility(rsm: &Rsm, settings: &ShadowSettings, x: Vec3, n: Vec3, to_light: Vec3) -> f32 {
    let frame = &rsm.frame;
    if frame.kind == MapKind::Cube {
        return cube::visibility(rsm, settings, x, n, to_light);
    }
    let size = frame.size as i64;
    let inside = |x: Vec3| {
        let st = frame.project(x)?;
        let fi = (st.x * frame.size as f32).floor();
        let fj = (st.y * frame.size as f32).floor();
        (fi >= 0.0 && fj >= 0.0 && fi < size as f32 && fj < size as f32).then_some((fi, fj))
    };
    // The receiver itself decides whether it is inside the map; the offset lookup point
    // is clamped to the map's edge.
    if inside(x).is_none() {
        return 0.0;
    }
    let w = frame.texel_width(frame.depth(x)).abs();
    let x = x + n * (settings.normal_offset * w);
    let Some(st) = frame.project(x) else {
        return 0.0;
    };
    let clamp = |v: f32| ((v * frame.size as f32).floor() as i64).clamp(0, size - 1);
    let (ci, cj) = (clamp(st.x), clamp(st.y));
    let z = frame.depth(x);
    let cos = n.dot(to_light).clamp(1e-4, 1.0);
    let tan = ((1.0 - cos * cos).sqrt() / cos).min(100.0);
    let bias = (settings.constant_bias + settings.slope_bias * tan) * w;
    let r = i64::from(settings.pcf_radius);
    let mut lit = 0u32;
    for dj in -r..=r {
        for di in -r..=r {
            let (i, j) = (ci + di, cj + dj);
            if i < 0 || j < 0 || i >= size || j >= size {
                continue;
            }
            if z <= rsm.depth[(j * size + i) as usize] + bias {
                lit += 1;
            }
        }
    }
    let taps = (2 * r + 1) * (2 * r + 1);
    lit as f32 / taps as f32
}
