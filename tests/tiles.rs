//! Tiles: `rsm reference --tile K/N` computes a band of rows, and `rsm merge` puts the
//! bands together into the whole frame's files, byte for byte.

use std::path::Path;

mod common;

use common::rsm;

/// The Cornell box at 40x29 pixels (29 rows: bands of unequal height) with a second light,
/// a point light, so that the per-light sums are merged too.
fn scene_dir() -> tempfile::TempDir {
    let point =
        "[[light]]\ntype = \"point\"\nposition = [0.3, 0.4, 0.25]\nintensity = [0.2, 0.2, 0.2]\n";
    common::cornell_dir(&common::scene_toml(40, 29, point, 16, 4))
}

fn bytes(path: &Path) -> Vec<u8> {
    std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn reference(d: &Path, out: &str, extra: &[&str]) {
    let mut args = vec!["reference", "scene.toml", "--spp", "4", "--out", out];
    args.extend(extra);
    let (code, _, stderr) = rsm(&args, d);
    assert_eq!(code, 0, "{args:?}: {stderr}");
}

#[test]
fn merged_tiles_are_the_whole_frame_byte_for_byte() {
    let dir = scene_dir();
    let d = dir.path();
    reference(d, "whole", &[]);
    for count in [1u32, 2, 7] {
        let mut dirs = Vec::new();
        // Tiles computed in any order, with any thread count, merged in any order.
        for k in (0..count).rev() {
            let name = format!("t{count}-{k}");
            let tile = format!("{k}/{count}");
            let threads = if k % 2 == 0 { "1" } else { "2" };
            reference(d, &name, &["--tile", &tile, "--threads", threads]);
            assert!(
                !d.join(&name).join("T.png").exists(),
                "no previews for a tile"
            );
            dirs.push(name);
        }
        let merged = format!("merged{count}");
        let mut args = vec!["merge", "--out", &merged];
        args.extend(dirs.iter().map(String::as_str));
        let (code, stdout, stderr) = rsm(&args, d);
        assert_eq!(code, 0, "{stderr}");
        assert!(stdout.contains(&format!("{count} tiles")), "{stdout}");
        for file in ["reference.exr", "T.png", "U.png", "direct_traced.png"] {
            assert!(
                bytes(&d.join("whole").join(file)) == bytes(&d.join(&merged).join(file)),
                "{count} tiles: {file} differs from the whole run's"
            );
        }
    }
}

#[test]
fn merge_refuses_tiles_that_do_not_make_one_frame() {
    let dir = scene_dir();
    let d = dir.path();
    for k in 0..3 {
        reference(d, &format!("t{k}"), &["--tile", &format!("{k}/3")]);
    }
    // Another run: other samples per pixel; another seed.
    let (code, _, e) = rsm(
        &[
            "reference",
            "scene.toml",
            "--spp",
            "6",
            "--tile",
            "1/3",
            "--out",
            "spp6",
        ],
        d,
    );
    assert_eq!(code, 0, "{e}");
    reference(d, "seed2", &["--tile", "1/3", "--reference-seed", "2"]);
    // The same parameters but a brighter light: the scene's digest tells them apart.
    let edited = std::fs::read_to_string(d.join("scene.toml"))
        .expect("read")
        .replace("intensity = [0.2, 0.2, 0.2]", "intensity = [0.3, 0.2, 0.2]");
    std::fs::write(d.join("edited.toml"), edited).expect("write");
    let (code, _, e) = rsm(
        &[
            "reference",
            "edited.toml",
            "--spp",
            "4",
            "--tile",
            "1/3",
            "--out",
            "edited",
        ],
        d,
    );
    assert_eq!(code, 0, "{e}");
    std::fs::create_dir(d.join("empty")).expect("mkdir");
    // A manifest edited to an absurd frame is refused, not allocated.
    std::fs::create_dir(d.join("huge")).expect("mkdir");
    std::fs::copy(d.join("t1/reference.exr"), d.join("huge/reference.exr")).expect("copy");
    let manifest = std::fs::read_to_string(d.join("t1/tile.json")).expect("read");
    let manifest = manifest.replace("\"width\": 40", "\"width\": 4000000000");
    std::fs::write(d.join("huge/tile.json"), manifest).expect("write");
    let cases: [(&[&str], &[&str]); 8] = [
        (&["t0", "t1"], &["tiles missing: 2/3"]),
        (
            &["t0", "t1", "t1", "t2"],
            &["t1/tile.json", "tile 1/3 is also in t1"],
        ),
        (&["t0", "spp6", "t2"], &["spp6/tile.json", "`spp` differs"]),
        (
            &["t0", "seed2", "t2"],
            &["seed2/tile.json", "`parameters` differs"],
        ),
        (&["t0", "empty", "t2"], &["empty/tile.json"]),
        (
            &["t0", "edited", "t2"],
            &["edited/tile.json", "`parameters` differs"],
        ),
        (&["huge", "t0", "t2"], &["huge/tile.json", "out of range"]),
        // The output may not replace a tile's own file.
        (
            &["t0", "t1", "t2", "--out", "t0"],
            &["t0/reference.exr", "input"],
        ),
    ];
    for (args, expect) in cases {
        let mut a = vec!["merge"];
        a.extend(args);
        if !args.contains(&"--out") {
            a.extend(["--out", "m"]);
        }
        let (code, _, stderr) = rsm(&a, d);
        assert_ne!(code, 0, "{a:?}");
        for e in expect {
            assert!(stderr.contains(e), "{a:?}: `{e}` not in {stderr}");
        }
        assert!(!d.join("m").join("reference.exr").exists(), "{a:?}");
    }
    // A band whose size is not its manifest's.
    std::fs::copy(d.join("t0/reference.exr"), d.join("t2/reference.exr")).expect("copy");
    let (code, _, stderr) = rsm(&["merge", "t0", "t1", "t2", "--out", "m"], d);
    assert_eq!(code, 2);
    assert!(
        stderr.contains("t2/reference.exr") && stderr.contains("40x10"),
        "{stderr}"
    );
    // A tile that does not exist, or has no rows.
    for (tile, expect) in [("3/3", "0..3"), ("0/30", "at most 29 tiles"), ("1", "K/N")] {
        let (code, _, stderr) = rsm(
            &[
                "reference",
                "scene.toml",
                "--spp",
                "2",
                "--tile",
                tile,
                "--out",
                "x",
            ],
            d,
        );
        assert_eq!(code, 2, "{tile}");
        assert!(stderr.contains(expect), "{tile}: {stderr}");
    }
}

/// `--only` computes and writes just the images it names, with the same bits as the full
/// run's layers; the JSON names them, and an unknown name is an error naming the flag.
#[test]
fn only_writes_the_named_images_with_the_full_runs_bits() {
    use rsm_reference::image::exr::read_channels;
    let dir = scene_dir();
    let d = dir.path();
    reference(d, "whole", &[]);
    let (code, stdout, stderr) = rsm(
        &[
            "reference",
            "scene.toml",
            "--spp",
            "4",
            "--out",
            "only",
            "--only",
            "T,direct_traced",
            "--json",
        ],
        d,
    );
    assert_eq!(code, 0, "{stderr}");
    let json: serde_json::Value = serde_json::from_str(&stdout).expect("json");
    assert_eq!(
        json["quantities"],
        serde_json::json!(["T", "direct_traced"])
    );
    assert!(json["mean"].get("U").is_none(), "{}", json["mean"]);
    assert!(json["seconds"].get("U").is_none() && json["seconds"].get("T").is_some());
    let whole = read_channels(&d.join("whole/reference.exr")).expect("whole");
    let only = read_channels(&d.join("only/reference.exr")).expect("only");
    let mut layers = only.rgb_layers();
    layers.sort_unstable();
    assert_eq!(layers, ["T", "T_a", "T_b", "T_se", "direct_traced"]);
    for (name, values) in &only.channels {
        let full = whole.get(name).expect("the full run has the channel");
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(values), bits(full), "{name}");
    }
    assert!(d.join("only/T.png").exists() && !d.join("only/U.png").exists());
    let (code, _, stderr) = rsm(&["reference", "scene.toml", "--only", "T,V"], d);
    assert_ne!(code, 0);
    assert!(
        stderr.contains("--only") && stderr.contains("\"V\""),
        "{stderr}"
    );
}

