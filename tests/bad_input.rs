//! A table of bad inputs given to the `rsm` program: scene files, OBJ, MTL, textures,
//! images given to `compare`, and command-line values.
//!
//! Each case names its input, the exit code (2: unusable input, 1: the output cannot be
//! written), fragments of the expected message; every case checks that no panic reached the
//! user and that nothing was written: after the run, the case's directory holds exactly the
//! input files it started with (no output, no temporary `.NAME.tmp-*` file).

mod common;

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::Command;

use glam::Vec3;
use rsm_reference::image::{Image, exr, png};

const SCENE: &str = r#"
[camera]
eye = [0.5, 0.5, -1.5]
target = [0.5, 0.5, 0.5]
fov = 45.0
width = 16
height = 12

[[mesh]]
file = "box.obj"

[[light]]
type = "spot"
position = [0.5, 0.9, 0.5]
direction = [0.0, -1.0, 0.0]
intensity = [1.0, 1.0, 1.0]
beam_angle = 50.0
cutoff_angle = 60.0

[rsm]
size = 16

[gather]
samples = 4
"#;

/// A floor and a back wall, one material.
const OBJ: &str = "mtllib box.mtl\nusemtl white\n\
v 0 0 0\nv 1 0 0\nv 1 0 1\nv 0 0 1\nv 0 1 1\nv 1 1 1\n\
f 1 2 3 4\nf 4 3 6 5\n";
const MTL: &str = "newmtl white\nKd 0.7 0.7 0.7\n";

/// Render options that keep every run tiny.
const TINY: &[&str] = &[
    "--width",
    "16",
    "--height",
    "12",
    "--rsm-size",
    "16",
    "--samples",
    "4",
];

/// The bytes of binary garbage (invalid UTF-8, NULs, random-looking bytes).
fn garbage() -> Vec<u8> {
    let mut x: u32 = 0x1234_5678;
    (0..512)
        .map(|_| {
            x ^= x << 13;
            x ^= x >> 17;
            x ^= x << 5;
            (x >> 24) as u8 | 0x80
        })
        .collect()
}

fn small_image(w: u32, h: u32) -> Image {
    let mut img = Image::new(w, h);
    for (k, p) in img.pixels.iter_mut().enumerate() {
        *p = Vec3::splat(k as f32 * 0.01);
    }
    img
}

fn exr_bytes(w: u32, h: u32) -> Vec<u8> {
    let dir = tempfile::tempdir().expect("tempdir");
    let p = dir.path().join("a.exr");
    let img = small_image(w, h);
    exr::write_layers(
        &p,
        w,
        h,
        &[exr::Layer {
            name: "",
            channels: exr::Channels::Rgb(&img.pixels),
        }],
    )
    .expect("write exr");
    std::fs::read(p).expect("read")
}

fn depth_only_exr_bytes() -> Vec<u8> {
    let dir = tempfile::tempdir().expect("tempdir");
    let p = dir.path().join("z.exr");
    let z = vec![1.0f32; 16 * 12];
    exr::write_layers(
        &p,
        16,
        12,
        &[exr::Layer {
            name: "depth",
            channels: exr::Channels::Depth(&z),
        }],
    )
    .expect("write exr");
    std::fs::read(p).expect("read")
}

/// A PNG whose header claims a width of 0 (valid chunk structure and CRCs).
fn zero_width_png() -> Vec<u8> {
    fn crc32(bytes: &[u8]) -> u32 {
        let mut c = 0xffff_ffffu32;
        for &b in bytes {
            c ^= u32::from(b);
            for _ in 0..8 {
                c = if c & 1 != 0 {
                    0xedb8_8320 ^ (c >> 1)
                } else {
                    c >> 1
                };
            }
        }
        !c
    }
    fn chunk(out: &mut Vec<u8>, kind: &[u8; 4], data: &[u8]) {
        out.extend((data.len() as u32).to_be_bytes());
        let mut body = kind.to_vec();
        body.extend(data);
        out.extend(&body);
        out.extend(crc32(&body).to_be_bytes());
    }
    let mut out = vec![0x89, b'P', b'N', b'G', 0x0d, 0x0a, 0x1a, 0x0a];
    // Width 0, height 1, 8-bit RGB, deflate, no filter, no interlace.
    chunk(&mut out, b"IHDR", &[0, 0, 0, 0, 0, 0, 0, 1, 8, 2, 0, 0, 0]);
    // An empty zlib stream.
    chunk(
        &mut out,
        b"IDAT",
        &[0x78, 0x9c, 0x03, 0x00, 0x00, 0x00, 0x00, 0x01],
    );
    chunk(&mut out, b"IEND", &[]);
    out
}

/// An 8-bit palette PNG, one row of the given indices, with `entries` palette entries.
fn palette_png_bytes(indices: &[u8], entries: usize) -> Vec<u8> {
    let mut out = Vec::new();
    let mut encoder = ::png::Encoder::new(&mut out, indices.len() as u32, 1);
    encoder.set_color(::png::ColorType::Indexed);
    encoder.set_depth(::png::BitDepth::Eight);
    encoder.set_palette(vec![128u8; entries * 3]);
    let mut writer = encoder.write_header().expect("header");
    writer.write_image_data(indices).expect("data");
    writer.finish().expect("finish");
    out
}

fn png_bytes(w: u32, h: u32) -> Vec<u8> {
    let dir = tempfile::tempdir().expect("tempdir");
    let p = dir.path().join("a.png");
    png::write_preview(&p, &small_image(w, h), 0.0).expect("write png");
    std::fs::read(p).expect("read")
}

/// What a case's directory holds before the run.
enum Entry {
    File(&'static str, Vec<u8>),
    Dir(&'static str),
}

fn file(name: &'static str, text: impl Into<Vec<u8>>) -> Entry {
    Entry::File(name, text.into())
}

/// One bad input.
struct Case {
    name: &'static str,
    /// Files and directories besides the defaults (a default is replaced by a file of the
    /// same name).
    entries: Vec<Entry>,
    /// The arguments, after the program name.
    args: Vec<String>,
    code: i32,
    expect: Vec<&'static str>,
}

/// Scene-file cases: `render scene.toml --out o` plus the tiny options.
fn scene_case(name: &'static str, scene: impl Into<Vec<u8>>, expect: &[&'static str]) -> Case {
    Case {
        name,
        entries: vec![file("scene.toml", scene)],
        args: render_args(&[]),
        code: 2,
        expect: expect.to_vec(),
    }
}

fn obj_case(name: &'static str, obj: impl Into<Vec<u8>>, expect: &[&'static str]) -> Case {
    Case {
        name,
        entries: vec![file("box.obj", obj)],
        args: render_args(&[]),
        code: 2,
        expect: expect.to_vec(),
    }
}

fn mtl_case(name: &'static str, mtl: impl Into<Vec<u8>>, expect: &[&'static str]) -> Case {
    Case {
        name,
        entries: vec![file("box.mtl", mtl)],
        args: render_args(&[]),
        code: 2,
        expect: expect.to_vec(),
    }
}

