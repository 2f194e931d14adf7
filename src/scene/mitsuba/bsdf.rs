//! Mitsuba BSDFs and textures ("Plugin reference: BSDFs, Textures" of the Mitsuba 3
//! documentation) as pbrt-v4 material parameters, so that they are mapped onto the
//! renderer's Lambert + Phong family by the pbrt importer ([`crate::scene::pbrt`]) with
//! its approximations and warnings:
//!
//! | Mitsuba | pbrt mapping |
//! |---|---|
//! | `diffuse` | `diffuse`, `reflectance` (spectrum or texture) |
//! | `plastic`, `roughplastic` | `coateddiffuse`: `diffuse_reflectance`, `eta = int_ior/ext_ior`, `alpha` as the roughness, `nonlinear` (default false) |
//! | `conductor`, `roughconductor` | `conductor` (smooth: a mirror): `material` (Au, Ag, Al, Cu, CuZn) or `eta`/`k`, else `specular_reflectance` (Mitsuba 3's `none`: a perfect mirror) |
//! | `dielectric`, `roughdielectric`, `thindielectric` | `dielectric`/`thindielectric` (smooth glass), `eta = int_ior/ext_ior` |
//! | `twosided` | its (front) BSDF: the renderer's surfaces are two-sided |
//! | `mask`, `bumpmap`, `normalmap`, `blendbsdf` | the (first) nested BSDF, warned |
//! | `null` | no surface: the shape is not rendered |
//!
//! Mitsuba's `alpha` is the microfacet width itself, so it is handed over with
//! `remaproughness` off. A one-sided BSDF is black from behind in Mitsuba; here both sides
//! reflect (an approximation listed once). Textures: `bitmap` (`filename`, `raw` for
//! linear data), anything else a constant (`checkerboard` its mean colour); a missing image
//! is a warning and a constant 0.5.

use super::props::{colour, need_type, Props};
use super::{reason, Loader, Object, Src};
use crate::math::Rgb;
use crate::scene::import::materials::Tex;
use crate::scene::import::params::{Param, Params, Value};
use crate::util::error::Result;
use roxmltree::Node;

/// A named index of refraction (the Mitsuba 3 documentation's IOR table).
fn ior_named(name: &str) -> Option<f64> {
    Some(match name.trim().to_ascii_lowercase().as_str() {
        "vacuum" => 1.0,
        "helium" => 1.000_036,
        "hydrogen" => 1.000_132,
        "air" => 1.000_277,
        "carbon dioxide" => 1.000_45,
        "water" => 1.3330,
        "acetone" => 1.36,
        "ethanol" => 1.361,
        "carbon tetrachloride" => 1.461,
        "glycerol" => 1.4729,
        "benzene" => 1.501,
        "silicone oil" => 1.520_45,
        "bromine" => 1.661,
        "water ice" => 1.31,
        "fused quartz" => 1.458,
        "pyrex" => 1.470,
        "acrylic glass" => 1.49,
        "polypropylene" => 1.49,
        "bk7" => 1.5046,
        "sodium chloride" => 1.544,
        "amber" => 1.55,
        "pet" => 1.5750,
        "diamond" => 2.419,
        _ => return None,
    })
}

impl Loader {
    /// An index of refraction: a number or a name from the table.
    fn ior(&self, src: &Src, p: &Props, name: &str, default: f64) -> Result<f64> {
        let Some(n) = p.get(name) else {
            return Ok(default);
        };
        let v = self.value(src, n)?;
        let x = v.trim().parse::<f64>().ok().or_else(|| ior_named(&v));
        match x {
            Some(x) if x.is_finite() && x > 0.0 => Ok(x),
            _ => Err(src.error(n, format!("{name}: {v:?} is not an index of refraction"))),
        }
    }

