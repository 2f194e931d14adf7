//! Visibility throughput of each backend: raw, inside the brute-force solver on the very
//! same rays, and what Lightcuts achieves on its own rays.
//!
//! Per scene the VPLs (1,000) and gather points are made once. For each backend the
//! brute-force solver renders the image (its shadow rays counted), and the same rays,
//! collected in the solver's order, are replayed through `occluded_batch` in batches of the
//! solver's size on all threads. Lightcuts' rays are others (a few per gather point, chosen
//! by its refinement), so its figure is its own rays over its solver time: visibility plus
//! the refinement work around it.

use super::{median, BenchScene, Options, Table};
use crate::solver::brute::BruteForce;
use crate::solver::{self, Backend, Frame, Prepare};
use crate::visibility::{self, BackendKind, Ray, Visibility};
use indicatif::ProgressBar;
use rayon::prelude::*;
use std::time::Instant;

/// Rays per second of `occluded_batch` over `rays` in batches of `batch` on all threads.
pub fn raw_throughput(vis: &dyn Visibility, rays: &[Ray], batch: usize) -> f64 {
    let t = Instant::now();
    let occluded: usize = rays
        .par_chunks(batch)
        .map_init(
            || vec![false; batch],
            |out, chunk| {
                let out = &mut out[..chunk.len()];
                vis.occluded_batch(chunk, out);
                out.iter().filter(|&&o| o).count()
            },
        )
        .sum();
    std::hint::black_box(occluded);
    rays.len() as f64 / t.elapsed().as_secs_f64()
}

/// The backends this build has, Embree first.
pub fn backends() -> Vec<BackendKind> {
    let mut kinds = vec![BackendKind::Bvh];
    if visibility::embree_available() {
        kinds.insert(0, BackendKind::Embree);
    }
    kinds
}

/// The section's Markdown.
pub fn section(scenes: &[BenchScene], opts: &Options) -> String {
    let reps = if opts.quick { 1 } else { 3 };
    let batch = BruteForce::default().batch;
    let mut t = Table::new(&[
        "scene",
        "size",
        "triangles",
        "backend",
        "build s",
        "rays",
        "raw Mrays/s",
        "in brute force Mrays/s",
        "brute/raw",
        "Lightcuts Mrays/s (own rays)",
    ]);
    let mut ratios = Vec::new();
    for s in scenes {
        let mut scene = s.scene.clone();
        scene.vpl.count = 1000;
        let kinds = backends();
        // The VPLs and gather points of the first backend, shared by all.
        let mut how = Prepare::new(&scene);
        how.spp = 1;
        let Ok(inputs) = solver::prepare(&scene, Backend::Build(kinds[0]), how) else {
            continue;
        };
        let g = &inputs.gather;
        let mut by_kind = Vec::new();
        for &kind in &kinds {
            let t0 = Instant::now();
            let Ok(vis) = visibility::build(kind, scene.geometry()) else {
                continue;
            };
            let build = t0.elapsed().as_secs_f64();
            let pb = ProgressBar::hidden();
            let brute = BruteForce::default();
            let frame = Frame {
                vis: vis.as_ref(),
                ..inputs.frame(inputs.spot_mode(&brute), None, &pb)
            };
            let rays = brute.collect_rays(&frame);
            let (mut raw, mut sol, mut lc) = (Vec::new(), Vec::new(), Vec::new());
            let mut solver_rays = 0;
            for _ in 0..reps {
                let run = |m: &crate::solver::Method| {
                    let settings = (m.defaults)();
                    let frame = Frame {
                        vis: vis.as_ref(),
                        ..inputs.frame(inputs.spot_mode(settings.as_ref()), None, &pb)
                    };
                    solver::run(&frame, settings.as_ref())
                };
                let r = run(&crate::solver::brute::METHOD);
                solver_rays = r.stats.shadow_rays;
                sol.push(r.stats.shadow_rays as f64 / r.time_s);
                raw.push(raw_throughput(vis.as_ref(), &rays, batch));
                let r = run(&crate::solver::lightcuts::METHOD);
                lc.push(r.stats.shadow_rays as f64 / r.time_s);
            }
            let same = solver_rays as usize == rays.len();
            let (raw, sol, lc) = (median(raw), median(sol), median(lc));
            t.row(&[
                s.name.into(),
                format!("{}×{}", g.width, g.height),
                format!("{}", scene.indices().len()),
                kind.name().into(),
                format!("{build:.3}"),
                format!("{}{}", rays.len(), if same { "" } else { " (≠ solver's)" }),
                format!("{:.2}", raw / 1e6),
                format!("{:.2}", sol / 1e6),
                format!("{:.0}%", 100.0 * sol / raw),
                format!("{:.2}", lc / 1e6),
            ]);
            by_kind.push((kind, raw, sol));
        }
        if let (Some(e), Some(b)) = (
            by_kind.iter().find(|k| k.0 == BackendKind::Embree),
            by_kind.iter().find(|k| k.0 == BackendKind::Bvh),
        ) {
            ratios.push(format!(
                "{}: Embree/obvhs {:.2}× raw, {:.2}× in brute force",
                s.name,
                e.1 / b.1,
                e.2 / b.2
            ));
        }
    }
    let mut out = format!(
        "### Visibility throughput\n\n1,000 VPLs; brute force's shadow rays replayed in batches of {batch} on all threads; medians of {reps}.\n\n"
    );
    out.push_str(&t.finish());
    if !ratios.is_empty() {
        out.push('\n');
        out.push_str(&ratios.join("; "));
        out.push_str(".\n");
    }
    if !visibility::embree_available() {
        out.push_str("\nBuilt without Embree: only the bvh backend is measured.\n");
    }
    out.push('\n');
    out
}
