//! What clamping the geometric term costs: the share of VPL contributions that hit the
//! clamp and the share of energy it removes, estimated at probe gather points.
//!
//! Clamping `cosθ_l·cosθ_x/d²` at `c` (`[vpl] clamp`) removes the bright splotches next
//! to VPLs at the price of a bias: energy is lost wherever a VPL is closer than about
//! `1/√c` (corners, contact regions). The report below measures that loss on the actual
//! VPL set: at [`super::importance::PROBES`] probe points seen through random pixels,
//! against every VPL (at most [`MAX_LIGHTS`], evenly strided), unshadowed.

use super::importance;
use super::LightSet;
use crate::light::shading::ShadeCtx;
use crate::math::luminance;
use crate::scene::Scene;
use crate::visibility::Visibility;
use rayon::prelude::*;

/// VPLs visited per probe at most (a stride keeps the estimate cheap for 10⁶ VPLs).
pub const MAX_LIGHTS: usize = 200_000;

/// The estimate reported in the stats JSON under `clamping`.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct ClampReport {
    pub clamp: f32,
    pub probes: usize,
    /// Non-zero (probe, VPL) contributions examined.
    pub contributions: u64,
    /// Of those, how many the clamp limited.
    pub clamped: u64,
    pub clamped_fraction: f64,
    /// Luminance removed by the clamp / luminance without it (unshadowed, at the probes).
    pub energy_removed_fraction: f64,
}

/// Estimates the clamp's effect on `set` in `scene`; `None` without a clamp.
pub fn report(scene: &Scene, vis: &dyn Visibility, set: &LightSet) -> Option<ClampReport> {
    let clamp = scene.vpl.clamp?;
    let probes = importance::probes(scene, vis, importance::PROBES, scene.vpl.seed ^ 0x5eed);
    let n = set.omni.len() + set.oriented.len();
    let stride = n.div_ceil(MAX_LIGHTS).max(1);
    let eps = scene.ray_epsilon();
    let (count, clamped, with, without) = probes
        .par_iter()
        .map(|p| {
            let free = ShadeCtx::new(p.gp, eps, None).with_medium(scene.medium.as_ref());
            let (mut c, mut k, mut a, mut b) = (0u64, 0u64, 0.0f64, 0.0f64);
            let mut add = |lc: f32, lf: f32| {
                if lf > 0.0 {
                    c += 1;
                    k += u64::from(lc < lf);
                    a += f64::from(lc);
                    b += f64::from(lf);
                }
            };
            for l in set.omni.iter().step_by(stride) {
                add(luminance(p.omni(l)), luminance(free.omni(l)));
            }
            for l in set.oriented.iter().step_by(stride) {
                add(luminance(p.oriented(l)), luminance(free.oriented(l)));
            }
            (c, k, a, b)
        })
        .reduce(
            || (0, 0, 0.0, 0.0),
            |x, y| (x.0 + y.0, x.1 + y.1, x.2 + y.2, x.3 + y.3),
        );
    Some(ClampReport {
        clamp,
        probes: probes.len(),
        contributions: count,
        clamped,
        clamped_fraction: if count > 0 {
            clamped as f64 / count as f64
        } else {
            0.0
        },
        energy_removed_fraction: if without > 0.0 {
            1.0 - with / without
        } else {
            0.0
        },
    })
}
