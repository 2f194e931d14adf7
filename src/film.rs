//! Image buffers and image files: the [`Film`] a solver renders into, OpenEXR input and output
//! with string metadata, tone-mapped PNG output, atomic file replacement and the sRGB transfer
//! functions. Error metrics between two films live in [`metrics`].
//!
//! Colour is linear Rec. 709 / sRGB primaries with a D65 white point throughout; values are
//! radiance in whatever unit the scene uses (W/(sr·m²) for physically based scenes).
//!
//! Every writer here replaces its output atomically (see [`write_atomic`]): a failed or
//! interrupted write never leaves a truncated image behind, and never destroys the file that
//! was there before.

pub mod metrics;
pub mod ssim;

use std::collections::HashSet;
use std::fs;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use exr::meta::attribute::{AttributeValue, Chromaticities, Text};
use exr::meta::header::standard_names;
use exr::prelude::traits::*;
use exr::prelude::{
    Blocks, Compression, Encoding, Image, Layer, LayerAttributes, LineOrder, MetaData,
    SpecificChannels, Vec2,
};
use glam::{DVec3, Vec3};

/// Linear RGB image, row-major, top row first: pixel (x, y) is `pixels[y * width + x]`.
///
/// The fields are public so solvers can fill rows in parallel; every function that consumes a
/// film checks `pixels.len() == width * height` and reports a mismatch as an error.
#[derive(Debug, Clone, PartialEq)]
pub struct Film {
    pub width: usize,
    pub height: usize,
    pub pixels: Vec<Vec3>,
}

impl Film {
    /// A black film of `width × height` pixels.
    pub fn new(width: usize, height: usize) -> Self {
        Film {
            width,
            height,
            pixels: vec![Vec3::ZERO; width * height],
        }
    }

    /// Wraps row-major pixels (top row first); `None` if `pixels.len() != width * height`.
    pub fn from_pixels(width: usize, height: usize, pixels: Vec<Vec3>) -> Option<Self> {
        (width.checked_mul(height) == Some(pixels.len())).then_some(Film {
            width,
            height,
            pixels,
        })
    }

    /// Pixel (x, y); panics when out of bounds, like slice indexing.
    pub fn get(&self, x: usize, y: usize) -> Vec3 {
        assert!(
            x < self.width && y < self.height,
            "pixel ({x}, {y}) outside film"
        );
        self.pixels[y * self.width + x]
    }

    /// Sets pixel (x, y); panics when out of bounds, like slice indexing.
    pub fn set(&mut self, x: usize, y: usize, value: Vec3) {
        assert!(
            x < self.width && y < self.height,
            "pixel ({x}, {y}) outside film"
        );
        self.pixels[y * self.width + x] = value;
    }

    /// Mean pixel value, accumulated in f64 so large films do not lose precision. Zero for an
    /// empty film; a NaN or infinite pixel makes the result non-finite (on purpose: it shows).
    pub fn mean(&self) -> DVec3 {
        if self.pixels.is_empty() {
            return DVec3::ZERO;
        }
        let sum = self
            .pixels
            .iter()
            .fold(DVec3::ZERO, |acc, p| acc + p.as_dvec3());
        sum / self.pixels.len() as f64
    }

    /// Number of pixels with at least one NaN or infinite channel.
    pub fn count_nonfinite(&self) -> usize {
        self.pixels.iter().filter(|p| !p.is_finite()).count()
    }

    /// `Ok` if `pixels.len() == width * height`, else a description of the mismatch.
    pub fn check_shape(&self) -> Result<(), String> {
        match self.width.checked_mul(self.height) {
            Some(n) if n == self.pixels.len() => Ok(()),
            _ => Err(format!(
                "film of {}×{} pixels holds {} pixel values",
                self.width,
                self.height,
                self.pixels.len()
            )),
        }
    }
}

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

