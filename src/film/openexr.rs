//! OpenEXR files: a [`Film`] as the R, G, B channels of a single-part scanline file with
//! string metadata, optionally placed inside a larger display window (one part of a picture,
//! [`Window`]) and with extra channels ([`Channel`], such as auxiliary layers `albedo.R`);
//! and reading the first part of a file back.
//!
//! Extra channels share the part with R, G, B and are named `layer.channel`, OpenEXR's
//! layer convention ("Technical Introduction to OpenEXR", *Layers*), rather than going into
//! parts of their own: a reader that knows only single-part files, or only R, G, B, still
//! reads the image, and every layer shares the data window.

use super::{check_film, Film, FilmError};
use crate::output::{Kind, Outputs, WriteError};
use std::collections::HashSet;
use std::fs;
use std::path::Path;

use exr::meta::attribute::{AttributeValue, Chromaticities, IntegerBounds, Text};
use exr::meta::header::standard_names;
use exr::prelude::traits::*;
use exr::prelude::{
    AnyChannel, AnyChannels, Blocks, Compression, Encoding, FlatSamples, Image, ImageAttributes,
    Layer, LayerAttributes, LineOrder, MetaData, SmallVec, Vec2,
};
use glam::Vec3;

/// Rec. 709 primaries and D65 white: the colour space of every [`Film`].
pub(super) const REC709: Chromaticities = Chromaticities {
    red: Vec2(0.64, 0.33),
    green: Vec2(0.30, 0.60),
    blue: Vec2(0.15, 0.06),
    white: Vec2(0.3127, 0.3290),
};

/// Where the pixels of a file lie in the picture they belong to: OpenEXR's *display
/// window* is the whole picture, `full.0 × full.1` pixels at the origin; the *data window*
/// holds the film's pixels, its top-left pixel at `origin` (x, y) of the picture.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Window {
    pub full: (usize, usize),
    pub origin: (usize, usize),
}

/// A channel besides R, G, B: its full name (`layer.channel`, e.g. `normal.X`) and one
/// value per pixel of the film it goes with, row-major, top row first.
#[derive(Clone, Debug, PartialEq)]
pub struct Channel {
    pub name: String,
    pub values: Vec<f32>,
}

/// The content of one OpenEXR file ([`stage_exr_image`]).
#[derive(Clone, Copy, Debug)]
pub struct ExrImage<'a> {
    /// The R, G, B channels.
    pub film: &'a Film,
    /// Where the film lies in a larger picture; `None`: it is the whole picture (display
    /// window = data window at the origin).
    pub window: Option<Window>,
    /// Further channels, each with one value per pixel of `film`.
    pub channels: &'a [Channel],
}

impl<'a> ExrImage<'a> {
    /// `film` alone, as the whole picture.
    pub fn whole(film: &'a Film) -> Self {
        ExrImage {
            film,
            window: None,
            channels: &[],
        }
    }
}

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
    stage_exr_image(out, path, &ExrImage::whole(film), metadata)
}

