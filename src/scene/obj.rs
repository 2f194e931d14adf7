//! OBJ/MTL loading through tobj; textures through `image` (sRGB decoded to linear).

use super::material::{Material, Texture};
use crate::film::srgb_to_linear;
use crate::math::Rgb;
use crate::util::error::{Error, Result};
use glam::{Vec2, Vec3};
use std::cell::RefCell;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// Per-triangle shading data: material, optional vertex normals and texture coordinates.
#[derive(Clone, Copy, Debug)]
pub struct TriShading {
    pub material: u32,
    /// Vertex normals (unit) when the OBJ has usable ones, else `None` (flat shading).
    pub normals: Option<[Vec3; 3]>,
    pub uvs: [Vec2; 3],
}

/// Geometry and materials appended from one or more OBJ files.
#[derive(Default)]
pub struct MeshData {
    pub positions: Vec<Vec3>,
    pub indices: Vec<[u32; 3]>,
    pub shading: Vec<TriShading>,
    pub materials: Vec<Material>,
    pub textures: Vec<Texture>,
    texture_ids: HashMap<PathBuf, u32>,
    /// The files read: OBJ, MTL and texture paths, in reading order.
    pub files: Vec<PathBuf>,
    /// Each OBJ file with the index of its first vertex in `positions`, in loading order.
    pub mesh_files: Vec<(PathBuf, usize)>,
    /// The decoded textures' sizes (and the environment map's), checked as each is read.
    pub memory: crate::util::memory::Estimate,
}

/// A placement applied to a mesh on load: `p' = p·scale + translate`.
#[derive(Clone, Copy, Debug)]
pub struct Placement {
    pub scale: Vec3,
    pub translate: Vec3,
}

/// How OBJ files are read (one index per vertex, polygons fanned into triangles).
const OBJ_OPTIONS: tobj::LoadOptions = tobj::LoadOptions {
    single_index: true,
    triangulate: true,
    ignore_points: true,
    ignore_lines: true,
};

/// `file` buffered, past a UTF-8 byte-order mark if it starts with one (editors on
/// Windows write one; tobj would read it as part of the first statement).
fn without_bom(file: std::fs::File) -> std::io::BufReader<std::fs::File> {
    use std::io::BufRead;
    let mut r = std::io::BufReader::new(file);
    if r.fill_buf().is_ok_and(|b| b.starts_with(b"\xEF\xBB\xBF")) {
        r.consume(3);
    }
    r
}

/// The geometry of the OBJ at `path` as one vertex-indexed mesh, its MTL libraries not
/// read (importers that give shapes their own materials: Mitsuba's `obj` shape). Vertex
/// normals and texture coordinates are kept when every vertex has them.
pub fn read_geometry(path: &Path) -> Result<super::ply::PlyMesh> {
    let (file, _) = crate::util::input::open(path)?;
    let no_mtl = |_: &Path| Err(tobj::LoadError::OpenFileFailed);
    let (models, _) = tobj::load_obj_buf(&mut without_bom(file), &OBJ_OPTIONS, no_mtl)
        .map_err(|e| Error::input(path, None, format!("cannot load OBJ: {e}")))?;
    let mut m = super::ply::PlyMesh::default();
    let (mut normals, mut uvs) = (Vec::new(), Vec::new());
    let (mut all_n, mut all_uv) = (true, true);
    for model in &models {
        let mesh = &model.mesh;
        let first = m.positions.len();
        let n = mesh.positions.len() / 3;
        if first + n > u32::MAX as usize / 2 {
            return Err(Error::input(path, None, "too many vertices"));
        }
        for p in mesh.positions.chunks_exact(3) {
            let v = Vec3::new(p[0], p[1], p[2]);
            if !crate::util::limits::position_ok(v) {
                return Err(Error::input(
                    path,
                    None,
                    format!("vertex {v} {}", crate::util::limits::position_rule()),
                ));
            }
            m.positions.push(v);
        }
        all_n &= mesh.normals.len() == 3 * n;
        all_uv &= mesh.texcoords.len() == 2 * n;
        normals.extend(
            mesh.normals
                .chunks_exact(3)
                .map(|c| Vec3::new(c[0], c[1], c[2])),
        );
        uvs.extend(
            mesh.texcoords
                .chunks_exact(2)
                .map(|c| Vec2::new(c[0], c[1])),
        );
        for t in mesh.indices.chunks_exact(3) {
            if t.iter().any(|&i| i as usize >= n) {
                return Err(Error::input(
                    path,
                    None,
                    "face refers to a vertex that does not exist",
                ));
            }
            m.triangles
                .push([t[0], t[1], t[2]].map(|i| first as u32 + i));
        }
    }
    let finite = |v: &Vec3| v.is_finite() && v.length_squared() > 0.0;
    if all_n && normals.iter().all(finite) {
        m.normals = Some(normals);
    }
    if all_uv && uvs.iter().all(|t| t.is_finite()) {
        m.uvs = Some(uvs);
    }
    Ok(m)
}