/// Checks a film's shape before it is written to `path`.
fn check_film(path: &Path, film: &Film) -> Result<(), FilmError> {
    film.check_shape()
        .map_err(|reason| FilmError::invalid(path, reason))?;
    if film.width == 0 || film.height == 0 {
        return Err(FilmError::invalid(
            path,
            "cannot write an image with no pixels",
        ));
    }
    Ok(())
}

/// Rec. 709 primaries and D65 white: the colour space of every [`Film`].
const REC709: Chromaticities = Chromaticities {
    red: Vec2(0.64, 0.33),
    green: Vec2(0.30, 0.60),
    blue: Vec2(0.15, 0.06),
    white: Vec2(0.3127, 0.3290),
};

/// Writes `film` as a single-part scanline OpenEXR file: channels R, G, B as 32-bit floats,
/// ZIP compression (16 scanlines per block, lossless, readable by every OpenEXR tool), display
/// window = data window at the origin, Rec. 709 `chromaticities`, `software` = manylight and
/// its version. Each `(name, value)` of `metadata` becomes a `string` header attribute
/// (value stored as UTF-8 bytes).
///
/// Names must be 1–255 bytes without NUL, unique, and not a standard OpenEXR attribute name
/// (`owner`, `comments`, `compression`, …): those are rejected with [`FilmError::Metadata`]
/// instead of writing a header that standard readers would misparse. Names over 31 bytes set
/// the file's "long names" flag, which OpenEXR 1.x readers refuse; prefer short names.
///
/// The file is replaced atomically ([`write_atomic`]).
pub fn write_exr(path: &Path, film: &Film, metadata: &[(String, String)]) -> Result<(), FilmError> {
    check_film(path, film)?;

    let mut attributes = LayerAttributes {
        software_name: Some(text_from_utf8(concat!(
            "manylight ",
            env!("CARGO_PKG_VERSION")
        ))),
        ..LayerAttributes::default()
    };
    let mut seen = HashSet::new();
    for (name, value) in metadata {
        let bad = |reason: &str| FilmError::Metadata {
            path: path.to_path_buf(),
            name: name.clone(),
            reason: reason.to_string(),
        };
        if name.is_empty() || name.len() > 255 || name.contains('\0') {
            return Err(bad("name must be 1 to 255 bytes without NUL"));
        }
        if standard_names::ALL.contains(&name.as_bytes()) {
            return Err(bad("name is a standard OpenEXR attribute"));
        }
        if !seen.insert(name.as_str()) {
            return Err(bad("name given twice"));
        }
        attributes.other.insert(
            text_from_utf8(name),
            AttributeValue::Text(text_from_utf8(value)),
        );
    }

    let encoding = Encoding {
        compression: Compression::ZIP16,
        blocks: Blocks::ScanLines,
        line_order: LineOrder::Increasing,
    };
    let width = film.width;
    let pixels = SpecificChannels::rgb(|pos: Vec2<usize>| {
        let p = film.pixels[pos.y() * width + pos.x()];
        (p.x, p.y, p.z)
    });
    let layer = Layer::new((film.width, film.height), attributes, encoding, pixels);
    let mut image = Image::from_layer(layer);
    image.attributes.chromaticities = Some(REC709);

    write_atomic(path, |tmp| {
        image.write().to_file(tmp).map_err(|source| FilmError::Exr {
            path: path.to_path_buf(),
            source,
        })
    })
}

/// `Text` holding the UTF-8 bytes of `s`. `Text::from(&str)` would panic on characters above
/// U+00FF (it stores one byte per char, Latin-1 style), so we pass the bytes through instead.
fn text_from_utf8(s: &str) -> Text {
    Text::from_slice_unchecked(s.as_bytes())
}

fn text_to_string(text: &Text) -> String {
    String::from_utf8_lossy(text.bytes()).into_owned()
}

/// Largest image [`read_exr`] accepts (16384²), so a corrupt header cannot demand terabytes.
pub const MAX_READ_PIXELS: usize = 1 << 28;

