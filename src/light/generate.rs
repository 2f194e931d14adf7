//! Instant radiosity (Keller 1997, "Instant Radiosity", SIGGRAPH): light paths from the
//! emitters deposit a VPL at the emitter and at every diffuse bounce.
//!
//! * Emitters are chosen in proportion to their power (luminance): area triangles
//!   (`π·L·A`), point lights (`4π·I`) and directional lights (`E·πR²` through the disc of
//!   the scene's bounding sphere, radius `R`).
//! * An area emitter deposits an oriented VPL at a uniform point of the chosen triangle
//!   with intensity `L·A / p_select` (per path; every VPL is divided by the number of
//!   paths at the end), so the expected total power is the emitted power.
//! * Point and directional lights are represented exactly by one omni / directional VPL
//!   each; their light paths only deposit the indirect VPLs (they are chosen as path
//!   sources only when `max_bounces >= 1`).
//! * Spot lights' direct light is evaluated exactly per gather point
//!   ([`super::spot`]); as path sources (power `I·2π∫falloff`) they start paths in a
//!   direction uniform in the outer cone, carrying `I·falloff/pdf`.
//! * An environment light becomes `env_count` directional VPLs: directions `ω_k` drawn
//!   from the map's importance distribution ([`super::environment`]) at the points of a
//!   Hammersley set (so the directions are stratified), each with irradiance
//!   `L(ω_k) / (p(ω_k) · N)`: the sum over them is the Monte Carlo estimate of
//!   `∫ L f cos dω`. As a path source (power `πR² ∫L dω` through the scene's disc) it
//!   starts paths at a direction from the same distribution.
//! * At bounce `b` (1..=max_bounces) the path carrying flux `Φ` hits a surface with
//!   diffuse albedo `ρ` and deposits an oriented VPL of intensity `ρ·Φ/π` facing the side
//!   the light came from; it continues cosine-distributed with Russian roulette
//!   (survival `q = min(1, max ρ)`, `Φ ← Φ·ρ/q`). Deliberate deviation: light paths
//!   reflect through the diffuse lobe only; glossy (`Ks`) interreflection is not carried
//!   by VPLs, as in the Lightcuts paper's indirect VPLs.
//! * A perfectly specular surface ([`crate::scene::specular`]) deposits nothing and
//!   counts no bounce: the path reflects or refracts (one branch, chosen by its Fresnel
//!   probability from the path's stream), `Φ ← Φ·F/p`, for at most `MAX_DEPTH` specular
//!   bounces, so light through glass and off mirrors arrives as VPLs beyond them.
//! * In a medium ([`crate::scene::medium`]; Raab et al. 2006) each flight samples a
//!   free-flight distance with density `σt·e^{−σt·s}` inside the medium (stream
//!   `(seed, MEDIUM_LIGHT, i)`, so a path that never scatters draws the same
//!   `LIGHT_PATH` numbers as without a medium). A collision before the surface hit is a
//!   bounce: it deposits an omni VPL of intensity `α·Φ/(4π)` (albedo `α = σs/σt`;
//!   isotropic phase function) and continues in a uniform direction with Russian
//!   roulette (survival `α`, `Φ` unchanged). A flight that reaches the surface does so with
//!   probability `T`, so surface VPLs are attenuated in expectation. With the importance
//!   distribution, medium VPLs are always kept (the rejection weighs oriented ones).
//! * Path `i` draws from the keyed stream `(seed, LIGHT_PATH, i)`; paths are traced in
//!   parallel chunks and appended in path order until the VPL target is reached, so the
//!   set is identical for any thread count.

use super::{importance, DirectionalVpl, LightSet, OmniVpl, OrientedVpl};
use crate::math::{
    cosine_hemisphere, domain, keyed_rng, luminance, uniform_sphere, uniform_triangle, Basis,
    Distribution1D,
};
use crate::scene::specular::Transport;
use crate::scene::{Scene, VplDistribution};
use crate::visibility::{Ray, Visibility};
use rayon::prelude::*;
use std::f32::consts::PI;
use std::time::Instant;

/// Counts reported after generation.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct GenerateStats {
    pub paths: u64,
    /// VPLs on emitters (oriented) plus the exact omni/directional ones.
    pub direct: usize,
    /// VPLs deposited at bounces (surface and medium).
    pub indirect: usize,
    /// Of `indirect`, the omni VPLs deposited at scattering events in a medium.
    pub medium: usize,
    pub time_s: f64,
    /// True when the path budget ran out before the target count was reached (a scene
    /// whose light paths escape or hit nothing).
    pub truncated: bool,
    /// `importance` distribution only: candidate VPLs weighed, and how many were kept.
    pub candidates: u64,
    pub accepted: u64,
}

