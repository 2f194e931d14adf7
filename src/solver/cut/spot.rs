//! Spot lights' direct light: a fourth light kind with its own light tree and cut.
//!
//! A spot light at `p` with axis `a`, intensity `I` (W/sr) and smoothstep falloff
//! ([`crate::scene::SpotLight::falloff`]) lights a receiver `x` like an omni light of
//! intensity `I · falloff(a·(x−p)/|x−p|)`: [`towards`] gives that light and
//! [`ShadeCtx::omni`] shades it, so the VPL clamp treats spots like point lights.
//!
//! Spots are kept apart from the VPL arrays (their indirect light reaches the solvers as
//! VPLs deposited by spot-light paths, [`mod@crate::light::generate`]). Their direct light is
//! added to every solver's image here, in one of two ways:
//!
//! * **exact** (`--spot-error 0`, brute force's default): one shadow ray per spot and
//!   gather point;
//! * **cut** (every other method's default, at 2%): a Lightcuts cut (Walter et al. 2005,
//!   §4) over a binary tree of the spots, built like the oriented-light tree (positions
//!   and axes, the paper's similarity metric with `c` = the scene diagonal) and refined to
//!   `--spot-error` with the paper's 1000-node cap. A cluster's bound is
//!   `I_C · f_ub · min(clamp, cos_x,ub / d²_min) · falloff_ub`, where `falloff_ub` is the
//!   smoothstep of the emitter-cosine bound of the cluster's axis cone over its box
//!   ([`emitter_cos_bound`]) with the cluster's smallest inner and outer cone cosines:
//!   the smoothstep grows with the cosine and shrinks as either cone cosine grows, so it
//!   bounds every member's falloff. The threshold is relative to the spot light alone at
//!   that gather point (stricter than the paper's, which is relative to all light).
//!
//! Rows of the image are the unit of work: a row's gather points refine their cuts in
//! lockstep, and each refinement step's new shadow rays go to the backend in one batch.
//! Every gather point's cut depends only on that point, so the image is the same for any
//! thread count or part split.

use super::bounds::{emitter_cos_bound, point_cluster_bound, BoundCtx};
use super::heap::CutHeap;
use crate::film::Film;
use crate::gather::{GatherBuffer, GatherPoint};
use crate::light::shading::ShadeCtx;
use crate::light::spot::towards;
use crate::light::tree::{LightNode, LightTree};
use crate::light::{OmniVpl, OrientedVpl};
use crate::math::Rgb;
use crate::scene::{Scene, SpotLight};
use crate::visibility::{Ray, Visibility};
use glam::{DVec3, Vec3};
use rayon::prelude::*;

/// How [`add_direct`] sums the spot lights.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SpotMode {
    /// Every spot at every gather point.
    Exact,
    /// A lightcut over the spot tree with this relative error and cut-size cap.
    Cut { error: f32, max_cut: u32 },
}

/// The spot lights of a scene as a light tree, with each node's smallest inner and outer
/// cone cosines (the loosest falloff of its members).
#[derive(Clone, Debug)]
pub struct SpotTree {
    pub tree: LightTree,
    /// Per node: `(min cos_outer, min cos_inner)` over the node's spots.
    pub cones: Vec<(f32, f32)>,
}

impl SpotTree {
    pub fn build(spots: &[SpotLight], scene_diagonal: f32, seed: u64) -> SpotTree {
        let as_oriented: Vec<OrientedVpl> = spots
            .iter()
            .map(|s| OrientedVpl {
                position: s.position,
                normal: s.direction,
                intensity: s.intensity,
            })
            .collect();
        let tree = LightTree::build_oriented(&as_oriented, scene_diagonal, seed);
        // Children precede their parents in the node array (leaves first, joins after).
        let mut cones = vec![(1.0f32, 1.0f32); tree.nodes.len()];
        for (i, n) in tree.nodes.iter().enumerate() {
            cones[i] = if n.is_leaf() {
                let s = &spots[n.rep as usize];
                (s.cos_outer, s.cos_inner)
            } else {
                let (a, b) = (cones[n.left as usize], cones[n.right as usize]);
                (a.0.min(b.0), a.1.min(b.1))
            };
        }
        SpotTree { tree, cones }
    }

