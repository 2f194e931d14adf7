//! Equal time against path tracing: every many-light method and the independent path
//! tracer ([`crate::reference`]) at the same wall-time budgets, all measured against one
//! high-spp path-traced reference per scene.
//!
//! Scenes: the breakfast room and Sponza as [`super::breakfast_room`] and [`super::sponza`]
//! write them (skipped, with a note, when absent), 320×180 (96×54 with `--quick`), 5
//! bounces. Budgets: 5, 15 and 45 s
//! (0.5 and 1.5 s with `--quick`).
//!
//! **What is timed.** Everything a render does after the scene is loaded and the
//! visibility backend built (both shared by all runs): for a many-light method the VPLs,
//! the gather points and the solver (light trees, matrix rows, …); for the path tracer
//! its render. Each contender has one *scale* `s` that its settings grow with
//! ([`Entry::plan`] from the method's [`Contender`]: spp, VPL count, columns or samples); a pilot at a quarter of a
//! first guess measures the cost, and each budget's scale is read off a power law
//! `t = a·s^β` through the two nearest measured runs (β = 1 with one run). A run more
//! than 1.6× off a budget of at most 15 s is repeated once at the corrected scale; the
//! table gives every run's actual time and the load average beside it. A run's error is
//! compared with the path tracer's at the run's own time ([`error_at`]), not at its budget.
//!
//! **Reference.** The path tracer at `N` spp as two independent halves (seeds 1001 and
//! 1002, none of the contenders' seeds), `N` the largest power of two that a pilot
//! predicts to fit in 300 s (8 s with `--quick`). Written once as
//! `OUT/<scene>_reference.exr` and reused while its recorded size, bounces and spp match.
//! The halves also give the reference's own noise: `E‖A − B‖²/4` is the variance of their
//! mean per pixel, so `rel RMSE² − ‖A − B‖²/(4‖ref‖²)` (the "ref. noise removed" column)
//! estimates each run's error against the converged image.
//!
//! **Levers.** MDLC and reconstruction cuts take several samples per pixel for little
//! more than one (Walter et al. 2006; Walter et al. 2005, Sec. 5); one MDLC row clamps the
//! geometric term (its bias is in the mean column: the project has no compensation of the
//! clamped energy in the manner of Kollig & Keller 2004).

use super::{load_average, BenchScene, Options, Table};
use crate::film::{metrics, Film};
use crate::scene::{Overrides, Scene};
use crate::solver::{self, Backend, Prepare};
use crate::solver::{Contender, Grows, Method, Settings, METHODS};
use crate::visibility::{BackendKind, Visibility};
use indicatif::ProgressBar;
use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

/// Wall-time budgets in seconds.
pub const BUDGETS: [f64; 3] = [5.0, 15.0, 45.0];
const QUICK_BUDGETS: [f64; 2] = [0.5, 1.5];
/// Indirect bounces (as `[vpl] max_bounces`, which the path tracer follows too).
pub const BOUNCES: u32 = 5;
/// The reference's time budget, seconds.
const REFERENCE_S: f64 = 300.0;
const QUICK_REFERENCE_S: f64 = 8.0;
/// Seeds of the reference's halves and of every contender.
const REFERENCE_SEEDS: [u64; 2] = [1001, 1002];
const SEED: u64 = 1;

/// A row of the table: the path tracer, or a method's [`Contender`] (its line of the
/// method table says how its settings grow with the scale).
#[derive(Clone, Copy, Debug)]
pub enum Entry {
    /// The path tracer: `s` spp.
    PathTrace,
    Method(&'static Method, &'static Contender),
}

/// The path tracer's scale guessed for 5 s on two cores.
const PATH_TRACE_GUESS: f64 = 48.0;

/// Every row, in the table's order: the path tracer, then each method's contenders in
/// method-table order.
pub fn entries() -> Vec<Entry> {
    std::iter::once(Entry::PathTrace)
        .chain(
            METHODS
                .iter()
                .flat_map(|&m| m.contenders.iter().map(move |c| Entry::Method(m, c))),
        )
        .collect()
}

