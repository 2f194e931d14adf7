//! [`SceneParts`]: everything an importer makes of a scene file, handed whole to
//! [`Scene::assemble`].
//!
//! Every importer (the TOML scene file, pbrt-v4, Mitsuba) and every test that builds a
//! scene in code fills one `SceneParts`; `assemble` derives what follows from the parts
//! (the bounds, the area emitters and their sampling tables, the geometry's memory
//! estimate, the list of input files) and the scene is not changed afterwards. The
//! importers validate what they put in: `assemble` never fails.

use super::*;

/// What a scene is made of, before the derived data is computed.
pub struct SceneParts {
    /// The scene file (the first of [`Scene::inputs`]).
    pub path: PathBuf,
    pub camera: Camera,
    /// Triangles, materials and textures, with the files they came from and their memory.
    pub data: obj::MeshData,
    pub point_lights: Vec<PointLight>,
    pub spot_lights: Vec<SpotLight>,
    pub directional: Vec<DirectionalSource>,
    pub environment: Option<Environment>,
    pub medium: Option<Medium>,
    pub motion: Option<SceneMotion>,
    pub vpl: VplSettings,
    /// Camera samples per pixel.
    pub spp: usize,
    /// The render seed (`[render] seed`, [`Scene::seed`]); `None` = the VPL seed.
    pub seed: Option<u64>,
    /// `[render] method` with its line.
    pub method: Option<(String, usize)>,
    pub warnings: Vec<String>,
    /// Files read besides the scene file and those of `data` (an environment map).
    pub inputs: Vec<PathBuf>,
}

impl SceneParts {
    /// Parts with the given geometry and VPL settings, no analytic lights, environment,
    /// medium or motion, one sample per pixel and no warnings.
    pub fn new(path: PathBuf, camera: Camera, data: obj::MeshData, vpl: VplSettings) -> Self {
        SceneParts {
            path,
            camera,
            data,
            point_lights: Vec::new(),
            spot_lights: Vec::new(),
            directional: Vec::new(),
            environment: None,
            medium: None,
            motion: None,
            vpl,
            spp: 1,
            seed: None,
            method: None,
            warnings: Vec::new(),
            inputs: Vec::new(),
        }
    }

    /// The scene's bounds ([`Scene::bounds`]): every vertex (at every time step when the
    /// scene moves) and the positions of the point and spot lights.
    pub fn bounds(&self) -> Aabb {
        let mut bounds = Aabb::EMPTY;
        for &p in &self.data.positions {
            bounds.grow(p);
        }
        for l in &self.point_lights {
            bounds.grow(l.position);
        }
        if let Some(m) = &self.motion {
            for &p in &m.positions {
                bounds.grow(p);
            }
        }
        for l in &self.spot_lights {
            bounds.grow(l.position);
        }
        bounds
    }
}

/// The area emitters of `data`'s emissive triangles, with the sampling tables of the
/// textured ones and the emitter of each triangle (`u32::MAX` for none).
fn area_emitters(data: &obj::MeshData) -> (Vec<AreaEmitter>, Vec<EmitterTable>, Vec<u32>) {
    let mut emitters = Vec::new();
    let mut emitter_tables = Vec::new();
    let mut emitter_of = vec![u32::MAX; data.indices.len()];
    for (t, (&[a, b, c], sh)) in data.indices.iter().zip(&data.shading).enumerate() {
        let m = &data.materials[sh.material as usize];
        if !m.is_emissive() {
            continue;
        }
        let (p0, p1, p2) = (
            data.positions[a as usize],
            data.positions[b as usize],
            data.positions[c as usize],
        );
        let cross = (p1 - p0).cross(p2 - p0);
        let area = 0.5 * cross.length();
        // Zero-area emitters emit nothing and are skipped.
        if let Some(normal) = cross.try_normalize().filter(|_| area > 0.0) {
            let (radiance, table) = match m.ke_texture {
                None => (m.ke, None),
                Some(tex) => {
                    let cells = subdivide(EMITTER_TABLE_K);
                    let values: Vec<Rgb> = cells
                        .iter()
                        .map(|c| {
                            let b1 = (c[0].0 + c[1].0 + c[2].0) / 3.0;
                            let b2 = (c[0].1 + c[1].1 + c[2].1) / 3.0;
                            let uv = sh.uvs[0] * (1.0 - b1 - b2) + sh.uvs[1] * b1 + sh.uvs[2] * b2;
                            m.ke * data.textures[tex as usize].lookup(uv)
                        })
                        .collect();
                    let mean = values.iter().copied().sum::<Rgb>() / values.len() as f32;
                    let w: Vec<f64> = values
                        .iter()
                        .map(|&v| f64::from(crate::math::luminance(v)))
                        .collect();
                    emitter_tables.push(EmitterTable {
                        cells,
                        dist: crate::math::Distribution1D::new(&w),
                    });
                    (mean, Some(emitter_tables.len() as u32 - 1))
                }
            };
            emitter_of[t] = emitters.len() as u32;
            emitters.push(AreaEmitter {
                triangle: t as u32,
                radiance,
                area,
                normal,
                two_sided: m.ke_two_sided,
                table,
            });
        }
    }
    (emitters, emitter_tables, emitter_of)
}

impl Scene {
    /// The scene made of `parts`: the bounds ([`SceneParts::bounds`]), the area emitters,
    /// the memory estimate (the parts' plus the geometry's) and the input files (the scene
    /// file, then the files of `parts.data`, then `parts.inputs`) are derived here.
    pub fn assemble(parts: SceneParts) -> Scene {
        let bounds = parts.bounds();
        let SceneParts {
            path,
            camera,
            data,
            point_lights,
            spot_lights,
            directional,
            environment,
            medium,
            motion,
            vpl,
            spp,
            seed,
            method,
            warnings,
            inputs,
        } = parts;
        let (emitters, emitter_tables, emitter_of) = area_emitters(&data);
        // The backends' BVHs take about 64 B per triangle (one leaf per triangle and the
        // inner nodes of a binary or wide tree over them).
        let mut memory = data.memory;
        memory.add(
            "geometry",
            crate::util::memory::bytes::<Vec3>(data.positions.len() as u64).saturating_add(
                (data.indices.len() as u64).saturating_mul(
                    (std::mem::size_of::<[u32; 3]>() + std::mem::size_of::<TriShading>() + 4 + 64)
                        as u64,
                ),
            ),
        );
        let seed = seed.unwrap_or(vpl.seed);
        Scene {
            memory,
            inputs: std::iter::once(path.clone())
                .chain(data.files)
                .chain(inputs)
                .collect(),
            path,
            camera,
            positions: data.positions,
            indices: data.indices,
            shading: data.shading,
            materials: data.materials,
            textures: data.textures,
            emitters,
            emitter_tables,
            emitter_of,
            point_lights,
            directional,
            spot_lights,
            environment,
            vpl,
            bounds,
            medium,
            motion,
            mesh_files: data.mesh_files,
            seed,
            spp,
            method,
            warnings,
        }
    }
}
