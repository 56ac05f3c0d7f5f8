//! Tests of the software rasterizer against analytic answers: exact coverage, the depth
//! test, perspective-correct attributes, near-plane clipping, orthographic views, normal
//! orientation and thread-count independence.

use glam::{DMat4, DVec3, DVec4, Mat4, Vec3};
use rsm_reference::raster::{NO_TRIANGLE, SurfaceBuffer, Viewpoint, coverage_count, rasterize};
use rsm_reference::scene::{Material, Triangle, transform};

/// A deterministic hash to `[0, 1)` (splitmix64), for jitter without a random crate.
fn hash01(seed: u64) -> f32 {
    let mut z = seed.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^= z >> 31;
    (z >> 40) as f32 / (1u64 << 24) as f32
}

fn materials() -> Vec<Material> {
    vec![
        Material {
            name: "grey".into(),
            albedo: Vec3::splat(0.5),
        },
        Material {
            name: "red".into(),
            albedo: Vec3::new(0.8, 0.1, 0.1),
        },
    ]
}

/// A triangle with the face normal (counter-clockwise) at every vertex.
fn triangle(p: [Vec3; 3], material: u32) -> Triangle {
    let n = (p[1] - p[0]).cross(p[2] - p[0]).normalize();
    Triangle {
        positions: p,
        normals: [n; 3],
        material,
    }
}

/// A perspective camera's view-projection matrix.
fn perspective_camera(
    eye: Vec3,
    target: Vec3,
    fov_y_degrees: f32,
    width: u32,
    height: u32,
    near: f32,
    far: f32,
) -> Mat4 {
    let view = transform::look_to(eye, (target - eye).normalize(), Vec3::Y);
    let tan_half = (0.5 * fov_y_degrees.to_radians()).tan();
    let proj = transform::perspective(tan_half, width as f32 / height as f32, near, far);
    proj * view
}

/// NDC of the centre of pixel `(i, j)`, plus an offset in pixels.
fn ndc(i: u32, j: u32, width: u32, height: u32, offset: (f64, f64)) -> (f64, f64) {
    (
        2.0 * (i as f64 + 0.5 + offset.0) / width as f64 - 1.0,
        1.0 - 2.0 * (j as f64 + 0.5 + offset.1) / height as f64,
    )
}

/// The world-space ray through an NDC point: its points at NDC depth 0 and 1 (`f64`).
fn ray(inverse: &DMat4, x: f64, y: f64) -> (DVec3, DVec3) {
    let a = *inverse * DVec4::new(x, y, 0.0, 1.0);
    let b = *inverse * DVec4::new(x, y, 1.0, 1.0);
    (a.truncate() / a.w, b.truncate() / b.w)
}

/// Where the segment `near -> far` crosses the triangle, as the parameter `t` in [0, 1]
/// along it (Möller–Trumbore in `f64`, two-sided); `None` if it misses.
fn segment_hits(near: DVec3, far: DVec3, tri: &Triangle) -> Option<f64> {
    let [p0, p1, p2] = tri.positions.map(|p| p.as_dvec3());
    let d = far - near;
    let e1 = p1 - p0;
    let e2 = p2 - p0;
    let h = d.cross(e2);
    let det = e1.dot(h);
    if det == 0.0 {
        return None;
    }
    let s = near - p0;
    let u = s.dot(h) / det;
    let q = s.cross(e1);
    let v = d.dot(q) / det;
    let t = e2.dot(q) / det;
    (u >= 0.0 && v >= 0.0 && u + v <= 1.0 && (0.0..=1.0).contains(&t)).then_some(t)
}

fn covered(buffer: &SurfaceBuffer) -> usize {
    buffer
        .triangle
        .iter()
        .filter(|&&t| t != NO_TRIANGLE)
        .count()
}

