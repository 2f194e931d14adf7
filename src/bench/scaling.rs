//! Lightcuts against brute force as the VPL count grows (10⁴ → 10⁶; 10³ → 10⁵ with
//! `--quick`), with peak memory per row.
//!
//! Brute force is expensive at 10⁶ lights, so it runs on an evenly spaced sample of pixels
//! within a shadow-ray budget (all pixels when the budget allows); its full-image time is
//! extrapolated by the pixel ratio (marked *), and Lightcuts' error is measured on the
//! sampled pixels. Peak memory is the process's peak resident set over the row (VPLs,
//! light trees, both renders), reset before each row where Linux allows
//! ([`crate::util::memory::reset_peak_rss`]); otherwise it is the peak so far.

use super::{current_rss, median, mib, peak_rss, reset_peak_rss, BenchScene, Options, Table};
use crate::film::metrics;
use crate::film::Film;
use crate::solver::{self, inputs::build_backend, Backend, Frame, Prepare, Solved};
use crate::visibility::BackendKind;
use indicatif::ProgressBar;

/// The section's Markdown, for the first Cornell box and the breakfast room when present.
pub fn section(scenes: &[BenchScene], opts: &Options, backend: BackendKind) -> String {
    let counts: &[usize] = if opts.quick {
        &[1_000, 10_000, 100_000]
    } else {
        &[10_000, 100_000, 1_000_000]
    };
    let reps = if opts.quick { 1 } else { 3 };
    let budget = if opts.quick { 1e8 } else { 4e8 };
    let mut t = Table::new(&[
        "scene",
        "size",
        "VPLs",
        "tree build s",
        "Lightcuts s",
        "cuts s (no build)",
        "avg cut",
        "cut / VPLs",
        "mean rel. err",
        "p99 rel. err",
        "brute force s",
        "speedup",
        "speedup (no build)",
        "peak MiB (at row start)",
    ]);
    let mut ratios = Vec::new();
    let pb = ProgressBar::hidden();
    for s in scenes
        .iter()
        .filter(|s| matches!(s.name, "cornell_mcguire" | "breakfast_room"))
    {
        let Ok(vis) = build_backend(&s.scene, backend) else {
            continue;
        };
        let mut prev: Option<(usize, f64, f64)> = None;
        for &n in counts {
            let reset = reset_peak_rss();
            let start = current_rss();
            let mut scene = s.scene.clone();
            scene.vpl.count = n;
            let mut how = Prepare::new(&scene);
            how.spp = 1;
            let Ok(inputs) = solver::prepare(&scene, Backend::Shared(vis.as_ref()), how) else {
                continue;
            };
            let (g, lights) = (&inputs.gather, &inputs.lights);
            let npx = g.pixels();
            let lightcuts = (crate::solver::lightcuts::METHOD.defaults)();
            let lc: Vec<Solved> = (0..reps)
                .map(|_| solver::solve(&inputs, lightcuts.as_ref(), None, &pb))
                .collect();
            let lc_s = median(lc.iter().map(|r| r.time_s).collect());
            // The solver builds its trees inside the timed solve and reports how long
            // that took.
            let build_s = |r: &Solved| {
                r.stats
                    .extra
                    .get("tree_build_s")
                    .and_then(|v| v.as_f64())
                    .unwrap_or(f64::NAN)
            };
            let tree_s = median(lc.iter().map(build_s).collect());
            let cuts_s = median(lc.iter().map(|r| r.time_s - build_s(r)).collect());
            let (lc_film, lc_stats) = (&lc[0].film, &lc[0].stats);
            // Brute force on an evenly spaced pixel sample within the ray budget (about
            // 60% of the lights need a shadow ray at a typical gather point).
            let per_px = lights.len() as f64 * 0.6;
            let stride = ((npx as f64 * per_px / budget).ceil() as usize).max(1);
            let sample: Vec<usize> = (0..npx).step_by(stride).collect();
            let sub = g.subset(&sample);
            let brute = (crate::solver::brute::METHOD.defaults)();
            let frame = Frame {
                gather: &sub,
                ..inputs.frame(inputs.spot_mode(brute.as_ref()), None, &pb)
            };
            let Solved {
                film: bf,
                time_s: bs,
                ..
            } = solver::run(&frame, brute.as_ref());
            let brute_full = bs * npx as f64 / sample.len() as f64;
            let Some(lc_sub) = Film::from_pixels(
                sample.len(),
                1,
                sample.iter().map(|&p| lc_film.pixels[p]).collect(),
            ) else {
                continue;
            };
            let Ok(m) = metrics::diff(&lc_sub, &bf) else {
                continue;
            };
            let cut = lc_stats
                .extra
                .get("avg_cut_size")
                .and_then(|v| v.as_f64())
                .unwrap_or(f64::NAN);
            t.row(&[
                s.name.into(),
                format!("{}×{}", g.width, g.height),
                format!("{}", lights.len()),
                format!("{tree_s:.3}"),
                format!("{lc_s:.3}"),
                format!("{cuts_s:.3}"),
                format!("{cut:.0}"),
                format!("{:.3}%", 100.0 * cut / lights.len() as f64),
                format!("{:.2}%", 100.0 * m.mean_rel_error),
                format!("{:.2}%", 100.0 * m.p99_rel_error),
                format!("{brute_full:.2}{}", if stride > 1 { "*" } else { "" }),
                format!("{:.1}×", brute_full / lc_s),
                format!("{:.1}×", brute_full / cuts_s),
                format!(
                    "{} ({}){}",
                    mib(peak_rss()),
                    mib(start),
                    if reset { "" } else { ", cumulative" }
                ),
            ]);
            if let Some((pn, pt, pc)) = prev {
                ratios.push(format!(
                    "{} {pn}→{}: {:.2}× ({:.2}× without the tree build)",
                    s.name,
                    lights.len(),
                    lc_s / pt,
                    cuts_s / pc
                ));
            }
            prev = Some((lights.len(), lc_s, cuts_s));
        }
    }
    let mut text = format!(
        "### Scaling with the VPL count\n\nLightcuts `--error 0.02 --max-cut 1000`, 4 bounces, backend {backend}, medians of {reps}; \
         \"Lightcuts s\" includes the tree build, \"cuts s\" is the rest of the solve; \
         brute force on the same VPLs (* = on a pixel sample, time extrapolated; errors on the sampled pixels).\n\n"
    );
    text.push_str(&t.finish());
    if !ratios.is_empty() {
        text.push_str(&format!(
            "\nLightcuts time per 10× lights: {}.\n",
            ratios.join(", ")
        ));
    }
    text.push('\n');
    text
}
