//! The ray/triangle test is watertight: rays aimed exactly at the shared edges and vertices
//! of closed meshes never pass between their triangles, and light never crosses a wall
//! that splits a closed room.

use std::collections::HashMap;

use glam::Vec3;
use rsm_reference::progress::Progress;
use rsm_reference::raster::NO_TRIANGLE;
use rsm_reference::render::camera_gbuffer;
use rsm_reference::scene::{Camera, Light, Material, Scene, SpotLight, Textures, Triangle};
use rsm_reference::settings::SingularityGuard;
use rsm_reference::testing::uniform_f32;
use rsm_reference::trace::{
    SceneBvh, direct_traced, true_one_bounce, unoccluded_one_bounce_camera_side,
};

fn triangle(p: [Vec3; 3], material: u32) -> Triangle {
    let n = (p[1] - p[0]).cross(p[2] - p[0]).normalize_or_zero();
    Triangle {
        positions: p,
        normals: [n; 3],
        material,
    }
}

/// An indexed mesh: vertices and triangles as vertex indices (so that shared vertices are
/// the same numbers in every triangle).
struct Mesh {
    vertices: Vec<Vec3>,
    faces: Vec<[usize; 3]>,
}

impl Mesh {
    fn triangles(&self) -> Vec<Triangle> {
        self.faces
            .iter()
            .map(|f| triangle(f.map(|k| self.vertices[k]), 0))
            .collect()
    }

    /// Every edge once, as a pair of vertex indices.
    fn edges(&self) -> Vec<(usize, usize)> {
        let mut edges: Vec<(usize, usize)> = self
            .faces
            .iter()
            .flat_map(|f| [(f[0], f[1]), (f[1], f[2]), (f[2], f[0])])
            .map(|(a, b)| (a.min(b), a.max(b)))
            .collect();
        edges.sort_unstable();
        edges.dedup();
        edges
    }

    /// Whether every edge has exactly two faces (a closed, manifold mesh).
    fn is_closed(&self) -> bool {
        let mut count: HashMap<(usize, usize), u32> = HashMap::new();
        for f in &self.faces {
            for (a, b) in [(f[0], f[1]), (f[1], f[2]), (f[2], f[0])] {
                *count.entry((a.min(b), a.max(b))).or_default() += 1;
            }
        }
        count.values().all(|&c| c == 2)
    }
}

/// The cube `[-1, 1]^3`, each face a grid of `n x n` squares split along a diagonal; every
/// vertex coordinate is a multiple of `2 / n` (exact in f32 for `n` a power of two).
fn cube(n: usize) -> Mesh {
    let mut vertices = Vec::new();
    let mut index: HashMap<[i64; 3], usize> = HashMap::new();
    let mut faces = Vec::new();
    let mut vertex = |c: [i64; 3]| {
        *index.entry(c).or_insert_with(|| {
            vertices
                .push(Vec3::new(c[0] as f32, c[1] as f32, c[2] as f32) * (2.0 / n as f32) - 1.0);
            vertices.len() - 1
        })
    };
    let m = n as i64;
    for axis in 0..3 {
        for side in [0, m] {
            for i in 0..m {
                for j in 0..m {
                    let at = |a: i64, b: i64| {
                        let mut c = [0i64; 3];
                        c[axis] = side;
                        c[(axis + 1) % 3] = a;
                        c[(axis + 2) % 3] = b;
                        c
                    };
                    let q =
                        [at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)].map(&mut vertex);
                    faces.push([q[0], q[1], q[2]]);
                    faces.push([q[0], q[2], q[3]]);
                }
            }
        }
    }
    Mesh { vertices, faces }
}

