//! pbrt-v4 materials and textures mapped onto the renderer's Lambert + normalised Phong
//! family ([`crate::scene::material`]).
//!
//! | pbrt-v4 | here |
//! |---|---|
//! | `diffuse` | Lambert, `reflectance` (rgb, spectrum or texture) |
//! | `coateddiffuse` | Lambert + Phong coat with the albedos of a Lambertian substrate under a dielectric coat ([`coated_albedos`]) |
//! | `conductor` | smooth (`roughness` 0): a mirror ([`crate::scene::specular`]) with Schlick's Fresnel of the normal-incidence reflectance of `eta`, `k` (or `reflectance`); rough: a Phong lobe of that albedo |
//! | `coatedconductor` | Phong lobe, albedo = normal-incidence Fresnel of `eta`, `k` (or `reflectance`) |
//! | `dielectric`, `thindielectric` | smooth glass of index `eta` that paths reflect off and refract through; roughness is dropped |
//! | `diffusetransmission` | Lambert `reflectance`, transmission dropped |
//! | `interface`, `none` | no surface: the shape is not rendered |
//! | anything else | grey Lambert (0.5) |
//!
//! Roughness becomes a Phong exponent through Walter et al. 2007 ("Microfacet Models for
//! Refraction through Rough Surfaces", §5.2): a Beckmann width `α` matches a Blinn–Phong
//! exponent `2/α² − 2`, and a Phong lobe about the mirror direction is about a quarter of
//! that. pbrt-v4 takes `α = √roughness` unless `remaproughness` is false.
//! Every approximation is a warning naming the file and line.

use super::params::{excerpt, Param, Params, Value};
use super::{At, Importer};
use crate::math::Rgb;
use crate::scene::material::Material;
use crate::scene::Specular;
use crate::util::error::{Error, Result};

/// A texture as the material model can hold it: a constant or an image (index into the
/// scene's textures).
#[derive(Clone, Copy, Debug)]
pub enum Tex {
    Const(Rgb),
    Image(u32),
}

/// The namespace of a pbrt-v4 texture: a float texture cannot stand where a spectrum
/// texture is expected, nor the reverse.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum TexKind {
    Float,
    Spectrum,
}

impl TexKind {
    pub(crate) fn word(self) -> &'static str {
        match self {
            TexKind::Float => "float",
            TexKind::Spectrum => "spectrum",
        }
    }

    pub(crate) fn other(self) -> TexKind {
        match self {
            TexKind::Float => TexKind::Spectrum,
            TexKind::Spectrum => TexKind::Float,
        }
    }
}

/// The Lambert and Phong albedos `(kd, ks)` that stand in for a Lambertian substrate of
/// albedo `d` under a dielectric coat of index `eta` (pbrt-v4's `coateddiffuse` without
/// absorption in the layer; Mitsuba 3's `plastic` and `roughplastic`), matched under
/// diffuse light. The coat reflects `F̄`, the diffuse Fresnel reflectance
/// ([`diffuse_fresnel`](super::spectrum::diffuse_fresnel)), which becomes the Phong
/// lobe's albedo. The rest enters, and each time the substrate reflects it, a fraction
/// `F̄ᵢ = 1 − (1 − F̄)/η²` is reflected back down by the coat from inside. Summing those
/// internal reflections (`nonlinear`) gives `kd = (1 − F̄)·d(1 − F̄ᵢ)/(1 − d·F̄ᵢ)`, so a
/// white substrate keeps `kd + ks = 1` and a grey one darkens and saturates as a coated
/// material does. Without them (Mitsuba's default, which keeps the substrate's colour),
/// `kd = (1 − F̄)·d`.
pub fn coated_albedos(d: Rgb, eta: f32, nonlinear: bool) -> (Rgb, f32) {
    let eta = eta.max(1.0);
    let f = super::spectrum::diffuse_fresnel(eta);
    let fi = 1.0 - (1.0 - f) / (eta * eta);
    let d = d.clamp(Rgb::ZERO, Rgb::ONE);
    let kd = if nonlinear {
        d * (1.0 - fi) / (Rgb::ONE - d * fi)
    } else {
        d
    };
    (kd * (1.0 - f), f)
}

