//! One worker thread against all of them (two on the development VM), per method, on the
//! same inputs; and whether the two images are bit-identical (they must be: random
//! streams are keyed by seed, pixel and index, never by the thread).

use super::{median, BenchScene, Options, Table};
use crate::solver::{self, Backend, Prepare};
use crate::visibility::BackendKind;
use indicatif::ProgressBar;

/// The section's Markdown, on the first scene.
pub fn section(scenes: &[BenchScene], opts: &Options, backend: BackendKind) -> String {
    let many = std::thread::available_parallelism()
        .map_or(2, |n| n.get())
        .max(2);
    let reps = if opts.quick { 1 } else { 3 };
    let mut t = Table::new(&[
        "scene",
        "method",
        "VPLs",
        "1 thread s",
        &format!("{many} threads s"),
        "speedup",
        "CPU s, 1 thread",
        &format!("CPU s, {many} threads"),
        &format!("CPU / ({many} × wall)"),
        "bit-identical",
    ]);
    let pb = ProgressBar::hidden();
    for s in scenes.iter().take(1) {
        let mut scene = s.scene.clone();
        scene.vpl.count = if opts.quick { 3000 } else { 10_000 };
        let mut how = Prepare::new(&scene);
        how.spp = 1;
        let Ok(inputs) = solver::prepare(&scene, Backend::Build(backend), how) else {
            continue;
        };
        let g = &inputs.gather;
        for method in [
            &crate::solver::brute::METHOD,
            &crate::solver::lightcuts::METHOD,
        ] {
            let time_with = |threads: usize| {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .ok()?;
                let cpu0 = super::cpu_seconds();
                let runs: Vec<_> = (0..reps)
                    .map(|_| {
                        pool.install(|| {
                            solver::solve(&inputs, (method.defaults)().as_ref(), None, &pb)
                        })
                    })
                    .collect();
                let cpu = match (cpu0, super::cpu_seconds()) {
                    (Some(a), Some(b)) => (b - a) / reps as f64,
                    _ => f64::NAN,
                };
                let secs = median(runs.iter().map(|r| r.time_s).collect());
                runs.into_iter().next().map(|r| (r.film, secs, cpu))
            };
            let (Some((f1, t1, c1)), Some((fn_, tn, cn))) = (time_with(1), time_with(many)) else {
                continue;
            };
            let same = f1
                .pixels
                .iter()
                .zip(&fn_.pixels)
                .all(|(a, b)| a.to_array().map(f32::to_bits) == b.to_array().map(f32::to_bits));
            t.row(&[
                format!("{} {}×{}", s.name, g.width, g.height),
                method.name.into(),
                format!("{}", inputs.lights.len()),
                format!("{t1:.3}"),
                format!("{tn:.3}"),
                format!("{:.2}×", t1 / tn),
                format!("{c1:.2}"),
                format!("{cn:.2}"),
                format!("{:.0}%", 100.0 * cn / (tn * many as f64)),
                if same { "yes".into() } else { "**no**".into() },
            ]);
        }
    }
    let mut text = format!(
        "### Threads\n\nSolver time with a pool of 1 and of {many} worker threads, medians of {reps}. CPU seconds are the process's per run (mean); \
         CPU / ({many} × wall) below 100% means the workers waited for cores (a machine shared with other work).\n\n"
    );
    text.push_str(&t.finish());
    text.push('\n');
    text
}
