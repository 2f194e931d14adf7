//! Importance-driven VPL distribution by rejection: Georgiev & Slusallek, "Simple and
//! Robust Iterative Importance Sampling of Virtual Point Lights", Eurographics 2010 (short
//! paper).
//!
//! Each candidate VPL from the light paths is weighed by its estimated contribution to
//! the image, `Φ_i`: the luminance it sends, with visibility, to a few *probe* gather
//! points seen through random pixels of the camera. It is accepted with probability
//! `p_i = min(1, Φ_i/Φ_target + ε)` and an accepted VPL's intensity is divided by `p_i`,
//! so the expected contribution of every candidate is unchanged (the estimator stays
//! unbiased) while VPLs the camera cannot see — behind the blinds, in another room — are
//! mostly dropped. `ε` keeps every candidate's probability positive. `Φ_target` is the
//! mean `Φ` of the first chunk of candidates (the paper's average-contribution target),
//! so about `E[min(1, Φ/Φ̄ + ε)]` of the candidates survive; the stats report the rate.
//!
//! Decisions use the keyed stream `(seed, VPL_IMPORTANCE, candidate index)` in path order,
//! so the set is the same for any thread count.

use super::OrientedVpl;
use crate::light::shading::ShadeCtx;
use crate::math::{domain, keyed_rng, luminance};
use crate::scene::Scene;
use crate::visibility::{Ray, Visibility};
use rayon::prelude::*;

/// Probability floor `ε` added to every candidate's acceptance probability.
pub const EPSILON: f32 = 0.05;
/// Probe gather points the contributions are estimated at.
pub const PROBES: usize = 256;

/// Probe gather points: camera rays through `n` random pixel positions (keyed by `seed`),
/// those that hit a surface.
pub fn probes(scene: &Scene, vis: &dyn Visibility, n: usize, seed: u64) -> Vec<ShadeCtx> {
    let cam = &scene.camera;
    let eps = scene.ray_epsilon();
    (0..n as u64)
        .filter_map(|i| {
            let mut rng = keyed_rng(seed, domain::VPL_IMPORTANCE, u64::MAX - i);
            let [u, v] = rng.next2();
            let ray = cam.ray(u * cam.width as f32, v * cam.height as f32);
            let mut le = crate::math::Rgb::ZERO;
            crate::gather::shade_primary(scene, vis, &ray, 1.0, &mut le, &mut rng).map(|gp| {
                ShadeCtx::new(gp, eps, scene.vpl.clamp).with_medium(scene.medium.as_ref())
            })
        })
        .collect()
}

/// `Φ_i` of each VPL: the luminance of its contribution, with visibility, summed over
/// the probes. Shadow rays go one batch per VPL.
pub fn contributions(vpls: &[OrientedVpl], probes: &[ShadeCtx], vis: &dyn Visibility) -> Vec<f32> {
    vpls.par_iter()
        .map_init(
            || (Vec::<Ray>::new(), Vec::<f32>::new(), Vec::<bool>::new()),
            |(rays, vals, occ), v| {
                rays.clear();
                vals.clear();
                let mut sum = 0.0f32;
                for p in probes {
                    let c = luminance(p.oriented(v));
                    if c <= 0.0 {
                        continue;
                    }
                    match p.segment_to(v.position) {
                        Some(r) => {
                            rays.push(r);
                            vals.push(c);
                        }
                        None => sum += c,
                    }
                }
                occ.clear();
                occ.resize(rays.len(), false);
                if !rays.is_empty() {
                    vis.occluded_batch(rays, occ);
                }
                sum + vals
                    .iter()
                    .zip(occ.iter())
                    .filter(|(_, &o)| !o)
                    .map(|(c, _)| c)
                    .sum::<f32>()
            },
        )
        .collect()
}

/// Running state of the rejection pass over the candidates, in path order.
pub struct Rejection {
    pub seed: u64,
    /// `Φ_target`, fixed from the first chunk.
    pub target: Option<f32>,
    pub candidates: u64,
    pub accepted: u64,
}

impl Rejection {
    pub fn new(seed: u64) -> Self {
        Rejection {
            seed,
            target: None,
            candidates: 0,
            accepted: 0,
        }
    }

    /// Decides the next candidate with contribution `phi`: `Some(p)` (divide its
    /// intensity by `p`) when accepted.
    pub fn decide(&mut self, phi: f32) -> Option<f32> {
        let i = self.candidates;
        self.candidates += 1;
        let t = self.target.unwrap_or(0.0);
        let p = if t > 0.0 {
            (phi / t + EPSILON).min(1.0)
        } else {
            1.0
        };
        let u = keyed_rng(self.seed, domain::VPL_IMPORTANCE, i).next_f32();
        (u < p).then(|| {
            self.accepted += 1;
            p
        })
    }
}
