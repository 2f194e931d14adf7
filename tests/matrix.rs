//! Matrix methods (MRCS, LightSlice) against brute force on identical VPLs: unbiasedness
//! over many seeds, exactness at a full column budget, zero rows and columns, convergence,
//! determinism across thread counts, stats and bad flags.

use crate::common::*;
use glam::Vec3;
use indicatif::ProgressBar;
use manylight::film::{metrics, Film};
use manylight::light::{LightSet, OmniVpl};
use manylight::math::Rgb;
use manylight::scene::{Overrides, Scene};
use manylight::solver::cut::spot::SpotMode;
use manylight::solver::lightslice::{LightSlice, LightSliceSettings};
use manylight::solver::mrcs::{Mrcs, MrcsSettings};
use manylight::solver::{Frame, Inputs, Settings, Solver, SolverStats};
use manylight::visibility;

/// A closed box with an area light, a floating occluder (so visibility matters), a point
/// light and a directional light (the latter can never enter: its column is zero).
pub(crate) fn occluded_box(w: usize, h: usize) -> Scene {
    let mut b = closed_box(0.6, Rgb::splat(8.0), 0.3);
    let m = b.material(Rgb::splat(0.5), Rgb::ZERO);
    let p = |x: f32, y: f32, z: f32| Vec3::new(x, y, z);
    b.quad(
        p(-0.4, 0.2, -0.5),
        p(0.5, 0.2, -0.5),
        p(0.5, 0.2, 0.3),
        p(-0.4, 0.2, 0.3),
        m,
    );
    b.point(Vec3::new(0.6, -0.3, 0.4), Rgb::splat(0.5));
    b.directional(Vec3::new(0.2, -1.0, 0.1), Rgb::splat(3.0));
    b.build(
        camera(Vec3::new(0.0, 0.0, 0.95), Vec3::new(0.0, -0.3, -1.0), w, h),
        vpl(150, 2, 5),
    )
}

/// The inputs of `scene` on the fast backend with its generated VPLs, one gather point
/// per pixel (seed 1).
pub(crate) fn setup(scene: Scene) -> Prepared {
    Prepared::new(scene)
}

/// `solver` over `s` with `seed` (no spot lights in these scenes: the solver alone).
pub(crate) fn run(s: &Inputs<'_>, solver: &dyn Solver, seed: u64) -> (Film, SolverStats) {
    let pb = ProgressBar::hidden();
    let frame = Frame {
        seed,
        ..s.frame(SpotMode::Exact, None, &pb)
    };
    let mut film = Film::new(s.gather.width, s.gather.height);
    let stats = solver.render(&frame, &mut film);
    assert_eq!(
        film.count_nonfinite(),
        0,
        "{}: non-finite pixels",
        solver.name()
    );
    (film, stats)
}

pub(crate) fn brute(s: &Inputs<'_>) -> Film {
    run(s, &manylight::solver::brute::BruteForce::default(), 1).0
}

fn total(f: &Film) -> f64 {
    f.pixels
        .iter()
        .map(|p| f64::from(p.x) + f64::from(p.y) + f64::from(p.z))
        .sum()
}

/// Over `runs` seeds: the mean image total against brute force, with a tolerance of
/// 4.5 standard errors measured from the runs themselves; per pixel, at most 2% of the
/// pixels further than 4.5 standard errors from brute force.
pub(crate) fn assert_unbiased(s: &Inputs<'_>, solver: &dyn Solver, runs: u64) {
    let reference = brute(s);
    let b = total(&reference);
    let n = reference.pixels.len();
    let mut totals = Vec::new();
    let mut sum = vec![0.0f64; n];
    let mut sum2 = vec![0.0f64; n];
    for seed in 0..runs {
        let (f, _) = run(s, solver, 1000 + seed);
        totals.push(total(&f));
        for (i, p) in f.pixels.iter().enumerate() {
            let v = f64::from(p.x + p.y + p.z);
            sum[i] += v;
            sum2[i] += v * v;
        }
    }
    let k = runs as f64;
    let mean = totals.iter().sum::<f64>() / k;
    let var = totals.iter().map(|t| (t - mean) * (t - mean)).sum::<f64>() / (k - 1.0);
    let se = (var / k).sqrt();
    eprintln!(
        "{}: mean total {mean:.6} vs brute {b:.6} ({:+.3}%), per-run std {:.3}%, standard error {:.3}%",
        solver.name(),
        100.0 * (mean / b - 1.0),
        100.0 * var.sqrt() / b,
        100.0 * se / b
    );
    assert!(se > 0.0, "no variance: the test would not test anything");
    assert!(
        (mean - b).abs() <= 4.5 * se,
        "{}: mean {mean} vs brute force {b}: {:.2} standard errors",
        solver.name(),
        (mean - b).abs() / se
    );
    let mut far = 0;
    for (i, p) in reference.pixels.iter().enumerate() {
        let m = sum[i] / k;
        let v = ((sum2[i] / k - m * m).max(0.0) * k / (k - 1.0) / k).sqrt();
        let want = f64::from(p.x + p.y + p.z);
        if (m - want).abs() > 4.5 * v + 1e-5 * want.abs() {
            far += 1;
        }
    }
    assert!(
        far * 50 <= n,
        "{}: {far} of {n} pixels are more than 4.5 standard errors off",
        solver.name()
    );
}

