//! The per-pixel gather tree of Multidimensional Lightcuts (Walter et al. 2006, §4.1):
//! a binary tree over one pixel's gather points, whatever dimensions produced them
//! (pixel jitter, lens, time; volume points later).
//!
//! Build: top-down median split (not the paper's agglomerative build — a pixel holds
//! at most a few hundred points and the split is `O(n log² n)` with no pairwise search).
//! A node splits at the median of the largest extent of a 6-D box: the three position
//! extents and the three normal-component extents scaled by the pixel's position
//! diagonal (so a pixel straddling an edge splits by orientation first, as the cone term
//! of the light-tree metric does; the paper's `c` is the scene diagonal, ours the
//! pixel's, since all of a pixel's points are local). Ties break by point index, so the
//! tree is a pure function of the pixel's points.
//!
//! Each node keeps its position box, normal cone (axis, half-angle; the flag
//! [`GatherNode::NO_COSINE`] marks clusters holding a point without a receiver cosine,
//! e.g. a volume point, whose bounds then take the cosine as 1), a per-channel material
//! bound (maximum of [`crate::scene::Bsdf::max_value`] over its points), its summed
//! weight, and a representative point chosen between its children's representatives with
//! probability proportional to their summed weights — so every point represents the root
//! with probability ∝ its weight, and one child always shares its parent's
//! representative (refining the gather side then costs one shadow ray, as in Lightcuts).

use crate::gather::GatherPoint;
use crate::light::tree::merge_cones;
use crate::math::{domain, key, Rgb};
use glam::Vec3;
use std::f32::consts::PI;

/// A gather-tree node (72 bytes). Leaves have `left == NONE`; `rep` indexes the block's
/// gather-point array.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GatherNode {
    pub min: Vec3,
    pub max: Vec3,
    /// Unit axis of the cone of shading normals.
    pub axis: Vec3,
    /// Half-angle of the normal cone, radians in `[0, π]`.
    pub cone_angle: f32,
    /// Per-channel upper bound of the BRDF over the cluster's points (1/sr).
    pub material: Rgb,
    /// Summed pixel weight of the cluster's points.
    pub weight: f32,
    pub rep: u32,
    pub left: u32,
    pub right: u32,
    /// Bit flags ([`GatherNode::NO_COSINE`]).
    pub flags: u32,
}

const _: () = assert!(std::mem::size_of::<GatherNode>() == 72);

impl GatherNode {
    pub const NONE: u32 = u32::MAX;
    /// Some point of the cluster has no receiver cosine (bounds use 1).
    pub const NO_COSINE: u32 = 1;

    #[inline]
    pub fn is_leaf(&self) -> bool {
        self.left == Self::NONE
    }

    #[inline]
    pub fn has_cosine(&self) -> bool {
        self.flags & Self::NO_COSINE == 0
    }

    /// Length of the position box's diagonal.
    #[inline]
    pub fn diagonal(&self) -> f32 {
        (self.max - self.min).length()
    }

    fn leaf(gp: &GatherPoint, index: u32) -> GatherNode {
        // A volume point (no normal) has no receiver cosine: an all-round cone, and the
        // flag makes the bounds take the cosine as 1. Its "BSDF" is the phase function.
        let volume = gp.is_volume();
        GatherNode {
            min: gp.position,
            max: gp.position,
            axis: if volume { Vec3::Z } else { gp.normal },
            cone_angle: if volume { PI } else { 0.0 },
            material: gp.bsdf.max_value(),
            weight: gp.weight,
            rep: index,
            left: Self::NONE,
            right: Self::NONE,
            flags: if volume { Self::NO_COSINE } else { 0 },
        }
    }
}

