//! Image input/output: multi-layer EXR round trips, PNG previews, sRGB, atomic writes.

use std::fs;
use std::path::{Path, PathBuf};

use glam::Vec3;
use rsm_reference::Error;
use rsm_reference::image::exr::{self, Channels, Layer};
use rsm_reference::image::{Image, atomic, png};

const W: u32 = 7;
const H: u32 = 5;

/// Files in `dir` other than those named in `keep`.
fn stray_files(dir: &Path, keep: &[&str]) -> Vec<String> {
    fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| !keep.contains(&n.as_str()))
        .collect()
}

/// Awkward finite values: signed zeros, subnormals, extremes, ordinary numbers.
fn awkward(i: usize) -> f32 {
    const V: [f32; 12] = [
        0.0,
        -0.0,
        1.0e-40, // subnormal
        -1.0e-42,
        f32::MIN_POSITIVE,
        f32::MAX,
        -f32::MAX,
        1.0e30,
        -123.456,
        0.1,
        std::f32::consts::PI,
        65504.0,
    ];
    V[i % V.len()]
        * if (i / V.len()).is_multiple_of(2) {
            1.0
        } else {
            -0.5
        }
}

fn vec3_field(seed: usize, n: usize) -> Vec<Vec3> {
    (0..n)
        .map(|i| {
            Vec3::new(
                awkward(3 * i + seed),
                awkward(3 * i + 1 + seed * 7),
                awkward(3 * i + 2 + seed * 13),
            )
        })
        .collect()
}

struct Buffers {
    direct: Vec<Vec3>,
    indirect: Vec<Vec3>,
    position: Vec<Vec3>,
    normal: Vec<Vec3>,
    depth: Vec<f32>,
}

fn buffers(w: u32, h: u32) -> Buffers {
    let n = (w * h) as usize;
    Buffers {
        direct: vec3_field(0, n),
        indirect: vec3_field(1, n),
        position: vec3_field(2, n),
        normal: vec3_field(3, n),
        depth: (0..n).map(|i| awkward(5 * i + 3)).collect(),
    }
}

fn layers(b: &Buffers) -> Vec<Layer<'_>> {
    vec![
        Layer {
            name: "direct",
            channels: Channels::Rgb(&b.direct),
        },
        Layer {
            name: "indirect",
            channels: Channels::Rgb(&b.indirect),
        },
        Layer {
            name: "position",
            channels: Channels::Xyz(&b.position),
        },
        Layer {
            name: "normal",
            channels: Channels::Xyz(&b.normal),
        },
        Layer {
            name: "depth",
            channels: Channels::Depth(&b.depth),
        },
    ]
}

fn bits(v: &[Vec3]) -> Vec<[u32; 3]> {
    v.iter()
        .map(|p| [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()])
        .collect()
}

fn write_sample(path: &Path) -> Buffers {
    let b = buffers(W, H);
    exr::write_layers(path, W, H, &layers(&b)).unwrap();
    b
}

fn message(e: &Error) -> String {
    e.to_string()
}

#[test]
fn exr_round_trip_is_bit_exact() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("layers.exr");
    let b = write_sample(&path);

    let direct = exr::read_rgb(&path, Some("direct")).unwrap();
    assert_eq!((direct.width, direct.height), (W, H));
    assert_eq!(bits(&direct.pixels), bits(&b.direct));
    let indirect = exr::read_rgb(&path, Some("indirect")).unwrap();
    assert_eq!(bits(&indirect.pixels), bits(&b.indirect));

    let (w, h, position) = exr::read_xyz(&path, "position").unwrap();
    assert_eq!((w, h), (W, H));
    assert_eq!(bits(&position), bits(&b.position));
    let (_, _, normal) = exr::read_xyz(&path, "normal").unwrap();
    assert_eq!(bits(&normal), bits(&b.normal));
    let (_, _, depth) = exr::read_depth(&path, "depth").unwrap();
    let depth_bits: Vec<u32> = depth.iter().map(|d| d.to_bits()).collect();
    let expected: Vec<u32> = b.depth.iter().map(|d| d.to_bits()).collect();
    assert_eq!(depth_bits, expected);
}

