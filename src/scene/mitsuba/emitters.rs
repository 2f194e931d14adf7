//! Mitsuba emitters, the sensor and the integrator ("Plugin reference: Emitters, Sensors,
//! Films, Samplers, Integrators" of the Mitsuba 3 documentation), and the scene's final
//! assembly through the pbrt importer ([`crate::scene::pbrt`]).
//!
//! * `point` (`intensity`, `position` or `to_world`), `spot` (`intensity`,
//!   `cutoff_angle` 20°, `beam_width` ¾ of it, along `+z` of `to_world`; Mitsuba's falloff
//!   is linear in angle between the two, the renderer's smooth), `directional`
//!   (`irradiance`, `direction` or `+z` of `to_world`), `constant` (`radiance`: a constant
//!   environment) and `envmap` (a latitude-longitude image, `scale`, `to_world`; Mitsuba's
//!   `u = atan2(x, −z)/2π`, `v = acos(y)/π` in emitter space, resampled into the renderer's
//!   map). The area emitter is read with its shape.
//! * `perspective` and `thinlens` sensors: `fov` along `fov_axis` (x, y, smaller, larger,
//!   diagonal; default x), or `focal_length` (35 mm film, along x; 50 mm by default),
//!   `to_world` (camera `+z` forward, `+y` up, `+x` to the image's left), `aperture_radius`
//!   and `focus_distance` for the thin lens. `hdrfilm` `width`/`height` (768 × 576) are the
//!   default image size; the sampler's `sample_count` (4) the default spp.
//! * The integrator's `max_depth` counts path segments from the camera (1: emitters seen
//!   directly, 2: direct light, −1: unbounded), so the VPLs' light paths get
//!   `max_depth − 2` bounces (unbounded: the renderer's limit). The integrator's type has no
//!   meaning here: `--method` renders.

use super::props::{colour, need_type, Props};
use super::{Light, Loader, Src};
use crate::math::Rgb;
use crate::scene::import::camera::{CameraDesc, FovAxis};
use crate::scene::import::params::{Param, Params, Value};
use crate::scene::import::At;
use crate::scene::{Overrides, Scene};
use crate::util::error::Result;
use glam::{DMat4, DVec3};
use roxmltree::Node;
use std::f64::consts::{PI, TAU};
use std::path::{Path, PathBuf};

/// An `envmap` emitter, resampled once the camera's mirror is known.
pub struct EnvMap {
    file: PathBuf,
    /// The file as the scene wrote it.
    written: String,
    scale: f32,
    to_world: DMat4,
    at: At,
}

fn rgb_param(name: &str, c: Rgb, line: usize) -> Param {
    Param::new(
        "rgb",
        name,
        Value::Nums(c.to_array().map(f64::from).to_vec()),
        line,
    )
}

fn vec_param(name: &str, v: DVec3, line: usize) -> Param {
    Param::new("point3", name, Value::Nums(v.to_array().to_vec()), line)
}

impl Loader {
    /// A spectrum property as RGB (a texture is refused: emitters take none here).
    pub(super) fn spectrum_value(
        &mut self,
        src: &Src,
        p: &Props,
        name: &str,
        default: Rgb,
    ) -> Result<Rgb> {
        let Some(n) = p.get(name) else {
            return Ok(default);
        };
        match colour(self, src, n)? {
            Some(c) => Ok(c),
            None => {
                let at = src.at(n);
                self.imp.approx(
                    &at,
                    format!("{name}: a texture here is unsupported: 1 used"),
                );
                Ok(Rgb::ONE)
            }
        }
    }

    pub(super) fn emission_ok(&self, src: &Src, n: Node, what: &str, c: Rgb) -> Result<()> {
        use crate::util::limits::{emission_ok, emission_rule, MAX_EMISSION};
        if emission_ok(c, MAX_EMISSION) {
            Ok(())
        } else {
            Err(src.error(n, format!("{what} {c} {}", emission_rule(MAX_EMISSION))))
        }
    }