fn render_args(extra: &[&str]) -> Vec<String> {
    let mut a: Vec<String> = ["render", "scene.toml", "--out", "o"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    // The tiny options, except those the case sets itself.
    for pair in TINY.chunks(2) {
        if !extra.iter().any(|e| e.split('=').next() == Some(pair[0])) {
            a.extend(pair.iter().map(|s| s.to_string()));
        }
    }
    a.extend(extra.iter().map(|s| s.to_string()));
    a
}

fn cli_case(name: &'static str, args: &[&str], expect: &[&'static str]) -> Case {
    Case {
        name,
        entries: vec![],
        args: args.iter().map(|s| s.to_string()).collect(),
        code: 2,
        expect: expect.to_vec(),
    }
}

fn compare_case(
    name: &'static str,
    entries: Vec<Entry>,
    args: &[&str],
    expect: &[&'static str],
) -> Case {
    let mut a: Vec<String> = vec!["compare".into()];
    a.extend(args.iter().map(|s| s.to_string()));
    a.extend(
        ["--json=report.json", "--error-map", "map.png"]
            .iter()
            .map(|s| s.to_string()),
    );
    Case {
        name,
        entries,
        args: a,
        code: 2,
        expect: expect.to_vec(),
    }
}

fn with(scene: &str, from: &str, to: &str) -> String {
    assert!(scene.contains(from), "`{from}` not in the scene");
    scene.replacen(from, to, 1)
}

fn cases() -> Vec<Case> {
    let s = SCENE;
    let cornell_exr = exr_bytes(16, 12);
    let mut v = vec![
        // ---- scene files ----
        scene_case("empty scene file", "", &["scene.toml", "camera"]),
        scene_case("binary garbage scene file", garbage(), &["scene.toml"]),
        cli_case(
            "scene file is /dev/zero (an endless stream of NUL bytes)",
            &["render", "/dev/zero", "--out", "o"],
            &["/dev/zero", "NUL byte at offset 0"],
        ),
        scene_case(
            "mesh file is /dev/zero",
            with(s, "file = \"box.obj\"", "file = \"/dev/zero\""),
            &["/dev/zero", "NUL byte"],
        ),
        scene_case(
            "truncated scene file",
            &s[..s.find("target").unwrap() + 12],
            &["scene.toml", "line"],
        ),
        scene_case(
            "NaN camera eye",
            with(s, "eye = [0.5, 0.5, -1.5]", "eye = [nan, 0.5, -1.5]"),
            &["scene.toml", "camera.eye"],
        ),
        scene_case(
            "infinite light intensity",
            with(
                s,
                "intensity = [1.0, 1.0, 1.0]",
                "intensity = [inf, 1.0, 1.0]",
            ),
            &["scene.toml", "light[0].intensity"],
        ),
        scene_case(
            "absurd light intensity (finite in f32, overflows the images)",
            with(
                s,
                "intensity = [1.0, 1.0, 1.0]",
                "intensity = [3e38, 3e38, 3e38]",
            ),
            &["scene.toml", "light[0].intensity", "exceeds"],
        ),
        scene_case(
            "1e39 (overflows f32) in the camera",
            with(s, "eye = [0.5, 0.5, -1.5]", "eye = [1e39, 0.5, -1.5]"),
            &["scene.toml", "camera.eye"],
        ),
        scene_case(
            "negative width",
            with(s, "width = 16", "width = -16"),
            &["scene.toml", "line 6"],
        ),
        scene_case(
            "zero RSM size",
            with(s, "size = 16", "size = 0"),
            &["scene.toml", "rsm.size"],
        ),
        scene_case(
            "absurd RSM size in the file",
            with(s, "size = 16", "size = 100000"),
            &["scene.toml", "rsm.size", "GiB"],
        ),
        scene_case(
            "zero samples in the file",
            with(s, "samples = 4", "samples = 0"),
            &["scene.toml", "gather.samples"],
        ),
        scene_case(
            "negative r_max",
            with(s, "samples = 4", "samples = 4\nr_max = -0.1"),
            &["scene.toml", "gather.r_max"],
        ),
        scene_case(
            "duplicate key",
            with(s, "fov = 45.0", "fov = 45.0\nfov = 30.0"),
            &["scene.toml", "line", "duplicate"],
        ),
        scene_case(
            "unknown key",
            with(s, "fov = 45.0", "fov = 45.0\nfocal = 30.0"),
            &["scene.toml", "focal"],
        ),
        scene_case(
            "unknown table",
            format!("{s}\n[tonemap]\nexposure = 1\n"),
            &["scene.toml", "tonemap"],
        ),
        scene_case(
            "unknown light type",
            with(s, "type = \"spot\"", "type = \"area\""),
            &["scene.toml", "area"],
        ),
        scene_case(
            "camera 1e20 m away (not blamed on camera.up)",
            with(s, "eye = [0.5, 0.5, -1.5]", "eye = [0.5, 0.5, -1e20]"),
            &["scene.toml", "camera.eye", "too far apart"],
        ),
        scene_case(
            "camera 1e20 m away sideways",
            with(s, "eye = [0.5, 0.5, -1.5]", "eye = [-3e19, 0.5, -3e19]"),
            &["camera.eye", "too far apart"],
        ),
        Case {
            name: "--seed 2^64-1, beyond the documented 2^63-1",
            entries: vec![],
            args: render_args(&["--seed", "18446744073709551615"]),
            code: 2,
            expect: vec!["--seed", "18446744073709551615", "0..=2^63-1"],
        },
        Case {
            name: "--seed 2^63, one beyond the range",
            entries: vec![],
            args: render_args(&["--seed", "9223372036854775808"]),
            code: 2,
            expect: vec!["--seed", "out of range"],
        },
        scene_case(
            "camera up parallel to the view",
            with(s, "fov = 45.0", "fov = 45.0\nup = [0.0, 0.0, 2.0]"),
            &["scene.toml", "camera.up", "parallel"],
        ),
        scene_case(
            "camera target at the eye",
            with(s, "target = [0.5, 0.5, 0.5]", "target = [0.5, 0.5, -1.5]"),
            &["scene.toml", "camera.target"],
        ),
        scene_case(
            "field of view of 180 degrees",
            with(s, "fov = 45.0", "fov = 180.0"),
            &["scene.toml", "camera.fov"],
        ),
        scene_case(
            "field of view of 1e-45 degrees (renders black)",
            with(s, "fov = 45.0", "fov = 1e-45"),
            &["scene.toml", "camera.fov", "degrees per pixel"],
        ),
        scene_case(
            "field of view too small for the image height",
            with(s, "fov = 45.0", "fov = 1e-4"),
            &[
                "camera.fov",
                "12 rows",
                "smallest field of view for this height is 1.2e-4",
            ],
        ),
        scene_case(
            "spot cutoff of 90 degrees",
            with(s, "cutoff_angle = 60.0", "cutoff_angle = 90.0"),
            &["scene.toml", "light[0].cutoff_angle"],
        ),
        scene_case(
            "beam wider than the cutoff",
            with(s, "beam_angle = 50.0", "beam_angle = 70.0"),
            &["scene.toml", "light[0].beam_angle"],
        ),
        scene_case(
            "zero spot direction",
            with(
                s,
                "direction = [0.0, -1.0, 0.0]",
                "direction = [0.0, 0.0, 0.0]",
            ),
            &["scene.toml", "light[0].direction"],
        ),
        scene_case(
            "directional light with a zero-size region",
            format!(
                "{s}\n[[light]]\ntype = \"directional\"\ndirection = [0, -1, 0]\nirradiance = [1, 1, 1]\nregion = {{ center = [0.5, 0, 0.5], size = 0.0 }}\n"
            ),
            &["scene.toml", "light[1].region.size"],
        ),
        scene_case(
            "no mesh",
            with(s, "[[mesh]]\nfile = \"box.obj\"", ""),
            &["scene.toml", "[[mesh]]"],
        ),
        scene_case(
            "empty mesh file name",
            with(s, "file = \"box.obj\"", "file = \" \""),
            &["scene.toml", "mesh[0].file"],
        ),
        scene_case(
            "unknown estimator in the file",
            with(s, "samples = 4", "samples = 4\nestimator = \"magic\""),
            &["scene.toml", "gather.estimator", "magic"],
        ),
        scene_case(
            "zero min_distance",
            with(s, "samples = 4", "samples = 4\nmin_distance = 0.0"),
            &["scene.toml", "gather.min_distance"],
        ),
        scene_case(
            "spot light on the floor (inside a wall)",
            with(
                s,
                "position = [0.5, 0.9, 0.5]",
                "position = [0.5, 0.0, 0.5]",
            ),
            &["scene.toml", "light[0].position", "surface"],
        ),
        scene_case(
            "spot light on the back wall's plane",
            with(
                s,
                "position = [0.5, 0.9, 0.5]",
                "position = [0.3, 0.4, 1.0]",
            ),
            &["light[0].position", "inside a wall"],
        ),
        scene_case(
            "point light on the floor (inside a wall)",
            format!(
                "{}\n[[light]]\ntype = \"point\"\nposition = [0.5, 0.0, 0.5]\nintensity = [1, 1, 1]\n",
                s
            ),
            &["scene.toml", "light[1].position", "inside a wall"],
        ),
        scene_case(
            "point light with an unknown key",
            format!(
                "{}\n[[light]]\ntype = \"point\"\nposition = [0.5, 0.5, 0.5]\nintensity = [1, 1, 1]\ndirection = [0, -1, 0]\n",
                s
            ),
            &["scene.toml", "direction"],
        ),
        scene_case(
            "point light with a negative intensity",
            format!(
                "{}\n[[light]]\ntype = \"point\"\nposition = [0.5, 0.5, 0.5]\nintensity = [1, -1, 1]\n",
                s
            ),
            &["scene.toml", "light[1].intensity", "non-negative"],
        ),
        scene_case(
            "point light without a position",
            format!(
                "{}\n[[light]]\ntype = \"point\"\nintensity = [1, 1, 1]\n",
                s
            ),
            &["scene.toml", "position"],
        ),
        Case {
            name: "cube map too large for a point light",
            entries: vec![file(
                "scene.toml",
                format!(
                    "{s}\n[[light]]\ntype = \"point\"\nposition = [0.5, 0.5, 0.5]\nintensity = [1, 1, 1]\n"
                ),
            )],
            args: render_args(&["--rsm-size", "4000"]),
            code: 2,
            expect: vec!["rsm.size", "cube map", "3344"],
        },
        Case {
            name: "mesh path is a directory",
            entries: vec![Entry::Dir("meshes")],
            args: render_args(&[]),
            code: 2,
            expect: vec!["meshes", "directory"],
        },
        Case {
            name: "scene path is a directory",
            entries: vec![Entry::Dir("adir")],
            args: vec!["render".into(), "adir".into(), "--out".into(), "o".into()],
            code: 2,
            expect: vec!["adir", "directory"],
        },
        cli_case(
            "missing scene file",
            &["render", "nothere.toml", "--out", "o"],
            &["nothere.toml"],
        ),
        // ---- OBJ ----
        obj_case(
            "empty OBJ",
            "",
            &["scene.toml", "no non-degenerate triangle"],
        ),
        obj_case("binary garbage OBJ", garbage(), &["box.obj"]),
        obj_case(
            "truncated OBJ (a face cut short)",
            &OBJ[..OBJ.len() - 6],
            &["box.obj:10", "face"],
        ),
        obj_case(
            "only degenerate triangles",
            "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\nf 1 1 2\n",
            &["no non-degenerate triangle", "2 degenerate skipped"],
        ),
        obj_case(
            "NaN vertex",
            "v 0 0 0\nv nan 0 0\nv 0 0 1\nf 1 2 3\n",
            &["box.obj:2", "finite"],
        ),
        obj_case(
            "1e39 vertex",
            "v 0 0 0\nv 1e39 0 0\nv 0 0 1\nf 1 2 3\n",
            &["box.obj:2", "finite"],
        ),
        obj_case(
            "face index out of range",
            "v 0 0 0\nv 1 0 0\nv 0 0 1\nf 1 2 4\n",
            &["box.obj:4", "out of range"],
        ),
        obj_case(
            "face index zero",
            "v 0 0 0\nv 1 0 0\nv 0 0 1\nf 0 1 2\n",
            &["box.obj:4", "index 0"],
        ),
        obj_case(
            "huge face index",
            "v 0 0 0\nv 1 0 0\nv 0 0 1\nf 1 2 99999999999999999999999\n",
            &["box.obj:4"],
        ),
        obj_case(
            "usemtl of an unknown material",
            "mtllib box.mtl\nusemtl black\nv 0 0 0\nv 1 0 0\nv 0 0 1\nf 1 2 3\n",
            &["box.obj:2", "black"],
        ),
        obj_case(
            "missing material library",
            "mtllib gone.mtl\nv 0 0 0\nv 1 0 0\nv 0 0 1\nf 1 2 3\n",
            &["box.obj:1", "gone.mtl"],
        ),
        obj_case(
            "line continuation",
            "v 0 0 \\\n0\n",
            &["box.obj:1", "continuation"],
        ),
        // ---- MTL ----
        mtl_case(
            "empty MTL (material not defined)",
            "",
            &["box.obj:2", "white"],
        ),
        mtl_case("binary garbage MTL", garbage(), &["box.mtl"]),
        obj_case(
            "material library is /dev/zero",
            OBJ.replace("mtllib box.mtl", "mtllib /dev/zero"),
            &["/dev/zero", "NUL byte"],
        ),
        mtl_case(
            "texture is /dev/zero (not an empty file)",
            "newmtl white\nmap_Kd /dev/zero\n",
            &["box.mtl:2", "/dev/zero", "not a regular file"],
        ),
        mtl_case(
            "Kd above one",
            "newmtl white\nKd 1.5 0.7 0.7\n",
            &["box.mtl:2", "Kd"],
        ),
        mtl_case(
            "one-value Kd (tobj panics on it)",
            "newmtl white\nKd 0.5\n",
            &["box.mtl:2", "Kd"],
        ),
        mtl_case(
            "NaN Kd",
            "newmtl white\nKd nan 0.5 0.5\n",
            &["box.mtl:2", "finite"],
        ),
        mtl_case(
            "duplicate material",
            "newmtl white\nKd 0.5 0.5 0.5\nnewmtl white\n",
            &["box.mtl:3", "already defined"],
        ),
        // ---- textures ----
        mtl_case(
            "texture file missing",
            "newmtl white\nKd 0.7 0.7 0.7\nmap_Kd wood.png\n",
            &["box.mtl:3", "map_Kd", "`white`", "wood.png"],
        ),
        Case {
            name: "texture is not an image",
            entries: vec![
                file("box.mtl", "newmtl white\nmap_Kd notes.png\n"),
                file("notes.png", "these are notes, not a picture\n"),
            ],
            args: render_args(&[]),
            code: 2,
            expect: vec!["box.mtl:2", "`white`", "notes.png", "not a PNG or JPEG"],
        },
        Case {
            name: "texture is a palette PNG with an index beyond its palette",
            entries: vec![
                file("box.mtl", "newmtl white\nmap_Kd pal.png\n"),
                file("pal.png", palette_png_bytes(&[0, 1, 7, 2], 4)),
            ],
            args: render_args(&[]),
            code: 2,
            expect: vec!["box.mtl:2", "pal.png", "column 2", "index 7", "4 entries"],
        },
        Case {
            name: "texture is a palette PNG using index 255 of a 255-entry palette",
            entries: vec![
                file("box.mtl", "newmtl white\nmap_Kd pal.png\n"),
                file("pal.png", palette_png_bytes(&[255, 0], 255)),
            ],
            args: render_args(&[]),
            code: 2,
            expect: vec!["pal.png", "index 255", "255 entries"],
        },
        Case {
            name: "texture is an empty (zero-byte) file",
            entries: vec![
                file("box.mtl", "newmtl white\nmap_Kd empty.png\n"),
                file("empty.png", ""),
            ],
            args: render_args(&[]),
            code: 2,
            expect: vec!["box.mtl:2", "`white`", "empty.png", "empty (0 bytes)"],
        },
        Case {
            name: "texture is a PNG of zero width",
            entries: vec![
                file("box.mtl", "newmtl white\nmap_Kd zero.png\n"),
                file("zero.png", zero_width_png()),
            ],
            args: render_args(&[]),
            code: 2,
            expect: vec!["box.mtl:2", "`white`", "zero.png"],
        },
        Case {
            name: "texture is a truncated PNG",
            entries: vec![
                file("box.mtl", "newmtl white\nmap_Kd cut.png\n"),
                file("cut.png", png_bytes(4, 4)[..40].to_vec()),
            ],
            args: render_args(&[]),
            code: 2,
            expect: vec!["box.mtl:2", "`white`", "cut.png"],
        },
        Case {
            name: "texture path is a directory",
            entries: vec![
                file("box.mtl", "newmtl white\nmap_Kd tex.png\n"),
                Entry::Dir("tex.png"),
            ],
            args: render_args(&[]),
            code: 2,
            expect: vec!["box.mtl:2", "`white`", "tex.png", "directory"],
        },
        mtl_case(
            "texture option (map_Kd -s) is refused, not ignored",
            "newmtl white\nmap_Kd -s 2 2 1 wood.png\n",
            &["box.mtl:2", "`white`", "`-s`", "not supported"],
        ),
        mtl_case(
            "map_Kd without a file name",
            "newmtl white\nmap_Kd\n",
            &["box.mtl:2", "`white`", "file name"],
        ),
        mtl_case(
            "map_Kd before newmtl",
            "map_Kd wood.png\nnewmtl white\n",
            &["box.mtl:1", "before any `newmtl`"],
        ),
        mtl_case(
            "two map_Kd in one material",
            "newmtl white\nmap_Kd a.png\nmap_Kd b.png\n",
            &["box.mtl:3", "`white`", "second `map_Kd`", "line 2"],
        ),
        Case {
            name: "textured material on faces without texture coordinates",
            entries: vec![
                file("box.mtl", "newmtl white\nmap_Kd t.png\n"),
                file("t.png", png_bytes(2, 2)),
            ],
            args: render_args(&[]),
            code: 2,
            expect: vec!["box.obj:9", "`white`", "texture coordinates", "v/vt"],
        },
        obj_case(
            "face mixing vertices with and without texture coordinates",
            "v 0 0 0\nv 1 0 0\nv 1 0 1\nvt 0 0\nf 1/1 2 3\n",
            &["box.obj:5", "mixes", "texture coordinates"],
        ),
        // ---- command-line values ----
        Case {
            name: "absurd RSM size (100000^2) is refused before allocating",
            entries: vec![],
            args: render_args(&["--rsm-size", "100000"]),
            code: 2,
            expect: vec!["rsm.size", "GiB"],
        },
        Case {
            name: "absurd image size",
            entries: vec![],
            args: render_args(&["--width", "100000"]),
            code: 2,
            expect: vec!["camera.width"],
        },
        Case {
            name: "absurd pixel count and RSM (16384^2, 8192^2)",
            entries: vec![],
            args: render_args(&[
                "--width",
                "16384",
                "--height",
                "16384",
                "--rsm-size",
                "8192",
            ]),
            code: 2,
            expect: vec!["pixels", "GiB"],
        },
        Case {
            name: "zero height",
            entries: vec![],
            args: render_args(&["--height", "0"]),
            code: 2,
            expect: vec!["camera.height"],
        },
        Case {
            name: "negative width",
            entries: vec![],
            args: render_args(&["--width=-3"]),
            code: 2,
            expect: vec!["--width"],
        },
        Case {
            name: "zero samples",
            entries: vec![],
            args: render_args(&["--samples", "0"]),
            code: 2,
            expect: vec!["gather.samples"],
        },
        Case {
            name: "absurd samples",
            entries: vec![],
            args: render_args(&["--samples", "4000000000"]),
            code: 2,
            expect: vec!["gather.samples"],
        },
        Case {
            name: "infinite r_max",
            entries: vec![],
            args: render_args(&["--r-max", "inf"]),
            code: 2,
            expect: vec!["r_max"],
        },
        Case {
            name: "negative r_max",
            entries: vec![],
            args: render_args(&["--r-max=-0.1"]),
            code: 2,
            expect: vec!["r_max"],
        },
        Case {
            name: "1e39 r_max",
            entries: vec![],
            args: render_args(&["--r-max", "1e39"]),
            code: 2,
            expect: vec!["r_max"],
        },
        Case {
            name: "NaN min distance",
            entries: vec![],
            args: render_args(&["--min-distance", "NaN"]),
            code: 2,
            expect: vec!["min_distance"],
        },
        Case {
            name: "unknown estimator",
            entries: vec![],
            args: render_args(&["--estimator", "magic"]),
            code: 2,
            expect: vec!["magic", "unbiased"],
        },
        Case {
            name: "zero threads",
            entries: vec![],
            args: render_args(&["--threads", "0"]),
            code: 2,
            expect: vec!["--threads"],
        },
        Case {
            name: "absurd threads",
            entries: vec![],
            args: render_args(&["--threads", "100000"]),
            code: 2,
            expect: vec!["--threads"],
        },
        Case {
            name: "NaN exposure",
            entries: vec![],
            args: render_args(&["--exposure", "NaN"]),
            code: 2,
            expect: vec!["--exposure"],
        },
        Case {
            name: "not a number",
            entries: vec![],
            args: render_args(&["--samples", "many"]),
            code: 2,
            expect: vec!["--samples"],
        },
        Case {
            name: "one reference sample per pixel",
            entries: vec![],
            args: ["reference", "scene.toml", "--out", "o", "--spp", "1"]
                .iter()
                .map(|s| s.to_string())
                .chain(TINY.iter().map(|s| s.to_string()))
                .collect(),
            code: 2,
            expect: vec!["--spp"],
        },
        Case {
            name: "absurd reference samples for the study",
            entries: vec![],
            args: ["study", "scene.toml", "--out", "o", "--spp", "4000000000"]
                .iter()
                .map(|s| s.to_string())
                .chain(TINY.iter().map(|s| s.to_string()))
                .collect(),
            code: 2,
            expect: vec!["--spp"],
        },
        Case {
            name: "export with zero RSM size",
            entries: vec![],
            args: ["export", "scene.toml", "--out", "o", "--rsm-size", "0"]
                .iter()
                .map(|s| s.to_string())
                .collect(),
            code: 2,
            expect: vec!["rsm.size"],
        },
        cli_case("unknown subcommand", &["paint"], &["paint"]),
        // ---- unwritable outputs (exit 1, the message names the path) ----
        Case {
            name: "output directory below a regular file",
            entries: vec![file("blocker", "x")],
            args: ["render", "scene.toml", "--out", "blocker/o"]
                .iter()
                .map(|s| s.to_string())
                .chain(TINY.iter().map(|s| s.to_string()))
                .collect(),
            code: 1,
            expect: vec!["cannot write", "blocker/o"],
        },
        Case {
            name: "output directory is a regular file",
            entries: vec![file("taken", "x")],
            args: ["study", "scene.toml", "--out", "taken", "--spp", "2"]
                .iter()
                .map(|s| s.to_string())
                .chain(TINY.iter().map(|s| s.to_string()))
                .collect(),
            code: 1,
            expect: vec!["cannot write", "taken"],
        },
        Case {
            name: "export output below a regular file",
            entries: vec![file("blocker", "x")],
            args: ["export", "scene.toml", "--out", "blocker/e"]
                .iter()
                .map(|s| s.to_string())
                .chain(TINY.iter().map(|s| s.to_string()))
                .collect(),
            code: 1,
            expect: vec!["cannot write", "blocker/e"],
        },
        Case {
            name: "reference output below a regular file",
            entries: vec![file("blocker", "x")],
            args: [
                "reference",
                "scene.toml",
                "--out",
                "blocker/r",
                "--spp",
                "2",
            ]
            .iter()
            .map(|s| s.to_string())
            // `reference` does not offer the gather's `--samples`.
            .chain(TINY.iter().take(6).map(|s| s.to_string()))
            .collect(),
            code: 1,
            expect: vec!["cannot write", "blocker/r"],
        },
    ];
    // ---- images given to `compare` ----
    v.extend([
        compare_case(
            "empty candidate",
            vec![file("a.exr", ""), file("b.exr", cornell_exr.clone())],
            &["a.exr", "b.exr"],
            &["a.exr"],
        ),
        compare_case(
            "binary garbage EXR",
            vec![file("a.exr", garbage()), file("b.exr", cornell_exr.clone())],
            &["a.exr", "b.exr"],
            &["a.exr"],
        ),
        compare_case(
            "truncated EXR",
            vec![
                file("a.exr", cornell_exr[..cornell_exr.len() / 2].to_vec()),
                file("b.exr", cornell_exr.clone()),
            ],
            &["a.exr", "b.exr"],
            &["a.exr"],
        ),
        compare_case(
            "EXR with no RGB channels",
            vec![
                file("z.exr", depth_only_exr_bytes()),
                file("b.exr", cornell_exr.clone()),
            ],
            &["z.exr", "b.exr"],
            &["z.exr", "depth.Z"],
        ),
        compare_case(
            "mismatched sizes",
            vec![
                file("a.exr", exr_bytes(8, 6)),
                file("b.exr", cornell_exr.clone()),
            ],
            &["a.exr", "b.exr"],
            &["8x6", "16x12"],
        ),
        compare_case(
            "missing EXR layer",
            vec![
                file("a.exr", cornell_exr.clone()),
                file("b.exr", cornell_exr.clone()),
            ],
            &["a.exr", "b.exr", "--layer", "indirect"],
            &["indirect"],
        ),
        compare_case(
            "truncated PNG",
            vec![
                file("a.png", png_bytes(16, 12)[..40].to_vec()),
                file("b.png", png_bytes(16, 12)),
            ],
            &["a.png", "b.png"],
            &["a.png"],
        ),
        compare_case(
            "garbage PNG",
            vec![file("a.png", garbage()), file("b.png", png_bytes(16, 12))],
            &["a.png", "b.png"],
            &["a.png"],
        ),
        compare_case(
            "PNG against EXR of another size",
            vec![
                file("a.png", png_bytes(4, 4)),
                file("b.exr", cornell_exr.clone()),
            ],
            &["a.png", "b.exr"],
            &["4x4", "16x12"],
        ),
        Case {
            name: "compare: --json names the candidate",
            entries: vec![
                file("c.exr", cornell_exr.clone()),
                file("r.exr", cornell_exr.clone()),
            ],
            args: ["compare", "c.exr", "r.exr", "--json=c.exr"]
                .map(String::from)
                .to_vec(),
            code: 3,
            expect: vec!["c.exr", "an input of this run"],
        },
        Case {
            name: "compare: --error-map names the reference by another path",
            entries: vec![
                file("c.exr", cornell_exr.clone()),
                file("r.exr", cornell_exr.clone()),
                Entry::Dir("sub"),
            ],
            args: [
                "compare",
                "c.exr",
                "r.exr",
                "--no-flip",
                "--error-map",
                "sub/../r.exr",
            ]
            .map(String::from)
            .to_vec(),
            code: 3,
            expect: vec!["r.exr", "an input of this run"],
        },
        Case {
            name: "compare: --json aimed at a device node (/dev/null)",
            entries: vec![
                file("c.exr", cornell_exr.clone()),
                file("r.exr", cornell_exr.clone()),
            ],
            args: ["compare", "c.exr", "r.exr", "--json=/dev/null"]
                .map(String::from)
                .to_vec(),
            code: 3,
            expect: vec!["/dev/null", "a device node"],
        },
        Case {
            name: "compare: --error-map aimed at a directory",
            entries: vec![
                file("c.exr", cornell_exr.clone()),
                file("r.exr", cornell_exr.clone()),
                Entry::Dir("maps"),
            ],
            args: ["compare", "c.exr", "r.exr", "--error-map", "maps"]
                .map(String::from)
                .to_vec(),
            code: 3,
            expect: vec!["maps", "a directory"],
        },
        Case {
            name: "render --out under /proc (cannot take files) fails before the work",
            entries: vec![],
            args: ["render", "--out", "/proc/rsm-out"]
                .map(String::from)
                .to_vec(),
            code: 1,
            expect: vec!["/proc/rsm-out", "cannot create a file in /proc"],
        },
        compare_case(
            "missing reference",
            vec![file("a.exr", cornell_exr.clone())],
            &["a.exr", "nothere.exr"],
            &["nothere.exr"],
        ),
        compare_case(
            "reference is a directory",
            vec![file("a.exr", cornell_exr.clone()), Entry::Dir("d.exr")],
            &["a.exr", "d.exr"],
            &["d.exr"],
        ),
        compare_case(
            "unknown transfer",
            vec![
                file("a.png", png_bytes(16, 12)),
                file("b.png", png_bytes(16, 12)),
            ],
            &["a.png", "b.png", "--transfer", "gamma"],
            &["--transfer", "gamma"],
        ),
        compare_case(
            "FLIP at 1e9 pixels per degree (memory without bound)",
            vec![
                file("a.exr", cornell_exr.clone()),
                file("b.exr", cornell_exr.clone()),
            ],
            &["a.exr", "b.exr", "--pixels-per-degree", "1e9"],
            &["--pixels-per-degree", "1000000000", "(0, 1000]"],
        ),
        compare_case(
            "FLIP at NaN pixels per degree",
            vec![
                file("a.exr", cornell_exr.clone()),
                file("b.exr", cornell_exr.clone()),
            ],
            &["a.exr", "b.exr", "--pixels-per-degree", "NaN"],
            &["--pixels-per-degree", "out of range"],
        ),
        compare_case(
            "infinite exposure",
            vec![
                file("a.exr", cornell_exr.clone()),
                file("b.exr", cornell_exr.clone()),
            ],
            &["a.exr", "b.exr", "--exposure", "inf"],
            &["--exposure"],
        ),
    ]);
    v
}

/// Every file and directory under `root`, relative to it.
fn listing(root: &Path) -> BTreeSet<PathBuf> {
    let mut out = BTreeSet::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).expect("read_dir") {
            let p = e.expect("entry").path();
            out.insert(p.strip_prefix(root).expect("prefix").to_path_buf());
            if p.is_dir() {
                stack.push(p);
            }
        }
    }
    out
}

