//! Environment lights against closed forms: the furnace (a diffuse sphere under a constant
//! environment reflects `ρ·L`), a one-texel map against the matching directional light,
//! escaping camera rays seeing the map, and indirect VPLs from environment paths.

use crate::common::*;
use glam::Vec3;
use indicatif::ProgressBar;
use manylight::film::Film;
use manylight::gather;
use manylight::light::environment::Environment;
use manylight::light::{self, LightSet};
use manylight::math::Rgb;
use manylight::scene::{Scene, SceneParts};
use manylight::solver::cut::spot::SpotMode;
use manylight::solver::lightcuts::LightcutsSettings;
use manylight::solver::{Method, Settings};
use manylight::visibility;
use std::f32::consts::PI;

/// A UV sphere of radius `r` at the origin, `n` segments, flat facets facing outwards.
fn sphere(b: &mut SceneBuilder, r: f32, n: usize, m: u32) {
    let p = |i: usize, j: usize| {
        let theta = PI * i as f32 / n as f32;
        let phi = 2.0 * PI * j as f32 / (2 * n) as f32;
        r * Vec3::new(
            theta.sin() * phi.cos(),
            theta.cos(),
            theta.sin() * phi.sin(),
        )
    };
    for i in 0..n {
        for j in 0..2 * n {
            let (a, bb, c, d) = (p(i, j), p(i + 1, j), p(i + 1, j + 1), p(i, j + 1));
            // Counter-clockwise seen from outside.
            if i + 1 < n {
                b.tri(a, c, bb, m);
            }
            if i > 0 {
                b.tri(a, d, c, m);
            }
        }
    }
}

fn render(
    scene: &Scene,
    lights: &LightSet,
    method: &'static Method,
) -> (Film, gather::GatherBuffer) {
    let vis = visibility::build(fast_backend(), scene.geometry()).expect("backend");
    solve_defaults(scene, vis.as_ref(), lights, method, 1, 1)
}

/// Furnace: a sphere of albedo ρ under a constant environment of radiance L, direct light
/// only, reflects exactly ρ·L at every point; the background is L.
#[test]
fn furnace_sphere_reflects_rho_times_l() {
    let (rho, l) = (0.6f32, Rgb::new(1.0, 0.5, 0.25));
    let mut b = SceneBuilder::new();
    let m = b.material(Rgb::splat(rho), Rgb::ZERO);
    sphere(&mut b, 1.0, 24, m);
    let scene = Scene::assemble(SceneParts {
        environment: Some(Environment::constant(l, 16384)),
        ..b.parts(
            camera(Vec3::new(0.0, 0.0, 4.0), Vec3::ZERO, 24, 24),
            vpl(0, 0, 7),
        )
    });
    let vis = visibility::build(fast_backend(), scene.geometry()).expect("backend");
    let lights = light::generate(&scene, vis.as_ref()).0;
    assert_eq!(lights.directional.len(), 16384);
    for method in [&BRUTE, &LIGHTCUTS] {
        let (f, g) = render(&scene, &lights, method);
        let (mut worst, mut sum, mut n) = (0.0f32, Rgb::ZERO, 0);
        for (p, px) in f.pixels.iter().enumerate() {
            if g.pixel_points(p).is_empty() {
                assert_eq!(*px, l, "background pixel {p} sees the environment");
                continue;
            }
            let rel = ((*px - l * rho) / (l * rho)).abs().max_element();
            worst = worst.max(rel);
            sum += *px;
            n += 1;
        }
        let mean = sum / n as f32;
        let mean_rel = ((mean - l * rho) / (l * rho)).abs().max_element();
        eprintln!("{method}: {n} sphere pixels, mean rel error {mean_rel:.5}, worst {worst:.5}");
        assert!(n > 100);
        assert!(mean_rel < 0.01, "{method}: mean {mean} vs {}", l * rho);
        // Per pixel: 16384 stratified directions; Lightcuts adds its 2% bound.
        let tol = if method == &BRUTE { 0.02 } else { 0.05 };
        assert!(worst < tol, "{method}: worst pixel off by {worst}");
    }
}

