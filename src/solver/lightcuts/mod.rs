//! Lightcuts (Walter, Fernandez, Arbree, Bala, Donikian, Greenberg, "Lightcuts: A Scalable
//! Approach to Illumination", SIGGRAPH 2005).
//!
//! Per gather point, a *cut* through the three light trees ([`crate::light::tree`]) is
//! refined from the roots: the node with the largest error bound (max-heap, bounds from
//! [`bounds`]) is replaced by its children until every node's bound is below
//! `error × ‖estimate‖` (the paper's 2% Weber-law threshold; `‖·‖` is the sum of the RGB
//! channels, the norm `manylight diff` measures in) or the cut
//! reaches `max_cut` nodes. A node's estimate is its representative light's contribution,
//! with visibility, scaled to the cluster's summed intensity; a leaf is exact. One child
//! shares its parent's representative and reuses its visibility, so each refinement costs
//! one shadow ray.
//!
//! Batched visibility: the gather points of a block refine in lockstep; each step collects
//! every point's new shadow ray into one batch for [`crate::visibility::Visibility::occluded_batch`].

pub mod method;
pub mod reconstruct;

pub use method::METHOD;

use super::cut::heap::CutHeap;
use super::cut::{bounds, frame_trees, magnitude, Target, Trees};
use super::{blocks, Frame, Solver, SolverStats};
use crate::film::Film;
use crate::light::shading::ShadeCtx;
use crate::light::tree::LightTrees;
use crate::math::Rgb;

use crate::visibility::Ray;
use glam::DVec3;
use rayon::prelude::*;

/// Lightcuts settings. The paper's are `error` 0.02 and `max_cut` 1000; the defaults are
/// tighter so that an image errs at most about 1% on average against the exact sum.
#[derive(Clone, Copy, Debug, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LightcutsSettings {
    /// Relative error threshold (paper: 2%, from Weber's law). The default, 0.4%, keeps
    /// the mean error against the exact sum at about 0.4–0.7% and the 99th percentile
    /// under 3% on the Cornell box, the breakfast room and Sponza at 10⁵ VPLs, where the
    /// paper's 2% gives 1.3–1.8% and 5–8% (a cut's error is the sum of its nodes' errors,
    /// each of which the threshold bounds alone).
    pub error: f32,
    /// Maximum cut size (paper: 1000); 0 = a tenth of the lights, at least 1000
    /// ([`LightcutsSettings::cut_limit`]).
    pub max_cut: u32,
    /// Block edge in pixels; a block's gather points refine in lockstep.
    pub block: usize,
    /// Reconstruction cuts (the paper's section on them; [`reconstruct`]): full cuts at sparse image
    /// samples only, cheap cuts elsewhere. `None` = a full cut at every gather point.
    pub reconstruct: Option<reconstruct::ReconstructSettings>,
    /// Light sets of at most this many VPLs are summed exactly (brute force): a cut node
    /// costs about three times a light of the exact sum (bounds, heap), so where the cuts
    /// would be a large share of a small set the exact sum is faster. Measured on the
    /// Cornell box at 96², one core each: 300 VPLs, Lightcuts 0.154 s against brute force
    /// 0.109 s (cuts of 104 nodes); 1,000 VPLs, 0.219 s against 0.324 s. 0 = never.
    pub exact_below: u32,
}

impl Default for LightcutsSettings {
    fn default() -> Self {
        LightcutsSettings {
            error: DEFAULT_ERROR,
            max_cut: 0,
            block: 4,
            reconstruct: None,
            exact_below: 512,
        }
    }
}

/// The default relative error threshold ([`LightcutsSettings::error`]).
pub const DEFAULT_ERROR: f32 = 0.004;

/// The paper's cut limit, the least [`LightcutsSettings::cut_limit`] gives.
pub const PAPER_MAX_CUT: u32 = 1000;

impl LightcutsSettings {
    /// The cut limit over `lights` lights: `max_cut`, or when it is 0 a tenth of the
    /// lights and at least the paper's 1000. A fixed 1000 stops a third of the gather
    /// points of Sponza or the breakfast room at 10⁵ VPLs and a 0.5% threshold; cuts
    /// grow slower than the light count, and a cut of a tenth of the lights still costs
    /// less than a third of the exact sum (a node costs about three lights of it).
    pub fn cut_limit(&self, lights: usize) -> u32 {
        if self.max_cut > 0 {
            self.max_cut
        } else {
            (lights / 10).clamp(PAPER_MAX_CUT as usize, u32::MAX as usize) as u32
        }
    }
}

