//! Motion blur: time-stepped geometry in every backend, shutter times on gather points,
//! and images against a closed form, brute force and the static pipeline.

use crate::common::*;
use crate::common::{cornell_obj, expect_input_error_with, manylight, scratch, CAMERA};
use glam::Vec3;
use indicatif::ProgressBar;
use manylight::film::{metrics, Film};
use manylight::math::{domain, keyed_rng, Rgb};
use manylight::render::{render, RenderConfig, RenderOutput};
use manylight::scene::motion::{self, RigidMotion};
use manylight::scene::{Camera, Overrides, Scene};
use manylight::solver::Method;
use manylight::visibility::{bvh::BvhVisibility, exhaustive::ExhaustiveVisibility};
use manylight::visibility::{BackendKind, Geometry, Hit, Ray, TimeSteps, Visibility};

/// Every backend over `geom`, labelled (Embree once per batch mode when built in).
fn all_backends(geom: Geometry<'_>) -> Vec<(String, Box<dyn Visibility>)> {
    let mut all: Vec<(String, Box<dyn Visibility>)> = vec![
        (
            "exhaustive".into(),
            Box::new(ExhaustiveVisibility::new(geom)),
        ),
        ("bvh".into(), Box::new(BvhVisibility::new(geom))),
    ];
    #[cfg(embree)]
    {
        use manylight::visibility::embree::{BatchMode, EmbreeVisibility};
        for &mode in &BatchMode::ALL {
            let e = EmbreeVisibility::new(geom)
                .expect("embree scene")
                .with_batch_mode(mode);
            all.push((format!("embree/{}", mode.name()), Box::new(e)));
        }
    }
    all
}

/// A soup of `n` small triangles in the unit cube; every other one moves (translation
/// plus a rotation of up to 90°, `steps` time steps).
fn moving_soup(n: usize, steps: usize, seed: u64) -> (Vec<Vec3>, Vec<[u32; 3]>, Vec<Vec3>) {
    let mut rng = keyed_rng(seed, 0, 0);
    let mut v = |lo: f32, hi: f32| {
        let [a, b] = rng.next2();
        let c = rng.next_f32();
        Vec3::new(a, b, c) * (hi - lo) + Vec3::splat(lo)
    };
    let mut positions = Vec::new();
    let mut moving = Vec::new();
    for i in 0..n {
        let c = v(0.0, 1.0);
        let first = positions.len();
        for _ in 0..3 {
            positions.push(c + v(-0.12, 0.12));
        }
        if i % 2 == 0 {
            let axis = v(-1.0, 1.0).normalize_or(Vec3::Y);
            let m = RigidMotion {
                translate: v(-0.3, 0.3),
                axis,
                angle: v(0.0, 1.0).x * std::f32::consts::FRAC_PI_2,
                pivot: None,
                steps,
            };
            moving.push((first..first + 3, m));
        }
    }
    let indices = (0..n as u32)
        .map(|i| [3 * i, 3 * i + 1, 3 * i + 2])
        .collect();
    let sm = motion::build([0.0, 1.0], &positions, &moving);
    (positions, indices, sm.positions)
}

fn occlusion(vis: &dyn Visibility, rays: &[Ray]) -> Vec<bool> {
    let mut out = vec![false; rays.len()];
    vis.occluded_batch(rays, &mut out);
    out
}

fn hits_close(a: &Option<Hit>, b: &Option<Hit>) -> bool {
    match (a, b) {
        (None, None) => true,
        (Some(a), Some(b)) => (a.t - b.t).abs() <= 1e-4 * (1.0 + a.t.abs()),
        _ => false,
    }
}

