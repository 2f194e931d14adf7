//! pbrt-v4 textures ("File Format: Textures") as the material model can hold them
//! ([`Tex`]): a constant, or an image (the file's texels, `scale`d, inverted or mixed
//! with a constant as the class says), checked against [`crate::util::limits`] once final.
//! Float and spectrum textures are separate namespaces, as in pbrt-v4; a texture named
//! before it is defined is resolved (or refused) once the scene is read.

use super::materials::{Tex, TexKind, PBRT_TEXTURES};
use super::params::{excerpt, Params};
use super::{At, Importer};
use crate::math::Rgb;
use crate::scene::material::Texture;
use crate::util::error::{Error, Result};
use std::path::Path;

impl Importer {
    /// Once every file is read: a texture a material named but no `Texture` statement
    /// defined is an error, like an undefined named material; one defined after its use
    /// is a warning (the material took its constant default).
    pub(crate) fn check_textures(&mut self) -> Result<()> {
        for (n, kind, at, param) in std::mem::take(&mut self.undefined_textures) {
            if !self.typed_textures.contains_key(&(kind, n.clone()))
                && !self.textures.contains_key(&n)
            {
                let other = if self.typed_textures.contains_key(&(kind.other(), n.clone())) {
                    format!(
                        " as a {} texture (it is a {} texture)",
                        kind.word(),
                        kind.other().word()
                    )
                } else {
                    String::new()
                };
                return Err(Error::input(
                    &at.0,
                    Some(at.1),
                    format!("{param}: texture {} was never defined{other}", excerpt(&n)),
                ));
            }
            self.approx(
                &at,
                format!(
                    "{param}: texture {} used before its Texture statement: a constant used",
                    excerpt(&n)
                ),
            );
        }
        Ok(())
    }