/// The Lightcuts solver.
#[derive(Clone, Debug, Default)]
pub struct Lightcuts {
    pub settings: LightcutsSettings,
}

/// A cut node waiting in a gather point's heap.
#[derive(Clone, Copy, Debug)]
struct Entry {
    bound: f32,
    node: u32,
    tree: u8,
    visible: bool,
    estimate: Rgb,
}

/// Per-gather-point refinement state: the cut's nodes in a max-heap on their bounds
/// ([`CutHeap`]), the nodes parked beside it, and the running estimate.
///
/// **Parking.** A child's bound is at most its parent's scaled by the largest ratio of
/// their intensities over the colour channels: the parent's bound covers every light in
/// the parent's cluster per unit of intensity, and the child's lights are some of them.
/// A child whose inherited bound is already at or below the step's limit would not be
/// refined now, so it is parked with that bound, without computing its own, and stays out
/// of the heap. When the heap's top falls to the limit, the parked nodes above the (since
/// lowered) limit get their own bounds, and those still above it enter the heap. The
/// final cut obeys the same stopping rule; the order differs from a pure max-heap's only
/// in that heap nodes above the limit are refined before parked ones the limit has since
/// fallen below (which matters only to a cut that then hits `max_cut`).
struct Cut {
    heap: CutHeap<Entry>,
    /// `(bound, slot)` of the parked nodes (their entries are in `heap`'s slots).
    parked: Vec<(f32, u32)>,
    /// The largest bound in `parked` (0 when empty).
    parked_max: f32,
    /// Nodes moved from `parked` into the heap (a count for the tests).
    unparked: u32,
    total: DVec3,
    size: u32,
}

impl Cut {
    #[inline]
    fn peek(&self) -> Option<Entry> {
        self.heap.peek()
    }

    #[inline]
    fn pop(&mut self) {
        self.heap.pop();
    }

    fn clear(&mut self) {
        self.heap.clear();
        self.parked.clear();
        self.parked_max = 0.0;
        self.unparked = 0;
        self.total = DVec3::ZERO;
        self.size = 0;
    }

    /// Parks `e` (bound `e.bound`, inherited) beside the heap; returns its slot.
    #[inline]
    fn park(&mut self, e: Entry) -> u32 {
        let slot = self.heap.park(e);
        self.parked.push((e.bound, slot));
        if e.bound > self.parked_max {
            self.parked_max = e.bound;
        }
        slot
    }

    /// Gives the parked nodes whose bound exceeds `limit` their own bound (the smaller
    /// of it and the inherited one: both are bounds); those still above `limit` enter
    /// the heap. Returns whether any did.
    fn unpark_above(&mut self, limit: f32, trees: &Trees<'_>, ctx: &bounds::BoundCtx) -> bool {
        let mut moved = 0;
        let mut max = 0.0f32;
        let heap = &mut self.heap;
        self.parked.retain_mut(|(bound, slot)| {
            if *bound > limit {
                let e = heap.entry_mut(*slot);
                let tree = trees.trees[e.tree as usize];
                let own = trees.node_bound(ctx, e.tree, &tree.nodes[e.node as usize]);
                *bound = own.min(*bound);
                e.bound = *bound;
                if *bound > limit {
                    heap.unpark(*slot, *bound);
                    moved += 1;
                    return false;
                }
            }
            max = max.max(*bound);
            true
        });
        self.parked_max = max;
        self.unparked += moved;
        moved > 0
    }

    /// The cut's nodes with a positive bound: those in the heap and the parked ones.
    fn nodes(&self) -> impl Iterator<Item = &Entry> + '_ {
        let parked = self.parked.iter().map(|&(_, slot)| self.heap.entry(slot));
        self.heap.iter().chain(parked)
    }

    /// Sum of the bounds of the cut's nodes (its error bound).
    fn bound_sum(&self) -> f32 {
        self.nodes().map(|e| e.bound).sum()
    }
}

