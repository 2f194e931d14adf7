//! Property tests (proptest, with shrinking): cluster error bounds hold for every node of
//! random light trees, the trees keep their invariants on degenerate input (coincident
//! lights, zero intensities, opposite normals) without dividing by zero, and the Lightcuts
//! estimate converges to brute force as the threshold goes to 0.

use crate::common::*;
use crate::lightcuts::check_tree;
use glam::Vec3;
use manylight::film::metrics;
use manylight::gather::GatherPoint;
use manylight::light::shading::ShadeCtx;
use manylight::light::tree::{LightNode, LightTree};
use manylight::light::{DirectionalVpl, LightSet, OmniVpl, OrientedVpl};
use manylight::math::Aabb;
use manylight::math::Rgb;
use manylight::scene::{Bsdf, Medium};
use manylight::solver::brute::BruteForce;
use manylight::solver::cut::bounds::{directional_cluster_bound, point_cluster_bound, BoundCtx};
use manylight::solver::lightcuts::LightcutsSettings;
use manylight::solver::Settings;
use manylight::visibility;
use proptest::prelude::*;

/// A unit vector from two numbers in [0, 1) (uniform on the sphere).
fn unit(u: f32, v: f32) -> Vec3 {
    let z = 1.0 - 2.0 * u;
    let r = (1.0 - z * z).max(0.0).sqrt();
    let phi = std::f32::consts::TAU * v;
    Vec3::new(r * phi.cos(), r * phi.sin(), z)
}

fn arb_unit() -> impl Strategy<Value = Vec3> {
    (0.0f32..1.0, 0.0f32..1.0).prop_map(|(u, v)| unit(u, v))
}

/// Positions on a coarse lattice (so that coincident lights are common) or anywhere.
fn arb_position() -> impl Strategy<Value = Vec3> {
    prop_oneof![
        (0i32..3, 0i32..3, 0i32..3)
            .prop_map(|(x, y, z)| Vec3::new(x as f32, y as f32, z as f32) * 0.5),
        (-2.0f32..2.0, -2.0f32..2.0, -2.0f32..2.0).prop_map(|(x, y, z)| Vec3::new(x, y, z)),
    ]
}

/// Intensities including exact zeros and 24 orders of magnitude.
fn arb_intensity() -> impl Strategy<Value = Rgb> {
    prop_oneof![
        Just(Rgb::ZERO),
        (0.0f32..1.0, 0.0f32..1.0, 0.0f32..1.0, -12i32..12)
            .prop_map(|(r, g, b, e)| Rgb::new(r, g, b) * 10f32.powi(e)),
    ]
}

/// Normals: a few fixed ones (opposite pairs included) or any.
fn arb_normal() -> impl Strategy<Value = Vec3> {
    prop_oneof![Just(Vec3::Y), Just(-Vec3::Y), Just(Vec3::X), arb_unit()]
}

fn arb_oriented() -> impl Strategy<Value = Vec<OrientedVpl>> {
    prop::collection::vec(
        (arb_position(), arb_normal(), arb_intensity()).prop_map(
            |(position, normal, intensity)| OrientedVpl {
                position,
                normal,
                intensity,
            },
        ),
        0..40,
    )
}

fn arb_gather_point() -> impl Strategy<Value = GatherPoint> {
    (
        arb_position(),
        arb_unit(),
        arb_unit(),
        (
            0.0f32..0.5,
            0.0f32..0.5,
            prop_oneof![Just(0.0f32), Just(1.0), Just(30.0), Just(1e6)],
        ),
    )
        .prop_map(|(position, normal, wo, (kd, ks, ns))| GatherPoint {
            position,
            normal,
            ng: normal,
            wo: if wo.dot(normal) < 0.0 { -wo } else { wo },
            bsdf: Bsdf {
                kd: Rgb::splat(kd),
                ks: Rgb::splat(ks),
                ns,
            },
            weight: 1.0,
            time: 0.0,
        })
}

/// Surface points, or (a quarter of the time) volume points in a medium.
fn arb_any_point() -> impl Strategy<Value = GatherPoint> {
    prop_oneof![
        3 => arb_gather_point(),
        1 => arb_gather_point().prop_map(|g| GatherPoint::volume(g.position, g.wo, 1.0, 0.0)),
    ]
}

/// No medium, a medium filling space (transmittance bounded by `e^{−σt·d_min}`), or one
/// in a box (bound 1).
fn arb_medium() -> impl Strategy<Value = Option<Medium>> {
    prop_oneof![
        Just(None),
        (0.0f32..3.0, 0.0f32..3.0).prop_map(|(a, s)| Some(Medium::new(a, s, None, 1))),
        (0.0f32..3.0, arb_position()).prop_map(|(a, c)| Some(Medium::new(
            a,
            0.5,
            Some(Aabb {
                min: c - 0.7,
                max: c + 0.4
            }),
            1
        ))),
    ]
}

/// Sum of `f` over the leaves below `node`.
fn subtree_sum(tree: &LightTree, node: u32, f: &impl Fn(u32) -> Rgb) -> Rgb {
    let n = &tree.nodes[node as usize];
    if n.is_leaf() {
        f(n.rep)
    } else {
        subtree_sum(tree, n.left, f) + subtree_sum(tree, n.right, f)
    }
}

