//! Homogeneous participating media: volume gather points against a 1-D quadrature of the
//! single-scattering integral, camera-ray transmittance against `e^{−σt·d}`, medium VPLs'
//! power against closed forms, the fog Cornell box through every solver (Lightcuts against
//! brute force on identical VPLs and points), a zero medium equal to none, and the
//! stats/effects and scene-file errors.

use crate::common::*;
use crate::common::{manylight, scratch};
use glam::{DVec3, Vec3};
use manylight::film::metrics;
use manylight::gather;
use manylight::light;
use manylight::math::{luminance, Rgb};
use manylight::scene::{Medium, Overrides, Scene};
use manylight::solver::Method;
use manylight::visibility;
use std::f64::consts::PI;

/// A Lambertian floor `[-10,10]²` at y = 0, albedo `rho`, lit by one point light, seen
/// from above; the medium fills all of space.
fn lit_floor(rho: f32, light: Vec3, intensity: f32, medium: Medium) -> Scene {
    let mut b = SceneBuilder::new();
    let m = b.material(Rgb::splat(rho), Rgb::ZERO);
    let p = |x: f32, z: f32| Vec3::new(x, 0.0, z);
    b.quad(p(-10., -10.), p(-10., 10.), p(10., 10.), p(10., -10.), m);
    b.point(light, Rgb::splat(intensity));
    let mut scene = b.build(
        camera(Vec3::new(0.0, 3.0, 4.0), Vec3::ZERO, 16, 12),
        vpl(0, 0, 1),
    );
    scene.medium = Some(medium);
    scene
}

/// Radiance along the camera ray `o + s·d` (unit `d`) in an unbounded medium over the
/// floor: the single-scattering integral `∫₀^{t_hit} σs/(4π)·I·e^{−σt(s + r(s))}/r(s)² ds`
/// by composite Simpson (20,000 intervals, f64) plus the floor's reflected light
/// `e^{−σt·t_hit}·ρ/π·I·cosθ/r²·e^{−σt·r}`.
fn quadrature(o: DVec3, d: DVec3, light: DVec3, i: f64, rho: f64, sa: f64, ss: f64) -> f64 {
    let st = sa + ss;
    let t_hit = -o.y / d.y;
    let f = |s: f64| {
        let r = (light - (o + d * s)).length();
        ss / (4.0 * PI) * i * (-st * (s + r)).exp() / (r * r)
    };
    let n = 20_000;
    let h = t_hit / n as f64;
    let mut sum = f(0.0) + f(t_hit);
    for k in 1..n {
        sum += f(k as f64 * h) * if k % 2 == 1 { 4.0 } else { 2.0 };
    }
    let volume = sum * h / 3.0;
    let x = o + d * t_hit;
    let to = light - x;
    let r = to.length();
    let surface = (-st * t_hit).exp() * rho / PI * i * (to.y / r) / (r * r) * (-st * r).exp();
    volume + surface
}

/// Renders `scene` with `kind` on `backend`, returning the film and the gather buffer.
fn render(
    scene: &Scene,
    kind: &'static Method,
    backend: visibility::BackendKind,
) -> (manylight::film::Film, gather::GatherBuffer) {
    let vis = visibility::build(backend, scene.geometry()).expect("backend");
    let (lights, _) = light::generate(scene, vis.as_ref());
    solve_defaults(scene, vis.as_ref(), &lights, kind, 1, 1)
}

