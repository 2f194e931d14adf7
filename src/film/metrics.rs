//! Error metrics between a rendered film and a reference, for `manylight diff` and the
//! regression tests, plus a false-colour picture of the per-pixel error.
//!
//! # Definitions
//!
//! With `a` the test image, `b` the reference, `s(p) = |p.r| + |p.g| + |p.b|` and `N` pixels:
//!
//! - **guard** `g = max(0.01 · mean_p s(b_p), 1e-12)`, the mean taken over pixels finite in
//!   both images. **A black reference** (`mean_p s(b_p) = 0`) takes the guard from the image
//!   instead, `g = max(0.01 · mean_p s(a_p), 1e-12)`: a black image then scores 0 everywhere,
//!   and a lit one scores each pixel's brightness in units of 1% of its own mean (a mean of
//!   100 for any lit image), where the true relative error would be infinite.
//! - **per-pixel relative error** `e_p = Σ_c |a_c − b_c| / max(s(b_p), g)`: a pixel black in
//!   both images scores 0, and near-black reference pixels are compared against 1% of the mean
//!   brightness instead of their own tiny value, so they cannot dominate the statistics.
//! - `mean_rel_error = mean_p e_p`; `max_rel_error = max_p e_p`;
//!   `p99_rel_error` = nearest-rank 99th percentile (the `⌈0.99 N⌉`-th smallest `e_p`);
//!   `frac_above_2pct` = fraction of pixels with `e_p > 0.02`.
//! - `rel_mse = mean_p e_p²`: the relative mean squared error, with the same per-pixel
//!   relative error and guard (so `sqrt(rel_mse) ≥ mean_rel_error`, equal only for uniform
//!   error); it weighs outliers more than the mean.
//! - `rmse = sqrt(mean over pixels and channels of (a_c − b_c)²)`;
//!   `rel_rmse = sqrt(mean_p ‖a_p − b_p‖²) / max(sqrt(mean_p ‖b_p‖²), 1e-12)`.
//! - `ssim`: mean structural similarity of the tone-mapped luminance, 1 for identical
//!   images (perceptual; definition and tone mapping in [`super::ssim`]).
//! - `flip`: mean LDR-ꟻLIP (Andersson et al., HPG 2020) of the images as `out.png` shows
//!   them (exposure 0, clamped, sRGB); `hdr_flip`: mean HDR-ꟻLIP (Andersson et al.,
//!   Eurographics 2021) of the linear images over the exposures the reference needs. Both in
//!   [0, 1], 0 for identical images; `None` (JSON `null`) in a build without the `flip`
//!   feature. Definitions and deviations in [`super::flip`].
//! - `mean_rgb_a`, `mean_rgb_b`: mean colour of each image over its own finite pixels;
//!   `mean_rgb_rel_diff = (mean_rgb_a − mean_rgb_b) / mean_rgb_b` per channel (0 for a
//!   channel whose reference mean is 0), a fraction (the text report prints percent). It
//!   shows a bias in overall brightness or colour that noise metrics average away.
//! - `block8_mean_rel_error`: the image is cut into blocks of 8×8 pixels (from the top-left
//!   corner; the partial blocks at the right and bottom edges count as blocks). With
//!   `t(p) = p.r + p.g + p.b` (signed), a block's error is
//!   `|Σ_block t(a_p) − Σ_block t(b_p)| / max(Σ_block t(b_p), 1e-12)` and the metric is the
//!   mean over blocks. Noise that averages out within a block scores about 0, so this
//!   separates bias at a coarse scale from per-pixel noise (and from the small shifts of
//!   detail that a different pixel filter causes). The guard only keeps a black reference
//!   block finite: a block black in the reference but lit in the image scores very high, on
//!   purpose. A block with a pixel non-finite in either image scores 1.
//!
//! **A larger reference.** [`diff_downsampling`] accepts a reference `k` times the image's
//! size on both axes (one integer `k ≥ 2`, e.g. a 1280×720 reference for a 320×180 render)
//! and box-filters it down first: each reference pixel compared is the mean of a `k × k`
//! block, summed in f64 ([`Film::box_downsample`]). `reference_downsampled` records `k`.
//!
//! **Non-finite values.** A pixel with a NaN or infinite channel in `a` or in `b` counts with
//! `e_p = 1` (100% error) in the per-pixel statistics, so a broken render cannot look good,
//! and is left out of `rmse`, `rel_rmse` and the guard. `nonfinite_a` and `nonfinite_b` count
//! such pixels in each image.
//!
//! All differences and sums are in f64, so values near the largest `f32` give finite
//! metrics: no metric is ever NaN or infinite.

