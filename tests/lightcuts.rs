//! Lightcuts: light-tree invariants, convergence to brute force, accuracy at the paper's
//! 2% threshold (the default, [`LightcutsSettings::default`], is tighter), small light
//! sets summed exactly, determinism.

use crate::common::*;
use manylight::film::metrics;
use manylight::light::tree::{LightNode, LightTree};
use manylight::light::{self, LightSet};
use manylight::scene::{Overrides, Scene};
use manylight::solver::brute::BruteForce;
use manylight::solver::lightcuts::LightcutsSettings;
use manylight::solver::Method;
use manylight::solver::Solved;
use manylight::visibility;

pub(crate) fn check_tree(
    tree: &LightTree,
    n: usize,
    leaf_of: impl Fn(u32) -> (glam::Vec3, glam::Vec3, glam::Vec3),
) {
    if n == 0 {
        assert!(tree.root.is_none());
        return;
    }
    assert_eq!(
        tree.nodes.len(),
        2 * n - 1,
        "a binary tree over n leaves has 2n-1 nodes"
    );
    let mut seen = vec![0u32; n];
    let mut stack = vec![tree.root.expect("root")];
    let mut visited = 0;
    while let Some(i) = stack.pop() {
        visited += 1;
        let node = &tree.nodes[i as usize];
        if node.is_leaf() {
            seen[node.rep as usize] += 1;
            let (p, _, _) = leaf_of(node.rep);
            assert_eq!(node.min, p);
            continue;
        }
        let (l, r) = (
            &tree.nodes[node.left as usize],
            &tree.nodes[node.right as usize],
        );
        // Intensity is the children's sum (summed in f64, stored in f32).
        let sum = l.intensity + r.intensity;
        assert!(
            (node.intensity - sum).abs().max_element() <= 1e-5 * sum.max_element().max(1e-30),
            "intensity sum"
        );
        // Box contains the children's boxes.
        for c in [l, r] {
            assert!(
                node.min.cmple(c.min).all() && node.max.cmpge(c.max).all(),
                "box containment"
            );
            if node.cone_angle < std::f32::consts::PI {
                let ang = node.axis.dot(c.axis).clamp(-1.0, 1.0).acos() + c.cone_angle;
                assert!(
                    ang <= node.cone_angle + 2e-3,
                    "cone containment: {ang} > {}",
                    node.cone_angle
                );
            }
        }
        // The representative is one of the children's, so one child shares it.
        assert!(
            node.rep == l.rep || node.rep == r.rep,
            "representative comes from a child"
        );
        stack.push(node.left);
        stack.push(node.right);
    }
    assert_eq!(visited, 2 * n - 1, "every node reachable once");
    assert!(
        seen.iter().all(|&s| s == 1),
        "every light in exactly one leaf"
    );
}

fn cornell_lights(vpls: usize, bounces: u32, w: usize) -> (Scene, LightSet) {
    let ov = Overrides {
        vpls: Some(vpls),
        bounces: Some(bounces),
        width: Some(w),
        height: Some(w),
        ..Default::default()
    };
    let scene = Scene::load(&repo().join("scenes/cornell_mcguire/scene.toml"), &ov).expect("scene");
    let vis = visibility::build(fast_backend(), scene.geometry()).expect("backend");
    let (set, _) = light::generate(&scene, vis.as_ref());
    (scene, set)
}

#[test]
fn light_tree_invariants() {
    let (scene, set) = cornell_lights(20_000, 4, 8);
    let t = LightTree::build_oriented(&set.oriented, scene.diagonal(), 3);
    check_tree(&t, set.oriented.len(), |i| {
        let l = set.oriented[i as usize];
        (l.position, l.normal, l.intensity)
    });
    // Omni and directional trees, including coincident lights and a single light.
    let mut rng = manylight::math::keyed_rng(1, 2, 3);
    let omni: Vec<_> = (0..3000)
        .map(|i| manylight::light::OmniVpl {
            position: if i % 3 == 0 {
                glam::Vec3::ONE
            } else {
                glam::Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32())
            },
            intensity: glam::Vec3::splat(rng.next_f32()),
        })
        .collect();
    let t = LightTree::build_omni(&omni, 1);
    check_tree(&t, omni.len(), |i| {
        (
            omni[i as usize].position,
            glam::Vec3::Z,
            omni[i as usize].intensity,
        )
    });
    let dirs: Vec<_> = (0..500)
        .map(|_| manylight::light::DirectionalVpl {
            direction: manylight::math::uniform_sphere(rng.next2()),
            irradiance: glam::Vec3::splat(rng.next_f32()),
        })
        .collect();
    let t = LightTree::build_directional(&dirs, 1);
    check_tree(&t, dirs.len(), |i| {
        (
            dirs[i as usize].direction,
            dirs[i as usize].direction,
            dirs[i as usize].irradiance,
        )
    });
    let one = LightTree::build_omni(&omni[..1], 1);
    check_tree(&one, 1, |i| {
        (
            omni[i as usize].position,
            glam::Vec3::Z,
            omni[i as usize].intensity,
        )
    });
    assert_eq!(LightNode::NONE, u32::MAX);
}

