//! Ray throughput of the BVH: rays per second for camera rays (closest hit), diffuse
//! bounce rays (closest hit along cosine directions from the camera's hits) and shadow
//! rays (occlusion toward the spot light), on the built-in Cornell box and on a generated
//! closed room of 1M triangles, with one and two threads.
//!
//! `cargo bench --bench trace`. Rays are made once (640 x 480 camera rays, one bounce and
//! one shadow ray per camera hit); criterion reports elements (rays) per second.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use glam::Vec3;
use rayon::prelude::*;

use rsm_reference::scene::generate::closed_room;
use rsm_reference::scene::{Light, Scene, file};
use rsm_reference::testing::cosine_hemisphere;
use rsm_reference::testing::uniform_f64;
use rsm_reference::trace::SceneBvh;

struct Rays {
    camera: Vec<(Vec3, Vec3)>,
    bounce: Vec<(Vec3, Vec3)>,
    shadow: Vec<(Vec3, Vec3, f32)>,
}

fn make_rays(scene: &Scene, bvh: &SceneBvh) -> Rays {
    let cam = &scene.camera;
    let mut camera = Vec::new();
    for j in 0..cam.height {
        for i in 0..cam.width {
            camera.push((cam.eye, cam.ray_direction(i, j)));
        }
    }
    let light = match &scene.lights[0] {
        Light::Spot(s) => s.position,
        Light::Point(p) => p.position,
        Light::Directional(d) => -d.direction * 1e3,
    };
    let (mut bounce, mut shadow) = (Vec::new(), Vec::new());
    for (k, (o, d)) in camera.iter().enumerate() {
        let Some(h) = bvh.closest_hit(*o, *d, 0.0, f32::INFINITY) else {
            continue;
        };
        let tri = &scene.triangles[h.triangle as usize];
        let p = h.point(tri);
        let (ng, _) = tri.facing_normal(tri.geometric_normal(), -*d);
        let origin = p + ng * bvh.epsilon();
        let w = cosine_hemisphere(ng, uniform_f64(1, 0, k as u64), uniform_f64(1, 1, k as u64));
        bounce.push((origin, w));
        let to_light = light - origin;
        let dist = to_light.length();
        shadow.push((origin, to_light / dist, dist));
    }
    Rays {
        camera,
        bounce,
        shadow,
    }
}

fn bench_scene(c: &mut Criterion, name: &str, scene: &Scene) {
    let bvh = SceneBvh::new(&scene.triangles);
    let rays = make_rays(scene, &bvh);
    let mut group = c.benchmark_group(format!("trace/{name}"));
    group.sample_size(10);
    for threads in [1usize, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("thread pool");
        let chunk = 4096;
        group.throughput(Throughput::Elements(rays.camera.len() as u64));
        group.bench_function(format!("camera/{threads}t"), |b| {
            b.iter(|| {
                pool.install(|| {
                    rays.camera
                        .par_chunks(chunk)
                        .map(|c| {
                            c.iter()
                                .filter(|(o, d)| {
                                    bvh.closest_hit(*o, *d, 0.0, f32::INFINITY).is_some()
                                })
                                .count()
                        })
                        .sum::<usize>()
                })
            })
        });
        group.throughput(Throughput::Elements(rays.bounce.len() as u64));
        group.bench_function(format!("bounce/{threads}t"), |b| {
            b.iter(|| {
                pool.install(|| {
                    rays.bounce
                        .par_chunks(chunk)
                        .map(|c| {
                            c.iter()
                                .filter(|(o, d)| {
                                    bvh.closest_hit(*o, *d, 0.0, f32::INFINITY).is_some()
                                })
                                .count()
                        })
                        .sum::<usize>()
                })
            })
        });
        group.throughput(Throughput::Elements(rays.shadow.len() as u64));
        group.bench_function(format!("shadow/{threads}t"), |b| {
            b.iter(|| {
                pool.install(|| {
                    rays.shadow
                        .par_chunks(chunk)
                        .map(|c| {
                            c.iter()
                                .filter(|(o, d, t)| bvh.occluded(*o, *d, 0.0, *t))
                                .count()
                        })
                        .sum::<usize>()
                })
            })
        });
    }
    group.finish();
}

fn trace(c: &mut Criterion) {
    let (cornell, _) = file::builtin_cornell().expect("built-in scene");
    bench_scene(c, "cornell", &cornell);
    let room = closed_room(1_000_000);
    bench_scene(c, "room_1m", &room);
}

criterion_group!(benches, trace);
criterion_main!(benches);
