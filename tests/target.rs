//! `--target-error`: the pilot's choice renders an image whose error against the exact sum
//! on the same VPLs is the target, within the pilot's confidence interval and a margin.

use crate::common::*;
use manylight::film::metrics;
use manylight::solver::METHODS;

#[test]
fn the_chosen_knob_meets_the_target_for_every_method() {
    let p = Prepared::cornell(48, 1500);
    let g = p.inputs(1);
    let exact = p.exact(&g);
    let target = 0.02;
    for m in METHODS {
        let base = (m.defaults)();
        let (chosen, report) =
            manylight::render::target::choose(&g, base.as_ref(), target).expect("pilot");
        let f = p.solve(&g, chosen.as_ref());
        let achieved = metrics::diff(&f, &exact).expect("size").mean_rel_error;
        eprintln!(
            "{m}: {:?} = {:?}, estimate {:.4} [{:.4}, {:.4}], achieved {achieved:.4}",
            report.knob, report.value, report.estimated_error, report.ci95[0], report.ci95[1]
        );
        if m.name == "brute" {
            assert_eq!(report.knob, None);
            assert_eq!(achieved, 0.0);
            continue;
        }
        assert!(
            report.ci95[0] <= report.estimated_error && report.estimated_error <= report.ci95[1]
        );
        assert!(report.estimated_error <= 1.03 * target, "{m}: {report:?}");
        // The full image against the exact sum: at most the target and its interval's
        // half-width, with a margin for the 48² image's own sampling; and not far below
        // (the knob was not left at its most accurate value).
        let half = report.ci95[1] - report.estimated_error;
        assert!(achieved <= 1.25 * target + half, "{m}: achieved {achieved}");
        assert!(
            achieved >= 0.1 * target,
            "{m}: achieved {achieved}, far below the target"
        );
    }
}

#[test]
fn target_error_is_reported_and_bad_values_refused() {
    let dir = crate::common::scratch("target_error");
    let scene = repo().join("scenes/cornell_mcguire/scene.toml");
    let res = crate::common::manylight()
        .args(["render"])
        .arg(&scene)
        .args(["--width", "24", "--height", "24", "--vpls", "300", "-q"])
        .args([
            "--method",
            "lightcuts",
            "--target-error",
            "0.03",
            "--stats",
            "-",
        ])
        .arg("-o")
        .arg(dir.join("a.exr"))
        .run_ok();
    let stats: serde_json::Value = serde_json::from_slice(&res.stdout).expect("json");
    let t = &stats["target_error"];
    assert_eq!(t["knob"], "error");
    assert_eq!(t["target"], 0.03);
    let chosen = t["value"].as_f64().expect("value");
    assert_eq!(
        stats["settings"]["error"]
            .as_f64()
            .map(|e| (e - chosen).abs() < 1e-6),
        Some(true)
    );
    for bad in ["0", "1", "-0.1", "nan"] {
        let out = crate::common::manylight()
            .args(["render"])
            .arg(&scene)
            .args(["-q", "--target-error", bad, "-o"])
            .arg(dir.join("b.exr"))
            .output()
            .expect("run");
        assert_eq!(out.status.code(), Some(2), "--target-error {bad}");
    }
}