/// With every gather point a row, the clustered columns are all the non-zero columns, so
/// the estimate is unbiased for the whole image; over 300 seeds the mean converges to
/// brute force within the measured standard error.
#[test]
fn mrcs_is_unbiased() {
    let p = setup(occluded_box(16, 16));
    let s = p.inputs(1);
    assert!(s.lights.len() > 100);
    let solver = Mrcs {
        settings: MrcsSettings {
            rows: 1000,
            columns: 12,
            ..Default::default()
        },
    };
    assert_unbiased(&s, &solver, 300);
}

/// LightSlice with a slice per gather point: unbiased likewise.
#[test]
fn lightslice_is_unbiased() {
    let p = setup(occluded_box(12, 12));
    let s = p.inputs(1);
    let solver = LightSlice {
        settings: LightSliceSettings {
            slices: 1000,
            neighbours: 4,
            global_columns: 4,
            columns: 12,
            ..Default::default()
        },
    };
    assert_unbiased(&s, &solver, 200);
}

fn assert_matches_brute(s: &Inputs<'_>, solver: &dyn Solver) {
    let reference = brute(s);
    let (f, stats) = run(s, solver, 7);
    for (a, b) in f.pixels.iter().zip(&reference.pixels) {
        for c in 0..3 {
            assert!(
                (a[c] - b[c]).abs() <= 1e-5 * b[c].abs() + 1e-30,
                "{}: {a:?} vs brute {b:?}",
                solver.name()
            );
        }
    }
    // The directional light never reaches the inside of the box: a zero column.
    assert!(stats.extra["zero_norm_columns"].as_u64().unwrap_or(0) >= 1);
}

/// A column budget of at least the number of lights makes every light its own cluster
/// (weight exactly 1): brute force up to f64 summation order.
#[test]
fn full_column_budget_equals_brute_force() {
    let p = setup(occluded_box(16, 12));
    let s = p.inputs(1);
    let mrcs = Mrcs {
        settings: MrcsSettings {
            rows: 1000,
            columns: 100_000,
            ..Default::default()
        },
    };
    assert_matches_brute(&s, &mrcs);
    let ls = LightSlice {
        settings: LightSliceSettings {
            slices: 1000,
            global_columns: 100_000,
            columns: 100_000,
            ..Default::default()
        },
    };
    assert_matches_brute(&s, &ls);
}

/// Every light behind every gather point: all rows and columns are zero; the image is
/// black, without NaN, and nothing is rendered.
#[test]
fn all_zero_matrix_renders_black() {
    let mut b = SceneBuilder::new();
    let m = b.material(Rgb::splat(0.7), Rgb::ZERO);
    let p = |x: f32, z: f32| Vec3::new(x, 0.0, z);
    b.quad(p(-2., -2.), p(-2., 2.), p(2., 2.), p(2., -2.), m);
    let scene = b.build(
        camera(Vec3::new(0.0, 2.0, 3.0), Vec3::ZERO, 16, 12),
        vpl(0, 0, 1),
    );
    let vis = visibility::build(fast_backend(), scene.geometry()).expect("backend");
    let lights = LightSet {
        omni: (0..50)
            .map(|i| OmniVpl {
                position: Vec3::new(i as f32 * 0.01, -1.0, 0.0),
                intensity: Rgb::ONE,
            })
            .collect(),
        ..Default::default()
    };
    let s = inputs(&scene, vis.as_ref(), lights, 1, 1);
    for solver in [
        &Mrcs::default() as &dyn Solver,
        &LightSlice::default() as &dyn Solver,
    ] {
        let (f, stats) = run(&s, solver, 3);
        assert!(f.pixels.iter().all(|p| *p == Rgb::ZERO));
        assert_eq!(stats.extra["zero_norm_columns"].as_u64(), Some(50));
        assert_eq!(stats.extra["column_phase"]["shadow_rays"].as_u64(), Some(0));
    }
}

