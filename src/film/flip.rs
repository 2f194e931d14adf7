//! Perceptual error metrics: ꟻLIP of the displayed images, and HDR-ꟻLIP of the linear
//! radiance.
//!
//! - P. Andersson, J. Nilsson, T. Akenine-Möller, M. Oskarsson, K. Åström, M. D. Fairchild,
//!   "ꟻLIP: A Difference Evaluator for Alternating Images", Proc. ACM Comput. Graph.
//!   Interact. Tech. (HPG) 3(2), 2020. LDR-ꟻLIP compares two sRGB images as a viewer
//!   flipping between them would see them: a colour pipeline in a perceptually uniform space
//!   after spatial filtering by contrast sensitivity functions, and a feature pipeline for
//!   edges and points; the per-pixel error lies in [0, 1] (0 = indistinguishable).
//! - P. Andersson, J. Nilsson, P. Shirley, T. Akenine-Möller, "Visualizing Errors in Rendered
//!   High Dynamic Range Images", Eurographics 2021 short papers. HDR-ꟻLIP tone maps both HDR
//!   images at a range of exposures, computes LDR-ꟻLIP at each, and keeps the per-pixel
//!   maximum.
//!
//! LDR-ꟻLIP itself is NVIDIA's implementation, reached through the `nv-flip` crate (cargo
//! feature `flip`, on by default). That crate binds LDR-ꟻLIP only, so the exposure
//! bracketing of HDR-ꟻLIP is done here, on top of it, following the 2021 paper:
//!
//! 1. Reference luminance `Y = 0.2126 R + 0.7152 G + 0.0722 B` (Rec. 709 / sRGB primaries) of
//!    every finite pixel; `Y_max` its maximum and `Y_med` its median (the `⌊N/2⌋`-th smallest,
//!    counting from 0).
//! 2. Tone mapper `t(x)`: the ACES filmic curve in Narkowicz's fit ("ACES Filmic Tone Mapping
//!    Curve", 2016), `f(x) = x(2.51x + 0.03) / (x(2.43x + 0.59) + 0.14)` applied to `0.6·x`
//!    (his pre-exposure), clamped to [0, 1]: the paper's default tone mapper. [`aces`].
//! 3. With `x₀ = t⁻¹(0.85)`: start exposure `c_start = log2(x₀ / Y_max)` (the brightest
//!    pixel maps to 0.85) and stop exposure `c_stop = log2(x₀ / Y_med)` (the median pixel
//!    maps to 0.85). [`exposure_range`].
//! 4. `n = max(2, ⌈c_stop − c_start⌉)` exposures `c_i = c_start + i (c_stop − c_start)/(n−1)`;
//!    at each, both images are scaled by `2^c_i`, tone mapped per channel with `t`, sRGB
//!    encoded and compared with LDR-ꟻLIP; the HDR-ꟻLIP of a pixel is the maximum over `i`.
//!
//! `flip` (LDR-ꟻLIP) compares the images as `out.png` shows them: exposure 0, each channel
//! clamped to [0, 1] and sRGB encoded, which is how the ꟻLIP tool treats LDR inputs.
//! Both scores are the mean of the per-pixel error over the image, in [0, 1].
//!
//! Viewing conditions are the papers' default: 67 pixels per degree of visual angle (a
//! 0.7 m wide 3840-pixel monitor seen from 0.7 m).
//!
//! # Deviations, on purpose
//!
//! - **8-bit inputs.** `nv-flip` takes 8-bit sRGB images, so every tone-mapped exposure is
//!   rounded to the nearest 8-bit sRGB code before comparison (the paper compares the
//!   tone-mapped values in floating point). Differences below half a code step at an
//!   exposure are invisible at that exposure.
//! - **Dark references.** When the median luminance is 0 (most of the reference black),
//!   `Y_med` is the median of the pixels with `Y > 0` instead, so `c_stop` stays finite; an
//!   all-black reference uses the single exposure 0 (twice, as `n ≥ 2`). At most
//!   [`MAX_EXPOSURES`] exposures are used, spread evenly over the same range.
//! - **Non-finite pixels** (NaN, ±∞ in either image) enter ꟻLIP as black and then score the
//!   maximum error 1, so a broken render cannot score well.