/// Segments between random points at random shutter times: Embree (its own motion blur,
/// every batch mode), obvhs (swept boxes) and the exhaustive backend agree, and at fixed
/// times every moving backend agrees with a *static* exhaustive backend built on the geometry
/// interpolated at that time. Mismatches are counted; a handful per million (edges) is the
/// static backends' record, so more than 2 in 2·10⁴ fails.
#[test]
fn backends_agree_on_moving_geometry() {
    let steps = 5;
    let (positions, indices, stepped) = moving_soup(240, steps, 7);
    let geom = Geometry {
        positions: &positions,
        indices: &indices,
        motion: Some(TimeSteps {
            positions: &stepped,
            steps,
        }),
    };
    let all = all_backends(geom);
    let mut rng = keyed_rng(8, 0, 0);
    let mut p = || {
        let [a, b] = rng.next2();
        Vec3::new(a, b, rng.next_f32()) * 1.6 - Vec3::splat(0.3)
    };
    let mut rays: Vec<Ray> = (0..20_000)
        .map(|i| Ray::segment(p(), p(), 1e-4).at_time((i as f32 + 0.5) / 20_000.0))
        .collect();
    // A fixed shuffle so batches mix times.
    let mut r2 = keyed_rng(9, 0, 0);
    for i in (1..rays.len()).rev() {
        rays.swap(i, (r2.next_u64() % (i as u64 + 1)) as usize);
    }
    let occ_ref = occlusion(all[0].1.as_ref(), &rays);
    let hit_ref: Vec<Option<Hit>> = rays.iter().map(|r| all[0].1.intersect(r)).collect();
    let n_occ = occ_ref.iter().filter(|&&o| o).count();
    assert!(
        n_occ > rays.len() / 10 && n_occ < rays.len() * 9 / 10,
        "{n_occ} of {} occluded",
        rays.len()
    );
    for (name, vis) in &all[1..] {
        let occ = occlusion(vis.as_ref(), &rays);
        let bad_occ = (0..rays.len()).filter(|&i| occ[i] != occ_ref[i]).count();
        let bad_hit = (0..rays.len())
            .filter(|&i| !hits_close(&vis.intersect(&rays[i]), &hit_ref[i]))
            .count();
        eprintln!(
            "moving soup, {name} vs brute: {bad_occ} occlusion and {bad_hit} hit mismatches in {}",
            rays.len()
        );
        assert!(
            bad_occ <= 2 && bad_hit <= 2,
            "{name}: {bad_occ} occlusion, {bad_hit} hit mismatches"
        );
    }
    // At fixed times: against static brute force on the interpolated snapshot.
    let ts = geom.motion.expect("moving");
    for &time in &[0.0f32, 0.3, 0.5, 0.77, 1.0] {
        let snap: Vec<Vec3> = (0..positions.len() as u32)
            .map(|i| ts.at(i, time))
            .collect();
        let fixed = ExhaustiveVisibility::new(Geometry {
            positions: &snap,
            indices: &indices,
            motion: None,
        });
        let at: Vec<Ray> = rays[..3000].iter().map(|r| r.at_time(time)).collect();
        let want = occlusion(&fixed, &at);
        for (name, vis) in &all {
            let got = occlusion(vis.as_ref(), &at);
            let bad = (0..at.len()).filter(|&i| got[i] != want[i]).count();
            assert!(
                bad <= 1,
                "{name} at time {time}: {bad} mismatches with the snapshot"
            );
        }
    }
    // Rays with an invalid time are unoccluded misses and crash nothing.
    let base = rays[0];
    let invalid = [f32::NAN, -0.5, 1.5, f32::INFINITY].map(|t| Ray { time: t, ..base });
    for (name, vis) in &all {
        assert_eq!(occlusion(vis.as_ref(), &invalid), [false; 4], "{name}");
        assert!(invalid.iter().all(|r| vis.intersect(r).is_none()), "{name}");
    }
}

fn config(
    scene: &Scene,
    method: &'static Method,
    backend: BackendKind,
    spp: usize,
) -> RenderConfig {
    let mut c = RenderConfig::new(scene, (method.defaults)(), backend);
    c.inputs.spp = spp;
    c
}

fn run(scene: &Scene, cfg: &RenderConfig) -> RenderOutput {
    render(scene, cfg, &ProgressBar::hidden()).expect("render")
}

