//! The BVH: closest hits and occlusion against a brute-force loop over all triangles, hit
//! ids that name the original triangles, and the closed-room regression of obvhs 0.4.0's
//! Morton codes.

mod common;

use glam::{DVec3, Vec3};
use rsm_reference::scene::generate::closed_room;
use rsm_reference::scene::{Triangle, file};
use rsm_reference::testing::BuildOptions;
use rsm_reference::testing::uniform_f32;
use rsm_reference::trace::SceneBvh;

/// A uniform unit direction from two uniforms.
fn sphere_dir(u1: f32, u2: f32) -> Vec3 {
    let z = 1.0 - 2.0 * u1;
    let r = (1.0 - z * z).max(0.0).sqrt();
    let phi = 2.0 * std::f32::consts::PI * u2;
    Vec3::new(r * phi.cos(), r * phi.sin(), z)
}

/// Random rays with origins uniform in the (slightly enlarged) bounds of `tris`.
fn random_rays(tris: &[Triangle], n: u64, seed: u64) -> Vec<(Vec3, Vec3)> {
    let mut lo = Vec3::splat(f32::INFINITY);
    let mut hi = Vec3::splat(f32::NEG_INFINITY);
    for t in tris {
        for p in t.positions {
            lo = lo.min(p);
            hi = hi.max(p);
        }
    }
    let pad = (hi - lo) * 0.1;
    let (lo, hi) = (lo - pad, hi + pad);
    (0..n)
        .map(|k| {
            let u = |s| uniform_f32(seed, s, k);
            let o = lo + (hi - lo) * Vec3::new(u(0), u(1), u(2));
            (o, sphere_dir(u(3), u(4)))
        })
        .collect()
}

/// A soup of random, intersecting triangles of very different sizes.
fn triangle_soup(n: u64) -> Vec<Triangle> {
    (0..n)
        .map(|k| {
            let u = |s| uniform_f32(99, s, k);
            let c = Vec3::new(u(0), u(1), u(2)) * 4.0 - 2.0;
            let size = 0.01 + 0.5 * u(3) * u(3);
            let p = [0u64, 1, 2].map(|v| {
                c + sphere_dir(uniform_f32(7, 2 * v, k), uniform_f32(7, 2 * v + 1, k)) * size
            });
            let n = (p[1] - p[0]).cross(p[2] - p[0]).normalize_or_zero();
            Triangle {
                positions: p,
                normals: [n; 3],
                material: 0,
            }
        })
        .filter(|t| t.area() > 1e-8)
        .collect()
}

/// Closest hits and occlusion of the BVH equal the brute-force loop's for every ray.
fn check_against_brute_force(tris: &[Triangle], rays: u64, seed: u64) {
    let bvh = SceneBvh::new(tris);
    let mut hits = 0;
    for (k, (o, d)) in random_rays(tris, rays, seed).into_iter().enumerate() {
        let fast = bvh.closest_hit(o, d, 0.0, f32::INFINITY);
        let slow = bvh.closest_hit_brute_force(o, d, 0.0, f32::INFINITY);
        match (fast, slow) {
            (None, None) => {}
            (Some(f), Some(s)) => {
                hits += 1;
                // The same test on the same triangle gives the same bits; two triangles at
                // exactly the same distance (a shared edge) may be found in either order.
                assert_eq!(f.t, s.t, "ray {k}: distance");
                if f.triangle == s.triangle {
                    assert_eq!(f.barycentric, s.barycentric, "ray {k}: barycentrics");
                }
            }
            (f, s) => panic!("ray {k} from {o} along {d}: bvh {f:?}, brute force {s:?}"),
        }
        // A segment of half the way to the first hit is free; beyond it, blocked.
        let t_hit = slow.map_or(10.0, |h| h.t);
        for t_max in [0.5 * t_hit, 2.0 * t_hit] {
            assert_eq!(
                bvh.occluded(o, d, 0.0, t_max),
                bvh.occluded_brute_force(o, d, 0.0, t_max),
                "ray {k}: occlusion up to {t_max}"
            );
        }
    }
    assert!(hits > rays as usize / 10, "enough rays hit ({hits})");
}

#[test]
fn closest_hits_equal_brute_force_on_the_cornell_box() {
    let (scene, _) = file::builtin_cornell().expect("built-in scene");
    check_against_brute_force(&scene.triangles, 5000, 1);
}

