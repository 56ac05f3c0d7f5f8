use std::time::Instant;
fn cpu() -> f64 {
    let s = std::fs::read_to_string("/proc/thread-self/stat").unwrap();
    let rest = &s[s.rfind(')').unwrap() + 2..];
    let f: Vec<&str> = rest.split(' ').collect();
    (f[11].parse::<f64>().unwrap() + f[12].parse::<f64>().unwrap()) / 100.0
}
use rsm_reference::random::uniform_f64;
use rsm_reference::scene::Light;
use rsm_reference::scene::generate::closed_room;
use rsm_reference::trace::bvh::{BuildOptions, SceneBvh};
use rsm_reference::trace::sampling::cosine_hemisphere;

fn main() {
    let n: usize = std::env::args()
        .nth(1)
        .map(|s| s.parse().unwrap())
        .unwrap_or(1_000_000);
    let t = Instant::now();
    let scene = closed_room(n);
    println!("{} tris, gen {:?}", scene.triangles.len(), t.elapsed());
    for pad in [true, false] {
        let t = Instant::now();
        let bvh = SceneBvh::with_options(
            &scene.triangles,
            BuildOptions {
                pad_morton_box: pad,
            },
        );
        println!(
            "pad {pad}: build {:?}, nodes {}",
            t.elapsed(),
            bvh.node_count()
        );
        let cam = &scene.camera;
        let mut rays = Vec::new();
        for j in 0..cam.height {
            for i in 0..cam.width {
                rays.push((cam.eye, cam.ray_direction(i, j)));
            }
        }
        let t = Instant::now();
        let mut hits = Vec::new();
        let (mut nodes, mut tris) = (0u64, 0u64);
        for (o, d) in &rays {
            let (h, s) = bvh.closest_hit_with_stats(*o, *d, 0.0, f32::INFINITY);
            nodes += s.nodes as u64;
            tris += s.triangles as u64;
            if let Some(h) = h {
                hits.push((*o + *d * h.t, h));
            }
        }
        println!(
            "  stats: nodes/ray {:.1} tris/ray {:.1} ({:?})",
            nodes as f64 / rays.len() as f64,
            tris as f64 / rays.len() as f64,
            t.elapsed()
        );
        let c0 = cpu();
        let t = Instant::now();
        let mut c = 0;
        for (o, d) in &rays {
            if bvh.closest_hit(*o, *d, 0.0, f32::INFINITY).is_some() {
                c += 1;
            }
        }
        let _ = t;
        let s = cpu() - c0;
        println!(
            "  camera: {:.2} Mrays/s ({c} hits)",
            rays.len() as f64 / s / 1e6
        );
        // bounce rays
        let mut brays = Vec::new();
        for (k, (p, h)) in hits.iter().enumerate() {
            let tri = &scene.triangles[h.triangle as usize];
            let (ng, ns) = tri.facing_normal(tri.geometric_normal(), cam.eye - *p);
            let _ = ns;
            let w = cosine_hemisphere(ng, uniform_f64(1, 0, k as u64), uniform_f64(1, 1, k as u64));
            brays.push((*p + ng * bvh.epsilon(), w));
        }
        let c0 = cpu();
        let t = Instant::now();
        let mut c = 0;
        for (o, d) in &brays {
            if bvh.closest_hit(*o, *d, 0.0, f32::INFINITY).is_some() {
                c += 1;
            }
        }
        let _ = t;
        let s = cpu() - c0;
        println!(
            "  bounce: {:.2} Mrays/s ({c} hits of {})",
            brays.len() as f64 / s / 1e6,
            brays.len()
        );
        let Light::Spot(spot) = &scene.lights[0] else {
            panic!()
        };
        let c0 = cpu();
        let t = Instant::now();
        let mut c = 0;
        for (o, _) in &brays {
            let d = spot.position - *o;
            let l = d.length();
            if bvh.occluded(*o, d / l, 0.0, l) {
                c += 1;
            }
        }
        let _ = t;
        let s = cpu() - c0;
        println!(
            "  shadow: {:.2} Mrays/s ({c} occluded)",
            brays.len() as f64 / s / 1e6
        );
    }
}
