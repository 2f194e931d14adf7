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
    Film(#[from] crate::film::FilmError),
    /// Visibility backend construction.
    #[error(transparent)]
    Backend(#[from] crate::visibility::BackendError),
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
