//! Microfacet BSDFs in a local shading frame (`z` = shading normal, `x`/`y` the tangent
//! directions of anisotropic roughness): rough conductors, rough dielectrics and a coated
//! diffuse layer ([`CoatedDiffuse`]).
//!
//! The microfacet distribution is Trowbridge–Reitz (GGX, Walter et al. 2007, "Microfacet
//! Models for Refraction through Rough Surfaces", EGSR), anisotropic as in Heitz 2014
//! ("Understanding the Masking-Shadowing Function in Microfacet-Based BRDFs", JCGT 3(2)),
//! with the height-correlated Smith masking-shadowing term of that paper, and sampled by its
//! distribution of visible normals (Heitz 2018, "Sampling the GGX Distribution of Visible
//! Normals", JCGT 7(4)). Transmission uses the generalised half vector `ω_i·η + ω_o` of
//! Walter et al. 2007 as pbrt-v4 (Pharr, Jakob & Humphreys, 4th ed., §9.5–9.7) writes it.
//! Fresnel terms are the exact unpolarised ones: real relative index for dielectrics
//! (total internal reflection included), complex `η + ik` per RGB channel for conductors.
//!
//! Every BSDF offers `eval(wo, wi)` (the BSDF value `f`, without the cosine), `sample(wo,
//! uc, u)` and `pdf(wo, wi)` (solid angle). Directions are unit vectors pointing away from
//! the surface; `wo` towards the viewer. A distribution with both `α < 1e-3` is treated as
//! perfectly smooth: its lobes are Dirac deltas, which `eval` and `pdf` give as 0 and
//! `sample` returns flagged [`Sample::specular`].
//!
//! None of this is wired into the importers or the solvers yet.

#[cfg(test)]
mod chi2;
mod coated;
#[cfg(test)]
mod tests;

pub use super::specular::Transport;
pub use coated::CoatedDiffuse;

use crate::math::Rgb;
use glam::Vec3;
use std::f32::consts::PI;

/// Below this `α` (both axes) the surface is a perfect mirror or refractor.
pub const SMOOTH_ALPHA: f32 = 1e-3;

/// pbrt-v4's `remaproughness`: a user roughness in `[0, 1]` to the distribution's `α`
/// (`α = √r`).
#[inline]
pub fn roughness_to_alpha(roughness: f32) -> f32 {
    roughness.max(0.0).sqrt()
}

/// One sampled scattering direction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    /// Unit incident direction (towards the light).
    pub wi: Vec3,
    /// The BSDF value. For a delta lobe, the delta's weight over `|cos θ_i|`, so that
    /// `f·|cos θ_i|/pdf` is the path weight in either case.
    pub f: Rgb,
    /// Solid-angle density of `wi`; for a delta lobe, the discrete probability of
    /// having chosen it.
    pub pdf: f32,
    /// `wi` comes from a Dirac delta lobe (a smooth interface).
    pub specular: bool,
}

impl Sample {
    /// `f·|cos θ_i|/pdf`, the estimator's weight.
    #[inline]
    pub fn weight(&self) -> Rgb {
        self.f * (self.wi.z.abs() / self.pdf)
    }
}

#[inline]
fn same_hemisphere(a: Vec3, b: Vec3) -> bool {
    a.z * b.z > 0.0
}

/// Mirror of `wo` about the unit normal `n`.
#[inline]
fn reflect(wo: Vec3, n: Vec3) -> Vec3 {
    -wo + 2.0 * wo.dot(n) * n
}

/// Refraction of `wi` through the interface of normal `n` and relative index `eta`
/// (inside over outside, `n` pointing outside): the transmitted direction and the index
/// ratio it saw, or `None` under total internal reflection.
#[inline]
fn refract(wi: Vec3, n: Vec3, eta: f32) -> Option<(Vec3, f32)> {
    let (mut n, mut eta, mut cos_i) = (n, eta, n.dot(wi));
    if cos_i < 0.0 {
        eta = 1.0 / eta;
        cos_i = -cos_i;
        n = -n;
    }
    let sin2_t = (1.0 - cos_i * cos_i).max(0.0) / (eta * eta);
    if sin2_t >= 1.0 {
        return None;
    }
    let cos_t = (1.0 - sin2_t).sqrt();
    Some((-wi / eta + (cos_i / eta - cos_t) * n, eta))
}

