//! A perceptual error metric: the structural similarity index (SSIM) of the tone-mapped
//! luminance of two HDR images.
//!
//! Z. Wang, A. C. Bovik, H. R. Sheikh, E. P. Simoncelli, "Image Quality Assessment: From
//! Error Visibility to Structural Similarity", IEEE Transactions on Image Processing 13(4),
//! 2004. Per pixel, with Gaussian-weighted local means `μ`, variances `σ²` and covariance
//! `σ_xy` (their eq. 14–16; window 11×11, σ = 1.5 px, as in §III.C):
//!
//! ```text
//! SSIM(x, y) = (2 μx μy + C1)(2 σxy + C2) / ((μx² + μy² + C1)(σx² + σy² + C2))   (eq. 13)
//! C1 = (0.01 L)², C2 = (0.03 L)², L = 1 (display values in [0, 1])
//! ```
//!
//! and the image score is the mean over all pixels (their MSSIM, eq. 17): 1 for identical
//! images, lower the more their local structure, contrast and brightness differ.
//!
//! # SSIM beside ꟻLIP
//!
//! ꟻLIP and HDR-ꟻLIP ([`super::flip`]) model what a viewer sees when flipping between the
//! images; SSIM is kept beside them as the most widely used full-reference metric, exact
//! here, cheap, and available in every build (ꟻLIP needs the `flip` feature and a C++
//! compiler).
//!
//! # Deviations, on purpose
//!
//! - **Tone mapping first.** SSIM is defined for display images. Both images are mapped with
//!   Reinhard et al.'s global operator (SIGGRAPH 2002, eq. 1–3: key `a = 0.18`,
//!   `L = a·Y/Ȳ`, `L_d = L/(1+L)`) where `Y` is Rec. 709 luminance and `Ȳ` the log-average
//!   luminance of the **reference** (`exp(mean ln(δ + Y))`, `δ = 1e-6`), so both images see
//!   the same exposure; `L_d` is then sRGB-encoded. Only luminance is compared, as Wang et
//!   al. do for colour images.
//! - **Borders.** Near the image edge the Gaussian window is truncated and renormalised
//!   instead of skipping those pixels, so the score exists for images smaller than the
//!   window (down to 1×1) and every pixel counts.
//! - **Non-finite pixels** (NaN, ±∞) take the display value `1 − v` of the other image's
//!   pixel, the most different value, so a broken render cannot score well.

use super::{linear_to_srgb, Film};
use glam::Vec3;

/// Window standard deviation in pixels (Wang et al. 2004, §III.C).
pub const SIGMA: f64 = 1.5;
/// Window radius: 11×11 pixels.
pub const RADIUS: usize = 5;
/// Stabilising constants for the dynamic range L = 1.
const C1: f64 = 0.01 * 0.01;
const C2: f64 = 0.03 * 0.03;
/// Reinhard's key value and log-average guard.
const KEY: f64 = 0.18;
const DELTA: f64 = 1e-6;

fn luminance(p: Vec3) -> f64 {
    let p = p.as_dvec3().max(glam::DVec3::ZERO);
    0.2126 * p.x + 0.7152 * p.y + 0.0722 * p.z
}

/// Log-average luminance of the finite pixels of `film` (Reinhard et al. 2002, eq. 1).
fn log_average(film: &Film) -> f64 {
    let (sum, n) = film
        .pixels
        .iter()
        .filter(|p| p.is_finite())
        .fold((0.0, 0usize), |(s, n), &p| {
            (s + (DELTA + luminance(p)).ln(), n + 1)
        });
    if n == 0 {
        1.0
    } else {
        (sum / n as f64).exp()
    }
}

/// Display value in [0, 1] of pixel `p` at exposure `scale`, or `None` if not finite.
fn display(p: Vec3, scale: f64) -> Option<f64> {
    if !p.is_finite() {
        return None;
    }
    let l = scale * luminance(p);
    Some(f64::from(linear_to_srgb((l / (1.0 + l)) as f32)))
}

/// Tone-maps `a` and the reference `b` with the reference's exposure (module docs).
pub fn display_luminance(a: &Film, b: &Film) -> (Vec<f64>, Vec<f64>) {
    let scale = KEY / log_average(b);
    a.pixels
        .iter()
        .zip(&b.pixels)
        .map(
            |(&pa, &pb)| match (display(pa, scale), display(pb, scale)) {
                (Some(x), Some(y)) => (x, y),
                (None, Some(y)) => (1.0 - y, y),
                (Some(x), None) => (x, 1.0 - x),
                (None, None) => (1.0, 0.0),
            },
        )
        .unzip()
}

/// Normalised 1-D Gaussian weights for offsets `-RADIUS..=RADIUS`.
fn kernel() -> [f64; 2 * RADIUS + 1] {
    let mut k = [0.0; 2 * RADIUS + 1];
    for (i, w) in k.iter_mut().enumerate() {
        let d = i as f64 - RADIUS as f64;
        *w = (-d * d / (2.0 * SIGMA * SIGMA)).exp();
    }
    k
}

