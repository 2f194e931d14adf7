//! Auxiliary images (AOVs, "arbitrary output variables") written as extra layers of the
//! render's EXR (`render --aovs LIST`): what the method did per pixel (`cut`, `bound`) and
//! what the camera saw (`albedo`, `normal`, `depth`), e.g. as a denoiser's guides.
//!
//! Layers and channel names follow OpenEXR's conventions: colour layers have `R`, `G`, `B`,
//! vectors `X`, `Y`, `Z`, depth is `Z` and any other scalar `Y` (shown as grey by viewers):
//!
//! - `cut.Y` — the cut size the method reports per pixel, as `--cut-image` draws it:
//!   Lightcuts, the sum over the pixel's gather points of `weight × nodes in the cut` (the
//!   mean cut size per camera sample for one gather point per sample, `weight = 1/spp`);
//!   multidimensional Lightcuts, the (gather cluster, light cluster) pairs of the pixel's cut.
//! - `bound.Y` — the method's upper bound of the pixel's approximation error, as
//!   `--bound-image` writes it (the cut's node bounds summed over R, G, B, weighted alike).
//! - `albedo.R/G/B` — the diffuse reflectance `kd` at the first non-specular surface each
//!   camera sample reaches, times the Fresnel throughput of the specular chain before it
//!   (as the gather point carries it), summed over the pixel's surface gather points and
//!   divided by spp: the spp-average, a sample that sees no surface counting as 0 and the
//!   two branches of a split glass interface adding up.
//! - `normal.X/Y/Z` — the world-space shading normal at the same points, turned towards the
//!   viewer, averaged over the pixel's surface gather points (not renormalised, so edges
//!   are shorter than 1); 0 where no sample reaches a surface.
//! - `depth.Z` — the distance in scene units from the camera (the lens centre) to the first
//!   surface hit by the ray through the pixel centre at shutter open: one ray, not an
//!   average (an average of depths across an edge is a depth of neither side), and the
//!   first hit even when it is a mirror or glass. It is the distance along the ray, not the
//!   planar depth along the view axis (that is `depth · cos θ`, θ the ray's angle to the
//!   view direction). `+∞` where the ray escapes. A medium does not stop it.
//!
//! Volume gather points (in a medium) are not surfaces and are left out of `albedo` and
//! `normal`.

use crate::film::region::Region;
use crate::film::Channel;
use crate::gather::GatherBuffer;
use crate::scene::Scene;
use crate::visibility::{Hit, Visibility};
use glam::Vec3;
use rayon::prelude::*;

/// One auxiliary layer.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Aov {
    Cut,
    Bound,
    Albedo,
    Normal,
    Depth,
}

impl Aov {
    pub const ALL: [Aov; 5] = [Aov::Cut, Aov::Bound, Aov::Albedo, Aov::Normal, Aov::Depth];

    /// The name on the command line and of the EXR layer.
    pub fn name(self) -> &'static str {
        match self {
            Aov::Cut => "cut",
            Aov::Bound => "bound",
            Aov::Albedo => "albedo",
            Aov::Normal => "normal",
            Aov::Depth => "depth",
        }
    }

    /// The layer's channels, full names (`layer.channel`).
    pub fn channels(self) -> &'static [&'static str] {
        match self {
            Aov::Cut => &["cut.Y"],
            Aov::Bound => &["bound.Y"],
            Aov::Albedo => &["albedo.R", "albedo.G", "albedo.B"],
            Aov::Normal => &["normal.X", "normal.Y", "normal.Z"],
            Aov::Depth => &["depth.Z"],
        }
    }

    /// The per-pixel image of [`crate::solver::SolverStats::images`] the layer copies, for
    /// the layers that describe the method's work.
    pub fn solver_image(self) -> Option<&'static str> {
        match self {
            Aov::Cut => Some("cut_size"),
            Aov::Bound => Some("error_bound"),
            _ => None,
        }
    }

    /// Parses a comma-separated list (`albedo,normal`); a name given twice counts once.
    /// The error names the valid layers.
    pub fn parse_list(text: &str) -> Result<Vec<Aov>, String> {
        let mut out = Vec::new();
        for item in text.split(',').map(str::trim) {
            let aov = Aov::ALL
                .into_iter()
                .find(|a| a.name() == item)
                .ok_or_else(|| {
                    let valid: Vec<&str> = Aov::ALL.iter().map(|a| a.name()).collect();
                    let what = if item.is_empty() {
                        "an empty name".to_string()
                    } else {
                        format!("unknown layer `{item}`")
                    };
                    format!("--aovs {text:?}: {what} (valid: {})", valid.join(", "))
                })?;
            if !out.contains(&aov) {
                out.push(aov);
            }
        }
        out.sort();
        Ok(out)
    }
}