/// A point light 1 above a Lambertian plane; a thin black bar at height 0.8 slides across
/// (x from −0.2 to 0.2) during the shutter. The shadow ray from plane point `(x, 0, z)`
/// crosses the bar's height at `(0.2x, 0.8, 0.2z)`, so for `|x| ≤ 0.9`, `|z| < 0.5` the
/// 0.04-wide bar blocks it for exactly `0.04/0.4 = 10%` of the shutter: the pixel is
/// `0.9 ×` the unshadowed one; for `|z| > 0.5` it is never blocked. The camera (below the
/// bar) never sees the bar, so the gather points are those of the bar-free plane.
#[test]
fn sliding_occluder_blocks_its_fraction_of_the_shutter() {
    let (w, h, spp) = (32, 32, 64);
    let cam =
        Camera::new(Vec3::new(0.0, 0.7, 2.5), Vec3::ZERO, Vec3::Y, 30.0, w, h).expect("camera");
    let make = |bar: bool| {
        let mut b = SceneBuilder::new();
        let white = b.material(Rgb::splat(0.8), Rgb::ZERO);
        let black = b.material(Rgb::ZERO, Rgb::ZERO);
        let p = Vec3::new;
        b.quad(
            p(-3.0, 0.0, -3.0),
            p(-3.0, 0.0, 3.0),
            p(3.0, 0.0, 3.0),
            p(3.0, 0.0, -3.0),
            white,
        );
        if bar {
            let (y, c) = (0.8, -0.2);
            b.quad(
                p(c - 0.02, y, -0.1),
                p(c - 0.02, y, 0.1),
                p(c + 0.02, y, 0.1),
                p(c + 0.02, y, -0.1),
                black,
            );
        }
        b.point(p(0.0, 1.0, 0.0), Rgb::ONE);
        let mut parts = b.parts(cam.clone(), vpl(0, 0, 3));
        if bar {
            let slide = RigidMotion {
                translate: Vec3::new(0.4, 0.0, 0.0),
                axis: Vec3::Y,
                angle: 0.0,
                pivot: None,
                steps: 2,
            };
            let positions = &parts.data.positions;
            parts.motion = Some(motion::build([0.0, 1.0], positions, &[(6..12, slide)]));
        }
        Scene::assemble(parts)
    };
    let (moving, open) = (make(true), make(false));
    assert!(moving.has_motion() && !open.has_motion());
    // Pixels by where their centre ray meets the plane, with margins for the pixel's
    // footprint on the plane (up to ±0.08 in z).
    let plane_point = |x: usize, y: usize| {
        let r = cam.ray(x as f32 + 0.5, y as f32 + 0.5);
        r.at(-r.origin.y / r.dir.y)
    };
    for backend in backends() {
        let base = run(&open, &config(&open, &BRUTE, backend, spp)).film;
        let out = run(&moving, &config(&moving, &BRUTE, backend, spp));
        assert_eq!(out.effects, ["antialiasing", "motion_blur"]);
        assert_eq!(out.time_samples, out.gather_points);
        assert!(out.gather_points > w * h * spp / 2);
        let (mut sum, mut n, mut free) = (0.0f64, 0usize, 0usize);
        for y in 0..h {
            for x in 0..w {
                let q = plane_point(x, y);
                let i = y * w + x;
                let ratio = out.film.pixels[i].x / base.pixels[i].x;
                if q.x.abs() <= 0.7 && q.z.abs() <= 0.3 {
                    // Stratified times: at most two strata of 1/spp are partly blocked.
                    assert!(
                        (ratio - 0.9).abs() <= 2.5 / spp as f32,
                        "{backend}: pixel ({x}, {y}) at {q}: ratio {ratio}"
                    );
                    sum += f64::from(ratio);
                    n += 1;
                } else if q.z.abs() >= 0.75 && q.abs().max_element() < 2.5 {
                    assert!(
                        (ratio - 1.0).abs() < 1e-5,
                        "{backend}: pixel ({x}, {y}) at {q} is never blocked: {ratio}"
                    );
                    free += 1;
                }
            }
        }
        let mean = sum / n as f64;
        eprintln!("sliding bar, {backend}: mean ratio {mean:.5} over {n} pixels (closed form 0.9), {free} free pixels");
        assert!(
            n >= 100 && free >= 20,
            "{n} shadowed and {free} free pixels selected"
        );
        assert!((mean - 0.9).abs() < 0.005, "{backend}: mean ratio {mean}");
    }
}

fn cornell(name: &str, size: usize, vpls: usize) -> Scene {
    Scene::load(
        &repo().join("scenes").join(name).join("scene.toml"),
        &Overrides {
            width: Some(size),
            height: Some(size),
            vpls: Some(vpls),
            ..Default::default()
        },
    )
    .expect("bundled scene")
}

fn mean_rel_error(a: &Film, b: &Film) -> f64 {
    metrics::diff(a, b).expect("same size").mean_rel_error
}