use std::path::Path;

use glam::{DVec3, Vec3};

use super::{stage_rgb8_png, Film, FilmError};

/// Relative weight of the mean reference brightness in the denominator guard.
pub const GUARD_FRACTION: f64 = 1e-2;
/// Absolute floor of every denominator, so an all-black reference stays finite.
pub const ABSOLUTE_FLOOR: f64 = 1e-12;
/// Threshold of [`DiffMetrics::frac_above_2pct`].
pub const THRESHOLD: f64 = 0.02;

/// Error statistics of an image against a reference; see the [module docs](self).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct DiffMetrics {
    pub width: usize,
    pub height: usize,
    pub mean_rel_error: f64,
    /// Mean of the squared per-pixel relative errors.
    pub rel_mse: f64,
    pub rel_rmse: f64,
    pub rmse: f64,
    pub p99_rel_error: f64,
    pub max_rel_error: f64,
    /// Pixel `[x, y]` of the maximum per-pixel relative error.
    pub max_rel_error_at: [usize; 2],
    pub frac_above_2pct: f64,
    /// Mean SSIM of the tone-mapped luminance (1 = identical); see [`super::ssim`].
    pub ssim: f64,
    /// Mean LDR-ꟻLIP at exposure 0, in [0, 1] (0 = identical); see [`super::flip`].
    pub flip: Option<f64>,
    /// Mean HDR-ꟻLIP, in [0, 1] (0 = identical); see [`super::flip`].
    pub hdr_flip: Option<f64>,
    pub mean_rgb_a: [f64; 3],
    pub mean_rgb_b: [f64; 3],
    /// `(mean_rgb_a − mean_rgb_b) / mean_rgb_b` per channel, 0 where `mean_rgb_b` is 0.
    pub mean_rgb_rel_diff: [f64; 3],
    /// Mean over 8×8-pixel blocks of the relative error of the block's RGB sum.
    pub block8_mean_rel_error: f64,
    /// `k` when the reference was `k` times the image's size and was box-filtered `k × k`
    /// down to it ([`diff_downsampling`]); `None` when the sizes were equal.
    pub reference_downsampled: Option<u32>,
    /// The denominator guard `g` that was used.
    pub guard: f64,
    /// Pixels of the test image with a NaN or infinite channel.
    pub nonfinite_a: usize,
    /// Pixels of the reference with a NaN or infinite channel.
    pub nonfinite_b: usize,
}

/// Why two films cannot be compared.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DiffError {
    #[error("image is {a_width}×{a_height} but the reference is {b_width}×{b_height}")]
    SizeMismatch {
        a_width: usize,
        a_height: usize,
        b_width: usize,
        b_height: usize,
    },
    #[error(
        "the reference is {b_width}×{b_height} and the image {a_width}×{a_height}: a larger \
         reference must be k times the image's size on both axes, for one integer k ≥ 2 \
         ({}×{}, {}×{}, …)",
        .a_width.saturating_mul(2),
        .a_height.saturating_mul(2),
        .a_width.saturating_mul(3),
        .a_height.saturating_mul(3)
    )]
    NotAMultiple {
        a_width: usize,
        a_height: usize,
        b_width: usize,
        b_height: usize,
    },
    #[error("{which}: {reason}")]
    Malformed { which: &'static str, reason: String },
}

