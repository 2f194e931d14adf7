//! Error against time: every method over its accuracy knob, on identical inputs, measured
//! against one reference. The command line (`manylight sweep`) and the benchmark call this.
//!
//! One sweep shares the scene, the visibility backend, the VPLs and the gather points
//! between all runs, so a run's `time_s` is only what differs between methods: the solver
//! ([`crate::solver::run`]: preparation such as light-tree builds, plus the render). The
//! reference is a brute-force render over all VPLs, or an image the caller supplies.
//!
//! # Knobs
//!
//! Each method's line of the method table ([`crate::solver::Method::knob`]) names its
//! accuracy knob, the values a sweep visits by default and how a value is applied; a
//! method without a knob is run once with its settings.
//!
//! Brute force's knob is the fraction of the VPLs it sums ([`subsample`]): a stratified
//! subset, each kept light scaled up so that the estimate stays unbiased. This puts brute
//! force on the same error-against-time axes as the scalable methods, so their speedup can be
//! read "at equal error" (Walter et al. 2005 compare against brute force on the same lights,
//! which is the `vpl_fraction = 1` point).

pub mod plot;

use crate::film::metrics::{self, DiffMetrics};
use crate::film::{Film, FilmError};
use crate::light::LightSet;
use crate::solver::{Apply, Frame, Inputs, Method, Settings};
use indicatif::ProgressBar;
use std::path::Path;

/// A stratified subset of about `fraction` of the lights of each kind: every `k`-th light
/// (`k = round(1/fraction)`), intensity multiplied by `k`. A kind with fewer than `k` lights
/// is kept whole (exact analytic lights such as a sun stay exact). Lights are generated in
/// path order, so every `k`-th light is spread over the paths. `fraction ≥ 1` returns a copy.
pub fn subsample(lights: &LightSet, fraction: f64) -> LightSet {
    let k = (1.0 / fraction).round().max(1.0) as usize;
    fn pick<T: Copy>(v: &[T], k: usize, scale: impl Fn(T, f32) -> T) -> Vec<T> {
        if v.len() < k || k == 1 {
            return v.to_vec();
        }
        v.iter().step_by(k).map(|&l| scale(l, k as f32)).collect()
    }
    LightSet {
        omni: pick(&lights.omni, k, |mut l, s| {
            l.intensity *= s;
            l
        }),
        oriented: pick(&lights.oriented, k, |mut l, s| {
            l.intensity *= s;
            l
        }),
        directional: pick(&lights.directional, k, |mut l, s| {
            l.irradiance *= s;
            l
        }),
        paths: lights.paths,
    }
}

/// One planned run: a method and, where it has a knob, a value.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Run {
    pub method: &'static Method,
    pub value: Option<f64>,
}