/// The statements of the OBJ format (Wavefront's "Object Files" appendix of the Advanced
/// Visualizer manual): vertex data, elements, grouping, display attributes and the
/// free-form geometry statements, which tobj skips like any unknown line.
const OBJ_STATEMENTS: &[&str] = &[
    "v",
    "vt",
    "vn",
    "vp",
    "f",
    "l",
    "p",
    "o",
    "g",
    "s",
    "mg",
    "mtllib",
    "usemtl",
    "usemap",
    "maplib",
    "lod",
    "bevel",
    "c_interp",
    "d_interp",
    "shadow_obj",
    "trace_obj",
    "ctech",
    "stech",
    "cstype",
    "deg",
    "bmat",
    "step",
    "curv",
    "curv2",
    "surf",
    "parm",
    "trim",
    "hole",
    "scrv",
    "sp",
    "end",
    "con",
];

/// What a file from which the OBJ reader took no triangle holds.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Faceless {
    /// An OBJ without faces (only vertices, lines or points, say): `statements` lines of
    /// OBJ statements, of which `vertices` are `v` lines.
    NoFaces { statements: usize, vertices: usize },
    /// Not an OBJ file at all (the XML scene itself, any other text): why.
    NotObj(String),
}

/// Tells an OBJ without faces from a file that is not an OBJ at all: tobj skips every
/// line it does not know, so any text reads as an empty mesh. A file is an OBJ when it
/// holds OBJ statements and at least half of its lines other than blanks and comments are
/// ones. Line continuations (`\` at the end) are counted as their first line.
pub fn faceless(text: &str) -> Faceless {
    let (mut lines, mut statements, mut vertices, mut first_other) = (0, 0, 0, None);
    let mut continued = false;
    for (i, l) in text.lines().enumerate() {
        let t = l.trim();
        let was_continued = std::mem::replace(&mut continued, t.ends_with('\\'));
        if t.is_empty() || t.starts_with('#') || was_continued {
            continue;
        }
        lines += 1;
        let word = t.split_whitespace().next().unwrap_or("");
        if OBJ_STATEMENTS.contains(&word) {
            statements += 1;
            vertices += usize::from(word == "v");
        } else if first_other.is_none() {
            first_other = Some(i + 1);
        }
    }
    if lines == 0 {
        return Faceless::NotObj(
            "not an OBJ file: it holds no OBJ statements (no v or f lines)".into(),
        );
    }
    if statements == 0 || 2 * statements < lines {
        let first = first_other.map_or(String::new(), |l| format!(", the first at line {l}"));
        return Faceless::NotObj(format!(
            "not an OBJ file: no faces, and {} of its {lines} lines are not OBJ statements{first}",
            lines - statements
        ));
    }
    Faceless::NoFaces {
        statements,
        vertices,
    }
}

/// [`faceless`] of the file at `path` (read again: only files that gave no triangle are).
pub fn faceless_file(path: &Path) -> Result<Faceless> {
    let bytes = crate::util::input::read(path)?;
    Ok(faceless(&String::from_utf8_lossy(&bytes)))
}

/// The 1-based line of the first `mtllib` statement of the OBJ at `path` that names
/// `lib`, for errors about that library.
fn mtllib_line(path: &Path, lib: &Path) -> Option<usize> {
    let text = crate::util::input::read(path).ok()?;
    let text = String::from_utf8_lossy(&text);
    text.lines().enumerate().find_map(|(i, l)| {
        let rest = l.trim_start().strip_prefix("mtllib")?;
        (rest.starts_with(char::is_whitespace) && Path::new(rest.trim()) == lib).then_some(i + 1)
    })
}