/// A node waiting for its shadow ray in the current step (the `i`-th pending node's ray
/// is the batch's `i`-th). Nodes whose visibility is known when they are queued (inherited
/// from the parent, or a black estimate) are filed at once and never wait.
#[derive(Clone, Copy)]
struct Pending {
    cut: u32,
    /// Its slot in the cut's heap, or `u32::MAX` when it does not enter the heap
    /// (bound 0: a leaf or a black node). Nodes enter the heap when they are queued, as
    /// visible; `resolve` blacks out the occluded ones.
    slot: u32,
    node: u32,
    tree: u8,
    /// The unshadowed estimate, added to the cut's total if the ray is unoccluded.
    estimate: Rgb,
}

/// Per-worker scratch, reused across blocks.
struct Scratch {
    cuts: Vec<Cut>,
    ctxs: Vec<(ShadeCtx, bounds::BoundCtx)>,
    /// The cuts still refining, in order.
    live: Vec<u32>,
    b: Batch,
}

/// A step's shadow rays and the nodes waiting for them.
struct Batch {
    pending: Vec<Pending>,
    rays: Vec<Ray>,
    occluded: Vec<bool>,
    /// Whether [`Lightcuts::resolve`] keeps the cut nodes that never enter a heap (bound
    /// 0: leaves, black nodes) in `finished`, so the whole final cut can be read back
    /// (reconstruction samples only; off for ordinary cuts).
    record: bool,
    /// `(cut, tree, node, visible)` of the recorded nodes.
    finished: Vec<(u32, u8, u32, bool)>,
}

impl Scratch {
    fn new() -> Scratch {
        Scratch {
            cuts: Vec::new(),
            ctxs: Vec::new(),
            live: Vec::new(),
            b: Batch {
                pending: Vec::new(),
                rays: Vec::new(),
                occluded: Vec::new(),
                record: false,
                finished: Vec::new(),
            },
        }
    }
}

/// Per colour channel, a child's intensity over its parent's (0 where the parent's is not
/// positive, the child's being 0 there too), with one SIMD division. It serves twice:
///
/// - The child that shares its parent's representative gets the parent's (shadowed)
///   estimate times these ratios: the representative's BRDF, geometric term, clamp and
///   transmittance do not depend on the intensity, so this equals evaluating the child,
///   without touching the light again.
/// - The largest ratio times the parent's bound bounds the child (see [`Cut`]).
#[inline]
fn intensity_ratios(child: Rgb, parent: glam::Vec3A) -> glam::Vec3A {
    let r = glam::Vec3A::from(child) / parent;
    glam::Vec3A::select(parent.cmpgt(glam::Vec3A::ZERO), r, glam::Vec3A::ZERO)
}

/// How a queued node learns its visibility.
#[derive(Clone, Copy)]
enum Shadow {
    /// From its parent, whose representative it shares.
    Inherit(bool),
    /// From a shadow ray towards its representative.
    Trace(Target),
}

/// Where a queued node with a positive bound goes.
enum Dest<'r> {
    /// Among the cut's parked nodes (its bound is inherited and at most the limit).
    Park,
    /// Into the heap, taking the slot of the heap's top when the flag is set (a
    /// refinement's first child to enter it), which clears the flag.
    Heap(&'r mut bool),
}

