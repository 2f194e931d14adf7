//! Hard cases stay finite and terminate, through every method of the table (and Lightcuts
//! with reconstruction cuts) on every backend, each image mean within the method's
//! [`Method::tolerance`] of brute force's: empty scenes, no lights, black scenes,
//! coincident lights, lights on the shaded surface, extreme intensities, degenerate
//! triangles and extreme scene scales.

use crate::common::*;
use glam::Vec3;
use manylight::film::Film;
use manylight::light::{self, LightSet, OmniVpl, OrientedVpl};
use manylight::math::Rgb;
use manylight::scene::{Overrides, Scene};
use manylight::solver::lightcuts::reconstruct::ReconstructSettings;
use manylight::solver::lightcuts::LightcutsSettings;
use manylight::solver::Method;
use manylight::visibility;

/// Every solver the library has: a method joins the suite by its line of the table,
/// with its energy tolerance ([`Method::tolerance`]).
fn solvers() -> &'static [&'static Method] {
    manylight::solver::METHODS
}

/// One render of the suite.
struct Rendered {
    backend: visibility::BackendKind,
    method: &'static Method,
    film: Film,
}

/// Renders `scene` with `lights` through every one of `methods` on every backend; checks that the
/// images are finite and non-negative.
fn render_all(methods: &[&'static Method], scene: &Scene, lights: &LightSet) -> Vec<Rendered> {
    let mut out = Vec::new();
    for backend in backends() {
        let vis = visibility::build(backend, scene.geometry()).expect("backend");
        let i = inputs(scene, vis.as_ref(), lights.clone(), 1, 1);
        for &method in methods {
            let film = solve(&i, (method.defaults)().as_ref()).film;
            assert_eq!(
                film.count_nonfinite(),
                0,
                "{backend}/{method}: non-finite pixels"
            );
            assert!(
                film.pixels.iter().all(|p| p.min_element() >= 0.0),
                "{backend}/{method}: negative pixels"
            );
            out.push(Rendered {
                backend,
                method,
                film,
            });
        }
        // Lightcuts with reconstruction cuts (small blocks, so these small images get
        // both sample cuts and reconstruction cuts), judged as Lightcuts.
        let rs = LightcutsSettings {
            reconstruct: Some(ReconstructSettings {
                spacing: 4,
                ..Default::default()
            }),
            ..Default::default()
        };
        let method = &LIGHTCUTS;
        let film = solve(&i, &rs).film;
        assert_eq!(
            film.count_nonfinite(),
            0,
            "{backend}/reconstruct: non-finite pixels"
        );
        assert!(
            film.pixels.iter().all(|p| p.min_element() >= 0.0),
            "{backend}/reconstruct: negative pixels"
        );
        out.push(Rendered {
            backend,
            method,
            film,
        });
    }
    out
}

/// Every method's image mean agrees with brute force's on the same backend within
/// its [`Method::tolerance`] (relative, per channel, plus `floor` absolute).
fn assert_agree(renders: &[Rendered], floor: f64) {
    for r in renders {
        let reference = renders
            .iter()
            .find(|b| b.backend == r.backend && b.method == &BRUTE)
            .expect("brute force is in every run");
        let (got, want) = (r.film.mean(), reference.film.mean());
        let tol = r.method.tolerance;
        for c in 0..3 {
            assert!(
                (got[c] - want[c]).abs() <= tol * want[c].abs() + floor,
                "{}/{}: mean {got:?} vs brute force {want:?} (tolerance {tol})",
                r.backend,
                r.method
            );
        }
    }
}

/// Every image is black except for emitters seen directly with radiance `le`.
fn assert_black_but(renders: &[Rendered], le: Rgb) {
    for r in renders {
        assert!(
            r.film.pixels.iter().all(|p| *p == Rgb::ZERO || *p == le),
            "{}/{}: light where none can arrive",
            r.backend,
            r.method
        );
    }
}

/// A 4×4 floor at y = 0 facing up, seen from above, with material `m`.
fn floor(b: &mut SceneBuilder, m: u32) {
    let p = |x: f32, z: f32| Vec3::new(x, 0.0, z);
    b.quad(p(-2., -2.), p(-2., 2.), p(2., 2.), p(2., -2.), m);
}

fn floor_camera() -> manylight::scene::Camera {
    camera(Vec3::new(0.0, 2.0, 3.0), Vec3::ZERO, 24, 16)
}

fn generated(scene: &Scene) -> LightSet {
    let vis = visibility::build(fast_backend(), scene.geometry()).expect("backend");
    light::generate(scene, vis.as_ref()).0
}

fn empty_scene_and_no_lights_render_black(methods: &[&'static Method]) {
    // No geometry at all, one point light.
    let mut b = SceneBuilder::new();
    b.point(Vec3::ONE, Rgb::ONE);
    let scene = b.build(
        camera(Vec3::new(0.0, 0.0, 5.0), Vec3::ZERO, 16, 12),
        vpl(100, 3, 1),
    );
    assert_black_but(&render_all(methods, &scene, &generated(&scene)), Rgb::ZERO);
    // Geometry without any light.
    let scene = closed_box(0.5, Rgb::ZERO, 0.2).build(
        camera(Vec3::new(0.0, 0.0, 0.9), Vec3::ZERO, 16, 12),
        vpl(100, 3, 1),
    );
    let lights = generated(&scene);
    assert!(lights.is_empty());
    assert_black_but(&render_all(methods, &scene, &lights), Rgb::ZERO);
}

fn black_scene_terminates_with_zero_estimates(methods: &[&'static Method]) {
    // Albedo 0 everywhere: every estimate is 0, so a relative threshold can never be met;
    // the cut must still stop (bounds of 0, or the cut cap).
    let scene = closed_box(0.0, Rgb::splat(5.0), 0.3).build(
        camera(Vec3::new(0.0, 0.0, 0.9), Vec3::ZERO, 16, 12),
        vpl(2000, 3, 1),
    );
    let lights = generated(&scene);
    // Only the directly seen emitter is lit.
    assert_black_but(&render_all(methods, &scene, &lights), Rgb::splat(5.0));
}

/// Lights in degenerate places: coincident (zero-size boxes), on and 1e-6 from the shaded
/// surface, opposite normals in one cluster, intensities from 1e-12 to 1e12.
fn degenerate_light_sets_stay_finite_and_agree(methods: &[&'static Method]) {
    let mut b = SceneBuilder::new();
    let m = b.material(Rgb::splat(0.7), Rgb::ZERO);
    let p = |x: f32, z: f32| Vec3::new(x, 0.0, z);
    b.quad(p(-2., -2.), p(-2., 2.), p(2., 2.), p(2., -2.), m);
    let scene = b.build(
        camera(Vec3::new(0.0, 2.0, 3.0), Vec3::ZERO, 24, 16),
        vpl(0, 0, 1),
    );
    let mut set = LightSet::default();
    for i in 0..500 {
        // Coincident omni lights.
        set.omni.push(OmniVpl {
            position: Vec3::new(0.3, 0.5, 0.2),
            intensity: Rgb::splat(1e-3),
        });
        // Oriented lights on the plane (d = 0 for some gather points), 1e-6 above it,
        // and facing both ways.
        let x = (i % 25) as f32 * 0.15 - 1.8;
        let z = (i / 25) as f32 * 0.15 - 1.5;
        let y = if i % 3 == 0 { 0.0 } else { 1e-6 };
        let n = if i % 2 == 0 { Vec3::Y } else { -Vec3::Y };
        let intensity = Rgb::splat(10f32.powi((i % 25) - 12));
        set.oriented.push(OrientedVpl {
            position: Vec3::new(x, y, z),
            normal: n,
            intensity,
        });
    }
    assert_agree(&render_all(methods, &scene, &set), 1e-12);
}

fn tiny_vpls_summed_do_not_cancel(methods: &[&'static Method]) {
    // 10⁶ VPLs of tiny intensity: their f32 sum must not vanish or drift (sums are f64).
    let mut b = SceneBuilder::new();
    let m = b.material(Rgb::splat(1.0), Rgb::ZERO);
    let p = |x: f32, z: f32| Vec3::new(x, 0.0, z);
    b.quad(p(-1., -1.), p(-1., 1.), p(1., 1.), p(1., -1.), m);
    let scene = b.build(
        camera(Vec3::new(0.0, 3.0, 0.001), Vec3::ZERO, 2, 2),
        vpl(0, 0, 1),
    );
    let n = 1_000_000;
    let set = LightSet {
        omni: (0..n)
            .map(|_| OmniVpl {
                position: Vec3::new(0.0, 1.0, 0.0),
                intensity: Rgb::splat(1e-9),
            })
            .collect(),
        ..Default::default()
    };
    let vis = visibility::build(fast_backend(), scene.geometry()).expect("backend");
    let i = inputs(&scene, vis.as_ref(), set, 1, 1);
    let g = &i.gather;
    for &method in methods {
        let f = solve(&i, (method.defaults)().as_ref()).film;
        for (pi, px) in f.pixels.iter().enumerate() {
            let gp = g.pixel_points(pi)[0];
            let d = Vec3::new(0.0, 1.0, 0.0) - gp.position;
            let want = 1e-9 * n as f32 / std::f32::consts::PI * gp.normal.dot(d.normalize())
                / d.length_squared();
            assert!(
                (px.x / want - 1.0).abs() < 1e-3,
                "{method}: {} vs {want}",
                px.x
            );
        }
    }
}

fn degenerate_triangles_do_not_break_anything(methods: &[&'static Method]) {
    let mut b = closed_box(0.5, Rgb::splat(4.0), 0.3);
    let m = b.material(Rgb::splat(0.5), Rgb::splat(3.0));
    // Zero-area emitters and surfaces: repeated vertices, collinear vertices.
    b.tri(Vec3::ZERO, Vec3::ZERO, Vec3::ZERO, m);
    b.tri(Vec3::ZERO, Vec3::X * 0.5, Vec3::X, m);
    let scene = b.build(
        camera(Vec3::new(0.0, 0.0, 0.9), Vec3::ZERO, 16, 12),
        vpl(500, 2, 1),
    );
    assert_eq!(scene.emitters().len(), 2, "zero-area emitters are skipped");
    render_all(methods, &scene, &generated(&scene));
}

/// A Cornell box scaled by 1e-4 and by 1e5 looks the same as at scale 1 (radiance does not
/// depend on scale), so ray offsets that scale with the scene keep the image.
fn extreme_scene_scales_render_the_same_image(methods: &[&'static Method]) {
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("scales");
    let _ = std::fs::create_dir_all(&dir);
    for f in ["CornellBox-Original.obj", "CornellBox-Original.mtl"] {
        std::fs::copy(repo().join("scenes/cornell_mcguire").join(f), dir.join(f)).expect("copy");
    }
    let mut means = Vec::new();
    for scale in [1.0f32, 1e-4, 1e5] {
        let text = format!(
            "[camera]\nposition = [0.0, {c}, {z}]\ntarget = [0.0, {c}, 0.0]\nfov_y = 19.5\nwidth = 32\nheight = 32\n\
             [[mesh]]\nfile = \"CornellBox-Original.obj\"\nscale = {scale:e}\n[vpl]\ncount = 400\nmax_bounces = 2\n",
            c = scale,
            z = 6.8 * scale
        );
        let path = dir.join(format!("s{scale:e}.toml"));
        std::fs::write(&path, text).expect("scene");
        let scene = Scene::load(&path, &Overrides::default()).expect("scene");
        let lights = generated(&scene);
        let renders = render_all(methods, &scene, &lights);
        assert_agree(&renders, 0.0);
        means.push(renders[0].film.mean());
    }
    for m in &means[1..] {
        for c in 0..3 {
            assert!(
                (m[c] / means[0][c] - 1.0).abs() < 0.02,
                "scale changes the image: {m:?} vs {:?}",
                means[0]
            );
        }
    }
}

/// Deterministic pseudo-random numbers in [0, 1) for placing test lights.
fn hash01(i: u32, salt: u32) -> f32 {
    let mut x = i.wrapping_mul(0x9E37_79B9) ^ salt.wrapping_mul(0x85EB_CA6B);
    x ^= x >> 15;
    x = x.wrapping_mul(0x2C1B_3C6D);
    x ^= x >> 12;
    (x >> 8) as f32 / (1u32 << 24) as f32
}

/// Point lights scattered through a box that straddles the floor: gather points lie inside
/// the root cluster's box (no finite distance bound there), lights right on top of them
/// and lights below the surface alike.
fn gather_points_inside_cluster_boxes(methods: &[&'static Method]) {
    let mut b = SceneBuilder::new();
    let m = b.material(Rgb::splat(0.5), Rgb::ZERO);
    floor(&mut b, m);
    let scene = b.build(floor_camera(), vpl(0, 0, 1));
    let set = LightSet {
        omni: (0..400)
            .map(|i| OmniVpl {
                position: Vec3::new(
                    4.0 * hash01(i, 1) - 2.0,
                    hash01(i, 2) - 0.5,
                    4.0 * hash01(i, 3) - 2.0,
                ),
                intensity: Rgb::splat(0.01),
            })
            .collect(),
        ..Default::default()
    };
    assert_agree(&render_all(methods, &scene, &set), 1e-9);
}

/// Light arriving at a grazing angle: a sun 1e-7 rad above the horizon (cosine ~1e-7 at
/// the floor) and oriented lights whose normals lie almost in their plane.
fn grazing_light_stays_finite_and_agrees(methods: &[&'static Method]) {
    let mut b = SceneBuilder::new();
    let m = b.material(Rgb::splat(0.8), Rgb::ZERO);
    floor(&mut b, m);
    let elevation = 1e-7f32;
    b.directional(Vec3::new(elevation.cos(), -elevation.sin(), 0.0), Rgb::ONE);
    let scene = b.build(floor_camera(), vpl(0, 0, 1));
    let mut set = light::generate(
        &scene,
        visibility::build(fast_backend(), scene.geometry())
            .expect("backend")
            .as_ref(),
    )
    .0;
    assert_eq!(set.directional.len(), 1);
    for i in 0..200 {
        let tilt = 1e-7 * (1.0 + hash01(i, 4));
        set.oriented.push(OrientedVpl {
            position: Vec3::new(4.0 * hash01(i, 5) - 2.0, 0.3, 4.0 * hash01(i, 6) - 2.0),
            normal: Vec3::new(tilt.cos(), -tilt.sin(), 0.0),
            intensity: Rgb::splat(0.05),
        });
    }
    let renders = render_all(methods, &scene, &set);
    assert_agree(&renders, 1e-12);
    // Some light does arrive: the grazing terms are small, not zeroed.
    assert!(renders[0].film.mean().x > 0.0);
}

/// Lights that cannot reach the floor: oriented lights above it facing away, point and
/// oriented lights below it (behind the shading normal), a sun shining from below.
fn back_facing_and_behind_lights_give_black(methods: &[&'static Method]) {
    let mut b = SceneBuilder::new();
    let m = b.phong(Rgb::splat(0.5), Rgb::splat(0.4), 20.0);
    floor(&mut b, m);
    b.directional(Vec3::new(0.3, 1.0, 0.1), Rgb::splat(3.0));
    let scene = b.build(floor_camera(), vpl(0, 0, 1));
    let mut set = light::generate(
        &scene,
        visibility::build(fast_backend(), scene.geometry())
            .expect("backend")
            .as_ref(),
    )
    .0;
    for i in 0..300 {
        let (x, z) = (4.0 * hash01(i, 7) - 2.0, 4.0 * hash01(i, 8) - 2.0);
        set.oriented.push(OrientedVpl {
            position: Vec3::new(x, 0.5 + hash01(i, 9), z),
            normal: Vec3::Y,
            intensity: Rgb::splat(1.0),
        });
        set.oriented.push(OrientedVpl {
            position: Vec3::new(x, -0.5, z),
            normal: -Vec3::Y,
            intensity: Rgb::splat(1.0),
        });
        set.omni.push(OmniVpl {
            position: Vec3::new(x, -1e-3 - hash01(i, 10), z),
            intensity: Rgb::splat(1.0),
        });
    }
    assert_black_but(&render_all(methods, &scene, &set), Rgb::ZERO);
}

/// Phong exponents 0, 1 and 10⁶ and albedos 0 and 1, side by side on one floor.
fn phong_exponent_and_albedo_extremes(methods: &[&'static Method]) {
    let mut b = SceneBuilder::new();
    let strips = [
        b.phong(Rgb::ZERO, Rgb::ONE, 0.0),
        b.phong(Rgb::splat(0.5), Rgb::splat(0.5), 1.0),
        b.phong(Rgb::ZERO, Rgb::ONE, 1e6),
        b.material(Rgb::ONE, Rgb::ZERO),
        b.material(Rgb::ZERO, Rgb::ZERO),
    ];
    for (k, &m) in strips.iter().enumerate() {
        let x0 = -2.0 + 0.8 * k as f32;
        let p = |x: f32, z: f32| Vec3::new(x, 0.0, z);
        b.quad(p(x0, -2.), p(x0, 2.), p(x0 + 0.8, 2.), p(x0 + 0.8, -2.), m);
    }
    let scene = b.build(floor_camera(), vpl(0, 0, 1));
    let set = LightSet {
        omni: (0..300)
            .map(|i| OmniVpl {
                position: Vec3::new(
                    4.0 * hash01(i, 11) - 2.0,
                    0.2 + 2.0 * hash01(i, 12),
                    4.0 * hash01(i, 13) - 2.0,
                ),
                intensity: Rgb::splat(0.02),
            })
            .collect(),
        ..Default::default()
    };
    assert_agree(&render_all(methods, &scene, &set), 1e-9);
}

/// Degenerate triangles and an OBJ without vertex normals, from `scenes/tests/degenerate`.
fn degenerate_obj_without_normals(methods: &[&'static Method]) {
    let scene = Scene::load(
        &repo().join("scenes/tests/degenerate/scene.toml"),
        &Overrides::default(),
    )
    .expect("scene");
    let renders = render_all(methods, &scene, &generated(&scene));
    assert_agree(&renders, 1e-9);
    assert!(renders[0].film.mean().x > 0.0, "the floor is lit");
}

/// The camera inside a closed cube (`scenes/tests/camera_inside`): every camera ray hits a
/// back face and no light leaks in, whatever the method.
fn camera_inside_geometry_sees_no_leaks(methods: &[&'static Method]) {
    let scene = Scene::load(
        &repo().join("scenes/tests/camera_inside/scene.toml"),
        &Overrides::default(),
    )
    .expect("scene");
    let lights = generated(&scene);
    assert!(!lights.is_empty());
    assert_black_but(&render_all(methods, &scene, &lights), Rgb::ZERO);
}

/// Every hard case, each a test over [`solvers`], and [`all`] over any method table.
macro_rules! cases {
    ($($name:ident),* $(,)?) => {
        /// Every hard case rendered with `methods` (brute force among them: the
        /// reference the others must agree with).
        pub(crate) fn all(methods: &[&'static Method]) {
            $( $name(methods); )*
        }

        mod each {
            $( #[test] fn $name() { super::$name(super::solvers()); } )*
        }
    };
}

cases!(
    empty_scene_and_no_lights_render_black,
    black_scene_terminates_with_zero_estimates,
    degenerate_light_sets_stay_finite_and_agree,
    tiny_vpls_summed_do_not_cancel,
    degenerate_triangles_do_not_break_anything,
    extreme_scene_scales_render_the_same_image,
    gather_points_inside_cluster_boxes,
    grazing_light_stays_finite_and_agrees,
    back_facing_and_behind_lights_give_black,
    phong_exponent_and_albedo_extremes,
    degenerate_obj_without_normals,
    camera_inside_geometry_sees_no_leaks,
);
