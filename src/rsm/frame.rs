//! The light's map: how world points project into the RSM, and what each texel subtends.
//!
//! Texel addressing (the same as the rasterizer's pixels): the map is `N x N` texels; texel
//! `(i, j)` has `j = 0` at the top; texture coordinates `(s, t)` run over `[0, 1]^2` with
//! `s = (ndc_x + 1) / 2` and `t = (1 - ndc_y) / 2`, so texel `(i, j)` covers
//! `[i/N, (i+1)/N] x [j/N, (j+1)/N]` and its centre is at `((i + 0.5)/N, (j + 0.5)/N)`.
//!
//! * Spot light: a perspective map from the light's position along its axis with a square
//!   field of view whose half-angle is the cutoff angle, so that the map covers the cone.
//!   On the plane at unit distance along the axis the map spans `[-tan a, tan a]^2`.
//! * Directional light: an orthographic map over a square region perpendicular to the
//!   light (the scene file's `region`, or fitted to the scene's bounds).
//! * Point light: a cube map ([`MapKind::Cube`]) of six faces, each a 90-degree perspective
//!   map of `N x N` texels ([`LightFrame::cube_face`], face order and orientation in
//!   [`crate::rsm::cube`]). A cube frame's texel `(i, j)` has `j` in `[0, 6 N)`: the faces
//!   stacked as one `N x 6N` strip, face `f = j / N` at row `j % N`, so that the row-major
//!   index `j N + i` is the face-major index of the RSM's planes.
//!
//! The light's view uses `up` = world `+y`, or world `+z` for a near-vertical light
//! ([`transform::default_up`]).

use glam::{Mat4, Vec2, Vec3, Vec4};
use rayon::prelude::*;

use crate::rsm::faces::{FACES, face_of};
use crate::scene::{Light, transform};

/// The kind of projection of a light's map.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MapKind {
    /// A perspective map (spot light). `tan_half` is the tangent of the map's half-angle.
    Perspective {
        /// Tangent of the half-angle of the square field of view.
        tan_half: f32,
    },
    /// An orthographic map (directional light). `size` is the region's side in metres.
    Orthographic {
        /// The side of the square region, metres.
        size: f32,
    },
    /// A cube map of six 90-degree perspective faces (point light); the frame's `view`,
    /// `projection`, `axis`, `right` and `up` are those of face 0 (`+X`); see
    /// [`LightFrame::cube_face`].
    Cube,
}

/// The geometry of a light's map.
#[derive(Clone, Debug, PartialEq)]
pub struct LightFrame {
    /// Perspective (spot), orthographic (directional) or cube (point).
    pub kind: MapKind,
    /// The map's side in texels, `N`.
    pub size: u32,
    /// The spot or point light's position, or a point on the directional map's near plane,
    /// metres.
    pub origin: Vec3,
    /// Unit axis of the map (the spot's axis, the directional light's travel direction).
    pub axis: Vec3,
    /// Unit vector along increasing `s` (texel column `i`).
    pub right: Vec3,
    /// Unit vector along decreasing `t` (up in the map's image).
    pub up: Vec3,
    /// World to light view matrix ([`transform::look_to`]).
    pub view: Mat4,
    /// Light view to clip matrix.
    pub projection: Mat4,
    /// `projection * view`.
    pub view_projection: Mat4,
    /// Near distance along the axis, metres.
    pub near: f32,
    /// Far distance along the axis, metres.
    pub far: f32,
}

impl LightFrame {
    /// The frame of `light`'s map of `size` texels for a scene whose bounds are `(lo, hi)`.
    pub fn new(light: &Light, bounds: (Vec3, Vec3), size: u32) -> LightFrame {
        LightFrame::with_near_limit(light, bounds, size, f32::INFINITY)
    }

