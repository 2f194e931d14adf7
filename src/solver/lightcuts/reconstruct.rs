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
//! the per-node error budget may go without a ray. Without it, the sun through the breakfast room's blinds — one
//! directional light whose shadow stripes are narrower than a block — was filled in
//! between corners that all saw it: 45% mean error against full cuts at 1 spp, 13% at
//! 16 spp (96×54, 10⁴ VPLs).
//!
//! Rules 1 and 4's ray-free case need all four corners compatible with `x`: visibility is
//! interpolated between samples, never extrapolated from one side of a discontinuity.
//! With fewer there is nothing to infer, and a cut built from the compatible corners' cuts
//! is worse than the point's own lightcut on both counts: rule 2 makes it at least as fine
//! as each corner's cut, and rule 3's limit is relative to the corners' estimates, which
//! at a point in a shadow they do not share are far brighter than the point (in the 1 cm
//! slot above the Cornell box's light panel, 100×: cut nodes of a 2% bound of the corners
//! lose up to 40% of the point's light). So such a point gets an ordinary lightcut;
//! measured on the Cornell box at 64², 10k VPLs, 16 spp: 3.5% fewer shadow rays, mean
//! error against full cuts 0.47% → 0.34%, worst pixel 8% → 3%.
//!
//! **The slot above the light panel** (the defect that kept the default reach at 3): a
//! gather point on the ceiling seen past the panel's front edge lies in the 1 cm gap
//! between the panel's back and the ceiling, shadowed from nearly every VPL, while the
//! corners of its block, on the open ceiling and on the panel's face, see them all. The
//! panel points in such a block passed [`compatible`] with the ceiling corners: every
//! offset test there is relative to the distance, and 1 cm over the 0.4–1.2 m a 2–4 pixel
//! block spans on the grazing ceiling at reach 4–8 is a sine of 0.01–0.025, inside any
//! usable angle (sin 3° too). All four corners then saw each node visible and rule 4
//! shaded the point without a ray, 10–80× too bright. [`compatible`] now also bounds the
//! offsets off the *geometric* tangent planes by what the bend between them explains.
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
    /// ceiling seen at a grazing angle), are split. Ours, measured on the Cornell box at
    /// 64², 10k VPLs, 16 spp (docs/benchmarks): 3 splits the grazing walls there (1.64× fewer
    /// shadow rays than full cuts, 0.34% mean error against them, worst pixel 3%); 4 gives
    /// 1.90× fewer at 0.40% (worst 3%); 8 reaches past them (2.6× fewer, 0.78%, but wall
    /// blocks 2 m long miss the tall box's shadow: worst pixel 82%). The default stays 3
    /// (it was set while the slot defect of the module documentation made reach ≥ 4 fail).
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

/// Visibility summary bits of a node at a sample.
const VIS: u8 = 1;
const OCC: u8 = 2;
/// The sample's unshadowed estimate was zero (no visibility information).
const ZERO: u8 = 4;
/// The node is in the sample's cut or below it (covered by one cut node).
const COVERED: u8 = 8;

/// Cosine of the largest normal angle between compatible points (30°).
const COS_NORMAL: f32 = 0.866_025_4;
/// Largest |n·d̂| of the offset `d` between compatible points: a larger one is a step in
/// depth (sin 20°, beyond the 15° a smooth surface with normals 30° apart allows).
const MAX_PLANE_SINE: f32 = 0.342;

/// Slack of the step test on the geometric normals, as a sine (0.2°): what rounding of
/// the hit positions needs, far below the 1 cm over 1 m of the Cornell box's light panel
/// under its ceiling.
const PLANE_SLACK: f32 = 0.0035;

/// No sample traced at this vertex yet / traced but the ray missed.
const NONE: u32 = u32::MAX;
const MISS: u32 = u32::MAX - 1;

/// A sample's full cut: for every node in or above it, the summary bits.
struct Sample {
    gp: GatherPoint,
    /// Channel sum of the sample's lightcut estimate.
    total: f32,
    /// `(tree << 32 | node, bits)`, sorted by key.
    nodes: Vec<(u64, u8)>,
}

impl Sample {
    #[inline]
    fn bits(&self, tree: u8, node: u32) -> u8 {
        let k = key(tree, node);
        self.nodes
            .binary_search_by_key(&k, |e| e.0)
            .map_or(0, |i| self.nodes[i].1)
    }
}

