//! Mitsuba shapes ("Plugin reference: Shapes" of the Mitsuba 3 documentation) as the pbrt
//! importer's placed shapes: `obj` (the OBJ reader, its MTL not read), `ply` (the PLY
//! reader), and `rectangle` (`[-1, 1]²` at `z = 0`, facing `+z`), `cube` (`[-1, 1]³`),
//! `sphere` (`center`, `radius`) and `disk` (unit, facing `+z`) tessellated, each through
//! its `to_world`.
//!
//! Which side faces front follows Mitsuba: a mesh's (`obj`, `ply`, `cube`) is its
//! world-space winding, or its vertex normals when it has them; an analytic shape's
//! (`rectangle`, `sphere`, `disk`) is its object-space normal carried by `to_world`.
//! `flip_normals` turns both. An area emitter emits on the front side.

use super::props::{need_type, Props};
use super::{Loader, Object, Src};
use crate::scene::import::shapes::{disk, sphere};
use crate::scene::import::{AreaLight, Geometry, Shape};
use crate::scene::obj::Faceless;
use crate::scene::ply::PlyMesh;
use crate::util::error::{Error, Result};
use glam::{DMat4, DVec3, Vec2, Vec3};
use roxmltree::Node;
use std::sync::Arc;

/// Most shapes in one scene.
const MAX_SHAPES: usize = 10_000_000;

/// `[-1, 1]²` at `z = 0`, counter-clockwise seen from `+z`.
fn rectangle() -> PlyMesh {
    PlyMesh {
        positions: vec![
            Vec3::new(-1.0, -1.0, 0.0),
            Vec3::new(1.0, -1.0, 0.0),
            Vec3::new(1.0, 1.0, 0.0),
            Vec3::new(-1.0, 1.0, 0.0),
        ],
        normals: None,
        uvs: Some(vec![
            Vec2::new(0.0, 0.0),
            Vec2::new(1.0, 0.0),
            Vec2::new(1.0, 1.0),
            Vec2::new(0.0, 1.0),
        ]),
        triangles: vec![[0, 1, 2], [0, 2, 3]],
    }
}

/// `[-1, 1]³`, each face counter-clockwise seen from outside.
fn cube() -> PlyMesh {
    let mut m = PlyMesh::default();
    for axis in 0..3 {
        for sign in [1.0f32, -1.0] {
            let n = Vec3::AXES[axis] * sign;
            let u = Vec3::AXES[(axis + 1) % 3];
            let v = n.cross(u);
            let first = m.positions.len() as u32;
            for (a, b) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
                m.positions.push(n + u * a + v * b);
            }
            m.triangles.push([first, first + 1, first + 2]);
            m.triangles.push([first, first + 2, first + 3]);
        }
    }
    m
}

/// Why the file at `path` is not a PLY file (its first line is not `ply`), or `None`.
/// Checked when the shape is read, so that the error names the shape's line, although
/// the body is read later with the scene's other meshes.
fn not_ply(path: &std::path::Path) -> Result<Option<&'static str>> {
    use std::io::Read;
    let (f, _) = crate::util::input::open(path)?;
    let mut head = Vec::with_capacity(8);
    f.take(8)
        .read_to_end(&mut head)
        .map_err(|e| crate::util::error::Error::input(path, None, format!("cannot read: {e}")))?;
    let first = head.split(|&b| b == b'\n').next().unwrap_or(&[]);
    Ok((first.trim_ascii() != b"ply").then_some("not a PLY file (its first line is not `ply`)"))
}