    /// [`LightFrame::new`] with a spot or point light's near distance at most `near_limit`
    /// metres (it is `1e-4` of the bounds' diagonal otherwise): a light closer than that to
    /// a surface would clip the surface away. [`crate::rsm::Rsm::render`] passes half the
    /// light's distance to the nearest triangle.
    pub fn with_near_limit(
        light: &Light,
        bounds: (Vec3, Vec3),
        size: u32,
        near_limit: f32,
    ) -> LightFrame {
        let (lo, hi) = bounds;
        let corners: Vec<Vec3> = (0..8)
            .map(|k| {
                Vec3::new(
                    if k & 1 == 0 { lo.x } else { hi.x },
                    if k & 2 == 0 { lo.y } else { hi.y },
                    if k & 4 == 0 { lo.z } else { hi.z },
                )
            })
            .collect();
        let diagonal = (hi - lo).length().max(1e-3);
        match light {
            Light::Spot(spot) => {
                let axis = spot.direction.normalize();
                let up_hint = transform::default_up(axis);
                let view = transform::look_to(spot.position, axis, up_hint);
                let far_corner = corners
                    .iter()
                    .map(|c| (*c - spot.position).length())
                    .fold(0.0f32, f32::max);
                let near = (1e-4 * diagonal).min(near_limit);
                let far = far_corner * 1.01 + near;
                let tan_half = spot.cutoff_angle.tan();
                let projection = transform::perspective(tan_half, 1.0, near, far);
                let (right, up) = basis(&view);
                LightFrame {
                    kind: MapKind::Perspective { tan_half },
                    size,
                    origin: spot.position,
                    axis,
                    right,
                    up,
                    view,
                    projection,
                    view_projection: projection * view,
                    near,
                    far,
                }
            }
            Light::Point(point) => {
                let far_corner = corners
                    .iter()
                    .map(|c| (*c - point.position).length())
                    .fold(0.0f32, f32::max);
                let near = (1e-4 * diagonal).min(near_limit);
                let far = far_corner * 1.01 + near;
                let mut frame = face_frame(point.position, 0, size, near, far);
                frame.kind = MapKind::Cube;
                frame
            }
            Light::Directional(dir) => {
                let axis = dir.direction.normalize();
                let up_hint = transform::default_up(axis);
                let probe = transform::look_to(Vec3::ZERO, axis, up_hint);
                let (right, up) = basis(&probe);
                let along: Vec<f32> = corners.iter().map(|c| c.dot(axis)).collect();
                let d_min = along.iter().copied().fold(f32::INFINITY, f32::min);
                let d_max = along.iter().copied().fold(f32::NEG_INFINITY, f32::max);
                let margin = 1e-3 * diagonal;
                let (center, size_m) = match &dir.region {
                    Some(r) => (r.center, r.size),
                    None => {
                        let xs: Vec<f32> = corners.iter().map(|c| c.dot(right)).collect();
                        let ys: Vec<f32> = corners.iter().map(|c| c.dot(up)).collect();
                        let (x0, x1) = min_max(&xs);
                        let (y0, y1) = min_max(&ys);
                        let c = right * (0.5 * (x0 + x1)) + up * (0.5 * (y0 + y1));
                        (c, (x1 - x0).max(y1 - y0) * (1.0 + 1e-3) + 1e-6)
                    }
                };
                // The map's plane sits just in front of the scene along the light.
                let lateral = center - axis * center.dot(axis);
                let origin = lateral + axis * (d_min - margin);
                let near = 0.0;
                let far = d_max - d_min + 2.0 * margin;
                let view = transform::look_to(origin, axis, up_hint);
                let half = 0.5 * size_m;
                let projection = transform::orthographic(half, half, near, far);
                LightFrame {
                    kind: MapKind::Orthographic { size: size_m },
                    size,
                    origin,
                    axis,
                    right,
                    up,
                    view,
                    projection,
                    view_projection: projection * view,
                    near,
                    far,
                }
            }
        }
    }

    /// The texture coordinates `(s, t)` of world point `x` (outside `[0, 1]^2` when `x` is
    /// outside the map), or `None` when `x` has no projection (at or behind a spot light).
    /// A cube map has no single plane: `None` (see [`crate::rsm::cube::project`]).
    pub fn project(&self, x: Vec3) -> Option<Vec2> {
        if self.kind == MapKind::Cube {
            return None;
        }
        let c = self.view_projection * Vec4::new(x.x, x.y, x.z, 1.0);
        if c.w <= 0.0 || !c.is_finite() {
            return None;
        }
        let ndc = Vec2::new(c.x / c.w, c.y / c.w);
        Some(Vec2::new(0.5 * (ndc.x + 1.0), 0.5 * (1.0 - ndc.y)))
    }

