//! `manylight`: parse → validate → run → print the error chain → exit code
//! (0 success, 2 bad input or usage, 1 anything else).

use clap::error::ErrorKind;
use clap::{CommandFactory, Parser};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use manylight::cli::{BackendArg, Cli, Command, RenderArgs, SweepArgs};
use manylight::error::{Error, Result};
use manylight::film::{self, metrics};
use manylight::light::OrientedVpl;
use manylight::memory;
use manylight::output::{self, Kind, Outputs};
use manylight::render::{self, RenderConfig};
use manylight::scene::{Overrides, Scene};
use manylight::solver::cut::spot::SpotMode;
use manylight::solver::{Method, METHODS};
use manylight::visibility::{self, BackendKind};
use serde_json::json;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Writes to standard output without a newline; see [`emit`].
macro_rules! out {
    ($($t:tt)*) => { emit(format_args!($($t)*), false) };
}

/// Writes a line to standard output; see [`emit`].
macro_rules! outln {
    ($($t:tt)*) => { emit(format_args!($($t)*), true) };
}

/// Standard output that never panics: a reader that went away (`| head`) ends the process
/// quietly with the shell's code for SIGPIPE (141); any other failure (a full disk under
/// `> file`) is reported and ends it with exit code 1, so results are never lost silently.
fn emit(args: std::fmt::Arguments<'_>, newline: bool) {
    use std::io::Write;
    let mut s = std::io::stdout().lock();
    let r = s
        .write_fmt(args)
        .and_then(|()| if newline { s.write_all(b"\n") } else { Ok(()) })
        .and_then(|()| s.flush());
    if let Err(e) = r {
        if e.kind() == std::io::ErrorKind::BrokenPipe {
            std::process::exit(141);
        }
        eprintln!("manylight: error: standard output: {e}");
        std::process::exit(1);
    }
}

fn main() -> ExitCode {
    if let Err(e) = output::install_signal_cleanup("manylight") {
        eprintln!("manylight: warning: cannot watch for signals: {e}");
    }
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        // `--help`, `--version`, and help for a bare `manylight`, are printed as clap has them.
        Err(e) if e.kind() == ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand => e.exit(),
        Err(e) if matches!(e.kind(), ErrorKind::DisplayHelp | ErrorKind::DisplayVersion) => {
            let _ = e.print();
            return ExitCode::SUCCESS;
        }
        // Any other flag error is one line, like every other usage error, with a pointer
        // to the help of the subcommand it was given to (clap's usage block would bury it).
        Err(e) => {
            let text = e.to_string();
            let first = text.lines().next().unwrap_or_default();
            let cmd = Cli::command();
            let sub = std::env::args().skip(1).find(|a| {
                cmd.get_subcommands()
                    .any(|s| s.get_name() == a || s.get_all_aliases().any(|n| n == a))
            });
            let help = sub.map_or("manylight --help".to_string(), |s| {
                format!("manylight {s} --help")
            });
            eprintln!(
                "manylight: error: {} (see '{help}')",
                first.strip_prefix("error: ").unwrap_or(first)
            );
            return ExitCode::from(2);
        }
    };
    if let Some(n) = cli.threads {
        if let Err(e) = manylight::pool::init(n) {
            eprintln!("manylight: {e}");
            return ExitCode::from(2);
        }
    } else {
        let _ = manylight::pool::init(0);
    }
    let res = match cli.command {
        Command::Render(args) => run_render(&args),
        Command::Sweep(args) => run_sweep(&args),
        Command::Bench {
            quick,
            out,
            section,
        } => {
            let opts = manylight::bench::Options {
                quick,
                out,
                sections: section,
            };
            manylight::bench::run(&opts, |section| {
                use std::io::Write;
                out!("{section}");
                let _ = std::io::stdout().flush();
            })
            .map(|_| ())
        }
        Command::Prepare(args) => run_prepare(&args),
        Command::Merge { parts, out, png } => run_merge(&parts, &out, png.as_deref()),
        Command::Info { scene } => run_info(&scene),
        Command::Diff {
            image,
            reference,
            json,
            exact: true,
            ..
        } => {
            let _ = json;
            run_exact(&image, &reference)
        }
        Command::Diff {
            image,
            reference,
            json,
            error_image,
            error_scale,
            ..
        } => run_diff(
            &image,
            &reference,
            json,
            error_image.as_deref(),
            error_scale,
        ),
    };
    match res {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("manylight: error: {e}");
            ExitCode::from(match e {
                Error::Input { .. } | Error::Usage(_) | Error::Film(_) | Error::Backend(_) => 2,
                Error::Io { .. } | Error::Differ(_) => 1,
            })
        }
    }
}