/// The runs of a sweep over `methods`, each over `values` for it when given, else its
/// knob's defaults. Errors name the method and the bad value.
pub fn plan(
    methods: &[&'static Method],
    values: &[(&'static Method, Vec<f64>)],
) -> Result<Vec<Run>, String> {
    let mut runs = Vec::new();
    for &m in methods {
        let given = values
            .iter()
            .find(|(k, _)| *k == m)
            .map(|(_, v)| v.as_slice());
        match &m.knob {
            Some(k) => {
                let vals = given.unwrap_or(k.defaults);
                for &v in vals {
                    if !(k.valid)(v) {
                        return Err(format!("{m}: {} = {v} must be {}", k.name, k.rule));
                    }
                    runs.push(Run {
                        method: m,
                        value: Some(v),
                    });
                }
            }
            None if given.is_some() => return Err(format!("{m} has no accuracy knob to sweep")),
            None => runs.push(Run {
                method: m,
                value: None,
            }),
        }
    }
    Ok(runs)
}

/// The measured result of one run.
#[derive(Clone, Debug)]
pub struct RunResult {
    pub method: &'static Method,
    /// Knob name, or `default` for a method without one.
    pub parameter_name: &'static str,
    pub value: Option<f64>,
    /// Median solver seconds over the repetitions.
    pub time_s: f64,
    pub shadow_rays: u64,
    pub light_evals: u64,
    pub vpls: usize,
    pub metrics: DiffMetrics,
    /// On the Pareto front of (time, plotted error) over all runs; see [`mark_pareto`].
    pub pareto: bool,
}

impl RunResult {
    /// `0.02`, `0.0625`, or `default`.
    pub fn value_text(&self) -> String {
        value_text(self.value)
    }
}

fn value_text(value: Option<f64>) -> String {
    value.map_or("default".into(), |v| format!("{v}"))
}

/// Where `sweep --images` writes the image of `method` at knob `value`, under `dir`.
pub fn image_path(dir: &Path, method: &Method, value: Option<f64>) -> std::path::PathBuf {
    dir.join(format!("{method}_{}.exr", value_text(value)))
}

/// The error a sweep plots and ranks by.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Metric {
    /// Mean per-pixel relative error (`diff`'s `mean_rel_error`).
    MeanRelError,
    /// Mean squared per-pixel relative error.
    RelMse,
    /// RMS difference over RMS reference.
    RelRmse,
    /// 99th percentile of the per-pixel relative error.
    P99RelError,
    /// `1 − SSIM` of the tone-mapped luminance (perceptual).
    OneMinusSsim,
    /// Mean LDR-ꟻLIP of the displayed images (perceptual; Andersson et al. 2020).
    Flip,
    /// Mean HDR-ꟻLIP over the reference's exposure range (perceptual; Andersson et al. 2021).
    HdrFlip,
}

impl Metric {
    pub fn of(self, m: &DiffMetrics) -> f64 {
        match self {
            Metric::MeanRelError => m.mean_rel_error,
            Metric::RelMse => m.rel_mse,
            Metric::RelRmse => m.rel_rmse,
            Metric::P99RelError => m.p99_rel_error,
            Metric::OneMinusSsim => 1.0 - m.ssim,
            Metric::Flip => m.flip.unwrap_or(f64::NAN),
            Metric::HdrFlip => m.hdr_flip.unwrap_or(f64::NAN),
        }
    }

    /// Whether this build can compute the metric (ꟻLIP needs the `flip` feature).
    pub fn available(self) -> bool {
        !matches!(self, Metric::Flip | Metric::HdrFlip) || crate::film::flip::AVAILABLE
    }

    /// Axis label.
    pub fn label(self) -> &'static str {
        match self {
            Metric::MeanRelError => "mean relative error",
            Metric::RelMse => "relative MSE",
            Metric::RelRmse => "relative RMSE",
            Metric::P99RelError => "99th-percentile relative error",
            Metric::OneMinusSsim => "1 - SSIM",
            Metric::Flip => "mean FLIP",
            Metric::HdrFlip => "mean HDR-FLIP",
        }
    }
}

/// What every run of a sweep shares.
pub struct Shared<'a> {
    /// The scene's inputs (the same VPLs and gather points for every run).
    pub inputs: &'a Inputs<'a>,
    /// Each method's settings before its knob is applied (from its flags); a method not
    /// here starts from its defaults.
    pub settings: &'a [Box<dyn Settings>],
}

