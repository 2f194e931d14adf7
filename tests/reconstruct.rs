//! Reconstruction cuts (`--method lightcuts --reconstruct`, Walter et al. 2005): close to
//! full lightcuts and to brute force on the same VPLs and gather points, with fewer shadow
//! rays at several samples per pixel; bit-identical for 1 and 2 threads, any Lightcuts
//! block size and merged `--part` parts; the flags' refusals and the stats.

use crate::common::*;
use crate::common::{manylight, scratch};
use indicatif::ProgressBar;
use manylight::film::region::{partition, Region};
use manylight::film::{metrics, Film};
use manylight::scene::{Overrides, Scene};
use manylight::solver::lightcuts::reconstruct::ReconstructSettings;
use manylight::solver::lightcuts::LightcutsSettings;
use manylight::solver::{Inputs, Settings, Solved, SolverStats};

/// The Cornell box at `w`² with about `vpls` VPLs.
fn setup(w: usize, vpls: usize) -> Prepared {
    let ov = Overrides {
        width: Some(w),
        height: Some(w),
        vpls: Some(vpls),
        ..Default::default()
    };
    Prepared::new(
        Scene::load(&repo().join("scenes/cornell_mcguire/scene.toml"), &ov).expect("scene"),
    )
}

/// `p`'s inputs at `spp`, the camera samples drawn from the scene's seed.
fn at_spp(p: &Prepared, spp: usize) -> Inputs<'_> {
    inputs(
        &p.scene,
        p.vis.as_ref(),
        p.lights.clone(),
        spp,
        p.scene.vpl.seed,
    )
}

fn recon_settings(r: Option<ReconstructSettings>) -> LightcutsSettings {
    LightcutsSettings {
        reconstruct: r,
        ..Default::default()
    }
}

fn run(s: &Inputs<'_>, settings: &dyn Settings, region: Option<Region>) -> (Film, SolverStats) {
    let method = settings.method();
    let Solved {
        film: f, stats: st, ..
    } = manylight::solver::solve(s, settings, region, &ProgressBar::hidden());
    assert_eq!(f.count_nonfinite(), 0, "{method}: non-finite pixels");
    assert!(f.pixels.iter().all(|p| p.min_element() >= 0.0), "negative");
    (f, st)
}

/// Against full cuts and brute force on identical VPLs and gather points (Cornell box
/// 32², 16 spp, 1,500 VPLs): mean relative error within 1% of full cuts (measured 0.30%) and 3% of brute
/// force (full cuts themselves are within ~1.5% of brute force), image means within 1%,
/// and at least 1.3× fewer shadow rays than full cuts (measured 1.43× at this size with
/// the default reach 3, where most blocks end small; 1.6× at 64² and 1.7× at 128²).
#[test]
fn reconstruction_is_close_to_full_cuts_and_brute_force_with_fewer_rays() {
    let p = setup(32, 1_500);
    let s = at_spp(&p, 16);
    let (brute, brute_stats) = run(&s, &manylight::solver::brute::BruteForce::default(), None);
    let (full, full_stats) = run(&s, &recon_settings(None), None);
    let (rec, rec_stats) = run(
        &s,
        &recon_settings(Some(ReconstructSettings::default())),
        None,
    );
    let vs_full = metrics::diff(&rec, &full).expect("same size");
    let vs_brute = metrics::diff(&rec, &brute).expect("same size");
    let full_vs_brute = metrics::diff(&full, &brute).expect("same size");
    let r = &rec_stats.extra["reconstruct"];
    eprintln!(
        "recon vs full {:.4} (p99 {:.4}), vs brute {:.4}; full vs brute {:.4}; rays: recon {} full {} brute {}; {r}",
        vs_full.mean_rel_error,
        vs_full.p99_rel_error,
        vs_brute.mean_rel_error,
        full_vs_brute.mean_rel_error,
        rec_stats.shadow_rays,
        full_stats.shadow_rays,
        brute_stats.shadow_rays
    );
    assert!(vs_full.mean_rel_error < 0.01, "vs full: {vs_full:?}");
    assert!(vs_brute.mean_rel_error < 0.03, "vs brute: {vs_brute:?}");
    let (a, b) = (rec.mean(), brute.mean());
    for c in 0..3 {
        assert!((a[c] - b[c]).abs() <= 0.01 * b[c], "means {a:?} vs {b:?}");
    }
    assert!(
        rec_stats.shadow_rays * 13 < full_stats.shadow_rays * 10,
        "reconstruction should trace at least 1.3× fewer rays: {} vs {}",
        rec_stats.shadow_rays,
        full_stats.shadow_rays
    );
    // The stats add up: every gather point got a reconstruction or a full cut, and the
    // rays split into samples, reconstruction cuts and fall-back full cuts.
    let n = |k: &str| r[k].as_u64().expect(k);
    assert_eq!(
        n("reconstructed_points") + n("full_cut_points"),
        s.gather.points.len() as u64
    );
    assert_eq!(
        n("sample_shadow_rays") + n("reconstruction_shadow_rays") + n("full_cut_point_shadow_rays"),
        rec_stats.shadow_rays
    );
    assert!(n("full_cut_samples") > 0 && n("nodes_interpolated") > 0);
    let f = r["fraction_interpolated"].as_f64().expect("fraction");
    assert!((0.0..=1.0).contains(&f), "{f}");
    let per_px = rec_stats.extra["shadow_rays_per_pixel"]
        .as_f64()
        .expect("per pixel");
    assert!((per_px - rec_stats.shadow_rays as f64 / 1024.0).abs() < 1e-9);
}