/// The materials of pbrt-v4 ("File Format: Materials"); `none` and the empty name also
/// mean no surface.
const PBRT_MATERIALS: &[&str] = &[
    "coateddiffuse",
    "coatedconductor",
    "conductor",
    "dielectric",
    "diffuse",
    "diffusetransmission",
    "hair",
    "interface",
    "measured",
    "mix",
    "subsurface",
    "thindielectric",
];

/// The texture classes of pbrt-v4 ("File Format: Textures").
pub(crate) const PBRT_TEXTURES: &[&str] = &[
    "bilerp",
    "checkerboard",
    "constant",
    "directionmix",
    "dots",
    "fbm",
    "imagemap",
    "marble",
    "mix",
    "ptex",
    "scale",
    "windy",
    "wrinkled",
];

/// The parameter types a spectrum-or-texture value may have.
const SPECTRUM_OR_TEXTURE: &[&str] = &["rgb", "color", "spectrum", "texture", "float", "blackbody"];

/// Largest Phong exponent a smooth surface gets.
const MAX_PHONG: f32 = 10_000.0;

/// Phong exponent for a pbrt roughness (see the module doc).
pub fn phong_exponent(roughness: f64, remap: bool) -> f32 {
    let alpha = if remap {
        roughness.max(0.0).sqrt()
    } else {
        roughness.max(0.0)
    };
    if alpha <= 1e-3 {
        return MAX_PHONG;
    }
    (((2.0 / (alpha * alpha) - 2.0) / 4.0) as f32).clamp(0.0, MAX_PHONG)
}

impl Importer {
    /// RGB of a spectrum-valued parameter (`rgb`, `blackbody`, `spectrum`, `float`).
    pub(crate) fn spectrum(&mut self, p: &Param, at: &At) -> Result<Rgb> {
        let bad = |msg: String| Error::input(&at.0, Some(p.line), msg);
        let name = &p.name;
        let rgb = match (&p.value, p.ty.as_str()) {
            (Value::Nums(v), "rgb" | "color") if v.len() == 3 => {
                Rgb::new(v[0] as f32, v[1] as f32, v[2] as f32)
            }
            (Value::Nums(v), "blackbody") if !v.is_empty() => {
                let scale = v.get(1).copied().unwrap_or(1.0) as f32;
                super::spectrum::blackbody(v[0]).ok_or_else(|| {
                    bad(format!("{name}: blackbody temperature {} is invalid", v[0]))
                })? * scale
            }
            (Value::Nums(v), "float") if v.len() == 1 => Rgb::splat(v[0] as f32),
            (Value::Nums(v), "spectrum") => super::spectrum::sampled(v).ok_or_else(|| {
                bad(format!(
                    "{name}: a sampled spectrum needs increasing (wavelength, value) pairs"
                ))
            })?,
            (Value::Strs(v), "spectrum") if v.len() == 1 => match super::spectrum::named(&v[0]) {
                Some(c) => c,
                None => {
                    self.warn(
                        at,
                        p.line,
                        format!("{name}: unknown named spectrum {}: using 1", excerpt(&v[0])),
                    );
                    Rgb::ONE
                }
            },
            _ => {
                return Err(bad(format!(
                    "{name}: cannot read a \"{}\" value as a spectrum",
                    p.ty
                )))
            }
        };
        if !rgb.is_finite() {
            return Err(bad(format!("{name} is not finite")));
        }
        Ok(rgb)
    }

