//! The immutable scene: triangles, materials, emitters, camera and VPL settings.
//!
//! Loaded from a TOML scene file ([`mod@file`]) that references OBJ/MTL meshes ([`obj`]),
//! or from a pbrt-v4 scene with PLY meshes ([`pbrt`], [`ply`]) or a Mitsuba 3/0.6 scene
//! ([`mitsuba`]), told by the extension.
//! Nothing here knows about solvers.

pub mod camera;
pub mod environment;
pub mod file;
pub mod material;
pub mod medium;
pub mod mitsuba;
pub mod motion;
pub mod obj;
pub mod pbrt;
pub mod ply;
pub mod sky;
pub mod specular;

pub use camera::Camera;
use environment::Environment;
pub use material::{Bsdf, Material, Texture};
pub use medium::Medium;
pub use motion::SceneMotion;
pub use obj::TriShading;
pub use specular::Specular;

use crate::error::{line_of, Error, Result};
use crate::math::{Aabb, Rgb};
use crate::visibility::{Geometry, Hit};
use file::{Checker, LightDesc, Scale};
use glam::{Vec2, Vec3};
use std::path::{Path, PathBuf};

/// An isotropic point light; `intensity` in W/sr.
#[derive(Clone, Copy, Debug)]
pub struct PointLight {
    pub position: Vec3,
    pub intensity: Rgb,
}

/// A spot light: `intensity` (W/sr) along its axis `direction` (unit, where it points),
/// falling off smoothly from the inner to the outer cone (pbrt's smoothstep falloff).
#[derive(Clone, Copy, Debug)]
pub struct SpotLight {
    pub position: Vec3,
    pub direction: Vec3,
    pub intensity: Rgb,
    /// Cosines of the inner (full intensity) and outer (zero) half-angles.
    pub cos_inner: f32,
    pub cos_outer: f32,
}

impl SpotLight {
    /// Intensity factor towards a direction whose cosine to the axis is `cos`:
    /// `smoothstep(cos_outer, cos_inner, cos)`, 0 outside the outer cone.
    pub fn falloff(&self, cos: f32) -> f32 {
        if cos <= self.cos_outer {
            return 0.0;
        }
        if cos >= self.cos_inner {
            return 1.0;
        }
        let t = (cos - self.cos_outer) / (self.cos_inner - self.cos_outer);
        t * t * (3.0 - 2.0 * t)
    }

    /// Emitted power per channel, `I · 2π ∫ falloff(cos) dcos` (midpoint rule over 64
    /// steps of the falloff band, exact inside the inner cone).
    pub fn power(&self) -> Rgb {
        let band = self.cos_inner - self.cos_outer;
        let steps = 64;
        let mut integral = 1.0 - self.cos_inner;
        for k in 0..steps {
            let c = self.cos_outer + band * (k as f32 + 0.5) / steps as f32;
            integral += self.falloff(c) * band / steps as f32;
        }
        self.intensity * (std::f32::consts::TAU * integral)
    }
}

/// A light infinitely far away; `direction` is the unit direction of travel,
/// `irradiance` in W/m² on a surface facing it.
#[derive(Clone, Copy, Debug)]
pub struct DirectionalSource {
    pub direction: Vec3,
    pub irradiance: Rgb,
}

/// One emissive triangle: radiance `radiance` (W/m²/sr) leaves its front side, the side
/// of the winding normal `(v1−v0)×(v2−v0)`.
#[derive(Clone, Copy, Debug)]
pub struct AreaEmitter {
    pub triangle: u32,
    /// Radiance, or for a textured emitter (`map_Ke`) its mean over the triangle.
    pub radiance: Rgb,
    pub area: f32,
    /// Unit winding normal: the emitting side (both sides when `two_sided`).
    pub normal: Vec3,
    /// Emits from both sides.
    pub two_sided: bool,
    /// Textured emitters: index into [`Scene::emitter_tables`].
    pub table: Option<u32>,
}

/// Sub-triangles per edge of a textured emitter's sampling table (`k²` of equal area).
pub const EMITTER_TABLE_K: usize = 8;