/// Renders one run (`repeat` times, median time); returns the first film and the result
/// with metrics against `reference` (against itself when `None`: the run *is* the
/// reference). Advances `progress` by the image's pixels per repetition.
pub fn measure(
    shared: &Shared<'_>,
    run: Run,
    reference: Option<&Film>,
    repeat: usize,
    progress: &ProgressBar,
) -> Result<(Film, RunResult), metrics::DiffError> {
    let inputs = shared.inputs;
    let mut settings = shared
        .settings
        .iter()
        .find(|s| s.method() == run.method)
        .map_or_else(|| (run.method.defaults)(), |s| s.boxed());
    let k = run.method.knob.as_ref();
    let subset;
    let mut lights = &inputs.lights;
    if let (Some(k), Some(v)) = (k, run.value) {
        match k.apply {
            Apply::Settings => settings.set_knob(v),
            Apply::LightFraction => {
                subset = subsample(&inputs.lights, v);
                lights = &subset;
            }
        }
    }
    let frame = Frame {
        lights,
        ..inputs.frame(inputs.spot_mode(settings.as_ref()), None, progress)
    };
    let mut times = Vec::new();
    let mut first = None;
    for _ in 0..repeat.max(1) {
        let solved = crate::solver::run(&frame, settings.as_ref());
        times.push(solved.time_s);
        first.get_or_insert((solved.film, solved.stats));
    }
    let (film, stats) = first.expect("at least one repetition");
    let m = metrics::diff(&film, reference.unwrap_or(&film))?;
    let result = RunResult {
        method: run.method,
        parameter_name: k.map_or("default", |k| k.name),
        value: run.value,
        time_s: crate::math::median(times),
        shadow_rays: stats.shadow_rays,
        light_evals: stats.light_evals,
        vpls: lights.len(),
        metrics: m,
        pareto: false,
    };
    Ok((film, result))
}

/// The run that renders the reference: brute force over all VPLs.
pub const REFERENCE_RUN: Run = Run {
    method: &crate::solver::brute::METHOD,
    value: Some(1.0),
};

/// What [`execute`] returns.
pub struct SweepOutput {
    /// The reference the runs were measured against (given, or rendered).
    pub reference: Film,
    /// Whether `reference` was rendered here ([`REFERENCE_RUN`]), rather than given.
    pub rendered_reference: bool,
    pub results: Vec<RunResult>,
}

/// Runs `runs` on `inputs` against `reference`, or, when `None`, against a brute-force
/// render over all VPLs made first; that render is reused as the result of a
/// [`REFERENCE_RUN`] in `runs` instead of being rendered twice. `each` sees every run's
/// film (e.g. to save it). Results are in the order of `runs`; Pareto flags by `metric`.
pub fn execute(
    inputs: &Shared<'_>,
    runs: &[Run],
    reference: Option<Film>,
    repeat: usize,
    metric: Metric,
    progress: &ProgressBar,
    mut each: impl FnMut(&RunResult, &Film) -> Result<(), FilmError>,
) -> Result<SweepOutput, crate::util::error::Error> {
    let diff_err =
        |e: metrics::DiffError| crate::util::error::Error::Usage(format!("reference: {e}"));
    let (reference, own) = match reference {
        Some(r) => (r, None),
        None => {
            progress.set_message("reference: brute force, all VPLs");
            let (film, res) =
                measure(inputs, REFERENCE_RUN, None, repeat, progress).map_err(diff_err)?;
            (film, Some(res))
        }
    };
    let rendered_reference = own.is_some();
    let mut results = Vec::with_capacity(runs.len());
    for &run in runs {
        if run == REFERENCE_RUN {
            if let Some(r) = &own {
                each(r, &reference)?;
                results.push(r.clone());
                continue;
            }
        }
        progress.set_message(format!(
            "{} {}",
            run.method,
            run.value.map_or("default".into(), |v| format!("{v}"))
        ));
        let (film, res) =
            measure(inputs, run, Some(&reference), repeat, progress).map_err(diff_err)?;
        each(&res, &film)?;
        results.push(res);
    }
    mark_pareto(&mut results, metric);
    Ok(SweepOutput {
        reference,
        rendered_reference,
        results,
    })
}

/// Progress-bar length of [`execute`]: pixels × repetitions × renders.
pub fn progress_len(pixels: usize, runs: &[Run], given_reference: bool, repeat: usize) -> u64 {
    let renders = runs
        .iter()
        .filter(|&&r| given_reference || r != REFERENCE_RUN)
        .count()
        + usize::from(!given_reference);
    (pixels * renders * repeat.max(1)) as u64
}

