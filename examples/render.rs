//! Renders a bundled scene through the library: load, prepare, solve, write.
//!
//! `cargo run --release --example render -- [SCENE] [OUT.exr]` renders the Cornell box (or
//! SCENE) with Lightcuts at 128² and 20,000 VPLs and writes OUT.exr (default
//! `target/example.exr`) with a PNG beside it, then prints what it did.

use manylight::film;
use manylight::scene::{Overrides, Scene};
use manylight::solver::{self, lightcuts, Backend, Prepare};
use manylight::visibility::BackendKind;
use std::path::PathBuf;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args_os().skip(1).map(PathBuf::from);
    let scene_path = args
        .next()
        .unwrap_or_else(|| "scenes/cornell_mcguire/scene.toml".into());
    let out = args.next().unwrap_or_else(|| "target/example.exr".into());

    // 1. Load: the scene file with the command line's kind of overrides.
    let overrides = Overrides {
        width: Some(128),
        height: Some(128),
        vpls: Some(20_000),
        ..Default::default()
    };
    let scene = Scene::load(&scene_path, &overrides)?;

    // 2. Prepare: memory check, visibility backend, VPLs, gather points.
    let settings = (lightcuts::METHOD.defaults)();
    let mut how = Prepare::new(&scene);
    how.methods = vec![settings.clone()];
    let backend = Backend::Build(BackendKind::default_available());
    let inputs = solver::prepare(&scene, backend, how)?;

    // 3. Solve: the method over every pixel, then the spot lights' direct light.
    let hidden = indicatif::ProgressBar::hidden();
    let solved = solver::solve(&inputs, settings.as_ref(), None, &hidden);

    // 4. Write: a linear OpenEXR and a tone-mapped PNG beside it.
    film::write_exr(&out, &solved.film, &[])?;
    film::write_png(&out.with_extension("png"), &solved.film, 0.0)?;

    let mean = solved.film.mean();
    println!(
        "{}: {} VPLs on {}, {} in {:.2} s, {} shadow rays, mean RGB [{:.4}, {:.4}, {:.4}] -> {}",
        scene_path.display(),
        inputs.lights.len(),
        inputs.vis().name(),
        settings.method(),
        solved.time_s,
        solved.stats.shadow_rays,
        mean.x,
        mean.y,
        mean.z,
        out.display()
    );
    Ok(())
}