/// Lightcuts and Multidimensional Lightcuts against brute force on identical VPLs and
/// gather points, with the short box moving (16 spp, stratified times) and without: the
/// error is that of a static scene.
#[test]
fn lightcuts_matches_brute_force_under_motion_blur() {
    let (size, spp, vpls) = (16, 16, 1000);
    for method in [&LIGHTCUTS, &MDLC] {
        let mut errs = Vec::new();
        for name in ["cornell_mcguire", "cornell_motion"] {
            let scene = cornell(name, size, vpls);
            let b = run(&scene, &config(&scene, &BRUTE, fast_backend(), spp));
            let l = run(&scene, &config(&scene, method, fast_backend(), spp));
            let e = mean_rel_error(&l.film, &b.film);
            eprintln!(
                "{name}: {method} vs brute mean relative error {e:.4}, effects {:?}, {} vs {} shadow rays",
                l.effects, l.solver.shadow_rays, b.solver.shadow_rays
            );
            errs.push(e);
        }
        assert!(errs[0] < 0.05 && errs[1] < 0.05, "{method}: {errs:?}");
        assert!(
            errs[1] < 1.5 * errs[0] + 0.005,
            "{method}: moving {} vs static {}",
            errs[1],
            errs[0]
        );
    }
}

/// The moving box is blurred, not lost: the motion-blurred image differs from the
/// shutter-open one only where the box sweeps, and it lies between the images at shutter
/// open and close there (a time average), checked on the mean over the swept pixels.
#[test]
fn motion_blur_averages_the_open_and_close_images() {
    let (size, spp) = (16, 16);
    let scene = cornell("cornell_motion", size, 400);
    let cfg = config(&scene, &BRUTE, fast_backend(), spp);
    let blurred = run(&scene, &cfg).film;
    // The same box frozen at shutter open and at close (all time steps = one of the ends).
    let freeze = |k: usize| scene.frozen_at(k).expect("moving scene");
    let steps = scene.motion().expect("moving").steps;
    let at_open = run(&freeze(0), &cfg).film;
    let at_close = run(&freeze(steps - 1), &cfg).film;
    let (mut lo, mut hi, mut mid, mut swept) = (0.0, 0.0, 0.0, 0);
    for i in 0..blurred.pixels.len() {
        let (a, b, m) = (at_open.pixels[i], at_close.pixels[i], blurred.pixels[i]);
        if (a - b).length() > 0.05 * (a + b).length() {
            lo += f64::from(a.min(b).element_sum());
            hi += f64::from(a.max(b).element_sum());
            mid += f64::from(m.element_sum());
            swept += 1;
        }
    }
    eprintln!("swept pixels {swept}: open/close min {lo:.3}, blurred {mid:.3}, max {hi:.3}");
    assert!(swept >= 5, "the box barely moved: {swept} pixels");
    assert!(lo < mid && mid < hi, "{lo} {mid} {hi}");
}

/// Shutter times are stratified: one per `1/K` stratum of each pixel's `K` samples, and
/// the stream depends only on (seed, pixel).
#[test]
fn shutter_times_are_stratified_per_pixel() {
    let mut t = Vec::new();
    for (pixel, spp) in [(0u64, 1usize), (5, 16), (77, 7)] {
        manylight::gather::stratified_times(3, pixel, spp, &mut t);
        let mut strata: Vec<usize> = t.iter().map(|&x| (x * spp as f32) as usize).collect();
        strata.sort_unstable();
        assert_eq!(strata, (0..spp).collect::<Vec<_>>(), "pixel {pixel}");
        let again = t.clone();
        manylight::gather::stratified_times(3, pixel, spp, &mut t);
        assert_eq!(t, again);
    }
    // The time stream is its own domain.
    assert_ne!(domain::MOTION_TIME, domain::CAMERA);
    let _ = keyed_rng(1, domain::MOTION_TIME, 0);
}

fn stats(dir: &std::path::Path, scene: &str, file: &str) -> (serde_json::Value, Vec<u8>) {
    std::fs::write(dir.join(file), scene).expect("scene");
    let (out, st) = (
        dir.join(format!("{file}.exr")),
        dir.join(format!("{file}.json")),
    );
    manylight()
        .arg("render")
        .arg(dir.join(file))
        .arg("--out")
        .arg(&out)
        .arg("--stats")
        .arg(&st)
        .args(["--spp", "4", "-q"])
        .run_ok();
    let json = serde_json::from_str(&std::fs::read_to_string(st).expect("stats")).expect("json");
    let film = manylight::film::read_exr(&out).expect("exr");
    let bytes = film
        .pixels
        .iter()
        .flat_map(|p| p.to_array())
        .flat_map(f32::to_le_bytes)
        .collect();
    (json, bytes)
}