/// Marks the runs no other run beats in both time and `metric` (ties in one coordinate
/// need a strict win in the other).
pub fn mark_pareto(results: &mut [RunResult], metric: Metric) {
    let pts: Vec<(f64, f64)> = results
        .iter()
        .map(|r| (r.time_s, metric.of(&r.metrics)))
        .collect();
    for (i, r) in results.iter_mut().enumerate() {
        let (t, e) = pts[i];
        r.pareto = !pts
            .iter()
            .enumerate()
            .any(|(j, &(tj, ej))| j != i && tj <= t && ej <= e && (tj < t || ej < e));
    }
}

/// The CSV header of [`stage_csv`].
pub const CSV_HEADER: &str = "method,parameter_name,parameter,time_s,shadow_rays,light_evals,vpls,mean_rel_error,rel_mse,rel_rmse,rmse,p99_rel_error,max_rel_error,frac_above_2pct,ssim,flip,hdr_flip,pareto";

/// The results as CSV text: [`CSV_HEADER`], then one row per run. `flip` and `hdr_flip` are
/// empty in a build without ꟻLIP.
pub fn csv(results: &[RunResult]) -> String {
    let mut s = String::from(CSV_HEADER);
    s.push('\n');
    for r in results {
        let m = &r.metrics;
        s.push_str(&format!(
            "{},{},{},{:.6},{},{},{},{:.8e},{:.8e},{:.8e},{:.8e},{:.8e},{:.8e},{:.8e},{:.8},{},{},{}\n",
            r.method,
            r.parameter_name,
            r.value_text(),
            r.time_s,
            r.shadow_rays,
            r.light_evals,
            r.vpls,
            m.mean_rel_error,
            m.rel_mse,
            m.rel_rmse,
            m.rmse,
            m.p99_rel_error,
            m.max_rel_error,
            m.frac_above_2pct,
            m.ssim,
            flip_cell(m.flip),
            flip_cell(m.hdr_flip),
            r.pareto
        ));
    }
    s
}

/// A ꟻLIP score as a CSV cell: empty when not computed.
fn flip_cell(v: Option<f64>) -> String {
    v.map_or_else(String::new, |v| format!("{v:.8}"))
}

/// Stages [`csv`] at `path` in `out`.
pub fn stage_csv(
    out: &mut crate::output::Outputs,
    path: &Path,
    results: &[RunResult],
) -> Result<(), FilmError> {
    let text = csv(results);
    out.stage(path, |w| {
        std::io::Write::write_all(w, text.as_bytes()).map_err(Into::into)
    })
}

/// Time of `method` at error `target` on its own (time, error) curve, by linear
/// interpolation in log-log space between the two runs that bracket `target`; `None` when
/// the curve does not reach `target` (no extrapolation).
pub fn time_at_error(
    results: &[RunResult],
    method: &Method,
    metric: Metric,
    target: f64,
) -> Option<f64> {
    let mut pts: Vec<(f64, f64)> = results
        .iter()
        .filter(|r| r.method == method)
        .map(|r| (metric.of(&r.metrics), r.time_s))
        .filter(|&(e, t)| e > 0.0 && t > 0.0)
        .collect();
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    if target <= 0.0 {
        return None;
    }
    pts.windows(2).find_map(|w| {
        let ((e0, t0), (e1, t1)) = (w[0], w[1]);
        if e0 <= target && target <= e1 {
            if e1 == e0 {
                return Some(t0.min(t1));
            }
            let f = (target.ln() - e0.ln()) / (e1.ln() - e0.ln());
            Some((t0.ln() + f * (t1.ln() - t0.ln())).exp())
        } else {
            None
        }
    })
}