use super::Film;
use glam::Vec3;

/// Pixels per degree of visual angle, the ꟻLIP papers' default viewing condition.
pub const PIXELS_PER_DEGREE: f32 = 67.0;
/// The tone-mapped value the brightest (start) and median (stop) reference luminance map
/// to (Andersson et al. 2021).
pub const TARGET: f64 = 0.85;
/// Cap on the number of HDR-ꟻLIP exposures (a range of more stops is sampled more coarsely).
pub const MAX_EXPOSURES: usize = 32;

/// Working memory of one LDR-ꟻLIP evaluation per pixel, in bytes (an estimate: its colour
/// and feature pipelines keep about eight RGB float images and a few scalar ones, plus our
/// 8-bit inputs and the running maximum). Up to one evaluation runs per thread.
pub const WORKING_BYTES_PER_PIXEL: u64 = 160;

/// Whether this build computes ꟻLIP (cargo feature `flip`).
pub const AVAILABLE: bool = cfg!(feature = "flip");

/// What `diff` and the sweep print where ꟻLIP is not built in.
pub const UNAVAILABLE: &str = "unavailable (built without the `flip` feature)";

/// Narkowicz's ACES fit as a ratio of quadratics in `x` (his 0.6 pre-exposure folded in):
/// `t(x) = (A x² + B x) / (C x² + D x + E)`.
const A: f64 = 0.6 * 0.6 * 2.51;
const B: f64 = 0.6 * 0.03;
const C: f64 = 0.6 * 0.6 * 2.43;
const D: f64 = 0.6 * 0.59;
const E: f64 = 0.14;

/// The ACES tone mapper of HDR-ꟻLIP (see the [module docs](self)): linear value → display
/// value in [0, 1]; negative input and NaN give 0.
pub fn aces(x: f64) -> f64 {
    if x.is_nan() || x <= 0.0 {
        return 0.0;
    }
    if x.is_infinite() {
        return 1.0;
    }
    ((A * x * x + B * x) / (C * x * x + D * x + E)).clamp(0.0, 1.0)
}

/// `t⁻¹(y)` for `y` in (0, A/C): the positive root of `(A − yC) x² + (B − yD) x − yE = 0`.
pub fn aces_inverse(y: f64) -> f64 {
    let (a, b, c) = (A - y * C, B - y * D, -y * E);
    (-b + (b * b - 4.0 * a * c).sqrt()) / (2.0 * a)
}

/// Rec. 709 luminance of a linear RGB pixel, negative channels taken as 0.
fn luminance(p: Vec3) -> f64 {
    let p = p.as_dvec3().max(glam::DVec3::ZERO);
    0.2126 * p.x + 0.7152 * p.y + 0.0722 * p.z
}

/// `(c_start, c_stop)` of HDR-ꟻLIP for `reference` (step 3 of the [module docs](self)).
pub fn exposure_range(reference: &Film) -> (f64, f64) {
    let mut y: Vec<f64> = reference
        .pixels
        .iter()
        .filter(|p| p.is_finite())
        .map(|&p| luminance(p))
        .collect();
    y.sort_unstable_by(f64::total_cmp);
    let Some(&y_max) = y.last() else {
        return (0.0, 0.0);
    };
    if y_max <= 0.0 {
        return (0.0, 0.0);
    }
    let mut y_med = y[y.len() / 2];
    if y_med <= 0.0 {
        let positive = &y[y.partition_point(|&v| v <= 0.0)..];
        y_med = positive[positive.len() / 2];
    }
    let x0 = aces_inverse(TARGET);
    ((x0 / y_max).log2(), (x0 / y_med).log2())
}

/// The exposures (in stops) HDR-ꟻLIP visits for `reference` (step 4 of the
/// [module docs](self)).
pub fn exposures(reference: &Film) -> Vec<f64> {
    let (start, stop) = exposure_range(reference);
    let n = ((stop - start).ceil() as usize).clamp(2, MAX_EXPOSURES);
    (0..n)
        .map(|i| start + (stop - start) * i as f64 / (n - 1) as f64)
        .collect()
}