/// What one run renders.
pub struct Plan {
    pub spp: usize,
    /// VPL target (0 for the path tracer).
    pub vpls: usize,
    pub clamp: Option<f32>,
    /// The method's settings; `None` for the path tracer.
    pub settings: Option<Box<dyn Settings>>,
    /// The scale these settings amount to after rounding (for the next fit).
    pub scale: f64,
    /// The settings in a few words (table, CSV, plot labels).
    pub text: String,
}

impl Entry {
    /// The name in tables and files.
    pub fn label(self) -> String {
        match self {
            Entry::PathTrace => "pathtrace".into(),
            Entry::Method(m, c) if c.variant.is_empty() => m.name.into(),
            Entry::Method(m, c) => format!("{} {}", m.name, c.variant),
        }
    }

    /// The scale guessed for 5 s on two cores.
    pub fn guess(self) -> f64 {
        match self {
            Entry::PathTrace => PATH_TRACE_GUESS,
            Entry::Method(_, c) => c.guess,
        }
    }

    /// The settings at scale `s` ([`Contender`]).
    pub fn plan(self, s: f64) -> Plan {
        let s = s.max(1e-3);
        let round = |v: f64, min: usize| (v.round() as usize).max(min);
        let count = |n: usize| match n {
            1_000_000.. => format!("{}M", n as f64 / 1e6),
            10_000.. => format!("{}k", (n as f64 / 1e3).round()),
            _ => n.to_string(),
        };
        let c = match self {
            Entry::PathTrace => {
                let spp = round(s, 1);
                return Plan {
                    spp,
                    vpls: 0,
                    clamp: None,
                    settings: None,
                    scale: spp as f64,
                    text: format!("{spp} spp"),
                };
            }
            Entry::Method(_, c) => c,
        };
        let mut settings = (c.settings)();
        let (vpls, spp, scale, text) = match c.grows {
            Grows::Vpls => {
                let vpls = round(c.vpls as f64 * s, 100);
                let text = format!("{} VPLs, {} spp", count(vpls), c.spp);
                (vpls, c.spp, vpls as f64 / c.vpls as f64, text)
            }
            grows => {
                // VPLs below full scale; above it, samples per pixel or the knob.
                let vpls = round(c.vpls as f64 * s.min(1.0), 2000);
                let shrunk = vpls as f64 / c.vpls as f64;
                match grows {
                    Grows::Knob(at_one) => {
                        let v = round(at_one * s.max(1.0), at_one as usize);
                        settings.set_knob(v as f64);
                        let scale = if s < 1.0 { shrunk } else { v as f64 / at_one };
                        let knob = self.knob_name();
                        let text = format!("{} VPLs, {} spp, {v} {knob}", count(vpls), c.spp);
                        (vpls, c.spp, scale, text)
                    }
                    _ => {
                        let spp = round(c.spp as f64 * s.max(1.0), c.spp);
                        let scale = if s < 1.0 {
                            shrunk
                        } else {
                            spp as f64 / c.spp as f64
                        };
                        (vpls, spp, scale, format!("{} VPLs, {spp} spp", count(vpls)))
                    }
                }
            }
        };
        Plan {
            spp,
            vpls,
            clamp: c.clamp,
            settings: Some(settings),
            scale,
            text,
        }
    }

    fn knob_name(self) -> &'static str {
        match self {
            Entry::Method(m, _) => m.knob.map_or("", |k| k.name),
            Entry::PathTrace => "",
        }
    }
}

