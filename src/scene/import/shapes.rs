//! Shapes as the scene's triangles: the tessellated `sphere` and `disk` of pbrt-v4 (which
//! Mitsuba's `sphere` and `disk` share), the check of a vertex-indexed mesh, and the
//! placement of a shape instance into the scene's mesh data.
//!
//! Orientation follows pbrt-v4: a triangle's normal is that of its winding, turned to the
//! side of the shading normals when the mesh has them, else flipped when
//! `ReverseOrientation` is set xor the object-to-world transform changes handedness. An
//! area light emits on that side; the scene's emitters emit on the winding side, so
//! triangles are rewound where the two differ.

use super::{At, Importer};
use crate::scene::obj::TriShading;
use crate::scene::ply::PlyMesh;
use crate::util::error::{Error, Result};
use glam::{DMat4, DVec3, Vec2, Vec3};
use std::f64::consts::TAU;
use std::sync::Arc;

/// Segments around a tessellated sphere or disk (and half as many rings on a sphere).
const SEGMENTS: usize = 64;

/// Checks a vertex-indexed mesh: indices within the vertices, per-vertex arrays complete.
pub(crate) fn check(mesh: &PlyMesh, what: &str, at: &At) -> Result<()> {
    let n = mesh.positions.len();
    let bad = |msg: String| Error::input(&at.0, Some(at.1), format!("{what}: {msg}"));
    if mesh.triangles.iter().flatten().any(|&i| i as usize >= n) {
        return Err(bad(format!("an index is beyond the {n} vertices")));
    }
    if mesh.normals.as_ref().is_some_and(|v| v.len() != n) {
        return Err(bad("\"normal N\" needs one normal per vertex".into()));
    }
    if mesh.uvs.as_ref().is_some_and(|v| v.len() != n) {
        return Err(bad("\"point2 uv\" needs one pair per vertex".into()));
    }
    if !mesh.positions.iter().all(|p| p.is_finite()) {
        return Err(bad("a vertex is not finite".into()));
    }
    Ok(())
}

/// A `sphere` of `radius` about the origin, outward normals, `SEGMENTS × SEGMENTS/2`.
pub fn sphere(radius: f64) -> PlyMesh {
    let rings = SEGMENTS / 2;
    let mut m = PlyMesh::default();
    let mut normals = Vec::new();
    for r in 0..=rings {
        let theta = std::f64::consts::PI * r as f64 / rings as f64;
        for s in 0..=SEGMENTS {
            let phi = TAU * s as f64 / SEGMENTS as f64;
            let n = DVec3::new(
                theta.sin() * phi.cos(),
                theta.sin() * phi.sin(),
                theta.cos(),
            );
            m.positions.push((n * radius).as_vec3());
            normals.push(n.as_vec3());
        }
    }
    let row = SEGMENTS as u32 + 1;
    for r in 0..rings as u32 {
        for s in 0..SEGMENTS as u32 {
            let (a, b) = (r * row + s, (r + 1) * row + s);
            // Counter-clockwise seen from outside.
            m.triangles.push([a, b, b + 1]);
            m.triangles.push([a, b + 1, a + 1]);
        }
    }
    m.normals = Some(normals);
    m
}

/// The unit sphere ([`sphere`] of radius 1), tessellated once and shared by every
/// `sphere` shape, whose radius is put into its transform: a uniform scale keeps the
/// winding and, normalised, the normals.
pub fn unit_sphere() -> Arc<PlyMesh> {
    static UNIT: std::sync::OnceLock<Arc<PlyMesh>> = std::sync::OnceLock::new();
    UNIT.get_or_init(|| Arc::new(sphere(1.0))).clone()
}

/// The unit disk ([`disk`] at height 0, radius 1, no hole), shared like [`unit_sphere`].
pub fn unit_disk() -> Arc<PlyMesh> {
    static UNIT: std::sync::OnceLock<Arc<PlyMesh>> = std::sync::OnceLock::new();
    UNIT.get_or_init(|| Arc::new(disk(0.0, 1.0, 0.0))).clone()
}

