//! A dielectric coat (smooth or rough) over a Lambertian substrate: Mitsuba's `plastic` and
//! `roughplastic` model (Jakob, Mitsuba 3 documentation, "Smooth plastic material"; after
//! Weidlich & Wilkie 2007, "Arbitrarily Layered Micro-Facet Surfaces"), the simpler
//! stand-in for pbrt-v4's stochastic `coateddiffuse`.
//!
//! `f = f_coat + (1 − F(θ_o)) (1 − F(θ_i)) ρ_d / (π η² (1 − ρ_d F_int))`: the coat reflects
//! as a rough (or smooth) dielectric; light refracted into the layer (`1 − F(θ_i)`, the
//! Fresnel term at the macroscopic angle) is scattered by the substrate of albedo `ρ_d`,
//! reflected back by the coat's underside with the internal diffuse reflectance `F_int`
//! (the geometric series of inter-reflections gives `1/(1 − ρ_d F_int)`), and leaves with
//! `1 − F(θ_o)` and the radiance compression `1/η²`. With a smooth coat and `ρ_d = 1` the
//! albedo is exactly 1, since `η² (1 − F_int) = 1 − F_ext` (reciprocity); a rough coat loses
//! the coat lobe's single-scattering shortfall. The coat's absorption is not modelled.

use super::{fresnel_dielectric, reflect, same_hemisphere, Sample, TrowbridgeReitz};
use crate::math::{cosine_hemisphere, Rgb};
use glam::Vec3;
use std::f32::consts::FRAC_1_PI;

/// A coated diffuse surface, two-sided (a `wo` below the surface sees the mirrored
/// layer).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CoatedDiffuse {
    /// The coat's roughness.
    pub distribution: TrowbridgeReitz,
    /// The coat's index relative to the outside (> 0).
    pub eta: f32,
    /// The substrate's diffuse albedo `ρ_d`.
    pub kd: Rgb,
    /// The coat's internal diffuse reflectance `F_int`.
    f_int: f32,
}

/// Hemispherical-cosine average of the Fresnel reflectance for light arriving from the side
/// where the relative index is `eta`: `∫₀¹ F(μ, η) 2μ dμ` (midpoint rule, 1024 nodes; the
/// integrand is smooth where `η ≥ 1`).
pub fn diffuse_fresnel(eta: f32) -> f32 {
    const N: usize = 1024;
    let sum: f64 = (0..N)
        .map(|i| {
            let mu = (i as f64 + 0.5) / N as f64;
            fresnel_dielectric(mu as f32, eta) as f64 * 2.0 * mu
        })
        .sum();
    (sum / N as f64) as f32
}

#[inline]
fn mirror(w: Vec3) -> Vec3 {
    Vec3::new(w.x, w.y, -w.z)
}

impl CoatedDiffuse {
    pub fn new(distribution: TrowbridgeReitz, eta: f32, kd: Rgb) -> CoatedDiffuse {
        // F_int is the average seen from inside, of index ratio 1/η. Where that ratio is
        // below 1 its integrand has the total-internal-reflection kink, so it comes from the
        // external one through η²(1 − F_int) = 1 − F_ext.
        let f_int = if eta >= 1.0 {
            1.0 - (1.0 - diffuse_fresnel(eta)) / (eta * eta)
        } else {
            diffuse_fresnel(1.0 / eta)
        };
        CoatedDiffuse {
            distribution,
            eta,
            kd,
            f_int,
        }
    }

    /// The coat's internal diffuse reflectance `F_int`.
    pub fn internal_reflectance(&self) -> f32 {
        self.f_int
    }

    /// Probability of sampling the coat lobe for `wo` in the upper hemisphere.
    fn coat_probability(&self, wo: Vec3) -> f32 {
        let f = fresnel_dielectric(wo.z, self.eta);
        let diffuse = (1.0 - f) * (self.kd.x + self.kd.y + self.kd.z) / 3.0;
        if f + diffuse <= 0.0 {
            1.0
        } else {
            f / (f + diffuse)
        }
    }

    fn diffuse(&self, wo: Vec3, wi: Vec3) -> Rgb {
        let t =
            (1.0 - fresnel_dielectric(wo.z, self.eta)) * (1.0 - fresnel_dielectric(wi.z, self.eta));
        let scale = t * FRAC_1_PI / (self.eta * self.eta);
        self.kd * scale / (Rgb::ONE - self.kd * self.f_int)
    }

    fn coat(&self, wo: Vec3, wi: Vec3) -> (f32, f32) {
        let d = &self.distribution;
        if d.effectively_smooth() {
            return (0.0, 0.0);
        }
        let wm = (wo + wi).normalize();
        let r = fresnel_dielectric(wo.dot(wm), self.eta);
        let f = d.d(wm) * d.g(wo, wi) * r / (4.0 * wo.z * wi.z);
        let pdf = d.d_visible(wo, wm) / (4.0 * wo.dot(wm));
        (f, pdf)
    }

    pub fn eval(&self, wo: Vec3, wi: Vec3) -> Rgb {
        if !same_hemisphere(wo, wi) {
            return Rgb::ZERO;
        }
        let (wo, wi) = if wo.z < 0.0 {
            (mirror(wo), mirror(wi))
        } else {
            (wo, wi)
        };
        self.diffuse(wo, wi) + Rgb::splat(self.coat(wo, wi).0)
    }

    pub fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        if !same_hemisphere(wo, wi) {
            return 0.0;
        }
        let (wo, wi) = if wo.z < 0.0 {
            (mirror(wo), mirror(wi))
        } else {
            (wo, wi)
        };
        let p = self.coat_probability(wo);
        p * self.coat(wo, wi).1 + (1.0 - p) * wi.z * FRAC_1_PI
    }

    pub fn sample(&self, wo: Vec3, uc: f32, u: [f32; 2]) -> Option<Sample> {
        if wo.z == 0.0 {
            return None;
        }
        let below = wo.z < 0.0;
        let wo = if below { mirror(wo) } else { wo };
        let p = self.coat_probability(wo);
        let smooth = self.distribution.effectively_smooth();
        let s = if uc < p && smooth {
            let wi = Vec3::new(-wo.x, -wo.y, wo.z);
            let r = fresnel_dielectric(wo.z, self.eta);
            Sample {
                wi,
                f: Rgb::splat(r / wi.z),
                pdf: p,
                specular: true,
            }
        } else {
            let wi = if uc < p {
                reflect(wo, self.distribution.sample_wm(wo, u))
            } else {
                cosine_hemisphere(u)
            };
            if wi.z <= 0.0 {
                return None;
            }
            let pdf = self.pdf(wo, wi);
            if !(pdf > 0.0 && pdf.is_finite()) {
                return None;
            }
            Sample {
                wi,
                f: self.eval(wo, wi),
                pdf,
                specular: false,
            }
        };
        Some(if below {
            Sample {
                wi: mirror(s.wi),
                ..s
            }
        } else {
            s
        })
    }
}
