//! The pbrt-v4 scene importer ("pbrt-v4 File Format" documentation, pbrt.org): the
//! directives, the graphics state and its attribute stack, object instancing (flattened),
//! named materials and textures; shapes become the scene's triangles ([`shapes`]),
//! materials the Lambert + Phong family ([`materials`]), lights and the camera the
//! scene's ([`build`]). PLY meshes load in parallel once the file is parsed.
//!
//! Whatever cannot be represented exactly is a warning with its file and line
//! ([`crate::scene::Scene::warnings`]), and the approximations are summed up in one line;
//! whatever would make the scene wrong if skipped is an error. What pbrt-v4 refuses is
//! refused too: unknown directives, parameters and type names (warnings under
//! `--lenient`), scene description outside the world block, a file without one, nested
//! instances, undefined textures.
//!
//! The [`Importer`] (material, texture and light mapping, shape placement, camera set-up and
//! the scene's assembly) is also the Mitsuba importer's back end ([`crate::scene::mitsuba`]).

pub(crate) mod build;
mod checks;
pub(crate) mod envmap;
mod images;
pub mod lexer;
pub(crate) mod materials;
mod media;
pub(crate) mod shapes;
pub mod spectrum;

use crate::error::{Error, Result};
use crate::math::Rgb;
use crate::scene::obj::MeshData;
use crate::scene::ply::PlyMesh;
use crate::scene::{Material, Overrides, Scene};
use glam::{DMat4, DVec3};
use lexer::{excerpt, Cursor, Params, Tok};
use materials::{Tex, TexKind};
use std::collections::{BTreeSet, HashMap};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Where a statement is: its file and line.
pub type At = (PathBuf, usize);

/// Deepest `Include` nesting (a file including itself is refused long before).
const MAX_INCLUDE_DEPTH: usize = 32;
/// Most `Include`/`Import` statements followed in one scene (a file including itself
/// twice would otherwise double the work at every level).
const MAX_INCLUDES: usize = 10_000;
/// Deepest `AttributeBegin` nesting.
const MAX_ATTRIBUTE_DEPTH: usize = 10_000;
/// Most shape instances (`ObjectInstance` multiplies them).
const MAX_SHAPES: usize = 10_000_000;
/// Unknown directives a file may hold under `--lenient` before it is refused as not a
/// pbrt file (a text file included by mistake would otherwise give one warning a word).
const MAX_UNKNOWN_DIRECTIVES: usize = 3;

/// Directives pbrt-v4 allows only after `WorldBegin` (its parser's "Scene description
/// must be inside world block").
const WORLD_ONLY: &[&str] = &[
    "Shape",
    "LightSource",
    "AreaLightSource",
    "Material",
    "MakeNamedMaterial",
    "NamedMaterial",
    "Texture",
    "ObjectBegin",
    "ObjectEnd",
    "ObjectInstance",
    "AttributeBegin",
    "AttributeEnd",
    "ReverseOrientation",
];

/// Directives pbrt-v4 allows only before `WorldBegin` (its parser's "Options cannot be
/// set inside world block").
const OPTIONS_ONLY: &[&str] = &[
    "Camera",
    "Film",
    "Sampler",
    "Integrator",
    "PixelFilter",
    "Accelerator",
    "TransformTimes",
];

/// The shapes of pbrt-v4 ("File Format: Shapes").
const PBRT_SHAPES: &[&str] = &[
    "bilinearmesh",
    "curve",
    "cylinder",
    "disk",
    "loopsubdiv",
    "plymesh",
    "sphere",
    "trianglemesh",
];

/// A token as an error message may show it.
fn describe(t: &Tok) -> String {
    match t {
        Tok::Word(w) => format!("the word {}", excerpt(w)),
        Tok::Str(s) => format!("the string {}", excerpt(s)),
        Tok::Num(x) => format!("the number {x}"),
        Tok::Open => "'['".into(),
        Tok::Close => "']'".into(),
    }
}