/// A `disk` at `z = height` facing `+z`, between `inner` and `radius`.
pub fn disk(height: f64, radius: f64, inner: f64) -> PlyMesh {
    let mut m = PlyMesh::default();
    for s in 0..SEGMENTS {
        let phi = TAU * s as f64 / SEGMENTS as f64;
        let (c, si) = (phi.cos(), phi.sin());
        m.positions
            .push(DVec3::new(radius * c, radius * si, height).as_vec3());
        m.positions
            .push(DVec3::new(inner * c, inner * si, height).as_vec3());
    }
    let n = SEGMENTS as u32;
    for s in 0..n {
        let t = (s + 1) % n;
        let (o0, i0, o1, i1) = (2 * s, 2 * s + 1, 2 * t, 2 * t + 1);
        m.triangles.push([i0, o0, o1]);
        if inner > 0.0 {
            m.triangles.push([i0, o1, i1]);
        }
    }
    m.normals = Some(vec![Vec3::Z; m.positions.len()]);
    m
}

/// One shape instance to place: its mesh, object-to-world transform, orientation rule,
/// material and emission.
pub struct Placed<'a> {
    pub mesh: &'a PlyMesh,
    pub ctm: DMat4,
    /// `ReverseOrientation` was in effect.
    pub reverse: bool,
    /// The mesh's shading normals decide its side (`trianglemesh`/`plymesh` with normals).
    pub by_normals: bool,
    pub material: u32,
    pub at: &'a At,
}

impl Importer {
    /// Appends a placed shape's triangles to the scene's mesh data.
    pub(crate) fn place(&mut self, s: &Placed<'_>) -> Result<()> {
        let data = &mut self.data;
        let first = data.positions.len();
        if first + s.mesh.positions.len() > u32::MAX as usize / 2 {
            return Err(Error::input(
                &s.at.0,
                Some(s.at.1),
                "scene has too many vertices",
            ));
        }
        for (k, p) in s.mesh.positions.iter().enumerate() {
            let w = s.ctm.transform_point3(p.as_dvec3()).as_vec3();
            if !crate::util::limits::position_ok(w) {
                return Err(Error::input(
                    &s.at.0,
                    Some(s.at.1),
                    format!(
                        "vertex {k} is ({}, {}, {}) after the transform, which {}",
                        w.x,
                        w.y,
                        w.z,
                        crate::util::limits::position_rule()
                    ),
                ));
            }
            data.positions.push(w);
        }
        let normal_matrix = s.ctm.inverse().transpose();
        let normals: Option<Vec<Vec3>> = s.mesh.normals.as_ref().map(|ns| {
            ns.iter()
                .map(|n| {
                    normal_matrix
                        .transform_vector3(n.as_dvec3())
                        .as_vec3()
                        .try_normalize()
                        .unwrap_or(Vec3::ZERO)
                })
                .collect()
        });
        let flip = s.reverse ^ (s.ctm.determinant() < 0.0);
        let uv = |i: u32| {
            s.mesh.uvs.as_ref().map_or(Vec2::ZERO, |u| {
                let t = u[i as usize];
                if t.is_finite() {
                    t
                } else {
                    Vec2::ZERO
                }
            })
        };
        for &[a, b, c] in &s.mesh.triangles {
            let pos = |i: u32| data.positions[first + i as usize];
            let winding = (pos(b) - pos(a)).cross(pos(c) - pos(a));
            let ns = normals
                .as_ref()
                .map(|n| [n[a as usize], n[b as usize], n[c as usize]]);
            let rewind = match (s.by_normals, ns) {
                (true, Some([na, nb, nc])) => winding.dot(na + nb + nc) < 0.0,
                _ => flip,
            };
            let [a, b, c] = if rewind { [a, c, b] } else { [a, b, c] };
            let off = first as u32;
            data.indices.push([off + a, off + b, off + c]);
            let ns = normals
                .as_ref()
                .map(|n| [n[a as usize], n[b as usize], n[c as usize]]);
            data.shading.push(TriShading {
                material: s.material,
                normals: ns.filter(|n| n.iter().all(|v| *v != Vec3::ZERO)),
                uvs: [uv(a), uv(b), uv(c)],
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tessellations_face_outward_and_up() {
        let s = sphere(2.0);
        for t in &s.triangles {
            let [a, b, c] = t.map(|i| s.positions[i as usize]);
            let n = (b - a).cross(c - a);
            if n.length() > 1e-6 {
                assert!(n.dot(a + b + c) > 0.0);
            }
        }
        let d = disk(1.0, 1.0, 0.0);
        for t in &d.triangles {
            let [a, b, c] = t.map(|i| d.positions[i as usize]);
            assert!((b - a).cross(c - a).z > 0.0);
        }
    }
}
