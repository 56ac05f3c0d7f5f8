//! The live view in tev: the protocol bytes `image::tev` sends, checked by a TCP listener
//! of the test's own (packet length, type, image name, channels, sizes, the pixels
//! round-tripping), a tev that goes away mid-run, and what the pipeline hands a viewer.
#![cfg(feature = "tev")]

use std::io::Read;
use std::net::TcpListener;
use std::sync::{Arc, Mutex};
use std::thread;

use rsm_reference::glam::Vec3;
use rsm_reference::image::tev::{BAND_PIXELS, Tev};
use rsm_reference::progress::Viewer;
use rsm_reference::{Progress, builtin_cornell, render};

#[cfg(feature = "cli")]
mod common;

/// One packet as tev reads it.
#[derive(Debug)]
enum Packet {
    Create {
        grab_focus: bool,
        name: String,
        width: u32,
        height: u32,
        channels: Vec<String>,
    },
    Update {
        name: String,
        channels: Vec<String>,
        x: u32,
        y: u32,
        width: u32,
        height: u32,
        offsets: Vec<u64>,
        strides: Vec<u64>,
        data: Vec<f32>,
    },
}

/// A reader over one packet's bytes.
struct Bytes<'a>(&'a [u8]);

impl Bytes<'_> {
    fn take(&mut self, n: usize) -> &[u8] {
        assert!(self.0.len() >= n, "packet ends early");
        let (a, b) = self.0.split_at(n);
        self.0 = b;
        a
    }
    fn u8(&mut self) -> u8 {
        self.take(1)[0]
    }
    fn u32(&mut self) -> u32 {
        u32::from_le_bytes(self.take(4).try_into().expect("4 bytes"))
    }
    fn u64(&mut self) -> u64 {
        u64::from_le_bytes(self.take(8).try_into().expect("8 bytes"))
    }
    fn f32(&mut self) -> f32 {
        f32::from_le_bytes(self.take(4).try_into().expect("4 bytes"))
    }
    fn string(&mut self) -> String {
        let end = self.0.iter().position(|&b| b == 0).expect("NUL-terminated");
        let s = String::from_utf8(self.0[..end].to_vec()).expect("UTF-8");
        self.0 = &self.0[end + 1..];
        s
    }
}

/// Splits a stream into packets: each starts with its length (u32, little-endian,
/// counting the length itself), then its type (u8: 4 create image, 6 update image v3).
fn parse(stream: &[u8]) -> Vec<Packet> {
    let mut out = Vec::new();
    let mut rest = stream;
    while !rest.is_empty() {
        let len = u32::from_le_bytes(rest[..4].try_into().expect("length")) as usize;
        assert!(len >= 5 && len <= rest.len(), "packet length {len}");
        let mut b = Bytes(&rest[4..len]);
        rest = &rest[len..];
        let packet = match b.u8() {
            4 => {
                let grab_focus = b.u8() != 0;
                let name = b.string();
                let (width, height) = (b.u32(), b.u32());
                let n = b.u32() as usize;
                let channels = (0..n).map(|_| b.string()).collect();
                Packet::Create {
                    grab_focus,
                    name,
                    width,
                    height,
                    channels,
                }
            }
            6 => {
                let _grab_focus = b.u8();
                let name = b.string();
                let n = b.u32() as usize;
                let channels = (0..n).map(|_| b.string()).collect();
                let (x, y, width, height) = (b.u32(), b.u32(), b.u32(), b.u32());
                let offsets = (0..n).map(|_| b.u64()).collect();
                let strides = (0..n).map(|_| b.u64()).collect();
                let mut data = Vec::new();
                while !b.0.is_empty() {
                    data.push(b.f32());
                }
                Packet::Update {
                    name,
                    channels,
                    x,
                    y,
                    width,
                    height,
                    offsets,
                    strides,
                    data,
                }
            }
            t => panic!("unexpected packet type {t}"),
        };
        assert!(b.0.is_empty(), "bytes left in the packet");
        out.push(packet);
    }
    out
}

/// A listener on a free port, and a thread that returns every byte it receives from one
/// client until the client hangs up.
fn listen() -> (String, thread::JoinHandle<Vec<u8>>) {
    let listener = TcpListener::bind("127.0.0.1:0").expect("bind");
    let address = listener.local_addr().expect("address").to_string();
    let reader = thread::spawn(move || {
        let (mut stream, _) = listener.accept().expect("accept");
        let mut bytes = Vec::new();
        stream.read_to_end(&mut bytes).expect("read");
        bytes
    });
    (address, reader)
}

