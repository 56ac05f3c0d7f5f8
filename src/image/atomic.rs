//! Atomic file output: a file is either absent, its previous version, or complete.
//!
//! [`write_atomically`] writes to a temporary file beside the destination (same directory,
//! so the final rename never crosses a file system), flushes it, `fsync`s it and renames it
//! over the destination. A reader (or a crash, or Ctrl-C) therefore never sees a half-written
//! image: the destination keeps its old contents until the new ones are complete. On any
//! error the temporary file is removed and the destination is left untouched.
//!
//! Temporary files are named `.NAME.tmp-PID-N` (hidden on Unix), with `NAME` the
//! destination's file name, `PID` this process's id and `N` a per-process counter, so that
//! concurrent writes of the same file from several threads or processes do not collide.

use std::fs::{File, OpenOptions};
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use crate::error::{Error, Result};

/// Makes temporary file names unique within this process (not state that affects any output).
static TEMP_COUNTER: AtomicU64 = AtomicU64::new(0);

/// How many temporary names to try before giving up (stale files from crashed runs that
/// happened to have this process id).
const TEMP_ATTEMPTS: u32 = 64;

/// Writes `path` atomically: `write` fills a buffered temporary file in the same directory,
/// which is then flushed, synced to disk and renamed over `path`.
///
/// The closure receives the buffered writer; it need not flush it. If the closure, the
/// flush, the sync or the rename fails, the temporary file is removed, an existing file at
/// `path` is left as it was, and the error is an [`Error::Write`] naming `path` (not the
/// temporary file).
///
/// The new file gets the default permissions of a newly created file (as `File::create`),
/// not those of the file it replaces; if `path` is a symbolic link, the link itself is
/// replaced by the new file.
///
/// # Errors
///
/// [`Error::Write`] naming `path` when `path` has no file name, its directory does not exist
/// or is not writable, `path` exists and is not a regular file or a symbolic link (a FIFO,
/// a device node such as `/dev/null`, a directory, a socket: replacing it would destroy it),
/// or any step of the write fails.
pub fn write_atomically<F>(path: &Path, write: F) -> Result<()>
where
    F: FnOnce(&mut BufWriter<File>) -> io::Result<()>,
{
    check_replaceable(path)?;
    let (temp_path, file) = create_temp_file(path).map_err(|e| Error::write(path, e))?;
    let result = fill_and_commit(file, &temp_path, path, write);
    if let Err(e) = result {
        // Best effort: the original error is what matters to the user.
        let _ = std::fs::remove_file(&temp_path);
        return Err(Error::write(path, e));
    }
    sync_parent_dir(path);
    Ok(())
}

/// Removes the temporary files this process has open or left in `dir` (those named
/// `.NAME.tmp-PID-N` with this process's id), returning how many were removed. For a
/// program that must stop at once (the command-line program's Ctrl-C watchdog): the
/// destinations are never touched, so they stay absent or complete.
pub fn remove_own_temp_files(dir: &Path) -> usize {
    let marker = format!(".tmp-{}-", std::process::id());
    let dir = if dir.as_os_str().is_empty() {
        Path::new(".")
    } else {
        dir
    };
    let Ok(entries) = std::fs::read_dir(dir) else {
        return 0;
    };
    let mut removed = 0;
    for entry in entries.flatten() {
        let name = entry.file_name();
        let name = name.to_string_lossy();
        if name.starts_with('.')
            && name.contains(&marker)
            && std::fs::remove_file(entry.path()).is_ok()
        {
            removed += 1;
        }
    }
    removed
}

/// Creates the directory `dir` and any missing parents.
///
/// Succeeds without doing anything when `dir` already is a directory (or is empty, meaning
/// the current directory).
///
/// # Errors
///
/// [`Error::Write`] naming `dir` when it exists but is not a directory, or when it cannot be
/// created (a parent is a regular file, no permission, ...).
pub fn ensure_dir(dir: &Path) -> Result<()> {
    if dir.as_os_str().is_empty() {
        return Ok(());
    }
    match std::fs::metadata(dir) {
        Ok(meta) if meta.is_dir() => return Ok(()),
        Ok(_) => {
            return Err(Error::write(
                dir,
                io::Error::new(
                    io::ErrorKind::AlreadyExists,
                    "the path exists and is not a directory",
                ),
            ));
        }
        Err(_) => {}
    }
    std::fs::create_dir_all(dir).map_err(|e| Error::write(dir, e))
}

