//! The camera pass: primary hits become gather points, one or more per pixel.
//!
//! With `spp = 1` the ray goes through the pixel centre; with `spp = K > 1` each sample is
//! jittered (box filter) from the keyed stream `(seed, CAMERA, pixel·K + k)`, stratified
//! over a `√K × √K` grid when `K` is a perfect square. Emitters seen directly add
//! their radiance (front side only) to the pixel; a hit on any surface, emissive or not,
//! becomes a gather point.
//!
//! With a medium ([`crate::scene::medium`]) each camera ray also gets
//! `samples = K` *volume gather points* on its part `[t0, t1]` inside the medium (ending at
//! the surface hit), stratified in the truncated free-flight distribution: stratum `k`
//! takes `u = (k + ξ_k)/K` with `ξ_k` from the keyed stream `(seed, MEDIUM_CAMERA,
//! pixel·spp + sample)` and the distance `s = −ln(1 − u·(1 − T))/σt` past `t0`
//! (`T = e^{−σt·(t1−t0)}`), whose density is `σt·e^{−σt·s}/(1 − T)`. The point's weight is
//! the pixel weight times `σs·(1 − T)/(σt·K)`, so the sum over the K points estimates
//! `∫ T(s)·σs·L_s(s) ds` without bias (L_s is the in-scattered radiance through the
//! phase function, evaluated by the solvers). The surface point's weight and the
//! emission seen directly are multiplied by `T`. A volume point has a zero normal and the
//! isotropic phase function `1/(4π)` as its "BSDF" ([`GatherPoint::volume`]). Scenes
//! without a medium take none of these steps.
//!
//! Specular surfaces ([`crate::scene::specular`]): a camera ray that hits a mirror or
//! glass follows the chain of reflections and refractions to the first non-specular
//! surface, which gets the gather point, its BSDF scaled by the chain's Fresnel throughput.
//! The first [`SPECULAR_SPLITS`] glass interfaces take both branches (two gather points);
//! later ones choose one with its Fresnel probability from the keyed stream
//! `(seed, SPECULAR, pixel·spp + sample)`, drawn only there. Emission and environment seen
//! along the chain are weighted alike.
//!
//! Motion blur (only when the scene moves, [`Scene::has_motion`]): sample `k` of a pixel
//! gets the shutter fraction `(π(k) + ξ_k)/K`, stratified over the pixel's `K` samples
//! through a random permutation `π` (so time strata are not tied to the pixel-jitter
//! cells), all drawn from the keyed stream `(seed, MOTION_TIME, pixel)`. Static scenes draw
//! nothing from that stream and trace at time 0. (Times distributed over the samples of a
//! pixel as in Cook, Porter & Carpenter, "Distributed Ray Tracing", SIGGRAPH 1984.)

use crate::math::{domain, keyed_rng, Rgb, Rng};
use crate::scene::specular::Transport;
use crate::scene::{Bsdf, Medium, Scene};
use crate::visibility::{Ray, Visibility};
use glam::Vec3;
use rayon::prelude::*;

/// A shading point seen from the camera: on a surface, or in a medium (`normal` and `ng`
/// zero, see [`GatherPoint::volume`]).
#[derive(Clone, Copy, Debug)]
pub struct GatherPoint {
    pub position: Vec3,
    /// Unit shading normal, flipped to face the viewer; zero for a volume point.
    pub normal: Vec3,
    /// Unit geometric normal, flipped to face the viewer (for ray offsets).
    pub ng: Vec3,
    /// Unit direction towards the viewer.
    pub wo: Vec3,
    pub bsdf: Bsdf,
    /// Pixel weight of this sample (`1/spp`; with a medium also the camera ray's
    /// transmittance, or a volume point's estimator weight).
    pub weight: f32,
    /// Shutter fraction in `[0, 1]` this point was seen at (0 in static scenes); every
    /// shadow ray from it is traced at this time.
    pub time: f32,
}

impl GatherPoint {
    /// The phase function of a volume point written as a Lambertian "BSDF":
    /// `kd/π = 1/(4π)`, the isotropic phase function (σs is in the weight).
    pub const PHASE: Bsdf = Bsdf {
        kd: Rgb::splat(0.25),
        ks: Rgb::ZERO,
        ns: 0.0,
    };