    /// The linear depth of `x` along the map's axis from its origin, metres: the value the
    /// RSM's depth buffer stores. For a cube map, along the axis of the face that `x`'s
    /// direction from the light falls in (`rsm::faces::face_of`; 0 at the light).
    pub fn depth(&self, x: Vec3) -> f32 {
        let d = x - self.origin;
        if self.kind == MapKind::Cube {
            return face_of(d).map_or(0.0, |f| d.dot(FACES[f].axis));
        }
        d.dot(self.axis)
    }

    /// Face `f` (in `0..6`, taken modulo 6) of a cube map as a perspective frame of its own
    /// (90-degree field of view, `tan_half = 1`), with the cube's size, near and far
    /// distances; see `rsm::cube` for the faces' orientation. For a frame that is
    /// not a cube, a copy of the frame itself.
    pub fn cube_face(&self, f: usize) -> LightFrame {
        if self.kind != MapKind::Cube {
            return self.clone();
        }
        face_frame(self.origin, f % 6, self.size, self.near, self.far)
    }

    /// The world-space width of one texel at linear depth `depth`, metres (on the axis).
    pub fn texel_width(&self, depth: f32) -> f32 {
        match self.kind {
            MapKind::Perspective { tan_half } => 2.0 * tan_half * depth / self.size as f32,
            MapKind::Orthographic { size } => size / self.size as f32,
            MapKind::Cube => 2.0 * depth / self.size as f32,
        }
    }

    /// The unit direction from a spot light through the centre of texel `(i, j)` (or the
    /// axis for an orthographic map; for a cube map `j` is the strip row, see the module
    /// documentation).
    pub fn texel_direction(&self, i: u32, j: u32) -> Vec3 {
        match self.kind {
            MapKind::Cube => {
                let n = self.size.max(1);
                self.cube_face((j / n) as usize).texel_direction(i, j % n)
            }
            MapKind::Perspective { tan_half } => {
                let (u, v) = self.texel_centre_tangent(i, j, tan_half);
                (self.axis + self.right * u as f32 + self.up * v as f32).normalize()
            }
            MapKind::Orthographic { .. } => self.axis,
        }
    }

    /// The solid angle (sr) texel `(i, j)` subtends at a spot light, exact (see
    /// [`rectangle_solid_angle`]). Zero for an orthographic map. For a cube map `j` is the
    /// strip row (each face is a perspective map with `tan_half = 1`).
    pub fn texel_solid_angle(&self, i: u32, j: u32) -> f64 {
        match self.kind {
            MapKind::Cube => {
                let n = self.size.max(1);
                let face = LightFrame {
                    kind: MapKind::Perspective { tan_half: 1.0 },
                    ..self.clone()
                };
                face.texel_solid_angle(i, j % n)
            }
            MapKind::Perspective { tan_half } => {
                let t = f64::from(tan_half);
                let n = f64::from(self.size);
                let u0 = -t + 2.0 * t * f64::from(i) / n;
                let u1 = -t + 2.0 * t * f64::from(i + 1) / n;
                let v1 = t - 2.0 * t * f64::from(j) / n;
                let v0 = t - 2.0 * t * f64::from(j + 1) / n;
                rectangle_solid_angle(u0, u1, v0, v1)
            }
            MapKind::Orthographic { .. } => 0.0,
        }
    }

