//! Multidimensional Lightcuts (Walter, Arbree, Bala, Greenberg, "Multidimensional
//! Lightcuts", SIGGRAPH 2006).
//!
//! A pixel's value is the sum over all pairs of its gather points (pixel jitter, lens
//! samples, …, each with its weight) and the lights. Per pixel a gather tree
//! ([`gather_tree`]) clusters the gather points; the *product graph* of the gather tree
//! and each light tree ([`crate::light::tree`]) has a node per (gather cluster, light
//! cluster) pair. A *cut* of pairs partitions all gather × light pairs; it starts at the
//! (gather root, light root) pairs and is refined with a max-heap on the pairs' error
//! bounds ([`bounds`]) until every pair's bound is at most `error × ‖pixel estimate‖`
//! (the 2% Weber-law threshold of Lightcuts; `‖·‖` the RGB channel sum) or the cut holds
//! `max_cut` pairs.
//!
//! A pair's estimate is its representative gather point shaded by its representative
//! light at the light cluster's summed intensity, times the gather cluster's summed
//! weight, with one shadow ray; a pair of two leaves is exact. Deviation: the gather
//! representative is drawn ∝ weight per (gather cluster, light representative) — a
//! descent of the gather tree keyed by the light (`Mdlc::pair_rep`) — instead of once
//! per gather cluster as the tree's `rep` (kept as [`MdlcSettings::pair_representatives`]
//! `= false`). With one point per cluster, every pair of that cluster with any light
//! shared that point's visibility and shading, so their errors added up instead of
//! averaging out (16 spp with depth of field, Cornell box: mean relative error 3.2% →
//! 2.0% at the same shadow rays). Refining a pair splits
//! either its gather or its light cluster. Heuristic (the "both alternatives" variant):
//! the split whose two children have the smaller summed bound; on a tie (e.g. both
//! infinite) the cluster with the larger box diagonal (the paper's rule; for directional
//! lights the larger cone half-angle), and the other side when one is a leaf. One child
//! of either split shares its parent's representative pair and reuses its visibility, so
//! each refinement costs at most one shadow ray.
//!
//! Batched visibility: the pixels of a block refine in lockstep, one pair per pixel per
//! step, and each step's new shadow rays go to the backend as one batch. Everything a
//! pixel computes depends only on its own points and keyed random streams, so images are
//! bit-identical for any thread count or part split.

pub mod bounds;
pub mod gather_tree;
pub mod method;

pub use method::METHOD;

use super::cut::bounds::BoundCtx;
use super::cut::heap::CutHeap;
use super::cut::{frame_trees, magnitude, Trees};
use super::{blocks, Frame, Solver, SolverStats};
use crate::film::Film;
use crate::light::shading::ShadeCtx;
use crate::light::tree::{Kind, LightNode};
use crate::math::Rgb;
use crate::visibility::Ray;
use gather_tree::GatherNode;
use glam::{DVec3, Vec3};
use rayon::prelude::*;
use std::time::Instant;

/// Multidimensional Lightcuts settings; defaults follow the paper's, but for the error
/// threshold (see [`MdlcSettings::error`]).
#[derive(Clone, Copy, Debug, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MdlcSettings {
    /// Relative error threshold of a pair against the pixel estimate (paper: 2%, as
    /// Lightcuts). The default is Lightcuts' 0.4%
    /// ([`crate::solver::lightcuts::DEFAULT_ERROR`]): at 1 spp and 10⁵ VPLs the paper's
    /// 2% errs 1.3–1.8% on average and 5–8% at the 99th percentile on the Cornell box,
    /// the breakfast room and Sponza; 0.4% errs 0.5% and 2.2% on the breakfast room.
    pub error: f32,
    /// Maximum cut size (pairs) per pixel.
    pub max_cut: u32,
    /// Block edge in pixels; a block's pixels refine in lockstep.
    pub block: usize,
    /// Draw a pair's gather representative per (gather cluster, light representative)
    /// instead of once per gather cluster (see the module notes); `false` is the plain
    /// scheme, kept to measure the difference.
    pub pair_representatives: bool,
}

