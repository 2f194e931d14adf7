//! Light trees for Lightcuts (Walter et al. 2005, §4.1): one binary tree per light kind,
//! built by agglomerative clustering of the most similar pair.
//!
//! Similarity of a candidate cluster `C` (the paper's size metric):
//! `I_C · (α_C² + c²·(1 − cos β_C)²)`, `I_C` the luminance of the summed intensity,
//! `α_C` the diagonal of its bounding box, `β_C` the half-angle of its normal cone and
//! `c` the scene's diagonal for oriented lights (0 for omni and directional).
//!
//! Build: locally-ordered agglomerative clustering (Walter et al. 2008, "Fast
//! Agglomerative Clustering for Rendering"; in the PLOC form of Meister & Bittner 2018):
//! clusters are sorted along a Morton curve; each finds its best partner among the
//! `RADIUS` neighbours on either side; mutual best pairs merge; repeat. About `n log n`.
//! Both steps run in parallel over fixed chunks of the cluster array (each neighbour pair
//! is evaluated once, by its lower index), so the tree is deterministic for a seed and the
//! same for any thread count (ties break by a hash of the pair, then by index).
//!
//! Each node keeps its bounding box, normal cone, summed intensity (summed in f64) and a
//! representative light, chosen among its two children's representatives with probability
//! proportional to their intensity, so one child always shares its parent's representative
//! (the paper's trick: refining a node costs one new shadow ray).
//!
//! For directional lights the "positions" are their unit directions, so clusters group
//! similar directions; their cone bounds the directions of travel.

use super::{DirectionalVpl, OmniVpl, OrientedVpl};
use crate::math::{domain, key, luminance, Aabb, Rgb};
use glam::{DVec3, Vec3, Vec3A};
use rayon::prelude::*;

/// Neighbours searched on either side along the Morton order. Measured on the Cornell box
/// (10⁶ oriented VPLs, 2 threads, before the build was made symmetric and parallel): 16
/// took 1.54 s for an average cut of 220.9 at 128², 8 took 1.06 s for 222.3 (and 195.2
/// against 194.3 over 21,895 VPLs at 256²); 4 lost too much tree quality (mean error over
/// 21,895 VPLs 1.25% → 1.79%).
const RADIUS: usize = 8;

/// A node of a light tree, packed to 64 bytes and aligned to them, so a node is one cache
/// line. Leaves have `left == NONE` and `rep` = the light's index in its kind's array.
#[repr(C, align(64))]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightNode {
    pub min: Vec3,
    pub max: Vec3,
    /// Unit axis of the normal cone (oriented: emitter normals; directional: directions
    /// of travel; omni: unused, `cone_angle = π`).
    pub axis: Vec3,
    /// Half-angle of the normal cone, radians in `[0, π]`.
    pub cone_angle: f32,
    /// Summed intensity of the cluster (W/sr; directional: W/m²).
    pub intensity: Rgb,
    /// Index of the representative light in its kind's array.
    pub rep: u32,
    pub left: u32,
    pub right: u32,
}

const _: () = assert!(std::mem::size_of::<LightNode>() == 64);

impl LightNode {
    pub const NONE: u32 = u32::MAX;

    #[inline]
    pub fn is_leaf(&self) -> bool {
        self.left == Self::NONE
    }

    #[inline]
    pub fn bounds(&self) -> Aabb {
        Aabb {
            min: self.min,
            max: self.max,
        }
    }
}

/// Which array of the [`super::LightSet`] a tree indexes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    Omni,
    Oriented,
    Directional,
}

/// One binary light tree; `nodes[root]` is the root (`None` for no lights).
#[derive(Clone, Debug)]
pub struct LightTree {
    pub kind: Kind,
    pub nodes: Vec<LightNode>,
    pub root: Option<u32>,
}

