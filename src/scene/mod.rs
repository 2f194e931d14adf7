//! The scene: triangles, materials, emitters, lights of every kind, camera and VPL settings.
//!
//! Loaded from a TOML scene file ([`mod@file`]) that references OBJ/MTL meshes ([`obj`]),
//! or from a pbrt-v4 scene with PLY meshes ([`pbrt`], [`ply`]) or a Mitsuba 3/0.6 scene
//! ([`mitsuba`]), told by the extension; the latter two share [`import`]. Each importer
//! fills a [`SceneParts`] that [`Scene::assemble`] makes into the scene.
//! Nothing here knows about solvers.

pub mod camera;
pub mod environment;
pub mod file;
pub mod import;
pub mod material;
pub mod medium;
pub mod microfacet;
pub mod mitsuba;
pub mod motion;
pub mod obj;
mod parts;
pub mod pbrt;
pub mod ply;
pub mod sky;
pub mod specular;
mod toml;

pub use camera::Camera;
use environment::Environment;
pub use material::{Bsdf, Material, Texture};
pub use medium::Medium;
pub use motion::SceneMotion;
pub use obj::TriShading;
pub use parts::SceneParts;
pub use specular::Specular;

use crate::math::{Aabb, Rgb};
use crate::util::error::{line_of, Error, Result};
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
    /// The render seed ([`Scene::seed`]), overriding `[render] seed`.
    pub render_seed: Option<u64>,
    pub clamp: Option<f32>,
    pub distribution: Option<VplDistribution>,
    /// Files a pbrt or Mitsuba scene names but that cannot be read (textures, includes,
    /// environment images) are errors instead of warnings.
    pub strict: bool,
    /// What a pbrt scene names that pbrt-v4 does not know (directives, parameters, type
    /// names) is skipped with a warning instead of refused.
    pub lenient: bool,
}

/// The whole scene, shared by all workers. What is derived at assembly
/// ([`Scene::assemble`]) or must stay consistent with it — the geometry, materials,
/// textures, area emitters, point and spot lights, environment, bounds, motion, input
/// files and memory estimate — is private and read through methods of the same names;
/// the render's settings (camera, VPL settings, spp, medium, method, directional
/// sources) are public fields a command may override.
#[derive(Clone)]
pub struct Scene {
    pub path: PathBuf,
    pub camera: Camera,
    positions: Vec<Vec3>,
    indices: Vec<[u32; 3]>,
    shading: Vec<TriShading>,
    materials: Vec<Material>,
    textures: Vec<Texture>,
    emitters: Vec<AreaEmitter>,
    /// Sampling tables of textured emitters.
    emitter_tables: Vec<EmitterTable>,
    /// `emitter_of[tri]` is the index into `emitters`, or `u32::MAX`.
    emitter_of: Vec<u32>,
    point_lights: Vec<PointLight>,
    /// Spot lights: direct light exact per gather point ([`crate::light::spot`]), indirect
    /// light through VPLs from their light paths.
    spot_lights: Vec<SpotLight>,
    pub directional: Vec<DirectionalSource>,
    /// Radiance from infinitely far away ([`Environment`]), seen by escaping camera rays
    /// and converted to directional VPLs.
    environment: Option<Environment>,
    pub vpl: VplSettings,
    /// Bounds of all geometry (at every time step when the scene moves) and point lights.
    bounds: Aabb,
    /// The homogeneous participating medium, if the scene has one ([`medium`]).
    pub medium: Option<Medium>,
    /// Motion blur: the shutter and the time-stepped geometry; `None` for a static scene
    /// (no `[camera] shutter`, or nothing moves), which has no time dimension at all.
    motion: Option<SceneMotion>,
    /// Every file the scene was read from: the scene file, meshes, MTL libraries, textures
    /// and environment maps (outputs must never be one of them).
    inputs: Vec<PathBuf>,
    /// Each mesh file with the index of its first vertex in `positions`.
    mesh_files: Vec<(PathBuf, usize)>,
    /// What the scene holds in memory (textures, environment map, geometry and its
    /// acceleration structure), the start of every command's [`crate::util::memory::Estimate`].
    memory: crate::util::memory::Estimate,
    /// Camera samples per pixel: `--spp`, else `[render] spp`, else 1.
    pub spp: usize,
    /// The render seed: the camera samples' jitter and the solvers' sampling (matrix
    /// rows, slices, importance records, stochastic cuts, the target-error pilot). The
    /// VPLs and the trees built over them follow `[vpl] seed` ([`VplSettings::seed`]).
    /// `--render-seed`, else `[render] seed`, else the VPL seed.
    pub seed: u64,
    /// `[render] method` with its line, when the file names one (the command resolves
    /// the name: the scene knows nothing of methods).
    pub method: Option<(String, usize)>,
    /// What the loader could not represent exactly, each with its file and line (the pbrt
    /// importer's approximations and ignored statements); [`Scene::load`] prints them.
    pub warnings: Vec<String>,
}

