//! Every cluster bound is at least the true unshadowed contribution of the cluster's
//! lights, over random configurations (10⁶ samples, zero violations), including receivers
//! inside or touching the cluster's box, coincident lights and opposite normals, volume
//! gather points and media (filling space or a box).

use crate::gather::GatherPoint;
use crate::light::shading::ShadeCtx;
use crate::light::tree::LightTree;
use crate::light::{DirectionalVpl, OmniVpl, OrientedVpl};
use crate::math::{keyed_rng, uniform_sphere, Rgb, Rng};
use crate::scene::{Bsdf, Medium};
use crate::solver::cut::bounds::{directional_cluster_bound, point_cluster_bound, BoundCtx};
use glam::Vec3;

fn random_bsdf(rng: &mut Rng) -> Bsdf {
    let ns = [0.0, 1.0, 10.0, 100.0, 1e6][(rng.next_f32() * 5.0) as usize % 5];
    let glossy = rng.next_f32() < 0.6;
    Bsdf {
        kd: Rgb::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) * 0.5,
        ks: if glossy {
            Rgb::splat(0.5 * rng.next_f32())
        } else {
            Rgb::ZERO
        },
        ns,
    }
}

fn random_gp(rng: &mut Rng, lo: Vec3, hi: Vec3) -> GatherPoint {
    let ext = (hi - lo).max(Vec3::splat(1e-3));
    let c = 0.5 * (lo + hi);
    let position = match (rng.next_f32() * 4.0) as u32 {
        // Inside the box.
        0 => lo + (hi - lo) * Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()),
        // On a face of the box.
        1 => {
            let mut p = lo + (hi - lo) * Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32());
            let axis = (rng.next_f32() * 3.0) as usize % 3;
            p[axis] = if rng.next_f32() < 0.5 {
                lo[axis]
            } else {
                hi[axis]
            };
            p
        }
        // Near.
        2 => c + uniform_sphere(rng.next2()) * ext.length() * (0.5 + rng.next_f32()),
        // Far.
        _ => c + uniform_sphere(rng.next2()) * ext.length() * (2.0 + 20.0 * rng.next_f32()),
    };
    let normal = uniform_sphere(rng.next2());
    let mut wo = uniform_sphere(rng.next2());
    if wo.dot(normal) < 0.0 {
        wo = -wo;
    }
    GatherPoint {
        position,
        normal,
        ng: normal,
        wo,
        bsdf: random_bsdf(rng),
        weight: 1.0,
        time: 0.0,
    }
}

/// Checks `bound >= truth` per channel, with a relative slack for f32 rounding (also
/// used by MDLC's bound tests).
pub(crate) fn check(bound: Rgb, truth: Rgb, what: &str, violations: &mut u32) {
    for c in 0..3 {
        let ok = bound[c] >= truth[c] * (1.0 - 1e-4) - 1e-30;
        if !ok {
            *violations += 1;
            if *violations <= 5 {
                eprintln!("{what}: bound {bound} < truth {truth}");
            }
        }
    }
}

