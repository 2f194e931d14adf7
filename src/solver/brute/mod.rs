//! The exact reference: every light against every gather point, with visibility.
//!
//! Exact culling: the omni and oriented lights are sorted along a Morton curve into
//! chunks of [`CHUNK`] lights with a bounding box and normal cone; a chunk is skipped when
//! every light in it lies behind the receiver's tangent plane or faces away from it — then
//! each of its contributions is exactly zero, so the sum is unchanged.
//!
//! A block is shaded chunk by chunk over all of its gather points (the chunk's lights stay
//! in cache while the backend traces in between); for Lambertian receivers a chunk's
//! geometric terms and shadow segments are computed in vectorisable lanes. Every non-zero
//! contribution queues a shadow ray; the queue goes to the backend in batches of 1024.
//! Scratch buffers are per worker (rayon `map_init`), so the hot loop allocates nothing;
//! each gather point's sum runs in light order whatever the batch boundaries, so the image
//! is bit-identical for any thread count.
//!
//! With a medium the vectorised Lambertian path is left out (the scalar path applies the
//! transmittance); volume gather points skip the tangent-plane cull.

pub mod method;

pub use method::METHOD;

use super::{blocks, Frame, Solver, SolverStats};
use crate::film::Film;
use crate::light::shading::ShadeCtx;
use crate::light::{tree::merge_cones, tree::morton, OmniVpl, OrientedVpl};
use crate::math::Aabb;
use crate::math::Rgb;
use crate::visibility::{Ray, Visibility};
use glam::{DVec3, Vec3};
use rayon::prelude::*;

/// Lights per culling chunk.
pub const CHUNK: usize = 32;

/// A run of spatially close lights with its bounds.
#[derive(Clone, Copy, Debug)]
struct Chunk {
    start: u32,
    end: u32,
    center: Vec3,
    half: Vec3,
    axis: Vec3,
    /// `cos β`, `sin β` of the normal cone's half-angle β (β < π/2 for the cone test).
    cos_b: f32,
    sin_b: f32,
    /// `|axis|·half`: the support of the half-extent along the axis.
    axis_half: f32,
    half_len: f32,
    narrow: bool,
}

/// Lights sorted for culling, with their chunks.
struct Sorted {
    omni: Vec<OmniVpl>,
    omni_chunks: Vec<Chunk>,
    oriented: Vec<OrientedVpl>,
    oriented_chunks: Vec<Chunk>,
    /// Per oriented chunk, positions and normals as structure-of-arrays (padded with
    /// zero normals, which face nowhere), so the two sign tests vectorise.
    oriented_soa: Vec<Soa>,
}

/// `CHUNK` lights' positions and normals, one array per coordinate.
#[derive(Clone, Copy)]
struct Soa {
    p: [[f32; CHUNK]; 3],
    n: [[f32; CHUNK]; 3],
}

impl Soa {
    fn new(lights: &[OrientedVpl]) -> Soa {
        let mut s = Soa {
            p: [[0.0; CHUNK]; 3],
            n: [[0.0; CHUNK]; 3],
        };
        for (i, l) in lights.iter().enumerate() {
            for a in 0..3 {
                s.p[a][i] = l.position[a];
                s.n[a][i] = l.normal[a];
            }
        }
        s
    }

    /// Bit `i` set when light `i` is in front of the receiver and faces it
    /// (`n·d > 0` and `−n_l·d > 0`, `d = y_i − x`): the lights worth shading.
    #[inline]
    fn facing(&self, x: Vec3, n: Vec3) -> u32 {
        let mut nd = [0.0f32; CHUNK];
        let mut ld = [0.0f32; CHUNK];
        for i in 0..CHUNK {
            let dx = self.p[0][i] - x.x;
            let dy = self.p[1][i] - x.y;
            let dz = self.p[2][i] - x.z;
            nd[i] = n.x * dx + n.y * dy + n.z * dz;
            ld[i] = -(self.n[0][i] * dx + self.n[1][i] * dy + self.n[2][i] * dz);
        }
        let mut mask = 0u32;
        for i in 0..CHUNK {
            mask |= u32::from(nd[i] > 0.0 && ld[i] > 0.0) << i;
        }
        mask
    }