/// Renders `plan` of `scene` on `vis`: the film and the wall seconds after scene load and
/// backend build (see the module docs).
pub fn render(
    scene: &Scene,
    vis: &dyn Visibility,
    plan: &Plan,
) -> crate::util::error::Result<(Film, f64)> {
    let t = Instant::now();
    match &plan.settings {
        None => {
            let film = crate::reference::path_trace(scene, vis, plan.spp, SEED, &|_| {});
            Ok((film, t.elapsed().as_secs_f64()))
        }
        Some(settings) => {
            let mut sc = scene.clone();
            sc.vpl.count = plan.vpls;
            sc.vpl.clamp = plan.clamp;
            sc.vpl.seed = SEED;
            let mut how = Prepare::new(&sc);
            how.spp = plan.spp;
            how.methods = vec![settings.clone()];
            let inputs = solver::prepare(&sc, Backend::Shared(vis), how)?;
            let film = solver::solve(&inputs, settings.as_ref(), None, &ProgressBar::hidden()).film;
            Ok((film, t.elapsed().as_secs_f64()))
        }
    }
}

/// The scale expected to take `budget` seconds, from measured `(scale, seconds)` runs: a
/// power law through the two runs nearest the budget in log time (slope 1 with one run,
/// slopes kept in [0.3, 1.5]), the step at most 10× either way.
pub fn next_scale(runs: &[(f64, f64)], budget: f64) -> f64 {
    let mut pts: Vec<(f64, f64)> = runs
        .iter()
        .copied()
        .filter(|&(s, t)| s > 0.0 && t > 0.0)
        .collect();
    pts.sort_by(|a, b| {
        (a.1 / budget)
            .ln()
            .abs()
            .total_cmp(&(b.1 / budget).ln().abs())
    });
    let Some(&(s0, t0)) = pts.first() else {
        return 1.0;
    };
    let beta = match pts.get(1) {
        Some(&(s1, t1)) if (s1 / s0).ln().abs() > 1e-3 => {
            ((t1 / t0).ln() / (s1 / s0).ln()).clamp(0.3, 1.5)
        }
        _ => 1.0,
    };
    let step = (budget / t0).powf(1.0 / beta).clamp(0.1, 10.0);
    s0 * step
}

/// The error at wall time `t` on the curve through measured `(seconds, error)` runs:
/// interpolated in log–log between the two runs around `t`, and beyond the measured
/// times extrapolated from the nearest run at Monte Carlo's rate, error ∝ t^(−1/2).
/// `None` without runs.
pub fn error_at(runs: &[(f64, f64)], t: f64) -> Option<f64> {
    let mut pts: Vec<(f64, f64)> = runs
        .iter()
        .copied()
        .filter(|&(s, e)| s > 0.0 && e > 0.0)
        .collect();
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    let (first, last) = (*pts.first()?, *pts.last()?);
    let rate = |(s, e): (f64, f64)| e * (s / t).sqrt();
    if t <= first.0 {
        return Some(rate(first));
    }
    if t >= last.0 {
        return Some(rate(last));
    }
    let i = pts.iter().position(|p| p.0 >= t)?;
    let ((s0, e0), (s1, e1)) = (pts[i - 1], pts[i]);
    let f = (t / s0).ln() / (s1 / s0).ln();
    Some((e0.ln() + f * (e1 / e0).ln()).exp())
}

/// The reference of one scene.
pub struct Reference {
    pub film: Film,
    pub spp: usize,
    pub seconds: f64,
    /// `mean‖A − B‖² / (4·mean‖ref‖²)` of the two halves: the reference's own relative
    /// MSE.
    pub noise_rel_mse: f64,
    pub reused: bool,
}

const KEY: &str = "manylight.equal_time.key";

fn reference_key(name: &str, scene: &Scene, spp: usize) -> String {
    format!(
        "{name} {}x{} bounces {} spp {spp} seeds {:?}",
        scene.camera.width, scene.camera.height, scene.vpl.max_bounces, REFERENCE_SEEDS
    )
}