/// A map that is black but for one bright texel lights a floor like the directional light
/// through that texel's centre with irradiance `L_texel · Ω_texel`.
#[test]
fn one_texel_map_matches_a_directional_light() {
    let (w, h) = (64, 32);
    let (tx, ty) = (40, 9);
    let lt = 500.0f32;
    let mut texels = vec![Rgb::ZERO; w * h];
    texels[ty * w + tx] = Rgb::splat(lt);
    let env = Environment::new(w, h, texels, 0.0, 256);
    let edge = |y: usize| (PI * y as f32 / h as f32).cos();
    let omega = 2.0 * PI / w as f32 * (edge(ty) - edge(ty + 1));
    let theta = PI * (ty as f32 + 0.5) / h as f32;
    let phi = 2.0 * PI * (tx as f32 + 0.5) / w as f32;
    let towards = Vec3::new(
        theta.sin() * phi.cos(),
        theta.cos(),
        theta.sin() * phi.sin(),
    );

    let build = |with_env: bool| {
        let mut b = SceneBuilder::new();
        let m = b.material(Rgb::splat(0.5), Rgb::ZERO);
        let p = |x: f32, z: f32| Vec3::new(x, 0.0, z);
        b.quad(p(-2., -2.), p(-2., 2.), p(2., 2.), p(2., -2.), m);
        if !with_env {
            b.directional(-towards, Rgb::splat(lt * omega));
        }
        let mut parts = b.parts(
            camera(Vec3::new(0.0, 3.0, 3.0), Vec3::ZERO, 16, 16),
            vpl(0, 0, 3),
        );
        if with_env {
            parts.environment = Some(env.clone());
        }
        Scene::assemble(parts)
    };
    let (se, sd) = (build(true), build(false));
    let vis = visibility::build(fast_backend(), se.geometry()).expect("backend");
    let le = light::generate(&se, vis.as_ref()).0;
    let ld = light::generate(&sd, vis.as_ref()).0;
    let (fe, ge) = render(&se, &le, &BRUTE);
    let (fd, _) = render(&sd, &ld, &BRUTE);
    for p in 0..fe.pixels.len() {
        if ge.pixel_points(p).is_empty() {
            continue;
        }
        let (a, b) = (fe.pixels[p], fd.pixels[p]);
        assert!(
            ((a - b) / b).abs().max_element() < 0.01,
            "pixel {p}: environment {a} vs directional {b}"
        );
    }
}

/// With bounces, environment light paths deposit indirect VPLs carrying the flux the
/// surfaces reflect.
#[test]
fn environment_paths_deposit_indirect_vpls() {
    let mut b = SceneBuilder::new();
    let m = b.material(Rgb::splat(0.8), Rgb::ZERO);
    let p = |x: f32, y: f32, z: f32| Vec3::new(x, y, z);
    b.quad(
        p(-2., 0., -2.),
        p(-2., 0., 2.),
        p(2., 0., 2.),
        p(2., 0., -2.),
        m,
    );
    let scene = Scene::assemble(SceneParts {
        environment: Some(Environment::constant(Rgb::ONE, 64)),
        ..b.parts(
            camera(Vec3::new(0.0, 3.0, 3.0), Vec3::ZERO, 8, 8),
            vpl(2000, 2, 5),
        )
    });
    let vis = visibility::build(fast_backend(), scene.geometry()).expect("backend");
    let (set, stats) = light::generate(&scene, vis.as_ref());
    assert_eq!(set.directional.len(), 64);
    assert!(stats.indirect >= 2000, "{stats:?}");
    // A (two-sided) floor of albedo ρ under a uniform environment receives E = π·L on each
    // side; the VPLs on each side carry ρ·E·A in total (the flux leaving that side).
    for side in [1.0f32, -1.0] {
        let total: f64 = set
            .oriented
            .iter()
            .filter(|v| v.normal.y * side > 0.0)
            .map(|v| f64::from(v.intensity.x) * std::f64::consts::PI)
            .sum();
        let want = 0.8 * std::f64::consts::PI * 16.0;
        assert!(
            (total / want - 1.0).abs() < 0.05,
            "side {side}: VPL flux {total} vs {want}"
        );
    }
}

