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
mod openexr;
pub mod region;
pub mod ssim;

pub use openexr::{
    exr_dimensions, read_exr, read_exr_info, read_exr_layers, read_exr_metadata, stage_exr,
    stage_exr_image, write_exr, write_exr_image, Channel, ExrImage, ExrInfo, Window,
    MAX_READ_PIXELS,
};

use crate::output::{Kind, Outputs, WriteError};
use std::path::Path;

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

pub use crate::util::error::FilmError;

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