/// Bit-identical for 1 and 2 threads, for the default Lightcuts block size and 5 and for merged
/// `--part` parts (the samples do not depend on how the image is split).
#[test]
fn reconstruction_is_deterministic_across_threads_and_parts() {
    let p = setup(23, 500);
    let s = at_spp(&p, 4);
    let mut settings = recon_settings(Some(ReconstructSettings {
        spacing: 4,
        ..Default::default()
    }));
    let one_bits = crate::common::same_on_one_and_two_threads("reconstruction", || {
        bits(&run(&s, &settings, None).0)
    });
    let one = run(&s, &settings, None).0;
    assert_eq!(bits(&one), one_bits);
    assert!(one.mean().length() > 0.0, "black image");
    settings.block = 5;
    let small = run(&s, &settings, None).0;
    assert_eq!(bits(&one), bits(&small), "default block vs 5");
    for n in [3, 4] {
        let mut merged = Film::new(one.width, one.height);
        for k in 0..n {
            let r = partition(one.width, one.height, k, n);
            let part = run(&s, &settings, Some(r)).0;
            for y in 0..r.height() {
                let dst = (r.y0 + y) * one.width;
                merged.pixels[dst..dst + one.width]
                    .copy_from_slice(&part.pixels[y * one.width..(y + 1) * one.width]);
            }
        }
        assert_eq!(bits(&merged), bits(&one), "{n} merged parts");
    }
}

/// The command line: `--reconstruct` renders and reports its stats; bad values and the
/// knobs without `--reconstruct` or with another method exit 2 with one line.
#[test]
fn reconstruct_flags_and_stats() {
    let d = scratch("reconstruct_cli");
    let scene = repo().join("scenes/cornell_mcguire/scene.toml");
    let scene = scene.to_str().expect("utf-8 path");
    let base = [
        "render", scene, "--width", "16", "--height", "16", "--vpls", "300", "--spp", "4", "-q",
    ];
    let out = manylight()
        .args(base)
        .args([
            "--method",
            "lightcuts",
            "--exact-below",
            "0",
            "--reconstruct",
            "--recon-spacing",
            "4",
        ])
        .args(["--out", "r.exr", "--stats", "r.json"])
        .current_dir(&d)
        .output()
        .expect("run");
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stats: serde_json::Value =
        serde_json::from_slice(&std::fs::read(d.join("r.json")).expect("stats")).expect("json");
    let r = &stats["reconstruct"];
    for k in [
        "full_cut_samples",
        "fraction_interpolated",
        "reconstruction_shadow_rays",
        "full_cut_points",
    ] {
        assert!(r[k].is_number(), "stats lack reconstruct.{k}: {stats}");
    }
    assert_eq!(r["spacing"], 4);
    assert!(stats["shadow_rays_per_pixel"].as_f64().expect("per pixel") > 0.0);
    for bad in [
        vec!["--method", "brute", "--reconstruct"],
        vec!["--method", "lightcuts", "--recon-spacing", "4"],
        vec![
            "--method",
            "lightcuts",
            "--reconstruct",
            "--recon-spacing",
            "0",
        ],
        vec![
            "--method",
            "lightcuts",
            "--reconstruct",
            "--recon-min-block",
            "0",
        ],
        vec![
            "--method",
            "lightcuts",
            "--reconstruct",
            "--recon-reach",
            "nan",
        ],
    ] {
        let out = manylight()
            .args(base)
            .args(&bad)
            .args(["--out", "bad.exr"])
            .current_dir(&d)
            .output()
            .expect("run");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{bad:?}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{bad:?}: {err}");
        assert!(!d.join("bad.exr").exists(), "{bad:?} wrote output");
    }
}

