//! Importance Caching (Georgiev, Křivánek, Popov, Slusallek, "Importance Caching for
//! Complex Illumination", Eurographics 2012): localized, visibility-aware VPL sampling.
//!
//! 1. **Records** (§3.1): `records` gather points stratified over the image
//!    ([`super::matrix::sample_rows`]) are shaded against every light with visibility, one
//!    shadow-ray batch per record: a full matrix row.
//! 2. **Distributions** (§3.2): per record, three sparse CDFs over the lights with a
//!    non-zero weight — *full* (contribution with visibility), *unoccluded* (without
//!    visibility) and *bounded* (intensity times the geometry term bounded over the
//!    record's region of influence, a ball of radius `R` = distance to its `k`-th
//!    nearest record, cosines bounded by 1, no visibility) — plus the *conservative*
//!    uniform distribution over all lights, shared by all records.
//! 3. **Rendering** (§3.3): each gather point takes its `k` nearest records (by position,
//!    among records whose normal is within 60° and which are closer than `4R`), and draws
//!    `samples` lights from the mixture of the records' distributions and the uniform
//!    one. Deliberate deviation: the paper's combination heuristic weighs each record's
//!    distributions by how well they did on neighbouring records; we use one-sample MIS
//!    with the **balance heuristic** over fixed mixture weights (`conservative` for the
//!    uniform distribution, the rest over the usable records in proportion to
//!    `1 / (d/R + 1/4)` for a record at distance `d` with radius `R`, within a record
//!    1/2 full, 1/4 unoccluded, 1/4 bounded). The weight is then the mixture pdf,
//!    `f(j)·V(j) / Σ_d c_d p_d(j)`, which needs no per-record statistics, and is unbiased
//!    for the VPL sum because the uniform share gives every light a non-zero
//!    probability. A record whose lights are all occluded has an empty full distribution:
//!    its share goes to the other distributions; a gather point with no usable record
//!    samples uniformly. All samples of a block of gather points go to the backend as one
//!    shadow-ray batch.
//!
//! With `sample_by_power` the method is the baseline of the paper's comparison: the same
//! number of samples per gather point from one global distribution proportional to light
//! power (omni `4π·I`, oriented `π·I`, directional `E·πr²` over the scene's bounding
//! sphere), no records.
//!
//! With `samples` at least the number of lights the gather points take the exact sum
//! instead (brute force: no more shadow rays, no variance).
//!
//! Storage: a sparse distribution costs 8 bytes per non-zero light (`u32` index, `u32`
//! fixed-point cumulative probability, see [`SparseCdf`]); a record holds three of them
//! plus 32 bytes of header, so at most `24·lights + 32` bytes (reported as
//! `cache_bytes`).

pub mod method;

pub use method::METHOD;

use super::matrix::{self, sample_rows, Lights, Phase};
use super::{Frame, Solver, SolverStats};
use crate::film::Film;
use crate::light::shading::ShadeCtx;
use crate::math::{domain, keyed_rng};
use crate::visibility::Ray;
use glam::{DVec3, Vec3};
use rayon::prelude::*;
use serde_json::json;
use std::time::Instant;

/// Stage tag of the per-gather-point sample streams.
const STAGE_SAMPLE: u64 = 20;
/// Gather points per shadow-ray batch in the render phase.
const BLOCK: usize = 256;
/// Minimum cosine between a gather point's normal and a usable record's.
const MIN_COS: f32 = 0.5;
/// A record is usable up to this many times its radius of influence.
const REACH: f32 = 4.0;

/// Importance-caching settings.
#[derive(Clone, Copy, Debug, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct IcSettings {
    /// Importance records (gather points with a full matrix row). The paper uses a few
    /// thousand per image.
    pub records: usize,
    /// VPL samples (shadow rays) per gather point.
    pub samples: usize,
    /// Nearest records combined at a gather point (and the neighbour that sets a record's
    /// radius of influence).
    pub neighbours: usize,
    /// Mixture weight of the conservative (uniform) distribution.
    pub conservative: f64,
    /// Baseline: sample lights proportionally to their power instead (no records).
    pub sample_by_power: bool,
}

impl Default for IcSettings {
    fn default() -> Self {
        IcSettings {
            records: 2048,
            samples: 16,
            neighbours: 4,
            conservative: 0.1,
            sample_by_power: false,
        }
    }
}