/// Scene files load maps (OpenEXR) with scale and rotation, constant environments, and
/// refuse bad ones with the file and line.
#[test]
fn scene_files_load_environment_maps() {
    use manylight::scene::Overrides;
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("env_scene");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("dir");
    let map =
        Film::from_pixels(8, 4, (0..32).map(|i| Vec3::splat(i as f32)).collect()).expect("film");
    manylight::film::write_exr(&dir.join("sky.exr"), &map, &[]).expect("exr");
    let head = "[camera]\nposition = [0.0, 0.0, 3.0]\ntarget = [0.0, 0.0, 0.0]\nfov_y = 40.0\nwidth = 4\nheight = 4\n";
    let load = |light: &str, vpl: &str| {
        let path = dir.join("scene.toml");
        std::fs::write(&path, format!("{head}{light}{vpl}")).expect("write");
        Scene::load(&path, &Overrides::default())
    };
    let s = load(
        "[[light]]\ntype = \"environment\"\nfile = \"sky.exr\"\nscale = 2.0\nrotation = 90.0\n",
        "[vpl]\nenv_count = 77\n",
    )
    .expect("scene");
    let env = s.environment().expect("environment");
    assert_eq!((env.width, env.height, env.vpl_count), (8, 4, 77));
    assert_eq!(env.texels[5], Vec3::splat(10.0), "scale applies");
    assert!((env.rotation - std::f32::consts::FRAC_PI_2).abs() < 1e-6);
    let s = load(
        "[[light]]\ntype = \"environment\"\nradiance = [1.0, 2.0, 3.0]\n",
        "",
    )
    .expect("scene");
    assert_eq!(
        s.environment().map(|e| e.vpl_count),
        Some(manylight::scene::DEFAULT_ENV_VPLS)
    );
    for (light, vpl, what) in [
        (
            "[[light]]\ntype = \"environment\"\nfile = \"missing.exr\"\n",
            "",
            "scene.toml:7: environment file \"missing.exr\": ",
        ),
        // Texels out of bounds name the scene's line and the file.
        (
            "[[light]]\ntype = \"environment\"\nfile = \"sky.exr\"\nscale = 1e30\n",
            "",
            "scene.toml:7: environment file \"sky.exr\": ",
        ),
        ("[[light]]\ntype = \"environment\"\n", "", "scene.toml:7"),
        (
            "[[light]]\ntype = \"environment\"\nradiance = [1.0, -1.0, 1.0]\n",
            "",
            "scene.toml:7",
        ),
        (
            "[[light]]\ntype = \"environment\"\nradiance = [1.0, 1.0, 1.0]\n",
            "[vpl]\nenv_count = 0\n",
            "scene.toml:11",
        ),
    ] {
        let e = load(light, vpl).err().expect("an error").to_string();
        assert!(e.contains(what), "{e} does not name {what}");
    }
}

/// `type = "sun_sky"`: a Preetham sky as the environment plus the sun disc as directional
/// lights; bad parameters are refused with their line.
#[test]
fn sun_sky_becomes_environment_and_sun_lights() {
    use manylight::scene::Overrides;
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("sun_sky");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("dir");
    let head = "[camera]\nposition = [0.0, 0.0, 3.0]\ntarget = [0.0, 0.0, 0.0]\nfov_y = 40.0\nwidth = 4\nheight = 4\n";
    let load = |light: &str| {
        let path = dir.join("scene.toml");
        std::fs::write(&path, format!("{head}{light}")).expect("write");
        Scene::load(&path, &Overrides::default())
    };
    let s = load("[[light]]\ntype = \"sun_sky\"\nsun_direction = [0.5, 0.5, 0.2]\nsun_irradiance = [80.0, 80.0, 80.0]\nsun_scale = 2.0\n")
        .expect("scene");
    assert_eq!(s.directional.len(), manylight::light::sky::SUN_VPLS);
    let total: Rgb = s.directional.iter().map(|d| d.irradiance).sum();
    assert!((total.x - 160.0).abs() < 1e-2, "{total}");
    let env = s.environment().expect("sky");
    // The sky is black below the horizon and bright above.
    assert_eq!(env.eval(-Vec3::Y), Rgb::ZERO);
    assert!(env.eval(Vec3::Y).min_element() > 0.0);
    for (light, line) in [
        ("[[light]]\ntype = \"sun_sky\"\nsun_direction = [0.0, 1.0, 0.0]\nturbidity = 0.5\n", 7),
        ("[[light]]\ntype = \"sun_sky\"\nsun_direction = [0.0, 0.0, 0.0]\n", 7),
        ("[[light]]\ntype = \"sun_sky\"\nsun_direction = [0.0, 1.0, 0.0]\n[[light]]\ntype = \"environment\"\nradiance = [1.0, 1.0, 1.0]\n", 10),
    ] {
        let e = load(light).err().expect("an error").to_string();
        assert!(e.contains(&format!("scene.toml:{line}")), "{e}");
    }
}