/// [`stage_exr`] for a film placed in a larger picture and with extra channels: the
/// display window is `window.full` at the origin and the data window the film's size at
/// `window.origin` (so OpenEXR tools place a part of an image where it belongs), and every
/// [`Channel`] is written as a 32-bit float channel of the same part.
///
/// Refused with [`FilmError::Invalid`]: a window the film does not fit in, a channel named
/// `R`, `G` or `B`, empty, over 255 bytes, holding NUL or given twice, a channel with the
/// wrong number of values or holding NaN (extra channels may hold ±∞, e.g. the depth of a
/// pixel that sees nothing).
pub fn stage_exr_image(
    out: &mut Outputs,
    path: &Path,
    image: &ExrImage<'_>,
    metadata: &[(String, String)],
) -> Result<(), FilmError> {
    let film = image.film;
    check_film(path, film)?;
    let (w, h) = (film.width, film.height);
    let window = image.window.unwrap_or(Window {
        full: (w, h),
        origin: (0, 0),
    });
    let fits = |origin: usize, size: usize, full: usize| {
        origin.checked_add(size).is_some_and(|end| end <= full) && i32::try_from(full).is_ok()
    };
    if !fits(window.origin.0, w, window.full.0) || !fits(window.origin.1, h, window.full.1) {
        return Err(FilmError::invalid(
            path,
            format!(
                "a {w}x{h} film at ({}, {}) does not fit in a {}x{} picture",
                window.origin.0, window.origin.1, window.full.0, window.full.1
            ),
        ));
    }
    check_channels(path, image.channels, w * h)?;

    let mut attributes = LayerAttributes {
        software_name: Some(text_from_utf8(concat!(
            "manylight ",
            env!("CARGO_PKG_VERSION")
        ))),
        // Both fit in i32: checked above.
        layer_position: Vec2(window.origin.0 as i32, window.origin.1 as i32),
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
    let mut display = ImageAttributes::new(IntegerBounds::from_dimensions(window.full));
    display.chromaticities = Some(REC709);
    let layer = Layer::new(
        (w, h),
        attributes,
        encoding,
        all_channels(film, image.channels),
    );
    let exr = Image::new(display, layer);
    out.stage(path, |w| {
        exr.write().to_buffered(w).map_err(WriteError::from)
    })
}

/// R, G, B of `film` and `extra`, sorted by name as OpenEXR requires.
fn all_channels(film: &Film, extra: &[Channel]) -> AnyChannels<FlatSamples> {
    let rgb = |name: &str, f: fn(&Vec3) -> f32| {
        AnyChannel::new(name, FlatSamples::F32(film.pixels.iter().map(f).collect()))
    };
    let mut list = vec![rgb("R", |p| p.x), rgb("G", |p| p.y), rgb("B", |p| p.z)];
    list.extend(
        extra
            .iter()
            .map(|c| AnyChannel::new(text_from_utf8(&c.name), FlatSamples::F32(c.values.clone()))),
    );
    AnyChannels::sort(SmallVec::from_vec(list))
}

/// Checks extra channels against the film's `pixels` (see [`stage_exr_image`]).
fn check_channels(path: &Path, channels: &[Channel], pixels: usize) -> Result<(), FilmError> {
    let mut seen = HashSet::new();
    for c in channels {
        let bad = |why: String| FilmError::invalid(path, format!("channel `{}`: {why}", c.name));
        if c.name.is_empty() || c.name.len() > 255 || c.name.contains('\0') {
            return Err(bad("name must be 1 to 255 bytes without NUL".into()));
        }
        if ["R", "G", "B"].contains(&c.name.as_str()) {
            return Err(bad("the name of an image channel".into()));
        }
        if !seen.insert(c.name.as_str()) {
            return Err(bad("given twice".into()));
        }
        if c.values.len() != pixels {
            return Err(bad(format!(
                "{} values for {pixels} pixels",
                c.values.len()
            )));
        }
        let nan = c.values.iter().filter(|v| v.is_nan()).count();
        if nan > 0 {
            return Err(bad(format!("{nan} values are NaN; refusing to write them")));
        }
    }
    Ok(())
}

/// [`stage_exr`] as a run of its own: one output, committed at once.
pub fn write_exr(path: &Path, film: &Film, metadata: &[(String, String)]) -> Result<(), FilmError> {
    write_exr_image(path, &ExrImage::whole(film), metadata)
}

/// [`stage_exr_image`] as a run of its own: one output, committed at once.
pub fn write_exr_image(
    path: &Path,
    image: &ExrImage<'_>,
    metadata: &[(String, String)],
) -> Result<(), FilmError> {
    let mut out = Outputs::new();
    out.declare(path, Kind::Exr)?;
    stage_exr_image(&mut out, path, image, metadata)?;
    out.commit()
}

/// `Text` holding the UTF-8 bytes of `s`. `Text::from(&str)` would panic on characters above
/// U+00FF (it stores one byte per char, Latin-1 style), so we pass the bytes through instead.
fn text_from_utf8(s: &str) -> Text {
    Text::from_slice_unchecked(s.as_bytes())
}

pub(super) fn text_to_string(text: &Text) -> String {
    String::from_utf8_lossy(text.bytes()).into_owned()
}

/// Largest image [`read_exr`] accepts (16384²), so a corrupt header cannot demand terabytes.
pub const MAX_READ_PIXELS: usize = 1 << 28;

/// The layout of an OpenEXR file's first part, from its header.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ExrInfo {
    /// Size of the display window (the whole picture).
    pub display: (usize, usize),
    /// Position of the data window's top-left pixel relative to the display window's
    /// (either may lie anywhere in a file from elsewhere).
    pub data_origin: (i64, i64),
    /// Size of the data window (the pixels stored; what [`read_exr`] returns).
    pub data_size: (usize, usize),
    /// The channel names, in the file's (alphabetical) order.
    pub channels: Vec<String>,
}

/// The first part's windows and channels, from the header only.
pub fn read_exr_info(path: &Path) -> Result<ExrInfo, FilmError> {
    let meta = read_meta(path)?;
    let header = first_header(path, &meta)?;
    let display = &header.shared_attributes.display_window;
    let origin = header.own_attributes.layer_position;
    Ok(ExrInfo {
        display: (display.size.width(), display.size.height()),
        data_origin: (
            i64::from(origin.x()) - i64::from(display.position.x()),
            i64::from(origin.y()) - i64::from(display.position.y()),
        ),
        data_size: (header.layer_size.width(), header.layer_size.height()),
        channels: header
            .channels
            .list
            .iter()
            .map(|c| text_to_string(&c.name))
            .collect(),
    })
}

fn first_header<'m>(
    path: &Path,
    meta: &'m MetaData,
) -> Result<&'m exr::meta::header::Header, FilmError> {
    meta.headers
        .first()
        .ok_or_else(|| FilmError::invalid(path, "no header"))
}

