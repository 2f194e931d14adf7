//! Matrix Row-Column Sampling (Hašan, Pellacini, Bala, "Matrix Row-Column Sampling for
//! the Many-Light Problem", SIGGRAPH 2007).
//!
//! 1. **Rows**: `rows` gather points, stratified over the image (one per cell of a grid
//!    of about `rows` cells, a random pixel of the cell, a random gather point of the
//!    pixel), are shaded against every light with visibility: the reduced matrix
//!    (`rows × lights`; [`super::matrix::compute_rows`], one shadow-ray batch per row).
//! 2. **Clustering**: the non-zero reduced columns are clustered into `columns` clusters
//!    with the paper's cost ([`super::matrix::cluster`]: sampling for two thirds of the
//!    budget, then top-down splitting).
//! 3. **Columns**: per cluster, one representative drawn with probability proportional
//!    to its reduced norm and weighted by `W / w` (cluster norm over its norm), so the
//!    image is an unbiased estimate of the sum of the clustered columns; the
//!    representatives are rendered at every gather point, in blocks of `block`
//!    consecutive gather points, one shadow-ray batch per (block, column).
//!
//! With several gather points per pixel (`--spp > 1`) the rows are gather points.
//! Bias: lights whose reduced column is zero (no contribution to any sampled row) are
//! left out, as in the paper; with `columns` at least the number of non-zero columns
//! every one is rendered with weight exactly 1 (brute force on them).

pub mod method;

pub use method::METHOD;

use super::matrix::{self, cluster, sample_rows, ColumnBatch, Lights, Phase};
use super::{Frame, Solver, SolverStats};
use crate::film::Film;
use crate::light::shading::ShadeCtx;
use crate::math::{domain, keyed_rng};
use glam::DVec3;
use rayon::prelude::*;
use serde_json::json;
use std::time::Instant;

/// Stage tag of MRCS's keyed streams (10, 11 and 13 are [`matrix::sample_rows`]').
const STAGE_PICK: u64 = 12;

/// MRCS settings; defaults are the paper's (300 rows, 900 columns).
#[derive(Clone, Copy, Debug, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MrcsSettings {
    /// Sampled rows (gather points) of the reduced matrix.
    pub rows: usize,
    /// Column budget: clusters, hence representative lights rendered.
    pub columns: usize,
    /// Gather points per column batch.
    pub block: usize,
}

impl Default for MrcsSettings {
    fn default() -> Self {
        MrcsSettings {
            rows: 300,
            columns: 900,
            block: 4096,
        }
    }
}

/// The MRCS solver.
#[derive(Clone, Debug, Default)]
pub struct Mrcs {
    pub settings: MrcsSettings,
}

/// Draws each cluster's representative (stream `(seed, dom, stream(stage, base | c))`
/// for cluster `c`) and returns the weighted columns sorted by light index.
pub fn representatives(
    norm: &[f64],
    clusters: &[Vec<u32>],
    seed: u64,
    dom: u64,
    stage: u64,
    base: u64,
) -> Vec<(u32, f64)> {
    let mut cols: Vec<(u32, f64)> = clusters
        .iter()
        .enumerate()
        .filter_map(|(c, members)| {
            let mut rng = keyed_rng(seed, dom, matrix::stream(stage, base | c as u64));
            cluster::pick(norm, members, cluster::unit_f64(&mut rng))
        })
        .collect();
    cols.sort_unstable_by_key(|c| c.0);
    cols
}

impl Solver for Mrcs {
    fn name(&self) -> &'static str {
        "mrcs"
    }

    fn render(&self, frame: &Frame<'_>, film: &mut Film) -> SolverStats {
        let s = self.settings;
        let g = frame.gather;
        let lights = Lights::new(frame.lights);
        let seed = frame.seed;

        // 1. Rows.
        let rows = sample_rows(g, s.rows, seed, domain::MRCS);
        let (reduced, row_phase) = matrix::compute_rows(frame, &lights, &rows);
        let zero_columns = reduced.norm.iter().filter(|&&w| w <= 0.0).count();

        // 2. Clustering and representatives.
        let t = Instant::now();
        let clusters = cluster::cluster(&reduced, s.columns.max(1), seed, domain::MRCS);
        let columns = representatives(&reduced.norm, &clusters, seed, domain::MRCS, STAGE_PICK, 0);
        let cluster_s = t.elapsed().as_secs_f64();
        drop(reduced);

        // 3. Columns over all gather points, block by block.
        let t = Instant::now();
        let eps = frame.scene.ray_epsilon();
        let clamp = frame.scene.vpl.clamp;
        let block = s.block.max(1);
        // Blocks without a wanted gather point (`--part`) are skipped and stay black.
        let wanted = frame.wanted_points();
        let starts: Vec<usize> = (0..g.points.len()).step_by(block).collect();
        let done: Vec<(Vec<DVec3>, Phase)> = starts
            .par_iter()
            .map_init(
                || ColumnBatch::new(block, true),
                |batch, &a| {
                    let b = (a + block).min(g.points.len());
                    if wanted.as_ref().is_some_and(|w| !w[a..b].contains(&true)) {
                        return (vec![DVec3::ZERO; b - a], Phase::default());
                    }
                    let ctxs: Vec<ShadeCtx> = g.points[a..b]
                        .iter()
                        .map(|gp| {
                            ShadeCtx::new(*gp, eps, clamp).with_medium(frame.scene.medium.as_ref())
                        })
                        .collect();
                    let mut acc = vec![DVec3::ZERO; b - a];
                    let mut phase = Phase::default();
                    matrix::render_columns(
                        frame, &lights, &ctxs, &columns, &mut acc, batch, &mut phase,
                    );
                    (acc, phase)
                },
            )
            .collect();
        let mut col_phase = Phase::default();
        let mut acc = Vec::with_capacity(g.points.len());
        for (a, p) in done {
            acc.extend_from_slice(&a);
            col_phase.merge(&p);
        }
        col_phase.time_s = t.elapsed().as_secs_f64();
        matrix::resolve(frame, &acc, film);
        frame.progress.inc(g.pixels() as u64);

        let mut stats = SolverStats {
            shadow_rays: row_phase.rays + col_phase.rays,
            light_evals: row_phase.evals + col_phase.evals,
            ..Default::default()
        };
        let x = &mut stats.extra;
        x.insert("rows".into(), json!(rows.len()));
        x.insert("rows_requested".into(), json!(s.rows));
        x.insert("clusters".into(), json!(clusters.len()));
        x.insert("columns".into(), json!(columns.len()));
        x.insert("columns_requested".into(), json!(s.columns));
        x.insert("zero_norm_columns".into(), json!(zero_columns));
        x.insert("clustering_s".into(), json!(cluster_s));
        x.insert("row_phase".into(), row_phase.to_json());
        x.insert("column_phase".into(), col_phase.to_json());
        stats
    }
}