fn backend_kind(arg: Option<BackendArg>, quiet: bool) -> Result<BackendKind> {
    Ok(match arg {
        Some(BackendArg::Embree) if !visibility::embree_available() => {
            return Err(Error::Backend(visibility::BackendError::EmbreeUnavailable))
        }
        Some(BackendArg::Embree) => BackendKind::Embree,
        Some(BackendArg::Bvh) => BackendKind::Bvh,
        Some(BackendArg::Brute) => BackendKind::Brute,
        None => {
            let k = BackendKind::default_available();
            if k != BackendKind::Embree && !quiet {
                eprintln!("manylight: note: {}", visibility::EMBREE_ADVICE);
            }
            k
        }
    })
}

fn progress_bar(len: u64, quiet: bool) -> ProgressBar {
    if quiet || !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let pb = ProgressBar::with_draw_target(Some(len), ProgressDrawTarget::stderr());
    if let Ok(style) = ProgressStyle::with_template(
        "{spinner} {msg} [{bar:40}] {percent}% {elapsed_precise} eta {eta}",
    ) {
        pb.set_style(style.progress_chars("=> "));
    }
    pb
}

/// `--method`, else the scene's `[render] method` (an unknown name is an error at its
/// line), else brute force.
fn method_of(flag: Option<&'static Method>, scene: &Scene) -> Result<&'static Method> {
    match (flag, &scene.method) {
        (Some(m), _) => Ok(m),
        (None, Some((name, line))) => manylight::solver::method(name).ok_or_else(|| {
            Error::input(
                &scene.path,
                Some(*line),
                format!(
                    "render.method: unknown method `{name}` (known: {})",
                    manylight::solver::TABLE.names().join(", ")
                ),
            )
        }),
        (None, None) => Ok(&manylight::solver::brute::METHOD),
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

fn run_render(a: &RenderArgs) -> Result<()> {
    if !a.exposure.is_finite() {
        return Err(Error::Usage("--exposure must be finite".into()));
    }
    let backend = backend_kind(a.backend, a.quiet)?;
    let mut ov = a.scene_overrides.overrides();
    ov.spp = a.spp;
    let scene = Scene::load(&a.scene, &ov)?;
    let (spp, method) = (scene.spp, method_of(a.method, &scene)?);
    let settings = a.methods.settings(method).map_err(Error::Usage)?;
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
    let spot = match a.spot_error {
        None => None,
        Some(0.0) => Some(SpotMode::Exact),
        Some(e) if e.is_finite() && e > 0.0 => Some(manylight::solver::spot_cut(e)),
        Some(e) => {
            return Err(Error::Usage(format!(
                "--spot-error must be finite and >= 0, got {e}"
            )))
        }
    };
    let tile = a
        .tile
        .as_deref()
        .map(|t| manylight::tile::parse_tile(t, scene.camera.height))
        .transpose()?;
    if tile.is_some() && (a.cut_image.is_some() || a.bound_image.is_some()) {
        return Err(Error::Usage(
            "--cut-image and --bound-image cannot be combined with --tile".into(),
        ));
    }
    let region = tile
        .map(|(k, n)| manylight::tile::partition(scene.camera.width, scene.camera.height, k, n));
    let cfg = RenderConfig {
        settings,
        spot,
        backend,
        spp,
        load_vpls: a.load_vpls.clone(),
        load_prep: a.load_prep.clone(),
        region,
    };
    // Every output is checked against every input and every other output before the
    // render starts, and all of them are committed together at the end.
    let png_path = a
        .png
        .as_ref()
        .map(|p| p.clone().unwrap_or_else(|| a.out.with_extension("png")));
    let mut files = Outputs::new();
    files.inputs(scene.inputs.iter().map(PathBuf::as_path))?;
    files.inputs(a.load_vpls.iter().chain(&a.load_prep).map(PathBuf::as_path))?;
    files.declare(&a.out, Kind::Exr)?;
    for (p, kind) in [
        (png_path.as_ref(), Kind::Png),
        (a.cut_image.as_ref(), Kind::Png),
        (a.bound_image.as_ref(), Kind::Exr),
        (a.save_vpls.as_ref(), Kind::Vpl),
        (stats_file(&a.stats), Kind::Json),
    ] {
        if let Some(p) = p {
            files.declare(p, kind)?;
        }
    }
    let pb = progress_bar((scene.camera.width * scene.camera.height) as u64, a.quiet);
    pb.set_message(format!("{} on {}", method, backend));
    let out = render::render(&scene, &cfg, &pb)?;
    pb.finish_and_clear();

    let l = &out.lights;
    let rays = out.solver.shadow_rays;
    let meta = vec![
        ("manylight.method".to_string(), method.to_string()),
        ("manylight.backend".to_string(), out.backend.to_string()),
        ("manylight.scene".to_string(), a.scene.display().to_string()),
        ("manylight.seed".to_string(), scene.vpl.seed.to_string()),
        ("manylight.spp".to_string(), spp.to_string()),
        ("manylight.vpls".to_string(), l.len().to_string()),
        ("manylight.vpls.omni".to_string(), l.omni.len().to_string()),
        (
            "manylight.vpls.oriented".to_string(),
            l.oriented.len().to_string(),
        ),
        (
            "manylight.vpls.directional".to_string(),
            l.directional.len().to_string(),
        ),
        (
            "manylight.max_bounces".to_string(),
            scene.vpl.max_bounces.to_string(),
        ),
        (
            "manylight.clamp".to_string(),
            scene.vpl.clamp.map_or("none".into(), |c| c.to_string()),
        ),
        (
            "manylight.time_s".to_string(),
            format!("{:.6}", out.time.total),
        ),
        ("manylight.shadow_rays".to_string(), rays.to_string()),
    ];
    // What decides the pixel values, so that `merge` can refuse parts of other renders.
    let mut meta = meta;
    use manylight::tile::keys;
    let config = manylight::tile::Fnv::default()
        .str(method.name)
        .str(&cfg.settings.to_json().to_string())
        .str(&format!("{:?}", cfg.spot_mode()))
        .str(&spp.to_string())
        .str(out.backend)
        .hex();
    meta.push((
        keys::SCENE_HASH.into(),
        format!("{:016x}", manylight::prep::scene_hash(&scene)),
    ));
    meta.push((
        keys::VPL_HASH.into(),
        format!("{:016x}", manylight::prep::vpl_hash(l)),
    ));
    meta.push((keys::CONFIG.into(), config));
    if let (Some((k, n)), Some(r)) = (tile, region) {
        meta.extend(manylight::tile::part_metadata(
            r,
            k,
            n,
            (scene.camera.width, scene.camera.height),
        ));
    }
    film::stage_exr(&mut files, &a.out, &out.film, &meta)?;
    if let Some(path) = &png_path {
        film::stage_png(&mut files, path, &out.film, a.exposure)?;
    }
    for (name, values) in &out.solver.images {
        let (w, h) = (out.film.width, out.film.height);
        match *name {
            "cut_size" => {
                if let Some(p) = &a.cut_image {
                    let scale = images.iter().find(|(n, _)| n == name).map_or(1.0, |i| i.1);
                    film::stage_scalar_png(&mut files, p, w, h, values, scale)?;
                }
            }
            "error_bound" => {
                if let Some(p) = &a.bound_image {
                    let f = film::Film::from_pixels(
                        w,
                        h,
                        values.iter().map(|&v| glam::Vec3::splat(v)).collect(),
                    )
                    .ok_or_else(|| Error::Usage("internal: bound image size".into()))?;
                    film::stage_exr(&mut files, p, &f, &meta)?;
                }
            }
            _ => {}
        }
    }
    if let Some(p) = &a.save_vpls {
        manylight::light::io::stage(&mut files, p, l)?;
    }
    let mut stats_text = None;
    if a.stats.is_some() {
        let mut stats = json!({
            "method": method.name,
            "settings": cfg.settings.to_json(),
            "spot": cfg.spot_mode(),
            "backend": out.backend,
            "scene": a.scene.display().to_string(),
            "width": out.film.width,
            "height": out.film.height,
            "spp": spp,
            "tile": a.tile,
            "loaded_prep": a.load_prep.is_some(),
            "seed": scene.vpl.seed,
            "max_bounces": scene.vpl.max_bounces,
            "clamp": scene.vpl.clamp,
            "threads": rayon::current_num_threads(),
            "vpls": {
                "total": l.len(),
                "omni": l.omni.len(),
                "oriented": l.oriented.len(),
                "directional": l.directional.len(),
                // Unknown for a loaded set (the file does not record path depths).
                "direct": (a.load_vpls.is_none()).then_some(out.generate.direct),
                "indirect": (a.load_vpls.is_none()).then_some(out.generate.indirect),
                "medium": (a.load_vpls.is_none()).then_some(out.generate.medium),
                "paths": out.generate.paths,
                "loaded": a.load_vpls.is_some(),
                "distribution": scene.vpl.distribution,
                "candidates": out.generate.candidates,
                "accepted": out.generate.accepted,
                "acceptance_rate": out.generate.acceptance_rate(),
            },
            "time_s": out.time,
            "shadow_rays": rays,
            "shadow_rays_per_s": rays as f64 / out.time.render.max(1e-9),
            "light_evals": out.solver.light_evals,
            "mean_rgb": out.film.mean().to_array(),
            "clamping": out.clamping,
            "effects": out.effects,
            "gather_points": {
                "surface": out.gather_points,
                "volume": out.volume_points,
                "per_pixel": (out.gather_points + out.volume_points) as f64 / (out.film.width * out.film.height).max(1) as f64,
                "surface_per_pixel": out.gather_points as f64 / (out.film.width * out.film.height).max(1) as f64,
                "volume_per_pixel": out.volume_points as f64 / (out.film.width * out.film.height).max(1) as f64,
                "time_samples": out.time_samples,
                "time_samples_per_pixel": out.time_samples as f64 / (out.film.width * out.film.height).max(1) as f64,
                "lens_samples": out.lens_samples,
                "lens_samples_per_pixel": out.lens_samples as f64 / (out.film.width * out.film.height).max(1) as f64,
            },
        });
        if let Some(obj) = stats.as_object_mut() {
            for (k, v) in &out.solver.extra {
                obj.insert(k.clone(), v.clone());
            }
        }
        stats_text = Some(serde_json::to_string_pretty(&stats).unwrap_or_default());
    }
    if let (Some(text), Some(p)) = (&stats_text, stats_file(&a.stats)) {
        files.stage(p, |w| {
            std::io::Write::write_all(w, text.as_bytes()).map_err(Into::into)
        })?;
    }
    files.commit()?;
    if let (Some(text), None) = (&stats_text, stats_file(&a.stats)) {
        outln!("{text}");
    }
    if !a.quiet {
        eprintln!(
            "manylight: {} {}x{} spp {} | {} VPLs ({} omni, {} oriented, {} directional) | {:.2} s ({:.2} render) | {} shadow rays, {:.2} Mrays/s | {}",
            method,
            out.film.width,
            out.film.height,
            spp,
            l.len(),
            l.omni.len(),
            l.oriented.len(),
            l.directional.len(),
            out.time.total,
            out.time.render,
            rays,
            rays as f64 / out.time.render.max(1e-9) / 1e6,
            a.out.display()
        );
    }
    Ok(())
}

fn run_prepare(a: &manylight::cli::PrepareArgs) -> Result<()> {
    let backend = backend_kind(a.backend, a.quiet)?;
    let ov = a.scene_overrides.overrides();
    let scene = Scene::load(&a.scene, &ov)?;
    let mut files = Outputs::new();
    files.inputs(scene.inputs.iter().map(PathBuf::as_path))?;
    files.declare(&a.out, Kind::Prep)?;
    // The VPLs, their encoding and its copy in the preparation, and the trees likewise.
    let n = render::vpl_target(&scene);
    let mut e = scene.memory.clone();
    e.add("VPLs", memory::bytes::<OrientedVpl>(n));
    e.add(
        "VPL file",
        memory::bytes::<OrientedVpl>(n).saturating_mul(2),
    );
    if a.light_tree {
        e.add(
            "light trees",
            manylight::light::tree::light_tree_bytes(n).saturating_mul(3),
        );
    }
    memory::check_for(&e, "this preparation", &scene.path)?;
    let t = std::time::Instant::now();
    let vis = render::build_backend(&scene, backend)?;
    let (lights, generate) = render::lights_for(&scene, vis.as_ref(), None)?;
    let trees = a
        .light_tree
        .then(|| manylight::prep::build_trees(&scene, &lights));
    manylight::prep::stage(&mut files, &a.out, &scene, &lights, trees.as_ref())?;
    files.commit()?;
    if !a.quiet {
        eprintln!(
            "manylight: prepared {} VPLs{} in {:.2} s ({:.2} s generating) | scene hash {:016x} | {}",
            lights.len(),
            if trees.is_some() { " and their light trees" } else { "" },
            t.elapsed().as_secs_f64(),
            generate.time_s,
            manylight::prep::scene_hash(&scene),
            a.out.display()
        );
    }
    Ok(())
}

fn run_merge(parts: &[PathBuf], out: &Path, png: Option<&Path>) -> Result<()> {
    let mut files = Outputs::new();
    files.inputs(parts.iter().map(PathBuf::as_path))?;
    files.declare(out, Kind::Exr)?;
    if let Some(p) = png {
        files.declare(p, Kind::Png)?;
    }
    // The merged film (and its PNG) plus one part's pixels at a time.
    let mut e = memory::Estimate::default();
    let mut largest = (0u64, None);
    let mut merged_px = 0u64;
    for p in parts {
        let (w, h) = film::exr_dimensions(p)?;
        let px = (w as u64).saturating_mul(h as u64);
        merged_px = merged_px.saturating_add(px);
        if px >= largest.0 {
            largest = (px, Some(p));
        }
    }
    e.add("merged image", merged_px.saturating_mul(12 + 3));
    if let (px, Some(p)) = largest {
        e.add(format!("part {}", file_name(p)), px.saturating_mul(12));
    }
    if let Some(first) = parts.first() {
        memory::check_for(&e, "this merge", first)?;
    }
    let (merged, meta) = manylight::tile::merge(parts)?;
    film::stage_exr(&mut files, out, &merged, &meta)?;
    if let Some(p) = png {
        film::stage_png(&mut files, p, &merged, 0.0)?;
    }
    files.commit()?;
    eprintln!(
        "manylight: merged {} parts into a {}x{} image | {}",
        parts.len(),
        merged.width,
        merged.height,
        out.display()
    );
    Ok(())
}

/// `diff --exact`: bit identity of the pixel data.
fn run_exact(image: &Path, reference: &Path) -> Result<()> {
    check_images(image, reference, 0)?;
    let (a, b) = (film::read_exr(image)?, film::read_exr(reference)?);
    if (a.width, a.height) != (b.width, b.height) {
        return Err(Error::input(
            image,
            None,
            format!(
                "is {}x{}, {} is {}x{}",
                a.width,
                a.height,
                reference.display(),
                b.width,
                b.height
            ),
        ));
    }
    let bits = |v: glam::Vec3| v.to_array().map(f32::to_bits);
    let differ: Vec<usize> = (0..a.pixels.len())
        .filter(|&i| bits(a.pixels[i]) != bits(b.pixels[i]))
        .collect();
    if let Some(&i) = differ.first() {
        return Err(Error::Differ(format!(
            "{}: pixel data differ from {} in {} of {} pixels (first at x {} y {})",
            image.display(),
            reference.display(),
            differ.len(),
            a.pixels.len(),
            i % a.width,
            i / a.width
        )));
    }
    outln!(
        "identical: {} pixels, bit for bit ({} and {})",
        a.pixels.len(),
        image.display(),
        reference.display()
    );
    Ok(())
}

/// `lightcuts=0.01,0.02` → (method, values).
fn parse_values(text: &str) -> Result<(&'static Method, Vec<f64>)> {
    let bad = |why: String| Error::Usage(format!("--values {text}: {why}"));
    let (name, list) = text
        .split_once('=')
        .ok_or_else(|| bad("expected METHOD=V,V,...".into()))?;
    let method = manylight::solver::method(name.trim()).ok_or_else(|| {
        bad(format!(
            "unknown method `{name}` (known: {})",
            manylight::solver::TABLE.names().join(", ")
        ))
    })?;
    let values = list
        .split(',')
        .map(|v| {
            v.trim()
                .parse::<f64>()
                .map_err(|_| bad(format!("`{v}` is not a number")))
        })
        .collect::<Result<Vec<_>>>()?;
    Ok((method, values))
}

fn run_sweep(a: &SweepArgs) -> Result<()> {
    if a.methods.is_empty() {
        return Err(Error::Usage("--methods is empty".into()));
    }
    if a.repeat == 0 {
        return Err(Error::Usage("--repeat must be at least 1".into()));
    }
    a.method_flags.check(&a.methods).map_err(Error::Usage)?;
    let settings = a
        .methods
        .iter()
        .map(|&m| a.method_flags.own_settings(m))
        .collect::<std::result::Result<Vec<_>, String>>()
        .map_err(Error::Usage)?;
    let values = a
        .values
        .iter()
        .map(|v| parse_values(v))
        .collect::<Result<Vec<_>>>()?;
    for (m, _) in &values {
        if !a.methods.contains(m) {
            return Err(Error::Usage(format!(
                "--values names {m}, which is not in --methods"
            )));
        }
    }
    let runs = manylight::sweep::plan(&a.methods, &values).map_err(Error::Usage)?;
    let backend = backend_kind(a.backend, a.quiet)?;
    let mut ov = a.scene_overrides.overrides();
    ov.spp = a.spp;
    let scene = Scene::load(&a.scene, &ov)?;
    let spp = scene.spp;
    let (w, h) = (scene.camera.width, scene.camera.height);
    let mut files = Outputs::new();
    files.inputs(scene.inputs.iter().map(PathBuf::as_path))?;
    files.inputs(a.reference.iter().chain(&a.load_vpls).map(PathBuf::as_path))?;
    let (csv, png) = (a.out.join("results.csv"), a.out.join("error_vs_time.png"));
    files.declare(&csv, Kind::Csv)?;
    files.declare(&png, Kind::Png)?;
    let reference_out = a.out.join("reference.exr");
    if a.reference.is_none() {
        files.declare(&reference_out, Kind::Exr)?;
    }
    if a.images {
        for r in &runs {
            files.declare(
                &manylight::sweep::image_path(&a.out, r.method, r.value),
                Kind::Exr,
            )?;
        }
    }
    // The costliest method's render, plus the reference and one run's image held beside it.
    let mut e = settings
        .iter()
        .map(|s| {
            render::memory_estimate(
                &scene,
                &RenderConfig {
                    settings: s.clone(),
                    spot: None,
                    backend: BackendKind::Bvh,
                    spp,
                    load_vpls: a.load_vpls.clone(),
                    load_prep: None,
                    region: None,
                },
            )
        })
        .max_by_key(memory::Estimate::total)
        .unwrap_or_default();
    e.add(
        "reference and run images",
        (w as u64 * h as u64).saturating_mul(2 * 12),
    );
    memory::check_for(&e, "this sweep", &a.scene)?;
    let reference = match &a.reference {
        None => None,
        Some(p) => {
            let f = film::read_exr(p)?;
            let bad = f.count_nonfinite();
            if bad > 0 {
                return Err(Error::input(
                    p,
                    None,
                    format!("{bad} pixels are NaN or infinite; cannot be a reference"),
                ));
            }
            if (f.width, f.height) != (w, h) {
                return Err(Error::input(
                    p,
                    None,
                    format!(
                        "reference is {}×{} but the sweep renders {w}×{h} (set --width/--height)",
                        f.width, f.height
                    ),
                ));
            }
            Some(f)
        }
    };
    let vis = render::build_backend(&scene, backend)?;
    let (lights, _) = render::lights_for(&scene, vis.as_ref(), a.load_vpls.as_deref())?;
    let gather = manylight::gather::trace(&scene, vis.as_ref(), spp, scene.vpl.seed);
    let inputs = manylight::sweep::Inputs {
        scene: &scene,
        gather: &gather,
        lights: &lights,
        vis: vis.as_ref(),
        settings: &settings,
    };
    let len = manylight::sweep::progress_len(w * h, &runs, reference.is_some(), a.repeat);
    let pb = progress_bar(len, a.quiet);
    let meta = |what: String| {
        vec![
            ("manylight.sweep".to_string(), what),
            ("manylight.scene".to_string(), a.scene.display().to_string()),
            ("manylight.seed".to_string(), scene.vpl.seed.to_string()),
            ("manylight.vpls".to_string(), lights.len().to_string()),
            ("manylight.backend".to_string(), vis.name().to_string()),
        ]
    };
    let out = manylight::sweep::execute(
        &inputs,
        &runs,
        reference,
        a.repeat,
        a.metric,
        &pb,
        |r, f| {
            if a.images {
                film::stage_exr(
                    &mut files,
                    &manylight::sweep::image_path(&a.out, r.method, r.value),
                    f,
                    &meta(format!("{} {}", r.method, r.value_text())),
                )?;
            }
            Ok(())
        },
    )?;
    pb.finish_and_clear();
    if out.rendered_reference {
        film::stage_exr(
            &mut files,
            &reference_out,
            &out.reference,
            &meta("reference: brute force, all VPLs".into()),
        )?;
    }
    manylight::sweep::stage_csv(&mut files, &csv, &out.results)?;
    let series: Vec<manylight::plot::Series> = a
        .methods
        .iter()
        .map(|&m| manylight::plot::Series {
            label: match &m.knob {
                Some(k) => format!("{m} (over {})", k.name),
                None => m.to_string(),
            },
            points: out
                .results
                .iter()
                .filter(|r| r.method == m)
                .map(|r| (r.time_s, a.metric.of(&r.metrics), r.pareto, r.value_text()))
                .collect(),
        })
        .collect();
    let title = format!(
        "{}: {w}x{h}, {} spp, {} VPLs, {}, {} threads",
        a.scene
            .parent()
            .and_then(|p| p.file_name())
            .unwrap_or(a.scene.as_os_str())
            .to_string_lossy(),
        spp,
        lights.len(),
        vis.name(),
        rayon::current_num_threads()
    );
    let labelled =
        manylight::plot::error_vs_time_png(&mut files, &png, &title, a.metric.label(), &series)?;
    files.commit()?;
    if !a.quiet {
        if !labelled {
            eprintln!(
                "manylight: note: no font found (set MANYLIGHT_FONT or install fonts-dejavu-core); the plot has no text"
            );
        }
        outln!(
            "{:<10} {:<13} {:>9} {:>10} {:>13} {:>10} {:>10} {:>8} {:>6}",
            "method",
            "parameter",
            "value",
            "time s",
            "shadow rays",
            "mean err",
            "p99 err",
            "SSIM",
            "pareto"
        );
        for r in &out.results {
            outln!(
                "{:<10} {:<13} {:>9} {:>10.3} {:>13} {:>9.3}% {:>9.3}% {:>8.5} {:>6}",
                r.method.name,
                r.parameter_name,
                r.value_text(),
                r.time_s,
                r.shadow_rays,
                100.0 * r.metrics.mean_rel_error,
                100.0 * r.metrics.p99_rel_error,
                r.metrics.ssim,
                if r.pareto { "*" } else { "" }
            );
        }
        eprintln!("manylight: wrote {} and {}", csv.display(), png.display());
    }
    Ok(())
}

/// The `--stats` file, or `None` for none or `-` (standard output).
fn stats_file(stats: &Option<PathBuf>) -> Option<&PathBuf> {
    stats.as_ref().filter(|p| p.as_os_str() != "-")
}

fn run_info(path: &Path) -> Result<()> {
    let scene = Scene::load(path, &Overrides::default())?;
    let b = scene.bounds;
    outln!("scene: {}", path.display());
    outln!("triangles: {}", scene.indices.len());
    outln!("vertices: {}", scene.positions.len());
    outln!("materials: {}", scene.materials.len());
    outln!("textures: {}", scene.textures.len());
    outln!(
        "area emitters: {} triangles, power {:?} W",
        scene.emitters.len(),
        scene.area_power().to_array()
    );
    outln!("point lights: {}", scene.point_lights.len());
    outln!("spot lights: {}", scene.spot_lights.len());
    outln!("directional lights: {}", scene.directional.len());
    match &scene.environment {
        Some(e) => outln!(
            "environment: {}x{} map, ∫L dω = {:?} W/m², {} directional VPLs",
            e.width,
            e.height,
            e.integral().to_array(),
            e.vpl_count
        ),
        None => outln!("environment: none"),
    }
    outln!(
        "bounds: min {:?} max {:?} (diagonal {:.4})",
        b.min.to_array(),
        b.max.to_array(),
        scene.diagonal()
    );
    let c = &scene.camera;
    outln!(
        "camera: {}x{} fov_y {} at {:?} looking at {:?}",
        c.width,
        c.height,
        c.fov_y,
        c.position.to_array(),
        c.target.to_array()
    );
    if let Some(m) = &scene.motion {
        let ts = m.time_steps();
        let moving = (0..scene.positions.len() as u32)
            .filter(|&i| !ts.is_static(i))
            .count();
        outln!(
            "motion: shutter {:?} s, {} time steps, {moving} moving vertices",
            m.shutter,
            m.steps
        );
    }
    let v = scene.vpl;
    outln!(
        "vpl: count {} max_bounces {} clamp {:?} seed {}",
        v.count,
        v.max_bounces,
        v.clamp,
        v.seed
    );
    Ok(())
}

/// The last component of `p`, for naming a part of an estimate.
fn file_name(p: &Path) -> String {
    p.file_name()
        .unwrap_or(p.as_os_str())
        .to_string_lossy()
        .into_owned()
}

/// Checks, from their headers, that the two images of a comparison fit in memory with
/// `per_pixel` bytes of working buffers over the first.
fn check_images(a: &Path, b: &Path, per_pixel: u64) -> Result<()> {
    let mut e = memory::Estimate::default();
    for (i, p) in [a, b].into_iter().enumerate() {
        let (w, h) = film::exr_dimensions(p)?;
        let px = (w as u64).saturating_mul(h as u64);
        e.add(format!("image {}", file_name(p)), px.saturating_mul(12));
        if i == 0 {
            e.add("error metrics", px.saturating_mul(per_pixel));
        }
    }
    memory::check_for(&e, "this comparison", a)
}

fn run_diff(
    a: &Path,
    b: &Path,
    as_json: bool,
    error_image: Option<&Path>,
    scale: f32,
) -> Result<()> {
    let mut files = Outputs::new();
    files.inputs([a, b])?;
    if let Some(p) = error_image {
        files.declare(p, Kind::Png)?;
    }
    if !(scale.is_finite() && scale > 0.0) {
        return Err(Error::Usage(format!(
            "--error-scale must be finite and > 0, got {scale}"
        )));
    }
    // Relative errors, their sorted copy for percentiles and the SSIM luminance planes.
    check_images(a, b, 32)?;
    let fa = film::read_exr(a)?;
    let fb = film::read_exr(b)?;
    for (path, f) in [(a, &fa), (b, &fb)] {
        let bad = f.count_nonfinite();
        if bad > 0 {
            return Err(Error::input(
                path,
                None,
                format!("{bad} pixels are NaN or infinite; refusing to compare"),
            ));
        }
    }
    let m = metrics::diff(&fa, &fb)
        .map_err(|e| Error::Usage(format!("{} vs {}: {e}", a.display(), b.display())))?;
    if let Some(p) = error_image {
        metrics::stage_error_png(&mut files, p, &fa, &fb, scale)?;
        files.commit()?;
    }
    if as_json {
        outln!("{}", serde_json::to_string_pretty(&m).unwrap_or_default());
    } else {
        out!("{}", m.to_text());
    }
    Ok(())
}
