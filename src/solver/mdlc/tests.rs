//! The cluster–cluster bounds cover the true unshadowed sum of every gather × light pair
//! they stand for (random gather clusters × random light trees, every node pair, zero
//! violations, including touching and overlapping boxes, coincident points and opposite
//! normals); the gather tree keeps its invariants and draws representatives ∝ weight.

use super::bounds::{directional_pair_bound, point_pair_bound};
use super::gather_tree::{build, GatherNode};
use crate::gather::GatherPoint;
use crate::light::shading::ShadeCtx;
use crate::light::tree::LightTree;
use crate::light::{DirectionalVpl, OmniVpl, OrientedVpl};
use crate::math::{keyed_rng, uniform_sphere, Rgb, Rng};
use crate::scene::Bsdf;
use crate::solver::lightcuts::tests::check;
use glam::Vec3;

fn random_bsdf(rng: &mut Rng) -> Bsdf {
    let ns = [0.0, 1.0, 10.0, 100.0, 1e4][(rng.next_f32() * 5.0) as usize % 5];
    Bsdf {
        kd: Rgb::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) * 0.5,
        ks: if rng.next_f32() < 0.5 {
            Rgb::splat(0.5 * rng.next_f32())
        } else {
            Rgb::ZERO
        },
        ns,
    }
}

/// A random unit vector in the mode's distribution around `axis`: a tight cone, the
/// whole sphere, or `±axis` (opposite normals in one cluster).
fn random_dir(rng: &mut Rng, axis: Vec3, mode: u64) -> Vec3 {
    match mode {
        0 => (axis + uniform_sphere(rng.next2()) * 0.3).normalize(),
        1 => uniform_sphere(rng.next2()),
        _ => {
            if rng.next_f32() < 0.5 {
                axis
            } else {
                -axis
            }
        }
    }
}

/// `n` gather points around `center` (spread `spread`), normals by `mode`.
fn random_points(
    rng: &mut Rng,
    n: usize,
    center: Vec3,
    spread: f32,
    mode: u64,
) -> Vec<GatherPoint> {
    let axis = uniform_sphere(rng.next2());
    let shared = random_bsdf(rng);
    (0..n)
        .map(|_| {
            let position =
                center + (Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) - 0.5) * spread;
            let normal = random_dir(rng, axis, mode);
            let mut wo = (normal + uniform_sphere(rng.next2())).normalize_or(normal);
            if wo.dot(normal) <= 0.0 {
                wo = normal;
            }
            GatherPoint {
                position,
                normal,
                ng: normal,
                wo,
                bsdf: if rng.next_f32() < 0.5 {
                    shared
                } else {
                    random_bsdf(rng)
                },
                weight: rng.next_f32() + 1e-3,
                time: 0.0,
            }
        })
        .collect()
}

/// Leaf point indices under each node of a tree given as `(left, right, leaf index)`.
fn members(
    n: usize,
    child: impl Fn(usize) -> Option<(usize, usize)>,
    leaf: impl Fn(usize) -> usize,
) -> Vec<Vec<usize>> {
    let mut out = vec![Vec::new(); n];
    // Children precede parents in both builders, so one pass in index order suffices.
    for i in 0..n {
        out[i] = match child(i) {
            None => vec![leaf(i)],
            Some((l, r)) => {
                let mut v = out[l].clone();
                v.extend_from_slice(&out[r]);
                v
            }
        };
    }
    out
}