#[test]
fn exr_row_zero_is_the_top() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("rows.exr");
    let mut image = Image::new(3, 2);
    for j in 0..2 {
        for i in 0..3 {
            image.set(i, j, Vec3::new(i as f32, j as f32, (10 * j + i) as f32));
        }
    }
    exr::write_rgb(&path, &image, "").unwrap();
    let set = exr::read_channels(&path).unwrap();
    assert_eq!(set.names(), vec!["B", "G", "R"]);
    // Row-major, row 0 first.
    assert_eq!(set.get("B").unwrap(), &[0.0, 1.0, 2.0, 10.0, 11.0, 12.0]);
    assert_eq!(exr::read_rgb(&path, None).unwrap(), image);
    assert_eq!(exr::read_rgb(&path, Some("")).unwrap(), image);
}

#[test]
fn exr_channel_names_follow_the_convention() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("names.exr");
    write_sample(&path);
    let set = exr::read_channels(&path).unwrap();
    assert_eq!((set.width, set.height), (W, H));
    assert_eq!(
        set.names(),
        vec![
            "depth.Z",
            "direct.B",
            "direct.G",
            "direct.R",
            "indirect.B",
            "indirect.G",
            "indirect.R",
            "normal.X",
            "normal.Y",
            "normal.Z",
            "position.X",
            "position.Y",
            "position.Z",
        ]
    );
    assert!(
        set.channels
            .iter()
            .all(|(_, v)| v.len() == (W * H) as usize)
    );
    assert_eq!(set.rgb_layers(), vec!["direct", "indirect"]);
}

#[test]
fn exr_layer_choice_without_a_name() {
    let dir = tempfile::tempdir().unwrap();
    // Several RGB layers and no plain R, G, B: an error naming the layers.
    let path = dir.path().join("several.exr");
    write_sample(&path);
    let e = exr::read_rgb(&path, None).unwrap_err();
    let m = message(&e);
    assert!(matches!(e, Error::Image { .. }), "{m}");
    assert!(
        m.contains("direct") && m.contains("indirect") && m.contains("several.exr"),
        "{m}"
    );

    // Exactly one RGB layer: it is used.
    let single = dir.path().join("single.exr");
    let pixels = vec3_field(4, (W * H) as usize);
    let depth = vec![1.0f32; (W * H) as usize];
    exr::write_layers(
        &single,
        W,
        H,
        &[
            Layer {
                name: "indirect",
                channels: Channels::Rgb(&pixels),
            },
            Layer {
                name: "depth",
                channels: Channels::Depth(&depth),
            },
        ],
    )
    .unwrap();
    let image = exr::read_rgb(&single, None).unwrap();
    assert_eq!(bits(&image.pixels), bits(&pixels));

    // No RGB at all.
    let none = dir.path().join("none.exr");
    exr::write_layers(
        &none,
        W,
        H,
        &[Layer {
            name: "depth",
            channels: Channels::Depth(&depth),
        }],
    )
    .unwrap();
    let m = message(&exr::read_rgb(&none, None).unwrap_err());
    assert!(m.contains("depth.Z") && m.contains("none.exr"), "{m}");
}

#[test]
fn exr_missing_layer_lists_the_channels_present() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("layers.exr");
    write_sample(&path);
    let e = exr::read_rgb(&path, Some("albedo")).unwrap_err();
    assert!(matches!(e, Error::Image { .. }));
    let m = message(&e);
    assert!(m.contains("layers.exr"), "{m}");
    assert!(m.contains("albedo.R"), "{m}");
    for present in ["direct.R", "position.X", "depth.Z"] {
        assert!(m.contains(present), "{m}");
    }
    // Asking for the wrong kind of layer is the same error.
    let m = message(&exr::read_xyz(&path, "direct").unwrap_err());
    assert!(m.contains("direct.X") && m.contains("normal.Y"), "{m}");
    let m = message(&exr::read_depth(&path, "direct").unwrap_err());
    assert!(m.contains("direct.Z") && m.contains("depth.Z"), "{m}");
}

#[test]
fn exr_truncated_files_error_at_every_length() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("full.exr");
    write_sample(&path);
    let bytes = fs::read(&path).unwrap();
    let cut = dir.path().join("cut.exr");
    for len in 0..bytes.len() {
        fs::write(&cut, &bytes[..len]).unwrap();
        let e = exr::read_channels(&cut).unwrap_err();
        let m = message(&e);
        assert!(matches!(e, Error::Image { .. }), "length {len}: {m}");
        assert!(m.contains("cut.exr"), "length {len}: {m}");
        assert!(
            !m.contains("decoder failed"),
            "length {len}: the exr decoder panicked"
        );
    }
}