/// `map_Ke`: a textured emitter emits `Ke × texture`, its VPLs are drawn in proportion to
/// the emitted power (dense where the texture is bright), and their total power is the
/// emitter's.
#[test]
fn textured_emitter_samples_by_texel_power() {
    use manylight::scene::Overrides;
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("map_ke");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("dir");
    // 2×1 texels, white and black: bilinear, wrapped, L(u) is a triangle wave, 1 at
    // u = 0.25 and 0 at u = 0.75 (mean 1/2).
    image::RgbImage::from_fn(2, 1, |x, _| {
        image::Rgb(if x == 0 { [255; 3] } else { [0; 3] })
    })
    .save(dir.join("tex.png"))
    .expect("png");
    std::fs::write(
        dir.join("lamp.mtl"),
        "newmtl lamp\nKd 0 0 0\nKe 2 2 2\nmap_Ke tex.png\nnewmtl floor\nKd 0.5 0.5 0.5\n",
    )
    .expect("mtl");
    // A 2×2 emitter at y = 1 facing down (u along x), over a floor.
    std::fs::write(
        dir.join("lamp.obj"),
        "mtllib lamp.mtl\nv -1 1 -1\nv 1 1 -1\nv 1 1 1\nv -1 1 1\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n\
         v -2 0 -2\nv 2 0 -2\nv 2 0 2\nv -2 0 2\n\
         usemtl lamp\nf 1/1 2/2 3/3 4/4\nusemtl floor\nf 5 8 7 6\n",
    )
    .expect("obj");
    std::fs::write(
        dir.join("scene.toml"),
        "[camera]\nposition = [0.0, 0.5, 3.0]\ntarget = [0.0, 1.0, 0.0]\nfov_y = 60.0\nwidth = 32\nheight = 32\n\
         [[mesh]]\nfile = \"lamp.obj\"\n[vpl]\ncount = 20000\nmax_bounces = 0\n",
    )
    .expect("scene");
    let scene = Scene::load(&dir.join("scene.toml"), &Overrides::default()).expect("scene");
    assert_eq!(scene.emitters().len(), 2);
    // Mean radiance 1 (= 2 × 1/2), so the power is π·1·A.
    let power = scene.area_power();
    assert!((power.x / (PI * 4.0) - 1.0).abs() < 0.02, "power {power}");
    let vis = visibility::build(fast_backend(), scene.geometry()).expect("backend");
    let set = light::generate(&scene, vis.as_ref()).0;
    let total: f32 = set.oriented.iter().map(|v| v.intensity.x * PI).sum();
    assert!(
        (total / power.x - 1.0).abs() < 0.02,
        "VPL power {total} vs {}",
        power.x
    );
    // Density: the quarter around u = 0.25 (x = -0.5, mean L 7/8) against the one around
    // u = 0.75 (x = 0.5, mean L 1/8): 7 times as many VPLs.
    let near = |x0: f32| {
        set.oriented
            .iter()
            .filter(|v| (v.position.x - x0).abs() < 0.25)
            .count()
    };
    let (bright, dark) = (near(-0.5), near(0.5));
    let ratio = bright as f32 / dark.max(1) as f32;
    assert!(
        (5.5..9.0).contains(&ratio),
        "bright {bright} vs dark {dark}"
    );
    // Each VPL carries about the same power (sampling ∝ power): no VPL far above the mean.
    let mean = total / set.oriented.len() as f32;
    let max = set
        .oriented
        .iter()
        .map(|v| v.intensity.x * PI)
        .fold(0.0, f32::max);
    assert!(max < 3.0 * mean, "max {max} vs mean {mean}");
}