#[inline]
fn key(tree: u8, node: u32) -> u64 {
    (u64::from(tree) << 32) | u64::from(node)
}

/// How far apart (scene units) two compatible points may be, per block size.
#[derive(Clone, Copy, Debug)]
struct Reach {
    eye: Vec3,
    /// `reach · α`, α the pixel angle at the image centre (radians).
    per_pixel: f32,
}

impl Reach {
    fn new(cam: &crate::scene::Camera, reach: f32) -> Reach {
        let alpha = 2.0 * (0.5 * cam.fov_y.to_radians()).tan() / cam.height.max(1) as f32;
        Reach {
            eye: cam.position,
            per_pixel: reach * alpha,
        }
    }

    #[inline]
    fn max_dist(&self, a: &GatherPoint, b: &GatherPoint, pixels: u32) -> f32 {
        let t = (a.position - self.eye)
            .length()
            .max((b.position - self.eye).length());
        self.per_pixel * pixels as f32 * t
    }
}

/// Whether two shading points can share visibility and cut structure: the same glossy
/// lobe (`ks` zero for both or equal `ks`, `ns`), shading normals within 30°, no step
/// in depth between them and at most `max_dist` apart.
///
/// No step: the offset `d` lies near both shading tangent planes (`|n·d̂| ≤ sin 20°`),
/// and off each *geometric* tangent plane by no more than the bend between the two
/// planes explains, `|n_g·d| ≤ (|n_ga × n_gb| + sin 0.2°)·|d|` (two facets of one surface
/// meeting at an angle θ offset the points by at most `|d| sin θ`). The second test is
/// what rejects a thin parallel layer: the light panel 1 cm under the Cornell box's
/// ceiling, 0.4–1.2 m from the ceiling corners of a block seen at a grazing angle, is a
/// sine of 0.01–0.025 off the ceiling, which no usable bound on the first catches (see the
/// module documentation). It is conservative on wavy surfaces (points at equal normals
/// but different heights do not match), which costs rays, not accuracy.
pub fn compatible(a: &GatherPoint, b: &GatherPoint, max_dist: f32) -> bool {
    if a.bsdf.ks != b.bsdf.ks || (a.bsdf.ks != Vec3::ZERO && a.bsdf.ns != b.bsdf.ns) {
        return false;
    }
    if a.normal.dot(b.normal) < COS_NORMAL {
        return false;
    }
    let d = b.position - a.position;
    let len = d.length();
    if len == 0.0 {
        return true;
    }
    // NaN fails here too.
    if len.is_nan() || len > max_dist {
        return false;
    }
    if a.normal.dot(d).abs() > MAX_PLANE_SINE * len || b.normal.dot(d).abs() > MAX_PLANE_SINE * len
    {
        return false;
    }
    // A step between two nearly parallel surfaces: the offset off each geometric tangent
    // plane may be only what the bend between the planes explains.
    let bend = a.ng.cross(b.ng).length() + PLANE_SLACK;
    a.ng.dot(d).abs() <= bend * len && b.ng.dot(d).abs() <= bend * len
}

/// A block of pixels `[x0, x1) × [y0, y1)`; its corners are film positions.
#[derive(Clone, Copy, Debug)]
struct Block {
    x0: u32,
    y0: u32,
    x1: u32,
    y1: u32,
}

impl Block {
    fn corners(&self) -> [(u32, u32); 4] {
        [
            (self.x0, self.y0),
            (self.x1, self.y0),
            (self.x0, self.y1),
            (self.x1, self.y1),
        ]
    }

    fn children(&self) -> Vec<Block> {
        let split = |a: u32, b: u32| {
            if b - a > 1 {
                vec![(a, a + (b - a).div_ceil(2)), (a + (b - a).div_ceil(2), b)]
            } else {
                vec![(a, b)]
            }
        };
        let mut out = Vec::with_capacity(4);
        for &(y0, y1) in &split(self.y0, self.y1) {
            for &(x0, x1) in &split(self.x0, self.x1) {
                out.push(Block { x0, y0, x1, y1 });
            }
        }
        out
    }
}

/// Per-gather-point counters of a reconstruction cut.
#[derive(Clone, Copy, Default)]
struct Counts {
    interpolated: u64,
    traced: u64,
    occluded: u64,
}

