//! The importance-driven VPL distribution (Georgiev & Slusallek 2010): unbiased, and
//! better than the plain light-path distribution at equal VPL count when most light paths
//! end where the camera cannot see.

use crate::common::*;
use glam::Vec3;
use indicatif::ProgressBar;
use manylight::film::{metrics, Film};
use manylight::gather;
use manylight::light;
use manylight::math::Rgb;
use manylight::render::solve;
use manylight::scene::{Scene, VplDistribution};
use manylight::visibility;

/// Two rooms: a point light in the right one, the camera looking into the left one, and a
/// wall between them open only in a slit under the ceiling. Nearly all indirect light the
/// camera sees comes through the slit.
fn two_rooms(count: usize, seed: u64, distribution: VplDistribution) -> Scene {
    let mut b = closed_box(0.7, Rgb::ZERO, 0.01);
    let m = b.material(Rgb::splat(0.7), Rgb::ZERO);
    let p = |x: f32, y: f32, z: f32| Vec3::new(x, y, z);
    // The dividing wall at x = 0.2, both faces, from the floor to y = 0.85.
    let (x, top) = (0.2, 0.85);
    b.quad(
        p(x, -1., -1.),
        p(x, -1., 1.),
        p(x, top, 1.),
        p(x, top, -1.),
        m,
    );
    b.quad(
        p(x, -1., -1.),
        p(x, top, -1.),
        p(x, top, 1.),
        p(x, -1., 1.),
        m,
    );
    b.point(p(0.6, 0.0, 0.0), Rgb::splat(2.0));
    let mut v = vpl(count, 3, seed);
    v.distribution = distribution;
    b.build(camera(p(-0.6, 0.0, 0.95), p(-0.6, -0.1, -1.0), 24, 24), v)
}

fn render(scene: &Scene) -> (Film, light::GenerateStats) {
    let vis = visibility::build(fast_backend(), scene.geometry()).expect("backend");
    let (set, stats) = light::generate(scene, vis.as_ref());
    let g = gather::trace(scene, vis.as_ref(), 1, 1);
    let (f, _, _) = solve(
        scene,
        &g,
        &set,
        vis.as_ref(),
        (BRUTE.defaults)().as_ref(),
        &ProgressBar::hidden(),
    );
    (f, stats)
}

#[test]
fn importance_distribution_beats_uniform_at_equal_count_and_is_unbiased() {
    let (reference, _) = render(&two_rooms(40_000, 99, VplDistribution::Uniform));
    let seeds = 1..=6u64;
    let mut err = [0.0f64; 2];
    let mut means: [Vec<f64>; 2] = [Vec::new(), Vec::new()];
    let mut rates = Vec::new();
    for seed in seeds.clone() {
        for (k, d) in [VplDistribution::Uniform, VplDistribution::Importance]
            .into_iter()
            .enumerate()
        {
            let (f, stats) = render(&two_rooms(300, seed, d));
            err[k] += metrics::diff(&f, &reference).expect("size").mean_rel_error;
            means[k].push(f.mean().x);
            if k == 1 {
                assert!(
                    stats.candidates > stats.accepted && stats.accepted >= 300,
                    "{stats:?}"
                );
                rates.push(stats.acceptance_rate());
            }
        }
    }
    let n = seeds.count() as f64;
    let (eu, ei) = (err[0] / n, err[1] / n);
    eprintln!("mean rel error: uniform {eu:.4}, importance {ei:.4}; acceptance {rates:?}");
    assert!(ei < 0.8 * eu, "importance {ei} vs uniform {eu}");
    // Unbiased: over seeds, the image mean is within 4 standard errors (measured from the
    // seeds' spread) of the reference's, plus 1% for the reference's own noise.
    let want = reference.mean().x;
    for (k, m) in means.iter().enumerate() {
        let avg = m.iter().sum::<f64>() / n;
        let var = m.iter().map(|x| (x - avg).powi(2)).sum::<f64>() / (n - 1.0);
        let se = (var / n).sqrt();
        eprintln!("distribution {k}: mean {avg:.6} ± {se:.6} vs reference {want:.6}");
        assert!(
            (avg - want).abs() < 4.0 * se + 0.01 * want,
            "distribution {k}: mean {avg} ± {se} vs reference {want}"
        );
    }
}

/// The clamp report's estimate of the energy the clamp removes (at probe points) matches
/// what it removes from the rendered image, on an unoccluded floor with VPLs close above.
#[test]
fn clamp_report_matches_the_image() {
    let build = |clamp: Option<f32>| {
        let mut b = SceneBuilder::new();
        let m = b.material(Rgb::splat(0.5), Rgb::ZERO);
        let p = |x: f32, z: f32| Vec3::new(x, 0.0, z);
        b.quad(p(-2., -2.), p(-2., 2.), p(2., 2.), p(2., -2.), m);
        let mut v = vpl(0, 0, 4);
        v.clamp = clamp;
        b.build(camera(Vec3::new(0.0, 4.0, 0.01), Vec3::ZERO, 32, 32), v)
    };
    let set = manylight::light::LightSet {
        oriented: (0..400)
            .map(|i| manylight::light::OrientedVpl {
                position: Vec3::new(
                    (i % 20) as f32 * 0.2 - 1.9,
                    0.02 + 0.3 * ((i * 7) % 11) as f32 / 11.0,
                    (i / 20) as f32 * 0.2 - 1.9,
                ),
                normal: -Vec3::Y,
                intensity: Rgb::splat(0.01),
            })
            .collect(),
        ..Default::default()
    };
    let image = |scene: &Scene| {
        let vis = visibility::build(fast_backend(), scene.geometry()).expect("backend");
        let g = gather::trace(scene, vis.as_ref(), 1, 1);
        let (f, _, _) = solve(
            scene,
            &g,
            &set,
            vis.as_ref(),
            (BRUTE.defaults)().as_ref(),
            &ProgressBar::hidden(),
        );
        f.mean().x
    };
    let free = image(&build(None));
    let mut last = 0.0;
    for c in [100.0f32, 10.0, 1.0] {
        let scene = build(Some(c));
        let vis = visibility::build(fast_backend(), scene.geometry()).expect("backend");
        let r = manylight::light::clamp::report(&scene, vis.as_ref(), &set).expect("report");
        let actual = 1.0 - image(&scene) / free;
        eprintln!(
            "clamp {c}: report {:.4} (clamped {:.4} of contributions), image {actual:.4}",
            r.energy_removed_fraction, r.clamped_fraction
        );
        assert!(
            r.energy_removed_fraction >= last,
            "a lower clamp removes more"
        );
        assert!(
            (r.energy_removed_fraction - actual).abs() < 0.25 * actual + 0.002,
            "clamp {c}: report {} vs image {actual}",
            r.energy_removed_fraction
        );
        last = r.energy_removed_fraction;
    }
    assert!(last > 0.05, "the test should clamp noticeably");
    assert!(manylight::light::clamp::report(
        &build(None),
        visibility::build(fast_backend(), build(None).geometry())
            .expect("b")
            .as_ref(),
        &set
    )
    .is_none());
}
