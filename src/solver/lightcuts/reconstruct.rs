//! Reconstruction cuts (Walter, Fernandez, Arbree, Bala, Donikian, Greenberg, "Lightcuts:
//! A Scalable Approach to Illumination", SIGGRAPH 2005, the section on reconstruction
//! cuts): full lightcuts at a sparse set of image samples, and for every other gather point
//! a cheap cut that reuses the nearby samples' cuts and visibility.
//!
//! **Samples.** The image is split into blocks of `spacing × spacing` pixels whose corners
//! (integer pixel-corner positions of the film) each get one pinhole camera ray through the
//! lens centre and, where it hits, a full lightcut. A block is split into four while its
//! corners are not all [`compatible`] with each other or some gather point inside it is
//! not compatible with all four corners, down to `min_block` pixels; new corners get their
//! own samples. The blocks start from a fixed grid of the whole image, and a block's
//! decisions use only its own corners and gather points, so the samples are the same for
//! any part split or thread count (the region of `render --part` only skips blocks that
//! lie wholly outside it).
//!
//! **Reconstruction cut** of a gather point `x`, from the four corners of its pixel's block
//! when all are compatible with it (a gather point with fewer gets an ordinary lightcut,
//! see below): each light
//! tree is walked top-down. Per sample, a node is either *covered* by the sample's cut
//! (the node or an ancestor is in the cut: the cut node's visibility applies) or *above*
//! it (the sample refined it: the visibility of its cut nodes below is summarised as
//! all visible, all occluded or mixed). At a node:
//!
//! 1. every sample found it wholly occluded and its bound at `x` (a leaf: its exact
//!    estimate) is within `error ×` the samples' mean estimate → it contributes nothing,
//!    no shadow ray;
//! 2. some sample refined it → descend to the children (the reconstruction cut is at
//!    least as fine as every sample's cut);
//! 3. covered by every sample but its own bound at `x` is above `error ×` the samples'
//!    mean estimate (a glossy lobe or a nearer cluster at `x`) → descend, within `max_cut`;
//! 4. otherwise it is a cut node, evaluated with its representative at the cluster's
//!    intensity at `x` (as in a lightcut): when every sample saw it visible and its
//!    estimate at `x` is within the same `error ×` limit, without a shadow ray (the
//!    paper's smooth, unoccluded case, "interpolated" in the stats); when the samples
//!    disagree (a shadow boundary), one saw it black (no visibility information) or the
//!    node is brighter than the limit, with one shadow ray, as an ordinary cut node.
//!
//! The brightness conditions of rules 1 and 4 are ours (a deviation): a wrongly inferred
//! visibility costs the node's whole contribution, so only nodes whose contribution fits
//! the per-node error budget may go without a ray (a sun through blinds casts shadows
//! narrower than a block, between corners that all see it).
//!
//! Rules 1 and 4's ray-free case need all four corners compatible with `x`: visibility is
//! interpolated between samples, never extrapolated from one side of a discontinuity. A
//! point with fewer gets an ordinary lightcut, because a cut built from the compatible
//! corners' cuts is at least as fine as each of them (rule 2) and refined against their
//! estimates (rule 3), which at a point in a shadow they do not share are far brighter
//! than the point.
//!
//! [`compatible`] bounds the offsets off the *geometric* tangent planes by what the bend
//! between them explains, so that a thin parallel layer (the Cornell box's light panel,
//! 1 cm under the ceiling, seen at a grazing angle) is a depth step and not one surface.
//! The measurements behind these rules and the defaults are in
//! `docs/benchmarks/2026-12-24-reconstruct-defaults/`.
//!
//! Deviations from the paper, deliberate: the samples sit on block corners with
//! subdivision driven by geometry (normals within 30°, the same glossy lobe, no depth
//! step), not by the image; a smooth node is shaded by its own representative at `x`
//! rather than by interpolating the samples' shaded values (the representative's terms
//! are exact at `x`, only its visibility is inferred); rule 3 bounds the error at `x`
//! independently of the samples. The shadow rays of a block's reconstruction cuts form one
//! batch for [`crate::visibility::Visibility::occluded_batch`]; the samples' full cuts and
//! the fall-back full cuts refine in lockstep as in [`super::Lightcuts`].