impl Default for MdlcSettings {
    fn default() -> Self {
        MdlcSettings {
            error: crate::solver::lightcuts::DEFAULT_ERROR,
            max_cut: 4000,
            block: 16,
            pair_representatives: true,
        }
    }
}

/// The Multidimensional Lightcuts solver.
#[derive(Clone, Debug, Default)]
pub struct Mdlc {
    pub settings: MdlcSettings,
}

/// Bytes of the per-worker scratch over a render of `points` gather points: each worker
/// holds one block's gather trees (two nodes per point), shading contexts and cuts (up to
/// `max_cut` pairs per pixel). Assumes at most 256 points per pixel within a block (more
/// points per pixel scale the first part).
pub fn scratch_bytes(points: u64, settings: &MdlcSettings) -> u64 {
    use std::mem::size_of;
    let workers = rayon::current_num_threads() as u64;
    let block_px = (settings.block.max(1) as u64).pow(2);
    let held = points.min(workers.saturating_mul(block_px).saturating_mul(256));
    let per_point = (2 * size_of::<GatherNode>() + size_of::<(ShadeCtx, BoundCtx)>()) as u64;
    let per_pair = (size_of::<Entry>() + size_of::<u64>() + size_of::<u32>()) as u64;
    let cuts = workers
        .saturating_mul(block_px)
        .saturating_mul(u64::from(settings.max_cut))
        .saturating_mul(per_pair);
    held.saturating_mul(per_point).saturating_add(cuts)
}

/// A pair of the cut.
#[derive(Clone, Copy, Debug)]
struct Entry {
    bound: f32,
    /// Gather node (index into the block's gather nodes).
    g: u32,
    /// Light node in tree `tree`.
    l: u32,
    tree: u8,
    visible: bool,
    /// The pair's representative gather point (index into the block's points).
    grep: u32,
    estimate: Rgb,
}

/// One pixel's gather tree within the block's arrays.
#[derive(Clone, Copy)]
struct PixelTree {
    root: Option<u32>,
    points: u32,
    pixel: u64,
    /// Index of the pixel's first gather node.
    first: u32,
}

/// One pixel's cut: its pairs in a max-heap on their bounds ([`CutHeap`]) and the
/// running estimate.
struct Cut {
    heap: CutHeap<Entry>,
    total: DVec3,
    size: u32,
    evals: u32,
    done: bool,
}

impl Cut {
    fn new() -> Cut {
        Cut {
            heap: CutHeap::new(),
            total: DVec3::ZERO,
            size: 0,
            evals: 0,
            done: false,
        }
    }

    fn clear(&mut self) {
        self.heap.clear();
        self.total = DVec3::ZERO;
        self.size = 0;
        self.evals = 0;
        self.done = false;
    }

    #[inline]
    fn push(&mut self, e: Entry) {
        self.heap.push(e.bound, e);
    }

    #[inline]
    fn peek(&self) -> Option<Entry> {
        self.heap.peek()
    }

    #[inline]
    fn pop(&mut self) {
        self.heap.pop();
    }

    fn bound_sum(&self) -> f32 {
        self.heap.iter().map(|e| e.bound).sum()
    }
}

/// A pair waiting for its shadow ray in the current step.
#[derive(Clone, Copy)]
struct Pending {
    cut: u32,
    entry: Entry,
    /// Index into the batch, or `u32::MAX` when the visibility is known.
    ray: u32,
}

/// Per-worker scratch, reused across blocks.
#[derive(Default)]
struct Scratch {
    ctxs: Vec<(ShadeCtx, BoundCtx)>,
    nodes: Vec<GatherNode>,
    /// Per pixel of the block (row-major in the block).
    roots: Vec<PixelTree>,
    idx: Vec<u32>,
    cuts: Vec<Cut>,
    pending: Vec<Pending>,
    rays: Vec<Ray>,
    occluded: Vec<bool>,
    seed: u64,
}

