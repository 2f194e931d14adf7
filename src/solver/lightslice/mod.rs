//! LightSlice (Ou & Pellacini, "LightSlice: Matrix Slice Sampling for the Many-Lights
//! Problem", SIGGRAPH Asia 2011).
//!
//! 1. **Slices**: the gather points are clustered by position and normal — a kd-style
//!    median split of the largest slice along its widest feature axis, features
//!    `(p / scene diagonal, λ·n)` — into `slices` slices.
//! 2. **Rows**: one random gather point per slice is shaded against every light (the
//!    reduced matrix, one row per slice; one shadow-ray batch per row).
//! 3. **Global clustering**: the MRCS clustering ([`super::matrix::cluster`]) of the
//!    reduced columns into `global_columns` clusters.
//! 4. **Per-slice refinement**: each slice takes the rows of its `neighbours` nearest
//!    slices (itself included; distance between the slices' mean features) and splits
//!    the global clusters top-down with the same cost, restricted to those rows, up to
//!    `columns` clusters.
//! 5. **Per-slice columns**: each local cluster's representative is drawn with
//!    probability proportional to its norm on the neighbour rows plus a defensive share
//!    of its norm on all rows ([`LightSliceSettings::defensive`]; all rows when the cluster is zero on the
//!    neighbour rows) and weighted by the inverse probability (unbiased for the
//!    clustered columns); the representatives are rendered at the slice's gather
//!    points, in shadow-ray batches of up to `batch` rays spanning consecutive columns.
//!
//! As in MRCS, lights with a zero reduced column are left out (their bias).
//! Deviations: the slicing heuristic (median kd split, `λ`) is ours; the paper's counts
//! could not be checked here, so the defaults (512 slices, 8 neighbours, a third of the
//! per-slice budget globally) are our choice and the note says so.

pub mod method;

pub use method::METHOD;

use super::matrix::{self, cluster, ColMatrix, ColumnBatch, Lights, Phase};
use super::{Frame, Solver, SolverStats};
use crate::film::Film;
use crate::gather::GatherBuffer;
use crate::light::shading::ShadeCtx;
use crate::math::{domain, keyed_rng};
use glam::DVec3;
use rayon::prelude::*;
use serde_json::json;
use std::cmp::Reverse;
use std::collections::BinaryHeap;
use std::time::Instant;

const STAGE_ROW: u64 = 20;
const STAGE_SPLIT: u64 = 21;
const STAGE_PICK: u64 = 22;

/// Default share of the global norm in the per-slice representative pdf (see
/// [`LightSliceSettings::defensive`]).
pub const DEFENSIVE: f64 = 0.3;

/// LightSlice settings (defaults: see the module docs).
#[derive(Clone, Copy, Debug, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LightSliceSettings {
    pub slices: usize,
    pub neighbours: usize,
    /// Clusters of the global clustering.
    pub global_columns: usize,
    /// Clusters per slice after refinement (representatives rendered per slice).
    pub columns: usize,
    /// Weight `λ` of the normal against the position (in scene diagonals) in slicing.
    pub normal_weight: f32,
    /// Shadow rays per backend call in the column phase.
    pub batch: usize,
    /// Share `δ` of the global norm in the per-slice representative pdf, relative to the
    /// cluster's local norm: `q_j = w_local_j + δ · (W_local / W_global) · w_global_j`.
    /// Our deviation from the paper (`δ = 0`, sampling by the local norm only): with
    /// `δ > 0` no light with a non-zero reduced column is lost in any slice (with `δ = 0`
    /// lights dark on the neighbour rows are; measured −1.3% mean on the breakfast room),
    /// at the price of some variance.
    pub defensive: f64,
}

impl Default for LightSliceSettings {
    fn default() -> Self {
        LightSliceSettings {
            slices: 512,
            neighbours: 8,
            global_columns: 300,
            columns: 900,
            normal_weight: 0.125,
            batch: 1024,
            defensive: DEFENSIVE,
        }
    }
}