/// The scene's reference: read from `path` when it holds one of these settings, else
/// rendered (and written there when `path` is given).
pub fn reference(
    name: &str,
    scene: &Scene,
    vis: &dyn Visibility,
    path: Option<&Path>,
    budget_s: f64,
) -> crate::util::error::Result<Reference> {
    if let Some(p) = path.filter(|p| p.is_file()) {
        let meta = crate::film::read_exr_metadata(p)?;
        let get = |k: &str| meta.iter().find(|(a, _)| a == k).map(|(_, v)| v.clone());
        let spp: Option<usize> = get("manylight.spp").and_then(|v| v.parse().ok());
        if let Some(spp) = spp {
            if get(KEY).as_deref() == Some(reference_key(name, scene, spp).as_str()) {
                let film = crate::film::read_exr(p)?;
                let num = |k: &str| get(k).and_then(|v| v.parse::<f64>().ok());
                return Ok(Reference {
                    film,
                    spp,
                    seconds: num("manylight.time_s").unwrap_or(f64::NAN),
                    noise_rel_mse: num("manylight.equal_time.noise_rel_mse").unwrap_or(0.0),
                    reused: true,
                });
            }
        }
    }
    // A pilot for the cost of one sample per pixel.
    let t = Instant::now();
    let pilot_spp = 4;
    crate::reference::path_trace(scene, vis, pilot_spp, 999, &|_| {});
    let per_spp = t.elapsed().as_secs_f64() / pilot_spp as f64;
    let fit = (budget_s / per_spp.max(1e-9)).max(2.0);
    let spp = (1usize << (fit.log2().floor() as u32)).clamp(2, 1 << 16);
    let t = Instant::now();
    let a = crate::reference::path_trace(scene, vis, spp / 2, REFERENCE_SEEDS[0], &|_| {});
    let b = crate::reference::path_trace(scene, vis, spp / 2, REFERENCE_SEEDS[1], &|_| {});
    let seconds = t.elapsed().as_secs_f64();
    let (mut diff2, mut ref2) = (0.0f64, 0.0f64);
    let pixels = a
        .pixels
        .iter()
        .zip(&b.pixels)
        .map(|(&p, &q)| {
            let (p, q) = (p.as_dvec3(), q.as_dvec3());
            diff2 += (p - q).length_squared();
            let m = 0.5 * (p + q);
            ref2 += m.length_squared();
            m.as_vec3()
        })
        .collect();
    let film = Film::from_pixels(a.width, a.height, pixels).unwrap_or(a);
    let noise_rel_mse = if ref2 > 0.0 {
        diff2 / (4.0 * ref2)
    } else {
        0.0
    };
    if let Some(p) = path {
        let meta = vec![
            ("manylight.method".to_string(), "pathtrace".to_string()),
            ("manylight.spp".to_string(), spp.to_string()),
            ("manylight.time_s".to_string(), format!("{seconds:.3}")),
            (
                "manylight.equal_time.noise_rel_mse".to_string(),
                format!("{noise_rel_mse:e}"),
            ),
            (KEY.to_string(), reference_key(name, scene, spp)),
        ];
        let mut files = crate::output::Outputs::new();
        files.declare(p, crate::output::Kind::Exr)?;
        crate::film::stage_exr(&mut files, p, &film, &meta)?;
        files.commit()?;
    }
    Ok(Reference {
        film,
        spp,
        seconds,
        noise_rel_mse,
        reused: false,
    })
}

/// One measured run.
pub struct Row {
    pub scene: &'static str,
    pub contender: String,
    pub budget_s: f64,
    pub settings: String,
    pub time_s: f64,
    pub load: String,
    pub metrics: metrics::DiffMetrics,
    /// `rel_rmse` with the reference's own noise taken out (0 when below it).
    pub rel_rmse_clean: f64,
    /// Relative difference of the mean luminance from the reference's.
    pub mean_bias: f64,
}

fn luminance(c: [f64; 3]) -> f64 {
    0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]
}

/// The CSV header of [`csv`].
pub const CSV_HEADER: &str = "scene,method,budget_s,settings,time_s,load_1min,rel_rmse,rel_rmse_ref_noise_removed,mean_rel_error,mean_bias,block8_mean_rel_error,one_minus_ssim";

/// The rows as CSV.
pub fn csv(rows: &[Row]) -> String {
    let mut s = format!("{CSV_HEADER}\n");
    for r in rows {
        let _ = writeln!(
            s,
            "{},{},{},\"{}\",{:.3},{},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6}",
            r.scene,
            r.contender,
            r.budget_s,
            r.settings,
            r.time_s,
            r.load.split_whitespace().next().unwrap_or("n/a"),
            r.metrics.rel_rmse,
            r.rel_rmse_clean,
            r.metrics.mean_rel_error,
            r.mean_bias,
            r.metrics.block8_mean_rel_error,
            1.0 - r.metrics.ssim,
        );
    }
    s
}

