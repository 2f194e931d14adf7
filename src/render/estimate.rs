//! What a render will cost, measured before it runs, so that a batch job can ask for the
//! memory and time it needs (`render --estimate`).
//!
//! Memory: the estimate that `render` checks against the machine before it allocates
//! anything ([`RenderConfig::memory_estimate`]), and the peak resident set of the pilot below,
//! which runs every stage of the render and so holds what the render holds but its film.
//!
//! Time: a pilot runs every stage of the render ([`render::set_up`]) once, then the
//! solver twice — over no pixels, and over a band of the region's rows — and fits a cost
//! linear in the pixels shaded:
//!
//! `seconds = start + set_up + global + per_pixel × pixels`
//!
//! - `start`: scene loading and input digests, measured by the caller;
//! - `set_up`: backend build, VPLs (generated, or loaded from a preparation), gather
//!   points of the whole image, the `--target-error` pilot;
//! - `global`: the solver's work that does not depend on the pixels it shades (the light
//!   trees when not prepared, the matrix methods' rows and clustering), from the solve of
//!   no pixels;
//! - `per_pixel`: (the band's solve − `global`) ÷ the band's pixels, never negative.
//!
//! The band ([`pilot_rows`]) is a sixteenth of the region's rows from its middle, at least
//! 16 rows (the whole region when it has fewer, and then the figure is the region's own
//! time), starting on a multiple of 16 rows, so that the solvers' square pixel blocks (4,
//! 8 or 16 pixels wide) lie wholly inside it or outside. Shading cost varies across an
//! image: the figure is that of the band's content, and a batch request adds a safety
//! factor on top of it.

use crate::film::region::Region;
use crate::render::{self, RenderConfig};
use crate::scene::Scene;
use crate::solver;
use crate::util::error::Result;
use crate::util::memory;
use indicatif::ProgressBar;
use std::time::Instant;

/// A render's estimated memory and wall time.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Estimate {
    /// Bytes: the estimate `render` checks against the machine's memory.
    pub memory_bytes: u64,
    /// Its parts, largest first, as `[name, bytes]`.
    pub memory_parts: Vec<(String, u64)>,
    /// Bytes: the pilot's peak resident set size (`None` where the system does not tell).
    pub peak_rss_bytes: Option<u64>,
    /// Estimated wall-clock seconds of the render, with the pilot's thread count.
    pub seconds: f64,
    /// Pixels the render shades (its region's, or the image's).
    pub pixels: u64,
    /// Worker threads the pilot ran with.
    pub threads: usize,
    pub pilot: Pilot,
}

/// The pilot's measurements (seconds, wall clock).
#[derive(Clone, Debug, serde::Serialize)]
pub struct Pilot {
    /// The band of rows shaded, `[y0, y1)`.
    pub rows: [usize; 2],
    pub pixels: u64,
    pub start_s: f64,
    pub set_up_s: f64,
    pub global_s: f64,
    /// The solve of the band (including `global_s`'s work).
    pub solve_s: f64,
    pub per_pixel_s: f64,
}

/// The pilot band `[a, b)` of the rows `[y0, y1)` (see the module documentation).
pub fn pilot_rows(y0: usize, y1: usize) -> (usize, usize) {
    const ALIGN: usize = 16;
    let h = y1.saturating_sub(y0);
    let rows = h.div_ceil(16).next_multiple_of(ALIGN).max(ALIGN).min(h);
    let middle = y0 + (h - rows) / 2;
    // On a multiple of 16 when that stays inside the region.
    let a = (middle / ALIGN * ALIGN).max(y0).min(y1 - rows);
    (a, a + rows)
}

/// Measures a render of `scene` with `cfg` (see the module documentation); `start_s`:
/// the seconds already spent loading the scene and hashing the inputs. Refused, like the
/// render, when its memory estimate exceeds what the machine has.
pub fn measure(scene: &Scene, cfg: &RenderConfig, start_s: f64) -> Result<Estimate> {
    let e = cfg.memory_estimate(scene);
    let mut parts = e.parts.clone();
    parts.sort_by_key(|p| std::cmp::Reverse(p.1));
    let hidden = ProgressBar::hidden();
    let t = Instant::now();
    let s = render::set_up(scene, cfg, &hidden)?;
    let set_up_s = t.elapsed().as_secs_f64();
    let (w, h) = (scene.camera.width, scene.camera.height);
    let region = cfg.region.unwrap_or(Region {
        x0: 0,
        y0: 0,
        x1: w,
        y1: h,
    });
    let (a, b) = pilot_rows(region.y0, region.y1);
    let none = Region {
        y0: a,
        y1: a,
        ..region
    };
    let solve = |r| solver::solve(&s.inputs, s.settings.as_ref(), Some(r), &hidden).time_s;
    let global_s = solve(none);
    let band = Region {
        y0: a,
        y1: b,
        ..region
    };
    let solve_s = solve(band);
    let pilot_pixels = (band.width() * band.height()) as u64;
    let pixels = (region.width() * region.height()) as u64;
    let per_pixel_s = (solve_s - global_s).max(0.0) / pilot_pixels.max(1) as f64;
    Ok(Estimate {
        memory_bytes: e.total(),
        memory_parts: parts,
        peak_rss_bytes: memory::peak_rss(),
        seconds: start_s + set_up_s + global_s + per_pixel_s * pixels as f64,
        pixels,
        threads: rayon::current_num_threads(),
        pilot: Pilot {
            rows: [a, b],
            pixels: pilot_pixels,
            start_s,
            set_up_s,
            global_s,
            solve_s,
            per_pixel_s,
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pilot_band_is_a_sixteenth_from_the_middle_on_a_multiple_of_16() {
        // 1024 rows: 64 rows around the middle.
        assert_eq!(pilot_rows(0, 1024), (480, 544));
        // A part of 256 rows starting at 256: 16 rows, aligned.
        assert_eq!(pilot_rows(256, 512), (368, 384));
        // Fewer than 16 rows: the whole region.
        assert_eq!(pilot_rows(8, 16), (8, 16));
        // Alignment would leave the region: kept inside.
        assert_eq!(pilot_rows(10, 30), (10, 26));
        assert_eq!(pilot_rows(0, 17), (0, 16));
        // A band of a part of 100 rows at 3: 16 rows, on a multiple of 16 inside.
        let (a, b) = pilot_rows(3, 103);
        assert_eq!((a % 16, b - a), (0, 16));
        assert!(a >= 3 && b <= 103);
    }
}
