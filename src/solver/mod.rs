//! Many-light solvers: each turns gather points and a [`LightSet`] into an image.
//!
//! The [`Solver`] trait is dispatched once per render, never per light; inside, solvers
//! evaluate lights with the static helpers of [`shading`] and submit shadow rays in
//! batches through [`Visibility::occluded_batch`].

pub mod brute;
pub mod cut;
pub mod importance_cache;
pub mod lightcuts;
pub mod lightslice;
pub mod matrix;
pub mod mdlc;
pub mod mrcs;

use crate::film::Film;
use crate::gather::GatherBuffer;
use crate::light::LightSet;
use crate::scene::Scene;
use crate::visibility::Visibility;
use indicatif::ProgressBar;
use std::fmt;

/// Everything a solver reads during one render.
pub struct Frame<'a> {
    pub scene: &'a Scene,
    pub gather: &'a GatherBuffer,
    pub lights: &'a LightSet,
    pub vis: &'a dyn Visibility,
    pub seed: u64,
    /// The pixels whose values are wanted (`render --tile`); `None` = the whole image.
    /// The gather buffer stays whole, so global choices (matrix rows, slices, clusters)
    /// are those of the full render. A solver may skip work whose pixels lie wholly
    /// outside the region and leave them black; the caller crops to the region
    /// ([`crate::tile`]), so ignoring it is correct, only slower.
    pub region: Option<crate::tile::Region>,
    /// Light trees of `lights` built beforehand (`manylight prepare --light-tree`), with the
    /// scene diagonal and seed a solver would use; `None` = build them when needed.
    pub light_trees: Option<&'a crate::light::tree::LightTrees>,
    /// Advanced by the number of pixels finished; hidden when nobody watches.
    pub progress: &'a ProgressBar,
}

