//! An independent reference: a unidirectional path tracer with next-event estimation over
//! the same scene, lights and visibility, but none of the VPL machinery (no light paths,
//! no VPL set, no clustering). It checks the many-light pipeline end to end where no
//! external reference exists (the breakfast room with sun and sky).
//!
//! To match what instant radiosity simulates, the first camera vertex uses the full BSDF
//! (Lambert + normalised Phong) and later vertices reflect diffusely only (VPL light paths
//! bounce through the diffuse lobe); light is gathered by next-event estimation at vertices
//! `0..=max_bounces` (`[vpl] max_bounces` indirect bounces), one light per vertex chosen by
//! power (area emitters `π·L·A`, point lights `4π·I`, spot lights `I·2π∫falloff`, directional lights and the
//! environment through the scene's disc `πR²`). Emitters hit by later vertices are not
//! counted (next-event estimation only), so nothing is counted twice. Unclamped.
//! One shadow ray per vertex, traced singly: this is a reference tool, not a solver.
//! Specular surfaces: paths pass through them, choosing one branch by its Fresnel
//! probability, with no next-event estimation at them; as with VPLs, light focused by
//! glass or mirrors onto a surface (a caustic) is not counted, since shadow rays are
//! blocked by glass and emitters hit by later vertices are not counted.
//! Motion blur: each path has one uniform shutter time, shared by all its rays; emitters
//! are sampled where they are at shutter open (moving emitters are not handled).

use crate::film::Film;
use crate::gather::{self, GatherPoint};
use crate::light::shading::ShadeCtx;
use crate::light::{DirectionalVpl, OmniVpl, OrientedVpl};
use crate::math::{
    cosine_hemisphere, keyed_rng, luminance, uniform_triangle, Basis, Distribution1D, Rgb,
};
use crate::scene::specular::Transport;
use crate::scene::{Bsdf, Scene};
use crate::visibility::{Ray, Visibility};
use glam::DVec3;
use rayon::prelude::*;
use std::f32::consts::PI;

/// Random-number domain of the path tracer's streams.
const DOMAIN: u64 = 7;

#[derive(Clone, Copy)]
enum Light {
    Area(u32),
    Point(u32),
    Directional(u32),
    Environment,
    Spot(u32),
}

struct Lights {
    list: Vec<Light>,
    select: Distribution1D,
}

fn lights(scene: &Scene) -> Lights {
    let r2 = (0.5 * scene.bounds().diagonal().length()).powi(2);
    let mut list = Vec::new();
    let mut w = Vec::new();
    for (i, e) in scene.emitters().iter().enumerate() {
        list.push(Light::Area(i as u32));
        w.push(f64::from(luminance(e.power())));
    }
    for (i, l) in scene.point_lights().iter().enumerate() {
        list.push(Light::Point(i as u32));
        w.push(f64::from(luminance(l.intensity) * 4.0 * PI));
    }
    for (i, l) in scene.directional.iter().enumerate() {
        list.push(Light::Directional(i as u32));
        w.push(f64::from(luminance(l.irradiance) * PI * r2));
    }
    for (i, l) in scene.spot_lights().iter().enumerate() {
        list.push(Light::Spot(i as u32));
        w.push(f64::from(luminance(l.power())));
    }
    if let Some(env) = &scene.environment() {
        list.push(Light::Environment);
        w.push(f64::from(luminance(env.integral()) * PI * r2));
    }
    Lights {
        select: Distribution1D::new(&w),
        list,
    }
}

/// Next-event estimate at `ctx`: one light by power, with visibility.
fn next_event(
    scene: &Scene,
    vis: &dyn Visibility,
    ls: &Lights,
    ctx: &ShadeCtx,
    rng: &mut crate::math::Rng,
) -> Rgb {
    let Some((k, p)) = ls.select.sample(rng.next_f32()) else {
        return Rgb::ZERO;
    };
    let p = p as f32;
    let (c, ray) = match ls.list[k] {
        Light::Area(e) => {
            let em = &scene.emitters()[e as usize];
            let [p0, p1, p2] = scene.triangle(em.triangle);
            let (b1, b2) = uniform_triangle(rng.next2());
            let y = p0 * (1.0 - b1 - b2) + p1 * b1 + p2 * b2;
            let l = OrientedVpl {
                position: y,
                normal: em.normal_towards(ctx.gp.position - y),
                intensity: scene.emitted(em, b1, b2) * (em.area / p),
            };
            (ctx.oriented(&l), ctx.segment_to(y))
        }
        Light::Point(i) => {
            let pl = &scene.point_lights()[i as usize];
            let l = OmniVpl {
                position: pl.position,
                intensity: pl.intensity / p,
            };
            (ctx.omni(&l), ctx.segment_to(pl.position))
        }
        Light::Directional(i) => {
            let d = &scene.directional[i as usize];
            let l = DirectionalVpl {
                direction: d.direction,
                irradiance: d.irradiance / p,
            };
            (ctx.directional(&l), Some(ctx.ray_towards(d.direction)))
        }
        Light::Spot(i) => {
            let sl = &scene.spot_lights()[i as usize];
            let mut l = crate::light::spot::towards(sl, ctx.gp.position);
            l.intensity /= p;
            (ctx.omni(&l), ctx.segment_to(sl.position))
        }
        Light::Environment => {
            let Some(env) = &scene.environment() else {
                return Rgb::ZERO;
            };
            let Some((w, l, pdf)) = env.sample(rng.next2(), rng.next2()) else {
                return Rgb::ZERO;
            };
            let d = DirectionalVpl {
                direction: -w,
                irradiance: l / (pdf * p),
            };
            (ctx.directional(&d), Some(ctx.ray_towards(-w)))
        }
    };
    if c.max_element() <= 0.0 || !c.is_finite() {
        return Rgb::ZERO;
    }
    match ray {
        Some(r) if vis.occluded(&r) => Rgb::ZERO,
        _ => c,
    }
}

