//! Interruption and write faults.
//!
//! * Ctrl-C (SIGINT, sent with `kill -INT`) during a long `rsm study` or `rsm render`
//!   stops the program within about a second with exit status 130, and leaves no file and
//!   no temporary `.NAME.tmp-*` file behind.
//! * A full disk is simulated with the file-size limit (`ulimit -f`, SIGXFSZ ignored): the
//!   kernel refuses writes past 1 KiB with EFBIG, exactly as a full disk refuses them with
//!   ENOSPC. The program reports it (exit status 1, the message names the file) and leaves
//!   no temporary file. (Tests run as root here, so a read-only directory would not stop a
//!   write; an output directory below a regular file is covered by `tests/bad_input.rs`.)

#![cfg(unix)]

use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// Every file under `dir` (recursively), relative to it; empty when `dir` does not exist.
fn files(dir: &Path) -> Vec<String> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in entries {
            let p = e.expect("entry").path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.push(p.strip_prefix(dir).expect("prefix").display().to_string());
            }
        }
    }
    out.sort();
    out
}

/// Waits for `child` at most `limit`; kills it and fails when it does not exit.
fn wait_for(child: &mut Child, limit: Duration) -> (i32, Duration) {
    let start = Instant::now();
    loop {
        if let Some(status) = child.try_wait().expect("try_wait") {
            return (status.code().unwrap_or(-1), start.elapsed());
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            panic!("rsm did not exit within {limit:?} of SIGINT");
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// Starts `rsm ARGS` in `root`, sends SIGINT after `after`, and checks the exit.
fn interrupt(args: &[&str], after: Duration) {
    let dir = tempfile::tempdir().expect("tempdir");
    let root = dir.path();
    let mut child = Command::new(env!("CARGO_BIN_EXE_rsm"))
        .args(args)
        .current_dir(root)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn rsm");
    std::thread::sleep(after);
    assert!(
        child.try_wait().expect("try_wait").is_none(),
        "rsm {args:?} finished before the signal: make the work longer"
    );
    let status = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .expect("run kill");
    assert!(status.success());
    let (code, took) = wait_for(&mut child, Duration::from_secs(10));
    let mut stderr = String::new();
    if let Some(mut e) = child.stderr.take() {
        use std::io::Read;
        let _ = e.read_to_string(&mut stderr);
    }
    eprintln!("rsm {args:?}: exit {code} {took:?} after SIGINT");
    assert_eq!(code, 130, "rsm {args:?}: {stderr}");
    assert!(stderr.contains("interrupted"), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(
        took < Duration::from_millis(1500),
        "rsm {args:?} took {took:?} to stop after SIGINT"
    );
    let left = files(root);
    assert!(left.is_empty(), "rsm {args:?} left {left:?}");
}

#[test]
fn sigint_stops_a_long_study_without_writing() {
    interrupt(
        &[
            "study", "--out", "o", "--width", "640", "--height", "480", "--spp", "256",
        ],
        Duration::from_millis(1500),
    );
}

#[test]
fn sigint_stops_a_long_exhaustive_render_without_writing() {
    interrupt(
        &[
            "render",
            "--out",
            "o",
            "--width",
            "640",
            "--height",
            "480",
            "--rsm-size",
            "512",
            "--estimator",
            "exhaustive-map",
        ],
        Duration::from_millis(1500),
    );
}

#[test]
fn sigint_stops_a_long_reference_without_writing() {
    interrupt(
        &[
            "reference",
            "--out",
            "o",
            "--width",
            "640",
            "--height",
            "480",
            "--spp",
            "1024",
        ],
        Duration::from_millis(1500),
    );
}

#[test]
fn sigint_stops_a_long_export_without_writing() {
    interrupt(
        &[
            "export",
            "--out",
            "o",
            "--width",
            "1024",
            "--height",
            "768",
            "--rsm-size",
            "1024",
            "--samples",
            "4000",
        ],
        Duration::from_millis(1500),
    );
}

/// Runs `rsm ARGS` under a 1 KiB file-size limit; returns (exit code, stderr, root).
fn with_full_disk(args: &[&str]) -> (i32, String, tempfile::TempDir) {
    let dir = tempfile::tempdir().expect("tempdir");
    let script = "trap '' XFSZ; ulimit -f 1 || exit 99; exec \"$0\" \"$@\"";
    let out = Command::new("sh")
        .arg("-c")
        .arg(script)
        .arg(env!("CARGO_BIN_EXE_rsm"))
        .args(args)
        .current_dir(dir.path())
        .output()
        .expect("run sh");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).into_owned(),
        dir,
    )
}

#[test]
fn a_full_disk_is_reported_and_leaves_no_temporary_file() {
    let tiny = [
        "--width",
        "32",
        "--height",
        "24",
        "--rsm-size",
        "32",
        "--samples",
        "4",
    ];
    for command in [
        &["render", "--out", "o"][..],
        &["export", "--out", "o"],
        &["study", "--out", "o", "--spp", "2"],
        &["reference", "--out", "o", "--spp", "2"],
    ] {
        // `reference` does not offer the gather's `--samples`.
        let keep = if command[0] == "reference" {
            6
        } else {
            tiny.len()
        };
        let args: Vec<&str> = command.iter().chain(&tiny[..keep]).copied().collect();
        let (code, stderr, dir) = with_full_disk(&args);
        assert_ne!(code, 99, "ulimit -f is not available");
        assert_eq!(code, 1, "rsm {args:?}: {stderr}");
        assert!(stderr.contains("cannot write"), "{stderr}");
        assert!(
            stderr.contains("o/"),
            "the message names the file: {stderr}"
        );
        assert!(!stderr.contains("panicked"), "{stderr}");
        let left = files(dir.path());
        assert!(
            left.iter().all(|f| !f.contains(".tmp-")),
            "rsm {args:?} left a temporary file: {left:?}"
        );
        // Whatever was written before the failure is complete (files are written
        // atomically): small enough to fit under the limit.
        for f in &left {
            let len = std::fs::metadata(dir.path().join(f))
                .expect("metadata")
                .len();
            assert!(
                len <= 1024,
                "{f} is {len} bytes, over the limit: half-written?"
            );
        }
        eprintln!(
            "rsm {args:?} on a full disk: exit 1, {}; kept {left:?}",
            stderr.trim()
        );
    }
}

/// A stage that cannot poll the flag (encoding a 4096x4096 RSM's EXR takes about ten
/// seconds): the program's watchdog stops it within about half a second, removes its
/// temporary files, and every file left is complete.
#[test]
fn sigint_during_a_long_file_write_stops_and_leaves_only_complete_files() {
    let dir = tempfile::tempdir().expect("tempdir");
    let root = dir.path();
    let mut child = Command::new(env!("CARGO_BIN_EXE_rsm"))
        .args([
            "render",
            "--out",
            "o",
            "--width",
            "64",
            "--height",
            "48",
            "--rsm-size",
            "4096",
            "--samples",
            "16",
        ])
        .current_dir(root)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn rsm");
    // Wait until the big write has begun: its temporary file appears.
    let start = Instant::now();
    loop {
        let writing = files(&root.join("o"))
            .iter()
            .any(|f| f.starts_with(".rsm.exr.tmp-"));
        if writing {
            break;
        }
        assert!(
            child.try_wait().expect("try_wait").is_none(),
            "rsm finished before the RSM's file was written: make the work longer"
        );
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "the RSM write never started"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(200));
    let status = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .expect("run kill");
    assert!(status.success());
    let (code, took) = wait_for(&mut child, Duration::from_secs(10));
    assert_eq!(code, 130);
    assert!(took < Duration::from_millis(1500), "took {took:?} to stop");
    let left = files(&root.join("o"));
    assert!(
        left.iter().all(|f| !f.contains(".tmp-")),
        "temporary files left: {left:?}"
    );
    assert!(!left.contains(&"rsm.exr".to_string()), "{left:?}");
    // What was written before the signal is complete.
    for f in left.iter().filter(|f| f.ends_with(".exr")) {
        rsm_reference::image::exr::read_channels(&root.join("o").join(f)).expect("complete EXR");
    }
}