/// Checks that [`ensure_dir`] can make `dir` a directory and that files can be written
/// there: `dir` is a directory, or does not exist and its nearest existing ancestor is a
/// directory; in that directory a probe temporary file is created and removed at once (so a
/// read-only file system, a full quota or `/proc` is found now). When `dir` exists, stale
/// temporary files of dead processes are removed from it ([`remove_stale_temp_files`]).
/// Commands call it before their work starts, so that a long run does not fail at its end
/// on an output path that can never be written. Nothing else is created.
///
/// # Errors
///
/// [`Error::Write`] naming `dir` when it, or one of its ancestors, exists and is not a
/// directory, or when the probe file cannot be created there.
pub fn check_dir(dir: &Path) -> Result<()> {
    let mut current = Some(dir);
    while let Some(d) = current {
        let probe_in = if d.as_os_str().is_empty() {
            Path::new(".")
        } else {
            d
        };
        match std::fs::metadata(probe_in) {
            Ok(meta) if meta.is_dir() => {
                if probe_in == dir {
                    remove_stale_temp_files(dir);
                }
                return probe_dir(probe_in).map_err(|e| {
                    let what = if probe_in == dir {
                        format!("cannot create a file there ({e})")
                    } else {
                        format!("cannot create a file in {} ({e})", probe_in.display())
                    };
                    Error::write(dir, io::Error::new(e.kind(), what))
                });
            }
            Ok(_) => {
                let what = if d == dir {
                    "the path exists and is not a directory".to_owned()
                } else {
                    format!("{} is not a directory", d.display())
                };
                return Err(Error::write(
                    dir,
                    io::Error::new(io::ErrorKind::NotADirectory, what),
                ));
            }
            Err(_) => current = d.parent(),
        }
    }
    Ok(())
}

/// Refuses to replace anything at `path` that is neither a regular file nor a symbolic link
/// (whose link alone would be replaced).
fn check_replaceable(path: &Path) -> Result<()> {
    match std::fs::symlink_metadata(path) {
        Ok(meta) if !(meta.is_file() || meta.file_type().is_symlink()) => Err(Error::write(
            path,
            io::Error::new(
                io::ErrorKind::AlreadyExists,
                format!(
                    "the path exists and is {}, not a regular file: refusing to replace it",
                    describe(&meta)
                ),
            ),
        )),
        _ => Ok(()),
    }
}

/// A few words for what a non-regular file is.
fn describe(meta: &std::fs::Metadata) -> &'static str {
    let kind = meta.file_type();
    if kind.is_dir() {
        return "a directory";
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if kind.is_fifo() {
            return "a FIFO (named pipe)";
        }
        if kind.is_char_device() || kind.is_block_device() {
            return "a device node";
        }
        if kind.is_socket() {
            return "a socket";
        }
    }
    "a special file"
}

/// The rule that no output of a run replaces one of its inputs (a scene, mesh, MTL,
/// texture, or an image given to `compare`): built from the run's input paths, it refuses
/// an output path that names the same file. Paths are compared canonicalised (symbolic
/// links and `..` resolved; an output's directory is resolved and its own name kept, since
/// [`write_atomically`] replaces a link itself, not its target). Inputs that do not exist
/// are ignored (they cannot be overwritten).
#[derive(Clone, Debug, Default)]
pub struct OutputGuard {
    /// The canonical paths of the run's inputs.
    inputs: Vec<PathBuf>,
}

impl OutputGuard {
    /// A guard for a run reading `inputs`.
    pub fn new<P: AsRef<Path>>(inputs: impl IntoIterator<Item = P>) -> OutputGuard {
        OutputGuard {
            inputs: inputs
                .into_iter()
                .filter_map(|p| std::fs::canonicalize(p.as_ref()).ok())
                .collect(),
        }
    }