    /// `Texture "name" "spectrum"|"float" "class" params`.
    pub(crate) fn texture(
        &mut self,
        name: &str,
        kind: TexKind,
        class: &str,
        ps: &Params,
        at: &At,
    ) -> Result<()> {
        if self.typed_textures.contains_key(&(kind, name.to_string())) {
            // pbrt-v4: "Redefining texture".
            return Err(Error::input(
                &at.0,
                Some(at.1),
                format!(
                    "Redefining texture {} ({} textures are defined once in pbrt-v4)",
                    excerpt(name),
                    kind.word()
                ),
            ));
        }
        let tex = match class {
            "imagemap" => {
                let file = ps.string("filename").unwrap_or("");
                let path = at.0.parent().unwrap_or(Path::new(".")).join(file);
                let linear = match ps.string("encoding") {
                    None | Some("sRGB") => false,
                    Some("linear") => true,
                    Some(e) => {
                        self.approx(at, format!("texture encoding {} read as sRGB", excerpt(e)));
                        false
                    }
                };
                let scale = ps.float_or("scale", 1.0) as f32;
                let invert = ps.bool_or("invert", false);
                for k in [
                    "filter",
                    "maxanisotropy",
                    "wrap",
                    "mapping",
                    "uscale",
                    "vscale",
                    "udelta",
                    "vdelta",
                    "v1",
                    "v2",
                ] {
                    ps.ignore(k);
                }
                for k in ["uscale", "vscale"] {
                    if ps.float(k).is_some_and(|v| v != 1.0) {
                        self.approx(at, format!("texture {k} ignored"));
                    }
                }
                match self.load_image(&path, linear, scale, at)? {
                    Ok(id) if scale == 1.0 && !invert => {
                        self.image_paths.insert(id, path.clone());
                        Tex::Image(id)
                    }
                    Ok(id) => {
                        let t = self.map_texture(id, |c| {
                            // pbrt-v4's image texture: scale, invert, then clamp at zero.
                            let c = c * scale;
                            if invert {
                                (Rgb::ONE - c).max(Rgb::ZERO)
                            } else {
                                c
                            }
                        });
                        let how = if invert {
                            "after invert"
                        } else {
                            "after scale"
                        };
                        self.final_texels_bounded(t, name, &path, how, at)?;
                        t
                    }
                    Err(e) if self.strict => {
                        return Err(Error::input(
                            &at.0,
                            Some(at.1),
                            format!("texture {}: {e} (--strict)", excerpt(name)),
                        ))
                    }
                    Err(e) => {
                        self.warn(
                            at,
                            at.1,
                            format!("texture {}: {e}: using a constant 0.5", excerpt(name)),
                        );
                        Tex::Const(Rgb::splat(0.5))
                    }
                }
            }
            "constant" => Tex::Const(self.spectrum_or(ps, "value", Rgb::ONE, at)?),
            "scale" => {
                let t = self.texturable(ps, "tex", Rgb::ONE, kind, at)?;
                let s = self.texturable(ps, "scale", Rgb::ONE, TexKind::Float, at)?;
                let source = match (t, s) {
                    (Tex::Image(id), _) | (_, Tex::Image(id)) => self.image_paths.get(&id).cloned(),
                    _ => None,
                };
                let scaled = match (t, s) {
                    (Tex::Const(a), Tex::Const(b)) => Tex::Const(a * b),
                    (Tex::Image(id), Tex::Const(c)) | (Tex::Const(c), Tex::Image(id)) => {
                        self.map_texture(id, |t| t * c)
                    }
                    (Tex::Image(a), Tex::Image(_)) => {
                        self.approx(at, "scale of two image textures: second dropped");
                        Tex::Image(a)
                    }
                };
                let path = source.unwrap_or_else(|| at.0.clone());
                self.final_texels_bounded(scaled, name, &path, "after scale", at)?;
                scaled
            }
            other => {
                self.known_type(at, "texture", other, PBRT_TEXTURES)?;
                self.approx(
                    at,
                    format!("texture class {} unsupported: constant 0.5", excerpt(other)),
                );
                for p in &ps.list {
                    ps.ignore(&p.name);
                }
                Tex::Const(Rgb::splat(0.5))
            }
        };
        self.report_unused(ps, at, &format!("texture {}", excerpt(class)))?;
        self.typed_textures.insert((kind, name.to_string()), tex);
        Ok(())
    }

    /// Refuses the texture `name` made at `at` whose final texels (or value), `how` they
    /// came to be (after `invert`, after `scale`), are out of the bounds of
    /// [`super::images::texels_bounded`]; `path` is the image they come from. Its image is
    /// recorded as coming from `path`.
    fn final_texels_bounded(
        &mut self,
        t: Tex,
        name: &str,
        path: &Path,
        how: &str,
        at: &At,
    ) -> Result<()> {
        use crate::util::limits::{emission_ok, emission_rule, MAX_TEXEL};
        let prefix = format!("texture {} ({how})", excerpt(name));
        match t {
            Tex::Image(id) => {
                self.image_paths.insert(id, path.to_path_buf());
                super::images::texels_bounded(&self.data.textures[id as usize], path, 1.0, at)
                    .map_err(|e| match e {
                        Error::Input { location, message } => Error::Input {
                            location,
                            message: format!("{prefix}: {message}"),
                        },
                        other => other,
                    })
            }
            Tex::Const(c) if !emission_ok(c, MAX_TEXEL) => Err(Error::input(
                &at.0,
                Some(at.1),
                format!("{prefix}: the value {c} {}", emission_rule(MAX_TEXEL)),
            )),
            Tex::Const(_) => Ok(()),
        }
    }

    pub(crate) fn map_texture(&mut self, id: u32, f: impl Fn(Rgb) -> Rgb) -> Tex {
        let t = &self.data.textures[id as usize];
        let mapped = Texture {
            width: t.width,
            height: t.height,
            texels: t.texels.iter().map(|&c| f(c)).collect(),
        };
        self.data.textures.push(mapped);
        Tex::Image((self.data.textures.len() - 1) as u32)
    }
}
