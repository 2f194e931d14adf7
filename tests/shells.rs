//! Thin two-sided shells with smooth vertex normals and albedo 1 (the kind of mesh a
//! chair's plastic seat is): the VPL methods and the independent path tracer
//! ([`manylight::reference`]) render them alike.

use crate::common::*;
use glam::Vec3;
use manylight::film::Film;
use manylight::math::Rgb;
use manylight::scene::Scene;
use manylight::visibility;
use std::f32::consts::PI;

/// An arch (half a cylinder of radius 0.5 along z, 1 long, its axis 0.35 above the floor)
/// of `segments` flat facets with the cylinder's radial vertex normals; `thickness` > 0
/// closes it into a shell (inner wall, the two long rims and both ends), 0 leaves a single
/// two-sided sheet. Rim vertices share one normal between the wall and the rim face, as a
/// smoothed mesh does, so the shading normal leans up to 45° off the rim faces. Albedo 1;
/// a floor of albedo 0.5 and a sun from the side above.
fn arch(segments: usize, thickness: f32, vpls: usize) -> Scene {
    let mut b = SceneBuilder::new();
    let floor = b.material(Rgb::splat(0.5), Rgb::ZERO);
    let white = b.material(Rgb::ONE, Rgb::ZERO);
    let p = |x: f32, y: f32, z: f32| Vec3::new(x, y, z);
    b.quad(
        p(-3., 0., -3.),
        p(-3., 0., 3.),
        p(3., 0., 3.),
        p(3., 0., -3.),
        floor,
    );
    let (cy, r) = (0.35, 0.5);
    let radial = |k: usize| {
        let a = PI * k as f32 / segments as f32;
        Vec3::new(a.cos(), a.sin(), 0.0)
    };
    let at = |k: usize, rr: f32, z: f32| radial(k) * rr + Vec3::new(0.0, cy, z);
    let (ro, ri) = (r + 0.5 * thickness, r - 0.5 * thickness);
    for k in 0..segments {
        let (n0, n1) = (radial(k), radial(k + 1));
        // Outer wall, facing outwards.
        let (a, bb, c, d) = (
            at(k, ro, 0.5),
            at(k + 1, ro, 0.5),
            at(k + 1, ro, -0.5),
            at(k, ro, -0.5),
        );
        b.tri_smooth([a, bb, c], [n0, n1, n1], white);
        b.tri_smooth([a, c, d], [n0, n1, n0], white);
        if thickness > 0.0 {
            // Inner wall, facing inwards; both ends.
            let (a, bb, c, d) = (
                at(k, ri, 0.5),
                at(k, ri, -0.5),
                at(k + 1, ri, -0.5),
                at(k + 1, ri, 0.5),
            );
            b.tri_smooth([a, bb, c], [-n0, -n0, -n1], white);
            b.tri_smooth([a, c, d], [-n0, -n1, -n1], white);
            for z in [0.5f32, -0.5] {
                let s = z.signum();
                let e = Vec3::Z * s;
                let (a, bb, c, d) = (
                    at(k, ro, z),
                    at(k, ri, z),
                    at(k + 1, ri, z),
                    at(k + 1, ro, z),
                );
                let (a, c) = if s > 0.0 { (a, c) } else { (c, a) };
                b.tri_smooth([a, bb, c], [e, e, e], white);
                b.tri_smooth([a, c, d], [e, e, e], white);
            }
        }
    }
    if thickness > 0.0 {
        // The long rims on the floor side, their vertex normals shared with the walls.
        for (k, down) in [(0, -Vec3::Y), (segments, -Vec3::Y)] {
            let n = radial(k);
            let (o, i) = ((n + down).normalize(), (-n + down).normalize());
            let (a, bb, c, d) = (
                at(k, ro, 0.5),
                at(k, ro, -0.5),
                at(k, ri, -0.5),
                at(k, ri, 0.5),
            );
            b.tri_smooth([a, bb, c], [o, o, i], white);
            b.tri_smooth([a, c, d], [o, i, i], white);
        }
    }
    b.directional(Vec3::new(-0.6, -0.7, -0.4), Rgb::splat(3.0));
    b.build(
        camera(Vec3::new(1.6, 1.3, 2.6), Vec3::new(0.0, 0.35, 0.0), 32, 24),
        vpl(vpls, 4, 3),
    )
}

