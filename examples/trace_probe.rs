use rsm_reference::random::uniform_f64;
use rsm_reference::scene::Light;
use rsm_reference::scene::generate::closed_room;
use rsm_reference::trace::bvh::{BuildOptions, SceneBvh};
use rsm_reference::trace::sampling::cosine_hemisphere;
use std::time::Instant;
fn cpu() -> f64 {
    let s = std::fs::read_to_string("/proc/thread-self/stat").unwrap();
    let rest = &s[s.rfind(')').unwrap() + 2..];
    let f: Vec<&str> = rest.split(' ').collect();
    (f[11].parse::<f64>().unwrap() + f[12].parse::<f64>().unwrap()) / 100.0
}
fn main() {
    let n: usize = std::env::args().nth(1).map(|s| s.parse().unwrap()).unwrap_or(1_000_000);
    let scene = closed_room(n);
    println!("{} tris", scene.triangles.len());
    let configs: Vec<(u32, f32, u32)> = std::env::var("CFG").unwrap_or("14,0.05,3".into()).split(';').map(|c| { let v: Vec<&str> = c.split(',').collect(); (v[0].parse().unwrap(), v[1].parse().unwrap(), v[2].parse().unwrap()) }).collect();
    let reps: usize = std::env::var("REPS").map(|s| s.parse().unwrap()).unwrap_or(4);
    for (sd, rr, leaf) in configs {
        let t = Instant::now();
        let bvh = SceneBvh::with_options(&scene.triangles, BuildOptions { pad_morton_box: true, search_distance: sd, reinsertion_batch_ratio: rr, max_prims_per_leaf: leaf });
        println!("cfg {sd} {rr} {leaf}: build {:?}, nodes {}", t.elapsed(), bvh.node_count());
        let cam = &scene.camera;
        let mut rays = Vec::new();
        for j in 0..cam.height { for i in 0..cam.width { rays.push((cam.eye, cam.ray_direction(i, j))); } }
        let mut hits = Vec::new();
        let (mut nodes, mut tris) = (0u64, 0u64);
        for (o, d) in &rays {
            let (h, s) = bvh.closest_hit_with_stats(*o, *d, 0.0, f32::INFINITY);
            nodes += s.nodes as u64; tris += s.triangles as u64;
            if let Some(h) = h { hits.push((*o + *d * h.t, h)); }
        }
        let mut brays = Vec::new();
        for (k, (p, h)) in hits.iter().enumerate() {
            let tri = &scene.triangles[h.triangle as usize];
            let (ng, _) = tri.facing_normal(tri.geometric_normal(), cam.eye - *p);
            let w = cosine_hemisphere(ng, uniform_f64(1, 0, k as u64), uniform_f64(1, 1, k as u64));
            brays.push((*p + ng * bvh.epsilon(), w));
        }
        let (mut bn, mut bt) = (0u64, 0u64);
        for (o, d) in &brays { let (_, s) = bvh.closest_hit_with_stats(*o, *d, 0.0, f32::INFINITY); bn += s.nodes as u64; bt += s.triangles as u64; }
        println!("  camera nodes/ray {:.1} tris/ray {:.1}; bounce nodes/ray {:.1} tris/ray {:.1}", nodes as f64 / rays.len() as f64, tris as f64 / rays.len() as f64, bn as f64 / brays.len() as f64, bt as f64 / brays.len() as f64);
        let c0 = cpu();
        let mut c = 0;
        for _ in 0..reps { for (o, d) in &rays { if bvh.closest_hit(*o, *d, 0.0, f32::INFINITY).is_some() { c += 1; } } }
        let s = cpu() - c0;
        let cam_rate = (reps * rays.len()) as f64 / s / 1e6;
        let c0 = cpu();
        for _ in 0..reps { for (o, d) in &brays { if bvh.closest_hit(*o, *d, 0.0, f32::INFINITY).is_some() { c += 1; } } }
        let s = cpu() - c0;
        let b_rate = (reps * brays.len()) as f64 / s / 1e6;
        let Light::Spot(spot) = &scene.lights[0] else { panic!() };
        let c0 = cpu();
        for _ in 0..reps { for (o, _) in &brays { let d = spot.position - *o; let l = d.length(); if bvh.occluded(*o, d / l, 0.0, l) { c += 1; } } }
        let s = cpu() - c0;
        let s_rate = (reps * brays.len()) as f64 / s / 1e6;
        println!("  Mrays/s (cpu time): camera {cam_rate:.2} bounce {b_rate:.2} shadow {s_rate:.2}  [{c}]");
    }
}
