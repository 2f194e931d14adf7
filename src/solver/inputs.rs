//! What every solver reads, made once: the visibility backend, the VPLs (and prebuilt
//! light trees), the gather points, the clamp report and the seed ([`Inputs`], built by
//! [`prepare`]). Every command, benchmark section and test goes through [`prepare`], so
//! they all check memory, report the clamp and seed the same way.
//!
//! The order is the data flow: memory check → backend → VPLs → gather points → clamp
//! report. [`super::solve`] then runs a method over the inputs.

use super::cut::spot::SpotMode;
use super::Settings;
use crate::film::region::Region;
use crate::gather::{self, GatherBuffer};
use crate::light::clamp::ClampReport;
use crate::light::tree::LightTrees;
use crate::light::{self, GenerateStats, LightSet};
use crate::scene::Scene;
use crate::util::error::{Error, Result};
use crate::util::memory;
use crate::visibility::{self, BackendKind, Visibility};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Where the VPLs come from.
#[derive(Clone, Debug, Default)]
pub enum VplSource {
    /// Generated from the scene's light paths (`[vpl]`).
    #[default]
    Generate,
    /// A VPL file (`--load-vpls`, [`crate::light::io`]).
    File(PathBuf),
    /// A preparation (`--load-prep`, [`crate::batch::prep`]), checked against the scene; its
    /// light trees, when it has them, are used too.
    Prep(PathBuf),
    /// Lights made by the caller (tests, benchmarks that vary them).
    Given(LightSet),
}

/// The visibility backend: built by [`prepare`], or one the caller already has (shared
/// between several inputs of the same scene).
pub enum Backend<'a> {
    Build(BackendKind),
    Shared(&'a dyn Visibility),
}

/// How to make the inputs of a scene.
#[derive(Clone, Debug)]
pub struct Prepare {
    /// Camera samples per pixel.
    pub spp: usize,
    pub vpls: VplSource,
    /// Seeds the camera samples and the solvers' sampling (the VPLs are seeded by
    /// `[vpl] seed`). [`Prepare::new`] takes the scene's render seed ([`Scene::seed`]).
    pub seed: u64,
    /// How the spot lights' direct light is summed; `None` = each method's default
    /// ([`Settings::default_spot`]).
    pub spot: Option<SpotMode>,
    /// The pixels the clamp report covers (`--part`); `None` = the whole image.
    pub region: Option<Region>,
    /// The methods the inputs are for: the memory check counts the largest of their own
    /// structures ([`Settings::memory`]).
    pub methods: Vec<Box<dyn Settings>>,
    /// Further memory the caller will hold (auxiliary channels, reference images), named
    /// for the message when the check refuses.
    pub extra_memory: Vec<(&'static str, u64)>,
}

impl Prepare {
    /// The scene's own settings: `spp`, generated VPLs, its seed, no method-specific
    /// memory.
    pub fn new(scene: &Scene) -> Prepare {
        Prepare {
            spp: scene.spp,
            vpls: VplSource::Generate,
            seed: scene.seed,
            spot: None,
            region: None,
            methods: Vec::new(),
            extra_memory: Vec::new(),
        }
    }
}

/// The backend of [`Inputs`]: owned when [`prepare`] built it.
enum Vis<'a> {
    Owned(Box<dyn Visibility>),
    Shared(&'a dyn Visibility),
}

/// Seconds of each stage of [`prepare`].
#[derive(Clone, Copy, Debug, Default, serde::Serialize)]
pub struct PrepareTimes {
    /// Backend (acceleration structure) build; 0 for a shared backend.
    pub build: f64,
    pub vpl: f64,
    pub gather: f64,
}

/// A scene's prepared inputs: everything a solver reads except its own settings.
pub struct Inputs<'a> {
    pub scene: &'a Scene,
    vis: Vis<'a>,
    pub lights: LightSet,
    pub generate: GenerateStats,
    /// Light trees of `lights` from a preparation; `None` = solvers build their own.
    pub trees: Option<LightTrees>,
    pub gather: GatherBuffer,
    /// What the scene's clamp removes, when it clamps ([`crate::light::clamp`]);
    /// [`ClampReport::finish`] completes it against the rendered film.
    pub clamping: Option<ClampReport>,
    /// Volume gather points among `gather` (0 without a medium).
    pub volume_points: usize,
    pub seed: u64,
    pub spot: Option<SpotMode>,
    pub time: PrepareTimes,
}