#[test]
fn light_tree_is_deterministic() {
    // Enough lights for several chunks of the parallel partner search and merge rounds,
    // built on one and on two threads.
    let (scene, set) = cornell_lights(20_000, 4, 8);
    assert!(set.oriented.len() > 10_000);
    crate::common::same_on_one_and_two_threads("light tree", || {
        LightTree::build_oriented(&set.oriented, scene.diagonal(), 9).nodes
    });
}

fn render(
    scene: &Scene,
    set: &LightSet,
    method: &'static Method,
    error: f32,
) -> (manylight::film::Film, manylight::solver::SolverStats) {
    let vis = visibility::build(fast_backend(), scene.geometry()).expect("backend");
    let i = inputs(scene, vis.as_ref(), set.clone(), 1, 1);
    // Lightcuts' knob is its error threshold (brute force's does not touch its settings).
    let mut settings = (method.defaults)();
    settings.set_knob(f64::from(error));
    let Solved {
        film: f, stats: s, ..
    } = solve(&i, settings.as_ref());
    assert_eq!(f.count_nonfinite(), 0, "{method}: non-finite pixels");
    (f, s)
}

/// As the threshold goes to 0 the image converges to brute force on the same VPLs, and
/// at the paper's 2% threshold the mean relative error is under 3% with fewer than a third
/// of brute force's shadow rays (the default, [`LightcutsSettings::default`], is tighter).
#[test]
fn lightcuts_converges_to_brute_force() {
    let (scene, set) = cornell_lights(1_500, 4, 48);
    let (reference, brute_stats) = render(&scene, &set, &BRUTE, 0.02);
    let mut last = f64::INFINITY;
    for error in [0.02, 0.005, 0.001] {
        let (img, stats) = render(&scene, &set, &LIGHTCUTS, error);
        let m = metrics::diff(&img, &reference).expect("same size");
        eprintln!(
            "error {error}: mean rel {:.5} p99 {:.5} cut {:.1} rays {} (brute {})",
            m.mean_rel_error,
            m.p99_rel_error,
            stats.extra["avg_cut_size"],
            stats.shadow_rays,
            brute_stats.shadow_rays
        );
        assert!(
            m.mean_rel_error <= last * 1.05,
            "error did not decrease at {error}"
        );
        last = m.mean_rel_error;
        if error == 0.02 {
            assert!(
                m.mean_rel_error < 0.03,
                "the paper's 2% threshold: mean rel error {}",
                m.mean_rel_error
            );
            assert!(
                stats.shadow_rays * 3 < brute_stats.shadow_rays,
                "lightcuts should trace far fewer rays"
            );
        }
    }
    assert!(last < 0.005, "error 0.001: mean rel error {last}");
}

/// Small light sets are summed exactly: at most `exact_below` VPLs, Lightcuts' image is
/// brute force's bit for bit (and its stats say so); with the fallback off it cuts.
#[test]
fn small_light_sets_are_summed_exactly() {
    let (scene, set) = cornell_lights(200, 2, 16);
    let vis = visibility::build(fast_backend(), scene.geometry()).expect("backend");
    let n = set.len();
    let i = inputs(&scene, vis.as_ref(), set, 1, 1);
    let exact = solve(&i, &BruteForce::default()).film;
    let lc = LightcutsSettings::default();
    assert!(n <= lc.exact_below as usize);
    let Solved { film: f, stats, .. } = solve(&i, &lc);
    assert_eq!(f.pixels, exact.pixels);
    assert_eq!(stats.extra["exact_fallback"], true);
    let cut = LightcutsSettings {
        exact_below: 0,
        ..Default::default()
    };
    let Solved { film: f, stats, .. } = solve(&i, &cut);
    assert_ne!(f.pixels, exact.pixels);
    assert!(stats.extra.get("exact_fallback").is_none());
}