/// Error bound (channel sum) of the pair `(g, l)` of tree `tree`: 0 for two leaves,
/// the Lightcuts bound times the weight for a single gather point, else the
/// cluster–cluster bound.
#[inline]
fn pair_bound(
    trees: &Trees<'_>,
    sc_nodes: &[GatherNode],
    ctxs: &[(ShadeCtx, BoundCtx)],
    g: u32,
    tree: u8,
    l: u32,
) -> f32 {
    let gn = &sc_nodes[g as usize];
    let t = trees.trees[tree as usize];
    let ln = &t.nodes[l as usize];
    if ln.is_leaf() && gn.is_leaf() {
        return 0.0;
    }
    let b = if gn.is_leaf() {
        gn.weight * trees.node_bound(&ctxs[gn.rep as usize].1, tree, ln)
    } else {
        magnitude(match t.kind {
            Kind::Omni => bounds::point_pair_bound(gn, ln, false, trees.clamp),
            Kind::Oriented => bounds::point_pair_bound(gn, ln, true, trees.clamp),
            Kind::Directional => bounds::directional_pair_bound(gn, ln),
        })
    };
    if b.is_nan() {
        f32::INFINITY
    } else {
        b
    }
}

/// A "size" of a cluster for the refinement tie-break: the box diagonal for point
/// lights and gather clusters, the cone half-angle for directional trees.
#[inline]
fn gather_larger(trees: &Trees<'_>, gn: &GatherNode, tree: u8, ln: &LightNode) -> bool {
    match trees.trees[tree as usize].kind {
        Kind::Directional => gn.cone_angle > ln.cone_angle,
        _ => gn.diagonal() > (ln.max - ln.min).length(),
    }
}

impl Mdlc {
    /// Evaluates pair `(g, l)` and queues it for cut `c` (shadow ray unless the estimate
    /// is zero or the visibility is inherited).
    #[allow(clippy::too_many_arguments)]
    #[inline]
    fn queue(
        &self,
        sc: &mut Scratch,
        trees: &Trees<'_>,
        c: u32,
        g: u32,
        tree: u8,
        l: u32,
        bound: f32,
        parent: Option<&Entry>,
    ) {
        let gn = sc.nodes[g as usize];
        let ln = &trees.trees[tree as usize].nodes[l as usize];
        let grep = if self.settings.pair_representatives {
            self.pair_rep(sc, c, g, tree, ln.rep)
        } else {
            gn.rep
        };
        // Same representative pair as the parent: same shadow ray.
        let inherit = parent.and_then(|p| {
            let pl = trees.trees[p.tree as usize].nodes[p.l as usize].rep;
            (p.grep == grep && pl == ln.rep).then_some(p.visible)
        });
        let ctx = &sc.ctxs[grep as usize].0;
        // Unshadowed: representative point × representative light at the light
        // cluster's intensity, times the gather cluster's weight.
        let (shaded, target) = trees.shade(ctx, tree, ln);
        let estimate = shaded * gn.weight;
        let mut entry = Entry {
            bound,
            g,
            l,
            tree,
            visible: false,
            grep,
            estimate,
        };
        let mut ray = u32::MAX;
        // Zero (or NaN) estimates need no ray.
        let positive = estimate.max_element() > 0.0;
        if !positive {
            entry.estimate = Rgb::ZERO;
        } else if let Some(v) = inherit {
            entry.visible = v;
        } else {
            match target.ray(ctx) {
                Some(r) => {
                    ray = sc.rays.len() as u32;
                    sc.rays.push(r);
                }
                None => entry.visible = true,
            }
        }
        sc.cuts[c as usize].evals += 1;
        sc.pending.push(Pending { cut: c, entry, ray });
    }