impl MeshData {
    /// Appends the triangles and materials of the OBJ at `path`.
    pub fn load_obj(&mut self, path: &Path, place: Placement) -> Result<()> {
        let opts = OBJ_OPTIONS;
        let dir = path.parent().unwrap_or(Path::new("."));
        // Load the MTL libraries ourselves so that errors name the MTL file, and remember
        // which file each material came from.
        let mtl_of: RefCell<HashMap<String, PathBuf>> = RefCell::default();
        // A library that failed: its path, the name the OBJ gave it, and why it was
        // refused (`None`: it was read but does not parse).
        let failed_mtl: RefCell<Option<(PathBuf, PathBuf, Option<String>)>> = RefCell::default();
        let short_colour: RefCell<Option<Error>> = RefCell::default();
        let loader = |p: &Path| {
            let full = dir.join(p);
            if let Some(e) = short_colour_line(&full) {
                *short_colour.borrow_mut() = Some(e);
                return Err(tobj::LoadError::MaterialParseError);
            }
            // Through the input helper: an MTL path naming a FIFO or device must not hang.
            let (r, refusal) = match crate::util::input::regular_file(&full) {
                Ok(len) => match std::fs::File::open(&full) {
                    Ok(f) => {
                        let mut rd = std::io::BufReader::new(std::io::Read::take(f, len));
                        (tobj::load_mtl_buf(&mut rd), None)
                    }
                    Err(e) => (
                        Err(tobj::LoadError::OpenFileFailed),
                        Some(format!("cannot read: {e}")),
                    ),
                },
                Err(r) => (Err(tobj::LoadError::OpenFileFailed), Some(r.to_string())),
            };
            match &r {
                Ok((ms, _)) => {
                    let mut map = mtl_of.borrow_mut();
                    for m in ms {
                        map.insert(m.name.clone(), full.clone());
                    }
                }
                Err(_) => *failed_mtl.borrow_mut() = Some((full, p.to_path_buf(), refusal)),
            }
            r
        };
        let (file, _) = crate::util::input::open(path)?;
        let (models, mats) = tobj::load_obj_buf(&mut without_bom(file), &opts, loader)
            .map_err(|e| Error::input(path, None, format!("cannot load OBJ: {e}")))?;
        if let Some(e) = short_colour.into_inner() {
            return Err(e);
        }
        let mats = mats.map_err(|e| match failed_mtl.borrow().as_ref() {
            // Named as the OBJ's `mtllib` line wrote it.
            Some((_, lib, Some(refusal))) => Error::input(
                path,
                mtllib_line(path, lib),
                format!("mtllib \"{}\": {refusal}", lib.display()),
            ),
            Some((mtl, _, None)) => Error::input(mtl, None, format!("cannot parse MTL: {e}")),
            None => Error::input(path, None, format!("cannot load its MTL library: {e}")),
        })?;
        let mtl_of = mtl_of.into_inner();
        self.files.push(path.to_path_buf());
        self.mesh_files
            .push((path.to_path_buf(), self.positions.len()));
        for mtl in mtl_of.values() {
            if !self.files.contains(mtl) {
                self.files.push(mtl.clone());
            }
        }

        // Materials of this file, appended to the scene's list.
        let base = self.materials.len() as u32;
        for m in &mats {
            let file = mtl_of.get(&m.name).map_or(path, PathBuf::as_path);
            let mat = self.convert_material(m, dir, file)?;
            self.materials.push(mat);
        }
        let mut default_id = None;

        let mut vertex_count = 0usize;
        for model in &models {
            let mesh = &model.mesh;
            let material = match mesh.material_id {
                Some(id) if id < mats.len() => base + id as u32,
                _ => *default_id.get_or_insert_with(|| {
                    self.materials.push(Material::default_named("default"));
                    (self.materials.len() - 1) as u32
                }),
            };
            let first = self.positions.len() as u32;
            for (k, p) in mesh.positions.chunks_exact(3).enumerate() {
                let v = Vec3::new(p[0], p[1], p[2]) * place.scale + place.translate;
                // Finite but huge coordinates overflow squared distances and the
                // geometric term ([`crate::util::limits`]).
                if !crate::util::limits::position_ok(v) {
                    return Err(bad_vertex(path, place, vertex_count + k));
                }
                self.positions.push(v);
            }
            vertex_count += mesh.positions.len() / 3;
            let nverts = mesh.positions.len() / 3;
            let has_n = mesh.normals.len() == mesh.positions.len();
            let has_uv = mesh.texcoords.len() / 2 == nverts;
            // Normals transform with the inverse transpose of the scale.
            let inv_scale = Vec3::ONE / place.scale;
            let normal = |i: usize| -> Option<Vec3> {
                if !has_n {
                    return None;
                }
                let n = Vec3::new(
                    mesh.normals[3 * i],
                    mesh.normals[3 * i + 1],
                    mesh.normals[3 * i + 2],
                );
                (n * inv_scale).try_normalize()
            };
            let uv = |i: usize| -> Vec2 {
                if has_uv {
                    let t = Vec2::new(mesh.texcoords[2 * i], mesh.texcoords[2 * i + 1]);
                    if t.is_finite() {
                        return t;
                    }
                }
                Vec2::ZERO
            };
            for t in mesh.indices.chunks_exact(3) {
                let (a, b, c) = (t[0] as usize, t[1] as usize, t[2] as usize);
                if a >= nverts || b >= nverts || c >= nverts {
                    return Err(Error::input(
                        path,
                        None,
                        "face refers to a vertex that does not exist",
                    ));
                }
                self.indices
                    .push([first + a as u32, first + b as u32, first + c as u32]);
                let normals = match (normal(a), normal(b), normal(c)) {
                    (Some(na), Some(nb), Some(nc)) => Some([na, nb, nc]),
                    _ => None,
                };
                self.shading.push(TriShading {
                    material,
                    normals,
                    uvs: [uv(a), uv(b), uv(c)],
                });
            }
        }
        Ok(())
    }

