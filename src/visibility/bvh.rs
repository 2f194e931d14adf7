//! Pure-Rust backend: an obvhs compressed wide BVH8 (CWBVH) built with
//! `build_cwbvh_from_tris` and `BvhBuildParams::medium_build()`, traversed with obvhs's
//! `traverse!` macro and our own triangle test.
//!
//! Why not obvhs's ray/triangle helpers as they are (deliberate deviations):
//! * `RtTriangle::intersect_embree` returns `t·|det|`, not `t`, and obvhs's `Triangle::intersect`
//!   accepts `t == tmin`; we need `tnear < t <= tfar` with Embree barycentrics, so the
//!   triangle test here is our own Möller–Trumbore (the f32 twin of `brute.rs`'s f64 one), run
//!   on the caller's ray (non-normalised `dir`, `t` in units of `dir`), both faces.
//! * The node test clamps the entry distance to `1e-4` (obvhs `cwbvh::node::EPSILON`) and
//!   obvhs's `safe_inverse` turns direction components below `f32::EPSILON` into `±8.4e6`.
//!   For the *node* test only, we therefore use a normalised direction (so the clamp is a
//!   distance in scene units), move the origin back by `NODE_SHIFT` (so nothing between
//!   the origin and `1e-4` is culled) and compute the inverse direction ourselves (tiny
//!   components become `±1e20`, signed like obvhs's `< 0.0` octant test). Nodes are only
//!   culled conservatively; hits are decided by the exact triangle test.
//!
//! Primitive ids from the traversal index `CwBvh::primitive_indices`; triangles are stored in
//! that order (one cache line each) with their original index alongside.
//!
//! Moving geometry ([`super::TimeSteps`]): the BVH is built (`build_cwbvh`) over each
//! triangle's box swept across all time steps, which contains the triangle at every time
//! (a linear interpolation stays in the hull of the steps' vertices); the leaf test then
//! intersects the triangle exactly as interpolated at the ray's time ([`super::motion`]).
//! Boxes are looser than Embree's per-segment motion BVH, so rays visit more leaves; the
//! hits are the same.

use super::{motion, Geometry, Hit, Ray, Visibility};
use glam::{UVec2, Vec3A};
use obvhs::cwbvh::{
    builder::{build_cwbvh, build_cwbvh_from_tris},
    CwBvh,
};
use obvhs::{aabb::Aabb, ray::Ray as ObRay, triangle::Triangle, BvhBuildParams};
use std::time::Duration;

/// How far (scene units) the node-test ray starts behind the real origin; must exceed obvhs's
/// node entry clamp of `1e-4`.
const NODE_SHIFT: f32 = 2e-4;

/// One triangle as its first vertex and two edges, in BVH leaf order.
#[derive(Clone, Copy, Debug)]
struct Tri {
    v0: Vec3A,
    e1: Vec3A,
    e2: Vec3A,
}

/// obvhs CWBVH over the scene's triangles.
pub struct BvhVisibility {
    /// `None` for an empty scene.
    bvh: Option<CwBvh>,
    /// Triangles in `bvh.primitive_indices` order.
    tris: Vec<Tri>,
    /// Original triangle index of each entry of `tris`.
    prim: Vec<u32>,
    /// Moving scenes: time steps (1 when static) and the corners of each triangle at each
    /// step, step-major, in `tris` order (empty when static).
    steps: usize,
    moving: Vec<[Vec3A; 3]>,
}

impl BvhVisibility {
    /// Builds the BVH (obvhs's parallel build). Degenerate triangles are kept: they get a
    /// flat box and the triangle test never reports them (zero determinant).
    pub fn new(geom: Geometry<'_>) -> Self {
        let p = |i: u32| Vec3A::from(geom.positions[i as usize]);
        let triangles: Vec<Triangle> = geom
            .indices
            .iter()
            .map(|&[a, b, c]| Triangle {
                v0: p(a),
                v1: p(b),
                v2: p(c),
            })
            .collect();
        if triangles.is_empty() {
            return BvhVisibility {
                bvh: None,
                tris: Vec::new(),
                prim: Vec::new(),
                steps: 1,
                moving: Vec::new(),
            };
        }
        let bvh = match geom.motion {
            None => build_cwbvh_from_tris(
                &triangles,
                BvhBuildParams::medium_build(),
                &mut Duration::default(),
            ),
            Some(ts) => {
                // Boxes swept over every time step.
                let boxes: Vec<Aabb> = geom
                    .indices
                    .iter()
                    .map(|tri| {
                        let mut b = Aabb::INVALID;
                        for k in 0..ts.steps {
                            for &v in tri {
                                b.extend(Vec3A::from(ts.at_step(k, v)));
                            }
                        }
                        b
                    })
                    .collect();
                build_cwbvh(
                    &boxes,
                    BvhBuildParams::medium_build(),
                    &mut Duration::default(),
                )
            }
        };
        let (steps, moving) = match geom.motion {
            None => (1, Vec::new()),
            Some(ts) => (
                ts.steps,
                (0..ts.steps)
                    .flat_map(|k| {
                        bvh.primitive_indices.iter().map(move |&i| {
                            geom.indices[i as usize].map(|v| Vec3A::from(ts.at_step(k, v)))
                        })
                    })
                    .collect(),
            ),
        };
        let tris = bvh
            .primitive_indices
            .iter()
            .map(|&i| {
                let t = &triangles[i as usize];
                Tri {
                    v0: t.v0,
                    e1: t.v1 - t.v0,
                    e2: t.v2 - t.v0,
                }
            })
            .collect();
        let prim = bvh.primitive_indices.clone();
        BvhVisibility {
            bvh: Some(bvh),
            tris,
            prim,
            steps,
            moving,
        }
    }