    /// An `<emitter>` outside a shape.
    pub(super) fn emitter(&mut self, src: &Src, n: Node) -> Result<()> {
        let (ty, at, p) = self.leaf(src, n, "emitter")?;
        let to_world = p.transform(self, src, "to_world")?;
        let line = at.1;
        let mut list = Vec::new();
        let pbrt_ty = match ty.as_str() {
            "point" => {
                let i = self.spectrum_value(src, &p, "intensity", Rgb::ONE)?;
                self.emission_ok(src, n, "point intensity", i)?;
                list.push(rgb_param("I", i, line));
                let pos = p.vec3(self, src, "position")?.unwrap_or(DVec3::ZERO);
                list.push(vec_param("from", pos, line));
                "point"
            }
            "spot" => {
                let i = self.spectrum_value(src, &p, "intensity", Rgb::ONE)?;
                self.emission_ok(src, n, "spot intensity", i)?;
                let cutoff = p.float_or(self, src, "cutoff_angle", 20.0)?;
                let beam = p.float_or(self, src, "beam_width", cutoff * 0.75)?;
                if !(cutoff > 0.0 && cutoff <= 90.0 && (0.0..=cutoff).contains(&beam)) {
                    return Err(src.error(
                        n,
                        "spot: need 0 < cutoff_angle <= 90 and 0 <= beam_width <= cutoff_angle",
                    ));
                }
                self.imp.approx(
                    &at,
                    "spot falloff smooth in cosine (Mitsuba's is linear in angle)",
                );
                list.push(rgb_param("I", i, line));
                list.push(Param::new(
                    "float",
                    "coneangle",
                    Value::Nums(vec![cutoff]),
                    line,
                ));
                list.push(Param::new(
                    "float",
                    "conedelta",
                    Value::Nums(vec![cutoff - beam]),
                    line,
                ));
                list.push(vec_param("from", DVec3::ZERO, line));
                list.push(vec_param("to", DVec3::Z, line));
                "spot"
            }
            "directional" => {
                let e = self.spectrum_value(src, &p, "irradiance", Rgb::ONE)?;
                self.emission_ok(src, n, "directional irradiance", e)?;
                let d = p.vec3(self, src, "direction")?.unwrap_or(DVec3::Z);
                if d.length_squared() == 0.0 {
                    return Err(src.error(n, "directional: direction is zero"));
                }
                list.push(rgb_param("L", e, line));
                list.push(vec_param("from", DVec3::ZERO, line));
                list.push(vec_param("to", d, line));
                "distant"
            }
            "constant" => {
                let l = self.spectrum_value(src, &p, "radiance", Rgb::ONE)?;
                self.emission_ok(src, n, "constant radiance", l)?;
                list.push(rgb_param("L", l, line));
                "infinite"
            }
            "envmap" => {
                let Some(f) = p.string(self, src, "filename")? else {
                    return Err(src.error(n, "emitter \"envmap\": needs a filename"));
                };
                let scale = p.float_or(self, src, "scale", 1.0)?;
                p.ignore(&["filter_type", "wrap_mode", "mis_compensation"]);
                if !(0.0..=1e6).contains(&scale) {
                    return Err(src.error(n, "envmap: scale must be in [0, 1e6]"));
                }
                if self.envmap.is_some() || self.lights.iter().any(|l| l.ty == "infinite") {
                    return Err(src.error(n, "only one environment emitter is supported"));
                }
                self.envmap = Some(EnvMap {
                    file: src.relative(&f),
                    written: f,
                    scale: scale as f32,
                    to_world,
                    at: at.clone(),
                });
                self.report(src, &p, "emitter \"envmap\"");
                return Ok(());
            }
            "area" => {
                self.imp.warn(
                    &at,
                    at.1,
                    "an area emitter outside a shape emits nothing: ignored",
                );
                p.ignore(&["radiance"]);
                self.report(src, &p, "emitter \"area\"");
                return Ok(());
            }
            other => {
                p.ignore(&p.list.iter().map(|q| q.name.as_str()).collect::<Vec<_>>());
                self.imp
                    .approx(&at, format!("emitter {other:?} unsupported: skipped"));
                return Ok(());
            }
        };
        if pbrt_ty == "infinite"
            && (self.envmap.is_some() || self.lights.iter().any(|l| l.ty == "infinite"))
        {
            return Err(src.error(n, "only one environment emitter is supported"));
        }
        self.report(src, &p, &format!("emitter {ty:?}"));
        self.lights.push(Light {
            ty: pbrt_ty.into(),
            params: Params { list },
            to_world,
            at,
        });
        Ok(())
    }

