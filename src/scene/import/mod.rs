//! The back end the pbrt-v4 and Mitsuba importers share: the `Importer`, which maps
//! pbrt-v4-style parameter lists ([`params`]) onto the renderer's scene.
//!
//! A front end reads its format and hands the importer what it found: materials and
//! textures as pbrt-v4 material and texture parameters (`materials`, `textures`,
//! `images`, [`spectrum`]), lights as pbrt-v4 light parameters (`lights`,
//! `envmap`), the camera as a `camera::CameraDesc`, shapes as triangle meshes with
//! their transform (`Shape`, `shapes`). `Importer::finish` then loads the PLY
//! meshes, places every shape and fills the [`crate::scene::SceneParts`] (`assemble`).
//!
//! The contract: everything the importer accepts is checked where it is handed over, and
//! a refusal names the file and line of the statement (an [`At`]); what cannot be
//! represented exactly is a warning naming them (`Importer::warn`, `Importer::approx`),
//! and `Importer::unknown_is_error` decides whether a name or parameter the mapping does
//! not know is an error (pbrt-v4's rule) or a warning. The front ends depend on this
//! module; it depends on neither of them.

pub(crate) mod assemble;
pub(crate) mod camera;
pub(crate) mod envmap;
mod images;
pub(crate) mod lights;
pub(crate) mod materials;
pub mod params;
mod report;
pub(crate) mod shapes;
pub mod spectrum;
pub(crate) mod textures;

use crate::math::Rgb;
use crate::scene::obj::MeshData;
use crate::scene::ply::PlyMesh;
use glam::DMat4;
use materials::{Tex, TexKind};
use std::collections::{BTreeSet, HashMap};
use std::path::PathBuf;
use std::sync::Arc;

/// Where a statement is: its file and line.
pub type At = (PathBuf, usize);

/// The graphics state shapes and lights are declared in (pbrt's `AttributeBegin` /
/// `AttributeEnd` save and restore it).
#[derive(Clone)]
pub(crate) struct State {
    pub(crate) ctm: DMat4,
    pub(crate) reverse: bool,
    /// Index into the scene's materials; `None` for `interface` (the shape is invisible).
    pub(crate) material: Option<u32>,
    pub(crate) area: Option<AreaLight>,
    /// The current outside medium (pbrt's `MediumInterface`), by name.
    pub(crate) outside: Option<String>,
}

/// `AreaLightSource "diffuse"`: radiance (already times `scale`), and `power` if given.
#[derive(Clone, Copy, Debug)]
pub(crate) struct AreaLight {
    pub(crate) radiance: Rgb,
    pub(crate) power: Option<f64>,
    pub(crate) two_sided: bool,
}

/// Where a shape's triangles come from.
#[derive(Clone)]
pub(crate) enum Geometry {
    Mesh(Arc<PlyMesh>),
    /// A PLY file, loaded after parsing (in parallel with the others).
    Ply(PathBuf),
}

/// Bytes a placed triangle takes with its vertices and the acceleration structure (the
/// estimate that instanced geometry is checked against before it is placed).
pub(crate) const PLACED_TRIANGLE_BYTES: u64 = 100;

/// One shape with the state it was declared in.
#[derive(Clone)]
pub(crate) struct Shape {
    pub(crate) geometry: Geometry,
    pub(crate) ctm: DMat4,
    pub(crate) reverse: bool,
    pub(crate) by_normals: bool,
    pub(crate) material: u32,
    pub(crate) area: Option<AreaLight>,
    pub(crate) at: At,
}

/// Everything a front end has handed over so far.
pub(crate) struct Importer {
    /// `--strict`: unreadable files the scene names are errors.
    pub(crate) strict: bool,
    /// Unknown directives, parameters and type names are errors, as in pbrt-v4 (the pbrt
    /// importer's default; `--lenient` and the Mitsuba importer, which maps its own
    /// properties onto these parameters, make them warnings).
    pub(crate) unknown_is_error: bool,
    /// Bytes held while parsing that the scene does not keep: the text of the files being
    /// read and the inline meshes until they are placed (every memory check of the parse
    /// adds them).
    pub(crate) held: u64,
    /// Textures named by a parameter before any `Texture` defined them: the name, where,
    /// and the parameter ([`Importer::check_textures`]).
    undefined_textures: Vec<(String, TexKind, At, String)>,
    pub(crate) data: MeshData,
    pub(crate) warnings: Vec<String>,
    pub(crate) approximations: BTreeSet<String>,
    /// Textures without a pbrt type (the Mitsuba importer's), usable as either kind.
    pub(crate) textures: HashMap<String, Tex>,
    /// The `Texture` statements' textures: pbrt-v4 keeps float and spectrum textures in
    /// separate namespaces.
    typed_textures: HashMap<(TexKind, String), Tex>,
    /// A `Texture` statement is being read: the textures it names must be defined
    /// already (pbrt-v4 creates textures in the order of their statements).
    pub(crate) defining_texture: bool,
    /// The image file each image texture of a `Texture` statement comes from.
    image_paths: HashMap<u32, PathBuf>,
    pub(crate) shapes: Vec<Shape>,
    pub(crate) state: State,
    pub(crate) options: camera::Options,
    pub(crate) lights: lights::Lights,
}

impl Shape {
    /// Bytes this shape takes while the scene is parsed and, for a mesh known by then,
    /// once its triangles are placed.
    pub(crate) fn cost(&self) -> u64 {
        let triangles = match &self.geometry {
            Geometry::Mesh(m) => m.triangles.len() as u64,
            Geometry::Ply(_) => 0,
        };
        let own = std::mem::size_of::<Shape>() + self.at.0.as_os_str().len();
        triangles
            .saturating_mul(PLACED_TRIANGLE_BYTES)
            .saturating_add(own as u64)
    }
}

impl Importer {
    /// An importer holding pbrt-v4's default material (diffuse, reflectance 0.5) as
    /// material 0, the identity transform and pbrt-v4's default options.
    pub(crate) fn new() -> Importer {
        let mut data = MeshData::default();
        data.materials
            .push(crate::scene::Material::default_named("pbrt default"));
        Importer {
            strict: false,
            unknown_is_error: false,
            held: 0,
            undefined_textures: Vec::new(),
            data,
            warnings: Vec::new(),
            approximations: BTreeSet::new(),
            textures: HashMap::new(),
            typed_textures: HashMap::new(),
            defining_texture: false,
            image_paths: HashMap::new(),
            shapes: Vec::new(),
            state: State {
                ctm: DMat4::IDENTITY,
                reverse: false,
                material: Some(0),
                area: None,
                outside: None,
            },
            options: camera::Options::default(),
            lights: lights::Lights::default(),
        }
    }
}