/// The channels of `aovs` over `region` (the whole image for `None`), row-major over the
/// region. `images` are the solver's per-pixel images (whole image); a layer whose image
/// the solver did not report is an `Err` naming it (callers check the method first).
pub fn render(
    aovs: &[Aov],
    scene: &Scene,
    vis: &dyn Visibility,
    gather: &GatherBuffer,
    images: &[(&'static str, Vec<f32>)],
    region: Option<Region>,
) -> Result<Vec<Channel>, String> {
    let (w, h) = (gather.width, gather.height);
    let r = region.unwrap_or(Region {
        x0: 0,
        y0: 0,
        x1: w,
        y1: h,
    });
    let pixels = || (r.y0..r.y1).flat_map(move |y| (r.x0..r.x1).map(move |x| y * w + x));
    let mut out = Vec::new();
    let mut push = |aov: Aov, values: Vec<Vec<f32>>| {
        for (name, values) in aov.channels().iter().zip(values) {
            out.push(Channel {
                name: name.to_string(),
                values,
            });
        }
    };
    for &aov in aovs {
        match aov {
            Aov::Cut | Aov::Bound => {
                let name = aov.solver_image().unwrap_or_default();
                let image = images
                    .iter()
                    .find(|(n, v)| *n == name && v.len() == w * h)
                    .map(|(_, v)| v)
                    .ok_or_else(|| format!("the method reports no {name} image"))?;
                push(aov, vec![pixels().map(|p| image[p]).collect()]);
            }
            Aov::Albedo => push(aov, split(pixels().map(|p| albedo(gather, p)))),
            Aov::Normal => push(aov, split(pixels().map(|p| normal(gather, p)))),
            Aov::Depth => push(aov, vec![depth(scene, vis, r)]),
        }
    }
    Ok(out)
}

/// The three components of a sequence of vectors, as three channels.
fn split(values: impl Iterator<Item = Vec3>) -> Vec<Vec<f32>> {
    let mut out = vec![Vec::new(), Vec::new(), Vec::new()];
    for v in values {
        for (c, x) in out.iter_mut().zip(v.to_array()) {
            c.push(x);
        }
    }
    out
}

/// Pixel `p`'s albedo: Σ kd over its surface gather points / spp.
fn albedo(gather: &GatherBuffer, p: usize) -> Vec3 {
    let sum: Vec3 = gather
        .pixel_points(p)
        .iter()
        .filter(|g| !g.is_volume())
        .map(|g| g.bsdf.kd)
        .sum();
    sum / gather.spp.max(1) as f32
}

/// Pixel `p`'s normal: the mean shading normal of its surface gather points.
fn normal(gather: &GatherBuffer, p: usize) -> Vec3 {
    let (sum, n) = gather
        .pixel_points(p)
        .iter()
        .filter(|g| !g.is_volume())
        .fold((Vec3::ZERO, 0u32), |(s, n), g| (s + g.normal, n + 1));
    if n == 0 {
        Vec3::ZERO
    } else {
        sum / n as f32
    }
}

/// The depth of each pixel of `r`: one batch of centre rays per row.
fn depth(scene: &Scene, vis: &dyn Visibility, r: Region) -> Vec<f32> {
    let cam = &scene.camera;
    let rows: Vec<Vec<f32>> = (r.y0..r.y1)
        .into_par_iter()
        .map(|y| {
            let rays: Vec<_> = (r.x0..r.x1)
                .map(|x| cam.ray(x as f32 + 0.5, y as f32 + 0.5))
                .collect();
            let mut hits: Vec<Option<Hit>> = vec![None; rays.len()];
            vis.intersect_batch(&rays, &mut hits);
            rays.iter()
                .zip(&hits)
                .map(|(ray, hit)| hit.map_or(f32::INFINITY, |h| h.t * ray.dir.length()))
                .collect()
        })
        .collect();
    rows.concat()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lists_parse_and_unknown_names_list_the_valid_ones() {
        assert_eq!(
            Aov::parse_list("normal, albedo,normal"),
            Ok(vec![Aov::Albedo, Aov::Normal])
        );
        for bad in ["", "albedo,", "z", "Albedo"] {
            let e = Aov::parse_list(bad).expect_err(bad);
            assert!(
                e.contains("valid: cut, bound, albedo, normal, depth"),
                "{e}"
            );
        }
    }
}