/// Reads the first layer of an OpenEXR file into a [`Film`]. Channels `R`, `G` and `B` are
/// required (f16, f32 or u32 samples, converted to f32); other channels, such as `A`, are
/// ignored. Pixel (0, 0) is the top-left corner of the layer's data window; the display
/// window is not applied. Deep, tiled, mip-mapped (largest level) and multi-part files are
/// accepted as long as the first part has R, G, B.
pub fn read_exr(path: &Path) -> Result<Film, FilmError> {
    let exr_err = |source| FilmError::Exr {
        path: path.to_path_buf(),
        source,
    };

    // Check the first header ourselves: the crate's own message for a missing channel does not
    // say which one, and it would silently pick a later layer.
    let meta = read_meta(path)?;
    let header = meta
        .headers
        .first()
        .ok_or_else(|| FilmError::invalid(path, "no header"))?;
    if header.deep {
        return Err(FilmError::invalid(path, "deep images are not supported"));
    }
    let names: Vec<String> = header
        .channels
        .list
        .iter()
        .map(|c| text_to_string(&c.name))
        .collect();
    let (w, h) = (header.layer_size.width(), header.layer_size.height());
    if w.checked_mul(h).is_none_or(|n| n > MAX_READ_PIXELS) {
        return Err(FilmError::invalid(
            path,
            format!("{w}×{h} pixels is implausibly large"),
        ));
    }
    for required in ["R", "G", "B"] {
        if !names.iter().any(|n| n == required) {
            return Err(FilmError::MissingChannel {
                path: path.to_path_buf(),
                missing: required.to_string(),
                found: names.join(", "),
            });
        }
    }

    let image = exr::prelude::read()
        .no_deep_data()
        .largest_resolution_level()
        .specific_channels()
        .required("R")
        .required("G")
        .required("B")
        .collect_pixels(
            |size: Vec2<usize>, _| Film::new(size.width(), size.height()),
            |film: &mut Film, pos: Vec2<usize>, (r, g, b): (f32, f32, f32)| {
                let width = film.width;
                film.pixels[pos.y() * width + pos.x()] = Vec3::new(r, g, b);
            },
        )
        .first_valid_layer()
        .all_attributes()
        .from_file(path)
        .map_err(exr_err)?;
    Ok(image.layer_data.channel_data.pixels)
}

/// Width and height of the first layer of an OpenEXR file, from its header only (so a
/// caller can check memory before [`read_exr`] allocates the pixels).
pub fn exr_dimensions(path: &Path) -> Result<(usize, usize), FilmError> {
    let meta = read_meta(path)?;
    let header = meta
        .headers
        .first()
        .ok_or_else(|| FilmError::invalid(path, "no header"))?;
    Ok((header.layer_size.width(), header.layer_size.height()))
}

/// Reads only the headers; a missing file is an I/O error, anything else an EXR error.
fn read_meta(path: &Path) -> Result<MetaData, FilmError> {
    // Open the file ourselves so "not found" arrives as an io::Error with its kind intact.
    crate::input::regular_file(path).map_err(|r| match r {
        crate::input::Refusal::Io(e) => FilmError::io(path, "open", e),
        not_regular => FilmError::invalid(path, not_regular.to_string()),
    })?;
    let file = fs::File::open(path).map_err(|e| FilmError::io(path, "open", e))?;
    MetaData::read_from_unbuffered(file, false).map_err(|source| FilmError::Exr {
        path: path.to_path_buf(),
        source,
    })
}

