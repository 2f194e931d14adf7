//! Perfectly specular surfaces: smooth conductors and dielectrics.
//!
//! Their BSDFs are Dirac deltas, which no point light can reach, so the many-light methods
//! handle them as the Lightcuts paper does (Walter et al. 2005): camera rays follow
//! the chain of specular reflections and refractions (Fresnel-weighted, at most
//! [`MAX_DEPTH`] bounces) to the first non-specular surface, where the gather point is made,
//! and light paths pass through them when VPLs are generated (Keller 1997), so light
//! refracted or reflected by them arrives as VPLs on the surfaces beyond. Shadow rays are
//! blocked by every surface, glass included: light through glass is carried by the VPLs
//! whose paths went through it, never counted twice.
//!
//! Fresnel: exact unpolarised reflectance for dielectrics; Schlick's approximation from
//! the normal-incidence reflectance for conductors. A thin dielectric (pbrt-v4's
//! `thindielectric`) transmits straight through with the reflectance summed over its
//! internal reflections, `R + T²R/(1 − R²)`.

use crate::math::Rgb;
use crate::visibility::Ray;
use glam::Vec3;

/// Specular bounces a path may take before it is ended.
pub const MAX_DEPTH: u32 = 8;

/// A perfectly specular surface.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Specular {
    /// A smooth conductor: mirror reflection, Fresnel from the normal-incidence
    /// reflectance `f0` (Schlick 1994).
    Mirror { f0: Rgb },
    /// A smooth dielectric of index `eta` relative to the side the winding normal points
    /// to; `thin`: a thin sheet (refraction passes straight through).
    Glass { eta: f32, thin: bool },
}

/// One outgoing branch of a specular scattering.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lobe {
    /// Unit direction of the outgoing ray.
    pub dir: Vec3,
    /// Its weight: the Fresnel term (over the branch's probability when one was chosen),
    /// with the `1/η²` radiance scaling on refraction for camera paths.
    pub weight: Rgb,
    /// True for the refracted (transmitted) branch.
    pub transmitted: bool,
}

impl Lobe {
    /// The ray leaving `p` along this branch, nudged `eps` off the surface (geometric
    /// normal `ng`) on the side it leaves by.
    #[inline]
    pub fn ray_from(&self, p: Vec3, ng: Vec3, eps: f32, time: f32) -> Ray {
        let side = if self.dir.dot(ng) > 0.0 { ng } else { -ng };
        Ray {
            origin: p + side * eps,
            tnear: 0.0,
            dir: self.dir,
            tfar: f32::INFINITY,
            time,
        }
    }
}

/// Whose paths scatter: camera paths carry radiance (refraction scales it by `1/η²`), light
/// paths carry flux (no scaling). Veach 1997, §5.2.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Transport {
    Radiance,
    Flux,
}

/// Unpolarised Fresnel reflectance of a dielectric interface for a ray arriving at
/// `cos_i` (> 0) from the side of relative index `eta` = n_transmitted / n_incident, and
/// the cosine of the refracted ray (`None` under total internal reflection).
pub fn fresnel_dielectric(cos_i: f32, eta: f32) -> (f32, Option<f32>) {
    let cos_i = cos_i.clamp(0.0, 1.0);
    let sin2_t = (1.0 - cos_i * cos_i) / (eta * eta);
    if sin2_t >= 1.0 {
        return (1.0, None);
    }
    let cos_t = (1.0 - sin2_t).sqrt();
    let r_par = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
    let r_perp = (cos_i - eta * cos_t) / (cos_i + eta * cos_t);
    (0.5 * (r_par * r_par + r_perp * r_perp), Some(cos_t))
}

impl Specular {
    /// True when the surface has two branches (reflection and refraction).
    pub fn branches(&self) -> bool {
        matches!(self, Specular::Glass { .. })
    }

    /// One branch for a path that does not split: [`Specular::scatter`] choosing by the
    /// Fresnel probability, `u` drawn only where there are two branches.
    pub fn sample(
        &self,
        d: Vec3,
        n: Vec3,
        ng: Vec3,
        u: impl FnOnce() -> f32,
        transport: Transport,
    ) -> Option<Lobe> {
        let choose = self.branches().then(u);
        self.scatter(d, n, ng, choose, transport)
            .into_iter()
            .flatten()
            .next()
    }

