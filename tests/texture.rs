//! Diffuse textures: image files decode to the exact sRGB-to-linear values, a textured
//! floor's RSM flux is its mean albedo times the incident flux, and the camera G-buffer and
//! the path tracer see the same albedo at the same points.

mod common;

use std::sync::Arc;

use glam::{Vec2, Vec3};
use rsm_reference::raster::NO_TRIANGLE;
use rsm_reference::render::camera_gbuffer;
use rsm_reference::rsm::{Rsm, incident_flux};
use rsm_reference::scene::texture::srgb_to_linear;
use rsm_reference::scene::{
    DirectionalLight, Light, MapRegion, Material, Scene, Texture, Textures, Triangle,
};
use rsm_reference::testing::SurfacePoint;
use rsm_reference::trace::SceneBvh;

/// A `cells x cells` checker of two 8-bit sRGB colours, one texel per cell.
fn checker(cells: u32, a: [u8; 3], b: [u8; 3]) -> (Vec<u8>, Texture) {
    let mut rgb = Vec::new();
    for j in 0..cells {
        for i in 0..cells {
            rgb.extend(if (i + j) % 2 == 0 { a } else { b });
        }
    }
    let t = Texture::from_srgb8(cells, cells, &rgb).expect("texture");
    (rgb, t)
}

/// A floor at height 0, side `2 half`, with texture coordinates
/// `uv = (x + half, half - z) periods / (2 half)`: the texture repeats `periods` times
/// along each side (v grows toward -z, u toward +x).
fn textured_floor(half: f32, periods: f32) -> (Vec<Triangle>, Vec<[Vec2; 3]>) {
    let tris = common::floor(0.0, half, 0).to_vec();
    let uv = |p: Vec3| Vec2::new(p.x + half, half - p.z) * (periods / (2.0 * half));
    let texcoords = tris.iter().map(|t| t.positions.map(uv)).collect();
    (tris, texcoords)
}

fn textured_scene(
    triangles: Vec<Triangle>,
    texcoords: Vec<[Vec2; 3]>,
    kd: Vec3,
    texture: Texture,
    lights: Vec<Light>,
) -> Scene {
    let camera = common::camera(Vec3::new(0.3, 1.2, 1.6), Vec3::new(-0.2, 0.0, -0.3), 48, 36);
    let material = Material {
        name: "checker".into(),
        albedo: kd,
    };
    let mut scene = common::scene(triangles, vec![material], camera, lights);
    scene.textures = Textures {
        maps: vec![Some(Arc::new(texture))],
        texcoords,
    };
    scene
}

#[test]
fn png_and_jpeg_files_decode_to_linear_srgb() {
    let dir = tempfile::tempdir().expect("tempdir");
    // 8-bit PNG: exactly the values of `from_srgb8` (a table of the sRGB curve).
    let (rgb, expected) = checker(4, [255, 128, 10], [0, 64, 200]);
    let png = dir.path().join("c.png");
    image::RgbImage::from_raw(4, 4, rgb.clone())
        .expect("image")
        .save(&png)
        .expect("save png");
    let loaded = Texture::load(&png).expect("load png");
    assert_eq!(loaded, expected);
    assert_eq!(
        loaded.texel(0, 0),
        Vec3::new(
            1.0,
            srgb_to_linear(128.0 / 255.0) as f32,
            srgb_to_linear(10.0 / 255.0) as f32
        )
    );
    // The content decides, not the name: a PNG called `.jpg` loads.
    let misnamed = dir.path().join("c.jpg");
    std::fs::copy(&png, &misnamed).expect("copy");
    assert_eq!(Texture::load(&misnamed).expect("load"), expected);
    // 16-bit PNG: values over 65535, then the sRGB curve.
    let deep = dir.path().join("d.png");
    image::ImageBuffer::<image::Rgb<u16>, Vec<u16>>::from_raw(1, 1, vec![0, 32768, 65535])
        .expect("image")
        .save(&deep)
        .expect("save 16-bit png");
    let t = Texture::load(&deep).expect("load 16-bit");
    let v = t.texel(0, 0);
    assert_eq!(
        v,
        Vec3::new(0.0, srgb_to_linear(32768.0 / 65535.0) as f32, 1.0)
    );
    // A grey PNG expands to RGB.
    let grey = dir.path().join("g.png");
    image::GrayImage::from_raw(1, 1, vec![128])
        .expect("image")
        .save(&grey)
        .expect("save grey png");
    let g = srgb_to_linear(128.0 / 255.0) as f32;
    assert_eq!(
        Texture::load(&grey).expect("load").texel(0, 0),
        Vec3::splat(g)
    );
    // JPEG (lossy): a uniform 16 x 16 image decodes to its colour within one 8-bit step.
    let jpeg = dir.path().join("u.jpg");
    let colour = [200u8, 100, 50];
    let uniform: Vec<u8> = (0..16 * 16).flat_map(|_| colour).collect();
    image::RgbImage::from_raw(16, 16, uniform)
        .expect("image")
        .save(&jpeg)
        .expect("save jpeg");
    let t = Texture::load(&jpeg).expect("load jpeg");
    for j in 0..16 {
        for i in 0..16 {
            let v = t.texel(i, j);
            for (c, &e) in colour.iter().enumerate() {
                let lo = srgb_to_linear((f64::from(e) - 1.5) / 255.0) as f32;
                let hi = srgb_to_linear((f64::from(e) + 1.5) / 255.0) as f32;
                assert!(
                    (lo..=hi).contains(&v[c]),
                    "({i}, {j}) channel {c}: {}",
                    v[c]
                );
            }
        }
    }
}