/// The scenes of this section at `w×h` and [`BOUNCES`]; notes for absent ones.
fn scenes(tmp: &Path, w: usize, h: usize, notes: &mut String) -> Vec<BenchScene> {
    let mut out = Vec::new();
    type Writer = fn(&Path) -> Option<std::path::PathBuf>;
    let list: [(&'static str, Writer, &str); 2] = [
        (
            "breakfast_room",
            super::breakfast_room,
            "../shared/scenes/breakfast_room",
        ),
        ("sponza", super::sponza, "../shared/scenes/sponza_dabrovic"),
    ];
    for (name, write, dir) in list {
        let Some(path) = write(tmp) else {
            let _ = writeln!(
                notes,
                "- {name}: {dir} not found next to the checkout; skipped"
            );
            continue;
        };
        let ov = Overrides {
            width: Some(w),
            height: Some(h),
            bounces: Some(BOUNCES),
            ..Default::default()
        };
        match Scene::load(&path, &ov) {
            Ok(scene) => out.push(BenchScene { name, scene }),
            Err(e) => {
                let _ = writeln!(notes, "- {name}: cannot load: {e}; skipped");
            }
        }
    }
    out
}

/// The section's Markdown; CSV, plots, references and images under `opts.out` when set.
pub fn section(
    tmp: &Path,
    opts: &Options,
    backend: BackendKind,
) -> crate::util::error::Result<String> {
    let (w, h) = if opts.quick { (96, 54) } else { (320, 180) };
    let budgets: &[f64] = if opts.quick { &QUICK_BUDGETS } else { &BUDGETS };
    let ref_budget = if opts.quick {
        QUICK_REFERENCE_S
    } else {
        REFERENCE_S
    };
    let mut notes = String::new();
    let scenes = scenes(tmp, w, h, &mut notes);
    let mut text = format!(
        "### Equal time against path tracing\n\n{w}×{h}, {BOUNCES} bounces, backend {backend}, {} threads; budgets {budgets:?} s of wall time after scene load and backend build; one run per point (see `src/bench/equal_time.rs`).\n\n",
        rayon::current_num_threads()
    );
    if !notes.is_empty() {
        let _ = writeln!(text, "Scenes:\n{notes}");
    }
    if scenes.is_empty() {
        text.push_str("No scene of this section is present: nothing measured.\n\n");
        return Ok(text);
    }
    let mut rows: Vec<Row> = Vec::new();
    for s in &scenes {
        let vis = crate::solver::inputs::build_backend(&s.scene, backend)?;
        let ref_path = opts
            .out
            .as_ref()
            .map(|d| d.join(format!("{}_reference.exr", s.name)));
        let load_before = load_average();
        let r = reference(
            s.name,
            &s.scene,
            vis.as_ref(),
            ref_path.as_deref(),
            ref_budget,
        )?;
        let _ = writeln!(
            text,
            "**{}**: reference {} spp in {:.0} s ({}; load {load_before} before it), its own relative RMSE {:.4} (from its two halves).\n",
            s.name,
            r.spp,
            r.seconds,
            if r.reused { "reused from an earlier run" } else { "rendered now" },
            r.noise_rel_mse.sqrt()
        );
        let mut t = Table::new(&[
            "method",
            "budget s",
            "settings",
            "time s",
            "load",
            "rel. RMSE",
            "rel. RMSE, ref. noise removed",
            "vs path tracer at that time",
            "mean rel. err",
            "mean bias",
        ]);
        let first = rows.len();
        for c in entries() {
            let mut runs: Vec<(f64, f64)> = Vec::new();
            let pilot = c.plan(c.guess() * budgets[0] / BUDGETS[0] / 4.0);
            let (_, tp) = render(&s.scene, vis.as_ref(), &pilot)?;
            runs.push((pilot.scale, tp));
            for &b in budgets {
                let mut plan = c.plan(next_scale(&runs, b));
                let load = load_average();
                let (mut film, mut secs) = render(&s.scene, vis.as_ref(), &plan)?;
                runs.push((plan.scale, secs));
                if b <= 15.0 && !(b / 1.6..=b * 1.6).contains(&secs) {
                    let again = c.plan(next_scale(&runs, b));
                    if again.text != plan.text {
                        plan = again;
                        (film, secs) = render(&s.scene, vis.as_ref(), &plan)?;
                        runs.push((plan.scale, secs));
                    }
                }
                let m = metrics::diff(&film, &r.film)
                    .map_err(|e| crate::util::error::Error::Usage(format!("equal-time: {e}")))?;
                let clean = (m.rel_rmse.powi(2) - r.noise_rel_mse).max(0.0).sqrt();
                let bias = luminance(m.mean_rgb_a) / luminance(m.mean_rgb_b) - 1.0;
                if let Some(dir) = &opts.out {
                    let name =
                        format!("{}_{}_{b}s.exr", s.name, c.label().replace([' ', '-'], "_"));
                    let p = dir.join("images").join(name);
                    let mut files = crate::output::Outputs::new();
                    files.declare(&p, crate::output::Kind::Exr)?;
                    crate::film::stage_exr(&mut files, &p, &film, &[])?;
                    files.commit()?;
                }
                rows.push(Row {
                    scene: s.name,
                    contender: c.label(),
                    budget_s: b,
                    settings: plan.text.clone(),
                    time_s: secs,
                    load,
                    metrics: m,
                    rel_rmse_clean: clean,
                    mean_bias: bias,
                });
            }
        }
        let scene_rows = &rows[first..];
        let tracer: Vec<(f64, f64)> = scene_rows
            .iter()
            .filter(|r| r.contender == "pathtrace")
            .map(|r| (r.time_s, r.metrics.rel_rmse))
            .collect();
        // The path tracer's error at a run's own wall time: runs miss their budgets, and
        // only equal times compare.
        let pt_at = |t: f64| error_at(&tracer, t);
        for r in scene_rows {
            t.row(&[
                r.contender.clone(),
                format!("{}", r.budget_s),
                r.settings.clone(),
                format!("{:.1}", r.time_s),
                r.load.split_whitespace().next().unwrap_or("n/a").into(),
                format!("{:.4}", r.metrics.rel_rmse),
                format!("{:.4}", r.rel_rmse_clean),
                pt_at(r.time_s).map_or("n/a".into(), |p| format!("{:.2}×", r.metrics.rel_rmse / p)),
                format!("{:.4}", r.metrics.mean_rel_error),
                format!("{:+.2}%", 100.0 * r.mean_bias),
            ]);
        }
        text.push_str(&t.finish());
        // The goal, per budget: a many-light run below the path tracer's error at the
        // same wall time.
        let ratio = |r: &Row| pt_at(r.time_s).map(|p| r.metrics.rel_rmse / p);
        let verdict: Vec<String> = budgets
            .iter()
            .map(|&b| {
                let best = scene_rows
                    .iter()
                    .filter(|r| r.budget_s == b && r.contender != "pathtrace")
                    .filter_map(|r| ratio(r).map(|q| (r, q)))
                    .min_by(|x, y| x.1.total_cmp(&y.1));
                match best {
                    Some((x, q)) => format!(
                        "{b} s: best many-light run {} at {:.4} in {:.1} s, {q:.2}× the path tracer's error at that time ({})",
                        x.contender,
                        x.metrics.rel_rmse,
                        x.time_s,
                        if q < 1.0 { "below" } else { "not below" }
                    ),
                    None => format!("{b} s: n/a"),
                }
            })
            .collect();
        let _ = writeln!(text, "\n{}: {}.\n", s.name, verdict.join("; "));
        if let Some(dir) = &opts.out {
            let png = dir.join(format!("{}_equal_time.png", s.name));
            let mut files = crate::output::Outputs::new();
            files.declare(&png, crate::output::Kind::Png)?;
            // Runs no other run of the scene beats in both time and error.
            let pareto = |r: &Row| {
                !scene_rows.iter().any(|o| {
                    o.time_s <= r.time_s
                        && o.metrics.rel_rmse <= r.metrics.rel_rmse
                        && (o.time_s < r.time_s || o.metrics.rel_rmse < r.metrics.rel_rmse)
                })
            };
            let mut series: Vec<crate::sweep::plot::Series> = Vec::new();
            for c in entries() {
                let label = c.label();
                series.push(crate::sweep::plot::Series {
                    points: scene_rows
                        .iter()
                        .filter(|r| r.contender == label)
                        .map(|r| (r.time_s, r.metrics.rel_rmse, pareto(r), String::new()))
                        .collect(),
                    label,
                });
            }
            let title = format!(
                "{}: {w}x{h}, {BOUNCES} bounces, against {} spp path tracing",
                s.name, r.spp
            );
            crate::sweep::plot::error_vs_time_png_with(
                &mut files,
                &png,
                &title,
                "wall time after scene load",
                "relative RMSE",
                &series,
                plotters::chart::SeriesLabelPosition::UpperRight,
            )?;
            files.commit()?;
        }
    }
    if let Some(dir) = &opts.out {
        let p = dir.join("equal_time.csv");
        let mut files = crate::output::Outputs::new();
        files.declare(&p, crate::output::Kind::Csv)?;
        let body = csv(&rows);
        files.stage(&p, |w| {
            std::io::Write::write_all(w, body.as_bytes()).map_err(Into::into)
        })?;
        files.commit()?;
    }
    Ok(text)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scales_follow_a_power_law() {
        // One run: proportional.
        assert!((next_scale(&[(2.0, 1.0)], 5.0) - 10.0).abs() < 1e-9);
        // Two runs on t = s^0.5: the budget's scale on that curve.
        let runs = [(4.0, 2.0), (16.0, 4.0)];
        assert!((next_scale(&runs, 8.0) - 64.0).abs() < 1e-6);
        // Steps are bounded.
        assert!((next_scale(&[(1.0, 100.0)], 1.0) - 0.1).abs() < 1e-12);
        assert_eq!(next_scale(&[], 1.0), 1.0);
    }

    #[test]
    fn errors_compare_at_equal_time() {
        let runs = [(4.0, 0.2), (16.0, 0.1)];
        // On the runs, between them (log–log), and beyond them at t^(-1/2).
        assert!((error_at(&runs, 4.0).unwrap() - 0.2).abs() < 1e-12);
        assert!((error_at(&runs, 8.0).unwrap() - 0.2 / 2f64.sqrt()).abs() < 1e-12);
        assert!((error_at(&runs, 64.0).unwrap() - 0.05).abs() < 1e-12);
        assert!((error_at(&runs, 1.0).unwrap() - 0.4).abs() < 1e-12);
        assert_eq!(error_at(&[], 1.0), None);
    }

    #[test]
    fn plans_grow_with_the_scale() {
        for c in entries() {
            let (a, b) = (c.plan(c.guess()), c.plan(4.0 * c.guess()));
            assert!(b.scale > a.scale, "{}: {} vs {}", c.label(), a.text, b.text);
            assert!(a.spp >= 1 && b.spp >= a.spp);
            assert_eq!(a.settings.is_none(), matches!(c, Entry::PathTrace));
        }
        let find = |label: &str| {
            entries()
                .into_iter()
                .find(|e| e.label() == label)
                .expect(label)
        };
        let p = find("lightcuts --reconstruct").plan(2.0);
        assert_eq!(p.settings.unwrap().to_json()["reconstruct"]["spacing"], 8);
        let p = find("mrcs").plan(1.0);
        assert_eq!(p.settings.unwrap().to_json()["columns"], 300);
        assert_eq!(find("mdlc --clamp 10").plan(1.0).clamp, Some(10.0));
    }
}