    /// A spectrum parameter or `default` when absent.
    pub(crate) fn spectrum_or(
        &mut self,
        ps: &Params,
        name: &str,
        default: Rgb,
        at: &At,
    ) -> Result<Rgb> {
        match ps.get(name, &["rgb", "color", "blackbody", "spectrum", "float"]) {
            Some(p) => self.spectrum(p, at),
            None => Ok(default),
        }
    }

    /// The texture `n` of `kind` that the parameter `param` at `at` (its line) names, if
    /// it is defined. One of the other kind is an error naming it; inside a `Texture`
    /// statement an undefined one is an error (pbrt-v4 creates textures in order, so a
    /// texture cannot name itself or a later one); elsewhere it is resolved when the
    /// parse ends ([`Importer::check_textures`]).
    pub(crate) fn texture_ref(
        &mut self,
        n: &str,
        kind: TexKind,
        param: &str,
        at: &At,
    ) -> Result<Option<Tex>> {
        let key = (kind, n.to_string());
        if let Some(t) = self
            .typed_textures
            .get(&key)
            .or_else(|| self.textures.get(n))
        {
            return Ok(Some(*t));
        }
        if self
            .typed_textures
            .contains_key(&(kind.other(), n.to_string()))
        {
            return Err(Error::input(
                &at.0,
                Some(at.1),
                format!(
                    "{param}: texture {} is a {} texture, where a {} texture is needed",
                    excerpt(n),
                    kind.other().word(),
                    kind.word()
                ),
            ));
        }
        if self.defining_texture {
            return Err(Error::input(
                &at.0,
                Some(at.1),
                format!(
                    "{param}: {} texture {} is not defined (a texture can name only textures defined before it)",
                    kind.word(),
                    excerpt(n)
                ),
            ));
        }
        self.undefined_textures
            .push((n.to_string(), kind, at.clone(), param.to_string()));
        Ok(None)
    }

    /// A texturable parameter: a `texture` reference of `kind`, or a spectrum/float value.
    pub(crate) fn texturable(
        &mut self,
        ps: &Params,
        name: &str,
        default: Rgb,
        kind: TexKind,
        at: &At,
    ) -> Result<Tex> {
        if let Some(p) = ps.get(name, &["texture"]) {
            let Value::Strs(v) = &p.value else {
                return Ok(Tex::Const(default));
            };
            let n = v.first().map_or("", String::as_str);
            // One defined further on is approximated by the default here.
            let t = self.texture_ref(n, kind, name, &(at.0.clone(), p.line))?;
            return Ok(t.unwrap_or(Tex::Const(default)));
        }
        Ok(Tex::Const(self.spectrum_or(ps, name, default, at)?))
    }

    /// Whether the float-texture parameter `name` (a constant `float` or a `texture`) is
    /// given; a texture it names must be defined as any other.
    pub(crate) fn float_texture_given(&mut self, ps: &Params, name: &str, at: &At) -> Result<bool> {
        let Some(p) = ps.get(name, &["float", "texture"]) else {
            return Ok(false);
        };
        if let (Value::Strs(v), "texture") = (&p.value, p.ty.as_str()) {
            let n = v.first().map_or("", String::as_str);
            self.texture_ref(n, TexKind::Float, name, &(at.0.clone(), p.line))?;
        }
        Ok(true)
    }

    /// A float parameter that may be a texture; an image texture counts as its mean.
    fn scalar(&mut self, ps: &Params, name: &str, default: f64, at: &At) -> Result<f64> {
        Ok(
            match self.texturable(ps, name, Rgb::splat(default as f32), TexKind::Float, at)? {
                Tex::Const(c) => f64::from(c.x),
                Tex::Image(id) => {
                    let t = &self.data.textures[id as usize];
                    let mean = t.texels.iter().copied().sum::<Rgb>() / t.texels.len().max(1) as f32;
                    self.approx(at, format!("{name}: image texture replaced by its mean"));
                    f64::from(crate::math::luminance(mean))
                }
            },
        )
    }

