//! One render from start to finish, without the command line: scene → backend → VPLs →
//! gather points → solver → film and statistics. The CLI and the benchmarks call this.

use crate::error::Result;
use crate::film::Film;
use crate::gather::{self, GatherBuffer};
use crate::light::{self, GenerateStats, LightSet};
use crate::memory;
use crate::scene::Scene;
use crate::solver::cut::spot::SpotMode;
use crate::solver::{Frame, Settings, SolverStats};
use crate::visibility::{self, BackendKind, Visibility};
use indicatif::ProgressBar;
use std::path::PathBuf;
use std::time::Instant;

/// What to render and how.
#[derive(Clone, Debug)]
pub struct RenderConfig {
    /// The method and its settings.
    pub settings: Box<dyn Settings>,
    /// How the spot lights' direct light is summed; `None` = the method's default
    /// ([`Settings::default_spot`]).
    pub spot: Option<SpotMode>,
    pub backend: BackendKind,
    pub spp: usize,
    /// Use these VPLs instead of generating them.
    pub load_vpls: Option<PathBuf>,
    /// Use the VPLs of this preparation ([`crate::prep`]), checked against the scene.
    pub load_prep: Option<PathBuf>,
    /// Render only this region (`--part`); the film is then the region's size.
    pub region: Option<crate::part::Region>,
    /// Choose the method's knob for this mean relative error ([`crate::target`]).
    pub target_error: Option<f64>,
    /// Auxiliary layers to compute ([`crate::aov`]); those describing the method's work
    /// need a method that reports them ([`Settings::images`]).
    pub aovs: Vec<crate::aov::Aov>,
}

impl RenderConfig {
    /// The spot stage: `spot`, else the method's default.
    pub fn spot_mode(&self) -> SpotMode {
        self.spot.unwrap_or_else(|| self.settings.default_spot())
    }
}

/// Wall-clock seconds of each stage.
#[derive(Clone, Copy, Debug, Default, serde::Serialize)]
pub struct Timings {
    pub total: f64,
    /// Backend (acceleration structure) build.
    pub build: f64,
    pub vpl: f64,
    pub gather: f64,
    pub render: f64,
}

/// The result of a render.
pub struct RenderOutput {
    pub film: Film,
    /// The channels of [`RenderConfig::aovs`], over the film's pixels.
    pub aovs: Vec<crate::film::Channel>,
    /// The settings rendered with: the configuration's, or the pilot's choice.
    pub settings: Box<dyn Settings>,
    /// What `--target-error`'s pilot found.
    pub pilot: Option<crate::target::PilotReport>,
    pub lights: LightSet,
    pub generate: GenerateStats,
    pub solver: SolverStats,
    pub time: Timings,
    pub backend: &'static str,
    /// What the clamp removed, when the scene clamps ([`crate::light::clamp`]), its
    /// fraction taken against the rendered film.
    pub clamping: Option<crate::light::clamp::ClampReport>,
    /// Surface gather points traced (camera rays that hit something).
    pub gather_points: usize,
    /// Volume gather points (in the scene's medium; 0 without one).
    pub volume_points: usize,
    /// Gather points that carry a shutter time (all of them in a moving scene, none in a
    /// static one).
    pub time_samples: usize,
    /// Gather points whose camera ray went through a lens sample (all of them with an
    /// aperture, none for a pinhole camera).
    pub lens_samples: usize,
    /// The effects the render simulated (only those the scene and flags ask for).
    pub effects: Vec<&'static str>,
}

/// The effects a render of `scene` with `spp` samples simulates: anti-aliasing when
/// `spp > 1`, depth of field when the camera has an aperture, motion blur when the scene
/// has a shutter and a moving mesh, `medium` when the scene has a `[[medium]]` (volume
/// gather points, medium VPLs). A scene that asks for none
/// traces one pinhole ray per pixel centre.
pub fn effects(scene: &Scene, spp: usize) -> Vec<&'static str> {
    let mut e = Vec::new();
    if spp > 1 {
        e.push("antialiasing");
    }
    if scene.camera.has_lens() {
        e.push("depth_of_field");
    }
    if scene.has_motion() {
        e.push("motion_blur");
    }
    if scene.medium.is_some() {
        e.push("medium");
    }
    e
}