/// `bound ≥ truth` per channel, with slack for f32 rounding.
fn holds(bound: Rgb, truth: Rgb) -> bool {
    (0..3).all(|c| bound[c] >= truth[c] * (1.0 - 1e-4) - 1e-30)
}

fn node_is_finite(n: &LightNode) -> bool {
    n.min.is_finite()
        && n.max.is_finite()
        && n.axis.is_finite()
        && n.cone_angle.is_finite()
        && n.intensity.is_finite()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// The tree over any oriented set keeps its invariants and stays finite (clustering
    /// never divides by zero), and every node's bound covers its lights' true sum.
    #[test]
    fn oriented_bounds_hold_at_every_node(
        lights in arb_oriented(),
        gps in prop::collection::vec(arb_any_point(), 1..4),
        medium in arb_medium(),
        clamp in prop_oneof![Just(f32::INFINITY), 0.01f32..10.0],
        seed in 0u64..1000,
    ) {
        let tree = LightTree::build_oriented(&lights, 6.0, seed);
        check_tree(&tree, lights.len(), |i| {
            let l = &lights[i as usize];
            (l.position, l.normal, l.intensity)
        });
        prop_assert!(tree.nodes.iter().all(node_is_finite));
        for gp in &gps {
            let ctx = ShadeCtx::new(*gp, 0.0, Some(clamp).filter(|c| c.is_finite()))
                .with_medium(medium.as_ref());
            let bc = BoundCtx::new(gp).with_medium(medium.as_ref());
            for (i, node) in tree.nodes.iter().enumerate() {
                let truth = subtree_sum(&tree, i as u32, &|k| ctx.oriented(&lights[k as usize]));
                let bound = point_cluster_bound(node, &bc, true, clamp);
                prop_assert!(holds(bound, truth), "node {i}: bound {bound} < truth {truth}");
            }
        }
    }

    /// The same for omni lights (no cone).
    #[test]
    fn omni_bounds_hold_at_every_node(
        lights in prop::collection::vec(
            (arb_position(), arb_intensity()).prop_map(|(position, intensity)| OmniVpl { position, intensity }),
            0..40),
        gp in arb_any_point(),
        medium in arb_medium(),
        seed in 0u64..1000,
    ) {
        let tree = LightTree::build_omni(&lights, seed);
        check_tree(&tree, lights.len(), |i| (lights[i as usize].position, Vec3::ZERO, lights[i as usize].intensity));
        prop_assert!(tree.nodes.iter().all(node_is_finite));
        let ctx = ShadeCtx::new(gp, 0.0, None).with_medium(medium.as_ref());
        let bc = BoundCtx::new(&gp).with_medium(medium.as_ref());
        for (i, node) in tree.nodes.iter().enumerate() {
            let truth = subtree_sum(&tree, i as u32, &|k| ctx.omni(&lights[k as usize]));
            let bound = point_cluster_bound(node, &bc, false, f32::INFINITY);
            prop_assert!(holds(bound, truth), "node {i}: bound {bound} < truth {truth}");
        }
    }

    /// The same for directional lights (cone of directions, no position).
    #[test]
    fn directional_bounds_hold_at_every_node(
        lights in prop::collection::vec(
            (arb_normal(), arb_intensity()).prop_map(|(direction, irradiance)| DirectionalVpl { direction, irradiance }),
            0..40),
        gp in arb_any_point(),
        medium in arb_medium(),
        seed in 0u64..1000,
    ) {
        let tree = LightTree::build_directional(&lights, seed);
        prop_assert!(tree.nodes.iter().all(node_is_finite));
        let ctx = ShadeCtx::new(gp, 0.0, None).with_medium(medium.as_ref());
        let bc = BoundCtx::new(&gp).with_medium(medium.as_ref());
        for (i, node) in tree.nodes.iter().enumerate() {
            let truth = subtree_sum(&tree, i as u32, &|k| ctx.directional(&lights[k as usize]));
            let bound = directional_cluster_bound(node, &bc);
            prop_assert!(holds(bound, truth), "node {i}: bound {bound} < truth {truth}");
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    /// As the threshold goes to 0 the cut goes to the leaves and the image to brute force
    /// on the same lights, for any light set over a lit floor.
    #[test]
    fn cut_converges_to_brute_force(lights in arb_oriented(), seed in 0u64..100) {
        let mut b = SceneBuilder::new();
        let m = b.phong(Rgb::splat(0.5), Rgb::splat(0.3), 10.0);
        let p = |x: f32, z: f32| Vec3::new(x, -0.25, z);
        b.quad(p(-3., -3.), p(-3., 3.), p(3., 3.), p(3., -3.), m);
        let scene = b.build(camera(Vec3::new(0.5, 3.0, 4.0), Vec3::ZERO, 12, 8), vpl(0, 0, seed));
        let set = LightSet { oriented: lights, ..Default::default() };
        let vis = visibility::build(fast_backend(), scene.geometry()).expect("backend");
        let i = inputs(&scene, vis.as_ref(), set, 1, 1);
        let render = |settings: &dyn Settings| solve(&i, settings).film;
        let reference = render(&BruteForce::default());
        let exact = render(&LightcutsSettings { error: 0.0, max_cut: 1 << 20, ..Default::default() });
        let m = metrics::diff(&exact, &reference).expect("same size");
        prop_assert!(m.max_rel_error < 1e-4, "threshold 0: max rel error {}", m.max_rel_error);
        prop_assert_eq!(exact.count_nonfinite(), 0);
    }
}