    /// The Lambertian fast path of [`ShadeCtx::oriented`] and [`ShadeCtx::segment_to`]
    /// for a whole chunk, in lanes the compiler vectorises (same formulas in the same
    /// order, so the results are bit-identical to the scalar path). Fills `out` with the
    /// geometric terms and shadow segments; returns the mask of lights that contribute.
    #[inline]
    fn lambert(&self, ctx: &ShadeCtx, out: &mut Lanes) -> u32 {
        let (x, n, ng) = (ctx.gp.position, ctx.gp.normal, ctx.gp.ng);
        let (of, ob) = (ctx.origin_front(), ctx.origin_back());
        for i in 0..CHUNK {
            let (px, py, pz) = (self.p[0][i], self.p[1][i], self.p[2][i]);
            let dx = px - x.x;
            let dy = py - x.y;
            let dz = pz - x.z;
            let nd = n.x * dx + n.y * dy + n.z * dz;
            let ld = -(self.n[0][i] * dx + self.n[1][i] * dy + self.n[2][i] * dz);
            let d2 = dx * dx + dy * dy + dz * dz;
            let g = (nd * ld / (d2 * d2)).min(ctx.clamp);
            out.g[i] = if nd > 0.0 && ld > 0.0 && g.is_finite() {
                g
            } else {
                0.0
            };
            let front = ng.x * dx + ng.y * dy + ng.z * dz >= 0.0;
            let o = if front { of } else { ob };
            out.o[0][i] = o.x;
            out.o[1][i] = o.y;
            out.o[2][i] = o.z;
            let (ex, ey, ez) = (px - o.x, py - o.y, pz - o.z);
            out.dir[0][i] = ex;
            out.dir[1][i] = ey;
            out.dir[2][i] = ez;
            let len = (ex * ex + ey * ey + ez * ez).sqrt();
            out.len[i] = len;
            out.tfar[i] = 1.0 - ctx.eps / len;
        }
        let mut mask = 0u32;
        for i in 0..CHUNK {
            mask |= u32::from(out.g[i] > 0.0) << i;
        }
        mask
    }
}

/// Per-lane results of [`Soa::lambert`].
struct Lanes {
    g: [f32; CHUNK],
    o: [[f32; CHUNK]; 3],
    dir: [[f32; CHUNK]; 3],
    len: [f32; CHUNK],
    tfar: [f32; CHUNK],
}

impl Lanes {
    fn new() -> Lanes {
        Lanes {
            g: [0.0; CHUNK],
            o: [[0.0; CHUNK]; 3],
            dir: [[0.0; CHUNK]; 3],
            len: [0.0; CHUNK],
            tfar: [0.0; CHUNK],
        }
    }
}

fn sort_lights<T: Copy + Send + Sync>(
    lights: &[T],
    pos: impl Fn(&T) -> Vec3 + Sync,
    normal: impl Fn(&T) -> Option<Vec3>,
) -> (Vec<T>, Vec<Chunk>) {
    let mut all = Aabb::EMPTY;
    for l in lights {
        all.grow(pos(l));
    }
    let mut keyed: Vec<(u32, u32)> = lights
        .iter()
        .enumerate()
        .map(|(i, l)| (morton(pos(l), &all), i as u32))
        .collect();
    keyed.par_sort_unstable();
    let sorted: Vec<T> = keyed.iter().map(|&(_, i)| lights[i as usize]).collect();
    let chunks = sorted
        .chunks(CHUNK)
        .enumerate()
        .map(|(k, c)| {
            let mut b = Aabb::EMPTY;
            for l in c {
                b.grow(pos(l));
            }
            let (mut axis, mut angle) = match normal(&c[0]) {
                Some(n) => (n, 0.0),
                None => (Vec3::Z, std::f32::consts::PI),
            };
            for l in &c[1..] {
                if let Some(n) = normal(l) {
                    (axis, angle) = merge_cones(axis, angle, n, 0.0);
                }
            }
            let start = (k * CHUNK) as u32;
            let half = 0.5 * b.diagonal();
            let (sin_b, cos_b) = angle.sin_cos();
            Chunk {
                start,
                end: start + c.len() as u32,
                center: b.center(),
                half,
                axis,
                cos_b,
                sin_b,
                axis_half: axis.abs().dot(half),
                half_len: half.length(),
                narrow: angle < std::f32::consts::FRAC_PI_2,
            }
        })
        .collect();
    (sorted, chunks)
}