/// A cluster during the build: what the partner search reads, packed into one 64-byte
/// line (box corners as SIMD vectors). Its f64 intensity sum lives in a side array indexed
/// by `node`.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(64))]
struct Cluster {
    min: Vec3A,
    max: Vec3A,
    axis: Vec3,
    angle: f32,
    lum: f64,
    rep: u32,
    node: u32,
}

const _: () = assert!(std::mem::size_of::<Cluster>() == 64);

/// Bounding cone of two cones (axis, half-angle).
pub fn merge_cones(a1: Vec3, t1: f32, a2: Vec3, t2: f32) -> (Vec3, f32) {
    use std::f32::consts::PI;
    let d = a1.dot(a2).clamp(-1.0, 1.0).acos();
    if d + t2 <= t1 {
        return (a1, t1);
    }
    if d + t1 <= t2 {
        return (a2, t2);
    }
    let t = 0.5 * (t1 + d + t2);
    if t >= PI {
        return (a1, PI);
    }
    let angle = widened(t);
    // Rotate a1 towards a2 by t − t1.
    // Unit vector ⟂ a1 towards a2 (any ⟂ vector when they are (anti)parallel, where
    // rounding leaves a residue that is not perpendicular).
    let r = a2 - a1 * a1.dot(a2);
    let perp = if r.length_squared() > 1e-10 {
        let p = r.normalize();
        (p - a1 * a1.dot(p)).normalize()
    } else {
        a1.any_orthonormal_vector()
    };
    let phi = t - t1;
    let axis = (a1 * phi.cos() + perp * phi.sin()).normalize();
    (axis, angle)
}

/// The half-angle of [`merge_cones`]`(a1, t1, a2, t2)` without its axis (the build's
/// partner search only needs the angle for the similarity metric).
#[inline]
fn merged_cone_angle(a1: Vec3, t1: f32, a2: Vec3, t2: f32) -> f32 {
    let d = a1.dot(a2).clamp(-1.0, 1.0).acos();
    if d + t2 <= t1 {
        return t1;
    }
    if d + t1 <= t2 {
        return t2;
    }
    let t = 0.5 * (t1 + d + t2);
    if t >= std::f32::consts::PI {
        return std::f32::consts::PI;
    }
    widened(t)
}

/// Guard against rounding: widen a merged cone a hair so both children stay inside.
#[inline]
fn widened(t: f32) -> f32 {
    (t * (1.0 + 1e-5) + 1e-6).min(std::f32::consts::PI)
}

impl Cluster {
    /// The paper's similarity metric of `self ∪ o` without building the merged cluster:
    /// `lum · (diag² + c²·(1 − cos β)²)`, the cone angle computed as [`merge_cones`] does.
    /// `lower` is the box term alone (a lower bound, the cone term being ≥ 0): a candidate
    /// that it already rules out skips the cone's trigonometry.
    #[inline]
    fn merged_metric(&self, o: &Cluster, c2: f32, lower: f64) -> f64 {
        let (lum, diag) = self.merged_box_term(o);
        if c2 <= 0.0 || lum * f64::from(diag) > lower {
            return lum * f64::from(diag);
        }
        let angle = merged_cone_angle(self.axis, self.angle, o.axis, o.angle);
        lum * f64::from(diag + c2 * (1.0 - angle.cos()).powi(2))
    }

    /// The clamped luminance and squared box diagonal of `self ∪ o`.
    #[inline]
    fn merged_box_term(&self, o: &Cluster) -> (f64, f32) {
        let diag = (self.max.max(o.max) - self.min.min(o.min)).length_squared();
        ((self.lum + o.lum).max(1e-30), diag)
    }
}

/// A candidate partner: metric and index. Candidates are ordered by metric, then by a
/// symmetric hash of the pair, then by index: a total order, so the best partner does not
/// depend on the order in which pairs are evaluated. (The hash is only computed on ties.)
#[derive(Clone, Copy)]
struct Candidate {
    metric: f64,
    partner: u32,
}

impl Candidate {
    const NONE: Candidate = Candidate {
        metric: f64::INFINITY,
        partner: u32::MAX,
    };