    /// Upper bound (RGB) of the unshadowed light of node `i`'s spots at the gather point.
    pub fn bound(&self, i: u32, b: &BoundCtx, clamp: f32) -> Rgb {
        let node = &self.tree.nodes[i as usize];
        let (co, ci) = self.cones[i as usize];
        let cos = emitter_cos_bound(node, b.gp.position);
        let probe = SpotLight {
            position: Vec3::ZERO,
            direction: Vec3::Z,
            intensity: Rgb::ONE,
            cos_inner: ci,
            cos_outer: co,
        };
        let falloff = probe.falloff(cos);
        if falloff <= 0.0 {
            return Rgb::ZERO;
        }
        point_cluster_bound(node, b, false, clamp) * falloff
    }
}

/// Adds the spot lights' direct light to `film` (weighted like the solvers' gather
/// points) for the image rows `rows` (a block's band, or all of them). Returns the shadow
/// rays traced and the summed cut size over the gather points (spots per point when
/// exact).
pub fn add_direct(
    scene: &Scene,
    gather: &GatherBuffer,
    vis: &dyn Visibility,
    film: &mut Film,
    rows: std::ops::Range<usize>,
    mode: SpotMode,
) -> (u64, u64) {
    if scene.spot_lights().is_empty() {
        return (0, 0);
    }
    let eps = scene.ray_epsilon();
    let w = gather.width;
    let y0 = rows.start;
    let tree = match mode {
        SpotMode::Exact => None,
        SpotMode::Cut { error, max_cut } => Some((
            SpotTree::build(scene.spot_lights(), scene.diagonal(), scene.vpl.seed),
            error,
            max_cut.max(1),
        )),
    };
    let rows: Vec<(Vec<Rgb>, u64, u64)> = rows
        .into_par_iter()
        .map(|y| {
            let points = &gather.points
                [gather.pixel_start[y * w] as usize..gather.pixel_start[(y + 1) * w] as usize];
            let ctxs: Vec<ShadeCtx> = points
                .iter()
                .map(|gp| {
                    ShadeCtx::new(*gp, eps, scene.vpl.clamp).with_medium(scene.medium.as_ref())
                })
                .collect();
            let (per_point, rays, cut) = match &tree {
                None => exact_row(scene.spot_lights(), &ctxs, vis),
                Some((t, error, max_cut)) => {
                    cut_row(scene.spot_lights(), t, &ctxs, vis, *error, *max_cut)
                }
            };
            let mut sums = vec![DVec3::ZERO; w];
            for (x, sum) in sums.iter_mut().enumerate() {
                let (a, b) = (
                    gather.pixel_start[y * w + x] as usize,
                    gather.pixel_start[y * w + x + 1] as usize,
                );
                let base = gather.pixel_start[y * w] as usize;
                for k in a..b {
                    *sum += (per_point[k - base] * points[k - base].weight).as_dvec3();
                }
            }
            (sums.iter().map(|s| s.as_vec3()).collect(), rays, cut)
        })
        .collect();
    let (mut traced, mut cut) = (0, 0);
    for (k, (row, n, c)) in rows.into_iter().enumerate() {
        let y = y0 + k;
        for (x, v) in row.into_iter().enumerate() {
            film.pixels[y * w + x] += v;
        }
        traced += n;
        cut += c;
    }
    (traced, cut)
}

/// Every spot at every gather point of a row; one batch for the row.
fn exact_row(spots: &[SpotLight], ctxs: &[ShadeCtx], vis: &dyn Visibility) -> (Vec<Rgb>, u64, u64) {
    let mut out = vec![Rgb::ZERO; ctxs.len()];
    let mut rays: Vec<Ray> = Vec::new();
    let mut terms: Vec<(usize, Rgb)> = Vec::new();
    for (i, ctx) in ctxs.iter().enumerate() {
        for s in spots {
            let c = ctx.omni(&towards(s, ctx.gp.position));
            if c.max_element() <= 0.0 {
                continue;
            }
            match ctx.segment_to(s.position) {
                Some(r) => {
                    rays.push(r);
                    terms.push((i, c));
                }
                None => out[i] += c,
            }
        }
    }
    let mut occluded = vec![false; rays.len()];
    if !rays.is_empty() {
        vis.occluded_batch(&rays, &mut occluded);
    }
    for ((i, c), o) in terms.iter().zip(&occluded) {
        if !o {
            out[*i] += *c;
        }
    }
    let n = (ctxs.len() * spots.len()) as u64;
    (out, rays.len() as u64, n)
}