impl DiffMetrics {
    /// A readable report, one `name: value` per line.
    pub fn to_text(&self) -> String {
        let rgb = |m: [f64; 3]| format!("{:.6e} {:.6e} {:.6e}", m[0], m[1], m[2]);
        let percent = |m: [f64; 3]| m.map(|v| format!("{:+.4}%", 100.0 * v)).join(" ");
        [
            format!("size: {}x{}", self.width, self.height),
            format!("mean_rel_error: {:.6}", self.mean_rel_error),
            format!("rel_mse: {:.6e}", self.rel_mse),
            format!("rel_rmse: {:.6}", self.rel_rmse),
            format!("rmse: {:.6e}", self.rmse),
            format!("p99_rel_error: {:.6}", self.p99_rel_error),
            format!(
                "max_rel_error: {:.6} at pixel {:?}",
                self.max_rel_error, self.max_rel_error_at
            ),
            format!("frac_above_2pct: {:.6}", self.frac_above_2pct),
            format!("ssim: {:.6}", self.ssim),
            format!("flip: {}", flip_text(self.flip)),
            format!("hdr_flip: {}", flip_text(self.hdr_flip)),
            format!("mean_rgb_a: {}", rgb(self.mean_rgb_a)),
            format!("mean_rgb_b: {}", rgb(self.mean_rgb_b)),
            format!("mean_rgb_rel_diff: {}", percent(self.mean_rgb_rel_diff)),
            format!("block8_mean_rel_error: {:.6}", self.block8_mean_rel_error),
            format!(
                "reference_downsampled: {}",
                self.reference_downsampled
                    .map_or_else(|| "no".to_string(), |k| format!("{k}x{k}"))
            ),
            format!("guard: {:.6e}", self.guard),
            format!("nonfinite_a: {}", self.nonfinite_a),
            format!("nonfinite_b: {}", self.nonfinite_b),
        ]
        .join("\n")
            + "\n"
    }
}

/// A ꟻLIP score for the text report, or why there is none.
fn flip_text(v: Option<f64>) -> String {
    v.map_or_else(
        || super::flip::UNAVAILABLE.to_string(),
        |v| format!("{v:.6}"),
    )
}

/// Sum of absolute channel values, in f64.
fn abs_sum(p: Vec3) -> f64 {
    let p = p.as_dvec3().abs();
    p.x + p.y + p.z
}

/// `Σ_c |a_c − b_c|`, subtracted in f64 (an `f32` difference of two values near the
/// largest `f32` overflows to infinity).
fn abs_sum_diff(a: Vec3, b: Vec3) -> f64 {
    let d = (a.as_dvec3() - b.as_dvec3()).abs();
    d.x + d.y + d.z
}

/// Per-pixel relative errors `e_p` and the guard, after checking the shapes.
pub fn relative_errors(a: &Film, b: &Film) -> Result<(Vec<f64>, f64), DiffError> {
    a.check_shape().map_err(|reason| DiffError::Malformed {
        which: "image",
        reason,
    })?;
    b.check_shape().map_err(|reason| DiffError::Malformed {
        which: "reference",
        reason,
    })?;
    if (a.width, a.height) != (b.width, b.height) {
        return Err(DiffError::SizeMismatch {
            a_width: a.width,
            a_height: a.height,
            b_width: b.width,
            b_height: b.height,
        });
    }
    let pairs = || a.pixels.iter().zip(&b.pixels);
    let finite = |pa: &Vec3, pb: &Vec3| pa.is_finite() && pb.is_finite();

    let (sum, count) = pairs()
        .filter(|(pa, pb)| finite(pa, pb))
        .fold((0.0, 0usize), |(s, n), (_, pb)| (s + abs_sum(*pb), n + 1));
    let mean_b = if count > 0 { sum / count as f64 } else { 0.0 };
    // A black reference: the image's own brightness sets the scale (module docs).
    let scale = if mean_b > 0.0 {
        mean_b
    } else {
        let sum_a: f64 = pairs()
            .filter(|(pa, pb)| finite(pa, pb))
            .map(|(pa, _)| abs_sum(*pa))
            .sum();
        if count > 0 {
            sum_a / count as f64
        } else {
            0.0
        }
    };
    let guard = (GUARD_FRACTION * scale).max(ABSOLUTE_FLOOR);

    let errors = pairs()
        .map(|(pa, pb)| {
            if finite(pa, pb) {
                abs_sum_diff(*pa, *pb) / abs_sum(*pb).max(guard)
            } else {
                1.0
            }
        })
        .collect();
    Ok((errors, guard))
}