/// The anisotropic Trowbridge–Reitz (GGX) distribution of microfacet normals.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrowbridgeReitz {
    /// Roughness along the local `x` axis.
    pub alpha_x: f32,
    /// Roughness along the local `y` axis.
    pub alpha_y: f32,
}

impl TrowbridgeReitz {
    pub fn new(alpha_x: f32, alpha_y: f32) -> TrowbridgeReitz {
        TrowbridgeReitz { alpha_x, alpha_y }
    }

    /// Isotropic roughness `α`.
    pub fn isotropic(alpha: f32) -> TrowbridgeReitz {
        TrowbridgeReitz::new(alpha, alpha)
    }

    /// The surface is handled as a delta lobe (`α < 1e-3` on both axes).
    #[inline]
    pub fn effectively_smooth(&self) -> bool {
        self.alpha_x.max(self.alpha_y) < SMOOTH_ALPHA
    }

    /// Density of microfacet normals `D(ω_m)` (per solid angle, `∫ D cos θ_m dω_m = 1`);
    /// 0 for normals in the lower hemisphere.
    #[inline]
    pub fn d(&self, wm: Vec3) -> f32 {
        if wm.z <= 0.0 {
            return 0.0;
        }
        // cos⁴θ (1 + tan²θ (cos²φ/α_x² + sin²φ/α_y²))² written without trigonometry.
        let (x, y) = (wm.x / self.alpha_x, wm.y / self.alpha_y);
        let t = x * x + y * y + wm.z * wm.z;
        1.0 / (PI * self.alpha_x * self.alpha_y * t * t)
    }

    /// Smith's auxiliary function `Λ(ω)` (infinite at grazing).
    #[inline]
    pub fn lambda(&self, w: Vec3) -> f32 {
        let z2 = w.z * w.z;
        if z2 == 0.0 {
            return f32::INFINITY;
        }
        let (ax, ay) = (self.alpha_x * w.x, self.alpha_y * w.y);
        let a2t2 = (ax * ax + ay * ay) / z2;
        // (√(1 + a²tan²θ) − 1)/2 without the cancellation at small slopes.
        0.5 * a2t2 / ((1.0 + a2t2).sqrt() + 1.0)
    }

    /// Smith masking `G₁(ω) = 1/(1 + Λ(ω))`.
    #[inline]
    pub fn g1(&self, w: Vec3) -> f32 {
        1.0 / (1.0 + self.lambda(w))
    }

    /// Height-correlated masking-shadowing `G(ω_o, ω_i) = 1/(1 + Λ(ω_o) + Λ(ω_i))`
    /// (Heitz 2014, eq. 99).
    #[inline]
    pub fn g(&self, wo: Vec3, wi: Vec3) -> f32 {
        1.0 / (1.0 + self.lambda(wo) + self.lambda(wi))
    }

    /// Distribution of normals visible from `w`, `G₁(ω) |ω·ω_m| D(ω_m) / |cos θ|`
    /// (Heitz 2014, eq. 2); a density over `ω_m` integrating to 1 for `w` on either side.
    #[inline]
    pub fn d_visible(&self, w: Vec3, wm: Vec3) -> f32 {
        let cos = w.z.abs();
        if cos == 0.0 {
            return 0.0;
        }
        self.g1(w) / cos * self.d(wm) * w.dot(wm).abs()
    }

    /// A microfacet normal (upper hemisphere) drawn from [`TrowbridgeReitz::d_visible`]
    /// for `w` (Heitz 2018): the view is stretched into the `α = 1` configuration, a point
    /// on the projected hemisphere is drawn, and the normal is unstretched. A `w` below
    /// the surface sees the distribution mirrored, as pbrt-v4 does.
    pub fn sample_wm(&self, w: Vec3, u: [f32; 2]) -> Vec3 {
        let (ax, ay) = (self.alpha_x, self.alpha_y);
        let mut wh = Vec3::new(ax * w.x, ay * w.y, w.z).normalize();
        if wh.z < 0.0 {
            wh = -wh;
        }
        let len2 = wh.x * wh.x + wh.y * wh.y;
        let t1 = if len2 > 1e-12 {
            Vec3::new(-wh.y, wh.x, 0.0) / len2.sqrt()
        } else {
            Vec3::X
        };
        let t2 = wh.cross(t1);
        let r = u[0].sqrt();
        let phi = 2.0 * PI * u[1];
        let p1 = r * phi.cos();
        let s = 0.5 * (1.0 + wh.z);
        let p2 = (1.0 - s) * (1.0 - p1 * p1).max(0.0).sqrt() + s * r * phi.sin();
        let pz = (1.0 - p1 * p1 - p2 * p2).max(0.0).sqrt();
        let nh = p1 * t1 + p2 * t2 + pz * wh;
        Vec3::new(ax * nh.x, ay * nh.y, nh.z.max(1e-6)).normalize()
    }
}

