//! Upper bounds of a light cluster's contribution (Walter et al. 2005, §4.2):
//! `I_C · M_ub · G_ub`, with visibility bounded by 1.
//!
//! The cosine bounds follow the paper: to bound `max cos∠(a, v)` over vectors `v` in a box,
//! the box's corners are expressed in a frame whose `z` is `a`, their bounding box taken,
//! and `z_max / sqrt(x²_min + y²_min + z²_max)` returned (`x²_min` is 0 when the
//! interval contains 0). Cones widen an angular bound by their half-angle.
//!
//! Volume gather points ([`GatherPoint::is_volume`], in a medium) have no receiver cosine:
//! its bound is 1, and the "BRDF" bound is the isotropic phase function `1/(4π)` (their
//! BSDF, [`GatherPoint::PHASE`]). Transmittance is bounded by `e^{−σt·d_min}` for a medium
//! filling all of space (`d_min` the distance to the cluster's box: every segment to it is
//! at least that long and wholly inside the medium) and by 1 otherwise (a box medium, or a
//! directional cluster) — Walter et al. 2006 (Multidimensional Lightcuts, §5) bound
//! the medium terms the same way.

use crate::gather::GatherPoint;
use crate::light::tree::LightNode;
use crate::math::{Basis, Rgb};
use crate::scene::Medium;
use glam::{Vec3, Vec3A};
use std::f32::consts::{FRAC_1_PI, FRAC_PI_2, PI};

/// Relative slack added to every cosine bound against f32 rounding.
const SLACK: f32 = 1e-5;

/// Upper bound of `a·v/|v|` over `v ∈ [lo, hi]` (`a` unit). Returns 1 when the box
/// contains the origin (the direction is then unconstrained).
#[inline]
pub fn cos_bound_box(a: Vec3, lo: Vec3, hi: Vec3) -> f32 {
    cos_bound_box_in(&Basis::from_normal(a), lo, hi)
}

/// [`cos_bound_box`] with the frame of `a` (`f.n = a`) already built. The box of the
/// rotated corners is the rotated centre ± the absolute rotation times the half-extent
/// (the same box as transforming all eight corners, at a quarter of the cost).
#[inline]
pub fn cos_bound_box_in(f: &Basis, lo: Vec3, hi: Vec3) -> f32 {
    let c = 0.5 * (lo + hi);
    let h = 0.5 * (hi - lo);
    let lc = f.to_local(c);
    let lh = Vec3::new(f.s.abs().dot(h), f.t.abs().dot(h), f.n.abs().dot(h)) * (1.0 + SLACK);
    let bmin = lc - lh;
    let bmax = lc + lh;
    if bmax.z <= 0.0 {
        // Every vector is at or below the plane ⟂ a; allow rounding at the plane.
        return if bmax.z > -SLACK * (bmax - bmin).length() {
            SLACK
        } else {
            0.0
        };
    }
    let sq_min = |l: f32, h: f32| {
        if l <= 0.0 && h >= 0.0 {
            0.0
        } else {
            l.abs().min(h.abs()).powi(2)
        }
    };
    let r2 = sq_min(bmin.x, bmax.x) + sq_min(bmin.y, bmax.y);
    let z = bmax.z;
    (z / (r2 + z * z).sqrt() * (1.0 + SLACK) + SLACK).min(1.0)
}

/// Upper bound of `a·w` over unit `w` in the cone `(axis, half-angle)`.
#[inline]
pub fn cos_bound_cone(a: Vec3, axis: Vec3, half_angle: f32) -> f32 {
    let ang = a.dot(axis).clamp(-1.0, 1.0).acos();
    widen(ang, half_angle)
}

/// `cos(max(0, angle − widen_by))`, 0 past a right angle, with slack.
#[inline]
fn widen(angle: f32, widen_by: f32) -> f32 {
    let t = angle - widen_by;
    if t <= 0.0 {
        1.0
    } else if t >= FRAC_PI_2 {
        // Rounding near the horizon: a hair of slack.
        if t < FRAC_PI_2 + SLACK {
            SLACK
        } else {
            0.0
        }
    } else {
        (t.cos() * (1.0 + SLACK) + SLACK).min(1.0)
    }
}

/// Upper bound of the cosine at the light (`−n_l·ω`) for oriented lights with normals in
/// the node's cone, over light positions in its box and the receiver at `x`.
pub fn emitter_cos_bound(node: &LightNode, x: Vec3) -> f32 {
    if node.cone_angle >= PI {
        return 1.0;
    }
    // Directions from the lights to x: x − y for y in the box.
    let c = cos_bound_box(node.axis, x - node.max, x - node.min).clamp(0.0, 1.0);
    let (sb, cb) = cone_sin_cos(node.cone_angle);
    widen_cos(c, cb, sb)
}