    /// A spectrum or texture property as a pbrt parameter called `pbrt_name`, or `None`
    /// when absent.
    fn spectral(
        &mut self,
        src: &Src,
        p: &Props,
        name: &str,
        pbrt_name: &str,
    ) -> Result<Option<Param>> {
        let Some(n) = p.get(name) else {
            return Ok(None);
        };
        let line = src.line(n);
        let tex = match n.tag_name().name() {
            "texture" => self.texture(src, n)?,
            "ref" => match self.reference(src, n)? {
                Object::Texture(t) => t,
                _ => return Err(src.error(n, format!("{name}: the ref is not a texture"))),
            },
            tag => match colour(self, src, n)? {
                Some(c) => {
                    let v = Value::Nums(c.to_array().map(f64::from).to_vec());
                    return Ok(Some(Param::new("rgb", pbrt_name, v, line)));
                }
                None => return Err(src.error(n, format!("{name}: <{tag}> is not a spectrum"))),
            },
        };
        Ok(Some(Param::new(
            "texture",
            pbrt_name,
            Value::Strs(vec![tex]),
            line,
        )))
    }

    /// A float property as a pbrt `float` parameter.
    fn float_param(
        &self,
        src: &Src,
        p: &Props,
        name: &str,
        pbrt_name: &str,
        default: Option<f64>,
    ) -> Result<Option<Param>> {
        let line = p.get(name).map_or(0, |n| src.line(n));
        Ok(p.float(self, src, name)?
            .or(default)
            .map(|v| Param::new("float", pbrt_name, Value::Nums(vec![v]), line)))
    }

    /// Reads a `<bsdf>` into a material index (`None`: `null`, not rendered).
    pub(super) fn bsdf(&mut self, src: &Src, n: Node) -> Result<Option<u32>> {
        self.nest(src, n)?;
        let r = self.bsdf_inner(src, n);
        self.depth -= 1;
        r
    }