    /// Checks that `path` may be written: it is not one of the inputs, and it is not a
    /// special file (see [`write_atomically`]).
    ///
    /// # Errors
    ///
    /// [`Error::Write`] naming `path` and saying which rule it breaks.
    pub fn check(&self, path: &Path) -> Result<()> {
        check_replaceable(path)?;
        let target = match std::fs::symlink_metadata(path) {
            Ok(meta) if meta.file_type().is_symlink() => path
                .file_name()
                .and_then(|name| Some(std::fs::canonicalize(parent_dir(path)).ok()?.join(name))),
            _ => std::fs::canonicalize(path).ok(),
        };
        if let Some(target) = target
            && self.inputs.contains(&target)
        {
            return Err(Error::write(
                path,
                io::Error::new(
                    io::ErrorKind::AlreadyExists,
                    "it is an input of this run: refusing to overwrite it",
                ),
            ));
        }
        Ok(())
    }

    /// Checks, before a run's work starts, the files it will write into the directory
    /// `dir`: every entry of `dir` whose name `writes` accepts (the names a writer such as
    /// [`crate::render::output::writes_file`] writes there) must pass [`check`](Self::check):
    /// it is not an input of the run (a texture named `combined.png` beside the scene, with
    /// `--out .`) and not a special file (a FIFO named `render.exr`). A `dir` that does
    /// not exist yet holds nothing to protect.
    ///
    /// # Errors
    ///
    /// [`Error::Write`] naming the first such entry and the rule it breaks; an entry of
    /// `dir` that cannot be listed is ignored (the write itself will report it).
    pub fn check_outputs_in(&self, dir: &Path, writes: &dyn Fn(&str) -> bool) -> Result<()> {
        let listed = if dir.as_os_str().is_empty() {
            Path::new(".")
        } else {
            dir
        };
        let Ok(entries) = std::fs::read_dir(listed) else {
            return Ok(());
        };
        let mut names: Vec<std::ffi::OsString> = entries
            .flatten()
            .map(|e| e.file_name())
            .filter(|n| n.to_str().is_some_and(writes))
            .collect();
        // A stable order, so that the same directory always gives the same message.
        names.sort();
        for name in names {
            self.check(&dir.join(name))?;
        }
        Ok(())
    }
}

/// Removes, from `dir`, the temporary files (named `.NAME.tmp-PID-N`, see the module
/// documentation) that processes which no longer run left behind (a `kill -9`, a power
/// cut), returning how many were removed. Only names of exactly that pattern are touched,
/// and only where `PID` is not this process and no process with that id runs (checked
/// under `/proc`; elsewhere nothing is removed). Errors are ignored: stale files are an
/// untidiness, not a failure.
pub fn remove_stale_temp_files(dir: &Path) -> usize {
    let dir = if dir.as_os_str().is_empty() {
        Path::new(".")
    } else {
        dir
    };
    let proc = Path::new("/proc/self");
    if !proc.exists() {
        return 0;
    }
    let Ok(entries) = std::fs::read_dir(dir) else {
        return 0;
    };
    let own = std::process::id();
    let mut removed = 0;
    for entry in entries.flatten() {
        let name = entry.file_name();
        let Some(pid) = name.to_str().and_then(temp_file_pid) else {
            continue;
        };
        if pid == own || Path::new("/proc").join(pid.to_string()).exists() {
            continue;
        }
        if entry.file_type().is_ok_and(|t| t.is_file())
            && std::fs::remove_file(entry.path()).is_ok()
        {
            removed += 1;
        }
    }
    removed
}

/// The `PID` of a temporary file's name `.NAME.tmp-PID-N` (`NAME` not empty, `PID` and `N`
/// decimal), or `None` for any other name.
fn temp_file_pid(name: &str) -> Option<u32> {
    let rest = name.strip_prefix('.')?;
    let at = rest.rfind(".tmp-")?;
    if at == 0 {
        return None;
    }
    let (pid, n) = rest[at + 5..].split_once('-')?;
    let decimal = |s: &str| !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit());
    if !(decimal(pid) && decimal(n)) {
        return None;
    }
    pid.parse().ok()
}

/// Creates and removes a temporary file in `dir` (which must exist), to learn that files
/// can be created there.
fn probe_dir(dir: &Path) -> io::Result<()> {
    let (temp_path, file) = create_temp_file(&dir.join("probe"))?;
    drop(file);
    std::fs::remove_file(temp_path)
}