/// Runs one case in a fresh directory (with `env` set for the program and a FIFO at each
/// of `fifos`); the problems found, or `None`.
fn run_case(case: &Case, env: &[(&str, &str)], fifos: &[&str]) -> Option<String> {
    let dir = tempfile::tempdir().expect("tempdir");
    let root = dir.path();
    std::fs::write(root.join("scene.toml"), SCENE).expect("write");
    std::fs::write(root.join("box.obj"), OBJ).expect("write");
    std::fs::write(root.join("box.mtl"), MTL).expect("write");
    for e in &case.entries {
        match e {
            Entry::File(name, bytes) => std::fs::write(root.join(name), bytes).expect("write"),
            Entry::Dir(name) => std::fs::create_dir(root.join(name)).expect("mkdir"),
        }
    }
    for f in fifos {
        let made = Command::new("mkfifo")
            .arg(root.join(f))
            .status()
            .expect("run mkfifo");
        assert!(made.success(), "mkfifo {f}");
    }
    if case.name == "mesh path is a directory" {
        std::fs::write(root.join("scene.toml"), SCENE.replace("box.obj", "meshes")).expect("write");
    }
    let before = listing(root);
    let (code, _, stderr) = common::rsm_env(&case.args, root, env);
    let after = listing(root);
    let mut problems = Vec::new();
    if code != case.code {
        problems.push(format!("exit code {code}, expected {}", case.code));
    }
    for f in &case.expect {
        if !stderr.contains(f) {
            problems.push(format!("`{f}` not in the message"));
        }
    }
    if stderr.contains("panicked") || stderr.contains("RUST_BACKTRACE") {
        problems.push("a panic reached the user".into());
    }
    let created: Vec<_> = after.difference(&before).collect();
    if !created.is_empty() {
        problems.push(format!("created {created:?}"));
    }
    if problems.is_empty() {
        return None;
    }
    Some(format!(
        "{}: {}\n  args {:?}\n  stderr: {}",
        case.name,
        problems.join("; "),
        case.args,
        stderr.trim()
    ))
}