impl GenerateStats {
    /// The stats of a set loaded from a file in `time_s` seconds (its path depths are
    /// unknown: every VPL counts as direct only when it is exact).
    pub fn loaded(set: &LightSet, time_s: f64) -> GenerateStats {
        GenerateStats {
            paths: set.paths,
            direct: set.omni.len() + set.directional.len(),
            time_s,
            ..Default::default()
        }
    }

    /// Accepted / candidates (1 for the uniform distribution).
    pub fn acceptance_rate(&self) -> f64 {
        if self.candidates == 0 {
            1.0
        } else {
            self.accepted as f64 / self.candidates as f64
        }
    }
}

#[derive(Clone, Copy)]
enum Source {
    Area(u32),
    Point(u32),
    Directional(u32),
    Environment,
    Spot(u32),
}

/// Radical inverse of `i` in base 2 (van der Corput), for Hammersley points.
fn radical_inverse2(i: u32) -> f32 {
    (i.reverse_bits() as f64 / 4_294_967_296.0) as f32
}

/// The environment's directional VPLs (see the module docs): Hammersley points in the
/// map's sampling domain, remapped continuously into each texel and turned by a keyed
/// random shift, so the set depends on the seed only.
pub fn environment_vpls(env: &super::environment::Environment, seed: u64) -> Vec<DirectionalVpl> {
    let n = env.vpl_count;
    let mut rng = keyed_rng(seed, domain::ENVIRONMENT, 0);
    let shift = rng.next2();
    let mut out = Vec::with_capacity(n);
    for k in 0..n {
        let u = [
            ((k as f32 + 0.5) / n as f32 + shift[0]).fract(),
            (radical_inverse2(k as u32) + shift[1]).fract(),
        ];
        let Some((w, l, pdf)) = env.sample_stratified(u) else {
            break;
        };
        if pdf <= 0.0 || l.max_element() <= 0.0 {
            continue;
        }
        out.push(DirectionalVpl {
            direction: -w,
            irradiance: l / (pdf * n as f32),
        });
    }
    out
}

const CHUNK: u64 = 16_384;

/// Generates the scene's VPLs (see the module docs).
pub fn generate(scene: &Scene, vis: &dyn Visibility) -> (LightSet, GenerateStats) {
    let target = scene.vpl.count;
    // A budget that only scenes whose light paths almost all escape ever exhaust.
    let max_paths = 64 * target as u64 + 65_536;
    generate_with(scene, vis, target, max_paths)
}

/// Traces exactly `paths` light paths (no VPL target): for tests and for callers that
/// fix the path count.
pub fn generate_paths(
    scene: &Scene,
    vis: &dyn Visibility,
    paths: u64,
) -> (LightSet, GenerateStats) {
    generate_with(scene, vis, usize::MAX, paths)
}