    /// A `<sensor>` with its film and sampler.
    pub(super) fn sensor(&mut self, src: &Src, n: Node) -> Result<()> {
        let ty = self
            .attr(src, n, "type")?
            .ok_or_else(|| need_type(src, n))?;
        let at = src.at(n);
        if self.sensor_seen {
            self.imp.warn(
                &at,
                at.1,
                "a second <sensor> ignored (the first one renders)",
            );
            return Ok(());
        }
        self.sensor_seen = true;
        let p = Props::of(self, src, n)?;
        if !matches!(ty.as_str(), "perspective" | "thinlens") {
            self.imp
                .approx(&at, format!("sensor {ty:?} rendered as perspective"));
        }
        let to_world = p.transform(self, src, "to_world")?;
        let axis = match p.string(self, src, "fov_axis")?.as_deref() {
            None | Some("x") => FovAxis::X,
            Some("y") => FovAxis::Y,
            Some("smaller") => FovAxis::Smaller,
            Some("larger") => FovAxis::Larger,
            Some("diagonal") => FovAxis::Diagonal,
            Some(other) => {
                let node = p.get("fov_axis").unwrap_or(n);
                return Err(src.error(
                    node,
                    format!("fov_axis {other:?} is not x, y, smaller, larger or diagonal"),
                ));
            }
        };
        let (fov, axis) = match p.float(self, src, "fov")? {
            Some(f) => (f, axis),
            None => {
                let f = p
                    .string(self, src, "focal_length")?
                    .unwrap_or_else(|| "50mm".into());
                let mm = f
                    .trim()
                    .trim_end_matches("mm")
                    .trim()
                    .parse::<f64>()
                    .ok()
                    .filter(|v| *v > 0.0 && v.is_finite());
                let Some(mm) = mm else {
                    return Err(src.error(
                        p.get("focal_length").unwrap_or(n),
                        format!("focal_length {f:?} is not a length in mm"),
                    ));
                };
                (2.0 * (36.0 / (2.0 * mm)).atan().to_degrees(), FovAxis::X)
            }
        };
        let lens = p.float_or(self, src, "aperture_radius", 0.0)?;
        let focus = p.float_or(self, src, "focus_distance", 1e6)?;
        p.ignore(&[
            "near_clip",
            "far_clip",
            "shutter_open",
            "shutter_close",
            "srf",
        ]);
        for k in ["principal_point_offset_x", "principal_point_offset_y"] {
            if p.float(self, src, k)?.is_some_and(|v| v != 0.0) {
                self.imp.approx(&at, format!("sensor {k} ignored"));
            }
        }
        for o in &p.objects {
            match o.tag_name().name() {
                "film" => self.film(src, *o)?,
                "sampler" => {
                    let sp = Props::of(self, src, *o)?;
                    let spp = sp.int(self, src, "sample_count")?.unwrap_or(4);
                    self.imp.options.spp = (spp as f64, Some(src.at(*o)));
                    sp.ignore(&["seed", "jitter", "scramble_seed", "dimension"]);
                    self.report(src, &sp, "sampler");
                }
                _ => self.stray(src, *o, &format!("sensor {ty:?}")),
            }
        }
        self.report(src, &p, &format!("sensor {ty:?}"));
        if !(fov > 0.0 && fov < 180.0) {
            return Err(src.error(n, "sensor: fov must be in (0, 180) degrees"));
        }
        if !(lens >= 0.0 && focus > 0.0 && (lens as f32).is_finite() && (focus as f32).is_finite())
        {
            return Err(src.error(
                n,
                "sensor: aperture_radius must be >= 0 and focus_distance > 0",
            ));
        }
        // Mitsuba's camera `+x` points to the image's left: the frame handed on has it
        // turned to the right.
        let world_from_camera = to_world * DMat4::from_scale(DVec3::new(-1.0, 1.0, 1.0));
        self.imp.set_camera(
            CameraDesc {
                world_from_camera,
                fov,
                fov_axis: axis,
                lens_radius: lens,
                focal_distance: focus,
                at,
            },
            "sensor",
        )
    }