/// One point light in fog over a floor: every pixel of every solver (on every backend for
/// brute force) matches the quadrature of the in-scattered plus transmitted surface
/// radiance within 1% (256 stratified volume points per camera ray; measured worst error
/// ~0.1%); volume points are there, 256 per pixel.
#[test]
fn in_scattering_matches_quadrature() {
    let (rho, i, sa, ss) = (0.5f32, 10.0f32, 0.1f32, 0.3f32);
    // Off to the side, outside the view: no camera ray passes near the light.
    let light_pos = Vec3::new(-4.0, 1.5, 0.5);
    let scene = lit_floor(rho, light_pos, i, Medium::new(sa, ss, None, 256));
    let cam = &scene.camera;
    let mut worst = 0.0f64;
    let mut runs = backends()
        .into_iter()
        .map(|b| (&BRUTE, b))
        .collect::<Vec<_>>();
    runs.extend(
        manylight::solver::METHODS
            .iter()
            .filter(|k| k.name != "brute")
            .map(|&k| (k, fast_backend())),
    );
    for (kind, backend) in runs {
        let (film, g) = render(&scene, kind, backend);
        assert_eq!(g.volume_points(), 256 * g.pixels(), "{kind}/{backend}");
        for p in 0..g.pixels() {
            let (x, y) = (p % cam.width, p / cam.width);
            let ray = cam.ray(x as f32 + 0.5, y as f32 + 0.5);
            let want = quadrature(
                ray.origin.as_dvec3(),
                ray.dir.as_dvec3().normalize(),
                light_pos.as_dvec3(),
                f64::from(i),
                f64::from(rho),
                f64::from(sa),
                f64::from(ss),
            );
            let got = f64::from(film.pixels[p].x);
            let err = (got - want).abs() / want;
            worst = worst.max(err);
            assert!(
                err < 0.01,
                "{kind}/{backend}: pixel {p}: got {got}, quadrature {want}"
            );
        }
    }
    eprintln!("in-scattering vs quadrature: worst relative error {worst:.2e}");
}

/// A purely absorbing medium: each pixel is the closed form of the lit floor times the
/// transmittance `e^{−σt·(t_hit + r)}` of the camera ray and of the shadow segment; no
/// volume points (σs = 0).
#[test]
fn absorbing_medium_attenuates_by_transmittance() {
    let (rho, i, sa) = (0.5f32, 10.0f32, 0.4f32);
    let light_pos = Vec3::new(0.5, 2.0, -0.3);
    let scene = lit_floor(rho, light_pos, i, Medium::new(sa, 0.0, None, 4));
    let cam = &scene.camera;
    for backend in backends() {
        let (film, g) = render(&scene, &BRUTE, backend);
        assert_eq!(g.volume_points(), 0);
        for p in 0..g.pixels() {
            let (x, y) = (p % cam.width, p / cam.width);
            let ray = cam.ray(x as f32 + 0.5, y as f32 + 0.5);
            let want = quadrature(
                ray.origin.as_dvec3(),
                ray.dir.as_dvec3().normalize(),
                light_pos.as_dvec3(),
                f64::from(i),
                f64::from(rho),
                f64::from(sa),
                0.0,
            );
            let got = f64::from(film.pixels[p].x);
            assert!(
                (got - want).abs() <= 1e-3 * want,
                "{backend}: pixel {p}: got {got}, want {want}"
            );
        }
    }
}

/// Medium VPLs carry the scattered power: a point light of power `P` in an unbounded
/// medium with no geometry deposits, over its paths, `α·P` at the first collision (exactly:
/// every path collides) and `P·(α + α² + α³)` in expectation with three bounces (Russian
/// roulette on α), all as omni VPLs.
#[test]
fn medium_vpls_carry_the_scattered_power() {
    let (sa, ss, i) = (0.2f32, 0.6f32, 2.0f32);
    let alpha = f64::from(ss / (sa + ss));
    let p = 4.0 * PI * f64::from(i);
    for (bounces, want) in [
        (1u32, alpha * p),
        (3, p * (alpha + alpha.powi(2) + alpha.powi(3))),
    ] {
        let mut scene = lone_light(i).build(
            camera(Vec3::new(0.0, 0.0, 5.0), Vec3::ZERO, 4, 4),
            vpl(0, bounces, 7),
        );
        scene.medium = Some(Medium::new(sa, ss, None, 1));
        let vis = visibility::build(fast_backend(), scene.geometry()).expect("backend");
        let paths = 20_000;
        let (set, stats) = light::generate_paths(&scene, vis.as_ref(), paths);
        // The exact point light plus the medium VPLs.
        assert_eq!(set.omni.len(), 1 + stats.medium);
        let got: f64 = set.omni[1..]
            .iter()
            .map(|l| 4.0 * PI * f64::from(l.intensity.x))
            .sum();
        let tol = if bounces == 1 { 1e-4 } else { 0.02 };
        assert!(
            (got - want).abs() <= tol * want,
            "{bounces} bounces: medium VPL power {got}, want {want}"
        );
    }
}

