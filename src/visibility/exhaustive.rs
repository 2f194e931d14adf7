//! Exhaustive visibility: every ray against every triangle. O(rays × triangles); the
//! independent reference the accelerated backends are tested against on small scenes.
//! Moving geometry: each triangle's vertices are interpolated at the ray's time (in f64)
//! as described in [`super::motion`].

use super::{motion, Geometry, Hit, Ray, Visibility};
use glam::{DVec3, Vec3};

/// One triangle as its first vertex and two edges (Möller–Trumbore form).
#[derive(Clone, Copy, Debug)]
struct Tri {
    v0: Vec3,
    e1: Vec3,
    e2: Vec3,
}

/// Tests every ray against every triangle.
pub struct ExhaustiveVisibility {
    tris: Vec<Tri>,
    /// Moving scenes: `(steps, vertices)`, the triangle's corners at each time step,
    /// step-major (`steps × tris.len()`). Empty `vertices` for a static scene.
    steps: usize,
    moving: Vec<[Vec3; 3]>,
}

impl ExhaustiveVisibility {
    pub fn new(geom: Geometry<'_>) -> Self {
        let p = geom.positions;
        let tris = geom
            .indices
            .iter()
            .map(|&[a, b, c]| {
                let v0 = p[a as usize];
                Tri {
                    v0,
                    e1: p[b as usize] - v0,
                    e2: p[c as usize] - v0,
                }
            })
            .collect();
        let (steps, moving) = match geom.motion {
            None => (1, Vec::new()),
            Some(ts) => (
                ts.steps,
                (0..ts.steps)
                    .flat_map(|k| {
                        geom.indices.iter().map(move |&[a, b, c]| {
                            [ts.at_step(k, a), ts.at_step(k, b), ts.at_step(k, c)]
                        })
                    })
                    .collect(),
            ),
        };
        ExhaustiveVisibility {
            tris,
            steps,
            moving,
        }
    }

    /// Triangle `i` at the ray's time, in f64: `(v0, e1, e2)`.
    #[inline]
    fn tri_at(&self, i: usize, time: f32) -> (DVec3, DVec3, DVec3) {
        if self.moving.is_empty() {
            let t = &self.tris[i];
            return (t.v0.as_dvec3(), t.e1.as_dvec3(), t.e2.as_dvec3());
        }
        let n = self.tris.len();
        let (k, f) = motion::interval(self.steps, time);
        let (a, b) = (&self.moving[k * n + i], &self.moving[(k + 1) * n + i]);
        let f = f64::from(f);
        let lerp = |j: usize| a[j].as_dvec3() * (1.0 - f) + b[j].as_dvec3() * f;
        let v0 = lerp(0);
        (v0, lerp(1) - v0, lerp(2) - v0)
    }

    /// Möller–Trumbore in f64 (slow but robust): `(t, u, v)` when the ray's line meets
    /// the triangle, both faces counted.
    #[inline]
    fn hit_tri(&self, i: usize, ray: &Ray) -> Option<(f32, f32, f32)> {
        let o = ray.origin.as_dvec3();
        let d = ray.dir.as_dvec3();
        let (v0, e1, e2) = self.tri_at(i, ray.time);
        let pv = d.cross(e2);
        let det = e1.dot(pv);
        if det == 0.0 || !det.is_finite() {
            return None;
        }
        let inv = 1.0 / det;
        let tv = o - v0;
        let u = tv.dot(pv) * inv;
        if !(0.0..=1.0).contains(&u) {
            return None;
        }
        let qv = tv.cross(e1);
        let v = d.dot(qv) * inv;
        if v < 0.0 || u + v > 1.0 {
            return None;
        }
        let t = e2.dot(qv) * inv;
        Some((t as f32, u as f32, v as f32))
    }
}

impl Visibility for ExhaustiveVisibility {
    fn occluded_batch(&self, rays: &[Ray], out: &mut [bool]) {
        super::count_shadow_rays(rays.len());
        assert_eq!(rays.len(), out.len(), "occluded_batch: length mismatch");
        for (ray, o) in rays.iter().zip(out.iter_mut()) {
            *o = ray.is_valid()
                && (0..self.tris.len()).any(|i| {
                    matches!(self.hit_tri(i, ray), Some((t, _, _)) if t > ray.tnear && t <= ray.tfar)
                });
        }
    }

    fn intersect(&self, ray: &Ray) -> Option<Hit> {
        if !ray.is_valid() {
            return None;
        }
        let mut best: Option<Hit> = None;
        for i in 0..self.tris.len() {
            if let Some((t, u, v)) = self.hit_tri(i, ray) {
                let limit = best.map_or(ray.tfar, |b| b.t);
                if t > ray.tnear && t <= limit && best.is_none_or(|b| t < b.t) {
                    best = Some(Hit {
                        t,
                        prim: i as u32,
                        u,
                        v,
                    });
                }
            }
        }
        best
    }

    fn name(&self) -> &'static str {
        "exhaustive"
    }
}
