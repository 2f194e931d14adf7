//! Many-light solvers: each turns gather points and a [`LightSet`] into an image.
//!
//! The [`Solver`] trait is dispatched once per render, never per light; inside, solvers
//! evaluate lights with the static helpers of [`crate::light::shading`] and submit shadow rays in
//! batches through [`Visibility::occluded_batch`].

pub mod brute;
pub mod cut;
pub mod importance_cache;
pub mod inputs;
pub mod lightcuts;
pub mod lightslice;
pub mod matrix;
pub mod mdlc;
pub mod method;
pub mod mrcs;
mod solve;
pub mod stochastic_lightcuts;

use crate::film::Film;
use crate::gather::GatherBuffer;
use crate::light::LightSet;
use crate::scene::Scene;
use crate::visibility::Visibility;
use indicatif::ProgressBar;
pub use inputs::{prepare, Backend, Inputs, Prepare, VplSource};
pub use method::{
    Apply, Contender, Flags, Grows, Knob, Method, MethodArgs, MethodParser, Settings, SettingsData,
    Table,
};
pub use solve::{run, solve, Solved};

/// Everything a solver reads during one render.
pub struct Frame<'a> {
    pub scene: &'a Scene,
    pub gather: &'a GatherBuffer,
    pub lights: &'a LightSet,
    pub vis: &'a dyn Visibility,
    /// The render's seed: camera samples and the solvers' sampling ([`Prepare::seed`]).
    pub seed: u64,
    /// How the spot lights' direct light is summed (after the solver, by [`run`]).
    pub spot: cut::spot::SpotMode,
    /// The pixels whose values are wanted (`render --part`); `None` = the whole image.
    /// The gather buffer stays whole, so global choices (matrix rows, slices, clusters)
    /// are those of the full render. A solver may skip work whose pixels lie wholly
    /// outside the region and leave them black; the caller crops to the region
    /// ([`crate::batch::part`]), so ignoring it is correct, only slower.
    pub region: Option<crate::film::region::Region>,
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

/// Every method, in the order `--help` lists them. Adding a method is a folder and a line
/// here.
pub static METHODS: &[&Method] = &[
    &brute::METHOD,
    &lightcuts::METHOD,
    &mrcs::METHOD,
    &lightslice::METHOD,
    &importance_cache::METHOD,
    &mdlc::METHOD,
    &stochastic_lightcuts::METHOD,
];

/// [`METHODS`] as a [`Table`].
pub const TABLE: Table = Table(METHODS);

/// The method called `name`.
pub fn method(name: &str) -> Option<&'static Method> {
    TABLE.get(name)
}

/// A lightcut over the spot lights at relative `error`, capped at the paper's cut size
/// (1000 nodes).
pub fn spot_cut(error: f32) -> cut::spot::SpotMode {
    cut::spot::SpotMode::Cut {
        error,
        max_cut: lightcuts::PAPER_MAX_CUT,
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

/// Square blocks of the image in scan order; a block is the unit of parallel work.
pub fn blocks(width: usize, height: usize, size: usize) -> Vec<(usize, usize, usize, usize)> {
    let mut out = Vec::new();
    for y0 in (0..height).step_by(size) {
        for x0 in (0..width).step_by(size) {
            out.push((x0, y0, (x0 + size).min(width), (y0 + size).min(height)));
        }
    }
    out
}
