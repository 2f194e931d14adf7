//! A TOML scene ([`file`] holds its keys) made into a [`Scene`]: camera, meshes,
//! lights of every kind, environment, medium, motion and VPL settings, each value checked
//! at its line and against the command line's overrides.

use super::*;

/// Validates the `[[medium]]` tables (at most one).
fn load_medium(
    check: &Checker<'_>,
    descs: &[::toml::Spanned<file::MediumDesc>],
) -> Result<Option<Medium>> {
    let Some(first) = descs.first() else {
        return Ok(None);
    };
    if let Some(second) = descs.get(1) {
        return Err(check.error(second, "only one [[medium]] is allowed"));
    }
    let d = first.get_ref();
    let coefficient = |v: &::toml::Spanned<f32>, name: &str| -> Result<f32> {
        let x = *v.get_ref();
        if x.is_finite() && x >= 0.0 {
            Ok(x)
        } else {
            Err(check.error(v, format!("medium.{name} must be finite and >= 0, got {x}")))
        }
    };
    let sigma_a = coefficient(&d.sigma_a, "sigma_a")?;
    let sigma_s = coefficient(&d.sigma_s, "sigma_s")?;
    if !(sigma_a + sigma_s).is_finite() {
        return Err(check.error(&d.sigma_s, "medium: sigma_a + sigma_s overflows"));
    }
    if let Some(g) = &d.g {
        if *g.get_ref() != 0.0 {
            return Err(check.error(
                g,
                format!(
                    "medium.g must be 0 (only the isotropic phase function is simulated), got {}",
                    g.get_ref()
                ),
            ));
        }
    }
    let region = match &d.region {
        None => None,
        Some(b) => {
            let [lo, hi] = *b.get_ref();
            let (lo, hi) = (Vec3::from(lo), Vec3::from(hi));
            if !lo.is_finite() || !hi.is_finite() || lo.cmpgt(hi).any() {
                return Err(check.error(
                    b,
                    "medium.box must be [[x0, y0, z0], [x1, y1, z1]], finite, with x0 <= x1, y0 <= y1, z0 <= z1",
                ));
            }
            Some(Aabb { min: lo, max: hi })
        }
    };
    let samples = match &d.samples {
        None => 4,
        Some(s) => match *s.get_ref() {
            n @ 1..=256 => n as u32,
            n => {
                return Err(check.error(
                    s,
                    format!(
                        "medium.samples must be in 1..={}, got {n}",
                        medium::MAX_SAMPLES
                    ),
                ))
            }
        },
    };
    Ok(Some(Medium::new(sigma_a, sigma_s, region, samples)))
}

/// Reads a lat-long environment map: OpenEXR, or Radiance `.hdr` by extension. Its size
/// is reserved in `memory` from the header before the texels are decoded: kept are the
/// texels (12 B) and the per-row sampling tables over them (8 B per texel,
/// [`Environment`]); a Radiance file's decoded image is transient.
fn load_environment_map(
    path: &Path,
    memory: &mut crate::util::memory::Estimate,
) -> Result<(usize, usize, Vec<Rgb>)> {
    let is_hdr = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("hdr"));
    let name = format!(
        "environment map {}",
        path.file_name()
            .unwrap_or(path.as_os_str())
            .to_string_lossy()
    );
    let (w, h, texels) = if is_hdr {
        let img = crate::util::input::decode_image(path, "environment map", |w, h, bpp| {
            let px = w.saturating_mul(h);
            memory.reserve(name, px.saturating_mul(20), px.saturating_mul(bpp), path)
        })?
        .into_rgb32f();
        let (w, h) = (img.width() as usize, img.height() as usize);
        let texels = img.pixels().map(|p| Rgb::new(p[0], p[1], p[2])).collect();
        (w, h, texels)
    } else {
        let cannot = |e| Error::input(path, None, format!("cannot read environment map: {e}"));
        let (w, h) = crate::film::exr_dimensions(path).map_err(cannot)?;
        let px = (w as u64).saturating_mul(h as u64);
        memory.reserve(name, px.saturating_mul(20), 0, path)?;
        let f = crate::film::read_exr(path).map_err(cannot)?;
        (f.width, f.height, f.pixels)
    };
    if w == 0 || h == 0 {
        return Err(Error::input(path, None, "environment map is empty"));
    }
    if let Some(i) = texels
        .iter()
        .position(|t: &Rgb| !t.is_finite() || t.min_element() < 0.0)
    {
        return Err(Error::input(
            path,
            None,
            format!(
                "environment map texel ({}, {}) is negative or not finite",
                i % w,
                i / w
            ),
        ));
    }
    Ok((w, h, texels))
}