#[test]
fn cluster_bounds_are_upper_bounds() {
    let mut violations = 0u32;
    let mut samples = 0u64;
    let mut nonzero = 0u64;
    let clusters = 4_000u64;
    for k in 0..clusters {
        let mut rng = keyed_rng(11, 77, k);
        let n = 1 + (rng.next_f32() * 8.0) as usize;
        let center = uniform_sphere(rng.next2()) * 3.0 * rng.next_f32();
        // Spread: sometimes zero (coincident lights), sometimes large.
        let spread = match k % 4 {
            0 => 0.0,
            1 => 1e-4,
            _ => 2.0 * rng.next_f32(),
        };
        let cone_axis = uniform_sphere(rng.next2());
        // Normal spread: tight cone, wide, or opposite normals (half-angle π).
        let mode = (k / 4) % 3;
        let mut omni = Vec::new();
        let mut oriented = Vec::new();
        let mut directional = Vec::new();
        for _ in 0..n {
            let p =
                center + (Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) - 0.5) * spread;
            let nrm = match mode {
                0 => (cone_axis + uniform_sphere(rng.next2()) * 0.2).normalize(),
                1 => uniform_sphere(rng.next2()),
                _ => {
                    if rng.next_f32() < 0.5 {
                        cone_axis
                    } else {
                        -cone_axis
                    }
                }
            };
            let i = Rgb::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) + Rgb::splat(1e-3);
            omni.push(OmniVpl {
                position: p,
                intensity: i,
            });
            oriented.push(OrientedVpl {
                position: p,
                normal: nrm,
                intensity: i,
            });
            directional.push(DirectionalVpl {
                direction: nrm,
                irradiance: i,
            });
        }
        let to = LightTree::build_omni(&omni, k);
        let tr = LightTree::build_oriented(&oriented, 5.0, k);
        let td = LightTree::build_directional(&directional, k);
        let (Some(ro), Some(rr), Some(rd)) = (to.root_node(), tr.root_node(), td.root_node())
        else {
            panic!("trees have roots");
        };
        for _ in 0..84 {
            let gp = random_gp(&mut rng, rr.min, rr.max);
            let clamp = if rng.next_f32() < 0.2 {
                10.0 * rng.next_f32() + 0.01
            } else {
                f32::INFINITY
            };
            // A quarter of the points are volume points; a third of the time there is a
            // medium filling space, a third of the time one in a box.
            let gp = if rng.next_f32() < 0.25 {
                GatherPoint::volume(gp.position, gp.wo, 1.0, 0.0)
            } else {
                gp
            };
            let medium = match (rng.next_f32() * 3.0) as u32 {
                0 => None,
                1 => Some(Medium::new(2.0 * rng.next_f32(), rng.next_f32(), None, 1)),
                _ => Some(Medium::new(
                    2.0 * rng.next_f32(),
                    rng.next_f32(),
                    Some(crate::math::Aabb {
                        min: rr.min - 0.5 * rng.next_f32(),
                        max: rr.max,
                    }),
                    1,
                )),
            };
            let ctx = ShadeCtx::new(gp, 0.0, Some(clamp).filter(|c| c.is_finite()))
                .with_medium(medium.as_ref());
            let t_omni: Rgb = omni.iter().map(|l| ctx.omni(l)).sum();
            let t_or: Rgb = oriented.iter().map(|l| ctx.oriented(l)).sum();
            let t_dir: Rgb = directional.iter().map(|l| ctx.directional(l)).sum();
            let bc = BoundCtx::new(&gp).with_medium(medium.as_ref());
            check(
                point_cluster_bound(ro, &bc, false, clamp),
                t_omni,
                "omni",
                &mut violations,
            );
            check(
                point_cluster_bound(rr, &bc, true, clamp),
                t_or,
                "oriented",
                &mut violations,
            );
            let before = violations;
            check(
                directional_cluster_bound(rd, &bc),
                t_dir,
                "directional",
                &mut violations,
            );
            if violations > before && violations < 4 {
                let worst = directional
                    .iter()
                    .map(|l| rd.axis.dot(l.direction).clamp(-1.0, 1.0).acos())
                    .fold(0.0f32, f32::max);
                eprintln!("n={n} mode={mode} axis={} angle={} worst child angle={worst} sum I={} node I={}", rd.axis, rd.cone_angle,
                    directional.iter().map(|l| l.irradiance).sum::<Rgb>(), rd.intensity);
            }
            samples += 3;
            nonzero += u64::from(t_or.max_element() > 0.0);
        }
    }
    eprintln!(
        "{samples} bound samples, {nonzero} oriented with non-zero truth, {violations} violations"
    );
    assert!(samples >= 1_000_000);
    assert_eq!(violations, 0);
}

#[test]
fn merged_cones_contain_their_children() {
    use crate::light::tree::merge_cones;
    let mut rng = keyed_rng(5, 5, 5);
    for _ in 0..100_000 {
        let a1 = uniform_sphere(rng.next2());
        let a2 = match (rng.next_f32() * 3.0) as u32 {
            0 => a1,
            1 => -a1,
            _ => uniform_sphere(rng.next2()),
        };
        let t1 = if rng.next_f32() < 0.3 {
            0.0
        } else {
            rng.next_f32() * std::f32::consts::PI
        };
        let t2 = if rng.next_f32() < 0.3 {
            0.0
        } else {
            rng.next_f32() * std::f32::consts::PI
        };
        let (axis, t) = merge_cones(a1, t1, a2, t2);
        assert!((axis.length() - 1.0).abs() < 1e-4);
        if t >= std::f32::consts::PI {
            continue; // the whole sphere
        }
        let ang1 = axis.dot(a1).clamp(-1.0, 1.0).acos() + t1;
        let ang2 = axis.dot(a2).clamp(-1.0, 1.0).acos() + t2;
        assert!(
            ang1 <= t + 1e-3 && ang2 <= t + 1e-3,
            "{a1} {t1} {a2} {t2} -> {axis} {t}: {ang1} {ang2}"
        );
    }
}

