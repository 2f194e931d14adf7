//! Per-light shading terms shared by all solvers: unshadowed contribution of one VPL of
//! each kind to one gather point, and the shadow ray that decides its visibility.
//!
//! Formulas: see [`crate::light`]. With `clamp = Some(c)` the geometric term
//! `G = cosθ_l·cosθ_x/d²` (omni: `cosθ_x/d²`) is replaced by `min(G, c)`: this removes
//! the 1/d² spikes of VPLs next to the shaded point at the price of energy lost in
//! corners (bias towards darker), as discussed by Keller 1997 and Walter et al. 2005.
//!
//! Media ([`crate::scene::medium`]): with [`ShadeCtx::with_medium`] every contribution is
//! multiplied by the transmittance `e^{−σt·ℓ}` of the gather→light segment (ℓ its length
//! inside the medium; to infinity for directional lights). A volume gather point
//! ([`GatherPoint::is_volume`]) has no receiver cosine: its geometric term is `1/d²`
//! (omni) or `cosθ_l/d²` (oriented), and its "BRDF" is the phase function `1/(4π)`
//! ([`GatherPoint::PHASE`]; σs is in the point's weight).

use crate::gather::GatherPoint;
use crate::light::{DirectionalVpl, OmniVpl, OrientedVpl};
use crate::math::Rgb;
use crate::scene::Medium;
use crate::visibility::Ray;
use glam::Vec3;

/// Shading context of one gather point.
#[derive(Clone, Copy, Debug)]
pub struct ShadeCtx {
    pub gp: GatherPoint,
    /// Scene-scaled ray offset.
    pub eps: f32,
    /// Geometric-term clamp (`f32::INFINITY` for none).
    pub clamp: f32,
    /// Shadow-ray origins offset to the front and back of the geometric normal.
    origin_front: Vec3,
    origin_back: Vec3,
    /// A volume gather point (no receiver cosine).
    volume: bool,
    /// The scene's medium, for transmittance; `None` = none (no extra cost).
    medium: Option<Medium>,
}

impl ShadeCtx {
    pub fn new(gp: GatherPoint, eps: f32, clamp: Option<f32>) -> ShadeCtx {
        ShadeCtx {
            gp,
            eps,
            clamp: clamp.unwrap_or(f32::INFINITY),
            origin_front: gp.position + gp.ng * eps,
            origin_back: gp.position - gp.ng * eps,
            volume: gp.is_volume(),
            medium: None,
        }
    }

    /// The same context attenuating every segment by `medium`'s transmittance (the
    /// scene's medium, `scene.medium.as_ref()`; `None` leaves it unchanged).
    #[inline]
    pub fn with_medium(mut self, medium: Option<&Medium>) -> ShadeCtx {
        self.medium = medium.copied();
        self
    }

    /// True for a volume gather point.
    #[inline]
    pub fn is_volume(&self) -> bool {
        self.volume
    }

    /// True when contributions are attenuated by a medium.
    #[inline]
    pub fn has_medium(&self) -> bool {
        self.medium.is_some()
    }

    /// Transmittance from the gather point to `y` (1 without a medium).
    #[inline]
    pub fn transmittance(&self, y: Vec3) -> f32 {
        match &self.medium {
            None => 1.0,
            Some(m) => m.transmittance(self.gp.position, y),
        }
    }

    /// Shadow-ray origin on the front (geometric-normal) side.
    #[inline]
    pub fn origin_front(&self) -> Vec3 {
        self.origin_front
    }

    /// Shadow-ray origin on the back side.
    #[inline]
    pub fn origin_back(&self) -> Vec3 {
        self.origin_back
    }

    /// The shadow segment from the gather point towards the point `y`, offset at both ends.
    /// `None` when `y` is closer than the offsets (treated as visible).
    #[inline]
    pub fn segment_to(&self, y: Vec3) -> Option<Ray> {
        let d = y - self.gp.position;
        let origin = if self.gp.ng.dot(d) >= 0.0 {
            self.origin_front
        } else {
            self.origin_back
        };
        let dir = y - origin;
        let len = dir.length();
        if len <= 2.0 * self.eps {
            return None;
        }
        Some(Ray {
            origin,
            tnear: 0.0,
            dir,
            tfar: 1.0 - self.eps / len,
            time: self.gp.time,
        })
    }