impl Chunk {
    /// True when every light of the chunk is on or behind the plane through `x` with
    /// normal `n` (so `n·(y−x) <= 0` for all of them).
    #[inline]
    fn behind(&self, x: Vec3, n: Vec3) -> bool {
        n.dot(self.center - x) + n.abs().dot(self.half) <= 0.0
    }

    /// True when every light of the chunk faces away from `x` (`n_l·(x−y) <= 0` for every
    /// normal `n_l` in the cone and `y` in the box). For `v = x − y` and a normal at angle
    /// `ψ <= β` from the axis `a`, `n_l·v <= cosψ·(a·v) + sinψ·|v|`; with `a·v <= S < 0`
    /// and `|v| <= R`, `cosβ·S + sinβ·R <= 0` makes every term non-positive.
    #[inline]
    fn faces_away(&self, x: Vec3) -> bool {
        if !self.narrow {
            return false;
        }
        let cv = x - self.center;
        let s = self.axis.dot(cv) + self.axis_half;
        s < 0.0 && self.cos_b * s + self.sin_b * (cv.length() + self.half_len) <= 0.0
    }
}

/// Brute-force settings.
#[derive(Clone, Copy, Debug, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BruteForce {
    /// Shadow rays per backend call.
    pub batch: usize,
    /// Block edge in pixels.
    pub block: usize,
}

impl Default for BruteForce {
    fn default() -> Self {
        BruteForce {
            batch: 1024,
            block: 8,
        }
    }
}

/// Per-worker scratch: the pending batch of shadow rays and their contributions.
///
/// A batch spans the gather points of a block; each entry names its gather point's
/// accumulator. Entries are added to it in queue order when the batch is traced, so a
/// point's sum runs in light order whatever the batch boundaries are.
pub struct Batch {
    rays: Vec<Ray>,
    /// (accumulator, contribution, index into `rays` or `u32::MAX` = no ray needed).
    entries: Vec<(u32, Rgb, u32)>,
    occluded: Vec<bool>,
    pub acc: Vec<DVec3>,
    pub shadow_rays: u64,
}

impl Batch {
    pub fn new(cap: usize) -> Batch {
        Batch {
            rays: Vec::with_capacity(cap),
            entries: Vec::with_capacity(cap),
            occluded: vec![false; cap],
            acc: Vec::new(),
            shadow_rays: 0,
        }
    }

    #[inline]
    fn push(&mut self, target: u32, ray: Option<Ray>, value: Rgb) {
        let idx = match ray {
            Some(r) => {
                self.rays.push(r);
                (self.rays.len() - 1) as u32
            }
            None => u32::MAX,
        };
        self.entries.push((target, value, idx));
    }

    /// Traces the queued rays and adds the unoccluded contributions to their accumulators.
    fn flush(&mut self, vis: &dyn Visibility) {
        let n = self.rays.len();
        let occ = &mut self.occluded[..n];
        if n > 0 {
            vis.occluded_batch(&self.rays, occ);
        }
        for &(t, v, r) in &self.entries {
            if r == u32::MAX || !occ[r as usize] {
                self.acc[t as usize] += v.as_dvec3();
            }
        }
        self.shadow_rays += n as u64;
        self.rays.clear();
        self.entries.clear();
    }
}

