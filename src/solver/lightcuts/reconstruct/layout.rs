//! The samples of reconstruction cuts and where they go ([`super`]): the summary bits of a
//! sample's cut, the compatibility of two gather points, and the block layout over the
//! image that places a sample at every block corner.

use super::*;

/// Visibility summary bits of a node at a sample.
pub(super) const VIS: u8 = 1;
pub(super) const OCC: u8 = 2;
/// The sample's unshadowed estimate was zero (no visibility information).
pub(super) const ZERO: u8 = 4;
/// The node is in the sample's cut or below it (covered by one cut node).
pub(super) const COVERED: u8 = 8;

/// Cosine of the largest normal angle between compatible points (30°).
pub(super) const COS_NORMAL: f32 = 0.866_025_4;
/// Largest |n·d̂| of the offset `d` between compatible points: a larger one is a step in
/// depth (sin 20°, beyond the 15° a smooth surface with normals 30° apart allows).
pub(super) const MAX_PLANE_SINE: f32 = 0.342;

/// Slack of the step test on the geometric normals, as a sine (0.2°): what rounding of
/// the hit positions needs, far below the 1 cm over 1 m of the Cornell box's light panel
/// under its ceiling.
pub(super) const PLANE_SLACK: f32 = 0.0035;

/// No sample traced at this vertex yet / traced but the ray missed.
pub(super) const NONE: u32 = u32::MAX;
pub(super) const MISS: u32 = u32::MAX - 1;

/// A sample's full cut: for every node in or above it, the summary bits.
pub(super) struct Sample {
    pub(super) gp: GatherPoint,
    /// Channel sum of the sample's lightcut estimate.
    pub(super) total: f32,
    /// `(tree << 32 | node, bits)`, sorted by key.
    pub(super) nodes: Vec<(u64, u8)>,
}

impl Sample {
    #[inline]
    pub(super) fn bits(&self, tree: u8, node: u32) -> u8 {
        let k = key(tree, node);
        self.nodes
            .binary_search_by_key(&k, |e| e.0)
            .map_or(0, |i| self.nodes[i].1)
    }
}

#[inline]
pub(super) fn key(tree: u8, node: u32) -> u64 {
    (u64::from(tree) << 32) | u64::from(node)
}

/// How far apart (scene units) two compatible points may be, per block size.
#[derive(Clone, Copy, Debug)]
pub(super) struct Reach {
    pub(super) eye: Vec3,
    /// `reach · α`, α the pixel angle at the image centre (radians).
    pub(super) per_pixel: f32,
}

impl Reach {
    pub(super) fn new(cam: &crate::scene::Camera, reach: f32) -> Reach {
        let alpha = 2.0 * (0.5 * cam.fov_y.to_radians()).tan() / cam.height.max(1) as f32;
        Reach {
            eye: cam.position,
            per_pixel: reach * alpha,
        }
    }

    #[inline]
    pub(super) fn max_dist(&self, a: &GatherPoint, b: &GatherPoint, pixels: u32) -> f32 {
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
pub(super) struct Block {
    pub(super) x0: u32,
    pub(super) y0: u32,
    pub(super) x1: u32,
    pub(super) y1: u32,
}

impl Block {
    pub(super) fn corners(&self) -> [(u32, u32); 4] {
        [
            (self.x0, self.y0),
            (self.x1, self.y0),
            (self.x0, self.y1),
            (self.x1, self.y1),
        ]
    }

    pub(super) fn children(&self) -> Vec<Block> {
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
pub(super) struct Counts {
    pub(super) interpolated: u64,
    pub(super) traced: u64,
    pub(super) occluded: u64,
}

/// One node waiting in the top-down walk, with its bits at each sample.
#[derive(Clone, Copy)]
pub(super) struct Visit {
    pub(super) tree: u8,
    pub(super) node: u32,
    pub(super) bits: [u8; 4],
}

/// The samples and blocks over the wanted part of the image.
pub(super) struct Layout {
    pub(super) samples: Vec<Sample>,
    /// Sample index per film vertex (`(w + 1) × (h + 1)`), or [`NONE`]/[`MISS`].
    pub(super) vertex: Vec<u32>,
    /// Leaf block index per pixel, or [`NONE`] outside the wanted region.
    pub(super) leaf_of: Vec<u32>,
    pub(super) leaves: Vec<Block>,
    pub(super) sample_rays: u64,
    pub(super) misses: u64,
}

/// Parent of every node of each tree (`NONE` for the roots).
pub(super) fn parents(trees: &Trees<'_>) -> [Vec<u32>; 3] {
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
pub(super) fn sample_cuts(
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
pub(super) fn layout(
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
                    frame.seed,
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
pub(super) fn block_ok(
    lay: &Layout,
    b: &Block,
    g: &gather::GatherBuffer,
    vw: usize,
    reach: &Reach,
) -> bool {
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
