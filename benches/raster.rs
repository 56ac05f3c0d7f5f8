//! Rasterizer throughput: a finely tessellated sphere on a tessellated floor, about 100k and
//! 1M triangles, into a 1024 x 1024 perspective view (the size of a large RSM).
//!
//! Run with `cargo bench --bench raster`; criterion reports the time per frame.

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use glam::{Mat4, Vec3};
use rsm_reference::raster::{Viewpoint, rasterize};
use rsm_reference::scene::{Material, Triangle, transform};

/// A UV sphere of `2 * rings * segments` triangles with smooth normals.
fn sphere(centre: Vec3, radius: f32, rings: u32, segments: u32, out: &mut Vec<Triangle>) {
    let point = |r: u32, s: u32| {
        let theta = std::f32::consts::PI * r as f32 / rings as f32;
        let phi = std::f32::consts::TAU * s as f32 / segments as f32;
        Vec3::new(
            theta.sin() * phi.cos(),
            theta.cos(),
            theta.sin() * phi.sin(),
        )
    };
    for r in 0..rings {
        for s in 0..segments {
            let n = [
                point(r, s),
                point(r + 1, s),
                point(r + 1, s + 1),
                point(r, s + 1),
            ];
            let p = n.map(|n| centre + radius * n);
            out.push(Triangle {
                positions: [p[0], p[1], p[2]],
                normals: [n[0], n[1], n[2]],
                material: 0,
            });
            out.push(Triangle {
                positions: [p[0], p[2], p[3]],
                normals: [n[0], n[2], n[3]],
                material: 1,
            });
        }
    }
}

/// The floor `y = 0`, `[-size, size]^2`, as `2 n^2` triangles.
fn floor(size: f32, n: u32, out: &mut Vec<Triangle>) {
    let point = |a: u32, b: u32| {
        Vec3::new(
            -size + 2.0 * size * a as f32 / n as f32,
            0.0,
            -size + 2.0 * size * b as f32 / n as f32,
        )
    };
    for b in 0..n {
        for a in 0..n {
            let p = [
                point(a, b),
                point(a + 1, b),
                point(a + 1, b + 1),
                point(a, b + 1),
            ];
            out.push(Triangle {
                positions: [p[0], p[2], p[1]],
                normals: [Vec3::Y; 3],
                material: 0,
            });
            out.push(Triangle {
                positions: [p[0], p[3], p[2]],
                normals: [Vec3::Y; 3],
                material: 0,
            });
        }
    }
}

/// About `triangles` triangles: half in the sphere, half in the floor.
fn scene(triangles: u32) -> Vec<Triangle> {
    let half = triangles / 2;
    let rings = ((half / 4) as f32).sqrt().max(2.0) as u32;
    let floor_n = ((half / 2) as f32).sqrt().max(1.0) as u32;
    let mut out = Vec::with_capacity(triangles as usize + 16);
    sphere(Vec3::new(0.0, 1.0, 0.0), 1.0, rings, 2 * rings, &mut out);
    floor(6.0, floor_n, &mut out);
    out
}

fn camera(width: u32, height: u32) -> (Mat4, Vec3) {
    let eye = Vec3::new(0.0, 2.5, 4.0);
    let forward = (Vec3::new(0.0, 0.8, 0.0) - eye).normalize();
    let view = transform::look_to(eye, forward, Vec3::Y);
    let proj = transform::perspective(
        (30f32).to_radians().tan(),
        width as f32 / height as f32,
        0.1,
        30.0,
    );
    (proj * view, eye)
}

fn bench(c: &mut Criterion) {
    let materials = vec![
        Material {
            name: "floor".into(),
            albedo: Vec3::splat(0.7),
        },
        Material {
            name: "sphere".into(),
            albedo: Vec3::new(0.8, 0.2, 0.2),
        },
    ];
    let (width, height) = (1024, 1024);
    let (vp, eye) = camera(width, height);
    let mut group = c.benchmark_group("raster_1024x1024");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3));
    for (name, n) in [("100k_triangles", 100_000), ("1M_triangles", 1_000_000)] {
        let tris = scene(n);
        group.bench_function(name, |b| {
            b.iter(|| {
                rasterize(
                    black_box(&tris),
                    &materials,
                    vp,
                    Viewpoint::Point(eye),
                    width,
                    height,
                )
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
