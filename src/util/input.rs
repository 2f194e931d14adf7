//! Every read of user input goes through here: the path must name a regular file (a FIFO
//! would block the read forever, `/dev/zero` never ends, a directory is not a file), and the
//! read is bounded by the length the file had when it was checked, so a file that grows
//! while it is read cannot make the reader allocate without end.

use crate::util::error::{Error, Result};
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

/// Decodes an image file (PNG, JPEG or Radiance HDR, told by content, else by extension)
/// once `reserve(width, height, bytes per decoded pixel)` has accepted what decoding will
/// allocate: the dimensions come from the header, so a small file declaring a huge image
/// is refused before its pixels exist. `what` names the file's role in errors.
pub fn decode_image(
    path: &Path,
    what: &str,
    reserve: impl FnOnce(u64, u64, u64) -> Result<()>,
) -> Result<image::DynamicImage> {
    use image::ImageDecoder;
    let (f, _) = open(path)?;
    let bad =
        |e: &dyn std::fmt::Display| Error::input(path, None, format!("cannot read {what}: {e}"));
    let mut reader = image::ImageReader::new(std::io::BufReader::new(f));
    if let Ok(format) = image::ImageFormat::from_path(path) {
        reader.set_format(format);
    }
    let mut reader = reader.with_guessed_format().map_err(|e| bad(&e))?;
    // The memory check below replaces the crate's fixed allocation cap (512 MiB), which
    // would refuse large textures on machines that have room for them.
    reader.no_limits();
    let decoder = reader.into_decoder().map_err(|e| bad(&e))?;
    let (w, h) = decoder.dimensions();
    reserve(
        u64::from(w),
        u64::from(h),
        decoder.color_type().bytes_per_pixel().into(),
    )?;
    image::DynamicImage::from_decoder(decoder).map_err(|e| bad(&e))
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