/// An icosphere: the icosahedron with each triangle split in four `levels` times, the
/// vertices pushed onto the sphere of radius `r` about `center`.
fn icosphere(levels: u32, center: Vec3, r: f32) -> Mesh {
    let t = (1.0 + 5f32.sqrt()) / 2.0;
    let mut unit: Vec<Vec3> = [
        (-1.0, t, 0.0),
        (1.0, t, 0.0),
        (-1.0, -t, 0.0),
        (1.0, -t, 0.0),
        (0.0, -1.0, t),
        (0.0, 1.0, t),
        (0.0, -1.0, -t),
        (0.0, 1.0, -t),
        (t, 0.0, -1.0),
        (t, 0.0, 1.0),
        (-t, 0.0, -1.0),
        (-t, 0.0, 1.0),
    ]
    .iter()
    .map(|&(x, y, z)| Vec3::new(x, y, z).normalize())
    .collect();
    let mut faces: Vec<[usize; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..levels {
        let mut middle: HashMap<(usize, usize), usize> = HashMap::new();
        let mut mid = |a: usize, b: usize, unit: &mut Vec<Vec3>| {
            *middle.entry((a.min(b), a.max(b))).or_insert_with(|| {
                unit.push(((unit[a] + unit[b]) * 0.5).normalize());
                unit.len() - 1
            })
        };
        let mut next = Vec::with_capacity(faces.len() * 4);
        for [a, b, c] in faces {
            let ab = mid(a, b, &mut unit);
            let bc = mid(b, c, &mut unit);
            let ca = mid(c, a, &mut unit);
            next.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        faces = next;
    }
    Mesh {
        vertices: unit.iter().map(|&u| center + u * r).collect(),
        faces,
    }
}

/// Asserts that the ray from `o` toward `target` hits the closed mesh around `o`, in every
/// query: closest hit, occlusion and their brute-force twins. Returns whether it did.
fn hits(bvh: &SceneBvh, o: Vec3, target: Vec3) -> bool {
    let d = target - o;
    let far = f32::INFINITY;
    let closest = bvh.closest_hit(o, d, 0.0, far);
    let all = [
        closest.is_some(),
        bvh.closest_hit_brute_force(o, d, 0.0, far).is_some(),
        bvh.occluded(o, d, 0.0, far),
        bvh.occluded_brute_force(o, d, 0.0, far),
        // Occlusion up to a little beyond the target (a shadow ray's range).
        bvh.occluded(o, d, 0.0, 1.001),
    ];
    if let Some(h) = closest {
        // The hit is the shell around the origin, at the target (convex mesh).
        assert!((h.t - 1.0).abs() < 1e-3, "{o} -> {target}: t = {}", h.t);
    }
    all.iter().all(|&x| x)
}

/// The origins inside the mesh: the centre and points off it (exact in f32).
fn inside_points(center: Vec3, r: f32) -> Vec<Vec3> {
    let mut points = vec![center];
    for k in 0..6u64 {
        let u = |s| uniform_f32(17, s, k) * 2.0 - 1.0;
        points.push(center + Vec3::new(u(0), u(1), u(2)) * (0.5 * r));
    }
    points.push(center + Vec3::new(0.25, -0.5, 0.125) * r);
    points
}

/// Rays from inside at every vertex, every edge midpoint and points along every edge.
fn check_closed_mesh(mesh: &Mesh, center: Vec3, r: f32) -> (usize, usize) {
    assert!(mesh.is_closed());
    let bvh = SceneBvh::new(&mesh.triangles());
    let (mut rays, mut passed) = (0usize, 0usize);
    for o in inside_points(center, r) {
        let mut targets: Vec<Vec3> = mesh.vertices.clone();
        for (a, b) in mesh.edges() {
            let (a, b) = (mesh.vertices[a], mesh.vertices[b]);
            targets.push((a + b) * 0.5);
            for f in [1.0 / 64.0, 0.125, 0.3, 0.7, 63.0 / 64.0] {
                targets.push(a + (b - a) * f);
            }
        }
        for target in targets {
            rays += 1;
            if !hits(&bvh, o, target) {
                passed += 1;
            }
        }
    }
    (rays, passed)
}

#[test]
fn no_ray_passes_between_the_triangles_of_a_closed_box() {
    // Coordinates are multiples of 1/4, the origins' of 1/8 in part: the rays at the
    // vertices, edge midpoints and 1/64ths of edges go exactly through those points.
    let (rays, passed) = check_closed_mesh(&cube(8), Vec3::ZERO, 1.0);
    println!("closed box: {passed} of {rays} rays passed");
    assert_eq!(passed, 0);
}

#[test]
fn no_ray_passes_between_the_triangles_of_an_icosphere() {
    let center = Vec3::new(0.3, -0.2, 0.1);
    let (rays, passed) = check_closed_mesh(&icosphere(3, center, 1.7), center, 1.7);
    println!("icosphere: {passed} of {rays} rays passed");
    assert_eq!(passed, 0);
}

#[test]
fn no_ray_passes_a_closed_box_far_from_the_origin() {
    // The same box 1 km away and 100 m wide: the rays' coordinates round, the mesh stays
    // closed for the test.
    let shift = Vec3::new(1000.0, -500.0, 250.0);
    let mut mesh = cube(8);
    for v in &mut mesh.vertices {
        *v = *v * 50.0 + shift;
    }
    let (rays, passed) = check_closed_mesh(&mesh, shift, 50.0);
    println!("far box: {passed} of {rays} rays passed");
    assert_eq!(passed, 0);
}

/// A grid of `nu x nv` quads (two triangles each) from `corner` along `u` and `v`.
fn grid(out: &mut Vec<Triangle>, corner: Vec3, u: Vec3, v: Vec3, nu: u32, nv: u32, m: u32) {
    let at = |i: u32, j: u32| corner + u * (i as f32 / nu as f32) + v * (j as f32 / nv as f32);
    for i in 0..nu {
        for j in 0..nv {
            let q = [at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)];
            out.push(triangle([q[0], q[1], q[2]], m));
            out.push(triangle([q[0], q[2], q[3]], m));
        }
    }
}

const ROOM: Vec3 = Vec3::new(4.0, 2.5, 3.0);
const WALL_X: f32 = 2.0;

/// A closed room `ROOM` with a floor-to-ceiling wall at `x = WALL_X` splitting it in two,
/// a spot light in the left half pointing down, the camera in the right half. The floor,
/// ceiling and long walls are grids whose lines do not meet the wall's (T-junctions where
/// the wall stands on them).
fn split_room(camera_width: u32, camera_height: u32) -> Scene {
    let (w, h, d) = (ROOM.x, ROOM.y, ROOM.z);
    let p = Vec3::new;
    let mut tris = Vec::new();
    grid(
        &mut tris,
        p(0.0, 0.0, 0.0),
        p(0.0, 0.0, d),
        p(w, 0.0, 0.0),
        7,
        5,
        0,
    );
    grid(
        &mut tris,
        p(0.0, h, 0.0),
        p(w, 0.0, 0.0),
        p(0.0, 0.0, d),
        5,
        7,
        0,
    );
    grid(
        &mut tris,
        p(0.0, 0.0, 0.0),
        p(w, 0.0, 0.0),
        p(0.0, h, 0.0),
        9,
        4,
        0,
    );
    grid(
        &mut tris,
        p(0.0, 0.0, d),
        p(0.0, h, 0.0),
        p(w, 0.0, 0.0),
        4,
        9,
        0,
    );
    grid(
        &mut tris,
        p(0.0, 0.0, 0.0),
        p(0.0, h, 0.0),
        p(0.0, 0.0, d),
        3,
        3,
        0,
    );
    grid(
        &mut tris,
        p(w, 0.0, 0.0),
        p(0.0, 0.0, d),
        p(0.0, h, 0.0),
        3,
        3,
        0,
    );
    grid(
        &mut tris,
        p(WALL_X, 0.0, 0.0),
        p(0.0, h, 0.0),
        p(0.0, 0.0, d),
        6,
        5,
        1,
    );
    let grey = |name: &str| Material {
        name: name.to_owned(),
        albedo: Vec3::splat(0.7),
    };
    Scene {
        source: "<split room>".to_owned(),
        triangles: tris,
        materials: vec![grey("room"), grey("wall")],
        textures: Textures::default(),
        camera: Camera {
            eye: p(3.8, 1.4, 0.2),
            target: p(WALL_X, 0.9, 2.6),
            up: Vec3::Y,
            fov_y_degrees: 80.0,
            width: camera_width,
            height: camera_height,
        },
        lights: vec![Light::Spot(SpotLight {
            position: p(1.0, 2.3, 1.5),
            direction: Vec3::NEG_Y,
            intensity: Vec3::splat(10.0),
            beam_angle: 60f32.to_radians(),
            cutoff_angle: 80f32.to_radians(),
            falloff: rsm_reference::SpotFalloff::LinearAngle,
        })],
        skipped_triangles: 0,
    }
}

#[test]
fn rays_through_the_walls_vertices_and_edges_are_occluded() {
    // From points of the lit half to every vertex and edge point of the dividing wall and
    // beyond: every one is stopped before the dark half.
    let scene = split_room(4, 3);
    let bvh = SceneBvh::new(&scene.triangles);
    let wall: Vec<&Triangle> = scene.triangles.iter().filter(|t| t.material == 1).collect();
    let mut targets = Vec::new();
    for t in &wall {
        let [a, b, c] = t.positions;
        for (p, q) in [(a, b), (b, c), (c, a)] {
            for f in [0.0, 0.25, 0.5, 1.0 / 3.0] {
                targets.push(p + (q - p) * f);
            }
        }
    }
    let mut rays = 0;
    for k in 0..8u64 {
        let u = |s| uniform_f32(23, s, k);
        let o = Vec3::new(u(0) * 1.8 + 0.1, u(1) * 2.3 + 0.1, u(2) * 2.8 + 0.1);
        for &target in &targets {
            // Aim at the wall point, and let the ray run to the dark half's far side.
            let d = target - o;
            let t_far = (ROOM.x - 1e-3 - o.x) / d.x;
            rays += 1;
            let hit = bvh.closest_hit(o, d, 0.0, t_far);
            let h = hit.unwrap_or_else(|| panic!("{o} -> {target}: passed"));
            // Stopped at the wall (t = 1 at the target) or before it.
            assert!(h.t <= 1.0 + 1e-5, "{o} -> {target}: t = {}", h.t);
            assert!(bvh.occluded(o, d, 0.0, t_far));
        }
    }
    println!("{rays} rays at the wall's vertices and edges, none passed");
}

/// T on the dark side of the split room is exactly zero (every path from the light's half
/// crosses the wall), while U, which ignores visibility, is not.
fn dark_side_is_exactly_black(width: u32, height: u32, spp: u32) {
    let scene = split_room(width, height);
    let bvh = SceneBvh::new(&scene.triangles);
    let g = camera_gbuffer(&scene);
    let light = &scene.lights[0];
    let none = Progress::none();
    let t = true_one_bounce(&scene, &bvh, &g, light, spp, 5, &none).unwrap();
    let seen = g.triangle.iter().filter(|&&k| k != NO_TRIANGLE).count();
    assert!(
        seen > (width * height) as usize / 2,
        "the camera sees the room"
    );
    // The rasterizer can show a receiver of the lit half through the seam where the wall
    // stands on the floor (a pixel centre just below the wall's bottom edge): those are
    // lit, rightly, and left out.
    let dark = |k: usize| g.triangle[k] != NO_TRIANGLE && g.position[k].x >= WALL_X;
    let lit: Vec<usize> = (0..t.mean.pixels.len())
        .filter(|&k| dark(k) && t.mean.pixels[k] != Vec3::ZERO)
        .collect();
    assert!(lit.is_empty(), "T > 0 on the dark side at pixels {lit:?}");
    let direct = direct_traced(&scene, &bvh, &g, light, &none).unwrap();
    assert!((0..direct.pixels.len()).all(|k| !dark(k) || direct.pixels[k] == Vec3::ZERO));
    let u = unoccluded_one_bounce_camera_side(
        &scene,
        &bvh,
        &g,
        light,
        spp.min(64),
        6,
        SingularityGuard::None,
        &none,
    )
    .unwrap();
    assert!(
        u.mean.mean().x > 0.0,
        "U is not zero: the test is not trivial"
    );
}

#[test]
fn the_dark_side_of_a_split_room_is_exactly_black() {
    dark_side_is_exactly_black(24, 18, 64);
}

#[test]
#[ignore = "slow: release"]
fn the_dark_side_of_a_split_room_is_exactly_black_at_many_samples() {
    // About 10^7 bounce rays.
    dark_side_is_exactly_black(96, 72, 1024);
}
