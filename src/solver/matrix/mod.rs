//! Shared machinery of the matrix methods, [`super::mrcs`] and [`super::lightslice`].
//!
//! The image is the sum of the columns of the (gather points × lights) matrix `A`, whose
//! element `A[i,j]` is light `j`'s contribution (with visibility) to gather point `i`
//! (Hašan, Pellacini, Bala, "Matrix Row-Column Sampling for the Many-Light Problem",
//! SIGGRAPH 2007, §3). The columns are all lights of all kinds: omni lights first, then
//! oriented, then directional ([`Lights`]).
//!
//! * A *row* is one gather point shaded against every light: its shadow rays go to the
//!   backend as one batch ([`compute_rows`]).
//! * A *column* is one light shaded at many gather points: a block's rays for one column
//!   go as one batch ([`render_columns`]).
//!
//! The reduced matrix keeps, per element, the sum of the RGB channels (the norm
//! `manylight diff` measures in). Deliberate deviation: the paper clusters RGB columns
//! (3R values); one scalar per element keeps the matrix three times smaller and the
//! clustering three times cheaper. The estimator stays unbiased per channel (the
//! representative's full RGB column is rendered); only the clustering sees less colour.

pub mod cluster;

pub mod args;

use super::Frame;
use crate::gather::GatherBuffer;
use crate::light::shading::ShadeCtx;
use crate::light::LightSet;
use crate::math::{key, keyed_rng, Rgb};
use crate::visibility::Ray;
use glam::DVec3;
use rayon::prelude::*;
use serde_json::{json, Value};

/// All lights of a [`LightSet`] under one index: `0..omni`, then oriented, then
/// directional.
#[derive(Clone, Copy)]
pub struct Lights<'a> {
    pub set: &'a LightSet,
    n_omni: usize,
    n_oriented: usize,
}

impl<'a> Lights<'a> {
    pub fn new(set: &'a LightSet) -> Self {
        Lights {
            set,
            n_omni: set.omni.len(),
            n_oriented: set.oriented.len(),
        }
    }

    pub fn len(&self) -> usize {
        self.set.len()
    }

    pub fn is_empty(&self) -> bool {
        self.set.is_empty()
    }

    /// Light `j`'s unshadowed contribution at `ctx` and the shadow ray deciding its
    /// visibility (`None` ray: too close to need one). `None` when the contribution is
    /// zero (no ray needed).
    #[inline]
    pub fn eval(&self, ctx: &ShadeCtx, j: usize) -> Option<(Rgb, Option<Ray>)> {
        if j < self.n_omni {
            let l = &self.set.omni[j];
            let c = ctx.omni(l);
            (c.max_element() > 0.0).then(|| (c, ctx.segment_to(l.position)))
        } else if j < self.n_omni + self.n_oriented {
            let l = &self.set.oriented[j - self.n_omni];
            let c = ctx.oriented(l);
            (c.max_element() > 0.0).then(|| (c, ctx.segment_to(l.position)))
        } else {
            let l = &self.set.directional[j - self.n_omni - self.n_oriented];
            let c = ctx.directional(l);
            (c.max_element() > 0.0).then(|| (c, Some(ctx.ray_towards(l.direction))))
        }
    }
}

/// Counters of one phase (rows, or columns): backend calls, rays, light evaluations.
#[derive(Clone, Copy, Debug, Default)]
pub struct Phase {
    pub rays: u64,
    pub calls: u64,
    pub evals: u64,
    pub time_s: f64,
}

impl Phase {
    pub fn merge(&mut self, o: &Phase) {
        self.rays += o.rays;
        self.calls += o.calls;
        self.evals += o.evals;
    }

    pub fn to_json(self) -> Value {
        json!({
            "shadow_rays": self.rays,
            "backend_calls": self.calls,
            "rays_per_call": if self.calls > 0 { self.rays as f64 / self.calls as f64 } else { 0.0 },
            "light_evals": self.evals,
            "time_s": self.time_s,
        })
    }
}

/// A dense scalar matrix stored column by column: column `j` is
/// `data[j*dims..(j+1)*dims]`, with its Euclidean norm `norm[j]` (f64).
pub struct ColMatrix {
    pub dims: usize,
    pub data: Vec<f32>,
    pub norm: Vec<f64>,
}

impl ColMatrix {
    #[inline]
    pub fn col(&self, j: usize) -> &[f32] {
        &self.data[j * self.dims..(j + 1) * self.dims]
    }

    pub fn cols(&self) -> usize {
        self.norm.len()
    }

    /// Builds a matrix from column-major data, computing the norms.
    pub fn from_data(dims: usize, data: Vec<f32>) -> ColMatrix {
        let n = data.len().checked_div(dims).unwrap_or(0);
        let norm = if dims == 0 {
            vec![0.0; 0]
        } else {
            data.par_chunks(dims)
                .map(|c| {
                    c.iter()
                        .map(|&v| f64::from(v) * f64::from(v))
                        .sum::<f64>()
                        .sqrt()
                })
                .collect()
        };
        debug_assert_eq!(norm.len(), n);
        ColMatrix { dims, data, norm }
    }
}