    /// Converts one MTL material; `file` is the MTL file it came from (for errors).
    fn convert_material(
        &mut self,
        m: &tobj::Material,
        dir: &Path,
        file: &Path,
    ) -> Result<Material> {
        let rgb = |c: Option<[f32; 3]>| c.map(Rgb::from_array).unwrap_or(Rgb::ZERO);
        let check = |name: &str, c: Rgb| -> Result<Rgb> {
            if !c.is_finite() || c.min_element() < 0.0 {
                Err(Error::input(
                    file,
                    None,
                    format!(
                        "material '{}': {name} must be finite and >= 0, got {c}",
                        m.name
                    ),
                ))
            } else {
                Ok(c)
            }
        };
        let kd = check(
            "Kd",
            m.diffuse.map(Rgb::from_array).unwrap_or(Rgb::splat(0.5)),
        )?;
        let ks = check("Ks", rgb(m.specular))?;
        let ke = check("Ke", rgb(m.emissive))?;
        if !crate::util::limits::emission_ok(ke, crate::util::limits::MAX_EMISSION) {
            return Err(Error::input(
                file,
                None,
                format!(
                    "material '{}': Ke {ke} {}",
                    m.name,
                    crate::util::limits::emission_rule(crate::util::limits::MAX_EMISSION)
                ),
            ));
        }
        let ns = m.shininess.unwrap_or(1.0);
        if !ns.is_finite() || ns < 0.0 {
            return Err(Error::input(
                file,
                None,
                format!("material '{}': Ns must be finite and >= 0", m.name),
            ));
        }
        let ke_texture = match m.unknown_param.get("map_Ke").map(|n| n.trim()) {
            Some(name) if !name.is_empty() => Some(self.texture(&dir.join(name)).map_err(|e| {
                Error::input(file, None, format!("material '{}': map_Ke: {e}", m.name))
            })?),
            _ => None,
        };
        // A texture without `Ke` emits the texture itself.
        let ke = if ke_texture.is_some() && ke == Rgb::ZERO {
            Rgb::ONE
        } else {
            ke
        };
        let kd_texture = match &m.diffuse_texture {
            Some(name) if !name.trim().is_empty() => {
                Some(self.texture(&dir.join(name.trim())).map_err(|e| {
                    Error::input(file, None, format!("material '{}': map_Kd: {e}", m.name))
                })?)
            }
            _ => None,
        };
        // Energy conservation of Lambert + normalised Phong needs kd + ks <= 1; scale
        // down (and say nothing: MTL files exported from DCC tools often exceed it).
        let sum = (kd + ks).max_element();
        let (kd, ks) = if sum > 1.0 {
            (kd / sum, ks / sum)
        } else {
            (kd, ks)
        };
        Ok(Material {
            name: m.name.clone(),
            kd,
            kd_texture,
            ks,
            ns,
            ke,
            ke_texture,
            ke_two_sided: false,
            specular: None,
        })
    }

