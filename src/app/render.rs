//! `manylight render`: arguments → a validated [`RenderJob`] (scene loaded, method
//! settings checked, every output declared) → the render → its outputs, committed together.

use super::{backend_kind, progress_bar, stats_file};
use crate::cli::RenderArgs;
use crate::film;
use crate::output::{Kind, Outputs};
use crate::render::report::RenderReport;
use crate::render::{self, RenderConfig, RenderOutput};
use crate::scene::Scene;
use crate::solver::cut::spot::SpotMode;
use crate::solver::{Method, VplSource, METHODS};
use crate::util::error::{Error, Result};
use std::path::PathBuf;

/// `--method`, else the scene's `[render] method` (an unknown name is an error at its
/// line), else brute force.
pub fn method_of(flag: Option<&'static Method>, scene: &Scene) -> Result<&'static Method> {
    match (flag, &scene.method) {
        (Some(m), _) => Ok(m),
        (None, Some((name, line))) => crate::solver::method(name).ok_or_else(|| {
            Error::input(
                &scene.path,
                Some(*line),
                format!(
                    "render.method: unknown method `{name}` (known: {})",
                    crate::solver::TABLE.names().join(", ")
                ),
            )
        }),
        (None, None) => Ok(&crate::solver::brute::METHOD),
    }
}

/// The methods whose solvers report the per-pixel image `name`.
fn reporting(name: &str) -> String {
    let m: Vec<&str> = METHODS
        .iter()
        .filter(|m| (m.defaults)().images().iter().any(|(n, _)| *n == name))
        .map(|m| m.name)
        .collect();
    m.join(" or ")
}

/// `--spot-error`: 0 = exact, else a cut at that relative error.
fn spot_mode(flag: Option<f32>) -> Result<Option<SpotMode>> {
    match flag {
        None => Ok(None),
        Some(0.0) => Ok(Some(SpotMode::Exact)),
        Some(e) if e.is_finite() && e > 0.0 => Ok(Some(crate::solver::spot_cut(e))),
        Some(e) => Err(Error::Usage(format!(
            "--spot-error must be finite and >= 0, got {e}"
        ))),
    }
}

/// `--target-error`: finite, in (0, 1).
fn target_error(flag: Option<f64>) -> Result<Option<f64>> {
    match flag {
        Some(e) if !(e.is_finite() && e > 0.0 && e < 1.0) => Err(Error::Usage(format!(
            "--target-error must be in (0, 1), got {e}"
        ))),
        e => Ok(e),
    }
}

/// What a [`RenderJob`] produces.
enum Target {
    /// The image (`--out`) and the other outputs asked for.
    Image(PathBuf),
    /// Only the measurement of `--estimate` (`-`: standard output).
    Estimate(PathBuf),
}

/// A render ready to run: everything checked, every output declared.
pub struct RenderJob<'a> {
    args: &'a RenderArgs,
    /// When the command started (the provenance's start time), and its monotonic twin.
    start: std::time::SystemTime,
    started: std::time::Instant,
    target: Target,
    scene: Scene,
    cfg: RenderConfig,
    /// `(K, N)` of `--part K/N`.
    part: Option<(usize, usize)>,
    png: Option<PathBuf>,
    files: Outputs,
    /// The digests of every input, taken before the render.
    inputs: Vec<crate::util::provenance::InputHash>,
}