/// The importance-caching solver.
#[derive(Clone, Debug, Default)]
pub struct ImportanceCaching {
    pub settings: IcSettings,
}

/// `2³²`: the CDF is stored in 32-bit fixed point.
const ONE: f64 = 4_294_967_296.0;

/// A sparse discrete distribution: the lights with non-zero weight (ascending index) and
/// their cumulative probabilities in 32-bit fixed point, stored as inclusive upper bounds
/// `hi_k = ⌊cdf_k·2³²⌉ − 1` (the last is `u32::MAX`). Light `k` owns the integers
/// `hi_{k−1}+1 ..= hi_k`, so `sample` (which draws one of the 2³² integers uniformly) picks
/// it with exactly the probability `pmf` reports, whatever the rounding: the quantisation
/// changes the distribution (by at most 2⁻³² per light) but never the agreement between
/// sampling and pdf, so estimators stay unbiased. Empty when all weights are 0.
#[derive(Clone, Debug, Default)]
pub struct SparseCdf {
    index: Vec<u32>,
    hi: Vec<u32>,
}

impl SparseCdf {
    /// From `(light, weight)` pairs in ascending light order; non-positive or non-finite
    /// weights are dropped.
    pub fn new(weights: &[(u32, f64)]) -> SparseCdf {
        let total: f64 = weights
            .iter()
            .filter(|w| w.1.is_finite() && w.1 > 0.0)
            .map(|w| w.1)
            .sum();
        let mut out = SparseCdf::default();
        if !(total > 0.0 && total.is_finite()) {
            return out;
        }
        let mut acc = 0.0f64;
        // Exclusive upper bound of the previous light, in 0..=2³².
        let mut prev = 0u64;
        for &(j, w) in weights {
            if w.is_finite() && w > 0.0 {
                acc += w;
                let c = ((acc / total * ONE).round() as u64).min(1 << 32);
                // Lights whose quantised probability is zero are never drawn: drop them
                // so that `pmf` and `sample` agree.
                if c > prev {
                    out.index.push(j);
                    out.hi.push((c - 1) as u32);
                    prev = c;
                }
            }
        }
        if let Some(last) = out.hi.last_mut() {
            *last = u32::MAX;
        }
        out
    }

    pub fn is_empty(&self) -> bool {
        self.index.is_empty()
    }

    pub fn bytes(&self) -> usize {
        self.index.len() * 4 + self.hi.len() * 4
    }

    /// Probability of light `j` (0 when absent).
    pub fn pmf(&self, j: u32) -> f64 {
        match self.index.binary_search(&j) {
            Ok(k) => {
                let lo = if k == 0 {
                    0
                } else {
                    u64::from(self.hi[k - 1]) + 1
                };
                (u64::from(self.hi[k]) + 1 - lo) as f64 / ONE
            }
            Err(_) => 0.0,
        }
    }

    /// A light for `u ∈ [0, 1)`; `None` when empty.
    pub fn sample(&self, u: f64) -> Option<u32> {
        if self.is_empty() {
            return None;
        }
        let t = ((u * ONE) as u64).min(u64::from(u32::MAX)) as u32;
        let k = self.hi.partition_point(|&h| h < t).min(self.hi.len() - 1);
        Some(self.index[k])
    }
}

/// One importance record: where it is and its three distributions.
pub struct Record {
    pub position: Vec3,
    pub normal: Vec3,
    /// Radius of the region of influence.
    pub radius: f32,
    pub full: SparseCdf,
    pub unoccluded: SparseCdf,
    pub bounded: SparseCdf,
}

impl Record {
    pub fn bytes(&self) -> usize {
        32 + self.full.bytes() + self.unoccluded.bytes() + self.bounded.bytes()
    }
}