    /// A volume gather point at `position` seen along the unit direction `wo` (towards
    /// the viewer) at shutter fraction `time`: zero normals, the isotropic phase function.
    pub fn volume(position: Vec3, wo: Vec3, weight: f32, time: f32) -> GatherPoint {
        GatherPoint {
            position,
            normal: Vec3::ZERO,
            ng: Vec3::ZERO,
            wo,
            bsdf: Self::PHASE,
            weight,
            time,
        }
    }

    /// True for a point in a medium (no normal: no receiver cosine, phase function).
    #[inline]
    pub fn is_volume(&self) -> bool {
        self.normal == Vec3::ZERO
    }
}

/// Gather points of the whole image, grouped by pixel.
pub struct GatherBuffer {
    pub width: usize,
    pub height: usize,
    pub spp: usize,
    /// `points[pixel_start[p]..pixel_start[p+1]]` are pixel `p`'s gather points.
    pub points: Vec<GatherPoint>,
    pub pixel_start: Vec<u32>,
    /// Directly visible emission per pixel, already weighted by `1/spp`.
    pub emitted: Vec<Rgb>,
}

impl GatherBuffer {
    pub fn pixel_points(&self, p: usize) -> &[GatherPoint] {
        &self.points[self.pixel_start[p] as usize..self.pixel_start[p + 1] as usize]
    }

    pub fn pixels(&self) -> usize {
        self.width * self.height
    }

    /// Number of volume gather points (0 for scenes without a medium).
    pub fn volume_points(&self) -> usize {
        self.points.iter().filter(|g| g.is_volume()).count()
    }
}

/// Traces the camera rays of the scene's camera (`spp` per pixel, at least 1).
pub fn trace(scene: &Scene, vis: &dyn Visibility, spp: usize, seed: u64) -> GatherBuffer {
    let cam = &scene.camera;
    let (w, h) = (cam.width, cam.height);
    let spp = spp.max(1);
    let grid = (spp as f64).sqrt().round() as usize;
    let weight = 1.0 / spp as f32;
    let moving = scene.has_motion();
    let rows: Vec<(Vec<GatherPoint>, Vec<u32>, Vec<Rgb>)> = (0..h)
        .into_par_iter()
        .map(|y| {
            let mut pts = Vec::with_capacity(w * spp);
            let mut counts = Vec::with_capacity(w);
            let mut emitted = Vec::with_capacity(w);
            let mut times = Vec::new();
            for x in 0..w {
                let pixel = (y * w + x) as u64;
                let mut le = Rgb::ZERO;
                let before = pts.len();
                if moving {
                    stratified_times(seed, pixel, spp, &mut times);
                }
                for k in 0..spp {
                    let mut rng = keyed_rng(seed, domain::CAMERA, pixel * spp as u64 + k as u64);
                    let (jx, jy) = if spp == 1 {
                        (0.5, 0.5)
                    } else {
                        let [u0, u1] = rng.next2();
                        if grid * grid == spp {
                            // Stratified: one jittered sample per cell of a grid × grid split.
                            let (cx, cy) = (k % grid, k / grid);
                            (
                                (cx as f32 + u0) / grid as f32,
                                (cy as f32 + u1) / grid as f32,
                            )
                        } else {
                            (u0, u1)
                        }
                    };
                    // Lens samples only when the scene has a lens (the dimension is not
                    // simulated otherwise); drawn after the pixel jitter.
                    let ray = if cam.has_lens() {
                        cam.ray_lens(x as f32 + jx, y as f32 + jy, rng.next2())
                    } else {
                        cam.ray(x as f32 + jx, y as f32 + jy)
                    };
                    let ray = match times.get(k) {
                        Some(&t) => ray.at_time(t),
                        None => ray,
                    };
                    let index = pixel * spp as u64 + k as u64;
                    let mut mrng = scene
                        .medium
                        .as_ref()
                        .map(|m| (m, keyed_rng(seed, domain::MEDIUM_CAMERA, index)));
                    let mut srng = keyed_rng(seed, domain::SPECULAR, index);
                    trace_camera_ray(
                        scene,
                        vis,
                        &ray,
                        weight,
                        &mut le,
                        mrng.as_mut().map(|(m, r)| (*m, r)),
                        &mut srng,
                        SPECULAR_SPLITS,
                        &mut |g| pts.push(g),
                    );
                }
                counts.push((pts.len() - before) as u32);
                emitted.push(le * weight);
            }
            (pts, counts, emitted)
        })
        .collect();
    let mut buf = GatherBuffer {
        width: w,
        height: h,
        spp,
        points: Vec::new(),
        pixel_start: Vec::with_capacity(w * h + 1),
        emitted: Vec::with_capacity(w * h),
    };
    buf.pixel_start.push(0);
    for (pts, counts, emitted) in rows {
        buf.points.extend_from_slice(&pts);
        let mut start = *buf.pixel_start.last().unwrap_or(&0);
        for c in counts {
            start += c;
            buf.pixel_start.push(start);
        }
        buf.emitted.extend_from_slice(&emitted);
    }
    buf
}