#[test]
fn exr_corrupt_files_error() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("full.exr");
    write_sample(&path);
    let bytes = fs::read(&path).unwrap();
    let bad = dir.path().join("bad.exr");
    // Flip bytes one at a time in the header and the offset table, and a few in the data:
    // never a panic, and an error or (for harmless bytes) a successful read.
    let positions: Vec<usize> = (0..bytes.len().min(600))
        .chain((600..bytes.len()).step_by(37))
        .collect();
    for &i in &positions {
        let mut b = bytes.clone();
        b[i] ^= 0xA5;
        fs::write(&bad, &b).unwrap();
        if let Err(e) = exr::read_channels(&bad) {
            let m = message(&e);
            assert!(m.contains("bad.exr"), "byte {i}: {m}");
        }
    }
}

#[test]
fn exr_garbage_and_foreign_files_error() {
    let dir = tempfile::tempdir().unwrap();
    let garbage = dir.path().join("garbage.exr");
    fs::write(&garbage, b"this is not an image at all, just some text\n").unwrap();
    let e = exr::read_rgb(&garbage, None).unwrap_err();
    let m = message(&e);
    assert!(matches!(e, Error::Image { .. }), "{m}");
    assert!(m.contains("garbage.exr") && m.contains("not an EXR"), "{m}");

    // The EXR magic number followed by garbage.
    let magic = dir.path().join("magic.exr");
    let mut b = vec![0x76, 0x2f, 0x31, 0x01];
    b.extend((0..500u32).map(|i| (i * 7919 % 251) as u8));
    fs::write(&magic, &b).unwrap();
    let m = message(&exr::read_rgb(&magic, None).unwrap_err());
    assert!(m.contains("magic.exr"), "{m}");

    // A PNG is not an EXR.
    let png_path = dir.path().join("preview.png");
    png::write_preview(&png_path, &Image::new(4, 3), 0.0).unwrap();
    let m = message(&exr::read_rgb(&png_path, None).unwrap_err());
    assert!(m.contains("preview.png") && m.contains("not an EXR"), "{m}");

    // A missing file and a directory are read errors.
    let missing = dir.path().join("missing.exr");
    let e = exr::read_rgb(&missing, None).unwrap_err();
    assert!(matches!(e, Error::Read { .. }), "{e}");
    assert!(message(&e).contains("missing.exr"));
    assert!(exr::read_channels(dir.path()).is_err());
}

#[test]
fn exr_rejects_bad_input_without_writing() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.exr");
    let short = vec![Vec3::ONE; (W * H - 1) as usize];
    let e = exr::write_layers(
        &path,
        W,
        H,
        &[Layer {
            name: "direct",
            channels: Channels::Rgb(&short),
        }],
    )
    .unwrap_err();
    let m = message(&e);
    assert!(matches!(e, Error::Image { .. }), "{m}");
    assert!(m.contains("bad.exr") && m.contains("direct"), "{m}");

    let ok = vec![Vec3::ONE; (W * H) as usize];
    let depth = vec![0.0; (W * H) as usize];
    // Same channel twice (`x.Z` from an XYZ layer and a depth layer).
    let e = exr::write_layers(
        &path,
        W,
        H,
        &[
            Layer {
                name: "x",
                channels: Channels::Xyz(&ok),
            },
            Layer {
                name: "x",
                channels: Channels::Depth(&depth),
            },
        ],
    )
    .unwrap_err();
    assert!(message(&e).contains("x.Z"), "{e}");
    // Bad names, no layers, empty image.
    for name in ["caf\u{e9}", "a\nb", ".x", "x."] {
        let layer = Layer {
            name,
            channels: Channels::Rgb(&ok),
        };
        assert!(
            exr::write_layers(&path, W, H, &[layer]).is_err(),
            "{name:?}"
        );
    }
    assert!(exr::write_layers(&path, W, H, &[]).is_err());
    assert!(
        exr::write_layers(
            &path,
            0,
            3,
            &[Layer {
                name: "a",
                channels: Channels::Rgb(&[]),
            }]
        )
        .is_err()
    );
    assert!(stray_files(dir.path(), &[]).is_empty());
}