/// A textured emitter's radiance tabulated over `k²` equal-area sub-triangles (value at
/// each centroid), sampled in proportion to their power.
#[derive(Clone, Debug)]
pub struct EmitterTable {
    /// Barycentric corners `(b1, b2)` of each sub-triangle.
    pub cells: Vec<[(f32, f32); 3]>,
    pub dist: crate::math::Distribution1D,
}

/// The `k²` equal-area sub-triangles of the barycentric triangle, as `(b1, b2)` corners.
pub fn subdivide(k: usize) -> Vec<[(f32, f32); 3]> {
    let s = 1.0 / k as f32;
    let mut out = Vec::with_capacity(k * k);
    for i in 0..k {
        for j in 0..k - i {
            let (a, b) = (i as f32 * s, j as f32 * s);
            out.push([(a, b), (a + s, b), (a, b + s)]);
            if j + 1 < k - i {
                out.push([(a + s, b), (a + s, b + s), (a, b + s)]);
            }
        }
    }
    out
}

impl AreaEmitter {
    /// Emitted power (W) per channel: `π·L·A` for a one-sided Lambertian emitter, twice
    /// that for a two-sided one.
    pub fn power(&self) -> Rgb {
        let sides = if self.two_sided { 2.0 } else { 1.0 };
        self.radiance * (std::f32::consts::PI * self.area * sides)
    }

    /// Whether light leaving along `dir` (from the emitter) is emitted.
    #[inline]
    pub fn emits_towards(&self, dir: Vec3) -> bool {
        self.two_sided || self.normal.dot(dir) > 0.0
    }

    /// The emitting side's normal that faces `dir` (the winding normal when one-sided).
    #[inline]
    pub fn normal_towards(&self, dir: Vec3) -> Vec3 {
        if self.two_sided && self.normal.dot(dir) < 0.0 {
            -self.normal
        } else {
            self.normal
        }
    }
}

/// VPL generation settings (`[vpl]` in the scene file, overridable on the command line).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VplSettings {
    /// Target number of VPLs: light paths are traced until at least this many were
    /// deposited (each point or directional light adds one exact VPL on top).
    pub count: usize,
    /// Diffuse bounces of light paths that deposit indirect VPLs (0 = direct only).
    pub max_bounces: u32,
    /// Upper bound on the geometric term `cosθ_l·cosθ_x/d²` (1/m²) of omni and oriented
    /// VPLs; `None` = no clamping (unbiased, with the usual VPL splotches near corners).
    pub clamp: Option<f32>,
    pub seed: u64,
    /// How candidate VPLs are kept ([`VplDistribution`]).
    pub distribution: VplDistribution,
}

/// `[vpl] distribution`: every candidate from the light paths (`uniform`), or candidates
/// kept by their estimated contribution to the image (`importance`, Georgiev & Slusallek
/// 2010: [`crate::light::importance`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum VplDistribution {
    #[default]
    Uniform,
    Importance,
}

/// What the command line may override in a scene.
#[derive(Clone, Copy, Debug, Default)]
pub struct Overrides {
    pub spp: Option<usize>,
    pub width: Option<usize>,
    pub height: Option<usize>,
    pub vpls: Option<usize>,
    pub bounces: Option<u32>,
    pub seed: Option<u64>,
    pub clamp: Option<f32>,
    pub distribution: Option<VplDistribution>,
    /// Files a pbrt or Mitsuba scene names but that cannot be read (textures, includes,
    /// environment images) are errors instead of warnings.
    pub strict: bool,
    /// What a pbrt scene names that pbrt-v4 does not know (directives, parameters, type
    /// names) is skipped with a warning instead of refused.
    pub lenient: bool,
}

