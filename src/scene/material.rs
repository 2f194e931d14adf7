//! Materials: two-sided Lambert plus an optional normalised Phong lobe, from MTL
//! `Kd`/`map_Kd`/`Ks`/`Ns`; `Ke` makes the surface a one-sided area emitter.

use crate::math::Rgb;
use glam::{Vec2, Vec3};
use std::f32::consts::{FRAC_1_PI, PI};

/// An RGB texture in linear space (sRGB images are decoded on load), wrapped (repeat).
#[derive(Clone, Debug)]
pub struct Texture {
    pub width: usize,
    pub height: usize,
    pub texels: Vec<Rgb>,
}

impl Texture {
    /// Bilinear lookup at `uv` (OBJ convention: `v = 0` is the bottom row).
    pub fn lookup(&self, uv: Vec2) -> Rgb {
        let (w, h) = (self.width as f32, self.height as f32);
        let x = uv.x.rem_euclid(1.0) * w - 0.5;
        let y = (1.0 - uv.y.rem_euclid(1.0)) * h - 0.5;
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let texel = |xi: f32, yi: f32| {
            let xi = (xi as i64).rem_euclid(self.width as i64) as usize;
            let yi = (yi as i64).rem_euclid(self.height as i64) as usize;
            self.texels[yi * self.width + xi]
        };
        let top = texel(x0, y0).lerp(texel(x0 + 1.0, y0), fx);
        let bottom = texel(x0, y0 + 1.0).lerp(texel(x0 + 1.0, y0 + 1.0), fx);
        let c = top.lerp(bottom, fy);
        if c.is_finite() {
            c
        } else {
            Rgb::ZERO
        }
    }
}

/// A surface material. The BSDF is two-sided: both faces reflect alike.
#[derive(Clone, Debug)]
pub struct Material {
    pub name: String,
    /// Diffuse albedo `ρ_d` (the Lambert BRDF is `ρ_d/π`).
    pub kd: Rgb,
    /// Index into the scene's textures for `map_Kd`, which replaces `kd`.
    pub kd_texture: Option<u32>,
    /// Specular albedo of the normalised Phong lobe.
    pub ks: Rgb,
    /// Phong exponent `n`.
    pub ns: f32,
    /// Emitted radiance (W/m²/sr) on the front (winding-normal) side; zero if not emissive.
    pub ke: Rgb,
    /// `map_Ke`: emitted radiance is `ke × texture(uv)` (sRGB decoded to linear).
    pub ke_texture: Option<u32>,
    /// The surface emits `ke` from both sides (pbrt's `twosided` area lights).
    pub ke_two_sided: bool,
    /// A perfectly specular surface (then `kd` and `ks` are zero): paths pass through it.
    pub specular: Option<super::Specular>,
}

impl Material {
    pub fn default_named(name: &str) -> Material {
        Material {
            name: name.to_string(),
            kd: Rgb::splat(0.5),
            kd_texture: None,
            ks: Rgb::ZERO,
            ns: 1.0,
            ke: Rgb::ZERO,
            ke_texture: None,
            ke_two_sided: false,
            specular: None,
        }
    }

    pub fn is_emissive(&self) -> bool {
        self.ke.max_element() > 0.0
    }

    pub fn has_glossy(&self) -> bool {
        self.ks.max_element() > 0.0
    }
}

/// The material at one shading point, with the texture already looked up.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bsdf {
    pub kd: Rgb,
    pub ks: Rgb,
    pub ns: f32,
}

impl Bsdf {
    /// BRDF value (1/sr) for unit directions `wo` (towards the viewer) and `wi` (towards
    /// the light) around unit shading normal `n`, both on the same side as `n`:
    /// `ρ_d/π + ρ_s·(n+2)/(2π)·max(0, r·wi)^n` with `r` the mirror of `wo` — the
    /// normalised (energy-conserving) modified Phong model (Lafortune & Willems 1994).
    /// The caller multiplies by `cos θ_i`.
    #[inline]
    pub fn eval(&self, wo: Vec3, wi: Vec3, n: Vec3) -> Rgb {
        let diffuse = self.kd * FRAC_1_PI;
        if self.ks == Rgb::ZERO {
            return diffuse;
        }
        let r = 2.0 * wo.dot(n) * n - wo;
        let c = r.dot(wi);
        if c <= 0.0 {
            // Outside the lobe (and `powf` is the costliest step of shading).
            return if self.ns == 0.0 {
                diffuse + self.ks * (1.0 / PI)
            } else {
                diffuse
            };
        }
        diffuse + self.ks * ((self.ns + 2.0) / (2.0 * PI) * c.powf(self.ns))
    }

    /// Upper bound of the BRDF over all directions.
    #[inline]
    pub fn max_value(&self) -> Rgb {
        self.kd * FRAC_1_PI + self.ks * ((self.ns + 2.0) / (2.0 * PI))
    }
}