/// Regression: a gather point in the 1 cm slot between the back of the Cornell box's
/// light panel and the ceiling (pixels [28, 4] and [37, 4] at 64², seen just past the
/// panel's front edge) is shadowed from nearly every VPL, while the block corners around
/// it, on the open ceiling and on the panel's face, see them all. With a reach of 4 or
/// more the panel passed as coplanar with the ceiling (1 cm over up to a metre), so such
/// a block kept its corners and the point's nodes were shaded without shadow rays, 10–70×
/// too bright; and a slot point with only its two ceiling corners compatible got a cut
/// refined against their brightness, 37% too dark. Against full cuts on the same VPLs and
/// gather points (brute force agrees with them there), 1 spp: no pixel 20% off at reach 4
/// (measured: 9%), none 100% off at reach 8 (where 2 m wall blocks miss the tall box's
/// shadow: 83%), mean within 1.5% (0.5%, 0.8%).
#[test]
fn reconstruction_does_not_interpolate_across_the_slot_above_the_light_panel() {
    let p = setup(64, 2_000);
    let s = at_spp(&p, 1);
    let (full, _) = run(&s, &recon_settings(None), None);
    for (reach, max) in [(4.0, 0.2), (8.0, 1.0)] {
        let settings = recon_settings(Some(ReconstructSettings {
            reach,
            ..Default::default()
        }));
        let (rec, _) = run(&s, &settings, None);
        let d = metrics::diff(&rec, &full).expect("same size");
        eprintln!(
            "reach {reach}: mean {:.4} p99 {:.4} max {:.3} at {:?}",
            d.mean_rel_error, d.p99_rel_error, d.max_rel_error, d.max_rel_error_at
        );
        assert!(d.max_rel_error < max, "reach {reach}: {d:?}");
        assert!(d.mean_rel_error < 0.015, "reach {reach}: {d:?}");
    }
}

/// Regression: a bright light whose shadows are narrower than a reconstruction block —
/// the sun through blinds. A floor seen from above (64², 40° field of view from 2 m: an
/// 8-pixel block is 0.182 m), lit at a slant by one directional light through a grating
/// of 2-pixel slats outside the view, one slat per block, whose shadows fall midway
/// between the block corners: every corner sees the sun, the points in the stripes do
/// not. Reconstruction used to infer the sun's visibility from the corners and fill the
/// stripes in (on the breakfast room: 45% mean error against full cuts at 1 spp). A node
/// may now skip its shadow ray only if its contribution fits the per-node error budget.
/// Against full cuts on the same VPLs and gather points, 1 spp: mean within 2%, p99
/// within 10% (measured: equal to full cuts; without the rule the stripes are lit and
/// the mean relative error is 3,333%, the stripes being near-black).
#[test]
fn reconstruction_traces_bright_lights_whose_shadows_fall_between_samples() {
    use glam::Vec3;
    use manylight::math::Rgb;
    let mut b = SceneBuilder::new();
    let floor = b.material(Rgb::splat(0.5), Rgb::ZERO);
    let slat = b.material(Rgb::splat(0.2), Rgb::ZERO);
    b.quad(
        Vec3::new(-3.0, 0.0, -1.0),
        Vec3::new(-3.0, 0.0, 1.0),
        Vec3::new(1.0, 0.0, 1.0),
        Vec3::new(1.0, 0.0, -1.0),
        floor,
    );
    // Sun travelling along (1.5, −1, 0): a slat at height 1.2 shades the floor 1.8 m
    // further along x. Block corners on the floor sit at x = −0.728 + 0.182·k; the
    // shadows are centred halfway, at ±0.091, ±0.273, ….
    let (block, width, height, shift) = (0.182f32, 0.0455f32, 1.2f32, 1.8f32);
    for k in -4..4 {
        let centre = block * (k as f32 + 0.5) - shift;
        let (x0, x1) = (centre - 0.5 * width, centre + 0.5 * width);
        b.quad(
            Vec3::new(x0, height, -1.0),
            Vec3::new(x0, height, 1.0),
            Vec3::new(x1, height, 1.0),
            Vec3::new(x1, height, -1.0),
            slat,
        );
    }
    b.directional(Vec3::new(1.5, -1.0, 0.0), Rgb::splat(3.0));
    let cam = manylight::scene::Camera::new(
        Vec3::new(0.0, 2.0, 0.0),
        Vec3::ZERO,
        Vec3::new(0.0, 0.0, -1.0),
        40.0,
        64,
        64,
    )
    .expect("camera");
    let scene = b.build(cam, vpl(500, 1, 3));
    let p = Prepared::new(scene);
    let s = at_spp(&p, 1);
    let (full, _) = run(&s, &recon_settings(None), None);
    let settings = recon_settings(Some(ReconstructSettings::default()));
    let (rec, _) = run(&s, &settings, None);
    let d = metrics::diff(&rec, &full).expect("same size");
    eprintln!(
        "blinds: mean {:.4} p99 {:.4} max {:.3} at {:?}; full mean {:?}",
        d.mean_rel_error,
        d.p99_rel_error,
        d.max_rel_error,
        d.max_rel_error_at,
        full.mean()
    );
    assert!(full.mean().length() > 0.0, "black image");
    assert!(d.mean_rel_error < 0.02, "{d:?}");
    assert!(d.p99_rel_error < 0.1, "{d:?}");
}