/// One node waiting in the top-down walk, with its bits at each sample.
#[derive(Clone, Copy)]
struct Visit {
    tree: u8,
    node: u32,
    bits: [u8; 4],
}

/// The samples and blocks over the wanted part of the image.
struct Layout {
    samples: Vec<Sample>,
    /// Sample index per film vertex (`(w + 1) × (h + 1)`), or [`NONE`]/[`MISS`].
    vertex: Vec<u32>,
    /// Leaf block index per pixel, or [`NONE`] outside the wanted region.
    leaf_of: Vec<u32>,
    leaves: Vec<Block>,
    sample_rays: u64,
    misses: u64,
}

/// Parent of every node of each tree (`NONE` for the roots).
fn parents(trees: &Trees<'_>) -> [Vec<u32>; 3] {
    trees.trees.map(|t| {
        let mut p = vec![NONE; t.nodes.len()];
        for (i, n) in t.nodes.iter().enumerate() {
            if !n.is_leaf() {
                p[n.left as usize] = i as u32;
                p[n.right as usize] = i as u32;
            }
        }
        p
    })
}

/// Full lightcuts at `gps`, recorded node by node; returns the samples and shadow rays.
fn sample_cuts(
    lc: &Lightcuts,
    frame: &Frame<'_>,
    trees: &Trees<'_>,
    parents: &[Vec<u32>; 3],
    gps: &[GatherPoint],
) -> (Vec<Sample>, u64) {
    let parts: Vec<(Vec<Sample>, u64)> = gps
        .par_chunks(256)
        .map_init(Scratch::new, |sc, chunk| {
            sc.b.record = true;
            sc.b.finished.clear();
            let pts: Vec<(usize, GatherPoint)> = chunk.iter().map(|g| (0, *g)).collect();
            let mut st = SolverStats::default();
            lc.block(frame, trees, &pts, sc, &mut st);
            let mut per: Vec<Vec<(u8, u32, bool)>> = vec![Vec::new(); chunk.len()];
            for &(c, t, n, v) in &sc.b.finished {
                per[c as usize].push((t, n, v));
            }
            for (c, cut) in sc.cuts.iter().take(chunk.len()).enumerate() {
                for e in cut.nodes() {
                    per[c].push((e.tree, e.node, e.visible));
                }
            }
            let mut out = Vec::with_capacity(chunk.len());
            for (c, cut_nodes) in per.into_iter().enumerate() {
                let mut nodes = Vec::with_capacity(cut_nodes.len() * 4);
                for (t, n, visible) in cut_nodes {
                    let node = &trees.trees[t as usize].nodes[n as usize];
                    let (est, _, _) = trees.eval(&sc.ctxs[c], t, node);
                    let s = if est.max_element() <= 0.0 {
                        ZERO
                    } else if visible {
                        VIS
                    } else {
                        OCC
                    };
                    nodes.push((key(t, n), s | COVERED));
                    let mut a = parents[t as usize][n as usize];
                    while a != NONE {
                        nodes.push((key(t, a), s));
                        a = parents[t as usize][a as usize];
                    }
                }
                nodes.sort_unstable_by_key(|e| e.0);
                nodes.dedup_by(|b, a| {
                    if a.0 == b.0 {
                        a.1 |= b.1;
                        true
                    } else {
                        false
                    }
                });
                nodes.shrink_to_fit();
                out.push(Sample {
                    gp: chunk[c],
                    total: crate::solver::cut::magnitude(sc.cuts[c].total.as_vec3()).max(0.0),
                    nodes,
                });
            }
            sc.b.record = false;
            sc.b.finished.clear();
            (out, st.shadow_rays)
        })
        .collect();
    let mut samples = Vec::with_capacity(gps.len());
    let mut rays = 0;
    for (s, r) in parts {
        samples.extend(s);
        rays += r;
    }
    (samples, rays)
}