impl Inputs<'_> {
    pub fn vis(&self) -> &dyn Visibility {
        match &self.vis {
            Vis::Owned(v) => v.as_ref(),
            Vis::Shared(v) => *v,
        }
    }

    /// The spot stage for `settings`: the inputs' mode, else the method's default.
    pub fn spot_mode(&self, settings: &dyn Settings) -> SpotMode {
        self.spot.unwrap_or_else(|| settings.default_spot())
    }
}

/// Checks memory, builds (or shares) the backend, makes the VPLs and traces the gather
/// points of `scene` as `how` says.
pub fn prepare<'a>(scene: &'a Scene, backend: Backend<'a>, how: Prepare) -> Result<Inputs<'a>> {
    check_memory(scene, &how)?;
    let t = Instant::now();
    let vis = match backend {
        Backend::Build(kind) => Vis::Owned(build_backend(scene, kind)?),
        Backend::Shared(v) => Vis::Shared(v),
    };
    let build = match vis {
        Vis::Owned(_) => t.elapsed().as_secs_f64(),
        Vis::Shared(_) => 0.0,
    };
    let v: &dyn Visibility = match &vis {
        Vis::Owned(v) => v.as_ref(),
        Vis::Shared(v) => *v,
    };
    let (lights, generate, trees) = lights(scene, v, how.vpls)?;
    let t = Instant::now();
    let gather = gather::trace(scene, v, how.spp, how.seed);
    let gather_s = t.elapsed().as_secs_f64();
    let clamping = light::clamp::report(scene, v, &lights, &gather, how.region);
    let volume_points = if scene.medium.is_some() {
        gather.volume_points()
    } else {
        0
    };
    Ok(Inputs {
        scene,
        vis,
        time: PrepareTimes {
            build,
            vpl: generate.time_s,
            gather: gather_s,
        },
        lights,
        generate,
        trees,
        gather,
        clamping,
        volume_points,
        seed: how.seed,
        spot: how.spot,
    })
}

/// The VPL stage of [`prepare`] alone (`manylight prepare` has no gather points): the
/// lights, how they were made, and a preparation's light trees.
pub fn lights(
    scene: &Scene,
    vis: &dyn Visibility,
    source: VplSource,
) -> Result<(LightSet, GenerateStats, Option<LightTrees>)> {
    let t = Instant::now();
    Ok(match source {
        VplSource::Generate => {
            let (set, stats) = light::generate(scene, vis);
            (set, stats, None)
        }
        VplSource::File(p) => {
            let set = light::io::load(&p)?;
            let stats = GenerateStats::loaded(&set, t.elapsed().as_secs_f64());
            (set, stats, None)
        }
        VplSource::Prep(p) => {
            let (set, trees) = crate::batch::prep::load(&p, scene)?;
            let stats = GenerateStats::loaded(&set, t.elapsed().as_secs_f64());
            (set, stats, trees)
        }
        VplSource::Given(set) => {
            let stats = GenerateStats::loaded(&set, 0.0);
            (set, stats, None)
        }
    })
}

/// Builds the visibility backend for `scene`.
/// A vertex the backend refuses is reported against its mesh file and the scene file.
pub fn build_backend(scene: &Scene, kind: BackendKind) -> Result<Box<dyn Visibility>> {
    visibility::build(kind, scene.geometry()).map_err(|e| match e {
        visibility::BackendError::Vertex { index, .. } => match scene.vertex_source(index) {
            Some((mesh, local)) => Error::input(
                mesh,
                None,
                format!(
                    "{} (vertex {} of this file, loaded by {})",
                    e,
                    local + 1,
                    scene.path.display()
                ),
            ),
            None => Error::input(&scene.path, None, e.to_string()),
        },
        e => e.into(),
    })
}