/// Builds the gather tree of one pixel's points (`points`, whose first element has index
/// `base` in the block's point array) into `nodes`, using `idx` as scratch; returns the
/// root's index in `nodes`, or `None` for a pixel without points. `pixel` and `seed` key
/// the representative choices (stream `(seed, MDLC, pixel·2²⁴ + node)`).
pub fn build(
    points: &[GatherPoint],
    base: u32,
    pixel: u64,
    seed: u64,
    nodes: &mut Vec<GatherNode>,
    idx: &mut Vec<u32>,
) -> Option<u32> {
    if points.is_empty() {
        return None;
    }
    idx.clear();
    idx.extend(0..points.len() as u32);
    let mut lo = Vec3::splat(f32::INFINITY);
    let mut hi = Vec3::splat(f32::NEG_INFINITY);
    for p in points {
        lo = lo.min(p.position);
        hi = hi.max(p.position);
    }
    let scale = (hi - lo).length();
    let scale = if scale > 0.0 && scale.is_finite() {
        scale
    } else {
        1.0
    };
    let b = Builder {
        points,
        base,
        pixel,
        seed,
        first: nodes.len() as u32,
        scale,
    };
    Some(b.split(nodes, idx))
}

struct Builder<'a> {
    points: &'a [GatherPoint],
    base: u32,
    pixel: u64,
    seed: u64,
    /// Index of the pixel's first node (node ids in the RNG key are relative to it).
    first: u32,
    scale: f32,
}

impl Builder<'_> {
    /// Coordinate `axis` (0–2 position, 3–5 scaled normal) of point `i`.
    #[inline]
    fn coord(&self, i: u32, axis: usize) -> f32 {
        let p = &self.points[i as usize];
        if axis < 3 {
            p.position[axis]
        } else {
            p.normal[axis - 3] * self.scale
        }
    }

    fn split(&self, nodes: &mut Vec<GatherNode>, idx: &mut [u32]) -> u32 {
        if idx.len() == 1 {
            let i = idx[0];
            nodes.push(GatherNode::leaf(&self.points[i as usize], self.base + i));
            return (nodes.len() - 1) as u32;
        }
        // The largest extent of the 6-D box.
        let mut lo = [f32::INFINITY; 6];
        let mut hi = [f32::NEG_INFINITY; 6];
        for &i in idx.iter() {
            for a in 0..6 {
                let c = self.coord(i, a);
                lo[a] = lo[a].min(c);
                hi[a] = hi[a].max(c);
            }
        }
        let mut axis = 0;
        for a in 1..6 {
            if hi[a] - lo[a] > hi[axis] - lo[axis] {
                axis = a;
            }
        }
        let mid = idx.len() / 2;
        idx.select_nth_unstable_by(mid, |&a, &b| {
            self.coord(a, axis)
                .total_cmp(&self.coord(b, axis))
                .then(a.cmp(&b))
        });
        let (left, right) = idx.split_at_mut(mid);
        let l = self.split(nodes, left);
        let r = self.split(nodes, right);
        self.join(nodes, l, r)
    }

    fn join(&self, nodes: &mut Vec<GatherNode>, l: u32, r: u32) -> u32 {
        let (a, b) = (nodes[l as usize], nodes[r as usize]);
        let id = nodes.len() as u32;
        let (axis, cone_angle) = if a.cone_angle >= PI || b.cone_angle >= PI {
            (a.axis, PI)
        } else {
            merge_cones(a.axis, a.cone_angle, b.axis, b.cone_angle)
        };
        let weight = a.weight + b.weight;
        // Representative ∝ summed weight (uniform when both weigh nothing).
        let u = (key(
            self.seed,
            domain::MDLC,
            (self.pixel << 24) | u64::from(id - self.first),
        ) >> 11) as f64
            * (1.0 / (1u64 << 53) as f64);
        let total = f64::from(a.weight) + f64::from(b.weight);
        let rep = if total <= 0.0 {
            if u < 0.5 {
                a.rep
            } else {
                b.rep
            }
        } else if u * total < f64::from(a.weight) {
            a.rep
        } else {
            b.rep
        };
        nodes.push(GatherNode {
            min: a.min.min(b.min),
            max: a.max.max(b.max),
            axis,
            cone_angle,
            material: a.material.max(b.material),
            weight,
            rep,
            left: l,
            right: r,
            flags: a.flags | b.flags,
        });
        id
    }
}