/// The graphics state that `AttributeBegin`/`AttributeEnd` save and restore.
#[derive(Clone)]
pub(crate) struct State {
    pub(crate) ctm: DMat4,
    pub(crate) reverse: bool,
    /// Index into the scene's materials; `None` for `interface` (the shape is invisible).
    pub(crate) material: Option<u32>,
    pub(crate) area: Option<AreaLight>,
    /// The current outside medium (`MediumInterface`), by name.
    outside: Option<String>,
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

/// Everything gathered while reading the files.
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
    held: u64,
    /// Unknown directives met in each file (by the file's path).
    unknown_directives: HashMap<PathBuf, usize>,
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
    defining_texture: bool,
    /// The image file each image texture of a `Texture` statement comes from.
    image_paths: HashMap<u32, PathBuf>,
    named_materials: HashMap<String, Option<u32>>,
    /// Named materials used before their `MakeNamedMaterial` (pbrt-v4 looks names up once
    /// the whole scene is read): the material slot the shapes took, and the first use.
    pending_materials: HashMap<String, (u32, At)>,
    /// Slots of named materials made `interface` after their use: shapes with them are
    /// dropped, as shapes of an interface material are.
    interface_slots: Vec<u32>,
    coordinate_systems: HashMap<String, DMat4>,
    objects: HashMap<String, Vec<Shape>>,
    object: Option<(String, Vec<Shape>)>,
    pub(crate) shapes: Vec<Shape>,
    stack: Vec<State>,
    /// What the shapes added so far cost ([`Shape::cost`]).
    shape_cost: u64,
    /// The cost of each object's shapes, which each `ObjectInstance` adds again.
    object_costs: HashMap<String, u64>,
    /// The statement that pushed each entry of `stack`.
    stack_at: Vec<(String, At)>,
    pub(crate) state: State,
    in_world: bool,
    pub(crate) options: build::Options,
    pub(crate) lights: build::Lights,
    media: HashMap<String, media::MediumDef>,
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
    pub(crate) fn new() -> Importer {
        let mut data = MeshData::default();
        // pbrt-v4's default material: diffuse, reflectance 0.5.
        data.materials
            .push(crate::scene::Material::default_named("pbrt default"));
        Importer {
            strict: false,
            unknown_is_error: false,
            held: 0,
            unknown_directives: HashMap::new(),
            undefined_textures: Vec::new(),
            data,
            warnings: Vec::new(),
            approximations: BTreeSet::new(),
            textures: HashMap::new(),
            typed_textures: HashMap::new(),
            defining_texture: false,
            image_paths: HashMap::new(),
            named_materials: HashMap::new(),
            pending_materials: HashMap::new(),
            interface_slots: Vec::new(),
            coordinate_systems: HashMap::new(),
            objects: HashMap::new(),
            object: None,
            shapes: Vec::new(),
            stack: Vec::new(),
            shape_cost: 0,
            object_costs: HashMap::new(),
            stack_at: Vec::new(),
            state: State {
                ctm: DMat4::IDENTITY,
                reverse: false,
                material: Some(0),
                area: None,
                outside: None,
            },
            in_world: false,
            options: build::Options::default(),
            lights: build::Lights::default(),
            media: HashMap::new(),
        }
    }

    fn apply(&mut self, m: DMat4, c: &Cursor) -> Result<()> {
        let ctm = self.state.ctm * m;
        if !ctm.is_finite() {
            return Err(c.error("transform is not finite"));
        }
        self.state.ctm = ctm;
        Ok(())
    }