    /// The representative gather point of cluster `g` for the light `light` of tree
    /// `tree`: a descent from `g` that takes each child with probability ∝ its weight,
    /// from the stream `(seed, MDLC_PAIR, pixel, node, tree, light)`. The choice at a node
    /// does not depend on where the descent started, so one child of a gather split
    /// shares its parent's representative; it depends on the light only through its
    /// representative, so one child of a light split does too.
    fn pair_rep(&self, sc: &Scratch, c: u32, g: u32, tree: u8, light: u32) -> u32 {
        let px = sc.roots[c as usize];
        let stream = crate::math::key(
            crate::math::key(sc.seed, crate::math::domain::MDLC_PAIR, px.pixel),
            u64::from(tree),
            u64::from(light),
        );
        let mut n = g;
        loop {
            let nd = &sc.nodes[n as usize];
            if nd.is_leaf() {
                return nd.rep;
            }
            let (wl, wr) = (
                f64::from(sc.nodes[nd.left as usize].weight),
                f64::from(sc.nodes[nd.right as usize].weight),
            );
            let u = (crate::math::key(
                stream,
                crate::math::domain::MDLC_PAIR,
                u64::from(n - px.first),
            ) >> 11) as f64
                * (1.0 / (1u64 << 53) as f64);
            let total = wl + wr;
            let left = if total > 0.0 { u * total < wl } else { u < 0.5 };
            n = if left { nd.left } else { nd.right };
        }
    }

    /// Traces the step's batch and files the pending pairs into their cuts.
    fn resolve(sc: &mut Scratch, frame: &Frame<'_>, stats: &mut SolverStats) {
        let n = sc.rays.len();
        if n > 0 {
            if sc.occluded.len() < n {
                sc.occluded.resize(n, false);
            }
            frame.vis.occluded_batch(&sc.rays, &mut sc.occluded[..n]);
            stats.shadow_rays += n as u64;
        }
        for p in sc.pending.drain(..) {
            let mut e = p.entry;
            if p.ray != u32::MAX {
                e.visible = !sc.occluded[p.ray as usize];
            }
            if !e.visible {
                e.estimate = Rgb::ZERO;
            }
            let cut = &mut sc.cuts[p.cut as usize];
            cut.total += e.estimate.as_dvec3();
            if e.bound > 0.0 {
                cut.push(e);
            }
        }
        sc.rays.clear();
    }

