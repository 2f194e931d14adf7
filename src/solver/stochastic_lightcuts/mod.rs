//! Stochastic Lightcuts (C. Yuksel, "Stochastic Lightcuts", HPG 2019).
//!
//! Per gather point, a cut through the three light trees ([`crate::light::tree`]) is chosen
//! from the unshadowed cluster bounds alone ([`crate::solver::cut::bounds`]): starting from
//! the roots, the node with the largest bound is replaced by its children until the cut
//! holds `cut_size` nodes (leaves are never split). Then each cut node, instead of a fixed
//! representative, picks one of its lights by walking down its subtree, taking a child with
//! probability
//!
//! `p_child = (1 − δ) · B_child / (B_left + B_right) + δ · I_child / (I_left + I_right)`
//!
//! (`B` the child's bound at the gather point, `I` its intensity summed over the channels,
//! `δ` = [`DEFENSIVE`]), and contributes that light's value with visibility divided by the
//! product of the probabilities on its path. Every light with a non-zero intensity has a
//! positive probability, so the estimate is unbiased with respect to the exact VPL sum
//! (brute force on the same lights), whatever the cut; its variance falls with the cut
//! size and, over independent gather points, as 1/spp. The defensive share keeps the
//! estimator unbiased where a bound is infinite (a cluster around the gather point with
//! no clamp) at a small cost in variance: Yuksel's importance is a heuristic too, and any
//! positive choice is unbiased.
//!
//! One shadow ray per cut node. The gather points of a block choose their cuts, sample
//! their lights and send all their shadow rays to the backend in one batch. Each gather
//! point draws from its own keyed stream (seed, sample seed, index), so the image is the
//! same for any thread count or part split.

pub mod method;

pub use method::METHOD;

use super::cut::heap::CutHeap;
use super::cut::{bounds, frame_trees, magnitude, Trees};
use super::{blocks, Frame, Solver, SolverStats};
use crate::film::Film;
use crate::gather::GatherPoint;
use crate::light::shading::ShadeCtx;
use crate::light::tree::LightNode;
use crate::math::{domain, keyed_rng, Rgb, Rng};
use crate::visibility::Ray;
use glam::DVec3;
use rayon::prelude::*;

/// Share of the intensity-proportional choice in the child probabilities.
pub const DEFENSIVE: f32 = 0.1;

/// Stochastic Lightcuts settings.
#[derive(Clone, Copy, Debug, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct StochasticSettings {
    /// Nodes per cut (Yuksel renders with cuts of a few to a few tens of nodes; ours: 32).
    pub cut_size: u32,
    /// Edge in pixels of the blocks whose shadow rays are traced in one batch.
    pub block: usize,
    /// Varies the light choices (not the VPLs or the gather points): renders with
    /// different sample seeds are independent estimates of the same image.
    pub sample_seed: u64,
}

impl Default for StochasticSettings {
    fn default() -> Self {
        StochasticSettings {
            cut_size: 32,
            block: 8,
            sample_seed: 0,
        }
    }
}

/// The Stochastic Lightcuts solver.
#[derive(Clone, Debug, Default)]
pub struct StochasticLightcuts {
    pub settings: StochasticSettings,
}

/// The largest finite value of a bound, so that an infinite one still orders first.
#[inline]
fn finite(b: f32) -> f32 {
    if b.is_nan() {
        f32::MAX
    } else {
        b.min(f32::MAX)
    }
}

/// A cut node: its tree and index.
#[derive(Clone, Copy, Default)]
struct Node {
    tree: u8,
    node: u32,
}

/// A sampled light waiting for its shadow ray.
struct Pending {
    /// Index of the gather point in the block.
    point: u32,
    /// The light's unshadowed value divided by its probability.
    value: Rgb,
    /// Into the block's rays, or `u32::MAX` when no ray is needed (the light is at the
    /// point itself).
    ray: u32,
}

/// Per-worker scratch, reused across blocks.
#[derive(Default)]
struct Scratch {
    heap: CutHeap<Node>,
    leaves: Vec<Node>,
    pending: Vec<Pending>,
    rays: Vec<Ray>,
    occluded: Vec<bool>,
}