/// An image whose every value differs: the round trip catches any reordering.
fn ramp(width: u32, height: u32) -> Vec<Vec3> {
    (0..width * height)
        .map(|k| {
            let k = k as f32;
            Vec3::new(k, -0.5 * k, k * 1e-3 + 0.25)
        })
        .collect()
}

/// The pixels of the update packets of `name`, placed by their `y`, as RGB.
fn assembled(packets: &[Packet], name: &str, width: u32, height: u32) -> Vec<Vec3> {
    let mut out = vec![Vec3::splat(f32::NAN); (width * height) as usize];
    for p in packets {
        if let Packet::Update {
            name: n,
            x,
            y,
            width: w,
            height: h,
            offsets,
            strides,
            data,
            ..
        } = p
        {
            if n != name {
                continue;
            }
            assert_eq!((*x, *w), (0, width), "whole rows");
            for k in 0..(w * h) as usize {
                let at = |c: usize| data[offsets[c] as usize + k * strides[c] as usize];
                out[*y as usize * width as usize + k] = Vec3::new(at(0), at(1), at(2));
            }
        }
    }
    out
}

#[test]
fn an_image_is_created_once_then_updated_with_its_pixels() {
    let (address, reader) = listen();
    let tev = Tev::connect(&address).expect("connect");
    let first = ramp(3, 2);
    let second: Vec<Vec3> = first.iter().map(|p| *p * 2.0).collect();
    tev.show("S", 3, 2, &first);
    tev.show("S", 3, 2, &second);
    tev.show(
        "error sampling (S - Dr)",
        1,
        1,
        &[Vec3::new(-1.0, 0.0, 1.0)],
    );
    assert_eq!(tev.failure(), None);
    drop(tev);
    let packets = parse(&reader.join().expect("reader"));
    assert_eq!(packets.len(), 5, "{packets:?}");
    match &packets[0] {
        Packet::Create {
            grab_focus,
            name,
            width,
            height,
            channels,
        } => {
            assert!(grab_focus);
            assert_eq!((name.as_str(), *width, *height), ("S", 3, 2));
            assert_eq!(channels, &["R", "G", "B"]);
        }
        p => panic!("expected create, got {p:?}"),
    }
    match &packets[1] {
        Packet::Update {
            name,
            channels,
            x,
            y,
            width,
            height,
            offsets,
            strides,
            data,
        } => {
            assert_eq!(name, "S");
            assert_eq!(channels, &["R", "G", "B"]);
            assert_eq!((*x, *y, *width, *height), (0, 0, 3, 2));
            assert_eq!(offsets, &[0, 1, 2]);
            assert_eq!(strides, &[3, 3, 3]);
            assert_eq!(data.len(), 18);
        }
        p => panic!("expected update, got {p:?}"),
    }
    assert_eq!(assembled(&packets[1..2], "S", 3, 2), first);
    // The second image of the same name and size is an update only.
    assert!(matches!(&packets[2], Packet::Update { name, .. } if name == "S"));
    assert_eq!(assembled(&packets[2..3], "S", 3, 2), second);
    assert!(
        matches!(&packets[3], Packet::Create { name, width: 1, height: 1, .. } if name == "error sampling (S - Dr)")
    );
    assert_eq!(
        assembled(&packets[4..], "error sampling (S - Dr)", 1, 1),
        [Vec3::new(-1.0, 0.0, 1.0)]
    );
}

#[test]
fn a_large_image_goes_in_bands_of_whole_rows() {
    let (width, height) = (1100u32, 1000u32);
    let rows_per_band = BAND_PIXELS / width as usize;
    assert!(rows_per_band < height as usize, "the test needs two bands");
    let (address, reader) = listen();
    let tev = Tev::connect(&address).expect("connect");
    let pixels = ramp(width, height);
    tev.show("T", width, height, &pixels);
    drop(tev);
    let packets = parse(&reader.join().expect("reader"));
    let bands: Vec<(u32, u32)> = packets
        .iter()
        .filter_map(|p| match p {
            Packet::Update { y, height, .. } => Some((*y, *height)),
            _ => None,
        })
        .collect();
    let r = rows_per_band as u32;
    assert_eq!(bands, [(0, r), (r, height - r)]);
    assert_eq!(assembled(&packets, "T", width, height), pixels);
}

#[test]
fn nothing_listening_is_an_error_at_connect() {
    let listener = TcpListener::bind("127.0.0.1:0").expect("bind");
    let address = listener.local_addr().expect("address").to_string();
    drop(listener);
    assert!(Tev::connect(&address).is_err());
    assert!(Tev::connect("not an address").is_err());
}

