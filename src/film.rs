//! Image buffers and image files: the [`Film`] a solver renders into, OpenEXR input and output
//! with string metadata, tone-mapped PNG output, atomic file replacement and the sRGB transfer
//! functions. Error metrics between two films live in [`metrics`].
//!
//! Colour is linear Rec. 709 / sRGB primaries with a D65 white point throughout; values are
//! radiance in whatever unit the scene uses (W/(sr·m²) for physically based scenes).
//!
//! Every writer here stages its output in [`crate::output::Outputs`], which replaces it
//! atomically at commit: a failed or
//! interrupted write never leaves a truncated image behind, and never destroys the file that
//! was there before.

pub mod flip;
pub mod metrics;
pub mod ssim;

use crate::output::{Kind, Outputs, WriteError};
use std::collections::HashSet;
use std::fs;
use std::path::Path;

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

    /// The film box-filtered down by `k` on both axes: each output pixel is the mean of a
    /// `k × k` block, summed in f64. `None` unless `k ≥ 1` divides both sides and the
    /// pixel count matches the size.
    pub fn box_downsample(&self, k: usize) -> Option<Film> {
        if k == 0 || self.width % k != 0 || self.height % k != 0 || self.check_shape().is_err() {
            return None;
        }
        let (w, h) = (self.width / k, self.height / k);
        let inv = 1.0 / (k * k) as f64;
        let pixels = (0..w * h)
            .map(|i| {
                let (x0, y0) = (i % w * k, i / w * k);
                let sum = (y0..y0 + k)
                    .flat_map(|y| &self.pixels[y * self.width + x0..y * self.width + x0 + k])
                    .fold(DVec3::ZERO, |s, p| s + p.as_dvec3());
                (sum * inv).as_vec3()
            })
            .collect();
        Some(Film {
            width: w,
            height: h,
            pixels,
        })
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

pub use crate::error::FilmError;

/// Checks a film's shape and values before it is written to `path`.
fn check_film(path: &Path, film: &Film) -> Result<(), FilmError> {
    check_film_shape(path, film)?;
    // The last guard: a NaN or infinite pixel is a defect upstream, never an image.
    let bad = film.count_nonfinite();
    if bad > 0 {
        return Err(FilmError::invalid(
            path,
            format!(
                "{bad} of {} pixels are NaN or infinite; refusing to write them",
                film.pixels.len()
            ),
        ));
    }
    Ok(())
}

/// Checks that a film has pixels and as many as its size says.
fn check_film_shape(path: &Path, film: &Film) -> Result<(), FilmError> {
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
/// Staged in `out` (see [`crate::output`]); a film holding NaN or Inf is refused.
pub fn stage_exr(
    out: &mut Outputs,
    path: &Path,
    film: &Film,
    metadata: &[(String, String)],
) -> Result<(), FilmError> {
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

    out.stage(path, |w| {
        image.write().to_buffered(w).map_err(WriteError::from)
    })
}

/// [`stage_exr`] as a run of its own: one output, committed at once.
pub fn write_exr(path: &Path, film: &Film, metadata: &[(String, String)]) -> Result<(), FilmError> {
    let mut out = Outputs::new();
    out.declare(path, Kind::Exr)?;
    stage_exr(&mut out, path, film, metadata)?;
    out.commit()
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
    // The film is allocated from the header before any pixel is read, so a tiny corrupt
    // file could demand gigabytes. No OpenEXR compression packs three channels of even
    // f16 samples (6 bytes a pixel) into less than 1/1032 of their size (deflate's limit),
    // so more than 1024 pixels per byte of file cannot be a real image.
    let file_len = fs::metadata(path).map_or(u64::MAX, |m| m.len());
    let plausible = |n: usize| n <= MAX_READ_PIXELS && (n as u64) <= file_len.saturating_mul(1024);
    if w.checked_mul(h).is_none_or(|n| !plausible(n)) {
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
/// ([`linear_to_srgb`]) and rounded to the nearest 8-bit code. Staged in `out`.
pub fn stage_png(
    out: &mut Outputs,
    path: &Path,
    film: &Film,
    exposure: f32,
) -> Result<(), FilmError> {
    check_film(path, film)?;
    stage_rgb8_png(
        out,
        path,
        film.width,
        film.height,
        tone_map_rgb8(film, exposure),
    )
}

/// The 8-bit sRGB bytes [`stage_png`] writes (3 per pixel, row-major): each channel times
/// `2^exposure`, clamped to [0, 1] (NaN becomes 0), sRGB-encoded and rounded.
pub fn tone_map_rgb8(film: &Film, exposure: f32) -> Vec<u8> {
    let scale = exposure.exp2();
    film.pixels
        .iter()
        .flat_map(|p| (*p * scale).to_array())
        .map(|v| quantize(linear_to_srgb(v)))
        .collect()
}

/// [`stage_png`] as a run of its own: one output, committed at once.
pub fn write_png(path: &Path, film: &Film, exposure: f32) -> Result<(), FilmError> {
    let mut out = Outputs::new();
    out.declare(path, Kind::Png)?;
    stage_png(&mut out, path, film, exposure)?;
    out.commit()
}

/// Stages `rgb` (3 bytes per pixel, row-major, top row first) as a PNG in `out`.
pub fn stage_rgb8_png(
    out: &mut Outputs,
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
    out.stage(path, |w| {
        img.write_to(w, image::ImageFormat::Png)
            .map_err(WriteError::from)
    })
}

/// Encoded value in [0, 1] → nearest 8-bit code.
fn quantize(v: f32) -> u8 {
    (v.clamp(0.0, 1.0) * 255.0).round() as u8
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
/// read. Staged in `out`.
pub fn stage_scalar_png(
    out: &mut Outputs,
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
    stage_rgb8_png(out, path, width, height, rgb)
}