/// Checks the first header before pixels are read: not deep, R, G and B present, and a
/// size the file can plausibly hold for `channels` of its channels (3 for R, G, B only,
/// `None` for all of them).
fn check_first_header(path: &Path, channels: Option<usize>) -> Result<(), FilmError> {
    // Check the first header ourselves: the crate's own message for a missing channel does not
    // say which one, and it would silently pick a later layer.
    let meta = read_meta(path)?;
    let header = first_header(path, &meta)?;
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
    // so more than 1024 pixels per byte of file cannot be a real image; likewise for more
    // channels, per three channels.
    let file_len = fs::metadata(path).map_or(u64::MAX, |m| m.len());
    let read = channels.unwrap_or(names.len()).max(3) as u64;
    let plausible = |n: usize| {
        n <= MAX_READ_PIXELS && (n as u64).saturating_mul(read) <= file_len.saturating_mul(3 * 1024)
    };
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
    Ok(())
}

/// Reads the first layer of an OpenEXR file into a [`Film`]. Channels `R`, `G` and `B` are
/// required (f16, f32 or u32 samples, converted to f32); other channels, such as `A`, are
/// ignored. Pixel (0, 0) is the top-left corner of the layer's data window; the display
/// window is not applied (see [`read_exr_info`]). Deep, tiled, mip-mapped (largest level)
/// and multi-part files are accepted as long as the first part has R, G, B.
pub fn read_exr(path: &Path) -> Result<Film, FilmError> {
    check_first_header(path, Some(3))?;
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
        .map_err(|source| exr_error(path, source))?;
    Ok(image.layer_data.channel_data.pixels)
}

/// [`read_exr`] with every other channel of the first layer too, converted to f32, in the
/// file's (alphabetical) order.
pub fn read_exr_layers(path: &Path) -> Result<(Film, Vec<Channel>), FilmError> {
    check_first_header(path, None)?;
    let image = exr::prelude::read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .from_file(path)
        .map_err(|source| exr_error(path, source))?;
    let layer = image.layer_data;
    let (w, h) = (layer.size.width(), layer.size.height());
    let mut rgb: [Vec<f32>; 3] = Default::default();
    let mut extra = Vec::new();
    for c in layer.channel_data.list {
        let name = text_to_string(&c.name);
        let values: Vec<f32> = c.sample_data.values_as_f32().collect();
        match name.as_str() {
            "R" => rgb[0] = values,
            "G" => rgb[1] = values,
            "B" => rgb[2] = values,
            _ => extra.push(Channel { name, values }),
        }
    }
    let [r, g, b] = rgb;
    let pixels = (0..r.len().min(g.len()).min(b.len()))
        .map(|i| Vec3::new(r[i], g[i], b[i]))
        .collect();
    let film = Film::from_pixels(w, h, pixels)
        .ok_or_else(|| FilmError::invalid(path, "channel sizes do not match the image"))?;
    if let Some(c) = extra.iter().find(|c| c.values.len() != w * h) {
        return Err(FilmError::invalid(
            path,
            format!("channel `{}` does not match the image size", c.name),
        ));
    }
    Ok((film, extra))
}

fn exr_error(path: &Path, source: exr::error::Error) -> FilmError {
    FilmError::Exr {
        path: path.to_path_buf(),
        source,
    }
}

/// Width and height of the first layer of an OpenEXR file (its data window), from its
/// header only (so a caller can check memory before [`read_exr`] allocates the pixels).
pub fn exr_dimensions(path: &Path) -> Result<(usize, usize), FilmError> {
    let meta = read_meta(path)?;
    let header = first_header(path, &meta)?;
    Ok((header.layer_size.width(), header.layer_size.height()))
}

/// Reads only the headers; a missing file is an I/O error, anything else an EXR error.
fn read_meta(path: &Path) -> Result<MetaData, FilmError> {
    // Open the file ourselves so "not found" arrives as an io::Error with its kind intact.
    crate::util::input::regular_file(path).map_err(|r| match r {
        crate::util::input::Refusal::Io(e) => FilmError::io(path, "open", e),
        not_regular => FilmError::invalid(path, not_regular.to_string()),
    })?;
    let file = fs::File::open(path).map_err(|e| FilmError::io(path, "open", e))?;
    MetaData::read_from_unbuffered(file, false).map_err(|source| exr_error(path, source))
}

/// The custom `string` attributes of the first header, as written by [`write_exr`], sorted by
/// name (the header does not keep the order they were given in). Standard attributes such as
/// `software` and non-string custom attributes are not included. Bytes that are not UTF-8 are
/// replaced with U+FFFD.
pub fn read_exr_metadata(path: &Path) -> Result<Vec<(String, String)>, FilmError> {
    let meta = read_meta(path)?;
    let header = first_header(path, &meta)?;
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