/// A spot light over a Lambertian floor: every solver renders the closed form
/// `ρ/π · I · falloff(cos θ_s) · cos θ / d²` (direct light only), black outside the cone;
/// its light paths deposit the flux the closed box reflects.
#[test]
fn spot_light_matches_the_closed_form_in_every_solver() {
    use manylight::scene::SpotLight;
    let rho = 0.5f32;
    let mut b = SceneBuilder::new();
    let m = b.material(Rgb::splat(rho), Rgb::ZERO);
    let p = |x: f32, z: f32| Vec3::new(x, 0.0, z);
    b.quad(p(-3., -3.), p(-3., 3.), p(3., 3.), p(3., -3.), m);
    let mut scene = b.build(
        camera(Vec3::new(0.0, 4.0, 3.0), Vec3::ZERO, 24, 16),
        vpl(0, 0, 1),
    );
    let spot = SpotLight {
        position: Vec3::new(0.3, 1.5, 0.0),
        direction: Vec3::new(0.2, -1.0, 0.1).normalize(),
        intensity: Rgb::new(4.0, 3.0, 2.0),
        cos_inner: 25f32.to_radians().cos(),
        cos_outer: 35f32.to_radians().cos(),
    };
    scene.add_spot_light(spot);
    let vis = visibility::build(fast_backend(), scene.geometry()).expect("backend");
    let lights = light::generate(&scene, vis.as_ref()).0;
    let i = inputs(&scene, vis.as_ref(), lights, 1, 1);
    let g = &i.gather;
    let (mut lit, mut dark) = (0, 0);
    for &method in manylight::solver::METHODS {
        let f = solve(&i, (method.defaults)().as_ref()).film;
        for (pi, px) in f.pixels.iter().enumerate() {
            let Some(gp) = g.pixel_points(pi).first() else {
                continue;
            };
            let d = spot.position - gp.position;
            let want = Rgb::splat(rho / PI)
                * spot.intensity
                * spot.falloff(spot.direction.dot(-d.normalize()))
                * gp.normal.dot(d.normalize())
                / d.length_squared();
            assert!(
                (*px - want).abs().max_element() <= 1e-4 * want.max_element() + 1e-7,
                "{method} pixel {pi}: {px} vs {want}"
            );
            if method == &BRUTE {
                if want.x > 0.0 {
                    lit += 1
                } else {
                    dark += 1
                }
            }
        }
    }
    assert!(
        lit > 20 && dark > 20,
        "the cone edge is in view: {lit} lit, {dark} dark"
    );

    // Indirect: in a closed box, first-bounce VPLs carry ρ × the spot's power.
    let mut scene = closed_box(0.6, Rgb::ZERO, 0.01).build(
        camera(Vec3::new(0.0, 0.0, 0.9), Vec3::ZERO, 4, 4),
        vpl(0, 1, 2),
    );
    let s = SpotLight {
        position: Vec3::new(0.0, 0.5, 0.0),
        direction: -Vec3::Y,
        ..spot
    };
    scene.add_spot_light(s);
    let vis = visibility::build(fast_backend(), scene.geometry()).expect("backend");
    let (set, _) = light::generate_paths(&scene, vis.as_ref(), 40_000);
    let total: f32 = set.oriented.iter().map(|v| v.intensity.x * PI).sum();
    let want = 0.6 * s.power().x;
    assert!(
        (total / want - 1.0).abs() < 0.03,
        "bounce-1 flux {total} vs {want}"
    );
}

