//! Every read of user input goes through here: the path must name a regular file (a FIFO
//! would block the read forever, `/dev/zero` never ends, a directory is not a file), and the
//! read is bounded by the length the file had when it was checked, so a file that grows
//! while it is read cannot make the reader allocate without end.

use crate::error::{Error, Result};
use std::fs::File;
use std::io::Read;
use std::path::Path;

/// Why an input path was refused.
#[derive(Debug)]
pub enum Refusal {
    /// A FIFO, device, directory or socket.
    NotRegular,
    /// The path cannot be inspected (missing, no permission, …).
    Io(std::io::Error),
}

impl std::fmt::Display for Refusal {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Refusal::NotRegular => f.write_str("not a regular file"),
            Refusal::Io(e) => write!(f, "cannot read: {e}"),
        }
    }
}

/// Checks that `path` names a regular file (following symbolic links) without opening it
/// (opening a FIFO blocks until a writer comes); returns its length in bytes.
pub fn regular_file(path: &Path) -> std::result::Result<u64, Refusal> {
    let meta = std::fs::metadata(path).map_err(Refusal::Io)?;
    if !meta.is_file() {
        return Err(Refusal::NotRegular);
    }
    Ok(meta.len())
}

/// [`regular_file`] as an input error naming `path`.
pub fn check(path: &Path) -> Result<u64> {
    regular_file(path).map_err(|r| Error::input(path, None, r.to_string()))
}

/// Opens a regular file for reading; returns it with its length.
pub fn open(path: &Path) -> Result<(File, u64)> {
    let len = check(path)?;
    let f = File::open(path).map_err(|e| Error::input(path, None, format!("cannot read: {e}")))?;
    Ok((f, len))
}

/// Reads a whole regular file, at most the length it had when checked.
pub fn read(path: &Path) -> Result<Vec<u8>> {
    let (f, len) = open(path)?;
    let mut bytes = Vec::with_capacity(usize::try_from(len).unwrap_or(0).min(1 << 30));
    f.take(len)
        .read_to_end(&mut bytes)
        .map_err(|e| Error::input(path, None, format!("cannot read: {e}")))?;
    Ok(bytes)
}

/// [`read`] as UTF-8 text.
pub fn read_to_string(path: &Path) -> Result<String> {
    String::from_utf8(read(path)?).map_err(|_| Error::input(path, None, "is not UTF-8 text"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn devices_and_directories_are_refused() {
        for p in ["/dev/zero", "/dev/null", "/"] {
            let p = Path::new(p);
            if p.exists() {
                assert!(matches!(regular_file(p), Err(Refusal::NotRegular)), "{p:?}");
                let e = read(p).expect_err("refused").to_string();
                assert!(e.ends_with(": not a regular file"), "{e}");
            }
        }
    }
}
