//! What a render reports, in one place: the stats JSON (`render --stats`) and the EXR
//! metadata are both made from a [`RenderReport`], so the two never disagree.

use crate::light::clamp::ClampReport;
use crate::render::target::PilotReport;
use crate::render::{RenderConfig, RenderOutput, Timings};
use crate::scene::{Scene, VplDistribution};
use crate::solver::cut::spot::SpotMode;
use crate::solver::VplSource;
use crate::util::provenance::Provenance;
use serde::Serialize;
use serde_json::{Map, Value};

/// The VPLs of a render.
#[derive(Clone, Debug, Serialize)]
pub struct VplReport {
    pub total: usize,
    pub omni: usize,
    pub oriented: usize,
    pub directional: usize,
    /// Path depths (unknown for a loaded set: the file does not record them).
    pub direct: Option<usize>,
    pub indirect: Option<usize>,
    pub medium: Option<usize>,
    pub paths: u64,
    pub loaded: bool,
    pub distribution: VplDistribution,
    pub candidates: u64,
    pub accepted: u64,
    pub acceptance_rate: f64,
}

/// Gather points, in total and per pixel.
#[derive(Clone, Debug, Serialize)]
pub struct GatherReport {
    pub surface: usize,
    pub volume: usize,
    pub per_pixel: f64,
    pub surface_per_pixel: f64,
    pub volume_per_pixel: f64,
    pub time_samples: usize,
    pub time_samples_per_pixel: f64,
    pub lens_samples: usize,
    pub lens_samples_per_pixel: f64,
}

/// A render's statistics: the stats JSON as a type.
#[derive(Clone, Debug, Serialize)]
pub struct RenderReport {
    /// [`crate::util::provenance::SCHEMA_VERSION`].
    pub schema_version: u32,
    pub method: &'static str,
    /// The method's settings ([`crate::solver::SettingsData::to_json`]): those rendered
    /// with, after `--target-error`'s choice.
    pub settings: Value,
    /// What `--target-error`'s pilot found (null without it).
    pub target_error: Option<PilotReport>,
    pub spot: SpotMode,
    pub backend: &'static str,
    pub scene: String,
    pub width: usize,
    pub height: usize,
    pub spp: usize,
    /// `K/N` of a partial render.
    pub part: Option<String>,
    pub loaded_prep: bool,
    pub seed: u64,
    /// The render seed ([`Scene::seed`]): camera jitter and the solvers' sampling.
    pub render_seed: u64,
    pub max_bounces: u32,
    pub clamp: Option<f32>,
    pub threads: usize,
    pub vpls: VplReport,
    pub time_s: Timings,
    pub shadow_rays: u64,
    pub shadow_rays_per_s: f64,
    pub light_evals: u64,
    pub mean_rgb: [f64; 3],
    pub clamping: Option<ClampReport>,
    pub effects: Vec<&'static str>,
    pub gather_points: GatherReport,
    /// Program, command line, machine, times, peak memory and input digests.
    pub provenance: Provenance,
    /// The method's own figures (cut sizes, matrix sizes, …), at the top level.
    #[serde(flatten)]
    pub extra: Map<String, Value>,
}