use super::{Lightcuts, Scratch};
use crate::film::Film;
use crate::gather::{self, GatherPoint};
use crate::light::shading::ShadeCtx;
use crate::light::tree::LightNode;
use crate::solver::cut::Trees;
use crate::solver::{blocks, Frame, SolverStats};
use glam::{DVec3, Vec3};
use rayon::prelude::*;

/// Reconstruction-cut settings.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ReconstructSettings {
    /// Edge of the coarsest sample blocks in pixels (full cuts at their corners). Ours:
    /// 8, i.e. one full cut per 64 pixels on smooth surfaces.
    pub spacing: u32,
    /// Smallest block edge the subdivision at discontinuities reaches, pixels (≥ 1).
    pub min_block: u32,
    /// World-space reach of a block over its frontal footprint: points of a block of `s`
    /// pixels are compatible only within `reach · s · α · t` of each other (pixel angle
    /// `α`, camera distance `t`), so blocks on obliquely seen surfaces, whose corners lie
    /// far apart in the scene and can miss occluders between them (a light panel under a
    /// ceiling seen at a grazing angle), are split. Ours: 3, which splits the Cornell
    /// box's grazing walls, where 8 reaches past the tall box's shadow
    /// (`docs/benchmarks/2026-12-24-reconstruct-defaults/`).
    pub reach: f32,
}

impl Default for ReconstructSettings {
    fn default() -> Self {
        ReconstructSettings {
            spacing: 8,
            min_block: 1,
            reach: 3.0,
        }
    }
}

mod layout;
pub use layout::compatible;
use layout::*;

/// Per-worker scratch of the reconstruction pass.
struct ReconScratch {
    lc: Scratch,
    stack: Vec<Visit>,
    rays: Vec<crate::visibility::Ray>,
    /// `(point, unshadowed estimate)` per ray.
    pending: Vec<(u32, DVec3)>,
    occluded: Vec<bool>,
}

