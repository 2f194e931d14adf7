//! The importance-driven VPL distribution (Georgiev & Slusallek 2010): unbiased, and
//! better than the plain light-path distribution at equal VPL count when most light paths
//! end where the camera cannot see.

use crate::common::*;
use glam::Vec3;
use manylight::film::{metrics, Film};
use manylight::light;
use manylight::math::Rgb;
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
    let (f, _) = solve_defaults(scene, vis.as_ref(), &set, &BRUTE, 1, 1);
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

/// The clamp report's figure of the energy the clamp removes matches what it removes from
/// the rendered image, on an unoccluded floor with VPLs close above.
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
    let free = clamped_image(&build(None), &set).0.mean().x;
    let mut last = 0.0;
    for c in [100.0f32, 10.0, 1.0] {
        let (film, r) = clamped_image(&build(Some(c)), &set);
        let r = r.expect("report");
        let actual = 1.0 - film.mean().x / free;
        eprintln!(
            "clamp {c}: report {:.4} ({} of {} pairs clamped), image {actual:.4}",
            r.energy_removed_fraction, r.clamped, r.pairs
        );
        assert!(
            r.energy_removed_fraction >= last,
            "a lower clamp removes more"
        );
        assert!(
            (r.energy_removed_fraction - actual).abs() < 1e-3 * actual + 1e-6,
            "clamp {c}: report {} vs image {actual}",
            r.energy_removed_fraction
        );
        last = r.energy_removed_fraction;
    }
    assert!(last > 0.05, "the test should clamp noticeably");
    assert!(clamped_image(&build(None), &set).1.is_none());
}

/// Brute force over `set` at 1 spp, and the clamp report of the same gather points,
/// finished against that image (`None` without a clamp).
fn clamped_image(
    scene: &Scene,
    set: &manylight::light::LightSet,
) -> (Film, Option<manylight::light::clamp::ClampReport>) {
    let vis = visibility::build(fast_backend(), scene.geometry()).expect("backend");
    let (film, g) = solve_defaults(scene, vis.as_ref(), set, &BRUTE, 1, 1);
    let report =
        manylight::light::clamp::report(scene, vis.as_ref(), set, &g, None).map(|mut r| {
            r.finish(&film);
            r
        });
    (film, report)
}

/// The light a clamp removes is concentrated in a few (gather point, VPL) pairs a
/// centimetre or two apart, which an estimate at a few hundred random probe points
/// almost never meets: the report must find them at the image's own gather points, and
/// must not count a pair the clamp limits but a wall hides. A floor lit by 600 distant
/// VPLs; one VPL 2 cm above the floor point a pixel sees, and one 2 cm behind a thin wall
/// from another pixel's floor point (clamped if it were visible).
#[test]
fn clamp_report_finds_rare_close_pairs_and_respects_shadows() {
    let (w, h) = (48, 48);
    let cam = camera(Vec3::new(0.0, 4.0, 0.01), Vec3::ZERO, w, h);
    // Where the centre ray of pixel (x, y) meets the floor y = 0.
    let floor_at = |x: usize, y: usize| {
        let r = cam.ray(x as f32 + 0.5, y as f32 + 0.5);
        r.origin + r.dir * (-r.origin.y / r.dir.y)
    };
    let (seen, hidden) = (floor_at(13, 17), floor_at(33, 29));
    let build = |clamp: Option<f32>| {
        let mut b = SceneBuilder::new();
        let m = b.material(Rgb::splat(0.5), Rgb::ZERO);
        let p = |x: f32, y: f32, z: f32| Vec3::new(x, y, z);
        b.quad(
            p(-2., 0., -2.),
            p(-2., 0., 2.),
            p(2., 0., 2.),
            p(2., 0., -2.),
            m,
        );
        // The wall x = hidden.x + 1 cm, 30 cm high and 60 cm wide, both faces.
        let (x, z) = (hidden.x + 0.01, hidden.z);
        b.quad(
            p(x, 0., z - 0.3),
            p(x, 0.3, z - 0.3),
            p(x, 0.3, z + 0.3),
            p(x, 0., z + 0.3),
            m,
        );
        b.quad(
            p(x, 0., z - 0.3),
            p(x, 0., z + 0.3),
            p(x, 0.3, z + 0.3),
            p(x, 0.3, z - 0.3),
            m,
        );
        let mut v = vpl(0, 0, 4);
        v.clamp = clamp;
        b.build(cam.clone(), v)
    };
    let down = |position: Vec3, i: f32| manylight::light::OrientedVpl {
        position,
        normal: -Vec3::Y,
        intensity: Rgb::splat(i),
    };
    let mut oriented: Vec<_> = (0..600)
        .map(|i| {
            let (a, b) = ((i % 25) as f32 / 25.0, (i / 25) as f32 / 24.0);
            down(
                Vec3::new(3.6 * a - 1.8, 1.5 + (i % 7) as f32 * 0.1, 3.6 * b - 1.8),
                0.01,
            )
        })
        .collect();
    oriented.push(down(seen + Vec3::new(0.0, 0.02, 0.0), 0.05));
    oriented.push(down(hidden + Vec3::new(0.02, 0.01, 0.0), 0.05));
    let set = manylight::light::LightSet {
        oriented,
        ..Default::default()
    };
    let free = clamped_image(&build(None), &set).0.mean().x;
    let (film, r) = clamped_image(&build(Some(10.0)), &set);
    let r = r.expect("report");
    let actual = 1.0 - film.mean().x / free;
    eprintln!(
        "report {:.5} ({} of {} pairs clamped), image {actual:.5}",
        r.energy_removed_fraction, r.clamped, r.pairs
    );
    assert!(
        actual > 0.02,
        "the close VPL should cost the image: {actual}"
    );
    assert!(
        (r.energy_removed_fraction - actual).abs() < 1e-3 * actual + 1e-6,
        "report {} vs image {actual}",
        r.energy_removed_fraction
    );
}