impl<'a> RenderJob<'a> {
    /// Loads the scene and validates the arguments against it; refuses outputs that
    /// clash with an input or with each other before anything is rendered.
    pub fn new(a: &'a RenderArgs) -> Result<RenderJob<'a>> {
        let (start, started) = (std::time::SystemTime::now(), std::time::Instant::now());
        let target = match (&a.estimate, &a.out) {
            (Some(e), _) => Target::Estimate(e.clone()),
            (None, Some(out)) => Target::Image(out.clone()),
            (None, None) => {
                return Err(Error::Usage(
                    "give --out OUT.exr, or --estimate FILE.json to measure instead".into(),
                ))
            }
        };
        if !a.exposure.is_finite() {
            return Err(Error::Usage("--exposure must be finite".into()));
        }
        let backend = backend_kind(a.backend, a.quiet)?;
        let mut ov = a.scene_overrides.overrides();
        ov.spp = a.spp;
        let scene = Scene::load(&a.scene, &ov)?;
        let method = method_of(a.method, &scene)?;
        let settings = a.methods.settings(method).map_err(Error::Usage)?;
        if a.target_error.is_some() {
            // The target chooses the knob: a value given for it would be dropped.
            if let Some(flag) = method
                .knob
                .iter()
                .flat_map(|k| k.flags)
                .find(|f| a.methods.given(f))
            {
                return Err(Error::Usage(format!(
                    "--target-error chooses {method}'s --{flag} itself; give one of them, not both"
                )));
            }
        }
        let images = settings.images();
        for (flag, path, name) in [
            ("--cut-image", &a.cut_image, "cut_size"),
            ("--bound-image", &a.bound_image, "error_bound"),
        ] {
            if path.is_some() && !images.iter().any(|(n, _)| *n == name) {
                return Err(Error::Usage(format!(
                    "{flag} needs --method {}",
                    reporting(name)
                )));
            }
        }
        let aovs = match &a.aovs {
            Some(text) => crate::render::aov::Aov::parse_list(text).map_err(Error::Usage)?,
            None => Vec::new(),
        };
        for aov in &aovs {
            let Some(name) = aov.solver_image() else {
                continue;
            };
            if !images.iter().any(|(n, _)| *n == name) {
                return Err(Error::Usage(format!(
                    "--aovs {}: method {} has no {}; it needs --method {}",
                    aov.name(),
                    method.name,
                    if *aov == crate::render::aov::Aov::Cut {
                        "cuts"
                    } else {
                        "error bound"
                    },
                    reporting(name)
                )));
            }
        }
        let part = a
            .part
            .as_deref()
            .map(|t| crate::batch::part::parse_part(t, scene.camera.height))
            .transpose()?;
        if part.is_some() && (a.cut_image.is_some() || a.bound_image.is_some()) {
            return Err(Error::Usage(
                "--cut-image and --bound-image cannot be combined with --part".into(),
            ));
        }
        let (w, h) = (scene.camera.width, scene.camera.height);
        let mut cfg = RenderConfig::new(&scene, settings, backend);
        cfg.inputs.spot = spot_mode(a.spot_error)?;
        cfg.inputs.vpls = match (&a.load_prep, &a.load_vpls) {
            (Some(p), _) => VplSource::Prep(p.clone()),
            (None, Some(p)) => VplSource::File(p.clone()),
            (None, None) => VplSource::Generate,
        };
        cfg.region = part.map(|(k, n)| crate::film::region::partition(w, h, k, n));
        cfg.target_error = target_error(a.target_error)?;
        cfg.aovs = aovs;
        let png = match &target {
            Target::Image(out) => a.png.as_ref().map(|p| {
                // `--png` beside a discarded image is discarded too.
                p.clone().unwrap_or_else(|| {
                    if crate::output::is_discard(out) {
                        out.clone()
                    } else {
                        out.with_extension("png")
                    }
                })
            }),
            Target::Estimate(_) => None,
        };
        let mut files = Outputs::new();
        files.inputs(scene.inputs().iter().map(PathBuf::as_path))?;
        files.inputs(a.load_vpls.iter().chain(&a.load_prep).map(PathBuf::as_path))?;
        match &target {
            Target::Image(out) => {
                files.declare_as(out, Kind::Exr, "--out")?;
                for (p, kind, role) in [
                    (png.as_ref(), Kind::Png, "--png"),
                    (a.cut_image.as_ref(), Kind::Png, "--cut-image"),
                    (a.bound_image.as_ref(), Kind::Exr, "--bound-image"),
                    (a.save_vpls.as_ref(), Kind::Vpl, "--save-vpls"),
                    (stats_file(&a.stats), Kind::Json, "--stats"),
                ] {
                    if let Some(p) = p {
                        files.declare_as(p, kind, role)?;
                    }
                }
            }
            // The only output of a measurement.
            Target::Estimate(e) if e.as_os_str() != "-" => files.declare(e, Kind::Json)?,
            Target::Estimate(_) => {}
        }
        let paths: Vec<&std::path::Path> = scene
            .inputs()
            .iter()
            .chain(&a.load_vpls)
            .chain(&a.load_prep)
            .map(PathBuf::as_path)
            .collect();
        let inputs = crate::util::provenance::hash_inputs(&paths)?;
        Ok(RenderJob {
            inputs,
            args: a,
            start,
            started,
            target,
            scene,
            cfg,
            part,
            png,
            files,
        })
    }

    /// Renders, stages every output and commits them together; prints the stats JSON
    /// for `--stats -` and the summary line unless quiet.
    pub fn run(mut self) -> Result<()> {
        let out_path = match &self.target {
            Target::Image(p) => p.clone(),
            Target::Estimate(p) => {
                let p = p.clone();
                return self.estimate(&p);
            }
        };
        let (a, scene) = (self.args, &self.scene);
        if let (Some((k, n)), false) = (self.part, a.force) {
            if self.up_to_date(&out_path) {
                // Shown in batch jobs even when quiet: a log must say why a part did nothing.
                let level = if std::env::var_os("SLURM_JOB_ID").is_some() {
                    log::Level::Warn
                } else {
                    log::Level::Info
                };
                log::log!(
                    level,
                    "part {k}/{n} is up to date in {} (same inputs and settings); skipped (--force renders it again)",
                    out_path.display()
                );
                return Ok(());
            }
        }
        let pb = progress_bar((scene.camera.width * scene.camera.height) as u64, a.quiet);
        pb.set_message(format!(
            "{} on {}",
            self.cfg.settings.method(),
            self.cfg.backend
        ));
        let out = render::render(scene, &self.cfg, &pb)?;
        pb.finish_and_clear();
        let provenance = crate::util::provenance::Provenance::new(self.start, self.inputs.clone());
        let report = RenderReport::new(scene, &self.cfg, &out, a.part.clone(), provenance);
        let meta = self.metadata(&report, &out);
        let files = &mut self.files;
        let image = film::ExrImage {
            film: &out.film,
            // A part lies at its place in the whole picture (OpenEXR's data window inside
            // the display window), so standard tools show it where it belongs.
            window: self.cfg.region.map(|r| film::Window {
                full: (scene.camera.width, scene.camera.height),
                origin: (r.x0, r.y0),
            }),
            channels: &out.aovs,
        };
        film::stage_exr_image(files, &out_path, &image, &meta)?;
        if let Some(path) = &self.png {
            film::stage_png(files, path, &out.film, a.exposure)?;
        }
        let scale = |name: &str| {
            let images = self.cfg.settings.images();
            images.iter().find(|(n, _)| *n == name).map_or(1.0, |i| i.1)
        };
        let (w, h) = (out.film.width, out.film.height);
        for (name, values) in &out.solver.images {
            match (*name, &a.cut_image, &a.bound_image) {
                ("cut_size", Some(p), _) => {
                    film::stage_scalar_png(files, p, w, h, values, scale(name))?;
                }
                ("error_bound", _, Some(p)) => {
                    let pixels = values.iter().map(|&v| glam::Vec3::splat(v)).collect();
                    let f = film::Film::from_pixels(w, h, pixels)
                        .ok_or_else(|| Error::Usage("internal: bound image size".into()))?;
                    film::stage_exr(files, p, &f, &meta)?;
                }
                _ => {}
            }
        }
        if let Some(p) = &a.save_vpls {
            crate::light::io::stage(files, p, &out.lights)?;
        }
        let stats = a.stats.as_ref().map(|_| report.to_json());
        if let (Some(text), Some(p)) = (&stats, stats_file(&a.stats)) {
            files.stage(p, |w| {
                std::io::Write::write_all(w, text.as_bytes()).map_err(Into::into)
            })?;
        }
        self.files.commit()?;
        if let (Some(text), None) = (&stats, stats_file(&a.stats)) {
            outln!("{text}");
        }
        log::info!("{}", report.summary(&out_path));
        let t = &out.time;
        log::debug!(
            "timings: backend build {:.3} s, VPLs {:.3} s, gather {:.3} s, solve {:.3} s, total {:.3} s",
            t.build,
            t.vpl,
            t.gather,
            t.render,
            t.total
        );
        Ok(())
    }

    /// The EXR metadata: the report's keys, plus what decides the pixel values (so that
    /// `merge` can refuse parts of other renders) and a part's region.
    fn metadata(&self, report: &RenderReport, out: &RenderOutput) -> Vec<(String, String)> {
        use crate::batch::part::keys;
        let (scene, cfg) = (&self.scene, &self.cfg);
        let mut meta = report.exr_metadata();
        let config = crate::batch::part::Fnv::default()
            .str(out.settings.method().name)
            .str(&out.settings.to_json().to_string())
            .str(&format!("{:?}", cfg.spot_mode()))
            .str(&cfg.inputs.spp.to_string())
            .str(out.backend)
            .hex();
        meta.push((
            keys::SCENE_HASH.into(),
            format!("{:016x}", crate::batch::prep::scene_hash(scene)),
        ));
        meta.push((
            keys::VPL_HASH.into(),
            format!("{:016x}", crate::batch::prep::vpl_hash(&out.lights)),
        ));
        meta.push((keys::CONFIG.into(), config));
        meta.push((REQUEST.into(), self.request_hash()));
        if let (Some((k, n)), Some(r)) = (self.part, cfg.region) {
            let size = (scene.camera.width, scene.camera.height);
            meta.extend(crate::batch::part::part_metadata(r, k, n, size));
        }
        meta
    }
}

/// EXR attribute: the hash of what was asked for (method settings, spot stage, spp,
/// backend, scene, part, target error, AOVs) and the inputs' digests, known before rendering.
const REQUEST: &str = "manylight.request_hash";

impl RenderJob<'_> {
    fn request_hash(&self) -> String {
        let cfg = &self.cfg;
        let mut h = crate::batch::part::Fnv::default()
            .str(cfg.settings.method().name)
            .str(&cfg.settings.to_json().to_string())
            .str(&format!("{:?}", cfg.spot_mode()))
            .str(&cfg.inputs.spp.to_string())
            .str(&cfg.backend.to_string())
            .str(&format!(
                "{:016x}",
                crate::batch::prep::scene_hash(&self.scene)
            ))
            .str(&format!("{:?} {:?}", self.part, cfg.target_error))
            .str(&format!("render seed {}", cfg.inputs.seed));
        // Only when asked for, so that parts made before the flag existed stay up to date.
        if !cfg.aovs.is_empty() {
            h = h.str(&format!("aovs {:?}", cfg.aovs));
        }
        for i in &self.inputs {
            h = h.str(&i.sha256);
        }
        h.hex()
    }