    /// The branches of a ray travelling along unit `d` that hits the surface with unit
    /// shading normal `n` (on the winding side). `choose`: `None` keeps both branches,
    /// each weighted by its Fresnel term; `Some(u)` picks one with probability equal to its
    /// Fresnel term (`u` uniform in `[0, 1)`) and weights it by the rest (1 for
    /// dielectrics). Branches leaving on the wrong side of the geometric normal `ng`
    /// (possible with interpolated normals) are dropped.
    pub fn scatter(
        &self,
        d: Vec3,
        n: Vec3,
        ng: Vec3,
        choose: Option<f32>,
        transport: Transport,
    ) -> [Option<Lobe>; 2] {
        let cos_d = -d.dot(n);
        // The normal on the side the ray arrives from.
        let (nf, cos_i) = if cos_d >= 0.0 {
            (n, cos_d)
        } else {
            (-n, -cos_d)
        };
        let reflected = d + 2.0 * cos_i * nf;
        let arriving_front = d.dot(ng) < 0.0;
        let keep = |dir: Vec3, transmitted: bool| {
            // Reflection stays on the arriving side of the geometric surface; refraction
            // crosses it.
            (dir.dot(ng) > 0.0) == (arriving_front != transmitted)
        };
        match *self {
            Specular::Mirror { f0 } => {
                let f = f0 + (Rgb::ONE - f0) * (1.0 - cos_i).powi(5);
                let dir = reflected.normalize();
                let lobe = keep(dir, false).then_some(Lobe {
                    dir,
                    weight: f,
                    transmitted: false,
                });
                [lobe, None]
            }
            Specular::Glass { eta, thin } => {
                // Relative index seen by this ray (entering from the winding side or not).
                let eta_rel = if thin || cos_d >= 0.0 { eta } else { 1.0 / eta };
                let (mut r, cos_t) = fresnel_dielectric(cos_i, eta_rel);
                let t_dir = if thin {
                    if r < 1.0 {
                        let t = 1.0 - r;
                        r += t * t * r / (1.0 - r * r);
                    }
                    Some(d)
                } else {
                    cos_t.map(|ct| (d / eta_rel + (cos_i / eta_rel - ct) * nf).normalize())
                };
                let t = 1.0 - r;
                let scale = match transport {
                    Transport::Radiance if !thin => 1.0 / (eta_rel * eta_rel),
                    _ => 1.0,
                };
                let refl = |w: f32| Lobe {
                    dir: reflected.normalize(),
                    weight: Rgb::splat(w),
                    transmitted: false,
                };
                let refr = |dir: Vec3, w: f32| Lobe {
                    dir,
                    weight: Rgb::splat(w * scale),
                    transmitted: true,
                };
                let (a, b) = match (choose, t_dir) {
                    (_, None) => (Some(refl(1.0)), None),
                    (None, Some(td)) => (Some(refl(r)), Some(refr(td, t))),
                    (Some(u), Some(td)) => {
                        if u < r {
                            (Some(refl(1.0)), None)
                        } else {
                            (None, Some(refr(td, 1.0)))
                        }
                    }
                };
                [
                    a.filter(|l| keep(l.dir, false)),
                    b.filter(|l| keep(l.dir, true)),
                ]
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fresnel_matches_closed_forms() {
        // Normal incidence: ((η − 1)/(η + 1))².
        let (r, t) = fresnel_dielectric(1.0, 1.5);
        assert!((r - 0.04).abs() < 1e-6, "{r}");
        assert_eq!(t, Some(1.0));
        // Brewster's angle tan θ = η: the parallel part vanishes, F = r_perp²/2.
        let theta = 1.5f32.atan();
        let (r, _) = fresnel_dielectric(theta.cos(), 1.5);
        let (ci, ct) = (theta.cos(), (1.0 - theta.sin().powi(2) / 2.25).sqrt());
        let perp = (ci - 1.5 * ct) / (ci + 1.5 * ct);
        assert!((r - 0.5 * perp * perp).abs() < 1e-6);
        // Past the critical angle inside glass: total internal reflection.
        let crit = (1.0f32 / 1.5).asin();
        assert_eq!(
            fresnel_dielectric((crit + 0.05).cos(), 1.0 / 1.5),
            (1.0, None)
        );
        assert!(fresnel_dielectric((crit - 0.05).cos(), 1.0 / 1.5)
            .1
            .is_some());
    }

    #[test]
    fn refraction_obeys_snell_and_energy_is_conserved() {
        let glass = Specular::Glass {
            eta: 1.5,
            thin: false,
        };
        let n = Vec3::Z;
        for k in 1..9 {
            let theta = k as f32 * 0.17;
            let d = Vec3::new(theta.sin(), 0.0, -theta.cos());
            let [r, t] = glass.scatter(d, n, n, None, Transport::Flux);
            let (r, t) = (r.unwrap(), t.unwrap());
            assert!((r.weight.x + t.weight.x - 1.0).abs() < 1e-6);
            assert!((r.dir - Vec3::new(d.x, 0.0, -d.z)).length() < 1e-5);
            // n₁ sin θ₁ = n₂ sin θ₂.
            assert!((theta.sin() - 1.5 * t.dir.x).abs() < 1e-5, "{k}");
            assert!(t.dir.z < 0.0);
            // Radiance through the interface scales by 1/η².
            let [_, tr] = glass.scatter(d, n, n, None, Transport::Radiance);
            assert!((tr.unwrap().weight.x * 2.25 - t.weight.x).abs() < 1e-6);
            // Reversed, the refracted ray leaves the glass along the reversed `d`.
            let [_, back] = glass.scatter(-t.dir, n, n, None, Transport::Flux);
            assert!((back.unwrap().dir + d).length() < 1e-4);
        }
    }

    #[test]
    fn choosing_a_branch_is_unbiased_and_mirrors_follow_schlick() {
        let glass = Specular::Glass {
            eta: 1.5,
            thin: true,
        };
        let d = Vec3::new(0.6, 0.0, -0.8);
        let [r, t] = glass.scatter(d, Vec3::Z, Vec3::Z, None, Transport::Radiance);
        let (r, t) = (r.unwrap(), t.unwrap());
        assert_eq!(t.dir, d);
        let n = 10_000;
        let reflected = (0..n)
            .filter(|i| {
                let u = (*i as f32 + 0.5) / n as f32;
                glass.scatter(d, Vec3::Z, Vec3::Z, Some(u), Transport::Radiance)[0].is_some()
            })
            .count();
        assert!((reflected as f32 / n as f32 - r.weight.x).abs() < 1e-3);
        assert!((r.weight.x + t.weight.x - 1.0).abs() < 1e-6);
        let m = Specular::Mirror {
            f0: Rgb::new(0.9, 0.5, 0.1),
        };
        let [l, none] = m.scatter(d, Vec3::Z, Vec3::Z, None, Transport::Radiance);
        assert!(none.is_none());
        let l = l.unwrap();
        let c5 = (1.0f32 - 0.8).powi(5);
        assert!((l.weight.z - (0.1 + 0.9 * c5)).abs() < 1e-6);
        assert!((l.dir - Vec3::new(0.6, 0.0, 0.8)).length() < 1e-6);
    }
}