/// A uniform number in `[0, 1)` from the top 53 bits of `x`.
#[inline]
fn unit(x: u64) -> f64 {
    (x >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// Sum of the RGB channels, in f64.
#[inline]
fn sum3(c: Vec3) -> f64 {
    f64::from(c.x) + f64::from(c.y) + f64::from(c.z)
}

/// Intensity-like weight of light `j` with the geometry term bounded over a ball of
/// radius `r` around `p` (cosines bounded by 1, clamp applied, BRDF left out: it is the
/// same factor for every light of a diffuse record).
fn bounded_weight(lights: &Lights<'_>, j: usize, p: Vec3, r: f32, clamp: f32, eps: f32) -> f64 {
    let set = lights.set;
    let (n_o, n_r) = (set.omni.len(), set.oriented.len());
    let point = |y: Vec3, i: Vec3| {
        let d = ((y - p).length() - r).max(eps);
        sum3(i) * f64::from((1.0 / (d * d)).min(clamp))
    };
    if j < n_o {
        point(set.omni[j].position, set.omni[j].intensity)
    } else if j < n_o + n_r {
        let l = &set.oriented[j - n_o];
        point(l.position, l.intensity)
    } else {
        sum3(set.directional[j - n_o - n_r].irradiance)
    }
}

/// Radius of influence of each record: distance to its `k`-th nearest other record (the
/// scene diagonal when there are fewer).
fn radii(pos: &[Vec3], k: usize, diag: f32) -> Vec<f32> {
    pos.par_iter()
        .map(|&p| {
            let mut d: Vec<f32> = pos.iter().map(|&q| (q - p).length()).collect();
            d.sort_unstable_by(f32::total_cmp);
            // d[0] is the record itself.
            d.get(k).copied().unwrap_or(diag).max(1e-6 * diag)
        })
        .collect()
}

/// Builds the records at the listed gather points: one shadow-ray batch each.
fn build_records(
    frame: &Frame<'_>,
    lights: &Lights<'_>,
    rows: &[u32],
    k: usize,
) -> (Vec<Record>, Phase) {
    let t = Instant::now();
    let g = frame.gather;
    let eps = frame.scene.ray_epsilon();
    let clamp = frame.scene.vpl.clamp;
    let diag = frame.scene.diagonal();
    let pos: Vec<Vec3> = rows
        .iter()
        .map(|&i| g.points[i as usize].position)
        .collect();
    let rad = radii(&pos, k, diag);
    let n = lights.len();
    let built: Vec<(Record, Phase)> = rows
        .par_iter()
        .zip(rad.par_iter())
        .map_init(
            || (Vec::<Ray>::new(), Vec::<bool>::new()),
            |(rays, occ), (&gi, &radius)| {
                let ctx = ShadeCtx::new(g.points[gi as usize], eps, clamp)
                    .with_medium(frame.scene.medium.as_ref());
                rays.clear();
                // (light, unoccluded value, ray index or u32::MAX)
                let mut vals: Vec<(u32, f64, u32)> = Vec::new();
                let mut bounded = Vec::with_capacity(n);
                for j in 0..n {
                    let b = bounded_weight(lights, j, ctx.gp.position, radius, ctx.clamp, eps);
                    if b > 0.0 {
                        bounded.push((j as u32, b));
                    }
                    if let Some((c, ray)) = lights.eval(&ctx, j) {
                        let r = match ray {
                            Some(ray) => {
                                rays.push(ray);
                                (rays.len() - 1) as u32
                            }
                            None => u32::MAX,
                        };
                        vals.push((j as u32, sum3(c), r));
                    }
                }
                let mut p = Phase {
                    evals: n as u64,
                    ..Default::default()
                };
                occ.clear();
                occ.resize(rays.len(), false);
                if !rays.is_empty() {
                    frame.vis.occluded_batch(rays, occ);
                    p.rays = rays.len() as u64;
                    p.calls = 1;
                }
                let unocc: Vec<(u32, f64)> = vals.iter().map(|v| (v.0, v.1)).collect();
                let full: Vec<(u32, f64)> = vals
                    .iter()
                    .filter(|v| v.2 == u32::MAX || !occ[v.2 as usize])
                    .map(|v| (v.0, v.1))
                    .collect();
                let rec = Record {
                    position: ctx.gp.position,
                    normal: ctx.gp.normal,
                    radius,
                    full: SparseCdf::new(&full),
                    unoccluded: SparseCdf::new(&unocc),
                    bounded: SparseCdf::new(&bounded),
                };
                (rec, p)
            },
        )
        .collect();
    let mut phase = Phase::default();
    let mut records = Vec::with_capacity(built.len());
    for (r, p) in built {
        phase.merge(&p);
        records.push(r);
    }
    phase.time_s = t.elapsed().as_secs_f64();
    (records, phase)
}

/// Power of each light (baseline distribution), in index order.
fn power_weights(lights: &Lights<'_>, radius: f32) -> Vec<f64> {
    let s = lights.set;
    let pi = std::f64::consts::PI;
    let mut w = Vec::with_capacity(lights.len());
    w.extend(s.omni.iter().map(|l| 4.0 * pi * sum3(l.intensity)));
    w.extend(s.oriented.iter().map(|l| pi * sum3(l.intensity)));
    let area = pi * f64::from(radius) * f64::from(radius);
    w.extend(s.directional.iter().map(|l| area * sum3(l.irradiance)));
    w
}

/// The sampling mixture at one gather point: `(weight, distribution)` pairs and the
/// uniform share.
struct Mixture<'a> {
    parts: Vec<(f64, &'a SparseCdf)>,
    uniform: f64,
}

impl Mixture<'_> {
    fn pdf(&self, j: u32, n: usize) -> f64 {
        let mut p = self.uniform / n as f64;
        for &(c, d) in &self.parts {
            p += c * d.pmf(j);
        }
        p
    }
}

/// The usable records of a gather point: its `k` nearest by distance among those whose
/// normal is within `acos(MIN_COS)` (volume points: volume records) and which are within
/// `REACH` radii.
fn nearest(records: &[Record], p: Vec3, n: Vec3, k: usize, out: &mut Vec<(f32, u32)>) {
    out.clear();
    for (i, r) in records.iter().enumerate() {
        let d = (r.position - p).length();
        // Volume points (zero normals) share records with volume points only.
        let similar = if n == Vec3::ZERO {
            r.normal == Vec3::ZERO
        } else {
            r.normal.dot(n) >= MIN_COS
        };
        if d <= REACH * r.radius && similar {
            out.push((d, i as u32));
        }
    }
    out.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    out.truncate(k);
}

/// The sampling mixture of a gather point whose usable records are `near`; `parts` is a
/// buffer reused across gather points (cleared here), so the hot loop does not allocate.
fn mixture<'a>(
    records: &'a [Record],
    near: &[(f32, u32)],
    conservative: f64,
    mut parts: Vec<(f64, &'a SparseCdf)>,
) -> Mixture<'a> {
    parts.clear();
    for &(dist, i) in near {
        let r = &records[i as usize];
        // Nearer records are more alike the gather point: weight 1 / (d/R + 1/4).
        let wr = 1.0 / (f64::from(dist / r.radius) + 0.25);
        for (w, d) in [(0.5, &r.full), (0.25, &r.unoccluded), (0.25, &r.bounded)] {
            if !d.is_empty() {
                parts.push((w * wr, d));
            }
        }
    }
    let total: f64 = parts.iter().map(|p| p.0).sum();
    if total <= 0.0 {
        return Mixture {
            parts,
            uniform: 1.0,
        };
    }
    let c = conservative.clamp(1e-6, 1.0);
    for p in &mut parts {
        p.0 *= (1.0 - c) / total;
    }
    Mixture { parts, uniform: c }
}