impl BruteForce {
    /// Queues the contributions of all lights to the gather points of a block (exact: every
    /// light with a non-zero unshadowed contribution gets a shadow ray). Loops run chunk by
    /// chunk over all of the block's points, so a chunk's lights stay in cache while the
    /// backend traces in between; each point still sees its lights in the same order.
    fn shade_tile(
        &self,
        frame: &Frame<'_>,
        sorted: &Sorted,
        ctxs: &[ShadeCtx],
        batch: &mut Batch,
        evals: &mut u64,
    ) {
        let vis = frame.vis;
        let cap = self.batch;
        let queue = |target: usize, c: Rgb, to: Option<Ray>, batch: &mut Batch| {
            batch.push(target as u32, to, c);
            if batch.rays.len() == cap {
                batch.flush(vis);
            }
        };
        for ch in &sorted.omni_chunks {
            let lights = &sorted.omni[ch.start as usize..ch.end as usize];
            for (t, ctx) in ctxs.iter().enumerate() {
                // A volume point has no tangent plane to cull by.
                if !ctx.is_volume() && ch.behind(ctx.gp.position, ctx.gp.normal) {
                    continue;
                }
                *evals += lights.len() as u64;
                for l in lights {
                    let c = ctx.omni(l);
                    if c.max_element() > 0.0 {
                        queue(t, c, ctx.segment_to(l.position), batch);
                    }
                }
            }
        }
        let mut lanes = Lanes::new();
        for (ch, soa) in sorted.oriented_chunks.iter().zip(&sorted.oriented_soa) {
            let lights = &sorted.oriented[ch.start as usize..ch.end as usize];
            for (t, ctx) in ctxs.iter().enumerate() {
                let x = ctx.gp.position;
                if ctx.is_volume() {
                    // Volume point: only the lights' own cosine culls.
                    if ch.faces_away(x) {
                        continue;
                    }
                    *evals += lights.len() as u64;
                    for l in lights {
                        let c = ctx.oriented(l);
                        if c.max_element() > 0.0 {
                            queue(t, c, ctx.segment_to(l.position), batch);
                        }
                    }
                    continue;
                }
                if ch.behind(x, ctx.gp.normal) || ch.faces_away(x) {
                    continue;
                }
                *evals += lights.len() as u64;
                if ctx.gp.bsdf.ks == Rgb::ZERO && !ctx.has_medium() {
                    // Lambertian receiver: the vectorised path.
                    let brdf = ctx.gp.bsdf.kd * std::f32::consts::FRAC_1_PI;
                    let mut mask = soa.lambert(ctx, &mut lanes);
                    while mask != 0 {
                        let i = mask.trailing_zeros() as usize;
                        mask &= mask - 1;
                        let c = brdf * lights[i].intensity * lanes.g[i];
                        if c.max_element() > 0.0 {
                            let ray = (lanes.len[i] > 2.0 * ctx.eps).then(|| Ray {
                                origin: Vec3::new(lanes.o[0][i], lanes.o[1][i], lanes.o[2][i]),
                                tnear: 0.0,
                                dir: Vec3::new(lanes.dir[0][i], lanes.dir[1][i], lanes.dir[2][i]),
                                tfar: lanes.tfar[i],
                                time: ctx.gp.time,
                            });
                            queue(t, c, ray, batch);
                        }
                    }
                    continue;
                }
                let mut mask = soa.facing(x, ctx.gp.normal);
                while mask != 0 {
                    let i = mask.trailing_zeros() as usize;
                    mask &= mask - 1;
                    let l = &lights[i];
                    let c = ctx.oriented(l);
                    if c.max_element() > 0.0 {
                        queue(t, c, ctx.segment_to(l.position), batch);
                    }
                }
            }
        }
        for (t, ctx) in ctxs.iter().enumerate() {
            for l in &frame.lights.directional {
                *evals += 1;
                let c = ctx.directional(l);
                if c.max_element() > 0.0 {
                    queue(t, c, Some(ctx.ray_towards(l.direction)), batch);
                }
            }
        }
    }

    /// The shadow rays this solver traces for the whole image, in its order (block by
    /// block in scan order): benchmarks replay them on the raw backend.
    pub fn collect_rays(&self, frame: &Frame<'_>) -> Vec<Ray> {
        /// Records rays instead of tracing them (everything unoccluded).
        struct Recorder(std::sync::Mutex<Vec<Ray>>);
        impl Visibility for Recorder {
            fn occluded_batch(&self, rays: &[Ray], out: &mut [bool]) {
                if let Ok(mut v) = self.0.lock() {
                    v.extend_from_slice(rays);
                }
                out.fill(false);
            }
            fn intersect(&self, _: &Ray) -> Option<crate::visibility::Hit> {
                None
            }
            fn name(&self) -> &'static str {
                "recorder"
            }
        }
        let rec = Recorder(std::sync::Mutex::new(Vec::new()));
        let f = Frame {
            vis: &rec,
            ..*frame
        };
        let g = frame.gather;
        let sorted = Self::sorted(frame);
        let eps = frame.scene.ray_epsilon();
        let mut batch = Batch::new(self.batch);
        let mut evals = 0;
        for (x0, y0, x1, y1) in blocks(g.width, g.height, self.block) {
            let mut ctxs = Vec::new();
            batch.acc.clear();
            for y in y0..y1 {
                for x in x0..x1 {
                    for gp in g.pixel_points(y * g.width + x) {
                        ctxs.push(
                            ShadeCtx::new(*gp, eps, frame.scene.vpl.clamp)
                                .with_medium(frame.scene.medium.as_ref()),
                        );
                        batch.acc.push(DVec3::ZERO);
                    }
                }
            }
            self.shade_tile(&f, &sorted, &ctxs, &mut batch, &mut evals);
            batch.flush(&rec);
        }
        rec.0.into_inner().unwrap_or_default()
    }
}

