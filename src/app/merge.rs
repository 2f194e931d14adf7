//! `manylight merge`.

use super::file_name;
use crate::error::Result;
use crate::film;
use crate::memory;
use crate::output::{Kind, Outputs};
use std::path::{Path, PathBuf};

pub fn run(parts: &[PathBuf], out: &Path, png: Option<&Path>) -> Result<()> {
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
    let (merged, meta) = crate::part::merge(parts)?;
    film::stage_exr(&mut files, out, &merged, &meta)?;
    if let Some(p) = png {
        film::stage_png(&mut files, p, &merged, 0.0)?;
    }
    files.commit()?;
    log::info!(
        "merged {} parts into a {}x{} image | {}",
        parts.len(),
        merged.width,
        merged.height,
        out.display()
    );
    Ok(())
}
