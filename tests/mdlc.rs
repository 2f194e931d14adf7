//! Multidimensional Lightcuts: convergence to brute force as `--error` → 0 with
//! anti-aliasing and depth of field, agreement with per-sample Lightcuts on identical VPLs
//! and gather points at far fewer shadow rays, stats, and bit-identical images for 1 and
//! 2 threads. (Every hard case and the part split also run mdlc: `hard_cases`, `parts`.)

use crate::common::*;
use crate::common::{manylight, scratch};
use manylight::film::{metrics, Film};
use manylight::light::{self, LightSet};
use manylight::scene::{Overrides, Scene};
use manylight::solver::brute::BruteForce;
use manylight::solver::lightcuts::LightcutsSettings;
use manylight::solver::mdlc::MdlcSettings;
use manylight::solver::{Inputs, Settings, Solved, SolverStats};
use manylight::visibility::{self, Visibility};

/// The Cornell box at `w`², with a thin lens (depth of field) and `vpls` VPLs.
fn dof_cornell(w: usize, vpls: usize) -> (Scene, Box<dyn Visibility>, LightSet) {
    let ov = Overrides {
        vpls: Some(vpls),
        width: Some(w),
        height: Some(w),
        ..Default::default()
    };
    let mut scene =
        Scene::load(&repo().join("scenes/cornell_mcguire/scene.toml"), &ov).expect("scene");
    scene.camera = scene.camera.with_lens(0.08, 5.8);
    let vis = visibility::build(fast_backend(), scene.geometry()).expect("backend");
    let (set, _) = light::generate(&scene, vis.as_ref());
    (scene, vis, set)
}

fn run(inputs: &Inputs<'_>, settings: &dyn Settings) -> (Film, SolverStats) {
    let method = settings.method();
    let Solved {
        film: f, stats: s, ..
    } = solve(inputs, settings);
    assert_eq!(f.count_nonfinite(), 0, "{method}: non-finite pixels");
    assert!(
        f.pixels.iter().all(|p| p.min_element() >= 0.0),
        "{method}: negative"
    );
    (f, s)
}

fn mdlc(error: f32, max_cut: u32) -> MdlcSettings {
    MdlcSettings {
        error,
        max_cut,
        ..Default::default()
    }
}

/// As the threshold goes to 0 the image converges to brute force on the same VPLs and
/// gather points (4 spp through a lens); at the paper's 2% threshold (the default,
/// [`manylight::solver::mdlc::MdlcSettings::default`], is tighter) it is already within 4%.
#[test]
fn mdlc_converges_to_brute_force() {
    let (scene, vis, set) = dof_cornell(12, 300);
    let g = inputs(&scene, vis.as_ref(), set, 4, 7);
    let (reference, _) = run(&g, (BRUTE.defaults)().as_ref());
    let mut errors = Vec::new();
    for (error, cap) in [(0.02, 4000), (0.002, 100_000), (1e-6, u32::MAX)] {
        let (img, stats) = run(&g, &mdlc(error, cap));
        let m = metrics::diff(&img, &reference).expect("same size");
        eprintln!(
            "error {error}: mean rel {:.6} max {:.6} cut {} rays {}",
            m.mean_rel_error, m.max_rel_error, stats.extra["avg_cut_size"], stats.shadow_rays
        );
        errors.push(m.mean_rel_error);
    }
    assert!(errors[0] < 0.04, "the paper's 2% threshold: {errors:?}");
    assert!(errors[1] < errors[0] && errors[2] < errors[1], "{errors:?}");
    assert!(
        errors[2] < 1e-4,
        "error → 0 must reproduce brute force: {errors:?}"
    );
}

/// 16 spp with depth of field: mdlc and per-sample Lightcuts on the same VPLs and gather
/// points are both close to brute force and to each other, and mdlc traces several times
/// fewer shadow rays; the stats report pairs and cut fraction consistently.
#[test]
fn mdlc_agrees_with_per_sample_lightcuts_at_fewer_rays() {
    let (scene, vis, set) = dof_cornell(16, 1000);
    let g = inputs(&scene, vis.as_ref(), set, 16, 3);
    let (brute, _) = run(&g, &BruteForce::default());
    let lc_settings = LightcutsSettings::default();
    let (lc, lcs) = run(&g, &lc_settings);
    let (md, mds) = run(&g, &MdlcSettings::default());
    let e = |a: &Film, b: &Film| metrics::diff(a, b).expect("size").mean_rel_error;
    let (e_lc, e_md, e_both) = (e(&lc, &brute), e(&md, &brute), e(&md, &lc));
    eprintln!(
        "lightcuts {e_lc:.4} ({} rays), mdlc {e_md:.4} ({} rays), mdlc vs lightcuts {e_both:.4}; {:?}",
        lcs.shadow_rays, mds.shadow_rays, mds.extra
    );
    assert!(
        e_lc < 0.03 && e_md < 0.04 && e_both < 0.04,
        "{e_lc} {e_md} {e_both}"
    );
    assert!(
        mds.shadow_rays * 4 < lcs.shadow_rays,
        "mdlc {} vs lightcuts {} rays",
        mds.shadow_rays,
        lcs.shadow_rays
    );
    let x = |k: &str| mds.extra[k].as_f64().expect(k);
    let total = (g.gather.points.len() * g.lights.len()) as f64 / g.gather.pixels() as f64;
    assert!((x("avg_total_pairs") - total).abs() <= 1e-9 * total);
    assert!((x("cut_fraction") - x("avg_cut_size") / total).abs() < 1e-9);
    assert!(
        x("cut_fraction") < 0.05,
        "cut fraction {}",
        x("cut_fraction")
    );
    assert!(x("avg_pairs_evaluated") >= x("avg_cut_size"));
    assert_eq!(x("max_cut_size_hit"), 0.0);
    // Drawing gather representatives per light (the default) lowers the error.
    let plain = MdlcSettings {
        pair_representatives: false,
        ..Default::default()
    };
    let (mp, _) = run(&g, &plain);
    eprintln!(
        "one representative per gather cluster: {:.4}",
        e(&mp, &brute)
    );
}

/// The CLI renders mdlc bit-identically on 1 and 2 threads and writes its stats and
/// cut-size image.
#[test]
fn mdlc_is_deterministic_across_threads() {
    let dir = scratch("mdlc_threads");
    let scene = repo().join("scenes/cornell_mcguire/scene.toml");
    let render = |threads: &str| {
        let out = dir.join(format!("t{threads}.exr"));
        let stats = dir.join(format!("t{threads}.json"));
        manylight()
            .args(["--threads", threads, "render"])
            .arg(&scene)
            .args([
                "--method", "mdlc", "--width", "24", "--height", "20", "--spp", "9",
            ])
            .args(["--vpls", "800", "-q", "--cut-image"])
            .arg(dir.join(format!("cut{threads}.png")))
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
    let ((a, ja), _) = cli_same_on_one_and_two_threads("mdlc", render);
    assert!(a.mean().x > 0.0);
    assert!(dir.join("cut1.png").exists());
    for key in [
        "avg_cut_size",
        "avg_pairs_evaluated",
        "avg_total_pairs",
        "cut_fraction",
        "gather_tree_build_s",
        "avg_gather_points",
    ] {
        assert!(ja.get(key).is_some(), "stats lack {key}");
    }
    assert_eq!(ja["method"], "mdlc");
}