/// Mean of the finite pixels of `film`, in f64 (zero if there are none).
fn finite_mean(film: &Film) -> [f64; 3] {
    let (sum, n) = film
        .pixels
        .iter()
        .filter(|p| p.is_finite())
        .fold((DVec3::ZERO, 0usize), |(s, n), p| (s + p.as_dvec3(), n + 1));
    if n == 0 {
        [0.0; 3]
    } else {
        (sum / n as f64).to_array()
    }
}

/// Side of the blocks of [`DiffMetrics::block8_mean_rel_error`], in pixels.
pub const BLOCK: usize = 8;

/// Signed sum of the channels, in f64.
fn channel_sum(p: Vec3) -> f64 {
    let p = p.as_dvec3();
    p.x + p.y + p.z
}

/// Relative error of the RGB sum of the block of `a` whose top-left pixel is (x0, y0)
/// against the same block of `b` (same sizes); 1 if a pixel of it is non-finite in either.
fn block_rel_error(a: &Film, b: &Film, x0: usize, y0: usize) -> f64 {
    let (mut sum_a, mut sum_b) = (0.0, 0.0);
    for y in y0..(y0 + BLOCK).min(a.height) {
        for x in x0..(x0 + BLOCK).min(a.width) {
            let (pa, pb) = (a.pixels[y * a.width + x], b.pixels[y * b.width + x]);
            if !(pa.is_finite() && pb.is_finite()) {
                return 1.0;
            }
            sum_a += channel_sum(pa);
            sum_b += channel_sum(pb);
        }
    }
    (sum_a - sum_b).abs() / f64::max(sum_b, ABSOLUTE_FLOOR)
}

/// [`DiffMetrics::block8_mean_rel_error`] of films of equal, checked shape (0 for no pixels).
fn block_mean_rel_error(a: &Film, b: &Film) -> f64 {
    let (cols, rows) = (a.width.div_ceil(BLOCK), a.height.div_ceil(BLOCK));
    let blocks = cols * rows;
    if blocks == 0 {
        return 0.0;
    }
    let sum: f64 = (0..blocks)
        .map(|i| block_rel_error(a, b, i % cols * BLOCK, i / cols * BLOCK))
        .sum();
    sum / blocks as f64
}

/// `(mean_a − mean_b) / mean_b` per channel, 0 where `mean_b` is 0.
fn rel_diff(mean_a: [f64; 3], mean_b: [f64; 3]) -> [f64; 3] {
    [0, 1, 2].map(|c| {
        if mean_b[c] == 0.0 {
            0.0
        } else {
            (mean_a[c] - mean_b[c]) / mean_b[c]
        }
    })
}

/// How a reference of size `reference` (width, height) is fitted to an image of size
/// `image`: `None` when the sizes are equal, `Some(k)` when the reference is `k ≥ 2` times
/// the image's size on both axes (box-filter it by `k`). A reference smaller than the image
/// on either axis is a [`DiffError::SizeMismatch`]; a larger one that is not the image's
/// size times one integer is a [`DiffError::NotAMultiple`].
pub fn downsample_factor(
    image: (usize, usize),
    reference: (usize, usize),
) -> Result<Option<u32>, DiffError> {
    let ((a_width, a_height), (b_width, b_height)) = (image, reference);
    if image == reference {
        return Ok(None);
    }
    if a_width == 0 || a_height == 0 || b_width < a_width || b_height < a_height {
        return Err(DiffError::SizeMismatch {
            a_width,
            a_height,
            b_width,
            b_height,
        });
    }
    let not_a_multiple = DiffError::NotAMultiple {
        a_width,
        a_height,
        b_width,
        b_height,
    };
    let k = b_width / a_width;
    if b_width % a_width != 0 || b_height % a_height != 0 || b_height / a_height != k {
        return Err(not_a_multiple);
    }
    // Sizes differ and the factor is shared, so k ≥ 2.
    u32::try_from(k).map(Some).map_err(|_| not_a_multiple)
}