impl Lightcuts {
    /// Files `entry` (estimate unshadowed) into cut `c` (`cut`, with shading context
    /// `ctx`): when its bound is positive, where `dest` says; and into the cut's total
    /// once its visibility is known — now when it is inherited or the estimate is black,
    /// after the step's batch (`batch`) otherwise.
    #[inline(always)]
    fn queue(
        batch: &mut Batch,
        c: u32,
        cut: &mut Cut,
        ctx: &ShadeCtx,
        mut entry: Entry,
        shadow: Shadow,
        dest: Dest<'_>,
    ) {
        let ray = if entry.estimate.max_element() <= 0.0 {
            entry.visible = false;
            None
        } else {
            match shadow {
                Shadow::Inherit(v) => {
                    entry.visible = v;
                    None
                }
                Shadow::Trace(target) => {
                    entry.visible = true;
                    target.ray(ctx)
                }
            }
        };
        if !entry.visible {
            entry.estimate = Rgb::ZERO;
        }
        // (A NaN bound stays out of the heap, as a zero one does.)
        let slot = if entry.bound > 0.0 {
            match dest {
                Dest::Park => cut.park(entry),
                Dest::Heap(replace) => {
                    if std::mem::take(replace) {
                        cut.heap.replace_top(entry.bound, entry).unwrap_or(u32::MAX)
                    } else {
                        cut.heap.push(entry.bound, entry)
                    }
                }
            }
        } else {
            u32::MAX
        };
        match ray {
            Some(r) => {
                batch.rays.push(r);
                batch.pending.push(Pending {
                    cut: c,
                    slot,
                    node: entry.node,
                    tree: entry.tree,
                    estimate: entry.estimate,
                });
            }
            None => {
                cut.total += entry.estimate.as_dvec3();
                if slot == u32::MAX && batch.record {
                    batch
                        .finished
                        .push((c, entry.tree, entry.node, entry.visible));
                }
            }
        }
    }

    /// Traces the step's batch and files the waiting nodes' visibility into their cuts.
    fn resolve(sc: &mut Scratch, frame: &Frame<'_>, stats: &mut SolverStats) {
        let Scratch { cuts, b, .. } = sc;
        let n = b.rays.len();
        if n == 0 {
            return;
        }
        if b.occluded.len() < n {
            b.occluded.resize(n, false);
        }
        frame.vis.occluded_batch(&b.rays, &mut b.occluded[..n]);
        stats.shadow_rays += n as u64;
        for (p, &occluded) in b.pending.iter().zip(&b.occluded[..n]) {
            let cut = &mut cuts[p.cut as usize];
            if occluded {
                if p.slot != u32::MAX {
                    let e = cut.heap.entry_mut(p.slot);
                    e.visible = false;
                    e.estimate = Rgb::ZERO;
                }
            } else {
                cut.total += p.estimate.as_dvec3();
            }
            if p.slot == u32::MAX && b.record {
                b.finished.push((p.cut, p.tree, p.node, !occluded));
            }
        }
        b.pending.clear();
        b.rays.clear();
    }