/// One path's radiance from gather point `gp` (the camera's first hit).
fn trace_path(
    scene: &Scene,
    vis: &dyn Visibility,
    ls: &Lights,
    gp: GatherPoint,
    rng: &mut crate::math::Rng,
) -> Rgb {
    let eps = scene.ray_epsilon();
    let mut gp = gp;
    let mut beta = Rgb::ONE;
    let mut out = Rgb::ZERO;
    for vertex in 0..=scene.vpl.max_bounces {
        let ctx = ShadeCtx::new(gp, eps, None);
        out += beta * next_event(scene, vis, ls, &ctx, rng);
        if vertex == scene.vpl.max_bounces {
            break;
        }
        // Cosine-weighted continuation: f·cos/pdf = π·f.
        let wi = Basis::from_normal(gp.normal).to_world(cosine_hemisphere(rng.next2()));
        if wi.dot(gp.ng) <= 0.0 {
            break;
        }
        beta *= gp.bsdf.eval(gp.wo, wi, gp.normal) * PI;
        // Russian roulette after two bounces.
        if vertex >= 2 {
            let q = beta.max_element().min(0.95);
            if q <= 0.0 || rng.next_f32() >= q {
                break;
            }
            beta /= q;
        }
        let mut ray = Ray {
            origin: gp.position + gp.ng * eps,
            tnear: 0.0,
            dir: wi,
            tfar: f32::INFINITY,
            time: gp.time,
        };
        // Through specular surfaces (one branch by its Fresnel probability), as the VPL
        // light paths pass through them.
        let mut depth = 0;
        let s = loop {
            let Some(hit) = vis.intersect(&ray) else {
                break None;
            };
            let Some(s) = scene.surface_at(&hit, gp.time) else {
                break None;
            };
            let Some(sp) = s.specular else {
                break Some(s);
            };
            depth += 1;
            if depth > crate::scene::specular::MAX_DEPTH {
                break None;
            }
            let u = || rng.next_f32();
            let Some(lobe) = sp.sample(ray.dir, s.ns, s.ng, u, Transport::Radiance) else {
                break None;
            };
            beta *= lobe.weight;
            ray = lobe.ray_from(s.position, s.ng, eps, gp.time);
        };
        let Some(s) = s else {
            break;
        };
        let wi = ray.dir;
        let wo = -wi;
        let side = if s.ng.dot(wo) > 0.0 { 1.0 } else { -1.0 };
        gp = GatherPoint {
            position: s.position,
            normal: s.ns * side,
            ng: s.ng * side,
            wo,
            // Later vertices reflect diffusely, like the VPL light paths.
            bsdf: Bsdf {
                kd: s.bsdf.kd,
                ks: Rgb::ZERO,
                ns: 0.0,
            },
            weight: 1.0,
            time: gp.time,
        };
    }
    out
}

/// Path-traces the scene's camera with `spp` samples per pixel (keyed by `seed`, so the
/// image is the same for any thread count); `progress` is called with finished rows.
pub fn path_trace(
    scene: &Scene,
    vis: &dyn Visibility,
    spp: usize,
    seed: u64,
    progress: &(dyn Fn(u64) + Sync),
) -> Film {
    let cam = &scene.camera;
    let (w, h) = (cam.width, cam.height);
    let ls = lights(scene);
    let rows: Vec<Vec<glam::Vec3>> = (0..h)
        .into_par_iter()
        .map(|y| {
            let row = (0..w)
                .map(|x| {
                    let mut sum = DVec3::ZERO;
                    for s in 0..spp {
                        let mut rng = keyed_rng(seed, DOMAIN, ((y * w + x) * spp + s) as u64);
                        let [jx, jy] = rng.next2();
                        let mut ray = cam.ray(x as f32 + jx, y as f32 + jy);
                        if scene.has_motion() {
                            // Motion blur: one uniform shutter time per path (drawn only
                            // when the scene moves, so static images are unchanged).
                            ray = ray.at_time(rng.next_f32());
                        }
                        let mut le = Rgb::ZERO;
                        let mut c = Rgb::ZERO;
                        if let Some(gp) =
                            gather::shade_primary(scene, vis, &ray, 1.0, &mut le, &mut rng)
                        {
                            c = trace_path(scene, vis, &ls, gp, &mut rng);
                        }
                        sum += (le + c).as_dvec3();
                    }
                    (sum / spp.max(1) as f64).as_vec3()
                })
                .collect();
            progress(1);
            row
        })
        .collect();
    let mut film = Film::new(w, h);
    for (y, row) in rows.into_iter().enumerate() {
        film.pixels[y * w..(y + 1) * w].copy_from_slice(&row);
    }
    film
}