    /// Runs one directive; returns a file to include, if it is `Include`/`Import`.
    fn directive(&mut self, name: &str, c: &mut Cursor) -> Result<Option<PathBuf>> {
        let at: At = (c.path.clone(), c.line());
        if !self.in_world && WORLD_ONLY.contains(&name) {
            return Err(c.error(format!(
                "{name} before WorldBegin (pbrt-v4 allows it only in the world block)"
            )));
        }
        if self.in_world && OPTIONS_ONLY.contains(&name) {
            return Err(c.error(format!(
                "{name} after WorldBegin (pbrt-v4 allows it only before WorldBegin)"
            )));
        }
        match name {
            "Include" | "Import" => {
                let f = c.string("a file name")?;
                let file = c.path.parent().unwrap_or(Path::new(".")).join(f);
                // A missing include is skipped with a warning: exporters leave empty ones
                // behind (an `Include "models/.pbrt"` of nothing); the scene may then lack
                // what that file held, which the warning says.
                if let Err(r) = crate::input::regular_file(&file) {
                    if self.strict {
                        return Err(Error::input(
                            &at.0,
                            Some(at.1),
                            format!("{name} '{}': {r} (--strict)", file.display()),
                        ));
                    }
                    self.warn(
                        &at,
                        at.1,
                        format!("{name} '{}' skipped: {r}", file.display()),
                    );
                    return Ok(None);
                }
                return Ok(Some(file));
            }
            "LookAt" => {
                let v = c.numbers(9, "LookAt")?;
                let eye = DVec3::new(v[0], v[1], v[2]);
                let look = DVec3::new(v[3], v[4], v[5]);
                let up = DVec3::new(v[6], v[7], v[8]);
                // pbrt's LookAt: camera-from-world with +z towards `look` (left-handed).
                let dir = (look - eye).normalize_or_zero();
                let right = up.normalize_or_zero().cross(dir).normalize_or_zero();
                if dir == DVec3::ZERO || right == DVec3::ZERO {
                    return Err(c.error("LookAt: eye equals look, or up is parallel to the view"));
                }
                let new_up = dir.cross(right);
                let world_from_camera = DMat4::from_cols(
                    right.extend(0.0),
                    new_up.extend(0.0),
                    dir.extend(0.0),
                    eye.extend(1.0),
                );
                self.apply(world_from_camera.inverse(), c)?;
            }
            "Translate" => {
                let v = c.numbers(3, "Translate")?;
                self.apply(DMat4::from_translation(DVec3::new(v[0], v[1], v[2])), c)?;
            }
            "Scale" => {
                let v = c.numbers(3, "Scale")?;
                self.apply(DMat4::from_scale(DVec3::new(v[0], v[1], v[2])), c)?;
            }
            "Rotate" => {
                let v = c.numbers(4, "Rotate")?;
                let axis = DVec3::new(v[1], v[2], v[3]).normalize_or_zero();
                if axis == DVec3::ZERO {
                    return Err(c.error("Rotate: the axis is zero"));
                }
                self.apply(DMat4::from_axis_angle(axis, v[0].to_radians()), c)?;
            }
            "Transform" | "ConcatTransform" => {
                // Sixteen numbers, column by column (the translation last).
                let v = c.numbers(16, name)?;
                let m = DMat4::from_cols_slice(&v);
                if name == "Transform" {
                    self.state.ctm = DMat4::IDENTITY;
                }
                self.apply(m, c)?;
            }
            "Identity" => self.state.ctm = DMat4::IDENTITY,
            "CoordinateSystem" => {
                let n = c.string("a name")?;
                self.coordinate_systems.insert(n, self.state.ctm);
            }
            "CoordSysTransform" => {
                let n = c.string("a name")?;
                match self.coordinate_systems.get(&n) {
                    Some(m) => self.state.ctm = *m,
                    None => self.warn(
                        &at,
                        at.1,
                        format!(
                            "CoordSysTransform: no coordinate system {}: ignored",
                            excerpt(&n)
                        ),
                    ),
                }
            }
            "AttributeBegin" | "TransformBegin" => {
                if self.stack.len() >= MAX_ATTRIBUTE_DEPTH {
                    return Err(c.error("AttributeBegin nested too deeply"));
                }
                self.stack.push(self.state.clone());
                self.stack_at.push((name.to_string(), at.clone()));
            }
            "AttributeEnd" | "TransformEnd" => {
                let Some(s) = self.stack.pop() else {
                    return Err(c.error(format!("{name} without a matching begin")));
                };
                self.stack_at.pop();
                if name == "TransformEnd" {
                    self.state.ctm = s.ctm;
                } else {
                    self.state = s;
                }
            }
            "ReverseOrientation" => self.state.reverse = !self.state.reverse,
            "WorldBegin" => {
                if self.in_world {
                    return Err(c.error("a second WorldBegin"));
                }
                self.in_world = true;
                if self.options.camera.is_none() {
                    // pbrt-v4's default camera: perspective, fov 90, at the origin.
                    self.state.ctm = DMat4::IDENTITY;
                    self.option("Camera", "perspective", &Params::default(), &at)?;
                }
                // pbrt-v4 resets the transform; the camera's mirror (see `build`) is the
                // world's first transform so that the image is not flipped.
                self.coordinate_systems
                    .insert("world".into(), self.options.mirror);
                self.state.ctm = self.options.mirror;
                self.stack.clear();
                self.stack_at.clear();
            }
            "ObjectBegin" => {
                let n = c.string("an object name")?;
                if self.object.is_some() {
                    return Err(c.error("ObjectBegin inside another object"));
                }
                if self.objects.contains_key(&n) {
                    // pbrt-v4: "Redefining instance".
                    return Err(c.error(format!(
                        "ObjectBegin: redefining the object {} (pbrt-v4 refuses this)",
                        excerpt(&n)
                    )));
                }
                self.stack.push(self.state.clone());
                self.stack_at.push((name.to_string(), at.clone()));
                self.object = Some((n, Vec::new()));
            }
            "ObjectEnd" => {
                let Some((n, shapes)) = self.object.take() else {
                    return Err(c.error("ObjectEnd without ObjectBegin"));
                };
                let cost = shapes.iter().fold(0u64, |a, s| a.saturating_add(s.cost()));
                self.object_costs.insert(n.clone(), cost);
                self.objects.insert(n, shapes);
                if let Some(s) = self.stack.pop() {
                    self.state = s;
                    self.stack_at.pop();
                }
            }
            "ObjectInstance" => {
                let n = c.string("an object name")?;
                if self.object.is_some() {
                    // pbrt-v4: "ObjectInstance can't be called inside instance definition".
                    return Err(c.error(
                        "ObjectInstance inside ObjectBegin (pbrt-v4 refuses nested instances)",
                    ));
                }
                let Some(shapes) = self.objects.get(&n) else {
                    return Err(c.error(format!(
                        "ObjectInstance of an undefined object {}",
                        excerpt(&n)
                    )));
                };
                if self.shapes.len().saturating_add(shapes.len()) > MAX_SHAPES {
                    return Err(c.error(format!("more than {MAX_SHAPES} shapes after instancing")));
                }
                let cost = self.object_costs.get(&n).copied().unwrap_or(0);
                self.reserve_shapes(cost, &at)?;
                let Some(shapes) = self.objects.get(&n) else {
                    return Ok(None);
                };
                let ctm = self.state.ctm;
                let placed: Vec<Shape> = shapes
                    .iter()
                    .map(|s| Shape {
                        ctm: ctm * s.ctm,
                        ..s.clone()
                    })
                    .collect();
                self.shapes.extend(placed);
            }
            "Camera" | "Film" | "Sampler" | "Integrator" => {
                let ty = c.string("a type")?;
                let ps = self.params(c)?;
                self.option(name, &ty, &ps, &at)?;
                self.report_unused(&ps, &at, &format!("{name} {}", excerpt(&ty)))?;
            }
            "MakeNamedMedium" => {
                let n = c.string("a medium name")?;
                let ps = self.params(c)?;
                self.make_medium(&n, &ps, &at)?;
            }
            "PixelFilter" | "Accelerator" | "ColorSpace" => {
                let what = c.string("a name")?;
                let _ = self.params(c)?;
                self.warn(&at, at.1, format!("{name} {} ignored", excerpt(&what)));
            }
            "Option" => {
                // `Option "type name" value`: a one-parameter list.
                let ps = self.params(c)?;
                for p in &ps.list {
                    let what = excerpt(&format!("{} {}", p.ty, p.name));
                    self.warn(&at, p.line, format!("Option {what} ignored"));
                }
            }
            "MediumInterface" => {
                // `MediumInterface "inside" "outside"`, or one name for both.
                let mut names = Vec::new();
                while matches!(c.peek()?, Some(Tok::Str(s)) if !s.contains(' ')) && names.len() < 2
                {
                    names.push(c.string("a medium name")?);
                }
                self.state.outside = names.last().cloned().filter(|n| !n.is_empty());
                if self.in_world {
                    self.warn(&at, at.1, "MediumInterface of shapes ignored (media bounded by shapes are not imported)");
                }
            }
            "AttributeShape" => {
                let _ = self.params(c)?;
                self.warn(&at, at.1, format!("{name} ignored"));
            }
            "TransformTimes" => {
                c.numbers(2, name)?;
                self.warn(
                    &at,
                    at.1,
                    "TransformTimes ignored (no motion blur from pbrt files)",
                );
            }
            "ActiveTransform" => {
                c.bump()?;
                self.warn(
                    &at,
                    at.1,
                    "ActiveTransform ignored (no motion blur from pbrt files)",
                );
            }
            "Attribute" => {
                let target = c.string("a target")?;
                let _ = self.params(c)?;
                self.warn(&at, at.1, format!("Attribute {} ignored", excerpt(&target)));
            }
            "Material" => {
                let ty = c.string("a material type")?;
                let ps = self.params(c)?;
                self.state.material = self.material(&ty, &ty, &ps, &at)?;
            }
            "MakeNamedMaterial" => {
                let n = c.string("a material name")?;
                let ps = self.params(c)?;
                let ty = ps.string("type").unwrap_or("").to_string();
                if ty.is_empty() {
                    return Err(c.error(format!(
                        "MakeNamedMaterial {} has no \"string type\"",
                        excerpt(&n)
                    )));
                }
                if self.named_materials.contains_key(&n) {
                    // pbrt-v4 refuses this; pbrt-v3 let the last definition win.
                    self.unknown(
                        &at,
                        at.1,
                        format!("named material {} redefined", excerpt(&n)),
                    )?;
                }
                let m = self.material(&ty, &n, &ps, &at)?;
                if let Some((slot, _)) = self.pending_materials.remove(&n) {
                    match m {
                        Some(i) => {
                            let made = self.data.materials[i as usize].clone();
                            self.data.materials[slot as usize] = made;
                        }
                        None => self.interface_slots.push(slot),
                    }
                }
                self.named_materials.insert(n, m);
            }
            "NamedMaterial" => {
                let n = c.string("a material name")?;
                self.state.material =
                    match (self.named_materials.get(&n), self.pending_materials.get(&n)) {
                        (Some(m), _) => *m,
                        (None, Some((slot, _))) => Some(*slot),
                        // Made further on, or never (an error once every file is read): a
                        // slot that `MakeNamedMaterial` fills.
                        (None, None) => {
                            let slot = self.data.materials.len() as u32;
                            self.data.materials.push(Material::default_named(&n));
                            self.pending_materials.insert(n, (slot, at.clone()));
                            Some(slot)
                        }
                    };
            }
            "Texture" => {
                let n = c.string("a texture name")?;
                let ty = c.string("a texture type (\"spectrum\" or \"float\")")?;
                self.known_type(&at, "texture value", &ty, &["spectrum", "float"])?;
                let kind = if ty == "float" {
                    TexKind::Float
                } else {
                    TexKind::Spectrum
                };
                let class = c.string("a texture class")?;
                let ps = self.params(c)?;
                self.defining_texture = true;
                let made = self.texture(&n, kind, &class, &ps, &at);
                self.defining_texture = false;
                made?;
            }
            "AreaLightSource" => {
                let ty = c.string("an area light type")?;
                let ps = self.params(c)?;
                self.area_light(&ty, &ps, &at)?;
            }
            "LightSource" => {
                let ty = c.string("a light type")?;
                let ps = self.params(c)?;
                self.light(&ty, &ps, &at)?;
            }
            "Shape" => {
                let ty = c.string("a shape type")?;
                let ps = self.params(c)?;
                self.shape(&ty, &ps, &at)?;
            }
            other => {
                let seen = self.unknown_directives.entry(c.path.clone()).or_insert(0);
                *seen += 1;
                if *seen > MAX_UNKNOWN_DIRECTIVES {
                    return Err(c.error(format!(
                        "unknown directive {}: more than {MAX_UNKNOWN_DIRECTIVES} in this file, \
                         which does not look like a pbrt-v4 scene",
                        excerpt(other)
                    )));
                }
                self.unknown(&at, at.1, format!("unknown directive {}", excerpt(other)))?;
                // Skip what follows up to the next directive.
                while matches!(c.peek()?, Some(t) if !matches!(t, Tok::Word(_))) {
                    c.bump()?;
                }
            }
        }
        Ok(None)
    }
}