/// The custom `string` attributes of the first header, as written by [`write_exr`], sorted by
/// name (the header does not keep the order they were given in). Standard attributes such as
/// `software` and non-string custom attributes are not included. Bytes that are not UTF-8 are
/// replaced with U+FFFD.
pub fn read_exr_metadata(path: &Path) -> Result<Vec<(String, String)>, FilmError> {
    let meta = read_meta(path)?;
    let header = meta
        .headers
        .first()
        .ok_or_else(|| FilmError::invalid(path, "no header"))?;
    let mut out: Vec<(String, String)> = header
        .own_attributes
        .other
        .iter()
        .chain(header.shared_attributes.other.iter())
        .filter_map(|(name, value)| match value {
            AttributeValue::Text(text) => Some((text_to_string(name), text_to_string(text))),
            _ => None,
        })
        .collect();
    out.sort();
    Ok(out)
}

/// Writes `film` as an 8-bit sRGB PNG (RGB, no alpha): each channel is multiplied by
/// `2^exposure`, clamped to [0, 1] (NaN becomes 0), encoded with the sRGB OETF
/// ([`linear_to_srgb`]) and rounded to the nearest 8-bit code. Replaced atomically.
pub fn write_png(path: &Path, film: &Film, exposure: f32) -> Result<(), FilmError> {
    check_film(path, film)?;
    let scale = exposure.exp2();
    let bytes = film
        .pixels
        .iter()
        .flat_map(|p| (*p * scale).to_array())
        .map(|v| quantize(linear_to_srgb(v)))
        .collect();
    write_rgb8_png(path, film.width, film.height, bytes)
}

/// Writes `rgb` (3 bytes per pixel, row-major, top row first) as a PNG, atomically.
pub fn write_rgb8_png(
    path: &Path,
    width: usize,
    height: usize,
    rgb: Vec<u8>,
) -> Result<(), FilmError> {
    let too_big = || FilmError::invalid(path, format!("{width}×{height} is too large for PNG"));
    let w = u32::try_from(width).map_err(|_| too_big())?;
    let h = u32::try_from(height).map_err(|_| too_big())?;
    let img = image::RgbImage::from_raw(w, h, rgb)
        .ok_or_else(|| FilmError::invalid(path, "pixel buffer does not match image size"))?;
    write_atomic(path, |tmp| {
        // The format is explicit: the temporary file's name has no `.png` extension to guess from.
        img.save_with_format(tmp, image::ImageFormat::Png)
            .map_err(|source| FilmError::Png {
                path: path.to_path_buf(),
                source,
            })
    })
}

/// Encoded value in [0, 1] → nearest 8-bit code.
fn quantize(v: f32) -> u8 {
    (v.clamp(0.0, 1.0) * 255.0).round() as u8
}

/// Distinguishes temporary files of concurrent writes from one process.
static TEMP_COUNTER: AtomicU64 = AtomicU64::new(0);

/// Removes the temporary file unless disarmed; covers early returns and panics alike.
struct TempGuard<'a> {
    path: &'a Path,
    armed: bool,
}

impl Drop for TempGuard<'_> {
    fn drop(&mut self) {
        if self.armed {
            // Best effort: the writer may have failed before creating the file.
            let _ = fs::remove_file(self.path);
        }
    }
}

/// Replaces `path` atomically: calls `write` with a temporary path in the same directory
/// (`.NAME.tmp-PID-N`), flushes that file to disk and renames it onto `path`. If `write`
/// fails (or panics), or the rename fails, the temporary file is removed and whatever was at
/// `path` before is untouched, so no reader ever sees a partial file. The rename is atomic on
/// POSIX file systems; on Windows it replaces an existing file too.
/// Checks, before any long work, that `path` can be written later: its directory exists
/// (created when missing, as [`write_atomic`] would) and accepts a new file, and `path`
/// is not a directory. Leaves nothing behind.
pub fn check_writable(path: &Path) -> Result<(), FilmError> {
    if path.is_dir() {
        return Err(FilmError::invalid(path, "output path is a directory"));
    }
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    if dir.exists() && !dir.is_dir() {
        return Err(FilmError::invalid(
            dir,
            "output directory is not a directory",
        ));
    }
    if !dir.is_dir() {
        fs::create_dir_all(dir).map_err(|e| FilmError::io(dir, "create output directory", e))?;
    }
    let probe = dir.join(format!(".manylight-probe-{}", std::process::id()));
    fs::File::create(&probe).map_err(|e| FilmError::io(dir, "write in output directory", e))?;
    let _ = fs::remove_file(&probe);
    Ok(())
}

