//! Lights handed over as pbrt-v4 `LightSource` parameters, made into the renderer's
//! point, spot and directional lights and its environment ([`Lights`]).
//!
//! * Light `power` (and `illuminance` of distant and infinite lights) rescales the
//!   spectrum to that luminous total, as pbrt-v4 does: point `I = Φ/4π`, spot
//!   `I = Φ / (2π(1 − (cos θ_start + cos θ_end)/2))`, area `L = Φ/(π·A)`.
//! * `"infinite"`: a constant `L`, or an equal-area square image (EXR, PFM, …) resampled
//!   into the renderer's lat-long environment ([`super::envmap`]); one per scene.
//!
//! Every position and emitted value is checked against [`crate::util::limits`] where the light
//! is handed over, the error naming its statement.

use super::camera::position_checked;
use super::params::{excerpt, Params};
use super::{At, Importer};
use crate::math::{luminance, Rgb};
use crate::scene::environment::Environment;
use crate::scene::{DirectionalSource, PointLight, SpotLight, DEFAULT_ENV_VPLS};
use crate::util::error::{Error, Result};
use glam::{DMat4, DVec3};
use std::f64::consts::PI;
use std::path::Path;

/// The analytic lights and the environment handed over so far.
#[derive(Default)]
pub struct Lights {
    pub(crate) point: Vec<PointLight>,
    pub(crate) spot: Vec<SpotLight>,
    pub(crate) directional: Vec<DirectionalSource>,
    pub(crate) environment: Option<Environment>,
}

/// Rescales `c` to luminance `target` (pbrt-v4's `power`/`illuminance`).
pub(crate) fn to_luminance(c: Rgb, target: f64, at: &At) -> Result<Rgb> {
    let y = luminance(c);
    if y <= 0.0 {
        return Err(Error::input(
            &at.0,
            Some(at.1),
            "power given for a light of zero luminance",
        ));
    }
    Ok(c * (target / f64::from(y)) as f32)
}

pub(crate) fn emission_checked(what: &str, c: Rgb, at: &At) -> Result<Rgb> {
    use crate::util::limits::{emission_ok, emission_rule, MAX_EMISSION};
    if emission_ok(c, MAX_EMISSION) {
        Ok(c)
    } else {
        Err(Error::input(
            &at.0,
            Some(at.1),
            format!("{what} {c} {}", emission_rule(MAX_EMISSION)),
        ))
    }
}

/// `v` (light space) as a unit direction in the world.
fn direction(what: &str, ctm: DMat4, v: DVec3, at: &At) -> Result<DVec3> {
    let d = ctm.transform_vector3(v).normalize_or_zero();
    if d == DVec3::ZERO || !d.is_finite() {
        return Err(Error::input(
            &at.0,
            Some(at.1),
            format!("{what}: from and to coincide"),
        ));
    }
    Ok(d)
}

