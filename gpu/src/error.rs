//! The crate's error type: every error caused by the input names the file (and the field).

use std::path::PathBuf;

/// Everything that can go wrong in `rsm-gpu`.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// An error of the reference crate: an EXR that cannot be read or written (it names
    /// the file and, for a missing channel, the channels present).
    #[error(transparent)]
    Reference(#[from] rsm_reference::Error),
    /// An exported file is missing something or holds something inconsistent.
    #[error("{}: {message}", file.display())]
    Export {
        /// The file concerned (`params.json`, `pattern.bin`, an RSM EXR, ...).
        file: PathBuf,
        /// What is wrong, naming the field where there is one.
        message: String,
    },
    /// No GPU adapter (Vulkan, Metal or DX12 device) could be found.
    #[error("no GPU adapter: {0}")]
    NoAdapter(String),
    /// The device refused something (limits, validation, out of memory, lost device).
    #[error("GPU: {0}")]
    Gpu(String),
}

impl Error {
    /// The program's exit status for this error: 2 for unusable input, 3 when there is no
    /// GPU adapter, 1 otherwise (a GPU failure, a write error).
    pub fn exit_code(&self) -> i32 {
        match self {
            Error::Reference(e) => e.exit_code(),
            Error::Export { .. } => 2,
            Error::NoAdapter(_) => 3,
            Error::Gpu(_) => 1,
        }
    }

    /// Shorthand for an [`Error::Export`].
    pub fn export(file: impl Into<PathBuf>, message: impl Into<String>) -> Self {
        Error::Export {
            file: file.into(),
            message: message.into(),
        }
    }
}

/// The crate's result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;