/// Indirect light only (the VPLs without the exact directional one), brute force, with
/// gather points and VPLs drawn from `seed`.
fn vpl_indirect(scene: &Scene, spp: usize, seed: u64) -> Film {
    let mut scene = scene.clone();
    scene.vpl.seed = seed;
    let vis = visibility::build(fast_backend(), scene.geometry()).expect("backend");
    let (mut lights, _) = manylight::light::generate(&scene, vis.as_ref());
    lights.directional.clear();
    solve_defaults(&scene, vis.as_ref(), &lights, &BRUTE, spp, seed).0
}

/// The path tracer's indirect light: `bounces` as the scene's, minus direct only.
fn pt_indirect(scene: &Scene, spp: usize) -> Film {
    let vis = visibility::build(fast_backend(), scene.geometry()).expect("backend");
    let full = manylight::reference::path_trace(scene, vis.as_ref(), spp, 5, &|_| {});
    let mut direct = scene.clone();
    direct.vpl.max_bounces = 0;
    let d = manylight::reference::path_trace(&direct, vis.as_ref(), spp, 5, &|_| {});
    let pixels = full
        .pixels
        .iter()
        .zip(&d.pixels)
        .map(|(a, b)| *a - *b)
        .collect();
    Film::from_pixels(full.width, full.height, pixels).expect("same size")
}

/// Pixels whose four quarter-pixel rays all see the albedo-1 shell.
fn shell_pixels(scene: &Scene) -> Vec<bool> {
    let vis = visibility::build(fast_backend(), scene.geometry()).expect("backend");
    let cam = &scene.camera;
    (0..cam.width * cam.height)
        .map(|p| {
            let (x, y) = ((p % cam.width) as f32, (p / cam.width) as f32);
            [(0.25, 0.25), (0.75, 0.25), (0.25, 0.75), (0.75, 0.75)]
                .iter()
                .all(|&(dx, dy)| {
                    vis.intersect(&cam.ray(x + dx, y + dy))
                        .and_then(|h| scene.surface(&h))
                        .is_some_and(|s| s.bsdf.kd == Rgb::ONE)
                })
        })
        .collect()
}

/// Mean of the red channel (the scene is grey) over the pixels where `mask` is `want`.
fn mean_over(f: &Film, mask: &[bool], want: bool) -> f64 {
    let (sum, n) = f
        .pixels
        .iter()
        .zip(mask)
        .filter(|(_, &m)| m == want)
        .fold((0.0, 0usize), |(s, n), (p, _)| (s + f64::from(p.x), n + 1));
    sum / n.max(1) as f64
}

/// A chair-like shell: closed, 3 cm thick, faceted (12 facets over the half circle, so
/// the radial vertex normals lean up to 7.5° off each facet and 45° off the rims),
/// two-sided, albedo 1. Its indirect light, and the floor's, through VPLs (brute force,
/// 4 independent sets of 20,000 VPLs and gather points) agrees with the path tracer's
/// (4096 spp): the VPL pipeline handles shading normals on such shells as the path
/// tracer does. The direct light is the same exact sun in both and is left out.
#[test]
fn thin_shell_with_smooth_normals_matches_the_path_tracer() {
    let scene = arch(12, 0.03, 20_000);
    let mask = shell_pixels(&scene);
    assert!(
        mask.iter().filter(|&&m| m).count() > 40,
        "the shell fills pixels"
    );
    let pt = pt_indirect(&scene, 4096);
    let runs: Vec<Film> = (0..4).map(|k| vpl_indirect(&scene, 4, 11 + k)).collect();
    for (what, on_shell) in [("shell", true), ("floor", false)] {
        let vals: Vec<f64> = runs.iter().map(|f| mean_over(f, &mask, on_shell)).collect();
        let mean = vals.iter().sum::<f64>() / vals.len() as f64;
        let want = mean_over(&pt, &mask, on_shell);
        eprintln!("{what}: VPL indirect {mean:.5} (runs {vals:.5?}), path tracer {want:.5}");
        assert!(
            (mean / want - 1.0).abs() < 0.06,
            "{what}: VPL indirect {mean} vs path tracer {want}"
        );
    }
}
