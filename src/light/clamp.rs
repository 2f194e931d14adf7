//! What clamping the geometric term costs: the light the clamp removes from the image,
//! measured at the image's own gather points, with visibility.
//!
//! Clamping `cosθ_l·cosθ_x/d²` at `c` (`[vpl] clamp`) removes the bright splotches next
//! to VPLs at the price of a bias: energy is lost wherever a VPL is closer than `1/√c`
//! (both cosines are at most 1, so `G ≤ 1/d²`; an omni VPL's `cosθ_x/d²` and a volume
//! point's terms obey the same bound). The loss is a heavy-tailed quantity: a handful of
//! (gather point, VPL) pairs a few millimetres apart, in corners and contact regions,
//! remove most of it, each by orders of magnitude more than the clamp keeps. A few
//! hundred probe points almost never meet them, so the report evaluates every gather
//! point of the rendered region, or an even stride of them when the pairs near them would
//! be too many to visit, against every VPL within `1/√c` (found through a uniform grid of
//! that cell size). A pair the clamp limits is checked for visibility (one
//! shadow-ray batch per chunk of points), so what is reported is what the clamp took from
//! a brute-force render of the same gather points; the fraction is taken against the
//! rendered image ([`ClampReport::finish`]).

use super::LightSet;
use crate::film::region::Region;
use crate::film::Film;
use crate::gather::{GatherBuffer, GatherPoint};
use crate::light::shading::ShadeCtx;
use crate::math::luminance;
use crate::scene::Scene;
use crate::visibility::{Ray, Visibility};
use glam::Vec3;
use rayon::prelude::*;
use std::collections::HashMap;

/// (gather point, VPL) pairs the report visits at most; beyond, it takes an even stride of
/// the gather points (about a second on two cores).
pub const MAX_PAIRS: u64 = 1 << 28;

/// Gather points per work item (fixed, so the sums do not depend on the thread count).
const CHUNK: usize = 1024;

/// The report in the stats JSON under `clamping`.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct ClampReport {
    pub clamp: f32,
    /// Gather points evaluated, and the stride they were taken at (1 = all of them).
    pub gather_points: usize,
    pub stride: usize,
    /// (gather point, light) pairs within `1/√c` of each other that were examined (VPLs
    /// and spot lights; directional lights are never clamped).
    pub pairs: u64,
    /// Of those, how many the clamp limited and were visible.
    pub clamped: u64,
    /// Luminance the clamp removed, per pixel of the region (in the image's units).
    pub removed_luminance_per_pixel: f64,
    /// Removed luminance over the luminance the image would have without the clamp:
    /// `removed / (rendered + removed)`; the render's own mean luminance is the
    /// denominator's first term (Rec. 709 luminance of its mean colour). `NaN` until
    /// [`ClampReport::finish`].
    pub energy_removed_fraction: f64,
}

impl ClampReport {
    /// Sets [`Self::energy_removed_fraction`] from `rendered`, the clamped render of the
    /// same region.
    pub fn finish(&mut self, rendered: &Film) {
        let m = rendered.mean();
        let r = self.removed_luminance_per_pixel;
        let total = 0.2126 * m.x + 0.7152 * m.y + 0.0722 * m.z + r;
        self.energy_removed_fraction = if total > 0.0 { r / total } else { 0.0 };
    }
}

/// VPL indices (omni first, then oriented) bucketed by grid cell.
struct Grid {
    cell: f32,
    cells: HashMap<[i32; 3], Vec<u32>>,
}

impl Grid {
    fn key(&self, p: Vec3) -> [i32; 3] {
        let q = (p / self.cell).floor();
        // Far-off points saturate to the outermost cells; distances are checked exactly.
        [q.x as i32, q.y as i32, q.z as i32]
    }

    /// Calls `f` with every bucket of the 27 cells around `p`.
    fn around(&self, p: Vec3, mut f: impl FnMut(&[u32])) {
        let [x, y, z] = self.key(p);
        for dz in -1..=1 {
            for dy in -1..=1 {
                for dx in -1..=1 {
                    let k = [
                        x.saturating_add(dx),
                        y.saturating_add(dy),
                        z.saturating_add(dz),
                    ];
                    if let Some(v) = self.cells.get(&k) {
                        f(v);
                    }
                }
            }
        }
    }
}