/// Builds the visibility backend for `scene`.
/// A vertex the backend refuses is reported against its mesh file and the scene file.
pub fn build_backend(scene: &Scene, kind: BackendKind) -> Result<Box<dyn Visibility>> {
    visibility::build(kind, scene.geometry()).map_err(|e| match e {
        visibility::BackendError::Vertex { index, .. } => match scene.vertex_source(index) {
            Some((mesh, local)) => crate::error::Error::input(
                mesh,
                None,
                format!(
                    "{} (vertex {} of this file, loaded by {})",
                    e,
                    local + 1,
                    scene.path.display()
                ),
            ),
            None => crate::error::Error::input(&scene.path, None, e.to_string()),
        },
        e => e.into(),
    })
}

/// Generates or loads the VPLs.
pub fn lights_for(
    scene: &Scene,
    vis: &dyn Visibility,
    load: Option<&std::path::Path>,
) -> Result<(LightSet, GenerateStats)> {
    match load {
        Some(p) => {
            let t = Instant::now();
            let set = light::io::load(p)?;
            let stats = GenerateStats::loaded(&set, t.elapsed().as_secs_f64());
            Ok((set, stats))
        }
        None => Ok(light::generate(scene, vis)),
    }
}

/// What a render computes before its solver shades a pixel: the backend, the VPLs (and
/// prebuilt light trees), the gather points of the whole image and, for
/// `--target-error`, the pilot's choice of settings.
pub struct SetUp {
    pub vis: Box<dyn Visibility>,
    pub lights: LightSet,
    pub generate: GenerateStats,
    pub trees: Option<crate::light::tree::LightTrees>,
    pub clamping: Option<crate::light::clamp::ClampReport>,
    pub gather: GatherBuffer,
    pub volume_points: usize,
    /// The settings to render with: the configuration's, or the pilot's choice.
    pub settings: Box<dyn Settings>,
    pub pilot: Option<crate::target::PilotReport>,
    /// Seconds of the backend build and of the gather pass.
    pub build_s: f64,
    pub gather_s: f64,
}

/// Runs every stage of a render of `scene` with `cfg` up to the solver ([`SetUp`]).
pub fn set_up(scene: &Scene, cfg: &RenderConfig, progress: &ProgressBar) -> Result<SetUp> {
    let t0 = Instant::now();
    let vis = build_backend(scene, cfg.backend)?;
    let build_s = t0.elapsed().as_secs_f64();
    let mut trees = None;
    let (lights, generate) = match &cfg.load_prep {
        Some(p) => {
            let t = Instant::now();
            let (set, t_prep) = crate::prep::load(p, scene)?;
            trees = t_prep;
            let stats = GenerateStats::loaded(&set, t.elapsed().as_secs_f64());
            (set, stats)
        }
        None => lights_for(scene, vis.as_ref(), cfg.load_vpls.as_deref())?,
    };
    let t1 = Instant::now();
    let gather = gather::trace(scene, vis.as_ref(), cfg.spp, scene.vpl.seed);
    let gather_s = t1.elapsed().as_secs_f64();
    let clamping = crate::light::clamp::report(scene, vis.as_ref(), &lights, &gather, cfg.region);
    let volume_points = if scene.medium.is_some() {
        gather.volume_points()
    } else {
        0
    };
    let (settings, pilot) = match cfg.target_error {
        None => (cfg.settings.clone(), None),
        Some(e) => {
            progress.set_message(format!(
                "{}: pilot for --target-error {e}",
                cfg.settings.method()
            ));
            let (s, report) = crate::target::choose(
                scene,
                &gather,
                &lights,
                vis.as_ref(),
                cfg.settings.as_ref(),
                cfg.spot_mode(),
                e,
            )
            .map_err(|e| crate::error::Error::Usage(format!("pilot: {e}")))?;
            (s, Some(report))
        }
    };
    Ok(SetUp {
        vis,
        lights,
        generate,
        trees,
        clamping,
        gather,
        volume_points,
        settings,
        pilot,
        build_s,
        gather_s,
    })
}