    /// Whether OUT is a part made by a render asking for the same as this one from the
    /// same inputs (its request hash and its part number match).
    fn up_to_date(&self, out: &std::path::Path) -> bool {
        let Ok(meta) = film::read_exr_metadata(out) else {
            return false;
        };
        let get = |k: &str| meta.iter().find(|(n, _)| n == k).map(|(_, v)| v.as_str());
        let part = self.part.map(|(k, n)| (k.to_string(), n.to_string()));
        get(REQUEST) == Some(self.request_hash().as_str())
            && part.is_some_and(|(k, n)| {
                get(crate::batch::part::keys::K) == Some(k.as_str())
                    && get(crate::batch::part::keys::N) == Some(n.as_str())
            })
    }
}

/// The `--estimate` file: what was measured, and the figures at its top level.
#[derive(serde::Serialize)]
struct EstimateFile<'a> {
    /// Raised when a key changes meaning or goes.
    version: u32,
    scene: String,
    method: &'static str,
    part: Option<&'a str>,
    #[serde(flatten)]
    estimate: &'a crate::render::estimate::Estimate,
}

impl RenderJob<'_> {
    /// `--estimate`: measures this render ([`crate::render::estimate`]) and writes the JSON to
    /// `path` (`-`: standard output); logs a one-line summary.
    fn estimate(mut self, path: &std::path::Path) -> Result<()> {
        let start_s = self.started.elapsed().as_secs_f64();
        let e = crate::render::estimate::measure(&self.scene, &self.cfg, start_s)?;
        let file = EstimateFile {
            version: 1,
            scene: crate::util::provenance::escape_path(&self.scene.path),
            method: self.cfg.settings.method().name,
            part: self.args.part.as_deref(),
            estimate: &e,
        };
        // One figure per line (`  "seconds": 12.5,`), for batch scripts that read it
        // with sed.
        let text = serde_json::to_string_pretty(&file)
            .map_err(|e| Error::Usage(format!("internal: estimate JSON: {e}")))?;
        match (path.as_os_str() != "-").then_some(path) {
            Some(p) => {
                self.files.stage(p, |w| {
                    std::io::Write::write_all(w, format!("{text}\n").as_bytes()).map_err(Into::into)
                })?;
                self.files.commit()?;
            }
            None => outln!("{text}"),
        }
        log::info!(
            "estimate: {} of memory (pilot peak {}), {:.1} s on {} threads ({} pixels; pilot rows {}..{})",
            crate::util::memory::human(e.memory_bytes),
            e.peak_rss_bytes.map_or("unknown".into(), crate::util::memory::human),
            e.seconds,
            e.threads,
            e.pixels,
            e.pilot.rows[0],
            e.pilot.rows[1],
        );
        let p = &e.pilot;
        log::debug!(
            "estimate: start {:.3} s, set-up {:.3} s, solve of no pixels {:.3} s, of {} pixels {:.3} s",
            p.start_s,
            p.set_up_s,
            p.global_s,
            p.pixels,
            p.solve_s
        );
        Ok(())
    }
}

/// `manylight render`.
pub fn run(a: &RenderArgs) -> Result<()> {
    RenderJob::new(a)?.run()
}
