//! Error against time per scene, and each method's speedup over brute force at equal error.
//!
//! A [`crate::sweep`] per scene: brute force over the VPL fraction (1/16, 1/4, 1/2, 1) and
//! Lightcuts over `--error` (0.05 … 0.005), against brute force over all VPLs. At a
//! Lightcuts point with mean relative error `e`, brute force matches `e` somewhere on its
//! own curve: where two brute-force runs with non-zero error bracket `e`, the time is
//! interpolated log-log ([`crate::sweep::time_at_error`]); where the bracket is the
//! zero-error reference (every VPL subset is worse than `e`, the usual case: a subset's
//! scaled-up VPLs make splotches), the speedup is given as the interval
//! `[t(largest subset with error > e), t(all VPLs)] / t(Lightcuts)`.

use super::{BenchScene, Options, Table};
use crate::solver::{self, Backend, Prepare};
use crate::sweep::{self, Metric, RunResult};
use crate::visibility::BackendKind;
use indicatif::ProgressBar;

/// Brute-force fractions and Lightcuts thresholds of the benchmark's sweeps.
const FRACTIONS: [f64; 4] = [1.0 / 16.0, 0.25, 0.5, 1.0];
const ERRORS: [f64; 4] = [0.05, 0.02, 0.01, 0.005];

/// Brute force's time at error `e`: interpolated, or a bracket `(lo, hi)`.
pub fn brute_time_at(results: &[RunResult], e: f64) -> (Option<f64>, f64, f64) {
    let metric = Metric::MeanRelError;
    let brute: Vec<&RunResult> = results
        .iter()
        .filter(|r| r.method == &crate::solver::brute::METHOD)
        .collect();
    let interp = sweep::time_at_error(results, &crate::solver::brute::METHOD, metric, e);
    // Fastest run at least as accurate, slowest run less accurate.
    let hi = brute
        .iter()
        .filter(|r| metric.of(&r.metrics) <= e)
        .map(|r| r.time_s)
        .fold(f64::INFINITY, f64::min);
    let lo = brute
        .iter()
        .filter(|r| metric.of(&r.metrics) > e)
        .map(|r| r.time_s)
        .fold(0.0, f64::max);
    (interp, lo, hi)
}

/// Mean HDR-ꟻLIP (Andersson et al. 2021) as a table cell, `n/a` in a build without ꟻLIP.
fn hdr_flip_text(m: &crate::film::metrics::DiffMetrics) -> String {
    m.hdr_flip
        .map_or_else(|| "n/a".into(), |v| format!("{v:.5}"))
}