/// A point light of intensity `i` at the origin and one tiny triangle far away (so the
/// scene has bounds).
fn lone_light(i: f32) -> SceneBuilder {
    let mut b = SceneBuilder::new();
    b.point(Vec3::ZERO, Rgb::splat(i));
    let m = b.material(Rgb::splat(0.5), Rgb::ZERO);
    b.tri(
        Vec3::new(50.0, 0.0, 0.0),
        Vec3::new(50.0, 0.01, 0.0),
        Vec3::new(50.0, 0.0, 0.01),
        m,
    );
    b
}

/// Surface VPLs are attenuated by their flight: a point light at the centre of the
/// closed box `[-1,1]³` (albedo ρ) in an absorbing medium deposits first-bounce VPLs of
/// total power `ρ·P·E[e^{−σa·r(ω)}]` over uniform directions ω (`r` the distance to the
/// box, `1/max|ω_i|`), the expectation by a 2-D midpoint rule over the sphere.
#[test]
fn surface_vpls_are_attenuated_by_their_flight() {
    let (rho, sa, i) = (0.5f32, 0.7f32, 1.0f32);
    let mut b = closed_box(rho, Rgb::ZERO, 0.1);
    b.point(Vec3::ZERO, Rgb::splat(i));
    let mut scene = b.build(
        camera(Vec3::new(0.0, 0.0, 0.5), Vec3::new(0.0, 0.0, -1.0), 4, 4),
        vpl(0, 1, 3),
    );
    scene.medium = Some(Medium::new(sa, 0.0, None, 1));
    let vis = visibility::build(fast_backend(), scene.geometry()).expect("backend");
    let paths = 40_000;
    let (set, _) = light::generate_paths(&scene, vis.as_ref(), paths);
    let got: f64 = set
        .oriented
        .iter()
        .map(|l| PI * f64::from(l.intensity.x))
        .sum();
    // E[e^{−σ r}] over the sphere: midpoint rule in (cos θ, φ).
    let n = 800;
    let mut e = 0.0;
    for a in 0..n {
        let z = -1.0 + 2.0 * (a as f64 + 0.5) / n as f64;
        let s = (1.0 - z * z).sqrt();
        for c in 0..n {
            let phi = 2.0 * PI * (c as f64 + 0.5) / n as f64;
            let w = DVec3::new(s * phi.cos(), s * phi.sin(), z);
            let r = 1.0 / w.abs().max_element();
            e += (-f64::from(sa) * r).exp();
        }
    }
    e /= (n * n) as f64;
    let want = f64::from(rho) * 4.0 * PI * f64::from(i) * e;
    assert!(
        (got - want).abs() <= 0.02 * want,
        "surface VPL power {got}, want {want} (E[T] = {e})"
    );
    // Without the medium the same paths give ρ·P.
    scene.medium = None;
    let (set, _) = light::generate_paths(&scene, vis.as_ref(), paths);
    let free: f64 = set
        .oriented
        .iter()
        .map(|l| PI * f64::from(l.intensity.x))
        .sum();
    let p = f64::from(rho) * 4.0 * PI * f64::from(i);
    assert!((free - p).abs() <= 1e-3 * p, "{free} vs {p}");
}

fn fog_scene(size: usize, vpls: usize) -> Scene {
    let ov = Overrides {
        width: Some(size),
        height: Some(size),
        vpls: Some(vpls),
        ..Default::default()
    };
    Scene::load(&repo().join("scenes/cornell_fog/scene.toml"), &ov).expect("fog scene")
}