#[test]
fn bad_inputs_are_refused_cleanly_and_nothing_is_written() {
    let cases = cases();
    let extra = extra_cases();
    assert!(cases.len() >= 30, "only {} cases", cases.len());
    let mut failures: Vec<String> = cases
        .iter()
        .filter_map(|case| run_case(case, &[], &[]))
        .collect();
    failures.extend(
        extra
            .iter()
            .filter_map(|x| run_case(&x.case, &x.env, &x.fifos)),
    );
    let total = cases.len() + extra.len();
    eprintln!("{total} bad-input cases run");
    assert!(
        failures.is_empty(),
        "{} of {} cases failed:\n{}",
        failures.len(),
        total,
        failures.join("\n")
    );
}

/// Degenerate and zero-area triangles are skipped and counted, not fatal.
#[test]
fn degenerate_triangles_are_skipped_and_counted() {
    let dir = tempfile::tempdir().expect("tempdir");
    let root = dir.path();
    std::fs::write(root.join("scene.toml"), SCENE).expect("write");
    let obj = format!("{OBJ}v 0 0 0\nv 0.5 0 0\nv 1 0 0\nf 7 8 9\nf 1 1 2\nf 3 3 3\n");
    std::fs::write(root.join("box.obj"), obj).expect("write");
    std::fs::write(root.join("box.mtl"), MTL).expect("write");
    let mut args = render_args(&["--json"]);
    args.extend(["--threads".into(), "1".into()]);
    let (code, stdout, stderr) = common::rsm(&args, root);
    assert_eq!(code, 0, "{stderr}");
    let v: serde_json::Value = serde_json::from_str(&stdout).expect("json");
    assert_eq!(v["skipped_triangles"], 3);
    assert_eq!(v["parameters"]["triangles"], 4);
}