/// `(sin β, cos β)` of a cone's half-angle. Below 0.02 rad (the clusters of one flat
/// surface) it is `(β, 1 − β²/2)`, off by less than `β³/6 < 1.4·10⁻⁶`, well inside the
/// `2·10⁻⁵` that [`widen_cos`] adds, without a library call.
#[inline]
fn cone_sin_cos(beta: f32) -> (f32, f32) {
    if beta < 0.02 {
        (beta, 1.0 - 0.5 * beta * beta)
    } else {
        beta.sin_cos()
    }
}

/// `cos(max(0, θ − β))` from `c = cos θ` (θ in [0, π/2]) and `cos β`, `sin β`, without
/// inverse trigonometry: `cos(θ−β) = cosθ·cosβ + sinθ·sinβ`; 0 past a right angle.
#[inline]
fn widen_cos(c: f32, cb: f32, sb: f32) -> f32 {
    widen_cos_sc(c, (1.0 - c * c).max(0.0).sqrt(), cb, sb)
}

/// [`widen_cos`] with `s = sin θ` given.
#[inline]
fn widen_cos_sc(c: f32, s: f32, cb: f32, sb: f32) -> f32 {
    if c >= cb {
        return 1.0;
    }
    let v = c * cb + s * sb;
    if v <= -SLACK {
        0.0
    } else {
        (v.max(0.0) * (1.0 + SLACK) + 2.0 * SLACK).min(1.0)
    }
}

/// Per-gather-point data the bounds reuse: frames of the shading normal and of the
/// mirror direction (glossy materials only).
#[derive(Clone, Copy, Debug)]
pub struct BoundCtx {
    pub gp: GatherPoint,
    /// A volume gather point (receiver cosine bounded by 1).
    pub volume: bool,
    /// σt of a medium filling all of space (0: no medium, or a box medium, bound 1).
    pub sigma_t_free: f32,
    pub normal_frame: Basis,
    /// The gather point's position, its normal and the normal's absolute value, as SIMD
    /// vectors for the box bounds.
    x: Vec3A,
    n: Vec3A,
    n_abs: Vec3A,
    /// Mirror direction of `wo` about the normal, with its frame.
    pub mirror: Option<(Vec3, Basis)>,
}

impl BoundCtx {
    pub fn new(gp: &GatherPoint) -> BoundCtx {
        let n = gp.normal;
        let mirror = (gp.bsdf.ks != Rgb::ZERO).then(|| {
            let r = (2.0 * gp.wo.dot(n) * n - gp.wo).normalize_or(n);
            (r, Basis::from_normal(r))
        });
        BoundCtx {
            gp: *gp,
            volume: gp.is_volume(),
            sigma_t_free: 0.0,
            normal_frame: Basis::from_normal(n),
            x: gp.position.into(),
            n: n.into(),
            n_abs: n.abs().into(),
            mirror,
        }
    }
}

impl BoundCtx {
    /// The same context with the scene's medium's transmittance bound.
    pub fn with_medium(mut self, medium: Option<&Medium>) -> BoundCtx {
        self.sigma_t_free = match medium {
            Some(m) if m.region.is_none() => m.sigma_t,
            _ => 0.0,
        };
        self
    }
}

/// Upper bound of the BRDF over incident directions whose cosine to the mirror direction
/// is at most `cos_r(mirror, frame)` (Lambert + normalised Phong).
#[inline]
fn brdf_bound(b: &BoundCtx, cos_r: impl FnOnce(Vec3, &Basis) -> f32) -> Rgb {
    let bsdf = &b.gp.bsdf;
    let diffuse = bsdf.kd * FRAC_1_PI;
    let Some((r, fr)) = &b.mirror else {
        return diffuse;
    };
    let c = cos_r(*r, fr).clamp(0.0, 1.0);
    diffuse + bsdf.ks * ((bsdf.ns + 2.0) / (2.0 * PI) * c.powf(bsdf.ns))
}