    /// The triangle in leaf slot `slot` at time `time`: the stored one when static, else
    /// its corners interpolated between the two steps around `time`.
    #[inline(always)]
    fn tri_at(&self, slot: usize, time: f32) -> Tri {
        if self.moving.is_empty() {
            return self.tris[slot];
        }
        let n = self.tris.len();
        let (k, f) = motion::interval(self.steps, time);
        let (a, b) = (&self.moving[k * n + slot], &self.moving[(k + 1) * n + slot]);
        let lerp = |j: usize| a[j] * (1.0 - f) + b[j] * f;
        let v0 = lerp(0);
        Tri {
            v0,
            e1: lerp(1) - v0,
            e2: lerp(2) - v0,
        }
    }

    /// Möller–Trumbore in f32: `(t, u, v)` when the ray's line meets the triangle (both
    /// faces); the caller checks the `t` interval.
    #[inline(always)]
    fn hit_tri(tri: &Tri, o: Vec3A, d: Vec3A) -> Option<(f32, f32, f32)> {
        let pv = d.cross(tri.e2);
        let det = tri.e1.dot(pv);
        if det == 0.0 {
            return None;
        }
        let inv = 1.0 / det;
        let tv = o - tri.v0;
        let u = tv.dot(pv) * inv;
        // NaN fails both tests.
        if !(0.0..=1.0).contains(&u) {
            return None;
        }
        let qv = tv.cross(tri.e1);
        let v = d.dot(qv) * inv;
        if !(v >= 0.0 && u + v <= 1.0) {
            return None;
        }
        Some((tri.e2.dot(qv) * inv, u, v))
    }

    /// The ray used for node tests (see the module doc), and the factor `L = |dir|` that
    /// converts the caller's `t` into its distance units. `None` if `dir` has no length
    /// representable in f32.
    #[inline]
    fn node_ray(ray: &Ray) -> Option<(ObRay, f32)> {
        let d = Vec3A::from(ray.dir);
        let m = d.abs().max_element();
        let dm = d / m;
        let lm = dm.length();
        let len = lm * m;
        if !(len.is_finite() && len > 0.0) {
            return None;
        }
        // `+ 0.0` turns -0.0 into +0.0 so the sign matches obvhs's `< 0.0` octant test.
        let dn = dm / lm + Vec3A::ZERO;
        let inv = |c: f32| {
            if c.abs() >= 1e-20 {
                1.0 / c
            } else if c < 0.0 {
                -1e20
            } else {
                1e20
            }
        };
        let origin = Vec3A::from(ray.origin) - dn * NODE_SHIFT;
        let tmax = ray.tfar * len * (1.0 + 1e-6) + 2.0 * NODE_SHIFT;
        Some((
            ObRay {
                origin,
                direction: dn,
                inv_direction: Vec3A::new(inv(dn.x), inv(dn.y), inv(dn.z)),
                tmin: 0.0,
                tmax,
            },
            len,
        ))
    }

    fn occluded_one(&self, bvh: &CwBvh, ray: &Ray) -> bool {
        if !ray.is_valid() {
            return false;
        }
        let Some((node_ray, _)) = Self::node_ray(ray) else {
            return false;
        };
        let (o, d) = (Vec3A::from(ray.origin), Vec3A::from(ray.dir));
        let mut state = bvh.new_traversal(node_ray.direction);
        let mut node;
        let mut hit = false;
        'outer: {
            obvhs::traverse!(
                bvh,
                node,
                state,
                node.intersect_ray(&node_ray, state.oct_inv4),
                {
                    let tri = self.tri_at(state.primitive_id as usize, ray.time);
                    if let Some((t, _, _)) = Self::hit_tri(&tri, o, d) {
                        if t > ray.tnear && t <= ray.tfar {
                            hit = true;
                            break 'outer;
                        }
                    }
                }
            );
        }
        hit
    }
}

impl Visibility for BvhVisibility {
    fn occluded_batch(&self, rays: &[Ray], out: &mut [bool]) {
        super::count_shadow_rays(rays.len());
        assert_eq!(rays.len(), out.len(), "occluded_batch: length mismatch");
        let Some(bvh) = &self.bvh else {
            out.fill(false);
            return;
        };
        for (ray, o) in rays.iter().zip(out.iter_mut()) {
            *o = self.occluded_one(bvh, ray);
        }
    }

    fn intersect(&self, ray: &Ray) -> Option<Hit> {
        let bvh = self.bvh.as_ref()?;
        if !ray.is_valid() {
            return None;
        }
        let (mut node_ray, len) = Self::node_ray(ray)?;
        let (o, d) = (Vec3A::from(ray.origin), Vec3A::from(ray.dir));
        let mut best: Option<(f32, u32, f32, f32)> = None;
        let mut tfar = ray.tfar;
        let mut state = bvh.new_traversal(node_ray.direction);
        let mut node;
        obvhs::traverse!(
            bvh,
            node,
            state,
            node.intersect_ray(&node_ray, state.oct_inv4),
            {
                let slot = state.primitive_id;
                let tri = self.tri_at(slot as usize, ray.time);
                if let Some((t, u, v)) = Self::hit_tri(&tri, o, d) {
                    // Strictly closer than the best so far (first found wins ties).
                    let closer = best.is_none_or(|b| t < b.0);
                    if t > ray.tnear && t <= tfar && closer {
                        best = Some((t, slot, u, v));
                        tfar = t;
                        node_ray.tmax = t * len * (1.0 + 1e-6) + 2.0 * NODE_SHIFT;
                    }
                }
            }
        );
        best.map(|(t, slot, u, v)| Hit {
            t,
            prim: self.prim[slot as usize],
            u,
            v,
        })
    }

    fn name(&self) -> &'static str {
        "bvh"
    }
}