/// The reconstruction cut of one gather point from its compatible samples (all four of
/// its block's corners; with fewer, no visibility is inferred);
/// returns the estimate of the nodes evaluated without a shadow ray, the cut size and the
/// summed bounds; queues the shadow rays of the others in `rs`.
#[allow(clippy::too_many_arguments)]
fn recon_cut(
    trees: &Trees<'_>,
    ctxs: &(ShadeCtx, crate::solver::cut::bounds::BoundCtx),
    samples: &[&Sample],
    limit: f32,
    max_cut: u32,
    point: u32,
    rs: &mut ReconScratch,
    counts: &mut Counts,
    may_infer: bool,
) -> (DVec3, u32, f32) {
    let ns = samples.len();
    let infer = may_infer && ns == 4;
    let mut total = DVec3::ZERO;
    let (mut size, mut bound_sum) = (0u32, 0.0f32);
    rs.stack.clear();
    for (t, tree) in trees.trees.iter().enumerate() {
        if let Some(root) = tree.root {
            let mut bits = [0u8; 4];
            for (i, s) in samples.iter().enumerate() {
                bits[i] = s.bits(t as u8, root);
            }
            rs.stack.push(Visit {
                tree: t as u8,
                node: root,
                bits,
            });
        }
    }
    while let Some(v) = rs.stack.pop() {
        let tree = trees.trees[v.tree as usize];
        let node: &LightNode = &tree.nodes[v.node as usize];
        // Visibility is inferred only between samples (all four corners compatible),
        // never extrapolated from one side of a discontinuity.
        let (mut all_occ, mut all_vis, mut covered) = (infer, infer, true);
        for &b in &v.bits[..ns] {
            let s = b & (VIS | OCC | ZERO);
            all_occ &= s == OCC;
            all_vis &= s == VIS;
            covered &= b & COVERED != 0;
        }
        let leaf = node.is_leaf();
        // Rule 1: occluded at every sample — unless dropping it could cost more than the
        // per-node error budget (its bound here; a leaf's exact estimate), as for rule 4.
        // (Only a leaf needs shading for that; a node's bound is checked first.)
        let mut evaluated = None;
        if all_occ {
            let risk = if leaf {
                let e = trees.eval(ctxs, v.tree, node);
                evaluated = Some(e);
                crate::solver::cut::magnitude(e.0)
            } else {
                trees.node_bound(&ctxs.1, v.tree, node)
            };
            if risk <= limit {
                counts.occluded += 1;
                continue;
            }
        }
        // Rule 2: some sample refined this node.
        if !covered && !leaf {
            for child in [node.left, node.right] {
                let mut bits = v.bits;
                for (i, s) in samples.iter().enumerate() {
                    if v.bits[i] & COVERED == 0 {
                        bits[i] = s.bits(v.tree, child);
                    }
                }
                rs.stack.push(Visit {
                    tree: v.tree,
                    node: child,
                    bits,
                });
            }
            continue;
        }
        let (est, bound, target) = evaluated.unwrap_or_else(|| trees.eval(ctxs, v.tree, node));
        // Rule 3: the bound at this point asks for more than the samples' cuts.
        if !leaf && bound > limit && size + rs.stack.len() as u32 + 2 <= max_cut {
            for child in [node.left, node.right] {
                rs.stack.push(Visit {
                    tree: v.tree,
                    node: child,
                    bits: v.bits,
                });
            }
            continue;
        }
        // Rule 4: a cut node.
        size += 1;
        if bound.is_finite() {
            bound_sum += bound;
        }
        if est.max_element() <= 0.0 {
            continue;
        }
        // A node may skip its shadow ray only if wrongly inferring its visibility costs
        // no more than the per-node error budget, i.e. its estimate is within `limit`.
        // Brighter nodes (the sun through blinds, one bright light) get a ray: their
        // shadows can be narrower than the block, between samples that all see them.
        if all_vis && crate::solver::cut::magnitude(est) <= limit {
            counts.interpolated += 1;
            total += est.as_dvec3();
        } else {
            counts.traced += 1;
            match target.ray(&ctxs.0) {
                Some(r) => {
                    rs.rays.push(r);
                    rs.pending.push((point, est.as_dvec3()));
                }
                None => total += est.as_dvec3(),
            }
        }
    }
    (total, size, bound_sum)
}