#[test]
fn closest_hits_equal_brute_force_on_a_triangle_soup() {
    check_against_brute_force(&triangle_soup(3000), 3000, 2);
}

#[test]
fn closest_hits_equal_brute_force_in_a_closed_room() {
    // Rays start inside the room, so every one hits: the brute-force twin of the case that
    // the Morton work-around changes.
    let scene = closed_room(3000);
    check_against_brute_force(&scene.triangles, 3000, 3);
}

#[test]
fn hits_name_the_original_triangle_and_its_barycentrics() {
    let (scene, _) = file::builtin_cornell().expect("built-in scene");
    let bvh = SceneBvh::new(&scene.triangles);
    let mut checked = 0;
    for (o, d) in random_rays(&scene.triangles, 2000, 4) {
        let Some(h) = bvh.closest_hit(o, d, 0.0, f32::INFINITY) else {
            continue;
        };
        let tri = &scene.triangles[h.triangle as usize];
        // The ray's point and the barycentric point agree (f64 reference), and the point
        // lies on the named triangle's plane.
        let on_ray = o.as_dvec3() + d.as_dvec3() * f64::from(h.t);
        let [p0, p1, p2] = tri.positions.map(|p| p.as_dvec3());
        let (b1, b2) = (f64::from(h.barycentric.x), f64::from(h.barycentric.y));
        let bary = p0 + (p1 - p0) * b1 + (p2 - p0) * b2;
        assert!((on_ray - bary).length() < 1e-5, "{on_ray} vs {bary}");
        assert!((h.point(tri).as_dvec3() - bary).length() < 1e-6);
        let n: DVec3 = (p1 - p0).cross(p2 - p0).normalize();
        assert!(
            n.dot(on_ray - p0).abs() < 1e-5,
            "off the plane of {}",
            h.triangle
        );
        assert!(b1 >= 0.0 && b2 >= 0.0 && b1 + b2 <= 1.0);
        checked += 1;
    }
    assert!(checked > 500, "{checked} hits checked");
}

#[test]
fn empty_and_degenerate_inputs_give_no_hits() {
    let bvh = SceneBvh::new(&[]);
    assert!(bvh.is_empty());
    assert_eq!(
        bvh.closest_hit(Vec3::ZERO, Vec3::X, 0.0, f32::INFINITY),
        None
    );
    assert!(!bvh.occluded(Vec3::ZERO, Vec3::X, 0.0, f32::INFINITY));
    let (scene, _) = file::builtin_cornell().expect("built-in scene");
    let bvh = SceneBvh::new(&scene.triangles);
    let o = Vec3::new(0.28, 0.27, 0.28);
    for d in [Vec3::ZERO, Vec3::NAN, Vec3::new(f32::INFINITY, 0.0, 0.0)] {
        assert_eq!(bvh.closest_hit(o, d, 0.0, f32::INFINITY), None);
        assert!(!bvh.occluded(o, d, 0.0, f32::INFINITY));
    }
    // An empty range.
    assert_eq!(bvh.closest_hit(o, Vec3::Y, 2.0, 1.0), None);
}

#[test]
fn the_range_is_closed_at_t_max() {
    // A hit at exactly t_max counts, for the closest hit as for occlusion and the brute
    // force: a floor at y = 0 seen from y = 0.5 straight down (t = 0.5 exactly).
    let tris = common::floor(0.0, 1.0, 0);
    let bvh = SceneBvh::new(&tris);
    let (o, d) = (Vec3::new(0.1, 0.5, 0.2), Vec3::NEG_Y);
    let hit = bvh.closest_hit(o, d, 0.0, 0.5).expect("hit at t_max");
    assert_eq!(hit.t, 0.5);
    assert!(bvh.occluded(o, d, 0.0, 0.5));
    assert_eq!(
        bvh.closest_hit_brute_force(o, d, 0.0, 0.5).map(|h| h.t),
        Some(0.5)
    );
    assert_eq!(bvh.closest_hit(o, d, 0.0, 0.4999), None);
}

/// Mean CWBVH nodes visited per camera ray.
fn nodes_per_camera_ray(scene: &rsm_reference::scene::Scene, bvh: &SceneBvh) -> f64 {
    let cam = &scene.camera;
    let (w, h) = (80, 60);
    let mut cam = cam.clone();
    cam.width = w;
    cam.height = h;
    let mut nodes = 0u64;
    for j in 0..h {
        for i in 0..w {
            let (hit, stats) =
                bvh.closest_hit_with_stats(cam.eye, cam.ray_direction(i, j), 0.0, f32::INFINITY);
            assert!(hit.is_some(), "a closed room is hit by every camera ray");
            nodes += u64::from(stats.nodes);
        }
    }
    nodes as f64 / f64::from(w * h)
}