/// A full stderr keeps an error's exit status (it was 101, a panic), and a full stdout
/// never panics a command that succeeds (compare's summary was a plain `print!`).
#[cfg(target_os = "linux")]
#[test]
fn full_stdout_and_stderr_keep_the_exit_status() {
    use std::process::Stdio;
    let full = || std::fs::OpenOptions::new().write(true).open("/dev/full");
    if full().is_err() {
        return;
    }
    let dir = tempfile::tempdir().expect("tempdir");
    let root = dir.path();
    let a = root.join("a.exr");
    std::fs::write(&a, exr_bytes(16, 12)).expect("write");
    let run = |args: &[&str], to_stdout: bool| {
        let mut c = Command::new(env!("CARGO_BIN_EXE_rsm"));
        c.args(args).current_dir(root).stdin(Stdio::null());
        let f = full().expect("/dev/full");
        if to_stdout {
            c.stdout(f).stderr(Stdio::piped());
        } else {
            c.stderr(f).stdout(Stdio::piped());
        }
        c.output().expect("run rsm").status.code()
    };
    // Errors with a full stderr: a missing scene (2), an unknown flag (clap, 2), a compare
    // of a missing file (2), an output that cannot be written (1).
    assert_eq!(run(&["render", "missing.toml"], false), Some(2));
    assert_eq!(run(&["render", "--no-such-flag"], false), Some(2));
    assert_eq!(run(&["compare", "a.exr", "missing.exr"], false), Some(2));
    assert_eq!(run(&["render", "--out", "/proc/rsm-out"], false), Some(1));
    // Successes with a full stdout.
    assert_eq!(
        run(&["compare", "a.exr", "a.exr", "--no-flip"], true),
        Some(0)
    );
    assert_eq!(run(&["compare", "a.exr", "a.exr"], true), Some(0));
    assert_eq!(run(&["compare", "a.exr", "a.exr", "--json"], true), Some(0));
    assert_eq!(run(&["--help"], true), Some(0));
}