impl StochasticLightcuts {
    /// The cut of one gather point: up to `cut_size` nodes, split by largest bound.
    fn choose_cut(&self, trees: &Trees<'_>, bc: &bounds::BoundCtx, sc: &mut Scratch) {
        sc.heap.clear();
        sc.leaves.clear();
        let bound = |t: u8, n: &LightNode| finite(trees.node_bound(bc, t, n));
        for (t, tree) in trees.trees.iter().enumerate() {
            if let Some(root) = tree.root {
                let n = Node {
                    tree: t as u8,
                    node: root,
                };
                let b = bound(n.tree, &tree.nodes[root as usize]);
                sc.heap.push(b, n);
            }
        }
        let cap = self.settings.cut_size.max(1) as usize;
        while let Some(top) = sc.heap.peek() {
            let tree = trees.trees[top.tree as usize];
            let node = &tree.nodes[top.node as usize];
            if node.is_leaf() {
                sc.heap.pop();
                sc.leaves.push(top);
                continue;
            }
            if sc.heap.len() + sc.leaves.len() >= cap {
                break;
            }
            let (l, r) = (node.left, node.right);
            let left = Node {
                tree: top.tree,
                node: l,
            };
            let right = Node {
                tree: top.tree,
                node: r,
            };
            let _ = sc
                .heap
                .replace_top(bound(top.tree, &tree.nodes[l as usize]), left);
            sc.heap
                .push(bound(top.tree, &tree.nodes[r as usize]), right);
        }
        let Scratch { heap, leaves, .. } = sc;
        leaves.extend(heap.iter().copied());
    }

    /// Walks from `start` to a leaf, choosing children as the module documentation says;
    /// returns the leaf and the probability of having reached it.
    fn sample_leaf<'t>(
        trees: &'t Trees<'_>,
        bc: &bounds::BoundCtx,
        start: Node,
        rng: &mut Rng,
    ) -> Option<(&'t LightNode, f32)> {
        let tree = trees.trees[start.tree as usize];
        let mut node = &tree.nodes[start.node as usize];
        let mut p = 1.0f32;
        while !node.is_leaf() {
            let (l, r) = (
                &tree.nodes[node.left as usize],
                &tree.nodes[node.right as usize],
            );
            let (bl, br) = (
                trees.node_bound(bc, start.tree, l),
                trees.node_bound(bc, start.tree, r),
            );
            let (il, ir) = (magnitude(l.intensity), magnitude(r.intensity));
            let total = il + ir;
            if total.is_nan() || total <= 0.0 {
                return None;
            }
            let by_intensity = il / (il + ir);
            // Where a bound is infinite (or both are 0) the intensities decide alone.
            let by_bound = if bl.is_finite() && br.is_finite() && bl + br > 0.0 {
                bl / (bl + br)
            } else {
                by_intensity
            };
            let pl = (1.0 - DEFENSIVE) * by_bound + DEFENSIVE * by_intensity;
            if rng.next_f32() < pl {
                p *= pl;
                node = l;
            } else {
                p *= 1.0 - pl;
                node = r;
            }
            if p <= 0.0 {
                return None;
            }
        }
        Some((node, p))
    }

    /// Renders one block's gather points (`(pixel, global index, point)`); returns each
    /// point's estimate.
    fn block(
        &self,
        frame: &Frame<'_>,
        trees: &Trees<'_>,
        points: &[(usize, usize, GatherPoint)],
        sc: &mut Scratch,
        stats: &mut SolverStats,
    ) -> (Vec<DVec3>, u64) {
        let eps = frame.scene.ray_epsilon();
        let medium = frame.scene.medium.as_ref();
        let seed = frame.seed ^ crate::math::key(self.settings.sample_seed, domain::SOLVER, 0);
        sc.pending.clear();
        sc.rays.clear();
        let mut cut_sum = 0u64;
        for (k, (_, index, gp)) in points.iter().enumerate() {
            let ctx = ShadeCtx::new(*gp, eps, frame.scene.vpl.clamp).with_medium(medium);
            let bc = bounds::BoundCtx::new(gp).with_medium(medium);
            self.choose_cut(trees, &bc, sc);
            cut_sum += sc.leaves.len() as u64;
            let mut rng = keyed_rng(seed, domain::STOCHASTIC_LIGHTCUTS, *index as u64);
            for i in 0..sc.leaves.len() {
                let start = sc.leaves[i];
                let Some((leaf, p)) = Self::sample_leaf(trees, &bc, start, &mut rng) else {
                    continue;
                };
                let (value, target) = trees.shade(&ctx, start.tree, leaf);
                stats.light_evals += 1;
                let peak = value.max_element();
                if peak.is_nan() || peak <= 0.0 {
                    continue;
                }
                let ray = match target.ray(&ctx) {
                    Some(r) => {
                        sc.rays.push(r);
                        sc.rays.len() as u32 - 1
                    }
                    None => u32::MAX,
                };
                sc.pending.push(Pending {
                    point: k as u32,
                    value: value / p,
                    ray,
                });
            }
        }
        sc.occluded.clear();
        sc.occluded.resize(sc.rays.len(), false);
        if !sc.rays.is_empty() {
            frame.vis.occluded_batch(&sc.rays, &mut sc.occluded);
        }
        stats.shadow_rays += sc.rays.len() as u64;
        let mut out = vec![DVec3::ZERO; points.len()];
        for e in &sc.pending {
            if e.ray == u32::MAX || !sc.occluded[e.ray as usize] {
                out[e.point as usize] += e.value.as_dvec3();
            }
        }
        (out, cut_sum)
    }
}