#[test]
fn textured_floor_flux_is_mean_albedo_times_incident_flux() {
    // A directional light straight down onto a floor of side 2 m whose 2 x 2 checker
    // repeats 4 times per side (0.5 m per period). The map's region (1 m square, inside the
    // floor) covers exactly 2 x 2 periods, so every texel sees the floor and
    //   sum_p Phi_p = E A_p sum_p rho(x_p) = Kd * mean(texture) * (E * 1 m^2).
    // Discretisation: the 64 texel centres per side sample each period at 32 phases
    // (x_tex = 2 + (i + 0.5) / 16 - 0.5 in texel units), symmetric about the texel midpoint,
    // so each texel of the checker gets the same total bilinear weight: the sample mean is
    // the texture's mean exactly, and what remains is f32 rounding (positions to texture
    // coordinates, ~1e-7 relative per texel): a relative tolerance of 1e-5.
    let (_, texture) = checker(2, [255, 255, 255], [64, 128, 32]);
    let mean = texture.mean();
    let kd = Vec3::new(0.9, 0.8, 1.0);
    let e = Vec3::new(2.0, 3.0, 5.0);
    let light = Light::Directional(DirectionalLight {
        direction: -Vec3::Y,
        irradiance: e,
        region: Some(MapRegion {
            center: Vec3::ZERO,
            size: 1.0,
        }),
    });
    let (tris, texcoords) = textured_floor(1.0, 4.0);
    let scene = textured_scene(tris, texcoords, kd, texture, vec![light.clone()]);
    let rsm = Rsm::render(&scene, &light, 64);
    assert_eq!(rsm.covered_texels(), 64 * 64);
    let mut flux = [0f64; 3];
    let mut incident = [0f64; 3];
    for j in 0..64 {
        for i in 0..64 {
            let k = (j * 64 + i) as usize;
            let inc = incident_flux(&rsm.frame, &light, i, j);
            for c in 0..3 {
                flux[c] += f64::from(rsm.flux[k][c]);
                incident[c] += f64::from(inc[c]);
            }
        }
    }
    for c in 0..3 {
        assert!(
            (incident[c] / f64::from(e[c]) - 1.0).abs() < 1e-5,
            "{incident:?}"
        );
        let expected = f64::from(kd[c]) * f64::from(mean[c]) * incident[c];
        let rel = flux[c] / expected - 1.0;
        println!(
            "channel {c}: sum Phi = {:.6}, Kd mean(texture) E A = {expected:.6} ({rel:+.1e})",
            flux[c]
        );
        assert!(rel.abs() < 1e-5, "channel {c}: {} vs {expected}", flux[c]);
    }
    // The flux is textured: its texels take both checker colours.
    let (lo, hi) = rsm.flux.iter().fold((f32::INFINITY, 0f32), |(lo, hi), f| {
        (lo.min(f.y), hi.max(f.y))
    });
    assert!(hi > 2.0 * lo, "flux {lo} .. {hi}");
}

