//! pbrt-v4 shapes as triangles ("File Format: Shapes"): `trianglemesh`, `plymesh`,
//! `bilinearmesh` (each patch split into two triangles), and `sphere` and `disk`
//! tessellated; and their placement into the scene's mesh data. Also the `Shape` and
//! `AreaLightSource` directives that make them.
//!
//! Orientation follows pbrt-v4: a triangle's normal is that of its winding, turned to the
//! side of the shading normals when the mesh has them, else flipped when
//! `ReverseOrientation` is set xor the object-to-world transform changes handedness. An
//! area light emits on that side; the scene's emitters emit on the winding side, so
//! triangles are rewound where the two differ.

use super::lexer::{excerpt, Params};
use super::{AreaLight, At, Geometry, Importer, Shape, MAX_SHAPES, PBRT_SHAPES};
use crate::error::{Error, Result};
use crate::math::Rgb;
use crate::scene::obj::TriShading;
use crate::scene::ply::PlyMesh;
use glam::{DMat4, DVec3, Vec2, Vec3};
use std::f64::consts::TAU;
use std::path::Path;
use std::sync::Arc;

/// Segments around a tessellated sphere or disk (and half as many rings on a sphere).
const SEGMENTS: usize = 64;

/// Checks a vertex-indexed mesh: indices within the vertices, per-vertex arrays complete.
fn check(mesh: &PlyMesh, what: &str, at: &At) -> Result<()> {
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

fn vec3s(v: &[f64]) -> Vec<Vec3> {
    v.chunks_exact(3)
        .map(|c| Vec3::new(c[0] as f32, c[1] as f32, c[2] as f32))
        .collect()
}

fn indices(v: &[f64], at: &At, what: &str) -> Result<Vec<u32>> {
    v.iter()
        .map(|&i| {
            (i >= 0.0 && i.fract() == 0.0 && i < f64::from(u32::MAX))
                .then_some(i as u32)
                .ok_or_else(|| Error::input(&at.0, Some(at.1), format!("{what}: bad index {i}")))
        })
        .collect()
}

/// `trianglemesh` (and `bilinearmesh` when `bilinear`) from its parameters.
pub fn inline_mesh(ps: &Params, bilinear: bool, at: &At) -> Result<PlyMesh> {
    let what = if bilinear {
        "bilinearmesh"
    } else {
        "trianglemesh"
    };
    let p = ps
        .nums("P", &["point3", "point"])
        .ok_or_else(|| Error::input(&at.0, Some(at.1), format!("{what} needs \"point3 P\"")))?;
    if p.len() % 3 != 0 {
        return Err(Error::input(
            &at.0,
            Some(at.1),
            format!("{what}: P needs triples"),
        ));
    }
    let positions = vec3s(p);
    let per = if bilinear { 4 } else { 3 };
    let idx = match ps.nums("indices", &["integer"]) {
        Some(v) => indices(v, at, what)?,
        None if positions.len() == per => (0..per as u32).collect(),
        None => {
            return Err(Error::input(
                &at.0,
                Some(at.1),
                format!("{what} needs \"integer indices\""),
            ))
        }
    };
    if idx.len() % per != 0 {
        return Err(Error::input(
            &at.0,
            Some(at.1),
            format!("{what}: indices come in groups of {per}"),
        ));
    }
    let triangles = if bilinear {
        // Patch vertices p00, p10, p01, p11.
        idx.chunks_exact(4)
            .flat_map(|q| [[q[0], q[1], q[3]], [q[0], q[3], q[2]]])
            .collect()
    } else {
        idx.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect()
    };
    let normals = ps.nums("N", &["normal", "normal3"]).map(vec3s);
    let uvs = ps.nums("uv", &["point2", "float"]).map(|v| {
        v.chunks_exact(2)
            .map(|c| Vec2::new(c[0] as f32, c[1] as f32))
            .collect()
    });
    for k in ["S", "faceIndices", "emissionfilename", "alpha"] {
        ps.ignore(k);
    }
    let mesh = PlyMesh {
        positions,
        normals,
        uvs,
        triangles,
    };
    check(&mesh, what, at)?;
    Ok(mesh)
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
            if !crate::limits::position_ok(w) {
                return Err(Error::input(
                    &s.at.0,
                    Some(s.at.1),
                    format!(
                        "vertex {k} is ({}, {}, {}) after the transform, which {}",
                        w.x,
                        w.y,
                        w.z,
                        crate::limits::position_rule()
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

/// The `AreaLightSource` and `Shape` directives.
impl Importer {
    /// `AreaLightSource`: the emission of the shapes that follow.
    pub(super) fn area_light(&mut self, ty: &str, ps: &Params, at: &At) -> Result<()> {
        self.known_type(at, "area light", ty, &["diffuse"])?;
        if ty != "diffuse" {
            self.approx(
                at,
                format!("area light {} unsupported: shape not emissive", excerpt(ty)),
            );
            self.state.area = None;
            return Ok(());
        }
        let l = self.spectrum_or(ps, "L", Rgb::ONE, at)?;
        let scale = ps.float_or("scale", 1.0);
        let power = ps.float("power").filter(|&p| p > 0.0);
        if ps.string("filename").is_some() {
            self.approx(at, "area light image ignored");
        }
        let radiance = l * scale as f32;
        if !crate::limits::emission_ok(radiance, crate::limits::MAX_EMISSION)
            || !power.is_none_or(f64::is_finite)
        {
            return Err(Error::input(
                &at.0,
                Some(at.1),
                format!(
                    "AreaLightSource: L × scale {} {}",
                    radiance,
                    crate::limits::emission_rule(crate::limits::MAX_EMISSION)
                ),
            ));
        }
        let two_sided = ps.bool_or("twosided", false);
        self.report_unused(ps, at, "AreaLightSource \"diffuse\"")?;
        self.state.area = Some(AreaLight {
            radiance,
            power,
            two_sided,
        });
        Ok(())
    }

    /// `Shape`: its geometry, placed by the current transform, with the current material
    /// and area light.
    pub(super) fn shape(&mut self, ty: &str, ps: &Params, at: &At) -> Result<()> {
        let mut by_normals = false;
        let mut shape_ctm = self.state.ctm;
        let geometry = match ty {
            "trianglemesh" | "bilinearmesh" | "loopsubdiv" => {
                if ty == "loopsubdiv" {
                    self.approx(at, "loopsubdiv rendered as its control mesh");
                    ps.ignore("levels");
                }
                // The mesh's arrays, about half its parameters' (f32 and u32 for f64), are
                // built while the parameters are held.
                let (name, bytes) = (format!("{ty} and its parameters"), ps.bytes());
                self.reserve_parse(&name, bytes.saturating_add(bytes / 2), &at.0)?;
                let m = inline_mesh(ps, ty == "bilinearmesh", at)?;
                self.held = self.held.saturating_add(m.bytes());
                by_normals = ty != "loopsubdiv" && m.normals.is_some();
                Geometry::Mesh(Arc::new(m))
            }
            "plymesh" => {
                let Some(f) = ps.string("filename") else {
                    // A misspelt parameter is what the user needs to hear of first.
                    for k in ["displacement", "edgelength", "alpha", "emissionfilename"] {
                        ps.ignore(k);
                    }
                    self.report_unused(ps, at, "shape \"plymesh\"")?;
                    return Err(Error::input(
                        &at.0,
                        Some(at.1),
                        "shape \"plymesh\" needs \"string filename\"",
                    ));
                };
                let path = at.0.parent().unwrap_or(Path::new(".")).join(f);
                if let Err(r) = crate::input::regular_file(&path) {
                    return Err(Error::input(
                        &at.0,
                        Some(at.1),
                        format!("plymesh: mesh file '{}': {r}", path.display()),
                    ));
                }
                if self.float_texture_given(ps, "displacement", at)? {
                    self.approx(at, "plymesh displacement ignored");
                }
                if ps.get("edgelength", &["float"]).is_some() {
                    self.approx(at, "plymesh edgelength ignored");
                }
                by_normals = true;
                Geometry::Ply(path)
            }
            "sphere" => {
                let r = ps.float_or("radius", 1.0);
                // Each looked up (a short-circuit would leave the others unused).
                let partial = [ps.float("zmin"), ps.float("zmax"), ps.float("phimax")];
                if partial.iter().any(Option::is_some) {
                    self.approx(at, "partial sphere rendered whole");
                }
                if !(r.is_finite() && r > 0.0) {
                    return Err(Error::input(
                        &at.0,
                        Some(at.1),
                        "sphere: radius must be finite and > 0",
                    ));
                }
                shape_ctm *= DMat4::from_scale(DVec3::splat(r));
                Geometry::Mesh(unit_sphere())
            }
            "disk" => {
                let (h, r, ri) = (
                    ps.float_or("height", 0.0),
                    ps.float_or("radius", 1.0),
                    ps.float_or("innerradius", 0.0),
                );
                if ps.float("phimax").is_some() {
                    self.approx(at, "partial disk rendered whole");
                }
                if !(h.is_finite()
                    && r.is_finite()
                    && ri.is_finite()
                    && r > 0.0
                    && (0.0..r).contains(&ri))
                {
                    return Err(Error::input(
                        &at.0,
                        Some(at.1),
                        "disk: need 0 <= innerradius < radius, all finite",
                    ));
                }
                if ri == 0.0 {
                    shape_ctm = shape_ctm
                        * DMat4::from_translation(DVec3::new(0.0, 0.0, h))
                        * DMat4::from_scale(DVec3::splat(r));
                    Geometry::Mesh(unit_disk())
                } else {
                    Geometry::Mesh(Arc::new(disk(h, r, ri)))
                }
            }
            other => {
                self.known_type(at, "shape", other, PBRT_SHAPES)?;
                self.warn(
                    at,
                    at.1,
                    format!("shape {} unsupported: skipped", excerpt(other)),
                );
                for p in &ps.list {
                    ps.ignore(&p.name);
                }
                return Ok(());
            }
        };
        if self.float_texture_given(ps, "alpha", at)? {
            self.approx(at, "shape alpha ignored");
        }
        if ps.get("emissionfilename", &["string"]).is_some() {
            self.approx(at, "shape emissionfilename ignored");
        }
        self.report_unused(ps, at, &format!("shape {}", excerpt(ty)))?;
        let Some(material) = self.state.material else {
            // `interface`: a medium boundary that pbrt does not render either.
            return Ok(());
        };
        let shape = Shape {
            geometry,
            ctm: shape_ctm,
            reverse: self.state.reverse,
            by_normals,
            material,
            area: self.state.area,
            at: at.clone(),
        };
        if self.object.is_some() && shape.area.is_some() {
            self.approx(at, "area light inside an object instance");
        }
        match &mut self.object {
            Some((_, list)) => list.push(shape),
            None => {
                if self.shapes.len() >= MAX_SHAPES {
                    return Err(Error::input(
                        &at.0,
                        Some(at.1),
                        format!("more than {MAX_SHAPES} shapes"),
                    ));
                }
                self.reserve_shapes(shape.cost(), at)?;
                self.shapes.push(shape)
            }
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