/// The directory holding `path` (`.` for a bare file name).
fn parent_dir(path: &Path) -> &Path {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    }
}

/// Creates a new, uniquely named temporary file beside `path`.
fn create_temp_file(path: &Path) -> io::Result<(PathBuf, File)> {
    let name = path.file_name().ok_or_else(|| {
        io::Error::new(
            io::ErrorKind::InvalidInput,
            "the output path does not name a file",
        )
    })?;
    let dir = parent_dir(path);
    let pid = std::process::id();
    let mut last_err = None;
    for _ in 0..TEMP_ATTEMPTS {
        let n = TEMP_COUNTER.fetch_add(1, Ordering::Relaxed);
        let mut temp_name = std::ffi::OsString::from(".");
        temp_name.push(name);
        temp_name.push(format!(".tmp-{pid}-{n}"));
        let temp_path = dir.join(temp_name);
        match OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&temp_path)
        {
            Ok(file) => return Ok((temp_path, file)),
            Err(e) if e.kind() == io::ErrorKind::AlreadyExists => last_err = Some(e),
            Err(e) => return Err(e),
        }
    }
    Err(last_err.unwrap_or_else(|| io::Error::other("cannot create a temporary file")))
}

/// Runs the caller's writer on `file`, flushes, syncs and renames it to `path`.
fn fill_and_commit<F>(file: File, temp_path: &Path, path: &Path, write: F) -> io::Result<()>
where
    F: FnOnce(&mut BufWriter<File>) -> io::Result<()>,
{
    let mut writer = BufWriter::new(file);
    write(&mut writer)?;
    writer.flush()?;
    let file = writer
        .into_inner()
        .map_err(io::IntoInnerError::into_error)?;
    file.sync_all()?;
    drop(file);
    std::fs::rename(temp_path, path)
}

