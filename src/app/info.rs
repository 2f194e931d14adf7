//! `manylight info SCENE`: loads a scene as `render` would (the same checks and
//! warnings, `--strict`/`--lenient` for pbrt files) and prints what it holds, one
//! `name: value` line each; it writes no file.

use crate::scene::{Overrides, Scene};
use crate::util::error::Result;
use std::path::Path;

pub fn run(path: &Path, strict: bool, lenient: bool) -> Result<()> {
    let ov = Overrides {
        strict,
        lenient,
        ..Overrides::default()
    };
    let scene = Scene::load(path, &ov)?;
    let b = scene.bounds();
    outln!("scene: {}", path.display());
    outln!("triangles: {}", scene.indices().len());
    outln!("warnings: {}", scene.warnings.len());
    outln!("vertices: {}", scene.positions().len());
    outln!("materials: {}", scene.materials().len());
    outln!("textures: {}", scene.textures().len());
    outln!(
        "area emitters: {} triangles, power {:?} W",
        scene.emitters().len(),
        scene.area_power().to_array()
    );
    outln!("point lights: {}", scene.point_lights().len());
    outln!("spot lights: {}", scene.spot_lights().len());
    outln!("directional lights: {}", scene.directional.len());
    match &scene.environment() {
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
    if let Some(m) = &scene.motion() {
        let ts = m.time_steps();
        let moving = (0..scene.positions().len() as u32)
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
        "vpl: count {} max_bounces {} clamp {} seed {}",
        v.count,
        v.max_bounces,
        v.clamp
            .map_or_else(|| "none".to_string(), |c| c.to_string()),
        v.seed
    );
    Ok(())
}