#[test]
fn a_tev_that_goes_away_stops_the_view_quietly() {
    let listener = TcpListener::bind("127.0.0.1:0").expect("bind");
    let address = listener.local_addr().expect("address").to_string();
    let closer = thread::spawn(move || drop(listener.accept().expect("accept")));
    let tev = Tev::connect(&address).expect("connect");
    closer.join().expect("closer");
    // The first writes may still land in the socket's buffer; the peer's reset comes soon.
    let pixels = ramp(256, 256);
    for _ in 0..200 {
        tev.show("U", 256, 256, &pixels);
        if tev.failure().is_some() {
            break;
        }
        thread::sleep(std::time::Duration::from_millis(5));
    }
    let failure = tev
        .failure()
        .expect("the write to a closed connection fails");
    assert!(failure.contains(&address), "{failure}");
}

/// An image as a viewer is shown it: name, width, height, pixels.
type Shown = (String, u32, u32, Vec<Vec3>);

/// A viewer that keeps what it is shown.
#[derive(Default)]
struct Collect(Mutex<Vec<Shown>>);

impl Viewer for Collect {
    fn show(&self, name: &str, width: u32, height: u32, pixels: &[Vec3]) {
        let mut v = self.0.lock().expect("lock");
        v.push((name.to_string(), width, height, pixels.to_vec()));
    }
}

impl Collect {
    fn names(&self) -> Vec<String> {
        self.0
            .lock()
            .expect("lock")
            .iter()
            .map(|s| s.0.clone())
            .collect()
    }
    fn last(&self, name: &str) -> Vec<Vec3> {
        let v = self.0.lock().expect("lock");
        v.iter().rev().find(|s| s.0 == name).expect(name).3.clone()
    }
}

fn small() -> (rsm_reference::Scene, rsm_reference::Settings) {
    let (mut scene, mut settings) = builtin_cornell().expect("cornell");
    scene.camera.width = 24;
    scene.camera.height = 18;
    settings.rsm.size = 16;
    settings.gather.samples = 8;
    (scene, settings)
}

#[test]
fn render_shows_its_images_and_they_are_the_frames() {
    let (scene, settings) = small();
    let viewer = Arc::new(Collect::default());
    let progress = Progress::none().with_viewer(viewer.clone());
    let frame = render(&scene, &settings, &progress).expect("render");
    assert_eq!(viewer.names(), ["direct", "indirect", "combined"]);
    assert_eq!(viewer.last("direct"), frame.direct.pixels);
    assert_eq!(viewer.last("indirect"), frame.indirect.pixels);
    assert_eq!(viewer.last("combined"), frame.combined.pixels);
    // The view changes nothing.
    let plain = render(&scene, &settings, &Progress::none()).expect("render");
    assert_eq!(plain.combined, frame.combined);
}