/// The shutter fractions of one pixel's `spp` samples into `out`: one per stratum
/// `[j/spp, (j+1)/spp)`, strata assigned to samples by a Fisher–Yates permutation.
pub fn stratified_times(seed: u64, pixel: u64, spp: usize, out: &mut Vec<f32>) {
    let mut rng = keyed_rng(seed, domain::MOTION_TIME, pixel);
    out.clear();
    out.extend((0..spp).map(|j| j as f32));
    for i in (1..spp).rev() {
        let j = (rng.next_u64() % (i as u64 + 1)) as usize;
        out.swap(i, j);
    }
    for t in out.iter_mut() {
        *t = ((*t + rng.next_f32()) / spp as f32).min(1.0);
    }
}

/// The gather point at a camera ray's first non-specular hit, following a specular chain
/// by choosing one branch at random (from `rng`) where a dielectric has two: for callers
/// that need one point per ray. `None`: the ray escaped (adding the environment to `le`),
/// ended in a chain or hit a degenerate triangle.
pub(crate) fn shade_primary(
    scene: &Scene,
    vis: &dyn Visibility,
    ray: &Ray,
    weight: f32,
    le: &mut Rgb,
    rng: &mut Rng,
) -> Option<GatherPoint> {
    // Without splits or a medium a ray makes at most one point.
    let mut point = None;
    trace_camera_ray(scene, vis, ray, weight, le, None, rng, 0, &mut |g| {
        point = Some(g)
    });
    point
}

/// Dielectric interfaces at which a camera path takes both branches (reflected and
/// refracted, each weighted by its Fresnel term); past them, one branch is chosen with
/// its Fresnel probability. Two splits see both faces of a pane of glass.
pub const SPECULAR_SPLITS: u32 = 2;

/// One ray of a camera path: its throughput so far, specular bounces and splits left.
struct Branch {
    ray: Ray,
    throughput: Rgb,
    depth: u32,
    splits: u32,
}