/// The LightSlice solver.
#[derive(Clone, Debug, Default)]
pub struct LightSlice {
    pub settings: LightSliceSettings,
}

type Feature = [f32; 6];

fn feature(g: &GatherBuffer, i: usize, inv_diag: f32, lambda: f32) -> Feature {
    let p = g.points[i].position * inv_diag;
    let n = g.points[i].normal * lambda;
    [p.x, p.y, p.z, n.x, n.y, n.z]
}

/// Splits the gather points into up to `count` slices (each sorted by index; slices
/// ordered by their first gather point). Deterministic: ties break on indices.
pub fn make_slices(feat: &[Feature], count: usize) -> Vec<Vec<u32>> {
    let n = feat.len();
    if n == 0 {
        return Vec::new();
    }
    let mut slices: Vec<Vec<u32>> = vec![(0..n as u32).collect()];
    let mut heap: BinaryHeap<(usize, Reverse<usize>)> = BinaryHeap::new();
    heap.push((n, Reverse(0)));
    while slices.len() < count {
        let Some((len, Reverse(i))) = heap.pop() else {
            break;
        };
        if len < 2 {
            break;
        }
        let mut members = std::mem::take(&mut slices[i]);
        let mut lo = [f32::INFINITY; 6];
        let mut hi = [f32::NEG_INFINITY; 6];
        for &m in &members {
            for a in 0..6 {
                lo[a] = lo[a].min(feat[m as usize][a]);
                hi[a] = hi[a].max(feat[m as usize][a]);
            }
        }
        let axis = (0..6)
            .max_by(|&a, &b| (hi[a] - lo[a]).total_cmp(&(hi[b] - lo[b])).then(b.cmp(&a)))
            .unwrap_or(0);
        let mid = len / 2;
        members.select_nth_unstable_by(mid, |&a, &b| {
            feat[a as usize][axis]
                .total_cmp(&feat[b as usize][axis])
                .then(a.cmp(&b))
        });
        let right = members.split_off(mid);
        heap.push((members.len(), Reverse(i)));
        slices[i] = members;
        heap.push((right.len(), Reverse(slices.len())));
        slices.push(right);
    }
    for s in &mut slices {
        s.sort_unstable();
    }
    slices.retain(|s| !s.is_empty());
    slices.sort_unstable_by_key(|s| s[0]);
    slices
}