#[test]
fn scene_files_load_spot_lights() {
    use manylight::scene::Overrides;
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("spot_scene");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("dir");
    let head = "[camera]\nposition = [0.0, 0.0, 3.0]\ntarget = [0.0, 0.0, 0.0]\nfov_y = 40.0\nwidth = 4\nheight = 4\n";
    let load = |light: &str| {
        let path = dir.join("scene.toml");
        std::fs::write(&path, format!("{head}{light}")).expect("write");
        Scene::load(&path, &Overrides::default())
    };
    let s = load("[[light]]\ntype = \"spot\"\nposition = [0.0, 2.0, 0.0]\ndirection = [0.0, -2.0, 0.0]\nintensity = [5.0, 5.0, 5.0]\ncone_angle = 40.0\nfalloff_start = 30.0\n")
        .expect("scene");
    let sp = s.spot_lights()[0];
    assert_eq!(sp.direction, -Vec3::Y);
    assert!((sp.cos_outer - 40f32.to_radians().cos()).abs() < 1e-6);
    assert_eq!(sp.falloff(1.0), 1.0);
    assert_eq!(sp.falloff(sp.cos_outer - 1e-3), 0.0);
    for light in [
        "[[light]]\ntype = \"spot\"\nposition = [0.0, 2.0, 0.0]\ndirection = [0.0, 0.0, 0.0]\nintensity = [1.0, 1.0, 1.0]\n",
        "[[light]]\ntype = \"spot\"\nposition = [0.0, 2.0, 0.0]\ndirection = [0.0, -1.0, 0.0]\nintensity = [1.0, 1.0, 1.0]\ncone_angle = 20.0\nfalloff_start = 30.0\n",
    ] {
        let e = load(light).err().expect("an error").to_string();
        assert!(e.contains("scene.toml:7"), "{e}");
    }
}

/// Hundreds of spot lights over a floor with an occluder: the spot cut (every method but
/// brute force) stays within the Lightcuts error band of the exact sum, evaluates far
/// fewer spots than there are, and converges to the exact sum as the error goes to 0.
#[test]
fn many_spot_lights_are_cut_within_the_error_band() {
    use manylight::math::keyed_rng;
    use manylight::scene::SpotLight;
    let mut b = SceneBuilder::new();
    let m = b.material(Rgb::splat(0.6), Rgb::ZERO);
    let p = |x: f32, y: f32, z: f32| Vec3::new(x, y, z);
    b.quad(
        p(-3., 0., -3.),
        p(-3., 0., 3.),
        p(3., 0., 3.),
        p(3., 0., -3.),
        m,
    );
    // A floating plate casts shadows of many spots.
    b.quad(
        p(-0.8, 0.6, -0.8),
        p(0.8, 0.6, -0.8),
        p(0.8, 0.6, 0.8),
        p(-0.8, 0.6, 0.8),
        m,
    );
    let mut scene = b.build(
        camera(Vec3::new(0.0, 4.5, 3.5), Vec3::ZERO, 32, 24),
        vpl(0, 0, 1),
    );
    let n = 3000;
    for i in 0..n {
        let mut rng = keyed_rng(7, 77, i);
        let [u, v] = rng.next2();
        let [a, c] = rng.next2();
        let outer = 15.0 + 50.0 * c;
        scene.add_spot_light(SpotLight {
            position: Vec3::new(4.0 * u - 2.0, 1.5 + rng.next_f32(), 4.0 * v - 2.0),
            direction: Vec3::new(0.6 * a - 0.3, -1.0, 0.6 * rng.next_f32() - 0.3).normalize(),
            intensity: Rgb::new(0.03, 0.02, 0.015) * (0.2 + rng.next_f32()),
            cos_inner: (outer * 0.6f32).to_radians().cos(),
            cos_outer: outer.to_radians().cos(),
        });
    }
    let vis = visibility::build(fast_backend(), scene.geometry()).expect("backend");
    let i = inputs(&scene, vis.as_ref(), LightSet::default(), 1, 1);
    let run = |method: &'static Method, error: f32, max_cut: u32| {
        let settings = LightcutsSettings {
            error,
            max_cut,
            ..Default::default()
        };
        let settings: Box<dyn Settings> = match method.name {
            "brute" => (method.defaults)(),
            _ => Box::new(settings),
        };
        // The spot stage has its own setting; brute force keeps its exact sum.
        let spot = match method.name {
            "brute" => SpotMode::Exact,
            _ => SpotMode::Cut { error, max_cut },
        };
        let pb = ProgressBar::hidden();
        let frame = i.frame(spot, None, &pb);
        let manylight::solver::Solved { film: f, stats, .. } =
            manylight::solver::run(&frame, settings.as_ref());
        let cut = stats.extra["spot_avg_cut"].as_f64().expect("spot_avg_cut");
        (f, cut, stats.shadow_rays)
    };
    let (exact, exact_cut, exact_rays) = run(&BRUTE, 0.02, 1000);
    assert_eq!(exact_cut, n as f64, "brute force sums every spot");
    // Spots whose cones differ vary more inside a cluster than VPLs do, so the error at
    // the default threshold is larger than for VPLs (measured 3.8% here), but it falls
    // with the threshold and the cut stays a small share of the spots.
    let mut last = f64::INFINITY;
    for (error, band) in [(0.1f32, 0.15), (0.02, 0.06), (0.005, 0.02)] {
        let (f, cut, rays) = run(&LIGHTCUTS, error, 1000);
        let err = mean_rel_error(&f, &exact);
        eprintln!(
            "{n} spots, error {error}: cut {cut:.1}, mean rel. error {:.2}%, rays {rays} vs {exact_rays}",
            100.0 * err
        );
        assert!(
            err < band && err < last,
            "error {error}: {err} (before: {last})"
        );
        if error >= 0.02 {
            assert!(
                cut < n as f64 / 8.0,
                "error {error}: average spot cut {cut} of {n}"
            );
            assert!(rays * 5 < exact_rays, "{rays} vs {exact_rays} shadow rays");
        }
        last = err;
    }
    let (fine, _, _) = run(&LIGHTCUTS, 1e-7, n as u32);
    let fine_err = mean_rel_error(&fine, &exact);
    assert!(fine_err < 1e-4, "error → 0: {fine_err}");
}