/// The VPLs a scene's generation aims at: `[vpl] count` plus the environment's
/// directional VPLs.
pub fn vpl_target(scene: &Scene) -> u64 {
    scene.vpl.count as u64 + scene.environment().map_or(0, |e| e.vpl_count as u64)
}

/// Estimates a render of `pixels × spp` gather points and `vpls` lights with `method`.
/// The largest VPL kind is assumed for every light; per-solver structures come from
/// [`Settings::memory`].
fn render_estimate(
    pixels: u64,
    spp: u64,
    vpls: u64,
    settings: Option<&dyn Settings>,
) -> memory::Estimate {
    let points = pixels.saturating_mul(spp);
    let mut e = memory::Estimate::default();
    e.add("VPLs", memory::bytes::<crate::light::OrientedVpl>(vpls));
    e.add(
        "gather points",
        memory::bytes::<crate::gather::GatherPoint>(points),
    );
    // Film, per-pixel statistics images and the written copy.
    e.add("images", memory::images_bytes(pixels));
    for (name, b) in settings.map_or_else(Vec::new, |s| s.memory(vpls, points)) {
        e.add(name, b);
    }
    e
}

/// The memory inputs made by `how` need, with the largest of its methods' structures:
/// the scene's own ([`Scene::memory`]) and the render's.
pub fn memory_estimate(scene: &Scene, how: &Prepare) -> memory::Estimate {
    let file = match &how.vpls {
        VplSource::File(p) | VplSource::Prep(p) => Some(p.as_path()),
        _ => None,
    };
    let vpls = match &how.vpls {
        // The loader checks the header against the file length, so the file bounds it
        // (24 B is the smallest VPL record).
        VplSource::File(p) => file_len(p) / 24,
        // A preparation: its VPL section's length, from the header (or the file's).
        VplSource::Prep(p) => crate::batch::prep::vpl_bytes(p).map_or(0, |n| n / 24),
        VplSource::Given(set) => set.len() as u64,
        VplSource::Generate => vpl_target(scene),
    };
    let pixels = scene.camera.width as u64 * scene.camera.height as u64;
    // A medium adds up to `samples` volume gather points per camera sample.
    let per_sample = 1 + scene.medium.map_or(0, |m| u64::from(m.samples));
    let spp = how.spp as u64 * per_sample;
    let estimate = |s: Option<&dyn Settings>| {
        scene
            .memory()
            .clone()
            .with(render_estimate(pixels, spp, vpls, s))
    };
    let mut e = how
        .methods
        .iter()
        .map(|s| estimate(Some(s.as_ref())))
        .max_by_key(memory::Estimate::total)
        .unwrap_or_else(|| estimate(None));
    for &(name, bytes) in &how.extra_memory {
        e.add(name, bytes);
    }
    // A loaded file is read whole before it is decoded.
    if let Some(p) = file {
        e.add("VPL file", file_len(p));
    }
    e
}

fn file_len(p: &Path) -> u64 {
    std::fs::metadata(p).map_or(0, |m| m.len())
}

/// Refuses inputs whose estimated memory exceeds what the machine has, before anything
/// large is allocated ([`crate::util::memory`]).
pub fn check_memory(scene: &Scene, how: &Prepare) -> Result<()> {
    memory::check_for(&memory_estimate(scene, how), "this render", &scene.path)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solver::lightcuts::LightcutsSettings;

    #[test]
    fn a_billion_vpls_are_tens_of_gib() {
        let s = LightcutsSettings::default();
        let e = render_estimate(64, 1, 1_000_000_000, Some(&s));
        // 36 B per VPL plus two 64-B tree nodes per VPL.
        assert!(e.total() > 150 << 30, "{e:?}");
        assert!(e.total() < 200 << 30, "{e:?}");
    }

    #[test]
    fn saturates_instead_of_overflowing() {
        let s = LightcutsSettings::default();
        let e = render_estimate(u64::MAX, u64::MAX, u64::MAX, Some(&s));
        assert_eq!(e.total(), u64::MAX);
    }
}
