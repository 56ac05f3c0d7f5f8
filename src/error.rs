//! The crate's error type.
//!
//! Every error that can be caused by user input names the place it came from: the file, and
//! where the format allows it the line and the field. [`Error::exit_code`] maps an error to
//! the command-line program's exit status (2 for unusable input, 1 for everything else).

use std::path::PathBuf;

/// Everything that can go wrong in this crate.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// An input file could not be read (missing, a directory, unreadable).
    #[error("cannot read {path}: {source}")]
    Read {
        /// The file concerned.
        path: PathBuf,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// An output file could not be written (unwritable directory, full disk, ...).
    #[error("cannot write {path}: {source}")]
    Write {
        /// The file or directory concerned.
        path: PathBuf,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// A scene file is malformed or holds a value that is out of range.
    #[error("{file}: {message}")]
    Scene {
        /// The scene file (or `<built-in>` for the embedded scene).
        file: String,
        /// What is wrong, naming the line and the field where known.
        message: String,
    },
    /// An OBJ or MTL file is malformed.
    #[error("{file}{}: {message}", line.map(|l| format!(":{l}")).unwrap_or_default())]
    Mesh {
        /// The OBJ or MTL file.
        file: String,
        /// The 1-based line number, where known.
        line: Option<usize>,
        /// What is wrong.
        message: String,
    },
    /// A parameter (from the scene file or the command line) is invalid.
    #[error("invalid {field}: {message}")]
    Parameter {
        /// The parameter's name as the user wrote it (`--rsm-size`, `camera.fov`, ...).
        field: String,
        /// What is wrong with it.
        message: String,
    },
    /// An image file could not be decoded or encoded.
    #[error("{path}: {message}")]
    Image {
        /// The image file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
    /// The user interrupted the work (Ctrl-C); nothing was written.
    #[error("interrupted")]
    Interrupted,
}

impl Error {
    /// The command-line program's exit status for this error: 2 for unusable input, 130 for
    /// an interruption, 1 otherwise (for example a write error on the output).
    pub fn exit_code(&self) -> i32 {
        match self {
            Error::Scene { .. } | Error::Mesh { .. } | Error::Parameter { .. } => 2,
            Error::Image { .. } => 2,
            Error::Read { .. } => 2,
            Error::Write { .. } => 1,
            Error::Interrupted => 130,
        }
    }

    /// Shorthand for a [`Error::Parameter`].
    pub fn parameter(field: impl Into<String>, message: impl Into<String>) -> Self {
        Error::Parameter {
            field: field.into(),
            message: message.into(),
        }
    }

    /// Shorthand for an [`Error::Read`].
    pub fn read(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Read {
            path: path.into(),
            source,
        }
    }

    /// Shorthand for an [`Error::Write`].
    pub fn write(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Write {
            path: path.into(),
            source,
        }
    }
}

/// The crate's result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;
