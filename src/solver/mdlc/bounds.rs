//! Upper bounds of a gather-cluster × light-cluster pair (Walter et al. 2006, §4.2):
//! `W_G · I_L · M_ub · G_ub`, visibility bounded by 1, where `W_G` is the gather
//! cluster's summed weight, `I_L` the light cluster's summed intensity (W/sr; directional
//! W/m²), `M_ub` the per-channel material bound of the gather cluster (1/sr) and
//! `G_ub = cos_x,ub · cos_l,ub / d²_min`:
//!
//! - `d²_min`: squared distance between the two boxes (0 when they touch or overlap, and
//!   the bound is then infinite unless the scene clamps `G`).
//! - `cos_x,ub`: the receiver cosine over normals in the gather cluster's cone and
//!   directions `y − x` in the box `[L.min − G.max, L.max − G.min]` — the Lightcuts box
//!   bound ([`cos_bound_box`]) widened by the cone's half-angle; 1 for clusters holding a
//!   point without a receiver cosine ([`GatherNode::NO_COSINE`]).
//! - `cos_l,ub` (oriented lights): the emitter cosine over normals in the light cone and
//!   directions `x − y` in the negated box, likewise.
//! - Directional lights: `W_G · E_L · M_ub · cos_x,ub` with the angle between the normal
//!   cone and the cone of incident directions reduced by both half-angles.
//!
//! Deviation from the paper: its material bound follows each BRDF's lobe over the pair's
//! directions; ours takes the maximum of each point's BRDF over all directions for gather
//! clusters (loose for sharp glossy lobes, which then refine to single gather points),
//! and single gather points use the Lightcuts bounds with the glossy lobe
//! ([`crate::solver::cut::bounds`]).

use super::gather_tree::GatherNode;
use crate::light::tree::LightNode;
use crate::math::Rgb;
use crate::solver::cut::bounds::{cos_bound_box, cos_bound_cone};
use std::f32::consts::PI;

/// Relative slack against f32 rounding (as in the Lightcuts bounds).
const SLACK: f32 = 1e-5;

/// `cos(max(0, θ − β))` from an upper bound `c = cos θ ∈ [0, 1]` and the half-angle `β`
/// (θ taken in `[0, π/2]`, which only loosens the bound when the true angle is larger).
#[inline]
fn widen(c: f32, beta: f32) -> f32 {
    if beta <= 0.0 {
        return c;
    }
    let (sb, cb) = beta.sin_cos();
    if c >= cb {
        return 1.0;
    }
    let s = (1.0 - c * c).max(0.0).sqrt();
    (c * cb + s * sb)
        .max(0.0)
        .mul_add(1.0 + SLACK, 2.0 * SLACK)
        .min(1.0)
}

/// Squared distance between the boxes `[a0, a1]` and `[b0, b1]` (0 when they meet).
#[inline]
pub fn box_distance_squared(a0: glam::Vec3, a1: glam::Vec3, b0: glam::Vec3, b1: glam::Vec3) -> f32 {
    (b0 - a1)
        .max(a0 - b1)
        .max(glam::Vec3::ZERO)
        .length_squared()
}

/// Bound (RGB) of the unshadowed contribution of every pair of a gather cluster and a
/// point-light cluster (omni when `oriented` is false); `clamp` bounds `G` as the shading
/// does (`f32::INFINITY` for none).
pub fn point_pair_bound(g: &GatherNode, l: &LightNode, oriented: bool, clamp: f32) -> Rgb {
    let strength = l.intensity * g.material * g.weight;
    if strength.max_element() <= 0.0 {
        return Rgb::ZERO;
    }
    // Directions from receivers to lights: y − x over the two boxes.
    let (lo, hi) = (l.min - g.max, l.max - g.min);
    let cos_x = if g.has_cosine() && g.cone_angle < PI {
        widen(cos_bound_box(g.axis, lo, hi).clamp(0.0, 1.0), g.cone_angle)
    } else {
        1.0
    };
    if cos_x <= 0.0 {
        return Rgb::ZERO;
    }
    let cos_l = if oriented && l.cone_angle < PI {
        widen(
            cos_bound_box(l.axis, -hi, -lo).clamp(0.0, 1.0),
            l.cone_angle,
        )
    } else {
        1.0
    };
    if cos_l <= 0.0 {
        return Rgb::ZERO;
    }
    let d2 = box_distance_squared(g.min, g.max, l.min, l.max);
    let geo = if d2 > 0.0 {
        (cos_x * cos_l / d2 * (1.0 + 4.0 * SLACK)).min(clamp)
    } else {
        clamp
    };
    if !geo.is_finite() {
        // Touching or overlapping boxes, unclamped: no finite bound (refine).
        return Rgb::splat(f32::INFINITY);
    }
    strength.max(Rgb::ZERO) * geo
}

/// Bound (RGB) of every pair of a gather cluster and a directional cluster (whose cone
/// holds the directions of travel; incident directions are their negatives).
pub fn directional_pair_bound(g: &GatherNode, l: &LightNode) -> Rgb {
    let strength = l.intensity * g.material * g.weight;
    if strength.max_element() <= 0.0 {
        return Rgb::ZERO;
    }
    let cos_x = if g.has_cosine() && g.cone_angle < PI {
        cos_bound_cone(g.axis, -l.axis, g.cone_angle + l.cone_angle)
    } else {
        1.0
    };
    strength.max(Rgb::ZERO) * cos_x
}