impl Loader {
    /// A `<shape>`: its geometry, BSDF and area emitter.
    pub(super) fn shape(&mut self, src: &Src, n: Node) -> Result<()> {
        let ty = self
            .attr(src, n, "type")?
            .ok_or_else(|| need_type(src, n))?;
        let at = src.at(n);
        let p = Props::of(self, src, n)?;
        let what = format!("shape \"{ty}\"");
        let to_world = p.transform(self, src, "to_world")?;
        let flip = p.bool_or(self, src, "flip_normals", false)?;
        let face_normals = p.bool_or(self, src, "face_normals", false)?;
        self.register(src, n, Object::Other("shape".into()))?;

        let mut material = None;
        let mut area = None;
        for o in &p.objects {
            match o.tag_name().name() {
                "bsdf" => material = Some(self.bsdf(src, *o)?),
                "ref" => match self.reference(src, *o)? {
                    Object::Bsdf(m) => material = Some(m),
                    Object::Texture(_) => self.stray(src, *o, &what),
                    Object::Other(kind) => {
                        let at = src.at(*o);
                        self.imp
                            .warn(&at, at.1, format!("{what}: ref to a {kind} ignored"));
                    }
                },
                "emitter" => {
                    let ety = self
                        .attr(src, *o, "type")?
                        .ok_or_else(|| need_type(src, *o))?;
                    let ep = Props::of(self, src, *o)?;
                    if ety != "area" {
                        let eat = src.at(*o);
                        self.imp.approx(
                            &eat,
                            format!("emitter {ety:?} on a shape unsupported: skipped"),
                        );
                        ep.ignore(&ep.list.iter().map(|q| q.name.as_str()).collect::<Vec<_>>());
                        continue;
                    }
                    let radiance =
                        self.spectrum_value(src, &ep, "radiance", crate::math::Rgb::ONE)?;
                    self.emission_ok(src, *o, "area emitter radiance", radiance)?;
                    for q in &ep.objects {
                        self.stray(src, *q, "emitter \"area\"");
                    }
                    self.report(src, &ep, "emitter \"area\"");
                    area = Some(AreaLight {
                        radiance,
                        power: None,
                        two_sided: false,
                    });
                }
                _ => self.stray(src, *o, &what),
            }
        }

        // The file as the scene wrote it, and its path.
        let mesh_file = |me: &mut Loader| -> Result<(String, std::path::PathBuf)> {
            let Some(f) = p.string(me, src, "filename")? else {
                return Err(src.error(n, format!("{what}: needs a filename")));
            };
            let path = src.relative(&f);
            if let Err(r) = crate::util::input::regular_file(&path) {
                return Err(src.error(n, format!("{what}: mesh file \"{f}\": {r}")));
            }
            Ok((f, path))
        };
        let (geometry, mesh_rule, has_normals) = match ty.as_str() {
            "obj" => {
                let (f, path) = mesh_file(self)?;
                // What is wrong inside the file names it too, after the shape's line.
                let m = crate::scene::obj::read_geometry(&path).map_err(|e| match e {
                    Error::Input { .. } => src.error(n, format!("{what}: mesh file \"{f}\": {e}")),
                    other => other,
                })?;
                if m.triangles.is_empty() {
                    match crate::scene::obj::faceless_file(&path)? {
                        Faceless::NotObj(why) => {
                            return Err(src.error(n, format!("{what}: mesh file \"{f}\": {why}")))
                        }
                        Faceless::NoFaces { vertices, .. } => self.imp.warn(
                            &at,
                            at.1,
                            format!("{what}: mesh file \"{f}\" has no faces ({vertices} vertices): nothing rendered"),
                        ),
                    }
                }
                self.imp.data.files.push(path);
                let has = m.normals.is_some();
                (Geometry::Mesh(Arc::new(m)), true, has)
            }
            "ply" => {
                let (f, path) = mesh_file(self)?;
                if let Some(why) = not_ply(&path)? {
                    return Err(src.error(n, format!("{what}: mesh file \"{f}\": {why}")));
                }
                if flip || face_normals {
                    // The normals are changed here, so the file is read now.
                    let m = crate::scene::ply::read_for(&path, &at)?;
                    self.imp.data.files.push(path);
                    let has = m.normals.is_some();
                    (Geometry::Mesh(Arc::new(m)), true, has)
                } else {
                    (Geometry::Ply(path), true, true)
                }
            }
            "rectangle" => (Geometry::Mesh(Arc::new(rectangle())), false, false),
            "cube" => (Geometry::Mesh(Arc::new(cube())), true, false),
            "disk" => (Geometry::Mesh(Arc::new(disk(0.0, 1.0, 0.0))), false, false),
            "sphere" => {
                let r = p.float_or(self, src, "radius", 1.0)?;
                let c = p.vec3(self, src, "center")?.unwrap_or(DVec3::ZERO);
                if r <= 0.0 {
                    return Err(src.error(n, "sphere: radius must be > 0"));
                }
                let m = sphere(r);
                let ctm = to_world * DMat4::from_translation(c);
                return self.push_shape(
                    src,
                    n,
                    &p,
                    Geometry::Mesh(Arc::new(m)),
                    ctm,
                    flip,
                    false,
                    material,
                    area,
                );
            }
            other => {
                p.ignore(&p.list.iter().map(|q| q.name.as_str()).collect::<Vec<_>>());
                self.imp
                    .approx(&at, format!("shape {other:?} unsupported: skipped"));
                return Ok(());
            }
        };
        let mut geometry = geometry;
        if let Geometry::Mesh(m) = &geometry {
            if (flip || face_normals) && m.normals.is_some() {
                let mut m = (**m).clone();
                if face_normals {
                    m.normals = None;
                } else if let Some(ns) = &mut m.normals {
                    ns.iter_mut().for_each(|v| *v = -*v);
                }
                geometry = Geometry::Mesh(Arc::new(m));
            }
        }
        let by_normals = has_normals && !face_normals;
        // A mesh's front is its world-space winding: `place` rewinds when the transform
        // changes handedness, which this undoes.
        let reverse = flip ^ (mesh_rule && to_world.determinant() < 0.0);
        self.push_shape(
            src, n, &p, geometry, to_world, reverse, by_normals, material, area,
        )
    }

    #[allow(clippy::too_many_arguments)]
    fn push_shape(
        &mut self,
        src: &Src,
        n: Node,
        p: &Props,
        geometry: Geometry,
        ctm: DMat4,
        reverse: bool,
        by_normals: bool,
        material: Option<Option<u32>>,
        area: Option<AreaLight>,
    ) -> Result<()> {
        let ty = n.attribute("type").unwrap_or("");
        self.report(src, p, &format!("shape {ty:?}"));
        let material = match material {
            Some(Some(m)) => m,
            None => self.default_bsdf(),
            // `null`: invisible, unless it emits.
            Some(None) if area.is_some() => self.black_bsdf(),
            Some(None) => return Ok(()),
        };
        if self.imp.shapes.len() >= MAX_SHAPES {
            return Err(src.error(n, format!("more than {MAX_SHAPES} shapes")));
        }
        self.imp.shapes.push(Shape {
            geometry,
            ctm,
            reverse,
            by_normals,
            material,
            area,
            at: src.at(n),
        });
        Ok(())
    }

    /// A black diffuse material (a `null` bsdf that emits).
    fn black_bsdf(&mut self) -> u32 {
        let mut m = crate::scene::Material::default_named("mitsuba null");
        m.kd = crate::math::Rgb::ZERO;
        self.imp.data.materials.push(m);
        (self.imp.data.materials.len() - 1) as u32
    }
}