/// Separable Gaussian filter of a `w×h` image, window truncated at the borders and
/// renormalised over the pixels inside the image.
fn blur(img: &[f64], w: usize, h: usize) -> Vec<f64> {
    let k = kernel();
    let pass = |src: &[f64], horizontal: bool| -> Vec<f64> {
        let mut out = vec![0.0; src.len()];
        for y in 0..h {
            for x in 0..w {
                let (mut sum, mut wsum) = (0.0, 0.0);
                for (i, &kw) in k.iter().enumerate() {
                    let (sx, sy) = if horizontal {
                        ((x + i).checked_sub(RADIUS), Some(y))
                    } else {
                        (Some(x), (y + i).checked_sub(RADIUS))
                    };
                    if let (Some(sx), Some(sy)) = (sx, sy) {
                        if sx < w && sy < h {
                            sum += kw * src[sy * w + sx];
                            wsum += kw;
                        }
                    }
                }
                out[y * w + x] = sum / wsum;
            }
        }
        out
    };
    pass(&pass(img, true), false)
}

/// Mean SSIM of two display images of `w×h` values in [0, 1] (Wang et al. 2004, eq. 13, 17).
/// 1 for an empty image.
pub fn ssim_display(x: &[f64], y: &[f64], w: usize, h: usize) -> f64 {
    debug_assert!(x.len() == w * h && y.len() == w * h);
    if w * h == 0 {
        return 1.0;
    }
    let prod = |p: &[f64], q: &[f64]| p.iter().zip(q).map(|(a, b)| a * b).collect::<Vec<_>>();
    let (mx, my) = (blur(x, w, h), blur(y, w, h));
    let (mxx, myy, mxy) = (
        blur(&prod(x, x), w, h),
        blur(&prod(y, y), w, h),
        blur(&prod(x, y), w, h),
    );
    let sum: f64 = (0..w * h)
        .map(|i| {
            let (ux, uy) = (mx[i], my[i]);
            // Variances clamped at 0: E[x²] − E[x]² can round slightly negative.
            let vx = (mxx[i] - ux * ux).max(0.0);
            let vy = (myy[i] - uy * uy).max(0.0);
            let cxy = mxy[i] - ux * uy;
            ((2.0 * ux * uy + C1) * (2.0 * cxy + C2)) / ((ux * ux + uy * uy + C1) * (vx + vy + C2))
        })
        .sum();
    sum / (w * h) as f64
}

/// Mean SSIM of the tone-mapped luminance of `a` against the reference `b` (same size;
/// checked by the caller). See the module docs.
pub fn ssim(a: &Film, b: &Film) -> f64 {
    let (x, y) = display_luminance(a, b);
    ssim_display(&x, &y, a.width, a.height)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn noise_film(w: usize, h: usize, seed: u32) -> Film {
        // A small integer hash: deterministic texture without an RNG dependency.
        let mut f = Film::new(w, h);
        for y in 0..h {
            for x in 0..w {
                let mut v = (x as u32).wrapping_mul(73_856_093)
                    ^ (y as u32).wrapping_mul(19_349_663)
                    ^ seed.wrapping_mul(83_492_791);
                v ^= v >> 13;
                v = v.wrapping_mul(0x5bd1_e995);
                v ^= v >> 15;
                let t = (v & 0xffff) as f32 / 65_535.0;
                f.set(x, y, Vec3::new(t, 0.5 * t + 0.1, 0.2));
            }
        }
        f
    }

    #[test]
    fn identical_images_score_one() {
        for (w, h) in [(1, 1), (3, 2), (24, 17)] {
            let f = noise_film(w, h, 1);
            let s = ssim(&f, &f);
            assert!((s - 1.0).abs() < 1e-12, "{w}x{h}: {s}");
        }
        let black = Film::new(8, 8);
        assert!((ssim(&black, &black) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn more_noise_scores_lower() {
        let b = noise_film(32, 32, 1);
        let perturb = |amount: f32| {
            let n = noise_film(32, 32, 7);
            let mut a = b.clone();
            for (p, q) in a.pixels.iter_mut().zip(&n.pixels) {
                *p = (*p + (q.x - 0.5) * amount).max(Vec3::ZERO);
            }
            ssim(&a, &b)
        };
        let (small, large) = (perturb(0.05), perturb(0.5));
        assert!(small < 1.0 - 1e-6, "{small}");
        assert!(large < small, "{large} !< {small}");
        assert!(large > -1.0);
    }

    #[test]
    fn hand_computed_constant_images() {
        // Constant images: σ = 0 everywhere, so SSIM = (2xy + C1)/(x² + y² + C1) per pixel.
        let (x, y) = ([0.2; 9], [0.6; 9]);
        let expected = (2.0 * 0.2 * 0.6 + C1) / (0.04 + 0.36 + C1);
        let s = ssim_display(&x, &y, 3, 3);
        assert!((s - expected).abs() < 1e-12, "{s} vs {expected}");
    }

    #[test]
    fn exposure_comes_from_the_reference() {
        // Scaling both images by the same factor leaves the score unchanged, because the
        // tone mapping is keyed to the reference's log-average luminance (up to δ).
        let b = noise_film(16, 16, 3);
        let mut a = b.clone();
        a.set(4, 4, Vec3::splat(2.0));
        let s1 = ssim(&a, &b);
        let scale = |f: &Film, k: f32| {
            let mut g = f.clone();
            g.pixels.iter_mut().for_each(|p| *p *= k);
            g
        };
        let s2 = ssim(&scale(&a, 100.0), &scale(&b, 100.0));
        assert!((s1 - s2).abs() < 1e-5, "{s1} vs {s2}");
        assert!(s1 < 1.0);
    }

    #[test]
    fn nonfinite_pixels_score_badly() {
        let b = noise_film(8, 8, 2);
        let mut a = b.clone();
        a.set(3, 3, Vec3::splat(f32::NAN));
        assert!(ssim(&a, &b) < 0.999);
    }
}