/// [`diff`] against a reference that may also be `k` times the image's size on both axes
/// (integer `k ≥ 2`; see [`downsample_factor`]): such a reference is box-filtered `k × k`
/// down to the image's size first ([`Film::box_downsample`]) and
/// [`DiffMetrics::reference_downsampled`] is `Some(k)`. Returns the metrics and the
/// reference at the image's size.
pub fn diff_downsampling(a: &Film, reference: Film) -> Result<(DiffMetrics, Film), DiffError> {
    reference
        .check_shape()
        .map_err(|reason| DiffError::Malformed {
            which: "reference",
            reason,
        })?;
    let k = downsample_factor((a.width, a.height), (reference.width, reference.height))?;
    let b = match k {
        None => reference,
        // downsample_factor checked that k divides both sides.
        Some(k) => reference
            .box_downsample(k as usize)
            .ok_or_else(|| DiffError::Malformed {
                which: "reference",
                reason: format!("cannot be box-filtered by {k}"),
            })?,
    };
    let mut m = diff(a, &b)?;
    m.reference_downsampled = k;
    Ok((m, b))
}

/// Compares `a` against `b_reference`; see the [module docs](self) for the definitions.
/// Fails only if the sizes differ or a film's pixel count does not match its size.
pub fn diff(a: &Film, b_reference: &Film) -> Result<DiffMetrics, DiffError> {
    let b = b_reference;
    let (mut errors, guard) = relative_errors(a, b)?;
    let flip = super::flip::scores(a, b);
    let n = errors.len();
    let argmax = errors
        .iter()
        .enumerate()
        .fold((0usize, f64::NEG_INFINITY), |(bi, bv), (i, &e)| {
            if e > bv {
                (i, e)
            } else {
                (bi, bv)
            }
        })
        .0;
    let max_rel_error_at = if a.width > 0 {
        [argmax % a.width, argmax / a.width]
    } else {
        [0, 0]
    };

    // Squared-difference sums over pixels finite in both images.
    let (sq_diff, sq_ref, finite_pairs) = a
        .pixels
        .iter()
        .zip(&b.pixels)
        .filter(|(pa, pb)| pa.is_finite() && pb.is_finite())
        .fold((0.0, 0.0, 0usize), |(d, r, k), (pa, pb)| {
            let (pa, pb) = (pa.as_dvec3(), pb.as_dvec3());
            (
                d + (pa - pb).length_squared(),
                r + pb.length_squared(),
                k + 1,
            )
        });
    let (rmse, rel_rmse) = if finite_pairs == 0 {
        (0.0, 0.0)
    } else {
        let k = finite_pairs as f64;
        let rms_diff = (sq_diff / k).sqrt();
        (
            rms_diff / 3f64.sqrt(),
            rms_diff / (sq_ref / k).sqrt().max(ABSOLUTE_FLOOR),
        )
    };

    let (mean_rel_error, rel_mse, max_rel_error, frac_above_2pct, p99_rel_error) = if n == 0 {
        (0.0, 0.0, 0.0, 0.0, 0.0)
    } else {
        let mean = errors.iter().sum::<f64>() / n as f64;
        let mean_sq = errors.iter().map(|e| e * e).sum::<f64>() / n as f64;
        let above = errors.iter().filter(|&&e| e > THRESHOLD).count() as f64 / n as f64;
        // Errors are finite and non-negative, so total_cmp sorts them numerically.
        errors.sort_unstable_by(f64::total_cmp);
        let rank = ((0.99 * n as f64).ceil() as usize).clamp(1, n);
        (mean, mean_sq, errors[n - 1], above, errors[rank - 1])
    };

    let (mean_rgb_a, mean_rgb_b) = (finite_mean(a), finite_mean(b));
    Ok(DiffMetrics {
        width: a.width,
        height: a.height,
        mean_rel_error,
        rel_mse,
        rel_rmse,
        rmse,
        p99_rel_error,
        max_rel_error,
        max_rel_error_at,
        frac_above_2pct,
        ssim: super::ssim::ssim(a, b),
        flip: flip.map(|f| f.flip),
        hdr_flip: flip.map(|f| f.hdr_flip),
        mean_rgb_a,
        mean_rgb_b,
        mean_rgb_rel_diff: rel_diff(mean_rgb_a, mean_rgb_b),
        block8_mean_rel_error: block_mean_rel_error(a, b),
        reference_downsampled: None,
        guard,
        nonfinite_a: a.count_nonfinite(),
        nonfinite_b: b.count_nonfinite(),
    })
}