/// The final cuts keep the stopping rule with the parked nodes counted: every node's bound
/// is at most `error ×` the cut's estimate (unless the cut hit its cap) and at least the
/// true unshadowed contribution of the node's lights, whether the bound is the node's own
/// or inherited from its parent. The run must have parked nodes and unparked some (the
/// limit falls as occluded representatives are found), so both paths are exercised.
#[test]
fn final_cuts_keep_the_stopping_rule_with_parked_nodes() {
    use super::{Lightcuts, Scratch};
    use crate::light::tree::LightTrees;
    use crate::scene::{Overrides, Scene};
    use crate::solver::cut::{magnitude, Trees};
    use crate::solver::{Frame, SolverStats};
    use crate::visibility::{self, BackendKind};

    let ov = Overrides {
        vpls: Some(4_000),
        bounces: Some(3),
        width: Some(24),
        height: Some(24),
        ..Default::default()
    };
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/cornell_mcguire/scene.toml");
    let scene = Scene::load(&path, &ov).expect("scene");
    let vis =
        visibility::build(BackendKind::default_available(), scene.geometry()).expect("backend");
    let (set, _) = crate::light::generate(&scene, vis.as_ref());
    let gather = crate::gather::trace(&scene, vis.as_ref(), 1, 1);
    let progress = indicatif::ProgressBar::hidden();
    let frame = Frame {
        scene: &scene,
        gather: &gather,
        lights: &set,
        vis: vis.as_ref(),
        seed: 1,
        spot: crate::solver::cut::spot::SpotMode::Exact,
        region: None,
        light_trees: None,
        progress: &progress,
    };
    let built = LightTrees::build(&set, scene.diagonal(), 1);
    let trees = Trees::new(&built, &frame);
    let lc = Lightcuts::default();
    let error = lc.settings.error;
    let points: Vec<_> = gather.points.iter().map(|gp| (0, *gp)).collect();
    let mut sc = Scratch::new();
    let mut stats = SolverStats::default();
    let (mut nodes, mut parked, mut unparked, mut capped) = (0usize, 0usize, 0u32, 0usize);
    for chunk in points.chunks(16) {
        lc.block(&frame, &trees, chunk, &mut sc, &mut stats);
        for (k, cut) in sc.cuts.iter().take(chunk.len()).enumerate() {
            parked += cut.parked.len();
            unparked += cut.unparked;
            if cut.size >= lc.settings.cut_limit(frame.lights.len()) {
                capped += 1;
                continue;
            }
            let limit = error * magnitude(cut.total.as_vec3()).max(0.0);
            let ctx = &sc.ctxs[k].0;
            for e in cut.nodes() {
                nodes += 1;
                assert!(e.bound <= limit, "bound {} above limit {limit}", e.bound);
                // The true unshadowed contribution of the node's lights.
                let tree = trees.trees[e.tree as usize];
                let (mut truth, mut stack) = (0.0f32, vec![e.node]);
                while let Some(i) = stack.pop() {
                    let n = &tree.nodes[i as usize];
                    if n.is_leaf() {
                        truth += magnitude(trees.shade(ctx, e.tree, n).0);
                    } else {
                        stack.extend([n.left, n.right]);
                    }
                }
                assert!(
                    e.bound >= truth * (1.0 - 1e-4),
                    "bound {} below the truth {truth}",
                    e.bound
                );
            }
        }
    }
    eprintln!("{nodes} cut nodes checked, {parked} parked at the end, {unparked} unparked, {capped} capped");
    assert!(nodes > 10_000 && parked > 1_000 && unparked > 0);
}

/// The default cut limit is the paper's 1000 up to 10⁴ lights and a tenth of the lights
/// beyond; an explicit `max_cut` is kept whatever the light count.
#[test]
fn cut_limit_scales_with_the_light_count_by_default() {
    let auto = super::LightcutsSettings::default();
    assert_eq!(auto.max_cut, 0);
    assert_eq!(auto.cut_limit(0), 1000);
    assert_eq!(auto.cut_limit(10_000), 1000);
    assert_eq!(auto.cut_limit(100_000), 10_000);
    assert_eq!(auto.cut_limit(1_000_000), 100_000);
    let fixed = super::LightcutsSettings {
        max_cut: 1000,
        ..auto
    };
    assert_eq!(fixed.cut_limit(1_000_000), 1000);
}