/// A grid of `nx` x `ny` quads (two triangles each) in the plane `z = z0`, spanning
/// `[-sx, sx] x [-sy, sy]`, with interior vertices jittered by up to 0.225 of a cell (below 1/4, so
/// every quad stays convex and its two triangles do not overlap).
fn jittered_grid(nx: u32, ny: u32, sx: f32, sy: f32, z0: f32, seed: u64) -> Vec<Triangle> {
    let vertex = |a: u32, b: u32| {
        let (mut u, mut v) = (a as f32, b as f32);
        if a > 0 && a < nx {
            u += 0.45 * (hash01(seed ^ (a as u64 * 7919 + b as u64 * 104_729)) - 0.5);
        }
        if b > 0 && b < ny {
            v += 0.45 * (hash01(seed ^ (a as u64 * 15_485_863 + b as u64 * 32_452_843)) - 0.5);
        }
        Vec3::new(
            -sx + 2.0 * sx * u / nx as f32,
            -sy + 2.0 * sy * v / ny as f32,
            z0,
        )
    };
    let mut tris = Vec::new();
    for b in 0..ny {
        for a in 0..nx {
            let (p00, p10, p01, p11) = (
                vertex(a, b),
                vertex(a + 1, b),
                vertex(a, b + 1),
                vertex(a + 1, b + 1),
            );
            // Alternate the diagonal and the winding, to exercise every edge direction.
            if (a + b) % 2 == 0 {
                tris.push(triangle([p00, p10, p11], 0));
                tris.push(triangle([p00, p01, p11], 0));
            } else {
                tris.push(triangle([p10, p01, p00], 0));
                tris.push(triangle([p10, p11, p01], 0));
            }
        }
    }
    tris
}

#[test]
fn a_jittered_grid_covers_every_pixel_exactly_once() {
    // 40 x 30 quads filling the screen of an orthographic and a perspective view, with the
    // border vertices outside the screen. 333 x 250 is not a multiple of the band height.
    let (w, h) = (333, 250);
    let ortho = transform::orthographic(1.0, 0.75, 0.1, 10.0)
        * transform::look_to(Vec3::new(0.0, 0.0, 1.0), -Vec3::Z, Vec3::Y);
    let persp = perspective_camera(
        Vec3::new(0.3, -0.2, 4.0),
        Vec3::new(0.5, 0.1, 0.0),
        40.0,
        w,
        h,
        0.1,
        100.0,
    );
    for (name, vp, sx, sy) in [
        ("ortho", ortho, 1.05, 0.8),
        ("perspective", persp, 3.5, 3.0),
    ] {
        for seed in 0..3 {
            let tris = jittered_grid(40, 30, sx, sy, 0.0, seed);
            let count = coverage_count(&tris, vp, w, h);
            let wrong: Vec<_> = count
                .iter()
                .enumerate()
                .filter(|(_, c)| **c != 1)
                .map(|(o, c)| (o as u32 % w, o as u32 / w, *c))
                .collect();
            assert!(
                wrong.is_empty(),
                "{name}, seed {seed}: pixels (i, j, count) {:?}",
                &wrong[..wrong.len().min(10)]
            );
            // And the depth-tested buffer sees a triangle everywhere.
            let buffer = rasterize(&tris, &materials(), vp, Viewpoint::Point(Vec3::ZERO), w, h);
            assert_eq!(covered(&buffer), (w * h) as usize);
        }
    }
}

#[test]
fn a_floor_clipped_by_the_near_plane_stays_watertight() {
    // A floor that extends behind the camera: its triangles cross the near plane and are
    // clipped into fans. Every pixel is covered at most once, and all below the horizon
    // (with a margin for the far plane) are covered.
    let (w, h) = (200, 160);
    let vp = perspective_camera(
        Vec3::new(0.0, 1.0, 0.0),
        Vec3::new(0.2, 0.6, -5.0),
        70.0,
        w,
        h,
        0.05,
        500.0,
    );
    let mut tris = jittered_grid(37, 23, 20.0, 20.0, 0.0, 7);
    for t in &mut tris {
        // Lay the grid (in the xy plane) down as the floor y = 0.
        for p in &mut t.positions {
            *p = Vec3::new(p.x, 0.0, p.y);
        }
    }
    let count = coverage_count(&tris, vp, w, h);
    let inverse = vp.as_dmat4().inverse();
    let mut below = 0;
    for j in 0..h {
        for i in 0..w {
            let c = count[(j * w + i) as usize];
            assert!(c <= 1, "pixel ({i}, {j}) covered {c} times");
            let (x, y) = ndc(i, j, w, h, (0.0, 0.0));
            let (a, b) = ray(&inverse, x, y);
            // The ray hits the floor well inside the grid: y falls to 0 at t < 0.5.
            let t = a.y / (a.y - b.y);
            let hit = a + (b - a) * t;
            if t > 0.0 && t < 0.5 && hit.x.abs() < 15.0 && hit.z.abs() < 15.0 {
                below += 1;
                assert_eq!(c, 1, "pixel ({i}, {j}) below the horizon not covered");
            }
        }
    }
    assert!(below > (w * h / 4) as usize);
}