/// Renders `frame` with reconstruction cuts (see the module documentation).
pub(super) fn render(
    lc: &Lightcuts,
    rs: &ReconstructSettings,
    frame: &Frame<'_>,
    trees: &Trees<'_>,
    film: &mut Film,
) -> SolverStats {
    let g = frame.gather;
    let (w, h) = (g.width, g.height);
    let lay = layout(lc, rs, frame, trees);
    let vw = w + 1;
    let max_cut = lc.settings.cut_limit(frame.lights.len()).max(1);
    let wanted = frame.wanted_points();
    let reach = Reach::new(&frame.scene.camera, rs.reach);
    let block_list: Vec<_> = blocks(w, h, lc.settings.block)
        .into_iter()
        .filter(|&(x0, y0, x1, y1)| frame.wants(x0, y0, x1, y1))
        .collect();
    /// Per block: pixels (radiance, cut size, bound), stats, counters.
    struct BlockOut {
        px: Vec<(Vec3, f32, f32)>,
        stats: SolverStats,
        counts: Counts,
        recon_points: u64,
        full_points: u64,
        recon_rays: u64,
        cut_sum: u64,
        capped: u64,
    }
    let results: Vec<BlockOut> = block_list
        .par_iter()
        .map_init(
            || ReconScratch {
                lc: Scratch::new(),
                stack: Vec::new(),
                rays: Vec::new(),
                pending: Vec::new(),
                occluded: Vec::new(),
            },
            |sc, &(x0, y0, x1, y1)| {
                let eps = frame.scene.ray_epsilon();
                let clamp = frame.scene.vpl.clamp;
                let medium = frame.scene.medium.as_ref();
                // The samples are traced at shutter open: in a moving scene their
                // visibility says nothing about other times, so every node gets a ray.
                let may_infer = !frame.scene.has_motion();
                let mut stats = SolverStats::default();
                let mut counts = Counts::default();
                // Per gather point of the block: pixel, value, cut size, bound.
                let mut vals: Vec<(usize, f32, DVec3, u32, f32)> = Vec::new();
                let mut full: Vec<(usize, GatherPoint)> = Vec::new();
                let mut full_slot: Vec<usize> = Vec::new();
                sc.rays.clear();
                sc.pending.clear();
                for y in y0..y1 {
                    for x in x0..x1 {
                        let p = y * w + x;
                        let leaf = lay.leaf_of[p];
                        let start = g.pixel_start[p] as usize;
                        for (k, gp) in g.pixel_points(p).iter().enumerate() {
                            if leaf == NONE || wanted.as_ref().is_some_and(|v| !v[start + k]) {
                                continue;
                            }
                            let b = lay.leaves[leaf as usize];
                            let size = (b.x1 - b.x0).max(b.y1 - b.y0);
                            let mut near: Vec<&Sample> = Vec::with_capacity(4);
                            for (cx, cy) in b.corners() {
                                let s = lay.vertex[cy as usize * vw + cx as usize];
                                if s >= MISS {
                                    continue;
                                }
                                let q = &lay.samples[s as usize].gp;
                                if compatible(q, gp, reach.max_dist(q, gp, size)) {
                                    near.push(&lay.samples[s as usize]);
                                }
                            }
                            let slot = vals.len();
                            if near.len() < 4 {
                                full.push((p, *gp));
                                full_slot.push(slot);
                                vals.push((p, gp.weight, DVec3::ZERO, 0, 0.0));
                                continue;
                            }
                            let mean =
                                near.iter().map(|s| s.total).sum::<f32>() / near.len() as f32;
                            let ctxs = (
                                ShadeCtx::new(*gp, eps, clamp).with_medium(medium),
                                crate::solver::cut::bounds::BoundCtx::new(gp).with_medium(medium),
                            );
                            let (t, size, bound) = recon_cut(
                                trees,
                                &ctxs,
                                &near,
                                lc.settings.error * mean,
                                max_cut,
                                slot as u32,
                                sc,
                                &mut counts,
                                may_infer,
                            );
                            vals.push((p, gp.weight, t, size, bound));
                        }
                    }
                }
                // One batch for the block's reconstruction cuts.
                let n = sc.rays.len();
                if n > 0 {
                    if sc.occluded.len() < n {
                        sc.occluded.resize(n, false);
                    }
                    frame.vis.occluded_batch(&sc.rays, &mut sc.occluded[..n]);
                    for (i, &(slot, est)) in sc.pending.iter().enumerate() {
                        if !sc.occluded[i] {
                            vals[slot as usize].2 += est;
                        }
                    }
                }
                stats.shadow_rays += n as u64;
                let recon_rays = n as u64;
                // Gather points without four compatible samples: ordinary lightcuts.
                if !full.is_empty() {
                    lc.block(frame, trees, &full, &mut sc.lc, &mut stats);
                    for (k, &slot) in full_slot.iter().enumerate() {
                        let cut = &sc.lc.cuts[k];
                        vals[slot].2 = cut.total;
                        vals[slot].3 = cut.size;
                        vals[slot].4 = cut.bound_sum();
                    }
                }
                let tw = x1 - x0;
                let mut px = vec![(Vec3::ZERO, 0.0f32, 0.0f32); tw * (y1 - y0)];
                let mut acc = vec![DVec3::ZERO; px.len()];
                let (mut cut_sum, mut capped) = (0u64, 0u64);
                for &(p, weight, t, size, bound) in &vals {
                    let local = (p / w - y0) * tw + (p % w - x0);
                    acc[local] += t.max(DVec3::ZERO) * f64::from(weight);
                    px[local].1 += size as f32 * weight;
                    px[local].2 += bound * weight;
                    cut_sum += u64::from(size);
                    capped += u64::from(size >= max_cut);
                }
                stats.light_evals += cut_sum;
                for (local, v) in px.iter_mut().enumerate() {
                    let p = (y0 + local / tw) * w + x0 + local % tw;
                    v.0 = (acc[local] + g.emitted[p].as_dvec3()).as_vec3();
                }
                frame.progress.inc(px.len() as u64);
                BlockOut {
                    px,
                    stats,
                    counts,
                    recon_points: (vals.len() - full.len()) as u64,
                    full_points: full.len() as u64,
                    recon_rays,
                    cut_sum,
                    capped,
                }
            },
        )
        .collect();
    let mut stats = SolverStats::default();
    stats.shadow_rays += lay.sample_rays;
    let mut cut_img = vec![0.0f32; w * h];
    let mut bound_img = vec![0.0f32; w * h];
    let mut counts = Counts::default();
    let (mut recon_points, mut full_points, mut recon_rays, mut cut_sum, mut capped) =
        (0u64, 0u64, 0u64, 0u64, 0u64);
    for (ti, r) in results.into_iter().enumerate() {
        let (x0, y0, x1, _) = block_list[ti];
        let tw = x1 - x0;
        for (k, (c, size, bound)) in r.px.into_iter().enumerate() {
            let p = (y0 + k / tw) * w + x0 + k % tw;
            film.pixels[p] = c;
            cut_img[p] = size;
            bound_img[p] = bound;
        }
        stats.merge(&r.stats);
        counts.interpolated += r.counts.interpolated;
        counts.traced += r.counts.traced;
        counts.occluded += r.counts.occluded;
        recon_points += r.recon_points;
        full_points += r.full_points;
        recon_rays += r.recon_rays;
        cut_sum += r.cut_sum;
        capped += r.capped;
    }
    let points = (recon_points + full_points).max(1) as f64;
    let pixels = match frame.region {
        Some(r) => r.width() * r.height(),
        None => w * h,
    }
    .max(1) as f64;
    let evaluated = (counts.interpolated + counts.traced).max(1) as f64;
    let x = &mut stats.extra;
    x.insert("avg_cut_size".into(), (cut_sum as f64 / points).into());
    x.insert("max_cut_size_hit".into(), (capped as f64 / points).into());
    x.insert(
        "shadow_rays_per_pixel".into(),
        (stats.shadow_rays as f64 / pixels).into(),
    );
    x.insert(
        "reconstruct".into(),
        serde_json::json!({
            "spacing": rs.spacing,
            "min_block": rs.min_block,
            "reach": rs.reach,
            "full_cut_samples": lay.samples.len(),
            "sample_misses": lay.misses,
            "sample_shadow_rays": lay.sample_rays,
            "blocks": lay.leaves.len(),
            "reconstructed_points": recon_points,
            "full_cut_points": full_points,
            "reconstruction_shadow_rays": recon_rays,
            "full_cut_point_shadow_rays": stats.shadow_rays - lay.sample_rays - recon_rays,
            "nodes_interpolated": counts.interpolated,
            "nodes_traced": counts.traced,
            "nodes_occluded": counts.occluded,
            "fraction_interpolated": counts.interpolated as f64 / evaluated,
        }),
    );
    stats.images.push(("cut_size", cut_img));
    stats.images.push(("error_bound", bound_img));
    stats
}

#[cfg(test)]
mod tests;