    /// Renders one block's gather points; returns their radiance (weighted) and cut sizes.
    fn block(
        &self,
        frame: &Frame<'_>,
        trees: &Trees<'_>,
        points: &[(usize, crate::gather::GatherPoint)],
        sc: &mut Scratch,
        stats: &mut SolverStats,
    ) {
        let eps = frame.scene.ray_epsilon();
        let threshold = self.settings.error;
        let max_cut = self.settings.cut_limit(frame.lights.len()).max(1);
        sc.ctxs.clear();
        for (_, gp) in points {
            sc.ctxs.push((
                ShadeCtx::new(*gp, eps, frame.scene.vpl.clamp)
                    .with_medium(frame.scene.medium.as_ref()),
                bounds::BoundCtx::new(gp).with_medium(frame.scene.medium.as_ref()),
            ));
        }
        while sc.cuts.len() < points.len() {
            sc.cuts.push(Cut {
                heap: CutHeap::new(),
                parked: Vec::new(),
                parked_max: 0.0,
                unparked: 0,
                total: DVec3::ZERO,
                size: 0,
            });
        }
        for cut in sc.cuts.iter_mut().take(points.len()) {
            cut.clear();
        }
        // Step 0: the roots.
        {
            let Scratch { cuts, ctxs, b, .. } = &mut *sc;
            for (c, (cut, ctx)) in cuts.iter_mut().zip(ctxs.iter()).enumerate() {
                for (t, tree) in trees.trees.iter().enumerate() {
                    if let Some(root) = tree.root {
                        let node = &tree.nodes[root as usize];
                        let (est, bound, target) = trees.eval(ctx, t as u8, node);
                        let e = Entry {
                            bound,
                            node: root,
                            tree: t as u8,
                            visible: false,
                            estimate: est,
                        };
                        cut.size += 1;
                        let shadow = Shadow::Trace(target);
                        let dest = Dest::Heap(&mut false);
                        Self::queue(b, c as u32, cut, &ctx.0, e, shadow, dest);
                    }
                }
            }
        }
        Self::resolve(sc, frame, stats);
        sc.live.clear();
        sc.live.extend(0..points.len() as u32);
        // Lockstep refinement: each live cut refines its top node, then the step's rays
        // are traced in one batch.
        while !sc.live.is_empty() {
            let Scratch {
                cuts,
                ctxs,
                live,
                b,
                ..
            } = &mut *sc;
            live.retain(|&c| {
                let cut = &mut cuts[c as usize];
                let ctxs = &ctxs[c as usize];
                let limit = threshold * magnitude(cut.total.as_vec3()).max(0.0);
                if cut.size >= max_cut {
                    return false;
                }
                // The top, if above the limit (a NaN bound is refined); else the parked
                // nodes the limit has dropped below, if any.
                let top = loop {
                    if let Some(t) = cut.peek() {
                        if t.bound > limit || t.bound.is_nan() {
                            break t;
                        }
                    }
                    if !(cut.parked_max > limit && cut.unpark_above(limit, trees, &ctxs.1)) {
                        return false;
                    }
                };
                cut.total -= top.estimate.as_dvec3();
                cut.size += 1;
                let tree = trees.trees[top.tree as usize];
                let parent = &tree.nodes[top.node as usize];
                // The first child that enters the heap takes the parent's place in it
                // (one sift instead of a pop and a push).
                let mut replace = true;
                let parent_i = glam::Vec3A::from(parent.intensity);
                for child in [parent.left, parent.right] {
                    let node = &tree.nodes[child as usize];
                    let ratios = intensity_ratios(node.intensity, parent_i);
                    let (estimate, shadow) = if node.rep == parent.rep {
                        let est = glam::Vec3A::from(top.estimate) * ratios;
                        (est.into(), Shadow::Inherit(top.visible))
                    } else {
                        let (est, target) = trees.shade(&ctxs.0, top.tree, node);
                        (est, Shadow::Trace(target))
                    };
                    let inherited = top.bound * ratios.max_element();
                    let park = !node.is_leaf() && inherited <= limit;
                    let bound = if park {
                        inherited
                    } else {
                        trees.bound(ctxs, top.tree, node)
                    };
                    let e = Entry {
                        bound,
                        node: child,
                        tree: top.tree,
                        visible: false,
                        estimate,
                    };
                    let dest = if park {
                        Dest::Park
                    } else {
                        Dest::Heap(&mut replace)
                    };
                    Self::queue(b, c, cut, &ctxs.0, e, shadow, dest);
                }
                if replace {
                    cut.pop();
                }
                true
            });
            Self::resolve(sc, frame, stats);
        }
        stats.light_evals += sc
            .cuts
            .iter()
            .take(points.len())
            .map(|c| u64::from(c.size))
            .sum::<u64>();
    }
}