/// Unpolarised Fresnel reflectance of a dielectric interface of relative index `eta`
/// (inside over outside) for a ray at `cos_i` to the outward normal: negative `cos_i`
/// arrives from inside (the index ratio inverts). 1 under total internal reflection.
pub fn fresnel_dielectric(cos_i: f32, eta: f32) -> f32 {
    let (mut c, mut eta) = (cos_i.clamp(-1.0, 1.0), eta);
    if c < 0.0 {
        eta = 1.0 / eta;
        c = -c;
    }
    let sin2_t = (1.0 - c * c) / (eta * eta);
    if sin2_t >= 1.0 {
        return 1.0;
    }
    let ct = (1.0 - sin2_t).max(0.0).sqrt();
    let r_par = (eta * c - ct) / (eta * c + ct);
    let r_perp = (c - eta * ct) / (c + eta * ct);
    0.5 * (r_par * r_par + r_perp * r_perp)
}

/// A complex number, for the conductor's Fresnel equations.
#[derive(Clone, Copy, Debug)]
struct Complex {
    re: f32,
    im: f32,
}

impl Complex {
    fn new(re: f32, im: f32) -> Complex {
        Complex { re, im }
    }
    fn add(self, o: Complex) -> Complex {
        Complex::new(self.re + o.re, self.im + o.im)
    }
    fn sub(self, o: Complex) -> Complex {
        Complex::new(self.re - o.re, self.im - o.im)
    }
    fn mul(self, o: Complex) -> Complex {
        Complex::new(
            self.re * o.re - self.im * o.im,
            self.re * o.im + self.im * o.re,
        )
    }
    fn norm(self) -> f32 {
        self.re * self.re + self.im * self.im
    }
    fn div(self, o: Complex) -> Complex {
        let s = 1.0 / o.norm();
        Complex::new(
            (self.re * o.re + self.im * o.im) * s,
            (self.im * o.re - self.re * o.im) * s,
        )
    }
    /// Principal square root.
    fn sqrt(self) -> Complex {
        let n = self.norm().sqrt();
        if n == 0.0 {
            return Complex::new(0.0, 0.0);
        }
        let t1 = (0.5 * (n + self.re.abs())).sqrt();
        let t2 = 0.5 * self.im / t1;
        if self.re >= 0.0 {
            Complex::new(t1, t2)
        } else {
            Complex::new(t2.abs(), t1.copysign(self.im))
        }
    }
}

/// Unpolarised Fresnel reflectance of a conductor of complex index `eta + i·k` (relative
/// to the outside) at `cos_i ∈ [0, 1]`: the mean of `|r_∥|²` and `|r_⊥|²` with the complex
/// refracted cosine. `eta = k = 0` is the perfect-mirror limit (1).
pub fn fresnel_conductor_channel(cos_i: f32, eta: f32, k: f32) -> f32 {
    if eta == 0.0 && k == 0.0 {
        return 1.0;
    }
    let c = cos_i.clamp(0.0, 1.0);
    let e = Complex::new(eta, k);
    let ci = Complex::new(c, 0.0);
    let sin2_t = Complex::new(1.0 - c * c, 0.0).div(e.mul(e));
    let ct = Complex::new(1.0, 0.0).sub(sin2_t).sqrt();
    let r_par = e.mul(ci).sub(ct).div(e.mul(ci).add(ct));
    let r_perp = ci.sub(e.mul(ct)).div(ci.add(e.mul(ct)));
    0.5 * (r_par.norm() + r_perp.norm())
}

/// [`fresnel_conductor_channel`] per RGB channel.
pub fn fresnel_conductor(cos_i: f32, eta: Rgb, k: Rgb) -> Rgb {
    Rgb::new(
        fresnel_conductor_channel(cos_i, eta.x, k.x),
        fresnel_conductor_channel(cos_i, eta.y, k.y),
        fresnel_conductor_channel(cos_i, eta.z, k.z),
    )
}

