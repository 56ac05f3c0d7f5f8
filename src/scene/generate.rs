//! Scenes made in code: a closed room of any number of triangles, for benchmarks and tests
//! of the BVH.

use glam::Vec3;

use crate::scene::shape::{cuboid, grid, sphere};
use crate::scene::{Camera, Light, Material, Scene, SpotFalloff, SpotLight};

/// [`Scene::source`] of the scenes [`closed_room`] makes.
pub const CLOSED_ROOM_SOURCE: &str = "<generated closed room>";

/// A closed room of about `n_triangles` triangles (at least a few hundred): a box 6 m wide
/// (x), 3 m high (y) and 8 m deep (z), floor at `y = 0`, all six walls finely tessellated
/// into square grids (about 80% of the triangles), with four UV spheres and four
/// tessellated boxes standing on the floor (the rest). A spot light under the ceiling
/// points down (beam 50, cutoff 70 degrees); the camera (640 x 480, 60 degrees) stands
/// near one end wall looking down the room. Every surface lies on the room's bounding
/// box's faces or inside it, so the ceiling and the far walls sit exactly on the maximum
/// faces (the case that obvhs 0.4.0's Morton codes get wrong, see
/// `trace::bvh`). Deterministic.
pub fn closed_room(n_triangles: usize) -> Scene {
    let (w, h, d) = (6.0f32, 3.0f32, 8.0f32);
    let wall_budget = (n_triangles as f32 * 0.8).max(200.0);
    let object_budget = (n_triangles as f32 * 0.2).max(100.0);
    let walls_area = 2.0 * (w * h + w * d + h * d);
    // Square cells of side `cell` so that 2 * area / cell^2 = wall_budget.
    let cell = (2.0 * walls_area / wall_budget).sqrt();
    let mut tris = Vec::with_capacity(n_triangles + 1024);
    let p = Vec3::new;
    // Floor, ceiling, and the four walls, as (corner, edge u, edge v, material).
    let walls = [
        (p(0.0, 0.0, 0.0), p(w, 0.0, 0.0), p(0.0, 0.0, d), 0),
        (p(0.0, h, 0.0), p(0.0, 0.0, d), p(w, 0.0, 0.0), 0),
        (p(0.0, 0.0, 0.0), p(0.0, h, 0.0), p(0.0, 0.0, d), 1),
        (p(w, 0.0, 0.0), p(0.0, 0.0, d), p(0.0, h, 0.0), 2),
        (p(0.0, 0.0, 0.0), p(w, 0.0, 0.0), p(0.0, h, 0.0), 0),
        (p(0.0, 0.0, d), p(0.0, h, 0.0), p(w, 0.0, 0.0), 0),
    ];
    for (corner, u, v, m) in walls {
        let nu = ((u.length() / cell).round() as usize).max(1);
        let nv = ((v.length() / cell).round() as usize).max(1);
        grid(&mut tris, corner, u, v, nu, nv, m);
    }
    // Objects: half the budget to spheres, half to boxes.
    let sphere_tris = object_budget * 0.5 / 4.0;
    // A UV sphere of `rings` x `2 rings` quads has 4 rings^2 triangles (poles degenerate
    // quads give 2 rings triangles fewer; ignored).
    let rings = ((sphere_tris / 4.0).sqrt().round() as usize).max(3);
    for (k, c) in [(1.5f32, 2.0f32), (4.5, 2.5), (2.0, 5.5), (4.2, 6.2)]
        .iter()
        .enumerate()
    {
        let r = 0.4 + 0.1 * k as f32;
        sphere(&mut tris, p(c.0, r, c.1), r, rings, 3);
    }
    let box_tris = object_budget * 0.5 / 4.0;
    // A box of n x n cells per face has 12 n^2 triangles.
    let n = ((box_tris / 12.0).sqrt().round() as usize).max(1);
    for (k, c) in [(3.0f32, 1.2f32), (1.0, 3.8), (5.0, 4.5), (3.0, 7.0)]
        .iter()
        .enumerate()
    {
        let s = 0.5 + 0.15 * k as f32;
        cuboid(
            &mut tris,
            p(c.0 - s / 2.0, 0.0, c.1 - s / 2.0),
            p(s, s * 1.5, s),
            n,
            4,
        );
    }
    tris.retain(|t| t.area() > 0.0);
    let grey = |name: &str, a: Vec3| Material {
        name: name.to_owned(),
        albedo: a,
    };
    Scene {
        source: CLOSED_ROOM_SOURCE.to_owned(),
        triangles: tris,
        materials: vec![
            grey("white", Vec3::splat(0.7)),
            grey("red", Vec3::new(0.7, 0.15, 0.1)),
            grey("green", Vec3::new(0.15, 0.6, 0.15)),
            grey("sphere", Vec3::new(0.6, 0.6, 0.3)),
            grey("box", Vec3::new(0.3, 0.4, 0.7)),
        ],
        textures: crate::scene::Textures::default(),
        camera: Camera {
            eye: p(w * 0.5, h * 0.55, 0.3),
            target: p(w * 0.5, h * 0.35, d),
            up: Vec3::Y,
            fov_y_degrees: 60.0,
            width: 640,
            height: 480,
        },
        lights: vec![Light::Spot(SpotLight {
            position: p(w * 0.5, h * 0.95, d * 0.5),
            direction: Vec3::NEG_Y,
            intensity: Vec3::splat(10.0),
            beam_angle: 50f32.to_radians(),
            cutoff_angle: 70f32.to_radians(),
            falloff: SpotFalloff::LinearAngle,
        })],
        skipped_triangles: 0,
    }
}