#[test]
fn the_nearest_triangle_wins_in_any_order_and_ties_go_to_the_smaller_index() {
    let (w, h) = (64, 48);
    let eye = Vec3::new(0.0, 0.0, 5.0);
    let vp = perspective_camera(eye, Vec3::ZERO, 45.0, w, h, 0.1, 50.0);
    let near = triangle(
        [
            Vec3::new(-1.0, -1.0, 1.0),
            Vec3::new(1.5, -1.0, 1.0),
            Vec3::new(0.0, 1.5, 1.0),
        ],
        1,
    );
    let far = triangle(
        [
            Vec3::new(-2.0, -2.0, -1.0),
            Vec3::new(2.0, -2.0, -1.0),
            Vec3::new(0.0, 2.0, -1.0),
        ],
        0,
    );
    // Interpenetrating: tilted through both.
    let tilted = triangle(
        [
            Vec3::new(-2.0, 0.0, -2.0),
            Vec3::new(2.0, 0.0, -2.0),
            Vec3::new(0.0, 0.2, 3.0),
        ],
        0,
    );
    let scenes = [
        vec![near, far, tilted],
        vec![far, tilted, near],
        vec![tilted, near, far],
    ];
    let buffers: Vec<_> = scenes
        .iter()
        .map(|s| rasterize(s, &materials(), vp, Viewpoint::Point(eye), w, h))
        .collect();
    let inverse = vp.as_dmat4().inverse();
    for (scene, buffer) in scenes.iter().zip(&buffers) {
        for j in 0..h {
            for i in 0..w {
                let o = buffer.index(i, j);
                // The analytic nearest hit through the pixel centre.
                let (x, y) = ndc(i, j, w, h, (0.0, 0.0));
                let (a, b) = ray(&inverse, x, y);
                let hits: Vec<(f64, usize)> = scene
                    .iter()
                    .enumerate()
                    .filter_map(|(k, t)| segment_hits(a, b, t).map(|s| (s, k)))
                    .collect();
                let ambiguous = [(0.01, 0.0), (-0.01, 0.0), (0.0, 0.01), (0.0, -0.01)]
                    .iter()
                    .any(|&off| {
                        let (x, y) = ndc(i, j, w, h, off);
                        let (a, b) = ray(&inverse, x, y);
                        let mut h2: Vec<(f64, usize)> = scene
                            .iter()
                            .enumerate()
                            .filter_map(|(k, t)| segment_hits(a, b, t).map(|s| (s, k)))
                            .collect();
                        h2.sort_by(|p, q| p.0.total_cmp(&q.0));
                        let mut h1 = hits.clone();
                        h1.sort_by(|p, q| p.0.total_cmp(&q.0));
                        h1.first().map(|p| p.1) != h2.first().map(|p| p.1)
                    });
                if ambiguous {
                    continue;
                }
                let nearest = hits.iter().min_by(|p, q| p.0.total_cmp(&q.0));
                match nearest {
                    None => assert_eq!(buffer.triangle[o], NO_TRIANGLE),
                    Some(&(_, k)) => {
                        assert_eq!(buffer.triangle[o], k as u32, "pixel ({i}, {j})");
                        assert_eq!(
                            buffer.albedo[o],
                            materials()[scene[k].material as usize].albedo
                        );
                    }
                }
            }
        }
    }
    // The same surfaces win whatever the order: compare positions across the three.
    for o in 0..(w * h) as usize {
        assert_eq!(buffers[0].position[o], buffers[1].position[o]);
        assert_eq!(buffers[0].position[o], buffers[2].position[o]);
        assert_eq!(buffers[0].ndc_depth[o], buffers[1].ndc_depth[o]);
    }
    // Identical, coplanar triangles tie exactly: the smaller index wins, in any order.
    let twin = triangle(
        [
            Vec3::new(-1.0, -1.0, 0.0),
            Vec3::new(1.0, -1.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
        ],
        0,
    );
    let mut other = twin;
    other.material = 1;
    for scene in [vec![twin, other], vec![other, twin]] {
        let b = rasterize(&scene, &materials(), vp, Viewpoint::Point(eye), w, h);
        assert!(covered(&b) > 100);
        assert!(b.triangle.iter().all(|&t| t == 0 || t == NO_TRIANGLE));
    }
}

#[test]
fn positions_are_perspective_correct() {
    // A large plane, steeply tilted, seen in perspective: the stored position at every
    // covered pixel is the intersection of the pixel-centre ray with the plane.
    //
    // Tolerance: the rasterizer computes the ray's barycentric coordinates in f64 from the
    // same (f32) matrix the test inverts in f64, so both agree to ~1e-12 relative; what is
    // left is the final rounding of the position to f32, half an ulp of the coordinates
    // (|p| < 16 here: 2^-20 = 9.5e-7 m). We allow 4 ulps of the scene extent, 4 * 2^-19 m.
    // Affine (screen-linear) interpolation would be off by up to metres here.
    let (w, h) = (160, 120);
    let eye = Vec3::new(0.5, 2.0, 6.0);
    let vp = perspective_camera(eye, Vec3::new(0.0, 0.0, -3.0), 60.0, w, h, 0.1, 100.0);
    let corners = [
        Vec3::new(-8.0, -1.0, 4.0),
        Vec3::new(8.0, -1.0, 4.0),
        Vec3::new(8.0, 3.0, -14.0),
        Vec3::new(-8.0, 3.0, -14.0),
    ];
    let tris = vec![
        triangle([corners[0], corners[1], corners[2]], 0),
        triangle([corners[0], corners[2], corners[3]], 0),
    ];
    let buffer = rasterize(&tris, &materials(), vp, Viewpoint::Point(eye), w, h);
    assert!(covered(&buffer) > (w * h / 2) as usize);
    let inverse = vp.as_dmat4().inverse();
    let n = tris[0].cross().as_dvec3().normalize();
    let d = n.dot(corners[0].as_dvec3());
    let tolerance = 4.0 * f64::powi(2.0, -19);
    let mut worst = 0.0f64;
    let mut worst_depth = 0.0f64;
    for j in 0..h {
        for i in 0..w {
            let o = buffer.index(i, j);
            if buffer.triangle[o] == NO_TRIANGLE {
                continue;
            }
            let (x, y) = ndc(i, j, w, h, (0.0, 0.0));
            let (a, b) = ray(&inverse, x, y);
            let t = (d - n.dot(a)) / n.dot(b - a);
            let expected = a + (b - a) * t;
            let error = (buffer.position[o].as_dvec3() - expected).length();
            worst = worst.max(error);
            assert!(error <= tolerance, "pixel ({i}, {j}): error {error} m");
            // NDC depth is interpolated from snapped vertices: exact up to the snapping
            // (1/512 pixel) times the depth gradient, far below 1e-4 here.
            let clip = vp.as_dmat4() * DVec4::from((expected, 1.0));
            worst_depth = worst_depth.max((buffer.ndc_depth[o] as f64 - clip.z / clip.w).abs());
            // The normal is the plane's, facing the eye.
            let normal = buffer.normal[o].as_dvec3();
            assert!((normal.dot(n).abs() - 1.0).abs() < 1e-6);
            assert!(normal.dot(eye.as_dvec3() - expected) > 0.0);
        }
    }
    assert!(worst_depth < 1e-4, "depth error {worst_depth}");
    eprintln!("worst position error {worst:e} m, depth error {worst_depth:e}");
}

/// Compares coverage with an analytic ray-triangle test beyond the near plane (and before
/// the far plane); pixels whose centre is within 0.01 pixel of the visible region's
/// boundary may differ. Returns the number of covered pixels.
fn check_coverage_against_rays(tris: &[Triangle], vp: Mat4, w: u32, h: u32) -> usize {
    let buffer = rasterize(tris, &materials(), vp, Viewpoint::Point(Vec3::ZERO), w, h);
    let inverse = vp.as_dmat4().inverse();
    let hit = |i: u32, j: u32, off: (f64, f64)| {
        let (x, y) = ndc(i, j, w, h, off);
        // The segment between the near and the far plane along this pixel's ray.
        let (a, b) = ray(&inverse, x, y);
        tris.iter().any(|t| segment_hits(a, b, t).is_some())
    };
    let mut differing = 0;
    for j in 0..h {
        for i in 0..w {
            let expected = hit(i, j, (0.0, 0.0));
            let got = buffer.triangle[buffer.index(i, j)] != NO_TRIANGLE;
            if got != expected {
                let e = 0.01;
                let near_edge = [
                    (e, 0.0),
                    (-e, 0.0),
                    (0.0, e),
                    (0.0, -e),
                    (e, e),
                    (-e, -e),
                    (e, -e),
                    (-e, e),
                ]
                .iter()
                .any(|&off| hit(i, j, off) != expected);
                assert!(
                    near_edge,
                    "pixel ({i}, {j}): covered {got}, expected {expected}"
                );
                differing += 1;
            }
        }
    }
    assert!(differing <= 4, "{differing} pixels on edges differ");
    covered(&buffer)
}

#[test]
fn triangles_crossing_the_near_plane_are_clipped_not_dropped() {
    let (w, h) = (128, 96);
    let eye = Vec3::ZERO;
    let near = 0.5;
    let vp = perspective_camera(eye, -Vec3::Z, 60.0, w, h, near, 30.0);
    // One vertex behind the eye, two in front; and two behind (one beside the eye, inside
    // the near distance), one in front. Both cut the near plane through the view.
    let one_behind = triangle(
        [
            Vec3::new(-0.3, -0.4, 2.0),
            Vec3::new(1.5, -0.5, -4.0),
            Vec3::new(-1.0, 1.2, -5.0),
        ],
        0,
    );
    let two_behind = triangle(
        [
            Vec3::new(0.2, 0.1, -0.2),
            Vec3::new(-2.0, 0.3, 1.0),
            Vec3::new(0.5, -0.6, -3.0),
        ],
        0,
    );
    // Crossing both the near and the far plane.
    let long = triangle(
        [
            Vec3::new(-0.5, -0.3, 1.0),
            Vec3::new(20.0, -10.0, -60.0),
            Vec3::new(-15.0, 18.0, -60.0),
        ],
        0,
    );
    for tri in [one_behind, two_behind, long] {
        let n = check_coverage_against_rays(&[tri], vp, w, h);
        eprintln!("{n} pixels covered");
        assert!(n > 200, "only {n} pixels covered");
    }
}

#[test]
fn orthographic_views_work() {
    let (w, h) = (96, 80);
    let forward = Vec3::new(0.3, -1.0, -0.2).normalize();
    let centre = Vec3::new(0.0, 0.0, 0.0);
    let eye = centre - forward * 10.0;
    let vp = transform::orthographic(3.0, 2.5, 1.0, 20.0)
        * transform::look_to(eye, forward, transform::default_up(forward));
    let tris = vec![
        triangle(
            [
                Vec3::new(-2.0, 0.0, -2.0),
                Vec3::new(2.0, 0.5, -1.0),
                Vec3::new(0.0, -0.5, 2.0),
            ],
            0,
        ),
        // Reversed winding, crossing the far plane (below, 20 m along the view).
        triangle(
            [
                Vec3::new(-1.0, -30.0, 1.0),
                Vec3::new(2.0, 1.0, 2.0),
                Vec3::new(-2.0, 1.0, 2.0),
            ],
            1,
        ),
    ];
    check_coverage_against_rays(&tris, vp, w, h);
    let buffer = rasterize(&tris, &materials(), vp, Viewpoint::Direction(forward), w, h);
    let inverse = vp.as_dmat4().inverse();
    let mut seen = 0;
    for j in 0..h {
        for i in 0..w {
            let o = buffer.index(i, j);
            let Some(tri) = tris.get(buffer.triangle[o] as usize) else {
                continue;
            };
            seen += 1;
            let n = tri.cross().as_dvec3().normalize();
            let d = n.dot(tri.positions[0].as_dvec3());
            let (x, y) = ndc(i, j, w, h, (0.0, 0.0));
            let (a, b) = ray(&inverse, x, y);
            let expected = a + (b - a) * ((d - n.dot(a)) / n.dot(b - a));
            assert!((buffer.position[o].as_dvec3() - expected).length() < 1e-5);
            assert!(buffer.normal[o].dot(-forward) > 0.0);
        }
    }
    assert!(seen > 500);
}

#[test]
fn normals_face_the_viewpoint_for_both_windings() {
    let (w, h) = (48, 48);
    let p = [
        Vec3::new(-1.0, -1.0, 0.3),
        Vec3::new(1.0, -0.8, -0.2),
        Vec3::new(0.1, 1.0, 0.0),
    ];
    let ccw = triangle(p, 0);
    let cw = triangle([p[0], p[2], p[1]], 0);
    // Tilted shading normals, different at each vertex.
    let mut odd = ccw;
    odd.normals = [Vec3::X, Vec3::Y, -Vec3::X].map(|t| (ccw.normals[0] + 0.3 * t).normalize());
    for eye in [Vec3::new(0.2, 0.3, 4.0), Vec3::new(-0.3, 0.1, -4.0)] {
        let vp = perspective_camera(eye, Vec3::ZERO, 50.0, w, h, 0.1, 20.0);
        for tri in [ccw, cw, odd] {
            let b = rasterize(&[tri], &materials(), vp, Viewpoint::Point(eye), w, h);
            assert!(covered(&b) > 300);
            for o in 0..b.triangle.len() {
                if b.triangle[o] == NO_TRIANGLE {
                    assert_eq!(b.normal[o], Vec3::ZERO);
                    assert_eq!(b.ndc_depth[o], 1.0);
                    continue;
                }
                let n = b.normal[o];
                assert!((n.length() - 1.0).abs() < 1e-5);
                assert!(n.dot(eye - b.position[o]) > 0.0, "eye {eye}, normal {n}");
            }
        }
        // Orthographic, along the same direction.
        let forward = (Vec3::ZERO - eye).normalize();
        let vp = transform::orthographic(2.0, 2.0, 0.5, 10.0)
            * transform::look_to(eye, forward, Vec3::Y);
        for tri in [ccw, cw, odd] {
            let b = rasterize(
                &[tri],
                &materials(),
                vp,
                Viewpoint::Direction(forward),
                w,
                h,
            );
            assert!(covered(&b) > 150);
            for o in 0..b.triangle.len() {
                if b.triangle[o] != NO_TRIANGLE {
                    assert!(b.normal[o].dot(-forward) > 0.0);
                }
            }
        }
    }
}

/// A soup of random triangles: small and large, some crossing the near plane, some with
/// non-finite or huge coordinates, and an out-of-range material.
fn random_soup(n: u64) -> Vec<Triangle> {
    let mut tris = Vec::new();
    for k in 0..n {
        let r = |c: u64| hash01(k * 16 + c);
        let centre = Vec3::new(8.0 * r(0) - 4.0, 6.0 * r(1) - 3.0, -12.0 * r(2) + 3.0);
        let size = if r(3) < 0.9 { 0.3 } else { 4.0 };
        let p = [4, 7, 10]
            .map(|c| centre + size * Vec3::new(r(c) - 0.5, r(c + 1) - 0.5, r(c + 2) - 0.5));
        let mut t = triangle(p, (k % 3) as u32);
        if t.normals[0].is_nan() {
            t.normals = [Vec3::Z; 3];
        }
        tris.push(t);
    }
    tris[3].positions[1].x = f32::NAN;
    tris[5].positions[2].y = f32::INFINITY;
    tris[7].positions[0] = Vec3::splat(3e38);
    tris[9].positions = [
        Vec3::new(1e20, 0.0, -1.0),
        Vec3::new(-1e20, 1e20, -1.0),
        Vec3::new(0.0, -1e20, -2.0),
    ];
    tris
}

fn assert_bit_identical(a: &SurfaceBuffer, b: &SurfaceBuffer) {
    assert_eq!(a.triangle, b.triangle);
    let bits = |v: &[Vec3]| {
        v.iter()
            .flat_map(|p| p.to_array().map(f32::to_bits))
            .collect::<Vec<_>>()
    };
    assert_eq!(
        a.ndc_depth.iter().map(|z| z.to_bits()).collect::<Vec<_>>(),
        b.ndc_depth.iter().map(|z| z.to_bits()).collect::<Vec<_>>()
    );
    assert_eq!(bits(&a.position), bits(&b.position));
    assert_eq!(bits(&a.normal), bits(&b.normal));
    assert_eq!(bits(&a.albedo), bits(&b.albedo));
}

#[test]
fn output_is_bit_identical_for_any_thread_count() -> Result<(), Box<dyn std::error::Error>> {
    // More than one setup chunk (4096 triangles) and many bands.
    let tris = random_soup(20_000);
    let eye = Vec3::new(0.0, 0.0, 4.0);
    let (w, h) = (301, 203);
    let vp = perspective_camera(eye, Vec3::new(0.0, 0.0, -1.0), 70.0, w, h, 0.2, 40.0);
    let run = |n: usize| -> Result<_, Box<dyn std::error::Error>> {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(n).build()?;
        Ok(pool.install(|| {
            (
                rasterize(&tris, &materials(), vp, Viewpoint::Point(eye), w, h),
                coverage_count(&tris, vp, w, h),
            )
        }))
    };
    let (one, count_one) = run(1)?;
    let (two, count_two) = run(2)?;
    let (three, _) = run(3)?;
    assert!(covered(&one) > (w * h / 2) as usize);
    assert_bit_identical(&one, &two);
    assert_bit_identical(&one, &three);
    assert_eq!(count_one, count_two);
    // Reversing the input order changes only which index each surface has.
    let reversed: Vec<Triangle> = tris.iter().rev().copied().collect();
    let back = rasterize(&reversed, &materials(), vp, Viewpoint::Point(eye), w, h);
    let n = tris.len() as u32;
    for o in 0..one.triangle.len() {
        let t = back.triangle[o];
        let t = if t == NO_TRIANGLE { t } else { n - 1 - t };
        if t != one.triangle[o] {
            // Only where two triangles tie exactly in depth.
            assert_eq!(one.ndc_depth[o], back.ndc_depth[o]);
        }
    }
    Ok(())
}

#[test]
fn degenerate_inputs_do_not_panic() {
    let tris = random_soup(200);
    let vp = perspective_camera(
        Vec3::new(0.0, 0.0, 4.0),
        Vec3::ZERO,
        60.0,
        32,
        32,
        0.1,
        10.0,
    );
    for (w, h) in [(0, 0), (0, 7), (7, 0), (1, 1), (1, 300), (300, 1)] {
        let b = rasterize(&tris, &[], vp, Viewpoint::Point(Vec3::ZERO), w, h);
        assert_eq!(b.triangle.len(), (w * h) as usize);
        // No materials: zero albedo, no panic.
        assert!(b.albedo.iter().all(|a| *a == Vec3::ZERO));
        assert!(b.position.iter().all(|p| p.is_finite()));
    }
    // Degenerate matrices: all zero, NaN, and one mapping everything to w = 0.
    let flat = Mat4::from_cols_array(&[
        1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
    ]);
    for m in [Mat4::ZERO, Mat4::NAN, flat, Mat4::IDENTITY * 1e30] {
        let b = rasterize(
            &tris,
            &materials(),
            m,
            Viewpoint::Direction(Vec3::Z),
            16,
            16,
        );
        assert!(b.ndc_depth.iter().all(|z| (0.0..=1.0).contains(z)));
        let _ = coverage_count(&tris, m, 16, 16);
    }
    // Zero-area triangles (after snapping) produce nothing.
    let sliver = triangle(
        [
            Vec3::new(-1.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(0.0, 0.0, 0.0),
        ],
        0,
    );
    let b = rasterize(
        &[Triangle {
            normals: [Vec3::Y; 3],
            ..sliver
        }],
        &materials(),
        vp,
        Viewpoint::Point(Vec3::ZERO),
        32,
        32,
    );
    assert_eq!(covered(&b), 0);
}