/// Measures the clamp's effect on `set` at the gather points of `gather` in `region`
/// (all of them for `None`); `None` when the scene does not clamp. Call
/// [`ClampReport::finish`] with the rendered image to get the fraction.
pub fn report(
    scene: &Scene,
    vis: &dyn Visibility,
    set: &LightSet,
    gather: &GatherBuffer,
    region: Option<Region>,
) -> Option<ClampReport> {
    let clamp = scene.vpl.clamp?;
    let reach = clamp.sqrt().recip();
    // Omni VPLs, then oriented ones, then the spot lights (whose direct light is
    // clamped as an omni light's, [`crate::light::spot::towards`]).
    let positions: Vec<Vec3> = set
        .omni
        .iter()
        .map(|l| l.position)
        .chain(set.oriented.iter().map(|l| l.position))
        .chain(scene.spot_lights().iter().map(|l| l.position))
        .collect();
    let mut grid = Grid {
        cell: reach,
        cells: HashMap::new(),
    };
    for (i, &p) in positions.iter().enumerate() {
        let k = grid.key(p);
        grid.cells.entry(k).or_default().push(i as u32);
    }
    // The region's gather points, in pixel order.
    let (pixels, points): (usize, Vec<&GatherPoint>) = match region {
        None => (gather.pixels(), gather.points.iter().collect()),
        Some(r) => {
            let pts = (0..gather.pixels())
                .filter(|&p| r.contains_index(p, gather.width))
                .flat_map(|p| gather.pixel_points(p))
                .collect();
            (r.width() * r.height(), pts)
        }
    };
    // Candidate pairs, to choose the stride.
    let candidates: u64 = points
        .par_iter()
        .map(|g| {
            let mut n = 0u64;
            grid.around(g.position, |v| n += v.len() as u64);
            n
        })
        .sum();
    let stride = candidates.div_ceil(MAX_PAIRS).max(1) as usize;
    let chosen: Vec<&GatherPoint> = points.iter().copied().step_by(stride).collect();
    let eps = scene.ray_epsilon();
    let (omni, oriented) = (set.omni.len(), set.omni.len() + set.oriented.len());
    let medium = scene.medium.as_ref();
    let sums: Vec<(u64, u64, f64)> = chosen
        .par_chunks(CHUNK)
        .map(|chunk| {
            let mut rays: Vec<Ray> = Vec::new();
            let mut removed: Vec<f32> = Vec::new();
            let (mut pairs, mut clamped_n, mut sum) = (0u64, 0u64, 0.0f64);
            for g in chunk {
                let free = ShadeCtx::new(**g, eps, None).with_medium(medium);
                let clamped = ShadeCtx::new(**g, eps, Some(clamp)).with_medium(medium);
                grid.around(g.position, |v| {
                    for &i in v {
                        let i = i as usize;
                        let y = positions[i];
                        if (y - g.position).length_squared() >= reach * reach {
                            continue;
                        }
                        pairs += 1;
                        let (lf, lc) = if i < omni {
                            let l = &set.omni[i];
                            (luminance(free.omni(l)), luminance(clamped.omni(l)))
                        } else if i < oriented {
                            let l = &set.oriented[i - omni];
                            (luminance(free.oriented(l)), luminance(clamped.oriented(l)))
                        } else {
                            let l = super::spot::towards(
                                &scene.spot_lights()[i - oriented],
                                g.position,
                            );
                            (luminance(free.omni(&l)), luminance(clamped.omni(&l)))
                        };
                        if lc >= lf {
                            continue;
                        }
                        let w = (lf - lc) * g.weight;
                        match free.segment_to(y) {
                            Some(r) => {
                                rays.push(r);
                                removed.push(w);
                            }
                            // Closer than the ray offsets: visible, as the solvers count it.
                            None => {
                                clamped_n += 1;
                                sum += f64::from(w);
                            }
                        }
                    }
                });
            }
            let mut occluded = vec![false; rays.len()];
            vis.occluded_batch(&rays, &mut occluded);
            for (&w, &o) in removed.iter().zip(&occluded) {
                if !o {
                    clamped_n += 1;
                    sum += f64::from(w);
                }
            }
            (pairs, clamped_n, sum)
        })
        .collect();
    let (pairs, clamped_n, removed) = sums.iter().fold((0u64, 0u64, 0.0f64), |a, b| {
        (a.0 + b.0, a.1 + b.1, a.2 + b.2)
    });
    Some(ClampReport {
        clamp,
        gather_points: chosen.len(),
        stride,
        pairs,
        clamped: clamped_n,
        removed_luminance_per_pixel: removed * stride as f64 / pixels.max(1) as f64,
        energy_removed_fraction: f64::NAN,
    })
}