fn generate_with(
    scene: &Scene,
    vis: &dyn Visibility,
    target: usize,
    max_paths: u64,
) -> (LightSet, GenerateStats) {
    let t0 = Instant::now();
    let cfg = scene.vpl;
    let mut set = LightSet {
        omni: scene
            .point_lights()
            .iter()
            .map(|l| OmniVpl {
                position: l.position,
                intensity: l.intensity,
            })
            .collect(),
        directional: scene
            .directional
            .iter()
            .map(|l| DirectionalVpl {
                direction: l.direction,
                irradiance: l.irradiance,
            })
            .collect(),
        ..Default::default()
    };
    if let Some(env) = &scene.environment() {
        set.directional.extend(environment_vpls(env, cfg.seed));
    }
    let exact = set.omni.len() + set.directional.len();
    let exact_omni = set.omni.len();

    // Path sources and their selection weights (luminance of power).
    let radius = 0.5 * scene.bounds().diagonal().length();
    let mut sources = Vec::new();
    let mut weights = Vec::new();
    for (i, e) in scene.emitters().iter().enumerate() {
        sources.push(Source::Area(i as u32));
        weights.push(f64::from(luminance(e.power())));
    }
    if cfg.max_bounces >= 1 {
        for (i, l) in scene.point_lights().iter().enumerate() {
            sources.push(Source::Point(i as u32));
            weights.push(f64::from(luminance(l.intensity)) * 4.0 * std::f64::consts::PI);
        }
        for (i, l) in scene.directional.iter().enumerate() {
            sources.push(Source::Directional(i as u32));
            weights.push(
                f64::from(luminance(l.irradiance))
                    * std::f64::consts::PI
                    * f64::from(radius).powi(2),
            );
        }
    }
    if cfg.max_bounces >= 1 {
        for (i, l) in scene.spot_lights().iter().enumerate() {
            sources.push(Source::Spot(i as u32));
            weights.push(f64::from(luminance(l.power())));
        }
        if let Some(env) = &scene.environment() {
            sources.push(Source::Environment);
            weights.push(
                f64::from(luminance(env.integral()))
                    * std::f64::consts::PI
                    * f64::from(radius).powi(2),
            );
        }
    }
    let select = Distribution1D::new(&weights);
    let mut stats = GenerateStats::default();
    if target == 0 || max_paths == 0 || select.is_empty() || radius <= 0.0 {
        stats.direct = exact;
        stats.time_s = t0.elapsed().as_secs_f64();
        return (set, stats);
    }

    let tracer = PathTracer {
        scene,
        vis,
        sources: &sources,
        select: &select,
        radius,
    };
    let (paths, deposited) = tracer.run(&mut set, &mut stats, target, max_paths);
    stats.truncated = target != usize::MAX && deposited < target;
    let inv = 1.0 / paths as f32;
    for v in &mut set.oriented {
        v.intensity *= inv;
    }
    // Medium VPLs follow the exact point lights.
    for v in &mut set.omni[exact_omni..] {
        v.intensity *= inv;
    }
    set.paths = paths;
    stats.paths = paths;
    stats.direct += exact;
    stats.time_s = t0.elapsed().as_secs_f64();
    (set, stats)
}

/// A VPL a light path deposits: on a surface (oriented) or in a medium (omni).
#[derive(Clone, Copy)]
enum Deposit {
    Surface(OrientedVpl),
    Medium(OmniVpl),
}

struct PathTracer<'a> {
    scene: &'a Scene,
    vis: &'a dyn Visibility,
    sources: &'a [Source],
    select: &'a Distribution1D,
    radius: f32,
}

