//! Scene-wide options (`Camera`, `Film`, `Sampler`, `Integrator`), lights, and the final
//! assembly of the imported scene.
//!
//! * `Camera "perspective"`: `fov` spans the shorter image axis (pbrt-v4's default screen
//!   window); `lensradius`, `focaldistance` give the thin lens. pbrt's camera space is
//!   left-handed (raster `x` grows along camera `+x`); when the camera-to-world transform
//!   keeps handedness, the image seen through a right-handed camera would be mirrored, so
//!   the whole world is reflected about the camera's vertical plane instead (images and
//!   all lighting are unchanged by a reflection of everything).
//! * `Film` `xresolution`/`yresolution` (1280 × 720) are the default size,
//!   `Sampler` `pixelsamples` (16) the default spp.
//! * `Integrator` `maxdepth` (5) counts path vertices from the camera: depth 1 is direct
//!   light, so it becomes `maxdepth − 1` light-path bounces of the VPLs.
//! * Light `power` (and `illuminance` of distant and infinite lights) rescales the
//!   spectrum to that luminous total, as pbrt-v4 does: point `I = Φ/4π`, spot
//!   `I = Φ / (2π(1 − (cos θ_start + cos θ_end)/2))`, area `L = Φ/(π·A)`.
//!
//! * `LightSource "infinite"`: a constant `L`, or an equal-area square image (EXR, PFM, …) resampled into
//!   the renderer's lat-long environment ([`super::envmap`]); one per scene.
//!
//! `--width`, `--height`, `--spp`, `--bounces`, `--vpls`, `--seed`, `--clamp` and
//! `--distribution` override what the file says, under the same bounds as the TOML path.

use super::lexer::Params;
use super::{At, Geometry, Importer};
use crate::error::{Error, Result};
use crate::math::{luminance, Rgb};
use crate::scene::environment::Environment;
use crate::scene::{
    flag_in, Camera, DirectionalSource, Overrides, PointLight, Scene, SceneParts, SpotLight,
    VplDistribution, VplSettings, DEFAULT_ENV_VPLS, MAX_SPP,
};
use glam::{DMat4, DVec3, Vec3};
use rayon::prelude::*;
use std::collections::HashMap;
use std::f64::consts::PI;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The camera as declared: world-from-camera (mirrored if needed) and lens.
#[derive(Clone, Debug)]
pub struct CameraDesc {
    pub(crate) world_from_camera: DMat4,
    /// Degrees, spanning the image along `fov_axis`.
    pub(crate) fov: f64,
    pub(crate) fov_axis: FovAxis,
    pub(crate) lens_radius: f64,
    pub(crate) focal_distance: f64,
    pub(crate) at: At,
}

/// The image extent a camera's field of view spans (pbrt: the shorter axis; Mitsuba:
/// `fov_axis`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FovAxis {
    X,
    Y,
    Smaller,
    Larger,
    Diagonal,
}

impl FovAxis {
    /// The vertical field of view (degrees) of `fov` along this axis on a `w × h` image.
    pub fn vertical(self, fov: f64, w: usize, h: usize) -> f64 {
        let (w, h) = (w as f64, h as f64);
        let extent = match self {
            FovAxis::X => w,
            FovAxis::Y => h,
            FovAxis::Smaller => w.min(h),
            FovAxis::Larger => w.max(h),
            FovAxis::Diagonal => w.hypot(h),
        };
        let half = (0.5 * fov.to_radians()).tan();
        (2.0 * (half * h / extent).atan()).to_degrees()
    }
}

/// What the statements before `WorldBegin` set.
#[derive(Clone, Debug)]
pub struct Options {
    /// Reflection applied to the world so that the camera is right-handed (module doc).
    pub mirror: DMat4,
    pub camera: Option<CameraDesc>,
    /// The medium the camera is in (the outside medium when `Camera` was read).
    pub camera_medium: Option<(String, At)>,
    pub(crate) size: (f64, f64, Option<At>),
    pub(crate) spp: (f64, Option<At>),
    /// pbrt's `maxdepth`: path vertices from the camera (light-path bounces + 1).
    pub(crate) maxdepth: (f64, Option<At>),
}

impl Default for Options {
    fn default() -> Self {
        Options {
            mirror: DMat4::IDENTITY,
            camera: None,
            camera_medium: None,
            size: (1280.0, 720.0, None),
            spp: (16.0, None),
            maxdepth: (5.0, None),
        }
    }
}

