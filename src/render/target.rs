//! `render --target-error E`: choose a method's accuracy knob so that the image's mean
//! relative error against the exact sum over the same VPLs is about `E`.
//!
//! A pilot renders a stratified subset of the image's pixels (one random pixel in each
//! 4×4 cell, at least [`MIN_PIXELS`] when the image has them) both exactly (brute force)
//! and with the method at its knob's sweep values, from the least to the most accurate,
//! until one meets the target; the knob is then interpolated in log-log space between the
//! closest value that missed and the closest that met it (up to three times, each checked
//! by a pilot render, stopping once within 10% below `E`), keeping the last that met it
//! (meeting = at most `1.03 E`). When the least accurate value
//! already meets the target the search steps further towards less accuracy (the knob's
//! own ratio, three times at most), and when the most accurate misses it, further towards
//! more (five times at most). The pilot's per-pixel relative errors give the estimate of the full render's error
//! and its 95% confidence interval (mean ± 1.96 s/√n).
//!
//! The pilot's pixels are laid out as one row and rendered alone, except for methods whose
//! structures are global (MRCS's rows and clusters, LightSlice's slices:
//! [`Settings::global_structures`]), which render the whole image at each pilot value and
//! are read at the pilot's pixels (a costlier pilot, but the same structures as the full
//! render). Reconstruction cuts see neighbours in the pilot row that are not image
//! neighbours: their estimate is an approximation the interval does not cover.

use crate::film::{metrics, Film};
use crate::gather::GatherBuffer;
use crate::math::{domain, keyed_rng};
use crate::solver::cut::spot::SpotMode;
use crate::solver::{run, Apply, Frame, Inputs, Settings};
use indicatif::ProgressBar;
use std::time::Instant;

/// Steps of the knob's own ratio beyond its most accurate default (three beyond the
/// least accurate).
const MORE_STEPS: usize = 5;

/// The fewest pilot pixels (all of them in smaller images).
pub const MIN_PIXELS: usize = 256;

/// What the pilot found, for the stats JSON.
#[derive(Clone, Debug, serde::Serialize)]
pub struct PilotReport {
    pub target: f64,
    /// The knob and the value chosen (`None` for brute force, which is exact).
    pub knob: Option<&'static str>,
    pub value: Option<f64>,
    /// Mean relative error of the chosen value over the pilot pixels, and its 95%
    /// confidence interval.
    pub estimated_error: f64,
    pub ci95: [f64; 2],
    pub pixels: usize,
    /// Every pilot render: `[value, mean relative error]`.
    pub runs: Vec<[f64; 2]>,
    pub time_s: f64,
}

/// The pilot's gather points: one random pixel per 4×4 cell (every pixel when the image
/// has fewer than [`MIN_PIXELS`] cells' worth), as a one-row buffer, and those pixels.
pub fn pilot_buffer(g: &GatherBuffer, seed: u64) -> (GatherBuffer, Vec<usize>) {
    let (w, h) = (g.width, g.height);
    let cell = if w * h / 16 >= MIN_PIXELS { 4 } else { 1 };
    let mut pixels = Vec::new();
    for cy in (0..h).step_by(cell) {
        for cx in (0..w).step_by(cell) {
            let (cw, ch) = (cell.min(w - cx), cell.min(h - cy));
            let i = (cy / cell) * w.div_ceil(cell) + cx / cell;
            let mut rng = keyed_rng(seed, domain::SOLVER, i as u64 ^ 0x7a26_6574);
            let x = cx + ((rng.next_f32() * cw as f32) as usize).min(cw - 1);
            let y = cy + ((rng.next_f32() * ch as f32) as usize).min(ch - 1);
            pixels.push(y * w + x);
        }
    }
    let mut points = Vec::new();
    let mut pixel_start = vec![0u32];
    let mut emitted = Vec::new();
    for &p in &pixels {
        points.extend_from_slice(g.pixel_points(p));
        pixel_start.push(points.len() as u32);
        emitted.push(g.emitted[p]);
    }
    let buffer = GatherBuffer {
        width: pixels.len(),
        height: 1,
        spp: g.spp,
        points,
        pixel_start,
        emitted,
    };
    (buffer, pixels)
}

