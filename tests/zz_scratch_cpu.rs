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


fn cpu_ticks() -> u64 {
    let s = std::fs::read_to_string("/proc/self/stat").unwrap();
    let f: Vec<&str> = s.rsplit(')').next().unwrap().split_whitespace().collect();
    f[11].parse::<u64>().unwrap() + f[12].parse::<u64>().unwrap()
}
#[test]
fn cpu_time() {
    let materials = vec![Material { name: "a".into(), albedo: Vec3::ONE }, Material { name: "b".into(), albedo: Vec3::ONE }];
    let (vp, eye) = camera(1024, 1024);
    for n in [std::env::var("N").map_or(100_000u32, |v| v.parse().unwrap())] {
        let tris = scene(n);
        let _ = rasterize(&tris, &materials, vp, Viewpoint::Point(eye), 1024, 1024);
        let frames = 20;
        let t0 = cpu_ticks();
        let w0 = std::time::Instant::now();
        for _ in 0..frames { std::hint::black_box(rasterize(&tris, &materials, vp, Viewpoint::Point(eye), 1024, 1024)); }
        let cpu = (cpu_ticks() - t0) as f64 * 10.0 / frames as f64;
        eprintln!("{n}: cpu {cpu:.1} ms/frame, wall {:.1} ms/frame", w0.elapsed().as_secs_f64() * 1000.0 / frames as f64);
    }
}