    /// Refines the cuts of the block's pixels (`sc.roots`) in lockstep.
    fn refine(
        &self,
        frame: &Frame<'_>,
        trees: &Trees<'_>,
        sc: &mut Scratch,
        stats: &mut SolverStats,
    ) {
        let npx = sc.roots.len();
        let threshold = self.settings.error;
        let max_cut = self.settings.max_cut.max(1);
        while sc.cuts.len() < npx {
            sc.cuts.push(Cut::new());
        }
        for cut in sc.cuts.iter_mut().take(npx) {
            cut.clear();
        }
        // Step 0: (gather root, light root) of every tree.
        for c in 0..npx as u32 {
            let Some(groot) = sc.roots[c as usize].root else {
                continue;
            };
            for t in 0..3u8 {
                if let Some(lroot) = trees.trees[t as usize].root {
                    let b = pair_bound(trees, &sc.nodes, &sc.ctxs, groot, t, lroot);
                    sc.cuts[c as usize].size += 1;
                    self.queue(sc, trees, c, groot, t, lroot, b, None);
                }
            }
        }
        Self::resolve(sc, frame, stats);
        loop {
            let mut active = 0;
            for c in 0..npx as u32 {
                let cut = &mut sc.cuts[c as usize];
                if cut.done {
                    continue;
                }
                let limit = threshold * magnitude(cut.total.as_vec3()).max(0.0);
                let Some(top) = cut.peek() else {
                    cut.done = true;
                    continue;
                };
                if top.bound <= limit || cut.size >= max_cut {
                    cut.done = true;
                    continue;
                }
                cut.pop();
                cut.total -= top.estimate.as_dvec3();
                cut.size += 1;
                active += 1;
                let gn = sc.nodes[top.g as usize];
                let tree = trees.trees[top.tree as usize];
                let ln = &tree.nodes[top.l as usize];
                // Which side to split (a leaf cannot be; the pair is not two leaves).
                let split_gather = if gn.is_leaf() {
                    false
                } else if ln.is_leaf() {
                    true
                } else {
                    let bg = [gn.left, gn.right]
                        .map(|g| pair_bound(trees, &sc.nodes, &sc.ctxs, g, top.tree, top.l));
                    let bl = [ln.left, ln.right]
                        .map(|l| pair_bound(trees, &sc.nodes, &sc.ctxs, top.g, top.tree, l));
                    let (sg, sl) = (bg[0] + bg[1], bl[0] + bl[1]);
                    let split_gather = if sg < sl {
                        true
                    } else if sl < sg {
                        false
                    } else {
                        gather_larger(trees, &gn, top.tree, ln)
                    };
                    // Children's bounds are already known: queue them directly.
                    if split_gather {
                        for (k, g) in [gn.left, gn.right].into_iter().enumerate() {
                            self.queue(sc, trees, c, g, top.tree, top.l, bg[k], Some(&top));
                        }
                    } else {
                        for (k, l) in [ln.left, ln.right].into_iter().enumerate() {
                            self.queue(sc, trees, c, top.g, top.tree, l, bl[k], Some(&top));
                        }
                    }
                    continue;
                };
                if split_gather {
                    for g in [gn.left, gn.right] {
                        let b = pair_bound(trees, &sc.nodes, &sc.ctxs, g, top.tree, top.l);
                        self.queue(sc, trees, c, g, top.tree, top.l, b, Some(&top));
                    }
                } else {
                    for l in [ln.left, ln.right] {
                        let b = pair_bound(trees, &sc.nodes, &sc.ctxs, top.g, top.tree, l);
                        self.queue(sc, trees, c, top.g, top.tree, l, b, Some(&top));
                    }
                }
            }
            if active == 0 {
                break;
            }
            Self::resolve(sc, frame, stats);
        }
    }
}

/// What one block returns: block index, per pixel (radiance, cut size, bound sum), stats,
/// and the block's sums (cut sizes, capped pixels, gather points, pairs, tree-build s).
struct BlockOut {
    index: usize,
    pixels: Vec<(Vec3, f32, f32)>,
    stats: SolverStats,
    cut_sum: u64,
    capped: u64,
    points: u64,
    pairs: f64,
    build_s: f64,
}