/// Rows computed together before they are scattered into the column-major matrix.
const ROW_CHUNK: usize = 16;

/// The reduced matrix: the listed gather points (rows) against every light, with
/// visibility. Each row's shadow rays go to the backend as one batch.
pub fn compute_rows(frame: &Frame<'_>, lights: &Lights<'_>, rows: &[u32]) -> (ColMatrix, Phase) {
    let (m, _, p) = compute_rows_with(frame, lights, rows, false);
    (m, p)
}

/// [`compute_rows`], also returning the matrix row by row (`row_major[r*lights + j]`)
/// when `keep_row_major` (else an empty vector).
pub fn compute_rows_with(
    frame: &Frame<'_>,
    lights: &Lights<'_>,
    rows: &[u32],
    keep_row_major: bool,
) -> (ColMatrix, Vec<f32>, Phase) {
    let t = std::time::Instant::now();
    let n = lights.len();
    let r = rows.len();
    let eps = frame.scene.ray_epsilon();
    let clamp = frame.scene.vpl.clamp;
    let mut data = vec![0.0f32; n * r];
    let mut row_major = Vec::with_capacity(if keep_row_major { n * r } else { 0 });
    let mut phase = Phase::default();
    for (chunk_index, chunk) in rows.chunks(ROW_CHUNK).enumerate() {
        let computed: Vec<(Vec<f32>, Phase)> = chunk
            .par_iter()
            .map_init(
                || {
                    (
                        Vec::<Ray>::new(),
                        Vec::<(u32, f32)>::new(),
                        Vec::<bool>::new(),
                    )
                },
                |(rays, pending, occ), &gi| {
                    let ctx = ShadeCtx::new(frame.gather.points[gi as usize], eps, clamp)
                        .with_medium(frame.scene.medium.as_ref());
                    let mut row = vec![0.0f32; n];
                    rays.clear();
                    pending.clear();
                    for (j, slot) in row.iter_mut().enumerate() {
                        if let Some((c, ray)) = lights.eval(&ctx, j) {
                            // Finite even for absurd intensities (no inf/inf later).
                            let v = (c.x + c.y + c.z).min(f32::MAX);
                            match ray {
                                Some(ray) => {
                                    rays.push(ray);
                                    pending.push((j as u32, v));
                                }
                                None => *slot = v,
                            }
                        }
                    }
                    let mut p = Phase {
                        evals: n as u64,
                        ..Default::default()
                    };
                    if !rays.is_empty() {
                        occ.clear();
                        occ.resize(rays.len(), false);
                        frame.vis.occluded_batch(rays, occ);
                        p.rays = rays.len() as u64;
                        p.calls = 1;
                        for (&(j, v), &o) in pending.iter().zip(occ.iter()) {
                            if !o {
                                row[j as usize] = v;
                            }
                        }
                    }
                    (row, p)
                },
            )
            .collect();
        // Scatter into columns: column j's entries for this chunk's rows.
        let base = chunk_index * ROW_CHUNK;
        if r > 0 {
            data.par_chunks_mut(r).enumerate().for_each(|(j, col)| {
                for (k, (row, _)) in computed.iter().enumerate() {
                    col[base + k] = row[j];
                }
            });
        }
        for (row, p) in &computed {
            phase.merge(p);
            if keep_row_major {
                row_major.extend_from_slice(row);
            }
        }
    }
    phase.time_s = t.elapsed().as_secs_f64();
    (ColMatrix::from_data(r, data), row_major, phase)
}

/// Per-worker queue of column contributions waiting for their shadow rays.
pub struct ColumnBatch {
    rays: Vec<Ray>,
    /// (target accumulator, contribution, column weight, ray index or `u32::MAX`).
    entries: Vec<(u32, Rgb, f64, u32)>,
    occ: Vec<bool>,
    cap: usize,
    /// Flush after every column (its rays for the block form one batch).
    per_column: bool,
}

impl ColumnBatch {
    /// A queue of `cap` rays; with `per_column`, every column's rays also form their own
    /// batch (a whole block of gather points against one light).
    pub fn new(cap: usize, per_column: bool) -> ColumnBatch {
        ColumnBatch {
            per_column,
            rays: Vec::with_capacity(cap),
            entries: Vec::with_capacity(cap),
            occ: vec![false; cap.max(1)],
            cap: cap.max(1),
        }
    }

    fn flush(&mut self, frame: &Frame<'_>, acc: &mut [DVec3], phase: &mut Phase) {
        let n = self.rays.len();
        if n > 0 {
            let occ = &mut self.occ[..n];
            frame.vis.occluded_batch(&self.rays, occ);
            phase.rays += n as u64;
            phase.calls += 1;
        }
        for &(t, c, s, r) in &self.entries {
            if r == u32::MAX || !self.occ[r as usize] {
                acc[t as usize] += c.as_dvec3() * s;
            }
        }
        self.rays.clear();
        self.entries.clear();
    }
}

