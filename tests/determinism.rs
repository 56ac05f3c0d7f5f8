//! Determinism: every command writes bit-identical files with 1, 2 and 8 worker threads,
//! and on a repeated run. The test hashes every output file with FNV-1a (64-bit) and
//! compares the hashes file by file.

use std::collections::BTreeMap;
use std::path::Path;

mod common;

/// FNV-1a, 64 bits, over the bytes.
fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// The files of `dir` (recursively) with their hashes, by relative path.
fn hashes(dir: &Path) -> BTreeMap<String, u64> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).expect("read_dir") {
            let p = e.expect("entry").path();
            if p.is_dir() {
                stack.push(p);
            } else {
                let rel = p.strip_prefix(dir).expect("prefix").display().to_string();
                out.insert(rel, fnv1a(&std::fs::read(&p).expect("read")));
            }
        }
    }
    out
}

/// The scene file: 24x18 pixels, a spot and a directional light, a 24^2 RSM, 16 samples.
fn scene() -> String {
    let directional = "\n[[light]]\ntype = \"directional\"\ndirection = [0.3, -1.0, 0.2]\n\
                       irradiance = [0.5, 0.4, 0.3]\n";
    common::scene_toml(24, 18, directional, 24, 16)
}

/// Runs `rsm ARGS --threads T --out o` in a fresh directory holding the scene (the
/// built-in Cornell box's OBJ and MTL); returns the hashes of everything under `o`.
fn run(args: &[&str], threads: &str) -> BTreeMap<String, u64> {
    let dir = common::cornell_dir(&scene());
    let root = dir.path();
    let mut all = args.to_vec();
    all.extend(["scene.toml", "--out", "o", "--json", "--threads", threads]);
    let (code, _, stderr) = common::rsm(&all, root);
    assert_eq!(code, 0, "rsm {args:?} --threads {threads}: {stderr}");
    let h = hashes(&root.join("o"));
    assert!(!h.is_empty(), "rsm {args:?} wrote nothing");
    h
}

/// Checks one command: 1, 2 and 8 threads, and 1 thread again, give the same files.
fn check(args: &[&str]) {
    let first = run(args, "1");
    for threads in ["2", "8", "1"] {
        let other = run(args, threads);
        assert_eq!(
            first.keys().collect::<Vec<_>>(),
            other.keys().collect::<Vec<_>>(),
            "rsm {args:?}: different files with {threads} threads"
        );
        let differ: Vec<&String> = first
            .iter()
            .filter(|(k, v)| other.get(*k) != Some(v))
            .map(|(k, _)| k)
            .collect();
        assert!(
            differ.is_empty(),
            "rsm {args:?}: {differ:?} differ between 1 and {threads} threads"
        );
    }
    eprintln!(
        "rsm {args:?}: {} files identical with 1, 2, 8 threads and on a rerun",
        first.len()
    );
}

#[test]
fn render_is_bit_identical_for_any_thread_count() {
    check(&["render"]);
    check(&["render", "--estimator", "paper"]);
    check(&[
        "render",
        "--estimator",
        "exhaustive-disc",
        "--min-distance",
        "0.01",
    ]);
    check(&["render", "--estimator", "exhaustive-map"]);
    for estimator in ["hammersley", "blue-noise", "flux-importance"] {
        check(&["render", "--estimator", estimator]);
    }
}

#[test]
fn export_is_bit_identical_for_any_thread_count() {
    check(&["export"]);
}

#[test]
fn reference_is_bit_identical_for_any_thread_count() {
    check(&["reference", "--spp", "4"]);
}

#[test]
fn study_is_bit_identical_for_any_thread_count() {
    check(&["study", "--spp", "4"]);
}

/// `rsm sweep`: sweep.csv, cost.svg/.png and report.html hold wall-clock timings (seconds
/// per stage, error against time), so only the plots of error against a parameter are
/// compared (the numbers in them are the same as the CSV's non-timing columns).
#[test]
fn sweep_plots_are_bit_identical_for_any_thread_count() {
    let args = [
        "sweep",
        "--vary",
        "samples=4,8",
        "--width",
        "16",
        "--height",
        "12",
        "--rsm-size",
        "16",
        "--spp",
        "2",
    ];
    let keep = |h: BTreeMap<String, u64>| -> BTreeMap<String, u64> {
        h.into_iter().filter(|(k, _)| k.contains("_vs_")).collect()
    };
    let first = keep(run(&args, "1"));
    assert!(!first.is_empty(), "no plot written");
    for threads in ["2", "8", "1"] {
        assert_eq!(
            first,
            keep(run(&args, threads)),
            "sweep plots differ with {threads} threads"
        );
    }
}

#[test]
fn fnv1a_matches_the_published_vectors() {
    assert_eq!(fnv1a(b""), 0xcbf2_9ce4_8422_2325);
    assert_eq!(fnv1a(b"a"), 0xaf63_dc4c_8601_ec8c);
    assert_eq!(fnv1a(b"foobar"), 0x8594_4171_f739_67e8);
}