#[test]
fn gbuffer_and_path_tracer_see_the_same_albedo() {
    // A floor with an 8 x 8 checker repeating 1.5 times (a non-integer number, so the wrap
    // is crossed) seen obliquely. For every pixel, a ray from the eye to the G-buffer's
    // position must hit the same point and find the same albedo. The two lookups get
    // barycentrics computed differently (the rasterizer's in f64, Moller-Trumbore in f32),
    // so they agree to the texture's Lipschitz constant times the distance between the two
    // texture coordinates: |d rho| <= Kd L |d uv|, with L = (largest step between
    // neighbouring texels) * 8 texels per unit of uv, and |d uv| <= s |d p| + 8 eps uv_max:
    // s = 1.5 / 2 m = 0.75 units of uv per metre times the distance between the two points,
    // plus the f32 rounding of the interpolation of uv (a few operations of relative error
    // eps = 2^-24 on values up to uv_max = 1.5); and 1e-6 for the albedo's own rounding.
    let (_, texture) = checker(8, [250, 40, 40], [30, 200, 90]);
    let step = (texture.texel(0, 0) - texture.texel(1, 0))
        .abs()
        .max_element();
    let lipschitz = step * 8.0;
    let s = 0.75f32;
    let kd = Vec3::new(1.0, 0.9, 0.8);
    let light = Light::Directional(DirectionalLight {
        direction: -Vec3::Y,
        irradiance: Vec3::ONE,
        region: None,
    });
    let (tris, texcoords) = textured_floor(1.0, 1.5);
    let scene = textured_scene(tris, texcoords, kd, texture, vec![light]);
    let g = camera_gbuffer(&scene);
    let bvh = SceneBvh::new(&scene.triangles);
    let eye = scene.camera.eye;
    let (mut checked, mut worst) = (0, 0f32);
    let mut seen = Vec::new();
    for k in 0..g.triangle.len() {
        if g.triangle[k] == NO_TRIANGLE {
            continue;
        }
        let p = g.position[k];
        let d = (p - eye).normalize();
        let hit = bvh
            .closest_hit(eye, d, 0.0, f32::INFINITY)
            .expect("the ray hits the floor");
        let y = SurfacePoint::at_hit(&scene, &bvh, &hit, d).expect("hit");
        assert_eq!(y.albedo, scene.albedo_at(hit.triangle, hit.barycentric));
        let dp = (y.position - p).length();
        let duv = s * dp + 8.0 * f32::EPSILON / 2.0 * 1.5;
        let tolerance = kd.max_element() * lipschitz * duv + 1e-6;
        let diff = (y.albedo - g.albedo[k]).abs().max_element();
        assert!(
            diff <= tolerance,
            "pixel {k}: G-buffer {} vs traced {} (|dp| = {dp:e}, tolerance {tolerance:e})",
            g.albedo[k],
            y.albedo
        );
        worst = worst.max(diff);
        checked += 1;
        seen.push(g.albedo[k].x);
    }
    println!("{checked} pixels, largest albedo difference {worst:e}");
    assert!(checked > 500);
    // The albedo really varies over the image (both checker colours are seen).
    let (lo, hi) = seen
        .iter()
        .fold((f32::INFINITY, 0f32), |(lo, hi), &a| (lo.min(a), hi.max(a)));
    assert!(hi > 5.0 * lo, "albedo {lo} .. {hi}");
}

#[test]
fn a_textured_obj_loads_through_the_scene_file() {
    // The scene format end to end: OBJ with `vt`, MTL with `map_Kd` relative to the MTL
    // file (in another directory than the OBJ), and the albedo at a texel centre.
    let dir = tempfile::tempdir().expect("tempdir");
    let root = dir.path();
    std::fs::create_dir_all(root.join("meshes/materials/textures")).expect("mkdir");
    let (rgb, texture) = checker(2, [255, 0, 0], [0, 0, 255]);
    image::RgbImage::from_raw(2, 2, rgb)
        .expect("image")
        .save(root.join("meshes/materials/textures/c.png"))
        .expect("save");
    std::fs::write(
        root.join("meshes/materials/floor.mtl"),
        "newmtl floor\nKd 0.5 0.5 0.5\nmap_Kd textures/c.png\n",
    )
    .expect("write");
    std::fs::write(
        root.join("meshes/floor.obj"),
        "mtllib materials/floor.mtl\nv -1 0 1\nv 1 0 1\nv 1 0 -1\nv -1 0 -1\n\
         vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nusemtl floor\nf 1/1 2/2 3/3 4/4\n",
    )
    .expect("write");
    std::fs::write(
        root.join("scene.toml"),
        "[camera]\neye = [0.0, 2.0, 2.0]\ntarget = [0.0, 0.0, 0.0]\nfov = 60.0\n\
         width = 8\nheight = 8\n\n[[mesh]]\nfile = \"meshes/floor.obj\"\n\n[[light]]\n\
         type = \"directional\"\ndirection = [0.0, -1.0, 0.0]\nirradiance = [1.0, 1.0, 1.0]\n",
    )
    .expect("write");
    let (scene, _) =
        rsm_reference::scene::file::load_scene(&root.join("scene.toml")).expect("load");
    assert_eq!(scene.textures.maps.len(), 1);
    assert_eq!(scene.textures.map(0), Some(&texture));
    assert_eq!(scene.textures.texcoords.len(), 2);
    // The point (-0.5, 0, -0.5) has uv (0.25, 0.75): texel (0, 0), the top-left (red).
    // It lies on triangle 1 (vertices 1, 3, 4) at barycentrics (b1, b2) = (0.25, 0.5).
    let t = &scene.triangles[1];
    let p = t.positions[0] * 0.25 + t.positions[1] * 0.25 + t.positions[2] * 0.5;
    assert_eq!(p, Vec3::new(-0.5, 0.0, -0.5));
    assert_eq!(
        scene.albedo_at(1, Vec2::new(0.25, 0.5)),
        Vec3::new(0.5, 0.0, 0.0)
    );
}