impl RenderReport {
    /// The report of `out`, a render of `scene` with `cfg` (`part`: the `--part` text).
    pub fn new(
        scene: &Scene,
        cfg: &RenderConfig,
        out: &RenderOutput,
        part: Option<String>,
        provenance: Provenance,
    ) -> RenderReport {
        let l = &out.lights;
        // A preparation's VPLs were generated for this scene; a VPL file's may not be.
        let generated = !matches!(cfg.inputs.vpls, VplSource::File(_));
        let pixels = (out.film.width * out.film.height).max(1) as f64;
        let per_pixel = |n: usize| n as f64 / pixels;
        let g = &out.generate;
        RenderReport {
            schema_version: crate::util::provenance::SCHEMA_VERSION,
            provenance,
            method: out.settings.method().name,
            settings: out.settings.to_json(),
            target_error: out.pilot.clone(),
            spot: cfg.spot_mode(),
            backend: out.backend,
            scene: crate::util::provenance::escape_path(&scene.path),
            width: out.film.width,
            height: out.film.height,
            spp: cfg.inputs.spp,
            part,
            loaded_prep: matches!(cfg.inputs.vpls, VplSource::Prep(_)),
            seed: scene.vpl.seed,
            render_seed: scene.seed,
            max_bounces: scene.vpl.max_bounces,
            clamp: scene.vpl.clamp,
            threads: rayon::current_num_threads(),
            vpls: VplReport {
                total: l.len(),
                omni: l.omni.len(),
                oriented: l.oriented.len(),
                directional: l.directional.len(),
                direct: generated.then_some(g.direct),
                indirect: generated.then_some(g.indirect),
                medium: generated.then_some(g.medium),
                paths: g.paths,
                loaded: !generated,
                distribution: scene.vpl.distribution,
                candidates: g.candidates,
                accepted: g.accepted,
                acceptance_rate: g.acceptance_rate(),
            },
            time_s: out.time,
            shadow_rays: out.solver.shadow_rays,
            shadow_rays_per_s: out.solver.shadow_rays as f64 / out.time.render.max(1e-9),
            light_evals: out.solver.light_evals,
            mean_rgb: out.film.mean().to_array(),
            clamping: out.clamping.clone(),
            effects: out.effects.clone(),
            gather_points: GatherReport {
                surface: out.gather_points,
                volume: out.volume_points,
                per_pixel: per_pixel(out.gather_points + out.volume_points),
                surface_per_pixel: per_pixel(out.gather_points),
                volume_per_pixel: per_pixel(out.volume_points),
                time_samples: out.time_samples,
                time_samples_per_pixel: per_pixel(out.time_samples),
                lens_samples: out.lens_samples,
                lens_samples_per_pixel: per_pixel(out.lens_samples),
            },
            extra: out.solver.extra.clone(),
        }
    }

    /// The stats JSON, pretty-printed.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_default()
    }

    /// The EXR header attributes: `manylight.*` keys for the render's identity and
    /// headline figures (the full report is the stats JSON).
    pub fn exr_metadata(&self) -> Vec<(String, String)> {
        let v = &self.vpls;
        [
            ("method", self.method.to_string()),
            ("settings", self.settings.to_string()),
            ("backend", self.backend.to_string()),
            ("scene", self.scene.clone()),
            ("seed", self.seed.to_string()),
            ("render_seed", self.render_seed.to_string()),
            ("spp", self.spp.to_string()),
            ("vpls", v.total.to_string()),
            ("vpls.omni", v.omni.to_string()),
            ("vpls.oriented", v.oriented.to_string()),
            ("vpls.directional", v.directional.to_string()),
            ("max_bounces", self.max_bounces.to_string()),
            ("clamp", self.clamp.map_or("none".into(), |c| c.to_string())),
            ("time_s", format!("{:.6}", self.time_s.total)),
            ("shadow_rays", self.shadow_rays.to_string()),
        ]
        .into_iter()
        .map(|(k, v)| (format!("manylight.{k}"), v))
        .chain(self.provenance.exr_metadata())
        .collect()
    }

    /// The one-line summary `render` prints on standard error.
    pub fn summary(&self, out: &std::path::Path) -> String {
        let v = &self.vpls;
        format!(
            "{} {}x{} spp {} | {} VPLs ({} omni, {} oriented, {} directional) | {:.2} s ({:.2} render) | {} shadow rays, {:.2} Mrays/s | {}",
            self.method,
            self.width,
            self.height,
            self.spp,
            v.total,
            v.omni,
            v.oriented,
            v.directional,
            self.time_s.total,
            self.time_s.render,
            self.shadow_rays,
            self.shadow_rays_per_s / 1e6,
            out.display()
        )
    }
}
