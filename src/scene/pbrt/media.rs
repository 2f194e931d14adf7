//! Participating media of pbrt scenes. The renderer has one homogeneous, isotropic,
//! grey medium ([`crate::scene::medium`]); a pbrt-v4 `MakeNamedMedium "homogeneous"` maps
//! onto it when the camera sits in it (`MediumInterface` before `Camera`: pbrt's camera
//! medium is the current outside medium). Media bounded by shapes (`MediumInterface` on
//! a shape, e.g. the inside of glass) are not imported: the shapes' surfaces stay.

use super::{At, Parser};
use crate::math::{luminance, Rgb};
use crate::scene::import::params::{excerpt, Params};
use crate::scene::Medium;
use crate::util::error::{Error, Result};

/// A named medium as the renderer can hold it (`σa`, `σs`, the approximations it needs,
/// reported where it is used, and where it was made): `None` when it cannot.
pub type MediumDef = Option<(f32, f32, Vec<&'static str>, At)>;

impl Parser {
    /// `MakeNamedMedium "name" "string type" "homogeneous" …`.
    pub(crate) fn make_medium(&mut self, name: &str, ps: &Params, at: &At) -> Result<()> {
        let ty = ps.string("type").unwrap_or("").to_string();
        let def = if ty == "homogeneous" {
            let scale = ps.float_or("scale", 1.0) as f32;
            let sa = self.imp.spectrum_or(ps, "sigma_a", Rgb::ONE, at)? * scale;
            let ss = self.imp.spectrum_or(ps, "sigma_s", Rgb::ONE, at)? * scale;
            let ok = |c: Rgb| c.is_finite() && c.min_element() >= 0.0;
            if !(ok(sa) && ok(ss)) {
                return Err(Error::input(
                    &at.0,
                    Some(at.1),
                    format!(
                        "medium {}: sigma_a and sigma_s times scale must be finite and >= 0",
                        excerpt(name)
                    ),
                ));
            }
            let grey = |c: Rgb| (c - Rgb::splat(c.x)).abs().max_element() <= 1e-6 * c.max_element();
            let mut approx = Vec::new();
            if !(grey(sa) && grey(ss)) {
                approx.push("coloured medium made grey (luminance)");
            }
            if ps.float("g").is_some_and(|g| g != 0.0) {
                approx.push("anisotropic medium made isotropic");
            }
            if ps.get("Le", &["rgb", "spectrum", "blackbody"]).is_some() {
                approx.push("medium emission ignored");
            }
            ps.ignore("preset");
            ps.ignore("Lescale");
            Some((luminance(sa), luminance(ss), approx, at.clone()))
        } else {
            self.imp.warn(
                at,
                at.1,
                format!(
                    "medium {} of type {} unsupported: ignored",
                    excerpt(name),
                    excerpt(&ty)
                ),
            );
            for p in &ps.list {
                ps.ignore(&p.name);
            }
            None
        };
        self.imp
            .report_unused(ps, at, &format!("medium {}", excerpt(name)))?;
        self.media.insert(name.to_string(), def);
        Ok(())
    }

    /// The medium the camera is in, if it maps.
    pub(crate) fn camera_medium(&mut self) -> Option<Medium> {
        let (name, at) = self.imp.options.camera_medium.clone()?;
        match self.media.get(&name).cloned() {
            Some(Some((sa, ss, approx, made))) => {
                for a in approx {
                    self.imp.approx(&made, a);
                }
                Some(Medium::new(sa, ss, None, 4))
            }
            Some(None) => None,
            None => {
                self.imp.warn(
                    &at,
                    at.1,
                    format!("camera medium {} was never made: ignored", excerpt(&name)),
                );
                None
            }
        }
    }
}