#[test]
fn cluster_pair_bounds_are_upper_bounds() {
    let (mut violations, mut samples, mut nonzero, mut touching) = (0u32, 0u64, 0u64, 0u64);
    for k in 0..3_000u64 {
        let mut rng = keyed_rng(21, 91, k);
        let ng = 1 + (rng.next_f32() * 8.0) as usize;
        let nl = 1 + (rng.next_f32() * 8.0) as usize;
        let gspread = [0.0, 1e-4, 0.05, 0.5][(k % 4) as usize];
        let gpts = random_points(&mut rng, ng, Vec3::ZERO, gspread, (k / 4) % 3);
        // Lights: far, near, touching (on a gather point) or overlapping the gather box.
        let (lcenter, lspread) = match (k / 12) % 4 {
            0 => (
                uniform_sphere(rng.next2()) * (2.0 + 10.0 * rng.next_f32()),
                rng.next_f32(),
            ),
            1 => (
                uniform_sphere(rng.next2()) * (0.3 + rng.next_f32()),
                0.2 * rng.next_f32(),
            ),
            2 => (gpts[0].position, 0.0),
            _ => (Vec3::ZERO, gspread.max(0.1)),
        };
        let laxis = uniform_sphere(rng.next2());
        let lmode = (k / 48) % 3;
        let mut omni = Vec::new();
        let mut oriented = Vec::new();
        let mut directional = Vec::new();
        for _ in 0..nl {
            let p = lcenter
                + (Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) - 0.5) * lspread;
            let i = Rgb::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) + Rgb::splat(1e-3);
            omni.push(OmniVpl {
                position: p,
                intensity: i,
            });
            oriented.push(OrientedVpl {
                position: p,
                normal: random_dir(&mut rng, laxis, lmode),
                intensity: i,
            });
            directional.push(DirectionalVpl {
                direction: random_dir(&mut rng, laxis, lmode),
                irradiance: i,
            });
        }
        let clamp = if k % 5 == 0 { 10.0 } else { f32::INFINITY };
        let ctxs: Vec<ShadeCtx> = gpts
            .iter()
            .map(|g| ShadeCtx::new(*g, 1e-6, (clamp < f32::INFINITY).then_some(clamp)))
            .collect();
        let (mut nodes, mut idx) = (Vec::new(), Vec::new());
        build(&gpts, 0, k, 5, &mut nodes, &mut idx).expect("root");
        let gm = members(
            nodes.len(),
            |i| (!nodes[i].is_leaf()).then(|| (nodes[i].left as usize, nodes[i].right as usize)),
            |i| nodes[i].rep as usize,
        );
        let trees = [
            LightTree::build_omni(&omni, k),
            LightTree::build_oriented(&oriented, 20.0, k),
            LightTree::build_directional(&directional, k),
        ];
        for (t, tree) in trees.iter().enumerate() {
            let lm = members(
                tree.nodes.len(),
                |i| {
                    let n = &tree.nodes[i];
                    (!n.is_leaf()).then_some((n.left as usize, n.right as usize))
                },
                |i| tree.nodes[i].rep as usize,
            );
            for (gi, gn) in nodes.iter().enumerate() {
                for (li, ln) in tree.nodes.iter().enumerate() {
                    let bound = match t {
                        0 => point_pair_bound(gn, ln, false, clamp),
                        1 => point_pair_bound(gn, ln, true, clamp),
                        _ => directional_pair_bound(gn, ln),
                    };
                    let mut truth = Rgb::ZERO;
                    for &p in &gm[gi] {
                        for &l in &lm[li] {
                            let c = match t {
                                0 => ctxs[p].omni(&omni[l]),
                                1 => ctxs[p].oriented(&oriented[l]),
                                _ => ctxs[p].directional(&directional[l]),
                            };
                            truth += c * gpts[p].weight;
                        }
                    }
                    samples += 1;
                    nonzero += u64::from(truth.max_element() > 0.0);
                    touching += u64::from(
                        t < 2
                            && super::bounds::box_distance_squared(gn.min, gn.max, ln.min, ln.max)
                                == 0.0,
                    );
                    check(
                        bound,
                        truth,
                        &format!("tree {t}, case {k}"),
                        &mut violations,
                    );
                }
            }
        }
    }
    assert_eq!(violations, 0, "{violations} violations in {samples} pairs");
    assert!(samples > 300_000, "{samples} pairs");
    assert!(
        nonzero > samples / 4,
        "only {nonzero} of {samples} non-zero"
    );
    assert!(touching > samples / 20, "only {touching} touching pairs");
}