impl SetUp {
    /// The solver over the pixels of `region` ([`solve_region`]) with `cfg`'s spot stage.
    pub fn solve(
        &self,
        scene: &Scene,
        cfg: &RenderConfig,
        region: Option<crate::part::Region>,
        progress: &ProgressBar,
    ) -> (Film, SolverStats, f64) {
        solve_region(
            scene,
            &self.gather,
            &self.lights,
            self.vis.as_ref(),
            self.settings.as_ref(),
            cfg.spot_mode(),
            region,
            self.trees.as_ref(),
            progress,
        )
    }
}

/// Renders `scene` with `cfg`; `progress` is advanced per finished pixel.
pub fn render(scene: &Scene, cfg: &RenderConfig, progress: &ProgressBar) -> Result<RenderOutput> {
    check_memory(scene, cfg)?;
    let t0 = Instant::now();
    let s = set_up(scene, cfg, progress)?;
    let (film, solver, t_render) = s.solve(scene, cfg, cfg.region, progress);
    let aovs = crate::aov::render(
        &cfg.aovs,
        scene,
        s.vis.as_ref(),
        &s.gather,
        &solver.images,
        cfg.region,
    )
    .map_err(|e| crate::error::Error::Usage(format!("--aovs: {e}")))?;
    let points = s.gather.points.len();
    let clamping = s.clamping.map(|mut c| {
        c.finish(&film);
        c
    });
    Ok(RenderOutput {
        film,
        aovs,
        settings: s.settings,
        pilot: s.pilot,
        lights: s.lights,
        generate: s.generate.clone(),
        solver,
        time: Timings {
            total: t0.elapsed().as_secs_f64(),
            build: s.build_s,
            vpl: s.generate.time_s,
            gather: s.gather_s,
            render: t_render,
        },
        backend: s.vis.name(),
        clamping,
        gather_points: points - s.volume_points,
        volume_points: s.volume_points,
        time_samples: if scene.has_motion() { points } else { 0 },
        lens_samples: if scene.camera.has_lens() { points } else { 0 },
        effects: effects(scene, cfg.spp),
    })
}

/// The VPLs a scene's generation aims at: `[vpl] count` plus the environment's
/// directional VPLs.
pub fn vpl_target(scene: &Scene) -> u64 {
    scene.vpl.count as u64 + scene.environment.as_ref().map_or(0, |e| e.vpl_count as u64)
}

/// Estimates a render of `pixels × spp` gather points and `vpls` lights with `method`.
/// The largest VPL kind is assumed for every light; per-solver structures come from
/// [`Settings::memory`].
fn render_estimate(pixels: u64, spp: u64, vpls: u64, settings: &dyn Settings) -> memory::Estimate {
    let points = pixels.saturating_mul(spp);
    let mut e = memory::Estimate::default();
    e.add("VPLs", memory::bytes::<crate::light::OrientedVpl>(vpls));
    e.add(
        "gather points",
        memory::bytes::<crate::gather::GatherPoint>(points),
    );
    // Film, per-pixel statistics images and the written copy.
    e.add("images", memory::images_bytes(pixels));
    for (name, b) in settings.memory(vpls, points) {
        e.add(name, b);
    }
    e
}

/// The memory a render of `scene` with `cfg` needs: the scene's own
/// ([`Scene::memory`]) and the render's (`render_estimate`).
pub fn memory_estimate(scene: &Scene, cfg: &RenderConfig) -> crate::memory::Estimate {
    let vpls = match (&cfg.load_vpls, &cfg.load_prep) {
        // The loader checks the header against the file length, so the file bounds it
        // (24 B is the smallest VPL record).
        (Some(p), _) => std::fs::metadata(p).map_or(0, |m| m.len() / 24),
        // A preparation: its VPL section's length, from the header (or the file's).
        (None, Some(p)) => crate::prep::vpl_bytes(p).map_or(0, |n| n / 24),
        (None, None) => vpl_target(scene),
    };
    let pixels = scene.camera.width as u64 * scene.camera.height as u64;
    // A medium adds up to `samples` volume gather points per camera sample.
    let per_sample = 1 + scene.medium.map_or(0, |m| u64::from(m.samples));
    let mut e = scene.memory.clone().with(render_estimate(
        pixels,
        cfg.spp as u64 * per_sample,
        vpls,
        cfg.settings.as_ref(),
    ));
    // Each auxiliary channel, and its copy written out.
    let channels: usize = cfg.aovs.iter().map(|a| a.channels().len()).sum();
    if channels > 0 {
        e.add("AOVs", pixels.saturating_mul(8 * channels as u64));
    }
    // A loaded file is read whole before it is decoded.
    if let Some(p) = cfg.load_vpls.as_ref().or(cfg.load_prep.as_ref()) {
        e.add("VPL file", std::fs::metadata(p).map_or(0, |m| m.len()));
    }
    e
}