    /// Keeps `o` if it is a better partner for cluster `me`.
    #[inline]
    fn offer(&mut self, me: usize, o: Candidate) {
        if o.metric < self.metric
            || (o.metric == self.metric
                && (pair_hash(me, o.partner as usize), o.partner)
                    < (pair_hash(me, self.partner as usize), self.partner))
        {
            *self = o;
        }
    }
}

/// Creates node `id`, the parent of `a` and `b` (summed intensity `sum`), and its
/// cluster; picks its representative.
fn join(id: u32, sum: DVec3, a: &Cluster, b: &Cluster, seed: u64) -> (Cluster, LightNode) {
    let (axis, angle) = merge_cones(a.axis, a.angle, b.axis, b.angle);
    // Representative ∝ intensity, from a stream keyed by the node's index.
    let u = (key(seed, domain::TREE, u64::from(id)) >> 11) as f64 * (1.0 / (1u64 << 53) as f64);
    let lum = a.lum + b.lum;
    let rep = if lum <= 0.0 {
        if u < 0.5 {
            a.rep
        } else {
            b.rep
        }
    } else if u * lum < a.lum {
        a.rep
    } else {
        b.rep
    };
    let c = Cluster {
        min: a.min.min(b.min),
        max: a.max.max(b.max),
        axis,
        angle,
        lum,
        rep,
        node: id,
    };
    let node = LightNode {
        min: c.min.into(),
        max: c.max.into(),
        axis,
        cone_angle: angle,
        intensity: sum.as_vec3(),
        rep,
        left: a.node,
        right: b.node,
    };
    (c, node)
}

/// Clusters per task of a merge round.
const MERGE_CHUNK: usize = 8192;

/// One round's merges: every mutual best pair `i < j` becomes a new node in slot `i` of
/// `next` (node ids in the order of `i`, as a serial loop would give them); the other
/// clusters carry over. Chunks run in parallel: a first pass counts each chunk's joins so
/// that every chunk knows its first node id.
fn merge_round(
    nodes: &mut Vec<LightNode>,
    active: &[Cluster],
    sums: &[DVec3],
    best: &[u32],
    seed: u64,
    next: &mut Vec<Cluster>,
    next_sums: &mut Vec<DVec3>,
) {
    let m = active.len();
    let chunks = m.div_ceil(MERGE_CHUNK);
    let range = |c: usize| c * MERGE_CHUNK..((c + 1) * MERGE_CHUNK).min(m);
    // 0: carries over, 1: joins its partner (the lower index of the pair), 2: is joined.
    let role = |i: usize| {
        let j = best[i] as usize;
        if j < m && best[j] as usize == i {
            if i < j {
                1
            } else {
                2
            }
        } else {
            0
        }
    };
    // Per chunk: (outputs, joins).
    let counts: Vec<(usize, usize)> = (0..chunks)
        .into_par_iter()
        .map(|c| {
            range(c).fold((0, 0), |(o, k), i| match role(i) {
                0 => (o + 1, k),
                1 => (o + 1, k + 1),
                _ => (o, k),
            })
        })
        .collect();
    let outputs: usize = counts.iter().map(|c| c.0).sum();
    let joins: usize = counts.iter().map(|c| c.1).sum();
    let first_id = nodes.len();
    // `next` is the previous round's (longer) array after the first round: truncating
    // keeps its memory and skips initialising what is overwritten anyway.
    next.truncate(outputs);
    next.resize(outputs, active[0]);
    next_sums.truncate(outputs);
    next_sums.resize(outputs, DVec3::ZERO);
    nodes.resize(first_id + joins, nodes[0]);
    // Split the outputs into each chunk's share.
    let mut slots = Vec::with_capacity(chunks);
    let (mut rest, mut rest_sums, mut rest_nodes) =
        (&mut next[..], &mut next_sums[..], &mut nodes[first_id..]);
    for &(o, k) in &counts {
        let (a, r) = rest.split_at_mut(o);
        let (b, rs) = rest_sums.split_at_mut(o);
        let (d, rn) = rest_nodes.split_at_mut(k);
        slots.push((a, b, d));
        (rest, rest_sums, rest_nodes) = (r, rs, rn);
    }
    let mut ids = Vec::with_capacity(chunks);
    let mut id = first_id as u32;
    for &(_, k) in &counts {
        ids.push(id);
        id += k as u32;
    }
    slots
        .into_par_iter()
        .enumerate()
        .for_each(|(c, (out, out_sums, made))| {
            let (mut o, mut k) = (0, 0);
            for i in range(c) {
                match role(i) {
                    0 => {
                        out[o] = active[i];
                        out_sums[o] = sums[i];
                        o += 1;
                    }
                    1 => {
                        let j = best[i] as usize;
                        let sum = sums[i] + sums[j];
                        let (cluster, node) =
                            join(ids[c] + k as u32, sum, &active[i], &active[j], seed);
                        out[o] = cluster;
                        out_sums[o] = sum;
                        made[k] = node;
                        o += 1;
                        k += 1;
                    }
                    _ => {}
                }
            }
        });
    if joins == 0 {
        // Cannot happen with a strict order, but never loop forever: merge the first two.
        let sum = sums[0] + sums[1];
        let (cluster, node) = join(nodes.len() as u32, sum, &active[0], &active[1], seed);
        nodes.push(node);
        next.clear();
        next.push(cluster);
        next.extend_from_slice(&active[2..]);
        next_sums.clear();
        next_sums.push(sum);
        next_sums.extend_from_slice(&sums[2..]);
    }
}

