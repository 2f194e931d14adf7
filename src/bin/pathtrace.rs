//! `pathtrace SCENE --spp N --out OUT.exr`: the independent path-traced reference
//! ([`manylight::reference`]) for scenes that have no external one.

use clap::Parser;
use manylight::scene::{Overrides, Scene};
use manylight::solver::inputs::build_backend;
use manylight::visibility::BackendKind;
use std::path::PathBuf;
use std::process::ExitCode;

/// Path-traced reference (next-event estimation, diffuse bounces after the first vertex).
#[derive(Parser)]
struct Args {
    /// Scene file (TOML).
    scene: PathBuf,
    /// Samples per pixel.
    #[arg(long, default_value_t = 64)]
    spp: usize,
    /// Output image (linear OpenEXR).
    #[arg(short, long)]
    out: PathBuf,
    /// Also write a tone-mapped sRGB PNG (default path: OUT with extension .png).
    #[arg(long, value_name = "FILE.png", num_args = 0..=1)]
    png: Option<Option<PathBuf>>,
    #[arg(long)]
    width: Option<usize>,
    #[arg(long)]
    height: Option<usize>,
    /// Indirect bounces (overrides `[vpl] max_bounces`).
    #[arg(long)]
    bounces: Option<u32>,
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Warnings and errors only.
    #[arg(short, long, conflicts_with = "verbose")]
    quiet: bool,
    /// More messages (-vv: everything); `RUST_LOG` overrides this and `-q`.
    #[arg(short, long, action = clap::ArgAction::Count)]
    verbose: u8,
}

fn main() -> ExitCode {
    if let Err(e) = manylight::output::install_signal_cleanup("pathtrace") {
        eprintln!("pathtrace: warning: cannot watch for signals: {e}");
    }
    let a = match Args::try_parse() {
        Ok(a) => a,
        Err(e)
            if matches!(
                e.kind(),
                clap::error::ErrorKind::DisplayHelp | clap::error::ErrorKind::DisplayVersion
            ) =>
        {
            let _ = e.print();
            return ExitCode::SUCCESS;
        }
        // One line, as every other error, pointing at the help.
        Err(e) => {
            let text = e.to_string();
            let first = text.lines().next().unwrap_or_default();
            eprintln!(
                "pathtrace: error: {} (see 'pathtrace --help')",
                manylight::util::logging::one_line(first.strip_prefix("error: ").unwrap_or(first))
            );
            return ExitCode::from(2);
        }
    };
    manylight::util::logging::init(a.quiet, a.verbose);
    let ov = Overrides {
        width: a.width,
        height: a.height,
        bounces: a.bounces,
        ..Default::default()
    };
    let run = || -> manylight::util::error::Result<()> {
        if a.spp == 0 {
            return Err(manylight::util::error::Error::Usage(
                "--spp must be at least 1".into(),
            ));
        }
        let scene = Scene::load(&a.scene, &ov)?;
        let pixels = scene.camera.width as u64 * scene.camera.height as u64;
        let mut e = scene.memory().clone();
        e.add("images", manylight::util::memory::images_bytes(pixels));
        manylight::util::memory::check_for(&e, "this path trace", &a.scene)?;
        if scene.medium.is_some() {
            return Err(manylight::util::error::Error::input(
                &a.scene,
                None,
                "pathtrace does not simulate participating media ([[medium]])",
            ));
        }
        let mut files = manylight::output::Outputs::new();
        files.inputs(scene.inputs().iter().map(PathBuf::as_path))?;
        files.declare(&a.out, manylight::output::Kind::Exr)?;
        let png = a.png.as_ref().map(|p| {
            p.clone().unwrap_or_else(|| {
                if manylight::output::is_discard(&a.out) {
                    a.out.clone()
                } else {
                    a.out.with_extension("png")
                }
            })
        });
        if let Some(p) = &png {
            files.declare(p, manylight::output::Kind::Png)?;
        }
        let kind = if cfg!(embree) {
            BackendKind::Embree
        } else {
            BackendKind::Bvh
        };
        let vis =
            build_backend(&scene, kind).or_else(|_| build_backend(&scene, BackendKind::Bvh))?;
        let pb = indicatif::ProgressBar::new(scene.camera.height as u64);
        let t = std::time::Instant::now();
        let film =
            manylight::reference::path_trace(&scene, vis.as_ref(), a.spp, a.seed, &|n| pb.inc(n));
        pb.finish_and_clear();
        let meta = vec![
            ("manylight.method".to_string(), "pathtrace".to_string()),
            ("manylight.spp".to_string(), a.spp.to_string()),
            (
                "manylight.scene".to_string(),
                manylight::util::provenance::escape_path(&a.scene),
            ),
        ];
        manylight::film::stage_exr(&mut files, &a.out, &film, &meta)?;
        if let Some(p) = &png {
            manylight::film::stage_png(&mut files, p, &film, 0.0)?;
        }
        files.commit()?;
        if !a.quiet {
            eprintln!(
                "pathtrace: {} spp, {:.1} s, {}",
                a.spp,
                t.elapsed().as_secs_f64(),
                a.out.display()
            );
        }
        Ok(())
    };
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!(
                "pathtrace: error: {}",
                manylight::util::logging::one_line(&e.to_string())
            );
            ExitCode::from(2)
        }
    }
}