/// Bound (RGB) of the unshadowed contribution of a point-light cluster (omni when
/// `oriented` is false): `I_C · f_ub · min(clamp, cos_x,ub · cos_l,ub / d²_min)`.
/// Infinite when the receiver is inside or on the box and nothing else limits it.
///
/// The two geometric cosines use the cheap form of the paper's box bound: for a unit
/// axis `a` and vectors `v` in a box, `a·v ≤ a·c + |a|·h` (box centre `c`, half-extent `h`)
/// and `|v| ≥ d_min`, so `cos∠(a, v) ≤ (a·c + |a|·h) / d_min`. `d_min` is needed for the
/// `1/d²` factor anyway, so each cosine costs two dot products instead of a rotation of
/// the box into the frame of `a` (the glossy lobe keeps the rotated-box form, which is
/// tighter when the box is wide in the tangent directions).
pub fn point_cluster_bound(node: &LightNode, b: &BoundCtx, oriented: bool, clamp: f32) -> Rgb {
    // SIMD vectors for the box arithmetic. The scalar minima below are plain compares;
    // they agree with `f32::min` even for a NaN operand, since the other one (1 or the
    // clamp) never is.
    let lo = Vec3A::from(node.min);
    let hi = Vec3A::from(node.max);
    let c = 0.5 * (lo + hi) - b.x;
    let h = 0.5 * (hi - lo);
    let slack_c = SLACK * c.abs().max_element();
    // max n·(y − x) over the box, with slack for rounding (volume points: no cosine).
    let zx = b.n.dot(c) + b.n_abs.dot(h) * (1.0 + SLACK) + slack_c;
    if zx <= 0.0 && !b.volume {
        return Rgb::ZERO;
    }
    let d2 = (lo - b.x).max(b.x - hi).max(Vec3A::ZERO).length_squared();
    let cone = oriented && node.cone_angle < PI;
    let g = if d2 > 0.0 {
        // 1/d and 1/d² from a square root and a division that run side by side (the
        // bound is a chain of latencies more than of instructions).
        let d = d2.sqrt();
        let inv_d2 = d2.recip();
        let inv_d = d * inv_d2;
        let cos_x = if b.volume {
            1.0
        } else {
            below_one(zx * inv_d * (1.0 + SLACK))
        };
        let cos_l = if cone {
            // max a·(x − y) over the box, then widened by the cone's half-angle. The sine
            // is √(d² − z²)/d, whose root does not wait for the cosine.
            let a = Vec3A::from(node.axis);
            let zl = -a.dot(c) + a.abs().dot(h) * (1.0 + SLACK) + slack_c;
            let (sb, cb) = cone_sin_cos(node.cone_angle);
            if zl > 0.0 {
                let zs = zl * (1.0 + SLACK);
                let sl = below_one((d2 - zs * zs).max(0.0).sqrt() * inv_d);
                widen_cos_sc(below_one(zs * inv_d), sl, cb, sb)
            } else {
                widen_cos_sc(0.0, 1.0, cb, sb)
            }
        } else {
            1.0
        };
        if cos_l <= 0.0 {
            return Rgb::ZERO;
        }
        let g = cos_x * cos_l * inv_d2;
        let g = if g < clamp { g } else { clamp };
        if b.sigma_t_free > 0.0 {
            // Every segment to the box is at least d_min long, all of it in the medium.
            g * (-b.sigma_t_free * d * (1.0 - SLACK)).exp()
        } else {
            g
        }
    } else {
        clamp
    };
    if g <= 0.0 || node.intensity.max_element() <= 0.0 {
        return Rgb::ZERO;
    }
    if !g.is_finite() {
        // Receiver inside the box, unclamped: no finite bound (the cut must refine).
        return Rgb::splat(f32::INFINITY);
    }
    let f = brdf_bound(b, |_, fr| {
        cos_bound_box_in(fr, Vec3::from(c - h), Vec3::from(c + h))
    });
    node.intensity * f * g
}

/// `min(v, 1)` as one compare (1 for a NaN `v`, as `f32::min` gives).
#[inline]
fn below_one(v: f32) -> f32 {
    if v < 1.0 {
        v
    } else {
        1.0
    }
}

/// Bound (RGB) of a directional cluster: `E_C · f_ub · cos_x,ub` over its cone of
/// directions of travel (incident directions are their negatives).
pub fn directional_cluster_bound(node: &LightNode, b: &BoundCtx) -> Rgb {
    let cos_x = if b.volume {
        1.0
    } else {
        cos_bound_cone(b.gp.normal, -node.axis, node.cone_angle)
    };
    if cos_x <= 0.0 {
        return Rgb::ZERO;
    }
    let f = brdf_bound(b, |r, _| cos_bound_cone(r, -node.axis, node.cone_angle));
    node.intensity * f * cos_x
}

#[cfg(test)]
mod tests {
    use super::{cone_sin_cos, widen_cos};

    /// With the small-angle sine and cosine, the widened cosine still bounds the true
    /// `cos(max(0, θ − β))` (in f64), over half-angles up to the cut-over and the whole
    /// range of `cos θ`.
    #[test]
    fn small_cone_sin_cos_keeps_the_widened_bound() {
        let mut checks = 0;
        for i in 0..2000 {
            let beta = 0.02 * i as f32 / 2000.0;
            let (sa, ca) = cone_sin_cos(beta);
            let (se, ce) = beta.sin_cos();
            assert!((sa - se).abs() < 2e-6 && (ca - ce).abs() < 2e-6, "{beta}");
            for j in 0..=1000 {
                let c = j as f32 / 1000.0;
                let theta = f64::from(c).acos();
                let truth = (theta - f64::from(beta)).max(0.0).cos();
                let fast = widen_cos(c, ca, sa);
                assert!(
                    f64::from(fast) >= truth,
                    "beta {beta} cos {c}: {fast} < {truth}"
                );
                checks += 1;
            }
        }
        assert!(checks > 2_000_000);
        // Past the cut-over it is the library's.
        assert_eq!(cone_sin_cos(0.5), 0.5f32.sin_cos());
    }
}