/// Mean ꟻLIP and HDR-ꟻLIP of an image against its reference.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlipScores {
    /// Mean LDR-ꟻLIP of the images as displayed at exposure 0, in [0, 1].
    pub flip: f64,
    /// Mean HDR-ꟻLIP, in [0, 1].
    pub hdr_flip: f64,
}

/// ꟻLIP and HDR-ꟻLIP of `a` against `reference` (same size and well-formed: the caller
/// checks); `None` when this build has no ꟻLIP ([`AVAILABLE`]).
pub fn scores(a: &Film, reference: &Film) -> Option<FlipScores> {
    imp::scores(a, reference)
}

#[cfg(feature = "flip")]
mod imp {
    use super::super::{linear_to_srgb, quantize};
    use super::*;
    use rayon::prelude::*;

    /// 8-bit sRGB bytes of `film`, each channel mapped by `display` (to [0, 1]) first;
    /// non-finite pixels become black.
    fn srgb8(film: &Film, display: &(dyn Fn(f64) -> f64 + Sync)) -> Vec<u8> {
        film.pixels
            .par_iter()
            .flat_map_iter(|p| {
                let p = if p.is_finite() { *p } else { Vec3::ZERO };
                p.to_array()
                    .map(|v| quantize(linear_to_srgb(display(f64::from(v)) as f32)))
            })
            .collect()
    }

    /// Per-pixel LDR-ꟻLIP of two 8-bit sRGB images.
    fn ldr_flip(width: u32, height: u32, reference: &[u8], test: &[u8]) -> Vec<f32> {
        let r = nv_flip::FlipImageRgb8::with_data(width, height, reference);
        let t = nv_flip::FlipImageRgb8::with_data(width, height, test);
        nv_flip::flip(r, t, PIXELS_PER_DEGREE).to_vec()
    }

    /// Mean of `map`, with pixels non-finite in either image counted as 1.
    fn mean(map: &[f32], a: &Film, b: &Film) -> f64 {
        let sum: f64 = map
            .iter()
            .zip(a.pixels.iter().zip(&b.pixels))
            .map(|(&e, (pa, pb))| {
                if pa.is_finite() && pb.is_finite() {
                    f64::from(e)
                } else {
                    1.0
                }
            })
            .sum();
        sum / map.len() as f64
    }

    pub fn scores(a: &Film, b: &Film) -> Option<FlipScores> {
        let n = a.pixels.len();
        let (Ok(w), Ok(h)) = (u32::try_from(a.width), u32::try_from(a.height)) else {
            return None;
        };
        if n == 0 || n != b.pixels.len() || u32::try_from(3 * n).is_err() {
            return Some(FlipScores {
                flip: 0.0,
                hdr_flip: 0.0,
            });
        }
        // One LDR-ꟻLIP call per exposure, in parallel (the C++ implementation is
        // single-threaded), folded into the per-pixel maximum as they finish.
        let ldr = |display: &(dyn Fn(f64) -> f64 + Sync)| {
            ldr_flip(w, h, &srgb8(b, display), &srgb8(a, display))
        };
        let (flip_map, hdr) = rayon::join(
            || ldr(&|v: f64| v.clamp(0.0, 1.0)),
            || {
                exposures(b)
                    .into_par_iter()
                    .map(|c| {
                        let scale = c.exp2();
                        ldr(&move |v: f64| aces(scale * v))
                    })
                    .reduce(
                        || vec![0.0f32; n],
                        |mut acc, m| {
                            acc.iter_mut().zip(&m).for_each(|(x, &v)| *x = x.max(v));
                            acc
                        },
                    )
            },
        );
        Some(FlipScores {
            flip: mean(&flip_map, a, b),
            hdr_flip: mean(&hdr, a, b),
        })
    }
}

#[cfg(not(feature = "flip"))]
mod imp {
    use super::*;

    pub fn scores(_: &Film, _: &Film) -> Option<FlipScores> {
        None
    }
}