#[test]
fn closed_room_camera_rays_visit_few_nodes() {
    // obvhs 0.4.0's Morton codes put the ceiling and the far walls (centroids on the box's
    // maximum faces) beside the opposite faces. Measured on this 100k-triangle room:
    // about 10 nodes per camera ray with the padded Morton box, about 170 without it;
    // the bound sits between with a wide margin on both sides.
    let scene = closed_room(100_000);
    let bvh = SceneBvh::new(&scene.triangles);
    let padded = nodes_per_camera_ray(&scene, &bvh);
    let unpadded_bvh = SceneBvh::with_options(
        &scene.triangles,
        BuildOptions {
            pad_morton_box: false,
            ..BuildOptions::default()
        },
    );
    let unpadded = nodes_per_camera_ray(&scene, &unpadded_bvh);
    println!("nodes per camera ray: padded {padded:.1}, unpadded {unpadded:.1}");
    assert!(
        padded < 30.0,
        "{padded} nodes per camera ray (unpadded: {unpadded})"
    );
}

#[test]
fn the_morton_padding_survives_a_room_far_from_the_origin() {
    // The same room moved 200 km away: 1e-4 of its diagonal (1.0e-3 m) is below half an
    // f32 step of its coordinates there (the step is 1.6e-2 m from 131 km to 262 km), so
    // a padding by the diagonal alone rounds away; the padding is at least eight steps.
    let mut scene = closed_room(100_000);
    let offset = Vec3::splat(2.0e5);
    for t in &mut scene.triangles {
        for p in &mut t.positions {
            *p += offset;
        }
    }
    scene.camera.eye += offset;
    scene.camera.target += offset;
    let bvh = SceneBvh::new(&scene.triangles);
    let nodes = nodes_per_camera_ray(&scene, &bvh);
    println!("nodes per camera ray, room at 200 km: {nodes:.1}");
    assert!(nodes < 30.0, "{nodes} nodes per camera ray");
}

#[test]
fn axis_aligned_rays_with_negative_zero_components_hit() {
    // A direction such as `-Vec3::NEG_Y` is (-0, 1, -0): its reciprocal has -inf components,
    // which a slab test must treat as +inf's mirror, not as a miss. A sun straight down, or
    // a shadow ray straight up toward it, is such a ray.
    let quad = [
        Vec3::new(-1.0, 0.5, -1.0),
        Vec3::new(3.0, 0.5, -1.0),
        Vec3::new(3.0, 0.5, 1.0),
        Vec3::new(-1.0, 0.5, 1.0),
    ];
    let n = Vec3::Y;
    let tris = vec![
        Triangle {
            positions: [quad[0], quad[1], quad[2]],
            normals: [n; 3],
            material: 0,
        },
        Triangle {
            positions: [quad[0], quad[2], quad[3]],
            normals: [n; 3],
            material: 0,
        },
    ];
    let bvh = SceneBvh::new(&tris);
    let origin = Vec3::new(1.2, 5.8e-5, 0.0);
    for d in [
        -Vec3::NEG_Y,
        Vec3::Y,
        Vec3::new(-0.0, 1.0, 0.0),
        Vec3::new(0.0, 1.0, -0.0),
    ] {
        let hit = bvh.closest_hit(origin, d, 0.0, f32::INFINITY);
        assert_eq!(
            hit.map(|h| h.t),
            bvh.closest_hit_brute_force(origin, d, 0.0, f32::INFINITY)
                .map(|h| h.t),
            "direction {d:?}"
        );
        assert!(hit.is_some(), "direction {d:?} misses");
        assert!(bvh.occluded(origin, d, 0.0, 1.0), "direction {d:?}");
    }
    // And straight down onto it from above.
    let above = Vec3::new(1.2, 2.0, 0.0);
    for d in [Vec3::NEG_Y, -Vec3::Y, Vec3::new(-0.0, -1.0, -0.0)] {
        assert!(
            bvh.closest_hit(above, d, 0.0, f32::INFINITY).is_some(),
            "{d:?}"
        );
        assert!(bvh.occluded(above, d, 0.0, 10.0), "{d:?}");
    }
}