    fn film(&mut self, src: &Src, n: Node) -> Result<()> {
        let p = Props::of(self, src, n)?;
        let w = p.int(self, src, "width")?.unwrap_or(768);
        let h = p.int(self, src, "height")?.unwrap_or(576);
        self.imp.options.size = (w as f64, h as f64, Some(src.at(n)));
        p.ignore(&[
            "file_format",
            "pixel_format",
            "component_format",
            "banner",
            "high_quality_edges",
            "sample_border",
            "compensate",
            "attach_log",
        ]);
        for k in [
            "crop_offset_x",
            "crop_offset_y",
            "crop_width",
            "crop_height",
        ] {
            if p.get(k).is_some() {
                let at = src.at(n);
                self.imp
                    .approx(&at, "film crop window ignored (whole image rendered)");
            }
        }
        for o in &p.objects {
            if o.tag_name().name() != "rfilter" {
                self.stray(src, *o, "film");
            }
        }
        self.report(src, &p, "film");
        Ok(())
    }

    /// Mitsuba's default sensor: perspective, 50 mm (fov 39.6° along x), at the origin
    /// looking along `+z`.
    pub(super) fn default_sensor(&mut self, at: &At) -> Result<()> {
        self.imp.set_camera(
            CameraDesc {
                world_from_camera: DMat4::from_scale(DVec3::new(-1.0, 1.0, 1.0)),
                fov: 2.0 * (18.0f64 / 50.0).atan().to_degrees(),
                fov_axis: FovAxis::X,
                lens_radius: 0.0,
                focal_distance: 1e6,
                at: at.clone(),
            },
            "sensor",
        )
    }

    /// An `<integrator>`: its `max_depth` (a nested integrator's when it has none).
    pub(super) fn integrator(&mut self, src: &Src, n: Node) -> Result<()> {
        let p = Props::of(self, src, n)?;
        let node = p.get("max_depth");
        if let Some(d) = p.int(self, src, "max_depth")? {
            let at = src.at(node.unwrap_or(n));
            let bounces_max = i64::from(crate::util::limits::MAX_BOUNCES);
            // pbrt's maxdepth counts vertices; Mitsuba's max_depth segments.
            let pbrt_depth = match d {
                -1 => bounces_max + 1,
                1 => {
                    self.imp.approx(
                        &at,
                        "max_depth 1 (emitters only) rendered with direct light",
                    );
                    1
                }
                d if (2..=bounces_max + 2).contains(&d) => d - 1,
                d => {
                    return Err(src.error(
                        node.unwrap_or(n),
                        format!(
                            "max_depth must be -1 or in 1..={}, got {d}",
                            bounces_max + 2
                        ),
                    ))
                }
            };
            self.imp.options.maxdepth = (pbrt_depth as f64, Some(at));
        }
        p.ignore(&["rr_depth", "samples_per_pass", "timeout"]);
        if p.bool_or(self, src, "hide_emitters", false)? {
            let at = src.at(n);
            self.imp.approx(&at, "integrator hide_emitters ignored");
        }
        for o in &p.objects {
            if o.tag_name().name() == "integrator" && node.is_none() {
                self.nest(src, *o)?;
                self.integrator(src, *o)?;
                self.depth -= 1;
            } else {
                self.stray(src, *o, "integrator");
            }
        }
        self.report(src, &p, "integrator");
        Ok(())
    }