/// Clusters per task of the partner search.
const SEARCH_CHUNK: usize = 4096;

/// Best partner of every cluster among the `RADIUS` neighbours on either side (index into
/// `active`). Each pair is evaluated once, by its lower index, and offered to both ends;
/// chunks run in parallel and their spill into the next chunk's first `RADIUS` entries is
/// combined afterwards. Equal metrics (coincident lights cost 0) break by a symmetric hash
/// of the pair, so mutual best pairs stay plentiful and every round merges a good
/// fraction of the clusters.
fn best_partners(active: &[Cluster], c2: f32, cands: &mut Vec<Candidate>, best: &mut Vec<u32>) {
    let m = active.len();
    cands.clear();
    cands.resize(m, Candidate::NONE);
    // Each chunk fills its own entries and returns its offers to the next chunk's first
    // `RADIUS` clusters.
    let spills: Vec<[Candidate; RADIUS]> = cands
        .par_chunks_mut(SEARCH_CHUNK)
        .enumerate()
        .map(|(c, own)| {
            let a = c * SEARCH_CHUNK;
            let b = a + own.len();
            let mut spill = [Candidate::NONE; RADIUS];
            for i in a..b {
                let ci = &active[i];
                for j in i + 1..(i + RADIUS + 1).min(m) {
                    let bj = if j < b {
                        own[j - a].metric
                    } else {
                        spill[j - b].metric
                    };
                    let lower = own[i - a].metric.max(bj);
                    let metric = ci.merged_metric(&active[j], c2, lower);
                    if metric > lower {
                        continue;
                    }
                    own[i - a].offer(
                        i,
                        Candidate {
                            metric,
                            partner: j as u32,
                        },
                    );
                    let to_i = Candidate {
                        metric,
                        partner: i as u32,
                    };
                    if j < b {
                        own[j - a].offer(j, to_i);
                    } else {
                        spill[j - b].offer(j, to_i);
                    }
                }
            }
            spill
        })
        .collect();
    for (c, spill) in spills.iter().enumerate() {
        let a = (c + 1) * SEARCH_CHUNK;
        for (k, s) in spill.iter().enumerate().take(m.saturating_sub(a)) {
            cands[a + k].offer(a + k, *s);
        }
    }
    cands.par_iter().map(|c| c.partner).collect_into_vec(best);
}