impl Importer {
    /// Reads the pbrt file `file` once its size, with what the parse holds already, has
    /// been checked against memory.
    fn read_file(&mut self, file: &Path) -> Result<String> {
        let len = crate::input::check(file)?;
        let name = file
            .file_name()
            .unwrap_or(file.as_os_str())
            .to_string_lossy();
        self.reserve_parse(&format!("pbrt file {name}"), len, file)?;
        crate::input::read_to_string(file)
    }
}

/// An importer for a pbrt-v4 file under the command line's `ov`.
fn importer(ov: &Overrides) -> Importer {
    let mut imp = Importer::new();
    imp.strict = ov.strict;
    imp.unknown_is_error = !ov.lenient;
    imp
}

/// Reads the pbrt-v4 scene file `path` (and the files it includes) into a scene. Each
/// file's size is checked against memory before the file is read.
pub fn read(path: &Path, ov: &Overrides) -> Result<Scene> {
    let mut imp = importer(ov);
    let text = imp.read_file(path)?;
    run(imp, path, text, ov)
}

/// [`read`] of the pbrt-v4 scene `text` of `path`, already read.
pub fn load(path: &Path, text: String, ov: &Overrides) -> Result<Scene> {
    run(importer(ov), path, text, ov)
}

fn run(mut imp: Importer, path: &Path, text: String, ov: &Overrides) -> Result<Scene> {
    let mut includes = 0;
    imp.held = text.len() as u64;
    let mut cursors = vec![Cursor::new(path.to_path_buf(), text)];
    while let Some(mut c) = cursors.pop() {
        let Some(tok) = c.bump()? else {
            imp.held = imp.held.saturating_sub(c.text_len() as u64);
            continue;
        };
        let Tok::Word(name) = tok else {
            return Err(c.error(format!("expected a directive, got {}", describe(&tok))));
        };
        let include = imp.directive(&name, &mut c)?;
        cursors.push(c);
        if let Some(file) = include {
            // Errors name the statement that includes the file, then the file.
            let here = |cursors: &Vec<Cursor>, m: String| match cursors.last() {
                Some(c) => c.error(m),
                None => Error::input(path, None, m),
            };
            includes += 1;
            if cursors.len() > MAX_INCLUDE_DEPTH || includes > MAX_INCLUDES {
                return Err(here(
                    &cursors,
                    format!("Include nested deeper than {MAX_INCLUDE_DEPTH}, or more than {MAX_INCLUDES} in all (a cycle?)"),
                ));
            }
            let text = imp.read_file(&file).map_err(|e| match e {
                Error::Input { .. } => here(&cursors, format!("Include: {e}")),
                other => other,
            })?;
            imp.held = imp.held.saturating_add(text.len() as u64);
            imp.data.files.push(file.clone());
            cursors.push(Cursor::new(file, text));
        }
    }
    if !imp.in_world {
        return Err(Error::input(
            path,
            None,
            "the scene ends before WorldBegin (pbrt-v4 needs a world block)",
        ));
    }
    // An unclosed `ObjectBegin` is on the stack too: the innermost unclosed block is named.
    if let Some((name, at)) = imp.stack_at.last() {
        let end = name.replace("Begin", "End");
        return Err(Error::input(
            &at.0,
            Some(at.1),
            format!("{name} without {end} (missing {end} at the end of the scene)"),
        ));
    }
    imp.finish(path, ov)
}