/// Mean over lit pixels of |a − b| / b (channel sums).
fn mean_rel_error(a: &Film, b: &Film) -> f64 {
    let (mut s, mut k) = (0.0, 0usize);
    for (x, y) in a.pixels.iter().zip(&b.pixels) {
        let want = f64::from(y.x + y.y + y.z);
        if want > 1e-6 {
            s += f64::from((*x - *y).abs().element_sum()) / want;
            k += 1;
        }
    }
    assert!(k > 100, "{k} lit pixels");
    s / k as f64
}

/// A Radiance HDR `map_Ke` keeps its linear values above 1 (an 8-bit decode would cap
/// them), and a texel beyond the emission bound is refused at load naming the file.
#[test]
fn hdr_emission_textures_keep_their_range() {
    use manylight::scene::Overrides;
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("map_ke_hdr");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("dir");
    let hdr = |v: f32| {
        let px = vec![image::Rgb([v, v, v]); 4];
        let mut out = Vec::new();
        image::codecs::hdr::HdrEncoder::new(&mut out)
            .encode(&px, 2, 2)
            .expect("encode hdr");
        out
    };
    std::fs::write(dir.join("bright.hdr"), hdr(8.0)).expect("hdr");
    std::fs::write(dir.join("huge.hdr"), hdr(1e30)).expect("hdr");
    let load = |tex: &str| {
        std::fs::write(
            dir.join("lamp.mtl"),
            format!("newmtl lamp\nKd 0 0 0\nKe 1 1 1\nmap_Ke {tex}\n"),
        )
        .expect("mtl");
        std::fs::write(
            dir.join("lamp.obj"),
            "mtllib lamp.mtl\nv -1 1 -1\nv 1 1 -1\nv 1 1 1\nv -1 1 1\nvt 0 0\nvt 1 0\nvt 1 1\n\
             vt 0 1\nusemtl lamp\nf 1/1 2/2 3/3 4/4\n",
        )
        .expect("obj");
        std::fs::write(
            dir.join("scene.toml"),
            "[camera]\nposition = [0.0, 0.5, 3.0]\ntarget = [0.0, 1.0, 0.0]\nfov_y = 60.0\n\
             width = 8\nheight = 8\n[[mesh]]\nfile = \"lamp.obj\"\n",
        )
        .expect("scene");
        Scene::load(&dir.join("scene.toml"), &Overrides::default())
    };
    let scene = load("bright.hdr").expect("scene");
    // Radiance 8 over a 2×2 emitter: power π·8·4.
    let power = scene.area_power();
    assert!((power.x / (PI * 32.0) - 1.0).abs() < 0.01, "power {power}");
    let e = load("huge.hdr").err().expect("refused").to_string();
    assert!(e.contains("huge.hdr") && e.contains("texel"), "{e}");
}
