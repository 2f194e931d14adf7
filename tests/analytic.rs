//! Closed-form checks: a point light and a directional light over a Lambertian plane,
//! exact shadows, and VPL flux conservation.

use crate::common::*;
use glam::Vec3;
use manylight::light;
use manylight::math::Rgb;
use manylight::visibility;
use std::f32::consts::PI;

/// A Lambertian square `[-10,10]²` at y = 0, seen from above at an angle.
fn plane(rho: f32) -> SceneBuilder {
    let mut b = SceneBuilder::new();
    let m = b.material(Rgb::splat(rho), Rgb::ZERO);
    let p = |x: f32, z: f32| Vec3::new(x, 0.0, z);
    b.quad(p(-10., -10.), p(-10., 10.), p(10., 10.), p(10., -10.), m);
    b
}

/// Renders with brute force and checks every pixel against `expect(gather point)`.
fn check_pixels(
    scene: &manylight::scene::Scene,
    expect: impl Fn(Vec3, Vec3) -> Option<Rgb>,
    tol: f32,
) {
    for kind in backends() {
        let vis = visibility::build(kind, scene.geometry()).expect("backend");
        let (lights, _) = light::generate(scene, vis.as_ref());
        let i = inputs(scene, vis.as_ref(), lights, 1, 1);
        let g = &i.gather;
        let film = solve(&i, (BRUTE.defaults)().as_ref()).film;
        let mut checked = 0;
        for p in 0..g.pixels() {
            let pts = g.pixel_points(p);
            if pts.is_empty() {
                assert_eq!(film.pixels[p], Rgb::ZERO);
                continue;
            }
            let Some(want) = expect(pts[0].position, pts[0].normal) else {
                continue;
            };
            let got = film.pixels[p];
            let err = (got - want).abs().max_element() / want.max_element().max(1e-6);
            assert!(
                err <= tol,
                "{kind}: pixel {p}: got {got}, want {want} (rel err {err})"
            );
            checked += 1;
        }
        assert!(
            checked > g.pixels() / 2,
            "{kind}: too few pixels saw the plane"
        );
    }
}

#[test]
fn point_light_over_lambertian_plane() {
    let (rho, i) = (0.6, Rgb::new(5.0, 3.0, 1.0));
    let light = Vec3::new(0.5, 2.0, -0.3);
    let mut b = plane(rho);
    b.point(light, i);
    let scene = b.build(
        camera(Vec3::new(0.0, 4.0, 6.0), Vec3::ZERO, 48, 32),
        vpl(0, 0, 1),
    );
    // L = ρ/π · I · cosθ / d².
    check_pixels(
        &scene,
        |x, n| {
            let d = light - x;
            let cos = n.dot(d.normalize()).max(0.0);
            Some(i * (rho / PI * cos / d.length_squared()))
        },
        2e-4,
    );
}

#[test]
fn directional_light_over_lambertian_plane_with_exact_shadow() {
    let (rho, e) = (0.8, Rgb::new(2.0, 2.0, 2.0));
    let dir = Vec3::new(0.3, -1.0, 0.2).normalize();
    let mut b = plane(rho);
    // An occluding square at y = 1 over [-1,1]² (both faces block).
    let m = b.material(Rgb::splat(0.0), Rgb::ZERO);
    let q = |x: f32, z: f32| Vec3::new(x, 1.0, z);
    b.quad(q(-1., -1.), q(1., -1.), q(1., 1.), q(-1., 1.), m);
    b.directional(dir, e);
    let scene = b.build(
        camera(Vec3::new(0.0, 9.0, 7.0), Vec3::ZERO, 64, 48),
        vpl(0, 0, 1),
    );
    check_pixels(
        &scene,
        |x, n| {
            if x.y > 0.5 {
                // The occluder itself (black, albedo 0).
                return Some(Rgb::ZERO);
            }
            // Walk back towards the light to y = 1; inside the square → shadow.
            let t = (1.0 - x.y) / -dir.y;
            let hit = x - dir * t;
            let margin = 0.02;
            if hit.x.abs() < 1.0 + margin
                && hit.z.abs() < 1.0 + margin
                && (hit.x.abs() > 1.0 - margin || hit.z.abs() > 1.0 - margin)
            {
                // Too close to the shadow edge for a pixel-centre test: skip.
                return None;
            }
            if hit.x.abs() < 1.0 && hit.z.abs() < 1.0 {
                Some(Rgb::ZERO)
            } else {
                Some(e * (rho / PI * n.dot(-dir).max(0.0)))
            }
        },
        2e-4,
    );
}

#[test]
fn direct_vpls_carry_the_emitted_power() {
    let radiance = Rgb::new(10.0, 8.0, 6.0);
    let s = 0.25;
    let scene = closed_box(0.5, radiance, s).build(
        camera(Vec3::new(0.0, 0.0, 0.9), Vec3::ZERO, 8, 8),
        vpl(5000, 0, 3),
    );
    let power = radiance * (PI * (2.0 * s) * (2.0 * s));
    for kind in backends() {
        let vis = visibility::build(kind, scene.geometry()).expect("backend");
        let (set, stats) = light::generate(&scene, vis.as_ref());
        assert_eq!(set.oriented.len(), 5000);
        assert_eq!(stats.paths, 5000);
        let got = set.finite_power();
        for c in 0..3 {
            let rel = (got[c] / f64::from(power[c]) - 1.0).abs();
            assert!(
                rel < 1e-4,
                "{kind}: channel {c}: {} vs {}",
                got[c],
                power[c]
            );
        }
    }
}

#[test]
fn each_bounce_scales_power_by_the_albedo() {
    // In a closed box every light path hits a wall, so bounce k carries P·ρ^k: exactly
    // for k = 1 (no Russian roulette has acted yet), in expectation after. Path i draws
    // the same numbers whatever max_bounces is, so the sets for depths 0..=3 share their
    // prefixes and cumulative differences are per-bounce powers.
    let (rho, radiance, s) = (0.6f32, Rgb::splat(4.0), 0.3f32);
    let power = f64::from(radiance.x * PI * (2.0 * s) * (2.0 * s));
    let cam = camera(Vec3::new(0.0, 0.0, 0.9), Vec3::ZERO, 8, 8);
    let paths = 40_000;
    let cumulative: Vec<f64> = (0..=3u32)
        .map(|b| {
            let scene = closed_box(rho, radiance, s).build(cam.clone(), vpl(0, b, 5));
            let vis = visibility::build(fast_backend(), scene.geometry()).expect("backend");
            let (set, stats) = light::generate_paths(&scene, vis.as_ref(), paths);
            assert_eq!(stats.paths, paths);
            set.finite_power().x
        })
        .collect();
    assert!(
        (cumulative[0] / power - 1.0).abs() < 1e-4,
        "direct {} vs {power}",
        cumulative[0]
    );
    let b1 = cumulative[1] - cumulative[0];
    let want1 = power * f64::from(rho);
    assert!((b1 / want1 - 1.0).abs() < 1e-3, "bounce 1: {b1} vs {want1}");
    for k in 2..=3 {
        let bk = cumulative[k] - cumulative[k - 1];
        let want = power * f64::from(rho).powi(k as i32);
        assert!((bk / want - 1.0).abs() < 0.03, "bounce {k}: {bk} vs {want}");
    }
}