/// A result of `method` at `t` seconds and mean relative error `e` (every other metric
/// that of identical images), for tests of what reads results.
#[cfg(test)]
pub(crate) fn test_result(
    method: &'static Method,
    t: f64,
    e: f64,
    value: Option<f64>,
) -> RunResult {
    let f = Film::new(1, 1);
    let mut m = metrics::diff(&f, &f).expect("same size");
    m.mean_rel_error = e;
    RunResult {
        method,
        parameter_name: "x",
        value,
        time_s: t,
        shadow_rays: 0,
        light_evals: 0,
        vpls: 0,
        metrics: m,
        pareto: false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::light::{DirectionalVpl, OrientedVpl};
    use crate::solver::brute::METHOD as BRUTE;
    use crate::solver::lightcuts::METHOD as LIGHTCUTS;
    use glam::Vec3;

    fn result(method: &'static Method, t: f64, e: f64) -> RunResult {
        test_result(method, t, e, Some(e))
    }

    #[test]
    fn subsample_keeps_power_and_small_kinds() {
        let oriented: Vec<OrientedVpl> = (0..100)
            .map(|i| OrientedVpl {
                position: Vec3::splat(i as f32),
                normal: Vec3::Y,
                intensity: Vec3::splat(1.0),
            })
            .collect();
        let lights = LightSet {
            omni: vec![],
            oriented,
            directional: vec![DirectionalVpl {
                direction: -Vec3::Y,
                irradiance: Vec3::ONE,
            }],
            paths: 7,
        };
        let s = subsample(&lights, 0.25);
        assert_eq!(s.oriented.len(), 25);
        assert_eq!(s.oriented[1].position, Vec3::splat(4.0));
        assert_eq!(s.directional, lights.directional, "single sun kept exact");
        assert!((s.finite_power() - lights.finite_power()).length() < 1e-9);
        assert_eq!(subsample(&lights, 1.0), lights);
    }

    #[test]
    fn plan_uses_defaults_and_checks_values() {
        let p = plan(&[&BRUTE, &LIGHTCUTS], &[]).unwrap();
        assert_eq!(p.len(), 4 + 5);
        let p = plan(&[&LIGHTCUTS], &[(&LIGHTCUTS, vec![0.03])]).unwrap();
        assert_eq!(
            p,
            vec![Run {
                method: &LIGHTCUTS,
                value: Some(0.03)
            }]
        );
        let err = plan(&[&LIGHTCUTS], &[(&LIGHTCUTS, vec![-1.0])]).unwrap_err();
        assert!(err.contains("error = -1"), "{err}");
        assert!(plan(&[&BRUTE], &[(&BRUTE, vec![2.0])]).is_err());
    }

    #[test]
    fn every_knob_accepts_its_defaults() {
        for m in crate::solver::METHODS {
            if let Some(k) = &m.knob {
                assert!(k.defaults.iter().all(|&v| (k.valid)(v)), "{m}");
            }
        }
    }

    #[test]
    fn pareto_front_by_hand() {
        // (time, error): A (1, 0.1), B (2, 0.05), C (3, 0.08) dominated by B, D (4, 0.01).
        let mut r = vec![
            result(&LIGHTCUTS, 1.0, 0.1),
            result(&LIGHTCUTS, 2.0, 0.05),
            result(&BRUTE, 3.0, 0.08),
            result(&BRUTE, 4.0, 0.01),
        ];
        mark_pareto(&mut r, Metric::MeanRelError);
        let flags: Vec<bool> = r.iter().map(|r| r.pareto).collect();
        assert_eq!(flags, [true, true, false, true]);
    }

    #[test]
    fn time_at_error_interpolates_log_log() {
        let r = vec![result(&BRUTE, 1.0, 0.1), result(&BRUTE, 100.0, 0.001)];
        // Halfway in log error (0.01) is halfway in log time (10).
        let t = time_at_error(&r, &BRUTE, Metric::MeanRelError, 0.01).unwrap();
        assert!((t - 10.0).abs() < 1e-9, "{t}");
        assert!(time_at_error(&r, &BRUTE, Metric::MeanRelError, 0.5).is_none());
        assert!(time_at_error(&r, &LIGHTCUTS, Metric::MeanRelError, 0.01).is_none());
    }

    #[test]
    fn csv_has_header_and_one_row_per_run() {
        let r = vec![result(&LIGHTCUTS, 1.5, 0.02)];
        let text = csv(&r);
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 2);
        assert_eq!(lines[0].split(',').count(), lines[1].split(',').count());
        assert!(
            lines[1].starts_with("lightcuts,x,0.02,1.500000,"),
            "{}",
            lines[1]
        );
    }
}