#[test]
fn exr_bytes_do_not_depend_on_threads() {
    // Large enough for many compressed blocks.
    let (w, h) = (320, 181);
    let b = buffers(w, h);
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str| -> Vec<u8> {
        let path = dir.path().join(name);
        exr::write_layers(&path, w, h, &layers(&b)).unwrap();
        fs::read(&path).unwrap()
    };
    let first = write("a.exr");
    let second = write("b.exr");
    assert!(first == second, "two writes differ");
    for threads in [1, 2, 5] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let bytes = pool.install(|| write(&format!("t{threads}.exr")));
        assert!(
            bytes == first,
            "{threads}-thread pool writes different bytes"
        );
    }
    // Concurrent writers of different files in a pool also agree.
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(4)
        .build()
        .unwrap();
    let all: Vec<Vec<u8>> = pool.install(|| {
        use rayon::prelude::*;
        (0..4)
            .into_par_iter()
            .map(|i| write(&format!("p{i}.exr")))
            .collect()
    });
    assert!(all.iter().all(|b| *b == first));
}

#[test]
fn exr_reads_foreign_layouts() {
    use ::exr::prelude as x;
    use ::exr::prelude::WritableImage;
    let dir = tempfile::tempdir().unwrap();
    let size = (4usize, 3usize);
    let n = size.0 * size.1;
    let ramp = |k: f32| -> Vec<f32> { (0..n).map(|i| i as f32 * k).collect() };

    // Half-float plain RGB, as many tools write it.
    let half = dir.path().join("half.exr");
    let channels = x::AnyChannels::sort(x::SmallVec::from_vec(vec![
        x::AnyChannel::new(
            "R",
            x::FlatSamples::F16(ramp(1.0).into_iter().map(x::f16::from_f32).collect()),
        ),
        x::AnyChannel::new(
            "G",
            x::FlatSamples::F16(ramp(0.5).into_iter().map(x::f16::from_f32).collect()),
        ),
        x::AnyChannel::new(
            "B",
            x::FlatSamples::F16(ramp(0.25).into_iter().map(x::f16::from_f32).collect()),
        ),
    ]));
    x::Image::from_channels(size, channels)
        .write()
        .to_file(&half)
        .unwrap();
    let image = exr::read_rgb(&half, None).unwrap();
    assert_eq!((image.width, image.height), (4, 3));
    assert_eq!(image.get(3, 2), Vec3::new(11.0, 5.5, 2.75));

    // Two named parts of the same size: channels become `PART.CHANNEL`.
    let multi = dir.path().join("multi.exr");
    let part = |name: &str, k: f32| {
        x::Layer::new(
            size,
            x::LayerAttributes::named(name),
            x::Encoding::FAST_LOSSLESS,
            x::AnyChannels::sort(x::SmallVec::from_vec(vec![
                x::AnyChannel::new("R", x::FlatSamples::F32(ramp(k))),
                x::AnyChannel::new("G", x::FlatSamples::F32(ramp(k))),
                x::AnyChannel::new("B", x::FlatSamples::F32(ramp(k))),
            ])),
        )
    };
    let attributes = x::ImageAttributes::new(x::IntegerBounds::from_dimensions(size));
    x::Image::empty(attributes.clone())
        .with_layer(part("direct", 1.0))
        .with_layer(part("indirect", 2.0))
        .write()
        .to_file(&multi)
        .unwrap();
    let set = exr::read_channels(&multi).unwrap();
    assert_eq!(set.rgb_layers(), vec!["direct", "indirect"]);
    let indirect = exr::read_rgb(&multi, Some("indirect")).unwrap();
    assert_eq!(indirect.get(1, 0), Vec3::splat(2.0));
    assert!(exr::read_rgb(&multi, None).is_err());

    // Parts of different sizes are refused with a message.
    let mixed = dir.path().join("mixed.exr");
    let small = x::Layer::new(
        (2usize, 2usize),
        x::LayerAttributes::named("small"),
        x::Encoding::FAST_LOSSLESS,
        x::AnyChannels::sort(x::SmallVec::from_vec(vec![x::AnyChannel::new(
            "Y",
            x::FlatSamples::F32(vec![0.0; 4]),
        )])),
    );
    x::Image::empty(attributes)
        .with_layer(part("direct", 1.0))
        .with_layer(small)
        .write()
        .to_file(&mixed)
        .unwrap();
    let m = message(&exr::read_channels(&mixed).unwrap_err());
    assert!(m.contains("mixed.exr") && m.contains("size"), "{m}");
}

