//! `manylight prepare SCENE --out PREP`: the VPLs of a scene generated once (and with
//! `--light-tree` their light trees) and written as a preparation
//! ([`crate::batch::prep`]) for `render --load-prep`, after the memory check of what it
//! will hold.

use super::backend_kind;
use crate::cli::PrepareArgs;
use crate::light::OrientedVpl;
use crate::output::{Kind, Outputs};
use crate::scene::Scene;
use crate::solver::inputs;
use crate::util::error::Result;
use crate::util::memory;
use std::path::PathBuf;

pub fn run(a: &PrepareArgs) -> Result<()> {
    let backend = backend_kind(a.backend, a.quiet)?;
    let ov = a.scene_overrides.overrides();
    let scene = Scene::load(&a.scene, &ov)?;
    let mut files = Outputs::new();
    files.inputs(scene.inputs().iter().map(PathBuf::as_path))?;
    files.declare(&a.out, Kind::Prep)?;
    // The VPLs, their encoding and its copy in the preparation, and the trees likewise.
    let n = inputs::vpl_target(&scene);
    let mut e = scene.memory().clone();
    e.add("VPLs", memory::bytes::<OrientedVpl>(n));
    e.add(
        "VPL file",
        memory::bytes::<OrientedVpl>(n).saturating_mul(2),
    );
    if a.light_tree {
        e.add(
            "light trees",
            crate::light::tree::light_tree_bytes(n).saturating_mul(3),
        );
    }
    memory::check_for(&e, "this preparation", &scene.path)?;
    let t = std::time::Instant::now();
    let vis = inputs::build_backend(&scene, backend)?;
    let (lights, generate, _) = inputs::lights(&scene, vis.as_ref(), inputs::VplSource::Generate)?;
    let trees = a
        .light_tree
        .then(|| crate::batch::prep::build_trees(&scene, &lights));
    crate::batch::prep::stage(&mut files, &a.out, &scene, &lights, trees.as_ref())?;
    files.commit()?;
    if !a.quiet {
        log::info!(
            "prepared {} VPLs{} in {:.2} s ({:.2} s generating) | scene hash {:016x} | {}",
            lights.len(),
            if trees.is_some() {
                " and their light trees"
            } else {
                ""
            },
            t.elapsed().as_secs_f64(),
            generate.time_s,
            crate::batch::prep::scene_hash(&scene),
            a.out.display()
        );
    }
    Ok(())
}