/// Places the samples: the coarse grid over the wanted region, then subdivision where a
/// block's corners or gather points disagree.
fn layout(
    lc: &Lightcuts,
    rs: &ReconstructSettings,
    frame: &Frame<'_>,
    trees: &Trees<'_>,
) -> Layout {
    let g = frame.gather;
    let (w, h) = (g.width as u32, g.height as u32);
    let vw = (w + 1) as usize;
    let spacing = rs.spacing.max(1);
    let min_block = rs.min_block.max(1);
    let par = parents(trees);
    let mut lay = Layout {
        samples: Vec::new(),
        vertex: vec![NONE; vw * (h as usize + 1)],
        leaf_of: vec![NONE; g.pixels()],
        leaves: Vec::new(),
        sample_rays: 0,
        misses: 0,
    };
    let mut blocks = Vec::new();
    for y0 in (0..h).step_by(spacing as usize) {
        for x0 in (0..w).step_by(spacing as usize) {
            let b = Block {
                x0,
                y0,
                x1: (x0 + spacing).min(w),
                y1: (y0 + spacing).min(h),
            };
            if frame.wants(b.x0 as usize, b.y0 as usize, b.x1 as usize, b.y1 as usize) {
                blocks.push(b);
            }
        }
    }
    let cam = &frame.scene.camera;
    let reach = Reach::new(cam, rs.reach);
    while !blocks.is_empty() {
        // New corners, in a fixed order.
        let mut verts: Vec<(u32, u32)> = blocks
            .iter()
            .flat_map(|b| b.corners())
            .filter(|&(x, y)| lay.vertex[y as usize * vw + x as usize] == NONE)
            .collect();
        verts.sort_unstable_by_key(|&(x, y)| (y, x));
        verts.dedup();
        let hits: Vec<Option<GatherPoint>> = verts
            .par_iter()
            .map(|&(x, y)| {
                let mut le = crate::math::Rgb::ZERO;
                let ray = cam.ray(x as f32, y as f32);
                let index = u64::from(y) * vw as u64 + u64::from(x);
                let mut rng = crate::math::keyed_rng(
                    frame.scene.vpl.seed,
                    crate::math::domain::SPECULAR,
                    u64::MAX - index,
                );
                gather::shade_primary(frame.scene, frame.vis, &ray, 1.0, &mut le, &mut rng)
            })
            .collect();
        let gps: Vec<GatherPoint> = hits.iter().flatten().copied().collect();
        let (new, rays) = sample_cuts(lc, frame, trees, &par, &gps);
        lay.sample_rays += rays;
        let mut next = lay.samples.len() as u32;
        for (&(x, y), hit) in verts.iter().zip(&hits) {
            let v = &mut lay.vertex[y as usize * vw + x as usize];
            if hit.is_some() {
                *v = next;
                next += 1;
            } else {
                *v = MISS;
                lay.misses += 1;
            }
        }
        lay.samples.extend(new);
        let mut split = Vec::new();
        for b in blocks {
            let size = (b.x1 - b.x0).max(b.y1 - b.y0);
            if size > min_block && !block_ok(&lay, &b, g, vw, &reach) {
                split.extend(b.children());
            } else {
                let id = lay.leaves.len() as u32;
                lay.leaves.push(b);
                for y in b.y0..b.y1 {
                    for x in b.x0..b.x1 {
                        lay.leaf_of[(y * w + x) as usize] = id;
                    }
                }
            }
        }
        blocks = split;
    }
    lay
}

/// Whether a block needs no subdivision: every corner hit, corners pairwise compatible,
/// and every gather point inside compatible with all four.
fn block_ok(lay: &Layout, b: &Block, g: &gather::GatherBuffer, vw: usize, reach: &Reach) -> bool {
    let size = (b.x1 - b.x0).max(b.y1 - b.y0);
    let mut c = [0u32; 4];
    for (k, &(x, y)) in b.corners().iter().enumerate() {
        c[k] = lay.vertex[y as usize * vw + x as usize];
        if c[k] >= MISS {
            return false;
        }
    }
    let s = |i: usize| &lay.samples[c[i] as usize].gp;
    for i in 0..4 {
        for j in i + 1..4 {
            if !compatible(s(i), s(j), reach.max_dist(s(i), s(j), size)) {
                return false;
            }
        }
    }
    for y in b.y0..b.y1 {
        for x in b.x0..b.x1 {
            for gp in g.pixel_points((y as usize) * g.width + x as usize) {
                if !(0..4).all(|i| compatible(s(i), gp, reach.max_dist(s(i), gp, size))) {
                    return false;
                }
            }
        }
    }
    true
}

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
