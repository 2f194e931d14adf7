//! The pbrt-v4 `Shape` and `AreaLightSource` directives ("File Format: Shapes"):
//! `trianglemesh`, `plymesh`, `bilinearmesh` (each patch split into two triangles), and
//! `sphere` and `disk` tessellated ([`crate::scene::import::shapes`], which also places
//! them and states the orientation rule).

use super::{Parser, MAX_SHAPES, PBRT_SHAPES};
use crate::math::Rgb;
use crate::scene::import::params::{excerpt, Params};
use crate::scene::import::shapes::{check, disk, unit_disk, unit_sphere};
use crate::scene::import::{AreaLight, At, Geometry, Shape};
use crate::scene::ply::PlyMesh;
use crate::util::error::{Error, Result};
use glam::{DMat4, DVec3, Vec2, Vec3};
use std::path::Path;
use std::sync::Arc;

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

/// The `AreaLightSource` and `Shape` directives.
impl Parser {
    /// `AreaLightSource`: the emission of the shapes that follow.
    pub(super) fn area_light(&mut self, ty: &str, ps: &Params, at: &At) -> Result<()> {
        self.imp.known_type(at, "area light", ty, &["diffuse"])?;
        if ty != "diffuse" {
            self.imp.approx(
                at,
                format!("area light {} unsupported: shape not emissive", excerpt(ty)),
            );
            self.imp.state.area = None;
            return Ok(());
        }
        let l = self.imp.spectrum_or(ps, "L", Rgb::ONE, at)?;
        let scale = ps.float_or("scale", 1.0);
        let power = ps.float("power").filter(|&p| p > 0.0);
        if ps.string("filename").is_some() {
            self.imp.approx(at, "area light image ignored");
        }
        let radiance = l * scale as f32;
        if !crate::util::limits::emission_ok(radiance, crate::util::limits::MAX_EMISSION)
            || !power.is_none_or(f64::is_finite)
        {
            return Err(Error::input(
                &at.0,
                Some(at.1),
                format!(
                    "AreaLightSource: L × scale {} {}",
                    radiance,
                    crate::util::limits::emission_rule(crate::util::limits::MAX_EMISSION)
                ),
            ));
        }
        let two_sided = ps.bool_or("twosided", false);
        self.imp
            .report_unused(ps, at, "AreaLightSource \"diffuse\"")?;
        self.imp.state.area = Some(AreaLight {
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
        let mut shape_ctm = self.imp.state.ctm;
        let geometry = match ty {
            "trianglemesh" | "bilinearmesh" | "loopsubdiv" => {
                if ty == "loopsubdiv" {
                    self.imp
                        .approx(at, "loopsubdiv rendered as its control mesh");
                    ps.ignore("levels");
                }
                // The mesh's arrays, about half its parameters' (f32 and u32 for f64), are
                // built while the parameters are held.
                let (name, bytes) = (format!("{ty} and its parameters"), ps.bytes());
                self.imp
                    .reserve_parse(&name, bytes.saturating_add(bytes / 2), &at.0)?;
                let m = inline_mesh(ps, ty == "bilinearmesh", at)?;
                self.imp.held = self.imp.held.saturating_add(m.bytes());
                by_normals = ty != "loopsubdiv" && m.normals.is_some();
                Geometry::Mesh(Arc::new(m))
            }
            "plymesh" => {
                let Some(f) = ps.string("filename") else {
                    // A misspelt parameter is what the user needs to hear of first.
                    for k in ["displacement", "edgelength", "alpha", "emissionfilename"] {
                        ps.ignore(k);
                    }
                    self.imp.report_unused(ps, at, "shape \"plymesh\"")?;
                    return Err(Error::input(
                        &at.0,
                        Some(at.1),
                        "shape \"plymesh\" needs \"string filename\"",
                    ));
                };
                let path = at.0.parent().unwrap_or(Path::new(".")).join(f);
                if let Err(r) = crate::util::input::regular_file(&path) {
                    return Err(Error::input(
                        &at.0,
                        Some(at.1),
                        format!("plymesh: mesh file '{}': {r}", path.display()),
                    ));
                }
                if self.imp.float_texture_given(ps, "displacement", at)? {
                    self.imp.approx(at, "plymesh displacement ignored");
                }
                if ps.get("edgelength", &["float"]).is_some() {
                    self.imp.approx(at, "plymesh edgelength ignored");
                }
                by_normals = true;
                Geometry::Ply(path)
            }
            "sphere" => {
                let r = ps.float_or("radius", 1.0);
                // Each looked up (a short-circuit would leave the others unused).
                let partial = [ps.float("zmin"), ps.float("zmax"), ps.float("phimax")];
                if partial.iter().any(Option::is_some) {
                    self.imp.approx(at, "partial sphere rendered whole");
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
                    self.imp.approx(at, "partial disk rendered whole");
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
                self.imp.known_type(at, "shape", other, PBRT_SHAPES)?;
                self.imp.warn(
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
        if self.imp.float_texture_given(ps, "alpha", at)? {
            self.imp.approx(at, "shape alpha ignored");
        }
        if ps.get("emissionfilename", &["string"]).is_some() {
            self.imp.approx(at, "shape emissionfilename ignored");
        }
        self.imp
            .report_unused(ps, at, &format!("shape {}", excerpt(ty)))?;
        let Some(material) = self.imp.state.material else {
            // `interface`: a medium boundary that pbrt does not render either.
            return Ok(());
        };
        let shape = Shape {
            geometry,
            ctm: shape_ctm,
            reverse: self.imp.state.reverse,
            by_normals,
            material,
            area: self.imp.state.area,
            at: at.clone(),
        };
        if self.object.is_some() && shape.area.is_some() {
            self.imp.approx(at, "area light inside an object instance");
        }
        match &mut self.object {
            Some((_, list)) => list.push(shape),
            None => {
                if self.imp.shapes.len() >= MAX_SHAPES {
                    return Err(Error::input(
                        &at.0,
                        Some(at.1),
                        format!("more than {MAX_SHAPES} shapes"),
                    ));
                }
                self.reserve_shapes(shape.cost(), at)?;
                self.imp.shapes.push(shape)
            }
        }
        Ok(())
    }
}
