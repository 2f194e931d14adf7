//! `manylight merge PARTS… --out OUT.exr`: the partial EXRs of `render --part` assembled
//! into the whole image ([`crate::batch::part::merge`], which refuses parts that do not
//! belong together), after a memory check of the merged image; the EXR (and `--png`) are
//! written as one commit.

use super::file_name;
use crate::film;
use crate::output::{Kind, Outputs};
use crate::util::error::Result;
use crate::util::memory;
use std::path::{Path, PathBuf};

pub fn run(parts: &[PathBuf], out: &Path, png: Option<&Path>) -> Result<()> {
    let mut files = Outputs::new();
    files.inputs(parts.iter().map(PathBuf::as_path))?;
    files.declare_as(out, Kind::Exr, "--out")?;
    if let Some(p) = png {
        files.declare_as(p, Kind::Png, "--png")?;
    }
    // The merged film and channels (and its PNG) plus one part's at a time.
    let mut e = memory::Estimate::default();
    let mut largest = (0u64, None);
    let mut merged = 0u64;
    for p in parts {
        let info = film::read_exr_info(p)?;
        let (w, h) = info.data_size;
        let px = (w as u64).saturating_mul(h as u64);
        let bytes = px.saturating_mul(4 * info.channels.len().max(3) as u64);
        merged = merged
            .saturating_add(bytes)
            .saturating_add(px.saturating_mul(3));
        if bytes >= largest.0 {
            largest = (bytes, Some(p));
        }
    }
    e.add("merged image", merged);
    if let (bytes, Some(p)) = largest {
        e.add(format!("part {}", file_name(p)), bytes);
    }
    if let Some(first) = parts.first() {
        memory::check_for(&e, "this merge", first)?;
    }
    let merged = crate::batch::part::merge(parts)?;
    let image = film::ExrImage {
        film: &merged.film,
        window: None,
        channels: &merged.channels,
    };
    film::stage_exr_image(&mut files, out, &image, &merged.metadata)?;
    let merged = merged.film;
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