/// A case that needs the environment or FIFOs.
struct Extra {
    case: Case,
    /// Environment variables set for the program.
    env: Vec<(&'static str, &'static str)>,
    /// FIFOs (named pipes) made before the run, relative to the case's directory.
    fifos: Vec<&'static str>,
}

fn plain(case: Case) -> Extra {
    Extra {
        case,
        env: vec![],
        fifos: vec![],
    }
}

/// The memory limit the cases that test it run under (GiB), so that the outcome does not
/// depend on the machine's memory.
const LIMIT: (&str, &str) = ("RSM_MEMORY_LIMIT", "8");

/// `SCENE` with `n` more lights of `kind` (`spot` or `point`) at the same place.
fn with_lights(n: usize, kind: &str) -> String {
    let mut s = SCENE.to_owned();
    for _ in 0..n {
        s.push_str(&format!(
            "\n[[light]]\ntype = \"{kind}\"\nposition = [0.5, 0.9, 0.5]\n{}intensity = [1, 1, 1]\n",
            if kind == "spot" {
                "direction = [0.0, -1.0, 0.0]\n"
            } else {
                ""
            }
        ));
    }
    s
}

/// An MTL of `white` (untextured, the one the faces use) and one material per texture.
fn textured_mtl(textures: &[&str]) -> String {
    let mut s = MTL.to_owned();
    for (k, t) in textures.iter().enumerate() {
        s.push_str(&format!("newmtl tex{k}\nKd 1 1 1\nmap_Kd {t}\n"));
    }
    s
}