#[test]
fn writing_into_a_missing_or_unwritable_directory_errors_cleanly() {
    let dir = tempfile::tempdir().unwrap();
    let image = Image::new(2, 2);

    let missing = dir.path().join("no-such-dir").join("out.exr");
    let e = exr::write_rgb(&missing, &image, "direct").unwrap_err();
    match &e {
        Error::Write { path, .. } => assert_eq!(path, &missing),
        other => panic!("expected a write error, got {other}"),
    }
    assert!(message(&e).contains("out.exr"));

    let file = dir.path().join("regular-file");
    fs::write(&file, b"x").unwrap();
    let under_file = file.join("out.png");
    let e = png::write_preview(&under_file, &image, 0.0).unwrap_err();
    match &e {
        Error::Write { path, .. } => assert_eq!(path, &under_file),
        other => panic!("expected a write error, got {other}"),
    }
    // Rename onto an existing directory fails after the temporary file was written.
    let occupied = dir.path().join("occupied.exr");
    fs::create_dir(&occupied).unwrap();
    fs::write(occupied.join("inside"), b"keep").unwrap();
    let e = exr::write_rgb(&occupied, &image, "").unwrap_err();
    assert!(matches!(e, Error::Write { .. }), "{e}");
    assert_eq!(fs::read(occupied.join("inside")).unwrap(), b"keep");

    assert_eq!(
        stray_files(dir.path(), &["regular-file", "occupied.exr"]),
        Vec::<String>::new()
    );
}

#[test]
fn atomic_write_success_and_failure() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("data.bin");

    atomic::write_atomically(&path, |w| {
        use std::io::Write;
        w.write_all(b"first version")
    })
    .unwrap();
    assert_eq!(fs::read(&path).unwrap(), b"first version");
    assert_eq!(stray_files(dir.path(), &["data.bin"]), Vec::<String>::new());

    // A failing writer: the old file survives and no temporary file remains.
    let e = atomic::write_atomically(&path, |w| {
        use std::io::Write;
        w.write_all(b"partial new ver")?;
        Err(std::io::Error::other("simulated failure"))
    })
    .unwrap_err();
    match &e {
        Error::Write { path: p, source } => {
            assert_eq!(p, &path);
            assert!(source.to_string().contains("simulated failure"));
        }
        other => panic!("expected a write error, got {other}"),
    }
    assert_eq!(fs::read(&path).unwrap(), b"first version");
    assert_eq!(stray_files(dir.path(), &["data.bin"]), Vec::<String>::new());

    // Replacing works and a bare relative file name has a directory (`.`).
    atomic::write_atomically(&path, |w| {
        use std::io::Write;
        w.write_all(b"second")
    })
    .unwrap();
    assert_eq!(fs::read(&path).unwrap(), b"second");

    // No file name at all.
    let e = atomic::write_atomically(Path::new("/"), |_| Ok(())).unwrap_err();
    assert!(matches!(e, Error::Write { .. }));
}

#[test]
fn atomic_writes_from_many_threads_do_not_collide() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("shared.txt");
    std::thread::scope(|s| {
        for t in 0..8u8 {
            let path = &path;
            s.spawn(move || {
                for _ in 0..10 {
                    atomic::write_atomically(path, |w| {
                        use std::io::Write;
                        w.write_all(&[t; 1000])
                    })
                    .unwrap();
                }
            });
        }
    });
    let bytes = fs::read(&path).unwrap();
    assert_eq!(bytes.len(), 1000);
    assert!(bytes.iter().all(|&b| b == bytes[0]), "a torn file");
    assert_eq!(
        stray_files(dir.path(), &["shared.txt"]),
        Vec::<String>::new()
    );
}

#[test]
fn ensure_dir_creates_and_refuses_files() {
    let dir = tempfile::tempdir().unwrap();
    let nested: PathBuf = dir.path().join("a").join("b").join("c");
    atomic::ensure_dir(&nested).unwrap();
    assert!(nested.is_dir());
    atomic::ensure_dir(&nested).unwrap(); // idempotent

    let file = dir.path().join("file");
    fs::write(&file, b"x").unwrap();
    let e = atomic::ensure_dir(&file).unwrap_err();
    match &e {
        Error::Write { path, .. } => assert_eq!(path, &file),
        other => panic!("expected a write error, got {other}"),
    }
    assert!(atomic::ensure_dir(&file.join("sub")).is_err());
}