/// Counters a render reports (merged from per-worker counters at the end).
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct SolverStats {
    pub shadow_rays: u64,
    /// Light evaluations (with or without a shadow ray).
    pub light_evals: u64,
    /// Method-specific figures for the stats JSON.
    pub extra: serde_json::Map<String, serde_json::Value>,
    /// Per-pixel scalar images (name, row-major values), e.g. Lightcuts' cut size.
    #[serde(skip)]
    pub images: Vec<(&'static str, Vec<f32>)>,
}

impl SolverStats {
    pub fn merge(&mut self, o: &SolverStats) {
        self.shadow_rays += o.shadow_rays;
        self.light_evals += o.light_evals;
    }
}

/// A many-light method.
pub trait Solver: Send + Sync {
    fn name(&self) -> &'static str;
    /// Renders the frame into `film` (which has the gather buffer's size and starts black).
    fn render(&self, frame: &Frame<'_>, film: &mut Film) -> SolverStats;
}

/// The methods the command line knows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum SolverKind {
    /// Exact sum over all lights, one shadow ray per light and gather point.
    Brute,
    /// Lightcuts (Walter et al. 2005): light tree, bounded cluster error, 2% cut.
    Lightcuts,
    /// Matrix Row-Column Sampling (Hašan et al. 2007): 300 rows, 900 clustered columns.
    Mrcs,
    /// LightSlice (Ou & Pellacini 2011): slices by position and normal, per-slice clusters.
    Lightslice,
    /// Importance Caching (Georgiev et al. 2012): cached visibility-aware VPL
    /// distributions at records, mixed by MIS at every gather point.
    ImportanceCaching,
    /// Multidimensional Lightcuts (Walter et al. 2006): per-pixel gather tree × light
    /// trees, pairs refined to the 2% threshold of the pixel estimate.
    Mdlc,
}

impl SolverKind {
    /// Bytes of the method's own structures over `lights` VPLs and `points` gather points
    /// (checked by [`crate::memory::check`] before a render starts).
    pub fn memory_estimate(
        self,
        lights: u64,
        points: u64,
        settings: &SolverSettings,
    ) -> Vec<(&'static str, u64)> {
        // The reduced matrices hold one f32 per (row, light).
        let matrix = |rows: usize| lights.saturating_mul(rows as u64).saturating_mul(4);
        match self {
            SolverKind::Brute => Vec::new(),
            SolverKind::Lightcuts => {
                vec![("light tree", crate::light::tree::light_tree_bytes(lights))]
            }
            SolverKind::Mrcs => vec![("reduced matrix", matrix(settings.mrcs.rows))],
            SolverKind::Lightslice => vec![("slice rows", matrix(settings.lightslice.slices))],
            // At most three sparse distributions of 8 bytes per light per record.
            SolverKind::ImportanceCaching => {
                let ic = &settings.importance_caching;
                // Never more records than gather points.
                let records = if ic.sample_by_power {
                    0
                } else {
                    (ic.records as u64).min(points)
                };
                vec![(
                    "importance records",
                    records.saturating_mul(lights.saturating_mul(24).saturating_add(32)),
                )]
            }
            SolverKind::Mdlc => vec![
                ("light tree", crate::light::tree::light_tree_bytes(lights)),
                (
                    "gather trees and cuts",
                    mdlc::scratch_bytes(points, &settings.mdlc),
                ),
            ],
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            SolverKind::Brute => "brute",
            SolverKind::Lightcuts => "lightcuts",
            SolverKind::Mrcs => "mrcs",
            SolverKind::Lightslice => "lightslice",
            SolverKind::ImportanceCaching => "importance-caching",
            SolverKind::Mdlc => "mdlc",
        }
    }
}

impl fmt::Display for SolverKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Builds the solver for `kind`.
pub fn make(kind: SolverKind, settings: &SolverSettings) -> Box<dyn Solver> {
    match kind {
        SolverKind::Brute => Box::new(brute::BruteForce::default()),
        SolverKind::Lightcuts => Box::new(lightcuts::Lightcuts {
            settings: settings.lightcuts,
        }),
        SolverKind::Mrcs => Box::new(mrcs::Mrcs {
            settings: settings.mrcs,
        }),
        SolverKind::Lightslice => Box::new(lightslice::LightSlice {
            settings: settings.lightslice,
        }),
        SolverKind::ImportanceCaching => Box::new(importance_cache::ImportanceCaching {
            settings: settings.importance_caching,
        }),
        SolverKind::Mdlc => Box::new(mdlc::Mdlc {
            settings: settings.mdlc,
        }),
    }
}

/// Per-method settings gathered from the command line.
#[derive(Clone, Copy, Debug, Default)]
pub struct SolverSettings {
    pub lightcuts: lightcuts::LightcutsSettings,
    pub mrcs: mrcs::MrcsSettings,
    pub lightslice: lightslice::LightSliceSettings,
    pub importance_caching: importance_cache::IcSettings,
    pub mdlc: mdlc::MdlcSettings,
    /// How the spot lights' direct light is summed, a stage of its own whatever the
    /// method; `None` = [`default_spot_mode`].
    pub spot: Option<crate::solver::cut::spot::SpotMode>,
}

/// The spot stage when `--spot-error` is not given: exact for brute force (the
/// reference), else [`spot_cut`] at the Lightcuts paper's 2% threshold.
pub fn default_spot_mode(method: SolverKind) -> crate::solver::cut::spot::SpotMode {
    match method {
        SolverKind::Brute => crate::solver::cut::spot::SpotMode::Exact,
        _ => spot_cut(lightcuts::LightcutsSettings::default().error),
    }
}

/// A lightcut over the spot lights at relative `error`, capped at Lightcuts' default cut
/// size (the paper's 1000 nodes).
pub fn spot_cut(error: f32) -> crate::solver::cut::spot::SpotMode {
    crate::solver::cut::spot::SpotMode::Cut {
        error,
        max_cut: lightcuts::LightcutsSettings::default().max_cut,
    }
}

impl Frame<'_> {
    /// Whether the rectangle `[x0, x1) × [y0, y1)` has pixels the caller wants.
    pub fn wants(&self, x0: usize, y0: usize, x1: usize, y1: usize) -> bool {
        self.region.is_none_or(|r| r.meets(x0, y0, x1, y1))
    }

    /// Per gather point, whether its pixel is wanted; `None` = all are.
    pub fn wanted_points(&self) -> Option<Vec<bool>> {
        let r = self.region?;
        let g = self.gather;
        let mut out = vec![false; g.points.len()];
        for p in 0..g.pixels() {
            if r.contains_index(p, g.width) {
                let (a, b) = (g.pixel_start[p] as usize, g.pixel_start[p + 1] as usize);
                out[a..b].fill(true);
            }
        }
        Some(out)
    }
}

/// Square tiles of the image in scan order; a tile is the unit of parallel work.
pub fn tiles(width: usize, height: usize, size: usize) -> Vec<(usize, usize, usize, usize)> {
    let mut out = Vec::new();
    for y0 in (0..height).step_by(size) {
        for x0 in (0..width).step_by(size) {
            out.push((x0, y0, (x0 + size).min(width), (y0 + size).min(height)));
        }
    }
    out
}