/// The bundled fog box renders with volume gather points and medium VPLs; on identical
/// VPLs and gather points Lightcuts is within the usual band of brute force (mean relative
/// error < 3%, as in `lightcuts`), and the sampling methods give finite, non-negative
/// images whose means are within 25% of brute force's (as in `hard_cases`).
#[test]
fn fog_box_lightcuts_against_brute_force() {
    let scene = fog_scene(24, 600);
    let vis = visibility::build(fast_backend(), scene.geometry()).expect("backend");
    let (lights, stats) = light::generate(&scene, vis.as_ref());
    assert!(stats.medium > 0, "no medium VPLs");
    assert_eq!(lights.omni.len(), stats.medium);
    let i = inputs(&scene, vis.as_ref(), lights, 1, scene.vpl.seed);
    let g = &i.gather;
    assert!(g.volume_points() > 3 * g.pixels(), "{}", g.volume_points());
    let run = |kind: &'static Method| {
        let r = solve(&i, (kind.defaults)().as_ref());
        (r.film, r.stats, r.time_s)
    };
    let (reference, bs, bt) = run(&BRUTE);
    let ref_mean = luminance(reference.mean().as_vec3());
    assert!(ref_mean > 0.0 && reference.count_nonfinite() == 0);
    for &kind in manylight::solver::METHODS
        .iter()
        .filter(|k| k.name != "brute")
    {
        let (film, st, t) = run(kind);
        assert_eq!(film.count_nonfinite(), 0, "{kind}");
        assert!(film.pixels.iter().all(|p| p.min_element() >= 0.0), "{kind}");
        let m = metrics::diff(&film, &reference).expect("same size");
        let mean = luminance(film.mean().as_vec3());
        eprintln!(
            "fog {kind}: mean rel error {:.4}, mean {mean:.4} (brute {ref_mean:.4}), {} rays (brute {}), {t:.2} s (brute {bt:.2} s), {:?}",
            m.mean_rel_error,
            st.shadow_rays,
            bs.shadow_rays,
            st.extra.get("avg_cut_size")
        );
        if matches!(kind.name, "lightcuts" | "mdlc") {
            assert!(m.mean_rel_error < 0.03, "{kind}: {}", m.mean_rel_error);
        } else {
            assert!(
                (mean / ref_mean - 1.0).abs() < 0.25,
                "{kind}: mean {mean} vs {ref_mean}"
            );
        }
    }
}

/// σa = σs = 0: the fog scene renders as the scene without a medium (same VPLs, same
/// surface points, no volume points, the same image within float noise).
#[test]
fn zero_medium_equals_no_medium() {
    let mut fog = fog_scene(16, 300);
    let region = fog.medium.and_then(|m| m.region);
    fog.medium = Some(Medium::new(0.0, 0.0, region, 4));
    let mut plain = fog.clone();
    plain.medium = None;
    let vis = visibility::build(fast_backend(), fog.geometry()).expect("backend");
    let (l_fog, _) = light::generate(&fog, vis.as_ref());
    let (l_plain, _) = light::generate(&plain, vis.as_ref());
    assert_eq!(l_fog, l_plain);
    let i_fog = inputs(&fog, vis.as_ref(), l_plain.clone(), 1, 1);
    let i_plain = inputs(&plain, vis.as_ref(), l_plain, 1, 1);
    assert_eq!(i_fog.gather.volume_points(), 0);
    assert_eq!(i_fog.gather.points.len(), i_plain.gather.points.len());
    for kind in [&BRUTE, &LIGHTCUTS] {
        let img = |i: &manylight::solver::Inputs<'_>| solve(i, (kind.defaults)().as_ref()).film;
        let (a, b) = (img(&i_fog), img(&i_plain));
        let m = metrics::diff(&a, &b).expect("same size");
        assert!(m.max_rel_error < 1e-5, "{kind}: {}", m.max_rel_error);
    }
}

fn stats(dir: &std::path::Path, scene: &std::path::Path) -> serde_json::Value {
    let out = dir.join("stats.json");
    manylight()
        .arg("render")
        .arg(scene)
        .args(["--out"])
        .arg(dir.join("out.exr"))
        .args(["--width", "12", "--height", "12", "--vpls", "100"])
        .args(["--method", "lightcuts", "-q", "--stats"])
        .arg(&out)
        .run_ok();
    serde_json::from_str(&std::fs::read_to_string(out).expect("stats")).expect("json")
}