#[test]
fn srgb_known_values_and_round_trip() {
    assert_eq!(png::srgb_encode(0.0), 0.0);
    assert_eq!(png::srgb_encode(1.0), 1.0);
    assert_eq!(png::srgb_decode(0.0), 0.0);
    assert_eq!(png::srgb_decode(1.0), 1.0);
    assert!((png::srgb_encode(0.5) - 0.735_357).abs() < 1e-6);
    assert!((png::srgb_decode(0.735_357) - 0.5).abs() < 1e-6);
    // The linear segment.
    assert!((png::srgb_encode(0.001) - 0.012_92).abs() < 1e-9);
    assert!((png::srgb_decode(0.04) - 0.04 / 12.92).abs() < 1e-9);
    // Continuity at the thresholds.
    let t = 0.003_130_8f32;
    assert!((png::srgb_encode(t) - 12.92 * t).abs() < 1e-6);
    assert!((png::srgb_decode(0.040_45) - png::srgb_decode(0.040_450_1)).abs() < 1e-6);
    // Monotone round trip.
    let mut previous = -1.0;
    for k in 0..=10_000 {
        let x = k as f32 / 10_000.0;
        let e = png::srgb_encode(x);
        assert!(e > previous || x == 0.0);
        previous = e;
        let back = png::srgb_decode(e);
        assert!(
            (back - x).abs() <= 1e-6 * x.max(1e-3),
            "{x} -> {e} -> {back}"
        );
    }
    // Every 8-bit code survives decode then encode.
    for code in 0..=255u8 {
        let e = f32::from(code) / 255.0;
        let round = (png::srgb_encode(png::srgb_decode(e)) * 255.0).round();
        assert_eq!(round as u8, code);
    }
}

#[test]
fn tone_map_exposes_and_clamps() {
    assert_eq!(png::tone_map(0.25, 0.0), 0.25);
    assert_eq!(png::tone_map(0.25, 1.0), 0.5);
    assert_eq!(png::tone_map(0.25, 2.0), 1.0);
    assert_eq!(png::tone_map(1.0, -1.0), 0.5);
    assert_eq!(png::tone_map(3.0, 0.0), 1.0);
    assert_eq!(png::tone_map(-3.0, 0.0), 0.0);
    assert_eq!(png::tone_map(f32::NAN, 0.0), 0.0);
    assert_eq!(png::tone_map(f32::INFINITY, 0.0), 1.0);
    assert_eq!(png::tone_map(f32::NEG_INFINITY, 0.0), 0.0);
    assert_eq!(png::tone_map(0.0, f32::INFINITY), 0.0);
}

#[test]
fn to_srgb8_rounds_to_nearest() {
    let mut image = Image::new(3, 1);
    image.set(0, 0, Vec3::new(0.0, 1.0, 0.5));
    image.set(1, 0, Vec3::new(-1.0, 7.0, f32::NAN));
    image.set(2, 0, Vec3::new(0.25, 0.125, 0.0625));
    let bytes = png::to_srgb8(&image, 0.0);
    // 0.5 -> 0.7354 * 255 = 187.5... -> 188
    assert_eq!(&bytes[..6], &[0, 255, 188, 0, 255, 0]);
    for (k, v) in [0.25f32, 0.125, 0.0625].into_iter().enumerate() {
        assert_eq!(bytes[6 + k], (png::srgb_encode(v) * 255.0).round() as u8);
    }
    // One stop up doubles the linear value.
    let up = png::to_srgb8(&image, 1.0);
    assert_eq!(up[6], (png::srgb_encode(0.5) * 255.0).round() as u8);
}

#[test]
fn png_preview_round_trip() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("preview.png");
    let (w, h) = (13, 6);
    let mut image = Image::new(w, h);
    for j in 0..h {
        for i in 0..w {
            let v = (i * h + j) as f32 / (w * h) as f32;
            image.set(i, j, Vec3::new(v * 1.5, 1.0 - v, (j as f32 - 2.0) * 0.3));
        }
    }
    for exposure in [0.0, -1.5, 2.0] {
        png::write_preview(&path, &image, exposure).unwrap();
        let (rw, rh, bytes) = png::read_srgb8(&path).unwrap();
        assert_eq!((rw, rh), (w, h));
        assert_eq!(bytes, png::to_srgb8(&image, exposure));
    }
    assert_eq!(
        stray_files(dir.path(), &["preview.png"]),
        Vec::<String>::new()
    );

    let bad = Image {
        width: 3,
        height: 3,
        pixels: vec![Vec3::ZERO; 8],
    };
    assert!(png::write_preview(&dir.path().join("bad.png"), &bad, 0.0).is_err());
    assert!(png::write_preview(&dir.path().join("empty.png"), &Image::new(0, 4), 0.0).is_err());
}