/// Finite bounds are not vacuous: far clusters are bounded within a small factor.
#[test]
fn far_pair_bound_is_tight() {
    let mut rng = keyed_rng(3, 4, 5);
    let mut gpts = random_points(&mut rng, 8, Vec3::ZERO, 0.01, 0);
    for g in &mut gpts {
        g.normal = Vec3::Y;
        g.ng = Vec3::Y;
        g.wo = Vec3::Y;
        g.bsdf = Bsdf {
            kd: Rgb::splat(0.5),
            ks: Rgb::ZERO,
            ns: 0.0,
        };
    }
    let (mut nodes, mut idx) = (Vec::new(), Vec::new());
    let root = build(&gpts, 0, 0, 1, &mut nodes, &mut idx).expect("root") as usize;
    let lights: Vec<OmniVpl> = (0..8)
        .map(|i| OmniVpl {
            position: Vec3::new(0.01 * i as f32, 10.0, 0.0),
            intensity: Rgb::ONE,
        })
        .collect();
    let tree = LightTree::build_omni(&lights, 1);
    let ln = tree.root_node().expect("root");
    let b = point_pair_bound(&nodes[root], ln, false, f32::INFINITY);
    let mut truth = Rgb::ZERO;
    for g in &gpts {
        let ctx = ShadeCtx::new(*g, 1e-6, None);
        for l in &lights {
            truth += ctx.omni(l) * g.weight;
        }
    }
    assert!(b.x >= truth.x && b.x <= 1.05 * truth.x, "{b} vs {truth}");
}

#[test]
fn gather_tree_invariants_and_representatives() {
    use std::f32::consts::PI;
    for k in 0..300u64 {
        let mut rng = keyed_rng(8, 9, k);
        let n = 1 + (rng.next_f32() * 70.0) as usize;
        let pts = random_points(&mut rng, n, Vec3::ONE, [0.0, 0.3][(k % 2) as usize], k % 3);
        let base = 17;
        let mut nodes = vec![GatherNode {
            min: Vec3::ZERO,
            max: Vec3::ZERO,
            axis: Vec3::Z,
            cone_angle: 0.0,
            material: Rgb::ZERO,
            weight: 0.0,
            rep: 0,
            left: GatherNode::NONE,
            right: GatherNode::NONE,
            flags: 0,
        }]; // a node of a previous pixel
        let mut idx = Vec::new();
        let root = build(&pts, base, k, 3, &mut nodes, &mut idx).expect("root") as usize;
        assert_eq!(nodes.len(), 2 * n, "2n − 1 nodes after the previous one");
        let mut seen = vec![0; n];
        let mut stack = vec![root];
        while let Some(i) = stack.pop() {
            let nd = nodes[i];
            if nd.is_leaf() {
                let p = (nd.rep - base) as usize;
                seen[p] += 1;
                assert_eq!(nd.min, pts[p].position);
                assert_eq!(nd.weight, pts[p].weight);
                continue;
            }
            let (l, r) = (nodes[nd.left as usize], nodes[nd.right as usize]);
            assert!(nd.rep == l.rep || nd.rep == r.rep, "rep from a child");
            assert!((nd.weight - l.weight - r.weight).abs() <= 1e-5 * nd.weight);
            for c in [l, r] {
                assert!(nd.min.cmple(c.min).all() && nd.max.cmpge(c.max).all());
                assert!(nd.material.cmpge(c.material).all());
                if nd.cone_angle < PI {
                    let a = nd.axis.dot(c.axis).clamp(-1.0, 1.0).acos() + c.cone_angle;
                    assert!(a <= nd.cone_angle + 2e-3, "cone containment");
                }
            }
            stack.push(nd.left as usize);
            stack.push(nd.right as usize);
        }
        assert!(seen.iter().all(|&s| s == 1), "every point in one leaf");
    }
    // The root's representative is drawn ∝ weight: one point of weight 3 among 15 of
    // weight 1 represents the root with probability 1/6.
    let mut rng = keyed_rng(1, 1, 1);
    let mut pts = random_points(&mut rng, 16, Vec3::ZERO, 1.0, 1);
    for (i, p) in pts.iter_mut().enumerate() {
        p.weight = if i == 5 { 3.0 } else { 1.0 };
    }
    let runs = 6000u64;
    let mut hits = 0u64;
    for pixel in 0..runs {
        let (mut nodes, mut idx) = (Vec::new(), Vec::new());
        let root = build(&pts, 0, pixel, 42, &mut nodes, &mut idx).expect("root");
        hits += u64::from(nodes[root as usize].rep == 5);
    }
    let p = 1.0 / 6.0;
    let sd = (runs as f64 * p * (1.0 - p)).sqrt();
    let dev = (hits as f64 - runs as f64 * p).abs();
    assert!(
        dev < 4.5 * sd,
        "{hits} of {runs} (expected {})",
        runs as f64 * p
    );
}
