//! Errors. Everything that comes from user input (scene files, OBJ/MTL, images, CLI values)
//! is an [`Error::Input`] naming the file (and line where there is one); `main` prints the
//! chain on one line and exits with code 2, so scripts tell bad input from a crash.

use std::fmt;
use std::path::{Path, PathBuf};

/// Where in the user's input an error is.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Location {
    pub path: PathBuf,
    pub line: Option<usize>,
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.line {
            Some(l) => write!(f, "{}:{}", self.path.display(), l),
            None => write!(f, "{}", self.path.display()),
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Bad user input: a file that is missing, malformed or holds invalid values.
    #[error("{location}: {message}")]
    Input { location: Location, message: String },
    /// A bad command-line value.
    #[error("{0}")]
    Usage(String),
    /// Image reading or writing.
    #[error(transparent)]
    Film(#[from] FilmError),
    /// Visibility backend construction (the backend's message,
    /// [`crate::visibility::BackendError`]).
    #[error("{0}")]
    Backend(String),
    /// Two images that were to be identical are not (`diff --exact`): exit code 1.
    #[error("{0}")]
    Differ(String),
    /// Writing an output.
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
}

impl Error {
    pub fn input(path: &Path, line: Option<usize>, message: impl Into<String>) -> Error {
        Error::Input {
            location: Location {
                path: path.to_path_buf(),
                line,
            },
            message: message.into(),
        }
    }

    pub fn io(path: &Path, source: std::io::Error) -> Error {
        Error::Io {
            path: path.to_path_buf(),
            source,
        }
    }
}

pub type Result<T, E = Error> = std::result::Result<T, E>;

/// 1-based line of byte offset `pos` in `text`.
pub fn line_of(text: &str, pos: usize) -> usize {
    text.as_bytes()[..pos.min(text.len())]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}

/// What a writer of an output file can fail with ([`crate::output::Outputs::stage`]);
/// reported against the final path.
pub type WriteError = Box<dyn std::error::Error + Send + Sync>;

/// What went wrong reading or writing an image file. Every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum FilmError {
    #[error("{}: cannot {action}: {source}", path.display())]
    Io {
        path: PathBuf,
        /// What was being done, e.g. "create temporary file", "rename onto".
        action: &'static str,
        source: std::io::Error,
    },
    #[error("{}: invalid or unreadable OpenEXR file: {source}", path.display())]
    Exr {
        path: PathBuf,
        source: exr::error::Error,
    },
    #[error("{}: OpenEXR file has no {missing} channel in its first layer (channels: {found})", path.display())]
    MissingChannel {
        path: PathBuf,
        missing: String,
        found: String,
    },
    #[error("{}: cannot encode PNG: {source}", path.display())]
    Png {
        path: PathBuf,
        source: image::ImageError,
    },
    #[error("{}: metadata attribute `{name}`: {reason}", path.display())]
    Metadata {
        path: PathBuf,
        name: String,
        reason: String,
    },
    #[error("{}: {reason}", path.display())]
    Invalid { path: PathBuf, reason: String },
    #[error("{}: cannot write: {source}", path.display())]
    Write { path: PathBuf, source: WriteError },
}

impl FilmError {
    pub fn io(path: &Path, action: &'static str, source: std::io::Error) -> Self {
        FilmError::Io {
            path: path.to_path_buf(),
            action,
            source,
        }
    }

    pub fn invalid(path: &Path, reason: impl Into<String>) -> Self {
        FilmError::Invalid {
            path: path.to_path_buf(),
            reason: reason.into(),
        }
    }
}
