//! The end of an import: the PLY meshes are loaded (in parallel), every shape is placed,
//! the options are resolved against the command line and the [`SceneParts`] are handed to
//! [`Scene::assemble`].
//!
//! * `Film` size (1280 × 720 unless the front end says otherwise) and `Sampler`
//!   `pixelsamples` (16) are the defaults of the image size and spp.
//! * `Integrator` `maxdepth` (5) counts path vertices from the camera: depth 1 is direct
//!   light, so it becomes `maxdepth − 1` light-path bounces of the VPLs.
//! * A medium the camera is in that would fill all of space is bounded by the scene's box
//!   when light comes from infinitely far away (an approximation, reported).
//!
//! `--width`, `--height`, `--spp`, `--bounces`, `--vpls`, `--seed`, `--clamp` and
//! `--distribution` override what the file says, under the same bounds as the TOML path.

use super::camera::resolve;
use super::lights::{emission_checked, to_luminance};
use super::{Geometry, Importer};
use crate::scene::{
    flag_in, Medium, Overrides, Scene, SceneParts, VplDistribution, VplSettings, MAX_SPP,
};
use crate::util::error::{Error, Result};
use rayon::prelude::*;
use std::collections::HashMap;
use std::f64::consts::PI;
use std::path::{Path, PathBuf};
use std::sync::Arc;

impl Importer {
    /// The scene of a front end without media: the textures checked, every shape placed
    /// ([`Importer::place_shapes`]) and the parts assembled ([`Importer::assemble`]).
    pub(crate) fn finish(mut self, path: &Path, ov: &Overrides) -> Result<Scene> {
        self.check_textures()?;
        self.place_shapes(path)?;
        self.assemble(path, ov, None)
    }

    /// Loads the PLY files (in parallel) and places every shape; `path` (the scene file)
    /// is named by a refusal of the whole.
    pub(crate) fn place_shapes(&mut self, path: &Path) -> Result<()> {
        let mut files: Vec<PathBuf> = Vec::new();
        let mut seen = std::collections::HashSet::new();
        for s in &self.shapes {
            if let Geometry::Ply(p) = &s.geometry {
                if seen.insert(p) {
                    files.push(p.clone());
                }
            }
        }
        for f in &files {
            let len = crate::util::input::check(f)?;
            let name = f.file_name().unwrap_or(f.as_os_str()).to_string_lossy();
            // Reading holds the file and the decoded arrays (about as large again).
            self.data
                .memory
                .reserve(format!("mesh {name}"), 0, len.saturating_mul(2), f)?;
        }
        // Errors name the first statement that loads the mesh.
        let first_at: HashMap<&PathBuf, &super::At> = self
            .shapes
            .iter()
            .rev()
            .filter_map(|s| match &s.geometry {
                Geometry::Ply(p) => Some((p, &s.at)),
                Geometry::Mesh(_) => None,
            })
            .collect();
        let loaded: Vec<Result<crate::scene::ply::PlyMesh>> = files
            .par_iter()
            .map(|f| match first_at.get(f) {
                Some(at) => crate::scene::ply::read_for(f, at),
                None => crate::scene::ply::read(f),
            })
            .collect();
        drop(first_at);
        let mut meshes = HashMap::new();
        for (f, m) in files.iter().zip(loaded) {
            meshes.insert(f.clone(), Arc::new(m?));
            self.data.files.push(f.clone());
        }
        let shapes = std::mem::take(&mut self.shapes);
        // Instancing multiplies geometry: what the shapes will hold is checked against
        // memory before any of it is placed (about 100 B per triangle and its vertices,
        // with the acceleration structure).
        let triangles = shapes.iter().fold(0u64, |n, s| {
            let t = match &s.geometry {
                Geometry::Mesh(m) => m.triangles.len(),
                Geometry::Ply(p) => meshes.get(p).map_or(0, |m| m.triangles.len()),
            };
            n.saturating_add(t as u64)
        });
        if triangles > u64::from(u32::MAX / 2) {
            return Err(Error::input(
                path,
                None,
                format!("the scene has {triangles} triangles once instanced, too many"),
            ));
        }
        // The inline meshes are held until every shape is placed.
        let mut peak = self.data.memory.clone();
        peak.add("inline meshes", self.held);
        peak.reserve(
            "instanced geometry",
            0,
            triangles.saturating_mul(super::PLACED_TRIANGLE_BYTES),
            path,
        )?;
        let mut emissive: HashMap<(u32, [u32; 3], bool), u32> = HashMap::new();
        for s in &shapes {
            let mesh = match &s.geometry {
                Geometry::Mesh(m) => m.clone(),
                Geometry::Ply(p) => match meshes.get(p) {
                    Some(m) => m.clone(),
                    None => continue,
                },
            };
            // Vertices are told by the mesh file they came from, inline meshes by the
            // scene file that holds them.
            let source = match &s.geometry {
                Geometry::Ply(p) => p.clone(),
                Geometry::Mesh(_) => s.at.0.clone(),
            };
            self.data
                .mesh_files
                .push((source, self.data.positions.len()));
            let mut material = s.material;
            if let Some(area) = s.area {
                let mut l = area.radiance;
                if let Some(phi) = area.power {
                    let a: f64 = mesh
                        .triangles
                        .iter()
                        .map(|t| {
                            let [a, b, c] = t.map(|i| {
                                s.ctm
                                    .transform_point3(mesh.positions[i as usize].as_dvec3())
                            });
                            0.5 * (b - a).cross(c - a).length()
                        })
                        .sum();
                    // A two-sided light spreads its power over both sides.
                    let sides = if area.two_sided { 2.0 } else { 1.0 };
                    l = to_luminance(l, phi / (PI * sides * a.max(1e-30)), &s.at)?;
                    l = emission_checked("area light L", l, &s.at)?;
                }
                let key = (s.material, l.to_array().map(f32::to_bits), area.two_sided);
                material = match emissive.get(&key) {
                    Some(&m) => m,
                    None => {
                        let mut m = self.data.materials[s.material as usize].clone();
                        m.ke = l;
                        m.ke_two_sided = area.two_sided;
                        m.name = format!("{} (emitting)", m.name);
                        self.data.materials.push(m);
                        let id = (self.data.materials.len() - 1) as u32;
                        emissive.insert(key, id);
                        id
                    }
                };
            }
            self.place(&super::shapes::Placed {
                mesh: &mesh,
                ctm: s.ctm,
                reverse: s.reverse,
                by_normals: s.by_normals && mesh.normals.is_some(),
                material,
                at: &s.at,
            })?;
        }
        Ok(())
    }

