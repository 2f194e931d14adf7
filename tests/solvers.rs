//! Solvers against independent references: the Mitsuba 3 path-traced Cornell boxes
//! (`tests/data/`, see scenes/README.md) and the brute-force solver itself across
//! backends.

use crate::common::*;
use indicatif::ProgressBar;
use manylight::film::{self, metrics};
use manylight::render::{render, RenderConfig};
use manylight::scene::{Overrides, Scene};

fn cornell(name: &str, ov: Overrides) -> Scene {
    Scene::load(&repo().join("scenes").join(name).join("scene.toml"), &ov)
        .expect("bundled scene loads")
}

fn brute(scene: &Scene, spp: usize) -> manylight::render::RenderOutput {
    let mut cfg = RenderConfig::new(scene, (BRUTE.defaults)(), fast_backend());
    cfg.inputs.spp = spp;
    render(scene, &cfg, &ProgressBar::hidden()).expect("render")
}

fn assert_mean_close(got: glam::DVec3, want: glam::DVec3, tol: f64, what: &str) {
    for c in 0..3 {
        let rel = (got[c] / want[c] - 1.0).abs();
        assert!(
            rel < tol,
            "{what}: channel {c}: {} vs reference {} ({:.2}% off, allowed {:.1}%)",
            got[c],
            want[c],
            100.0 * rel,
            100.0 * tol
        );
    }
    eprintln!("{what}: mean {got:?} vs reference {want:?}");
}

/// Direct light only, on the independent renderer's 256² image: the mean RGB within 1%.
/// The mean is dominated by the directly visible light, so the resolution must match and
/// the pixels are box-filtered like the reference's (4 jittered samples each; pixel
/// centres alone read the light's edges about 0.7% bright).
#[test]
fn direct_light_matches_mitsuba_mean() {
    let scene = cornell(
        "cornell_mcguire",
        Overrides {
            vpls: Some(1024),
            bounces: Some(0),
            ..Default::default()
        },
    );
    let out = brute(&scene, 4);
    let reference = film::read_exr(&data("cornell_mcguire_direct_256.exr")).expect("reference");
    assert_mean_close(out.film.mean(), reference.mean(), 0.01, "direct");
    // Per pixel the images agree too, apart from noise and the light's edges.
    let m = metrics::diff(&out.film, &reference).expect("same size");
    assert!(m.rel_rmse < 0.1, "rel_rmse {}", m.rel_rmse);
}

/// Full global illumination on the independent renderer's image: the mean RGB within 3%
/// (unclamped VPLs are unbiased; 8 bounces leave < 0.5% of the energy out).
#[test]
fn global_illumination_matches_mitsuba_mean() {
    for (name, reference) in [
        ("cornell_mcguire", "cornell_mcguire_gi_256.exr"),
        ("cornell_bitterli", "cornell_bitterli_gi_256.exr"),
    ] {
        let scene = cornell(
            name,
            Overrides {
                vpls: Some(1500),
                bounces: Some(8),
                ..Default::default()
            },
        );
        let out = brute(&scene, 1);
        let reference = film::read_exr(&data(reference)).expect("reference");
        assert_mean_close(out.film.mean(), reference.mean(), 0.03, name);
    }
}

/// The brute-force image does not depend on the backend: with shared gather points
/// (shadow rays only) all three agree, and end to end (each backend also tracing the
/// camera rays, as `--load-vpls` runs do) Embree and obvhs agree within 0.1%.
#[test]
fn brute_force_agrees_across_backends() {
    let scene = cornell(
        "cornell_mcguire",
        Overrides {
            vpls: Some(300),
            bounces: Some(3),
            width: Some(48),
            height: Some(48),
            ..Default::default()
        },
    );
    let first =
        manylight::solver::inputs::build_backend(&scene, manylight::visibility::BackendKind::Bvh)
            .expect("bvh");
    let lights = manylight::light::generate(&scene, first.as_ref()).0;
    // The first backend's gather points, shared by every backend's render.
    let shared = inputs(&scene, first.as_ref(), lights.clone(), 1, 1);
    let mut films = Vec::new();
    for kind in backends() {
        let vis = manylight::solver::inputs::build_backend(&scene, kind).expect("backend");
        let own = inputs(&scene, vis.as_ref(), lights.clone(), 1, 1);
        let settings = manylight::solver::brute::BruteForce::default();
        let pb = ProgressBar::hidden();
        let frame = manylight::solver::Frame {
            vis: vis.as_ref(),
            ..shared.frame(shared.spot_mode(&settings), None, &pb)
        };
        let a = manylight::solver::run(&frame, &settings).film;
        let b = solve(&own, &settings).film;
        assert_eq!(a.count_nonfinite() + b.count_nonfinite(), 0);
        films.push((kind, a, b));
    }
    let (k0, shared0, own0) = &films[0];
    for (k, shared_k, own_k) in &films[1..] {
        let m = metrics::diff(shared_k, shared0).expect("same size");
        assert!(
            m.mean_rel_error < 1e-3,
            "shadow rays only, {k} vs {k0}: mean relative error {}",
            m.mean_rel_error
        );
        if *k != manylight::visibility::BackendKind::Exhaustive {
            let m = metrics::diff(own_k, own0).expect("same size");
            assert!(
                m.mean_rel_error < 1e-3,
                "end to end, {k} vs {k0}: mean relative error {}",
                m.mean_rel_error
            );
        }
    }
}