    fn bsdf_inner(&mut self, src: &Src, n: Node) -> Result<Option<u32>> {
        let ty = self
            .attr(src, n, "type")?
            .ok_or_else(|| need_type(src, n))?;
        let at = src.at(n);
        let p = Props::of(self, src, n)?;
        let name = self.attr(src, n, "id")?.unwrap_or_else(|| ty.clone());
        let mut nested = Vec::new();
        for o in &p.objects {
            match o.tag_name().name() {
                "bsdf" => nested.push(self.bsdf(src, *o)?),
                "ref" => match self.reference(src, *o)? {
                    Object::Bsdf(m) => nested.push(m),
                    _ => return Err(src.error(*o, "the ref in a <bsdf> is not a bsdf")),
                },
                _ => self.stray(src, *o, &format!("bsdf {ty:?}")),
            }
        }
        let wrapper = matches!(
            ty.as_str(),
            "twosided" | "mask" | "bumpmap" | "normalmap" | "blendbsdf"
        );
        if wrapper {
            let Some(&first) = nested.first() else {
                return Err(src.error(n, format!("bsdf {ty:?} needs a nested <bsdf>")));
            };
            match ty.as_str() {
                "twosided" if nested.len() > 1 => self
                    .imp
                    .approx(&at, "twosided with two bsdfs: the front one on both sides"),
                "twosided" => {}
                "mask" => {
                    p.ignore(&["opacity"]);
                    self.imp.approx(&at, "mask: opacity ignored (opaque)");
                }
                "blendbsdf" => {
                    p.ignore(&["weight"]);
                    self.imp.approx(&at, "blendbsdf: the first bsdf only");
                }
                _ => {
                    p.ignore(&["scale", "flip_invert"]);
                    self.imp
                        .approx(&at, format!("{ty} ignored: the nested bsdf only"));
                }
            }
            // Textures given as properties (a bump map, a mask's opacity) are not read.
            self.report(src, &p, &format!("bsdf {ty:?}"));
            return Ok(first);
        }
        if !nested.is_empty() {
            self.imp
                .warn(&at, at.1, format!("bsdf {ty:?}: nested bsdfs ignored"));
        }
        let mut list: Vec<Option<Param>> = Vec::new();
        let rough = ty.starts_with("rough");
        let alpha = |me: &Loader, list: &mut Vec<Option<Param>>| -> Result<()> {
            let default = if rough { 0.1 } else { 0.0 };
            if p.get("alpha_u").is_some() {
                list.push(me.float_param(src, &p, "alpha_u", "uroughness", Some(default))?);
                list.push(me.float_param(src, &p, "alpha_v", "vroughness", Some(default))?);
            } else {
                list.push(me.float_param(src, &p, "alpha", "roughness", Some(default))?);
            }
            list.push(Some(Param::new(
                "bool",
                "remaproughness",
                Value::Bools(vec![false]),
                at.1,
            )));
            p.ignore(&["distribution", "sample_visible"]);
            Ok(())
        };
        let eta = |me: &Loader, default: f64| -> Result<Option<Param>> {
            let int = me.ior(src, &p, "int_ior", default)?;
            let ext = me.ior(src, &p, "ext_ior", 1.000_277)?;
            Ok(Some(Param::new(
                "float",
                "eta",
                Value::Nums(vec![int / ext]),
                at.1,
            )))
        };
        let pbrt_ty = match ty.as_str() {
            "diffuse" => {
                list.push(self.spectral(src, &p, "reflectance", "reflectance")?);
                "diffuse"
            }
            "plastic" | "roughplastic" => {
                list.push(self.spectral(src, &p, "diffuse_reflectance", "reflectance")?);
                list.push(eta(self, 1.49)?);
                alpha(self, &mut list)?;
                self.not_one(src, &p, "specular_reflectance", &ty)?;
                let nonlinear = p.bool_or(self, src, "nonlinear", false)?;
                list.push(Some(Param::new(
                    "bool",
                    "nonlinear",
                    Value::Bools(vec![nonlinear]),
                    at.1,
                )));
                "coateddiffuse"
            }
            "conductor" | "roughconductor" => {
                alpha(self, &mut list)?;
                // Mitsuba 0.6's default conductor is copper, Mitsuba 3's a perfect mirror.
                let default = if self.version == 0 { "Cu" } else { "none" };
                let material = p.string(self, src, "material")?;
                let has_eta = p.get("eta").is_some();
                let mat = material.unwrap_or_else(|| default.to_string());
                if has_eta {
                    list.push(self.spectral(src, &p, "eta", "eta")?);
                    list.push(self.spectral(src, &p, "k", "k")?);
                    self.not_one(src, &p, "specular_reflectance", &ty)?;
                } else if mat == "none" {
                    list.push(
                        self.spectral(src, &p, "specular_reflectance", "reflectance")?
                            .or(Some(Param::new(
                                "rgb",
                                "reflectance",
                                Value::Nums(vec![1.0; 3]),
                                at.1,
                            ))),
                    );
                } else {
                    let known = ["Au", "Ag", "Al", "Cu", "CuZn"].contains(&mat.as_str());
                    let m = if known {
                        mat.as_str()
                    } else {
                        self.imp.approx(
                            &at,
                            format!("conductor material {mat:?} unknown here: copper used"),
                        );
                        "Cu"
                    };
                    for (k, part) in [("eta", "eta"), ("k", "k")] {
                        let v = Value::Strs(vec![format!("metal-{m}-{part}")]);
                        list.push(Some(Param::new("spectrum", k, v, at.1)));
                    }
                    self.not_one(src, &p, "specular_reflectance", &ty)?;
                }
                "conductor"
            }
            "dielectric" | "roughdielectric" | "thindielectric" => {
                list.push(eta(self, 1.5046)?);
                if ty == "thindielectric" {
                    list.push(Some(Param::new(
                        "float",
                        "roughness",
                        Value::Nums(vec![0.0]),
                        at.1,
                    )));
                } else {
                    alpha(self, &mut list)?;
                }
                p.ignore(&["specular_reflectance", "specular_transmittance"]);
                if ty == "thindielectric" {
                    "thindielectric"
                } else {
                    "dielectric"
                }
            }
            "null" => {
                self.report(src, &p, "bsdf \"null\"");
                return Ok(None);
            }
            other => {
                self.report(src, &p, &format!("bsdf {other:?}"));
                // The pbrt mapping's fallback: grey Lambert, warned.
                return self.imp.material(other, &name, &Params::default(), &at);
            }
        };
        self.report(src, &p, &format!("bsdf {ty:?}"));
        let params = Params {
            list: list.into_iter().flatten().collect(),
        };
        if !self.in_twosided(n) {
            self.imp.approx(&at, "one-sided bsdf rendered two-sided");
        }
        self.imp.material(pbrt_ty, &name, &params, &at)
    }