/// With the box pixel filter the tiles hold the ray-traced direct light's halves too, and
/// merge into the whole run's files byte for byte; a box tile and a centre tile are not of
/// one run.
#[test]
fn box_filtered_tiles_merge_byte_for_byte() {
    let dir = scene_dir();
    let d = dir.path();
    let pf = ["--pixel-filter", "box"];
    reference(d, "whole", &pf);
    for k in 0..2 {
        let tile = format!("{k}/2");
        reference(d, &format!("b{k}"), &["--tile", &tile, pf[0], pf[1]]);
    }
    let (code, _, stderr) = rsm(&["merge", "--out", "merged", "b1", "b0"], d);
    assert_eq!(code, 0, "{stderr}");
    for file in ["reference.exr", "T.png", "U.png", "direct_traced.png"] {
        assert!(
            bytes(&d.join("whole").join(file)) == bytes(&d.join("merged").join(file)),
            "{file} differs from the whole run's"
        );
    }
    let set = rsm_reference::image::exr::read_channels(&d.join("merged/reference.exr")).unwrap();
    for layer in ["direct_traced_a", "direct_traced_b", "direct_traced_se"] {
        assert!(set.rgb_layers().contains(&layer), "{layer}");
    }
    reference(d, "c1", &["--tile", "1/2"]);
    let (code, _, stderr) = rsm(&["merge", "--out", "mixed", "b0", "c1"], d);
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("`parameters` differs"), "{stderr}");
}