    /// The solid angles (sr) of every texel of a perspective map, row-major, equal to
    /// [`LightFrame::texel_solid_angle`] bit for bit, computed from the `(N + 1)^2` corner
    /// values of `F` (see [`rectangle_solid_angle`]) instead of four per texel. Empty for an
    /// orthographic map. For a cube map, `6 N^2` values, face-major: the six faces' texels
    /// subtend the same solid angles, so the face's `N^2` values repeat six times.
    pub fn texel_solid_angles(&self) -> Vec<f64> {
        let tan_half = match self.kind {
            MapKind::Perspective { tan_half } => tan_half,
            MapKind::Cube => {
                let face = LightFrame {
                    kind: MapKind::Perspective { tan_half: 1.0 },
                    ..self.clone()
                };
                return face.texel_solid_angles().repeat(6);
            }
            MapKind::Orthographic { .. } => return Vec::new(),
        };
        let t = f64::from(tan_half);
        let n = self.size as usize;
        let nf = f64::from(self.size);
        let u: Vec<f64> = (0..=n).map(|a| -t + 2.0 * t * a as f64 / nf).collect();
        let v: Vec<f64> = (0..=n).map(|b| t - 2.0 * t * b as f64 / nf).collect();
        let f = |u: f64, v: f64| (u * v / (1.0 + u * u + v * v).sqrt()).atan();
        let corners: Vec<f64> = (0..(n + 1) * (n + 1))
            .into_par_iter()
            .map(|k| f(u[k % (n + 1)], v[k / (n + 1)]))
            .collect();
        let c = |a: usize, b: usize| corners[b * (n + 1) + a];
        (0..n * n)
            .into_par_iter()
            .map(|k| {
                let (i, j) = (k % n, k / n);
                // As rectangle_solid_angle(u0, u1, v0, v1) with v1 the top edge (row j).
                c(i + 1, j) - c(i, j) - c(i + 1, j + 1) + c(i, j + 1)
            })
            .collect()
    }

    /// The area [m^2] of one texel perpendicular to a directional light. Zero for a
    /// perspective map.
    pub fn texel_area(&self) -> f64 {
        match self.kind {
            MapKind::Perspective { .. } | MapKind::Cube => 0.0,
            MapKind::Orthographic { size } => {
                let w = f64::from(size) / f64::from(self.size);
                w * w
            }
        }
    }

    fn texel_centre_tangent(&self, i: u32, j: u32, tan_half: f32) -> (f64, f64) {
        let t = f64::from(tan_half);
        let n = f64::from(self.size);
        (
            -t + 2.0 * t * (f64::from(i) + 0.5) / n,
            t - 2.0 * t * (f64::from(j) + 0.5) / n,
        )
    }
}

/// The solid angle (sr) that the rectangle `[u0, u1] x [v0, v1]` on the plane at unit
/// distance subtends at the origin:
/// `F(u1, v1) - F(u0, v1) - F(u1, v0) + F(u0, v0)` with
/// `F(u, v) = atan(u v / sqrt(1 + u^2 + v^2))`.
pub fn rectangle_solid_angle(u0: f64, u1: f64, v0: f64, v1: f64) -> f64 {
    let f = |u: f64, v: f64| (u * v / (1.0 + u * u + v * v).sqrt()).atan();
    f(u1, v1) - f(u0, v1) - f(u1, v0) + f(u0, v0)
}

fn basis(view: &Mat4) -> (Vec3, Vec3) {
    // Rows of the view's rotation are the view axes in world space.
    let right = Vec3::new(view.x_axis.x, view.y_axis.x, view.z_axis.x);
    let up = Vec3::new(view.x_axis.y, view.y_axis.y, view.z_axis.y);
    (right, up)
}

fn min_max(v: &[f32]) -> (f32, f32) {
    v.iter()
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        })
}

/// The perspective frame of face `f` (in `0..6`) of a cube at `origin` with `size` texels
/// per side and the given near and far distances (metres).
pub fn face_frame(origin: Vec3, f: usize, size: u32, near: f32, far: f32) -> LightFrame {
    let face = &FACES[f % 6];
    let (s, u, a) = (face.s, -face.t, face.axis);
    let view = Mat4::from_cols(
        Vec4::new(s.x, u.x, -a.x, 0.0),
        Vec4::new(s.y, u.y, -a.y, 0.0),
        Vec4::new(s.z, u.z, -a.z, 0.0),
        Vec4::new(-s.dot(origin), -u.dot(origin), a.dot(origin), 1.0),
    );
    let projection = transform::perspective(1.0, 1.0, near, far);
    LightFrame {
        kind: MapKind::Perspective { tan_half: 1.0 },
        size,
        origin,
        axis: a,
        right: s,
        up: u,
        view,
        projection,
        view_projection: projection * view,
        near,
        far,
    }
}