/// For each slice, its `k` nearest slices by mean feature (itself first; ties by index).
fn neighbours(centres: &[Feature], k: usize) -> Vec<Vec<u32>> {
    let k = k.min(centres.len());
    centres
        .par_iter()
        .enumerate()
        .map(|(s, c)| {
            let mut d: Vec<(f32, u32)> = centres
                .iter()
                .enumerate()
                .map(|(t, o)| {
                    let dist = if s == t {
                        -1.0
                    } else {
                        c.iter().zip(o).map(|(a, b)| (a - b) * (a - b)).sum()
                    };
                    (dist, t as u32)
                })
                .collect();
            if k < d.len() {
                d.select_nth_unstable_by(k, |a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
                d.truncate(k);
            }
            d.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            d.into_iter().map(|x| x.1).collect()
        })
        .collect()
}

/// What one slice reports back.
struct SliceResult {
    acc: Vec<DVec3>,
    phase: Phase,
    clusters: usize,
    columns: usize,
    refine_s: f64,
}

impl Solver for LightSlice {
    fn name(&self) -> &'static str {
        "lightslice"
    }

    fn render(&self, frame: &Frame<'_>, film: &mut Film) -> SolverStats {
        let s = self.settings;
        let g = frame.gather;
        let lights = Lights::new(frame.lights);
        let n_lights = lights.len();
        let seed = frame.seed;
        let dom = domain::LIGHTSLICE;

        // 1. Slices.
        let t = Instant::now();
        let inv_diag = 1.0 / frame.scene.diagonal().max(f32::MIN_POSITIVE);
        let feat: Vec<Feature> = (0..g.points.len())
            .map(|i| feature(g, i, inv_diag, s.normal_weight))
            .collect();
        let slices = make_slices(&feat, s.slices.max(1));
        let centres: Vec<Feature> = slices
            .iter()
            .map(|m| {
                let mut c = [0.0f64; 6];
                for &i in m {
                    for (a, &v) in c.iter_mut().zip(&feat[i as usize]) {
                        *a += f64::from(v);
                    }
                }
                c.map(|v| (v / m.len() as f64) as f32)
            })
            .collect();
        let nbrs = neighbours(&centres, s.neighbours.max(1));
        let slicing_s = t.elapsed().as_secs_f64();

        // 2. One row per slice.
        let reps: Vec<u32> = slices
            .iter()
            .enumerate()
            .map(|(k, m)| {
                let mut rng = keyed_rng(seed, dom, matrix::stream(STAGE_ROW, k as u64));
                m[(rng.next_u64() % m.len() as u64) as usize]
            })
            .collect();
        let (reduced, row_major, row_phase) =
            matrix::compute_rows_with(frame, &lights, &reps, true);
        let zero_columns = reduced.norm.iter().filter(|&&w| w <= 0.0).count();

        // 3. Global clustering.
        let t = Instant::now();
        let global = cluster::cluster(&reduced, s.global_columns.max(1), seed, dom);
        let cluster_s = t.elapsed().as_secs_f64();

        // 4–5. Per slice: refine with the neighbours' rows, render the representatives.
        // The clustered columns are renumbered in global-cluster order (position `p`
        // holds light `perm[p]`), so a slice's local matrix is built by sequential copies
        // and each cluster's columns stay together in memory.
        let t = Instant::now();
        let perm: Vec<u32> = global.concat();
        let n_cols = perm.len();
        let mut global_pos = Vec::with_capacity(global.len());
        let mut next = 0u32;
        for c in &global {
            global_pos.push((next..next + c.len() as u32).collect::<Vec<u32>>());
            next += c.len() as u32;
        }
        let gnorm: Vec<f64> = perm.iter().map(|&j| reduced.norm[j as usize]).collect();
        drop(reduced);
        let mut rows_perm = vec![0.0f32; reps.len() * n_cols];
        if n_cols > 0 {
            rows_perm
                .par_chunks_mut(n_cols)
                .enumerate()
                .for_each(|(r, out)| {
                    let row = &row_major[r * n_lights..(r + 1) * n_lights];
                    for (o, &j) in out.iter_mut().zip(&perm) {
                        *o = row[j as usize];
                    }
                });
        }
        drop(row_major);
        let eps = frame.scene.ray_epsilon();
        let clamp = frame.scene.vpl.clamp;
        let budget = s.columns.max(global.len());
        // Slices without a wanted gather point (`--part`) are skipped and stay black.
        let wanted = frame.wanted_points();
        let results: Vec<SliceResult> = slices
            .par_iter()
            .enumerate()
            .map_init(
                || (ColumnBatch::new(s.batch.max(1), false), Vec::<f32>::new()),
                |(batch, data), (k, members)| {
                    if let Some(w) = &wanted {
                        if !members.iter().any(|&i| w[i as usize]) {
                            return SliceResult {
                                acc: vec![DVec3::ZERO; members.len()],
                                phase: Phase::default(),
                                clusters: 0,
                                columns: 0,
                                refine_s: 0.0,
                            };
                        }
                    }
                    let t0 = Instant::now();
                    let rows = &nbrs[k];
                    let dims = rows.len();
                    data.clear();
                    data.resize(n_cols * dims, 0.0);
                    for (d, &r) in rows.iter().enumerate() {
                        let row = &rows_perm[r as usize * n_cols..(r as usize + 1) * n_cols];
                        for (p, &v) in row.iter().enumerate() {
                            data[p * dims + d] = v;
                        }
                    }
                    let local = ColMatrix::from_data(dims, std::mem::take(data));
                    let mut clusters = global_pos.clone();
                    let mut rng = keyed_rng(seed, dom, matrix::stream(STAGE_SPLIT, k as u64));
                    cluster::refine(&local, &mut clusters, budget, &mut rng, None);
                    // Representatives: by local norm mixed with a DEFENSIVE share of the
                    // global norm, so that no column with a non-zero reduced column is
                    // ever left out of a slice (pure global norm for clusters dark on
                    // every neighbour row).
                    let base = (k as u64) << 24;
                    let mut columns: Vec<(u32, f64)> = clusters
                        .iter()
                        .enumerate()
                        .filter_map(|(c, m)| {
                            let wl: f64 = m.iter().map(|&p| local.norm[p as usize]).sum();
                            let wg: f64 = m.iter().map(|&p| gnorm[p as usize]).sum();
                            let (a, b) = if wl > 0.0 {
                                (1.0, s.defensive * wl / wg)
                            } else {
                                (0.0, 1.0)
                            };
                            let q = |p: u32| a * local.norm[p as usize] + b * gnorm[p as usize];
                            let mut rng =
                                keyed_rng(seed, dom, matrix::stream(STAGE_PICK, base | c as u64));
                            cluster::pick_by(m, q, cluster::unit_f64(&mut rng))
                                .map(|(p, w)| (perm[p as usize], w))
                        })
                        .collect();
                    columns.sort_unstable_by_key(|c| c.0);
                    *data = local.data;
                    let refine_s = t0.elapsed().as_secs_f64();
                    let ctxs: Vec<ShadeCtx> = members
                        .iter()
                        .map(|&i| {
                            ShadeCtx::new(g.points[i as usize], eps, clamp)
                                .with_medium(frame.scene.medium.as_ref())
                        })
                        .collect();
                    let mut acc = vec![DVec3::ZERO; members.len()];
                    let mut phase = Phase::default();
                    matrix::render_columns(
                        frame, &lights, &ctxs, &columns, &mut acc, batch, &mut phase,
                    );
                    frame.progress.inc(members.len() as u64);
                    SliceResult {
                        acc,
                        phase,
                        clusters: clusters.len(),
                        columns: columns.len(),
                        refine_s,
                    }
                },
            )
            .collect();
        let slice_s = t.elapsed().as_secs_f64();
        let mut acc = vec![DVec3::ZERO; g.points.len()];
        let mut col_phase = Phase::default();
        let (mut clusters_sum, mut columns_sum, mut refine_cpu) = (0usize, 0usize, 0.0f64);
        for (members, r) in slices.iter().zip(&results) {
            for (&i, &a) in members.iter().zip(&r.acc) {
                acc[i as usize] = a;
            }
            col_phase.merge(&r.phase);
            clusters_sum += r.clusters;
            columns_sum += r.columns;
            refine_cpu += r.refine_s;
        }
        col_phase.time_s = slice_s;
        matrix::resolve(frame, &acc, film);

        let n_slices = slices.len().max(1) as f64;
        let mut stats = SolverStats {
            shadow_rays: row_phase.rays + col_phase.rays,
            light_evals: row_phase.evals + col_phase.evals,
            ..Default::default()
        };
        let x = &mut stats.extra;
        x.insert("slices".into(), json!(slices.len()));
        x.insert("rows".into(), json!(reps.len()));
        x.insert("neighbours".into(), json!(s.neighbours));
        x.insert("global_clusters".into(), json!(global.len()));
        x.insert(
            "avg_slice_clusters".into(),
            json!(clusters_sum as f64 / n_slices),
        );
        x.insert("columns".into(), json!(columns_sum as f64 / n_slices));
        x.insert("columns_requested".into(), json!(s.columns));
        x.insert("zero_norm_columns".into(), json!(zero_columns));
        x.insert("slicing_s".into(), json!(slicing_s));
        x.insert("clustering_s".into(), json!(cluster_s));
        x.insert("refine_cpu_s".into(), json!(refine_cpu));
        x.insert("row_phase".into(), row_phase.to_json());
        x.insert("column_phase".into(), col_phase.to_json());
        stats
    }
}