/// The whole scene, immutable after loading and shared by all workers.
#[derive(Clone)]
pub struct Scene {
    pub path: PathBuf,
    pub camera: Camera,
    pub positions: Vec<Vec3>,
    pub indices: Vec<[u32; 3]>,
    pub shading: Vec<TriShading>,
    pub materials: Vec<Material>,
    pub textures: Vec<Texture>,
    pub emitters: Vec<AreaEmitter>,
    /// Sampling tables of textured emitters.
    pub emitter_tables: Vec<EmitterTable>,
    /// `emitter_of[tri]` is the index into `emitters`, or `u32::MAX`.
    pub emitter_of: Vec<u32>,
    pub point_lights: Vec<PointLight>,
    /// Spot lights: direct light exact per gather point ([`crate::light::spot`]), indirect
    /// light through VPLs from their light paths.
    pub spot_lights: Vec<SpotLight>,
    pub directional: Vec<DirectionalSource>,
    /// Radiance from infinitely far away ([`Environment`]), seen by escaping camera rays
    /// and converted to directional VPLs.
    pub environment: Option<Environment>,
    pub vpl: VplSettings,
    /// Bounds of all geometry (at every time step when the scene moves) and point lights.
    pub bounds: Aabb,
    /// The homogeneous participating medium, if the scene has one ([`medium`]).
    pub medium: Option<Medium>,
    /// Motion blur: the shutter and the time-stepped geometry; `None` for a static scene
    /// (no `[camera] shutter`, or nothing moves), which has no time dimension at all.
    pub motion: Option<SceneMotion>,
    /// Every file the scene was read from: the scene file, meshes, MTL libraries, textures
    /// and environment maps (outputs must never be one of them).
    pub inputs: Vec<PathBuf>,
    /// Each mesh file with the index of its first vertex in `positions`.
    pub mesh_files: Vec<(PathBuf, usize)>,
    /// What the scene holds in memory (textures, environment map, geometry and its
    /// acceleration structure), the start of every command's [`crate::memory::Estimate`].
    pub memory: crate::memory::Estimate,
    /// Camera samples per pixel: `--spp`, else `[render] spp`, else 1.
    pub spp: usize,
    /// `[render] method` with its line, when the file names one (the command resolves
    /// the name: the scene knows nothing of methods).
    pub method: Option<(String, usize)>,
    /// What the loader could not represent exactly, each with its file and line (the pbrt
    /// importer's approximations and ignored statements); [`Scene::load`] prints them.
    pub warnings: Vec<String>,
}

/// The largest `spp`, from the command line or the scene file.
pub const MAX_SPP: i64 = 1 << 16;

/// The surface at a ray hit.
#[derive(Clone, Copy, Debug)]
pub struct SurfacePoint {
    pub position: Vec3,
    /// Unit geometric normal (winding order), not flipped.
    pub ng: Vec3,
    /// Unit shading normal on the same side as `ng`.
    pub ns: Vec3,
    pub bsdf: Bsdf,
    /// The material's specular part, if it is perfectly specular.
    pub specular: Option<Specular>,
    pub triangle: u32,
}

/// Directional VPLs an environment light becomes when `[vpl] env_count` is not given.
pub const DEFAULT_ENV_VPLS: usize = 1024;

/// Whether `path` names a Mitsuba scene (by its extension).
fn is_xml(path: &Path) -> bool {
    path.extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("xml"))
}

/// Whether `path` names a pbrt-v4 scene (by its extension).
fn is_pbrt(path: &Path) -> bool {
    path.extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("pbrt"))
}