/// A plain scene has no time dimension: no time samples, no "motion_blur"; a shutter with
/// nothing moving changes nothing (bit-identical image); a moving mesh adds time samples
/// on every gather point.
#[test]
fn static_scenes_have_no_time_samples() {
    let dir = scratch("motion_static");
    cornell_obj(&dir);
    let mesh = "[[mesh]]\nfile = \"CornellBox-Original.obj\"\n";
    let tail = "[vpl]\ncount = 200\n";
    let (plain, img_plain) = stats(&dir, &format!("{CAMERA}{mesh}{tail}"), "plain.toml");
    assert_eq!(plain["effects"], serde_json::json!(["antialiasing"]));
    assert_eq!(plain["gather_points"]["time_samples"], 0);
    let (shutter, img_shutter) = stats(
        &dir,
        &format!("{CAMERA}shutter = [0.0, 1.0]\n{mesh}{tail}"),
        "shutter.toml",
    );
    assert_eq!(shutter["effects"], plain["effects"]);
    assert_eq!(shutter["gather_points"]["time_samples"], 0);
    assert!(
        img_plain == img_shutter,
        "a shutter without motion changed the image"
    );
    let (moving, img_moving) = stats(
        &dir,
        &format!("{CAMERA}shutter = [0.0, 1.0]\n{mesh}[mesh.motion]\ntranslate = [0.1, 0.0, 0.0]\n{tail}"),
        "moving.toml",
    );
    assert_eq!(
        moving["effects"],
        serde_json::json!(["antialiasing", "motion_blur"])
    );
    assert_eq!(
        moving["gather_points"]["time_samples"],
        moving["gather_points"]["surface"]
    );
    assert!(img_plain != img_moving);
}

/// Bad shutters and motions are input errors naming the file and line, exit 2.
#[test]
fn bad_motion_is_an_input_error() {
    let mesh = "[[mesh]]\nfile = \"CornellBox-Original.obj\"\n";
    let cases = [
        ("motion_no_shutter", format!("{CAMERA}{mesh}[mesh.motion]\ntranslate = [1, 0, 0]\n"), 10),
        ("shutter_reversed", format!("{CAMERA}shutter = [1.0, 0.5]\n{mesh}"), 8),
        ("shutter_nan", format!("{CAMERA}shutter = [0.0, nan]\n{mesh}"), 8),
        ("motion_unknown_key", format!("{CAMERA}shutter = [0.0, 1.0]\n{mesh}[mesh.motion]\nspeed = 3\n"), 12),
        ("motion_empty", format!("{CAMERA}shutter = [0.0, 1.0]\n{mesh}[mesh.motion]\npivot = [0, 0, 0]\n"), 11),
        ("motion_angle_no_axis", format!("{CAMERA}shutter = [0.0, 1.0]\n{mesh}[mesh.motion]\nrotate_angle = 30\n"), 11),
        ("motion_zero_axis", format!("{CAMERA}shutter = [0.0, 1.0]\n{mesh}[mesh.motion]\nrotate_angle = 30\nrotate_axis = [0, 0, 0]\n"), 11),
        ("motion_steps", format!("{CAMERA}shutter = [0.0, 1.0]\n{mesh}[mesh.motion]\ntranslate = [1, 0, 0]\nsteps = 1\n"), 11),
        ("motion_translate_inf", format!("{CAMERA}shutter = [0.0, 1.0]\n{mesh}[mesh.motion]\ntranslate = [inf, 0, 0]\n"), 11),
    ];
    for (name, text, line) in cases {
        expect_input_error_with(name, &|_| {}, &text, "scene.toml", Some(line), &[]);
    }
}

/// Shutter times are keyed by pixel: a moving scene renders bit-identically on 1 and 2
/// threads.
#[test]
fn motion_blur_is_deterministic_across_threads() {
    let dir = scratch("motion_threads");
    let scene = repo().join("scenes/cornell_motion/scene.toml");
    let mut imgs = Vec::new();
    for threads in ["1", "2"] {
        let out = dir.join(format!("t{threads}.exr"));
        manylight()
            .args(["--threads", threads, "render"])
            .arg(&scene)
            .arg("--out")
            .arg(&out)
            .args([
                "--width", "16", "--height", "16", "--spp", "4", "--vpls", "300",
            ])
            .args(["--method", "lightcuts", "-q"])
            .run_ok();
        imgs.push(manylight::film::read_exr(&out).expect("exr").pixels);
    }
    assert!(imgs[0] == imgs[1], "1 and 2 threads differ");
}