/// Refuses a render whose estimated memory exceeds what the machine has, before anything
/// large is allocated ([`crate::memory`]).
pub fn check_memory(scene: &Scene, cfg: &RenderConfig) -> Result<()> {
    crate::memory::check_for(&memory_estimate(scene, cfg), "this render", &scene.path)
}

/// Runs one solver over prepared inputs, the spot lights summed the method's default
/// way; returns the film, its stats and the seconds taken.
pub fn solve(
    scene: &Scene,
    gather: &GatherBuffer,
    lights: &LightSet,
    vis: &dyn Visibility,
    settings: &dyn Settings,
    progress: &ProgressBar,
) -> (Film, SolverStats, f64) {
    let spot = settings.default_spot();
    solve_region(
        scene, gather, lights, vis, settings, spot, None, None, progress,
    )
}

/// [`solve`] for the pixels of `region` only (the whole image for `None`): the solver
/// sees the whole gather buffer, and the film returned is cropped to the region.
/// `light_trees`: prebuilt trees of `lights` ([`crate::prep`]), or `None`.
#[allow(clippy::too_many_arguments)]
pub fn solve_region(
    scene: &Scene,
    gather: &GatherBuffer,
    lights: &LightSet,
    vis: &dyn Visibility,
    settings: &dyn Settings,
    spot: SpotMode,
    region: Option<crate::part::Region>,
    light_trees: Option<&crate::light::tree::LightTrees>,
    progress: &ProgressBar,
) -> (Film, SolverStats, f64) {
    let t = Instant::now();
    let solver = settings.solver();
    let frame = Frame {
        scene,
        gather,
        lights,
        vis,
        seed: scene.vpl.seed,
        region,
        light_trees,
        progress,
    };
    let mut film = Film::new(gather.width, gather.height);
    let mut stats = solver.render(&frame, &mut film);
    // Spot lights' direct light: its own stage and setting, not the method's knob.
    let rows = region.map_or(0..gather.height, |r| r.y0..r.y1);
    let w = gather.width;
    let points = gather.pixel_start[rows.end * w] - gather.pixel_start[rows.start * w];
    let (spot_rays, spot_cut) =
        crate::solver::cut::spot::add_direct(scene, gather, vis, &mut film, rows, spot);
    if !scene.spot_lights.is_empty() {
        stats.shadow_rays += spot_rays;
        stats
            .extra
            .insert("spot_shadow_rays".into(), spot_rays.into());
        let per_point = spot_cut as f64 / f64::from(points.max(1));
        stats.extra.insert("spot_avg_cut".into(), per_point.into());
    }
    let film = match region {
        Some(r) => crate::part::crop(&film, r),
        None => film,
    };
    (film, stats, t.elapsed().as_secs_f64())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_billion_vpls_are_tens_of_gib() {
        let e = render_estimate(
            64,
            1,
            1_000_000_000,
            &crate::solver::lightcuts::LightcutsSettings::default(),
        );
        // 36 B per VPL plus two 64-B tree nodes per VPL.
        assert!(e.total() > 150 << 30, "{e:?}");
        assert!(e.total() < 200 << 30, "{e:?}");
    }

    #[test]
    fn saturates_instead_of_overflowing() {
        let e = render_estimate(
            u64::MAX,
            u64::MAX,
            u64::MAX,
            &crate::solver::lightcuts::LightcutsSettings::default(),
        );
        assert_eq!(e.total(), u64::MAX);
    }
}