    /// Places the lights and shapes through the camera's mirror and builds the scene.
    pub(super) fn finish(mut self, path: &Path, ov: &Overrides) -> Result<Scene> {
        let mirror = self.imp.options.mirror;
        for l in std::mem::take(&mut self.lights) {
            self.imp.state.ctm = mirror * l.to_world;
            self.imp.light(&l.ty, &l.params, &l.at)?;
        }
        if let Some(e) = self.envmap.take() {
            self.envmap(e, mirror)?;
        }
        for s in &mut self.imp.shapes {
            s.ctm = mirror * s.ctm;
        }
        if self.imp.options.maxdepth.1.is_none() {
            // Mitsuba's default max_depth is −1 (unbounded).
            self.imp.options.maxdepth.0 = f64::from(crate::util::limits::MAX_BOUNCES) + 1.0;
        }
        if self.imp.options.spp.1.is_none() {
            self.imp.options.spp.0 = 4.0;
        }
        if self.imp.options.size.2.is_none() {
            self.imp.options.size = (768.0, 576.0, None);
        }
        self.imp.finish(path, ov)
    }

    fn envmap(&mut self, e: EnvMap, mirror: DMat4) -> Result<()> {
        use crate::scene::environment::Environment;
        let world_from_light = mirror * e.to_world;
        let read = match crate::util::input::regular_file(&e.file) {
            Err(r) => Err(r.to_string()),
            Ok(_) => self
                .imp
                .load_image(&e.file, false, e.scale, &e.at)?
                .map_err(|err| super::reason(&err)),
        };
        let env = match read {
            Ok(id) => {
                let image = &self.imp.data.textures[id as usize];
                // Mitsuba's lat-long lookup of a direction towards the environment.
                let latlong = |d: DVec3| {
                    let u = d.x.atan2(-d.z) / TAU;
                    (u - u.floor(), d.y.clamp(-1.0, 1.0).acos() / PI)
                };
                let (w, h, texels) = crate::scene::import::envmap::resample_with(
                    image,
                    world_from_light,
                    Rgb::splat(e.scale),
                    latlong,
                );
                if let Some(t) = texels.iter().find(|&&t| {
                    !crate::util::limits::emission_ok(t, crate::util::limits::MAX_EMISSION)
                }) {
                    return Err(crate::util::error::Error::input(
                        &e.file,
                        None,
                        format!(
                            "environment texel times scale {t} {}",
                            crate::util::limits::emission_rule(crate::util::limits::MAX_EMISSION)
                        ),
                    ));
                }
                Environment::new(w, h, texels, 0.0, crate::scene::DEFAULT_ENV_VPLS)
            }
            Err(why) if self.imp.strict => {
                return Err(crate::util::error::Error::input(
                    &e.at.0,
                    Some(e.at.1),
                    format!(
                        "emitter \"envmap\": filename \"{}\": {why} (--strict)",
                        e.written
                    ),
                ))
            }
            Err(why) => {
                self.imp.warn(
                    &e.at,
                    e.at.1,
                    format!(
                        "emitter \"envmap\": filename \"{}\": {why}: a constant environment of radiance scale used",
                        e.written
                    ),
                );
                Environment::constant(Rgb::splat(e.scale), crate::scene::DEFAULT_ENV_VPLS)
            }
        };
        if !env.integral().is_finite() {
            return Err(crate::util::error::Error::input(
                &e.at.0,
                Some(e.at.1),
                "envmap: too bright (overflows)",
            ));
        }
        self.imp.lights.environment = Some(env);
        Ok(())
    }
}