/// Chooses the knob of `settings` for `target` over `inputs` (see the module
/// documentation); returns the settings to render with and the pilot's report.
pub fn choose(
    inputs: &Inputs<'_>,
    settings: &dyn Settings,
    target: f64,
) -> Result<(Box<dyn Settings>, PilotReport), metrics::DiffError> {
    let t0 = Instant::now();
    let hidden = ProgressBar::hidden();
    let knob = settings
        .method()
        .knob
        .filter(|k| k.apply == Apply::Settings);
    let Some(knob) = knob else {
        // Brute force: the exact sum.
        let report = PilotReport {
            target,
            knob: None,
            value: None,
            estimated_error: 0.0,
            ci95: [0.0, 0.0],
            pixels: 0,
            runs: Vec::new(),
            time_s: 0.0,
        };
        return Ok((settings.boxed(), report));
    };
    let (pilot, pixels) = pilot_buffer(&inputs.gather, inputs.seed);
    let exact = crate::solver::brute::BruteForce::default();
    // Methods whose structures are global render the whole image, read at the pilot's
    // pixels; the others render the pilot's pixels alone (brute force's pixels do not
    // depend on each other, so the reference is the same either way).
    let whole = settings.global_structures();
    let render_at = |s: &dyn Settings| {
        let whole_image = inputs.frame(inputs.spot_mode(s), None, &hidden);
        if whole {
            let f = run(&whole_image, s).film;
            let px = pixels.iter().map(|&p| f.pixels[p]).collect();
            Film::from_pixels(pixels.len(), 1, px).unwrap_or_else(|| Film::new(1, 1))
        } else {
            let frame = Frame {
                gather: &pilot,
                ..whole_image
            };
            run(&frame, s).film
        }
    };
    let reference = run(
        &Frame {
            gather: &pilot,
            ..inputs.frame(SpotMode::Exact, None, &hidden)
        },
        &exact,
    )
    .film;
    let mut runs: Vec<[f64; 2]> = Vec::new();
    let mut measure = |v: f64| -> Result<(f64, Vec<f64>), metrics::DiffError> {
        let mut s = settings.boxed();
        s.set_knob(v);
        let f: Film = render_at(s.as_ref());
        let e = metrics::relative_errors(&f, &reference)?.0;
        let mean = e.iter().sum::<f64>() / e.len().max(1) as f64;
        runs.push([v, mean]);
        Ok((mean, e))
    };
    // Values in order of accuracy, extended beyond each end by the knob's own ratio.
    let d = knob.defaults;
    if d.is_empty() {
        return Ok((
            settings.boxed(),
            PilotReport {
                target,
                knob: Some(knob.name),
                value: None,
                estimated_error: f64::NAN,
                ci95: [f64::NAN; 2],
                pixels: 0,
                runs: Vec::new(),
                time_s: 0.0,
            },
        ));
    }
    let mut values: Vec<f64> = d.to_vec();
    if d.len() >= 2 {
        let (lo, hi) = (d[1] / d[0], d[d.len() - 1] / d[d.len() - 2]);
        let mut v = d[d.len() - 1];
        for _ in 0..MORE_STEPS {
            v *= hi;
            if (knob.valid)(v) {
                values.push(v);
            }
        }
        let mut v = d[0];
        let mut less = Vec::new();
        for _ in 0..3 {
            v /= lo;
            if (knob.valid)(v) {
                less.push(v);
            }
        }
        less.reverse();
        values.splice(0..0, less);
    }
    // The first value (from the least accurate of the defaults) that meets the target; a
    // default that meets it makes the search go back towards less accuracy.
    let start = values.iter().position(|&v| v == d[0]).unwrap_or(0);
    // A value meets the target within 3% (the pilot's own error is larger).
    let meets = 1.03 * target;
    let mut tried: Vec<(usize, f64, Vec<f64>)> = Vec::new();
    let mut i = start;
    let (mut met, mut missed) = (None, None);
    let (e0, p0) = measure(values[i])?;
    tried.push((i, e0, p0));
    if e0 <= meets {
        met = Some(tried.len() - 1);
        while i > 0 {
            i -= 1;
            let (e, p) = measure(values[i])?;
            tried.push((i, e, p));
            if e <= meets {
                met = Some(tried.len() - 1);
            } else {
                missed = Some(tried.len() - 1);
                break;
            }
        }
    } else {
        missed = Some(0);
        while i + 1 < values.len() {
            i += 1;
            let (e, p) = measure(values[i])?;
            tried.push((i, e, p));
            if e <= meets {
                met = Some(tried.len() - 1);
                break;
            }
            missed = Some(tried.len() - 1);
        }
    }
    // The most accurate value tried when none met the target.
    let best = met.unwrap_or_else(|| tried.len() - 1);
    let (mut value, mut errors) = (values[tried[best].0], tried[best].2.clone());
    if let (Some(m), Some(x)) = (met, missed) {
        // Interpolate between the closest value that met the target and the closest that
        // missed it, up to three times, keeping the last value that met it.
        let (mut vm, mut em) = (values[tried[m].0], tried[m].1);
        let (mut vx, mut ex) = (values[tried[x].0], tried[x].1);
        for _ in 0..3 {
            if !(em > 0.0 && ex > em && vm > 0.0 && vx > 0.0) || em >= 0.9 * target {
                break;
            }
            let f = (target.ln() - ex.ln()) / (em.ln() - ex.ln());
            let mut v = (vx.ln() + f * (vm.ln() - vx.ln())).exp();
            if !(knob.valid)(v) {
                v = v.round();
            }
            if !(knob.valid)(v) || v == vm || v == vx {
                break;
            }
            let (e, p) = measure(v)?;
            if e <= meets {
                (vm, em) = (v, e);
                (value, errors) = (v, p);
            } else {
                (vx, ex) = (v, e);
            }
        }
    }
    let mut chosen = settings.boxed();
    chosen.set_knob(value);
    let n = errors.len().max(1) as f64;
    let mean = errors.iter().sum::<f64>() / n;
    let var = errors.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / (n - 1.0).max(1.0);
    let half = 1.96 * (var / n).sqrt();
    let report = PilotReport {
        target,
        knob: Some(knob.name),
        value: Some(value),
        estimated_error: mean,
        ci95: [(mean - half).max(0.0), mean + half],
        pixels: pilot.width,
        runs,
        time_s: t0.elapsed().as_secs_f64(),
    };
    Ok((chosen, report))
}