#[cfg(feature = "trace")]
#[test]
fn the_study_shows_every_quantity_then_the_error_terms() {
    use rsm_reference::{StudySettings, render_study};
    let (scene, settings) = small();
    let study = StudySettings {
        spp: 4,
        ..StudySettings::default()
    };
    let viewer = Arc::new(Collect::default());
    let progress = Progress::none().with_viewer(viewer.clone());
    let images = render_study(&scene, &settings, &study, &progress).expect("study");
    let terms: Vec<String> = images
        .terms()
        .iter()
        .map(|(n, e, _, _)| format!("error {n} ({e})"))
        .collect();
    let mut expected: Vec<String> = ["direct_traced", "U", "T", "direct", "D", "Dr", "S", "I"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    expected.extend(terms);
    assert_eq!(viewer.names(), expected);
    assert_eq!(viewer.last("T"), images.t.mean.pixels);
    assert_eq!(viewer.last("S"), images.s.pixels);
    assert_eq!(viewer.last("D"), images.d.pixels);
    let (_, _, a, b) = images.terms()[1];
    let diff: Vec<Vec3> = a
        .pixels
        .iter()
        .zip(&b.pixels)
        .map(|(x, y)| *x - *y)
        .collect();
    assert_eq!(viewer.last("error sampling (S - Dr)"), diff);
}

/// The names of the images created, in order.
fn created(packets: &[Packet]) -> Vec<String> {
    packets
        .iter()
        .filter_map(|p| match p {
            Packet::Create { name, .. } => Some(name.clone()),
            _ => None,
        })
        .collect()
}

#[cfg(feature = "cli")]
mod program {
    use super::*;

    use super::common;

    const SMALL: [&str; 8] = [
        "--width",
        "32",
        "--height",
        "24",
        "--rsm-size",
        "16",
        "--threads",
        "2",
    ];

    /// Runs `rsm ARGS SMALL --out OUT` in `dir`; its exit status and stderr.
    fn run(args: &[&str], out: &str, dir: &std::path::Path) -> (i32, String) {
        let mut all: Vec<&str> = args.to_vec();
        all.extend(SMALL);
        all.extend(["--out", out]);
        let (code, _, stderr) = common::rsm(&all, dir);
        (code, stderr)
    }

    fn bytes(path: std::path::PathBuf) -> Vec<u8> {
        std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
    }

    #[test]
    fn render_streams_its_images_and_writes_the_same_files() {
        let dir = tempfile::tempdir().expect("tempdir");
        let (address, reader) = listen();
        let flag = format!("--tev={address}");
        let (code, stderr) = run(&["render", &flag], "live", dir.path());
        assert_eq!(code, 0, "{stderr}");
        assert!(stderr.is_empty(), "{stderr}");
        let packets = parse(&reader.join().expect("reader"));
        assert_eq!(created(&packets), ["direct", "indirect", "combined"]);
        let (code, stderr) = run(&["render"], "plain", dir.path());
        assert_eq!(code, 0, "{stderr}");
        for f in ["render.exr", "combined.png", "rsm.exr"] {
            assert!(
                bytes(dir.path().join("live").join(f)) == bytes(dir.path().join("plain").join(f)),
                "{f} differs with --tev"
            );
        }
        // The streamed combined image is the file's.
        let layers = rsm_reference::image::exr::read_channels(&dir.path().join("plain/render.exr"))
            .expect("exr");
        let r = layers.get("combined.R").expect("combined.R");
        let sent = assembled(&packets, "combined", 32, 24);
        let sent_r: Vec<f32> = sent.iter().map(|p| p.x).collect();
        assert_eq!(&sent_r[..], r);
    }

    #[test]
    fn no_tev_listening_is_one_line_and_the_same_files() {
        let dir = tempfile::tempdir().expect("tempdir");
        let listener = TcpListener::bind("127.0.0.1:0").expect("bind");
        let address = listener.local_addr().expect("address").to_string();
        drop(listener);
        let flag = format!("--tev={address}");
        let args = ["study", "--samples", "8", "--spp", "2"];
        let mut with: Vec<&str> = args.to_vec();
        with.push(&flag);
        let (code, stderr) = run(&with, "live", dir.path());
        assert_eq!(code, 0, "{stderr}");
        assert_eq!(stderr.lines().count(), 1, "{stderr}");
        assert!(
            stderr.contains("--tev") && stderr.contains(&address),
            "{stderr}"
        );
        let (code, stderr) = run(&args, "plain", dir.path());
        assert_eq!(code, 0, "{stderr}");
        for f in ["study.exr", "metrics.json", "S.png"] {
            assert!(
                bytes(dir.path().join("live").join(f)) == bytes(dir.path().join("plain").join(f)),
                "{f} differs with --tev"
            );
        }
    }

    #[test]
    fn an_address_that_is_not_host_port_is_refused() {
        let dir = tempfile::tempdir().expect("tempdir");
        for bad in ["--tev=localhost", "--tev=127.0.0.1:99999", "--tev="] {
            let (code, stderr) = run(&["render", bad], "o", dir.path());
            assert_eq!(code, 2, "{bad}: {stderr}");
            assert!(
                stderr.contains("--tev") && stderr.contains("HOST:PORT"),
                "{stderr}"
            );
            assert!(!dir.path().join("o/render.exr").exists());
        }
    }

    #[test]
    fn the_study_streams_every_quantity_and_error_term() {
        let dir = tempfile::tempdir().expect("tempdir");
        let (address, reader) = listen();
        let flag = format!("--tev={address}");
        let (code, stderr) = run(
            &["study", "--samples", "8", "--spp", "2", &flag, "--json"],
            "o",
            dir.path(),
        );
        assert_eq!(code, 0, "{stderr}");
        let names = created(&parse(&reader.join().expect("reader")));
        let mut expected: Vec<String> = ["direct_traced", "U", "T", "direct", "D", "Dr", "S", "I"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        for (n, e) in [
            ("interpolation", "I - S"),
            ("sampling", "S - Dr"),
            ("truncation", "Dr - D"),
            ("discretization", "D - U"),
            ("visibility", "U - T"),
            ("total_sampled", "S - T"),
            ("total", "I - T"),
        ] {
            expected.push(format!("error {n} ({e})"));
        }
        assert_eq!(names, expected);
    }
}