impl BruteForce {
    fn sorted(frame: &Frame<'_>) -> Sorted {
        let (omni, omni_chunks) = sort_lights(&frame.lights.omni, |l| l.position, |_| None);
        let (oriented, oriented_chunks) =
            sort_lights(&frame.lights.oriented, |l| l.position, |l| Some(l.normal));
        let oriented_soa = oriented_chunks
            .iter()
            .map(|c| Soa::new(&oriented[c.start as usize..c.end as usize]))
            .collect();
        Sorted {
            omni,
            omni_chunks,
            oriented,
            oriented_chunks,
            oriented_soa,
        }
    }
}

impl Solver for BruteForce {
    fn name(&self) -> &'static str {
        "brute"
    }

    fn render(&self, frame: &Frame<'_>, film: &mut Film) -> SolverStats {
        let g = frame.gather;
        let (w, h) = (g.width, g.height);
        let eps = frame.scene.ray_epsilon();
        let clamp = frame.scene.vpl.clamp;
        // Only the blocks that meet the wanted region (all of them without `--part`).
        let block_list: Vec<_> = blocks(w, h, self.block)
            .into_iter()
            .filter(|&(x0, y0, x1, y1)| frame.wants(x0, y0, x1, y1))
            .collect();
        let sorted = Self::sorted(frame);
        let results: Vec<(usize, Vec<Rgb>, SolverStats)> = block_list
            .par_iter()
            .enumerate()
            .map_init(
                || Batch::new(self.batch),
                |batch, (ti, &(x0, y0, x1, y1))| {
                    batch.shadow_rays = 0;
                    let mut evals = 0u64;
                    // One accumulator per gather point of the block, in pixel order.
                    batch.acc.clear();
                    let mut owners = Vec::new();
                    let mut ctxs = Vec::new();
                    for y in y0..y1 {
                        for x in x0..x1 {
                            let p = y * w + x;
                            for gp in g.pixel_points(p) {
                                ctxs.push(
                                    ShadeCtx::new(*gp, eps, clamp)
                                        .with_medium(frame.scene.medium.as_ref()),
                                );
                                batch.acc.push(DVec3::ZERO);
                                owners.push((p, gp.weight));
                            }
                        }
                    }
                    self.shade_tile(frame, &sorted, &ctxs, batch, &mut evals);
                    batch.flush(frame.vis);
                    let tw = x1 - x0;
                    let mut sums: Vec<DVec3> = (y0..y1)
                        .flat_map(|y| (x0..x1).map(move |x| (y, x)))
                        .map(|(y, x)| g.emitted[y * w + x].as_dvec3())
                        .collect();
                    for (k, &(p, weight)) in owners.iter().enumerate() {
                        let local = (p / w - y0) * tw + (p % w - x0);
                        sums[local] += batch.acc[k] * f64::from(weight);
                    }
                    let px: Vec<Rgb> = sums.iter().map(|s| s.as_vec3()).collect();
                    frame.progress.inc(px.len() as u64);
                    let stats = SolverStats {
                        shadow_rays: batch.shadow_rays,
                        light_evals: evals,
                        ..Default::default()
                    };
                    (ti, px, stats)
                },
            )
            .collect();
        let mut stats = SolverStats::default();
        for (ti, px, s) in results {
            let (x0, y0, x1, _) = block_list[ti];
            let tw = x1 - x0;
            for (k, c) in px.into_iter().enumerate() {
                film.pixels[(y0 + k / tw) * w + x0 + k % tw] = c;
            }
            stats.merge(&s);
        }
        stats
    }
}