#[derive(Default)]
pub struct Lights {
    pub(crate) point: Vec<PointLight>,
    pub(crate) spot: Vec<SpotLight>,
    pub(crate) directional: Vec<DirectionalSource>,
    pub(crate) environment: Option<Environment>,
}

/// The final value of an integer setting: the flag's if given, else the file's, both held
/// to `range`.
fn resolve<T: TryInto<i64> + Copy + std::fmt::Display>(
    flag: (Option<T>, &str),
    file: (f64, &str, Option<&At>),
    range: std::ops::RangeInclusive<i64>,
) -> Result<i64> {
    if let Some(f) = flag.0 {
        return flag_in(f, flag.1, range);
    }
    let (v, key, at) = file;
    if v.fract() == 0.0 && v >= *range.start() as f64 && v <= *range.end() as f64 {
        return Ok(v as i64);
    }
    let msg = format!(
        "{key} must be in {}..={}, got {v}",
        range.start(),
        range.end()
    );
    Err(match at {
        Some(at) => Error::input(&at.0, Some(at.1), msg),
        None => Error::Usage(msg),
    })
}

/// Rescales `c` to luminance `target` (pbrt-v4's `power`/`illuminance`).
fn to_luminance(c: Rgb, target: f64, at: &At) -> Result<Rgb> {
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

fn emission_checked(what: &str, c: Rgb, at: &At) -> Result<Rgb> {
    use crate::limits::{emission_ok, emission_rule, MAX_EMISSION};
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

fn position_checked(what: &str, p: DVec3, at: &At) -> Result<Vec3> {
    let p = p.as_vec3();
    if crate::limits::position_ok(p) {
        Ok(p)
    } else {
        Err(Error::input(
            &at.0,
            Some(at.1),
            format!(
                "{what} position ({}, {}, {}) {}",
                p.x,
                p.y,
                p.z,
                crate::limits::position_rule()
            ),
        ))
    }
}

impl Importer {
    /// Sets the camera from a right-handed view of `c.world_from_camera` (camera `+z`
    /// forward, `+y` up, `+x` along raster `x`): when that frame is left-handed the world
    /// is reflected about the camera's vertical plane ([`Options::mirror`]) so that the
    /// image is not flipped. `what` names the statement in errors.
    pub(crate) fn set_camera(&mut self, mut c: CameraDesc, what: &str) -> Result<()> {
        let wfc = c.world_from_camera;
        if !wfc.is_finite() || wfc.determinant() == 0.0 {
            return Err(Error::input(
                &c.at.0,
                Some(c.at.1),
                format!("{what}: the transform is not invertible"),
            ));
        }
        let eye = wfc.transform_point3(DVec3::ZERO);
        let fwd = wfc.transform_vector3(DVec3::Z);
        let up = wfc.transform_vector3(DVec3::Y);
        let right = wfc.transform_vector3(DVec3::X);
        let n = fwd.cross(up).normalize_or_zero();
        let o = &mut self.options;
        o.mirror = if right.dot(n) < 0.0 {
            let reflect = DMat4::from_mat3(
                glam::DMat3::IDENTITY - 2.0 * glam::DMat3::from_cols(n * n.x, n * n.y, n * n.z),
            );
            DMat4::from_translation(eye) * reflect * DMat4::from_translation(-eye)
        } else {
            DMat4::IDENTITY
        };
        c.world_from_camera = o.mirror * wfc;
        o.camera = Some(c);
        Ok(())
    }

    /// `Camera`, `Film`, `Sampler`, `Integrator`.
    pub(crate) fn option(&mut self, name: &str, ty: &str, ps: &Params, at: &At) -> Result<()> {
        match name {
            "Camera" => {
                let wfc = self.state.ctm.inverse();
                self.set_camera(
                    CameraDesc {
                        world_from_camera: wfc,
                        fov: ps.float_or("fov", 90.0),
                        fov_axis: FovAxis::Smaller,
                        lens_radius: ps.float_or("lensradius", 0.0),
                        focal_distance: ps.float_or("focaldistance", 1e6),
                        at: at.clone(),
                    },
                    "Camera",
                )?;
                let o = &mut self.options;
                let world_from_camera = o.camera.as_ref().map_or(wfc, |c| c.world_from_camera);
                o.camera_medium = self.state.outside.clone().map(|n| (n, at.clone()));
                self.coordinate_systems
                    .insert("camera".into(), world_from_camera);
                self.known_type(
                    at,
                    "camera",
                    ty,
                    &["perspective", "orthographic", "realistic", "spherical"],
                )?;
                if ty != "perspective" {
                    self.approx(
                        at,
                        format!(
                            "camera {} rendered as perspective",
                            super::lexer::excerpt(ty)
                        ),
                    );
                    for p in &ps.list {
                        ps.ignore(&p.name);
                    }
                }
                for k in ["screenwindow", "frameaspectratio"] {
                    if ps.get(k, &["float"]).is_some() {
                        self.approx(at, format!("camera {k} ignored"));
                    }
                }
                ps.ignore("shutteropen");
                ps.ignore("shutterclose");
            }
            "Film" => {
                let o = &mut self.options;
                o.size = (
                    ps.int("xresolution").unwrap_or(1280.0),
                    ps.int("yresolution").unwrap_or(720.0),
                    Some(at.clone()),
                );
                // What pbrt-v4's films read besides the resolution and crop (nothing the
                // image here depends on).
                for k in [
                    "filename",
                    "diagonal",
                    "iso",
                    "whitebalance",
                    "sensor",
                    "maxcomponentvalue",
                    "savefp16",
                    "exposuretime",
                    "coordinatesystem",
                    "nbuckets",
                    "lambdamin",
                    "lambdamax",
                ] {
                    ps.ignore(k);
                }
                let crop = [
                    ps.get("cropwindow", &["float"]).is_some(),
                    ps.get("pixelbounds", &["integer"]).is_some(),
                ];
                if crop.contains(&true) {
                    self.approx(at, "film crop window ignored (whole image rendered)");
                }
            }
            "Sampler" => {
                let o = &mut self.options;
                o.spp = (ps.int("pixelsamples").unwrap_or(16.0), Some(at.clone()));
                // What pbrt-v4's samplers read besides the count.
                for k in ["seed", "randomization", "jitter", "xsamples", "ysamples"] {
                    ps.ignore(k);
                }
            }
            "Integrator" => {
                let o = &mut self.options;
                o.maxdepth = (ps.int("maxdepth").unwrap_or(5.0), Some(at.clone()));
                // What pbrt-v4's integrators read besides the depth (the method here is
                // the command line's).
                for k in [
                    "regularize",
                    "lightsampler",
                    "bootstrapsamples",
                    "chains",
                    "cossample",
                    "filename",
                    "function",
                    "imagefilename",
                    "largestepprobability",
                    "maxdistance",
                    "mutationsperpixel",
                    "photonsperiteration",
                    "radius",
                    "samplebsdf",
                    "samplelights",
                    "seed",
                    "sigma",
                    "skipbad",
                    "visualizestrategies",
                    "visualizeweights",
                ] {
                    ps.ignore(k);
                }
            }
            _ => {}
        }
        Ok(())
    }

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
                                !crate::limits::emission_ok(t, crate::limits::MAX_EMISSION)
                            }) {
                                return Err(Error::input(
                                    &file,
                                    None,
                                    format!(
                                        "environment texel times scale {t} {}",
                                        crate::limits::emission_rule(crate::limits::MAX_EMISSION)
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
                self.approx(
                    at,
                    format!(
                        "light {} unsupported: skipped",
                        super::lexer::excerpt(other)
                    ),
                );
                for p in &ps.list {
                    ps.ignore(&p.name);
                }
            }
        }
        self.report_unused(
            ps,
            at,
            &format!("LightSource {}", super::lexer::excerpt(ty)),
        )?;
        Ok(())
    }

    /// Loads the PLY files (in parallel), places every shape and builds the scene.
    pub(crate) fn finish(mut self, path: &Path, ov: &Overrides) -> Result<Scene> {
        self.check_textures()?;
        self.check_materials()?;
        let mut files: Vec<PathBuf> = Vec::new();
        let mut seen = std::collections::HashSet::new();
        for s in &self.shapes {
            if let Geometry::Ply(p) = &s.geometry {
                if seen.insert(p) {
                    files.push(p.clone());
                }
            }
        }
        for f in &files {
            let len = crate::input::check(f)?;
            let name = f.file_name().unwrap_or(f.as_os_str()).to_string_lossy();
            // Reading holds the file and the decoded arrays (about as large again).
            self.data
                .memory
                .reserve(format!("mesh {name}"), 0, len.saturating_mul(2), f)?;
        }
        // Errors name the first statement that loads the mesh.
        let first_at: HashMap<&PathBuf, &super::At> = self
            .shapes
            .iter()
            .rev()
            .filter_map(|s| match &s.geometry {
                Geometry::Ply(p) => Some((p, &s.at)),
                Geometry::Mesh(_) => None,
            })
            .collect();
        let loaded: Vec<Result<crate::scene::ply::PlyMesh>> = files
            .par_iter()
            .map(|f| match first_at.get(f) {
                Some(at) => crate::scene::ply::read_for(f, at),
                None => crate::scene::ply::read(f),
            })
            .collect();
        drop(first_at);
        let mut meshes = HashMap::new();
        for (f, m) in files.iter().zip(loaded) {
            meshes.insert(f.clone(), Arc::new(m?));
            self.data.files.push(f.clone());
        }
        let shapes = std::mem::take(&mut self.shapes);
        // Instancing multiplies geometry: what the shapes will hold is checked against
        // memory before any of it is placed (about 100 B per triangle and its vertices,
        // with the acceleration structure).
        let triangles = shapes.iter().fold(0u64, |n, s| {
            let t = match &s.geometry {
                Geometry::Mesh(m) => m.triangles.len(),
                Geometry::Ply(p) => meshes.get(p).map_or(0, |m| m.triangles.len()),
            };
            n.saturating_add(t as u64)
        });
        if triangles > u64::from(u32::MAX / 2) {
            return Err(Error::input(
                path,
                None,
                format!("the scene has {triangles} triangles once instanced, too many"),
            ));
        }
        // The inline meshes are held until every shape is placed.
        let mut peak = self.data.memory.clone();
        peak.add("inline meshes", self.held);
        peak.reserve(
            "instanced geometry",
            0,
            triangles.saturating_mul(super::PLACED_TRIANGLE_BYTES),
            path,
        )?;
        let mut emissive: HashMap<(u32, [u32; 3], bool), u32> = HashMap::new();
        for s in &shapes {
            let mesh = match &s.geometry {
                Geometry::Mesh(m) => m.clone(),
                Geometry::Ply(p) => match meshes.get(p) {
                    Some(m) => m.clone(),
                    None => continue,
                },
            };
            // Vertices are told by the mesh file they came from, inline meshes by the
            // scene file that holds them.
            let source = match &s.geometry {
                Geometry::Ply(p) => p.clone(),
                Geometry::Mesh(_) => s.at.0.clone(),
            };
            self.data
                .mesh_files
                .push((source, self.data.positions.len()));
            let mut material = s.material;
            if let Some(area) = s.area {
                let mut l = area.radiance;
                if let Some(phi) = area.power {
                    let a: f64 = mesh
                        .triangles
                        .iter()
                        .map(|t| {
                            let [a, b, c] = t.map(|i| {
                                s.ctm
                                    .transform_point3(mesh.positions[i as usize].as_dvec3())
                            });
                            0.5 * (b - a).cross(c - a).length()
                        })
                        .sum();
                    // A two-sided light spreads its power over both sides.
                    let sides = if area.two_sided { 2.0 } else { 1.0 };
                    l = to_luminance(l, phi / (PI * sides * a.max(1e-30)), &s.at)?;
                    l = emission_checked("area light L", l, &s.at)?;
                }
                let key = (s.material, l.to_array().map(f32::to_bits), area.two_sided);
                material = match emissive.get(&key) {
                    Some(&m) => m,
                    None => {
                        let mut m = self.data.materials[s.material as usize].clone();
                        m.ke = l;
                        m.ke_two_sided = area.two_sided;
                        m.name = format!("{} (emitting)", m.name);
                        self.data.materials.push(m);
                        let id = (self.data.materials.len() - 1) as u32;
                        emissive.insert(key, id);
                        id
                    }
                };
            }
            self.place(&super::shapes::Placed {
                mesh: &mesh,
                ctm: s.ctm,
                reverse: s.reverse,
                by_normals: s.by_normals && mesh.normals.is_some(),
                material,
                at: &s.at,
            })?;
        }
        let camera = self.camera(path, ov)?;
        let medium = self.camera_medium();
        let o = &self.options;
        let spp = resolve(
            (ov.spp, "--spp"),
            (o.spp.0, "Sampler pixelsamples", o.spp.1.as_ref()),
            1..=MAX_SPP,
        )? as usize;
        let max_bounces = match ov.bounces {
            Some(b) => flag_in(b, "--bounces", 0..=i64::from(crate::limits::MAX_BOUNCES))? as u32,
            None => {
                resolve(
                    (None::<u32>, ""),
                    (o.maxdepth.0, "Integrator maxdepth", o.maxdepth.1.as_ref()),
                    1..=i64::from(crate::limits::MAX_BOUNCES) + 1,
                )? as u32
                    - 1
            }
        };
        let count = resolve(
            (ov.vpls, "--vpls"),
            (10_000.0, "", None),
            0..=crate::limits::MAX_VPLS as i64,
        )? as usize;
        let clamp = ov.clamp.map(crate::scene::clamp_flag).transpose()?;
        let vpl = VplSettings {
            count,
            max_bounces,
            clamp,
            seed: ov.seed.unwrap_or(1),
            distribution: ov.distribution.unwrap_or(VplDistribution::Uniform),
        };
        let lights = std::mem::take(&mut self.lights);
        let mut parts = SceneParts {
            point_lights: lights.point,
            spot_lights: lights.spot,
            directional: lights.directional,
            environment: lights.environment,
            spp,
            ..SceneParts::new(path.to_path_buf(), camera, self.data, vpl)
        };
        if let Some(mut m) = medium {
            // The renderer's medium filling all of space would extinguish light from
            // infinitely far away: it is bounded by the scene instead.
            if parts.environment.is_some() || !parts.directional.is_empty() {
                self.approximations
                    .insert("camera medium bounded by the scene's box".into());
                m.region = Some(parts.bounds());
            }
            parts.medium = Some(m);
        }
        parts.warnings = self.warnings;
        if !self.approximations.is_empty() {
            let list: Vec<String> = self.approximations.into_iter().collect();
            parts.warnings.push(format!(
                "{}: approximations: {}",
                path.display(),
                list.join("; ")
            ));
        }
        Ok(Scene::assemble(parts))
    }

    fn camera(&self, path: &Path, ov: &Overrides) -> Result<Camera> {
        let o = &self.options;
        let (xres, yres, film_at) = &o.size;
        let dims = 1..=crate::limits::MAX_IMAGE_DIM as i64;
        let w = resolve(
            (ov.width, "--width"),
            (*xres, "Film xresolution", film_at.as_ref()),
            dims.clone(),
        )? as usize;
        let h = resolve(
            (ov.height, "--height"),
            (*yres, "Film yresolution", film_at.as_ref()),
            dims,
        )? as usize;
        let Some(c) = &o.camera else {
            return Err(Error::input(
                path,
                None,
                "the scene has no WorldBegin (and so no camera)",
            ));
        };
        let err = |msg: &str| Error::input(&c.at.0, Some(c.at.1), msg.to_string());
        if !(c.fov > 0.0 && c.fov < 180.0) {
            return Err(err("Camera: fov must be in (0, 180) degrees"));
        }
        // The renderer's camera takes the vertical field of view.
        let fov_y = c.fov_axis.vertical(c.fov, w, h).to_radians();
        let m = c.world_from_camera;
        let eye = m.transform_point3(DVec3::ZERO);
        let fwd = m.transform_vector3(DVec3::Z).normalize_or_zero();
        let up = m.transform_vector3(DVec3::Y).normalize_or_zero();
        let eye = position_checked("camera", eye, &c.at)?;
        let cam = Camera::new(
            eye,
            eye + fwd.as_vec3(),
            up.as_vec3(),
            fov_y.to_degrees() as f32,
            w,
            h,
        )
        .ok_or_else(|| err("Camera: the transform is degenerate"))?;
        // Finite as the camera's f32, too.
        if !((c.lens_radius as f32).is_finite()
            && c.lens_radius >= 0.0
            && (c.focal_distance as f32).is_finite()
            && c.focal_distance > 0.0)
        {
            return Err(err(
                "Camera: lensradius must be >= 0 and focaldistance > 0, both finite",
            ));
        }
        Ok(cam.with_lens(c.lens_radius as f32, c.focal_distance as f32))
    }
}