    /// Whether `n`'s parent is a `twosided` bsdf.
    fn in_twosided(&self, n: Node) -> bool {
        n.parent_element().is_some_and(|p| {
            p.tag_name().name() == "bsdf" && p.attribute("type") == Some("twosided")
        })
    }

    /// Warns when a spectrum that scales a lobe is given other than 1.
    fn not_one(&mut self, src: &Src, p: &Props, name: &str, ty: &str) -> Result<()> {
        if let Some(n) = p.get(name) {
            let c = colour(self, src, n)?;
            if c != Some(Rgb::ONE) {
                let at = src.at(n);
                self.imp.approx(&at, format!("{ty} {name} ignored"));
            }
        }
        Ok(())
    }

    /// Reads a `<texture>` and returns its name in the importer's texture table.
    pub(super) fn texture(&mut self, src: &Src, n: Node) -> Result<String> {
        let (ty, at, p) = self.leaf(src, n, "texture")?;
        let tex = match ty.as_str() {
            "bitmap" => {
                let Some(file) = p.string(self, src, "filename")? else {
                    return Err(src.error(n, "texture \"bitmap\": needs a filename"));
                };
                let path = src.relative(&file);
                let raw = p.bool_or(self, src, "raw", false)?;
                p.ignore(&["filter_type", "wrap_mode", "format", "accurate"]);
                if p.get("to_uv").is_some() {
                    self.imp.approx(&at, "texture to_uv ignored");
                }
                let read = match crate::util::input::regular_file(&path) {
                    Err(r) => Err(r.to_string()),
                    Ok(_) => self
                        .imp
                        .load_image(&path, raw, 1.0, &at)?
                        .map_err(|e| reason(&e)),
                };
                match read {
                    Ok(id) => Tex::Image(id),
                    Err(why) if self.imp.strict => {
                        return Err(src.error(
                            n,
                            format!("texture \"bitmap\": filename \"{file}\": {why} (--strict)"),
                        ))
                    }
                    Err(why) => {
                        self.imp.warn(
                            &at,
                            at.1,
                            format!("texture \"bitmap\": filename \"{file}\": {why}: using a constant 0.5"),
                        );
                        Tex::Const(Rgb::splat(0.5))
                    }
                }
            }
            "checkerboard" => {
                let mut c = [Rgb::splat(0.4), Rgb::splat(0.2)];
                for (k, key) in ["color0", "color1"].iter().enumerate() {
                    if let Some(v) = p.get(key) {
                        c[k] = colour(self, src, v)?.unwrap_or(c[k]);
                    }
                }
                p.ignore(&["to_uv"]);
                self.imp
                    .approx(&at, "checkerboard texture replaced by its mean colour");
                Tex::Const((c[0] + c[1]) * 0.5)
            }
            other => {
                p.ignore(&p.list.iter().map(|q| q.name.as_str()).collect::<Vec<_>>());
                self.imp
                    .approx(&at, format!("texture {other:?} unsupported: constant 0.5"));
                Tex::Const(Rgb::splat(0.5))
            }
        };
        self.report(src, &p, &format!("texture {ty:?}"));
        self.textures += 1;
        let name = format!("mitsuba texture {}", self.textures);
        self.imp.textures.insert(name.clone(), tex);
        Ok(name)
    }

    /// The default BSDF (diffuse, reflectance 0.5).
    pub(super) fn default_bsdf(&mut self) -> u32 {
        if let Some(m) = self.default_bsdf {
            return m;
        }
        let materials = &mut self.imp.data.materials;
        materials.push(crate::scene::Material::default_named("mitsuba default"));
        let m = (materials.len() - 1) as u32;
        self.default_bsdf = Some(m);
        m
    }
}