/// A plain scene has no volume gather points and no "medium" effect; the fog scene has
/// both (4 volume points per camera ray through the box: every pixel sees into it).
#[test]
fn stats_report_medium_only_when_present() {
    let dir = scratch("media_stats");
    let plain = stats(&dir, &repo().join("scenes/cornell_mcguire/scene.toml"));
    assert_eq!(plain["effects"], serde_json::json!([]));
    assert_eq!(plain["gather_points"]["volume"], 0);
    let fog = stats(&dir, &repo().join("scenes/cornell_fog/scene.toml"));
    assert_eq!(fog["effects"], serde_json::json!(["medium"]));
    assert_eq!(fog["gather_points"]["volume_per_pixel"], 4.0);
    assert!(fog["vpls"]["medium"].as_u64().expect("count") > 0);
}

/// Bad `[[medium]]` tables: one line naming the file and line, exit code 2.
#[test]
fn bad_media_are_input_errors() {
    let dir = scratch("media_bad");
    let head = "[camera]\nposition = [0.0, 1.0, 6.8]\ntarget = [0.0, 1.0, 0.0]\nfov_y = 19.5\nwidth = 8\nheight = 8\n";
    let cases = [
        ("[[medium]]\nsigma_a = -0.1\nsigma_s = 0.2\n", "sigma_a", 8),
        ("[[medium]]\nsigma_a = 0.1\nsigma_s = nan\n", "sigma_s", 9),
        ("[[medium]]\nsigma_a = 0.1\nsigma_s = 0.2\ng = 0.5\n", "isotropic", 10),
        ("[[medium]]\nsigma_a = 0.1\nsigma_s = 0.2\nbox = [[1.0, 0.0, 0.0], [0.0, 1.0, 1.0]]\n", "box", 10),
        ("[[medium]]\nsigma_a = 0.1\nsigma_s = 0.2\nsamples = 0\n", "samples", 10),
        ("[[medium]]\nsigma_a = 0.1\nsigma_s = 0.2\ndensity = 1.0\n", "density", 10),
        ("[[medium]]\nsigma_a = 0.1\nsigma_s = 0.2\n[[medium]]\nsigma_a = 0.1\nsigma_s = 0.2\n", "only one", 10),
        ("[[light]]\ntype = \"directional\"\ndirection = [0.0, -1.0, 0.0]\nirradiance = [1.0, 1.0, 1.0]\n[[medium]]\nsigma_a = 0.1\nsigma_s = 0.2\n", "box", 11),
    ];
    for (k, (text, word, line)) in cases.iter().enumerate() {
        let path = dir.join(format!("bad{k}.toml"));
        std::fs::write(&path, format!("{head}{text}")).expect("write");
        let res = manylight()
            .arg("render")
            .arg(&path)
            .arg("--out")
            .arg(dir.join("bad.exr"))
            .output()
            .expect("run");
        let err = String::from_utf8_lossy(&res.stderr);
        assert_eq!(res.status.code(), Some(2), "case {k}: {err}");
        assert!(
            err.contains(&format!("bad{k}.toml:{line}")) && err.contains(word),
            "case {k}: {err}"
        );
        assert!(!err.contains("panicked"), "case {k}: {err}");
    }
}

/// Volume gather points and medium VPLs are keyed by pixel and path: the same seed gives
/// bit-identical gather points, VPLs and images on 1 and 2 threads.
#[test]
fn fog_is_bit_identical_across_thread_counts() {
    let scene = fog_scene(12, 300);
    let vis = visibility::build(fast_backend(), scene.geometry()).expect("backend");
    let a = crate::common::same_on_one_and_two_threads("fog", || {
        let (lights, _) = light::generate(&scene, vis.as_ref());
        let i = inputs(&scene, vis.as_ref(), lights, 1, 1);
        let film = solve(&i, (LIGHTCUTS.defaults)().as_ref()).film;
        let (g, lights) = (&i.gather, i.lights.clone());
        let pts: Vec<[f32; 4]> = g
            .points
            .iter()
            .map(|p| [p.position.x, p.position.y, p.position.z, p.weight])
            .collect();
        (lights, pts, film.pixels)
    });
    assert!(!a.0.omni.is_empty());
}