/// Validates the `[[medium]]` tables (at most one).
fn load_medium(
    check: &Checker<'_>,
    descs: &[toml::Spanned<file::MediumDesc>],
) -> Result<Option<Medium>> {
    let Some(first) = descs.first() else {
        return Ok(None);
    };
    if let Some(second) = descs.get(1) {
        return Err(check.error(second, "only one [[medium]] is allowed"));
    }
    let d = first.get_ref();
    let coefficient = |v: &toml::Spanned<f32>, name: &str| -> Result<f32> {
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
    memory: &mut crate::memory::Estimate,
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
        let img = crate::input::decode_image(path, "environment map", |w, h, bpp| {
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
/// [`crate::limits`]' bounds (where the renderer's arithmetic would overflow); `value` is
/// the emitted quantity's name and value. Directional lights pass the origin.
fn out_of_bounds(
    check: &Checker<'_>,
    at: &toml::Spanned<LightDesc>,
    what: &str,
    position: Vec3,
    (name, value): (&str, Rgb),
) -> Result<()> {
    use crate::limits::{emission_ok, emission_rule, position_ok, position_rule, MAX_EMISSION};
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
/// are [`crate::limits`]'s). A refusal names the flag, or the file and line of the key.
fn setting<T: TryInto<i64> + Copy + std::fmt::Display>(
    check: &Checker<'_>,
    (flag, flag_name): (Option<T>, &str),
    (key, key_name): (&toml::Spanned<i64>, &str),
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

/// A command-line integer held to `range` (the bound of the scene setting it overrides).
pub(crate) fn flag_in<T: TryInto<i64> + Copy + std::fmt::Display>(
    f: T,
    flag_name: &str,
    range: std::ops::RangeInclusive<i64>,
) -> Result<i64> {
    let (lo, hi) = (range.start(), range.end());
    f.try_into()
        .ok()
        .filter(|n| range.contains(n))
        .ok_or_else(|| Error::Usage(format!("{flag_name} must be in {lo}..={hi}, got {f}")))
}

/// `--clamp`: finite and > 0.
pub(crate) fn clamp_flag(c: f32) -> Result<f32> {
    if c.is_finite() && c > 0.0 {
        Ok(c)
    } else {
        Err(Error::Usage(format!(
            "--clamp must be finite and > 0, got {c}"
        )))
    }
}

impl Scene {
    /// Loads `path` and applies command-line overrides; every problem is an
    /// [`Error::Input`] naming the file and, where known, the line.
    /// A `.pbrt` file is a pbrt-v4 scene ([`pbrt`]), a `.xml` file a Mitsuba 3 or 0.6 scene
    /// ([`mitsuba`]), anything else a TOML scene file.
    /// The scene's [`Scene::warnings`] are printed to stderr.
    pub fn load(path: &Path, ov: &Overrides) -> Result<Scene> {
        let scene = if is_pbrt(path) {
            pbrt::read(path, ov)?
        } else if is_xml(path) {
            mitsuba::load(path, &crate::input::read_to_string(path)?, ov)?
        } else {
            let (desc, text) = file::parse(path)?;
            Self::from_parsed(path, desc, &text, ov)?
        };
        for w in &scene.warnings {
            log::warn!("{w}");
        }
        Ok(scene)
    }

    /// [`Scene::load`] of scene-file text already read; meshes are still read from disk,
    /// relative to `path`'s directory. The fuzz target's entry.
    pub fn load_str(path: &Path, text: String, ov: &Overrides) -> Result<Scene> {
        if is_pbrt(path) {
            return pbrt::load(path, text, ov);
        }
        if is_xml(path) {
            return mitsuba::load(path, &text, ov);
        }
        let (desc, text) = file::parse_str(path, text)?;
        Self::from_parsed(path, desc, &text, ov)
    }

    fn from_parsed(
        path: &Path,
        desc: file::SceneFile,
        text: &str,
        ov: &Overrides,
    ) -> Result<Scene> {
        let check = Checker { path, text };
        let dir = path.parent().unwrap_or(Path::new("."));

        // Camera.
        let c = &desc.camera;
        let dims = 1..=crate::limits::MAX_IMAGE_DIM as i64;
        let spp = setting(
            &check,
            (ov.spp, "--spp"),
            (&desc.render.spp, "render.spp"),
            1..=MAX_SPP,
        )? as usize;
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
            if !crate::limits::position_ok(v) {
                return Err(check.error(
                    at,
                    format!(
                        "camera.{name} {}, got {:?}",
                        crate::limits::position_rule(),
                        v.to_array()
                    ),
                ));
            }
        }
        if !up.is_finite() {
            return Err(Error::input(path, None, "camera.up must be finite"));
        }
        let camera = Camera::new(pos, target, up, fov, width, height).ok_or_else(|| {
            Error::input(
                path,
                None,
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
            let len = match crate::input::regular_file(&file) {
                Ok(len) => len,
                Err(crate::input::Refusal::Io(e)) if e.kind() == std::io::ErrorKind::NotFound => {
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
            if !m.positions.iter().all(|&p| crate::limits::position_ok(p)) {
                let at = desc.mesh.iter().find_map(|m| m.motion.as_ref());
                return Err(Error::input(
                    path,
                    at.map(|md| line_of(text, md.span().start)),
                    format!(
                        "mesh.motion moves a vertex beyond ±{:e}",
                        crate::limits::MAX_COORDINATE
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
                            let (w, h, texels) = load_environment_map(&file, &mut data.memory)?;
                            let texels: Vec<Rgb> = texels.into_iter().map(|t| t * scale).collect();
                            let max = crate::limits::MAX_EMISSION;
                            if let Some(i) = texels
                                .iter()
                                .position(|&t| !crate::limits::emission_ok(t, max))
                            {
                                return Err(Error::input(
                                    &file,
                                    None,
                                    format!(
                                        "environment map texel ({}, {}) times scale {scale} is {:?}, which {}",
                                        i % w,
                                        i / w,
                                        texels[i].to_array(),
                                        crate::limits::emission_rule(max)
                                    ),
                                ));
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
                    if ks > crate::limits::MAX_EMISSION {
                        return Err(check.error(
                            l,
                            format!(
                                "sun_sky: sky_scale {ks:e} {}",
                                crate::limits::emission_rule(crate::limits::MAX_EMISSION)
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
                    if !crate::limits::position_ok(p) || !i.is_finite() || i.min_element() < 0.0 {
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
                    if !crate::limits::position_ok(p) || !i.is_finite() || i.min_element() < 0.0 {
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
            0..=crate::limits::MAX_VPLS as i64,
        )? as usize;
        let max_bounces = setting(
            &check,
            (ov.bounces, "--bounces"),
            (&v.max_bounces, "vpl.max_bounces"),
            0..=i64::from(crate::limits::MAX_BOUNCES),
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

        let mut scene = Scene::assemble(
            path.to_path_buf(),
            camera,
            data,
            point_lights,
            directional,
            VplSettings {
                count,
                max_bounces,
                clamp,
                seed,
                distribution,
            },
        );
        scene.environment = environment;
        scene.inputs.extend(env_file);
        if let Some(m) = &scene_motion {
            for &p in &m.positions {
                scene.bounds.grow(p);
            }
        }
        scene.motion = scene_motion;
        scene.warnings = warnings;
        scene.spp = spp;
        scene.method = method;
        for sl in &spot_lights {
            scene.bounds.grow(sl.position);
        }
        scene.spot_lights = spot_lights;
        scene.medium = load_medium(&check, &desc.medium)?;
        if let Some(m) = &scene.medium {
            if m.region.is_none()
                && m.sigma_t > 0.0
                && (!scene.directional.is_empty() || scene.environment.is_some())
            {
                return Err(Error::input(
                    path,
                    desc.medium.first().map(|d| line_of(text, d.span().start)),
                    "a medium filling all of space extinguishes directional, environment and \
                     sun_sky light: give the medium a box",
                ));
            }
        }
        Ok(scene)
    }

    /// Builds a scene from parts (used by the loader and by tests that make scenes in code).
    pub fn assemble(
        path: PathBuf,
        camera: Camera,
        data: obj::MeshData,
        point_lights: Vec<PointLight>,
        directional: Vec<DirectionalSource>,
        vpl: VplSettings,
    ) -> Scene {
        let mut bounds = Aabb::EMPTY;
        for &p in &data.positions {
            bounds.grow(p);
        }
        for l in &point_lights {
            bounds.grow(l.position);
        }
        let mut emitters = Vec::new();
        let mut emitter_tables = Vec::new();
        let mut emitter_of = vec![u32::MAX; data.indices.len()];
        for (t, (&[a, b, c], sh)) in data.indices.iter().zip(&data.shading).enumerate() {
            let m = &data.materials[sh.material as usize];
            if !m.is_emissive() {
                continue;
            }
            let (p0, p1, p2) = (
                data.positions[a as usize],
                data.positions[b as usize],
                data.positions[c as usize],
            );
            let cross = (p1 - p0).cross(p2 - p0);
            let area = 0.5 * cross.length();
            // Zero-area emitters emit nothing and are skipped.
            if let Some(normal) = cross.try_normalize().filter(|_| area > 0.0) {
                let (radiance, table) = match m.ke_texture {
                    None => (m.ke, None),
                    Some(tex) => {
                        let cells = subdivide(EMITTER_TABLE_K);
                        let values: Vec<Rgb> = cells
                            .iter()
                            .map(|c| {
                                let b1 = (c[0].0 + c[1].0 + c[2].0) / 3.0;
                                let b2 = (c[0].1 + c[1].1 + c[2].1) / 3.0;
                                let uv =
                                    sh.uvs[0] * (1.0 - b1 - b2) + sh.uvs[1] * b1 + sh.uvs[2] * b2;
                                m.ke * data.textures[tex as usize].lookup(uv)
                            })
                            .collect();
                        let mean = values.iter().copied().sum::<Rgb>() / values.len() as f32;
                        let w: Vec<f64> = values
                            .iter()
                            .map(|&v| f64::from(crate::math::luminance(v)))
                            .collect();
                        emitter_tables.push(EmitterTable {
                            cells,
                            dist: crate::math::Distribution1D::new(&w),
                        });
                        (mean, Some(emitter_tables.len() as u32 - 1))
                    }
                };
                emitter_of[t] = emitters.len() as u32;
                emitters.push(AreaEmitter {
                    triangle: t as u32,
                    radiance,
                    area,
                    normal,
                    two_sided: m.ke_two_sided,
                    table,
                });
            }
        }
        // The backends' BVHs take about 64 B per triangle (one leaf per triangle and the
        // inner nodes of a binary or wide tree over them).
        let mut memory = data.memory;
        memory.add(
            "geometry",
            crate::memory::bytes::<Vec3>(data.positions.len() as u64).saturating_add(
                (data.indices.len() as u64).saturating_mul(
                    (std::mem::size_of::<[u32; 3]>() + std::mem::size_of::<TriShading>() + 4 + 64)
                        as u64,
                ),
            ),
        );
        Scene {
            memory,
            path: path.clone(),
            camera,
            positions: data.positions,
            indices: data.indices,
            shading: data.shading,
            materials: data.materials,
            textures: data.textures,
            emitters,
            emitter_tables,
            emitter_of,
            point_lights,
            directional,
            spot_lights: Vec::new(),
            environment: None,
            vpl,
            bounds,
            medium: None,
            motion: None,
            inputs: std::iter::once(path.clone()).chain(data.files).collect(),
            mesh_files: data.mesh_files,
            spp: 1,
            method: None,
            warnings: Vec::new(),
        }
    }

    /// The mesh file vertex `index` of `positions` came from, with its index in that file.
    pub fn vertex_source(&self, index: usize) -> Option<(&Path, usize)> {
        let k = self
            .mesh_files
            .partition_point(|(_, first)| *first <= index);
        let (path, first) = self.mesh_files.get(k.checked_sub(1)?)?;
        Some((path.as_path(), index - first))
    }

    /// The geometry for a visibility backend.
    pub fn geometry(&self) -> Geometry<'_> {
        Geometry {
            positions: &self.positions,
            indices: &self.indices,
            motion: self.motion.as_ref().map(SceneMotion::time_steps),
        }
    }

    /// Length of the scene's bounding-box diagonal (at least a tiny positive number).
    pub fn diagonal(&self) -> f32 {
        self.bounds.diagonal().length().max(1e-20)
    }

    /// Ray offset for this scene's scale: shadow rays start and stop this far from
    /// surfaces (1e-5 of the scene's diagonal, so tiny and huge scenes both work).
    pub fn ray_epsilon(&self) -> f32 {
        1e-5 * self.diagonal()
    }

    pub fn triangle(&self, t: u32) -> [Vec3; 3] {
        let [a, b, c] = self.indices[t as usize];
        [
            self.positions[a as usize],
            self.positions[b as usize],
            self.positions[c as usize],
        ]
    }

    /// Whether any material is perfectly specular (paths then follow specular chains;
    /// scenes without draw nothing for them).
    pub fn has_specular(&self) -> bool {
        self.materials.iter().any(|m| m.specular.is_some())
    }

    /// Whether the scene has a time dimension (a shutter and something moving).
    #[inline]
    pub fn has_motion(&self) -> bool {
        self.motion.is_some()
    }

    /// Triangle `t` at shutter fraction `time` (interpolated like the backends).
    pub fn triangle_at(&self, t: u32, time: f32) -> [Vec3; 3] {
        match &self.motion {
            None => self.triangle(t),
            Some(m) => {
                let ts = m.time_steps();
                self.indices[t as usize].map(|i| ts.at(i, time))
            }
        }
    }

    /// The surface at a hit of a ray at shutter fraction `time`: the triangle is
    /// interpolated at that time, and its shading normals turned by the rotation that
    /// takes its shutter-open geometric normal to the one at `time` (the shortest arc: exact
    /// for the normals' component along the axis of a rigid rotation, a deviation of
    /// second order in the shading-normal tilt otherwise). A static scene is [`Scene::surface`].
    pub fn surface_at(&self, hit: &Hit, time: f32) -> Option<SurfacePoint> {
        if self.motion.is_none() {
            return self.surface(hit);
        }
        let [a0, a1, a2] = self.triangle(hit.prim);
        let [p0, p1, p2] = self.triangle_at(hit.prim, time);
        if [a0, a1, a2] == [p0, p1, p2] {
            return self.surface(hit);
        }
        let ng = (p1 - p0).cross(p2 - p0).try_normalize()?;
        let turn = (a1 - a0)
            .cross(a2 - a0)
            .try_normalize()
            .map(|n0| glam::Quat::from_rotation_arc(n0, ng));
        self.surface_from(hit, [p0, p1, p2], ng, turn)
    }

    /// The surface at a hit (position from the barycentrics, normals, textured BSDF), on
    /// the shutter-open geometry. `None` for degenerate (zero-area) triangles.
    pub fn surface(&self, hit: &Hit) -> Option<SurfacePoint> {
        let [p0, p1, p2] = self.triangle(hit.prim);
        let ng = (p1 - p0).cross(p2 - p0).try_normalize()?;
        self.surface_from(hit, [p0, p1, p2], ng, None)
    }

    #[inline]
    fn surface_from(
        &self,
        hit: &Hit,
        [p0, p1, p2]: [Vec3; 3],
        ng: Vec3,
        turn: Option<glam::Quat>,
    ) -> Option<SurfacePoint> {
        let (u, v) = (hit.u, hit.v);
        let w = 1.0 - u - v;
        let position = p0 * w + p1 * u + p2 * v;
        let sh = &self.shading[hit.prim as usize];
        let ns = match sh.normals {
            Some([n0, n1, n2]) => {
                let n = n0 * w + n1 * u + n2 * v;
                turn.map_or(n, |q| q * n)
            }
            .try_normalize()
            .map(|n| if n.dot(ng) < 0.0 { -n } else { n })
            .unwrap_or(ng),
            None => ng,
        };
        let m = &self.materials[sh.material as usize];
        let kd = match m.kd_texture {
            Some(id) => {
                let uv: Vec2 = sh.uvs[0] * w + sh.uvs[1] * u + sh.uvs[2] * v;
                self.textures[id as usize].lookup(uv)
            }
            None => m.kd,
        };
        Some(SurfacePoint {
            position,
            ng,
            ns,
            bsdf: Bsdf {
                kd,
                ks: m.ks,
                ns: m.ns,
            },
            specular: m.specular,
            triangle: hit.prim,
        })
    }

    /// Radiance leaving the front of emitter `e` at barycentrics `(b1, b2)`.
    pub fn emitted(&self, e: &AreaEmitter, b1: f32, b2: f32) -> Rgb {
        let sh = &self.shading[e.triangle as usize];
        let m = &self.materials[sh.material as usize];
        match m.ke_texture {
            Some(tex) => {
                let uv = sh.uvs[0] * (1.0 - b1 - b2) + sh.uvs[1] * b1 + sh.uvs[2] * b2;
                m.ke * self.textures[tex as usize].lookup(uv)
            }
            None => e.radiance,
        }
    }

    /// Total emitted power (W, RGB) of the area emitters.
    pub fn area_power(&self) -> Rgb {
        self.emitters.iter().map(|e| e.power()).sum()
    }
}