/// A hash of the unordered pair `{i, j}`, for deterministic symmetric tie-breaking.
#[inline]
fn pair_hash(i: usize, j: usize) -> u64 {
    let (a, b) = if i < j { (i, j) } else { (j, i) };
    key(0x5eed, a as u64, b as u64)
}

/// 30-bit Morton code of `p` inside `b`.
pub fn morton(p: Vec3, b: &Aabb) -> u32 {
    let ext = b.diagonal().max(Vec3::splat(1e-30));
    let q = ((p - b.min) / ext).clamp(Vec3::ZERO, Vec3::ONE) * 1023.0;
    let spread = |v: u32| {
        let mut x = v & 0x3ff;
        x = (x | (x << 16)) & 0x0300_00ff;
        x = (x | (x << 8)) & 0x0300_f00f;
        x = (x | (x << 4)) & 0x030c_30c3;
        (x | (x << 2)) & 0x0924_9249
    };
    (spread(q.x as u32) << 2) | (spread(q.y as u32) << 1) | spread(q.z as u32)
}

impl LightTree {
    pub fn build_omni(lights: &[OmniVpl], seed: u64) -> LightTree {
        let leaves = lights
            .par_iter()
            .map(|l| (l.position, Vec3::Z, std::f32::consts::PI, l.intensity))
            .collect::<Vec<_>>();
        Self::build(Kind::Omni, &leaves, 0.0, seed)
    }

    /// `scene_diagonal` is the paper's `c` for the cone term.
    pub fn build_oriented(lights: &[OrientedVpl], scene_diagonal: f32, seed: u64) -> LightTree {
        let leaves = lights
            .par_iter()
            .map(|l| (l.position, l.normal, 0.0, l.intensity))
            .collect::<Vec<_>>();
        Self::build(
            Kind::Oriented,
            &leaves,
            scene_diagonal * scene_diagonal,
            seed,
        )
    }

    pub fn build_directional(lights: &[DirectionalVpl], seed: u64) -> LightTree {
        let leaves = lights
            .par_iter()
            .map(|l| (l.direction, l.direction, 0.0, l.irradiance))
            .collect::<Vec<_>>();
        Self::build(Kind::Directional, &leaves, 0.0, seed)
    }

    /// Builds the tree over leaves `(position, cone axis, cone angle, intensity)`.
    fn build(kind: Kind, leaves: &[(Vec3, Vec3, f32, Rgb)], c2: f32, seed: u64) -> LightTree {
        let n = leaves.len();
        if n == 0 {
            return LightTree {
                kind,
                nodes: Vec::new(),
                root: None,
            };
        }
        let mut nodes = Vec::with_capacity(2 * n - 1);
        leaves
            .par_iter()
            .enumerate()
            .map(|(i, &(p, axis, angle, intensity))| LightNode {
                min: p,
                max: p,
                axis,
                cone_angle: angle,
                intensity,
                rep: i as u32,
                left: LightNode::NONE,
                right: LightNode::NONE,
            })
            .collect_into_vec(&mut nodes);
        nodes.reserve_exact(n - 1);
        let all = leaves
            .par_iter()
            .fold(|| Aabb::EMPTY, |b, l| b.union(&Aabb::from_point(l.0)))
            .reduce(|| Aabb::EMPTY, |a, b| a.union(&b));
        // Morton order of the leaves (ties by index, so the order is deterministic).
        let mut order: Vec<(u32, u32)> = leaves
            .par_iter()
            .enumerate()
            .map(|(i, l)| (morton(l.0, &all), i as u32))
            .collect();
        order.par_sort_unstable();
        // Clusters and their f64 intensity sums (the nodes store them rounded to f32) in
        // Morton order, gathered in one pass.
        let (mut active, mut sums): (Vec<Cluster>, Vec<DVec3>) = order
            .par_iter()
            .map(|&(_, i)| {
                let (p, axis, angle, intensity) = leaves[i as usize];
                let cluster = Cluster {
                    min: p.into(),
                    max: p.into(),
                    axis,
                    angle,
                    lum: f64::from(luminance(intensity).max(0.0)),
                    rep: i,
                    node: i,
                };
                (cluster, intensity.as_dvec3())
            })
            .unzip();
        drop(order);

        let mut best = Vec::with_capacity(n);
        let mut cands = Vec::with_capacity(n);
        let mut next = Vec::with_capacity(n / 2 + 1);
        let mut next_sums = Vec::with_capacity(n / 2 + 1);
        while active.len() > 1 {
            best_partners(&active, c2, &mut cands, &mut best);
            merge_round(
                &mut nodes,
                &active,
                &sums,
                &best,
                seed,
                &mut next,
                &mut next_sums,
            );
            std::mem::swap(&mut active, &mut next);
            std::mem::swap(&mut sums, &mut next_sums);
        }
        let root = active[0].node;
        LightTree {
            kind,
            nodes,
            root: Some(root),
        }
    }