    /// The scene of the placed shapes, the camera, the lights and `medium` (the one the
    /// camera is in), with the options resolved against the command line's `ov`.
    pub(crate) fn assemble(
        mut self,
        path: &Path,
        ov: &Overrides,
        medium: Option<Medium>,
    ) -> Result<Scene> {
        let camera = self.camera(path, ov)?;
        let o = &self.options;
        let spp = resolve(
            (ov.spp, "--spp"),
            (o.spp.0, "Sampler pixelsamples", o.spp.1.as_ref()),
            1..=MAX_SPP,
        )? as usize;
        let max_bounces = match ov.bounces {
            Some(b) => flag_in(
                b,
                "--bounces",
                0..=i64::from(crate::util::limits::MAX_BOUNCES),
            )? as u32,
            None => {
                resolve(
                    (None::<u32>, ""),
                    (o.maxdepth.0, "Integrator maxdepth", o.maxdepth.1.as_ref()),
                    1..=i64::from(crate::util::limits::MAX_BOUNCES) + 1,
                )? as u32
                    - 1
            }
        };
        let count = resolve(
            (ov.vpls, "--vpls"),
            (10_000.0, "", None),
            0..=crate::util::limits::MAX_VPLS as i64,
        )? as usize;
        let clamp = ov.clamp.map(crate::scene::clamp_flag).transpose()?;
        let vpl = VplSettings {
            count,
            max_bounces,
            clamp,
            seed: ov.seed.unwrap_or(1),
            distribution: ov.distribution.unwrap_or(VplDistribution::Uniform),
        };
        let lights = std::mem::take(&mut self.lights);
        let mut parts = SceneParts {
            seed: ov.render_seed,
            point_lights: lights.point,
            spot_lights: lights.spot,
            directional: lights.directional,
            environment: lights.environment,
            spp,
            ..SceneParts::new(path.to_path_buf(), camera, self.data, vpl)
        };
        if let Some(mut m) = medium {
            // The renderer's medium filling all of space would extinguish light from
            // infinitely far away: it is bounded by the scene instead.
            if parts.environment.is_some() || !parts.directional.is_empty() {
                self.approximations
                    .insert("camera medium bounded by the scene's box".into());
                m.region = Some(parts.bounds());
            }
            parts.medium = Some(m);
        }
        parts.warnings = self.warnings;
        if !self.approximations.is_empty() {
            let list: Vec<String> = self.approximations.into_iter().collect();
            parts.warnings.push(format!(
                "{}: approximations: {}",
                path.display(),
                list.join("; ")
            ));
        }
        Ok(Scene::assemble(parts))
    }
}