/// `args` as owned strings, then the tiny options the command offers (`rsm reference`
/// runs no gather: no `--samples`).
fn tiny(args: &[&str]) -> Vec<String> {
    let gather = args.first() != Some(&"reference");
    let options = TINY
        .chunks(2)
        .filter(|pair| gather || pair[0] != "--samples")
        .flatten();
    args.iter().chain(options).map(|s| s.to_string()).collect()
}

/// Cases of the run's totals, of outputs that would replace inputs or special files, and
/// of messages that must name what the user wrote.
fn extra_cases() -> Vec<Extra> {
    let s = SCENE;
    let texture = png_bytes(4, 4);
    let mut v = vec![
        // ---- endless and unbounded inputs ----
        plain(cli_case(
            "scene file is /dev/urandom (endless random bytes)",
            &["render", "/dev/urandom", "--out", "o"],
            &["/dev/urandom", "NUL byte"],
        )),
        plain(scene_case(
            "mesh file is /dev/urandom",
            with(s, "file = \"box.obj\"", "file = \"/dev/urandom\""),
            &["/dev/urandom", "NUL byte"],
        )),
        plain(obj_case(
            "material library is /dev/urandom",
            OBJ.replace("mtllib box.mtl", "mtllib /dev/urandom"),
            &["box.obj:1", "/dev/urandom", "NUL byte"],
        )),
        plain(mtl_case(
            "texture is /dev/urandom",
            textured_mtl(&["/dev/urandom"]),
            &["box.mtl:5", "/dev/urandom", "not a regular file"],
        )),
        plain(mtl_case(
            "texture is /dev/null (a device, not an empty file)",
            textured_mtl(&["/dev/null"]),
            &["box.mtl:5", "/dev/null", "not a regular file"],
        )),
        // ---- the run's total memory ----
        Extra {
            case: Case {
                name: "512 spot lights at --rsm-size 1024 (48 GiB of maps)",
                entries: vec![file("scene.toml", with_lights(511, "spot"))],
                args: render_args(&["--rsm-size", "1024"]),
                code: 2,
                expect: vec![
                    "memory",
                    "48.",
                    "RSMs: 512 light(s)",
                    "8.0 GiB",
                    "RSM_MEMORY_LIMIT=8",
                    // The term names the flag the user gave.
                    "--rsm-size (rsm.size) 1024",
                ],
            },
            env: vec![LIMIT],
            fifos: vec![],
        },
        Extra {
            case: Case {
                name: "64 point lights at --rsm-size 2048 (6 faces each)",
                entries: vec![file("scene.toml", with_lights(64, "point"))],
                args: render_args(&["--rsm-size", "2048"]),
                code: 2,
                expect: vec!["memory", "64 of them cube maps", "biggest terms"],
            },
            env: vec![LIMIT],
            fifos: vec![],
        },
        Extra {
            case: Case {
                name: "a study of 8192x8192 pixels (its images, not one of them, are too many)",
                entries: vec![],
                args: [
                    "study",
                    "scene.toml",
                    "--out",
                    "o",
                    "--spp",
                    "2",
                    "--width",
                    "8192",
                    "--height",
                    "8192",
                ]
                .map(String::from)
                .to_vec(),
                code: 2,
                expect: vec!["memory", "8192x8192", "RSM_MEMORY_LIMIT=8"],
            },
            env: vec![LIMIT],
            fifos: vec![],
        },
        Extra {
            case: Case {
                name: "an export of 4 lights at --rsm-size 8192",
                entries: vec![file("scene.toml", with_lights(3, "spot"))],
                args: ["export", "scene.toml", "--out", "o", "--rsm-size", "8192"]
                    .map(String::from)
                    .to_vec(),
                code: 2,
                expect: vec!["memory", "RSMs: 4 light(s)"],
            },
            env: vec![LIMIT],
            fifos: vec![],
        },
        Extra {
            case: Case {
                name: "textures, each within its limit, beyond the run's limit together",
                entries: vec![
                    file("box.mtl", textured_mtl(&["a.png", "b.png", "c.png"])),
                    file("a.png", png_bytes(512, 512)),
                    file("b.png", png_bytes(512, 512)),
                    file("c.png", png_bytes(512, 512)),
                ],
                args: render_args(&[]),
                code: 2,
                expect: vec!["box.mtl:11", "c.png", "memory limit", "RSM_MEMORY_LIMIT"],
            },
            env: vec![("RSM_MEMORY_LIMIT", "0.01")],
            fifos: vec![],
        },
        Extra {
            case: Case {
                name: "RSM_MEMORY_LIMIT that is not a number",
                entries: vec![],
                args: render_args(&[]),
                code: 2,
                expect: vec!["RSM_MEMORY_LIMIT", "lots", "positive number of GiB"],
            },
            env: vec![("RSM_MEMORY_LIMIT", "lots")],
            fifos: vec![],
        },
        Extra {
            case: Case {
                name: "RSM_MEMORY_LIMIT of zero",
                entries: vec![],
                args: tiny(&["study", "scene.toml", "--out", "o", "--spp", "2"]),
                code: 2,
                expect: vec!["RSM_MEMORY_LIMIT", "`0`"],
            },
            env: vec![("RSM_MEMORY_LIMIT", "0")],
            fifos: vec![],
        },
        // ---- messages that name what the user wrote ----
        plain(scene_case(
            "spot light 0.1 micrometre above the floor (on it)",
            with(
                s,
                "position = [0.5, 0.9, 0.5]",
                "position = [0.5, 0.0000001, 0.5]",
            ),
            &["light[0].position", "inside a wall", "within 1.0e-6 m"],
        )),
        plain(scene_case(
            "point light on a floor far from the origin (f32 steps there)",
            format!(
                "{}\n[[shape]]\ntype = \"quad\"\nalbedo = [0.5, 0.5, 0.5]\n\
                 corner = [100000.0, -1.0, 100000.0]\nu = [1.0, 0.0, 0.0]\nv = [0.0, 0.0, 1.0]\n\
                 [[light]]\ntype = \"point\"\nposition = [100000.5, -0.999, 100000.5]\n\
                 intensity = [1, 1, 1]\n",
                s
            ),
            &["light[1].position", "inside a wall"],
        )),
        plain(cli_case(
            "--width 0 names the flag",
            &["render", "scene.toml", "--out", "o", "--width", "0"],
            &["--width", "0 is out of range"],
        )),
        plain(cli_case(
            "--height too large names the flag",
            &["render", "scene.toml", "--out", "o", "--height", "100000"],
            &["--height", "100000"],
        )),
        plain(Case {
            name: "study --width 0 names the flag",
            entries: vec![],
            args: ["study", "scene.toml", "--out", "o", "--width", "0"]
                .map(String::from)
                .to_vec(),
            code: 2,
            expect: vec!["--width"],
        }),
        plain(Case {
            name: "export --rsm-size 0 names the flag",
            entries: vec![],
            args: ["export", "scene.toml", "--out", "o", "--rsm-size", "0"]
                .map(String::from)
                .to_vec(),
            code: 2,
            expect: vec!["--rsm-size"],
        }),
        plain(Case {
            name: "sweep: the scene's own size, not the derived height, is named",
            entries: vec![file(
                "scene.toml",
                with(
                    &with(s, "width = 16", "width = 1"),
                    "height = 12",
                    "height = 16384",
                ),
            )],
            args: ["sweep", "scene.toml", "--out", "o"]
                .map(String::from)
                .to_vec(),
            code: 2,
            expect: vec!["1 x 16384", "320 x 5242880", "--width"],
        }),
        plain(cli_case(
            "--width and --height beyond the image's pixels name both flags",
            &[
                "render",
                "scene.toml",
                "--out",
                "o",
                "--width",
                "16384",
                "--height",
                "16384",
            ],
            &["--width and --height (camera.width x camera.height)", "GiB"],
        )),
        plain(cli_case(
            "study of the built-in scene: --width and --height beyond the pixels",
            &[
                "study", "--out", "o", "--width", "16000", "--height", "5000",
            ],
            &["--width and --height", "80000000 pixels"],
        )),
        plain(Case {
            name: "render --json=FILE aimed at the scene's mesh",
            entries: vec![],
            args: tiny(&["render", "scene.toml", "--out", "o", "--json=box.obj"]),
            code: 1,
            expect: vec!["box.obj", "an input of this run"],
        }),
        plain(Case {
            name: "study --json=FILE aimed at the material library",
            entries: vec![],
            args: tiny(&[
                "study",
                "scene.toml",
                "--out",
                "o",
                "--spp",
                "2",
                "--json=box.mtl",
            ]),
            code: 1,
            expect: vec!["box.mtl", "an input of this run"],
        }),
        plain(Case {
            name: "export --json=FILE aimed at the scene file",
            entries: vec![],
            args: tiny(&["export", "scene.toml", "--out", "o", "--json=scene.toml"]),
            code: 1,
            expect: vec!["scene.toml", "an input of this run"],
        }),
        // ---- outputs that would replace an input of the run ----
        Extra {
            case: Case {
                name: "render --out . beside a texture named combined.png",
                entries: vec![
                    file("box.mtl", textured_mtl(&["combined.png"])),
                    file("combined.png", texture.clone()),
                ],
                args: tiny(&["render", "scene.toml", "--out", "."]),
                code: 1,
                expect: vec!["combined.png", "an input of this run"],
            },
            env: vec![],
            fifos: vec![],
        },
        plain(Case {
            name: "render --out . with a scene file named render.exr",
            entries: vec![file("render.exr", SCENE)],
            args: tiny(&["render", "render.exr", "--out", "."]),
            code: 1,
            expect: vec!["render.exr", "an input of this run"],
        }),
        plain(Case {
            name: "render --out . with a mesh named rsm.exr",
            entries: vec![
                file(
                    "scene.toml",
                    with(s, "file = \"box.obj\"", "file = \"rsm.exr\""),
                ),
                file("rsm.exr", OBJ),
            ],
            args: tiny(&["render", "scene.toml", "--out", "."]),
            code: 1,
            expect: vec!["rsm.exr", "an input of this run"],
        }),
        plain(Case {
            name: "export --out . with a material library named params.json",
            entries: vec![
                file(
                    "box.obj",
                    OBJ.replace("mtllib box.mtl", "mtllib params.json"),
                ),
                file("params.json", MTL),
            ],
            args: tiny(&["export", "scene.toml", "--out", "."]),
            code: 1,
            expect: vec!["params.json", "an input of this run"],
        }),
        plain(Case {
            name: "reference --out . beside a texture named T.png",
            entries: vec![
                file("box.mtl", textured_mtl(&["T.png"])),
                file("T.png", texture.clone()),
            ],
            args: tiny(&["reference", "scene.toml", "--out", ".", "--spp", "2"]),
            code: 1,
            expect: vec!["T.png", "an input of this run"],
        }),
        plain(Case {
            name: "study --out . beside a texture named S.png",
            entries: vec![
                file("box.mtl", textured_mtl(&["S.png"])),
                file("S.png", texture.clone()),
            ],
            args: tiny(&["study", "scene.toml", "--out", ".", "--spp", "2"]),
            code: 1,
            expect: vec!["S.png", "an input of this run"],
        }),
        plain(Case {
            name: "sweep --out . with a scene file named sweep.csv",
            entries: vec![file("sweep.csv", SCENE)],
            args: tiny(&["sweep", "sweep.csv", "--out", ".", "--spp", "2"]),
            code: 1,
            expect: vec!["sweep.csv", "an input of this run"],
        }),
        plain(Case {
            name: "render --out into the scene's folder by another path",
            entries: vec![
                Entry::Dir("sub"),
                file("box.mtl", textured_mtl(&["direct.png"])),
                file("direct.png", texture.clone()),
            ],
            args: tiny(&["render", "scene.toml", "--out", "sub/.."]),
            code: 1,
            expect: vec!["direct.png", "an input of this run"],
        }),
    ];
    // ---- outputs that are special files ----
    for (name, command, fifo) in [
        ("render: a FIFO as combined.png", "render", "o/combined.png"),
        ("render: a FIFO as render.exr", "render", "o/render.exr"),
        ("export: a FIFO as gbuffer.exr", "export", "o/gbuffer.exr"),
        (
            "reference: a FIFO as reference.exr",
            "reference",
            "o/reference.exr",
        ),
        ("study: a FIFO as metrics.json", "study", "o/metrics.json"),
        ("sweep: a FIFO as sweep.csv", "sweep", "o/sweep.csv"),
    ] {
        let mut args = vec![command, "scene.toml", "--out", "o"];
        if matches!(command, "reference" | "study" | "sweep") {
            args.extend(["--spp", "2"]);
        }
        v.push(Extra {
            case: Case {
                name,
                entries: vec![Entry::Dir("o")],
                args: tiny(&args),
                code: 1,
                expect: vec![fifo, "a FIFO"],
            },
            env: vec![],
            fifos: vec![fifo],
        });
    }
    v
}