    /// The shadow ray towards a directional light travelling along `direction`.
    #[inline]
    pub fn ray_towards(&self, direction: Vec3) -> Ray {
        let w = -direction;
        Ray {
            origin: if self.gp.ng.dot(w) >= 0.0 {
                self.origin_front
            } else {
                self.origin_back
            },
            tnear: 0.0,
            dir: w,
            tfar: f32::INFINITY,
            time: self.gp.time,
        }
    }

    /// BRDF for the unnormalised direction `d` towards the light (`d2 = |d|²`); the
    /// Lambertian case needs no normalisation.
    ///
    /// The Lambertian case is always inlined; the glossy one is a call. (Left to the
    /// compiler, the whole function was a call whose 12-byte result came back through
    /// memory and was read back wider than it was written, which stalls.)
    #[inline(always)]
    fn brdf(&self, d: Vec3, d2: f32) -> Rgb {
        let b = &self.gp.bsdf;
        if b.ks == Rgb::ZERO {
            b.kd * std::f32::consts::FRAC_1_PI
        } else {
            self.glossy_brdf(d, d2)
        }
    }

    /// [`Self::brdf`] for a glossy material.
    #[inline(never)]
    fn glossy_brdf(&self, d: Vec3, d2: f32) -> Rgb {
        self.gp
            .bsdf
            .eval(self.gp.wo, d * d2.sqrt().recip(), self.gp.normal)
    }

    /// Unshadowed radiance towards the viewer from an omni light; zero when behind.
    /// The sign tests come first (no square root), since most lights of a large set face
    /// away from a given point.
    #[inline]
    pub fn omni(&self, l: &OmniVpl) -> Rgb {
        let d = l.position - self.gp.position;
        let nd = self.gp.normal.dot(d);
        if nd <= 0.0 && !self.volume {
            return Rgb::ZERO;
        }
        let d2 = d.length_squared();
        // cosθ_x / d² = (n·d) / |d|³; a volume point has no cosine: 1/d².
        let g = if self.volume {
            d2.recip()
        } else {
            nd / (d2 * d2.sqrt())
        }
        .min(self.clamp);
        if !g.is_finite() {
            return Rgb::ZERO;
        }
        if self.medium.is_some() {
            return self.brdf(d, d2) * l.intensity * (g * self.transmittance(l.position));
        }
        self.brdf(d, d2) * l.intensity * g
    }

    /// Unshadowed radiance towards the viewer from an oriented light; zero when either
    /// side faces away.
    #[inline]
    pub fn oriented(&self, l: &OrientedVpl) -> Rgb {
        let d = l.position - self.gp.position;
        let nd = self.gp.normal.dot(d);
        let ld = -l.normal.dot(d);
        if (nd <= 0.0 && !self.volume) || ld <= 0.0 {
            return Rgb::ZERO;
        }
        let d2 = d.length_squared();
        // cosθ_x·cosθ_l / d² = (n·d)(−n_l·d) / |d|⁴; volume points: cosθ_l / d².
        let g = if self.volume {
            ld / (d2 * d2.sqrt())
        } else {
            nd * ld / (d2 * d2)
        }
        .min(self.clamp);
        if !g.is_finite() {
            return Rgb::ZERO;
        }
        if self.medium.is_some() {
            return self.brdf(d, d2) * l.intensity * (g * self.transmittance(l.position));
        }
        self.brdf(d, d2) * l.intensity * g
    }

    /// Unshadowed radiance towards the viewer from a directional light.
    #[inline]
    pub fn directional(&self, l: &DirectionalVpl) -> Rgb {
        let wi = -l.direction;
        let cos_x = if self.volume {
            1.0
        } else {
            self.gp.normal.dot(wi)
        };
        if cos_x <= 0.0 {
            return Rgb::ZERO;
        }
        let c = self.gp.bsdf.eval(self.gp.wo, wi, self.gp.normal) * l.irradiance * cos_x;
        match &self.medium {
            None => c,
            Some(m) => c * m.transmittance_to_infinity(self.gp.position, wi),
        }
    }
}
