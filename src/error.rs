//! The library's one error type. Every variant names the broken invariant and
//! the values involved, so the CLI can print it as a single line.

use std::path::PathBuf;

/// Everything that can go wrong in futurist's library.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Reading or writing a file failed.
    #[error("{}: {err}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        err: std::io::Error,
    },
    /// The glTF file is malformed or uses something futurist refuses.
    #[error("invalid glTF: {0}")]
    Gltf(String),
    /// A request that cannot be satisfied (bad option value, unknown clip, …).
    #[error("{0}")]
    Invalid(String),
    /// The job would need more voxels than allowed.
    #[error(
        "this sculpture needs about {estimated} voxels, more than --max-voxels {limit}; \
         lower --resolution, raise --voxel, or raise --max-voxels"
    )]
    TooManyVoxels {
        /// Estimated narrow-band voxel count.
        estimated: u64,
        /// The limit in force.
        limit: u64,
    },
    /// OpenVDB threw an exception.
    #[error("OpenVDB: {0}")]
    Vdb(String),
    /// The job was cancelled (see [`crate::progress::Progress::cancel`]).
    #[error("cancelled")]
    Cancelled,
    /// The mesh failed the printability checks and was not written.
    #[error("mesh is not printable, not written: {0}")]
    NotPrintable(String),
}

/// Result alias for the library.
pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    /// `Ok(())` when `value` is finite and positive, else
    /// `{what} must be positive, got {value}` (`what` names the flag).
    pub(crate) fn require_positive(what: &str, value: f32) -> Result<()> {
        if value.is_finite() && value > 0.0 {
            return Ok(());
        }
        Err(Error::Invalid(format!(
            "{what} must be positive, got {value}"
        )))
    }

    /// As [`Error::require_positive`], zero allowed.
    pub(crate) fn require_non_negative(what: &str, value: f32) -> Result<()> {
        if value.is_finite() && value >= 0.0 {
            return Ok(());
        }
        Err(Error::Invalid(format!(
            "{what} must be zero or positive, got {value}"
        )))
    }

    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.into(),
            err: source,
        }
    }
}

impl From<cxx::Exception> for Error {
    fn from(e: cxx::Exception) -> Self {
        // Clamp: exception text from C++ is not under our control.
        let mut msg: String = e.what().chars().take(300).collect();
        msg = msg.replace('\n', " ");
        Error::Vdb(msg)
    }
}