/// The section's Markdown; per-scene CSV and plot under `opts.out` when set.
pub fn section(
    scenes: &[BenchScene],
    opts: &Options,
    backend: BackendKind,
) -> crate::util::error::Result<String> {
    let vpls = if opts.quick { 3000 } else { 10_000 };
    let mut runs: Vec<sweep::Run> = FRACTIONS
        .iter()
        .map(|&f| sweep::Run {
            method: &crate::solver::brute::METHOD,
            value: Some(f),
        })
        .collect();
    runs.extend(ERRORS.iter().map(|&e| sweep::Run {
        method: &crate::solver::lightcuts::METHOD,
        value: Some(e),
    }));
    let mut t = Table::new(&[
        "scene",
        "size",
        "VPLs",
        "Lightcuts `--error`",
        "mean rel. err",
        "p99 rel. err",
        "1 − SSIM",
        "HDR-ꟻLIP",
        "Lightcuts s",
        "brute force s (all VPLs)",
        "speedup vs exact",
        "speedup at equal error",
    ]);
    for s in scenes {
        let mut scene = s.scene.clone();
        scene.vpl.count = vpls;
        let mut how = Prepare::new(&scene);
        how.spp = 1;
        let inputs = solver::prepare(&scene, Backend::Build(backend), how)?;
        let (g, lights) = (&inputs.gather, &inputs.lights);
        let shared = sweep::Shared {
            inputs: &inputs,
            settings: &[],
        };
        let out = sweep::execute(
            &shared,
            &runs,
            None,
            1,
            Metric::MeanRelError,
            &ProgressBar::hidden(),
            |_, _| Ok(()),
        )?;
        if let Some(dir) = &opts.out {
            let d = dir.join(s.name);
            let (csv, png) = (d.join("results.csv"), d.join("error_vs_time.png"));
            let mut files = crate::output::Outputs::new();
            files.declare(&csv, crate::output::Kind::Csv)?;
            files.declare(&png, crate::output::Kind::Png)?;
            sweep::stage_csv(&mut files, &csv, &out.results)?;
            let series: Vec<crate::sweep::plot::Series> = [
                &crate::solver::brute::METHOD,
                &crate::solver::lightcuts::METHOD,
            ]
            .iter()
            .map(|&m| crate::sweep::plot::Series {
                label: format!(
                    "{m} (over {})",
                    m.knob.as_ref().map_or("default", |k| k.name)
                ),
                points: out
                    .results
                    .iter()
                    .filter(|r| r.method == m)
                    .map(|r| (r.time_s, r.metrics.mean_rel_error, r.pareto, r.value_text()))
                    .collect(),
            })
            .collect();
            let title = format!(
                "{}: {}x{}, {} VPLs, {}, {} threads",
                s.name,
                g.width,
                g.height,
                lights.len(),
                inputs.vis().name(),
                rayon::current_num_threads()
            );
            crate::sweep::plot::error_vs_time_png(
                &mut files,
                &png,
                &title,
                Metric::MeanRelError.label(),
                &series,
            )?;
            files.commit()?;
        }
        let exact = out
            .results
            .iter()
            .find(|r| r.method == &crate::solver::brute::METHOD && r.value == Some(1.0))
            .map_or(f64::NAN, |r| r.time_s);
        for r in out
            .results
            .iter()
            .filter(|r| r.method == &crate::solver::lightcuts::METHOD)
        {
            let e = r.metrics.mean_rel_error;
            let (interp, lo, hi) = brute_time_at(&out.results, e);
            let equal = match interp {
                Some(tb) => format!("{:.1}× (interpolated)", tb / r.time_s),
                None if hi.is_finite() => format!("{:.1}–{:.1}×", lo / r.time_s, hi / r.time_s),
                None => "n/a".into(),
            };
            t.row(&[
                s.name.into(),
                format!("{}×{}", g.width, g.height),
                format!("{}", lights.len()),
                r.value_text(),
                format!("{:.2}%", 100.0 * e),
                format!("{:.2}%", 100.0 * r.metrics.p99_rel_error),
                format!("{:.5}", 1.0 - r.metrics.ssim),
                hdr_flip_text(&r.metrics),
                format!("{:.3}", r.time_s),
                format!("{exact:.3}"),
                format!("{:.1}×", exact / r.time_s),
                equal,
            ]);
        }
        // The brute-force curve itself, for reading the bracket.
        let curve: Vec<String> = out
            .results
            .iter()
            .filter(|r| r.method == &crate::solver::brute::METHOD)
            .map(|r| {
                format!(
                    "{} → {:.2}%, 1 − SSIM {:.5}, HDR-ꟻLIP {} in {:.3} s",
                    r.value_text(),
                    100.0 * r.metrics.mean_rel_error,
                    1.0 - r.metrics.ssim,
                    hdr_flip_text(&r.metrics),
                    r.time_s
                )
            })
            .collect();
        t.row(&[
            s.name.into(),
            String::new(),
            String::new(),
            format!("brute force, VPL fraction: {}", curve.join("; ")),
            String::new(),
            String::new(),
            String::new(),
            String::new(),
            String::new(),
            String::new(),
            String::new(),
            String::new(),
        ]);
    }
    let mut text = format!(
        "### Error against time, speedup at equal error\n\n{vpls} VPLs, 4 bounces, 1 spp, backend {backend}, one run each; times are the solver's (Lightcuts includes its tree build). \
         Reference: brute force over the same VPLs. Brute force at equal error: interpolated on its VPL-fraction curve, or bracketed (see `src/bench/accuracy.rs`).\n\n"
    );
    text.push_str(&t.finish());
    text.push('\n');
    Ok(text)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn r(method: &'static crate::solver::Method, t: f64, e: f64) -> RunResult {
        crate::sweep::test_result(method, t, e, None)
    }

    #[test]
    fn bracket_and_interpolation_by_hand() {
        let res = vec![
            r(&crate::solver::brute::METHOD, 1.0, 0.2),
            r(&crate::solver::brute::METHOD, 4.0, 0.05),
            r(&crate::solver::brute::METHOD, 8.0, 0.0),
            r(&crate::solver::lightcuts::METHOD, 0.5, 0.01),
        ];
        // 0.01 lies between 0.05 (4 s) and the zero-error reference (8 s).
        assert_eq!(brute_time_at(&res, 0.01), (None, 4.0, 8.0));
        // 0.1 is bracketed by two non-zero errors: log-log interpolation.
        let (interp, lo, hi) = brute_time_at(&res, 0.1);
        assert_eq!((lo, hi), (1.0, 4.0));
        let want = (1.0f64.ln()
            + (0.1f64.ln() - 0.2f64.ln()) / (0.05f64.ln() - 0.2f64.ln()) * 4.0f64.ln())
        .exp();
        assert!((interp.unwrap() - want).abs() < 1e-12);
    }
}