/// Refuses a light whose position or emitted value is finite but beyond
/// [`crate::util::limits`]' bounds (where the renderer's arithmetic would overflow); `value` is
/// the emitted quantity's name and value. Directional lights pass the origin.
fn out_of_bounds(
    check: &Checker<'_>,
    at: &::toml::Spanned<LightDesc>,
    what: &str,
    position: Vec3,
    (name, value): (&str, Rgb),
) -> Result<()> {
    use crate::util::limits::{
        emission_ok, emission_rule, position_ok, position_rule, MAX_EMISSION,
    };
    if !position_ok(position) {
        return Err(check.error(
            at,
            format!(
                "{what}: position {:?} {}",
                position.to_array(),
                position_rule()
            ),
        ));
    }
    if !emission_ok(value, MAX_EMISSION) {
        return Err(check.error(
            at,
            format!(
                "{what}: {name} {:?} {}",
                value.to_array(),
                emission_rule(MAX_EMISSION)
            ),
        ));
    }
    Ok(())
}

/// The final value of an integer setting the command line may override: the flag's value
/// when given, else the scene file's, held to one `range` whatever the source (the ranges
/// are [`crate::util::limits`]'s). A refusal names the flag, or the file and line of the key.
fn setting<T: TryInto<i64> + Copy + std::fmt::Display>(
    check: &Checker<'_>,
    (flag, flag_name): (Option<T>, &str),
    (key, key_name): (&::toml::Spanned<i64>, &str),
    range: std::ops::RangeInclusive<i64>,
) -> Result<i64> {
    let (lo, hi) = (range.start(), range.end());
    match flag {
        Some(f) => flag_in(f, flag_name, range),
        None => {
            let n = *key.get_ref();
            if range.contains(&n) {
                Ok(n)
            } else {
                Err(check.error(key, format!("{key_name} must be in {lo}..={hi}, got {n}")))
            }
        }
    }
}