/// Read access to the fields [`Scene`] keeps consistent.
impl Scene {
    /// Vertex positions (at shutter open when the scene moves).
    pub fn positions(&self) -> &[Vec3] {
        &self.positions
    }
    /// Triangles as indices into [`Scene::positions`].
    pub fn indices(&self) -> &[[u32; 3]] {
        &self.indices
    }
    /// Per triangle: material, normals and texture coordinates.
    pub fn shading(&self) -> &[TriShading] {
        &self.shading
    }
    pub fn materials(&self) -> &[Material] {
        &self.materials
    }
    pub fn textures(&self) -> &[Texture] {
        &self.textures
    }
    /// The emissive triangles of non-zero area.
    pub fn emitters(&self) -> &[AreaEmitter] {
        &self.emitters
    }
    /// Sampling tables of textured emitters ([`AreaEmitter::table`]).
    pub fn emitter_tables(&self) -> &[EmitterTable] {
        &self.emitter_tables
    }
    /// `emitter_of()[tri]` is the index into [`Scene::emitters`], or `u32::MAX`.
    pub fn emitter_of(&self) -> &[u32] {
        &self.emitter_of
    }
    pub fn point_lights(&self) -> &[PointLight] {
        &self.point_lights
    }
    /// Spot lights: direct light exact per gather point ([`crate::light::spot`]), indirect
    /// light through VPLs from their light paths.
    pub fn spot_lights(&self) -> &[SpotLight] {
        &self.spot_lights
    }
    /// Radiance from infinitely far away, seen by escaping camera rays and converted to
    /// directional VPLs.
    pub fn environment(&self) -> Option<&Environment> {
        self.environment.as_ref()
    }
    /// Bounds of all geometry (at every time step when the scene moves) and point lights.
    pub fn bounds(&self) -> Aabb {
        self.bounds
    }
    /// The shutter and the time-stepped geometry; `None` for a static scene.
    pub fn motion(&self) -> Option<&SceneMotion> {
        self.motion.as_ref()
    }
    /// Every file the scene was read from (outputs must never be one of them).
    pub fn inputs(&self) -> &[PathBuf] {
        &self.inputs
    }
    /// Each mesh file with the index of its first vertex in [`Scene::positions`].
    pub fn mesh_files(&self) -> &[(PathBuf, usize)] {
        &self.mesh_files
    }
    /// What the scene holds in memory, the start of every command's
    /// [`crate::util::memory::Estimate`].
    pub fn memory(&self) -> &crate::util::memory::Estimate {
        &self.memory
    }

    /// Adds a spot light, growing the bounds as [`Scene::assemble`] does.
    pub fn add_spot_light(&mut self, spot: SpotLight) {
        self.bounds.grow(spot.position);
        self.spot_lights.push(spot);
    }

    /// The scene frozen at time step `step` of its motion (every vertex where it is then,
    /// no shutter); `None` for a static scene or a step out of range.
    pub fn frozen_at(&self, step: usize) -> Option<Scene> {
        let m = self.motion.as_ref()?;
        let n = self.positions.len();
        let positions = m.positions.get(step * n..(step + 1) * n)?.to_vec();
        let mut s = self.clone();
        s.motion = None;
        s.positions = positions;
        Some(s)
    }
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
            mitsuba::load(path, &crate::util::input::read_to_string(path)?, ov)?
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solver::inputs::build_backend;
    use crate::visibility::BackendKind;

    /// A vertex a visibility backend refuses is reported against its own mesh file (with
    /// its index in that file) and the scene file that loaded it. The loaders refuse such
    /// coordinates already, so the vertex is changed after loading.
    #[test]
    fn backend_refusal_names_the_mesh_file_and_the_scene_file() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
        let mut kinds = vec![BackendKind::Bvh, BackendKind::Exhaustive];
        if crate::visibility::embree_available() {
            kinds.push(BackendKind::Embree);
        }
        for (scene, file) in [
            ("cornell_mcguire/scene.toml", "CornellBox-Original.obj"),
            ("cornell_pbrt/scene.pbrt", "tall_box.ply"),
        ] {
            let path = root.join(scene);
            let good = Scene::load(&path, &Overrides::default()).expect("load");
            let (_, first) = good
                .mesh_files()
                .iter()
                .find(|(p, _)| p.ends_with(file))
                .cloned()
                .expect("mesh file");
            for &kind in &kinds {
                let mut bad = good.clone();
                bad.positions[first + 5] = Vec3::new(0.0, 3e19, 0.0);
                let err = build_backend(&bad, kind)
                    .err()
                    .expect("refused")
                    .to_string();
                assert!(err.contains(file), "{kind:?}: {err}");
                assert!(
                    err.contains(scene.rsplit('/').next().unwrap_or(scene)),
                    "{err}"
                );
                assert!(err.contains("vertex 6 of this file"), "{kind:?}: {err}");
            }
            assert!(build_backend(&good, BackendKind::Bvh).is_ok());
        }
    }
}