/// A node in a gather point's spot cut.
#[derive(Clone, Copy, Debug)]
struct Entry {
    /// Channel sum of the error bound (0 for leaves, which are exact).
    key: f32,
    node: u32,
    /// Whether the representative is visible.
    visible: bool,
    estimate: Rgb,
}

/// A node waiting for its representative's shadow ray.
struct Pending {
    point: usize,
    node: u32,
    unshadowed: Rgb,
}

/// Lightcuts over the spot tree for a row's gather points, refined in lockstep.
fn cut_row(
    spots: &[SpotLight],
    t: &SpotTree,
    ctxs: &[ShadeCtx],
    vis: &dyn Visibility,
    error: f32,
    max_cut: u32,
) -> (Vec<Rgb>, u64, u64) {
    let Some(root) = t.tree.root else {
        return (vec![Rgb::ZERO; ctxs.len()], 0, 0);
    };
    let nodes = &t.tree.nodes;
    let bctx: Vec<BoundCtx> = ctxs.iter().map(|c| BoundCtx::new(&c.gp)).collect();
    let mut heaps: Vec<CutHeap<Entry>> = vec![CutHeap::new(); ctxs.len()];
    let mut totals = vec![DVec3::ZERO; ctxs.len()];
    let mut active: Vec<usize> = (0..ctxs.len()).collect();
    let mut pending: Vec<Pending> = Vec::new();
    let mut rays: Vec<Ray> = Vec::new();
    let mut occluded: Vec<bool> = Vec::new();
    let mut traced = 0u64;

    // The unshadowed light of node `i` at point `p` through its representative.
    let unshadowed = |p: usize, i: u32| -> (Rgb, Vec3) {
        let node = &nodes[i as usize];
        let s = &spots[node.rep as usize];
        let gp: &GatherPoint = &ctxs[p].gp;
        // The representative carries the cluster's intensity: I_C · falloff_rep.
        let d = (gp.position - s.position).normalize_or_zero();
        let l = OmniVpl {
            position: s.position,
            intensity: node.intensity * s.falloff(s.direction.dot(d)),
        };
        (ctxs[p].omni(&l), s.position)
    };
    let entry = |p: usize, i: u32, visible: bool, estimate: Rgb| -> Entry {
        let node: &LightNode = &nodes[i as usize];
        let key = if node.is_leaf() {
            0.0
        } else {
            let b = t.bound(i, &bctx[p], ctxs[p].clamp);
            b.x + b.y + b.z
        };
        Entry {
            key,
            node: i,
            visible,
            estimate,
        }
    };
    // Queues node `i` of point `p`: shadow ray when its light is non-zero.
    let queue = |p: usize,
                 i: u32,
                 pending: &mut Vec<Pending>,
                 rays: &mut Vec<Ray>,
                 heaps: &mut [CutHeap<Entry>],
                 totals: &mut [DVec3]| {
        let (c, y) = unshadowed(p, i);
        if c.max_element() > 0.0 {
            if let Some(r) = ctxs[p].segment_to(y) {
                rays.push(r);
                pending.push(Pending {
                    point: p,
                    node: i,
                    unshadowed: c,
                });
                return;
            }
        }
        let e = entry(p, i, true, c);
        totals[p] += c.as_dvec3();
        heaps[p].push(e.key, e);
    };

    for p in 0..ctxs.len() {
        queue(p, root, &mut pending, &mut rays, &mut heaps, &mut totals);
    }
    loop {
        // Resolve this step's shadow rays in one batch.
        if !rays.is_empty() {
            occluded.clear();
            occluded.resize(rays.len(), false);
            vis.occluded_batch(&rays, &mut occluded);
            traced += rays.len() as u64;
            for (q, &o) in pending.iter().zip(&occluded) {
                let est = if o { Rgb::ZERO } else { q.unshadowed };
                totals[q.point] += est.as_dvec3();
                let e = entry(q.point, q.node, !o, est);
                heaps[q.point].push(e.key, e);
            }
            rays.clear();
            pending.clear();
        }
        // One refinement per active point.
        active.retain(|&p| {
            let heap = &heaps[p];
            let Some(top) = heap.peek() else {
                return false;
            };
            let total = totals[p];
            let limit = error * (total.x + total.y + total.z).max(0.0) as f32;
            top.key > 0.0 && top.key > limit && (heap.len() as u32) < max_cut
        });
        if active.is_empty() {
            break;
        }
        for &p in &active {
            let Some(top) = heaps[p].peek() else {
                continue;
            };
            heaps[p].pop();
            totals[p] -= top.estimate.as_dvec3();
            let node = &nodes[top.node as usize];
            for child in [node.left, node.right] {
                if nodes[child as usize].rep == node.rep {
                    // Shares the parent's representative: its visibility is known.
                    let (c, _) = unshadowed(p, child);
                    let est = if top.visible { c } else { Rgb::ZERO };
                    totals[p] += est.as_dvec3();
                    let e = entry(p, child, top.visible, est);
                    heaps[p].push(e.key, e);
                } else {
                    queue(p, child, &mut pending, &mut rays, &mut heaps, &mut totals);
                }
            }
        }
    }
    let cut: u64 = heaps.iter().map(|h| h.len() as u64).sum();
    let out = heaps
        .iter()
        .map(|h| {
            let s: DVec3 = h.iter().map(|e| e.estimate.as_dvec3()).sum();
            s.as_vec3()
        })
        .collect();
    (out, traced, cut)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::keyed_rng;
    use crate::scene::Bsdf;

    fn unit(u: [f32; 2]) -> Vec3 {
        let z = 1.0 - 2.0 * u[0];
        let r = (1.0 - z * z).max(0.0).sqrt();
        let phi = std::f32::consts::TAU * u[1];
        Vec3::new(r * phi.cos(), r * phi.sin(), z)
    }

    /// Every node's bound covers the summed unshadowed light of its spots, for random
    /// spot sets, receivers (inside and outside the boxes), normals and materials.
    #[test]
    fn spot_cluster_bounds_cover_their_members() {
        let mut checks = 0u64;
        for trial in 0..60u64 {
            let mut rng = keyed_rng(trial, 1000, 0);
            let n = 2 + (rng.next_u64() % 120) as usize;
            let spread = 0.01 + 2.0 * rng.next_f32();
            let spots: Vec<SpotLight> = (0..n)
                .map(|_| {
                    let p = Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) * spread;
                    let outer = (1.0 + 120.0 * rng.next_f32()).to_radians();
                    let inner = outer * rng.next_f32();
                    let axis = if trial % 3 == 0 {
                        -Vec3::Y
                    } else {
                        unit(rng.next2())
                    };
                    SpotLight {
                        position: p,
                        direction: axis,
                        intensity: Rgb::new(rng.next_f32(), rng.next_f32(), rng.next_f32())
                            * 10f32.powf(6.0 * rng.next_f32() - 3.0),
                        cos_inner: inner.cos(),
                        cos_outer: outer.cos(),
                    }
                })
                .collect();
            let t = SpotTree::build(&spots, 3.0, trial);
            let clamp = if trial % 4 == 0 { 5.0 } else { f32::INFINITY };
            let mut sums = vec![Rgb::ZERO; t.tree.nodes.len()];
            for r in 0..150u64 {
                let mut rng = keyed_rng(trial, 1001, r);
                let x = (Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) * 1.4
                    - Vec3::splat(0.2))
                    * spread;
                let normal = unit(rng.next2());
                let wo = unit(rng.next2());
                let wo = if wo.dot(normal) < 0.0 { -wo } else { wo };
                let glossy = r % 2 == 0;
                let gp = GatherPoint {
                    position: x,
                    normal,
                    ng: normal,
                    wo,
                    bsdf: Bsdf {
                        kd: Rgb::splat(0.7),
                        ks: if glossy { Rgb::splat(0.3) } else { Rgb::ZERO },
                        ns: 10f32.powf(3.0 * rng.next_f32()),
                    },
                    weight: 1.0,
                    time: 0.0,
                };
                let ctx = ShadeCtx::new(gp, 1e-4, (clamp < f32::INFINITY).then_some(clamp));
                let b = BoundCtx::new(&gp);
                for (i, node) in t.tree.nodes.iter().enumerate() {
                    sums[i] = if node.is_leaf() {
                        ctx.omni(&towards(&spots[node.rep as usize], x))
                    } else {
                        sums[node.left as usize] + sums[node.right as usize]
                    };
                    let bound = t.bound(i as u32, &b, ctx.clamp);
                    let s = sums[i];
                    assert!(
                        bound.cmpge(s * (1.0 - 1e-4)).all(),
                        "trial {trial} receiver {r} node {i}: bound {bound} < {s}"
                    );
                    checks += 1;
                }
            }
        }
        assert!(checks > 1_000_000, "{checks} checks");
    }
}
