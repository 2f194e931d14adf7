//! `manylight diff IMAGE REFERENCE`: the error metrics of one EXR against another
//! ([`crate::film::metrics`]; a reference `k ≥ 2` times the image's size is box-filtered
//! down) as text or JSON, optionally with the false-colour error picture and a side-by-side
//! PNG written as one commit; `--exact` asks for bit identity instead. NaN or infinite
//! pixels, sizes that do not match and bad flag values are refused before any output.

use super::check_images;
use crate::film::{self, metrics};
use crate::output::{Kind, Outputs};
use crate::util::error::{Error, Result};
use std::path::Path;

/// `diff --exact`: bit identity of the pixel data.
pub fn run_exact(image: &Path, reference: &Path) -> Result<()> {
    check_images(image, reference, 0)?;
    let (a, b) = (film::read_exr(image)?, film::read_exr(reference)?);
    if (a.width, a.height) != (b.width, b.height) {
        return Err(Error::input(
            image,
            None,
            format!(
                "is {}x{}, {} is {}x{}",
                a.width,
                a.height,
                reference.display(),
                b.width,
                b.height
            ),
        ));
    }
    let bits = |v: glam::Vec3| v.to_array().map(f32::to_bits);
    let differ: Vec<usize> = (0..a.pixels.len())
        .filter(|&i| bits(a.pixels[i]) != bits(b.pixels[i]))
        .collect();
    if let Some(&i) = differ.first() {
        return Err(Error::Differ(format!(
            "{}: pixel data differ from {} in {} of {} pixels (first at x {} y {})",
            image.display(),
            reference.display(),
            differ.len(),
            a.pixels.len(),
            i % a.width,
            i / a.width
        )));
    }
    outln!(
        "identical: {} pixels, bit for bit ({} and {})",
        a.pixels.len(),
        image.display(),
        reference.display()
    );
    Ok(())
}

/// The arguments of `diff` without `--exact`.
pub struct Options<'a> {
    pub image: &'a Path,
    /// The image's size, or `k ≥ 2` times it on both axes (box-filtered down).
    pub reference: &'a Path,
    pub json: bool,
    pub error_image: Option<&'a Path>,
    pub error_scale: f32,
    pub side_by_side: Option<&'a Path>,
    /// Stops, for the tone-mapped panels of `side_by_side`.
    pub exposure: f32,
}

pub fn run(o: &Options<'_>) -> Result<()> {
    let (a, b, scale) = (o.image, o.reference, o.error_scale);
    let mut files = Outputs::new();
    files.inputs([a, b])?;
    for (p, role) in [
        (o.error_image, "--error-image"),
        (o.side_by_side, "--side-by-side"),
    ] {
        if let Some(p) = p {
            files.declare_as(p, Kind::Png, role)?;
        }
    }
    if !(scale.is_finite() && scale > 0.0) {
        return Err(Error::Usage(format!(
            "--error-scale must be finite and > 0, got {scale}"
        )));
    }
    if !o.exposure.is_finite() {
        return Err(Error::Usage(format!(
            "--exposure must be finite, got {}",
            o.exposure
        )));
    }
    // Relative errors, their sorted copy for percentiles, the SSIM luminance planes and
    // ꟻLIP's working images (one evaluation per thread); the box-filtered reference; the
    // side-by-side picture's errors, panels and rows.
    let flip_bytes = if film::flip::AVAILABLE {
        film::flip::WORKING_BYTES_PER_PIXEL * rayon::current_num_threads() as u64
    } else {
        0
    };
    let side_bytes = if o.side_by_side.is_some() { 8 + 18 } else { 0 };
    check_images(a, b, 32 + 12 + side_bytes + flip_bytes)?;
    let fa = film::read_exr(a)?;
    let fb = film::read_exr(b)?;
    for (path, f) in [(a, &fa), (b, &fb)] {
        let bad = f.count_nonfinite();
        if bad > 0 {
            return Err(Error::input(
                path,
                None,
                format!("{bad} pixels are NaN or infinite; refusing to compare"),
            ));
        }
    }
    let full = (fb.width, fb.height);
    let (m, fb) = metrics::diff_downsampling(&fa, fb)
        .map_err(|e| Error::Usage(format!("{} vs {}: {e}", a.display(), b.display())))?;
    if let Some(k) = m.reference_downsampled {
        log::info!(
            "note: reference {} {}x{} box-filtered {k}x{k} to {}x{}",
            b.display(),
            full.0,
            full.1,
            fb.width,
            fb.height
        );
    }
    if let Some(p) = o.error_image {
        metrics::stage_error_png(&mut files, p, &fa, &fb, scale)?;
    }
    if let Some(p) = o.side_by_side {
        metrics::stage_side_by_side_png(&mut files, p, &fa, &fb, o.exposure, scale)?;
    }
    files.commit()?;
    if o.json {
        outln!("{}", serde_json::to_string_pretty(&m).unwrap_or_default());
    } else {
        out!("{}", m.to_text());
    }
    Ok(())
}