#[test]
fn read_srgb8_errors_name_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let garbage = dir.path().join("garbage.png");
    fs::write(&garbage, b"definitely not a png").unwrap();
    let e = png::read_srgb8(&garbage).unwrap_err();
    assert!(matches!(e, Error::Image { .. }), "{e}");
    assert!(message(&e).contains("garbage.png"));

    let full = dir.path().join("full.png");
    png::write_preview(&full, &Image::new(20, 20), 0.0).unwrap();
    let bytes = fs::read(&full).unwrap();
    let cut = dir.path().join("cut.png");
    fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let e = png::read_srgb8(&cut).unwrap_err();
    assert!(message(&e).contains("cut.png"), "{e}");

    let e = png::read_srgb8(&dir.path().join("missing.png")).unwrap_err();
    assert!(matches!(e, Error::Read { .. }), "{e}");
}

#[test]
fn false_colour_is_a_diverging_map() {
    assert_eq!(png::false_colour(0.0, 1.0), [255, 255, 255]);
    assert_eq!(png::false_colour(-0.0, 1.0), [255, 255, 255]);
    assert_eq!(png::false_colour(1.0, 1.0), [255, 0, 0]);
    assert_eq!(png::false_colour(5.0, 1.0), [255, 0, 0]);
    assert_eq!(png::false_colour(-1.0, 1.0), [0, 0, 255]);
    assert_eq!(png::false_colour(-5.0, 1.0), [0, 0, 255]);
    assert_eq!(png::false_colour(0.5, 1.0), [255, 128, 128]);
    assert_eq!(png::false_colour(-0.5, 2.0), [191, 191, 255]);
    assert_eq!(png::false_colour(f32::NAN, 1.0), [0, 0, 0]);
    assert_eq!(png::false_colour(f32::INFINITY, 1.0), [255, 0, 0]);
    // A non-positive scale shows the sign only.
    assert_eq!(png::false_colour(1e-9, 0.0), [255, 0, 0]);
    assert_eq!(png::false_colour(-1e-9, 0.0), [0, 0, 255]);
    assert_eq!(png::false_colour(0.0, 0.0), [255, 255, 255]);
}

#[test]
fn error_map_round_trip() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("error.png");
    let values = [-2.0, -0.5, 0.0, 0.25, 1.0, f32::NAN];
    png::write_error_map(&path, &values, 3, 2, 1.0).unwrap();
    let (w, h, bytes) = png::read_srgb8(&path).unwrap();
    assert_eq!((w, h), (3, 2));
    let expected: Vec<u8> = values
        .iter()
        .flat_map(|&v| png::false_colour(v, 1.0))
        .collect();
    assert_eq!(bytes, expected);
    let e = png::write_error_map(&path, &values, 4, 2, 1.0).unwrap_err();
    assert!(message(&e).contains("error.png"), "{e}");
}

#[test]
fn an_exr_header_declaring_an_absurd_size_is_refused_before_decoding() {
    use glam::Vec3;
    use rsm_reference::image::exr;
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("small.exr");
    let pixels = vec![Vec3::ONE; 4 * 3];
    exr::write_layers(
        &path,
        4,
        3,
        &[exr::Layer {
            name: "x",
            channels: exr::Channels::Rgb(&pixels),
        }],
    )
    .expect("write");
    let mut bytes = std::fs::read(&path).expect("read");
    // The header's `dataWindow` attribute: name, type `box2i`, size 16, then xmin, ymin,
    // xmax, ymax as little-endian i32. Declare a 200000 x 200000 image.
    let key = b"dataWindow\0box2i\0";
    let at = bytes
        .windows(key.len())
        .position(|w| w == key)
        .expect("dataWindow")
        + key.len()
        + 4;
    bytes[at + 8..at + 12].copy_from_slice(&199_999i32.to_le_bytes());
    bytes[at + 12..at + 16].copy_from_slice(&199_999i32.to_le_bytes());
    let huge = dir.path().join("huge.exr");
    std::fs::write(&huge, &bytes).expect("write");
    let err = exr::read_channels(&huge)
        .expect_err("must be refused")
        .to_string();
    assert!(
        err.contains("huge.exr") && err.contains("200000x200000"),
        "{err}"
    );
}