    /// The texture at `path` (sRGB decoded to linear), read once per path.
    pub(crate) fn texture(&mut self, path: &Path) -> Result<u32> {
        if let Some(&id) = self.texture_ids.get(path) {
            return Ok(id);
        }
        let name = path
            .file_name()
            .unwrap_or(path.as_os_str())
            .to_string_lossy();
        let memory = &mut self.memory;
        let img = crate::util::input::decode_image(path, "texture", |w, h, bpp| {
            // Kept: linear RGB texels (12 B); while loading also the decoded image and
            // its 8-bit RGB conversion.
            let px = w.saturating_mul(h);
            memory.reserve(
                format!("texture {name}"),
                px.saturating_mul(12),
                px.saturating_mul(bpp + 3),
                path,
            )
        })?;
        let (w, h) = (img.width(), img.height());
        if w == 0 || h == 0 {
            return Err(Error::input(path, None, "texture is empty"));
        }
        // A floating-point image (Radiance HDR) is linear and unbounded: kept as it is and
        // bounded like every texel; 8-bit images are sRGB.
        let float = matches!(
            img.color(),
            image::ColorType::Rgb32F | image::ColorType::Rgba32F
        );
        let texels: Vec<Rgb> = if !float {
            img.into_rgb8()
                .pixels()
                .map(|p| {
                    Rgb::new(
                        srgb_to_linear(p[0]),
                        srgb_to_linear(p[1]),
                        srgb_to_linear(p[2]),
                    )
                })
                .collect()
        } else {
            img.into_rgb32f()
                .pixels()
                .map(|p| Rgb::new(p[0], p[1], p[2]))
                .collect()
        };
        let max = crate::util::limits::MAX_TEXEL;
        if let Some(i) = texels
            .iter()
            .position(|&t| !crate::util::limits::emission_ok(t, max))
        {
            return Err(Error::input(
                path,
                None,
                format!(
                    "texel ({}, {}) is {}, which {}",
                    i % w as usize,
                    i / w as usize,
                    texels[i],
                    crate::util::limits::emission_rule(max)
                ),
            ));
        }
        self.textures.push(Texture {
            width: w as usize,
            height: h as usize,
            texels,
        });
        // Only files read are inputs (a missing texture is a warning, not an input).
        self.files.push(path.to_path_buf());
        let id = (self.textures.len() - 1) as u32;
        self.texture_ids.insert(path.to_path_buf(), id);
        Ok(id)
    }
}

/// The first `Ka`/`Kd`/`Ks`/`Ke` line of the MTL file at `path` with fewer than three
/// values, as an error naming its line: tobj 4.0 panics on such a line instead of
/// reporting it, so it is caught before tobj reads the file. `None` when every colour
/// line is complete or the file cannot be read (tobj then reports that itself).
fn short_colour_line(path: &Path) -> Option<Error> {
    let text = crate::util::input::read(path).ok()?;
    let text = String::from_utf8_lossy(&text);
    text.lines().enumerate().find_map(|(i, l)| {
        let mut words = l.split_whitespace();
        let key = words.next()?;
        (matches!(key, "Ka" | "Kd" | "Ks" | "Ke") && words.count() < 3).then(|| {
            Error::input(
                path,
                Some(i + 1),
                format!("{key} needs three values (r g b)"),
            )
        })
    })
}

/// Names the first vertex that is not finite or out of range after `place` (tobj gives
/// no line numbers, and single-index loading reorders vertices, so the file is read again
/// to find its line).
fn bad_vertex(path: &Path, place: Placement, k: usize) -> Error {
    let rule = crate::util::limits::position_rule();
    let found = crate::util::input::read_to_string(path)
        .ok()
        .and_then(|text| {
            text.lines().enumerate().find_map(|(i, l)| {
                let mut words = l.split_whitespace();
                if words.next() != Some("v") {
                    return None;
                }
                let c: Vec<f32> = words.take(3).filter_map(|w| w.parse().ok()).collect();
                let raw = Vec3::from_slice(c.get(..3)?);
                let v = raw * place.scale + place.translate;
                (!crate::util::limits::position_ok(v)).then_some((i + 1, raw, v))
            })
        });
    match found {
        Some((line, raw, v)) if raw == v => {
            Error::input(path, Some(line), format!("vertex position {raw} {rule}"))
        }
        Some((line, raw, v)) => Error::input(
            path,
            Some(line),
            format!("vertex position {raw} is {v} after scale/translate, which {rule}"),
        ),
        None => Error::input(path, None, format!("vertex {} {rule}", k + 1)),
    }
}