/// A rough metal: Torrance–Sparrow reflection `D G F / (4 |cos θ_o| |cos θ_i|)` with the
/// conductor's Fresnel term at the microfacet. Two-sided: `wo` below the surface sees the
/// mirrored microsurface.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RoughConductor {
    pub distribution: TrowbridgeReitz,
    /// Real part of the complex index per channel.
    pub eta: Rgb,
    /// Absorption coefficient (imaginary part) per channel.
    pub k: Rgb,
}

impl RoughConductor {
    pub fn eval(&self, wo: Vec3, wi: Vec3) -> Rgb {
        if !same_hemisphere(wo, wi) || self.distribution.effectively_smooth() {
            return Rgb::ZERO;
        }
        let (co, ci) = (wo.z.abs(), wi.z.abs());
        let wm = wo + wi;
        if co == 0.0 || ci == 0.0 || wm.length_squared() == 0.0 {
            return Rgb::ZERO;
        }
        let wm = face_up(wm.normalize());
        let f = fresnel_conductor(wo.dot(wm).abs(), self.eta, self.k);
        let d = &self.distribution;
        f * (d.d(wm) * d.g(wo, wi) / (4.0 * co * ci))
    }

    pub fn sample(&self, wo: Vec3, _uc: f32, u: [f32; 2]) -> Option<Sample> {
        if wo.z == 0.0 {
            return None;
        }
        if self.distribution.effectively_smooth() {
            let wi = Vec3::new(-wo.x, -wo.y, wo.z);
            let f = fresnel_conductor(wo.z.abs(), self.eta, self.k) / wi.z.abs();
            return Some(Sample {
                wi,
                f,
                pdf: 1.0,
                specular: true,
            });
        }
        let wm = self.distribution.sample_wm(wo, u);
        let wi = reflect(wo, wm);
        if !same_hemisphere(wo, wi) {
            return None;
        }
        let d = &self.distribution;
        let pdf = d.d_visible(wo, wm) / (4.0 * wo.dot(wm).abs());
        let fr = fresnel_conductor(wo.dot(wm).abs(), self.eta, self.k);
        let f = fr * (d.d(wm) * d.g(wo, wi) / (4.0 * wo.z.abs() * wi.z.abs()));
        (pdf > 0.0 && pdf.is_finite()).then_some(Sample {
            wi,
            f,
            pdf,
            specular: false,
        })
    }

    pub fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        if !same_hemisphere(wo, wi) || self.distribution.effectively_smooth() {
            return 0.0;
        }
        let wm = wo + wi;
        if wm.length_squared() == 0.0 {
            return 0.0;
        }
        let wm = face_up(wm.normalize());
        self.distribution.d_visible(wo, wm) / (4.0 * wo.dot(wm).abs())
    }
}

#[inline]
fn face_up(w: Vec3) -> Vec3 {
    if w.z < 0.0 {
        -w
    } else {
        w
    }
}

/// A rough interface between the outside (the side `z > 0`) and a dielectric of relative
/// index `eta` (inside over outside): reflection and transmission (Walter et al. 2007,
/// eqs. 20–21), chosen by the Fresnel term at the sampled microfacet. Transmission in
/// [`Transport::Radiance`] mode (camera paths) carries the `1/η'²` radiance scaling, with
/// `η'` the index ratio the ray crossed; [`Transport::Flux`] (light paths) does not.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RoughDielectric {
    pub distribution: TrowbridgeReitz,
    pub eta: f32,
    pub transport: Transport,
}

/// The generalised half vector of a pair (upper hemisphere) and the index ratio `η'` the
/// transmitted ray crossed (1 for reflection); `None` for a degenerate pair or a
/// microfacet facing away from either direction.
#[inline]
fn half_vector(wo: Vec3, wi: Vec3, eta: f32) -> Option<(Vec3, f32)> {
    let (co, ci) = (wo.z, wi.z);
    let etap = if ci * co > 0.0 {
        1.0
    } else if co > 0.0 {
        eta
    } else {
        1.0 / eta
    };
    let wm = wi * etap + wo;
    if ci == 0.0 || co == 0.0 || wm.length_squared() == 0.0 {
        return None;
    }
    let wm = face_up(wm.normalize());
    // Microfacets seen from behind by either direction contribute nothing.
    if wm.dot(wi) * ci < 0.0 || wm.dot(wo) * co < 0.0 {
        return None;
    }
    Some((wm, etap))
}