/// Traces one camera ray into `pts` (see the module docs): emission and environment seen
/// along it into `le`, specular chains followed to the first non-specular surface
/// ([`crate::scene::specular`]), where the gather point is made with the chain's
/// throughput folded into its BSDF. With a medium, each segment of the path is attenuated
/// and gets its volume gather points (drawn from `medium`'s stream); `spec` draws the
/// branch choices, only where a chain needs one. Each gather point goes to `emit`, in a
/// fixed order.
#[allow(clippy::too_many_arguments)]
fn trace_camera_ray(
    scene: &Scene,
    vis: &dyn Visibility,
    ray: &Ray,
    weight: f32,
    le: &mut Rgb,
    mut medium: Option<(&Medium, &mut Rng)>,
    spec: &mut Rng,
    splits: u32,
    emit: &mut impl FnMut(GatherPoint),
) {
    let eps = scene.ray_epsilon();
    let mut current = Some(Branch {
        ray: *ray,
        throughput: Rgb::ONE,
        depth: 0,
        splits,
    });
    let mut pending: Vec<Branch> = Vec::new();
    while let Some(b) = current.take().or_else(|| pending.pop()) {
        let ray = &b.ray;
        let hit = vis.intersect(ray);
        // The segment's transmittance through the medium, and its extent in it.
        let mut tr = 1.0;
        let mut segment = None;
        if let Some((m, _)) = &medium {
            let t_hit = hit.map_or(f32::INFINITY, |h| h.t);
            let dir_len = ray.dir.length();
            let (t0, len) = match m.clip(ray.origin, ray.dir, ray.tnear, t_hit) {
                Some((t0, t1)) => (t0, (t1 - t0).max(0.0) * dir_len),
                None => (0.0, 0.0),
            };
            let tau = m.sigma_t * len;
            if tau > 0.0 {
                tr = (-tau).exp();
            }
            segment = Some((t0, len, tau, dir_len));
        }
        let seen = b.throughput * tr;
        match hit {
            None => {
                // An escaping ray sees the environment.
                if let Some(env) = &scene.environment() {
                    *le += env.eval(ray.dir.normalize()) * seen;
                }
            }
            Some(hit) => {
                if let Some(s) = scene.surface_at(&hit, ray.time) {
                    let wo = -ray.dir.normalize();
                    let front = s.ng.dot(wo) > 0.0;
                    let e = scene.emitter_of()[hit.prim as usize];
                    if let Some(em) = scene.emitters().get(e as usize) {
                        if front || em.two_sided {
                            *le += scene.emitted(em, hit.u, hit.v) * seen;
                        }
                    }
                    match s.specular {
                        Some(sp) if b.depth < crate::scene::specular::MAX_DEPTH => {
                            let split = b.splits > 0 && sp.branches();
                            let choose = (!split && sp.branches()).then(|| spec.next_f32());
                            let lobes = sp.scatter(-wo, s.ns, s.ng, choose, Transport::Radiance);
                            for lobe in lobes.into_iter().flatten() {
                                pending.push(Branch {
                                    ray: lobe.ray_from(s.position, s.ng, eps, ray.time),
                                    throughput: seen * lobe.weight,
                                    depth: b.depth + 1,
                                    splits: b.splits - u32::from(split),
                                });
                            }
                        }
                        // A chain too long ends dark.
                        Some(_) => {}
                        None => {
                            let side = if front { 1.0 } else { -1.0 };
                            let mut bsdf = s.bsdf;
                            if b.throughput != Rgb::ONE {
                                bsdf.kd *= b.throughput;
                                bsdf.ks *= b.throughput;
                            }
                            let g = GatherPoint {
                                position: s.position,
                                normal: s.ns * side,
                                ng: s.ng * side,
                                wo,
                                bsdf,
                                weight: weight * tr,
                                time: ray.time,
                            };
                            if g.weight > 0.0 {
                                emit(g);
                            }
                        }
                    }
                }
            }
        }
        // The segment's volume gather points.
        let (Some((m, rng)), Some((t0, len, tau, dir_len))) = (medium.as_mut(), segment) else {
            continue;
        };
        if m.sigma_s <= 0.0 || tau <= 0.0 {
            continue;
        }
        // 1 − T without cancellation for thin media.
        let absorbed = -(-tau).exp_m1();
        let k = m.samples.max(1);
        let w = weight * m.sigma_s * absorbed / (m.sigma_t * k as f32);
        let wo = -ray.dir / dir_len;
        let start = ray.at(t0);
        let mut phase = GatherPoint::PHASE;
        if b.throughput != Rgb::ONE {
            phase.kd *= b.throughput;
        }
        for j in 0..k {
            let u = (j as f32 + rng.next_f32()) / k as f32;
            let s = -(-u * absorbed).ln_1p() / m.sigma_t;
            if !(s.is_finite() && s <= len) {
                continue;
            }
            let mut g = GatherPoint::volume(start - wo * s, wo, w, ray.time);
            g.bsdf = phase;
            emit(g);
        }
    }
}

impl GatherBuffer {
    /// The gather points of the listed pixels as a `len × 1` buffer (benchmarks evaluate
    /// an expensive reference on a sample of pixels this way).
    pub fn subset(&self, pixels: &[usize]) -> GatherBuffer {
        let mut out = GatherBuffer {
            width: pixels.len(),
            height: 1,
            spp: self.spp,
            points: Vec::new(),
            pixel_start: vec![0],
            emitted: Vec::with_capacity(pixels.len()),
        };
        for &p in pixels {
            out.points.extend_from_slice(self.pixel_points(p));
            out.pixel_start.push(out.points.len() as u32);
            out.emitted.push(self.emitted[p]);
        }
        out
    }
}