impl Importer {
    /// `LightSource`.
    pub(crate) fn light(&mut self, ty: &str, ps: &Params, at: &At) -> Result<()> {
        let ctm = self.state.ctm;
        let scale = ps.float_or("scale", 1.0) as f32;
        let power = ps.float("power").filter(|&p| p > 0.0);
        let from = ps.vec3("from").unwrap_or(DVec3::ZERO);
        let to = ps.vec3("to").unwrap_or(DVec3::Z);
        match ty {
            "point" => {
                let mut i = self.spectrum_or(ps, "I", Rgb::ONE, at)? * scale;
                if let Some(p) = power {
                    i = to_luminance(i, p / (4.0 * PI), at)?;
                }
                let position = position_checked("point light", ctm.transform_point3(from), at)?;
                let intensity = emission_checked("point light I", i, at)?;
                self.lights.point.push(PointLight {
                    position,
                    intensity,
                });
            }
            "spot" => {
                let mut i = self.spectrum_or(ps, "I", Rgb::ONE, at)? * scale;
                let cone = ps.float_or("coneangle", 30.0);
                let delta = ps.float_or("conedelta", 5.0);
                if !(cone.is_finite()
                    && delta.is_finite()
                    && cone > 0.0
                    && cone <= 180.0
                    && (0.0..=cone).contains(&delta))
                {
                    return Err(Error::input(
                        &at.0,
                        Some(at.1),
                        "spot: need 0 < coneangle <= 180 and 0 <= conedelta <= coneangle",
                    ));
                }
                let (cos_outer, cos_inner) =
                    (cone.to_radians().cos(), (cone - delta).to_radians().cos());
                if let Some(p) = power {
                    i = to_luminance(
                        i,
                        p / (2.0 * PI * (1.0 - 0.5 * (cos_inner + cos_outer))),
                        at,
                    )?;
                }
                let dir = direction("spot", ctm, to - from, at)?;
                self.lights.spot.push(SpotLight {
                    position: position_checked("spot light", ctm.transform_point3(from), at)?,
                    direction: dir.as_vec3(),
                    intensity: emission_checked("spot light I", i, at)?,
                    cos_inner: cos_inner as f32,
                    cos_outer: cos_outer as f32,
                });
            }
            "distant" => {
                let mut e = self.spectrum_or(ps, "L", Rgb::ONE, at)? * scale;
                if let Some(il) = ps.float("illuminance").filter(|&v| v > 0.0) {
                    e = to_luminance(e, il, at)?;
                }
                let dir = direction("distant", ctm, to - from, at)?;
                self.lights.directional.push(DirectionalSource {
                    direction: dir.as_vec3(),
                    irradiance: emission_checked("distant light L", e, at)?,
                });
            }
            "infinite" => {
                if self.lights.environment.is_some() {
                    return Err(Error::input(
                        &at.0,
                        Some(at.1),
                        "only one infinite light is supported",
                    ));
                }
                let mut l = self.spectrum_or(ps, "L", Rgb::ONE, at)? * scale;
                if let Some(f) = ps.string("filename") {
                    let file = at.0.parent().unwrap_or(Path::new(".")).join(f);
                    ps.ignore("illuminance");
                    ps.ignore("portal");
                    match self.load_image(&file, false, scale, at)? {
                        Ok(id)
                            if self.data.textures[id as usize].width
                                == self.data.textures[id as usize].height =>
                        {
                            let image = &self.data.textures[id as usize];
                            let (w, h, texels) =
                                super::envmap::resample(image, ctm, Rgb::splat(scale));
                            if let Some(t) = texels.iter().find(|&&t| {
                                !crate::util::limits::emission_ok(
                                    t,
                                    crate::util::limits::MAX_EMISSION,
                                )
                            }) {
                                return Err(Error::input(
                                    &file,
                                    None,
                                    format!(
                                        "environment texel times scale {t} {}",
                                        crate::util::limits::emission_rule(
                                            crate::util::limits::MAX_EMISSION
                                        )
                                    ),
                                ));
                            }
                            let env = Environment::new(w, h, texels, 0.0, DEFAULT_ENV_VPLS);
                            if !env.integral().is_finite() {
                                return Err(Error::input(
                                    &at.0,
                                    Some(at.1),
                                    "infinite light: too bright (overflows)",
                                ));
                            }
                            self.lights.environment = Some(env);
                            self.report_unused(ps, at, "LightSource \"infinite\"")?;
                            return Ok(());
                        }
                        Ok(id) => {
                            let t = &self.data.textures[id as usize];
                            return Err(Error::input(
                                &at.0,
                                Some(at.1),
                                format!(
                                    "infinite light: image '{}' is {}x{}, non-square (pbrt-v4 needs its equal-area square map)",
                                    file.display(),
                                    t.width,
                                    t.height
                                ),
                            ));
                        }
                        Err(e) if self.strict => {
                            return Err(Error::input(
                                &at.0,
                                Some(at.1),
                                format!("infinite light: {e} (--strict)"),
                            ))
                        }
                        Err(e) => {
                            self.warn(at, at.1, format!("infinite light: {e}: constant L used"))
                        }
                    }
                }
                if let Some(il) = ps.float("illuminance").filter(|&v| v > 0.0) {
                    // A constant environment gives an upward surface the illuminance π·L.
                    l = to_luminance(l, il / PI, at)?;
                }
                ps.ignore("portal");
                let l = emission_checked("infinite light L", l, at)?;
                self.lights.environment = Some(Environment::constant(l, DEFAULT_ENV_VPLS));
            }
            other => {
                self.known_type(at, "light", other, &["goniometric", "projection"])?;
                self.approx(at, format!("light {} unsupported: skipped", excerpt(other)));
                for p in &ps.list {
                    ps.ignore(&p.name);
                }
            }
        }
        self.report_unused(ps, at, &format!("LightSource {}", excerpt(ty)))?;
        Ok(())
    }
}