/// On the Cornell box the error against brute force falls as the column budget grows,
/// and the default budget is within a few percent.
#[test]
fn error_falls_with_the_column_budget() {
    let ov = Overrides {
        vpls: Some(3000),
        bounces: Some(3),
        width: Some(32),
        height: Some(32),
        ..Default::default()
    };
    let scene = Scene::load(&repo().join("scenes/cornell_mcguire/scene.toml"), &ov).expect("scene");
    let p = setup(scene);
    let s = p.inputs(1);
    let reference = brute(&s);
    for kind in [&MRCS, &LIGHTSLICE] {
        let mut errors = Vec::new();
        for columns in [20, 200, 1500] {
            // The knob sets the columns (and LightSlice's global columns to a third).
            let mut settings: Box<dyn Settings> = match kind.name {
                "lightslice" => Box::new(LightSliceSettings {
                    slices: 64,
                    ..Default::default()
                }),
                _ => (kind.defaults)(),
            };
            settings.set_knob(columns as f64);
            let f = solve(&s, settings.as_ref()).film;
            let m = metrics::diff(&f, &reference).expect("same size");
            eprintln!(
                "{kind} columns {columns}: mean rel error {:.4}",
                m.mean_rel_error
            );
            errors.push(m.mean_rel_error);
        }
        assert!(
            errors[2] < errors[0] && errors[1] < errors[0],
            "{kind}: {errors:?}"
        );
        assert!(errors[2] < 0.05, "{kind}: {errors:?}");
    }
}

/// Bit-identical images for 1 and 2 threads; the stats name rows, columns, slices,
/// clustering time and per-phase backend calls.
#[test]
fn matrix_methods_are_deterministic_and_report_stats() {
    let dir = scratch("matrix_cli");
    let scene = repo().join("scenes/cornell_mcguire/scene.toml");
    for (method, extra) in [
        ("mrcs", &["--rows", "60", "--columns", "150"][..]),
        (
            "lightslice",
            &["--slices", "40", "--columns", "150", "--neighbours", "4"][..],
        ),
    ] {
        let run = |threads: &str| {
            let out = dir.join(format!("{method}_{threads}.exr"));
            let stats = dir.join(format!("{method}_{threads}.json"));
            manylight()
                .args(["--threads", threads, "render"])
                .arg(&scene)
                .args(["--method", method, "--width", "32", "--height", "24"])
                .args(["--vpls", "2000", "-q"])
                .args(extra)
                .arg("--out")
                .arg(&out)
                .arg("--stats")
                .arg(&stats)
                .run_ok();
            let f = manylight::film::read_exr(&out).expect("read");
            let j: serde_json::Value =
                serde_json::from_slice(&std::fs::read(&stats).expect("stats")).expect("json");
            (f, j)
        };
        let ((a, ja), _) = cli_same_on_one_and_two_threads(method, run);
        assert!(a.mean().x > 0.0);
        for key in ["rows", "columns", "clustering_s", "zero_norm_columns"] {
            assert!(ja.get(key).is_some(), "{method}: stats lack {key}");
        }
        for phase in ["row_phase", "column_phase"] {
            let p = &ja[phase];
            let (rays, calls) = (p["shadow_rays"].as_u64(), p["backend_calls"].as_u64());
            assert!(rays > Some(0) && calls > Some(0), "{method} {phase}: {p}");
            assert!(p["rays_per_call"].as_f64() > Some(50.0), "{method}: {p}");
        }
        if method == "lightslice" {
            assert_eq!(ja["slices"].as_u64(), Some(40));
        } else {
            assert_eq!(ja["rows"].as_u64(), Some(60));
        }
    }
}

/// Bad counts are usage errors: exit code 2, one line, no output.
#[test]
fn bad_matrix_flags_are_usage_errors() {
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("matrix_flags");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch");
    let scene = repo().join("scenes/cornell_mcguire/scene.toml");
    for flags in [
        &["--rows", "0"][..],
        &["--columns", "0"][..],
        &["--slices", "0"][..],
        &["--neighbours", "0"][..],
        &["--columns", "10", "--global-columns", "20"][..],
        &["--rows", "-3"][..],
        &["--defensive", "-1"][..],
        &["--defensive", "nan"][..],
        &["--defensive", "1e30"][..],
    ] {
        let out = dir.join("x.exr");
        // LightSlice's own flags with LightSlice, so that their values are what is refused.
        let own = [
            "--slices",
            "--neighbours",
            "--global-columns",
            "--defensive",
        ];
        let method = if flags.iter().any(|f| own.contains(f)) {
            "lightslice"
        } else {
            "mrcs"
        };
        let res = manylight()
            .arg("render")
            .arg(&scene)
            .args(["--method", method, "--width", "8", "--height", "8"])
            .args(flags)
            .arg("--out")
            .arg(&out)
            .output()
            .expect("run");
        assert_eq!(res.status.code(), Some(2), "{flags:?}");
        let err = String::from_utf8_lossy(&res.stderr);
        assert!(!err.contains("panicked"), "{flags:?}: {err}");
        assert!(!err.contains("is a flag of"), "{flags:?}: {err}");
        assert!(!out.exists(), "{flags:?}: output written");
    }
}