impl Scene {
    pub(super) fn from_parsed(
        path: &Path,
        desc: file::SceneFile,
        text: &str,
        ov: &Overrides,
    ) -> Result<Scene> {
        let check = Checker { path, text };
        let dir = path.parent().unwrap_or(Path::new("."));

        // Camera.
        let c = &desc.camera;
        let dims = 1..=crate::util::limits::MAX_IMAGE_DIM as i64;
        let spp = setting(
            &check,
            (ov.spp, "--spp"),
            (&desc.render.spp, "render.spp"),
            1..=MAX_SPP,
        )? as usize;
        let render_seed = match (ov.render_seed, desc.render.seed.as_ref()) {
            (Some(s), _) => Some(s),
            (None, None) => None,
            (None, Some(s)) => Some(u64::try_from(*s.get_ref()).map_err(|_| {
                check.error(s, format!("render.seed must be >= 0, got {}", s.get_ref()))
            })?),
        };
        let method = desc
            .render
            .method
            .as_ref()
            .map(|m| (m.get_ref().clone(), line_of(text, m.span().start)));
        let width = setting(
            &check,
            (ov.width, "--width"),
            (&c.width, "camera.width"),
            dims.clone(),
        )?;
        let height = setting(
            &check,
            (ov.height, "--height"),
            (&c.height, "camera.height"),
            dims,
        )?;
        let (width, height) = (width as usize, height as usize);
        let fov = *c.fov_y.get_ref();
        if !(fov > 0.0 && fov < 180.0) {
            return Err(check.error(
                &c.fov_y,
                format!("camera.fov_y must be in (0, 180) degrees, got {fov}"),
            ));
        }
        let (pos, target, up) = (
            Vec3::from(*c.position.get_ref()),
            Vec3::from(*c.target.get_ref()),
            Vec3::from(c.up),
        );
        for (name, v, at) in [
            ("position", pos, &c.position),
            ("target", target, &c.target),
        ] {
            if !crate::util::limits::position_ok(v) {
                return Err(check.error(
                    at,
                    format!(
                        "camera.{name} {}, got {v}",
                        crate::util::limits::position_rule()
                    ),
                ));
            }
        }
        if !up.is_finite() {
            return Err(check.error(&c.target, "camera.up must be finite"));
        }
        let camera = Camera::new(pos, target, up, fov, width, height).ok_or_else(|| {
            check.error(
                &c.target,
                "camera: target equals position, or up is parallel to the view direction",
            )
        })?;
        let aperture = match &c.aperture {
            None => 0.0,
            Some(a) if a.get_ref().is_finite() && *a.get_ref() >= 0.0 => *a.get_ref(),
            Some(a) => return Err(check.error(a, "camera.aperture must be finite and >= 0")),
        };
        let focus = match &c.focus_distance {
            None => (target - pos).length(),
            Some(f) if f.get_ref().is_finite() && *f.get_ref() > 0.0 => *f.get_ref(),
            Some(f) => return Err(check.error(f, "camera.focus_distance must be finite and > 0")),
        };
        let camera = camera.with_lens(aperture, focus);

        // Shutter.
        let shutter = match &c.shutter {
            None => None,
            Some(sh) => {
                let [t0, t1] = *sh.get_ref();
                if !(t0.is_finite() && t1.is_finite() && t0 < t1) {
                    return Err(check.error(
                        sh,
                        format!("camera.shutter must be [open, close] with open < close, both finite, got [{t0}, {t1}]"),
                    ));
                }
                Some([t0, t1])
            }
        };

        // Meshes.
        let mut warnings = Vec::new();
        let mut data = obj::MeshData::default();
        let mut moving = Vec::new();
        for m in &desc.mesh {
            let scale = match m.scale {
                None => Vec3::ONE,
                Some(Scale::Uniform(s)) => Vec3::splat(s),
                Some(Scale::PerAxis(s)) => Vec3::from(s),
            };
            if !scale.is_finite() || scale.cmpeq(Vec3::ZERO).any() {
                return Err(check.error(&m.file, "mesh scale must be finite and non-zero"));
            }
            let translate = Vec3::from(m.translate.unwrap_or([0.0; 3]));
            if !translate.is_finite() {
                return Err(check.error(&m.file, "mesh translate must be finite"));
            }
            let file = dir.join(m.file.get_ref());
            // Errors about the file itself name it as the scene wrote it, at its line.
            let named = |why: &str| {
                check.error(
                    &m.file,
                    format!("mesh file \"{}\": {why}", m.file.get_ref()),
                )
            };
            let len = match crate::util::input::regular_file(&file) {
                Ok(len) => len,
                Err(crate::util::input::Refusal::Io(e))
                    if e.kind() == std::io::ErrorKind::NotFound =>
                {
                    return Err(named("not found"))
                }
                Err(r) => return Err(named(&r.to_string())),
            };
            // While parsing, the OBJ's single-index vertices (up to three of 32 B for a
            // face line of ~20 B) take up to about 5 B per byte of text; what is kept is
            // counted as the scene's geometry once it is assembled.
            let name = file
                .file_name()
                .unwrap_or(file.as_os_str())
                .to_string_lossy();
            data.memory
                .reserve(format!("mesh {name}"), 0, len.saturating_mul(5), &file)?;
            let motion = match &m.motion {
                None => None,
                Some(md) if shutter.is_none() => {
                    return Err(
                        check.error(md, "mesh.motion needs [camera] shutter = [open, close]")
                    )
                }
                Some(md) => Some(motion::check_motion(&check, md)?),
            };
            let first = data.positions.len();
            let triangles = data.indices.len();
            // What is wrong inside the file names it too, after the line that loads it.
            data.load_obj(&file, obj::Placement { scale, translate })
                .map_err(|e| match e {
                    Error::Input { .. } => named(&e.to_string()),
                    other => other,
                })?;
            if data.indices.len() == triangles {
                match obj::faceless_file(&file)? {
                    obj::Faceless::NotObj(why) => return Err(named(&why)),
                    obj::Faceless::NoFaces { vertices, .. } => warnings.push(format!(
                        "{}:{}: mesh file \"{}\" has no faces ({vertices} vertices): nothing rendered",
                        path.display(),
                        line_of(text, m.file.span().start),
                        m.file.get_ref()
                    )),
                }
            }
            if let Some(mo) = motion {
                moving.push((first..data.positions.len(), mo));
            }
        }
        let scene_motion = match shutter {
            Some(sh) if !moving.is_empty() => Some(motion::build(sh, &data.positions, &moving)),
            _ => None,
        };
        if let Some(m) = &scene_motion {
            if !m
                .positions
                .iter()
                .all(|&p| crate::util::limits::position_ok(p))
            {
                let at = desc.mesh.iter().find_map(|m| m.motion.as_ref());
                return Err(Error::input(
                    path,
                    at.map(|md| line_of(text, md.span().start)),
                    format!(
                        "mesh.motion moves a vertex beyond ±{:e}",
                        crate::util::limits::MAX_COORDINATE
                    ),
                ));
            }
        }

        // Analytic lights.
        let mut point_lights = Vec::new();
        let mut directional = Vec::new();
        let env_count = match desc.vpl.env_count.as_ref() {
            None => DEFAULT_ENV_VPLS,
            Some(c) => match *c.get_ref() {
                n @ 1..=100_000_000 => n as usize,
                n => {
                    return Err(check.error(c, format!("vpl.env_count must be in 1..=1e8, got {n}")))
                }
            },
        };
        let mut environment = None;
        let mut env_file: Option<PathBuf> = None;
        let mut spot_lights = Vec::new();
        for l in &desc.light {
            match l.get_ref() {
                LightDesc::Environment {
                    file,
                    radiance,
                    scale,
                    rotation,
                } => {
                    if environment.is_some() {
                        return Err(check.error(l, "only one environment light is allowed"));
                    }
                    let scale = scale.unwrap_or(1.0);
                    let rotation = rotation.unwrap_or(0.0);
                    if !(scale.is_finite() && scale >= 0.0 && rotation.is_finite()) {
                        return Err(check.error(
                            l,
                            "environment: scale must be finite and >= 0, rotation finite",
                        ));
                    }
                    let env = match (file, radiance) {
                        (Some(f), None) => {
                            let file = dir.join(f);
                            env_file = Some(file.clone());
                            // Errors name the scene's line and the file as it wrote it.
                            let at_line = |e: Error| match e {
                                Error::Input { .. } => {
                                    check.error(l, format!("environment file \"{f}\": {e}"))
                                }
                                other => other,
                            };
                            let (w, h, texels) =
                                load_environment_map(&file, &mut data.memory).map_err(at_line)?;
                            let texels: Vec<Rgb> = texels.into_iter().map(|t| t * scale).collect();
                            let max = crate::util::limits::MAX_EMISSION;
                            if let Some(i) = texels
                                .iter()
                                .position(|&t| !crate::util::limits::emission_ok(t, max))
                            {
                                return Err(at_line(Error::input(
                                    &file,
                                    None,
                                    format!(
                                        "environment map texel ({}, {}) times scale {scale} is {}, which {}",
                                        i % w,
                                        i / w,
                                        texels[i],
                                        crate::util::limits::emission_rule(max)
                                    ),
                                )));
                            }
                            Environment::new(w, h, texels, rotation.to_radians(), env_count)
                        }
                        (None, Some(r)) => {
                            let r = Rgb::from(*r) * scale;
                            if !r.is_finite() || r.min_element() < 0.0 {
                                return Err(
                                    check.error(l, "environment: radiance must be finite and >= 0")
                                );
                            }
                            out_of_bounds(&check, l, "environment", Vec3::ZERO, ("radiance", r))?;
                            Environment::constant(r, env_count)
                        }
                        _ => {
                            return Err(check.error(
                                l,
                                "environment: give exactly one of `file` and `radiance`",
                            ))
                        }
                    };
                    // Scaled radiance, or its integral over the sphere, can overflow even
                    // when every texel is finite.
                    if !env.integral().is_finite() {
                        return Err(check.error(
                            l,
                            "environment: radiance times scale overflows (too bright)",
                        ));
                    }
                    environment = Some(env);
                }
                &LightDesc::SunSky {
                    sun_direction,
                    turbidity,
                    sky_scale,
                    sun_scale,
                    sun_irradiance,
                    sun_radius_scale,
                } => {
                    if environment.is_some() {
                        return Err(
                            check.error(l, "only one environment or sun_sky light is allowed")
                        );
                    }
                    let sun = Vec3::from(sun_direction);
                    let Some(sun) = sun.try_normalize().filter(|_| sun.is_finite()) else {
                        return Err(
                            check.error(l, "sun_sky: sun_direction must be finite and non-zero")
                        );
                    };
                    let t = turbidity.unwrap_or(3.0);
                    let (ks, kn) = (sky_scale.unwrap_or(1.0), sun_scale.unwrap_or(1.0));
                    let e = Rgb::from(sun_irradiance.unwrap_or([100.0; 3]));
                    let rs = sun_radius_scale.unwrap_or(1.0);
                    let ok = |v: f32| v.is_finite() && v >= 0.0;
                    if !(t.is_finite() && (1.7..=10.0).contains(&t)) {
                        return Err(check.error(
                            l,
                            format!("sun_sky: turbidity must be in [1.7, 10], got {t}"),
                        ));
                    }
                    if !(ok(ks) && ok(kn) && ok(rs) && e.is_finite() && e.min_element() >= 0.0) {
                        return Err(check.error(
                            l,
                            "sun_sky: scales, sun_radius_scale and sun_irradiance must be finite and >= 0",
                        ));
                    }
                    out_of_bounds(
                        &check,
                        l,
                        "sun_sky",
                        Vec3::ZERO,
                        ("sun_irradiance × sun_scale", e * kn),
                    )?;
                    if ks > crate::util::limits::MAX_EMISSION {
                        return Err(check.error(
                            l,
                            format!(
                                "sun_sky: sky_scale {ks:e} {}",
                                crate::util::limits::emission_rule(
                                    crate::util::limits::MAX_EMISSION
                                )
                            ),
                        ));
                    }
                    let sky = sky::Sky::new(sun, t);
                    let (w, h) = (256, 128);
                    let texels = sky.tabulate(w, h).into_iter().map(|c| c * ks).collect();
                    let env = Environment::new(w, h, texels, 0.0, env_count);
                    if !env.integral().is_finite() {
                        return Err(check.error(l, "sun_sky: sky_scale overflows (too bright)"));
                    }
                    environment = Some(env);
                    if sun.y > 0.0 && kn > 0.0 {
                        directional.extend(sky::sun_sources(sun, sky::SUN_RADIUS * rs, e * kn));
                    }
                }
                &LightDesc::Spot {
                    position,
                    direction,
                    intensity,
                    cone_angle,
                    falloff_start,
                } => {
                    let (p, i) = (Vec3::from(position), Rgb::from(intensity));
                    let d = Vec3::from(direction);
                    let outer = cone_angle.unwrap_or(30.0);
                    let inner = falloff_start.unwrap_or(0.8 * outer);
                    let Some(d) = d.try_normalize().filter(|_| d.is_finite()) else {
                        return Err(
                            check.error(l, "spot light: direction must be finite and non-zero")
                        );
                    };
                    if !crate::util::limits::position_ok(p)
                        || !i.is_finite()
                        || i.min_element() < 0.0
                    {
                        return Err(check.error(
                            l,
                            "spot light: position must be finite (within ±1e8) and intensity finite and >= 0",
                        ));
                    }
                    out_of_bounds(&check, l, "spot light", p, ("intensity", i))?;
                    if !(outer.is_finite()
                        && inner.is_finite()
                        && 0.0 < outer
                        && outer <= 180.0
                        && 0.0 <= inner
                        && inner <= outer)
                    {
                        return Err(check.error(
                            l,
                            format!("spot light: need 0 <= falloff_start <= cone_angle <= 180 degrees (cone_angle > 0), got {inner} and {outer}"),
                        ));
                    }
                    spot_lights.push(SpotLight {
                        position: p,
                        direction: d,
                        intensity: i,
                        cos_inner: inner.to_radians().cos(),
                        cos_outer: outer.to_radians().cos(),
                    });
                }
                &LightDesc::Point {
                    position,
                    intensity,
                } => {
                    let (p, i) = (Vec3::from(position), Rgb::from(intensity));
                    if !crate::util::limits::position_ok(p)
                        || !i.is_finite()
                        || i.min_element() < 0.0
                    {
                        return Err(check.error(
                            l,
                            "point light: position must be finite (within ±1e8) and intensity finite and >= 0",
                        ));
                    }
                    out_of_bounds(&check, l, "point light", p, ("intensity", i))?;
                    point_lights.push(PointLight {
                        position: p,
                        intensity: i,
                    });
                }
                &LightDesc::Directional {
                    direction,
                    irradiance,
                } => {
                    let e = Rgb::from(irradiance);
                    let d = Vec3::from(direction);
                    let d = d.try_normalize().filter(|_| d.is_finite()).ok_or_else(|| {
                        check.error(
                            l,
                            "directional light: direction must be finite and non-zero",
                        )
                    })?;
                    if !e.is_finite() || e.min_element() < 0.0 {
                        return Err(
                            check.error(l, "directional light: irradiance must be finite and >= 0")
                        );
                    }
                    out_of_bounds(
                        &check,
                        l,
                        "directional light",
                        Vec3::ZERO,
                        ("irradiance", e),
                    )?;
                    directional.push(DirectionalSource {
                        direction: d,
                        irradiance: e,
                    });
                }
            }
        }

        // VPL settings.
        let v = &desc.vpl;
        let count = setting(
            &check,
            (ov.vpls, "--vpls"),
            (&v.count, "vpl.count"),
            0..=crate::util::limits::MAX_VPLS as i64,
        )? as usize;
        let max_bounces = setting(
            &check,
            (ov.bounces, "--bounces"),
            (&v.max_bounces, "vpl.max_bounces"),
            0..=i64::from(crate::util::limits::MAX_BOUNCES),
        )? as u32;
        let clamp = match (ov.clamp, &v.clamp) {
            (Some(c), _) => Some(clamp_flag(c)?),
            (None, Some(c)) if *c.get_ref() > 0.0 && c.get_ref().is_finite() => Some(*c.get_ref()),
            (None, Some(c)) => return Err(check.error(c, "vpl.clamp must be finite and > 0")),
            (None, None) => None,
        };
        let distribution = match (ov.distribution, &v.distribution) {
            (Some(d), _) => d,
            (None, None) => VplDistribution::Uniform,
            (None, Some(d)) => match d.get_ref().as_str() {
                "uniform" => VplDistribution::Uniform,
                "importance" => VplDistribution::Importance,
                other => {
                    return Err(check.error(
                        d,
                        format!(
                            "vpl.distribution must be \"uniform\" or \"importance\", got {other:?}"
                        ),
                    ))
                }
            },
        };
        let seed = match (ov.seed, *v.seed.get_ref()) {
            (Some(s), _) => s,
            (None, s) if s >= 0 => s as u64,
            (None, s) => {
                return Err(check.error(&v.seed, format!("vpl.seed must be >= 0, got {s}")))
            }
        };

        let medium = load_medium(&check, &desc.medium)?;
        if let Some(m) = &medium {
            if m.region.is_none()
                && m.sigma_t > 0.0
                && (!directional.is_empty() || environment.is_some())
            {
                return Err(Error::input(
                    path,
                    desc.medium.first().map(|d| line_of(text, d.span().start)),
                    "a medium filling all of space extinguishes directional, environment and \
                     sun_sky light: give the medium a box",
                ));
            }
        }
        Ok(Scene::assemble(SceneParts {
            point_lights,
            spot_lights,
            directional,
            environment,
            medium,
            motion: scene_motion,
            spp,
            seed: render_seed,
            method,
            warnings,
            inputs: env_file.into_iter().collect(),
            ..SceneParts::new(
                path.to_path_buf(),
                camera,
                data,
                VplSettings {
                    count,
                    max_bounces,
                    clamp,
                    seed,
                    distribution,
                },
            )
        }))
    }
}