/// Colour map for `t` in [0, 1]: black → blue → green → yellow → red, linear in each quarter.
pub fn error_colour(t: f64) -> [u8; 3] {
    const STOPS: [[f64; 3]; 5] = [
        [0.0, 0.0, 0.0],
        [0.0, 0.0, 1.0],
        [0.0, 1.0, 0.0],
        [1.0, 1.0, 0.0],
        [1.0, 0.0, 0.0],
    ];
    let x = t.clamp(0.0, 1.0) * 4.0;
    let i = (x.floor() as usize).min(3);
    let f = x - i as f64;
    let (lo, hi) = (STOPS[i], STOPS[i + 1]);
    [0, 1, 2].map(|c| ((lo[c] + (hi[c] - lo[c]) * f) * 255.0).round() as u8)
}

/// The false-colour picture of the per-pixel relative error of `a` against the reference
/// `b` (definition in the [module docs](self)), 3 bytes per pixel, row-major: `e_p × scale`
/// through black → blue → green → yellow → red ([`error_colour`]), saturating at 1. Pixels
/// non-finite in either image are white.
pub fn error_rgb8(a: &Film, b: &Film, scale: f32) -> Result<Vec<u8>, DiffError> {
    let (errors, _) = relative_errors(a, b)?;
    let scale = f64::from(scale);
    Ok(a.pixels
        .iter()
        .zip(&b.pixels)
        .zip(&errors)
        .flat_map(|((pa, pb), &e)| {
            if pa.is_finite() && pb.is_finite() {
                error_colour(e * scale)
            } else {
                [255; 3]
            }
        })
        .collect())
}

/// [`error_rgb8`] for writing to `path`: checked shapes, errors naming `path`.
fn error_rgb8_for(path: &Path, a: &Film, b: &Film, scale: f32) -> Result<Vec<u8>, FilmError> {
    let rgb = error_rgb8(a, b, scale).map_err(|e| FilmError::Invalid {
        path: path.to_path_buf(),
        reason: e.to_string(),
    })?;
    // Shape only: non-finite input pixels are drawn white.
    super::check_film_shape(path, a)?;
    Ok(rgb)
}

/// Writes [`error_rgb8`] of `a` against `b` as a PNG of the image's size. Staged in `out`.
pub fn stage_error_png(
    out: &mut crate::output::Outputs,
    path: &Path,
    a: &Film,
    b: &Film,
    scale: f32,
) -> Result<(), FilmError> {
    let rgb = error_rgb8_for(path, a, b, scale)?;
    stage_rgb8_png(out, path, a.width, a.height, rgb)
}

/// Writes one PNG of three panels of the image's size side by side: the reference `b`, the
/// image `a` (both tone-mapped like `render --png`, [`super::tone_map_rgb8`], at `exposure`
/// stops) and the error picture [`error_rgb8`] at `scale`. `b` must have `a`'s size (a
/// larger reference is box-filtered first, [`diff_downsampling`]). Staged in `out`.
pub fn stage_side_by_side_png(
    out: &mut crate::output::Outputs,
    path: &Path,
    a: &Film,
    b: &Film,
    exposure: f32,
    scale: f32,
) -> Result<(), FilmError> {
    let error = error_rgb8_for(path, a, b, scale)?;
    let width = a
        .width
        .checked_mul(3)
        .ok_or_else(|| FilmError::invalid(path, "image too wide for three panels"))?;
    let panels = [
        super::tone_map_rgb8(b, exposure),
        super::tone_map_rgb8(a, exposure),
        error,
    ];
    // Bytes in one row of one panel (no overflow: `width` is the same product).
    let row = 3 * a.width;
    let rgb = (0..a.height)
        .flat_map(|y| panels.iter().flat_map(move |p| &p[y * row..(y + 1) * row]))
        .copied()
        .collect();
    stage_rgb8_png(out, path, width, a.height, rgb)
}

#[cfg(test)]
mod tests;