/// Renders weighted columns `(light, weight)` at the gather points `ctxs`, adding
/// `weight × A[i, light]` to `acc[i]`. Each point's sum runs in column order whatever
/// the batch boundaries, so the result is independent of the thread count.
pub fn render_columns(
    frame: &Frame<'_>,
    lights: &Lights<'_>,
    ctxs: &[ShadeCtx],
    columns: &[(u32, f64)],
    acc: &mut [DVec3],
    batch: &mut ColumnBatch,
    phase: &mut Phase,
) {
    for &(j, s) in columns {
        phase.evals += ctxs.len() as u64;
        for (t, ctx) in ctxs.iter().enumerate() {
            if let Some((c, ray)) = lights.eval(ctx, j as usize) {
                let idx = match ray {
                    Some(ray) => {
                        batch.rays.push(ray);
                        (batch.rays.len() - 1) as u32
                    }
                    None => u32::MAX,
                };
                batch.entries.push((t as u32, c, s, idx));
                if batch.rays.len() == batch.cap {
                    batch.flush(frame, acc, phase);
                }
            }
        }
        if batch.per_column {
            batch.flush(frame, acc, phase);
        }
    }
    batch.flush(frame, acc, phase);
}

/// Writes per-gather-point sums to the film: emitted light plus `weight × acc`.
pub fn resolve(frame: &Frame<'_>, acc: &[DVec3], film: &mut crate::film::Film) {
    let g = frame.gather;
    for p in 0..g.pixels() {
        let (a, b) = (g.pixel_start[p] as usize, g.pixel_start[p + 1] as usize);
        let mut sum = g.emitted[p].as_dvec3();
        for (a, gp) in acc[a..b].iter().zip(&g.points[a..b]) {
            sum += *a * f64::from(gp.weight);
        }
        film.pixels[p] = sum.as_vec3();
    }
}

/// Index `i` of a keyed sub-stream: stage tag in the top byte, item index below.
#[inline]
pub fn stream(stage: u64, index: u64) -> u64 {
    (stage << 56) ^ index
}

/// Stage tags of [`sample_rows`]' keyed streams (MRCS's numbers, kept so that its rows
/// stay the same).
const STAGE_ROW_CELL: u64 = 10;
const STAGE_ROW: u64 = 11;
const STAGE_ROW_FILL: u64 = 13;

/// Up to `count` distinct gather points stratified over the image: a grid of about
/// `count` cells (a random subset of them when the grid has more), in each a random
/// pixel (up to 16 tries for one with a gather point) and a random gather point of it.
/// Cells that miss (background) are made up by uniformly random gather points. All
/// gather points when `count` reaches their number. Sorted by index.
pub fn sample_rows(g: &GatherBuffer, count: usize, seed: u64, dom: u64) -> Vec<u32> {
    let n = g.points.len();
    if n == 0 || count == 0 {
        return Vec::new();
    }
    if count >= n {
        return (0..n as u32).collect();
    }
    let (w, h) = (g.width.max(1), g.height.max(1));
    let gx = ((count as f64 * w as f64 / h as f64).sqrt().ceil() as usize).clamp(1, w);
    let gy = count.div_ceil(gx).clamp(1, h);
    let mut cells: Vec<(u64, usize)> = (0..gx * gy)
        .map(|c| (key(seed, dom, stream(STAGE_ROW_CELL, c as u64)), c))
        .collect();
    if cells.len() > count {
        cells.sort_unstable();
        cells.truncate(count);
        cells.sort_unstable_by_key(|&(_, c)| c);
    }
    let mut rows = Vec::with_capacity(cells.len());
    for &(_, c) in &cells {
        let (cx, cy) = (c % gx, c / gx);
        let (x0, x1) = (cx * w / gx, (cx + 1) * w / gx);
        let (y0, y1) = (cy * h / gy, (cy + 1) * h / gy);
        let mut rng = keyed_rng(seed, dom, stream(STAGE_ROW, c as u64));
        for _ in 0..16 {
            let x = x0 + (rng.next_u64() % (x1 - x0).max(1) as u64) as usize;
            let y = y0 + (rng.next_u64() % (y1 - y0).max(1) as u64) as usize;
            let p = (y * g.width + x).min(g.pixels() - 1);
            let (a, b) = (g.pixel_start[p], g.pixel_start[p + 1]);
            if b > a {
                rows.push(a + (rng.next_u64() % u64::from(b - a)) as u32);
                break;
            }
        }
    }
    rows.sort_unstable();
    rows.dedup();
    // Cells without gather points (background) or duplicate picks: fill up with random
    // gather points, so the row count is `count` whenever there are that many points.
    let mut rng = keyed_rng(seed, dom, stream(STAGE_ROW_FILL, 0));
    let mut tries = 0;
    while rows.len() < count && tries < 64 * count {
        tries += 1;
        let i = (rng.next_u64() % n as u64) as u32;
        if let Err(at) = rows.binary_search(&i) {
            rows.insert(at, i);
        }
    }
    rows
}
