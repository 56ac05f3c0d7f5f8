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
/// or is not writable, or any step of the write fails.
pub fn write_atomically<F>(path: &Path, write: F) -> Result<()>
where
    F: FnOnce(&mut BufWriter<File>) -> io::Result<()>,
{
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

/// Checks, without creating anything, that [`ensure_dir`] can make `dir` a directory:
/// `dir` is a directory, or does not exist and its nearest existing ancestor is a
/// directory. Commands call it before their work starts, so that a long run does not fail
/// at its end on an output path that can never be written.
///
/// # Errors
///
/// [`Error::Write`] naming `dir` when it, or one of its ancestors, exists and is not a
/// directory.
pub fn check_dir(dir: &Path) -> Result<()> {
    let mut current = Some(dir);
    while let Some(d) = current {
        if d.as_os_str().is_empty() {
            return Ok(());
        }
        match std::fs::metadata(d) {
            Ok(meta) if meta.is_dir() => return Ok(()),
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