impl Solver for StochasticLightcuts {
    fn name(&self) -> &'static str {
        "stochastic-lightcuts"
    }

    fn render(&self, frame: &Frame<'_>, film: &mut Film) -> SolverStats {
        let (built, tree_build_s) = frame_trees(frame);
        let trees = Trees::new(&built, frame);
        let g = frame.gather;
        let (w, h) = (g.width, g.height);
        let block_list: Vec<_> = blocks(w, h, self.settings.block.max(1))
            .into_iter()
            .filter(|&(x0, y0, x1, y1)| frame.wants(x0, y0, x1, y1))
            .collect();
        let results: Vec<_> = block_list
            .par_iter()
            .map_init(Scratch::default, |sc, &(x0, y0, x1, y1)| {
                let mut points = Vec::new();
                for y in y0..y1 {
                    for x in x0..x1 {
                        let p = y * w + x;
                        let first = g.pixel_start[p] as usize;
                        for (i, gp) in g.pixel_points(p).iter().enumerate() {
                            points.push((p, first + i, *gp));
                        }
                    }
                }
                let mut stats = SolverStats::default();
                let (values, cut_sum) = self.block(frame, &trees, &points, sc, &mut stats);
                let mut px: Vec<(usize, DVec3)> = Vec::new();
                for ((p, _, gp), v) in points.iter().zip(values) {
                    match px.last_mut() {
                        Some((q, acc)) if q == p => *acc += v * f64::from(gp.weight),
                        _ => px.push((*p, v * f64::from(gp.weight))),
                    }
                }
                frame.progress.inc(((x1 - x0) * (y1 - y0)) as u64);
                (px, stats, cut_sum)
            })
            .collect();
        let mut stats = SolverStats::default();
        let mut cut_sum = 0u64;
        for (&(x0, y0, x1, y1), (px, s, cs)) in block_list.iter().zip(results) {
            for y in y0..y1 {
                for x in x0..x1 {
                    let p = y * w + x;
                    film.pixels[p] = g.emitted[p];
                }
            }
            for (p, v) in px {
                film.pixels[p] = (v + g.emitted[p].as_dvec3()).as_vec3();
            }
            stats.merge(&s);
            cut_sum += cs;
        }
        let x = &mut stats.extra;
        let npts = g.points.len().max(1) as f64;
        x.insert("avg_cut_size".into(), (cut_sum as f64 / npts).into());
        x.insert("cut_size".into(), self.settings.cut_size.into());
        x.insert("tree_build_s".into(), tree_build_s.into());
        stats
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finite_orders_nan_and_infinity_first() {
        assert_eq!(finite(f32::INFINITY), f32::MAX);
        assert_eq!(finite(f32::NAN), f32::MAX);
        assert_eq!(finite(2.0), 2.0);
    }
}