impl Solver for ImportanceCaching {
    fn name(&self) -> &'static str {
        if self.settings.sample_by_power {
            "importance-caching (sample by power)"
        } else {
            "importance-caching"
        }
    }

    fn render(&self, frame: &Frame<'_>, film: &mut Film) -> SolverStats {
        let s = self.settings;
        let g = frame.gather;
        let lights = Lights::new(frame.lights);
        let n = lights.len();
        let seed = frame.seed;
        let eps = frame.scene.ray_epsilon();
        let clamp = frame.scene.vpl.clamp;
        let k = s.neighbours.max(1);
        let samples = s.samples.max(1);
        if n > 0 && samples >= n {
            // At least as many samples as lights: the exact sum takes no more shadow rays
            // and has no variance.
            let mut stats = crate::solver::brute::BruteForce::default().render(frame, film);
            stats.extra.insert("exact_sum".into(), json!(true));
            stats
                .extra
                .insert("samples_per_gather_point".into(), json!(samples));
            return stats;
        }

        // 1–2. Records and their distributions (or the global power distribution).
        let (records, rec_phase) = if s.sample_by_power || n == 0 {
            (Vec::new(), Phase::default())
        } else {
            let rows = sample_rows(g, s.records, seed, domain::IMPORTANCE_CACHING);
            build_records(frame, &lights, &rows, k)
        };
        let power = if s.sample_by_power {
            let pw = power_weights(&lights, 0.5 * frame.scene.diagonal());
            let idx: Vec<(u32, f64)> = pw.iter().enumerate().map(|(j, &w)| (j as u32, w)).collect();
            SparseCdf::new(&idx)
        } else {
            SparseCdf::default()
        };
        let cache_bytes: usize = records.iter().map(Record::bytes).sum();

        // 3. Sampling, block by block, one shadow-ray batch per block.
        let t = Instant::now();
        let starts: Vec<usize> = (0..g.points.len()).step_by(BLOCK).collect();
        let done: Vec<(Vec<DVec3>, Phase, u64)> = starts
            .par_iter()
            .map_init(
                || {
                    (
                        Vec::<Ray>::new(),
                        Vec::<(u32, DVec3, u32)>::new(),
                        Vec::<bool>::new(),
                        Vec::new(),
                        Vec::<(f64, &SparseCdf)>::new(),
                    )
                },
                |(rays, entries, occ, near, parts), &a| {
                    let b = (a + BLOCK).min(g.points.len());
                    let mut acc = vec![DVec3::ZERO; b - a];
                    let mut phase = Phase::default();
                    let mut used = 0u64;
                    rays.clear();
                    entries.clear();
                    if n > 0 {
                        for i in a..b {
                            let gp = g.points[i];
                            let ctx = ShadeCtx::new(gp, eps, clamp)
                                .with_medium(frame.scene.medium.as_ref());
                            let mut buf = std::mem::take(parts);
                            let mix = if s.sample_by_power {
                                buf.clear();
                                buf.push((1.0, &power));
                                Mixture {
                                    parts: buf,
                                    uniform: if power.is_empty() { 1.0 } else { 0.0 },
                                }
                            } else {
                                nearest(&records, gp.position, gp.normal, k, near);
                                used += near.len() as u64;
                                mixture(&records, near, s.conservative, buf)
                            };
                            let mut rng = keyed_rng(
                                seed,
                                domain::IMPORTANCE_CACHING,
                                matrix::stream(STAGE_SAMPLE, i as u64),
                            );
                            let scale = 1.0 / samples as f64;
                            for _ in 0..samples {
                                // 53-bit uniform numbers: f32 ones would make the
                                // probabilities of a million lights visibly unequal.
                                let u0 = unit(rng.next_u64());
                                let u1 = unit(rng.next_u64());
                                // Pick a distribution of the mixture, then a light from it.
                                let mut t = u0;
                                let mut j = None;
                                if t < mix.uniform || mix.parts.is_empty() {
                                    j = Some(((u1 * n as f64) as usize).min(n - 1) as u32);
                                } else {
                                    t -= mix.uniform;
                                    for &(c, d) in &mix.parts {
                                        if t < c {
                                            j = d.sample(u1);
                                            break;
                                        }
                                        t -= c;
                                    }
                                    if j.is_none() {
                                        // Rounding past the last part.
                                        j = mix.parts.last().and_then(|p| p.1.sample(u1));
                                    }
                                }
                                let Some(j) = j else { continue };
                                phase.evals += 1;
                                let Some((c, ray)) = lights.eval(&ctx, j as usize) else {
                                    continue;
                                };
                                let pdf = mix.pdf(j, n);
                                if pdf <= 0.0 {
                                    continue;
                                }
                                let w = c.as_dvec3() * (scale / pdf);
                                let r = match ray {
                                    Some(ray) => {
                                        rays.push(ray);
                                        (rays.len() - 1) as u32
                                    }
                                    None => u32::MAX,
                                };
                                entries.push(((i - a) as u32, w, r));
                            }
                            *parts = mix.parts;
                        }
                    }
                    occ.clear();
                    occ.resize(rays.len(), false);
                    if !rays.is_empty() {
                        frame.vis.occluded_batch(rays, occ);
                        phase.rays += rays.len() as u64;
                        phase.calls += 1;
                    }
                    for &(t, w, r) in entries.iter() {
                        if r == u32::MAX || !occ[r as usize] {
                            acc[t as usize] += w;
                        }
                    }
                    (acc, phase, used)
                },
            )
            .collect();
        let mut phase = Phase::default();
        let mut used = 0u64;
        let mut acc = Vec::with_capacity(g.points.len());
        for (a, p, u) in done {
            acc.extend_from_slice(&a);
            phase.merge(&p);
            used += u;
        }
        phase.time_s = t.elapsed().as_secs_f64();
        matrix::resolve(frame, &acc, film);
        frame.progress.inc(g.pixels() as u64);

        let mut stats = SolverStats {
            shadow_rays: rec_phase.rays + phase.rays,
            light_evals: rec_phase.evals + phase.evals,
            ..Default::default()
        };
        let empty_full = records.iter().filter(|r| r.full.is_empty()).count();
        let x = &mut stats.extra;
        x.insert("sample_by_power".into(), json!(s.sample_by_power));
        x.insert("records".into(), json!(records.len()));
        x.insert("records_requested".into(), json!(s.records));
        x.insert("records_all_occluded".into(), json!(empty_full));
        x.insert("samples_per_gather_point".into(), json!(samples));
        x.insert("neighbours".into(), json!(k));
        x.insert(
            "mean_records_used".into(),
            json!(used as f64 / g.points.len().max(1) as f64),
        );
        x.insert("cache_bytes".into(), json!(cache_bytes));
        x.insert(
            "bytes_per_record".into(),
            json!(cache_bytes as f64 / records.len().max(1) as f64),
        );
        x.insert("record_phase".into(), rec_phase.to_json());
        x.insert("render_phase".into(), phase.to_json());
        stats
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rec(full: &[(u32, f64)], unocc: &[(u32, f64)], bounded: &[(u32, f64)]) -> Record {
        Record {
            position: Vec3::ZERO,
            normal: Vec3::Y,
            radius: 1.0,
            full: SparseCdf::new(full),
            unoccluded: SparseCdf::new(unocc),
            bounded: SparseCdf::new(bounded),
        }
    }

    #[test]
    fn sparse_cdf_frequencies_match_pmf() {
        let d = SparseCdf::new(&[(2, 1.0), (5, 0.0), (7, 3.0), (9, f64::NAN), (11, 6.0)]);
        assert_eq!(d.index, vec![2, 7, 11]);
        assert_eq!(d.pmf(5), 0.0);
        assert_eq!(d.pmf(9), 0.0);
        let total: f64 = (0..12).map(|j| d.pmf(j)).sum();
        assert!((total - 1.0).abs() < 1e-12);
        let n = 100_000;
        let mut counts = [0usize; 12];
        for k in 0..n {
            counts[d.sample((k as f64 + 0.5) / n as f64).expect("non-empty") as usize] += 1;
        }
        for (j, &c) in counts.iter().enumerate() {
            assert!(
                (c as f64 / n as f64 - d.pmf(j as u32)).abs() < 1e-4,
                "light {j}"
            );
        }
        assert!(SparseCdf::new(&[(0, 0.0)]).sample(0.5).is_none());
        assert!(SparseCdf::new(&[]).is_empty());
    }

    /// The mixture pdf sums to 1 over all lights, is positive for every light (the
    /// conservative share), and an all-occluded record's full distribution drops out.
    #[test]
    fn mixture_pdf_is_normalised_and_positive() {
        let records = vec![
            rec(
                &[(1, 2.0), (3, 1.0)],
                &[(1, 2.0), (3, 1.0), (4, 5.0)],
                &[(0, 1.0), (4, 1.0)],
            ),
            rec(&[], &[(2, 1.0)], &[(2, 1.0), (5, 1.0)]),
        ];
        let near = [(0.0f32, 0u32), (0.5, 1)];
        let m = mixture(&records, &near, 0.1, Vec::new());
        assert_eq!(m.parts.len(), 5, "the empty full distribution drops out");
        let n = 8;
        let total: f64 = (0..n as u32).map(|j| m.pdf(j, n)).sum();
        assert!((total - 1.0).abs() < 1e-12, "{total}");
        assert!((0..n as u32).all(|j| m.pdf(j, n) > 0.0));
        let none = mixture(&records, &[], 0.1, m.parts.clone());
        assert!(none.parts.is_empty(), "the reused buffer is cleared");
        assert_eq!(none.uniform, 1.0);
        assert!((none.pdf(3, n) - 1.0 / n as f64).abs() < 1e-15);
    }
}