pub fn write_atomic(
    path: &Path,
    write: impl FnOnce(&Path) -> Result<(), FilmError>,
) -> Result<(), FilmError> {
    let name = path
        .file_name()
        .ok_or_else(|| FilmError::invalid(path, "output path has no file name"))?;
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    // Create a missing output directory (as `--out out/x.exr` on a fresh checkout needs).
    if !dir.is_dir() {
        fs::create_dir_all(dir).map_err(|e| FilmError::io(dir, "create output directory", e))?;
    }
    let n = TEMP_COUNTER.fetch_add(1, Ordering::Relaxed);
    let mut temp_name = std::ffi::OsString::from(".");
    temp_name.push(name);
    temp_name.push(format!(".tmp-{}-{n}", std::process::id()));
    let tmp = dir.join(temp_name);

    let mut guard = TempGuard {
        path: &tmp,
        armed: true,
    };
    write(&tmp)?;
    // Flush to disk before the rename, so a crash cannot leave a renamed but empty file.
    fs::File::open(&tmp)
        .and_then(|f| f.sync_all())
        .map_err(|e| FilmError::io(&tmp, "flush temporary file", e))?;
    fs::rename(&tmp, path).map_err(|e| FilmError::io(path, "rename temporary file onto", e))?;
    guard.armed = false;
    Ok(())
}

/// sRGB-encoded 8-bit value → linear value in [0, 1] (the IEC 61966-2-1 EOTF, exact inverse of
/// [`linear_to_srgb`] up to rounding). For reading 8-bit textures.
pub fn srgb_to_linear(v: u8) -> f32 {
    // A table: textures decode millions of texels.
    static LUT: std::sync::OnceLock<[f32; 256]> = std::sync::OnceLock::new();
    LUT.get_or_init(|| std::array::from_fn(|i| srgb_to_linear_exact(i as u8)))[usize::from(v)]
}

fn srgb_to_linear_exact(v: u8) -> f32 {
    // In f64, so that 255 maps to exactly 1.0 (f32 `powf` gives 0.99999994).
    let c = f64::from(v) / 255.0;
    let linear = if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    };
    linear as f32
}

/// Linear value → sRGB-encoded value in [0, 1] (the IEC 61966-2-1 OETF). Input is clamped to
/// [0, 1] first; NaN maps to 0.
pub fn linear_to_srgb(v: f32) -> f32 {
    // In f64, so that 1.0 encodes to exactly 1.0.
    let c = if v.is_nan() {
        0.0
    } else {
        f64::from(v.clamp(0.0, 1.0))
    };
    let encoded = if c <= 0.003_130_8 {
        c * 12.92
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    };
    encoded as f32
}

#[cfg(test)]
mod tests;

/// Writes a false-colour PNG of a per-pixel scalar (e.g. Lightcuts' cut size): `v / max`
/// through the same black → blue → green → yellow → red map as error images, on a
/// logarithmic scale from 1 to `max` (`log(1+v)/log(1+max)`), so small and large cuts both
/// read. Replaced atomically.
pub fn write_scalar_png(
    path: &Path,
    width: usize,
    height: usize,
    values: &[f32],
    max: f32,
) -> Result<(), FilmError> {
    if values.len() != width * height {
        return Err(FilmError::invalid(path, "scalar image size mismatch"));
    }
    let denom = f64::from(max.max(1.0)).ln_1p();
    let rgb = values
        .iter()
        .flat_map(|&v| metrics::error_colour(f64::from(v.max(0.0)).ln_1p() / denom))
        .collect();
    write_rgb8_png(path, width, height, rgb)
}