/// Makes the rename durable on Unix by syncing the directory; failures are ignored (some
/// file systems do not support it, and the data itself is already synced).
fn sync_parent_dir(path: &Path) {
    #[cfg(unix)]
    if let Ok(dir) = File::open(parent_dir(path)) {
        let _ = dir.sync_all();
    }
    #[cfg(not(unix))]
    let _ = path;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn temporary_names_are_recognised_exactly() {
        assert_eq!(temp_file_pid(".study.exr.tmp-1234-5"), Some(1234));
        assert_eq!(temp_file_pid(".a.tmp-b.tmp-77-0"), Some(77));
        for other in [
            "study.exr.tmp-1234-5",
            "..tmp-1-2",
            ".study.exr.tmp-12a-5",
            ".study.exr.tmp-12-",
            ".study.exr.tmp-12",
            ".study.exr",
            ".x.tmp-99999999999-1",
        ] {
            assert_eq!(temp_file_pid(other), None, "{other}");
        }
    }

    #[test]
    fn stale_temporary_files_of_dead_processes_are_removed() {
        if !Path::new("/proc/self").exists() {
            return;
        }
        let dir = tempfile::tempdir().expect("temp dir");
        let d = dir.path();
        // 4294967 is above Linux's largest process id (2^22): never a running process.
        let names = [
            (".study.exr.tmp-4294967-0", false),
            (&*format!(".study.exr.tmp-{}-3", std::process::id()), true),
            (".notes.txt", true),
            ("study.exr.tmp-4294967-0", true),
            ("study.exr", true),
        ];
        for (name, _) in &names {
            std::fs::write(d.join(name), b"x").expect("write");
        }
        assert_eq!(remove_stale_temp_files(d), 1);
        for (name, kept) in &names {
            assert_eq!(d.join(name).exists(), *kept, "{name}");
        }
        // check_dir removes them too, and leaves no probe file.
        std::fs::write(d.join(".a.png.tmp-4294967-9"), b"x").expect("write");
        check_dir(d).expect("a writable directory");
        assert!(!d.join(".a.png.tmp-4294967-9").exists());
        assert_eq!(std::fs::read_dir(d).expect("list").count(), names.len() - 1);
    }

    #[test]
    fn a_directory_that_cannot_take_files_is_found_before_the_work() {
        if Path::new("/proc/self").exists() {
            let e = check_dir(Path::new("/proc/out")).expect_err("/proc takes no files");
            assert!(
                e.to_string().contains("cannot create a file in /proc"),
                "{e}"
            );
            let e = check_dir(Path::new("/proc")).expect_err("/proc takes no files");
            assert!(e.to_string().contains("cannot create a file there"), "{e}");
        }
    }

    #[cfg(unix)]
    #[test]
    fn special_files_are_never_replaced() {
        let e = write_atomically(Path::new("/dev/null"), |_| Ok(())).expect_err("device");
        assert!(e.to_string().contains("a device node"), "{e}");
        let dir = tempfile::tempdir().expect("temp dir");
        let fifo = dir.path().join("pipe.json");
        let made = std::process::Command::new("mkfifo").arg(&fifo).status();
        if made.is_ok_and(|s| s.success()) {
            let e = write_atomically(&fifo, |_| Ok(())).expect_err("FIFO");
            assert!(e.to_string().contains("a FIFO"), "{e}");
            assert!(OutputGuard::default().check(&fifo).is_err());
        }
        let sub = dir.path().join("sub");
        std::fs::create_dir(&sub).expect("mkdir");
        let e = write_atomically(&sub, |_| Ok(())).expect_err("directory");
        assert!(e.to_string().contains("a directory"), "{e}");
    }

    #[test]
    fn the_guard_refuses_the_inputs_under_any_name() {
        let dir = tempfile::tempdir().expect("temp dir");
        let d = dir.path();
        std::fs::create_dir(d.join("sub")).expect("mkdir");
        std::fs::write(d.join("combined.png"), b"texture").expect("write");
        std::fs::write(d.join("other.png"), b"other").expect("write");
        let guard = OutputGuard::new([d.join("combined.png"), d.join("missing.obj")]);
        for same in [d.join("combined.png"), d.join("sub/../combined.png")] {
            let e = guard.check(&same).expect_err("an input");
            assert!(e.to_string().contains("an input of this run"), "{e}");
        }
        assert!(guard.check(&d.join("other.png")).is_ok());
        assert!(guard.check(&d.join("new.png")).is_ok());
        assert!(guard.check(&d.join("missing.obj")).is_ok());
        #[cfg(unix)]
        {
            // A link to an input is replaced itself, never its target: allowed.
            let link = d.join("link.png");
            std::os::unix::fs::symlink(d.join("combined.png"), &link).expect("symlink");
            assert!(guard.check(&link).is_ok());
            // An input reached through a linked directory is still the input.
            std::os::unix::fs::symlink(d, d.join("again")).expect("symlink");
            assert!(guard.check(&d.join("again/combined.png")).is_err());
        }
    }

    #[test]
    fn the_guard_checks_what_a_run_writes_in_its_output_directory() {
        let dir = tempfile::tempdir().expect("temp dir");
        let d = dir.path();
        std::fs::write(d.join("combined.png"), b"texture").expect("write");
        std::fs::write(d.join("wood.png"), b"texture").expect("write");
        std::fs::write(d.join("render.exr"), b"an old render").expect("write");
        let guard = OutputGuard::new([d.join("combined.png"), d.join("wood.png")]);
        let writes = |name: &str| matches!(name, "combined.png" | "render.exr");
        let e = guard.check_outputs_in(d, &writes).expect_err("an input");
        let message = e.to_string();
        assert!(message.contains("combined.png"), "{message}");
        assert!(message.contains("an input of this run"), "{message}");
        // wood.png is an input but not written; render.exr is written but no input.
        let writes = |name: &str| matches!(name, "render.exr" | "direct.png");
        assert!(guard.check_outputs_in(d, &writes).is_ok());
        // A directory that does not exist yet holds nothing to protect.
        assert!(guard.check_outputs_in(&d.join("new"), &writes).is_ok());
        #[cfg(unix)]
        {
            let made = std::process::Command::new("mkfifo")
                .arg(d.join("direct.png"))
                .status();
            if made.is_ok_and(|s| s.success()) {
                let e = guard.check_outputs_in(d, &writes).expect_err("a FIFO");
                assert!(e.to_string().contains("a FIFO"), "{e}");
            }
        }
    }
}
