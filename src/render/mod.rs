//! One render from start to finish, without the command line: the scene's inputs
//! ([`crate::solver::prepare`]), the pilot of `--target-error` ([`crate::render::target`]), the
//! solve ([`crate::solver::solve`]) and the auxiliary layers ([`crate::render::aov`]). The render
//! command and the estimate call this.

pub mod aov;
pub mod estimate;
pub mod report;
pub mod target;

use crate::film::Film;
use crate::light::{GenerateStats, LightSet};
use crate::scene::Scene;
use crate::solver::{self, Backend, Inputs, Prepare, Settings, SolverStats};
use crate::util::error::Result;
use crate::visibility::BackendKind;
use indicatif::ProgressBar;
use std::time::Instant;

/// What to render and how.
#[derive(Clone, Debug)]
pub struct RenderConfig {
    /// The method and its settings.
    pub settings: Box<dyn Settings>,
    pub backend: BackendKind,
    /// How the inputs are made (samples per pixel, VPL source, spot stage, seed); its
    /// `methods` and `extra_memory` are filled by [`RenderConfig::prepare`].
    pub inputs: Prepare,
    /// Render only this region (`--part`); the film is then the region's size.
    pub region: Option<crate::film::region::Region>,
    /// Choose the method's knob for this mean relative error ([`crate::render::target`]).
    pub target_error: Option<f64>,
    /// Auxiliary layers to compute ([`crate::render::aov`]); those describing the method's work
    /// need a method that reports them ([`Settings::images`]).
    pub aovs: Vec<crate::render::aov::Aov>,
}

impl RenderConfig {
    /// `settings` over the scene's own inputs ([`Prepare::new`]) on `backend`.
    pub fn new(scene: &Scene, settings: Box<dyn Settings>, backend: BackendKind) -> RenderConfig {
        RenderConfig {
            settings,
            backend,
            inputs: Prepare::new(scene),
            region: None,
            target_error: None,
            aovs: Vec::new(),
        }
    }

    /// The preparation of this render's inputs, with its method and auxiliary channels
    /// counted in the memory check.
    pub fn prepare(&self, scene: &Scene) -> Prepare {
        let mut p = self.inputs.clone();
        p.region = self.region;
        p.methods = vec![self.settings.clone()];
        // Each auxiliary channel, and its copy written out.
        let pixels = scene.camera.width as u64 * scene.camera.height as u64;
        let channels: usize = self.aovs.iter().map(|a| a.channels().len()).sum();
        if channels > 0 {
            p.extra_memory
                .push(("AOVs", pixels.saturating_mul(8 * channels as u64)));
        }
        p
    }

    /// The spot stage: the inputs' mode, else the method's default.
    pub fn spot_mode(&self) -> crate::solver::cut::spot::SpotMode {
        self.inputs
            .spot
            .unwrap_or_else(|| self.settings.default_spot())
    }

    /// The memory this render needs ([`crate::solver::inputs::memory_estimate`]).
    pub fn memory_estimate(&self, scene: &Scene) -> crate::util::memory::Estimate {
        crate::solver::inputs::memory_estimate(scene, &self.prepare(scene))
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
    pub pilot: Option<crate::render::target::PilotReport>,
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

/// A render's inputs and the settings it renders with (the configuration's, or the
/// pilot's choice for `--target-error`).
pub struct SetUp<'a> {
    pub inputs: Inputs<'a>,
    pub settings: Box<dyn Settings>,
    pub pilot: Option<crate::render::target::PilotReport>,
}

/// Prepares the inputs of a render of `scene` with `cfg` and runs the pilot when it has a
/// target error.
pub fn set_up<'a>(
    scene: &'a Scene,
    cfg: &RenderConfig,
    progress: &ProgressBar,
) -> Result<SetUp<'a>> {
    let inputs = solver::prepare(scene, Backend::Build(cfg.backend), cfg.prepare(scene))?;
    let (settings, pilot) = match cfg.target_error {
        None => (cfg.settings.clone(), None),
        Some(e) => {
            progress.set_message(format!(
                "{}: pilot for --target-error {e}",
                cfg.settings.method()
            ));
            let (s, report) = crate::render::target::choose(&inputs, cfg.settings.as_ref(), e)
                .map_err(|e| crate::util::error::Error::Usage(format!("pilot: {e}")))?;
            (s, Some(report))
        }
    };
    Ok(SetUp {
        inputs,
        settings,
        pilot,
    })
}

/// Renders `scene` with `cfg`; `progress` is advanced per finished pixel.
pub fn render(scene: &Scene, cfg: &RenderConfig, progress: &ProgressBar) -> Result<RenderOutput> {
    let t0 = Instant::now();
    let SetUp {
        inputs,
        settings,
        pilot,
    } = set_up(scene, cfg, progress)?;
    let solved = solver::solve(&inputs, settings.as_ref(), cfg.region, progress);
    let aovs = crate::render::aov::render(
        &cfg.aovs,
        scene,
        inputs.vis(),
        &inputs.gather,
        &solved.stats.images,
        cfg.region,
    )
    .map_err(|e| crate::util::error::Error::Usage(format!("--aovs: {e}")))?;
    let points = inputs.gather.points.len();
    let clamping = inputs.clamping.clone().map(|mut c| {
        c.finish(&solved.film);
        c
    });
    Ok(RenderOutput {
        film: solved.film,
        aovs,
        settings,
        pilot,
        time: Timings {
            total: t0.elapsed().as_secs_f64(),
            build: inputs.time.build,
            vpl: inputs.time.vpl,
            gather: inputs.time.gather,
            render: solved.time_s,
        },
        backend: inputs.vis().name(),
        clamping,
        gather_points: points - inputs.volume_points,
        volume_points: inputs.volume_points,
        time_samples: if scene.has_motion() { points } else { 0 },
        lens_samples: if scene.camera.has_lens() { points } else { 0 },
        effects: effects(scene, cfg.inputs.spp),
        generate: inputs.generate,
        lights: inputs.lights,
        solver: solved.stats,
    })
}