impl Solver for Lightcuts {
    fn name(&self) -> &'static str {
        "lightcuts"
    }

    fn render(&self, frame: &Frame<'_>, film: &mut Film) -> SolverStats {
        let n = frame.lights.len();
        if n <= self.settings.exact_below as usize {
            return self.exact(frame, film);
        }
        let (built, tree_build_s) = frame_trees(frame);
        let built = &*built;
        let trees = Trees::new(built, frame);
        if let Some(rs) = self.settings.reconstruct {
            let mut stats = reconstruct::render(self, &rs, frame, &trees, film);
            self.tree_stats(&mut stats, built, n, tree_build_s);
            return stats;
        }
        let g = frame.gather;
        let (w, h) = (g.width, g.height);
        // Only the blocks that meet the wanted region (all of them without `--part`).
        let block_list: Vec<_> = blocks(w, h, self.settings.block)
            .into_iter()
            .filter(|&(x0, y0, x1, y1)| frame.wants(x0, y0, x1, y1))
            .collect();
        let max_cut = self.settings.cut_limit(frame.lights.len()).max(1);
        type BlockOut = (usize, Vec<(glam::Vec3, f32, f32)>, SolverStats, u64, u64);
        let results: Vec<BlockOut> = block_list
            .par_iter()
            .enumerate()
            .map_init(Scratch::new, |sc, (ti, &(x0, y0, x1, y1))| {
                let mut points = Vec::new();
                for y in y0..y1 {
                    for x in x0..x1 {
                        let p = y * w + x;
                        for gp in g.pixel_points(p) {
                            points.push((p, *gp));
                        }
                    }
                }
                let mut stats = SolverStats::default();
                self.block(frame, &trees, &points, sc, &mut stats);
                // Per pixel: radiance, cut size, error bound (sums over its points).
                let tw = x1 - x0;
                let mut px = vec![(glam::Vec3::ZERO, 0.0f32, 0.0f32); tw * (y1 - y0)];
                let mut acc = vec![DVec3::ZERO; px.len()];
                let (mut capped, mut cut_sum) = (0u64, 0u64);
                for (k, &(p, gp)) in points.iter().enumerate() {
                    let cut = &sc.cuts[k];
                    let local = (p / w - y0) * tw + (p % w - x0);
                    acc[local] += cut.total.max(DVec3::ZERO) * f64::from(gp.weight);
                    px[local].1 += cut.size as f32 * gp.weight;
                    px[local].2 += cut.bound_sum() * gp.weight;
                    cut_sum += u64::from(cut.size);
                    capped += u64::from(cut.size >= max_cut);
                }
                for (local, v) in px.iter_mut().enumerate() {
                    let p = (y0 + local / tw) * w + x0 + local % tw;
                    v.0 = (acc[local] + g.emitted[p].as_dvec3()).as_vec3();
                }
                frame.progress.inc(px.len() as u64);
                (ti, px, stats, cut_sum, capped)
            })
            .collect();
        let mut stats = SolverStats::default();
        let mut cut_img = vec![0.0f32; w * h];
        let mut bound_img = vec![0.0f32; w * h];
        let (mut cut_sum, mut capped) = (0u64, 0u64);
        for (ti, px, s, cs, cp) in results {
            let (x0, y0, x1, _) = block_list[ti];
            let tw = x1 - x0;
            for (k, (c, size, bound)) in px.into_iter().enumerate() {
                let p = (y0 + k / tw) * w + x0 + k % tw;
                film.pixels[p] = c;
                cut_img[p] = size;
                bound_img[p] = bound;
            }
            stats.merge(&s);
            cut_sum += cs;
            capped += cp;
        }
        let npts = g.points.len().max(1) as f64;
        let x = &mut stats.extra;
        x.insert("avg_cut_size".into(), (cut_sum as f64 / npts).into());
        x.insert("max_cut_size_hit".into(), (capped as f64 / npts).into());
        self.tree_stats(&mut stats, built, n, tree_build_s);
        stats.images.push(("cut_size", cut_img));
        stats.images.push(("error_bound", bound_img));
        stats
    }
}

impl Lightcuts {
    /// The exact sum, for small light sets ([`LightcutsSettings::exact_below`]): every
    /// light is its own cut node, with error bound 0.
    fn exact(&self, frame: &Frame<'_>, film: &mut Film) -> SolverStats {
        let mut stats = super::brute::BruteForce::default().render(frame, film);
        let (n, pixels) = (frame.lights.len(), frame.gather.pixels());
        let x = &mut stats.extra;
        x.insert("exact_fallback".into(), true.into());
        x.insert("exact_below".into(), self.settings.exact_below.into());
        x.insert("avg_cut_size".into(), (n as f64).into());
        x.insert("max_cut_size_hit".into(), 0.0.into());
        stats.images.push(("cut_size", vec![n as f32; pixels]));
        stats.images.push(("error_bound", vec![0.0; pixels]));
        stats
    }

    /// The stats both cut kinds report: threshold, cut limit, tree size and build time.
    fn tree_stats(
        &self,
        stats: &mut SolverStats,
        built: &LightTrees,
        lights: usize,
        tree_build_s: f64,
    ) {
        let x = &mut stats.extra;
        x.insert("tree_build_s".into(), tree_build_s.into());
        x.insert("error".into(), f64::from(self.settings.error).into());
        x.insert("max_cut".into(), self.settings.cut_limit(lights).into());
        x.insert(
            "tree_nodes".into(),
            (built.omni.nodes.len() + built.oriented.nodes.len() + built.directional.nodes.len())
                .into(),
        );
    }
}

#[cfg(test)]
pub(crate) mod tests;