    fn roughness(&mut self, ps: &Params, at: &At) -> Result<f32> {
        let remap = ps.bool_or("remaproughness", true);
        let given = |k| ps.get(k, &["float", "texture"]).is_some();
        let (r, u, v) = (given("roughness"), given("uroughness"), given("vroughness"));
        let r = match (r, u || v) {
            (true, _) | (false, false) => self.scalar(ps, "roughness", 0.0, at)?,
            (false, true) => {
                let (u, v) = (
                    self.scalar(ps, "uroughness", 0.0, at)?,
                    self.scalar(ps, "vroughness", 0.0, at)?,
                );
                if (u - v).abs() > 1e-6 {
                    self.approx(at, "anisotropic roughness averaged");
                }
                0.5 * (u + v)
            }
        };
        Ok(phong_exponent(r, remap))
    }

    /// Converts a material; `None` for `interface` (the shape is invisible).
    pub(crate) fn material(
        &mut self,
        ty: &str,
        name: &str,
        ps: &Params,
        at: &At,
    ) -> Result<Option<u32>> {
        let mut m = Material::default_named(name);
        let eta_of = |me: &mut Importer| -> Result<f32> {
            Ok(me.spectrum_or(ps, "eta", Rgb::splat(1.5), at)?.x.max(1.0))
        };
        match ty {
            "interface" | "none" | "" => return Ok(None),
            "diffuse" | "diffusetransmission" => {
                let default = if ty == "diffuse" { 0.5 } else { 0.25 };
                self.set_kd(&mut m, ps, default, at)?;
                if ty == "diffusetransmission" {
                    self.approx(at, "diffusetransmission: transmission dropped");
                    ps.ignore("transmittance");
                    ps.ignore("scale");
                }
            }
            "coateddiffuse" => {
                self.set_kd(&mut m, ps, 0.5, at)?;
                let (kd, ks) = coated_albedos(m.kd, eta_of(self)?, ps.bool_or("nonlinear", true));
                if m.kd_texture.is_some() {
                    self.approx(
                        at,
                        "coateddiffuse reflectance texture not dimmed by the coat",
                    );
                } else {
                    m.kd = kd;
                }
                m.ks = Rgb::splat(ks);
                m.ns = self.roughness(ps, at)?;
                for k in ["thickness", "albedo", "g", "maxdepth", "nsamples"] {
                    ps.ignore(k);
                }
                self.approx(at, "coateddiffuse as Lambert + Phong coat");
            }
            "conductor" | "coatedconductor" => {
                let pre = if ty == "conductor" { "" } else { "conductor." };
                let refl = format!("{pre}reflectance");
                m.kd = Rgb::ZERO;
                m.ks = if ps.get(&refl, SPECTRUM_OR_TEXTURE).is_some() {
                    // pbrt-v4 accepts `eta` and `k` beside `reflectance`, which wins.
                    for k in ["eta", "k"] {
                        ps.get(&format!("{pre}{k}"), SPECTRUM_OR_TEXTURE);
                    }
                    match self.texturable(ps, &refl, Rgb::ONE, TexKind::Spectrum, at)? {
                        Tex::Const(c) => c,
                        Tex::Image(_) => {
                            self.approx(at, "conductor reflectance texture dropped");
                            Rgb::splat(0.8)
                        }
                    }
                } else {
                    let cu = |s| super::spectrum::named(s).unwrap_or(Rgb::ONE);
                    let eta = self.spectrum_or(ps, &format!("{pre}eta"), cu("metal-Cu-eta"), at)?;
                    let k = self.spectrum_or(ps, &format!("{pre}k"), cu("metal-Cu-k"), at)?;
                    super::spectrum::fresnel_f0(eta, k)
                };
                if ty == "coatedconductor" {
                    for k in [
                        "interface.roughness",
                        "interface.uroughness",
                        "interface.vroughness",
                        "interface.eta",
                        "thickness",
                        "albedo",
                        "g",
                        "maxdepth",
                        "nsamples",
                    ] {
                        ps.ignore(k);
                    }
                    for k in ["conductor.uroughness", "conductor.vroughness"] {
                        if ps.get(k, &["float", "texture"]).is_some() {
                            self.approx(at, format!("coatedconductor {k} ignored"));
                        }
                    }
                    let r = self.scalar(ps, "conductor.roughness", 0.0, at)?;
                    m.ns = phong_exponent(r, ps.bool_or("remaproughness", true));
                } else {
                    m.ns = self.roughness(ps, at)?;
                }
                if ty == "conductor" && m.ns >= MAX_PHONG {
                    // Smooth: a mirror that paths follow (crate::scene::specular).
                    m.specular = Some(Specular::Mirror {
                        f0: m.ks.clamp(Rgb::ZERO, Rgb::ONE),
                    });
                    m.ks = Rgb::ZERO;
                    self.approx(
                        at,
                        "smooth conductor as a mirror, Schlick's Fresnel of its normal-incidence reflectance",
                    );
                } else {
                    self.approx(
                        at,
                        format!("{ty} as a Phong lobe of its normal-incidence Fresnel reflectance"),
                    );
                }
            }
            "dielectric" | "thindielectric" => {
                // The index at the middle of the visible range (no dispersion).
                let eta = self.spectrum_or(ps, "eta", Rgb::splat(1.5), at)?.y;
                if !(eta.is_finite() && eta > 0.0) {
                    return Err(Error::input(
                        &at.0,
                        Some(at.1),
                        format!(
                            "material {}: \"eta\" must be finite and > 0, not {eta}",
                            excerpt(ty)
                        ),
                    ));
                }
                if self.roughness(ps, at)? < MAX_PHONG {
                    self.approx(at, format!("rough {ty} rendered smooth"));
                }
                m.kd = Rgb::ZERO;
                m.specular = Some(Specular::Glass {
                    eta,
                    thin: ty == "thindielectric",
                });
            }
            other => {
                self.known_type(at, "material", other, PBRT_MATERIALS)?;
                self.approx(
                    at,
                    format!("material {} unsupported: grey Lambert", excerpt(other)),
                );
                for p in &ps.list {
                    ps.ignore(&p.name);
                }
            }
        }
        // pbrt-v4: `displacement` is a float texture (a constant `float` too), `normalmap`
        // a file name.
        if self.float_texture_given(ps, "displacement", at)? {
            self.approx(at, "displacement ignored");
        }
        if ps.get("normalmap", &["string"]).is_some() {
            self.approx(at, "normalmap ignored");
        }
        self.report_unused(ps, at, &format!("material {}", excerpt(ty)))?;
        if !(m.kd.is_finite()
            && m.ks.is_finite()
            && m.kd.min_element() >= 0.0
            && m.ks.min_element() >= 0.0)
        {
            return Err(Error::input(
                &at.0,
                Some(at.1),
                format!(
                    "material {}: reflectance must be finite and >= 0",
                    excerpt(ty)
                ),
            ));
        }
        let sum = (m.kd + m.ks).max_element();
        if sum > 1.0 {
            m.kd /= sum;
            m.ks /= sum;
        }
        self.data.materials.push(m);
        Ok(Some((self.data.materials.len() - 1) as u32))
    }

    fn set_kd(&mut self, m: &mut Material, ps: &Params, default: f32, at: &At) -> Result<()> {
        match self.texturable(
            ps,
            "reflectance",
            Rgb::splat(default),
            TexKind::Spectrum,
            at,
        )? {
            Tex::Const(c) => m.kd = c.clamp(Rgb::ZERO, Rgb::ONE),
            Tex::Image(id) => m.kd_texture = Some(self.reflectance_texture(id)),
        }
        Ok(())
    }
}