impl Solver for Mdlc {
    fn name(&self) -> &'static str {
        "mdlc"
    }

    fn render(&self, frame: &Frame<'_>, film: &mut Film) -> SolverStats {
        let (built, tree_build_s) = frame_trees(frame);
        let built = &*built;
        let trees = Trees::new(built, frame);
        let nlights = frame.lights.len() as f64;
        let g = frame.gather;
        let (w, h) = (g.width, g.height);
        let eps = frame.scene.ray_epsilon();
        let max_cut = self.settings.max_cut.max(1);
        let block_list: Vec<_> = blocks(w, h, self.settings.block.max(1))
            .into_iter()
            .filter(|&(x0, y0, x1, y1)| frame.wants(x0, y0, x1, y1))
            .collect();
        let results: Vec<BlockOut> = block_list
            .par_iter()
            .enumerate()
            .map_init(Scratch::default, |sc, (index, &(x0, y0, x1, y1))| {
                let tb = Instant::now();
                sc.ctxs.clear();
                sc.nodes.clear();
                sc.roots.clear();
                sc.seed = frame.seed;
                for y in y0..y1 {
                    for x in x0..x1 {
                        let p = y * w + x;
                        let pts = g.pixel_points(p);
                        let base = sc.ctxs.len() as u32;
                        let first = sc.nodes.len() as u32;
                        let root = gather_tree::build(
                            pts,
                            base,
                            p as u64,
                            frame.seed,
                            &mut sc.nodes,
                            &mut sc.idx,
                        );
                        sc.roots.push(PixelTree {
                            root,
                            points: pts.len() as u32,
                            pixel: p as u64,
                            first,
                        });
                        for gp in pts {
                            sc.ctxs.push((
                                ShadeCtx::new(*gp, eps, frame.scene.vpl.clamp)
                                    .with_medium(frame.scene.medium.as_ref()),
                                BoundCtx::new(gp).with_medium(frame.scene.medium.as_ref()),
                            ));
                        }
                    }
                }
                let build_s = tb.elapsed().as_secs_f64();
                let mut stats = SolverStats::default();
                self.refine(frame, &trees, sc, &mut stats);
                let tw = x1 - x0;
                let mut pixels = Vec::with_capacity(sc.roots.len());
                let (mut cut_sum, mut capped, mut points) = (0u64, 0u64, 0u64);
                for (local, px) in sc.roots.iter().enumerate() {
                    let n = px.points;
                    let cut = &sc.cuts[local];
                    let p = (y0 + local / tw) * w + x0 + local % tw;
                    let c = (cut.total.max(DVec3::ZERO) + g.emitted[p].as_dvec3()).as_vec3();
                    pixels.push((c, cut.size as f32, cut.bound_sum()));
                    cut_sum += u64::from(cut.size);
                    capped += u64::from(cut.size >= max_cut);
                    points += u64::from(n);
                    stats.light_evals += u64::from(cut.evals);
                }
                frame.progress.inc(pixels.len() as u64);
                BlockOut {
                    index,
                    pixels,
                    stats,
                    cut_sum,
                    capped,
                    points,
                    pairs: points as f64 * nlights,
                    build_s,
                }
            })
            .collect();
        let mut stats = SolverStats::default();
        let mut cut_img = vec![0.0f32; w * h];
        let mut bound_img = vec![0.0f32; w * h];
        let (mut cut_sum, mut capped, mut points, mut pairs, mut build_s) = (0, 0, 0, 0.0, 0.0);
        let mut npx = 0usize;
        for t in results {
            let (x0, y0, x1, _) = block_list[t.index];
            let tw = x1 - x0;
            npx += t.pixels.len();
            for (k, (c, size, bound)) in t.pixels.into_iter().enumerate() {
                let p = (y0 + k / tw) * w + x0 + k % tw;
                film.pixels[p] = c;
                cut_img[p] = size;
                bound_img[p] = bound;
            }
            stats.merge(&t.stats);
            cut_sum += t.cut_sum;
            capped += t.capped;
            points += t.points;
            pairs += t.pairs;
            build_s += t.build_s;
        }
        let npx_f = npx.max(1) as f64;
        let x = &mut stats.extra;
        x.insert("avg_cut_size".into(), (cut_sum as f64 / npx_f).into());
        x.insert(
            "avg_pairs_evaluated".into(),
            (stats.light_evals as f64 / npx_f).into(),
        );
        x.insert("avg_total_pairs".into(), (pairs / npx_f).into());
        x.insert(
            "cut_fraction".into(),
            (if pairs > 0.0 {
                cut_sum as f64 / pairs
            } else {
                0.0
            })
            .into(),
        );
        x.insert("avg_gather_points".into(), (points as f64 / npx_f).into());
        x.insert("max_cut_size_hit".into(), (capped as f64 / npx_f).into());
        x.insert("gather_tree_build_s".into(), build_s.into());
        x.insert("tree_build_s".into(), tree_build_s.into());
        x.insert("error".into(), f64::from(self.settings.error).into());
        x.insert("max_cut".into(), self.settings.max_cut.into());
        stats.images.push(("cut_size", cut_img));
        stats.images.push(("error_bound", bound_img));
        stats
    }
}

#[cfg(test)]
mod tests;