impl RoughDielectric {
    /// Radiance transport (for camera paths).
    pub fn new(distribution: TrowbridgeReitz, eta: f32) -> RoughDielectric {
        RoughDielectric {
            distribution,
            eta,
            transport: Transport::Radiance,
        }
    }

    fn smooth(&self) -> bool {
        self.eta == 1.0 || self.distribution.effectively_smooth()
    }

    /// The transmission factor for a crossing of index ratio `etap`.
    #[inline]
    fn scale(&self, etap: f32) -> f32 {
        match self.transport {
            Transport::Radiance => 1.0 / (etap * etap),
            Transport::Flux => 1.0,
        }
    }

    pub fn eval(&self, wo: Vec3, wi: Vec3) -> Rgb {
        if self.smooth() {
            return Rgb::ZERO;
        }
        let Some((wm, etap)) = half_vector(wo, wi, self.eta) else {
            return Rgb::ZERO;
        };
        let d = &self.distribution;
        let f = fresnel_dielectric(wo.dot(wm), self.eta);
        let (co, ci) = (wo.z, wi.z);
        if etap == 1.0 && co * ci > 0.0 {
            return Rgb::splat(d.d(wm) * d.g(wo, wi) * f / (4.0 * co * ci).abs());
        }
        let denom = (wi.dot(wm) + wo.dot(wm) / etap).powi(2) * ci * co;
        let ft = d.d(wm) * (1.0 - f) * d.g(wo, wi) * (wi.dot(wm) * wo.dot(wm) / denom).abs();
        Rgb::splat(ft * self.scale(etap))
    }

    pub fn sample(&self, wo: Vec3, uc: f32, u: [f32; 2]) -> Option<Sample> {
        if wo.z == 0.0 {
            return None;
        }
        if self.smooth() {
            let r = fresnel_dielectric(wo.z, self.eta);
            if uc < r {
                let wi = Vec3::new(-wo.x, -wo.y, wo.z);
                return Some(Sample {
                    wi,
                    f: Rgb::splat(r / wi.z.abs()),
                    pdf: r,
                    specular: true,
                });
            }
            let (wi, etap) = refract(wo, Vec3::Z, self.eta)?;
            let t = 1.0 - r;
            return Some(Sample {
                wi,
                f: Rgb::splat(t / wi.z.abs() * self.scale(etap)),
                pdf: t,
                specular: true,
            });
        }
        // f and pdf from the sampled microfacet directly (`eval` and `pdf` recompute it
        // from the pair; the unit tests hold them equal).
        let d = &self.distribution;
        let wm = d.sample_wm(wo, u);
        let r = fresnel_dielectric(wo.dot(wm), self.eta);
        let pm = d.d_visible(wo, wm);
        let (wi, f, pdf) = if uc < r {
            let wi = reflect(wo, wm);
            if !same_hemisphere(wo, wi) {
                return None;
            }
            let f = d.d(wm) * d.g(wo, wi) * r / (4.0 * wo.z * wi.z).abs();
            (wi, f, pm / (4.0 * wo.dot(wm).abs()) * r)
        } else {
            let (wi, etap) = refract(wo, wm, self.eta)?;
            if same_hemisphere(wo, wi) || wi.z == 0.0 {
                return None;
            }
            let denom = (wi.dot(wm) + wo.dot(wm) / etap).powi(2);
            let cosines = (wi.dot(wm) * wo.dot(wm) / (wi.z * wo.z * denom)).abs();
            let f = d.d(wm) * (1.0 - r) * d.g(wo, wi) * cosines * self.scale(etap);
            (wi, f, pm * wi.dot(wm).abs() / denom * (1.0 - r))
        };
        (pdf > 0.0 && pdf.is_finite()).then_some(Sample {
            wi,
            f: Rgb::splat(f),
            pdf,
            specular: false,
        })
    }

    pub fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        if self.smooth() {
            return 0.0;
        }
        let Some((wm, etap)) = half_vector(wo, wi, self.eta) else {
            return 0.0;
        };
        let r = fresnel_dielectric(wo.dot(wm), self.eta);
        let pm = self.distribution.d_visible(wo, wm);
        if wo.z * wi.z > 0.0 {
            pm / (4.0 * wo.dot(wm).abs()) * r
        } else {
            let denom = (wi.dot(wm) + wo.dot(wm) / etap).powi(2);
            pm * wi.dot(wm).abs() / denom * (1.0 - r)
        }
    }
}