impl PathTracer<'_> {
    /// Appends paths in order until `target` VPLs or `max_paths` paths; returns both counts.
    fn run(
        &self,
        set: &mut LightSet,
        stats: &mut GenerateStats,
        target: usize,
        max_paths: u64,
    ) -> (u64, usize) {
        let mut paths = 0u64;
        let mut deposited = 0usize;
        let importance = self.scene.vpl.distribution == VplDistribution::Importance;
        let probes = if importance {
            importance::probes(
                self.scene,
                self.vis,
                importance::PROBES,
                self.scene.vpl.seed,
            )
        } else {
            Vec::new()
        };
        let mut rejection = importance::Rejection::new(self.scene.vpl.seed);
        while deposited < target && paths < max_paths {
            let end = (paths + CHUNK).min(max_paths);
            let chunk: Vec<Vec<(Deposit, bool)>> = (paths..end)
                .into_par_iter()
                .map(|i| self.trace(i))
                .collect();
            // Importance: the contribution of every candidate of the chunk, in path order.
            let phis = if importance {
                let flat: Vec<OrientedVpl> = chunk
                    .iter()
                    .flatten()
                    .filter_map(|c| match c.0 {
                        Deposit::Surface(v) => Some(v),
                        Deposit::Medium(_) => None,
                    })
                    .collect();
                let phis = importance::contributions(&flat, &probes, self.vis);
                if rejection.target.is_none() && !phis.is_empty() {
                    let mean = phis.iter().map(|&p| f64::from(p)).sum::<f64>() / phis.len() as f64;
                    rejection.target = Some(mean as f32);
                }
                phis
            } else {
                Vec::new()
            };
            let mut next_phi = phis.into_iter();
            for path in chunk {
                paths += 1;
                for (deposit, is_direct) in path {
                    let mut vpl = match deposit {
                        Deposit::Surface(v) => v,
                        Deposit::Medium(v) => {
                            set.omni.push(v);
                            stats.indirect += 1;
                            stats.medium += 1;
                            deposited += 1;
                            continue;
                        }
                    };
                    if importance {
                        let phi = next_phi.next().unwrap_or(0.0);
                        match rejection.decide(phi) {
                            Some(p) => vpl.intensity /= p,
                            None => continue,
                        }
                    }
                    set.oriented.push(vpl);
                    if is_direct {
                        stats.direct += 1;
                    } else {
                        stats.indirect += 1;
                    }
                    deposited += 1;
                }
                if deposited >= target {
                    break;
                }
            }
            if deposited >= target {
                break;
            }
        }
        stats.candidates = rejection.candidates;
        stats.accepted = rejection.accepted;
        (paths, deposited)
    }

    /// Traces light path `i`; VPL intensities are per path (not yet divided by N).
    fn trace(&self, i: u64) -> Vec<(Deposit, bool)> {
        let scene = self.scene;
        let max_bounces = scene.vpl.max_bounces;
        let mut rng = keyed_rng(scene.vpl.seed, domain::LIGHT_PATH, i);
        let mut out = Vec::with_capacity(1 + max_bounces.min(8) as usize);
        let Some((k, p_sel)) = self.select.sample(rng.next_f32()) else {
            return out;
        };
        let p_sel = p_sel as f32;
        let eps = scene.ray_epsilon();
        // Start of the path: origin, direction and flux Φ (W) it carries.
        let (mut ray, mut flux) = match self.sources[k] {
            Source::Area(e) => {
                let em = &scene.emitters()[e as usize];
                let [p0, p1, p2] = scene.triangle(em.triangle);
                let (b1, b2) = uniform_triangle(rng.next2());
                // Textured emitters: a sub-triangle in proportion to its power, then a
                // uniform point in it (area pdf = pmf · k² / A).
                let (b1, b2, area_over_pdf) = match em.table {
                    None => (b1, b2, em.area),
                    Some(t) => {
                        let table = &scene.emitter_tables()[t as usize];
                        let Some((cell, pmf)) = table.dist.sample(rng.next_f32()) else {
                            return out;
                        };
                        let [c0, c1, c2] = table.cells[cell];
                        let w0 = 1.0 - b1 - b2;
                        let bb1 = c0.0 * w0 + c1.0 * b1 + c2.0 * b2;
                        let bb2 = c0.1 * w0 + c1.1 * b1 + c2.1 * b2;
                        let cells = table.cells.len() as f32;
                        (bb1, bb2, em.area / (pmf as f32 * cells))
                    }
                };
                let y = p0 * (1.0 - b1 - b2) + p1 * b1 + p2 * b2;
                // A two-sided emitter: even paths leave its front, odd ones its back
                // (each side with probability 1/2, drawing nothing).
                let (normal, sides) = match (em.two_sided, i % 2) {
                    (false, _) => (em.normal, 1.0),
                    (true, 0) => (em.normal, 2.0),
                    (true, _) => (-em.normal, 2.0),
                };
                let intensity = scene.emitted(em, b1, b2) * (area_over_pdf * sides / p_sel);
                out.push((
                    Deposit::Surface(OrientedVpl {
                        position: y,
                        normal,
                        intensity,
                    }),
                    true,
                ));
                if max_bounces == 0 {
                    return out;
                }
                let dir = Basis::from_normal(normal).to_world(cosine_hemisphere(rng.next2()));
                (offset_ray(y, normal, dir, eps), intensity * PI)
            }
            Source::Point(l) => {
                let pl = &scene.point_lights()[l as usize];
                let dir = uniform_sphere(rng.next2());
                let ray = Ray {
                    origin: pl.position,
                    tnear: 0.0,
                    dir,
                    tfar: f32::INFINITY,
                    time: 0.0,
                };
                (ray, pl.intensity * (4.0 * PI / p_sel))
            }
            Source::Directional(l) => {
                let dl = &scene.directional[l as usize];
                let frame = Basis::from_normal(dl.direction);
                let d = crate::math::concentric_disk(rng.next2()) * self.radius;
                let origin = scene.bounds().center() - dl.direction * (2.0 * self.radius)
                    + frame.s * d.x
                    + frame.t * d.y;
                let ray = Ray {
                    origin,
                    tnear: 0.0,
                    dir: dl.direction,
                    tfar: f32::INFINITY,
                    time: 0.0,
                };
                (
                    ray,
                    dl.irradiance * (PI * self.radius * self.radius / p_sel),
                )
            }
            Source::Spot(l) => {
                // A direction uniform in the outer cone (pdf 1 / 2π(1 − cos_outer)).
                let sl = &scene.spot_lights()[l as usize];
                let [u0, u1] = rng.next2();
                let cos = 1.0 - u0 * (1.0 - sl.cos_outer);
                let sin = (1.0 - cos * cos).max(0.0).sqrt();
                let phi = 2.0 * PI * u1;
                let local = glam::Vec3::new(sin * phi.cos(), sin * phi.sin(), cos);
                let dir = Basis::from_normal(sl.direction).to_world(local);
                let pdf = 1.0 / (2.0 * PI * (1.0 - sl.cos_outer)).max(1e-12);
                let ray = Ray {
                    origin: sl.position,
                    tnear: 0.0,
                    dir,
                    tfar: f32::INFINITY,
                    time: 0.0,
                };
                (ray, sl.intensity * (sl.falloff(cos) / (pdf * p_sel)))
            }
            Source::Environment => {
                let Some(env) = &scene.environment() else {
                    return out;
                };
                let Some((w, l, pdf)) = env.sample(rng.next2(), rng.next2()) else {
                    return out;
                };
                let dir = -w;
                let frame = Basis::from_normal(dir);
                let d = crate::math::concentric_disk(rng.next2()) * self.radius;
                let origin = scene.bounds().center()
                    + w * (2.0 * self.radius)
                    + frame.s * d.x
                    + frame.t * d.y;
                let ray = Ray {
                    origin,
                    tnear: 0.0,
                    dir,
                    tfar: f32::INFINITY,
                    time: 0.0,
                };
                (ray, l * (PI * self.radius * self.radius / (pdf * p_sel)))
            }
        };
        let mut mrng = scene
            .medium
            .map(|_| keyed_rng(scene.vpl.seed, domain::MEDIUM_LIGHT, i));
        // Specular bounces taken so far: they deposit nothing and count no bounce.
        let mut specular = 0;
        let mut bounce = 0;
        while bounce < max_bounces {
            bounce += 1;
            let hit = self.vis.intersect(&ray);
            if let (Some(m), Some(mr)) = (&scene.medium, mrng.as_mut()) {
                let t_hit = hit.map_or(f32::INFINITY, |h| h.t);
                if let Some(t) = m.sample_flight(ray.origin, ray.dir, t_hit, mr.next_f32()) {
                    // A collision in the medium: scatter (probability α) or absorb.
                    let alpha = m.albedo();
                    let p = ray.at(t);
                    let intensity = flux * (alpha / (4.0 * PI));
                    if intensity.max_element() > 0.0 && intensity.is_finite() && p.is_finite() {
                        out.push((
                            Deposit::Medium(OmniVpl {
                                position: p,
                                intensity,
                            }),
                            false,
                        ));
                    }
                    if bounce == max_bounces || alpha <= 0.0 || mr.next_f32() >= alpha {
                        break;
                    }
                    ray = Ray {
                        origin: p,
                        tnear: 0.0,
                        dir: uniform_sphere(mr.next2()),
                        tfar: f32::INFINITY,
                        time: 0.0,
                    };
                    continue;
                }
            }
            let Some(hit) = hit else {
                break;
            };
            let Some(s) = scene.surface(&hit) else { break };
            if let Some(sp) = s.specular {
                // Through a specular surface: one branch by its Fresnel probability.
                specular += 1;
                if specular > crate::scene::specular::MAX_DEPTH {
                    break;
                }
                let u = || rng.next_f32();
                let Some(lobe) = sp.sample(ray.dir, s.ns, s.ng, u, Transport::Flux) else {
                    break;
                };
                flux *= lobe.weight;
                ray = lobe.ray_from(s.position, s.ng, eps, 0.0);
                bounce -= 1;
                continue;
            }
            // Face the side the light arrives from (two-sided BSDFs).
            let side = if s.ng.dot(ray.dir) > 0.0 { -1.0 } else { 1.0 };
            let (ng, ns) = (s.ng * side, s.ns * side);
            let rho = s.bsdf.kd;
            let intensity = flux * rho / PI;
            if intensity.max_element() > 0.0 && intensity.is_finite() {
                out.push((
                    Deposit::Surface(OrientedVpl {
                        position: s.position,
                        normal: ns,
                        intensity,
                    }),
                    false,
                ));
            }
            if bounce == max_bounces {
                break;
            }
            // Russian roulette on the albedo.
            let q = rho.max_element().min(1.0);
            if q <= 0.0 || rng.next_f32() >= q {
                break;
            }
            flux *= rho / q;
            let dir = Basis::from_normal(ns).to_world(cosine_hemisphere(rng.next2()));
            if dir.dot(ng) <= 0.0 {
                break;
            }
            ray = offset_ray(s.position, ng, dir, eps);
        }
        out
    }
}

/// A ray leaving a surface point, nudged off the surface along the normal.
#[inline]
fn offset_ray(p: glam::Vec3, n: glam::Vec3, dir: glam::Vec3, eps: f32) -> Ray {
    Ray {
        origin: p + n * eps,
        tnear: 0.0,
        dir,
        tfar: f32::INFINITY,
        time: 0.0,
    }
}