    pub fn root_node(&self) -> Option<&LightNode> {
        self.root.map(|r| &self.nodes[r as usize])
    }
}

/// The three trees of a light set.
#[derive(Clone, Debug)]
pub struct LightTrees {
    pub omni: LightTree,
    pub oriented: LightTree,
    pub directional: LightTree,
}

impl LightTrees {
    pub fn build(set: &super::LightSet, scene_diagonal: f32, seed: u64) -> LightTrees {
        LightTrees {
            omni: LightTree::build_omni(&set.omni, seed),
            oriented: LightTree::build_oriented(&set.oriented, scene_diagonal, seed ^ 1),
            directional: LightTree::build_directional(&set.directional, seed ^ 2),
        }
    }
}

/// Light-tree bytes over `lights` leaves (a binary tree of `2n − 1` nodes), for memory
/// estimates.
pub fn light_tree_bytes(lights: u64) -> u64 {
    crate::util::memory::bytes::<LightNode>(lights.saturating_mul(2))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::keyed_rng;

    /// The chunked, once-per-pair partner search (with its box-term skip) finds the same
    /// partner as scanning every cluster's whole window with the full metric.
    #[test]
    fn best_partners_match_a_plain_window_scan() {
        let mut rng = keyed_rng(7, 8, 9);
        for (m, c2) in [
            (3 * SEARCH_CHUNK + 77, 4.0),
            (SEARCH_CHUNK + 3, 0.0),
            (5, 1.0),
        ] {
            let active: Vec<Cluster> = (0..m)
                .map(|i| {
                    // Runs of coincident clusters make ties, which the hash must break.
                    let p = if i % 5 < 2 {
                        Vec3::splat((i / 5) as f32 * 0.01)
                    } else {
                        Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32())
                    };
                    let e = Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) * 0.05;
                    let axis = crate::math::uniform_sphere(rng.next2());
                    Cluster {
                        min: (p - e).into(),
                        max: (p + e).into(),
                        axis,
                        angle: if i % 3 == 0 {
                            0.0
                        } else {
                            rng.next_f32() * 3.0
                        },
                        lum: if i % 5 < 2 {
                            1.0
                        } else {
                            f64::from(rng.next_f32())
                        },
                        rep: i as u32,
                        node: i as u32,
                    }
                })
                .collect();
            let (mut cands, mut best) = (Vec::new(), Vec::new());
            best_partners(&active, c2, &mut cands, &mut best);
            for (i, &got) in best.iter().enumerate() {
                let mut want = Candidate::NONE;
                for j in i.saturating_sub(RADIUS)..(i + RADIUS + 1).min(m) {
                    if j != i {
                        let (a, b) = (i.min(j), i.max(j));
                        let metric = active[a].merged_metric(&active[b], c2, f64::INFINITY);
                        want.offer(
                            i,
                            Candidate {
                                metric,
                                partner: j as u32,
                            },
                        );
                    }
                }
                assert_eq!(got, want.partner, "cluster {i} of {m}");
            }
        }
    }
}
